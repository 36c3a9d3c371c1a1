//! The concrete stages: adapters from the physics and analyses to the pipeline's [`Stage`]
//! trait. Each declares its id, version and typed params once; the registry drives `list`,
//! validation and the DAG.

pub mod analyses;
pub mod calibration;
pub mod experiment;
pub mod panel;
pub mod panel_file;
mod panels;
pub mod replicates;
pub mod simulate;
pub mod stationarity;
pub mod study;
pub mod sweep;
pub mod tfm;
pub mod verdicts_file;

pub use crate::pipeline::StageId;
pub(crate) use panels::{simulation_kind, PerRun};

use crate::pipeline::Registry;
use anyhow::{Context, Result};
use std::path::Path;

/// The stage of each kind (exhaustive: a new kind does not compile without its stage).
pub fn stage_of(id: StageId) -> Box<dyn crate::pipeline::Stage> {
    match id {
        StageId::Simulate => Box::new(simulate::Simulate),
        StageId::Stationarity => Box::new(stationarity::StationarityStage),
        StageId::Pressure => Box::new(analyses::Pressure),
        StageId::Gr => Box::new(analyses::Gr),
        StageId::Sq => Box::new(analyses::Sq),
        StageId::Wincorr => Box::new(analyses::Wincorr),
        StageId::Panel => Box::new(panel::PanelSummary),
        StageId::ExpPanel => Box::new(experiment::ExpPanel),
        StageId::Bism => Box::new(tfm::BismStage),
        StageId::PivStack => Box::new(tfm::PivStack),
        StageId::FttcStack => Box::new(tfm::FttcStack),
        StageId::Render => Box::new(panel::Render),
        StageId::Composite => Box::new(panel::CompositeStage),
        StageId::SimulateProbe => Box::new(study::SimulateProbe),
        StageId::Study => Box::new(study::Study),
        StageId::Shape => Box::new(sweep::Shape),
        StageId::Sweep => Box::new(sweep::Sweep),
        StageId::RenderSweep => Box::new(sweep::RenderSweep),
        StageId::Calibration => Box::new(calibration::CalibrationStage),
    }
}

/// Every stage kind episcale knows (the engine tests' toy `synthetic` stage, which can abort
/// the process, is not one of them: tests and benches register it themselves).
pub fn registry() -> Registry {
    let mut r = Registry::new();
    for id in StageId::ALL {
        r.add(stage_of(id));
    }
    r
}

/// Write JSON (pretty, trailing newline).
pub fn write_json(path: &Path, v: &impl serde::Serialize) -> Result<()> {
    let mut s = serde_json::to_string_pretty(v)?;
    s.push('\n');
    std::fs::write(path, s).with_context(|| format!("writing {}", path.display()))
}

/// Read a committed typed file (`what`: "a panel file", ...): a field that does not fit the
/// type is named by its path in the message.
pub fn read_typed<T: serde::de::DeserializeOwned>(path: &Path, what: &str) -> Result<T> {
    let b = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    let mut de = serde_json::Deserializer::from_slice(&b);
    serde_path_to_error::deserialize(&mut de)
        .map_err(|e| anyhow::anyhow!("{}: not {what}: at `{}`: {}", path.display(), e.path(), e.inner()))
}

/// Write a committed typed file atomically, pretty, its keys sorted and without a trailing
/// newline (the bytes of every earlier verdicts.json and comparison.json).
pub fn write_sorted(path: &Path, v: &impl serde::Serialize) -> Result<()> {
    let text = serde_json::to_string_pretty(&serde_json::to_value(v)?)?;
    crate::pipeline::store::write_atomic(path, text.as_bytes()).with_context(|| format!("writing {}", path.display()))
}

pub fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let b = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    serde_json::from_slice(&b).with_context(|| format!("parsing {}", path.display()))
}

/// Round to `sig` significant figures (for summaries and snapshots).
pub use crate::summary::sig;

#[cfg(test)]
mod tests {
    use super::{stage_of, StageId};

    /// Each kind's stage answers that kind's id, and every id parses back to its kind.
    #[test]
    fn every_stage_answers_its_own_id() {
        for id in StageId::ALL {
            assert_eq!(stage_of(id).id(), id.as_str(), "the stage of {id:?}");
            assert_eq!(StageId::parse(id.as_str()), Some(id));
        }
        assert_eq!(StageId::parse("synthetic"), None);
    }

    #[test]
    fn the_production_registry_has_no_test_stage() {
        let ids: Vec<&str> = super::registry().ids().collect();
        assert!(ids.contains(&"simulate") && ids.contains(&"render"), "{ids:?}");
        assert!(!ids.contains(&"synthetic"), "the toy stage that can abort the process is registered: {ids:?}");
    }
}
