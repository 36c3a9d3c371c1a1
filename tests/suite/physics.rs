//! Physics invariants of the simulator, each with its tolerance and the reason for it.

use episcale::model::init::{disk_cell, random_cells};
use episcale::model::run::{run, RunNumerics, RunSpec};
use episcale::model::{Cell, Physics, Simulation};

const M: usize = 18;

fn passive() -> Physics {
    Physics { zeta: 0.0, ..Physics::paper() }
}

fn sim(cells: Vec<Cell>, l: usize, dt: f64) -> Simulation {
    Simulation::new(passive(), l, M, dt, cells)
}

#[test]
fn isolated_cell_relaxes_to_a_disk_of_area_near_a0() {
    let ph = passive();
    let mut s = sim(vec![disk_cell(32.3, 31.7, 0.5 * ph.radius, &ph, 64, M)], 64, 0.05);
    for _ in 0..6000 {
        s.step_with(0.0).unwrap();
    }
    let a_before = s.cells[0].area;
    for _ in 0..1000 {
        s.step_with(0.0).unwrap();
    }
    let c = &s.cells[0];
    // stationary: A changed by less than 1e-4 relative over the last 50 time units
    assert!((c.area - a_before).abs() < 1e-4 * c.area, "A still moving: {a_before} -> {}", c.area);
    let ratio = c.area / ph.a0();
    // Not exactly a0: the line tension of the interface, sigma = 2 gamma / 3 for the tanh
    // profile of width lambda, balances the area penalty. With A = pi (R_e^2 - R_e lambda) for
    // that profile, dF/dR_e = 0 gives 1 - A/a0 = sigma a0 / (mu (2 R_e - lambda)), about 0.12
    // here. Tolerance 0.02: the sharp-interface estimate ignores lattice sums and curvature
    // corrections of order lambda / R.
    let re = 0.5 * (ph.lambda + (ph.lambda * ph.lambda + 4.0 * c.area / std::f64::consts::PI).sqrt());
    let predicted = 1.0 - (2.0 * ph.gamma / 3.0) * ph.a0() / (ph.mu * (2.0 * re - ph.lambda));
    assert!((ratio - predicted).abs() < 0.02, "A/a0 = {ratio}, line-tension balance predicts {predicted}");
    assert!(ratio > 0.8 && ratio < 1.0, "A/a0 = {ratio}");
    // a disk: the traceless shape tensor is ~0 compared with its scale (perimeter / lambda)
    let scale = 2.0 * std::f64::consts::PI * ph.radius / ph.lambda;
    assert!(c.sxx.hypot(c.sxy) < 1e-3 * scale, "shape tensor {} {}", c.sxx, c.sxy);
    // bulk phi near 1 (the area term lifts it a little)
    assert!((c.phi_max - 1.0).abs() < 0.05, "max phi {}", c.phi_max);
    // it did not move (no activity, no neighbours): f32 noise only
    assert!((c.cx - 32.3).abs() < 0.05 && (c.cy - 31.7).abs() < 0.05, "centre {} {}", c.cx, c.cy);
}

#[test]
fn passive_relaxation_never_raises_the_free_energy() {
    let ph = passive();
    let l = 64;
    let n = (1.4 * (l * l) as f64 / ph.a0()).round() as usize;
    let mut s = sim(random_cells(&ph, l, n, M, 4.0, 3), l, 0.05);
    let mut e = s.free_energy();
    let e0 = e;
    for k in 0..400 {
        s.step_with(0.0).unwrap();
        let e1 = s.free_energy();
        // f32 fields: a rise below 1e-6 relative is rounding, not physics
        assert!(e1 <= e + 1e-6 * e.abs(), "step {k}: free energy rose {e} -> {e1}");
        e = e1;
    }
    assert!(e < 0.95 * e0, "the free energy should fall noticeably: {e0} -> {e}");
}

#[test]
fn two_cells_pressed_together_move_apart_symmetrically() {
    let ph = passive();
    let l = 80;
    let cells = vec![disk_cell(34.0, 40.0, ph.radius, &ph, l, M), disk_cell(46.0, 40.0, ph.radius, &ph, l, M)];
    let mut s = sim(cells, l, 0.05);
    let d0 = s.cells[1].cx - s.cells[0].cx;
    for _ in 0..200 {
        s.step_with(0.0).unwrap();
        let (a, b) = (&s.cells[0], &s.cells[1]);
        // Newton's third law: the pair force cancels; f32 sums over ~1400 nodes leave ~1e-6
        // of the force scale
        let scale = a.vx.abs().max(1e-6);
        assert!((a.vx + b.vx).abs() < 1e-3 * scale + 1e-7, "vx {} {}", a.vx, b.vx);
        assert!((a.vy + b.vy).abs() < 1e-3 * scale + 1e-7 && a.vy.abs() < 1e-3 * scale + 1e-7);
    }
    let d1 = s.cells[1].cx - s.cells[0].cx;
    assert!(d1 > d0 + 0.5, "the cells should separate: {d0} -> {d1}");
    // mirror symmetry about x = 40
    assert!(((s.cells[0].cx - 40.0) + (s.cells[1].cx - 40.0)).abs() < 1e-3);
}

fn shifted(cells: &[Cell], dx: usize, dy: usize, l: usize) -> Vec<Cell> {
    cells
        .iter()
        .map(|c| {
            let mut c = c.clone();
            c.ox = (c.ox + dx) % l;
            c.oy = (c.oy + dy) % l;
            c.cx = (c.cx + dx as f64) % l as f64;
            c.cy = (c.cy + dy as f64) % l as f64;
            c
        })
        .collect()
}

#[test]
fn a_whole_lattice_shift_shifts_the_trajectory_exactly() {
    let ph = Physics::paper();
    let l = 64;
    let n = (1.4 * (l * l) as f64 / ph.a0()).round() as usize;
    let cells = random_cells(&ph, l, n, M, 4.0, 9);
    let (dx, dy) = (17, 41);
    let mut a = Simulation::new(ph, l, M, 0.05, cells.clone());
    let mut b = Simulation::new(ph, l, M, 0.05, shifted(&cells, dx, dy, l));
    for _ in 0..300 {
        a.step_with(ph.zeta).unwrap();
        b.step_with(ph.zeta).unwrap();
    }
    for (ca, cb) in a.cells.iter().zip(&b.cells) {
        // phi: bitwise (every sum runs in the same order wherever the seam cuts a patch)
        assert_eq!(ca.phi, cb.phi);
        assert_eq!((ca.ox + dx) % l, cb.ox);
        assert_eq!((ca.oy + dy) % l, cb.oy);
        // centres: equal up to the rounding of adding the patch origin (~1e-14)
        let ex = ((ca.cx + dx as f64) % l as f64 - cb.cx).abs();
        let ey = ((ca.cy + dy as f64) % l as f64 - cb.cy).abs();
        assert!(ex.min(l as f64 - ex) < 1e-9 && ey.min(l as f64 - ey) < 1e-9);
        assert_eq!(ca.vx, cb.vx);
    }
}

#[test]
fn a_cell_crossing_the_periodic_seam_keeps_its_area_and_a_continuous_centre() {
    let ph = passive();
    let l = 80;
    // the right cell of the pair is pushed across x = L
    let pair =
        |x0: f64| vec![disk_cell(x0, 40.0, ph.radius, &ph, l, M), disk_cell(x0 + 12.0, 40.0, ph.radius, &ph, l, M)];
    let mut seam = sim(pair(l as f64 - 14.0).into_iter().map(|c| wrap(c, l)).collect(), l, 0.05);
    let mut inner = sim(pair(20.0), l, 0.05);
    let mut last = seam.cells[1].cx;
    let mut unwrapped = last;
    for _ in 0..1500 {
        seam.step_with(0.0).unwrap();
        inner.step_with(0.0).unwrap();
        let x = seam.cells[1].cx;
        let mut d = x - last;
        if d > l as f64 / 2.0 {
            d -= l as f64;
        } else if d < -(l as f64) / 2.0 {
            d += l as f64;
        }
        assert!(d.abs() < 0.2, "centre jumped by {d}");
        unwrapped += d;
        last = x;
        // the same physics as the interior copy, to f32 rounding of the centre
        assert!((seam.cells[1].area - inner.cells[1].area).abs() < 1e-9 * inner.cells[1].area);
    }
    assert!(unwrapped > l as f64, "the cell should have crossed the seam: x = {unwrapped}");
}

fn wrap(mut c: Cell, l: usize) -> Cell {
    c.cx = c.cx.rem_euclid(l as f64);
    c
}

fn final_centres(dt: f64, t: f64) -> Vec<f64> {
    let ph = Physics::paper();
    let l = 64;
    let n = (1.4 * (l * l) as f64 / ph.a0()).round() as usize;
    let mut s = Simulation::new(ph, l, M, dt, random_cells(&ph, l, n, M, 4.0, 5));
    for _ in 0..(t / dt).round() as usize {
        s.step_with(ph.zeta).unwrap();
    }
    s.cells.iter().flat_map(|c| [c.cx, c.cy, c.area]).collect()
}

#[test]
fn forward_euler_converges_at_first_order() {
    let t = 4.0;
    let (a, b, c) = (final_centres(0.2, t), final_centres(0.1, t), final_centres(0.05, t));
    let norm = |x: &[f64], y: &[f64]| x.iter().zip(y).map(|(p, q)| (p - q).powi(2)).sum::<f64>().sqrt();
    let ratio = norm(&a, &b) / norm(&b, &c);
    // first order: e(dt) - e(dt/2) halves with dt, so the ratio of successive differences is 2
    // (the band allows the O(dt^2) remainder at these steps)
    assert!((1.7..2.4).contains(&ratio), "ratio of successive differences {ratio}");
}

#[test]
fn a_step_beyond_the_stability_limit_is_caught() {
    let ph = Physics::paper();
    let l = 100;
    let spec = RunSpec {
        model: ph,
        numerics: RunNumerics {
            box_size: l,
            cells: (1.4 * (l * l) as f64 / ph.a0()).round() as usize,
            dt: 0.6,
            margin: M,
            relax: 100.0,
            t_end: 10.0,
            sample_every: 5.0,
            field_every: 0.0,
            init_radius: 0.5,
            init: episcale::model::init::Placement::Random,
            spectrum: None,
        },
        seed: 1,
    };
    let e = run(&spec, |_, _| {}).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("simulation unstable at step") && msg.contains("with dt = 0.6") && msg.contains("cell"),
        "{msg}"
    );
    assert!(msg.contains("hint: reduce dt"), "{msg}");
    // and a step well inside the limit runs
    let mut ok = spec.clone();
    (ok.numerics.dt, ok.numerics.relax, ok.numerics.t_end) = (0.2, 10.0, 2.0);
    run(&ok, |_, _| {}).unwrap();
}

#[test]
fn relaxation_at_packing_1_4_matches_the_reference_code() {
    // Reference (MODEL.md): mean A/a0 levels off at about 0.555, max phi 1.12-1.17 after
    // t = 80-100. Our initial disks differ from the reference's, and "about" is all it gives:
    // we accept 0.555 +- 0.02 and max phi in [1.10, 1.19].
    let ph = Physics::paper();
    let l = 200;
    let spec = RunSpec {
        model: ph,
        numerics: RunNumerics {
            box_size: l,
            cells: 279,
            dt: 0.05,
            margin: M,
            relax: 100.0,
            t_end: 0.0,
            sample_every: 1.0,
            field_every: 0.0,
            init_radius: 0.5,
            init: episcale::model::init::Placement::Random,
            spectrum: None,
        },
        seed: 1,
    };
    let tr = run(&spec, |_, _| {}).unwrap();
    let mean = tr.area.iter().sum::<f64>() / 279.0 / ph.a0();
    assert!((mean - 0.555).abs() < 0.02, "mean A/a0 = {mean}");
    assert!((1.10..=1.19).contains(&tr.max_phi), "max phi = {}", tr.max_phi);
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let ph = Physics::paper();
    let spec = RunSpec {
        model: ph,
        numerics: RunNumerics {
            box_size: 64,
            cells: 29,
            dt: 0.05,
            margin: M,
            relax: 2.0,
            t_end: 3.0,
            sample_every: 1.0,
            field_every: 1.0,
            init_radius: 0.5,
            init: episcale::model::init::Placement::Random,
            spectrum: None,
        },
        seed: 4,
    };
    let go = |k: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(k).build().unwrap();
        pool.install(|| run(&spec, |_, _| {}).unwrap())
    };
    let (a, b) = (go(1), go(2));
    assert_eq!(a.x, b.x);
    assert_eq!(a.vx, b.vx);
    assert_eq!(a.p_osm, b.p_osm);
    assert_eq!(a.field_osm, b.field_osm);
}

#[test]
fn spatial_update_order_gives_the_same_bits_as_cell_order() {
    // the cell update walks cells in spatial order for locality; a cell's update reads only the
    // global fields and its own patch, so the order must not change one bit
    let ph = Physics::paper();
    let (l, n) = (96, 40);
    let cells = episcale::model::init::random_cells(&ph, l, n, 12, 4.0, 3);
    let go = |spatial: bool| {
        let mut sim = episcale::model::Simulation::new(ph, l, 12, 0.1, cells.clone());
        sim.spatial_order = spatial;
        for _ in 0..30 {
            sim.step_with(ph.zeta).unwrap();
        }
        sim.cells.iter().map(|c| (c.ox, c.oy, c.phi.clone(), c.vx.to_bits(), c.vy.to_bits())).collect::<Vec<_>>()
    };
    assert!(go(true) == go(false), "spatial and cell order differ");
}

/// A short run of 29 cells in a 64 box, sampled every 0.4 with a field snapshot every 1.
fn small_run() -> RunSpec {
    RunSpec {
        model: Physics::paper(),
        numerics: RunNumerics {
            box_size: 64,
            cells: 29,
            dt: 0.1,
            margin: M,
            relax: 1.0,
            t_end: 3.05,
            sample_every: 0.4,
            field_every: 1.0,
            init_radius: 0.5,
            init: episcale::model::init::Placement::Random,
            spectrum: None,
        },
        seed: 2,
    }
}

#[test]
fn a_trajectory_is_reserved_at_its_final_size() {
    // the memory estimate counts every array once: none may grow (and so copy) while recording
    let spec = small_run();
    let tr = run(&spec, |_, _| {}).unwrap();
    assert_eq!(tr.time.capacity(), tr.time.len(), "frames");
    assert_eq!(tr.x.capacity(), tr.x.len());
    assert_eq!(tr.p_trace.capacity(), tr.p_trace.len());
    assert_eq!(tr.field_time.capacity(), tr.field_time.len(), "snapshots");
    assert_eq!(tr.field_owner.capacity(), tr.field_owner.len());
    assert!(tr.field_time.len() >= 2 && tr.frames() > tr.field_time.len());
}

/// The bits of a short active run (random start, patches crossing the seam and re-centring),
/// hashed: every state array of every cell after 40 steps.
fn state_hash(margin: usize, kernels: episcale::model::Kernels) -> String {
    let ph = Physics::paper();
    let (l, n) = (96, 40);
    let mut sim = episcale::model::Simulation::new(ph, l, margin, 0.2, random_cells(&ph, l, n, margin, 4.0, 5));
    sim.set_kernels(kernels);
    for _ in 0..40 {
        sim.step_with(ph.zeta).unwrap();
    }
    let mut bytes = Vec::new();
    for c in &sim.cells {
        bytes.extend((c.ox as u64).to_le_bytes());
        bytes.extend((c.oy as u64).to_le_bytes());
        bytes.extend(c.phi.iter().flat_map(|x| x.to_le_bytes()));
        for v in [c.area, c.sxx, c.sxy, c.cx, c.cy, c.vx, c.vy] {
            bytes.extend(v.to_le_bytes());
        }
    }
    episcale::pipeline::hash::sha256_hex(&bytes)
}

#[test]
fn the_simulators_bits_are_pinned() {
    // Every cached trajectory is keyed by the simulate stage's version, not by the bits the
    // kernels produce: a kernel change that alters one bit must bump that version (and so rerun
    // every cached run), and update these hashes. Margin 12 was recorded with simulate v4 before
    // the kernels were blocked into 8-node lanes and the row sums transposed; margins 14 (the
    // presets' patch, rows of 29 = 3 blocks + 5 nodes) and 18 (37 nodes) were recorded with the
    // 8-node blocks before their tails were blocked in 4; every later kernel reproduces them.
    const PINNED: [(usize, &str); 3] = [
        (12, "896b8ff9f2698f51912212db7de6b870c29765a6b8ca26b4bd34ae20f8176bba"),
        (14, "065cbb512819b1a87ce95ce4d989a2b3a825aa464316132a8b6b9709ea125038"),
        (18, "b919880eea9a31a915f7b1d35640d6f6934ed43215e299f1a29e3fbb42d6caae"),
    ];
    // every block kernel this CPU has (SSE2 and AVX) must give them
    let kernels = episcale::model::Kernels::available();
    assert_eq!(kernels[0], episcale::model::Kernels::Portable);
    for k in kernels {
        for (margin, pinned) in PINNED {
            assert_eq!(
                state_hash(margin, k),
                pinned,
                "the simulator's bits changed at margin {margin} with the {k:?} kernels: bump the simulate stage's version"
            );
        }
    }
}

#[test]
fn streamed_series_and_snapshots_equal_the_held_ones_byte_for_byte_and_an_unstable_run_leaves_none() {
    // the stages stream each frame's series and each field snapshot to disk as they are
    // recorded (a big box holds one of each, not all); the files must be the bytes of writing
    // the held arrays at the end
    let spec = small_run();
    let (held, streamed) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let tr = run(&spec, |_, _| {}).unwrap();
    episcale::stages::simulate::write_trajectory(held.path(), &spec, &tr).unwrap();
    let tr2 = episcale::stages::simulate::simulate_into(streamed.path(), &spec, |_, _| {}).unwrap().unwrap();
    assert!(tr2.field_osm.is_empty() && tr2.field_time == tr.field_time && tr2.field_time.len() >= 3);
    // the series too: the streamed run holds their last frame only, and it is the held one's
    assert!(tr2.time == tr.time && tr.frames() >= 3);
    for (a, b) in tr.series().into_iter().zip(tr2.series()) {
        assert_eq!(b.len(), tr.cells);
        assert_eq!(tr.last(a), b);
    }
    let names = |d: &std::path::Path| {
        let mut v: Vec<_> = std::fs::read_dir(d).unwrap().map(|e| e.unwrap().file_name()).collect();
        v.sort();
        v
    };
    assert_eq!(names(held.path()), names(streamed.path()));
    for f in names(held.path()) {
        let (a, b) = (std::fs::read(held.path().join(&f)).unwrap(), std::fs::read(streamed.path().join(&f)).unwrap());
        assert!(a == b, "{f:?} differs");
    }
    let mut bad = spec.clone();
    (bad.numerics.dt, bad.numerics.relax) = (0.9, 60.0);
    let dir = tempfile::tempdir().unwrap();
    let out = episcale::stages::simulate::simulate_into(dir.path(), &bad, |_, _| {}).unwrap();
    assert!(out.is_err(), "dt = 0.9 must be unstable");
    assert!(names(dir.path()).is_empty(), "an unstable run left {:?}", names(dir.path()));
}

#[test]
fn one_pass_pressures_equal_their_fields_computed_apart_at_any_thread_count() {
    // the recorder takes P_osm, P_int and the trace form from one scatter and their disk means
    // from one pass over the cells; each must be bitwise what its own pass gives, whatever the
    // threads (a term dropped or added twice changes the fields by far more than rounding)
    use episcale::model::observe::{disk_means, disk_means_many};
    let ph = Physics::paper();
    let (l, n, margin) = (120, 60, 12);
    let cells = episcale::model::init::random_cells(&ph, l, n, margin, 4.0, 3);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let mut sim = episcale::model::Simulation::new(ph, l, margin, 0.2, cells.clone());
        pool.install(|| {
            (0..10).for_each(|_| sim.step_with(ph.zeta).unwrap());
            let p = sim.pressures();
            let int = sim.interaction_pressure();
            let centres: Vec<(f64, f64)> = sim.cells.iter().map(|c| (c.cx, c.cy)).collect();
            let ([a, b, c], nan) = disk_means_many([&p.osm, &p.int, &p.trace], l, &centres, ph.radius);
            (p, int, centres, [a, b, c], nan)
        })
    };
    let (p, int, centres, means, nan) = run(1);
    assert!(p.int == int, "P_int of the one-pass recorder differs from the global pass's");
    // the gradient square is non-negative, so the trace form lies above P_osm, strictly on
    // interfaces
    assert!(p.trace.iter().zip(&p.osm).all(|(t, o)| t >= o));
    assert!(p.trace.iter().zip(&p.osm).any(|(t, o)| t > o));
    for (k, f) in [&p.osm, &p.int, &p.trace].into_iter().enumerate() {
        let (one, _) = disk_means(f, l, &centres, ph.radius);
        assert!(one.iter().zip(&means[k]).all(|(a, b)| a.to_bits() == b.to_bits()), "field {k}");
    }
    assert_eq!(nan, 0);
    let (p3, _, _, means3, _) = run(3);
    assert!(p3.osm == p.osm && p3.int == p.int && p3.trace == p.trace, "the fields depend on the threads");
    assert!(means3 == means);
}

/// paper.toml's `[matched]` spectra bracket the steady spectrum they were declared from: the
/// least-squares line of ln S_inf on ln q over the committed relaxation fits (wavelength
/// >= 12.5 D, decay over within a third of the run) lies between `below` and `above` from the lowest q
/// of the paper's largest box (L = 2400) up to q_ref. A refit that leaves the band (new runs,
/// another fit) fails here until the declaration is revisited.
#[test]
fn matched_spectra_bracket_the_measured_steady_spectrum() {
    let cfg = episcale::config::load(std::path::Path::new("paper.toml"), Some("verdict"), &[]).unwrap();
    let m = cfg.config.matched.clone().expect("paper.toml declares [matched]");
    let text = std::fs::read_to_string("figures/verdict/relaxation.json").unwrap();
    let r: serde_json::Value = serde_json::from_str(&text).unwrap();
    let t_end = r["declared"]["t_end"].as_f64().unwrap();
    let mut pts = Vec::new();
    for b in r["boxes"].as_array().unwrap() {
        for run in b["runs"].as_array().unwrap() {
            for s in run["shells"].as_array().unwrap() {
                let q = s["q_per_d"].as_f64().unwrap();
                let d = &s["decay"];
                // the fits at wavelengths of 12.5 D and longer (the declaration's data)
                if d.is_null() || 2.0 * std::f64::consts::PI / q < 12.5 * (1.0 - 1e-9) {
                    continue;
                }
                let (tau, s_inf) = (d["tau"].as_f64().unwrap(), d["s_inf"].as_f64().unwrap());
                if d["counted"].as_bool().unwrap() && s_inf > 0.0 && tau * std::f64::consts::LN_2 <= t_end / 3.0 {
                    pts.push(((q / m.q_ref_per_d).ln(), s_inf.ln()));
                }
            }
        }
    }
    assert!(pts.len() >= 10, "{} fits to refit", pts.len());
    let n = pts.len() as f64;
    let (mx, my) = (pts.iter().map(|p| p.0).sum::<f64>() / n, pts.iter().map(|p| p.1).sum::<f64>() / n);
    let slope =
        pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>() / pts.iter().map(|p| (p.0 - mx).powi(2)).sum::<f64>();
    let at = |x: f64| (my + slope * (x - mx)).exp();
    // the reason quotes this fit ("now gives S about <s> (q / q_ref)^<exponent>, exponent sd
    // <sd>"): each number as printed, to its last digit
    let sxx = pts.iter().map(|p| (p.0 - mx).powi(2)).sum::<f64>();
    let s2 = pts.iter().map(|p| (p.1 - my - slope * (p.0 - mx)).powi(2)).sum::<f64>() / (n - 2.0);
    let sd = (s2 / sxx).sqrt();
    let quoted = m.reason.split("now gives S about ").nth(1).expect("the reason quotes the current fit");
    let num = |t: &str| -> (f64, f64) {
        let t: String = t.chars().take_while(|c| c.is_ascii_digit() || *c == '.').collect();
        let digits = t.split('.').nth(1).map_or(0, |f| f.len());
        (t.parse().unwrap(), 0.5 * 10f64.powi(-(digits as i32)))
    };
    let (s_q, ds) = num(quoted);
    let (e_q, de) = num(quoted.split(")^").nth(1).unwrap());
    let (sd_q, dsd) = num(quoted.split("exponent sd ").nth(1).unwrap());
    for (what, fit, (q, d)) in
        [("S(q_ref)", at(0.0), (s_q, ds)), ("exponent", slope, (e_q, de)), ("sd", sd, (sd_q, dsd))]
    {
        assert!((fit - q).abs() <= d + 1e-12, "[matched] reason quotes {what} {q}, the fit gives {fit:.4}");
    }
    let q_low = 2.0 * std::f64::consts::PI / (2400.0 / 16.0);
    for i in 0..=20 {
        let x = (q_low / m.q_ref_per_d).ln() * (1.0 - i as f64 / 20.0);
        let (lo, hi) = (m.below.s_ref * (m.below.exponent * x).exp(), m.above.s_ref * (m.above.exponent * x).exp());
        assert!(lo < at(x) && at(x) < hi, "q/q_ref = {:.3}: fit {:.2e} outside [{lo:.2e}, {hi:.2e}]", x.exp(), at(x));
    }
}
