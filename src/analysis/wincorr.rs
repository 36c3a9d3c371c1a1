//! Windowed density-velocity correlation (paper Fig. 2E, 4D, 5A, 5C).
//!
//! For a window side d dividing the box, tile the box with (L/d)^2 windows; a cell belongs to
//! the window holding its centre (a centre exactly on an edge goes to the upper window,
//! floor(x / d)). Per window: density = number of centres, velocity = mean speed. Empty windows
//! are dropped. Per frame, each quantity is replaced by its percentile rank among the frame's
//! non-empty windows, p = (average rank - 0.5) / n (ties share the average rank). Then one
//! Pearson r over all windows of all frames.

/// One frame: centres and speeds.
pub struct Frame<'a> {
    pub x: &'a [f64],
    pub y: &'a [f64],
    pub speed: &'a [f64],
}

/// r(d) for one window size.
#[derive(Debug, Clone, PartialEq)]
pub struct WinCorr {
    pub d: f64,
    /// Pearson r of the percentile ranks (NaN when undefined, e.g. one window).
    pub r: f64,
    /// Non-empty windows over all frames.
    pub n_windows: usize,
    /// Fewest non-empty windows in any frame.
    pub min_windows_per_frame: usize,
}

/// Percentile ranks p = (average rank - 0.5) / n, ranks from 1, ties averaged.
pub fn percentile_ranks(v: &[f64]) -> Vec<f64> {
    let n = v.len();
    let mut idx: Vec<usize> = (0..n).collect();
    idx.sort_by(|&a, &b| v[a].total_cmp(&v[b]).then(a.cmp(&b)));
    let mut out = vec![0.0; n];
    let mut i = 0;
    while i < n {
        let mut j = i;
        while j + 1 < n && v[idx[j + 1]] == v[idx[i]] {
            j += 1;
        }
        let avg = (i + j) as f64 / 2.0 + 1.0; // ranks i+1 .. j+1
        for k in i..=j {
            out[idx[k]] = (avg - 0.5) / n as f64;
        }
        i = j + 1;
    }
    out
}

/// Pearson correlation (NaN if either variance is zero).
pub fn pearson(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    if a.len() < 2 {
        return f64::NAN;
    }
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma) * (x - ma);
        sbb += (y - mb) * (y - mb);
    }
    if saa == 0.0 || sbb == 0.0 {
        return f64::NAN;
    }
    sab / (saa * sbb).sqrt()
}

/// Per-window (count, mean speed) of one frame, non-empty windows only, in window order.
/// The box is lx x ly, tiled by windows of side d (nx = lx / d columns, ny = ly / d rows).
pub fn windows(f: &Frame, lx: f64, ly: f64, d: f64) -> Vec<(f64, f64)> {
    let nx = (lx / d).round() as usize;
    let ny = (ly / d).round() as usize;
    let mut count = vec![0usize; nx * ny];
    let mut speed = vec![0.0f64; nx * ny];
    for i in 0..f.x.len() {
        let wx = ((f.x[i] / d).floor() as usize).min(nx - 1);
        let wy = ((f.y[i] / d).floor() as usize).min(ny - 1);
        count[wy * nx + wx] += 1;
        speed[wy * nx + wx] += f.speed[i];
    }
    (0..nx * ny).filter(|&w| count[w] > 0).map(|w| (count[w] as f64, speed[w] / count[w] as f64)).collect()
}

/// Window shape: the paper's caption tiles squares; its Methods speak of circular windows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Shape {
    Square,
    /// Disks of diameter d inscribed in the square tiles (cells in the corners between disks
    /// belong to no window).
    Circle,
}

/// Per-window (count, mean speed) of one frame for the inscribed disks of the d x d tiles,
/// non-empty windows only, in window order.
pub fn windows_circular(f: &Frame, lx: f64, ly: f64, d: f64) -> Vec<(f64, f64)> {
    let nx = (lx / d).round() as usize;
    let ny = (ly / d).round() as usize;
    let mut count = vec![0usize; nx * ny];
    let mut speed = vec![0.0f64; nx * ny];
    let r2 = d * d / 4.0;
    for i in 0..f.x.len() {
        let wx = ((f.x[i] / d).floor() as usize).min(nx - 1);
        let wy = ((f.y[i] / d).floor() as usize).min(ny - 1);
        let (cx, cy) = ((wx as f64 + 0.5) * d, (wy as f64 + 0.5) * d);
        if (f.x[i] - cx).powi(2) + (f.y[i] - cy).powi(2) <= r2 {
            count[wy * nx + wx] += 1;
            speed[wy * nx + wx] += f.speed[i];
        }
    }
    (0..nx * ny).filter(|&w| count[w] > 0).map(|w| (count[w] as f64, speed[w] / count[w] as f64)).collect()
}

/// r(d) pooled over frames (square windows).
pub fn wincorr(frames: &[Frame], lx: f64, ly: f64, d: f64) -> WinCorr {
    wincorr_shaped(frames, lx, ly, d, Shape::Square)
}

/// r(d) pooled over frames, windows of the given shape.
pub fn wincorr_shaped(frames: &[Frame], lx: f64, ly: f64, d: f64, shape: Shape) -> WinCorr {
    let (mut pa, mut pb) = (Vec::new(), Vec::new());
    let mut min_w = usize::MAX;
    for f in frames {
        let w = match shape {
            Shape::Square => windows(f, lx, ly, d),
            Shape::Circle => windows_circular(f, lx, ly, d),
        };
        min_w = min_w.min(w.len());
        let dens: Vec<f64> = w.iter().map(|x| x.0).collect();
        let sp: Vec<f64> = w.iter().map(|x| x.1).collect();
        pa.extend(percentile_ranks(&dens));
        pb.extend(percentile_ranks(&sp));
    }
    let r = if min_w < 2 { f64::NAN } else { pearson(&pa, &pb) };
    WinCorr { d, r, n_windows: pa.len(), min_windows_per_frame: if frames.is_empty() { 0 } else { min_w } }
}

/// r(d) pooled over frames with sliding windows: squares of side `m` grid cells placed at every
/// node of a grid of `g` x `g` cells over the periodic box (side `l`), so every location is a
/// window's corner and any side up to half the box is available. A cell belongs to the grid
/// cell holding its centre; a window counts the centres in its m x m grid cells (periodic).
/// Per frame the non-empty windows are ranked as in the tiling; overlapping windows are not
/// independent, so `n_windows` counts windows, not independent samples (the verdicts use runs).
/// With m = 1 and the grid cell the window, this is the tiling.
pub fn wincorr_sliding(frames: &[Frame], l: f64, g: usize, m: usize) -> WinCorr {
    let cell = l / g as f64;
    let (mut pa, mut pb) = (Vec::new(), Vec::new());
    let mut min_w = usize::MAX;
    let mut count = vec![0.0f64; g * g];
    let mut speed = vec![0.0f64; g * g];
    for f in frames {
        count.iter_mut().for_each(|c| *c = 0.0);
        speed.iter_mut().for_each(|c| *c = 0.0);
        for i in 0..f.x.len() {
            let gx = ((f.x[i].rem_euclid(l) / cell).floor() as usize).min(g - 1);
            let gy = ((f.y[i].rem_euclid(l) / cell).floor() as usize).min(g - 1);
            count[gy * g + gx] += 1.0;
            speed[gy * g + gx] += f.speed[i];
        }
        let (c, v) = (box_sum_periodic(&count, g, m), box_sum_periodic(&speed, g, m));
        let (dens, sp): (Vec<f64>, Vec<f64>) =
            c.iter().zip(&v).filter(|(n, _)| **n > 0.5).map(|(n, s)| (*n, s / n)).unzip();
        min_w = min_w.min(dens.len());
        pa.extend(percentile_ranks(&dens));
        pb.extend(percentile_ranks(&sp));
    }
    let r = if min_w < 2 { f64::NAN } else { pearson(&pa, &pb) };
    WinCorr {
        d: m as f64 * cell,
        r,
        n_windows: pa.len(),
        min_windows_per_frame: if frames.is_empty() { 0 } else { min_w },
    }
}

/// Sums of `a` (g x g, row-major, periodic) over the m x m squares whose lower corner is each
/// node: out[y][x] = sum of a over rows y..y+m and columns x..x+m, wrapped.
fn box_sum_periodic(a: &[f64], g: usize, m: usize) -> Vec<f64> {
    let run = |get: &dyn Fn(usize) -> f64, out: &mut dyn FnMut(usize, f64)| {
        // running sum of m consecutive values along one periodic line
        let mut s: f64 = (0..m).map(|k| get(k % g)).sum();
        for i in 0..g {
            out(i, s);
            s += get((i + m) % g) - get(i);
        }
    };
    let mut rows = vec![0.0; g * g];
    for y in 0..g {
        run(&|x| a[y * g + x], &mut |x, v| rows[y * g + x] = v);
    }
    let mut out = vec![0.0; g * g];
    for x in 0..g {
        run(&|y| rows[y * g + x], &mut |y, v| out[y * g + x] = v);
    }
    out
}

/// Where r(d) first changes sign from positive to negative, by linear interpolation between
/// the bracketing d; None when it does not (NaN points are skipped).
pub fn crossover(d: &[f64], r: &[f64]) -> Option<f64> {
    let pts: Vec<(f64, f64)> = d.iter().zip(r).filter(|p| p.1.is_finite()).map(|(a, b)| (*a, *b)).collect();
    for w in pts.windows(2) {
        let ((d0, r0), (d1, r1)) = (w[0], w[1]);
        if r0 > 0.0 && r1 <= 0.0 {
            return Some(d0 + (d1 - d0) * r0 / (r0 - r1));
        }
    }
    None
}

/// Divisors d of `l` with lo <= d <= hi.
pub fn divisors(l: usize, lo: f64, hi: f64) -> Vec<usize> {
    (1..=l).filter(|d| l % d == 0 && *d as f64 >= lo && *d as f64 <= hi).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn ranks_with_ties() {
        // values 5, 1, 5, 3: ranks 3.5, 1, 3.5, 2 -> p = (rank - 0.5) / 4
        assert_eq!(percentile_ranks(&[5.0, 1.0, 5.0, 3.0]), vec![0.75, 0.125, 0.75, 0.375]);
    }
    #[test]
    fn circular_windows_leave_the_corners_out() {
        // one 2 x 2 tile: a centre at the middle counts, one in the corner does not
        let (x, y, sp) = ([1.0, 0.1], [1.0, 0.1], [1.0, 5.0]);
        let f = Frame { x: &x, y: &y, speed: &sp };
        assert_eq!(windows_circular(&f, 2.0, 2.0, 2.0), vec![(1.0, 1.0)]);
        assert_eq!(windows(&f, 2.0, 2.0, 2.0), vec![(2.0, 3.0)]);
    }
    #[test]
    fn sliding_windows_of_one_grid_cell_are_the_tiling() {
        // 200 centres in a box of 8: sliding windows of one grid cell (side 2) are the 4 x 4 tiles
        let mut rng = 12345u64;
        let mut u = || {
            rng = rng.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (rng >> 11) as f64 / (1u64 << 53) as f64
        };
        let pts: Vec<(f64, f64, f64)> = (0..200).map(|_| (8.0 * u(), 8.0 * u(), u())).collect();
        let (x, y, sp): (Vec<f64>, Vec<f64>, Vec<f64>) =
            (pts.iter().map(|p| p.0).collect(), pts.iter().map(|p| p.1).collect(), pts.iter().map(|p| p.2).collect());
        let f = [Frame { x: &x, y: &y, speed: &sp }];
        let (t, s) = (wincorr(&f, 8.0, 8.0, 2.0), wincorr_sliding(&f, 8.0, 4, 1));
        assert!((t.r - s.r).abs() < 1e-12, "{} vs {}", t.r, s.r);
        assert_eq!((t.n_windows, s.d), (s.n_windows, 2.0));
    }
    #[test]
    fn sliding_box_sums_wrap() {
        // a single 1 at (x, y) = (0, 0): the 2 x 2 squares whose corner is at x, y in {g-1, 0}
        // hold it
        let mut a = vec![0.0; 16];
        a[0] = 1.0;
        let s = box_sum_periodic(&a, 4, 2);
        let holding: Vec<usize> = (0..16).filter(|&i| s[i] == 1.0).collect();
        assert_eq!(holding, vec![0, 3, 12, 15]);
        assert_eq!(s.iter().sum::<f64>(), 4.0);
    }
    #[test]
    fn crossover_interpolates() {
        assert_eq!(crossover(&[1.0, 2.0, 4.0], &[0.2, 0.1, -0.1]), Some(3.0));
        assert_eq!(crossover(&[1.0, 2.0], &[0.2, 0.1]), None);
    }
}
