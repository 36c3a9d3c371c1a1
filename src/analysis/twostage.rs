//! Stein's two-stage design (Stein 1945, Ann. Math. Stat. 16, 243): how many independent runs
//! a claim needs, fixed before they run, and the interval that decides it.
//!
//! Stage 1 runs a declared number of runs; of those shown stationary (m1 of them) it takes the
//! standard deviation s1 with nu = m1 - 1 degrees of freedom. That alone fixes the total N
//! (stage 1 included) at which the declared effect is found with the declared power. Stage 2
//! adds the runs N - m1, with fresh seeds. The final interval is
//!
//! ```text
//!     mean(all N runs) +- t_{1 - alpha, nu} s1 / sqrt(N)
//! ```
//!
//! with stage 1's s1 and nu, never a spread re-estimated from all runs. For normal replicates
//! the mean of all runs is independent of s1 and N depends on s1 only, so
//! (mean - mu) sqrt(N) / s1 is exactly Student's t with nu degrees of freedom: adding runs
//! chosen from the first stage's spread does not inflate the level (the unit tests check this
//! by Monte Carlo, with the re-estimated spread beside it for contrast).
//!
//! Rules, each at the verdicts' 95 % interval (one-sided 2.5 % per decision):
//! - `Positive` / `Negative`: reproduced when the interval excludes zero on the claimed side,
//!   contradicted when it excludes zero on the other side; N powers against a true effect of
//!   the declared size on the claimed side.
//! - `Near { centre, tolerance }`: reproduced when the interval lies inside centre +-
//!   tolerance (two one-sided tests), contradicted when interval and band do not meet; N powers
//!   the equivalence at a true mean equal to the centre.

pub use super::verdict::combine;
use super::verdict::{t_quantile, Verdict};
use serde::{Deserialize, Serialize};

/// What a claim's runs must show.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Rule {
    Positive,
    Negative,
    Near { centre: f64, tolerance: f64 },
}

/// The first stage's result for one claim and start: its stationary runs' count, mean and
/// standard deviation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pilot {
    pub runs: usize,
    pub mean: f64,
    pub sd: f64,
}

impl Pilot {
    /// Of per-run values (None = a run not shown stationary, left out). None below two values
    /// or without a spread.
    pub fn of(values: &[Option<f64>]) -> Option<Pilot> {
        let v: Vec<f64> = values.iter().flatten().copied().filter(|x| x.is_finite()).collect();
        if v.len() < 2 {
            return None;
        }
        let m = v.iter().sum::<f64>() / v.len() as f64;
        let var = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (v.len() as f64 - 1.0);
        (var > 0.0).then(|| Pilot { runs: v.len(), mean: m, sd: var.sqrt() })
    }

    fn dof(&self) -> f64 {
        self.runs as f64 - 1.0
    }
}

/// The total stationary runs N (stage 1's included) at which `rule` reaches `power` against
/// `effect` (the sign rules' declared effect; `Near` powers against its tolerance), at the
/// two-sided `level` (0.05: each decision one-sided at 2.5 %). At least the pilot's runs; None
/// when the pilot leaves no degrees of freedom, the effect is not positive, or N exceeds
/// `cap`.
pub fn total_runs(p: &Pilot, rule: Rule, effect: f64, level: f64, power: f64, cap: usize) -> Option<usize> {
    let nu = p.dof();
    if !(nu >= 1.0) || !(p.sd > 0.0) {
        return None;
    }
    let ta = t_quantile(1.0 - level / 2.0, nu);
    let (tb, delta) = match rule {
        Rule::Positive | Rule::Negative => (t_quantile(power, nu), effect),
        // |mean - centre| < tolerance - h with probability `power` at mean = centre
        Rule::Near { tolerance, .. } => (t_quantile(0.5 + power / 2.0, nu), tolerance),
    };
    if !(delta > 0.0) || !delta.is_finite() {
        return None;
    }
    let n = ((ta + tb) * p.sd / delta).powi(2).ceil();
    if !n.is_finite() || n > cap as f64 {
        return None;
    }
    Some((n as usize).max(p.runs))
}

/// The final interval: the mean of every stationary run with stage 1's spread and degrees of
/// freedom.
pub fn interval(p: &Pilot, mean_all: f64, n_all: usize, level: f64) -> (f64, f64) {
    let h = t_quantile(1.0 - level / 2.0, p.dof()) * p.sd / (n_all as f64).sqrt();
    (mean_all - h, mean_all + h)
}

/// The verdict of `rule` on an interval.
pub fn decide(rule: Rule, (lo, hi): (f64, f64)) -> Verdict {
    match rule {
        Rule::Positive if lo > 0.0 => Verdict::Reproduced,
        Rule::Positive if hi < 0.0 => Verdict::Contradicted,
        Rule::Negative if hi < 0.0 => Verdict::Reproduced,
        Rule::Negative if lo > 0.0 => Verdict::Contradicted,
        Rule::Near { centre, tolerance } if lo > centre - tolerance && hi < centre + tolerance => Verdict::Reproduced,
        Rule::Near { centre, tolerance } if hi < centre - tolerance || lo > centre + tolerance => Verdict::Contradicted,
        _ => Verdict::Unresolved,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::normal;
    use rand::SeedableRng;

    /// One two-stage trial on normal replicates: the verdict, and the verdict the same runs
    /// would get from a spread re-estimated over all of them (the naive design).
    fn trial(
        rng: &mut rand_pcg::Pcg64,
        mu: f64,
        sigma: f64,
        n1: usize,
        rule: Rule,
        effect: f64,
    ) -> Option<(Verdict, Verdict, usize)> {
        let mut x: Vec<f64> = (0..n1).map(|_| mu + sigma * normal(rng)).collect();
        let p = Pilot::of(&x.iter().map(|v| Some(*v)).collect::<Vec<_>>())?;
        let n = total_runs(&p, rule, effect, 0.05, 0.8, 100_000)?;
        while x.len() < n {
            x.push(mu + sigma * normal(rng));
        }
        let m = x.iter().sum::<f64>() / n as f64;
        let stein = decide(rule, interval(&p, m, n, 0.05));
        let all = Pilot::of(&x.iter().map(|v| Some(*v)).collect::<Vec<_>>())?;
        let h = t_quantile(0.975, n as f64 - 1.0) * all.sd / (n as f64).sqrt();
        Some((stein, decide(rule, (m - h, m + h)), n))
    }

    /// The rate of `want` over `reps` trials (trials with a degenerate pilot count as not).
    fn rate(
        seed: u64,
        reps: usize,
        mu: f64,
        sigma: f64,
        n1: usize,
        rule: Rule,
        effect: f64,
        want: Verdict,
    ) -> [f64; 2] {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
        let (mut a, mut b) = (0usize, 0usize);
        for _ in 0..reps {
            if let Some((s, naive, _)) = trial(&mut rng, mu, sigma, n1, rule, effect) {
                a += (s == want) as usize;
                b += (naive == want) as usize;
            }
        }
        [a as f64 / reps as f64, b as f64 / reps as f64]
    }

    // 20 000 trials: the binomial sd of a 2.5 % rate is 0.0011; a bound 4 sd above the level
    // fails a design whose level is off by a fifth of its nominal value.
    const REPS: usize = 20_000;
    fn upper(alpha: f64) -> f64 {
        alpha + 4.0 * (alpha * (1.0 - alpha) / REPS as f64).sqrt()
    }

    #[test]
    fn sign_rule_keeps_its_level_at_the_null_boundary() {
        for (i, (n1, sigma, effect)) in [(3, 1.0, 0.5), (4, 1.0, 1.0), (6, 0.3, 0.1), (4, 2.0, 0.4)].iter().enumerate()
        {
            let [stein, naive] =
                rate(10 + i as u64, REPS, 0.0, *sigma, *n1, Rule::Positive, *effect, Verdict::Reproduced);
            // exact for normal data: the rate sits at the nominal 2.5 %, not far below it
            assert!(
                stein <= upper(0.025) && stein >= 0.025 - 4.0 * (0.025f64 * 0.975 / REPS as f64).sqrt(),
                "n1 {n1}, sigma {sigma}, effect {effect}: Stein's false positive rate {stein} (naive {naive})"
            );
            let [neg, _] = rate(20 + i as u64, REPS, 0.0, *sigma, *n1, Rule::Negative, *effect, Verdict::Reproduced);
            assert!(neg <= upper(0.025), "negative rule: {neg}");
        }
    }

    #[test]
    fn near_rule_keeps_its_level_at_the_band_edge() {
        let rule = Rule::Near { centre: 2.0, tolerance: 0.5 };
        for (i, (n1, sigma)) in [(3, 0.4), (4, 1.0), (6, 0.2)].iter().enumerate() {
            for edge in [1.5, 2.5] {
                let [stein, naive] = rate(30 + i as u64, REPS, edge, *sigma, *n1, rule, 0.0, Verdict::Reproduced);
                assert!(stein <= upper(0.025), "n1 {n1}, sigma {sigma}, edge {edge}: {stein} (naive {naive})");
            }
        }
    }

    #[test]
    fn the_planned_runs_reach_the_declared_power() {
        // at a true effect equal to the declared one, Stein's N gives at least 80 % power
        for (i, (n1, sigma, effect)) in [(3, 1.0, 0.5), (4, 0.5, 0.5), (6, 0.3, 0.1)].iter().enumerate() {
            let [p, _] = rate(40 + i as u64, 4000, *effect, *sigma, *n1, Rule::Positive, *effect, Verdict::Reproduced);
            assert!(p >= 0.8 - 4.0 * (0.16f64 / 4000.0).sqrt(), "n1 {n1}: power {p}");
        }
        let rule = Rule::Near { centre: 2.0, tolerance: 0.5 };
        let [p, _] = rate(50, 4000, 2.0, 0.6, 4, rule, 0.0, Verdict::Reproduced);
        assert!(p >= 0.8 - 4.0 * (0.16f64 / 4000.0).sqrt(), "near: power {p}");
    }

    #[test]
    fn runs_follow_the_textbook_formula() {
        // nu = 3: t_{0.975} = 3.182, t_{0.8} = 0.978; sd = delta gives (4.160)^2 = 17.3 -> 18
        let p = Pilot { runs: 4, mean: 0.0, sd: 1.0 };
        assert_eq!(total_runs(&p, Rule::Positive, 1.0, 0.05, 0.8, 1000), Some(18));
        // never fewer than the pilot; None past the cap or without degrees of freedom
        assert_eq!(total_runs(&p, Rule::Positive, 100.0, 0.05, 0.8, 1000), Some(4));
        assert_eq!(total_runs(&p, Rule::Positive, 0.01, 0.05, 0.8, 1000), None);
        assert_eq!(total_runs(&Pilot { runs: 1, mean: 0.0, sd: 1.0 }, Rule::Positive, 1.0, 0.05, 0.8, 1000), None);
        assert!(Pilot::of(&[Some(1.0), None, Some(1.0)]).is_none(), "no spread, no pilot");
        assert_eq!(Pilot::of(&[Some(1.0), None, Some(3.0)]).map(|p| p.runs), Some(2));
    }

    #[test]
    fn strata_combine_as_an_intersection() {
        use Verdict::*;
        assert_eq!(combine(&[Reproduced, Reproduced]), Reproduced);
        assert_eq!(combine(&[Reproduced, Unresolved]), Unresolved);
        assert_eq!(combine(&[Contradicted, Contradicted]), Contradicted);
        assert_eq!(combine(&[Reproduced, Contradicted]), Unresolved);
        assert_eq!(combine(&[]), Unresolved);
    }
}
