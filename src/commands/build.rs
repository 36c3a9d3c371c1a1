//! `episcale build`: targets built and exported to the figures folder, and what their
//! simulations cost (the local rate, the Slurm requests of a dry run).

use super::{figures_dir_of, load, store_of};
use crate::cli::Executor;
use crate::config::{self};
use crate::pipeline::slurm;
use crate::pipeline::{BuildOptions, Engine, Freshness, NodeIx, Store, Ui};
use crate::plan::plan;
use crate::stages;
use crate::stages::StageId;
use anyhow::{bail, Context, Result};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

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
