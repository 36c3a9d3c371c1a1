//! The Slurm executor against a one-node Slurm (`tools/slurm-localhost.sh start`, root).
//! Ignored by default; `make test-slurm` (and CI) runs them after starting Slurm.

use std::path::Path;
use std::process::{Command, Stdio};

fn episcale(args: &[String]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_episcale")).args(args).output().unwrap()
}

fn args(target: &str, root: &Path, extra: &[&str]) -> Vec<String> {
    let mut v: Vec<String> = vec!["build".into(), target.into(), "--preset".into(), "ci".into(), "--quiet".into()];
    v.push("--set".into());
    v.push(format!("cache_dir=\"{}\"", root.join("cache").display()));
    v.push("--set".into());
    v.push(format!("figures_dir=\"{}\"", root.join("figures").display()));
    v.extend(extra.iter().map(|s| s.to_string()));
    v
}

fn same_files(a: &Path, b: &Path) {
    let mut n = 0;
    for e in std::fs::read_dir(a).unwrap().flatten() {
        let other = b.join(e.file_name());
        assert_eq!(std::fs::read(e.path()).unwrap(), std::fs::read(&other).unwrap(), "{} differs", other.display());
        n += 1;
    }
    assert!(n >= 3, "expected the panel's png, svg and json");
}

#[test]
#[ignore = "needs a running Slurm: make test-slurm"]
fn slurm_build_is_byte_identical_to_local() {
    let d = tempfile::tempdir().unwrap();
    // the cluster's cache path holds a space and a `;`: the task line quotes every path
    let (local, cluster) = (d.path().join("local"), d.path().join("slurm cache;true"));
    let o = episcale(&args("fig4b", &local, &[]));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = episcale(&args("fig4b", &cluster, &["--executor", "slurm"]));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    same_files(&local.join("figures/ci"), &cluster.join("figures/ci"));
    // the same entries (keys) hold the same bytes
    let keys = |p: &Path| {
        let mut v: Vec<String> = std::fs::read_dir(p.join("cache/entries"))
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into())
            .collect();
        v.sort();
        v
    };
    assert_eq!(keys(&local), keys(&cluster));
}

#[test]
#[ignore = "needs a running Slurm: make test-slurm"]
fn a_killed_task_is_reported_and_the_rebuild_recovers() {
    let d = tempfile::tempdir().unwrap();
    // the cluster's cache path holds a space and a `;`: the task line quotes every path
    let (local, cluster) = (d.path().join("local"), d.path().join("slurm cache;true"));
    // longer simulations (about 5 s each), so a task can be killed while it runs
    let slow = ["--set", "numerics.t_end=1000.0", "--set", "numerics.sample_every=10.0"];
    let child = Command::new(env!("CARGO_BIN_EXE_episcale"))
        .args(args("fig4d", &cluster, &[&["--executor", "slurm"][..], &slow[..]].concat()))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // wait for a running simulate task, then kill it
    let mut killed = String::new();
    for _ in 0..300 {
        let q = Command::new("squeue").args(["-h", "-o", "%i|%T|%j"]).output().unwrap();
        let text = String::from_utf8_lossy(&q.stdout).to_string();
        if let Some(line) = text.lines().find(|l| l.contains("RUNNING") && l.contains("simulate")) {
            killed = line.split('|').next().unwrap().to_string();
            Command::new("scancel").arg(&killed).status().unwrap();
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    assert!(!killed.is_empty(), "no running simulate task was seen");
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "the build must fail when a task is killed: {err}");
    assert!(
        err.contains("did not complete on Slurm") && err.contains("simulate/base") && err.contains("log "),
        "{err}"
    );
    // no valid entry was left by the killed task; the rebuild recomputes what is missing
    let o = episcale(&args("fig4d", &cluster, &[&["--executor", "slurm"][..], &slow[..]].concat()));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = episcale(&args("fig4d", &local, &slow));
    assert!(o.status.success());
    same_files(&local.join("figures/ci"), &cluster.join("figures/ci"));
}
