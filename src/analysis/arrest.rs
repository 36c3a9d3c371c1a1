//! Is a state fluid or arrested? Dynamics and order from a trajectory of cell centres in a
//! periodic box (lattice units; the caller converts to D).
//!
//! - Displacements are unwrapped frame to frame by the minimum image (a cell moves far less
//!   than L / 2 between frames) and taken relative to the centre of mass, whose drift is no
//!   relaxation.
//! - Mean-squared displacement MSD(t_w, lag) and the self-overlap Q(t_w, lag; a) = the fraction
//!   of cells displaced less than `a` between t_w and t_w + lag: two-time functions, so that a
//!   state that ages (Q at a fixed lag rising with t_w) shows it.
//! - Bond-orientational order psi_6 of each cell over its six nearest neighbours: the global
//!   |<psi_6>| (lattice-like order across the box) and the local <|psi_6|>.
//! - The structural relaxation time tau_alpha: the first lag at which Q falls below 1/e (None:
//!   not within the lags the run offers, i.e. the run is shorter than the state's relaxation).

/// Unwrapped displacements from frame 0, centre of mass removed: frames x cells of (dx, dy).
pub fn displacements(x: &[Vec<f64>], y: &[Vec<f64>], l: f64) -> Vec<Vec<(f64, f64)>> {
    let n = x.first().map(|r| r.len()).unwrap_or(0);
    let wrap = |d: f64| d - l * (d / l).round();
    let mut acc = vec![(0.0, 0.0); n];
    let mut out = vec![acc.clone()];
    for f in 1..x.len() {
        for i in 0..n {
            acc[i].0 += wrap(x[f][i] - x[f - 1][i]);
            acc[i].1 += wrap(y[f][i] - y[f - 1][i]);
        }
        let (cx, cy) = acc.iter().fold((0.0, 0.0), |s, d| (s.0 + d.0, s.1 + d.1));
        let (cx, cy) = (cx / n as f64, cy / n as f64);
        out.push(acc.iter().map(|d| (d.0 - cx, d.1 - cy)).collect());
    }
    out
}

/// MSD and self-overlap between frames `w` and `w + lag`.
pub fn two_time(disp: &[Vec<(f64, f64)>], w: usize, lag: usize, a: f64) -> Option<(f64, f64)> {
    let (p, q) = (disp.get(w)?, disp.get(w + lag)?);
    let n = p.len() as f64;
    let (mut msd, mut inside) = (0.0, 0usize);
    for (u, v) in p.iter().zip(q) {
        let d2 = (v.0 - u.0).powi(2) + (v.1 - u.1).powi(2);
        msd += d2;
        inside += (d2 < a * a) as usize;
    }
    Some((msd / n, inside as f64 / n))
}

/// MSD(lag) and Q(lag) averaged over start frames 0, `stride`, 2 `stride`, ... (every frame
/// that has a partner `lag` later).
pub fn averaged(disp: &[Vec<(f64, f64)>], lag: usize, stride: usize, a: f64) -> Option<(f64, f64)> {
    let starts: Vec<usize> = (0..disp.len().saturating_sub(lag)).step_by(stride.max(1)).collect();
    if starts.is_empty() {
        return None;
    }
    let (mut m, mut q) = (0.0, 0.0);
    for &w in &starts {
        let (a1, b1) = two_time(disp, w, lag, a)?;
        m += a1;
        q += b1;
    }
    Some((m / starts.len() as f64, q / starts.len() as f64))
}

/// The first lag (in frames) at which `q` falls below 1/e.
pub fn tau_alpha(lags: &[usize], q: &[f64]) -> Option<usize> {
    lags.iter().zip(q).find(|(_, q)| **q < (-1.0f64).exp()).map(|(l, _)| *l)
}

/// Global |<psi_6>| and local <|psi_6|> of one frame, each cell's six nearest neighbours by
/// the minimum image (a cell list of side L / k, k cells of at least the search radius).
pub fn psi6(pts: &[(f64, f64)], l: f64) -> (f64, f64) {
    let n = pts.len();
    if n < 7 {
        return (f64::NAN, f64::NAN);
    }
    // search radius: twice the mean spacing holds six neighbours in a confluent layer
    let spacing = l / (n as f64).sqrt();
    // under three cells a side the neighbouring cells would repeat: one cell, the whole box
    let k = match (l / (2.0 * spacing)).floor() as usize {
        k if k >= 3 => k,
        _ => 1,
    };
    let side = l / k as f64;
    let cell_of = |p: &(f64, f64)| {
        let c = |v: f64| ((v.rem_euclid(l) / side) as usize).min(k - 1);
        (c(p.0), c(p.1))
    };
    let mut grid: Vec<Vec<usize>> = vec![Vec::new(); k * k];
    for (i, p) in pts.iter().enumerate() {
        let (a, b) = cell_of(p);
        grid[b * k + a].push(i);
    }
    let wrap = |d: f64| d - l * (d / l).round();
    let (mut gre, mut gim, mut local) = (0.0, 0.0, 0.0);
    for (i, p) in pts.iter().enumerate() {
        let (a, b) = cell_of(p);
        let mut near: Vec<(f64, f64, f64)> = Vec::new();
        let reach: isize = if k >= 3 { 1 } else { 0 };
        for db in -reach..=reach {
            for da in -reach..=reach {
                let (ca, cb) = ((a as isize + da).rem_euclid(k as isize), (b as isize + db).rem_euclid(k as isize));
                for &j in &grid[cb as usize * k + ca as usize] {
                    if j != i {
                        let (dx, dy) = (wrap(pts[j].0 - p.0), wrap(pts[j].1 - p.1));
                        near.push((dx * dx + dy * dy, dx, dy));
                    }
                }
            }
        }
        near.sort_by(|u, v| u.0.total_cmp(&v.0));
        let six = &near[..near.len().min(6)];
        let (mut re, mut im) = (0.0, 0.0);
        for &(_, dx, dy) in six {
            let th = 6.0 * dy.atan2(dx);
            re += th.cos();
            im += th.sin();
        }
        let m = six.len().max(1) as f64;
        let (re, im) = (re / m, im / m);
        gre += re;
        gim += im;
        local += re.hypot(im);
    }
    ((gre / n as f64).hypot(gim / n as f64), local / n as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A triangular lattice of `nx` x `ny` points filling a box of side `l` (ny even).
    fn triangular(nx: usize, ny: usize, l: f64) -> Vec<(f64, f64)> {
        let (ax, ay) = (l / nx as f64, l / ny as f64);
        (0..ny).flat_map(|j| (0..nx).map(move |i| ((i as f64 + 0.5 * (j % 2) as f64) * ax, j as f64 * ay))).collect()
    }

    #[test]
    fn a_triangular_lattice_is_ordered_and_random_points_are_not() {
        // 16 x 18 rows: row spacing / (column spacing sqrt(3)/2) = 0.96, near a perfect lattice
        let l = 160.0;
        let (g, loc) = psi6(&triangular(16, 18, l), l);
        assert!(g > 0.8 && loc > 0.8, "lattice: {g}, {loc}");
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
        let pts: Vec<(f64, f64)> = (0..288).map(|_| (rng.random::<f64>() * l, rng.random::<f64>() * l)).collect();
        let (g, loc) = psi6(&pts, l);
        // |<psi_6>| of N random points is of order 1/sqrt(N) times the local value
        assert!(g < 0.15 && loc < 0.6, "random: {g}, {loc}");
    }

    #[test]
    fn displacements_unwrap_across_the_boundary_and_drop_the_drift() {
        let l = 10.0;
        // two cells: one crosses x = L moving +0.4 a frame, the other rests; the centre of
        // mass moves +0.2 a frame
        let x: Vec<Vec<f64>> = (0..5).map(|f| vec![(9.5 + 0.4 * f as f64) % l, 2.0]).collect();
        let y = vec![vec![1.0, 1.0]; 5];
        let d = displacements(&x, &y, l);
        assert!((d[4][0].0 - 0.8).abs() < 1e-12 && (d[4][1].0 + 0.8).abs() < 1e-12, "{:?}", d[4]);
        let (msd, q) = two_time(&d, 0, 4, 0.5).unwrap();
        assert!((msd - 0.64).abs() < 1e-12);
        assert_eq!(q, 0.0);
        assert_eq!(two_time(&d, 0, 1, 0.5).map(|x| x.1), Some(1.0));
        // every start frame with lag 1 (stride 1): each step moves the pair 0.4 apart
        let (m, q) = averaged(&d, 1, 1, 0.5).unwrap();
        assert!((m - 0.04).abs() < 1e-12 && q == 1.0, "{m} {q}");
        assert!(averaged(&d, 5, 1, 0.5).is_none(), "no frame has a partner 5 later");
        assert_eq!(tau_alpha(&[1, 2, 4], &[1.0, 0.5, 0.2]), Some(4));
        assert_eq!(tau_alpha(&[1, 2], &[1.0, 0.9]), None);
    }
}
