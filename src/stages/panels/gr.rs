//! g(r) of high- and low-pressure cells (`gr` panels): each start's g_hh, g_ll and g_cross over its
//! runs shown stationary, and the segregation length and g_cross maximum as the claims read them.

use super::{by_start, declared, no_run_stationary, start_analyses, PerRun, Pick, SimulationKind, Summarising};
use crate::claims::replicates::ReplicateSet;
use crate::config::Statistic;
use crate::stages::analyses::GrSummary;
use crate::stages::panel::PanelParams;
use crate::stages::read_json;
use crate::summary::{GrCurves, GrKeys, KeyNumber, PanelBody, RunCurve};
use anyhow::Result;

pub(super) struct Gr;

impl SimulationKind for Gr {
    fn per_run(&self) -> Option<PerRun> {
        Some(PerRun::Gr)
    }
    fn read_start(&self, set: &mut ReplicateSet, pick: Pick, p: &PanelParams) -> Result<()> {
        for (_, d) in pick(false, None) {
            let g: GrSummary = read_json(&d.join("summary.json"))?;
            set.r_max = g.r_center.last().copied();
            set.segregation.push(g.segregation_length_interp);
            set.segregation_halves.push(g.segregation_halves);
            set.gr_r = g.r_center.clone();
            set.g_hl.push(g.g_hl.clone());
            set.g_all.push(g.g_all.clone());
            set.spacing_area.push(g.spacing_area);
            set.r_excl = Some(p.r_excl);
        }
        Ok(())
    }
    fn summarise(&self, cx: &Summarising, flags: &mut Vec<String>) -> Result<PanelBody> {
        let Summarising { ctx, p, sets, pooled } = *cx;
        let kn = |stat: Statistic, unit: &str, note: &str| cx.key(stat, unit, note);
        Ok({
            let need =
                crate::claims::needs(&Statistic::Segregation { panel: p.panel.clone(), unit: Default::default() });
            let mut per_run: Vec<(RunCurve, GrSummary)> = Vec::new();
            for (k, set) in sets.iter().enumerate() {
                for ((_, d), run) in start_analyses(ctx, k).iter().zip(&set.runs) {
                    let g: GrSummary = read_json(&d.join("summary.json"))?;
                    let rc = RunCurve {
                        start: set.start.clone(),
                        role: run.role.clone(),
                        stationary: run.stationary_for(&need),
                        y: g.g_hl.clone(),
                    };
                    per_run.push((rc, g));
                }
            }
            let first = &per_run.first().ok_or_else(|| anyhow::anyhow!("`{}` has no runs", p.panel))?.1;
            let r = first.r_center.clone();
            let curve = |f: &dyn Fn(&GrSummary) -> Vec<f64>| {
                by_start(per_run.iter().map(|(rc, g)| RunCurve { y: f(g), ..rc.clone() }).collect(), &p.starts, pooled)
            };
            let (_, hh, hh_e) = curve(&|g| g.g_hh.clone());
            let (_, ll, ll_e) = curve(&|g| g.g_ll.clone());
            let (_, all, _) = curve(&|g| g.g_all.clone());
            let (cross, hl, hl_e) = curve(&|g| g.g_hl.clone());
            if per_run.iter().any(|(_, g)| g.too_few_cells) {
                flags.push("too_few_cells: a frame had fewer high or low cells than analysis.gr.min_cells".into());
            }
            no_run_stationary(&cross, flags);
            let seg = kn(
                Statistic::Segregation { panel: p.panel.clone(), unit: Default::default() },
                "cell diameters",
                "first upward crossing of g_cross through 1 beyond r_excl (interpolated), per run",
            );
            let gmax = match declared(
                &p,
                &|s| matches!(s, Statistic::GCrossMax { unit, .. } if *unit == Default::default()),
            ) {
                Some(stat) => kn(
                    stat,
                    "cell diameters",
                    "position of the maximum of g_cross beyond r_excl (fitted parabola), per run",
                ),
                None => {
                    KeyNumber::single(None, "cell diameters", "no claim on this panel declares the g_cross maximum")
                }
            };
            PanelBody::Gr {
                key_numbers: GrKeys { segregation_length: seg, g_cross_max_r: gmax },
                curves: GrCurves {
                    r,
                    g_all: all,
                    g_hh: hh,
                    g_hh_sem: hh_e,
                    g_ll: ll,
                    g_ll_sem: ll_e,
                    g_hl: hl,
                    g_hl_sem: hl_e,
                    by_start: Some(cross),
                },
            }
        })
    }
}
