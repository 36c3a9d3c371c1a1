//! A claim's statistic read from its panels' replicate sets: per entry (a window, an edge of a
//! band) and per start, each run's value, or none where the run is not shown stationary in
//! what the statistic needs.

use super::replicates::ReplicateSet;
use super::PanelView;
use crate::analysis::verdict::{self, Estimate};
use crate::analysis::{rdf, sq};
use crate::config::{FitCentre, LengthUnit, Statistic};
use crate::summary::StartEstimate;
use anyhow::{anyhow, bail, Result};
use std::f64::consts::PI;

/// The replicate values of one start.
#[derive(Debug, Clone)]
pub(super) struct Stratum {
    pub(super) start: String,
    pub(super) values: Vec<Option<f64>>,
    pub(super) halves: Option<Vec<[Option<f64>; 2]>>,
    /// An estimate not formed from per-run values (a ratio of two statistics' means).
    pub(super) fixed: Option<Estimate>,
}

impl Stratum {
    pub(super) fn new(start: &str, values: Vec<Option<f64>>, halves: Option<Vec<[Option<f64>; 2]>>) -> Stratum {
        Stratum { start: start.to_string(), values, halves, fixed: None }
    }
    pub(super) fn estimate(&self) -> Estimate {
        self.fixed.clone().unwrap_or_else(|| Estimate::of(&self.values))
    }
}

/// Per-replicate values of one entry of a statistic, per start.
#[derive(Debug, Clone)]
pub(super) struct Entry {
    pub(super) label: String,
    /// window side (D) for per-window entries
    pub(super) d: Option<f64>,
    pub(super) strata: Vec<Stratum>,
}

impl Entry {
    /// Each start's estimate and the stratified one over them (what a verdict and a key
    /// number quote).
    pub(super) fn estimates(&self) -> (Vec<StartEstimate>, Estimate) {
        let per: Vec<StartEstimate> =
            self.strata.iter().map(|s| StartEstimate { start: s.start.clone(), estimate: s.estimate() }).collect();
        let strat = Estimate::stratified(&per.iter().map(|p| p.estimate.clone()).collect::<Vec<_>>());
        (per, strat)
    }
}

/// A statistic's entries, with notes for the reason (a fit's systematic, censored runs).
pub(super) struct Entries {
    pub(super) entries: Vec<Entry>,
    pub(super) notes: Vec<String>,
}

pub(super) fn nearest_trusted(s: &ReplicateSet, d: f64) -> Option<usize> {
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
pub(super) fn masked<T: Clone>(s: &ReplicateSet, v: &[Option<T>], need: &[&str]) -> Vec<Option<T>> {
    v.iter()
        .enumerate()
        .map(|(i, x)| if s.runs.get(i).is_none_or(|r| r.stationary_for(need)) { x.clone() } else { None })
        .collect()
}

pub(super) fn r_entry(s: &ReplicateSet, i: usize, need: &[&str]) -> Stratum {
    let v: Vec<Option<f64>> = s.r.iter().map(|r| r.get(i).copied().flatten()).collect();
    let h: Vec<[Option<f64>; 2]> =
        s.r_halves.iter().map(|h| [h[0].get(i).copied().flatten(), h[1].get(i).copied().flatten()]).collect();
    Stratum::new(&s.start, masked(s, &v, need), Some(h))
}

/// An r entry at window index `pick(set)` of every set.
pub(super) fn r_at(
    v: &PanelView,
    panel: &str,
    label: &str,
    pick: &dyn Fn(&ReplicateSet) -> Option<usize>,
) -> Result<Entry> {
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
pub(super) fn gr_dr(s: &ReplicateSet) -> f64 {
    s.gr_r.get(1).map(|x| x - s.gr_r[0]).unwrap_or(f64::NAN)
}

/// The first peak of g_all (the nearest-neighbour distance, D) of replicate `i`.
pub(super) fn gall_peak(s: &ReplicateSet, i: usize) -> Option<f64> {
    let dr = gr_dr(s);
    rdf::fitted_max_position(&s.gr_r, s.g_all.get(i)?, dr, 0.3, 1.5, 1.5 * dr)
}

/// A length of replicate `i` (D) in `unit`.
pub(super) fn in_unit(s: &ReplicateSet, i: usize, x: Option<f64>, unit: LengthUnit) -> Option<f64> {
    let x = x?;
    match unit {
        LengthUnit::D => Some(x),
        LengthUnit::AreaSpacing => Some(x / s.spacing_area.get(i).copied().flatten()?),
        LengthUnit::GallPeak => Some(x / gall_peak(s, i)?),
    }
}

pub(super) fn need_gr(s: &ReplicateSet, panel: &str) -> Result<()> {
    if s.g_hl.is_empty() || s.gr_r.len() < 2 {
        bail!("`{panel}` has no per-run g(r) curves (not a g(r) panel?)");
    }
    Ok(())
}

/// The S(q) of the largest box of a set: q (rad/D), per-run S, which bins may hold the
/// low-q maximum, and each run's box-scale stationarity.
pub(super) struct SqView<'a> {
    q: &'a [f64],
    s: &'a [Vec<f64>],
    allowed: Vec<usize>,
    ok: &'a [bool],
}

pub(super) fn sq_view<'a>(s: &'a ReplicateSet, panel: &str) -> Result<SqView<'a>> {
    let b = s.sq.last().ok_or_else(|| anyhow!("`{panel}`: no S(q) replicates (not an S(q) panel?)"))?;
    let allowed: Vec<usize> =
        (0..b.q.len()).filter(|&i| i + 1 > b.unresolved_bins && 2.0 * PI / b.q[i] > b.split_diameters).collect();
    if allowed.is_empty() || b.s.is_empty() {
        bail!("`{panel}`: no S(q) bins to search");
    }
    Ok(SqView { q: &b.q, s: &b.s, allowed, ok: &b.stationary })
}

/// Keep the values of runs whose S(q) run passed its drift test.
pub(super) fn keep_ok(v: Vec<Option<f64>>, ok: &[bool]) -> Vec<Option<f64>> {
    v.into_iter().enumerate().map(|(i, x)| if ok.get(i).copied().unwrap_or(true) { x } else { None }).collect()
}

/// Low-q maximum of the largest box, the statistic the claim used before its calibration:
/// (bin index into q, per-replicate contrast, per-replicate own-argmax wavelength).
pub(super) fn sq_peak_old(v: &SqView) -> (Vec<Option<f64>>, Vec<Option<f64>>) {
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
pub(super) fn pooled_sq_centre(v: &PanelView, panel: &str) -> Result<usize> {
    let views: Vec<SqView> = v.sets.iter().map(|s| sq_view(s, panel)).collect::<Result<_>>()?;
    let first = views.first().ok_or_else(|| anyhow!("`{panel}` has no replicates"))?;
    let mean = pooled_log_sq(&views);
    Ok(*first.allowed.iter().max_by(|&&a, &&c| mean[a].total_cmp(&mean[c])).expect("allowed is not empty"))
}

/// The mean ln S of every run of every start, per bin.
pub(super) fn pooled_log_sq(views: &[SqView]) -> Vec<f64> {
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
pub(super) fn sq_fit_centre(v: &PanelView, panel: &str, window: f64, centre: FitCentre) -> Result<f64> {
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

pub(super) fn sq_fit_entry(v: &PanelView, panel: &str, window: f64, centre: f64) -> Result<Entry> {
    let mut strata = Vec::new();
    for s in &v.sets {
        let w = sq_view(s, panel)?;
        let vals = w.s.iter().map(|r| sq::sq_fit_wavelength(w.q, r, &w.allowed, centre, window)).collect();
        strata.push(Stratum::new(&s.start, keep_ok(vals, w.ok), None));
    }
    Ok(Entry { label: format!("S(q) peak λ (fit over q × / ÷ {window})"), d: None, strata })
}

/// The ratio of two single-entry statistics' means per start, with the delta method.
pub(super) fn ratio_entry(num: &Entry, den: &Entry, factor: f64) -> Entry {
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

pub(super) fn entries(stat: &Statistic, get: &dyn Fn(&str) -> Option<PanelView>) -> Result<Entries> {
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
    let (per_start, estimate) = one.estimates();
    Ok(StatEstimate {
        label: one.label.clone(),
        at: one.d,
        estimate,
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
