//! paper.toml -> raw (serde, deny_unknown_fields) -> validated [`Config`].
//!
//! A preset is a table of overrides deep-merged onto the base file (`[presets.quick.numerics]
//! box = 256`); `--set key=value` overrides one dotted key after the preset. Every error names
//! the file (or the `--set`), the key, what was expected and what was found.

use anyhow::{anyhow, bail, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// How a run's initial centres are placed (`numerics.starts`).
pub use crate::model::init::Placement;

/// Model parameters (paper Table 1), lattice units: the simulator's own type, so that the
/// file, the stage params and the physics share one definition.
pub type Model = crate::model::Physics;

/// Numerical choices of a simulation.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Numerics {
    /// Box side L (lattice units).
    #[serde(rename = "box")]
    pub box_size: usize,
    /// Packing fraction N pi R^2 / L^2; N = round(packing L^2 / (pi R^2)).
    pub packing: f64,
    /// Time step.
    pub dt: f64,
    /// Patch margin: patch side 2 margin + 1.
    pub margin: usize,
    /// Passive (zeta = 0) relaxation time before t = 0.
    pub relax: f64,
    /// Active run time after t = 0.
    pub t_end: f64,
    /// Time between sampled frames of cell observables.
    pub sample_every: f64,
    /// Time between pressure-field snapshots (0 = only the last frame).
    pub field_every: f64,
    /// Independent seeds (replicates).
    pub seeds: Vec<u64>,
    /// Placements of the initial centres, each run for every seed: `lattice` (no box-scale
    /// density wave, under-fluctuating) and/or `random` (the paper code family's placement,
    /// over-fluctuating). The first is the panels' primary set; a second one brackets the
    /// stationary value from the other side (the verdicts compare them).
    pub starts: Vec<crate::model::init::Placement>,
    /// The file's `[matched]` spectra, copied here at load so that a run spec of a matched
    /// start can be made from its numerics alone (never read from a preset's numerics).
    #[serde(skip)]
    pub matched: Option<MatchedCfg>,
}

/// The declared long-wave density spectra of the matched starts (`[matched]`):
/// S(q) = s_ref (q / q_ref)^exponent for 0 < q <= q_ref, one per start.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MatchedCfg {
    /// The band's upper end, in radians per cell diameter.
    pub q_ref_per_d: f64,
    /// `matched_below`'s spectrum, the lower edge of the steady state's band.
    pub below: SpectrumDecl,
    /// `matched_above`'s spectrum, the upper edge.
    pub above: SpectrumDecl,
    /// Where the spectra come from (the data and the fit).
    pub reason: String,
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SpectrumDecl {
    pub s_ref: f64,
    pub exponent: f64,
}

/// Optional overrides of [`Numerics`] for one panel or scenario.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct NumericsOverride {
    #[serde(rename = "box")]
    pub box_size: Option<usize>,
    pub packing: Option<f64>,
    pub dt: Option<f64>,
    pub margin: Option<usize>,
    pub relax: Option<f64>,
    pub t_end: Option<f64>,
    pub sample_every: Option<f64>,
    pub field_every: Option<f64>,
    pub seeds: Option<Vec<u64>>,
    pub starts: Option<Vec<crate::model::init::Placement>>,
}

impl Numerics {
    pub fn apply(&self, o: &NumericsOverride) -> Numerics {
        Numerics {
            box_size: o.box_size.unwrap_or(self.box_size),
            packing: o.packing.unwrap_or(self.packing),
            dt: o.dt.unwrap_or(self.dt),
            margin: o.margin.unwrap_or(self.margin),
            relax: o.relax.unwrap_or(self.relax),
            t_end: o.t_end.unwrap_or(self.t_end),
            sample_every: o.sample_every.unwrap_or(self.sample_every),
            field_every: o.field_every.unwrap_or(self.field_every),
            seeds: o.seeds.clone().unwrap_or_else(|| self.seeds.clone()),
            starts: o.starts.clone().unwrap_or_else(|| self.starts.clone()),
            matched: self.matched.clone(),
        }
    }
    /// Number of cells for this box and packing.
    pub fn n_cells(&self, radius: f64) -> usize {
        (self.packing * (self.box_size * self.box_size) as f64 / (std::f64::consts::PI * radius * radius)).round()
            as usize
    }
}

/// A perturbation of the base case (paper Table 2).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    #[serde(default)]
    pub description: String,
    pub zeta: Option<f64>,
    #[serde(default)]
    pub numerics: NumericsOverride,
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum PressureField {
    /// The isotropic (osmotic) pressure P_osm of MODEL.md.
    Osm,
    /// The interaction pressure P_int that drives motion.
    Int,
    /// The trace form -tr(sigma)/2 = P_osm + gamma lambda sum |grad phi|^2.
    Trace,
}

impl PressureField {
    /// Its symbol as figures print it.
    pub fn symbol(self) -> &'static str {
        match self {
            PressureField::Osm => "Pₒₛₘ",
            PressureField::Int => "Pᵢₙₜ",
            PressureField::Trace => "−tr σ / 2",
        }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PressureCfg {
    pub field: PressureField,
    /// Fraction of cells labelled high (top) and low (bottom).
    pub high_fraction: f64,
    pub low_fraction: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct GrCfg {
    /// Largest r, in cell diameters.
    pub r_max: f64,
    /// Bin width, in cell diameters.
    pub dr: f64,
    /// Exclusion radius for the segregation length, in cell diameters.
    pub r_excl: f64,
    /// Fewer cells of a type per frame than this flags the g(r) as unreliable.
    pub min_cells: usize,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SqCfg {
    /// A low-q maximum in the first `unresolved_bins` bins is reported as unresolved.
    pub unresolved_bins: usize,
    /// Wavelengths below this (cell diameters) belong to the high-q (single-cell) peak.
    pub split_diameters: f64,
    /// What field S(q) is taken of: `cells` paints each node with its owner cell's pressure
    /// (the per-cell values that g(r) labels), `field` is the raw node field, dominated by the
    /// interfaces between cells.
    pub source: SqSource,
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum SqSource {
    Cells,
    Field,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct WincorrCfg {
    /// Window sides: every divisor d of L with d_min <= d / D <= d_max (D = 2R).
    pub d_min: f64,
    pub d_max: f64,
    /// Fewer windows per frame than this flags r(d) as too few windows.
    pub min_windows: usize,
    /// Sliding windows instead of the tiling: absent, the windows tile the box.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sliding: Option<SlidingCfg>,
}

/// Sliding windows (`analysis.wincorr.sliding`): squares with a corner at every node of a
/// grid of spacing `stride` (cell diameters) over the periodic box, of the sides `sizes`
/// (cell diameters, multiples of `stride`, at most half the box).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SlidingCfg {
    pub stride: f64,
    pub sizes: Vec<f64>,
}

/// Where the stationary part of a run begins (stages::stationarity).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum StationarityRule {
    /// Chodera's automatic equilibration detection on each drifting observable, the latest.
    Chodera,
    /// `t_min` alone.
    Fixed,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct StationarityCfg {
    pub rule: StationarityRule,
    /// Never use frames before this time (tau after the relaxation).
    pub t_min: f64,
    /// Block length (tau) of the drift diagnostics.
    pub block: f64,
    /// Windows (cell diameters) of the block-wise r(d).
    pub d_small: f64,
    pub d_large: f64,
}

/// Analyses of experimental data (figures 1-3); lengths in cell diameters.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ExperimentCfg {
    /// Window sides for the density-velocity correlation.
    pub windows: Vec<f64>,
    /// Window side of the coarse-grained maps (fig. 2A-D).
    pub map_window: f64,
    /// Windows tile the field inside this margin (cell diameters) of its edges: cells cut by
    /// the image border are missing from segmentations there.
    pub edge_margin: f64,
    /// Window shape of the experimental r(d): `square` tiles (the caption) or the disks
    /// inscribed in them (`circle`, the Methods).
    pub window_shape: crate::analysis::wincorr::Shape,
    /// Density bins of the global density-speed panel.
    pub density_bins: usize,
    /// g(r) of pressure-labelled positions: range and bin width.
    pub gr_r_max: f64,
    pub gr_dr: f64,
}

/// PIV settings for datasets that bring bead images (figure 3).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PivCfg {
    pub passes: Vec<usize>,
    pub overlap: f64,
    pub final_iterations: usize,
    pub median_threshold: f64,
}

/// FTTC settings: the Fiji plugin's regularisation (L = lambda_fiji^2, SI units).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FttcCfg {
    pub lambda_fiji: f64,
}

/// BISM settings for datasets that bring tractions (figure 3).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BismCfg {
    /// A positive number (with l in um), "map" or "lcurve".
    pub lambda: String,
    /// Stress-free edges in the prior (sigma . n = 0 on the window boundary).
    pub free_edges: bool,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Analysis {
    pub stationarity: StationarityCfg,
    pub pressure: PressureCfg,
    pub gr: GrCfg,
    pub sq: SqCfg,
    pub wincorr: WincorrCfg,
    pub experiment: ExperimentCfg,
    pub bism: BismCfg,
    pub piv: PivCfg,
    pub fttc: FttcCfg,
}

/// What a panel shows (decides its stages and its renderer).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum PanelKind {
    PressureMap,
    Gr,
    Sq,
    Wincorr,
    GlobalDensitySpeed,
    CoarseMaps,
    ExpWincorr,
    BismPressureMap,
    ExpGr,
    /// A speed-accuracy study (`[studies]`), not a paper panel.
    Study,
    /// A sweep over activity and packing (`[sweeps]`), beyond the paper.
    Sweep,
    /// The drifting observables of a scenario's runs against time, from every start, with the
    /// stationary part marked (not a paper panel: the evidence behind every verdict).
    Drift,
}

impl PanelKind {
    /// Panels computed from simulations (they name a scenario).
    pub fn is_simulation(&self) -> bool {
        matches!(self, PanelKind::PressureMap | PanelKind::Gr | PanelKind::Sq | PanelKind::Wincorr | PanelKind::Drift)
    }
}

/// Whether `panel` is a lettered panel of figure `fig` (`fig4b` of `fig4`).
pub fn is_panel_of(panel: &str, fig: &str) -> bool {
    panel.len() == fig.len() + 1 && panel.starts_with(fig) && panel.as_bytes()[fig.len()].is_ascii_lowercase()
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Panel {
    pub kind: PanelKind,
    /// Simulation scenario (simulation panels).
    pub scenario: Option<String>,
    /// Experimental dataset (experiment panels).
    pub dataset: Option<String>,
    /// Box sizes for the S(q) panel (one curve each).
    pub sizes: Option<Vec<usize>>,
    #[serde(default)]
    pub numerics: NumericsOverride,
    /// Which map a coarse-maps panel shows: density, speed, density_percentile, speed_percentile.
    pub map: Option<String>,
    /// Another panel of the same kind drawn in grey behind this one (a fig. 5 condition over
    /// the base case of fig. 4).
    #[serde(default)]
    pub compare: Option<String>,
    pub caption: String,
}

/// What a claim's verdict is computed from: one number per replicate run (per window for
/// `r_all`), read from a panel's replicate sets (stationary frames only).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Statistic {
    /// r(d) at the trusted window nearest `d` (cell diameters) of a wincorr panel.
    RAt { panel: String, d: f64 },
    /// r(d) at the largest trusted window of a wincorr panel.
    RLargest { panel: String },
    /// r(d) at every trusted window of a wincorr panel (one entry per window).
    RAll { panel: String },
    /// The + -> - crossover of each replicate's r(d) (none: no sign change in range).
    Crossover { panel: String },
    /// The sign of r at the edges of a band [lo, hi] (cell diameters): r > 0 at the smallest
    /// trusted window >= lo and r < 0 at the largest <= hi put a single sign change inside the
    /// band; r < 0 at a window <= lo or r > 0 at one >= hi puts it outside. Runs without a sign
    /// change count (they are not dropped).
    CrossoverBand { panel: String, lo: f64, hi: f64 },
    /// Segregation length of g_cross: first upward crossing of 1 beyond r_excl, in `unit`.
    Segregation {
        panel: String,
        #[serde(default)]
        unit: LengthUnit,
    },
    /// Position of the maximum of g_cross beyond r_excl from a least-squares parabola over
    /// +- `half_width` (cell diameters) around the maximum of its running mean over as many
    /// bins, in `unit`.
    GCrossMax {
        panel: String,
        half_width: f64,
        #[serde(default)]
        unit: LengthUnit,
    },
    /// Depletion of g_cross against g_all: mean of g_cross / g_all - 1 over the bins with
    /// centres in [lo, hi] (cell diameters). Shuffled labels give 0 in expectation.
    Depletion { panel: String, lo: f64, hi: f64 },
    /// Segregation length minus crossover, per replicate (the two panels share their runs).
    SegregationMinusCrossover { gr_panel: String, wincorr_panel: String },
    /// Low-q S(q) of the largest box: S at the maximum of the mean curve (beyond the unresolved
    /// bins, above the split wavelength) minus the smallest S at lower q, relative to S there,
    /// per replicate (> 0: S falls towards q -> 0, a peak). Fails its calibration (a flat S(q)
    /// passes it about half the time); kept for the record of a revised claim.
    SqPeakContrast { panel: String },
    /// Wavelength (D) of that maximum, per replicate (the argmax of each run).
    SqPeakWavelength { panel: String },
    /// ln of the mean S(q) over the bins whose wavelength lies in `peak` (cell diameters)
    /// minus the largest ln mean S over the `flanks` bands, per replicate of the largest box:
    /// > 0 is a maximum inside `peak`. Bands fixed in advance, none chosen from the data.
    SqBandContrast { panel: String, peak: [f64; 2], flanks: Vec<[f64; 2]> },
    /// Wavelength (D) of the S(q) maximum of the largest box from a least-squares parabola in
    /// ln q of ln S over the bins within a factor `window` (> 1) in q of the maximum of the mean
    /// ln S of all runs (beyond the unresolved bins, above the split wavelength); the windows
    /// `window` ^ (3/4) and `window` ^ (4/3) give its systematic. (A peak symmetric in ln q, as
    /// a wavelength peak is, gives a vertex without the bias a parabola in q has.) `centre`
    /// says where the window sits: on that maximum's bin, or (`vertex`) on the vertex of the
    /// same fit to the pooled mean ln S, iterated, so that it is symmetric about the peak
    /// even when the peak falls between bins.
    SqPeakFit {
        panel: String,
        window: f64,
        #[serde(default)]
        centre: FitCentre,
    },
    /// The ratio of two statistics' means, `num / (factor * den)`, with the delta method's
    /// standard error (the runs behind the two need not be the same).
    Ratio { num: Box<Statistic>, den: Box<Statistic>, factor: f64 },
    /// A key number of an experimental panel (one field of view: no replicates).
    ExpKeyNumber { panel: String, quantity: String },
}

/// Where the S(q) fit window of `sq_peak_fit` is centred.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FitCentre {
    /// the bin of the pooled mean ln S's maximum
    #[default]
    MaxBin,
    /// the vertex of the parabola through the pooled mean ln S, iterated to a fixed point
    Vertex,
}

/// The length unit of a simulated length statistic. `D`: the relaxed diameter 2R (16 lattice
/// units); `area_spacing`: the measured cell spacing 2 sqrt(L^2 / (N pi)) (a disk of the area
/// per cell); `gall_peak`: the first peak of g_all (the nearest-neighbour distance).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum LengthUnit {
    #[default]
    D,
    AreaSpacing,
    GallPeak,
}

impl LengthUnit {
    pub fn label(&self) -> &'static str {
        match self {
            LengthUnit::D => "D = 2R",
            LengthUnit::AreaSpacing => "measured cell spacing (area per cell)",
            LengthUnit::GallPeak => "nearest-neighbour distance (first peak of g_all)",
        }
    }
}

impl Statistic {
    /// What a figure's verdict mark prints before the paper's value: the symbol, or nothing
    /// where the verdict row's paper value names it (a crossover band's `r(5 D) < 0 ...`).
    pub fn mark_symbol(&self) -> String {
        match self {
            Statistic::CrossoverBand { .. } => String::new(),
            s => s.symbol(),
        }
    }
    /// Its symbol as figures and tables print it (`r(1 D)`, `d*`, `seg. length`).
    pub fn symbol(&self) -> String {
        match self {
            Statistic::RAt { d, .. } => format!("r({d} D)"),
            Statistic::RLargest { .. } => "r(largest d)".into(),
            Statistic::RAll { .. } => "r(d)".into(),
            Statistic::Crossover { .. } => "d*".into(),
            Statistic::CrossoverBand { .. } => "r at the band's edges".into(),
            Statistic::Segregation { .. } => "seg. length".into(),
            Statistic::GCrossMax { .. } => "cross g(r) max".into(),
            Statistic::Depletion { .. } => "cross g(r) / g(r) − 1".into(),
            Statistic::SegregationMinusCrossover { .. } => "seg. length − d*".into(),
            Statistic::SqPeakContrast { .. } => "S(q) low-q peak".into(),
            Statistic::SqPeakWavelength { .. } => "S(q) low-q λ".into(),
            Statistic::SqBandContrast { peak, .. } => format!("S(q) at λ = {}-{} D", peak[0], peak[1]),
            Statistic::SqPeakFit { .. } => "S(q) peak λ".into(),
            Statistic::Ratio { num, den, .. } => format!("{} / {}", num.symbol(), den.symbol()),
            Statistic::ExpKeyNumber { quantity, .. } => match quantity.as_str() {
                "crossover_d" => "d*".into(),
                "segregation_length" => "seg. length".into(),
                q => q.replace('_', " "),
            },
        }
    }
    /// Each panel it reads, with the panel kinds that hold what it reads there.
    pub fn panel_kinds(&self) -> Vec<(&str, &'static [PanelKind])> {
        const WIN: &[PanelKind] = &[PanelKind::Wincorr];
        const GR: &[PanelKind] = &[PanelKind::Gr];
        const SQ: &[PanelKind] = &[PanelKind::Sq];
        const EXP: &[PanelKind] = &[
            PanelKind::GlobalDensitySpeed,
            PanelKind::CoarseMaps,
            PanelKind::ExpWincorr,
            PanelKind::BismPressureMap,
            PanelKind::ExpGr,
        ];
        match self {
            Statistic::RAt { panel, .. }
            | Statistic::RLargest { panel }
            | Statistic::RAll { panel }
            | Statistic::Crossover { panel }
            | Statistic::CrossoverBand { panel, .. } => vec![(panel, WIN)],
            Statistic::Segregation { panel, .. }
            | Statistic::GCrossMax { panel, .. }
            | Statistic::Depletion { panel, .. } => {
                vec![(panel, GR)]
            }
            Statistic::SqPeakContrast { panel }
            | Statistic::SqPeakWavelength { panel }
            | Statistic::SqBandContrast { panel, .. }
            | Statistic::SqPeakFit { panel, .. } => vec![(panel, SQ)],
            Statistic::ExpKeyNumber { panel, .. } => vec![(panel, EXP)],
            Statistic::SegregationMinusCrossover { gr_panel, wincorr_panel } => {
                vec![(gr_panel, GR), (wincorr_panel, WIN)]
            }
            Statistic::Ratio { num, den, .. } => {
                let mut v = num.panel_kinds();
                v.extend(den.panel_kinds());
                v
            }
        }
    }
    /// The panels it reads.
    pub fn panels(&self) -> Vec<&str> {
        match self {
            Statistic::RAt { panel, .. }
            | Statistic::RLargest { panel }
            | Statistic::RAll { panel }
            | Statistic::Crossover { panel }
            | Statistic::CrossoverBand { panel, .. }
            | Statistic::Segregation { panel, .. }
            | Statistic::GCrossMax { panel, .. }
            | Statistic::Depletion { panel, .. }
            | Statistic::SqPeakContrast { panel }
            | Statistic::SqPeakWavelength { panel }
            | Statistic::SqBandContrast { panel, .. }
            | Statistic::SqPeakFit { panel, .. }
            | Statistic::ExpKeyNumber { panel, .. } => vec![panel],
            Statistic::SegregationMinusCrossover { gr_panel, wincorr_panel } => vec![gr_panel, wincorr_panel],
            Statistic::Ratio { num, den, .. } => {
                let mut v = num.panels();
                v.extend(den.panels());
                v
            }
        }
    }
    /// Whether it reads the box-scale modes (S(q) at low q): such a statistic needs the runs'
    /// box-scale stationarity, the others only the local one.
    pub fn box_scale(&self) -> bool {
        match self {
            Statistic::SqPeakContrast { .. }
            | Statistic::SqPeakWavelength { .. }
            | Statistic::SqBandContrast { .. }
            | Statistic::SqPeakFit { .. } => true,
            Statistic::Ratio { num, den, .. } => num.box_scale() || den.box_scale(),
            _ => false,
        }
    }
}

/// How a claim is decided (analysis::verdict).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ClaimRule {
    /// > 0 (interval above zero).
    Positive,
    /// < 0.
    Negative,
    /// Every entry (window) > 0; contradicted by any entry significantly < 0 (Bonferroni over
    /// the windows).
    AllPositive,
    /// paper +- tolerance (the interval inside the band; contradicted when outside it).
    Near,
    /// No entry below `paper - tolerance` significantly negative, and (to reproduce) one at or
    /// beyond it significantly negative: suppression only at large windows.
    NegativeOnlyBeyond,
    /// The statistic drops to no significant positive value and below `versus` (Welch).
    Eliminates,
    /// Larger than `versus` (Welch), or absent (beyond the range) in every replicate.
    GreaterOrNone,
    /// Exists in every replicate, inside the searched range. Fails its calibration (shuffled
    /// labels pass it); kept for the record of a revised claim.
    Finite,
    /// A `crossover_band` statistic: a single sign change inside the band.
    SignChangeWithin,
}

/// A statistic or rule replaced after its data were seen: the old one is still evaluated and
/// shown beside the new verdict, never dropped.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Revision {
    pub statistic: Statistic,
    pub rule: ClaimRule,
    /// Why it was replaced (its calibration, its definition).
    pub why: String,
}

/// A defensible other definition or unit of a claim's statistic, decided by the same rule: a
/// claim whose verdict differs between them is reported with both, not as a verdict.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Alternative {
    pub label: String,
    pub statistic: Statistic,
    /// The paper's words it rests on.
    pub definition: String,
}

/// One claim of the paper with the statistic and rule that decide it (`episcale check`).
/// Everything a verdict rests on is declared here, before the data: the statistic and its
/// definition, the unit, the null, the tolerance with its reason, the level, and the margin
/// within which the two starts count as one state.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Claim {
    /// The paper's figure (e.g. "4D").
    pub figure: String,
    /// The claim in words.
    pub text: String,
    /// Where in the paper it is stated.
    pub source: String,
    pub statistic: Statistic,
    /// What the statistic measures, quoting the paper's words it rests on.
    pub definition: String,
    pub rule: ClaimRule,
    pub paper: Option<f64>,
    pub tolerance: Option<f64>,
    /// Why the tolerance is what it is (required with a tolerance).
    #[serde(default)]
    pub tolerance_reason: Option<String>,
    /// The null hypothesis the rule tests against, in words.
    pub null: String,
    /// Two-sided level of the intervals (0.05: 95 %).
    pub level: f64,
    /// Equivalence margin (the statistic's unit) within which two starts' means count as one
    /// stationary state (TOST at 5 %); required for simulated statistics.
    #[serde(default)]
    pub starts_margin: Option<f64>,
    /// Why the margin is what it is (required with a margin).
    #[serde(default)]
    pub starts_margin_reason: Option<String>,
    /// The comparison statistic of `eliminates` / `greater_or_none`.
    pub versus: Option<Statistic>,
    /// Claims that must be reproduced before this one can be decided (a crossover needs a
    /// significant sign change on both sides).
    #[serde(default)]
    pub requires: Vec<String>,
    pub unit: String,
    /// Other defensible definitions or units, decided by the same rule.
    #[serde(default)]
    pub alternatives: Vec<Alternative>,
    /// Statistics this claim used before, with why they were replaced.
    #[serde(default)]
    pub revisions: Vec<Revision>,
}

impl Claim {
    /// Every panel the claim reads (its alternatives' and revisions' included).
    pub fn panels(&self) -> Vec<&str> {
        let mut v = self.statistic.panels();
        if let Some(s) = &self.versus {
            v.extend(s.panels());
        }
        for a in &self.alternatives {
            v.extend(a.statistic.panels());
        }
        for r in &self.revisions {
            v.extend(r.statistic.panels());
        }
        v.sort();
        v.dedup();
        v
    }
}

/// One experimental dataset (files relative to paper.toml's folder).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Dataset {
    pub description: String,
    pub licence: String,
    pub files: BTreeMap<String, String>,
    #[serde(default)]
    pub units: BTreeMap<String, f64>,
}

/// A speed-accuracy sweep of one numerics key (target `study-<name>`).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct StudyCfg {
    pub scenario: String,
    /// One of `dt`, `box`, `margin`, `t_end`, `sample_every` (a key of [numerics]), or `seeds`
    /// (values = how many of numerics.seeds each setting averages).
    pub param: StudyParam,
    pub values: Vec<f64>,
    /// The setting every other is compared with (one of `values`): declared, not picked by
    /// measured cost, so the study is a function of paper.toml alone.
    pub reference: f64,
    #[serde(default)]
    pub numerics: NumericsOverride,
    /// Windows (cell diameters) at which r(d) is compared.
    pub d_small: f64,
    pub d_large: f64,
}

/// A sweep over the model plane (target `sweep-<name>`): every (zeta, packing) point runs
/// `numerics.seeds` independent runs like a panel's replicates (same stationarity rule, same
/// analyses), and the sweep tests a relation between their key numbers.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SweepCfg {
    pub scenario: String,
    /// Activities (model.zeta) of the grid.
    pub zeta: Vec<f64>,
    /// Packing fractions of the grid.
    pub packing: Vec<f64>,
    /// Patch margin per packing value (same length as `packing`); empty: numerics.margin.
    #[serde(default)]
    pub margin: Vec<usize>,
    /// Time step per activity value (same length as `zeta`); empty: numerics.dt. The explicit
    /// scheme's stable step shrinks as the activity grows.
    #[serde(default)]
    pub dt: Vec<f64>,
    #[serde(default)]
    pub numerics: NumericsOverride,
    /// Text of what the sweep tests (report and README).
    pub description: String,
    /// Scenarios marked on the sweep's plane at their own activity and packing (where the
    /// grid holds them).
    pub paper_points: Vec<String>,
    /// Cells with fewer phase-field nodes than this are left out of the mean shape index.
    pub min_area: usize,
}

/// The numerics of a sweep's point (zeta `i`, packing `j`): its packing, margin and dt on `base`.
pub fn sweep_numerics(base: &Numerics, sw: &SweepCfg, i: usize, j: usize) -> Numerics {
    let mut n = base.clone();
    n.packing = sw.packing[j];
    if let Some(&m) = sw.margin.get(j) {
        n.margin = m;
    }
    if let Some(&dt) = sw.dt.get(i) {
        n.dt = dt;
    }
    n
}

/// The numerics key a study varies.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum StudyParam {
    Dt,
    Box,
    Margin,
    TEnd,
    SampleEvery,
    /// How many of numerics.seeds a setting averages (the runs are shared).
    Seeds,
}

impl StudyParam {
    /// The key's name in [numerics].
    pub fn name(self) -> &'static str {
        match self {
            StudyParam::Dt => "dt",
            StudyParam::Box => "box",
            StudyParam::Margin => "margin",
            StudyParam::TEnd => "t_end",
            StudyParam::SampleEvery => "sample_every",
            StudyParam::Seeds => "seeds",
        }
    }

    /// The value this key has in `n` (`Seeds`: how many seeds).
    pub fn value_of(self, n: &Numerics) -> f64 {
        match self {
            StudyParam::Dt => n.dt,
            StudyParam::Box => n.box_size as f64,
            StudyParam::Margin => n.margin as f64,
            StudyParam::TEnd => n.t_end,
            StudyParam::SampleEvery => n.sample_every,
            StudyParam::Seeds => n.seeds.len() as f64,
        }
    }

    /// The numerics of one setting (`Seeds` leaves them as they are: the setting picks runs).
    pub fn apply(self, base: &Numerics, v: f64) -> Numerics {
        let mut n = base.clone();
        match self {
            StudyParam::Dt => n.dt = v,
            StudyParam::Box => n.box_size = v as usize,
            StudyParam::Margin => n.margin = v as usize,
            StudyParam::TEnd => n.t_end = v,
            StudyParam::SampleEvery => n.sample_every = v,
            StudyParam::Seeds => {}
        }
        n
    }
}

pub use crate::pipeline::slurm::{SlurmCfg, SlurmResources};

/// The stage kinds `slurm.batch` and `slurm.resources` may name, as an error lists them.
fn stage_kinds() -> String {
    crate::pipeline::StageId::ALL.iter().map(|id| format!("`{id}`")).collect::<Vec<_>>().join(", ")
}

/// The decision campaign (`episcale decide`): Stein's two-stage design, declared before its
/// runs (`analysis::twostage`).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DecideCfg {
    /// Active run time of every campaign run (both stages).
    pub t_end: f64,
    /// Runs per start in stage 1.
    pub pilot_runs: usize,
    /// First seed of stage 1 and of stage 2 (runs count up from each, up to max_runs x 10);
    /// the ranges may not meet each other or the seeds of the preset that `decide` starts from.
    pub seeds: [u64; 2],
    /// Power at the declared effect.
    pub power: f64,
    /// Stationary runs per claim and start beyond which the claim stays open (a cluster's).
    pub max_runs: usize,
    /// The claims the campaign decides, in the order the budget serves them; each a sign
    /// (`positive`, `negative`) or `near` claim of one statistic.
    pub claims: Vec<String>,
    /// The effect each sign claim is powered against (the statistic's unit); `near` claims
    /// power against their tolerance.
    #[serde(default)]
    pub effects: BTreeMap<String, f64>,
    /// Why each effect is what it is.
    #[serde(default)]
    pub effect_reasons: BTreeMap<String, String>,
}

impl DecideCfg {
    /// How many seeds each stage's range holds: max_runs x 10 (stage 2 asks for more runs when
    /// stage 1 lost some to the stationarity test).
    pub fn seed_span(&self) -> u64 {
        (self.max_runs * 10) as u64
    }
}

/// The lifetime of the box-scale density modes against the box (`episcale relaxation`):
/// runs from one start at several boxes, each run's shell powers fitted by an exponential
/// decay, the exponent of tau ~ L^z tested against `null_exponent`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RelaxationCfg {
    /// The scenario whose runs are measured.
    pub scenario: String,
    /// The start whose excess relaxes (`random`: over-fluctuating at t = 0).
    pub start: crate::model::init::Placement,
    /// Box sides L (lattice units), at least two different.
    pub boxes: Vec<usize>,
    /// Runs per box (seeds count up from `first_seed`).
    pub runs: Vec<usize>,
    pub first_seed: u64,
    /// Active run time of every run.
    pub t_end: f64,
    /// Shells |n|^2 of q = 2 pi n / L measured (1: the box's lowest q); each a sum of two squares.
    pub shells: Vec<i64>,
    /// The exponent of the null (diffusive relaxation: 2).
    pub null_exponent: f64,
    /// Why the null is what it is.
    pub null_reason: String,
}

/// The starts compared at one box (`episcale bracket`, `[bracket]`): their density mode powers
/// against time, and when each pair of bracketing starts agrees.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BracketCfg {
    pub scenario: String,
    #[serde(rename = "box")]
    pub box_size: usize,
    pub seeds: Vec<u64>,
    /// The starts, each with its active run time (`t_end`, one per start).
    pub starts: Vec<crate::model::init::Placement>,
    pub t_end: Vec<f64>,
    /// Shells |n|^2 of q = 2 pi n / L.
    pub shells: Vec<i64>,
    /// Block length (tau) of the mode powers' block means.
    pub block: f64,
    /// Two starts agree on a shell from the first block after which every block mean's ratio
    /// stays within this factor.
    pub agree_factor: f64,
    pub agree_reason: String,
}

/// The whole validated configuration for one preset.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Config {
    pub default_preset: String,
    pub cache_dir: String,
    pub figures_dir: String,
    pub model: Model,
    pub numerics: Numerics,
    pub scenarios: BTreeMap<String, Scenario>,
    pub analysis: Analysis,
    pub panels: BTreeMap<String, Panel>,
    #[serde(default)]
    pub datasets: BTreeMap<String, Dataset>,
    #[serde(default)]
    pub claims: BTreeMap<String, Claim>,
    #[serde(default)]
    pub studies: BTreeMap<String, StudyCfg>,
    #[serde(default)]
    pub sweeps: BTreeMap<String, SweepCfg>,
    /// The paper's own caption of each figure (`fig4`), printed beside ours by `report`.
    #[serde(default)]
    pub paper_captions: BTreeMap<String, String>,
    pub slurm: SlurmCfg,
    #[serde(default)]
    pub decide: Option<DecideCfg>,
    #[serde(default)]
    pub relaxation: Option<RelaxationCfg>,
    #[serde(default)]
    pub matched: Option<MatchedCfg>,
    #[serde(default)]
    pub bracket: Option<BracketCfg>,
    #[serde(default)]
    pub presets: BTreeMap<String, toml::Table>,
}

/// A loaded configuration: the validated values plus where they came from.
#[derive(Debug, Clone)]
pub struct Loaded {
    pub config: Config,
    pub preset: String,
    pub path: PathBuf,
    /// Folder of paper.toml; relative paths resolve against it.
    pub base_dir: PathBuf,
}

impl Loaded {
    pub fn resolve(&self, p: &str) -> PathBuf {
        let p = Path::new(p);
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            self.base_dir.join(p)
        }
    }
}

fn deep_merge(base: &mut toml::Table, over: &toml::Table) {
    for (k, v) in over {
        match (base.get_mut(k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => deep_merge(b, o),
            _ => {
                base.insert(k.clone(), v.clone());
            }
        }
    }
}

/// Parse `key=value`; the value is read as TOML (so `0.05`, `[1,2]`, `true`), else a string.
pub fn parse_set(s: &str) -> Result<(String, toml::Value)> {
    let (k, v) = s.split_once('=').ok_or_else(|| anyhow!("error in --set `{s}`: expected key=value, found no `=`"))?;
    let k = k.trim();
    if k.is_empty() {
        bail!("error in --set `{s}`: expected a dotted key before `=`, found nothing");
    }
    let doc = format!("v = {}", v.trim());
    let value = match doc.parse::<toml::Table>() {
        Ok(t) => t.get("v").cloned().unwrap(),
        Err(_) => toml::Value::String(v.trim().to_string()),
    };
    Ok((k.to_string(), value))
}

fn set_dotted(t: &mut toml::Table, key: &str, v: toml::Value) -> Result<()> {
    let parts: Vec<&str> = key.split('.').collect();
    let mut cur = t;
    for (i, p) in parts.iter().enumerate() {
        if i + 1 == parts.len() {
            cur.insert(p.to_string(), v);
            return Ok(());
        }
        let next = cur.entry(p.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
        cur = match next {
            toml::Value::Table(t) => t,
            other => bail!("error in --set {key}: `{}` is a {}, not a table", parts[..=i].join("."), other.type_str()),
        };
    }
    unreachable!()
}

/// Why a configuration was refused: the error type of this module's boundary ([`load`],
/// [`load_str`]). Every message names where (the file, the preset or the `--set`), the key,
/// what was expected and what was found.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("error reading {file}: {source}")]
    Read {
        file: String,
        #[source]
        source: std::io::Error,
    },
    /// A key that parsed but holds a value outside what it may hold.
    #[error("error in {origin}: `{key}` must be {expected}, found {found}")]
    Invalid { origin: String, key: String, expected: String, found: String },
    /// The preset asked for is not in the file.
    #[error("error in {file}: preset `{preset}` is not defined; expected one of {known}")]
    UnknownPreset { file: String, preset: String, known: String },
    /// TOML syntax, a wrong type or an unknown key (the message carries the line or the path).
    #[error("{0}")]
    Syntax(String),
}

impl Config {
    /// A scenario's numerics: `[numerics]` under the scenario's own overrides, then `over` (a
    /// panel's, a study's or a sweep's; `NumericsOverride::default()` for none). The one place
    /// the layers are resolved. Panics on an unknown scenario (validation names it first).
    pub fn numerics_of(&self, scenario: &str, over: &NumericsOverride) -> Numerics {
        self.numerics.apply(&self.scenarios[scenario].numerics).apply(over)
    }

    /// Why a claim cannot be decided in the box its panel simulates, known before any run: a
    /// `negative_only_beyond` claim reads windows of at least paper - tolerance, and a window
    /// counts only with `analysis.wincorr.min_windows` of them in a frame, so the box must be
    /// sqrt(min_windows) such windows wide.
    pub fn box_cannot_test(&self, claim: &Claim) -> Option<String> {
        let (ClaimRule::NegativeOnlyBeyond, Statistic::RAll { panel }, Some(v), Some(t)) =
            (&claim.rule, &claim.statistic, claim.paper, claim.tolerance)
        else {
            return None;
        };
        let p = self.panels.get(panel)?;
        let side = self.numerics_of(p.scenario.as_deref()?, &p.numerics).box_size as f64 / (2.0 * self.model.radius);
        let (threshold, need) = self.window_box_needed(v - t);
        (side < need)
            .then(|| format!("untestable here: {threshold} D windows need a {need:.0} D box (this one {side:.0} D)"))
    }
    /// The windows of at least `threshold` D and the box side (D) that holds
    /// `analysis.wincorr.min_windows` of them a frame.
    pub fn window_box_needed(&self, threshold: f64) -> (f64, f64) {
        (threshold, threshold * (self.analysis.wincorr.min_windows as f64).sqrt())
    }

    /// A scenario's physics: `[model]` with the scenario's activity.
    pub fn physics_of(&self, scenario: &str) -> crate::model::Physics {
        let sc = &self.scenarios[scenario];
        crate::model::Physics { zeta: sc.zeta.unwrap_or(self.model.zeta), ..self.model }
    }
}

impl ConfigError {
    /// The typed error inside an internal error, or the message as [`ConfigError::Syntax`].
    fn of(e: anyhow::Error) -> ConfigError {
        match e.downcast::<ConfigError>() {
            Ok(c) => c,
            Err(e) => ConfigError::Syntax(format!("{e:#}")),
        }
    }
}

/// Load paper.toml, apply a preset (None = the file's default) and `--set` overrides, validate.
pub fn load(path: &Path, preset: Option<&str>, sets: &[String]) -> std::result::Result<Loaded, ConfigError> {
    let text = std::fs::read_to_string(path)
        .map_err(|source| ConfigError::Read { file: path.display().to_string(), source })?;
    load_str(&text, path, preset, sets)
}

/// [`load`] of a file's text.
pub fn load_str(
    text: &str,
    path: &Path,
    preset: Option<&str>,
    sets: &[String],
) -> std::result::Result<Loaded, ConfigError> {
    load_inner(text, path, preset, sets).map_err(ConfigError::of)
}

fn load_inner(text: &str, path: &Path, preset: Option<&str>, sets: &[String]) -> Result<Loaded> {
    let file = path.display().to_string();
    // 1. The base file, typed, so its errors carry line numbers.
    let base: Config =
        resolved(toml::from_str(text).map_err(|e| anyhow!("error in {file}: {}", e.to_string().trim_end()))?);
    validate(&base, &file)?;
    let mut table: toml::Table = text.parse().map_err(|e| anyhow!("error in {file}: {e}"))?;
    let preset_name = preset.unwrap_or(&base.default_preset).to_string();
    // 2. The preset.
    let over = base.presets.get(&preset_name).ok_or_else(|| ConfigError::UnknownPreset {
        file: file.clone(),
        preset: preset_name.clone(),
        known: base.presets.keys().map(|k| format!("`{k}`")).collect::<Vec<_>>().join(", "),
    })?;
    if over.contains_key("presets") {
        bail!("error in {file}: `presets.{preset_name}` may not contain `presets`");
    }
    deep_merge(&mut table, over);
    let cfg: Config = typed(table.clone(), &format!("{file} (preset `{preset_name}`)"))?;
    validate(&cfg, &format!("{file} (preset `{preset_name}`)"))?;
    // 3. --set overrides.
    let mut cfg = cfg;
    if !sets.is_empty() {
        for s in sets {
            let (k, v) = parse_set(s)?;
            set_dotted(&mut table, &k, v)?;
        }
        let what = format!("--set {}", sets.join(" --set "));
        cfg = typed(table, &what)?;
        validate(&cfg, &what)?;
    }
    let base_dir = path.parent().map(|p| p.to_path_buf()).unwrap_or_default();
    let base_dir = if base_dir.as_os_str().is_empty() { PathBuf::from(".") } else { base_dir };
    Ok(Loaded { config: cfg, preset: preset_name, path: path.to_path_buf(), base_dir })
}

fn validate_relaxation(v: &V, c: &Config, r: &RelaxationCfg) -> Result<()> {
    v.check(
        c.scenarios.contains_key(&r.scenario),
        "relaxation.scenario",
        "a [scenarios] name",
        format!("`{}`", r.scenario),
    )?;
    let distinct: std::collections::BTreeSet<usize> = r.boxes.iter().copied().collect();
    v.check(distinct.len() >= 2, "relaxation.boxes", "at least two different box sides", format!("{:?}", r.boxes))?;
    v.check(
        r.boxes.iter().all(|b| *b >= 16),
        "relaxation.boxes",
        "box sides of at least 16",
        format!("{:?}", r.boxes),
    )?;
    v.check(
        r.runs.len() == r.boxes.len() && r.runs.iter().all(|n| *n >= 1),
        "relaxation.runs",
        &format!("{} counts of at least 1 (one per box)", r.boxes.len()),
        format!("{:?}", r.runs),
    )?;
    v.pos("relaxation.t_end", r.t_end)?;
    v.matched_declared("relaxation.start", &[r.start], c.matched.is_some())?;
    v.check(
        !r.shells.is_empty() && r.shells.iter().all(|k| sum_of_two_squares(*k)),
        "relaxation.shells",
        "sums of two squares |n|^2 >= 1 (1, 2, 4, 5, ...)",
        format!("{:?}", r.shells),
    )?;
    v.check(r.null_exponent.is_finite(), "relaxation.null_exponent", "a finite number", r.null_exponent)?;
    v.check(!r.null_reason.trim().is_empty(), "relaxation.null_reason", "why the null is what it is", "none")
}

fn sum_of_two_squares(k: i64) -> bool {
    k >= 1 && (0..=k).any(|a| (0..=k).any(|b| a * a + b * b == k))
}

fn validate_bracket(v: &V, c: &Config, b: &BracketCfg) -> Result<()> {
    v.check(
        c.scenarios.contains_key(&b.scenario),
        "bracket.scenario",
        "a [scenarios] name",
        format!("`{}`", b.scenario),
    )?;
    v.check(b.box_size >= 16, "bracket.box", "a box side of at least 16", b.box_size)?;
    let distinct: std::collections::BTreeSet<u64> = b.seeds.iter().copied().collect();
    v.check(
        !b.seeds.is_empty() && distinct.len() == b.seeds.len(),
        "bracket.seeds",
        "distinct seeds",
        format!("{:?}", b.seeds),
    )?;
    let names: std::collections::BTreeSet<&str> = b.starts.iter().map(|s| s.name()).collect();
    v.check(
        b.starts.len() >= 2 && names.len() == b.starts.len(),
        "bracket.starts",
        "at least two distinct placements",
        format!("{:?}", b.starts),
    )?;
    v.check(
        b.t_end.len() == b.starts.len() && b.t_end.iter().all(|t| t.is_finite() && *t > 0.0),
        "bracket.t_end",
        &format!("{} run times > 0 (one per start)", b.starts.len()),
        format!("{:?}", b.t_end),
    )?;
    v.matched_declared("bracket.starts", &b.starts, c.matched.is_some())?;
    v.check(
        !b.shells.is_empty() && b.shells.iter().all(|k| sum_of_two_squares(*k)),
        "bracket.shells",
        "sums of two squares |n|^2 >= 1 (1, 2, 4, 5, ...)",
        format!("{:?}", b.shells),
    )?;
    v.pos("bracket.block", b.block)?;
    v.check(
        b.agree_factor.is_finite() && b.agree_factor > 1.0,
        "bracket.agree_factor",
        "a factor > 1",
        b.agree_factor,
    )?;
    v.check(!b.agree_reason.trim().is_empty(), "bracket.agree_reason", "why the factor is what it is", "none")
}

fn validate_decide(v: &V, c: &Config, d: &DecideCfg) -> Result<()> {
    v.pos("decide.t_end", d.t_end)?;
    v.check(d.pilot_runs >= 2, "decide.pilot_runs", "at least 2 (stage 1 needs a spread)", d.pilot_runs)?;
    v.check(d.power > 0.5 && d.power < 1.0, "decide.power", "a number in (0.5, 1)", d.power)?;
    v.check(d.max_runs >= d.pilot_runs, "decide.max_runs", "at least decide.pilot_runs", d.max_runs)?;
    // the two stage ranges may not meet
    let span = d.seed_span();
    let [a, b] = d.seeds;
    let hits = |s: u64, lo: u64| s >= lo && s < lo + span;
    v.check(
        !(hits(b, a) || hits(a, b)),
        "decide.seeds",
        &format!("two first seeds at least {span} apart (decide.max_runs x 10)"),
        format!("{:?}", d.seeds),
    )?;
    for name in &d.claims {
        let Some(cl) = c.claims.get(name) else {
            return v.check(false, "decide.claims", "names of [claims] tables", format!("`{name}`"));
        };
        let key = format!("decide.claims ({name})");
        match cl.rule {
            ClaimRule::Positive | ClaimRule::Negative => {
                let e = d.effects.get(name).copied();
                v.check(
                    e.is_some_and(|e| e > 0.0 && e.is_finite()),
                    &format!("decide.effects.{name}"),
                    "a positive effect for a sign claim",
                    e.map(|e| e.to_string()).unwrap_or_else(|| "none".into()),
                )?;
                v.check(
                    d.effect_reasons.get(name).is_some_and(|r| !r.trim().is_empty()),
                    &format!("decide.effect_reasons.{name}"),
                    "why the effect is what it is",
                    "none",
                )?;
            }
            ClaimRule::Near => {}
            _ => v.check(false, &key, "a claim whose rule is positive, negative or near", format!("{:?}", cl.rule))?,
        }
        v.check(
            !matches!(
                cl.statistic,
                Statistic::ExpKeyNumber { .. }
                    | Statistic::Ratio { .. }
                    | Statistic::RAll { .. }
                    | Statistic::CrossoverBand { .. }
                    | Statistic::SqPeakFit { .. }
            ),
            &key,
            "a simulated statistic with one value per run",
            "a statistic of the experiment, a ratio, a fit over pooled runs or one of several windows",
        )?;
    }
    for k in d.effects.keys() {
        v.check(d.claims.contains(k), &format!("decide.effects.{k}"), "a claim listed in decide.claims", "another")?;
    }
    Ok(())
}

fn typed(table: toml::Table, origin: &str) -> Result<Config> {
    // no key of the file takes nan or inf: name the first one before serde turns it into a
    // null that a stage cannot read back
    fn non_finite(v: &toml::Value, at: &str) -> Option<(String, f64)> {
        match v {
            toml::Value::Float(x) if !x.is_finite() => Some((at.to_string(), *x)),
            toml::Value::Array(a) => a.iter().enumerate().find_map(|(i, x)| non_finite(x, &format!("{at}[{i}]"))),
            toml::Value::Table(t) => {
                t.iter().find_map(|(k, x)| non_finite(x, &if at.is_empty() { k.clone() } else { format!("{at}.{k}") }))
            }
            _ => None,
        }
    }
    if let Some((key, x)) = non_finite(&toml::Value::Table(table.clone()), "") {
        bail!("error in {origin}: `{key}` must be a finite number, found {x}");
    }
    serde_path_to_error::deserialize::<_, Config>(table).map(resolved).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner().to_string();
        anyhow!("error in {origin}: at `{path}`: {}", inner.trim_end())
    })
}

/// A parsed configuration with what its numerics carry from elsewhere in the file.
fn resolved(mut c: Config) -> Config {
    c.numerics.matched = c.matched.clone();
    c
}

struct V<'a> {
    origin: &'a str,
}

impl V<'_> {
    fn check(&self, ok: bool, key: &str, expected: &str, found: impl std::fmt::Display) -> Result<()> {
        if ok {
            Ok(())
        } else {
            Err(ConfigError::Invalid {
                origin: self.origin.to_string(),
                key: key.to_string(),
                expected: expected.to_string(),
                found: found.to_string(),
            }
            .into())
        }
    }
    fn pos(&self, key: &str, x: f64) -> Result<()> {
        self.check(x.is_finite() && x > 0.0, key, "a finite number > 0", x)
    }
    fn nonneg(&self, key: &str, x: f64) -> Result<()> {
        self.check(x.is_finite() && x >= 0.0, key, "a finite number >= 0", x)
    }
    /// A matched start needs the file's `[matched]` spectra.
    fn matched_declared(&self, key: &str, starts: &[crate::model::init::Placement], declared: bool) -> Result<()> {
        let matched = starts.iter().any(|s| s.is_matched());
        self.check(!matched || declared, key, "a [matched] table (the spectra) for a matched start", "none")
    }
}

/// A claim statistic's own numbers: bands ordered and positive, fit widths that fit.
fn validate_statistic(v: &V, key: &str, st: &Statistic) -> Result<()> {
    match st {
        Statistic::RAt { d, .. } => v.pos(&format!("{key}.d"), *d),
        Statistic::CrossoverBand { lo, hi, .. } | Statistic::Depletion { lo, hi, .. } => {
            v.nonneg(&format!("{key}.lo"), *lo)?;
            v.check(hi > lo, &format!("{key}.hi"), &format!("a number above lo ({lo})"), hi)
        }
        Statistic::GCrossMax { half_width, .. } => v.pos(&format!("{key}.half_width"), *half_width),
        Statistic::SqPeakFit { window, .. } => {
            v.check(window.is_finite() && *window > 1.0, &format!("{key}.window"), "a factor > 1 in q", window)
        }
        Statistic::SqBandContrast { peak, flanks, .. } => {
            v.check(
                peak[0] > 0.0 && peak[1] > peak[0],
                &format!("{key}.peak"),
                "[lo, hi] with 0 < lo < hi",
                format!("{peak:?}"),
            )?;
            v.check(!flanks.is_empty(), &format!("{key}.flanks"), "at least one band", "[]")?;
            for f in flanks {
                v.check(
                    f[0] > 0.0 && f[1] > f[0],
                    &format!("{key}.flanks"),
                    "bands [lo, hi] with 0 < lo < hi",
                    format!("{f:?}"),
                )?;
            }
            Ok(())
        }
        Statistic::Ratio { num, den, factor } => {
            v.pos(&format!("{key}.factor"), *factor)?;
            validate_statistic(v, &format!("{key}.num"), num)?;
            validate_statistic(v, &format!("{key}.den"), den)
        }
        _ => Ok(()),
    }
}

fn validate_numerics(v: &V, prefix: &str, n: &Numerics, m: &Model) -> Result<()> {
    v.check(
        (16..=1 << 20).contains(&n.box_size),
        &format!("{prefix}.box"),
        "between 16 and 1048576 lattice units",
        n.box_size,
    )?;
    v.check(
        n.packing.is_finite() && n.packing > 0.0 && n.packing <= 3.0,
        &format!("{prefix}.packing"),
        "in (0, 3]",
        n.packing,
    )?;
    v.pos(&format!("{prefix}.dt"), n.dt)?;
    let min_margin = (m.radius + m.lambda).ceil() as usize;
    v.check(
        n.margin >= min_margin,
        &format!("{prefix}.margin"),
        &format!("at least R + lambda = {min_margin}"),
        n.margin,
    )?;
    v.check(
        2 * n.margin + 1 <= n.box_size,
        &format!("{prefix}.margin"),
        &format!("such that the patch (2 margin + 1) fits in the box ({})", n.box_size),
        n.margin,
    )?;
    v.nonneg(&format!("{prefix}.relax"), n.relax)?;
    v.nonneg(&format!("{prefix}.t_end"), n.t_end)?;
    v.pos(&format!("{prefix}.sample_every"), n.sample_every)?;
    v.nonneg(&format!("{prefix}.field_every"), n.field_every)?;
    // a run must step at least once per sample and sample at least twice (t = 0 and later)
    v.check(
        n.dt <= n.sample_every,
        &format!("{prefix}.dt"),
        &format!("at most sample_every ({}): a sample needs a step", n.sample_every),
        n.dt,
    )?;
    v.check(
        n.t_end >= n.sample_every,
        &format!("{prefix}.t_end"),
        &format!("at least sample_every ({}): a run needs two samples", n.sample_every),
        n.t_end,
    )?;
    v.check(!n.seeds.is_empty(), &format!("{prefix}.seeds"), "a non-empty list", "[]")?;
    let mut seen = std::collections::BTreeSet::new();
    v.check(
        n.seeds.iter().all(|s| seen.insert(*s)),
        &format!("{prefix}.seeds"),
        "a list of distinct seeds",
        format!("{:?}", n.seeds),
    )?;
    v.check(
        !n.starts.is_empty() && n.starts.len() <= 2 && (n.starts.len() == 1 || n.starts[0] != n.starts[1]),
        &format!("{prefix}.starts"),
        "one or two distinct placements (\"lattice\", \"random\", \"matched_below\", \"matched_above\")",
        format!("{:?}", n.starts),
    )?;
    v.matched_declared(&format!("{prefix}.starts"), &n.starts, n.matched.is_some())?;
    v.check(n.n_cells(m.radius) >= 1, &format!("{prefix}.packing"), "large enough for one cell", n.packing)?;
    Ok(())
}

/// Semantic validation (ranges, cross-references).
/// The file roles a dataset may name, and its units (`[datasets.X]`).
pub const DATASET_FILES: [&str; 10] = [
    "edges",
    "spots",
    "trackmate_xml",
    "grid_statistics",
    "traction_txt",
    "traction_tx",
    "traction_ty",
    "bead_a",
    "bead_b",
    "stress_iso",
];
pub const DATASET_UNITS: [&str; 9] = [
    "cell_diameter_um",
    "width_um",
    "height_um",
    "um_per_px",
    "s_per_frame",
    "spacing_um",
    "frames",
    "young_pa",
    "poisson",
];

/// A name that becomes a file name, a DOT node and an HTML id: letters, digits, `_` and `-`.
fn valid_name(n: &str) -> bool {
    !n.is_empty() && n.len() <= 64 && n.chars().all(|ch| ch.is_ascii_alphanumeric() || ch == '_' || ch == '-')
}

fn validate_names(v: &V, c: &Config) -> Result<()> {
    let tables: [(&str, Vec<&String>); 7] = [
        ("scenarios", c.scenarios.keys().collect()),
        ("panels", c.panels.keys().collect()),
        ("datasets", c.datasets.keys().collect()),
        ("claims", c.claims.keys().collect()),
        ("studies", c.studies.keys().collect()),
        ("sweeps", c.sweeps.keys().collect()),
        ("presets", c.presets.keys().collect()),
    ];
    for (table, names) in tables {
        for n in names {
            v.check(
                valid_name(n),
                &format!("{table}.{n}"),
                "a name of letters, digits, `_` and `-` (at most 64)",
                format!("`{n}`"),
            )?;
        }
    }
    v.check(valid_name(&c.default_preset), "default_preset", "a preset name", format!("`{}`", c.default_preset))?;
    for (name, d) in &c.datasets {
        for role in d.files.keys() {
            v.check(
                DATASET_FILES.contains(&role.as_str()),
                &format!("datasets.{name}.files.{role}"),
                &format!("one of {}", DATASET_FILES.join(", ")),
                format!("`{role}`"),
            )?;
        }
        for (u, x) in &d.units {
            let key = format!("datasets.{name}.units.{u}");
            v.check(
                DATASET_UNITS.contains(&u.as_str()),
                &key,
                &format!("one of {}", DATASET_UNITS.join(", ")),
                format!("`{u}`"),
            )?;
            match u.as_str() {
                "poisson" => {
                    v.check(x.is_finite() && *x > -1.0 && *x <= 0.5, &key, "a Poisson ratio in (-1, 0.5]", x)?
                }
                "frames" => v.check(
                    x.is_finite() && *x >= 1.0 && x.fract() == 0.0 && *x <= 1e6,
                    &key,
                    "a whole number of frames >= 1",
                    x,
                )?,
                _ => v.pos(&key, *x)?,
            }
        }
    }
    Ok(())
}

pub fn validate(c: &Config, origin: &str) -> Result<()> {
    let v = V { origin };
    validate_names(&v, c)?;
    let m = &c.model;
    v.pos("model.radius", m.radius)?;
    v.pos("model.lambda", m.lambda)?;
    v.nonneg("model.gamma", m.gamma)?;
    v.nonneg("model.mu", m.mu)?;
    v.nonneg("model.kappa", m.kappa)?;
    v.nonneg("model.omega", m.omega)?;
    v.check(m.zeta.is_finite(), "model.zeta", "finite", m.zeta)?;
    v.pos("model.xi", m.xi)?;
    validate_numerics(&v, "numerics", &c.numerics, m)?;
    if let Some(mc) = &c.matched {
        v.pos("matched.q_ref_per_d", mc.q_ref_per_d)?;
        for (k, d) in [("below", mc.below), ("above", mc.above)] {
            v.pos(&format!("matched.{k}.s_ref"), d.s_ref)?;
            v.check(d.exponent.is_finite(), &format!("matched.{k}.exponent"), "a finite number", d.exponent)?;
        }
        v.check(
            mc.below.s_ref <= mc.above.s_ref,
            "matched.below.s_ref",
            &format!("at most matched.above.s_ref = {} (below is the band's lower edge at q_ref)", mc.above.s_ref),
            mc.below.s_ref,
        )?;
        v.check(!mc.reason.trim().is_empty(), "matched.reason", "where the spectra come from", "none")?;
    }
    for (name, s) in &c.scenarios {
        if let Some(z) = s.zeta {
            v.check(z.is_finite(), &format!("scenarios.{name}.zeta"), "finite", z)?;
        }
        let n = c.numerics.apply(&s.numerics);
        validate_numerics(&v, &format!("scenarios.{name}.numerics"), &n, m)?;
        // a stationary part that starts after the run ends would be clamped to its last frame
        v.check(
            c.analysis.stationarity.t_min < n.t_end,
            "analysis.stationarity.t_min",
            &format!("a time before the end of the runs (scenario `{name}`: t_end = {})", n.t_end),
            c.analysis.stationarity.t_min,
        )?;
    }
    let a = &c.analysis;
    for (k, x) in [("high_fraction", a.pressure.high_fraction), ("low_fraction", a.pressure.low_fraction)] {
        v.check(x > 0.0 && x <= 0.5, &format!("analysis.pressure.{k}"), "in (0, 0.5]", x)?;
    }
    if let Err(e) = a.bism.lambda.parse::<crate::experiment::bism::LambdaChoice>() {
        bail!("error in {origin}: `analysis.bism.lambda` must be {e}");
    }
    v.check(
        !a.piv.passes.is_empty() && a.piv.passes.iter().all(|w| *w >= 8 && w % 2 == 0),
        "analysis.piv.passes",
        "a non-empty list of even window sizes >= 8 px",
        format!("{:?}", a.piv.passes),
    )?;
    v.check((0.0..0.95).contains(&a.piv.overlap), "analysis.piv.overlap", "a fraction in [0, 0.95)", a.piv.overlap)?;
    v.check(a.piv.final_iterations >= 1, "analysis.piv.final_iterations", "at least 1", a.piv.final_iterations)?;
    v.pos("analysis.piv.median_threshold", a.piv.median_threshold)?;
    v.nonneg("analysis.fttc.lambda_fiji", a.fttc.lambda_fiji)?;
    let e = &a.experiment;
    v.nonneg("analysis.experiment.edge_margin", e.edge_margin)?;
    v.check(
        !e.windows.is_empty()
            && e.windows.iter().all(|w| w.is_finite() && *w > 0.0)
            && e.windows.windows(2).all(|w| w[0] < w[1]),
        "analysis.experiment.windows",
        "a non-empty list of window sides > 0 (cell diameters), increasing, each once",
        format!("{:?}", e.windows),
    )?;
    v.pos("analysis.experiment.map_window", e.map_window)?;
    v.check(e.density_bins >= 2, "analysis.experiment.density_bins", "at least 2", e.density_bins)?;
    v.pos("analysis.experiment.gr_dr", e.gr_dr)?;
    v.check(
        e.gr_r_max.is_finite() && e.gr_r_max > e.gr_dr,
        "analysis.experiment.gr_r_max",
        &format!("> analysis.experiment.gr_dr ({})", e.gr_dr),
        e.gr_r_max,
    )?;
    v.check(a.gr.min_cells >= 1, "analysis.gr.min_cells", "at least 1", a.gr.min_cells)?;
    v.check(
        a.wincorr.min_windows >= 2,
        "analysis.wincorr.min_windows",
        "at least 2 (a correlation)",
        a.wincorr.min_windows,
    )?;
    v.nonneg("analysis.stationarity.t_min", a.stationarity.t_min)?;
    v.pos("analysis.stationarity.block", a.stationarity.block)?;
    v.pos("analysis.stationarity.d_small", a.stationarity.d_small)?;
    v.pos("analysis.stationarity.d_large", a.stationarity.d_large)?;
    v.pos("analysis.gr.dr", a.gr.dr)?;
    v.check(a.gr.r_max > a.gr.dr, "analysis.gr.r_max", &format!("> analysis.gr.dr ({})", a.gr.dr), a.gr.r_max)?;
    v.nonneg("analysis.gr.r_excl", a.gr.r_excl)?;
    v.pos("analysis.sq.split_diameters", a.sq.split_diameters)?;
    v.pos("analysis.wincorr.d_min", a.wincorr.d_min)?;
    v.check(
        a.wincorr.d_max >= a.wincorr.d_min,
        "analysis.wincorr.d_max",
        &format!(">= analysis.wincorr.d_min ({})", a.wincorr.d_min),
        a.wincorr.d_max,
    )?;
    if let Some(sl) = &a.wincorr.sliding {
        v.pos("analysis.wincorr.sliding.stride", sl.stride)?;
        v.check(!sl.sizes.is_empty(), "analysis.wincorr.sliding.sizes", "at least one window side", "[]")?;
        let mut last = 0.0;
        for &d in &sl.sizes {
            let m = d / sl.stride;
            v.check(
                d > last && d.is_finite() && (m - m.round()).abs() < 1e-9,
                "analysis.wincorr.sliding.sizes",
                &format!("increasing positive multiples of the stride ({})", sl.stride),
                d,
            )?;
            last = d;
        }
    }
    for fig in c.paper_captions.keys() {
        let has_panels = c.panels.keys().any(|p| is_panel_of(p, fig));
        v.check(
            has_panels,
            &format!("paper_captions.{fig}"),
            "a figure with panels (`fig4` for panels fig4a, fig4b, ...)",
            format!("`{fig}`"),
        )?;
    }
    for (name, p) in &c.panels {
        let key = format!("panels.{name}");
        let sim = p.kind.is_simulation();
        if sim {
            let s = p.scenario.as_deref().ok_or_else(|| {
                anyhow!(
                    "error in {origin}: `{key}.scenario` must name a scenario for a simulation panel, found nothing"
                )
            })?;
            let sc = c.scenarios.get(s);
            v.check(
                sc.is_some(),
                &format!("{key}.scenario"),
                &format!("one of {}", c.scenarios.keys().map(|k| format!("`{k}`")).collect::<Vec<_>>().join(", ")),
                format!("`{s}`"),
            )?;
            let n = c.numerics_of(s, &p.numerics);
            validate_numerics(&v, &format!("{key}.numerics"), &n, m)?;
            let d = 2.0 * m.radius;
            if p.kind == PanelKind::Wincorr {
                let ds = crate::analysis::wincorr::divisors(n.box_size, a.wincorr.d_min * d, a.wincorr.d_max * d);
                v.check(
                    ds.len() >= 2,
                    "analysis.wincorr.d_max",
                    &format!(
                        "a range [d_min, d_max] holding at least two window sides that divide the box of `{name}` (L = {}), found {}",
                        n.box_size,
                        ds.len()
                    ),
                    a.wincorr.d_max,
                )?;
            }
            v.check(
                a.gr.r_max * d < n.box_size as f64 / 2.0,
                "analysis.gr.r_max",
                &format!("< half the box of `{name}` ({} cell diameters)", n.box_size as f64 / 2.0 / d),
                a.gr.r_max,
            )?;
        } else if let Some(ds) = &p.dataset {
            v.check(
                c.datasets.contains_key(ds),
                &format!("{key}.dataset"),
                "a dataset of [datasets]",
                format!("`{ds}`"),
            )?;
        }
        if let Some(other) = &p.compare {
            let kind = c.panels.get(other).map(|o| o.kind);
            v.check(
                kind == Some(p.kind) && other != name,
                &format!("{key}.compare"),
                &format!("another panel of kind {:?}", p.kind),
                match kind {
                    None => format!("`{other}`, which is not a panel"),
                    Some(k) if other == name => format!("`{other}` (itself, {k:?})"),
                    Some(k) => format!("`{other}` of kind {k:?}"),
                },
            )?;
        }
        if let Some(sizes) = &p.sizes {
            v.check(!sizes.is_empty(), &format!("{key}.sizes"), "a non-empty list of box sizes", "[]")?;
            let n =
                p.scenario.as_deref().filter(|s| c.scenarios.contains_key(*s)).map(|s| c.numerics_of(s, &p.numerics));
            for &l in sizes {
                v.check(l >= 16, &format!("{key}.sizes"), "box sizes of at least 16", l)?;
                if let Some(n) = &n {
                    let mut at = n.clone();
                    at.box_size = l;
                    validate_numerics(&v, &format!("{key}.sizes ({l})"), &at, m)?;
                }
            }
        }
    }
    for (name, ch) in &c.claims {
        for panel in ch.panels() {
            v.check(
                c.panels.contains_key(panel),
                &format!("claims.{name}.statistic.panel"),
                "a panel of [panels]",
                format!("`{panel}`"),
            )?;
        }
        let all = std::iter::once(&ch.statistic)
            .chain(ch.alternatives.iter().map(|a| &a.statistic))
            .chain(ch.revisions.iter().map(|r| &r.statistic));
        for st in all {
            for (panel, kinds) in st.panel_kinds() {
                let Some(p) = c.panels.get(panel) else { continue };
                v.check(
                    kinds.contains(&p.kind),
                    &format!("claims.{name}.statistic.panel"),
                    &format!(
                        "a panel of kind {} for a `{}` statistic",
                        kinds.iter().map(|k| format!("{k:?}")).collect::<Vec<_>>().join(" or "),
                        st.symbol()
                    ),
                    format!("`{panel}` of kind {:?}", p.kind),
                )?;
            }
        }
        if let Statistic::ExpKeyNumber { quantity, .. } = &ch.statistic {
            // a misspelled quantity would read as "none" and could pass a rule that accepts none
            let known = ["crossover_d", "segregation_length", "g_cross_max_r", "global_slope", "r_1d"];
            v.check(
                known.contains(&quantity.as_str()),
                &format!("claims.{name}.statistic.quantity"),
                &format!("a key number of an experimental panel ({})", known.join(", ")),
                format!("`{quantity}`"),
            )?;
        }
        let needs_band = matches!(ch.rule, ClaimRule::Near | ClaimRule::NegativeOnlyBeyond);
        if needs_band {
            v.check(
                ch.paper.is_some_and(f64::is_finite),
                &format!("claims.{name}.paper"),
                "a finite number",
                "nothing",
            )?;
            v.nonneg(&format!("claims.{name}.tolerance"), ch.tolerance.unwrap_or(f64::NAN))?;
        }
        let needs_versus = matches!(ch.rule, ClaimRule::Eliminates | ClaimRule::GreaterOrNone);
        v.check(
            ch.versus.is_some() == needs_versus,
            &format!("claims.{name}.versus"),
            if needs_versus { "a statistic (rule compares)" } else { "absent (rule does not compare)" },
            if ch.versus.is_some() { "one" } else { "none" },
        )?;
        for r in &ch.requires {
            v.check(c.claims.contains_key(r), &format!("claims.{name}.requires"), "names of claims", format!("`{r}`"))?;
            v.check(r != name, &format!("claims.{name}.requires"), "other claims (not itself)", format!("`{r}`"))?;
        }
        v.check(
            ch.level > 0.0 && ch.level < 0.5,
            &format!("claims.{name}.level"),
            "a two-sided level in (0, 0.5), e.g. 0.05",
            ch.level,
        )?;
        for (key, text) in [("definition", &ch.definition), ("null", &ch.null)] {
            v.check(
                !text.trim().is_empty(),
                &format!("claims.{name}.{key}"),
                "a statement in words",
                "an empty string",
            )?;
        }
        if ch.tolerance.is_some() {
            v.check(
                ch.tolerance_reason.as_ref().is_some_and(|t| !t.trim().is_empty()),
                &format!("claims.{name}.tolerance_reason"),
                "why the tolerance is what it is (a tolerance is declared)",
                "nothing",
            )?;
        }
        let simulated = !matches!(ch.statistic, Statistic::ExpKeyNumber { .. });
        if simulated {
            v.check(
                ch.starts_margin.is_some_and(|m| m.is_finite() && m > 0.0),
                &format!("claims.{name}.starts_margin"),
                "a margin > 0 within which two starts count as one state",
                ch.starts_margin.map(|m| m.to_string()).unwrap_or("nothing".into()),
            )?;
            v.check(
                ch.starts_margin_reason.as_ref().is_some_and(|t| !t.trim().is_empty()),
                &format!("claims.{name}.starts_margin_reason"),
                "why the margin is what it is",
                "nothing",
            )?;
        }
        let band_rule = ch.rule == ClaimRule::SignChangeWithin;
        let band_stat = matches!(ch.statistic, Statistic::CrossoverBand { .. });
        v.check(
            band_rule == band_stat,
            &format!("claims.{name}.rule"),
            "`sign_change_within` exactly with a `crossover_band` statistic",
            format!("{:?} with {}", ch.rule, ch.statistic.symbol()),
        )?;
        let stats = std::iter::once(&ch.statistic)
            .chain(ch.alternatives.iter().map(|a| &a.statistic))
            .chain(ch.revisions.iter().map(|r| &r.statistic));
        for st in stats {
            validate_statistic(&v, &format!("claims.{name}.statistic"), st)?;
        }
    }
    // `requires` must not loop: every claim's prerequisites resolve in finitely many steps
    for name in c.claims.keys() {
        let mut seen = std::collections::BTreeSet::new();
        let mut todo = vec![name.as_str()];
        while let Some(n) = todo.pop() {
            for r in c.claims.get(n).map(|x| x.requires.as_slice()).unwrap_or(&[]) {
                v.check(
                    r != name,
                    &format!("claims.{name}.requires"),
                    "no cycle of prerequisites",
                    format!("a cycle through `{r}`"),
                )?;
                if seen.insert(r.as_str()) {
                    todo.push(r);
                }
            }
        }
    }
    for (name, st) in &c.studies {
        v.check(
            c.scenarios.contains_key(&st.scenario),
            &format!("studies.{name}.scenario"),
            "a scenario",
            format!("`{}`", st.scenario),
        )?;
        let base = c.numerics_of(&st.scenario, &st.numerics);
        if st.param == StudyParam::Seeds {
            validate_numerics(&v, &format!("studies.{name}.numerics"), &base, m)?;
        }
        v.check(!st.values.is_empty(), &format!("studies.{name}.values"), "a non-empty list", "[]")?;
        v.pos(&format!("studies.{name}.d_small"), st.d_small)?;
        v.pos(&format!("studies.{name}.d_large"), st.d_large)?;
        let integral = matches!(st.param, StudyParam::Box | StudyParam::Margin | StudyParam::Seeds);
        for &x in &st.values {
            v.check(
                x.is_finite() && x > 0.0 && (!integral || x.fract() == 0.0),
                &format!("studies.{name}.values"),
                if integral { "whole numbers > 0" } else { "finite numbers > 0" },
                format!("{:?}", st.values),
            )?;
            if st.param != StudyParam::Seeds {
                let p = st.param.name();
                validate_numerics(&v, &format!("studies.{name}.values ({p} = {x})"), &st.param.apply(&base, x), m)?;
            }
        }
        v.check(
            st.values.contains(&st.reference),
            &format!("studies.{name}.reference"),
            &format!("one of studies.{name}.values {:?}", st.values),
            format!("{}", st.reference),
        )?;
        if st.param == StudyParam::Seeds {
            let have = c.numerics_of(&st.scenario, &st.numerics).seeds.len();
            let most = st.values.iter().copied().fold(0.0, f64::max);
            v.check(
                st.values.iter().all(|x| x.fract() == 0.0 && *x >= 1.0) && most as usize <= have,
                &format!("studies.{name}.values"),
                &format!("whole numbers of seeds between 1 and the {have} seeds in the study's numerics.seeds"),
                format!("{:?}", st.values),
            )?;
        }
    }
    for (name, sw) in &c.sweeps {
        let at = |k: &str| format!("sweeps.{name}.{k}");
        v.check(c.scenarios.contains_key(&sw.scenario), &at("scenario"), "a scenario", format!("`{}`", sw.scenario))?;
        for (k, vals) in [("zeta", &sw.zeta), ("packing", &sw.packing)] {
            v.check(
                !vals.is_empty() && vals.iter().all(|x| x.is_finite() && *x > 0.0),
                &at(k),
                "a non-empty list of finite numbers > 0",
                format!("{vals:?}"),
            )?;
            v.check(
                vals.windows(2).all(|w| w[0] < w[1]),
                &at(k),
                "values in increasing order, each once",
                format!("{vals:?}"),
            )?;
        }
        v.check(
            sw.margin.is_empty() || sw.margin.len() == sw.packing.len(),
            &at("margin"),
            &format!("one margin per packing value ({}) or none", sw.packing.len()),
            format!("{} values", sw.margin.len()),
        )?;
        v.check(
            sw.dt.is_empty() || sw.dt.len() == sw.zeta.len(),
            &at("dt"),
            &format!("one time step per zeta value ({}) or none", sw.zeta.len()),
            format!("{} values", sw.dt.len()),
        )?;
        for p in &sw.paper_points {
            v.check(c.scenarios.contains_key(p), &at("paper_points"), "scenario names", format!("`{p}`"))?;
        }
        v.check(sw.min_area > 0, &at("min_area"), "a node count > 0", sw.min_area.to_string())?;
        let base = c.numerics_of(&sw.scenario, &sw.numerics);
        for (i, &z) in sw.zeta.iter().enumerate() {
            for (j, &p) in sw.packing.iter().enumerate() {
                let n = sweep_numerics(&base, sw, i, j);
                validate_numerics(&v, &format!("sweeps.{name}.numerics (zeta = {z}, packing = {p})"), &n, m)?;
            }
        }
    }
    if let Some(d) = &c.decide {
        validate_decide(&v, c, d)?;
    }
    if let Some(r) = &c.relaxation {
        validate_relaxation(&v, c, r)?;
    }
    if let Some(b) = &c.bracket {
        validate_bracket(&v, c, b)?;
    }
    v.check(c.slurm.throttle >= 1, "slurm.throttle", "at least 1", c.slurm.throttle)?;
    v.check(c.slurm.batch_size >= 1, "slurm.batch_size", "at least 1", c.slurm.batch_size)?;
    v.pos("slurm.poll_seconds", c.slurm.poll_seconds)?;
    v.check(c.slurm.resources.contains_key("default"), "slurm.resources", "a table with a `default` entry", "none")?;
    for (k, r) in &c.slurm.resources {
        v.check(
            k == "default" || crate::pipeline::StageId::parse(k).is_some(),
            &format!("slurm.resources.{k}"),
            &format!("`default` or a stage kind ({})", stage_kinds()),
            format!("`{k}`"),
        )?;
        v.check(r.cpus >= 1, &format!("slurm.resources.{k}.cpus"), "at least 1", r.cpus)?;
    }
    for (i, k) in c.slurm.batch.iter().enumerate() {
        v.check(
            crate::pipeline::StageId::parse(k).is_some(),
            &format!("slurm.batch[{i}]"),
            &format!("a stage kind ({})", stage_kinds()),
            format!("`{k}`"),
        )?;
    }
    v.check(
        c.presets.contains_key(&c.default_preset),
        "default_preset",
        "the name of a [presets] table",
        format!("`{}`", c.default_preset),
    )?;
    Ok(())
}
