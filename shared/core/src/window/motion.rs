//! The window solver's platform motion and limbs, by sample lane: each step
//! the single solve's (`crate::kinematics`, `crate::substructure`) with the
//! same operations in the same order, eight samples at once.

use nalgebra::Vector3;

use super::pack::{Mask, F};
use super::{ChunkLanes, LANES};
use crate::kinematics::{check_finite, check_limb, limb_motion, PlatformFrame};
use crate::platform::{Platform, LIMBS};
use crate::rotation::{rpy_entries, RpyTrig};
use crate::status::{SolveError, MIN_LIMB_LENGTH, SIN_MIN_LIMB_TILT, SIN_MIN_PITCH_MARGIN};
use crate::substructure::limb_equations;
use crate::trajectory::Sample;

/// The platform's motion of every lane, by lane.
#[derive(Debug, Clone, Copy)]
pub(super) struct PlatformLanes {
    /// x_P, x_P', x_P'' (m, m/s, m/s^2).
    pub(super) p: [F; 3],
    pub(super) v: [F; 3],
    pub(super) a: [F; 3],
    /// A_P, row-major.
    pub(super) rot: [F; 9],
    /// omega and alpha in the world frame (rad/s, rad/s^2).
    pub(super) omega: [F; 3],
    pub(super) alpha: [F; 3],
    /// The platform's moment (N m).
    pub(super) moment: [F; 3],
}

/// The platform's motion by lane (`kinematics::platform_motion`, the
/// world-frame rates of `kinematics::limb_kinematics` and the moment of
/// `substructure::solve`, with nalgebra's order of operations: a 3x3 times
/// a 3-vector sums its three products left to right), and into `c.status`
/// the input and pitch checks. Scalar per sample: the sines and cosines
/// (`RpyTrig::new`) and the detail of a non-finite input
/// ([`check_finite`]). Empty lanes copy the first sample.
#[inline(always)]
pub(super) fn platform_lanes(model: &Platform, c: &mut ChunkLanes, samples: &[Sample]) {
    let n = samples.len();
    let (mut t, mut x, mut xd, mut xdd) = (F::ZERO, [F::ZERO; 6], [F::ZERO; 6], [F::ZERO; 6]);
    for j in 0..LANES {
        let s = &samples[if j < n { j } else { 0 }];
        t.0[j] = s.t;
        for k in 0..6 {
            (x[k].0[j], xd[k].0[j], xdd[k].0[j]) = (s.x[k], s.xd[k], s.xdd[k]);
        }
    }
    let mut finite = t.is_finite();
    for k in 0..6 {
        finite = finite & x[k].is_finite() & xd[k].is_finite() & xdd[k].is_finite();
    }
    let mut trig = [F::ZERO; 6];
    for j in 0..LANES {
        let tr = RpyTrig::new(&Vector3::new(x[3].0[j], x[4].0[j], x[5].0[j]));
        (trig[0].0[j], trig[1].0[j], trig[2].0[j]) = (tr.sx, tr.cx, tr.sy);
        (trig[3].0[j], trig[4].0[j], trig[5].0[j]) = (tr.cy, tr.sz, tr.cz);
    }
    let [sx, cx, sy, cy, sz, cz] = trig;
    // |pitch - (+-90 deg)| < margin  <=>  |cos(pitch)| < sin(margin).
    let pitch_singular = cy.abs().lt(SIN_MIN_PITCH_MARGIN);
    for j in 0..n {
        c.status[j] = if !finite.lane(j) {
            check_finite(&samples[j]).err()
        } else if pitch_singular.lane(j) {
            Some(SolveError::PitchSingular { pitch: x[4].0[j] })
        } else {
            None
        };
    }

    // `RpyTrig::matrix`, `rate_matrix`, `rate_matrix_dot`, row-major.
    let rot = rpy_entries([sx, cx, sy, cy, sz, cz]);
    let (one, zero) = (F::splat(1.0), F::ZERO);
    let rate = [one, zero, -sy, zero, cx, sx * cy, zero, -sx, cx * cy];
    let dphi = [xd[3], xd[4], xd[5]];
    let ddphi = [xdd[3], xdd[4], xdd[5]];
    let (dx, dy) = (dphi[0], dphi[1]);
    let rate_dot = [
        zero,
        zero,
        -cy * dy,
        zero,
        -sx * dx,
        cx * cy * dx - sx * sy * dy,
        zero,
        -cx * dx,
        -sx * cy * dx - cx * sy * dy,
    ];
    // `motion_from_trig`: omega^(P), alpha^(P) (rad/s, rad/s^2).
    let omega = mat_vec(&rate, &dphi);
    let alpha = add3(mat_vec(&rate, &ddphi), mat_vec(&rate_dot, &dphi));
    // `substructure::solve`: A_P (I_P alpha + omega x I_P omega) (N m).
    let i = model.inertia();
    let inertia = [i[(0, 0)], i[(0, 1)], i[(0, 2)], i[(1, 0)], i[(1, 1)], i[(1, 2)], i[(2, 0)], i[(2, 1)], i[(2, 2)]];
    let i_omega = const_mat_vec(&inertia, &omega);
    let i_alpha = const_mat_vec(&inertia, &alpha);
    let [wx, wy, wz] = omega;
    let [iwx, iwy, iwz] = i_omega;
    let gyro = [wy * iwz - wz * iwy, wz * iwx - wx * iwz, wx * iwy - wy * iwx];
    let pl = &mut c.platform;
    pl.moment = mat_vec(&rot, &add3(i_alpha, gyro));
    // `limb_kinematics`: omega and alpha in the world frame.
    pl.omega = mat_vec(&rot, &omega);
    pl.alpha = mat_vec(&rot, &alpha);
    pl.p = [x[0], x[1], x[2]];
    pl.v = [xd[0], xd[1], xd[2]];
    pl.a = [xdd[0], xdd[1], xdd[2]];
    pl.rot = rot;
}

/// M v, M row-major by lane: each row's three products summed left to
/// right (nalgebra's `gemv` for a 3x3).
#[inline(always)]
pub(super) fn mat_vec(m: &[F; 9], v: &[F; 3]) -> [F; 3] {
    let row = |r: usize| m[3 * r] * v[0] + m[3 * r + 1] * v[1] + m[3 * r + 2] * v[2];
    [row(0), row(1), row(2)]
}

/// [`mat_vec`] for a constant matrix.
#[inline(always)]
pub(super) fn const_mat_vec(m: &[f64; 9], v: &[F; 3]) -> [F; 3] {
    let row = |r: usize| m[3 * r] * v[0] + m[3 * r + 1] * v[1] + m[3 * r + 2] * v[2];
    [row(0), row(1), row(2)]
}

/// a + b, component by component.
#[inline(always)]
pub(super) fn add3(a: [F; 3], b: [F; 3]) -> [F; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// What limb i leaves for the platform system, by lane.
#[derive(Debug, Clone, Copy)]
pub(super) struct LimbLanes {
    /// The limb's axis u_i.
    pub(super) u: [F; 3],
    /// The |sum| of column i of the platform system.
    pub(super) column_sum: F,
    /// The transverse part of F_i (N).
    pub(super) ft: [F; 3],
    /// r_i x F_t,i (N m).
    pub(super) torque: [F; 3],
    /// (M q'' + C q' + g)_d (N).
    pub(super) gen_z: F,
    /// d_i (m), d_i' (m/s), sin(theta_i), cos(theta_i).
    pub(super) d: F,
    pub(super) d_dot: F,
    pub(super) sin_theta: F,
    pub(super) cos_theta: F,
}

/// By lane, limb `i`: kinematics (`kinematics::limb_kinematics`), dynamics
/// (`substructure::limb_dynamics`), column i of the system and the
/// right-hand side's terms (`substructure::solve`), the same operations in
/// the same order.
#[inline(always)]
pub(super) fn limb_lanes(model: &Platform, ch: &mut ChunkLanes, i: usize) {
    let pl = &ch.platform;
    let c = &model.limb_terms;
    let g = model.gravity();
    let inv_radius = 1.0 / model.radius();
    let frame = PlatformFrame { p: pl.p, v: pl.v, a: pl.a, omega: pl.omega, alpha: pl.alpha, rot: pl.rot };
    let k = limb_motion(frame, model, i);
    let ([rx, ry, rz], [ux, uy, uz], [etx, ety, etz]) = (k.r, k.u, k.e_theta);
    let (d, st, ct, inv_d, inv_dst) = (k.d, k.st, k.ct, k.inv_d, k.inv_dst);
    // e_phi = [-sp, cp, 0].
    let (epx, epy) = (-k.sp, k.cp);
    let d_dot = k.q_dot.2;

    // The limb's generalized forces and the transverse part of F_i.
    let gen = limb_equations(c, g, st, ct, d, k.q_dot, k.q_ddot).gen;
    let f_theta = -gen.0 * inv_d;
    let f_phi = -gen.1 * inv_dst;
    let ftx = etx * f_theta + epx * f_phi;
    let fty = ety * f_theta + epy * f_phi;
    let ftz = etz * f_theta;

    // Column i of the system, its |sum|, and the moment of the transverse force.
    let arm0 = (ry * uz - rz * uy) * inv_radius;
    let arm1 = (rz * ux - rx * uz) * inv_radius;
    let arm2 = (rx * uy - ry * ux) * inv_radius;
    (ch.x[0][i], ch.x[1][i], ch.x[2][i], ch.x[3][i], ch.x[4][i], ch.x[5][i]) = (ux, uy, uz, arm0, arm1, arm2);
    ch.limbs[i] = LimbLanes {
        u: [ux, uy, uz],
        column_sum: ux.abs() + uy.abs() + uz.abs() + arm0.abs() + arm1.abs() + arm2.abs(),
        ft: [ftx, fty, ftz],
        torque: [ry * ftz - rz * fty, rz * ftx - rx * ftz, rx * fty - ry * ftx],
        gen_z: gen.2,
        d,
        d_dot,
        sin_theta: st,
        cos_theta: ct,
    };
}

/// The limb checks (`kinematics::check_limbs`) of the first `n` lanes that
/// have no status yet: a mask of the lanes where some limb fails, then the
/// scalar check for that lane's first failure.
#[inline(always)]
pub(super) fn check_limb_lanes(model: &Platform, c: &mut ChunkLanes, n: usize) {
    let (limbs, status) = (&c.limbs, &mut c.status);
    let stroke = model.stroke();
    let mut bad = Mask::NONE;
    for l in limbs {
        bad = bad | l.d.le(MIN_LIMB_LENGTH) | l.sin_theta.lt(SIN_MIN_LIMB_TILT);
        if let Some(s) = stroke {
            bad = bad | l.d.lt(s.min) | l.d.gt(s.max);
        }
    }
    if bad.any() {
        for j in 0..n {
            if status[j].is_none() && bad.lane(j) {
                status[j] = (0..LIMBS).find_map(|i| {
                    let l = &limbs[i];
                    check_limb(model, i, l.d.0[j], l.sin_theta.0[j], l.cos_theta.0[j]).err()
                });
            }
        }
    }
}
