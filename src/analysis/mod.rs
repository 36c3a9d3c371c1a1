//! Analyses, one observable per file (definitions: ANALYSIS.md). Pure functions of arrays;
//! units are whatever the caller passes (the stages pass lattice units and convert lengths to
//! cell diameters for reporting).

pub mod equil;
pub mod global;
pub mod pressure;
pub mod rdf;
pub mod sq;
pub mod stats;
pub mod verdict;
pub mod wincorr;
