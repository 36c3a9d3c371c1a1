//! High / low labels from per-cell pressures: per frame, the top `high_fraction` of the cells
//! with a finite pressure are +1 (high), the bottom `low_fraction` are -1 (low), the rest 0.
//! The counts are floor(fraction x n); ties are broken by cell index, so labels are a pure
//! function of the values.

/// Labels (+1 high, -1 low, 0 neither, 0 for NaN) of one frame.
pub fn labels(values: &[f64], high_fraction: f64, low_fraction: f64) -> Vec<i8> {
    let mut idx: Vec<usize> = (0..values.len()).filter(|&i| values[i].is_finite()).collect();
    idx.sort_by(|&a, &b| values[a].total_cmp(&values[b]).then(a.cmp(&b)));
    let n = idx.len();
    let nh = (high_fraction * n as f64).floor() as usize;
    let nl = (low_fraction * n as f64).floor() as usize;
    let mut out = vec![0i8; values.len()];
    for &i in &idx[..nl.min(n)] {
        out[i] = -1;
    }
    for &i in &idx[n - nh.min(n)..] {
        out[i] = 1;
    }
    out
}

/// How many values are equal to a value on the other side of a cut of `labels` (the low cut
/// after the lowest `low_fraction`, the high cut before the highest `high_fraction`): 0 when
/// both cuts fall between distinct values, so the labels do not depend on the order of ties.
pub fn ties_across_cuts(values: &[f64], high_fraction: f64, low_fraction: f64) -> usize {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    let nh = ((high_fraction * n as f64).floor() as usize).min(n);
    let nl = ((low_fraction * n as f64).floor() as usize).min(n);
    let tied = |cut: usize| -> usize {
        if cut == 0 || cut >= n || v[cut - 1] != v[cut] {
            return 0;
        }
        v.iter().filter(|&&x| x == v[cut]).count()
    };
    tied(nl) + tied(n - nh)
}

#[cfg(test)]
mod tests {
    #[test]
    fn quartiles() {
        let v: Vec<f64> = (0..8).map(|i| i as f64).collect();
        assert_eq!(super::labels(&v, 0.25, 0.25), vec![-1, -1, 0, 0, 0, 0, 1, 1]);
        let w = [1.0, f64::NAN, 3.0, 2.0, 0.0];
        assert_eq!(super::labels(&w, 0.25, 0.25), vec![0, 0, 1, 0, -1]);
        assert_eq!(super::ties_across_cuts(&v, 0.25, 0.25), 0);
        assert_eq!(super::ties_across_cuts(&[2.0; 8], 0.25, 0.25), 16);
        assert_eq!(super::ties_across_cuts(&[0.0, 1.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0], 0.25, 0.25), 2);
    }
}
