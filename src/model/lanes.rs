//! Element-wise arithmetic written once for one node (`f32`) and for a block of [`LANES`] nodes
//! ([`F8`]), so that the kernels' vector blocks and their scalar tails evaluate the very same
//! expression tree: each lane of a block rounds exactly as the scalar code does, and the bits of
//! a run do not depend on how its rows split into blocks (the pinned-bits test checks it).
//!
//! `F8` is a plain `[f32; 8]` whose operators work lane by lane; inlined into a kernel each
//! becomes two 4-wide SSE2 instructions (still two, measured, in a build for AVX2: LLVM keeps the
//! array's halves apart). `Y8` (in `model::avx`) is the same block in one AVX register, for the
//! kernels' AVX build (`model::Kernels`). A row's tail after its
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

/// Call `f(at)` with blocks over `0 .. len`: 8-node blocks (the type `W8` in scope at the call:
/// [`F8`] or the AVX build's `Y8`) while a whole one fits, then at most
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
