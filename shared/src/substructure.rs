//! Inverse dynamics by substructures (the fast path).
//!
//! Limb i, q = [theta, phi, d], Lagrange's equations (2.26):
//!   M q'' + C q' + g = f^np = [-d e_theta.F_i, -d s(theta) e_phi.F_i, tau_i - u_i.F_i]
//! where F_i is the force of limb i on the platform (the limb feels -F_i).
//! 1. The theta and phi equations give the two components of F_i across the limb.
//! 2. The platform's Newton-Euler equations, with F_i = F_t,i + f_i u_i,
//!    are six linear equations in the axial f_i:
//!    m_P a_P = sum F_i - m_P g e_z and
//!    A_P (I_P alpha^(P) + omega^(P) x I_P omega^(P)) = sum r_i x F_i.
//! 3. Each limb's d equation gives tau_i = (M q'' + C q' + g)_d + f_i.

use nalgebra::Vector3;

use crate::lu6;

use crate::kinematics::inverse_kinematics;
use crate::platform::Platform;
use crate::status::{SolveError, MAX_CONDITION};
use crate::trajectory::Sample;
use crate::workspace::{LimbWorkspace, Solution, Workspace};

/// The limb's M^(i) diagonal, C^(i) q', g^(i) and their sum with M q''
/// ((2.16), (2.19), (2.21)), and from the theta and phi rows the transverse
/// part of F_i.
pub fn limb_dynamics(model: &Platform, limb: &mut LimbWorkspace) {
    let c = &model.limb_terms;
    let (st, ct) = (limb.sin_theta, limb.cos_theta);
    let (td, pd, dd) = (limb.q_dot.x, limb.q_dot.y, limb.q_dot.z);
    let de = limb.d - c.e2;
    let m2de = c.m2 * de;
    let m2de2 = m2de * de;
    let kx = c.kx0 + m2de2;
    let ky = c.ky0 + m2de2;
    let kxz = kx - c.iz;
    let s2 = st * st;
    let stct = st * ct;
    limb.mass = Vector3::new(ky, kx * s2 + c.iz * ct * ct, c.m2);
    limb.coriolis = Vector3::new(
        2.0 * m2de * dd * td - kxz * stct * pd * pd,
        (2.0 * m2de * dd * s2 + 2.0 * kxz * stct * td) * pd,
        -m2de * (td * td + s2 * pd * pd),
    );
    // -(m1 e1 + m2 (d - e2)) g s(theta), 0, m2 g c(theta) (2.21).
    limb.gravity = Vector3::new(-(c.m1e1g + m2de * model.gravity()) * st, 0.0, c.m2g * ct);
    limb.generalized = limb.mass.component_mul(&limb.q_ddot) + limb.coriolis + limb.gravity;
    let f_theta = -limb.generalized.x * limb.inv_d;
    let f_phi = -limb.generalized.y * limb.inv_d_sin_theta;
    limb.f_transverse = limb.e_theta * f_theta + limb.e_phi * f_phi;
}

/// Solves the inverse dynamics of sample `s` by substructures, writing every
/// intermediate and the [`crate::workspace::Solution`] into `ws`.
/// Allocation-free.
pub fn solve(model: &Platform, ws: &mut Workspace, s: &Sample) -> Result<(), SolveError> {
    inverse_kinematics(model, ws, s)?;
    let m = model.mass();
    let inv_radius = 1.0 / ws.radius;
    let a = Vector3::new(s.xdd[0], s.xdd[1], s.xdd[2]);
    let mut force = m * (a + Vector3::new(0.0, 0.0, model.gravity()));
    let inertia = model.inertia();
    let (w, al) = (ws.motion.omega, ws.motion.alpha);
    let mut moment = ws.motion.rotation * (inertia * al + w.cross(&(inertia * w)));
    for (i, limb) in ws.limbs.iter_mut().enumerate() {
        limb_dynamics(model, limb);
        force -= limb.f_transverse;
        moment -= limb.r.cross(&limb.f_transverse);
        let arm = limb.r.cross(&limb.u) * inv_radius;
        for k in 0..3 {
            ws.system[k][i] = limb.u[k];
            ws.system[3 + k][i] = arm[k];
        }
    }
    for k in 0..3 {
        ws.rhs[k] = force[k];
        ws.rhs[3 + k] = moment[k] * inv_radius;
    }

    let system_norm = lu6::norm1(&ws.system);
    if !ws.lu.factor_from(&ws.system) {
        return Err(SolveError::SingularPose { condition: f64::INFINITY });
    }
    let lu = &ws.lu;
    let condition = system_norm * lu.inverse_norm1();
    // NaN (from an overflow) must fail too.
    if condition.is_nan() || condition > MAX_CONDITION {
        return Err(SolveError::SingularPose { condition });
    }
    let axial = lu.solve(&ws.rhs);

    let mut sol = Solution { condition, ..Solution::default() };
    for (i, limb) in ws.limbs.iter_mut().enumerate() {
        limb.f_axial = axial[i];
        let f = limb.f_transverse + limb.u * axial[i];
        sol.lambda[3 * i..3 * i + 3].copy_from_slice(f.as_slice());
        sol.tau[i] = limb.generalized.z + axial[i];
        sol.d[i] = limb.d;
        sol.d_dot[i] = limb.q_dot.z;
    }
    if sol.tau.iter().chain(sol.lambda.iter()).all(|v| v.is_finite()) {
        ws.solution = sol;
        Ok(())
    } else {
        Err(SolveError::NonFiniteResult)
    }
}
