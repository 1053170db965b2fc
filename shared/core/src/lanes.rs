//! Per-limb numbers stored by lane: one array per quantity, limb i at index
//! i. The solver's per-limb arithmetic is written as loops over the six
//! lanes with no branches, so that the compiler runs them on SIMD registers
//! (two or four limbs per instruction) instead of one limb at a time.

use std::ops::{Add, Div, Mul, Neg, Sub};

use nalgebra::Vector3;

use crate::platform::LIMBS;

/// Which build of the lane loops runs: the window solver's
/// (`crate::window`) and the single solves' (`crate::substructure::solve`,
/// `crate::forward_kinematics`, `crate::forward_dynamics`). Every build does
/// the same operations in the same order and gives the same bits (none
/// enables FMA, and Rust never contracts a * b + c on its own); they differ
/// in how many lanes one instruction takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Simd {
    /// The portable build (SSE2 on x86_64: two lanes per instruction).
    Portable,
    /// x86_64 with AVX2, detected at run time: four lanes per instruction.
    Avx2,
    /// x86_64 with AVX-512F, detected at run time: eight lanes per instruction.
    Avx512,
}

/// cbindgen:ignore
impl Simd {
    /// Every build, the portable one first.
    pub const ALL: [Simd; 3] = [Simd::Portable, Simd::Avx2, Simd::Avx512];

    /// Whether this CPU runs this build (std caches the answer: a load and
    /// a bit test).
    #[inline]
    pub fn available(self) -> bool {
        match self {
            Simd::Portable => true,
            #[cfg(target_arch = "x86_64")]
            Simd::Avx2 => std::arch::is_x86_feature_detected!("avx2"),
            #[cfg(target_arch = "x86_64")]
            Simd::Avx512 => std::arch::is_x86_feature_detected!("avx512f"),
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    /// The build a new `WindowWorkspace` runs: AVX2 where this CPU has
    /// it, else the portable one. AVX-512 (eight lanes, one register per
    /// by-lane number) measured no faster than AVX2 here, and on some CPUs
    /// it lowers the clock of the core; `WindowWorkspace::set_simd` picks
    /// it.
    pub fn detect() -> Simd {
        if Simd::Avx2.available() {
            Simd::Avx2
        } else {
            Simd::Portable
        }
    }

    /// Whether the single solves run their AVX2 build for `self`: for
    /// [`Simd::Avx2`] and [`Simd::Avx512`] where this CPU has AVX2 (six
    /// limbs fill one 256-bit register and half of another; an eight-lane
    /// register would leave two lanes idle), else their portable build.
    #[inline]
    pub fn single_avx2(self) -> bool {
        self != Simd::Portable && Simd::Avx2.available()
    }

    /// Its name in reports: `portable`, `avx2`, `avx512`.
    pub fn name(self) -> &'static str {
        match self {
            Simd::Portable => "portable",
            Simd::Avx2 => "avx2",
            Simd::Avx512 => "avx512",
        }
    }
}

/// Declares `$with(simd, args..) -> R`, which runs `$body(args..)` in the
/// build `simd` gives the single solves ([`Simd::single_avx2`]), and the
/// AVX2 build `$avx2` of `$body` (the same source with wider registers; not
/// FMA: the operations stay the same). `$body` is `#[inline(always)]`, so
/// that each build gets its own copy. `$with` only chooses: both builds are
/// functions of their own (the portable one not inlined into it), so that
/// the choice costs a test and a jump, not the spills of a body that the
/// other build runs. `$body` takes the build as `const AVX2: bool`
/// (`$body::<false>` portable, `$body::<true>` in `$avx2`), for the pieces
/// written by hand for one build ([`crate::inverse6::Inverse6::compute_in`]).
macro_rules! single_builds {
    ($(#[$doc:meta])* $vis:vis fn $with:ident, $avx2:ident => $body:ident($($arg:ident: $ty:ty),* $(,)?) -> $ret:ty) => {
        $(#[$doc])*
        $vis fn $with(simd: $crate::lanes::Simd, $($arg: $ty),*) -> $ret {
            #[inline(never)]
            fn portable($($arg: $ty),*) -> $ret {
                $body::<false>($($arg),*)
            }
            #[cfg(target_arch = "x86_64")]
            if simd.single_avx2() {
                // SAFETY: `single_avx2` is true only where this CPU has AVX2.
                return unsafe { $avx2($($arg),*) };
            }
            let _ = simd;
            portable($($arg),*)
        }

        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2")]
        fn $avx2($($arg: $ty),*) -> $ret {
            $body::<true>($($arg),*)
        }
    };
}
pub(crate) use single_builds;

/// A number type the per-limb arithmetic is written for once: `f64` (the
/// single solves, by limb) and the window solver's by-lane number (eight
/// samples, `crate::window`), with the four operations between two of them
/// and with an `f64` constant, each one exactly the `f64` operation (lane by
/// lane), so that both do the same operations in the same order. Functions
/// generic over it also ask `f64: Add<T> + Mul<T> + Div<T>` for a constant
/// on the left.
pub(crate) trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
{
    /// The square root (IEEE, correctly rounded).
    fn sqrt(self) -> Self;
}

impl Real for f64 {
    #[inline(always)]
    fn sqrt(self) -> f64 {
        f64::sqrt(self)
    }
}

/// `each_lane!(|i| { .. })` runs the block for every limb i, in limb
/// order: the lane loops of the single solves (`crate::kinematics`,
/// `crate::substructure`) go through it. Written as two loops, lanes 0..4
/// and 4..6, so that neither leaves a remainder: one loop over six lanes in
/// an AVX2 build is vectorized four lanes wide with its second pass masked
/// (`vmaskmovpd`: the loop vectorizer folds the tail of a short loop into
/// masks), and a masked store is 18 micro-ops and 6 cycles of throughput on
/// Zen 3 against one of each for a plain store (`llvm-mca -mcpu=znver3`;
/// the inverse solve had 51 of them: its AVX2 build ran slower than the
/// portable one). Each half runs whole registers: one of four lanes, one
/// of two. A compiler fence between the halves keeps the compiler from
/// interleaving them: interleaved, they held twice the numbers at once and
/// spilled (the inverse solve 2,616 instructions per call against 2,500
/// with the fence, callgrind). A macro, not a function taking a closure:
/// the closure of a large body was not inlined, and a closure does not get
/// the AVX2 build's target feature. The same operations on every lane, in
/// every build: the bits do not change.
macro_rules! each_lane {
    (|$i:ident| $body:block) => {
        for $i in 0..4 $body
        $crate::lanes::fence();
        for $i in 4..$crate::platform::LIMBS $body
    };
}
pub(crate) use each_lane;

/// A compiler fence: no instruction, but the compiler moves no memory
/// access across it, so the work on either side is not interleaved by its
/// scheduler (between the halves of [`each_lane!`] and between the phases
/// of the inverse solve: interleaved, they kept more numbers live at once
/// and took more instructions). Not a lock: nothing waits.
#[inline(always)]
pub(crate) fn fence() {
    std::sync::atomic::compiler_fence(std::sync::atomic::Ordering::SeqCst);
}

/// One number per limb.
pub type Lanes = [f64; LIMBS];

/// One 3-vector per limb, stored by component: limb i is `(x[i], y[i], z[i])`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Vec3Lanes {
    /// x components.
    pub x: Lanes,
    /// y components.
    pub y: Lanes,
    /// z components.
    pub z: Lanes,
}

impl Vec3Lanes {
    /// The vectors `f(0)`, ..., `f(5)`.
    pub fn from_fn(f: impl Fn(usize) -> Vector3<f64>) -> Self {
        let mut me = Self::default();
        for i in 0..LIMBS {
            let v = f(i);
            (me.x[i], me.y[i], me.z[i]) = (v.x, v.y, v.z);
        }
        me
    }

    /// Limb `i`'s vector.
    #[inline]
    pub fn at(&self, i: usize) -> Vector3<f64> {
        Vector3::new(self.x[i], self.y[i], self.z[i])
    }

    /// The sum of the six vectors.
    #[inline]
    pub fn sum(&self) -> Vector3<f64> {
        Vector3::new(sum(&self.x), sum(&self.y), sum(&self.z))
    }
}

/// x[0] + ... + x[5], added in limb order.
#[inline]
pub fn sum(x: &Lanes) -> f64 {
    x.iter().sum()
}

/// The largest of six numbers that are each >= +0 or NaN (sums of absolute
/// values: a 1-norm's column sums), passing over NaN: bit for bit
/// `x.iter().fold(0.0, |m, &v| m.max(v))` on such numbers, with one
/// compare-and-select per number (one `maxsd`) where `f64::max` also orders
/// the NaN cases of both arguments (three instructions).
#[inline(always)]
pub fn max_magnitude(x: &Lanes) -> f64 {
    x.iter().fold(0.0, |m, &v| if v > m { v } else { m })
}

/// One lane's value of a by-lane array: `f64` of [`Lanes`], `Vector3` of
/// [`Vec3Lanes`]. Lets one field list declare both the by-lane workspace
/// and its one-limb view (see `crate::workspace`).
pub trait Lane {
    /// The value of one lane.
    type One;
    /// Lane `i` (0-based).
    fn lane(&self, i: usize) -> Self::One;
}

impl Lane for Lanes {
    type One = f64;
    #[inline]
    fn lane(&self, i: usize) -> f64 {
        self[i]
    }
}

impl Lane for Vec3Lanes {
    type One = Vector3<f64>;
    #[inline]
    fn lane(&self, i: usize) -> Vector3<f64> {
        self.at(i)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vectors_go_in_and_come_out_by_limb() {
        let v = Vec3Lanes::from_fn(|i| Vector3::new(i as f64, 10.0 * i as f64, -(i as f64)));
        assert_eq!(v.at(4), Vector3::new(4.0, 40.0, -4.0));
        assert_eq!(v.sum(), Vector3::new(15.0, 150.0, -15.0));
    }

    #[test]
    fn max_magnitude_is_the_max_fold_bit_for_bit() {
        // xorshift64*: magnitudes over many binades, with +0, NaN, infinity and subnormals.
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = move || {
            state ^= state >> 12;
            state ^= state << 25;
            state ^= state >> 27;
            state.wrapping_mul(0x2545_f491_4f6c_dd1d)
        };
        let special = [0.0, f64::NAN, f64::INFINITY, 5e-324, f64::MAX, 1.0];
        for _ in 0..20_000 {
            let x: Lanes = std::array::from_fn(|_| {
                let r = next();
                if r % 4 == 0 {
                    special[(r >> 8) as usize % special.len()]
                } else {
                    f64::from_bits(r >> 2).abs()
                }
            });
            let want = x.iter().fold(0.0, |m: f64, &v| m.max(v));
            assert_eq!(max_magnitude(&x).to_bits(), want.to_bits(), "{x:?}");
        }
    }
}
