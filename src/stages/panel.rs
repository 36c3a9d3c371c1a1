//! Panel stages: `panel` combines the per-seed analyses of one figure panel into its numeric
//! summary (each start's mean curve over its runs shown stationary, key numbers, flags), and `render`
//! draws it (PNG + SVG) beside a copy of the summary. What each simulation kind reads and how it
//! summarises is its own module in `stages::panels`.
//!
//! Key numbers of a replicated curve are the verdicts' estimates (`claims::estimate_of`): each
//! run's own value, a 95 % interval over the runs shown stationary, stratified over the starts.

use super::panel_file::{ColourLimits, PanelFile};
pub use super::panels::PanelParams;
use super::panels::{replicates, simulation_kind, SimulationKind, Summarising};
use super::{read_json, sig, write_json};
use crate::config::PanelKind;
use crate::pipeline::role::Port;
use crate::pipeline::role::Role;
use crate::pipeline::{RunCtx, Stage};
use anyhow::{bail, Result};
use serde::{Deserialize, Serialize};

pub use super::replicates::run_info;
pub use crate::claims::replicates::{ReplicateSet, RunInfo, SqReplicates, BOX_SCALE};

/// The replicate sets of a simulation panel, one per start (the second start's roles are
/// `alt/`).
fn replicate_sets(ctx: &RunCtx, p: &PanelParams, kind: &dyn SimulationKind) -> Result<Vec<ReplicateSet>> {
    let reps = replicates(ctx);
    let mut sets = Vec::new();
    for (k, start) in p.starts.iter().enumerate() {
        let alt = k > 0;
        let mut set = ReplicateSet { start: start.clone(), ..Default::default() };
        // this start's analyses / stationary parts, optionally of one box
        let pick = |stationary: bool, size: Option<usize>| -> Vec<(Role, std::path::PathBuf)> {
            reps.iter()
                .filter(|(r, _)| {
                    let x = r.replicate();
                    x.alt == alt && matches!(r, Role::Stationary(_)) == stationary && (size.is_none() || x.size == size)
                })
                .map(|(r, d)| (*r, d.to_path_buf()))
                .collect()
        };
        // the runs behind the replicates (a kind with several boxes keeps one box's)
        for (role, d) in pick(true, None) {
            set.runs.push(run_info(&role.to_string(), &d)?);
        }
        kind.read_start(&mut set, &pick, p)?;
        sets.push(set);
    }
    Ok(sets)
}

pub use crate::summary::KeyNumber;

pub struct PanelSummary;

impl Stage for PanelSummary {
    fn id(&self) -> &'static str {
        crate::stages::StageId::Panel.as_str()
    }
    fn version(&self) -> u32 {
        // 2: key numbers carry their bootstrap interval; 3: replicate sets per start, verdicts;
        // 4: drift panels report the starts' convergence; 5: runs carry their stationary means;
        // 6: S(q) replicates carry their runs' stationarity; 7: typed summaries (crate::summary):
        // a key number without a bootstrap interval omits it instead of writing null; 8: g(r)
        // replicate sets carry each run's g_cross, g_all and cell spacing; declared claims;
        // 9: Bonferroni on both verdicts of negative_only_beyond, the band's signs as found;
        // 10: curves per start and run (rejected runs marked), key numbers the verdicts'
        // estimates (95 % CI over the runs shown stationary); 11: a crossover band's verdict
        // row names the window its estimate is at; 13: a Near claim's paper value names its
        // tolerance; 14: a claim decided by a count of runs reports the stratified estimate
        // over its starts (the key numbers' estimator); 15: r at the largest window names the
        // window in its paper value; drift keys over the runs shown stationary in each observable;
        // 16: a paper value carries its unit (3.5 D); 17: verdicts under their rules' calibration,
        // runs counted per panel
        17
    }
    fn describe(&self) -> &'static str {
        "a panel's numeric summary: replicate mean +- SEM, key numbers, flags"
    }
    fn run(&self, ctx: &RunCtx) -> Result<()> {
        let p: PanelParams = ctx.params()?;
        let kind = simulation_kind(p.kind)
            .ok_or_else(|| anyhow::anyhow!("panel kind {:?} has no simulation summary", p.kind))?;
        let mut flags: Vec<String> = Vec::new();
        let sets = if kind.replicated() { replicate_sets(ctx, &p, kind)? } else { Vec::new() };
        let mut verdicts = crate::claims::evaluate_all(&p.claims, &|name: &str| {
            (name == p.panel).then(|| crate::claims::PanelView::of_sets(sets.clone()))
        });
        // a rule that fails its calibration decides nothing here either; Holm's correction
        // runs over the whole family of claims (`check`), not one panel's
        super::calibration::CalibrationFile::of_input(ctx)?.apply(&mut verdicts);
        for v in &mut verdicts {
            v.holm = None;
        }
        // the starts are pooled on the figure where the panel's own claims pool them
        let pooled = verdicts.iter().any(|v| v.starts_agree == Some(true));
        let body = kind.summarise(&Summarising { ctx, p: &p, sets: &sets, pooled }, &mut flags)?;
        PanelFile {
            panel: p.panel,
            preset: p.preset,
            caption: p.caption,
            source: p.source,
            body,
            flags,
            replicates: Some(sets),
            verdicts: Some(verdicts),
            colour_limits: None,
        }
        .write(&ctx.out_file("panel.json"))
    }
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RenderParams {
    pub panel: String,
    pub kind: PanelKind,
    /// The paper's values of the claims on this panel (absent: an unchecked panel, whose key
    /// then holds no `paper` entry).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub paper: Vec<crate::summary::PaperBand>,
    /// The panel drawn in grey behind this one (input `compare/summary`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub compare: Option<String>,
    /// The symbols of the claims decided by this panel alone (claim -> `r(1 D)`): their
    /// verdicts, from the summary, are printed on the figure.
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub symbols: std::collections::BTreeMap<String, String>,
    /// Those of its claims that its box cannot test, with why ([`crate::config::Config::box_cannot_test`]):
    /// known before any run, printed with their marks.
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub untestable: std::collections::BTreeMap<String, String>,
}

impl RenderParams {
    /// A panel drawn without the paper's values or verdict marks (a study, a sweep, a panel
    /// drawn behind another).
    pub fn unchecked(panel: &str, kind: PanelKind) -> RenderParams {
        RenderParams {
            panel: panel.to_string(),
            kind,
            paper: vec![],
            compare: None,
            symbols: Default::default(),
            untestable: Default::default(),
        }
    }
}

pub struct Render;

/// The verdicts of the panel's own claims, as the figure prints them (`r(1 D) > 0: reproduced`),
/// in claim order.
fn verdict_marks(p: &RenderParams, s: &PanelFile) -> Vec<crate::summary::VerdictMark> {
    let rows = s.verdicts.as_deref().unwrap_or_default();
    p.symbols
        .iter()
        .filter_map(|(claim, symbol)| {
            let row = rows.iter().find(|r| r.claim == *claim)?;
            // the paper's value, named as the paper's: `d*: paper 3.5 D (tolerance ± 1.5 D)`, or as a
            // relation, `r(1 D) > 0`; then ours, the estimate the verdict used, or each start's
            // where the starts were not pooled
            // a number keeps its unit and its ± on its line (no-break spaces: "± 1.5 D")
            let paper = row.paper.replace(" D", "\u{a0}D").replace("± ", "±\u{a0}");
            let eq = if paper.starts_with(|ch: char| ch.is_ascii_digit()) { ": paper " } else { " " };
            let one = |e: &crate::analysis::verdict::Estimate| match (e.mean, e.half_width) {
                (Some(m), Some(h)) => Some(format!("{} (95 % CI, n {})", pm_text(m, h), e.n)),
                (Some(m), None) => Some(format!("{} (n {})", sig_text(m), e.n)),
                _ => None,
            };
            let starts: Vec<String> =
                row.per_start.iter().filter_map(|s| Some(format!("{} {}", s.start, one(&s.estimate)?))).collect();
            let ours = match row.estimate.as_ref().and_then(one) {
                Some(o) => format!("; ours {o}"),
                // no run usable: the panel's note says so once
                None if row.runs_used == 0 => String::new(),
                None if !starts.is_empty() => format!("; ours {}", starts.join(", ")),
                None => format!("; n {} of {}", row.runs_used, row.runs),
            };
            // the starts' disagreement stays with the estimate it qualifies (one header entry)
            let apart = match (row.starts_agree, ours.is_empty()) {
                (Some(false), false) => ", starts apart",
                (Some(false), true) => "; starts apart",
                _ => "",
            };
            let why = p.untestable.get(claim).map(|w| format!("; {w}")).unwrap_or_default();
            Some(crate::summary::VerdictMark {
                claim: claim.clone(),
                label: format!("{symbol}{eq}{paper}{ours}{apart}{why}").trim_start().to_string(),
                verdict: row.verdict,
            })
        })
        .collect()
}

/// A number with two significant digits, as a verdict mark prints it (the tables and the JSON
/// carry more).
fn sig_text(x: f64) -> String {
    let digits = decimals_for(x);
    format!("{x:.digits$}")
}
/// The decimals that give `x` two significant digits.
fn decimals_for(x: f64) -> usize {
    if x == 0.0 || !x.is_finite() {
        0
    } else {
        (1 - x.abs().log10().floor() as i32).max(0) as usize
    }
}
/// `m ± h` with the half-width at two significant digits and the mean to the same decimal.
fn pm_text(m: f64, h: f64) -> String {
    let digits = decimals_for(h);
    format!("{m:.digits$} ± {h:.digits$}")
}

/// [`panel_data`] with the panel it is compared with (its summary in `compare`) attached.
fn panel_data_compared(
    p: &RenderParams,
    s: &PanelFile,
    traj: Option<&std::path::Path>,
    compare: Option<&std::path::Path>,
) -> Result<crate::summary::PanelData> {
    let mut d = panel_data(p, s, traj)?;
    if let (Some(name), Some(dir)) = (&p.compare, compare) {
        let cs = PanelFile::read(&dir.join("panel.json"))?;
        let cp = RenderParams::unchecked(name, p.kind);
        d.compare = Some(Box::new(panel_data(&cp, &cs, None)?));
    }
    Ok(d)
}

/// The typed figure data of a paper panel: its summary's curves and key numbers, and for a
/// pressure map the last snapshot of its run (read here, so the renderer reads no files).
fn panel_data(p: &RenderParams, s: &PanelFile, traj: Option<&std::path::Path>) -> Result<crate::summary::PanelData> {
    use crate::summary::{Figure, MapField, PanelBody as B, PanelData};
    let figure = match &s.body {
        B::Gr { curves, key_numbers } | B::ExpGr { curves, key_numbers } => Figure::Gr {
            curves: curves.clone(),
            keys: key_numbers.clone(),
            too_few_cells: s.flags.iter().any(|f| f.starts_with("too_few_cells")),
        },
        B::Wincorr { curves, key_numbers } | B::ExpWincorr { curves, key_numbers } => {
            Figure::Wincorr { curves: curves.clone(), keys: key_numbers.clone() }
        }
        B::Sq { curves, key_numbers } => Figure::Sq { curves: curves.clone(), keys: key_numbers.clone() },
        B::GlobalDensitySpeed { curves, .. } => Figure::GlobalDensitySpeed { curves: curves.clone() },
        B::CoarseMaps { curves, .. } => Figure::CoarseMaps { curves: curves.clone() },
        B::BismPressureMap { curves, .. } => Figure::StressMap { curves: curves.clone() },
        B::PressureMap { .. } => {
            let dir = traj.ok_or_else(|| anyhow::anyhow!("panel `{}`: a pressure map needs its run", p.panel))?;
            let t = super::simulate::read_field_times(dir)?;
            let fields = super::analyses::painted_fields(dir, crate::config::PressureField::Osm, &t)?;
            let (_, owners) = super::simulate::read_fields(dir, "owner")?;
            let run: super::simulate::RunSummary = read_json(&dir.join("run.json"))?;
            let last =
                |a: &ndarray::Array3<f64>| a.outer_iter().last().map(|f| f.iter().copied().collect::<Vec<f64>>());
            Figure::PressureMap {
                map: MapField {
                    values: last(&fields).unwrap_or_default(),
                    owner: last(&owners),
                    n: fields.dim().1,
                    diameter: 2.0 * run.spec.model.radius,
                },
            }
        }
        B::Drift { .. } => bail!("panel `{}`: a drift panel is drawn by its own figure", p.panel),
    };
    Ok(PanelData {
        panel: p.panel.clone(),
        preset: s.preset.clone(),
        source: s.source.clone(),
        flags: s.flags.clone(),
        paper: p.paper.clone(),
        verdicts: verdict_marks(p, s),
        figure,
        compare: None,
    })
}

impl Stage for Render {
    fn id(&self) -> &'static str {
        crate::stages::StageId::Render.as_str()
    }
    fn version(&self) -> u32 {
        // 104: an excluded point's bar cut at the axes loses its caps and is counted as
        // cut; 103: key numbers in legends carry their unit (D); 102: a mark keeps ± with its
        // number; 101: and a unit; 100: paper values with their unit; 99: drift panels size
        // their tick-label area to the widest label; 98: a composite's caption names the
        // claims read with other figures; 97: block means named as such in the drift key;
        // 96: a start's n kept on one key line; 95: drift keys give each start's n, symbols
        // name the depletion's range and r(1 D); 94: an experimental stress map's title names
        // the field, not its formula (on the colour bar); 93: drift key entries wrapped with
        // a hanging indent; 92: drift figures at 7 pt with a key wrapped to its width, as
        // tall as it needs;
        // 91: a length study's axis names the run length without its key;
        // 90: drift figures typeset their observables' names; 89: drift figures call the starts
        // consistent, not "agree", and say which test;
        // 88: a missing pooled key number says it is the estimate over both starts;
        // 87: pressures typeset (Pₒₛₘ), the segregation length and cross g(r) by name, an S(q)
        // panel names its stationarity test;
        // 85: hollow windows named in the header, a horizontal bar reaching zero on a log
        // axis cut without caps and counted;
        // 84: legends inside the axes opaque, a grown plot keeps its legend below;
        // 83: a line plot grows past 760 px to keep 360 px of data under a tall header, a log
        // axis spanning under about two decades ticks at 1-2-5;
        // 82: a start with one run says it has no interval; 76-81: header and legend rows packed by the font's glyph advances; a legend taller than LEGEND_INSIDE of the plot goes below the axes (dashed and
        // bracket keys as drawn), error bars beyond BAR_REACH spans of the points are cut (no
        // cap) and counted, a claim's mark starts a header row, marks print half-widths to two significant digits,
        // S(q) titles name their source;
        // 75: unnamed curves have no legend row, one note where no box has a stationary run; 74: tables written by the parquet crate (snappy); 73: legend room from its height in pixels against the plot's, S(q) boxes with no stationary run share one legend entry, the study's worst-|z| panel draws partial settings hollow, colour limits name their scale as an enum; 72: study cost axes tick at 1, 2, 5 within two decades; 69-71: legend room grows with its entries, S(q) legends lower left, "none stationary" in legends; 67-68: study panels put the reference value under their title, the swept key reads "swept"; 65-66: one note for the boxes with no stationary run; 62-64: heat maps as one raster in SVG and PDF, cell outlines as opaque polylines; 61: PDFs with the regular face first (deterministic); 60: S(q) with a wavelength axis on top; 59: caption wording; 58: bold faces from the bundled DejaVu Sans Bold; 57: drift figures at 17.8 cm, names typeset, the agreement rule stated; 49-56: both starts, rejected runs grey, our interval as a bracket, paper labels in the
        // legend, units D = 2R; 48: internal tidying, same bytes (a rerun that checks it); 47: x ranges hold the horizontal error bars; 46: drift figures from typed data (same
        // bytes); 45: verdicts as marks (the key in the caption); 44: paper labels lower, clear
        // of a top legend; 43: notes in the header under the title (off the data), headroom
        // for a top legend, compared curves dashed, legend text padded, verdicts marked ✓ ? ✗;
        // 41-42: mark labels clear of the note, verdicts right of the y label; 39-40: the
        // verdicts of the panel's own claims under its title
        // 38: the SVG drawn into memory, then written (same bytes)
        // 37: SVG text names the bundled font (DejaVu Sans); excluded points greyed and out of
        // the axis range; each seed's r(d) behind the mean; a compared panel in grey
        // 35: study panels h and i draw their letter first (SVG element order only)
        // 24: heat maps in viridis / cool-warm about 0, colour bar as tall as the map with its
        // clipping marked, scale bar, limits in the JSON; drift tick decimals; overlap fixes
        // 22-23: study figures redrawn (one panel per key number, z against the setting), every
        // panel's curves also as <panel>.parquet
        // 3: axis ranges from values without error bars, experimental titles, mark labels
        // clear of the legend, flagged points off the line; 4: capless bars on dense curves; 5: tick labels; 6: study plot on log axes; 7: study note; 8: heat maps label x and y separately; 9: heat maps keep the aspect ratio; 10: study plots relative errors of all key numbers with error bars; 11: y range includes points whose bar reaches zero, short study note; 12: shorter study note; 13: linear cost axis inside one decade; 14: drift figures, zero ticks; 15: exp r(d) axis names the statistic; 16: titles name the pressure; 17: drift panels keep their last tick; 18: paper bands, 7 pt text, stacked mark labels; 19: heat maps tick 5 times, shortest labels; 20: paper labels inside, titles name the condition; 21: colour-bar label 7 pt
        104
    }
    fn describe(&self) -> &'static str {
        "draw a panel (PNG + SVG) beside its numeric summary JSON"
    }
    fn run(&self, ctx: &RunCtx) -> Result<()> {
        let p: RenderParams = ctx.params()?;
        let summary_dir = ctx.input(Port::Summary)?;
        let table = ctx.out_file(&format!("{}.parquet", p.panel));
        let out = ctx.out_file(&format!("{}.json", p.panel));
        if p.kind == PanelKind::Study {
            // a study's summary is its own type (settings against key numbers)
            let s: crate::summary::StudySummary = read_json(&summary_dir.join("panel.json"))?;
            crate::figures::study::study_figure(&s, ctx.out, &p.panel)?;
            crate::tables::of_study(&s).write_parquet(&table)?;
            return write_json(&out, &serde_json::to_value(&s)?);
        }
        let mut summary = PanelFile::read(&summary_dir.join("panel.json"))?;
        match &summary.body {
            crate::summary::PanelBody::Drift { curves, .. } => {
                let d = crate::summary::DriftData {
                    panel: p.panel.clone(),
                    description: summary.source.description().to_string(),
                    curves: curves.clone(),
                };
                crate::figures::drift::drift_figure(&d, ctx.out, &p.panel)?;
            }
            _ => {
                let input = |r: Port| ctx.input(r).ok();
                let d = panel_data_compared(&p, &summary, input(Port::Traj), input(Port::CompareSummary))?;
                let plot = crate::figures::plot_of(&d);
                crate::figures::render_plot(&plot, ctx.out, &d.panel)?;
                if let Some(t) = crate::tables::of_panel(&d) {
                    t.write_parquet(&table)?;
                }
                // a map's colour limits (and how much of the field they clip) beside its numbers
                if let crate::figures::Plot::Heat(h) = &plot {
                    let (lo, hi, below, above) = crate::figures::heat_limits(h);
                    summary.colour_limits = Some(ColourLimits {
                        low: sig(lo, 6),
                        high: sig(hi, 6),
                        clipped_below: sig(below, 4),
                        clipped_above: sig(above, 4),
                        scale: h.scale_kind,
                    });
                }
            }
        }
        summary.write(&out)
    }
}

/// One panel of a composite figure.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CompositeEntry {
    pub letter: String,
    pub render: RenderParams,
    pub caption: String,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CompositeParams {
    pub figure: String,
    pub preset: String,
    pub panels: Vec<CompositeEntry>,
    /// The claims that read two or more of its panels and nothing outside it (with the
    /// prerequisites they need, all inside it): decided from its panels' files, their verdicts
    /// in its caption.
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub across: std::collections::BTreeMap<String, crate::config::Claim>,
    /// The claims that read its panels and panels of other figures, in words (what they say,
    /// the letters here and the panels elsewhere), for its caption.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub elsewhere: Vec<String>,
}

impl CompositeParams {
    /// The claims of `claims` a composite of `panels` decides across them: every panel they
    /// read (and every panel their prerequisites read) among `panels`, two or more of them for
    /// the claim itself; their prerequisites come along, to be decided first.
    pub fn across_of(
        claims: &std::collections::BTreeMap<String, crate::config::Claim>,
        panels: &[String],
    ) -> std::collections::BTreeMap<String, crate::config::Claim> {
        let inside = |c: &crate::config::Claim| c.panels().iter().all(|p| panels.iter().any(|q| q == p));
        let mut out = std::collections::BTreeMap::new();
        for name in claims.iter().filter(|(_, c)| c.panels().len() > 1 && inside(c)).map(|(n, _)| n) {
            let mut todo = vec![name.as_str()];
            let mut need = std::collections::BTreeMap::new();
            while let Some(n) = todo.pop() {
                let Some(cl) = claims.get(n) else { continue };
                if need.insert(n.to_string(), cl.clone()).is_none() {
                    todo.extend(cl.requires.iter().map(String::as_str));
                }
            }
            if need.values().all(inside) {
                out.extend(need);
            }
        }
        out
    }

    /// The claims of `claims` that read some of `panels` and panels outside them, in words:
    /// "what it says (a, with fig4d)".
    pub fn elsewhere_of(
        claims: &std::collections::BTreeMap<String, crate::config::Claim>,
        panels: &[String],
    ) -> Vec<String> {
        let here = |p: &str| panels.iter().any(|q| q == p);
        claims
            .values()
            .filter_map(|c| {
                let ps = c.panels();
                let (inside, outside): (Vec<&str>, Vec<&str>) = ps.iter().copied().partition(|p| here(p));
                (!inside.is_empty() && !outside.is_empty()).then(|| {
                    let letters: Vec<&str> = inside.iter().map(|p| p.get(4..).unwrap_or(p)).collect();
                    format!("{} ({}, with {})", c.text, letters.join(", "), outside.join(", "))
                })
            })
            .collect()
    }
}

/// A paper figure as one lettered composite of its panels (inputs `<letter>/summary`, and
/// `<letter>/traj` for a pressure map).
pub struct CompositeStage;

impl Stage for CompositeStage {
    fn id(&self) -> &'static str {
        crate::stages::StageId::Composite.as_str()
    }
    // The composite draws its panels with the render stage's code, so its version is its own
    // (x 1000) plus the render stage's: a change of either reruns it.
    fn version(&self) -> u32 {
        1000 + Render.version()
    }
    fn describe(&self) -> &'static str {
        "a paper figure: its panels lettered, at journal width (PNG, SVG, PDF)"
    }
    fn run(&self, ctx: &RunCtx) -> Result<()> {
        let p: CompositeParams = ctx.params()?;
        let mut panels = Vec::new();
        // panel -> (its letter, its view for the claims read across panels)
        let mut views = std::collections::BTreeMap::new();
        for e in &p.panels {
            let s = PanelFile::read(&ctx.input_named(&Port::Summary.of_panel(&e.letter))?.join("panel.json"))?;
            views.insert(e.render.panel.clone(), (e.letter.clone(), s.view()));
            let input = |r: Port| ctx.input_named(&r.of_panel(&e.letter)).ok();
            panels.push(crate::figures::composite::Lettered {
                letter: e.letter.clone(),
                data: panel_data_compared(&e.render, &s, input(Port::Traj), input(Port::CompareSummary))?,
                caption: e.caption.clone(),
            });
        }
        // the claims read across its panels, from the same panel files the panels are drawn from
        let mut rows = crate::claims::evaluate_all(&p.across, &|name: &str| views.get(name).map(|v| v.1.clone()));
        super::calibration::CalibrationFile::of_input(ctx)?.apply(&mut rows);
        let across = rows
            .iter()
            .filter(|r| p.across[&r.claim].panels().len() > 1)
            .map(|r| {
                let letters: Vec<String> =
                    p.across[&r.claim].panels().iter().filter_map(|q| views.get(*q).map(|v| v.0.clone())).collect();
                crate::summary::VerdictMark {
                    claim: r.claim.clone(),
                    label: format!("{} ({})", r.text, letters.join(", ")),
                    verdict: r.verdict,
                }
            })
            .collect();
        let c = crate::figures::composite::Composite {
            figure: p.figure.clone(),
            preset: p.preset,
            panels,
            across,
            elsewhere: p.elsewhere.clone(),
        };
        crate::figures::composite::render(&c, ctx.out, &p.figure)
    }
}
