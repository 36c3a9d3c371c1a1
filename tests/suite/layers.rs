//! The module graph: no cycle between the top-level modules, and the figures depend on nothing
//! above them (they draw typed data and read no files). Computed from the `crate::` paths in
//! every source file, so a new import that breaks a layer fails here.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

fn sources(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            sources(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// Top-level module -> the top-level modules its files name (`crate::x`, `use crate::{x, ..}`).
fn graph() -> (BTreeMap<String, BTreeSet<String>>, BTreeMap<String, String>) {
    let mut files = Vec::new();
    sources(Path::new("src"), &mut files);
    let mut g: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    let mut text: BTreeMap<String, String> = BTreeMap::new();
    for f in files {
        let rel = f.strip_prefix("src").unwrap();
        let top = rel.iter().next().unwrap().to_string_lossy().trim_end_matches(".rs").to_string();
        if top == "main" || top == "lib" {
            continue;
        }
        let src = std::fs::read_to_string(&f).unwrap();
        let entry = g.entry(top.clone()).or_default();
        let mut rest = src.as_str();
        while let Some(i) = rest.find("crate::") {
            rest = &rest[i + 7..];
            let names: Vec<&str> = if let Some(group) = rest.strip_prefix('{') {
                group[..group.find('}').unwrap_or(0)]
                    .split(',')
                    .map(|s| s.trim().split("::").next().unwrap_or(""))
                    .collect()
            } else {
                vec![rest.split(|c: char| !(c.is_ascii_alphanumeric() || c == '_')).next().unwrap_or("")]
            };
            for n in names {
                if !n.is_empty() && n != top && n.chars().all(|c| c.is_ascii_lowercase() || c == '_') {
                    entry.insert(n.to_string());
                }
            }
        }
        text.entry(top).or_default().push_str(&src);
    }
    (g, text)
}

#[test]
fn the_module_graph_has_no_cycle_and_figures_sit_below_stages() {
    let (g, text) = graph();
    // depth-first search for a back edge
    fn visit(
        u: &str,
        g: &BTreeMap<String, BTreeSet<String>>,
        state: &mut BTreeMap<String, u8>,
        path: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        state.insert(u.to_string(), 1);
        path.push(u.to_string());
        for v in g.get(u).into_iter().flatten() {
            match state.get(v.as_str()) {
                Some(1) => {
                    let mut c = path.clone();
                    c.push(v.clone());
                    return Some(c);
                }
                None => {
                    if let Some(c) = visit(v, g, state, path) {
                        return Some(c);
                    }
                }
                _ => {}
            }
        }
        path.pop();
        state.insert(u.to_string(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for u in g.keys() {
        if !state.contains_key(u.as_str()) {
            let cycle = visit(u, &g, &mut state, &mut Vec::new());
            assert!(cycle.is_none(), "import cycle: {}", cycle.unwrap().join(" -> "));
        }
    }
    let allowed = |m: &str, ok: &[&str]| {
        let deps = &g[m];
        let bad: Vec<&String> = deps.iter().filter(|d| !ok.contains(&d.as_str())).collect();
        assert!(bad.is_empty(), "`{m}` imports {bad:?}; it may import only {ok:?}");
    };
    allowed("figures", &["analysis", "config", "summary"]);
    // the summary types sit on the configuration and the analyses' plain result types
    // (analysis imports nothing of ours, so this adds no cycle)
    allowed("summary", &["config", "analysis"]);
    // the figures read no files (the render stages hand them their data)
    for call in ["std::fs::read", "File::open", "read_json", "npy::", "read_to_string"] {
        assert!(!text["figures"].contains(call), "src/figures calls `{call}`");
    }
    // and draw typed data only: no JSON value is looked up by a string there
    assert!(!text["figures"].contains("serde_json"), "src/figures reads serde_json values");
    // and the stages do depend on the figures (the check above is not vacuous)
    assert!(g["stages"].contains("figures"));
}
