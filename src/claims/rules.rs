//! The claims' decision rules: one function per rule, each deciding a claim's row from its
//! statistic's entries (pooled over the starts where they are shown one state, else each
//! start on its own).

use super::entries::{entries, needs, Entries, Entry};
use super::replicates::RunInfo;
use super::{blank_row, paper_text, PanelRuns, PanelView, VerdictRow};
use crate::analysis::verdict::{self, Decision, Estimate, Verdict};
use crate::config::{Claim, ClaimRule, Statistic};
use crate::summary::StartEstimate;
use anyhow::Result;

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
    let (per, strat) = e.estimates();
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

fn apply(d: Decision, row: &mut VerdictRow) {
    row.verdict = d.verdict;
    row.reason = d.reason;
    row.to_resolve = d.to_resolve;
    row.p_reproduced = d.p_reproduced;
    row.p_contradicted = d.p_contradicted;
    row.runs_needed = d.runs_needed;
}

/// What every rule reads: the claim, its entries and the declared level, margin, paper value
/// and tolerance.
#[derive(Clone, Copy)]
struct Rule<'a> {
    c: &'a Claim,
    es: &'a [Entry],
    split: &'a Option<String>,
    level: f64,
    margin: f64,
    paper: f64,
    tol: f64,
}

pub(super) fn evaluate_inner(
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
        let mut of_panel = PanelRuns { panel: p.to_string(), used: 0, runs: 0 };
        for s in &v.sets {
            of_panel.runs += s.runs.len();
            of_panel.used += s.runs.iter().filter(|r| r.stationary_for(&need)).count();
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
        row.runs += of_panel.runs;
        row.runs_used += of_panel.used;
        row.runs_by_panel.push(of_panel);
    }
    if stat_runs > 0 && excluded == stat_runs {
        row.reason = format!(
            "none of the {stat_runs} runs is shown stationary (each still drifts after its t_start, or its tests could not run)"
        );
        row.to_resolve = Some("longer runs, until the drift tests pass (the drift figure of the scenario)".into());
        return Ok(row);
    }
    let r = Rule { c, es: &es, split, level, margin, paper, tol };
    match c.rule {
        ClaimRule::Positive | ClaimRule::Negative | ClaimRule::Near | ClaimRule::Finite => single(&r, &mut row),
        ClaimRule::SignChangeWithin => sign_change_within(&r, &mut row),
        ClaimRule::AllPositive | ClaimRule::NegativeOnlyBeyond => every_window(&r, &mut row),
        ClaimRule::Eliminates | ClaimRule::GreaterOrNone => against_base(&r, get, excluded, &mut row)?,
    }
    if !notes.is_empty() {
        row.reason = format!("{}; {}", row.reason, notes.join("; "));
    }
    Ok(row)
}

/// A single-estimate rule (positive, negative, near, finite) on the statistic's one entry.
fn single(r: &Rule, row: &mut VerdictRow) {
    let Rule { c, es, split, level, margin, paper, tol } = *r;
    let e = &es[0];
    // r at the largest trusted window: the row's paper value names the window it was read at
    if let (Statistic::RLargest { .. }, Some(d)) = (&c.statistic, e.d) {
        row.paper = format!("r({d} D) {}", row.paper);
    }
    let rule = |x: &Estimate| match c.rule {
        ClaimRule::Positive => verdict::sign_at(x, true, level),
        ClaimRule::Negative => verdict::sign_at(x, false, level),
        ClaimRule::Near => verdict::near_at(x, paper, tol, level),
        _ => finite(x),
    };
    let (d, est, per, agree) = if c.rule == ClaimRule::Finite {
        // decided by the count over every run; its value is the one estimator of the
        // panels (stratified over the starts), so drawn and tabled numbers are one
        let (per, p) = e.estimates();
        (finite(&p), p, per, None)
    } else {
        bracketed(e, split, margin, &rule)
    };
    apply(d, row);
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
            row.estimate.as_ref().and_then(|e| e.mean).map(|m| format!("value {m:.3}")).unwrap_or("no value".into())
        );
        row.to_resolve = Some("independent monolayers (at least 3 fields of view)".into());
    }
}

/// A sign change inside a band: r > 0 at its low edge and < 0 at its high edge, and no
/// significant sign beyond either edge against it.
fn sign_change_within(r: &Rule, row: &mut VerdictRow) {
    let Rule { c, es, split, level, margin, .. } = *r;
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
            format!("the sign change lies outside the band ({} significant): {}", out_hit.join(", "), parts.join("; ")),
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
    apply(Decision { p_reproduced: p_rep, p_contradicted: p_con, ..d }, row);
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

/// A rule over every trusted window: positive at every one, or negative only from a threshold.
fn every_window(r: &Rule, row: &mut VerdictRow) {
    let Rule { c, es, split, level, margin, paper, tol } = *r;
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
    for e in es {
        let beyond = e.d.is_some_and(|d| d >= threshold);
        let k_side = if positive {
            1.0
        } else if beyond {
            k_beyond
        } else {
            1.0
        };
        let (d, est, _, _) = bracketed(e, split, margin, &|x: &Estimate| verdict::sign_at(x, positive, level / k_side));
        let k_con = if positive { k } else { k_below };
        let (dk, _, _, _) = bracketed(e, split, margin, &|x: &Estimate| verdict::sign_at(x, positive, level / k_con));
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
            format!("{what} (Bonferroni over {kk} windows) at {}; {}", contradicted.join(", "), parts.join("; ")),
        )
    } else if positive && open.is_empty() && !reproduced.is_empty() {
        Decision::new(Verdict::Reproduced, format!("> 0 at every trusted window: {}", parts.join("; ")))
    } else if !positive && !reproduced.is_empty() {
        Decision::new(Verdict::Reproduced, format!("< 0 only at {}: {}", reproduced.join(", "), parts.join("; ")))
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
    apply(Decision { p_reproduced: p_rep, p_contradicted: p_con, ..d }, row);
}

/// A comparison with the base case (`versus`): eliminates (not > 0, and below it) or greater
/// (or beyond the searched range).
fn against_base(
    r: &Rule,
    get: &dyn Fn(&str) -> Option<PanelView>,
    excluded: usize,
    row: &mut VerdictRow,
) -> Result<()> {
    let Rule { c, es, split, level, margin, .. } = *r;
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
                Decision::new(Verdict::Reproduced, format!("not > 0 ({}), and below the base case: {dtxt}", s.reason))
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
    let (per, a) = es[0].estimates();
    let agree = (per.len() == 2).then(|| verdict::equivalent(&per[0].estimate, &per[1].estimate, margin)).flatten();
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
    apply(d, row);
    row.estimate = Some(a);
    row.per_start = per;
    row.starts_agree = agree;
    row.halves = halves_of(&es[0]);
    Ok(())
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
