//! Kernel timings through divan: every analysis, experimental and pipeline kernel beside its
//! baseline, in one process and one table (a group per kernel, the baseline a row of it), with
//! a throughput counter. A ratio is the quotient of two medians of one run: divan prints the
//! rows, it has no API that hands the timings back, so the quotient is read off the table
//! (README, "Speed"). The simulator's tables (`benches/model.rs`) keep their own harness: their
//! ratios compare configurations alternated round by round, which divan cannot express.
//!
//! References measured on a machine of the CI's kind (what the baselines cannot be: other programs):
//! freud 3.4 g(r) on 2 threads, 1e5 points 3 s CPU, 1e6 points 78 s CPU; numpy's 2-D FFT of
//! 4096^2 about 1.4 s CPU; scipy's sparse LU of the 80 x 80 BISM system 1.6 s; Snakemake 9
//! about 2 s for a no-op run of 1000 jobs.
//!
//! `cargo bench --bench kernels` (part of `make bench`); `-- sq` runs one group.

use divan::counter::ItemsCount;
use divan::{black_box, Bencher};
use rand::{RngExt, SeedableRng};
use std::sync::OnceLock;

fn main() {
    divan::main();
}

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap()
}

fn rng(seed: u64) -> rand_pcg::Pcg64 {
    rand_pcg::Pcg64::seed_from_u64(seed)
}

/// g(r) by cell lists, r_max = 10 mean spacings, on 1 and 2 threads (the parallel speed-up).
mod gr {
    use super::*;
    use episcale::analysis::rdf::Rdf;

    fn points(n: usize) -> (f64, Vec<(f64, f64)>, Vec<i8>) {
        let mut r = rng(1);
        let l = (n as f64).sqrt(); // unit density: mean spacing 1
        let pts = (0..n).map(|_| (r.random::<f64>() * l, r.random::<f64>() * l)).collect();
        (l, pts, (0..n).map(|i| [1, -1, 0, 0][i % 4]).collect())
    }

    #[divan::bench(args = [1, 2], sample_count = 5)]
    fn points_1e5(b: Bencher, threads: usize) {
        run(b, 100_000, threads)
    }

    #[divan::bench(args = [1, 2], sample_count = 3)]
    fn points_1e6(b: Bencher, threads: usize) {
        run(b, 1_000_000, threads)
    }

    fn run(b: Bencher, n: usize, threads: usize) {
        let (l, pts, lab) = points(n);
        let pool = pool(threads);
        b.counter(ItemsCount::new(n)).bench_local(|| {
            pool.install(|| {
                let mut g = Rdf::new(l, 10.0, 0.1);
                g.add_frame(black_box(&pts), &lab);
                g
            })
        });
    }
}

/// S(q) of a 4096^2 field (real FFT, mean removal, radial bins) against a bare parallel real
/// 2-D FFT of the same field on the same threads (the bound: goal <= 2x) and a serial complex
/// 2-D FFT (what numpy does).
mod sq {
    use super::*;
    use rustfft::num_complex::Complex;
    use rustfft::FftPlanner;

    const M: usize = 4096;

    fn field() -> &'static [f64] {
        static F: OnceLock<Vec<f64>> = OnceLock::new();
        F.get_or_init(|| {
            let mut r = rng(2);
            (0..M * M).map(|_| r.random::<f64>()).collect()
        })
    }

    #[divan::bench(sample_count = 10)]
    fn structure_factor(b: Bencher) {
        let view = ndarray::ArrayView2::from_shape((M, M), field()).unwrap();
        b.counter(ItemsCount::new(M * M)).bench_local(|| episcale::analysis::sq::structure_factor(black_box(view)));
    }

    #[divan::bench(sample_count = 10)]
    fn structure_factor_1_thread(b: Bencher) {
        let view = ndarray::ArrayView2::from_shape((M, M), field()).unwrap();
        let pool = pool(1);
        b.counter(ItemsCount::new(M * M))
            .bench_local(|| pool.install(|| episcale::analysis::sq::structure_factor(black_box(view))));
    }

    #[divan::bench(sample_count = 10)]
    fn baseline_bare_real_fft(b: Bencher) {
        use rayon::prelude::*;
        let field = field();
        let nh = M / 2 + 1;
        let r2c = realfft::RealFftPlanner::<f64>::new().plan_fft_forward(M);
        let c2c = FftPlanner::<f64>::new().plan_fft_forward(M);
        b.counter(ItemsCount::new(M * M)).bench_local(|| {
            let mut half = vec![Complex::new(0.0, 0.0); M * nh];
            half.par_chunks_mut(nh).zip(field.par_chunks(M)).for_each_init(
                || (vec![0.0; M], r2c.make_scratch_vec()),
                |(row, scratch), (out, inp)| {
                    row.copy_from_slice(inp);
                    r2c.process_with_scratch(row, out, scratch).unwrap();
                },
            );
            let mut t = vec![Complex::new(0.0, 0.0); M * nh];
            t.par_chunks_mut(M).enumerate().for_each(|(kx, col)| {
                for y in 0..M {
                    col[y] = half[y * nh + kx];
                }
                c2c.process(col);
            });
            t
        });
    }

    #[divan::bench(sample_count = 3)]
    fn baseline_serial_complex_fft(b: Bencher) {
        let field = field();
        let f = FftPlanner::<f64>::new().plan_fft_forward(M);
        b.counter(ItemsCount::new(M * M)).bench_local(|| {
            let mut data: Vec<Complex<f64>> = field.iter().map(|&x| Complex::new(x, 0.0)).collect();
            for row in data.chunks_exact_mut(M) {
                f.process(row);
            }
            let mut col = vec![Complex::new(0.0, 0.0); M];
            for x in 0..M {
                for y in 0..M {
                    col[y] = data[y * M + x];
                }
                f.process(&mut col);
                for y in 0..M {
                    data[y * M + x] = col[y];
                }
            }
            data
        });
    }
}

/// BISM at 80 x 80 nodes (25 920 stress unknowns): one fixed-Lambda frame by the sparse
/// Cholesky whose symbolic analysis is reused, against a general sparse LU of the same system;
/// the one-off assembly + analysis per grid; MAP (10 solves).
mod bism {
    use super::*;
    use episcale::experiment::bism::{Bism, LambdaChoice};
    use ndarray::Array2;

    const N: usize = 80;

    fn traction() -> (Array2<f64>, Array2<f64>) {
        let mut r = rng(3);
        let tx = Array2::from_shape_simple_fn((N, N), || r.random::<f64>() - 0.5);
        let ty = Array2::from_shape_simple_fn((N, N), || r.random::<f64>() - 0.5);
        (tx, ty)
    }

    #[divan::bench(sample_count = 10)]
    fn cholesky_fixed_lambda(b: Bencher) {
        let (tx, ty) = traction();
        let s = Bism::new(N, N, 1.0, true).unwrap();
        b.bench_local(|| s.infer(tx.view(), ty.view(), LambdaChoice::Fixed(1e-5)).unwrap());
    }

    #[divan::bench(sample_count = 5)]
    fn baseline_sparse_lu(b: Bencher) {
        let (tx, ty) = traction();
        let s = Bism::new(N, N, 1.0, true).unwrap();
        b.bench_local(|| s.solve_lu(1e-5, tx.view(), ty.view()).unwrap());
    }

    #[divan::bench(sample_count = 5)]
    fn setup_per_grid(b: Bencher) {
        b.bench_local(|| Bism::new(N, N, 1.0, true).unwrap());
    }

    #[divan::bench(sample_count = 3)]
    fn map_lambda(b: Bencher) {
        let (tx, ty) = traction();
        let s = Bism::new(N, N, 1.0, true).unwrap();
        b.bench_local(|| s.infer(tx.view(), ty.view(), LambdaChoice::Map).unwrap());
    }
}

/// PIV of a synthetic 512^2 pair (shift + vortex): the full 64 -> 32 multi-pass with window
/// deformation against a single 32 px pass, on 1 and 2 threads; the counter is pairs.
mod piv {
    use super::*;
    use episcale::experiment::piv::{piv, shift_plus_vortex, synthetic_pair, PivOptions};

    fn pair() -> &'static (episcale::experiment::image::Image, episcale::experiment::image::Image) {
        static P: OnceLock<(episcale::experiment::image::Image, episcale::experiment::image::Image)> = OnceLock::new();
        P.get_or_init(|| synthetic_pair(512, 512, 0.05, 3.0, 2.0, 11, &shift_plus_vortex(256.0, 256.0, 85.0)))
    }

    #[divan::bench(args = [1, 2], sample_count = 10)]
    fn multi_pass_deformed(b: Bencher, threads: usize) {
        let (a, b2) = pair();
        let pool = pool(threads);
        b.counter(ItemsCount::new(1usize)).bench_local(|| pool.install(|| piv(a, b2, &PivOptions::default()).unwrap()));
    }

    #[divan::bench(args = [1, 2], sample_count = 10)]
    fn baseline_single_pass(b: Bencher, threads: usize) {
        let (a, b2) = pair();
        let pool = pool(threads);
        let opt = PivOptions { passes: vec![32], ..Default::default() };
        b.counter(ItemsCount::new(1usize)).bench_local(|| pool.install(|| piv(a, b2, &opt).unwrap()));
    }
}

/// FTTC of a 256^2 displacement field (two forward and two inverse 2-D FFTs and the Green's
/// tensor per mode) against the forward model alone (the same FFTs, a cheaper per-mode map).
mod fttc {
    use super::*;
    use episcale::experiment::fttc::{displacement, traction, Substrate};
    use ndarray::Array2;

    const N: usize = 256;

    fn field() -> (Array2<f64>, Array2<f64>, Substrate) {
        let mut r = rng(4);
        let ux = Array2::from_shape_simple_fn((N, N), || (r.random::<f64>() - 0.5) * 1e-7);
        let uy = Array2::from_shape_simple_fn((N, N), || (r.random::<f64>() - 0.5) * 1e-7);
        (ux, uy, Substrate::new(1e-6, 1.5e4, 0.5).unwrap())
    }

    #[divan::bench(sample_count = 20)]
    fn traction_regularised(b: Bencher) {
        let (ux, uy, s) = field();
        b.counter(ItemsCount::new(N * N)).bench_local(|| traction(ux.view(), uy.view(), &s, 1e-18).unwrap());
    }

    #[divan::bench(sample_count = 20)]
    fn baseline_forward_model(b: Bencher) {
        let (ux, uy, s) = field();
        b.counter(ItemsCount::new(N * N)).bench_local(|| displacement(ux.view(), uy.view(), &s).unwrap());
    }
}

/// A no-op build of a synthetic 1000-stage DAG (every stage cached) against reading and
/// parsing its 1000 manifests alone (the least any cache check must do).
mod pipeline {
    use super::*;
    use episcale::pipeline::synthetic::Synthetic;
    use episcale::pipeline::{BuildOptions, Engine, Graph, Registry, Store, Ui};
    use serde_json::json;

    struct Built {
        _dir: tempfile::TempDir,
        store: Store,
        graph: Graph,
        registry: Registry,
        roots: Vec<usize>,
    }

    fn built() -> &'static Built {
        static B: OnceLock<Built> = OnceLock::new();
        B.get_or_init(|| {
            let dir = tempfile::tempdir().unwrap();
            let store = Store::new(dir.path());
            let mut registry = Registry::new();
            registry.add(Box::new(Synthetic));
            let mut graph = Graph::new();
            let mut prev: Vec<usize> = Vec::new();
            for layer in 0..10 {
                let mut cur = Vec::new();
                for i in 0..100 {
                    let inputs = if prev.is_empty() {
                        vec![]
                    } else {
                        vec![("a".to_string(), prev[i]), ("b".to_string(), prev[(i + 37) % 100])]
                    };
                    let params = json!({"value": layer * 1000 + i});
                    cur.push(graph.add(format!("s{layer}/{i}"), "synthetic", params, inputs).unwrap());
                }
                prev = cur;
            }
            let e = Engine { graph: &graph, registry: &registry, store: &store };
            let first = e.build(&prev, &options(), &Ui::new(true)).unwrap();
            assert_eq!(first.ran.len(), 1000);
            Built { _dir: dir, store, graph, registry, roots: prev }
        })
    }

    fn options() -> BuildOptions {
        BuildOptions { jobs: 2, ..BuildOptions::default() }
    }

    #[divan::bench(sample_count = 21)]
    fn noop_build_1000_stages(b: Bencher) {
        let d = built();
        let e = Engine { graph: &d.graph, registry: &d.registry, store: &d.store };
        let ui = Ui::new(true);
        b.counter(ItemsCount::new(1000usize)).bench_local(|| {
            let r = e.build(&d.roots, &options(), &ui).unwrap();
            assert!(r.ran.is_empty());
        });
    }

    #[divan::bench(sample_count = 21)]
    fn baseline_parse_1000_manifests(b: Bencher) {
        let d = built();
        let keys = d.store.entry_keys();
        b.counter(ItemsCount::new(keys.len())).bench_local(|| {
            for k in &keys {
                let bytes = std::fs::read(d.store.entry_dir(k).join("manifest.json")).unwrap();
                let v: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
                assert!(v.get("key").is_some());
            }
        });
    }
}
