//! The drift of a scenario's observables after the start (`drift` panels): every run's stationarity
//! test, and each observable's stationary mean per start with whether the starts agree.

use super::{PerRun, SimulationKind, Summarising};
use crate::summary::{NoKeys, PanelBody};
use anyhow::Result;

pub(super) struct Drift;

impl SimulationKind for Drift {
    fn per_run(&self) -> Option<PerRun> {
        Some(PerRun::Stationary)
    }
    fn replicated(&self) -> bool {
        false
    }
    fn summarise(&self, cx: &Summarising, flags: &mut Vec<String>) -> Result<PanelBody> {
        let Summarising { ctx, p, .. } = *cx;
        Ok({
            use crate::summary::{DriftConvergence, DriftCurves, DriftRun, StartEstimate};
            let mut runs = Vec::new();
            // per run, its replicate record: what a claim reads of its stationarity
            let mut records = Vec::new();
            // each replicate input is a run's stationarity entry
            for (typed, dir) in super::replicates(ctx) {
                let role = typed.to_string();
                let st = crate::stages::stationarity::read_stationary(dir)?;
                records.push(crate::stages::replicates::record(&role, &st));
                let alt = typed.replicate().alt;
                let start = if alt { p.starts.get(1) } else { p.starts.first() };
                if !st.stationary {
                    flags.push(format!("{role}: not stationary ({})", st.reasons.join("; ")));
                }
                runs.push(DriftRun {
                    role: role.clone(),
                    start: start.cloned(),
                    t_start: st.t_start,
                    t_end: st.t_end,
                    stationary: st.stationary,
                    reasons: st.reasons,
                    warnings: st.warnings,
                    observables: st.observables,
                    blocks: st.blocks,
                    d_small: st.d_small,
                    d_large: st.d_large,
                });
            }
            // convergence: each observable's stationary mean per start (95 % interval over the
            // runs shown stationary in it and in speed and area, the runs a claim on it reads);
            // the two starts agree, or the value is only bracketed
            let shown = |i: usize, name: &str| records[i].stationary_for(&["mean_speed", "mean_area_ratio", name]);
            let mut convergence = Vec::new();
            let names: Vec<String> =
                runs.first().map(|r| r.observables.iter().map(|o| o.name.clone()).collect()).unwrap_or_default();
            for name in names {
                let per: Vec<StartEstimate> = p
                    .starts
                    .iter()
                    .map(|start| {
                        let vals: Vec<Option<f64>> = runs
                            .iter()
                            .enumerate()
                            .filter(|(_, r)| r.start.as_ref() == Some(start))
                            .map(|(i, r)| {
                                let mean = r.observables.iter().find(|o| o.name == name).and_then(|o| o.mean);
                                mean.filter(|_| shown(i, &name))
                            })
                            .collect();
                        StartEstimate { start: start.clone(), estimate: crate::analysis::verdict::Estimate::of(&vals) }
                    })
                    .collect();
                let starts_agree = if per.len() == 2 {
                    crate::analysis::verdict::consistent(&per[0].estimate, &per[1].estimate)
                } else {
                    None
                };
                if starts_agree == Some(false) {
                    flags.push(format!("{name}: the starts disagree (only bracketed)"));
                }
                convergence.push(DriftConvergence { observable: name, starts_agree, per_start: per });
            }
            PanelBody::Drift { key_numbers: NoKeys {}, curves: DriftCurves { runs, convergence } }
        })
    }
}
