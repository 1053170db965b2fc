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

use nalgebra::Vector3;

use crate::platform::{Platform, LIMBS};
use crate::rotation::RpyTrig;
use crate::status::{InputField, SolveError, MIN_LIMB_LENGTH, SIN_MIN_LIMB_TILT, SIN_MIN_PITCH_MARGIN};
use crate::trajectory::Sample;
use crate::workspace::{LimbWorkspace, PlatformMotion, Workspace};

/// Rejects a sample with any NaN or infinite number, naming the first.
pub fn check_finite(s: &Sample) -> Result<(), SolveError> {
    if !s.t.is_finite() {
        return Err(SolveError::NonFiniteInput { field: InputField::T });
    }
    for k in 0..6 {
        if !s.x[k].is_finite() {
            return Err(SolveError::NonFiniteInput { field: InputField::X(k as u8) });
        }
        if !s.xd[k].is_finite() {
            return Err(SolveError::NonFiniteInput { field: InputField::Xd(k as u8) });
        }
        if !s.xdd[k].is_finite() {
            return Err(SolveError::NonFiniteInput { field: InputField::Xdd(k as u8) });
        }
    }
    Ok(())
}

/// The platform's rotation, angular velocity and acceleration from the RPY
/// angles and their rates, written into `m`.
pub fn platform_motion(s: &Sample, m: &mut PlatformMotion) -> Result<(), SolveError> {
    let phi = Vector3::new(s.x[3], s.x[4], s.x[5]);
    let dphi = Vector3::new(s.xd[3], s.xd[4], s.xd[5]);
    let ddphi = Vector3::new(s.xdd[3], s.xdd[4], s.xdd[5]);
    let trig = RpyTrig::new(&phi);
    // |pitch - (+-90 deg)| < margin  <=>  |cos(pitch)| < sin(margin).
    if trig.cy.abs() < SIN_MIN_PITCH_MARGIN {
        return Err(SolveError::PitchSingular { pitch: phi.y });
    }
    let rate = trig.rate_matrix();
    let rate_dot = trig.rate_matrix_dot(&dphi);
    m.rotation = trig.matrix();
    m.rate_matrix = rate;
    m.rate_matrix_dot = rate_dot;
    m.omega = rate * dphi;
    m.alpha = rate * ddphi + rate_dot * dphi;
    Ok(())
}

/// Limb `i`'s kinematics from the motion of its platform joint B_i:
/// position `b`, velocity `bd`, acceleration `bdd` (world frame).
fn limb_kinematics(
    model: &Platform,
    i: usize,
    b: &Vector3<f64>,
    bd: &Vector3<f64>,
    bdd: &Vector3<f64>,
    limb: &mut LimbWorkspace,
) -> Result<(), SolveError> {
    let n = (i + 1) as u8;
    let l = b - model.base_joint(i);
    let d = l.norm();
    if d <= MIN_LIMB_LENGTH {
        return Err(SolveError::LimbTooShort { limb: n, length: d });
    }
    if let Some(st) = model.stroke() {
        if d < st.min || d > st.max {
            return Err(SolveError::OutOfStroke { limb: n, length: d, min: st.min, max: st.max });
        }
    }
    let inv_d = 1.0 / d;
    let u = l * inv_d;
    // |u| = 1, so no overflow guard (hypot) is needed.
    let st = (u.x * u.x + u.y * u.y).sqrt();
    let ct = u.z;
    if st < SIN_MIN_LIMB_TILT {
        return Err(SolveError::LimbVertical { limb: n, tilt: st.atan2(ct.abs()) });
    }
    let inv_st = 1.0 / st;
    let (cp, sp) = (u.x * inv_st, u.y * inv_st);
    let e_theta = Vector3::new(cp * ct, sp * ct, -st);
    let e_phi = Vector3::new(-sp, cp, 0.0);
    let inv_dst = inv_d * inv_st;

    // e_phi has no z component.
    let e_phi_dot = |v: &Vector3<f64>| cp * v.y - sp * v.x;
    let d_dot = u.dot(bd);
    let theta_dot = e_theta.dot(bd) * inv_d;
    let phi_dot = e_phi_dot(bd) * inv_dst;

    let d_ddot = u.dot(bdd) + d * (theta_dot * theta_dot + st * st * phi_dot * phi_dot);
    let theta_ddot = (e_theta.dot(bdd) - 2.0 * d_dot * theta_dot) * inv_d + st * ct * phi_dot * phi_dot;
    let phi_ddot = (e_phi_dot(bdd) - 2.0 * d_dot * st * phi_dot - 2.0 * d * ct * theta_dot * phi_dot) * inv_dst;

    limb.b_dot = *bd;
    limb.b_ddot = *bdd;
    limb.u = u;
    limb.e_theta = e_theta;
    limb.e_phi = e_phi;
    limb.sin_theta = st;
    limb.cos_theta = ct;
    limb.d = d;
    limb.inv_d = inv_d;
    limb.inv_d_sin_theta = inv_dst;
    limb.q_dot = Vector3::new(theta_dot, phi_dot, d_dot);
    limb.q_ddot = Vector3::new(theta_ddot, phi_ddot, d_ddot);
    Ok(())
}

/// Step 1: fills `ws.motion` and the kinematic part of every `ws.limbs[i]`
/// for sample `s`. Checks the input (finite, pitch, every limb's length,
/// stroke and tilt) and reports the first failure.
pub fn inverse_kinematics(model: &Platform, ws: &mut Workspace, s: &Sample) -> Result<(), SolveError> {
    check_finite(s)?;
    platform_motion(s, &mut ws.motion)?;
    let motion = &ws.motion;
    let p = Vector3::new(s.x[0], s.x[1], s.x[2]);
    let v = Vector3::new(s.xd[0], s.xd[1], s.xd[2]);
    let a = Vector3::new(s.xdd[0], s.xdd[1], s.xdd[2]);
    let omega = motion.rotation * motion.omega; // world frame
    let alpha = motion.rotation * motion.alpha;
    for i in 0..LIMBS {
        let r = motion.rotation * model.platform_joint(i);
        let w_r = omega.cross(&r);
        let b = p + r;
        let bd = v + w_r;
        let bdd = a + alpha.cross(&r) + omega.cross(&w_r);
        let limb = &mut ws.limbs[i];
        limb.r = r;
        limb_kinematics(model, i, &b, &bd, &bdd, limb)?;
    }
    Ok(())
}
