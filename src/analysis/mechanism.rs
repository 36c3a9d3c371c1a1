//! The mechanism test beyond the paper: does the crossover d* of r(d) follow the pressure
//! segregation length l_seg across activity and packing?
//!
//! - [`york`]: the straight line through points with errors in both coordinates (York et al.
//!   2004, uncorrelated errors), its slope and intercept with standard errors; where the scatter
//!   exceeds the stated errors (reduced chi^2 > 1) the errors are scaled by sqrt(chi^2 / dof), so
//!   the interval never claims more than the points show.
//! - [`relation`]: the verdict on that line (proportional with slope near 1, proportional with
//!   another slope, linear with an offset, no relation, or unresolved and why).
//! - [`shape_index`]: the cell shape index p / sqrt(a) from an owner field.
//! - [`SweepSummary`]: the typed numbers of a sweep, written by its stage and drawn by its figure.

use super::verdict::{t95, Estimate};
use ndarray::ArrayView2;
use serde::{Deserialize, Serialize};

/// A straight-line fit y = intercept + slope x.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Fit {
    pub n: usize,
    pub slope: f64,
    pub slope_err: f64,
    pub intercept: f64,
    pub intercept_err: f64,
    /// sum of squared weighted residuals and its degrees of freedom (n - 2)
    pub chi2: f64,
    pub dof: usize,
    /// Factor the errors were scaled by (sqrt(chi^2/dof) where that exceeds 1, else 1).
    pub error_scale: f64,
    /// 95 % intervals (Student t with n - 2 degrees of freedom).
    pub slope_95: [f64; 2],
    pub intercept_95: [f64; 2],
}

/// York regression of y on x with standard errors `sx`, `sy` (> 0; uncorrelated). None with
/// fewer than 3 points or where it does not converge.
pub fn york(x: &[f64], sx: &[f64], y: &[f64], sy: &[f64]) -> Option<Fit> {
    let n = x.len();
    if n < 3 || sx.len() != n || y.len() != n || sy.len() != n {
        return None;
    }
    if x.iter().chain(y).chain(sx).chain(sy).any(|v| !v.is_finite()) || sx.iter().chain(sy).any(|s| *s <= 0.0) {
        return None;
    }
    // start from ordinary least squares
    let mx = x.iter().sum::<f64>() / n as f64;
    let my = y.iter().sum::<f64>() / n as f64;
    let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
    if sxx == 0.0 {
        return None;
    }
    let mut b = x.iter().zip(y).map(|(a, c)| (a - mx) * (c - my)).sum::<f64>() / sxx;
    let mut state = None;
    for _ in 0..200 {
        let w: Vec<f64> = (0..n).map(|i| 1.0 / (sy[i] * sy[i] + b * b * sx[i] * sx[i])).collect();
        let sw: f64 = w.iter().sum();
        let xb = (0..n).map(|i| w[i] * x[i]).sum::<f64>() / sw;
        let yb = (0..n).map(|i| w[i] * y[i]).sum::<f64>() / sw;
        let u: Vec<f64> = x.iter().map(|a| a - xb).collect();
        let v: Vec<f64> = y.iter().map(|a| a - yb).collect();
        let beta: Vec<f64> = (0..n).map(|i| w[i] * (u[i] * sy[i] * sy[i] + b * v[i] * sx[i] * sx[i])).collect();
        let num: f64 = (0..n).map(|i| w[i] * beta[i] * v[i]).sum();
        let den: f64 = (0..n).map(|i| w[i] * beta[i] * u[i]).sum();
        if den == 0.0 {
            return None;
        }
        let nb = num / den;
        let done = (nb - b).abs() <= 1e-12 * (1.0 + nb.abs());
        b = nb;
        state = Some((w, sw, xb, yb, beta));
        if done {
            break;
        }
    }
    let (w, sw, xb, yb, beta) = state?;
    let a = yb - b * xb;
    // adjusted x points and the standard errors (York et al. 2004, eqs. 13-15)
    let xa: Vec<f64> = (0..n).map(|i| xb + beta[i]).collect();
    let xab = (0..n).map(|i| w[i] * xa[i]).sum::<f64>() / sw;
    let suu: f64 = (0..n).map(|i| w[i] * (xa[i] - xab).powi(2)).sum();
    if suu <= 0.0 {
        return None;
    }
    let mut sb = (1.0 / suu).sqrt();
    let mut sa = (1.0 / sw + xab * xab * sb * sb).sqrt();
    let w_final: Vec<f64> = (0..n).map(|i| 1.0 / (sy[i] * sy[i] + b * b * sx[i] * sx[i])).collect();
    let chi2: f64 = (0..n).map(|i| w_final[i] * (y[i] - a - b * x[i]).powi(2)).sum();
    let dof = n - 2;
    let scale = (chi2 / dof as f64).sqrt().max(1.0);
    sb *= scale;
    sa *= scale;
    let t = t95(dof as f64);
    Some(Fit {
        n,
        slope: b,
        slope_err: sb,
        intercept: a,
        intercept_err: sa,
        chi2,
        dof,
        error_scale: scale,
        slope_95: [b - t * sb, b + t * sb],
        intercept_95: [a - t * sa, a + t * sa],
    })
}

/// The verdict on a relation y = a + b x.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Relation {
    pub verdict: RelationVerdict,
    pub why: String,
    pub fit: Option<Fit>,
}

/// What a York fit of d* on l_seg says of their relation.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum RelationVerdict {
    /// d* = l_seg: the slope interval holds 1 and the intercept's holds 0.
    #[serde(rename = "proportional_slope_1")]
    ProportionalSlope1,
    /// Proportional, but the slope interval excludes 1.
    ProportionalOtherSlope,
    /// A non-zero slope and an intercept interval that excludes 0.
    LinearWithOffset,
    /// The slope interval holds 0 and is narrow.
    NoRelation,
    /// The slope interval holds 0 but is too wide to exclude a relation, or too few points.
    Unresolved,
}

impl RelationVerdict {
    /// As the JSON spells it (`proportional_slope_1`).
    pub fn name(&self) -> &'static str {
        match self {
            RelationVerdict::ProportionalSlope1 => "proportional_slope_1",
            RelationVerdict::ProportionalOtherSlope => "proportional_other_slope",
            RelationVerdict::LinearWithOffset => "linear_with_offset",
            RelationVerdict::NoRelation => "no_relation",
            RelationVerdict::Unresolved => "unresolved",
        }
    }

    /// In words, as the sweep figure prints it (`proportional slope 1`).
    pub fn words(&self) -> String {
        self.name().replace('_', " ")
    }
}

/// Slope intervals narrower than this (half-width) around 0 count as "no relation"; wider ones
/// that include 0 leave the question unresolved.
pub const NO_RELATION_HALF_WIDTH: f64 = 0.5;

/// Decide the relation from a York fit of the points (needs >= 3 points).
pub fn relation(x: &[f64], sx: &[f64], y: &[f64], sy: &[f64]) -> Relation {
    let Some(f) = york(x, sx, y, sy) else {
        return Relation {
            verdict: RelationVerdict::Unresolved,
            why: format!(
                "{} point(s) with both numbers and their errors; a line with an interval needs at least 3",
                x.len()
            ),
            fit: None,
        };
    };
    let has = |iv: [f64; 2], v: f64| iv[0] <= v && v <= iv[1];
    let s = f.slope_95;
    let i = f.intercept_95;
    let line = format!(
        "slope {:.2} (95 % {:.2} .. {:.2}), intercept {:.2} D (95 % {:.2} .. {:.2}), {} points, chi2/dof {:.2}",
        f.slope,
        s[0],
        s[1],
        f.intercept,
        i[0],
        i[1],
        f.n,
        f.chi2 / f.dof as f64
    );
    let (verdict, why) = if has(s, 0.0) {
        if (s[1] - s[0]) / 2.0 <= NO_RELATION_HALF_WIDTH {
            (RelationVerdict::NoRelation, format!("{line}: the slope interval holds 0 and is narrow"))
        } else {
            (RelationVerdict::Unresolved, format!("{line}: the slope interval holds 0 but is too wide to exclude a relation; more points or seeds narrow it"))
        }
    } else if !has(i, 0.0) {
        (
            RelationVerdict::LinearWithOffset,
            format!("{line}: the slope is non-zero and the intercept interval excludes 0"),
        )
    } else if has(s, 1.0) {
        (RelationVerdict::ProportionalSlope1, format!("{line}: d* = l_seg within the interval"))
    } else {
        (RelationVerdict::ProportionalOtherSlope, format!("{line}: proportional, but the slope interval excludes 1"))
    };
    Relation { verdict, why, fit: Some(f) }
}

/// Per labelled region of an owner field (labels >= 0; -1 = no cell), its perimeter and area
/// (lattice units) and the shape index p / sqrt(a). The perimeter counts the node edges between
/// a cell and anything else (periodic), times pi/4: a Manhattan length averaged over the
/// orientations of a boundary is 4/pi times its Euclidean length (Cauchy-Crofton), so a disk of
/// radius R gets about 2 pi R. A circle has 2 sqrt(pi) = 3.545; confluent tissue models jam
/// near 3.81. Returns the mean shape index over the cells with at least `min_area` nodes;
/// None for a field that is not square or has no cell.
pub fn shape_index(owner: ArrayView2<f64>, min_area: usize) -> Option<f64> {
    let labels = owner.iter().filter(|v| **v >= 0.0).fold(0usize, |a, v| a.max(*v as usize + 1));
    let (l, cols) = owner.dim();
    if labels == 0 || l != cols {
        return None;
    }
    let mut area = vec![0usize; labels];
    let mut edges = vec![0usize; labels];
    for y in 0..l {
        for x in 0..l {
            let o = owner[[y, x]];
            if o < 0.0 {
                continue;
            }
            let k = o as usize;
            area[k] += 1;
            let nb = [
                owner[[y, (x + 1) % l]],
                owner[[y, (x + l - 1) % l]],
                owner[[(y + 1) % l, x]],
                owner[[(y + l - 1) % l, x]],
            ];
            edges[k] += nb.iter().filter(|v| **v != o).count();
        }
    }
    let q: Vec<f64> = (0..labels)
        .filter(|&k| area[k] >= min_area)
        .map(|k| std::f64::consts::FRAC_PI_4 * edges[k] as f64 / (area[k] as f64).sqrt())
        .collect();
    (!q.is_empty()).then(|| q.iter().sum::<f64>() / q.len() as f64)
}

/// A number of one sweep point: the value from the replicate-mean curve (or the mean over
/// runs), its error, and how many runs have it.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct PointNumber {
    pub value: Option<f64>,
    pub err: Option<f64>,
    pub per_run: Vec<Option<f64>>,
    /// "k of n runs" have the quantity.
    pub runs_with: usize,
    pub runs: usize,
}

impl PointNumber {
    /// Mean +- SEM over the runs that have it.
    pub fn of_runs(per_run: Vec<Option<f64>>) -> PointNumber {
        let e = Estimate::of(&per_run);
        PointNumber {
            value: e.mean,
            err: e.sem,
            runs_with: per_run.iter().flatten().count(),
            runs: per_run.len(),
            per_run,
        }
    }
}

/// Where a point sits: decided from the signs of r at its smallest and largest trusted windows
/// (95 % Student-t intervals over runs).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Region {
    /// r > 0 at the smallest and at the largest window.
    PositiveAllScales,
    /// r > 0 at the smallest window, r < 0 at the largest.
    Crossover,
    /// r < 0 at both.
    NegativeAllScales,
    /// Any other combination, or an interval that holds 0.
    Undecided,
    /// A run did not reach its stationary state: not placed.
    NotStationary,
}

impl Region {
    pub fn label(self) -> &'static str {
        match self {
            Region::PositiveAllScales => "positive at all scales",
            Region::Crossover => "crossover",
            Region::NegativeAllScales => "negative at all scales",
            Region::Undecided => "undecided",
            Region::NotStationary => "not stationary",
        }
    }
}

/// Region of a point from the decided signs (Some(true) = positive, Some(false) = negative).
pub fn region(stationary: bool, small: Option<bool>, large: Option<bool>) -> Region {
    if !stationary {
        return Region::NotStationary;
    }
    match (small, large) {
        (Some(true), Some(true)) => Region::PositiveAllScales,
        (Some(true), Some(false)) => Region::Crossover,
        (Some(false), Some(false)) => Region::NegativeAllScales,
        _ => Region::Undecided,
    }
}

/// One point of the plane.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct SweepPoint {
    pub zeta: f64,
    pub packing: f64,
    pub cells: usize,
    pub margin: usize,
    /// Every run passed its drift test.
    pub stationary: bool,
    pub not_stationary: Vec<String>,
    /// Stationary frames used, summed over runs, and where the stationary parts began (tau).
    pub frames_used: usize,
    pub t_start: Vec<f64>,
    pub crossover: PointNumber,
    /// The window range searched for the sign change (D).
    pub d_range: Option<[f64; 2]>,
    pub segregation: PointNumber,
    pub r_max: Option<f64>,
    pub sq_wavelength: PointNumber,
    pub mean_speed: PointNumber,
    pub mean_area_ratio: PointNumber,
    pub shape_index: PointNumber,
    /// r at the smallest and the largest trusted window (D) where every run has an r, over runs.
    pub d_small: Option<f64>,
    pub r_small: PointNumber,
    pub d_large: Option<f64>,
    pub r_large: PointNumber,
    pub region: Region,
}

/// Everything a sweep reports: the grid, its points and the relation verdict.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct SweepSummary {
    pub sweep: String,
    pub description: String,
    pub preset: String,
    pub zeta: Vec<f64>,
    pub packing: Vec<f64>,
    pub box_size: usize,
    pub t_end: f64,
    pub seeds: Vec<u64>,
    /// The paper's three points (zeta, packing, name), marked on the maps.
    pub paper_points: Vec<(f64, f64, String)>,
    pub points: Vec<SweepPoint>,
    /// d* against l_seg over the points where both exist in every run and every run is
    /// stationary (the numbers are mean +- SEM over runs, as the verdicts use them).
    pub relation: Relation,
    pub relation_points: Vec<usize>,
    pub flags: Vec<String>,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Points on y = a + b x with known Gaussian errors (fixed pseudo-random draws).
    fn synthetic(a: f64, b: f64, n: usize, sx: f64, sy: f64, seed: u64) -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) {
        use rand::SeedableRng;
        let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
        let mut x = vec![];
        let mut y = vec![];
        for i in 0..n {
            let xt = 1.0 + 6.0 * i as f64 / (n - 1) as f64;
            let ex = crate::analysis::normal(&mut rng);
            let ey = crate::analysis::normal(&mut rng);
            x.push(xt + sx * ex);
            y.push(a + b * xt + sy * ey);
        }
        (x, vec![sx; n], y, vec![sy; n])
    }

    #[test]
    fn york_recovers_a_known_slope_within_its_interval() {
        // 200 independent synthetic sets: the 95 % slope interval must hold the true slope in
        // about 95 % of them (binomial: 200 x 0.95 = 190 +- 3; accept 180..=200)
        let mut covered = 0;
        for seed in 0..200 {
            let (x, sx, y, sy) = synthetic(0.5, 1.3, 12, 0.3, 0.4, seed);
            let f = york(&x, &sx, &y, &sy).unwrap();
            if f.slope_95[0] <= 1.3 && 1.3 <= f.slope_95[1] {
                covered += 1;
            }
        }
        assert!((180..=200).contains(&covered), "coverage {covered} of 200");
    }

    #[test]
    fn york_equals_least_squares_without_x_errors() {
        let x = [1.0, 2.0, 3.0, 4.0, 5.0];
        let y = [1.1, 1.9, 3.2, 3.9, 5.1];
        let f = york(&x, &[1e-9; 5], &y, &[0.1; 5]).unwrap();
        // ordinary least squares of these points (numpy.polyfit): slope 1.00, intercept 0.04
        assert!((f.slope - 1.0).abs() < 1e-6, "{}", f.slope);
        assert!((f.intercept - 0.04).abs() < 1e-6, "{}", f.intercept);
    }

    #[test]
    fn the_relation_verdicts_separate_the_cases() {
        let (x, sx, y, sy) = synthetic(0.0, 1.0, 12, 0.1, 0.1, 1);
        assert_eq!(relation(&x, &sx, &y, &sy).verdict, RelationVerdict::ProportionalSlope1);
        let (x, sx, y, sy) = synthetic(0.0, 2.0, 12, 0.1, 0.1, 2);
        assert_eq!(relation(&x, &sx, &y, &sy).verdict, RelationVerdict::ProportionalOtherSlope);
        let (x, sx, y, sy) = synthetic(3.0, 1.0, 12, 0.1, 0.1, 3);
        assert_eq!(relation(&x, &sx, &y, &sy).verdict, RelationVerdict::LinearWithOffset);
        let (x, sx, y, sy) = synthetic(4.0, 0.0, 12, 0.1, 0.1, 4);
        assert_eq!(relation(&x, &sx, &y, &sy).verdict, RelationVerdict::NoRelation);
        let (x, sx, y, sy) = synthetic(4.0, 0.0, 4, 3.0, 3.0, 5);
        assert_eq!(relation(&x, &sx, &y, &sy).verdict, RelationVerdict::Unresolved);
        let r = relation(&x[..2], &sx[..2], &y[..2], &sy[..2]);
        assert_eq!(r.verdict, RelationVerdict::Unresolved);
        assert!(r.why.contains("at least 3"), "{}", r.why);
    }

    #[test]
    fn the_shape_index_of_a_disk_is_near_two_root_pi() {
        let l = 128;
        let mut owner = vec![-1f64; l * l];
        for y in 0..l {
            for x in 0..l {
                let (dx, dy) = (x as f64 - 64.0, y as f64 - 64.0);
                if dx * dx + dy * dy <= 30.0 * 30.0 {
                    owner[y * l + x] = 0.0;
                }
            }
        }
        let q = shape_index(ndarray::ArrayView2::from_shape((l, l), &owner).unwrap(), 10).unwrap();
        // 2 sqrt(pi) = 3.545; the pixel staircase of a radius-30 disk: within 2 %
        assert!((q - 3.545).abs() < 0.07, "{q}");
        // a 4:1 rectangle aligned with the grid: p/sqrt(a) = 10/2 = 5 exactly in Manhattan
        // length, times pi/4 (the orientation average) = 3.93
        let mut rect = vec![-1f64; l * l];
        for y in 10..30 {
            for x in 10..90 {
                rect[y * l + x] = 0.0;
            }
        }
        let q = shape_index(ndarray::ArrayView2::from_shape((l, l), &rect).unwrap(), 10).unwrap();
        assert!((q - 5.0 * std::f64::consts::FRAC_PI_4).abs() < 1e-9, "{q}");
    }

    #[test]
    fn regions_follow_the_decided_signs() {
        assert_eq!(region(true, Some(true), Some(false)), Region::Crossover);
        assert_eq!(region(true, Some(true), Some(true)), Region::PositiveAllScales);
        assert_eq!(region(true, Some(false), Some(false)), Region::NegativeAllScales);
        assert_eq!(region(true, None, Some(false)), Region::Undecided);
        assert_eq!(region(false, Some(true), Some(false)), Region::NotStationary);
    }
}
