//! Grey-level images for PIV: baseline TIFF (uncompressed, 8/16/32-bit grey or float, strips,
//! either byte order; the first page of a stack), PNG (8/16-bit grey, or RGB(A) averaged to
//! grey) and 2-D .npy arrays. Intensities are f32 in the file's own units; PIV does not care
//! about the scale. Row 0 is the top of the image (image convention, y down).

use anyhow::{anyhow, bail, Result};
use std::path::Path;

#[derive(Debug, Clone, PartialEq)]
pub struct Image {
    pub width: usize,
    pub height: usize,
    pub data: Vec<f32>,
}

impl Image {
    pub fn new(width: usize, height: usize, data: Vec<f32>) -> Image {
        assert_eq!(width * height, data.len(), "image size");
        Image { width, height, data }
    }
    #[inline]
    pub fn at(&self, x: usize, y: usize) -> f32 {
        self.data[y * self.width + x]
    }
}

/// Read an image by extension (.tif/.tiff, .png, .npy).
pub fn read(path: &Path) -> Result<Image> {
    let img = read_any(path)?;
    if let Some(i) = img.data.iter().position(|v| !v.is_finite()) {
        bail!(
            "error in {}: pixel at row {}, column {} is {} (expected finite grey levels)",
            path.display(),
            i / img.width.max(1) + 1,
            i % img.width.max(1) + 1,
            img.data[i]
        );
    }
    Ok(img)
}

fn read_any(path: &Path) -> Result<Image> {
    let ext = path.extension().and_then(|e| e.to_str()).map(|e| e.to_ascii_lowercase());
    let name = path.display().to_string();
    match ext.as_deref() {
        Some("tif") | Some("tiff") => {
            let b = std::fs::read(path).map_err(|e| anyhow!("error reading {name}: {e}"))?;
            decode_tiff(&b).map_err(|e| anyhow!("error in {name}: {e}"))
        }
        Some("png") => {
            let f = std::fs::File::open(path).map_err(|e| anyhow!("error reading {name}: {e}"))?;
            decode_png(f).map_err(|e| anyhow!("error in {name}: {e}"))
        }
        Some("npy") => {
            let a = crate::npy::read(path)?;
            if a.shape.len() != 2 {
                bail!("error in {name}: expected a 2-D image array, found shape {:?}", a.shape);
            }
            Ok(Image::new(a.shape[1], a.shape[0], a.data.iter().map(|&v| v as f32).collect()))
        }
        _ => bail!("error in {name}: expected an image as .tif, .png or .npy"),
    }
}

fn decode_png(r: impl std::io::Read) -> Result<Image> {
    let mut dec = png::Decoder::new(std::io::BufReader::new(r));
    dec.set_transformations(png::Transformations::EXPAND);
    let mut reader = dec.read_info().map_err(|e| anyhow!("not a readable PNG ({e})"))?;
    let mut buf = vec![0u8; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).map_err(|e| anyhow!("corrupt PNG data ({e})"))?;
    let (w, h) = (info.width as usize, info.height as usize);
    let ch = info.color_type.samples();
    let wide = info.bit_depth == png::BitDepth::Sixteen;
    let sample = |i: usize| -> f32 {
        if wide {
            u16::from_be_bytes([buf[2 * i], buf[2 * i + 1]]) as f32
        } else {
            buf[i] as f32
        }
    };
    let grey = if ch >= 3 { 3 } else { 1 };
    let data = (0..w * h).map(|p| (0..grey).map(|c| sample(p * ch + c)).sum::<f32>() / grey as f32).collect();
    Ok(Image::new(w, h, data))
}

/// Decode the first page of a baseline TIFF.
pub fn decode_tiff(b: &[u8]) -> Result<Image> {
    if b.len() < 8 {
        bail!("not a TIFF (file of {} bytes)", b.len());
    }
    let le = match &b[..2] {
        b"II" => true,
        b"MM" => false,
        m => bail!("not a TIFF (expected `II` or `MM`, found {m:?})"),
    };
    let u16_at = |o: usize| -> Result<u16> {
        let s = b.get(o..o + 2).ok_or_else(|| anyhow!("truncated TIFF at byte {o}"))?;
        Ok(if le { u16::from_le_bytes([s[0], s[1]]) } else { u16::from_be_bytes([s[0], s[1]]) })
    };
    let u32_at = |o: usize| -> Result<u32> {
        let s = b.get(o..o + 4).ok_or_else(|| anyhow!("truncated TIFF at byte {o}"))?;
        let a = [s[0], s[1], s[2], s[3]];
        Ok(if le { u32::from_le_bytes(a) } else { u32::from_be_bytes(a) })
    };
    if u16_at(2)? != 42 {
        bail!("unsupported TIFF variant (magic {}, expected 42; BigTIFF is not supported)", u16_at(2)?);
    }
    let ifd = u32_at(4)? as usize;
    let n = u16_at(ifd)? as usize;
    // tag -> values (SHORT or LONG)
    let mut tags = std::collections::BTreeMap::new();
    for i in 0..n {
        let e = ifd + 2 + 12 * i;
        let (tag, typ, cnt) = (u16_at(e)?, u16_at(e + 2)?, u32_at(e + 4)? as usize);
        let size = match typ {
            3 => 2,
            4 => 4,
            _ => continue,
        };
        let at = if size * cnt <= 4 { e + 8 } else { u32_at(e + 8)? as usize };
        let vals: Vec<usize> = (0..cnt)
            .map(|k| {
                if size == 2 {
                    u16_at(at + 2 * k).map(|v| v as usize)
                } else {
                    u32_at(at + 4 * k).map(|v| v as usize)
                }
            })
            .collect::<Result<_>>()?;
        tags.insert(tag, vals);
    }
    let one = |t: u16, default: Option<usize>| -> Result<usize> {
        tags.get(&t).and_then(|v| v.first().copied()).or(default).ok_or_else(|| anyhow!("TIFF tag {t} missing"))
    };
    let (w, h) = (one(256, None)?, one(257, None)?);
    let bits = one(258, Some(1))?;
    let compression = one(259, Some(1))?;
    let spp = one(277, Some(1))?;
    let format = one(339, Some(1))?;
    if compression != 1 {
        bail!("compressed TIFF (compression {compression}) is not supported: save it uncompressed, or as PNG/.npy");
    }
    if spp != 1 {
        bail!("TIFF with {spp} samples per pixel: PIV needs a single-channel grey image");
    }
    if !matches!((bits, format), (8, 1) | (16, 1) | (32, 1) | (32, 3)) {
        bail!("TIFF with {bits}-bit samples of format {format} is not supported (8/16/32-bit grey or 32-bit float)");
    }
    let offsets = tags.get(&273).ok_or_else(|| anyhow!("TIFF without strip offsets"))?;
    let counts = tags.get(&279).ok_or_else(|| anyhow!("TIFF without strip byte counts"))?;
    let bpp = bits / 8;
    let mut raw = Vec::with_capacity(w * h * bpp);
    for (&o, &c) in offsets.iter().zip(counts) {
        let s = b
            .get(o..o + c)
            .ok_or_else(|| anyhow!("truncated TIFF: strip at byte {o} of {c} bytes, file has {}", b.len()))?;
        raw.extend_from_slice(s);
    }
    if raw.len() < w * h * bpp {
        bail!("truncated TIFF: {} x {} x {bpp} bytes needed, strips hold {}", w, h, raw.len());
    }
    let data = raw[..w * h * bpp]
        .chunks_exact(bpp)
        .map(|c| match (bpp, format) {
            (1, _) => c[0] as f32,
            (2, _) => (if le { u16::from_le_bytes([c[0], c[1]]) } else { u16::from_be_bytes([c[0], c[1]]) }) as f32,
            (4, 3) => {
                let a = [c[0], c[1], c[2], c[3]];
                if le {
                    f32::from_le_bytes(a)
                } else {
                    f32::from_be_bytes(a)
                }
            }
            _ => {
                let a = [c[0], c[1], c[2], c[3]];
                (if le { u32::from_le_bytes(a) } else { u32::from_be_bytes(a) }) as f32
            }
        })
        .collect();
    Ok(Image::new(w, h, data))
}
