//! A small CSV table reader for user files: columns by header name, numbers with errors that
//! name the file, the line and the column.

use anyhow::{anyhow, bail, Context, Result};
use std::collections::HashMap;
use std::path::Path;

pub struct Table {
    pub path: String,
    pub header: Vec<String>,
    index: HashMap<String, usize>,
    pub rows: Vec<Vec<String>>,
    /// 1-based line number of each row in the file.
    pub lines: Vec<usize>,
}

impl Table {
    pub fn read(path: &Path) -> Result<Table> {
        let text = std::fs::read_to_string(path).with_context(|| format!("error reading {}", path.display()))?;
        Self::parse(&text, &path.display().to_string())
    }

    pub fn parse(text: &str, name: &str) -> Result<Table> {
        let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty() && !l.starts_with('#'));
        let (_, head) =
            lines.next().ok_or_else(|| anyhow!("error in {name}: the file is empty (expected a header line)"))?;
        let header: Vec<String> = head.split(',').map(|s| s.trim().trim_matches('"').to_string()).collect();
        let index = header.iter().enumerate().map(|(i, h)| (h.clone(), i)).collect();
        let mut rows = Vec::new();
        let mut nums = Vec::new();
        for (i, l) in lines {
            let cells: Vec<String> = l.split(',').map(|s| s.trim().trim_matches('"').to_string()).collect();
            if cells.len() != header.len() {
                bail!(
                    "error in {name} line {}: expected {} fields (as in the header), found {}",
                    i + 1,
                    header.len(),
                    cells.len()
                );
            }
            rows.push(cells);
            nums.push(i + 1);
        }
        if rows.is_empty() {
            bail!("error in {name}: no data rows (expected rows below the header `{}`)", head.trim());
        }
        Ok(Table { path: name.to_string(), header, index, rows, lines: nums })
    }

    pub fn has(&self, col: &str) -> bool {
        self.index.contains_key(col)
    }

    /// A numeric column; empty cells are NaN.
    pub fn f64s(&self, col: &str) -> Result<Vec<f64>> {
        let &j = self.index.get(col).ok_or_else(|| {
            anyhow!("error in {}: missing column `{col}` (found columns: {})", self.path, self.header.join(", "))
        })?;
        self.rows
            .iter()
            .zip(&self.lines)
            .map(|(r, &ln)| {
                let s = &r[j];
                if s.is_empty() || s.eq_ignore_ascii_case("nan") {
                    return Ok(f64::NAN);
                }
                s.parse::<f64>().map_err(|_| {
                    anyhow!("error in {} line {ln}: column `{col}`: expected a number, found `{s}`", self.path)
                })
            })
            .collect()
    }
}

/// A grid field from CSV: one grid row per line, comma-separated numbers.
pub fn read_grid(path: &Path) -> Result<(Vec<f64>, usize, usize)> {
    let text = std::fs::read_to_string(path).with_context(|| format!("error reading {}", path.display()))?;
    let mut data = Vec::new();
    let mut cols = None;
    let mut rows = 0;
    for (i, l) in text.lines().enumerate() {
        if l.trim().is_empty() {
            continue;
        }
        let vals: Vec<f64> = l
            .split(',')
            .map(|s| {
                s.trim().parse::<f64>().map_err(|_| {
                    anyhow!("error in {} line {}: expected a number, found `{}`", path.display(), i + 1, s.trim())
                })
            })
            .collect::<Result<_>>()?;
        match cols {
            None => cols = Some(vals.len()),
            Some(c) if c != vals.len() => {
                bail!(
                    "error in {} line {}: expected {c} values (as in line 1), found {}",
                    path.display(),
                    i + 1,
                    vals.len()
                )
            }
            _ => {}
        }
        data.extend(vals);
        rows += 1;
    }
    let cols = cols.ok_or_else(|| anyhow!("error in {}: no grid rows", path.display()))?;
    finite_grid(&path.display().to_string(), &data, cols)?;
    Ok((data, rows, cols))
}

/// Refuse a grid with a NaN or an infinity: every analysis of a grid (S(q), FTTC, BISM) needs
/// it complete, and a gap would be smeared into a plausible-looking field.
pub fn finite_grid(name: &str, data: &[f64], cols: usize) -> Result<()> {
    match data.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(i) => bail!(
            "error in {name}: value at row {}, column {} is {} (expected a complete grid of finite numbers)",
            i / cols.max(1) + 1,
            i % cols.max(1) + 1,
            data[i]
        ),
    }
}
