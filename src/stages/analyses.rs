//! Analysis stages on a simulated trajectory: pressure labels, g(r), S(q), windowed
//! density-velocity correlation. Lengths in their outputs are in cell diameters D = 2R.

use super::simulate::{frame, read_fields, read_trajectory, TrajView};
use super::{sig, write_json};
use crate::analysis::wincorr::divisors;
use crate::analysis::{pressure, rdf, sq, wincorr};
use crate::config::{GrCfg, PressureCfg, PressureField, SqCfg, SqSource, WincorrCfg};
use crate::npy;
use crate::pipeline::role::Port;
use crate::pipeline::{RunCtx, Stage};
use anyhow::{bail, Result};
use ndarray::{Array2, Array3, Axis};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;

fn field_name(f: PressureField) -> &'static str {
    match f {
        PressureField::Osm => "osm",
        PressureField::Int => "int",
        PressureField::Trace => "trace",
    }
}

// ---------------------------------------------------------------- pressure

/// Stage params are keyed by their paper.toml paths, so `explain` can name the key that
/// changed (`param `analysis.gr.dr` changed 0.1 -> 0.05`).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PressureParams {
    #[serde(rename = "analysis.pressure")]
    pub pressure: PressureCfg,
}

pub struct Pressure;

impl Stage for Pressure {
    fn id(&self) -> &'static str {
        crate::stages::StageId::Pressure.as_str()
    }
    fn version(&self) -> u32 {
        1
    }
    fn describe(&self) -> &'static str {
        "per-cell pressure (mean within R of the centre) and high/low labels per frame"
    }
    fn run(&self, ctx: &RunCtx) -> Result<()> {
        let p = ctx.params::<PressureParams>()?.pressure;
        let t = read_trajectory(ctx.input(Port::Traj)?)?;
        let vals = t.pressure(p.field);
        let mut labels = Array2::zeros(vals.dim());
        for (f, mut row) in labels.outer_iter_mut().enumerate() {
            let lab = pressure::labels(frame(vals, f), p.high_fraction, p.low_fraction);
            row.iter_mut().zip(lab).for_each(|(o, x)| *o = x as f64);
        }
        npy::write_array(&ctx.out_file("pressure.npy"), vals.view())?;
        npy::write_array(&ctx.out_file("labels.npy"), labels.view())?;
        write_json(
            &ctx.out_file("summary.json"),
            &serde_json::json!({"field": field_name(p.field), "frames": t.frames, "cells": t.cells,
                "sign": "P_osm: lowest in the most compressed cells (see model::observe)"}),
        )
    }
}

// ---------------------------------------------------------------- g(r)

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GrParams {
    /// Lengths in cell diameters.
    #[serde(rename = "analysis.gr")]
    pub gr: GrCfg,
    #[serde(rename = "model.radius")]
    pub radius: f64,
}

/// Summary of one g(r) (lengths in cell diameters).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct GrSummary {
    pub r_center: Vec<f64>,
    pub g_all: Vec<f64>,
    pub g_hh: Vec<f64>,
    pub g_ll: Vec<f64>,
    pub g_hl: Vec<f64>,
    pub segregation_length: Option<f64>,
    pub segregation_length_interp: Option<f64>,
    pub g_cross_max_r: Option<f64>,
    pub frames: usize,
    /// Stationary part used: first frame and its time (tau).
    pub first_frame: usize,
    pub t_start: f64,
    /// Segregation length of the first and the second half of the stationary frames.
    pub segregation_halves: [Option<f64>; 2],
    pub min_high: usize,
    pub min_low: usize,
    /// Set when a frame had fewer high or low cells than `min_cells`.
    pub too_few_cells: bool,
    /// The measured cell spacing in the reported unit: the diameter 2 sqrt(A / pi) of a disk of
    /// the area per cell A = L^2 / N (simulations; None for point sets without a box).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spacing_area: Option<f64>,
}

pub fn gr_csv(g: &rdf::Rdf, scale: f64) -> String {
    let mut s = String::from("r_lo,r_hi,r_center,count_all,count_hh,count_ll,count_hl,g_all,g_hh,g_ll,g_hl\n");
    let (ga, gh, gl, gx) = (g.g_all(), g.g_hh(), g.g_ll(), g.g_hl());
    for i in 0..g.n_bins {
        let lo = i as f64 * g.dr / scale;
        let hi = (i + 1) as f64 * g.dr / scale;
        writeln!(
            s,
            "{lo},{hi},{},{},{},{},{},{},{},{},{}",
            (lo + hi) / 2.0,
            g.count_all[i],
            g.count_hh[i],
            g.count_ll[i],
            g.count_hl[i],
            ga[i],
            gh[i],
            gl[i],
            gx[i]
        )
        .unwrap();
    }
    s
}

/// g(r) of a trajectory accumulated over its frames from `first` on, with frame `f`'s
/// high/low labels.
pub fn trajectory_rdf(t: &TrajView, first: usize, r_max: f64, dr: f64, labels: impl Fn(usize) -> Vec<i8>) -> rdf::Rdf {
    let mut g = rdf::Rdf::new(t.l as f64, r_max, dr);
    for f in first..t.frames {
        g.add_frame(&t.points(f), &labels(f));
    }
    g
}

/// Summary of an accumulated g(r); `scale` converts its length unit to the reported one.
pub fn gr_summary(g: &rdf::Rdf, scale: f64, r_excl: f64, min_cells: usize) -> GrSummary {
    let rc: Vec<f64> = g.r_center().iter().map(|r| r / scale).collect();
    let dr = g.dr / scale;
    let g_hl = g.g_hl();
    let seg = rdf::segregation_length(&rc, &g_hl, dr, r_excl);
    GrSummary {
        g_all: g.g_all(),
        g_hh: g.g_hh(),
        g_ll: g.g_ll(),
        segregation_length: seg.map(|s| s.0),
        segregation_length_interp: seg.map(|s| s.1),
        g_cross_max_r: rdf::max_position(&rc, &g_hl, dr, r_excl),
        g_hl,
        r_center: rc,
        frames: g.frames,
        first_frame: 0,
        t_start: 0.0,
        segregation_halves: [None, None],
        min_high: g.min_high,
        min_low: g.min_low,
        too_few_cells: g.min_high < min_cells || g.min_low < min_cells,
        spacing_area: None,
    }
}

pub struct Gr;

impl Stage for Gr {
    fn id(&self) -> &'static str {
        crate::stages::StageId::Gr.as_str()
    }
    fn version(&self) -> u32 {
        // 2: stationary frames only; halves; 3: the measured cell spacing (area per cell)
        3
    }
    fn describe(&self) -> &'static str {
        "g_all, g_hh, g_ll, g_cross of high/low-pressure cells; segregation length"
    }
    fn run(&self, ctx: &RunCtx) -> Result<()> {
        let GrParams { gr: p, radius } = ctx.params()?;
        let t = read_trajectory(ctx.input(Port::Traj)?)?;
        let labels = npy::read(&ctx.input(Port::Pressure)?.join("labels.npy"))?.into_ndarray();
        let labels = labels.into_shape_with_order((t.frames, t.cells))?;
        let labels_of = |f: usize| -> Vec<i8> { labels.row(f).iter().map(|&x| x as i8).collect() };
        let d = 2.0 * radius;
        if p.r_max * d >= t.l as f64 / 2.0 {
            bail!("g(r): r_max = {} D = {} must be < half the box ({})", p.r_max, p.r_max * d, t.l as f64 / 2.0);
        }
        let st = super::stationarity::read_stationary(ctx.input(Port::Stationary)?)?;
        let g = trajectory_rdf(&t, st.first_frame, p.r_max * d, p.dr * d, labels_of);
        std::fs::write(ctx.out_file("gr.csv"), gr_csv(&g, d))?;
        let mut s = gr_summary(&g, d, p.r_excl, p.min_cells);
        let mid = st.first_frame + (t.frames - st.first_frame) / 2;
        let half = |a: usize, b: usize| {
            let mut h = rdf::Rdf::new(t.l as f64, p.r_max * d, p.dr * d);
            for f in a..b {
                h.add_frame(&t.points(f), &labels_of(f));
            }
            gr_summary(&h, d, p.r_excl, p.min_cells).segregation_length_interp
        };
        s.segregation_halves = [half(st.first_frame, mid), half(mid, t.frames)];
        (s.first_frame, s.t_start) = (st.first_frame, st.t_start);
        let area = (t.l as f64).powi(2) / t.cells as f64;
        s.spacing_area = Some(2.0 * (area / std::f64::consts::PI).sqrt() / d);
        write_json(&ctx.out_file("summary.json"), &s)
    }
}

// ---------------------------------------------------------------- S(q)

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SqParams {
    #[serde(rename = "analysis.sq")]
    pub sq: SqCfg,
    #[serde(rename = "analysis.pressure.field")]
    pub field: PressureField,
    #[serde(rename = "model.radius")]
    pub radius: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct SqSummary {
    #[serde(rename = "box")]
    pub box_size: usize,
    pub n: Vec<usize>,
    /// q in 1/D (2 pi n D / L).
    pub q: Vec<f64>,
    pub s: Vec<f64>,
    pub n_modes: Vec<u64>,
    pub snapshots: usize,
    /// Stationary start (tau): snapshots before it are left out.
    pub t_start: f64,
    /// Wavelengths in cell diameters; None = unresolved by this box.
    pub low_q_wavelength: Option<f64>,
    pub high_q_wavelength: Option<f64>,
    /// Bin of the low-q maximum (1 or 2 means the box does not resolve it).
    pub low_q_bin: usize,
    /// |sum S / N - variance| / variance.
    pub parseval_rel_error: f64,
    /// Cell diameter (lattice units), the split wavelength (D) and unresolved bins used.
    pub diameter: f64,
    pub split_diameters: f64,
    pub unresolved_bins: usize,
}

pub fn sq_summary(r: &sq::RadialS, snapshots: usize, d: f64, split: f64, unresolved: usize) -> SqSummary {
    let (low, high, low_bin) = sq::peaks(r, split * d, unresolved);
    let n: Vec<usize> = (1..r.s.len()).collect();
    SqSummary {
        box_size: r.l,
        q: n.iter().map(|&k| 2.0 * std::f64::consts::PI * k as f64 * d / r.l as f64).collect(),
        s: n.iter().map(|&k| r.s[k]).collect(),
        n_modes: n.iter().map(|&k| r.n_modes[k]).collect(),
        n,
        snapshots,
        t_start: 0.0,
        low_q_wavelength: low.map(|p| p.wavelength / d),
        high_q_wavelength: high.map(|p| p.wavelength / d),
        low_q_bin: low_bin,
        parseval_rel_error: if r.variance > 0.0 { (r.parseval_sum - r.variance).abs() / r.variance } else { 0.0 },
        diameter: d,
        split_diameters: split,
        unresolved_bins: unresolved,
    }
}

pub fn sq_csv(r: &sq::RadialS) -> String {
    let mut s = String::from("n,q,S,n_modes\n");
    for k in 1..r.s.len() {
        let q = 2.0 * std::f64::consts::PI * k as f64 / r.l as f64;
        writeln!(s, "{k},{q},{},{}", r.s[k], r.n_modes[k]).unwrap();
    }
    s
}

pub struct Sq;

/// Per-cell pressure painted on each cell's territory (owner field), one per snapshot; nodes
/// owned by no cell get the frame's mean.
pub fn painted_fields(dir: &std::path::Path, field: PressureField, times: &[f64]) -> Result<Array3<f64>> {
    let t = read_trajectory(dir)?;
    let (_, owners) = read_fields(dir, "owner")?;
    let per_cell = t.pressure(field);
    let mut out = Array3::zeros(owners.dim());
    for (k, tk) in times.iter().enumerate() {
        let f = t
            .time
            .iter()
            .position(|x| x == tk)
            .ok_or_else(|| anyhow::anyhow!("field snapshot at t = {tk} has no sampled frame"))?;
        let p = frame(per_cell, f);
        let mean = p.iter().sum::<f64>() / t.cells as f64;
        let mut painted = out.index_axis_mut(Axis(0), k);
        ndarray::Zip::from(&mut painted)
            .and(owners.index_axis(Axis(0), k))
            .for_each(|v, &o| *v = if o >= 0.0 { p[o as usize] } else { mean });
    }
    Ok(out)
}

/// S(q) radially averaged over a trajectory's field snapshots (the raw pressure field, or the
/// per-cell pressure painted on each cell), with the number of snapshots.
/// Snapshots before `t_start` are left out (the run's stationary part).
pub fn trajectory_sq(
    dir: &std::path::Path,
    source: SqSource,
    field: PressureField,
    t_start: f64,
) -> Result<(sq::RadialS, usize)> {
    if source == SqSource::Field && field == PressureField::Trace {
        bail!(
            "S(q): `analysis.sq.source = \"field\"` needs node fields, and the trace-form pressure is stored per \
             cell only; use `analysis.sq.source = \"cells\"` with `analysis.pressure.field = \"trace\"`"
        );
    }
    let stored = if field == PressureField::Trace { PressureField::Osm } else { field };
    let (times, mut fields) = read_fields(dir, field_name(stored))?;
    if source == SqSource::Cells {
        fields = painted_fields(dir, field, &times)?;
    }
    if fields.is_empty() {
        bail!("S(q): the trajectory has no field snapshots");
    }
    let used: Vec<_> = fields.outer_iter().zip(&times).filter(|(_, t)| **t >= t_start).map(|(f, _)| f).collect();
    if used.is_empty() {
        bail!("S(q): no field snapshot at or after the stationary start t = {t_start} (last at {:?})", times.last());
    }
    let list: Vec<sq::RadialS> = used.into_iter().map(sq::structure_factor).collect();
    Ok((sq::average(&list), list.len()))
}

impl Stage for Sq {
    fn id(&self) -> &'static str {
        crate::stages::StageId::Sq.as_str()
    }
    fn version(&self) -> u32 {
        // 2: stationary snapshots only; 3: parallel S(q), radial sums added per column block;
        // 4: from the box-scale stationary start
        4
    }
    fn describe(&self) -> &'static str {
        "radially averaged structure factor of the pressure field; low-q and high-q peaks"
    }
    fn run(&self, ctx: &RunCtx) -> Result<()> {
        let SqParams { sq: p, field, radius } = ctx.params()?;
        let st = super::stationarity::read_stationary(ctx.input(Port::Stationary)?)?;
        let (avg, snapshots) = trajectory_sq(ctx.input(Port::Traj)?, p.source, field, st.box_t_start)?;
        std::fs::write(ctx.out_file("sq.csv"), sq_csv(&avg))?;
        let mut s = sq_summary(&avg, snapshots, 2.0 * radius, p.split_diameters, p.unresolved_bins);
        s.t_start = st.box_t_start;
        // FFT bits can differ between CPUs (rustfft picks SIMD paths at run time): round.
        s.s = s.s.iter().map(|v| sig(*v, 10)).collect();
        s.parseval_rel_error = sig(s.parseval_rel_error, 3);
        write_json(&ctx.out_file("summary.json"), &s)
    }
}

// ---------------------------------------------------------------- windowed correlation

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WincorrParams {
    /// Window sides: the divisors of the box between d_min and d_max cell diameters.
    #[serde(rename = "analysis.wincorr")]
    pub wincorr: WincorrCfg,
    #[serde(rename = "model.radius")]
    pub radius: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct WincorrSummary {
    /// Window sides in cell diameters.
    pub d: Vec<f64>,
    pub r: Vec<Option<f64>>,
    pub n_windows: Vec<usize>,
    pub min_windows_per_frame: Vec<usize>,
    /// Window sizes with fewer windows per frame than `min_windows`.
    pub too_few_windows: Vec<bool>,
    pub crossover_d: Option<f64>,
    pub frames: usize,
    /// Stationary part used: first frame and its time (tau).
    pub first_frame: usize,
    pub t_start: f64,
    /// r(d) of the first and the second half of the stationary frames.
    pub r_halves: [Vec<Option<f64>>; 2],
}

pub struct Wincorr;

impl Stage for Wincorr {
    fn id(&self) -> &'static str {
        crate::stages::StageId::Wincorr.as_str()
    }
    fn version(&self) -> u32 {
        // 2: stationary frames only; halves
        2
    }
    fn describe(&self) -> &'static str {
        "windowed density-velocity correlation r(d) of percentile ranks; crossover d*"
    }
    fn run(&self, ctx: &RunCtx) -> Result<()> {
        let WincorrParams { wincorr: p, radius } = ctx.params()?;
        let t = read_trajectory(ctx.input(Port::Traj)?)?;
        let diameter = 2.0 * radius;
        let ds = divisors(t.l, p.d_min * diameter, p.d_max * diameter);
        let speed = t.speed();
        let st = super::stationarity::read_stationary(ctx.input(Port::Stationary)?)?;
        let frames: Vec<wincorr::Frame> = (st.first_frame..t.frames)
            .map(|f| wincorr::Frame { x: frame(&t.x, f), y: frame(&t.y, f), speed: frame(&speed, f) })
            .collect();
        let lf = t.l as f64;
        // the windows: the tiling's divisors, or sliding squares on a grid of the stride
        let sliding = match &p.sliding {
            None => None,
            Some(sl) => {
                let g = lf / (sl.stride * diameter);
                if (g - g.round()).abs() > 1e-9 || g < 1.0 {
                    bail!(
                        "analysis.wincorr.sliding.stride: expected a stride ({} D = {} lattice units) that divides the box (L = {}), found {} grid cells",
                        sl.stride,
                        sl.stride * diameter,
                        t.l,
                        g
                    );
                }
                let g = g.round() as usize;
                let ms: Vec<usize> = sl.sizes.iter().map(|d| (d / sl.stride).round() as usize).collect();
                if let Some(&m) = ms.iter().find(|&&m| 2 * m > g) {
                    bail!(
                        "analysis.wincorr.sliding.sizes: expected sides up to half the box ({} D), found {} D",
                        lf / diameter / 2.0,
                        m as f64 * sl.stride
                    );
                }
                Some((g, ms))
            }
        };
        let at = |h: &[wincorr::Frame]| -> Vec<wincorr::WinCorr> {
            match &sliding {
                None => ds.iter().map(|&d| wincorr::wincorr(h, lf, lf, d as f64)).collect(),
                Some((g, ms)) => ms.iter().map(|&m| wincorr::wincorr_sliding(h, lf, *g, m)).collect(),
            }
        };
        let res = at(&frames);
        // the two halves of the stationary part: run-length convergence
        let (h1, h2) = frames.split_at(frames.len() / 2);
        let half = |h: &[wincorr::Frame]| -> Vec<Option<f64>> {
            at(h).iter().map(|w| Some(w.r).filter(|r| r.is_finite())).collect()
        };
        let halves = [half(h1), half(h2)];
        let mut csv = String::from("d,r,n_windows\n");
        for w in &res {
            writeln!(csv, "{},{},{}", w.d / diameter, w.r, w.n_windows).unwrap();
        }
        std::fs::write(ctx.out_file("wincorr.csv"), csv)?;
        let mut s = wincorr_summary(&res, diameter, p.min_windows, frames.len());
        (s.first_frame, s.t_start, s.r_halves) = (st.first_frame, st.t_start, halves);
        write_json(&ctx.out_file("summary.json"), &s)
    }
}

pub fn wincorr_summary(res: &[wincorr::WinCorr], scale: f64, min_windows: usize, frames: usize) -> WincorrSummary {
    let d: Vec<f64> = res.iter().map(|w| w.d / scale).collect();
    let ok: Vec<bool> = res.iter().map(|w| w.min_windows_per_frame >= min_windows).collect();
    // the crossover uses only window sizes with enough windows
    let (dd, rr): (Vec<f64>, Vec<f64>) =
        res.iter().zip(&ok).filter(|(_, &o)| o).map(|(w, _)| (w.d / scale, w.r)).unzip();
    WincorrSummary {
        d,
        r: res.iter().map(|w| w.r.is_finite().then_some(w.r)).collect(),
        n_windows: res.iter().map(|w| w.n_windows).collect(),
        min_windows_per_frame: res.iter().map(|w| w.min_windows_per_frame).collect(),
        too_few_windows: ok.iter().map(|o| !o).collect(),
        crossover_d: wincorr::crossover(&dd, &rr),
        frames,
        first_frame: 0,
        t_start: 0.0,
        r_halves: [vec![], vec![]],
    }
}
