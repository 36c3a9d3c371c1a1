//! Radial distribution functions in a periodic square box (minimum image), with cell lists.
//!
//! Bins are half-open [r_i, r_i + dr), i = 0 .. n_bins, with n_bins = round(r_max / dr).
//! Same type (all, high-high, low-low): ordered pairs i != j, and
//! g = sum_f count_f / sum_f [N_f (N_f - 1) shell / L^2] with shell = pi (r_hi^2 - r_lo^2):
//! counts accumulate over frames and each frame is normalised with its own N (this g tends
//! to 1 for uniform random points; freud calls it "finite_size").
//! Cross (high-low): each (h, l) pair once, g = sum_f count_f / sum_f [N_h N_l shell / L^2].
//!
//! Cell lists of side >= r_max (points sorted by cell), so a frame costs O(N); counts are
//! integers, so the parallel sum is exact and independent of the thread count.

use rayon::prelude::*;

/// Accumulated pair counts and normalisations.
#[derive(Debug, Clone, PartialEq)]
pub struct Rdf {
    pub l: f64,
    pub dr: f64,
    pub n_bins: usize,
    pub count_all: Vec<u64>,
    pub count_hh: Vec<u64>,
    pub count_ll: Vec<u64>,
    pub count_hl: Vec<u64>,
    /// Sums over frames of N (N - 1), N_h (N_h - 1), N_l (N_l - 1), N_h N_l.
    pub pairs_all: f64,
    pub pairs_hh: f64,
    pub pairs_ll: f64,
    pub pairs_hl: f64,
    pub frames: usize,
    /// Smallest number of high and of low cells in any frame.
    pub min_high: usize,
    pub min_low: usize,
}

impl Rdf {
    pub fn new(l: f64, r_max: f64, dr: f64) -> Self {
        let n_bins = (r_max / dr).round().max(1.0) as usize;
        Rdf {
            l,
            dr,
            n_bins,
            count_all: vec![0; n_bins],
            count_hh: vec![0; n_bins],
            count_ll: vec![0; n_bins],
            count_hl: vec![0; n_bins],
            pairs_all: 0.0,
            pairs_hh: 0.0,
            pairs_ll: 0.0,
            pairs_hl: 0.0,
            frames: 0,
            min_high: usize::MAX,
            min_low: usize::MAX,
        }
    }

    pub fn r_max(&self) -> f64 {
        self.n_bins as f64 * self.dr
    }

    /// Add one frame of points with labels (+1 high, -1 low, 0 neither).
    pub fn add_frame(&mut self, pts: &[(f64, f64)], labels: &[i8]) {
        assert_eq!(pts.len(), labels.len());
        let l = self.l;
        let r_max = self.r_max();
        let nc = ((l / r_max).floor() as usize).max(1);
        let side = l / nc as f64;
        // counting sort of the points by cell
        let cell = |x: f64| (((x.rem_euclid(l)) / side) as usize).min(nc - 1);
        let cid: Vec<usize> = pts.iter().map(|p| cell(p.0) + nc * cell(p.1)).collect();
        let mut start = vec![0usize; nc * nc + 1];
        for &c in &cid {
            start[c + 1] += 1;
        }
        for i in 0..nc * nc {
            start[i + 1] += start[i];
        }
        let mut fill = start.clone();
        let mut order = vec![0usize; pts.len()];
        for (i, &c) in cid.iter().enumerate() {
            order[fill[c]] = i;
            fill[c] += 1;
        }
        let sorted: Vec<(f64, f64, i8)> = order.iter().map(|&i| (pts[i].0, pts[i].1, labels[i])).collect();
        // neighbour cells (deduplicated when nc < 3)
        let neigh = |c: usize| -> Vec<usize> {
            let (cx, cy) = (c % nc, c / nc);
            let mut v = Vec::with_capacity(9);
            for dy in [nc - 1, 0, 1] {
                for dx in [nc - 1, 0, 1] {
                    let n = (cx + dx) % nc + nc * ((cy + dy) % nc);
                    if !v.contains(&n) {
                        v.push(n);
                    }
                }
            }
            v
        };
        let nb = self.n_bins;
        let (dr, r2max) = (self.dr, r_max * r_max);
        let half = l / 2.0;
        let hist = (0..nc * nc)
            .into_par_iter()
            .fold(
                || vec![0u64; 4 * nb],
                |mut h, c| {
                    let nbrs = neigh(c);
                    for a in start[c]..start[c + 1] {
                        let (xa, ya, la) = sorted[a];
                        for &n in &nbrs {
                            for b in start[n]..start[n + 1] {
                                if a == b {
                                    continue;
                                }
                                let (xb, yb, lb) = sorted[b];
                                let mut dx = (xa - xb).abs();
                                let mut dy = (ya - yb).abs();
                                if dx > half {
                                    dx = l - dx;
                                }
                                if dy > half {
                                    dy = l - dy;
                                }
                                let r2 = dx * dx + dy * dy;
                                if r2 >= r2max {
                                    continue;
                                }
                                let bin = (r2.sqrt() / dr) as usize;
                                if bin >= nb {
                                    continue;
                                }
                                h[bin] += 1;
                                if la == 1 && lb == 1 {
                                    h[nb + bin] += 1;
                                } else if la == -1 && lb == -1 {
                                    h[2 * nb + bin] += 1;
                                } else if la == 1 && lb == -1 {
                                    h[3 * nb + bin] += 1;
                                }
                            }
                        }
                    }
                    h
                },
            )
            .reduce(
                || vec![0u64; 4 * nb],
                |mut a, b| {
                    for (x, y) in a.iter_mut().zip(b) {
                        *x += y;
                    }
                    a
                },
            );
        for i in 0..nb {
            self.count_all[i] += hist[i];
            self.count_hh[i] += hist[nb + i];
            self.count_ll[i] += hist[2 * nb + i];
            self.count_hl[i] += hist[3 * nb + i];
        }
        let n = pts.len() as f64;
        let nh = labels.iter().filter(|&&x| x == 1).count();
        let nl = labels.iter().filter(|&&x| x == -1).count();
        self.pairs_all += n * (n - 1.0);
        self.pairs_hh += nh as f64 * (nh as f64 - 1.0);
        self.pairs_ll += nl as f64 * (nl as f64 - 1.0);
        self.pairs_hl += nh as f64 * nl as f64;
        self.frames += 1;
        self.min_high = self.min_high.min(nh);
        self.min_low = self.min_low.min(nl);
    }

    fn g(&self, counts: &[u64], pairs: f64) -> Vec<f64> {
        let area = self.l * self.l;
        (0..self.n_bins)
            .map(|i| {
                let (lo, hi) = (i as f64 * self.dr, (i + 1) as f64 * self.dr);
                let shell = std::f64::consts::PI * (hi * hi - lo * lo);
                if pairs > 0.0 {
                    counts[i] as f64 * area / (pairs * shell)
                } else {
                    f64::NAN
                }
            })
            .collect()
    }
    pub fn g_all(&self) -> Vec<f64> {
        self.g(&self.count_all, self.pairs_all)
    }
    pub fn g_hh(&self) -> Vec<f64> {
        self.g(&self.count_hh, self.pairs_hh)
    }
    pub fn g_ll(&self) -> Vec<f64> {
        self.g(&self.count_ll, self.pairs_ll)
    }
    pub fn g_hl(&self) -> Vec<f64> {
        self.g(&self.count_hl, self.pairs_hl)
    }
    pub fn r_center(&self) -> Vec<f64> {
        (0..self.n_bins).map(|i| (i as f64 + 0.5) * self.dr).collect()
    }
}

/// Segregation length from g_cross: the first bin with r_lo >= r_excl where g rises above 1
/// from <= 1 in the previous bin. Returns (bin centre, linear interpolation of the crossing
/// between the two bin centres) or None when there is no upward crossing.
pub fn segregation_length(r_center: &[f64], g: &[f64], dr: f64, r_excl: f64) -> Option<(f64, f64)> {
    for i in 1..g.len() {
        let r_lo = r_center[i] - dr / 2.0;
        if r_lo + 1e-12 < r_excl {
            continue;
        }
        if g[i - 1] <= 1.0 && g[i] > 1.0 {
            let t = (1.0 - g[i - 1]) / (g[i] - g[i - 1]);
            return Some((r_center[i], r_center[i - 1] + t * (r_center[i] - r_center[i - 1])));
        }
    }
    None
}

/// Position of the maximum of g beyond r_excl.
pub fn max_position(r_center: &[f64], g: &[f64], dr: f64, r_excl: f64) -> Option<f64> {
    let mut best: Option<(f64, f64)> = None;
    for i in 0..g.len() {
        if r_center[i] - dr / 2.0 + 1e-12 < r_excl || !g[i].is_finite() {
            continue;
        }
        if best.is_none_or(|b| g[i] > b.1) {
            best = Some((r_center[i], g[i]));
        }
    }
    best.map(|b| b.0)
}

/// Least-squares parabola y = a + b x + c x^2 through the points; its vertex when it opens
/// downwards (c < 0), else None.
pub fn parabola_vertex(x: &[f64], y: &[f64]) -> Option<f64> {
    let n = x.len();
    if n < 3 || y.len() != n {
        return None;
    }
    // centred abscissa for conditioning
    let xm = x.iter().sum::<f64>() / n as f64;
    let mut s = [0.0f64; 5];
    let mut t = [0.0f64; 3];
    for (xi, yi) in x.iter().zip(y) {
        let u = xi - xm;
        let mut p = 1.0;
        for (k, sk) in s.iter_mut().enumerate() {
            *sk += p;
            if k < 3 {
                t[k] += p * yi;
            }
            p *= u;
        }
    }
    // normal equations [[s0 s1 s2] [s1 s2 s3] [s2 s3 s4]] (a b c) = t, by Cramer's rule
    let det3 = |m: [[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let det = det3([[s[0], s[1], s[2]], [s[1], s[2], s[3]], [s[2], s[3], s[4]]]);
    if det.abs() < 1e-300 {
        return None;
    }
    let b = det3([[s[0], t[0], s[2]], [s[1], t[1], s[3]], [s[2], t[2], s[4]]]) / det;
    let c = det3([[s[0], s[1], t[0]], [s[1], s[2], t[1]], [s[2], s[3], t[2]]]) / det;
    (c < 0.0).then(|| xm - b / (2.0 * c))
}

/// Position of the maximum of g over the bins whose lower edge is >= `r_min` and whose centre
/// is <= `r_hi`, from a smooth fit: the maximum of the running mean over 2 h + 1 bins (h =
/// round(half_width / dr)) locates it, a least-squares parabola through those bins of g places
/// it. Where the parabola opens upwards or puts its vertex outside those bins, the running
/// mean's maximum is the answer. None without 2 h + 1 consecutive finite bins in range.
pub fn fitted_max_position(
    r_center: &[f64],
    g: &[f64],
    dr: f64,
    r_min: f64,
    r_hi: f64,
    half_width: f64,
) -> Option<f64> {
    let h = ((half_width / dr).round() as usize).max(1);
    let idx: Vec<usize> = (0..g.len())
        .filter(|&i| r_center[i] - dr / 2.0 + 1e-12 >= r_min && r_center[i] <= r_hi + 1e-12 && g[i].is_finite())
        .collect();
    if idx.len() < 2 * h + 1 {
        return None;
    }
    let mut best: Option<(usize, f64)> = None;
    for w in idx.windows(2 * h + 1) {
        if w[2 * h] - w[0] != 2 * h {
            continue; // a gap (a non-finite bin) inside the window
        }
        let m = w.iter().map(|&i| g[i]).sum::<f64>() / (2 * h + 1) as f64;
        if best.is_none_or(|b| m > b.1) {
            best = Some((w[h], m));
        }
    }
    let (c, _) = best?;
    let xs: Vec<f64> = (c - h..=c + h).map(|i| r_center[i]).collect();
    let ys: Vec<f64> = (c - h..=c + h).map(|i| g[i]).collect();
    match parabola_vertex(&xs, &ys) {
        Some(v) if v >= xs[0] && v <= xs[2 * h] => Some(v),
        _ => Some(r_center[c]),
    }
}

#[cfg(test)]
mod fit_tests {
    use super::*;

    #[test]
    fn the_parabola_finds_a_vertex_between_bins() {
        let x: Vec<f64> = (0..7).map(|i| i as f64 * 0.1).collect();
        let y: Vec<f64> = x.iter().map(|v| 2.0 - (v - 0.33f64).powi(2)).collect();
        assert!((parabola_vertex(&x, &y).unwrap() - 0.33).abs() < 1e-9);
        let up: Vec<f64> = x.iter().map(|v| (v - 0.33f64).powi(2)).collect();
        assert_eq!(parabola_vertex(&x, &up), None);
    }

    #[test]
    fn a_noisy_broad_maximum_is_placed_by_the_fit() {
        // g = 1 + 0.2 cos(2 pi (r - 3) / 6): maximum at r = 3, flat-topped over bins of 0.1
        let dr = 0.1;
        let r: Vec<f64> = (0..100).map(|i| (i as f64 + 0.5) * dr).collect();
        let g: Vec<f64> = r
            .iter()
            .enumerate()
            .map(|(i, v)| {
                1.0 + 0.2 * (2.0 * std::f64::consts::PI * (v - 3.0) / 6.0).cos()
                    + 0.01 * ((i * 7919 % 13) as f64 / 6.0 - 1.0)
            })
            .collect();
        let m = fitted_max_position(&r, &g, dr, 1.0, 6.0, 0.5).unwrap();
        assert!((m - 3.0).abs() < 0.15, "{m}");
    }
}

/// Mean of g_cross / g_all - 1 over the bins with centres in [lo, hi] (and g_all > 0).
pub fn depletion(r: &[f64], g_hl: &[f64], g_all: &[f64], lo: f64, hi: f64) -> Option<f64> {
    let v: Vec<f64> = r
        .iter()
        .zip(g_hl.iter().zip(g_all))
        .filter(|(r, (x, a))| **r >= lo && **r <= hi && **a > 0.0 && x.is_finite())
        .map(|(_, (x, a))| x / a - 1.0)
        .collect();
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}
