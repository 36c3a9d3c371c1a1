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

use super::{Fresh, Kernels, Simulation};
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
    /// P_osm, P_int and the trace form of the current state (its sums scattered afresh).
    pub fn pressures(&mut self) -> Pressures {
        self.fresh().pressures()
    }
}

impl Fresh<'_> {
    /// P_osm, P_int and the trace form of this state. The per-node terms of P_osm and of the
    /// trace form are summed in one pass over the patches (central differences), a patch row
    /// at a time, each node's terms added in cell order as a pass of its own would add them.
    pub fn pressures(&self) -> Pressures {
        let sim = self.sim();
        let (l, p) = (sim.l, sim.patch());
        let w = p + 2;
        let ph = sim.phys;
        let a0 = ph.a0();
        let (s1, s2, lap_s1, int) = self.fields();
        // the central differences of S1 once per node of the box (periodic), not once per
        // node of every patch that covers it
        let (mut dsx, mut dsy) = (vec![0f32; l * l], vec![0f32; l * l]);
        dsx.par_chunks_mut(l).zip(dsy.par_chunks_mut(l)).enumerate().for_each(|(y, (rx, ry))| {
            let (up, dn) = (((y + l - 1) % l) * l, ((y + 1) % l) * l);
            for (x, (dx, dy)) in rx.iter_mut().zip(ry.iter_mut()).enumerate() {
                let (xl, xr) = (if x == 0 { l - 1 } else { x - 1 }, if x + 1 == l { 0 } else { x + 1 });
                (*dx, *dy) = (s1[y * l + xr] - s1[y * l + xl], s1[dn + x] - s1[up + x]);
            }
        });
        let kernels = sim.kernels;
        let [osm, extra] = sim.scatter_rows(|c, i0, g0, [o_osm, o_extra]| {
            let n = o_osm.len();
            let phi = &c.phi;
            let stencil =
                [&phi[i0..][..n], &phi[i0 - 1..][..n], &phi[i0 + 1..][..n], &phi[i0 - w..][..n], &phi[i0 + w..][..n]];
            let fields = [&dsx[g0..][..n], &dsy[g0..][..n], &s2[g0..][..n], &lap_s1[g0..][..n]];
            let k = super::RowCoefs { phys: ph, a0, area: 1.0 - c.area / a0 };
            match kernels {
                Kernels::Portable => super::portable::pressure_row(&k, stencil, fields, o_osm, o_extra),
                #[cfg(target_arch = "x86_64")]
                Kernels::Avx(proof) => super::avx::pressure_row(proof, &k, stencil, fields, o_osm, o_extra),
            }
        });
        let trace = osm.iter().zip(&extra).map(|(a, b)| a + b).collect();
        Pressures { osm, int: int.to_vec(), trace }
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
            // the disk's columns wrapped once, not at every node
            let cols: Vec<usize> = (-ri..=ri).map(|dx| (bx + dx).rem_euclid(li) as usize).collect();
            for dy in -ri..=ri {
                let y = by + dy;
                let (ey, row) = (y as f64 - cy, y.rem_euclid(li) as usize * l);
                for (dx, col) in (-ri..=ri).zip(&cols) {
                    let ex = (bx + dx) as f64 - cx;
                    if ex * ex + ey * ey <= radius * radius {
                        let g = row + col;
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

#[cfg(test)]
mod tests {
    use super::super::init::random_cells;
    use super::*;
    use crate::model::Physics;

    /// A small crowded box a few steps into its run.
    fn crowded(kernels: Kernels) -> Simulation {
        let ph = Physics::paper();
        let (l, margin) = (96, 14);
        let n = (1.4 * (l * l) as f64 / ph.a0()).round() as usize;
        let mut sim = Simulation::new(ph, l, margin, 0.2, random_cells(&ph, l, n, margin, 4.0, 3));
        sim.set_kernels(kernels);
        (0..5).for_each(|_| sim.step_with(ph.zeta).unwrap());
        sim
    }

    /// The definition node by node: every cell's terms added in cell order into the box, each
    /// term in double precision and rounded to single, as the row kernels must add them.
    fn nodewise(sim: &mut Simulation) -> (Vec<f32>, Vec<f32>) {
        let (l, p) = (sim.l, sim.patch());
        let w = p + 2;
        let ph = sim.phys;
        let a0 = ph.a0();
        let state = sim.fresh();
        let (s1, s2, lap_s1, _) = state.fields();
        let (g, la, ka, mu, om) = (ph.gamma, ph.lambda, ph.kappa, ph.mu, ph.omega);
        let (mut osm, mut extra) = (vec![0f32; l * l], vec![0f32; l * l]);
        for c in &state.sim().cells {
            for r in 0..p {
                for q in 0..p {
                    let (gy, gx0) = ((c.oy + r) % l, (c.ox + q) % l);
                    let gi = gy * l + gx0;
                    let i = (r + 1) * w + q + 1;
                    let (xl, xr) = ((gx0 + l - 1) % l, (gx0 + 1) % l);
                    let (up, dn) = (((gy + l - 1) % l) * l, ((gy + 1) % l) * l);
                    let ds = [s1[gy * l + xr] - s1[gy * l + xl], s1[dn + gx0] - s1[up + gx0]];
                    let x = c.phi[i] as f64;
                    let lap = (c.phi[i - 1] + c.phi[i + 1] + c.phi[i - w] + c.phi[i + w]) as f64 - 4.0 * x;
                    let gx = 0.5 * (c.phi[i + 1] - c.phi[i - 1]) as f64;
                    let gy_ = 0.5 * (c.phi[i + w] - c.phi[i - w]) as f64;
                    let (sx, sy) = (0.5 * ds[0] as f64, 0.5 * ds[1] as f64);
                    let q2 = s2[gi] as f64;
                    let area = 1.0 - c.area / a0;
                    let mu_n = (8.0 * g / la) * x * (1.0 - x) * (1.0 - 2.0 * x)
                        - 2.0 * g * la * lap
                        - (4.0 * mu / a0) * area * x
                        + (2.0 * ka / la) * x * (q2 - x * x)
                        - 2.0 * om * la * (lap_s1[gi] as f64 - lap);
                    let f_n = g * (4.0 * x * x * (1.0 - x) * (1.0 - x) / la + la * (gx * gx + gy_ * gy_))
                        + (ka / la) * (q2 - x * x) * x * x
                        + (2.0 * mu / a0) * area * x * x
                        - om * la * (gx * (sx - gx) + gy_ * (sy - gy_));
                    osm[gi] += (mu_n * x - f_n) as f32;
                    extra[gi] += (g * la * (gx * gx + gy_ * gy_)) as f32;
                }
            }
        }
        (osm, extra)
    }

    fn bits(v: &[f32]) -> Vec<u32> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    #[test]
    fn row_kernels_give_the_nodewise_pressures_to_the_bit() {
        for k in Kernels::available() {
            let mut sim = crowded(k);
            let (osm, extra) = nodewise(&mut sim);
            let p = sim.pressures();
            assert_eq!(bits(&p.osm), bits(&osm), "P_osm, {k:?} kernels");
            let trace: Vec<f32> = osm.iter().zip(&extra).map(|(a, b)| a + b).collect();
            assert_eq!(bits(&p.trace), bits(&trace), "trace form, {k:?} kernels");
            assert!(p.osm.iter().any(|x| *x != 0.0), "a crowded box has pressure");
        }
    }

    #[test]
    fn a_frame_taken_inside_the_next_step_is_the_frame_after_the_last() {
        let zeta = Physics::paper().zeta;
        let (mut a, mut b) = (crowded(Kernels::best()), crowded(Kernels::best()));
        let after = a.pressures();
        a.step_with(zeta).unwrap();
        let inside = b.step_observed(zeta, |state| state.pressures()).unwrap();
        for (x, y, what) in [
            (&after.osm, &inside.osm, "P_osm"),
            (&after.int, &inside.int, "P_int"),
            (&after.trace, &inside.trace, "trace"),
        ] {
            assert_eq!(bits(x), bits(y), "{what}");
        }
        // and the step that took it went on as a plain step
        let pos = |s: &Simulation| {
            s.cells.iter().map(|c| (c.cx.to_bits(), c.cy.to_bits(), c.vx.to_bits())).collect::<Vec<_>>()
        };
        assert_eq!(pos(&a), pos(&b));
        assert_eq!(bits(&a.pressures().osm), bits(&b.pressures().osm));
    }
}
