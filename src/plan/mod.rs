//! paper.toml (validated) -> the stage graph and its targets.
//!
//! Per simulation panel: one `simulate` node per seed (shared between panels with the same
//! run), the per-seed analyses the panel needs, a `panel` node that combines the replicates
//! and a `render` node. Targets: every panel (`fig4b`), every figure (`fig4` = its panels),
//! `all`. Panels that cannot be built here (an experimental panel that names no dataset, or
//! whose files cannot be read) are listed with the reason instead of failing the whole build. Experimental panels: one `exp_panel` node
//! (keyed by its files' sha256, not their location) and a `render` node.

use crate::config::{is_panel_of, Config, Loaded};
use crate::model::run::{RunNumerics, RunSpec};
use crate::model::Physics;
use crate::pipeline::{Graph, NodeIx};
use crate::stages::calibration::CalibrationParams;
use crate::stages::stationarity::StationarityParams;
use anyhow::Result;
use serde_json::to_value;
use std::collections::BTreeMap;

mod experiment;
mod figures;
mod simulation;
mod studies;

/// The graph of a configuration, with the panels it could not plan.
pub struct Plan {
    pub graph: Graph,
    /// panel -> its render node
    pub panels: BTreeMap<String, NodeIx>,
    /// figure (`fig4`) -> its composite node (part of `all` and of the figure's target)
    pub composites: BTreeMap<String, NodeIx>,
    /// study target (`study-dt`) -> its render node; not part of `all`
    pub studies: BTreeMap<String, NodeIx>,
    /// panel -> why it is not available
    pub unavailable: BTreeMap<String, String>,
    /// The claims' calibration against their nulls (read by every node that decides a claim,
    /// and by `check` and the report)
    pub calibration: NodeIx,
}

/// The run of one seed with these numerics (cells from the packing fraction), from the
/// primary start (`numerics.starts[0]`).
pub fn run_spec(physics: Physics, n: &crate::config::Numerics, seed: u64) -> RunSpec {
    run_spec_from(physics, n, seed, n.starts[0])
}

/// The run of one seed from a given start.
pub fn run_spec_from(
    physics: Physics,
    n: &crate::config::Numerics,
    seed: u64,
    init: crate::model::init::Placement,
) -> RunSpec {
    RunSpec {
        model: physics,
        numerics: RunNumerics {
            box_size: n.box_size,
            cells: n.n_cells(physics.radius),
            dt: n.dt,
            margin: n.margin,
            relax: n.relax,
            t_end: n.t_end,
            sample_every: n.sample_every,
            field_every: n.field_every,
            init_radius: INIT_RADIUS,
            init,
            spectrum: spectrum_of(physics, n, init),
        },
        seed,
    }
}

/// A matched start's spectrum from `[matched]` (q_ref from per-diameter to per-node units).
pub fn spectrum_of(
    physics: Physics,
    n: &crate::config::Numerics,
    init: crate::model::init::Placement,
) -> Option<crate::model::init::Spectrum> {
    use crate::model::init::Placement;
    let m = n.matched.as_ref().filter(|_| init.is_matched())?;
    let d = if init == Placement::MatchedBelow { m.below } else { m.above };
    Some(crate::model::init::Spectrum {
        s_ref: d.s_ref,
        q_ref: m.q_ref_per_d / (2.0 * physics.radius),
        exponent: d.exponent,
    })
}

/// Initial disk radius, as a fraction of R (MODEL.md: "small disks").
const INIT_RADIUS: f64 = 0.5;

impl Plan {
    /// Target names -> render nodes; `all`, `figN` and panel names.
    pub fn resolve(&self, target: &str) -> Result<Vec<(String, NodeIx)>> {
        if target == "all" {
            return Ok(self.panels.iter().chain(&self.composites).map(|(k, v)| (k.clone(), *v)).collect());
        }
        if let Some(&n) = self.panels.get(target).or_else(|| self.studies.get(target)) {
            return Ok(vec![(target.to_string(), n)]);
        }
        if let Some(why) = self.unavailable.get(target) {
            anyhow::bail!("target `{target}` is not available: {why}");
        }
        let mut fig: Vec<(String, NodeIx)> =
            self.panels.iter().filter(|(k, _)| is_panel_of(k, target)).map(|(k, v)| (k.clone(), *v)).collect();
        if let Some(&c) = self.composites.get(target) {
            fig.push((target.to_string(), c));
        }
        let missing: Vec<&String> = self.unavailable.keys().filter(|k| is_panel_of(k, target)).collect();
        if fig.is_empty() && missing.is_empty() {
            anyhow::bail!(
                "unknown target `{target}`: expected `all`, a figure (fig1 .. fig5), a panel ({}) or a study ({})",
                self.panels.keys().chain(self.unavailable.keys()).cloned().collect::<Vec<_>>().join(", "),
                self.studies.keys().cloned().collect::<Vec<_>>().join(", ")
            );
        }
        Ok(fig)
    }

    /// Panels of a target that are unavailable, with reasons.
    pub fn unavailable_in(&self, target: &str) -> Vec<(String, String)> {
        self.unavailable
            .iter()
            .filter(|(k, _)| target == "all" || is_panel_of(k, target) || k.as_str() == target)
            .map(|(k, v)| (k.clone(), v.clone()))
            .collect()
    }
}

/// The claims a panel decides alone (their verdicts go into its summary and onto its figure).
fn own_claims<'a>(
    c: &'a crate::config::Config,
    panel: &'a str,
) -> impl Iterator<Item = (&'a String, &'a crate::config::Claim)> + 'a {
    c.claims.iter().filter(move |(_, cl)| cl.panels() == [panel])
}

/// What every part of the planner reads: the configuration, the stationarity stage's
/// parameters and the per-run analyses' (one slice of the configuration each).
struct Ctx<'a> {
    loaded: &'a Loaded,
    c: &'a Config,
    stp: serde_json::Value,
    chain: simulation::RunChain,
    /// The claims' calibration node, an input of every node that decides a claim.
    calibration: NodeIx,
}

/// A panel's summary node and the inputs of its render node.
type Summary = (NodeIx, Vec<(String, NodeIx)>);

/// The stage graph of a loaded configuration: every panel's nodes (in panel order), their
/// renders and the composite figures, then the studies and sweeps.
pub fn plan(loaded: &Loaded) -> Result<Plan> {
    let c = &loaded.config;
    let mut g = Graph::new();
    let calibration = g.add_stage(
        crate::pipeline::StageId::Calibration,
        "claims",
        to_value(CalibrationParams {
            claims: c.claims.clone(),
            windows: crate::calibration::windows(c),
            draws: crate::stages::calibration::DRAWS,
            seed: crate::stages::calibration::SEED,
        })?,
        vec![],
    )?;
    let x = Ctx {
        loaded,
        c,
        calibration,
        stp: to_value(StationarityParams {
            stationarity: c.analysis.stationarity.clone(),
            pressure: c.analysis.pressure.clone(),
            gr: c.analysis.gr.clone(),
            radius: c.model.radius,
        })?,
        chain: simulation::RunChain::of(c)?,
    };
    let mut summaries: BTreeMap<String, Summary> = BTreeMap::new();
    let mut unavailable = BTreeMap::new();
    for (name, p) in &c.panels {
        if p.kind.is_simulation() {
            summaries.insert(name.clone(), simulation::panel(&x, &mut g, name, p)?);
        } else {
            match experiment::panel(&x, &mut g, name, p)? {
                Ok(s) => {
                    summaries.insert(name.clone(), s);
                }
                Err(why) => {
                    unavailable.insert(name.clone(), why);
                }
            }
        }
    }
    let panels = figures::renders(&x, &mut g, &summaries)?;
    let composites = figures::composites(&x, &mut g, &panels)?;
    let studies = studies::studies(&x, &mut g)?;
    Ok(Plan { graph: g, panels, composites, studies, unavailable, calibration })
}
