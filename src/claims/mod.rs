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

mod entries;
pub mod replicates;
mod rules;

pub use entries::{estimate_of, needs, run_values, states_differ, StatEstimate};

use crate::analysis::verdict::{self, Estimate, Verdict};
use crate::config::{Claim, ClaimRule, FitCentre, Statistic};
use anyhow::Result;
use replicates::ReplicateSet;
use rules::evaluate_inner;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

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

/// One panel's runs behind a claim: those shown stationary in every observable the claim
/// uses, and all of them.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct PanelRuns {
    pub panel: String,
    pub used: usize,
    pub runs: usize,
}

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
    /// The verdict under Holm's correction over the family of simulated claims. Decided over
    /// the whole family, by `check`: verdicts.json holds it; in a panel's copy of its own
    /// claims it is null (no panel sees the family).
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
    /// The same per panel the claim reads, in the claim's panel order.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub runs_by_panel: Vec<PanelRuns>,
    pub t_start_range: Option<[f64; 2]>,
    pub t_end: Option<f64>,
    pub boxes: Vec<usize>,
    /// The box sizes of the claim's panels, in words (filled by `check`).
    #[serde(default)]
    pub box_label: String,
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
        ClaimRule::Near => {
            let u = c.statistic.unit_suffix();
            format!("{paper}{u} (tolerance ± {tol}{u})")
        }
        ClaimRule::NegativeOnlyBeyond => format!("< 0 only from ~{paper} D (>= {} D)", paper - tol),
        ClaimRule::Eliminates => "not > 0, and below the base case".to_string(),
        ClaimRule::GreaterOrNone => "larger than the base case, or beyond range".to_string(),
        ClaimRule::Finite => "finite in every run".to_string(),
        ClaimRule::SignChangeWithin => match &c.statistic {
            Statistic::CrossoverBand { lo, hi, .. } => format!("r < 0 at the top of [{lo}, {hi}] D (+ → − in it)"),
            _ => "a sign change in the band".into(),
        },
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
        runs_by_panel: vec![],
        t_start_range: None,
        t_end: None,
        boxes: vec![],
        box_label: String::new(),
    }
}
