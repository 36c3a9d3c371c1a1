//! Minimal NumPy `.npy` (format 1.0/2.0) reading and writing for little-endian f64, f32,
//! i64, i32, i8 and u8 arrays in C order: the interchange format for fields and trajectories.

use anyhow::{anyhow, bail, Context, Result};
use std::path::Path;

/// An array read from a .npy file, converted to f64.
#[derive(Debug, Clone, PartialEq)]
pub struct Array {
    pub shape: Vec<usize>,
    pub data: Vec<f64>,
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

/// Bytes of a .npy file holding f64 values.
pub fn encode_f64(shape: &[usize], data: &[f64]) -> Vec<u8> {
    assert_eq!(shape.iter().product::<usize>(), data.len(), "npy shape does not match data");
    let mut out = header("<f8", shape);
    for v in data {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out
}

/// Bytes of a .npy file holding f32 values.
pub fn encode_f32(shape: &[usize], data: &[f32]) -> Vec<u8> {
    assert_eq!(shape.iter().product::<usize>(), data.len(), "npy shape does not match data");
    let mut out = header("<f4", shape);
    for v in data {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out
}

pub fn write_f64(path: &Path, shape: &[usize], data: &[f64]) -> Result<()> {
    std::fs::write(path, encode_f64(shape, data)).with_context(|| format!("writing {}", path.display()))
}

pub fn write_f32(path: &Path, shape: &[usize], data: &[f32]) -> Result<()> {
    std::fs::write(path, encode_f32(shape, data)).with_context(|| format!("writing {}", path.display()))
}

/// Read a .npy file (any supported dtype) as f64, with errors that name the file.
pub fn read(path: &Path) -> Result<Array> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    decode(&bytes).map_err(|e| anyhow!("error in {}: {e}", path.display()))
}

pub fn decode(b: &[u8]) -> Result<Array> {
    if b.len() < 10 || &b[..6] != b"\x93NUMPY" {
        bail!("not a .npy file (expected the magic \\x93NUMPY, found {:?})", &b[..b.len().min(6)]);
    }
    let (hlen, start) = match b[6] {
        1 => (u16::from_le_bytes([b[8], b[9]]) as usize, 10),
        2 | 3 => {
            if b.len() < 12 {
                bail!("truncated .npy header");
            }
            (u32::from_le_bytes([b[8], b[9], b[10], b[11]]) as usize, 12)
        }
        v => bail!("unsupported .npy version {v}"),
    };
    if b.len() < start + hlen {
        bail!("truncated .npy header (expected {} bytes, found {})", start + hlen, b.len());
    }
    let h = std::str::from_utf8(&b[start..start + hlen])?;
    let field = |k: &str| -> Result<&str> {
        let i = h.find(&format!("'{k}'")).ok_or_else(|| anyhow!("header has no '{k}'"))?;
        Ok(h[i + k.len() + 2..].trim_start().trim_start_matches(':').trim_start())
    };
    let descr = field("descr")?;
    let descr = descr.trim_start_matches('\'');
    let descr = &descr[..descr.find('\'').ok_or_else(|| anyhow!("bad descr"))?];
    let fortran = field("fortran_order")?.starts_with("True");
    let sh = field("shape")?;
    let sh =
        &sh[sh.find('(').ok_or_else(|| anyhow!("bad shape"))? + 1..sh.find(')').ok_or_else(|| anyhow!("bad shape"))?];
    let shape: Vec<usize> = sh
        .split(',')
        .map(|s| s.trim())
        .filter(|s| !s.is_empty())
        .map(|s| s.parse::<usize>().map_err(|_| anyhow!("bad shape entry `{s}`")))
        .collect::<Result<_>>()?;
    let n = shape
        .iter()
        .try_fold(1usize, |a, &d| a.checked_mul(d))
        .ok_or_else(|| anyhow!("shape {shape:?} has more elements than this machine can address"))?;
    let body = &b[start + hlen..];
    let (size, conv): (usize, fn(&[u8]) -> f64) = match descr {
        "<f8" => (8, |c| f64::from_le_bytes(c.try_into().unwrap())),
        "<f4" => (4, |c| f32::from_le_bytes(c.try_into().unwrap()) as f64),
        "<i8" => (8, |c| i64::from_le_bytes(c.try_into().unwrap()) as f64),
        "<i4" => (4, |c| i32::from_le_bytes(c.try_into().unwrap()) as f64),
        "|i1" => (1, |c| c[0] as i8 as f64),
        "|u1" => (1, |c| c[0] as f64),
        "|b1" => (1, |c| c[0] as f64),
        d => bail!("unsupported dtype `{d}` (expected <f8, <f4, <i8, <i4, |i1 or |u1)"),
    };
    let need = n.checked_mul(size).ok_or_else(|| anyhow!("shape {shape:?} is too large"))?;
    if body.len() < need {
        bail!("truncated .npy data: shape {shape:?} needs {need} bytes, found {}", body.len());
    }
    if body.len() > need {
        bail!(
            "the data is longer than the header says: shape {shape:?} of {descr} needs {need} bytes, found {}",
            body.len()
        );
    }
    let raw: Vec<f64> = body[..n * size].chunks_exact(size).map(conv).collect();
    let data = if fortran && shape.len() > 1 { c_order(&raw, &shape) } else { raw };
    Ok(Array { shape, data })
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
    fn roundtrip_and_truncation() {
        let b = encode_f64(&[2, 3], &[1.0, 2.0, 3.0, 4.0, 5.0, -6.5]);
        assert_eq!(b.len() % 16, 0);
        let a = decode(&b).unwrap();
        assert_eq!(a.shape, vec![2, 3]);
        assert_eq!(a.data[5], -6.5);
        let e = decode(&b[..b.len() - 3]).unwrap_err().to_string();
        assert!(e.contains("truncated"), "{e}");
        // the same 2 x 3 array stored column-major reads back row-major
        let f = encode_f64(&[2, 3], &[1.0, 4.0, 2.0, 5.0, 3.0, -6.5]);
        let at = f.windows(5).position(|w| w == b"False").unwrap();
        let mut fb = f.clone();
        fb[at..at + 5].copy_from_slice(b"True ");
        let a = decode(&fb).unwrap();
        assert_eq!(a.data, vec![1.0, 2.0, 3.0, 4.0, 5.0, -6.5]);
    }
}
