//! Random initial condition: centres by random sequential addition with a minimum separation
//! of 0.9 r (r = sqrt(L^2 / (N pi)), the radius at packing 1), each cell a disk with the
//! equilibrium interface profile phi = (1 - tanh((d - r0)/lambda)) / 2 of the Cahn-Hilliard
//! term (its width is exactly lambda for these coefficients).
//!
//! The random stream is Pcg64 seeded from the seed alone: value-stable across platforms and
//! rand versions, and independent of the thread count (placement is sequential).

use super::{Cell, Physics};
use rand::{RngExt, SeedableRng};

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
    random_centres(l, n, seed).into_iter().map(|(x, y)| disk_cell(x, y, r0, phys, l, margin)).collect()
}
