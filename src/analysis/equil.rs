//! Where a time series becomes stationary: automatic equilibration detection after Chodera
//! (J. Chem. Theory Comput. 12, 1799 (2016)). For each candidate start t0 the statistical
//! inefficiency g(t0) of the remaining series is estimated from its autocorrelation, and the
//! start that maximises the effective number of uncorrelated samples N_eff = (T - t0) / g(t0)
//! is taken. Discarding a drifting start costs few samples and removes a bias; discarding a
//! stationary one costs samples, so the maximum sits where the drift ends.

/// Statistical inefficiency g = 1 + 2 sum_t (1 - t/T) C(t) of a series (>= 1), with the sum
/// truncated at the first non-positive autocorrelation C(t) (after at least `min_lag` lags), as
/// in pymbar's estimator. A constant series has g = 1.
pub fn statistical_inefficiency(x: &[f64]) -> f64 {
    let n = x.len();
    if n < 3 {
        return 1.0;
    }
    let m = x.iter().sum::<f64>() / n as f64;
    let d: Vec<f64> = x.iter().map(|v| v - m).collect();
    let var = d.iter().map(|v| v * v).sum::<f64>() / n as f64;
    if var <= 0.0 || !var.is_finite() {
        return 1.0;
    }
    let min_lag = 3;
    let mut g = 1.0;
    for t in 1..n - 1 {
        let c = d[..n - t].iter().zip(&d[t..]).map(|(a, b)| a * b).sum::<f64>() / ((n - t) as f64 * var);
        if c <= 0.0 && t > min_lag {
            break;
        }
        g += 2.0 * c * (1.0 - t as f64 / n as f64);
    }
    g.max(1.0)
}

/// The detected start of stationarity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Equilibration {
    /// First index of the stationary part.
    pub start: usize,
    /// Statistical inefficiency of the stationary part (in samples).
    pub g: f64,
    /// Effective number of uncorrelated samples after `start`.
    pub n_eff: f64,
}

/// Chodera's rule over candidate starts 0, stride, 2 stride, ... up to 3/4 of the series (a
/// stationary part shorter than a quarter of the run is not trusted to estimate g).
pub fn detect(x: &[f64], stride: usize) -> Equilibration {
    let n = x.len();
    let stride = stride.max(1);
    let mut best = Equilibration { start: 0, g: 1.0, n_eff: 0.0 };
    let last = (3 * n / 4).max(1);
    let mut t0 = 0;
    while t0 < last {
        let g = statistical_inefficiency(&x[t0..]);
        let n_eff = (n - t0) as f64 / g;
        if n_eff > best.n_eff {
            best = Equilibration { start: t0, g, n_eff };
        }
        t0 += stride;
    }
    best
}

/// Residual drift of a stationary part: the difference of the means of its two halves in units
/// of its standard error (each half's SE from its own statistical inefficiency). |z| > 3 says
/// the part is not stationary after all.
pub fn half_difference_z(x: &[f64]) -> f64 {
    let n = x.len();
    if n < 8 {
        return f64::NAN;
    }
    let (a, b) = x.split_at(n / 2);
    let se2 = |h: &[f64]| {
        let m = h.iter().sum::<f64>() / h.len() as f64;
        let var = h.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (h.len() as f64 - 1.0);
        (m, var * statistical_inefficiency(h) / h.len() as f64)
    };
    let ((ma, va), (mb, vb)) = (se2(a), se2(b));
    if va + vb <= 0.0 {
        return if ma == mb { 0.0 } else { f64::INFINITY };
    }
    (mb - ma) / (va + vb).sqrt()
}

/// Linear trend of a stationary part.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trend {
    /// Least-squares slope in units of its standard error (the error from the residuals'
    /// variance and statistical inefficiency).
    pub z: f64,
    /// Change over the part (slope x length) relative to its mean.
    pub relative_change: f64,
    /// Effective samples of the residuals (below about 10 the error, hence z, is unreliable).
    pub n_eff: f64,
}

/// The trend of a series. A monotonic drift (a relaxation that has not finished) gives a
/// large |z| even where its own autocorrelation is so long that the halves test has too few
/// effective samples to see it.
pub fn trend(x: &[f64]) -> Trend {
    let n = x.len();
    if n < 8 {
        return Trend { z: f64::NAN, relative_change: f64::NAN, n_eff: n as f64 };
    }
    let tm = (n as f64 - 1.0) / 2.0;
    let xm = x.iter().sum::<f64>() / n as f64;
    let stt: f64 = (0..n).map(|i| (i as f64 - tm).powi(2)).sum();
    let b = (0..n).map(|i| (i as f64 - tm) * (x[i] - xm)).sum::<f64>() / stt;
    let r: Vec<f64> = (0..n).map(|i| x[i] - xm - b * (i as f64 - tm)).collect();
    let var = r.iter().map(|v| v * v).sum::<f64>() / (n as f64 - 2.0);
    let g = statistical_inefficiency(&r);
    let se = (g * var / stt).sqrt();
    let z = if se > 0.0 {
        b / se
    } else if b == 0.0 {
        0.0
    } else {
        b.signum() * f64::INFINITY
    };
    Trend { z, relative_change: b * (n as f64 - 1.0) / xm.abs().max(f64::MIN_POSITIVE), n_eff: n as f64 / g }
}

impl Trend {
    /// Still relaxing: |z| > 4, and either the change is more than 10 % of the mean or the
    /// residuals hold at least 10 effective samples (so that z itself can be trusted).
    pub fn drifting(&self) -> bool {
        self.z.is_finite() && self.z.abs() > 4.0 && (self.relative_change.abs() > 0.1 || self.n_eff >= 10.0)
            || self.z.is_infinite()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// AR(1) noise with correlation `a` per step, unit variance.
    fn ar1(n: usize, a: f64, seed: u64) -> Vec<f64> {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
        let mut x = 0.0;
        let s = (1.0 - a * a).sqrt();
        (0..n)
            .map(|_| {
                x = a * x + s * crate::analysis::normal(&mut rng);
                x
            })
            .collect()
    }

    #[test]
    fn inefficiency_of_ar1_matches_theory() {
        // g = (1 + a) / (1 - a) = 3 for a = 0.5; 20 000 samples: relative SE of g about 5 %
        let g = statistical_inefficiency(&ar1(20_000, 0.5, 1));
        assert!((g - 3.0).abs() < 0.45, "g = {g}");
        let g0 = statistical_inefficiency(&ar1(20_000, 0.0, 2));
        assert!((g0 - 1.0).abs() < 0.2, "g = {g0}");
    }

    #[test]
    fn finds_the_end_of_a_known_transient() {
        // an exponential transient of amplitude 8 sigma and lifetime 40 samples on AR(1) noise
        // (g = 3). The rule must discard at least one lifetime and at most a few, and what it
        // keeps must estimate the true mean 0 without bias: within 3 standard errors.
        for seed in 1..=5 {
            let x: Vec<f64> =
                ar1(1000, 0.5, seed).iter().enumerate().map(|(i, v)| v + 8.0 * (-(i as f64) / 40.0).exp()).collect();
            let e = detect(&x, 5);
            assert!((40..=300).contains(&e.start), "seed {seed}: start {}", e.start);
            let part = &x[e.start..];
            let m = part.iter().sum::<f64>() / part.len() as f64;
            let se = (statistical_inefficiency(part) / part.len() as f64).sqrt();
            assert!(m.abs() < 3.0 * se, "seed {seed}: mean {m} vs se {se}");
            assert!(half_difference_z(part).abs() < 3.0);
        }
    }

    #[test]
    fn stationary_series_keeps_its_start() {
        for seed in 1..=5 {
            let e = detect(&ar1(1000, 0.5, 10 + seed), 5);
            assert!(e.start <= 100, "seed {seed}: start {}", e.start);
        }
    }

    #[test]
    fn trend_test_sees_a_slow_relaxation_and_not_noise() {
        // an unfinished exponential relaxation (lifetime 2000 samples, amplitude 5 sigma over
        // 400 samples: its own correlation time is the whole series)
        let x: Vec<f64> =
            ar1(400, 0.5, 7).iter().enumerate().map(|(i, v)| v + 50.0 * (-(i as f64) / 2000.0).exp()).collect();
        assert!(trend(&x).drifting(), "{:?}", trend(&x));
        // noise around a mean of 10: drifting in at most 1 of 50 series
        let big = (0..50)
            .filter(|s| {
                let y: Vec<f64> = ar1(400, 0.5, 100 + s).iter().map(|v| v + 10.0).collect();
                trend(&y).drifting()
            })
            .count();
        assert!(big <= 1, "{big}");
    }

    #[test]
    fn a_drift_to_the_end_is_seen() {
        // a linear drift through the whole series: the second half differs from the first
        let x: Vec<f64> = ar1(1000, 0.5, 3).iter().enumerate().map(|(i, v)| v + i as f64 * 0.01).collect();
        assert!(half_difference_z(&x).abs() > 3.0);
    }
}
