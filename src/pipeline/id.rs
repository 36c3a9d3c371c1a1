//! Every stage kind by one typed name: the planner adds its nodes by it, each stage answers it
//! as its id, the registry holds exactly these (a test checks both ways), and `slurm.batch` and
//! `slurm.resources` are checked against them when paper.toml is loaded.

use std::fmt::Display;

#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum StageId {
    Simulate,
    Stationarity,
    Pressure,
    Gr,
    Sq,
    Wincorr,
    Panel,
    ExpPanel,
    Bism,
    PivStack,
    FttcStack,
    Render,
    Composite,
    SimulateProbe,
    Study,
    Shape,
    Sweep,
    RenderSweep,
    Calibration,
}

impl StageId {
    pub const ALL: [StageId; 19] = [
        StageId::Simulate,
        StageId::Stationarity,
        StageId::Pressure,
        StageId::Gr,
        StageId::Sq,
        StageId::Wincorr,
        StageId::Panel,
        StageId::ExpPanel,
        StageId::Bism,
        StageId::PivStack,
        StageId::FttcStack,
        StageId::Render,
        StageId::Composite,
        StageId::SimulateProbe,
        StageId::Study,
        StageId::Shape,
        StageId::Sweep,
        StageId::RenderSweep,
        StageId::Calibration,
    ];

    /// The id a cache entry's spec and `slurm.batch` spell.
    pub fn as_str(self) -> &'static str {
        match self {
            StageId::Simulate => "simulate",
            StageId::Stationarity => "stationarity",
            StageId::Pressure => "pressure",
            StageId::Gr => "gr",
            StageId::Sq => "sq",
            StageId::Wincorr => "wincorr",
            StageId::Panel => "panel",
            StageId::ExpPanel => "exp_panel",
            StageId::Bism => "bism",
            StageId::PivStack => "piv_stack",
            StageId::FttcStack => "fttc_stack",
            StageId::Render => "render",
            StageId::Composite => "composite",
            StageId::SimulateProbe => "simulate_probe",
            StageId::Study => "study",
            StageId::Shape => "shape",
            StageId::Sweep => "sweep",
            StageId::RenderSweep => "render_sweep",
            StageId::Calibration => "calibration",
        }
    }

    pub fn parse(s: &str) -> Option<StageId> {
        StageId::ALL.into_iter().find(|id| id.as_str() == s)
    }

    /// The first segment of its nodes' names (`gr` of `gr/base/L400/lattice/seed1`): the id,
    /// shortened for the stacks and probes, and `render` for every renderer.
    pub fn node_prefix(self) -> &'static str {
        match self {
            StageId::PivStack => "piv",
            StageId::FttcStack => "fttc",
            StageId::SimulateProbe => "probe",
            StageId::RenderSweep => "render",
            other => other.as_str(),
        }
    }

    /// The name of this kind's node for `rest` (`gr/<rest>`).
    pub fn node(self, rest: impl Display) -> String {
        format!("{}/{rest}", self.node_prefix())
    }

    /// Whether a node of this kind runs the simulator.
    pub fn simulates(self) -> bool {
        matches!(self, StageId::Simulate | StageId::SimulateProbe)
    }
}

impl Display for StageId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}
