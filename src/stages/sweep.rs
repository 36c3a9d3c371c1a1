//! Sweep stages (beyond the paper): `shape` measures one run's cell shape index over its
//! stationary snapshots; `sweep` combines every point's replicate analyses (the same wincorr,
//! gr, sq and stationarity entries a panel uses) into a [`SweepSummary`] and tests the relation
//! d* ~ l_seg across the points.
//!
//! Inputs of `sweep`, per point k and seed s: [`PointInput`] (`p03/gr/seed2`).

use super::analyses::{GrSummary, SqSummary, WincorrSummary};
use super::{read_json, write_json};
use crate::analysis::mechanism::{self, PointNumber, SweepPoint, SweepSummary};
use crate::analysis::verdict::{self, Estimate, Verdict};
use crate::pipeline::role::{PointInput, PointPort, Port};
use crate::pipeline::{RunCtx, Stage};
use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShapeParams {
    /// Regions smaller than this many nodes (a cell cut by the owner threshold) are skipped.
    pub min_area: usize,
}

/// One run's shape index.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct ShapeSummary {
    /// Mean over the stationary snapshots of the per-snapshot mean over cells.
    pub shape_index: Option<f64>,
    pub snapshots: usize,
    pub t_start: f64,
}

pub struct Shape;

impl Stage for Shape {
    fn id(&self) -> &'static str {
        crate::stages::StageId::Shape.as_str()
    }
    fn version(&self) -> u32 {
        1
    }
    fn describe(&self) -> &'static str {
        "cell shape index p / sqrt(a) from the owner fields of a run's stationary snapshots"
    }
    fn run(&self, ctx: &RunCtx) -> Result<()> {
        let p: ShapeParams = ctx.params()?;
        let st = super::stationarity::read_stationary(ctx.input(Port::Stationary)?)?;
        let (t, fields) = super::simulate::read_fields(ctx.input(Port::Traj)?, "owner")?;
        let per: Vec<f64> = t
            .iter()
            .zip(fields.outer_iter())
            .filter(|(t, _)| **t >= st.t_start)
            .filter_map(|(_, f)| mechanism::shape_index(f, p.min_area))
            .collect();
        let shape_index = (!per.is_empty()).then(|| super::sig(per.iter().sum::<f64>() / per.len() as f64, 6));
        write_json(
            &ctx.out_file("shape.json"),
            &ShapeSummary { shape_index, snapshots: per.len(), t_start: st.t_start },
        )
    }
}

/// One grid point as planned.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PointSpec {
    pub zeta: f64,
    pub packing: f64,
    pub cells: usize,
    pub margin: usize,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepParams {
    pub sweep: String,
    pub description: String,
    pub preset: String,
    pub zeta: Vec<f64>,
    pub packing: Vec<f64>,
    #[serde(rename = "box")]
    pub box_size: usize,
    pub t_end: f64,
    pub seeds: Vec<u64>,
    pub points: Vec<PointSpec>,
    pub r_excl: f64,
    pub paper_points: Vec<(f64, f64, String)>,
}

/// Sign decided by a 95 % interval over runs: Some(true) > 0, Some(false) < 0.
fn decided_sign(e: &Estimate) -> Option<bool> {
    match verdict::sign(e, true).verdict {
        Verdict::Reproduced => Some(true),
        Verdict::Contradicted => Some(false),
        Verdict::Unresolved => None,
    }
}

pub struct Sweep;

impl Stage for Sweep {
    fn id(&self) -> &'static str {
        crate::stages::StageId::Sweep.as_str()
    }
    fn version(&self) -> u32 {
        // 2: the extreme windows are those with an r in every run; 3: d* and l_seg per run
        // (mean +- SEM), fitted only where every run has both
        3
    }
    fn describe(&self) -> &'static str {
        "a sweep's points (d*, l_seg, S(q) wavelength, speed, area, shape, r at the extreme windows) and the d* ~ l_seg fit"
    }
    fn run(&self, ctx: &RunCtx) -> Result<()> {
        let p: SweepParams = ctx.params()?;
        let mut points = Vec::new();
        let mut flags = Vec::new();
        for (k, spec) in p.points.iter().enumerate() {
            let at = |port: PointPort| -> Vec<std::path::PathBuf> {
                ctx.inputs_with_prefix(&PointInput::prefix(k, port)).into_iter().map(|(_, d)| d.to_path_buf()).collect()
            };
            let ctxt = || format!("sweep point zeta = {}, packing = {}", spec.zeta, spec.packing);
            let wc: Vec<WincorrSummary> = at(PointPort::Wincorr)
                .iter()
                .map(|d| read_json(&d.join("summary.json")))
                .collect::<Result<_>>()
                .with_context(ctxt)?;
            let gr: Vec<GrSummary> = at(PointPort::Gr)
                .iter()
                .map(|d| read_json(&d.join("summary.json")))
                .collect::<Result<_>>()
                .with_context(ctxt)?;
            let sq: Vec<SqSummary> = at(PointPort::Sq)
                .iter()
                .map(|d| read_json(&d.join("summary.json")))
                .collect::<Result<_>>()
                .with_context(ctxt)?;
            let st: Vec<super::stationarity::Stationary> = at(PointPort::Stationary)
                .iter()
                .map(|d| super::stationarity::read_stationary(d))
                .collect::<Result<_>>()?;
            let sh: Vec<ShapeSummary> = at(PointPort::Shape)
                .iter()
                .map(|d| read_json(&d.join("shape.json")))
                .collect::<Result<_>>()
                .with_context(ctxt)?;
            anyhow::ensure!(!wc.is_empty(), "{}: no runs", ctxt());
            let stationary = st.iter().all(|s| s.stationary);
            let not_stationary: Vec<String> = st
                .iter()
                .zip(&p.seeds)
                .filter(|(s, _)| !s.stationary)
                .map(|(s, seed)| format!("seed {seed}: {}", s.reasons.join("; ")))
                .collect();
            let mean_of = |name: &str| -> PointNumber {
                PointNumber::of_runs(
                    st.iter().map(|s| s.observables.iter().find(|o| o.name == name).and_then(|o| o.mean)).collect(),
                )
            };
            let d = &wc[0].d;
            // the extreme windows: trusted (enough windows per frame) and with an r in every run
            let trusted: Vec<usize> =
                (0..d.len()).filter(|&i| !wc[0].too_few_windows[i] && wc.iter().all(|w| w.r[i].is_some())).collect();
            let (i_small, i_large) = (trusted.first().copied(), trusted.last().copied());
            let r_at = |i: Option<usize>| -> PointNumber {
                PointNumber::of_runs(wc.iter().map(|w| i.and_then(|i| w.r[i])).collect())
            };
            let (r_small, r_large) = (r_at(i_small), r_at(i_large));
            let sign_of = |n: &PointNumber| decided_sign(&Estimate::of(&n.per_run));
            let region = mechanism::region(stationary, sign_of(&r_small), sign_of(&r_large));
            // the verdicts' statistics: one number per independent run, mean +- SEM over the
            // runs that have it ("k of n" where some do not)
            let crossover = PointNumber::of_runs(wc.iter().map(|w| w.crossover_d).collect());
            let segregation = PointNumber::of_runs(gr.iter().map(|g| g.segregation_length_interp).collect());
            if !stationary {
                flags.push(format!(
                    "zeta = {}, packing = {}: not stationary ({})",
                    spec.zeta,
                    spec.packing,
                    not_stationary.join("; ")
                ));
            }
            points.push(SweepPoint {
                zeta: spec.zeta,
                packing: spec.packing,
                cells: spec.cells,
                margin: spec.margin,
                stationary,
                not_stationary,
                frames_used: st.iter().map(|s| s.frames_used).sum(),
                t_start: st.iter().map(|s| s.t_start).collect(),
                crossover,
                d_range: i_small.zip(i_large).map(|(a, b)| [d[a], d[b]]),
                segregation,
                r_max: gr[0].r_center.last().copied(),
                sq_wavelength: PointNumber::of_runs(sq.iter().map(|s| s.low_q_wavelength).collect()),
                mean_speed: mean_of("mean_speed"),
                mean_area_ratio: mean_of("mean_area_ratio"),
                shape_index: PointNumber::of_runs(sh.iter().map(|s| s.shape_index).collect()),
                d_small: i_small.map(|i| d[i]),
                r_small,
                d_large: i_large.map(|i| d[i]),
                r_large,
                region,
            });
        }
        // the relation over stationary points where every run has both numbers
        let usable = |n: &PointNumber| n.runs_with == n.runs && n.value.is_some() && n.err.is_some_and(|e| e > 0.0);
        let relation_points: Vec<usize> = points
            .iter()
            .enumerate()
            .filter(|(_, q)| q.stationary && usable(&q.crossover) && usable(&q.segregation))
            .map(|(i, _)| i)
            .collect();
        let col =
            |f: &dyn Fn(&SweepPoint) -> f64| -> Vec<f64> { relation_points.iter().map(|&i| f(&points[i])).collect() };
        let relation = mechanism::relation(
            &col(&|q| q.segregation.value.unwrap()),
            &col(&|q| q.segregation.err.unwrap()),
            &col(&|q| q.crossover.value.unwrap()),
            &col(&|q| q.crossover.err.unwrap()),
        );
        let summary = SweepSummary {
            sweep: p.sweep,
            description: p.description,
            preset: p.preset,
            zeta: p.zeta,
            packing: p.packing,
            box_size: p.box_size,
            t_end: p.t_end,
            seeds: p.seeds,
            paper_points: p.paper_points,
            points,
            relation,
            relation_points,
            flags,
        };
        write_json(&ctx.out_file("sweep.json"), &summary)
    }
}

/// Read a sweep stage's summary.
pub fn read_summary(dir: &std::path::Path) -> Result<SweepSummary> {
    read_json(&dir.join("sweep.json"))
}

/// Draws a sweep (its own stage, so a change of the sweep figures re-renders only sweeps).
pub struct RenderSweep;

impl Stage for RenderSweep {
    fn id(&self) -> &'static str {
        crate::stages::StageId::RenderSweep.as_str()
    }
    fn version(&self) -> u32 {
        // 2: three rows of two panels, 7 pt text; 3: drifting points coloured, hatched over,
        // and grey in the relation plot; 5: the points also as <sweep>.parquet; 6-7: PNG dpi;
        // 8: the segregation length named without its internal symbol; 9: the run length as t;
        // 10: the title counts the stationary points and says what ± is; 11: and what the
        // outlines are; 12: the line fits the figure's width
        12
    }
    fn describe(&self) -> &'static str {
        "draw a sweep (d* against l_seg, maps over activity x packing) beside its summary JSON"
    }
    fn run(&self, ctx: &RunCtx) -> Result<()> {
        let p: super::panel::RenderParams = ctx.params()?;
        let s = read_summary(ctx.input(Port::Summary)?)?;
        crate::figures::sweep::render(&p.panel, &s, ctx.out)?;
        crate::tables::of_sweep(&s).write_parquet(&ctx.out_file(&format!("{}.parquet", p.panel)))?;
        write_json(&ctx.out_file(&format!("{}.json", p.panel)), &s)
    }
}
