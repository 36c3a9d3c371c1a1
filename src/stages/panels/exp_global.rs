//! The global density against speed of a dataset (`global_density_speed` panels, fig. 1C): one
//! point per frame, binned by density, with the slope as a key number.

use super::{ExpParams, ExperimentKind};
use crate::analysis::{global, stats};
use crate::pipeline::RunCtx;
use crate::summary::PanelBody;
use anyhow::Result;

pub(super) struct GlobalDensity;

impl ExperimentKind for GlobalDensity {
    fn summarise(&self, _ctx: &RunCtx, p: &ExpParams, _dia: f64, flags: &mut Vec<String>) -> Result<PanelBody> {
        Ok({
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
        })
    }
}
