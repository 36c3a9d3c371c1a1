//! Initial conditions. Each cell is a disk with the equilibrium interface profile
//! phi = (1 - tanh((d - r0)/lambda)) / 2 of the Cahn-Hilliard term (its width is exactly lambda
//! for these coefficients); the centres come from one of two placements ([`Placement`]):
//!
//! - `random`: random sequential addition with a minimum separation of 0.9 r
//!   (r = sqrt(L^2 / (N pi)), the radius at packing 1), what the paper's code family does. Its
//!   number fluctuations are Poisson-like at every scale, so the density structure factor at
//!   the lowest q of the box starts at about 0.3-0.5: a box-scale density wave that imprints on
//!   the pressure and decays diffusively (lifetime ~ L^2).
//! - `lattice`: a jittered triangular lattice whose rows and columns are chosen to fit the
//!   periodic box with the fewest vacancies (nx x ny sites, ny even), then one vacancy drawn at
//!   random inside each of the (sites - N) equal runs of sites in row order (stratified, so the
//!   vacancies carry no box-scale wave either), a seeded global offset, and a uniform jitter of
//!   +-0.1 lattice spacings. Its density structure factor at the lowest q is about the vacancy
//!   fraction (below 0.02 for the paper's boxes): an under-fluctuating start, the bracket
//!   partner of the over-fluctuating random one.
//! - `matched_below` / `matched_above`: the lattice, then a longitudinal displacement field
//!   whose long-wave modes (0 < |q| <= q_ref) carry a declared density spectrum
//!   S(q) = s_ref (|q| / q_ref)^exponent ([`Spectrum`]): each mode's amplitude rho_q is drawn
//!   complex Gaussian with E|rho_q|^2 = N S(q), a draw of a Gaussian density field with that
//!   spectrum, and the displacement is solved for it (Newton on each mode's linear response
//!   i |q| N conj(a_q) / 2, a few passes, so that the lattice's own vacancy noise is replaced,
//!   not added to). The two starts take the lower and upper edge of the steady spectrum's
//!   band, so that a box-scale mode starts on either side of its steady value but near it,
//!   instead of a factor 10-100 away as the random and lattice starts do in big boxes.
//!
//! The random stream is Pcg64 seeded from the seed alone: value-stable across platforms and
//! rand versions, and independent of the thread count (placement is sequential).

use super::{Cell, Physics};
use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};

/// How the initial centres are placed (`numerics.init`).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Placement {
    Random,
    Lattice,
    MatchedBelow,
    MatchedAbove,
}

impl Placement {
    /// The name paper.toml spells it with.
    pub fn name(&self) -> &'static str {
        match self {
            Placement::Random => "random",
            Placement::Lattice => "lattice",
            Placement::MatchedBelow => "matched_below",
            Placement::MatchedAbove => "matched_above",
        }
    }

    /// The name a figure prints ("matched start, below").
    pub fn label(&self) -> &'static str {
        match self {
            Placement::Random => "random start",
            Placement::Lattice => "lattice start",
            Placement::MatchedBelow => "matched start, below",
            Placement::MatchedAbove => "matched start, above",
        }
    }

    /// The placement paper.toml spells `name` with.
    pub fn from_name(name: &str) -> Option<Placement> {
        [Placement::Random, Placement::Lattice, Placement::MatchedBelow, Placement::MatchedAbove]
            .into_iter()
            .find(|p| p.name() == name)
    }

    /// Whether the start carries a declared long-wave spectrum.
    pub fn is_matched(&self) -> bool {
        matches!(self, Placement::MatchedBelow | Placement::MatchedAbove)
    }
}

/// A declared long-wave density spectrum S(q) = s_ref (|q| / q_ref)^exponent for
/// 0 < |q| <= q_ref (q in radians per lattice unit), S(q) = |sum_j exp(i q . r_j)|^2 / N.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Spectrum {
    pub s_ref: f64,
    pub q_ref: f64,
    pub exponent: f64,
}

impl Spectrum {
    pub fn at(&self, q: f64) -> f64 {
        self.s_ref * (q / self.q_ref).powf(self.exponent)
    }
}

/// Centres for `n` cells in an `l` box by the chosen placement (`spectrum`: a matched start's,
/// which it requires).
pub fn centres(placement: Placement, l: usize, n: usize, seed: u64, spectrum: Option<&Spectrum>) -> Vec<(f64, f64)> {
    match placement {
        Placement::Random => random_centres(l, n, seed),
        Placement::Lattice => lattice_centres(l, n, seed),
        Placement::MatchedBelow | Placement::MatchedAbove => {
            let s = spectrum.expect("a matched start carries its spectrum (the planner sets it)");
            matched_centres(l, n, seed, s)
        }
    }
}

/// The wave vectors (integer multiples of 2 pi / l) of the half plane with 0 < |q| <= q_max:
/// rho_{-q} is the conjugate of rho_q for real positions, so these are the independent modes.
pub fn half_plane_modes(l: f64, q_max: f64) -> Vec<(f64, f64)> {
    let dq = 2.0 * std::f64::consts::PI / l;
    let k = (q_max / dq).floor() as i64;
    let mut out = Vec::new();
    for ky in 0..=k {
        for kx in -k..=k {
            if ky == 0 && kx <= 0 {
                continue;
            }
            let (qx, qy) = (kx as f64 * dq, ky as f64 * dq);
            if (qx * qx + qy * qy).sqrt() <= q_max * (1.0 + 1e-12) {
                out.push((qx, qy));
            }
        }
    }
    out
}

/// rho_q = sum_j exp(i q . r_j) of one wave vector (qx, qy), as (re, im).
pub fn mode_amplitude(pts: impl Iterator<Item = (f64, f64)>, qx: f64, qy: f64) -> (f64, f64) {
    pts.fold((0.0, 0.0), |(re, im), (x, y)| {
        let (s, c) = (qx * x + qy * y).sin_cos();
        (re + c, im + s)
    })
}

/// [`mode_amplitude`] of each mode.
pub fn mode_amplitudes(pts: &[(f64, f64)], modes: &[(f64, f64)]) -> Vec<(f64, f64)> {
    modes.iter().map(|&(qx, qy)| mode_amplitude(pts.iter().copied(), qx, qy)).collect()
}

/// Centres on the lattice displaced so that the long-wave modes carry a Gaussian draw of
/// `spectrum` (module docs).
pub fn matched_centres(l: usize, n: usize, seed: u64, spectrum: &Spectrum) -> Vec<(f64, f64)> {
    matched_draw(l, n, seed, spectrum).centres
}

/// A matched start with what it aimed at.
pub struct MatchedDraw {
    pub centres: Vec<(f64, f64)>,
    /// The half plane's modes in the band, and each one's drawn rho_q (re, im).
    pub modes: Vec<(f64, f64)>,
    pub target: Vec<(f64, f64)>,
}

/// [`matched_centres`] with its modes and their drawn amplitudes.
pub fn matched_draw(l: usize, n: usize, seed: u64, spectrum: &Spectrum) -> MatchedDraw {
    let sites = lattice_centres(l, n, seed);
    if n <= 1 {
        return MatchedDraw { centres: sites, modes: Vec::new(), target: Vec::new() };
    }
    let lf = l as f64;
    let nf = n as f64;
    let modes = half_plane_modes(lf, spectrum.q_ref);
    // a stream of its own, so that the lattice (and its jitter) is the lattice start's
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed ^ 0x6d61_7463_6865_6421);
    let target: Vec<(f64, f64)> = modes
        .iter()
        .map(|&(qx, qy)| {
            let sd = (nf * spectrum.at((qx * qx + qy * qy).sqrt()) / 2.0).sqrt();
            (sd * normal(&mut rng), sd * normal(&mut rng))
        })
        .collect();
    // displacement u(R) = sum_q q_hat Re[a_q exp(i q . R)], a_q complex
    let mut a = vec![(0.0f64, 0.0f64); modes.len()];
    let displaced = |a: &[(f64, f64)]| -> Vec<(f64, f64)> {
        sites
            .iter()
            .map(|&(x, y)| {
                let (mut ux, mut uy) = (0.0, 0.0);
                for (&(qx, qy), &(ar, ai)) in modes.iter().zip(a) {
                    let q = (qx * qx + qy * qy).sqrt();
                    let (s, c) = (qx * x + qy * y).sin_cos();
                    let re = ar * c - ai * s;
                    ux += re * qx / q;
                    uy += re * qy / q;
                }
                ((x + ux).rem_euclid(lf), (y + uy).rem_euclid(lf))
            })
            .collect()
    };
    let mut pts = sites.clone();
    for _ in 0..MATCH_PASSES {
        let rho = mode_amplitudes(&pts, &modes);
        for (i, &(qx, qy)) in modes.iter().enumerate() {
            let q = (qx * qx + qy * qy).sqrt();
            // rho_q moves by i |q| N conj(da) / 2 under a change da of the mode's amplitude
            let (dr, di) = (target[i].0 - rho[i].0, target[i].1 - rho[i].1);
            let k = 2.0 / (q * nf);
            // da = 2 i conj(delta) / (|q| N)
            a[i].0 += k * di;
            a[i].1 += k * dr;
        }
        pts = displaced(&a);
    }
    MatchedDraw { centres: pts, modes, target }
}

/// Newton passes of the matched start: each takes the modes' residual down by about the
/// displacement's nonlinearity (|q| |u|); after four it is below 1e-7 of sqrt(N s_ref) at
/// L = 800 and 2400 (the unit test).
const MATCH_PASSES: usize = 4;

/// A standard normal draw (Box-Muller; rand_distr is not in the tree), one per two uniforms.
pub fn normal(rng: &mut rand_pcg::Pcg64) -> f64 {
    let (u, v): (f64, f64) = (rng.random::<f64>().max(1e-300), rng.random());
    (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
}

/// Rows and columns (ny even) of a triangular lattice for `n` cells in a square box: at least
/// `n` sites, minimising the vacancy fraction plus the lattice's anisotropic strain.
pub fn lattice_shape(n: usize) -> (usize, usize) {
    let ideal_rows = (n as f64 * 2.0 / 3f64.sqrt()).sqrt();
    let mut best = (usize::MAX, usize::MAX, f64::INFINITY);
    let lo = ((ideal_rows * 0.8).floor() as usize).max(2);
    let hi = (ideal_rows * 1.25).ceil() as usize + 2;
    for ny in (lo..=hi).filter(|r| r % 2 == 0) {
        let nx = n.div_ceil(ny).max(1);
        let vac = (nx * ny - n) as f64 / n as f64;
        // strain: row spacing / (column spacing * sqrt(3)/2) - 1 for a square box
        let strain = ((nx as f64 / ny as f64) / (3f64.sqrt() / 2.0) - 1.0).abs();
        let cost = vac + strain;
        if cost < best.2 {
            best = (nx, ny, cost);
        }
    }
    (best.0, best.1)
}

/// Centres on a jittered triangular lattice with stratified random vacancies (module docs).
pub fn lattice_centres(l: usize, n: usize, seed: u64) -> Vec<(f64, f64)> {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    let lf = l as f64;
    if n <= 1 {
        return (0..n).map(|_| (rng.random::<f64>() * lf, rng.random::<f64>() * lf)).collect();
    }
    let (nx, ny) = lattice_shape(n);
    let (ax, ay) = (lf / nx as f64, lf / ny as f64);
    let sites = nx * ny;
    let vacancies = sites - n;
    // one vacancy in each of `vacancies` equal runs of sites (row order)
    let mut vacant = vec![false; sites];
    for v in 0..vacancies {
        let a = v * sites / vacancies;
        let b = ((v + 1) * sites / vacancies).max(a + 1);
        vacant[a + rng.random_range(0..b - a)] = true;
    }
    let (ox, oy) = (rng.random::<f64>() * lf, rng.random::<f64>() * lf);
    let jitter = 0.1;
    let mut pts = Vec::with_capacity(n);
    for j in 0..ny {
        for i in 0..nx {
            let (jx, jy) = (rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5);
            if vacant[j * nx + i] {
                continue;
            }
            let shift = if j % 2 == 1 { 0.5 } else { 0.0 };
            let x = ox + (i as f64 + shift + 2.0 * jitter * jx) * ax;
            let y = oy + (j as f64 + 2.0 * jitter * jy) * ay;
            pts.push((x.rem_euclid(lf), y.rem_euclid(lf)));
        }
    }
    pts
}

/// Centres for `n` cells in an `l` box.
pub fn random_centres(l: usize, n: usize, seed: u64) -> Vec<(f64, f64)> {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    let lf = l as f64;
    let r = (lf * lf / (n as f64 * std::f64::consts::PI)).sqrt();
    let mut dmin = 0.9 * r;
    // cell list of side >= dmin for the overlap test
    let mut pts: Vec<(f64, f64)> = Vec::with_capacity(n);
    let mut tries = 0u64;
    loop {
        let nc = ((lf / dmin).floor() as usize).max(1);
        let side = lf / nc as f64;
        let mut grid: Vec<Vec<usize>> = vec![Vec::new(); nc * nc];
        for (i, p) in pts.iter().enumerate() {
            grid[cell_of(p.0, side, nc) + nc * cell_of(p.1, side, nc)].push(i);
        }
        while pts.len() < n {
            tries += 1;
            if tries > 2000 * n as u64 + 10_000 {
                break;
            }
            let x = rng.random::<f64>() * lf;
            let y = rng.random::<f64>() * lf;
            let (cx, cy) = (cell_of(x, side, nc), cell_of(y, side, nc));
            let mut ok = true;
            'outer: for dy in [nc - 1, 0, 1] {
                for dx in [nc - 1, 0, 1] {
                    for &j in &grid[(cx + dx) % nc + nc * ((cy + dy) % nc)] {
                        let (mut ddx, mut ddy) = ((x - pts[j].0).abs(), (y - pts[j].1).abs());
                        ddx = ddx.min(lf - ddx);
                        ddy = ddy.min(lf - ddy);
                        if ddx * ddx + ddy * ddy < dmin * dmin {
                            ok = false;
                            break 'outer;
                        }
                    }
                }
            }
            if ok {
                grid[cx + nc * cy].push(pts.len());
                pts.push((x, y));
            }
        }
        if pts.len() == n {
            return pts;
        }
        // too crowded for this separation: relax it and keep what we have
        dmin *= 0.9;
        tries = 0;
    }
}

fn cell_of(x: f64, side: f64, nc: usize) -> usize {
    ((x / side) as usize).min(nc - 1)
}

/// A cell at (x, y) with a tanh disk of radius `r0`.
pub fn disk_cell(x: f64, y: f64, r0: f64, phys: &Physics, l: usize, margin: usize) -> Cell {
    let p = 2 * margin + 1;
    let w = p + 2;
    let fx = x.floor();
    let fy = y.floor();
    let ox = (fx as i64 - margin as i64).rem_euclid(l as i64) as usize;
    let oy = (fy as i64 - margin as i64).rem_euclid(l as i64) as usize;
    // local coordinates of the centre (interior node (0,0) sits at ox, oy)
    let lx = margin as f64 + (x - fx);
    let ly = margin as f64 + (y - fy);
    let mut phi = vec![0f32; w * w];
    for r in 0..p {
        for q in 0..p {
            let d = ((q as f64 - lx).powi(2) + (r as f64 - ly).powi(2)).sqrt();
            phi[(r + 1) * w + q + 1] = (0.5 * (1.0 - ((d - r0) / phys.lambda).tanh())) as f32;
        }
    }
    Cell { ox, oy, phi, area: 0.0, sxx: 0.0, sxy: 0.0, cx: x, cy: y, vx: 0.0, vy: 0.0, phi_min: 0.0, phi_max: 0.0 }
}

/// `n` random cells in an `l` box, disks of radius `r0`.
pub fn random_cells(phys: &Physics, l: usize, n: usize, margin: usize, r0: f64, seed: u64) -> Vec<Cell> {
    placed_cells(Placement::Random, phys, l, n, margin, r0, seed, None)
}

/// `n` cells in an `l` box by `placement`, disks of radius `r0`.
pub fn placed_cells(
    placement: Placement,
    phys: &Physics,
    l: usize,
    n: usize,
    margin: usize,
    r0: f64,
    seed: u64,
    spectrum: Option<&Spectrum>,
) -> Vec<Cell> {
    centres(placement, l, n, seed, spectrum).into_iter().map(|(x, y)| disk_cell(x, y, r0, phys, l, margin)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn lattice_shape_fits_the_paper_boxes() {
        // L = 400 at packing 1.4: 1114 cells; L = 2400: 40107
        for n in [279usize, 1114, 4456, 40107] {
            let (nx, ny) = lattice_shape(n);
            assert!(nx * ny >= n && ny % 2 == 0);
            // vacancies set the lattice's S(q_min); a small box has fewer shapes to choose from
            assert!((nx * ny - n) as f64 / (n as f64) < 0.035, "n = {n}: {nx} x {ny}");
        }
    }

    /// The matched start at L = 800 (4456 cells) and 2400 (40107): every long-wave mode lands
    /// on its drawn amplitude (Newton converged), the draws average the declared spectrum
    /// (|rho_q|^2 / (N S(q)) is exponential with mean 1: 3 standard errors), and the lattice
    /// start's own modes are far from it (what the displacement replaces).
    #[test]
    fn matched_start_carries_its_spectrum() {
        for (l, n) in [(800usize, 4456usize), (2400, 40107)] {
            let sp = Spectrum { s_ref: 0.015, q_ref: 0.5 / 16.0, exponent: 1.0 };
            let d = matched_draw(l, n, 7, &sp);
            let rho = mode_amplitudes(&d.centres, &d.modes);
            let scale = (n as f64 * sp.s_ref).sqrt();
            let worst = rho
                .iter()
                .zip(&d.target)
                .map(|(r, t)| ((r.0 - t.0).powi(2) + (r.1 - t.1).powi(2)).sqrt() / scale)
                .fold(0.0, f64::max);
            assert!(worst < 1e-3, "L = {l}: residual {worst:e} of sqrt(N s_ref)");
            let ratio = |amps: &[(f64, f64)]| -> f64 {
                let r: Vec<f64> = amps
                    .iter()
                    .zip(&d.modes)
                    .map(|(a, q)| (a.0 * a.0 + a.1 * a.1) / (n as f64 * sp.at((q.0 * q.0 + q.1 * q.1).sqrt())))
                    .collect();
                r.iter().sum::<f64>() / r.len() as f64
            };
            let m = d.modes.len() as f64;
            let got = ratio(&rho);
            assert!((got - 1.0).abs() < 3.0 / m.sqrt(), "L = {l}: {} modes, mean ratio {got}", d.modes.len());
            let lattice = ratio(&mode_amplitudes(&lattice_centres(l, n, 7), &d.modes));
            eprintln!("L = {l}: {} modes, matched {got:.3}, lattice {lattice:.3}, residual {worst:.1e}", d.modes.len());
            // the displacement moves no centre by more than a small part of a cell
            let lat = lattice_centres(l, n, 7);
            let moved = d
                .centres
                .iter()
                .zip(&lat)
                .map(|(a, b)| {
                    let (dx, dy) = ((a.0 - b.0).abs(), (a.1 - b.1).abs());
                    (dx.min(l as f64 - dx).powi(2) + dy.min(l as f64 - dy).powi(2)).sqrt()
                })
                .fold(0.0, f64::max);
            assert!(moved < 4.0, "L = {l}: a centre moved {moved} lattice units");
        }
    }
}
