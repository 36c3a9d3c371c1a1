//! The windowed density-speed correlation r(d) (`wincorr` panels): each start's mean over its runs
//! shown stationary, the crossover d* and r at the small and large windows as the claims read them.

use super::{by_start, no_run_stationary, start_analyses, PerRun, Pick, SimulationKind, Summarising};
use crate::claims::replicates::ReplicateSet;
use crate::config::Statistic;
use crate::stages::analyses::WincorrSummary;
use crate::stages::panel::PanelParams;
use crate::stages::read_json;
use crate::summary::{PanelBody, RunCurve, WincorrCurves, WincorrKeys};
use anyhow::Result;

pub(super) struct Wincorr;

impl SimulationKind for Wincorr {
    fn per_run(&self) -> Option<PerRun> {
        Some(PerRun::Wincorr)
    }
    fn read_start(&self, set: &mut ReplicateSet, pick: Pick, _p: &PanelParams) -> Result<()> {
        for (_, d) in pick(false, None) {
            let w: WincorrSummary = read_json(&d.join("summary.json"))?;
            set.d = w.d.clone();
            set.trusted = w.too_few_windows.iter().map(|x| !x).collect();
            set.r.push(w.r.clone());
            set.r_halves.push(w.r_halves.clone());
            set.crossover.push(w.crossover_d);
        }
        Ok(())
    }
    fn summarise(&self, cx: &Summarising, flags: &mut Vec<String>) -> Result<PanelBody> {
        let Summarising { ctx, p, sets, pooled } = *cx;
        let kn = |stat: Statistic, unit: &str, note: &str| cx.key(stat, unit, note);
        Ok({
            let need = crate::claims::needs(&Statistic::RAll { panel: p.panel.clone() });
            let first = sets.first().ok_or_else(|| anyhow::anyhow!("`{}` has no runs", p.panel))?;
            let d = first.d.clone();
            let ok = first.trusted.clone();
            let mut runs = Vec::new();
            for set in sets {
                for (r, run) in set.r.iter().zip(&set.runs) {
                    runs.push(RunCurve {
                        start: set.start.clone(),
                        role: run.role.clone(),
                        stationary: run.stationary_for(&need),
                        y: r.iter().map(|v| v.unwrap_or(f64::NAN)).collect(),
                    });
                }
            }
            let (by, m, e) = by_start(runs, &p.starts, pooled);
            if ok.iter().any(|o| !o) {
                flags.push("too_few_windows: window sizes with fewer than analysis.wincorr.min_windows windows per frame are drawn hollow and excluded from the crossover".into());
            }
            no_run_stationary(&by, flags);
            let n_windows = start_analyses(ctx, 0)
                .first()
                .map(|(_, dir)| read_json::<WincorrSummary>(&dir.join("summary.json")).map(|w| w.n_windows))
                .transpose()?
                .unwrap_or_default();
            let panel = p.panel.clone();
            PanelBody::Wincorr {
                key_numbers: WincorrKeys {
                    crossover_d: kn(
                        Statistic::Crossover { panel: panel.clone() },
                        "cell diameters",
                        "each run's sign change + -> - of r(d) (linear interpolation, trusted windows); runs without one in range have none",
                    ),
                    r_small: Some(kn(Statistic::RAt { panel: panel.clone(), d: 1.0 }, "Pearson r of percentile ranks", "r at the trusted window nearest 1 D, per run")),
                    r_large: Some(kn(Statistic::RLargest { panel }, "Pearson r of percentile ranks", "r at the largest trusted window, per run")),
                    r_1d: None,
                },
                curves: WincorrCurves { d, r: m, r_sem: e, enough_windows: ok, n_windows, by_start: Some(by) },
            }
        })
    }
}
