//! The journal style: the bundled font, sizes, the palette and colour maps, ticks.

use anyhow::{anyhow, Result};
use plotters::prelude::*;

pub(crate) static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
/// Its bold face (composite letters and titles), so that bold is bold in the PNG and the PDF.
pub(crate) static FONT_BOLD: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans-Bold.ttf");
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
pub(crate) const FONT_TICK: u32 = 36;
pub(crate) const FONT_AXIS: u32 = 38;
pub(crate) const FONT_TITLE: u32 = 38;
/// Colour-blind-safe palette (Okabe-Ito).
pub const PALETTE: [RGBColor; 6] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
];
/// Width (px) of a text of `FONT_TICK` as drawn: the bundled font's glyph advances (a glyph it
/// lacks counts 0.62 em) at the size the PNG draws it (the SVG's is 0.806 of it, so what fits
/// the PNG fits both).
pub(crate) fn text_width(t: &str) -> f64 {
    text_width_at(t, FONT_TICK)
}
/// Width (px) of a text at font size `size` as drawn (as [`text_width`]).
pub(crate) fn text_width_at(t: &str, size: u32) -> f64 {
    static FACE: std::sync::OnceLock<Option<ttf_parser::Face<'static>>> = std::sync::OnceLock::new();
    let em = |c: char| -> f64 {
        FACE.get_or_init(|| ttf_parser::Face::parse(FONT, 0).ok())
            .as_ref()
            .and_then(|f| Some(f.glyph_hor_advance(f.glyph_index(c)?)? as f64 / f.units_per_em() as f64))
            .unwrap_or(0.62)
    };
    t.chars().map(em).sum::<f64>() * size as f64
}
/// Greedy word wrap of `text` at font size `size` to lines at most `max_px` wide as drawn,
/// breaking at ASCII spaces only (a no-break space keeps "n 3" on one line).
pub(crate) fn wrap_px(text: &str, size: u32, max_px: f64) -> Vec<String> {
    wrap_hanging(text, size, max_px, max_px)
}
/// [`wrap_px`] with the first line at most `first_px` wide and the others `rest_px` (a
/// hanging indent).
pub(crate) fn wrap_hanging(text: &str, size: u32, first_px: f64, rest_px: f64) -> Vec<String> {
    let mut lines = Vec::new();
    let mut cur = String::new();
    for w in text.split(' ').filter(|w| !w.is_empty()) {
        let next = if cur.is_empty() { w.to_string() } else { format!("{cur} {w}") };
        let max_px = if lines.is_empty() { first_px } else { rest_px };
        if !cur.is_empty() && text_width_at(&next, size) > max_px {
            lines.push(std::mem::replace(&mut cur, w.to_string()));
        } else {
            cur = next;
        }
    }
    if !cur.is_empty() {
        lines.push(cur);
    }
    lines
}
/// A curve's colour greyed (60 % towards mid grey): its excluded points (too few windows),
/// drawn hollow, still tell which curve they belong to.
pub(crate) fn greyed(c: RGBColor) -> RGBColor {
    let g = |v: u8| (0.4 * v as f64 + 0.6 * 160.0).round() as u8;
    RGBColor(g(c.0), g(c.1), g(c.2))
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
/// The ticks of a log axis over [lo, hi] with 6 labels: the powers of ten plotters' log axis
/// labels (the same values, computed the same way), or, where those are fewer than 3 (a range
/// under about two decades), every 1-2-5 multiple of a power of ten inside the range.
pub(crate) fn log_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let (start, end) = if lo < hi { (lo, hi) } else { (hi, lo) };
    if !(start > 0.0 && end.is_finite()) {
        return vec![];
    }
    let ln10 = 10f64.ln();
    let decades = ((end / start).ln().abs() / ln10).floor().max(1.0) as usize;
    let mut multiplier = 10.0;
    let mut cnt = 1;
    while 6 < decades / cnt {
        multiplier *= 10.0;
        cnt += 1;
    }
    let mut powers = Vec::new();
    let mut v = 10f64.powf((start.ln() / ln10).ceil());
    while v <= end {
        powers.push(v);
        v *= multiplier;
    }
    if powers.len() >= 3 {
        return powers;
    }
    let first = (start.log10().floor() as i32) - 1;
    let last = end.log10().ceil() as i32;
    (first..=last)
        .flat_map(|e| [1.0, 2.0, 5.0].map(|m| m * 10f64.powi(e)))
        .filter(|t| (start..=end).contains(t))
        .collect()
}
/// A log axis over [lo, hi] ticked at [`log_ticks`].
pub(crate) fn log_axis(
    lo: f64,
    hi: f64,
) -> plotters::coord::combinators::WithKeyPoints<plotters::coord::combinators::LogCoord<f64>> {
    use plotters::coord::combinators::{BindKeyPoints, IntoLogRange};
    (lo..hi).log_scale().with_key_points(log_ticks(lo, hi))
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
/// The grey of runs their stationarity test rejected (drawn behind, decide nothing).
pub(crate) const REJECTED: RGBColor = RGBColor(165, 165, 165);
/// The colour of a compared panel's curves (drawn dashed, without bars; darker than the grey
/// of rejected runs).
pub(crate) const COMPARED: RGBColor = RGBColor(60, 60, 60);

/// A plotters result as ours: its error (a drawing-area or backend error, which plotters gives
/// no Display) in its Debug form.
pub(crate) trait Drawn<T> {
    fn drawn(self) -> Result<T>;
}

impl<T, E: std::fmt::Debug> Drawn<T> for std::result::Result<T, E> {
    fn drawn(self) -> Result<T> {
        self.map_err(|e| anyhow!("{e:?}"))
    }
}

#[cfg(test)]
mod tests {
    use super::log_ticks;

    /// Over three decades or more the ticks are plotters' powers of ten; under about two, the
    /// 1-2-5 multiples inside the range, so that a narrow log axis keeps at least three labels.
    #[test]
    fn log_ticks_label_narrow_ranges_at_1_2_5() {
        // equal but for the rounding of powf and repeated products (relative 1e-12)
        let close =
            |a: &[f64], b: &[f64]| a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x / y - 1.0).abs() < 1e-12);
        let wide = log_ticks(3e-7, 0.02);
        assert!(close(&wide, &[1e-6, 1e-5, 1e-4, 1e-3, 1e-2]), "{wide:?}");
        let narrow = log_ticks(1.3e-3, 0.35);
        assert!(close(&narrow, &[2e-3, 5e-3, 1e-2, 2e-2, 5e-2, 0.1, 0.2]), "{narrow:?}");
        // every tick inside the range, whichever way round it is given
        assert_eq!(log_ticks(0.35, 1.3e-3), narrow);
        assert!(log_ticks(0.0, 1.0).is_empty());
        // nine decades: every hundredfold, as plotters labels six at most
        assert_eq!(log_ticks(0.5e-9, 2.0).len(), 5);
    }
}
