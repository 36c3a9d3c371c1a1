//! A simulation panel's nodes: one `simulate` node per start, box and seed (shared between
//! panels with the same run), each run's stationary part and the per-run analyses its kind
//! needs, and a `panel` node that combines the replicates.

use super::{own_claims, run_spec_from, Ctx, Summary};
use crate::config::{Panel, PanelKind};
use crate::pipeline::role::{Port, Replicate, Role};
use crate::pipeline::{Graph, NodeIx};
use crate::stages::analyses::{GrParams, PressureParams, SqParams, WincorrParams};
use crate::stages::panel::PanelParams;
use crate::stages::{PerRun, StageId};
use anyhow::Result;
use serde_json::to_value;

/// The per-run analysis stages with their parameters (one slice of the configuration each).
pub(super) struct RunChain {
    pressure: serde_json::Value,
    gr: serde_json::Value,
    wincorr: serde_json::Value,
    sq: serde_json::Value,
}

impl RunChain {
    pub(super) fn of(c: &crate::config::Config) -> Result<RunChain> {
        Ok(RunChain {
            pressure: to_value(PressureParams { pressure: c.analysis.pressure.clone() })?,
            gr: to_value(GrParams { gr: c.analysis.gr.clone(), radius: c.model.radius })?,
            wincorr: to_value(WincorrParams { wincorr: c.analysis.wincorr.clone(), radius: c.model.radius })?,
            sq: to_value(SqParams {
                sq: c.analysis.sq.clone(),
                field: c.analysis.pressure.field,
                radius: c.model.radius,
            })?,
        })
    }

    /// The node of analysis `a` of run `tn` (trajectory `t`, stationary part `st`); `None`
    /// where `a` needs nothing beyond the stationary part.
    pub(super) fn analysis(&self, g: &mut Graph, a: PerRun, tn: &str, t: NodeIx, st: NodeIx) -> Result<Option<NodeIx>> {
        let both = vec![(Port::Traj.to_string(), t), (Port::Stationary.to_string(), st)];
        Ok(Some(match a {
            PerRun::Gr => {
                let pr =
                    g.add_stage(StageId::Pressure, &tn, self.pressure.clone(), vec![(Port::Traj.to_string(), t)])?;
                let mut inputs = both;
                inputs.push((Port::Pressure.to_string(), pr));
                g.add_stage(StageId::Gr, &tn, self.gr.clone(), inputs)?
            }
            PerRun::Wincorr => g.add_stage(StageId::Wincorr, &tn, self.wincorr.clone(), both)?,
            PerRun::Sq => g.add_stage(StageId::Sq, &tn, self.sq.clone(), both)?,
            PerRun::Stationary => return Ok(None),
        }))
    }
}

/// The panel's summary node and its render's inputs (a pressure map's render also reads the
/// run it shows).
pub(super) fn panel(x: &Ctx, g: &mut Graph, name: &String, p: &Panel) -> Result<Summary> {
    let (loaded, c, stp, chain) = (x.loaded, x.c, &x.stp, &x.chain);
    let sname = p.scenario.clone().unwrap();
    let num = c.numerics_of(&sname, &p.numerics);
    let phys = c.physics_of(&sname);
    let sim_node = |g: &mut Graph, l: usize, seed: u64, start: usize| -> Result<NodeIx> {
        let mut n = num.clone();
        n.box_size = l;
        let init = n.starts[start];
        let spec = run_spec_from(phys, &n, seed, init);
        let base = if start == 0 {
            StageId::Simulate.node(format!("{sname}/L{l}/seed{seed}"))
        } else {
            StageId::Simulate.node(format!("{sname}/L{l}/{}/seed{seed}", init.name()))
        };
        let params = to_value(&spec)?;
        // a panel with its own numerics gets its own node name
        let nm = match g.find(&base) {
            Some(i) if g.nodes[i].params != params => format!("{base}@{name}"),
            _ => base,
        };
        g.add(nm, StageId::Simulate.as_str(), params, vec![])
    };
    // every run's stationary part: the analyses use only its frames
    // one run with its stationary part: (trajectory, stationarity, the run's name)
    let run_node = |g: &mut Graph, l: usize, seed: u64, start: usize| -> Result<(NodeIx, NodeIx, String)> {
        let t = sim_node(g, l, seed, start)?;
        let tn = g.nodes[t].name.replace(&StageId::Simulate.node(""), "");
        let st = g.add_stage(StageId::Stationarity, &tn, stp.clone(), vec![(Port::Traj.to_string(), t)])?;
        Ok((t, st, tn))
    };
    let source = crate::summary::Source::Simulation(crate::summary::SimulationSource {
        scenario: sname.to_string(),
        description: c.scenarios[&sname].description.clone(),
        box_size: num.box_size,
        cells: num.n_cells(phys.radius),
        packing: num.packing,
        radius: phys.radius,
        zeta: phys.zeta,
        dt: num.dt,
        relax: num.relax,
        t_end: num.t_end,
        sample_every: num.sample_every,
        seeds: num.seeds.clone(),
        sizes: p.sizes.clone(),
        starts: num.starts.clone(),
        pressure_field: c.analysis.pressure.field,
        sq_source: (p.kind == PanelKind::Sq).then_some(c.analysis.sq.source),
    });
    let mut inputs: Vec<(String, NodeIx)> = Vec::new();
    match crate::stages::simulation_kind(p.kind).and_then(|k| k.per_run()) {
        Some(per_run) => {
            // every start x box x seed: the run, its stationary part and the kind's analysis
            let sizes = match (per_run, &p.sizes) {
                (PerRun::Sq, Some(sizes)) => sizes.iter().map(|&l| Some(l)).collect(),
                (PerRun::Sq, None) => vec![Some(num.box_size)],
                _ => vec![None],
            };
            for start in 0..num.starts.len() {
                for &size in &sizes {
                    for &seed in &num.seeds {
                        let (t, st, tn) = run_node(g, size.unwrap_or(num.box_size), seed, start)?;
                        let rep = Replicate { alt: start > 0, size, seed };
                        if let Some(a) = chain.analysis(g, per_run, &tn, t, st)? {
                            inputs.push((Role::Analysis(rep).to_string(), a));
                        }
                        inputs.push((Role::Stationary(rep).to_string(), st));
                    }
                }
            }
        }
        // a map of one frame: the first seed's trajectory from the primary start
        None if p.kind == PanelKind::PressureMap => {
            let t = sim_node(g, num.box_size, num.seeds[0], 0)?;
            inputs.push((Port::Traj.to_string(), t));
        }
        None => anyhow::bail!("panel `{name}`: kind {:?} is not a simulation panel", p.kind),
    }
    let pp = to_value(PanelParams {
        panel: name.clone(),
        kind: p.kind,
        caption: p.caption.clone(),
        preset: loaded.preset.clone(),
        source,
        r_excl: c.analysis.gr.r_excl,
        starts: num.starts.iter().map(|s| s.name().to_string()).collect(),
        claims: own_claims(c, name).map(|(k, v)| (k.clone(), v.clone())).collect(),
    })?;
    let mut pin = inputs.clone();
    pin.push((Port::Calibration.to_string(), x.calibration));
    let summary = g.add_stage(StageId::Panel, &name, pp, pin)?;
    let mut rin = vec![(Port::Summary.to_string(), summary)];
    if p.kind == PanelKind::PressureMap {
        rin.push((Port::Traj.to_string(), inputs[0].1));
    }
    Ok((summary, rin))
}
