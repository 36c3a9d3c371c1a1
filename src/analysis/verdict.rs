//! Verdicts on claims from independent replicates: a claim is `reproduced`, `contradicted` or
//! `unresolved`, decided by a 95 % interval over replicates (Student t with n - 1 degrees of
//! freedom: three seeds give t = 4.30, not 2), never by a point estimate inside a tolerance.
//!
//! - A sign (`positive` / `negative`): reproduced when the interval excludes zero on the
//!   claimed side, contradicted when it excludes zero on the other side, else unresolved.
//! - A value near the paper's (`near`, an equivalence test in the TOST sense): reproduced when
//!   the whole interval lies inside paper +- tolerance, contradicted when the interval and that
//!   band do not meet, else unresolved.
//! - An ordering between two sets (`greater`): Welch's interval of the difference.
//!
//! An unresolved verdict says what would resolve it: the number of replicates at which the
//! observed spread would give an interval narrow enough, if the mean stayed where it is.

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

/// Two-sided 95 % Student t quantile for `dof` degrees of freedom (table to 30, then the
/// normal 1.96 plus its first correction).
pub fn t95(dof: f64) -> f64 {
    const T: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160, 2.145, 2.131,
        2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042,
    ];
    if !(dof >= 1.0) {
        return f64::INFINITY;
    }
    let k = dof.floor() as usize;
    if k <= 30 {
        T[k - 1]
    } else {
        1.96 + 2.4 / dof
    }
}

/// Mean and 95 % interval over replicates; values that do not exist (None, NaN) are counted as
/// missing, not dropped silently.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Estimate {
    pub mean: Option<f64>,
    pub sem: Option<f64>,
    /// Half-width of the 95 % interval (t95 x sem).
    pub half_width: Option<f64>,
    pub n: usize,
    pub missing: usize,
}

impl Estimate {
    pub fn of(values: &[Option<f64>]) -> Estimate {
        let v: Vec<f64> = values.iter().flatten().copied().filter(|x| x.is_finite()).collect();
        let n = v.len();
        let missing = values.len() - n;
        if n == 0 {
            return Estimate { mean: None, sem: None, half_width: None, n, missing };
        }
        let m = v.iter().sum::<f64>() / n as f64;
        if n < 2 {
            return Estimate { mean: Some(m), sem: None, half_width: None, n, missing };
        }
        let var = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n as f64 - 1.0);
        let sem = (var / n as f64).sqrt();
        Estimate { mean: Some(m), sem: Some(sem), half_width: Some(t95(n as f64 - 1.0) * sem), n, missing }
    }
    /// The 95 % interval, if there are at least two values.
    pub fn interval(&self) -> Option<(f64, f64)> {
        Some((self.mean? - self.half_width?, self.mean? + self.half_width?))
    }
    /// Replicates at which an interval of half-width `target` would be reached with the observed
    /// spread (t for large n taken as 2); None without a spread or for a target <= 0.
    pub fn replicates_for(&self, target: f64) -> Option<usize> {
        let sd = self.sem? * (self.n as f64).sqrt();
        if !(target > 0.0) {
            return None;
        }
        let n = ((2.0 * sd / target).powi(2)).ceil() as usize;
        Some(n.max(self.n + 1))
    }
}

/// What a rule decided, with the reason in words.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Decision {
    pub verdict: Verdict,
    pub reason: String,
    /// For an unresolved verdict: what would resolve it.
    pub to_resolve: Option<String>,
}

fn need(e: &Estimate, target: f64, what: &str) -> Option<String> {
    match e.replicates_for(target) {
        Some(n) => Some(format!("about {n} replicates (now {}) for {what}, if the mean stays", e.n)),
        None => Some(format!("at least 2 replicates with a value (now {})", e.n)),
    }
}

/// A sign claim: `positive = true` claims > 0.
pub fn sign(e: &Estimate, positive: bool) -> Decision {
    let want = if positive { "> 0" } else { "< 0" };
    let Some((lo, hi)) = e.interval() else {
        return Decision {
            verdict: Verdict::Unresolved,
            reason: format!("{} replicate(s) with a value: no interval", e.n),
            to_resolve: need(e, f64::NAN, ""),
        };
    };
    let (claimed, other) = if positive { (lo > 0.0, hi < 0.0) } else { (hi < 0.0, lo > 0.0) };
    if claimed {
        Decision {
            verdict: Verdict::Reproduced,
            reason: format!("95 % interval [{lo:.3}, {hi:.3}] {want}"),
            to_resolve: None,
        }
    } else if other {
        Decision {
            verdict: Verdict::Contradicted,
            reason: format!("95 % interval [{lo:.3}, {hi:.3}] excludes 0 on the other side"),
            to_resolve: None,
        }
    } else {
        let m = e.mean.unwrap_or(0.0).abs();
        Decision {
            verdict: Verdict::Unresolved,
            reason: format!("95 % interval [{lo:.3}, {hi:.3}] contains 0"),
            to_resolve: need(e, m, "an interval that excludes 0"),
        }
    }
}

/// An equivalence claim: the value is paper +- tolerance.
pub fn near(e: &Estimate, paper: f64, tolerance: f64) -> Decision {
    let (blo, bhi) = (paper - tolerance, paper + tolerance);
    let Some((lo, hi)) = e.interval() else {
        return Decision {
            verdict: Verdict::Unresolved,
            reason: format!("{} replicate(s) with a value ({} without): no interval", e.n, e.missing),
            to_resolve: need(e, f64::NAN, ""),
        };
    };
    if lo >= blo && hi <= bhi {
        Decision {
            verdict: Verdict::Reproduced,
            reason: format!("95 % interval [{lo:.2}, {hi:.2}] inside [{blo:.2}, {bhi:.2}]"),
            to_resolve: None,
        }
    } else if hi < blo || lo > bhi {
        Decision {
            verdict: Verdict::Contradicted,
            reason: format!("95 % interval [{lo:.2}, {hi:.2}] outside [{blo:.2}, {bhi:.2}]"),
            to_resolve: None,
        }
    } else {
        let m = e.mean.unwrap_or(paper);
        let room = tolerance - (m - paper).abs();
        let to_resolve = if room > 0.0 {
            need(e, room, "an interval inside the band")
        } else {
            need(e, (m - paper).abs() - tolerance, "an interval outside the band")
        };
        Decision {
            verdict: Verdict::Unresolved,
            reason: format!("95 % interval [{lo:.2}, {hi:.2}] overlaps the edge of [{blo:.2}, {bhi:.2}]"),
            to_resolve,
        }
    }
}

/// Welch's 95 % interval of mean(a) - mean(b).
pub fn difference(a: &Estimate, b: &Estimate) -> Option<(f64, f64, f64)> {
    let (ma, mb, sa, sb) = (a.mean?, b.mean?, a.sem?, b.sem?);
    let se2 = sa * sa + sb * sb;
    let dof = if se2 > 0.0 {
        se2 * se2 / (sa.powi(4) / (a.n as f64 - 1.0) + sb.powi(4) / (b.n as f64 - 1.0)).max(1e-300)
    } else {
        (a.n + b.n) as f64 - 2.0
    };
    let h = t95(dof) * se2.sqrt();
    Some((ma - mb, ma - mb - h, ma - mb + h))
}

/// Do two sets (e.g. the two starts) agree? None when either has no interval.
pub fn consistent(a: &Estimate, b: &Estimate) -> Option<bool> {
    difference(a, b).map(|(_, lo, hi)| lo <= 0.0 && hi >= 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::normal;
    use rand::SeedableRng;

    #[test]
    fn t_quantiles() {
        assert_eq!(t95(2.0), 4.303);
        assert!((t95(1000.0) - 1.96).abs() < 0.01);
    }

    #[test]
    fn a_clear_sign_is_reproduced_and_noise_is_unresolved() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(4);
        // effect 1 sigma of the replicate scatter, 20 replicates: t = 4.5, far beyond 2.09
        let sig: Vec<Option<f64>> = (0..20).map(|_| Some(1.0 + normal(&mut rng))).collect();
        assert_eq!(sign(&Estimate::of(&sig), true).verdict, Verdict::Reproduced);
        assert_eq!(sign(&Estimate::of(&sig), false).verdict, Verdict::Contradicted);
        // pure noise: unresolved in at least 90 of 100 trials (5 % false positives expected)
        let mut unresolved = 0;
        for _ in 0..100 {
            let v: Vec<Option<f64>> = (0..6).map(|_| Some(normal(&mut rng))).collect();
            if sign(&Estimate::of(&v), true).verdict == Verdict::Unresolved {
                unresolved += 1;
            }
        }
        assert!(unresolved >= 90, "{unresolved}");
    }

    #[test]
    fn equivalence_needs_the_whole_interval() {
        let e = Estimate::of(&[Some(3.4), Some(3.5), Some(3.6)]);
        assert_eq!(near(&e, 3.5, 1.5).verdict, Verdict::Reproduced);
        assert_eq!(near(&e, 7.0, 1.0).verdict, Verdict::Contradicted);
        let wide = Estimate::of(&[Some(1.0), Some(3.5), Some(6.0)]);
        let d = near(&wide, 3.5, 1.5);
        assert_eq!(d.verdict, Verdict::Unresolved);
        assert!(d.to_resolve.unwrap().contains("replicates"));
        // a missing value is reported, one value gives no interval
        let one = Estimate::of(&[Some(3.5), None]);
        assert_eq!((one.n, one.missing), (1, 1));
        assert_eq!(near(&one, 3.5, 1.5).verdict, Verdict::Unresolved);
    }

    #[test]
    fn welch_difference_and_consistency() {
        let a = Estimate::of(&[Some(1.0), Some(1.1), Some(0.9)]);
        let b = Estimate::of(&[Some(2.0), Some(2.1), Some(1.9)]);
        let (d, lo, hi) = difference(&a, &b).unwrap();
        assert!((d + 1.0).abs() < 1e-12 && hi < 0.0 && lo < hi);
        assert_eq!(consistent(&a, &b), Some(false));
        assert_eq!(consistent(&a, &a), Some(true));
    }
}
