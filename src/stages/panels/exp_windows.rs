//! A dataset's windowed density and speed (`exp_wincorr` and `coarse_maps` panels, figs. 1-2):
//! r(d) over window sizes, or one window size's coarse maps (from the tracks or the dataset's
//! own grid statistics).

use super::{ExpParams, ExperimentKind};
use crate::analysis::{stats, wincorr as wc};
use crate::config::PanelKind;
use crate::pipeline::RunCtx;
use crate::stages::analyses::wincorr_summary;
use crate::stages::sig;
use crate::summary::NoKeys;
use crate::summary::PanelBody;
use anyhow::Result;

pub(super) struct Windows;

impl ExperimentKind for Windows {
    fn summarise(&self, _ctx: &RunCtx, p: &ExpParams, dia: f64, flags: &mut Vec<String>) -> Result<PanelBody> {
        Ok({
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
                let occupied: Vec<usize> = (0..nx * ny).filter(|&k| count[k] > 0.0 && speed[k].is_finite()).collect();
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
                flags.push(format!(
                    "uncertainties are SEM over {} frame intervals of one dataset, not over independent experiments",
                    frames.len()
                ));
                PanelBody::ExpWincorr {
                    key_numbers: crate::summary::WincorrKeys {
                        crossover_d: {
                            let err =
                                if all.len() == per.len() && all.len() > 1 { Some(stats::sem(&all)) } else { None };
                            crate::summary::KeyNumber {
                                err,
                                interval: if err.is_some() { "SEM over frame intervals".into() } else { String::new() },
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
        })
    }
}
