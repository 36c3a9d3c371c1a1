//! Speed-accuracy studies (`study-<name>` targets): one numerical choice swept at a time.
//!
//! `simulate_probe` is `simulate` that records an instability as a result instead of failing
//! (a study must find the stability boundary, not stop at it). `study` reads every probe of a
//! sweep and reports, per setting, the cost (wall seconds of its simulate stage, read from the
//! cache manifest: informative, so it is not part of any key) and the key numbers (windowed
//! correlation at a small and a large window, crossover, mean speed, mean area ratio) as mean
//! +- SEM over seeds, and their error against the reference setting (the most expensive one).

use super::analyses::{gr_summary, sq_summary, trajectory_rdf, trajectory_sq};
use super::simulate::{read_trajectory, summarize, write_trajectory};
use super::{read_json, sig, write_json};
use crate::analysis::{pressure, stats, wincorr as wc};
use crate::config::{GrCfg, PressureCfg, SqCfg};
use crate::model::run::{run, RunSpec};
use crate::pipeline::{RunCtx, Stage};
use anyhow::Result;
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};

pub struct SimulateProbe;

impl Stage for SimulateProbe {
    fn id(&self) -> &'static str {
        "simulate_probe"
    }
    fn version(&self) -> u32 {
        // 2: run.json records the spec nested like paper.toml
        2
    }
    fn describe(&self) -> &'static str {
        "a simulation for a study: an instability is recorded as a result, not an error"
    }
    fn run(&self, ctx: &RunCtx) -> Result<()> {
        let spec = ctx.params::<RunSpec>()?;
        super::simulate::check_memory(&spec, std::env::var_os("EPISCALE_IGNORE_MEMORY").is_some())?;
        match run(&spec, |d, t| {
            ctx.progress.set_length(t);
            ctx.progress.set_position(d);
        }) {
            Ok(tr) => {
                write_trajectory(ctx.out, &spec, &tr)?;
                write_json(&ctx.out_file("run.json"), &summarize(&spec, &tr))
            }
            Err(e) => write_json(
                &ctx.out_file("unstable.json"),
                &json!({"step": e.step, "time": e.time, "cell": e.cell, "what": e.what, "dt": e.dt, "message": e.to_string()}),
            ),
        }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudyParams {
    pub study: String,
    /// The numerics key swept, e.g. `numerics.dt`.
    pub param: String,
    pub values: Vec<f64>,
    pub seeds: Vec<u64>,
    /// Windows (cell diameters) at which r(d) is compared.
    pub d_small: f64,
    pub d_large: f64,
    #[serde(rename = "model.radius")]
    pub radius: f64,
    #[serde(rename = "analysis.pressure")]
    pub pressure: PressureCfg,
    #[serde(rename = "analysis.gr")]
    pub gr: GrCfg,
    #[serde(rename = "analysis.sq")]
    pub sq: SqCfg,
}

pub struct Study;

/// Segregation length (interpolated crossing, cell diameters) and whether it had enough
/// high/low cells; None when g_cross never crosses 1 in range or r_max does not fit the box.
fn segregation(t: &super::simulate::TrajView, p: &StudyParams) -> Option<f64> {
    let d = 2.0 * p.radius;
    // a small box caps the range at half its side (the crossing may then lie beyond it)
    let r_max = (p.gr.r_max * d).min((t.l as f64 / 2.0 - p.gr.dr * d).max(p.gr.dr * d));
    let vals = t.pressure(p.pressure.field);
    let g = trajectory_rdf(t, 0, r_max, p.gr.dr * d, |f| {
        pressure::labels(&vals[f * t.cells..(f + 1) * t.cells], p.pressure.high_fraction, p.pressure.low_fraction)
    });
    gr_summary(&g, d, p.gr.r_excl, p.gr.min_cells).segregation_length_interp
}

/// Low-q peak wavelength of S(q) (cell diameters) as the sq stage computes it; Err when the
/// trajectory has no field snapshots, Ok(None) when the peak is unresolved.
fn sq_low_q(dir: &std::path::Path, p: &StudyParams) -> Result<Option<f64>> {
    let (avg, snapshots) = trajectory_sq(dir, p.sq.source, p.pressure.field, f64::NEG_INFINITY)?;
    Ok(sq_summary(&avg, snapshots, 2.0 * p.radius, p.sq.split_diameters, p.sq.unresolved_bins).low_q_wavelength)
}

fn nearest(d: &[f64], target: f64) -> usize {
    (0..d.len()).min_by(|&a, &b| (d[a] - target).abs().total_cmp(&(d[b] - target).abs())).unwrap()
}

impl Stage for Study {
    fn id(&self) -> &'static str {
        "study"
    }
    fn version(&self) -> u32 {
        // 2: records the compared windows; 3: segregation length, S(q) low-q peak, seeds sweep
        3
    }
    fn describe(&self) -> &'static str {
        "a speed-accuracy sweep: cost and key numbers per setting, errors against the reference"
    }
    fn run(&self, ctx: &RunCtx) -> Result<()> {
        let p: StudyParams = ctx.params()?;
        let dia = 2.0 * p.radius;
        // a seeds study: setting k uses the first k seeds, pays for all of them, and shares its
        // seeds with the reference
        let seeds_study = p.param == "numerics.seeds";
        let mut rows = Vec::new();
        for (i, v) in p.values.iter().enumerate() {
            let mut cost = Vec::new();
            let mut cpu: Vec<Option<f64>> = Vec::new();
            let (mut rs, mut rl, mut cr, mut sp, mut ar) = (vec![], vec![], vec![], vec![], vec![]);
            let (mut seg, mut sqw, mut sq_unresolved, mut sq_missing) = (vec![], vec![], 0usize, None);
            let mut unstable: Option<Value> = None;
            // a seeds study uses the first `value` seeds; every other study all of them
            let seeds: Vec<u64> =
                if seeds_study { p.seeds.iter().copied().take(*v as usize).collect() } else { p.seeds.clone() };
            for s in &seeds {
                let dir =
                    if seeds_study { ctx.input(&format!("seed{s}"))? } else { ctx.input(&format!("v{i:02}/seed{s}"))? };
                let man: Value = read_json(&dir.parent().unwrap().join("manifest.json"))?;
                cost.push(man["seconds"].as_f64().unwrap_or(f64::NAN));
                cpu.push(man["cpu_seconds"].as_f64());
                if dir.join("unstable.json").exists() {
                    unstable = Some(read_json(&dir.join("unstable.json"))?);
                    continue;
                }
                let t = read_trajectory(dir)?;
                let speed: Vec<f64> = t.vx.iter().zip(&t.vy).map(|(a, b)| a.hypot(*b)).collect();
                let frames: Vec<wc::Frame> = (0..t.frames)
                    .map(|f| {
                        let r = f * t.cells..(f + 1) * t.cells;
                        wc::Frame { x: &t.x[r.clone()], y: &t.y[r.clone()], speed: &speed[r] }
                    })
                    .collect();
                let ds = wc::divisors(t.l, 0.5 * dia, t.l as f64 / 4.0);
                let res: Vec<wc::WinCorr> =
                    ds.iter().map(|&d| wc::wincorr(&frames, t.l as f64, t.l as f64, d as f64)).collect();
                let dd: Vec<f64> = res.iter().map(|w| w.d / dia).collect();
                let r: Vec<f64> = res.iter().map(|w| w.r).collect();
                rs.push(r[nearest(&dd, p.d_small)]);
                rl.push(r[nearest(&dd, p.d_large)]);
                cr.push(wc::crossover(&dd, &r).unwrap_or(f64::NAN));
                sp.push(stats::mean(&speed));
                ar.push(t.summary.mean_area_ratio);
                seg.push(segregation(&t, &p).unwrap_or(f64::NAN));
                match sq_low_q(dir, &p) {
                    Ok(Some(w)) => sqw.push(w),
                    Ok(None) => sq_unresolved += 1,
                    Err(_) => sq_missing = Some("no field snapshots"),
                }
            }
            // cost of a setting: all its runs (a seeds study pays per seed)
            let cost_total = if seeds_study { cost.iter().sum::<f64>() } else { stats::mean(&cost) };
            let cpu_all: Option<Vec<f64>> = cpu.iter().copied().collect();
            let cpu_total = cpu_all.map(|c| if seeds_study { c.iter().sum::<f64>() } else { stats::mean(&c) });
            let ms = |v: &[f64]| json!({"mean": sig(stats::mean(v), 6), "sem": sig(stats::sem(v), 4)});
            rows.push(json!({
                "value": v, "wall_seconds": cost_total, "cpu_seconds": cpu_total, "stable": unstable.is_none(), "unstable": unstable,
                "r_small": ms(&rs), "r_large": ms(&rl), "crossover_d": ms(&cr), "mean_speed": ms(&sp), "mean_area_ratio": ms(&ar),
                "segregation_length": ms(&seg),
                "sq_low_q_wavelength": if let Some(why) = sq_missing { json!({"status": why}) }
                    else if sqw.is_empty() { json!({"status": "unresolved", "unresolved_seeds": sq_unresolved}) }
                    else { json!({"mean": sig(stats::mean(&sqw), 6), "sem": sig(stats::sem(&sqw), 4), "unresolved_seeds": sq_unresolved}) },
            }));
        }
        // reference: the most expensive stable setting
        let stable: Vec<usize> = (0..rows.len()).filter(|&i| rows[i]["stable"].as_bool() == Some(true)).collect();
        let reference = stable.iter().copied().max_by(|&a, &b| {
            rows[a]["wall_seconds"].as_f64().unwrap_or(0.0).total_cmp(&rows[b]["wall_seconds"].as_f64().unwrap_or(0.0))
        });
        if let Some(r0) = reference {
            let refv = rows[r0].clone();
            for row in rows.iter_mut() {
                if row["stable"].as_bool() != Some(true) {
                    continue;
                }
                let mut errs = serde_json::Map::new();
                for k in [
                    "r_small",
                    "r_large",
                    "crossover_d",
                    "segregation_length",
                    "sq_low_q_wavelength",
                    "mean_speed",
                    "mean_area_ratio",
                ] {
                    if row[k]["mean"].is_null() || refv[k]["mean"].is_null() {
                        continue;
                    }
                    let (a, b) =
                        (row[k]["mean"].as_f64().unwrap_or(f64::NAN), refv[k]["mean"].as_f64().unwrap_or(f64::NAN));
                    let (ea, eb) = (row[k]["sem"].as_f64().unwrap_or(0.0), refv[k]["sem"].as_f64().unwrap_or(0.0));
                    // a seeds study's settings share seeds with the reference: compare against
                    // the setting's own SEM only
                    let unc = if seeds_study { ea } else { (ea * ea + eb * eb).sqrt() };
                    errs.insert(k.into(), json!({"diff": sig(a - b, 4), "uncertainty": sig(unc, 4), "within": (a - b).abs() <= unc.max(1e-12) * 1.0}));
                }
                row["error"] = Value::Object(errs);
            }
        }
        let boundary = {
            let st: Vec<f64> =
                rows.iter().filter(|r| r["stable"] == json!(true)).map(|r| r["value"].as_f64().unwrap()).collect();
            let un: Vec<f64> =
                rows.iter().filter(|r| r["stable"] == json!(false)).map(|r| r["value"].as_f64().unwrap()).collect();
            json!({"largest_stable": st.iter().copied().fold(f64::NAN, f64::max), "smallest_unstable": un.iter().copied().fold(f64::NAN, f64::min)})
        };
        write_json(
            &ctx.out_file("panel.json"),
            &json!({"panel": format!("study-{}", p.study), "kind": "study", "param": p.param, "seeds": p.seeds,
                    "d": {"small": p.d_small, "large": p.d_large},
                    "reference": reference.map(|i| rows[i]["value"].clone()), "stability": boundary, "rows": rows,
                    "key_numbers": {}, "flags": [], "curves": {},
                    "note": "cost = wall seconds of each setting's simulate stage on this machine (from the cache manifest); cpu_seconds where the manifest records it (exact for builds with --jobs 1)"}),
        )
    }
}
