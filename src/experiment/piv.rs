//! Particle image velocimetry by FFT cross-correlation (Willert & Gharib 1991; multi-pass
//! window deformation after Scarano 2002; validation after Westerweel & Scarano 2005).
//!
//! Each pass tiles the image with square interrogation windows of side w at step
//! `w (1 - overlap)` (the tiling is centred, leftover pixels split evenly), subtracts each
//! window's mean and correlates frame A's window with frame B's by real FFTs:
//! `c = IFFT(conj(FFT a) FFT b)`, whose peak sits at the displacement of B relative to A.
//! The peak is located to sub-pixel precision by a 3-point Gaussian fit per axis (parabolic
//! where a neighbour is not positive). After each pass the normalised median test
//! (`|u - median| / (median residual + 0.1 px) > threshold` on either component, 3 x 3
//! neighbours) flags outliers, which are replaced by the median of their valid neighbours.
//! The default threshold is 3 (PIVlab's default), not Westerweel & Scarano's universal 2: on
//! the shipped MDCK bead pair, 2 replaced 12 % of the vectors (sharp displacement gradients at
//! cell edges) and 3 replaced 3 %. From the second
//! pass on, the previous field (bilinear between nodes) deforms both images symmetrically,
//! `A'(x) = A(x - d/2)`, `B'(x) = B(x + d/2)` (Lanczos-3 intensity interpolation), and the
//! correlation measures the residual, which is added to the predictor. The last window size
//! is repeated `final_iterations` times (default 1: on the synthetic 512^2 case a second
//! iteration changed the RMS error from 0.027 to 0.029 px, i.e. nothing, at 1.6x the cost).
//!
//! Units: px and px per frame pair. Coordinates are 0-based pixel indices of the window centre
//! (a pixel's centre is at its integer index); image convention, **y down**: v > 0 means
//! motion toward larger row index (down the image), as PIVlab and OpenPIV report it.

use super::image::Image;
use ndarray::Array2;
use rayon::prelude::*;
use realfft::num_complex::Complex;
use realfft::RealFftPlanner;
use rustfft::FftPlanner;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_options_fail_with_typed_variants() {
        let img = |w, h| Image::new(w, h, vec![0.0; w * h]);
        let (a, b) = (img(64, 48), img(64, 48));
        let run = |o: PivOptions| piv(&a, &b, &o).unwrap_err();
        assert_eq!(
            piv(&a, &img(48, 64), &PivOptions::default()).unwrap_err(),
            PivError::FrameSizes { a: (64, 48), b: (48, 64) }
        );
        assert_eq!(run(PivOptions { passes: vec![], ..Default::default() }), PivError::NoPass);
        assert_eq!(run(PivOptions { overlap: 0.95, ..Default::default() }), PivError::Overlap(0.95));
        assert_eq!(run(PivOptions { passes: vec![12, 7], ..Default::default() }), PivError::Window(7));
        assert_eq!(
            run(PivOptions::default()),
            PivError::WindowTooLarge { window: 64, width: 64, height: 48 },
            "the first pass (64 px) is taller than the image"
        );
    }

    #[test]
    fn fast_lanczos_weights_match_the_definition() {
        use std::f64::consts::PI;
        for t in [0.0, 0.1, 0.35, 0.5, 0.65, 0.99] {
            let w = super::lanczos_weights(t);
            let mut r = [0.0; 6];
            for (k, v) in r.iter_mut().enumerate() {
                let x: f64 = t - (k as f64 - 2.0);
                *v =
                    if x.abs() < 1e-12 { 1.0 } else { 3.0 * (PI * x).sin() * (PI * x / 3.0).sin() / (PI * PI * x * x) };
            }
            let sum: f64 = r.iter().sum();
            for k in 0..6 {
                assert!((w[k] - r[k] / sum).abs() < 1e-12, "t {t} k {k}: {} vs {}", w[k], r[k] / sum);
            }
        }
    }
}

/// Why PIV cannot run on a pair with these options; each names the value and the limit.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PivError {
    #[error("PIV frames differ in size: {} x {} and {} x {}", a.0, a.1, b.0, b.1)]
    FrameSizes { a: (usize, usize), b: (usize, usize) },
    #[error("PIV needs at least one pass and one final iteration")]
    NoPass,
    #[error("PIV overlap must be in [0, 0.95), found {0}")]
    Overlap(f64),
    #[error("PIV window must be even and >= 8 px, found {0}")]
    Window(usize),
    #[error("PIV window {window} px does not fit the {width} x {height} image")]
    WindowTooLarge { window: usize, width: usize, height: usize },
}

#[derive(Debug, Clone)]
pub struct PivOptions {
    /// Window side of each pass (px), e.g. [64, 32].
    pub passes: Vec<usize>,
    /// Overlap fraction of neighbouring windows (0.5 = 50 %).
    pub overlap: f64,
    /// How many times the last window size is run (>= 1).
    pub final_iterations: usize,
    pub median_threshold: f64,
    pub median_eps: f64,
}

impl Default for PivOptions {
    fn default() -> Self {
        PivOptions { passes: vec![64, 32], overlap: 0.5, final_iterations: 1, median_threshold: 3.0, median_eps: 0.1 }
    }
}

/// A displacement field on the window-centre grid.
#[derive(Debug, Clone)]
pub struct PivField {
    /// Centre x of each column, centre y of each row (px, 0-based).
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    /// Displacements, rows x cols (px per pair; v positive down).
    pub u: Array2<f64>,
    pub v: Array2<f64>,
    /// Vectors replaced after the median test, in the last pass.
    pub replaced: Array2<bool>,
    pub window: usize,
    pub step: usize,
}

impl PivField {
    pub fn rows(&self) -> usize {
        self.y.len()
    }
    pub fn cols(&self) -> usize {
        self.x.len()
    }

    /// Bilinear interpolation of (u, v) at (px, py); clamped to the outermost nodes.
    pub fn interp(&self, px: f64, py: f64) -> (f64, f64) {
        let locate = |c: &[f64], p: f64| -> (usize, f64) {
            if c.len() == 1 || p <= c[0] {
                return (0, 0.0);
            }
            let step = c[1] - c[0];
            let f = (p - c[0]) / step;
            let i = (f.floor() as usize).min(c.len() - 2);
            (i, (f - i as f64).min(1.0))
        };
        let (i, fx) = locate(&self.x, px);
        let (j, fy) = locate(&self.y, py);
        let (i1, j1) = ((i + 1).min(self.cols() - 1), (j + 1).min(self.rows() - 1));
        let g = |f: &Array2<f64>| {
            let a = f[[j, i]] * (1.0 - fx) + f[[j, i1]] * fx;
            let b = f[[j1, i]] * (1.0 - fx) + f[[j1, i1]] * fx;
            a * (1.0 - fy) + b * fy
        };
        (g(&self.u), g(&self.v))
    }
}

/// Window starts along one axis of length `n` for windows of `w` at `step`, centred.
fn starts(n: usize, w: usize, step: usize) -> Vec<usize> {
    let count = (n - w) / step + 1;
    let off = (n - (w + (count - 1) * step)) / 2;
    (0..count).map(|k| off + k * step).collect()
}

/// Run PIV on one image pair.
pub fn piv(a: &Image, b: &Image, opt: &PivOptions) -> Result<PivField, PivError> {
    if (a.width, a.height) != (b.width, b.height) {
        return Err(PivError::FrameSizes { a: (a.width, a.height), b: (b.width, b.height) });
    }
    if opt.passes.is_empty() || opt.final_iterations == 0 {
        return Err(PivError::NoPass);
    }
    if !(0.0..0.95).contains(&opt.overlap) {
        return Err(PivError::Overlap(opt.overlap));
    }
    for &w in &opt.passes {
        if w < 8 || w % 2 != 0 {
            return Err(PivError::Window(w));
        }
        if w > a.width || w > a.height {
            return Err(PivError::WindowTooLarge { window: w, width: a.width, height: a.height });
        }
    }
    let mut schedule = opt.passes.clone();
    for _ in 1..opt.final_iterations {
        schedule.push(*opt.passes.last().unwrap());
    }
    let mut pred: Option<PivField> = None;
    for &w in &schedule {
        let step = ((w as f64 * (1.0 - opt.overlap)).round() as usize).max(1);
        let sx = starts(a.width, w, step);
        let sy = starts(a.height, w, step);
        let half = (w as f64 - 1.0) / 2.0;
        let x: Vec<f64> = sx.iter().map(|&s| s as f64 + half).collect();
        let y: Vec<f64> = sy.iter().map(|&s| s as f64 + half).collect();
        let deformed = pred.as_ref().map(|p| deform(a, b, p));
        let (da, db) = deformed.as_ref().map_or((a, b), |(x, y)| (x, y));
        let rows: Vec<Vec<(f64, f64)>> = sy
            .par_iter()
            .map(|&y0| {
                let mut corr = Correlator::new(w);
                sx.iter().map(|&x0| corr.displacement(da, db, x0, y0)).collect()
            })
            .collect();
        let nx = sx.len();
        let mut u = Vec::with_capacity(nx * sy.len());
        let mut v = Vec::with_capacity(nx * sy.len());
        for (j, row) in rows.iter().enumerate() {
            for (i, &(du, dv)) in row.iter().enumerate() {
                let (pu, pv) = pred.as_ref().map(|p| p.interp(x[i], y[j])).unwrap_or((0.0, 0.0));
                u.push(pu + du);
                v.push(pv + dv);
            }
        }
        let replaced = median_test(&mut u, &mut v, sy.len(), nx, opt.median_threshold, opt.median_eps);
        let shape = (sy.len(), nx);
        let (u, v) = (Array2::from_shape_vec(shape, u).unwrap(), Array2::from_shape_vec(shape, v).unwrap());
        let replaced = Array2::from_shape_vec(shape, replaced).unwrap();
        pred = Some(PivField { x, y, u, v, replaced, window: w, step });
    }
    Ok(pred.unwrap())
}

/// Both images deformed half-way by the predictor (clamped at the edges).
fn deform(a: &Image, b: &Image, p: &PivField) -> (Image, Image) {
    let (w, h) = (a.width, a.height);
    let rows: Vec<(Vec<f32>, Vec<f32>)> = (0..h)
        .into_par_iter()
        .map(|yy| {
            let mut ra = Vec::with_capacity(w);
            let mut rb = Vec::with_capacity(w);
            for xx in 0..w {
                let (du, dv) = p.interp(xx as f64, yy as f64);
                ra.push(sample(a, xx as f64 - du / 2.0, yy as f64 - dv / 2.0));
                rb.push(sample(b, xx as f64 + du / 2.0, yy as f64 + dv / 2.0));
            }
            (ra, rb)
        })
        .collect();
    let mut da = Vec::with_capacity(w * h);
    let mut db = Vec::with_capacity(w * h);
    for (ra, rb) in rows {
        da.extend(ra);
        db.extend(rb);
    }
    (Image::new(w, h, da), Image::new(w, h, db))
}

/// Lanczos-3 weights (normalised to sum 1) for fractional offset t in [0, 1): taps at
/// -2..=3 relative to floor(x).
fn lanczos_weights(t: f64) -> [f64; 6] {
    use std::f64::consts::PI;
    // x_k = t - (k - 2); sin(pi x_k) = (-1)^k sin(pi t) and sin(pi x_k / 3) by angle addition,
    // so three trigonometric calls serve all six taps.
    let (s1, a3) = ((PI * t).sin(), PI * t / 3.0);
    let (s3, c3) = a3.sin_cos();
    let mut w = [0.0; 6];
    let mut sum = 0.0;
    for (k, wk) in w.iter_mut().enumerate() {
        let x = t - (k as f64 - 2.0);
        *wk = if x.abs() < 1e-12 {
            1.0
        } else {
            let b = PI * (k as f64 - 2.0) / 3.0;
            let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
            let sin_third = s3 * b.cos() - c3 * b.sin();
            3.0 * sign * s1 * sin_third / (PI * PI * x * x)
        };
        sum += *wk;
    }
    w.iter_mut().for_each(|v| *v /= sum);
    w
}

/// Image intensity at a fractional position: separable Lanczos-3 (6 x 6 taps), clamped at the
/// edges. Cubic convolution was tried first: its phase error at fractional offsets t and 1 - t
/// has opposite signs, so symmetric deformation doubled it into a 0.037 px bias at 3.3 px.
fn sample(img: &Image, x: f64, y: f64) -> f32 {
    let (x0, y0) = (x.floor(), y.floor());
    let (wx, wy) = (lanczos_weights(x - x0), lanczos_weights(y - y0));
    let (xi, yi) = (x0 as isize, y0 as isize);
    let cx = |k: isize| (xi + k).clamp(0, img.width as isize - 1) as usize;
    let cy = |k: isize| (yi + k).clamp(0, img.height as isize - 1) as usize;
    let mut s = 0.0;
    for (m, wyv) in wy.iter().enumerate() {
        let row = cy(m as isize - 2) * img.width;
        let mut r = 0.0;
        for (n, wxv) in wx.iter().enumerate() {
            r += wxv * img.data[row + cx(n as isize - 2)] as f64;
        }
        s += wyv * r;
    }
    s as f32
}

/// FFT cross-correlation of w x w windows, with its plans and buffers.
struct Correlator {
    w: usize,
    r2c: std::sync::Arc<dyn realfft::RealToComplex<f64>>,
    c2r: std::sync::Arc<dyn realfft::ComplexToReal<f64>>,
    fwd: std::sync::Arc<dyn rustfft::Fft<f64>>,
    inv: std::sync::Arc<dyn rustfft::Fft<f64>>,
    fa: Vec<Complex<f64>>,
    fb: Vec<Complex<f64>>,
    row: Vec<f64>,
    col: Vec<Complex<f64>>,
    corr: Vec<f64>,
}

impl Correlator {
    fn new(w: usize) -> Self {
        let mut rp = RealFftPlanner::<f64>::new();
        let mut cp = FftPlanner::<f64>::new();
        let nh = w / 2 + 1;
        Correlator {
            w,
            r2c: rp.plan_fft_forward(w),
            c2r: rp.plan_fft_inverse(w),
            fwd: cp.plan_fft_forward(w),
            inv: cp.plan_fft_inverse(w),
            fa: vec![Complex::new(0.0, 0.0); w * nh],
            fb: vec![Complex::new(0.0, 0.0); w * nh],
            row: vec![0.0; w],
            col: vec![Complex::new(0.0, 0.0); w],
            corr: vec![0.0; w * w],
        }
    }

    /// Forward 2-D real FFT of the zero-mean window of `img` at (x0, y0) into `out`.
    fn spectrum(&mut self, img: &Image, x0: usize, y0: usize, which: bool) {
        let (w, nh) = (self.w, self.w / 2 + 1);
        let mut mean = 0.0;
        for yy in 0..w {
            for xx in 0..w {
                mean += img.at(x0 + xx, y0 + yy) as f64;
            }
        }
        mean /= (w * w) as f64;
        let out = if which { &mut self.fb } else { &mut self.fa };
        for yy in 0..w {
            for xx in 0..w {
                self.row[xx] = img.at(x0 + xx, y0 + yy) as f64 - mean;
            }
            self.r2c.process(&mut self.row, &mut out[yy * nh..(yy + 1) * nh]).expect("fft sizes");
        }
        for k in 0..nh {
            for yy in 0..w {
                self.col[yy] = out[yy * nh + k];
            }
            self.fwd.process(&mut self.col);
            for yy in 0..w {
                out[yy * nh + k] = self.col[yy];
            }
        }
    }

    /// Sub-pixel displacement of B's window relative to A's, both at (x0, y0).
    fn displacement(&mut self, a: &Image, b: &Image, x0: usize, y0: usize) -> (f64, f64) {
        let (w, nh) = (self.w, self.w / 2 + 1);
        self.spectrum(a, x0, y0, false);
        self.spectrum(b, x0, y0, true);
        for (p, q) in self.fa.iter_mut().zip(&self.fb) {
            *p = p.conj() * q;
        }
        for k in 0..nh {
            for yy in 0..w {
                self.col[yy] = self.fa[yy * nh + k];
            }
            self.inv.process(&mut self.col);
            for yy in 0..w {
                self.fa[yy * nh + k] = self.col[yy];
            }
        }
        for yy in 0..w {
            let spec = &mut self.fa[yy * nh..(yy + 1) * nh];
            spec[0].im = 0.0;
            spec[nh - 1].im = 0.0;
            let _ = self.c2r.process(spec, &mut self.corr[yy * w..(yy + 1) * w]);
        }
        let (mut best, mut at) = (f64::NEG_INFINITY, 0);
        for (k, &c) in self.corr.iter().enumerate() {
            if c > best {
                best = c;
                at = k;
            }
        }
        if !(best > 0.0) {
            return (0.0, 0.0); // blank windows: no signal; the median test decides
        }
        let (py, px) = (at / w, at % w);
        let c = |dy: isize, dx: isize| {
            let yy = (py as isize + dy).rem_euclid(w as isize) as usize;
            let xx = (px as isize + dx).rem_euclid(w as isize) as usize;
            self.corr[yy * w + xx]
        };
        let sub = |m: f64, z: f64, p: f64| -> f64 {
            if m > 0.0 && p > 0.0 {
                let (lm, lz, lp) = (m.ln(), z.ln(), p.ln());
                let den = 2.0 * (lm - 2.0 * lz + lp);
                if den < 0.0 {
                    return (lm - lp) / den;
                }
            }
            let den = 2.0 * (m - 2.0 * z + p);
            if den < 0.0 {
                (m - p) / den
            } else {
                0.0
            }
        };
        let wrap = |p: usize| if p > w / 2 { p as f64 - w as f64 } else { p as f64 };
        let dx = wrap(px) + sub(c(0, -1), best, c(0, 1));
        let dy = wrap(py) + sub(c(-1, 0), best, c(1, 0));
        (dx, dy)
    }
}

/// Normalised median test on both components; outliers replaced by the median of their valid
/// neighbours. Returns the replaced flags.
fn median_test(u: &mut [f64], v: &mut [f64], rows: usize, cols: usize, thr: f64, eps: f64) -> Vec<bool> {
    let med = |s: &mut Vec<f64>| -> f64 {
        s.sort_by(f64::total_cmp);
        let n = s.len();
        if n % 2 == 1 {
            s[n / 2]
        } else {
            0.5 * (s[n / 2 - 1] + s[n / 2])
        }
    };
    let neigh = |j: usize, i: usize| -> Vec<usize> {
        let mut out = Vec::with_capacity(8);
        for dj in -1isize..=1 {
            for di in -1isize..=1 {
                let (jj, ii) = (j as isize + dj, i as isize + di);
                if (dj, di) != (0, 0) && jj >= 0 && ii >= 0 && (jj as usize) < rows && (ii as usize) < cols {
                    out.push(jj as usize * cols + ii as usize);
                }
            }
        }
        out
    };
    let mut bad = vec![false; rows * cols];
    for j in 0..rows {
        for i in 0..cols {
            let nb = neigh(j, i);
            if nb.len() < 3 {
                continue;
            }
            let k = j * cols + i;
            for f in [&*u, &*v] {
                let mut vals: Vec<f64> = nb.iter().map(|&n| f[n]).collect();
                let m = med(&mut vals);
                let mut res: Vec<f64> = nb.iter().map(|&n| (f[n] - m).abs()).collect();
                let rm = med(&mut res);
                if (f[k] - m).abs() / (rm + eps) > thr {
                    bad[k] = true;
                }
            }
        }
    }
    let (u0, v0) = (u.to_vec(), v.to_vec());
    for j in 0..rows {
        for i in 0..cols {
            let k = j * cols + i;
            if !bad[k] {
                continue;
            }
            let nb: Vec<usize> = neigh(j, i).into_iter().filter(|&n| !bad[n]).collect();
            let nb = if nb.is_empty() { neigh(j, i) } else { nb };
            u[k] = med(&mut nb.iter().map(|&n| u0[n]).collect());
            v[k] = med(&mut nb.iter().map(|&n| v0[n]).collect());
        }
    }
    bad
}

/// erf by Abramowitz & Stegun 7.1.26 (|error| < 1.5e-7).
fn erf(x: f64) -> f64 {
    let t = 1.0 / (1.0 + 0.3275911 * x.abs());
    let y = 1.0
        - (((((1.061405429 * t - 1.453152027) * t) + 1.421413741) * t - 0.284496736) * t + 0.254829592)
            * t
            * (-x * x).exp();
    if x >= 0.0 {
        y
    } else {
        -y
    }
}

/// Synthetic particle image pair with a known displacement field `d(x, y)` (px), evaluated at
/// each particle's mid-point position: particles sit at `p - d/2` in A and `p + d/2` in B, so
/// the truth at a node is `d(node)`. Gaussian particles of diameter `diameter` (e^-2 width,
/// sigma = diameter / 4) integrated over each pixel, peak 200 grey levels, Gaussian camera
/// noise of `noise` grey levels, quantised to 8 bits. `density` is particles per pixel.
pub fn synthetic_pair(
    width: usize,
    height: usize,
    density: f64,
    diameter: f64,
    noise: f64,
    seed: u64,
    d: impl Fn(f64, f64) -> (f64, f64),
) -> (Image, Image) {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    let margin = 12.0;
    let area = (width as f64 + 2.0 * margin) * (height as f64 + 2.0 * margin);
    let n = (density * area).round() as usize;
    let sigma = diameter / 4.0;
    let s2 = std::f64::consts::SQRT_2 * sigma;
    let mut fa = vec![0.0f64; width * height];
    let mut fb = vec![0.0f64; width * height];
    // peak of a pixel-integrated unit Gaussian centred on a pixel, to scale the peak to 200
    let centre = erf(0.5 / s2) * erf(0.5 / s2);
    let amp = 200.0 / centre;
    for _ in 0..n {
        let px = rng.random::<f64>() * (width as f64 + 2.0 * margin) - margin;
        let py = rng.random::<f64>() * (height as f64 + 2.0 * margin) - margin;
        let brightness = 0.6 + 0.4 * rng.random::<f64>();
        let (du, dv) = d(px, py);
        for (img, (cx, cy)) in [(&mut fa, (px - du / 2.0, py - dv / 2.0)), (&mut fb, (px + du / 2.0, py + dv / 2.0))] {
            let r = (3.0 * sigma + 1.0).ceil() as isize;
            let (ix, iy) = (cx.round() as isize, cy.round() as isize);
            for yy in (iy - r).max(0)..=(iy + r).min(height as isize - 1) {
                let gy = 0.5 * (erf((yy as f64 + 0.5 - cy) / s2) - erf((yy as f64 - 0.5 - cy) / s2));
                for xx in (ix - r).max(0)..=(ix + r).min(width as isize - 1) {
                    let gx = 0.5 * (erf((xx as f64 + 0.5 - cx) / s2) - erf((xx as f64 - 0.5 - cx) / s2));
                    img[yy as usize * width + xx as usize] += amp * brightness * gx * gy * 0.25;
                }
            }
        }
    }
    let mut finish = |f: Vec<f64>| {
        let data = f
            .into_iter()
            .map(|v| {
                // Box-Muller normal deviate
                let (u1, u2) = (rng.random::<f64>().max(1e-300), rng.random::<f64>());
                let g = (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos();
                (v + 10.0 + noise * g).round().clamp(0.0, 255.0) as f32
            })
            .collect();
        Image::new(width, height, data)
    };
    let a = finish(fa);
    let b = finish(fb);
    (a, b)
}

/// The known-truth field of the accuracy test: a uniform shift of 3.3 px in x plus a vortex of 2 px peak
/// azimuthal displacement at radius `rc` around the image centre (Lamb-Oseen-like profile
/// `u_theta = 2 (r / rc) exp((1 - r^2 / rc^2) / 2)`).
pub fn shift_plus_vortex(cx: f64, cy: f64, rc: f64) -> impl Fn(f64, f64) -> (f64, f64) {
    move |x, y| {
        let (dx, dy) = (x - cx, y - cy);
        let r2 = (dx * dx + dy * dy) / (rc * rc);
        let k = 2.0 / rc * (0.5 * (1.0 - r2)).exp();
        (3.3 - k * dy, k * dx)
    }
}

/// RMS of the error vector |d - d_true| over all nodes (px).
pub fn rms_error(f: &PivField, truth: impl Fn(f64, f64) -> (f64, f64)) -> f64 {
    let mut s = 0.0;
    for (j, &y) in f.y.iter().enumerate() {
        for (i, &x) in f.x.iter().enumerate() {
            let (tu, tv) = truth(x, y);
            s += (f.u[[j, i]] - tu).powi(2) + (f.v[[j, i]] - tv).powi(2);
        }
    }
    (s / f.u.len() as f64).sqrt()
}
