//! The heat-map renderer: an L x L field in a perceptual colour map, the cell outlines as
//! vector polylines, a scale bar and a colour bar. In an SVG (and the PDF made from it) the
//! field is one raster image at its native resolution, one pixel per node.

use super::{
    coolwarm, encode_png, nice_ticks, png_and_svg, tick, tick_in, viridis, FAMILY, FONT_AXIS, FONT_TICK, FONT_TITLE, H,
    W,
};
use anyhow::{anyhow, bail, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::cell::RefCell;
use std::path::Path;

/// A heat map of an L x L field with outlines and a colour bar.
#[derive(Clone)]
pub struct HeatMap {
    pub title: String,
    /// ny x nx, row-major.
    pub field: Vec<f64>,
    /// Owner cell of each node (outlines are drawn where it changes), periodic.
    pub owner: Option<Vec<f64>>,
    pub nx: usize,
    pub ny: usize,
    pub unit_label: String,
    pub axis_label: String,
    /// Physical size of one node in axis units.
    pub scale: f64,
    /// Colour range: None = 2nd-98th percentile of the field (a diverging scale: symmetric
    /// about its centre, wide enough for both percentiles).
    pub range: Option<(f64, f64)>,
    pub scale_kind: ColourScale,
}

/// How values map to colours: sequential (viridis: counts, speeds, densities) or diverging
/// about a stated centre (Moreland's cool-warm, symmetric limits: pressure about 0).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ColourScale {
    Sequential,
    Diverging { centre: f64 },
}

/// The median of the finite values (0 if none).
pub(crate) fn median(v: &[f64]) -> f64 {
    let mut f: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    f.sort_by(f64::total_cmp);
    if f.is_empty() {
        0.0
    } else {
        f[f.len() / 2]
    }
}

/// The colour limits of a heat map and the fractions of its finite values below and above
/// them (clipped, marked on the colour bar).
pub fn heat_limits(h: &HeatMap) -> (f64, f64, f64, f64) {
    let mut v: Vec<f64> = h.field.iter().copied().filter(|x| x.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    let (lo, hi) = match h.range {
        Some(r) => r,
        None if v.is_empty() => (0.0, 1.0),
        None => (v[v.len() / 50], v[v.len() - 1 - v.len() / 50]),
    };
    let (lo, hi) = match (h.range, h.scale_kind) {
        (None, ColourScale::Diverging { centre }) => {
            let half = (lo - centre).abs().max((hi - centre).abs()).max(1e-12);
            (centre - half, centre + half)
        }
        _ => (lo, hi.max(lo + 1e-12)),
    };
    let n = v.len().max(1) as f64;
    (lo, hi, v.iter().filter(|x| **x < lo).count() as f64 / n, v.iter().filter(|x| **x > hi).count() as f64 / n)
}

/// Draw a heat map into `root`. The PNG form paints one rectangle per node; the SVG form
/// (`svg`) places one raster of the field at one pixel per node ([`embed_rasters`] puts it in
/// where a placeholder rectangle stands). The cell outlines are vector polylines in both.
pub(crate) fn draw_heat<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, h: &HeatMap, svg: bool) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let er = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("{e:?}");
    root.fill(&WHITE).map_err(er)?;
    let (rw, _) = root.dim_in_pixel();
    // the colour bar and its labels take the right 250 px
    let (main, _) = root.split_horizontally(rw as i32 - 250);
    let (lo, hi, below, above) = heat_limits(h);
    let span = hi - lo;
    let colour = |t: f64| match h.scale_kind {
        ColourScale::Sequential => viridis(t),
        ColourScale::Diverging { .. } => coolwarm(t),
    };
    let (ex, ey) = (h.nx as f64 * h.scale, h.ny as f64 * h.scale);
    // keep the field's aspect ratio: pad the drawing area along the shorter side
    let (mw, mh) = main.dim_in_pixel();
    let (aw, ah) = (mw as f64 - 150.0, mh as f64 - 160.0);
    let main = if ey / ex < ah / aw {
        let pad = ((ah - aw * ey / ex) / 2.0) as u32;
        main.margin(pad, pad, 0, 0)
    } else {
        let pad = ((aw - ah * ex / ey) / 2.0) as u32;
        main.margin(0, 0, pad, pad)
    };
    let mut chart = ChartBuilder::on(&main)
        .margin(20)
        .x_label_area_size(100)
        .y_label_area_size(150)
        .caption(&h.title, (FAMILY, FONT_TITLE))
        .build_cartesian_2d(0.0..ex, 0.0..ey)
        .map_err(er)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(format!("x {}", h.axis_label))
        .y_desc(format!("y {}", h.axis_label))
        .label_style((FAMILY, FONT_TICK))
        .axis_desc_style((FAMILY, FONT_AXIS))
        .x_labels(5)
        .y_labels(5)
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&|v| tick(*v))
        .draw()
        .map_err(er)?;
    let (nx, ny) = (h.nx, h.ny);
    let pixel = |val: f64| if val.is_finite() { colour((val - lo) / span) } else { RGBColor(200, 200, 200) };
    if svg {
        // image rows run top to bottom, the map's y upwards
        let mut rgb = Vec::with_capacity(nx * ny * 3);
        for y in (0..ny).rev() {
            for x in 0..nx {
                let c = pixel(h.field[y * nx + x]);
                rgb.extend_from_slice(&[c.0, c.1, c.2]);
            }
        }
        let id = pending_raster(nx as u32, ny as u32, rgb)?;
        chart
            .draw_series(std::iter::once(Rectangle::new([(0.0, 0.0), (ex, ey)], placeholder(id).filled())))
            .map_err(er)?;
    } else {
        let mut rects = Vec::with_capacity(nx * ny);
        for y in 0..ny {
            for x in 0..nx {
                let (x0, y0) = (x as f64 * h.scale, y as f64 * h.scale);
                rects.push(Rectangle::new(
                    [(x0, y0), (x0 + h.scale, y0 + h.scale)],
                    pixel(h.field[y * nx + x]).filled(),
                ));
            }
        }
        chart.draw_series(rects).map_err(er)?;
    }
    if let Some(o) = &h.owner {
        let lines = outlines(o, nx, ny);
        let style = OUTLINE.stroke_width(2);
        chart
            .draw_series(lines.into_iter().map(|l| {
                PathElement::new(l.into_iter().map(|(x, y)| (x * h.scale, y * h.scale)).collect::<Vec<_>>(), style)
            }))
            .map_err(er)?;
    }
    // scale bar, bottom left inside the map: a 1-2-5 length near a fifth of the width, its
    // label above it, both on a white card
    let len = nice_ticks(0.0, ex).get(1).copied().unwrap_or(ex / 5.0);
    let unit =
        if h.axis_label.contains("diameter") || h.axis_label.contains("D = 2R") { "D" } else { h.axis_label.as_str() };
    let label = format!("{} {unit}", tick(len));
    let (pw, ph) = chart.plotting_area().dim_in_pixel();
    let (per_x, per_y) = (ex / pw.max(1) as f64, ey / ph.max(1) as f64);
    let (sx, sy, bh) = (0.04 * ex, 0.04 * ey, 8.0 * per_y);
    let (lw, lh) = (label.chars().count() as f64 * 0.62 * FONT_TICK as f64 * per_x, FONT_TICK as f64 * per_y);
    let pad = 8.0 * per_x;
    chart
        .draw_series(std::iter::once(Rectangle::new(
            [(sx - pad, sy - 8.0 * per_y), (sx + len.max(lw) + pad, sy + bh + lh + 14.0 * per_y)],
            WHITE.mix(0.85).filled(),
        )))
        .map_err(er)?;
    chart.draw_series(std::iter::once(Rectangle::new([(sx, sy), (sx + len, sy + bh)], BLACK.filled()))).map_err(er)?;
    chart
        .draw_series(std::iter::once(Text::new(
            label,
            (sx, sy + bh + 6.0 * per_y),
            (FAMILY, FONT_TICK).into_font().color(&BLACK).pos(plotters::style::text_anchor::Pos::new(
                plotters::style::text_anchor::HPos::Left,
                plotters::style::text_anchor::VPos::Bottom,
            )),
        )))
        .map_err(er)?;
    // colour bar: as tall as the map, slim, beside it; ticks at 1-2-5 steps
    let (xr, yr) = chart.plotting_area().get_pixel_range();
    let base = root.get_base_pixel();
    let (top, bot) = (yr.start - base.1, yr.end - base.1);
    let (bx, bw) = (xr.end - base.0 + 36, 30);
    let hpx = (bot - top).max(1);
    for k in 0..hpx {
        let t = 1.0 - (k as f64 + 0.5) / hpx as f64;
        root.draw(&Rectangle::new([(bx, top + k), (bx + bw, top + k + 1)], colour(t).filled())).map_err(er)?;
    }
    root.draw(&Rectangle::new([(bx, top), (bx + bw, bot)], BLACK.stroke_width(1))).map_err(er)?;
    let left_mid = plotters::style::text_anchor::Pos::new(
        plotters::style::text_anchor::HPos::Left,
        plotters::style::text_anchor::VPos::Center,
    );
    let font = (FAMILY, FONT_TICK).into_font();
    let ticks = nice_ticks(lo, hi);
    let widest = ticks.iter().map(|v| tick_in(*v, span).chars().count()).max().unwrap_or(1);
    for v in ticks {
        let y = bot - ((v - lo) / span * hpx as f64).round() as i32;
        root.draw(&PathElement::new(vec![(bx + bw, y), (bx + bw + 8, y)], BLACK.stroke_width(1))).map_err(er)?;
        root.draw(&Text::new(tick_in(v, span), (bx + bw + 12, y), font.clone().color(&BLACK).pos(left_mid)))
            .map_err(er)?;
    }
    // clipped values: a triangle beyond the bar's end, in the end's colour
    for (frac, y, dir, t) in [(above, top, -1, 1.0), (below, bot, 1, 0.0)] {
        if frac > 0.0 {
            let tip = (bx + bw / 2, y + dir * 26);
            root.draw(&Polygon::new(vec![(bx, y + dir * 2), (bx + bw, y + dir * 2), tip], colour(t).filled()))
                .map_err(er)?;
        }
    }
    root.draw(&Text::new(
        h.unit_label.clone(),
        (((bx + bw + 20) as f64 + widest as f64 * 0.62 * FONT_TICK as f64) as i32 + 8, (top + bot) / 2),
        font.clone().color(&BLACK).transform(FontTransform::Rotate270).pos(plotters::style::text_anchor::Pos::new(
            plotters::style::text_anchor::HPos::Center,
            plotters::style::text_anchor::VPos::Top,
        )),
    ))
    .map_err(er)?;
    Ok(())
}

pub fn heat_map(h: &HeatMap, out: &Path, stem: &str) -> Result<()> {
    png_and_svg(out, stem, (W + 260, H), |a| draw_heat(a, h, false), |a| draw_heat(a, h, true)).map(|_| ())
}

/// The cell outlines' colour (`#3C3C3C` in an SVG): opaque, since a translucent stroke becomes
/// one transparency group per line in a PDF.
const OUTLINE: RGBColor = RGBColor(60, 60, 60);

/// A field raster drawn by the SVG pass, waiting for [`embed_rasters`].
struct Raster {
    id: u8,
    width: u32,
    height: u32,
    rgb: Vec<u8>,
}

thread_local! {
    /// The rasters of the SVG being drawn on this thread (a figure is drawn on one thread).
    static PENDING: RefCell<Vec<Raster>> = const { RefCell::new(Vec::new()) };
}

/// The fill of raster `id`'s placeholder rectangle (no colour map reaches it).
fn placeholder(id: u8) -> RGBColor {
    RGBColor(254, 1, id)
}

fn pending_raster(width: u32, height: u32, rgb: Vec<u8>) -> Result<u8> {
    PENDING.with(|p| {
        let mut p = p.borrow_mut();
        let id = u8::try_from(p.len()).map_err(|_| anyhow!("more than 255 heat maps in one figure"))?;
        p.push(Raster { id, width, height, rgb });
        Ok(id)
    })
}

/// Forget the rasters of a drawing that failed or was not an SVG (called before each SVG).
pub(crate) fn clear_rasters() {
    PENDING.with(|p| p.borrow_mut().clear());
}

/// Replace each raster's placeholder rectangle in `svg` by the raster itself: an `<image>` of
/// its PNG (base64), stretched over the rectangle with no smoothing between nodes.
pub(crate) fn embed_rasters(svg: &mut String) -> Result<()> {
    use base64::Engine as _;
    let rasters = PENDING.with(|p| std::mem::take(&mut *p.borrow_mut()));
    for r in rasters {
        let c = placeholder(r.id);
        let fill = format!("fill=\"#{:02X}{:02X}{:02X}\"", c.0, c.1, c.2);
        let (Some(at), 1) = (svg.find(&fill), svg.matches(&fill).count()) else {
            bail!("the SVG has no single placeholder for heat map {}", r.id)
        };
        let start = svg[..at].rfind("<rect").ok_or_else(|| anyhow!("heat map {}: placeholder is not a rect", r.id))?;
        let end = at + svg[at..].find("/>").ok_or_else(|| anyhow!("heat map {}: unterminated placeholder", r.id))? + 2;
        let tag = &svg[start..end];
        let attr = |k: &str| -> Result<String> {
            let key = format!(" {k}=\"");
            let i = tag.find(&key).ok_or_else(|| anyhow!("heat map {}: placeholder without {k}", r.id))? + key.len();
            let len = tag[i..].find('"').ok_or_else(|| anyhow!("heat map {}: unterminated {k}", r.id))?;
            Ok(tag[i..i + len].to_string())
        };
        let (x, y, w, h) = (attr("x")?, attr("y")?, attr("width")?, attr("height")?);
        let mut png = Vec::new();
        encode_png(&mut png, (r.width, r.height), &r.rgb, None)?;
        let data = base64::engine::general_purpose::STANDARD.encode(&png);
        let image = format!(
            "<image x=\"{x}\" y=\"{y}\" width=\"{w}\" height=\"{h}\" preserveAspectRatio=\"none\" \
             image-rendering=\"pixelated\" href=\"data:image/png;base64,{data}\"/>"
        );
        svg.replace_range(start..end, &image);
    }
    Ok(())
}

/// The boundaries between cells of a periodic owner map (ny x nx, row-major) as polylines in
/// node units (node (x, y) spans [x, x + 1] x [y, y + 1]): the unit edges where the owner
/// changes, chained between junctions and simplified (Douglas-Peucker, tolerance 0.75 node) so
/// that a staircase becomes the line it follows. An edge across the periodic border lies on the
/// far side (x = nx or y = ny).
pub(crate) fn outlines(owner: &[f64], nx: usize, ny: usize) -> Vec<Vec<(f64, f64)>> {
    use std::collections::BTreeMap;
    // corners (i, j), 0 <= i <= nx, 0 <= j <= ny; edges as pairs of corners
    let mut adj: BTreeMap<(usize, usize), Vec<(usize, usize)>> = BTreeMap::new();
    let mut add = |a: (usize, usize), b: (usize, usize)| {
        adj.entry(a).or_default().push(b);
        adj.entry(b).or_default().push(a);
    };
    for y in 0..ny {
        for x in 0..nx {
            let o = owner[y * nx + x];
            if o != owner[y * nx + (x + 1) % nx] {
                add((x + 1, y), (x + 1, y + 1));
            }
            if o != owner[((y + 1) % ny) * nx + x] {
                add((x, y + 1), (x + 1, y + 1));
            }
        }
    }
    let mut used: std::collections::BTreeSet<((usize, usize), (usize, usize))> = Default::default();
    let key = |a: (usize, usize), b: (usize, usize)| if a < b { (a, b) } else { (b, a) };
    let mut lines = Vec::new();
    let walk = |from: (usize, usize), next: (usize, usize), used: &mut std::collections::BTreeSet<_>| {
        let mut line = vec![from, next];
        used.insert(key(from, next));
        let mut cur = next;
        while adj[&cur].len() == 2 {
            let Some(&n) = adj[&cur].iter().find(|&&n| !used.contains(&key(cur, n))) else { break };
            used.insert(key(cur, n));
            line.push(n);
            cur = n;
        }
        line
    };
    // open chains from the junctions and ends first, then the closed loops
    let corners: Vec<(usize, usize)> = adj.keys().copied().collect();
    for pass in [false, true] {
        for &c in &corners {
            if !pass && adj[&c].len() == 2 {
                continue;
            }
            for n in adj[&c].clone() {
                if !used.contains(&key(c, n)) {
                    lines.push(walk(c, n, &mut used));
                }
            }
        }
    }
    lines
        .into_iter()
        .map(|l| simplify(&l.into_iter().map(|(i, j)| (i as f64, j as f64)).collect::<Vec<_>>(), 0.75))
        .collect()
}

/// Douglas-Peucker: the fewest of `p`'s points that keep every point within `tol` of the line.
fn simplify(p: &[(f64, f64)], tol: f64) -> Vec<(f64, f64)> {
    if p.len() < 3 {
        return p.to_vec();
    }
    let (a, b) = (p[0], p[p.len() - 1]);
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let len = dx.hypot(dy);
    let dist = |q: (f64, f64)| {
        if len == 0.0 {
            (q.0 - a.0).hypot(q.1 - a.1)
        } else {
            ((q.0 - a.0) * dy - (q.1 - a.1) * dx).abs() / len
        }
    };
    let (k, d) = p[1..p.len() - 1].iter().enumerate().map(|(i, &q)| (i + 1, dist(q))).fold((0, -1.0), |m, x| {
        if x.1 > m.1 {
            x
        } else {
            m
        }
    });
    if d <= tol {
        vec![a, b]
    } else {
        let mut left = simplify(&p[..=k], tol);
        left.pop();
        left.extend(simplify(&p[k..], tol));
        left
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn outlines_enclose_a_square_cell() {
        // a 2 x 2 cell (owner 1) in a 6 x 6 box of owner 0: one closed loop around it
        let (nx, ny) = (6, 6);
        let mut o = vec![0.0; nx * ny];
        for (x, y) in [(2, 2), (3, 2), (2, 3), (3, 3)] {
            o[y * nx + x] = 1.0;
        }
        let lines = super::outlines(&o, nx, ny);
        assert_eq!(lines.len(), 1, "{lines:?}");
        let l = &lines[0];
        assert_eq!(l.first(), l.last(), "a loop closes");
        let mut corners: Vec<(f64, f64)> = l[..l.len() - 1].to_vec();
        corners.sort_by(|a, b| a.partial_cmp(b).unwrap());
        assert_eq!(corners, vec![(2.0, 2.0), (2.0, 4.0), (4.0, 2.0), (4.0, 4.0)]);
    }

    #[test]
    fn a_staircase_simplifies_to_its_diagonal() {
        let stairs: Vec<(f64, f64)> =
            (0..10).flat_map(|k| [(k as f64, k as f64), (k as f64 + 1.0, k as f64)]).chain([(10.0, 10.0)]).collect();
        assert_eq!(super::simplify(&stairs, 0.75), vec![(0.0, 0.0), (10.0, 10.0)]);
        // a tolerance below the steps' distance keeps them
        assert!(super::simplify(&stairs, 0.5).len() > 2);
    }
}
