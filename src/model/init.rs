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
}

impl Placement {
    /// The name paper.toml spells it with.
    pub fn name(&self) -> &'static str {
        match self {
            Placement::Random => "random",
            Placement::Lattice => "lattice",
        }
    }
}

/// Centres for `n` cells in an `l` box by the chosen placement.
pub fn centres(placement: Placement, l: usize, n: usize, seed: u64) -> Vec<(f64, f64)> {
    match placement {
        Placement::Random => random_centres(l, n, seed),
        Placement::Lattice => lattice_centres(l, n, seed),
    }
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
    placed_cells(Placement::Random, phys, l, n, margin, r0, seed)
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
) -> Vec<Cell> {
    centres(placement, l, n, seed).into_iter().map(|(x, y)| disk_cell(x, y, r0, phys, l, margin)).collect()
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
}
