//! Validation of a typed [`Config`]: every key's value checked against what it must be, each
//! error naming the origin (the file, its preset or the `--set`), the key, what was expected
//! and what was found.

use super::*;
use anyhow::{anyhow, bail, Result};

/// The stage kinds `slurm.batch` and `slurm.resources` may name, as an error lists them.
fn stage_kinds() -> String {
    crate::pipeline::StageId::ALL.iter().map(|id| format!("`{id}`")).collect::<Vec<_>>().join(", ")
}

fn validate_relaxation(v: &V, c: &Config, r: &RelaxationCfg) -> Result<()> {
    v.check(
        c.scenarios.contains_key(&r.scenario),
        "relaxation.scenario",
        "a [scenarios] name",
        format!("`{}`", r.scenario),
    )?;
    let distinct: std::collections::BTreeSet<usize> = r.boxes.iter().copied().collect();
    v.check(distinct.len() >= 2, "relaxation.boxes", "at least two different box sides", format!("{:?}", r.boxes))?;
    v.check(
        r.boxes.iter().all(|b| *b >= 16),
        "relaxation.boxes",
        "box sides of at least 16",
        format!("{:?}", r.boxes),
    )?;
    v.check(
        r.runs.len() == r.boxes.len() && r.runs.iter().all(|n| *n >= 1),
        "relaxation.runs",
        &format!("{} counts of at least 1 (one per box)", r.boxes.len()),
        format!("{:?}", r.runs),
    )?;
    v.pos("relaxation.t_end", r.t_end)?;
    v.matched_declared("relaxation.start", &[r.start], c.matched.is_some())?;
    v.check(
        !r.shells.is_empty() && r.shells.iter().all(|k| sum_of_two_squares(*k)),
        "relaxation.shells",
        "sums of two squares |n|^2 >= 1 (1, 2, 4, 5, ...)",
        format!("{:?}", r.shells),
    )?;
    v.check(r.null_exponent.is_finite(), "relaxation.null_exponent", "a finite number", r.null_exponent)?;
    v.check(!r.null_reason.trim().is_empty(), "relaxation.null_reason", "why the null is what it is", "none")
}

fn sum_of_two_squares(k: i64) -> bool {
    k >= 1 && (0..=k).any(|a| (0..=k).any(|b| a * a + b * b == k))
}

fn validate_bracket(v: &V, c: &Config, b: &BracketCfg) -> Result<()> {
    v.check(
        c.scenarios.contains_key(&b.scenario),
        "bracket.scenario",
        "a [scenarios] name",
        format!("`{}`", b.scenario),
    )?;
    v.check(b.box_size >= 16, "bracket.box", "a box side of at least 16", b.box_size)?;
    let distinct: std::collections::BTreeSet<u64> = b.seeds.iter().copied().collect();
    v.check(
        !b.seeds.is_empty() && distinct.len() == b.seeds.len(),
        "bracket.seeds",
        "distinct seeds",
        format!("{:?}", b.seeds),
    )?;
    let names: std::collections::BTreeSet<&str> = b.starts.iter().map(|s| s.name()).collect();
    v.check(
        b.starts.len() >= 2 && names.len() == b.starts.len(),
        "bracket.starts",
        "at least two distinct placements",
        format!("{:?}", b.starts),
    )?;
    v.check(
        b.t_end.len() == b.starts.len() && b.t_end.iter().all(|t| t.is_finite() && *t > 0.0),
        "bracket.t_end",
        &format!("{} run times > 0 (one per start)", b.starts.len()),
        format!("{:?}", b.t_end),
    )?;
    v.matched_declared("bracket.starts", &b.starts, c.matched.is_some())?;
    v.check(
        !b.shells.is_empty() && b.shells.iter().all(|k| sum_of_two_squares(*k)),
        "bracket.shells",
        "sums of two squares |n|^2 >= 1 (1, 2, 4, 5, ...)",
        format!("{:?}", b.shells),
    )?;
    v.pos("bracket.block", b.block)?;
    v.check(
        b.agree_factor.is_finite() && b.agree_factor > 1.0,
        "bracket.agree_factor",
        "a factor > 1",
        b.agree_factor,
    )?;
    v.check(!b.agree_reason.trim().is_empty(), "bracket.agree_reason", "why the factor is what it is", "none")
}

fn validate_decide(v: &V, c: &Config, d: &DecideCfg) -> Result<()> {
    v.pos("decide.t_end", d.t_end)?;
    v.check(d.pilot_runs >= 2, "decide.pilot_runs", "at least 2 (stage 1 needs a spread)", d.pilot_runs)?;
    v.check(d.power > 0.5 && d.power < 1.0, "decide.power", "a number in (0.5, 1)", d.power)?;
    v.check(d.max_runs >= d.pilot_runs, "decide.max_runs", "at least decide.pilot_runs", d.max_runs)?;
    // the two stage ranges may not meet
    let span = d.seed_span();
    let [a, b] = d.seeds;
    let hits = |s: u64, lo: u64| s >= lo && s < lo + span;
    v.check(
        !(hits(b, a) || hits(a, b)),
        "decide.seeds",
        &format!("two first seeds at least {span} apart (decide.max_runs x 10)"),
        format!("{:?}", d.seeds),
    )?;
    for name in &d.claims {
        let Some(cl) = c.claims.get(name) else {
            return v.check(false, "decide.claims", "names of [claims] tables", format!("`{name}`"));
        };
        let key = format!("decide.claims ({name})");
        match cl.rule {
            ClaimRule::Positive | ClaimRule::Negative => {
                let e = d.effects.get(name).copied();
                v.check(
                    e.is_some_and(|e| e > 0.0 && e.is_finite()),
                    &format!("decide.effects.{name}"),
                    "a positive effect for a sign claim",
                    e.map(|e| e.to_string()).unwrap_or_else(|| "none".into()),
                )?;
                v.check(
                    d.effect_reasons.get(name).is_some_and(|r| !r.trim().is_empty()),
                    &format!("decide.effect_reasons.{name}"),
                    "why the effect is what it is",
                    "none",
                )?;
            }
            ClaimRule::Near => {}
            _ => v.check(false, &key, "a claim whose rule is positive, negative or near", format!("{:?}", cl.rule))?,
        }
        v.check(
            !matches!(
                cl.statistic,
                Statistic::ExpKeyNumber { .. }
                    | Statistic::Ratio { .. }
                    | Statistic::RAll { .. }
                    | Statistic::CrossoverBand { .. }
                    | Statistic::SqPeakFit { .. }
            ),
            &key,
            "a simulated statistic with one value per run",
            "a statistic of the experiment, a ratio, a fit over pooled runs or one of several windows",
        )?;
    }
    for k in d.effects.keys() {
        v.check(d.claims.contains(k), &format!("decide.effects.{k}"), "a claim listed in decide.claims", "another")?;
    }
    Ok(())
}

struct V<'a> {
    origin: &'a str,
}

impl V<'_> {
    fn check(&self, ok: bool, key: &str, expected: &str, found: impl std::fmt::Display) -> Result<()> {
        if ok {
            Ok(())
        } else {
            Err(ConfigError::Invalid {
                origin: self.origin.to_string(),
                key: key.to_string(),
                expected: expected.to_string(),
                found: found.to_string(),
            }
            .into())
        }
    }
    fn pos(&self, key: &str, x: f64) -> Result<()> {
        self.check(x.is_finite() && x > 0.0, key, "a finite number > 0", x)
    }
    fn nonneg(&self, key: &str, x: f64) -> Result<()> {
        self.check(x.is_finite() && x >= 0.0, key, "a finite number >= 0", x)
    }
    /// A matched start needs the file's `[matched]` spectra.
    fn matched_declared(&self, key: &str, starts: &[crate::model::init::Placement], declared: bool) -> Result<()> {
        let matched = starts.iter().any(|s| s.is_matched());
        self.check(!matched || declared, key, "a [matched] table (the spectra) for a matched start", "none")
    }
}

/// A claim statistic's own numbers: bands ordered and positive, fit widths that fit.
fn validate_statistic(v: &V, key: &str, st: &Statistic) -> Result<()> {
    match st {
        Statistic::RAt { d, .. } => v.pos(&format!("{key}.d"), *d),
        Statistic::CrossoverBand { lo, hi, .. } | Statistic::Depletion { lo, hi, .. } => {
            v.nonneg(&format!("{key}.lo"), *lo)?;
            v.check(hi > lo, &format!("{key}.hi"), &format!("a number above lo ({lo})"), hi)
        }
        Statistic::GCrossMax { half_width, .. } => v.pos(&format!("{key}.half_width"), *half_width),
        Statistic::SqPeakFit { window, .. } => {
            v.check(window.is_finite() && *window > 1.0, &format!("{key}.window"), "a factor > 1 in q", window)
        }
        Statistic::SqBandContrast { peak, flanks, .. } => {
            v.check(
                peak[0] > 0.0 && peak[1] > peak[0],
                &format!("{key}.peak"),
                "[lo, hi] with 0 < lo < hi",
                format!("{peak:?}"),
            )?;
            v.check(!flanks.is_empty(), &format!("{key}.flanks"), "at least one band", "[]")?;
            for f in flanks {
                v.check(
                    f[0] > 0.0 && f[1] > f[0],
                    &format!("{key}.flanks"),
                    "bands [lo, hi] with 0 < lo < hi",
                    format!("{f:?}"),
                )?;
            }
            Ok(())
        }
        Statistic::Ratio { num, den, factor } => {
            v.pos(&format!("{key}.factor"), *factor)?;
            validate_statistic(v, &format!("{key}.num"), num)?;
            validate_statistic(v, &format!("{key}.den"), den)
        }
        _ => Ok(()),
    }
}

fn validate_numerics(v: &V, prefix: &str, n: &Numerics, m: &Model) -> Result<()> {
    v.check(
        (16..=1 << 20).contains(&n.box_size),
        &format!("{prefix}.box"),
        "between 16 and 1048576 lattice units",
        n.box_size,
    )?;
    v.check(
        n.packing.is_finite() && n.packing > 0.0 && n.packing <= 3.0,
        &format!("{prefix}.packing"),
        "in (0, 3]",
        n.packing,
    )?;
    v.pos(&format!("{prefix}.dt"), n.dt)?;
    let min_margin = (m.radius + m.lambda).ceil() as usize;
    v.check(
        n.margin >= min_margin,
        &format!("{prefix}.margin"),
        &format!("at least R + lambda = {min_margin}"),
        n.margin,
    )?;
    v.check(
        2 * n.margin + 1 <= n.box_size,
        &format!("{prefix}.margin"),
        &format!("such that the patch (2 margin + 1) fits in the box ({})", n.box_size),
        n.margin,
    )?;
    v.nonneg(&format!("{prefix}.relax"), n.relax)?;
    v.nonneg(&format!("{prefix}.t_end"), n.t_end)?;
    v.pos(&format!("{prefix}.sample_every"), n.sample_every)?;
    v.nonneg(&format!("{prefix}.field_every"), n.field_every)?;
    // a run must step at least once per sample and sample at least twice (t = 0 and later)
    v.check(
        n.dt <= n.sample_every,
        &format!("{prefix}.dt"),
        &format!("at most sample_every ({}): a sample needs a step", n.sample_every),
        n.dt,
    )?;
    v.check(
        n.t_end >= n.sample_every,
        &format!("{prefix}.t_end"),
        &format!("at least sample_every ({}): a run needs two samples", n.sample_every),
        n.t_end,
    )?;
    v.check(!n.seeds.is_empty(), &format!("{prefix}.seeds"), "a non-empty list", "[]")?;
    let mut seen = std::collections::BTreeSet::new();
    v.check(
        n.seeds.iter().all(|s| seen.insert(*s)),
        &format!("{prefix}.seeds"),
        "a list of distinct seeds",
        format!("{:?}", n.seeds),
    )?;
    v.check(
        !n.starts.is_empty() && n.starts.len() <= 2 && (n.starts.len() == 1 || n.starts[0] != n.starts[1]),
        &format!("{prefix}.starts"),
        "one or two distinct placements (\"lattice\", \"random\", \"matched_below\", \"matched_above\")",
        format!("{:?}", n.starts),
    )?;
    v.matched_declared(&format!("{prefix}.starts"), &n.starts, n.matched.is_some())?;
    v.check(n.n_cells(m.radius) >= 1, &format!("{prefix}.packing"), "large enough for one cell", n.packing)?;
    Ok(())
}

/// A name that becomes a file name, a DOT node and an HTML id: letters, digits, `_` and `-`.
fn valid_name(n: &str) -> bool {
    !n.is_empty() && n.len() <= 64 && n.chars().all(|ch| ch.is_ascii_alphanumeric() || ch == '_' || ch == '-')
}

fn validate_names(v: &V, c: &Config) -> Result<()> {
    let tables: [(&str, Vec<&String>); 7] = [
        ("scenarios", c.scenarios.keys().collect()),
        ("panels", c.panels.keys().collect()),
        ("datasets", c.datasets.keys().collect()),
        ("claims", c.claims.keys().collect()),
        ("studies", c.studies.keys().collect()),
        ("sweeps", c.sweeps.keys().collect()),
        ("presets", c.presets.keys().collect()),
    ];
    for (table, names) in tables {
        for n in names {
            v.check(
                valid_name(n),
                &format!("{table}.{n}"),
                "a name of letters, digits, `_` and `-` (at most 64)",
                format!("`{n}`"),
            )?;
        }
    }
    v.check(valid_name(&c.default_preset), "default_preset", "a preset name", format!("`{}`", c.default_preset))?;
    for (name, d) in &c.datasets {
        if let Some(l) = &d.label {
            let n = l.chars().count();
            v.check(
                (1..=40).contains(&n) && !l.contains('\n'),
                &format!("datasets.{name}.label"),
                "a one-line name of 1 to 40 characters",
                format!("{n} characters"),
            )?;
        }
        for role in d.files.keys() {
            v.check(
                DATASET_FILES.contains(&role.as_str()),
                &format!("datasets.{name}.files.{role}"),
                &format!("one of {}", DATASET_FILES.join(", ")),
                format!("`{role}`"),
            )?;
        }
        for (u, x) in &d.units {
            let key = format!("datasets.{name}.units.{u}");
            v.check(
                DATASET_UNITS.contains(&u.as_str()),
                &key,
                &format!("one of {}", DATASET_UNITS.join(", ")),
                format!("`{u}`"),
            )?;
            match u.as_str() {
                "poisson" => {
                    v.check(x.is_finite() && *x > -1.0 && *x <= 0.5, &key, "a Poisson ratio in (-1, 0.5]", x)?
                }
                "frames" => v.check(
                    x.is_finite() && *x >= 1.0 && x.fract() == 0.0 && *x <= 1e6,
                    &key,
                    "a whole number of frames >= 1",
                    x,
                )?,
                _ => v.pos(&key, *x)?,
            }
        }
    }
    Ok(())
}

/// Validate a typed configuration; the first error names `origin`, the key, what was
/// expected and what was found.
pub fn validate(c: &Config, origin: &str) -> Result<()> {
    let v = V { origin };
    validate_names(&v, c)?;
    validate_model(&v, c)?;
    validate_scenarios(&v, c)?;
    validate_analysis(&v, &c.analysis)?;
    validate_panels(&v, c)?;
    validate_claims(&v, c)?;
    validate_studies(&v, c)?;
    validate_sweeps(&v, c)?;
    if let Some(d) = &c.decide {
        validate_decide(&v, c, d)?;
    }
    if let Some(r) = &c.relaxation {
        validate_relaxation(&v, c, r)?;
    }
    if let Some(b) = &c.bracket {
        validate_bracket(&v, c, b)?;
    }
    validate_slurm(&v, &c.slurm)?;
    v.check(
        c.presets.contains_key(&c.default_preset),
        "default_preset",
        "the name of a [presets] table",
        format!("`{}`", c.default_preset),
    )?;
    Ok(())
}

/// `[model]`, `[numerics]` and `[matched]`.
fn validate_model(v: &V, c: &Config) -> Result<()> {
    let m = &c.model;
    v.pos("model.radius", m.radius)?;
    v.pos("model.lambda", m.lambda)?;
    v.nonneg("model.gamma", m.gamma)?;
    v.nonneg("model.mu", m.mu)?;
    v.nonneg("model.kappa", m.kappa)?;
    v.nonneg("model.omega", m.omega)?;
    v.check(m.zeta.is_finite(), "model.zeta", "finite", m.zeta)?;
    v.pos("model.xi", m.xi)?;
    validate_numerics(v, "numerics", &c.numerics, m)?;
    if let Some(mc) = &c.matched {
        v.pos("matched.q_ref_per_d", mc.q_ref_per_d)?;
        for (k, d) in [("below", mc.below), ("above", mc.above)] {
            v.pos(&format!("matched.{k}.s_ref"), d.s_ref)?;
            v.check(d.exponent.is_finite(), &format!("matched.{k}.exponent"), "a finite number", d.exponent)?;
        }
        v.check(
            mc.below.s_ref <= mc.above.s_ref,
            "matched.below.s_ref",
            &format!("at most matched.above.s_ref = {} (below is the band's lower edge at q_ref)", mc.above.s_ref),
            mc.below.s_ref,
        )?;
        v.check(!mc.reason.trim().is_empty(), "matched.reason", "where the spectra come from", "none")?;
    }
    Ok(())
}

/// Each scenario: its activity and its numerics over `[numerics]`.
fn validate_scenarios(v: &V, c: &Config) -> Result<()> {
    let m = &c.model;
    for (name, s) in &c.scenarios {
        if let Some(z) = s.zeta {
            v.check(z.is_finite(), &format!("scenarios.{name}.zeta"), "finite", z)?;
        }
        let n = c.numerics.apply(&s.numerics);
        validate_numerics(v, &format!("scenarios.{name}.numerics"), &n, m)?;
        // a stationary part that starts after the run ends would be clamped to its last frame
        v.check(
            c.analysis.stationarity.t_min < n.t_end,
            "analysis.stationarity.t_min",
            &format!("a time before the end of the runs (scenario `{name}`: t_end = {})", n.t_end),
            c.analysis.stationarity.t_min,
        )?;
    }
    Ok(())
}

/// `[analysis]`.
fn validate_analysis(v: &V, a: &Analysis) -> Result<()> {
    for (k, x) in [("high_fraction", a.pressure.high_fraction), ("low_fraction", a.pressure.low_fraction)] {
        v.check(x > 0.0 && x <= 0.5, &format!("analysis.pressure.{k}"), "in (0, 0.5]", x)?;
    }
    if let Err(e) = a.bism.lambda.parse::<crate::experiment::bism::LambdaChoice>() {
        bail!("error in {}: `analysis.bism.lambda` must be {e}", v.origin);
    }
    v.check(
        !a.piv.passes.is_empty() && a.piv.passes.iter().all(|w| *w >= 8 && w % 2 == 0),
        "analysis.piv.passes",
        "a non-empty list of even window sizes >= 8 px",
        format!("{:?}", a.piv.passes),
    )?;
    v.check((0.0..0.95).contains(&a.piv.overlap), "analysis.piv.overlap", "a fraction in [0, 0.95)", a.piv.overlap)?;
    v.check(a.piv.final_iterations >= 1, "analysis.piv.final_iterations", "at least 1", a.piv.final_iterations)?;
    v.pos("analysis.piv.median_threshold", a.piv.median_threshold)?;
    v.nonneg("analysis.fttc.lambda_fiji", a.fttc.lambda_fiji)?;
    let e = &a.experiment;
    v.nonneg("analysis.experiment.edge_margin", e.edge_margin)?;
    v.check(
        !e.windows.is_empty()
            && e.windows.iter().all(|w| w.is_finite() && *w > 0.0)
            && e.windows.windows(2).all(|w| w[0] < w[1]),
        "analysis.experiment.windows",
        "a non-empty list of window sides > 0 (cell diameters), increasing, each once",
        format!("{:?}", e.windows),
    )?;
    v.pos("analysis.experiment.map_window", e.map_window)?;
    v.check(e.density_bins >= 2, "analysis.experiment.density_bins", "at least 2", e.density_bins)?;
    v.pos("analysis.experiment.gr_dr", e.gr_dr)?;
    v.check(
        e.gr_r_max.is_finite() && e.gr_r_max > e.gr_dr,
        "analysis.experiment.gr_r_max",
        &format!("> analysis.experiment.gr_dr ({})", e.gr_dr),
        e.gr_r_max,
    )?;
    v.check(a.gr.min_cells >= 1, "analysis.gr.min_cells", "at least 1", a.gr.min_cells)?;
    v.check(
        a.wincorr.min_windows >= 2,
        "analysis.wincorr.min_windows",
        "at least 2 (a correlation)",
        a.wincorr.min_windows,
    )?;
    v.nonneg("analysis.stationarity.t_min", a.stationarity.t_min)?;
    v.pos("analysis.stationarity.block", a.stationarity.block)?;
    v.pos("analysis.stationarity.d_small", a.stationarity.d_small)?;
    v.pos("analysis.stationarity.d_large", a.stationarity.d_large)?;
    v.pos("analysis.gr.dr", a.gr.dr)?;
    v.check(a.gr.r_max > a.gr.dr, "analysis.gr.r_max", &format!("> analysis.gr.dr ({})", a.gr.dr), a.gr.r_max)?;
    v.nonneg("analysis.gr.r_excl", a.gr.r_excl)?;
    v.pos("analysis.sq.split_diameters", a.sq.split_diameters)?;
    v.pos("analysis.wincorr.d_min", a.wincorr.d_min)?;
    v.check(
        a.wincorr.d_max >= a.wincorr.d_min,
        "analysis.wincorr.d_max",
        &format!(">= analysis.wincorr.d_min ({})", a.wincorr.d_min),
        a.wincorr.d_max,
    )?;
    if let Some(sl) = &a.wincorr.sliding {
        v.pos("analysis.wincorr.sliding.stride", sl.stride)?;
        v.check(!sl.sizes.is_empty(), "analysis.wincorr.sliding.sizes", "at least one window side", "[]")?;
        let mut last = 0.0;
        for &d in &sl.sizes {
            let m = d / sl.stride;
            v.check(
                d > last && d.is_finite() && (m - m.round()).abs() < 1e-9,
                "analysis.wincorr.sliding.sizes",
                &format!("increasing positive multiples of the stride ({})", sl.stride),
                d,
            )?;
            last = d;
        }
    }
    Ok(())
}

/// The figure captions and the panels: each one's scenario or data set, its numerics, its windows and g(r) range in its box, what it is compared with.
fn validate_panels(v: &V, c: &Config) -> Result<()> {
    let (m, a) = (&c.model, &c.analysis);
    for fig in c.paper_captions.keys() {
        let has_panels = c.panels.keys().any(|p| is_panel_of(p, fig));
        v.check(
            has_panels,
            &format!("paper_captions.{fig}"),
            "a figure with panels (`fig4` for panels fig4a, fig4b, ...)",
            format!("`{fig}`"),
        )?;
    }
    for (name, p) in &c.panels {
        let key = format!("panels.{name}");
        let sim = p.kind.is_simulation();
        if sim {
            let s = p.scenario.as_deref().ok_or_else(|| {
                anyhow!(
                    "error in {}: `{key}.scenario` must name a scenario for a simulation panel, found nothing",
                    v.origin
                )
            })?;
            let sc = c.scenarios.get(s);
            v.check(
                sc.is_some(),
                &format!("{key}.scenario"),
                &format!("one of {}", c.scenarios.keys().map(|k| format!("`{k}`")).collect::<Vec<_>>().join(", ")),
                format!("`{s}`"),
            )?;
            let n = c.numerics_of(s, &p.numerics);
            validate_numerics(v, &format!("{key}.numerics"), &n, m)?;
            let d = 2.0 * m.radius;
            if p.kind == PanelKind::Wincorr {
                let ds = crate::analysis::wincorr::divisors(n.box_size, a.wincorr.d_min * d, a.wincorr.d_max * d);
                v.check(
                    ds.len() >= 2,
                    "analysis.wincorr.d_max",
                    &format!(
                        "a range [d_min, d_max] holding at least two window sides that divide the box of `{name}` (L = {}), found {}",
                        n.box_size,
                        ds.len()
                    ),
                    a.wincorr.d_max,
                )?;
            }
            v.check(
                a.gr.r_max * d < n.box_size as f64 / 2.0,
                "analysis.gr.r_max",
                &format!("< half the box of `{name}` ({} cell diameters)", n.box_size as f64 / 2.0 / d),
                a.gr.r_max,
            )?;
        } else if let Some(ds) = &p.dataset {
            v.check(
                c.datasets.contains_key(ds),
                &format!("{key}.dataset"),
                "a dataset of [datasets]",
                format!("`{ds}`"),
            )?;
        }
        if let Some(other) = &p.compare {
            let kind = c.panels.get(other).map(|o| o.kind);
            v.check(
                kind == Some(p.kind) && other != name,
                &format!("{key}.compare"),
                &format!("another panel of kind {:?}", p.kind),
                match kind {
                    None => format!("`{other}`, which is not a panel"),
                    Some(k) if other == name => format!("`{other}` (itself, {k:?})"),
                    Some(k) => format!("`{other}` of kind {k:?}"),
                },
            )?;
        }
        if let Some(sizes) = &p.sizes {
            v.check(!sizes.is_empty(), &format!("{key}.sizes"), "a non-empty list of box sizes", "[]")?;
            let n =
                p.scenario.as_deref().filter(|s| c.scenarios.contains_key(*s)).map(|s| c.numerics_of(s, &p.numerics));
            for &l in sizes {
                v.check(l >= 16, &format!("{key}.sizes"), "box sizes of at least 16", l)?;
                if let Some(n) = &n {
                    let mut at = n.clone();
                    at.box_size = l;
                    validate_numerics(v, &format!("{key}.sizes ({l})"), &at, m)?;
                }
            }
        }
    }
    Ok(())
}

/// The claims: their panels and panel kinds, the numbers their rules need, their prerequisites (no cycle), the reasons their tolerances and margins need.
fn validate_claims(v: &V, c: &Config) -> Result<()> {
    for (name, ch) in &c.claims {
        for panel in ch.panels() {
            v.check(
                c.panels.contains_key(panel),
                &format!("claims.{name}.statistic.panel"),
                "a panel of [panels]",
                format!("`{panel}`"),
            )?;
        }
        let all = std::iter::once(&ch.statistic)
            .chain(ch.alternatives.iter().map(|a| &a.statistic))
            .chain(ch.revisions.iter().map(|r| &r.statistic));
        for st in all {
            for (panel, kinds) in st.panel_kinds() {
                let Some(p) = c.panels.get(panel) else { continue };
                v.check(
                    kinds.contains(&p.kind),
                    &format!("claims.{name}.statistic.panel"),
                    &format!(
                        "a panel of kind {} for a `{}` statistic",
                        kinds.iter().map(|k| format!("{k:?}")).collect::<Vec<_>>().join(" or "),
                        st.symbol()
                    ),
                    format!("`{panel}` of kind {:?}", p.kind),
                )?;
            }
        }
        if let Statistic::ExpKeyNumber { quantity, .. } = &ch.statistic {
            // a misspelled quantity would read as "none" and could pass a rule that accepts none
            let known = ["crossover_d", "segregation_length", "g_cross_max_r", "global_slope", "r_1d"];
            v.check(
                known.contains(&quantity.as_str()),
                &format!("claims.{name}.statistic.quantity"),
                &format!("a key number of an experimental panel ({})", known.join(", ")),
                format!("`{quantity}`"),
            )?;
        }
        let needs_band = matches!(ch.rule, ClaimRule::Near | ClaimRule::NegativeOnlyBeyond);
        if needs_band {
            v.check(
                ch.paper.is_some_and(f64::is_finite),
                &format!("claims.{name}.paper"),
                "a finite number",
                "nothing",
            )?;
            v.nonneg(&format!("claims.{name}.tolerance"), ch.tolerance.unwrap_or(f64::NAN))?;
        }
        let needs_versus = matches!(ch.rule, ClaimRule::Eliminates | ClaimRule::GreaterOrNone);
        v.check(
            ch.versus.is_some() == needs_versus,
            &format!("claims.{name}.versus"),
            if needs_versus { "a statistic (rule compares)" } else { "absent (rule does not compare)" },
            if ch.versus.is_some() { "one" } else { "none" },
        )?;
        for r in &ch.requires {
            v.check(c.claims.contains_key(r), &format!("claims.{name}.requires"), "names of claims", format!("`{r}`"))?;
            v.check(r != name, &format!("claims.{name}.requires"), "other claims (not itself)", format!("`{r}`"))?;
        }
        v.check(
            ch.level > 0.0 && ch.level < 0.5,
            &format!("claims.{name}.level"),
            "a two-sided level in (0, 0.5), e.g. 0.05",
            ch.level,
        )?;
        for (key, text) in [("definition", &ch.definition), ("null", &ch.null)] {
            v.check(
                !text.trim().is_empty(),
                &format!("claims.{name}.{key}"),
                "a statement in words",
                "an empty string",
            )?;
        }
        if ch.tolerance.is_some() {
            v.check(
                ch.tolerance_reason.as_ref().is_some_and(|t| !t.trim().is_empty()),
                &format!("claims.{name}.tolerance_reason"),
                "why the tolerance is what it is (a tolerance is declared)",
                "nothing",
            )?;
        }
        let simulated = !matches!(ch.statistic, Statistic::ExpKeyNumber { .. });
        if simulated {
            v.check(
                ch.starts_margin.is_some_and(|m| m.is_finite() && m > 0.0),
                &format!("claims.{name}.starts_margin"),
                "a margin > 0 within which two starts count as one state",
                ch.starts_margin.map(|m| m.to_string()).unwrap_or("nothing".into()),
            )?;
            v.check(
                ch.starts_margin_reason.as_ref().is_some_and(|t| !t.trim().is_empty()),
                &format!("claims.{name}.starts_margin_reason"),
                "why the margin is what it is",
                "nothing",
            )?;
        }
        let band_rule = ch.rule == ClaimRule::SignChangeWithin;
        let band_stat = matches!(ch.statistic, Statistic::CrossoverBand { .. });
        v.check(
            band_rule == band_stat,
            &format!("claims.{name}.rule"),
            "`sign_change_within` exactly with a `crossover_band` statistic",
            format!("{:?} with {}", ch.rule, ch.statistic.symbol()),
        )?;
        let stats = std::iter::once(&ch.statistic)
            .chain(ch.alternatives.iter().map(|a| &a.statistic))
            .chain(ch.revisions.iter().map(|r| &r.statistic));
        for st in stats {
            validate_statistic(v, &format!("claims.{name}.statistic"), st)?;
        }
    }
    // `requires` must not loop: every claim's prerequisites resolve in finitely many steps
    for name in c.claims.keys() {
        let mut seen = std::collections::BTreeSet::new();
        let mut todo = vec![name.as_str()];
        while let Some(n) = todo.pop() {
            for r in c.claims.get(n).map(|x| x.requires.as_slice()).unwrap_or(&[]) {
                v.check(
                    r != name,
                    &format!("claims.{name}.requires"),
                    "no cycle of prerequisites",
                    format!("a cycle through `{r}`"),
                )?;
                if seen.insert(r.as_str()) {
                    todo.push(r);
                }
            }
        }
    }
    Ok(())
}

/// The speed-accuracy studies.
fn validate_studies(v: &V, c: &Config) -> Result<()> {
    let m = &c.model;
    for (name, st) in &c.studies {
        v.check(
            c.scenarios.contains_key(&st.scenario),
            &format!("studies.{name}.scenario"),
            "a scenario",
            format!("`{}`", st.scenario),
        )?;
        let base = c.numerics_of(&st.scenario, &st.numerics);
        if st.param == StudyParam::Seeds {
            validate_numerics(v, &format!("studies.{name}.numerics"), &base, m)?;
        }
        v.check(!st.values.is_empty(), &format!("studies.{name}.values"), "a non-empty list", "[]")?;
        v.pos(&format!("studies.{name}.d_small"), st.d_small)?;
        v.pos(&format!("studies.{name}.d_large"), st.d_large)?;
        let integral = matches!(st.param, StudyParam::Box | StudyParam::Margin | StudyParam::Seeds);
        for &x in &st.values {
            v.check(
                x.is_finite() && x > 0.0 && (!integral || x.fract() == 0.0),
                &format!("studies.{name}.values"),
                if integral { "whole numbers > 0" } else { "finite numbers > 0" },
                format!("{:?}", st.values),
            )?;
            if st.param != StudyParam::Seeds {
                let p = st.param.name();
                validate_numerics(v, &format!("studies.{name}.values ({p} = {x})"), &st.param.apply(&base, x), m)?;
            }
        }
        v.check(
            st.values.contains(&st.reference),
            &format!("studies.{name}.reference"),
            &format!("one of studies.{name}.values {:?}", st.values),
            format!("{}", st.reference),
        )?;
        if st.param == StudyParam::Seeds {
            let have = c.numerics_of(&st.scenario, &st.numerics).seeds.len();
            let most = st.values.iter().copied().fold(0.0, f64::max);
            v.check(
                st.values.iter().all(|x| x.fract() == 0.0 && *x >= 1.0) && most as usize <= have,
                &format!("studies.{name}.values"),
                &format!("whole numbers of seeds between 1 and the {have} seeds in the study's numerics.seeds"),
                format!("{:?}", st.values),
            )?;
        }
    }
    Ok(())
}

/// The parameter sweeps.
fn validate_sweeps(v: &V, c: &Config) -> Result<()> {
    let m = &c.model;
    for (name, sw) in &c.sweeps {
        let at = |k: &str| format!("sweeps.{name}.{k}");
        v.check(c.scenarios.contains_key(&sw.scenario), &at("scenario"), "a scenario", format!("`{}`", sw.scenario))?;
        for (k, vals) in [("zeta", &sw.zeta), ("packing", &sw.packing)] {
            v.check(
                !vals.is_empty() && vals.iter().all(|x| x.is_finite() && *x > 0.0),
                &at(k),
                "a non-empty list of finite numbers > 0",
                format!("{vals:?}"),
            )?;
            v.check(
                vals.windows(2).all(|w| w[0] < w[1]),
                &at(k),
                "values in increasing order, each once",
                format!("{vals:?}"),
            )?;
        }
        v.check(
            sw.margin.is_empty() || sw.margin.len() == sw.packing.len(),
            &at("margin"),
            &format!("one margin per packing value ({}) or none", sw.packing.len()),
            format!("{} values", sw.margin.len()),
        )?;
        v.check(
            sw.dt.is_empty() || sw.dt.len() == sw.zeta.len(),
            &at("dt"),
            &format!("one time step per zeta value ({}) or none", sw.zeta.len()),
            format!("{} values", sw.dt.len()),
        )?;
        for p in &sw.paper_points {
            v.check(c.scenarios.contains_key(p), &at("paper_points"), "scenario names", format!("`{p}`"))?;
        }
        v.check(sw.min_area > 0, &at("min_area"), "a node count > 0", sw.min_area.to_string())?;
        let base = c.numerics_of(&sw.scenario, &sw.numerics);
        for (i, &z) in sw.zeta.iter().enumerate() {
            for (j, &p) in sw.packing.iter().enumerate() {
                let n = sweep_numerics(&base, sw, i, j);
                validate_numerics(v, &format!("sweeps.{name}.numerics (zeta = {z}, packing = {p})"), &n, m)?;
            }
        }
    }
    Ok(())
}

/// `[slurm]`: its limits, and stage kinds where it names them.
fn validate_slurm(v: &V, s: &SlurmCfg) -> Result<()> {
    v.check(s.throttle >= 1, "slurm.throttle", "at least 1", s.throttle)?;
    v.check(s.batch_size >= 1, "slurm.batch_size", "at least 1", s.batch_size)?;
    v.pos("slurm.poll_seconds", s.poll_seconds)?;
    v.check(s.resources.contains_key("default"), "slurm.resources", "a table with a `default` entry", "none")?;
    for (k, r) in &s.resources {
        v.check(
            k == "default" || crate::pipeline::StageId::parse(k).is_some(),
            &format!("slurm.resources.{k}"),
            &format!("`default` or a stage kind ({})", stage_kinds()),
            format!("`{k}`"),
        )?;
        v.check(r.cpus >= 1, &format!("slurm.resources.{k}.cpus"), "at least 1", r.cpus)?;
    }
    for (i, k) in s.batch.iter().enumerate() {
        v.check(
            crate::pipeline::StageId::parse(k).is_some(),
            &format!("slurm.batch[{i}]"),
            &format!("a stage kind ({})", stage_kinds()),
            format!("`{k}`"),
        )?;
    }
    Ok(())
}
