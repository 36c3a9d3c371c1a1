//! The typed errors of the experimental-data readers: TrackMate edges, spots and XML files,
//! CellSegmentationTracker grid statistics, PIVlab text exports, frame-file patterns and the
//! images PIV reads (TIFF, PNG, 2-D .npy). Each names the file, the line (or element, pixel)
//! where the reader stopped, what it expected and what it found. The CSV tables underneath
//! bring their own [`TableError`]; `.npy` bytes theirs ([`NpyError`]); `.mat` files and grid
//! specs theirs ([`crate::experiment::mat::MatError`]).

use crate::csvio::TableError;
use crate::npy::NpyError;

#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    #[error("error reading {file}: {source}")]
    Io { file: String, source: std::io::Error },
    #[error(transparent)]
    Table(#[from] TableError),
    #[error(transparent)]
    Npy(#[from] NpyError),

    // frame-file patterns (`forPIV/{2k-1:04}.tif`)
    #[error("unclosed `{{` in file pattern `{pattern}`")]
    PatternUnclosed { pattern: String },
    #[error("file pattern `{pattern}`: expected a width like `:04`, found `:{found}`")]
    PatternWidth { pattern: String, found: String },
    #[error("file pattern `{pattern}`: expected `{{k}}`, `{{2k-1}}` or `{{k:04}}`, found `{{{found}}}`")]
    PatternTerm { pattern: String, found: String },
    #[error("file pattern `{pattern}`: frame {frame} gives a negative index {index}")]
    PatternNegative { pattern: String, frame: usize, index: i64 },

    // tracked cells (CSV and XML)
    #[error("error in {file}: no complete link rows (EDGE_TIME, EDGE_X/Y_LOCATION, SPEED)")]
    NoLinks { file: String },
    #[error("error in {file} {place}: column `Frame`: expected a frame number, found {found}")]
    NoFrameNumber { file: String, place: String, found: String },
    #[error("error in {file}: no spot with a finite velocity and position")]
    NoSpots { file: String },
    #[error(
        "error in {file}: frame {frame} has {squares} squares, but its centres span {nx} x {ny} (expected a full grid)"
    )]
    IncompleteGrid { file: String, frame: i64, squares: usize, nx: usize, ny: usize },
    #[error("error in {file}: not well-formed XML: {detail}")]
    NotXml { file: String, detail: String },
    #[error("error in {file}, line {line}: <{element}> lacks the attribute `{attribute}`")]
    MissingAttribute { file: String, line: u32, element: String, attribute: String },
    #[error("error in {file}, line {line}: `{attribute}` = `{found}` (expected a number)")]
    AttributeNotANumber { file: String, line: u32, attribute: String, found: String },
    #[error("error in {file}: no <Spot> elements (is this a TrackMate XML file?)")]
    NoSpotElements { file: String },
    #[error("error in {file}, line {line}: an <Edge> links spot {from} to spot {to}, and one of them is not a <Spot>")]
    DanglingEdge { file: String, line: u32, from: i64, to: i64 },

    // PIVlab text exports
    #[error("error in {file} line {line}: expected a number, found `{found}`")]
    TextNotANumber { file: String, line: usize, found: String },
    #[error("error in {file} line {line}: expected 4 columns (x y u v), found {found}")]
    PivColumns { file: String, line: usize, found: usize },
    #[error("error in {file}: no data rows")]
    NoDataRows { file: String },
    #[error("error in {file}: {rows} rows do not form a grid of {cols} columns")]
    NotAGrid { file: String, rows: usize, cols: usize },

    // images
    #[error("error in {file}: expected an image as .tif, .png or .npy")]
    ImageExtension { file: String },
    #[error("error in {file}: expected a 2-D image array, found shape {shape:?}")]
    ImageShape { file: String, shape: Vec<usize> },
    #[error("error in {file}: pixel at row {row}, column {column} is {value} (expected finite grey levels)")]
    NonFinitePixel { file: String, row: usize, column: usize, value: f32 },
    #[error("error in {file}: {problem}")]
    Tiff { file: String, problem: TiffProblem },
    #[error("error in {file}: {problem}")]
    Png { file: String, problem: PngProblem },
}

/// Why TIFF bytes are not an image PIV reads (the file is named by [`ReadError::Tiff`]).
#[derive(Debug, thiserror::Error)]
pub enum TiffProblem {
    #[error("truncated TIFF: the file ends inside its header or image data ({bytes} bytes)")]
    EndsEarly { bytes: usize },
    #[error("not a readable TIFF: {0}")]
    Unreadable(String),
    #[error("TIFF of colour type {0}: PIV needs grey (or RGB, averaged to grey)")]
    ColourType(String),
    #[error("TIFF with a sample format PIV does not read")]
    SampleFormat,
    #[error("truncated TIFF: {width} x {height} x {channels} samples needed, the image holds {found}")]
    TooFewSamples { width: usize, height: usize, channels: usize, found: usize },
}

/// Why PNG bytes are not an image (the file is named by [`ReadError::Png`]).
#[derive(Debug, thiserror::Error)]
pub enum PngProblem {
    #[error("not a readable PNG ({0})")]
    NotPng(String),
    #[error("corrupt PNG data ({0})")]
    Corrupt(String),
}

/// `ReadError::Io` for `path`.
pub(crate) fn io(path: &std::path::Path) -> impl FnOnce(std::io::Error) -> ReadError + '_ {
    move |source| ReadError::Io { file: path.display().to_string(), source }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn readers_fail_with_typed_variants_that_name_the_place() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("p.txt");
        std::fs::write(&p, "1 2 3 4\n2 2 x 4\n").unwrap();
        match crate::experiment::read_pivlab_txt(&p).unwrap_err() {
            ReadError::TextNotANumber { line, found, .. } => assert_eq!((line, found.as_str()), (2, "x")),
            e => panic!("unexpected {e:?}"),
        }
        let x = dir.path().join("t.xml");
        std::fs::write(
            &x,
            "<TrackMate>\n<Spot ID=\"1\" FRAME=\"0\" POSITION_X=\"a\" POSITION_Y=\"1\"/>\n</TrackMate>\n",
        )
        .unwrap();
        match crate::experiment::read_trackmate_xml(&x, 1.0, 1.0).unwrap_err() {
            ReadError::AttributeNotANumber { line, attribute, found, .. } => {
                assert_eq!((line, attribute.as_str(), found.as_str()), (2, "POSITION_X", "a"))
            }
            e => panic!("unexpected {e:?}"),
        }
        assert!(matches!(
            crate::experiment::frame_path("a{k-3}.tif", 1).unwrap_err(),
            ReadError::PatternNegative { frame: 1, index: -2, .. }
        ));
        let t = dir.path().join("a.tif");
        std::fs::write(&t, b"II*\0").unwrap();
        assert!(matches!(
            crate::experiment::image::read(&t).unwrap_err(),
            ReadError::Tiff { problem: TiffProblem::EndsEarly { bytes: 4 }, .. }
        ));
        let n = dir.path().join("none.csv");
        assert!(matches!(crate::experiment::read_edges(&n).unwrap_err(), ReadError::Table(TableError::Read { .. })));
    }
}
