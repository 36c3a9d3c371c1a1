//! Analyses, one observable per file (definitions: ANALYSIS.md). Pure functions of arrays;
//! units are whatever the caller passes (the stages pass lattice units and convert lengths to
//! cell diameters for reporting).

pub mod arrest;
pub mod equil;
pub mod global;
pub mod mechanism;
pub mod pressure;
pub mod rdf;
pub mod relaxation;
pub mod sq;
pub mod stats;
pub mod twostage;
pub mod verdict;
pub mod wincorr;

/// A standard normal draw (Box-Muller) for the unit tests' synthetic series.
#[cfg(test)]
pub(crate) fn normal(rng: &mut rand_pcg::Pcg64) -> f64 {
    crate::model::init::normal(rng)
}
