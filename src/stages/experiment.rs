//! The `exp_panel` stage: one experimental panel (figures 1-3) computed from a dataset's files.
//! The files' sha256 are part of the params, so the cache key follows their content.

use super::panels::experiment_kind;
pub use super::panels::ExpParams;
use crate::pipeline::{RunCtx, Stage};
use anyhow::{anyhow, Result};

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
        // (fig. 2E) as key numbers; 8: a Near claim's paper value names its tolerance; 9: and
        // its unit; 10: verdicts under their rules' calibration, runs counted per panel
        10
    }
    fn describe(&self) -> &'static str {
        "an experimental panel (figures 1-3) from a dataset's files"
    }
    fn run(&self, ctx: &RunCtx) -> Result<()> {
        let p: ExpParams = ctx.params()?;
        let dia = p.unit("cell_diameter_um")?;
        let mut flags: Vec<String> = vec![NOT_PUBLIC.into()];
        let kind =
            experiment_kind(p.kind).ok_or_else(|| anyhow!("panel kind {:?} is not an experimental panel", p.kind))?;
        let body = kind.summarise(ctx, &p, dia, &mut flags)?;
        let source = crate::summary::Source::Experiment(crate::summary::ExperimentSource {
            dataset: p.dataset.clone(),
            label: p.label.clone(),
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
            let mut rows =
                crate::claims::evaluate_all(&p.claims, &|name: &str| (name == p.panel).then(|| view.clone()));
            super::calibration::CalibrationFile::of_input(ctx)?.apply(&mut rows);
            out.verdicts = Some(rows);
        }
        out.write(&ctx.out_file("panel.json"))
    }
}
