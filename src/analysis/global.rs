//! Global density vs mean speed (paper Fig. 1C): per frame, density = cells / area of the
//! observation window and speed = mean cell speed; frames are binned by density (equal-width
//! bins between the smallest and largest density), and each bin reports the mean and the
//! standard deviation of both (the paper's error bars: the spread within the bin).

use super::stats::{mean, sd};

#[derive(Debug, Clone, PartialEq)]
pub struct DensityBin {
    pub frames: usize,
    pub density: f64,
    pub density_sd: f64,
    pub speed: f64,
    pub speed_sd: f64,
}

/// Bin frames (density, speed) into `n_bins` equal-width density bins; empty bins are dropped.
pub fn density_speed(frames: &[(f64, f64)], n_bins: usize) -> Vec<DensityBin> {
    let f: Vec<(f64, f64)> = frames.iter().copied().filter(|p| p.0.is_finite() && p.1.is_finite()).collect();
    if f.is_empty() || n_bins == 0 {
        return vec![];
    }
    let lo = f.iter().map(|p| p.0).fold(f64::INFINITY, f64::min);
    let hi = f.iter().map(|p| p.0).fold(f64::NEG_INFINITY, f64::max);
    let w = (hi - lo) / n_bins as f64;
    let mut bins: Vec<Vec<(f64, f64)>> = vec![Vec::new(); n_bins];
    for p in f {
        let b = if w > 0.0 { (((p.0 - lo) / w) as usize).min(n_bins - 1) } else { 0 };
        bins[b].push(p);
    }
    bins.into_iter()
        .filter(|b| !b.is_empty())
        .map(|b| {
            let d: Vec<f64> = b.iter().map(|p| p.0).collect();
            let s: Vec<f64> = b.iter().map(|p| p.1).collect();
            DensityBin {
                frames: b.len(),
                density: mean(&d),
                density_sd: if b.len() > 1 { sd(&d) } else { 0.0 },
                speed: mean(&s),
                speed_sd: if b.len() > 1 { sd(&s) } else { 0.0 },
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    #[test]
    fn bins_by_density() {
        // densities 1, 1.1 | 2 | 2.9, 3 with speeds 4, 6 | 3 | 1, 1 (3 bins of width 2/3)
        let f = [(1.0, 4.0), (1.1, 6.0), (2.0, 3.0), (2.9, 1.0), (3.0, 1.0)];
        let b = super::density_speed(&f, 3);
        assert_eq!(b.len(), 3);
        assert_eq!(b[0].frames, 2);
        assert!((b[0].speed - 5.0).abs() < 1e-12 && (b[0].speed_sd - 2f64.sqrt()).abs() < 1e-12);
        assert_eq!(b[1].frames, 1);
        assert_eq!(b[2].speed, 1.0);
        assert_eq!(b[2].speed_sd, 0.0);
    }
}
