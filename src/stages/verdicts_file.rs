//! `verdicts.json`, the committed table of a preset's claims: one type, written by `check` and
//! read by the report, the README generator and `check --against`; and `comparison.json`, what
//! `check --against` writes (a numerical control's estimates against another preset's).

use crate::analysis::mechanism::{Fit, RelationVerdict};
use crate::claims::VerdictRow;
use anyhow::Result;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The claims' verdicts of one preset, and the verdict of every sweep it names.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct VerdictsFile {
    pub preset: String,
    pub verdicts: Vec<VerdictEntry>,
    pub sweeps: Vec<SweepOutcome>,
}

/// One claim's row.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct VerdictEntry {
    pub row: VerdictRow,
}

/// A sweep's relation verdict, or why there is none (a sweep costs hours: `check` reads a
/// built one and never runs it).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum SweepOutcome {
    Built {
        sweep: String,
        verdict: RelationVerdict,
        why: String,
        fit: Option<Fit>,
        points_in_fit: usize,
        points: usize,
    },
    NotBuilt {
        sweep: String,
        verdict: NotBuilt,
        why: String,
    },
}

/// The verdict of a sweep that is not in the cache.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
pub enum NotBuilt {
    #[serde(rename = "not built")]
    NotBuilt,
}

impl SweepOutcome {
    /// The sweep's target (`sweep-<name>`).
    pub fn sweep(&self) -> &str {
        match self {
            SweepOutcome::Built { sweep, .. } | SweepOutcome::NotBuilt { sweep, .. } => sweep,
        }
    }

    /// The verdict as the file spells it (`proportional_slope_1`, `not built`).
    pub fn verdict_name(&self) -> &'static str {
        match self {
            SweepOutcome::Built { verdict, .. } => verdict.name(),
            SweepOutcome::NotBuilt { .. } => "not built",
        }
    }

    pub fn why(&self) -> &str {
        match self {
            SweepOutcome::Built { why, .. } | SweepOutcome::NotBuilt { why, .. } => why,
        }
    }

    pub fn is_built(&self) -> bool {
        matches!(self, SweepOutcome::Built { .. })
    }
}

impl VerdictsFile {
    pub fn read(path: &Path) -> Result<VerdictsFile> {
        super::read_typed(path, "a verdicts file")
    }

    pub fn write(&self, path: &Path) -> Result<()> {
        super::write_sorted(path, self)
    }

    /// The rows, each with the weight 0 that the tables' row type carries.
    pub fn rows(&self) -> Vec<(VerdictRow, f64)> {
        self.verdicts.iter().map(|e| (e.row.clone(), 0.0)).collect()
    }

    pub fn row(&self, claim: &str) -> Option<&VerdictRow> {
        self.verdicts.iter().map(|e| &e.row).find(|r| r.claim == claim)
    }
}

/// `comparison.json`: every claim's estimates (per start and stratified) against those of
/// another verdicts.json, as `check --against` writes it.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ComparisonFile {
    /// The verdicts file compared with.
    pub against: String,
    pub preset: String,
    pub rows: Vec<ComparisonRow>,
}

/// One claim and start: the difference of the two settings' run means (this one minus the
/// other) with its 90 % Welch interval, against the claim's `starts_margin` (a TOST).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ComparisonRow {
    pub claim: String,
    pub difference: Option<f64>,
    pub equivalent: Equivalence,
    pub hi: Option<f64>,
    pub lo: Option<f64>,
    /// None where the claim declares no margin.
    pub margin: Option<f64>,
    /// Runs with a value: this setting, the other.
    pub n: [usize; 2],
    pub ours: Option<f64>,
    /// A start, or "stratified" (the claim's pooled estimate).
    pub start: String,
    pub theirs: Option<f64>,
}

/// The TOST's outcome for one row.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
pub enum Equivalence {
    /// The 90 % interval lies inside +- margin.
    #[serde(rename = "equivalent")]
    Equivalent,
    /// The 90 % interval lies wholly beyond the margin.
    #[serde(rename = "different")]
    Different,
    #[serde(rename = "not shown equivalent")]
    NotShown,
    /// A side has fewer than two runs with a value.
    #[serde(rename = "no interval")]
    NoInterval,
}

impl Equivalence {
    pub fn as_str(&self) -> &'static str {
        match self {
            Equivalence::Equivalent => "equivalent",
            Equivalence::Different => "different",
            Equivalence::NotShown => "not shown equivalent",
            Equivalence::NoInterval => "no interval",
        }
    }
}

impl ComparisonFile {
    pub fn read(path: &Path) -> Result<ComparisonFile> {
        super::read_typed(path, "a comparison file")
    }

    pub fn write(&self, path: &Path) -> Result<()> {
        super::write_sorted(path, self)
    }
}
