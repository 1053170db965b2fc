//! Per-limb numbers stored by lane: one array per quantity, limb i at index
//! i. The solver's per-limb arithmetic is written as loops over the six
//! lanes with no branches, so that the compiler runs them on SIMD registers
//! (two or four limbs per instruction) instead of one limb at a time.

use nalgebra::Vector3;

use crate::platform::LIMBS;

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
}
