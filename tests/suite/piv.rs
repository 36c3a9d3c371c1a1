//! PIV on synthetic particle images with a known displacement (uniform 3.3 px shift plus a
//! vortex of 2 px peak), on the shipped MDCK bead images against PIVlab's output, and the
//! image readers.

use episcale::experiment::image::{self, Image};
use episcale::experiment::piv::{piv, rms_error, shift_plus_vortex, synthetic_pair, PivOptions};
use std::path::Path;

#[test]
fn synthetic_shift_plus_vortex_is_recovered() {
    let n = 512;
    let truth = shift_plus_vortex(n as f64 / 2.0, n as f64 / 2.0, n as f64 / 6.0);
    let (a, b) = synthetic_pair(n, n, 0.05, 3.0, 2.0, 11, &truth);
    let single = piv(&a, &b, &PivOptions { passes: vec![32], ..Default::default() }).unwrap();
    let multi = piv(&a, &b, &PivOptions::default()).unwrap();
    let (es, em) = (rms_error(&single, &truth), rms_error(&multi, &truth));
    // Measured (seed 11): single pass 0.082 px, 64 -> 32 with deformation 0.027 px; the
    // marks for good PIV are about 0.1 and 0.06 px. The single-pass error is mostly
    // the loss-of-pairs bias at 3.3 px (mean u error -0.046 px), which deformation removes.
    assert!(es < 0.1, "single pass rms {es}");
    assert!(em < 0.06 && em < 0.6 * es, "multi-pass rms {em} (single {es})");
    assert_eq!((multi.rows(), multi.cols(), multi.window, multi.step), (31, 31, 32, 16));
}

#[test]
fn shipped_bead_pair_agrees_with_pivlab() {
    let d = "data/ladoux-mege-tfm-mdck";
    let u = episcale::npy::read(Path::new(&format!("{d}/npy/pivlab_u_original.npy"))).unwrap();
    let v = episcale::npy::read(Path::new(&format!("{d}/npy/pivlab_v_original.npy"))).unwrap();
    let a = image::read(Path::new(&format!("{d}/forPIV/0000.tif"))).unwrap();
    let b = image::read(Path::new(&format!("{d}/forPIV/0001.tif"))).unwrap();
    let f = piv(&a, &b, &PivOptions::default()).unwrap();
    assert_eq!((f.rows(), f.cols()), (19, 32)); // PIVlab's grid for 540 x 330 at 32/16
    let corr = |x: &[f64], y: &[f64]| {
        let (mx, my) = (x.iter().sum::<f64>() / x.len() as f64, y.iter().sum::<f64>() / y.len() as f64);
        let c: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
        let sx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
        let sy: f64 = y.iter().map(|b| (b - my).powi(2)).sum();
        c / (sx * sy).sqrt()
    };
    let (fu, fv) = (f.u.as_slice().unwrap(), f.v.as_slice().unwrap());
    let (cu, cv) = (corr(fu, &u.data[..608]), corr(fv, &v.data[..608]));
    let mut diff: Vec<f64> = (0..608).map(|i| (fu[i] - u.data[i]).hypot(fv[i] - v.data[i])).collect();
    diff.sort_by(f64::total_cmp);
    // Measured: correlation u 0.955, v 0.931; median |difference| 0.150 px against a PIVlab
    // RMS displacement of 1.05 px. Two independent implementations (grids half a pixel apart,
    // different interpolation and validation) on a bead field with sharp gradients: the bounds
    // check that both see the same field, with the same signs (v positive down in both).
    eprintln!("PIV vs PIVlab: correlation u {cu:.3}, v {cv:.3}, median difference {:.3} px", diff[304]);
    assert!(cu > 0.9 && cv > 0.88, "correlation u {cu}, v {cv}");
    assert!(diff[304] < 0.25, "median difference {} px", diff[304]);
}

#[test]
fn bad_frames_are_refused_clearly() {
    let a = Image::new(64, 64, vec![0.0; 64 * 64]);
    let b = Image::new(32, 64, vec![0.0; 32 * 64]);
    let e = piv(&a, &b, &PivOptions::default()).unwrap_err().to_string();
    assert!(e.contains("differ in size") && e.contains("32 x 64"), "{e}");
    let e = piv(&a, &a, &PivOptions { passes: vec![128], ..Default::default() }).unwrap_err().to_string();
    assert!(e.contains("128 px does not fit"), "{e}");
    let tif = std::fs::read("data/ladoux-mege-tfm-mdck/forPIV/0000.tif").unwrap();
    let e = image::decode_tiff(&tif[..5000]).unwrap_err().to_string();
    assert!(e.contains("truncated TIFF"), "{e}");
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("frame.bmp");
    std::fs::write(&p, b"BM").unwrap();
    let e = image::read(&p).unwrap_err().to_string();
    assert!(e.contains("frame.bmp") && e.contains(".tif, .png or .npy"), "{e}");
}

#[test]
fn tiff_png_and_npy_frames_read_the_same_pixels() {
    let tif = image::read(Path::new("data/ladoux-mege-tfm-mdck/forPIV/0001.tif")).unwrap();
    assert_eq!((tif.width, tif.height), (540, 330));
    let dir = tempfile::tempdir().unwrap();
    let png_path = dir.path().join("f.png");
    {
        let f = std::fs::File::create(&png_path).unwrap();
        let mut enc = png::Encoder::new(std::io::BufWriter::new(f), 540, 330);
        enc.set_color(png::ColorType::Grayscale);
        enc.set_depth(png::BitDepth::Eight);
        let bytes: Vec<u8> = tif.data.iter().map(|&v| v as u8).collect();
        enc.write_header().unwrap().write_image_data(&bytes).unwrap();
    }
    assert_eq!(image::read(&png_path).unwrap(), tif);
    let npy_path = dir.path().join("f.npy");
    let d: Vec<f64> = tif.data.iter().map(|&v| v as f64).collect();
    episcale::npy::write_f64(&npy_path, &[330, 540], &d).unwrap();
    assert_eq!(image::read(&npy_path).unwrap(), tif);
}

#[test]
fn compressed_and_16_bit_tiffs_read_as_the_plain_one() {
    use tiff::encoder::{colortype, Compression, DeflateLevel, TiffEncoder};
    let tif = image::read(Path::new("data/ladoux-mege-tfm-mdck/forPIV/0001.tif")).unwrap();
    let grey: Vec<u8> = tif.data.iter().map(|&v| v as u8).collect();
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, c: Compression, wide: Option<&[u16]>| {
        let p = dir.path().join(name);
        let mut e = TiffEncoder::new(std::fs::File::create(&p).unwrap()).unwrap().with_compression(c);
        match wide {
            Some(w) => e.write_image::<colortype::Gray16>(540, 330, w).unwrap(),
            None => e.write_image::<colortype::Gray8>(540, 330, &grey).unwrap(),
        }
        p
    };
    let lzw = write("lzw.tif", Compression::Lzw, None);
    let deflate = write("deflate.tif", Compression::Deflate(DeflateLevel::default()), None);
    let packbits = write("packbits.tif", Compression::Packbits, None);
    let wide: Vec<u16> = grey.iter().map(|&v| v as u16 * 256).collect();
    let sixteen = write("16bit.tif", Compression::Lzw, Some(&wide));
    assert_eq!(image::read(&packbits).unwrap(), tif, "PackBits");
    assert_eq!(image::read(&lzw).unwrap(), tif, "LZW");
    assert_eq!(image::read(&deflate).unwrap(), tif, "Deflate");
    let w = image::read(&sixteen).unwrap();
    assert!(w.data.iter().zip(&tif.data).all(|(a, b)| *a == b * 256.0), "16-bit grey levels kept");
}
