//! The cache as a user relies on it, on a toy DAG of synthetic stages:
//!
//! ```text
//!   a -> b -> c        d (independent)
//! ```

use episcale::cli::BuildArgs;
use episcale::pipeline::synthetic::Synthetic;
use episcale::pipeline::{BuildOptions, Engine, Graph, Registry, Store, Ui};
use serde_json::json;
use std::path::Path;
use std::process::Command;

fn registry() -> Registry {
    let mut r = Registry::new();
    r.add(Box::new(Synthetic));
    r
}

/// The toy graph; `b_value` and `b_constant` tune stage b, `log` records runs.
fn graph(a_value: i64, b_value: i64, b_constant: bool, extra: serde_json::Value) -> Graph {
    let mut g = Graph::new();
    let p = |v: serde_json::Value| {
        let mut m = v;
        for (k, x) in extra.as_object().unwrap() {
            m[k] = x.clone();
        }
        m
    };
    let a = g.add("a", "synthetic", p(json!({"value": a_value})), vec![]).unwrap();
    let b =
        g.add("b", "synthetic", p(json!({"value": b_value, "constant": b_constant})), vec![("a".into(), a)]).unwrap();
    let c = g.add("c", "synthetic", p(json!({"value": "c"})), vec![("b".into(), b)]).unwrap();
    let d = g.add("d", "synthetic", p(json!({"value": "d"})), vec![]).unwrap();
    g.add_target("all", vec![c, d]);
    g
}

fn build(g: &Graph, store: &Store) -> Vec<String> {
    let reg = registry();
    let e = Engine { graph: g, registry: &reg, store };
    let mut ran = e
        .build(
            g.target("all").unwrap(),
            &BuildOptions { jobs: 2, force: false, only_roots: false, keep_going: false },
            &Ui::new(true),
        )
        .unwrap()
        .ran;
    ran.sort();
    ran
}

fn no_extra() -> serde_json::Value {
    json!({})
}

#[test]
fn second_build_runs_zero_stages() {
    let dir = tempfile::tempdir().unwrap();
    let store = Store::new(dir.path());
    let g = graph(1, 2, false, no_extra());
    assert_eq!(build(&g, &store), vec!["a", "b", "c", "d"]);
    assert!(build(&g, &store).is_empty());
}

#[test]
fn changing_one_param_reruns_exactly_its_dependents() {
    let dir = tempfile::tempdir().unwrap();
    let store = Store::new(dir.path());
    build(&graph(1, 2, false, no_extra()), &store);
    // b changes: b and c rerun, a and d do not.
    assert_eq!(build(&graph(1, 3, false, no_extra()), &store), vec!["b", "c"]);
    // a changes: a, b, c.
    assert_eq!(build(&graph(5, 3, false, no_extra()), &store), vec!["a", "b", "c"]);
    // back to an old configuration: everything is still in the cache.
    assert!(build(&graph(1, 2, false, no_extra()), &store).is_empty());
}

#[test]
fn identical_bytes_stop_the_cascade() {
    let dir = tempfile::tempdir().unwrap();
    let store = Store::new(dir.path());
    build(&graph(1, 2, true, no_extra()), &store);
    // a changes; b reruns but writes the same constant bytes, so c is not rerun.
    assert_eq!(build(&graph(7, 2, true, no_extra()), &store), vec!["a", "b"]);
}

/// Every entry a build made or consumed stays read-locked while its report lives, so a `gc`
/// (which needs the exclusive lock) spares what the caller exports or reads after the build;
/// once the report is dropped the entries are free. An entry removed before a reader locks it
/// is reported as removed, not read as missing files.
#[test]
fn a_build_report_holds_its_entries_for_reading() {
    let dir = tempfile::tempdir().unwrap();
    let store = Store::new(dir.path());
    let g = graph(1, 2, false, no_extra());
    let reg = registry();
    let e = Engine { graph: &g, registry: &reg, store: &store };
    let roots = g.target("all").unwrap();
    let opts = BuildOptions { jobs: 2, force: false, only_roots: false, keep_going: false };
    let keys = |e: &Engine| -> Vec<episcale::pipeline::CacheKey> {
        e.explain(roots)
            .unwrap()
            .into_iter()
            .filter_map(|(_, f)| match f {
                episcale::pipeline::Freshness::Fresh(k) => Some(k),
                _ => None,
            })
            .collect()
    };
    // a first build that makes every entry, a second that only consumes them
    for round in ["made", "reused"] {
        let report = e.build(roots, &opts, &Ui::new(true)).unwrap();
        let ks = keys(&e);
        assert_eq!(ks.len(), 4, "{round}");
        for k in &ks {
            assert!(store.try_replace_lock(k).is_none(), "{round}: entry {} is free while the report lives", k.short());
        }
        drop(report);
        for k in &ks {
            assert!(store.try_replace_lock(k).is_some(), "{round}: entry {} still locked", k.short());
        }
    }
    let k = keys(&e).remove(0);
    store.remove(&k).unwrap();
    assert!(store.try_read_lock(&k).unwrap().is_none());
    let err = format!("{:#}", store.read_lock(&k).unwrap_err());
    assert!(err.contains(k.short()) && err.contains("removed"), "{err}");
}

#[test]
fn corrupt_entry_is_detected_and_rebuilt() {
    let dir = tempfile::tempdir().unwrap();
    let store = Store::new(dir.path());
    let g = graph(1, 2, false, no_extra());
    build(&g, &store);
    // Flip bytes of c's output (same size, so only the hash can tell).
    let reg = registry();
    let e = Engine { graph: &g, registry: &reg, store: &store };
    let key = match &e.explain(&[g.find("c").unwrap()]).unwrap().last().unwrap().1 {
        episcale::pipeline::Freshness::Fresh(k) => k.clone(),
        other => panic!("c should be fresh, is {other:?}"),
    };
    let f = store.out_dir(&key).join("out.txt");
    let mut bytes = std::fs::read(&f).unwrap();
    bytes[0] ^= 0x01;
    std::fs::write(&f, &bytes).unwrap();
    assert!(store.verify(&key).is_err());
    let report = e.build(g.target("all").unwrap(), &BuildOptions::default(), &Ui::new(true)).unwrap();
    assert_eq!(report.corrupt, vec!["c"]);
    assert_eq!(report.ran, vec!["c"]);
    assert!(store.verify(&key).is_ok());
}

#[test]
fn corrupt_input_is_not_consumed() {
    let dir = tempfile::tempdir().unwrap();
    let store = Store::new(dir.path());
    build(&graph(1, 2, false, no_extra()), &store);
    // Corrupt b, then change c so that c must read b.
    let g = graph(1, 2, false, no_extra());
    let reg = registry();
    let e = Engine { graph: &g, registry: &reg, store: &store };
    let states = e.explain(&[g.find("b").unwrap()]).unwrap();
    let episcale::pipeline::Freshness::Fresh(bkey) = &states.last().unwrap().1 else { panic!() };
    std::fs::write(
        store.out_dir(bkey).join("out.txt"),
        b"garbage-of-same-length-garbage-garbage-garbage-garbage-garbage-ga\n",
    )
    .unwrap();
    let mut g2 = Graph::new();
    let a = g2.add("a", "synthetic", json!({"value": 1}), vec![]).unwrap();
    let b = g2.add("b", "synthetic", json!({"value": 2, "constant": false}), vec![("a".into(), a)]).unwrap();
    let c = g2.add("c", "synthetic", json!({"value": "c2"}), vec![("b".into(), b)]).unwrap();
    g2.add_target("c", vec![c]);
    let e2 = Engine { graph: &g2, registry: &reg, store: &store };
    let report = e2.build(&[c], &BuildOptions::default(), &Ui::new(true)).unwrap();
    // the size changed, so the cheap check already rejects it; either way b is rebuilt first
    let mut ran = report.ran.clone();
    ran.sort();
    assert_eq!(ran, vec!["b", "c"]);
}

// ---- Tests that need a separate process (kill, concurrency) ----

/// Entry point of the child process: builds the toy graph described by EPISCALE_TEST_CHILD.
#[test]
#[ignore = "helper process of the kill tests (spawn_child runs it), not a test of its own"]
fn child_process_entry() {
    let spec = std::env::var("EPISCALE_TEST_CHILD").expect("run by spawn_child, which sets EPISCALE_TEST_CHILD");
    let v: serde_json::Value = serde_json::from_str(&spec).unwrap();
    let store = Store::new(v["store"].as_str().unwrap());
    let g = graph(1, 2, false, v["extra"].clone());
    let reg = registry();
    let e = Engine { graph: &g, registry: &reg, store: &store };
    e.build(
        g.target("all").unwrap(),
        &BuildOptions { jobs: 2, force: false, only_roots: false, keep_going: false },
        &Ui::new(true),
    )
    .unwrap();
}

fn spawn_child(store: &Path, extra: serde_json::Value) -> std::process::Child {
    let exe = std::env::current_exe().unwrap();
    Command::new(exe)
        .args(["--exact", "cache::child_process_entry", "--include-ignored", "--nocapture", "--test-threads", "1"])
        .env("EPISCALE_TEST_CHILD", json!({"store": store, "extra": extra}).to_string())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap()
}

#[test]
fn killed_stage_leaves_no_valid_entry() {
    let dir = tempfile::tempdir().unwrap();
    let store_dir = dir.path().join("store");
    // While the marker exists, every stage aborts the process halfway through its output.
    let marker = dir.path().join("abort-now");
    std::fs::write(&marker, b"").unwrap();
    let extra = json!({"abort_if_exists": marker});
    let status = spawn_child(&store_dir, extra.clone()).wait().unwrap();
    assert!(!status.success(), "the child must have been killed by abort()");
    let store = Store::new(&store_dir);
    for k in store.entry_keys() {
        assert!(store.manifest(&k).is_none(), "an aborted stage left a valid entry");
    }
    assert!(store.entry_keys().is_empty(), "an aborted stage left an entry folder");
    // The next build, with the very same keys, recomputes them.
    std::fs::remove_file(&marker).unwrap();
    let g = graph(1, 2, false, extra);
    assert_eq!(build(&g, &store), vec!["a", "b", "c", "d"]);
}

#[test]
fn two_concurrent_builds_compute_each_stage_once() {
    let dir = tempfile::tempdir().unwrap();
    let store_dir = dir.path().join("store");
    let log = dir.path().join("runs.log");
    let extra = json!({"sleep_ms": 300, "log": log});
    let mut c1 = spawn_child(&store_dir, extra.clone());
    let mut c2 = spawn_child(&store_dir, extra.clone());
    // the builds overlap: the first (four stages of 300 ms) is still running when the second
    // has started, so they contend for the same keys
    assert!(c1.try_wait().unwrap().is_none(), "the first build ended before the second started");
    assert!(c1.wait().unwrap().success());
    assert!(c2.wait().unwrap().success());
    let mut runs: Vec<String> = std::fs::read_to_string(&log).unwrap().lines().map(String::from).collect();
    runs.sort();
    assert_eq!(runs, vec!["a", "b", "c", "d"], "each stage must run exactly once");
    let store = Store::new(&store_dir);
    for k in store.entry_keys() {
        store.verify(&k).unwrap();
    }
}

/// fig4b built on the ci preset in a fresh folder: (folder, config, exported json, its bytes).
fn built_fig4b() -> (tempfile::TempDir, episcale::cli::ConfigArgs, std::path::PathBuf, Vec<u8>) {
    let dir = tempfile::tempdir().unwrap();
    let cfg = episcale::cli::ConfigArgs {
        config: std::path::PathBuf::from("paper.toml"),
        preset: Some("ci".into()),
        sets: crate::common::temp_sets(dir.path()),
        quiet: true,
    };
    episcale::commands::build(&BuildArgs::of(&["fig4b"], &cfg).jobs(1)).unwrap();
    let fig = dir.path().join("figures/ci/fig4b.json");
    let clean = std::fs::read(&fig).unwrap();
    (dir, cfg, fig, clean)
}

/// A poisoned entry: the upstream of an entry is missing when a build
/// starts (so the entry has no key at planning and is not verified then), the entry itself is
/// corrupt with its size unchanged. When the upstream is rebuilt and the entry's key becomes
/// known, it must be verified before it is consumed: rebuilt, and the result equals a clean
/// build's.
#[test]
fn a_corrupt_entry_behind_a_missing_upstream_is_verified_before_use() {
    use episcale::commands;
    let (dir, cfg, fig, clean) = built_fig4b();
    let entries = dir.path().join("cache/entries");
    let find = |stage: &str| -> Vec<std::path::PathBuf> {
        std::fs::read_dir(&entries)
            .unwrap()
            .flatten()
            .map(|e| e.path())
            .filter(|p| {
                let m: serde_json::Value =
                    serde_json::from_slice(&std::fs::read(p.join("manifest.json")).unwrap()).unwrap();
                m["stage"] == stage
            })
            .collect()
    };
    // corrupt every pressure entry's labels, same size: negate every f64 after the 128-byte
    // .npy header (high <-> low), then remove the simulations upstream of them
    for p in find("pressure") {
        let f = p.join("out/labels.npy");
        let mut b = std::fs::read(&f).unwrap();
        assert_eq!(&b[..6], b"\x93NUMPY");
        let n = b.len();
        for i in (128 + 7..n).step_by(8) {
            b[i] ^= 0x80;
        }
        std::fs::write(&f, b).unwrap();
    }
    let sims = find("simulate");
    assert!(!sims.is_empty());
    for p in sims {
        std::fs::remove_dir_all(p).unwrap();
    }
    std::fs::remove_file(&fig).unwrap();
    commands::build(&BuildArgs::of(&["fig4b"], &cfg).jobs(1)).unwrap();
    assert_eq!(std::fs::read(&fig).unwrap(), clean, "a corrupt entry was consumed");
    // and every pressure entry left in the cache verifies
    let store = Store::new(dir.path().join("cache"));
    for p in find("pressure") {
        let key = episcale::pipeline::CacheKey(p.file_name().unwrap().to_string_lossy().to_string());
        store.verify(&key).unwrap();
    }
}

/// A root output (the rendered panel) corrupted in the cache, same size, and its exported copy
/// removed: the next build must verify the entry before exporting, rebuild it, and export the
/// clean bytes.
#[test]
fn a_corrupt_root_output_is_not_exported() {
    use episcale::commands;
    let (dir, cfg, fig, clean) = built_fig4b();
    let mut corrupted = 0;
    for e in std::fs::read_dir(dir.path().join("cache/entries")).unwrap().flatten() {
        let m: serde_json::Value =
            serde_json::from_slice(&std::fs::read(e.path().join("manifest.json")).unwrap()).unwrap();
        if m["stage"] == "render" {
            let f = e.path().join("out/fig4b.json");
            let mut b = std::fs::read(&f).unwrap();
            let at = b.iter().position(|c| c.is_ascii_digit()).unwrap();
            b[at] = if b[at] == b'9' { b'8' } else { b[at] + 1 };
            std::fs::write(&f, b).unwrap();
            corrupted += 1;
        }
    }
    assert_eq!(corrupted, 1);
    std::fs::remove_file(&fig).unwrap();
    commands::build(&BuildArgs::of(&["fig4b"], &cfg).jobs(1)).unwrap();
    assert_eq!(std::fs::read(&fig).unwrap(), clean, "a corrupt root output was exported");
}

/// `gc` run again and again while a real build runs (another process) must leave that build
/// green, and what it built must stay fresh.
#[test]
fn gc_during_a_build_leaves_it_green() {
    let dir = tempfile::tempdir().unwrap();
    let mut sets = crate::common::temp_sets(dir.path());
    // longer simulations, so gc runs many times while stages are under way; gc reads every
    // preset under these sets, so the sampling is the ci preset's own (a preset that samples
    // coarser than t_end would be invalid under them)
    sets.push("numerics.t_end=200.0".into());
    sets.push("numerics.sample_every=0.5".into());
    let args = |cmd: &[&str]| -> Vec<String> {
        let mut v: Vec<String> = cmd.iter().map(|s| s.to_string()).collect();
        for s in &sets {
            v.push("--set".into());
            v.push(s.clone());
        }
        v
    };
    let exe = env!("CARGO_BIN_EXE_episcale");
    let mut build = Command::new(exe)
        .args(args(&["build", "fig4d", "fig4b", "--preset", "ci", "--quiet"]))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut gcs = 0;
    let status = loop {
        if let Some(st) = build.try_wait().unwrap() {
            break st;
        }
        let o = Command::new(exe).args(args(&["gc", "--min-age", "0"])).output().unwrap();
        assert!(o.status.success(), "gc failed: {}", String::from_utf8_lossy(&o.stderr));
        gcs += 1;
    };
    let mut err = String::new();
    std::io::Read::read_to_string(build.stderr.as_mut().unwrap(), &mut err).unwrap();
    assert!(status.success(), "the build failed while gc ran ({gcs} times): {err}");
    assert!(gcs >= 3, "gc ran only {gcs} times during the build");
    // everything the build made is still there: a second build runs nothing
    let o = Command::new(exe).args(args(&["build", "fig4d", "fig4b", "--preset", "ci", "--dry-run"])).output().unwrap();
    let text = String::from_utf8_lossy(&o.stdout).to_string() + &String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success() && text.contains("0 of "), "{text}");
}

/// Keys are sha256 of the canonical JSON of the preimage, so they depend on how serde_json
/// prints floats (ryu today). This pins the bytes: if an upgrade prints one of these floats
/// differently, every cache key would change without a word; this test fails first, and the
/// fix is a deliberate FORMAT_SALT bump. The floats cover the printer's regimes: integral,
/// tiny, huge, negative zero, shortest round-trip.
#[test]
fn the_key_of_a_fixed_preimage_is_pinned() {
    use episcale::pipeline::exec::preimage;
    use episcale::pipeline::store::key_of;
    let params = json!({"dt": 0.2, "tiny": 1e-7, "huge": 1e21, "big": 2400.0, "neg0": -0.0,
                        "third": 1.0 / 3.0, "list": [5e-324, 1.7976931348623157e308], "_path": "ignored"});
    let p = preimage("simulate", 4, &params, [("traj", "ab12")]);
    let text = serde_json::to_string(&p["params"]).unwrap();
    assert_eq!(
        text,
        r#"{"big":2400.0,"dt":0.2,"huge":1e+21,"list":[5e-324,1.7976931348623157e+308],"neg0":-0.0,"third":0.3333333333333333,"tiny":1e-7}"#
    );
    assert_eq!(key_of(&p).0, "ad11576ec511c82dc55297dbf021e3b303da1327f3546320060730c2740f036d");
}

/// `build --force`, `gc --min-age 0`, `check` and `report` beside a build of the same entries,
/// as separate processes: every one succeeds, and the exported figure keeps the bytes of a
/// clean build. The builds use a `--set` no preset has, so `gc` sees their entries as
/// unreachable: only the readers' locks keep them. Two trials.
#[test]
fn force_gc_check_and_report_beside_a_build_all_succeed() {
    let dir = tempfile::tempdir().unwrap();
    let sets = crate::common::temp_sets(dir.path());
    let run = |args: &[&str], extra: bool| -> Command {
        let mut c = Command::new(env!("CARGO_BIN_EXE_episcale"));
        c.args(args).arg("-q");
        for s in &sets {
            c.args(["--set", s]);
        }
        if extra {
            c.args(["--set", "numerics.t_end=2.5"]);
        }
        c.stdout(std::process::Stdio::null()).stderr(std::process::Stdio::piped());
        c
    };
    let ok = |mut c: Command, what: &str| {
        let o = c.output().unwrap();
        assert!(o.status.success(), "{what}: {}", String::from_utf8_lossy(&o.stderr));
    };
    ok(run(&["build", "fig4b", "--preset", "ci"], true), "clean build");
    let fig = dir.path().join("figures/ci/fig4b.json");
    let clean = std::fs::read(&fig).unwrap();
    for trial in 0..2 {
        let mut procs: Vec<(&str, std::process::Child)> = vec![
            ("build --force", run(&["build", "fig4b", "--preset", "ci", "--force"], true).spawn().unwrap()),
            ("build", run(&["build", "fig4b", "--preset", "ci"], true).spawn().unwrap()),
            ("gc --min-age 0", run(&["gc", "--min-age", "0"], false).spawn().unwrap()),
            ("check", run(&["check", "--preset", "ci"], true).spawn().unwrap()),
        ];
        if trial == 1 {
            procs.push(("report", run(&["report", "--preset", "ci"], true).spawn().unwrap()));
        }
        for (what, p) in procs {
            let o = p.wait_with_output().unwrap();
            // check exits 1 on an estimator failure of the tiny ci runs: that is a verdict, not
            // a failed process (2 and above are errors)
            let code = o.status.code().unwrap_or(-1);
            assert!(
                code == 0 || (what == "check" && code == 1),
                "trial {trial}, {what}: exit {code}: {}",
                String::from_utf8_lossy(&o.stderr)
            );
        }
        assert_eq!(std::fs::read(&fig).unwrap(), clean, "trial {trial}: fig4b.json differs from the clean build's");
    }
}
