//! Simulations a measurement command needs, as ordinary cached stages.

use super::{simulation_rate, store_of};
use crate::config::Loaded;
use crate::pipeline::{BuildOptions, Engine, Freshness, NodeIx, Store, Ui};
use crate::stages;
use anyhow::{bail, Result};

/// Simulations a measurement command needs (`relaxation`, `bracket`): their graph, cache and
/// what each costs. [`MeasuredRuns::price`] prints, per group, the runs cached and the CPU-hours
/// of the missing ones at the median rate of the cached runs; [`MeasuredRuns::build`] runs them
/// as ordinary cached stages (resumable, shared with any panel of the same spec).
pub(crate) struct MeasuredRuns {
    pub graph: crate::pipeline::Graph,
    /// Group label (printed), node and spec of each run.
    pub runs: Vec<(String, NodeIx, crate::model::run::RunSpec)>,
    pub store: Store,
}

impl MeasuredRuns {
    pub fn new(loaded: &Loaded) -> Self {
        MeasuredRuns { graph: crate::pipeline::Graph::new(), runs: Vec::new(), store: store_of(loaded) }
    }

    pub fn add(&mut self, group: String, name: String, spec: crate::model::run::RunSpec) -> Result<NodeIx> {
        let ix = self.graph.add(name, "simulate", serde_json::to_value(&spec)?, vec![])?;
        self.runs.push((group, ix, spec));
        Ok(ix)
    }

    /// Print each group's runs and the price of the missing ones (at [`simulation_rate`]).
    pub fn price(&self) -> Result<()> {
        let registry = stages::registry();
        let engine = Engine { graph: &self.graph, registry: &registry, store: &self.store };
        let roots: Vec<NodeIx> = self.runs.iter().map(|x| x.1).collect();
        let fresh = engine.explain(&roots)?;
        let cached = |ix: NodeIx| fresh.iter().any(|(i, f)| *i == ix && matches!(f, Freshness::Fresh(_)));
        let (rate, source) = simulation_rate(&engine, &self.store, &roots)?;
        let mut groups: Vec<&str> = Vec::new();
        for (g, _, _) in &self.runs {
            if !groups.contains(&g.as_str()) {
                groups.push(g);
            }
        }
        let mut missing = 0.0;
        for g in groups {
            let of: Vec<_> = self.runs.iter().filter(|x| x.0 == g).collect();
            let todo: Vec<_> = of.iter().filter(|x| !cached(x.1)).collect();
            let u: f64 = todo.iter().map(|x| x.2.cell_node_updates()).sum::<f64>().max(0.0);
            missing += u;
            println!(
                "  {g} ({} cells): {} runs, {} cached, {} to run ({:.2} CPU-h)",
                of[0].2.numerics.cells,
                of.len(),
                of.len() - todo.len(),
                todo.len(),
                u / rate / 3600.0
            );
        }
        println!(
            "to run: {:.2} CPU-h at {:.0} M cell-node updates per CPU-second ({source})",
            missing / rate / 3600.0,
            rate / 1e6
        );
        Ok(())
    }

    /// Run `run`'s active frames (t >= 0), read from its entry `key` (what [`Self::build`]
    /// returned): their times and, per shell |n|^2 of `shells`, the density mode power of each
    /// frame (`analysis::relaxation::shell_power`).
    pub fn shell_powers(
        &self,
        run: usize,
        key: &crate::pipeline::CacheKey,
        shells: &[i64],
    ) -> Result<(Vec<f64>, Vec<Vec<f64>>)> {
        let _reading = self.store.read_lock(key)?;
        let tr = stages::simulate::read_trajectory(&self.store.out_dir(key))?;
        let l = self.runs[run].2.numerics.box_size as f64;
        let f0 = tr.time.iter().position(|t| *t >= 0.0).unwrap_or(0);
        let powers = shells
            .iter()
            .map(|&k2| {
                (f0..tr.frames)
                    .map(|f| {
                        let (x, y) = (tr.x.row(f), tr.y.row(f));
                        crate::analysis::relaxation::shell_power(
                            x.as_slice().expect("rows"),
                            y.as_slice().expect("rows"),
                            l,
                            k2,
                        )
                    })
                    .collect()
            })
            .collect();
        Ok((tr.time[f0..].to_vec(), powers))
    }

    /// Build what is missing; each run's cache key, in the order added.
    pub fn build(&self, jobs: usize, quiet: bool) -> Result<Vec<crate::pipeline::CacheKey>> {
        let registry = stages::registry();
        let engine = Engine { graph: &self.graph, registry: &registry, store: &self.store };
        let roots: Vec<NodeIx> = self.runs.iter().map(|x| x.1).collect();
        let rep = engine.build(
            &roots,
            &BuildOptions { jobs, force: false, only_roots: false, keep_going: true },
            &Ui::new(quiet),
        )?;
        if let Some((node, e)) = rep.failed.first() {
            bail!("stage `{node}` failed: {e}");
        }
        let fresh = engine.explain(&roots)?;
        roots
            .iter()
            .map(|ix| match fresh.iter().find(|(i, _)| i == ix) {
                Some((_, Freshness::Fresh(k))) => Ok(k.clone()),
                _ => bail!("run `{}` did not build", self.graph.nodes[*ix].name),
            })
            .collect()
    }
}
