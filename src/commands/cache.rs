//! The cache's commands: `list`, `explain`, `gc`, and the executors' entry points
//! (`status`, `exec-node`, `exec-stage`).

use super::{load, store_of};
use crate::cli::ConfigArgs;
use crate::config::{self, Loaded};
use crate::pipeline::slurm;
use crate::pipeline::{exec_stage, Engine, Freshness, NodeIx, Store, Ui};
use crate::plan::plan;
use crate::stages;
use anyhow::{bail, Context, Result};
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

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
