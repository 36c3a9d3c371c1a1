//! A corpus of bad inputs (tests/bad_inputs/*.case): one case per file, for every standalone
//! command and every data reader. Each case names the command (`run:`) or the reader
//! (`read:`), the files it needs (`--- name` sections, generated here), and the message the
//! error must contain (`expect:`). Every case must fail with that message: no exit 0, no panic
//! (exit 101), no abort (134) or signal, and no dump (stderr under 2 000 characters).
//!
//! File sections:
//! - `--- NAME` then text lines: a text file (NAME may hold folders);
//! - `--- npy NAME SHAPE DTYPE` then whitespace-separated values: a .npy whose header says
//!   SHAPE (comma-separated) and whose body holds the values as given (so a case can lie);
//! - `--- copy NAME FROM [truncate=N] [garble=AT:LEN]`: a file of the repository, cut to N
//!   bytes or with LEN bytes from AT inverted.

use std::path::Path;
use std::process::Command;

struct Case {
    name: String,
    run: Option<String>,
    read: Option<String>,
    expect: String,
}

fn write_npy(path: &Path, shape: &str, dtype: &str, values: &str) {
    let shape: Vec<usize> = shape.split(',').map(|s| s.parse().unwrap()).collect();
    let mut b = episcale::npy::header(dtype, &shape);
    for v in values.split_whitespace() {
        let x: f64 = v.parse().unwrap();
        match dtype {
            "<f8" => b.extend_from_slice(&x.to_le_bytes()),
            "<f4" => b.extend_from_slice(&(x as f32).to_le_bytes()),
            _ => b.push(x as u8),
        }
    }
    std::fs::write(path, b).unwrap();
}

/// Parse a case and write its files into `dir`.
fn load(path: &Path, dir: &Path) -> Case {
    let text = std::fs::read_to_string(path).unwrap();
    let d = dir.display().to_string();
    let mut case =
        Case { name: path.file_stem().unwrap().to_string_lossy().into(), run: None, read: None, expect: String::new() };
    let mut sections: Vec<(String, Vec<String>)> = Vec::new();
    for line in text.lines() {
        if let Some(h) = line.strip_prefix("--- ") {
            sections.push((h.to_string(), Vec::new()));
        } else if let Some((_, body)) = sections.last_mut() {
            body.push(line.to_string());
        } else if let Some(v) = line.strip_prefix("run: ") {
            case.run = Some(v.replace("{dir}", &d));
        } else if let Some(v) = line.strip_prefix("read: ") {
            case.read = Some(v.replace("{dir}", &d));
        } else if let Some(v) = line.strip_prefix("expect: ") {
            case.expect = v.replace("{dir}", &d);
        }
    }
    for (head, body) in sections {
        let w: Vec<&str> = head.split_whitespace().collect();
        match w[0] {
            "npy" => write_npy(&dir.join(w[1]), w[2], w[3], &body.join(" ")),
            "copy" => {
                let mut b = std::fs::read(w[2]).unwrap_or_else(|e| panic!("{}: {}: {e}", case.name, w[2]));
                for opt in &w[3..] {
                    if let Some(n) = opt.strip_prefix("truncate=") {
                        b.truncate(n.parse().unwrap());
                    } else if let Some(g) = opt.strip_prefix("garble=") {
                        let (at, len) = g.split_once(':').unwrap();
                        let at: usize = at.parse().unwrap();
                        for x in &mut b[at..at + len.parse::<usize>().unwrap()] {
                            *x = !*x;
                        }
                    }
                }
                std::fs::write(dir.join(w[1]), b).unwrap();
            }
            name => {
                let mut s = body.join("\n");
                if !s.is_empty() {
                    s.push('\n');
                }
                if let Some(parent) = dir.join(name).parent() {
                    std::fs::create_dir_all(parent).unwrap();
                }
                std::fs::write(dir.join(name), s).unwrap();
            }
        }
    }
    assert!(!case.expect.is_empty(), "{}: no `expect:` line", case.name);
    assert!(case.run.is_some() != case.read.is_some(), "{}: give exactly one of `run:` and `read:`", case.name);
    case
}

/// A data reader by name, on a file (and its arguments).
fn read(spec: &str) -> anyhow::Result<()> {
    use episcale::experiment as ex;
    let w: Vec<&str> = spec.split_whitespace().collect();
    let p = Path::new(w[1]);
    match w[0] {
        "table" => episcale::csvio::Table::read(p).map(|_| ()).map_err(Into::into),
        "grid_csv" => episcale::csvio::read_grid(p).map(|_| ()).map_err(Into::into),
        "grid" => ex::mat::read_grid_spec(w[1]).map(|_| ()).map_err(Into::into),
        "npy" => episcale::npy::read(p).map(|_| ()).map_err(Into::into),
        "image" => ex::image::read(p).map(|_| ()).map_err(Into::into),
        "mat" => ex::mat::read(p).and_then(|m| m.grid(w[2]).map(|_| ())).map_err(Into::into),
        "edges" => ex::read_edges(p).map(|_| ()).map_err(Into::into),
        "grid_statistics" => ex::read_grid_statistics(p).map(|_| ()).map_err(Into::into),
        "pivlab" => ex::read_pivlab_txt(p).map(|_| ()).map_err(Into::into),
        "spots" => ex::read_spots(p, 1.0, 1.0).map(|_| ()).map_err(Into::into),
        "trackmate" => ex::read_trackmate_xml(p, 1.0, 1.0).map(|_| ()).map_err(Into::into),
        r => panic!("unknown reader `{r}`"),
    }
}

#[test]
fn every_bad_input_fails_with_its_message() {
    let mut cases: Vec<_> = std::fs::read_dir("tests/bad_inputs")
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "case"))
        .collect();
    cases.sort();
    let mut failures = Vec::new();
    for path in &cases {
        let dir = tempfile::tempdir().unwrap();
        let case = load(path, dir.path());
        let (msg, bad_exit) = if let Some(cmd) = &case.run {
            let args: Vec<&str> = cmd.split_whitespace().collect();
            let o = Command::new(env!("CARGO_BIN_EXE_episcale"))
                .args(&args)
                .env_remove("EPISCALE_IGNORE_MEMORY")
                .current_dir(env!("CARGO_MANIFEST_DIR"))
                .output()
                .unwrap();
            let code = o.status.code();
            let bad = match code {
                Some(0) => Some("exit 0".to_string()),
                Some(101) => Some("a panic (exit 101)".into()),
                Some(134) => Some("an abort (exit 134)".into()),
                None => Some("a signal".into()),
                _ => None,
            };
            (String::from_utf8_lossy(&o.stderr).to_string(), bad)
        } else {
            let spec = case.read.clone().unwrap();
            match std::panic::catch_unwind(|| read(&spec)) {
                Ok(Ok(())) => (String::new(), Some("success".to_string())),
                Ok(Err(e)) => (format!("{e:#}"), None),
                Err(_) => (String::new(), Some("a panic".to_string())),
            }
        };
        if let Some(b) = bad_exit {
            failures.push(format!("{}: {b}\n    {}", case.name, msg.trim()));
        } else if !msg.contains(&case.expect) {
            failures.push(format!("{}:\n    expected: {}\n    got: {}", case.name, case.expect, msg.trim()));
        } else if msg.len() > 2000 {
            failures.push(format!("{}: a {}-character message (a dump?)", case.name, msg.len()));
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} bad-input cases failed:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
    assert!(cases.len() >= 60, "expected at least 60 bad-input cases, found {}", cases.len());
    eprintln!("{} bad-input cases, all refused with their message", cases.len());
}
