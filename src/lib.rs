//! episcale: rebuilds the figures of "Density-velocity relation is scale-dependent in
//! epithelial monolayers" (Lu, Ma, Doostmohammadi) from first principles.
//!
//! Dependencies point one way: `stages -> figures -> summary -> config`, `stages -> analysis
//! -> model`; `figures` draws typed data (`summary`, `analysis::mechanism`) and reads no files;
//! `pipeline` knows stages only through its trait; `stages` adapts the physics to the pipeline
//! and is the only layer that reads trajectories; `plan` turns paper.toml into a stage graph.
//! `claims` decides the paper's claims from typed replicate sets (`summary`, `analysis`) and
//! reads no files either. (`tests/suite/layers.rs` checks that `figures` and `claims` import
//! nothing above them.)

pub mod analysis;
pub mod calibration;
pub mod claims;
pub mod cli;
pub mod commands;
pub mod config;
pub mod csvio;
pub mod experiment;
pub mod figures;
pub mod model;
pub mod npy;
pub mod pipeline;
pub mod plan;
pub mod stages;
pub mod summary;
pub mod tables;
