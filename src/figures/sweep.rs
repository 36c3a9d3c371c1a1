//! The mechanism sweep as one double-column figure (17.8 cm for 2100 px; text at nominal 37 px,
//! which the SVG writes as 29.8 px = 7.2 pt): (a) d* against l_seg with y = x and the fitted
//! line, (b) where the
//! paper's claims live in the plane (regions decided from the signs of r at the smallest and
//! largest windows), (c) d*, (d) l_seg, (e) r at the smallest window, (f) r at the largest.
//! Maps: zeta (log-spaced columns) x packing (rows); sequential viridis for lengths, a diverging
//! cool-warm map centred on 0 with symmetric limits for r; the paper's three points ringed.
//! Pure: draws a typed [`SweepSummary`], reads no files.

use super::Drawn;
use super::FAMILY;
use super::{coolwarm, png_and_svg, viridis};
use crate::analysis::mechanism::{PointNumber, Region, SweepPoint, SweepSummary};
use anyhow::Result;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

const FW: u32 = 2100;
const FH: u32 = 2460;
const TXT: u32 = 37;
const LETTER: u32 = 46;

/// Text colour readable on a fill.
fn ink_on(c: RGBColor) -> RGBColor {
    let l = 0.2126 * c.0 as f64 + 0.7152 * c.1 as f64 + 0.0722 * c.2 as f64;
    if l < 120.0 {
        WHITE
    } else {
        BLACK
    }
}

fn region_fill(r: Region) -> RGBColor {
    match r {
        Region::PositiveAllScales => RGBColor(230, 159, 0),
        Region::Crossover => RGBColor(0, 158, 115),
        Region::NegativeAllScales => RGBColor(86, 180, 233),
        Region::Undecided => RGBColor(200, 200, 200),
        Region::NotStationary => RGBColor(235, 235, 235),
    }
}

fn fmt_num(n: &PointNumber) -> String {
    match (n.value, n.err) {
        (Some(v), Some(er)) => format!("{v:.1}\n±{er:.1}"),
        (Some(v), None) => format!("{v:.1}"),
        _ => "none".into(),
    }
}

/// One map: a value per point, its text, and a colour per value.
struct MapSpec<'a> {
    letter: &'a str,
    title: String,
    value: &'a dyn Fn(&SweepPoint) -> Option<f64>,
    text: &'a dyn Fn(&SweepPoint) -> String,
    colour: &'a dyn Fn(f64) -> RGBColor,
    /// Colour-bar limits and its label.
    limits: (f64, f64),
    bar_label: String,
}

fn point_at(s: &SweepSummary, i: usize, j: usize) -> Option<&SweepPoint> {
    s.points.iter().find(|p| p.zeta == s.zeta[i] && p.packing == s.packing[j])
}

fn draw_map<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, s: &SweepSummary, m: &MapSpec) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let (w, h) = area.dim_in_pixel();
    let (left, top, bottom, bar) = (150i32, if m.letter == "b" { 170i32 } else { 70i32 }, 120i32, 170i32);
    let (pw, ph) = (w as i32 - left - bar - 20, h as i32 - top - bottom);
    let (nz, np) = (s.zeta.len() as i32, s.packing.len() as i32);
    let (cw, ch) = (pw / nz, ph / np);
    let font = (FAMILY, TXT).into_font();
    area.draw(&Text::new(m.letter.to_string(), (10, 10), (FAMILY, LETTER).into_font().style(FontStyle::Bold)))
        .drawn()?;
    area.draw(&Text::new(m.title.clone(), (left, 22), font.clone())).drawn()?;
    for i in 0..nz {
        for j in 0..np {
            let (x0, y0) = (left + i * cw, top + (np - 1 - j) * ch);
            let p = point_at(s, i as usize, j as usize);
            let v = p.and_then(|p| (m.value)(p));
            // every value coloured; a point whose runs still drift is hatched over its colour
            let fill = match v {
                Some(v) => (m.colour)(v),
                None => RGBColor(235, 235, 235),
            };
            area.draw(&Rectangle::new([(x0, y0), (x0 + cw, y0 + ch)], fill.filled())).drawn()?;
            if p.is_some_and(|p| !p.stationary) {
                // hatched: not stationary by t_end, not placed
                for k in (0..cw + ch).step_by(28) {
                    let a = (x0 + k.min(cw), y0 + (k - cw).max(0));
                    let b = (x0 + (k - ch).max(0), y0 + k.min(ch));
                    area.draw(&PathElement::new(vec![a, b], WHITE.mix(0.45).stroke_width(2))).drawn()?;
                }
            }
            area.draw(&Rectangle::new([(x0, y0), (x0 + cw, y0 + ch)], WHITE.stroke_width(2))).drawn()?;
            if let Some(p) = p {
                let t = (m.text)(p);
                let ink = ink_on(fill);
                let style = font.clone().color(&ink).pos(plotters::style::text_anchor::Pos::new(
                    plotters::style::text_anchor::HPos::Center,
                    plotters::style::text_anchor::VPos::Center,
                ));
                for (li, line) in t.lines().enumerate() {
                    let dy = (li as i32 - (t.lines().count() as i32 - 1) / 2) * (TXT as i32 + 4)
                        - if t.lines().count() == 2 { (TXT as i32) / 2 } else { 0 };
                    area.draw(&Text::new(line.to_string(), (x0 + cw / 2, y0 + ch / 2 + dy), style.clone())).drawn()?;
                }
            }
            if s.paper_points.iter().any(|(z, pk, _)| *z == s.zeta[i as usize] && *pk == s.packing[j as usize]) {
                area.draw(&Rectangle::new([(x0 + 4, y0 + 4), (x0 + cw - 4, y0 + ch - 4)], BLACK.stroke_width(4)))
                    .drawn()?;
            }
        }
    }
    // axes: tick labels at the cell centres
    let centre = plotters::style::text_anchor::Pos::new(
        plotters::style::text_anchor::HPos::Center,
        plotters::style::text_anchor::VPos::Top,
    );
    for (i, z) in s.zeta.iter().enumerate() {
        let x = left + i as i32 * cw + cw / 2;
        area.draw(&Text::new(format!("{:.1}", z * 1e3), (x, top + ph + 8), font.clone().color(&BLACK).pos(centre)))
            .drawn()?;
    }
    area.draw(&Text::new(
        "activity ζ (10⁻³)".to_string(),
        (left + pw / 2, top + ph + 50),
        font.clone().color(&BLACK).pos(centre),
    ))
    .drawn()?;
    let right = plotters::style::text_anchor::Pos::new(
        plotters::style::text_anchor::HPos::Right,
        plotters::style::text_anchor::VPos::Center,
    );
    for (j, p) in s.packing.iter().enumerate() {
        let y = top + (np - 1 - j as i32) * ch + ch / 2;
        area.draw(&Text::new(format!("{p:.1}"), (left - 10, y), font.clone().color(&BLACK).pos(right))).drawn()?;
    }
    area.draw(&Text::new(
        "packing".to_string(),
        (left - 125, top + ph / 2),
        font.clone().transform(FontTransform::Rotate270).color(&BLACK).pos(centre),
    ))
    .drawn()?;
    // colour bar: as tall as the map
    let (bx, bw) = (left + pw + 20, 26);
    if m.limits.1 > m.limits.0 {
        for k in 0..ph {
            let t = 1.0 - k as f64 / ph as f64;
            let v = m.limits.0 + t * (m.limits.1 - m.limits.0);
            area.draw(&Rectangle::new([(bx, top + k), (bx + bw, top + k + 1)], (m.colour)(v).filled())).drawn()?;
        }
        let left_mid = plotters::style::text_anchor::Pos::new(
            plotters::style::text_anchor::HPos::Left,
            plotters::style::text_anchor::VPos::Center,
        );
        for (v, y) in [(m.limits.1, top), (m.limits.0, top + ph)] {
            area.draw(&Text::new(format!("{v:.2}"), (bx + bw + 6, y), font.clone().color(&BLACK).pos(left_mid)))
                .drawn()?;
        }
        area.draw(&Text::new(
            m.bar_label.clone(),
            (bx + bw + 6, top + ph / 2),
            font.clone().color(&BLACK).pos(left_mid),
        ))
        .drawn()?;
    }
    Ok(())
}

fn draw_regions<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, s: &SweepSummary) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let text = |p: &SweepPoint| {
        let short = match p.region {
            Region::PositiveAllScales => "+ all",
            Region::Crossover => "cross",
            Region::NegativeAllScales => "− all",
            Region::Undecided => "?",
            Region::NotStationary => "drift",
        };
        short.to_string()
    };
    let value = |p: &SweepPoint| Some(p.region as usize as f64);
    let colour = |v: f64| {
        let r = [
            Region::PositiveAllScales,
            Region::Crossover,
            Region::NegativeAllScales,
            Region::Undecided,
            Region::NotStationary,
        ];
        region_fill(r[(v as usize).min(4)])
    };
    draw_map(
        area,
        s,
        &MapSpec {
            letter: "b",
            title: "sign of r at the smallest / largest window".into(),
            value: &value,
            text: &text,
            colour: &colour,
            limits: (0.0, 0.0),
            bar_label: String::new(),
        },
    )?;
    // legend under the title
    let items = [
        (Region::PositiveAllScales, "+ all scales"),
        (Region::Crossover, "cross: + small, − large"),
        (Region::NegativeAllScales, "− all scales"),
        (Region::Undecided, "? undecided (hatched: drift)"),
    ];
    let font = (FAMILY, TXT).into_font();
    for (k, (r, label)) in items.iter().enumerate() {
        let (x, y) = (20 + (k as i32 % 2) * 420, 70 + (k as i32 / 2) * 46);
        area.draw(&Rectangle::new([(x, y), (x + 26, y + 26)], region_fill(*r).filled())).drawn()?;
        area.draw(&Text::new(label.to_string(), (x + 34, y), font.clone())).drawn()?;
    }
    Ok(())
}

fn draw_relation<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, s: &SweepSummary) -> Result<()>
where
    DB::ErrorType: 'static,
{
    area.draw(&Text::new("a", (10, 10), (FAMILY, LETTER).into_font().style(FontStyle::Bold))).drawn()?;
    let pts: Vec<&SweepPoint> = s.relation_points.iter().map(|&i| &s.points[i]).collect();
    let hi = s
        .points
        .iter()
        .filter(|p| p.crossover.value.is_some() && p.segregation.value.is_some())
        .flat_map(|p| {
            [
                p.segregation.value.unwrap_or(0.0) + p.segregation.err.unwrap_or(0.0),
                p.crossover.value.unwrap_or(0.0) + p.crossover.err.unwrap_or(0.0),
            ]
        })
        .fold(4.0f64, f64::max)
        * 1.1;
    let area = area.margin(50, 10, 30, 10);
    let mut chart = ChartBuilder::on(&area)
        .x_label_area_size(80)
        .y_label_area_size(100)
        .build_cartesian_2d(0.0..hi, 0.0..hi)
        .drawn()?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("segregation length (D)")
        .y_desc("crossover d* (D)")
        .label_style((FAMILY, TXT))
        .axis_desc_style((FAMILY, TXT + 2))
        .x_labels(6)
        .y_labels(6)
        .draw()
        .drawn()?;
    chart
        .draw_series(std::iter::once(PathElement::new(vec![(0.0, 0.0), (hi, hi)], BLACK.stroke_width(2))))
        .drawn()?
        .label("y = x")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 30, y)], BLACK.stroke_width(2)));
    if let Some(f) = &s.relation.fit {
        let c = RGBColor(213, 94, 0);
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(0.0, f.intercept), (hi, f.intercept + f.slope * hi)],
                c.stroke_width(3),
            )))
            .drawn()?
            .label(format!("fit: slope {:.2} [{:.2}, {:.2}]", f.slope, f.slope_95[0], f.slope_95[1]))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 30, y)], c.stroke_width(3)));
    }
    // points whose runs still drift: grey and hollow, not fitted
    let grey = RGBColor(150, 150, 150);
    let drifting: Vec<&SweepPoint> = s
        .points
        .iter()
        .filter(|p| !p.stationary && p.crossover.value.is_some() && p.segregation.value.is_some())
        .filter(|p| p.crossover.value.unwrap() < hi && p.segregation.value.unwrap() < hi)
        .collect();
    if !drifting.is_empty() {
        chart
            .draw_series(drifting.iter().map(|p| {
                Circle::new((p.segregation.value.unwrap(), p.crossover.value.unwrap()), 8, grey.stroke_width(2))
            }))
            .drawn()?
            .label("not stationary (not fitted)")
            .legend(move |(x, y)| Circle::new((x + 15, y), 8, grey.stroke_width(2)));
    }
    let blue = RGBColor(0, 114, 178);
    for p in &pts {
        let (x, y) = (p.segregation.value.unwrap(), p.crossover.value.unwrap());
        let (ex, ey) = (p.segregation.err.unwrap_or(0.0), p.crossover.err.unwrap_or(0.0));
        chart
            .draw_series([
                PathElement::new(vec![(x - ex, y), (x + ex, y)], blue.stroke_width(2)),
                PathElement::new(vec![(x, y - ey), (x, y + ey)], blue.stroke_width(2)),
            ])
            .drawn()?;
        let paper = s.paper_points.iter().any(|(z, pk, _)| *z == p.zeta && *pk == p.packing);
        chart
            .draw_series(std::iter::once(Circle::new(
                (x, y),
                if paper { 11 } else { 8 },
                if paper { BLACK.filled() } else { blue.filled() },
            )))
            .drawn()?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .label_font((FAMILY, TXT))
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK.mix(0.3))
        .draw()
        .drawn()?;
    Ok(())
}

fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, s: &SweepSummary) -> Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).drawn()?;
    let (top, rest) = root.split_vertically(104);
    let title = format!(
        "Mechanism sweep ({}): L = {}, t = {} τ, {} seeds per point; {}",
        s.preset,
        s.box_size,
        s.t_end,
        s.seeds.len(),
        s.relation.verdict.words()
    );
    let stationary = s.points.iter().filter(|p| p.stationary).count();
    let sub = format!(
        "{stationary} of {} points stationary by their drift test (the others hatched); ± SEM over runs; \
         outlined: the paper's points",
        s.points.len()
    );
    top.draw(&Text::new(title, (20, 10), (FAMILY, TXT + 2).into_font())).drawn()?;
    top.draw(&Text::new(sub, (20, 58), (FAMILY, TXT).into_font())).drawn()?;
    let cells = rest.split_evenly((3, 2));
    draw_relation(&cells[0], s)?;
    draw_regions(&cells[1], s)?;
    let lengths = s
        .points
        .iter()
        .flat_map(|p| [p.crossover.value, p.segregation.value])
        .flatten()
        .fold(0.0f64, f64::max)
        .max(1.0);
    let rmax = s
        .points
        .iter()
        .flat_map(|p| [p.r_small.value, p.r_large.value])
        .flatten()
        .fold(0.0f64, |a, v| a.max(v.abs()))
        .max(0.01);
    let seq = move |v: f64| viridis(v / lengths);
    let div = move |v: f64| coolwarm(0.5 + v / (2.0 * rmax));
    let crossing = |p: &SweepPoint| {
        let mut t = fmt_num(&p.crossover);
        if p.crossover.value.is_none() {
            t = match p.d_range {
                Some([a, b]) => format!("none in\n{a:.1}-{b:.1}"),
                None => "no window".into(),
            };
        } else if p.crossover.runs_with < p.crossover.runs {
            t = format!("{t}\n{} of {}", p.crossover.runs_with, p.crossover.runs);
        }
        t
    };
    draw_map(
        &cells[2],
        s,
        &MapSpec {
            letter: "c",
            title: "crossover d* (D)".into(),
            value: &|p| p.crossover.value,
            text: &crossing,
            colour: &seq,
            limits: (0.0, lengths),
            bar_label: "D".into(),
        },
    )?;
    draw_map(
        &cells[3],
        s,
        &MapSpec {
            letter: "d",
            title: "segregation length (D)".into(),
            value: &|p| p.segregation.value,
            text: &|p| fmt_num(&p.segregation),
            colour: &seq,
            limits: (0.0, lengths),
            bar_label: "D".into(),
        },
    )?;
    let r_text = |n: &PointNumber, d: Option<f64>| match (n.value, n.err) {
        (Some(v), Some(er)) => format!("{v:.2}\n±{er:.2}\n{:.1} D", d.unwrap_or(f64::NAN)),
        (Some(v), None) => format!("{v:.3}"),
        _ => "n/a".into(),
    };
    draw_map(
        &cells[4],
        s,
        &MapSpec {
            letter: "e",
            title: "r at the smallest window".into(),
            value: &|p| p.r_small.value,
            text: &|p| r_text(&p.r_small, p.d_small),
            colour: &div,
            limits: (-rmax, rmax),
            bar_label: "r".into(),
        },
    )?;
    draw_map(
        &cells[5],
        s,
        &MapSpec {
            letter: "f",
            title: "r at the largest window".into(),
            value: &|p| p.r_large.value,
            text: &|p| r_text(&p.r_large, p.d_large),
            colour: &div,
            limits: (-rmax, rmax),
            bar_label: "r".into(),
        },
    )?;
    Ok(())
}

/// Render `<out>/<stem>.png` and `.svg`.
pub fn render(stem: &str, s: &SweepSummary, out: &Path) -> Result<()> {
    png_and_svg(out, stem, (FW, FH), |a| draw(a, s), |a| draw(a, s)).map(|_| ())
}
