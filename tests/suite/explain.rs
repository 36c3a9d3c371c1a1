//! `explain` reads as a user needs it: fresh, or why not, field by field.

use crate::common::{redact_keys, temp_sets};
use episcale::cli::BuildArgs;
use episcale::cli::ConfigArgs;
use episcale::commands;
use episcale::config;
use std::path::{Path, PathBuf};

use crate::common::ci_cfg as cfg;

#[test]
fn explain_names_what_changed() {
    let dir = tempfile::tempdir().unwrap();
    let base = temp_sets(dir.path());
    let never =
        commands::explain_text(&config::load(Path::new("paper.toml"), Some("ci"), &base).unwrap(), "fig4b").unwrap();
    commands::build(&BuildArgs::of(&["fig4b"], &cfg(base.clone())).jobs(2)).unwrap();
    let fresh =
        commands::explain_text(&config::load(Path::new("paper.toml"), Some("ci"), &base).unwrap(), "fig4b").unwrap();
    let mut changed = base.clone();
    changed.push("analysis.gr.dr=0.05".into());
    let after =
        commands::explain_text(&config::load(Path::new("paper.toml"), Some("ci"), &changed).unwrap(), "fig4b").unwrap();
    let mut zeta = base.clone();
    zeta.push("model.zeta=0.02".into());
    let upstream =
        commands::explain_text(&config::load(Path::new("paper.toml"), Some("ci"), &zeta).unwrap(), "fig4b").unwrap();
    insta::assert_snapshot!(
        "explain_fig4b",
        format!(
            "## before any build\n{never}\n## after building\n{}\n## --set analysis.gr.dr=0.05\n{}\n## --set model.zeta=0.02\n{}",
            redact_keys(&fresh),
            redact_keys(&after),
            redact_keys(&upstream)
        )
    );
    assert!(after.contains("param `analysis.gr.dr` changed 0.1 -> 0.05"));
    assert!(never.contains("never built"));
}

#[test]
fn second_build_of_a_panel_runs_nothing_and_dry_run_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let sets = temp_sets(dir.path());
    commands::build(&BuildArgs::of(&["fig4d"], &cfg(sets.clone())).jobs(2)).unwrap();
    let loaded = config::load(Path::new("paper.toml"), Some("ci"), &sets).unwrap();
    let text = commands::explain_text(&loaded, "fig4d").unwrap();
    assert!(!text.contains("stale"), "{text}");
    assert!(dir.path().join("figures/ci/fig4d.png").exists());
    assert!(dir.path().join("figures/ci/fig4d.json").exists());
    // the engine the build command drives: a dry run (explain) finds every stage fresh, and
    // a second build runs none of them
    use episcale::pipeline::{BuildOptions, Engine, Freshness, Store, Ui};
    let plan = episcale::plan::plan(&loaded).unwrap();
    let store = Store::new(PathBuf::from(&loaded.config.cache_dir));
    let registry = episcale::stages::registry();
    let engine = Engine { graph: &plan.graph, registry: &registry, store: &store };
    let roots: Vec<usize> = plan.resolve("fig4d").unwrap().into_iter().map(|r| r.1).collect();
    let ex = engine.explain(&roots).unwrap();
    assert!(ex.len() > 5 && ex.iter().all(|(_, f)| matches!(f, Freshness::Fresh(_))), "a stage would run");
    let report = engine
        .build(&roots, &BuildOptions { jobs: 2, force: false, only_roots: false, keep_going: false }, &Ui::new(true))
        .unwrap();
    assert!(report.ran.is_empty(), "the second build ran {:?}", report.ran);
    assert_eq!(report.reused.len(), ex.len());
}

#[test]
fn gc_drops_exactly_the_entries_no_target_reaches() {
    let dir = tempfile::tempdir().unwrap();
    let base = temp_sets(dir.path());
    commands::build(&BuildArgs::of(&["fig4b"], &cfg(base.clone())).jobs(2)).unwrap();
    let mut changed = base.clone();
    changed.push("analysis.gr.dr=0.05".into());
    commands::build(&BuildArgs::of(&["fig4b"], &cfg(changed.clone())).jobs(2)).unwrap();
    let entries = || std::fs::read_dir(dir.path().join("cache/entries")).unwrap().count();
    // 2 simulations + 2 pressure labels + the claims' calibration shared; stationarity x2
    // (its block diagnostics use the g(r) bins), gr x2, panel and render built twice
    assert_eq!(entries(), 5 + 2 * 6);
    let no_preset = ConfigArgs { preset: None, ..cfg(changed.clone()) };
    // young entries are spared by default (a build with other --set values may need them)
    commands::gc(&no_preset, false, std::time::Duration::from_secs(3600)).unwrap();
    assert_eq!(entries(), 5 + 2 * 6, "gc must spare entries younger than --min-age");
    commands::gc(&no_preset, false, std::time::Duration::ZERO).unwrap();
    assert_eq!(entries(), 11, "gc must keep the 11 entries of the current fig4b and drop the 6 stale ones");
    // and what is left is exactly what the current configuration needs
    let loaded = config::load(Path::new("paper.toml"), Some("ci"), &changed).unwrap();
    assert!(!commands::explain_text(&loaded, "fig4b").unwrap().contains("stale"));
}

#[test]
fn gc_keeps_studies_refuses_a_preset_and_spares_locked_work() {
    use episcale::pipeline::{CacheKey, Store};
    let dir = tempfile::tempdir().unwrap();
    let mut sets = temp_sets(dir.path());
    // a tiny study: two dt values, one seed, L = 48
    sets.push("studies.dt.values=[0.05, 0.1]".into());
    sets.push("studies.dt.reference=0.05".into());
    sets.push("studies.dt.numerics={ margin = 11, box = 48, relax = 1.0, t_end = 1.0, sample_every = 0.5, field_every = 0.0, seeds = [1] }".into());
    commands::build(&BuildArgs::of(&["study-dt"], &cfg(sets.clone())).jobs(1)).unwrap();
    let entries = || std::fs::read_dir(dir.path().join("cache/entries")).unwrap().count();
    let n = entries();
    assert!(n >= 4, "{n}");
    // --preset is refused, not ignored
    assert!(commands::gc(&cfg(sets.clone()), false, std::time::Duration::ZERO).is_err());
    let no_preset = ConfigArgs { preset: None, ..cfg(sets.clone()) };
    commands::gc(&no_preset, false, std::time::Duration::ZERO).unwrap();
    assert_eq!(entries(), n, "gc removed a study's entries");
    // a work folder whose key is locked (a running stage) survives gc; an abandoned one goes
    let store = Store::new(dir.path().join("cache"));
    let key = CacheKey("ab".repeat(32));
    let _held = store.lock(&key, || {}).unwrap();
    let busy = store.work_dir(&key).unwrap();
    let idle = store.work_dir(&CacheKey("cd".repeat(32))).unwrap();
    commands::gc(&no_preset, false, std::time::Duration::ZERO).unwrap();
    assert!(busy.exists(), "gc removed the work folder of a running stage");
    assert!(!idle.exists(), "gc kept an abandoned work folder");
}
