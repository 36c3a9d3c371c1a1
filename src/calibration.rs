//! Every claim rule calibrated against its null, by Monte Carlo on synthetic inputs (seconds,
//! no simulation): the rate at which the declared claim of paper.toml says `reproduced` (and
//! `contradicted`) when its null holds, and how often it says `reproduced` under a stated
//! alternative. The synthetic inputs go through the same code as the real ones
//! (`claims::evaluate` with the claim as declared), with the verdict preset's shape: two
//! starts of three runs each, each r(d) panel's own trusted windows (from paper.toml's box and
//! `analysis.wincorr`), the L = 800 S(q) bins, g(r) of labelled point sets.
//!
//! The nulls: independent noise of zero mean for signs and crossovers (and a crossover at the
//! band's edge); a value at the band's edge for equivalence; labels shuffled over the points
//! for the g(r) depletion (and for the `finite` rule it replaced); a flat and an
//! Ornstein-Zernike S(q) for the low-q peak (and for the contrast it replaced). A rule whose
//! false-positive rate exceeds its level by more than three binomial standard errors fails its
//! calibration; `tests/suite/calibration.rs` holds every current rule to that.

use crate::analysis::rdf::Rdf;
use crate::analysis::verdict::{self, Verdict};
use crate::claims::replicates::{ReplicateSet, RunInfo, SqReplicates};
use crate::claims::{evaluate, PanelView};
use crate::config::{Claim, ClaimRule, Config, PanelKind, Statistic};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::f64::consts::PI;

/// One row of the calibration table.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct CalibrationRow {
    /// The claim of paper.toml whose rule and statistic were calibrated (or the family rule).
    pub claim: String,
    pub rule: String,
    /// Whether the claim uses this statistic now (false: a revised one, kept for the record).
    pub current: bool,
    pub null: String,
    pub draws: usize,
    /// The verdict that the null should rarely give, and its nominal rate (one side of the
    /// two-sided level).
    pub false_verdict: Verdict,
    pub nominal: f64,
    pub false_positive: f64,
    pub alternative: String,
    /// How often the alternative is reproduced (None: no alternative drawn).
    pub power: Option<f64>,
    /// Draws on which the claim could not be evaluated (any fails the row).
    #[serde(default)]
    pub errors: usize,
    /// false_positive <= nominal + 3 binomial standard errors, and no estimator failure.
    pub calibrated: bool,
}

const STARTS: [&str; 2] = ["lattice", "random"];
const RUNS: usize = 3;

use crate::model::init::normal;

/// Gamma(shape, 1) by Marsaglia and Tsang (shape >= 1).
fn gamma(rng: &mut Pcg64, shape: f64) -> f64 {
    let d = shape - 1.0 / 3.0;
    let c = 1.0 / (9.0 * d).sqrt();
    loop {
        let x = normal(rng);
        let v = (1.0 + c * x).powi(3);
        if v <= 0.0 {
            continue;
        }
        let u: f64 = rng.random();
        if u.ln() < 0.5 * x * x + d - d * v + d * v.ln() {
            return d * v;
        }
    }
}

fn run_info(k: usize) -> RunInfo {
    RunInfo {
        role: format!("stationary/seed{k}"),
        t_start: 500.0,
        frames_used: 300,
        frames: 400,
        t_end: 2000.0,
        stationary: true,
        reasons: vec![],
        means: BTreeMap::new(),
        failed: BTreeMap::new(),
    }
}

/// The trusted window sides (D) of every r(d) panel as its analysis lays them out: the
/// divisors of L between `analysis.wincorr.d_min` and `d_max` with at least `min_windows`
/// windows a frame, or the sliding windows' sides (what the panel's rules read, so that the
/// calibrated rule is the applied one).
pub fn windows(c: &Config) -> BTreeMap<String, Vec<f64>> {
    let w = &c.analysis.wincorr;
    let dia = 2.0 * c.model.radius;
    c.panels
        .iter()
        .filter(|(_, p)| p.kind == PanelKind::Wincorr)
        .filter_map(|(name, p)| {
            let l = c.numerics_of(p.scenario.as_deref()?, &p.numerics).box_size;
            if let Some(sl) = &w.sliding {
                // sliding squares: a window at every node of the stride's grid, every side
                let g = (l as f64 / (sl.stride * dia)).round() as usize;
                return Some((name.clone(), if g * g >= w.min_windows { sl.sizes.clone() } else { vec![] }));
            }
            let sides = crate::analysis::wincorr::divisors(l, w.d_min * dia, w.d_max * dia)
                .into_iter()
                .filter(|&s| (l / s) * (l / s) >= w.min_windows)
                .map(|s| s as f64 / dia)
                .collect();
            Some((name.clone(), sides))
        })
        .collect()
}

/// Wincorr sets on the window sides `windows` (D) whose r at window d is mean(d) + sd N(0, 1)
/// per run, per start (`offset` added to the second start).
fn wincorr_sets(
    rng: &mut Pcg64,
    windows: &[f64],
    mean: &dyn Fn(f64) -> f64,
    sd: f64,
    offset: f64,
) -> Vec<ReplicateSet> {
    STARTS
        .iter()
        .enumerate()
        .map(|(k, start)| {
            let mut s = ReplicateSet {
                start: start.to_string(),
                d: windows.to_vec(),
                trusted: vec![true; windows.len()],
                ..Default::default()
            };
            for j in 0..RUNS {
                let r: Vec<Option<f64>> =
                    windows.iter().map(|&d| Some(mean(d) + k as f64 * offset + sd * normal(rng))).collect();
                let rr: Vec<f64> = r.iter().map(|v| v.unwrap()).collect();
                s.crossover.push(crate::analysis::wincorr::crossover(windows, &rr));
                s.r_halves.push([r.clone(), r.clone()]);
                s.r.push(r);
                s.runs.push(run_info(j));
            }
            s
        })
        .collect()
}

/// g(r) sets whose segregation length (D) is value + sd N(0, 1) per run (`offset` on the
/// second start); no curves (the rule is what is calibrated, not the crossing's estimator).
fn value_sets(rng: &mut Pcg64, value: f64, sd: f64, offset: f64) -> Vec<ReplicateSet> {
    STARTS
        .iter()
        .enumerate()
        .map(|(k, start)| {
            let mut s = ReplicateSet { start: start.to_string(), ..Default::default() };
            for j in 0..RUNS {
                let v = value + k as f64 * offset + sd * normal(rng);
                s.segregation.push(Some(v));
                s.segregation_halves.push([Some(v), Some(v)]);
                s.spacing_area.push(Some(1.0));
                s.runs.push(run_info(j));
            }
            s
        })
        .collect()
}

/// Labelled point sets: n points of a jittered triangular lattice in an l x l box (spacing
/// about 0.845 D, the verdict preset's at packing 1.4, D = 16), labelled by quartiles of a
/// field: `domain` > 0 draws a random field of that wavelength (D) whose quartiles segregate;
/// 0 gives independent (shuffled) labels.
fn labelled_frame(rng: &mut Pcg64, l: f64, domain: f64) -> (Vec<(f64, f64)>, Vec<i8>) {
    let d = 16.0;
    let a = 0.845 * d * (2.0f64 / 3.0f64.sqrt()).sqrt();
    let (nx, ny) = ((l / a).round() as usize, (l / (a * 3.0f64.sqrt() / 2.0)).round() as usize);
    let (ax, ay) = (l / nx as f64, l / ny as f64);
    let mut pts = Vec::with_capacity(nx * ny);
    for j in 0..ny {
        for i in 0..nx {
            let x = (i as f64 + 0.5 * (j % 2) as f64) * ax + 0.15 * ax * normal(rng);
            let y = j as f64 * ay + 0.15 * ay * normal(rng);
            pts.push((x.rem_euclid(l), y.rem_euclid(l)));
        }
    }
    let values: Vec<f64> = if domain > 0.0 {
        // a sum of plane waves of |k| = 2 pi / (domain D) with random directions and phases
        let waves: Vec<(f64, f64, f64)> = (0..8)
            .map(|_| {
                let th: f64 = 2.0 * PI * rng.random::<f64>();
                // the nearest wave vector the periodic box allows
                let k = 2.0 * PI / (domain * d);
                let (kx, ky) = ((k * th.cos() * l / (2.0 * PI)).round(), (k * th.sin() * l / (2.0 * PI)).round());
                (2.0 * PI * kx / l, 2.0 * PI * ky / l, 2.0 * PI * rng.random::<f64>())
            })
            .collect();
        pts.iter()
            .map(|(x, y)| {
                waves.iter().map(|(kx, ky, ph)| (kx * x + ky * y + ph).cos()).sum::<f64>() + 0.5 * normal(rng)
            })
            .collect()
    } else {
        pts.iter().map(|_| rng.random::<f64>()).collect()
    };
    (pts, crate::analysis::pressure::labels(&values, 0.25, 0.25))
}

/// g(r) sets of labelled point sets (curves in D, dr = 0.1 D, to 2 D), `frames` frames a run.
fn gr_sets(rng: &mut Pcg64, domain: f64, frames: usize) -> Vec<ReplicateSet> {
    let (l, d) = (200.0, 16.0);
    STARTS
        .iter()
        .map(|start| {
            let mut s =
                ReplicateSet { start: start.to_string(), r_excl: Some(1.0), r_max: Some(2.0), ..Default::default() };
            for j in 0..RUNS {
                let mut g = Rdf::new(l, 2.0 * d, 0.1 * d);
                for _ in 0..frames {
                    let (p, lab) = labelled_frame(rng, l, domain);
                    g.add_frame(&p, &lab);
                }
                s.gr_r = g.r_center().iter().map(|r| r / d).collect();
                let hl = g.g_hl();
                s.segregation.push(crate::analysis::rdf::segregation_length(&s.gr_r, &hl, 0.1, 1.0).map(|x| x.1));
                s.segregation_halves.push([None, None]);
                s.g_hl.push(hl);
                s.g_all.push(g.g_all());
                s.spacing_area.push(Some(0.845));
                s.runs.push(run_info(j));
            }
            s
        })
        .collect()
}

/// The verdict preset's S(q) bins at L = 800 (50 D): q_n = 2 pi n / 50 rad/D up to the
/// single-cell scale, with about pi n independent modes each.
fn sq_bins() -> (Vec<f64>, Vec<f64>) {
    let lbox = 50.0;
    let n_max = 100;
    let q = (1..=n_max).map(|n| 2.0 * PI * n as f64 / lbox).collect();
    let modes = (1..=n_max).map(|n| (PI * n as f64).round().max(1.0)).collect();
    (q, modes)
}

/// S(q) sets: each run's S(q_n) = shape(lambda_n) x Gamma(m k, 1) / (m k) for m modes and
/// k independent snapshots (5: the verdict preset's 10-19 snapshots, 100 tau apart, are not
/// independent at low q).
fn sq_sets(rng: &mut Pcg64, shape: &dyn Fn(f64) -> f64) -> Vec<ReplicateSet> {
    let (q, modes) = sq_bins();
    let k = 5.0;
    STARTS
        .iter()
        .map(|start| {
            let s_runs: Vec<Vec<f64>> = (0..RUNS)
                .map(|_| {
                    q.iter().zip(&modes).map(|(qq, m)| shape(2.0 * PI / qq) * gamma(rng, m * k) / (m * k)).collect()
                })
                .collect();
            ReplicateSet {
                start: start.to_string(),
                runs: (0..RUNS).map(run_info).collect(),
                sq: vec![SqReplicates {
                    box_size: 800,
                    q: q.clone(),
                    s: s_runs,
                    t_start: vec![500.0; RUNS],
                    snapshots: vec![15; RUNS],
                    stationary: vec![true; RUNS],
                    split_diameters: 2.0,
                    unresolved_bins: 2,
                }],
                ..Default::default()
            }
        })
        .collect()
}

/// A flat spectrum, an Ornstein-Zernike one (monotonic, correlation length 3 D), and a peak
/// at 7 D over a flat background (the alternative).
fn flat(_: f64) -> f64 {
    1.0
}
fn ornstein_zernike(lambda: f64) -> f64 {
    let q = 2.0 * PI / lambda;
    1.0 / (1.0 + (3.0 * q).powi(2))
}
fn peak_at(center: f64) -> impl Fn(f64) -> f64 {
    move |lambda: f64| 1.0 + 2.0 * (-(lambda / center).ln().powi(2) / (2.0 * 0.25f64.powi(2))).exp()
}
/// A peak at one diameter over a flat background.
fn cell_peak(lambda: f64) -> f64 {
    1.0 + 2.0 * (-(lambda.ln()).powi(2) / (2.0 * 0.12f64.powi(2))).exp()
}

/// The share of draws in which `claim` (on panel data from `make`) reaches `v`, and how many
/// draws the claim could not be evaluated on (an estimator failure: the row then fails).
fn rate(
    claim: &Claim,
    draws: usize,
    seed: u64,
    v: Verdict,
    make: &mut dyn FnMut(&mut Pcg64) -> Vec<(String, Vec<ReplicateSet>)>,
) -> (f64, usize) {
    let mut rng = Pcg64::seed_from_u64(seed);
    let (mut hits, mut errors) = (0, 0);
    let mut bare = claim.clone();
    bare.alternatives.clear();
    bare.revisions.clear();
    bare.requires.clear();
    for _ in 0..draws {
        let panels: BTreeMap<String, PanelView> =
            make(&mut rng).into_iter().map(|(p, sets)| (p, PanelView::of_sets(sets))).collect();
        match evaluate("calibration", &bare, &|p: &str| panels.get(p).cloned()) {
            Ok(r) if r.verdict == v => hits += 1,
            Ok(r) if r.reason.starts_with("estimator failure") => errors += 1,
            Ok(_) => {}
            Err(_) => errors += 1,
        }
    }
    (hits as f64 / draws as f64, errors)
}

#[allow(clippy::too_many_arguments)]
fn row(
    claim: &str,
    c: &Claim,
    current: bool,
    null: &str,
    draws: usize,
    false_verdict: Verdict,
    fp: (f64, usize),
    alternative: &str,
    power: Option<(f64, usize)>,
) -> CalibrationRow {
    let nominal = c.level / 2.0;
    let se = (nominal * (1.0 - nominal) / draws as f64).sqrt();
    let errors = fp.1 + power.map(|p| p.1).unwrap_or(0);
    CalibrationRow {
        claim: claim.into(),
        rule: format!("{:?}", c.rule).to_lowercase(),
        current,
        null: null.into(),
        draws,
        false_verdict,
        nominal,
        false_positive: fp.0,
        alternative: alternative.into(),
        power: power.map(|p| p.0),
        errors,
        calibrated: fp.0 <= nominal + 3.0 * se && errors == 0,
    }
}

/// The calibration table of the declared claims (`draws` Monte Carlo draws per row; the
/// g(r) rows use half of them, each draw being a point-set g(r)); `windows`: each r(d) panel's
/// trusted window sides (D), from [`windows`].
pub fn table(
    claims: &BTreeMap<String, Claim>,
    windows: &BTreeMap<String, Vec<f64>>,
    draws: usize,
    seed: u64,
) -> Vec<CalibrationRow> {
    let mut out = Vec::new();
    let mut seed = seed;
    for (name, c) in claims {
        // the statistic as declared, and any revised ones
        let readings = std::iter::once((c.statistic.clone(), c.rule, true))
            .chain(c.revisions.iter().map(|r| (r.statistic.clone(), r.rule, false)));
        for (stat, rule, current) in readings {
            let mut cc = c.clone();
            cc.statistic = stat.clone();
            cc.rule = rule;
            Reading { name, claim: c, cc, current, windows, draws, seed: &mut seed, out: &mut out }.rows(&stat, rule);
        }
    }
    seed += 1;
    out.push(family_row(claims, draws, seed));
    out
}

/// A claim whose current rule fails its calibration (its false-positive rate above nominal +
/// 3 binomial SE, or an estimator failure on synthetic data) is unresolved, whatever its data
/// say: the rule's level is not what it declares.
pub fn apply(r: &mut crate::claims::VerdictRow, cal: &[CalibrationRow]) {
    let Some(bad) = cal.iter().find(|c| c.claim == r.claim && c.current && !c.calibrated) else { return };
    let why = format!(
        "its rule fails its calibration ({} under '{}': {:.3} against a nominal {:.3}, {} estimator failures)",
        bad.false_verdict.as_str(),
        bad.null,
        bad.false_positive,
        bad.nominal,
        bad.errors
    );
    if r.verdict != Verdict::Unresolved {
        r.reason = format!("{why}; the data alone would say {}: {}", r.verdict.as_str(), r.reason);
        r.verdict = Verdict::Unresolved;
    } else {
        r.reason = format!("{why}; {}", r.reason);
    }
    if r.holm.is_some() {
        r.holm = Some(Verdict::Unresolved);
    }
}

/// One panel's replicate sets, as a Monte Carlo draw hands them to the claim.
fn one(panel: &str, sets: Vec<ReplicateSet>) -> Vec<(String, Vec<ReplicateSet>)> {
    vec![(panel.to_string(), sets)]
}

/// The rows of one reading of a claim (its statistic as declared, or a revision): each Monte
/// Carlo rate draws from the next seed of the table's sequence.
struct Reading<'a> {
    name: &'a str,
    /// The claim as declared (its paper value, tolerance, margin and comparison).
    claim: &'a Claim,
    /// The claim with this reading's statistic and rule.
    cc: Claim,
    current: bool,
    /// Each r(d) panel's trusted window sides (D).
    windows: &'a BTreeMap<String, Vec<f64>>,
    draws: usize,
    seed: &'a mut u64,
    out: &'a mut Vec<CalibrationRow>,
}

impl Reading<'_> {
    /// The trusted window sides (D) of r(d) panel `panel` (none: not an r(d) panel).
    fn windows_of(&self, panel: &str) -> Vec<f64> {
        self.windows.get(panel).cloned().unwrap_or_default()
    }
    fn next(&mut self) -> u64 {
        *self.seed += 1;
        *self.seed
    }
    /// The rate of verdict `v` (and of estimator failures) over `n` draws of `make`.
    fn rate(
        &mut self,
        n: usize,
        v: Verdict,
        make: &mut dyn FnMut(&mut Pcg64) -> Vec<(String, Vec<ReplicateSet>)>,
    ) -> (f64, usize) {
        let seed = self.next();
        rate(&self.cc, n, seed, v, make)
    }
    /// One row: verdict `v` at rate `fp` under `null` over `n` draws, with its power under
    /// `alternative`.
    fn push(
        &mut self,
        null: &str,
        n: usize,
        v: Verdict,
        fp: (f64, usize),
        alternative: &str,
        power: Option<(f64, usize)>,
    ) -> &mut CalibrationRow {
        self.out.push(row(self.name, &self.cc, self.current, null, n, v, fp, alternative, power));
        self.out.last_mut().expect("just pushed")
    }
    /// The rows of a statistic read under a rule (none where the pair has no calibration).
    fn rows(&mut self, stat: &Statistic, rule: ClaimRule) {
        match (stat, rule) {
            (
                Statistic::RAt { panel, .. } | Statistic::RLargest { panel },
                ClaimRule::Positive | ClaimRule::Negative,
            ) => self.sign(panel, rule),
            (Statistic::CrossoverBand { panel, lo, hi }, ClaimRule::SignChangeWithin) => self.band(panel, *lo, *hi),
            (Statistic::Crossover { panel }, ClaimRule::Near) => self.crossover_near(panel),
            (Statistic::Segregation { panel, .. }, ClaimRule::Near) => self.segregation_near(panel),
            (Statistic::Depletion { panel, .. }, ClaimRule::Negative)
            | (Statistic::Segregation { panel, .. }, ClaimRule::Finite) => self.gr_null(panel),
            (Statistic::SqBandContrast { panel, peak, .. }, ClaimRule::Positive) => self.sq_band(panel, *peak),
            (Statistic::SqPeakContrast { panel }, ClaimRule::Positive) => self.sq_contrast(panel),
            (Statistic::SqPeakFit { panel, .. }, ClaimRule::Near) => self.sq_fit(panel),
            (Statistic::RAll { panel }, ClaimRule::AllPositive) => self.all_positive(panel),
            (Statistic::RAll { panel }, ClaimRule::NegativeOnlyBeyond) => self.negative_beyond(panel),
            (Statistic::RAt { panel, .. }, ClaimRule::Eliminates) => self.eliminates(panel),
            (Statistic::Segregation { panel, .. }, ClaimRule::GreaterOrNone) => self.greater_or_none(panel),
            (Statistic::Ratio { num, den, factor }, ClaimRule::Near) => self.ratio(num, den, *factor),
            (Statistic::SegregationMinusCrossover { gr_panel, wincorr_panel }, ClaimRule::Near) => {
                self.difference(gr_panel, wincorr_panel)
            }
            _ => {}
        }
    }
    /// R at one window with a sign: no signal, the claimed sign, and the starts pooled at the margin.
    fn sign(&mut self, panel: &str, rule: ClaimRule) {
        let draws = self.draws;
        let w = self.windows_of(panel);
        let sign = if rule == ClaimRule::Positive { 1.0 } else { -1.0 };
        let fp = self.rate(draws, Verdict::Reproduced, &mut |g| one(panel, wincorr_sets(g, &w, &|_| 0.0, 0.01, 0.0)));
        let pw = self
            .rate(draws, Verdict::Reproduced, &mut |g| one(panel, wincorr_sets(g, &w, &|_| sign * 0.02, 0.01, 0.0)));
        self.push(
            "r = 0 at every window (sd 0.01 per run)",
            draws,
            Verdict::Reproduced,
            fp,
            "r = ±0.02 (2 sd) with the claimed sign",
            Some(pw),
        );
        // the starts' equivalence: a true difference at the margin must rarely pool
        let m = self.claim.starts_margin.unwrap_or(0.03);
        let mut pooled = 0;
        let mut g = Pcg64::seed_from_u64(self.next());
        for _ in 0..draws {
            let sets = wincorr_sets(&mut g, &w, &|_| 0.0, 0.01, m);
            let e: Vec<_> =
                sets.iter().map(|s| verdict::Estimate::of(&s.r.iter().map(|r| r[1]).collect::<Vec<_>>())).collect();
            if verdict::equivalent(&e[0], &e[1], m) == Some(true) {
                pooled += 1;
            }
        }
        let eq = self.push(
            &format!("the starts differ by the margin ({m})"),
            draws,
            Verdict::Reproduced,
            (pooled as f64 / draws as f64, 0),
            "",
            None,
        );
        eq.rule = "starts_equivalent".into();
        eq.nominal = 0.05;
        eq.calibrated = eq.false_positive <= 0.05 + 3.0 * (0.05 * 0.95 / draws as f64).sqrt();
    }
    /// A sign change inside a band: no signal, the change at the band's edge (both verdicts).
    fn band(&mut self, panel: &str, lo: f64, hi: f64) {
        let draws = self.draws;
        let w = self.windows_of(panel);
        // null 1: no signal; null 2: the sign change at the band's upper edge
        let fp0 = self.rate(draws, Verdict::Reproduced, &mut |g| one(panel, wincorr_sets(g, &w, &|_| 0.0, 0.01, 0.0)));
        self.push("r = 0 at every window", draws, Verdict::Reproduced, fp0, "", None);
        let edge = move |d: f64| 0.02 * (hi - d) / (hi - lo);
        let fp1 = self.rate(draws, Verdict::Reproduced, &mut |g| one(panel, wincorr_sets(g, &w, &edge, 0.01, 0.0)));
        let mid = 0.5 * (lo + hi);
        let inside = move |d: f64| 0.03 * (mid - d) / (hi - lo) * 2.0;
        let pw = self.rate(draws, Verdict::Reproduced, &mut |g| one(panel, wincorr_sets(g, &w, &inside, 0.01, 0.0)));
        self.push(
            &format!("a single sign change at the band's edge ({hi} D)"),
            draws,
            Verdict::Reproduced,
            fp1,
            &format!("a sign change at {mid} D, r = ±0.03 at the edges"),
            Some(pw),
        );
        // the least favourable true claim: the sign change at the band's upper edge
        let fpc = self.rate(draws, Verdict::Contradicted, &mut |g| one(panel, wincorr_sets(g, &w, &edge, 0.01, 0.0)));
        self.push(
            &format!("a sign change at the band's edge {hi} D (the claim true)"),
            draws,
            Verdict::Contradicted,
            fpc,
            "",
            None,
        );
    }
    /// The crossover near the paper's value: a crossing at the band's edge.
    fn crossover_near(&mut self, panel: &str) {
        let draws = self.draws;
        let w = self.windows_of(panel);
        // the revised statistic: a crossing at the band's edge, mean over runs with one
        let (p, t) = (self.claim.paper.unwrap_or(3.5), self.claim.tolerance.unwrap_or(1.5));
        let at = p + t;
        let f = move |d: f64| 0.02 * (at - d) / 3.0;
        let fp = self.rate(draws, Verdict::Reproduced, &mut |g| one(panel, wincorr_sets(g, &w, &f, 0.01, 0.0)));
        self.push(
            &format!("a single sign change at the band's edge ({at} D)"),
            draws,
            Verdict::Reproduced,
            fp,
            "",
            None,
        );
    }
    /// A length near the paper's value: at the band's edge (both verdicts) and at the paper's.
    fn segregation_near(&mut self, panel: &str) {
        let draws = self.draws;
        let (p, t) = (self.claim.paper.unwrap_or(0.0), self.claim.tolerance.unwrap_or(1.0));
        let sd = t / 3.0;
        let fp = self.rate(draws, Verdict::Reproduced, &mut |g| one(panel, value_sets(g, p + t, sd, 0.0)));
        let pw = self.rate(draws, Verdict::Reproduced, &mut |g| one(panel, value_sets(g, p, sd / 2.0, 0.0)));
        self.push(
            &format!("the value at the band's edge ({}; sd {sd:.2} per run)", p + t),
            draws,
            Verdict::Reproduced,
            fp,
            &format!("the value at {p}, sd {:.2}", sd / 2.0),
            Some(pw),
        );
        let fpc = self.rate(draws, Verdict::Contradicted, &mut |g| one(panel, value_sets(g, p + t, sd, 0.0)));
        self.push("the value at the band's edge (inside: the claim true)", draws, Verdict::Contradicted, fpc, "", None);
    }
    /// A g(r) statistic: labels shuffled over the points against a pressure-like field.
    fn gr_null(&mut self, panel: &str) {
        let draws = self.draws;
        let n = (draws / 2).max(100);
        let fp = self.rate(n, Verdict::Reproduced, &mut |g| one(panel, gr_sets(g, 0.0, 2)));
        let pw = self.rate(n, Verdict::Reproduced, &mut |g| one(panel, gr_sets(g, 6.0, 2)));
        self.push(
            "labels shuffled over the points (jittered lattice)",
            n,
            Verdict::Reproduced,
            fp,
            "quartile labels of a random field of wavelength 6 D",
            Some(pw),
        );
    }
    /// An S(q) band maximum: a flat S(q), a peak in the band, and (low q) an Ornstein-Zernike S(q).
    fn sq_band(&mut self, panel: &str, peak: [f64; 2]) {
        let draws = self.draws;
        let high = peak[1] < 2.0;
        let fp = self.rate(draws, Verdict::Reproduced, &mut |g| one(panel, sq_sets(g, &flat)));
        let alt: Box<dyn Fn(f64) -> f64> = if high { Box::new(cell_peak) } else { Box::new(peak_at(7.0)) };
        let pw = self.rate(draws, Verdict::Reproduced, &mut |g| one(panel, sq_sets(g, &*alt)));
        let what = if high {
            "a peak at 1 D over a flat background"
        } else {
            "a peak at 7 D (height 2, width 0.25 in ln λ) over a flat background"
        };
        self.push("a flat S(q) (5 independent snapshots a run)", draws, Verdict::Reproduced, fp, what, Some(pw));
        if !high {
            let oz = self.rate(draws, Verdict::Reproduced, &mut |g| one(panel, sq_sets(g, &ornstein_zernike)));
            self.push("an Ornstein-Zernike S(q) (monotonic, ξ = 3 D)", draws, Verdict::Reproduced, oz, "", None);
        }
    }
    /// The low-q peak contrast: a flat S(q).
    fn sq_contrast(&mut self, panel: &str) {
        let draws = self.draws;
        let fp = self.rate(draws, Verdict::Reproduced, &mut |g| one(panel, sq_sets(g, &flat)));
        self.push("a flat S(q) (5 independent snapshots a run)", draws, Verdict::Reproduced, fp, "", None);
    }
    /// The fitted S(q) peak near the paper's wavelength: at both band edges and at the paper's.
    fn sq_fit(&mut self, panel: &str) {
        let draws = self.draws;
        let (p, t) = (self.claim.paper.unwrap_or(7.0), self.claim.tolerance.unwrap_or(2.0));
        let fp = self.rate(draws, Verdict::Reproduced, &mut |g| one(panel, sq_sets(g, &peak_at(p + t))));
        let pw = self.rate(draws, Verdict::Reproduced, &mut |g| one(panel, sq_sets(g, &peak_at(p))));
        self.push(
            &format!("the peak at the band's edge ({} D)", p + t),
            draws,
            Verdict::Reproduced,
            fp,
            &format!("the peak at {p} D"),
            Some(pw),
        );
        let lo = self.rate(draws, Verdict::Reproduced, &mut |g| one(panel, sq_sets(g, &peak_at(p - t))));
        self.push(&format!("the peak at the band's edge ({} D)", p - t), draws, Verdict::Reproduced, lo, "", None);
    }
    /// R > 0 at every window: one window at 0, and r = 0 everywhere (a contradiction).
    fn all_positive(&mut self, panel: &str) {
        let draws = self.draws;
        let w = self.windows_of(panel);
        let zero_at = w.iter().copied().min_by(|a, b| (a - 2.5).abs().total_cmp(&(b - 2.5).abs())).unwrap_or(2.5);
        let one_zero = |d: f64| if (d - zero_at).abs() < 1e-9 { 0.0 } else { 0.03 };
        let fp = self.rate(draws, Verdict::Reproduced, &mut |g| one(panel, wincorr_sets(g, &w, &one_zero, 0.01, 0.0)));
        let pw = self.rate(draws, Verdict::Reproduced, &mut |g| one(panel, wincorr_sets(g, &w, &|_| 0.03, 0.01, 0.0)));
        self.push(
            &format!("r = 0 at one window ({zero_at} D), 0.03 at the others"),
            draws,
            Verdict::Reproduced,
            fp,
            "r = 0.03 (3 sd) at every window",
            Some(pw),
        );
        let fpc =
            self.rate(draws, Verdict::Contradicted, &mut |g| one(panel, wincorr_sets(g, &w, &|_| 0.0, 0.01, 0.0)));
        self.push(&format!("r = 0 at all {} windows", w.len()), draws, Verdict::Contradicted, fpc, "", None);
    }
    /// R < 0 only beyond a threshold: r = 0 everywhere (a contradiction).
    fn negative_beyond(&mut self, panel: &str) {
        let draws = self.draws;
        let w = self.windows_of(panel);
        let fpc =
            self.rate(draws, Verdict::Contradicted, &mut |g| one(panel, wincorr_sets(g, &w, &|_| 0.0, 0.01, 0.0)));
        self.push(&format!("r = 0 at all {} windows", w.len()), draws, Verdict::Contradicted, fpc, "", None);
    }
    /// A case eliminating the base case's r: equal, and below it.
    fn eliminates(&mut self, panel: &str) {
        let draws = self.draws;
        let Some(Statistic::RAt { panel: base, .. }) = &self.claim.versus else { return };
        let (pa, pb) = (panel.to_string(), base.to_string());
        let (wa, wb) = (self.windows_of(&pa), self.windows_of(&pb));
        let fp = self.rate(draws, Verdict::Reproduced, &mut |g| {
            vec![
                (pa.clone(), wincorr_sets(g, &wa, &|_| 0.0, 0.01, 0.0)),
                (pb.clone(), wincorr_sets(g, &wb, &|_| 0.0, 0.01, 0.0)),
            ]
        });
        let pw = self.rate(draws, Verdict::Reproduced, &mut |g| {
            vec![
                (pa.clone(), wincorr_sets(g, &wa, &|_| 0.0, 0.01, 0.0)),
                (pb.clone(), wincorr_sets(g, &wb, &|_| 0.03, 0.01, 0.0)),
            ]
        });
        self.push(
            "r(1 D) = 0 in both cases (not below the base case)",
            draws,
            Verdict::Reproduced,
            fp,
            "r(1 D) = 0 against 0.03 in the base case",
            Some(pw),
        );
    }
    /// A length greater than the base case's or none: equal, and larger.
    fn greater_or_none(&mut self, panel: &str) {
        let draws = self.draws;
        let Some(Statistic::Segregation { panel: base, .. }) = &self.claim.versus else { return };
        let (pa, pb) = (panel.to_string(), base.to_string());
        let fp = self.rate(draws, Verdict::Reproduced, &mut |g| {
            vec![(pa.clone(), value_sets(g, 2.0, 0.1, 0.0)), (pb.clone(), value_sets(g, 2.0, 0.1, 0.0))]
        });
        let pw = self.rate(draws, Verdict::Reproduced, &mut |g| {
            vec![(pa.clone(), value_sets(g, 2.3, 0.1, 0.0)), (pb.clone(), value_sets(g, 2.0, 0.1, 0.0))]
        });
        self.push(
            "the same length in both cases (sd 0.1 D a run)",
            draws,
            Verdict::Reproduced,
            fp,
            "0.3 D (3 sd) larger",
            Some(pw),
        );
    }
    /// The S(q) wavelength over twice the segregation length: at the band's edge and at the paper's.
    fn ratio(&mut self, num: &Statistic, den: &Statistic, factor: f64) {
        let draws = self.draws;
        let (Statistic::SqPeakFit { panel: sp, .. }, Statistic::Segregation { panel: gp, .. }) = (num, den) else {
            return;
        };
        let (p, t, f) = (self.claim.paper.unwrap_or(1.0), self.claim.tolerance.unwrap_or(0.25), factor);
        let (sp, gp) = (sp.to_string(), gp.to_string());
        // the segregation length 3.5 D (sd 0.1 a run); the peak where the ratio sits
        // at the band's edge, and where it is the paper's
        let at = move |ratio: f64| ratio * f * 3.5;
        let fp = self.rate(draws, Verdict::Reproduced, &mut |g| {
            vec![(sp.clone(), sq_sets(g, &peak_at(at(p + t)))), (gp.clone(), value_sets(g, 3.5, 0.1, 0.0))]
        });
        let pw = self.rate(draws, Verdict::Reproduced, &mut |g| {
            vec![(sp.clone(), sq_sets(g, &peak_at(at(p)))), (gp.clone(), value_sets(g, 3.5, 0.1, 0.0))]
        });
        self.push(
            &format!("the ratio at the band's edge ({}: a peak at {:.2} D over 2 x 3.5 D)", p + t, at(p + t)),
            draws,
            Verdict::Reproduced,
            fp,
            &format!("the ratio {p}"),
            Some(pw),
        );
    }
    /// The segregation length minus the crossover: at the band's edge and at the paper's.
    fn difference(&mut self, gr_panel: &str, wincorr_panel: &str) {
        let draws = self.draws;
        let (p, t) = (self.claim.paper.unwrap_or(0.0), self.claim.tolerance.unwrap_or(1.5));
        let (gp, wp) = (gr_panel.to_string(), wincorr_panel.to_string());
        let make = move |g: &mut Pcg64, diff: f64| {
            let gr = value_sets(g, 3.0 + diff, t / 3.0, 0.0);
            let mut w = value_sets(g, 3.0, 0.01, 0.0);
            for s in &mut w {
                s.crossover = std::mem::take(&mut s.segregation);
            }
            vec![(gp.clone(), gr), (wp.clone(), w)]
        };
        let fp = self.rate(draws, Verdict::Reproduced, &mut |g| make(g, p + t));
        let pw = self.rate(draws, Verdict::Reproduced, &mut |g| make(g, p));
        self.push(
            &format!("the difference at the band's edge ({}; sd {:.2} a run)", p + t, t / 3.0),
            draws,
            Verdict::Reproduced,
            fp,
            &format!("the difference {p}"),
            Some(pw),
        );
    }
}

/// Holm over a family of true nulls the size of the claims', as claims.rs feeds it: each
/// claim's p the smaller one-sided p doubled, Holm at the two-sided level.
fn family_row(claims: &BTreeMap<String, Claim>, draws: usize, seed: u64) -> CalibrationRow {
    let m = claims.values().filter(|c| !matches!(c.statistic, Statistic::ExpKeyNumber { .. })).count().max(1);
    let level = claims.values().map(|c| c.level).fold(0.05, f64::min);
    let mut g = Pcg64::seed_from_u64(seed);
    let mut any = 0;
    for _ in 0..draws {
        let p: Vec<f64> = (0..m)
            .map(|_| {
                let u = g.random::<f64>();
                (2.0 * u.min(1.0 - u)).min(1.0)
            })
            .collect();
        if verdict::holm(&p, level).iter().any(|x| *x) {
            any += 1;
        }
    }
    let fwer = any as f64 / draws as f64;
    CalibrationRow {
        claim: "(family)".into(),
        rule: "holm".into(),
        current: true,
        null: format!("{m} true nulls, either verdict wrong (two-sided p)"),
        draws,
        false_verdict: Verdict::Reproduced,
        nominal: level,
        false_positive: fwer,
        alternative: String::new(),
        power: None,
        errors: 0,
        calibrated: fwer <= level + 3.0 * (level * (1.0 - level) / draws as f64).sqrt(),
    }
}
