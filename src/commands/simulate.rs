//! `episcale simulate`: the simulator alone, into a trajectory folder.

use super::load;
use crate::cli::SimulateArgs;
use crate::stages::{self, write_json};
use anyhow::{bail, Context, Result};
use serde_json::json;
use std::path::Path;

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
