//! `episcale decide`: the decision campaign of paper.toml's `[decide]`, a two-stage design
//! (`analysis::twostage`) run as ordinary cached stages.
//!
//! 1. Plan: for each listed claim, the runs of stage 1 (`pilot_runs` fresh seeds per start at
//!    `decide.t_end`) and a prediction of stage 2 from the preset's cached runs (their spread
//!    taken as stage 1's), priced from the cached runs' measured CPU time; claims are served in
//!    their listed order while the budget lasts. The plan prints before anything runs.
//! 2. Stage 1 runs; its stationary runs fix, per claim and start, the total N (Stein). The
//!    fixed second stage is written (`decide.json`, `stage_2`) before any of its runs; it runs
//!    only the starts that Stein's N can serve (a start whose N is beyond max_runs gets none).
//! 3. Stage 2 runs its fresh seeds; each claim is decided per start on all stationary runs
//!    with stage 1's spread, and over the starts as an intersection (every start must agree).
//!
//! Simulations and panels are the cache's, so a campaign resumes where it stopped; with
//! `--executor slurm` each stage's simulations go to the cluster. `decide.json` holds runs and
//! verdicts only (no timings): the same runs give the same bytes.

use super::{figures_dir_of, load, read_view, store_of};
use crate::analysis::twostage::{self, Pilot, Rule};
use crate::analysis::verdict::Verdict;
use crate::claims::{self, PanelView};
use crate::cli::{ConfigArgs, Executor};
use crate::config::{ClaimRule, DecideCfg, Loaded};
use crate::model::run::RunSpec;
use crate::pipeline::{slurm, BuildOptions, Engine, Freshness, NodeIx, Store, Ui};
use crate::plan::{plan, Plan};
use crate::stages::StageId;
use anyhow::{anyhow, bail, Context, Result};
use serde::Serialize;
use std::collections::{BTreeMap, BTreeSet};

/// The two-stage rule of a claim, and what N powers against.
fn rule_of(c: &crate::config::Claim, d: &DecideCfg, name: &str) -> Result<(Rule, f64)> {
    Ok(match c.rule {
        ClaimRule::Positive => (Rule::Positive, d.effects[name]),
        ClaimRule::Negative => (Rule::Negative, d.effects[name]),
        ClaimRule::Near => {
            let (centre, tolerance) = (
                c.paper.ok_or_else(|| anyhow!("claim `{name}`: a near claim without `paper`"))?,
                c.tolerance.ok_or_else(|| anyhow!("claim `{name}`: a near claim without `tolerance`"))?,
            );
            (Rule::Near { centre, tolerance }, tolerance)
        }
        _ => bail!("claim `{name}`: rule {:?} is not a two-stage rule", c.rule),
    })
}

/// The configuration of one stage: the preset with the stage's seeds and run length in every
/// scenario, and with `start` only that start.
fn stage_config(
    cfg: &ConfigArgs,
    base: &Loaded,
    first_seed: u64,
    runs: usize,
    t_end: f64,
    start: Option<&str>,
) -> Result<Loaded> {
    let seeds: Vec<String> = (0..runs as u64).map(|i| (first_seed + i).to_string()).collect();
    let seeds = format!("[{}]", seeds.join(", "));
    let mut sets = cfg.sets.clone();
    sets.push(format!("numerics.seeds={seeds}"));
    sets.push(format!("numerics.t_end={t_end}"));
    if let Some(s) = start {
        sets.push(format!("numerics.starts=[\"{s}\"]"));
    }
    for name in base.config.scenarios.keys() {
        sets.push(format!("scenarios.{name}.numerics.seeds={seeds}"));
        sets.push(format!("scenarios.{name}.numerics.t_end={t_end}"));
        if let Some(s) = start {
            sets.push(format!("scenarios.{name}.numerics.starts=[\"{s}\"]"));
        }
    }
    Ok(crate::config::load(&cfg.config, Some(&base.preset), &sets)?)
}

/// The simulations behind some panels: node index, run spec, and cache key when cached.
fn simulations(engine: &Engine, roots: &[NodeIx]) -> Result<Vec<(NodeIx, RunSpec, Option<crate::pipeline::CacheKey>)>> {
    let mut out = Vec::new();
    for (i, f) in engine.explain(roots)? {
        let node = &engine.graph.nodes[i];
        if node.stage != StageId::Simulate.as_str() {
            continue;
        }
        let spec: RunSpec = serde_json::from_value(node.params.clone())?;
        let key = match f {
            Freshness::Fresh(k) => Some(k),
            Freshness::Dirty(_) => None,
        };
        out.push((i, spec, key));
    }
    Ok(out)
}

/// Cell-node updates per CPU-second of the cached ones of some simulations, sorted.
fn run_rates(store: &Store, sims: &[(NodeIx, RunSpec, Option<crate::pipeline::CacheKey>)]) -> Vec<f64> {
    let mut rates: Vec<f64> = sims
        .iter()
        .filter_map(|(_, s, k)| {
            let cpu = store.manifest(k.as_ref()?).and_then(|m| m.cpu_seconds).filter(|c| *c > 0.0)?;
            Some(s.cell_node_updates() / cpu)
        })
        .collect();
    rates.sort_by(f64::total_cmp);
    rates
}

fn cpu_h_at(updates: f64, rate: f64) -> f64 {
    updates / rate / 3600.0
}

/// Panel roots of `names` in a plan.
fn roots_of(p: &Plan, names: &BTreeSet<&str>) -> Result<Vec<NodeIx>> {
    names
        .iter()
        .map(|n| p.panels.get(*n).copied().ok_or_else(|| anyhow!("panel `{n}` is not available on this preset")))
        .collect()
}

/// Views of panels, read only when cached (None otherwise).
pub(crate) fn cached_views(
    engine: &Engine,
    store: &Store,
    p: &Plan,
    names: &BTreeSet<&str>,
) -> Result<BTreeMap<String, PanelView>> {
    let mut out = BTreeMap::new();
    for n in names {
        let Some(&r) = p.panels.get(*n) else { continue };
        let ex = engine.explain(&[r])?;
        if let Some((_, Freshness::Fresh(k))) = ex.iter().find(|(i, _)| *i == r) {
            out.insert(n.to_string(), read_view(store, k, n)?.0);
        }
    }
    Ok(out)
}

/// Build panels (their simulations on Slurm first when asked) and read them.
fn build_views(
    engine: &Engine,
    store: &Store,
    p: &Plan,
    names: &BTreeSet<&str>,
    jobs: usize,
    executor: Executor,
    loaded: &Loaded,
    ui: &Ui,
) -> Result<BTreeMap<String, PanelView>> {
    let roots = roots_of(p, names)?;
    if executor == Executor::Slurm {
        slurm::build(engine, &roots, &loaded.config.slurm, &slurm::default_exe()?, false, ui)?;
    }
    let rep = engine.build(&roots, &BuildOptions { jobs, force: false, only_roots: false, keep_going: true }, ui)?;
    if let Some((node, e)) = rep.failed.first() {
        bail!("stage `{node}` failed: {e}");
    }
    let v = cached_views(engine, store, p, names)?;
    if let Some(n) = names.iter().find(|n| !v.contains_key(**n)) {
        bail!("panel `{n}` did not build");
    }
    Ok(v)
}

#[derive(Debug, Clone, Serialize)]
struct StartResult {
    start: String,
    /// Stage 1: runs, runs shown stationary with a value, and their mean and sd.
    stage1_runs: usize,
    pilot: Option<Pilot>,
    /// Stationary runs in all that Stein's rule asks for (None: no pilot, or beyond max_runs).
    planned_total: Option<usize>,
    /// After stage 2: stationary runs used, their mean, the interval and its verdict.
    used: Option<usize>,
    mean: Option<f64>,
    interval: Option<[f64; 2]>,
    verdict: Option<Verdict>,
}

#[derive(Debug, Clone, Serialize)]
struct ClaimResult {
    claim: String,
    rule: Rule,
    effect: f64,
    unit: String,
    panels: Vec<String>,
    per_start: Vec<StartResult>,
    verdict: Verdict,
    reason: String,
    /// Whether the budget served its stage 2 (otherwise its pilot and N only).
    in_budget: bool,
}

#[derive(Debug, Serialize)]
struct Campaign<'a> {
    preset: String,
    design: &'static str,
    decide: &'a DecideCfg,
    /// Stage 2's runs per scenario and start (`scenario/start`; seeds count up from
    /// decide.seeds[1]), fixed by stage 1: a start whose N is beyond max_runs runs none.
    stage_2: BTreeMap<String, usize>,
    claims: Vec<ClaimResult>,
    /// Claims the budget or max_runs leaves open, with the runs they would need.
    open: Vec<String>,
}

/// Runs per start that stage 2 asks for: the stationary runs still missing, over stage 1's
/// fraction of stationary runs (a run the stationarity test rejects counts for nothing).
fn stage2_requests(p: &Pilot, total: usize, stage1_runs: usize) -> usize {
    let missing = total.saturating_sub(p.runs);
    let frac = p.runs as f64 / stage1_runs.max(1) as f64;
    (missing as f64 / frac).ceil() as usize
}

/// Stein's plan of one start from its stage-1 values: the pilot, the total N (None beyond
/// max_runs) and the runs stage 2 asks for.
fn stein_plan(
    v: &[Option<f64>],
    rule: Rule,
    effect: f64,
    level: f64,
    d: &DecideCfg,
) -> (Option<Pilot>, Option<usize>, Option<usize>) {
    let pilot = Pilot::of(v);
    let total = pilot.and_then(|p| twostage::total_runs(&p, rule, effect, level, d.power, d.max_runs));
    let more = pilot.zip(total).map(|(p, n)| stage2_requests(&p, n, v.len()));
    (pilot, total, more)
}

/// Seeds are never reused: the preset's runs (which only predict) stay out of the stages.
fn check_seeds(loaded: &Loaded, d: &DecideCfg) -> Result<()> {
    let span = d.seed_span();
    let mut used: Vec<u64> = loaded.config.numerics.seeds.clone();
    used.extend(loaded.config.scenarios.values().filter_map(|s| s.numerics.seeds.clone()).flatten());
    if let Some(s) = used.iter().find(|s| d.seeds.iter().any(|a| **s >= *a && **s < a + span)) {
        bail!(
            "error in {} (preset `{}`): `decide.seeds` must give ranges [{a}, {}) and [{b}, {}) that no seed of numerics.seeds or a scenario uses, found seed {s} inside them",
            loaded.path.display(),
            loaded.preset,
            d.seeds[0] + span,
            d.seeds[1] + span,
            a = d.seeds[0],
            b = d.seeds[1]
        );
    }
    Ok(())
}

/// What the campaign's phases share: the preset, its design and the test level.
struct Ctx<'a> {
    loaded: &'a Loaded,
    d: &'a DecideCfg,
    level: f64,
}

impl Ctx<'_> {
    fn claim(&self, name: &str) -> &crate::config::Claim {
        &self.loaded.config.claims[name]
    }

    fn scenario_of(&self, panel: &str) -> &str {
        self.loaded.config.panels[panel].scenario.as_deref().unwrap_or("base")
    }
}

/// Per start of one claim, the runs stage 2 is predicted to ask for and the basis of that
/// prediction: stage 1's own runs where they are cached (what `decide` will fix), else the
/// preset's runs, their spread taken as stage 1's.
fn predict_stage_2(
    ctx: &Ctx,
    name: &str,
    views0: &BTreeMap<String, PanelView>,
    views1: Option<&BTreeMap<String, PanelView>>,
) -> Result<Vec<(String, Option<usize>, String)>> {
    let (c, d) = (ctx.claim(name), ctx.d);
    let (rule, effect) = rule_of(c, d, name)?;
    if let Some(views1) = views1 {
        return Ok(claims::run_values(&c.statistic, &|p| views1.get(p).cloned())?
            .into_iter()
            .map(|(start, vals)| {
                let n_runs = vals.len();
                let (pilot, total, more) = stein_plan(&vals, rule, effect, ctx.level, d);
                let basis = match (pilot, total) {
                    (Some(p), Some(n)) => {
                        format!("stage 1 (cached): sd {:.4} of {} of {n_runs} runs, N = {n}", p.sd, p.runs)
                    }
                    (Some(p), None) => format!(
                        "stage 1 (cached): sd {:.4} of {} of {n_runs} runs, N beyond max_runs = {}",
                        p.sd, p.runs, d.max_runs
                    ),
                    (None, _) => format!("stage 1 (cached): under 2 of {n_runs} runs stationary"),
                };
                (start, more, basis)
            })
            .collect());
    }
    Ok(match claims::run_values(&c.statistic, &|p| views0.get(p).cloned()) {
        Ok(v) => v
            .into_iter()
            .map(|(start, vals)| {
                let n_runs = vals.len();
                match Pilot::of(&vals) {
                    Some(p) => {
                        let assumed = Pilot { runs: d.pilot_runs, ..p };
                        let n = twostage::total_runs(&assumed, rule, effect, ctx.level, d.power, d.max_runs);
                        let frac = (p.runs as f64 / n_runs.max(1) as f64).max(0.25);
                        let more = n.map(|n| ((n.saturating_sub(d.pilot_runs)) as f64 / frac).ceil() as usize);
                        (start, more, format!("sd {:.4} of {} of {} cached runs", p.sd, p.runs, n_runs))
                    }
                    None => (start, None, format!("{} cached runs, under 2 stationary with a value", n_runs)),
                }
            })
            .collect(),
        Err(e) => vec![("-".into(), None, format!("no cached runs to predict from ({e})"))],
    })
}

/// The plan, printed before anything runs: per listed claim its stage 1 and predicted stage 2
/// with their price, served in the listed order while `cpu_h_budget` lasts. The claims the
/// budget serves, and a line per claim it leaves open.
fn print_plan(
    ctx: &Ctx,
    (p1, e1): (&Plan, &Engine),
    views0: &BTreeMap<String, PanelView>,
    views1: &BTreeMap<String, PanelView>,
    rate: f64,
    cpu_h_budget: f64,
) -> Result<(Vec<String>, Vec<String>)> {
    let d = ctx.d;
    let mut left = cpu_h_budget;
    let mut counted: BTreeSet<NodeIx> = BTreeSet::new();
    let mut served: Vec<String> = Vec::new();
    let mut open: Vec<String> = Vec::new();
    println!("{:<26} {:<8} {:>9} {:>14} {:>10}  {}", "claim", "start", "stage 1", "stage 2 (pred)", "CPU-h", "basis");
    for name in &d.claims {
        let names: BTreeSet<&str> = ctx.claim(name).panels().into_iter().collect();
        let sims = simulations(e1, &roots_of(p1, &names)?)?;
        let new: Vec<&(NodeIx, RunSpec, Option<_>)> = sims.iter().filter(|(i, _, _)| !counted.contains(i)).collect();
        let u1: f64 = new.iter().filter(|(_, _, k)| k.is_none()).map(|(_, s, _)| s.cell_node_updates()).sum();
        let per_run = sims.first().map(|(_, s, _)| s.cell_node_updates()).unwrap_or(0.0);
        let stage1_done = names.iter().all(|p| views1.contains_key(*p));
        let pred = predict_stage_2(ctx, name, views0, stage1_done.then_some(views1))?;
        // stage 2 runs only the starts whose N is finite, each its own number of runs
        let per_start_runs = sims.len() as f64 / (d.pilot_runs * pred.len().max(1)) as f64;
        let u2 = pred.iter().filter_map(|x| x.1).fold(0.0, |u, m| u + m as f64 * per_run * per_start_runs);
        let cost = cpu_h_at(u1 + u2, rate);
        for (i, (start, more, basis)) in pred.iter().enumerate() {
            println!(
                "{:<26} {:<8} {:>9} {:>14} {:>10}  {}",
                if i == 0 { name.as_str() } else { "" },
                start,
                d.pilot_runs,
                more.map(|m| m.to_string()).unwrap_or_else(|| if stage1_done { "-" } else { "stage 1 says" }.into()),
                if i == 0 { format!("{cost:.2}") } else { String::new() },
                basis
            );
        }
        if cost <= left {
            left -= cost;
            counted.extend(new.iter().map(|x| x.0));
            served.push(name.clone());
        } else {
            println!("stays open: {name}: {cost:.2} CPU-h predicted, beyond the {left:.2} CPU-h left of the budget");
            open.push(format!("{name}: beyond the budget before stage 1"));
        }
    }
    println!("within the budget: {}", if served.is_empty() { "none".to_string() } else { served.join(", ") });
    Ok((served, open))
}

/// One claim after stage 1: per start its pilot and Stein's N, and the runs stage 2 wants
/// (summed over starts). A claim the budget serves adds its wants to `stage_2`, per
/// scenario and start (the largest want of a scenario and start serves every claim in it).
fn pilot_result(
    ctx: &Ctx,
    name: &str,
    views1: &BTreeMap<String, PanelView>,
    in_budget: bool,
    stage_2: &mut BTreeMap<String, usize>,
) -> Result<(ClaimResult, usize)> {
    let c = ctx.claim(name);
    let (rule, effect) = rule_of(c, ctx.d, name)?;
    let vals = claims::run_values(&c.statistic, &|p| views1.get(p).cloned())
        .with_context(|| format!("claim `{name}` on stage 1"))?;
    let mut wanted = 0usize;
    let mut per_start = Vec::new();
    for (start, v) in vals {
        let (pilot, planned_total, more) = stein_plan(&v, rule, effect, ctx.level, ctx.d);
        if let Some(m) = more {
            wanted += m;
            if in_budget {
                for panel in c.panels() {
                    let e = stage_2.entry(format!("{}/{start}", ctx.scenario_of(panel))).or_insert(0);
                    *e = (*e).max(m);
                }
            }
        }
        per_start.push(StartResult {
            start,
            stage1_runs: v.len(),
            pilot,
            planned_total,
            used: None,
            mean: None,
            interval: None,
            verdict: None,
        });
    }
    let result = ClaimResult {
        claim: name.to_string(),
        rule,
        effect,
        unit: c.unit.clone(),
        panels: c.panels().iter().map(|s| s.to_string()).collect(),
        per_start,
        verdict: Verdict::Unresolved,
        reason: String::new(),
        in_budget,
    };
    Ok((result, wanted))
}

/// Why a claim whose stage 2 the budget does not serve stays open, per start.
fn beyond_budget(r: &ClaimResult, max_runs: usize) -> String {
    let per: Vec<String> = r
        .per_start
        .iter()
        .map(|s| match (s.pilot, s.planned_total) {
            (None, _) => format!("{}: under 2 stationary runs in stage 1", s.start),
            (Some(_), None) => format!("{}: N beyond max_runs = {max_runs}", s.start),
            (Some(p), Some(n)) => format!("{}: N = {n} ({} more runs)", s.start, stage2_requests(&p, n, s.stage1_runs)),
        })
        .collect();
    format!("{}: stage 2 beyond the budget; {}", r.claim, per.join(", "))
}

/// Decide one claim on stage 1 and its starts' stage 2: per start the Stein interval over
/// every stationary run with stage 1's spread, then over the starts (every start must agree).
fn decide_claim(
    ctx: &Ctx,
    r: &mut ClaimResult,
    views1: &BTreeMap<String, PanelView>,
    views2: &BTreeMap<String, BTreeMap<String, PanelView>>,
) -> Result<()> {
    let c = ctx.claim(&r.claim);
    // each start's stage 2 from its own build (a start built alone is that build's only start)
    let mut v2: BTreeMap<String, Vec<Option<f64>>> = BTreeMap::new();
    for (start, views) in views2 {
        if r.panels.iter().all(|p| views.contains_key(p)) {
            for (s, vals) in claims::run_values(&c.statistic, &|p| views.get(p).cloned())? {
                if &s == start {
                    v2.insert(s, vals);
                }
            }
        }
    }
    let v1: BTreeMap<String, Vec<Option<f64>>> =
        claims::run_values(&c.statistic, &|p| views1.get(p).cloned())?.into_iter().collect();
    let mut reasons = Vec::new();
    for s in &mut r.per_start {
        let (Some(p), Some(_)) = (s.pilot, s.planned_total) else {
            reasons.push(match s.pilot {
                None => format!("{}: stage 1 gave under 2 stationary runs with a value", s.start),
                Some(_) => format!("{}: Stein's N exceeds max_runs = {}", s.start, ctx.d.max_runs),
            });
            continue;
        };
        let all: Vec<f64> = v1[&s.start]
            .iter()
            .chain(v2.get(&s.start).into_iter().flatten())
            .flatten()
            .copied()
            .filter(|x| x.is_finite())
            .collect();
        let mean = all.iter().sum::<f64>() / all.len() as f64;
        let (lo, hi) = twostage::interval(&p, mean, all.len(), ctx.level);
        let v = twostage::decide(r.rule, (lo, hi));
        reasons.push(format!(
            "{}: {mean:.3} [{lo:.3}, {hi:.3}] over {} runs (N = {}) -> {}",
            s.start,
            all.len(),
            s.planned_total.unwrap_or(0),
            v.as_str()
        ));
        (s.used, s.mean, s.interval, s.verdict) = (Some(all.len()), Some(mean), Some([lo, hi]), Some(v));
    }
    let vs: Vec<Verdict> = r.per_start.iter().map(|s| s.verdict.unwrap_or(Verdict::Unresolved)).collect();
    r.verdict = twostage::combine(&vs);
    r.reason = reasons.join("; ");
    Ok(())
}

pub fn decide(cfg: &ConfigArgs, jobs: usize, budget_h: f64, dry_run: bool, executor: Executor) -> Result<i32> {
    let loaded = load(cfg)?;
    let d = loaded
        .config
        .decide
        .clone()
        .ok_or_else(|| anyhow!("error in {}: no [decide] table (the campaign's design)", loaded.path.display()))?;
    check_seeds(&loaded, &d)?;
    let ui = Ui::new(cfg.quiet);
    let registry = crate::stages::registry();
    let store = store_of(&loaded);
    let ctx = Ctx { loaded: &loaded, d: &d, level: 0.05 };
    let cores = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1) as f64;

    // the preset's cached runs: the rate that prices a run, and the spread that predicts stage 2
    let p0 = plan(&loaded)?;
    let e0 = Engine { graph: &p0.graph, registry: &registry, store: &store };
    let all_panels: BTreeSet<&str> = d.claims.iter().flat_map(|c| ctx.claim(c).panels()).collect();
    let rates = run_rates(&store, &simulations(&e0, &roots_of(&p0, &all_panels)?)?);
    let (rate, rate_source) = match rates.get(rates.len() / 2) {
        Some(r) => (*r, format!("the median of {} cached runs of preset `{}`", rates.len(), loaded.preset)),
        None => (60e6, "assumed: no cached run of these panels to measure from".to_string()),
    };
    let views0 = cached_views(&e0, &store, &p0, &all_panels)?;

    let s1 = stage_config(cfg, &loaded, d.seeds[0], d.pilot_runs, d.t_end, None)?;
    let p1 = plan(&s1)?;
    let e1 = Engine { graph: &p1.graph, registry: &registry, store: &store };
    // stage 1's panels where they are cached: the plan then prices stage 2 from them
    let views1 = cached_views(&e1, &store, &p1, &all_panels)?;

    println!(
        "episcale decide: preset `{}`; Stein's two-stage design, stage 1 = {} runs per start at t = {} (seeds from {}), stage 2 from seed {}; power {} at the declared effect; 95 % intervals",
        loaded.preset, d.pilot_runs, d.t_end, d.seeds[0], d.seeds[1], d.power
    );
    println!(
        "budget {budget_h:.2} h on {cores} cores = {:.2} CPU-h; a run priced at {:.0} M cell-node updates per CPU-second ({rate_source})",
        budget_h * cores,
        rate / 1e6
    );
    let (served, mut open) = print_plan(&ctx, (&p1, &e1), &views0, &views1, rate, budget_h * cores)?;
    if dry_run || served.is_empty() {
        return Ok(0);
    }

    // stage 1
    let names1: BTreeSet<&str> = served.iter().flat_map(|c| ctx.claim(c).panels()).collect();
    let views1 = build_views(&e1, &store, &p1, &names1, jobs, executor, &s1, &ui)?;
    let mut results: Vec<ClaimResult> = Vec::new();
    let mut stage_2: BTreeMap<String, usize> = BTreeMap::new();
    // every listed claim whose panels stage 1 built gets its pilot and N; stage 2 runs for
    // those the budget serves, the others say what their stage 2 would cost
    let rates1 = run_rates(&store, &simulations(&e1, &roots_of(&p1, &names1)?)?);
    let rate = rates1.get(rates1.len() / 2).copied().unwrap_or(rate);
    for name in d.claims.iter().filter(|c| ctx.claim(c).panels().iter().all(|p| names1.contains(p))) {
        let in_budget = served.contains(name);
        let (r, wanted) = pilot_result(&ctx, name, &views1, in_budget, &mut stage_2)?;
        if !in_budget {
            // the price of its runs: one more run of this claim's own scenario each
            let own: BTreeSet<&str> = ctx.claim(name).panels().into_iter().collect();
            let per_run =
                simulations(&e1, &roots_of(&p1, &own)?)?.first().map(|x| x.1.cell_node_updates()).unwrap_or(0.0);
            // the JSON holds runs, the terminal their price too (a timing: never committed)
            let line = beyond_budget(&r, d.max_runs);
            println!(
                "stays open: {line}: {wanted} runs, {:.2} CPU-h at {:.0} M cell-node updates per CPU-second",
                cpu_h_at(wanted as f64 * per_run, rate),
                rate / 1e6
            );
            open.retain(|o| !o.starts_with(&format!("{name}:")));
            open.push(line);
        }
        results.push(r);
    }
    let out_dir = figures_dir_of(&loaded);
    let write = |campaign: &Campaign| -> Result<()> {
        std::fs::create_dir_all(&out_dir)?;
        crate::stages::write_json(&out_dir.join("decide.json"), &serde_json::to_value(campaign)?)
    };
    // the second stage is fixed (and written) before any of its runs
    let mut campaign = Campaign {
        preset: loaded.preset.clone(),
        design: "Stein two-stage: N from stage 1's sd, final interval with stage 1's sd and dof; starts decided each on its own, reproduced when all agree",
        decide: &d,
        stage_2: stage_2.clone(),
        claims: results.clone(),
        open: open.clone(),
    };
    write(&campaign)?;
    let n2: usize = stage_2.values().sum();
    println!("stage 2 (fixed by stage 1): {n2} runs ({stage_2:?}; a start whose N is beyond max_runs runs none)");
    // per start, the runs of the scenarios that asked for it (each scenario its own number
    // would need a configuration each; the largest serves them all)
    let mut per_start: BTreeMap<String, (usize, BTreeSet<String>)> = BTreeMap::new();
    for (k, n) in stage_2.iter().filter(|(_, n)| **n > 0) {
        let (sc, start) = k.split_once('/').expect("stage_2 keys are scenario/start");
        let e = per_start.entry(start.to_string()).or_default();
        e.0 = e.0.max(*n);
        e.1.insert(sc.to_string());
    }
    // the panels each start's stage 2 builds: those of the served claims in its scenarios
    let mut views2: BTreeMap<String, BTreeMap<String, PanelView>> = BTreeMap::new();
    for (start, (n, scenarios)) in &per_start {
        let s2 = stage_config(cfg, &loaded, d.seeds[1], *n, d.t_end, Some(start))?;
        let p2 = plan(&s2)?;
        let e2 = Engine { graph: &p2.graph, registry: &registry, store: &store };
        let names2: BTreeSet<&str> = results
            .iter()
            .filter(|r| r.in_budget && r.per_start.iter().any(|s| &s.start == start && s.planned_total.is_some()))
            .flat_map(|r| r.panels.iter().map(|s| s.as_str()))
            .filter(|p| scenarios.contains(ctx.scenario_of(p)))
            .collect();
        let u: f64 = simulations(&e2, &roots_of(&p2, &names2)?)?
            .iter()
            .filter(|x| x.2.is_none())
            .map(|x| x.1.cell_node_updates())
            .sum();
        println!("stage 2, {start} start: {n} runs per scenario ({scenarios:?}), {:.2} CPU-h", cpu_h_at(u, rate));
        views2.insert(start.clone(), build_views(&e2, &store, &p2, &names2, jobs, executor, &s2, &ui)?);
    }

    for r in results.iter_mut().filter(|r| r.in_budget) {
        decide_claim(&ctx, r, &views1, &views2)?;
        println!("{} ({}): {}", r.claim, r.verdict.as_str(), r.reason);
    }
    campaign.claims = results;
    write(&campaign)?;
    println!("wrote {}", out_dir.join("decide.json").display());
    Ok(0)
}

#[cfg(test)]
mod tests {
    use crate::cli::parse_budget;

    #[test]
    fn budgets_read_with_units() {
        assert_eq!(parse_budget("4h"), Ok(4.0));
        assert_eq!(parse_budget("90m"), Ok(1.5));
        assert_eq!(parse_budget("1800s"), Ok(0.5));
        assert_eq!(parse_budget("2"), Ok(2.0));
        assert!(parse_budget("4d").unwrap_err().contains("unit"));
        assert!(parse_budget("-1h").is_err());
        assert!(parse_budget("h").is_err());
    }
}
