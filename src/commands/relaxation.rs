//! `episcale relaxation`: the lifetime of the box-scale density modes against the box, from
//! paper.toml's `[relaxation]` (declared before its runs): runs from one start at several
//! boxes (ordinary cached `simulate` stages: resumable, shared with any panel or campaign run
//! of the same spec), each run's shell powers S(q, t) fitted by S_inf + A exp(-t / tau)
//! (`analysis::relaxation`), and the exponent of tau ~ L^z with its 95 % interval against the
//! declared null. Writes `relaxation.json` and the figures `relaxation_decay` and
//! `relaxation_tau` (PNG, SVG) into the preset's figures folder. Prints the runs and their
//! price before anything runs; `--dry-run` stops there.

use super::{figures_dir_of, load};
use crate::analysis::relaxation::{self, Decay, PowerLaw};
use crate::cli::ConfigArgs;
use crate::figures::{line_plot, LinePlot, Series, PALETTE};
use anyhow::{anyhow, Result};
use plotters::prelude::SeriesLabelPosition;
use serde::Serialize;

const LEVEL: f64 = 0.05;

#[derive(Debug, Serialize)]
struct RunFit {
    run: String,
    seed: u64,
    /// Per declared shell: its |n|^2, q (rad/D) and the fitted decay.
    shells: Vec<ShellFit>,
}

#[derive(Debug, Serialize)]
struct ShellFit {
    k2: i64,
    q_per_d: f64,
    /// The declared fit (S_inf free) and the alternative with S_inf >= 0.
    decay: Option<Decay>,
    decay_nonneg: Option<Decay>,
}

#[derive(Debug, Serialize)]
struct BoxResult {
    box_size: usize,
    box_d: f64,
    cells: usize,
    runs: Vec<RunFit>,
    /// Per shell: runs with a counted tau, their geometric mean and its 95 % interval (tau).
    shells: Vec<ShellSummary>,
    /// Time (tau) and the mean over runs of the lowest shell's power, one value per frame.
    time: Vec<f64>,
    mean_power: Vec<f64>,
}

#[derive(Debug, Serialize)]
struct ShellSummary {
    k2: i64,
    counted: usize,
    tau: Option<f64>,
    interval: Option<[f64; 2]>,
}

#[derive(Debug, Serialize)]
struct Report<'a> {
    preset: String,
    declared: &'a crate::config::RelaxationCfg,
    rule: &'static str,
    boxes: Vec<BoxResult>,
    /// Per shell: tau ~ L^z over every run with a counted tau.
    exponent_in_l: Vec<(i64, Option<PowerLaw>)>,
    /// The lowest shell's exponent with S_inf >= 0 (the alternative reading).
    exponent_in_l_nonneg: Option<PowerLaw>,
    /// tau ~ q^-z over every run and shell: whether the lifetime is a function of q alone.
    exponent_in_q: Option<PowerLaw>,
    verdict: String,
}

fn sig(x: f64) -> f64 {
    crate::summary::sig(x, 5)
}

/// The counted taus of shell `si` over some runs, from the fit `pick` reads.
fn counted_taus(runs: &[RunFit], si: usize, pick: fn(&ShellFit) -> Option<Decay>) -> Vec<f64> {
    runs.iter().filter_map(|f| pick(&f.shells[si]).filter(|d| d.counted).map(|d| d.tau)).collect()
}

fn declared(s: &ShellFit) -> Option<Decay> {
    s.decay
}

fn nonneg(s: &ShellFit) -> Option<Decay> {
    s.decay_nonneg
}

pub fn relaxation(cfg: &ConfigArgs, jobs: usize, dry_run: bool) -> Result<i32> {
    let loaded = load(cfg)?;
    let c = &loaded.config;
    let r = c.relaxation.clone().ok_or_else(|| {
        anyhow!("error in {}: no [relaxation] table (the measurement's design)", loaded.path.display())
    })?;
    let base = c.numerics_of(&r.scenario, &Default::default());
    let phys = c.physics_of(&r.scenario);
    let diameter = 2.0 * phys.radius;
    let mut m = super::MeasuredRuns::new(&loaded);
    // box and seed of each run of `m`, in its order
    let mut runs: Vec<(usize, u64)> = Vec::new();
    for (&l, &n) in r.boxes.iter().zip(&r.runs) {
        for seed in r.first_seed..r.first_seed + n as u64 {
            let mut num = base.clone();
            num.box_size = l;
            num.t_end = r.t_end;
            let spec = crate::plan::run_spec_from(phys, &num, seed, r.start);
            let name = format!("simulate/{}/L{l}/{}/seed{seed}", r.scenario, r.start.name());
            m.add(format!("L = {l}"), name, spec)?;
            runs.push((l, seed));
        }
    }
    println!(
        "episcale relaxation: preset `{}`, scenario `{}`, {} start, t = {} per run; tau ~ L^z against z = {}",
        loaded.preset,
        r.scenario,
        r.start.name(),
        r.t_end,
        r.null_exponent
    );
    m.price()?;
    if dry_run {
        return Ok(0);
    }
    let keys = m.build(jobs, cfg.quiet)?;

    let mut boxes: Vec<BoxResult> = Vec::new();
    for &l in &r.boxes {
        let mut fits = Vec::new();
        let mut curves: Vec<(Vec<f64>, Vec<f64>)> = Vec::new();
        let mut cells = 0;
        for (i, &(_, seed)) in runs.iter().enumerate().filter(|x| x.1 .0 == l) {
            let (_, ix, spec) = &m.runs[i];
            cells = spec.numerics.cells;
            let (time, powers) = m.shell_powers(i, &keys[i], &r.shells)?;
            let mut shells = Vec::new();
            for ((si, &k2), s) in r.shells.iter().enumerate().zip(powers) {
                let decay = relaxation::fit_decay(&time, &s);
                let decay_nonneg = relaxation::fit_decay_nonneg(&time, &s);
                if si == 0 {
                    curves.push((time.clone(), s));
                }
                let q = 2.0 * std::f64::consts::PI * (k2 as f64).sqrt() / l as f64 * diameter;
                shells.push(ShellFit { k2, q_per_d: sig(q), decay, decay_nonneg });
            }
            fits.push(RunFit { run: m.graph.nodes[*ix].name.clone(), seed, shells });
        }
        let summaries = r
            .shells
            .iter()
            .enumerate()
            .map(|(si, &k2)| {
                let taus = counted_taus(&fits, si, declared);
                let gm = relaxation::geometric_mean(&taus, LEVEL);
                ShellSummary { k2, counted: taus.len(), tau: gm.map(|x| sig(x.0)), interval: gm.map(|x| x.1.map(sig)) }
            })
            .collect();
        let frames = curves.iter().map(|c| c.1.len()).min().unwrap_or(0);
        let mean_power: Vec<f64> =
            (0..frames).map(|i| sig(curves.iter().map(|c| c.1[i]).sum::<f64>() / curves.len() as f64)).collect();
        let time: Vec<f64> =
            curves.first().map(|c| c.0[..frames].iter().map(|t| sig(*t)).collect()).unwrap_or_default();
        boxes.push(BoxResult {
            box_size: l,
            box_d: sig(l as f64 / diameter),
            cells,
            runs: fits,
            shells: summaries,
            time,
            mean_power,
        });
    }
    let exponent_in_l: Vec<(i64, Option<PowerLaw>)> = r
        .shells
        .iter()
        .enumerate()
        .map(|(si, &k2)| {
            let groups: Vec<(f64, Vec<f64>)> =
                boxes.iter().map(|b| (b.box_size as f64, counted_taus(&b.runs, si, declared))).collect();
            (k2, relaxation::power_law(&groups, LEVEL))
        })
        .collect();
    // one group per box and shell; groups of under 2 counted runs stay out
    let q_groups: Vec<(f64, Vec<f64>)> = boxes
        .iter()
        .flat_map(|b| {
            (0..r.shells.len()).map(move |si| (b.runs[0].shells[si].q_per_d, counted_taus(&b.runs, si, declared)))
        })
        .filter(|g| g.1.len() >= 2)
        .collect();
    let exponent_in_q = relaxation::power_law(&q_groups, LEVEL).map(|p| PowerLaw {
        exponent: -p.exponent,
        interval: [-p.interval[1], -p.interval[0]],
        ..p
    });
    let lowest = &exponent_in_l[0];
    let groups_nonneg: Vec<(f64, Vec<f64>)> =
        boxes.iter().map(|b| (b.box_size as f64, counted_taus(&b.runs, 0, nonneg))).collect();
    let exponent_in_l_nonneg = relaxation::power_law(&groups_nonneg, LEVEL);
    let inside = |p: &PowerLaw| p.interval[0] <= r.null_exponent && r.null_exponent <= p.interval[1];
    let uncounted: Vec<String> = boxes
        .iter()
        .filter(|b| b.shells[0].counted < 2)
        .map(|b| format!("L = {}: {} of {} runs counted", b.box_size, b.shells[0].counted, b.runs.len()))
        .collect();
    let verdict = match (&lowest.1, uncounted.is_empty()) {
        (_, false) => format!("unresolved: under 2 runs with a counted tau at {}", uncounted.join(", ")),
        (None, _) => "unresolved: no fit of the exponent".to_string(),
        (Some(p), true) => {
            let read = |p: &PowerLaw| {
                format!(
                    "z = {:.2} [{:.2}, {:.2}] (95 % CI, {} runs in {} boxes, {:.1} dof)",
                    p.exponent, p.interval[0], p.interval[1], p.runs, p.groups, p.dof
                )
            };
            let word = |p: &PowerLaw| if inside(p) { "consistent with" } else { "excludes" };
            match &exponent_in_l_nonneg {
                Some(a) if inside(a) == inside(p) => format!(
                    "{} at |n|^2 = {}: {} z = {}; with S_inf >= 0: {}",
                    read(p),
                    lowest.0,
                    word(p),
                    r.null_exponent,
                    read(a)
                ),
                Some(a) => format!(
                    "definition-dependent: {} at |n|^2 = {} {} z = {}, with S_inf >= 0 {} {} it",
                    read(p),
                    lowest.0,
                    word(p),
                    r.null_exponent,
                    read(a),
                    word(a)
                ),
                None => format!(
                    "{} at |n|^2 = {}: {} z = {}; with S_inf >= 0: no fit",
                    read(p),
                    lowest.0,
                    word(p),
                    r.null_exponent
                ),
            }
        }
    };
    println!("{verdict}");
    for b in &boxes {
        let s: Vec<String> = b
            .shells
            .iter()
            .map(|s| match (s.tau, s.interval) {
                (Some(t), Some(i)) => {
                    format!("|n|^2 = {}: tau {t:.0} [{:.0}, {:.0}] ({} runs)", s.k2, i[0], i[1], s.counted)
                }
                _ => format!("|n|^2 = {}: {} runs counted", s.k2, s.counted),
            })
            .collect();
        println!("  L = {} ({:.1} D): {}", b.box_size, b.box_d, s.join("; "));
    }
    if let Some(p) = &exponent_in_q {
        println!(
            "  tau ~ q^-z over every shell and box: z = {:.2} [{:.2}, {:.2}] ({} fits in {} groups, {:.1} dof)",
            p.exponent, p.interval[0], p.interval[1], p.runs, p.groups, p.dof
        );
    }
    let dir = figures_dir_of(&loaded);
    std::fs::create_dir_all(&dir)?;
    let report = Report {
        preset: loaded.preset.clone(),
        declared: &r,
        rule: "per run and shell: least squares of S(t) = S_inf + A exp(-t/tau) over the active frames (S_inf free; the alternative reading S_inf >= 0); tau counts when A > 0, inside the fit's grid and tau ln 2 <= t_end; z: least-squares slope of the boxes' mean ln tau on ln L, variance from each box's own spread over its counted runs, 95 % interval on Welch-Satterthwaite dof; every box needs 2 counted runs",
        boxes,
        exponent_in_l,
        exponent_in_l_nonneg,
        exponent_in_q,
        verdict,
    };
    crate::stages::write_json(&dir.join("relaxation.json"), &serde_json::to_value(&report)?)?;
    draw(&report, &dir, diameter)?;
    println!(
        "wrote {} and the figures relaxation_decay, relaxation_tau (PNG, SVG)",
        dir.join("relaxation.json").display()
    );
    Ok(0)
}

fn series(name: String, x: Vec<f64>, y: Vec<f64>, color: plotters::style::RGBColor, dashed: bool) -> Series {
    Series { name, x, y, err: vec![], err_lo: vec![], xerr: vec![], xerr_lo: vec![], hollow: vec![], dashed, color }
}

fn draw(r: &Report, dir: &std::path::Path, diameter: f64) -> Result<()> {
    let k2 = r.declared.shells[0];
    let mut curves = Vec::new();
    let mut behind = Vec::new();
    for (i, b) in r.boxes.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        let name = format!("L = {} ({:.1} D), mean of {} runs", b.box_size, b.box_d, b.runs.len());
        curves.push(series(name, b.time.clone(), b.mean_power.clone(), color, false));
        // each run's fitted decay, thin behind the mean
        for f in &b.runs {
            if let Some(d) = f.shells[0].decay {
                let y: Vec<f64> = b.time.iter().map(|t| d.s_inf + d.amplitude * (-t / d.tau).exp()).collect();
                behind.push(series(String::new(), b.time.clone(), y, color, false));
            }
        }
    }
    let plot = LinePlot {
        top_wavelength: false,
        title: format!("density mode |n|² = {k2} (q = 2π|n|/L), {} start", r.declared.start.name()),
        x_label: "t (τ)".into(),
        y_label: "density mode power S(q, t)".into(),
        log_x: false,
        log_y: true,
        series: curves,
        h_line: None,
        v_marks: vec![],
        note: Some("thick: mean over runs; thin: each run's fit S∞ + A exp(-t/τ)".into()),
        legend: SeriesLabelPosition::UpperRight,
        paper: vec![],
        behind,
        verdicts: vec![],
    };
    line_plot(&plot, dir, "relaxation_decay")?;

    // the declared statistic, the lowest shell, with its intervals (the higher shells, whose
    // intervals are often unbounded with two runs, are in the JSON and the README's table)
    let (k2, law) = &r.exponent_in_l[0];
    let color = PALETTE[0];
    let (mut x, mut y, mut up, mut lo) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for b in &r.boxes {
        if let (Some(t), Some(i)) = (b.shells[0].tau, b.shells[0].interval) {
            x.push(b.box_size as f64 / diameter);
            y.push(t);
            up.push(i[1] - t);
            lo.push(t - i[0]);
        }
    }
    let fit = match law {
        Some(p) => format!("z = {:.2} [{:.2}, {:.2}]", p.exponent, p.interval[0], p.interval[1]),
        None => "no fit".into(),
    };
    let pts =
        vec![Series { err: up, err_lo: lo, ..series(format!("|n|² = {k2}, 95 % CI; {fit}"), x, y, color, false) }];
    let mut fits = Vec::new();
    if let Some(p) = law {
        let ls: Vec<f64> = r.boxes.iter().map(|b| b.box_size as f64).collect();
        let (a, b) = (ls.iter().cloned().fold(f64::INFINITY, f64::min), ls.iter().cloned().fold(0.0, f64::max));
        let ys = vec![p.prefactor * a.powf(p.exponent), p.prefactor * b.powf(p.exponent)];
        fits.push(series(String::new(), vec![a / diameter, b / diameter], ys, color, false));
    }
    let plot = LinePlot {
        top_wavelength: false,
        title: format!("lifetime of the box's lowest density mode, {} start", r.declared.start.name()),
        x_label: format!(
            "L (D = 2R = {} lattice units): {} D",
            diameter,
            r.boxes.iter().map(|b| format!("{}", b.box_d)).collect::<Vec<_>>().join(", ")
        ),
        y_label: "lifetime τ of S(q, t) (τ)".into(),
        log_x: true,
        log_y: true,
        series: pts,
        h_line: None,
        v_marks: vec![],
        note: Some(format!("geometric mean over runs; thin: the fit; null z = {}", r.declared.null_exponent)),
        legend: SeriesLabelPosition::UpperLeft,
        paper: vec![],
        behind: fits,
        verdicts: vec![],
    };
    line_plot(&plot, dir, "relaxation_tau")
}
