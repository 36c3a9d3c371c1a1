//! Verdicts on claims from independent replicates: a claim is `reproduced`, `contradicted` or
//! `unresolved`, decided by a 95 % interval over replicates (Student t with its exact quantile
//! for the degrees of freedom: three runs give t = 4.30, not 2), never by a point estimate
//! inside a tolerance.
//!
//! - A sign (`positive` / `negative`): reproduced when the interval excludes zero on the
//!   claimed side (a one-sided test at 2.5 %), contradicted when it excludes zero on the other
//!   side, else unresolved.
//! - A value near the paper's (`near`, an equivalence test in the TOST sense): reproduced when
//!   the whole interval lies inside paper +- tolerance, contradicted when the interval and that
//!   band do not meet, else unresolved.
//! - An ordering between two sets (`greater`): Welch's interval of the difference.
//!
//! Every decision carries the p-value of the verdict it reached under that verdict's null, so
//! that a family of claims can be corrected (Holm). An unresolved verdict says what would
//! resolve it: the runs at which the observed spread gives 80 % power against the observed
//! effect, from exact t quantiles.

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    Reproduced,
    Contradicted,
    Unresolved,
}

impl Verdict {
    pub fn as_str(&self) -> &'static str {
        match self {
            Verdict::Reproduced => "reproduced",
            Verdict::Contradicted => "contradicted",
            Verdict::Unresolved => "unresolved",
        }
    }
}

/// ln Gamma(x) for x > 0 (Lanczos, g = 7, nine coefficients: relative error below 1e-13).
fn ln_gamma(x: f64) -> f64 {
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // reflection
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + 7.5;
    for (i, c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// The continued fraction of the regularised incomplete beta function (modified Lentz).
fn beta_cf(a: f64, b: f64, x: f64) -> f64 {
    let tiny = 1e-300;
    let (qab, qap, qam) = (a + b, a + 1.0, a - 1.0);
    let mut c = 1.0;
    let mut d = 1.0 - qab * x / qap;
    if d.abs() < tiny {
        d = tiny;
    }
    d = 1.0 / d;
    let mut h = d;
    // one Lentz update of (d, c) by the coefficient aa; returns the factor for h
    let mut step = |aa: f64| {
        d = 1.0 + aa * d;
        if d.abs() < tiny {
            d = tiny;
        }
        c = 1.0 + aa / c;
        if c.abs() < tiny {
            c = tiny;
        }
        d = 1.0 / d;
        d * c
    };
    for m in 1..400 {
        let m = m as f64;
        let m2 = 2.0 * m;
        h *= step(m * (b - m) * x / ((qam + m2) * (a + m2)));
        let del = step(-(a + m) * (qab + m) * x / ((a + m2) * (qap + m2)));
        h *= del;
        if (del - 1.0).abs() < 1e-15 {
            break;
        }
    }
    h
}

/// Regularised incomplete beta I_x(a, b).
fn inc_beta(a: f64, b: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    let ln_front = ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln();
    if x < (a + 1.0) / (a + b + 2.0) {
        ln_front.exp() * beta_cf(a, b, x) / a
    } else {
        1.0 - ln_front.exp() * beta_cf(b, a, 1.0 - x) / b
    }
}

/// P(T <= t) for Student's t with `dof` degrees of freedom (dof > 0, not necessarily whole:
/// Welch's dof is not).
pub fn t_cdf(t: f64, dof: f64) -> f64 {
    if !t.is_finite() {
        return if t > 0.0 { 1.0 } else { 0.0 };
    }
    let x = dof / (dof + t * t);
    let tail = 0.5 * inc_beta(dof / 2.0, 0.5, x);
    if t >= 0.0 {
        1.0 - tail
    } else {
        tail
    }
}

/// Student's t density.
fn t_pdf(t: f64, dof: f64) -> f64 {
    let ln_c = ln_gamma((dof + 1.0) / 2.0) - ln_gamma(dof / 2.0) - 0.5 * (dof * std::f64::consts::PI).ln();
    (ln_c - (dof + 1.0) / 2.0 * (1.0 + t * t / dof).ln()).exp()
}

/// The p-quantile of Student's t: Newton's method on the CDF inside a bracket that bisection
/// keeps (to 1e-12 relative).
pub fn t_quantile(p: f64, dof: f64) -> f64 {
    if !(dof > 0.0) || !(p > 0.0 && p < 1.0) {
        return f64::NAN;
    }
    if p < 0.5 {
        return -t_quantile(1.0 - p, dof);
    }
    let (mut lo, mut hi) = (0.0, 1.0);
    while t_cdf(hi, dof) < p {
        lo = hi;
        hi *= 2.0;
        if hi > 1e12 {
            return f64::INFINITY;
        }
    }
    let mut x = 0.5 * (lo + hi);
    for _ in 0..100 {
        let f = t_cdf(x, dof) - p;
        if f < 0.0 {
            lo = x;
        } else {
            hi = x;
        }
        let step = f / t_pdf(x, dof);
        let mut nx = x - step;
        if !(nx > lo && nx < hi) {
            nx = 0.5 * (lo + hi);
        }
        if (nx - x).abs() <= 1e-12 * nx.abs().max(1.0) {
            return nx;
        }
        x = nx;
    }
    x
}

/// Two-sided 95 % Student t quantile for `dof` degrees of freedom (exact; infinite below one
/// degree of freedom).
pub fn t95(dof: f64) -> f64 {
    if !(dof >= 1.0) {
        return f64::INFINITY;
    }
    t_quantile(0.975, dof)
}

/// One-sided p-value of `mean / sem` against 0 in the direction `positive` (P(T >= t) under a
/// zero mean).
pub fn p_one_sided(mean: f64, sem: f64, dof: f64, positive: bool) -> f64 {
    if !(sem > 0.0) || !(dof > 0.0) {
        return if (mean > 0.0) == positive && mean != 0.0 && sem == 0.0 { 0.0 } else { 1.0 };
    }
    let t = mean / sem;
    if positive {
        1.0 - t_cdf(t, dof)
    } else {
        t_cdf(t, dof)
    }
}

/// Runs for 80 % power of a one-sided level-`alpha` t test against a true effect `delta` with
/// replicate standard deviation `sd`: the smallest n with t_{1-alpha, n-1} + t_{0.8, n-1} <=
/// |delta| sqrt(n) / sd (exact t quantiles in the usual approximation to the noncentral t's power). None without a spread or an effect; capped at 100 000.
pub fn runs_for_power(delta: f64, sd: f64, alpha: f64, power: f64) -> Option<usize> {
    if !(sd > 0.0) || !(delta.abs() > 0.0) || !delta.is_finite() {
        return None;
    }
    let z = delta.abs() / sd;
    let enough = |n: usize| {
        let dof = n as f64 - 1.0;
        t_quantile(1.0 - alpha, dof) + t_quantile(power, dof) <= z * (n as f64).sqrt()
    };
    // the large-sample answer is a lower bound (t quantiles exceed the normal ones): start there
    let zz = t_quantile(1.0 - alpha, 1e3) + t_quantile(power, 1e3);
    let mut n = ((zz / z).powi(2).floor() as usize).clamp(2, 100_000);
    while n > 2 && enough(n - 1) {
        n -= 1;
    }
    while !enough(n) {
        n += 1;
        if n > 100_000 {
            return None;
        }
    }
    Some(n)
}

/// Holm's step-down correction at family level `alpha`: which of the p-values are rejected.
pub fn holm(p: &[f64], alpha: f64) -> Vec<bool> {
    let mut idx: Vec<usize> = (0..p.len()).collect();
    idx.sort_by(|&a, &b| p[a].total_cmp(&p[b]));
    let m = p.len();
    let mut out = vec![false; m];
    for (rank, &i) in idx.iter().enumerate() {
        if p[i].is_finite() && p[i] <= alpha / (m - rank) as f64 {
            out[i] = true;
        } else {
            break;
        }
    }
    out
}

/// Mean and 95 % interval over replicates; values that do not exist (None, NaN) are counted as
/// missing, not dropped silently.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Estimate {
    pub mean: Option<f64>,
    pub sem: Option<f64>,
    /// Half-width of the 95 % interval (t95(dof) x sem).
    pub half_width: Option<f64>,
    pub n: usize,
    pub missing: usize,
    /// Degrees of freedom of the interval: n - 1 for one set of runs, Welch-Satterthwaite's
    /// for a stratified estimate.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dof: Option<f64>,
}

impl Estimate {
    pub fn of(values: &[Option<f64>]) -> Estimate {
        let v: Vec<f64> = values.iter().flatten().copied().filter(|x| x.is_finite()).collect();
        let n = v.len();
        let missing = values.len() - n;
        if n == 0 {
            return Estimate { mean: None, sem: None, half_width: None, n, missing, dof: None };
        }
        let m = v.iter().sum::<f64>() / n as f64;
        if n < 2 {
            return Estimate { mean: Some(m), sem: None, half_width: None, n, missing, dof: None };
        }
        let var = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n as f64 - 1.0);
        if var == 0.0 {
            // runs that all give the same value measured no spread (a binned statistic landing
            // in one bin): an interval of zero width would be decisive about nothing
            return Estimate { mean: Some(m), sem: None, half_width: None, n, missing, dof: None };
        }
        let sem = (var / n as f64).sqrt();
        let dof = n as f64 - 1.0;
        Estimate { mean: Some(m), sem: Some(sem), half_width: Some(t95(dof) * sem), n, missing, dof: Some(dof) }
    }

    /// The stratified estimate over strata (the starts): the unweighted mean of the strata's
    /// means, its standard error sqrt(sum sem_k^2) / K and Welch-Satterthwaite's degrees of
    /// freedom. Every stratum needs its own spread (two runs with a value); a lone stratum is
    /// itself.
    pub fn stratified(strata: &[Estimate]) -> Estimate {
        let n = strata.iter().map(|s| s.n).sum();
        let missing = strata.iter().map(|s| s.missing).sum();
        if strata.len() == 1 {
            return strata[0].clone();
        }
        let k = strata.len() as f64;
        let means: Option<Vec<f64>> = strata.iter().map(|s| s.mean).collect();
        let sems: Option<Vec<f64>> = strata.iter().map(|s| s.sem).collect();
        let (Some(means), Some(sems)) = (means, sems) else {
            let mean =
                strata.iter().all(|s| s.mean.is_some()).then(|| strata.iter().filter_map(|s| s.mean).sum::<f64>() / k);
            return Estimate { mean, sem: None, half_width: None, n, missing, dof: None };
        };
        let mean = means.iter().sum::<f64>() / k;
        let v: Vec<f64> = sems.iter().map(|s| s * s / (k * k)).collect();
        let se2: f64 = v.iter().sum();
        let dof = if se2 > 0.0 {
            se2 * se2
                / v.iter().zip(strata).map(|(vi, s)| vi * vi / (s.n as f64 - 1.0)).sum::<f64>().max(f64::MIN_POSITIVE)
        } else {
            n as f64 - k
        };
        let sem = se2.sqrt();
        Estimate { mean: Some(mean), sem: Some(sem), half_width: Some(t95(dof) * sem), n, missing, dof: Some(dof) }
    }

    /// The two-sided interval at `level` (0.05: 95 %), if there is a spread.
    pub fn interval_at(&self, level: f64) -> Option<(f64, f64)> {
        let (m, s, dof) = (self.mean?, self.sem?, self.dof.or(Some(self.n as f64 - 1.0))?);
        if !(dof >= 1.0) {
            return None;
        }
        let h = t_quantile(1.0 - level / 2.0, dof) * s;
        Some((m - h, m + h))
    }

    /// The 95 % interval, if there are at least two values.
    pub fn interval(&self) -> Option<(f64, f64)> {
        self.interval_at(0.05)
    }

    /// Replicate standard deviation (sem x sqrt(n)).
    pub fn sd(&self) -> Option<f64> {
        Some(self.sem? * (self.n as f64).sqrt())
    }

    /// Runs (in all) for 80 % power of a one-sided test at `alpha` against an effect `delta`
    /// with the observed spread; None without a spread or an effect.
    pub fn runs_for(&self, delta: f64, alpha: f64) -> Option<usize> {
        runs_for_power(delta, self.sd()?, alpha, 0.8).map(|n| n.max(self.n + 1))
    }

    fn p_side(&self, threshold: f64, above: bool) -> Option<f64> {
        let (m, s) = (self.mean?, self.sem?);
        Some(p_one_sided(m - threshold, s, self.dof.unwrap_or(self.n as f64 - 1.0), above))
    }
}

/// What a rule decided, with the reason in words.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Decision {
    pub verdict: Verdict,
    pub reason: String,
    /// For an unresolved verdict: what would resolve it.
    pub to_resolve: Option<String>,
    /// p-value of "reproduced" under its null (the claim false), and of "contradicted" under
    /// its null (the claim true); None where the rule has no interval.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub p_reproduced: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub p_contradicted: Option<f64>,
    /// Runs (in all) for 80 % power against the observed effect, for an unresolved verdict.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub runs_needed: Option<usize>,
}

impl Decision {
    pub fn new(verdict: Verdict, reason: String) -> Decision {
        Decision { verdict, reason, to_resolve: None, p_reproduced: None, p_contradicted: None, runs_needed: None }
    }
    pub fn unresolved(reason: String, to_resolve: String) -> Decision {
        Decision { to_resolve: Some(to_resolve), ..Decision::new(Verdict::Unresolved, reason) }
    }
    fn with_p(mut self, rep: Option<f64>, con: Option<f64>) -> Decision {
        self.p_reproduced = rep;
        self.p_contradicted = con;
        self
    }
}

fn need(n: Option<usize>, now: usize, what: &str) -> String {
    match n {
        Some(n) => format!("about {n} runs in all (now {now}) for 80 % power to get {what}, if the mean stays"),
        None => format!("at least 2 runs with a value and a spread (now {now})"),
    }
}

fn no_interval(e: &Estimate) -> Decision {
    let why = if e.n >= 2 { "every one the same value, no spread measured" } else { "too few for a spread" };
    Decision::unresolved(
        format!("{} run(s) with a value ({} without), {why}: no interval", e.n, e.missing),
        need(None, e.n, ""),
    )
}

/// A sign claim at two-sided `level` (one-sided level / 2): `positive = true` claims > 0.
pub fn sign_at(e: &Estimate, positive: bool, level: f64) -> Decision {
    let want = if positive { "> 0" } else { "< 0" };
    let pct = 100.0 * (1.0 - level);
    let Some((lo, hi)) = e.interval_at(level) else { return no_interval(e) };
    let p_rep = e.p_side(0.0, positive);
    let p_con = e.p_side(0.0, !positive);
    let (claimed, other) = if positive { (lo > 0.0, hi < 0.0) } else { (hi < 0.0, lo > 0.0) };
    let d = if claimed {
        Decision::new(Verdict::Reproduced, format!("{pct:.0} % interval [{lo:.3}, {hi:.3}] {want}"))
    } else if other {
        Decision::new(
            Verdict::Contradicted,
            format!("{pct:.0} % interval [{lo:.3}, {hi:.3}] excludes 0 on the other side"),
        )
    } else {
        let m = e.mean.unwrap_or(0.0);
        let n = e.runs_for(m, level / 2.0);
        Decision {
            runs_needed: n,
            ..Decision::unresolved(
                format!("{pct:.0} % interval [{lo:.3}, {hi:.3}] contains 0"),
                need(n, e.n, "an interval that excludes 0"),
            )
        }
    };
    d.with_p(p_rep, p_con)
}

/// A claim over strata (the starts), each decided on its own: reproduced when every stratum
/// reproduces it, contradicted when every stratum contradicts it, else unresolved (an
/// intersection-union test: its level is each stratum's, with no correction and no pooling of
/// starts that may not share a state).
pub fn combine(per_stratum: &[Verdict]) -> Verdict {
    if per_stratum.is_empty() {
        Verdict::Unresolved
    } else if per_stratum.iter().all(|v| *v == Verdict::Reproduced) {
        Verdict::Reproduced
    } else if per_stratum.iter().all(|v| *v == Verdict::Contradicted) {
        Verdict::Contradicted
    } else {
        Verdict::Unresolved
    }
}

/// A sign claim on the steady state from two starts that bracket it (one below, one above):
/// each start's runs decide the sign at two-sided `level` on their own, and the claim holds
/// when both starts give it (an intersection-union test, [`combine`]). The runs need
/// not be stationary: if the statistic's expectation moves monotonically from each start
/// towards the steady value, the steady value lies between the starts' expectations, so a sign
/// both starts show is the steady state's. Its level: with the steady value <= 0, the start
/// whose expectation lies at or below it must show a significant > 0 by chance, which happens
/// with probability at most level / 2 (a Monte Carlo in the tests checks it).
pub fn bracketed_sign(per_start: &[Estimate], positive: bool, level: f64) -> (Verdict, Vec<Decision>) {
    let d: Vec<Decision> = per_start.iter().map(|e| sign_at(e, positive, level)).collect();
    let v = if d.len() < 2 { Verdict::Unresolved } else { combine(&d.iter().map(|x| x.verdict).collect::<Vec<_>>()) };
    (v, d)
}

/// A sign claim at the 95 % level.
pub fn sign(e: &Estimate, positive: bool) -> Decision {
    sign_at(e, positive, 0.05)
}

/// An equivalence claim at two-sided `level`: the value is paper +- tolerance (TOST).
pub fn near_at(e: &Estimate, paper: f64, tolerance: f64, level: f64) -> Decision {
    let (blo, bhi) = (paper - tolerance, paper + tolerance);
    let pct = 100.0 * (1.0 - level);
    let Some((lo, hi)) = e.interval_at(level) else { return no_interval(e) };
    let p_rep = match (e.p_side(blo, true), e.p_side(bhi, false)) {
        (Some(a), Some(b)) => Some(a.max(b)),
        _ => None,
    };
    let p_con = match (e.p_side(blo, false), e.p_side(bhi, true)) {
        (Some(a), Some(b)) => Some(a.min(b)),
        _ => None,
    };
    let d = if lo >= blo && hi <= bhi {
        Decision::new(
            Verdict::Reproduced,
            format!("{pct:.0} % interval [{lo:.2}, {hi:.2}] inside [{blo:.2}, {bhi:.2}]"),
        )
    } else if hi < blo || lo > bhi {
        Decision::new(
            Verdict::Contradicted,
            format!("{pct:.0} % interval [{lo:.2}, {hi:.2}] outside [{blo:.2}, {bhi:.2}]"),
        )
    } else {
        let m = e.mean.unwrap_or(paper);
        let room = tolerance - (m - paper).abs();
        let (n, what) = if room > 0.0 {
            (e.runs_for(room, level / 2.0), "an interval inside the band")
        } else {
            (e.runs_for(-room, level / 2.0), "an interval outside the band")
        };
        Decision {
            runs_needed: n,
            ..Decision::unresolved(
                format!("{pct:.0} % interval [{lo:.2}, {hi:.2}] overlaps the edge of [{blo:.2}, {bhi:.2}]"),
                need(n, e.n, what),
            )
        }
    };
    d.with_p(p_rep, p_con)
}

/// An equivalence claim at the 95 % level.
pub fn near(e: &Estimate, paper: f64, tolerance: f64) -> Decision {
    near_at(e, paper, tolerance, 0.05)
}

/// Welch's 95 % interval of mean(a) - mean(b): (difference, lo, hi).
pub fn difference(a: &Estimate, b: &Estimate) -> Option<(f64, f64, f64)> {
    difference_at(a, b, 0.05)
}

/// Welch's interval of mean(a) - mean(b) at two-sided `level`.
pub fn difference_at(a: &Estimate, b: &Estimate, level: f64) -> Option<(f64, f64, f64)> {
    let d = welch(a, b)?;
    let h = t_quantile(1.0 - level / 2.0, d.dof) * d.se;
    Some((d.diff, d.diff - h, d.diff + h))
}

/// Welch's difference of two sets: mean, standard error and degrees of freedom.
pub struct WelchDiff {
    pub diff: f64,
    pub se: f64,
    pub dof: f64,
}

pub fn welch(a: &Estimate, b: &Estimate) -> Option<WelchDiff> {
    let (ma, mb, sa, sb) = (a.mean?, b.mean?, a.sem?, b.sem?);
    let (da, db) = (a.dof.unwrap_or(a.n as f64 - 1.0), b.dof.unwrap_or(b.n as f64 - 1.0));
    let se2 = sa * sa + sb * sb;
    let dof = if se2 > 0.0 { se2 * se2 / (sa.powi(4) / da + sb.powi(4) / db).max(1e-300) } else { da + db };
    Some(WelchDiff { diff: ma - mb, se: se2.sqrt(), dof })
}

/// Do two sets (e.g. the two starts) differ? Welch's 95 % interval of the difference
/// excludes 0: Some(false). None when either has no interval. (Failing to reject is not
/// agreement: `equivalent` tests that.)
pub fn consistent(a: &Estimate, b: &Estimate) -> Option<bool> {
    difference(a, b).map(|(_, lo, hi)| lo <= 0.0 && hi >= 0.0)
}

/// Are two sets equivalent within +- `margin` (TOST at 5 %: the 90 % Welch interval of the
/// difference lies inside the margin)? None when either has no interval.
pub fn equivalent(a: &Estimate, b: &Estimate, margin: f64) -> Option<bool> {
    difference_at(a, b, 0.10).map(|(_, lo, hi)| lo >= -margin && hi <= margin)
}

#[cfg(test)]
mod tests {
    /// The bracketed rule keeps its level: with the steady value at 0 and the two starts'
    /// expectations on either side of it (one exactly at 0, the worst case, or beyond), a false
    /// "reproduced" (> 0), and in the mirror case a false "contradicted", comes at most level / 2
    /// of the time, for 2 to 8 runs a start, whichever start comes first; and it has power when
    /// both starts lie above 0.
    #[test]
    fn bracketed_sign_keeps_its_level_when_the_starts_bracket_the_null() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_pcg::Pcg64::seed_from_u64(41);
        let runs = |m: f64, n: usize, rng: &mut rand_pcg::Pcg64| {
            Estimate::of(&(0..n).map(|_| Some(m + crate::analysis::normal(rng))).collect::<Vec<_>>())
        };
        let draws = 10_000;
        for n in [2usize, 3, 5, 8] {
            for (lo, hi, false_verdict) in [
                (0.0, 0.5, Verdict::Reproduced),
                (0.0, 3.0, Verdict::Reproduced),
                (-0.5, 0.5, Verdict::Reproduced),
                (-3.0, 0.0, Verdict::Contradicted),
                (-0.5, 0.0, Verdict::Contradicted),
            ] {
                let mut false_pos = 0;
                for _ in 0..draws {
                    let (a, b) = (runs(lo, n, &mut rng), runs(hi, n, &mut rng));
                    let pair = if rng.random::<bool>() { [a, b] } else { [b, a] };
                    false_pos += (bracketed_sign(&pair, true, 0.05).0 == false_verdict) as usize;
                }
                let rate = false_pos as f64 / draws as f64;
                let se = (0.025f64 * 0.975 / draws as f64).sqrt();
                assert!(rate <= 0.025 + 3.0 * se, "n {n}, starts at {lo} and {hi}: {false_verdict:?} {rate}");
            }
        }
        // both starts well above 0: decided (each start's interval excludes 0 with probability
        // above 0.99 at mean 3, sd 1, 5 runs, so about 1990 of 2000 are expected; 1800 leaves
        // room for the seed and fails only if the rule loses its power)
        let mut hits = 0;
        for _ in 0..2000 {
            let (a, b) = (runs(3.0, 5, &mut rng), runs(3.0, 5, &mut rng));
            hits += (bracketed_sign(&[a, b], true, 0.05).0 == Verdict::Reproduced) as usize;
        }
        assert!(hits > 1800, "power {hits} of 2000");
        // one start alone decides nothing
        assert_eq!(bracketed_sign(&[Estimate::of(&[Some(5.0), Some(6.0)])], true, 0.05).0, Verdict::Unresolved);
    }

    use super::*;
    use crate::analysis::normal;
    use rand::SeedableRng;

    #[test]
    fn runs_without_spread_decide_nothing() {
        // two runs in one g(r) bin: no interval, so no verdict either way
        let e = Estimate::of(&[Some(2.0), Some(2.0)]);
        assert_eq!((e.mean, e.sem, e.half_width), (Some(2.0), None, None));
        assert_eq!(sign_at(&e, true, 0.05).verdict, Verdict::Unresolved);
        assert_eq!(near_at(&e, 2.0, 0.5, 0.05).verdict, Verdict::Unresolved);
    }

    #[test]
    fn t_quantiles_match_the_tables() {
        // published two-sided 95 % quantiles, to their printed 3 decimals
        for (dof, t) in [(1.0, 12.706), (2.0, 4.303), (5.0, 2.571), (10.0, 2.228), (30.0, 2.042), (120.0, 1.980)] {
            assert!((t95(dof) - t).abs() < 5e-4, "dof {dof}: {} vs {t}", t95(dof));
        }
        assert!((t_quantile(0.8, 4.0) - 0.941).abs() < 5e-4);
        assert!((t_quantile(0.975, 1e5) - 1.960).abs() < 1e-3);
        // fractional dof lies between its neighbours
        assert!(t95(2.5) < t95(2.0) && t95(2.5) > t95(3.0));
        assert!((t_cdf(0.0, 3.0) - 0.5).abs() < 1e-15);
    }

    #[test]
    fn power_runs_match_the_textbook() {
        // one-sided 2.5 %, 80 % power, effect = 1 SD: n = 10 (the normal formula gives 7.85;
        // t quantiles make it 10: t_{.975,9} 2.262 + t_{.8,9} 0.883 = 3.145 <= sqrt(10) 3.162)
        assert_eq!(runs_for_power(1.0, 1.0, 0.025, 0.8), Some(10));
        assert_eq!(runs_for_power(0.5, 1.0, 0.025, 0.8), Some(34));
        assert_eq!(runs_for_power(0.0, 1.0, 0.025, 0.8), None);
    }

    #[test]
    fn holm_steps_down() {
        assert_eq!(holm(&[0.01, 0.04, 0.03], 0.05), vec![true, false, false]);
        assert_eq!(holm(&[0.001, 0.02, 0.04], 0.05), vec![true, true, true]);
    }

    #[test]
    fn a_clear_sign_is_reproduced_and_noise_is_unresolved() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(4);
        // effect 1 sigma of the replicate scatter, 20 replicates: t = 4.5, far beyond 2.09
        let sig: Vec<Option<f64>> = (0..20).map(|_| Some(1.0 + normal(&mut rng))).collect();
        assert_eq!(sign(&Estimate::of(&sig), true).verdict, Verdict::Reproduced);
        assert_eq!(sign(&Estimate::of(&sig), false).verdict, Verdict::Contradicted);
        let d = sign(&Estimate::of(&sig), true);
        assert!(d.p_reproduced.unwrap() < 0.025 && d.p_contradicted.unwrap() > 0.975);
    }

    #[test]
    fn equivalence_needs_the_whole_interval() {
        let e = Estimate::of(&[Some(3.4), Some(3.5), Some(3.6)]);
        assert_eq!(near(&e, 3.5, 1.5).verdict, Verdict::Reproduced);
        assert_eq!(near(&e, 7.0, 1.0).verdict, Verdict::Contradicted);
        let wide = Estimate::of(&[Some(1.0), Some(3.5), Some(6.0)]);
        let d = near(&wide, 3.5, 1.5);
        assert_eq!(d.verdict, Verdict::Unresolved);
        assert!(d.to_resolve.unwrap().contains("runs"));
        // a missing value is reported, one value gives no interval
        let one = Estimate::of(&[Some(3.5), None]);
        assert_eq!((one.n, one.missing), (1, 1));
        assert_eq!(near(&one, 3.5, 1.5).verdict, Verdict::Unresolved);
    }

    #[test]
    fn welch_difference_consistency_and_equivalence() {
        let a = Estimate::of(&[Some(1.0), Some(1.1), Some(0.9)]);
        let b = Estimate::of(&[Some(2.0), Some(2.1), Some(1.9)]);
        let (d, lo, hi) = difference(&a, &b).unwrap();
        assert!((d + 1.0).abs() < 1e-12 && hi < 0.0 && lo < hi);
        assert_eq!(consistent(&a, &b), Some(false));
        assert_eq!(consistent(&a, &a), Some(true));
        assert_eq!(equivalent(&a, &a, 0.5), Some(true));
        assert_eq!(equivalent(&a, &a, 0.01), Some(false), "a margin narrower than the interval is not shown");
        assert_eq!(equivalent(&a, &b, 0.5), Some(false));
    }

    #[test]
    fn the_stratified_interval_counts_each_start_once() {
        let a = Estimate::of(&[Some(1.0), Some(1.2), Some(0.8)]);
        let b = Estimate::of(&[Some(2.0), Some(2.4), Some(1.6)]);
        let s = Estimate::stratified(&[a.clone(), b.clone()]);
        assert!((s.mean.unwrap() - 1.5).abs() < 1e-12);
        let se = (a.sem.unwrap().powi(2) + b.sem.unwrap().powi(2)).sqrt() / 2.0;
        assert!((s.sem.unwrap() - se).abs() < 1e-12);
        // Welch-Satterthwaite lies between the smaller stratum's dof and the sum
        let dof = s.dof.unwrap();
        assert!((2.0..=4.0).contains(&dof), "{dof}");
    }
}
