//! The `calibration` stage: every claim rule of paper.toml against its null
//! ([`crate::calibration::table`], a Monte Carlo with a fixed seed), computed once per set of
//! claims and read by every party that prints a verdict: the panels' and composites' marks,
//! `check`'s verdicts.json and the report. A claim whose rule fails it decides nothing
//! ([`crate::calibration::apply`]), wherever its verdict is shown.

use super::{read_typed, write_json};
use crate::calibration::CalibrationRow;
use crate::config::Claim;
use crate::pipeline::role::Port;
use crate::pipeline::{RunCtx, Stage};
use anyhow::Result;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// Monte Carlo draws per calibration row, and its seed (the table is committed output).
pub const DRAWS: usize = 2000;
pub const SEED: u64 = 2029;

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationParams {
    /// Every claim of the configuration (the table's seeds run through them in order).
    pub claims: BTreeMap<String, Claim>,
    /// Each r(d) panel's trusted window sides (D): [`crate::calibration::windows`].
    pub windows: BTreeMap<String, Vec<f64>>,
    pub draws: usize,
    pub seed: u64,
}

/// The stage's output: the table, with its draws and seed.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationFile {
    pub draws: usize,
    pub seed: u64,
    pub rows: Vec<CalibrationRow>,
}

impl CalibrationFile {
    /// The file of a built `calibration` entry (its output folder).
    pub fn read(dir: &Path) -> Result<Self> {
        read_typed(&dir.join("calibration.json"), "a calibration table")
    }

    /// The table a stage reads from its `calibration` input.
    pub fn of_input(ctx: &RunCtx) -> Result<Self> {
        Self::read(ctx.input(Port::Calibration)?)
    }

    /// Decide `rows` under the table: a claim whose rule fails its calibration decides nothing
    /// ([`crate::calibration::apply`]).
    pub fn apply(&self, rows: &mut [crate::claims::VerdictRow]) {
        for r in rows {
            crate::calibration::apply(r, &self.rows);
        }
    }
}

pub struct CalibrationStage;

impl Stage for CalibrationStage {
    fn id(&self) -> &'static str {
        crate::stages::StageId::Calibration.as_str()
    }
    fn version(&self) -> u32 {
        1
    }
    fn describe(&self) -> &'static str {
        "every claim rule against its null: false-verdict rate and power, Monte Carlo (fixed seed)"
    }
    fn run(&self, ctx: &RunCtx) -> Result<()> {
        let p: CalibrationParams = ctx.params()?;
        let rows = crate::calibration::table(&p.claims, &p.windows, p.draws, p.seed);
        write_json(&ctx.out_file("calibration.json"), &CalibrationFile { draws: p.draws, seed: p.seed, rows })
    }
}
