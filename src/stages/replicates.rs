//! A run's replicate record ([`RunInfo`]) read from its stationarity stage.

use super::stationarity::Stationary;
use crate::claims::replicates::RunInfo;
use anyhow::Result;

/// The run in `dir` (role `role`) as its replicate record: where its stationary part began,
/// its stationary means and the tests it failed.
pub fn run_info(role: &str, dir: &std::path::Path) -> Result<RunInfo> {
    Ok(record(role, &super::stationarity::read_stationary(dir)?))
}

/// A run's stationarity record `st` as its replicate record (role `role`).
pub fn record(role: &str, st: &Stationary) -> RunInfo {
    RunInfo {
        role: role.to_string(),
        t_start: st.t_start,
        frames_used: st.frames_used,
        frames: st.frames,
        t_end: st.t_end,
        stationary: st.stationary,
        reasons: st.reasons.clone(),
        means: st.observables.iter().filter_map(|o| Some((o.name.clone(), o.mean?))).collect(),
        failed: st
            .tests
            .iter()
            .filter(|x| !x.passed)
            .map(|x| (x.name.clone(), x.reason.clone().unwrap_or_default()))
            .collect(),
    }
}
