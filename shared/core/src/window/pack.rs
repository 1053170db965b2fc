//! The by-lane number [`F`] (one `f64` per sample lane of a chunk) and its
//! [`Mask`], with the operators the solver uses: each one lane by lane,
//! exactly the scalar operation in every lane. A mask lane is all ones or
//! all zeros (as SIMD compares give them), so that a select is three
//! bitwise operations.

use super::LANES;
use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

/// One `f64` per lane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct F(pub(super) [f64; LANES]);

/// One all-ones (true) or all-zeros (false) `u64` per lane.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct Mask([u64; LANES]);

#[inline(always)]
fn map(a: F, f: impl Fn(f64) -> f64) -> F {
    let mut r = a.0;
    for v in r.iter_mut() {
        *v = f(*v);
    }
    F(r)
}

#[inline(always)]
fn zip(a: F, b: F, f: impl Fn(f64, f64) -> f64) -> F {
    let mut r = a.0;
    for j in 0..LANES {
        r[j] = f(r[j], b.0[j]);
    }
    F(r)
}

#[inline(always)]
fn test(a: F, b: F, f: impl Fn(f64, f64) -> bool) -> Mask {
    let mut r = [0; LANES];
    for j in 0..LANES {
        r[j] = if f(a.0[j], b.0[j]) { u64::MAX } else { 0 };
    }
    Mask(r)
}

impl F {
    /// Every lane zero.
    pub(super) const ZERO: F = F([0.0; LANES]);

    /// `v` in every lane.
    #[inline(always)]
    pub(super) fn splat(v: f64) -> F {
        F([v; LANES])
    }

    #[inline(always)]
    pub(super) fn abs(self) -> F {
        map(self, f64::abs)
    }

    #[inline(always)]
    pub(super) fn sqrt(self) -> F {
        map(self, f64::sqrt)
    }

    /// `f64::max` lane by lane (NaN loses).
    #[inline(always)]
    pub(super) fn max(self, o: F) -> F {
        zip(self, o, f64::max)
    }

    #[inline(always)]
    pub(super) fn lt(self, v: f64) -> Mask {
        test(self, F::splat(v), |a, b| a < b)
    }

    #[inline(always)]
    pub(super) fn le(self, v: f64) -> Mask {
        test(self, F::splat(v), |a, b| a <= b)
    }

    #[inline(always)]
    pub(super) fn gt(self, v: f64) -> Mask {
        test(self, F::splat(v), |a, b| a > b)
    }

    #[inline(always)]
    pub(super) fn eq(self, v: f64) -> Mask {
        test(self, F::splat(v), |a, b| a == b)
    }

    /// self > o, lane by lane.
    #[inline(always)]
    pub(super) fn gt_lanes(self, o: F) -> Mask {
        test(self, o, |a, b| a > b)
    }

    /// `f64::is_finite`, as v - v == 0 (NaN for an infinity or a NaN):
    /// one subtraction and one compare per register, where the
    /// compiler turns |v| < infinity into integer tests lane by lane.
    #[inline(always)]
    #[allow(clippy::eq_op)]
    pub(super) fn is_finite(self) -> Mask {
        (self - self).eq(0.0)
    }

    /// `f64::is_nan`: v != v.
    #[inline(always)]
    pub(super) fn is_nan(self) -> Mask {
        test(self, self, |a, b| a != b)
    }
}

impl Mask {
    /// No lane.
    pub(super) const NONE: Mask = Mask([0; LANES]);
    /// Every lane.
    pub(super) const ALL: Mask = Mask([u64::MAX; LANES]);

    /// `a` where set, `b` elsewhere.
    #[inline(always)]
    pub(super) fn select(self, a: F, b: F) -> F {
        let mut r = b.0;
        for j in 0..LANES {
            r[j] = if self.0[j] != 0 { a.0[j] } else { b.0[j] };
        }
        F(r)
    }

    /// Whether lane `j` is set.
    #[inline(always)]
    pub(super) fn lane(self, j: usize) -> bool {
        self.0[j] != 0
    }

    /// Whether any lane is set.
    #[inline(always)]
    pub(super) fn any(self) -> bool {
        self.0.iter().fold(0, |a, &m| a | m) != 0
    }
}

macro_rules! binary {
    ($($tr:ident $f:ident $op:tt),*) => {$(
        impl $tr for F {
            type Output = F;
            #[inline(always)]
            fn $f(self, o: F) -> F {
                zip(self, o, |a, b| a $op b)
            }
        }
        impl $tr<f64> for F {
            type Output = F;
            #[inline(always)]
            fn $f(self, o: f64) -> F {
                map(self, |a| a $op o)
            }
        }
        impl $tr<F> for f64 {
            type Output = F;
            #[inline(always)]
            fn $f(self, o: F) -> F {
                map(o, |b| self $op b)
            }
        }
    )*};
}
binary!(Add add +, Sub sub -, Mul mul *, Div div /);

impl Neg for F {
    type Output = F;
    #[inline(always)]
    fn neg(self) -> F {
        map(self, |a| -a)
    }
}

impl BitAnd for Mask {
    type Output = Mask;
    #[inline(always)]
    fn bitand(self, o: Mask) -> Mask {
        Mask(std::array::from_fn(|j| self.0[j] & o.0[j]))
    }
}

impl BitOr for Mask {
    type Output = Mask;
    #[inline(always)]
    fn bitor(self, o: Mask) -> Mask {
        Mask(std::array::from_fn(|j| self.0[j] | o.0[j]))
    }
}

impl Not for Mask {
    type Output = Mask;
    #[inline(always)]
    fn not(self) -> Mask {
        Mask(self.0.map(|m| !m))
    }
}

impl crate::lanes::Real for F {
    #[inline(always)]
    fn sqrt(self) -> F {
        F::sqrt(self)
    }
}
