//! `episcale report`: one self-contained HTML page of the reproduction, written beside the
//! preset's figures (`figures/report.html`, `figures/<preset>/report.html`). Every asset is a
//! file in that folder (the composites and the sweep figure) or inline (the stage graph as SVG,
//! the style sheet); no script, no network. `episcale dag` prints the graph behind it.

use super::{build, figures_dir_of, load, store_of, sweep_verdicts, verdict_rows};
use crate::cli::ConfigArgs;
use crate::pipeline::{Engine, Freshness, NodeIx};
use crate::plan::{plan, Plan};
use crate::stages::panel_file::PanelFile;
use anyhow::{Context, Result};
use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write;

/// The commit of the repository that holds the configuration (not of the current folder),
/// with "-dirty" when its tracked files differ from that commit, and the configuration's
/// path relative to that repository (its file name outside one): no absolute path of this
/// machine goes into a page.
pub fn provenance(config: &std::path::Path) -> (String, String) {
    let abs = config.canonicalize().unwrap_or_else(|_| config.to_path_buf());
    let dir = abs.parent().map(|d| d.to_path_buf()).unwrap_or_else(|| ".".into());
    let git = |args: &[&str]| -> Option<String> {
        std::process::Command::new("git")
            .arg("-C")
            .arg(&dir)
            .args(args)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
    };
    let name = abs.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
    let Some(commit) = git(&["rev-parse", "--short=12", "HEAD"]) else {
        return ("unknown (not in a git repository)".into(), name);
    };
    let dirty = git(&["status", "--porcelain", "--untracked-files=no"]).is_none_or(|s| !s.is_empty());
    let rel = git(&["rev-parse", "--show-toplevel"])
        .and_then(|top| abs.strip_prefix(std::path::Path::new(&top)).ok().map(|r| r.display().to_string()))
        .unwrap_or(name);
    (if dirty { format!("{commit}-dirty") } else { commit }, rel)
}

/// A label inside the double quotes of Graphviz dot or Mermaid.
fn quoted_label(s: &str) -> String {
    s.replace('\\', "\\\\").replace('"', "\\\"")
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// The closure of a target's nodes, in topological order.
fn closure(p: &Plan, target: &str) -> Result<Vec<NodeIx>> {
    let roots: Vec<NodeIx> = p.resolve(target)?.into_iter().map(|x| x.1).collect();
    Ok(p.graph.closure(&roots))
}

/// The stage graph of a target as text, Graphviz dot or Mermaid.
pub fn dag_text(p: &Plan, target: &str, format: &str) -> Result<String> {
    let nodes = closure(p, target)?;
    let g = &p.graph;
    let id = |i: NodeIx| format!("n{i}");
    let mut out = String::new();
    match format {
        "dot" => {
            out.push_str("digraph episcale {\n  rankdir=LR;\n  node [shape=box, fontname=\"DejaVu Sans\"];\n");
            for &i in &nodes {
                writeln!(out, "  {} [label=\"{}\\n({})\"];", id(i), quoted_label(&g.nodes[i].name), g.nodes[i].stage)?;
                for (role, j) in &g.nodes[i].inputs {
                    writeln!(out, "  {} -> {} [label=\"{}\"];", id(*j), id(i), quoted_label(role))?;
                }
            }
            out.push_str("}\n");
        }
        "mermaid" => {
            out.push_str("flowchart LR\n");
            for &i in &nodes {
                writeln!(out, "  {}[\"{} ({})\"]", id(i), quoted_label(&g.nodes[i].name), g.nodes[i].stage)?;
                for (role, j) in &g.nodes[i].inputs {
                    writeln!(out, "  {} -->|{role}| {}", id(*j), id(i))?;
                }
            }
        }
        _ => {
            for &i in &nodes {
                let ins: Vec<String> =
                    g.nodes[i].inputs.iter().map(|(r, j)| format!("{r}={}", g.nodes[*j].name)).collect();
                writeln!(out, "{} [{}] <- {}", g.nodes[i].name, g.nodes[i].stage, ins.join(", "))?;
            }
        }
    }
    Ok(out)
}

pub fn dag(cfg: &ConfigArgs, target: &str, format: &str) -> Result<i32> {
    let loaded = load(cfg)?;
    print!("{}", dag_text(&plan(&loaded)?, target, format)?);
    Ok(0)
}

/// The graph of a target by stage kind (boxes with counts, columns by depth), inline SVG.
fn dag_svg(p: &Plan, target: &str) -> Result<String> {
    let nodes = closure(p, target)?;
    let g = &p.graph;
    let mut depth: BTreeMap<NodeIx, usize> = BTreeMap::new();
    let mut kinds: BTreeMap<&str, (usize, usize)> = BTreeMap::new(); // kind -> (depth, count)
    let mut edges: BTreeSet<(&str, &str)> = BTreeSet::new();
    for &i in &nodes {
        let d = g.nodes[i].inputs.iter().map(|(_, j)| depth[j] + 1).max().unwrap_or(0);
        depth.insert(i, d);
        let e = kinds.entry(g.nodes[i].stage).or_insert((d, 0));
        e.0 = e.0.max(d);
        e.1 += 1;
        for (_, j) in &g.nodes[i].inputs {
            edges.insert((g.nodes[*j].stage, g.nodes[i].stage));
        }
    }
    let mut cols: BTreeMap<usize, Vec<&str>> = BTreeMap::new();
    for (k, (d, _)) in &kinds {
        cols.entry(*d).or_default().push(k);
    }
    let (bw, bh, gx, gy) = (170.0, 44.0, 60.0, 16.0);
    let mut pos: BTreeMap<&str, (f64, f64)> = BTreeMap::new();
    for (c, (_, ks)) in cols.iter().enumerate() {
        for (r, k) in ks.iter().enumerate() {
            pos.insert(k, (10.0 + c as f64 * (bw + gx), 10.0 + r as f64 * (bh + gy)));
        }
    }
    let w = 20.0 + cols.len() as f64 * (bw + gx);
    let h = 20.0 + cols.values().map(|v| v.len()).max().unwrap_or(1) as f64 * (bh + gy);
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w:.0}\" height=\"{h:.0}\" viewBox=\"0 0 {w:.0} {h:.0}\" font-family=\"DejaVu Sans, sans-serif\" font-size=\"13\">"
    );
    for (a, b) in &edges {
        let (pa, pb) = (pos[a], pos[b]);
        write!(
            s,
            "<line x1=\"{:.0}\" y1=\"{:.0}\" x2=\"{:.0}\" y2=\"{:.0}\" stroke=\"#999\"/>",
            pa.0 + bw,
            pa.1 + bh / 2.0,
            pb.0,
            pb.1 + bh / 2.0
        )?;
    }
    for (k, (x, y)) in &pos {
        write!(
            s,
            "<rect x=\"{x:.0}\" y=\"{y:.0}\" width=\"{bw:.0}\" height=\"{bh:.0}\" rx=\"6\" fill=\"#eef3f8\" stroke=\"#0072b2\"/><text x=\"{:.0}\" y=\"{:.0}\" text-anchor=\"middle\">{} x{}</text>",
            x + bw / 2.0,
            y + bh / 2.0 + 4.0,
            esc(k),
            kinds[k].1
        )?;
    }
    s.push_str("</svg>");
    Ok(s)
}

/// Runs shown stationary / runs in all behind a claim: one count for a claim of one panel, one
/// per panel (`4D 2 / 6; 5A 0 / 6`) for a claim that reads several.
fn runs_text(r: &crate::claims::VerdictRow) -> String {
    match r.runs_by_panel.as_slice() {
        [_, _, ..] => r
            .runs_by_panel
            .iter()
            .map(|p| format!("{} {} / {}", p.panel.trim_start_matches("fig").to_uppercase(), p.used, p.runs))
            .collect::<Vec<_>>()
            .join("; "),
        _ => format!("{} / {}", r.runs_used, r.runs),
    }
}

/// A claim's stratified estimate with its 95 % half-width, or its value and n where it has no
/// interval; "-" where it has none.
fn estimate_text(r: &crate::claims::VerdictRow) -> String {
    r.estimate
        .as_ref()
        .and_then(|e| {
            Some(match e.half_width.filter(|w| w.is_finite()) {
                Some(w) => format!("{:.3} ± {w:.3}", e.mean?),
                None => format!("{:.3} (n {}, no interval)", e.mean?, e.n),
            })
        })
        .unwrap_or_else(|| "-".into())
}

fn verdict_text(r: &crate::claims::VerdictRow) -> String {
    if r.definition_dependent {
        format!("{} (definition-dependent)", r.verdict.as_str())
    } else {
        r.verdict.as_str().to_string()
    }
}

fn verdict_class(v: crate::analysis::verdict::Verdict) -> &'static str {
    use crate::analysis::verdict::Verdict as V;
    match v {
        V::Reproduced => "ok",
        V::Contradicted => "bad",
        V::Unresolved => "open",
    }
}

const STYLE: &str = "body{font-family:'DejaVu Sans',sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222;line-height:1.4}
table{border-collapse:collapse;margin:1em 0;font-size:0.9em}td,th{border:1px solid #ccc;padding:4px 8px;vertical-align:top;text-align:left}
th{background:#f3f3f3}.ok{color:#007a4d;font-weight:bold}.bad{color:#b00020;font-weight:bold}.open{color:#a05a00;font-weight:bold}
img{max-width:100%;border:1px solid #ddd}figure{margin:1.5em 0}figcaption{font-size:0.9em;color:#444}.captions{display:flex;gap:1.5em}.captions>div{flex:1}code{background:#f6f6f6;padding:0 3px}";

/// Key numbers of one panel's exported summary as table rows: the value, its interval as
/// the panel states it (a simulated number: the verdicts' 95 % CI over the runs shown
/// stationary), the unit and the runs behind it.
fn key_rows(panel: &str, v: &PanelFile) -> String {
    let mut s = String::new();
    for (k, n) in v.body.key_numbers() {
        let fmt = |x: Option<f64>| x.map(|f| format!("{f:.3}")).unwrap_or_else(|| "-".into());
        let name = match n.at {
            Some(at) => format!("{} = r({at} D)", esc(k)),
            None => esc(k),
        };
        let runs = n.runs.unwrap_or(n.per_replicate.len());
        let have = n.n.unwrap_or_else(|| n.per_replicate.iter().filter(|x| x.is_some()).count());
        let basis = match (runs, n.interval.as_str()) {
            (0, "") => "one measurement".to_string(),
            (0, i) => i.to_string(),
            (r, "") => format!("{have} of {r} runs"),
            (r, i) => format!("{i}; {have} of {r} runs"),
        };
        // no value over both starts: each start's, where it has one
        let per: Vec<String> = n
            .per_start
            .iter()
            .filter(|p| p.estimate.mean.is_some())
            .map(|p| format!("{} {} (n {})", p.start, super::check::fmt_start(&p.estimate), p.estimate.n))
            .collect();
        let value = match (n.value, per.is_empty()) {
            (Some(_), _) | (None, true) => format!("{} ± {}", fmt(n.value), fmt(n.err)),
            (None, false) => format!("- over both starts; {}", per.join(", ")),
        };
        let _ = write!(
            s,
            "<tr><td>{panel}</td><td>{name}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            esc(&value),
            esc(&n.unit),
            esc(&basis)
        );
    }

    s
}

/// A claim's panels as thumbnails linking to their composites, with a link to the drift
/// figure of each simulated panel's scenario (the evidence behind "stationary"); only what
/// is built is shown.
fn claim_thumbnails(cl: &crate::config::Claim, dir: &std::path::Path, c: &crate::config::Config) -> String {
    let mut s = String::new();
    let mut seen = std::collections::BTreeSet::new();
    for panel in cl.statistic.panels() {
        if !seen.insert(panel.to_string()) || !dir.join(format!("{panel}.png")).exists() {
            continue;
        }
        let fig = panel.get(..4).unwrap_or(panel);
        let target =
            if dir.join(format!("{fig}.png")).exists() { format!("{fig}.png") } else { format!("{panel}.png") };
        let _ = write!(s, "<a href=\"{target}\"><img src=\"{panel}.png\" width=\"150\" alt=\"{panel}\"></a>");
        if let Some(sc) = c.panels.get(panel).and_then(|p| p.scenario.as_deref()) {
            if dir.join(format!("drift_{sc}.png")).exists() {
                let _ = write!(s, "<br><a href=\"drift_{sc}.png\">drift: {}</a>", esc(&sc.replace('_', " ")));
            }
        }
        s.push_str("<br>");
    }
    s
}

/// Box, seeds, length and stationary frames of a panel, in words.
fn source_line(v: &PanelFile) -> String {
    let src = match &v.source {
        crate::summary::Source::Experiment(e) => {
            return format!(
                "data set <code>{}</code>: {} (licence: {})",
                esc(&e.dataset),
                esc(&e.description),
                esc(&e.licence)
            )
        }
        crate::summary::Source::Simulation(s) => s,
    };
    let mut frames = Vec::new();
    for set in v.sets() {
        for r in &set.runs {
            let t = if r.t_start.is_finite() { crate::summary::sig(r.t_start, 4).to_string() } else { "?".into() };
            // a run the drift test rejects has no stationary part: its frames decide nothing
            let shown = if r.stationary { "" } else { ", not stationary (unused)" };
            frames.push(format!("{} from t = {t}: {} of {} frames{shown}", r.role, r.frames_used, r.frames));
        }
    }
    // seeds and starts as compact JSON lists, t_end as JSON prints it (2000.0)
    let seeds = serde_json::to_string(&src.seeds).unwrap_or_default();
    let starts = serde_json::to_string(&src.starts).unwrap_or_default();
    format!(
        "scenario <code>{}</code>, L = {}, {} cells, seeds {}, t_end = {}, starts {}; each run's part after its drift test's start: {}",
        esc(&src.scenario),
        src.box_size,
        src.cells,
        seeds,
        serde_json::Value::from(src.t_end),
        starts,
        if frames.is_empty() { "-".into() } else { esc(&frames.join("; ")) }
    )
}

/// What of a preset's committed report no longer matches the code and paper.toml: each
/// panel's and composite's cache key in the report's provenance table against the key the
/// current code computes (nothing needs building: keys follow from parameters and stage
/// versions), the images it shows, and the screenshot's record of the report it was taken
/// of. Empty: fresh.
pub fn stale(cfg: &ConfigArgs) -> Result<Vec<String>> {
    let loaded = load(cfg)?;
    let p = plan(&loaded)?;
    let store = store_of(&loaded);
    let registry = crate::stages::registry();
    let engine = Engine { graph: &p.graph, registry: &registry, store: &store };
    let dir = figures_dir_of(&loaded);
    let path = dir.join("report.html");
    let html = std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    let roots: Vec<NodeIx> = p.panels.values().chain(p.composites.values()).copied().collect();
    let recipes: BTreeMap<NodeIx, String> =
        engine.recipes(&roots)?.into_iter().map(|(i, k)| (i, k.short().to_string())).collect();
    let mut out = Vec::new();
    for (name, node) in p.panels.iter().chain(&p.composites) {
        let want = recipes.get(node).map(String::as_str).unwrap_or("?");
        let start = format!("<tr><td>{name}</td><td><code>");
        let cell = format!("</code></td><td><code>{want}</code></td></tr>");
        let fresh = html
            .split(&start)
            .nth(1)
            .is_some_and(|rest| rest.split("</tr>").next().is_some_and(|r| format!("{r}</tr>").ends_with(&cell)));
        if !fresh {
            out.push(format!(
                "{}: `{name}` was not built by the code and paper.toml of now (recipe {want})",
                path.display()
            ));
        }
    }
    // every image the report shows is beside it
    for src in html.split("src=\"").skip(1).filter_map(|r| r.split('"').next()) {
        if !dir.join(src).is_file() {
            out.push(format!("{}: shows {src}, which is not there", path.display()));
        }
    }
    // the screenshot names the report it shows by its SHA-256
    let shot = dir.join("report.png.json");
    if dir.join("report.png").exists() {
        let sha = crate::pipeline::hash::sha256_hex(html.as_bytes());
        let rec: Option<serde_json::Value> = std::fs::read(&shot).ok().and_then(|b| serde_json::from_slice(&b).ok());
        if rec.as_ref().and_then(|r| r["report_sha256"].as_str()) != Some(sha.as_str()) {
            out.push(format!(
                "{}: the screenshot is not of the committed report ({} has no matching report_sha256)",
                dir.join("report.png").display(),
                shot.display()
            ));
        }
    }
    Ok(out)
}

/// `episcale report --check`: prints what is stale; 1 when anything is, 0 when fresh.
pub fn check(cfg: &ConfigArgs) -> Result<i32> {
    let stale = stale(cfg)?;
    for s in &stale {
        eprintln!("stale: {s}");
    }
    Ok(if stale.is_empty() { 0 } else { 1 })
}

/// The verdicts: every claim on one line, then each claim's evidence (thumbnails, per start,
/// runs, Holm, why and what would resolve it), in figure order.
fn verdict_tables(
    h: &mut String,
    rows: &mut [(crate::claims::VerdictRow, f64)],
    c: &crate::config::Config,
    dir: &std::path::Path,
) -> Result<()> {
    // verdicts first
    // one row per claim, in figure order: its panel, the paper's value, ours with its interval
    // and runs, how many of its runs were shown stationary (the drift figure is the evidence)
    rows.sort_by(|a, b| (&a.0.figure, &a.0.claim).cmp(&(&b.0.figure, &b.0.claim)));
    // every claim on one line first (the screenshot shows them all), the evidence below
    h.push_str("<h2>Verdicts</h2><table><tr><th>fig.</th><th>claim</th><th>paper</th><th>ours (95 % CI, stratified)</th><th>runs stationary / in all</th><th>verdict</th></tr>");
    for (r, _) in rows.iter() {
        write!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td class=\"{}\">{}</td></tr>",
            esc(&r.figure),
            esc(&r.text),
            esc(&r.paper),
            esc(&estimate_text(r)),
            esc(&runs_text(r)),
            verdict_class(r.verdict),
            verdict_text(r)
        )?;
    }
    h.push_str("</table>");
    h.push_str("<h2>The verdicts' evidence</h2><table><tr><th>panel</th><th>claim</th><th>fig.</th><th>paper</th><th>ours (95 % CI, stratified)</th><th>per start</th><th>runs stationary / in all (per panel it reads)</th><th>verdict</th><th>Holm</th><th>why / to resolve</th></tr>");
    for (r, _) in rows.iter() {
        let thumb = c.claims.get(&r.claim).map(|cl| claim_thumbnails(cl, &dir, c)).unwrap_or_default();
        let est = esc(&estimate_text(r));
        write!(
            h,
            "<tr><td>{thumb}</td><td>{}</td><td>{}</td><td>{}</td><td>{est}</td><td>{}</td><td>{}</td><td class=\"{}\">{}</td><td>{}</td><td>{}{}</td></tr>",
            esc(&r.text),
            esc(&r.figure),
            esc(&r.paper),
            esc(&r
                .per_start
                .iter()
                .map(|p| format!("{} {}", p.start, super::check::fmt_start(&p.estimate)))
                .collect::<Vec<_>>()
                .join("; ")),
            esc(&runs_text(r)),
            verdict_class(r.verdict),
            verdict_text(r),
            r.holm.map(|v| v.as_str()).unwrap_or("-"),
            esc(&r.reason),
            r.to_resolve.as_ref().map(|t| format!("<br><i>to resolve:</i> {}", esc(t))).unwrap_or_default()
        )?;
    }
    h.push_str("</table>");
    Ok(())
}

/// The rules' calibration against their nulls.
fn calibration_table(h: &mut String, cal: &[crate::calibration::CalibrationRow]) -> Result<()> {
    write!(
        h,
        "<h2>Calibration of the rules</h2><p>Each declared rule on synthetic data through the same code ({} draws a row): \
         how often its null gives the verdict it should rarely give, against the nominal rate, and the power against a stated alternative.</p>\
         <table><tr><th>claim</th><th>rule</th><th>statistic</th><th>null</th><th>false verdict</th><th>rate (nominal)</th><th>alternative</th><th>power</th><th>calibrated</th></tr>",
        super::CALIBRATION_DRAWS
    )?;
    for r in cal {
        write!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{:.3} ({:.3})</td><td>{}</td><td>{}</td><td class=\"{}\">{}</td></tr>",
            esc(&r.claim),
            esc(&r.rule),
            if r.current { "current" } else { "revised" },
            esc(&r.null),
            r.false_verdict.as_str(),
            r.false_positive,
            r.nominal,
            esc(if r.alternative.is_empty() { "-" } else { &r.alternative }),
            r.power.map(|p| format!("{p:.2}")).unwrap_or("-".into()),
            if r.calibrated { "ok" } else { "bad" },
            if r.calibrated { "yes" } else { "no" },
        )?;
    }
    h.push_str("</table>");
    Ok(())
}

/// Per composite: the figure, the paper's caption beside ours, the key numbers and sources
/// of its panels, its cache key and the drift figures behind its stationary runs.
fn figure_sections(
    h: &mut String,
    p: &Plan,
    c: &crate::config::Config,
    dir: &std::path::Path,
    key_of: &dyn Fn(NodeIx) -> String,
) -> Result<()> {
    // the figures
    for (fig, &node) in &p.composites {
        write!(h, "<h2>Figure {}</h2>", fig.trim_start_matches("fig"))?;
        write!(h, "<figure><img src=\"{fig}.png\" alt=\"{fig}\"><figcaption>")?;
        if dir.join(format!("{fig}.pdf")).exists() {
            write!(h, "<a href=\"{fig}.pdf\">PDF</a> · <a href=\"{fig}.svg\">SVG</a><br>")?;
        }
        let paper_caption = c.paper_captions.get(fig);
        if let Some(pc) = paper_caption {
            write!(h, "<div class=\"captions\"><div><b>The paper's caption.</b> {}</div><div><b>Ours.</b> ", esc(pc))?;
        }
        let mut keys = String::new();
        let mut sources = String::new();
        for (name, panel) in c.panels.iter().filter(|(n, _)| crate::config::is_panel_of(n, fig)) {
            write!(h, "<b>{}</b> {} ", &name[fig.len()..], esc(&panel.caption))?;
            let json = dir.join(format!("{name}.json"));
            if json.exists() {
                let v = PanelFile::read(&json)?;
                keys.push_str(&key_rows(name, &v));
                write!(sources, "<li><b>{name}</b>: {}</li>", source_line(&v))?;
            }
        }
        if paper_caption.is_some() {
            h.push_str("</div></div>");
        }
        let key = key_of(node);
        write!(
            h,
            "</figcaption></figure><table><tr><th>panel</th><th>key number</th><th>value ± half-width</th><th>unit</th><th>interval; runs</th></tr>{keys}</table><ul>{sources}</ul><p>composite cache key <code>{key}</code></p>"
        )?;
        // the evidence behind "stationary" in this figure: the drift figure of each scenario
        // its simulated panels run
        let mut scenarios: Vec<&str> = c
            .panels
            .iter()
            .filter(|(n, _)| crate::config::is_panel_of(n, fig))
            .filter_map(|(_, p)| p.scenario.as_deref())
            .collect();
        scenarios.sort();
        scenarios.dedup();
        for sc in scenarios.into_iter().filter(|sc| dir.join(format!("drift_{sc}.png")).exists()) {
            write!(
                h,
                "<figure><img src=\"drift_{sc}.png\" alt=\"drift_{sc}\"><figcaption>Stationarity evidence for figure {}: the drifting observables of every {} run (block means against time), where each run's stationary part begins, and whether the two starts differ.</figcaption></figure>",
                fig.trim_start_matches("fig"),
                esc(&sc.replace('_', " "))
            )?;
        }
    }
    Ok(())
}

/// The sweeps beyond the paper: the built ones with their verdict and figure, the others named.
fn sweep_section(
    h: &mut String,
    sweeps: &[crate::stages::verdicts_file::SweepOutcome],
    dir: &std::path::Path,
) -> Result<()> {
    // beyond the paper
    h.push_str("<h2>Beyond the paper: sweeps</h2>");
    // a sweep not in this cache is named once, not shown
    let unbuilt: Vec<&str> = sweeps.iter().filter(|s| !s.is_built()).map(|s| s.sweep()).collect();
    if !unbuilt.is_empty() {
        write!(
            h,
            "<p>Targets of their own, priced by <code>episcale build -n &lt;target&gt;</code>: {}.</p>",
            esc(&unbuilt.join(", "))
        )?;
    }
    for s in sweeps.iter().filter(|s| s.is_built()) {
        let name = s.sweep();
        write!(
            h,
            "<p><b>{}</b>: <span class=\"ok\">{}</span>. {}</p>",
            esc(name),
            esc(s.verdict_name()),
            esc(s.why())
        )?;
        if dir.join(format!("{name}.png")).exists() {
            write!(h, "<figure><img src=\"{name}.png\" alt=\"{name}\"></figure>")?;
        }
    }
    Ok(())
}

/// The speed-accuracy studies that are built, each as its table and figure.
fn study_section(h: &mut String, p: &Plan, loaded: &crate::config::Loaded, dir: &std::path::PathBuf) -> Result<()> {
    let c = &loaded.config;
    h.push_str("<h2>Speed-accuracy studies</h2><p>Targets of their own, never part of <code>all</code>. Each compares its settings with the reference paper.toml declares, in units of the seed-to-seed uncertainty (z); cost is the planned cell-node updates (the runs' measured seconds are in their cache manifests). The preset's own setting is marked <b>chosen</b>; paper.toml's comments say why it was chosen.</p>");
    let mut missing: Vec<String> = Vec::new();
    for name in p.studies.keys().filter(|n| n.starts_with("study-")) {
        // studies pin their numerics: built under any preset, they may sit in the default folder
        let found = [dir.clone(), loaded.resolve(&c.figures_dir)]
            .into_iter()
            .find(|d| d.join(format!("{name}.json")).exists() && d.join(format!("{name}.png")).exists());
        // a study not built for this preset is not shown (nothing here is "not built")
        let Some(at) = found else {
            missing.push(name.clone());
            continue;
        };
        let s: crate::summary::StudySummary = serde_json::from_slice(&std::fs::read(at.join(format!("{name}.json")))?)
            .with_context(|| format!("reading {}", at.join(format!("{name}.json")).display()))?;
        write!(
            h,
            "<h3>{name}: {}</h3><table><tr><th>setting</th><th>cell-node updates</th><th>stable</th><th>runs stationary</th><th>worst |z| (number)</th><th></th></tr>",
            esc(&s.param)
        )?;
        for r in &s.rows {
            let worst = r
                .worst_z()
                .map(|(z, k)| format!("{z:.2} ({})", k.label(s.d_small, s.d_large)))
                .unwrap_or_else(|| "-".into());
            let mut role = Vec::new();
            if r.value == s.reference {
                role.push("reference");
            }
            if Some(r.value) == s.chosen {
                role.push("<b>chosen</b>");
            }
            write!(
                h,
                "<tr><td>{}</td><td>{:.3e}</td><td>{}</td><td>{} of {}</td><td>{}</td><td>{}</td></tr>",
                r.value,
                r.cell_node_updates,
                if r.stable { "yes" } else { "<span class=\"open\">no</span>" },
                r.stationary_runs,
                r.runs,
                esc(&worst),
                role.join(", ")
            )?;
        }
        // a preset's report sits one folder below the default figures (figures/<preset>/)
        let rel = if at == *dir { format!("{name}.png") } else { format!("../{name}.png") };
        write!(h, "</table><figure><img src=\"{rel}\" alt=\"{name}\"></figure>")?;
    }
    if !missing.is_empty() {
        write!(
            h,
            "<p>{} are built and shown under the verdict preset (<code>episcale build study-dt --preset verdict</code>).</p>",
            esc(&missing.join(", "))
        )?;
    }
    Ok(())
}

pub fn report(cfg: &ConfigArgs, jobs: usize) -> Result<i32> {
    let loaded = load(cfg)?;
    build(&crate::cli::BuildArgs::of(&["all"], cfg).jobs(jobs))?;
    let mut rows = verdict_rows(&loaded, jobs, cfg.quiet)?;
    // the rules' calibration against their nulls; a rule that fails it decides nothing
    let cal = super::check::calibration_rows(&loaded, jobs, cfg.quiet)?;
    super::apply_calibration(&mut rows, &cal);
    let sweeps = sweep_verdicts(&loaded)?;
    let p = plan(&loaded)?;
    let store = store_of(&loaded);
    let registry = crate::stages::registry();
    let engine = Engine { graph: &p.graph, registry: &registry, store: &store };
    let dir = figures_dir_of(&loaded);
    let c = &loaded.config;
    // every panel's and composite's cache key, from one pass over their stages
    let roots: Vec<NodeIx> = p.panels.values().chain(p.composites.values()).copied().collect();
    let keys: BTreeMap<NodeIx, String> = engine
        .explain(&roots)?
        .into_iter()
        .filter_map(|(i, f)| match f {
            Freshness::Fresh(k) => Some((i, k.short().to_string())),
            Freshness::Dirty(_) => None,
        })
        .collect();
    let key_of = |n: NodeIx| keys.get(&n).cloned().unwrap_or_else(|| "not built".into());
    let recipes: BTreeMap<NodeIx, String> =
        engine.recipes(&roots)?.into_iter().map(|(i, k)| (i, k.short().to_string())).collect();
    let (version, config_name) = provenance(&loaded.path);
    let mut h = String::new();
    write!(
        h,
        "<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>episcale report ({p})</title><style>{STYLE}</style></head><body>\
         <h1>Density-velocity relation is scale-dependent: the reproduction</h1>\
         <p>episcale {v} (commit {version}), preset <code>{p}</code>, {path}. Every simulated number uses only the stationary part of its runs; \
         a verdict comes from a 95 % Student-t interval over independent runs.</p>",
        p = esc(&loaded.preset),
        v = env!("CARGO_PKG_VERSION"),
        path = esc(&config_name)
    )?;
    verdict_tables(&mut h, &mut rows, c, &dir)?;
    calibration_table(&mut h, &cal)?;
    figure_sections(&mut h, &p, c, &dir, &key_of)?;
    sweep_section(&mut h, &sweeps, &dir)?;
    study_section(&mut h, &p, &loaded, &dir)?;
    // the graph and provenance
    write!(h, "<h2>What was built</h2><p>Stage kinds of <code>all</code> (count of stages; an edge: one kind feeds the other). <code>episcale dag all --format dot</code> prints every stage.</p>{}", dag_svg(&p, "all")?)?;
    h.push_str("<h2>Provenance</h2><table><tr><th>target</th><th>cache key (its inputs' contents)</th><th>recipe (code version and parameters; <code>episcale report --check</code>)</th></tr>");
    for (name, &node) in p.panels.iter().chain(&p.composites) {
        let key = key_of(node);
        let recipe = recipes.get(&node).map(String::as_str).unwrap_or("?");
        write!(h, "<tr><td>{name}</td><td><code>{key}</code></td><td><code>{recipe}</code></td></tr>")?;
    }
    h.push_str("</table><h3>Data sets</h3><ul>");
    for (name, ds) in &c.datasets {
        write!(h, "<li><code>{name}</code>: {} (licence: {})</li>", esc(&ds.description), esc(&ds.licence))?;
    }
    h.push_str("</ul></body></html>\n");
    let path = dir.join("report.html");
    crate::pipeline::store::write_atomic(&path, h.as_bytes()).with_context(|| format!("writing {}", path.display()))?;
    println!("report: {}", path.display());
    Ok(0)
}
