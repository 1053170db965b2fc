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

use std::ops::{Add, Mul};

use crate::lanes::{self, Real, Simd};

use crate::kinematics::inverse_kinematics;
use crate::platform::{LimbTerms, Platform, LIMBS};
use crate::status::{SolveError, MAX_CONDITION};
use crate::trajectory::Sample;
use crate::workspace::{Limbs, Workspace};

/// One limb's terms of Lagrange's equations (2.26) at q, q', q''.
pub(crate) struct LimbEquations<T> {
    /// M^(i)'s diagonal (2.16): theta, phi, d.
    pub(crate) mass: (T, T, f64),
    /// C^(i) q' (2.19).
    pub(crate) coriolis: (T, T, T),
    /// g^(i) (2.21).
    pub(crate) gravity: (T, f64, T),
    /// M q'' + C q' + g.
    pub(crate) gen: (T, T, T),
}

/// [`LimbEquations`] of a limb of length `d` (m), tilt sin(theta) `st`,
/// cos(theta) `ct`, rates q' = (theta', phi', d') and q'', for any number
/// type [`Real`]: `f64` here,
/// the window solver's by-lane number in `crate::window`, which so does the
/// same operations in the same order.
#[inline(always)]
pub(crate) fn limb_equations<T>(
    c: &LimbTerms,
    g: f64,
    st: T,
    ct: T,
    d: T,
    (td, pd, dd): (T, T, T),
    q_ddot: (T, T, T),
) -> LimbEquations<T>
where
    T: Real,
    f64: Add<T, Output = T> + Mul<T, Output = T>,
{
    let de = d - c.e2;
    let m2de = c.m2 * de;
    let m2de2 = m2de * de;
    let kx = c.kx0 + m2de2;
    let ky = c.ky0 + m2de2;
    let kxz = kx - c.iz;
    let s2 = st * st;
    let stct = st * ct;
    let mass = (ky, kx * s2 + c.iz * ct * ct, c.m2);
    let coriolis = (
        2.0 * m2de * dd * td - kxz * stct * pd * pd,
        (2.0 * m2de * dd * s2 + 2.0 * kxz * stct * td) * pd,
        -m2de * (td * td + s2 * pd * pd),
    );
    // -(m1 e1 + m2 (d - e2)) g s(theta), 0, m2 g c(theta) (2.21).
    let gravity = (-(c.m1e1g + m2de * g) * st, 0.0, c.m2g * ct);
    let gen = (
        mass.0 * q_ddot.0 + coriolis.0 + gravity.0,
        mass.1 * q_ddot.1 + coriolis.1 + gravity.1,
        mass.2 * q_ddot.2 + coriolis.2 + gravity.2,
    );
    LimbEquations { mass, coriolis, gravity, gen }
}

/// Every limb's M^(i) diagonal, C^(i) q', g^(i) and their sum with M q''
/// ((2.16), (2.19), (2.21)), and from the theta and phi rows the transverse
/// part of F_i: all six lanes at once, without a branch.
#[inline(always)]
pub fn limb_dynamics(model: &Platform, limbs: &mut Limbs) {
    let c = &model.limb_terms;
    let g = model.gravity();
    let l = limbs;
    lanes::each_lane!(|i| {
        let (st, ct) = (l.sin_theta[i], l.cos_theta[i]);
        let q_dot = (l.q_dot.x[i], l.q_dot.y[i], l.q_dot.z[i]);
        let q_ddot = (l.q_ddot.x[i], l.q_ddot.y[i], l.q_ddot.z[i]);
        let LimbEquations { mass, coriolis, gravity, gen } = limb_equations(c, g, st, ct, l.d[i], q_dot, q_ddot);
        let f_theta = -gen.0 * l.inv_d[i];
        let f_phi = -gen.1 * l.inv_d_sin_theta[i];
        (l.mass.x[i], l.mass.y[i], l.mass.z[i]) = mass;
        (l.coriolis.x[i], l.coriolis.y[i], l.coriolis.z[i]) = coriolis;
        (l.gravity.x[i], l.gravity.y[i], l.gravity.z[i]) = gravity;
        (l.generalized.x[i], l.generalized.y[i], l.generalized.z[i]) = gen;
        // e_phi has no z component.
        l.f_transverse.x[i] = l.e_theta.x[i] * f_theta + l.e_phi.x[i] * f_phi;
        l.f_transverse.y[i] = l.e_theta.y[i] * f_theta + l.e_phi.y[i] * f_phi;
        l.f_transverse.z[i] = l.e_theta.z[i] * f_theta;
    });
}

/// Solves the inverse dynamics of sample `s` by substructures, writing every
/// intermediate and the [`crate::workspace::Solution`] into `ws`.
/// Allocation-free. Runs the AVX2 build where the CPU has it (checked at
/// every call: a load and a bit test), else the portable one; both give the
/// same bits ([`Simd`]).
#[inline]
pub fn solve(model: &Platform, ws: &mut Workspace, s: &Sample) -> Result<(), SolveError> {
    solve_with(Simd::Avx2, model, ws, s)
}

lanes::single_builds! {
    /// [`solve`] by the build `simd` runs for the single solves
    /// ([`Simd::single_avx2`]: AVX2 where asked for and the CPU has it, else
    /// portable): the benchmarks and the tests compare the builds.
    pub fn solve_with, solve_avx2 => solve_lanes(model: &Platform, ws: &mut Workspace, s: &Sample) -> Result<(), SolveError>
}

/// The body of [`solve`], inlined into each build; `AVX2` is the build
/// (`lanes::single_builds`). The platform system is inverted by the
/// compiler's elimination ([`solve_lanes_by`]).
#[inline(always)]
fn solve_lanes<const AVX2: bool>(model: &Platform, ws: &mut Workspace, s: &Sample) -> Result<(), SolveError> {
    solve_lanes_by::<AVX2, false>(model, ws, s)
}

/// [`solve_lanes`], with the platform system inverted by
/// [`crate::inverse6::Inverse6::compute_in`] where `REGISTERS` (the
/// register elimination in the AVX2 build; the same bits): the builds of
/// `crate::forward_dynamics` pass `AVX2`.
#[inline(always)]
pub(crate) fn solve_lanes_by<const AVX2: bool, const REGISTERS: bool>(
    model: &Platform,
    ws: &mut Workspace,
    s: &Sample,
) -> Result<(), SolveError> {
    inverse_kinematics(model, ws, s)?;
    // Compiler fences between the phases ([`lanes::fence`]): 2,500
    // instructions per call without them, 2,475 with (callgrind, case 1),
    // the time the same within the noise.
    lanes::fence();
    limb_dynamics(model, &mut ws.limbs);
    lanes::fence();
    let m = model.mass();
    // The platform radius is > 0: a validated model has no coincident joints.
    let inv_radius = 1.0 / model.radius();
    let inertia = model.inertia();
    let (w, al) = (ws.motion.omega, ws.motion.alpha);
    let moment = ws.motion.rotation * (inertia * al + w.cross(&(inertia * w)));
    let l = &ws.limbs;
    // Column i of the system: [u_i; (r_i x u_i) / radius]; the right-hand
    // side: what the transverse forces leave of m_P (a + g e_z) and of the
    // platform's moment equation.
    let (r, u, ft) = (&l.r, &l.u, &l.f_transverse);
    let mut torque = [[0.0; LIMBS]; 3];
    // The column sums of |system|, for its 1-norm.
    let mut column_sum = [0.0; LIMBS];
    // The moment rows written where they are kept (no local copy first).
    let [.., arm0, arm1, arm2] = &mut ws.system;
    lanes::each_lane!(|i| {
        arm0[i] = (r.y[i] * u.z[i] - r.z[i] * u.y[i]) * inv_radius;
        arm1[i] = (r.z[i] * u.x[i] - r.x[i] * u.z[i]) * inv_radius;
        arm2[i] = (r.x[i] * u.y[i] - r.y[i] * u.x[i]) * inv_radius;
        torque[0][i] = r.y[i] * ft.z[i] - r.z[i] * ft.y[i];
        torque[1][i] = r.z[i] * ft.x[i] - r.x[i] * ft.z[i];
        torque[2][i] = r.x[i] * ft.y[i] - r.y[i] * ft.x[i];
        column_sum[i] = u.x[i].abs() + u.y[i].abs() + u.z[i].abs() + arm0[i].abs() + arm1[i].abs() + arm2[i].abs();
    });
    (ws.system[0], ws.system[1], ws.system[2]) = (u.x, u.y, u.z);
    let g = model.gravity();
    ws.rhs = [
        m * s.xdd[0] - lanes::sum(&ft.x),
        m * s.xdd[1] - lanes::sum(&ft.y),
        m * (s.xdd[2] + g) - lanes::sum(&ft.z),
        (moment.x - lanes::sum(&torque[0])) * inv_radius,
        (moment.y - lanes::sum(&torque[1])) * inv_radius,
        (moment.z - lanes::sum(&torque[2])) * inv_radius,
    ];

    lanes::fence();
    // The compiler's elimination in both builds, not the register one of
    // fk's and fd's AVX2 builds (`Inverse6::compute_in`): here, on the rows
    // the lane loop above has just stored, that measured 1 - 2 % slower
    // (`scripts/instructions-report.sh --time`, 2026-12-24).
    let invertible =
        if REGISTERS { ws.inverse.compute_in::<AVX2>(&ws.system) } else { ws.inverse.compute_lanes(&ws.system) };
    if !invertible {
        return Err(SolveError::SingularPose { condition: f64::INFINITY });
    }
    let system_norm = lanes::max_magnitude(&column_sum);
    let condition = system_norm * ws.inverse.norm1();
    // NaN (from an overflow) must fail too.
    if condition.is_nan() || condition > MAX_CONDITION {
        return Err(SolveError::SingularPose { condition });
    }
    let axial = ws.inverse.solve(&ws.rhs);

    let l = &mut ws.limbs;
    l.f_axial = axial;
    let mut tau = [0.0; LIMBS];
    let mut lambda = [0.0; 3 * LIMBS];
    let mut finite = true;
    lanes::each_lane!(|i| {
        let f = axial[i];
        let fx = l.f_transverse.x[i] + l.u.x[i] * f;
        let fy = l.f_transverse.y[i] + l.u.y[i] * f;
        let fz = l.f_transverse.z[i] + l.u.z[i] * f;
        tau[i] = l.generalized.z[i] + f;
        finite &= fx.is_finite() & fy.is_finite() & fz.is_finite() & tau[i].is_finite();
        (lambda[3 * i], lambda[3 * i + 1], lambda[3 * i + 2]) = (fx, fy, fz);
    });
    if finite {
        // Field by field: a whole `Solution` is a `memcpy` call.
        let sol = &mut ws.solution;
        (sol.tau, sol.d, sol.d_dot, sol.condition) = (tau, l.d, l.q_dot.z, condition);
        sol.lambda[..9].copy_from_slice(&lambda[..9]);
        sol.lambda[9..].copy_from_slice(&lambda[9..]);
        Ok(())
    } else {
        Err(SolveError::NonFiniteResult)
    }
}
