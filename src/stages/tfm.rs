//! The `bism` stage: stress maps of a dataset's traction frames by BISM
//! ([`crate::experiment::bism`]), for figure 3. Tractions come as the Fiji FTTC plugin's text
//! exports (one file per frame, `{k}` = 1..=frames) or as frames x rows x cols .npy pairs (Pa).
//! Output: `sxx.npy`, `syy.npy`, `sxy.npy` (frames x rows x cols, Pa um, tension > 0) and
//! `bism.json` with each frame's Lambda, R^2, conditioning and warnings.

use super::write_json;
use crate::config::BismCfg;
use crate::experiment::bism::{Bism, LambdaChoice};
use crate::experiment::fttc::Substrate;
use crate::npy::read_stack;
use crate::pipeline::role::Port;
use crate::pipeline::{RunCtx, Stage};
use anyhow::{anyhow, bail, Result};
use ndarray::{Array2, Array3, ArrayView2, Axis};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use serde_json::json;
use std::collections::BTreeMap;
use std::path::Path;

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BismParams {
    pub dataset: String,
    /// role -> sha256 of the content (of all frames' files, for a `{k}` pattern)
    pub files: BTreeMap<String, String>,
    #[serde(rename = "_paths")]
    pub paths: BTreeMap<String, String>,
    pub frames: usize,
    pub spacing_um: f64,
    #[serde(rename = "analysis.bism")]
    pub bism: BismCfg,
}

/// Traction frames: (tx, ty) per frame, every frame of one grid shape.
type Frames = Vec<(Array2<f64>, Array2<f64>)>;

/// A pair of frames x rows x cols stacks (`what`: their files, for errors) as frames.
fn split_frames(a: Array3<f64>, b: Array3<f64>, what: &str) -> Result<Frames> {
    if a.dim() != b.dim() {
        bail!("error in {what}: the two stacks differ in shape: {:?} and {:?}", a.dim(), b.dim());
    }
    Ok(a.outer_iter().zip(b.outer_iter()).map(|(x, y)| (x.to_owned(), y.to_owned())).collect())
}

/// Traction frames (tx, ty per frame).
fn tractions(p: &BismParams) -> Result<Frames> {
    if let Some(pat) = p.paths.get("traction_txt") {
        let mut out = Vec::new();
        let mut shape = None;
        for k in 1..=p.frames {
            let path = crate::experiment::frame_path(pat, k)?;
            let (tx, ty) = crate::experiment::read_pivlab_txt(Path::new(&path))?;
            let (r, c) = tx.dim();
            match shape {
                None => shape = Some((r, c)),
                Some(s) if s != (r, c) => bail!("error in {path}: grid {r} x {c}, but frame 1 is {} x {}", s.0, s.1),
                _ => {}
            }
            out.push((tx, ty));
        }
        Ok(out)
    } else if let (Some(fx), Some(fy)) = (p.paths.get("traction_tx"), p.paths.get("traction_ty")) {
        split_frames(read_stack(Path::new(fx))?, read_stack(Path::new(fy))?, &format!("{fx} and {fy}"))
    } else {
        bail!("dataset `{}` has no `traction_txt` or `traction_tx` + `traction_ty` files", p.dataset)
    }
}

pub struct BismStage;

impl Stage for BismStage {
    fn id(&self) -> &'static str {
        crate::stages::StageId::Bism.as_str()
    }
    fn version(&self) -> u32 {
        1
    }
    fn describe(&self) -> &'static str {
        "stress maps of a dataset's traction frames (BISM)"
    }
    fn run(&self, ctx: &RunCtx) -> Result<()> {
        let p: BismParams = ctx.params()?;
        let choice: LambdaChoice = p.bism.lambda.parse().map_err(|e| anyhow!("analysis.bism.lambda: {e}"))?;
        let (frames, spacing) = match ctx.input(Port::Traction) {
            Ok(dir) => {
                let (fx, fy) = (dir.join("tx.npy"), dir.join("ty.npy"));
                let (a, b) = (read_stack(&fx)?, read_stack(&fy)?);
                let info: serde_json::Value = super::read_json(&dir.join("fttc.json"))?;
                (
                    split_frames(a, b, "the FTTC stage's tx.npy and ty.npy")?,
                    info["spacing_um"].as_f64().unwrap_or(p.spacing_um),
                )
            }
            Err(_) => (tractions(&p)?, p.spacing_um),
        };
        let (r, c) = frames.first().ok_or_else(|| anyhow!("dataset `{}`: units.frames is 0", p.dataset))?.0.dim();
        if !(spacing > 0.0) {
            bail!("dataset `{}`: BISM needs the node spacing (units.spacing_um), found {spacing}", p.dataset);
        }
        let solver = Bism::new(r, c, spacing, p.bism.free_edges)?;
        let res: Vec<_> = frames
            .par_iter()
            .enumerate()
            .map(|(k, (tx, ty))| {
                solver
                    .infer(tx.view(), ty.view(), choice)
                    .map_err(|e| anyhow!("dataset `{}` frame {}: {e}", p.dataset, k + 1))
            })
            .collect::<Result<_>>()?;
        for (name, get) in [
            ("sxx", (|s: &crate::experiment::bism::Stress| s.sxx.view()) as fn(&_) -> ArrayView2<f64>),
            ("syy", |s| s.syy.view()),
            ("sxy", |s| s.sxy.view()),
        ] {
            let all = ndarray::stack(Axis(0), &res.iter().map(get).collect::<Vec<_>>())?;
            crate::npy::write_array(&ctx.out_file(&format!("{name}.npy")), all.view())?;
        }
        let info = BismInfo {
            dataset: p.dataset.clone(),
            grid: [r, c],
            spacing_um: spacing,
            free_edges: p.bism.free_edges,
            lambda_method: p.bism.lambda.clone(),
            frames: res
                .iter()
                .enumerate()
                .map(|(k, s)| BismFrame {
                    frame: k + 1,
                    lambda: s.lambda,
                    r2: super::sig(s.r2, 8),
                    condition_bound: super::sig(s.condition_bound, 3),
                    warnings: s.warnings.clone(),
                })
                .collect(),
            units: BismUnits { stress: "Pa um".into(), sign: "tension positive; pressure = -(sxx+syy)/2".into() },
        };
        // keys sorted, as every earlier bism.json
        write_json(&ctx.out_file("bism.json"), &serde_json::to_value(&info)?)
    }
}

/// `bism.json`: what the BISM stage inferred, frame by frame, beside its stress stacks.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BismInfo {
    pub dataset: String,
    /// Rows and columns of the stress grid.
    pub grid: [usize; 2],
    pub spacing_um: f64,
    pub free_edges: bool,
    /// As paper.toml gives it: a number, "map" or "lcurve".
    pub lambda_method: String,
    pub frames: Vec<BismFrame>,
    pub units: BismUnits,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BismFrame {
    /// From 1.
    pub frame: usize,
    #[serde(deserialize_with = "crate::summary::nan_f64")]
    pub lambda: f64,
    /// R^2 of the traction fit.
    #[serde(deserialize_with = "crate::summary::nan_f64")]
    pub r2: f64,
    #[serde(deserialize_with = "crate::summary::nan_f64")]
    pub condition_bound: f64,
    pub warnings: Vec<String>,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BismUnits {
    pub stress: String,
    pub sign: String,
}

// ---------------------------------------------------------------- PIV and FTTC stacks

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PivStackParams {
    pub dataset: String,
    pub files: BTreeMap<String, String>,
    #[serde(rename = "_paths")]
    pub paths: BTreeMap<String, String>,
    pub frames: usize,
    #[serde(rename = "analysis.piv")]
    pub piv: crate::config::PivCfg,
}

/// `piv_stack`: PIV of each bead pair (frame k: `bead_a`, `bead_b` patterns) -> u.npy, v.npy
/// (frames x rows x cols, px per pair, v positive down), x.npy, y.npy (window centres, px).
pub struct PivStack;

impl Stage for PivStack {
    fn id(&self) -> &'static str {
        crate::stages::StageId::PivStack.as_str()
    }
    fn version(&self) -> u32 {
        1
    }
    fn describe(&self) -> &'static str {
        "PIV of a dataset's bead-image pairs (relaxed vs loaded)"
    }
    fn run(&self, ctx: &RunCtx) -> Result<()> {
        use crate::experiment::piv::{piv, PivOptions};
        let p: PivStackParams = ctx.params()?;
        let (pa, pb) = (
            p.paths.get("bead_a").ok_or_else(|| anyhow!("dataset `{}` has no `bead_a`", p.dataset))?,
            p.paths.get("bead_b").ok_or_else(|| anyhow!("dataset `{}` has no `bead_b`", p.dataset))?,
        );
        let opt = PivOptions {
            passes: p.piv.passes.clone(),
            overlap: p.piv.overlap,
            final_iterations: p.piv.final_iterations,
            median_threshold: p.piv.median_threshold,
            ..Default::default()
        };
        let mut fields = Vec::new();
        ctx.progress.set_length(p.frames as u64);
        for k in 1..=p.frames {
            let (fa, fb) = (crate::experiment::frame_path(pa, k)?, crate::experiment::frame_path(pb, k)?);
            let a = crate::experiment::image::read(Path::new(&fa))?;
            let b = crate::experiment::image::read(Path::new(&fb))?;
            fields.push(piv(&a, &b, &opt).map_err(|e| anyhow!("dataset `{}` frame {k} ({fa}, {fb}): {e}", p.dataset))?);
            ctx.progress.set_position(k as u64);
        }
        let f0 = fields.first().ok_or_else(|| anyhow!("dataset `{}`: units.frames is 0", p.dataset))?;
        let (r, c) = (f0.rows(), f0.cols());
        let frames = |g: fn(&crate::experiment::piv::PivField) -> ArrayView2<f64>| {
            ndarray::stack(Axis(0), &fields.iter().map(g).collect::<Vec<_>>())
        };
        crate::npy::write_array(&ctx.out_file("u.npy"), frames(|f| f.u.view())?.view())?;
        crate::npy::write_array(&ctx.out_file("v.npy"), frames(|f| f.v.view())?.view())?;
        crate::npy::write_f64(&ctx.out_file("x.npy"), &[c], &f0.x)?;
        crate::npy::write_f64(&ctx.out_file("y.npy"), &[r], &f0.y)?;
        write_json(
            &ctx.out_file("piv.json"),
            &json!({"dataset": p.dataset, "grid": [r, c], "step_px": f0.step, "window_px": f0.window,
                    "replaced": fields.iter().map(|f| f.replaced.iter().filter(|&&x| x).count()).collect::<Vec<_>>(),
                    "units": {"u": "px per pair", "v": "px per pair, positive down"}}),
        )
    }
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FttcStackParams {
    pub dataset: String,
    pub um_per_px: f64,
    pub young_pa: f64,
    pub poisson: f64,
    #[serde(rename = "analysis.fttc")]
    pub fttc: crate::config::FttcCfg,
}

/// `fttc_stack`: tractions (Pa) of each PIV frame -> tx.npy, ty.npy (frames x rows x cols) and
/// fttc.json with the node spacing (um).
pub struct FttcStack;

impl Stage for FttcStack {
    fn id(&self) -> &'static str {
        crate::stages::StageId::FttcStack.as_str()
    }
    fn version(&self) -> u32 {
        1
    }
    fn describe(&self) -> &'static str {
        "FTTC tractions of a PIV stack (Boussinesq, Tikhonov)"
    }
    fn run(&self, ctx: &RunCtx) -> Result<()> {
        let p: FttcStackParams = ctx.params()?;
        if !(p.young_pa > 0.0 && p.young_pa.is_finite()) {
            bail!("dataset `{}`: `units.young_pa` must be a Young's modulus > 0 (Pa), found {}", p.dataset, p.young_pa);
        }
        if !(0.0..=0.5).contains(&p.poisson) {
            bail!("dataset `{}`: `units.poisson` must be in [0, 0.5], found {}", p.dataset, p.poisson);
        }
        if !(p.um_per_px > 0.0) {
            bail!("dataset `{}`: `units.um_per_px` must be > 0, found {}", p.dataset, p.um_per_px);
        }
        let dir = ctx.input(Port::Piv)?;
        let (u, v) = (read_stack(&dir.join("u.npy"))?, read_stack(&dir.join("v.npy"))?);
        if u.dim() != v.dim() {
            bail!("PIV stage output: u.npy is {:?}, v.npy {:?} (frames x rows x cols)", u.dim(), v.dim());
        }
        let info: serde_json::Value = super::read_json(&dir.join("piv.json"))?;
        let step = info["step_px"].as_f64().ok_or_else(|| anyhow!("piv.json without step_px"))?;
        let m = p.um_per_px * 1e-6; // m per px
        let l = p.fttc.lambda_fiji * p.fttc.lambda_fiji;
        let substrate =
            Substrate::new(step * m, p.young_pa, p.poisson).map_err(|e| anyhow!("dataset `{}`: {e}", p.dataset))?;
        let (mut tx, mut ty) = (Vec::new(), Vec::new());
        for (k, (uf, vf)) in u.outer_iter().zip(v.outer_iter()).enumerate() {
            let (a, b) = crate::experiment::fttc::traction((&uf * m).view(), (&vf * m).view(), &substrate, l)
                .map_err(|e| anyhow!("dataset `{}` frame {}: {e}", p.dataset, k + 1))?;
            tx.push(a);
            ty.push(b);
        }
        let views = |g: &[Array2<f64>]| ndarray::stack(Axis(0), &g.iter().map(|a| a.view()).collect::<Vec<_>>());
        crate::npy::write_array(&ctx.out_file("tx.npy"), views(&tx)?.view())?;
        crate::npy::write_array(&ctx.out_file("ty.npy"), views(&ty)?.view())?;
        write_json(
            &ctx.out_file("fttc.json"),
            &json!({"dataset": p.dataset, "spacing_um": step * p.um_per_px, "young_pa": p.young_pa, "poisson": p.poisson,
                    "tikhonov_L": l, "units": {"traction": "Pa", "axes": "image convention (y down), as the PIV"}}),
        )
    }
}
