//! Tables of user files, columns by header name, numbers with errors that name the file, the
//! line and the column: CSV through the csv crate, Parquet through the parquet crate
//! (`.parquet`, any of its codecs: each value becomes the text a CSV would hold, numbers in
//! their shortest round-trip form so they parse back to the same bits, a null an empty cell;
//! data row k counts as "line" k + 1, the header being line 1 as in a CSV export of the same
//! table).

use ndarray::{Array2, ArrayView2};
use std::collections::HashMap;
use std::path::Path;

/// What is wrong with a user's table or grid file; every message names the file, and the line
/// and column where there is one, what was expected and what was found.
#[derive(Debug, thiserror::Error)]
pub enum TableError {
    #[error("error reading {file}: {source}")]
    Read { file: String, source: std::io::Error },
    #[error("error in {file} line {line}: not readable as CSV ({detail})")]
    NotCsv { file: String, line: String, detail: String },
    #[error("error in {file} line {line}: expected {expected} fields (as in the header), found {found}")]
    FieldCount { file: String, line: usize, expected: usize, found: usize },
    #[error("error in {file}: the file is empty (expected a header line)")]
    Empty { file: String },
    #[error("error in {file}: no data rows (expected rows below the header `{header}`)")]
    NoRows { file: String, header: String },
    #[error("error in {file}: missing column `{column}` (found columns: {found})")]
    MissingColumn { file: String, column: String, found: String },
    #[error("error in {file} {place}: column `{column}`: expected a number, found `{found}`")]
    NotANumber { file: String, place: String, column: String, found: String },
    #[error("error in {file} line {line}: expected a number, found `{found}`")]
    GridNotANumber { file: String, line: usize, found: String },
    #[error("error in {file} line {line}: expected {expected} values (as in line 1), found {found}")]
    GridRowLength { file: String, line: usize, expected: usize, found: usize },
    #[error("error in {file}: no grid rows")]
    NoGridRows { file: String },
    #[error("error in {file}: not readable as Parquet ({detail})")]
    NotParquet { file: String, detail: String },
    #[error("error in {file}: column `{column}` holds {found} values (expected numbers or text)")]
    ColumnType { file: String, column: String, found: String },
    #[error(
        "error in {file}: value at row {row}, column {column} is {value} (expected a complete grid of finite numbers)"
    )]
    NotFinite { file: String, row: usize, column: usize, value: f64 },
}

type Result<T> = std::result::Result<T, TableError>;

#[derive(Debug)]
pub struct Table {
    pub path: String,
    pub header: Vec<String>,
    index: HashMap<String, usize>,
    pub rows: Vec<Vec<String>>,
    /// 1-based line number of each row in the file (a Parquet file: its 1-based row number).
    pub lines: Vec<usize>,
    /// Read from Parquet: rows are named "row N", not "line N".
    parquet: bool,
}

impl Table {
    pub fn read(path: &Path) -> Result<Table> {
        if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("parquet")) {
            return Self::read_parquet(path);
        }
        let text = std::fs::read_to_string(path)
            .map_err(|source| TableError::Read { file: path.display().to_string(), source })?;
        Self::parse(&text, &path.display().to_string())
    }

    pub fn parse(text: &str, name: &str) -> Result<Table> {
        // the csv crate: quoted fields (a comma inside quotes), CRLF, `#` comment lines
        let mut rd = csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .comment(Some(b'#'))
            .trim(csv::Trim::All)
            .from_reader(text.as_bytes());
        let mut header: Option<Vec<String>> = None;
        let mut rows = Vec::new();
        let mut nums = Vec::new();
        // 1-based file line of a record: the crate's position is where reading the record
        // began, before the blank and comment lines it skipped, so skip those here too
        let (mut at, mut line_at) = (0usize, 1usize);
        let mut line_of = |byte: usize| {
            let byte = byte.min(text.len());
            line_at += text.as_bytes()[at..byte].iter().filter(|&&b| b == b'\n').count();
            at = byte;
            let mut line = line_at;
            for l in text[byte..].split('\n') {
                let t = l.trim();
                if !(t.is_empty() || t.starts_with('#')) {
                    break;
                }
                line += 1;
            }
            line
        };
        for rec in rd.records() {
            let rec = rec.map_err(|e| TableError::NotCsv {
                file: name.to_string(),
                line: e.position().map(|p| p.line().to_string()).unwrap_or_else(|| "?".into()),
                detail: e.to_string(),
            })?;
            if rec.iter().all(|c| c.is_empty()) {
                continue;
            }
            let line = line_of(rec.position().map(|p| p.byte() as usize).unwrap_or(0));
            let cells: Vec<String> = rec.iter().map(|c| c.to_string()).collect();
            match &header {
                None => header = Some(cells),
                Some(h) => {
                    if cells.len() != h.len() {
                        return Err(TableError::FieldCount {
                            file: name.to_string(),
                            line,
                            expected: h.len(),
                            found: cells.len(),
                        });
                    }
                    rows.push(cells);
                    nums.push(line);
                }
            }
        }
        let header = header.ok_or_else(|| TableError::Empty { file: name.to_string() })?;
        if rows.is_empty() {
            return Err(TableError::NoRows { file: name.to_string(), header: header.join(",") });
        }
        let index = header.iter().enumerate().map(|(i, h)| (h.clone(), i)).collect();
        Ok(Table { path: name.to_string(), header, index, rows, lines: nums, parquet: false })
    }

    fn read_parquet(path: &Path) -> Result<Table> {
        use parquet::file::reader::{FileReader, SerializedFileReader};
        use parquet::record::Field;
        let file = path.display().to_string();
        let f = std::fs::File::open(path).map_err(|source| TableError::Read { file: file.clone(), source })?;
        let not_parquet =
            |e: parquet::errors::ParquetError| TableError::NotParquet { file: file.clone(), detail: e.to_string() };
        let reader = SerializedFileReader::new(f).map_err(not_parquet)?;
        let header: Vec<String> = reader
            .metadata()
            .file_metadata()
            .schema_descr()
            .root_schema()
            .get_fields()
            .iter()
            .map(|f| f.name().to_string())
            .collect();
        if header.is_empty() {
            return Err(TableError::Empty { file });
        }
        let mut rows = Vec::new();
        let mut lines = Vec::new();
        for (k, row) in reader.get_row_iter(None).map_err(not_parquet)?.enumerate() {
            let row = row.map_err(not_parquet)?;
            // each value's text, a null an empty cell; an f32 as its own shortest digits (what a
            // CSV export of it holds), not its f64 widening
            let cells = row
                .get_column_iter()
                .map(|(name, v)| {
                    Ok(match v {
                        Field::Null => String::new(),
                        Field::Bool(x) => x.to_string(),
                        Field::Byte(x) => x.to_string(),
                        Field::Short(x) => x.to_string(),
                        Field::Int(x) => x.to_string(),
                        Field::Long(x) => x.to_string(),
                        Field::UByte(x) => x.to_string(),
                        Field::UShort(x) => x.to_string(),
                        Field::UInt(x) => x.to_string(),
                        Field::ULong(x) => x.to_string(),
                        Field::Float(x) => x.to_string(),
                        Field::Double(x) => x.to_string(),
                        Field::Str(x) => x.trim().to_string(),
                        other => {
                            return Err(TableError::ColumnType {
                                file: file.clone(),
                                column: name.clone(),
                                found: field_kind(other),
                            })
                        }
                    })
                })
                .collect::<Result<Vec<String>>>()?;
            // as in a CSV, a row of empty cells is skipped (it keeps its row number's place)
            if !cells.iter().all(|c| c.is_empty()) {
                rows.push(cells);
                lines.push(k + 1);
            }
        }
        if rows.is_empty() {
            return Err(TableError::NoRows { file, header: header.join(",") });
        }
        let index = header.iter().enumerate().map(|(i, h)| (h.clone(), i)).collect();
        Ok(Table { path: file, header, index, rows, lines, parquet: true })
    }

    /// Where row `i` is in the file, for a message: "line N" (CSV) or "row N" (Parquet).
    pub fn place(&self, i: usize) -> String {
        format!("{} {}", if self.parquet { "row" } else { "line" }, self.lines[i])
    }

    pub fn has(&self, col: &str) -> bool {
        self.index.contains_key(col)
    }

    /// A numeric column; empty cells are NaN.
    pub fn f64s(&self, col: &str) -> Result<Vec<f64>> {
        let &j = self.index.get(col).ok_or_else(|| TableError::MissingColumn {
            file: self.path.clone(),
            column: col.to_string(),
            found: self.header.join(", "),
        })?;
        self.rows
            .iter()
            .enumerate()
            .map(|(i, r)| {
                let s = &r[j];
                if s.is_empty() || s.eq_ignore_ascii_case("nan") {
                    return Ok(f64::NAN);
                }
                s.parse::<f64>().map_err(|_| TableError::NotANumber {
                    file: self.path.clone(),
                    place: self.place(i),
                    column: col.to_string(),
                    found: s.clone(),
                })
            })
            .collect()
    }
}

/// What a Parquet value that is neither a number nor text is, for a message.
fn field_kind(v: &parquet::record::Field) -> String {
    use parquet::record::Field;
    match v {
        Field::Float16(_) => "16-bit float",
        Field::Decimal(_) => "decimal",
        Field::Bytes(_) => "binary",
        Field::Date(_) => "date",
        Field::TimeMillis(_) | Field::TimeMicros(_) => "time",
        Field::TimestampMillis(_) | Field::TimestampMicros(_) => "timestamp",
        Field::Group(_) => "nested (struct)",
        Field::ListInternal(_) => "list",
        Field::MapInternal(_) => "map",
        _ => "other",
    }
    .to_string()
}

/// A grid field from CSV: one grid row per line, comma-separated numbers; rows x cols.
pub fn read_grid(path: &Path) -> Result<Array2<f64>> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| TableError::Read { file: file.clone(), source })?;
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
                s.trim().parse::<f64>().map_err(|_| TableError::GridNotANumber {
                    file: file.clone(),
                    line: i + 1,
                    found: s.trim().to_string(),
                })
            })
            .collect::<Result<_>>()?;
        match cols {
            None => cols = Some(vals.len()),
            Some(c) if c != vals.len() => {
                return Err(TableError::GridRowLength { file, line: i + 1, expected: c, found: vals.len() });
            }
            _ => {}
        }
        data.extend(vals);
        rows += 1;
    }
    let cols = cols.ok_or_else(|| TableError::NoGridRows { file: file.clone() })?;
    let grid = Array2::from_shape_vec((rows, cols), data).expect("every row has `cols` values");
    finite_grid(&file, grid.view())?;
    Ok(grid)
}

/// Refuse a grid with a NaN or an infinity: every analysis of a grid (S(q), FTTC, BISM) needs
/// it complete, and a gap would be smeared into a plausible-looking field.
pub fn finite_grid(name: &str, grid: ArrayView2<f64>) -> Result<()> {
    match grid.indexed_iter().find(|(_, v)| !v.is_finite()) {
        None => Ok(()),
        Some(((r, c), &value)) => {
            Err(TableError::NotFinite { file: name.to_string(), row: r + 1, column: c + 1, value })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_parquet_table_reads_like_its_csv_with_the_same_bits() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("spots.parquet");
        let x = [0.1, 1e-300, 123456789.123456789, -0.0];
        write_user_parquet(&p, &x);
        let t = Table::read(&p).unwrap();
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&t.f64s("POSITION_X").unwrap()), bits(&x));
        assert_eq!(t.f64s("FRAME").unwrap(), vec![0.0, 1.0, 2.0, 3.0]);
        let area = t.f64s("area").unwrap();
        assert!(area[0] == 2.5 && area[1].is_nan() && area[3].is_nan(), "{area:?}");
        // the same table as CSV
        let csv = Table::parse(
            "POSITION_X,FRAME,area,name\n0.1,0,2.5,a\n1e-300,1,,\"b, c\"\n123456789.123456789,2,3,\n-0,3,nan,d\n",
            "s.csv",
        )
        .unwrap();
        assert_eq!(bits(&csv.f64s("POSITION_X").unwrap()), bits(&t.f64s("POSITION_X").unwrap()));
        assert_eq!(csv.rows[1][3], t.rows[1][3]);
        // an f32 column reads as its own shortest digits, a u64 beyond i64 as itself
        assert_eq!(t.f64s("w").unwrap(), vec![12.3, 0.1, 1.0, 2.5]);
        assert_eq!(t.rows[0][t.header.iter().position(|h| h == "id").unwrap()], u64::MAX.to_string());
        match t.f64s("name").unwrap_err() {
            TableError::NotANumber { place, column, found, .. } => {
                assert_eq!((place.as_str(), column.as_str(), found.as_str()), ("row 1", "name", "a"))
            }
            e => panic!("unexpected {e:?}"),
        }
        let e = t.f64s("POSITION_Y").unwrap_err().to_string();
        assert!(e.contains("spots.parquet") && e.contains("missing column `POSITION_Y`") && e.contains("FRAME"), "{e}");
        std::fs::write(&p, b"PAR1 not really").unwrap();
        assert!(matches!(Table::read(&p).unwrap_err(), TableError::NotParquet { .. }));
    }

    /// A user's table as pandas or polars would write it (zstd pages): a double column, an
    /// int32 frame, a nullable double, strings, a float32 and an unsigned 64-bit id.
    fn write_user_parquet(p: &Path, x: &[f64; 4]) {
        use parquet::basic::Compression;
        use parquet::data_type::{ByteArray, ByteArrayType, DoubleType, FloatType, Int32Type, Int64Type};
        use parquet::file::properties::WriterProperties;
        use parquet::file::writer::SerializedFileWriter;
        use std::sync::Arc;
        let schema = parquet::schema::parser::parse_message_type(
            "message spots { REQUIRED DOUBLE POSITION_X; REQUIRED INT32 FRAME; OPTIONAL DOUBLE area;
             REQUIRED BINARY name (UTF8); REQUIRED FLOAT w; REQUIRED INT64 id (INTEGER(64, false)); }",
        )
        .unwrap();
        let zstd = Compression::ZSTD(Default::default());
        let props = Arc::new(WriterProperties::builder().set_compression(zstd).build());
        let mut w = SerializedFileWriter::new(std::fs::File::create(p).unwrap(), Arc::new(schema), props).unwrap();
        let mut rg = w.next_row_group().unwrap();
        let mut k = 0;
        while let Some(mut c) = rg.next_column().unwrap() {
            match k {
                0 => c.typed::<DoubleType>().write_batch(x, None, None),
                1 => c.typed::<Int32Type>().write_batch(&[0, 1, 2, 3], None, None),
                // 2.5, null, 3.0, NaN (a NaN value, not a null)
                2 => c.typed::<DoubleType>().write_batch(&[2.5, 3.0, f64::NAN], Some(&[1, 0, 1, 1]), None),
                3 => {
                    let v: Vec<ByteArray> = ["a", "b, c", "", "d"].iter().map(|s| ByteArray::from(*s)).collect();
                    c.typed::<ByteArrayType>().write_batch(&v, None, None)
                }
                4 => c.typed::<FloatType>().write_batch(&[12.3f32, 0.1, 1.0, 2.5], None, None),
                _ => c.typed::<Int64Type>().write_batch(&[u64::MAX as i64, 1, 2, 3], None, None),
            }
            .unwrap();
            c.close().unwrap();
            k += 1;
        }
        rg.close().unwrap();
        w.close().unwrap();
    }

    #[test]
    fn quoted_commas_crlf_comments_and_line_numbers() {
        let text = "# exported by a tool\r\nname,x,y\r\n\"cell, 1\",1.5,2\r\n\r\n\"cell 2\",3,4\r\n";
        let t = Table::parse(text, "t.csv").unwrap();
        assert_eq!(t.header, vec!["name", "x", "y"]);
        assert_eq!(t.rows[0][0], "cell, 1");
        assert_eq!(t.f64s("x").unwrap(), vec![1.5, 3.0]);
        assert_eq!(t.lines, vec![3, 5]);
        let e = Table::parse("x,y\n1,2\n1,2,3\n", "t.csv").unwrap_err();
        assert!(matches!(e, TableError::FieldCount { line: 3, expected: 2, found: 3, .. }), "{e:?}");
        assert!(e.to_string().contains("t.csv line 3: expected 2 fields (as in the header), found 3"), "{e}");
        let e = Table::parse("x,y\n1,z\n", "t.csv").unwrap().f64s("y").unwrap_err();
        assert!(
            matches!(&e, TableError::NotANumber { place, column, found, .. } if place == "line 2" && column == "y" && found == "z")
        );
        assert!(matches!(
            Table::parse("x,y\n1,2\n", "t.csv").unwrap().f64s("q"),
            Err(TableError::MissingColumn { .. })
        ));
    }
}
