//! Snapshots of every panel's numeric summary under the `ci` preset, rounded to 3
//! significant figures (the ci runs are short, t = 2 after a relaxation of 2, so a last-bit
//! difference between machines cannot grow to the third figure). Accepting a changed snapshot
//! is accepting a physics change: say why in the commit.

use crate::common::{round_json, temp_sets};
use episcale::cli::BuildArgs;
use episcale::cli::ConfigArgs;
use episcale::commands;
use serde_json::Value;
use std::path::PathBuf;

/// Every run's own curve (role, start, whether the stationarity test passed it, twelve values
/// spread over the curve). The ci runs are far too short to be stationary, so the pooled curves
/// and key numbers, which count stationary runs only, are null there; the runs' own curves are
/// what the ci preset computes and what a change of the analysis moves.
fn run_curves(by_start: &Value) -> Value {
    let runs = by_start["runs"].as_array().expect("curves.by_start.runs");
    Value::Array(
        runs.iter()
            .map(|r| {
                let y = r["y"].as_array().expect("a run's y");
                let step = y.len().div_ceil(12).max(1);
                serde_json::json!({"role": r["role"], "start": r["start"], "stationary": r["stationary"],
                    "y": y.iter().step_by(step).cloned().collect::<Vec<_>>()})
            })
            .collect(),
    )
}

#[test]
fn panel_summaries_ci() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = crate::common::ci_cfg(temp_sets(dir.path()));
    commands::build(&BuildArgs::of(&["all"], &cfg).jobs(2)).unwrap();
    for panel in [
        "fig1c",
        "fig2a",
        "fig2b",
        "fig2c",
        "fig2d",
        "fig2e",
        "fig3a",
        "fig3b",
        "fig4a",
        "fig4b",
        "fig4c",
        "fig4d",
        "fig5a",
        "fig5b",
        "fig5c",
        "fig5d",
        "drift_base",
        "drift_low_activity",
        "drift_low_packing",
    ] {
        let fig = dir.path().join("figures/ci");
        for ext in ["png", "svg", "json"] {
            let f = fig.join(format!("{panel}.{ext}"));
            let min = if ext == "json" { 100 } else { 1000 };
            assert!(std::fs::metadata(&f).map(|m| m.len() > min).unwrap_or(false), "{} missing or tiny", f.display());
        }
        let v: Value = serde_json::from_slice(&std::fs::read(fig.join(format!("{panel}.json"))).unwrap()).unwrap();
        let mut s = serde_json::Map::new();
        for k in ["panel", "kind", "preset", "key_numbers", "flags"] {
            s.insert(k.into(), v[k].clone());
        }
        // the panel's own verdicts (claim -> verdict)
        if let Some(a) = v["verdicts"].as_array() {
            let vs: serde_json::Map<String, Value> =
                a.iter().map(|r| (r["claim"].as_str().unwrap().to_string(), r["verdict"].clone())).collect();
            s.insert("verdicts".into(), Value::Object(vs));
        }
        // a few curve values, not whole arrays
        let c = &v["curves"];
        let head =
            |k: &str| Value::Array(c[k].as_array().map(|a| a.iter().take(12).cloned().collect()).unwrap_or_default());
        match v["kind"].as_str().unwrap() {
            "gr" | "exp_gr" => {
                s.insert("g_hl".into(), head("g_hl"));
                s.insert("g_all".into(), head("g_all"));
                if v["kind"] == "gr" {
                    s.insert("runs".into(), run_curves(&c["by_start"]));
                }
            }
            "wincorr" | "exp_wincorr" => {
                s.insert("d".into(), head("d"));
                s.insert("r".into(), head("r"));
                if v["kind"] == "wincorr" {
                    s.insert("runs".into(), run_curves(&c["by_start"]));
                }
            }
            "sq" => {
                let sizes: Vec<Value> = c["sizes"].as_array().unwrap().iter().map(|z| {
                    serde_json::json!({"box": z["box"], "low_q_wavelength": z["low_q_wavelength"], "low_q_bin": z["low_q_bin"],
                        "high_q_wavelength": z["high_q_wavelength"], "parseval_ok": z["parseval_rel_error"].as_f64().unwrap() < 1e-9,
                        "runs": run_curves(&z["by_start"])})
                }).collect();
                s.insert("sizes".into(), Value::Array(sizes));
            }
            "global_density_speed" => {
                s.insert("density".into(), c["density"].clone());
                s.insert("speed".into(), c["speed"].clone());
            }
            "coarse_maps" | "bism_pressure_map" => {
                s.insert("nx".into(), c["nx"].clone());
                s.insert("ny".into(), c["ny"].clone());
                s.insert("field_head".into(), head("field"));
            }
            "drift" => {
                // the typed drift summary reads what the panel wrote, losslessly
                let typed: episcale::summary::DriftCurves = serde_json::from_value(c.clone()).unwrap();
                assert_eq!(&serde_json::to_value(&typed).unwrap(), c, "{panel}: DriftCurves round trip");
                let runs: Vec<Value> = c["runs"].as_array().unwrap().iter().map(|r| {
                    serde_json::json!({"role": r["role"], "start": r["start"], "t_start": r["t_start"], "stationary": r["stationary"],
                        "speed": r["blocks"]["speed"], "segregation": r["blocks"]["segregation_length"]})
                }).collect();
                s.insert("runs".into(), Value::Array(runs));
            }
            _ => {
                s.insert("field".into(), c.clone());
            }
        }
        insta::assert_json_snapshot!(format!("panel_{panel}"), round_json(&Value::Object(s), 3));
    }
    journal_figures(&dir.path().join("figures/ci"));
    panels_print_the_verdicts_check_decides(&cfg, &dir.path().join("figures/ci"));
}

/// Every verdict a panel file carries (what its marks print) is the one `check` decides for
/// that claim, with the same reason, runs and estimate: the same data, estimator and
/// calibration. The panel decides from its replicate sets, `check` from the panel file as
/// serde_json parses it back (its default float parser can land one ulp off), so the
/// estimates agree to 1e-12, not bit for bit.
fn panels_print_the_verdicts_check_decides(cfg: &ConfigArgs, figures: &std::path::Path) {
    let close = |a: &Option<episcale::analysis::verdict::Estimate>,
                 b: &Option<episcale::analysis::verdict::Estimate>| {
        match (a, b) {
            (Some(a), Some(b)) => {
                let near = |x: Option<f64>, y: Option<f64>| match (x, y) {
                    (Some(x), Some(y)) => (x - y).abs() <= 1e-12 * x.abs().max(y.abs()).max(1.0),
                    (x, y) => x == y,
                };
                a.n == b.n && near(a.mean, b.mean) && near(a.half_width, b.half_width)
            }
            (a, b) => a.is_none() && b.is_none(),
        }
    };
    let loaded = episcale::config::load(&cfg.config, cfg.preset.as_deref(), &cfg.sets).unwrap();
    let mut rows = commands::verdict_rows(&loaded, 2, true).unwrap();
    let cal = commands::calibration_rows(&loaded, 2, true).unwrap();
    commands::apply_calibration(&mut rows, &cal);
    let mut compared = 0;
    for panel in loaded.config.panels.keys() {
        let f = figures.join(format!("{panel}.json"));
        let file = episcale::stages::panel_file::PanelFile::read(&f).unwrap();
        for v in file.verdicts.iter().flatten() {
            let (r, _) = rows.iter().find(|(r, _)| r.claim == v.claim).expect("check decides every claim");
            assert_eq!(
                (v.verdict, &v.reason, v.runs_used, v.runs, &v.runs_by_panel),
                (r.verdict, &r.reason, r.runs_used, r.runs, &r.runs_by_panel),
                "{panel}: claim `{}`",
                v.claim
            );
            assert!(
                close(&v.estimate, &r.estimate),
                "{panel}: claim `{}`: {:?} against {:?}",
                v.claim,
                v.estimate,
                r.estimate
            );
            compared += 1;
        }
    }
    assert!(compared >= 12, "{compared} verdicts compared");
}

/// Font sizes of an SVG (px) and its width (px).
fn svg_fonts(svg: &str) -> (Vec<f64>, f64) {
    let num = |s: &str, key: &str| -> Vec<f64> {
        s.match_indices(key)
            .filter_map(|(i, _)| {
                let rest = &s[i + key.len()..];
                rest[..rest.find('"')?].parse().ok()
            })
            .collect()
    };
    (num(svg, "font-size=\""), num(svg, "<svg width=\"")[0])
}

/// Width of `text` at font size `fs` (px) in the bundled DejaVu Sans, from its glyph advances
/// (a glyph it lacks counts 0.62 em).
fn text_width(text: &str, fs: f64) -> f64 {
    static FONT: std::sync::OnceLock<Vec<u8>> = std::sync::OnceLock::new();
    let data = FONT.get_or_init(|| {
        std::fs::read(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/fonts/DejaVuSans.ttf")).unwrap()
    });
    let face = ttf_parser::Face::parse(data, 0).expect("the bundled font parses");
    let em = face.units_per_em() as f64;
    text.chars()
        .map(|c| match face.glyph_index(c).and_then(|g| face.glyph_hor_advance(g)) {
            Some(a) => a as f64 / em,
            None => 0.62,
        })
        .sum::<f64>()
        * fs
}

/// The text boxes of an SVG as plotters writes it (x, y, font-size, text-anchor, dy, rotate):
/// (x0, y0, x1, y1, text). Widths from the bundled font's advances; 0.75 em tall (cap height
/// with a margin).
fn text_boxes(svg: &str) -> Vec<(f64, f64, f64, f64, String)> {
    let doc = roxmltree::Document::parse(svg).expect("the SVG parses as XML");
    let mut out = Vec::new();
    for n in doc.descendants().filter(|n| n.has_tag_name("text")) {
        let t: String = n.text().unwrap_or("").trim().to_string();
        if t.is_empty() {
            continue;
        }
        let f = |k: &str| n.attribute(k).and_then(|v| v.parse::<f64>().ok());
        let (x, y, fs) = (f("x").unwrap_or(0.0), f("y").unwrap_or(0.0), f("font-size").unwrap_or(10.0));
        let (w, h) = (text_width(&t, fs), 0.75 * fs);
        let along = match n.attribute("text-anchor") {
            Some("middle") => -w / 2.0,
            Some("end") => -w,
            _ => 0.0,
        };
        let (v0, v1) = match n.attribute("dy") {
            Some("0.76em") => (0.05 * fs, 0.05 * fs + h),
            Some("0.5ex") => (-h / 2.0 + 0.125 * fs, h / 2.0 + 0.125 * fs),
            Some("-0.5ex") => (-h - 0.25 * fs, -0.25 * fs),
            _ => (-h, 0.0),
        };
        let rot = n.attribute("transform").and_then(|t| t.strip_prefix("rotate(")).and_then(|t| t.split(',').next());
        out.push(match rot.map(str::trim) {
            Some("270") | Some("-90") => (x + v0, y - (along + w), x + v1, y - along, t),
            Some("90") => (x - v1, y + along, x - v0, y + along + w, t),
            _ => (x + along, y + v0, x + along + w, y + v1, t),
        });
    }
    out
}

/// Pairs of text boxes of an SVG that overlap by more than 3 px both ways (a corner graze of
/// two axes' first labels is not a collision a reader sees).
fn overlapping_texts(svg: &str) -> Vec<(String, String)> {
    let b = text_boxes(svg);
    let mut out = Vec::new();
    for i in 0..b.len() {
        for j in i + 1..b.len() {
            let (p, q) = (&b[i], &b[j]);
            if p.2.min(q.2) - p.0.max(q.0) > 3.0 && p.3.min(q.3) - p.1.max(q.1) > 3.0 {
                out.push((p.4.clone(), q.4.clone()));
            }
        }
    }
    out
}

#[test]
fn the_overlap_check_sees_a_collision() {
    let svg = r#"<svg xmlns="http://www.w3.org/2000/svg" width="100" height="100">
        <text x="10" y="50" font-size="20">0.5759</text><text x="30" y="52" font-size="20">mean A</text>
        <text x="10" y="90" font-size="20">apart</text></svg>"#;
    assert_eq!(overlapping_texts(svg), vec![("0.5759".to_string(), "mean A".to_string())]);
}

/// What an SVG draws that a text may not cover, in document order: text boxes (as
/// [`text_boxes`]), plotted marks (circles), line segments (polylines, lines) and covers (rects
/// filled at >= 80 % opacity, a legend's background: what was drawn before one is hidden under
/// the texts on it).
enum Drawn {
    Text([f64; 4], String),
    Mark([f64; 4]),
    Segment([f64; 2], [f64; 2]),
    Cover([f64; 4]),
}

fn drawn(svg: &str) -> Vec<Drawn> {
    let doc = roxmltree::Document::parse(svg).expect("the SVG parses as XML");
    let mut texts = text_boxes(svg).into_iter();
    let mut out = Vec::new();
    for n in doc.descendants() {
        let f = |k: &str| n.attribute(k).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
        match n.tag_name().name() {
            "text" if !n.text().unwrap_or("").trim().is_empty() => {
                let (x0, y0, x1, y1, t) = texts.next().expect("text_boxes sees every text");
                out.push(Drawn::Text([x0, y0, x1, y1], t));
            }
            "circle" => {
                let (x, y, r) = (f("cx"), f("cy"), f("r"));
                out.push(Drawn::Mark([x - r, y - r, x + r, y + r]));
            }
            "line" => out.push(Drawn::Segment([f("x1"), f("y1")], [f("x2"), f("y2")])),
            "polyline" => {
                let pts: Vec<[f64; 2]> = n
                    .attribute("points")
                    .unwrap_or("")
                    .split_whitespace()
                    .filter_map(|p| p.split_once(',').and_then(|(a, b)| Some([a.parse().ok()?, b.parse().ok()?])))
                    .collect();
                out.extend(pts.windows(2).map(|w| Drawn::Segment(w[0], w[1])));
            }
            "rect" => {
                let opacity = n.attribute("opacity").and_then(|v| v.parse::<f64>().ok()).unwrap_or(1.0);
                if opacity >= 0.8 && !matches!(n.attribute("fill"), None | Some("none")) {
                    let (x, y) = (f("x"), f("y"));
                    out.push(Drawn::Cover([x, y, x + f("width"), y + f("height")]));
                }
            }
            _ => {}
        }
    }
    out
}

/// Whether segment a-b passes through the box shrunk by 1 px (Liang-Barsky).
fn crosses(b: &[f64; 4], a: [f64; 2], c: [f64; 2]) -> bool {
    let (x0, y0, x1, y1) = (b[0] + 1.0, b[1] + 1.0, b[2] - 1.0, b[3] - 1.0);
    if x0 >= x1 || y0 >= y1 {
        return false;
    }
    let (dx, dy) = (c[0] - a[0], c[1] - a[1]);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [(-dx, a[0] - x0), (dx, x1 - a[0]), (-dy, a[1] - y0), (dy, y1 - a[1])] {
        if p == 0.0 {
            if q < 0.0 {
                return false;
            }
        } else {
            let t = q / p;
            if p < 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
            if t0 > t1 {
                return false;
            }
        }
    }
    true
}

/// Texts of an SVG that lie on a plotted mark or line (by more than 2 px, or crossed by a
/// segment), or on another text, with what they lie on. A text on a legend's background
/// covers nothing drawn before that background.
fn text_on_data(svg: &str) -> Vec<(String, String)> {
    let items = drawn(svg);
    let mut out = Vec::new();
    for (i, it) in items.iter().enumerate() {
        let Drawn::Text(b, t) = it else { continue };
        let (cx, cy) = ((b[0] + b[2]) / 2.0, (b[1] + b[3]) / 2.0);
        let hidden_until = items[..i]
            .iter()
            .rposition(|c| matches!(c, Drawn::Cover(r) if (r[0]..=r[2]).contains(&cx) && (r[1]..=r[3]).contains(&cy)))
            .unwrap_or(0);
        for (j, other) in items.iter().enumerate() {
            if j == i || j < hidden_until {
                continue;
            }
            let overlap =
                |r: &[f64; 4], by: f64| b[2].min(r[2]) - b[0].max(r[0]) > by && b[3].min(r[3]) - b[1].max(r[1]) > by;
            match other {
                Drawn::Text(r, u) if j > i && overlap(r, 3.0) => out.push((t.clone(), u.clone())),
                Drawn::Mark(r) if overlap(r, 2.0) => out.push((t.clone(), "a plotted mark".into())),
                Drawn::Segment(a, c) if crosses(b, *a, *c) => out.push((t.clone(), "a line".into())),
                _ => {}
            }
        }
    }
    out
}

#[test]
fn the_text_on_data_check_sees_a_label_on_a_curve_and_not_one_on_a_legend() {
    let svg = r##"<svg xmlns="http://www.w3.org/2000/svg" width="200" height="100">
        <polyline points="0,50 200,50"/><text x="10" y="55" font-size="20">on the curve</text>
        <circle cx="150" cy="90" r="4"/><text x="140" y="95" font-size="10">dot</text>
        <polyline points="0,20 200,20"/><rect x="0" y="5" width="200" height="25" opacity="0.85" fill="#FFFFFF"/>
        <text x="10" y="25" font-size="12">legend</text></svg>"##;
    let hits = text_on_data(svg);
    assert!(hits.contains(&("on the curve".into(), "a line".into())), "{hits:?}");
    assert!(hits.contains(&("dot".into(), "a plotted mark".into())), "{hits:?}");
    assert!(!hits.iter().any(|h| h.0 == "legend"), "{hits:?}");
}

/// Every committed figure of the presets (panels, composites, drift, relaxation and arrest
/// figures of `figures/` and `figures/verdict/`) puts no text on its data or on another text.
#[test]
fn committed_figures_put_no_text_on_data() {
    // another tree's figures (an older commit's, to count what it had): EPISCALE_FIGURES
    let root = std::env::var_os("EPISCALE_FIGURES")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("figures"));
    let mut bad = Vec::new();
    let mut checked = 0;
    let mut collisions = 0;
    for dir in [root.clone(), root.join("verdict")] {
        for e in std::fs::read_dir(&dir).unwrap() {
            let p = e.unwrap().path();
            let name = p.file_name().unwrap().to_string_lossy().to_string();
            let kind = ["fig", "drift_", "relaxation", "arrest", "study-"].iter().any(|k| name.starts_with(k));
            if !(kind && name.ends_with(".svg")) {
                continue;
            }
            checked += 1;
            let hits = text_on_data(&std::fs::read_to_string(&p).unwrap());
            collisions += hits.len();
            if !hits.is_empty() {
                bad.push(format!("{}: {} ({:?} ...)", p.display(), hits.len(), &hits[..hits.len().min(3)]));
            }
        }
    }
    // the two presets commit 52 such SVGs (24 and 28): under 40 means a folder was not scanned
    assert!(checked > 40, "only {checked} committed SVGs found");
    assert!(bad.is_empty(), "{collisions} texts on data in {} of {checked} SVGs:\n{}", bad.len(), bad.join("\n"));
}

/// The composites of figures 1-5 (all built by `all`): text >= 7 pt at their final width
/// (8.6 cm for one panel, 17.8 cm for more), read from the SVG; every checked panel draws the
/// paper's value ("paper X D"), in its own SVG and in its composite's.
fn journal_figures(dir: &std::path::Path) {
    for (f, panels) in [("fig1", 1), ("fig2", 5), ("fig3", 2), ("fig4", 4), ("fig5", 4)] {
        let svg = std::fs::read_to_string(dir.join(format!("{f}.svg"))).unwrap();
        let (sizes, width) = svg_fonts(&svg);
        let cm = episcale::figures::composite::width_cm(panels);
        let pt_per_px = cm / 2.54 * 72.0 / width;
        let smallest = sizes.iter().copied().fold(f64::INFINITY, f64::min) * pt_per_px;
        assert!(sizes.len() > 10 && smallest >= 7.0, "{f}: smallest text {smallest:.2} pt of {} texts", sizes.len());
        assert!(std::fs::metadata(dir.join(format!("{f}.png"))).unwrap().len() > 10_000);
        // the PNG carries its print resolution: its width in pixels over the column width
        let dec =
            png::Decoder::new(std::io::BufReader::new(std::fs::File::open(dir.join(format!("{f}.png"))).unwrap()));
        let reader = dec.read_info().unwrap();
        let info = reader.info();
        let dims = info.pixel_dims.expect("a pHYs chunk");
        let dpi = dims.xppu as f64 * 0.0254;
        let want = info.width as f64 / (cm / 2.54);
        assert!((dpi - want).abs() < 1.0 && dims.unit == png::Unit::Meter, "{f}: {dpi:.1} dpi, expected {want:.1}");
        // the SVG names the bundled font; the PDF is a page of the printed width with that font
        // embedded (a FontFile2 stream: text stays text, in DejaVu Sans)
        assert!(svg.contains("font-family=\"DejaVu Sans"), "{f}.svg does not name the bundled font");
        let pdf = std::fs::read(dir.join(format!("{f}.pdf"))).unwrap();
        let text = String::from_utf8_lossy(&pdf);
        assert!(pdf.starts_with(b"%PDF-"), "{f}.pdf is not a PDF");
        let media = text.split("/MediaBox [").nth(1).expect("a MediaBox");
        let nums: Vec<f64> = media.split(']').next().unwrap().split_whitespace().map(|x| x.parse().unwrap()).collect();
        // within 1 pt (0.35 mm): the page comes from an f32 dpi and a px width
        let want_pt = cm / 2.54 * 72.0;
        assert!((nums[2] - nums[0] - want_pt).abs() < 1.0, "{f}.pdf: page {:?}, expected {want_pt:.1} pt wide", nums);
        assert!(text.contains("/FontFile2") && text.contains("DejaVuSans"), "{f}.pdf: the font is not embedded");
        // and its bold face where the SVG asks for bold (the letters, the title)
        if svg.contains("font-weight=\"bold\"") {
            assert!(text.contains("DejaVuSans-Bold"), "{f}.pdf: bold text without the bold face embedded");
        }
    }
    // the drift figures, two columns wide, print their text at 7 pt or more too
    let mut drift = 0;
    for e in std::fs::read_dir(dir).unwrap() {
        let path = e.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if name.starts_with("drift_") && name.ends_with(".svg") {
            let (sizes, width) = svg_fonts(&std::fs::read_to_string(&path).unwrap());
            let smallest = sizes.iter().copied().fold(f64::INFINITY, f64::min) * 17.8 / 2.54 * 72.0 / width;
            assert!(sizes.len() > 10 && smallest >= 7.0, "{name}: smallest text {smallest:.2} pt");
            drift += 1;
        }
    }
    assert!(drift > 0, "no drift figure in {}", dir.display());
    // a heat map is one raster at one pixel per node in the SVG and the PDF, its cell outlines
    // vector polylines (not dots, not a down-sampled grid of rectangles)
    let fig4a: Value = serde_json::from_slice(&std::fs::read(dir.join("fig4a.json")).unwrap()).unwrap();
    let side = fig4a["curves"]["box"].as_u64().expect("fig4a.json: curves.box");
    let svg = std::fs::read_to_string(dir.join("fig4a.svg")).unwrap();
    assert_eq!(svg.matches("<image ").count(), 1, "fig4a.svg: one raster of the field");
    // the outlines are polylines in their own colour (figures/heat.rs `OUTLINE`); the axes' are
    // black. A periodic tiling of N cells has about 3N / 2 sides between junctions, each one
    // polyline, so fewer than N means the outlines are missing
    let cells = fig4a["source"]["cells"].as_u64().expect("fig4a.json: source.cells");
    let coloured = svg
        .split("<polyline")
        .skip(1)
        .filter(|p| p.split("/>").next().is_some_and(|tag| tag.contains("stroke=\"#3C3C3C\"")))
        .count() as u64;
    assert!(coloured >= cells, "fig4a.svg: {coloured} outline polylines for {cells} cells");
    // (the colour bar is a stack of one-pixel rectangles, fewer than half the field's nodes)
    let rects = svg.matches("<rect").count() as u64;
    assert!(rects < side * side / 2, "fig4a.svg: {rects} rectangles, the field drawn as rectangles");
    let pdf = String::from_utf8_lossy(&std::fs::read(dir.join("fig4.pdf")).unwrap()).into_owned();
    assert!(
        pdf.contains("/Subtype /Image") && pdf.contains(&format!("/Width {side}")),
        "fig4.pdf: no {side}-pixel-wide raster of the field"
    );
    // fig. 5 draws the base case behind each condition where the base has a stationary run (a
    // mean to compare with); r(d) panels draw each start's mean, or say it has no stationary run
    let own = |panel: &str| std::fs::read_to_string(dir.join(format!("{panel}.svg"))).unwrap();
    assert!(own("fig4d").contains("r(d), lattice"), "fig4d.svg does not draw the lattice start");
    for (panel, base, curve) in [("fig5a", "fig4d", "r"), ("fig5b", "fig4b", "g_hl")] {
        let json: Value = serde_json::from_slice(&std::fs::read(dir.join(format!("{base}.json"))).unwrap()).unwrap();
        let used =
            json["curves"]["by_start"]["starts"].as_array().unwrap().iter().any(|s| s["used"].as_u64() > Some(0));
        assert!(!json["curves"][curve].is_null(), "{base}.json has no `{curve}`");
        let label = format!("base ({base}), lattice");
        assert_eq!(own(panel).contains(&label), used, "{panel}.svg: `{label}` drawn: expected {used}");
    }
    // no text of any figure of the build lies on its data or on another text
    let mut bad = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "svg") {
            for pair in text_on_data(&std::fs::read_to_string(&p).unwrap()) {
                bad.push(format!("{}: {pair:?}", p.file_name().unwrap().to_string_lossy()));
            }
        }
    }
    assert!(bad.is_empty(), "texts on data:\n{}", bad.join("\n"));
    for (panel, label, fig) in [
        ("fig4b", "paper 3.5 D", "fig4"),
        ("fig4c", "paper 7 D", "fig4"),
        ("fig4d", "paper 3.5 D", "fig4"),
        ("fig5a", "paper 32 D", "fig5"),
        ("fig2e", "paper 7 D", "fig2"),
        ("fig3b", "paper 7 D", "fig3"),
    ] {
        let own = std::fs::read_to_string(dir.join(format!("{panel}.svg"))).unwrap();
        assert!(own.contains(label), "{panel}.svg does not draw `{label}`");
        let comp = std::fs::read_to_string(dir.join(format!("{fig}.svg"))).unwrap();
        assert!(comp.contains(label), "{fig}.svg does not draw `{label}` of {panel}");
        // and its verdict: a mark (✓ ? ✗) before the claim, under the title
        let json: Value = serde_json::from_slice(&std::fs::read(dir.join(format!("{panel}.json"))).unwrap()).unwrap();
        let rows = json["verdicts"].as_array().unwrap_or_else(|| panic!("{panel}.json has no verdicts"));
        assert!(!rows.is_empty(), "{panel}: no verdict");
        for r in rows {
            let mark = match r["verdict"].as_str().unwrap() {
                "reproduced" => "✓ ",
                "contradicted" => "✗ ",
                _ => "? ",
            };
            let paper = r["paper"].as_str().unwrap().replace('<', "&lt;").replace('>', "&gt;");
            // the header's text rows in order, one string (a mark may wrap onto a second row; it
            // joins a number to its unit and ± with no-break spaces)
            let rows: Vec<String> = own
                .split("<text")
                .skip(1)
                .filter_map(|t| Some(t.split_once('>')?.1.split("</text>").next()?.trim().replace('\u{a0}', " ")))
                .collect();
            let header = rows.join(" ");
            // the paper's value, after this verdict's mark and no other mark
            let drawn = header.match_indices(&paper).any(|(at, _)| {
                let before = &header[..at];
                before
                    .rfind(mark)
                    .is_some_and(|m| ["✓ ", "✗ ", "? "].iter().all(|o| !before[m + mark.len()..].contains(o)))
            });
            assert!(drawn, "{panel}.svg does not print the verdict of `{}` ({mark}... {paper})", r["claim"]);
        }
    }
}

/// Figure 3 from the tractions through our BISM equals figure 3 from the shipped BISM stress
/// map (the `stress_iso` route a user with ready stress maps takes): same g(r), same pressure.
#[test]
fn fig3_from_own_bism_matches_the_shipped_stress_route() {
    let run = |extra: &[&str]| {
        let dir = tempfile::tempdir().unwrap();
        let mut sets = temp_sets(dir.path());
        sets.extend(extra.iter().map(|s| s.to_string()));
        let cfg = ConfigArgs { config: PathBuf::from("paper.toml"), preset: Some("ci".into()), sets, quiet: true };
        commands::build(&BuildArgs::of(&["fig3"], &cfg).jobs(1)).unwrap();
        let f = |p: &str| -> Value {
            serde_json::from_slice(&std::fs::read(dir.path().join("figures/ci").join(format!("{p}.json"))).unwrap())
                .unwrap()
        };
        (f("fig3a"), f("fig3b"))
    };
    let (a1, b1) = run(&[]);
    let (a2, b2) = run(&[r#"datasets.mdck_tfm.files={stress_iso="data/ladoux-mege-tfm-mdck/npy/stress_iso.npy"}"#]);
    assert_eq!(b1["key_numbers"], b2["key_numbers"]);
    let (fa, fb) = (a1["curves"]["field"].as_array().unwrap(), a2["curves"]["field"].as_array().unwrap());
    assert_eq!(fa.len(), 608);
    for (x, y) in fa.iter().zip(fb) {
        let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
        // 6 significant figures are stored; the two stresses agree to 1e-10 relative
        assert!((x - y).abs() <= 1e-5 * x.abs().max(1.0), "{x} vs {y}");
    }
    assert!(b1["flags"].to_string().contains("stress by BISM") && !b2["flags"].to_string().contains("stress by BISM"));
}

/// A user's own CellSegmentationTracker grid statistics drive the coarse maps (fig. 2A-D).
#[test]
fn coarse_maps_from_a_users_grid_statistics() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("mine_grid_statistics.csv");
    let mut text =
        String::from("Frame,T,Ngrid,x_center,y_center,cell_number,number_density,mean_velocity_X,mean_velocity_Y\n");
    for (k, (i, j)) in (0..3).rev().flat_map(|j| (0..4).map(move |i| (i, j))).enumerate() {
        let n = (i + 2 * j) % 3;
        let (dens, vx) = if n == 0 {
            (String::new(), String::new())
        } else {
            (format!("{}", n as f64 / 625.0), format!("{}", 0.001 * i as f64))
        };
        let vy = if n == 0 { String::new() } else { "0.0".into() };
        text.push_str(&format!("0,0,{k},{},{},{n},{dens},{vx},{vy}\n", 12.5 + 25.0 * i as f64, 12.5 + 25.0 * j as f64));
    }
    std::fs::write(&csv, text).unwrap();
    let mut sets = temp_sets(dir.path());
    sets.push(format!("datasets.epi2500.files={{grid_statistics=\"{}\"}}", csv.display()));
    let cfg = ConfigArgs { config: PathBuf::from("paper.toml"), preset: Some("ci".into()), sets, quiet: true };
    commands::build(&BuildArgs::of(&["fig2b", "fig2a"], &cfg).jobs(1)).unwrap();
    let v: Value = serde_json::from_slice(&std::fs::read(dir.path().join("figures/ci/fig2a.json")).unwrap()).unwrap();
    assert_eq!((v["curves"]["nx"].as_u64(), v["curves"]["ny"].as_u64()), (Some(4), Some(3)));
    assert!(v["flags"].to_string().contains("grid statistics (4 x 3 squares of 25.0 um)"), "{}", v["flags"]);
    // square (i=2, j=0): n = 2 cells
    assert_eq!(v["curves"]["field"][2].as_f64(), Some(2.0));
    let s: Value = serde_json::from_slice(&std::fs::read(dir.path().join("figures/ci/fig2b.json")).unwrap()).unwrap();
    // speed map: |mean velocity| in um/h at (i=1, j=0): 0.001 um/s = 3.6 um/h
    assert_eq!(s["curves"]["field"][1].as_f64(), Some(3.6));
}

/// Figure 3 from raw bead images: PIV -> FTTC -> BISM as three DAG stages (two of the shipped
/// MDCK pairs), and the errors a user sees when the substrate is not described.
#[test]
fn fig3_from_raw_bead_images() {
    let dir = tempfile::tempdir().unwrap();
    let f = "data/ladoux-mege-tfm-mdck/forPIV";
    let mut sets = temp_sets(dir.path());
    sets.push(format!(
        "datasets.mdck_tfm.files={{bead_a=\"{f}/{{14k-14:04}}.tif\", bead_b=\"{f}/{{14k-13:04}}.tif\"}}"
    ));
    sets.push(
        "datasets.mdck_tfm.units={cell_diameter_um=24.0, frames=2, um_per_px=0.64, young_pa=15000.0, poisson=0.5}"
            .into(),
    );
    let cfg =
        ConfigArgs { config: PathBuf::from("paper.toml"), preset: Some("ci".into()), sets: sets.clone(), quiet: true };
    commands::build(&BuildArgs::of(&["fig3b"], &cfg).jobs(1)).unwrap();
    let v: Value = serde_json::from_slice(&std::fs::read(dir.path().join("figures/ci/fig3b.json")).unwrap()).unwrap();
    assert!(v["flags"].to_string().contains("stress by BISM"), "{}", v["flags"]);
    let seg = v["key_numbers"]["segregation_length"]["value"].as_f64();
    eprintln!("fig3b from two raw bead pairs: segregation length {seg:?} D");
    // The shipped-traction route over all 15 frames gives 4.69 D. Two frames and our own PIV
    // (not PIVlab's) change it, so the test asks for a crossing inside the stress window
    // (about 8 x 14 D; g(r) reaches 6 D), past the exclusion radius, not for that value
    // (measured 3.57 D).
    assert!(seg.is_some_and(|s| s > 0.5 && s < 6.0), "{seg:?}");
    // E <= 0 is refused with the key named
    let mut bad = sets.clone();
    bad.push("datasets.mdck_tfm.units.young_pa=-1.0".into());
    let cfg = ConfigArgs { config: PathBuf::from("paper.toml"), preset: Some("ci".into()), sets: bad, quiet: true };
    let e = format!("{:#}", commands::build(&BuildArgs::of(&["fig3b"], &cfg).jobs(1)).unwrap_err());
    assert!(e.contains("units.young_pa") && e.contains("found -1"), "{e}");
}

/// Every committed panel file (every `<panel>.json` under figures/, any preset or control)
/// reads as the typed `PanelFile` and writes back to the same JSON: the type holds everything
/// the files hold, and the kind it reads is the kind the file names; a file written by an
/// estimator that no longer exists fails here. Likewise every study summary, verdicts.json and
/// comparison.json (compared as JSON values: both sides through the same number parser).
#[test]
fn committed_panel_files_round_trip_through_their_types() {
    use episcale::stages::panel_file::PanelFile;
    // every JSON file under figures/, at any depth (controls and other presets included)
    fn walk(dir: &std::path::Path, out: &mut Vec<std::path::PathBuf>) {
        for e in std::fs::read_dir(dir).into_iter().flatten().flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(&p, out);
            } else if p.extension().is_some_and(|x| x == "json") {
                out.push(p);
            }
        }
    }
    let mut files = Vec::new();
    walk(std::path::Path::new("figures"), &mut files);
    let (mut panels, mut studies, mut verdicts, mut comparisons) = (0, 0, 0, 0);
    // every file that fails, so that one run names them all
    let mut bad: Vec<String> = Vec::new();
    fn same<T: serde::Serialize>(typed: &T, v: &Value, f: &std::path::Path) -> Result<(), String> {
        let back = serde_json::to_value(typed).map_err(|e| format!("{}: {e}", f.display()))?;
        if &back == v {
            Ok(())
        } else {
            Err(format!("{} does not round-trip", f.display()))
        }
    }
    for f in files {
        let v: Value = serde_json::from_slice(&std::fs::read(&f).unwrap()).unwrap();
        let name = f.file_name().unwrap().to_string_lossy().to_string();
        let res: Result<(), String> = if v.get("key_numbers").is_some() {
            panels += 1;
            PanelFile::read(&f).map_err(|e| format!("{e:#}")).and_then(|typed| {
                let kind: episcale::config::PanelKind =
                    serde_json::from_value(v["kind"].clone()).map_err(|e| format!("{}: kind: {e}", f.display()))?;
                if typed.kind() != kind {
                    return Err(format!("{}: reads as kind {:?}, names {kind:?}", f.display(), typed.kind()));
                }
                same(&typed, &v, &f)
            })
        } else if name.starts_with("study-") {
            studies += 1;
            serde_json::from_value::<episcale::summary::StudySummary>(v.clone())
                .map_err(|e| format!("{}: {e}", f.display()))
                .and_then(|t| same(&t, &v, &f))
        } else if name == "verdicts.json" {
            verdicts += 1;
            episcale::stages::verdicts_file::VerdictsFile::read(&f)
                .map_err(|e| format!("{e:#}"))
                .and_then(|t| same(&t, &v, &f))
        } else if name == "comparison.json" {
            comparisons += 1;
            episcale::stages::verdicts_file::ComparisonFile::read(&f)
                .map_err(|e| format!("{e:#}"))
                .and_then(|t| same(&t, &v, &f))
        } else {
            Ok(())
        };
        if let Err(e) = res {
            bad.push(e);
        }
    }
    assert!(bad.is_empty(), "{} committed files do not read as their types:\n{}", bad.len(), bad.join("\n"));
    // both shipped presets' panels (19 each) and verdicts, the verdict preset's six studies,
    // the numerical controls' comparisons
    assert!(
        panels >= 38 && studies >= 6 && verdicts >= 2 && comparisons >= 4,
        "{panels} panel files, {studies} study summaries, {verdicts} verdicts files, {comparisons} comparisons"
    );
}
