//! episcale: rebuilds the figures of "Density-velocity relation is scale-dependent in
//! epithelial monolayers" (Lu, Ma, Doostmohammadi) from first principles.
//!
//! Dependencies point one way: `figures -> analysis -> model`; `pipeline` knows stages only
//! through its trait; `stages` adapts the physics to the pipeline; `plan` turns paper.toml
//! into a stage graph.

pub mod analysis;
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
