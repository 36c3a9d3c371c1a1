//! The parameters of an experimental panel (`exp_panel` stage): its dataset's files, units and
//! the analysis slices it reads.

use crate::config::{ExperimentCfg, PanelKind, PressureCfg};
use crate::experiment::{read_edges, read_spots, read_trackmate_xml, CellFrame};
use anyhow::{anyhow, bail, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::PathBuf;

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExpParams {
    pub panel: String,
    pub kind: PanelKind,
    pub caption: String,
    pub preset: String,
    pub map: Option<String>,
    pub dataset: String,
    /// The dataset's short name on figures.
    pub label: String,
    pub description: String,
    pub licence: String,
    /// role -> sha256 of the file's content (keyed)
    pub files: BTreeMap<String, String>,
    /// role -> where the file is (not keyed: see `keyed_params`)
    #[serde(rename = "_paths")]
    pub paths: BTreeMap<String, String>,
    pub units: BTreeMap<String, f64>,
    #[serde(rename = "analysis.experiment")]
    pub exp: ExperimentCfg,
    #[serde(rename = "analysis.pressure")]
    pub pressure: PressureCfg,
    #[serde(rename = "analysis.gr.r_excl")]
    pub r_excl: f64,
    /// Claims decided by this panel alone: their verdicts go into the panel's JSON (absent:
    /// an unchecked panel, whose key and output are what they were before).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub claims: BTreeMap<String, crate::config::Claim>,
}

impl ExpParams {
    pub(crate) fn unit(&self, k: &str) -> Result<f64> {
        self.units
            .get(k)
            .copied()
            .ok_or_else(|| anyhow!("dataset `{}` needs `units.{k}` for panel {}", self.dataset, self.panel))
    }
    pub(crate) fn file(&self, k: &str) -> Option<PathBuf> {
        self.paths.get(k).map(PathBuf::from)
    }
    pub(crate) fn frames(&self) -> Result<Vec<CellFrame>> {
        if let Some(p) = self.file("edges") {
            Ok(read_edges(&p)?)
        } else if let Some(p) = self.file("spots") {
            Ok(read_spots(&p, self.unit("um_per_px")?, self.unit("s_per_frame")?)?)
        } else if let Some(p) = self.file("trackmate_xml") {
            Ok(read_trackmate_xml(&p, self.unit("um_per_px")?, self.unit("s_per_frame")?)?)
        } else {
            bail!("dataset `{}` has no `edges`, `spots` or `trackmate_xml` file (panel {})", self.dataset, self.panel)
        }
    }
}
