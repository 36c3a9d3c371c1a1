//! All integration tests, in one binary (modules under tests/suite/).
#[path = "suite/analysis.rs"]
mod analysis;
#[path = "suite/bad_inputs.rs"]
mod bad_inputs;
#[path = "suite/bism.rs"]
mod bism;
#[path = "suite/cache.rs"]
mod cache;
#[path = "suite/calibration.rs"]
mod calibration;
#[path = "suite/cli.rs"]
mod cli;
#[path = "suite/common.rs"]
mod common;
#[path = "suite/config_errors.rs"]
mod config_errors;
#[path = "suite/explain.rs"]
mod explain;
#[path = "suite/fttc.rs"]
mod fttc;
#[path = "suite/layers.rs"]
mod layers;
#[path = "suite/panels.rs"]
mod panels;
#[path = "suite/physics.rs"]
mod physics;
#[path = "suite/piv.rs"]
mod piv;
#[path = "suite/report.rs"]
mod report;
#[path = "suite/slurm.rs"]
mod slurm;
#[path = "suite/sweep.rs"]
mod sweep;
#[path = "suite/verdicts.rs"]
mod verdicts;
