//! Per-frame observables: the isotropic pressure field P_osm, the interaction pressure P_int,
//! and per-cell means of a field over a disk of radius R around each centre.
//!
//! P_osm(x) = sum_n [mu_n p - f_n] (MODEL.md), with the local free-energy density
//! f_n = gamma [4 p^2 (1-p)^2/lambda + lambda |grad p|^2] + (kappa/lambda)(S2 - p^2) p^2
//!     + (2 mu/a0)(1 - A_n/a0) p^2 - omega lambda grad p . (grad S1 - grad p).
//! Sign: a cell squeezed below its target area (A_n < a0) has an area term
//! mu p - f = -(2 mu/a0)(1 - A_n/a0) p^2 < 0, so P_osm is lowest in the most compressed cells.
//! "High" P_osm therefore marks the least squeezed cells (MODEL.md notes the same); P_int
//! ranks them the other way round. Every output names which field it holds.

use super::Simulation;
use rayon::prelude::*;

/// The pressure fields of one state, from one scatter of the global sums.
pub struct Pressures {
    /// P_osm (see the module doc)
    pub osm: Vec<f32>,
    /// P_int, the interaction pressure of the global pass
    pub int: Vec<f32>,
    /// the trace form -tr(sigma)/2 = P_osm + gamma lambda sum_n |grad phi_n|^2 (the Korteweg
    /// stress of the interface term adds its gradient square to the trace)
    pub trace: Vec<f32>,
}

impl Simulation {
    /// P_osm, P_int and the trace form of the current state. The global sums are scattered
    /// once and the per-node terms of P_osm and of the trace form summed in one pass over the
    /// patches (central differences), each node's terms added in cell order as a pass of its
    /// own would add them.
    pub fn pressures(&mut self) -> Pressures {
        let (l, p) = (self.l, self.patch());
        let w = p + 2;
        let ph = self.phys;
        let a0 = ph.a0();
        let (s1, s2, lap_s1, p_int) = self.refresh();
        // the central differences of S1 once per node of the box (periodic), not once per
        // node of every patch that covers it
        let mut ds1 = vec![[0f32; 2]; l * l];
        ds1.par_chunks_mut(l).enumerate().for_each(|(y, row)| {
            let (up, dn) = (((y + l - 1) % l) * l, ((y + 1) % l) * l);
            for (x, d) in row.iter_mut().enumerate() {
                let (xl, xr) = (if x == 0 { l - 1 } else { x - 1 }, if x + 1 == l { 0 } else { x + 1 });
                *d = [s1[y * l + xr] - s1[y * l + xl], s1[dn + x] - s1[up + x]];
            }
        });
        let (s2, lap_s1, int) = (s2.to_vec(), lap_s1.to_vec(), p_int.to_vec());
        let (g, la, ka, mu, om) = (ph.gamma, ph.lambda, ph.kappa, ph.mu, ph.omega);
        let [osm, extra] = self.scatter_many(|c, i, gi| {
            let x = c.phi[i] as f64;
            let lap = (c.phi[i - 1] + c.phi[i + 1] + c.phi[i - w] + c.phi[i + w]) as f64 - 4.0 * x;
            let gx = 0.5 * (c.phi[i + 1] - c.phi[i - 1]) as f64;
            let gy = 0.5 * (c.phi[i + w] - c.phi[i - w]) as f64;
            let (sx, sy) = (0.5 * ds1[gi][0] as f64, 0.5 * ds1[gi][1] as f64);
            let q2 = s2[gi] as f64;
            let area = 1.0 - c.area / a0;
            let mu_n =
                (8.0 * g / la) * x * (1.0 - x) * (1.0 - 2.0 * x) - 2.0 * g * la * lap - (4.0 * mu / a0) * area * x
                    + (2.0 * ka / la) * x * (q2 - x * x)
                    - 2.0 * om * la * (lap_s1[gi] as f64 - lap);
            let f_n = g * (4.0 * x * x * (1.0 - x) * (1.0 - x) / la + la * (gx * gx + gy * gy))
                + (ka / la) * (q2 - x * x) * x * x
                + (2.0 * mu / a0) * area * x * x
                - om * la * (gx * (sx - gx) + gy * (sy - gy));
            [(mu_n * x - f_n) as f32, (g * la * (gx * gx + gy * gy)) as f32]
        });
        let trace = osm.iter().zip(&extra).map(|(a, b)| a + b).collect();
        Pressures { osm, int, trace }
    }
}

impl Simulation {
    /// Which cell owns each node (the largest phi there; -1 where every phi < 0.25): the
    /// cell outlines of the pressure-map panel. Sequential, in cell order.
    pub fn owner_field(&self) -> Vec<f32> {
        let (l, p) = (self.l, self.patch());
        let w = p + 2;
        let mut best = vec![0.25f32; l * l];
        let mut owner = vec![-1f32; l * l];
        for (n, c) in self.cells.iter().enumerate() {
            for r in 0..p {
                let gr = (c.oy + r) % l;
                for q in 0..p {
                    let g = gr * l + (c.ox + q) % l;
                    let v = c.phi[(r + 1) * w + q + 1];
                    if v > best[g] {
                        best[g] = v;
                        owner[g] = n as f32;
                    }
                }
            }
        }
        owner
    }
}

/// Mean of `field` (L x L, row-major) over nodes within `radius` of each centre (`<=`,
/// node-centred, minimum image); NaN nodes are skipped. Returns (means, skipped NaN count).
pub fn disk_means(field: &[f32], l: usize, centres: &[(f64, f64)], radius: f64) -> (Vec<f64>, usize) {
    let ([means], nan) = disk_means_many([field], l, centres, radius);
    (means, nan)
}

/// [`disk_means`] of `K` fields over the same disks in one pass, the cells in parallel (each
/// cell's sums in node order, so the means do not depend on the thread count). The NaN count
/// is over all `K` fields.
pub fn disk_means_many<const K: usize>(
    fields: [&[f32]; K],
    l: usize,
    centres: &[(f64, f64)],
    radius: f64,
) -> ([Vec<f64>; K], usize) {
    let ri = radius.ceil() as i64 + 1;
    let li = l as i64;
    let per_cell: Vec<([f64; K], usize)> = centres
        .par_iter()
        .map(|&(cx, cy)| {
            let (bx, by) = (cx.round() as i64, cy.round() as i64);
            let (mut s, mut n, mut nan) = ([0.0f64; K], [0usize; K], 0);
            for dy in -ri..=ri {
                for dx in -ri..=ri {
                    let (x, y) = (bx + dx, by + dy);
                    let (ex, ey) = (x as f64 - cx, y as f64 - cy);
                    if ex * ex + ey * ey <= radius * radius {
                        let g = (y.rem_euclid(li) * li + x.rem_euclid(li)) as usize;
                        for k in 0..K {
                            let v = fields[k][g];
                            if v.is_nan() {
                                nan += 1;
                            } else {
                                s[k] += v as f64;
                                n[k] += 1;
                            }
                        }
                    }
                }
            }
            (std::array::from_fn(|k| if n[k] > 0 { s[k] / n[k] as f64 } else { f64::NAN }), nan)
        })
        .collect();
    let nan = per_cell.iter().map(|c| c.1).sum();
    (std::array::from_fn(|k| per_cell.iter().map(|c| c.0[k]).collect()), nan)
}
