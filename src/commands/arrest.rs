//! `episcale arrest`: is a scenario's state fluid or arrested? From the cached trajectories of
//! a preset's runs (built by its panels; nothing is simulated here): two-time mean-squared
//! displacement and self-overlap, the structural relaxation time tau_alpha, and the
//! bond-orientational order psi_6 at the start, middle and end of each run
//! (`analysis::arrest`). Writes `arrest.json` and the figures `arrest_msd` and `arrest_q` (PNG, SVG)
//! into the preset's figures folder.
//!
//! The declared reading: a run is fluid on its own time scale when Q(a = 0.3 D) falls below
//! 1/e within half the run (tau_alpha exists); a state with no tau_alpha within half the run
//! is arrested on that scale, and no stationary statistic averages over its configurations
//! (a run's frames then sample one configuration). It ages when Q at a fixed lag rises with
//! the waiting time t_w.

use super::{figures_dir_of, load, store_of};
use crate::analysis::arrest;
use crate::cli::ConfigArgs;
use crate::figures::{line_plot, LinePlot, Series, PALETTE};
use crate::pipeline::{Engine, Freshness};
use crate::plan::plan;
use crate::stages::StageId;
use anyhow::{anyhow, bail, Result};
use plotters::prelude::SeriesLabelPosition;
use serde::Serialize;

/// Overlap radius (D): a cell counts as not relaxed until it moved a third of a diameter.
const OVERLAP_D: f64 = 0.3;

#[derive(Debug, Serialize)]
struct RunArrest {
    run: String,
    start: String,
    /// Lags (tau) and the MSD (D^2) and Q averaged over every start frame.
    lag: Vec<f64>,
    msd: Vec<f64>,
    q: Vec<f64>,
    /// tau_alpha (tau): the first lag with Q < 1/e; None when Q stays above it.
    tau_alpha: Option<f64>,
    /// Q at the lag of a quarter run, from waiting times 0, a quarter and a half run.
    aging_t_w: Vec<f64>,
    aging_q: Vec<f64>,
    /// (t, global |<psi_6>|, local <|psi_6|>) at the run's start, middle and end.
    psi6: Vec<[f64; 3]>,
    /// Root-mean-squared displacement over the whole run (D).
    rms_whole_run: f64,
}

#[derive(Debug, Serialize)]
struct ScenarioArrest {
    scenario: String,
    panel: String,
    runs: Vec<RunArrest>,
    /// Fluid (every run has tau_alpha), arrested (none has), or mixed.
    reading: String,
}

pub fn arrest(cfg: &ConfigArgs, panels: &[String]) -> Result<i32> {
    let loaded = load(cfg)?;
    let p = plan(&loaded)?;
    let store = store_of(&loaded);
    let registry = crate::stages::registry();
    let engine = Engine { graph: &p.graph, registry: &registry, store: &store };
    let diameter = 2.0 * loaded.config.model.radius;
    let mut out = Vec::new();
    let mut curves: Vec<Series> = Vec::new();
    let mut q_curves: Vec<Series> = Vec::new();
    let (mut behind, mut q_behind): (Vec<Series>, Vec<Series>) = (Vec::new(), Vec::new());
    for (k, panel) in panels.iter().enumerate() {
        let &root = p
            .panels
            .get(panel)
            .ok_or_else(|| anyhow!("error in --panels: `{panel}` is not a panel of preset `{}`", loaded.preset))?;
        let scenario =
            loaded.config.panels.get(panel).and_then(|x| x.scenario.clone()).unwrap_or_else(|| "base".into());
        let mut runs = Vec::new();
        for (i, f) in engine.explain(&[root])? {
            let node = &p.graph.nodes[i];
            // a panel that compares with another scenario reads its runs too: keep its own
            if node.stage != StageId::Simulate.as_str() || !node.name.contains(&format!("/{scenario}/")) {
                continue;
            }
            let Freshness::Fresh(key) = f else {
                bail!(
                    "run `{}` of `{panel}` is not cached: build `{panel}` on preset `{}` first",
                    node.name,
                    loaded.preset
                );
            };
            let _reading = store.read_lock(&key)?;
            let tr = crate::stages::simulate::read_trajectory(&store.out_dir(&key))?;
            let spec: crate::model::run::RunSpec = serde_json::from_value(node.params.clone())?;
            let l = tr.l as f64;
            // active frames only (t >= 0)
            let f0 = tr.time.iter().position(|t| *t >= 0.0).unwrap_or(0);
            let xs: Vec<Vec<f64>> = (f0..tr.frames).map(|f| tr.x.row(f).to_vec()).collect();
            let ys: Vec<Vec<f64>> = (f0..tr.frames).map(|f| tr.y.row(f).to_vec()).collect();
            let dt = if tr.frames - f0 > 1 { tr.time[f0 + 1] - tr.time[f0] } else { 1.0 };
            let disp = arrest::displacements(&xs, &ys, l);
            let n = disp.len();
            let a = OVERLAP_D * diameter;
            let mut lags = Vec::new();
            let mut lag = 1usize;
            while lag <= n / 2 {
                lags.push(lag);
                lag = ((lag as f64 * 1.5).ceil() as usize).max(lag + 1);
            }
            // the grid ends at half the run exactly
            if lags.last().is_some_and(|l| *l < n / 2) {
                lags.push(n / 2);
            }
            let (mut msd, mut q) = (Vec::new(), Vec::new());
            for &lg in &lags {
                // start frames every lag/4 keep the cost linear in the run
                let (m, qq) = arrest::averaged(&disp, lg, lg / 4, a).expect("a lag of at most half the run");
                msd.push(m / (diameter * diameter));
                q.push(qq);
            }
            let tau_alpha = arrest::tau_alpha(&lags, &q).map(|l| l as f64 * dt);
            let quarter = (n / 4).max(1);
            let aging_t_w: Vec<f64> = [0, quarter, 2 * quarter].iter().map(|w| *w as f64 * dt).collect();
            let aging_q: Vec<f64> = [0, quarter, 2 * quarter]
                .iter()
                .filter_map(|w| arrest::two_time(&disp, *w, quarter, a).map(|x| x.1))
                .collect();
            let psi6 = [0, n / 2, n - 1]
                .iter()
                .map(|&f| {
                    let pts: Vec<(f64, f64)> = xs[f].iter().zip(&ys[f]).map(|(a, b)| (*a, *b)).collect();
                    let (g, loc) = arrest::psi6(&pts, l);
                    [tr.time[f0 + f], g, loc]
                })
                .collect();
            let whole = arrest::two_time(&disp, 0, n - 1, a).map(|x| x.0.sqrt() / diameter).unwrap_or(f64::NAN);
            let start = format!("{:?}", spec.numerics.init).to_lowercase();
            runs.push(RunArrest {
                run: node.name.clone(),
                start,
                lag: lags.iter().map(|l| *l as f64 * dt).collect(),
                msd,
                q,
                tau_alpha,
                aging_t_w,
                aging_q,
                psi6,
                rms_whole_run: whole,
            });
        }
        if runs.is_empty() {
            bail!("`{panel}` has no simulated runs");
        }
        // per start: the mean over its runs drawn and named, each run thin behind it
        let starts: Vec<String> = runs.iter().fold(Vec::new(), |mut v, r| {
            if !v.contains(&r.start) {
                v.push(r.start.clone());
            }
            v
        });
        for st in &starts {
            let of: Vec<&RunArrest> = runs.iter().filter(|r| &r.start == st).collect();
            let mean = |get: &dyn Fn(&RunArrest) -> &Vec<f64>| -> Vec<f64> {
                (0..get(of[0]).len()).map(|i| of.iter().map(|r| get(r)[i]).sum::<f64>() / of.len() as f64).collect()
            };
            let series = |y: Vec<f64>, name: String| Series {
                name,
                x: of[0].lag.clone(),
                y,
                err: vec![],
                err_lo: vec![],
                xerr: vec![],
                xerr_lo: vec![],
                hollow: vec![],
                dashed: st != "lattice",
                color: PALETTE[k % PALETTE.len()],
            };
            let name = format!("{}, {st} start ({} runs)", scenario.replace('_', " "), of.len());
            curves.push(series(mean(&|r| &r.msd), name.clone()));
            q_curves.push(series(mean(&|r| &r.q), name));
            for r in &of {
                behind.push(series(r.msd.clone(), String::new()));
                q_behind.push(series(r.q.clone(), String::new()));
            }
        }
        let fluid = runs.iter().filter(|r| r.tau_alpha.is_some()).count();
        let reading = match fluid {
            0 => format!("arrested on the runs' time scale: Q(a = {OVERLAP_D} D) stays above 1/e up to half a run in all {} runs", runs.len()),
            f if f == runs.len() => format!("fluid: tau_alpha within half a run in all {f} runs"),
            f => format!("mixed: tau_alpha within half a run in {f} of {} runs", runs.len()),
        };
        println!("{scenario} ({panel}): {reading}");
        for r in &runs {
            println!(
                "  {}: rms displacement over the run {:.3} D, tau_alpha {}, Q(t_w, T/4) {:?}, psi6 global/local {:?}",
                r.run,
                r.rms_whole_run,
                r.tau_alpha.map(|t| format!("{t:.0} tau")).unwrap_or_else(|| "none".into()),
                r.aging_q.iter().map(|x| (x * 1000.0).round() / 1000.0).collect::<Vec<_>>(),
                r.psi6
                    .iter()
                    .map(|x| [(x[1] * 1000.0).round() / 1000.0, (x[2] * 1000.0).round() / 1000.0])
                    .collect::<Vec<_>>()
            );
        }
        out.push(ScenarioArrest { scenario, panel: panel.clone(), runs, reading });
    }
    let dir = figures_dir_of(&loaded);
    std::fs::create_dir_all(&dir)?;
    crate::stages::write_json(&dir.join("arrest.json"), &serde_json::to_value(&out)?)?;
    let plot = LinePlot {
        top_wavelength: false,
        title: "mean-squared displacement, centre of mass removed".into(),
        x_label: "lag (τ)".into(),
        y_label: "MSD (D², D = 2R)".into(),
        log_x: true,
        log_y: true,
        series: curves,
        h_line: Some(OVERLAP_D * OVERLAP_D),
        v_marks: vec![],
        note: Some(format!("mean over runs, each run thin; line: ({OVERLAP_D} D)², the overlap radius")),
        legend: SeriesLabelPosition::LowerRight,
        paper: vec![],
        behind,
        verdicts: vec![],
    };
    line_plot(&plot, &dir, "arrest_msd")?;
    let plot = LinePlot {
        top_wavelength: false,
        title: format!("self-overlap Q(lag), a = {OVERLAP_D} D"),
        x_label: "lag (τ)".into(),
        y_label: "self-overlap Q (moved < a)".into(),
        log_x: true,
        log_y: false,
        series: q_curves,
        h_line: Some((-1.0f64).exp()),
        v_marks: vec![],
        note: Some("mean over runs, each run thin; line: 1/e, where Q falls at τα".into()),
        legend: SeriesLabelPosition::LowerLeft,
        paper: vec![],
        behind: q_behind,
        verdicts: vec![],
    };
    line_plot(&plot, &dir, "arrest_q")?;
    println!("wrote {} and the figures arrest_msd, arrest_q (PNG, SVG)", dir.join("arrest.json").display());
    Ok(0)
}
