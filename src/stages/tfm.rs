//! The `bism` stage: stress maps of a dataset's traction frames by BISM
//! ([`crate::experiment::bism`]), for figure 3. Tractions come as the Fiji FTTC plugin's text
//! exports (one file per frame, `{k}` = 1..=frames) or as frames x rows x cols .npy pairs (Pa).
//! Output: `sxx.npy`, `syy.npy`, `sxy.npy` (frames x rows x cols, Pa um, tension > 0) and
//! `bism.json` with each frame's Lambda, R^2, conditioning and warnings.

use super::write_json;
use crate::config::BismCfg;
use crate::experiment::bism::{Bism, LambdaChoice};
use crate::pipeline::{RunCtx, Stage};
use anyhow::{anyhow, bail, Result};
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

/// Traction frames (tx, ty per frame) and the grid shape.
fn tractions(p: &BismParams) -> Result<(Vec<(Vec<f64>, Vec<f64>)>, usize, usize)> {
    if let Some(pat) = p.paths.get("traction_txt") {
        let mut out = Vec::new();
        let mut shape = None;
        for k in 1..=p.frames {
            let path = pat.replace("{k}", &k.to_string());
            let (tx, ty, r, c) = crate::experiment::read_pivlab_txt(Path::new(&path))?;
            match shape {
                None => shape = Some((r, c)),
                Some(s) if s != (r, c) => bail!("error in {path}: grid {r} x {c}, but frame 1 is {} x {}", s.0, s.1),
                _ => {}
            }
            out.push((tx, ty));
        }
        let (r, c) = shape.ok_or_else(|| anyhow!("dataset `{}`: units.frames is 0", p.dataset))?;
        Ok((out, r, c))
    } else if let (Some(fx), Some(fy)) = (p.paths.get("traction_tx"), p.paths.get("traction_ty")) {
        let (a, b) = (crate::npy::read(Path::new(fx))?, crate::npy::read(Path::new(fy))?);
        if a.shape.len() != 3 || a.shape != b.shape {
            bail!("error in {fy}: expected frames x rows x cols matching {fx} ({:?}), found {:?}", a.shape, b.shape);
        }
        let (nf, r, c) = (a.shape[0], a.shape[1], a.shape[2]);
        let n = r * c;
        Ok((
            (0..nf).map(|f| (a.data[f * n..(f + 1) * n].to_vec(), b.data[f * n..(f + 1) * n].to_vec())).collect(),
            r,
            c,
        ))
    } else {
        bail!("dataset `{}` has no `traction_txt` or `traction_tx` + `traction_ty` files", p.dataset)
    }
}

pub struct BismStage;

impl Stage for BismStage {
    fn id(&self) -> &'static str {
        "bism"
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
        let (frames, r, c) = tractions(&p)?;
        let solver = Bism::new(r, c, p.spacing_um, p.bism.free_edges)?;
        let res: Vec<_> = frames
            .par_iter()
            .enumerate()
            .map(|(k, (tx, ty))| {
                solver.infer(tx, ty, choice).map_err(|e| anyhow!("dataset `{}` frame {}: {e}", p.dataset, k + 1))
            })
            .collect::<Result<_>>()?;
        let n = r * c;
        let shape = [res.len(), r, c];
        for (name, get) in [
            ("sxx", (|s: &crate::experiment::bism::Stress| &s.sxx) as fn(&_) -> &Vec<f64>),
            ("syy", |s| &s.syy),
            ("sxy", |s| &s.sxy),
        ] {
            let mut all = Vec::with_capacity(res.len() * n);
            for s in &res {
                all.extend_from_slice(get(s));
            }
            crate::npy::write_f64(&ctx.out_file(&format!("{name}.npy")), &shape, &all)?;
        }
        write_json(
            &ctx.out_file("bism.json"),
            &json!({
                "dataset": p.dataset, "grid": [r, c], "spacing_um": p.spacing_um, "free_edges": p.bism.free_edges,
                "lambda_method": p.bism.lambda,
                "frames": res.iter().enumerate().map(|(k, s)| json!({
                    "frame": k + 1, "lambda": s.lambda, "r2": super::sig(s.r2, 8),
                    "condition_bound": super::sig(s.condition_bound, 3), "warnings": s.warnings,
                })).collect::<Vec<_>>(),
                "units": {"stress": "Pa um", "sign": "tension positive; pressure = -(sxx+syy)/2"},
            }),
        )
    }
}
