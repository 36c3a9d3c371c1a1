//! What each CLI command does. Returns the process exit code.

pub mod standalone;

pub mod arrest;
pub mod bracket;
pub mod decide;
pub mod readme;
pub mod relaxation;
pub mod report;

use crate::cli::{ConfigArgs, Executor, SimulateArgs};
use crate::config::{self, Loaded};
use crate::pipeline::slurm;
use crate::pipeline::{exec_stage, BuildOptions, Engine, Freshness, NodeIx, Store, Ui};
use crate::plan::plan;
use crate::stages::StageId;
use crate::stages::{self, write_json};
use anyhow::{bail, Context, Result};
use serde_json::json;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

pub(crate) fn load(cfg: &ConfigArgs) -> Result<Loaded> {
    // (slurm.batch and slurm.resources are checked against the stage kinds there)
    Ok(config::load(&cfg.config, cfg.preset.as_deref(), &cfg.sets)?)
}

/// Where a preset's figures go: `figures_dir` for the file's default preset, and
/// `figures_dir/<preset>/` for every other one, so that no preset overwrites another's.
pub fn figures_dir_of(l: &Loaded) -> PathBuf {
    let base = l.resolve(&l.config.figures_dir);
    if l.preset == l.config.default_preset {
        base
    } else {
        base.join(&l.preset)
    }
}

pub(crate) fn store_of(l: &Loaded) -> Store {
    Store::new(l.resolve(&l.config.cache_dir))
}

/// Copy a built panel's files into figures/ atomically (only files whose bytes changed).
fn export(store: &Store, panel: &str, figures: &Path, key: &crate::pipeline::CacheKey) -> Result<Vec<PathBuf>> {
    let _reading = store.read_lock(key)?;
    let dir = store.out_dir(key);
    let mut out = Vec::new();
    for ext in ["png", "svg", "pdf", "json", "parquet"] {
        let src = dir.join(format!("{panel}.{ext}"));
        if !src.exists() {
            continue;
        }
        let bytes = std::fs::read(&src)?;
        let dst = figures.join(format!("{panel}.{ext}"));
        if std::fs::read(&dst).ok().as_deref() != Some(&bytes[..]) {
            crate::pipeline::store::write_atomic(&dst, &bytes)?;
        }
        out.push(dst);
    }
    Ok(out)
}

pub fn build(a: &crate::cli::BuildArgs) -> Result<i32> {
    let crate::cli::BuildArgs { targets, cfg, dry_run, force, jobs, executor, detach } = a;
    let (dry_run, force, jobs, executor, detach) = (*dry_run, *force, *jobs, *executor, *detach);
    if detach && executor != Executor::Slurm {
        bail!("error in --detach: expected it with --executor slurm (a local build cannot return before it ends)");
    }
    let loaded = load(cfg)?;
    let plan = plan(&loaded)?;
    let store = store_of(&loaded);
    let registry = stages::registry();
    let ui = Ui::new(cfg.quiet);
    let mut roots: Vec<(String, NodeIx)> = Vec::new();
    let mut skipped = Vec::new();
    for t in targets {
        for r in plan.resolve(t)? {
            if !roots.contains(&r) {
                roots.push(r);
            }
        }
        skipped.extend(plan.unavailable_in(t));
    }
    let engine = Engine { graph: &plan.graph, registry: &registry, store: &store };
    let ix: Vec<NodeIx> = roots.iter().map(|r| r.1).collect();
    if roots.iter().any(|(t, _)| t.starts_with("sweep-")) {
        // a sweep says what it costs before it runs
        println!("{}", simulation_cost(&engine, &ix, &simulation_rate(&engine, &store, &ix)?)?);
    }
    if dry_run {
        let ex = engine.explain(&ix)?;
        let mut n = 0;
        for (i, f) in &ex {
            if let Freshness::Dirty(reasons) = f {
                n += 1;
                println!(
                    "would run {}: {}",
                    plan.graph.nodes[*i].name,
                    reasons.iter().map(|r| r.to_string()).collect::<Vec<_>>().join("; ")
                );
            }
        }
        println!("{n} of {} stages would run (preset `{}`)", ex.len(), loaded.preset);
        if executor == Executor::Slurm {
            // what the cluster would be asked for, and what the runs cost
            let rate = simulation_rate(&engine, &store, &ix)?;
            println!("{}", simulation_cost(&engine, &ix, &rate)?);
            for line in slurm_requests(&engine, &ix, &loaded.config.slurm, rate.0)? {
                println!("{line}");
            }
        }
        return Ok(0);
    }
    let t0 = std::time::Instant::now();
    if executor == Executor::Slurm {
        if force {
            bail!("--force is not supported with --executor slurm (run `episcale gc` or change a parameter)");
        }
        slurm::build(&engine, &ix, &loaded.config.slurm, &slurm::default_exe()?, detach, &ui)?;
        if detach {
            return Ok(0);
        }
    }
    let report = engine.build(&ix, &BuildOptions { jobs, force, only_roots: false, keep_going: true }, &ui)?;
    let figures = figures_dir_of(&loaded);
    let mut written = Vec::new();
    let mut removed = Vec::new();
    for (panel, i) in &roots {
        match report.built.get(i) {
            Some(m) => written.extend(export(&store, panel, &figures, &m.key)?),
            // a target that did not build leaves no earlier output looking current
            None => removed.extend(unexport(panel, &figures)?),
        }
    }
    for (p, _) in &skipped {
        removed.extend(unexport(p, &figures)?);
    }
    eprintln!(
        "preset `{}`: ran {} stage(s), reused {}, in {:.2} s; {} figure file(s) in {}",
        loaded.preset,
        report.ran.len(),
        report.reused.len(),
        t0.elapsed().as_secs_f64(),
        written.len(),
        figures.display()
    );
    for (p, why) in skipped {
        eprintln!("not built: {p}: {why}");
    }
    for (node, e) in &report.failed {
        eprintln!("failed: stage `{node}`: {e}");
    }
    if !report.blocked.is_empty() {
        eprintln!("not run (an input failed): {}", report.blocked.join(", "));
    }
    for f in &removed {
        eprintln!("removed the earlier {} (its target did not build)", f.display());
    }
    Ok(if report.failed.is_empty() { 0 } else { 1 })
}

/// Remove a target's exported files from the figures folder (what `export` writes).
fn unexport(panel: &str, figures: &Path) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for ext in ["png", "svg", "pdf", "json", "parquet"] {
        let f = figures.join(format!("{panel}.{ext}"));
        if f.is_file() {
            std::fs::remove_file(&f).with_context(|| format!("removing the stale {}", f.display()))?;
            out.push(f);
        }
    }
    Ok(out)
}

/// Per stage kind to run: the stages, the Slurm tasks holding them (from the arrays the
/// executor would submit: batched kinds `batch_size` a task, per DAG level), the resources
/// each task asks for, and for simulations the peak memory a run is estimated to need.
/// A simulation's wall time is estimated from `rate` (cell-node updates per CPU-second) on its
/// task's cpus, and a run that would outlast its class's time limit is named.
fn slurm_requests(engine: &Engine, roots: &[NodeIx], cfg: &config::SlurmCfg, rate: f64) -> Result<Vec<String>> {
    let (_, arrays) = slurm::arrays(engine, roots, cfg)?;
    // kind -> (stages, tasks holding one, resource class, peak memory of a run)
    let mut kinds: BTreeMap<&str, (usize, usize, &str, u64)> = BTreeMap::new();
    // the longest simulation: its wall hours on its task's cpus, and its class
    let mut longest: Option<(f64, &str)> = None;
    for a in &arrays {
        let cpus = cfg.resources[&a.class].cpus;
        for task in &a.tasks {
            let mut in_task = BTreeSet::new();
            for &i in task {
                let node = &engine.graph.nodes[i];
                let mem = if node.stage == StageId::Simulate.as_str() {
                    let spec: crate::model::run::RunSpec = serde_json::from_value(node.params.clone())?;
                    let hours = spec.cell_node_updates() / rate / cpus as f64 / 3600.0;
                    if longest.is_none_or(|l| hours > l.0) {
                        longest = Some((hours, a.class.as_str()));
                    }
                    crate::model::run::memory_estimate(&spec, cpus).unwrap_or(u64::MAX)
                } else {
                    0
                };
                let e = kinds.entry(node.stage).or_insert((0, 0, a.class.as_str(), 0));
                e.0 += 1;
                e.1 += usize::from(in_task.insert(node.stage));
                e.3 = e.3.max(mem);
            }
        }
    }
    Ok(kinds
        .iter()
        .map(|(kind, (n, tasks, class, mem))| {
            let r = &cfg.resources[*class];
            let peak = if *mem > 0 {
                format!("; peak memory estimate per run {:.2} GiB", *mem as f64 / (1u64 << 30) as f64)
            } else {
                String::new()
            };
            format!(
                "slurm: {kind}: {n} stage(s) in {tasks} task(s) of {} cpus, mem {}, time {}{peak}",
                r.cpus, r.mem, r.time
            )
        })
        .chain(longest.and_then(|(hours, class)| {
            let r = &cfg.resources[class];
            let limit = slurm_hours(&r.time)?;
            (hours > limit).then(|| {
                format!(
                    "slurm: the longest simulation needs about {hours:.1} h on {} cpus (at the rate above, perfect scaling), beyond its time limit {}: raise slurm.resources.{class}.time or .cpus",
                    r.cpus, r.time
                )
            })
        }))
        .collect())
}

/// Hours of a Slurm time limit ("MM", "MM:SS", "HH:MM:SS", "D-HH", "D-HH:MM", "D-HH:MM:SS");
/// None when it is none of these.
pub fn slurm_hours(t: &str) -> Option<f64> {
    let (days, rest) = match t.split_once('-') {
        Some((d, r)) => (d.parse::<f64>().ok()?, Some(r)),
        None => (0.0, None),
    };
    let nums = |s: &str| s.split(':').map(|x| x.parse::<f64>().ok()).collect::<Option<Vec<f64>>>();
    let h = match rest {
        // with days: hours first
        Some(r) => match nums(r)?.as_slice() {
            [h] => *h,
            [h, m] => h + m / 60.0,
            [h, m, s] => h + m / 60.0 + s / 3600.0,
            _ => return None,
        },
        None => match nums(t)?.as_slice() {
            [m] => m / 60.0,
            [m, s] => m / 60.0 + s / 3600.0,
            [h, m, s] => h + m / 60.0 + s / 3600.0,
            _ => return None,
        },
    };
    Some(days * 24.0 + h)
}

/// Cell-node updates per CPU-second of the cached simulations behind `roots` (their median,
/// from the manifests' CPU seconds), and where the figure comes from.
pub fn simulation_rate(engine: &Engine, store: &Store, roots: &[NodeIx]) -> Result<(f64, String)> {
    // the target's simulations, with their cache keys where cached
    let mut own = Vec::new();
    for (i, f) in engine.explain(roots)? {
        let node = &engine.graph.nodes[i];
        if StageId::parse(node.stage).is_some_and(StageId::simulates) {
            let spec: crate::model::run::RunSpec = serde_json::from_value(node.params.clone())?;
            own.push((
                spec,
                match f {
                    Freshness::Fresh(k) => Some(k),
                    Freshness::Dirty(_) => None,
                },
            ));
        }
    }
    let cpu_of = |k: &crate::pipeline::CacheKey| store.manifest(k).and_then(|m| m.cpu_seconds).filter(|c| *c > 0.0);
    let rates: Vec<f64> =
        own.iter().filter_map(|(spec, k)| Some(spec.cell_node_updates() / cpu_of(k.as_ref()?)?)).collect();
    if let Some((r, n)) = median(rates) {
        return Ok((r, format!("median of {n} cached runs of this target")));
    }
    // none of the target's own: the cached runs of its boxes and margins (the rate per node
    // depends on the box through the memory traffic, docs/PERFORMANCE.md)
    let shapes: BTreeSet<(usize, usize)> = own.iter().map(|(s, _)| (s.numerics.box_size, s.numerics.margin)).collect();
    let rates: Vec<f64> = store
        .entry_keys()
        .iter()
        .filter_map(|k| {
            let cpu = cpu_of(k)?;
            let spec = store.load_spec(&k.0).ok().filter(|s| s.stage == StageId::Simulate.as_str())?;
            let spec: crate::model::run::RunSpec = serde_json::from_value(spec.params).ok()?;
            shapes.contains(&(spec.numerics.box_size, spec.numerics.margin)).then(|| spec.cell_node_updates() / cpu)
        })
        .collect();
    Ok(match median(rates) {
        Some((r, n)) => (r, format!("median of {n} cached runs of the same box and margin")),
        // no cached run to measure from: 60 M cell-node updates per CPU-second, a 2-core
        // machine's quick-build figure (docs/PERFORMANCE.md)
        None => (60e6, "assumed (no cached run of this box to measure from)".to_string()),
    })
}

/// The (upper) median of some rates, and how many they are.
fn median(mut v: Vec<f64>) -> Option<(f64, usize)> {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).map(|m| (*m, v.len()))
}

/// What the simulations behind `roots` cost: runs cached and to run, their cell-node updates,
/// and the time to expect at `rate` ([`simulation_rate`]: what the cached runs measured, with
/// where it comes from; informative, in no key).
pub fn simulation_cost(engine: &Engine, roots: &[NodeIx], (rate, source): &(f64, String)) -> Result<String> {
    let ex = engine.explain(roots)?;
    let (mut cached, mut todo, mut todo_updates) = (0usize, 0usize, 0.0f64);
    for (i, f) in &ex {
        let node = &engine.graph.nodes[*i];
        if !StageId::parse(node.stage).is_some_and(StageId::simulates) {
            continue;
        }
        let spec: crate::model::run::RunSpec = serde_json::from_value(node.params.clone())?;
        match f {
            Freshness::Fresh(_) => cached += 1,
            Freshness::Dirty(_) => {
                todo += 1;
                todo_updates += spec.cell_node_updates();
            }
        }
    }
    let cores = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1) as f64;
    let cpu_h = todo_updates / rate / 3600.0;
    Ok(format!(
        "cost: {} simulation(s), {cached} cached, {todo} to run: {:.3e} cell-node updates, {:.1} CPU-hours at {:.0} M updates per CPU-second ({source}), about {:.1} h on {cores} cores",
        cached + todo,
        todo_updates,
        cpu_h,
        rate / 1e6,
        cpu_h / cores
    ))
}

pub fn list(cfg: &ConfigArgs) -> Result<i32> {
    let loaded = load(cfg)?;
    let plan = plan(&loaded)?;
    let store = store_of(&loaded);
    let registry = stages::registry();
    let engine = Engine { graph: &plan.graph, registry: &registry, store: &store };
    println!("preset `{}` ({})", loaded.preset, loaded.path.display());
    println!("{:<8} {:<20} {:<7} stages", "target", "kind", "state");
    for (name, &r) in &plan.panels {
        let ex = engine.explain(&[r])?;
        let fresh = ex.iter().filter(|x| matches!(x.1, Freshness::Fresh(_))).count();
        let mut kinds: BTreeMap<&str, usize> = BTreeMap::new();
        for (i, _) in &ex {
            *kinds.entry(plan.graph.nodes[*i].stage).or_default() += 1;
        }
        let ks: Vec<String> =
            kinds.iter().map(|(k, n)| if *n > 1 { format!("{k} x{n}") } else { k.to_string() }).collect();
        let state =
            if fresh == ex.len() { "fresh".to_string() } else { format!("stale ({}/{} fresh)", fresh, ex.len()) };
        let kind = serde_json::to_value(loaded.config.panels[name].kind)?;
        println!("{:<8} {:<20} {:<7} {}", name, kind.as_str().unwrap_or(""), state, ks.join(", "));
    }
    for (p, why) in &plan.unavailable {
        println!("{:<8} {:<20} {:<7} {}", p, "-", "n/a", why);
    }
    println!(
        "figures: fig1 .. fig5 build their panels and the lettered composite ({}); `all` builds every available panel and composite",
        plan.composites.keys().cloned().collect::<Vec<_>>().join(", ")
    );
    if !plan.studies.is_empty() {
        println!("studies (not in `all`): {}", plan.studies.keys().cloned().collect::<Vec<_>>().join(", "));
    }
    println!("stage kinds: {}", registry.ids().collect::<Vec<_>>().join(", "));
    Ok(0)
}

/// The `explain` text of a target (also snapshot-tested).
pub fn explain_text(loaded: &Loaded, target: &str) -> Result<String> {
    let plan = plan(loaded)?;
    let store = store_of(loaded);
    let registry = stages::registry();
    let engine = Engine { graph: &plan.graph, registry: &registry, store: &store };
    let roots = plan.resolve(target)?;
    let ix: Vec<NodeIx> = roots.iter().map(|r| r.1).collect();
    let mut s = format!("{target} (preset `{}`)\n", loaded.preset);
    for (i, f) in engine.explain(&ix)? {
        let name = &plan.graph.nodes[i].name;
        match f {
            Freshness::Fresh(k) => s.push_str(&format!("  fresh  {name} ({})\n", k.short())),
            Freshness::Dirty(r) => s.push_str(&format!(
                "  stale  {name}: {}\n",
                r.iter().map(|x| x.to_string()).collect::<Vec<_>>().join("; ")
            )),
        }
    }
    for (p, why) in plan.unavailable_in(target) {
        s.push_str(&format!("  n/a    {p}: {why}\n"));
    }
    Ok(s)
}

pub fn explain(target: &str, cfg: &ConfigArgs) -> Result<i32> {
    print!("{}", explain_text(&load(cfg)?, target)?);
    Ok(0)
}

/// Slurm task specs of queued jobs are kept this long.
const GC_SPEC_AGE: std::time::Duration = std::time::Duration::from_secs(7 * 24 * 3600);

fn age_of(p: &Path) -> std::time::Duration {
    std::fs::metadata(p)
        .and_then(|m| m.modified())
        .ok()
        .and_then(|t| t.elapsed().ok())
        .unwrap_or(std::time::Duration::ZERO)
}

/// Entries, work folders and Slurm specs younger than `min_age` are never collected (a build
/// with other `--set` values may be about to consume them), nor any whose lock is held.
pub fn gc(cfg: &ConfigArgs, dry_run: bool, min_age: std::time::Duration) -> Result<i32> {
    if cfg.preset.is_some() {
        bail!("error in --preset: `gc` keeps what every preset of paper.toml reaches, so it takes no --preset");
    }
    let base = load(cfg)?;
    let store = store_of(&base);
    let registry = stages::registry();
    // the entries to judge are listed before the reachable set is computed: an entry a
    // running build commits after this line is never judged (listed after, it would be
    // missing from a reachable set computed before it existed, and removed)
    let listed = store.entry_keys();
    let mut keep: BTreeSet<String> = BTreeSet::new();
    let presets: Vec<String> = base.config.presets.keys().cloned().collect();
    for p in presets {
        let l = config::load(&cfg.config, Some(&p), &cfg.sets)
            .with_context(|| format!("under preset `{p}` (gc keeps what every preset reaches)"))?;
        let plan = plan(&l)?;
        let engine = Engine { graph: &plan.graph, registry: &registry, store: &store };
        // every target: panels and studies (and whatever else the plan names)
        let roots: Vec<NodeIx> =
            plan.panels.values().chain(plan.composites.values()).chain(plan.studies.values()).copied().collect();
        for (_, f) in engine.explain(&roots)? {
            if let Freshness::Fresh(k) = f {
                keep.insert(k.0);
            }
        }
    }
    let (mut removed, mut spared) = (0, 0);
    for k in listed {
        if keep.contains(&k.0) {
            continue;
        }
        let dir = store.entry_dir(&k);
        if age_of(&dir.join("manifest.json")) < min_age || store.lock_held(&k.0) {
            spared += 1;
            continue;
        }
        // an entry some process reads (or a build planned to) is spared
        let Some(_x) = store.try_replace_lock(&k) else {
            spared += 1;
            continue;
        };
        removed += 1;
        if dry_run {
            println!("would remove {}", k.short());
        } else {
            store.remove(&k)?;
        }
    }
    // work folders of stages no process runs, and old specs
    let mut swept = 0;
    for (sub, min_age) in [("tmp", min_age), ("specs", GC_SPEC_AGE.max(min_age))] {
        let d = store.root.join(sub);
        let Ok(rd) = std::fs::read_dir(&d) else { continue };
        for e in rd.flatten() {
            let name = e.file_name().to_string_lossy().to_string();
            let short = name.trim_start_matches("trash-").split('-').next().unwrap_or("").to_string();
            let busy = sub == "tmp" && !name.starts_with("trash-") && store.lock_held(&short);
            if busy || age_of(&e.path()) < min_age {
                continue;
            }
            swept += 1;
            if !dry_run {
                let path = e.path();
                let r = if path.is_dir() { std::fs::remove_dir_all(&path) } else { std::fs::remove_file(&path) };
                match r {
                    // a trash folder's own process (or another gc) removed it, or part of it,
                    // first: it is gone, as sweeping wants
                    Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                    r => r.with_context(|| format!("removing {}", path.display()))?,
                }
            }
        }
    }
    println!(
        "{} {removed} unreachable entr{}; kept {}; spared {spared} unreachable but young or locked; {} {swept} stale work folder(s) or spec(s)",
        if dry_run { "would remove" } else { "removed" },
        if removed == 1 { "y" } else { "ies" },
        keep.len(),
        if dry_run { "would sweep" } else { "swept" },
    );
    Ok(0)
}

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
fn fmt_start(e: &crate::analysis::verdict::Estimate) -> String {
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

/// A claim whose current rule fails its calibration (its false-positive rate above nominal +
/// 3 binomial SE, or an estimator failure on synthetic data) is unresolved, whatever its data
/// say: the rule's level is not what it declares.
pub fn apply_calibration(rows: &mut [(crate::claims::VerdictRow, f64)], cal: &[crate::calibration::CalibrationRow]) {
    use crate::analysis::verdict::Verdict;
    for (r, _) in rows.iter_mut() {
        let Some(bad) = cal.iter().find(|c| c.claim == r.claim && c.current && !c.calibrated) else { continue };
        let why = format!(
            "its rule fails its calibration ({} under '{}': {:.3} against a nominal {:.3}, {} estimator failures)",
            bad.false_verdict.as_str(),
            bad.null,
            bad.false_positive,
            bad.nominal,
            bad.errors
        );
        if r.verdict != Verdict::Unresolved {
            r.reason = format!("{why}; the data alone would say {}: {}", r.verdict.as_str(), r.reason);
            r.verdict = Verdict::Unresolved;
        } else {
            r.reason = format!("{why}; {}", r.reason);
        }
        if r.holm.is_some() {
            r.holm = Some(Verdict::Unresolved);
        }
    }
}

/// A Markdown table row's cells, `|` escaped so a cell cannot split.
fn md_row(c: &[String]) -> String {
    c.iter().map(|x| x.replace('|', "\\|")).collect::<Vec<_>>().join(" | ")
}

/// Monte Carlo draws per calibration row, and its seed (the table is committed output).
pub const CALIBRATION_DRAWS: usize = 2000;
pub const CALIBRATION_SEED: u64 = 2029;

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
    let cal = crate::calibration::table(
        &loaded.config.claims,
        &crate::calibration::windows(&loaded.config),
        CALIBRATION_DRAWS,
        CALIBRATION_SEED,
    );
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

pub fn status(cfg: &ConfigArgs) -> Result<i32> {
    let loaded = load(cfg)?;
    print!("{}", slurm::status(&store_of(&loaded), &stages::registry())?);
    Ok(0)
}

pub fn exec_node(cache: &Path, plan: &str, tasks: &Path, index: usize) -> Result<i32> {
    slurm::exec_node(&Store::new(cache), &stages::registry(), plan, tasks, index)?;
    Ok(0)
}

pub fn exec(key: &str, cache: &Path) -> Result<i32> {
    if key.len() != 64 || !key.bytes().all(|b| b.is_ascii_hexdigit()) {
        bail!("error in KEY: expected a cache key (64 hex digits), found `{key}`");
    }
    let store = Store::new(cache);
    let (m, ran) = exec_stage(&store, &stages::registry(), key, &Ui::new(false))?;
    println!("{} {} ({})", if ran { "built" } else { "already built" }, m.node, m.key.short());
    Ok(0)
}

/// Remove the `.partial-PID` folders in `dir` whose process no longer runs (a killed
/// `episcale simulate`); where processes cannot be looked up (no /proc), none is removed.
fn remove_dead_partials(dir: &Path) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().to_string();
        let Some(pid) = name.strip_prefix(".partial-").and_then(|p| p.parse::<u32>().ok()) else { continue };
        let gone = Path::new("/proc/self").exists() && !Path::new(&format!("/proc/{pid}")).exists();
        if pid != std::process::id() && gone {
            std::fs::remove_dir_all(e.path()).ok();
        }
    }
}

pub fn simulate(a: &SimulateArgs) -> Result<i32> {
    use crate::model::Physics;
    let loaded = load(&a.cfg)?;
    let c = &loaded.config;
    let mut n = c.numerics.clone();
    if let Some(l) = a.box_size {
        n.box_size = l;
    }
    if let Some(dt) = a.dt {
        n.dt = dt;
    }
    if let Some(r) = a.relax {
        n.relax = r;
    }
    if let Some(t) = a.t_end {
        n.t_end = t;
    }
    for (flag, t) in [("--relax", n.relax), ("--t-end", n.t_end)] {
        if t > 0.0 && t < n.dt {
            bail!("error in {flag}: expected 0 or at least one step (dt = {}), found {t}", n.dt);
        }
    }
    let m = &c.model;
    let phys = Physics { zeta: a.zeta.unwrap_or(m.zeta), ..c.model };
    let cells = a.cells.unwrap_or_else(|| n.n_cells(phys.radius));
    if 2 * n.margin + 1 > n.box_size {
        bail!(
            "error in --box: the patch (2 margin + 1 = {}) must fit in the box, found {}",
            2 * n.margin + 1,
            n.box_size
        );
    }
    let mut spec = crate::plan::run_spec(phys, &n, a.seed);
    spec.numerics.cells = cells;
    let threads = a.threads.unwrap_or_else(|| std::thread::available_parallelism().map(|x| x.get()).unwrap_or(1));
    let mem = crate::model::run::memory_estimate(&spec, threads).unwrap_or(u64::MAX);
    let (frames, snaps) = crate::model::run::recorded_counts(&spec);
    let series = crate::model::run::SERIES.len() as u64;
    let out_bytes = frames as u64 * (cells as u64 * series + 1) * 8
        + snaps as u64 * (3 * (spec.numerics.box_size * spec.numerics.box_size * 4) + 8) as u64;
    eprintln!(
        "simulate: L = {}, N = {cells}, dt = {}, relax {} + run {}; memory about {:.1} MiB, trajectory about {:.1} MiB",
        spec.numerics.box_size,
        spec.numerics.dt,
        spec.numerics.relax,
        spec.numerics.t_end,
        mem as f64 / 1048576.0,
        out_bytes as f64 / 1048576.0
    );
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build()?;
    let _reserved = pool.install(|| stages::simulate::check_memory(&spec, a.ignore_memory))?;
    let bar = if a.cfg.quiet { indicatif::ProgressBar::hidden() } else { indicatif::ProgressBar::new(0) };
    // write into a temp folder inside DIR (snapshots streamed there as the run records them),
    // then move files in; summary.json last marks it valid. A killed run's temp folder is
    // removed by the next run into DIR (its process is gone).
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    remove_dead_partials(&a.out);
    let tmp = a.out.join(format!(".partial-{}", std::process::id()));
    std::fs::create_dir_all(&tmp)?;
    let t0 = std::time::Instant::now();
    let tr = pool.install(|| {
        stages::simulate::simulate_into(&tmp, &spec, |d, t| {
            bar.set_length(t);
            bar.set_position(d);
        })
    });
    bar.finish_and_clear();
    let failed = |e: anyhow::Error| {
        std::fs::remove_dir_all(&tmp).ok();
        Err(e)
    };
    let tr = match tr {
        Ok(Ok(tr)) => tr,
        Ok(Err(unstable)) => return failed(unstable.into()),
        Err(e) => return failed(e),
    };
    let wall = t0.elapsed().as_secs_f64();
    std::fs::remove_file(a.out.join("summary.json")).ok();
    let s = stages::simulate::summarize(&spec, &tr);
    write_json(&tmp.join("run.json"), &s)?;
    for e in std::fs::read_dir(&tmp)? {
        let e = e?;
        std::fs::rename(e.path(), a.out.join(e.file_name()))?;
    }
    std::fs::remove_dir(&tmp).ok();
    let p = 2 * spec.numerics.margin + 1;
    let mut v = serde_json::to_value(&s)?;
    v["wall_seconds"] = json!(wall);
    v["threads"] = json!(threads);
    let updates = tr.steps as f64 * cells as f64 * (p * p) as f64;
    v["cell_node_updates_per_s"] = json!(updates / wall);
    v["cell_node_updates"] = json!(updates);
    crate::pipeline::store::write_atomic(&a.out.join("summary.json"), serde_json::to_string_pretty(&v)?.as_bytes())?;
    println!("{}", serde_json::to_string_pretty(&v)?);
    Ok(0)
}

/// Simulations a measurement command needs (`relaxation`, `bracket`): their graph, cache and
/// what each costs. [`MeasuredRuns::price`] prints, per group, the runs cached and the CPU-hours
/// of the missing ones at the median rate of the cached runs; [`MeasuredRuns::build`] runs them
/// as ordinary cached stages (resumable, shared with any panel of the same spec).
pub(crate) struct MeasuredRuns {
    pub graph: crate::pipeline::Graph,
    /// Group label (printed), node and spec of each run.
    pub runs: Vec<(String, NodeIx, crate::model::run::RunSpec)>,
    pub store: Store,
}

impl MeasuredRuns {
    pub fn new(loaded: &Loaded) -> Self {
        MeasuredRuns { graph: crate::pipeline::Graph::new(), runs: Vec::new(), store: store_of(loaded) }
    }

    pub fn add(&mut self, group: String, name: String, spec: crate::model::run::RunSpec) -> Result<NodeIx> {
        let ix = self.graph.add(name, "simulate", serde_json::to_value(&spec)?, vec![])?;
        self.runs.push((group, ix, spec));
        Ok(ix)
    }

    /// Print each group's runs and the price of the missing ones (at [`simulation_rate`]).
    pub fn price(&self) -> Result<()> {
        let registry = stages::registry();
        let engine = Engine { graph: &self.graph, registry: &registry, store: &self.store };
        let roots: Vec<NodeIx> = self.runs.iter().map(|x| x.1).collect();
        let fresh = engine.explain(&roots)?;
        let cached = |ix: NodeIx| fresh.iter().any(|(i, f)| *i == ix && matches!(f, Freshness::Fresh(_)));
        let (rate, source) = simulation_rate(&engine, &self.store, &roots)?;
        let mut groups: Vec<&str> = Vec::new();
        for (g, _, _) in &self.runs {
            if !groups.contains(&g.as_str()) {
                groups.push(g);
            }
        }
        let mut missing = 0.0;
        for g in groups {
            let of: Vec<_> = self.runs.iter().filter(|x| x.0 == g).collect();
            let todo: Vec<_> = of.iter().filter(|x| !cached(x.1)).collect();
            let u: f64 = todo.iter().map(|x| x.2.cell_node_updates()).sum::<f64>().max(0.0);
            missing += u;
            println!(
                "  {g} ({} cells): {} runs, {} cached, {} to run ({:.2} CPU-h)",
                of[0].2.numerics.cells,
                of.len(),
                of.len() - todo.len(),
                todo.len(),
                u / rate / 3600.0
            );
        }
        println!(
            "to run: {:.2} CPU-h at {:.0} M cell-node updates per CPU-second ({source})",
            missing / rate / 3600.0,
            rate / 1e6
        );
        Ok(())
    }

    /// Run `run`'s active frames (t >= 0), read from its entry `key` (what [`Self::build`]
    /// returned): their times and, per shell |n|^2 of `shells`, the density mode power of each
    /// frame (`analysis::relaxation::shell_power`).
    pub fn shell_powers(
        &self,
        run: usize,
        key: &crate::pipeline::CacheKey,
        shells: &[i64],
    ) -> Result<(Vec<f64>, Vec<Vec<f64>>)> {
        let _reading = self.store.read_lock(key)?;
        let tr = stages::simulate::read_trajectory(&self.store.out_dir(key))?;
        let l = self.runs[run].2.numerics.box_size as f64;
        let f0 = tr.time.iter().position(|t| *t >= 0.0).unwrap_or(0);
        let powers = shells
            .iter()
            .map(|&k2| {
                (f0..tr.frames)
                    .map(|f| {
                        let (x, y) = (tr.x.row(f), tr.y.row(f));
                        crate::analysis::relaxation::shell_power(
                            x.as_slice().expect("rows"),
                            y.as_slice().expect("rows"),
                            l,
                            k2,
                        )
                    })
                    .collect()
            })
            .collect();
        Ok((tr.time[f0..].to_vec(), powers))
    }

    /// Build what is missing; each run's cache key, in the order added.
    pub fn build(&self, jobs: usize, quiet: bool) -> Result<Vec<crate::pipeline::CacheKey>> {
        let registry = stages::registry();
        let engine = Engine { graph: &self.graph, registry: &registry, store: &self.store };
        let roots: Vec<NodeIx> = self.runs.iter().map(|x| x.1).collect();
        let rep = engine.build(
            &roots,
            &BuildOptions { jobs, force: false, only_roots: false, keep_going: true },
            &Ui::new(quiet),
        )?;
        if let Some((node, e)) = rep.failed.first() {
            bail!("stage `{node}` failed: {e}");
        }
        let fresh = engine.explain(&roots)?;
        roots
            .iter()
            .map(|ix| match fresh.iter().find(|(i, _)| i == ix) {
                Some((_, Freshness::Fresh(k))) => Ok(k.clone()),
                _ => bail!("run `{}` did not build", self.graph.nodes[*ix].name),
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn slurm_time_limits_read_in_every_sbatch_form() {
        use super::slurm_hours;
        assert_eq!(slurm_hours("30"), Some(0.5));
        assert_eq!(slurm_hours("90:00"), Some(1.5));
        assert_eq!(slurm_hours("12:00:00"), Some(12.0));
        assert_eq!(slurm_hours("2-06"), Some(54.0));
        assert_eq!(slurm_hours("1-00:30"), Some(24.5));
        assert_eq!(slurm_hours("1-01:00:00"), Some(25.0));
        assert_eq!(slurm_hours("soon"), None);
        assert_eq!(slurm_hours("1:2:3:4"), None);
    }
}
