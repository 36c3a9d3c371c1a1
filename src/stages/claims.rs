//! Claims of the paper, decided from the replicate sets of the panels (paper.toml `[claims]`,
//! `episcale check`). A verdict uses only runs whose stationary part passed its drift test, and
//! only their stationary frames. Where a panel has two starts (lattice and random), the two
//! sets must agree before they are pooled: if their intervals of the statistic disagree, the
//! stationary value is only bracketed, and the claim is unresolved unless both starts reach the
//! same verdict on their own.

use super::panel::ReplicateSet;
use crate::analysis::verdict::{self, Decision, Estimate, Verdict};
use crate::config::{Claim, ClaimRule, Statistic};
use anyhow::{anyhow, bail, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// What the verdicts read of a panel.
#[derive(Debug, Clone, Default)]
pub struct PanelView {
    pub sets: Vec<ReplicateSet>,
    /// The panel's key numbers (experimental panels).
    pub key_numbers: serde_json::Value,
}

pub use crate::summary::StartEstimate;

/// A claim's verdict with everything it rests on.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct VerdictRow {
    pub claim: String,
    pub figure: String,
    pub text: String,
    pub statistic: String,
    pub paper: String,
    pub verdict: Verdict,
    pub reason: String,
    pub to_resolve: Option<String>,
    /// The estimate the verdict used (pooled over agreeing starts), 95 % half-width.
    pub estimate: Option<Estimate>,
    pub per_start: Vec<StartEstimate>,
    /// Whether the two starts agree (None: one start, or no interval).
    pub starts_agree: Option<bool>,
    /// Means of the first and second half of the stationary frames (run-length convergence).
    pub halves: Option<[Option<f64>; 2]>,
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

/// Per-replicate values of one entry of a statistic, per start, with halves where known.
struct Entry {
    label: String,
    /// window side (D) for per-window entries
    d: Option<f64>,
    per_set: Vec<(String, Vec<Option<f64>>, Option<Vec<[Option<f64>; 2]>>)>,
}

fn nearest_trusted(s: &ReplicateSet, d: f64) -> Option<usize> {
    (0..s.d.len()).filter(|&i| s.trusted[i]).min_by(|&a, &b| (s.d[a] - d).abs().total_cmp(&(s.d[b] - d).abs()))
}

/// Mask replicates of runs that failed their drift test (None = left out).
fn masked<T: Clone>(s: &ReplicateSet, v: &[Option<T>]) -> Vec<Option<T>> {
    v.iter()
        .enumerate()
        .map(|(i, x)| if s.runs.get(i).is_none_or(|r| r.stationary) { x.clone() } else { None })
        .collect()
}

fn r_entry(s: &ReplicateSet, i: usize) -> (Vec<Option<f64>>, Option<Vec<[Option<f64>; 2]>>) {
    let v: Vec<Option<f64>> = s.r.iter().map(|r| r.get(i).copied().flatten()).collect();
    let h: Vec<[Option<f64>; 2]> =
        s.r_halves.iter().map(|h| [h[0].get(i).copied().flatten(), h[1].get(i).copied().flatten()]).collect();
    (masked(s, &v), Some(h))
}

/// Low-q maximum of the largest box: (bin index into q, per-replicate contrast, per-replicate
/// own-argmax wavelength).
fn sq_peak(s: &ReplicateSet) -> Option<(usize, Vec<Option<f64>>, Vec<Option<f64>>)> {
    let b = s.sq.last()?;
    let allowed: Vec<usize> = (0..b.q.len())
        .filter(|&i| i + 1 > b.unresolved_bins && 2.0 * std::f64::consts::PI / b.q[i] > b.split_diameters)
        .collect();
    if allowed.is_empty() || b.s.is_empty() {
        return None;
    }
    let mean = |i: usize| b.s.iter().map(|r| r[i]).sum::<f64>() / b.s.len() as f64;
    let k = *allowed.iter().max_by(|&&a, &&c| mean(a).total_cmp(&mean(c)))?;
    // prominence on the low-q side: how far S falls from the maximum towards the smallest q
    // of the box (relative: S is in pressure units squared). A peak has S(q -> 0) below it; the
    // transient's monotonic rise towards q -> 0 gives a negative value. (The contrast against
    // the next bins alone cannot see a broad peak: at L = 800 neighbouring bins differ by
    // 2 pi / L and by their noise only.)
    let contrast =
        b.s.iter()
            .map(|r| {
                let low = r[..k].iter().copied().fold(f64::INFINITY, f64::min);
                if k == 0 || !low.is_finite() {
                    return None;
                }
                Some((r[k] - low) / r[k].abs().max(f64::MIN_POSITIVE))
            })
            .collect();
    let own = b
        .s
        .iter()
        .map(|r| allowed.iter().max_by(|&&a, &&c| r[a].total_cmp(&r[c])).map(|&i| 2.0 * std::f64::consts::PI / b.q[i]))
        .collect();
    Some((k, contrast, own))
}

fn entries(stat: &Statistic, get: &dyn Fn(&str) -> Option<PanelView>) -> Result<Vec<Entry>> {
    let view = |p: &str| get(p).ok_or_else(|| anyhow!("panel `{p}` is not available"));
    let one = |label: &str, per_set: Vec<(String, Vec<Option<f64>>, Option<Vec<[Option<f64>; 2]>>)>| {
        vec![Entry { label: label.into(), d: None, per_set }]
    };
    Ok(match stat {
        Statistic::RAt { panel, d } => {
            let v = view(panel)?;
            let mut per = Vec::new();
            let mut at = None;
            for s in &v.sets {
                let i = nearest_trusted(s, *d).ok_or_else(|| anyhow!("`{panel}`: no window with enough windows"))?;
                at = Some(s.d[i]);
                let (x, h) = r_entry(s, i);
                per.push((s.start.clone(), x, h));
            }
            vec![Entry { label: format!("r({} D)", at.unwrap_or(*d)), d: at, per_set: per }]
        }
        Statistic::RLargest { panel } => {
            let v = view(panel)?;
            let mut per = Vec::new();
            let mut at = None;
            for s in &v.sets {
                let i =
                    (0..s.d.len()).rfind(|&i| s.trusted[i]).ok_or_else(|| anyhow!("`{panel}`: no trusted window"))?;
                at = Some(s.d[i]);
                let (x, h) = r_entry(s, i);
                per.push((s.start.clone(), x, h));
            }
            vec![Entry { label: format!("r({} D), largest window", at.unwrap_or(f64::NAN)), d: at, per_set: per }]
        }
        Statistic::RAll { panel } => {
            let v = view(panel)?;
            let s0 = v.sets.first().ok_or_else(|| anyhow!("`{panel}` has no replicates"))?;
            (0..s0.d.len())
                .filter(|&i| s0.trusted[i])
                .map(|i| Entry {
                    label: format!("r({} D)", s0.d[i]),
                    d: Some(s0.d[i]),
                    per_set: v
                        .sets
                        .iter()
                        .map(|s| {
                            let (x, h) = r_entry(s, i);
                            (s.start.clone(), x, h)
                        })
                        .collect(),
                })
                .collect()
        }
        Statistic::Crossover { panel } => {
            let v = view(panel)?;
            one("crossover d*", v.sets.iter().map(|s| (s.start.clone(), masked(s, &s.crossover), None)).collect())
        }
        Statistic::Segregation { panel } => {
            let v = view(panel)?;
            one(
                "segregation length",
                v.sets
                    .iter()
                    .map(|s| (s.start.clone(), masked(s, &s.segregation), Some(s.segregation_halves.clone())))
                    .collect(),
            )
        }
        Statistic::SegregationMinusCrossover { gr_panel, wincorr_panel } => {
            let (g, w) = (view(gr_panel)?, view(wincorr_panel)?);
            let mut per = Vec::new();
            for (a, b) in g.sets.iter().zip(&w.sets) {
                if a.segregation.len() != b.crossover.len() {
                    bail!("`{gr_panel}` and `{wincorr_panel}` do not share their runs");
                }
                let sa = masked(a, &a.segregation);
                let cb = masked(b, &b.crossover);
                per.push((a.start.clone(), sa.iter().zip(&cb).map(|(x, y)| Some((*x)? - (*y)?)).collect(), None));
            }
            one("segregation - crossover", per)
        }
        Statistic::SqPeakContrast { panel } | Statistic::SqPeakWavelength { panel } => {
            let v = view(panel)?;
            let contrast = matches!(stat, Statistic::SqPeakContrast { .. });
            let mut per = Vec::new();
            for s in &v.sets {
                let (_, c, w) = sq_peak(s).ok_or_else(|| anyhow!("`{panel}`: no S(q) bins to search"))?;
                let ok = s.sq.last().map(|b| b.stationary.clone()).unwrap_or_default();
                let keep = |v: Vec<Option<f64>>| -> Vec<Option<f64>> {
                    v.into_iter()
                        .enumerate()
                        .map(|(i, x)| if ok.get(i).copied().unwrap_or(true) { x } else { None })
                        .collect()
                };
                per.push((s.start.clone(), keep(if contrast { c } else { w }), None));
            }
            one(if contrast { "S(q) peak contrast" } else { "S(q) low-q wavelength" }, per)
        }
        Statistic::ExpKeyNumber { panel, quantity } => {
            let v = view(panel)?;
            let x = v.key_numbers[quantity.as_str()]["value"].as_f64();
            if v.key_numbers.get(quantity.as_str()).is_none() {
                bail!("`{panel}` has no key number `{quantity}`");
            }
            one(quantity, vec![("one field of view".into(), vec![x], None)])
        }
    })
}

fn pooled(e: &Entry) -> Estimate {
    let all: Vec<Option<f64>> = e.per_set.iter().flat_map(|s| s.1.clone()).collect();
    Estimate::of(&all)
}

/// Whether the two starts of a panel reach different states: their runs' stationary mean
/// speed or mean area disagree (95 % Welch interval of the difference excludes 0). Then the
/// replicates of the two starts are not draws of one stationary state, and no claim may pool
/// them. Returns the disagreement in words.
pub fn states_differ(v: &PanelView) -> Option<String> {
    if v.sets.len() != 2 {
        return None;
    }
    for obs in ["mean_speed", "mean_area_ratio"] {
        let est = |s: &ReplicateSet| {
            Estimate::of(&s.runs.iter().filter(|r| r.stationary).map(|r| r.means.get(obs).copied()).collect::<Vec<_>>())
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

/// Decide one entry with a single-estimate rule, bracketing over starts.
/// `split`: the panels' starts reach different states (never pool them).
fn bracketed(
    e: &Entry,
    split: &Option<String>,
    rule: &dyn Fn(&Estimate) -> Decision,
) -> (Decision, Estimate, Vec<StartEstimate>, Option<bool>) {
    let per: Vec<StartEstimate> =
        e.per_set.iter().map(|s| StartEstimate { start: s.0.clone(), estimate: Estimate::of(&s.1) }).collect();
    let mut agree = if per.len() == 2 { verdict::consistent(&per[0].estimate, &per[1].estimate) } else { None };
    let mut split = split.clone();
    if per.len() == 2 && agree.is_none() && per.iter().any(|p| p.estimate.n < 2) {
        // the starts cannot be compared: never pool them unseen
        split = Some(format!(
            "the starts cannot be compared ({} and {} run(s) with a value)",
            per[0].estimate.n, per[1].estimate.n
        ));
    }
    if split.is_some() && per.len() == 2 {
        agree = Some(false);
    }
    if agree == Some(false) {
        let d: Vec<Decision> = per.iter().map(|p| rule(&p.estimate)).collect();
        let desc = per
            .iter()
            .map(|p| {
                format!(
                    "{} {:.3} ± {:.3}",
                    p.start,
                    p.estimate.mean.unwrap_or(f64::NAN),
                    p.estimate.half_width.unwrap_or(f64::NAN)
                )
            })
            .collect::<Vec<_>>()
            .join(" vs ");
        let dec = if d[0].verdict == d[1].verdict && d[0].verdict != Verdict::Unresolved {
            Decision {
                verdict: d[0].verdict,
                reason: format!("both starts on their own ({desc}): {}", d[0].reason),
                to_resolve: None,
            }
        } else {
            Decision {
                verdict: Verdict::Unresolved,
                reason: match &split {
                    Some(w) => format!("{w}; per start: {desc}"),
                    None => format!("the starts disagree ({desc}): the stationary value is only bracketed"),
                },
                to_resolve: Some("longer runs (or a larger t_min) until the two starts agree".into()),
            }
        };
        return (dec, pooled(e), per, agree);
    }
    let p = pooled(e);
    (rule(&p), p, per, agree)
}

fn halves_of(e: &Entry) -> Option<[Option<f64>; 2]> {
    let mut h: [Vec<Option<f64>>; 2] = Default::default();
    for s in &e.per_set {
        let hs = s.2.as_ref()?;
        for (i, x) in hs.iter().enumerate() {
            // a replicate left out (not stationary) is left out of the halves too
            if s.1.get(i).is_some_and(|v| v.is_some()) {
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
        Statistic::Crossover { panel } => format!("{panel}: crossover d*"),
        Statistic::Segregation { panel } => format!("{panel}: segregation length"),
        Statistic::SegregationMinusCrossover { gr_panel, wincorr_panel } => {
            format!("{gr_panel} segregation - {wincorr_panel} crossover")
        }
        Statistic::SqPeakContrast { panel } => format!("{panel}: S(q) low-q peak contrast"),
        Statistic::SqPeakWavelength { panel } => format!("{panel}: S(q) low-q wavelength"),
        Statistic::ExpKeyNumber { panel, quantity } => format!("{panel}: {quantity}"),
    }
}

/// Evaluate one claim (without its `requires`).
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

fn evaluate_inner(
    name: &str,
    c: &Claim,
    get: &dyn Fn(&str) -> Option<PanelView>,
    split: &Option<String>,
) -> Result<VerdictRow> {
    let es = entries(&c.statistic, get)?;
    let paper = c.paper.unwrap_or(f64::NAN);
    let tol = c.tolerance.unwrap_or(0.0);
    let paper_txt = match c.rule {
        ClaimRule::Positive => "> 0".to_string(),
        ClaimRule::Negative => "< 0".to_string(),
        ClaimRule::AllPositive => "> 0 at every window".to_string(),
        ClaimRule::Near => format!("{paper} ± {tol}"),
        ClaimRule::NegativeOnlyBeyond => format!("< 0 only from ~{paper} (>= {})", paper - tol),
        ClaimRule::Eliminates => "not > 0, and below the base case".to_string(),
        ClaimRule::GreaterOrNone => "larger than the base case, or beyond range".to_string(),
        ClaimRule::Finite => "finite in every run".to_string(),
    };
    let mut row = blank_row(name, c, paper_txt);
    // runs behind it; those of the statistic's own panels that failed their drift test
    let own = c.statistic.panels();
    let (mut stat_runs, mut excluded) = (0, 0);
    for p in c.panels() {
        let Some(v) = get(p) else { continue };
        for s in &v.sets {
            row.runs += s.runs.len();
            row.runs_used += s.runs.iter().filter(|r| r.stationary).count();
            if own.contains(&p) {
                stat_runs += s.runs.len();
                excluded += s.runs.iter().filter(|r| !r.stationary).count();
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
        row.reason =
            format!("none of the {stat_runs} runs reached a stationary state (each still drifts after its t_start)");
        row.to_resolve = Some("longer runs, until the drift tests pass (the drift figure of the scenario)".into());
        return Ok(row);
    }
    let single = |d: Decision, e: Estimate, per: Vec<StartEstimate>, agree: Option<bool>, row: &mut VerdictRow| {
        row.verdict = d.verdict;
        row.reason = d.reason;
        row.to_resolve = d.to_resolve;
        row.estimate = Some(e);
        row.per_start = per;
        row.starts_agree = agree;
    };
    match c.rule {
        ClaimRule::Positive | ClaimRule::Negative | ClaimRule::Near | ClaimRule::Finite => {
            let e = &es[0];
            let rule = |x: &Estimate| match c.rule {
                ClaimRule::Positive => verdict::sign(x, true),
                ClaimRule::Negative => verdict::sign(x, false),
                ClaimRule::Near => verdict::near(x, paper, tol),
                _ => finite(x),
            };
            let (d, est, per, agree) = if c.rule == ClaimRule::Finite {
                let p = pooled(e);
                (finite(&p), p, vec![], None)
            } else {
                bracketed(e, split, &rule)
            };
            single(d, est, per, agree, &mut row);
            row.halves = halves_of(e);
            if matches!(c.statistic, Statistic::ExpKeyNumber { .. }) {
                row.verdict = Verdict::Unresolved;
                row.reason = format!(
                    "one field of view of another monolayer than the paper's: no independent replicates ({})",
                    row.estimate
                        .as_ref()
                        .and_then(|e| e.mean)
                        .map(|m| format!("value {m:.2}"))
                        .unwrap_or("no value".into())
                );
                row.to_resolve = Some("independent monolayers (at least 3 fields of view)".into());
            }
        }
        ClaimRule::AllPositive | ClaimRule::NegativeOnlyBeyond => {
            let mut parts = Vec::new();
            let mut contradicted = Vec::new();
            let mut reproduced = Vec::new();
            let mut open = Vec::new();
            let threshold = paper - tol;
            for e in &es {
                let positive = c.rule == ClaimRule::AllPositive;
                let (d, est, _, _) = bracketed(e, split, &|x: &Estimate| verdict::sign(x, positive));
                parts.push(format!(
                    "{} {:.3} ± {:.3}",
                    e.label,
                    est.mean.unwrap_or(f64::NAN),
                    est.half_width.unwrap_or(f64::NAN)
                ));
                let beyond = e.d.is_some_and(|d| d >= threshold);
                match (c.rule, d.verdict) {
                    (ClaimRule::AllPositive, Verdict::Reproduced) => reproduced.push(e.label.clone()),
                    (ClaimRule::AllPositive, Verdict::Contradicted) => contradicted.push(e.label.clone()),
                    (ClaimRule::NegativeOnlyBeyond, Verdict::Reproduced) if !beyond => {
                        contradicted.push(e.label.clone())
                    }
                    (ClaimRule::NegativeOnlyBeyond, Verdict::Reproduced) => reproduced.push(e.label.clone()),
                    _ => open.push(e.label.clone()),
                }
            }
            let largest = es.iter().filter_map(|e| e.d).fold(f64::NAN, f64::max);
            (row.verdict, row.reason, row.to_resolve) = if !contradicted.is_empty() {
                let what = if c.rule == ClaimRule::AllPositive {
                    "significantly < 0"
                } else {
                    "significantly < 0 below the threshold"
                };
                (Verdict::Contradicted, format!("{what} at {}; {}", contradicted.join(", "), parts.join("; ")), None)
            } else if c.rule == ClaimRule::AllPositive && open.is_empty() && !reproduced.is_empty() {
                (Verdict::Reproduced, format!("> 0 at every trusted window: {}", parts.join("; ")), None)
            } else if c.rule == ClaimRule::NegativeOnlyBeyond && !reproduced.is_empty() {
                (Verdict::Reproduced, format!("< 0 only at {}: {}", reproduced.join(", "), parts.join("; ")), None)
            } else {
                let resolve = if c.rule == ClaimRule::NegativeOnlyBeyond && !(largest >= threshold) {
                    format!(
                        "windows of at least {threshold} D (largest trusted here {largest} D): a box of at least {:.0} D for 16 windows",
                        4.0 * threshold
                    )
                } else {
                    format!("more replicates at {}", open.join(", "))
                };
                (
                    Verdict::Unresolved,
                    format!("not significant at {}: {}", open.join(", "), parts.join("; ")),
                    Some(resolve),
                )
            };
        }
        ClaimRule::Eliminates | ClaimRule::GreaterOrNone => {
            let vs = entries(c.versus.as_ref().unwrap(), get)?;
            let b = pooled(&vs[0]);
            let decide = |a: &Estimate| -> Decision {
                let diff = verdict::difference(a, &b);
                let dtxt = diff
                    .map(|(d, lo, hi)| format!("difference {d:.3} [{lo:.3}, {hi:.3}]"))
                    .unwrap_or("no difference interval".into());
                if c.rule == ClaimRule::Eliminates {
                    let s = verdict::sign(a, true);
                    if s.verdict == Verdict::Reproduced {
                        Decision {
                            verdict: Verdict::Contradicted,
                            reason: format!("still > 0: {}; {dtxt}", s.reason),
                            to_resolve: None,
                        }
                    } else if diff.is_some_and(|x| x.2 < 0.0) {
                        Decision {
                            verdict: Verdict::Reproduced,
                            reason: format!("not > 0 ({}), and below the base case: {dtxt}", s.reason),
                            to_resolve: None,
                        }
                    } else {
                        Decision {
                            verdict: Verdict::Unresolved,
                            reason: format!("not significantly below the base case: {dtxt}"),
                            to_resolve: Some("more replicates of both cases".into()),
                        }
                    }
                } else if a.n == 0 && a.missing > 0 && excluded == 0 {
                    Decision {
                        verdict: Verdict::Reproduced,
                        reason: "beyond the searched range in every run".into(),
                        to_resolve: None,
                    }
                } else if diff.is_some_and(|x| x.1 > 0.0) {
                    Decision {
                        verdict: Verdict::Reproduced,
                        reason: format!("larger than the base case: {dtxt}"),
                        to_resolve: None,
                    }
                } else if diff.is_some_and(|x| x.2 < 0.0) {
                    Decision {
                        verdict: Verdict::Contradicted,
                        reason: format!("smaller than the base case: {dtxt}"),
                        to_resolve: None,
                    }
                } else {
                    Decision {
                        verdict: Verdict::Unresolved,
                        reason: format!("not significantly different from the base case: {dtxt}"),
                        to_resolve: Some("more replicates of both cases".into()),
                    }
                }
            };
            let a = pooled(&es[0]);
            let per: Vec<StartEstimate> = es[0]
                .per_set
                .iter()
                .map(|s| StartEstimate { start: s.0.clone(), estimate: Estimate::of(&s.1) })
                .collect();
            let d = if split.is_some() && per.len() == 2 {
                // the starts reach different states: each must decide the same on its own
                let (d0, d1) = (decide(&per[0].estimate), decide(&per[1].estimate));
                if d0.verdict == d1.verdict {
                    Decision {
                        verdict: d0.verdict,
                        reason: format!("each start on its own: {}; {}", d0.reason, d1.reason),
                        to_resolve: None,
                    }
                } else {
                    Decision {
                        verdict: Verdict::Unresolved,
                        reason: format!(
                            "the starts decide differently: {} {}; {} {}",
                            per[0].start, d0.reason, per[1].start, d1.reason
                        ),
                        to_resolve: Some("runs long enough for both starts to reach one state".into()),
                    }
                }
            } else {
                decide(&a)
            };
            single(d, a, per, None, &mut row);
            row.halves = halves_of(&es[0]);
        }
    }
    Ok(row)
}

fn finite(e: &Estimate) -> Decision {
    if e.n > 0 && e.missing == 0 {
        Decision { verdict: Verdict::Reproduced, reason: format!("in all {} runs", e.n), to_resolve: None }
    } else if e.n == 0 {
        Decision { verdict: Verdict::Contradicted, reason: format!("in none of {} runs", e.missing), to_resolve: None }
    } else {
        Decision {
            verdict: Verdict::Unresolved,
            reason: format!("in {} of {} runs", e.n, e.n + e.missing),
            to_resolve: Some("a larger r_max or more replicates".into()),
        }
    }
}

/// Evaluate every claim whose panels `get` knows, then apply `requires`. Claims whose panels
/// are not all known are left out; a statistic that cannot be computed is an error row
/// (verdict unresolved, reason names the failure) and reported by `failures`.
pub fn evaluate_all(claims: &BTreeMap<String, Claim>, get: &dyn Fn(&str) -> Option<PanelView>) -> Vec<VerdictRow> {
    let mut rows: BTreeMap<String, VerdictRow> = BTreeMap::new();
    for (name, c) in claims {
        if c.panels().iter().any(|p| get(p).is_none()) {
            continue;
        }
        match evaluate(name, c, get) {
            Ok(r) => {
                rows.insert(name.clone(), r);
            }
            Err(e) => {
                rows.insert(name.clone(), failed_row(name, c, &e.to_string()));
            }
        }
    }
    let snapshot = rows.clone();
    for (name, c) in claims {
        let Some(row) = rows.get_mut(name) else { continue };
        for r in &c.requires {
            let Some(req) = snapshot.get(r) else { continue };
            match (req.verdict, row.verdict) {
                (Verdict::Contradicted, v) if v != Verdict::Contradicted => {
                    row.verdict = Verdict::Contradicted;
                    row.reason = format!("`{r}` is contradicted, so there is no such sign change; {}", row.reason);
                }
                (Verdict::Unresolved, Verdict::Reproduced) => {
                    row.verdict = Verdict::Unresolved;
                    row.reason = format!("`{r}` is unresolved (the sign change is not significant); {}", row.reason);
                    row.to_resolve = req.to_resolve.clone();
                }
                _ => {}
            }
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
        paper,
        verdict: Verdict::Unresolved,
        reason: String::new(),
        to_resolve: None,
        estimate: None,
        per_start: vec![],
        starts_agree: None,
        halves: None,
        runs_used: 0,
        runs: 0,
        t_start_range: None,
        t_end: None,
        boxes: vec![],
        box_label: String::new(),
    }
}
