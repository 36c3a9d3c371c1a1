//! The `stationarity` stage: where a run's stationary part begins, as data.
//!
//! Per frame it records the observables that drift after a start (mean speed, mean area A/a0,
//! the density structure factor at the lowest q of the box, the same for the per-cell
//! pressure); per block of `analysis.stationarity.block` tau it adds the segregation length of
//! g_cross and r(d) at two windows. The rule (`analysis.stationarity.rule`): `chodera` takes,
//! per per-frame observable and for the block series of the segregation length (which drifts
//! longest after a random start), the start that maximises the effective number of
//! uncorrelated samples (analysis::equil), never before `t_min`; `fixed` takes `t_min`. There
//! is one start per class of claim: the local one (the latest over mean speed, mean area and
//! the segregation blocks), which the local analyses (g(r), r(d)) use, and the box-scale one
//! (never earlier; the lowest-q modes as well), which S(q) uses.
//!
//! Stationarity is a finding, never a default. Each observable is tested on its class's
//! stationary part: the halves' means (more than 3 standard errors apart fails), the trend
//! (least-squares slope beyond 4 standard errors and a change above 10 % of the mean or 10
//! effective residual samples: analysis::equil::Trend), and where Chodera's search stopped (a
//! start at the last candidate means the transient's end was not found). An observable whose
//! test cannot run (fewer than 10 effective samples, or fewer than 8 blocks) is not shown
//! stationary either. The block series of the segregation length and of r at the two windows
//! are tested the same way. A claim leaves out the runs that fail a test of an observable it
//! uses (`claims`), and says so.

use super::simulate::{frame, read_trajectory, TrajView};
use super::{sig, write_json};
use crate::analysis::stats::mean;
use crate::analysis::{equil, pressure, rdf, sq, wincorr};
use crate::config::{GrCfg, PressureCfg, StationarityCfg, StationarityRule};
use crate::pipeline::role::Port;
use crate::pipeline::{RunCtx, Stage};
use anyhow::Result;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StationarityParams {
    #[serde(rename = "analysis.stationarity")]
    pub stationarity: StationarityCfg,
    #[serde(rename = "analysis.pressure")]
    pub pressure: PressureCfg,
    #[serde(rename = "analysis.gr")]
    pub gr: GrCfg,
    #[serde(rename = "model.radius")]
    pub radius: f64,
}

pub use crate::summary::{Blocks, ObservableStart};

/// One observable's stationarity test: its class (`local` or `box`), whether it passed, and
/// why not (a drift, a start at the search limit, or too few samples or blocks to test).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct ObservableTest {
    pub name: String,
    pub class: String,
    pub passed: bool,
    pub reason: Option<String>,
}

/// The stage's output (`stationary.json`).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Stationary {
    pub rule: StationarityRule,
    pub t_min: f64,
    /// Time (tau after the relaxation) where the stationary part begins.
    pub t_start: f64,
    pub first_frame: usize,
    pub frames: usize,
    pub frames_used: usize,
    pub t_end: f64,
    /// False when the local observables' stationary part is not shown stationary (see
    /// `reasons`: a drift, a start at the search limit, or a test that could not run).
    pub stationary: bool,
    pub reasons: Vec<String>,
    /// The box-scale class (the lowest-q density and pressure modes, slowest): its own start
    /// (never before the local one) and its own finding.
    #[serde(default)]
    pub box_t_start: f64,
    #[serde(default)]
    pub box_first_frame: usize,
    #[serde(default)]
    pub box_stationary: bool,
    #[serde(default)]
    pub box_reasons: Vec<String>,
    /// Every test that ran (or could not), per observable.
    #[serde(default)]
    pub tests: Vec<ObservableTest>,
    /// Observables with fewer than 10 effective samples in the stationary part: stationary,
    /// but known only roughly (the box-scale density mode is the slowest).
    pub warnings: Vec<String>,
    pub observables: Vec<ObservableStart>,
    /// Window sides (D) of the block r(d).
    pub d_small: Option<f64>,
    pub d_large: Option<f64>,
    pub time: Vec<f64>,
    pub speed: Vec<f64>,
    pub area_ratio: Vec<f64>,
    pub density_q1: Vec<f64>,
    pub pressure_q1: Vec<f64>,
    pub blocks: Blocks,
}

/// A rounded mean, None where it is not a number (an empty series).
fn finite(v: f64) -> Option<f64> {
    v.is_finite().then(|| sig(v, 6))
}

/// Per-frame drifting observables of a trajectory: (speed, area / a0, S_rho(q1), S_p(q1)).
pub fn frame_series(t: &TrajView, p: &PressureCfg, a0: f64) -> [Vec<f64>; 4] {
    let n = t.cells;
    let pv = t.pressure(p.field);
    let mut out: [Vec<f64>; 4] = Default::default();
    for f in 0..t.frames {
        let speed = frame(&t.vx, f).iter().zip(frame(&t.vy, f)).map(|(a, b)| a.hypot(*b)).sum::<f64>() / n as f64;
        out[0].push(speed);
        out[1].push(t.area.as_ref().map(|a| frame(a, f).iter().sum::<f64>() / n as f64 / a0).unwrap_or(f64::NAN));
        let pts = t.points(f);
        out[2].push(sq::lowest_q(&pts, t.l as f64, None));
        out[3].push(sq::lowest_q(&pts, t.l as f64, Some(frame(pv, f))));
    }
    out
}

/// Decide where the stationary part of a trajectory begins (module docs).
pub fn stationarity(t: &TrajView, prm: &StationarityParams) -> Stationary {
    let cfg = &prm.stationarity;
    let d = 2.0 * prm.radius;
    let a0 = std::f64::consts::PI * prm.radius * prm.radius;
    let series = frame_series(t, &prm.pressure, a0);
    let names = ["mean_speed", "mean_area_ratio", "density_q1", "pressure_q1"];
    let dt_frame = if t.frames > 1 { t.time[1] - t.time[0] } else { 1.0 };
    let stride = (t.frames / 100).max(1);
    let detected: Vec<equil::Equilibration> = series.iter().map(|x| equil::detect(x, stride)).collect();
    // blocks: block averages, and g_cross / r(d) from the block's frames
    let mut blocks = Blocks::default();
    let t_end = *t.time.last().unwrap_or(&0.0);
    let nb = ((t_end - t.time[0]) / cfg.block).floor().max(1.0) as usize;
    let pv = t.pressure(prm.pressure.field);
    let speed = t.speed();
    let lf = t.l as f64;
    let wins = |dd: f64| -> Option<f64> {
        let ds = wincorr::divisors(t.l, 0.0, f64::INFINITY);
        ds.into_iter().map(|x| x as f64).min_by(|a, b| (a - dd * d).abs().total_cmp(&(b - dd * d).abs()))
    };
    let (ws, wl) = (wins(cfg.d_small), wins(cfg.d_large));
    for b in 0..nb {
        let (lo, hi) = (t.time[0] + b as f64 * cfg.block, t.time[0] + (b + 1) as f64 * cfg.block);
        let fr: Vec<usize> = (0..t.frames).filter(|&f| t.time[f] >= lo && (t.time[f] < hi || b + 1 == nb)).collect();
        if fr.is_empty() {
            continue;
        }
        blocks.t_lo.push(lo);
        blocks.t_hi.push(if b + 1 == nb { t_end } else { hi });
        let pick = |x: &[f64]| sig(mean(&fr.iter().map(|&f| x[f]).collect::<Vec<_>>()), 6);
        blocks.speed.push(pick(&series[0]));
        blocks.area_ratio.push(pick(&series[1]));
        blocks.density_q1.push(pick(&series[2]));
        blocks.pressure_q1.push(pick(&series[3]));
        let r_max = prm.gr.r_max * d;
        let seg = if r_max < lf / 2.0 {
            let mut g = rdf::Rdf::new(lf, r_max, prm.gr.dr * d);
            for &f in &fr {
                let lab = pressure::labels(frame(pv, f), prm.pressure.high_fraction, prm.pressure.low_fraction);
                g.add_frame(&t.points(f), &lab);
            }
            let rc: Vec<f64> = g.r_center().iter().map(|r| r / d).collect();
            rdf::segregation_length(&rc, &g.g_hl(), prm.gr.dr, prm.gr.r_excl).map(|s| sig(s.1, 4))
        } else {
            None
        };
        blocks.segregation_length.push(seg);
        let frames: Vec<wincorr::Frame> = fr
            .iter()
            .map(|&f| wincorr::Frame { x: frame(&t.x, f), y: frame(&t.y, f), speed: frame(&speed, f) })
            .collect();
        let rd = |w: Option<f64>| {
            w.map(|w| wincorr::wincorr(&frames, lf, lf, w).r).filter(|r| r.is_finite()).map(|r| sig(r, 4))
        };
        blocks.r_small.push(rd(ws));
        blocks.r_large.push(rd(wl));
    }
    // the block series of the segregation length joins the rule (a block without a crossing
    // in range counts as r_max): it drifts longest after a random start
    let seg_series: Vec<f64> = blocks.segregation_length.iter().map(|v| v.unwrap_or(prm.gr.r_max)).collect();
    let seg_eq = equil::detect(&seg_series, 1);
    let seg_t0 = blocks.t_lo.get(seg_eq.start).copied().unwrap_or(0.0);
    let chodera = cfg.rule == StationarityRule::Chodera;
    // one start per class: the local observables (speed, area, the block segregation length)
    // for the local claims; the box-scale modes as well for the box-scale ones
    let advance = |mut f: usize, t0: f64| {
        while f < t.frames && t.time[f] < t0 {
            f += 1;
        }
        f
    };
    let (mut first, mut first_box) = if chodera {
        let local = detected[0].start.max(detected[1].start);
        (local, local.max(detected[2].start).max(detected[3].start))
    } else {
        (0, 0)
    };
    if chodera {
        first = advance(first, seg_t0);
        first_box = first_box.max(first);
    }
    first = advance(first, cfg.t_min).min(t.frames.saturating_sub(1));
    first_box = advance(first_box, cfg.t_min).min(t.frames.saturating_sub(1));
    // the last start Chodera's search may pick: a start there means it never found the end
    // of the transient, so the run is not shown stationary
    let limit = |n: usize, stride: usize| ((3 * n / 4).max(1) - 1) / stride * stride;
    let mut tests: Vec<ObservableTest> = Vec::new();
    let mut warnings = Vec::new();
    let mut test = |name: &str, class: &str, failure: Option<String>| {
        tests.push(ObservableTest {
            name: name.into(),
            class: class.into(),
            passed: failure.is_none(),
            reason: failure,
        });
    };
    let observables: Vec<ObservableStart> = names
        .iter()
        .zip(&series)
        .zip(&detected)
        .enumerate()
        .map(|(k, ((name, x), e))| {
            let local = k < 2;
            let from = if local { first } else { first_box };
            let class = if local { "local" } else { "box" };
            let part = &x[from..];
            let g = equil::statistical_inefficiency(part);
            let n_eff = part.len() as f64 / g;
            let z = equil::half_difference_z(part);
            let tr = equil::trend(part);
            let tz = tr.z;
            // the halves test needs its standard errors: with fewer than 10 effective samples
            // (5 per half) the inefficiency of each half is underestimated, so the test cannot
            // run and the observable is not shown stationary
            let failure = if chodera && e.start == limit(t.frames, stride) {
                Some(format!("{name}: its detected start is the last the search may pick (t = {:.0}): the transient's end was not found", t.time[e.start]))
            } else if !(z.is_finite() && n_eff >= 10.0) {
                Some(format!("{name}: only {n_eff:.1} effective samples after t_start: the halves test cannot run (correlation time {:.0} tau)", g * dt_frame))
            } else if z.abs() > 3.0 {
                Some(format!("{name}: the stationary part's halves differ by {z:.1} standard errors"))
            } else if tr.drifting() {
                Some(format!("{name}: still drifting after t_start (trend {tz:.1} standard errors)"))
            } else {
                None
            };
            test(name, class, failure);
            ObservableStart {
                name: name.to_string(),
                t0: t.time[e.start.min(t.frames - 1)],
                correlation_time: sig(g * dt_frame, 4),
                n_eff: sig(n_eff, 4),
                drift_z: z.is_finite().then(|| sig(z, 3)),
                mean: finite(mean(part)),
            }
        })
        .collect();
    let mut observables = observables;
    let t_start = t.time[first];
    // block series from t_start on: the segregation length and r at the two windows
    let block_part = |v: &[Option<f64>], missing: Option<f64>| -> Vec<f64> {
        v.iter().zip(&blocks.t_lo).filter(|(_, lo)| **lo >= t_start - 1e-9).filter_map(|(x, _)| x.or(missing)).collect()
    };
    let seg_part = block_part(&blocks.segregation_length, Some(prm.gr.r_max));
    let r_small = block_part(&blocks.r_small, None);
    let r_large = block_part(&blocks.r_large, None);
    for (name, part, at_limit) in [
        (
            "segregation_length_blocks",
            &seg_part,
            chodera && seg_eq.start == limit(seg_series.len(), 1) && seg_series.len() > 1,
        ),
        ("r_small_blocks", &r_small, false),
        ("r_large_blocks", &r_large, false),
    ] {
        let z = equil::half_difference_z(part);
        let tr = equil::trend(part);
        let tz = tr.z;
        let failure = if at_limit {
            Some(format!(
                "{name}: its detected start is the last block the search may pick: the transient's end was not found"
            ))
        } else if !z.is_finite() {
            Some(format!("{name}: {} {:.0}-tau blocks after t_start: the halves test needs 8", part.len(), cfg.block))
        } else if z.abs() > 3.0 {
            Some(format!("{name}: the stationary blocks' halves differ by {z:.1} standard errors"))
        } else if tr.drifting() {
            Some(format!("{name}: still drifting after t_start (trend {tz:.1} standard errors)"))
        } else {
            None
        };
        test(name, "local", failure);
        if name == "segregation_length_blocks" {
            if part.is_empty() {
                warnings.push(format!(
                    "{name}: no {:.0}-tau block after t_start; the run is too short to follow it",
                    cfg.block
                ));
            }
            let g = equil::statistical_inefficiency(part);
            observables.push(ObservableStart {
                name: name.into(),
                t0: seg_t0,
                correlation_time: sig(g * cfg.block, 4),
                n_eff: sig(part.len() as f64 / g, 4),
                drift_z: z.is_finite().then(|| sig(z, 3)),
                mean: finite(mean(part)),
            });
        }
    }
    let reasons: Vec<String> = tests.iter().filter(|x| x.class == "local").filter_map(|x| x.reason.clone()).collect();
    let box_reasons: Vec<String> = tests.iter().filter(|x| x.class == "box").filter_map(|x| x.reason.clone()).collect();
    Stationary {
        rule: cfg.rule,
        t_min: cfg.t_min,
        t_start,
        first_frame: first,
        frames: t.frames,
        frames_used: t.frames - first,
        t_end,
        stationary: reasons.is_empty(),
        reasons,
        box_t_start: t.time[first_box],
        box_first_frame: first_box,
        box_stationary: box_reasons.is_empty(),
        box_reasons,
        tests,
        warnings,
        observables,
        d_small: ws.map(|w| w / d),
        d_large: wl.map(|w| w / d),
        time: t.time.clone(),
        speed: series[0].iter().map(|v| sig(*v, 6)).collect(),
        area_ratio: series[1].iter().map(|v| sig(*v, 6)).collect(),
        density_q1: series[2].iter().map(|v| sig(*v, 6)).collect(),
        pressure_q1: series[3].iter().map(|v| sig(*v, 6)).collect(),
        blocks,
    }
}

/// The stationary part of a run, read back by the analyses (first frame, t_start).
pub fn read_stationary(dir: &std::path::Path) -> Result<Stationary> {
    super::read_json(&dir.join("stationary.json"))
}

pub struct StationarityStage;

impl Stage for StationarityStage {
    fn id(&self) -> &'static str {
        crate::stages::StageId::Stationarity.as_str()
    }
    fn version(&self) -> u32 {
        // 2: few effective samples is a warning, not a failure; 3: the block segregation
        // length joins the rule; 4: the halves test only with 10 effective samples; 5: the
        // trend test; 6: a trend counts where it is large or its error is trustworthy; 7: one
        // start per class (local, box-scale), a start at the search limit or a test that cannot
        // run is not shown stationary, r at the two windows tested like the segregation length
        7
    }
    fn describe(&self) -> &'static str {
        "drifting observables per frame and per block; where the stationary part begins (Chodera's rule)"
    }
    fn run(&self, ctx: &RunCtx) -> Result<()> {
        let prm: StationarityParams = ctx.params()?;
        let t = read_trajectory(ctx.input(Port::Traj)?)?;
        write_json(&ctx.out_file("stationary.json"), &stationarity(&t, &prm))
    }
}
