//! A speed-accuracy study as one double-column figure (17.8 cm for 2100 px, text at nominal 37
//! px = 7.2 pt in the SVG): one small panel per key number (a-g) with x = the setting and y = the
//! signed difference from the reference in units of the seed-to-seed uncertainty (z), grey bands
//! at +-1 and +-2; (h) the cost (planned cell-node updates) against the setting; (i) the cost
//! against the worst |z| over the numbers, each point labelled with its setting. Unstable
//! settings are hatched strips, the reference a dashed line, the preset's chosen setting a green
//! line. A setting where a number exists in fewer seeds than the study has is drawn hollow.
//! Pure: draws a typed [`StudySummary`], reads no files.

use super::Drawn;
use super::FAMILY;
use super::{nice_ticks, png_and_svg, tick, ticked, Ticked};
use crate::summary::{StudyNumber, StudyRow, StudySummary};
use anyhow::Result;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

const FW: u32 = 2100;
const FH: u32 = 2200;
const TXT: u32 = 37;
const LETTER: u32 = 46;
const CHOSEN: RGBColor = RGBColor(0, 140, 90);

/// The x axis of a study: log10 of the setting where the values span more than a decade.
struct XAxis {
    log: bool,
    lo: f64,
    hi: f64,
}

impl XAxis {
    fn of(values: &[f64]) -> XAxis {
        let (mn, mx) = values.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
        let log = mn > 0.0 && mx > 10.0 * mn;
        let (a, b) = if log { (mn.log10(), mx.log10()) } else { (mn, mx) };
        let pad = if b > a { 0.08 * (b - a) } else { 0.5 };
        // a linear axis of a positive quantity starts at its physical zero where that is near
        let lo = if !log && mn >= 0.0 && a - pad < 0.3 * (b - a) { 0.0 } else { a - pad };
        XAxis { log, lo, hi: b + pad }
    }
    fn at(&self, v: f64) -> f64 {
        if self.log {
            v.log10()
        } else {
            v
        }
    }
    fn label(&self, u: f64) -> String {
        tick(if self.log { 10f64.powf(u) } else { u })
    }
    /// Tick positions (axis units): decades (and 2, 5 within fewer than two decades) on a log
    /// axis, steps of 1, 2 or 5 x 10^k on a linear one.
    fn ticks(&self) -> Vec<f64> {
        if self.log {
            let few = self.hi - self.lo < 2.0;
            let mut t = Vec::new();
            for k in self.lo.floor() as i32..=self.hi.ceil() as i32 {
                for m in if few { &[1.0, 2.0, 5.0][..] } else { &[1.0][..] } {
                    let u = (m * 10f64.powi(k)).log10();
                    if u >= self.lo && u <= self.hi {
                        t.push(u);
                    }
                }
            }
            t
        } else {
            nice_ticks(self.lo, self.hi)
        }
    }
    /// Half the width of a hatched strip, in axis units.
    fn strip(&self) -> f64 {
        0.025 * (self.hi - self.lo)
    }
}

type Coord = Cartesian2d<Ticked, Ticked>;

/// Ticks of a log10 axis over [a, b]: its decades, with 2 and 5 between them where the axis
/// spans under two decades, or its middle where none of those falls inside (a study whose
/// settings all cost the same: a sampling study records one trajectory).
fn log_ticks(a: f64, b: f64) -> Vec<f64> {
    let steps: &[f64] = if b - a < 2.0 { &[1.0, 2.0, 5.0] } else { &[1.0] };
    let t: Vec<f64> = (a.floor() as i32..=b.ceil() as i32)
        .flat_map(|k| steps.iter().map(move |m| (m * 10f64.powi(k)).log10()))
        .filter(|u| *u >= a && *u <= b)
        .collect();
    if t.is_empty() {
        vec![(a + b) / 2.0]
    } else {
        t
    }
}

/// The label of a log10 tick: `1e9` at a decade, `3.1e9` between.
fn log_label(v: f64) -> String {
    if (v - v.round()).abs() < 1e-9 {
        format!("{:.0e}", 10f64.powf(v))
    } else {
        format!("{:.1e}", 10f64.powf(v))
    }
}

fn param_label(s: &StudySummary) -> String {
    match s.param.as_str() {
        "numerics.dt" => "time step dt".into(),
        "numerics.box" => "box side L".into(),
        "numerics.margin" => "patch margin".into(),
        "numerics.t_end" => "run length (τ)".into(),
        "numerics.sample_every" => "sampling interval".into(),
        "numerics.seeds" => "seeds averaged".into(),
        p => p.to_string(),
    }
}

/// Draw the marks every panel shares: unstable strips, the reference and the chosen setting.
fn marks<DB: DrawingBackend>(
    ch: &mut ChartContext<DB, Coord>,
    s: &StudySummary,
    x: &XAxis,
    (y0, y1): (f64, f64),
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let w = x.strip();
    for r in s.rows.iter().filter(|r| !r.stable) {
        let c = x.at(r.value);
        ch.draw_series(std::iter::once(Rectangle::new([(c - w, y0), (c + w, y1)], RGBColor(235, 235, 235).filled())))
            .drawn()?;
        let n = 10;
        for k in 0..=n {
            let t = k as f64 / n as f64;
            let ya = y0 + t * (y1 - y0);
            let yb = (ya + 0.25 * (y1 - y0)).min(y1);
            ch.draw_series(std::iter::once(PathElement::new(
                vec![(c - w, ya), (c + w, yb)],
                RGBColor(150, 150, 150).stroke_width(2),
            )))
            .drawn()?;
        }
    }
    let dashed = |u: f64| -> Vec<PathElement<(f64, f64)>> {
        (0..12)
            .filter(|k| k % 2 == 0)
            .map(|k| {
                let (a, b) = (y0 + k as f64 / 12.0 * (y1 - y0), y0 + (k + 1) as f64 / 12.0 * (y1 - y0));
                PathElement::new(vec![(u, a), (u, b)], BLACK.stroke_width(2))
            })
            .collect()
    };
    ch.draw_series(dashed(x.at(s.reference))).drawn()?;
    if let Some(c) = s.chosen {
        ch.draw_series(std::iter::once(PathElement::new(vec![(x.at(c), y0), (x.at(c), y1)], CHOSEN.stroke_width(3))))
            .drawn()?;
    }
    Ok(())
}

/// The axes of one small panel: ranges with their ticks, tick labels and descriptions.
struct Axes<'f> {
    x: Ticked,
    y: Ticked,
    x_fmt: &'f dyn Fn(&f64) -> String,
    y_fmt: &'f dyn Fn(&f64) -> String,
    x_desc: String,
    y_desc: Option<&'f str>,
}

/// A small panel: its letter, its title (and a second line under it, `sub`: the reference's
/// value, kept off the plotted points) and its axes drawn, ready for series.
fn chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    letter: &str,
    title: &str,
    sub: Option<&str>,
    axes: Axes,
) -> Result<ChartContext<'a, DB, Coord>>
where
    DB::ErrorType: 'static,
{
    area.draw(&Text::new(letter.to_string(), (6, 4), (FAMILY, LETTER).into_font().style(FontStyle::Bold))).drawn()?;
    let (w, _) = area.dim_in_pixel();
    let centre = plotters::style::text_anchor::Pos::new(
        plotters::style::text_anchor::HPos::Center,
        plotters::style::text_anchor::VPos::Top,
    );
    let lines: Vec<&str> = std::iter::once(title).chain(sub).collect();
    for (i, l) in lines.iter().enumerate() {
        area.draw(&Text::new(
            l.to_string(),
            (w as i32 / 2, 12 + 44 * i as i32),
            (FAMILY, TXT).into_font().color(&BLACK).pos(centre),
        ))
        .drawn()?;
    }
    let mut ch = ChartBuilder::on(area)
        .margin_top(12 + 44 * lines.len() as u32 + 8)
        .margin_right(24)
        // clear of the next row's title
        .margin_bottom(28)
        .x_label_area_size(105)
        .y_label_area_size(110)
        .build_cartesian_2d(axes.x, axes.y)
        .drawn()?;
    let mut mesh = ch.configure_mesh();
    mesh.disable_mesh()
        .x_label_formatter(axes.x_fmt)
        .y_label_formatter(axes.y_fmt)
        .x_desc(axes.x_desc)
        .label_style((FAMILY, TXT))
        .axis_desc_style((FAMILY, TXT));
    if let Some(d) = axes.y_desc {
        mesh.y_desc(d);
    }
    mesh.draw().drawn()?;
    Ok(ch)
}

fn number_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    s: &StudySummary,
    k: StudyNumber,
    letter: &str,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let x = XAxis::of(&s.rows.iter().map(|r| r.value).collect::<Vec<_>>());
    let pts: Vec<(f64, f64, bool)> = s
        .rows
        .iter()
        .filter_map(|r| r.error.get(&k).and_then(|er| er.z).map(|z| (x.at(r.value), z, s.partial(r, k))))
        .collect();
    let zmax = pts.iter().map(|p| p.1.abs()).fold(3.0f64, f64::max) * 1.1;
    let y = (-zmax, zmax);
    let reference = s.rows.iter().find(|r| r.value == s.reference).map(|r| &r.numbers[&k]);
    let at_ref = match reference.and_then(|m| m.mean) {
        Some(m) => format!(
            "ref {}{}",
            tick(crate::summary::sig(m, 3)),
            reference
                .and_then(|r| r.sem)
                .map(|e| format!(" ± {}", tick(crate::summary::sig(e, 2))))
                .unwrap_or_default()
        ),
        None => match (s.rows.iter().find(|r| r.value == s.reference), k) {
            (Some(r), StudyNumber::SqLowQWavelength) if r.sq_status.is_some() => {
                format!("not computed: {}", r.sq_status.clone().unwrap_or_default())
            }
            (Some(r), StudyNumber::SqLowQWavelength) if r.sq_unresolved_seeds > 0 => {
                format!("ref unresolved ({}/{} seeds)", r.sq_unresolved_seeds, s.seeds_of(r))
            }
            (Some(r), StudyNumber::SqLowQWavelength) if r.box_stationary_runs == 0 => {
                "ref: no run stationary in the box modes".into()
            }
            (Some(r), _) if r.stationary_runs == 0 => "ref: no run stationary".into(),
            _ => "none at the reference".into(),
        },
    };
    let axes = Axes {
        x: ticked(x.lo, x.hi, x.ticks()),
        y: ticked(y.0, y.1, nice_ticks(y.0, y.1)),
        x_fmt: &|u| x.label(*u),
        y_fmt: &|v| tick(*v),
        x_desc: param_label(s),
        y_desc: Some("z"),
    };
    let mut ch = chart(area, letter, &k.label(s.d_small, s.d_large), Some(&at_ref), axes)?;
    for (b, c) in [(2.0, RGBColor(236, 236, 236)), (1.0, RGBColor(212, 212, 212))] {
        ch.draw_series(std::iter::once(Rectangle::new([(x.lo, -b), (x.hi, b)], c.filled()))).drawn()?;
    }
    ch.draw_series(std::iter::once(PathElement::new(vec![(x.lo, 0.0), (x.hi, 0.0)], BLACK.stroke_width(1)))).drawn()?;
    marks(&mut ch, s, &x, y)?;
    let c = RGBColor(0, 90, 181);
    let clip = |z: f64| z.clamp(y.0, y.1);
    ch.draw_series(pts.iter().map(|&(u, z, partial)| {
        let st = if partial { c.stroke_width(3) } else { c.filled() };
        Circle::new((u, clip(z)), 11, st)
    }))
    .drawn()?;
    Ok(())
}

fn cost_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, s: &StudySummary) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let x = XAxis::of(&s.rows.iter().map(|r| r.value).collect::<Vec<_>>());
    let c: Vec<f64> = s.rows.iter().map(|r| r.cell_node_updates.log10()).collect();
    let (a, b) = c.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
    let y = (a - 0.15 * (b - a).max(0.5), b + 0.15 * (b - a).max(0.5));
    let axes = Axes {
        x: ticked(x.lo, x.hi, x.ticks()),
        y: ticked(y.0, y.1, log_ticks(y.0, y.1)),
        x_fmt: &|u| x.label(*u),
        y_fmt: &|v| log_label(*v),
        x_desc: param_label(s),
        y_desc: None,
    };
    let mut ch = chart(area, "h", "cost: cell-node updates", None, axes)?;
    marks(&mut ch, s, &x, y)?;
    let pts: Vec<(f64, f64)> = s.rows.iter().zip(&c).map(|(r, c)| (x.at(r.value), *c)).collect();
    ch.draw_series(LineSeries::new(pts.clone(), BLACK.stroke_width(2))).drawn()?;
    ch.draw_series(pts.iter().map(|p| Circle::new(*p, 9, BLACK.filled()))).drawn()?;
    Ok(())
}

fn summary_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, s: &StudySummary) -> Result<()>
where
    DB::ErrorType: 'static,
{
    // hollow, as in the panels above, where the worst number exists in fewer seeds than the
    // study has
    let pts: Vec<(f64, f64, &StudyRow, bool)> = s
        .rows
        .iter()
        .filter(|r| r.stable)
        .filter_map(|r| r.worst_z().map(|(z, k)| (r.cell_node_updates.log10(), z, r, s.partial(r, k))))
        .collect();
    let (a, b) = pts.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.0), b.max(p.0)));
    let (a, b) = if a.is_finite() { (a, b) } else { (0.0, 1.0) };
    let x = (a - 0.12 * (b - a).max(0.5), b + 0.25 * (b - a).max(0.5));
    // room above the highest point for its upright label
    let ymax = pts.iter().map(|p| p.1).fold(3.0f64, f64::max) * 1.75;
    let axes = Axes {
        x: ticked(x.0, x.1, log_ticks(x.0, x.1)),
        y: ticked(0.0, ymax, nice_ticks(0.0, ymax)),
        x_fmt: &|v| log_label(*v),
        y_fmt: &|v| tick(*v),
        x_desc: "cell-node updates".into(),
        y_desc: Some("worst |z|"),
    };
    let mut ch = chart(area, "i", "worst |z| against cost", None, axes)?;
    for (bnd, c) in [(2.0, RGBColor(236, 236, 236)), (1.0, RGBColor(212, 212, 212))] {
        ch.draw_series(std::iter::once(Rectangle::new([(x.0, 0.0), (x.1, bnd)], c.filled()))).drawn()?;
    }
    let font = (FAMILY, TXT).into_font();
    // a label is rotated upright; where points share a cost (a sampling study: one trajectory)
    // the next label moves right until it clears those placed
    let (w, _) = area.dim_in_pixel();
    let label_w = (TXT as f64 + 6.0) / w as f64 * (x.1 - x.0) * 1.25;
    let mut placed: Vec<(f64, f64, f64)> = Vec::new(); // (x, y from, y to)
    for (u, z, r, partial) in &pts {
        let (y_lo, y_hi) = (z.min(ymax) + 0.05 * ymax, z.min(ymax) + 0.05 * ymax + 0.3 * ymax);
        let mut lx = *u;
        while placed.iter().any(|&(px, a, b)| (px - lx).abs() < label_w && y_lo < b && a < y_hi) {
            lx += label_w;
        }
        placed.push((lx, y_lo, y_hi));
        let col = if Some(r.value) == s.chosen { CHOSEN } else { RGBColor(0, 90, 181) };
        let st = if *partial { col.stroke_width(3) } else { col.filled() };
        ch.draw_series(std::iter::once(Circle::new((*u, z.min(ymax)), 10, st))).drawn()?;
        // labels upright above their points (rotated: the points sit close on the cost axis)
        ch.draw_series(std::iter::once(Text::new(
            tick(r.value),
            (lx, y_lo),
            font.clone().color(&col).transform(FontTransform::Rotate270).pos(plotters::style::text_anchor::Pos::new(
                plotters::style::text_anchor::HPos::Left,
                plotters::style::text_anchor::VPos::Center,
            )),
        )))
        .drawn()?;
    }
    Ok(())
}

fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, s: &StudySummary) -> Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).drawn()?;
    let (head, body) = root.split_vertically(236);
    let font = (FAMILY, TXT).into_font();
    let unstable = match s.smallest_unstable {
        Some(u) => format!("; unstable from {} (hatched)", tick(u)),
        None => String::new(),
    };
    head.draw(&Text::new(
        format!(
            "{}: {} swept, {} seed(s), {} (packing {}){unstable}",
            s.panel,
            param_label(s),
            s.seeds.len(),
            s.setup.scenario,
            tick(s.setup.packing)
        ),
        (20, 14),
        (FAMILY, TXT + 4).into_font().style(FontStyle::Bold),
    ))
    .drawn()?;
    let counts: Vec<String> = s
        .rows
        .iter()
        .filter(|r| r.stable)
        .map(|r| format!("{}: {}/{}", tick(r.value), r.stationary_runs, r.runs))
        .collect();
    let own = if s.param == "numerics.seeds" {
        "the setting's SEM (its runs are the reference's)"
    } else {
        "the two SEMs combined"
    };
    let lines = [
        s.setup.line(&s.param),
        format!(
            "runs the panels' stationarity test passed (only their stationary frames count): {}",
            counts.join(", ")
        ),
        format!("z = (setting − reference) / {own}, a side with one run adding none; bands ±1, ±2"),
        format!(
            "dashed: reference {}; green: the preset's {}; hollow: fewer runs than seeds; ref: mean ± SEM",
            tick(s.reference),
            s.chosen.map(tick).unwrap_or_else(|| "(not among the values)".into())
        ),
    ];
    for (i, l) in lines.into_iter().enumerate() {
        head.draw(&Text::new(l, (20, 62 + 42 * i as i32), font.clone())).drawn()?;
    }
    let cells = body.split_evenly((3, 3));
    let letters = ["a", "b", "c", "d", "e", "f", "g"];
    for (i, k) in StudyNumber::ALL.iter().enumerate() {
        number_panel(&cells[i], s, *k, letters[i])?;
    }
    cost_panel(&cells[7], s)?;
    summary_panel(&cells[8], s)?;
    Ok(())
}

/// Render a study to `<out>/<stem>.png` and `.svg`.
pub fn study_figure(s: &StudySummary, out: &Path, stem: &str) -> Result<()> {
    png_and_svg(out, stem, (FW, FH), |a| draw(a, s), |a| draw(a, s)).map(|_| ())
}
