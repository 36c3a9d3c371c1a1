//! Element-wise arithmetic written once for one node (`f32`) and for a block of [`LANES`] nodes
//! ([`F8`]), so that the kernels' vector blocks and their scalar tails evaluate the very same
//! expression tree: each lane of a block rounds exactly as the scalar code does, and the bits of
//! a run do not depend on how its rows split into blocks (the pinned-bits test checks it).
//!
//! `F8` is a plain `[f32; 8]` whose operators work lane by lane; inlined into a kernel each
//! becomes two 4-wide SSE2 instructions (still two, measured, in a build for AVX2: LLVM keeps the
//! array's halves apart). [`Y8`] is the same block in one AVX register, for the kernels' AVX
//! build (`model::Kernels`). A row's tail after its
//! whole blocks takes one `F4` (one SSE2 instruction) where four nodes remain. The compiler does not
//! get there by itself: a patch row is 29 nodes at margin 14, and its loop vectoriser interleaves
//! four vectors an iteration (16 nodes at SSE2, 32 at AVX), so a row never reaches the vector loop.

use std::ops::{Add, Mul, Neg, Sub};

/// Nodes per block (two SSE2 registers of f32, one AVX one).
pub const LANES: usize = 8;

/// The arithmetic a kernel's node expression needs.
pub trait Lanes: Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Neg<Output = Self> {
    /// The same value in every lane.
    fn splat(x: f32) -> Self;
    /// The nodes `at ..` of a row (one node, or a block).
    fn load(s: &[f32], at: usize) -> Self;
    /// Write the nodes `at ..` of a row.
    fn store(self, s: &mut [f32], at: usize);
    /// Lane by lane the smaller / larger value, `o` where they tie or either is NaN (SSE's
    /// `minps` / `maxps` rule, fully specified, so every block type gives the same bits; `f32::min`
    /// leaves the sign of a tie of +0 and -0 open, and LLVM lowers it differently by instruction
    /// set). Order-free on the extremes of a set without NaN; a NaN phi also makes the area NaN,
    /// which the stability check reports.
    fn min(self, o: Self) -> Self;
    fn max(self, o: Self) -> Self;
    /// The smallest / largest lane.
    fn min_lane(self) -> f32;
    fn max_lane(self) -> f32;
    /// Add the nodes `at ..` of a row to the running sums of its 8 fixed lanes (node q goes to
    /// lane q % 8), as summing the row's chunks of 8 in order would.
    fn add_lanes(self, acc: &mut [f32; LANES], at: usize);
}

impl Lanes for f32 {
    #[inline(always)]
    fn splat(x: f32) -> Self {
        x
    }
    #[inline(always)]
    fn load(s: &[f32], at: usize) -> Self {
        s[at]
    }
    #[inline(always)]
    fn store(self, s: &mut [f32], at: usize) {
        s[at] = self;
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        if self < o {
            self
        } else {
            o
        }
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        if self > o {
            self
        } else {
            o
        }
    }
    #[inline(always)]
    fn min_lane(self) -> f32 {
        self
    }
    #[inline(always)]
    fn max_lane(self) -> f32 {
        self
    }
    #[inline(always)]
    fn add_lanes(self, acc: &mut [f32; LANES], at: usize) {
        acc[at % LANES] += self;
    }
}

/// A block of `N` nodes: [`F8`], and [`F4`] for the tail of a row.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Block<const N: usize>(pub [f32; N]);

/// A block of [`LANES`] nodes.
pub type F8 = Block<LANES>;
/// Half a block (one SSE2 register): the tail of a row after its whole blocks.
pub type F4 = Block<4>;

macro_rules! lanewise {
    ($tr:ident, $f:ident, $op:tt) => {
        impl<const N: usize> $tr for Block<N> {
            type Output = Block<N>;
            #[inline(always)]
            fn $f(self, o: Block<N>) -> Block<N> {
                let mut r = self.0;
                for i in 0..N {
                    r[i] = self.0[i] $op o.0[i];
                }
                Block(r)
            }
        }
    };
}
lanewise!(Add, add, +);
lanewise!(Sub, sub, -);
lanewise!(Mul, mul, *);

impl<const N: usize> Neg for Block<N> {
    type Output = Block<N>;
    #[inline(always)]
    fn neg(self) -> Block<N> {
        Block(self.0.map(|x| -x))
    }
}

impl<const N: usize> Lanes for Block<N> {
    #[inline(always)]
    fn splat(x: f32) -> Self {
        Block([x; N])
    }
    #[inline(always)]
    fn load(s: &[f32], at: usize) -> Self {
        Block(s[at..at + N].try_into().expect("a block lies inside its row"))
    }
    #[inline(always)]
    fn store(self, s: &mut [f32], at: usize) {
        s[at..at + N].copy_from_slice(&self.0);
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        let mut r = self.0;
        for i in 0..N {
            r[i] = Lanes::min(self.0[i], o.0[i]);
        }
        Block(r)
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        let mut r = self.0;
        for i in 0..N {
            r[i] = Lanes::max(self.0[i], o.0[i]);
        }
        Block(r)
    }
    #[inline(always)]
    fn min_lane(self) -> f32 {
        self.0.into_iter().fold(f32::INFINITY, Lanes::min)
    }
    #[inline(always)]
    fn max_lane(self) -> f32 {
        self.0.into_iter().fold(f32::NEG_INFINITY, Lanes::max)
    }
    #[inline(always)]
    fn add_lanes(self, acc: &mut [f32; LANES], at: usize) {
        // a block starts on a multiple of its width within the row (see `blocks!`)
        let o = at % LANES;
        for i in 0..N {
            acc[o + i] += self.0[i];
        }
    }
}

/// A block of [`LANES`] nodes in one AVX register: the same lane-by-lane arithmetic as [`F8`]
/// (IEEE single precision, no fused multiply-add), so the same bits, in half the instructions.
/// Only code compiled with AVX (the `#[target_feature(enable = "avx")]` entry points of
/// `model::avx`, into which every function that uses it is inlined) may use it, and only on a
/// CPU that has AVX (`model::Kernels::available`): a crate-private invariant, which is why the
/// type is not public (its safe methods run AVX instructions).
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
pub(crate) struct Y8(std::arch::x86_64::__m256);

#[cfg(target_arch = "x86_64")]
mod y8 {
    // SAFETY (every block below): the intrinsics need AVX, which the type's only users have
    // (see `Y8`); loads and stores check their bounds first.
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

/// Call `f(at)` with blocks over `0 .. len`: 8-node blocks (the type `W8` in scope at the call:
/// [`F8`] or [`Y8`]) while a whole one fits, then at most
/// one `F4` block, then `f32` nodes (at most three). `f` is generic over the lane type, so a
/// row's nodes see one expression either way. (A row of 29 nodes, margin 14, is 3 + 1/2 blocks
/// and one node.)
macro_rules! blocks {
    ($len:expr, |$at:ident: $t:ident| $body:block) => {{
        let len = $len;
        let full = len - len % $crate::model::lanes::LANES;
        let mut q = 0;
        while q < full {
            {
                // the 8-node block of the kernels' build (`portable` or `avx` in model)
                type $t = W8;
                let $at = q;
                $body
            }
            q += $crate::model::lanes::LANES;
        }
        if q + 4 <= len {
            {
                type $t = $crate::model::lanes::F4;
                let $at = q;
                $body
            }
            q += 4;
        }
        while q < len {
            {
                type $t = f32;
                let $at = q;
                $body
            }
            q += 1;
        }
    }};
}
pub(crate) use blocks;

#[cfg(test)]
mod tests {
    use super::F8 as W8;
    use super::*;

    #[test]
    fn a_block_rounds_as_its_lanes_do() {
        // every lane of a block must give the scalar expression's bits, whatever the values
        let v: Vec<f32> = (0..LANES).map(|i| 0.1 + 0.37 * i as f32 - 1e-3 * (i * i) as f32).collect();
        let e = |x: f32, y: f32| -(x * (1.0 - x) * (1.0 - 2.0 * x)) + y * 0.5 - x * y;
        let (x, y) = (F8::load(&v, 0), F8::load(&v, 0) * F8::splat(3.0));
        let b = -(x * (F8::splat(1.0) - x) * (F8::splat(1.0) - F8::splat(2.0) * x)) + y * F8::splat(0.5) - x * y;
        for i in 0..LANES {
            assert_eq!(b.0[i].to_bits(), e(v[i], v[i] * 3.0).to_bits(), "lane {i}");
        }
        // and the tail's half block
        let (x, y) = (F4::load(&v, 4), F4::load(&v, 4) * F4::splat(3.0));
        let b = -(x * (F4::splat(1.0) - x) * (F4::splat(1.0) - F4::splat(2.0) * x)) + y * F4::splat(0.5) - x * y;
        for i in 0..4 {
            assert_eq!(b.0[i].to_bits(), e(v[4 + i], v[4 + i] * 3.0).to_bits(), "tail lane {i}");
        }
    }

    #[cfg(target_arch = "x86_64")]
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
        if std::arch::is_x86_feature_detected!("avx") {
            // SAFETY: the CPU has AVX
            unsafe { check() }
        }
    }

    #[test]
    fn blocks_visit_every_node_once_in_order() {
        for len in [0, 3, 4, 7, 8, 12, 13, 16, 29, 37] {
            let mut seen = Vec::new();
            blocks!(len, |at: T| {
                let n = std::mem::size_of::<T>() / 4;
                seen.extend(at..at + n);
            });
            assert_eq!(seen, (0..len).collect::<Vec<_>>(), "len {len}");
        }
    }
}
