//! The block kernels with 8-node blocks in one AVX register (`Y8`), and the proof that this CPU
//! has AVX ([`Avx`]) without which they cannot be entered.
//!
//! Their soundness rests on two facts this module keeps. A `Y8` value exists only inside it:
//! the type is private, and the only code that can name it is the kernels included below,
//! whose only entry points take an [`Avx`]. And an [`Avx`] exists only where the CPU was found
//! to have AVX: its field is private and [`Avx::detect`] is its only constructor. Every function
//! that uses `Y8` is `#[inline(always)]`, so it compiles with AVX inside the
//! `#[target_feature(enable = "avx")]` functions that the entry points call.

use super::lanes::{Lanes, LANES};
use super::*;

/// Proof that this CPU has AVX: made only by [`Avx::detect`], required by every AVX kernel.
#[derive(Clone, Copy, PartialEq, Eq)]
pub struct Avx(());

impl Avx {
    /// `Some` where the CPU has AVX.
    pub fn detect() -> Option<Avx> {
        std::arch::is_x86_feature_detected!("avx").then_some(Avx(()))
    }
}

impl std::fmt::Debug for Avx {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Avx")
    }
}

/// A block of [`LANES`] nodes in one AVX register: the same lane-by-lane arithmetic as
/// [`F8`](super::lanes::F8) (IEEE single precision, no fused multiply-add), so the same bits, in
/// half the instructions. Private to this module: its safe methods run AVX instructions, and the
/// only code that can name it is the kernels below, entered only with an [`Avx`].
#[derive(Clone, Copy)]
struct Y8(std::arch::x86_64::__m256);

mod y8 {
    // SAFETY (every block below): the intrinsics need AVX, which every holder of a `Y8` has
    // (the module's doc); loads and stores check their bounds first.
    use super::{Lanes, LANES, Y8};
    use std::arch::x86_64::*;
    use std::ops::{Add, Mul, Neg, Sub};

    macro_rules! y8_op {
        ($tr:ident, $f:ident, $intrinsic:ident) => {
            impl $tr for Y8 {
                type Output = Y8;
                #[inline(always)]
                fn $f(self, o: Y8) -> Y8 {
                    Y8(unsafe { $intrinsic(self.0, o.0) })
                }
            }
        };
    }
    y8_op!(Add, add, _mm256_add_ps);
    y8_op!(Sub, sub, _mm256_sub_ps);
    y8_op!(Mul, mul, _mm256_mul_ps);
    impl Neg for Y8 {
        type Output = Y8;
        /// The sign bit flipped, as `-x` does.
        #[inline(always)]
        fn neg(self) -> Y8 {
            Y8(unsafe { _mm256_xor_ps(self.0, _mm256_set1_ps(-0.0)) })
        }
    }

    impl Y8 {
        #[inline(always)]
        fn lanes(self) -> [f32; LANES] {
            let mut a = [0f32; LANES];
            unsafe { _mm256_storeu_ps(a.as_mut_ptr(), self.0) };
            a
        }
    }

    impl Lanes for Y8 {
        #[inline(always)]
        fn splat(x: f32) -> Self {
            Y8(unsafe { _mm256_set1_ps(x) })
        }
        #[inline(always)]
        fn load(s: &[f32], at: usize) -> Self {
            assert!(at + LANES <= s.len(), "a block lies inside its row");
            Y8(unsafe { _mm256_loadu_ps(s.as_ptr().add(at)) })
        }
        #[inline(always)]
        fn store(self, s: &mut [f32], at: usize) {
            assert!(at + LANES <= s.len(), "a block lies inside its row");
            unsafe { _mm256_storeu_ps(s.as_mut_ptr().add(at), self.0) }
        }
        /// `vminps`: the rule of [`Lanes::min`] (`o` where they tie or either is NaN).
        #[inline(always)]
        fn min(self, o: Self) -> Self {
            Y8(unsafe { _mm256_min_ps(self.0, o.0) })
        }
        #[inline(always)]
        fn max(self, o: Self) -> Self {
            Y8(unsafe { _mm256_max_ps(self.0, o.0) })
        }
        #[inline(always)]
        fn min_lane(self) -> f32 {
            self.lanes().into_iter().fold(f32::INFINITY, Lanes::min)
        }
        #[inline(always)]
        fn max_lane(self) -> f32 {
            self.lanes().into_iter().fold(f32::NEG_INFINITY, Lanes::max)
        }
        #[inline(always)]
        fn add_lanes(self, acc: &mut [f32; LANES], at: usize) {
            // a whole block starts on a multiple of 8 within its row (see `blocks!`)
            assert_eq!(at % LANES, 0, "an 8-node block starts on a multiple of 8");
            (Y8::load(acc, 0) + self).store(acc, 0);
        }
    }
}

/// The 8-node block of the kernels below.
type W8 = Y8;

mod inner {
    use super::*;
    include!("kernels.rs");
}

/// [`super::portable::cell_step`] with AVX blocks.
pub(super) fn cell_step(_: Avx, c: &mut Cell, sc: &mut Scratch, step: &Pass3, area_coef: f64) {
    #[target_feature(enable = "avx")]
    fn run(c: &mut Cell, sc: &mut Scratch, step: &Pass3, area_coef: f64) {
        inner::cell_step(c, sc, step, area_coef)
    }
    // SAFETY: an `Avx` exists only where the CPU has AVX
    unsafe { run(c, sc, step, area_coef) }
}

/// [`super::portable::scatter_band`] with AVX blocks.
pub(super) fn scatter_band(_: Avx, band: Band, list: &[u32], cells: &[Cell], p: usize, l: usize) {
    #[target_feature(enable = "avx")]
    fn run(band: Band, list: &[u32], cells: &[Cell], p: usize, l: usize) {
        inner::scatter_band(band, list, cells, p, l)
    }
    // SAFETY: an `Avx` exists only where the CPU has AVX
    unsafe { run(band, list, cells, p, l) }
}

/// The portable `pressure_row` with AVX (four doubles a register).
pub(super) fn pressure_row(
    _: Avx,
    k: &RowCoefs,
    stencil: [&[f32]; 5],
    fields: [&[f32]; 4],
    o_osm: &mut [f32],
    o_extra: &mut [f32],
) {
    #[target_feature(enable = "avx")]
    fn run(k: &RowCoefs, stencil: [&[f32]; 5], fields: [&[f32]; 4], o_osm: &mut [f32], o_extra: &mut [f32]) {
        inner::pressure_row(k, stencil, fields, o_osm, o_extra)
    }
    // SAFETY: an `Avx` exists only where the CPU has AVX
    unsafe { run(k, stencil, fields, o_osm, o_extra) }
}

#[cfg(test)]
mod tests {
    use super::super::lanes::F8;
    use super::*;

    #[test]
    fn an_avx_block_gives_the_bits_of_the_sse2_block() {
        #[target_feature(enable = "avx")]
        fn check() {
            let v: Vec<f32> = (0..LANES).map(|i| 0.1 + 0.37 * i as f32 - 1e-3 * (i * i) as f32).collect();
            let e8 = |x: F8, y: F8| {
                -(x * (F8::splat(1.0) - x) * (F8::splat(1.0) - F8::splat(2.0) * x)) + y * F8::splat(0.5) - x * y
            };
            let ey = |x: Y8, y: Y8| {
                -(x * (Y8::splat(1.0) - x) * (Y8::splat(1.0) - Y8::splat(2.0) * x)) + y * Y8::splat(0.5) - x * y
            };
            let w: Vec<f32> = v.iter().map(|x| x * 3.0 - 0.4).collect();
            let (mut a, mut b) = (vec![0f32; LANES], vec![0f32; LANES]);
            e8(F8::load(&v, 0), F8::load(&w, 0)).store(&mut a, 0);
            ey(Y8::load(&v, 0), Y8::load(&w, 0)).store(&mut b, 0);
            assert_eq!(
                a.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                b.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
            );
            // min / max with NaNs on either side, and the lanes' sums
            let mut p = v.clone();
            let mut q = w.clone();
            (p[1], q[2], p[3], q[3]) = (f32::NAN, f32::NAN, f32::NAN, f32::NAN);
            (p[4], q[4], p[5], q[5], p[6], q[6]) = (0.0, -0.0, -0.0, 0.0, -0.0, -0.0);
            for (f8, y8) in [
                (F8::load(&p, 0).min(F8::load(&q, 0)), Y8::load(&p, 0).min(Y8::load(&q, 0))),
                (F8::load(&p, 0).max(F8::load(&q, 0)), Y8::load(&p, 0).max(Y8::load(&q, 0))),
            ] {
                let mut out = vec![0f32; LANES];
                y8.store(&mut out, 0);
                for i in 0..LANES {
                    assert_eq!(f8.0[i].to_bits(), out[i].to_bits(), "lane {i}");
                }
            }
            assert_eq!(Y8::load(&v, 0).min_lane(), F8::load(&v, 0).min_lane());
            assert_eq!(Y8::load(&v, 0).max_lane(), F8::load(&v, 0).max_lane());
            let (mut la, mut lb) = ([1f32; LANES], [1f32; LANES]);
            F8::load(&v, 0).add_lanes(&mut la, 8);
            Y8::load(&v, 0).add_lanes(&mut lb, 8);
            assert_eq!(la, lb);
        }
        if Avx::detect().is_some() {
            // SAFETY: the CPU has AVX
            unsafe { check() }
        }
    }
}
