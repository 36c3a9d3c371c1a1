//! Building: freshness of every node, `explain` reasons, the local parallel executor, and
//! `exec-stage` (one stage from its key alone, so another executor can run it elsewhere).

use super::graph::{Graph, NodeIx};
use super::hash::flatten;
use super::stage::{Progress, Registry, RunCtx};
use super::store::{key_of, CacheKey, KeyLock, Manifest, NodeRecord, Spec, Store};
use anyhow::{anyhow, bail, Context, Result};
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::sync::{Condvar, Mutex};
use std::time::Instant;

/// Salt of the key preimage: bump when the key or entry format changes.
pub const FORMAT_SALT: &str = "episcale-cache-1";

/// Why a node would run.
#[derive(Debug, Clone, PartialEq)]
pub enum DirtyReason {
    NeverBuilt,
    /// Built once with exactly this key, but the entry is gone, incomplete or corrupt.
    EntryMissing,
    VersionChanged {
        old: Value,
        new: Value,
    },
    FormatChanged,
    ParamChanged {
        path: String,
        old: Value,
        new: Value,
    },
    ParamAdded {
        path: String,
        new: Value,
    },
    ParamRemoved {
        path: String,
        old: Value,
    },
    InputChanged {
        role: String,
        node: String,
    },
    InputStale {
        role: String,
        node: String,
    },
    Forced,
}

impl std::fmt::Display for DirtyReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        use DirtyReason::*;
        match self {
            NeverBuilt => write!(f, "never built"),
            EntryMissing => write!(f, "its cache entry is missing or corrupt"),
            VersionChanged { old, new } => write!(f, "stage version changed {old} -> {new}"),
            FormatChanged => write!(f, "cache format changed"),
            ParamChanged { path, old, new } => write!(f, "param `{path}` changed {old} -> {new}"),
            ParamAdded { path, new } => write!(f, "param `{path}` added ({new})"),
            ParamRemoved { path, old } => write!(f, "param `{path}` removed (was {old})"),
            InputChanged { role, node } => {
                if role == node {
                    write!(f, "input `{role}` changed")
                } else {
                    write!(f, "input `{role}` ({node}) changed")
                }
            }
            InputStale { role, node } => {
                if role == node {
                    write!(f, "input `{role}` is stale")
                } else {
                    write!(f, "input `{role}` ({node}) is stale")
                }
            }
            Forced => write!(f, "--force"),
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub enum Freshness {
    Fresh(CacheKey),
    Dirty(Vec<DirtyReason>),
}

/// State of one node during planning.
#[derive(Debug, Clone, Default)]
struct NodeState {
    key: Option<CacheKey>,
    preimage: Option<Value>,
    manifest: Option<Manifest>,
}

/// Build options.
#[derive(Debug, Clone)]
pub struct BuildOptions {
    pub jobs: usize,
    pub force: bool,
    /// Build only the roots themselves: a missing input is an error, not work (a cluster
    /// task must not build what another task owns).
    pub only_roots: bool,
    /// On a failed stage, go on with every stage that does not depend on it (`make -k`): the
    /// failures are in the report, and only then is the build an error.
    pub keep_going: bool,
}

impl Default for BuildOptions {
    fn default() -> Self {
        BuildOptions { jobs: 1, force: false, only_roots: false, keep_going: false }
    }
}

/// What a build did.
#[derive(Debug, Clone, Default)]
pub struct BuildReport {
    /// Nodes whose stage actually ran, in completion order.
    pub ran: Vec<String>,
    /// Nodes found complete in the cache (before or after waiting on a lock).
    pub reused: Vec<String>,
    /// Entries found corrupt and removed.
    pub corrupt: Vec<String>,
    /// The manifest of each requested root, in order (every root built).
    pub roots: Vec<Manifest>,
    /// With `keep_going`: the manifest of each root that was built.
    pub built: BTreeMap<NodeIx, Manifest>,
    /// With `keep_going`: the stages that failed, with their errors, and those not run
    /// because an input failed.
    pub failed: Vec<(String, String)>,
    pub blocked: Vec<String>,
    /// Read locks on every entry the build consumed or made: while the report lives, `gc`
    /// and `--force` beside it leave them as they are (what a caller exports or reads after
    /// the build is the build's).
    pub held: std::sync::Arc<Vec<KeyLock>>,
}

/// Output lines and progress bars; hidden when stderr is not a terminal.
pub struct Ui {
    mp: indicatif::MultiProgress,
    pub quiet: bool,
}

impl Ui {
    pub fn new(quiet: bool) -> Self {
        let mp = indicatif::MultiProgress::new();
        if quiet {
            mp.set_draw_target(indicatif::ProgressDrawTarget::hidden());
        }
        Ui { mp, quiet }
    }
    pub fn line(&self, s: &str) {
        if self.quiet {
            return;
        }
        if self.mp.is_hidden() {
            eprintln!("{s}");
        } else {
            self.mp.println(s).ok();
        }
    }
    fn bar(&self, name: &str) -> Progress {
        if self.quiet || self.mp.is_hidden() {
            return Progress::hidden();
        }
        let pb = self.mp.add(indicatif::ProgressBar::new(0));
        pb.set_style(
            indicatif::ProgressStyle::with_template("{spinner} {prefix:40} [{bar:30}] {pos}/{len} {msg} ({eta})")
                .unwrap()
                .progress_chars("=> "),
        );
        pb.set_prefix(name.to_string());
        Progress::new(pb)
    }
}

/// The engine: a graph, the stage registry and the store.
pub struct Engine<'a> {
    pub graph: &'a Graph,
    pub registry: &'a Registry,
    pub store: &'a Store,
}

impl<'a> Engine<'a> {
    fn preimage_of(&self, ix: NodeIx, states: &[NodeState]) -> Result<Option<Value>> {
        let node = &self.graph.nodes[ix];
        let stage = self.registry.get(node.stage)?;
        let mut inputs = Vec::new();
        for (role, j) in &node.inputs {
            match &states[*j].manifest {
                Some(m) => inputs.push((role.as_str(), m.output_hash.as_str())),
                None => return Ok(None),
            }
        }
        Ok(Some(preimage(stage.id(), stage.version(), &node.params, inputs)))
    }

    /// Cheap states of the given nodes (topological order): key where inputs are known,
    /// manifest where the entry is complete.
    fn states(&self, order: &[NodeIx]) -> Result<Vec<NodeState>> {
        let mut st = vec![NodeState::default(); self.graph.nodes.len()];
        for &i in order {
            if let Some(p) = self.preimage_of(i, &st)? {
                let k = key_of(&p);
                st[i].manifest = self.store.manifest(&k);
                st[i].key = Some(k);
                st[i].preimage = Some(p);
            }
        }
        Ok(st)
    }

    /// The recipe of every node the roots need, built or not: the hash of its stage, version
    /// and parameters and of its inputs' recipes (a cache key hashes the inputs' output
    /// contents instead, so it is known only once they are built). Two builds with the same
    /// recipe ran the same code version on the same parameters.
    pub fn recipes(&self, roots: &[NodeIx]) -> Result<Vec<(NodeIx, CacheKey)>> {
        let order = self.graph.closure(roots);
        let mut rec: Vec<Option<CacheKey>> = vec![None; self.graph.nodes.len()];
        for &i in &order {
            let node = &self.graph.nodes[i];
            let stage = self.registry.get(node.stage)?;
            let ins: Vec<(&str, String)> = node
                .inputs
                .iter()
                .map(|(role, j)| (role.as_str(), rec[*j].as_ref().map(|k| k.0.clone()).unwrap_or_default()))
                .collect();
            let inputs: Vec<(&str, &str)> = ins.iter().map(|(r, k)| (*r, k.as_str())).collect();
            rec[i] = Some(key_of(&preimage(stage.id(), stage.version(), &node.params, inputs)));
        }
        Ok(order.iter().filter_map(|&i| rec[i].clone().map(|k| (i, k))).collect())
    }

    /// Freshness of every node the roots need, in topological order, with reasons.
    pub fn explain(&self, roots: &[NodeIx]) -> Result<Vec<(NodeIx, Freshness)>> {
        let order = self.graph.closure(roots);
        let st = self.states(&order)?;
        let mut out = Vec::new();
        for &i in &order {
            let f = match (&st[i].key, &st[i].manifest) {
                (Some(k), Some(_)) => Freshness::Fresh(k.clone()),
                _ => Freshness::Dirty(self.reasons(i, &st)?),
            };
            out.push((i, f));
        }
        Ok(out)
    }

    fn reasons(&self, i: NodeIx, st: &[NodeState]) -> Result<Vec<DirtyReason>> {
        let node = &self.graph.nodes[i];
        let stage = self.registry.get(node.stage)?;
        let mut r = Vec::new();
        let rec = self.store.node_record(&node.name);
        let Some(rec) = rec else {
            r.push(DirtyReason::NeverBuilt);
            return Ok(r);
        };
        if st[i].key.as_ref() == Some(&rec.key) {
            r.push(DirtyReason::EntryMissing);
            return Ok(r);
        }
        let old = &rec.preimage;
        if old.get("format").and_then(|v| v.as_str()) != Some(FORMAT_SALT) {
            r.push(DirtyReason::FormatChanged);
        }
        let new_version = json!(stage.version());
        if old.get("version") != Some(&new_version) {
            r.push(DirtyReason::VersionChanged {
                old: old.get("version").cloned().unwrap_or(Value::Null),
                new: new_version,
            });
        }
        r.extend(param_diff(old.get("params").unwrap_or(&Value::Null), &keyed_params(&node.params)));
        for (role, j) in &node.inputs {
            let up = &self.graph.nodes[*j].name;
            match &st[*j].manifest {
                None => r.push(DirtyReason::InputStale { role: role.clone(), node: up.clone() }),
                Some(m) => {
                    let old_h = old.get("inputs").and_then(|x| x.get(role)).and_then(|x| x.as_str());
                    if old_h != Some(m.output_hash.as_str()) {
                        r.push(DirtyReason::InputChanged { role: role.clone(), node: up.clone() });
                    }
                }
            }
        }
        if r.is_empty() {
            r.push(DirtyReason::EntryMissing);
        }
        Ok(r)
    }

    /// Build the roots: verify what is consumed, run what is missing (in parallel up to
    /// `jobs`), and return what happened.
    pub fn build(&self, roots: &[NodeIx], opts: &BuildOptions, ui: &Ui) -> Result<BuildReport> {
        let order = self.graph.closure(roots);
        let mut report = BuildReport::default();
        // Planning: find complete entries; verify in full every entry that will be consumed
        // (an input of a stage that runs, or a root); a corrupt one is removed and rebuilt.
        let mut verified = vec![false; self.graph.nodes.len()];
        let mut st;
        let mut held;
        'plan: loop {
            st = self.states(&order)?;
            if opts.force {
                for &i in &order {
                    st[i].manifest = None;
                }
            }
            let mut consumed: Vec<NodeIx> = Vec::new();
            for &i in &order {
                if st[i].manifest.is_none() {
                    consumed.extend(self.graph.nodes[i].inputs.iter().map(|x| x.1));
                }
            }
            consumed.extend_from_slice(roots);
            consumed.sort();
            consumed.dedup();
            let mut bad = false;
            for j in consumed {
                if verified[j] {
                    continue;
                }
                if let (Some(k), Some(_)) = (&st[j].key, &st[j].manifest) {
                    match self.store.verify(k) {
                        Ok(_) => verified[j] = true,
                        Err(e) => {
                            ui.line(&format!("warning: {e:#}; removing it and rebuilding"));
                            self.store.remove(k)?;
                            report.corrupt.push(self.graph.nodes[j].name.clone());
                            bad = true;
                        }
                    }
                }
            }
            if bad {
                continue;
            }
            // every complete entry this build may read stays as it is until the build ends: a
            // `gc` or `--force` beside it waits for (or skips) it. One removed between planning
            // and locking means planning again.
            held = Vec::new();
            for &i in &order {
                if let (Some(k), Some(_)) = (&st[i].key, &st[i].manifest) {
                    match self.store.try_read_lock(k)? {
                        Some(l) => held.push(l),
                        None => continue 'plan,
                    }
                }
            }
            break;
        }
        let held = Mutex::new(held);
        let todo: Vec<NodeIx> = order.iter().copied().filter(|&i| st[i].manifest.is_none()).collect();
        if opts.only_roots {
            if let Some(&i) = todo.iter().find(|i| !roots.contains(i)) {
                bail!("input `{}` is not built (did its task fail?)", self.graph.nodes[i].name);
            }
        }
        for &i in &order {
            if st[i].manifest.is_some() {
                report.reused.push(self.graph.nodes[i].name.clone());
            }
        }

        // Scheduling: workers take any node whose inputs are all complete.
        struct Sched {
            st: Vec<NodeState>,
            waiting: Vec<NodeIx>,
            running: usize,
            error: Option<anyhow::Error>,
            ran: Vec<String>,
            reused: Vec<String>,
            failed: Vec<(String, String)>,
            blocked: Vec<String>,
        }
        let sched = Mutex::new(Sched {
            st,
            waiting: todo,
            running: 0,
            error: None,
            ran: vec![],
            reused: vec![],
            failed: vec![],
            blocked: vec![],
        });
        let cv = Condvar::new();
        let jobs = opts.jobs.max(1);
        // stages side by side each get their own share of the threads (two simulations with one
        // thread each finish more runs an hour than two that contend for one pool); a stage
        // that starts with nothing else running or ready takes them all. Results do not depend
        // on the thread count.
        let share = (rayon::current_num_threads() / jobs).max(1);
        std::thread::scope(|s| {
            let (sched, cv, held) = (&sched, &cv, &held);
            for _ in 0..jobs {
                let pool =
                    if jobs > 1 { rayon::ThreadPoolBuilder::new().num_threads(share).build().ok() } else { None };
                s.spawn(move || loop {
                    let (ix, inputs, alone) = {
                        let mut g = sched.lock().unwrap();
                        loop {
                            if g.error.is_some() || (g.waiting.is_empty()) {
                                cv.notify_all();
                                return;
                            }
                            let is_ready = |i: usize, g: &Sched| {
                                self.graph.nodes[i].inputs.iter().all(|(_, j)| g.st[*j].manifest.is_some())
                            };
                            let ready = g.waiting.iter().position(|&i| is_ready(i, &*g));
                            if let Some(p) = ready {
                                let ix = g.waiting.remove(p);
                                // nothing else running or ready: this stage may use every thread
                                let alone = g.running == 0 && !g.waiting.iter().any(|&i| is_ready(i, &*g));
                                g.running += 1;
                                let inputs: Vec<(String, Manifest)> = self.graph.nodes[ix]
                                    .inputs
                                    .iter()
                                    .map(|(r, j)| (r.clone(), g.st[*j].manifest.clone().unwrap()))
                                    .collect();
                                break (ix, inputs, alone);
                            }
                            if g.running == 0 {
                                g.error = Some(anyhow!("internal: no runnable stage but work remains"));
                                continue;
                            }
                            g = cv.wait(g).unwrap();
                        }
                    };
                    let res = match &pool {
                        Some(p) if !alone => p.install(|| self.run_node(ix, &inputs, opts.force, ui)),
                        _ => self.run_node(ix, &inputs, opts.force, ui),
                    };
                    let mut g = sched.lock().unwrap();
                    g.running -= 1;
                    match res {
                        Ok((m, ran, reading)) => {
                            let name = self.graph.nodes[ix].name.clone();
                            if ran {
                                g.ran.push(name);
                            } else {
                                g.reused.push(name);
                            }
                            held.lock().unwrap().push(reading);
                            g.st[ix].key = Some(m.key.clone());
                            g.st[ix].manifest = Some(m);
                        }
                        Err(e) if opts.keep_going => {
                            g.failed.push((self.graph.nodes[ix].name.clone(), format!("{e:#}")));
                            // every waiting stage downstream of it is blocked
                            let mut dead = vec![ix];
                            loop {
                                let before = dead.len();
                                let mut k = 0;
                                while k < g.waiting.len() {
                                    let w = g.waiting[k];
                                    if self.graph.nodes[w].inputs.iter().any(|(_, j)| dead.contains(j)) {
                                        dead.push(w);
                                        g.waiting.remove(k);
                                        let name = self.graph.nodes[w].name.clone();
                                        g.blocked.push(name);
                                    } else {
                                        k += 1;
                                    }
                                }
                                if dead.len() == before {
                                    break;
                                }
                            }
                        }
                        Err(e) => {
                            if g.error.is_none() {
                                g.error = Some(e);
                            }
                        }
                    }
                    cv.notify_all();
                });
            }
        });
        let g = sched.into_inner().unwrap();
        if let Some(e) = g.error {
            return Err(e);
        }
        report.ran = g.ran;
        report.reused.extend(g.reused);
        for &r in roots {
            if let Some(m) = &g.st[r].manifest {
                report.built.insert(r, m.clone());
            }
        }
        report.failed = g.failed;
        report.blocked = g.blocked;
        report.held = std::sync::Arc::new(held.into_inner().unwrap());
        if report.failed.is_empty() {
            for &r in roots {
                report.roots.push(g.st[r].manifest.clone().ok_or_else(|| anyhow!("root not built"))?);
            }
        }
        Ok(report)
    }

    /// Run one node whose inputs are complete: save its spec, then run it as `exec-stage` would.
    fn run_node(
        &self,
        ix: NodeIx,
        inputs: &[(String, Manifest)],
        force: bool,
        ui: &Ui,
    ) -> Result<(Manifest, bool, KeyLock)> {
        let node = &self.graph.nodes[ix];
        let stage = self.registry.get(node.stage)?;
        let spec = Spec {
            node: node.name.clone(),
            stage: node.stage.to_string(),
            version: stage.version(),
            params: node.params.clone(),
            inputs: inputs.iter().map(|(r, m)| (r.clone(), m.key.clone())).collect(),
        };
        let key = key_of(&spec_preimage(&spec, inputs));
        self.store.save_spec(&key, &spec)?;
        exec_spec(self.store, self.registry, &key, &spec, inputs, force, ui)
    }
}

fn spec_preimage(spec: &Spec, inputs: &[(String, Manifest)]) -> Value {
    preimage(&spec.stage, spec.version, &spec.params, inputs.iter().map(|(r, m)| (r.as_str(), m.output_hash.as_str())))
}

/// The one key preimage: planning (`explain`, `build`), `exec-stage` and every executor hash
/// this, so they cannot disagree. Inputs enter by their output hashes, params without their
/// `_` entries.
pub fn preimage<'a>(
    stage: &str,
    version: u32,
    params: &Value,
    inputs: impl IntoIterator<Item = (&'a str, &'a str)>,
) -> Value {
    let m: serde_json::Map<String, Value> =
        inputs.into_iter().map(|(r, h)| (r.to_string(), Value::String(h.to_string()))).collect();
    json!({
        "format": FORMAT_SALT,
        "stage": stage,
        "version": version,
        "params": keyed_params(params),
        "inputs": m,
    })
}

/// The params that enter the key: all but top-level entries whose name starts with `_`
/// (locations of input files, whose content enters the key through their sha256 instead:
/// moving a dataset must not invalidate the cache).
pub fn keyed_params(v: &Value) -> Value {
    match v {
        Value::Object(m) => {
            Value::Object(m.iter().filter(|(k, _)| !k.starts_with('_')).map(|(k, x)| (k.clone(), x.clone())).collect())
        }
        other => other.clone(),
    }
}

/// Field-by-field differences between two params values.
pub fn param_diff(old: &Value, new: &Value) -> Vec<DirtyReason> {
    let (mut a, mut b) = (Vec::new(), Vec::new());
    flatten("", old, &mut a);
    flatten("", new, &mut b);
    let a: BTreeMap<_, _> = a.into_iter().collect();
    let b: BTreeMap<_, _> = b.into_iter().collect();
    let mut r = Vec::new();
    for (k, v) in &b {
        match a.get(k) {
            None => r.push(DirtyReason::ParamAdded { path: k.clone(), new: v.clone() }),
            Some(o) if o != v => r.push(DirtyReason::ParamChanged { path: k.clone(), old: o.clone(), new: v.clone() }),
            _ => {}
        }
    }
    for (k, v) in &a {
        if !b.contains_key(k) {
            r.push(DirtyReason::ParamRemoved { path: k.clone(), old: v.clone() });
        }
    }
    r
}

/// Run one stage from its key: the entry point of `episcale exec-stage <key>`.
pub fn exec_stage(store: &Store, registry: &Registry, key: &str, ui: &Ui) -> Result<(Manifest, bool)> {
    let spec = store.load_spec(key)?;
    let mut inputs = Vec::new();
    for (role, k) in &spec.inputs {
        let m = store.verify(k).with_context(|| format!("input `{role}` of `{}` is not available", spec.node))?;
        inputs.push((role.clone(), m));
    }
    let key = key_of(&spec_preimage(&spec, &inputs));
    let stage = registry.get(&spec.stage)?;
    if stage.version() != spec.version {
        bail!("stage `{}` is at version {} but the spec says {}", spec.stage, stage.version(), spec.version);
    }
    exec_spec(store, registry, &key, &spec, &inputs, false, ui).map(|(m, ran, _)| (m, ran))
}

fn exec_spec(
    store: &Store,
    registry: &Registry,
    key: &CacheKey,
    spec: &Spec,
    inputs: &[(String, Manifest)],
    force: bool,
    ui: &Ui,
) -> Result<(Manifest, bool, KeyLock)> {
    let stage = registry.get(&spec.stage)?;
    let _lock = store.lock(key, || {
        ui.line(&format!("waiting: {} ({}) is being built by another process", spec.node, key.short()))
    })?;
    if !force && store.manifest(key).is_some() {
        // an entry whose key only became known now (its upstream was rebuilt in this build)
        // was never verified at planning: verify it in full before consuming it. It is locked
        // for reading first (and the lock kept past the build lock), so a `gc` beside this
        // build cannot remove it unseen; one removed before the lock is built again.
        if let Some(reading) = store.try_read_lock(key)? {
            match store.verify(key) {
                Ok(m) => return Ok((m, false, reading)),
                Err(e) => {
                    ui.line(&format!("warning: {e:#}; removing it and rebuilding"));
                    drop(reading);
                    store.remove(key)?;
                }
            }
        }
    }
    let work = store.work_dir(key)?;
    // the inputs stay as they are while the stage reads them
    let _reading: Vec<_> = inputs.iter().map(|(_, m)| store.read_lock(&m.key)).collect::<Result<_>>()?;
    let input_dirs: BTreeMap<String, std::path::PathBuf> =
        inputs.iter().map(|(r, m)| (r.clone(), store.out_dir(&m.key))).collect();
    let progress = ui.bar(&spec.node);
    let t0 = Instant::now();
    let cpu0 = crate::pipeline::store::process_cpu_seconds();
    let out = work.join("out");
    let ctx = RunCtx { node: &spec.node, params: &spec.params, inputs: &input_dirs, out: &out, progress: &progress };
    let res = stage.run(&ctx);
    progress.finish();
    if let Err(e) = res {
        std::fs::remove_dir_all(&work).ok();
        return Err(e.context(format!("stage `{}` ({}) failed", spec.node, key.short())));
    }
    let secs = t0.elapsed().as_secs_f64();
    // the process's CPU time counts every stage running beside this one: bound it by what
    // this stage's threads could use (its worker's pool, or the global one for a stage alone)
    let cpu = match (cpu0, crate::pipeline::store::process_cpu_seconds()) {
        (Some(a), Some(b)) => Some((b - a).min(secs * rayon::current_num_threads() as f64)),
        _ => None,
    };
    let preimage = spec_preimage(spec, inputs);
    let m = match store.commit(&work, key, &spec.node, &spec.stage, &preimage, spec, secs, cpu, force) {
        Ok(m) => m,
        Err(e) => {
            // a commit that failed (a full disk) leaves no work folder behind
            std::fs::remove_dir_all(&work).ok();
            return Err(e.context(format!("committing stage `{}` ({})", spec.node, key.short())));
        }
    };
    store.record_node(&NodeRecord { node: spec.node.clone(), key: key.clone(), preimage })?;
    std::fs::remove_file(store.root.join("specs").join(format!("{}.json", key.0))).ok();
    ui.line(&format!("built {} ({}) in {:.2} s", spec.node, key.short(), secs));
    // the new entry is locked for reading before the build lock goes: a `gc` beside this
    // build sees one lock or the other, never neither
    let reading = store.read_lock(key)?;
    Ok((m, true, reading))
}
