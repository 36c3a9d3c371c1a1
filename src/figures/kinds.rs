//! Each panel kind's recipe: its typed summary as a line plot or a heat map.

use super::heat::{draw_heat, heat_map, median, ColourScale, HeatMap};
use super::line::{draw_lines, line_plot, LinePlot, Series};
use super::style::{finite_range, COMPARED, PALETTE, REJECTED};
use crate::summary::{Figure, PanelData};
use anyhow::Result;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// The plot of one paper panel from its typed data. Pure: reads no files.
pub fn plot_of(d: &PanelData) -> Plot {
    let mut plot = plot_of_own(d);
    if let (Some(other), Plot::Line(p)) = (&d.compare, &mut plot) {
        if let Plot::Line(o) = plot_of_own(other) {
            // the compared panel's mean curves in grey, drawn first (behind); of a g(r) only the
            // cross curve, which carries the segregation length
            let scenario = other.source.scenario_name();
            let grey: Vec<Series> = o
                .series
                .into_iter()
                .filter(|s| !matches!(other.figure, Figure::Gr { .. }) || s.name.starts_with("cross"))
                // its curves only (not its brackets, nor a start none of whose runs is stationary)
                .filter(|s| s.x.len() > 1 && s.color != REJECTED)
                .map(|s| Series {
                    name: format!(
                        "{scenario} ({}){}",
                        other.panel,
                        s.name
                            .split_once(',')
                            .map(|x| format!(",{}", x.1.split(':').next().unwrap_or("")))
                            .unwrap_or_default()
                    ),
                    color: COMPARED,
                    // its trusted points only
                    y: (0..s.y.len()).map(|i| if s.is_hollow(i) { f64::NAN } else { s.y[i] }).collect(),
                    err: vec![],
                    hollow: vec![],
                    dashed: true,
                    ..s
                })
                .collect();
            p.series.splice(0..0, grey);
        }
    }
    plot
}
/// A replicated simulated curve as its verdicts read it: every run behind (those the
/// stationarity test rejected in grey), then the stratified mean over both starts with its 95 %
/// CI where the panel's claims pool them (each start's mean as a plain line), else each start's
/// mean with its 95 % CI (the second start dashed); a start none of whose runs is stationary
/// is drawn as its runs' grey mean, which decides nothing.
pub(crate) fn start_series(
    x: &[f64],
    by: &crate::summary::ByStart,
    pooled: &[f64],
    hollow: &[bool],
    what: &str,
    colours: &[RGBColor; 2],
) -> (Vec<Series>, Vec<Series>) {
    let k_of = |start: &str| by.starts.iter().position(|s| s.start == start).unwrap_or(0).min(1);
    let behind = by
        .runs
        .iter()
        .map(|r| Series {
            x: x.to_vec(),
            y: r.y.iter().enumerate().map(|(i, v)| if hollow.get(i) == Some(&true) { f64::NAN } else { *v }).collect(),
            color: if r.stationary { colours[k_of(&r.start)] } else { REJECTED },
            ..Default::default()
        })
        .collect();
    let mut series = Vec::new();
    for (k, c) in by.starts.iter().enumerate() {
        let dashed = k > 0;
        if c.used == 0 {
            let mine: Vec<&crate::summary::RunCurve> = by.runs.iter().filter(|r| r.start == c.start).collect();
            let mean = (0..x.len())
                .map(|i| {
                    let v: Vec<f64> =
                        mine.iter().filter_map(|r| r.y.get(i).copied()).filter(|v| v.is_finite()).collect();
                    if v.is_empty() {
                        f64::NAN
                    } else {
                        v.iter().sum::<f64>() / v.len() as f64
                    }
                })
                .collect();
            series.push(Series {
                name: format!("{what}, {}: none stationary (of {})", c.start, c.runs),
                x: x.to_vec(),
                y: mean,
                hollow: hollow.to_vec(),
                dashed: true,
                color: REJECTED,
                ..Default::default()
            });
            continue;
        }
        let of = if c.used < c.runs { format!("{} of {}", c.used, c.runs) } else { c.used.to_string() };
        series.push(Series {
            name: if by.pooled {
                format!("{what}, {} (n {of})", c.start)
            } else if c.used < 2 {
                // one run gives a curve but no interval
                format!("{what}, {}: one run, no interval (n {of})", c.start)
            } else {
                format!("{what}, {}: mean, 95 % CI (n {of})", c.start)
            },
            x: x.to_vec(),
            y: c.y.clone(),
            err: if by.pooled { vec![] } else { c.ci95.clone() },
            hollow: hollow.to_vec(),
            dashed,
            color: colours[k.min(1)],
            ..Default::default()
        });
    }
    if by.pooled {
        series.push(Series {
            name: format!("{what}, both starts pooled: mean, 95 % CI"),
            x: x.to_vec(),
            y: pooled.to_vec(),
            err: by.ci95.clone(),
            hollow: hollow.to_vec(),
            color: BLACK,
            ..Default::default()
        });
    }
    (series, behind)
}
/// Where two or more boxes' starts have no stationary run, their grey means look alike: one
/// legend entry names them all ("L = 400, 800, both starts: none stationary") and the others
/// are drawn unnamed.
pub(crate) fn merge_rejected(series: &mut [Series], curves: &crate::summary::SqCurves) {
    let mut boxes: Vec<usize> = Vec::new();
    let mut starts: Vec<String> = Vec::new();
    let mut runs: Vec<usize> = Vec::new();
    let mut rejected = 0;
    for z in &curves.sizes {
        for c in z.by_start.iter().flat_map(|b| &b.starts).filter(|c| c.used == 0) {
            rejected += 1;
            if !boxes.contains(&z.box_size) {
                boxes.push(z.box_size);
            }
            if !starts.contains(&c.start) {
                starts.push(c.start.clone());
            }
            if !runs.contains(&c.runs) {
                runs.push(c.runs);
            }
        }
    }
    // one entry only where it names exactly the sets drawn: every start of every named box
    if rejected < 2 || rejected != boxes.len() * starts.len() {
        return;
    }
    let (lo, hi) = (runs.iter().min().copied().unwrap_or(0), runs.iter().max().copied().unwrap_or(0));
    let each = if lo == hi { format!("of {lo} each") } else { format!("of {lo} to {hi} each") };
    // the run counts where they fit on the legend's one line; there are two starts at most
    let boxes = boxes.iter().map(|b| b.to_string()).collect::<Vec<_>>().join(", ");
    let starts = if starts.len() == 1 { starts[0].clone() } else { "both starts".to_string() };
    let long = format!("L = {boxes}, {starts}: none stationary ({each})");
    let name = if long.chars().count() <= 44 { long } else { format!("L = {boxes}, {starts}: none stationary") };
    let mut first = true;
    for s in series.iter_mut().filter(|s| s.color == REJECTED && s.name.contains(": none stationary")) {
        s.name = if first { name.clone() } else { String::new() };
        first = false;
    }
}
/// Our key number as a bracket (its 95 % CI) below the curves of a linear-y plot, named in the
/// legend, so that it sits beside the paper's band without text on the data. None: no value.
pub(crate) fn bracket(name: &str, k: &crate::summary::KeyNumber, series: &[Series]) -> Option<Series> {
    let v = k.value?;
    let e = k.err.unwrap_or(0.0);
    bracket_at(name, v, e, e, series, false)
}
/// A bracket at `x` reaching `left` and `right`, below the lowest point of `series`.
pub(crate) fn bracket_at(name: &str, x: f64, left: f64, right: f64, series: &[Series], log_y: bool) -> Option<Series> {
    let ys = series.iter().flat_map(|s| {
        (0..s.y.len()).filter(|&i| !s.is_hollow(i)).flat_map(move |i| {
            let e = s.err.get(i).copied().filter(|e| e.is_finite()).unwrap_or(0.0);
            [s.y[i] - s.err_below(i, e), s.y[i] + e]
        })
    });
    let (lo, hi) = finite_range(ys, log_y);
    if !(lo.is_finite() && hi.is_finite() && x.is_finite()) {
        return None;
    }
    let y = if log_y { lo / (hi / lo).max(1.0 + 1e-9).powf(0.06) } else { lo - 0.06 * (hi - lo).max(1e-9) };
    Some(Series {
        name: name.into(),
        x: vec![x],
        y: vec![y],
        xerr: vec![right],
        xerr_lo: vec![left],
        color: BLACK,
        ..Default::default()
    })
}
/// Why a key number has no value: no run has it (an experiment: not in range), or a start
/// has no stationary run with it (the stratified estimate needs both).
pub(crate) fn missing_key(symbol: &str, k: &crate::summary::KeyNumber) -> String {
    if k.per_start.is_empty() {
        return format!("{symbol}: none in range");
    }
    let per: Vec<String> = k.per_start.iter().map(|p| format!("{} {}", p.start, p.estimate.n)).collect();
    format!("{symbol}: no estimate over both starts (runs with one: {})", per.join(", "))
}
/// How an S(q) panel names its stationarity test: the box-scale density modes, where the other
/// panels test their own observables.
const SQ_TEST: &str = " in the box-scale modes";
/// The panel's notes: `extra`, then the flags a reader must see on the figure (no run
/// stationary).
pub(crate) fn notes(d: &PanelData, extra: Option<&str>) -> Option<String> {
    // where no run is stationary, that alone is the note (nothing else was estimated)
    let none = d.flags.iter().any(|f| f.starts_with("no run stationary"));
    let mut v: Vec<String> = extra.filter(|_| !none).map(|e| vec![e.to_string()]).unwrap_or_default();
    // one line for the boxes that have none ("L = 400, 800: ..."), not one per box
    let mut boxes = Vec::new();
    for f in &d.flags {
        if let Some(l) =
            f.strip_prefix("L=").and_then(|r| r.split(':').next()).filter(|_| f.contains("no run stationary"))
        {
            boxes.push(l.to_string());
        } else if f.contains("no run stationary") {
            v.push(f.split(" (").next().unwrap_or(f).to_string());
        }
    }
    if !boxes.is_empty() {
        // every box without one: the legend names them, the note says what it means (and by
        // which test: S(q) reads the box-scale modes, not the observables b and d read)
        let all = matches!(&d.figure, Figure::Sq { curves, .. } if curves.sizes.len() == boxes.len());
        v.push(if all {
            format!("no run stationary{}: decides nothing", SQ_TEST)
        } else {
            format!("L = {}: none stationary{}, decides nothing", boxes.join(", "), SQ_TEST)
        });
    }
    (!v.is_empty()).then(|| v.join("; "))
}
/// The length unit of a panel's axes: the cell diameter D in lattice units and the measured
/// cell spacing for a simulation, measured cell diameters for an experiment.
pub(crate) fn length_unit(d: &PanelData) -> String {
    d.source.length_unit().unwrap_or_else(|| "cell diameters".into())
}
pub(crate) fn plot_of_own(d: &PanelData) -> Plot {
    let (panel, preset) = (d.panel.as_str(), d.preset.as_str());
    match &d.figure {
        Figure::Gr { curves: c, keys, too_few_cells } => gr_plot(d, c, keys, too_few_cells),
        Figure::Wincorr { curves: c, keys } => wincorr_plot(d, c, keys),
        Figure::Sq { curves, keys } => sq_plot(d, curves, keys),
        Figure::PressureMap { map } => Plot::Heat(HeatMap {
            title: format!("{panel}: per-cell pressure {} ({preset})", crate::config::PressureField::Osm.symbol()),
            field: map.values.clone(),
            owner: map.owner.clone(),
            nx: map.n,
            ny: map.n,
            range: None,
            // (the map is painted from Pₒₛₘ whatever the panel's pressure field)
            // high and low pressure are ranks (the top and bottom fractions of the cells), and
            // Pₒₛₘ is negative throughout: the scale diverges about the median cell
            scale_kind: ColourScale::Diverging { centre: median(&map.values) },
            unit_label: format!("{} (lattice units; white: median)", crate::config::PressureField::Osm.symbol()),
            axis_label: format!("({})", length_unit(d)),
            scale: 1.0 / map.diameter,
        }),
        Figure::GlobalDensitySpeed { curves: c } => Plot::Line(LinePlot {
            top_wavelength: false,
            title: format!("{panel}: global density vs speed"),
            x_label: "density (cells per 100 x 100 µm)".into(),
            y_label: "mean speed (µm/h)".into(),
            log_x: false,
            log_y: false,
            series: vec![Series {
                name: "frames binned by density (mean ± SD)".into(),
                x: c.density.clone(),
                y: c.speed.clone(),
                err: c.speed_sd.clone(),
                err_lo: vec![],
                xerr: c.density_sd.clone(),
                xerr_lo: vec![],
                hollow: vec![],
                dashed: false,
                color: PALETTE[0],
            }],
            h_line: None,
            v_marks: vec![],
            note: Some(format!("data: {}", d.source.dataset_name())),
            legend: SeriesLabelPosition::UpperRight,
            paper: vec![],
            behind: vec![],
            verdicts: vec![],
        }),
        Figure::CoarseMaps { curves: c } => {
            let range = if c.map.ends_with("percentile") { Some((0.0, 1.0)) } else { None };
            Plot::Heat(data_map(
                d,
                &c.unit,
                &c.unit,
                &c.field,
                (c.nx, c.ny),
                c.window_d,
                range,
                ColourScale::Sequential,
            ))
        }
        // the title names the field; its formula and unit are on the colour bar
        Figure::StressMap { curves: c } => Plot::Heat(data_map(
            d,
            "pressure, BISM",
            &c.unit,
            &c.field,
            (c.nx, c.ny),
            c.spacing_um / c.cell_diameter_um,
            None,
            ColourScale::Diverging { centre: 0.0 },
        )),
    }
}
/// The g(r) panel: each start's cross g(r) over its stationary runs, the high-high and low-low curves, the segregation length.
fn gr_plot(d: &PanelData, c: &crate::summary::GrCurves, keys: &crate::summary::GrKeys, too_few_cells: &bool) -> Plot {
    let (panel, preset) = (d.panel.as_str(), d.preset.as_str());
    let mk = |name: &str, y: &[f64], e: &[f64], i: usize| Series {
        name: name.into(),
        x: c.r.clone(),
        y: y.to_vec(),
        err: e.to_vec(),
        color: PALETTE[i],
        ..Default::default()
    };
    let seg = &keys.segregation_length;
    let (mut series, behind, mut v_marks) = match &c.by_start {
        // a simulation: high-high and low-low over the runs shown stationary (± SEM), the
        // cross curve, which carries the segregation length, as its verdict reads it
        Some(by) => {
            let both = if by.pooled { "both starts" } else { "stationary runs" };
            let mut v = vec![
                mk(&format!("high-high ({both}, ± SEM)"), &c.g_hh, &c.g_hh_sem, 1),
                mk(&format!("low-low ({both}, ± SEM)"), &c.g_ll, &c.g_ll_sem, 0),
            ];
            // without a stationary run there is no mean to draw
            v.retain(|s| s.y.iter().any(|y| y.is_finite()));
            let (cross, behind) = start_series(&c.r, by, &c.g_hl, &[], "cross", &[PALETTE[2], PALETTE[3]]);
            v.extend(cross);
            (v, behind, vec![])
        }
        None => {
            let mut marks = Vec::new();
            if let Some(v) = seg.value {
                marks.push((v, String::new()));
            }
            (
                vec![
                    mk("high-high", &c.g_hh, &c.g_hh_sem, 1),
                    mk("low-low", &c.g_ll, &c.g_ll_sem, 0),
                    mk("cross", &c.g_hl, &c.g_hl_sem, 2),
                ],
                vec![],
                marks,
            )
        }
    };
    if c.by_start.is_some() {
        series.extend(bracket(&format!("segregation length {}", seg.pm_in("D")), seg, &series));
    } else if let Some(v) = seg.value {
        // one field of view: the number in the legend, a line where it is
        series.push(Series { name: format!("segregation length {}", seg.pm_in("D")), ..Default::default() });
        v_marks = vec![(v, String::new())];
    }
    Plot::Line(LinePlot {
        top_wavelength: false,
        title: if d.source.is_simulation() {
            format!("{panel}: g(r) of {}-ranked cells{} ({preset})", d.source.pressure_name(), d.source.condition())
        } else {
            format!("{panel}: pressure g(r), BISM nodes ({})", d.source.dataset_name())
        },
        x_label: format!("r ({})", length_unit(d)),
        y_label: "g(r)".into(),
        log_x: false,
        log_y: false,
        series,
        h_line: Some(1.0),
        v_marks,
        note: notes(
            d,
            if seg.value.is_none() {
                Some(missing_key("seg. length", seg))
            } else if *too_few_cells {
                Some("flag: too few high/low cells per frame".into())
            } else {
                None
            }
            .as_deref(),
        ),
        legend: SeriesLabelPosition::UpperRight,
        paper: d.paper.clone(),
        verdicts: d.verdicts.clone(),
        behind,
    })
}

/// The r(d) panel: each start's mean over its stationary runs, the runs behind, the crossover.
fn wincorr_plot(d: &PanelData, c: &crate::summary::WincorrCurves, keys: &crate::summary::WincorrKeys) -> Plot {
    let (panel, preset) = (d.panel.as_str(), d.preset.as_str());
    let cross = &keys.crossover_d;
    let sim = d.source.is_simulation();
    let hollow: Vec<bool> = c.enough_windows.iter().map(|o| !o).collect();
    let (mut series, behind, v_marks) = match &c.by_start {
        Some(by) => {
            let (s, b) = start_series(&c.d, by, &c.r, &hollow, "r(d)", &[PALETTE[0], PALETTE[1]]);
            (s, b, vec![])
        }
        None => (
            vec![Series {
                name: "mean ± SEM over frames".into(),
                x: c.d.clone(),
                y: c.r.clone(),
                err: c.r_sem.clone(),
                hollow: hollow.clone(),
                color: PALETTE[0],
                ..Default::default()
            }],
            vec![],
            cross.value.map(|v| vec![(v, String::new())]).unwrap_or_default(),
        ),
    };
    if c.by_start.is_some() {
        series.extend(bracket(&format!("d* {}", cross.pm_in("D")), cross, &series));
    } else if cross.value.is_some() {
        series.push(Series { name: format!("d* {}", cross.pm_in("D")), ..Default::default() });
    }
    Plot::Line(LinePlot {
        top_wavelength: false,
        title: if sim {
            format!("{panel}: density-speed correlation{} ({preset})", d.source.condition())
        } else {
            format!("{panel}: density-speed correlation ({})", d.source.dataset_name())
        },
        x_label: format!("window size d ({})", length_unit(d)),
        y_label: "r of per-frame percentile ranks".into(),
        log_x: true,
        log_y: false,
        series,
        behind,
        h_line: Some(0.0),
        v_marks,
        note: {
            // excluded windows are drawn hollow: the header says why
            let few = hollow.iter().any(|h| *h).then(|| "hollow: too few windows a frame, excluded".to_string());
            let n = notes(d, cross.value.is_none().then(|| missing_key("d*", cross)).as_deref());
            match (n, few) {
                (Some(n), Some(f)) => Some(format!("{n}; {f}")),
                (n, f) => n.or(f),
            }
        },
        legend: SeriesLabelPosition::UpperLeft,
        paper: d.paper.clone(),
        verdicts: d.verdicts.clone(),
    })
}

/// The S(q) panel: one curve per box and start, the low-q peak.
fn sq_plot(d: &PanelData, curves: &crate::summary::SqCurves, keys: &crate::summary::SqKeys) -> Plot {
    let (panel, preset) = (d.panel.as_str(), d.preset.as_str());
    let mut series = Vec::new();
    let mut behind = Vec::new();
    let mut notes_sq = Vec::new();
    let mut any_tested = false;
    for (i, z) in curves.sizes.iter().enumerate() {
        let l = z.box_size;
        let colour = PALETTE[i % PALETTE.len()];
        match &z.by_start {
            Some(by) => {
                let (s, b) = start_series(&z.q, by, &z.s, &[], &format!("L = {l}"), &[colour, colour]);
                series.extend(s);
                behind.extend(b);
            }
            None => series.push(Series {
                name: format!("L = {l}"),
                x: z.q.clone(),
                y: z.s.clone(),
                err: z.s_sem.clone(),
                color: colour,
                ..Default::default()
            }),
        }
        let stationary = z.by_start.as_ref().is_none_or(|b| b.starts.iter().any(|s| s.used > 0));
        if z.low_q_wavelength.is_none() && stationary {
            notes_sq.push(format!("L={l}: low-q maximum in the unresolved bins"));
        }
        any_tested |= z.by_start.as_ref().is_some_and(|b| b.starts.iter().any(|s| s.used > 0));
    }
    if any_tested {
        notes_sq.insert(0, format!("runs shown: stationary{SQ_TEST}"));
    }
    merge_rejected(&mut series, curves);
    // the largest box's low-q peak as the claims read it, as a bracket in q
    if let Some(k) = &keys.low_q_wavelength {
        if let Some(v) = k.value {
            let q = |l: f64| 2.0 * std::f64::consts::PI / l;
            let e = k.err.unwrap_or(0.0);
            let (left, right) = (q(v) - q(v + e), if v > e { q(v - e) - q(v) } else { 0.0 });
            let name = format!("low-q peak λ {}", k.pm_in("D"));
            series.extend(bracket_at(&name, q(v), left, right, &series, true));
        }
    }
    Plot::Line(LinePlot {
        top_wavelength: true,
        title: format!("{panel}: S(q) of {} ({preset})", d.source.sq_of()),
        x_label: format!("q (rad / {})", length_unit(d)),
        y_label: "S(q) (arb. units)".into(),
        log_x: true,
        log_y: true,
        series,
        behind,
        h_line: None,
        v_marks: vec![],
        note: notes(d, Some(notes_sq.join("; ")).filter(|n| !n.is_empty()).as_deref()),
        // S(q) falls from the upper left: the lower left is free for the legend
        legend: SeriesLabelPosition::LowerLeft,
        paper: d.paper.clone(),
        verdicts: d.verdicts.clone(),
    })
}

/// A map of an experimental data set (no outlines), lengths in cell diameters; `what` is
/// named in the title, `unit` on the colour bar.
#[allow(clippy::too_many_arguments)]
pub(crate) fn data_map(
    d: &PanelData,
    what: &str,
    unit: &str,
    field: &[f64],
    (nx, ny): (usize, usize),
    scale: f64,
    range: Option<(f64, f64)>,
    scale_kind: ColourScale,
) -> HeatMap {
    HeatMap {
        title: format!("{}: {what} ({})", d.panel, d.source.dataset_name()),
        field: field.to_vec(),
        owner: None,
        nx,
        ny,
        unit_label: unit.to_string(),
        axis_label: "(cell diameters)".into(),
        scale,
        range,
        scale_kind,
    }
}
/// Draw one paper panel from its typed data (PNG + SVG).
pub fn render_panel(d: &PanelData, out: &Path) -> Result<()> {
    render_plot(&plot_of(d), out, &d.panel)
}
/// Draw a plot already built by [`plot_of`] to `<out>/<stem>.png` and `.svg`.
pub fn render_plot(plot: &Plot, out: &Path, stem: &str) -> Result<()> {
    match plot {
        Plot::Line(p) => line_plot(p, out, stem),
        Plot::Heat(h) => heat_map(h, out, stem),
    }
}
/// A panel's plot, before it is drawn to a file or into a composite.
pub enum Plot {
    Line(LinePlot),
    Heat(HeatMap),
}
impl Plot {
    pub(crate) fn set_title(&mut self, t: String) {
        match self {
            Plot::Line(p) => p.title = t,
            Plot::Heat(h) => h.title = t,
        }
    }
    pub(crate) fn title(&self) -> &str {
        match self {
            Plot::Line(p) => &p.title,
            Plot::Heat(h) => &h.title,
        }
    }
    /// The height (px) the plot asks for at width `W`: a line plot grows past `H` to keep its
    /// data area under a tall header; a heat map keeps `H`.
    pub(crate) fn height(&self) -> u32 {
        match self {
            Plot::Line(p) => super::line::natural_height(p, super::W),
            Plot::Heat(_) => super::H,
        }
    }
    /// Draw into an area (`svg`: a heat map's field as one raster, for an SVG).
    pub(crate) fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>, svg: bool) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        match self {
            Plot::Line(p) => draw_lines(area, p),
            Plot::Heat(h) => draw_heat(area, h, svg),
        }
    }
}
