//! Tables we write for users: every panel's curves, a study's rows and a sweep's points as one
//! Parquet file beside the figure (`figures/<panel>.parquet`), so that pandas or polars loads it
//! in one line (`pandas.read_parquet("figures/fig2c.parquet")`), written by the parquet crate's
//! column writers: the numeric kernels and the stages hand over plain columns.
//!
//! A missing value (NaN: an empty bin, a window size without data) is a Parquet null: numbers
//! are optional doubles, counts required unsigned 64-bit integers, flags booleans, names UTF-8
//! strings; snappy pages. The bytes are a function of the columns alone: one row group, no
//! column statistics, and a rewrite of the same columns gives the same bytes (a unit test).

use crate::analysis::mechanism::{PointNumber, SweepSummary};
use crate::summary::{Figure, PanelData, StudyNumber, StudySummary};
use anyhow::{anyhow, Context, Result};
use std::path::Path;

/// One column of a table.
#[derive(Debug, Clone, PartialEq)]
pub enum Col {
    F64(Vec<f64>),
    U64(Vec<u64>),
    Bool(Vec<bool>),
    Str(Vec<String>),
}

impl Col {
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    fn len(&self) -> usize {
        match self {
            Col::F64(v) => v.len(),
            Col::U64(v) => v.len(),
            Col::Bool(v) => v.len(),
            Col::Str(v) => v.len(),
        }
    }
}

/// Named columns of equal length.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Table {
    pub columns: Vec<(String, Col)>,
}

impl Table {
    pub fn new() -> Table {
        Table::default()
    }
    /// Add a column (builder style).
    pub fn with(mut self, name: &str, c: Col) -> Table {
        self.columns.push((name.to_string(), c));
        self
    }
    pub fn f64(self, name: &str, v: &[f64]) -> Table {
        self.with(name, Col::F64(v.to_vec()))
    }
    /// Without the columns that hold nothing (a curve a panel kind leaves empty, e.g. g_all of
    /// an experimental g(r)), where others hold rows.
    pub fn drop_empty(mut self) -> Table {
        if self.columns.iter().any(|c| !c.1.is_empty()) {
            self.columns.retain(|c| !c.1.is_empty());
        }
        self
    }
    /// A simulated curve's starts and runs (`by_start`): per start its mean and 95 % CI over
    /// the runs shown stationary, per run its curve (`<what>_<run>`, `_rejected` where the
    /// stationarity test rejected the run).
    pub fn by_start(mut self, what: &str, by: Option<&crate::summary::ByStart>) -> Table {
        let Some(by) = by else { return self };
        for c in &by.starts {
            self =
                self.f64(&format!("{what}_{}_mean", c.start), &c.y).f64(&format!("{what}_{}_ci95", c.start), &c.ci95);
        }
        for r in &by.runs {
            let role = r.role.rsplit('/').next().unwrap_or(&r.role);
            let tag = if r.stationary { "" } else { "_rejected" };
            self = self.f64(&format!("{what}_{}_{role}{tag}", r.start), &r.y);
        }
        self
    }
    pub fn rows(&self) -> usize {
        self.columns.first().map_or(0, |c| c.1.len())
    }

    /// Write the table as Parquet (atomically: a temporary file renamed into place).
    pub fn write_parquet(&self, path: &Path) -> Result<()> {
        let n = self.rows();
        if let Some((name, c)) = self.columns.iter().find(|c| c.1.len() != n) {
            return Err(anyhow!(
                "table for {}: column `{name}` has {} rows, the first column {n}",
                path.display(),
                c.len()
            ));
        }
        let bytes = self.parquet_bytes().with_context(|| format!("writing {}", path.display()))?;
        let tmp = path.with_extension("parquet.tmp");
        std::fs::write(&tmp, &bytes).with_context(|| format!("writing {}", tmp.display()))?;
        std::fs::rename(&tmp, path).with_context(|| format!("writing {}", path.display()))
    }

    /// The Parquet file's bytes.
    fn parquet_bytes(&self) -> Result<Vec<u8>> {
        use parquet::basic::{Compression, LogicalType, Repetition, Type as Physical};
        use parquet::data_type::{BoolType, ByteArray, ByteArrayType, DoubleType, Int64Type};
        use parquet::file::properties::{EnabledStatistics, WriterProperties};
        use parquet::file::writer::SerializedFileWriter;
        use parquet::schema::types::Type;
        use std::sync::Arc;
        let fields =
            self.columns
                .iter()
                .map(|(name, c)| {
                    let b =
                        match c {
                            Col::F64(_) => Type::primitive_type_builder(name, Physical::DOUBLE)
                                .with_repetition(Repetition::OPTIONAL),
                            Col::U64(_) => Type::primitive_type_builder(name, Physical::INT64)
                                .with_repetition(Repetition::REQUIRED)
                                .with_logical_type(Some(LogicalType::integer(64, false))),
                            Col::Bool(_) => Type::primitive_type_builder(name, Physical::BOOLEAN)
                                .with_repetition(Repetition::REQUIRED),
                            Col::Str(_) => Type::primitive_type_builder(name, Physical::BYTE_ARRAY)
                                .with_repetition(Repetition::REQUIRED)
                                .with_logical_type(Some(LogicalType::String)),
                        };
                    Ok(Arc::new(b.build()?))
                })
                .collect::<Result<Vec<_>>>()?;
        let schema = Arc::new(Type::group_type_builder("schema").with_fields(fields).build()?);
        let props = Arc::new(
            WriterProperties::builder()
                .set_compression(Compression::SNAPPY)
                .set_statistics_enabled(EnabledStatistics::None)
                .build(),
        );
        let mut out = Vec::new();
        let mut w = SerializedFileWriter::new(&mut out, schema, props)?;
        let mut rg = w.next_row_group()?;
        let mut cols = self.columns.iter();
        while let Some(mut cw) = rg.next_column()? {
            let (_, c) = cols.next().ok_or_else(|| anyhow!("a Parquet column without its table column"))?;
            match c {
                Col::F64(v) => {
                    // a null is a definition level 0 and no value
                    let values: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
                    let defined: Vec<i16> = v.iter().map(|x| i16::from(x.is_finite())).collect();
                    cw.typed::<DoubleType>().write_batch(&values, Some(&defined), None)?;
                }
                // unsigned 64-bit: the bits of an i64 (the logical type says how to read them)
                Col::U64(v) => {
                    let values: Vec<i64> = v.iter().map(|&x| x as i64).collect();
                    cw.typed::<Int64Type>().write_batch(&values, None, None)?;
                }
                Col::Bool(v) => {
                    cw.typed::<BoolType>().write_batch(v, None, None)?;
                }
                Col::Str(v) => {
                    let values: Vec<ByteArray> = v.iter().map(|x| ByteArray::from(x.as_str())).collect();
                    cw.typed::<ByteArrayType>().write_batch(&values, None, None)?;
                }
            }
            cw.close()?;
        }
        rg.close()?;
        w.close()?;
        Ok(out)
    }
}

/// A map field as a long table: one row per node (x, y in the map's units, the value).
fn map_table(values: &[f64], nx: usize, ny: usize, spacing: f64) -> Table {
    let n = nx * ny;
    Table::new()
        .f64("x", &(0..n).map(|i| (i % nx) as f64 * spacing).collect::<Vec<_>>())
        .f64("y", &(0..n).map(|i| (i / nx) as f64 * spacing).collect::<Vec<_>>())
        .f64("value", &values[..n.min(values.len())])
}

/// The curves of a panel as one table (`None`: nothing tabular, e.g. a map with no field).
pub fn of_panel(d: &PanelData) -> Option<Table> {
    Some(match &d.figure {
        Figure::Gr { curves: c, .. } => Table::new()
            .f64("r_over_d", &c.r)
            .f64("g_all", &c.g_all)
            .f64("g_high_high", &c.g_hh)
            .f64("g_high_high_sem", &c.g_hh_sem)
            .f64("g_low_low", &c.g_ll)
            .f64("g_low_low_sem", &c.g_ll_sem)
            .f64("g_cross", &c.g_hl)
            .f64("g_cross_sem", &c.g_hl_sem)
            .by_start("g_cross", c.by_start.as_ref())
            .drop_empty(),
        Figure::Wincorr { curves: c, .. } => Table::new()
            .f64("window_over_d", &c.d)
            .f64("r", &c.r)
            .f64("r_sem", &c.r_sem)
            .with("enough_windows", Col::Bool(c.enough_windows.clone()))
            .with("n_windows", Col::U64(c.n_windows.iter().map(|&n| n as u64).collect()))
            .by_start("r", c.by_start.as_ref())
            .drop_empty(),
        Figure::Sq { curves, .. } => {
            let (mut l, mut q, mut s, mut e) = (vec![], vec![], vec![], vec![]);
            for z in &curves.sizes {
                l.extend(std::iter::repeat_n(z.box_size as u64, z.q.len()));
                q.extend(&z.q);
                s.extend(&z.s);
                e.extend(&z.s_sem);
            }
            Table::new().with("box", Col::U64(l)).f64("q", &q).f64("s", &s).f64("s_sem", &e)
        }
        Figure::GlobalDensitySpeed { curves: c } => Table::new()
            .f64("density", &c.density)
            .f64("density_sd", &c.density_sd)
            .f64("speed", &c.speed)
            .f64("speed_sd", &c.speed_sd)
            .with("frames", Col::U64(c.frames.iter().map(|&n| n as u64).collect()))
            .drop_empty(),
        Figure::PressureMap { map } => {
            let mut t = map_table(&map.values, map.n, map.n, 1.0 / map.diameter);
            if let Some(o) = &map.owner {
                t = t.f64("owner", &o[..(map.n * map.n).min(o.len())]);
            }
            t
        }
        Figure::CoarseMaps { curves: c } => map_table(&c.field, c.nx, c.ny, c.window_um),
        Figure::StressMap { curves: c } => map_table(&c.field, c.nx, c.ny, c.spacing_um),
    })
}

/// A study's rows: the setting, its cost and stability, and per key number its mean, SEM, seeds
/// with it, difference from the reference and z.
pub fn of_study(s: &StudySummary) -> Table {
    let col = |f: &dyn Fn(&crate::summary::StudyRow) -> f64| s.rows.iter().map(f).collect::<Vec<f64>>();
    let mut t = Table::new()
        .f64("value", &col(&|r| r.value))
        .f64("cell_node_updates", &col(&|r| r.cell_node_updates))
        .with("stable", Col::Bool(s.rows.iter().map(|r| r.stable).collect()));
    for k in StudyNumber::ALL {
        let name = serde_json::to_value(k).ok().and_then(|v| v.as_str().map(String::from)).unwrap_or_default();
        let nan = f64::NAN;
        t = t
            .f64(&format!("{name}_mean"), &col(&|r| r.numbers[&k].mean.unwrap_or(nan)))
            .f64(&format!("{name}_sem"), &col(&|r| r.numbers[&k].sem.unwrap_or(nan)))
            .with(&format!("{name}_seeds"), Col::U64(s.rows.iter().map(|r| r.numbers[&k].n as u64).collect()))
            .f64(&format!("{name}_diff"), &col(&|r| r.error.get(&k).map_or(nan, |e| e.diff)))
            .f64(&format!("{name}_z"), &col(&|r| r.error.get(&k).and_then(|e| e.z).unwrap_or(nan)));
    }
    t
}

/// A sweep's points: (zeta, packing), the region, and each number's mean, SEM and runs with it.
pub fn of_sweep(s: &SweepSummary) -> Table {
    let p = &s.points;
    let mut t = Table::new()
        .f64("zeta", &p.iter().map(|x| x.zeta).collect::<Vec<_>>())
        .f64("packing", &p.iter().map(|x| x.packing).collect::<Vec<_>>())
        .with("cells", Col::U64(p.iter().map(|x| x.cells as u64).collect()))
        .with("stationary", Col::Bool(p.iter().map(|x| x.stationary).collect()))
        .with("region", Col::Str(p.iter().map(|x| format!("{:?}", x.region)).collect()));
    let numbers: [(&str, fn(&crate::analysis::mechanism::SweepPoint) -> &PointNumber); 8] = [
        ("crossover_d", |x| &x.crossover),
        ("segregation_length", |x| &x.segregation),
        ("sq_low_q_wavelength", |x| &x.sq_wavelength),
        ("mean_speed", |x| &x.mean_speed),
        ("mean_area_ratio", |x| &x.mean_area_ratio),
        ("shape_index", |x| &x.shape_index),
        ("r_small", |x| &x.r_small),
        ("r_large", |x| &x.r_large),
    ];
    for (name, f) in numbers {
        t = t
            .f64(&format!("{name}_mean"), &p.iter().map(|x| f(x).value.unwrap_or(f64::NAN)).collect::<Vec<_>>())
            .f64(&format!("{name}_sem"), &p.iter().map(|x| f(x).err.unwrap_or(f64::NAN)).collect::<Vec<_>>())
            .with(&format!("{name}_runs_with"), Col::U64(p.iter().map(|x| f(x).runs_with as u64).collect()));
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn a_table_round_trips_through_parquet_with_nulls_for_nan() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("t.parquet");
        let t = Table::new()
            .f64("r", &[0.5, 1.5, f64::NAN])
            .with("n", Col::U64(vec![1, 2, u64::MAX]))
            .with("ok", Col::Bool(vec![true, false, true]))
            .with("what", Col::Str(vec!["a".into(), "b, c".into(), "c".into()]));
        t.write_parquet(&p).unwrap();
        let first = std::fs::read(&p).unwrap();
        // read back by the users' table reader
        let back = crate::csvio::Table::read(&p).unwrap();
        assert_eq!(back.header, vec!["r", "n", "ok", "what"]);
        let r = back.f64s("r").unwrap();
        assert!(r[0] == 0.5 && r[1] == 1.5 && r[2].is_nan(), "{r:?}");
        assert_eq!(back.rows[2][1], u64::MAX.to_string());
        assert_eq!((back.rows[1][2].as_str(), back.rows[1][3].as_str()), ("false", "b, c"));
        // the same columns give the same bytes
        t.write_parquet(&p).unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), first);
        let bad = Table::new().f64("a", &[1.0]).f64("b", &[1.0, 2.0]);
        let e = bad.write_parquet(&p).unwrap_err().to_string();
        assert!(e.contains("column `b` has 2 rows"), "{e}");
    }
}
