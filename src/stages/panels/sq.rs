//! The structure factor of pressure per box (`sq` panels): each start's S(q) over its runs shown
//! stationary in the box-scale modes, and the low-q peak as the claims read it.

use super::{by_start, declared, start_analyses, PerRun, Pick, SimulationKind, Summarising};
use crate::analysis::sq as sqm;
use crate::claims::replicates::ReplicateSet;
use crate::claims::replicates::{RunInfo, SqReplicates, BOX_SCALE};
use crate::config::Statistic;
use crate::stages::analyses::SqSummary;
use crate::stages::panel::PanelParams;
use crate::stages::read_json;
use crate::stages::replicates::run_info;
use crate::summary::{PanelBody, RunCurve, SqCurves, SqKeys, SqSize};
use anyhow::Result;

pub(super) struct Sq;

impl SimulationKind for Sq {
    fn per_run(&self) -> Option<PerRun> {
        Some(PerRun::Sq)
    }
    fn read_start(&self, set: &mut ReplicateSet, pick: Pick, _p: &PanelParams) -> Result<()> {
        // the runs behind the replicates are the largest box's (below)
        set.runs.clear();
        let mut sizes: Vec<usize> = pick(false, None).iter().filter_map(|(r, _)| r.replicate().size).collect();
        sizes.sort();
        sizes.dedup();
        for &l in &sizes {
            let reps: Vec<SqSummary> =
                pick(false, Some(l)).iter().map(|(_, d)| read_json(&d.join("summary.json"))).collect::<Result<_>>()?;
            let runs: Vec<RunInfo> =
                pick(true, Some(l)).iter().map(|(r, d)| run_info(&r.to_string(), d)).collect::<Result<_>>()?;
            let stationary = runs.iter().map(|r| r.stationary_for(BOX_SCALE)).collect();
            if Some(&l) == sizes.last() {
                set.runs = runs;
            }
            set.sq.push(SqReplicates {
                stationary,
                box_size: l,
                q: reps[0].q.clone(),
                s: reps.iter().map(|x| x.s.clone()).collect(),
                t_start: reps.iter().map(|x| x.t_start).collect(),
                snapshots: reps.iter().map(|x| x.snapshots).collect(),
                split_diameters: reps[0].split_diameters,
                unresolved_bins: reps[0].unresolved_bins,
            });
        }
        Ok(())
    }
    fn summarise(&self, cx: &Summarising, flags: &mut Vec<String>) -> Result<PanelBody> {
        let Summarising { ctx, p, sets, .. } = *cx;
        let kn = |stat: Statistic, unit: &str, note: &str| cx.key(stat, unit, note);
        Ok({
            // per box: the runs of each start, those shown stationary in the box-scale modes
            let mut per_size = Vec::new();
            let n_boxes = sets.first().map(|s| s.sq.len()).unwrap_or(0);
            for b in 0..n_boxes {
                let l = sets[0].sq[b].box_size;
                let mut runs = Vec::new();
                for (k, set) in sets.iter().enumerate() {
                    let reps: Vec<SqSummary> = start_analyses(ctx, k)
                        .iter()
                        .filter(|(r, _)| r.size == Some(l))
                        .map(|(_, d)| read_json(&d.join("summary.json")))
                        .collect::<Result<_>>()?;
                    let sq = &set.sq[b];
                    for (i, rep) in reps.iter().enumerate() {
                        runs.push((
                            RunCurve {
                                start: set.start.clone(),
                                role: format!("{}/seed{}", set.start, i + 1),
                                stationary: sq.stationary.get(i).copied().unwrap_or(false),
                                y: rep.s.clone(),
                            },
                            rep.clone(),
                        ));
                    }
                }
                let first = &runs.first().ok_or_else(|| anyhow::anyhow!("`{}`: no runs at L = {l}", p.panel))?.1;
                let (by, m, e) = by_start(runs.iter().map(|x| x.0.clone()).collect(), &p.starts, false);
                if by.starts.iter().all(|s| s.used == 0) {
                    flags.push(format!(
                        "L={l}: no run stationary: decides nothing (none shown stationary in the box-scale modes)"
                    ));
                }
                let mut rad = sqm::RadialS { l, s: vec![f64::NAN], n_modes: vec![0], parseval_sum: 0.0, variance: 0.0 };
                rad.s.extend(&m);
                rad.n_modes.extend(&first.n_modes);
                let diameter = first.diameter;
                let (low, high, low_bin) = sqm::peaks(&rad, first.split_diameters * diameter, first.unresolved_bins);
                per_size.push(SqSize {
                    box_size: l,
                    q: first.q.clone(),
                    s: m,
                    s_sem: e,
                    low_q_wavelength: low.map(|p| p.wavelength / diameter),
                    low_q_bin: low_bin,
                    high_q_wavelength: high.map(|p| p.wavelength / diameter),
                    parseval_rel_error: runs.iter().map(|x| x.1.parseval_rel_error).fold(0.0, f64::max),
                    by_start: Some(by),
                });
            }
            // the largest box's low-q peak as the panel's claims read it (their fit), else
            // the per-run maximum
            let stat = declared(&p, &|s| matches!(s, Statistic::SqPeakFit { .. }))
                .unwrap_or(Statistic::SqPeakWavelength { panel: p.panel.clone() });
            let low = kn(stat, "cell diameters", "low-q S(q) peak wavelength of the largest box, per run");
            PanelBody::Sq { key_numbers: SqKeys { low_q_wavelength: Some(low) }, curves: SqCurves { sizes: per_size } }
        })
    }
}
