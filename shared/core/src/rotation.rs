//! Roll-pitch-yaw orientation of the moving platform: A_P = Rz(phi_z) Ry(phi_y) Rx(phi_x),
//! its angular-velocity map (ERRATA.md's corrected (2.29)) and the time derivative
//! of that map (the corrected (2.30)). Angles in rad, rates in rad/s.

use std::ops::{Add, Mul, Neg};

use nalgebra::{Matrix3, Vector3};

/// The largest angle step (rad) [`RpyTrig::step_short`] takes: delta^4/24
/// and delta^4/120, the first terms it leaves out (relative), are 4e-18
/// here, below half a unit in the last place.
pub const SHORT_ANGLE_STEP: f64 = 1e-4;

/// The largest angle step (rad) [`RpyTrig::step`] takes: the first terms of
/// the series it leaves out, delta^8/9! and delta^10/10! relative, are
/// below 1e-21 here, far below half a unit in the last place.
pub const SMALL_ANGLE_STEP: f64 = 1e-2;

/// A_P = Rz(phi_z) Ry(phi_y) Rx(phi_x), row-major, from `[sin(phi_x),
/// cos(phi_x), sin(phi_y), cos(phi_y), sin(phi_z), cos(phi_z)]`, for any
/// number type with the four operations: `f64` ([`RpyTrig::matrix`]) and the
/// window solver's by-lane number (`crate::window`), which so do the same
/// operations in the same order.
#[inline(always)]
pub(crate) fn rpy_entries<T>([sx, cx, sy, cy, sz, cz]: [T; 6]) -> [T; 9]
where
    T: Copy + Add<Output = T> + Mul<Output = T> + Neg<Output = T>,
{
    [
        cz * cy,
        -sz * cx + cz * sy * sx,
        sz * sx + cz * sy * cx,
        sz * cy,
        cz * cx + sz * sy * sx,
        -cz * sx + sz * sy * cx,
        -sy,
        cy * sx,
        cy * cx,
    ]
}

/// The sines and cosines of the three RPY angles, computed once per sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RpyTrig {
    /// sin, cos of phi_x.
    pub sx: f64,
    /// cos of phi_x.
    pub cx: f64,
    /// sin of phi_y.
    pub sy: f64,
    /// cos of phi_y.
    pub cy: f64,
    /// sin of phi_z.
    pub sz: f64,
    /// cos of phi_z.
    pub cz: f64,
}

impl RpyTrig {
    /// The sines and cosines of `phi`.
    #[inline(always)]
    pub fn new(phi: &Vector3<f64>) -> Self {
        let (sx, cx) = phi.x.sin_cos();
        let (sy, cy) = phi.y.sin_cos();
        let (sz, cz) = phi.z.sin_cos();
        Self { sx, cx, sy, cy, sz, cz }
    }

    /// The sines and cosines of `phi` by [`crate::sincos::sin_cos3`] (all
    /// three at once, within one unit in the last place of [`RpyTrig::new`]'s):
    /// forward kinematics, which evaluates several iterates per call.
    #[inline(always)]
    pub fn new_lanes(phi: &Vector3<f64>) -> Self {
        let ([sx, sy, sz], [cx, cy, cz]) = crate::sincos::sin_cos3([phi.x, phi.y, phi.z]);
        Self { sx, cx, sy, cy, sz, cz }
    }

    /// [`RpyTrig::step`] for |delta_k| <= [`SHORT_ANGLE_STEP`], with
    /// sin(delta) = delta - delta^3/6 and cos(delta) - 1 = -delta^2/2:
    /// forward kinematics' chord iterates, which move the angles by 1e-6 rad
    /// or less.
    #[inline(always)]
    pub fn step_short(&self, delta: [f64; 3]) -> Self {
        self.add_angles(delta, |d| {
            let d2 = d * d;
            (d - d * d2 * (1.0 / 6.0), -0.5 * d2)
        })
    }

    /// The sines and cosines of `phi` + `delta` from those of `phi`
    /// (`self`), for angle steps |delta_k| <= [`SMALL_ANGLE_STEP`]: by the
    /// addition theorems with the series of sin(delta) to delta^7 and of
    /// cos(delta) - 1 to delta^8 (Horner). Within a few units in the last
    /// place of [`RpyTrig::new_lanes`] at phi + delta when `self` is within
    /// one of phi's; forward kinematics takes its iterates' trig so from one
    /// full evaluation (about 35 instructions against 125 for `sin_cos3`).
    #[inline(always)]
    pub fn step(&self, delta: [f64; 3]) -> Self {
        self.add_angles(delta, |d| {
            let d2 = d * d;
            let sd = d + d * d2 * (-1.0 / 6.0 + d2 * (1.0 / 120.0 + d2 * (-1.0 / 5040.0)));
            (sd, d2 * (-0.5 + d2 * (1.0 / 24.0 + d2 * (-1.0 / 720.0 + d2 * (1.0 / 40320.0)))))
        })
    }

    /// The addition theorems, with `series(delta)` giving sin(delta) and
    /// cos(delta) minus one: each sum formed as sin(a) + (sin(a) (cos(delta) -
    /// 1) + cos(a) sin(delta)), so that the small correction is added once.
    #[inline(always)]
    fn add_angles(&self, delta: [f64; 3], series: impl Fn(f64) -> (f64, f64)) -> Self {
        let s = [self.sx, self.sy, self.sz];
        let c = [self.cx, self.cy, self.cz];
        let mut ns = [0.0; 3];
        let mut nc = [0.0; 3];
        for k in 0..3 {
            let (sd, cm1) = series(delta[k]);
            ns[k] = s[k] + (s[k] * cm1 + c[k] * sd);
            nc[k] = c[k] + (c[k] * cm1 - s[k] * sd);
        }
        Self { sx: ns[0], cx: nc[0], sy: ns[1], cy: nc[1], sz: ns[2], cz: nc[2] }
    }

    /// A_P = Rz(phi_z) Ry(phi_y) Rx(phi_x).
    #[inline(always)]
    pub fn matrix(&self) -> Matrix3<f64> {
        let RpyTrig { sx, cx, sy, cy, sz, cz } = *self;
        let [m00, m01, m02, m10, m11, m12, m20, m21, m22] = rpy_entries([sx, cx, sy, cy, sz, cz]);
        Matrix3::new(m00, m01, m02, m10, m11, m12, m20, m21, m22)
    }

    /// Q(phi): omega^(P) = Q phi'.
    #[inline(always)]
    pub fn rate_matrix(&self) -> Matrix3<f64> {
        let RpyTrig { sx, cx, sy, cy, .. } = *self;
        Matrix3::new(1.0, 0.0, -sy, 0.0, cx, sx * cy, 0.0, -sx, cx * cy)
    }

    /// dQ/dt at rates `dphi`.
    #[inline(always)]
    pub fn rate_matrix_dot(&self, dphi: &Vector3<f64>) -> Matrix3<f64> {
        let RpyTrig { sx, cx, sy, cy, .. } = *self;
        let (dx, dy) = (dphi.x, dphi.y);
        Matrix3::new(
            0.0,
            0.0,
            -cy * dy,
            0.0,
            -sx * dx,
            cx * cy * dx - sx * sy * dy,
            0.0,
            -cx * dx,
            -sx * cy * dx - cx * sy * dy,
        )
    }
}

/// A_P = Rz(phi_z) Ry(phi_y) Rx(phi_x): platform frame to world frame.
#[inline]
pub fn rpy_matrix(phi: &Vector3<f64>) -> Matrix3<f64> {
    RpyTrig::new(phi).matrix()
}

/// Q(phi) with omega^(P) = Q(phi) phi': the platform-frame angular velocity
/// from the RPY angle rates. det Q = cos(phi_y): singular at pitch +-90 deg.
#[inline]
pub fn rate_matrix(phi: &Vector3<f64>) -> Matrix3<f64> {
    RpyTrig::new(phi).rate_matrix()
}

/// dQ/dt for the angles `phi` moving at rates `dphi`; alpha^(P) = Q phi'' + Q' phi'.
#[inline]
pub fn rate_matrix_dot(phi: &Vector3<f64>, dphi: &Vector3<f64>) -> Matrix3<f64> {
    RpyTrig::new(phi).rate_matrix_dot(dphi)
}

/// The partial derivatives dA_P/dphi_x, dA_P/dphi_y, dA_P/dphi_z, from the
/// factors Rz Ry Rx directly (not through Q): the dense formulation's J_s uses
/// them, so it does not share the substructure route's angular-velocity map.
pub fn rpy_matrix_partials(phi: &Vector3<f64>) -> [Matrix3<f64>; 3] {
    let (sx, cx) = phi.x.sin_cos();
    let (sy, cy) = phi.y.sin_cos();
    let (sz, cz) = phi.z.sin_cos();
    let rx = Matrix3::new(1.0, 0.0, 0.0, 0.0, cx, -sx, 0.0, sx, cx);
    let ry = Matrix3::new(cy, 0.0, sy, 0.0, 1.0, 0.0, -sy, 0.0, cy);
    let rz = Matrix3::new(cz, -sz, 0.0, sz, cz, 0.0, 0.0, 0.0, 1.0);
    let drx = Matrix3::new(0.0, 0.0, 0.0, 0.0, -sx, -cx, 0.0, cx, -sx);
    let dry = Matrix3::new(-sy, 0.0, cy, 0.0, 0.0, 0.0, -cy, 0.0, -sy);
    let drz = Matrix3::new(-sz, -cz, 0.0, cz, -sz, 0.0, 0.0, 0.0, 0.0);
    [rz * ry * drx, rz * dry * rx, drz * ry * rx]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn skew_part(m: &Matrix3<f64>) -> Vector3<f64> {
        Vector3::new(m[(2, 1)] - m[(1, 2)], m[(0, 2)] - m[(2, 0)], m[(1, 0)] - m[(0, 1)]) * 0.5
    }

    /// |a - b| in units in the last place of b.
    fn ulps(a: f64, b: f64) -> f64 {
        (a - b).abs() / (f64::EPSILON * b.abs().max(f64::MIN_POSITIVE))
    }

    #[test]
    fn small_steps_match_the_full_sines_and_cosines() {
        // Angles over several turns and steps up to each variant's limit,
        // both signs, down to 1e-8 of it: within 3 units in the last place
        // of sin_cos3 at phi + delta (or of the result's size 1, for a value
        // near zero), as forward kinematics' iterates need.
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        type Step = fn(&RpyTrig, [f64; 3]) -> RpyTrig;
        let variants: [(Step, f64); 2] = [(RpyTrig::step_short, SHORT_ANGLE_STEP), (RpyTrig::step, SMALL_ANGLE_STEP)];
        for (step_fn, limit) in variants {
            let mut worst = 0.0f64;
            for _ in 0..20_000 {
                let phi: [f64; 3] = std::array::from_fn(|_| (next() - 0.5) * 20.0);
                let delta: [f64; 3] = std::array::from_fn(|_| (next() - 0.5) * 2.0 * limit * 10f64.powf(-8.0 * next()));
                let base = RpyTrig::new_lanes(&Vector3::new(phi[0], phi[1], phi[2]));
                let moved: [f64; 3] = std::array::from_fn(|k| phi[k] + delta[k]);
                // The step actually taken: the difference of the two angles.
                let step: [f64; 3] = std::array::from_fn(|k| moved[k] - phi[k]);
                let got = step_fn(&base, step);
                let want = RpyTrig::new_lanes(&Vector3::new(moved[0], moved[1], moved[2]));
                for (g, w) in [(got.sx, want.sx), (got.cx, want.cx), (got.sy, want.sy)].into_iter().chain([
                    (got.cy, want.cy),
                    (got.sz, want.sz),
                    (got.cz, want.cz),
                ]) {
                    worst = worst.max(ulps(g, w).min((g - w).abs() / f64::EPSILON));
                }
            }
            assert!(worst <= 3.0, "limit {limit}: worst {worst} ulp");
        }
    }

    #[test]
    fn rpy_matrix_is_the_product_of_the_factors() {
        let phi = Vector3::new(0.3, -0.7, 1.9);
        let r = nalgebra::Rotation3::from_euler_angles(phi.x, phi.y, phi.z);
        assert!((rpy_matrix(&phi) - r.matrix()).abs().max() < 1e-15);
    }

    #[test]
    fn rate_matrix_matches_a_transpose_a_dot() {
        // omega~^(P) = A^T dA/dt, with dA/dt = sum_k dA/dphi_k phi_k'.
        let phi = Vector3::new(0.4, -0.9, 2.2);
        let dphi = Vector3::new(-1.3, 0.8, 2.5);
        let parts = rpy_matrix_partials(&phi);
        let adot = parts[0] * dphi.x + parts[1] * dphi.y + parts[2] * dphi.z;
        let w = skew_part(&(rpy_matrix(&phi).transpose() * adot));
        assert!((w - rate_matrix(&phi) * dphi).abs().max() < 1e-14);
    }

    #[test]
    fn partials_and_rate_derivative_match_finite_differences() {
        let phi = Vector3::new(0.4, -0.9, 2.2);
        let dphi = Vector3::new(-1.3, 0.8, 2.5);
        let h = 1e-6;
        let parts = rpy_matrix_partials(&phi);
        for (k, part) in parts.iter().enumerate() {
            let mut e = Vector3::zeros();
            e[k] = h;
            let fd = (rpy_matrix(&(phi + e)) - rpy_matrix(&(phi - e))) / (2.0 * h);
            assert!((fd - part).abs().max() < 1e-9);
        }
        let fd = (rate_matrix(&(phi + dphi * h)) - rate_matrix(&(phi - dphi * h))) / (2.0 * h);
        assert!((fd - rate_matrix_dot(&phi, &dphi)).abs().max() < 1e-9);
    }
}
