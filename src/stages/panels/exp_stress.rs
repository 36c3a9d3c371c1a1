//! A dataset's pressure field from its monolayer stress (`bism_pressure_map` and `exp_gr` panels,
//! fig. 3): BISM from its tractions or its own isotropic stress, as a map or as g(r) of high-
//! and low-pressure windows.

use super::{ExpParams, ExperimentKind};
use crate::analysis::{pressure, rdf};
use crate::config::PanelKind;
use crate::experiment::WindowRdf;
use crate::pipeline::role::Port;
use crate::pipeline::RunCtx;
use crate::stages::sig;
use crate::summary::NoKeys;
use crate::summary::PanelBody;
use anyhow::Result;
use anyhow::{anyhow, bail};

pub(super) struct Stress;

impl ExperimentKind for Stress {
    fn summarise(&self, ctx: &RunCtx, p: &ExpParams, dia: f64, flags: &mut Vec<String>) -> Result<PanelBody> {
        Ok({
            let (pres, sp) = if let Ok(dir) = ctx.input(Port::Stress) {
                let (xx, yy) =
                    (crate::npy::read_stack(&dir.join("sxx.npy"))?, crate::npy::read_stack(&dir.join("syy.npy"))?);
                let info: crate::stages::tfm::BismInfo = crate::stages::read_json(&dir.join("bism.json"))?;
                let r2: Vec<f64> = info.frames.iter().map(|f| f.r2).filter(|x| !x.is_nan()).collect();
                flags.push(format!(
                    "stress by BISM (Lambda {}, free edges {}) from the dataset's tractions; R^2 of the traction fit {:.4} to {:.4}",
                    info.lambda_method,
                    info.free_edges,
                    r2.iter().copied().fold(f64::INFINITY, f64::min),
                    r2.iter().copied().fold(f64::NEG_INFINITY, f64::max)
                ));
                for f in &info.frames {
                    for w in &f.warnings {
                        flags.push(format!("BISM frame {}: {w}", f.frame));
                    }
                }
                // BISM: tension > 0, so pressure = -(sxx + syy) / 2
                if xx.dim() != yy.dim() {
                    bail!("BISM stage output: sxx is {:?}, syy {:?} (frames x rows x cols)", xx.dim(), yy.dim());
                }
                let pres = ndarray::Zip::from(&xx).and(&yy).map_collect(|a, b| -(a + b) / 2.0);
                let sp = info.spacing_um;
                (pres, sp)
            } else {
                let path =
                    p.file("stress_iso").ok_or_else(|| anyhow!("dataset `{}` has no `stress_iso` file", p.dataset))?;
                // stress_iso = (sxx + syy) / 2, tension > 0
                (crate::npy::read_stack(&path)?.mapv(|v| -v), p.unit("spacing_um")?)
            };
            let (_, ny, nx) = pres.dim();
            if p.kind == PanelKind::BismPressureMap {
                let f0 = pres.outer_iter().next().ok_or_else(|| anyhow!("dataset `{}`: no stress frame", p.dataset))?;
                PanelBody::BismPressureMap {
                    key_numbers: NoKeys {},
                    curves: crate::summary::StressMapCurves {
                        nx,
                        ny,
                        spacing_um: sp,
                        frame: 0,
                        unit: "pressure −(σxx + σyy)/2 (Pa·µm)".into(),
                        field: f0.iter().map(|v| sig(*v, 6)).collect(),
                        cell_diameter_um: dia,
                    },
                }
            } else {
                flags.push(format!("no segmented cell centres in the traction data: g(r) of high/low-pressure stress nodes ({sp} um grid), normalised by the all-node histogram"));
                let mut g = WindowRdf::new(p.exp.gr_r_max * dia, p.exp.gr_dr * dia);
                for v in pres.outer_iter() {
                    let (pts, vals): (Vec<(f64, f64)>, Vec<f64>) = v
                        .indexed_iter()
                        .filter(|(_, p)| p.is_finite())
                        .map(|((r, c), &p)| ((c as f64 * sp, r as f64 * sp), p))
                        .unzip();
                    let lab = pressure::labels(&vals, p.pressure.high_fraction, p.pressure.low_fraction);
                    g.add(&pts, &lab);
                }
                let rc: Vec<f64> = (0..g.all.len()).map(|i| (i as f64 + 0.5) * p.exp.gr_dr).collect();
                let hl = g.g(&g.hl, g.p_hl);
                let seg = rdf::segregation_length(&rc, &hl, p.exp.gr_dr, p.r_excl);
                let pooled =
                    |value: Option<f64>, note: &str| crate::summary::KeyNumber::single(value, "cell diameters", note);
                PanelBody::ExpGr {
                    key_numbers: crate::summary::GrKeys {
                        segregation_length: pooled(
                            seg.map(|s| s.1),
                            "first upward crossing of g_cross through 1 beyond r_excl; 15 frames pooled",
                        ),
                        g_cross_max_r: pooled(
                            rdf::max_position(&rc, &hl, p.exp.gr_dr, p.r_excl),
                            "maximum of g_cross beyond r_excl",
                        ),
                    },
                    curves: crate::summary::GrCurves {
                        r: rc,
                        g_all: vec![],
                        g_hh: g.g(&g.hh, g.p_hh),
                        g_hh_sem: vec![],
                        g_ll: g.g(&g.ll, g.p_ll),
                        g_hl: hl,
                        g_ll_sem: vec![],
                        g_hl_sem: vec![],
                        by_start: None,
                    },
                }
            }
        })
    }
}
