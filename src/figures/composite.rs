//! A paper figure as one composite: its panels lettered as in the paper (a, b, ...), two per
//! row at double-column width (17.8 cm; one panel: single column, 8.6 cm), each panel drawn
//! 1000 px wide and 760 px high (a row with a panel whose header is tall: as high as that
//! panel needs to keep its data area), and the panel captions printed below. At 2000 px for 17.8 cm the
//! text of the panels is 7.3-7.7 pt at final size; at 1000 px for 8.6 cm, 7.1-7.5 pt.

use super::Drawn;
use super::FAMILY;
use super::{plot_of, png_and_svg, H, W};
use crate::summary::PanelData;
use anyhow::{Context, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// One lettered panel of a composite.
pub struct Lettered {
    pub letter: String,
    pub data: PanelData,
    pub caption: String,
}

pub struct Composite {
    /// `fig4`
    pub figure: String,
    pub preset: String,
    pub panels: Vec<Lettered>,
    /// The verdicts of the claims read across its panels, for its caption.
    pub across: Vec<crate::summary::VerdictMark>,
    /// The claims that read its panels together with panels of other figures, in words (their
    /// verdicts are in the report).
    pub elsewhere: Vec<String>,
}

const HEADER: u32 = 56;
const CAPTION_FONT: u32 = 36;
const LINE: u32 = 44;
const LETTER_FONT: u32 = 44;

/// Columns of a composite with `n` panels.
pub fn columns(n: usize) -> usize {
    if n <= 1 {
        1
    } else {
        2
    }
}

/// Final printed width (cm) of a composite with `n` panels.
pub fn width_cm(n: usize) -> f64 {
    if columns(n) == 1 {
        8.6
    } else {
        17.8
    }
}

fn caption_lines(c: &Composite, px_width: u32) -> Vec<String> {
    let mut text = String::new();
    for p in &c.panels {
        text.push_str(&format!("({}) {} ", p.letter, p.caption));
    }
    // the simulated length unit, and how far apart the cells sit in it (per packing)
    if let Some(unit) = c.panels.iter().find_map(|p| p.data.source.length_unit()) {
        let mut groups: Vec<(String, Vec<&str>)> = Vec::new();
        for p in &c.panels {
            if let Some(s) = p.data.source.cell_spacing() {
                let s = format!("{s:.2} D");
                match groups.iter_mut().find(|g| g.0 == s) {
                    Some(g) => g.1.push(&p.letter),
                    None => groups.push((s, vec![&p.letter])),
                }
            }
        }
        let spacing: Vec<String> = groups.iter().map(|(s, l)| format!("{s} apart in ({})", l.join(", "))).collect();
        let spacing =
            if spacing.is_empty() { String::new() } else { format!("; the cells sit {}", spacing.join(", ")) };
        text.push_str(&format!("Simulated lengths in {unit}{spacing}. "));
    }
    if !c.across.is_empty() {
        let marks: Vec<String> = c.across.iter().map(|m| super::line::verdict_entry(m).0).collect();
        text.push_str(&format!("Read across panels: {}. ", marks.join("; ")));
    }
    if !c.elsewhere.is_empty() {
        text.push_str(&format!("Read with other figures (verdicts in the report): {}. ", c.elsewhere.join("; ")));
    }
    if c.panels.iter().any(|p| !p.data.verdicts.is_empty()) || !c.across.is_empty() {
        text.push_str(super::VERDICT_KEY);
    }
    // measured in the font it is drawn in, between the caption's margins (24 px each side)
    super::style::wrap_px(text.trim_end(), CAPTION_FONT, px_width as f64 - 48.0)
}

/// The composite's panels laid out: the columns, each panel's plot (titled by its letter),
/// and each row's top (px) and height, the tallest panel's of the row, so that a panel with a
/// tall header keeps its data area. Made once per composite and drawn into each format.
struct Grid {
    cols: usize,
    plots: Vec<super::Plot>,
    tops: Vec<u32>,
    heights: Vec<u32>,
}

fn grid(c: &Composite) -> Grid {
    let cols = columns(c.panels.len());
    let plots: Vec<super::Plot> = c
        .panels
        .iter()
        .map(|p| {
            let mut plot = plot_of(&p.data);
            // composites name panels by letter: the title drops the internal id
            let t = plot.title().to_string();
            // and the preset, which the figure's header names
            let prefix = format!("{}: ", p.data.panel);
            let t = t.strip_prefix(&prefix).unwrap_or(&t);
            let t = t.strip_suffix(&format!(" ({})", c.preset)).unwrap_or(t);
            plot.set_title(t.to_string());
            plot
        })
        .collect();
    let heights: Vec<u32> = plots.chunks(cols).map(|row| row.iter().map(|p| p.height()).max().unwrap_or(H)).collect();
    let tops = heights.iter().scan(HEADER, |top, h| Some(std::mem::replace(top, *top + h))).collect();
    Grid { cols, plots, tops, heights }
}

/// The composite's width and height (px).
fn size(c: &Composite, g: &Grid) -> (u32, u32) {
    let w = g.cols as u32 * W;
    let lines = caption_lines(c, w).len() as u32;
    let body: u32 = g.heights.iter().sum();
    (w, HEADER + body + 20 + lines * LINE + 20)
}

fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, c: &Composite, g: &Grid, svg: bool) -> Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).drawn()?;
    let (w, _) = size(c, g);
    let title = format!("Figure {} (episcale, preset {})", c.figure.trim_start_matches("fig"), c.preset);
    root.draw(&Text::new(title, (20, 12), (FAMILY, 38).into_font().style(FontStyle::Bold))).drawn()?;
    for (k, (p, plot)) in c.panels.iter().zip(&g.plots).enumerate() {
        let (col, row) = (k % g.cols, k / g.cols);
        let (x0, y0) = (col as i32 * W as i32, g.tops[row] as i32);
        let area = root.clone().shrink((x0, y0), (W, g.heights[row]));
        plot.draw(&area, svg)?;
        area.draw(&Text::new(p.letter.clone(), (10, 4), (FAMILY, LETTER_FONT).into_font().style(FontStyle::Bold)))
            .drawn()?;
    }
    let top = (HEADER + g.heights.iter().sum::<u32>()) as i32 + 20;
    for (i, line) in caption_lines(c, w).iter().enumerate() {
        root.draw(&Text::new(line.clone(), (24, top + i as i32 * LINE as i32), (FAMILY, CAPTION_FONT))).drawn()?;
    }
    Ok(())
}

/// Render `<out>/<stem>.png`, `.svg` and `.pdf` (the PDF made from the SVG, at the printed
/// width).
pub fn render(c: &Composite, out: &Path, stem: &str) -> Result<()> {
    let g = grid(c);
    let (w, h) = size(c, &g);
    let svg = png_and_svg(out, stem, (w, h), |a| draw(a, c, &g, false), |a| draw(a, c, &g, true))?;
    let pdf = super::pdf_of_svg(&svg, w, width_cm(c.panels.len()))
        .with_context(|| format!("converting {stem}.svg to PDF"))?;
    let pdf_path = out.join(format!("{stem}.pdf"));
    std::fs::write(&pdf_path, pdf).with_context(|| format!("writing {}", pdf_path.display()))
}
