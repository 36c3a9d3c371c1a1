//! Replicate statistics: mean, standard deviation and standard error of the mean over
//! independent runs.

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
