//! Simulator throughput (cell-node updates per second: cells x patch nodes x steps / s) at
//! L = 200 (N = 279) and L = 400 (N = 1114), packing 1.4, margin 18, with 1 and 2 threads,
//! against a baseline in the same process: a simple 5-point stencil + Euler step over the
//! same bytes (every cell's padded f32 patch), which bounds what any patch method can reach;
//! first the locality table (margin 14, L = 400 and 2400: spatial against index order, and the
//! AVX kernels against the SSE2 ones, in one process; the per-node rate of L = 2400 against L = 400, beside the bare stencil's own, which is below 1
//! as well: at L = 2400 its patches and their second copy (2 x 150 MB) stream from memory, at
//! L = 400 (2 x 4 MB) from cache;
//! `EPISCALE_BENCH=locality` prints only it). Before it, what recording costs a run
//! (`EPISCALE_BENCH=recording`) and the runs per hour of two runs side by side against one
//! after the other (`EPISCALE_BENCH=split`).
//! Reference C++ code on a machine of the CI's kind: 15 M/s in cache (L = 100), 6-7.5 M/s at L = 200-400 on
//! one core, no gain from a second thread.

#[path = "common.rs"]
mod common;

use episcale::model::init::{random_cells, Placement};
use episcale::model::observe::disk_means_many;
use episcale::model::run::{run, RunNumerics, RunSpec};
use episcale::model::{Kernels, Physics, Simulation};
use rayon::prelude::*;

/// Where a step's time goes over `steps` steps: the share of each pass.
fn profile(sim: &mut Simulation, steps: usize, pool: &rayon::ThreadPool) -> String {
    let zeta = sim.phys.zeta;
    let mut acc = [0.0f64; 4];
    pool.install(|| {
        for _ in 0..steps {
            let t = sim.step_timed(zeta).unwrap();
            (0..4).for_each(|k| acc[k] += t[k]);
        }
    });
    let tot: f64 = acc.iter().sum();
    let pc = |k: usize| 100.0 * acc[k] / tot;
    format!(
        "scatter {:.0} %, global pass {:.0} %, cell update {:.0} %, stability check {:.0} %",
        pc(0),
        pc(1),
        pc(2),
        pc(3)
    )
}

/// One way to run the step: the order the cells are updated in, and the kernels.
#[derive(Clone, Copy)]
struct Way {
    label: &'static str,
    spatial: bool,
    kernels: Kernels,
}

/// Rates (M cell-node updates/s) of `steps` steps, `reps` times alternating the ways, so that
/// all see the same machine load: (median, min, max) for each way, in the ways' order.
fn rates(
    sim: &mut Simulation,
    ways: &[Way],
    steps: usize,
    reps: usize,
    pool: &rayon::ThreadPool,
) -> Vec<(f64, f64, f64)> {
    let ph = sim.phys;
    let p = sim.patch();
    let work = (sim.cells.len() * p * p * steps) as f64;
    let mut r = vec![Vec::new(); ways.len()];
    for _ in 0..reps {
        for (k, way) in ways.iter().enumerate() {
            sim.spatial_order = way.spatial;
            sim.set_kernels(way.kernels);
            // untimed: the patches laid out in this way's walk (the step does it every 100
            // steps; a walk in cell order keeps the layout it finds)
            sim.relayout();
            pool.install(|| sim.step_with(ph.zeta).unwrap());
            let t0 = std::time::Instant::now();
            pool.install(|| {
                for _ in 0..steps {
                    sim.step_with(ph.zeta).unwrap();
                }
            });
            r[k].push(work / t0.elapsed().as_secs_f64() / 1e6);
        }
    }
    sim.spatial_order = true;
    sim.set_kernels(Kernels::best());
    r.into_iter().map(|v| spread(&v)).collect()
}

/// (median, min, max) of a sample.
fn spread(v: &[f64]) -> (f64, f64, f64) {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    (v[v.len() / 2], v[0], v[v.len() - 1])
}

/// "median (min-max)" of `v` at `d` decimals.
fn median_range(v: &[f64], d: usize) -> String {
    let (m, lo, hi) = spread(v);
    format!("{m:.d$} ({lo:.d$}-{hi:.d$})")
}

/// The bare-stencil bound: one 5-point stencil + Euler update per node of every cell's padded
/// f32 patch (the same bytes a patch method must touch), `steps` times.
fn stencil_steps(patches: &mut [Vec<f32>], scratch: &mut [Vec<f32>], p: usize, steps: usize) {
    let w = p + 2;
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
}

/// The bare-stencil rate (M node updates/s) over the patches of `sim`: (median, min, max).
fn stencil_rate(sim: &Simulation, steps: usize, reps: usize, pool: &rayon::ThreadPool) -> (f64, f64, f64) {
    let p = sim.patch();
    let mut patches: Vec<Vec<f32>> = sim.cells.iter().map(|c| c.phi.clone()).collect();
    let mut scratch: Vec<Vec<f32>> = patches.clone();
    let work = (sim.cells.len() * p * p * steps) as f64;
    let mut v = Vec::new();
    for _ in 0..reps {
        let t0 = std::time::Instant::now();
        pool.install(|| stencil_steps(&mut patches, &mut scratch, p, steps));
        v.push(work / t0.elapsed().as_secs_f64() / 1e6);
    }
    spread(&v)
}

/// Locality: L = 400 against L = 2400 (the paper's box) on 2 threads at margin 14 and packing
/// 1.4, cells updated in spatial order and in index order (the baseline), beside the bare
/// 5-point stencil over the same patches, with the per-node rate of L = 2400 against L = 400
/// of each (the stencil timed after the model's ways, not alternated with them); and simulated
/// cell-tau per wall second at dt = 0.2 (the dt study's choice) against the reference C++ code at its own settings (dt = 2e-3,
/// margin 25, 7.5 M node updates/s per core at L = 200 measured on a machine of the CI's kind: 5.8
/// cell-tau/s per core).
fn locality() {
    let ph = Physics::paper();
    let margin = 14;
    let p = 2 * margin + 1;
    let pool = common::pool(2);
    let best = Kernels::best();
    let ways = [
        Way { label: "spatial order", spatial: true, kernels: best },
        Way { label: "index order", spatial: false, kernels: best },
        Way { label: "spatial, SSE2", spatial: true, kernels: Kernels::Portable },
    ];
    println!(
        "\nlocality, 2 threads, margin {margin}, {best:?} kernels (and spatial order with the SSE2 ones): M cell-node updates/s, median [min, max] of 5 alternating reps"
    );
    let mut at = Vec::new();
    for (l, steps) in [(400usize, 40usize), (2400, 6)] {
        let n = (1.4 * (l * l) as f64 / ph.a0()).round() as usize;
        let mut sim = Simulation::new(ph, l, margin, 0.2, random_cells(&ph, l, n, margin, 4.0, 1));
        pool.install(|| {
            for _ in 0..10 {
                sim.step_with(0.0).unwrap();
            }
        });
        let r = rates(&mut sim, &ways, steps, 5, &pool);
        let bound = stencil_rate(&sim, steps, 5, &pool);
        println!("  L = {l:>4} ({n:>5} cells):");
        for (way, x) in ways.iter().zip(&r) {
            println!("      {:<14} {:>6.1} [{:.1}, {:.1}]", way.label, x.0, x.1, x.2);
        }
        println!("      {:<14} {:>6.1} [{:.1}, {:.1}]", "bare stencil", bound.0, bound.1, bound.2);
        println!(
            "      spatial / index order {:.2}, spatial / bare stencil {:.2}, {best:?} / SSE2 kernels {:.2}",
            r[0].0 / r[1].0,
            r[0].0 / bound.0,
            r[0].0 / r[2].0
        );
        at.push([r[0].0, r[1].0, bound.0]);
        println!("      profile (spatial order): {}", profile(&mut sim, steps, &pool));
    }
    println!(
        "  L = 2400 / L = 400 per-node rate: spatial order {:.2}, index order {:.2}",
        at[1][0] / at[0][0],
        at[1][1] / at[0][1]
    );
    // the bound loses to L too: its patches stream from memory at L = 2400, from cache at 400
    let bound_ratio = at[1][2] / at[0][2];
    println!(
        "  the bare stencil's own L = 2400 / L = 400 rate {bound_ratio:.2}; against it: spatial order {:.2}",
        at[1][0] / at[0][0] / bound_ratio
    );
    let cell_tau = |rate: f64| rate * 1e6 / (p * p) as f64 * 0.2;
    let reference = 7.5e6 / (51.0 * 51.0) * 2e-3 * 2.0; // two cores, as generous to it as can be
    let (t400, t2400) = (cell_tau(at[0][0]), cell_tau(at[1][0]));
    println!(
        "  cell-tau per wall second at dt = 0.2, banded scatter (the presets): L = 400 {t400:.0}, L = 2400 {t2400:.0}; reference code (dt = 2e-3, margin 25, 2 cores) {reference:.1}: ratio {:.0}x at L = 2400",
        t2400 / reference
    );
}

/// A run of the verdict preset's numerics (margin 14, dt = 0.2, fields every 100) at box `l`,
/// packing 1.4, lattice start: `steps` active steps after 10 of relaxation, a frame every
/// `sample` steps.
fn preset_run(l: usize, steps: usize, sample: usize, seed: u64) -> RunSpec {
    let ph = Physics::paper();
    let dt = 0.2;
    RunSpec {
        model: ph,
        numerics: RunNumerics {
            box_size: l,
            cells: (1.4 * (l * l) as f64 / ph.a0()).round() as usize,
            dt,
            margin: 14,
            relax: 10.0 * dt,
            t_end: steps as f64 * dt,
            sample_every: sample as f64 * dt,
            field_every: 100.0,
            init_radius: 0.5,
            init: Placement::Lattice,
            spectrum: None,
        },
        seed,
    }
}

/// M cell-node updates per second of one run of `spec` on `threads` threads.
fn run_rate(spec: &RunSpec, threads: usize) -> f64 {
    let pool = common::pool(threads);
    let t0 = std::time::Instant::now();
    std::hint::black_box(pool.install(|| run(spec, |_, _| {}).unwrap()));
    spec.cell_node_updates() / t0.elapsed().as_secs_f64() / 1e6
}

/// What recording costs a whole run (`model::run`, frames taken inside the next step, L = 400,
/// 1 000 steps): a frame every 25 steps (every 5 tau, the presets' sampling) against one every
/// 500 (every 100 tau), alternating in one process; the share of the run that goes to
/// recording is 1 - rate(25) / rate(500).
fn recording() {
    let (l, steps, reps) = (400usize, 1000usize, 5);
    println!("recording at L = {l}, margin 14, {steps} steps: median (min-max) of {reps}, alternating");
    println!(
        "{:>7} {:>22} {:>22} {:>22}",
        "threads", "M/s, frame/25 steps", "M/s, frame/500 steps", "share of the run"
    );
    for threads in [1usize, 2] {
        let (mut every, mut rare, mut share) = (Vec::new(), Vec::new(), Vec::new());
        for rep in 0..reps {
            let a = run_rate(&preset_run(l, steps, 25, 1 + rep as u64), threads);
            let b = run_rate(&preset_run(l, steps, 500, 1 + rep as u64), threads);
            every.push(a);
            rare.push(b);
            share.push(100.0 * (1.0 - a / b));
        }
        println!(
            "{threads:>7} {:>22} {:>22} {:>22}",
            median_range(&every, 0),
            median_range(&rare, 0),
            format!("{} %", median_range(&share, 1))
        );
    }
}

/// What one frame costs, timed against the step it rides on (L = 400, margin 14, 1 and 2
/// threads, alternating 9 times in one process): a step that takes a frame as the recorder
/// does (the pressures from the fields the step scatters anyway, the three per-cell disk means)
/// against a plain step; the frame's extra time in steps, and the share of a run at one frame
/// every 25 steps (every 5 tau at dt = 0.2). Adjacent short timings: far less noisy than
/// whole runs.
fn frame_cost() {
    let ph = Physics::paper();
    let (l, margin) = (400usize, 14);
    let n = (1.4 * (l * l) as f64 / ph.a0()).round() as usize;
    println!("a frame inside its step at L = {l} (N = {n}), margin {margin}: median (min-max) of 9, alternating");
    println!(
        "{:>7} {:>12} {:>18} {:>20} {:>26}",
        "threads", "step ms", "step + frame ms", "frame / step", "share at 1 frame/25 steps"
    );
    for threads in [1usize, 2] {
        let pool = common::pool(threads);
        let mut sim = Simulation::new(ph, l, margin, 0.2, random_cells(&ph, l, n, margin, 4.0, 1));
        pool.install(|| (0..20).for_each(|_| sim.step_with(ph.zeta).unwrap()));
        let (mut plain, mut with, mut ratio) = (Vec::new(), Vec::new(), Vec::new());
        for _ in 0..9 {
            let t0 = std::time::Instant::now();
            pool.install(|| (0..4).for_each(|_| sim.step_with(ph.zeta).unwrap()));
            let a = t0.elapsed().as_secs_f64() / 4.0 * 1e3;
            let t0 = std::time::Instant::now();
            pool.install(|| {
                for _ in 0..4 {
                    let m = sim
                        .step_observed(ph.zeta, |state| {
                            let p = state.pressures();
                            let centres: Vec<(f64, f64)> = state.sim().cells.iter().map(|c| (c.cx, c.cy)).collect();
                            disk_means_many([&p.osm, &p.int, &p.trace], l, &centres, ph.radius)
                        })
                        .unwrap();
                    std::hint::black_box(m);
                }
            });
            let b = t0.elapsed().as_secs_f64() / 4.0 * 1e3;
            plain.push(a);
            with.push(b);
            ratio.push((b - a) / a);
        }
        let share: Vec<f64> = ratio.iter().map(|r| 100.0 * r / (25.0 + r)).collect();
        println!(
            "{threads:>7} {:>12} {:>18} {:>20} {:>26}",
            median_range(&plain, 2),
            median_range(&with, 2),
            median_range(&ratio, 2),
            format!("{} %", median_range(&share, 1))
        );
    }
}

/// Independent runs at two cores: two one-thread runs side by side against the same two runs
/// one after the other on two threads each (the verdict preset's numerics, random start, a
/// frame every 25 steps, lattice start), alternating in one process: runs per hour of each way and their
/// ratio.
fn split() {
    let reps = 5;
    println!("two runs on 2 cores: side by side (1 thread each) against one after the other (2 threads each); median (min-max) of {reps}, alternating");
    println!(
        "{:>5} {:>6} {:>22} {:>22} {:>20}",
        "L", "steps", "runs/h, 2 x 1 thread", "runs/h, 1 x 2 threads", "ratio"
    );
    for (l, steps) in [(400usize, 1000usize), (800, 500)] {
        let (mut side, mut seq, mut ratio) = (Vec::new(), Vec::new(), Vec::new());
        for rep in 0..reps {
            let specs = [preset_run(l, steps, 25, 10 + 2 * rep as u64), preset_run(l, steps, 25, 11 + 2 * rep as u64)];
            let t0 = std::time::Instant::now();
            std::thread::scope(|s| {
                for spec in &specs {
                    s.spawn(move || std::hint::black_box(common::pool(1).install(|| run(spec, |_, _| {}).unwrap())));
                }
            });
            let a = 2.0 * 3600.0 / t0.elapsed().as_secs_f64();
            let pool = common::pool(2);
            let t0 = std::time::Instant::now();
            for spec in &specs {
                std::hint::black_box(pool.install(|| run(spec, |_, _| {}).unwrap()));
            }
            let b = 2.0 * 3600.0 / t0.elapsed().as_secs_f64();
            side.push(a);
            seq.push(b);
            ratio.push(a / b);
        }
        println!(
            "{l:>5} {steps:>6} {:>22} {:>22} {:>20}",
            median_range(&side, 0),
            median_range(&seq, 0),
            median_range(&ratio, 2)
        );
    }
}

fn main() {
    match std::env::var("EPISCALE_BENCH").as_deref() {
        Ok("locality") => return locality(),
        Ok("recording") => {
            frame_cost();
            return recording();
        }
        Ok("split") => return split(),
        _ => {}
    }
    frame_cost();
    recording();
    split();
    locality();
    let ph = Physics::paper();
    let margin = 18;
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
            let spatial = Way { label: "spatial order", spatial: true, kernels: Kernels::best() };
            let upd = rates(&mut sim, &[spatial], steps, 5, &pool)[0].0 * 1e6;
            let bound = stencil_rate(&sim, steps, 5, &pool).0 * 1e6;
            println!("{l:>5} {n:>6} {threads:>7} {:>14.1} {:>16.1} {:>8.2}", upd / 1e6, bound / 1e6, upd / bound);
            println!("      profile: {}", profile(&mut sim, steps, &pool));
        }
    }
}
