//! `episcale bracket`: starts side by side at one box, from paper.toml's `[bracket]` (declared
//! before its runs). Each start's runs (ordinary cached `simulate` stages, shared with any
//! preset's panels of the same spec) give the density mode power of each declared shell,
//! S(q, t) = |sum_j exp(i q . r_j)|^2 / N averaged over the shell's wave vectors and the seeds,
//! in block means of `block` tau. Two starts agree on a shell from the first block after
//! which every common block's ratio stays within `agree_factor`; the pairs are the
//! bracketing ones (lattice with random, matched_below with matched_above) where both ran.
//! Writes `bracket.json` and the figures `bracket_n<k2>` (PNG, SVG) into the preset's
//! figures folder; prints the runs and their price first, `--dry-run` stops there.
//!
//! `--panel P` reads a built S(q) panel of the preset instead: at its largest box, the two
//! starts' S(q) (each the mean over its runs) bin by bin, the wavelengths over which they
//! agree (|ln ratio| within the band-contrast claims' smallest starts margin, from the
//! single-cell end towards q -> 0 up to the first bin that leaves it), and each such claim read on
//! each start's mean S(q) where all its bands lie inside that range. A reading, not a
//! verdict: it does not ask the runs to be stationary. Writes `bracket_<P>.json` and a figure.

use super::{figures_dir_of, load};
use crate::cli::ConfigArgs;
use crate::figures::{line_plot, LinePlot, Series, PALETTE};
use crate::model::init::Placement;
use anyhow::{anyhow, Result};
use plotters::prelude::SeriesLabelPosition;
use serde::Serialize;

#[derive(Debug, Serialize)]
struct StartCurve {
    start: Placement,
    t_end: f64,
    runs: Vec<String>,
    /// Per shell (declared order): block centres (tau) and block means over seeds.
    shells: Vec<ShellCurve>,
}

#[derive(Debug, Serialize)]
struct ShellCurve {
    k2: i64,
    q_per_d: f64,
    /// Mean over seeds at the first active frame (t = 0).
    at_start: f64,
    block_t: Vec<f64>,
    block_mean: Vec<f64>,
    /// Mean over the run's second half, per seed.
    late_per_seed: Vec<f64>,
}

#[derive(Debug, Serialize)]
struct Agreement {
    pair: [Placement; 2],
    /// Per shell: the start (tau) of the first block after which every common block's
    /// ratio stays within the factor; None: the last common block is outside it.
    from: Vec<(i64, Option<f64>)>,
    /// The latest of them (every shell agrees from there), when all agree.
    all_shells: Option<f64>,
}

#[derive(Debug, Serialize)]
struct Report<'a> {
    preset: String,
    declared: &'a crate::config::BracketCfg,
    /// The matched starts' declared spectra at each shell's q (below, above).
    band: Vec<(i64, Option<[f64; 2]>)>,
    starts: Vec<StartCurve>,
    agreement: Vec<Agreement>,
}

fn sig(x: f64) -> f64 {
    crate::summary::sig(x, 5)
}

pub fn bracket(cfg: &ConfigArgs, jobs: usize, dry_run: bool, panel: Option<&str>) -> Result<i32> {
    if let Some(p) = panel {
        return panel_agreement(cfg, p);
    }
    let loaded = load(cfg)?;
    let c = &loaded.config;
    let b = c
        .bracket
        .clone()
        .ok_or_else(|| anyhow!("error in {}: no [bracket] table (the comparison's design)", loaded.path.display()))?;
    let base = c.numerics_of(&b.scenario, &Default::default());
    let phys = c.physics_of(&b.scenario);
    let diameter = 2.0 * phys.radius;
    let l = b.box_size;
    let mut m = super::MeasuredRuns::new(&loaded);
    for (start, &t_end) in b.starts.iter().zip(&b.t_end) {
        for &seed in &b.seeds {
            let mut num = base.clone();
            num.box_size = l;
            num.t_end = t_end;
            let spec = crate::plan::run_spec_from(phys, &num, seed, *start);
            m.add(
                format!("{} to t = {t_end}", start.name()),
                format!("simulate/{}/L{l}/{}/seed{seed}", b.scenario, start.name()),
                spec,
            )?;
        }
    }
    println!(
        "episcale bracket: preset `{}`, scenario `{}`, L = {l}, seeds {:?}; shells |n|^2 = {:?}",
        loaded.preset, b.scenario, b.seeds, b.shells
    );
    m.price()?;
    if dry_run {
        return Ok(0);
    }
    let keys = m.build(jobs, cfg.quiet)?;

    let q_of = |k2: i64| 2.0 * std::f64::consts::PI * (k2 as f64).sqrt() / l as f64;
    let mut starts = Vec::new();
    for (si, (start, &t_end)) in b.starts.iter().zip(&b.t_end).enumerate() {
        let n_seeds = b.seeds.len();
        // per seed, per shell, per active frame
        let mut powers: Vec<Vec<Vec<f64>>> = Vec::new();
        let mut time: Vec<f64> = Vec::new();
        let mut names = Vec::new();
        for k in 0..n_seeds {
            let i = si * n_seeds + k;
            let (t, p) = m.shell_powers(i, &keys[i], &b.shells)?;
            time = t;
            names.push(m.graph.nodes[m.runs[i].1].name.clone());
            powers.push(p);
        }
        let frames = powers.iter().flat_map(|p| p.iter().map(|s| s.len())).min().unwrap_or(0);
        let time = &time[..frames];
        let shells = b
            .shells
            .iter()
            .enumerate()
            .map(|(hi, &k2)| {
                let mean: Vec<f64> =
                    (0..frames).map(|f| powers.iter().map(|p| p[hi][f]).sum::<f64>() / n_seeds as f64).collect();
                let (mut bt, mut bm) = (Vec::new(), Vec::new());
                let mut t0 = 0.0;
                while t0 + b.block <= t_end + 1e-9 {
                    let sel: Vec<f64> =
                        (0..frames).filter(|&f| time[f] >= t0 && time[f] < t0 + b.block).map(|f| mean[f]).collect();
                    if !sel.is_empty() {
                        bt.push(sig(t0 + b.block / 2.0));
                        bm.push(sig(sel.iter().sum::<f64>() / sel.len() as f64));
                    }
                    t0 += b.block;
                }
                let late_per_seed = powers
                    .iter()
                    .map(|p| {
                        let sel: Vec<f64> = (0..frames).filter(|&f| time[f] >= t_end / 2.0).map(|f| p[hi][f]).collect();
                        sig(sel.iter().sum::<f64>() / sel.len().max(1) as f64)
                    })
                    .collect();
                ShellCurve {
                    k2,
                    q_per_d: sig(q_of(k2) * diameter),
                    at_start: sig(mean.first().copied().unwrap_or(f64::NAN)),
                    block_t: bt,
                    block_mean: bm,
                    late_per_seed,
                }
            })
            .collect();
        starts.push(StartCurve { start: *start, t_end, runs: names, shells });
    }

    let pairs = [(Placement::Lattice, Placement::Random), (Placement::MatchedBelow, Placement::MatchedAbove)];
    let mut agreement = Vec::new();
    for (a, z) in pairs {
        let (Some(sa), Some(sz)) = (starts.iter().find(|s| s.start == a), starts.iter().find(|s| s.start == z)) else {
            continue;
        };
        let from: Vec<(i64, Option<f64>)> = sa
            .shells
            .iter()
            .zip(&sz.shells)
            .map(|(x, y)| (x.k2, agree_from(&x.block_mean, &y.block_mean, b.agree_factor, b.block)))
            .collect();
        let all_shells =
            from.iter().map(|f| f.1).collect::<Option<Vec<f64>>>().map(|v| v.into_iter().fold(0.0, f64::max));
        agreement.push(Agreement { pair: [a, z], from, all_shells });
    }
    // the spectra the matched runs carry (the planner's), inside their band
    let spectra = [Placement::MatchedBelow, Placement::MatchedAbove].map(|p| crate::plan::spectrum_of(phys, &base, p));
    let band = b
        .shells
        .iter()
        .map(|&k2| {
            let q = q_of(k2);
            let v = match spectra {
                [Some(lo), Some(hi)] if q <= lo.q_ref * (1.0 + 1e-9) => Some([sig(lo.at(q)), sig(hi.at(q))]),
                _ => None,
            };
            (k2, v)
        })
        .collect();
    let report = Report { preset: loaded.preset.clone(), declared: &b, band, starts, agreement };
    for s in &report.starts {
        let w: Vec<String> = s
            .shells
            .iter()
            .map(|h| {
                let late = h.late_per_seed.iter().sum::<f64>() / h.late_per_seed.len().max(1) as f64;
                format!("|n|^2 = {}: S(0) {:.4}, second half {:.4}", h.k2, h.at_start, late)
            })
            .collect();
        println!("  {:<14} {}", s.start.name(), w.join("; "));
    }
    for a in &report.agreement {
        let w: Vec<String> = a
            .from
            .iter()
            .map(|(k2, t)| {
                format!("|n|^2 = {k2}: {}", t.map(|t| format!("from t = {t:.0}")).unwrap_or("not at the end".into()))
            })
            .collect();
        println!("  {} and {} agree (factor {}): {}", a.pair[0].name(), a.pair[1].name(), b.agree_factor, w.join("; "));
    }
    let dir = figures_dir_of(&loaded);
    std::fs::create_dir_all(&dir)?;
    crate::stages::write_json(&dir.join("bracket.json"), &serde_json::to_value(&report)?)?;
    draw(&report, &dir, diameter)?;
    println!("wrote {} and the figures bracket_n<k2> (PNG, SVG)", dir.join("bracket.json").display());
    Ok(0)
}

/// The start (tau) of the first block after which every common block's ratio of `a` to `z`
/// stays within `factor`; None when the last common block is outside it.
fn agree_from(a: &[f64], z: &[f64], factor: f64, block: f64) -> Option<f64> {
    let n = a.len().min(z.len());
    let inside = |i: usize| {
        let r = a[i] / z[i];
        r.is_finite() && r > 0.0 && r <= factor && r >= 1.0 / factor
    };
    let mut first = None;
    for i in (0..n).rev() {
        if !inside(i) {
            break;
        }
        first = Some(i);
    }
    first.map(|i| i as f64 * block)
}

fn draw(r: &Report, dir: &std::path::Path, diameter: f64) -> Result<()> {
    for (hi, &k2) in r.declared.shells.iter().enumerate() {
        let mut curves = Vec::new();
        for (i, s) in r.starts.iter().enumerate() {
            let h = &s.shells[hi];
            let color = PALETTE[i % PALETTE.len()];
            curves.push(Series {
                name: format!("{}, mean of {} runs", s.start.label(), s.runs.len()),
                x: h.block_t.clone(),
                y: h.block_mean.clone(),
                err: vec![],
                err_lo: vec![],
                xerr: vec![],
                xerr_lo: vec![],
                hollow: vec![],
                dashed: s.start.is_matched(),
                color,
            });
        }
        // the matched starts' declared band at this q, thin behind
        let mut behind = Vec::new();
        if let Some((_, Some(band))) = r.band.iter().find(|x| x.0 == k2) {
            let t_max = r.declared.t_end.iter().cloned().fold(0.0, f64::max);
            for y in band {
                behind.push(Series {
                    name: String::new(),
                    x: vec![0.0, t_max],
                    y: vec![*y, *y],
                    err: vec![],
                    err_lo: vec![],
                    xerr: vec![],
                    xerr_lo: vec![],
                    hollow: vec![],
                    dashed: true,
                    color: plotters::style::RGBColor(150, 150, 150),
                });
            }
        }
        let q = r.starts.first().map(|s| s.shells[hi].q_per_d).unwrap_or(0.0);
        let plot = LinePlot {
            top_wavelength: false,
            title: format!(
                "density mode |n|² = {k2} (λ = {:.1} D), L = {} ({:.0} D)",
                2.0 * std::f64::consts::PI / q,
                r.declared.box_size,
                r.declared.box_size as f64 / diameter
            ),
            x_label: "t (τ)".into(),
            y_label: "density mode power S(q, t)".into(),
            log_x: false,
            log_y: true,
            series: curves,
            h_line: None,
            v_marks: vec![],
            note: Some(format!("{:.0} τ block means over seeds; grey: declared spectra", r.declared.block)),
            legend: SeriesLabelPosition::UpperRight,
            paper: vec![],
            behind,
            verdicts: vec![],
        };
        line_plot(&plot, dir, &format!("bracket_n{k2}"))?;
    }
    Ok(())
}

#[derive(Debug, Serialize)]
struct PanelAgreement {
    preset: String,
    panel: String,
    box_size: usize,
    starts: Vec<String>,
    /// Runs per start, and how many were shown stationary.
    runs: Vec<usize>,
    stationary: Vec<usize>,
    /// Wavelength (D) of each bin, each start's mean S, and whether the bin is agreed.
    wavelength: Vec<f64>,
    s: Vec<Vec<f64>>,
    agreed: Vec<bool>,
    margin: f64,
    margin_from: String,
    /// The longest wavelength (D) of the agreed range (bins from the single-cell end).
    agreed_up_to: Option<f64>,
    claims: Vec<ClaimReading>,
}

#[derive(Debug, Serialize)]
struct ClaimReading {
    claim: String,
    /// Each start's band contrast on its mean S(q) (None: a band has no bin).
    per_start: Vec<Option<f64>>,
    /// Whether every bin of every band lies inside the agreed range.
    inside: bool,
    reading: String,
    /// The bracketed rule (`verdict::bracketed_sign`): each run's own contrast, each start's
    /// estimate over its runs, and the verdict on the steady state when both starts give the
    /// claimed sign; unresolved with why where the bands do not let the starts bracket it;
    /// None for a claim whose rule is not a sign.
    #[serde(skip_serializing_if = "Option::is_none")]
    bracketed: Option<Bracketed>,
}

#[derive(Debug, Serialize)]
struct Bracketed {
    runs: Vec<Vec<Option<f64>>>,
    estimates: Vec<crate::analysis::verdict::Estimate>,
    verdict: crate::analysis::verdict::Verdict,
    reason: String,
}

fn panel_agreement(cfg: &ConfigArgs, panel: &str) -> Result<i32> {
    use crate::analysis::verdict::{bracketed_sign, Estimate};
    use crate::config::{ClaimRule, Statistic};
    let loaded = load(cfg)?;
    let c = &loaded.config;
    let p = crate::plan::plan(&loaded)?;
    let registry = crate::stages::registry();
    let store = super::store_of(&loaded);
    let engine = crate::pipeline::Engine { graph: &p.graph, registry: &registry, store: &store };
    let names: std::collections::BTreeSet<&str> = [panel].into_iter().collect();
    if !p.panels.contains_key(panel) {
        anyhow::bail!("error in --panel: `{panel}` is not a panel of preset `{}`", loaded.preset);
    }
    let views = super::decide::cached_views(&engine, &store, &p, &names)?;
    let view = views
        .get(panel)
        .ok_or_else(|| anyhow!("`{panel}` is not cached: build `{panel}` on preset `{}` first", loaded.preset))?;
    if view.sets.len() != 2 {
        anyhow::bail!(
            "`{panel}` has {} start(s) on preset `{}`: the reading compares two",
            view.sets.len(),
            loaded.preset
        );
    }
    let boxes: Vec<&crate::claims::replicates::SqReplicates> = view
        .sets
        .iter()
        .map(|s| s.sq.last().ok_or_else(|| anyhow!("`{panel}` is not an S(q) panel")))
        .collect::<Result<_>>()?;
    let q = &boxes[0].q;
    let mean = |b: &crate::claims::replicates::SqReplicates| -> Vec<f64> {
        (0..q.len()).map(|i| b.s.iter().map(|r| r[i]).sum::<f64>() / b.s.len().max(1) as f64).collect()
    };
    let s: Vec<Vec<f64>> = boxes.iter().map(|b| mean(b)).collect();
    // the margin: the band-contrast claims' own starts margin on this panel (ln S; the
    // smallest), the claims that read S(q) in that unit
    let on_panel: Vec<(&String, &crate::config::Claim, [f64; 2], &[[f64; 2]])> = c
        .claims
        .iter()
        .filter_map(|(name, cl)| match &cl.statistic {
            Statistic::SqBandContrast { panel: p, peak, flanks } if p == panel => Some((name, cl, *peak, &flanks[..])),
            _ => None,
        })
        .collect();
    let (margin, margin_from) = on_panel
        .iter()
        .filter_map(|(n, cl, _, _)| Some((cl.starts_margin?, n.as_str())))
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(m, n)| (m, format!("claims.{n}.starts_margin (ln S)")))
        .ok_or_else(|| anyhow!("no band-contrast claim on `{panel}` declares a starts_margin"))?;
    let wavelength: Vec<f64> = q.iter().map(|x| 2.0 * std::f64::consts::PI / x).collect();
    let agree_bin = |i: usize| {
        let r = (s[0][i] / s[1][i]).ln();
        r.is_finite() && r.abs() <= margin
    };
    // from the single-cell end (the highest q) towards q -> 0
    let mut agreed = vec![false; q.len()];
    let mut up_to = None;
    let mut order: Vec<usize> = (0..q.len()).collect();
    order.sort_by(|a, b| wavelength[*a].total_cmp(&wavelength[*b]));
    for i in order {
        if !agree_bin(i) {
            break;
        }
        agreed[i] = true;
        up_to = Some(sig(wavelength[i]));
    }
    let mut claims = Vec::new();
    for &(name, cl, peak, flanks) in &on_panel {
        let per_start: Vec<Option<f64>> =
            s.iter().map(|si| crate::analysis::sq::band_contrast(q, si, peak, flanks).map(sig)).collect();
        let bands: Vec<[f64; 2]> = std::iter::once(peak).chain(flanks.iter().copied()).collect();
        let inside = (0..q.len())
            .filter(|&i| bands.iter().any(|b| wavelength[i] >= b[0] && wavelength[i] <= b[1]))
            .all(|i| agreed[i]);
        let reading = match (inside, per_start[0], per_start[1]) {
            (true, Some(a), Some(b)) if (a - b).abs() <= cl.starts_margin.unwrap_or(0.0) => {
                format!("inside the agreed range; the starts agree: {a:.2} and {b:.2}")
            }
            (true, Some(a), Some(b)) => format!("inside the agreed range, but the starts differ: {a:.2} and {b:.2}"),
            (false, Some(a), Some(b)) => format!(
                "a band reaches beyond the agreed range (up to {} D), where the starts still differ; they give {a:.2} and {b:.2}{}",
                up_to.map(|u| format!("{u:.1}")).unwrap_or("-".into()),
                if a.signum() == b.signum() {
                    ", the same sign from both sides"
                } else {
                    ", of opposite signs"
                }
            ),
            (false, _, _) => format!(
                "a band reaches beyond the agreed range (up to {} D): not read",
                up_to.map(|u| format!("{u:.1}")).unwrap_or("-".into())
            ),
            _ => "a band holds no bin".to_string(),
        };
        // the bracketed rule applies where the starts can bracket the statistic: its peak band
        // inside the agreed range (the starts equal there within the margin) and a flank
        // beyond it (where the starts' long-wave spectra lie on either side of the steady one);
        // with every band inside, the starts agree but nothing shows that they bracket the
        // steady state there (both may approach it from one side)
        let band_inside =
            |b: [f64; 2]| (0..q.len()).filter(|&i| wavelength[i] >= b[0] && wavelength[i] <= b[1]).all(|i| agreed[i]);
        let applies = band_inside(peak) && !inside;
        let not_applied = if !band_inside(peak) {
            "the peak band reaches beyond the agreed range, where the starts may differ on either side"
        } else {
            "every band lies inside the agreed range: the starts agree there, but nothing shows that they bracket the steady state"
        };
        let bracketed = match cl.rule {
            ClaimRule::Positive | ClaimRule::Negative if !applies => Some(Bracketed {
                runs: vec![],
                estimates: vec![],
                verdict: crate::analysis::verdict::Verdict::Unresolved,
                reason: format!("does not apply: {not_applied}"),
            }),
            ClaimRule::Positive | ClaimRule::Negative => {
                let runs: Vec<Vec<Option<f64>>> = boxes
                    .iter()
                    .map(|b| {
                        b.s.iter().map(|r| crate::analysis::sq::band_contrast(q, r, peak, flanks).map(sig)).collect()
                    })
                    .collect();
                let estimates: Vec<Estimate> = runs.iter().map(|r| Estimate::of(r)).collect();
                let (verdict, d) = bracketed_sign(&estimates, cl.rule == ClaimRule::Positive, cl.level);
                let reason = view
                    .sets
                    .iter()
                    .zip(&d)
                    .map(|(set, x)| format!("{}: {}", set.start, x.reason))
                    .collect::<Vec<_>>()
                    .join("; ");
                Some(Bracketed { runs, estimates, verdict, reason })
            }
            _ => None,
        };
        claims.push(ClaimReading { claim: name.to_string(), per_start, inside, reading, bracketed });
    }
    let out = PanelAgreement {
        preset: loaded.preset.clone(),
        panel: panel.to_string(),
        box_size: boxes[0].box_size,
        starts: view.sets.iter().map(|x| x.start.clone()).collect(),
        runs: boxes.iter().map(|b| b.s.len()).collect(),
        stationary: boxes.iter().map(|b| b.stationary.iter().filter(|x| **x).count()).collect(),
        wavelength: wavelength.iter().map(|x| sig(*x)).collect(),
        s: s.iter().map(|v| v.iter().map(|x| sig(*x)).collect()).collect(),
        agreed,
        margin,
        margin_from,
        agreed_up_to: up_to,
        claims,
    };
    println!(
        "episcale bracket --panel {panel}: preset `{}`, L = {}, {} ({} runs, {} stationary) and {} ({} runs, {} stationary)",
        out.preset, out.box_size, out.starts[0], out.runs[0], out.stationary[0], out.starts[1], out.runs[1], out.stationary[1]
    );
    println!(
        "  S(q) agrees within {margin} in ln S ({}) from the single-cell end up to {} D",
        out.margin_from,
        out.agreed_up_to.map(|u| format!("{u:.1}")).unwrap_or("no bin".into())
    );
    for r in &out.claims {
        println!("  {}: {}", r.claim, r.reading);
        if let Some(b) = &r.bracketed {
            println!("    bracketed over the runs: {} ({})", b.verdict.as_str(), b.reason);
        }
    }
    let dir = figures_dir_of(&loaded);
    std::fs::create_dir_all(&dir)?;
    crate::stages::write_json(&dir.join(format!("bracket_{panel}.json")), &serde_json::to_value(&out)?)?;
    // the q axis's unit, D = 2R of the panel's scenario
    let diameter = c.panels[panel]
        .scenario
        .as_ref()
        .filter(|s| c.scenarios.contains_key(*s))
        .map(|s| 2.0 * c.physics_of(s).radius)
        .ok_or_else(|| anyhow!("`{panel}` names no scenario of preset `{}`", loaded.preset))?;
    draw_panel(&out, &dir, diameter)?;
    println!("wrote {} and its figure (PNG, SVG)", dir.join(format!("bracket_{panel}.json")).display());
    Ok(0)
}

fn draw_panel(a: &PanelAgreement, dir: &std::path::Path, diameter: f64) -> Result<()> {
    let keep: Vec<usize> = (0..a.wavelength.len()).filter(|&i| a.s.iter().all(|s| s[i] > 0.0)).collect();
    let series: Vec<Series> = a
        .starts
        .iter()
        .enumerate()
        .map(|(k, st)| Series {
            name: format!(
                "{}, {} of {} run(s) stationary",
                Placement::from_name(st).map_or(st.as_str(), |p| p.label()),
                a.stationary[k],
                a.runs[k]
            ),
            x: keep.iter().map(|&i| 2.0 * std::f64::consts::PI / a.wavelength[i]).collect(),
            y: keep.iter().map(|&i| a.s[k][i]).collect(),
            err: vec![],
            err_lo: vec![],
            xerr: vec![],
            xerr_lo: vec![],
            hollow: keep.iter().map(|&i| !a.agreed[i]).collect(),
            dashed: k == 1,
            color: PALETTE[k],
        })
        .collect();
    let v_marks = a.agreed_up_to.map(|u| vec![(2.0 * std::f64::consts::PI / u, String::new())]).unwrap_or_default();
    let plot = LinePlot {
        top_wavelength: true,
        title: format!("{}: S(q) of both starts, L = {}", a.panel, a.box_size),
        x_label: format!("q (rad / D = 2R = {} lattice units)", crate::summary::sig(diameter, 4)),
        y_label: "S(q)".into(),
        log_x: true,
        log_y: true,
        series,
        h_line: None,
        v_marks,
        note: Some(format!(
            "line: the starts agree within {} in ln S; circles: they do not (dashed line: where agreement ends)",
            a.margin
        )),
        legend: SeriesLabelPosition::LowerRight,
        paper: vec![],
        behind: vec![],
        verdicts: vec![],
    };
    line_plot(&plot, dir, &format!("bracket_{}", a.panel))
}
