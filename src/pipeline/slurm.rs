//! The Slurm executor: the stages a build needs run as Slurm job arrays on a cluster that
//! shares the cache folder.
//!
//! The driver writes the stage graph to `plans/<hash>.json` in the cache, splits the stages
//! to run into DAG levels (level = 1 + the deepest level among its inputs that also run), and
//! submits one array per level and resource class, each after the previous level
//! (`--dependency=afterok`). Cheap stage kinds are batched, up to `batch_size` per task (a
//! Slurm task costs about 0.4 s). A task runs `episcale exec-node`, which rebuilds the graph
//! from the plan and builds its nodes with the same engine as a local build: same keys, same
//! locks, same atomic entries, so a requeued or duplicated task is harmless and the result is
//! byte-identical to a local build. A task never builds a node that is not its own: a missing
//! input is an error naming it.
//!
//! The driver polls `squeue`; a job that left the queue with nodes unbuilt is a failure,
//! reported with the stage and its log; dependents stuck on a failed dependency are cancelled.
//! `--detach` returns after submitting; `episcale status` reports where the build stands.

use super::exec::{BuildOptions, Engine, Freshness, Ui};
use super::graph::{Graph, NodeIx};
use super::hash::sha256_hex;
use super::stage::Registry;
use super::store::{write_atomic, Store};
use anyhow::{anyhow, bail, Context, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Resources of one Slurm task.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SlurmResources {
    pub cpus: usize,
    /// As sbatch takes it: "4G", "500M".
    pub mem: String,
    /// As sbatch takes it: "02:00:00".
    pub time: String,
}

/// The Slurm executor's settings.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SlurmCfg {
    /// At most this many tasks of one array run at once (`--array=...%K`).
    pub throttle: usize,
    /// Stage kinds cheap enough to batch: up to `batch_size` of them run in one task.
    pub batch: Vec<String>,
    pub batch_size: usize,
    /// Extra sbatch arguments (e.g. ["--partition=short"]).
    #[serde(default)]
    pub sbatch_args: Vec<String>,
    /// Seconds between queue polls while waiting.
    pub poll_seconds: f64,
    /// Per stage kind; `default` for the rest.
    pub resources: BTreeMap<String, SlurmResources>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PlanNode {
    pub name: String,
    pub stage: String,
    pub params: serde_json::Value,
    pub inputs: Vec<(String, usize)>,
}

/// A graph as written for the tasks.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PlanFile {
    pub nodes: Vec<PlanNode>,
}

impl PlanFile {
    pub fn of(g: &Graph) -> Self {
        PlanFile {
            nodes: g
                .nodes
                .iter()
                .map(|n| PlanNode {
                    name: n.name.clone(),
                    stage: n.stage.to_string(),
                    params: n.params.clone(),
                    inputs: n.inputs.clone(),
                })
                .collect(),
        }
    }
    pub fn graph(&self, reg: &Registry) -> Result<Graph> {
        let mut g = Graph::new();
        for n in &self.nodes {
            g.add(n.name.clone(), reg.get(&n.stage)?.id(), n.params.clone(), n.inputs.clone())?;
        }
        Ok(g)
    }
}

/// One submitted array.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Submitted {
    pub job_id: String,
    pub level: usize,
    pub class: String,
    /// Per array task: the node indices it builds.
    pub tasks: Vec<Vec<usize>>,
    pub log_pattern: String,
}

/// What `status` reads.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Submission {
    pub plan: String,
    pub roots: Vec<usize>,
    pub jobs: Vec<Submitted>,
}

fn run_cmd(cmd: &mut Command) -> Result<String> {
    let out =
        cmd.output().with_context(|| format!("running {:?} (is Slurm installed and on PATH?)", cmd.get_program()))?;
    if !out.status.success() {
        bail!("{:?} failed: {}", cmd.get_program(), String::from_utf8_lossy(&out.stderr).trim());
    }
    Ok(String::from_utf8_lossy(&out.stdout).trim().to_string())
}

/// One job array: the stages of one DAG level and resource class, a task each, or up to
/// `batch_size` a task for the batched kinds.
#[derive(Debug, Clone, PartialEq)]
pub struct Array {
    pub level: usize,
    pub class: String,
    pub tasks: Vec<Vec<NodeIx>>,
}

/// The stages the roots need (not cached) and the arrays they go out as, in level order, each
/// level's arrays by class: what `build` submits and what a dry run reports.
pub fn arrays(engine: &Engine, roots: &[NodeIx], cfg: &SlurmCfg) -> Result<(Vec<NodeIx>, Vec<Array>)> {
    let g = engine.graph;
    let ex = engine.explain(roots)?;
    let dirty: Vec<NodeIx> = ex.iter().filter(|x| matches!(x.1, Freshness::Dirty(_))).map(|x| x.0).collect();
    let mut level = vec![0usize; g.nodes.len()];
    for &i in &dirty {
        level[i] = 1 + g.nodes[i].inputs.iter().map(|(_, j)| level[*j]).max().unwrap_or(0);
    }
    let max_level = dirty.iter().map(|&i| level[i]).max().unwrap_or(0);
    let mut out = Vec::new();
    for lv in 1..=max_level {
        // resource class -> tasks
        let mut classes: BTreeMap<String, Vec<Vec<usize>>> = BTreeMap::new();
        let mut batched: BTreeMap<String, Vec<usize>> = BTreeMap::new();
        for &i in dirty.iter().filter(|&&i| level[i] == lv) {
            let kind = g.nodes[i].stage.to_string();
            let class = class_of(cfg, &kind);
            if cfg.batch.contains(&kind) {
                batched.entry(class).or_default().push(i);
            } else {
                classes.entry(class).or_default().push(vec![i]);
            }
        }
        for (class, nodes) in batched {
            for chunk in nodes.chunks(cfg.batch_size) {
                classes.entry(class.clone()).or_default().push(chunk.to_vec());
            }
        }
        out.extend(classes.into_iter().map(|(class, tasks)| Array { level: lv, class, tasks }));
    }
    Ok((dirty, out))
}

/// The resource class of a stage kind: its own `[slurm.resources.<kind>]`, else `default`.
fn class_of(cfg: &SlurmCfg, kind: &str) -> String {
    if cfg.resources.contains_key(kind) {
        kind.to_string()
    } else {
        "default".to_string()
    }
}

/// Submit the stages the roots need; wait unless `detach`. Returns the names of the nodes
/// that were to run.
pub fn build(
    engine: &Engine,
    roots: &[NodeIx],
    cfg: &SlurmCfg,
    exe: &Path,
    detach: bool,
    ui: &Ui,
) -> Result<Vec<String>> {
    let store = engine.store;
    let cache = std::fs::canonicalize(&store.root).unwrap_or(store.root.clone());
    let g = engine.graph;
    let (dirty, planned) = arrays(engine, roots, cfg)?;
    if dirty.is_empty() {
        ui.line("slurm: nothing to run");
        return Ok(vec![]);
    }
    let plan = PlanFile::of(g);
    let bytes = serde_json::to_vec(&plan)?;
    let hash = sha256_hex(&bytes)[..16].to_string();
    let plans = cache.join("plans");
    write_atomic(&plans.join(format!("{hash}.json")), &bytes)?;
    let logs = cache.join("logs").join(&hash);
    std::fs::create_dir_all(&logs)?;
    let mut jobs: Vec<Submitted> = Vec::new();
    // the arrays come in level order: each waits on every array of the level before
    let (mut prev, mut this_level): (Vec<String>, Vec<String>) = (Vec::new(), Vec::new());
    let mut lv_now = 0;
    for Array { level: lv, class, tasks } in planned {
        if lv != lv_now {
            prev = std::mem::take(&mut this_level);
            lv_now = lv;
        }
        let r = &cfg.resources[&class];
        let tasks_file = plans.join(format!("{hash}.L{lv}.{class}.json"));
        write_atomic(&tasks_file, &serde_json::to_vec(&tasks)?)?;
        let name = format!("episcale-L{lv}-{class}");
        let log_pattern = logs.join(format!("{name}-%A_%a.log")).display().to_string();
        // sbatch hands --wrap to /bin/sh: every interpolated path is quoted
        let wrap = format!(
            "{} exec-node --cache {} --plan {} --tasks {} --index \"$SLURM_ARRAY_TASK_ID\"",
            sh_quote(&exe.display().to_string()),
            sh_quote(&cache.display().to_string()),
            sh_quote(&hash),
            sh_quote(&tasks_file.display().to_string())
        );
        let mut cmd = Command::new("sbatch");
        cmd.arg("--parsable")
            .arg(format!("--job-name={name}"))
            .arg(format!("--array=0-{}%{}", tasks.len() - 1, cfg.throttle))
            .arg(format!("--cpus-per-task={}", r.cpus))
            .arg(format!("--mem={}", r.mem))
            .arg(format!("--time={}", r.time))
            .arg(format!("--output={log_pattern}"))
            .args(&cfg.sbatch_args);
        if !prev.is_empty() {
            cmd.arg(format!("--dependency=afterok:{}", prev.join(":")));
        }
        cmd.arg(format!("--wrap={wrap}"));
        let id = run_cmd(&mut cmd)?;
        let id = id.split(';').next().unwrap_or("").to_string();
        ui.line(&format!("slurm: submitted {name} as job {id} ({} task(s))", tasks.len()));
        this_level.push(id.clone());
        jobs.push(Submitted { job_id: id, level: lv, class, tasks, log_pattern });
    }
    let sub = Submission { plan: hash.clone(), roots: roots.to_vec(), jobs };
    write_atomic(&plans.join("last-submission.json"), &serde_json::to_vec_pretty(&sub)?)?;
    let names: Vec<String> = dirty.iter().map(|&i| g.nodes[i].name.clone()).collect();
    if detach {
        ui.line(&format!("slurm: detached; `episcale status` shows progress (plan {hash})"));
        return Ok(names);
    }
    wait(engine, &sub, cfg, ui)?;
    Ok(names)
}

impl Submitted {
    /// The log file of task `t` of this job array.
    fn task_log(&self, t: usize) -> String {
        self.log_pattern.replace("%A", &self.job_id).replace("%a", &t.to_string())
    }
}

/// Queue state of the given jobs: (job or task id, state, reason).
fn queue(ids: &[String]) -> Result<Vec<(String, String, String)>> {
    if ids.is_empty() {
        return Ok(vec![]);
    }
    let out = run_cmd(Command::new("squeue").args(["-h", "-o", "%i|%T|%r", "-j", &ids.join(",")])).or_else(|e| {
        if e.to_string().contains("Invalid job id") {
            Ok(String::new())
        } else {
            Err(e)
        }
    })?;
    Ok(out
        .lines()
        .filter_map(|l| {
            let mut p = l.split('|');
            Some((p.next()?.to_string(), p.next()?.to_string(), p.next().unwrap_or("").to_string()))
        })
        .collect())
}

fn node_built(engine: &Engine, ix: NodeIx) -> Result<bool> {
    Ok(engine.explain(&[ix])?.last().is_some_and(|x| matches!(x.1, Freshness::Fresh(_))))
}

/// Wait for a submission; on failure name the stage and its log, cancel stuck dependents.
pub fn wait(engine: &Engine, sub: &Submission, cfg: &SlurmCfg, ui: &Ui) -> Result<()> {
    let ids: Vec<String> = sub.jobs.iter().map(|j| j.job_id.clone()).collect();
    let total: usize = sub.jobs.iter().map(|j| j.tasks.iter().map(|t| t.len()).sum::<usize>()).sum();
    let t0 = std::time::Instant::now();
    let mut last_report = 0usize;
    loop {
        let q = queue(&ids)?;
        // nothing can run any more: everything left waits on a dependency, and at least one of
        // those dependencies failed
        let stuck = !q.is_empty()
            && q.iter().all(|(_, st, r)| st == "PENDING" && r.starts_with("Dependency"))
            && q.iter().any(|(_, _, r)| r.contains("DependencyNeverSatisfied"));
        if q.is_empty() || stuck {
            if stuck {
                run_cmd(Command::new("scancel").args(&ids)).ok();
            }
            break;
        }
        let done: usize = sub
            .jobs
            .iter()
            .flat_map(|j| j.tasks.iter().flatten())
            .filter(|&&i| node_built(engine, i).unwrap_or(false))
            .count();
        if done != last_report {
            ui.line(&format!("slurm: {done}/{total} stages built ({:.0} s)", t0.elapsed().as_secs_f64()));
            last_report = done;
        }
        std::thread::sleep(std::time::Duration::from_secs_f64(cfg.poll_seconds));
    }
    let mut failed = Vec::new();
    for j in &sub.jobs {
        for (t, nodes) in j.tasks.iter().enumerate() {
            for &i in nodes {
                if !node_built(engine, i)? {
                    let log = j.task_log(t);
                    failed.push(format!("{} (job {}_{t}; log {log})", engine.graph.nodes[i].name, j.job_id));
                }
            }
        }
    }
    if !failed.is_empty() {
        // a task cancelled or killed after its stage committed leaves no missing stage of its
        // own, only dependents that never ran: name it from its log
        let mut cancelled = Vec::new();
        for j in &sub.jobs {
            for (t, nodes) in j.tasks.iter().enumerate() {
                let log = j.task_log(t);
                let text = std::fs::read_to_string(&log).unwrap_or_default();
                if text.contains("CANCELLED") || text.contains("Killed") {
                    let names: Vec<&str> = nodes.iter().map(|&i| engine.graph.nodes[i].name.as_str()).collect();
                    cancelled.push(format!("{} (job {}_{t}; log {log})", names.join(", "), j.job_id));
                }
            }
        }
        let why = if cancelled.is_empty() {
            String::new()
        } else {
            format!("\ncancelled or killed (their dependents never ran):\n  {}", cancelled.join("\n  "))
        };
        bail!("{} stage(s) did not complete on Slurm:\n  {}{why}", failed.len(), failed.join("\n  "));
    }
    ui.line(&format!("slurm: all {total} stages built in {:.1} s", t0.elapsed().as_secs_f64()));
    Ok(())
}

/// The entry point of one array task: build the task's nodes (inputs must exist).
pub fn exec_node(store: &Store, reg: &Registry, plan: &str, tasks_file: &Path, index: usize) -> Result<()> {
    let path = store.root.join("plans").join(format!("{plan}.json"));
    let pf: PlanFile =
        serde_json::from_slice(&std::fs::read(&path).with_context(|| format!("reading {}", path.display()))?)?;
    let g = pf.graph(reg)?;
    let tasks: Vec<Vec<usize>> = serde_json::from_slice(
        &std::fs::read(tasks_file).with_context(|| format!("reading {}", tasks_file.display()))?,
    )?;
    let mine = tasks.get(index).ok_or_else(|| anyhow!("task index {index} out of range ({} tasks)", tasks.len()))?;
    let engine = Engine { graph: &g, registry: reg, store };
    let ui = Ui::new(false);
    for &i in mine {
        engine.build(&[i], &BuildOptions { jobs: 1, force: false, only_roots: true, keep_going: false }, &ui)?;
    }
    Ok(())
}

/// Text for `episcale status`.
pub fn status(store: &Store, reg: &Registry) -> Result<String> {
    let p = store.root.join("plans").join("last-submission.json");
    let sub: Submission = serde_json::from_slice(
        &std::fs::read(&p).with_context(|| format!("no Slurm submission recorded ({})", p.display()))?,
    )
    .with_context(|| format!("reading {}: not a submission record (truncated or edited?)", p.display()))?;
    let plan = store.root.join("plans").join(format!("{}.json", sub.plan));
    let pf: PlanFile =
        serde_json::from_slice(&std::fs::read(&plan).with_context(|| format!("reading {}", plan.display()))?)
            .with_context(|| format!("reading {}: not a plan file (truncated or edited?)", plan.display()))?;
    let g = pf.graph(reg)?;
    let engine = Engine { graph: &g, registry: reg, store };
    let ids: Vec<String> = sub.jobs.iter().map(|j| j.job_id.clone()).collect();
    let q = queue(&ids).unwrap_or_default();
    let mut s = format!("plan {} ({} array job(s))\n", sub.plan, sub.jobs.len());
    for j in &sub.jobs {
        let n: usize = j.tasks.iter().map(|t| t.len()).sum();
        let built = j.tasks.iter().flatten().filter(|&&i| node_built(&engine, i).unwrap_or(false)).count();
        let states: Vec<String> = q
            .iter()
            .filter(|(id, _, _)| id.starts_with(&j.job_id))
            .map(|(id, st, r)| format!("{id} {st} {r}"))
            .collect();
        s.push_str(&format!(
            "  level {} {:<10} job {:<8} {built}/{n} built{}\n",
            j.level,
            j.class,
            j.job_id,
            if states.is_empty() { String::new() } else { format!("; queue: {}", states.join(", ")) }
        ));
    }
    Ok(s)
}

/// One word for /bin/sh whatever `s` holds: in single quotes, each `'` written as `'\''`.
pub fn sh_quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', "'\\''"))
}

pub fn default_exe() -> Result<PathBuf> {
    std::env::current_exe().context("finding the episcale executable")
}

#[cfg(test)]
mod tests {
    #[test]
    fn quoted_words_reach_the_command_unchanged() {
        // a space, a command separator, a quote, a variable and a glob: /bin/sh prints each back
        for w in ["/tmp/a cache", "x;touch /tmp/episcale-pwned;", "it's", "$HOME", "*", ""] {
            let o = std::process::Command::new("sh")
                .arg("-c")
                .arg(format!("printf %s {}", super::sh_quote(w)))
                .output()
                .unwrap();
            assert_eq!(String::from_utf8(o.stdout).unwrap(), w);
        }
        assert!(!std::path::Path::new("/tmp/episcale-pwned").exists());
    }
}
