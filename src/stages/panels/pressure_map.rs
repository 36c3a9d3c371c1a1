//! The pressure field of one run (`pressure_map` panels): the last snapshot's range (the render
//! stage paints the field).

use super::{PerRun, SimulationKind, Summarising};
use crate::pipeline::role::Port;
use crate::stages::sig;
use crate::summary::{NoKeys, PanelBody, PressureMapCurves};
use anyhow::Result;

pub(super) struct PressureMap;

impl SimulationKind for PressureMap {
    fn per_run(&self) -> Option<PerRun> {
        None
    }
    fn replicated(&self) -> bool {
        false
    }
    fn summarise(&self, cx: &Summarising, _flags: &mut Vec<String>) -> Result<PanelBody> {
        let ctx = cx.ctx;
        Ok({
            let dir = ctx.input(Port::Traj)?;
            let t = crate::stages::simulate::read_field_times(dir)?;
            let fields = crate::stages::analyses::painted_fields(dir, crate::config::PressureField::Osm, &t)?;
            let l = fields.dim().1;
            let last = fields.outer_iter().last().ok_or_else(|| anyhow::anyhow!("no field snapshot"))?;
            let (lo, hi) = last.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, &v| (a.0.min(v), a.1.max(v)));
            PanelBody::PressureMap {
                key_numbers: NoKeys {},
                curves: PressureMapCurves {
                    box_size: l,
                    time: t.last().copied(),
                    p_min: sig(lo, 6),
                    p_max: sig(hi, 6),
                    field: "P_osm".into(),
                },
            }
        })
    }
}
