//! Fourier-transform traction cytometry (Butler et al. 2002; Sabass et al. 2008).
//!
//! Boussinesq half-space Green's function in Fourier space,
//! `G_ij(k) = 2(1+nu)/(E k) [delta_ij - nu k_i k_j / k^2]`, and the Tikhonov-regularised
//! inverse `t(k) = (G^T G + L I)^-1 G^T u(k)`; the k = 0 mode is zeroed and the off-diagonal
//! term vanishes on the Nyquist row and column. SI units throughout: displacements in m,
//! spacing in m, E in Pa, tractions in Pa. The Fiji FTTC plugin's "lambda" is L = lambda^2.

use rustfft::num_complex::Complex;
use rustfft::FftPlanner;

/// 2-D FFT (forward or inverse, unnormalised) of a ny x nx row-major complex grid, in place.
fn fft2(a: &mut [Complex<f64>], ny: usize, nx: usize, inverse: bool) {
    let mut p = FftPlanner::<f64>::new();
    let (fx, fy) = if inverse {
        (p.plan_fft_inverse(nx), p.plan_fft_inverse(ny))
    } else {
        (p.plan_fft_forward(nx), p.plan_fft_forward(ny))
    };
    for row in a.chunks_exact_mut(nx) {
        fx.process(row);
    }
    let mut col = vec![Complex::new(0.0, 0.0); ny];
    for x in 0..nx {
        for y in 0..ny {
            col[y] = a[y * nx + x];
        }
        fy.process(&mut col);
        for y in 0..ny {
            a[y * nx + x] = col[y];
        }
    }
}

fn freq(i: usize, n: usize) -> f64 {
    if i <= n / 2 {
        i as f64
    } else {
        i as f64 - n as f64
    }
}

/// The Green's tensor (g11, g12, g22) at grid frequency (ix, iy).
fn green(ix: usize, iy: usize, nx: usize, ny: usize, spacing: f64, young: f64, nu: f64) -> Option<(f64, f64, f64)> {
    let kx = 2.0 * std::f64::consts::PI * freq(ix, nx) / (nx as f64 * spacing);
    let ky = 2.0 * std::f64::consts::PI * freq(iy, ny) / (ny as f64 * spacing);
    let k = kx.hypot(ky);
    if k == 0.0 {
        return None;
    }
    let a = 2.0 * (1.0 + nu) / (young * k);
    let nyq = (nx % 2 == 0 && ix == nx / 2) || (ny % 2 == 0 && iy == ny / 2);
    let g12 = if nyq { 0.0 } else { -a * nu * kx * ky / (k * k) };
    Some((a * (1.0 - nu * kx * kx / (k * k)), g12, a * (1.0 - nu * ky * ky / (k * k))))
}

/// FFT both components, map each wave vector's pair through `f(ix, iy, (a, b))`, transform
/// back and keep the real parts: the shared plumbing of the forward and inverse problems.
fn per_mode(
    x: &[f64],
    y: &[f64],
    ny: usize,
    nx: usize,
    f: impl Fn(usize, usize, Complex<f64>, Complex<f64>) -> (Complex<f64>, Complex<f64>),
) -> (Vec<f64>, Vec<f64>) {
    let mut a: Vec<Complex<f64>> = x.iter().map(|&v| Complex::new(v, 0.0)).collect();
    let mut b: Vec<Complex<f64>> = y.iter().map(|&v| Complex::new(v, 0.0)).collect();
    fft2(&mut a, ny, nx, false);
    fft2(&mut b, ny, nx, false);
    for iy in 0..ny {
        for ix in 0..nx {
            let i = iy * nx + ix;
            (a[i], b[i]) = f(ix, iy, a[i], b[i]);
        }
    }
    fft2(&mut a, ny, nx, true);
    fft2(&mut b, ny, nx, true);
    let n = (nx * ny) as f64;
    (a.iter().map(|c| c.re / n).collect(), b.iter().map(|c| c.re / n).collect())
}

/// Displacements (m) on a ny x nx grid of `spacing` (m) -> tractions (Pa), regularised by `l`.
#[allow(clippy::too_many_arguments)]
pub fn traction(
    ux: &[f64],
    uy: &[f64],
    ny: usize,
    nx: usize,
    spacing: f64,
    young: f64,
    nu: f64,
    l: f64,
) -> (Vec<f64>, Vec<f64>) {
    per_mode(ux, uy, ny, nx, |ix, iy, a, b| {
        let Some((g11, g12, g22)) = green(ix, iy, nx, ny, spacing, young, nu) else {
            return (Complex::new(0.0, 0.0), Complex::new(0.0, 0.0));
        };
        // (G^T G + L I)^-1 G^T u, with G symmetric
        let (m11, m12, m22) = (g11 * g11 + g12 * g12 + l, g11 * g12 + g12 * g22, g12 * g12 + g22 * g22 + l);
        let det = m11 * m22 - m12 * m12;
        let (r1, r2) = (a * g11 + b * g12, a * g12 + b * g22);
        ((r1 * m22 - r2 * m12) / det, (r2 * m11 - r1 * m12) / det)
    })
}

/// Forward model: tractions (Pa) -> displacements (m), the same Green's function.
pub fn displacement(
    tx: &[f64],
    ty: &[f64],
    ny: usize,
    nx: usize,
    spacing: f64,
    young: f64,
    nu: f64,
) -> (Vec<f64>, Vec<f64>) {
    per_mode(tx, ty, ny, nx, |ix, iy, a, b| {
        let (g11, g12, g22) = green(ix, iy, nx, ny, spacing, young, nu).unwrap_or((0.0, 0.0, 0.0));
        (a * g11 + b * g12, a * g12 + b * g22)
    })
}
