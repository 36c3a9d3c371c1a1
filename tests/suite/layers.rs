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
    // the claims are decided from typed replicate sets: a pure layer under the stages, which
    // read the runs and hand the sets over
    allowed("claims", &["analysis", "config", "summary"]);
    for call in ["std::fs", "File::open", "read_json", "npy::", "read_to_string"] {
        assert!(!text["claims"].contains(call), "src/claims calls `{call}`");
    }
    assert!(g["stages"].contains("claims"));
    // the figures read no files (the render stages hand them their data)
    for call in ["std::fs::read", "File::open", "read_json", "npy::", "read_to_string"] {
        assert!(!text["figures"].contains(call), "src/figures calls `{call}`");
    }
    // and draw typed data only: no JSON value is looked up by a string there
    assert!(!text["figures"].contains("serde_json"), "src/figures reads serde_json values");
    // and the stages do depend on the figures (the check above is not vacuous)
    assert!(g["stages"].contains("figures"));
}

/// Every source file as its module path (`src/claims/rules.rs` -> `claims::rules`,
/// `src/stages/mod.rs` -> `stages`) with its code: comments (doc links name modules without
/// importing them) and its unit tests (`#[cfg(test)]` onwards: test-only imports) left out.
fn file_modules() -> BTreeMap<String, String> {
    let mut files = Vec::new();
    sources(Path::new("src"), &mut files);
    let mut out = BTreeMap::new();
    for f in files {
        let rel = f.strip_prefix("src").unwrap().with_extension("");
        let mut parts: Vec<String> = rel.iter().map(|p| p.to_string_lossy().to_string()).collect();
        if parts.last().is_some_and(|p| p == "mod") {
            parts.pop();
        }
        if parts == ["main"] || parts == ["lib"] {
            continue;
        }
        let text = std::fs::read_to_string(&f).unwrap();
        let code = text.split("#[cfg(test)]").next().unwrap_or("");
        let code: String =
            code.lines().filter(|l| !l.trim_start().starts_with("//")).map(|l| format!("{l}\n")).collect();
        out.insert(parts.join("::"), code);
    }
    out
}

/// The paths a source names through `crate::` or `super::`, use-trees expanded
/// (`use crate::{a::{b, c}, d}` -> a::b, a::c, d), each as absolute segments.
fn named_paths(module: &str, src: &str) -> Vec<Vec<String>> {
    fn expand(prefix: &[String], tree: &str, out: &mut Vec<Vec<String>>) {
        let tree = tree.trim();
        // split the top level of `a, b::{c, d}` at commas outside braces
        let mut depth = 0;
        let mut start = 0;
        let mut items = Vec::new();
        for (i, ch) in tree.char_indices() {
            match ch {
                '{' => depth += 1,
                '}' => depth -= 1,
                ',' if depth == 0 => {
                    items.push(&tree[start..i]);
                    start = i + 1;
                }
                _ => {}
            }
        }
        items.push(&tree[start..]);
        for item in items {
            let item = item.trim();
            if item.is_empty() {
                continue;
            }
            match item.find('{') {
                Some(b) => {
                    let head: Vec<String> =
                        item[..b].split("::").map(str::trim).filter(|s| !s.is_empty()).map(String::from).collect();
                    let inner = &item[b + 1..item.rfind('}').unwrap_or(item.len())];
                    let mut p = prefix.to_vec();
                    p.extend(head);
                    expand(&p, inner, out);
                }
                None => {
                    let mut p = prefix.to_vec();
                    p.extend(item.split(" as ").next().unwrap().split("::").map(|s| s.trim().to_string()));
                    out.push(p);
                }
            }
        }
    }
    let parent: Vec<String> = {
        let mut p: Vec<String> = module.split("::").map(String::from).collect();
        p.pop();
        p
    };
    let mut out = Vec::new();
    for (anchor, base) in [("crate::", Vec::new()), ("super::", parent)] {
        let mut rest = src;
        while let Some(i) = rest.find(anchor) {
            // `super::` inside `crate::a::super::`-like text does not occur; skip `self::super`
            let before = &rest[..i];
            rest = &rest[i + anchor.len()..];
            if anchor == "super::" && before.ends_with("::") {
                continue;
            }
            let end = if rest.starts_with('{') {
                let mut depth = 0;
                rest.char_indices()
                    .find(|&(_, c)| {
                        match c {
                            '{' => depth += 1,
                            '}' => depth -= 1,
                            _ => {}
                        }
                        depth == 0
                    })
                    .map(|(j, _)| j + 1)
                    .unwrap_or(rest.len())
            } else {
                rest.find(|c: char| !(c.is_ascii_alphanumeric() || c == '_' || c == ':')).unwrap_or(rest.len())
            };
            let tree = rest[..end].trim_end_matches(':');
            let tree = tree.strip_prefix('{').and_then(|t| t.strip_suffix('}')).unwrap_or(tree);
            expand(&base, tree, &mut out);
        }
    }
    out
}

/// File -> the files it imports: each named path resolved to the longest module it starts
/// with. A module's root (its mod.rs) composing its own children is the module tree, not an
/// import, and is left out; every other edge counts.
fn file_graph() -> BTreeMap<String, BTreeSet<String>> {
    let files = file_modules();
    let mut g: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for (m, src) in &files {
        let deps = g.entry(m.clone()).or_default();
        for p in named_paths(m, src) {
            let target = (1..=p.len()).rev().map(|k| p[..k].join("::")).find(|c| files.contains_key(c));
            if let Some(t) = target {
                let child_of_m = t.starts_with(&format!("{m}::"));
                if t != *m && !child_of_m {
                    deps.insert(t);
                }
            }
        }
    }
    g
}

/// Every circle of a graph, each as its files in order (a strongly connected component of more
/// than one file: Tarjan's algorithm).
fn circles(g: &BTreeMap<String, BTreeSet<String>>) -> Vec<Vec<String>> {
    struct T<'a> {
        g: &'a BTreeMap<String, BTreeSet<String>>,
        index: BTreeMap<&'a str, usize>,
        low: BTreeMap<&'a str, usize>,
        stack: Vec<&'a str>,
        on: BTreeSet<&'a str>,
        out: Vec<Vec<String>>,
    }
    fn strong<'a>(t: &mut T<'a>, v: &'a str) {
        let i = t.index.len();
        t.index.insert(v, i);
        t.low.insert(v, i);
        t.stack.push(v);
        t.on.insert(v);
        for w in t.g.get(v).into_iter().flatten() {
            let w = w.as_str();
            if !t.index.contains_key(w) {
                strong(t, w);
                let lw = t.low[w];
                let lv = t.low.get_mut(v).unwrap();
                *lv = (*lv).min(lw);
            } else if t.on.contains(w) {
                let iw = t.index[w];
                let lv = t.low.get_mut(v).unwrap();
                *lv = (*lv).min(iw);
            }
        }
        if t.low[v] == t.index[v] {
            let mut comp = Vec::new();
            while let Some(w) = t.stack.pop() {
                t.on.remove(w);
                comp.push(w.to_string());
                if w == v {
                    break;
                }
            }
            if comp.len() > 1 {
                comp.sort();
                t.out.push(comp);
            }
        }
    }
    let mut t = T { g, index: BTreeMap::new(), low: BTreeMap::new(), stack: vec![], on: BTreeSet::new(), out: vec![] };
    for v in g.keys() {
        if !t.index.contains_key(v.as_str()) {
            strong(&mut t, v);
        }
    }
    t.out
}

#[test]
fn no_two_source_files_import_each_other_even_through_others() {
    let g = file_graph();
    // the parse sees real edges (not vacuous): claims reads the panels' replicate sets
    assert!(g["claims"].iter().any(|d| d.starts_with("analysis")), "{:?}", g["claims"]);
    // src holds 67 files besides main.rs and lib.rs: under 60 means the walk or the path mapping lost some
    assert!(g.len() > 60, "only {} files", g.len());
    let found = circles(&g);
    assert!(found.is_empty(), "import circles between files: {found:?}");
}

#[test]
fn the_circle_finder_sees_a_circle_through_three_files() {
    let mut g: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for (a, b) in [("a", "b"), ("b", "c"), ("c", "a"), ("c", "d")] {
        g.entry(a.into()).or_default().insert(b.into());
        g.entry(b.into()).or_default();
    }
    assert_eq!(circles(&g), vec![vec!["a".to_string(), "b".into(), "c".into()]]);
    // and the parser expands nested use-trees
    let p = named_paths("x::y", "use crate::{a::{b, c as d}, e};\nuse super::z::W;");
    assert!(p.contains(&vec!["a".into(), "b".into()]) && p.contains(&vec!["a".into(), "c".into()]), "{p:?}");
    assert!(p.contains(&vec!["x".into(), "z".into(), "W".into()]), "{p:?}");
}
