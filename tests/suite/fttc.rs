//! FTTC: forward-then-inverse round trip, and the shipped MDCK traction from the shipped PIV.

use episcale::experiment::fttc::{displacement, traction};
use rand::{RngExt, SeedableRng};

#[test]
fn forward_then_inverse_recovers_the_traction_without_regularisation() {
    let (ny, nx) = (19, 32);
    let mut r = rand_pcg::Pcg64::seed_from_u64(7);
    let mut tx: Vec<f64> = (0..ny * nx).map(|_| r.random::<f64>() * 400.0 - 200.0).collect();
    let mut ty: Vec<f64> = (0..ny * nx).map(|_| r.random::<f64>() * 400.0 - 200.0).collect();
    // the k = 0 mode carries no information (zeroed in both directions): use zero-mean fields
    for t in [&mut tx, &mut ty] {
        let m = t.iter().sum::<f64>() / t.len() as f64;
        t.iter_mut().for_each(|v| *v -= m);
    }
    let (s, e, nu) = (1.024e-5, 15000.0, 0.5);
    let (ux, uy) = displacement(&tx, &ty, ny, nx, s, e, nu);
    let (bx, by) = traction(&ux, &uy, ny, nx, s, e, nu, 0.0);
    let err = tx.iter().zip(&bx).chain(ty.iter().zip(&by)).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    // The Nyquist off-diagonal is zero in both directions, so the round trip is exact up to
    // the FFTs' round-off (~1e-13 of 200 Pa).
    assert!(err < 1e-9, "max error {err} Pa");
}

fn read_txt(path: &str, cols: usize) -> Vec<Vec<f64>> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.split_whitespace().take(cols).map(|v| v.parse().unwrap()).collect())
        .collect()
}

#[test]
fn shipped_traction_is_reproduced_from_the_shipped_piv() {
    for k in [1, 8] {
        let piv = read_txt(&format!("data/ladoux-mege-tfm-mdck/FTTC_Output/PIV{k}.txt"), 4);
        let tr = read_txt(&format!("data/ladoux-mege-tfm-mdck/FTTC_Output/Traction_PIV{k}.txt"), 4);
        assert_eq!(piv.len(), 19 * 32);
        let px = 6.4e-7; // m per px (FTTCparameters_PIV1.txt)
        let ux: Vec<f64> = piv.iter().map(|r| r[2] * px).collect();
        let uy: Vec<f64> = piv.iter().map(|r| r[3] * px).collect();
        let (tx, ty) = traction(&ux, &uy, 19, 32, 16.0 * px, 15000.0, 0.5, 9e-10f64.powi(2));
        let num: f64 = tx.iter().zip(&tr).map(|(a, r)| (a - r[2]).powi(2)).sum::<f64>()
            + ty.iter().zip(&tr).map(|(a, r)| (a - r[3]).powi(2)).sum::<f64>();
        let den: f64 = tr.iter().map(|r| r[2] * r[2] + r[3] * r[3]).sum();
        let rel = (num / den).sqrt();
        // the data README: an independent FTTC reproduces the plugin to about 0.4-0.5 %
        assert!(rel < 0.01, "frame {k}: relative L2 difference {rel}");
        eprintln!("FTTC frame {k}: relative L2 difference to the shipped traction {rel:.2e}");
    }
}
