//! An experimental panel's nodes: one `exp_panel` node keyed by its data files' sha256 (not
//! their location), and for the stress panels the dataset's BISM chain (PIV and FTTC first
//! where the dataset gives bead images).

use super::{own_claims, Ctx, Summary};
use crate::config::{Panel, PanelKind};
use crate::pipeline::role::Port;
use crate::pipeline::Graph;
use crate::stages::experiment::ExpParams;
use crate::stages::StageId;
use anyhow::Result;
use serde_json::to_value;
use std::collections::BTreeMap;

/// The panel's summary node and its render's inputs, or why the panel cannot be built here
/// (no dataset, a file that cannot be read, a unit the files need).
pub(super) fn panel(x: &Ctx, g: &mut Graph, name: &String, p: &Panel) -> Result<std::result::Result<Summary, String>> {
    let (loaded, c) = (x.loaded, x.c);
    // data files' hashes are remembered beside the cache (re-hashed when a file changes)
    let memo = loaded.resolve(&c.cache_dir).join("file-hashes");
    let ds_name = p.dataset.clone().unwrap_or_default();
    let Some(ds) = c.datasets.get(&ds_name) else {
        return Ok(Err(format!("panel names no dataset (`panels.{name}.dataset`)")));
    };
    let mut files = BTreeMap::new();
    let mut paths = BTreeMap::new();
    let mut missing = None;
    let frames = ds.units.get("frames").copied().unwrap_or(0.0) as usize;
    for (role, f) in &ds.files {
        let path = loaded.resolve(f);
        // `{k}` runs over frames 1..=units.frames; the hash covers every frame's file
        let hashed = if f.contains('{') {
            if frames == 0 {
                missing = Some(format!("dataset `{ds_name}`: file `{f}` ({role}) has `{{k}}` but no `units.frames`"));
                break;
            }
            (1..=frames)
                .map(|k| {
                    let pk = crate::experiment::frame_path(&path.display().to_string(), k)
                        .map(std::path::PathBuf::from)
                        .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidInput, e.to_string()))?;
                    crate::pipeline::hash::sha256_file_memo(&pk, Some(&memo))
                        .map(|h| h.0)
                        .map_err(|e| std::io::Error::new(e.kind(), format!("{}: {e}", pk.display())))
                })
                .collect::<std::io::Result<Vec<String>>>()
                .map(|hs| (crate::pipeline::hash::sha256_hex(hs.join("\n").as_bytes()), 0))
        } else {
            crate::pipeline::hash::sha256_file_memo(&path, Some(&memo))
        };
        match hashed {
            Ok((h, _)) => {
                files.insert(role.clone(), h);
                paths.insert(role.clone(), path.display().to_string());
            }
            Err(e) => {
                missing = Some(format!("dataset `{ds_name}`: file `{}` ({role}) cannot be read: {e}", path.display()))
            }
        }
    }
    if let Some(m) = missing {
        return Ok(Err(m));
    }
    let ep = to_value(ExpParams {
        panel: name.clone(),
        kind: p.kind,
        caption: p.caption.clone(),
        preset: loaded.preset.clone(),
        map: p.map.clone(),
        dataset: ds_name.clone(),
        label: ds.label.clone().unwrap_or_else(|| ds_name.clone()),
        description: ds.description.clone(),
        licence: ds.licence.clone(),
        files: files.clone(),
        paths: paths.clone(),
        units: ds.units.clone(),
        exp: c.analysis.experiment.clone(),
        pressure: c.analysis.pressure.clone(),
        r_excl: c.analysis.gr.r_excl,
        claims: own_claims(c, name).map(|(k, v)| (k.clone(), v.clone())).collect(),
    })?;
    let beads = files.contains_key("bead_a") && files.contains_key("bead_b");
    let need = ["um_per_px", "young_pa", "poisson"];
    if beads && matches!(p.kind, PanelKind::BismPressureMap | PanelKind::ExpGr) {
        if let Some(k) = need.iter().find(|k| !ds.units.contains_key(**k)) {
            return Ok(Err(format!(
                "dataset `{ds_name}` has bead images but no `units.{k}` (bead images need {})",
                need.join(", ")
            )));
        }
    }
    let traction = beads || ["traction_txt", "traction_tx"].iter().any(|r| files.contains_key(*r));
    let mut inputs = vec![];
    if matches!(p.kind, PanelKind::BismPressureMap | PanelKind::ExpGr) && traction {
        let bname = StageId::Bism.node(&ds_name);
        let node = match g.find(&bname) {
            Some(i) => i,
            None => {
                let bp = to_value(crate::stages::tfm::BismParams {
                    dataset: ds_name.clone(),
                    files: files
                        .iter()
                        .filter(|(k, _)| k.starts_with("traction"))
                        .map(|(k, v)| (k.clone(), v.clone()))
                        .collect(),
                    paths: paths
                        .iter()
                        .filter(|(k, _)| k.starts_with("traction"))
                        .map(|(k, v)| (k.clone(), v.clone()))
                        .collect(),
                    frames,
                    spacing_um: ds.units.get("spacing_um").copied().unwrap_or(0.0),
                    bism: c.analysis.bism.clone(),
                })?;
                let mut bin = vec![];
                if beads {
                    let pick = |m: &BTreeMap<String, String>| -> BTreeMap<String, String> {
                        m.iter().filter(|(k, _)| k.starts_with("bead")).map(|(k, v)| (k.clone(), v.clone())).collect()
                    };
                    let pv = to_value(crate::stages::tfm::PivStackParams {
                        dataset: ds_name.clone(),
                        files: pick(&files),
                        paths: pick(&paths),
                        frames,
                        piv: c.analysis.piv.clone(),
                    })?;
                    let piv = g.add_stage(StageId::PivStack, &ds_name, pv, vec![])?;
                    let unit = |k: &str| ds.units.get(k).copied().unwrap_or(f64::NAN);
                    let fv = to_value(crate::stages::tfm::FttcStackParams {
                        dataset: ds_name.clone(),
                        um_per_px: unit("um_per_px"),
                        young_pa: unit("young_pa"),
                        poisson: unit("poisson"),
                        fttc: c.analysis.fttc.clone(),
                    })?;
                    let ft = g.add_stage(StageId::FttcStack, &ds_name, fv, vec![(Port::Piv.to_string(), piv)])?;
                    bin.push((Port::Traction.to_string(), ft));
                }
                g.add(bname, StageId::Bism.as_str(), bp, bin)?
            }
        };
        inputs.push((Port::Stress.to_string(), node));
    }
    inputs.push((Port::Calibration.to_string(), x.calibration));
    let summary = g.add_stage(StageId::ExpPanel, &name, ep, inputs)?;
    Ok(Ok((summary, vec![(Port::Summary.to_string(), summary)])))
}
