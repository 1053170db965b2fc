//! Inverse kinematics (Step 1 of the paper): from the platform's x, x', x''
//! to each limb's q = [theta, phi, d] and its first and second derivatives.
//!
//! Limb i: u_i = A_i e_z = [c(phi) s(theta), s(phi) s(theta), c(theta)],
//! B_i = a_i + d_i u_i = r_P + A_P b_i. With e_theta = du/dtheta and
//! e_phi = [-s(phi), c(phi), 0] (so du/dphi = s(theta) e_phi):
//!   B' = d' u + d (theta' e_theta + s(theta) phi' e_phi), and
//!   u.B''       = d'' - d (theta'^2 + s^2(theta) phi'^2)
//!   e_theta.B'' = 2 d' theta' + d (theta'' - s(theta) c(theta) phi'^2)
//!   e_phi.B''   = 2 d' s(theta) phi' + d (2 c(theta) theta' phi' + s(theta) phi'')

use std::ops::{Div, Mul};

use nalgebra::Vector3;

use crate::lanes::{self, Real};
use crate::platform::{Platform, LIMBS};
use crate::rotation::RpyTrig;
use crate::status::{InputField, SolveError, MIN_LIMB_LENGTH, SIN_MIN_LIMB_TILT, SIN_MIN_PITCH_MARGIN};
use crate::trajectory::Sample;
use crate::workspace::{Limbs, PlatformMotion, Workspace};

/// Rejects a sample with any NaN or infinite number, naming the first in
/// CSV column order (t, x, x', x''), as `docs/wire.md` defines `detail_index`.
#[inline(always)]
pub fn check_finite(s: &Sample) -> Result<(), SolveError> {
    // v - v is 0 for a finite v and NaN for a NaN or an infinity: one sum
    // of them (branch-free, it vectorizes; in any order, a NaN anywhere
    // makes it NaN: here by pairs of lanes) clears the usual sample, and
    // only a bad one looks for its first bad number.
    #[allow(clippy::eq_op)]
    let zero: [f64; 6] = std::array::from_fn(|k| (s.x[k] - s.x[k]) + (s.xd[k] - s.xd[k]) + (s.xdd[k] - s.xdd[k]));
    let pairs = [zero[0] + zero[2] + zero[4], zero[1] + zero[3] + zero[5]];
    #[allow(clippy::eq_op)]
    if pairs[0] + pairs[1] + (s.t - s.t) == 0.0 {
        return Ok(());
    }
    first_non_finite(s)
}

/// The first NaN or infinite number of `s`, in CSV column order.
#[cold]
#[inline(never)]
fn first_non_finite(s: &Sample) -> Result<(), SolveError> {
    if !s.t.is_finite() {
        return Err(SolveError::NonFiniteInput { field: InputField::T });
    }
    let groups = [&s.x, &s.xd, &s.xdd];
    for (g, values) in groups.into_iter().enumerate() {
        for (k, v) in values.iter().enumerate() {
            if !v.is_finite() {
                let k = k as u8;
                let field = [InputField::X(k), InputField::Xd(k), InputField::Xdd(k)][g];
                return Err(SolveError::NonFiniteInput { field });
            }
        }
    }
    Ok(())
}

/// The platform's rotation, angular velocity and acceleration from the RPY
/// angles and their rates, written into `m`.
#[inline(always)]
pub fn platform_motion(s: &Sample, m: &mut PlatformMotion) -> Result<(), SolveError> {
    let phi = Vector3::new(s.x[3], s.x[4], s.x[5]);
    let trig = RpyTrig::new(&phi);
    // |pitch - (+-90 deg)| < margin  <=>  |cos(pitch)| < sin(margin).
    if trig.cy.abs() < SIN_MIN_PITCH_MARGIN {
        return Err(SolveError::PitchSingular { pitch: phi.y });
    }
    motion_from_trig(&trig, s, m);
    Ok(())
}

/// [`platform_motion`] with the angles' sines and cosines already known
/// (and the pitch already checked): forward kinematics has them from its
/// last iterate.
#[inline(always)]
pub fn motion_from_trig(trig: &RpyTrig, s: &Sample, m: &mut PlatformMotion) {
    let dphi = Vector3::new(s.xd[3], s.xd[4], s.xd[5]);
    let ddphi = Vector3::new(s.xdd[3], s.xdd[4], s.xdd[5]);
    let rate = trig.rate_matrix();
    let rate_dot = trig.rate_matrix_dot(&dphi);
    m.rotation = trig.matrix();
    m.rate_matrix = rate;
    m.rate_matrix_dot = rate_dot;
    m.omega = rate * dphi;
    m.alpha = rate * ddphi + rate_dot * dphi;
}

/// The platform's motion as the limbs see it (world frame): x_P, x_P',
/// x_P'' (m, m/s, m/s^2), omega, alpha (rad/s, rad/s^2) and A_P (row-major).
#[derive(Clone, Copy)]
pub(crate) struct PlatformFrame<T> {
    pub(crate) p: [T; 3],
    pub(crate) v: [T; 3],
    pub(crate) a: [T; 3],
    pub(crate) omega: [T; 3],
    pub(crate) alpha: [T; 3],
    pub(crate) rot: [T; 9],
}

/// One limb's kinematics ([`limb_motion`]); the fields of [`Limbs`] of the
/// same names, and e_phi = [-sp, cp, 0].
pub(crate) struct LimbMotion<T> {
    pub(crate) r: [T; 3],
    pub(crate) b_dot: [T; 3],
    pub(crate) b_ddot: [T; 3],
    pub(crate) u: [T; 3],
    pub(crate) e_theta: [T; 3],
    /// cos(phi), sin(phi) of the limb's azimuth.
    pub(crate) cp: T,
    pub(crate) sp: T,
    pub(crate) st: T,
    pub(crate) ct: T,
    pub(crate) d: T,
    pub(crate) inv_d: T,
    pub(crate) inv_dst: T,
    /// (theta', phi', d') and (theta'', phi'', d'').
    pub(crate) q_dot: (T, T, T),
    pub(crate) q_ddot: (T, T, T),
}

/// The kinematics of limb `i` of `model` under the platform's motion `f`, for any number type
/// [`Real`]: `f64` in [`limb_kinematics`], the window solver's by-lane
/// number in `crate::window`, which so does the same operations in the same
/// order. No branch: a limb of zero length or standing vertical gives
/// non-finite numbers, which the limb checks refuse.
#[inline(always)]
pub(crate) fn limb_motion<T>(f: PlatformFrame<T>, model: &Platform, i: usize) -> LimbMotion<T>
where
    T: Real,
    f64: Mul<T, Output = T> + Div<T, Output = T>,
{
    let [px, py, pz] = f.p;
    let [vx, vy, vz] = f.v;
    let [ax, ay, az] = f.a;
    let [wx, wy, wz] = f.omega;
    let [lx, ly, lz] = f.alpha;
    let [m00, m01, m02, m10, m11, m12, m20, m21, m22] = f.rot;
    let (jp, base) = (&model.joint_lanes, &model.base_lanes);
    let (bx, by, bz) = (jp.x[i], jp.y[i], jp.z[i]);
    // r = A_P b_i; B = p + r; B' = v + w x r; B'' = a + alpha x r + w x (w x r).
    let rx = m00 * bx + m01 * by + m02 * bz;
    let ry = m10 * bx + m11 * by + m12 * bz;
    let rz = m20 * bx + m21 * by + m22 * bz;
    let (wrx, wry, wrz) = (wy * rz - wz * ry, wz * rx - wx * rz, wx * ry - wy * rx);
    let bdx = vx + wrx;
    let bdy = vy + wry;
    let bdz = vz + wrz;
    let bddx = ax + (ly * rz - lz * ry) + (wy * wrz - wz * wry);
    let bddy = ay + (lz * rx - lx * rz) + (wz * wrx - wx * wrz);
    let bddz = az + (lx * ry - ly * rx) + (wx * wry - wy * wrx);
    // The limb vector A_i -> B_i, its length and direction.
    let ex = px + rx - base.x[i];
    let ey = py + ry - base.y[i];
    let ez = pz + rz - base.z[i];
    // d = |e| and h = |e_xy| = d sin(theta) side by side (one square
    // root and one division deep, not two of each in a row).
    let h2 = ex * ex + ey * ey;
    let d = (h2 + ez * ez).sqrt();
    let h = h2.sqrt();
    let inv_d = 1.0 / d;
    let inv_dst = 1.0 / h;
    let (ux, uy, uz) = (ex * inv_d, ey * inv_d, ez * inv_d);
    let st = h * inv_d;
    let ct = uz;
    let (cp, sp) = (ex * inv_dst, ey * inv_dst);
    let (etx, ety, etz) = (cp * ct, sp * ct, -st);

    // e_phi = [-sp, cp, 0].
    let d_dot = ux * bdx + uy * bdy + uz * bdz;
    let theta_dot = (etx * bdx + ety * bdy + etz * bdz) * inv_d;
    let phi_dot = (cp * bdy - sp * bdx) * inv_dst;

    let u_bdd = ux * bddx + uy * bddy + uz * bddz;
    let et_bdd = etx * bddx + ety * bddy + etz * bddz;
    let ep_bdd = cp * bddy - sp * bddx;
    let d_ddot = u_bdd + d * (theta_dot * theta_dot + st * st * phi_dot * phi_dot);
    let theta_ddot = (et_bdd - 2.0 * d_dot * theta_dot) * inv_d + st * ct * phi_dot * phi_dot;
    let phi_ddot = (ep_bdd - 2.0 * d_dot * st * phi_dot - 2.0 * d * ct * theta_dot * phi_dot) * inv_dst;
    LimbMotion {
        r: [rx, ry, rz],
        b_dot: [bdx, bdy, bdz],
        b_ddot: [bddx, bddy, bddz],
        u: [ux, uy, uz],
        e_theta: [etx, ety, etz],
        cp,
        sp,
        st,
        ct,
        d,
        inv_d,
        inv_dst,
        q_dot: (theta_dot, phi_dot, d_dot),
        q_ddot: (theta_ddot, phi_ddot, d_ddot),
    }
}

/// Every limb's kinematics from the platform's motion, all six lanes at once
/// and without a branch (so that it vectorizes): a limb of zero length or
/// standing vertical gives non-finite numbers here, which [`check_limbs`]
/// then refuses.
#[inline(always)]
pub fn limb_kinematics(model: &Platform, motion: &PlatformMotion, s: &Sample, out: &mut Limbs) {
    let rot = &motion.rotation;
    let omega = rot * motion.omega; // world frame
    let alpha = rot * motion.alpha;
    let (px, py, pz) = (s.x[0], s.x[1], s.x[2]);
    let (vx, vy, vz) = (s.xd[0], s.xd[1], s.xd[2]);
    let (ax, ay, az) = (s.xdd[0], s.xdd[1], s.xdd[2]);
    let (wx, wy, wz) = (omega.x, omega.y, omega.z);
    let (lx, ly, lz) = (alpha.x, alpha.y, alpha.z);
    let m = |r: usize, c: usize| rot[(r, c)];
    let (m00, m01, m02, m10, m11, m12, m20, m21, m22) =
        (m(0, 0), m(0, 1), m(0, 2), m(1, 0), m(1, 1), m(1, 2), m(2, 0), m(2, 1), m(2, 2));
    let frame = PlatformFrame {
        p: [px, py, pz],
        v: [vx, vy, vz],
        a: [ax, ay, az],
        omega: [wx, wy, wz],
        alpha: [lx, ly, lz],
        rot: [m00, m01, m02, m10, m11, m12, m20, m21, m22],
    };
    lanes::each_lane!(|i| {
        let k = limb_motion(frame, model, i);
        let ([rx, ry, rz], [bdx, bdy, bdz], [bddx, bddy, bddz]) = (k.r, k.b_dot, k.b_ddot);
        let ([ux, uy, uz], [etx, ety, etz], (cp, sp)) = (k.u, k.e_theta, (k.cp, k.sp));
        let (st, ct, d, inv_d, inv_dst) = (k.st, k.ct, k.d, k.inv_d, k.inv_dst);
        let ((theta_dot, phi_dot, d_dot), (theta_ddot, phi_ddot, d_ddot)) = (k.q_dot, k.q_ddot);
        (out.r.x[i], out.r.y[i], out.r.z[i]) = (rx, ry, rz);
        (out.b_dot.x[i], out.b_dot.y[i], out.b_dot.z[i]) = (bdx, bdy, bdz);
        (out.b_ddot.x[i], out.b_ddot.y[i], out.b_ddot.z[i]) = (bddx, bddy, bddz);
        (out.u.x[i], out.u.y[i], out.u.z[i]) = (ux, uy, uz);
        (out.e_theta.x[i], out.e_theta.y[i], out.e_theta.z[i]) = (etx, ety, etz);
        (out.e_phi.x[i], out.e_phi.y[i], out.e_phi.z[i]) = (-sp, cp, 0.0);
        out.sin_theta[i] = st;
        out.cos_theta[i] = ct;
        out.d[i] = d;
        out.inv_d[i] = inv_d;
        out.inv_d_sin_theta[i] = inv_dst;
        (out.q_dot.x[i], out.q_dot.y[i], out.q_dot.z[i]) = (theta_dot, phi_dot, d_dot);
        (out.q_ddot.x[i], out.q_ddot.y[i], out.q_ddot.z[i]) = (theta_ddot, phi_ddot, d_ddot);
    });
}

/// Checks every limb in order (length, stroke, tilt) and reports the first
/// failure.
#[inline(always)]
pub fn check_limbs(model: &Platform, limbs: &Limbs) -> Result<(), SolveError> {
    // Every limb at once, branch-free (the comparisons of `check_limb`: a
    // NaN passes them all there too), and only a failing pose looks for its
    // first failure.
    let (lo, hi) = model.stroke().map_or((f64::NEG_INFINITY, f64::INFINITY), |s| (s.min, s.max));
    let mut bad = 0u64;
    for i in 0..LIMBS {
        let d = limbs.d[i];
        let fails = (d <= MIN_LIMB_LENGTH) | (d < lo) | (d > hi) | (limbs.sin_theta[i] < SIN_MIN_LIMB_TILT);
        bad |= u64::from(fails);
    }
    if bad != 0 {
        first_failing_limb(model, limbs)
    } else {
        Ok(())
    }
}

/// The first limb's failure of [`check_limbs`], in limb order.
#[cold]
#[inline(never)]
fn first_failing_limb(model: &Platform, limbs: &Limbs) -> Result<(), SolveError> {
    for i in 0..LIMBS {
        check_limb(model, i, limbs.d[i], limbs.sin_theta[i], limbs.cos_theta[i])?;
    }
    Ok(())
}

/// Checks limb `i` (0-based) of length `d` (m) and tilt sin(theta) `st`,
/// cos(theta) `ct`: its length and stroke ([`check_length`]), then its tilt
/// (more than [`crate::status::MIN_LIMB_TILT`] from the vertical). The one
/// per-limb check of [`check_limbs`] and of the window solver
/// (`crate::window`), so that both report the same first failure.
#[inline]
pub fn check_limb(model: &Platform, i: usize, d: f64, st: f64, ct: f64) -> Result<(), SolveError> {
    check_length(model, i, d)?;
    if st < SIN_MIN_LIMB_TILT {
        return Err(SolveError::LimbVertical { limb: (i + 1) as u8, tilt: st.atan2(ct.abs()) });
    }
    Ok(())
}

/// Checks the length `d` (m) of limb `i` (0-based): more than
/// [`MIN_LIMB_LENGTH`] and within the platform's stroke. The one length check
/// of the inverse and the forward kinematics.
#[inline]
pub fn check_length(model: &Platform, i: usize, d: f64) -> Result<(), SolveError> {
    let limb = (i + 1) as u8;
    if d <= MIN_LIMB_LENGTH {
        return Err(SolveError::LimbTooShort { limb, length: d });
    }
    if let Some(st) = model.stroke() {
        if d < st.min || d > st.max {
            return Err(SolveError::OutOfStroke { limb, length: d, min: st.min, max: st.max });
        }
    }
    Ok(())
}

/// Step 1: fills `ws.motion` and the kinematic part of every limb of
/// `ws.limbs` for sample `s`. Checks the input (finite, pitch, every limb's
/// length, stroke and tilt) and reports the first failure.
#[inline(always)]
pub fn inverse_kinematics(model: &Platform, ws: &mut Workspace, s: &Sample) -> Result<(), SolveError> {
    check_finite(s)?;
    platform_motion(s, &mut ws.motion)?;
    limb_kinematics(model, &ws.motion, s, &mut ws.limbs);
    check_limbs(model, &ws.limbs)
}
