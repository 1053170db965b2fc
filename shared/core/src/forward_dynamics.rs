//! Forward dynamics: from the state (x, x') and the six actuator forces tau
//! (N) to the platform's acceleration x'' and lambda, from the substructure
//! pieces of the inverse solve ([`crate::substructure`]).
//!
//! The inverse dynamics is affine in x'': tau = A(x) x'' + b(x, x'). With
//! x'' = 0 the inverse solve gives b (and the platform system H, its
//! inverse and condition, and the limb terms). Each part then moves
//! linearly with x'':
//! - limb i's joint: dB_i'' = G_i x'', G_i = [I, -[r_i]x A_P Q] (3x6), as
//!   B'' = a + alpha x r + ..., alpha (world) = A_P (Q phi'' + Q' phi');
//! - its joint accelerations: d theta'' = e_theta . dB'' / d,
//!   d phi'' = e_phi . dB'' / (d s(theta)), d d'' = u . dB'';
//! - so its transverse force (from the theta and phi rows, M diagonal):
//!   dF_t,i = -T_i G_i x'', T_i = M_theta/d^2 e_theta e_theta^T +
//!   M_phi/(d s(theta))^2 e_phi e_phi^T, and its d row: d(gen_d) = m2 u^T G_i x'';
//! - the platform's right-hand side: d rhs = R x'', R = [m_P I + sum T_i G_i ;
//!   (A_P I_P Q (on phi'') + sum r_i x T_i G_i) / r] (moment rows over the
//!   platform radius r, as in the inverse solve);
//! - the axial forces: d f = H^-1 R x''; tau_i = gen_d,i + f_i.
//!
//! Hence A = D + H^-1 R with D's row i = m2 u_i^T G_i. It is solved in the
//! scaled form A~ = A S, S = diag(1, 1, 1, 1/r, 1/r, 1/r) (every entry in kg),
//! whose 1-norm condition is checked against [`MAX_CONDITION`]; then
//! x'' = S A~^-1 (tau - b), and lambda follows from the same linear pieces:
//! F_i = F_t,i(0) - T_i G_i x'' + u_i (tau_i - gen_d,i(0) - m2 u_i . G_i x'').

use nalgebra::Matrix3;

use crate::inverse6::{Inverse6, Mat6};
use crate::kinematics::check_finite;
use crate::lanes::{self, Simd};
use crate::platform::{Platform, LIMBS};
use crate::status::{SolveError, Status, MAX_CONDITION};
use crate::substructure;
use crate::trajectory::Sample;
use crate::workspace::Workspace;

/// The answer of one forward-dynamics call.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FdSolution {
    /// The platform's acceleration x'' (m/s^2, rad/s^2: RPY second derivatives).
    pub xdd: [f64; 6],
    /// lambda = [X_B1, Y_B1, Z_B1, ..., Z_B6]: the force of limb i ON the
    /// platform at B_i (N, world frame).
    pub lambda: [f64; 3 * LIMBS],
    /// The 1-norm condition of the platform system H (as the inverse solve).
    pub condition: f64,
    /// The 1-norm condition of the scaled A~.
    pub mass_condition: f64,
}

/// Why forward dynamics has no answer. `Copy`, allocation-free.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum FdError {
    /// An actuator force is NaN or infinite.
    #[error("tau[{limb}] is not finite")]
    NonFiniteTau {
        /// 0-based limb.
        limb: u8,
    },
    /// The state has a status of the inverse solve (non-finite x or x',
    /// a limb too short, out of stroke or vertical, pitch at +-90 deg, a
    /// singular pose by the same threshold on the same 6x6 system, an
    /// overflow); the `xdd` fields of a non-finite-input status do not occur.
    #[error("the state: {0}")]
    State(SolveError),
    /// A~ is singular or worse conditioned than [`MAX_CONDITION`].
    #[error("the actuator-space mass matrix is singular: condition number {condition:e} (> {MAX_CONDITION:e})")]
    SingularMass {
        /// Its 1-norm condition (infinite when exactly singular).
        condition: f64,
    },
    /// The inputs were finite but so large that a result overflowed.
    #[error("a result is not finite (inputs too large)")]
    NonFiniteResult,
}

impl FdError {
    /// The status code of this failure (the inverse solve's for the state;
    /// `non_finite_input` also for a non-finite tau).
    pub fn status(&self) -> Status {
        match self {
            FdError::NonFiniteTau { .. } => Status::NonFiniteInput,
            FdError::State(e) => e.status(),
            FdError::SingularMass { .. } => Status::SingularMass,
            FdError::NonFiniteResult => Status::NonFiniteResult,
        }
    }
}

/// The forward-dynamics workspace: the inverse solve's [`Workspace`] and the
/// affine map tau = A x'' + b, built once from the model. Nothing allocates
/// after [`FdWorkspace::new`].
#[derive(Debug, Clone)]
pub struct FdWorkspace {
    /// The inverse solve at (x, x', x'' = 0) of the last call.
    pub ws: Workspace,
    /// A~ = A S (kg), row-major.
    pub mass: Mat6,
    /// Its inverse.
    pub inverse: Inverse6,
    /// b = tau at x'' = 0 (N).
    pub bias: [f64; LIMBS],
    /// m2 u_i^T G_i per limb, `dg[i][k]` (kg, kg m).
    dg: [[f64; 6]; LIMBS],
    /// The answer of the last successful call.
    pub solution: FdSolution,
}

impl FdWorkspace {
    /// A workspace for `model`.
    pub fn new(model: &Platform) -> Self {
        Self {
            ws: Workspace::new(model),
            mass: [[0.0; 6]; 6],
            inverse: Inverse6::default(),
            bias: [0.0; LIMBS],
            dg: [[0.0; 6]; LIMBS],
            solution: FdSolution::default(),
        }
    }

    /// The answer of the last successful call.
    pub fn solution(&self) -> &FdSolution {
        &self.solution
    }

    /// The affine map's matrix A = A~ S^-1 (N per m/s^2 and per rad/s^2) of
    /// the last call that got past the inverse solve.
    pub fn matrix(&self, model: &Platform) -> Mat6 {
        let mut a = self.mass;
        for row in &mut a {
            for v in &mut row[3..] {
                *v *= model.radius();
            }
        }
        a
    }
}

/// Forward dynamics of the state `state.x`, `state.xd` (its `t` and `xdd`
/// are ignored) under the actuator forces `tau` (N): writes x'' and lambda
/// into [`FdWorkspace::solution`]. Allocation-free. Runs the AVX2 build where
/// the CPU has it, else the portable one; both give the same bits
/// ([`Simd`]).
#[inline]
pub fn forward_dynamics(
    model: &Platform,
    fws: &mut FdWorkspace,
    state: &Sample,
    tau: &[f64; LIMBS],
) -> Result<(), FdError> {
    forward_dynamics_with(Simd::Avx2, model, fws, state, tau)
}

crate::lanes::single_builds! {
    /// [`forward_dynamics`] by the build `simd` runs for the single solves
    /// ([`Simd::single_avx2`]): the benchmarks and the tests compare the builds.
    pub fn forward_dynamics_with, forward_dynamics_avx2 => forward_dynamics_lanes(
        model: &Platform,
        fws: &mut FdWorkspace,
        state: &Sample,
        tau: &[f64; LIMBS],
    ) -> Result<(), FdError>
}

/// The body of [`forward_dynamics`], inlined into each build. The six
/// limbs are its lanes: each limb's 3x3 pieces of R (T_i, T_i [r_i]x,
/// [r_i]x T_i [r_i]x) are computed for all six at once and summed in limb
/// order, and A_P Q multiplies the sums once.
#[inline(always)]
fn forward_dynamics_lanes<const AVX2: bool>(
    model: &Platform,
    fws: &mut FdWorkspace,
    state: &Sample,
    tau: &[f64; LIMBS],
) -> Result<(), FdError> {
    let s0 = Sample { t: 0.0, x: state.x, xd: state.xd, xdd: [0.0; 6] };
    // The first bad number in column order: x, x', then tau.
    check_finite(&s0).map_err(FdError::State)?;
    if let Some(k) = tau.iter().position(|v| !v.is_finite()) {
        return Err(FdError::NonFiniteTau { limb: k as u8 });
    }
    substructure::solve_lanes_by::<AVX2, AVX2>(model, &mut fws.ws, &s0).map_err(FdError::State)?;
    let ws = &fws.ws;
    fws.bias = ws.solution.tau;
    let condition = ws.solution.condition;
    let radius = model.radius();
    let inv_radius = 1.0 / radius;
    let aq: Matrix3<f64> = ws.motion.rotation * ws.motion.rate_matrix;
    let iq: Matrix3<f64> = ws.motion.rotation * model.inertia() * ws.motion.rate_matrix;
    let m2 = model.limb().piston_mass;
    let mp = model.mass();
    // G_i = [I, -[r_i]x A_P Q] ([r]x v = r x v), and T_i is symmetric, so
    // that with M_i = T_i [r_i]x and N_i = [r_i]x T_i [r_i]x
    // ([r_i]x T_i = -M_i^T):
    //   T_i G_i = [T_i, -M_i A_P Q],
    //   r_i x T_i G_i = [-M_i^T, -N_i A_P Q].
    // The sums over the limbs (by lane, each in limb order) come first, the
    // products with A_P Q once, after them: R = [m_P I + sum T_i,
    // -(sum M_i) A_P Q; -(sum M_i)^T / r, (A_P I_P Q - (sum N_i) A_P Q) / r].
    let l = &ws.limbs;
    // Three arrays of their own: made as one tuple, they were zeroed once
    // and copied by three `memcpy` calls of 432 bytes.
    let mut t = [[[0.0; LIMBS]; 3]; 3];
    let mut mr = [[[0.0; LIMBS]; 3]; 3];
    let mut nr = [[[0.0; LIMBS]; 3]; 3];
    lanes::each_lane!(|i| {
        let r = [l.r.x[i], l.r.y[i], l.r.z[i]];
        let et = [l.e_theta.x[i], l.e_theta.y[i], l.e_theta.z[i]];
        let ep = [l.e_phi.x[i], l.e_phi.y[i], l.e_phi.z[i]];
        let ct = l.mass.x[i] * l.inv_d[i] * l.inv_d[i];
        let cp = l.mass.y[i] * l.inv_d_sin_theta[i] * l.inv_d_sin_theta[i];
        let (a, b) = (et.map(|v| ct * v), ep.map(|v| cp * v));
        // T_i = c_theta e_theta e_theta^T + c_phi e_phi e_phi^T, the upper
        // triangle mirrored (exactly symmetric).
        let mut ti = [[0.0; 3]; 3];
        for j in 0..3 {
            for k in j..3 {
                ti[j][k] = et[j] * a[k] + ep[j] * b[k];
                ti[k][j] = ti[j][k];
            }
        }
        // Column k of M_i = T_i (r_i x e_k).
        let m: [[f64; 3]; 3] = std::array::from_fn(|j| {
            let tj = ti[j];
            [tj[1] * r[2] - tj[2] * r[1], tj[2] * r[0] - tj[0] * r[2], tj[0] * r[1] - tj[1] * r[0]]
        });
        for k in 0..3 {
            // Column k of N_i = r_i x (column k of M_i).
            let n = [r[1] * m[2][k] - r[2] * m[1][k], r[2] * m[0][k] - r[0] * m[2][k], r[0] * m[1][k] - r[1] * m[0][k]];
            for j in 0..3 {
                // T's upper triangle only: its sums are mirrored below.
                if j <= k {
                    t[j][k][i] = ti[j][k];
                }
                mr[j][k][i] = m[j][k];
                nr[j][k][i] = n[j];
            }
        }
    });
    let sum3 = |x: &[[[f64; LIMBS]; 3]; 3]| -> [[f64; 3]; 3] {
        std::array::from_fn(|j| std::array::from_fn(|k| lanes::sum(&x[j][k])))
    };
    let (sm, sn) = (sum3(&mr), sum3(&nr));
    // sum T_i from its upper triangle: each T_i is exactly symmetric, so
    // the lower sums would be the same sums of the same numbers.
    let mut st = [[0.0; 3]; 3];
    for j in 0..3 {
        for k in j..3 {
            st[j][k] = lanes::sum(&t[j][k]);
            st[k][j] = st[j][k];
        }
    }
    // (S A_P Q)[j][k], nalgebra's order (column by column, terms in order).
    let times_aq =
        |sx: &[[f64; 3]; 3], j: usize, k: usize| sx[j][0] * aq[(0, k)] + sx[j][1] * aq[(1, k)] + sx[j][2] * aq[(2, k)];
    let mut rows = [[0.0; 6]; 6];
    for j in 0..3 {
        for k in 0..3 {
            rows[j][k] = if j == k { mp + st[j][k] } else { st[j][k] };
            rows[j][3 + k] = -times_aq(&sm, j, k);
            rows[3 + j][k] = -sm[k][j] * inv_radius;
            rows[3 + j][3 + k] = (iq[(j, k)] - times_aq(&sn, j, k)) * inv_radius;
        }
    }
    // D's row i = m2 u_i^T G_i = m2 [u_i, (A_P Q)^T (r_i x u_i)]
    // (u . ((A_P Q e_k) x r) = (A_P Q e_k) . (r x u)).
    lanes::each_lane!(|i| {
        let (r, u) = ([l.r.x[i], l.r.y[i], l.r.z[i]], [l.u.x[i], l.u.y[i], l.u.z[i]]);
        let c = [r[1] * u[2] - r[2] * u[1], r[2] * u[0] - r[0] * u[2], r[0] * u[1] - r[1] * u[0]];
        let dg = &mut fws.dg[i];
        for k in 0..3 {
            dg[k] = m2 * u[k];
            dg[3 + k] = m2 * (aq[(0, k)] * c[0] + aq[(1, k)] * c[1] + aq[(2, k)] * c[2]);
        }
    });
    // A = D + H^-1 R, scaled: A~ = A S. H^-1 R = X (P R), lane by lane the
    // sums of `Inverse6::solve` (from -0.0, in column order).
    let hr = ws.inverse.solve_rows(&rows);
    let scale = [1.0, 1.0, 1.0, inv_radius, inv_radius, inv_radius];
    let mut column_sum = [0.0; 6];
    lanes::each_lane!(|i| {
        let mut row = [0.0; 6];
        for k in 0..6 {
            row[k] = (fws.dg[i][k] + hr[i][k]) * scale[k];
            column_sum[k] += row[k].abs();
        }
        fws.mass[i] = row;
    });
    if !fws.inverse.compute_in::<AVX2>(&fws.mass) {
        return Err(FdError::SingularMass { condition: f64::INFINITY });
    }
    let mass_condition = column_sum.iter().fold(0.0, |m: f64, &s| m.max(s)) * fws.inverse.norm1();
    if mass_condition.is_nan() || mass_condition > MAX_CONDITION {
        return Err(FdError::SingularMass { condition: mass_condition });
    }
    let rhs: [f64; 6] = std::array::from_fn(|i| tau[i] - fws.bias[i]);
    let mut xdd = fws.inverse.solve(&rhs);
    for v in &mut xdd[3..] {
        *v *= inv_radius;
    }
    // lambda at x'', all six limbs at once (by lane): limb i's joint
    // acceleration from x'' is dB_i'' = G_i x'' = p'' + (A_P Q phi'') x r_i,
    // its transverse force moves by -T_i dB_i'' and its d row by
    // m2 u_i . dB_i'' (the same linear pieces as R and D, applied to x''
    // once instead of column by column).
    let l = &fws.ws.limbs;
    let w = aq * nalgebra::Vector3::new(xdd[3], xdd[4], xdd[5]);
    let (mut fx, mut fy, mut fz) = ([0.0; LIMBS], [0.0; LIMBS], [0.0; LIMBS]);
    lanes::each_lane!(|i| {
        let (rx, ry, rz) = (l.r.x[i], l.r.y[i], l.r.z[i]);
        let (ux, uy, uz) = (l.u.x[i], l.u.y[i], l.u.z[i]);
        let (etx, ety, etz) = (l.e_theta.x[i], l.e_theta.y[i], l.e_theta.z[i]);
        let (epx, epy, epz) = (l.e_phi.x[i], l.e_phi.y[i], l.e_phi.z[i]);
        let ct = l.mass.x[i] * l.inv_d[i] * l.inv_d[i];
        let cp = l.mass.y[i] * l.inv_d_sin_theta[i] * l.inv_d_sin_theta[i];
        let gx = xdd[0] + (w.y * rz - w.z * ry);
        let gy = xdd[1] + (w.z * rx - w.x * rz);
        let gz = xdd[2] + (w.x * ry - w.y * rx);
        let a = ct * (etx * gx + ety * gy + etz * gz);
        let b = cp * (epx * gx + epy * gy + epz * gz);
        let gen_d = l.generalized.z[i] + m2 * (ux * gx + uy * gy + uz * gz);
        let f = tau[i] - gen_d;
        fx[i] = l.f_transverse.x[i] - (etx * a + epx * b) + ux * f;
        fy[i] = l.f_transverse.y[i] - (ety * a + epy * b) + uy * f;
        fz[i] = l.f_transverse.z[i] - (etz * a + epz * b) + uz * f;
    });
    let mut lambda = [0.0; 3 * LIMBS];
    let mut zero = xdd.iter().fold(0.0, |z, v| z + v * 0.0);
    lanes::each_lane!(|i| {
        // v * 0 is 0 for a finite v and NaN else.
        zero += fx[i] * 0.0 + fy[i] * 0.0 + fz[i] * 0.0;
        (lambda[3 * i], lambda[3 * i + 1], lambda[3 * i + 2]) = (fx[i], fy[i], fz[i]);
    });
    let finite = zero == 0.0;
    if !finite {
        return Err(FdError::NonFiniteResult);
    }
    fws.solution = FdSolution { xdd, lambda, condition, mass_condition };
    Ok(())
}
