//! The README's numbers come from the committed JSON, never from a hand: every block between
//! `<!-- generated:NAME:PRESET -->` and `<!-- /generated -->` is rewritten from the preset's
//! committed outputs in `figures/<preset>/`: `verdicts.json` (NAME `verdicts`: the verdict
//! table; `readings`: each claim's other definitions and revised statistics),
//! `calibration.json` (`calibration`), `decide.json` (`decide`: the decision campaign),
//! `relaxation.json` (`relaxation`: the box-scale modes' lifetime against L), `arrest.json`
//! (`arrest`: fluid or arrested, as a table; `arrest_reading`: its reading in words),
//! `study-*.json` (`studies`: the speed-accuracy studies), or from paper.toml itself
//! (`presets`: what each preset runs; `datasets`: the data sets and their licences; `setup`:
//! the measured set-up times of docs/PERFORMANCE.md; PRESET is then `all`). The same blocks
//! may sit in any Markdown file (docs/METHODS.md). `episcale readme --check` fails when a
//! committed file and the JSON disagree (a test runs it).

use crate::calibration::CalibrationRow;
use crate::claims::VerdictRow;
use crate::stages::verdicts_file::{ComparisonFile, VerdictsFile};
use anyhow::{bail, Context, Result};
use std::path::Path;

const OPEN: &str = "<!-- generated:";
const CLOSE: &str = "<!-- /generated -->";

fn read_rows(figures: &Path, preset: &str) -> Result<Vec<(VerdictRow, f64)>> {
    Ok(VerdictsFile::read(&figures.join(preset).join("verdicts.json"))?.rows())
}

fn read_calibration(figures: &Path, preset: &str) -> Result<Vec<CalibrationRow>> {
    let v = read_json(figures, preset, "calibration.json")?;
    serde_json::from_value(v["rows"].clone())
        .with_context(|| format!("{}: `rows`", figures.join(preset).join("calibration.json").display()))
}

fn read_json(figures: &Path, preset: &str, file: &str) -> Result<serde_json::Value> {
    let path = figures.join(preset).join(file);
    let text = std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))
}

fn fmt(e: &Option<crate::analysis::verdict::Estimate>) -> String {
    match e.as_ref().and_then(|e| Some((e.mean?, e.half_width))) {
        Some((m, Some(h))) => format!("{m:.3} ± {h:.3}"),
        Some((m, None)) => format!("{m:.3}"),
        None => "-".into(),
    }
}

/// Each claim's other readings (alternative definitions and units, revised statistics).
fn readings_table(rows: &[(VerdictRow, f64)]) -> String {
    let mut s = String::from(
        "| claim | reading | statistic | estimate (95 % CI) | verdict |\n| --- | --- | --- | --- | --- |\n",
    );
    for (r, _) in rows {
        s += &format!("| {} | declared | {} | {} | {} |\n", r.claim, r.statistic, fmt(&r.estimate), r.verdict.as_str());
        for a in &r.alternatives {
            s += &format!(
                "| {} | {} | {} | {} | {} |\n",
                r.claim,
                a.label,
                a.statistic,
                fmt(&a.estimate),
                a.verdict.as_str()
            );
        }
        for a in &r.revisions {
            s += &format!(
                "| {} | revised (replaced) | {} | {} | {} |\n",
                r.claim,
                a.statistic,
                fmt(&a.estimate),
                a.verdict.as_str()
            );
        }
    }
    s
}

/// A number of a JSON value to 3 decimals, or "-".
fn num(v: &serde_json::Value, digits: usize) -> String {
    v.as_f64().map(|x| format!("{x:.digits$}")).unwrap_or_else(|| "-".into())
}

/// The decision campaign: per claim and start, stage 1, Stein's N, the runs used and the
/// final interval.
fn decide_table(v: &serde_json::Value) -> Result<String> {
    let claims = v["claims"].as_array().context("decide.json: no `claims` list")?;
    let mut s = String::from(
        "| claim | start | stage 1: stationary of runs, mean (sd) | N (Stein) | runs used | mean [95 % CI] | verdict |\n| --- | --- | --- | --- | --- | --- | --- |\n",
    );
    for c in claims {
        let name = c["claim"].as_str().unwrap_or("?");
        for st in c["per_start"].as_array().into_iter().flatten() {
            let p = &st["pilot"];
            let stage1 = if p.is_null() {
                format!("under 2 of {}", st["stage1_runs"])
            } else {
                format!("{} of {}, {} ({})", p["runs"], st["stage1_runs"], num(&p["mean"], 3), num(&p["sd"], 3))
            };
            let n = st["planned_total"].as_u64().map(|n| n.to_string()).unwrap_or_else(|| {
                if p.is_null() {
                    "-".into()
                } else {
                    format!("> {}", v["decide"]["max_runs"])
                }
            });
            let ci = match st["interval"].as_array() {
                Some(i) => format!("{} [{}, {}]", num(&st["mean"], 3), num(&i[0], 3), num(&i[1], 3)),
                None => "-".into(),
            };
            let used = st["used"].as_u64().map(|n| n.to_string()).unwrap_or_else(|| "-".into());
            let verdict = st["verdict"].as_str().unwrap_or("open");
            s += &format!(
                "| {name} | {} | {stage1} | {n} | {used} | {ci} | {verdict} |\n",
                st["start"].as_str().unwrap_or("?")
            );
        }
    }
    for o in v["open"].as_array().into_iter().flatten() {
        s += &format!("\nOpen: {}.\n", o.as_str().unwrap_or("?"));
    }
    Ok(s)
}

/// The box-scale modes' lifetime: per box and shell the geometric-mean tau, then the exponent.
fn relaxation_table(v: &serde_json::Value) -> Result<String> {
    let boxes = v["boxes"].as_array().context("relaxation.json: no `boxes` list")?;
    let shells: Vec<String> = v["declared"]["shells"]
        .as_array()
        .into_iter()
        .flatten()
        .map(|k| format!("tau at \\|n\\|^2 = {k} [95 % CI] (runs counted)"))
        .collect();
    let mut s =
        format!("| L | L (D) | cells | runs | {} |\n|{}\n", shells.join(" | "), " --- |".repeat(4 + shells.len()));
    for b in boxes {
        let cells: Vec<String> = b["shells"]
            .as_array()
            .into_iter()
            .flatten()
            .map(|sh| match sh["interval"].as_array() {
                Some(i) => {
                    // an upper end beyond a thousand times the estimate is no bound at all
                    let hi = match (i[1].as_f64(), sh["tau"].as_f64()) {
                        (Some(h), Some(t)) if h > 1e3 * t => "unbounded".to_string(),
                        _ => num(&i[1], 0),
                    };
                    format!("{} [{}, {hi}] ({})", num(&sh["tau"], 0), num(&i[0], 0), sh["counted"])
                }
                None => format!("- ({} counted)", sh["counted"]),
            })
            .collect();
        s += &format!(
            "| {} | {} | {} | {} | {} |\n",
            b["box_size"],
            num(&b["box_d"], 1),
            b["cells"],
            b["runs"].as_array().map(|r| r.len()).unwrap_or(0),
            cells.join(" | ")
        );
    }
    s += &format!("\n**{}**", v["verdict"].as_str().unwrap_or("?"));
    if let Some(q) = v["exponent_in_q"].as_object() {
        s += &format!(
            "; over every shell and box, tau ~ q^-z with z = {} [{}, {}] ({} fits in {} groups)",
            num(&q["exponent"], 2),
            num(&q["interval"][0], 2),
            num(&q["interval"][1], 2),
            q["runs"],
            q["groups"]
        );
    }
    s += ".\n";
    Ok(s)
}

/// A numerical control against the preset it controls (`check --against`'s comparison.json):
/// per claim and start, both settings' means, the difference with its 90 % interval, the
/// margin and the equivalence test's outcome.
fn comparison_table(c: &ComparisonFile) -> String {
    let n = |x: Option<f64>| x.map(|v| crate::summary::sig(v, 3).to_string()).unwrap_or_else(|| "-".into());
    let mut s = format!(
        "| claim | start | this setting | `{}` | difference (90 % CI) | margin | runs (this, other) | TOST |\n| --- | --- | --- | --- | --- | --- | --- | --- |\n",
        c.against
    );
    for r in &c.rows {
        let diff = match (r.difference, r.lo, r.hi) {
            (Some(d), Some(lo), Some(hi)) => format!("{} [{}, {}]", n(Some(d)), n(Some(lo)), n(Some(hi))),
            _ => "-".into(),
        };
        s += &format!(
            "| {} | {} | {} | {} | {diff} | ± {} | {}, {} | {} |\n",
            r.claim,
            r.start,
            n(r.ours),
            n(r.theirs),
            n(r.margin),
            r.n[0],
            r.n[1],
            r.equivalent.as_str()
        );
    }
    s
}

/// Starts side by side at one box: per start, each shell's mode power at t = 0 and over the
/// run's second half (mean over seeds), then when each bracketing pair agrees.
fn bracket_table(v: &serde_json::Value) -> Result<String> {
    let starts = v["starts"].as_array().context("bracket.json: no `starts` list")?;
    let shells: Vec<String> = v["declared"]["shells"]
        .as_array()
        .into_iter()
        .flatten()
        .map(|k| format!("\\|n\\|^2 = {k}: t = 0 / second half"))
        .collect();
    let mut s = format!("| start | t_end | runs | {} |\n|{}\n", shells.join(" | "), " --- |".repeat(3 + shells.len()));
    for st in starts {
        let cells: Vec<String> = st["shells"]
            .as_array()
            .into_iter()
            .flatten()
            .map(|h| {
                let late: Vec<f64> =
                    h["late_per_seed"].as_array().into_iter().flatten().filter_map(|x| x.as_f64()).collect();
                let mean = late.iter().sum::<f64>() / late.len().max(1) as f64;
                format!("{:.2e} / {mean:.2e}", h["at_start"].as_f64().unwrap_or(f64::NAN))
            })
            .collect();
        s += &format!(
            "| {} | {} | {} | {} |\n",
            st["start"].as_str().unwrap_or("?"),
            num(&st["t_end"], 0),
            st["runs"].as_array().map(|r| r.len()).unwrap_or(0),
            cells.join(" | ")
        );
    }
    for a in v["agreement"].as_array().into_iter().flatten() {
        let per: Vec<String> = a["from"]
            .as_array()
            .into_iter()
            .flatten()
            .map(|f| match f[1].as_f64() {
                Some(t) => format!("\\|n\\|^2 = {}: from t = {t:.0}", f[0]),
                None => format!("\\|n\\|^2 = {}: not at the end", f[0]),
            })
            .collect();
        s += &format!(
            "\n- {} and {} agree within a factor {}: {}.",
            a["pair"][0].as_str().unwrap_or("?"),
            a["pair"][1].as_str().unwrap_or("?"),
            num(&v["declared"]["agree_factor"], 1),
            per.join("; ")
        );
    }
    s += "\n";
    Ok(s)
}

/// Where a panel's two starts agree (`bracket --panel P`, the block `bracket_P`): the agreed
/// range and each band-contrast claim's reading.
fn bracket_panel_line(v: &serde_json::Value, block: &str) -> Result<String> {
    let starts: Vec<&str> = v["starts"]
        .as_array()
        .with_context(|| format!("{block}.json: no `starts` list"))?
        .iter()
        .filter_map(|x| x.as_str())
        .collect();
    let runs = |k: usize| format!("{} run(s), {} shown stationary", v["runs"][k], v["stationary"][k]);
    let mut s = format!(
        "L = {}, {} ({}) against {} ({}): S(q) agrees within {} in ln S from the single-cell end up to {} D.\n",
        v["box_size"],
        starts.first().unwrap_or(&"?"),
        runs(0),
        starts.get(1).unwrap_or(&"?"),
        runs(1),
        num(&v["margin"], 2),
        num(&v["agreed_up_to"], 1)
    );
    for c in v["claims"].as_array().into_iter().flatten() {
        s += &format!("\n- {}: {}.", c["claim"].as_str().unwrap_or("?"), c["reading"].as_str().unwrap_or("?"));
        if let Some(b) = c.get("bracketed") {
            s += &format!(
                " Bracketed rule: **{}** ({}).",
                b["verdict"].as_str().unwrap_or("?"),
                b["reason"].as_str().unwrap_or("?")
            );
        }
    }
    s += "\n";
    Ok(s)
}

/// Fluid or arrested, in words: each scenario's reading, one line.
fn arrest_reading(v: &serde_json::Value) -> Result<String> {
    let sc = v.as_array().context("arrest.json: not a list of scenarios")?;
    let parts: Vec<String> = sc
        .iter()
        .map(|x| {
            format!(
                "**{}** {}",
                x["scenario"].as_str().unwrap_or("?").replace('_', " "),
                x["reading"].as_str().unwrap_or("no reading")
            )
        })
        .collect();
    Ok(format!("{}.\n", parts.join("; ")))
}

/// Fluid or arrested: per scenario and start, the range over runs of tau_alpha, of the rms
/// displacement over the run and of the order at the end; then each scenario's reading.
fn arrest_table(v: &serde_json::Value) -> Result<String> {
    let sc = v.as_array().context("arrest.json: not a list of scenarios")?;
    let mut s = String::from(
        "| scenario | start | runs | tau_alpha (tau) | rms displacement over the run (D) | Q(T/4) from t_w = 0, T/4, T/2 (mean) | local psi_6 at the start, at the end |\n| --- | --- | --- | --- | --- | --- | --- |\n",
    );
    let range = |xs: &[f64], d: usize| -> String {
        let (lo, hi) = xs.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, x| (a.0.min(*x), a.1.max(*x)));
        if xs.is_empty() {
            "-".into()
        } else if (hi - lo).abs() < 0.5 * 10f64.powi(-(d as i32)) {
            format!("{lo:.d$}")
        } else {
            format!("{lo:.d$}-{hi:.d$}")
        }
    };
    for x in sc {
        let runs: Vec<&serde_json::Value> = x["runs"].as_array().into_iter().flatten().collect();
        let mut starts: Vec<&str> = Vec::new();
        for r in &runs {
            let st = r["start"].as_str().unwrap_or("?");
            if !starts.contains(&st) {
                starts.push(st);
            }
        }
        for st in starts {
            let of: Vec<&&serde_json::Value> = runs.iter().filter(|r| r["start"].as_str() == Some(st)).collect();
            let taus: Vec<f64> = of.iter().filter_map(|r| r["tau_alpha"].as_f64()).collect();
            let tau = if taus.len() == of.len() {
                range(&taus, 0)
            } else {
                format!("none within half a run in {} of {}", of.len() - taus.len(), of.len())
            };
            let rms: Vec<f64> = of.iter().filter_map(|r| r["rms_whole_run"].as_f64()).collect();
            let q: Vec<String> = (0..3)
                .map(|k| {
                    let v: Vec<f64> = of.iter().filter_map(|r| r["aging_q"][k].as_f64()).collect();
                    if v.is_empty() {
                        "-".into()
                    } else {
                        format!("{:.2}", v.iter().sum::<f64>() / v.len() as f64)
                    }
                })
                .collect();
            let psi = |k: usize| -> Vec<f64> {
                of.iter()
                    .filter_map(|r| {
                        r["psi6"].as_array().and_then(|p| if k == 0 { p.first() } else { p.last() })?[2].as_f64()
                    })
                    .collect()
            };
            s += &format!(
                "| {} | {st} | {} | {tau} | {} | {} | {}, {} |\n",
                x["scenario"].as_str().unwrap_or("?"),
                of.len(),
                range(&rms, 2),
                q.join(", "),
                range(&psi(0), 2),
                range(&psi(1), 2)
            );
        }
    }
    for x in sc {
        s += &format!("\n{}: {}.\n", x["scenario"].as_str().unwrap_or("?"), x["reading"].as_str().unwrap_or("?"));
    }
    Ok(s)
}

/// What each preset of paper.toml runs.
fn presets_table(config: &Path) -> Result<String> {
    let base = crate::config::load(config, None, &[])?;
    let mut s = String::from(
        "| preset | box L | fig. 4C boxes | seeds | starts | relax + t_end (tau) | dt | margin |\n| --- | --- | --- | --- | --- | --- | --- | --- |\n",
    );
    for name in base.config.presets.keys() {
        let c = crate::config::load(config, Some(name), &[])?.config;
        let n = &c.numerics;
        let sizes = c.panels.get("fig4c").and_then(|p| p.sizes.clone()).unwrap_or_default();
        let starts: Vec<&str> = n.starts.iter().map(|p| p.name()).collect();
        s += &format!(
            "| `{name}` | {} | {} | {} | {} | {} + {} | {} | {} |\n",
            n.box_size,
            sizes.iter().map(|x| x.to_string()).collect::<Vec<_>>().join(", "),
            n.seeds.len(),
            starts.join(", "),
            n.relax,
            n.t_end,
            n.dt,
            n.margin
        );
    }
    Ok(s)
}

/// The measured set-up times: the `<!-- setup -->` section of docs/PERFORMANCE.md beside
/// paper.toml, which `make bench` writes.
fn setup_times(config: &Path) -> Result<String> {
    let path = config.parent().unwrap_or(Path::new(".")).join("docs").join("PERFORMANCE.md");
    let text = std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    let section = text
        .split_once("<!-- setup -->\n")
        .and_then(|(_, rest)| rest.split_once("<!-- /setup -->"))
        .map(|(s, _)| s.trim())
        .with_context(|| format!("{}: no `<!-- setup -->` ... `<!-- /setup -->` section", path.display()))?;
    Ok(format!("{section}\n"))
}

/// The data sets of paper.toml with their licences and files.
fn datasets_table(config: &Path) -> Result<String> {
    let c = crate::config::load(config, None, &[])?.config;
    let mut s = String::from("| data set | what it is | licence | files |\n| --- | --- | --- | --- |\n");
    for (name, d) in &c.datasets {
        let files: Vec<String> = d.files.iter().map(|(k, v)| format!("{k}: `{v}`")).collect();
        s += &format!("| `{name}` | {} | {} | {} |\n", d.description, d.licence, files.join("<br>"));
    }
    Ok(s)
}

/// The speed-accuracy studies built for `preset` (`figures/<preset>/study-*.json`): per study
/// its shared setup, then per setting the runs the stationarity test passed, the cost and each
/// key number as mean ± SEM over the stationary runs with z against the reference.
fn studies_table(figures: &Path, preset: &str) -> Result<String> {
    use crate::summary::{StudyNumber, StudySummary};
    let dir = figures.join(preset);
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .with_context(|| format!("reading {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            let n = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
            n.starts_with("study-") && n.ends_with(".json")
        })
        .collect();
    files.sort();
    if files.is_empty() {
        bail!(
            "{}: no study-*.json (build the studies: `episcale build study-dt ... --preset {preset}`)",
            dir.display()
        );
    }
    let cell = |m: &crate::summary::MeanSem, z: Option<f64>| -> String {
        let v = match (m.mean, m.sem) {
            (Some(a), Some(e)) => format!("{} ± {}", crate::summary::sig(a, 3), crate::summary::sig(e, 2)),
            (Some(a), None) => format!("{}", crate::summary::sig(a, 3)),
            _ => return "-".into(),
        };
        match z {
            Some(z) => format!("{v} (z {:.1})", z),
            None => v,
        }
    };
    let mut s = String::new();
    for f in files {
        let text = std::fs::read_to_string(&f).with_context(|| format!("reading {}", f.display()))?;
        let st: StudySummary =
            serde_json::from_str(&text).with_context(|| format!("{}: not a study summary", f.display()))?;
        s += &format!(
            "\n**{}** ({} swept; reference {}): {}, {} seeds, {} (packing {}).\n\n",
            st.panel,
            st.param,
            st.reference,
            st.setup.line(&st.param),
            st.seeds.len(),
            st.setup.scenario,
            st.setup.packing
        );
        s += "| setting | stationary runs | cell-node updates |";
        for k in StudyNumber::ALL {
            s += &format!(" {} |", k.label(st.d_small, st.d_large));
        }
        s += "\n| --- | --- | --- |";
        s += &" --- |".repeat(StudyNumber::ALL.len());
        s += "\n";
        for r in &st.rows {
            let runs = if r.stable { format!("{} of {}", r.stationary_runs, r.runs) } else { "unstable".to_string() };
            s += &format!("| {} | {runs} | {:.2e} |", r.value, r.cell_node_updates);
            for k in StudyNumber::ALL {
                let z = r.error.get(&k).and_then(|e| e.z);
                s += &format!(" {} |", r.numbers.get(&k).map(|m| cell(m, z)).unwrap_or_else(|| "-".into()));
            }
            s += "\n";
        }
    }
    Ok(s.trim_start().to_string())
}

/// The text of one generated block.
fn block(name: &str, preset: &str, figures: &Path, config: &Path) -> Result<String> {
    Ok(match name {
        "verdicts" => super::verdict_table(&read_rows(figures, preset)?, true),
        "readings" => readings_table(&read_rows(figures, preset)?),
        "calibration" => super::calibration_table(&read_calibration(figures, preset)?, true),
        "decide" => decide_table(&read_json(figures, preset, "decide.json")?)?,
        "relaxation" => relaxation_table(&read_json(figures, preset, "relaxation.json")?)?,
        "arrest" => arrest_table(&read_json(figures, preset, "arrest.json")?)?,
        "arrest_reading" => arrest_reading(&read_json(figures, preset, "arrest.json")?)?,
        "bracket" => bracket_table(&read_json(figures, preset, "bracket.json")?)?,
        // a control's directory under figures/, e.g. `comparison:controls/dt0.05/verdict`
        "comparison" => comparison_table(&ComparisonFile::read(&figures.join(preset).join("comparison.json"))?),
        // `bracket --panel P` writes bracket_P.json
        panel if panel.starts_with("bracket_") => {
            bracket_panel_line(&read_json(figures, preset, &format!("{panel}.json"))?, panel)?
        }
        "presets" => presets_table(config)?,
        "datasets" => datasets_table(config)?,
        "studies" => studies_table(figures, preset)?,
        "setup" => setup_times(config)?,
        other => bail!(
            "unknown generated block `{other}` (verdicts, readings, calibration, decide, relaxation, arrest, arrest_reading, bracket, bracket_<panel>, comparison, studies, presets, datasets, setup)"
        ),
    })
}

/// The README with every generated block rewritten.
pub fn regenerate(text: &str, figures: &Path, config: &Path) -> Result<String> {
    let mut out = String::new();
    let mut rest = text;
    while let Some(i) = rest.find(OPEN) {
        let head_end = rest[i..].find("-->").map(|j| i + j + 3).context("README: an unterminated generated marker")?;
        let tag = rest[i + OPEN.len()..head_end - 3].trim();
        let (name, preset) =
            tag.split_once(':').with_context(|| format!("README: marker `{tag}` is not NAME:PRESET"))?;
        let close = rest[head_end..]
            .find(CLOSE)
            .map(|j| head_end + j)
            .with_context(|| format!("README: block `{tag}` has no {CLOSE}"))?;
        out.push_str(&rest[..head_end]);
        out.push('\n');
        out.push_str(&block(name, preset, figures, config)?);
        out.push_str(CLOSE);
        rest = &rest[close + CLOSE.len()..];
    }
    out.push_str(rest);
    Ok(out)
}

pub fn readme(paths: &[std::path::PathBuf], figures: &Path, config: &Path, check: bool) -> Result<i32> {
    let mut code = 0;
    for p in paths {
        code = code.max(one(p, figures, config, check)?);
    }
    Ok(code)
}

fn one(path: &Path, figures: &Path, config: &Path, check: bool) -> Result<i32> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let new = regenerate(&text, figures, config).with_context(|| format!("in {}", path.display()))?;
    if check {
        if new == text {
            println!("{}: every generated block matches the JSON", path.display());
            return Ok(0);
        }
        let (a, b): (Vec<&str>, Vec<&str>) = (text.lines().collect(), new.lines().collect());
        let first = a.iter().zip(&b).position(|(x, y)| x != y).unwrap_or(a.len().min(b.len()));
        eprintln!(
            "{}: line {} differs from what the JSON gives:\n  README: {}\n  JSON:   {}\n(`episcale readme` rewrites it)",
            path.display(),
            first + 1,
            a.get(first).unwrap_or(&""),
            b.get(first).unwrap_or(&"")
        );
        return Ok(1);
    }
    if new != text {
        crate::pipeline::store::write_atomic(path, new.as_bytes())
            .with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(0)
}
