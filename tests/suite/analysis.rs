//! Analyses against cases with known answers, and their symmetries.

use episcale::analysis::rdf::{segregation_length, Rdf};
use episcale::analysis::sq::{peaks, structure_factor};
use episcale::analysis::wincorr::{crossover, wincorr, Frame};
use rand::{RngExt, SeedableRng};

/// A row-major L x L field as the 2-D view the analyses take.
fn square(f: &[f64], l: usize) -> ndarray::ArrayView2<'_, f64> {
    ndarray::ArrayView2::from_shape((l, l), f).unwrap()
}

fn rng(seed: u64) -> rand_pcg::Pcg64 {
    rand_pcg::Pcg64::seed_from_u64(seed)
}

#[test]
fn uniform_random_points_give_g_of_one() {
    let l = 100.0;
    let mut r = rng(1);
    let mut g = Rdf::new(l, 10.0, 0.5);
    for _ in 0..4 {
        let pts: Vec<(f64, f64)> = (0..5000).map(|_| (r.random::<f64>() * l, r.random::<f64>() * l)).collect();
        let lab: Vec<i8> = (0..5000).map(|i| [1, -1, 0, 0][i % 4]).collect();
        g.add_frame(&pts, &lab);
    }
    // Each bin holds >= 2e4 ordered pairs (>= 1e3 for the labelled quarter), so Poisson noise
    // is < 1 % (< 4 %); tolerances 3 % and 12 % are about 3 sigma.
    for (i, v) in g.g_all().iter().enumerate() {
        assert!((v - 1.0).abs() < 0.03, "g_all bin {i} = {v}");
    }
    for v in g.g_hl().iter().chain(&g.g_hh()).skip(2) {
        assert!((v - 1.0).abs() < 0.12, "labelled g = {v}");
    }
}

#[test]
fn a_perturbed_lattice_peaks_at_its_spacing() {
    let (l, a) = (100.0, 5.0);
    let mut r = rng(2);
    let mut pts = Vec::new();
    for i in 0..20 {
        for j in 0..20 {
            pts.push((
                (i as f64 * a + 0.3 * (r.random::<f64>() - 0.5)).rem_euclid(l),
                (j as f64 * a + 0.3 * (r.random::<f64>() - 0.5)).rem_euclid(l),
            ));
        }
    }
    let mut g = Rdf::new(l, 12.0, 0.25);
    g.add_frame(&pts, &vec![0; pts.len()]);
    let ga = g.g_all();
    // the first peak: the first local maximum above 1
    let imax = (1..ga.len() - 1).find(|&i| ga[i] > 1.0 && ga[i] >= ga[i - 1] && ga[i] >= ga[i + 1]).unwrap();
    let rc = g.r_center()[imax];
    assert!((rc - a).abs() <= 0.25, "first peak at {rc}, lattice spacing {a}");
    // nothing closer than the spacing minus the jitter
    assert!(ga.iter().zip(g.r_center()).filter(|(_, r)| *r < 4.5).all(|(v, _)| *v == 0.0));
}

/// Normalised cross-correlation of two stripe indicators along x: high in [0, w), low in
/// [p/2, p/2 + w), period p; c(dx) = p / w^2 x overlap of [0, w) with [p/2 - dx, p/2 - dx + w).
fn stripe_c(dx: f64, p: f64, w: f64) -> f64 {
    let mut s = 0.0;
    for k in -3..=3 {
        let lo = p / 2.0 - dx + k as f64 * p;
        s += (w.min(lo + w) - 0f64.max(lo)).max(0.0);
    }
    s * p / (w * w)
}

/// g_cross(r) of the stripes: the angular average of c(r cos theta).
fn stripe_g(r: f64, p: f64, w: f64) -> f64 {
    let n = 4000;
    (0..n).map(|i| stripe_c(r * ((i as f64 + 0.5) * std::f64::consts::PI / n as f64).cos(), p, w)).sum::<f64>()
        / n as f64
}

#[test]
fn stripes_give_a_depleted_cross_g_that_crosses_one_where_the_geometry_says() {
    let (l, p, w) = (120.0, 24.0, 8.0);
    let gap = p / 2.0 - w; // 4: distance between facing edges of neighbouring stripes
    let mut r = rng(3);
    let (mut pts, mut lab) = (Vec::new(), Vec::new());
    for _ in 0..40000 {
        let stripe = r.random_range(0..(l / p) as usize) as f64 * p;
        let high = r.random::<bool>();
        let x = stripe + if high { 0.0 } else { p / 2.0 } + r.random::<f64>() * w;
        pts.push((x.rem_euclid(l), r.random::<f64>() * l));
        lab.push(if high { 1 } else { -1 });
    }
    let dr = 0.25;
    let mut g = Rdf::new(l, 20.0, dr);
    g.add_frame(&pts, &lab);
    let (rc, ghl) = (g.r_center(), g.g_hl());
    for (r_, v) in rc.iter().zip(&ghl) {
        if r_ + dr / 2.0 <= gap {
            assert_eq!(*v, 0.0, "cross g must vanish below the gap ({gap}); r = {r_}");
        }
    }
    // the derived first upward crossing of 1
    let mut expected = None;
    let mut prev = stripe_g(0.0, p, w);
    for i in 1..4000 {
        let x = i as f64 * 0.005;
        let v = stripe_g(x, p, w);
        if prev <= 1.0 && v > 1.0 {
            expected = Some(x);
            break;
        }
        prev = v;
    }
    let expected = expected.unwrap();
    let (_, measured) = segregation_length(&rc, &ghl, dr, gap).expect("an upward crossing");
    // one bin of resolution plus sampling noise (~1e5 pairs per bin)
    assert!((measured - expected).abs() < dr, "crossing at {measured}, geometry predicts {expected}");
}

#[test]
fn cosine_fields_peak_at_their_wavelength_and_parseval_holds() {
    let (l, a) = (128usize, 16.0);
    let tau = 2.0 * std::f64::consts::PI;
    let f1: Vec<f64> = (0..l * l).map(|i| (tau * (i % l) as f64 / a).cos()).collect();
    let s1 = structure_factor(square(&f1, l));
    let (low, _, _) = peaks(&s1, 1.0, 2);
    assert_eq!(low.unwrap().wavelength, a);
    // cos(2 pi x/a) cos(2 pi y/a): modes (+-8, +-8), |k| = 8 sqrt 2, wavelength a / sqrt 2
    let f2: Vec<f64> =
        (0..l * l).map(|i| (tau * (i % l) as f64 / a).cos() * (tau * (i / l) as f64 / a).cos()).collect();
    let s2 = structure_factor(square(&f2, l));
    let p = peaks(&s2, 1.0, 2).0.unwrap();
    assert_eq!(p.n, (l as f64 * 2f64.sqrt() / a).round() as usize);
    // the bin n = round(|k|) holds the exact wavelength a / sqrt 2 within its half-width
    let exact = a / 2f64.sqrt();
    assert!((l as f64 / (p.n as f64 + 0.5)..=l as f64 / (p.n as f64 - 0.5)).contains(&exact));
    // Parseval on a random field, to round-off
    let mut r = rng(4);
    let f3: Vec<f64> = (0..l * l).map(|_| r.random::<f64>()).collect();
    let s3 = structure_factor(square(&f3, l));
    assert!((s3.parseval_sum - s3.variance).abs() < 1e-10 * s3.variance);
    let modes: u64 = s3.n_modes.iter().sum();
    assert!(modes < (l * l) as u64 && modes > (l * l) as u64 / 2, "modes counted {modes}");
}

#[test]
fn an_unresolved_low_q_peak_is_reported_as_such() {
    // a field whose power grows towards the smallest q: the maximum sits in bin 1
    let l = 64usize;
    let tau = 2.0 * std::f64::consts::PI;
    let f: Vec<f64> = (0..l * l)
        .map(|i| (tau * (i % l) as f64 / l as f64).cos() + 0.2 * (tau * (i / l) as f64 / 8.0).cos())
        .collect();
    let s = structure_factor(square(&f, l));
    let (low, high, low_bin) = peaks(&s, 16.0, 2);
    assert!(low.is_none(), "a maximum in bin {low_bin} must be reported unresolved");
    assert_eq!(low_bin, 1);
    assert_eq!(high.unwrap().n, 8);
}

#[test]
fn hand_checked_windows_with_ties_and_edges() {
    // box 4, d = 2: four windows. A centre on an edge (x = 2 or y = 2) goes to the upper
    // window. Counts per window [W00, W10, W01, W11] = [2, 1, 2, 3], mean speeds [2, 4, 2, 3].
    // Percentile ranks with ties: counts -> [0.5, 0.125, 0.5, 0.875], speeds -> [0.25, 0.875,
    // 0.25, 0.625]; their Pearson r is -0.09375 / 0.28125 = -1/3.
    let x = [0.0, 1.9, 2.0, 0.5, 1.0, 2.0, 3.0, 3.5];
    let y = [0.0, 0.5, 0.0, 3.9, 2.0, 2.0, 3.0, 2.5];
    let s = [1.0, 3.0, 4.0, 2.0, 2.0, 5.0, 1.0, 3.0];
    let f = [Frame { x: &x, y: &y, speed: &s }];
    let w = wincorr(&f, 4.0, 4.0, 2.0);
    assert_eq!(w.n_windows, 4);
    assert!((w.r + 1.0 / 3.0).abs() < 1e-12, "r = {}", w.r);
    // one window: undefined, not a number
    assert!(wincorr(&f, 4.0, 4.0, 4.0).r.is_nan());
    assert_eq!(crossover(&[1.0, 2.0, 4.0], &[0.3, 0.1, -0.3]), Some(2.5));
}

#[test]
fn g_is_invariant_under_permutation_relabelling_and_rotation() {
    let l = 64.0;
    let mut r = rng(5);
    // coordinates on a 1/8 grid, so that L - x is exact and rotated distances are bitwise equal
    let pts: Vec<(f64, f64)> =
        (0..3000).map(|_| ((r.random_range(0..512) as f64) / 8.0, (r.random_range(0..512) as f64) / 8.0)).collect();
    let lab: Vec<i8> = (0..3000).map(|_| [1i8, -1, 0][r.random_range(0..3)]).collect();
    let run = |p: &[(f64, f64)], lb: &[i8]| {
        let mut g = Rdf::new(l, 20.0, 0.5);
        g.add_frame(p, lb);
        g
    };
    let base = run(&pts, &lab);
    let mut idx: Vec<usize> = (0..pts.len()).collect();
    idx.reverse();
    idx.swap(3, 1000);
    let perm = run(&idx.iter().map(|&i| pts[i]).collect::<Vec<_>>(), &idx.iter().map(|&i| lab[i]).collect::<Vec<_>>());
    assert_eq!(base, perm);
    let swapped = run(&pts, &lab.iter().map(|x| -x).collect::<Vec<_>>());
    assert_eq!(base.count_hl, swapped.count_hl);
    assert_eq!(base.count_hh, swapped.count_ll);
    let rot: Vec<(f64, f64)> = pts.iter().map(|&(x, y)| (y, (l - x).rem_euclid(l))).collect();
    let rotated = run(&rot, &lab);
    assert_eq!(base.count_all, rotated.count_all);
    assert_eq!(base.count_hl, rotated.count_hl);
    // S(q) of a rotated field
    let n = 32usize;
    let f: Vec<f64> = (0..n * n).map(|_| r.random::<f64>()).collect();
    let fr: Vec<f64> = (0..n * n)
        .map(|i| {
            let (x, y) = (i % n, i / n);
            f[x * n + (n - 1 - y)]
        })
        .collect();
    let (a, b) = (structure_factor(square(&f, n)), structure_factor(square(&fr, n)));
    for (u, v) in a.s.iter().zip(&b.s).skip(1) {
        assert!((u - v).abs() < 1e-10 * u.abs().max(1e-12), "{u} vs {v}");
    }
}

/// The panel statistics on synthetic replicates with a known answer, through the estimator
/// the panels and verdicts use (each run's own value, a 95 % interval over the runs shown
/// stationary; the ci runs are too short to cross or to show a low-q peak, so this is where
/// those estimators meet a value): r(d) = 0.06 - 0.015 d crosses at 4 D; g_cross rises
/// through 1 at 2.5 D; S(q) peaks at the mode of wavelength 7 D.
#[test]
fn panel_key_numbers_of_synthetic_replicates() {
    use episcale::claims::{estimate_of, PanelView};
    use episcale::config::{LengthUnit, Statistic};
    use episcale::stages::panel::{ReplicateSet, RunInfo};
    let run = |i: usize| RunInfo {
        role: format!("stationary/seed{}", i + 1),
        t_start: 0.0,
        frames_used: 100,
        frames: 100,
        t_end: 100.0,
        stationary: true,
        reasons: vec![],
        means: Default::default(),
        failed: Default::default(),
    };
    let d = vec![0.5, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0];
    let noise = [0.002, -0.001, 0.0015];
    let r: Vec<Vec<Option<f64>>> = noise
        .iter()
        .map(|e| d.iter().enumerate().map(|(i, x)| Some(0.06 - 0.015 * x + e * (i as f64 - 3.5))).collect())
        .collect();
    let crossover: Vec<Option<f64>> = r
        .iter()
        .map(|c| episcale::analysis::wincorr::crossover(&d, &c.iter().map(|v| v.unwrap()).collect::<Vec<_>>()))
        .collect();
    let wc = ReplicateSet {
        start: "lattice".into(),
        runs: (0..3).map(run).collect(),
        d: d.clone(),
        trusted: vec![true; 8],
        r_halves: r.iter().map(|c| [c.clone(), c.clone()]).collect(),
        r,
        crossover,
        ..Default::default()
    };
    let rg: Vec<f64> = (0..100).map(|i| (i as f64 + 0.5) * 0.1).collect();
    let g_hl: Vec<Vec<f64>> = [0.0, 0.05, -0.05]
        .iter()
        .map(|shift| rg.iter().map(|x| 1.0 + 0.4 * ((x - 2.5 - shift) * 2.0).tanh()).collect())
        .collect();
    let gr = ReplicateSet {
        start: "lattice".into(),
        runs: (0..3).map(run).collect(),
        segregation: g_hl
            .iter()
            .map(|g| episcale::analysis::rdf::segregation_length(&rg, g, 0.1, 1.0).map(|s| s.1))
            .collect(),
        segregation_halves: vec![[None, None]; 3],
        r_max: rg.last().copied(),
        gr_r: rg.clone(),
        g_all: vec![vec![1.0; 100]; 3],
        g_hl,
        spacing_area: vec![None; 3],
        r_excl: Some(1.0),
        ..Default::default()
    };
    let view = |p: &str| match p {
        "wc" => Some(PanelView::of_sets(vec![wc.clone()])),
        "gr" => Some(PanelView::of_sets(vec![gr.clone()])),
        _ => None,
    };
    let cross = estimate_of(&Statistic::Crossover { panel: "wc".into() }, &view).unwrap();
    let seg = estimate_of(&Statistic::Segregation { panel: "gr".into(), unit: LengthUnit::default() }, &view).unwrap();
    let (cm, ch) = (cross.estimate.mean.unwrap(), cross.estimate.half_width.unwrap());
    let (sm, sh) = (seg.estimate.mean.unwrap(), seg.estimate.half_width.unwrap());
    assert_eq!((cross.estimate.n, seg.estimate.n), (3, 3));
    assert!((cm - 4.0).abs() < 0.1 && ch > 0.0 && cm - ch < 4.0 && 4.0 < cm + ch, "crossover {cm} +- {ch}");
    assert!((sm - 2.5).abs() < 0.06 && sh > 0.0 && sm - sh < 2.5 && 2.5 < sm + sh, "segregation {sm} +- {sh}");
    // S(n) of an L = 896 box (56 D): a low-q maximum at n = 8 (wavelength 112 px = 7 D)
    let l = 896;
    let s: Vec<f64> = (0..200)
        .map(|n| if n == 0 { f64::NAN } else { (-((n as f64 - 8.0) / 3.0).powi(2)).exp() + 0.01 * n as f64 })
        .collect();
    let rad = episcale::analysis::sq::RadialS { l, s, n_modes: vec![8; 200], parseval_sum: 0.0, variance: 0.0 };
    let (low, _, bin) = episcale::analysis::sq::peaks(&rad, 2.0 * 16.0, 2);
    assert_eq!(bin, 8);
    let wavelength = low.unwrap().wavelength / 16.0;
    insta::assert_snapshot!(
        "synthetic_panel_key_numbers",
        format!(
            "crossover {cm:.4} +- {ch:.4} (95 % CI, n = 3; per run {:?})\nsegregation {sm:.4} +- {sh:.4} (95 % CI, n = 3)\nS(q) low-q wavelength {wavelength:.3} D (bin {bin})",
            cross.per_run.iter().map(|v| v.map(|x| format!("{x:.3}"))).collect::<Vec<_>>(),
        )
    );
}
