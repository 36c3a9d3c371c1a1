//! The speed-accuracy studies (`study-<name>`) and the parameter sweeps (`sweep-<name>`):
//! their runs, their summary and render nodes; neither is part of `all`.

use super::{run_spec, Ctx};
use crate::config::{PanelKind, StudyParam};
use crate::pipeline::role::{PointInput, PointPort, Port, StudyRun};
use crate::pipeline::{Graph, NodeIx};
use crate::stages::panel::RenderParams;
use crate::stages::study::StudyParams;
use crate::stages::{PerRun, StageId};
use anyhow::Result;
use serde_json::to_value;
use std::collections::BTreeMap;

/// Every study's and sweep's nodes: target -> its render node.
pub(super) fn studies(x: &Ctx, g: &mut Graph) -> Result<BTreeMap<String, NodeIx>> {
    let (loaded, c, stp, chain) = (x.loaded, x.c, &x.stp, &x.chain);
    let mut studies = BTreeMap::new();
    for (sname, st) in &c.studies {
        let base = c.numerics_of(&st.scenario, &st.numerics);
        let phys = c.physics_of(&st.scenario);
        let mut inputs = Vec::new();
        let mut updates = Vec::new();
        if st.param == StudyParam::Seeds {
            // one run per seed; setting k uses seeds[..k]
            let n = base.clone();
            let most = st.values.iter().copied().fold(0.0, f64::max) as usize;
            let per_run = run_spec(phys, &n, base.seeds[0]).cell_node_updates();
            updates = st.values.iter().map(|k| k * per_run).collect();
            for &seed in base.seeds.iter().take(most) {
                let spec = run_spec(phys, &n, seed);
                let node =
                    g.add_stage(StageId::SimulateProbe, format!("{sname}/seed{seed}"), to_value(&spec)?, vec![])?;
                inputs.push((StudyRun { value: None, seed }.to_string(), node));
            }
        }
        for (i, v) in st.values.iter().enumerate() {
            if st.param == StudyParam::Seeds {
                break;
            }
            let n = st.param.apply(&base, *v);
            updates.push(run_spec(phys, &n, base.seeds[0]).cell_node_updates());
            for &seed in &base.seeds {
                let spec = run_spec(phys, &n, seed);
                let node = g.add_stage(
                    StageId::SimulateProbe,
                    format!("{sname}/{}={v}/seed{seed}", st.param.name()),
                    to_value(&spec)?,
                    vec![],
                )?;
                inputs.push((StudyRun { value: Some(i), seed }.to_string(), node));
            }
        }
        let sp = to_value(StudyParams {
            study: sname.clone(),
            param: format!("numerics.{}", st.param.name()),
            values: st.values.clone(),
            cell_node_updates: updates,
            reference: st.reference,
            chosen: {
                let own = c.numerics_of(&st.scenario, &Default::default());
                let v = st.param.value_of(&own);
                st.values.contains(&v).then_some(v)
            },
            seeds: base.seeds.clone(),
            d_small: st.d_small,
            d_large: st.d_large,
            radius: c.model.radius,
            pressure: c.analysis.pressure.clone(),
            gr: c.analysis.gr.clone(),
            sq: c.analysis.sq.clone(),
            stationarity: c.analysis.stationarity.clone(),
            setup: crate::summary::StudySetup {
                scenario: st.scenario.clone(),
                zeta: phys.zeta,
                box_size: base.box_size,
                cells: base.n_cells(phys.radius),
                packing: base.packing,
                dt: base.dt,
                margin: base.margin,
                relax: base.relax,
                t_end: base.t_end,
                sample_every: base.sample_every,
                field_every: base.field_every,
                start: base.starts[0].name().to_string(),
            },
        })?;
        let name = format!("study-{sname}");
        let summary = g.add_stage(StageId::Study, &sname, sp, inputs)?;
        let rp = to_value(RenderParams::unchecked(&name, PanelKind::Study))?;
        let r = g.add_stage(StageId::Render, &name, rp, vec![(Port::Summary.to_string(), summary)])?;
        g.add_target(name.clone(), vec![r]);
        studies.insert(name, r);
    }
    // sweeps
    for (swname, sw) in &c.sweeps {
        let base = c.numerics_of(&sw.scenario, &sw.numerics);
        let shp = to_value(crate::stages::sweep::ShapeParams { min_area: sw.min_area })?;
        let mut inputs = Vec::new();
        let mut points = Vec::new();
        for (i, &zeta) in sw.zeta.iter().enumerate() {
            for (j, &packing) in sw.packing.iter().enumerate() {
                let k = points.len();
                let n = crate::config::sweep_numerics(&base, sw, i, j);
                let mut phys = c.model;
                phys.zeta = zeta;
                points.push(crate::stages::sweep::PointSpec {
                    zeta,
                    packing,
                    cells: n.n_cells(phys.radius),
                    margin: n.margin,
                });
                for &seed in &n.seeds {
                    let spec = run_spec(phys, &n, seed);
                    let tn = format!("sweep-{swname}/zeta{zeta}/packing{packing}/seed{seed}");
                    let t = g.add_stage(StageId::Simulate, &tn, to_value(&spec)?, vec![])?;
                    let st = g.add_stage(StageId::Stationarity, &tn, stp.clone(), vec![(Port::Traj.to_string(), t)])?;
                    let mut of = |a: PerRun| -> Result<NodeIx> {
                        Ok(chain.analysis(g, a, &tn, t, st)?.expect("an analysis node"))
                    };
                    let (gr, w, q) = (of(PerRun::Gr)?, of(PerRun::Wincorr)?, of(PerRun::Sq)?);
                    let both = vec![(Port::Traj.to_string(), t), (Port::Stationary.to_string(), st)];
                    let sh = g.add_stage(StageId::Shape, &tn, shp.clone(), both)?;
                    for (port, node) in [
                        (PointPort::Wincorr, w),
                        (PointPort::Gr, gr),
                        (PointPort::Sq, q),
                        (PointPort::Stationary, st),
                        (PointPort::Shape, sh),
                    ] {
                        inputs.push((PointInput { point: k, port, seed }.to_string(), node));
                    }
                }
            }
        }
        // the scenarios marked on the plane (paper.toml `paper_points`)
        let zeta_of = |s: &str| c.scenarios.get(s).and_then(|x| x.zeta).unwrap_or(c.model.zeta);
        let packing_of = |s: &str| c.numerics_of(s, &Default::default()).packing;
        let paper_points = sw.paper_points.iter().map(|s| (zeta_of(s), packing_of(s), s.clone())).collect();
        let sp = to_value(crate::stages::sweep::SweepParams {
            sweep: swname.clone(),
            description: sw.description.clone(),
            preset: loaded.preset.clone(),
            zeta: sw.zeta.clone(),
            packing: sw.packing.clone(),
            box_size: base.box_size,
            t_end: base.t_end,
            seeds: base.seeds.clone(),
            points,
            r_excl: c.analysis.gr.r_excl,
            paper_points,
        })?;
        let name = format!("sweep-{swname}");
        let summary = g.add_stage(StageId::Sweep, &swname, sp, inputs)?;
        let rp = to_value(RenderParams::unchecked(&name, PanelKind::Sweep))?;
        let r = g.add_stage(StageId::RenderSweep, &name, rp, vec![(Port::Summary.to_string(), summary)])?;
        g.add_target(name.clone(), vec![r]);
        studies.insert(name, r);
    }
    Ok(studies)
}
