//! Speed-accuracy studies (`study-<name>` targets): one numerical choice swept at a time.
//!
//! `simulate_probe` is `simulate` that records an instability as a result instead of failing
//! (a study must find the stability boundary, not stop at it). `study` reads every probe of a
//! sweep and writes a typed [`StudySummary`]: per setting, the cost (planned cell-node updates:
//! deterministic, so the study is a function of its key; measured seconds stay in the runs'
//! manifests) and the key numbers (windowed correlation at a small and a large window,
//! crossover, segregation length, S(q) low-q wavelength, mean speed, mean area ratio) as mean
//! +- SEM over seeds, and their difference from the reference setting paper.toml declares, in
//! units of the seed-to-seed uncertainty.

use super::analyses::{gr_summary, sq_summary, trajectory_rdf, trajectory_sq};
use super::simulate::{frame, read_trajectory, simulate_into, summarize};
use super::stationarity::{stationarity, StationarityParams};
use super::{read_json, sig, write_json};
use crate::analysis::{pressure, stats, wincorr as wc};
use crate::config::{GrCfg, PressureCfg, SqCfg, StationarityCfg};
use crate::model::run::RunSpec;
use crate::pipeline::{RunCtx, Stage};
use crate::summary::StudySetup;
use anyhow::Result;
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};
use std::collections::BTreeMap;

pub struct SimulateProbe;

impl Stage for SimulateProbe {
    fn id(&self) -> &'static str {
        crate::stages::StageId::SimulateProbe.as_str()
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
        let _reserved = super::simulate::check_memory(&spec, super::simulate::ignore_memory())?;
        match simulate_into(ctx.out, &spec, |d, t| {
            ctx.progress.set_length(t);
            ctx.progress.set_position(d);
        })? {
            Ok(tr) => write_json(&ctx.out_file("run.json"), &summarize(&spec, &tr)),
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
    /// Planned cell-node updates per setting (per run; a seeds study: all its runs).
    pub cell_node_updates: Vec<f64>,
    pub reference: f64,
    /// The preset's own setting, if it is one of the values.
    pub chosen: Option<f64>,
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
    /// The test that decides which runs and frames count (the panels' own).
    #[serde(rename = "analysis.stationarity")]
    pub stationarity: StationarityCfg,
    /// What every setting shares: the numerics before the swept one is applied.
    pub setup: StudySetup,
}

pub struct Study;

/// Segregation length (interpolated crossing, cell diameters) and whether it had enough
/// high/low cells; None when g_cross never crosses 1 in range or r_max does not fit the box.
fn segregation(t: &super::simulate::TrajView, first: usize, p: &StudyParams) -> Option<f64> {
    let d = 2.0 * p.radius;
    // a small box caps the range at half its side (the crossing may then lie beyond it)
    let r_max = (p.gr.r_max * d).min((t.l as f64 / 2.0 - p.gr.dr * d).max(p.gr.dr * d));
    let vals = t.pressure(p.pressure.field);
    let g = trajectory_rdf(t, first, r_max, p.gr.dr * d, |f| {
        pressure::labels(frame(vals, f), p.pressure.high_fraction, p.pressure.low_fraction)
    });
    gr_summary(&g, d, p.gr.r_excl, p.gr.min_cells).segregation_length_interp
}

/// Low-q peak wavelength of S(q) (cell diameters) as the sq stage computes it, from the
/// snapshots at or after `t_start`; Err when the trajectory has no field snapshots, Ok(None)
/// when the peak is unresolved.
fn sq_low_q(dir: &std::path::Path, t_start: f64, p: &StudyParams) -> Result<Option<f64>> {
    let (avg, snapshots) = trajectory_sq(dir, p.sq.source, p.pressure.field, t_start)?;
    Ok(sq_summary(&avg, snapshots, 2.0 * p.radius, p.sq.split_diameters, p.sq.unresolved_bins).low_q_wavelength)
}

fn nearest(d: &[f64], target: f64) -> usize {
    (0..d.len()).min_by(|&a, &b| (d[a] - target).abs().total_cmp(&(d[b] - target).abs())).unwrap()
}

impl Stage for Study {
    fn id(&self) -> &'static str {
        crate::stages::StageId::Study.as_str()
    }
    fn version(&self) -> u32 {
        // 2: records the compared windows; 3: segregation length, S(q) low-q peak, seeds sweep;
        // 4: typed summary, declared reference, cost in cell-node updates, z = diff / uncertainty;
        // 5: stationary runs and frames only, the setup recorded
        5
    }
    fn describe(&self) -> &'static str {
        "a speed-accuracy sweep: cost and key numbers per setting, differences from the reference"
    }
    fn run(&self, ctx: &RunCtx) -> Result<()> {
        use crate::summary::{MeanSem, StudyError, StudyNumber as N, StudyRow, StudySummary};
        let p: StudyParams = ctx.params()?;
        let dia = 2.0 * p.radius;
        // a seeds study: setting k uses the first k seeds, pays for all of them, and shares its
        // seeds with the reference
        let seeds_study = p.param == "numerics.seeds";
        let stationarity_params = StationarityParams {
            stationarity: p.stationarity.clone(),
            pressure: p.pressure.clone(),
            gr: p.gr.clone(),
            radius: p.radius,
        };
        let mut rows = Vec::new();
        for (i, v) in p.values.iter().enumerate() {
            let mut got: BTreeMap<N, Vec<f64>> = BTreeMap::new();
            let (mut sq_unresolved, mut sq_status) = (0usize, None);
            let mut unstable: Option<Value> = None;
            let (mut runs, mut stationary_runs, mut box_stationary_runs) = (0usize, 0usize, 0usize);
            // a seeds study uses the first `value` seeds; every other study all of them
            let seeds: Vec<u64> =
                if seeds_study { p.seeds.iter().copied().take(*v as usize).collect() } else { p.seeds.clone() };
            for s in &seeds {
                let run = crate::pipeline::role::StudyRun { value: (!seeds_study).then_some(i), seed: *s };
                let dir = ctx.input_named(&run.to_string())?;
                if dir.join("unstable.json").exists() {
                    unstable = Some(read_json(&dir.join("unstable.json"))?);
                    continue;
                }
                let t = read_trajectory(dir)?;
                runs += 1;
                // a run counts from its stationary part, where the panels' test finds one
                let st = stationarity(&t, &stationarity_params);
                if !st.stationary {
                    continue;
                }
                stationary_runs += 1;
                let f0 = st.first_frame;
                let speed = t.speed();
                let speed = speed.slice(ndarray::s![f0.., ..]);
                let frames: Vec<wc::Frame> = (0..t.frames - f0)
                    .map(|f| wc::Frame {
                        x: frame(&t.x, f0 + f),
                        y: frame(&t.y, f0 + f),
                        speed: speed.row(f).to_slice().expect("standard layout"),
                    })
                    .collect();
                let ds = wc::divisors(t.l, 0.5 * dia, t.l as f64 / 4.0);
                let res: Vec<wc::WinCorr> =
                    ds.iter().map(|&d| wc::wincorr(&frames, t.l as f64, t.l as f64, d as f64)).collect();
                let dd: Vec<f64> = res.iter().map(|w| w.d / dia).collect();
                let r: Vec<f64> = res.iter().map(|w| w.r).collect();
                let mut put = |k: N, x: Option<f64>| {
                    if let Some(x) = x.filter(|x| x.is_finite()) {
                        got.entry(k).or_default().push(x);
                    }
                };
                put(N::RSmall, Some(r[nearest(&dd, p.d_small)]));
                put(N::RLarge, Some(r[nearest(&dd, p.d_large)]));
                put(N::CrossoverD, wc::crossover(&dd, &r));
                // the rows from f0 of a standard-layout array are one contiguous slice
                put(N::MeanSpeed, Some(stats::mean(speed.as_slice().expect("standard layout"))));
                let a0 = std::f64::consts::PI * p.radius * p.radius;
                put(
                    N::MeanAreaRatio,
                    t.area.as_ref().map(|a| {
                        let a = a.slice(ndarray::s![f0.., ..]);
                        a.iter().sum::<f64>() / (a0 * a.len() as f64)
                    }),
                );
                put(N::SegregationLength, segregation(&t, f0, &p));
                // S(q) reads the box-scale modes: only a run shown stationary in them
                if st.box_stationary {
                    box_stationary_runs += 1;
                    match sq_low_q(dir, st.box_t_start, &p) {
                        Ok(Some(w)) => put(N::SqLowQWavelength, Some(w)),
                        Ok(None) => sq_unresolved += 1,
                        Err(_) => sq_status = Some("no field snapshots".to_string()),
                    }
                }
            }
            let numbers = N::ALL
                .iter()
                .map(|&k| {
                    let x = got.get(&k).cloned().unwrap_or_default();
                    let ms = MeanSem {
                        mean: (!x.is_empty()).then(|| sig(stats::mean(&x), 6)),
                        sem: (x.len() > 1).then(|| sig(stats::sem(&x), 4)),
                        n: x.len(),
                    };
                    (k, ms)
                })
                .collect();
            // a seeds study's setting pays for its seeds, any other one per run (as planned)
            let cost = p.cell_node_updates[i];
            rows.push(StudyRow {
                value: *v,
                cell_node_updates: cost,
                stable: unstable.is_none(),
                unstable,
                numbers,
                runs,
                stationary_runs,
                box_stationary_runs,
                sq_unresolved_seeds: sq_unresolved,
                sq_status,
                error: BTreeMap::new(),
            });
        }
        let r0 = p.values.iter().position(|v| *v == p.reference).filter(|&i| rows[i].stable);
        if let Some(r0) = r0 {
            let refv = rows[r0].numbers.clone();
            for row in rows.iter_mut().filter(|r| r.stable) {
                for k in N::ALL {
                    let (a, b) = (&row.numbers[&k], &refv[&k]);
                    let (Some(ma), Some(mb)) = (a.mean, b.mean) else { continue };
                    let (ea, eb) = (a.sem.unwrap_or(0.0), b.sem.unwrap_or(0.0));
                    // a seeds study's settings share seeds with the reference: compare against
                    // the setting's own SEM only
                    let unc = if seeds_study { ea } else { (ea * ea + eb * eb).sqrt() };
                    let diff = ma - mb;
                    let z = (unc > 0.0).then(|| sig(diff / unc, 4));
                    row.error.insert(k, StudyError { diff: sig(diff, 4), uncertainty: sig(unc, 4), z });
                }
            }
        }
        let fold = |stable: bool, f: fn(f64, f64) -> f64| {
            rows.iter().filter(|r| r.stable == stable).map(|r| r.value).reduce(f)
        };
        let summary = StudySummary {
            panel: format!("study-{}", p.study),
            param: p.param.clone(),
            seeds: p.seeds.clone(),
            d_small: p.d_small,
            d_large: p.d_large,
            reference: p.reference,
            chosen: p.chosen,
            setup: p.setup.clone(),
            largest_stable: fold(true, f64::max),
            smallest_unstable: fold(false, f64::min),
            note: if r0.is_none() {
                "the reference setting went unstable: no differences".into()
            } else {
                "z = (setting - reference) / seed-to-seed uncertainty; cost = planned cell-node updates".into()
            },
            rows,
        };
        write_json(&ctx.out_file("panel.json"), &serde_json::to_value(&summary)?)
    }
}
