//! paper.toml (validated) -> the stage graph and its targets.
//!
//! Per simulation panel: one `simulate` node per seed (shared between panels with the same
//! run), the per-seed analyses the panel needs, a `panel` node that combines the replicates
//! and a `render` node. Targets: every panel (`fig4b`), every figure (`fig4` = its panels),
//! `all`. Panels that cannot be built here (an experimental panel that names no dataset, or
//! whose files cannot be read) are listed with the reason instead of failing the whole build. Experimental panels: one `exp_panel` node
//! (keyed by its files' sha256, not their location) and a `render` node.

use crate::config::{is_panel_of, Loaded, PanelKind, StudyParam};
use crate::model::run::{RunNumerics, RunSpec};
use crate::model::Physics;
use crate::pipeline::role::{Port, Replicate, Role};
use crate::pipeline::{Graph, NodeIx};
use crate::stages::analyses::{GrParams, PressureParams, SqParams, WincorrParams};
use crate::stages::experiment::ExpParams;
use crate::stages::panel::{PanelParams, RenderParams};
use crate::stages::stationarity::StationarityParams;
use crate::stages::study::StudyParams;
use crate::stages::StageId;
use anyhow::Result;
use serde_json::to_value;
use std::collections::BTreeMap;

/// The graph of a configuration, with the panels it could not plan.
pub struct Plan {
    pub graph: Graph,
    /// panel -> its render node
    pub panels: BTreeMap<String, NodeIx>,
    /// figure (`fig4`) -> its composite node (part of `all` and of the figure's target)
    pub composites: BTreeMap<String, NodeIx>,
    /// study target (`study-dt`) -> its render node; not part of `all`
    pub studies: BTreeMap<String, NodeIx>,
    /// panel -> why it is not available
    pub unavailable: BTreeMap<String, String>,
}

/// The run of one seed with these numerics (cells from the packing fraction), from the
/// primary start (`numerics.starts[0]`).
pub fn run_spec(physics: Physics, n: &crate::config::Numerics, seed: u64) -> RunSpec {
    run_spec_from(physics, n, seed, n.starts[0])
}

/// The run of one seed from a given start.
pub fn run_spec_from(
    physics: Physics,
    n: &crate::config::Numerics,
    seed: u64,
    init: crate::model::init::Placement,
) -> RunSpec {
    RunSpec {
        model: physics,
        numerics: RunNumerics {
            box_size: n.box_size,
            cells: n.n_cells(physics.radius),
            dt: n.dt,
            margin: n.margin,
            relax: n.relax,
            t_end: n.t_end,
            sample_every: n.sample_every,
            field_every: n.field_every,
            init_radius: INIT_RADIUS,
            init,
            spectrum: spectrum_of(physics, n, init),
        },
        seed,
    }
}

/// A matched start's spectrum from `[matched]` (q_ref from per-diameter to per-node units).
pub fn spectrum_of(
    physics: Physics,
    n: &crate::config::Numerics,
    init: crate::model::init::Placement,
) -> Option<crate::model::init::Spectrum> {
    use crate::model::init::Placement;
    let m = n.matched.as_ref().filter(|_| init.is_matched())?;
    let d = if init == Placement::MatchedBelow { m.below } else { m.above };
    Some(crate::model::init::Spectrum {
        s_ref: d.s_ref,
        q_ref: m.q_ref_per_d / (2.0 * physics.radius),
        exponent: d.exponent,
    })
}

/// Initial disk radius, as a fraction of R (MODEL.md: "small disks").
const INIT_RADIUS: f64 = 0.5;

impl Plan {
    /// Target names -> render nodes; `all`, `figN` and panel names.
    pub fn resolve(&self, target: &str) -> Result<Vec<(String, NodeIx)>> {
        if target == "all" {
            return Ok(self.panels.iter().chain(&self.composites).map(|(k, v)| (k.clone(), *v)).collect());
        }
        if let Some(&n) = self.panels.get(target).or_else(|| self.studies.get(target)) {
            return Ok(vec![(target.to_string(), n)]);
        }
        if let Some(why) = self.unavailable.get(target) {
            anyhow::bail!("target `{target}` is not available: {why}");
        }
        let mut fig: Vec<(String, NodeIx)> =
            self.panels.iter().filter(|(k, _)| is_panel_of(k, target)).map(|(k, v)| (k.clone(), *v)).collect();
        if let Some(&c) = self.composites.get(target) {
            fig.push((target.to_string(), c));
        }
        let missing: Vec<&String> = self.unavailable.keys().filter(|k| is_panel_of(k, target)).collect();
        if fig.is_empty() && missing.is_empty() {
            anyhow::bail!(
                "unknown target `{target}`: expected `all`, a figure (fig1 .. fig5), a panel ({}) or a study ({})",
                self.panels.keys().chain(self.unavailable.keys()).cloned().collect::<Vec<_>>().join(", "),
                self.studies.keys().cloned().collect::<Vec<_>>().join(", ")
            );
        }
        Ok(fig)
    }

    /// Panels of a target that are unavailable, with reasons.
    pub fn unavailable_in(&self, target: &str) -> Vec<(String, String)> {
        self.unavailable
            .iter()
            .filter(|(k, _)| target == "all" || is_panel_of(k, target) || k.as_str() == target)
            .map(|(k, v)| (k.clone(), v.clone()))
            .collect()
    }
}

/// The claims a panel decides alone (their verdicts go into its summary and onto its figure).
fn own_claims<'a>(
    c: &'a crate::config::Config,
    panel: &'a str,
) -> impl Iterator<Item = (&'a String, &'a crate::config::Claim)> + 'a {
    c.claims.iter().filter(move |(_, cl)| cl.panels() == [panel])
}

/// What a simulation panel takes from each of its runs besides the run's stationary part:
/// the table from panel kind to per-run stages (the panel stage of the kind combines them,
/// `figures::plot_of` draws the kind). `None` for a pressure map, which shows one frame of the
/// first run.
#[derive(Debug, Clone, Copy, PartialEq)]
enum PerRun {
    /// pressure, then g(r) of its high/low cells
    Gr,
    /// r(d)
    Wincorr,
    /// S(q), one run per box of the panel's `sizes`
    Sq,
    /// nothing more: the drift panel reads the stationarity stages alone
    Stationary,
}

impl PerRun {
    fn of(kind: PanelKind) -> Option<PerRun> {
        match kind {
            PanelKind::Gr => Some(PerRun::Gr),
            PanelKind::Wincorr => Some(PerRun::Wincorr),
            PanelKind::Sq => Some(PerRun::Sq),
            PanelKind::Drift => Some(PerRun::Stationary),
            _ => None,
        }
    }
}

/// The per-run analysis stages with their parameters (one slice of the configuration each).
struct RunChain {
    pressure: serde_json::Value,
    gr: serde_json::Value,
    wincorr: serde_json::Value,
    sq: serde_json::Value,
}

impl RunChain {
    fn of(c: &crate::config::Config) -> Result<RunChain> {
        Ok(RunChain {
            pressure: to_value(PressureParams { pressure: c.analysis.pressure.clone() })?,
            gr: to_value(GrParams { gr: c.analysis.gr.clone(), radius: c.model.radius })?,
            wincorr: to_value(WincorrParams { wincorr: c.analysis.wincorr.clone(), radius: c.model.radius })?,
            sq: to_value(SqParams {
                sq: c.analysis.sq.clone(),
                field: c.analysis.pressure.field,
                radius: c.model.radius,
            })?,
        })
    }

    /// The node of analysis `a` of run `tn` (trajectory `t`, stationary part `st`); `None`
    /// where `a` needs nothing beyond the stationary part.
    fn analysis(&self, g: &mut Graph, a: PerRun, tn: &str, t: NodeIx, st: NodeIx) -> Result<Option<NodeIx>> {
        let both = vec![(Port::Traj.to_string(), t), (Port::Stationary.to_string(), st)];
        Ok(Some(match a {
            PerRun::Gr => {
                let pr =
                    g.add_stage(StageId::Pressure, &tn, self.pressure.clone(), vec![(Port::Traj.to_string(), t)])?;
                let mut inputs = both;
                inputs.push((Port::Pressure.to_string(), pr));
                g.add_stage(StageId::Gr, &tn, self.gr.clone(), inputs)?
            }
            PerRun::Wincorr => g.add_stage(StageId::Wincorr, &tn, self.wincorr.clone(), both)?,
            PerRun::Sq => g.add_stage(StageId::Sq, &tn, self.sq.clone(), both)?,
            PerRun::Stationary => return Ok(None),
        }))
    }
}

pub fn plan(loaded: &Loaded) -> Result<Plan> {
    let c = &loaded.config;
    let stp = to_value(StationarityParams {
        stationarity: c.analysis.stationarity.clone(),
        pressure: c.analysis.pressure.clone(),
        gr: c.analysis.gr.clone(),
        radius: c.model.radius,
    })?;
    // the per-run analyses, shared by panels and sweeps
    let chain = RunChain::of(c)?;
    // data files' hashes are remembered beside the cache (re-hashed when a file changes)
    let memo = loaded.resolve(&c.cache_dir).join("file-hashes");
    let mut g = Graph::new();
    let mut panels = BTreeMap::new();
    // panel -> its summary node and the render node's inputs
    let mut summaries: BTreeMap<String, (NodeIx, Vec<(String, NodeIx)>)> = BTreeMap::new();
    let mut unavailable = BTreeMap::new();
    for (name, p) in &c.panels {
        let sim = p.kind.is_simulation();
        if !sim {
            let ds_name = p.dataset.clone().unwrap_or_default();
            let Some(ds) = c.datasets.get(&ds_name) else {
                unavailable.insert(name.clone(), format!("panel names no dataset (`panels.{name}.dataset`)"));
                continue;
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
                        missing =
                            Some(format!("dataset `{ds_name}`: file `{f}` ({role}) has `{{k}}` but no `units.frames`"));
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
                        missing =
                            Some(format!("dataset `{ds_name}`: file `{}` ({role}) cannot be read: {e}", path.display()))
                    }
                }
            }
            if let Some(m) = missing {
                unavailable.insert(name.clone(), m);
                continue;
            }
            let ep = to_value(ExpParams {
                panel: name.clone(),
                kind: p.kind,
                caption: p.caption.clone(),
                preset: loaded.preset.clone(),
                map: p.map.clone(),
                dataset: ds_name.clone(),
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
                    unavailable.insert(
                        name.clone(),
                        format!(
                            "dataset `{ds_name}` has bead images but no `units.{k}` (bead images need {})",
                            need.join(", ")
                        ),
                    );
                    continue;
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
                                m.iter()
                                    .filter(|(k, _)| k.starts_with("bead"))
                                    .map(|(k, v)| (k.clone(), v.clone()))
                                    .collect()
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
                            let ft =
                                g.add_stage(StageId::FttcStack, &ds_name, fv, vec![(Port::Piv.to_string(), piv)])?;
                            bin.push((Port::Traction.to_string(), ft));
                        }
                        g.add(bname, StageId::Bism.as_str(), bp, bin)?
                    }
                };
                inputs.push((Port::Stress.to_string(), node));
            }
            let summary = g.add_stage(StageId::ExpPanel, &name, ep, inputs)?;
            summaries.insert(name.clone(), (summary, vec![(Port::Summary.to_string(), summary)]));
            continue;
        }
        let sname = p.scenario.clone().unwrap();
        let num = c.numerics_of(&sname, &p.numerics);
        let phys = c.physics_of(&sname);
        let sim_node = |g: &mut Graph, l: usize, seed: u64, start: usize| -> Result<NodeIx> {
            let mut n = num.clone();
            n.box_size = l;
            let init = n.starts[start];
            let spec = run_spec_from(phys, &n, seed, init);
            let base = if start == 0 {
                StageId::Simulate.node(format!("{sname}/L{l}/seed{seed}"))
            } else {
                StageId::Simulate.node(format!("{sname}/L{l}/{}/seed{seed}", init.name()))
            };
            let params = to_value(&spec)?;
            // a panel with its own numerics gets its own node name
            let nm = match g.find(&base) {
                Some(i) if g.nodes[i].params != params => format!("{base}@{name}"),
                _ => base,
            };
            g.add(nm, StageId::Simulate.as_str(), params, vec![])
        };
        // every run's stationary part: the analyses use only its frames
        // one run with its stationary part: (trajectory, stationarity, the run's name)
        let run_node = |g: &mut Graph, l: usize, seed: u64, start: usize| -> Result<(NodeIx, NodeIx, String)> {
            let t = sim_node(g, l, seed, start)?;
            let tn = g.nodes[t].name.replace(&StageId::Simulate.node(""), "");
            let st = g.add_stage(StageId::Stationarity, &tn, stp.clone(), vec![(Port::Traj.to_string(), t)])?;
            Ok((t, st, tn))
        };
        let source = crate::summary::Source::Simulation(crate::summary::SimulationSource {
            scenario: sname.to_string(),
            description: c.scenarios[&sname].description.clone(),
            box_size: num.box_size,
            cells: num.n_cells(phys.radius),
            packing: num.packing,
            radius: phys.radius,
            zeta: phys.zeta,
            dt: num.dt,
            relax: num.relax,
            t_end: num.t_end,
            sample_every: num.sample_every,
            seeds: num.seeds.clone(),
            sizes: p.sizes.clone(),
            starts: num.starts.clone(),
            pressure_field: c.analysis.pressure.field,
            sq_source: (p.kind == PanelKind::Sq).then_some(c.analysis.sq.source),
        });
        let mut inputs: Vec<(String, NodeIx)> = Vec::new();
        match PerRun::of(p.kind) {
            Some(per_run) => {
                // every start x box x seed: the run, its stationary part and the kind's analysis
                let sizes = match (per_run, &p.sizes) {
                    (PerRun::Sq, Some(sizes)) => sizes.iter().map(|&l| Some(l)).collect(),
                    (PerRun::Sq, None) => vec![Some(num.box_size)],
                    _ => vec![None],
                };
                for start in 0..num.starts.len() {
                    for &size in &sizes {
                        for &seed in &num.seeds {
                            let (t, st, tn) = run_node(&mut g, size.unwrap_or(num.box_size), seed, start)?;
                            let rep = Replicate { alt: start > 0, size, seed };
                            if let Some(a) = chain.analysis(&mut g, per_run, &tn, t, st)? {
                                inputs.push((Role::Analysis(rep).to_string(), a));
                            }
                            inputs.push((Role::Stationary(rep).to_string(), st));
                        }
                    }
                }
            }
            // a map of one frame: the first seed's trajectory from the primary start
            None if p.kind == PanelKind::PressureMap => {
                let t = sim_node(&mut g, num.box_size, num.seeds[0], 0)?;
                inputs.push((Port::Traj.to_string(), t));
            }
            None => anyhow::bail!("panel `{name}`: kind {:?} is not a simulation panel", p.kind),
        }
        let pp = to_value(PanelParams {
            panel: name.clone(),
            kind: p.kind,
            caption: p.caption.clone(),
            preset: loaded.preset.clone(),
            source,
            r_excl: c.analysis.gr.r_excl,
            starts: num.starts.iter().map(|s| s.name().to_string()).collect(),
            claims: own_claims(c, name).map(|(k, v)| (k.clone(), v.clone())).collect(),
        })?;
        let summary = g.add_stage(StageId::Panel, &name, pp, inputs.clone())?;
        let mut rin = vec![(Port::Summary.to_string(), summary)];
        if p.kind == PanelKind::PressureMap {
            rin.push((Port::Traj.to_string(), inputs[0].1));
        }
        summaries.insert(name.clone(), (summary, rin));
    }
    // render nodes once every summary exists (a panel may be drawn over another's)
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
    // composite figures: `fig1` .. `fig5` from their panels' summaries, lettered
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
        })?;
        let node = g.add_stage(StageId::Composite, &fig, cp, inputs)?;
        composites.insert(fig, node);
    }
    // speed-accuracy studies: `study-<name>`, never part of `all`
    let mut studies = BTreeMap::new();
    for (sname, st) in &c.studies {
        let base = c.numerics_of(&st.scenario, &st.numerics);
        let phys = c.physics_of(&st.scenario);
        let mut inputs = Vec::new();
        let mut updates = Vec::new();
        if st.param == StudyParam::Seeds {
            // one run per seed; setting k uses seeds[..k]
            let n = base.clone();
            let most = st.values.iter().copied().fold(0.0, f64::max) as usize;
            let per_run = run_spec(phys, &n, base.seeds[0]).cell_node_updates();
            updates = st.values.iter().map(|k| k * per_run).collect();
            for &seed in base.seeds.iter().take(most) {
                let spec = run_spec(phys, &n, seed);
                let node =
                    g.add_stage(StageId::SimulateProbe, format!("{sname}/seed{seed}"), to_value(&spec)?, vec![])?;
                inputs.push((format!("seed{seed}"), node));
            }
        }
        for (i, v) in st.values.iter().enumerate() {
            if st.param == StudyParam::Seeds {
                break;
            }
            let n = st.param.apply(&base, *v);
            updates.push(run_spec(phys, &n, base.seeds[0]).cell_node_updates());
            for &seed in &base.seeds {
                let spec = run_spec(phys, &n, seed);
                let node = g.add_stage(
                    StageId::SimulateProbe,
                    format!("{sname}/{}={v}/seed{seed}", st.param.name()),
                    to_value(&spec)?,
                    vec![],
                )?;
                inputs.push((format!("v{i:02}/seed{seed}"), node));
            }
        }
        let sp = to_value(StudyParams {
            study: sname.clone(),
            param: format!("numerics.{}", st.param.name()),
            values: st.values.clone(),
            cell_node_updates: updates,
            reference: st.reference,
            chosen: {
                let own = c.numerics_of(&st.scenario, &Default::default());
                let v = st.param.value_of(&own);
                st.values.contains(&v).then_some(v)
            },
            seeds: base.seeds.clone(),
            d_small: st.d_small,
            d_large: st.d_large,
            radius: c.model.radius,
            pressure: c.analysis.pressure.clone(),
            gr: c.analysis.gr.clone(),
            sq: c.analysis.sq.clone(),
            stationarity: c.analysis.stationarity.clone(),
            setup: crate::summary::StudySetup {
                scenario: st.scenario.clone(),
                zeta: phys.zeta,
                box_size: base.box_size,
                cells: base.n_cells(phys.radius),
                packing: base.packing,
                dt: base.dt,
                margin: base.margin,
                relax: base.relax,
                t_end: base.t_end,
                sample_every: base.sample_every,
                field_every: base.field_every,
                start: base.starts[0].name().to_string(),
            },
        })?;
        let name = format!("study-{sname}");
        let summary = g.add_stage(StageId::Study, &sname, sp, inputs)?;
        let rp = to_value(RenderParams::unchecked(&name, PanelKind::Study))?;
        let r = g.add_stage(StageId::Render, &name, rp, vec![(Port::Summary.to_string(), summary)])?;
        g.add_target(name.clone(), vec![r]);
        studies.insert(name, r);
    }
    // sweeps: `sweep-<name>`, never part of `all`
    for (swname, sw) in &c.sweeps {
        let base = c.numerics_of(&sw.scenario, &sw.numerics);
        let shp = to_value(crate::stages::sweep::ShapeParams { min_area: sw.min_area })?;
        let mut inputs = Vec::new();
        let mut points = Vec::new();
        for (i, &zeta) in sw.zeta.iter().enumerate() {
            for (j, &packing) in sw.packing.iter().enumerate() {
                let k = points.len();
                let n = crate::config::sweep_numerics(&base, sw, i, j);
                let mut phys = c.model;
                phys.zeta = zeta;
                points.push(crate::stages::sweep::PointSpec {
                    zeta,
                    packing,
                    cells: n.n_cells(phys.radius),
                    margin: n.margin,
                });
                for &seed in &n.seeds {
                    let spec = run_spec(phys, &n, seed);
                    let tn = format!("sweep-{swname}/zeta{zeta}/packing{packing}/seed{seed}");
                    let t = g.add_stage(StageId::Simulate, &tn, to_value(&spec)?, vec![])?;
                    let st = g.add_stage(StageId::Stationarity, &tn, stp.clone(), vec![(Port::Traj.to_string(), t)])?;
                    let mut of = |a: PerRun| -> Result<NodeIx> {
                        Ok(chain.analysis(&mut g, a, &tn, t, st)?.expect("an analysis node"))
                    };
                    let (gr, w, q) = (of(PerRun::Gr)?, of(PerRun::Wincorr)?, of(PerRun::Sq)?);
                    let both = vec![(Port::Traj.to_string(), t), (Port::Stationary.to_string(), st)];
                    let sh = g.add_stage(StageId::Shape, &tn, shp.clone(), both)?;
                    for (kind, node) in [("wincorr", w), ("gr", gr), ("sq", q), ("stationary", st), ("shape", sh)] {
                        inputs.push((format!("p{k:02}/{kind}/seed{seed}"), node));
                    }
                }
            }
        }
        // the scenarios marked on the plane (paper.toml `paper_points`)
        let zeta_of = |s: &str| c.scenarios.get(s).and_then(|x| x.zeta).unwrap_or(c.model.zeta);
        let packing_of = |s: &str| c.numerics_of(s, &Default::default()).packing;
        let paper_points = sw.paper_points.iter().map(|s| (zeta_of(s), packing_of(s), s.clone())).collect();
        let sp = to_value(crate::stages::sweep::SweepParams {
            sweep: swname.clone(),
            description: sw.description.clone(),
            preset: loaded.preset.clone(),
            zeta: sw.zeta.clone(),
            packing: sw.packing.clone(),
            box_size: base.box_size,
            t_end: base.t_end,
            seeds: base.seeds.clone(),
            points,
            r_excl: c.analysis.gr.r_excl,
            paper_points,
        })?;
        let name = format!("sweep-{swname}");
        let summary = g.add_stage(StageId::Sweep, &swname, sp, inputs)?;
        let rp = to_value(RenderParams::unchecked(&name, PanelKind::Sweep))?;
        let r = g.add_stage(StageId::RenderSweep, &name, rp, vec![(Port::Summary.to_string(), summary)])?;
        g.add_target(name.clone(), vec![r]);
        studies.insert(name, r);
    }
    Ok(Plan { graph: g, panels, composites, studies, unavailable })
}
