//! Structure factor of a periodic scalar field on an L x L grid.
//!
//! S(k) = |FFT2(f - mean f)|^2 / Npoints (unnormalised forward FFT), k integer wave vectors,
//! q = 2 pi |k| / L. Radial average: mode k goes to bin n = round(|k|), n = 1 .. L/2, k = 0
//! excluded; each bin reports its number of modes. Parseval: sum over all modes of S / Npoints
//! equals the variance of f.
//!
//! A real FFT along rows (realfft) and a complex FFT along the columns of the half spectrum
//! (rustfft); each half-spectrum column kx in 1 .. ceil(L/2)-1 stands for two modes (kx, -kx).

use realfft::RealFftPlanner;
use rustfft::num_complex::Complex;
use rustfft::FftPlanner;

/// Radially binned S: index n = 0 .. L/2 (bin 0 unused), sums and mode counts.
#[derive(Debug, Clone, PartialEq)]
pub struct RadialS {
    pub l: usize,
    /// Mean S over the modes of each bin (NaN where no mode).
    pub s: Vec<f64>,
    pub n_modes: Vec<u64>,
    /// sum of S over all modes / Npoints, and the variance of f (Parseval check).
    pub parseval_sum: f64,
    pub variance: f64,
}

/// S(k) of one square field (row-major, L x L).
pub fn structure_factor(field: &[f64], l: usize) -> RadialS {
    assert_eq!(field.len(), l * l, "field must be L x L");
    let np = (l * l) as f64;
    let mean = field.iter().sum::<f64>() / np;
    let variance = field.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / np;
    let nh = l / 2 + 1;
    let mut rp = RealFftPlanner::<f64>::new();
    let r2c = rp.plan_fft_forward(l);
    let mut half = vec![Complex::new(0.0, 0.0); l * nh];
    let mut row_in = vec![0.0; l];
    let mut scratch = r2c.make_scratch_vec();
    for y in 0..l {
        for x in 0..l {
            row_in[x] = field[y * l + x] - mean;
        }
        r2c.process_with_scratch(&mut row_in, &mut half[y * nh..(y + 1) * nh], &mut scratch).expect("fft sizes");
    }
    let mut cp = FftPlanner::<f64>::new();
    let c2c = cp.plan_fft_forward(l);
    let mut col = vec![Complex::new(0.0, 0.0); l];
    let nb = l / 2 + 1;
    let mut sum = vec![0.0f64; nb];
    let mut modes = vec![0u64; nb];
    let mut total = 0.0f64;
    for kx in 0..nh {
        for y in 0..l {
            col[y] = half[y * nh + kx];
        }
        c2c.process(&mut col);
        // modes (kx, ky) and, unless kx is 0 or the Nyquist column, (-kx, -ky)
        let twin = kx != 0 && !(l % 2 == 0 && kx == l / 2);
        let weight = if twin { 2 } else { 1 };
        for (iy, c) in col.iter().enumerate() {
            let ky = if iy <= l / 2 { iy as f64 } else { iy as f64 - l as f64 };
            let s = c.norm_sqr() / np;
            total += weight as f64 * s;
            if kx == 0 && iy == 0 {
                continue;
            }
            let n = ((kx as f64).hypot(ky)).round() as usize;
            if n < nb {
                sum[n] += weight as f64 * s;
                modes[n] += weight;
            }
        }
    }
    let s = sum.iter().zip(&modes).map(|(s, &m)| if m > 0 { s / m as f64 } else { f64::NAN }).collect();
    RadialS { l, s, n_modes: modes, parseval_sum: total / np, variance }
}

/// A peak of the radial S: its bin, q and wavelength (lattice units).
#[derive(Debug, Clone, PartialEq)]
pub struct Peak {
    pub n: usize,
    pub q: f64,
    pub wavelength: f64,
}

/// Low-q and high-q peaks: the maximum of S over bins with wavelength >= `split` (low q) and
/// over the rest (high q). The low-q one is None ("unresolved") when its maximum sits in the
/// first `unresolved_bins` bins, i.e. the box does not resolve it.
pub fn peaks(s: &RadialS, split: f64, unresolved_bins: usize) -> (Option<Peak>, Option<Peak>, usize) {
    let l = s.l as f64;
    let n_split = (l / split).floor() as usize;
    let argmax = |lo: usize, hi: usize| -> Option<usize> {
        (lo..=hi.min(s.s.len() - 1)).filter(|&n| s.s[n].is_finite()).max_by(|&a, &b| s.s[a].total_cmp(&s.s[b]))
    };
    let mk = |n: usize| Peak { n, q: 2.0 * std::f64::consts::PI * n as f64 / l, wavelength: l / n as f64 };
    let low_n = if n_split >= 1 { argmax(1, n_split) } else { None };
    let high = argmax(n_split + 1, s.s.len() - 1).map(mk);
    let low = low_n.filter(|&n| n > unresolved_bins).map(mk);
    (low, high, low_n.unwrap_or(0))
}

/// Mean of several radial S (same L), bin by bin.
pub fn average(list: &[RadialS]) -> RadialS {
    let first = &list[0];
    let k = list.len() as f64;
    let mut out = first.clone();
    for i in 0..out.s.len() {
        out.s[i] = list.iter().map(|r| r.s[i]).sum::<f64>() / k;
    }
    out.parseval_sum = list.iter().map(|r| r.parseval_sum).sum::<f64>() / k;
    out.variance = list.iter().map(|r| r.variance).sum::<f64>() / k;
    out
}

/// Structure factor of points at the four lowest-q modes of an `l` box, (+-1, 0) and (0, +-1)
/// (|q| = 2 pi / L), averaged: S = |sum_j w_j exp(i q . r_j)|^2 / sum_j w_j^2 with weights
/// w_j = 1 (density: 1 for uncorrelated points, about 0 for a lattice) or, given `values`, the
/// deviations v_j - mean(v) (a per-cell scalar field: 1 for values uncorrelated in space). This
/// is the box-scale fluctuation that a random placement starts with and that decays as L^2.
pub fn lowest_q(pts: &[(f64, f64)], l: f64, values: Option<&[f64]>) -> f64 {
    if pts.is_empty() {
        return f64::NAN;
    }
    let w: Vec<f64> = match values {
        None => vec![1.0; pts.len()],
        Some(v) => {
            let m = v.iter().sum::<f64>() / v.len() as f64;
            v.iter().map(|x| x - m).collect()
        }
    };
    let norm: f64 = w.iter().map(|x| x * x).sum();
    if norm <= 0.0 {
        return f64::NAN;
    }
    let k = 2.0 * std::f64::consts::PI / l;
    let (mut cx, mut sx, mut cy, mut sy) = (0.0, 0.0, 0.0, 0.0);
    for (&(x, y), &wj) in pts.iter().zip(&w) {
        cx += wj * (k * x).cos();
        sx += wj * (k * x).sin();
        cy += wj * (k * y).cos();
        sy += wj * (k * y).sin();
    }
    (cx * cx + sx * sx + cy * cy + sy * sy) / 2.0 / norm
}
