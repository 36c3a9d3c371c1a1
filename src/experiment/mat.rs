//! MATLAB level-5 `.mat` reader (the format of the shipped MDCK and BISM files).
//!
//! A v5 file is a 128-byte header (text, subsystem offset, version 0x0100, endian mark "IM" for
//! little-endian) followed by data elements, each an 8-byte tag (type, byte count) or a 4-byte
//! "small element" tag, padded to 8 bytes. `miCOMPRESSED` elements hold a zlib stream of one
//! further element. Variables are `miMATRIX` elements: array flags (class), dimensions, name,
//! then the payload by class: numeric arrays (real part in any numeric storage type; an
//! imaginary part is rejected), char arrays, cell arrays (one `miMATRIX` per element) and
//! structs (field-name length, names, then one `miMATRIX` per element and field). Numeric data
//! is column-major in the file; [`MatValue::grid`] returns it row-major, the layout every other
//! reader here uses. Sparse, object and function-handle classes are reported, not guessed.
//!
//! Values are addressed by a path: `stress.sxx{3}` (field `sxx` of struct `stress`, third cell,
//! 1-based as in MATLAB), `traction.frame1.tx`.

use anyhow::{anyhow, bail, Result};
use std::collections::BTreeMap;
use std::path::Path;

/// One MATLAB value.
#[derive(Debug, Clone, PartialEq)]
pub enum MatValue {
    /// Numeric or logical array: `dims` as MATLAB gives them, `data` column-major, as f64.
    Numeric {
        dims: Vec<usize>,
        data: Vec<f64>,
    },
    Char(String),
    /// Cell array, elements column-major.
    Cell {
        dims: Vec<usize>,
        items: Vec<MatValue>,
    },
    /// Struct array: for each element (column-major), the fields in file order.
    Struct {
        dims: Vec<usize>,
        elems: Vec<Vec<(String, MatValue)>>,
    },
}

impl MatValue {
    fn kind(&self) -> &'static str {
        match self {
            MatValue::Numeric { .. } => "numeric array",
            MatValue::Char(_) => "char array",
            MatValue::Cell { .. } => "cell array",
            MatValue::Struct { .. } => "struct",
        }
    }

    /// A 2-D numeric array as (row-major data, rows, cols). A vector is one row.
    pub fn grid(&self) -> Result<(Vec<f64>, usize, usize)> {
        match self {
            MatValue::Numeric { dims, data } => {
                if dims.len() != 2 {
                    bail!("expected a 2-D numeric array, found dimensions {dims:?}");
                }
                let (r, c) = (dims[0], dims[1]);
                let mut out = vec![0.0; r * c];
                for j in 0..c {
                    for i in 0..r {
                        out[i * c + j] = data[j * r + i];
                    }
                }
                Ok(if r == 1 || c == 1 { (out, 1, r * c) } else { (out, r, c) })
            }
            other => bail!("expected a 2-D numeric array, found a {}", other.kind()),
        }
    }

    /// A scalar number.
    pub fn scalar(&self) -> Result<f64> {
        match self {
            MatValue::Numeric { data, .. } if data.len() == 1 => Ok(data[0]),
            MatValue::Numeric { dims, .. } => bail!("expected a scalar, found dimensions {dims:?}"),
            other => bail!("expected a scalar, found a {}", other.kind()),
        }
    }

    /// Follow one path step: `.field` or `{k}` (1-based).
    fn step(&self, seg: &Seg) -> Result<&MatValue> {
        match (seg, self) {
            (Seg::Field(f), MatValue::Struct { elems, .. }) if elems.len() == 1 => {
                elems[0].iter().find(|(n, _)| n == f).map(|(_, v)| v).ok_or_else(|| {
                    let names: Vec<&str> = elems[0].iter().map(|(n, _)| n.as_str()).collect();
                    anyhow!("no field `{f}` (fields: {})", names.join(", "))
                })
            }
            (Seg::Field(f), MatValue::Struct { dims, .. }) => {
                bail!("field `{f}` of a struct array with dimensions {dims:?}: index it first")
            }
            (Seg::Index(k), MatValue::Cell { items, .. }) => {
                items.get(k.wrapping_sub(1)).ok_or_else(|| anyhow!("cell index {{{k}}} outside 1..={}", items.len()))
            }
            (Seg::Index(k), MatValue::Struct { dims, elems }) => match elems.get(k.wrapping_sub(1)) {
                Some(_) if elems.len() == 1 => Ok(self),
                Some(_) => bail!("indexing struct arrays (dimensions {dims:?}) is not supported"),
                None => bail!("index {{{k}}} outside 1..={}", elems.len()),
            },
            (Seg::Field(f), v) => bail!("`.{f}` applied to a {}", v.kind()),
            (Seg::Index(k), v) => bail!("`{{{k}}}` applied to a {}", v.kind()),
        }
    }
}

enum Seg {
    Field(String),
    Index(usize),
}

fn parse_path(p: &str) -> Result<(String, Vec<Seg>)> {
    let mut segs = Vec::new();
    let mut rest = p;
    let end = rest.find(['.', '{']).unwrap_or(rest.len());
    let var = rest[..end].to_string();
    rest = &rest[end..];
    while !rest.is_empty() {
        if let Some(r) = rest.strip_prefix('.') {
            let end = r.find(['.', '{']).unwrap_or(r.len());
            segs.push(Seg::Field(r[..end].to_string()));
            rest = &r[end..];
        } else if let Some(r) = rest.strip_prefix('{') {
            let close = r.find('}').ok_or_else(|| anyhow!("unclosed `{{` in `{p}`"))?;
            let k = r[..close].trim().parse().map_err(|_| anyhow!("expected a 1-based index in `{p}`"))?;
            segs.push(Seg::Index(k));
            rest = &r[close + 1..];
        } else {
            bail!("cannot parse path `{p}`");
        }
    }
    if var.is_empty() {
        bail!("empty variable name in `{p}`");
    }
    Ok((var, segs))
}

/// The variables of one .mat file.
#[derive(Debug, Clone)]
pub struct MatFile {
    pub name: String,
    pub vars: BTreeMap<String, MatValue>,
}

impl MatFile {
    /// The value at `path` (`var.field{k}...`), with an error naming the file and path.
    pub fn get(&self, path: &str) -> Result<&MatValue> {
        let ctx = |e: anyhow::Error| anyhow!("error in {}: `{path}`: {e}", self.name);
        let (var, segs) = parse_path(path).map_err(ctx)?;
        let mut v = self.vars.get(&var).ok_or_else(|| {
            let names: Vec<&str> = self.vars.keys().map(|s| s.as_str()).collect();
            ctx(anyhow!("no variable `{var}` (variables: {})", names.join(", ")))
        })?;
        for s in &segs {
            v = v.step(s).map_err(ctx)?;
        }
        Ok(v)
    }

    pub fn grid(&self, path: &str) -> Result<(Vec<f64>, usize, usize)> {
        self.get(path)?.grid().map_err(|e| anyhow!("error in {}: `{path}`: {e}", self.name))
    }
}

/// Read a .mat v5 file.
pub fn read(path: &Path) -> Result<MatFile> {
    let bytes = std::fs::read(path).map_err(|e| anyhow!("error reading {}: {e}", path.display()))?;
    decode(&bytes, &path.display().to_string())
}

const MI_INT8: u32 = 1;
const MI_MATRIX: u32 = 14;
const MI_COMPRESSED: u32 = 15;

/// Decode the bytes of a .mat v5 file; `name` is used in errors.
pub fn decode(b: &[u8], name: &str) -> Result<MatFile> {
    let err = |m: String| anyhow!("error in {name}: {m}");
    if b.len() < 128 {
        return Err(err(format!("not a MATLAB v5 file (expected a 128-byte header, found {} bytes)", b.len())));
    }
    if &b[126..128] == b"MI" {
        return Err(err("big-endian .mat files are not supported".into()));
    }
    if &b[126..128] != b"IM" {
        let hdf = b.len() > 520 && &b[512..516] == b"\x89HDF";
        return Err(err(if hdf {
            "this is a MATLAB v7.3 (HDF5) file; save it with `save -v7` or convert it to .npy".into()
        } else {
            format!("not a MATLAB v5 file (expected the endian mark `IM` at byte 126, found {:?})", &b[126..128])
        }));
    }
    let mut vars = BTreeMap::new();
    let mut pos = 128;
    while pos + 8 <= b.len() {
        let (ty, n, data_at) = tag(b, pos).map_err(|e| err(format!("at byte {pos}: {e}")))?;
        let next = data_at + n;
        if next > b.len() {
            return Err(err(format!(
                "truncated element at byte {pos}: {n} bytes declared, {} left",
                b.len() - data_at
            )));
        }
        let body = &b[data_at..next];
        let (vname, v) = match ty {
            MI_COMPRESSED => {
                let raw = miniz_oxide::inflate::decompress_to_vec_zlib(body)
                    .map_err(|e| err(format!("at byte {pos}: corrupt compressed element ({:?})", e.status)))?;
                let (ity, in_, iat) =
                    tag(&raw, 0).map_err(|e| err(format!("in compressed element at byte {pos}: {e}")))?;
                if ity != MI_MATRIX {
                    return Err(err(format!("compressed element at byte {pos} holds type {ity}, expected miMATRIX")));
                }
                let end = (iat + in_).min(raw.len());
                matrix(&raw[iat..end]).map_err(|e| err(format!("in variable at byte {pos}: {e}")))?
            }
            MI_MATRIX => matrix(body).map_err(|e| err(format!("in variable at byte {pos}: {e}")))?,
            other => {
                return Err(err(format!(
                    "at byte {pos}: expected a variable (miMATRIX or miCOMPRESSED), found type {other}"
                )))
            }
        };
        vars.insert(vname, v);
        pos = if ty == MI_COMPRESSED { next } else { pad8(next) };
    }
    Ok(MatFile { name: name.to_string(), vars })
}

fn pad8(n: usize) -> usize {
    n.div_ceil(8) * 8
}

fn u32_at(b: &[u8], at: usize) -> Result<u32> {
    b.get(at..at + 4).map(|s| u32::from_le_bytes([s[0], s[1], s[2], s[3]])).ok_or_else(|| anyhow!("truncated tag"))
}

/// (type, byte count, offset of the data) of the element at `pos`.
fn tag(b: &[u8], pos: usize) -> Result<(u32, usize, usize)> {
    let w = u32_at(b, pos)?;
    if w >> 16 != 0 {
        Ok((w & 0xffff, (w >> 16) as usize, pos + 4))
    } else {
        Ok((w, u32_at(b, pos + 4)? as usize, pos + 8))
    }
}

/// Sub-elements of a matrix body: (type, data) in order.
fn elements(b: &[u8]) -> Result<Vec<(u32, &[u8])>> {
    let mut out = Vec::new();
    let mut pos = 0;
    while pos + 4 <= b.len() {
        let (ty, n, at) = tag(b, pos)?;
        if at + n > b.len() {
            bail!("truncated sub-element: {n} bytes declared, {} left", b.len() - at);
        }
        out.push((ty, &b[at..at + n]));
        pos = if at == pos + 4 { pos + 8 } else { pad8(at + n) };
    }
    Ok(out)
}

fn numbers(ty: u32, d: &[u8]) -> Result<Vec<f64>> {
    macro_rules! conv {
        ($t:ty, $w:expr) => {
            d.chunks_exact($w).map(|c| <$t>::from_le_bytes(c.try_into().unwrap()) as f64).collect()
        };
    }
    Ok(match ty {
        1 => d.iter().map(|&x| x as i8 as f64).collect(),
        2 => d.iter().map(|&x| x as f64).collect(),
        3 => conv!(i16, 2),
        4 => conv!(u16, 2),
        5 => conv!(i32, 4),
        6 => conv!(u32, 4),
        7 => conv!(f32, 4),
        9 => conv!(f64, 8),
        12 => conv!(i64, 8),
        13 => conv!(u64, 8),
        // miUTF8 / miUTF16 / miUTF32 (char arrays): code units
        16 => d.iter().map(|&x| x as f64).collect(),
        17 => conv!(u16, 2),
        18 => conv!(u32, 4),
        t => bail!("unsupported numeric storage type {t}"),
    })
}

/// (name, value) of one miMATRIX body.
fn matrix(b: &[u8]) -> Result<(String, MatValue)> {
    if b.is_empty() {
        return Ok((String::new(), MatValue::Numeric { dims: vec![0, 0], data: vec![] }));
    }
    let el = elements(b)?;
    if el.len() < 3 {
        bail!("matrix with {} sub-elements, expected flags, dimensions and name", el.len());
    }
    let flags = u32_at(el[0].1, 0)?;
    let class = flags & 0xff;
    let complex = flags & 0x800 != 0;
    let dims: Vec<usize> = numbers(el[1].0, el[1].1)?.into_iter().map(|x| x as usize).collect();
    let name = String::from_utf8_lossy(el[2].1).trim_end_matches('\0').to_string();
    let count: usize = dims.iter().product();
    let value = match class {
        1 => {
            let items = el[3..].iter().map(|(ty, d)| sub_matrix(*ty, d)).collect::<Result<Vec<_>>>()?;
            if items.len() != count {
                bail!("cell `{name}` has {} elements, dimensions {dims:?} say {count}", items.len());
            }
            MatValue::Cell { dims, items }
        }
        2 => {
            let flen = numbers(el[3].0, el[3].1)?.first().copied().unwrap_or(0.0) as usize;
            if el.len() < 5 || el[4].0 != MI_INT8 || flen == 0 {
                bail!("struct `{name}` without field names");
            }
            let names: Vec<String> =
                el[4].1.chunks(flen).map(|c| String::from_utf8_lossy(c).trim_end_matches('\0').to_string()).collect();
            let vals = &el[5..];
            if vals.len() != count * names.len() {
                bail!(
                    "struct `{name}` has {} values, expected {} elements x {} fields",
                    vals.len(),
                    count,
                    names.len()
                );
            }
            let mut elems = Vec::with_capacity(count);
            for e in 0..count {
                let mut fields = Vec::with_capacity(names.len());
                for (f, fname) in names.iter().enumerate() {
                    let (ty, d) = vals[e * names.len() + f];
                    fields.push((fname.clone(), sub_matrix(ty, d)?));
                }
                elems.push(fields);
            }
            MatValue::Struct { dims, elems }
        }
        4 => {
            let chars = el.get(3).map(|(ty, d)| numbers(*ty, d)).transpose()?.unwrap_or_default();
            MatValue::Char(chars.into_iter().filter_map(|c| char::from_u32(c as u32)).collect())
        }
        6..=15 => {
            if complex {
                bail!("`{name}` is complex; only real arrays are supported");
            }
            let data = match el.get(3) {
                Some((ty, d)) => numbers(*ty, d)?,
                None => vec![],
            };
            if data.len() != count {
                bail!("`{name}` holds {} numbers, dimensions {dims:?} say {count}", data.len());
            }
            MatValue::Numeric { dims, data }
        }
        5 => bail!("`{name}` is a sparse matrix (not supported: save it full)"),
        c => bail!("`{name}` has MATLAB class {c} (object/function handle), not supported"),
    };
    Ok((name, value))
}

fn sub_matrix(ty: u32, d: &[u8]) -> Result<MatValue> {
    if ty != MI_MATRIX {
        bail!("expected a miMATRIX element inside a cell or struct, found type {ty}");
    }
    Ok(matrix(d)?.1)
}

/// Read a 2-D grid from `file.npy`, `file.csv` or `file.mat:path.to{k}`; returns
/// (row-major data, rows, cols). A 3-D .npy needs `file.npy:k` (0-based first index).
pub fn read_grid_spec(spec: &str) -> Result<(Vec<f64>, usize, usize)> {
    let (file, sel) = match spec.rsplit_once(':') {
        Some((f, s)) if !f.is_empty() && !s.contains('/') => (f, Some(s)),
        _ => (spec, None),
    };
    let p = Path::new(file);
    match p.extension().and_then(|e| e.to_str()) {
        Some("mat") => {
            let sel = sel.ok_or_else(|| anyhow!("error in {file}: name the variable, as `{file}:var.field{{k}}`"))?;
            let (g, r, c) = read(p)?.grid(sel)?;
            crate::csvio::finite_grid(spec, &g, c)?;
            Ok((g, r, c))
        }
        Some("npy") => {
            let a = crate::npy::read(p)?;
            match (a.shape.as_slice(), sel) {
                ([r, c], None) => {
                    crate::csvio::finite_grid(spec, &a.data, *c)?;
                    Ok((a.data, *r, *c))
                }
                ([n, r, c], Some(k)) => {
                    let k: usize =
                        k.parse().map_err(|_| anyhow!("error in {spec}: expected a 0-based frame index after `:`"))?;
                    if k >= *n {
                        bail!("error in {spec}: frame {k} outside 0..{n}");
                    }
                    let g = a.data[k * r * c..(k + 1) * r * c].to_vec();
                    crate::csvio::finite_grid(spec, &g, *c)?;
                    Ok((g, *r, *c))
                }
                ([_, _, _], None) => bail!("error in {file}: 3-D array {:?}: pick a frame as `{file}:k`", a.shape),
                (s, _) => bail!("error in {file}: expected a 2-D grid, found shape {s:?}"),
            }
        }
        Some("csv") | Some("txt") => Ok(crate::csvio::read_grid(p)?),
        _ => bail!("error in {spec}: expected a .npy, .csv or .mat file"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Writes an uncompressed v5 file holding `s.a = [1 2 3; 4 5 6]` and `c = {7, 'hi'}`.
    fn sample() -> Vec<u8> {
        fn el(ty: u32, data: &[u8]) -> Vec<u8> {
            let mut v = ty.to_le_bytes().to_vec();
            v.extend_from_slice(&(data.len() as u32).to_le_bytes());
            v.extend_from_slice(data);
            while v.len() % 8 != 0 {
                v.push(0);
            }
            v
        }
        fn mat(class: u32, dims: &[i32], name: &str, rest: &[Vec<u8>]) -> Vec<u8> {
            let mut body = el(6, &[class.to_le_bytes(), 0u32.to_le_bytes()].concat());
            body.extend(el(5, &dims.iter().flat_map(|d| d.to_le_bytes()).collect::<Vec<_>>()));
            body.extend(el(1, name.as_bytes()));
            for r in rest {
                body.extend_from_slice(r);
            }
            el(14, &body)
        }
        let a: Vec<u8> = [1.0f64, 4.0, 2.0, 5.0, 3.0, 6.0].iter().flat_map(|x| x.to_le_bytes()).collect();
        let a = mat(6, &[2, 3], "", &[el(9, &a)]);
        let mut fname = b"a".to_vec();
        fname.resize(8, 0);
        let s = mat(2, &[1, 1], "s", &[el(5, &8i32.to_le_bytes()), el(1, &fname), a]);
        let seven = mat(6, &[1, 1], "", &[el(2, &[7])]);
        let hi = mat(4, &[1, 2], "", &[el(4, &[b'h', 0, b'i', 0])]);
        let c = mat(1, &[1, 2], "c", &[seven, hi]);
        let mut f = vec![b' '; 128];
        f[..6].copy_from_slice(b"MATLAB");
        f[124..126].copy_from_slice(&0x0100u16.to_le_bytes());
        f[126..128].copy_from_slice(b"IM");
        f.extend(s);
        f.extend(c);
        f
    }

    #[test]
    fn reads_structs_cells_and_column_major_grids() {
        let m = decode(&sample(), "sample.mat").unwrap();
        assert_eq!(m.grid("s.a").unwrap(), (vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0], 2, 3));
        assert_eq!(m.get("c{1}").unwrap().scalar().unwrap(), 7.0);
        assert_eq!(m.get("c{2}").unwrap(), &MatValue::Char("hi".into()));
        let e = m.get("s.b").unwrap_err().to_string();
        assert!(e.contains("sample.mat") && e.contains("no field `b`") && e.contains("fields: a"), "{e}");
        let e = m.get("c{3}").unwrap_err().to_string();
        assert!(e.contains("outside 1..=2"), "{e}");
    }

    #[test]
    fn truncated_and_foreign_files_are_named() {
        let b = sample();
        let e = decode(&b[..b.len() - 20], "t.mat").unwrap_err().to_string();
        assert!(e.contains("t.mat") && e.contains("truncated"), "{e}");
        let e = decode(b"\x93NUMPY not a mat file at all", "x.mat").unwrap_err().to_string();
        assert!(e.contains("x.mat") && e.contains("128-byte header"), "{e}");
    }
}
