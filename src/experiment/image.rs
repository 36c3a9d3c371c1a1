//! Grey-level images for PIV: TIFF (the first page of a stack, compressed or not; see
//! [`decode_tiff`]), PNG (8/16-bit grey, or RGB(A) averaged to
//! grey) and 2-D .npy arrays. Intensities are f32 in the file's own units; PIV does not care
//! about the scale. Row 0 is the top of the image (image convention, y down).

use super::error::{self, PngProblem, ReadError, TiffProblem};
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
pub fn read(path: &Path) -> Result<Image, ReadError> {
    let img = read_any(path)?;
    if let Some(i) = img.data.iter().position(|v| !v.is_finite()) {
        return Err(ReadError::NonFinitePixel {
            file: path.display().to_string(),
            row: i / img.width.max(1) + 1,
            column: i % img.width.max(1) + 1,
            value: img.data[i],
        });
    }
    Ok(img)
}

fn read_any(path: &Path) -> Result<Image, ReadError> {
    let ext = path.extension().and_then(|e| e.to_str()).map(|e| e.to_ascii_lowercase());
    let file = || path.display().to_string();
    match ext.as_deref() {
        Some("tif") | Some("tiff") => {
            let b = std::fs::read(path).map_err(error::io(path))?;
            decode_tiff(&b).map_err(|problem| ReadError::Tiff { file: file(), problem })
        }
        Some("png") => {
            let f = std::fs::File::open(path).map_err(error::io(path))?;
            decode_png(f).map_err(|problem| ReadError::Png { file: file(), problem })
        }
        Some("npy") => {
            let a = crate::npy::read(path)?;
            if a.shape.len() != 2 {
                return Err(ReadError::ImageShape { file: file(), shape: a.shape });
            }
            Ok(Image::new(a.shape[1], a.shape[0], a.data.iter().map(|&v| v as f32).collect()))
        }
        _ => Err(ReadError::ImageExtension { file: file() }),
    }
}

fn decode_png(r: impl std::io::Read) -> Result<Image, PngProblem> {
    let mut dec = png::Decoder::new(std::io::BufReader::new(r));
    dec.set_transformations(png::Transformations::EXPAND);
    let mut reader = dec.read_info().map_err(|e| PngProblem::NotPng(e.to_string()))?;
    let mut buf = vec![0u8; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).map_err(|e| PngProblem::Corrupt(e.to_string()))?;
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

/// Decode the first page of a TIFF (the `tiff` crate: uncompressed, LZW, Deflate or PackBits,
/// strips or tiles, either byte order; 8/16/32/64-bit integer or float grey, or RGB(A) averaged
/// to grey as for PNG).
pub fn decode_tiff(b: &[u8]) -> Result<Image, TiffProblem> {
    use tiff::decoder::{Decoder, DecodingResult};
    use tiff::ColorType;
    let why = |e: tiff::TiffError| match e {
        tiff::TiffError::IoError(io) if io.kind() == std::io::ErrorKind::UnexpectedEof => {
            TiffProblem::EndsEarly { bytes: b.len() }
        }
        e => TiffProblem::Unreadable(e.to_string()),
    };
    let mut dec = Decoder::new(std::io::Cursor::new(b)).map_err(why)?;
    let (w, h) = dec.dimensions().map_err(why)?;
    let channels = match dec.colortype().map_err(why)? {
        ColorType::Gray(_) => 1,
        ColorType::GrayA(_) => 2,
        ColorType::RGB(_) => 3,
        ColorType::RGBA(_) => 4,
        c => return Err(TiffProblem::ColourType(format!("{c:?}"))),
    };
    let px: Vec<f32> = match dec.read_image().map_err(why)? {
        DecodingResult::U8(v) => v.into_iter().map(f32::from).collect(),
        DecodingResult::U16(v) => v.into_iter().map(f32::from).collect(),
        DecodingResult::U32(v) => v.into_iter().map(|x| x as f32).collect(),
        DecodingResult::U64(v) => v.into_iter().map(|x| x as f32).collect(),
        DecodingResult::I8(v) => v.into_iter().map(f32::from).collect(),
        DecodingResult::I16(v) => v.into_iter().map(f32::from).collect(),
        DecodingResult::I32(v) => v.into_iter().map(|x| x as f32).collect(),
        DecodingResult::I64(v) => v.into_iter().map(|x| x as f32).collect(),
        DecodingResult::F32(v) => v,
        DecodingResult::F64(v) => v.into_iter().map(|x| x as f32).collect(),
        #[allow(unreachable_patterns)]
        _ => return Err(TiffProblem::SampleFormat),
    };
    let (w, h) = (w as usize, h as usize);
    if px.len() != w * h * channels {
        return Err(TiffProblem::TooFewSamples { width: w, height: h, channels, found: px.len() });
    }
    // grey: the colour channels averaged, alpha dropped
    let colour = if channels >= 3 { 3 } else { 1 };
    let data = px.chunks_exact(channels).map(|c| c[..colour].iter().sum::<f32>() / colour as f32).collect();
    Ok(Image::new(w, h, data))
}
