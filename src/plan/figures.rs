//! A panel's `render` node, and a figure's `composite` node over its lettered panels.

use super::{own_claims, Ctx, Summary};
use crate::pipeline::role::Port;
use crate::pipeline::{Graph, NodeIx};
use crate::stages::panel::RenderParams;
use crate::stages::StageId;
use anyhow::Result;
use serde_json::to_value;
use std::collections::BTreeMap;

/// One render node per panel, once every summary exists (a panel may be drawn over
/// another's): panel -> its render node.
pub(super) fn renders(
    x: &Ctx,
    g: &mut Graph,
    summaries: &BTreeMap<String, Summary>,
) -> Result<BTreeMap<String, NodeIx>> {
    let c = x.c;
    let mut panels = BTreeMap::new();
    for (name, (_, mut rin)) in summaries.clone() {
        let p = &c.panels[&name];
        // (a compared panel whose data set is missing is left out)
        let compare = p.compare.as_ref().and_then(|o| summaries.get(o).map(|s| (o.clone(), s.0)));
        if let Some((_, ix)) = &compare {
            rin.push((Port::CompareSummary.to_string(), *ix));
        }
        let rp = to_value(RenderParams {
            panel: name.clone(),
            kind: p.kind,
            paper: crate::summary::paper_bands(&name, &c.claims),
            compare: compare.map(|c| c.0),
            symbols: own_claims(c, &name).map(|(k, cl)| (k.clone(), cl.statistic.mark_symbol())).collect(),
            untestable: own_claims(c, &name).filter_map(|(k, cl)| Some((k.clone(), c.box_cannot_test(cl)?))).collect(),
        })?;
        let r = g.add_stage(StageId::Render, &name, rp, rin)?;
        g.add_target(name.clone(), vec![r]);
        panels.insert(name.clone(), r);
    }
    Ok(panels)
}

/// The composite figures `fig1` .. `fig5` from their panels' summaries, lettered: figure ->
/// its composite node.
pub(super) fn composites(
    x: &Ctx,
    g: &mut Graph,
    panels: &BTreeMap<String, NodeIx>,
) -> Result<BTreeMap<String, NodeIx>> {
    let (loaded, c) = (x.loaded, x.c);
    let mut composites = BTreeMap::new();
    let mut figs: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for name in panels.keys() {
        let b = name.as_bytes();
        if name.len() == 5 && name.starts_with("fig") && b[3].is_ascii_digit() && b[4].is_ascii_lowercase() {
            figs.entry(name[..4].to_string()).or_default().push(name.clone());
        }
    }
    for (fig, names) in figs {
        let mut entries = Vec::new();
        let mut inputs = Vec::new();
        for name in &names {
            let r = panels[name];
            let letter = name[4..].to_string();
            let rp: RenderParams = serde_json::from_value(g.nodes[r].params.clone())?;
            for (role, ix) in g.nodes[r].inputs.clone() {
                inputs.push((format!("{letter}/{role}"), ix));
            }
            entries.push(crate::stages::panel::CompositeEntry {
                letter,
                render: rp,
                caption: c.panels[name].caption.clone(),
            });
        }
        let cp = to_value(crate::stages::panel::CompositeParams {
            figure: fig.clone(),
            preset: loaded.preset.clone(),
            panels: entries,
            across: crate::stages::panel::CompositeParams::across_of(&c.claims, &names),
            elsewhere: crate::stages::panel::CompositeParams::elsewhere_of(&c.claims, &names),
        })?;
        inputs.push((Port::Calibration.to_string(), x.calibration));
        let node = g.add_stage(StageId::Composite, &fig, cp, inputs)?;
        composites.insert(fig, node);
    }
    Ok(composites)
}
