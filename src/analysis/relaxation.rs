//! The lifetime of the box-scale density modes: how long a start's long-wave density
//! fluctuation takes to relax, and how that time grows with the box.
//!
//! A run's density mode of wavevector q = 2 pi n / L (n integer) has the power
//! S(q, t) = |sum_j exp(i q . r_j)|^2 / N (1 for independent points, about 0 for a lattice).
//! A shell is the set of n with one |n|^2; its S is the mean over the shell's wavevectors
//! (q and -q carry the same power, so each shell holds two independent modes here: n = (a, b)
//! and (-b, a)). From a random start the shell's power starts near 1 and falls to its steady
//! value; the declared reading of a run is the fit
//!
//! ```text
//!     S(t) = S_inf + A exp(-t / tau),   t >= 0 (the active frames)
//! ```
//!
//! by least squares (the linear pair S_inf, A solved at each tau of a log grid, the best tau
//! refined by golden section on ln tau). A run's tau counts when A > 0, the minimum is inside
//! the grid, and the run saw the excess halve (tau ln 2 <= t_end); otherwise the run is
//! censored and reported so.
//!
//! Across boxes, the exponent z of tau ~ L^z is the least-squares slope through the boxes'
//! mean ln tau (unweighted: the weights are the design's, not estimated), its variance from
//! each box's own spread of ln tau over runs (s_L^2 / n_L: a box whose runs see fewer
//! lifetimes scatters more, so one pooled residual variance would be wrong), and its 95 %
//! interval on Welch-Satterthwaite degrees of freedom. Every box needs two counted runs. The
//! null is diffusive relaxation, z = 2. The unit tests run the whole rule on synthetic
//! Ornstein-Uhlenbeck modes with the declared design (its level, and its power against z = 1).

use super::verdict::t_quantile;
use serde::Serialize;

/// The wavevectors (in units of 2 pi / L) of shell `|n|^2 = k2` that are independent modes of
/// real points: one of each pair n, -n.
pub fn shell_vectors(k2: i64) -> Vec<(i64, i64)> {
    let m = (k2 as f64).sqrt().ceil() as i64;
    let mut v = Vec::new();
    for a in -m..=m {
        for b in -m..=m {
            // one of n and -n: a > 0, or a = 0 and b > 0
            if a * a + b * b == k2 && (a > 0 || (a == 0 && b > 0)) {
                v.push((a, b));
            }
        }
    }
    v
}

/// The power of the density modes of shell `k2` in an `l` box, averaged over the shell's
/// independent wavevectors (1 for uncorrelated points).
pub fn shell_power(xs: &[f64], ys: &[f64], l: f64, k2: i64) -> f64 {
    let vecs = shell_vectors(k2);
    if xs.is_empty() || vecs.is_empty() {
        return f64::NAN;
    }
    let k = 2.0 * std::f64::consts::PI / l;
    let mut total = 0.0;
    for &(a, b) in &vecs {
        let pts = xs.iter().copied().zip(ys.iter().copied());
        let (c, s) = crate::model::init::mode_amplitude(pts, k * a as f64, k * b as f64);
        total += (c * c + s * s) / xs.len() as f64;
    }
    total / vecs.len() as f64
}

/// One run's fitted decay.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Decay {
    pub tau: f64,
    pub amplitude: f64,
    pub s_inf: f64,
    /// Whether the tau counts (A > 0, inside the grid, the excess halved within the run).
    pub counted: bool,
}

/// Least squares of s = c + a x, with c >= 0 when `nonneg` (then c = 0 where the free fit
/// puts it below): (c, a, rss).
fn linear_floor(x: &[f64], s: &[f64], nonneg: bool) -> (f64, f64, f64) {
    let (c, a, rss) = linear(x, s);
    if !nonneg || c >= 0.0 {
        return (c, a, rss);
    }
    let sxx: f64 = x.iter().map(|v| v * v).sum();
    let a = if sxx > 0.0 { x.iter().zip(s).map(|(v, w)| v * w).sum::<f64>() / sxx } else { 0.0 };
    (0.0, a, x.iter().zip(s).map(|(v, w)| (w - a * v).powi(2)).sum())
}

/// Least squares of s = c + a x: (c, a, rss).
fn linear(x: &[f64], s: &[f64]) -> (f64, f64, f64) {
    let n = x.len() as f64;
    let (mx, ms) = (x.iter().sum::<f64>() / n, s.iter().sum::<f64>() / n);
    let (mut sxx, mut sxs) = (0.0, 0.0);
    for (a, b) in x.iter().zip(s) {
        sxx += (a - mx) * (a - mx);
        sxs += (a - mx) * (b - ms);
    }
    let a = if sxx > 0.0 { sxs / sxx } else { 0.0 };
    let c = ms - a * mx;
    let rss = x.iter().zip(s).map(|(xx, ss)| (ss - c - a * xx).powi(2)).sum();
    (c, a, rss)
}

/// Fit S(t) = S_inf + A exp(-t/tau) over the frames t >= 0 (the declared reading: S_inf
/// free). None with under 4 frames.
pub fn fit_decay(t: &[f64], s: &[f64]) -> Option<Decay> {
    fit_decay_with(t, s, false)
}

/// The same fit with S_inf >= 0 (a power cannot relax below zero): the alternative reading
/// for runs that end before their excess has relaxed, where a free S_inf can go negative.
pub fn fit_decay_nonneg(t: &[f64], s: &[f64]) -> Option<Decay> {
    fit_decay_with(t, s, true)
}

fn fit_decay_with(t: &[f64], s: &[f64], nonneg: bool) -> Option<Decay> {
    let pts: Vec<(f64, f64)> =
        t.iter().zip(s).filter(|(a, b)| **a >= 0.0 && b.is_finite()).map(|(a, b)| (*a, *b)).collect();
    if pts.len() < 4 {
        return None;
    }
    let (tt, ss): (Vec<f64>, Vec<f64>) = pts.into_iter().unzip();
    let span = tt[tt.len() - 1] - tt[0];
    let step = (tt[1] - tt[0]).max(1e-12);
    let (lo, hi) = ((step / 2.0).ln(), (span * 20.0).ln());
    let eval = |ln_tau: f64| {
        let tau = ln_tau.exp();
        let x: Vec<f64> = tt.iter().map(|ti| (-(ti - tt[0]) / tau).exp()).collect();
        linear_floor(&x, &ss, nonneg)
    };
    let grid = 160;
    let at = |i: usize| lo + (hi - lo) * i as f64 / grid as f64;
    let rss: Vec<f64> = (0..=grid).map(|i| eval(at(i)).2).collect();
    let best = (0..=grid).min_by(|a, b| rss[*a].total_cmp(&rss[*b])).expect("a grid");
    let inside = best > 0 && best < grid;
    // golden section between the best point's neighbours
    let (mut a, mut b) = (at(best.saturating_sub(1)), at((best + 1).min(grid)));
    let g = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..40 {
        let (c, d) = (b - g * (b - a), a + g * (b - a));
        if eval(c).2 < eval(d).2 {
            b = d;
        } else {
            a = c;
        }
    }
    let ln_tau = 0.5 * (a + b);
    let (s_inf, amp, _) = eval(ln_tau);
    let tau = ln_tau.exp();
    let counted = inside && amp > 0.0 && tau * std::f64::consts::LN_2 <= span;
    Some(Decay { tau, amplitude: amp, s_inf, counted })
}

/// A power law tau = c x^z fitted over groups of runs (a box, or a box and shell).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PowerLaw {
    pub exponent: f64,
    /// 95 % interval of the exponent (Welch-Satterthwaite degrees of freedom).
    pub interval: [f64; 2],
    pub dof: f64,
    pub prefactor: f64,
    /// Runs and groups in the fit.
    pub runs: usize,
    pub groups: usize,
}

/// The power law over groups (x, taus of the group's runs): the slope of the groups' mean
/// ln tau on ln x by unweighted least squares, with the variance sum_g c_g^2 s_g^2 / n_g and
/// its Satterthwaite degrees of freedom. None with a group of under 2 taus, under 2 groups or
/// a single x.
pub fn power_law(groups: &[(f64, Vec<f64>)], level: f64) -> Option<PowerLaw> {
    if groups.len() < 2 || groups.iter().any(|(x, t)| !(*x > 0.0) || t.len() < 2 || t.iter().any(|v| !(*v > 0.0))) {
        return None;
    }
    let g: Vec<(f64, f64, f64, f64)> = groups
        .iter()
        .map(|(x, t)| {
            let l: Vec<f64> = t.iter().map(|v| v.ln()).collect();
            let n = l.len() as f64;
            let m = l.iter().sum::<f64>() / n;
            let var = l.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1.0);
            (x.ln(), m, var / n, n)
        })
        .collect();
    let k = g.len() as f64;
    let mx = g.iter().map(|x| x.0).sum::<f64>() / k;
    let my = g.iter().map(|x| x.1).sum::<f64>() / k;
    let sxx: f64 = g.iter().map(|x| (x.0 - mx).powi(2)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let c: Vec<f64> = g.iter().map(|x| (x.0 - mx) / sxx).collect();
    let z: f64 = c.iter().zip(&g).map(|(c, x)| c * x.1).sum();
    let var: f64 = c.iter().zip(&g).map(|(c, x)| c * c * x.2).sum();
    let den: f64 = c.iter().zip(&g).map(|(c, x)| (c * c * x.2).powi(2) / (x.3 - 1.0)).sum();
    let dof = if den > 0.0 { var * var / den } else { f64::INFINITY };
    let h = t_quantile(1.0 - level / 2.0, dof.min(1e6)) * var.sqrt();
    Some(PowerLaw {
        exponent: z,
        interval: [z - h, z + h],
        dof,
        prefactor: (my - z * mx).exp(),
        runs: g.iter().map(|x| x.3 as usize).sum(),
        groups: g.len(),
    })
}

/// Geometric mean of some taus with the 95 % Student-t interval of their ln (None under 2).
pub fn geometric_mean(taus: &[f64], level: f64) -> Option<(f64, [f64; 2])> {
    let l: Vec<f64> = taus.iter().filter(|t| **t > 0.0).map(|t| t.ln()).collect();
    if l.len() < 2 {
        return None;
    }
    let n = l.len() as f64;
    let m = l.iter().sum::<f64>() / n;
    let sd = (l.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    let h = t_quantile(1.0 - level / 2.0, n - 1.0) * sd / n.sqrt();
    Some((m.exp(), [(m - h).exp(), (m + h).exp()]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn shells_hold_one_of_each_pair() {
        assert_eq!(shell_vectors(1), vec![(0, 1), (1, 0)]);
        assert_eq!(shell_vectors(2), vec![(1, -1), (1, 1)]);
        assert_eq!(shell_vectors(4), vec![(0, 2), (2, 0)]);
        assert_eq!(shell_vectors(5).len(), 4);
        assert!(shell_vectors(3).is_empty());
    }

    #[test]
    fn a_lattice_has_no_long_wave_power_and_random_points_have_one() {
        let (l, m) = (100.0, 20);
        let (mut xs, mut ys) = (Vec::new(), Vec::new());
        for i in 0..m {
            for j in 0..m {
                xs.push((i as f64 + 0.5) * l / m as f64);
                ys.push((j as f64 + 0.5) * l / m as f64);
            }
        }
        assert!(shell_power(&xs, &ys, l, 1) < 1e-20);
        let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
        let mut mean = 0.0;
        for _ in 0..400 {
            let xs: Vec<f64> = (0..300).map(|_| rng.random::<f64>() * l).collect();
            let ys: Vec<f64> = (0..300).map(|_| rng.random::<f64>() * l).collect();
            mean += shell_power(&xs, &ys, l, 1) / 400.0;
        }
        // each draw's power is a mean of two exponential variables of mean 1: sd 1/sqrt(800)
        assert!((mean - 1.0).abs() < 4.0 / 800f64.sqrt(), "{mean}");
    }

    #[test]
    fn the_fit_finds_a_noiseless_decay_and_censors_a_slow_one() {
        let t: Vec<f64> = (0..801).map(|i| i as f64 * 5.0).collect();
        let s: Vec<f64> = t.iter().map(|t| 0.02 + 0.9 * (-t / 700.0).exp()).collect();
        let d = fit_decay(&t, &s).unwrap();
        // noiseless data: what is left is the golden section's bracket (40 steps of 0.618 from
        // a grid cell of 0.1 in ln tau: about 1e-9) and rounding; 1e-4 only guards that margin
        assert!((d.tau / 700.0 - 1.0).abs() < 1e-4 && (d.s_inf - 0.02).abs() < 1e-5 && d.counted, "{d:?}");
        // a floor below zero: the free fit finds it, the floored one puts S_inf at 0
        let s: Vec<f64> = t.iter().map(|t| -0.1 + 0.9 * (-t / 700.0).exp()).collect();
        assert!((fit_decay(&t, &s).unwrap().s_inf + 0.1).abs() < 1e-5);
        let d = fit_decay_nonneg(&t, &s).unwrap();
        assert!(d.s_inf == 0.0 && d.tau < 700.0, "{d:?}");
        // a decay of 20 000 in a run of 4000: the excess never halves
        let s: Vec<f64> = t.iter().map(|t| 0.02 + 0.9 * (-t / 20000.0).exp()).collect();
        assert!(!fit_decay(&t, &s).unwrap().counted);
    }

    /// A random start's shell: two complex Ornstein-Uhlenbeck modes, each of power 1 at t = 0
    /// and `s_inf` at steady state, whose mean power relaxes with time constant `tau`.
    fn ou_run(rng: &mut rand_pcg::Pcg64, tau: f64, s_inf: f64, frames: usize, dt: f64) -> Vec<f64> {
        let decay = (-dt / (2.0 * tau)).exp();
        let kick = (s_inf * (1.0 - decay * decay) / 2.0).sqrt();
        let mut normal = || crate::analysis::normal(rng);
        let mut modes: Vec<(f64, f64)> = (0..2).map(|_| (normal() / 2f64.sqrt(), normal() / 2f64.sqrt())).collect();
        (0..frames)
            .map(|_| {
                let p = modes.iter().map(|(a, b)| a * a + b * b).sum::<f64>() / 2.0;
                for m in modes.iter_mut() {
                    *m = (m.0 * decay + kick * normal(), m.1 * decay + kick * normal());
                }
                p
            })
            .collect()
    }

    /// The rule on synthetic runs: boxes 200, 400, 800 with 4, 4 and 4 runs of 4000 tau,
    /// tau = 700 (L / 400)^z; how often the interval excludes the true exponent.
    fn excluded(z_true: f64, z_tested: f64, trials: usize, seed: u64) -> (f64, f64) {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
        let t: Vec<f64> = (0..801).map(|i| i as f64 * 5.0).collect();
        let (mut out, mut zs) = (0usize, Vec::new());
        for _ in 0..trials {
            let mut groups = Vec::new();
            for (l, runs) in [(200.0, 4), (400.0, 4), (800.0, 4)] {
                let tau = 700.0 * (l / 400.0f64).powf(z_true);
                let taus: Vec<f64> = (0..runs)
                    .filter_map(|_| {
                        let s = ou_run(&mut rng, tau, 0.01, t.len(), 5.0);
                        fit_decay(&t, &s).filter(|d| d.counted).map(|d| d.tau)
                    })
                    .collect();
                groups.push((l, taus));
            }
            // a box with under 2 counted runs leaves the exponent unresolved: no rejection
            let Some(p) = power_law(&groups, 0.05) else {
                continue;
            };
            zs.push(p.exponent);
            if z_tested < p.interval[0] || z_tested > p.interval[1] {
                out += 1;
            }
        }
        zs.sort_by(f64::total_cmp);
        (out as f64 / trials as f64, zs[zs.len() / 2])
    }

    #[test]
    fn the_exponent_rule_keeps_its_level_and_has_power() {
        // level: true z = 2, 600 trials; 5 % nominal, the bound 4 binomial sd above it (a
        // pooled residual variance gave 0.14 here: the L = 800 runs, which see 1.4 lifetimes,
        // scatter twice as much in ln tau as the others)
        let (rate, median) = excluded(2.0, 2.0, 600, 11);
        println!("false rejections of z = 2: {rate}, median exponent {median}");
        let bound = 0.05 + 4.0 * (0.05f64 * 0.95 / 600.0).sqrt();
        assert!(rate <= bound, "false rejections of z = 2: {rate} (bound {bound})");
        // 0.15 is three times the bias measured here (median 1.95: the slowest L = 800 runs
        // are censored), which the margin must hold at another seed as well
        assert!((median - 2.0).abs() < 0.15, "median exponent {median}");
        // power against diffusion at half the exponent (z = 1), 300 trials (0.99 measured
        // with four runs at L = 800, 0.71 with two); the bound is 4 binomial sd under one half
        let (power, _) = excluded(1.0, 2.0, 300, 12);
        println!("power against z = 1: {power}");
        assert!(power >= 0.5 - 4.0 * (0.25f64 / 300.0).sqrt(), "power against z = 1: {power}");
    }

    #[test]
    fn geometric_means_and_power_laws_of_exact_points() {
        let (g, ci) = geometric_mean(&[100.0, 400.0], 0.05).unwrap();
        assert!((g - 200.0).abs() < 1e-9 && ci[0] < 200.0 && ci[1] > 200.0);
        let p = power_law(&[(1.0, vec![2.0, 4.5]), (2.0, vec![8.0, 18.0]), (4.0, vec![32.0, 72.0])], 0.05).unwrap();
        assert!((p.exponent - 2.0).abs() < 1e-12 && (p.prefactor - 3.0).abs() < 1e-9, "{p:?}");
        // dof: three groups of two, equal spread, the middle one of weight 0: two groups count
        assert!((p.dof - 2.0).abs() < 1e-9, "{p:?}");
        assert!(power_law(&[(1.0, vec![2.0]), (2.0, vec![8.0, 9.0])], 0.05).is_none());
    }
}
