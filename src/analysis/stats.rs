//! Replicate statistics: mean and standard error of the mean over independent runs, and a
//! seeded bootstrap for derived numbers (crossover and segregation lengths).

use rand::{RngExt, SeedableRng};

/// Mean of the finite values (NaN if none).
pub fn mean(v: &[f64]) -> f64 {
    let f: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if f.is_empty() {
        f64::NAN
    } else {
        f.iter().sum::<f64>() / f.len() as f64
    }
}

/// Standard error of the mean of the finite values: sd / sqrt(n), sd with n - 1 (NaN if n < 2).
pub fn sem(v: &[f64]) -> f64 {
    let f: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    let n = f.len();
    if n < 2 {
        return f64::NAN;
    }
    let m = f.iter().sum::<f64>() / n as f64;
    let var = f.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n as f64 - 1.0);
    (var / n as f64).sqrt()
}

/// Sample standard deviation (n - 1).
pub fn sd(v: &[f64]) -> f64 {
    sem(v) * (v.iter().filter(|x| x.is_finite()).count() as f64).sqrt()
}

/// Percentile bootstrap interval (2.5 %, 97.5 %) of `stat` over resampled replicates;
/// resamples where `stat` is None are dropped; None if fewer than half survive.
pub fn bootstrap<T: Clone>(
    items: &[T],
    n_boot: usize,
    seed: u64,
    stat: impl Fn(&[T]) -> Option<f64>,
) -> Option<(f64, f64)> {
    if items.is_empty() {
        return None;
    }
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    let mut vals = Vec::with_capacity(n_boot);
    let mut sample = Vec::with_capacity(items.len());
    for _ in 0..n_boot {
        sample.clear();
        for _ in 0..items.len() {
            sample.push(items[rng.random_range(0..items.len())].clone());
        }
        if let Some(v) = stat(&sample) {
            if v.is_finite() {
                vals.push(v);
            }
        }
    }
    if vals.len() * 2 < n_boot {
        return None;
    }
    vals.sort_by(f64::total_cmp);
    let q = |p: f64| vals[((p * (vals.len() - 1) as f64).round() as usize).min(vals.len() - 1)];
    Some((q(0.025), q(0.975)))
}

#[cfg(test)]
mod tests {
    #[test]
    fn mean_sem() {
        let v = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(super::mean(&v), 2.5);
        // sd = sqrt(5/3), sem = sd / 2
        assert!((super::sem(&v) - (5.0f64 / 3.0).sqrt() / 2.0).abs() < 1e-15);
    }
}
