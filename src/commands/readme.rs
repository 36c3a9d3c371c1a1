//! The README's numbers come from the committed JSON, never from a hand: every block between
//! `<!-- generated:NAME:PRESET -->` and `<!-- /generated -->` is rewritten from
//! `figures/<preset>/verdicts.json` (NAME `verdicts`: the verdict table; `readings`: each
//! claim's other definitions and revised statistics) or `figures/<preset>/calibration.json`
//! (`calibration`). `episcale readme --check` fails when the committed README and the JSON
//! disagree (a test runs it).

use crate::calibration::CalibrationRow;
use crate::stages::claims::VerdictRow;
use anyhow::{bail, Context, Result};
use std::path::Path;

const OPEN: &str = "<!-- generated:";
const CLOSE: &str = "<!-- /generated -->";

fn read_rows(figures: &Path, preset: &str) -> Result<Vec<(VerdictRow, f64)>> {
    let path = figures.join(preset).join("verdicts.json");
    let text = std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    let v: serde_json::Value = serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
    let rows = v["verdicts"].as_array().with_context(|| format!("{}: no `verdicts` list", path.display()))?;
    rows.iter()
        .map(|r| {
            let row: VerdictRow = serde_json::from_value(r["row"].clone())
                .with_context(|| format!("{}: a verdict row that does not parse", path.display()))?;
            Ok((row, 0.0))
        })
        .collect()
}

fn read_calibration(figures: &Path, preset: &str) -> Result<Vec<CalibrationRow>> {
    let path = figures.join(preset).join("calibration.json");
    let text = std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    let v: serde_json::Value = serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
    serde_json::from_value(v["rows"].clone()).with_context(|| format!("{}: `rows`", path.display()))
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

/// The text of one generated block.
fn block(name: &str, preset: &str, figures: &Path) -> Result<String> {
    Ok(match name {
        "verdicts" => super::verdict_table(&read_rows(figures, preset)?, true),
        "readings" => readings_table(&read_rows(figures, preset)?),
        "calibration" => super::calibration_table(&read_calibration(figures, preset)?, true),
        other => bail!("README: unknown generated block `{other}` (verdicts, readings, calibration)"),
    })
}

/// The README with every generated block rewritten.
pub fn regenerate(text: &str, figures: &Path) -> Result<String> {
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
        out.push_str(&block(name, preset, figures)?);
        out.push_str(CLOSE);
        rest = &rest[close + CLOSE.len()..];
    }
    out.push_str(rest);
    Ok(out)
}

pub fn readme(path: &Path, figures: &Path, check: bool) -> Result<i32> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let new = regenerate(&text, figures)?;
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
