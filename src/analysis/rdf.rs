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
