//! The standalone analyses on a user's own files: `rdf`, `sq`, `wincorr`. Each writes a CSV
//! to `--out` and prints a JSON summary on stdout; bad input gets an error naming the file,
//! the line or column, what was expected and what was found.

use crate::analysis::{pressure, rdf as rdfm, sq as sqm, wincorr as wc};
use crate::cli::{BismArgs, FttcArgs, PivArgs, RdfArgs, SqArgs, WincorrArgs};
use crate::csvio::{read_grid, Table};
use crate::stages::analyses::gr_csv;
use anyhow::{bail, Result};
use ndarray::Array2;
use serde_json::json;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

fn frames_of(t: &Table) -> Result<Vec<i64>> {
    if t.has("frame") {
        let f = t.f64s("frame")?;
        f.iter()
            .zip(&t.lines)
            .map(|(v, ln)| {
                if v.fract() != 0.0 || !v.is_finite() {
                    bail!("error in {} line {ln}: column `frame`: expected an integer, found {v}", t.path)
                }
                Ok(*v as i64)
            })
            .collect()
    } else {
        Ok(vec![0; t.rows.len()])
    }
}

fn check_inside(t: &Table, x: &[f64], y: &[f64], lx: f64, ly: f64) -> Result<()> {
    for i in 0..x.len() {
        if !(x[i] >= 0.0 && x[i] < lx && y[i] >= 0.0 && y[i] < ly) {
            bail!(
                "error in {} {}: point ({}, {}) is outside the box [0, {lx}) x [0, {ly})",
                t.path,
                t.place(i),
                x[i],
                y[i]
            );
        }
    }
    Ok(())
}

/// Refuse an `--out` that is (or links to) one of the inputs: writing it would destroy them.
fn not_an_input(out: &Path, inputs: &[&Path]) -> Result<()> {
    let target = crate::pipeline::store::write_target(out).map_err(|e| anyhow::anyhow!("error in --out: {e:#}"))?;
    let Ok(t) = target.canonicalize() else { return Ok(()) };
    for i in inputs {
        if i.canonicalize().is_ok_and(|c| c == t) {
            bail!("error in --out: expected a path other than the input {}, found the same file", i.display());
        }
    }
    Ok(())
}

/// The most bins or windows a standalone analysis allocates (a guard against a typo such as
/// `--dr 1e-7`, which would ask for gigabytes).
const MAX_CELLS: f64 = 1e7;

fn write(out: &Path, s: &str) -> Result<()> {
    if let Some(d) = out.parent() {
        if !d.as_os_str().is_empty() {
            out_dir(d)?;
        }
    }
    crate::pipeline::store::write_atomic(out, s.as_bytes())
        .map_err(|e| anyhow::anyhow!("error in --out: cannot write {}: {e:#}", out.display()))
}

/// Create an output folder, naming it when that fails.
fn out_dir(d: &Path) -> Result<()> {
    std::fs::create_dir_all(d)
        .map_err(|e| anyhow::anyhow!("error in --out: cannot create the folder {}: {e}", d.display()))
}

fn opt(v: Option<f64>) -> serde_json::Value {
    v.map(|x| json!(x)).unwrap_or(serde_json::Value::Null)
}

pub fn rdf(a: &RdfArgs) -> Result<i32> {
    let RdfArgs { points, box_size: l, r_max, dr, r_excl, quantile, out } = a;
    let (l, r_max, dr, r_excl, quantile) = (*l, *r_max, *dr, *r_excl, *quantile);
    if !(r_max < l / 2.0) {
        bail!("error in --r-max: expected r_max < half the box ({}), found {r_max}", l / 2.0);
    }
    if !(dr < r_max) {
        bail!("error in --dr: expected 0 < dr < r_max ({r_max}), found {dr}");
    }
    if r_max / dr > MAX_CELLS {
        bail!("error in --dr: expected at most {MAX_CELLS:e} bins up to --r-max {r_max}, found {:.3e}", r_max / dr);
    }
    if !(l * l).is_finite() {
        bail!("error in --box: expected a side whose area is a finite number, found {l}");
    }
    not_an_input(out, &[points])?;
    let t = Table::read(points)?;
    let x = t.f64s("x")?;
    let y = t.f64s("y")?;
    check_inside(&t, &x, &y, l, l)?;
    let frames = frames_of(&t)?;
    let labels: Vec<f64> = if t.has("label") {
        let lab = t.f64s("label")?;
        for (v, ln) in lab.iter().zip(&t.lines) {
            if ![-1.0, 0.0, 1.0].contains(v) {
                bail!("error in {} line {ln}: column `label`: expected +1, -1 or 0, found {v}", t.path);
            }
        }
        lab
    } else {
        vec![f64::NAN; x.len()]
    };
    if t.has("scalar") && t.has("label") {
        bail!("error in {}: expected one of the columns `label` and `scalar`, found both", t.path);
    }
    let scalar = if t.has("scalar") { Some(t.f64s("scalar")?) } else { None };
    let mut by_frame: BTreeMap<i64, Vec<usize>> = BTreeMap::new();
    for (i, f) in frames.iter().enumerate() {
        by_frame.entry(*f).or_default().push(i);
    }
    if by_frame.values().all(|idx| idx.len() < 2) {
        bail!("error in {}: expected a frame with at least 2 points (g(r) counts pairs), found {} point(s) per frame at most", t.path, by_frame.values().map(Vec::len).max().unwrap_or(0));
    }
    let mut dropped = 0usize;
    if let Some(s) = &scalar {
        dropped = s.iter().filter(|v| !v.is_finite()).count();
        if dropped == s.len() {
            bail!(
                "error in {}: column `scalar`: expected finite values to label, found none ({dropped} empty or NaN)",
                t.path
            );
        }
        for (f, idx) in &by_frame {
            let v: Vec<f64> = idx.iter().map(|&i| s[i]).filter(|v| v.is_finite()).collect();
            let ties = pressure::ties_across_cuts(&v, quantile, quantile);
            if ties > 0 {
                bail!(
                    "error in {}: column `scalar`, frame {f}: {ties} points share the value at a --quantile {quantile} cut, so which of them are high or low would be arbitrary; expected distinct values there (or give a `label` column)",
                    t.path
                );
            }
        }
    }
    let mut g = rdfm::Rdf::new(l, r_max, dr);
    for idx in by_frame.values() {
        let pts: Vec<(f64, f64)> = idx.iter().map(|&i| (x[i], y[i])).collect();
        let lab: Vec<i8> = match &scalar {
            Some(s) => pressure::labels(&idx.iter().map(|&i| s[i]).collect::<Vec<_>>(), quantile, quantile),
            None => idx.iter().map(|&i| if labels[i].is_nan() { 0 } else { labels[i] as i8 }).collect(),
        };
        g.add_frame(&pts, &lab);
    }
    write(out, &gr_csv(&g, 1.0))?;
    let rc = g.r_center();
    let seg = rdfm::segregation_length(&rc, &g.g_hl(), dr, r_excl);
    let s = json!({
        "points": x.len(), "frames": g.frames, "bins": g.n_bins, "scalar_not_finite": dropped,
        "segregation_length": opt(seg.map(|s| s.0)),
        "segregation_length_interp": opt(seg.map(|s| s.1)),
        "g_cross_max_r": opt(rdfm::max_position(&rc, &g.g_hl(), dr, r_excl)),
        "normalisation": "counts summed over frames, each frame normalised by its own N",
        "out": out,
    });
    println!("{}", serde_json::to_string_pretty(&s)?);
    Ok(0)
}

pub fn sq(a: &SqArgs) -> Result<i32> {
    let SqArgs { field, box_size: l, split, unresolved_bins: unresolved, out } = a;
    let (l, split, unresolved) = (*l, *split, *unresolved);
    not_an_input(out, &[field])?;
    let data = if field.extension().is_some_and(|e| e == "npy") {
        let a = crate::npy::read(field)?;
        let shape = a.shape.clone();
        let g = a.into_ndarray().into_dimensionality::<ndarray::Ix2>().map_err(|_| {
            anyhow::anyhow!("error in {}: expected a 2-D array, found shape {shape:?}", field.display())
        })?;
        crate::csvio::finite_grid(&field.display().to_string(), g.view())?;
        g
    } else {
        read_grid(field)?
    };
    let (rows, cols) = data.dim();
    if rows != cols {
        bail!("error in {}: expected a square periodic field, found {rows} x {cols}", field.display());
    }
    let n = rows;
    if n < 4 {
        bail!("error in {}: expected a field of at least 4 x 4 nodes, found {n} x {n}", field.display());
    }
    let mean = data.sum() / (n * n) as f64;
    if data.iter().all(|v| *v == mean) || data.iter().all(|v| *v == data[[0, 0]]) {
        bail!(
            "error in {}: expected a field that varies, found the constant {} (S(q) would be 0 at every q)",
            field.display(),
            data[[0, 0]]
        );
    }
    let box_l = l.unwrap_or(n as f64);
    let scale = box_l / n as f64; // length per grid spacing
    let split_nodes = split.map(|s| s / scale).unwrap_or(n as f64 / 8.0);
    let r = sqm::structure_factor(data.view());
    let (low, high, low_bin) = sqm::peaks(&r, split_nodes, unresolved);
    let mut csv = String::from("n,q,S,n_modes\n");
    for k in 1..r.s.len() {
        writeln!(csv, "{k},{},{},{}", 2.0 * std::f64::consts::PI * k as f64 / box_l, r.s[k], r.n_modes[k])?;
    }
    write(out, &csv)?;
    let s = json!({
        "grid": n, "box": box_l,
        "low_q_wavelength": match &low { Some(p) => json!(p.wavelength * scale), None => json!("unresolved") },
        "low_q_bin": low_bin,
        "high_q_wavelength": opt(high.map(|p| p.wavelength * scale)),
        "split_wavelength": split_nodes * scale,
        "parseval": {"sum_S_over_N": r.parseval_sum, "variance": r.variance,
                      "rel_error": if r.variance > 0.0 { (r.parseval_sum - r.variance).abs() / r.variance } else { 0.0 }},
        "out": out,
    });
    println!("{}", serde_json::to_string_pretty(&s)?);
    Ok(0)
}

pub fn wincorr(a: &WincorrArgs) -> Result<i32> {
    let WincorrArgs { points, box_size: l, d: ds, min_windows, out } = a;
    let (l, min_windows) = (*l, *min_windows);
    for &d in ds {
        let k = (l / d).round();
        if (k * d - l).abs() > 1e-9 * l {
            bail!("error in --d: window side {d} does not divide the box {l} (L / d = {})", l / d);
        }
        if (l / d).powi(2) > MAX_CELLS {
            bail!(
                "error in --d: expected at most {MAX_CELLS:e} windows per frame, found {:.3e} for d = {d}",
                (l / d).powi(2)
            );
        }
    }
    // windows in increasing size, each once: the crossover reads r(d) in that order
    let mut ds = ds.clone();
    ds.sort_by(f64::total_cmp);
    ds.dedup();
    not_an_input(out, &[points])?;
    let t = Table::read(points)?;
    let x = t.f64s("x")?;
    let y = t.f64s("y")?;
    check_inside(&t, &x, &y, l, l)?;
    let frames = frames_of(&t)?;
    let speed: Vec<f64> = if t.has("speed") {
        t.f64s("speed")?
    } else if t.has("vx") && t.has("vy") {
        t.f64s("vx")?.iter().zip(t.f64s("vy")?).map(|(a, b)| a.hypot(b)).collect()
    } else {
        bail!(
            "error in {}: missing column `speed` (or both `vx` and `vy`); found columns: {}",
            t.path,
            t.header.join(", ")
        );
    };
    let mut by_frame: BTreeMap<i64, Vec<usize>> = BTreeMap::new();
    for (i, f) in frames.iter().enumerate() {
        if speed[i].is_finite() {
            by_frame.entry(*f).or_default().push(i);
        }
    }
    if by_frame.is_empty() {
        bail!("error in {}: no point with a finite speed (every speed is empty or NaN)", t.path);
    }
    let cols: Vec<(Vec<f64>, Vec<f64>, Vec<f64>)> = by_frame
        .values()
        .map(|idx| {
            (
                idx.iter().map(|&i| x[i]).collect(),
                idx.iter().map(|&i| y[i]).collect(),
                idx.iter().map(|&i| speed[i]).collect(),
            )
        })
        .collect();
    let fr: Vec<wc::Frame> = cols.iter().map(|c| wc::Frame { x: &c.0, y: &c.1, speed: &c.2 }).collect();
    let res: Vec<wc::WinCorr> = ds.iter().map(|&d| wc::wincorr(&fr, l, l, d)).collect();
    let mut csv = String::from("d,r,n_windows\n");
    for w in &res {
        writeln!(csv, "{},{},{}", w.d, w.r, w.n_windows)?;
    }
    write(out, &csv)?;
    let summary = crate::stages::analyses::wincorr_summary(&res, 1.0, min_windows, fr.len());
    let s = json!({
        "frames": fr.len(), "d": summary.d, "r": summary.r,
        "too_few_windows": summary.too_few_windows,
        "crossover_d": opt(summary.crossover_d), "out": out,
    });
    println!("{}", serde_json::to_string_pretty(&s)?);
    Ok(0)
}

/// A 2-D grid from `.npy` (`file.npy:k` picks frame k of a 3-D array), CSV, or
/// `file.mat:var.field{k}`.
fn read_grid_any(path: &Path) -> Result<Array2<f64>> {
    Ok(crate::experiment::mat::read_grid_spec(&path.to_string_lossy())?)
}

/// Two grids of one shape (x and y components).
fn read_pair(a: &Path, b: &Path) -> Result<(Array2<f64>, Array2<f64>)> {
    let (x, y) = (read_grid_any(a)?, read_grid_any(b)?);
    let ((ny, nx), (ny2, nx2)) = (x.dim(), y.dim());
    if (ny, nx) != (ny2, nx2) {
        bail!(
            "error in {}: grid is {ny2} x {nx2}, but {} is {ny} x {nx} (the two must match)",
            b.display(),
            a.display()
        );
    }
    Ok((x, y))
}

/// `episcale piv`: writes x, y (window centres, px, 0-based), u, v (px per pair, v positive
/// down) and replaced (1 where the median test replaced the vector) as rows x cols .npy grids.
pub fn piv(args: &PivArgs) -> Result<i32> {
    use crate::experiment::piv::{piv, PivOptions};
    let PivArgs { frame_a: a, frame_b: b, window, overlap, passes, final_iterations, median_threshold, out } = args;
    let (window, overlap, final_iterations, median_threshold) =
        (*window, *overlap, *final_iterations, *median_threshold);
    let passes = if passes.is_empty() { vec![2 * window, window] } else { passes.to_vec() };
    let last = *passes.last().unwrap();
    if overlap >= last {
        bail!("error in --overlap: expected fewer px than the final window ({last}), found {overlap}");
    }
    let fa = crate::experiment::image::read(a)?;
    let fb = crate::experiment::image::read(b)?;
    let opt = PivOptions {
        passes: passes.clone(),
        overlap: overlap as f64 / last as f64,
        final_iterations,
        median_threshold,
        ..Default::default()
    };
    let t0 = std::time::Instant::now();
    let f = piv(&fa, &fb, &opt)
        .map_err(|e| anyhow::anyhow!("error in --frame-a/--frame-b ({}, {}): {e}", a.display(), b.display()))?;
    let secs = t0.elapsed().as_secs_f64();
    let (r, c) = (f.rows(), f.cols());
    out_dir(out)?;
    let xs = Array2::from_shape_fn((r, c), |(_, i)| f.x[i]);
    let ys = Array2::from_shape_fn((r, c), |(j, _)| f.y[j]);
    let rep = f.replaced.mapv(|x| x as u8 as f64);
    for (name, v) in [("x", &xs), ("y", &ys), ("u", &f.u), ("v", &f.v), ("replaced", &rep)] {
        crate::npy::write_array(&out.join(format!("{name}.npy")), v.view())?;
    }
    let mag: Vec<f64> = f.u.iter().zip(&f.v).map(|(u, v)| u.hypot(*v)).collect();
    let j = json!({
        "grid": [r, c], "image": [fa.width, fa.height], "passes": passes, "final_iterations": final_iterations,
        "window": f.window, "step": f.step, "replaced": f.replaced.iter().filter(|&&x| x).count(),
        "mean_displacement_px": crate::analysis::stats::mean(&mag), "max_displacement_px": mag.iter().copied().fold(0.0, f64::max),
        "seconds": secs,
        "units": {"x": "px (window centre, 0-based pixel index)", "y": "px (0-based, down)", "u": "px per pair", "v": "px per pair, positive DOWN (image convention)"},
        "out": out,
    });
    println!("{}", serde_json::to_string_pretty(&j)?);
    Ok(0)
}

/// `episcale bism`: stress from a traction frame; writes sxx, syy, sxy (.npy) and prints a
/// JSON summary with Lambda, R^2 and any warnings.
pub fn bism(a: &BismArgs) -> Result<i32> {
    use crate::experiment::bism::{Bism, LambdaChoice};
    let BismArgs { tx, ty, spacing, lambda, free_edges, out } = a;
    let (spacing, free_edges) = (*spacing, *free_edges);
    let choice: LambdaChoice = lambda.parse().map_err(|e| anyhow::anyhow!("error in --lambda: {e}"))?;
    let (a, b) = read_pair(tx, ty)?;
    let (ny, nx) = a.dim();
    let solver = Bism::new(ny, nx, spacing, free_edges)?;
    let s = solver.infer(a.view(), b.view(), choice).map_err(|e| anyhow::anyhow!("error in {}: {e}", tx.display()))?;
    out_dir(out)?;
    for (name, v) in [("sxx", &s.sxx), ("syy", &s.syy), ("sxy", &s.sxy)] {
        crate::npy::write_array(&out.join(format!("{name}.npy")), v.view())?;
    }
    let p: Vec<f64> = s.sxx.iter().zip(&s.syy).map(|(x, y)| -(x + y) / 2.0).collect();
    let j = json!({
        "grid": [ny, nx], "spacing": spacing, "free_edges": free_edges, "unknowns": solver.unknowns(),
        "lambda": s.lambda, "lambda_method": lambda, "lambda_trace": if matches!(choice, LambdaChoice::Map) { s.lambda_trace.clone() } else { vec![] },
        "r2": s.r2, "condition_bound": s.condition_bound, "solve_residual": s.solve_residual,
        "mean_stress": [s.sxx.mean(), s.syy.mean(), s.sxy.mean()],
        "mean_pressure": crate::analysis::stats::mean(&p),
        "units": {"stress": "traction unit x spacing unit (Pa um for Pa and um)", "sign": "tension positive; pressure = -(sxx+syy)/2", "axes": "as the input grid"},
        "warnings": s.warnings, "out": out,
    });
    println!("{}", serde_json::to_string_pretty(&j)?);
    Ok(0)
}

pub fn fttc(args: &FttcArgs) -> Result<i32> {
    let FttcArgs { ux, uy, piv, spacing, pixel_size: pixel, young, poisson: nu, lambda_fiji, tikhonov, out } = args;
    let (spacing, pixel, young, nu) = (*spacing, *pixel, *young, *nu);
    // the Fiji plugin's lambda is the square root of the Tikhonov parameter
    let l = tikhonov.or(lambda_fiji.map(|x| x * x)).unwrap_or(0.0);
    let (a, b) = match (piv.as_deref(), ux.as_deref(), uy.as_deref()) {
        (Some(p), _, _) => {
            let (a, b) = crate::experiment::read_pivlab_txt(p)?;
            let name = p.display().to_string();
            crate::csvio::finite_grid(&format!("{name} (u)"), a.view())?;
            crate::csvio::finite_grid(&format!("{name} (v)"), b.view())?;
            (a, b)
        }
        (None, Some(ux), Some(uy)) => read_pair(ux, uy)?,
        _ => bail!("error: give --ux and --uy, or --piv"),
    };
    let (ny, nx) = a.dim();
    let m = pixel.unwrap_or(1.0);
    let substrate = crate::experiment::fttc::Substrate::new(spacing * m, young, nu)
        .map_err(|e| anyhow::anyhow!("error in --spacing/--pixel-size/--young/--poisson: {e}"))?;
    let (tx, ty) = crate::experiment::fttc::traction((&a * m).view(), (&b * m).view(), &substrate, l)
        .map_err(|e| anyhow::anyhow!("error in the displacement grids: {e}"))?;
    out_dir(out)?;
    crate::npy::write_array(&out.join("tx.npy"), tx.view())?;
    crate::npy::write_array(&out.join("ty.npy"), ty.view())?;
    let mag: Vec<f64> = tx.iter().zip(&ty).map(|(x, y)| x.hypot(*y)).collect();
    let s = json!({
        "grid": [ny, nx], "spacing_m": spacing * m, "young_pa": young, "poisson": nu, "tikhonov_L": l,
        "units": {"tx": "Pa", "ty": "Pa", "axes": "as the input grid (image convention: y down if the PIV was)"},
        "mean_traction_pa": crate::analysis::stats::mean(&mag), "max_traction_pa": mag.iter().copied().fold(0.0, f64::max),
        "out": out,
    });
    println!("{}", serde_json::to_string_pretty(&s)?);
    Ok(0)
}
