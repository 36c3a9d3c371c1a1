//! paper.toml -> raw (serde, deny_unknown_fields) -> validated [`Config`].
//!
//! A preset is a table of overrides deep-merged onto the base file (`[presets.quick.numerics]
//! box = 256`); `--set key=value` overrides one dotted key after the preset. Every error names
//! the file (or the `--set`), the key, what was expected and what was found.

use anyhow::{anyhow, bail, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

mod claims;
mod validate;
pub use validate::validate;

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
pub use claims::*;

/// One experimental dataset (files relative to paper.toml's folder).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Dataset {
    /// Its short name on figures ("MDCK, TFM"); the table's key when absent.
    #[serde(default)]
    pub label: Option<String>,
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
        let threshold = v - t;
        let need = threshold * (self.analysis.wincorr.min_windows as f64).sqrt();
        (side < need)
            .then(|| format!("untestable here: {threshold} D windows need a {need:.0} D box (this one {side:.0} D)"))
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
