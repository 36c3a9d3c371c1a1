//! Structure factor of a periodic scalar field on an L x L grid.
//!
//! S(k) = |FFT2(f - mean f)|^2 / Npoints (unnormalised forward FFT), k integer wave vectors,
//! q = 2 pi |k| / L. Radial average: mode k goes to bin n = round(|k|), n = 1 .. L/2, k = 0
//! excluded; each bin reports its number of modes. Parseval: sum over all modes of S / Npoints
//! equals the variance of f.
//!
//! A real FFT along rows (realfft) and a complex FFT along the columns of the half spectrum
//! (rustfft); each half-spectrum column kx in 1 .. ceil(L/2)-1 stands for two modes (kx, -kx).
//! Rows, and blocks of columns, run in parallel; the radial sums add up block by block in a
//! fixed order (bitwise the same for any thread count).

use ndarray::ArrayView2;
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

/// Half-spectrum columns per block of the column pass: a block is gathered into contiguous
/// columns, transformed and binned by one thread; blocks are summed in their order, so the
/// result is the same for any thread count.
const COLUMN_BLOCK: usize = 16;

/// S(k) of one square field (L x L; callers refuse other shapes, this panics on them). Rows and
/// column blocks run in parallel (rayon).
pub fn structure_factor(field: ArrayView2<f64>) -> RadialS {
    use rayon::prelude::*;
    let (l, cols) = field.dim();
    assert_eq!(l, cols, "field must be L x L");
    let field = field.as_standard_layout();
    let field = field.as_slice().expect("standard layout is contiguous");
    let np = (l * l) as f64;
    let mean = field.iter().sum::<f64>() / np;
    let variance = field.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / np;
    let nh = l / 2 + 1;
    let r2c = RealFftPlanner::<f64>::new().plan_fft_forward(l);
    let mut half = vec![Complex::new(0.0, 0.0); l * nh];
    half.par_chunks_mut(nh).zip(field.par_chunks(l)).for_each_init(
        || (vec![0.0; l], r2c.make_scratch_vec()),
        |(row, scratch), (out, inp)| {
            for (r, v) in row.iter_mut().zip(inp) {
                *r = v - mean;
            }
            r2c.process_with_scratch(row, out, scratch).expect("fft sizes");
        },
    );
    let c2c = FftPlanner::<f64>::new().plan_fft_forward(l);
    let nb = l / 2 + 1;
    let starts: Vec<usize> = (0..nh).step_by(COLUMN_BLOCK).collect();
    let blocks: Vec<(Vec<f64>, Vec<u64>, f64)> = starts
        .par_iter()
        .map(|&k0| {
            let k1 = (k0 + COLUMN_BLOCK).min(nh);
            let w = k1 - k0;
            // gather the block's columns contiguously (one pass over its rows)
            let mut cols = vec![Complex::new(0.0, 0.0); w * l];
            for y in 0..l {
                for (j, c) in half[y * nh + k0..y * nh + k1].iter().enumerate() {
                    cols[j * l + y] = *c;
                }
            }
            let mut sum = vec![0.0f64; nb];
            let mut modes = vec![0u64; nb];
            let mut total = 0.0f64;
            for (j, col) in cols.chunks_exact_mut(l).enumerate() {
                let kx = k0 + j;
                c2c.process(col);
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
            (sum, modes, total)
        })
        .collect();
    let mut sum = vec![0.0f64; nb];
    let mut modes = vec![0u64; nb];
    let mut total = 0.0f64;
    for (bs, bm, bt) in &blocks {
        for n in 0..nb {
            sum[n] += bs[n];
            modes[n] += bm[n];
        }
        total += bt;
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

#[cfg(test)]
mod thread_tests {
    #[test]
    fn s_of_q_is_bitwise_the_same_on_one_and_two_threads() {
        let l = 96;
        let f: Vec<f64> = (0..l * l).map(|i| ((i * 7919 % 1013) as f64).sin()).collect();
        let pool = |n| rayon::ThreadPoolBuilder::new().num_threads(n).build().unwrap();
        let f = ndarray::Array2::from_shape_vec((l, l), f).unwrap();
        let a = pool(1).install(|| super::structure_factor(f.view()));
        let b = pool(2).install(|| super::structure_factor(f.view()));
        assert_eq!(
            a.s.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
            b.s.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
        );
        assert_eq!(a.parseval_sum.to_bits(), b.parseval_sum.to_bits());
        // Parseval: the modes' S sum to the variance
        assert!((a.parseval_sum - a.variance).abs() < 1e-12 * a.variance);
    }
}

/// ln of the mean S over the bins whose wavelength (D) lies in `band`; None without a bin.
pub fn band_log_mean(q: &[f64], s: &[f64], band: [f64; 2]) -> Option<f64> {
    let v: Vec<f64> = q
        .iter()
        .zip(s)
        .filter(|(q, _)| {
            let l = 2.0 * std::f64::consts::PI / **q;
            l >= band[0] && l <= band[1]
        })
        .map(|(_, s)| *s)
        .collect();
    if v.is_empty() {
        return None;
    }
    let m = v.iter().sum::<f64>() / v.len() as f64;
    (m > 0.0).then(|| m.ln())
}

/// The band contrast of one S(q): ln mean S(peak band) - max over flanks of ln mean S(flank).
pub fn band_contrast(q: &[f64], s: &[f64], peak: [f64; 2], flanks: &[[f64; 2]]) -> Option<f64> {
    let p = band_log_mean(q, s, peak)?;
    let mut f = f64::NEG_INFINITY;
    for b in flanks {
        f = f.max(band_log_mean(q, s, *b)?);
    }
    Some(p - f)
}

/// The ln q of the vertex of a parabola in ln q through ln S over the bins of `allowed`
/// whose q lies within a factor `window` of `centre` (a wave number); None where it opens
/// upwards, has fewer than 3 bins, or puts its vertex outside them.
pub fn sq_fit_vertex(q: &[f64], s: &[f64], allowed: &[usize], centre: f64, window: f64) -> Option<f64> {
    let bins: Vec<usize> = allowed
        .iter()
        .copied()
        .filter(|&i| (q[i] / centre).ln().abs() <= window.ln() + 1e-12 && s[i] > 0.0 && s[i].is_finite())
        .collect();
    if bins.len() < 3 {
        return None;
    }
    let x: Vec<f64> = bins.iter().map(|&i| q[i].ln()).collect();
    let y: Vec<f64> = bins.iter().map(|&i| s[i].ln()).collect();
    let v = super::rdf::parabola_vertex(&x, &y)?;
    (v >= x[0] && v <= x[x.len() - 1]).then_some(v)
}

/// The wavelength (D) of that vertex.
pub fn sq_fit_wavelength(q: &[f64], s: &[f64], allowed: &[usize], centre: f64, window: f64) -> Option<f64> {
    sq_fit_vertex(q, s, allowed, centre, window).map(|v| 2.0 * std::f64::consts::PI / v.exp())
}

/// A window centre that sits on the peak: starting at the wave number `start`, the vertex of
/// the fit to `s` over the window around the current centre, until it moves by less than
/// 1e-9 in ln q (at most 50 steps). None where a fit fails or the centre does not settle.
pub fn sq_fit_centre(q: &[f64], s: &[f64], allowed: &[usize], start: f64, window: f64) -> Option<f64> {
    let mut c = start.ln();
    for _ in 0..50 {
        let v = sq_fit_vertex(q, s, allowed, c.exp(), window)?;
        if (v - c).abs() < 1e-9 {
            return Some(v.exp());
        }
        c = v;
    }
    None
}
