//! Figure files: PNG and SVG from one drawing, the PNG encoder, and deterministic PDFs of SVGs.

use super::heat;
use super::style::{register_fonts, Drawn, FONT, FONT_BOLD};
use anyhow::{anyhow, bail, Context, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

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
        a.present().drawn()?;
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
        a.present().drawn()?;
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
pub(crate) fn regular_face_first(pdf: &[u8]) -> bool {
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
pub(crate) fn canonical_pdf(mut pdf: Vec<u8>) -> Vec<u8> {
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
pub(crate) fn sort_reference_runs(text: &mut [u8]) {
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
