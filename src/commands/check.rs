//! `episcale check`: the verdict of every claim from the built panels, the calibration of
//! the rules against their nulls, and their tables (terminal, README, verdicts.json).

use super::{figures_dir_of, load, store_of};
use crate::cli::ConfigArgs;
use crate::config::{self, Loaded};
use crate::pipeline::{BuildOptions, Engine, Freshness, Store, Ui};
use crate::plan::plan;
use crate::stages;
use anyhow::{bail, Context, Result};
use serde_json::json;
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// What the verdicts read of a built panel (its replicates and key numbers), and its box sizes
/// in words.
pub fn read_view(
    store: &Store,
    key: &crate::pipeline::CacheKey,
    panel: &str,
) -> Result<(crate::claims::PanelView, String)> {
    let summary = {
        let _reading = store.read_lock(key)?;
        stages::panel_file::PanelFile::read(&store.out_dir(key).join(format!("{panel}.json")))?
    };
    let boxes = match summary.source.simulation() {
        Some(s) => match &s.sizes {
            Some(sizes) => sizes.iter().map(|x| x.to_string()).collect::<Vec<_>>().join(", "),
            None => s.box_size.to_string(),
        },
        None => "field of view".into(),
    };
    Ok((summary.view(), boxes))
}

/// The verdict of every claim of paper.toml on this preset, with the simulation cost behind
/// each (CPU seconds of the simulate stages its panels read, from the cache manifests:
/// informative, in no key). Builds what the claims need.
pub fn verdict_rows(loaded: &Loaded, jobs: usize, quiet: bool) -> Result<Vec<(crate::claims::VerdictRow, f64)>> {
    use crate::pipeline::Freshness;
    let plan = plan(loaded)?;
    let store = store_of(loaded);
    let registry = stages::registry();
    let engine = Engine { graph: &plan.graph, registry: &registry, store: &store };
    let ui = Ui::new(quiet);
    let mut views: BTreeMap<String, crate::claims::PanelView> = BTreeMap::new();
    let mut sim_cost: BTreeMap<String, BTreeMap<String, f64>> = BTreeMap::new();
    let mut box_of: BTreeMap<String, String> = BTreeMap::new();
    let needed: BTreeSet<&str> = loaded.config.claims.values().flat_map(|c| c.panels()).collect();
    // a panel that fails to build fails alone: its claims say so, the others are decided
    let mut failed: BTreeMap<String, String> = BTreeMap::new();
    for panel in needed {
        let Some(&r) = plan.panels.get(panel) else { continue };
        let rep =
            match engine.build(&[r], &BuildOptions { jobs, force: false, only_roots: false, keep_going: false }, &ui) {
                Ok(rep) => rep,
                Err(e) => {
                    ui.line(&format!("panel `{panel}` failed: {e:#}"));
                    failed.insert(panel.to_string(), format!("{e:#}"));
                    continue;
                }
            };
        let (view, boxes) = read_view(&store, &rep.roots[0].key, panel)?;
        box_of.insert(panel.to_string(), boxes);
        views.insert(panel.to_string(), view);
        let mut costs = BTreeMap::new();
        for (i, f) in engine.explain(&[r])? {
            let node = &plan.graph.nodes[i];
            if let (Freshness::Fresh(k), "simulate") = (&f, node.stage) {
                let cpu = store.manifest(k).and_then(|m| m.cpu_seconds).unwrap_or(0.0);
                costs.insert(node.name.clone(), cpu);
            }
        }
        sim_cost.insert(panel.to_string(), costs);
    }
    let rows = crate::claims::evaluate_all(&loaded.config.claims, &|p: &str| views.get(p).cloned());
    let mut out = Vec::new();
    for (name, c) in &loaded.config.claims {
        let broken = c.panels().into_iter().find_map(|p| failed.get(p).map(|e| (p, e)));
        let row = match (broken, rows.iter().find(|r| &r.claim == name)) {
            (Some((p, e)), _) => crate::claims::failed_row(name, c, &format!("panel `{p}` failed to build: {e}")),
            (None, Some(r)) => r.clone(),
            (None, None) => crate::claims::failed_row(name, c, "a panel it reads is not available on this preset"),
        };
        let mut runs: BTreeMap<&String, f64> = BTreeMap::new();
        for p in c.panels() {
            for (k, v) in sim_cost.get(p).into_iter().flatten() {
                runs.insert(k, *v);
            }
        }
        let mut row = row;
        let mut bx: Vec<String> = c.panels().iter().filter_map(|p| box_of.get(*p).cloned()).collect();
        bx.dedup();
        row.box_label = bx.join(" / ");
        out.push((row, runs.values().sum()));
    }
    Ok(out)
}

fn fmt_est(e: &Option<crate::analysis::verdict::Estimate>) -> String {
    match e {
        Some(e) => match (e.mean, e.half_width) {
            (Some(m), Some(h)) => format!("{m:.3} ± {h:.3}"),
            (Some(m), None) => format!("{m:.3}"),
            _ => "none".into(),
        },
        None => "-".into(),
    }
}

/// An estimate as `mean ± 95 % half-width (n)`.
pub(crate) fn fmt_start(e: &crate::analysis::verdict::Estimate) -> String {
    match (e.mean, e.half_width) {
        (Some(m), Some(h)) => format!("{m:.3} ± {h:.3}"),
        (Some(m), None) => format!("{m:.3}"),
        _ => "-".into(),
    }
}

/// The verdict table as Markdown (README) or aligned text (terminal): per claim the paper's
/// value, the estimate per start and the stratified one (95 % intervals over runs), n, whether
/// the starts agree within the declared margin, the verdict, the verdict under Holm's
/// correction over the claim family, and the runs that 80 % power would need.
pub fn verdict_table(rows: &[(crate::claims::VerdictRow, f64)], markdown: bool) -> String {
    let mut s = String::new();
    // the two start columns: the starts the rows were decided on, in order (lattice and
    // random where the rows name fewer)
    let mut starts: Vec<&str> = Vec::new();
    for p in rows.iter().flat_map(|(r, _)| &r.per_start) {
        if !starts.contains(&p.start.as_str()) && starts.len() < 2 {
            starts.push(&p.start);
        }
    }
    for d in ["lattice", "random"] {
        if starts.len() < 2 && !starts.contains(&d) {
            starts.push(d);
        }
    }
    let (c0, c1) = (format!("{} (95 % CI)", starts[0]), format!("{} (95 % CI)", starts[1]));
    let head = [
        "claim",
        "fig",
        "paper",
        c0.as_str(),
        c1.as_str(),
        "stratified (95 % CI)",
        "n (of)",
        "starts agree",
        "stationary from",
        "verdict",
        "Holm",
        "runs for 80 %",
    ];
    let cells: Vec<Vec<String>> = rows
        .iter()
        .map(|(r, _)| {
            let n = r.estimate.as_ref().map(|e| format!("{} ({})", e.n, e.n + e.missing)).unwrap_or("-".into());
            let start = |k: &str| {
                r.per_start.iter().find(|p| p.start == k).map(|p| fmt_start(&p.estimate)).unwrap_or("-".into())
            };
            let t = r
                .t_start_range
                .map(|t| format!("{:.0}-{:.0} of {:.0}", t[0], t[1], r.t_end.unwrap_or(0.0)))
                .unwrap_or("-".into());
            let verdict = if r.definition_dependent {
                format!("{} (definition-dependent)", r.verdict.as_str())
            } else {
                r.verdict.as_str().to_string()
            };
            vec![
                r.claim.clone(),
                r.figure.clone(),
                r.paper.clone(),
                start(starts[0]),
                start(starts[1]),
                fmt_est(&r.estimate),
                n,
                r.starts_agree.map(|a| if a { "yes" } else { "not shown" }.to_string()).unwrap_or("-".into()),
                t,
                verdict,
                r.holm.map(|h| h.as_str().to_string()).unwrap_or("-".into()),
                r.runs_needed.map(|n| n.to_string()).unwrap_or("-".into()),
            ]
        })
        .collect();
    if markdown {
        s += &format!("| {} |\n|{}\n", head.join(" | "), " --- |".repeat(head.len()));
        for c in &cells {
            s += &format!("| {} |\n", md_row(c));
        }
    } else {
        let w: Vec<usize> = (0..head.len())
            .map(|i| cells.iter().map(|c| c[i].chars().count()).chain([head[i].len()]).max().unwrap_or(0))
            .collect();
        let line = |c: &[String]| -> String {
            c.iter()
                .enumerate()
                .map(|(i, x)| format!("{x:<w$}", w = w[i]))
                .collect::<Vec<_>>()
                .join("  ")
                .trim_end()
                .to_string()
        };
        s += &line(&head.iter().map(|x| x.to_string()).collect::<Vec<_>>());
        s.push('\n');
        for c in &cells {
            s += &line(c);
            s.push('\n');
        }
    }
    s
}

/// Each claim's estimates per start and stratified against those of another verdicts.json:
/// the difference and its 90 % Welch interval (TOST at 5 %) against the claim's
/// starts_margin.
fn compare_verdicts(
    rows: &[(crate::claims::VerdictRow, f64)],
    claims: &BTreeMap<String, config::Claim>,
    other: &Path,
) -> Result<Vec<stages::verdicts_file::ComparisonRow>> {
    use crate::analysis::verdict::{difference_at, Estimate};
    use stages::verdicts_file::{ComparisonRow, Equivalence};
    let theirs = stages::verdicts_file::VerdictsFile::read(other)?;
    let mut out = Vec::new();
    let r4 = |x: f64| crate::stages::sig(x, 4);
    for (r, _) in rows {
        let Some(t) = theirs.row(&r.claim) else { continue };
        let margin = claims.get(&r.claim).and_then(|c| c.starts_margin);
        let mut pairs: Vec<(String, Estimate, Estimate)> = Vec::new();
        for p in &r.per_start {
            if let Some(q) = t.per_start.iter().find(|q| q.start == p.start) {
                pairs.push((p.start.clone(), p.estimate.clone(), q.estimate.clone()));
            }
        }
        if let (Some(a), Some(b)) = (&r.estimate, &t.estimate) {
            pairs.push(("stratified".into(), a.clone(), b.clone()));
        }
        for (start, a, b) in pairs {
            let d = difference_at(&a, &b, 0.10);
            let m = margin.unwrap_or(f64::NAN);
            let equivalent = match d {
                Some((_, lo, hi)) if lo >= -m && hi <= m => Equivalence::Equivalent,
                Some((_, lo, hi)) if lo > m || hi < -m => Equivalence::Different,
                Some(_) => Equivalence::NotShown,
                None => Equivalence::NoInterval,
            };
            out.push(ComparisonRow {
                claim: r.claim.clone(),
                start,
                ours: a.mean.map(r4),
                theirs: b.mean.map(r4),
                n: [a.n, b.n],
                difference: d.map(|x| r4(x.0)),
                lo: d.map(|x| r4(x.1)),
                hi: d.map(|x| r4(x.2)),
                margin,
                equivalent,
            });
        }
    }
    Ok(out)
}

/// Every row's verdict under the calibration of its rule ([`crate::calibration::apply`]).
pub fn apply_calibration(rows: &mut [(crate::claims::VerdictRow, f64)], cal: &[crate::calibration::CalibrationRow]) {
    for (r, _) in rows.iter_mut() {
        crate::calibration::apply(r, cal);
    }
}

/// A Markdown table row's cells, `|` escaped so a cell cannot split.
fn md_row(c: &[String]) -> String {
    c.iter().map(|x| x.replace('|', "\\|")).collect::<Vec<_>>().join(" | ")
}

pub use crate::stages::calibration::{DRAWS as CALIBRATION_DRAWS, SEED as CALIBRATION_SEED};

/// The calibration table of a preset's claims, from its `calibration` stage (built when it is
/// not cached: the same table the panels' and composites' marks are decided with).
pub fn calibration_rows(loaded: &Loaded, jobs: usize, quiet: bool) -> Result<Vec<crate::calibration::CalibrationRow>> {
    let plan = plan(loaded)?;
    let store = store_of(loaded);
    let registry = stages::registry();
    let engine = Engine { graph: &plan.graph, registry: &registry, store: &store };
    let rep = engine.build(
        &[plan.calibration],
        &BuildOptions { jobs, force: false, only_roots: false, keep_going: false },
        &Ui::new(quiet),
    )?;
    let key = &rep.roots[0].key;
    let _reading = store.read_lock(key)?;
    Ok(stages::calibration::CalibrationFile::read(&store.out_dir(key))?.rows)
}

/// The calibration table as Markdown or aligned text.
pub fn calibration_table(rows: &[crate::calibration::CalibrationRow], markdown: bool) -> String {
    let head =
        ["claim", "rule", "statistic", "null", "false verdict", "rate (nominal)", "alternative", "power", "calibrated"];
    let cells: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            vec![
                r.claim.clone(),
                r.rule.clone(),
                if r.current { "current".into() } else { "revised".into() },
                r.null.clone(),
                r.false_verdict.as_str().into(),
                format!("{:.3} ({:.3})", r.false_positive, r.nominal),
                if r.alternative.is_empty() { "-".into() } else { r.alternative.clone() },
                r.power.map(|p| format!("{p:.2}")).unwrap_or("-".into()),
                if r.calibrated { "yes".into() } else { "NO".into() },
            ]
        })
        .collect();
    let mut s = String::new();
    if markdown {
        s += &format!("| {} |\n|{}\n", head.join(" | "), " --- |".repeat(head.len()));
        for c in &cells {
            s += &format!("| {} |\n", md_row(c));
        }
    } else {
        for c in &cells {
            s += &format!(
                "  {}: {} [{}] under {}: {} {} ; power {} vs {}; calibrated {}\n",
                c[0], c[1], c[2], c[3], c[4], c[5], c[7], c[6], c[8]
            );
        }
    }
    s
}

pub fn check(cfg: &ConfigArgs, jobs: usize, markdown: bool, only: &[String], against: Option<&Path>) -> Result<i32> {
    use crate::analysis::verdict::Verdict;
    let mut loaded = load(cfg)?;
    if !only.is_empty() {
        let all = &loaded.config.claims;
        let mut keep: BTreeSet<String> = BTreeSet::new();
        let mut todo: Vec<String> = only.to_vec();
        while let Some(n) = todo.pop() {
            let Some(c) = all.get(&n) else {
                bail!(
                    "error in --claims: expected claims of [claims] ({}), found `{n}`",
                    all.keys().cloned().collect::<Vec<_>>().join(", ")
                );
            };
            if keep.insert(n) {
                todo.extend(c.requires.iter().cloned());
            }
        }
        loaded.config.claims.retain(|k, _| keep.contains(k));
    }
    let mut rows = verdict_rows(&loaded, jobs, cfg.quiet)?;
    // every rule calibrated against its null (Monte Carlo on synthetic inputs, fixed seed); a
    // claim whose rule fails its calibration decides nothing
    let cal = calibration_rows(&loaded, jobs, cfg.quiet)?;
    apply_calibration(&mut rows, &cal);
    println!(
        "episcale check: preset `{}` ({}); lengths in cell diameters; 95 % intervals over independent runs",
        loaded.preset,
        loaded.path.display()
    );
    print!("{}", verdict_table(&rows, markdown));
    println!();
    for (r, _) in &rows {
        println!("{} ({}): {}", r.claim, r.verdict.as_str(), r.reason);
        if let Some(t) = &r.to_resolve {
            println!("    to resolve: {t}");
        }
        for a in &r.alternatives {
            println!("    under {}: {} ({}) {}", a.label, a.verdict.as_str(), fmt_est(&a.estimate), a.reason);
        }
        for a in &r.revisions {
            println!(
                "    revised statistic {}: {} ({}); replaced because {}",
                a.statistic,
                a.verdict.as_str(),
                fmt_est(&a.estimate),
                a.note
            );
        }
    }
    let count = |v: Verdict| rows.iter().filter(|(r, _)| r.verdict == v).count();
    let failures = rows.iter().filter(|(r, _)| r.reason.starts_with("estimator failure")).count();
    println!(
        "{} reproduced, {} contradicted, {} unresolved of {} claims{}",
        count(Verdict::Reproduced),
        count(Verdict::Contradicted),
        count(Verdict::Unresolved),
        rows.len(),
        if failures > 0 { format!("; {failures} estimator failure(s)") } else { String::new() }
    );
    let sweeps = sweep_verdicts(&loaded)?;
    if !sweeps.is_empty() {
        println!("\nbeyond the paper (sweeps; `episcale build sweep-<name>` builds one, check does not):");
    }
    for s in &sweeps {
        println!("{} ({}): {}", s.sweep(), s.verdict_name(), s.why());
    }
    let dir = figures_dir_of(&loaded);
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    if let Some(other) = against {
        let cmp = compare_verdicts(&rows, &loaded.config.claims, other)?;
        println!("\nagainst {}:", other.display());
        let num = |x: Option<f64>| x.map(|v| v.to_string()).unwrap_or_else(|| "null".into());
        for c in &cmp {
            println!(
                "  {} [{}]: {} vs {}; difference {} (90 % [{}, {}]), margin ± {}: {}",
                c.claim,
                c.start,
                num(c.ours),
                num(c.theirs),
                num(c.difference),
                num(c.lo),
                num(c.hi),
                num(c.margin),
                c.equivalent.as_str()
            );
        }
        let file = stages::verdicts_file::ComparisonFile {
            against: other.display().to_string(),
            preset: loaded.preset.clone(),
            rows: cmp,
        };
        file.write(&dir.join("comparison.json"))?;
    }
    // committed output: no timings (the CPU seconds stay in the cache manifests)
    let file = stages::verdicts_file::VerdictsFile {
        preset: loaded.preset.clone(),
        verdicts: rows.iter().map(|(r, _)| stages::verdicts_file::VerdictEntry { row: r.clone() }).collect(),
        sweeps,
    };
    file.write(&dir.join("verdicts.json"))?;
    println!("\ncalibration of the rules against their nulls ({CALIBRATION_DRAWS} draws a row; docs/METHODS.md):");
    print!("{}", calibration_table(&cal, false));
    let path = dir.join("calibration.json");
    crate::pipeline::store::write_atomic(
        &path,
        serde_json::to_string_pretty(&json!({"draws": CALIBRATION_DRAWS, "seed": CALIBRATION_SEED, "rows": cal}))?
            .as_bytes(),
    )
    .with_context(|| format!("writing {}", path.display()))?;
    Ok(if count(Verdict::Contradicted) > 0 || failures > 0 { 1 } else { 0 })
}

/// The verdict of every sweep whose summary is built (a sweep costs hours, so `check` reports
/// it but does not run it); an unbuilt one says what it would cost.
pub fn sweep_verdicts(loaded: &Loaded) -> Result<Vec<stages::verdicts_file::SweepOutcome>> {
    use stages::verdicts_file::{NotBuilt, SweepOutcome};
    let plan = plan(loaded)?;
    let store = store_of(loaded);
    let registry = stages::registry();
    let engine = Engine { graph: &plan.graph, registry: &registry, store: &store };
    let mut out = Vec::new();
    for name in loaded.config.sweeps.keys() {
        let target = format!("sweep-{name}");
        let Some(ix) = plan.graph.find(&format!("sweep/{name}")) else { continue };
        let fresh = engine.explain(&[ix])?.into_iter().find(|(i, _)| *i == ix).map(|x| x.1);
        match fresh {
            Some(Freshness::Fresh(k)) => {
                let s = stages::sweep::read_summary(&store.out_dir(&k))?;
                out.push(SweepOutcome::Built {
                    sweep: target,
                    verdict: s.relation.verdict,
                    why: s.relation.why,
                    fit: s.relation.fit,
                    points_in_fit: s.relation_points.len(),
                    points: s.points.len(),
                });
            }
            _ => {
                // no cost in the file: it depends on the cache and the machine's timings, and a
                // committed file holds neither (`episcale build -n` prices it where it runs)
                let why = format!("not built (`episcale build -n {target}` prices it)");
                out.push(SweepOutcome::NotBuilt { sweep: target, verdict: NotBuilt::NotBuilt, why });
            }
        }
    }
    Ok(out)
}
