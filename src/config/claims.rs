//! The claims as paper.toml declares them: each one's statistic (what it reads from which
//! panel), its rule, the paper's value, tolerance, null and level, its alternatives and
//! revisions.

use super::PanelKind;
use serde::{Deserialize, Serialize};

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
    /// The unit its value and the paper's are in, as printed after a number (" D"; empty for
    /// a ratio, a correlation or a contrast).
    pub fn unit_suffix(&self) -> &'static str {
        let of = |u: &LengthUnit| match u {
            LengthUnit::D => " D",
            LengthUnit::AreaSpacing => " cell spacings",
            LengthUnit::GallPeak => " neighbour distances",
        };
        match self {
            Statistic::Segregation { unit, .. } | Statistic::GCrossMax { unit, .. } => of(unit),
            Statistic::Crossover { .. }
            | Statistic::SegregationMinusCrossover { .. }
            | Statistic::SqPeakWavelength { .. }
            | Statistic::SqPeakFit { .. } => " D",
            Statistic::ExpKeyNumber { quantity, .. }
                if matches!(quantity.as_str(), "segregation_length" | "crossover_d" | "g_cross_max_r") =>
            {
                " D"
            }
            _ => "",
        }
    }
    /// What a figure's verdict mark prints before the paper's value: the symbol, or nothing
    /// where the verdict row's paper value names it (a crossover band's `r(5 D) < 0 ...`, the
    /// largest window's `r(6.25 D) < 0`).
    pub fn mark_symbol(&self) -> String {
        match self {
            Statistic::CrossoverBand { .. } | Statistic::RLargest { .. } => String::new(),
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
            Statistic::Depletion { lo, hi, .. } => format!("cross g(r) / g(r) − 1 ({lo}–{hi} D)"),
            Statistic::SegregationMinusCrossover { .. } => "seg. length − d*".into(),
            Statistic::SqPeakContrast { .. } => "S(q) low-q peak".into(),
            Statistic::SqPeakWavelength { .. } => "S(q) low-q λ".into(),
            Statistic::SqBandContrast { peak, .. } => format!("S(q) at λ = {}-{} D", peak[0], peak[1]),
            Statistic::SqPeakFit { .. } => "S(q) peak λ".into(),
            Statistic::Ratio { num, den, .. } => format!("{} / {}", num.symbol(), den.symbol()),
            Statistic::ExpKeyNumber { quantity, .. } => match quantity.as_str() {
                "crossover_d" => "d*".into(),
                "segregation_length" => "seg. length".into(),
                "r_1d" => "r(1 D)".into(),
                "g_cross_max_r" => "cross g(r) max".into(),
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
