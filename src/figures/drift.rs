//! The drift figure: the observables that drift after a start, block means of every run
//! against time (one thin line per run, coloured by its start), with each stationary run's
//! stationary start dashed in its colour. Seven small panels and a key, 2 columns.

use super::style::log_axis;
use super::Drawn;
use super::FAMILY;
use super::{finite_range, tick, wrap_hanging, wrap_px, PALETTE};
use crate::summary::{Blocks, DriftData, DriftRun};
use anyhow::Result;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

// 1800 px print at two columns (17.8 cm); plotters writes an SVG font-size of 0.806 x these
// sizes, so 32 px is 7.2 pt and the key's 31 px 7.0 pt there
const FW: u32 = 1800;
const FONT: u32 = 32;
const KEY_FONT: u32 = 31;
/// A key line's height and a continuation line's indent (px).
const KEY_LINE: u32 = 40;
const INDENT: i32 = 30;
/// The title's height and a panel row's (px).
const TITLE_H: u32 = 100;
const ROW: u32 = 450;

fn colour_of(start: &str) -> RGBColor {
    if start == "random" {
        PALETTE[1]
    } else {
        PALETTE[0]
    }
}

/// One observable's block means, read from a run's blocks (None: a block without a value).
type Observable = fn(&Blocks) -> Vec<Option<f64>>;

fn each(v: &[f64]) -> Vec<Option<f64>> {
    v.iter().map(|x| Some(*x)).collect()
}

/// The block means of one observable of a run, at the blocks' midpoints (blocks with no value
/// left out).
fn series(run: &DriftRun, of: Observable) -> Vec<(f64, f64)> {
    let b = &run.blocks;
    b.t_lo
        .iter()
        .zip(&b.t_hi)
        .zip(of(b))
        .filter_map(|((a, c), y)| y.filter(|y| y.is_finite()).map(|y| ((a + c) / 2.0, y)))
        .collect()
}

fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    runs: &[DriftRun],
    of: Observable,
    label: &str,
    log_y: bool,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let all: Vec<Vec<(f64, f64)>> = runs.iter().map(|r| series(r, of)).collect();
    let t_end = runs.iter().map(|r| r.t_end).fold(0.0, f64::max);
    let (y0, y1) = finite_range(all.iter().flatten().map(|p| p.1), log_y);
    // room for the widest tick label and the axis title beside it
    let widest = [y0, y1, 0.5 * (y0 + y1)]
        .iter()
        .map(|v| super::style::text_width_at(&super::tick_in(*v, y1 - y0), FONT))
        .fold(0.0, f64::max);
    let mut b = ChartBuilder::on(area);
    b.margin(14).margin_right(44).x_label_area_size(84).y_label_area_size((widest as u32 + 75).max(140));
    macro_rules! body {
        ($chart:expr) => {{
            let mut chart = $chart;
            chart
                .configure_mesh()
                .disable_mesh()
                .x_desc("t (τ after relaxation)")
                .y_desc(label)
                .label_style((FAMILY, FONT))
                .axis_desc_style((FAMILY, FONT))
                .x_labels(5)
                .y_labels(5)
                .x_label_formatter(&|v| tick(*v))
                .y_label_formatter(&|v| super::tick_in(*v, y1 - y0))
                .draw()
                .drawn()?;
            for (r, pts) in runs.iter().zip(&all) {
                let c = colour_of(r.start.as_deref().unwrap_or(""));
                let style = if r.stationary { c.stroke_width(2) } else { c.mix(0.4).stroke_width(2) };
                chart.draw_series(LineSeries::new(pts.clone(), style)).drawn()?;
                // a rejected run has no stationary part to mark
                if r.stationary {
                    let t = r.t_start;
                    chart
                        .draw_series(DashedLineSeries::new(vec![(t, y0), (t, y1)], 8, 6, c.mix(0.7).stroke_width(2)))
                        .drawn()?;
                }
            }
        }};
    }
    if log_y {
        body!(b.build_cartesian_2d(0.0..t_end.max(1.0), log_axis(y0, y1)).drawn()?)
    } else {
        body!(b.build_cartesian_2d(0.0..t_end.max(1.0), y0..y1).drawn()?)
    }
    Ok(())
}

/// The key's lines: each start's line sample, each observable's stationary mean per start
/// with the test of one state, then what the figure's marks mean, wrapped to the key's width.
fn key_lines(s: &DriftData, ds: f64, dl: f64) -> Vec<KeyLine> {
    let runs = &s.curves.runs;
    let width = FW as f64 / 2.0 - 60.0;
    let mut out: Vec<KeyLine> = Vec::new();
    // a wrapped entry: its first line at the margin, the rest indented, a gap before a paragraph
    let entry = |out: &mut Vec<KeyLine>, text: &str, gap: bool| {
        for (k, l) in wrap_hanging(text, KEY_FONT, width, width - INDENT as f64).into_iter().enumerate() {
            out.push(KeyLine { colour: None, indent: k > 0, gap: gap && k == 0, text: l });
        }
    };
    let mut starts: Vec<String> = runs.iter().filter_map(|r| r.start.clone()).collect();
    starts.dedup();
    for st in &starts {
        out.push(KeyLine { colour: Some(colour_of(st)), indent: false, gap: false, text: format!("{st} start") });
    }
    // each observable's stationary mean per start, and whether the starts differ by the test
    // the verdicts use for one state (a claim's pooling asks more: equivalence within its margin)
    for c in &s.curves.convergence {
        // each start's mean over its runs shown stationary in the observable (n of them)
        let per: Vec<String> = c
            .per_start
            .iter()
            .map(|p| match p.estimate.mean {
                Some(m) => format!("{} {} (n\u{a0}{})", p.start, tick(m), p.estimate.n),
                None => format!("{} - (n\u{a0}0)", p.start),
            })
            .collect();
        // "consistent": not shown to differ, which is not "the same" (a wide interval holds 0)
        let agree = match c.starts_agree {
            Some(true) => ": consistent",
            Some(false) => ": differ",
            None => "",
        };
        let txt = format!("{}: {}{agree}", display_name(&c.observable, ds, dl), per.join(", "));
        entry(&mut out, &txt, false);
    }
    let block = runs.first().and_then(|r| Some(r.blocks.t_hi.first()? - r.blocks.t_lo.first()?)).unwrap_or(f64::NAN);
    for para in [
        "Each start's mean over its runs shown stationary in the observable and in speed and area (as a claim \
         reads them). consistent / differ: whether the Welch 95 % interval of the starts' difference holds 0 \
         (the verdicts' test of one state, on speed and area); a claim pools its starts only where they are \
         equivalent within its margin."
            .to_string(),
        format!(
            "Dashed: where a stationary run's stationary part begins; faint: drift test failed; blocks of {} τ.",
            tick(block)
        ),
    ] {
        entry(&mut out, &para, true);
    }
    out
}

/// A line of the drift figure's key.
struct KeyLine {
    /// A start's line sample before the text.
    colour: Option<RGBColor>,
    /// A continuation of the entry above.
    indent: bool,
    /// A paragraph's first line (a half line's gap above).
    gap: bool,
    text: String,
}

/// Height of the key (px).
fn key_height(lines: &[KeyLine]) -> u32 {
    20 + lines.iter().map(|l| KEY_LINE + if l.gap { KEY_LINE / 2 } else { 0 }).sum::<u32>()
}

/// Draw the figure; `(ds, dl)`: the block r(d) windows (D), `lines`: its key.
fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    s: &DriftData,
    (ds, dl): (f64, f64),
    lines: &[KeyLine],
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).drawn()?;
    let runs = &s.curves.runs;
    let title = format!("Drift of the observables after the start: {}; {} runs", s.description, runs.len());
    let (top, body) = root.split_vertically(TITLE_H);
    // two lines where the description is long (it names the scenario in full)
    let (w, _) = top.dim_in_pixel();
    for (k, line) in wrap_px(&title, FONT, w as f64 - 40.0).into_iter().take(2).enumerate() {
        top.draw(&Text::new(line, (20, 8 + 42 * k as i32), (FAMILY, FONT).into_font())).drawn()?;
    }
    let (rows, last) = body.split_vertically(3 * ROW);
    let mut cells = rows.split_evenly((3, 2));
    let (left, key) = last.split_horizontally(FW / 2);
    let last_panel = left.shrink((0, 0), (FW / 2, ROW));
    cells.push(last_panel);
    let specs: [(Observable, String, bool); 7] = [
        (|b| each(&b.speed), "mean speed".into(), false),
        (|b| each(&b.area_ratio), AREA.into(), false),
        (|b| each(&b.density_q1), format!("{S_RHO}, density"), true),
        (|b| each(&b.pressure_q1), format!("{S_P}, pressure"), true),
        (|b| b.segregation_length.clone(), "segregation length (D)".into(), false),
        (|b| b.r_small.clone(), format!("r({ds} D)"), false),
        (|b| b.r_large.clone(), format!("r({dl} D)"), false),
    ];
    for (cell, (of, label, log)) in cells.iter().zip(specs.iter()) {
        panel(cell, runs, *of, label, *log)?;
    }
    let mut y = 10;
    for l in lines {
        if l.gap {
            y += KEY_LINE as i32 / 2;
        }
        let x = match l.colour {
            Some(c) => {
                key.draw(&PathElement::new(vec![(30, y + 15), (90, y + 15)], c.stroke_width(4))).drawn()?;
                105
            }
            None if l.indent => 30 + INDENT,
            None => 30,
        };
        key.draw(&Text::new(l.text.as_str(), (x, y), (FAMILY, KEY_FONT).into_font())).drawn()?;
        y += KEY_LINE as i32;
    }
    Ok(())
}

/// The mean cell area over the target area a₀ = πR².
const AREA: &str = "mean A / a₀";
/// The lowest-q shell of the density and pressure structure factors.
const S_RHO: &str = "Sᵨ(qₘᵢₙ)";
const S_P: &str = "Sₚ(qₘᵢₙ)";

/// An observable's name as the figure prints it.
fn display_name(name: &str, ds: f64, dl: f64) -> String {
    match name {
        "mean_speed" => "mean speed".into(),
        "mean_area_ratio" => AREA.into(),
        "density_q1" => S_RHO.into(),
        "pressure_q1" => S_P.into(),
        // per-block values averaged: not the panels' estimator (one value from the stationary
        // part's pooled curve), so not called by the panels' name alone
        "segregation_length_blocks" => "seg. length (mean over blocks)".into(),
        "r_small_blocks" => format!("r({} D) (mean over blocks)", tick(ds)),
        "r_large_blocks" => format!("r({} D) (mean over blocks)", tick(dl)),
        other => other.replace('_', " "),
    }
}

/// Render the drift figure of a panel summary to `<out>/<stem>.png` and `.svg`.
pub fn drift_figure(s: &DriftData, out: &Path, stem: &str) -> Result<()> {
    // the last row holds a panel and the key, as tall as the key needs
    let windows = (
        s.curves.runs.first().and_then(|r| r.d_small).unwrap_or(f64::NAN),
        s.curves.runs.first().and_then(|r| r.d_large).unwrap_or(f64::NAN),
    );
    let lines = key_lines(s, windows.0, windows.1);
    let fh = TITLE_H + 3 * ROW + ROW.max(key_height(&lines));
    super::png_and_svg(out, stem, (FW, fh), |a| draw(a, s, windows, &lines), |a| draw(a, s, windows, &lines))
        .map(|_| ())
}
