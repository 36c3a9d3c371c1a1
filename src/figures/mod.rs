//! Figures: one shared journal style (`style`: DejaVu Sans bundled, so no system fonts are
//! needed), a line-plot-with-error-bars renderer (`line`), the heat-map renderer (`heat`), the
//! figure files (`output`: PNG, SVG, deterministic PDF), and one recipe per panel kind (`kinds`)
//! that turns a panel summary into a plot.
//!
//! Sizes: 1000 x 760 px PNG, i.e. a 3.3 in journal column at 300 dpi (a line plot with a tall
//! header grows taller, to keep its data area); text 30-34 px (about 7-8 pt at that size).

pub mod drift;
mod heat;
pub mod sweep;

pub use heat::{heat_limits, heat_map, ColourScale, HeatMap};

mod kinds;
mod line;
mod output;
mod style;
pub use kinds::*;
pub use line::*;
pub(crate) use output::*;
pub use style::*;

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
