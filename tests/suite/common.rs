//! Helpers shared by the integration tests.

use serde_json::Value;

/// Round every number in a JSON value to `sig` significant figures (snapshots hold computed
/// numbers at a stated precision, never raw floats).
pub fn round_json(v: &Value, sig: i32) -> Value {
    match v {
        Value::Number(n) => {
            if let Some(i) = n.as_i64() {
                return Value::from(i);
            }
            let x = n.as_f64().unwrap();
            serde_json::json!(episcale::stages::sig(x, sig))
        }
        Value::Array(a) => Value::Array(a.iter().map(|x| round_json(x, sig)).collect()),
        Value::Object(m) => Value::Object(m.iter().map(|(k, x)| (k.clone(), round_json(x, sig))).collect()),
        other => other.clone(),
    }
}

/// The `ci` preset of paper.toml with these `--set` overrides, quiet.
pub fn ci_cfg(sets: Vec<String>) -> episcale::cli::ConfigArgs {
    episcale::cli::ConfigArgs {
        config: std::path::PathBuf::from("paper.toml"),
        preset: Some("ci".into()),
        sets,
        quiet: true,
    }
}

/// `--set` overrides that point the cache and figures at a temporary folder.
pub fn temp_sets(dir: &std::path::Path) -> Vec<String> {
    vec![
        format!("cache_dir=\"{}\"", dir.join("cache").display()),
        format!("figures_dir=\"{}\"", dir.join("figures").display()),
    ]
}

/// Replace 12-hex-digit short keys by `<key>`.
pub fn redact_keys(s: &str) -> String {
    let mut out = String::new();
    let b = s.as_bytes();
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'('
            && i + 13 < b.len()
            && b[i + 13] == b')'
            && b[i + 1..i + 13].iter().all(|c| c.is_ascii_hexdigit())
        {
            out.push_str("(<key>)");
            i += 14;
        } else {
            out.push(b[i] as char);
            i += 1;
        }
    }
    out
}
