//! The panel kinds, one module each. A simulation kind says what it reads from its runs'
//! analyses into each start's replicate set and how it summarises them into its panel file's
//! body; an experimental kind how it summarises its dataset's files. The panel
//! stages (`stages::panel`, `stages::experiment`) are written once over [`SimulationKind`] and
//! [`ExperimentKind`]; [`simulation_kind`] and [`experiment_kind`] list the kinds. (How a kind is drawn is a pure function of its typed data in `figures`, which
//! sits below the stages.)

mod drift;
mod exp_global;
mod exp_params;
mod exp_stress;
mod exp_windows;
mod gr;
mod pressure_map;
mod sq;
mod wincorr;

use crate::claims::replicates::ReplicateSet;
use crate::config::{PanelKind, Statistic};
use crate::pipeline::role::{Replicate, Role};
use crate::pipeline::RunCtx;
use crate::summary::{ByStart, KeyNumber, PanelBody, RunCurve, StartCurve};
use anyhow::Result;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PanelParams {
    pub panel: String,
    pub kind: PanelKind,
    pub caption: String,
    pub preset: String,
    /// Where the data came from (scenario, sizes, seeds, numerics).
    pub source: crate::summary::Source,
    pub r_excl: f64,
    /// Placements of the replicate sets (primary first; `alt/` roles hold the second).
    pub starts: Vec<String>,
    /// Claims decided by this panel alone (paper.toml `[claims]`): their verdicts go into the
    /// panel's JSON.
    pub claims: std::collections::BTreeMap<String, crate::config::Claim>,
}

/// A start's replicate roles with their directories: `pick(stationary, size)` gives the
/// stationary parts (or the analyses) of this start, of one box or of all.
pub(crate) type Pick<'a> = &'a dyn Fn(bool, Option<usize>) -> Vec<(Role, std::path::PathBuf)>;

/// What a simulation panel's summary works from: the stage's inputs, its parameters, each
/// start's replicate set, and whether its own claims pool the starts.
#[derive(Clone, Copy)]
pub(crate) struct Summarising<'a> {
    pub ctx: &'a RunCtx<'a>,
    pub p: &'a PanelParams,
    pub sets: &'a [ReplicateSet],
    pub pooled: bool,
}

impl Summarising<'_> {
    /// A statistic of this panel as a key number (see [`keyed`]).
    pub fn key(&self, stat: Statistic, unit: &str, note: &str) -> KeyNumber {
        let view = |name: &str| (name == self.p.panel).then(|| crate::claims::PanelView::of_sets(self.sets.to_vec()));
        keyed(stat, &view, unit, note)
    }
}

/// What a simulation panel takes from each of its runs besides the run's stationary part (the
/// planner adds these stages per run; the kind's [`SimulationKind::summarise`] combines them).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PerRun {
    /// pressure, then g(r) of its high/low cells
    Gr,
    /// r(d)
    Wincorr,
    /// S(q), one run per box of the panel's `sizes`
    Sq,
    /// nothing more: the drift panel reads the stationarity stages alone
    Stationary,
}

/// One simulation panel kind.
pub(crate) trait SimulationKind: Sync {
    /// What it takes from each run besides the stationary part; `None`: one frame of the first
    /// run (a pressure map), no replicates.
    fn per_run(&self) -> Option<PerRun>;
    /// Whether the kind pools replicate sets (a pressure map and a drift panel read their runs
    /// directly).
    fn replicated(&self) -> bool {
        true
    }
    /// Read one start's analyses into its replicate set (after its runs' stationary parts).
    fn read_start(&self, _set: &mut ReplicateSet, _pick: Pick, _p: &PanelParams) -> Result<()> {
        Ok(())
    }
    /// The panel file's body (curves and key numbers); `flags` collects what a reader must know.
    fn summarise(&self, cx: &Summarising, flags: &mut Vec<String>) -> Result<PanelBody>;
}

pub use exp_params::ExpParams;

/// One experimental panel kind (computed from a dataset's files).
pub(crate) trait ExperimentKind: Sync {
    /// The panel file's body; `dia` is the dataset's cell diameter (µm), `flags` collects what
    /// a reader must know.
    fn summarise(&self, ctx: &RunCtx, p: &ExpParams, dia: f64, flags: &mut Vec<String>) -> Result<PanelBody>;
}

/// The kinds computed from a dataset, by their paper.toml name (two pairs share one analysis).
pub(crate) fn experiment_kind(kind: PanelKind) -> Option<&'static dyn ExperimentKind> {
    Some(match kind {
        PanelKind::GlobalDensitySpeed => &exp_global::GlobalDensity,
        PanelKind::ExpWincorr | PanelKind::CoarseMaps => &exp_windows::Windows,
        PanelKind::BismPressureMap | PanelKind::ExpGr => &exp_stress::Stress,
        _ => return None,
    })
}

/// The kinds computed from simulations, by their paper.toml name.
pub(crate) fn simulation_kind(kind: PanelKind) -> Option<&'static dyn SimulationKind> {
    Some(match kind {
        PanelKind::Gr => &gr::Gr,
        PanelKind::Wincorr => &wincorr::Wincorr,
        PanelKind::Sq => &sq::Sq,
        PanelKind::PressureMap => &pressure_map::PressureMap,
        PanelKind::Drift => &drift::Drift,
        _ => return None,
    })
}

/// The replicate inputs of a panel stage with their typed roles, in the order of the roles'
/// text (the order of every per-replicate array).
pub(crate) fn replicates<'a>(ctx: &'a RunCtx) -> Vec<(Role, &'a std::path::Path)> {
    ctx.inputs.iter().filter_map(|(k, v)| Role::parse(k).map(|r| (r, v.as_path()))).collect()
}

/// The analyses of start `k`'s replicates (`alt/` roles: the second start), in role order.
pub(super) fn start_analyses<'a>(ctx: &'a RunCtx, k: usize) -> Vec<(Replicate, &'a std::path::Path)> {
    replicates(ctx)
        .into_iter()
        .filter_map(|(r, d)| match r {
            Role::Analysis(x) if x.alt == (k > 0) => Some((x, d)),
            _ => None,
        })
        .collect()
}

/// Point-wise estimates of replicated curves: each start's mean and 95 % CI over its runs
/// shown stationary, and the stratified mean over the starts that have such runs with its SEM
/// (NaN where none has).
pub(super) fn by_start(runs: Vec<RunCurve>, starts: &[String], pooled: bool) -> (ByStart, Vec<f64>, Vec<f64>) {
    use crate::analysis::verdict::Estimate;
    let n = runs.first().map(|r| r.y.len()).unwrap_or(0);
    let nan = |x: Option<f64>| x.unwrap_or(f64::NAN);
    let mut curves = Vec::new();
    let mut per: Vec<Vec<Estimate>> = Vec::new();
    for st in starts {
        let mine: Vec<&RunCurve> = runs.iter().filter(|r| &r.start == st).collect();
        let used: Vec<&RunCurve> = mine.iter().filter(|r| r.stationary).copied().collect();
        let est: Vec<Estimate> =
            (0..n).map(|i| Estimate::of(&used.iter().map(|r| r.y.get(i).copied()).collect::<Vec<_>>())).collect();
        curves.push(StartCurve {
            start: st.clone(),
            runs: mine.len(),
            used: used.len(),
            y: est.iter().map(|e| nan(e.mean)).collect(),
            ci95: est.iter().map(|e| nan(e.half_width)).collect(),
        });
        if !used.is_empty() {
            per.push(est);
        }
    }
    let strat: Vec<Estimate> =
        (0..n).map(|i| Estimate::stratified(&per.iter().map(|e| e[i].clone()).collect::<Vec<_>>())).collect();
    let (m, e, ci) = if per.is_empty() {
        (vec![f64::NAN; n], vec![f64::NAN; n], vec![f64::NAN; n])
    } else {
        (
            strat.iter().map(|e| nan(e.mean)).collect(),
            strat.iter().map(|e| nan(e.sem)).collect(),
            strat.iter().map(|e| nan(e.half_width)).collect(),
        )
    };
    (ByStart { starts: curves, runs, pooled: pooled && per.len() > 1, ci95: ci }, m, e)
}

/// Flags a replicated curve none of whose runs is shown stationary.
pub(super) fn no_run_stationary(by: &ByStart, flags: &mut Vec<String>) {
    if by.starts.iter().all(|s| s.used == 0) {
        flags.push("no run stationary: decides nothing (the runs are drawn grey)".into());
    }
}

/// A statistic of this panel as a key number: the verdicts' estimate (stratified over the starts,
/// 95 % CI over the runs shown stationary).
pub(super) fn keyed(
    stat: Statistic,
    view: &dyn Fn(&str) -> Option<crate::claims::PanelView>,
    unit: &str,
    note: &str,
) -> KeyNumber {
    match crate::claims::estimate_of(&stat, view) {
        Ok(e) => {
            let notes = if e.notes.is_empty() { String::new() } else { format!("; {}", e.notes.join("; ")) };
            KeyNumber {
                value: e.estimate.mean,
                err: e.estimate.half_width,
                interval: "95 % CI over runs".into(),
                n: Some(e.estimate.n),
                runs: Some(e.per_run.len()),
                at: e.at,
                unit: unit.into(),
                per_replicate: e.per_run,
                per_start: e.per_start,
                note: format!("{note}, over the runs shown stationary, stratified over the starts{notes}"),
            }
        }
        Err(er) => KeyNumber::single(None, unit, &format!("{note}: {er}")),
    }
}

/// The first statistic of this panel's own claims (their statistics, alternatives and
/// revisions) that `pick` accepts: a key number reads a quantity as the claims define it.
pub(super) fn declared(p: &PanelParams, pick: &dyn Fn(&Statistic) -> bool) -> Option<Statistic> {
    p.claims.values().find_map(|c| {
        std::iter::once(&c.statistic)
            .chain(c.alternatives.iter().map(|a| &a.statistic))
            .chain(c.revisions.iter().map(|r| &r.statistic))
            .find(|s| pick(s))
            .cloned()
    })
}
