//! The experimental side (figures 1-3) on public data: readers for tracked cells and stress
//! maps, and the panel computations.
//!
//! Readers parse by header name and carry units explicitly:
//! - TrackMate edges CSV (as written by CellSegmentationTracker): one row per link, with
//!   `SPEED` (um/s), `EDGE_TIME` (s, link midpoint), `EDGE_X_LOCATION`, `EDGE_Y_LOCATION`
//!   (um, link midpoint). Each link is one cell between two frames: its midpoint position and
//!   its speed; links are grouped into frames by `EDGE_TIME`.
//! - CellSegmentationTracker spots CSV: `Frame`, `X`, `Y`, `Velocity_X`/`Velocity_Y` (or
//!   `VELOCITY_X`/`VELOCITY_Y`), in px and frames; `um_per_px` and `s_per_frame` convert.
//! - TrackMate XML: `<Spot>` positions and frames, speeds from the tracks' `<Edge>`s.
//! - PIVlab text exports ("x y u v", x fastest), for FTTC.
//! - stress maps as .npy (frames x rows x cols), Pa um, BISM convention (tension > 0).
//!
//! The paper's own MDCK movies are not public; every panel says which dataset it used.

pub mod bism;
pub mod error;
pub mod fttc;
pub mod image;
pub mod mat;
pub mod piv;

use crate::csvio::Table;
pub use error::ReadError;
use ndarray::Array2;
use std::collections::BTreeMap;
use std::path::Path;

/// The file of frame `k` (1-based) from a pattern: `{k}` is replaced by k, `{k:04}` by k
/// zero-padded to 4 digits, and `{ak+b}` / `{ak-b:04}` by a*k + b (e.g. bead pairs
/// `forPIV/{2k-2:04}.tif` and `forPIV/{2k-1:04}.tif`). Errors name the pattern.
pub fn frame_path(pattern: &str, k: usize) -> Result<String, ReadError> {
    let pat = || pattern.to_string();
    let mut out = String::new();
    let mut rest = pattern;
    while let Some(open) = rest.find('{') {
        out.push_str(&rest[..open]);
        let close = rest[open..].find('}').ok_or_else(|| ReadError::PatternUnclosed { pattern: pat() })? + open;
        let spec = &rest[open + 1..close];
        let (expr, width) = match spec.split_once(':') {
            Some((e, w)) => {
                let w: usize = w
                    .trim_start_matches('0')
                    .parse()
                    .map_err(|_| ReadError::PatternWidth { pattern: pat(), found: w.to_string() })?;
                (e, w)
            }
            None => (spec, 0),
        };
        let bad = || ReadError::PatternTerm { pattern: pat(), found: spec.to_string() };
        let kpos = expr.find('k').ok_or_else(bad)?;
        let a: i64 = if kpos == 0 { 1 } else { expr[..kpos].parse().map_err(|_| bad())? };
        let b: i64 = match &expr[kpos + 1..] {
            "" => 0,
            t => t.strip_prefix('+').unwrap_or(t).parse().map_err(|_| bad())?,
        };
        let v = a * k as i64 + b;
        if v < 0 {
            return Err(ReadError::PatternNegative { pattern: pat(), frame: k, index: v });
        }
        out.push_str(&format!("{v:0width$}"));
        rest = &rest[close + 1..];
    }
    out.push_str(rest);
    Ok(out)
}

/// Cells of one frame: positions (um) and speeds (um/h).
#[derive(Debug, Clone, Default)]
pub struct CellFrame {
    pub time_s: f64,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub speed: Vec<f64>,
}

/// Frames from a TrackMate edges CSV.
pub fn read_edges(path: &Path) -> Result<Vec<CellFrame>, ReadError> {
    let t = Table::read(path)?;
    let (time, x, y, speed) =
        (t.f64s("EDGE_TIME")?, t.f64s("EDGE_X_LOCATION")?, t.f64s("EDGE_Y_LOCATION")?, t.f64s("SPEED")?);
    let mut by: BTreeMap<i64, CellFrame> = BTreeMap::new();
    for i in 0..time.len() {
        if !(time[i].is_finite() && x[i].is_finite() && y[i].is_finite() && speed[i].is_finite()) {
            continue;
        }
        let f = by.entry((time[i] * 1000.0).round() as i64).or_default();
        f.time_s = time[i];
        f.x.push(x[i]);
        f.y.push(y[i]);
        f.speed.push(speed[i] * 3600.0);
    }
    if by.is_empty() {
        return Err(ReadError::NoLinks { file: path.display().to_string() });
    }
    Ok(by.into_values().collect())
}

/// One frame of a CellSegmentationTracker grid-statistics CSV: squares on an nx x ny grid,
/// row 0 at the smallest y (the file's own order starts at the largest y; we sort by centre).
#[derive(Debug, Clone)]
pub struct GridFrame {
    pub time_s: f64,
    pub nx: usize,
    pub ny: usize,
    /// Square centres (um).
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub cell_number: Vec<f64>,
    /// cells / um^2 (NaN where the square is empty).
    pub density: Vec<f64>,
    /// Mean velocity of the cells in the square (um/s; NaN where empty).
    pub vx: Vec<f64>,
    pub vy: Vec<f64>,
}

/// Read a CellSegmentationTracker `*_grid_statistics.csv` (by header name: Frame, T, x_center,
/// y_center, cell_number, number_density, mean_velocity_X, mean_velocity_Y; um, s, um/s).
pub fn read_grid_statistics(path: &Path) -> Result<Vec<GridFrame>, ReadError> {
    let t = Table::read(path)?;
    let (frame, time, xc, yc) = (t.f64s("Frame")?, t.f64s("T")?, t.f64s("x_center")?, t.f64s("y_center")?);
    let (cn, nd, vx, vy) =
        (t.f64s("cell_number")?, t.f64s("number_density")?, t.f64s("mean_velocity_X")?, t.f64s("mean_velocity_Y")?);
    let mut by: BTreeMap<i64, Vec<usize>> = BTreeMap::new();
    for (i, f) in frame.iter().enumerate() {
        if !f.is_finite() {
            let found = "nothing".to_string();
            return Err(ReadError::NoFrameNumber { file: path.display().to_string(), place: t.place(i), found });
        }
        by.entry(f.round() as i64).or_default().push(i);
    }
    let uniq = |v: Vec<f64>| {
        let mut v = v;
        v.sort_by(f64::total_cmp);
        v.dedup_by(|a, b| (*a - *b).abs() < 1e-6);
        v
    };
    let mut out = Vec::new();
    for (f, rows) in by {
        let xs = uniq(rows.iter().map(|&i| xc[i]).collect());
        let ys = uniq(rows.iter().map(|&i| yc[i]).collect());
        let (nx, ny) = (xs.len(), ys.len());
        if nx * ny != rows.len() {
            let file = path.display().to_string();
            return Err(ReadError::IncompleteGrid { file, frame: f, squares: rows.len(), nx, ny });
        }
        let find = |v: &[f64], x: f64| v.iter().position(|c| (c - x).abs() < 1e-6).unwrap();
        let mut g = GridFrame {
            time_s: time[rows[0]],
            nx,
            ny,
            x: vec![0.0; nx * ny],
            y: vec![0.0; nx * ny],
            cell_number: vec![0.0; nx * ny],
            density: vec![f64::NAN; nx * ny],
            vx: vec![f64::NAN; nx * ny],
            vy: vec![f64::NAN; nx * ny],
        };
        for &i in &rows {
            let k = find(&ys, yc[i]) * nx + find(&xs, xc[i]);
            g.x[k] = xc[i];
            g.y[k] = yc[i];
            g.cell_number[k] = cn[i];
            g.density[k] = nd[i];
            g.vx[k] = vx[i];
            g.vy[k] = vy[i];
        }
        out.push(g);
    }
    Ok(out)
}

/// A PIVlab text export (as FTTC_Output/PIVk.txt; the FTTC plugin's Traction_PIVk.txt has the
/// same layout, "x y tx ty |t|" in Pa): rows "x y u v" (px, px per pair), x
/// varying fastest. Returns the grids (u, v), rows x cols; v keeps its sign convention
/// (PIVlab: positive down, image convention).
pub fn read_pivlab_txt(path: &Path) -> Result<(Array2<f64>, Array2<f64>), ReadError> {
    let text = std::fs::read_to_string(path).map_err(error::io(path))?;
    let file = || path.display().to_string();
    let (mut xs, mut u, mut v) = (Vec::new(), Vec::new(), Vec::new());
    for (i, l) in text.lines().enumerate() {
        if l.trim().is_empty() {
            continue;
        }
        let f: Vec<f64> = l
            .split_whitespace()
            .map(|t| {
                t.parse::<f64>().map_err(|_| ReadError::TextNotANumber {
                    file: file(),
                    line: i + 1,
                    found: t.to_string(),
                })
            })
            .collect::<Result<_, _>>()?;
        if f.len() < 4 {
            return Err(ReadError::PivColumns { file: file(), line: i + 1, found: f.len() });
        }
        xs.push(f[0]);
        u.push(f[2]);
        v.push(f[3]);
    }
    if xs.is_empty() {
        return Err(ReadError::NoDataRows { file: file() });
    }
    // a grid row ends where x returns to its first value
    let cols = xs.iter().skip(1).position(|&x| x <= xs[0]).map(|p| p + 1).unwrap_or(xs.len());
    if xs.len() % cols != 0 {
        return Err(ReadError::NotAGrid { file: file(), rows: xs.len(), cols });
    }
    let shape = (xs.len() / cols, cols);
    let grid = |g| Array2::from_shape_vec(shape, g).expect("rows x cols values");
    Ok((grid(u), grid(v)))
}

/// Frames from a CellSegmentationTracker spots CSV (px, frames).
pub fn read_spots(path: &Path, um_per_px: f64, s_per_frame: f64) -> Result<Vec<CellFrame>, ReadError> {
    let t = Table::read(path)?;
    let (vxn, vyn) = if t.has("Velocity_X") { ("Velocity_X", "Velocity_Y") } else { ("VELOCITY_X", "VELOCITY_Y") };
    let (fr, x, y, vx, vy) = (t.f64s("Frame")?, t.f64s("X")?, t.f64s("Y")?, t.f64s(vxn)?, t.f64s(vyn)?);
    let mut by: BTreeMap<i64, CellFrame> = BTreeMap::new();
    for i in 0..fr.len() {
        if !(fr[i].is_finite() && fr[i].fract() == 0.0) {
            let found =
                if t.rows[i].iter().all(|c| c.is_empty()) { "nothing".to_string() } else { format!("{}", fr[i]) };
            return Err(ReadError::NoFrameNumber { file: path.display().to_string(), place: t.place(i), found });
        }
        if !(vx[i].is_finite() && vy[i].is_finite() && x[i].is_finite() && y[i].is_finite()) {
            continue;
        }
        let f = by.entry(fr[i] as i64).or_default();
        f.time_s = fr[i] * s_per_frame;
        f.x.push(x[i] * um_per_px);
        f.y.push(y[i] * um_per_px);
        f.speed.push(vx[i].hypot(vy[i]) * um_per_px / s_per_frame * 3600.0);
    }
    if by.is_empty() {
        return Err(ReadError::NoSpots { file: path.display().to_string() });
    }
    Ok(by.into_values().collect())
}

/// Pair counts on a non-periodic window, normalised by the all-pairs histogram of the same
/// points (a ratio estimator: the window's edges cancel, no periodic image is assumed):
/// g_XY(r) = [c_XY(r) / P_XY] / [c_all(r) / P_all], with ordered pairs for same types
/// (P = N (N-1)) and each high-low pair once (P = N_h N_l); sums over frames.
pub struct WindowRdf {
    pub dr: f64,
    pub all: Vec<u64>,
    pub hh: Vec<u64>,
    pub ll: Vec<u64>,
    pub hl: Vec<u64>,
    pub p_all: f64,
    pub p_hh: f64,
    pub p_ll: f64,
    pub p_hl: f64,
}

impl WindowRdf {
    pub fn new(r_max: f64, dr: f64) -> Self {
        let n = (r_max / dr).round() as usize;
        WindowRdf {
            dr,
            all: vec![0; n],
            hh: vec![0; n],
            ll: vec![0; n],
            hl: vec![0; n],
            p_all: 0.0,
            p_hh: 0.0,
            p_ll: 0.0,
            p_hl: 0.0,
        }
    }
    pub fn add(&mut self, pts: &[(f64, f64)], lab: &[i8]) {
        let nb = self.all.len();
        for a in 0..pts.len() {
            for b in 0..pts.len() {
                if a == b {
                    continue;
                }
                let r = (pts[a].0 - pts[b].0).hypot(pts[a].1 - pts[b].1);
                let k = (r / self.dr) as usize;
                if k >= nb {
                    continue;
                }
                self.all[k] += 1;
                match (lab[a], lab[b]) {
                    (1, 1) => self.hh[k] += 1,
                    (-1, -1) => self.ll[k] += 1,
                    (1, -1) => self.hl[k] += 1,
                    _ => {}
                }
            }
        }
        let n = pts.len() as f64;
        let nh = lab.iter().filter(|&&x| x == 1).count() as f64;
        let nl = lab.iter().filter(|&&x| x == -1).count() as f64;
        self.p_all += n * (n - 1.0);
        self.p_hh += nh * (nh - 1.0);
        self.p_ll += nl * (nl - 1.0);
        self.p_hl += nh * nl;
    }
    pub fn g(&self, c: &[u64], p: f64) -> Vec<f64> {
        (0..c.len())
            .map(|i| {
                if self.all[i] == 0 || p == 0.0 {
                    f64::NAN
                } else {
                    (c[i] as f64 / p) / (self.all[i] as f64 / self.p_all)
                }
            })
            .collect()
    }
}

/// Frames from a TrackMate XML file (parsed by roxmltree): spots (`POSITION_X`, `POSITION_Y`,
/// `FRAME`, in the file's spatial unit) and, for the speed, the tracks' edges (oriented forward
/// in time whichever way the file writes them). A spot's speed is the step to the centroid of
/// its successors over their mean frame gap: one successor along a plain track, both daughters
/// where the cell divides (the mother keeps the motion of her centre, each daughter its own). The
/// last spot of a track takes the step from its predecessors' centroid; spots in no track are
/// skipped. `um_per_unit` and `s_per_frame` convert. Errors name the file and the line.
pub fn read_trackmate_xml(path: &Path, um_per_unit: f64, s_per_frame: f64) -> Result<Vec<CellFrame>, ReadError> {
    let file = || path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(error::io(path))?;
    let doc =
        roxmltree::Document::parse(&text).map_err(|e| ReadError::NotXml { file: file(), detail: e.to_string() })?;
    let num = |n: roxmltree::Node, k: &str| -> Result<f64, ReadError> {
        let line = doc.text_pos_at(n.range().start).row;
        let v = n.attribute(k).ok_or_else(|| ReadError::MissingAttribute {
            file: file(),
            line,
            element: n.tag_name().name().to_string(),
            attribute: k.to_string(),
        })?;
        v.trim().parse::<f64>().map_err(|_| ReadError::AttributeNotANumber {
            file: file(),
            line,
            attribute: k.to_string(),
            found: v.to_string(),
        })
    };
    let mut spots: BTreeMap<i64, (f64, f64, f64)> = BTreeMap::new(); // id -> (frame, x, y)
    let mut links: Vec<(i64, i64, u32)> = Vec::new();
    for n in doc.descendants().filter(|n| n.is_element()) {
        match n.tag_name().name() {
            "Spot" => {
                spots.insert(num(n, "ID")? as i64, (num(n, "FRAME")?, num(n, "POSITION_X")?, num(n, "POSITION_Y")?));
            }
            "Edge" => links.push((
                num(n, "SPOT_SOURCE_ID")? as i64,
                num(n, "SPOT_TARGET_ID")? as i64,
                doc.text_pos_at(n.range().start).row,
            )),
            _ => {}
        }
    }
    if spots.is_empty() {
        return Err(ReadError::NoSpotElements { file: file() });
    }
    let mut next: BTreeMap<i64, Vec<i64>> = BTreeMap::new();
    let mut prev: BTreeMap<i64, Vec<i64>> = BTreeMap::new();
    for (s, t, line) in links {
        let (Some(a), Some(b)) = (spots.get(&s), spots.get(&t)) else {
            return Err(ReadError::DanglingEdge { file: file(), line, from: s, to: t });
        };
        let (s, t) = if b.0 >= a.0 { (s, t) } else { (t, s) };
        next.entry(s).or_default().push(t);
        prev.entry(t).or_default().push(s);
    }
    // the centroid and mean frame of a set of spots
    let centroid = |ids: &[i64]| -> (f64, f64, f64) {
        let n = ids.len() as f64;
        ids.iter().map(|i| spots[i]).fold((0.0, 0.0, 0.0), |a, b| (a.0 + b.0 / n, a.1 + b.1 / n, a.2 + b.2 / n))
    };
    let speed = |(fa, xa, ya): (f64, f64, f64), (fb, xb, yb): (f64, f64, f64)| -> Option<f64> {
        let dt = (fb - fa) * s_per_frame;
        (dt > 0.0).then(|| (xb - xa).hypot(yb - ya) * um_per_unit / dt * 3600.0)
    };
    let mut by: BTreeMap<i64, CellFrame> = BTreeMap::new();
    for (&id, &(f, x, y)) in &spots {
        let sp = match (next.get(&id), prev.get(&id)) {
            (Some(t), _) => speed((f, x, y), centroid(t)),
            (None, Some(p)) => speed(centroid(p), (f, x, y)),
            (None, None) => None,
        };
        if let Some(sp) = sp {
            let e = by.entry(f as i64).or_default();
            e.time_s = f * s_per_frame;
            e.x.push(x * um_per_unit);
            e.y.push(y * um_per_unit);
            e.speed.push(sp);
        }
    }
    Ok(by.into_values().collect())
}

#[cfg(test)]
mod grid_tests {
    use super::*;

    #[test]
    fn frame_patterns_expand() {
        assert_eq!(frame_path("a/Traction_PIV{k}.txt", 12).unwrap(), "a/Traction_PIV12.txt");
        assert_eq!(frame_path("forPIV/{2k-2:04}.tif", 1).unwrap(), "forPIV/0000.tif");
        assert_eq!(frame_path("forPIV/{2k-1:04}.tif", 8).unwrap(), "forPIV/0015.tif");
        assert_eq!(frame_path("x{k:03}_{3k+1}.png", 2).unwrap(), "x002_7.png");
        assert!(frame_path("x{j}.png", 1).unwrap_err().to_string().contains("expected `{k}`"));
        assert!(frame_path("x{k-3}.png", 1).unwrap_err().to_string().contains("negative"));
    }

    #[test]
    fn grid_statistics_are_placed_by_centre_and_gaps_stay_empty() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("g.csv");
        // 2 x 2 squares, file order from the largest y (as CellSegmentationTracker writes it)
        std::fs::write(
            &p,
            "Frame,T,Ngrid,x_center,y_center,cell_number,number_density,mean_velocity_X,mean_velocity_Y\n\
             0,0,0,10,30,2,0.002,0.1,0\n0,0,1,30,30,0,,,\n0,0,2,10,10,1,0.001,0,0.2\n0,0,3,30,10,3,0.003,-0.1,0\n",
        )
        .unwrap();
        let g = read_grid_statistics(&p).unwrap();
        assert_eq!((g.len(), g[0].nx, g[0].ny), (1, 2, 2));
        assert_eq!(g[0].cell_number, vec![1.0, 3.0, 2.0, 0.0]);
        assert!(g[0].density[3].is_nan() && g[0].vy[0] == 0.2);
        std::fs::write(&p, "Frame,T,x_center,y_center,cell_number\n0,0,1,1,1\n").unwrap();
        let e = read_grid_statistics(&p).unwrap_err().to_string();
        assert!(e.contains("g.csv") && e.contains("missing column `number_density`"), "{e}");
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn trackmate_xml_spots_and_edges() {
        let xml = r#"<?xml version="1.0"?><TrackMate><Model spatialunits="pixel"><AllSpots>
            <SpotsInFrame frame="0"><Spot ID="1" name="a" FRAME="0" POSITION_X="10.0" POSITION_Y="5.0" /></SpotsInFrame>
            <SpotsInFrame frame="1"><Spot ID="2" FRAME="1" POSITION_X="13.0" POSITION_Y="9.0" />
              <Spot ID="3" FRAME="1" POSITION_X="50" POSITION_Y="50" /></SpotsInFrame>
            </AllSpots><AllTracks><Track name="T0" TRACK_ID="0"><Edge SPOT_SOURCE_ID="1" SPOT_TARGET_ID="2" /></Track></AllTracks>
            </Model></TrackMate>"#;
        let d = tempfile_dir();
        let p = d.join("t.xml");
        std::fs::write(&p, xml).unwrap();
        // 2 um per px, 600 s per frame: a 5 px step in one frame = 10 um / 600 s = 60 um/h
        let f = read_trackmate_xml(&p, 2.0, 600.0).unwrap();
        assert_eq!(f.len(), 2);
        assert_eq!((f[0].x[0], f[0].y[0]), (20.0, 10.0));
        assert!((f[0].speed[0] - 60.0).abs() < 1e-12 && (f[1].speed[0] - 60.0).abs() < 1e-12);
        assert_eq!(f[1].x.len(), 1, "spot 3 is in no track: no speed, skipped");
        std::fs::write(&p, "<TrackMate></TrackMate>").unwrap();
        assert!(read_trackmate_xml(&p, 1.0, 1.0).unwrap_err().to_string().contains("no <Spot> elements"));
        std::fs::write(&p, "<TrackMate>\n<Spot ID=\"1\" FRAME=\"0\" POSITION_X=\"a\" POSITION_Y=\"1\"/></TrackMate>")
            .unwrap();
        let e = read_trackmate_xml(&p, 1.0, 1.0).unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains("`POSITION_X` = `a`"), "{e}");
        std::fs::write(&p, "<TrackMate><Spot ID=\"1\"</TrackMate>").unwrap();
        assert!(read_trackmate_xml(&p, 1.0, 1.0).unwrap_err().to_string().contains("not well-formed XML"));
    }

    #[test]
    fn a_dividing_cell_keeps_both_daughters() {
        // mother 1 at (10, 10) divides into 2 at (10, 14) and 3 at (16, 10); each daughter moves on
        let xml = r#"<TrackMate><Model><AllSpots>
            <Spot ID="1" FRAME="0" POSITION_X="10" POSITION_Y="10"/>
            <Spot ID="2" FRAME="1" POSITION_X="10" POSITION_Y="14"/>
            <Spot ID="3" FRAME="1" POSITION_X="16" POSITION_Y="10"/>
            <Spot ID="4" FRAME="2" POSITION_X="10" POSITION_Y="15"/>
            <Spot ID="5" FRAME="2" POSITION_X="19" POSITION_Y="14"/>
            </AllSpots><AllTracks><Track TRACK_ID="0">
            <Edge SPOT_SOURCE_ID="1" SPOT_TARGET_ID="2"/><Edge SPOT_SOURCE_ID="1" SPOT_TARGET_ID="3"/>
            <Edge SPOT_SOURCE_ID="4" SPOT_TARGET_ID="2"/><Edge SPOT_SOURCE_ID="3" SPOT_TARGET_ID="5"/>
            </Track></AllTracks></Model></TrackMate>"#;
        let d = tempfile_dir();
        let p = d.join("division.xml");
        std::fs::write(&p, xml).unwrap();
        // 1 unit per frame-second, speeds in units/h: x 3600
        let f = read_trackmate_xml(&p, 1.0, 1.0).unwrap();
        assert_eq!(f.iter().map(|c| c.x.len()).collect::<Vec<_>>(), [1, 2, 2], "all five spots kept");
        // the mother moves to the daughters' centroid (13, 12): |(3, 2)|
        assert!((f[0].speed[0] / 3600.0 - 13f64.sqrt()).abs() < 1e-12);
        // daughter 2 -> 4 (the edge written backwards in time is turned round): 1 unit
        assert!((f[1].speed[0] / 3600.0 - 1.0).abs() < 1e-12);
        // daughter 3 -> 5: |(3, 4)| = 5; the track ends take their predecessor's step
        assert!((f[1].speed[1] / 3600.0 - 5.0).abs() < 1e-12);
        assert!((f[2].speed[0] / 3600.0 - 1.0).abs() < 1e-12 && (f[2].speed[1] / 3600.0 - 5.0).abs() < 1e-12);
    }

    fn tempfile_dir() -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("episcale-xml-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }
}
