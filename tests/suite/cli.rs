//! The standalone commands on files, good and bad.

use std::process::Command;

fn episcale(args: &[&str]) -> (i32, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_episcale")).args(args).output().unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into(),
        String::from_utf8_lossy(&o.stderr).into(),
    )
}

/// [`episcale`] with the cache and figures folders inside `dir`.
fn episcale_in(dir: &std::path::Path, args: &[&str]) -> (i32, String, String) {
    let sets: Vec<String> = crate::common::temp_sets(dir).into_iter().flat_map(|s| ["--set".to_string(), s]).collect();
    let mut all: Vec<&str> = args.to_vec();
    all.extend(sets.iter().map(|s| s.as_str()));
    episcale(&all)
}

fn file(dir: &std::path::Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

#[test]
fn wincorr_command_on_the_hand_case() {
    let d = tempfile::tempdir().unwrap();
    let pts = file(
        d.path(),
        "p.csv",
        "frame,x,y,speed\n0,0,0,1\n0,1.9,0.5,3\n0,2,0,4\n0,0.5,3.9,2\n0,1,2,2\n0,2,2,5\n0,3,3,1\n0,3.5,2.5,3\n",
    );
    let out = d.path().join("w.csv").display().to_string();
    let (code, stdout, err) =
        episcale(&["wincorr", "--points", &pts, "--box", "4", "--d", "1,2", "--min-windows", "1", "--out", &out]);
    assert_eq!(code, 0, "{err}");
    let csv = std::fs::read_to_string(&out).unwrap();
    assert!(csv.starts_with("d,r,n_windows\n"));
    assert!(csv.contains("2,-0.333333333333333"), "{csv}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(v["frames"], 1);
}

#[test]
fn rdf_and_sq_commands_write_their_columns() {
    let d = tempfile::tempdir().unwrap();
    let mut s = String::from("x,y,scalar\n");
    for i in 0..400 {
        s.push_str(&format!(
            "{},{},{}\n",
            (i % 20) as f64 * 5.0 + 1.0,
            (i / 20) as f64 * 5.0 + 1.0,
            (i % 7) as f64 + 1e-3 * i as f64
        ));
    }
    let pts = file(d.path(), "p.csv", &s);
    let out = d.path().join("g.csv").display().to_string();
    let (code, stdout, err) =
        episcale(&["rdf", "--points", &pts, "--box", "100", "--r-max", "20", "--dr", "1", "--out", &out]);
    assert_eq!(code, 0, "{err}");
    // an --out that is a link is written through: the link stays, its target holds the table
    let target = d.path().join("target.csv");
    std::fs::write(&target, "old").unwrap();
    let link = d.path().join("link.csv");
    std::os::unix::fs::symlink(&target, &link).unwrap();
    let (code, _, err) = episcale(&[
        "rdf",
        "--points",
        &pts,
        "--box",
        "100",
        "--r-max",
        "20",
        "--dr",
        "1",
        "--out",
        &link.display().to_string(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink());
    assert_eq!(std::fs::read(&target).unwrap(), std::fs::read(&out).unwrap());
    // windows typed in any order, or twice, give the same r(d) in increasing d
    let pts = file(d.path(), "v.csv", &s.replacen("x,y,scalar", "x,y,speed", 1));
    let w = |ds: &str| {
        let o = d.path().join(format!("w{}.csv", ds.len())).display().to_string();
        let (code, stdout, err) = episcale(&["wincorr", "--points", &pts, "--box", "100", "--d", ds, "--out", &o]);
        assert_eq!(code, 0, "{err}");
        let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
        (v["d"].clone(), v["r"].clone())
    };
    assert_eq!(w("10,20,50"), w("50,10,20,10,20"));
    let csv = std::fs::read_to_string(&out).unwrap();
    assert!(csv.starts_with("r_lo,r_hi,r_center,count_all,count_hh,count_ll,count_hl,g_all,g_hh,g_ll,g_hl\n"));
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert!(v.get("segregation_length_interp").is_some());
    let mut f = String::new();
    for y in 0..16 {
        let row: Vec<String> =
            (0..16).map(|x| format!("{}", ((x as f64) * std::f64::consts::PI / 4.0).cos() + 0.01 * y as f64)).collect();
        f.push_str(&(row.join(",") + "\n"));
    }
    let field = file(d.path(), "f.csv", &f);
    let out = d.path().join("s.csv").display().to_string();
    let (code, stdout, err) = episcale(&["sq", "--field", &field, "--out", &out]);
    assert_eq!(code, 0, "{err}");
    assert!(std::fs::read_to_string(&out).unwrap().starts_with("n,q,S,n_modes\n"));
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert!(v["parseval"]["rel_error"].as_f64().unwrap() < 1e-12);
}

#[test]
fn bad_input_gets_a_clear_error_and_a_non_zero_exit() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o.csv").display().to_string();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec![
                "rdf".into(),
                "--points".into(),
                file(d.path(), "a.csv", "x,z\n1,2\n"),
                "--box".into(),
                "10".into(),
                "--r-max".into(),
                "4".into(),
                "--dr".into(),
                "1".into(),
            ],
            "missing column `y` (found columns: x, z)",
        ),
        (
            vec![
                "rdf".into(),
                "--points".into(),
                file(d.path(), "b.csv", "x,y\n1,2\n3,abc\n"),
                "--box".into(),
                "10".into(),
                "--r-max".into(),
                "4".into(),
                "--dr".into(),
                "1".into(),
            ],
            "line 3: column `y`: expected a number, found `abc`",
        ),
        (
            vec![
                "rdf".into(),
                "--points".into(),
                file(d.path(), "c.csv", "x,y\n1,2\n11,2\n"),
                "--box".into(),
                "10".into(),
                "--r-max".into(),
                "4".into(),
                "--dr".into(),
                "1".into(),
            ],
            "line 3: point (11, 2) is outside the box [0, 10) x [0, 10)",
        ),
        (
            vec![
                "rdf".into(),
                "--points".into(),
                file(d.path(), "d.csv", "x,y\n1,2\n"),
                "--box".into(),
                "10".into(),
                "--r-max".into(),
                "5".into(),
                "--dr".into(),
                "1".into(),
            ],
            "expected r_max < half the box (5), found 5",
        ),
        (
            vec![
                "wincorr".into(),
                "--points".into(),
                file(d.path(), "e.csv", "frame,x,y,speed\n0,1,1,1\n"),
                "--box".into(),
                "10".into(),
                "--d".into(),
                "3".into(),
            ],
            "window side 3 does not divide the box 10",
        ),
        (
            vec![
                "wincorr".into(),
                "--points".into(),
                file(d.path(), "f.csv", "frame,x,y\n0,1,1\n"),
                "--box".into(),
                "10".into(),
                "--d".into(),
                "5".into(),
            ],
            "missing column `speed` (or both `vx` and `vy`)",
        ),
        (
            vec!["sq".into(), "--field".into(), file(d.path(), "g.csv", "1,2,3\n4,5,6\n")],
            "expected a square periodic field, found 2 x 3",
        ),
        (
            vec!["sq".into(), "--field".into(), file(d.path(), "h.csv", "1,2\n4\n")],
            "line 2: expected 2 values (as in line 1), found 1",
        ),
        (vec!["sq".into(), "--field".into(), file(d.path(), "t.npy", "\u{93}NUMPY")], "not a .npy file"),
    ];
    for (mut args, expect) in cases {
        args.push("--out".into());
        args.push(out.clone());
        let a: Vec<&str> = args.iter().map(|s| s.as_str()).collect();
        let (code, _, err) = episcale(&a);
        assert_ne!(code, 0, "{a:?} should fail");
        assert!(err.contains(expect), "{a:?}\n  expected: {expect}\n  got: {err}");
    }
}

#[test]
fn simulate_writes_a_trajectory_and_its_summary_or_nothing_valid() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("run");
    let o = out.display().to_string();
    let (code, stdout, err) = episcale(&[
        "simulate",
        "--preset",
        "ci",
        "--box",
        "48",
        "--relax",
        "1",
        "--t-end",
        "1",
        "--dt",
        "0.05",
        "--threads",
        "2",
        "--seed",
        "3",
        "--out",
        &o,
        "--quiet",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    for k in [
        "cells",
        "box",
        "steps",
        "dt",
        "t_end",
        "mean_area_ratio",
        "max_phi",
        "mean_speed",
        "wall_seconds",
        "cell_node_updates_per_s",
    ] {
        assert!(v.get(k).is_some(), "summary.json lacks `{k}`");
    }
    assert_eq!(v["box"], 48);
    assert_eq!(v["steps"], 40);
    assert!(stdout.contains("cell_node_updates_per_s"));
    let x = episcale::npy::read(&out.join("x.npy")).unwrap();
    assert_eq!(x.shape[1], v["cells"].as_u64().unwrap() as usize);
    assert!(err.contains("memory about"), "the memory estimate is printed first: {err}");
    // an unstable run: an error naming step, cell and dt, and no summary.json
    let bad = d.path().join("bad");
    let b = bad.display().to_string();
    let (code, _, err) = episcale(&[
        "simulate", "--preset", "ci", "--box", "64", "--dt", "0.7", "--relax", "20", "--seed", "1", "--out", &b,
        "--quiet",
    ]);
    assert_ne!(code, 0);
    assert!(err.contains("simulation unstable at step") && err.contains("dt = 0.7"), "{err}");
    assert!(!bad.join("summary.json").exists());
}

#[test]
fn fttc_command_writes_tractions_and_refuses_bad_input() {
    let d = tempfile::tempdir().unwrap();
    let grid = |name: &str, v: f64| {
        file(d.path(), name, &(0..4).map(|i| format!("{},{},{},{}\n", v * i as f64, 0.0, -v, 0.5)).collect::<String>())
    };
    let (ux, uy) = (grid("ux.csv", 0.1), grid("uy.csv", 0.2));
    let out = d.path().join("t").display().to_string();
    let base = [
        "fttc",
        "--ux",
        &ux,
        "--uy",
        &uy,
        "--spacing",
        "16",
        "--pixel-size",
        "6.4e-7",
        "--poisson",
        "0.5",
        "--lambda-fiji",
        "9e-10",
        "--out",
        &out,
    ];
    let mut ok: Vec<&str> = base.to_vec();
    ok.extend(["--young", "15000"]);
    let (code, stdout, err) = episcale(&ok);
    assert_eq!(code, 0, "{err}");
    assert!(stdout.contains("\"tx\": \"Pa\""));
    assert_eq!(episcale::npy::read(&d.path().join("t/tx.npy")).unwrap().shape, vec![4, 4]);
    let mut bad: Vec<&str> = base.to_vec();
    bad.extend(["--young", "0"]);
    let (code, _, err) = episcale(&bad);
    assert_ne!(code, 0);
    assert!(err.contains("invalid value '0' for '--young <YOUNG>': expected a finite number > 0, found 0"), "{err}");
    let uy3 = file(d.path(), "uy3.csv", "1,2,3\n4,5,6\n");
    let (code, _, err) = episcale(&[
        "fttc",
        "--ux",
        &ux,
        "--uy",
        &uy3,
        "--spacing",
        "1",
        "--young",
        "1000",
        "--poisson",
        "0.4",
        "--out",
        &out,
    ]);
    assert_ne!(code, 0);
    assert!(err.contains("grid is 2 x 3, but") && err.contains("is 4 x 4 (the two must match)"), "{err}");
}

#[test]
fn fttc_from_a_pivlab_export_matches_the_shipped_traction() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("t").display().to_string();
    let (code, _, err) = episcale(&[
        "fttc",
        "--piv",
        "data/ladoux-mege-tfm-mdck/FTTC_Output/PIV1.txt",
        "--spacing",
        "16",
        "--pixel-size",
        "6.4e-7",
        "--young",
        "15000",
        "--poisson",
        "0.5",
        "--lambda-fiji",
        "9e-10",
        "--out",
        &out,
    ]);
    assert_eq!(code, 0, "{err}");
    let tx = episcale::npy::read(&d.path().join("t/tx.npy")).unwrap();
    assert_eq!(tx.shape, vec![19, 32]);
    let shipped: Vec<f64> = std::fs::read_to_string("data/ladoux-mege-tfm-mdck/FTTC_Output/Traction_PIV1.txt")
        .unwrap()
        .lines()
        .map(|l| l.split_whitespace().nth(2).unwrap().parse().unwrap())
        .collect();
    let num: f64 = tx.data.iter().zip(&shipped).map(|(a, b)| (a - b).powi(2)).sum();
    let den: f64 = shipped.iter().map(|b| b * b).sum();
    // same tolerance as the library test: within 1 % (measured 0.5 %)
    assert!((num / den).sqrt() < 0.01, "relative L2 {}", (num / den).sqrt());
}

#[test]
fn bism_command_reads_mat_and_npy_and_refuses_bad_input() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("s").display().to_string();
    let (code, so, err) = episcale(&[
        "bism",
        "--tx",
        "data/pmarcq-bism/Traction_field.mat:traction.frame1.tx",
        "--ty",
        "data/pmarcq-bism/traction_ty_kPa.npy",
        "--spacing",
        "2",
        "--lambda",
        "map",
        "--free-edges",
        "--out",
        &out,
    ]);
    assert_eq!(code, 0, "{err}");
    let j: serde_json::Value = serde_json::from_str(&so).unwrap();
    assert_eq!(j["unknowns"], 10200);
    assert_eq!(j["lambda_trace"].as_array().unwrap().len(), 10);
    assert!(j["r2"].as_f64().unwrap() > 0.99 && j["warnings"].as_array().unwrap().is_empty(), "{so}");
    for f in ["sxx", "syy", "sxy"] {
        assert_eq!(episcale::npy::read(&d.path().join(format!("s/{f}.npy"))).unwrap().shape, vec![50, 50]);
    }
    // mismatched grids, a bad Lambda, a missing .mat field, a truncated .npy
    let cases: Vec<(Vec<String>, &str)> = vec![
        (vec!["--ty".into(), "data/ladoux-mege-tfm-mdck/npy/stress_xx.npy:0".into()], "grid is 19 x 32, but"),
        (vec!["--lambda".into(), "0".into()], "expected a positive number, `map` or `lcurve`, found `0`"),
        (vec!["--tx".into(), "data/pmarcq-bism/Traction_field.mat:traction.frame2.tx".into()], "no field `frame2`"),
    ];
    for (over, want) in cases {
        let mut args: Vec<String> = [
            "bism",
            "--tx",
            "data/pmarcq-bism/traction_tx_kPa.npy",
            "--ty",
            "data/pmarcq-bism/traction_ty_kPa.npy",
            "--spacing",
            "2",
            "--out",
            &out,
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        for pair in over.chunks(2) {
            let i = args.iter().position(|a| *a == pair[0]).unwrap_or(args.len());
            if i == args.len() {
                args.push(pair[0].clone());
                args.push(pair[1].clone());
            } else {
                args[i + 1] = pair[1].clone();
            }
        }
        let a: Vec<&str> = args.iter().map(|s| s.as_str()).collect();
        let (code, _, err) = episcale(&a);
        assert!(code != 0 && err.contains(want), "{a:?}: {err}");
    }
    let bytes = std::fs::read("data/pmarcq-bism/traction_tx_kPa.npy").unwrap();
    let trunc = d.path().join("trunc.npy");
    std::fs::write(&trunc, &bytes[..bytes.len() / 2]).unwrap();
    let t = trunc.display().to_string();
    let (code, _, err) = episcale(&["bism", "--tx", &t, "--ty", &t, "--spacing", "2", "--out", &out]);
    assert!(code != 0 && err.contains("trunc.npy") && err.contains("truncated .npy data"), "{err}");
}

#[test]
fn piv_command_writes_the_grids_in_image_convention() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("p").display().to_string();
    let f = "data/ladoux-mege-tfm-mdck/forPIV";
    let (code, so, err) =
        episcale(&["piv", "--frame-a", &format!("{f}/0000.tif"), "--frame-b", &format!("{f}/0001.tif"), "--out", &out]);
    assert_eq!(code, 0, "{err}");
    let j: serde_json::Value = serde_json::from_str(&so).unwrap();
    assert_eq!(j["grid"], serde_json::json!([19, 32]));
    assert!(j["units"]["v"].as_str().unwrap().contains("DOWN"));
    let x = episcale::npy::read(&d.path().join("p/x.npy")).unwrap();
    let y = episcale::npy::read(&d.path().join("p/y.npy")).unwrap();
    assert_eq!((x.data[1] - x.data[0], y.data[32] - y.data[0]), (16.0, 16.0));
    let (code, _, err) = episcale(&[
        "piv",
        "--frame-a",
        &format!("{f}/0000.tif"),
        "--frame-b",
        &format!("{f}/0001.tif"),
        "--overlap",
        "32",
        "--out",
        &out,
    ]);
    assert!(code != 0 && err.contains("--overlap") && err.contains("found 32"), "{err}");
}

#[test]
fn a_run_larger_than_the_memory_is_refused_before_it_allocates() {
    let d = tempfile::tempdir().unwrap();
    let o = d.path().join("run").display().to_string();
    // L = 100 000 at packing 1.4: ~70 M cells, hundreds of GiB; the estimate comes first
    let (code, _, err) =
        episcale(&["simulate", "--box", "100000", "--t-end", "1", "--seed", "1", "--out", &o, "--quiet"]);
    // an error exit, not an abort (134) or a panic (101)
    assert!(code != 0 && code != 101 && code != 134, "{code}: {err}");
    assert!(err.contains("needs about") && err.contains("; refusing to start"), "{err}");
    assert!(!d.path().join("run/summary.json").exists());
    // the same through the pipeline: the stage names itself and refuses
    let mut args = vec!["build", "fig4d", "--preset", "ci", "--quiet"];
    let sets = crate::common::temp_sets(d.path());
    for s in &sets {
        args.push("--set");
        args.push(s);
    }
    // packing 0.1: one cell still fits in the ci preset's smallest box (L = 48)
    args.extend(["--set", "numerics.box=100000", "--set", "numerics.packing=0.1"]);
    let (code, _, err) = episcale(&args);
    assert_ne!(code, 0);
    assert!(err.contains("stage `simulate/base/L100000/seed1`") && err.contains("refusing to start"), "{err}");
}

#[test]
fn the_memory_guard_sees_an_address_space_limit() {
    // under `ulimit -v` of 3 GiB a run of L = 6000 (about 250 000 cells, several GiB) fits the
    // machine's available memory but not the process's address space: refused, naming the limit
    let d = tempfile::tempdir().unwrap();
    let o = d.path().join("run").display().to_string();
    let exe = env!("CARGO_BIN_EXE_episcale");
    let cmd = format!("ulimit -v 3145728; exec '{exe}' simulate --box 6000 --t-end 1 --seed 1 --out '{o}' --quiet");
    let out = Command::new("sh").arg("-c").arg(&cmd).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    let code = out.status.code().unwrap_or(-1);
    assert!(code != 0 && code != 101 && code != 134, "{code}: {err}");
    assert!(err.contains("room under the address-space limit") && err.contains("refusing to start"), "{err}");
}

#[test]
fn the_readme_numbers_are_the_committed_json() {
    // every generated block of the README equals what figures/<preset>/*.json give
    let bin = env!("CARGO_BIN_EXE_episcale");
    let o = std::process::Command::new(bin).args(["readme", "--check"]).output().unwrap();
    assert!(o.status.success(), "{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    // and a number edited by hand inside a block is caught
    let text = std::fs::read_to_string("README.md").unwrap();
    let start = text.find("<!-- generated:verdicts:verdict -->").expect("the verdict block");
    let row = start + text[start..].find("| small_window_positive |").expect("a row of the table");
    // the lattice start's estimate: the fourth cell of the row
    let cell = row + text[row..].match_indices('|').nth(3).unwrap().0;
    let digit = cell + text[cell..].find(|c: char| c.is_ascii_digit()).unwrap();
    let mut edited = text.clone();
    let d = edited.as_bytes()[digit];
    edited.replace_range(digit..digit + 1, if d == b'9' { "8" } else { "9" });
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("README.md");
    std::fs::write(&p, &edited).unwrap();
    let o = std::process::Command::new(bin)
        .args(["readme", "--check", "--path", p.to_str().unwrap(), "--figures", "figures"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("differs from what the JSON gives"));
}

#[test]
fn decide_runs_stage_2_only_for_the_starts_it_can_serve() {
    // a small campaign on the ci box that reaches stage 2: the lattice start's stage 1 fixes a
    // finite N for the low-packing claim, the random start's runs are not stationary (no N),
    // so stage 2 runs lattice runs only, and decides the lattice start on stage 1 and 2 together
    let d = tempfile::tempdir().unwrap();
    let (code, out, err) = episcale_in(
        d.path(),
        &[
            "decide",
            "--preset",
            "ci",
            "--budget",
            "1h",
            "--quiet",
            "--set",
            "decide.t_end=2000",
            "--set",
            "decide.pilot_runs=3",
            "--set",
            "decide.claims=[\"low_packing_segregation\"]",
            "--set",
            "decide.effects={ low_packing_segregation = 0.3 }",
            "--set",
            "decide.effect_reasons={ low_packing_segregation = \"a test's effect\" }",
            "--set",
            "numerics.starts=[\"lattice\", \"random\"]",
        ],
    );
    assert_eq!(code, 0, "{out}{err}");
    let text = std::fs::read_to_string(d.path().join("figures").join("ci").join("decide.json")).unwrap();
    let j: serde_json::Value = serde_json::from_str(&text).unwrap();
    let stage_2 = j["stage_2"].as_object().unwrap();
    assert!(stage_2["low_packing/lattice"].as_u64().unwrap() > 0, "{text}");
    assert!(!stage_2.contains_key("low_packing/random"), "the random start has no N: {text}");
    let starts = j["claims"][0]["per_start"].as_array().unwrap();
    let lattice = starts.iter().find(|s| s["start"] == "lattice").unwrap();
    assert!(lattice["used"].as_u64().unwrap() > lattice["pilot"]["runs"].as_u64().unwrap(), "{text}");
    assert!(out.contains("stage 2, lattice start:") && !out.contains("stage 2, random start:"), "{out}");
}

#[test]
fn decide_prints_its_plan_and_refuses_a_bad_budget() {
    let d = tempfile::tempdir().unwrap();
    let (code, out, err) =
        episcale_in(d.path(), &["decide", "--preset", "ci", "--dry-run", "--budget", "90m", "--quiet"]);
    assert_eq!(code, 0, "{err}");
    // nothing cached: every claim's stage 2 waits for stage 1, and the plan says what fits
    assert!(out.contains("budget 1.50 h") && out.contains("within the budget:"), "{out}");
    assert!(out.contains("stage 1 says"), "{out}");
    assert!(!d.path().join("figures").join("ci").join("decide.json").exists(), "a dry run writes nothing");
    let (code, _, err) = episcale(&["decide", "--preset", "ci", "--budget", "4d"]);
    assert_eq!(code, 2);
    assert!(err.contains("expected the unit h, m or s, found `d`"), "{err}");
}

#[test]
fn arrest_names_the_panel_to_build_first() {
    let d = tempfile::tempdir().unwrap();
    let (code, _, err) = episcale_in(d.path(), &["arrest", "--preset", "ci", "--panels", "fig4d"]);
    assert_eq!(code, 2);
    assert!(err.contains("is not cached: build `fig4d` on preset `ci` first"), "{err}");
    let (code, _, err) = episcale(&["arrest", "--preset", "ci", "--panels", "nope"]);
    assert_eq!(code, 2);
    assert!(err.contains("`nope` is not a panel of preset `ci`"), "{err}");
}

#[test]
fn relaxation_runs_its_design_and_refuses_a_bad_one() {
    let d = tempfile::tempdir().unwrap();
    let with = |extra: &[&str]| {
        let mut a = vec!["relaxation", "--preset", "ci", "--quiet"];
        a.extend(extra);
        episcale_in(d.path(), &a)
    };
    let (code, out, err) = with(&["--dry-run"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("L = 32 (7 cells): 2 runs, 0 cached, 2 to run"), "{out}");
    assert!(!d.path().join("figures").join("ci").join("relaxation.json").exists(), "a dry run writes nothing");
    // the tiny runs decide nothing, and say why
    let (code, out, err) = with(&[]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("unresolved: "), "{out}");
    let json = std::fs::read_to_string(d.path().join("figures").join("ci").join("relaxation.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(v["boxes"].as_array().unwrap().len(), 2);
    assert!(d.path().join("figures").join("ci").join("relaxation_tau.svg").exists());
    // a shell that is no sum of two squares is refused by name
    let (code, _, err) = with(&["--set", "relaxation.shells=[1, 3]"]);
    assert_eq!(code, 2);
    assert!(err.contains("relaxation.shells") && err.contains("sums of two squares"), "{err}");
}

#[test]
fn bracket_runs_its_starts_and_refuses_a_bad_design() {
    let d = tempfile::tempdir().unwrap();
    let with = |extra: &[&str]| {
        let mut a = vec!["bracket", "--preset", "ci", "--quiet"];
        a.extend(extra);
        episcale_in(d.path(), &a)
    };
    let (code, out, err) = with(&["--dry-run"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("matched_above to t = 4 (16 cells): 1 runs, 0 cached, 1 to run"), "{out}");
    let (code, out, err) = with(&[]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("matched_below and matched_above agree (factor 3)"), "{out}");
    let json = std::fs::read_to_string(d.path().join("figures").join("ci").join("bracket.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    let starts = v["starts"].as_array().unwrap();
    assert_eq!(starts.len(), 4);
    // the matched starts' lowest mode is drawn, not the lattice's: their t = 0 powers differ
    let s0 = |i: usize| starts[i]["shells"][0]["at_start"].as_f64().unwrap();
    assert!(s0(2) != s0(0) && s0(3) != s0(0), "{}", v["starts"]);
    assert!(d.path().join("figures").join("ci").join("bracket_n1.svg").exists());
    // a start listed twice, and run times that do not pair with the starts, are refused by key
    let (code, _, err) =
        with(&["--set", "bracket.starts=[\"lattice\", \"lattice\"]", "--set", "bracket.t_end=[4.0, 4.0]"]);
    assert_eq!(code, 2);
    assert!(err.contains("bracket.starts") && err.contains("distinct"), "{err}");
    let (code, _, err) = with(&["--set", "bracket.t_end=[4.0]"]);
    assert_eq!(code, 2);
    assert!(err.contains("bracket.t_end") && err.contains("one per start"), "{err}");
}

#[test]
fn a_slurm_dry_run_says_what_it_would_ask_for() {
    let d = tempfile::tempdir().unwrap();
    let (code, out, err) = episcale_in(d.path(), &["build", "fig4b", "--preset", "ci", "-n", "--executor", "slurm"]);
    assert_eq!(code, 0, "{err}");
    // the ci preset's two seeds of the base case, nothing cached
    assert!(out.contains("cost: 2 simulation(s), 0 cached, 2 to run"), "{out}");
    assert!(
        out.contains(
            "slurm: simulate: 2 stage(s) in 2 task(s) of 2 cpus, mem 8G, time 12:00:00; peak memory estimate per run"
        ),
        "{out}"
    );
    // batched kinds go out batch_size a task
    assert!(out.contains("slurm: gr: 2 stage(s) in 1 task(s)"), "{out}");
    assert!(!out.contains("beyond its time limit"), "{out}");
    // a run that would outlast its class's time limit is named
    let (code, out, err) = episcale_in(
        d.path(),
        &[
            "build",
            "fig4b",
            "--preset",
            "ci",
            "-n",
            "--executor",
            "slurm",
            "--set",
            "slurm.resources.simulate.time=0:00:00",
        ],
    );
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("beyond its time limit 0:00:00: raise slurm.resources.simulate.time"), "{out}");
}

#[test]
fn a_batched_slurm_kind_must_be_a_stage() {
    let d = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string("paper.toml").unwrap();
    let old = r#"batch = ["pressure", "gr","#;
    assert!(text.contains(old), "paper.toml no longer batches `pressure` first");
    let bad = file(d.path(), "paper.toml", &text.replacen(old, r#"batch = ["presure", "gr","#, 1));
    let (code, _, err) = episcale(&["build", "fig4b", "--preset", "ci", "-n", "--config", &bad]);
    assert_ne!(code, 0);
    assert!(
        err.contains("`slurm.batch[0]` must be a stage kind (`simulate`, ")
            && err.contains(" `pressure`, ")
            && err.contains("found `presure`"),
        "{err}"
    );
}

#[test]
fn the_committed_reports_are_what_the_code_builds() {
    // the default and the verdict preset's reports name, per panel and composite, the recipe
    // (stage versions, parameters) that built them: equal to the one the code gives now, and
    // the screenshot is of the committed report
    let bin = env!("CARGO_BIN_EXE_episcale");
    for preset in [None, Some("verdict")] {
        let mut args = vec!["report", "--check"];
        if let Some(p) = preset {
            args.extend(["--preset", p]);
        }
        let o = std::process::Command::new(bin).args(&args).output().unwrap();
        assert!(o.status.success(), "{preset:?}: {}", String::from_utf8_lossy(&o.stderr));
    }
    // a render stage bumped past the committed report is caught
    let dir = tempfile::tempdir().unwrap();
    let html = std::fs::read_to_string("figures/verdict/report.html").unwrap();
    let row = html.find("<tr><td>fig4d</td><td><code>").expect("fig4d's provenance row");
    let row_end = row + html[row..].find("</tr>").unwrap();
    let recipe = row + html[row..row_end].rfind("<code>").unwrap() + "<code>".len();
    let recipe_end = recipe + html[recipe..].find('<').unwrap();
    assert!(recipe_end > recipe, "an empty recipe cell");
    let mut edited = html.clone();
    edited.replace_range(recipe..recipe_end, "000000000000");
    let figs = dir.path().join("figures/verdict");
    std::fs::create_dir_all(&figs).unwrap();
    std::fs::write(figs.join("report.html"), &edited).unwrap();
    for f in ["report.png", "report.png.json"] {
        std::fs::copy(format!("figures/verdict/{f}"), figs.join(f)).unwrap();
    }
    let o = std::process::Command::new(bin)
        .args(["report", "--check", "--preset", "verdict", "--set"])
        .arg(format!("figures_dir={}", dir.path().join("figures").display()))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", String::from_utf8_lossy(&o.stderr));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("`fig4d` was not built by the code") && err.contains("screenshot"), "{err}");
}
