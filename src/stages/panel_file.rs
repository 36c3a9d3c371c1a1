//! The panel file: what a panel stage writes as `panel.json`, what the render stage copies
//! beside the figure as `<panel>.json` (with the map's colour limits), and what the composite,
//! the verdicts, the report and the tests read back. One type for every party, with its enums
//! (the panel kind, the verdicts, the pressure, the starts) kept as enums through serde: a
//! renamed variant or field is a compile error wherever it is read, not a silent `?`.
//!
//! The kind-specific part is one sum type, [`PanelBody`](crate::summary::PanelBody), tagged by
//! the panel kind, so a kind cannot be paired with another kind's data:
//!
//! ```
//! use episcale::summary::{NoKeys, PanelBody, PressureMapCurves};
//! let curves = PressureMapCurves { box_size: 400, time: None, p_min: 0.0, p_max: 1.0, field: "P_osm".into() };
//! let b = PanelBody::PressureMap { key_numbers: NoKeys {}, curves };
//! assert_eq!(b.kind(), episcale::config::PanelKind::PressureMap);
//! ```
//!
//! ```compile_fail
//! // a drift panel carrying a pressure map's curves does not compile
//! use episcale::summary::{NoKeys, PanelBody, PressureMapCurves};
//! let curves = PressureMapCurves { box_size: 400, time: None, p_min: 0.0, p_max: 1.0, field: "P_osm".into() };
//! let b = PanelBody::Drift { key_numbers: NoKeys {}, curves };
//! ```
//!
//! The bytes are those of a JSON object with sorted keys: the file is turned into a
//! `serde_json::Value` (whose maps are ordered by key) before it is printed.

use crate::claims::replicates::ReplicateSet;
use crate::claims::VerdictRow;
use crate::config::PanelKind;
use crate::summary::{nan_f64, PanelBody, Source};
use anyhow::Result;
use serde::{Deserialize, Serialize};
use std::path::Path;

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct PanelFile {
    pub panel: String,
    pub preset: String,
    pub caption: String,
    pub source: Source,
    /// `kind`, `key_numbers` and `curves`.
    #[serde(flatten)]
    pub body: PanelBody,
    pub flags: Vec<String>,
    /// Simulation panels: the per-run numbers of each start, as the verdicts read them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub replicates: Option<Vec<ReplicateSet>>,
    /// The verdicts of the claims this panel decides alone (simulation panels always carry
    /// the list; an experimental panel only when a claim is declared on it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub verdicts: Option<Vec<VerdictRow>>,
    /// A heat map's colour limits and how much of the field they clip (written by the render
    /// stage beside the figure).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub colour_limits: Option<ColourLimits>,
}

/// The colour limits of a drawn heat map.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct ColourLimits {
    #[serde(deserialize_with = "nan_f64")]
    pub low: f64,
    #[serde(deserialize_with = "nan_f64")]
    pub high: f64,
    /// Fractions of the field below `low` and above `high`.
    #[serde(deserialize_with = "nan_f64")]
    pub clipped_below: f64,
    #[serde(deserialize_with = "nan_f64")]
    pub clipped_above: f64,
    /// The colour scale: `"sequential"` or `{"diverging": {"centre": ..}}`.
    pub scale: crate::figures::ColourScale,
}

impl PanelFile {
    pub fn kind(&self) -> PanelKind {
        self.body.kind()
    }

    pub fn read(path: &Path) -> Result<PanelFile> {
        super::read_typed(path, "a panel file")
    }

    /// Written with its keys sorted (the bytes every earlier panel file has).
    pub fn write(&self, path: &Path) -> Result<()> {
        super::write_json(path, &serde_json::to_value(self)?)
    }

    /// What the verdicts read of the panel: its replicate sets and key numbers.
    pub fn view(&self) -> crate::claims::PanelView {
        crate::claims::PanelView {
            sets: self.sets().to_vec(),
            key_numbers: self.body.key_numbers().into_iter().map(|(k, v)| (k.to_string(), v.clone())).collect(),
        }
    }

    /// The replicate sets (none for an experimental panel).
    pub fn sets(&self) -> &[ReplicateSet] {
        self.replicates.as_deref().unwrap_or_default()
    }
}
