//! Claims of the paper, decided from the replicate sets of the panels (paper.toml `[claims]`,
//! `episcale check`). A verdict uses only runs whose stationary part passed its drift test, and
//! only their stationary frames.
//!
//! Everything a verdict rests on is declared in the claim before its data are seen: the
//! statistic and its definition, the unit, the null, the tolerance with its reason, the level
//! and the margin within which two starts count as one state. Where a panel has two starts
//! (lattice and random), they are pooled (the stratified estimate: one stratum per start) only
//! when their difference is shown to lie inside that margin (an equivalence test); otherwise
//! the stationary value is only bracketed, and the claim is decided only if both starts reach
//! the same verdict on their own. A claim's alternatives (other defensible definitions or
//! units) are decided by the same rule: where they disagree, the claim is reported with both
//! and decides nothing. Revised statistics are evaluated and shown beside the current one.
//! Every decision carries its p-value, and the family of simulated claims is corrected by
//! Holm's method beside the per-claim verdicts.

use super::replicates::{ReplicateSet, RunInfo};
use crate::analysis::verdict::{self, Decision, Estimate, Verdict};
use crate::analysis::{rdf, sq};
use crate::config::{Claim, ClaimRule, FitCentre, LengthUnit, Statistic};
use anyhow::{anyhow, bail, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::f64::consts::PI;

/// What the verdicts read of a panel.
#[derive(Debug, Clone, Default)]
pub struct PanelView {
    pub sets: Vec<ReplicateSet>,
    /// The panel's key numbers by name (what an experimental claim's `quantity` names).
    pub key_numbers: BTreeMap<String, crate::summary::KeyNumber>,
}

impl PanelView {
    /// A simulation panel's view: its replicate sets, no key numbers.
    pub fn of_sets(sets: Vec<ReplicateSet>) -> PanelView {
        PanelView { sets, key_numbers: BTreeMap::new() }
    }
}

pub use crate::summary::StartEstimate;

/// A claim's verdict under another definition, unit or (for a revision) an earlier statistic.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct OtherReading {
    pub label: String,
    pub statistic: String,
    /// The paper's words it rests on (alternatives), or why it was replaced (revisions).
    pub note: String,
    pub verdict: Verdict,
    pub reason: String,
    pub estimate: Option<Estimate>,
    pub per_start: Vec<StartEstimate>,
}

/// A claim's verdict with everything it rests on.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct VerdictRow {
    pub claim: String,
    pub figure: String,
    pub text: String,
    pub statistic: String,
    /// The declared definition, unit, null, tolerance reason and level.
    #[serde(default)]
    pub definition: String,
    #[serde(default)]
    pub unit: String,
    #[serde(default)]
    pub null: String,
    #[serde(default)]
    pub tolerance_reason: Option<String>,
    #[serde(default)]
    pub level: f64,
    pub paper: String,
    pub verdict: Verdict,
    pub reason: String,
    pub to_resolve: Option<String>,
    /// The estimate the verdict used: the stratified one over starts shown to agree, else the
    /// stratified one for the record (the verdict then came from each start on its own).
    pub estimate: Option<Estimate>,
    pub per_start: Vec<StartEstimate>,
    /// Whether the two starts are shown to agree within the declared margin (None: one start,
    /// or no interval).
    pub starts_agree: Option<bool>,
    /// Means of the first and second half of the stationary frames (run-length convergence).
    pub halves: Option<[Option<f64>; 2]>,
    /// p-values of "reproduced" and of "contradicted" under their nulls.
    #[serde(default)]
    pub p_reproduced: Option<f64>,
    #[serde(default)]
    pub p_contradicted: Option<f64>,
    /// Runs in all for 80 % power against the observed effect (unresolved claims).
    #[serde(default)]
    pub runs_needed: Option<usize>,
    /// The verdict under Holm's correction over the family of simulated claims.
    #[serde(default)]
    pub holm: Option<Verdict>,
    /// Other definitions or units, decided by the same rule; set when one of them decides
    /// otherwise than the primary statistic (the claim then decides nothing).
    #[serde(default)]
    pub alternatives: Vec<OtherReading>,
    #[serde(default)]
    pub definition_dependent: bool,
    /// Earlier statistics of this claim, still evaluated.
    #[serde(default)]
    pub revisions: Vec<OtherReading>,
    /// The runs of the statistic's panels left out, and why (not shown stationary in an
    /// observable the claim uses).
    #[serde(default)]
    pub not_shown_stationary: Vec<String>,
    /// Runs used / runs in all; earliest and latest stationary start; run length (tau).
    pub runs_used: usize,
    pub runs: usize,
    pub t_start_range: Option<[f64; 2]>,
    pub t_end: Option<f64>,
    pub boxes: Vec<usize>,
    /// The box sizes of the claim's panels, in words (filled by `check`).
    #[serde(default)]
    pub box_label: String,
}

/// The replicate values of one start.
#[derive(Debug, Clone)]
struct Stratum {
    start: String,
    values: Vec<Option<f64>>,
    halves: Option<Vec<[Option<f64>; 2]>>,
    /// An estimate not formed from per-run values (a ratio of two statistics' means).
    fixed: Option<Estimate>,
}

impl Stratum {
    fn new(start: &str, values: Vec<Option<f64>>, halves: Option<Vec<[Option<f64>; 2]>>) -> Stratum {
        Stratum { start: start.to_string(), values, halves, fixed: None }
    }
    fn estimate(&self) -> Estimate {
        self.fixed.clone().unwrap_or_else(|| Estimate::of(&self.values))
    }
}

/// Per-replicate values of one entry of a statistic, per start.
#[derive(Debug, Clone)]
struct Entry {
    label: String,
    /// window side (D) for per-window entries
    d: Option<f64>,
    strata: Vec<Stratum>,
}

/// A statistic's entries, with notes for the reason (a fit's systematic, censored runs).
struct Entries {
    entries: Vec<Entry>,
    notes: Vec<String>,
}

fn nearest_trusted(s: &ReplicateSet, d: f64) -> Option<usize> {
    (0..s.d.len()).filter(|&i| s.trusted[i]).min_by(|&a, &b| (s.d[a] - d).abs().total_cmp(&(s.d[b] - d).abs()))
}

/// How far the window that decides "r at d" may lie from d: within this factor (a box whose
/// divisors miss d reads the nearest trusted side, 0.75 D for 1 D at L = 48, 1.25 D at
/// L = 500; beyond it the statistic would be about another scale).
pub const WINDOW_FACTOR: f64 = 4.0 / 3.0;

/// The observables a statistic needs shown stationary in a run: mean speed and area always;
/// r at the block windows for r(d) statistics, the block segregation length for g(r) ones, the
/// box-scale modes for S(q) ones.
pub fn needs(stat: &Statistic) -> Vec<&'static str> {
    let mut v = vec!["mean_speed", "mean_area_ratio"];
    let r = ["r_small_blocks", "r_large_blocks"];
    let g = ["segregation_length_blocks"];
    match stat {
        Statistic::RAt { .. }
        | Statistic::RLargest { .. }
        | Statistic::RAll { .. }
        | Statistic::Crossover { .. }
        | Statistic::CrossoverBand { .. } => v.extend(r),
        Statistic::Segregation { .. } | Statistic::GCrossMax { .. } | Statistic::Depletion { .. } => v.extend(g),
        Statistic::SegregationMinusCrossover { .. } => {
            v.extend(r);
            v.extend(g);
        }
        Statistic::Ratio { num, den, .. } => {
            v.extend(needs(num));
            v.extend(needs(den));
        }
        s if s.box_scale() => v.extend(["density_q1", "pressure_q1"]),
        _ => {}
    }
    v.sort();
    v.dedup();
    v
}

/// Mask replicates of runs not shown stationary in what `need` names (None = left out).
fn masked<T: Clone>(s: &ReplicateSet, v: &[Option<T>], need: &[&str]) -> Vec<Option<T>> {
    v.iter()
        .enumerate()
        .map(|(i, x)| if s.runs.get(i).is_none_or(|r| r.stationary_for(need)) { x.clone() } else { None })
        .collect()
}

fn r_entry(s: &ReplicateSet, i: usize, need: &[&str]) -> Stratum {
    let v: Vec<Option<f64>> = s.r.iter().map(|r| r.get(i).copied().flatten()).collect();
    let h: Vec<[Option<f64>; 2]> =
        s.r_halves.iter().map(|h| [h[0].get(i).copied().flatten(), h[1].get(i).copied().flatten()]).collect();
    Stratum::new(&s.start, masked(s, &v, need), Some(h))
}

/// An r entry at window index `pick(set)` of every set.
fn r_at(v: &PanelView, panel: &str, label: &str, pick: &dyn Fn(&ReplicateSet) -> Option<usize>) -> Result<Entry> {
    let need = needs(&Statistic::RAll { panel: panel.into() });
    let mut strata = Vec::new();
    let mut at = None;
    for s in &v.sets {
        let i = pick(s).ok_or_else(|| anyhow!("`{panel}`: no trusted window for {label}"))?;
        at = Some(s.d[i]);
        strata.push(r_entry(s, i, &need));
    }
    let d = at.ok_or_else(|| anyhow!("`{panel}` has no replicates"))?;
    Ok(Entry { label: format!("r({d} D){label}"), d: Some(d), strata })
}

/// The g(r) bin width of a set (D).
fn gr_dr(s: &ReplicateSet) -> f64 {
    s.gr_r.get(1).map(|x| x - s.gr_r[0]).unwrap_or(f64::NAN)
}

/// The first peak of g_all (the nearest-neighbour distance, D) of replicate `i`.
fn gall_peak(s: &ReplicateSet, i: usize) -> Option<f64> {
    let dr = gr_dr(s);
    rdf::fitted_max_position(&s.gr_r, s.g_all.get(i)?, dr, 0.3, 1.5, 1.5 * dr)
}

/// A length of replicate `i` (D) in `unit`.
fn in_unit(s: &ReplicateSet, i: usize, x: Option<f64>, unit: LengthUnit) -> Option<f64> {
    let x = x?;
    match unit {
        LengthUnit::D => Some(x),
        LengthUnit::AreaSpacing => Some(x / s.spacing_area.get(i).copied().flatten()?),
        LengthUnit::GallPeak => Some(x / gall_peak(s, i)?),
    }
}

fn need_gr(s: &ReplicateSet, panel: &str) -> Result<()> {
    if s.g_hl.is_empty() || s.gr_r.len() < 2 {
        bail!("`{panel}` has no per-run g(r) curves (not a g(r) panel?)");
    }
    Ok(())
}

/// The S(q) of the largest box of a set: q (rad/D), per-run S, which bins may hold the
/// low-q maximum, and each run's box-scale stationarity.
struct SqView<'a> {
    q: &'a [f64],
    s: &'a [Vec<f64>],
    allowed: Vec<usize>,
    ok: &'a [bool],
}

fn sq_view<'a>(s: &'a ReplicateSet, panel: &str) -> Result<SqView<'a>> {
    let b = s.sq.last().ok_or_else(|| anyhow!("`{panel}`: no S(q) replicates (not an S(q) panel?)"))?;
    let allowed: Vec<usize> =
        (0..b.q.len()).filter(|&i| i + 1 > b.unresolved_bins && 2.0 * PI / b.q[i] > b.split_diameters).collect();
    if allowed.is_empty() || b.s.is_empty() {
        bail!("`{panel}`: no S(q) bins to search");
    }
    Ok(SqView { q: &b.q, s: &b.s, allowed, ok: &b.stationary })
}

/// Keep the values of runs whose S(q) run passed its drift test.
fn keep_ok(v: Vec<Option<f64>>, ok: &[bool]) -> Vec<Option<f64>> {
    v.into_iter().enumerate().map(|(i, x)| if ok.get(i).copied().unwrap_or(true) { x } else { None }).collect()
}

/// Low-q maximum of the largest box, the statistic the claim used before its calibration:
/// (bin index into q, per-replicate contrast, per-replicate own-argmax wavelength).
fn sq_peak_old(v: &SqView) -> (Vec<Option<f64>>, Vec<Option<f64>>) {
    let mean = |i: usize| v.s.iter().map(|r| r[i]).sum::<f64>() / v.s.len() as f64;
    let k = *v.allowed.iter().max_by(|&&a, &&c| mean(a).total_cmp(&mean(c))).expect("allowed is not empty");
    let contrast =
        v.s.iter()
            .map(|r| {
                let low = r[..k].iter().copied().fold(f64::INFINITY, f64::min);
                if k == 0 || !low.is_finite() {
                    return None;
                }
                Some((r[k] - low) / r[k].abs().max(f64::MIN_POSITIVE))
            })
            .collect();
    let own =
        v.s.iter()
            .map(|r| v.allowed.iter().max_by(|&&a, &&c| r[a].total_cmp(&r[c])).map(|&i| 2.0 * PI / v.q[i]))
            .collect();
    (contrast, own)
}

/// The bin of the maximum of the mean ln S over every run of every set (one centre for all
/// fits: chosen from the pooled data, not per run).
fn pooled_sq_centre(v: &PanelView, panel: &str) -> Result<usize> {
    let views: Vec<SqView> = v.sets.iter().map(|s| sq_view(s, panel)).collect::<Result<_>>()?;
    let first = views.first().ok_or_else(|| anyhow!("`{panel}` has no replicates"))?;
    let mean = pooled_log_sq(&views);
    Ok(*first.allowed.iter().max_by(|&&a, &&c| mean[a].total_cmp(&mean[c])).expect("allowed is not empty"))
}

/// The mean ln S of every run of every start, per bin.
fn pooled_log_sq(views: &[SqView]) -> Vec<f64> {
    let nq = views.first().map_or(0, |w| w.q.len());
    (0..nq)
        .map(|i| {
            let all: Vec<f64> =
                views.iter().flat_map(|w| w.s.iter().map(move |r| r[i].max(f64::MIN_POSITIVE).ln())).collect();
            all.iter().sum::<f64>() / all.len() as f64
        })
        .collect()
}

/// The fit window's centre (a wave number): the maximum's bin, or the fixed point of the fit
/// to the pooled mean ln S started there.
fn sq_fit_centre(v: &PanelView, panel: &str, window: f64, centre: FitCentre) -> Result<f64> {
    let k = pooled_sq_centre(v, panel)?;
    let views: Vec<SqView> = v.sets.iter().map(|s| sq_view(s, panel)).collect::<Result<_>>()?;
    let w = &views[0];
    match centre {
        FitCentre::MaxBin => Ok(w.q[k]),
        FitCentre::Vertex => {
            let mean: Vec<f64> = pooled_log_sq(&views).iter().map(|x| x.exp()).collect();
            sq::sq_fit_centre(w.q, &mean, &w.allowed, w.q[k], window).ok_or_else(|| {
                anyhow!(
                    "`{panel}`: the S(q) fit over q × / ÷ {window} around the pooled maximum finds no vertex that stays inside its window"
                )
            })
        }
    }
}

fn sq_fit_entry(v: &PanelView, panel: &str, window: f64, centre: f64) -> Result<Entry> {
    let mut strata = Vec::new();
    for s in &v.sets {
        let w = sq_view(s, panel)?;
        let vals = w.s.iter().map(|r| sq::sq_fit_wavelength(w.q, r, &w.allowed, centre, window)).collect();
        strata.push(Stratum::new(&s.start, keep_ok(vals, w.ok), None));
    }
    Ok(Entry { label: format!("S(q) peak λ (fit over q × / ÷ {window})"), d: None, strata })
}

/// The ratio of two single-entry statistics' means per start, with the delta method.
fn ratio_entry(num: &Entry, den: &Entry, factor: f64) -> Entry {
    let mut strata = Vec::new();
    for a in &num.strata {
        let Some(b) = den.strata.iter().find(|b| b.start == a.start) else { continue };
        let (ea, eb) = (a.estimate(), b.estimate());
        let est = match (ea.mean, eb.mean, ea.sem, eb.sem) {
            (Some(ma), Some(mb), Some(sa), Some(sb)) if mb != 0.0 && ma != 0.0 => {
                let r = ma / (factor * mb);
                let (ra, rb) = ((sa / ma).powi(2), (sb / mb).powi(2));
                let se = r.abs() * (ra + rb).sqrt();
                let (da, db) = (ea.dof.unwrap_or(ea.n as f64 - 1.0), eb.dof.unwrap_or(eb.n as f64 - 1.0));
                let dof = if ra + rb > 0.0 { (ra + rb).powi(2) / (ra * ra / da + rb * rb / db) } else { da + db };
                Estimate {
                    mean: Some(r),
                    sem: Some(se),
                    half_width: Some(verdict::t95(dof) * se),
                    n: ea.n.min(eb.n),
                    missing: ea.missing.max(eb.missing),
                    dof: Some(dof),
                }
            }
            _ => Estimate { mean: None, sem: None, half_width: None, n: 0, missing: ea.n.max(eb.n), dof: None },
        };
        strata.push(Stratum { start: a.start.clone(), values: vec![], halves: None, fixed: Some(est) });
    }
    Entry { label: format!("{} / ({factor} {})", num.label, den.label), d: None, strata }
}

fn entries(stat: &Statistic, get: &dyn Fn(&str) -> Option<PanelView>) -> Result<Entries> {
    let need = needs(stat);
    let view = |p: &str| get(p).ok_or_else(|| anyhow!("panel `{p}` is not available"));
    let one = |label: &str, strata: Vec<Stratum>| Entries {
        entries: vec![Entry { label: label.into(), d: None, strata }],
        notes: vec![],
    };
    Ok(match stat {
        Statistic::RAt { panel, d } => {
            let v = view(panel)?;
            let e = r_at(&v, panel, "", &|s| nearest_trusted(s, *d))?;
            let at = e.d.unwrap_or(f64::NAN);
            if !((at / d).ln().abs() <= WINDOW_FACTOR.ln() + 1e-9) {
                bail!(
                    "`{panel}`: the trusted window nearest to {d} D is {at} D, beyond a factor {:.2} of it",
                    WINDOW_FACTOR
                );
            }
            let notes = if (at - d).abs() > 1e-9 {
                vec![format!("read at the trusted window {at} D (nearest to {d} D)")]
            } else {
                vec![]
            };
            Entries { entries: vec![e], notes }
        }
        Statistic::RLargest { panel } => {
            let v = view(panel)?;
            let e = r_at(&v, panel, ", largest window", &|s| (0..s.d.len()).rfind(|&i| s.trusted[i]))?;
            Entries { entries: vec![e], notes: vec![] }
        }
        Statistic::RAll { panel } => {
            let v = view(panel)?;
            let s0 = v.sets.first().ok_or_else(|| anyhow!("`{panel}` has no replicates"))?;
            let entries = (0..s0.d.len())
                .filter(|&i| s0.trusted[i])
                .map(|i| Entry {
                    label: format!("r({} D)", s0.d[i]),
                    d: Some(s0.d[i]),
                    strata: v.sets.iter().map(|s| r_entry(s, i, &need)).collect(),
                })
                .collect();
            Entries { entries, notes: vec![] }
        }
        Statistic::Crossover { panel } => {
            let v = view(panel)?;
            one(
                "crossover d*",
                v.sets.iter().map(|s| Stratum::new(&s.start, masked(s, &s.crossover, &need), None)).collect(),
            )
        }
        Statistic::CrossoverBand { panel, lo, hi } => {
            let v = view(panel)?;
            let trusted = |s: &ReplicateSet| -> Vec<usize> { (0..s.d.len()).filter(|&i| s.trusted[i]).collect() };
            let inside_lo = r_at(&v, panel, " (inside, low edge)", &|s| {
                trusted(s).into_iter().find(|&i| s.d[i] >= *lo - 1e-9 && s.d[i] <= *hi + 1e-9)
            })?;
            let inside_hi = r_at(&v, panel, " (inside, high edge)", &|s| {
                trusted(s).into_iter().rfind(|&i| s.d[i] <= *hi + 1e-9 && s.d[i] >= *lo - 1e-9)
            })?;
            let mut es = vec![inside_lo, inside_hi];
            let mut notes = Vec::new();
            match r_at(&v, panel, " (below the band)", &|s| trusted(s).into_iter().rfind(|&i| s.d[i] <= *lo + 1e-9)) {
                Ok(e) => es.push(e),
                Err(_) => notes.push(format!("no trusted window at or below {lo} D")),
            }
            match r_at(&v, panel, " (above the band)", &|s| trusted(s).into_iter().find(|&i| s.d[i] >= *hi - 1e-9)) {
                Ok(e) => es.push(e),
                Err(_) => notes.push(format!("no trusted window at or above {hi} D")),
            }
            // the per-run crossings, censored runs counted (not dropped)
            for s in &v.sets {
                let c = masked(s, &s.crossover, &need);
                let used: Vec<&Option<f64>> = c
                    .iter()
                    .enumerate()
                    .filter(|(i, _)| s.runs.get(*i).is_none_or(|r| r.stationary_for(&need)))
                    .map(|x| x.1)
                    .collect();
                let found: Vec<f64> = used.iter().filter_map(|x| **x).collect();
                let dmax = s.d.iter().zip(&s.trusted).filter(|x| *x.1).map(|x| *x.0).fold(f64::NAN, f64::max);
                notes.push(format!(
                    "{}: a sign change in {} of {} runs ({}), the other {} beyond the largest trusted window {dmax} D",
                    s.start,
                    found.len(),
                    used.len(),
                    found.iter().map(|x| format!("{x:.2}")).collect::<Vec<_>>().join(", "),
                    used.len() - found.len()
                ));
            }
            Entries { entries: es, notes }
        }
        Statistic::Segregation { panel, unit } => {
            let v = view(panel)?;
            let strata = v
                .sets
                .iter()
                .map(|s| {
                    let vals: Vec<Option<f64>> =
                        s.segregation.iter().enumerate().map(|(i, x)| in_unit(s, i, *x, *unit)).collect();
                    let halves = s
                        .segregation_halves
                        .iter()
                        .enumerate()
                        .map(|(i, h)| [in_unit(s, i, h[0], *unit), in_unit(s, i, h[1], *unit)])
                        .collect();
                    if *unit != LengthUnit::D
                        && vals.iter().zip(&s.segregation).any(|(a, b)| a.is_none() && b.is_some())
                    {
                        bail!("`{panel}`: a run without its cell spacing (g(r) stage output predates it)");
                    }
                    Ok(Stratum::new(&s.start, masked(s, &vals, &need), Some(halves)))
                })
                .collect::<Result<_>>()?;
            one(&format!("segregation length ({})", unit.label()), strata)
        }
        Statistic::GCrossMax { panel, half_width, unit } => {
            let v = view(panel)?;
            let mut strata = Vec::new();
            for s in &v.sets {
                need_gr(s, panel)?;
                let (dr, excl) = (gr_dr(s), s.r_excl.unwrap_or(1.0));
                let hi = s.r_max.unwrap_or(f64::INFINITY);
                let vals: Vec<Option<f64>> = (0..s.g_hl.len())
                    .map(|i| {
                        in_unit(s, i, rdf::fitted_max_position(&s.gr_r, &s.g_hl[i], dr, excl, hi, *half_width), *unit)
                    })
                    .collect();
                strata.push(Stratum::new(&s.start, masked(s, &vals, &need), None));
            }
            one(&format!("g_cross maximum ({})", unit.label()), strata)
        }
        Statistic::Depletion { panel, lo, hi } => {
            let v = view(panel)?;
            let mut strata = Vec::new();
            for s in &v.sets {
                need_gr(s, panel)?;
                let vals: Vec<Option<f64>> =
                    (0..s.g_hl.len()).map(|i| rdf::depletion(&s.gr_r, &s.g_hl[i], &s.g_all[i], *lo, *hi)).collect();
                strata.push(Stratum::new(&s.start, masked(s, &vals, &need), None));
            }
            one(&format!("g_cross / g_all - 1 over [{lo}, {hi}] D"), strata)
        }
        Statistic::SegregationMinusCrossover { gr_panel, wincorr_panel } => {
            let (g, w) = (view(gr_panel)?, view(wincorr_panel)?);
            let mut strata = Vec::new();
            for (a, b) in g.sets.iter().zip(&w.sets) {
                if a.segregation.len() != b.crossover.len() {
                    bail!("`{gr_panel}` and `{wincorr_panel}` do not share their runs");
                }
                let sa = masked(a, &a.segregation, &need);
                let cb = masked(b, &b.crossover, &need);
                strata.push(Stratum::new(
                    &a.start,
                    sa.iter().zip(&cb).map(|(x, y)| Some((*x)? - (*y)?)).collect(),
                    None,
                ));
            }
            one("segregation - crossover", strata)
        }
        Statistic::SqPeakContrast { panel } | Statistic::SqPeakWavelength { panel } => {
            let v = view(panel)?;
            let contrast = matches!(stat, Statistic::SqPeakContrast { .. });
            let mut strata = Vec::new();
            for s in &v.sets {
                let w = sq_view(s, panel)?;
                let (c, l) = sq_peak_old(&w);
                strata.push(Stratum::new(&s.start, keep_ok(if contrast { c } else { l }, w.ok), None));
            }
            one(if contrast { "S(q) peak contrast" } else { "S(q) low-q wavelength (argmax)" }, strata)
        }
        Statistic::SqBandContrast { panel, peak, flanks } => {
            let v = view(panel)?;
            let mut strata = Vec::new();
            for s in &v.sets {
                let w = sq_view(s, panel)?;
                let vals: Vec<Option<f64>> = w.s.iter().map(|r| sq::band_contrast(w.q, r, *peak, flanks)).collect();
                if vals.iter().all(|x| x.is_none()) {
                    bail!("`{panel}`: no S(q) bin inside a band of {peak:?} / {flanks:?} D");
                }
                strata.push(Stratum::new(&s.start, keep_ok(vals, w.ok), None));
            }
            one("ln S(peak band) - ln S(flank)", strata)
        }
        Statistic::SqPeakFit { panel, window, centre } => {
            let v = view(panel)?;
            let q = sq_fit_centre(&v, panel, *window, *centre)?;
            let e = sq_fit_entry(&v, panel, *window, q)?;
            let mut sys = Vec::new();
            for w in [window.powf(0.75), window.powf(4.0 / 3.0)] {
                let qw = sq_fit_centre(&v, panel, w, *centre)?;
                let other = sq_fit_entry(&v, panel, w, qw)?;
                let all: Vec<Option<f64>> = other.strata.iter().flat_map(|s| s.values.clone()).collect();
                sys.push(format!("window {w:.2}: {:.2} D", Estimate::of(&all).mean.unwrap_or(f64::NAN)));
            }
            let at = match centre {
                FitCentre::MaxBin => "the pooled maximum's bin",
                FitCentre::Vertex => "the pooled fit's vertex",
            };
            let notes = vec![format!(
                "fit window centred on {at} at λ = {:.2} D; fit-range systematic: {}",
                2.0 * PI / q,
                sys.join(", ")
            )];
            Entries { entries: vec![e], notes }
        }
        Statistic::Ratio { num, den, factor } => {
            let (n, d) = (entries(num, get)?, entries(den, get)?);
            let (Some(a), Some(b)) = (n.entries.first(), d.entries.first()) else {
                bail!("a ratio of statistics without values");
            };
            let mut notes = n.notes;
            notes.extend(d.notes);
            Entries { entries: vec![ratio_entry(a, b, *factor)], notes }
        }
        Statistic::ExpKeyNumber { panel, quantity } => {
            let v = view(panel)?;
            let Some(k) = v.key_numbers.get(quantity.as_str()) else {
                bail!("`{panel}` has no key number `{quantity}`");
            };
            let x = k.value;
            one(quantity, vec![Stratum::new("one field of view", vec![x], None)])
        }
    })
}

/// Per start, the per-run values of a statistic with one value per run (None: a run not shown
/// stationary in what the statistic needs, or without a value), in run order; what the decision
/// campaign reads.
pub fn run_values(
    stat: &Statistic,
    get: &dyn Fn(&str) -> Option<PanelView>,
) -> Result<Vec<(String, Vec<Option<f64>>)>> {
    let e = entries(stat, get)?;
    let [one] = e.entries.as_slice() else {
        bail!("the statistic has {} entries, not one value per run", e.entries.len());
    };
    if one.strata.iter().any(|s| s.fixed.is_some()) {
        bail!("the statistic is not formed from per-run values");
    }
    Ok(one.strata.iter().map(|s| (s.start.clone(), s.values.clone())).collect())
}

/// A statistic with one value per run, estimated as a verdict estimates it: each start over its
/// runs shown stationary in what the statistic needs, stratified over the starts (what a
/// panel's key numbers quote, so that a drawn number is the tabled one).
#[derive(Debug, Clone)]
pub struct StatEstimate {
    pub label: String,
    /// The window side (D) a per-window statistic was read at.
    pub at: Option<f64>,
    pub estimate: Estimate,
    pub per_start: Vec<StartEstimate>,
    /// Per run, start by start in run order (None: left out, or no value).
    pub per_run: Vec<Option<f64>>,
    pub notes: Vec<String>,
}

pub fn estimate_of(stat: &Statistic, get: &dyn Fn(&str) -> Option<PanelView>) -> Result<StatEstimate> {
    let e = entries(stat, get)?;
    let [one] = e.entries.as_slice() else {
        bail!("the statistic has {} entries, not one value per run", e.entries.len());
    };
    let per_start: Vec<StartEstimate> =
        one.strata.iter().map(|s| StartEstimate { start: s.start.clone(), estimate: s.estimate() }).collect();
    Ok(StatEstimate {
        label: one.label.clone(),
        at: one.d,
        estimate: Estimate::stratified(&per_start.iter().map(|p| p.estimate.clone()).collect::<Vec<_>>()),
        per_start,
        per_run: one.strata.iter().flat_map(|s| s.values.clone()).collect(),
        notes: e.notes,
    })
}

/// Whether the two starts of a panel reach different states: their runs' stationary mean
/// speed or mean area differ significantly (95 % Welch interval of the difference excludes 0).
/// Then the replicates of the two starts are not draws of one stationary state, and no claim
/// may pool them. Returns the disagreement in words.
pub fn states_differ(v: &PanelView) -> Option<String> {
    if v.sets.len() != 2 {
        return None;
    }
    for obs in ["mean_speed", "mean_area_ratio"] {
        let est = |s: &ReplicateSet| {
            Estimate::of(
                &s.runs
                    .iter()
                    .filter(|r| r.stationary_for(&["mean_speed", "mean_area_ratio"]))
                    .map(|r| r.means.get(obs).copied())
                    .collect::<Vec<_>>(),
            )
        };
        let (a, b) = (est(&v.sets[0]), est(&v.sets[1]));
        if verdict::consistent(&a, &b) == Some(false) {
            return Some(format!(
                "the two starts reach different states ({obs} {} {:.4} vs {} {:.4})",
                v.sets[0].start,
                a.mean.unwrap_or(f64::NAN),
                v.sets[1].start,
                b.mean.unwrap_or(f64::NAN)
            ));
        }
    }
    None
}

/// `mean ± 95 % half-width`, `mean (no interval)` or `none`: never `NaN ± NaN`.
fn pm(e: &Estimate) -> String {
    match (e.mean, e.half_width.filter(|h| h.is_finite())) {
        (Some(m), Some(h)) => format!("{m:.3} ± {h:.3}"),
        (Some(m), None) => format!("{m:.3} (no interval)"),
        _ => "none".into(),
    }
}

fn fmt_start(p: &StartEstimate) -> String {
    format!("{} {} (n {})", p.start, pm(&p.estimate), p.estimate.n)
}

/// Decide one entry with a single-estimate rule over its starts: pooled (stratified) when the
/// starts are shown equivalent within `margin`, else each start on its own.
fn bracketed(
    e: &Entry,
    split: &Option<String>,
    margin: f64,
    rule: &dyn Fn(&Estimate) -> Decision,
) -> (Decision, Estimate, Vec<StartEstimate>, Option<bool>) {
    let per: Vec<StartEstimate> =
        e.strata.iter().map(|s| StartEstimate { start: s.start.clone(), estimate: s.estimate() }).collect();
    let strat = Estimate::stratified(&per.iter().map(|p| p.estimate.clone()).collect::<Vec<_>>());
    if per.len() != 2 {
        return (rule(&strat), strat, per, None);
    }
    let agree = verdict::equivalent(&per[0].estimate, &per[1].estimate, margin);
    if agree == Some(true) && split.is_none() {
        return (rule(&strat), strat, per, Some(true));
    }
    let why = match (split, agree) {
        (Some(w), _) => w.clone(),
        (None, None) => format!(
            "the starts cannot be compared ({} and {} run(s) with a value)",
            per[0].estimate.n, per[1].estimate.n
        ),
        (None, _) => {
            let d = verdict::difference_at(&per[0].estimate, &per[1].estimate, 0.10);
            format!(
                "the starts are not shown to agree within ± {margin} (90 % interval of their difference {})",
                d.map(|(_, lo, hi)| format!("[{lo:.3}, {hi:.3}]")).unwrap_or("-".into())
            )
        }
    };
    let d: Vec<Decision> = per.iter().map(|p| rule(&p.estimate)).collect();
    let desc = per.iter().map(fmt_start).collect::<Vec<_>>().join(" vs ");
    let maxp = |f: &dyn Fn(&Decision) -> Option<f64>| -> Option<f64> {
        let a = f(&d[0])?;
        let b = f(&d[1])?;
        Some(a.max(b))
    };
    let dec = if d[0].verdict == d[1].verdict && d[0].verdict != Verdict::Unresolved {
        Decision {
            p_reproduced: maxp(&|x| x.p_reproduced),
            p_contradicted: maxp(&|x| x.p_contradicted),
            ..Decision::new(d[0].verdict, format!("{why}; both starts on their own ({desc}): {}", d[0].reason))
        }
    } else {
        let runs = d.iter().filter_map(|x| x.runs_needed).max();
        Decision {
            p_reproduced: maxp(&|x| x.p_reproduced),
            p_contradicted: maxp(&|x| x.p_contradicted),
            runs_needed: runs.map(|n| 2 * n),
            ..Decision::unresolved(
                format!("{why}; per start: {desc}; {} / {}", d[0].verdict.as_str(), d[1].verdict.as_str()),
                match runs {
                    Some(n) => {
                        format!("about {n} runs per start for 80 % power, or longer runs until the starts agree")
                    }
                    None => "longer runs (or a larger t_min) until the two starts agree".into(),
                },
            )
        }
    };
    (dec, strat, per, agree)
}

fn halves_of(e: &Entry) -> Option<[Option<f64>; 2]> {
    let mut h: [Vec<Option<f64>>; 2] = Default::default();
    for s in &e.strata {
        let hs = s.halves.as_ref()?;
        for (i, x) in hs.iter().enumerate() {
            // a replicate left out (not stationary) is left out of the halves too
            if s.values.get(i).is_some_and(|v| v.is_some()) {
                h[0].push(x[0]);
                h[1].push(x[1]);
            }
        }
    }
    Some([Estimate::of(&h[0]).mean, Estimate::of(&h[1]).mean])
}

fn describe(stat: &Statistic) -> String {
    match stat {
        Statistic::RAt { panel, d } => format!("{panel}: r at {d} D"),
        Statistic::RLargest { panel } => format!("{panel}: r at the largest window"),
        Statistic::RAll { panel } => format!("{panel}: r at every window"),
        Statistic::Crossover { panel } => format!("{panel}: crossover d* (runs with one)"),
        Statistic::CrossoverBand { panel, lo, hi } => format!("{panel}: sign of r at the edges of [{lo}, {hi}] D"),
        Statistic::Segregation { panel, unit } => {
            format!("{panel}: first upward crossing of g_cross, in {}", unit.label())
        }
        Statistic::GCrossMax { panel, unit, .. } => format!("{panel}: g_cross maximum (fit), in {}", unit.label()),
        Statistic::Depletion { panel, lo, hi } => format!("{panel}: g_cross / g_all - 1 over [{lo}, {hi}] D"),
        Statistic::SegregationMinusCrossover { gr_panel, wincorr_panel } => {
            format!("{gr_panel} segregation - {wincorr_panel} crossover")
        }
        Statistic::SqPeakContrast { panel } => format!("{panel}: S(q) low-q peak contrast (argmax)"),
        Statistic::SqPeakWavelength { panel } => format!("{panel}: S(q) low-q wavelength (argmax)"),
        Statistic::SqBandContrast { panel, peak, flanks } => {
            format!("{panel}: ln S over λ in {peak:?} D - ln S over the flanks {flanks:?} D")
        }
        Statistic::SqPeakFit { panel, window, centre } => {
            let at = match centre {
                FitCentre::MaxBin => "the maximum's bin",
                FitCentre::Vertex => "the pooled vertex",
            };
            format!("{panel}: S(q) peak λ (parabola in ln q of ln S, q within × / ÷ {window} of {at})")
        }
        Statistic::Ratio { num, den, factor } => format!("({}) / ({factor} x {})", describe(num), describe(den)),
        Statistic::ExpKeyNumber { panel, quantity } => format!("{panel}: {quantity}"),
    }
}

/// Evaluate one claim (without its `requires`, alternatives and revisions).
pub fn evaluate(name: &str, c: &Claim, get: &dyn Fn(&str) -> Option<PanelView>) -> Result<VerdictRow> {
    let split = c.statistic.panels().iter().filter_map(|p| get(p)).find_map(|v| states_differ(&v));
    let mut r = evaluate_inner(name, c, get, &split)?;
    if let Some(w) = split {
        if !r.reason.contains(&w) {
            r.reason = format!("{w}; {}", r.reason);
        }
    }
    Ok(r)
}

fn paper_text(c: &Claim) -> String {
    let paper = c.paper.unwrap_or(f64::NAN);
    let tol = c.tolerance.unwrap_or(0.0);
    match c.rule {
        ClaimRule::Positive if matches!(c.statistic, Statistic::SqBandContrast { .. }) => "is a maximum".to_string(),
        ClaimRule::Positive => "> 0".to_string(),
        ClaimRule::Negative => "< 0".to_string(),
        ClaimRule::AllPositive => "> 0 at every window".to_string(),
        ClaimRule::Near => format!("{paper} (tolerance ± {tol})"),
        ClaimRule::NegativeOnlyBeyond => format!("< 0 only from ~{paper} (>= {})", paper - tol),
        ClaimRule::Eliminates => "not > 0, and below the base case".to_string(),
        ClaimRule::GreaterOrNone => "larger than the base case, or beyond range".to_string(),
        ClaimRule::Finite => "finite in every run".to_string(),
        ClaimRule::SignChangeWithin => match &c.statistic {
            Statistic::CrossoverBand { lo, hi, .. } => format!("r < 0 at the top of [{lo}, {hi}] D (+ → − in it)"),
            _ => "a sign change in the band".into(),
        },
    }
}

fn apply(d: Decision, row: &mut VerdictRow) {
    row.verdict = d.verdict;
    row.reason = d.reason;
    row.to_resolve = d.to_resolve;
    row.p_reproduced = d.p_reproduced;
    row.p_contradicted = d.p_contradicted;
    row.runs_needed = d.runs_needed;
}

fn evaluate_inner(
    name: &str,
    c: &Claim,
    get: &dyn Fn(&str) -> Option<PanelView>,
    split: &Option<String>,
) -> Result<VerdictRow> {
    let Entries { entries: es, notes } = entries(&c.statistic, get)?;
    let paper = c.paper.unwrap_or(f64::NAN);
    let tol = c.tolerance.unwrap_or(0.0);
    let level = c.level;
    let margin = c.starts_margin.unwrap_or(0.0);
    let mut row = blank_row(name, c, paper_text(c));
    // runs behind it; those of the statistic's own panels that failed their drift test
    let own = c.statistic.panels();
    let need = needs(&c.statistic);
    let (mut stat_runs, mut excluded) = (0, 0);
    for p in c.panels() {
        let Some(v) = get(p) else { continue };
        for s in &v.sets {
            row.runs += s.runs.len();
            row.runs_used += s.runs.iter().filter(|r| r.stationary_for(&need)).count();
            if own.contains(&p) {
                stat_runs += s.runs.len();
                let out: Vec<&RunInfo> = s.runs.iter().filter(|r| !r.stationary_for(&need)).collect();
                excluded += out.len();
                for r in out {
                    let why: Vec<String> = need.iter().filter_map(|n| r.failed.get(*n).cloned()).collect();
                    let why = if why.is_empty() { r.reasons.join("; ") } else { why.join("; ") };
                    // a run shared by two of the statistic's panels is listed once
                    let line = format!("{} {}: {why}", s.start, r.role);
                    if !row.not_shown_stationary.contains(&line) {
                        row.not_shown_stationary.push(line);
                    }
                }
            }
            for r in &s.runs {
                let t = row.t_start_range.get_or_insert([r.t_start, r.t_start]);
                t[0] = t[0].min(r.t_start);
                t[1] = t[1].max(r.t_start);
                row.t_end = Some(r.t_end);
            }
            for b in &s.sq {
                if !row.boxes.contains(&b.box_size) {
                    row.boxes.push(b.box_size);
                }
            }
        }
    }
    if stat_runs > 0 && excluded == stat_runs {
        row.reason = format!(
            "none of the {stat_runs} runs is shown stationary (each still drifts after its t_start, or its tests could not run)"
        );
        row.to_resolve = Some("longer runs, until the drift tests pass (the drift figure of the scenario)".into());
        return Ok(row);
    }
    let note = |r: &mut VerdictRow| {
        if !notes.is_empty() {
            r.reason = format!("{}; {}", r.reason, notes.join("; "));
        }
    };
    match c.rule {
        ClaimRule::Positive | ClaimRule::Negative | ClaimRule::Near | ClaimRule::Finite => {
            let e = &es[0];
            let rule = |x: &Estimate| match c.rule {
                ClaimRule::Positive => verdict::sign_at(x, true, level),
                ClaimRule::Negative => verdict::sign_at(x, false, level),
                ClaimRule::Near => verdict::near_at(x, paper, tol, level),
                _ => finite(x),
            };
            let (d, est, per, agree) = if c.rule == ClaimRule::Finite {
                // decided by the count over every run; its value is the one estimator of the
                // panels (stratified over the starts), so drawn and tabled numbers are one
                let per: Vec<StartEstimate> =
                    e.strata.iter().map(|s| StartEstimate { start: s.start.clone(), estimate: s.estimate() }).collect();
                let p = Estimate::stratified(&per.iter().map(|p| p.estimate.clone()).collect::<Vec<_>>());
                (finite(&p), p, per, None)
            } else {
                bracketed(e, split, margin, &rule)
            };
            apply(d, &mut row);
            row.estimate = Some(est);
            row.per_start = per;
            row.starts_agree = agree;
            row.halves = halves_of(e);
            if matches!(c.statistic, Statistic::ExpKeyNumber { .. }) {
                row.verdict = Verdict::Unresolved;
                row.p_reproduced = None;
                row.p_contradicted = None;
                row.reason = format!(
                    "one field of view of another monolayer than the paper's: no independent replicates ({})",
                    row.estimate
                        .as_ref()
                        .and_then(|e| e.mean)
                        .map(|m| format!("value {m:.3}"))
                        .unwrap_or("no value".into())
                );
                row.to_resolve = Some("independent monolayers (at least 3 fields of view)".into());
            }
        }
        ClaimRule::SignChangeWithin => {
            // entries: inside low edge, inside high edge, [below the band], [above the band]
            let label = |i: usize| es.get(i).map(|e| e.label.clone()).unwrap_or_default();
            let dec = |i: usize, positive: bool, lv: f64| {
                es.get(i).map(|e| bracketed(e, split, margin, &|x: &Estimate| verdict::sign_at(x, positive, lv)))
            };
            let (lo_in, hi_in) = (dec(0, true, level).unwrap(), dec(1, false, level).unwrap());
            let below = es.iter().position(|e| e.label.contains("below"));
            let above = es.iter().position(|e| e.label.contains("above"));
            // outside: either edge beyond the band decides against, Bonferroni over the two
            let lo_out = below.and_then(|i| dec(i, false, level / 2.0));
            let hi_out = above.and_then(|i| dec(i, true, level / 2.0));
            // each edge's sign as its test found it (`positive`: the direction it tested)
            let part = |d: &(Decision, Estimate, Vec<StartEstimate>, Option<bool>), l: String, positive: bool| {
                let sign = match (d.0.verdict, positive) {
                    (Verdict::Reproduced, true) | (Verdict::Contradicted, false) => "> 0",
                    (Verdict::Reproduced, false) | (Verdict::Contradicted, true) => "< 0",
                    _ => "no sign",
                };
                format!("{l} {} ({sign})", pm(&d.1))
            };
            let mut parts = vec![part(&lo_in, label(0), true), part(&hi_in, label(1), false)];
            if let (Some(d), Some(i)) = (&lo_out, below) {
                parts.push(part(d, label(i), false));
            }
            if let (Some(d), Some(i)) = (&hi_out, above) {
                parts.push(part(d, label(i), true));
            }
            let split_edges: Vec<String> = [(&lo_in, 0usize), (&hi_in, 1)]
                .iter()
                .filter(|(d, _)| d.3 != Some(true) && d.2.len() == 2)
                .map(|(_, i)| label(*i))
                .collect();
            if !split_edges.is_empty() {
                parts.insert(
                    0,
                    format!(
                        "the starts are not shown to agree within ± {margin} at {}, so each start decides on its own there",
                        split_edges.join(" and ")
                    ),
                );
            }
            let p_rep = match (lo_in.0.p_reproduced, hi_in.0.p_reproduced) {
                (Some(a), Some(b)) => Some(a.max(b)),
                _ => None,
            };
            let outs: Vec<f64> = [&lo_out, &hi_out].iter().filter_map(|d| d.as_ref()?.0.p_reproduced).collect();
            let p_con = outs.iter().copied().reduce(f64::min).map(|p| (2.0 * p).min(1.0));
            let out_hit: Vec<String> = [(&lo_out, below), (&hi_out, above)]
                .iter()
                .filter(|(d, _)| d.as_ref().is_some_and(|d| d.0.verdict == Verdict::Reproduced))
                .map(|(_, i)| label(i.unwrap_or(0)))
                .collect();
            let d = if !out_hit.is_empty() {
                Decision::new(
                    Verdict::Contradicted,
                    format!(
                        "the sign change lies outside the band ({} significant): {}",
                        out_hit.join(", "),
                        parts.join("; ")
                    ),
                )
            } else if lo_in.0.verdict == Verdict::Reproduced && hi_in.0.verdict == Verdict::Reproduced {
                Decision::new(Verdict::Reproduced, format!("r > 0 and r < 0 at the band's edges: {}", parts.join("; ")))
            } else {
                let runs = [&lo_in.0, &hi_in.0]
                    .iter()
                    .filter(|d| d.verdict != Verdict::Reproduced)
                    .filter_map(|d| d.runs_needed)
                    .max();
                Decision {
                    runs_needed: runs,
                    ..Decision::unresolved(
                        format!("no significant sign on both edges: {}", parts.join("; ")),
                        match runs {
                            Some(n) => {
                                format!("about {n} runs in all for 80 % power at the undecided edge, if its mean stays")
                            }
                            None => "more runs".into(),
                        },
                    )
                }
            };
            apply(Decision { p_reproduced: p_rep, p_contradicted: p_con, ..d }, &mut row);
            // the row's estimate: the high edge (where the sign must turn), named in the row's
            // paper value so that a table or figure showing the estimate says what it is
            if let (Statistic::CrossoverBand { lo, hi, .. }, Some(d)) = (&c.statistic, es[1].d) {
                row.paper = format!("r({d} D) < 0 (+ → − in [{lo}, {hi}] D)");
            }
            row.estimate = Some(hi_in.1.clone());
            row.per_start = hi_in.2.clone();
            row.starts_agree = hi_in.3;
            row.halves = halves_of(&es[1]);
        }
        ClaimRule::AllPositive | ClaimRule::NegativeOnlyBeyond => {
            let mut parts = Vec::new();
            let mut contradicted = Vec::new();
            let mut reproduced = Vec::new();
            let mut open = Vec::new();
            let mut p_rep_all = Vec::new();
            let mut p_con_all = Vec::new();
            let threshold = paper - tol;
            let positive = c.rule == ClaimRule::AllPositive;
            // a verdict decided by any one of k windows: Bonferroni over them (contradiction
            // for all_positive; both verdicts for negative_only_beyond, over the windows below
            // and at or beyond the threshold)
            let k = es.len().max(1) as f64;
            let k_beyond = es.iter().filter(|e| e.d.is_some_and(|d| d >= threshold)).count().max(1) as f64;
            let k_below = es.iter().filter(|e| !e.d.is_some_and(|d| d >= threshold)).count().max(1) as f64;
            for e in &es {
                let beyond = e.d.is_some_and(|d| d >= threshold);
                let k_side = if positive {
                    1.0
                } else if beyond {
                    k_beyond
                } else {
                    1.0
                };
                let (d, est, _, _) =
                    bracketed(e, split, margin, &|x: &Estimate| verdict::sign_at(x, positive, level / k_side));
                let k_con = if positive { k } else { k_below };
                let (dk, _, _, _) =
                    bracketed(e, split, margin, &|x: &Estimate| verdict::sign_at(x, positive, level / k_con));
                parts.push(format!("{} {}", e.label, pm(&est)));
                match c.rule {
                    ClaimRule::AllPositive => {
                        p_rep_all.extend(d.p_reproduced);
                        p_con_all.extend(d.p_contradicted);
                        match (d.verdict, dk.verdict) {
                            (Verdict::Reproduced, _) => reproduced.push(e.label.clone()),
                            (_, Verdict::Contradicted) => contradicted.push(e.label.clone()),
                            _ => open.push(e.label.clone()),
                        }
                    }
                    _ => {
                        if beyond {
                            p_rep_all.extend(d.p_reproduced);
                        } else {
                            p_con_all.extend(d.p_reproduced);
                        }
                        match (beyond, d.verdict, dk.verdict) {
                            (false, _, Verdict::Reproduced) => contradicted.push(e.label.clone()),
                            (true, Verdict::Reproduced, _) => reproduced.push(e.label.clone()),
                            _ => open.push(e.label.clone()),
                        }
                    }
                }
            }
            let largest = es.iter().filter_map(|e| e.d).fold(f64::NAN, f64::max);
            let min = |v: &[f64]| v.iter().copied().reduce(f64::min);
            let max = |v: &[f64]| v.iter().copied().reduce(f64::max);
            let (p_rep, p_con) = if positive {
                (max(&p_rep_all), min(&p_con_all).map(|p| (p * k).min(1.0)))
            } else {
                (min(&p_rep_all).map(|p| (p * k_beyond).min(1.0)), min(&p_con_all).map(|p| (p * k_below).min(1.0)))
            };
            let d = if !contradicted.is_empty() {
                let what = if positive { "significantly < 0" } else { "significantly < 0 below the threshold" };
                let kk = if positive { k } else { k_below };
                Decision::new(
                    Verdict::Contradicted,
                    format!(
                        "{what} (Bonferroni over {kk} windows) at {}; {}",
                        contradicted.join(", "),
                        parts.join("; ")
                    ),
                )
            } else if positive && open.is_empty() && !reproduced.is_empty() {
                Decision::new(Verdict::Reproduced, format!("> 0 at every trusted window: {}", parts.join("; ")))
            } else if !positive && !reproduced.is_empty() {
                Decision::new(
                    Verdict::Reproduced,
                    format!("< 0 only at {}: {}", reproduced.join(", "), parts.join("; ")),
                )
            } else {
                let resolve = if !positive && !(largest >= threshold) {
                    format!(
                        "windows of at least {threshold} D (largest trusted here {largest} D): a box that holds \
                         analysis.wincorr.min_windows of them a frame"
                    )
                } else {
                    format!("more runs at {}", open.join(", "))
                };
                let what = if positive {
                    "not significant at"
                } else {
                    "no window at or beyond the threshold significantly < 0; open at"
                };
                let at = if open.is_empty() { "no window".to_string() } else { open.join(", ") };
                Decision::unresolved(format!("{what} {at}: {}", parts.join("; ")), resolve)
            };
            apply(Decision { p_reproduced: p_rep, p_contradicted: p_con, ..d }, &mut row);
        }
        ClaimRule::Eliminates | ClaimRule::GreaterOrNone => {
            let vs = entries(c.versus.as_ref().expect("validated: a comparing rule has `versus`"), get)?.entries;
            let b = Estimate::stratified(&vs[0].strata.iter().map(|s| s.estimate()).collect::<Vec<_>>());
            let decide = |a: &Estimate| -> Decision {
                let diff = verdict::difference_at(a, &b, level);
                let w = verdict::welch(a, &b);
                let p_less = w.as_ref().map(|w| verdict::p_one_sided(w.diff, w.se, w.dof, false));
                let p_more = w.as_ref().map(|w| verdict::p_one_sided(w.diff, w.se, w.dof, true));
                let dtxt = diff
                    .map(|(d, lo, hi)| format!("difference {d:.3} [{lo:.3}, {hi:.3}]"))
                    .unwrap_or("no difference interval".into());
                if c.rule == ClaimRule::Eliminates {
                    let s = verdict::sign_at(a, true, level);
                    let p = (p_less, s.p_reproduced);
                    let d = if s.verdict == Verdict::Reproduced {
                        Decision::new(Verdict::Contradicted, format!("still > 0: {}; {dtxt}", s.reason))
                    } else if diff.is_some_and(|x| x.2 < 0.0) {
                        Decision::new(
                            Verdict::Reproduced,
                            format!("not > 0 ({}), and below the base case: {dtxt}", s.reason),
                        )
                    } else {
                        Decision::unresolved(
                            format!("not significantly below the base case: {dtxt}"),
                            "more runs of both cases".into(),
                        )
                    };
                    Decision { p_reproduced: p.0, p_contradicted: p.1, ..d }
                } else if a.n == 0 && a.missing > 0 && excluded == 0 && b.n > 0 {
                    // every run shown stationary, none crossing in range, the base case crossing
                    Decision::new(Verdict::Reproduced, "beyond the searched range in every run".into())
                } else {
                    let d = if diff.is_some_and(|x| x.1 > 0.0) {
                        Decision::new(Verdict::Reproduced, format!("larger than the base case: {dtxt}"))
                    } else if diff.is_some_and(|x| x.2 < 0.0) {
                        Decision::new(Verdict::Contradicted, format!("smaller than the base case: {dtxt}"))
                    } else {
                        Decision::unresolved(
                            format!("not significantly different from the base case: {dtxt}"),
                            "more runs of both cases".into(),
                        )
                    };
                    Decision { p_reproduced: p_more, p_contradicted: p_less, ..d }
                }
            };
            let per: Vec<StartEstimate> =
                es[0].strata.iter().map(|s| StartEstimate { start: s.start.clone(), estimate: s.estimate() }).collect();
            let a = Estimate::stratified(&per.iter().map(|p| p.estimate.clone()).collect::<Vec<_>>());
            let agree =
                (per.len() == 2).then(|| verdict::equivalent(&per[0].estimate, &per[1].estimate, margin)).flatten();
            let d = if per.len() == 2 && (split.is_some() || agree != Some(true)) {
                // the starts are not one state: each must decide the same on its own
                let (d0, d1) = (decide(&per[0].estimate), decide(&per[1].estimate));
                let both = |f: fn(&Decision) -> Option<f64>| Some(f(&d0)?.max(f(&d1)?));
                if d0.verdict == d1.verdict {
                    Decision {
                        p_reproduced: both(|d| d.p_reproduced),
                        p_contradicted: both(|d| d.p_contradicted),
                        ..Decision::new(d0.verdict, format!("each start on its own: {}; {}", d0.reason, d1.reason))
                    }
                } else {
                    Decision::unresolved(
                        format!(
                            "the starts decide differently: {} {}; {} {}",
                            per[0].start, d0.reason, per[1].start, d1.reason
                        ),
                        "runs long enough for both starts to reach one state".into(),
                    )
                }
            } else {
                decide(&a)
            };
            apply(d, &mut row);
            row.estimate = Some(a);
            row.per_start = per;
            row.starts_agree = agree;
            row.halves = halves_of(&es[0]);
        }
    }
    note(&mut row);
    Ok(row)
}

fn finite(e: &Estimate) -> Decision {
    if e.n > 0 && e.missing == 0 {
        Decision::new(Verdict::Reproduced, format!("in all {} runs", e.n))
    } else if e.n == 0 {
        Decision::new(Verdict::Contradicted, format!("in none of {} runs", e.missing))
    } else {
        Decision::unresolved(format!("in {} of {} runs", e.n, e.n + e.missing), "a larger r_max or more runs".into())
    }
}

/// Evaluate a claim with another statistic (an alternative or a revision).
fn other_reading(
    name: &str,
    c: &Claim,
    stat: &Statistic,
    rule: ClaimRule,
    label: &str,
    note: &str,
    get: &dyn Fn(&str) -> Option<PanelView>,
) -> OtherReading {
    let mut alt = c.clone();
    alt.statistic = stat.clone();
    alt.rule = rule;
    alt.alternatives.clear();
    alt.revisions.clear();
    match evaluate(name, &alt, get) {
        Ok(r) => OtherReading {
            label: label.into(),
            statistic: describe(stat),
            note: note.into(),
            verdict: r.verdict,
            reason: r.reason,
            estimate: r.estimate,
            per_start: r.per_start,
        },
        Err(e) => OtherReading {
            label: label.into(),
            statistic: describe(stat),
            note: note.into(),
            verdict: Verdict::Unresolved,
            reason: format!("estimator failure: {e}"),
            estimate: None,
            per_start: vec![],
        },
    }
}

/// Evaluate every claim whose panels `get` knows, with its alternatives and revisions; then
/// apply `requires` to a fixed point (a claim whose prerequisite is not reproduced decides
/// nothing) and Holm's correction over the family of simulated claims. Claims whose panels
/// are not all known are left out; a statistic that cannot be computed is an error row
/// (verdict unresolved, reason names the failure).
pub fn evaluate_all(claims: &BTreeMap<String, Claim>, get: &dyn Fn(&str) -> Option<PanelView>) -> Vec<VerdictRow> {
    let mut rows: BTreeMap<String, VerdictRow> = BTreeMap::new();
    for (name, c) in claims {
        if c.panels().iter().any(|p| get(p).is_none()) {
            continue;
        }
        let mut row = match evaluate(name, c, get) {
            Ok(r) => r,
            Err(e) => failed_row(name, c, &e.to_string()),
        };
        row.alternatives = c
            .alternatives
            .iter()
            .map(|a| other_reading(name, c, &a.statistic, c.rule, &a.label, &a.definition, get))
            .collect();
        row.revisions =
            c.revisions.iter().map(|r| other_reading(name, c, &r.statistic, r.rule, "revised", &r.why, get)).collect();
        let differ: Vec<String> = row
            .alternatives
            .iter()
            .filter(|a| a.verdict != row.verdict)
            .map(|a| format!("{} under {}", a.verdict.as_str(), a.label))
            .collect();
        if !differ.is_empty() {
            row.definition_dependent = true;
            row.reason = format!(
                "depends on the definition: {} under the declared one, {}; {}",
                row.verdict.as_str(),
                differ.join(", "),
                row.reason
            );
            row.verdict = Verdict::Unresolved;
        }
        rows.insert(name.clone(), row);
    }
    // Holm over the simulated claims, the family fixed by the claims (a claim without a
    // p-value counts with p = 1). A claim's p is that of the verdict it reached, or undecided
    // the nearer one; either direction may be reached, so its two-sided p is twice the smaller
    // one-sided p, and Holm runs at the claims' two-sided level.
    let family: Vec<String> =
        rows.keys().filter(|n| !matches!(claims[*n].statistic, Statistic::ExpKeyNumber { .. })).cloned().collect();
    let p_of = |r: &VerdictRow| -> f64 {
        let one = r.p_reproduced.unwrap_or(1.0).min(r.p_contradicted.unwrap_or(1.0));
        (2.0 * one).min(1.0)
    };
    let ps: Vec<f64> = family.iter().map(|n| p_of(&rows[n])).collect();
    let alpha = family.iter().map(|n| claims[n].level).fold(0.05, f64::min);
    let rejected = verdict::holm(&ps, alpha);
    for (n, rej) in family.iter().zip(rejected) {
        let r = rows.get_mut(n).unwrap();
        r.holm = Some(if rej && r.verdict != Verdict::Unresolved { r.verdict } else { Verdict::Unresolved });
    }
    // prerequisites to a fixed point: a dependent whose prerequisite is not reproduced is
    // unresolved (its own estimate stays, for the record)
    loop {
        let mut changed = false;
        for (name, c) in claims {
            for req in &c.requires {
                let Some(pre) = rows.get(req).map(|r| (r.verdict, r.holm)) else { continue };
                let Some(row) = rows.get_mut(name) else { continue };
                if pre.0 != Verdict::Reproduced && row.verdict != Verdict::Unresolved {
                    row.reason = format!(
                        "`{req}` is {} (what this claim presupposes is not established), so this decides nothing; on its own: {} ({})",
                        pre.0.as_str(),
                        row.verdict.as_str(),
                        row.reason
                    );
                    row.verdict = Verdict::Unresolved;
                    changed = true;
                }
                if pre.1.is_some_and(|h| h != Verdict::Reproduced) && row.holm.is_some_and(|h| h != Verdict::Unresolved)
                {
                    row.holm = Some(Verdict::Unresolved);
                    changed = true;
                }
            }
        }
        if !changed {
            break;
        }
    }
    rows.into_values().collect()
}

/// An estimator failure, as a row.
pub fn failed_row(name: &str, c: &Claim, why: &str) -> VerdictRow {
    VerdictRow { reason: format!("estimator failure: {why}"), ..blank_row(name, c, String::new()) }
}

/// A row with nothing decided yet.
fn blank_row(name: &str, c: &Claim, paper: String) -> VerdictRow {
    VerdictRow {
        claim: name.to_string(),
        figure: c.figure.clone(),
        text: c.text.clone(),
        statistic: describe(&c.statistic),
        definition: c.definition.clone(),
        unit: c.unit.clone(),
        null: c.null.clone(),
        tolerance_reason: c.tolerance_reason.clone(),
        level: c.level,
        paper,
        verdict: Verdict::Unresolved,
        reason: String::new(),
        to_resolve: None,
        estimate: None,
        per_start: vec![],
        starts_agree: None,
        halves: None,
        p_reproduced: None,
        p_contradicted: None,
        runs_needed: None,
        holm: None,
        alternatives: vec![],
        definition_dependent: false,
        revisions: vec![],
        not_shown_stationary: vec![],
        runs_used: 0,
        runs: 0,
        t_start_range: None,
        t_end: None,
        boxes: vec![],
        box_label: String::new(),
    }
}
