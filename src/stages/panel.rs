//! Panel stages: `panel` combines the per-seed analyses of one figure panel into its numeric
//! summary (each start's mean curve over its runs shown stationary, key numbers, flags), and `render`
//! draws it (PNG + SVG) beside a copy of the summary.
//!
//! Key numbers of a replicated curve are the verdicts' estimates (`claims::estimate_of`): each
//! run's own value, a 95 % interval over the runs shown stationary, stratified over the starts.

use super::analyses::{GrSummary, SqSummary, WincorrSummary};
use super::panel_file::{ColourLimits, PanelFile};
use super::{read_json, sig, write_json};
use crate::analysis::sq as sqm;
use crate::config::PanelKind;
use crate::pipeline::role::{Replicate, Role};
use crate::pipeline::{RunCtx, Stage};
use anyhow::{bail, Result};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PanelParams {
    pub panel: String,
    pub kind: PanelKind,
    pub caption: String,
    pub preset: String,
    /// Where the data came from (scenario, sizes, seeds, numerics).
    pub source: crate::summary::Source,
    pub r_excl: f64,
    /// Placements of the replicate sets (primary first; `alt/` roles hold the second).
    pub starts: Vec<String>,
    /// Claims decided by this panel alone (paper.toml `[claims]`): their verdicts go into the
    /// panel's JSON.
    pub claims: std::collections::BTreeMap<String, crate::config::Claim>,
}

pub use super::replicates::{run_info, ReplicateSet, RunInfo, SqReplicates, BOX_SCALE};

/// The replicate inputs of a panel stage with their typed roles, in the order of the roles'
/// text (the order of every per-replicate array).
fn replicates<'a>(ctx: &'a RunCtx) -> Vec<(Role, &'a std::path::Path)> {
    ctx.inputs.iter().filter_map(|(k, v)| Role::parse(k).map(|r| (r, v.as_path()))).collect()
}

/// The replicate sets of a simulation panel, one per start (the second start's roles are
/// `alt/`).
fn replicate_sets(ctx: &RunCtx, p: &PanelParams) -> Result<Vec<ReplicateSet>> {
    let reps = replicates(ctx);
    let mut sets = Vec::new();
    for (k, start) in p.starts.iter().enumerate() {
        let alt = k > 0;
        let mut set = ReplicateSet { start: start.clone(), ..Default::default() };
        // this start's analyses / stationary parts, optionally of one box
        let pick = |stationary: bool, size: Option<usize>| -> Vec<(Role, std::path::PathBuf)> {
            reps.iter()
                .filter(|(r, _)| {
                    let x = r.replicate();
                    x.alt == alt && matches!(r, Role::Stationary(_)) == stationary && (size.is_none() || x.size == size)
                })
                .map(|(r, d)| (*r, d.to_path_buf()))
                .collect()
        };
        // runs behind the replicates (sq: per box, below)
        if p.kind != PanelKind::Sq {
            for (role, d) in pick(true, None) {
                set.runs.push(run_info(&role.to_string(), &d)?);
            }
        }
        match p.kind {
            PanelKind::Wincorr => {
                for (_, d) in pick(false, None) {
                    let w: WincorrSummary = read_json(&d.join("summary.json"))?;
                    set.d = w.d.clone();
                    set.trusted = w.too_few_windows.iter().map(|x| !x).collect();
                    set.r.push(w.r.clone());
                    set.r_halves.push(w.r_halves.clone());
                    set.crossover.push(w.crossover_d);
                }
            }
            PanelKind::Gr => {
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
            }
            PanelKind::Sq => {
                let mut sizes: Vec<usize> = pick(false, None).iter().filter_map(|(r, _)| r.replicate().size).collect();
                sizes.sort();
                sizes.dedup();
                for &l in &sizes {
                    let reps: Vec<SqSummary> = pick(false, Some(l))
                        .iter()
                        .map(|(_, d)| read_json(&d.join("summary.json")))
                        .collect::<Result<_>>()?;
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
            }
            _ => {}
        }
        sets.push(set);
    }
    Ok(sets)
}

use crate::config::Statistic;
pub use crate::summary::KeyNumber;
use crate::summary::{
    ByStart, GrCurves, GrKeys, PressureMapCurves, RunCurve, SqCurves, SqKeys, SqSize, StartCurve, WincorrCurves,
    WincorrKeys,
};

/// The analyses of start `k`'s replicates (`alt/` roles: the second start), in role order.
fn start_analyses<'a>(ctx: &'a RunCtx, k: usize) -> Vec<(Replicate, &'a std::path::Path)> {
    replicates(ctx)
        .into_iter()
        .filter_map(|(r, d)| match r {
            Role::Analysis(x) if x.alt == (k > 0) => Some((x, d)),
            _ => None,
        })
        .collect()
}

/// Point-wise estimates of replicated curves: each start's mean and 95 % CI over its runs
/// shown stationary, and the stratified mean over the starts that have such runs with its SEM
/// (NaN where none has).
fn by_start(runs: Vec<RunCurve>, starts: &[String], pooled: bool) -> (ByStart, Vec<f64>, Vec<f64>) {
    use crate::analysis::verdict::Estimate;
    let n = runs.first().map(|r| r.y.len()).unwrap_or(0);
    let nan = |x: Option<f64>| x.unwrap_or(f64::NAN);
    let mut curves = Vec::new();
    let mut per: Vec<Vec<Estimate>> = Vec::new();
    for st in starts {
        let mine: Vec<&RunCurve> = runs.iter().filter(|r| &r.start == st).collect();
        let used: Vec<&RunCurve> = mine.iter().filter(|r| r.stationary).copied().collect();
        let est: Vec<Estimate> =
            (0..n).map(|i| Estimate::of(&used.iter().map(|r| r.y.get(i).copied()).collect::<Vec<_>>())).collect();
        curves.push(StartCurve {
            start: st.clone(),
            runs: mine.len(),
            used: used.len(),
            y: est.iter().map(|e| nan(e.mean)).collect(),
            ci95: est.iter().map(|e| nan(e.half_width)).collect(),
        });
        if !used.is_empty() {
            per.push(est);
        }
    }
    let strat: Vec<Estimate> =
        (0..n).map(|i| Estimate::stratified(&per.iter().map(|e| e[i].clone()).collect::<Vec<_>>())).collect();
    let (m, e, ci) = if per.is_empty() {
        (vec![f64::NAN; n], vec![f64::NAN; n], vec![f64::NAN; n])
    } else {
        (
            strat.iter().map(|e| nan(e.mean)).collect(),
            strat.iter().map(|e| nan(e.sem)).collect(),
            strat.iter().map(|e| nan(e.half_width)).collect(),
        )
    };
    (ByStart { starts: curves, runs, pooled: pooled && per.len() > 1, ci95: ci }, m, e)
}

/// Flags a replicated curve none of whose runs is shown stationary.
fn no_run_stationary(by: &ByStart, flags: &mut Vec<String>) {
    if by.starts.iter().all(|s| s.used == 0) {
        flags.push("no run stationary: decides nothing (the runs are drawn grey)".into());
    }
}

/// A statistic of this panel as a key number: the verdicts' estimate (stratified over the starts,
/// 95 % CI over the runs shown stationary).
fn keyed(
    stat: Statistic,
    view: &dyn Fn(&str) -> Option<crate::stages::claims::PanelView>,
    unit: &str,
    note: &str,
) -> KeyNumber {
    match crate::stages::claims::estimate_of(&stat, view) {
        Ok(e) => {
            let notes = if e.notes.is_empty() { String::new() } else { format!("; {}", e.notes.join("; ")) };
            KeyNumber {
                value: e.estimate.mean,
                err: e.estimate.half_width,
                interval: "95 % CI over runs".into(),
                n: Some(e.estimate.n),
                runs: Some(e.per_run.len()),
                at: e.at,
                unit: unit.into(),
                per_replicate: e.per_run,
                per_start: e.per_start,
                note: format!("{note}, over the runs shown stationary, stratified over the starts{notes}"),
            }
        }
        Err(er) => KeyNumber::single(None, unit, &format!("{note}: {er}")),
    }
}

/// The first statistic of this panel's own claims (their statistics, alternatives and
/// revisions) that `pick` accepts: a key number reads a quantity as the claims define it.
fn declared(p: &PanelParams, pick: &dyn Fn(&Statistic) -> bool) -> Option<Statistic> {
    p.claims.values().find_map(|c| {
        std::iter::once(&c.statistic)
            .chain(c.alternatives.iter().map(|a| &a.statistic))
            .chain(c.revisions.iter().map(|r| &r.statistic))
            .find(|s| pick(s))
            .cloned()
    })
}

pub struct PanelSummary;

impl Stage for PanelSummary {
    fn id(&self) -> &'static str {
        crate::stages::StageId::Panel.as_str()
    }
    fn version(&self) -> u32 {
        // 2: key numbers carry their bootstrap interval; 3: replicate sets per start, verdicts;
        // 4: drift panels report the starts' convergence; 5: runs carry their stationary means;
        // 6: S(q) replicates carry their runs' stationarity; 7: typed summaries (crate::summary):
        // a key number without a bootstrap interval omits it instead of writing null; 8: g(r)
        // replicate sets carry each run's g_cross, g_all and cell spacing; declared claims;
        // 9: Bonferroni on both verdicts of negative_only_beyond, the band's signs as found;
        // 10: curves per start and run (rejected runs marked), key numbers the verdicts'
        // estimates (95 % CI over the runs shown stationary); 11: a crossover band's verdict
        // row names the window its estimate is at
        11
    }
    fn describe(&self) -> &'static str {
        "a panel's numeric summary: replicate mean +- SEM, key numbers, flags"
    }
    fn run(&self, ctx: &RunCtx) -> Result<()> {
        let p: PanelParams = ctx.params()?;
        let mut flags: Vec<String> = Vec::new();
        let sets = if matches!(p.kind, PanelKind::PressureMap | PanelKind::Drift) {
            Vec::new()
        } else {
            replicate_sets(ctx, &p)?
        };
        let mut verdicts = crate::stages::claims::evaluate_all(&p.claims, &|name: &str| {
            (name == p.panel).then(|| crate::stages::claims::PanelView::of_sets(sets.clone()))
        });
        // Holm's correction runs over the whole family of claims (`check`), not one panel's
        for v in &mut verdicts {
            v.holm = None;
        }
        let view = |name: &str| (name == p.panel).then(|| crate::stages::claims::PanelView::of_sets(sets.clone()));
        // the starts are pooled on the figure where the panel's own claims pool them
        let pooled = verdicts.iter().any(|v| v.starts_agree == Some(true));
        let kn = |stat: Statistic, unit: &str, note: &str| keyed(stat, &view, unit, note);
        use crate::summary::{NoKeys, PanelBody};
        let body = match p.kind {
            PanelKind::Gr => {
                let need = crate::stages::claims::needs(&Statistic::Segregation {
                    panel: p.panel.clone(),
                    unit: Default::default(),
                });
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
                    by_start(
                        per_run.iter().map(|(rc, g)| RunCurve { y: f(g), ..rc.clone() }).collect(),
                        &p.starts,
                        pooled,
                    )
                };
                let (_, hh, hh_e) = curve(&|g| g.g_hh.clone());
                let (_, ll, ll_e) = curve(&|g| g.g_ll.clone());
                let (_, all, _) = curve(&|g| g.g_all.clone());
                let (cross, hl, hl_e) = curve(&|g| g.g_hl.clone());
                if per_run.iter().any(|(_, g)| g.too_few_cells) {
                    flags.push("too_few_cells: a frame had fewer high or low cells than analysis.gr.min_cells".into());
                }
                no_run_stationary(&cross, &mut flags);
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
            }
            PanelKind::Wincorr => {
                let need = crate::stages::claims::needs(&Statistic::RAll { panel: p.panel.clone() });
                let first = sets.first().ok_or_else(|| anyhow::anyhow!("`{}` has no runs", p.panel))?;
                let d = first.d.clone();
                let ok = first.trusted.clone();
                let mut runs = Vec::new();
                for set in &sets {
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
                no_run_stationary(&by, &mut flags);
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
            }
            PanelKind::Sq => {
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
                    let mut rad =
                        sqm::RadialS { l, s: vec![f64::NAN], n_modes: vec![0], parseval_sum: 0.0, variance: 0.0 };
                    rad.s.extend(&m);
                    rad.n_modes.extend(&first.n_modes);
                    let diameter = first.diameter;
                    let (low, high, low_bin) =
                        sqm::peaks(&rad, first.split_diameters * diameter, first.unresolved_bins);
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
                PanelBody::Sq {
                    key_numbers: SqKeys { low_q_wavelength: Some(low) },
                    curves: SqCurves { sizes: per_size },
                }
            }
            PanelKind::PressureMap => {
                let dir = ctx.input("traj")?;
                let t = super::simulate::read_field_times(dir)?;
                let fields = super::analyses::painted_fields(dir, crate::config::PressureField::Osm, &t)?;
                let l = fields.dim().1;
                let last = fields.outer_iter().last().ok_or_else(|| anyhow::anyhow!("no field snapshot"))?;
                let (lo, hi) = last.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, &v| (a.0.min(v), a.1.max(v)));
                PanelBody::PressureMap {
                    key_numbers: NoKeys {},
                    curves: PressureMapCurves {
                        box_size: l,
                        time: t.last().copied(),
                        p_min: sig(lo, 6),
                        p_max: sig(hi, 6),
                        field: "P_osm".into(),
                    },
                }
            }
            PanelKind::Drift => {
                use crate::summary::{DriftConvergence, DriftCurves, DriftRun, StartEstimate};
                let mut runs = Vec::new();
                for (role, dir) in ctx.inputs.iter() {
                    let st = super::stationarity::read_stationary(dir)?;
                    let alt = Role::parse(role).is_some_and(|r| r.replicate().alt);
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
                // convergence: each observable's stationary mean per start (95 % interval over
                // seeds); the two starts agree, or the value is only bracketed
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
                                .filter(|r| r.start.as_ref() == Some(start))
                                .map(|r| r.observables.iter().find(|o| o.name == name).and_then(|o| o.mean))
                                .collect();
                            StartEstimate {
                                start: start.clone(),
                                estimate: crate::analysis::verdict::Estimate::of(&vals),
                            }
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
            }
            k => bail!("panel kind {k:?} has no simulation summary"),
        };
        PanelFile {
            panel: p.panel,
            preset: p.preset,
            caption: p.caption,
            source: p.source,
            body,
            flags,
            replicates: Some(sets),
            verdicts: Some(verdicts),
            colour_limits: None,
        }
        .write(&ctx.out_file("panel.json"))
    }
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RenderParams {
    pub panel: String,
    pub kind: PanelKind,
    /// The paper's values of the claims on this panel (absent: an unchecked panel, whose key
    /// then holds no `paper` entry).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub paper: Vec<crate::summary::PaperBand>,
    /// The panel drawn in grey behind this one (input `compare/summary`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub compare: Option<String>,
    /// The symbols of the claims decided by this panel alone (claim -> `r(1 D)`): their
    /// verdicts, from the summary, are printed on the figure.
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub symbols: std::collections::BTreeMap<String, String>,
}

pub struct Render;

/// The verdicts of the panel's own claims, as the figure prints them (`r(1 D) > 0: reproduced`),
/// in claim order.
fn verdict_marks(p: &RenderParams, s: &PanelFile) -> Vec<crate::summary::VerdictMark> {
    let rows = s.verdicts.as_deref().unwrap_or_default();
    p.symbols
        .iter()
        .filter_map(|(claim, symbol)| {
            let row = rows.iter().find(|r| r.claim == *claim)?;
            // the paper's value as a relation: `d* = 3.5 ± 1.5`, `r(1 D) > 0`; then ours, the
            // estimate the verdict used
            let paper = row.paper.as_str();
            let eq = if paper.starts_with(|ch: char| ch.is_ascii_digit()) { "= " } else { "" };
            let ours = match row.estimate.as_ref().map(|e| (e.mean, e.half_width, e.n)) {
                Some((Some(m), Some(h), n)) => format!("; ours {} (95 % CI, n {n})", pm_text(m, h)),
                Some((Some(m), None, n)) => format!("; ours {} (n {n})", sig_text(m)),
                // no run usable: the panel's note says so once
                _ if row.runs_used == 0 => String::new(),
                _ => format!("; n {} of {}", row.runs_used, row.runs),
            };
            // the starts' disagreement stays with the estimate it qualifies (one header entry)
            let apart = match (row.starts_agree, ours.is_empty()) {
                (Some(false), false) => ", starts apart",
                (Some(false), true) => "; starts apart",
                _ => "",
            };
            Some(crate::summary::VerdictMark {
                claim: claim.clone(),
                label: format!("{symbol} {eq}{paper}{ours}{apart}").trim_start().to_string(),
                verdict: row.verdict,
            })
        })
        .collect()
}

/// A number with two significant digits, as a verdict mark prints it (the tables and the JSON
/// carry more).
fn sig_text(x: f64) -> String {
    let digits = decimals_for(x);
    format!("{x:.digits$}")
}
/// The decimals that give `x` two significant digits.
fn decimals_for(x: f64) -> usize {
    if x == 0.0 || !x.is_finite() {
        0
    } else {
        (1 - x.abs().log10().floor() as i32).max(0) as usize
    }
}
/// `m ± h` with the half-width at two significant digits and the mean to the same decimal.
fn pm_text(m: f64, h: f64) -> String {
    let digits = decimals_for(h);
    format!("{m:.digits$} ± {h:.digits$}")
}

/// [`panel_data`] with the panel it is compared with (its summary in `compare`) attached.
fn panel_data_compared(
    p: &RenderParams,
    s: &PanelFile,
    traj: Option<&std::path::Path>,
    compare: Option<&std::path::Path>,
) -> Result<crate::summary::PanelData> {
    let mut d = panel_data(p, s, traj)?;
    if let (Some(name), Some(dir)) = (&p.compare, compare) {
        let cs = PanelFile::read(&dir.join("panel.json"))?;
        let cp = RenderParams {
            panel: name.clone(),
            kind: p.kind,
            paper: vec![],
            compare: None,
            symbols: Default::default(),
        };
        d.compare = Some(Box::new(panel_data(&cp, &cs, None)?));
    }
    Ok(d)
}

/// The typed figure data of a paper panel: its summary's curves and key numbers, and for a
/// pressure map the last snapshot of its run (read here, so the renderer reads no files).
fn panel_data(p: &RenderParams, s: &PanelFile, traj: Option<&std::path::Path>) -> Result<crate::summary::PanelData> {
    use crate::summary::{Figure, MapField, PanelBody as B, PanelData};
    let figure = match &s.body {
        B::Gr { curves, key_numbers } | B::ExpGr { curves, key_numbers } => Figure::Gr {
            curves: curves.clone(),
            keys: key_numbers.clone(),
            too_few_cells: s.flags.iter().any(|f| f.starts_with("too_few_cells")),
        },
        B::Wincorr { curves, key_numbers } | B::ExpWincorr { curves, key_numbers } => {
            Figure::Wincorr { curves: curves.clone(), keys: key_numbers.clone() }
        }
        B::Sq { curves, key_numbers } => Figure::Sq { curves: curves.clone(), keys: key_numbers.clone() },
        B::GlobalDensitySpeed { curves, .. } => Figure::GlobalDensitySpeed { curves: curves.clone() },
        B::CoarseMaps { curves, .. } => Figure::CoarseMaps { curves: curves.clone() },
        B::BismPressureMap { curves, .. } => Figure::StressMap { curves: curves.clone() },
        B::PressureMap { .. } => {
            let dir = traj.ok_or_else(|| anyhow::anyhow!("panel `{}`: a pressure map needs its run", p.panel))?;
            let t = super::simulate::read_field_times(dir)?;
            let fields = super::analyses::painted_fields(dir, crate::config::PressureField::Osm, &t)?;
            let (_, owners) = super::simulate::read_fields(dir, "owner")?;
            let run: super::simulate::RunSummary = read_json(&dir.join("run.json"))?;
            let last =
                |a: &ndarray::Array3<f64>| a.outer_iter().last().map(|f| f.iter().copied().collect::<Vec<f64>>());
            Figure::PressureMap {
                map: MapField {
                    values: last(&fields).unwrap_or_default(),
                    owner: last(&owners),
                    n: fields.dim().1,
                    diameter: 2.0 * run.spec.model.radius,
                },
            }
        }
        B::Drift { .. } => bail!("panel `{}`: a drift panel is drawn by its own figure", p.panel),
    };
    Ok(PanelData {
        panel: p.panel.clone(),
        preset: s.preset.clone(),
        source: s.source.clone(),
        flags: s.flags.clone(),
        paper: p.paper.clone(),
        verdicts: verdict_marks(p, s),
        figure,
        compare: None,
    })
}

impl Stage for Render {
    fn id(&self) -> &'static str {
        crate::stages::StageId::Render.as_str()
    }
    fn version(&self) -> u32 {
        // 84: legends inside the axes opaque, a grown plot keeps its legend below;
        // 83: a line plot grows past 760 px to keep 360 px of data under a tall header, a log
        // axis spanning under about two decades ticks at 1-2-5;
        // 82: a start with one run says it has no interval; 76-81: header and legend rows packed by the font's glyph advances; a legend taller than LEGEND_INSIDE of the plot goes below the axes (dashed and
        // bracket keys as drawn), error bars beyond BAR_REACH spans of the points are cut (no
        // cap) and counted, a claim's mark starts a header row, marks print half-widths to two significant digits,
        // S(q) titles name their source;
        // 75: unnamed curves have no legend row, one note where no box has a stationary run; 74: tables written by the parquet crate (snappy); 73: legend room from its height in pixels against the plot's, S(q) boxes with no stationary run share one legend entry, the study's worst-|z| panel draws partial settings hollow, colour limits name their scale as an enum; 72: study cost axes tick at 1, 2, 5 within two decades; 69-71: legend room grows with its entries, S(q) legends lower left, "none stationary" in legends; 67-68: study panels put the reference value under their title, the swept key reads "swept"; 65-66: one note for the boxes with no stationary run; 62-64: heat maps as one raster in SVG and PDF, cell outlines as opaque polylines; 61: PDFs with the regular face first (deterministic); 60: S(q) with a wavelength axis on top; 59: caption wording; 58: bold faces from the bundled DejaVu Sans Bold; 57: drift figures at 17.8 cm, names typeset, the agreement rule stated; 49-56: both starts, rejected runs grey, our interval as a bracket, paper labels in the
        // legend, units D = 2R; 48: internal tidying, same bytes (a rerun that checks it); 47: x ranges hold the horizontal error bars; 46: drift figures from typed data (same
        // bytes); 45: verdicts as marks (the key in the caption); 44: paper labels lower, clear
        // of a top legend; 43: notes in the header under the title (off the data), headroom
        // for a top legend, compared curves dashed, legend text padded, verdicts marked ✓ ? ✗;
        // 41-42: mark labels clear of the note, verdicts right of the y label; 39-40: the
        // verdicts of the panel's own claims under its title
        // 38: the SVG drawn into memory, then written (same bytes)
        // 37: SVG text names the bundled font (DejaVu Sans); excluded points greyed and out of
        // the axis range; each seed's r(d) behind the mean; a compared panel in grey
        // 35: study panels h and i draw their letter first (SVG element order only)
        // 24: heat maps in viridis / cool-warm about 0, colour bar as tall as the map with its
        // clipping marked, scale bar, limits in the JSON; drift tick decimals; overlap fixes
        // 22-23: study figures redrawn (one panel per key number, z against the setting), every
        // panel's curves also as <panel>.parquet
        // 3: axis ranges from values without error bars, experimental titles, mark labels
        // clear of the legend, flagged points off the line; 4: capless bars on dense curves; 5: tick labels; 6: study plot on log axes; 7: study note; 8: heat maps label x and y separately; 9: heat maps keep the aspect ratio; 10: study plots relative errors of all key numbers with error bars; 11: y range includes points whose bar reaches zero, short study note; 12: shorter study note; 13: linear cost axis inside one decade; 14: drift figures, zero ticks; 15: exp r(d) axis names the statistic; 16: titles name the pressure; 17: drift panels keep their last tick; 18: paper bands, 7 pt text, stacked mark labels; 19: heat maps tick 5 times, shortest labels; 20: paper labels inside, titles name the condition; 21: colour-bar label 7 pt
        84
    }
    fn describe(&self) -> &'static str {
        "draw a panel (PNG + SVG) beside its numeric summary JSON"
    }
    fn run(&self, ctx: &RunCtx) -> Result<()> {
        let p: RenderParams = ctx.params()?;
        let summary_dir = ctx.input("summary")?;
        let table = ctx.out_file(&format!("{}.parquet", p.panel));
        let out = ctx.out_file(&format!("{}.json", p.panel));
        if p.kind == PanelKind::Study {
            // a study's summary is its own type (settings against key numbers)
            let s: crate::summary::StudySummary = read_json(&summary_dir.join("panel.json"))?;
            crate::figures::study::study_figure(&s, ctx.out, &p.panel)?;
            crate::tables::of_study(&s).write_parquet(&table)?;
            return write_json(&out, &serde_json::to_value(&s)?);
        }
        let mut summary = PanelFile::read(&summary_dir.join("panel.json"))?;
        match &summary.body {
            crate::summary::PanelBody::Drift { curves, .. } => {
                let d = crate::summary::DriftData {
                    panel: p.panel.clone(),
                    description: summary.source.description().to_string(),
                    curves: curves.clone(),
                };
                crate::figures::drift::drift_figure(&d, ctx.out, &p.panel)?;
            }
            _ => {
                let input = |r: &str| ctx.inputs.get(r).map(|x| x.as_path());
                let d = panel_data_compared(&p, &summary, input("traj"), input("compare/summary"))?;
                let plot = crate::figures::plot_of(&d);
                crate::figures::render_plot(&plot, ctx.out, &d.panel)?;
                if let Some(t) = crate::tables::of_panel(&d) {
                    t.write_parquet(&table)?;
                }
                // a map's colour limits (and how much of the field they clip) beside its numbers
                if let crate::figures::Plot::Heat(h) = &plot {
                    let (lo, hi, below, above) = crate::figures::heat_limits(h);
                    summary.colour_limits = Some(ColourLimits {
                        low: sig(lo, 6),
                        high: sig(hi, 6),
                        clipped_below: sig(below, 4),
                        clipped_above: sig(above, 4),
                        scale: h.scale_kind,
                    });
                }
            }
        }
        summary.write(&out)
    }
}

/// One panel of a composite figure.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CompositeEntry {
    pub letter: String,
    pub render: RenderParams,
    pub caption: String,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CompositeParams {
    pub figure: String,
    pub preset: String,
    pub panels: Vec<CompositeEntry>,
}

/// A paper figure as one lettered composite of its panels (inputs `<letter>/summary`, and
/// `<letter>/traj` for a pressure map).
pub struct CompositeStage;

impl Stage for CompositeStage {
    fn id(&self) -> &'static str {
        crate::stages::StageId::Composite.as_str()
    }
    // The composite draws its panels with the render stage's code, so its version is its own
    // (x 1000) plus the render stage's: a change of either reruns it.
    fn version(&self) -> u32 {
        1000 + Render.version()
    }
    fn describe(&self) -> &'static str {
        "a paper figure: its panels lettered, at journal width (PNG, SVG, PDF)"
    }
    fn run(&self, ctx: &RunCtx) -> Result<()> {
        let p: CompositeParams = ctx.params()?;
        let mut panels = Vec::new();
        for e in &p.panels {
            let s = PanelFile::read(&ctx.input(&format!("{}/summary", e.letter))?.join("panel.json"))?;
            let input = |r: &str| ctx.inputs.get(&format!("{}/{r}", e.letter)).map(|x| x.as_path());
            panels.push(crate::figures::composite::Lettered {
                letter: e.letter.clone(),
                data: panel_data_compared(&e.render, &s, input("traj"), input("compare/summary"))?,
                caption: e.caption.clone(),
            });
        }
        let c = crate::figures::composite::Composite { figure: p.figure.clone(), preset: p.preset, panels };
        crate::figures::composite::render(&c, ctx.out, &p.figure)
    }
}
