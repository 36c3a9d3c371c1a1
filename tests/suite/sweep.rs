//! The mechanism sweep on the ci preset: every point a set of cached stages, a finer grid
//! reuses what exists, and the summary is typed.

use crate::common::temp_sets;
use episcale::analysis::mechanism::SweepSummary;
use episcale::cli::BuildArgs;
use episcale::commands;
use episcale::config;
use episcale::pipeline::{Engine, Freshness, Store};
use std::path::{Path, PathBuf};

use crate::common::ci_cfg as cfg;

/// Simulations of the sweep that are not cached.
fn simulations_to_run(sets: &[String]) -> usize {
    let loaded = config::load(Path::new("paper.toml"), Some("ci"), sets).unwrap();
    let plan = episcale::plan::plan(&loaded).unwrap();
    let store = Store::new(PathBuf::from(&loaded.config.cache_dir));
    let registry = episcale::stages::registry();
    let engine = Engine { graph: &plan.graph, registry: &registry, store: &store };
    let root = plan.studies["sweep-mechanism"];
    engine
        .explain(&[root])
        .unwrap()
        .iter()
        .filter(|(i, f)| plan.graph.nodes[*i].stage == "simulate" && matches!(f, Freshness::Dirty(_)))
        .count()
}

#[test]
fn the_sweep_builds_each_point_and_a_finer_grid_reuses_it() {
    let dir = tempfile::tempdir().unwrap();
    let sets = temp_sets(dir.path());
    // ci: 2 zeta x 2 packing x 2 seeds
    assert_eq!(simulations_to_run(&sets), 8);
    commands::build(&BuildArgs::of(&["sweep-mechanism"], &cfg(sets.clone())).jobs(2)).unwrap();
    assert_eq!(simulations_to_run(&sets), 0);
    let loaded = config::load(Path::new("paper.toml"), Some("ci"), &sets).unwrap();
    let json = commands::figures_dir_of(&loaded).join("sweep-mechanism.json");
    let s: SweepSummary = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(s.points.len(), 4);
    assert!(s.points.iter().all(|p| p.crossover.runs == 2 && p.segregation.runs == 2));
    // packing sets the number of cells: 1.2 -> 14, 1.4 -> 16 at L = 48
    let cells: Vec<usize> = s.points.iter().map(|p| p.cells).collect();
    assert_eq!(cells, vec![14, 16, 14, 16]);
    // the ci runs (t = 20) are far too short to be stationary: no point enters the fit
    assert!(s.points.iter().all(|p| !p.stationary), "{:?}", s.flags);
    assert_eq!(s.relation.verdict, episcale::analysis::mechanism::RelationVerdict::Unresolved);
    assert!(s.relation.why.contains("at least 3"), "{}", s.relation.why);
    let summary: Vec<String> = s
        .points
        .iter()
        .map(|p| {
            format!(
                "zeta {} packing {}: l_seg {:?}, shape {:?}, speed {:?}, region {:?}",
                p.zeta,
                p.packing,
                p.segregation.value.map(|v| format!("{v:.3}")),
                p.shape_index.value.map(|v| format!("{v:.3}")),
                p.mean_speed.value.map(|v| format!("{v:.4}")),
                p.region
            )
        })
        .collect();
    insta::assert_snapshot!("sweep_ci_points", summary.join("\n"));
    // a finer grid: one more activity adds only its own runs
    let mut finer = sets.clone();
    finer.push("sweeps.mechanism.zeta=[6.0e-3, 9.0e-3, 1.2e-2]".into());
    assert_eq!(simulations_to_run(&finer), 4);
    // check reports the built sweep's verdict without running anything
    let v = commands::sweep_verdicts(&loaded).unwrap();
    assert_eq!(v[0].verdict_name(), "unresolved");
    assert!(v[0].is_built());
    let unbuilt =
        commands::sweep_verdicts(&config::load(Path::new("paper.toml"), Some("ci"), &finer).unwrap()).unwrap();
    assert_eq!(unbuilt[0].verdict_name(), "not built");
    // and says how to price it, without the cache- and machine-dependent cost (committed)
    assert!(unbuilt[0].why().contains("episcale build -n sweep-mechanism"), "{}", unbuilt[0].why());
}
