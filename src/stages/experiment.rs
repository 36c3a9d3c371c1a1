//! The `exp_panel` stage: one experimental panel (figures 1-3) computed from a dataset's files.
//! The files' sha256 are part of the params, so the cache key follows their content.

use super::analyses::wincorr_summary;
use super::sig;
use crate::analysis::{global, pressure, rdf, stats, wincorr as wc};
use crate::config::{ExperimentCfg, PanelKind, PressureCfg};
use crate::experiment::{read_edges, read_spots, read_trackmate_xml, CellFrame, WindowRdf};
use crate::pipeline::{RunCtx, Stage};
use anyhow::{anyhow, bail, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::PathBuf;

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExpParams {
    pub panel: String,
    pub kind: PanelKind,
    pub caption: String,
    pub preset: String,
    pub map: Option<String>,
    pub dataset: String,
    pub description: String,
    pub licence: String,
    /// role -> sha256 of the file's content (keyed)
    pub files: BTreeMap<String, String>,
    /// role -> where the file is (not keyed: see `keyed_params`)
    #[serde(rename = "_paths")]
    pub paths: BTreeMap<String, String>,
    pub units: BTreeMap<String, f64>,
    #[serde(rename = "analysis.experiment")]
    pub exp: ExperimentCfg,
    #[serde(rename = "analysis.pressure")]
    pub pressure: PressureCfg,
    #[serde(rename = "analysis.gr.r_excl")]
    pub r_excl: f64,
    /// Claims decided by this panel alone: their verdicts go into the panel's JSON (absent:
    /// an unchecked panel, whose key and output are what they were before).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub claims: BTreeMap<String, crate::config::Claim>,
}

impl ExpParams {
    fn unit(&self, k: &str) -> Result<f64> {
        self.units
            .get(k)
            .copied()
            .ok_or_else(|| anyhow!("dataset `{}` needs `units.{k}` for panel {}", self.dataset, self.panel))
    }
    fn file(&self, k: &str) -> Option<PathBuf> {
        self.paths.get(k).map(PathBuf::from)
    }
    fn frames(&self) -> Result<Vec<CellFrame>> {
        if let Some(p) = self.file("edges") {
            Ok(read_edges(&p)?)
        } else if let Some(p) = self.file("spots") {
            Ok(read_spots(&p, self.unit("um_per_px")?, self.unit("s_per_frame")?)?)
        } else if let Some(p) = self.file("trackmate_xml") {
            Ok(read_trackmate_xml(&p, self.unit("um_per_px")?, self.unit("s_per_frame")?)?)
        } else {
            bail!("dataset `{}` has no `edges`, `spots` or `trackmate_xml` file (panel {})", self.dataset, self.panel)
        }
    }
}

pub struct ExpPanel;

const NOT_PUBLIC: &str =
    "the paper's own MDCK movies are not public; this panel uses the public dataset named in `source`";

impl Stage for ExpPanel {
    fn id(&self) -> &'static str {
        crate::stages::StageId::ExpPanel.as_str()
    }
    fn version(&self) -> u32 {
        // 3: windows inside the field (analysis.experiment.edge_margin); 4: typed summaries
        // (crate::summary): stress maps carry the dataset's cell diameter; 5: units as printed
        // (µm/h, −(σxx + σyy)/2 in Pa·µm); 6: the global slope (fig. 1C) and r near 1 D
        // (fig. 2E) as key numbers
        6
    }
    fn describe(&self) -> &'static str {
        "an experimental panel (figures 1-3) from a dataset's files"
    }
    fn run(&self, ctx: &RunCtx) -> Result<()> {
        let p: ExpParams = ctx.params()?;
        let dia = p.unit("cell_diameter_um")?;
        let mut flags: Vec<String> = vec![NOT_PUBLIC.into()];
        use crate::summary::{NoKeys, PanelBody};
        let body = match p.kind {
            PanelKind::GlobalDensitySpeed => {
                let (w, h) = (p.unit("width_um")?, p.unit("height_um")?);
                let frames = p.frames()?;
                let pts: Vec<(f64, f64)> =
                    frames.iter().map(|f| (f.x.len() as f64 / (w * h) * 1e4, stats::mean(&f.speed))).collect();
                let bins = global::density_speed(&pts, p.exp.density_bins.min(pts.len()));
                if frames.len() < 10 {
                    flags.push(format!("only {} frames: each bin holds one or two frames", frames.len()));
                }
                // least-squares slope of the frames' mean speed on their density (fig. 1C's
                // "negative correlation" as one number; frames are not independent samples)
                let (mx, my) = (
                    stats::mean(&pts.iter().map(|p| p.0).collect::<Vec<_>>()),
                    stats::mean(&pts.iter().map(|p| p.1).collect::<Vec<_>>()),
                );
                let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
                let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
                let slope = (sxx > 0.0).then(|| sxy / sxx).filter(|v| v.is_finite());
                PanelBody::GlobalDensitySpeed {
                    key_numbers: crate::summary::GlobalKeys {
                        global_slope: crate::summary::KeyNumber::single(
                            slope,
                            "µm/h per cell per 100 x 100 um",
                            "least-squares slope of the frames' mean speed on their density",
                        ),
                    },
                    curves: crate::summary::GlobalCurves {
                        density: bins.iter().map(|b| b.density).collect(),
                        density_sd: bins.iter().map(|b| b.density_sd).collect(),
                        speed: bins.iter().map(|b| b.speed).collect(),
                        speed_sd: bins.iter().map(|b| b.speed_sd).collect(),
                        frames: bins.iter().map(|b| b.frames).collect(),
                        density_unit: "cells per 100 x 100 um".into(),
                        speed_unit: "µm/h".into(),
                    },
                }
            }
            PanelKind::ExpWincorr | PanelKind::CoarseMaps => {
                let (w, h) = (p.unit("width_um")?, p.unit("height_um")?);
                let grid_stats = p.file("grid_statistics").filter(|_| p.kind == PanelKind::CoarseMaps);
                let frames = if grid_stats.is_some() { vec![] } else { p.frames()? };
                if p.kind == PanelKind::CoarseMaps {
                    let (nx, ny, d, time_s, count, speed, rule) = if let Some(gp) = &grid_stats {
                        // the dataset's own squares: cell counts and |mean velocity|
                        let g = crate::experiment::read_grid_statistics(gp)?;
                        let f = &g[0];
                        let d = if f.nx > 1 { f.x[1] - f.x[0] } else { w };
                        flags.push(format!(
                            "maps from the dataset's grid statistics ({} x {} squares of {d:.1} um); speed = |mean velocity| of each square (the file holds no mean speed)",
                            f.nx, f.ny
                        ));
                        let sp: Vec<f64> = f.vx.iter().zip(&f.vy).map(|(a, b)| a.hypot(*b) * 3600.0).collect();
                        (
                            f.nx,
                            f.ny,
                            d,
                            f.time_s,
                            f.cell_number.clone(),
                            sp,
                            "the dataset's own squares, row 0 at the smallest y",
                        )
                    } else {
                        let d = p.exp.map_window * dia;
                        let m = p.exp.edge_margin * dia;
                        let (nx, ny) = (((w - 2.0 * m) / d).floor() as usize, ((h - 2.0 * m) / d).floor() as usize);
                        let f = &frames[0];
                        let (mut count, mut sp) = (vec![0.0f64; nx * ny], vec![0.0f64; nx * ny]);
                        for i in 0..f.x.len() {
                            let (x, y) = (f.x[i] - m, f.y[i] - m);
                            if x < 0.0 || y < 0.0 {
                                continue;
                            }
                            let (a, b) = ((x / d).floor() as usize, (y / d).floor() as usize);
                            if a < nx && b < ny {
                                count[b * nx + a] += 1.0;
                                sp[b * nx + a] += f.speed[i];
                            }
                        }
                        let speed: Vec<f64> =
                            (0..nx * ny).map(|k| if count[k] > 0.0 { sp[k] / count[k] } else { f64::NAN }).collect();
                        (
                            nx,
                            ny,
                            d,
                            f.time_s,
                            count,
                            speed,
                            "windows tile the field inside analysis.experiment.edge_margin of its edges (cells cut by the image border are missing there); the remainder strip is dropped",
                        )
                    };
                    let occupied: Vec<usize> =
                        (0..nx * ny).filter(|&k| count[k] > 0.0 && speed[k].is_finite()).collect();
                    let rank = |v: &[f64]| {
                        let vals: Vec<f64> = occupied.iter().map(|&k| v[k]).collect();
                        let r = wc::percentile_ranks(&vals);
                        let mut out = vec![f64::NAN; nx * ny];
                        for (j, &k) in occupied.iter().enumerate() {
                            out[k] = r[j];
                        }
                        out
                    };
                    let dens: Vec<f64> = count.iter().map(|&c| if c > 0.0 { c } else { f64::NAN }).collect();
                    let which = p.map.clone().unwrap_or_default();
                    let (field, unit) = match which.as_str() {
                        "density" => (dens.clone(), "cells per window"),
                        "speed" => (speed.clone(), "mean speed (µm/h)"),
                        "density_percentile" => (rank(&dens), "density percentile"),
                        _ => (rank(&speed), "speed percentile"),
                    };
                    PanelBody::CoarseMaps {
                        key_numbers: NoKeys {},
                        curves: crate::summary::CoarseCurves {
                            nx,
                            ny,
                            window_um: d,
                            window_d: d / dia,
                            time_s,
                            map: which,
                            unit: unit.into(),
                            field: field.iter().map(|v| sig(*v, 6)).collect(),
                            rule: rule.into(),
                        },
                    }
                } else {
                    // r(d) per frame (frames stand in for replicates: one public dataset)
                    let mut per_frame: Vec<Vec<wc::WinCorr>> = Vec::new();
                    for f in &frames {
                        let mut row = Vec::new();
                        let m = p.exp.edge_margin * dia;
                        for &dd in &p.exp.windows {
                            let d = dd * dia;
                            let (nx, ny) = (((w - 2.0 * m) / d).floor(), ((h - 2.0 * m) / d).floor());
                            // only windows inside the imaged field: cells cut by the image border
                            // are missing within about a cell of it, so the tiling starts at the
                            // margin
                            let keep: Vec<usize> = (0..f.x.len())
                                .filter(|&i| {
                                    let (x, y) = (f.x[i] - m, f.y[i] - m);
                                    x >= 0.0 && y >= 0.0 && x < nx * d && y < ny * d
                                })
                                .collect();
                            let (x, y, s): (Vec<f64>, Vec<f64>, Vec<f64>) = (
                                keep.iter().map(|&i| f.x[i] - m).collect(),
                                keep.iter().map(|&i| f.y[i] - m).collect(),
                                keep.iter().map(|&i| f.speed[i]).collect(),
                            );
                            row.push(wc::wincorr_shaped(
                                &[wc::Frame { x: &x, y: &y, speed: &s }],
                                nx * d,
                                ny * d,
                                d,
                                p.exp.window_shape,
                            ));
                        }
                        per_frame.push(row);
                    }
                    let sums: Vec<_> = per_frame.iter().map(|r| wincorr_summary(r, dia, 16, 1)).collect();
                    let d = sums[0].d.clone();
                    let rs: Vec<Vec<f64>> =
                        sums.iter().map(|s| s.r.iter().map(|v| v.unwrap_or(f64::NAN)).collect()).collect();
                    let m: Vec<f64> =
                        (0..d.len()).map(|i| stats::mean(&rs.iter().map(|r| r[i]).collect::<Vec<_>>())).collect();
                    let e: Vec<f64> =
                        (0..d.len()).map(|i| stats::sem(&rs.iter().map(|r| r[i]).collect::<Vec<_>>())).collect();
                    let ok: Vec<bool> = sums[0].too_few_windows.iter().map(|x| !x).collect();
                    let (dd, rr): (Vec<f64>, Vec<f64>) =
                        d.iter().zip(&m).zip(&ok).filter(|x| *x.1).map(|x| (*x.0 .0, *x.0 .1)).unzip();
                    let cross = wc::crossover(&dd, &rr);
                    let per: Vec<Option<f64>> = sums.iter().map(|s| s.crossover_d).collect();
                    let all: Vec<f64> = per.iter().flatten().copied().collect();
                    flags.push(format!("uncertainties are SEM over {} frame intervals of one dataset, not over independent experiments", frames.len()));
                    PanelBody::ExpWincorr {
                        key_numbers: crate::summary::WincorrKeys {
                            crossover_d: {
                                let err =
                                    if all.len() == per.len() && all.len() > 1 { Some(stats::sem(&all)) } else { None };
                                crate::summary::KeyNumber {
                                    err,
                                    interval: if err.is_some() {
                                        "SEM over frame intervals".into()
                                    } else {
                                        String::new()
                                    },
                                    per_replicate: per,
                                    ..crate::summary::KeyNumber::single(
                                        cross,
                                        "cell diameters",
                                        "sign change + -> - of the frame-mean r(d); null = none in range",
                                    )
                                }
                            },
                            r_small: None,
                            r_large: None,
                            r_1d: (0..d.len())
                                .filter(|&i| ok[i])
                                .min_by(|&a, &b| (d[a] - 1.0).abs().total_cmp(&(d[b] - 1.0).abs()))
                                .map(|i| crate::summary::KeyNumber {
                                    err: e[i].is_finite().then_some(e[i]),
                                    interval: "SEM over frame intervals".into(),
                                    ..crate::summary::KeyNumber::single(
                                        m[i].is_finite().then_some(m[i]),
                                        "Pearson r of percentile ranks",
                                        &format!("frame-mean r at the trusted window nearest 1 D ({} D)", d[i]),
                                    )
                                }),
                        },
                        curves: crate::summary::WincorrCurves {
                            d: d.clone(),
                            r: m,
                            r_sem: e,
                            enough_windows: ok,
                            n_windows: sums[0].n_windows.clone(),
                            by_start: None,
                        },
                    }
                }
            }
            PanelKind::BismPressureMap | PanelKind::ExpGr => {
                let (pres, sp) = if let Ok(dir) = ctx.input("stress") {
                    let (xx, yy) =
                        (crate::npy::read_stack(&dir.join("sxx.npy"))?, crate::npy::read_stack(&dir.join("syy.npy"))?);
                    let info: super::tfm::BismInfo = super::read_json(&dir.join("bism.json"))?;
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
                    let path = p
                        .file("stress_iso")
                        .ok_or_else(|| anyhow!("dataset `{}` has no `stress_iso` file", p.dataset))?;
                    // stress_iso = (sxx + syy) / 2, tension > 0
                    (crate::npy::read_stack(&path)?.mapv(|v| -v), p.unit("spacing_um")?)
                };
                let (_, ny, nx) = pres.dim();
                if p.kind == PanelKind::BismPressureMap {
                    let f0 =
                        pres.outer_iter().next().ok_or_else(|| anyhow!("dataset `{}`: no stress frame", p.dataset))?;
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
                    let pooled = |value: Option<f64>, note: &str| {
                        crate::summary::KeyNumber::single(value, "cell diameters", note)
                    };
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
            }
            k => bail!("panel kind {k:?} is not an experimental panel"),
        };
        let source = crate::summary::Source::Experiment(crate::summary::ExperimentSource {
            dataset: p.dataset.clone(),
            description: p.description.clone(),
            licence: p.licence.clone(),
            files: p.files.iter().map(|(k, h)| (k.clone(), crate::summary::FileHash { sha256: h.clone() })).collect(),
        });
        let mut out = super::panel_file::PanelFile {
            panel: p.panel.clone(),
            preset: p.preset.clone(),
            caption: p.caption.clone(),
            source,
            body,
            flags,
            replicates: None,
            verdicts: None,
            colour_limits: None,
        };
        if !p.claims.is_empty() {
            let view = out.view();
            out.verdicts = Some(crate::stages::claims::evaluate_all(&p.claims, &|name: &str| {
                (name == p.panel).then(|| view.clone())
            }));
        }
        out.write(&ctx.out_file("panel.json"))
    }
}
