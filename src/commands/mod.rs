//! What each CLI command does. Returns the process exit code.

pub mod standalone;

mod build;
mod cache;
mod check;
mod measured;
mod simulate;

pub mod arrest;
pub mod bracket;
pub mod decide;
pub mod readme;
pub mod relaxation;
pub mod report;

use crate::cli::ConfigArgs;
use crate::config::{self, Loaded};
use crate::pipeline::Store;
use anyhow::Result;
use std::path::PathBuf;

pub(crate) fn load(cfg: &ConfigArgs) -> Result<Loaded> {
    // (slurm.batch and slurm.resources are checked against the stage kinds there)
    Ok(config::load(&cfg.config, cfg.preset.as_deref(), &cfg.sets)?)
}

/// Where a preset's figures go: `figures_dir` for the file's default preset, and
/// `figures_dir/<preset>/` for every other one, so that no preset overwrites another's.
pub fn figures_dir_of(l: &Loaded) -> PathBuf {
    let base = l.resolve(&l.config.figures_dir);
    if l.preset == l.config.default_preset {
        base
    } else {
        base.join(&l.preset)
    }
}

pub(crate) fn store_of(l: &Loaded) -> Store {
    Store::new(l.resolve(&l.config.cache_dir))
}

pub use build::{build, simulation_cost, simulation_rate, slurm_hours};
pub use cache::{exec, exec_node, explain, explain_text, gc, list, status};
pub use check::{
    apply_calibration, calibration_rows, calibration_table, check, read_view, sweep_verdicts, verdict_rows,
    verdict_table, CALIBRATION_DRAWS, CALIBRATION_SEED,
};
pub(crate) use measured::MeasuredRuns;
pub use simulate::simulate;
