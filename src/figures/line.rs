//! The line plot with error bars: series, header rows of verdicts and notes, the legend
//! placed where it covers no curve.

use super::output::png_and_svg;
use super::style::{
    finite_range, greyed, log_axis, text_width, tick, ticked, Drawn, FAMILY, FONT_AXIS, FONT_TICK, FONT_TITLE, H,
    PALETTE, W,
};
use anyhow::Result;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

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
/// The plot's margin and its axis label areas (pixels): the chart is built with them, and the
/// legend's room is reckoned from them.
pub(crate) const MARGIN: i32 = 24;
pub(crate) const X_LABEL_AREA: i32 = 100;
pub(crate) const Y_LABEL_AREA: i32 = 150;
pub(crate) const TOP_LABEL_AREA: i32 = 90;
/// Height of a hand-drawn title, a header row, the gap between two header entries (px).
pub(crate) const TITLE_H: i32 = 48;
pub(crate) const HEADER_LINE: i32 = 40;
pub(crate) const HEADER_GAP: f64 = 32.0;
/// The least height (px) a line plot keeps for its data (see `natural_height`).
pub(crate) const MIN_DATA_PX: f64 = 360.0;
/// A legend's height per entry and its padding with the gap to the plot's edge (pixels, as
/// plotters draws a legend in FONT_TICK).
pub(crate) const LEGEND_ROW: f64 = 44.0;
pub(crate) const LEGEND_PAD: f64 = 28.0;
/// One header entry: its text, its colour, and whether it starts a row (the first entry of a
/// claim's mark, so that a claim and its estimate are never split across another claim).
pub(crate) struct HeaderEntry {
    pub text: String,
    pub colour: RGBColor,
    pub new_row: bool,
}
/// Header entries packed into rows of at most `width` px, with each one's width.
pub(crate) fn header_rows(entries: &[HeaderEntry], width: f64) -> Vec<Vec<((String, RGBColor), f64)>> {
    // an entry wider than a row is broken at spaces into pieces that fit
    let mut pieces: Vec<(String, RGBColor, bool)> = Vec::new();
    for e in entries {
        let mut cur = String::new();
        let mut first = e.new_row;
        for word in e.text.split(' ') {
            let next = if cur.is_empty() { word.to_string() } else { format!("{cur} {word}") };
            if !cur.is_empty() && text_width(&next) > width {
                pieces.push((std::mem::take(&mut cur), e.colour, first));
                first = false;
                cur = word.to_string();
            } else {
                cur = next;
            }
        }
        pieces.push((cur, e.colour, first));
    }
    pack_rows(
        pieces.into_iter().map(|(text, colour, new_row)| {
            let w = text_width(&text);
            ((text, colour), w, new_row)
        }),
        width,
    )
}
/// Items of known width packed greedily into rows of at most `width` px, `HEADER_GAP` apart;
/// an item marked `new_row` starts a row. Each item keeps its width.
fn pack_rows<T>(items: impl Iterator<Item = (T, f64, bool)>, width: f64) -> Vec<Vec<(T, f64)>> {
    let mut rows: Vec<Vec<(T, f64)>> = Vec::new();
    let mut used = 0.0;
    for (item, w, new_row) in items {
        match rows.last_mut() {
            Some(row) if !new_row && used + HEADER_GAP + w <= width => {
                row.push((item, w));
                used += HEADER_GAP + w;
            }
            _ => {
                rows.push(vec![(item, w)]);
                used = w;
            }
        }
    }
    rows
}
/// How far a trusted point's error bar may reach beyond the points, in spans of the points
/// (with the reference line): a bar beyond is cut there, without its cap.
pub(crate) const BAR_REACH: f64 = 1.5;
/// The largest share of the plot's height a legend inside it may take; a larger one goes below.
pub(crate) const LEGEND_INSIDE: f64 = 0.3;
/// A legend entry's key: a curve's line (colour, width) or a paper band's grey patch.
#[derive(Clone, Copy)]
pub(crate) enum Key {
    Line(RGBColor),
    Dashed(RGBColor),
    /// A single point with a horizontal bar (an interval drawn as a bracket).
    Bracket(RGBColor),
    Band,
}
/// The legend's entries in the order the plot draws them (paper bands, then named curves),
/// packed into rows of at most `width` px: ((key, label), width of the entry).
fn legend_layout(p: &LinePlot, width: f64) -> Vec<Vec<((Key, String), f64)>> {
    let entries = p.paper.iter().map(|b| (Key::Band, format!("{} (band: its tolerance)", b.label))).chain(
        p.series.iter().filter(|s| !s.name.is_empty()).map(|s| {
            let key = if s.x.len() == 1 && !s.xerr.is_empty() {
                Key::Bracket(s.color)
            } else if s.dashed {
                Key::Dashed(s.color)
            } else {
                Key::Line(s.color)
            };
            (key, s.name.clone())
        }),
    );
    pack_rows(
        entries.map(|(key, label)| {
            let w = LEGEND_KEY + text_width(&label);
            ((key, label), w, false)
        }),
        width,
    )
}
/// The paper's bands and their legend key.
const PAPER_GREY: RGBColor = RGBColor(120, 120, 120);
/// A legend key's length with the gap before its label (px).
const LEGEND_KEY: f64 = 44.0;
/// The legend below the axes: its rows centred between `x0` and `x1`, the first at `top`.
fn draw_legend_below<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    rows: &[Vec<((Key, String), f64)>],
    (x0, x1): (f64, f64),
    top: f64,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    use plotters::style::text_anchor::{HPos, Pos, VPos};
    for (k, row) in rows.iter().enumerate() {
        let y = (top + (k as f64 + 0.5) * LEGEND_ROW) as i32;
        let total: f64 = row.iter().map(|e| e.1).sum::<f64>() + HEADER_GAP * (row.len() - 1) as f64;
        let mut x = (x0 + x1) / 2.0 - total / 2.0;
        for ((key, label), w) in row {
            let xi = x as i32;
            match key {
                Key::Line(c) => root.draw(&PathElement::new(vec![(xi, y), (xi + 30, y)], c.stroke_width(3))).drawn()?,
                Key::Dashed(c) => {
                    for k in 0..3 {
                        let x0 = xi + 12 * k;
                        root.draw(&PathElement::new(vec![(x0, y), (x0 + 7, y)], c.stroke_width(3))).drawn()?;
                    }
                }
                Key::Bracket(c) => {
                    root.draw(&PathElement::new(vec![(xi, y), (xi + 30, y)], c.stroke_width(2))).drawn()?;
                    for x in [xi, xi + 30] {
                        root.draw(&PathElement::new(vec![(x, y - 8), (x, y + 8)], c.stroke_width(2))).drawn()?;
                    }
                    root.draw(&Circle::new((xi + 15, y), 6, c.filled())).drawn()?;
                }
                Key::Band => root
                    .draw(&Rectangle::new([(xi, y - 8), (xi + 30, y + 8)], PAPER_GREY.mix(0.35).filled()))
                    .drawn()?,
            }
            let style = (FAMILY, FONT_TICK).into_font().color(&BLACK).pos(Pos::new(HPos::Left, VPos::Center));
            root.draw(&Text::new(label.clone(), (xi + LEGEND_KEY as i32, y), style)).drawn()?;
            x += w + HEADER_GAP;
        }
    }
    Ok(())
}
/// A verdict as printed: a mark that needs no colour (✓ reproduced, ✗ contradicted, ?
/// unresolved; [`VERDICT_KEY`] says so in a composite's caption) before the claim, in green,
/// vermillion or grey (Okabe-Ito) as well.
pub(crate) fn verdict_entry(m: &crate::summary::VerdictMark) -> (String, RGBColor) {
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
pub(crate) const NOTE: RGBColor = RGBColor(170, 30, 30);
impl Series {
    /// The values of its trusted (not hollow) points.
    pub(crate) fn trusted_y(&self) -> impl Iterator<Item = f64> + '_ {
        (0..self.y.len()).filter(|&i| !self.is_hollow(i)).map(|i| self.y[i])
    }
    /// The bar's reach above point `i` (0 where it has none).
    pub(crate) fn err_above(&self, i: usize) -> f64 {
        self.err.get(i).copied().filter(|e| e.is_finite()).unwrap_or(0.0).max(0.0)
    }
    /// The bar's reach below point `i`: `err_lo` where given, else `up` (the bar above).
    pub(crate) fn err_below(&self, i: usize, up: f64) -> f64 {
        self.err_lo.get(i).copied().filter(|e| e.is_finite()).unwrap_or(up)
    }
    /// The horizontal bar's reach left of point `i`: `xerr_lo` where given, else `right`.
    pub(crate) fn xerr_left(&self, i: usize, right: f64) -> f64 {
        self.xerr_lo.get(i).copied().filter(|e| e.is_finite()).unwrap_or(right)
    }
    /// Whether point `i`'s horizontal bar reaches zero or below (cut there on a log x axis).
    pub(crate) fn cut_at_log_zero(&self, i: usize) -> bool {
        let xe = self.xerr.get(i).copied().unwrap_or(f64::NAN);
        xe.is_finite() && xe > 0.0 && self.x[i] - self.xerr_left(i, xe) <= 0.0
    }
    pub(crate) fn is_hollow(&self, i: usize) -> bool {
        self.hollow.get(i).copied().unwrap_or(false)
    }
    /// An excluded point outside the y range `(y0, y1)` the trusted points set: not drawn.
    pub(crate) fn off_scale(&self, i: usize, (y0, y1): (f64, f64)) -> bool {
        self.is_hollow(i) && self.y[i].is_finite() && !(y0..=y1).contains(&self.y[i])
    }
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
/// Where a line plot's parts go in a `w` x `h` px image: the axes' ranges, the reach bars are
/// cut at, the header's horizontal extent and rows, and the rows of a legend below the axes
/// (none where the legend fits inside).
struct Layout {
    x: (f64, f64),
    y: (f64, f64),
    cut: (f64, f64),
    vx: (f64, f64),
    rows: Vec<Vec<((String, RGBColor), f64)>>,
    legend_rows: Vec<Vec<((Key, String), f64)>>,
}

impl Layout {
    /// The height (px) of the legend below the axes with its padding (0: the legend is inside).
    fn legend_below_px(&self) -> f64 {
        if self.legend_rows.is_empty() {
            0.0
        } else {
            self.legend_rows.len() as f64 * LEGEND_ROW + LEGEND_PAD / 2.0
        }
    }
}
fn layout(p: &LinePlot, (w, h): (u32, u32)) -> Layout {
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
    // on a linear axis the bars reach at most BAR_REACH spans of the points beyond them: a bar
    // longer than that (a 95 % interval from two runs) is cut at that reach, drawn without its
    // cap, and counted in the header, so that it does not flatten the curves it belongs to
    let cut = if p.log_y {
        (f64::NEG_INFINITY, f64::INFINITY)
    } else {
        let (m0, m1) =
            finite_range(p.series.iter().chain(&p.behind).flat_map(Series::trusted_y).chain(p.h_line), false);
        let span = m1 - m0;
        (m0 - BAR_REACH * span, m1 + BAR_REACH * span)
    };
    // (the curves behind are drawn without bars: their values count, not their errors)
    let behind = p.behind.iter().flat_map(Series::trusted_y);
    let ys = p
        .series
        .iter()
        .flat_map(|s| {
            // excluded (hollow) points do not set the range: they are drawn only where they fall
            // inside the one the trusted points span
            (0..s.y.len()).filter(|&i| !s.is_hollow(i) && s.y[i].is_finite()).flat_map(|i| {
                let (y, e) = (s.y[i], s.err_above(i));
                let el = s.err_below(i, e).max(0.0);
                [y, (y - el.min(y.abs() * 10.0 + 10.0)).max(cut.0), (y + e).min(cut.1)]
            })
        })
        .chain(behind)
        .chain(p.h_line);
    let (y0, y1) = from_zero(ys.filter(|v| v.is_finite()).collect(), p.log_y);
    let cut_bars: usize = p
        .series
        .iter()
        .map(|s| {
            (0..s.y.len())
                .filter(|&i| s.x[i].is_finite() && s.y[i].is_finite())
                .filter(|&i| {
                    // a trusted point's bar is cut at the reach the means set, an excluded
                    // point's (drawn where it falls inside the axes) at the axes
                    let e = s.err_above(i);
                    let (lo, hi) = (s.y[i] - s.err_below(i, e), s.y[i] + e);
                    if s.is_hollow(i) {
                        !s.off_scale(i, (y0, y1)) && (hi > y1 || (lo < y0 && !(p.log_y && lo <= 0.0)))
                    } else {
                        hi > cut.1 || lo < cut.0
                    }
                })
                .count()
        })
        .sum::<usize>()
        // on a log x axis a horizontal bar reaching zero is cut at the axis
        + p.series
            .iter()
            .map(|s| (0..s.x.len()).filter(|&i| p.log_x && s.x[i].is_finite() && s.cut_at_log_zero(i)).count())
            .sum::<usize>();
    // the header under the title: the panel's verdicts, then its notes (outside the data)
    // a verdict's claim and our estimate as two entries (in reading order), so that a row fits
    let entry = |text: &str, colour: RGBColor, new_row: bool| HeaderEntry { text: text.to_string(), colour, new_row };
    let mut header: Vec<HeaderEntry> = p
        .verdicts
        .iter()
        .flat_map(|m| {
            let (text, colour) = verdict_entry(m);
            text.split("; ").enumerate().map(|(k, t)| entry(t, colour, k == 0)).collect::<Vec<_>>()
        })
        .collect();
    for (k, part) in p.note.iter().flat_map(|n| n.split("; ")).enumerate() {
        header.push(entry(part, NOTE, k == 0));
    }
    match cut_bars {
        0 => {}
        1 => header.push(entry("1 bar cut (no cap)", NOTE, false)),
        k => header.push(entry(&format!("{k} bars cut (no cap)"), NOTE, false)),
    }
    // excluded points outside the trusted range are not drawn; the header says how many
    let off_scale = |range: (f64, f64)| -> usize {
        p.series.iter().map(|s| (0..s.x.len()).filter(|&i| s.x[i].is_finite() && s.off_scale(i, range)).count()).sum()
    };
    // the header rows stay right of the y-label column (its rotated label can reach up to them)
    let (vx0, vx1) = ((MARGIN + Y_LABEL_AREA) as f64, w as f64 - MARGIN as f64);
    // room for a legend at the top (or bottom), so that it covers no curve: its height in pixels
    // (one row per named curve and per paper band) as a share of the plot's, which is what the
    // title, the header rows and the axes leave
    let entries = p.series.iter().filter(|s| !s.name.is_empty()).count() + p.paper.len();
    let header_rows_n = header_rows(&header, vx1 - vx0).len() + usize::from(off_scale((y0, y1)) > 0);
    let plot_px = h as f64
        - (MARGIN + TITLE_H + header_rows_n as i32 * HEADER_LINE) as f64
        - MARGIN as f64
        - X_LABEL_AREA as f64
        - if p.top_wavelength { TOP_LABEL_AREA as f64 } else { 0.0 };
    let legend_px = LEGEND_ROW * entries as f64 + LEGEND_PAD;
    // a legend that would take more than LEGEND_INSIDE of the plot's height goes below the
    // axes, in rows, and the y range stays the data's; decided at the height H, so that a plot
    // grown to keep its data area (natural_height) keeps its legend where it was
    let base_px = plot_px - h.saturating_sub(H) as f64;
    let below = entries > 0 && legend_px / base_px.max(1.0) > LEGEND_INSIDE;
    let legend_rows = if below { legend_layout(p, vx1 - vx0) } else { vec![] };
    let share = (legend_px / plot_px.max(1.0)).clamp(0.2, 0.65);
    let up = if below { 0.0 } else { share / (1.0 - share) };
    let (y0, y1) = match (&p.legend, p.log_y) {
        (SeriesLabelPosition::UpperLeft | SeriesLabelPosition::UpperRight, false) => (y0, y1 + up * (y1 - y0)),
        (SeriesLabelPosition::UpperLeft | SeriesLabelPosition::UpperRight, true) => (y0, y1 * (y1 / y0).powf(up)),
        (SeriesLabelPosition::LowerLeft | SeriesLabelPosition::LowerRight, false) => (y0 - up * (y1 - y0), y1),
        (SeriesLabelPosition::LowerLeft | SeriesLabelPosition::LowerRight, true) => (y0 / (y1 / y0).powf(up), y1),
        _ => (y0, y1),
    };
    match off_scale((y0, y1)) {
        0 => {}
        1 => header.push(entry("1 point off scale", NOTE, false)),
        k => header.push(entry(&format!("{k} points off scale"), NOTE, false)),
    }
    let rows = header_rows(&header, vx1 - vx0);
    Layout { x: (x0, x1), y: (y0, y1), cut, vx: (vx0, vx1), rows, legend_rows }
}
/// The smallest height (px, at least `H`) at which a line plot `w` px wide keeps MIN_DATA_PX
/// for its data between the header above and the axis (and a legend) below: a panel with
/// many claims grows rather than squeezing its data.
pub(crate) fn natural_height(p: &LinePlot, w: u32) -> u32 {
    let data_px = |h: u32| {
        let l = layout(p, (w, h));
        let top = (MARGIN + TITLE_H) as f64 + l.rows.len() as f64 * HEADER_LINE as f64;
        let wave = if p.top_wavelength { TOP_LABEL_AREA as f64 } else { 0.0 };
        h as f64 - top - wave - l.legend_below_px() - (2 * MARGIN + X_LABEL_AREA) as f64
    };
    let mut h = H;
    // a legend inside gets its room from the plot's height, so the y range, and with it the
    // header's off-scale row, can change as the plot grows: a few passes settle it
    for _ in 0..3 {
        let short = MIN_DATA_PX - data_px(h);
        if short <= 0.0 {
            break;
        }
        h += short.ceil() as u32;
    }
    h
}
pub(crate) fn draw_lines<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, p: &LinePlot) -> Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).drawn()?;
    let l = layout(p, root.dim_in_pixel());
    let legend_px = l.legend_below_px();
    let Layout { x: (x0, x1), y: (y0, y1), cut, vx: (vx0, vx1), rows, legend_rows } = l;
    let below = !legend_rows.is_empty();
    let mut b = ChartBuilder::on(root);
    b.margin(MARGIN as u32).x_label_area_size(X_LABEL_AREA as u32).y_label_area_size(Y_LABEL_AREA as u32);
    if p.top_wavelength {
        b.top_x_label_area_size(TOP_LABEL_AREA as u32);
    }
    if rows.is_empty() {
        b.caption(&p.title, (FAMILY, FONT_TITLE));
    } else {
        // the title, then the header's rows below it
        use plotters::style::text_anchor::{HPos, Pos, VPos};
        let w = root.dim_in_pixel().0 as i32;
        let top = Pos::new(HPos::Center, VPos::Top);
        root.draw(&Text::new(
            p.title.clone(),
            (w / 2, MARGIN),
            (FAMILY, FONT_TITLE).into_font().color(&BLACK).pos(top),
        ))
        .drawn()?;
        for (k, row) in rows.iter().enumerate() {
            let y = MARGIN + TITLE_H + k as i32 * HEADER_LINE;
            let total: f64 = row.iter().map(|(_, w)| w).sum::<f64>() + HEADER_GAP * (row.len() - 1) as f64;
            let mut x = (vx0 + vx1) / 2.0 - total / 2.0;
            for ((text, colour), width) in row {
                let style = (FAMILY, FONT_TICK).into_font().color(colour);
                root.draw(&Text::new(text.clone(), (x as i32, y), style)).drawn()?;
                x += width + HEADER_GAP;
            }
        }
        b.margin_top((MARGIN + TITLE_H) as u32 + rows.len() as u32 * HEADER_LINE as u32);
    }
    if below {
        b.margin_bottom((MARGIN as f64 + legend_px) as u32);
        let top = root.dim_in_pixel().1 as f64 - MARGIN as f64 - legend_px + LEGEND_PAD / 2.0;
        draw_legend_below(root, &legend_rows, (vx0, vx1), top)?;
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
                .drawn()?;
            if let Some(h) = p.h_line {
                $chart
                    .draw_series(LineSeries::new(vec![(x0, h), (x1, h)], BLACK.mix(0.5).stroke_width(2)))
                    .drawn()?;
            }
            for b in &p.paper {
                let grey = PAPER_GREY;
                let (lo, hi) = (b.lo.max(x0), b.hi.min(x1));
                $chart
                    .draw_series(std::iter::once(Rectangle::new([(lo, y0), (hi, y1)], grey.mix(0.15).filled())))
                    .drawn()?;
                $chart
                    .draw_series(DashedLineSeries::new(vec![(b.at, y0), (b.at, y1)], 4, 6, grey.stroke_width(3)))
                    .drawn()?;
                // the band's label in the legend (no text on the data)
                $chart
                    .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
                    .drawn()?
                    .label(format!("{} (band: its tolerance)", b.label))
                    .legend(move |(x, y)| Rectangle::new([(x, y - 8), (x + 30, y + 8)], grey.mix(0.35).filled()));
            }
            for (k, (x, label)) in p.v_marks.iter().enumerate() {
                $chart
                    .draw_series(DashedLineSeries::new(vec![(*x, y0), (*x, y1)], 10, 6, BLACK.stroke_width(2)))
                    .drawn()?;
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
                $chart.draw_series(std::iter::once(Text::new(text, (*x, ly), style))).drawn()?;
            }
            for s in &p.behind {
                let pts: Vec<(f64, f64)> = (0..s.x.len())
                    .filter(|&i| s.x[i].is_finite() && s.y[i].is_finite() && !s.is_hollow(i))
                    .map(|i| (s.x[i], s.y[i]))
                    .collect();
                $chart
                    .draw_series(LineSeries::new(pts, s.color.mix(0.35).stroke_width(2)))
                    .drawn()?;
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
                let drawn = drawn.drawn()?;
                // an unnamed curve has no legend row
                if !s.name.is_empty() {
                    drawn
                        .label(s.name.clone())
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 30, y)], c.stroke_width(key_width)));
                }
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
                    // excluded points greyed, their bars cut at the axis; a trusted point's bar
                    // cut at the reach the means set
                    let c = if hollow { greyed(c) } else { c };
                    let clip = |v: f64| if hollow { v.clamp(y0, y1) } else { v.clamp(cut.0, cut.1) };
                    let xe = s.xerr.get(i).copied().unwrap_or(f64::NAN);
                    if xe.is_finite() && xe > 0.0 {
                        // on a log axis a bar reaching zero is cut at the axis, without caps
                        let zero = p.log_x && s.cut_at_log_zero(i);
                        let lo = if zero { x0 } else { x - s.xerr_left(i, xe) };
                        $chart
                            .draw_series(std::iter::once(ErrorBar::new_horizontal(
                                y,
                                lo,
                                x,
                                x + xe,
                                c.stroke_width(2),
                                if zero { 0 } else { 12 },
                            )))
                            .drawn()?;
                    }
                    if e.is_finite() && e > 0.0 {
                        // on a log axis a bar reaching zero is cut at the axis floor
                        let el = s.err_below(i, e);
                        let lo = if p.log_y && y - el <= 0.0 { y0 } else { y - el };
                        let cap = if clip(lo) != lo || clip(y + e) != y + e { 0 } else { cap };
                        $chart
                            .draw_series(std::iter::once(ErrorBar::new_vertical(
                                x,
                                clip(lo),
                                y,
                                clip(y + e),
                                c.stroke_width(2),
                                cap,
                            )))
                            .drawn()?;
                    }
                    let style = if hollow { c.stroke_width(2) } else { c.filled() };
                    if s.x.len() <= 60 || hollow {
                        $chart
                            .draw_series(std::iter::once(Circle::new((x, y), 6, style)))
                            .drawn()?;
                    }
                }
            }
            if !below {
            $chart
                .configure_series_labels()
                .legend_area_size(46)
                .background_style(WHITE)
                .border_style(BLACK)
                .label_font((FAMILY, FONT_TICK))
                .position(p.legend.clone())
                .draw()
                .drawn()?;
            }
            $($then)?
        }};
    }
    match (p.log_x, p.log_y) {
        (true, false) => {
            body!(chart = b.build_cartesian_2d(log_axis(x0, x1), y0..y1).drawn()?)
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
                        .build_cartesian_2d(log_axis(x0, x1), log_axis(y0, y1))
                        .drawn()?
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
                            .drawn()?;
                    }
                )
            } else {
                body!(chart = b.build_cartesian_2d(log_axis(x0, x1), log_axis(y0, y1)).drawn()?)
            }
        }
        (false, true) => {
            body!(chart = b.build_cartesian_2d(x0..x1, log_axis(y0, y1)).drawn()?)
        }
        (false, false) => body!(chart = b.build_cartesian_2d(x0..x1, y0..y1).drawn()?),
    }
    Ok(())
}
/// Render a line plot to `<out>/<stem>.png` and `.svg`.
pub fn line_plot(p: &LinePlot, out: &Path, stem: &str) -> Result<()> {
    png_and_svg(out, stem, (W, natural_height(p, W)), |a| draw_lines(a, p), |a| draw_lines(a, p)).map(|_| ())
}
