//! NumPy `.npy`: reading through the `npyz` crate (any byte order, C or Fortran order, the
//! plain number types), writing little-endian f64/f32 in C order with a header laid out as
//! numpy writes it (kept here, byte for byte, because cached trajectories are hashed by their
//! bytes: a writer that padded differently would change every run's output hash).

use anyhow::{Context, Result};
use std::path::Path;

/// An array read from a .npy file, converted to f64.
#[derive(Debug, Clone, PartialEq)]
pub struct Array {
    pub shape: Vec<usize>,
    pub data: Vec<f64>,
}

impl Array {
    /// The array as an ndarray of its shape (row-major, as read).
    pub fn into_ndarray(self) -> ndarray::ArrayD<f64> {
        ndarray::ArrayD::from_shape_vec(ndarray::IxDyn(&self.shape), self.data).expect("npyz checked the shape")
    }
}

/// A frames x rows x cols stack from a .npy file.
pub fn read_stack(path: &Path) -> Result<ndarray::Array3<f64>> {
    let a = read(path)?;
    let shape = a.shape.clone();
    a.into_ndarray().into_dimensionality::<ndarray::Ix3>().map_err(|_| {
        anyhow::anyhow!("error in {}: expected frames x rows x cols, found shape {shape:?}", path.display())
    })
}

/// The magic, version and padded header of a .npy file (the data follows it).
pub fn header(descr: &str, shape: &[usize]) -> Vec<u8> {
    let shape_s = match shape.len() {
        1 => format!("({},)", shape[0]),
        _ => format!("({})", shape.iter().map(|s| s.to_string()).collect::<Vec<_>>().join(", ")),
    };
    let mut h = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape_s}, }}");
    let total = 10 + h.len() + 1;
    let pad = (64 - total % 64) % 64;
    h.push_str(&" ".repeat(pad));
    h.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend_from_slice(&(h.len() as u16).to_le_bytes());
    out.extend_from_slice(h.as_bytes());
    out
}

/// Bytes of a .npy file holding f64 or f32 values.
pub fn encode<T: Element>(shape: &[usize], data: &[T]) -> Vec<u8> {
    assert_eq!(shape.iter().product::<usize>(), data.len(), "npy shape does not match data");
    let mut out = header(T::DESCR, shape);
    let at = out.len();
    out.resize(at + data.len() * T::SIZE, 0);
    for (v, b) in data.iter().zip(out[at..].chunks_exact_mut(T::SIZE)) {
        v.put_le(b);
    }
    out
}

pub fn write_f64(path: &Path, shape: &[usize], data: &[f64]) -> Result<()> {
    std::fs::write(path, encode(shape, data)).with_context(|| format!("writing {}", path.display()))
}

/// Write an f64 array of any shape, in row-major order whatever its memory layout.
pub fn write_array<D: ndarray::Dimension>(path: &Path, a: ndarray::ArrayView<f64, D>) -> Result<()> {
    let a = a.as_standard_layout();
    write_f64(path, a.shape(), a.as_slice().expect("standard layout is contiguous"))
}

/// A number type a .npy stream holds: its dtype and its little-endian bytes.
pub trait Element: Copy {
    const DESCR: &'static str;
    const SIZE: usize;
    fn put_le(self, out: &mut [u8]);
}

impl Element for f32 {
    const DESCR: &'static str = "<f4";
    const SIZE: usize = 4;
    fn put_le(self, out: &mut [u8]) {
        out.copy_from_slice(&self.to_le_bytes());
    }
}

impl Element for f64 {
    const DESCR: &'static str = "<f8";
    const SIZE: usize = 8;
    fn put_le(self, out: &mut [u8]) {
        out.copy_from_slice(&self.to_le_bytes());
    }
}

/// A little-endian .npy file written as its data comes: the header for the final `shape` first,
/// then the values in row-major order; [`Stream::finish`] checks that exactly the shape's count
/// arrived. The bytes equal [`encode`] of the whole array. It holds its
/// 1 MiB buffer ([`STREAM_BUFFER`]) and nothing else.
pub struct Stream<T: Element> {
    path: std::path::PathBuf,
    out: std::io::BufWriter<std::fs::File>,
    remaining: usize,
    _values: std::marker::PhantomData<T>,
}

/// The write buffer of each [`Stream`], bytes.
pub const STREAM_BUFFER: usize = 1 << 20;

/// A stream of field snapshots.
pub type StreamF32 = Stream<f32>;
/// A stream of per-cell series.
pub type StreamF64 = Stream<f64>;

impl<T: Element> Stream<T> {
    pub fn create(path: &Path, shape: &[usize]) -> Result<Stream<T>> {
        use std::io::Write;
        let file = std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
        let mut out = std::io::BufWriter::with_capacity(STREAM_BUFFER, file);
        out.write_all(&header(T::DESCR, shape)).with_context(|| format!("writing {}", path.display()))?;
        Ok(Stream {
            path: path.to_path_buf(),
            out,
            remaining: shape.iter().product(),
            _values: std::marker::PhantomData,
        })
    }

    pub fn append(&mut self, data: &[T]) -> Result<()> {
        use std::io::Write;
        if data.len() > self.remaining {
            anyhow::bail!("{}: {} more values than its shape holds", self.path.display(), data.len() - self.remaining);
        }
        self.remaining -= data.len();
        // encoded through a small buffer on the stack (no copy of `data` on the heap)
        let mut bytes = [0u8; 8192];
        for chunk in data.chunks(bytes.len() / T::SIZE) {
            for (v, b) in chunk.iter().zip(bytes.chunks_exact_mut(T::SIZE)) {
                v.put_le(b);
            }
            self.out
                .write_all(&bytes[..chunk.len() * T::SIZE])
                .with_context(|| format!("writing {}", self.path.display()))?;
        }
        Ok(())
    }

    pub fn finish(mut self) -> Result<()> {
        use std::io::Write;
        if self.remaining != 0 {
            anyhow::bail!("{}: {} values short of its shape", self.path.display(), self.remaining);
        }
        self.out.flush().with_context(|| format!("writing {}", self.path.display()))?;
        self.out.get_ref().sync_data().with_context(|| format!("syncing {}", self.path.display()))
    }
}

pub fn write_f32(path: &Path, shape: &[usize], data: &[f32]) -> Result<()> {
    std::fs::write(path, encode(shape, data)).with_context(|| format!("writing {}", path.display()))
}

/// Why a .npy file could not be read; each names the file.
#[derive(Debug, thiserror::Error)]
pub enum NpyError {
    #[error("error reading {file}: {source}")]
    Read { file: String, source: std::io::Error },
    #[error("error in {file}: {problem}")]
    Bad { file: String, problem: NpyProblem },
}

/// What is wrong with the bytes of a .npy file.
#[derive(Debug, thiserror::Error)]
pub enum NpyProblem {
    #[error("not a .npy file (expected the magic \\x93NUMPY, found {found:?})")]
    NotNpy { found: Vec<u8> },
    #[error("unreadable .npy header: {0}")]
    Header(String),
    #[error("unsupported .npy version {0}")]
    Version(u8),
    #[error("unsupported dtype {0} (expected a plain number type such as <f8)")]
    NotPlain(String),
    #[error("unsupported dtype `{0}` (expected a float of 4 or 8 bytes, an integer or a bool)")]
    Dtype(String),
    #[error("shape {shape:?} has more elements than the machine can address")]
    TooManyElements { shape: Vec<usize> },
    #[error("shape {shape:?} is too large")]
    TooLarge { shape: Vec<usize> },
    #[error("truncated .npy data: shape {shape:?} needs {need} bytes, found {found}")]
    Truncated { shape: Vec<usize>, need: usize, found: usize },
    #[error("the data is longer than the header says: shape {shape:?} of {dtype} needs {need} bytes, found {found}")]
    TooLong { shape: Vec<usize>, dtype: String, need: usize, found: usize },
    #[error("reading .npy data: {0}")]
    Data(std::io::Error),
}

/// Read a .npy file (any supported dtype) as f64, with errors that name the file.
pub fn read(path: &Path) -> std::result::Result<Array, NpyError> {
    let file = || path.display().to_string();
    let bytes = std::fs::read(path).map_err(|source| NpyError::Read { file: file(), source })?;
    decode(&bytes).map_err(|problem| NpyError::Bad { file: file(), problem })
}

/// Decode .npy bytes (the `npyz` crate reads the header and the data: either byte order, C or
/// Fortran order, bool, (u)int 8-64 and float 32/64) as f64 in C order.
pub fn decode(b: &[u8]) -> std::result::Result<Array, NpyProblem> {
    use npyz::{DType, TypeChar};
    if b.len() < 10 || &b[..6] != b"\x93NUMPY" {
        return Err(NpyProblem::NotNpy { found: b[..b.len().min(6)].to_vec() });
    }
    let f = npyz::NpyFile::new(b).map_err(|e| NpyProblem::Header(e.to_string()))?;
    let shape: Vec<usize> = f.shape().iter().map(|&d| d as usize).collect();
    let fortran = f.order() == npyz::Order::Fortran;
    let DType::Plain(ts) = f.dtype() else {
        return Err(NpyProblem::NotPlain(format!("{:?}", f.dtype())));
    };
    let n = shape
        .iter()
        .try_fold(1usize, |a, &d| a.checked_mul(d))
        .ok_or_else(|| NpyProblem::TooManyElements { shape: shape.clone() })?;
    let size = ts.size_field() as usize;
    let known = matches!(
        (ts.type_char(), size),
        (TypeChar::Float, 4 | 8) | (TypeChar::Int | TypeChar::Uint, 1 | 2 | 4 | 8) | (TypeChar::Bool, 1)
    );
    if !known {
        return Err(NpyProblem::Dtype(ts.to_string()));
    }
    let need = n.checked_mul(size).ok_or_else(|| NpyProblem::TooLarge { shape: shape.clone() })?;
    // npyz reads what the header promises; a body of another length is refused here, by name
    let found = b.len().saturating_sub(header_len(b)?);
    if found < need {
        return Err(NpyProblem::Truncated { shape, need, found });
    }
    if found > need {
        return Err(NpyProblem::TooLong { shape, dtype: ts.to_string(), need, found });
    }
    let io = NpyProblem::Data;
    let raw: Vec<f64> = match (ts.type_char(), size) {
        (TypeChar::Float, 8) => f.into_vec::<f64>().map_err(io)?,
        (TypeChar::Float, 4) => f.into_vec::<f32>().map_err(io)?.into_iter().map(f64::from).collect(),
        (TypeChar::Int, 8) => f.into_vec::<i64>().map_err(io)?.into_iter().map(|x| x as f64).collect(),
        (TypeChar::Int, 4) => f.into_vec::<i32>().map_err(io)?.into_iter().map(f64::from).collect(),
        (TypeChar::Int, 2) => f.into_vec::<i16>().map_err(io)?.into_iter().map(f64::from).collect(),
        (TypeChar::Int, 1) => f.into_vec::<i8>().map_err(io)?.into_iter().map(f64::from).collect(),
        (TypeChar::Uint, 8) => f.into_vec::<u64>().map_err(io)?.into_iter().map(|x| x as f64).collect(),
        (TypeChar::Uint, 4) => f.into_vec::<u32>().map_err(io)?.into_iter().map(f64::from).collect(),
        (TypeChar::Uint, 2) => f.into_vec::<u16>().map_err(io)?.into_iter().map(f64::from).collect(),
        (TypeChar::Uint, 1) => f.into_vec::<u8>().map_err(io)?.into_iter().map(f64::from).collect(),
        (TypeChar::Bool, 1) => f.into_vec::<bool>().map_err(io)?.into_iter().map(|x| x as u8 as f64).collect(),
        _ => return Err(NpyProblem::Dtype(ts.to_string())),
    };
    let data = if fortran && shape.len() > 1 { c_order(&raw, &shape) } else { raw };
    Ok(Array { shape, data })
}

/// Bytes of the magic, version and header before the data.
fn header_len(b: &[u8]) -> std::result::Result<usize, NpyProblem> {
    let (hlen, start) = match b[6] {
        1 => (u16::from_le_bytes([b[8], b[9]]) as usize, 10),
        2 | 3 if b.len() >= 12 => (u32::from_le_bytes([b[8], b[9], b[10], b[11]]) as usize, 12),
        v => return Err(NpyProblem::Version(v)),
    };
    Ok(start + hlen)
}

/// Reorder column-major (Fortran) data of `shape` into row-major order.
fn c_order(f: &[f64], shape: &[usize]) -> Vec<f64> {
    let mut out = vec![0.0; f.len()];
    let mut idx = vec![0usize; shape.len()];
    for (c_pos, o) in out.iter_mut().enumerate() {
        // decompose c_pos in row-major, recompose in column-major
        let mut rem = c_pos;
        for d in (0..shape.len()).rev() {
            idx[d] = rem % shape[d];
            rem /= shape[d];
        }
        let mut f_pos = 0;
        for d in (0..shape.len()).rev() {
            f_pos = f_pos * shape[d] + idx[d];
        }
        *o = f[f_pos];
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn a_stream_writes_the_bytes_of_the_whole_array_and_counts_its_values() {
        let dir = tempfile::tempdir().unwrap();
        // 3 x 1500 values in pieces of 1500 (more than one stack buffer) and a tail of 7
        let v: Vec<f64> = (0..4507).map(|i| (i as f64).sin() * 1e3).collect();
        let path = dir.path().join("s.npy");
        let mut s = StreamF64::create(&path, &[v.len()]).unwrap();
        for piece in v.chunks(1500) {
            s.append(piece).unwrap();
        }
        s.finish().unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), encode(&[v.len()], &v));
        let f: Vec<f32> = v.iter().map(|x| *x as f32).collect();
        let mut s = StreamF32::create(&path, &[2, 2]).unwrap();
        s.append(&f[..4]).unwrap();
        assert!(s.append(&f[..1]).unwrap_err().to_string().contains("1 more values than its shape holds"));
        s.finish().unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), encode(&[2, 2], &f[..4]));
        let mut s = StreamF64::create(&path, &[3]).unwrap();
        s.append(&v[..2]).unwrap();
        assert!(s.finish().unwrap_err().to_string().contains("1 values short of its shape"));
    }

    #[test]
    fn roundtrip_and_truncation() {
        let b = encode(&[2, 3], &[1.0, 2.0, 3.0, 4.0, 5.0, -6.5]);
        assert_eq!(b.len() % 16, 0);
        let a = decode(&b).unwrap();
        assert_eq!(a.shape, vec![2, 3]);
        assert_eq!(a.data[5], -6.5);
        let e = decode(&b[..b.len() - 3]).unwrap_err().to_string();
        assert!(e.contains("truncated"), "{e}");
        // the same 2 x 3 array stored column-major reads back row-major
        let f = encode(&[2, 3], &[1.0, 4.0, 2.0, 5.0, 3.0, -6.5]);
        let at = f.windows(5).position(|w| w == b"False").unwrap();
        let mut fb = f.clone();
        fb[at..at + 5].copy_from_slice(b"True ");
        let a = decode(&fb).unwrap();
        assert_eq!(a.data, vec![1.0, 2.0, 3.0, 4.0, 5.0, -6.5]);
    }
    #[test]
    fn big_endian_and_16_bit_arrays_read() {
        let mut b = header(">f8", &[3]);
        for x in [1.5f64, -2.0, 1e300] {
            b.extend_from_slice(&x.to_be_bytes());
        }
        assert_eq!(decode(&b).unwrap().data, vec![1.5, -2.0, 1e300]);
        let mut b = header("<u2", &[2]);
        for x in [7u16, 65535] {
            b.extend_from_slice(&x.to_le_bytes());
        }
        assert_eq!(decode(&b).unwrap().data, vec![7.0, 65535.0]);
        let b = header("<c16", &[1]);
        assert!(decode(&b).unwrap_err().to_string().contains("unsupported dtype `<c16`"));
    }
}
