//! A toy stage for testing and benchmarking the engine: its output is a hash of its params
//! and its inputs' bytes (or a constant), and it can sleep, log each run, or abort the process
//! halfway through writing (to test that a killed stage leaves no valid entry).

use super::hash::sha256_hex;
use super::stage::{RunCtx, Stage};
use anyhow::Result;
use serde::Deserialize;
use std::io::Write;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Params {
    value: serde_json::Value,
    #[serde(default)]
    constant: bool,
    #[serde(default)]
    sleep_ms: u64,
    /// Abort halfway through writing if this file exists (the key stays the same whether it
    /// exists or not, so a later build can recompute the very entry that was killed).
    #[serde(default)]
    abort_if_exists: Option<String>,
    /// Append the node name to this file on every run.
    #[serde(default)]
    log: Option<String>,
}

pub struct Synthetic;

impl Stage for Synthetic {
    fn id(&self) -> &'static str {
        "synthetic"
    }
    fn version(&self) -> u32 {
        1
    }
    fn describe(&self) -> &'static str {
        "toy stage for engine tests and benchmarks"
    }
    fn run(&self, ctx: &RunCtx) -> Result<()> {
        let p: Params = ctx.params()?;
        if let Some(log) = &p.log {
            let mut f = std::fs::OpenOptions::new().create(true).append(true).open(log)?;
            // one write(2) per line: O_APPEND keeps concurrent writers' lines whole
            f.write_all(format!("{}\n", ctx.node).as_bytes())?;
        }
        if p.sleep_ms > 0 {
            std::thread::sleep(std::time::Duration::from_millis(p.sleep_ms));
        }
        let mut acc = serde_json::to_string(&p.value)?;
        for (role, dir) in ctx.inputs {
            acc.push_str(role);
            acc.push_str(&std::fs::read_to_string(dir.join("out.txt"))?);
        }
        let body = if p.constant { "constant\n".to_string() } else { format!("{}\n", sha256_hex(acc.as_bytes())) };
        let path = ctx.out_file("out.txt");
        if p.abort_if_exists.as_ref().is_some_and(|f| std::path::Path::new(f).exists()) {
            let mut f = std::fs::File::create(&path)?;
            f.write_all(&body.as_bytes()[..body.len() / 2])?;
            f.sync_all()?;
            std::process::abort();
        }
        std::fs::write(path, body)?;
        Ok(())
    }
}
