//! Bad paper.toml files get clear errors: each case in tests/bad_configs/ edits the real
//! paper.toml (one `replace: old => new` line), names the expected message (`expect:`, with
//! `{file}` for the file's path) and optionally a preset.

use episcale::config;
use std::path::Path;

#[test]
fn every_bad_config_gets_its_message() {
    let base = std::fs::read_to_string("paper.toml").unwrap();
    let dir = tempfile::tempdir().unwrap();
    let mut n = 0;
    let mut cases: Vec<_> = std::fs::read_dir("tests/bad_configs").unwrap().flatten().map(|e| e.path()).collect();
    cases.sort();
    for case in cases {
        let spec = std::fs::read_to_string(&case).unwrap();
        let get = |k: &str| spec.lines().find_map(|l| l.strip_prefix(&format!("{k}: ")).map(|s| s.to_string()));
        let (old, new) =
            get("replace").unwrap().split_once(" => ").map(|(a, b)| (a.to_string(), b.to_string())).unwrap();
        assert!(base.contains(&old), "{}: paper.toml no longer contains `{old}`", case.display());
        let text = base.replacen(&old, &new, 1);
        let path = dir.path().join(format!("{}.toml", case.file_stem().unwrap().to_string_lossy()));
        std::fs::write(&path, &text).unwrap();
        let preset = get("preset");
        let err = config::load(&path, preset.as_deref(), &[]).expect_err(&format!("{} should fail", case.display()));
        let msg = format!("{err:#}");
        let expect = get("expect").unwrap().replace("{file}", &path.display().to_string());
        assert!(msg.contains(&expect), "{}:\n  expected message containing: {expect}\n  got: {msg}", case.display());
        n += 1;
    }
    assert!(n >= 10, "expected the bad_configs folder to hold at least 10 cases, found {n}");
}

#[test]
fn bad_set_overrides_name_the_key() {
    let p = Path::new("paper.toml");
    let e = format!("{:#}", config::load(p, Some("ci"), &["numerics.dt=0".into()]).unwrap_err());
    assert!(e.contains("error in --set numerics.dt=0: `numerics.dt` must be a finite number > 0, found 0"), "{e}");
    let e = format!("{:#}", config::load(p, Some("ci"), &["numerics.dtt=0.1".into()]).unwrap_err());
    assert!(e.contains("unknown field `dtt`"), "{e}");
    let e = format!("{:#}", config::load(p, Some("ci"), &["numerics".into()]).unwrap_err());
    assert!(e.contains("expected key=value"), "{e}");
    let e = format!("{:#}", config::load(p, Some("nope"), &[]).unwrap_err());
    assert!(e.contains("preset `nope` is not defined; expected one of `ci`, "), "{e}");
    assert!(["`paper`", "`quick`", "`verdict`"].iter().all(|p| e.contains(p)), "{e}");
}

#[test]
fn config_errors_are_typed_at_the_boundary() {
    use episcale::config::ConfigError;
    let p = Path::new("paper.toml");
    match config::load(p, Some("ci"), &["numerics.dt=0".into()]) {
        Err(ConfigError::Invalid { key, expected, found, .. }) => {
            assert_eq!((key.as_str(), expected.as_str(), found.as_str()), ("numerics.dt", "a finite number > 0", "0"))
        }
        other => panic!("expected ConfigError::Invalid, got {other:?}"),
    }
    assert!(
        matches!(config::load(p, Some("nope"), &[]), Err(ConfigError::UnknownPreset { preset, .. }) if preset == "nope")
    );
    assert!(matches!(config::load(Path::new("no-such.toml"), None, &[]), Err(ConfigError::Read { .. })));
}

#[test]
fn the_shipped_config_is_valid_under_every_preset() {
    for p in ["ci", "quick", "paper"] {
        config::load(Path::new("paper.toml"), Some(p), &[]).unwrap();
    }
}

#[test]
fn a_cycle_of_prerequisites_is_refused() {
    // sq_peak requires sq_wavelength, which requires sq_peak
    let base = std::fs::read_to_string("paper.toml").unwrap();
    let text = base.replacen("[claims.sq_peak]\n", "[claims.sq_peak]\nrequires = [\"sq_wavelength\"]\n", 1);
    assert_ne!(text, base);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cycle.toml");
    std::fs::write(&path, &text).unwrap();
    let err = config::load(&path, None, &[]).expect_err("a cycle must fail");
    let msg = format!("{err:#}");
    assert!(msg.contains("`claims.sq_peak.requires` must be no cycle of prerequisites"), "{msg}");
}
