//! The per-run numbers of a simulated panel, one set per start: what the panel stage writes
//! into `panel.json` and what the claims decide from.

use serde::{Deserialize, Serialize};

/// One run behind a replicate: where its stationary part began.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct RunInfo {
    pub role: String,
    pub t_start: f64,
    pub frames_used: usize,
    pub frames: usize,
    pub t_end: f64,
    pub stationary: bool,
    pub reasons: Vec<String>,
    /// Stationary means of the run's drifting observables (mean speed, mean area, ...).
    #[serde(default)]
    pub means: std::collections::BTreeMap<String, f64>,
    /// The observables not shown stationary in this run, with why (a claim leaves the run out
    /// where it uses one of them).
    #[serde(default)]
    pub failed: std::collections::BTreeMap<String, String>,
}

impl RunInfo {
    /// Whether every observable in `needs` was shown stationary (a run summarised before the
    /// per-observable tests: its overall flag).
    pub fn stationary_for(&self, needs: &[&str]) -> bool {
        if self.failed.is_empty() {
            return self.stationary;
        }
        needs.iter().all(|n| !self.failed.contains_key(*n))
    }
}

/// The per-replicate numbers of one start (what the verdicts are computed from).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, Default)]
pub struct ReplicateSet {
    pub start: String,
    pub runs: Vec<RunInfo>,
    /// wincorr: window sides (D), which have enough windows, r per replicate, halves.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub d: Vec<f64>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub trusted: Vec<bool>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub r: Vec<Vec<Option<f64>>>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub r_halves: Vec<[Vec<Option<f64>>; 2]>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub crossover: Vec<Option<f64>>,
    /// gr: segregation length per replicate (D), halves, and the range searched.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub segregation: Vec<Option<f64>>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub segregation_halves: Vec<[Option<f64>; 2]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub r_max: Option<f64>,
    /// gr: bin centres (D) and each replicate's g_cross and g_all, and its measured cell
    /// spacing (D, from the area per cell): what the other definitions and units read.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub gr_r: Vec<f64>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub g_hl: Vec<Vec<f64>>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub g_all: Vec<Vec<f64>>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub spacing_area: Vec<Option<f64>>,
    /// gr: the first-neighbour shell (D) that the segregation crossing skips.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub r_excl: Option<f64>,
    /// sq: per box size, S per replicate (stationary snapshots), q (1/D), low-q bounds.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub sq: Vec<SqReplicates>,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct SqReplicates {
    #[serde(rename = "box")]
    pub box_size: usize,
    pub q: Vec<f64>,
    pub s: Vec<Vec<f64>>,
    pub t_start: Vec<f64>,
    pub snapshots: Vec<usize>,
    /// Whether each replicate's run passed its drift test.
    #[serde(default)]
    pub stationary: Vec<bool>,
    pub split_diameters: f64,
    pub unresolved_bins: usize,
}

/// What a box-scale statistic (S(q) at low q) needs shown stationary in a run.
pub const BOX_SCALE: &[&str] = &["mean_speed", "mean_area_ratio", "density_q1", "pressure_q1"];
