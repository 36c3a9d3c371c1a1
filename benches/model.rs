//! Simulator throughput (cell-node updates per second: cells x patch nodes x steps / s) at
//! L = 200 (N = 279) and L = 400 (N = 1114), packing 1.4, margin 18, with 1 and 2 threads,
//! against a baseline in the same process: a simple 5-point stencil + Euler step over the
//! same bytes (every cell's padded f32 patch), which bounds what any patch method can reach.
//! Reference C++ code on this machine: 15 M/s in cache (L = 100), 6-7.5 M/s at L = 200-400 on
//! one core, no gain from a second thread.

#[path = "common.rs"]
mod common;

use episcale::model::init::random_cells;
use episcale::model::{Physics, Simulation};
use rayon::prelude::*;

fn main() {
    let ph = Physics::paper();
    let margin = 18;
    let p = 2 * margin + 1;
    let steps = 40;
    println!("{:>5} {:>6} {:>7} {:>14} {:>16} {:>8}", "L", "cells", "threads", "model M/s", "stencil M/s", "ratio");
    for l in [200usize, 400] {
        let n = (1.4 * (l * l) as f64 / ph.a0()).round() as usize;
        for threads in [1usize, 2] {
            let pool = common::pool(threads);
            let mut sim = Simulation::new(ph, l, margin, 0.1, random_cells(&ph, l, n, margin, 4.0, 1));
            pool.install(|| {
                for _ in 0..20 {
                    sim.step_with(0.0).unwrap();
                }
            });
            let t = common::median_secs(5, || {
                pool.install(|| {
                    for _ in 0..steps {
                        sim.step_with(ph.zeta).unwrap();
                    }
                })
            });
            let upd = (n * p * p * steps) as f64 / t;
            // baseline: the same padded patches, one 5-point stencil + Euler update per node
            let w = p + 2;
            let mut patches: Vec<Vec<f32>> = sim.cells.iter().map(|c| c.phi.clone()).collect();
            let mut scratch: Vec<Vec<f32>> = vec![vec![0f32; w * w]; n];
            let tb = common::median_secs(5, || {
                pool.install(|| {
                    for _ in 0..steps {
                        patches.par_iter_mut().zip(scratch.par_iter_mut()).for_each(|(ph_, sc)| {
                            for r in 1..=p {
                                for q in 1..=p {
                                    let i = r * w + q;
                                    let x = ph_[i];
                                    let lap = ph_[i - 1] + ph_[i + 1] + ph_[i - w] + ph_[i + w] - 4.0 * x;
                                    sc[i] = x + 0.01 * (lap - x * (1.0 - x) * (1.0 - 2.0 * x));
                                }
                            }
                            std::mem::swap(ph_, sc);
                        });
                    }
                })
            });
            let bound = (n * p * p * steps) as f64 / tb;
            println!("{l:>5} {n:>6} {threads:>7} {:>14.1} {:>16.1} {:>8.2}", upd / 1e6, bound / 1e6, upd / bound);
            // where the time goes
            let mut acc = [0.0f64; 4];
            pool.install(|| {
                for _ in 0..steps {
                    let t = sim.step_timed(ph.zeta).unwrap();
                    for k in 0..4 {
                        acc[k] += t[k];
                    }
                }
            });
            let tot: f64 = acc.iter().sum();
            println!(
                "      profile: scatter {:.0} %, global pass {:.0} %, cell update {:.0} %, stability check {:.0} %",
                100.0 * acc[0] / tot,
                100.0 * acc[1] / tot,
                100.0 * acc[2] / tot,
                100.0 * acc[3] / tot
            );
        }
    }
}
