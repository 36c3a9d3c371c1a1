//! Figures: one shared journal style (DejaVu Sans bundled, so no system fonts are needed),
//! a line-plot-with-error-bars renderer, the heat-map renderer (`heat`), and one function per panel
//! kind that turns a panel summary into PNG + SVG bytes.
//!
//! Sizes: 1000 x 760 px PNG, i.e. a 3.3 in journal column at 300 dpi; text 30-34 px (about
//! 7-8 pt at that size).

use crate::summary::{Figure, PanelData};
use anyhow::{anyhow, bail, Context, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

pub mod drift;
mod heat;
pub mod sweep;

use heat::{draw_heat, median};
pub use heat::{heat_limits, heat_map, ColourScale, HeatMap};

static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
/// Its bold face (composite letters and titles), so that bold is bold in the PNG and the PDF.
static FONT_BOLD: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans-Bold.ttf");
/// The font family every text names: the bundled font by name (so an SVG or the PDF made from
/// it asks for the font the PNG was drawn with), a generic fallback after it. Plotters looks
/// fonts up by this exact string, under which [`register_fonts`] registers the bytes.
pub(crate) const FAMILY: &str = "DejaVu Sans, sans-serif";

pub(crate) fn register_fonts() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        for (style, bytes) in [(FontStyle::Normal, FONT), (FontStyle::Bold, FONT_BOLD), (FontStyle::Italic, FONT)] {
            if plotters::style::register_font(FAMILY, style, bytes).is_err() {
                panic!("the bundled DejaVu Sans font did not load");
            }
        }
    });
}

pub const W: u32 = 1000;
pub const H: u32 = 760;
// plotters writes an SVG font-size of 0.806 x these sizes; at 1000 px for 8.6 cm (one column)
// 36 -> 29.0 px = 7.1 pt, 38 -> 30.6 px = 7.5 pt; at 2000 px for 17.8 cm, 7.3 and 7.7 pt
// (tests/suite/figures.rs measures it from the SVG)
const FONT_TICK: u32 = 36;
const FONT_AXIS: u32 = 38;
const FONT_TITLE: u32 = 38;

/// Colour-blind-safe palette (Okabe-Ito).
pub const PALETTE: [RGBColor; 6] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
];

/// One curve of a line plot.
pub struct Series {
    pub name: String,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub err: Vec<f64>,
    /// The bars' lower reach where it differs from the upper (an interval of a log-normal
    /// quantity); empty: `err` both ways.
    pub err_lo: Vec<f64>,
    /// Horizontal error bars (empty: none).
    pub xerr: Vec<f64>,
    /// Their left reach where it differs from the right (an interval in wavelength drawn on a
    /// q axis); empty: `xerr` both ways.
    pub xerr_lo: Vec<f64>,
    /// Points drawn hollow (e.g. too few windows): not data to trust.
    pub hollow: Vec<bool>,
    /// A dashed line (a compared panel's curve).
    pub dashed: bool,
    pub color: RGBColor,
}

impl Default for Series {
    fn default() -> Series {
        Series {
            name: String::new(),
            x: vec![],
            y: vec![],
            err: vec![],
            err_lo: vec![],
            xerr: vec![],
            xerr_lo: vec![],
            hollow: vec![],
            dashed: false,
            color: BLACK,
        }
    }
}

/// Height of a hand-drawn title, a header row, the gap between two header entries (px).
const TITLE_H: i32 = 48;
const HEADER_LINE: i32 = 40;
const HEADER_GAP: f64 = 40.0;
/// A legend's height per entry and its padding with the gap to the plot's edge (pixels, as
/// plotters draws a legend in FONT_TICK).
const LEGEND_ROW: f64 = 44.0;
const LEGEND_PAD: f64 = 28.0;

/// Width (px) of a text of `FONT_TICK`, estimated as the overlap test does (0.62 em a glyph).
fn text_width(t: &str) -> f64 {
    t.chars().count() as f64 * 0.62 * FONT_TICK as f64 * 0.806
}

/// Header entries packed into rows of at most `width` px, with each one's width.
fn header_rows(entries: &[(String, RGBColor)], width: f64) -> Vec<Vec<((String, RGBColor), f64)>> {
    // an entry wider than a row is broken at spaces into pieces that fit
    let mut pieces: Vec<(String, RGBColor)> = Vec::new();
    for (text, colour) in entries {
        let mut cur = String::new();
        for word in text.split(' ') {
            let next = if cur.is_empty() { word.to_string() } else { format!("{cur} {word}") };
            if !cur.is_empty() && text_width(&next) > width {
                pieces.push((std::mem::take(&mut cur), *colour));
                cur = word.to_string();
            } else {
                cur = next;
            }
        }
        pieces.push((cur, *colour));
    }
    let mut rows: Vec<Vec<((String, RGBColor), f64)>> = Vec::new();
    let mut used = 0.0;
    for e in pieces {
        let w = text_width(&e.0);
        match rows.last_mut() {
            Some(row) if used + HEADER_GAP + w <= width => {
                row.push((e, w));
                used += HEADER_GAP + w;
            }
            _ => {
                rows.push(vec![(e, w)]);
                used = w;
            }
        }
    }
    rows
}

/// A verdict as printed: a mark that needs no colour (✓ reproduced, ✗ contradicted, ?
/// unresolved; [`VERDICT_KEY`] says so in a composite's caption) before the claim, in green,
/// vermillion or grey (Okabe-Ito) as well.
fn verdict_entry(m: &crate::summary::VerdictMark) -> (String, RGBColor) {
    use crate::analysis::verdict::Verdict;
    let (mark, colour) = match m.verdict {
        Verdict::Reproduced => ("✓", RGBColor(0, 140, 100)),
        Verdict::Contradicted => ("✗", PALETTE[1]),
        Verdict::Unresolved => ("?", RGBColor(110, 110, 110)),
    };
    (format!("{mark} {}", m.label), colour)
}

/// What the marks under a panel's title mean.
pub const VERDICT_KEY: &str =
    "Under a panel's title: the claims it decides, ✓ reproduced, ? unresolved, ✗ contradicted (the report gives each interval).";

/// The colour of a panel's notes (flags, what is missing).
const NOTE: RGBColor = RGBColor(170, 30, 30);

impl Series {
    /// The bar's reach below point `i`: `err_lo` where given, else `up` (the bar above).
    fn err_below(&self, i: usize, up: f64) -> f64 {
        self.err_lo.get(i).copied().filter(|e| e.is_finite()).unwrap_or(up)
    }
    /// The horizontal bar's reach left of point `i`: `xerr_lo` where given, else `right`.
    fn xerr_left(&self, i: usize, right: f64) -> f64 {
        self.xerr_lo.get(i).copied().filter(|e| e.is_finite()).unwrap_or(right)
    }
    fn is_hollow(&self, i: usize) -> bool {
        self.hollow.get(i).copied().unwrap_or(false)
    }
    /// An excluded point outside the y range `(y0, y1)` the trusted points set: not drawn.
    fn off_scale(&self, i: usize, (y0, y1): (f64, f64)) -> bool {
        self.is_hollow(i) && self.y[i].is_finite() && !(y0..=y1).contains(&self.y[i])
    }
}

/// A curve's colour greyed (60 % towards mid grey): its excluded points (too few windows),
/// drawn hollow, still tell which curve they belong to.
fn greyed(c: RGBColor) -> RGBColor {
    let g = |v: u8| (0.4 * v as f64 + 0.6 * 160.0).round() as u8;
    RGBColor(g(c.0), g(c.1), g(c.2))
}

/// A line plot: axes, curves with error bars, reference lines and marks.
pub struct LinePlot {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub log_x: bool,
    pub log_y: bool,
    pub series: Vec<Series>,
    /// Horizontal reference line (e.g. g = 1, r = 0).
    pub h_line: Option<f64>,
    /// Vertical marks: (x, label).
    pub v_marks: Vec<(f64, String)>,
    /// Free text drawn in the lower left (e.g. "unresolved").
    pub note: Option<String>,
    pub legend: SeriesLabelPosition,
    /// The paper's values: grey bands across the plot with a dotted line and a label.
    pub paper: Vec<crate::summary::PaperBand>,
    /// Curves drawn thin and light behind the series, without bars or legend (each seed
    /// behind the mean over seeds).
    pub behind: Vec<Series>,
    /// The panel's verdicts, printed under the title.
    pub verdicts: Vec<crate::summary::VerdictMark>,
    /// A wavelength axis lambda = 2 pi / x on top (S(q): x is q in rad / D; log-log plots).
    pub top_wavelength: bool,
}

pub(crate) fn finite_range(vals: impl Iterator<Item = f64>, log: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals {
        if v.is_finite() && (!log || v > 0.0) {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    if !lo.is_finite() {
        return if log { (0.1, 10.0) } else { (0.0, 1.0) };
    }
    if log {
        (lo / 1.3, hi * 1.3)
    } else {
        let pad = ((hi - lo) * 0.08).max(1e-9);
        (lo - pad, hi + pad)
    }
}

/// Tick text: plain decimals for moderate values, 1e-5 style otherwise.
pub(crate) fn tick(v: f64) -> String {
    let a = v.abs();
    if a < 1e-12 {
        "0".into()
    } else if !(1e-3..1e4).contains(&a) {
        format!("{v:.0e}")
    } else {
        // four significant figures, shortest form (18.02, 0.4, 10)
        format!("{}", crate::summary::sig(v, 4))
    }
}

/// A tick label with as many decimals as a range of `span` needs to tell its ticks apart
/// (five ticks: one decimal below a fifth of the span), else [`tick`].
pub(crate) fn tick_in(v: f64, span: f64) -> String {
    if !(span.is_finite() && span > 0.0) || v.abs() < 1e-12 {
        return tick(v);
    }
    if span < 1e-6 * v.abs() {
        // a flat series: its ticks cannot be told apart at any sensible precision
        return tick(v);
    }
    let dec = ((1.0 - (span / 5.0).log10().floor()).max(0.0) as usize).min(6);
    let t = tick(v);
    // tick's four significant figures suffice unless the span is narrow against the value
    if t.parse::<f64>().is_ok_and(|x| ((x - v) / span).abs() < 0.02) {
        t
    } else {
        format!("{v:.dec$}")
    }
}

fn draw_lines<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, p: &LinePlot) -> Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(|e| anyhow!("{e:?}"))?;
    let xs = p
        .series
        .iter()
        .flat_map(|s| {
            // horizontal bars included, so that none is cut at the axis
            (0..s.x.len()).flat_map(|i| {
                let e = s.xerr.get(i).copied().filter(|e| e.is_finite()).unwrap_or(0.0).max(0.0);
                [s.x[i], s.x[i] - s.xerr_left(i, e), s.x[i] + e]
            })
        })
        .chain(p.v_marks.iter().map(|m| m.0))
        .chain(p.paper.iter().flat_map(|b| [b.at, b.lo, b.hi]));
    // a quantity that is never negative starts its axis at its physical zero, not padded below
    let from_zero = |v: Vec<f64>, log: bool| {
        let (lo, hi) = finite_range(v.iter().copied(), log);
        let nonneg = v.iter().filter(|x| x.is_finite()).all(|x| *x >= 0.0);
        (if !log && nonneg && lo < 0.0 { 0.0 } else { lo }, hi)
    };
    let (x0, x1) = from_zero(xs.collect(), p.log_x);
    let ys = p
        .series
        .iter()
        .chain(&p.behind)
        .flat_map(|s| {
            // excluded (hollow) points do not set the range: they are drawn only where they fall
            // inside the one the trusted points span
            (0..s.y.len()).filter(|&i| !s.is_hollow(i)).flat_map(|i| {
                let (y, e) = (s.y[i], s.err.get(i).copied().filter(|e| e.is_finite()).unwrap_or(0.0).max(0.0));
                let el = s.err_below(i, e).max(0.0);
                [y, y - el.min(y.abs() * 10.0 + 10.0), y + e]
            })
        })
        .chain(p.h_line);
    let (y0, y1) = from_zero(ys.filter(|v| v.is_finite()).collect(), p.log_y);
    // the header under the title: the panel's verdicts, then its notes (outside the data)
    // a verdict's claim and our estimate as two entries (in reading order), so that a row fits
    let mut header: Vec<(String, RGBColor)> = p
        .verdicts
        .iter()
        .flat_map(|m| {
            let (text, colour) = verdict_entry(m);
            text.split("; ").map(|t| (t.to_string(), colour)).collect::<Vec<_>>()
        })
        .collect();
    for part in p.note.iter().flat_map(|n| n.split("; ")) {
        header.push((part.to_string(), NOTE));
    }
    // excluded points outside the trusted range are not drawn; the header says how many
    let off_scale = |range: (f64, f64)| -> usize {
        p.series.iter().map(|s| (0..s.x.len()).filter(|&i| s.x[i].is_finite() && s.off_scale(i, range)).count()).sum()
    };
    // the header rows stay right of the y-label column (its rotated label can reach up to them)
    let (vx0, vx1) = (24.0 + 150.0, root.dim_in_pixel().0 as f64 - 24.0);
    // room for a legend at the top (or bottom), so that it covers no curve: its height in pixels
    // (one row per named curve and per paper band) as a share of the plot's, which is what the
    // title, the header rows and the axes leave
    let entries = p.series.iter().filter(|s| !s.name.is_empty()).count() + p.paper.len();
    let header_rows_n = header_rows(&header, vx1 - vx0).len() + usize::from(off_scale((y0, y1)) > 0);
    let plot_px = root.dim_in_pixel().1 as f64
        - (24 + TITLE_H + header_rows_n as i32 * HEADER_LINE) as f64
        - 24.0
        - 100.0
        - if p.top_wavelength { 90.0 } else { 0.0 };
    let legend_px = LEGEND_ROW * entries as f64 + LEGEND_PAD;
    let share = (legend_px / plot_px.max(1.0)).clamp(0.2, 0.65);
    let up = share / (1.0 - share);
    let (y0, y1) = match (&p.legend, p.log_y) {
        (SeriesLabelPosition::UpperLeft | SeriesLabelPosition::UpperRight, false) => (y0, y1 + up * (y1 - y0)),
        (SeriesLabelPosition::UpperLeft | SeriesLabelPosition::UpperRight, true) => (y0, y1 * (y1 / y0).powf(up)),
        (SeriesLabelPosition::LowerLeft | SeriesLabelPosition::LowerRight, false) => (y0 - up * (y1 - y0), y1),
        (SeriesLabelPosition::LowerLeft | SeriesLabelPosition::LowerRight, true) => (y0 / (y1 / y0).powf(up), y1),
        _ => (y0, y1),
    };
    match off_scale((y0, y1)) {
        0 => {}
        1 => header.push(("1 point off scale".into(), NOTE)),
        k => header.push((format!("{k} points off scale"), NOTE)),
    }
    let mut b = ChartBuilder::on(root);
    b.margin(24).x_label_area_size(100).y_label_area_size(150);
    if p.top_wavelength {
        b.top_x_label_area_size(90);
    }
    let rows = header_rows(&header, vx1 - vx0);
    if rows.is_empty() {
        b.caption(&p.title, (FAMILY, FONT_TITLE));
    } else {
        // the title, then the header's rows below it
        use plotters::style::text_anchor::{HPos, Pos, VPos};
        let w = root.dim_in_pixel().0 as i32;
        let top = Pos::new(HPos::Center, VPos::Top);
        root.draw(&Text::new(p.title.clone(), (w / 2, 24), (FAMILY, FONT_TITLE).into_font().color(&BLACK).pos(top)))
            .map_err(|e| anyhow!("{e:?}"))?;
        for (k, row) in rows.iter().enumerate() {
            let y = 24 + TITLE_H + k as i32 * HEADER_LINE;
            let total: f64 = row.iter().map(|(_, w)| w).sum::<f64>() + HEADER_GAP * (row.len() - 1) as f64;
            let mut x = (vx0 + vx1) / 2.0 - total / 2.0;
            for ((text, colour), width) in row {
                let style = (FAMILY, FONT_TICK).into_font().color(colour);
                root.draw(&Text::new(text.clone(), (x as i32, y), style)).map_err(|e| anyhow!("{e:?}"))?;
                x += width + HEADER_GAP;
            }
        }
        b.margin_top(24 + TITLE_H as u32 + rows.len() as u32 * HEADER_LINE as u32);
    }
    macro_rules! body {
        ($chart:ident = $make:expr $(, $then:block)?) => {{
            let mut $chart = $make;
            $chart
                .configure_mesh()
                .disable_mesh()
                .x_desc(&p.x_label)
                .y_desc(&p.y_label)
                .label_style((FAMILY, FONT_TICK))
                .axis_desc_style((FAMILY, FONT_AXIS))
                .x_labels(6)
                .y_labels(6)
                .x_label_formatter(&|v| tick(*v))
                .y_label_formatter(&|v| tick(*v))
                .draw()
                .map_err(|e| anyhow!("{e:?}"))?;
            if let Some(h) = p.h_line {
                $chart
                    .draw_series(LineSeries::new(vec![(x0, h), (x1, h)], BLACK.mix(0.5).stroke_width(2)))
                    .map_err(|e| anyhow!("{e:?}"))?;
            }
            for b in &p.paper {
                let grey = RGBColor(120, 120, 120);
                let (lo, hi) = (b.lo.max(x0), b.hi.min(x1));
                $chart
                    .draw_series(std::iter::once(Rectangle::new([(lo, y0), (hi, y1)], grey.mix(0.15).filled())))
                    .map_err(|e| anyhow!("{e:?}"))?;
                $chart
                    .draw_series(DashedLineSeries::new(vec![(b.at, y0), (b.at, y1)], 4, 6, grey.stroke_width(3)))
                    .map_err(|e| anyhow!("{e:?}"))?;
                // the band's label in the legend (no text on the data)
                $chart
                    .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
                    .map_err(|e| anyhow!("{e:?}"))?
                    .label(format!("{} (band: its tolerance)", b.label))
                    .legend(move |(x, y)| Rectangle::new([(x, y - 8), (x + 30, y + 8)], grey.mix(0.35).filled()));
            }
            for (k, (x, label)) in p.v_marks.iter().enumerate() {
                $chart
                    .draw_series(DashedLineSeries::new(vec![(*x, y0), (*x, y1)], 10, 6, BLACK.stroke_width(2)))
                    .map_err(|e| anyhow!("{e:?}"))?;
                if label.is_empty() {
                    continue;
                }
                // the label sits low in the plot, clear of the legend
                // several marks: labels one above the other
                let f = 0.06 + 0.09 * k as f64;
                let ly = if p.log_y { y0 * (y1 / y0).powf(f) } else { y0 + f * (y1 - y0) };
                // right of the line where the label fits before the plot's edge, else left of it
                let (pw, _) = $chart.plotting_area().dim_in_pixel();
                let fx = if p.log_x { (x / x0).ln() / (x1 / x0).ln() } else { (x - x0) / (x1 - x0) };
                let width = text_width(label) / pw.max(1) as f64;
                let (text, h) = if fx + width > 0.98 {
                    (format!("{} ", label.trim_start()), plotters::style::text_anchor::HPos::Right)
                } else {
                    (label.clone(), plotters::style::text_anchor::HPos::Left)
                };
                let style = (FAMILY, FONT_TICK)
                    .into_font()
                    .color(&BLACK)
                    .pos(plotters::style::text_anchor::Pos::new(h, plotters::style::text_anchor::VPos::Top));
                $chart.draw_series(std::iter::once(Text::new(text, (*x, ly), style))).map_err(|e| anyhow!("{e:?}"))?;
            }
            for s in &p.behind {
                let pts: Vec<(f64, f64)> = (0..s.x.len())
                    .filter(|&i| s.x[i].is_finite() && s.y[i].is_finite() && !s.is_hollow(i))
                    .map(|i| (s.x[i], s.y[i]))
                    .collect();
                $chart
                    .draw_series(LineSeries::new(pts, s.color.mix(0.35).stroke_width(2)))
                    .map_err(|e| anyhow!("{e:?}"))?;
            }
            for s in &p.series {
                let c = s.color;
                // the line joins trusted points only; hollow (flagged) points stand alone
                let pts: Vec<(f64, f64)> = (0..s.x.len())
                    .filter(|&i| s.x[i].is_finite() && s.y[i].is_finite() && !s.is_hollow(i))
                    .map(|i| (s.x[i], s.y[i]))
                    .collect();
                let drawn = if s.dashed {
                    $chart.draw_series(DashedLineSeries::new(pts.clone(), 14, 8, c.stroke_width(3)))
                } else {
                    $chart.draw_series(LineSeries::new(pts.clone(), c.stroke_width(3)))
                };
                // a dashed line's key is thinner (plotters' legend has no dashes)
                let key_width = if s.dashed { 2 } else { 4 };
                drawn
                    .map_err(|e| anyhow!("{e:?}"))?
                    .label(s.name.clone())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 30, y)], c.stroke_width(key_width)));
                // dense curves: bars without caps, so that they read as a band
                let cap = if s.x.len() > 60 { 0 } else { 12 };
                for i in 0..s.x.len() {
                    let (x, y, e) = (s.x[i], s.y[i], s.err.get(i).copied().unwrap_or(f64::NAN));
                    if !(x.is_finite() && y.is_finite()) {
                        continue;
                    }
                    if s.off_scale(i, (y0, y1)) {
                        continue;
                    }
                    let hollow = s.is_hollow(i);
                    // excluded points greyed, their bars cut at the axis
                    let c = if hollow { greyed(c) } else { c };
                    let clip = |v: f64| if hollow { v.clamp(y0, y1) } else { v };
                    let xe = s.xerr.get(i).copied().unwrap_or(f64::NAN);
                    if xe.is_finite() && xe > 0.0 {
                        $chart
                            .draw_series(std::iter::once(ErrorBar::new_horizontal(
                                y,
                                x - s.xerr_left(i, xe),
                                x,
                                x + xe,
                                c.stroke_width(2),
                                12,
                            )))
                            .map_err(|e| anyhow!("{e:?}"))?;
                    }
                    if e.is_finite() && e > 0.0 {
                        // on a log axis a bar reaching zero is cut at the axis floor
                        let el = s.err_below(i, e);
                        let lo = if p.log_y && y - el <= 0.0 { y0 } else { y - el };
                        $chart
                            .draw_series(std::iter::once(ErrorBar::new_vertical(
                                x,
                                clip(lo),
                                y,
                                clip(y + e),
                                c.stroke_width(2),
                                cap,
                            )))
                            .map_err(|e| anyhow!("{e:?}"))?;
                    }
                    let style = if hollow { c.stroke_width(2) } else { c.filled() };
                    if s.x.len() <= 60 || hollow {
                        $chart
                            .draw_series(std::iter::once(Circle::new((x, y), 6, style)))
                            .map_err(|e| anyhow!("{e:?}"))?;
                    }
                }
            }
            $chart
                .configure_series_labels()
                .legend_area_size(46)
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font((FAMILY, FONT_TICK))
                .position(p.legend.clone())
                .draw()
                .map_err(|e| anyhow!("{e:?}"))?;
            $($then)?
        }};
    }
    match (p.log_x, p.log_y) {
        (true, false) => {
            body!(chart = b.build_cartesian_2d((x0..x1).log_scale(), y0..y1).map_err(|e| anyhow!("{e:?}"))?)
        }
        (true, true) => {
            if p.top_wavelength {
                // a wavelength axis on top: lambda = 2 pi / q, on a linear axis over ln q (the
                // same positions as the log q axis below), ticked at round lambdas
                let ticks: Vec<f64> = [0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0]
                    .iter()
                    .map(|l: &f64| (2.0 * std::f64::consts::PI / l).ln())
                    .filter(|t| (x0.ln()..=x1.ln()).contains(t))
                    .collect();
                body!(
                    chart = b
                        .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
                        .map_err(|e| anyhow!("{e:?}"))?
                        .set_secondary_coord(ticked(x0.ln(), x1.ln(), ticks), ticked(0.0, 1.0, vec![])),
                    {
                        chart
                            .configure_secondary_axes()
                            .x_desc("λ = 2π / q (D)")
                            .label_style((FAMILY, FONT_TICK))
                            .axis_desc_style((FAMILY, FONT_AXIS))
                            .x_label_formatter(&|t| tick(2.0 * std::f64::consts::PI / t.exp()))
                            .y_labels(0)
                            .draw()
                            .map_err(|e| anyhow!("{e:?}"))?;
                    }
                )
            } else {
                body!(
                    chart = b
                        .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
                        .map_err(|e| anyhow!("{e:?}"))?
                )
            }
        }
        (false, true) => {
            body!(chart = b.build_cartesian_2d(x0..x1, (y0..y1).log_scale()).map_err(|e| anyhow!("{e:?}"))?)
        }
        (false, false) => body!(chart = b.build_cartesian_2d(x0..x1, y0..y1).map_err(|e| anyhow!("{e:?}"))?),
    }
    Ok(())
}

/// Draw a figure of `size` px to `<out>/<stem>.png` and `<out>/<stem>.svg` (one closure per
/// backend: plotters' backends are distinct types); returns the SVG's text.
pub(crate) fn png_and_svg(
    out: &Path,
    stem: &str,
    size: (u32, u32),
    png: impl FnOnce(&DrawingArea<BitMapBackend, Shift>) -> Result<()>,
    svg: impl FnOnce(&DrawingArea<SVGBackend, Shift>) -> Result<()>,
) -> Result<String> {
    register_fonts();
    // present once, after everything is drawn: an SVG backend writes its file on present and
    // drops what comes after (a composite draws many plots into one backend)
    let (png_path, svg_path) = (out.join(format!("{stem}.png")), out.join(format!("{stem}.svg")));
    // drawn into memory and encoded here, so that the PNG carries its print resolution (pHYs):
    // figures 1800 px and wider span two columns (17.8 cm), others one (8.6 cm)
    let mut rgb = vec![0u8; size.0 as usize * size.1 as usize * 3];
    {
        let a = BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area();
        png(&a)?;
        a.present().map_err(|e| anyhow!("{e:?}"))?;
    }
    let cm = if size.0 >= 1800 { 17.8 } else { 8.6 };
    let ppm = (size.0 as f64 / (cm / 100.0)).round() as u32;
    let file = std::fs::File::create(&png_path).with_context(|| format!("writing {}", png_path.display()))?;
    encode_png(std::io::BufWriter::new(file), size, &rgb, Some(ppm))
        .with_context(|| format!("writing {}", png_path.display()))?;
    let mut text = String::new();
    heat::clear_rasters();
    {
        let a = SVGBackend::with_string(&mut text, size).into_drawing_area();
        svg(&a)?;
        a.present().map_err(|e| anyhow!("{e:?}"))?;
    }
    heat::embed_rasters(&mut text)?;
    std::fs::write(&svg_path, &text).with_context(|| format!("writing {}", svg_path.display()))?;
    Ok(text)
}

/// An 8-bit RGB image (`size` = width, height; rows top to bottom) as PNG into `w`, with its
/// print resolution in pixels per metre where given.
pub(crate) fn encode_png(w: impl std::io::Write, size: (u32, u32), rgb: &[u8], ppm: Option<u32>) -> Result<()> {
    let mut enc = ::png::Encoder::new(w, size.0, size.1);
    enc.set_color(::png::ColorType::Rgb);
    enc.set_depth(::png::BitDepth::Eight);
    enc.set_pixel_dims(ppm.map(|p| ::png::PixelDimensions { xppu: p, yppu: p, unit: ::png::Unit::Meter }));
    enc.write_header().and_then(|mut wr| wr.write_image_data(rgb)).map_err(|e| anyhow!("PNG: {e}"))
}

/// A one-page PDF of `svg` (drawn `width_px` wide) printed `width_cm` wide: vector paths, the
/// text kept as text in the bundled font, embedded as a subset (no system font is looked up).
pub(crate) fn pdf_of_svg(svg: &str, width_px: u32, width_cm: f64) -> Result<Vec<u8>> {
    use svg2pdf::usvg;
    let mut opt = usvg::Options { font_family: "DejaVu Sans".into(), ..Default::default() };
    opt.fontdb_mut().load_font_data(FONT.to_vec());
    opt.fontdb_mut().load_font_data(FONT_BOLD.to_vec());
    let tree = usvg::Tree::from_str(svg, &opt)?;
    // px per inch at the printed width: the page is then `width_cm` wide
    let page = svg2pdf::PageOptions { dpi: (width_px as f64 / (width_cm / 2.54)) as f32 };
    // svg2pdf numbers the embedded faces in hash-map order, so a PDF with both faces comes out
    // in one of two orders; the one with the regular face first is kept (each conversion draws
    // its order afresh), so that the same SVG gives the same bytes
    for _ in 0..64 {
        let pdf = svg2pdf::to_pdf(&tree, svg2pdf::ConversionOptions::default(), page).map_err(|e| anyhow!("{e}"))?;
        if regular_face_first(&pdf) {
            return Ok(canonical_pdf(pdf));
        }
    }
    bail!("svg2pdf put the bold face first in 64 conversions of one figure")
}

/// Whether the PDF's regular DejaVu Sans font object comes before its bold one (or it has only one).
fn regular_face_first(pdf: &[u8]) -> bool {
    let find = |pat: &[u8]| pdf.windows(pat.len()).position(|w| w == pat);
    match (find(b"+DejaVuSans\n"), find(b"+DejaVuSans-Bold\n")) {
        (Some(r), Some(b)) => r < b,
        _ => true,
    }
}

/// The PDF with the entries of its resource dictionaries in name order. svg2pdf lists a page's
/// resources (`/xo12 32 0 R` lines) in hash-map order, so the same SVG gave different bytes from
/// run to run; a dictionary's order carries no meaning in PDF, and sorting a run of such lines
/// in place keeps every byte offset of the cross-reference table valid. Streams (fonts, page
/// content) are skipped by their `/Length`.
fn canonical_pdf(mut pdf: Vec<u8>) -> Vec<u8> {
    let find = |hay: &[u8], pat: &[u8], from: usize| {
        hay.get(from..).and_then(|h| h.windows(pat.len()).position(|w| w == pat)).map(|i| i + from)
    };
    let mut at = 0;
    while at < pdf.len() {
        // the text up to the next stream, then the stream's bytes are jumped over
        let (end, skip_to) = match find(&pdf, b">>\nstream\n", at) {
            Some(i) => {
                let dict_start = pdf[..i].windows(5).rposition(|w| w == b" obj\n").unwrap_or(at).max(at);
                let len = String::from_utf8_lossy(&pdf[dict_start..i])
                    .split("/Length ")
                    .nth(1)
                    .and_then(|t| t.split_whitespace().next().and_then(|n| n.parse::<usize>().ok()));
                let body = i + ">>\nstream\n".len();
                (i, len.map_or(pdf.len(), |n| body + n))
            }
            None => (pdf.len(), pdf.len()),
        };
        sort_reference_runs(&mut pdf[at..end]);
        at = skip_to;
    }
    pdf
}

/// Sort each run of consecutive lines of the form `  /name N 0 R` in place.
fn sort_reference_runs(text: &mut [u8]) {
    let is_ref = |l: &[u8]| {
        let t = String::from_utf8_lossy(l);
        let w: Vec<&str> = t.split_whitespace().collect();
        w.len() == 4 && w[0].starts_with('/') && w[1].parse::<u64>().is_ok() && w[2] == "0" && w[3] == "R"
    };
    let mut lines: Vec<(usize, usize)> = Vec::new(); // (start, end) without the newline
    let mut s = 0;
    for (i, &b) in text.iter().enumerate() {
        if b == b'\n' {
            lines.push((s, i));
            s = i + 1;
        }
    }
    let mut k = 0;
    while k < lines.len() {
        let mut j = k;
        while j < lines.len() && is_ref(&text[lines[j].0..lines[j].1]) {
            j += 1;
        }
        if j > k + 1 {
            let (from, to) = (lines[k].0, lines[j - 1].1);
            let mut run: Vec<Vec<u8>> = lines[k..j].iter().map(|&(a, b)| text[a..b].to_vec()).collect();
            run.sort();
            let joined = run.join(&b'\n');
            text[from..to].copy_from_slice(&joined);
        }
        k = j.max(k + 1);
    }
}

/// Render a line plot to `<out>/<stem>.png` and `.svg`.
pub fn line_plot(p: &LinePlot, out: &Path, stem: &str) -> Result<()> {
    png_and_svg(out, stem, (W, H), |a| draw_lines(a, p), |a| draw_lines(a, p)).map(|_| ())
}

/// Moreland's cool-warm diverging map (control points in sRGB), t in [0, 1], white-ish at 0.5.
pub(crate) fn coolwarm(t: f64) -> RGBColor {
    const C: [(f64, f64, f64); 9] = [
        (59.0, 76.0, 192.0),
        (98.0, 130.0, 234.0),
        (141.0, 176.0, 254.0),
        (184.0, 208.0, 249.0),
        (221.0, 221.0, 221.0),
        (245.0, 196.0, 173.0),
        (244.0, 154.0, 123.0),
        (222.0, 96.0, 77.0),
        (180.0, 4.0, 38.0),
    ];
    let x = t.clamp(0.0, 1.0) * 8.0;
    let i = (x.floor() as usize).min(7);
    let f = x - i as f64;
    let m = |a: f64, b: f64| (a + (b - a) * f).round() as u8;
    RGBColor(m(C[i].0, C[i + 1].0), m(C[i].1, C[i + 1].1), m(C[i].2, C[i + 1].2))
}

pub(crate) fn viridis(t: f64) -> RGBColor {
    plotters::style::colors::colormaps::ViridisRGB::get_color_normalized(t.clamp(0.0, 1.0) as f32, 0.0, 1.0)
}

/// Ticks at a 1-2-5 step giving 3 to 6 labels inside [lo, hi].
pub(crate) fn nice_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let span = (hi - lo).max(1e-12);
    let mut step = 10f64.powf((span / 5.0).log10().floor());
    for m in [1.0, 2.0, 5.0, 10.0] {
        if span / (m * step) <= 6.0 {
            step *= m;
            break;
        }
    }
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

/// A linear axis over [lo, hi] whose ticks are exactly the given positions.
#[derive(Clone)]
pub(crate) struct Ticked {
    lo: f64,
    hi: f64,
    ticks: Vec<f64>,
}

impl plotters::coord::ranged1d::Ranged for Ticked {
    type FormatOption = plotters::coord::ranged1d::DefaultFormatting;
    type ValueType = f64;
    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        let t = (v - self.lo) / (self.hi - self.lo);
        limit.0 + (t * (limit.1 - limit.0) as f64).round() as i32
    }
    fn key_points<H: plotters::coord::ranged1d::KeyPointHint>(&self, _hint: H) -> Vec<f64> {
        self.ticks.clone()
    }
    fn range(&self) -> std::ops::Range<f64> {
        self.lo..self.hi
    }
}

pub(crate) fn ticked(lo: f64, hi: f64, ticks: Vec<f64>) -> Ticked {
    Ticked { lo, hi, ticks }
}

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

/// The grey of runs their stationarity test rejected (drawn behind, decide nothing).
const REJECTED: RGBColor = RGBColor(165, 165, 165);

/// A replicated simulated curve as its verdicts read it: every run behind (those the
/// stationarity test rejected in grey), then the stratified mean over both starts with its 95 %
/// CI where the panel's claims pool them (each start's mean as a plain line), else each start's
/// mean with its 95 % CI (the second start dashed); a start none of whose runs is stationary
/// is drawn as its runs' grey mean, which decides nothing.
fn start_series(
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
/// legend entry names them all ("L = 400, 800, lattice and random: none stationary (of 3
/// each)") and the others are drawn unnamed.
fn merge_rejected(series: &mut [Series], curves: &crate::summary::SqCurves) {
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
    let list = |v: Vec<String>| match v.len() {
        1 => v[0].clone(),
        _ => format!("{} and {}", v[..v.len() - 1].join(", "), v[v.len() - 1]),
    };
    let name = format!(
        "L = {}, {}: none stationary ({each})",
        boxes.iter().map(|b| b.to_string()).collect::<Vec<_>>().join(", "),
        list(starts)
    );
    let mut first = true;
    for s in series.iter_mut().filter(|s| s.color == REJECTED && s.name.contains(": none stationary")) {
        s.name = if first { name.clone() } else { String::new() };
        first = false;
    }
}

/// Our key number as a bracket (its 95 % CI) below the curves of a linear-y plot, named in the
/// legend, so that it sits beside the paper's band without text on the data. None: no value.
fn bracket(name: &str, k: &crate::summary::KeyNumber, series: &[Series]) -> Option<Series> {
    let v = k.value?;
    let e = k.err.unwrap_or(0.0);
    bracket_at(name, v, e, e, series, false)
}

/// A bracket at `x` reaching `left` and `right`, below the lowest point of `series`.
fn bracket_at(name: &str, x: f64, left: f64, right: f64, series: &[Series], log_y: bool) -> Option<Series> {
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
fn missing_key(symbol: &str, k: &crate::summary::KeyNumber) -> String {
    if k.per_start.is_empty() {
        return format!("{symbol}: none in range");
    }
    let per: Vec<String> = k.per_start.iter().map(|p| format!("{} {}", p.start, p.estimate.n)).collect();
    format!("{symbol}: no estimate (runs with one: {})", per.join(", "))
}

/// The panel's notes: `extra`, then the flags a reader must see on the figure (no run
/// stationary).
fn notes(d: &PanelData, extra: Option<&str>) -> Option<String> {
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
        v.push(format!("L = {}: none stationary, decides nothing", boxes.join(", ")));
    }
    (!v.is_empty()).then(|| v.join("; "))
}

/// The length unit of a panel's axes: the cell diameter D in lattice units and the measured
/// cell spacing for a simulation, measured cell diameters for an experiment.
fn length_unit(d: &PanelData) -> String {
    d.source.length_unit().unwrap_or_else(|| "cell diameters".into())
}

/// The colour of a compared panel's curves (drawn dashed, without bars; darker than the grey
/// of rejected runs).
const COMPARED: RGBColor = RGBColor(60, 60, 60);

fn plot_of_own(d: &PanelData) -> Plot {
    let (panel, preset) = (d.panel.as_str(), d.preset.as_str());
    match &d.figure {
        Figure::Gr { curves: c, keys, too_few_cells } => {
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
                series.extend(bracket(&format!("segregation length {}", seg.pm()), seg, &series));
            } else if let Some(v) = seg.value {
                // one field of view: the number in the legend, a line where it is
                series.push(Series { name: format!("segregation length {}", seg.pm()), ..Default::default() });
                v_marks = vec![(v, String::new())];
            }
            Plot::Line(LinePlot {
                top_wavelength: false,
                title: if d.source.is_simulation() {
                    format!(
                        "{panel}: g(r) of {}-ranked cells{} ({preset})",
                        d.source.pressure_name(),
                        d.source.condition()
                    )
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
                        Some(missing_key("l_seg", seg))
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
        Figure::Wincorr { curves: c, keys } => {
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
                series.extend(bracket(&format!("d* {}", cross.pm()), cross, &series));
            } else if cross.value.is_some() {
                series.push(Series { name: format!("d* {}", cross.pm()), ..Default::default() });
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
                note: notes(d, cross.value.is_none().then(|| missing_key("d*", cross)).as_deref()),
                legend: SeriesLabelPosition::UpperLeft,
                paper: d.paper.clone(),
                verdicts: d.verdicts.clone(),
            })
        }
        Figure::Sq { curves, keys } => {
            let mut series = Vec::new();
            let mut behind = Vec::new();
            let mut notes_sq = Vec::new();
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
            }
            merge_rejected(&mut series, curves);
            // the largest box's low-q peak as the claims read it, as a bracket in q
            if let Some(k) = &keys.low_q_wavelength {
                if let Some(v) = k.value {
                    let q = |l: f64| 2.0 * std::f64::consts::PI / l;
                    let e = k.err.unwrap_or(0.0);
                    let (left, right) = (q(v) - q(v + e), if v > e { q(v - e) - q(v) } else { 0.0 });
                    let name = format!("low-q peak λ {}", k.pm());
                    series.extend(bracket_at(&name, q(v), left, right, &series, true));
                }
            }
            Plot::Line(LinePlot {
                top_wavelength: true,
                title: format!("{panel}: S(q) of per-cell {} ({preset})", d.source.pressure_name()),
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
        Figure::PressureMap { map } => Plot::Heat(HeatMap {
            title: format!("{panel}: per-cell pressure P_osm ({preset})"),
            field: map.values.clone(),
            owner: map.owner.clone(),
            nx: map.n,
            ny: map.n,
            range: None,
            // high and low pressure are ranks (the top and bottom fractions of the cells), and
            // P_osm is negative throughout: the scale diverges about the median cell
            scale_kind: ColourScale::Diverging { centre: median(&map.values) },
            unit_label: "P_osm (lattice units; white: median)".into(),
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
            Plot::Heat(data_map(d, &c.unit, &c.field, (c.nx, c.ny), c.window_d, range, ColourScale::Sequential))
        }
        Figure::StressMap { curves: c } => Plot::Heat(data_map(
            d,
            &c.unit,
            &c.field,
            (c.nx, c.ny),
            c.spacing_um / c.cell_diameter_um,
            None,
            ColourScale::Diverging { centre: 0.0 },
        )),
    }
}

/// A map of an experimental data set (no outlines), lengths in cell diameters.
fn data_map(
    d: &PanelData,
    unit: &str,
    field: &[f64],
    (nx, ny): (usize, usize),
    scale: f64,
    range: Option<(f64, f64)>,
    scale_kind: ColourScale,
) -> HeatMap {
    HeatMap {
        title: format!("{}: {unit} ({})", d.panel, d.source.dataset_name()),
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
    fn set_title(&mut self, t: String) {
        match self {
            Plot::Line(p) => p.title = t,
            Plot::Heat(h) => h.title = t,
        }
    }
    fn title(&self) -> &str {
        match self {
            Plot::Line(p) => &p.title,
            Plot::Heat(h) => &h.title,
        }
    }
    /// Draw into an area (`svg`: a heat map's field as one raster, for an SVG).
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>, svg: bool) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        match self {
            Plot::Line(p) => draw_lines(area, p),
            Plot::Heat(h) => draw_heat(area, h, svg),
        }
    }
}

pub mod composite;
pub mod study;

#[cfg(test)]
mod tests {
    /// The PDF of an SVG is a function of its bytes (cached figures are hashed by theirs).
    #[test]
    fn pdf_bytes_repeat() {
        let svg = r##"<svg width="200" height="100" viewBox="0 0 200 100" xmlns="http://www.w3.org/2000/svg">
<rect x="0" y="0" width="200" height="100" fill="#FFFFFF"/>
<text x="10" y="40" font-family="DejaVu Sans, sans-serif" font-size="20">g(r) ± 0.1 µm</text>
<line x1="10" y1="60" x2="190" y2="60" stroke="black"/></svg>"##;
        let a = super::pdf_of_svg(svg, 200, 8.6).unwrap();
        let b = super::pdf_of_svg(svg, 200, 8.6).unwrap();
        assert!(a.starts_with(b"%PDF-") && String::from_utf8_lossy(&a).contains("/FontFile2"));
        assert_eq!(a, b);
        // a drawn line plot: bands, legend and bars give many resources, which svg2pdf lists
        // in hash-map order
        let dir = tempfile::tempdir().unwrap();
        let series = |k: usize| super::Series {
            name: format!("curve {k}"),
            x: (1..40).map(|i| i as f64).collect(),
            y: (1..40).map(|i| ((i * (k + 1)) as f64).sin()).collect(),
            err: vec![0.1; 39],
            err_lo: vec![],
            xerr: vec![],
            xerr_lo: vec![],
            hollow: (1..40).map(|i| i % 7 == 0).collect(),
            dashed: false,
            color: super::PALETTE[k],
        };
        let band = |at: f64| crate::summary::PaperBand {
            at,
            lo: at - 2.0,
            hi: at + 2.0,
            label: format!("paper {at} D"),
            claim: "c".into(),
        };
        let p = super::LinePlot {
            top_wavelength: false,
            title: "t".into(),
            x_label: "x".into(),
            y_label: "y".into(),
            log_x: false,
            log_y: false,
            series: (0..4).map(series).collect(),
            h_line: Some(0.0),
            v_marks: vec![(5.0, " d* 5".into())],
            note: Some("a; b".into()),
            legend: plotters::prelude::SeriesLabelPosition::UpperRight,
            paper: vec![band(10.0), band(30.0)],
            behind: vec![series(5)],
            verdicts: vec![],
        };
        let big = super::png_and_svg(
            dir.path(),
            "p",
            (super::W, super::H),
            |a| super::draw_lines(a, &p),
            |a| super::draw_lines(a, &p),
        )
        .unwrap();
        let a = super::pdf_of_svg(&big, super::W, 8.6).unwrap();
        let b = super::pdf_of_svg(&big, super::W, 8.6).unwrap();
        assert!(a == b, "two conversions of one SVG differ");
    }

    #[test]
    fn reference_runs_sort_in_place() {
        let mut t = b"<<\n  /XObject <<\n    /xo2 12 0 R\n    /xo10 28 0 R\n    /xo1 10 0 R\n  >>\n>>\n".to_vec();
        let n = t.len();
        super::sort_reference_runs(&mut t);
        assert_eq!(n, t.len());
        assert_eq!(
            String::from_utf8(t).unwrap(),
            "<<\n  /XObject <<\n    /xo1 10 0 R\n    /xo10 28 0 R\n    /xo2 12 0 R\n  >>\n>>\n"
        );
    }
}
