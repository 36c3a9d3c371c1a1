//! The typed data of a panel summary, one type per figure kind, shared by the stages that write
//! `panel.json` and the figures that draw it. It sits below both layers: `stages` fills these
//! types, `figures` reads them, and neither looks up a field by a string, so a renamed field is a
//! compile error in whichever side was not renamed:
//!
//! ```
//! // the fields as the renderer reads them: compiles
//! let c = episcale::summary::GrCurves { r: vec![], g_all: vec![], g_hh: vec![], g_hh_sem: vec![],
//!     g_ll: vec![], g_ll_sem: vec![], g_hl: vec![], g_hl_sem: vec![], by_start: None };
//! ```
//!
//! ```compile_fail
//! // the same with `g_hh` renamed: a writer that names it anything else does not compile
//! let c = episcale::summary::GrCurves { r: vec![], g_all: vec![], g_high_high: vec![], g_hh_sem: vec![],
//!     g_ll: vec![], g_ll_sem: vec![], g_hl: vec![], g_hl_sem: vec![], by_start: None };
//! ```
//!
//! Floats that may be NaN (an empty bin, a window size with no data) are written as JSON `null`
//! by serde_json and read back as NaN (`nan_vec`), so the bytes of `panel.json` are those the
//! untyped summaries wrote.

use serde::{Deserialize, Deserializer, Serialize};

/// `x` rounded to `sig` significant digits (NaN, inf and 0 unchanged).
pub fn sig(x: f64, sig: i32) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    let e = x.abs().log10().floor() as i32;
    let f = 10f64.powi(sig - 1 - e);
    (x * f).round() / f
}

/// Reads a list of numbers in which `null` stands for NaN.
pub fn nan_vec<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
    let v: Vec<Option<f64>> = Vec::deserialize(d)?;
    Ok(v.into_iter().map(|x| x.unwrap_or(f64::NAN)).collect())
}

/// Reads a number in which `null` stands for NaN.
pub fn nan_f64<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// A key number with its interval (None: the quantity does not exist, e.g. no crossover).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct KeyNumber {
    pub value: Option<f64>,
    /// Half-width of the interval `interval` names.
    pub err: Option<f64>,
    /// What `err` is, in words: `95 % CI over runs` (a simulated key number: the verdicts'
    /// estimate), `SEM over frames` (one experiment), `SEM over seeds` (a study's setting).
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub interval: String,
    /// The runs with a value, and the runs in all (simulated key numbers).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub n: Option<usize>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub runs: Option<usize>,
    /// The window side (D) a number at one window was read at.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub at: Option<f64>,
    pub unit: String,
    pub per_replicate: Vec<Option<f64>>,
    /// Each start's own estimate (simulated key numbers).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub per_start: Vec<StartEstimate>,
    pub note: String,
}

impl KeyNumber {
    /// A number without an interval or replicates (one pooled measurement).
    pub fn single(value: Option<f64>, unit: &str, note: &str) -> KeyNumber {
        KeyNumber {
            value,
            err: None,
            interval: String::new(),
            n: None,
            runs: None,
            at: None,
            unit: unit.into(),
            per_replicate: vec![],
            per_start: vec![],
            note: note.into(),
        }
    }

    /// `v ± e unit (what e is, n k of m)`, `v unit (k of m)` or `none`, two decimals (three
    /// for a correlation read at one window): `2.17 ± 0.04 D (95 % CI, n 3)`.
    pub fn pm_in(&self, unit: &str) -> String {
        let u = format!(" {unit}");
        let n = self.runs.unwrap_or(self.per_replicate.len());
        let k = self.n.unwrap_or_else(|| self.per_replicate.iter().filter(|x| x.is_some()).count());
        let of = match (n > 0, k < n) {
            (true, true) => format!("n {k} of {n}"),
            (true, false) => format!("n {n}"),
            _ => String::new(),
        };
        let digits = if self.at.is_some() { 3 } else { 2 };
        let what = [self.interval.as_str(), of.as_str()].iter().filter(|x| !x.is_empty()).copied().collect::<Vec<_>>();
        match (self.value, self.err) {
            (Some(v), Some(e)) if what.is_empty() => format!("{v:.digits$} ± {e:.digits$}{u}"),
            (Some(v), Some(e)) => format!("{v:.digits$} ± {e:.digits$}{u} ({})", what.join(", ")),
            (Some(v), None) if of.is_empty() => format!("{v:.digits$}{u}"),
            (Some(v), None) => format!("{v:.digits$}{u} ({of})"),
            _ => "none".into(),
        }
    }
}

/// The mean curve of one start over its runs shown stationary, with each point's 95 % CI
/// half-width over those runs.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct StartCurve {
    pub start: String,
    /// Runs of this start, and those shown stationary (the curve's runs).
    pub runs: usize,
    pub used: usize,
    #[serde(deserialize_with = "nan_vec")]
    pub y: Vec<f64>,
    #[serde(deserialize_with = "nan_vec")]
    pub ci95: Vec<f64>,
}

/// One run's curve, and whether its stationarity test admitted it.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct RunCurve {
    pub start: String,
    pub role: String,
    pub stationary: bool,
    #[serde(deserialize_with = "nan_vec")]
    pub y: Vec<f64>,
}

/// A replicated simulated curve as the verdicts read it: each start's mean over its runs shown
/// stationary, every run (rejected ones marked), and whether the panel's claims pool the
/// starts (the stratified mean, `ci95` its 95 % CI, is then the curve they decide on).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct ByStart {
    pub starts: Vec<StartCurve>,
    pub runs: Vec<RunCurve>,
    pub pooled: bool,
    #[serde(deserialize_with = "nan_vec")]
    pub ci95: Vec<f64>,
}

/// g(r) of high/low-ranked points: high-high, low-low, cross (and all, for cells).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct GrCurves {
    #[serde(deserialize_with = "nan_vec")]
    pub r: Vec<f64>,
    /// Every cell (simulations only; empty for stress nodes).
    #[serde(default, skip_serializing_if = "Vec::is_empty", deserialize_with = "nan_vec")]
    pub g_all: Vec<f64>,
    #[serde(deserialize_with = "nan_vec")]
    pub g_hh: Vec<f64>,
    #[serde(deserialize_with = "nan_vec")]
    pub g_hh_sem: Vec<f64>,
    #[serde(deserialize_with = "nan_vec")]
    pub g_ll: Vec<f64>,
    #[serde(deserialize_with = "nan_vec")]
    pub g_ll_sem: Vec<f64>,
    #[serde(deserialize_with = "nan_vec")]
    pub g_hl: Vec<f64>,
    #[serde(deserialize_with = "nan_vec")]
    pub g_hl_sem: Vec<f64>,
    /// Simulations: g_cross per start and per run (the curves above are then the stratified
    /// means over the runs shown stationary, and `*_sem` their standard errors).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub by_start: Option<ByStart>,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct GrKeys {
    pub segregation_length: KeyNumber,
    pub g_cross_max_r: KeyNumber,
}

/// r(d) of window sizes d (cell diameters).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct WincorrCurves {
    #[serde(deserialize_with = "nan_vec")]
    pub d: Vec<f64>,
    #[serde(deserialize_with = "nan_vec")]
    pub r: Vec<f64>,
    #[serde(deserialize_with = "nan_vec")]
    pub r_sem: Vec<f64>,
    /// Window sizes with at least analysis.wincorr.min_windows windows per frame.
    pub enough_windows: Vec<bool>,
    pub n_windows: Vec<usize>,
    /// Simulations: r(d) per start and per run (`r` is then the stratified mean over the runs
    /// shown stationary, `r_sem` its standard error).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub by_start: Option<ByStart>,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct WincorrKeys {
    pub crossover_d: KeyNumber,
    /// Simulation panels: r at the trusted windows nearest 1 D and the largest trusted one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub r_small: Option<KeyNumber>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub r_large: Option<KeyNumber>,
    /// Experimental panels: the frame-mean r at the trusted window nearest 1 D.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub r_1d: Option<KeyNumber>,
}

/// S(q) of one box size.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct SqSize {
    #[serde(rename = "box")]
    pub box_size: usize,
    #[serde(deserialize_with = "nan_vec")]
    pub q: Vec<f64>,
    #[serde(deserialize_with = "nan_vec")]
    pub s: Vec<f64>,
    #[serde(deserialize_with = "nan_vec")]
    pub s_sem: Vec<f64>,
    pub low_q_wavelength: Option<f64>,
    pub low_q_bin: usize,
    pub high_q_wavelength: Option<f64>,
    #[serde(deserialize_with = "nan_f64")]
    pub parseval_rel_error: f64,
    /// S per start and per run (`s` is then the stratified mean over the runs shown
    /// stationary in the box-scale modes).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub by_start: Option<ByStart>,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct SqCurves {
    pub sizes: Vec<SqSize>,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct SqKeys {
    pub low_q_wavelength: Option<KeyNumber>,
}

/// The pressure-map panel's numbers (the map itself travels as a [`MapField`]).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct PressureMapCurves {
    #[serde(rename = "box")]
    pub box_size: usize,
    pub time: Option<f64>,
    #[serde(deserialize_with = "nan_f64")]
    pub p_min: f64,
    #[serde(deserialize_with = "nan_f64")]
    pub p_max: f64,
    pub field: String,
}

/// Global density against mean speed, frames binned by density.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct GlobalCurves {
    #[serde(deserialize_with = "nan_vec")]
    pub density: Vec<f64>,
    #[serde(deserialize_with = "nan_vec")]
    pub density_sd: Vec<f64>,
    #[serde(deserialize_with = "nan_vec")]
    pub speed: Vec<f64>,
    #[serde(deserialize_with = "nan_vec")]
    pub speed_sd: Vec<f64>,
    pub frames: Vec<usize>,
    pub density_unit: String,
    pub speed_unit: String,
}

/// A coarse-grained map of the experiment (cells per window, speed, their percentiles).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct CoarseCurves {
    pub nx: usize,
    pub ny: usize,
    #[serde(deserialize_with = "nan_f64")]
    pub window_um: f64,
    #[serde(deserialize_with = "nan_f64")]
    pub window_d: f64,
    #[serde(deserialize_with = "nan_f64")]
    pub time_s: f64,
    pub map: String,
    pub unit: String,
    #[serde(deserialize_with = "nan_vec")]
    pub field: Vec<f64>,
    pub rule: String,
}

/// The BISM pressure of one frame on the traction grid.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct StressMapCurves {
    pub nx: usize,
    pub ny: usize,
    pub spacing_um: f64,
    pub frame: usize,
    pub unit: String,
    #[serde(deserialize_with = "nan_vec")]
    pub field: Vec<f64>,
    /// Cell diameter of the dataset (um): the map's length unit.
    pub cell_diameter_um: f64,
}

/// An L x L map handed to the renderer by the render stage (not part of panel.json: the
/// stage reads it from the run).
#[derive(Debug, Clone, PartialEq)]
pub struct MapField {
    pub values: Vec<f64>,
    pub owner: Option<Vec<f64>>,
    pub n: usize,
    /// Lattice units per cell diameter.
    pub diameter: f64,
}

/// Where a panel's data came from: a simulation (its scenario, box and numerics) or a dataset
/// (its files' hashes and licence). Written into `panel.json` as `source`, tagged by `kind`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Source {
    Simulation(SimulationSource),
    Experiment(ExperimentSource),
}

/// A simulation panel's runs in words and numbers: the scenario, its box and numerics.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct SimulationSource {
    /// The scenario (`base`, `low_activity`, ...).
    pub scenario: String,
    pub description: String,
    /// Box side (lattice units).
    #[serde(rename = "box")]
    pub box_size: usize,
    pub cells: usize,
    pub packing: f64,
    /// Cell radius R (lattice units).
    pub radius: f64,
    pub zeta: f64,
    pub dt: f64,
    pub relax: f64,
    pub t_end: f64,
    pub sample_every: f64,
    pub seeds: Vec<u64>,
    /// The box sides of an S(q) panel with several boxes.
    pub sizes: Option<Vec<usize>>,
    pub starts: Vec<crate::config::Placement>,
    /// The pressure the panel ranks cells by.
    pub pressure_field: crate::config::PressureField,
    /// What an S(q) panel takes S(q) of (absent on other kinds).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sq_source: Option<crate::config::SqSource>,
}

/// An experimental panel's dataset.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct ExperimentSource {
    pub dataset: String,
    /// Its short name on figures (paper.toml's `label`, else the dataset's key).
    pub label: String,
    pub description: String,
    pub licence: String,
    /// role -> the file's content hash
    pub files: std::collections::BTreeMap<String, FileHash>,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct FileHash {
    pub sha256: String,
}

impl Source {
    pub fn is_simulation(&self) -> bool {
        matches!(self, Source::Simulation(_))
    }
    pub fn simulation(&self) -> Option<&SimulationSource> {
        match self {
            Source::Simulation(s) => Some(s),
            Source::Experiment(_) => None,
        }
    }
    pub fn description(&self) -> &str {
        match self {
            Source::Simulation(s) => &s.description,
            Source::Experiment(e) => &e.description,
        }
    }
    /// What an S(q) panel's title says it is of: `per-cell Pₒₛₘ` (the per-cell values painted
    /// on their cells) or `the Pₒₛₘ field` (the raw node field).
    pub fn sq_of(&self) -> String {
        match self.simulation().and_then(|s| s.sq_source) {
            Some(crate::config::SqSource::Field) => format!("the {} field", self.pressure_name()),
            _ => format!("per-cell {}", self.pressure_name()),
        }
    }
    /// The pressure's name as titles print it.
    pub fn pressure_name(&self) -> &'static str {
        self.simulation().map_or(crate::config::PressureField::Osm, |s| s.pressure_field).symbol()
    }
    /// ", low activity" for a scenario other than the base case (titles name the condition).
    pub fn condition(&self) -> String {
        match self.simulation().map(|s| s.scenario.as_str()) {
            None | Some("base") => String::new(),
            Some(s) => format!(", {}", s.replace('_', " ")),
        }
    }
    /// The scenario in words (`low activity`; `?` for an experiment).
    pub fn scenario_name(&self) -> String {
        self.simulation().map(|s| s.scenario.replace('_', " ")).unwrap_or_else(|| "?".into())
    }
    /// An experiment's short name on figures.
    pub fn dataset_name(&self) -> &str {
        match self {
            Source::Experiment(e) => &e.label,
            Source::Simulation(_) => "?",
        }
    }
    /// A simulation's length unit in words, the cell diameter D = 2R in lattice units; None
    /// for an experiment (whose diameters are measured).
    pub fn length_unit(&self) -> Option<String> {
        Some(format!("D = 2R = {} lattice units", crate::summary::sig(2.0 * self.simulation()?.radius, 4)))
    }
    /// A simulation's measured cell spacing 2 sqrt(L^2 / (N pi)) in D: compressed cells sit
    /// closer than D.
    pub fn cell_spacing(&self) -> Option<f64> {
        let s = self.simulation()?;
        let (l, n, r) = (s.box_size as f64, s.cells as f64, s.radius);
        (n > 0.0).then(|| 2.0 * (l * l / (n * std::f64::consts::PI)).sqrt() / (2.0 * r))
    }
}

/// The paper's value of a checked panel, on the panel's x axis: a band lo..hi (the claim's
/// tolerance) around `at`, labelled (e.g. "paper 3.5 D").
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct PaperBand {
    pub at: f64,
    pub lo: f64,
    pub hi: f64,
    pub label: String,
    /// The claim it comes from.
    pub claim: String,
}

/// The paper bands of one panel from the claims on it that state a length (the claims'
/// `paper` +- `tolerance`; S(q) wavelengths become wavenumbers 2 pi / lambda).
pub fn paper_bands(panel: &str, claims: &std::collections::BTreeMap<String, crate::config::Claim>) -> Vec<PaperBand> {
    use crate::config::Statistic as S;
    let mut out = Vec::new();
    for (name, c) in claims {
        let (Some(v), Some(t)) = (c.paper, c.tolerance) else { continue };
        let on = |p: &str| p == panel;
        let q = |l: f64| 2.0 * std::f64::consts::PI / l;
        let band = match &c.statistic {
            S::Crossover { panel: p }
            | S::CrossoverBand { panel: p, .. }
            | S::Segregation { panel: p, .. }
            | S::RAll { panel: p }
                if on(p) =>
            {
                Some((v, v - t, v + t, format!("paper {v} D")))
            }
            S::ExpKeyNumber { panel: p, .. } if on(p) => Some((v, v - t, v + t, format!("paper {v} D"))),
            S::SqPeakWavelength { panel: p } | S::SqPeakFit { panel: p, .. } if on(p) => {
                Some((q(v), q(v + t), if v > t { q(v - t) } else { f64::INFINITY }, format!("paper {v} D")))
            }
            _ => None,
        };
        if let Some((at, lo, hi, label)) = band {
            out.push(PaperBand { at, lo: lo.max(0.0), hi, label, claim: name.clone() });
        }
    }
    out
}

/// A claim's verdict as a figure prints it: `label` = symbol and the paper's value
/// (`r(1 D) > 0`) and our estimate, `verdict` the claim's verdict (an enum through serde, so
/// that a renamed variant is a compile error where a figure marks it).
#[derive(Debug, Clone, PartialEq)]
pub struct VerdictMark {
    pub claim: String,
    pub label: String,
    pub verdict: crate::analysis::verdict::Verdict,
}

/// A panel without key numbers (a map, the drift evidence): `{}` in `panel.json`.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
pub struct NoKeys {}

/// fig. 1C's key number: the slope of the frames' mean speed on their density.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct GlobalKeys {
    pub global_slope: KeyNumber,
}

/// A panel's kind-specific part of `panel.json`: its key numbers and curves, tagged by the
/// panel kind (`"kind": "wincorr"`), so that the kind and the data it names cannot disagree.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum PanelBody {
    PressureMap { key_numbers: NoKeys, curves: PressureMapCurves },
    Gr { key_numbers: GrKeys, curves: GrCurves },
    Sq { key_numbers: SqKeys, curves: SqCurves },
    Wincorr { key_numbers: WincorrKeys, curves: WincorrCurves },
    GlobalDensitySpeed { key_numbers: GlobalKeys, curves: GlobalCurves },
    CoarseMaps { key_numbers: NoKeys, curves: CoarseCurves },
    ExpWincorr { key_numbers: WincorrKeys, curves: WincorrCurves },
    BismPressureMap { key_numbers: NoKeys, curves: StressMapCurves },
    ExpGr { key_numbers: GrKeys, curves: GrCurves },
    Drift { key_numbers: NoKeys, curves: DriftCurves },
}

impl PanelBody {
    /// The panel kind this body is (the tag it is written with).
    pub fn kind(&self) -> crate::config::PanelKind {
        use crate::config::PanelKind as K;
        match self {
            PanelBody::PressureMap { .. } => K::PressureMap,
            PanelBody::Gr { .. } => K::Gr,
            PanelBody::Sq { .. } => K::Sq,
            PanelBody::Wincorr { .. } => K::Wincorr,
            PanelBody::GlobalDensitySpeed { .. } => K::GlobalDensitySpeed,
            PanelBody::CoarseMaps { .. } => K::CoarseMaps,
            PanelBody::ExpWincorr { .. } => K::ExpWincorr,
            PanelBody::BismPressureMap { .. } => K::BismPressureMap,
            PanelBody::ExpGr { .. } => K::ExpGr,
            PanelBody::Drift { .. } => K::Drift,
        }
    }

    /// The key numbers by the names `panel.json` gives them, in name order (absent ones
    /// left out): what a claim's `quantity` and the report's key-number table read.
    pub fn key_numbers(&self) -> Vec<(&'static str, &KeyNumber)> {
        let mut out: Vec<(&'static str, &KeyNumber)> = match self {
            PanelBody::Gr { key_numbers: k, .. } | PanelBody::ExpGr { key_numbers: k, .. } => {
                vec![("segregation_length", &k.segregation_length), ("g_cross_max_r", &k.g_cross_max_r)]
            }
            PanelBody::Wincorr { key_numbers: k, .. } | PanelBody::ExpWincorr { key_numbers: k, .. } => {
                let mut v = vec![("crossover_d", &k.crossover_d)];
                for (name, x) in [("r_small", &k.r_small), ("r_large", &k.r_large), ("r_1d", &k.r_1d)] {
                    if let Some(x) = x {
                        v.push((name, x));
                    }
                }
                v
            }
            PanelBody::Sq { key_numbers: k, .. } => {
                k.low_q_wavelength.iter().map(|x| ("low_q_wavelength", x)).collect()
            }
            PanelBody::GlobalDensitySpeed { key_numbers: k, .. } => vec![("global_slope", &k.global_slope)],
            PanelBody::PressureMap { .. }
            | PanelBody::CoarseMaps { .. }
            | PanelBody::BismPressureMap { .. }
            | PanelBody::Drift { .. } => vec![],
        };
        out.sort_by_key(|x| x.0);
        out
    }

    /// The key number named `name` (a claim's `quantity`), if the panel has it.
    pub fn key_number(&self, name: &str) -> Option<&KeyNumber> {
        self.key_numbers().into_iter().find(|x| x.0 == name).map(|x| x.1)
    }
}

/// The figure data of one panel: kind-specific curves and key numbers.
#[derive(Debug, Clone, PartialEq)]
pub enum Figure {
    Gr {
        curves: GrCurves,
        keys: GrKeys,
        too_few_cells: bool,
    },
    /// r(d): a simulation's curves carry each start and run (`by_start`).
    Wincorr {
        curves: WincorrCurves,
        keys: WincorrKeys,
    },
    Sq {
        curves: SqCurves,
        keys: SqKeys,
    },
    PressureMap {
        map: MapField,
    },
    GlobalDensitySpeed {
        curves: GlobalCurves,
    },
    CoarseMaps {
        curves: CoarseCurves,
    },
    StressMap {
        curves: StressMapCurves,
    },
}

/// What every panel figure gets: its name, preset, source and typed data.
#[derive(Debug, Clone, PartialEq)]
pub struct PanelData {
    pub panel: String,
    pub preset: String,
    pub source: Source,
    pub flags: Vec<String>,
    /// The paper's values drawn beside ours (checked panels).
    pub paper: Vec<PaperBand>,
    pub figure: Figure,
    /// The verdicts of the claims this panel decides alone.
    pub verdicts: Vec<VerdictMark>,
    /// A panel of the same kind drawn in grey behind this one (paper.toml `compare`).
    pub compare: Option<Box<PanelData>>,
}

/// The key numbers a speed-accuracy study compares between settings.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, PartialOrd, Ord)]
#[serde(rename_all = "snake_case")]
pub enum StudyNumber {
    RSmall,
    RLarge,
    CrossoverD,
    SegregationLength,
    SqLowQWavelength,
    MeanSpeed,
    MeanAreaRatio,
}

impl StudyNumber {
    pub const ALL: [StudyNumber; 7] = [
        StudyNumber::RSmall,
        StudyNumber::RLarge,
        StudyNumber::CrossoverD,
        StudyNumber::SegregationLength,
        StudyNumber::SqLowQWavelength,
        StudyNumber::MeanSpeed,
        StudyNumber::MeanAreaRatio,
    ];
    /// Its label on a chart (`d` = the compared windows, cell diameters).
    pub fn label(self, d_small: f64, d_large: f64) -> String {
        match self {
            StudyNumber::RSmall => format!("r({d_small} D)"),
            StudyNumber::RLarge => format!("r({d_large} D)"),
            StudyNumber::CrossoverD => "crossover d* (D)".into(),
            StudyNumber::SegregationLength => "segregation length (D)".into(),
            StudyNumber::SqLowQWavelength => "S(q) low-q wavelength (D)".into(),
            StudyNumber::MeanSpeed => "mean speed".into(),
            StudyNumber::MeanAreaRatio => "mean area / pi R^2".into(),
        }
    }
}

/// Mean and standard error over the seeds that have the number (`n` of them).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct MeanSem {
    pub mean: Option<f64>,
    pub sem: Option<f64>,
    pub n: usize,
}

/// A setting's difference from the reference setting: `z` = diff / uncertainty (the
/// seed-to-seed standard errors of both combined; a seeds study's settings share seeds with
/// the reference, so there the setting's own SEM alone).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct StudyError {
    pub diff: f64,
    pub uncertainty: f64,
    pub z: Option<f64>,
}

/// One setting of a study.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct StudyRow {
    pub value: f64,
    /// Cost: planned cell-node updates of the setting (per run; a seeds study: all its runs).
    /// Deterministic, so the study is a function of its key; wall seconds of the runs are in
    /// their cache manifests and in `episcale report`, not here.
    pub cell_node_updates: f64,
    pub stable: bool,
    /// Runs that finished; of them, those the stationarity test passed (their stationary
    /// frames are the only ones the numbers use), and those shown stationary in the box-scale
    /// modes too (the only ones the S(q) number uses).
    pub runs: usize,
    pub stationary_runs: usize,
    pub box_stationary_runs: usize,
    /// The probe's record of where the run went unstable.
    pub unstable: Option<serde_json::Value>,
    pub numbers: std::collections::BTreeMap<StudyNumber, MeanSem>,
    /// Seeds whose S(q) low-q peak was unresolved; `sq_status` where S(q) was not computed.
    pub sq_unresolved_seeds: usize,
    pub sq_status: Option<String>,
    /// Against the reference (stable settings; the reference itself has diff 0).
    pub error: std::collections::BTreeMap<StudyNumber, StudyError>,
}

impl StudyRow {
    /// The largest |z| over the key numbers, and the number it is in (None: nothing compared).
    pub fn worst_z(&self) -> Option<(f64, StudyNumber)> {
        self.error.iter().filter_map(|(k, e)| e.z.map(|z| (z.abs(), *k))).max_by(|a, b| a.0.total_cmp(&b.0))
    }
}

/// What every setting of a study shares: its numerics before the swept one is applied (the
/// swept key holds the preset's value, which the rows replace), the scenario's activity and
/// the start the runs begin from (`lattice` or `random`).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct StudySetup {
    pub scenario: String,
    pub zeta: f64,
    #[serde(rename = "box")]
    pub box_size: usize,
    pub cells: usize,
    pub packing: f64,
    pub dt: f64,
    pub margin: usize,
    pub relax: f64,
    pub t_end: f64,
    pub sample_every: f64,
    pub field_every: f64,
    pub start: String,
}

impl StudySetup {
    /// One line for a chart: box, cells, length, step, margin, sampling, start, leaving out
    /// the swept key (`numerics.<name>`: the title names it).
    pub fn line(&self, swept: &str) -> String {
        let parts = [
            ("box", format!("L = {} ({} cells)", self.box_size, self.cells)),
            ("t_end", format!("t = {} after {} of relaxation", self.t_end, self.relax)),
            ("dt", format!("dt {}", self.dt)),
            ("margin", format!("margin {}", self.margin)),
            ("sample_every", format!("frames every {}", self.sample_every)),
        ];
        let mut v: Vec<String> =
            parts.into_iter().filter(|(k, _)| swept != format!("numerics.{k}")).map(|(_, x)| x).collect();
        if swept == "numerics.t_end" {
            v.insert(1, format!("after {} of relaxation", self.relax));
        }
        v.push(format!("{} start", self.start));
        v.join(", ")
    }
}

/// A speed-accuracy study's summary (`study-<name>`): what its figure and the report draw.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct StudySummary {
    pub panel: String,
    /// The numerics key swept, e.g. `numerics.dt`.
    pub param: String,
    pub seeds: Vec<u64>,
    pub d_small: f64,
    pub d_large: f64,
    /// The setting the others are compared with, as paper.toml declares it.
    pub reference: f64,
    /// The setting the preset's numerics use, if it is one of the values.
    pub chosen: Option<f64>,
    pub setup: StudySetup,
    pub largest_stable: Option<f64>,
    pub smallest_unstable: Option<f64>,
    pub rows: Vec<StudyRow>,
    pub note: String,
}

impl StudySummary {
    /// Seeds a setting averages (a seeds study: the setting's value).
    pub fn seeds_of(&self, r: &StudyRow) -> usize {
        if self.param == "numerics.seeds" {
            r.value as usize
        } else {
            self.seeds.len()
        }
    }

    /// Whether a setting's number `k` exists in fewer seeds than the setting averages (the
    /// study figure draws it hollow).
    pub fn partial(&self, r: &StudyRow, k: StudyNumber) -> bool {
        r.numbers.get(&k).is_some_and(|m| m.n < self.seeds_of(r))
    }
}

// ---- the drift panel (the evidence behind "stationary") ----

pub use crate::analysis::verdict::Estimate;

/// One observable's detected start.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct ObservableStart {
    pub name: String,
    /// Detected start (tau) of this observable alone.
    pub t0: f64,
    /// Statistical inefficiency of its stationary part, in tau.
    pub correlation_time: f64,
    /// Effective uncorrelated samples after the run's t_start.
    pub n_eff: f64,
    /// Difference of the two halves' means after t_start, in standard errors (None: too few
    /// frames to tell).
    pub drift_z: Option<f64>,
    /// Mean after t_start (None: nothing to average, e.g. a run shorter than one block).
    pub mean: Option<f64>,
}

/// Block averages (and block-wise g(r), r(d)) of one run.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, Default)]
pub struct Blocks {
    pub t_lo: Vec<f64>,
    pub t_hi: Vec<f64>,
    pub speed: Vec<f64>,
    pub area_ratio: Vec<f64>,
    pub density_q1: Vec<f64>,
    pub pressure_q1: Vec<f64>,
    /// Cell diameters; None where g_cross does not cross 1 in range.
    pub segregation_length: Vec<Option<f64>>,
    pub r_small: Vec<Option<f64>>,
    pub r_large: Vec<Option<f64>>,
}

/// One start's estimate of a statistic.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct StartEstimate {
    pub start: String,
    pub estimate: Estimate,
}

/// One run of a drift panel: where its stationary part begins, whether it passed the drift
/// test, and its block means against time.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct DriftRun {
    /// Its input role (`stationary/seed1`, `alt/stationary/seed1`).
    pub role: String,
    /// The start it came from (`lattice`, `random`).
    pub start: Option<String>,
    pub t_start: f64,
    pub t_end: f64,
    pub stationary: bool,
    pub reasons: Vec<String>,
    pub warnings: Vec<String>,
    pub observables: Vec<ObservableStart>,
    pub blocks: Blocks,
    /// Window sides (D) of the block r(d).
    pub d_small: Option<f64>,
    pub d_large: Option<f64>,
}

/// One observable's stationary mean per start, and whether the starts agree (None: one start,
/// or no interval).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct DriftConvergence {
    pub observable: String,
    pub starts_agree: Option<bool>,
    pub per_start: Vec<StartEstimate>,
}

/// The curves of a drift panel.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct DriftCurves {
    pub runs: Vec<DriftRun>,
    pub convergence: Vec<DriftConvergence>,
}

/// What the drift figure draws: the panel, its scenario in words and the curves.
#[derive(Debug, Clone, PartialEq)]
pub struct DriftData {
    pub panel: String,
    pub description: String,
    pub curves: DriftCurves,
}
