//! Inverse dynamics by the paper's literal route (section 3): the 24
//! coordinates s = [q_a, q_p, x] = [d_1..d_6, theta_1..theta_6, phi_1..phi_6,
//! x_P, y_P, z_P, phi_x, phi_y, phi_z], the 24x24 mass matrix M(s), v(s, s'),
//! g(s), the constraint Jacobian J_s = df/ds (18x24) of
//! f(s) = a_i + d_i u_i - r_P - A_P b_i, its split J_s = [J_a | J_z],
//! R(s) = [E; -J_z^-1 J_a] and equation (3.16):
//!   tau_a = R^T (M s'' + v + g)              (tau_z = 0).
//! The constraint forces follow from the z rows of (2.38):
//!   J_z^T lambda = -(M s'' + v + g)_z.
//!
//! As ERRATA.md explains, the platform's moment rows are Euler's equations
//! premultiplied by Q(phi)^T (omega^(P) = Q phi'), so that every row is a
//! generalized force conjugate to a coordinate of s:
//!   Q^T I_P Q phi'' + Q^T (I_P Q' phi' + omega^(P) x I_P omega^(P)) = Q^T sum b_i x F_i^(P).
//!
//! It shares only Step 1 (the inverse kinematics) with the substructure
//! route: the limb mass matrices come from their Jacobians (2.11)-(2.14), the
//! platform's rows from Lagrange's form, and J_s from dA_P/dphi directly.
//! It is the cross-check and the benchmark baseline, not the fast path.

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

use crate::kinematics::inverse_kinematics;
use crate::platform::{Platform, LIMBS};
use crate::rotation::rpy_matrix_partials;
use crate::status::{SolveError, MAX_CONDITION};
use crate::trajectory::Sample;
use crate::workspace::{Solution, Workspace};

/// Number of coordinates s.
pub const NS: usize = 24;
/// Number of constraint equations f(s) = 0.
pub const NR: usize = 18;
/// Number of actuated coordinates q_a.
pub const NA: usize = 6;

type MatS = SMatrix<f64, NS, NS>;
type VecS = SVector<f64, NS>;
type MatJs = SMatrix<f64, NR, NS>;
type MatZ = SMatrix<f64, NR, NR>;

/// 1-norm of a matrix: the largest column sum of absolute values.
fn norm1<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> f64 {
    m.column_iter().map(|c| c.abs().sum()).fold(0.0, f64::max)
}

/// Index of d_i, theta_i, phi_i in s (i 0-based).
const fn idx_d(i: usize) -> usize {
    i
}
const fn idx_theta(i: usize) -> usize {
    LIMBS + i
}
const fn idx_phi(i: usize) -> usize {
    2 * LIMBS + i
}
/// Index of x_P in s (then y_P, z_P, phi_x, phi_y, phi_z).
const IDX_X: usize = 3 * LIMBS;

/// The dense route's workspace: the Step 1 workspace plus the big matrices.
/// Built once, boxed (about 13 KiB), reused.
#[derive(Debug, Clone)]
pub struct DenseWorkspace {
    /// Step 1 results (shared with the substructure route's layout).
    pub kin: Workspace,
    /// M(s).
    pub mass: Box<MatS>,
    /// v(s, s').
    pub v: VecS,
    /// g(s).
    pub g: VecS,
    /// s''.
    pub s_ddot: VecS,
    /// J_s = df/ds.
    pub js: Box<MatJs>,
    /// J_z^-1.
    pub jz_inv: Box<MatZ>,
    /// R(s) = [E; -J_z^-1 J_a].
    pub r: Box<SMatrix<f64, NS, NA>>,
    /// The solution of the last successful solve.
    pub solution: Solution,
}

impl DenseWorkspace {
    /// A workspace for `model`.
    pub fn new(model: &Platform) -> Self {
        Self {
            kin: Workspace::new(model),
            mass: Box::new(MatS::zeros()),
            v: VecS::zeros(),
            g: VecS::zeros(),
            s_ddot: VecS::zeros(),
            js: Box::new(MatJs::zeros()),
            jz_inv: Box::new(MatZ::zeros()),
            r: Box::new(SMatrix::zeros()),
            solution: Solution::default(),
        }
    }

    /// The answer of the last successful solve.
    pub fn solution(&self) -> &Solution {
        &self.solution
    }
}

/// The limb's M^(i) by (2.14): J_T1^T m1 J_T1 + J_T2^T m2 J_T2 + J_R^T (I1 + I2) J_R,
/// in the coordinate order [theta, phi, d].
fn limb_mass_matrix(model: &Platform, st: f64, ct: f64, sp: f64, cp: f64, d: f64) -> Matrix3<f64> {
    let p = model.limb();
    let jt = |len: f64, slide: f64| {
        Matrix3::new(
            cp * ct * len,
            -sp * st * len,
            cp * st * slide,
            sp * ct * len,
            cp * st * len,
            sp * st * slide,
            -st * len,
            0.0,
            ct * slide,
        )
    };
    let jt1 = jt(p.cylinder_com, 0.0);
    let jt2 = jt(d - p.piston_com, 1.0);
    let jr = Matrix3::new(0.0, -st, 0.0, 1.0, 0.0, 0.0, 0.0, ct, 0.0);
    let inertia = Matrix3::from_diagonal(&(p.cylinder_inertia + p.piston_inertia));
    jt1.transpose() * jt1 * p.cylinder_mass + jt2.transpose() * jt2 * p.piston_mass + jr.transpose() * inertia * jr
}

/// The limb's C^(i) q' by (2.18)-(2.19), order [theta, phi, d].
fn limb_coriolis(model: &Platform, st: f64, ct: f64, d: f64, qd: &Vector3<f64>) -> Vector3<f64> {
    let p = model.limb();
    let de = d - p.piston_com;
    let k =
        p.cylinder_mass * p.cylinder_com.powi(2) + p.piston_mass * de * de + p.cylinder_inertia.x + p.piston_inertia.x
            - p.cylinder_inertia.z
            - p.piston_inertia.z;
    let c11 = 2.0 * p.piston_mass * de * qd.z;
    let c12 = -st * ct * k * qd.y;
    let c22 = 2.0 * st * ct * k * qd.x + 2.0 * p.piston_mass * de * st * st * qd.z;
    let c31 = -p.piston_mass * de * qd.x;
    let c32 = -p.piston_mass * de * st * st * qd.y;
    let c = Matrix3::new(c11, c12, 0.0, 0.0, c22, 0.0, c31, c32, 0.0);
    c * qd
}

/// Solves the inverse dynamics of sample `s` by (3.16), writing M, v, g, J_s,
/// J_z^-1, R and the [`Solution`] into `ws`. The condition number reported
/// is that of J_z with its theta and phi columns divided by d_i and its
/// angle columns by the platform radius (it is not the substructure route's
/// number, though both go to infinity at the same poses).
pub fn solve(model: &Platform, ws: &mut DenseWorkspace, s: &Sample) -> Result<(), SolveError> {
    inverse_kinematics(model, &mut ws.kin, s)?;
    let kin = &ws.kin;
    let g = model.gravity();
    let radius = model.radius().max(f64::MIN_POSITIVE);
    let mass = &mut *ws.mass;
    let js = &mut *ws.js;
    mass.fill(0.0);
    js.fill(0.0);
    ws.v.fill(0.0);
    ws.g.fill(0.0);

    let phi = Vector3::new(s.x[3], s.x[4], s.x[5]);
    let partials = rpy_matrix_partials(&phi);
    let p = model.limb();
    for (i, limb) in (0..LIMBS).map(|i| (i, kin.limb(i))) {
        let (st, ct) = (limb.sin_theta, limb.cos_theta);
        let (cp, sp) = (limb.e_phi.y, -limb.e_phi.x);
        let d = limb.d;
        // Limb rows, coordinate order [theta, phi, d] mapped into s.
        let mi = limb_mass_matrix(model, st, ct, sp, cp, d);
        let ci = limb_coriolis(model, st, ct, d, &limb.q_dot);
        let gi = Vector3::new(
            (-p.cylinder_mass * p.cylinder_com - p.piston_mass * d + p.piston_mass * p.piston_com) * g * st,
            0.0,
            p.piston_mass * g * ct,
        );
        let cols = [idx_theta(i), idx_phi(i), idx_d(i)];
        for (a, &ra) in cols.iter().enumerate() {
            for (b, &cb) in cols.iter().enumerate() {
                mass[(ra, cb)] = mi[(a, b)];
            }
            ws.v[ra] = ci[a];
            ws.g[ra] = gi[a];
            ws.s_ddot[ra] = limb.q_ddot[a];
        }
        // Constraint rows f_i = a_i + d_i u_i - r_P - A_P b_i.
        let rows = 3 * i;
        js.fixed_view_mut::<3, 1>(rows, idx_d(i)).copy_from(&limb.u);
        js.fixed_view_mut::<3, 1>(rows, idx_theta(i)).copy_from(&(limb.e_theta * d));
        js.fixed_view_mut::<3, 1>(rows, idx_phi(i)).copy_from(&(limb.e_phi * (d * st)));
        for k in 0..3 {
            js[(rows + k, IDX_X + k)] = -1.0;
        }
        let b = model.platform_joint(i);
        for (k, part) in partials.iter().enumerate() {
            js.fixed_view_mut::<3, 1>(rows, IDX_X + 3 + k).copy_from(&(-(part * b)));
        }
    }
    // Platform rows: translation, then the RPY angles in Lagrange form.
    let m = &kin.motion;
    let q = m.rate_matrix;
    let ip = model.inertia();
    for k in 0..3 {
        mass[(IDX_X + k, IDX_X + k)] = model.mass();
        ws.s_ddot[IDX_X + k] = s.xdd[k];
        ws.s_ddot[IDX_X + 3 + k] = s.xdd[3 + k];
    }
    mass.fixed_view_mut::<3, 3>(IDX_X + 3, IDX_X + 3).copy_from(&(q.transpose() * ip * q));
    let dphi = Vector3::new(s.xd[3], s.xd[4], s.xd[5]);
    let gyro = q.transpose() * (ip * (m.rate_matrix_dot * dphi) + m.omega.cross(&(ip * m.omega)));
    ws.v.fixed_rows_mut::<3>(IDX_X + 3).copy_from(&gyro);
    ws.g[IDX_X + 2] = model.mass() * g;

    // J_z (18x18), its condition, its inverse.
    let jz: MatZ = js.fixed_view::<NR, NR>(0, NA).into_owned();
    let mut scaled = jz;
    for (i, limb) in (0..LIMBS).map(|i| (i, kin.limb(i))) {
        let inv_d = 1.0 / limb.d;
        scaled.column_mut(idx_theta(i) - NA).scale_mut(inv_d);
        scaled.column_mut(idx_phi(i) - NA).scale_mut(inv_d);
    }
    for k in 0..3 {
        scaled.column_mut(IDX_X + 3 + k - NA).scale_mut(1.0 / radius);
    }
    let jz_inv = match jz.lu().try_inverse() {
        Some(inv) => inv,
        None => return Err(SolveError::SingularPose { condition: f64::INFINITY }),
    };
    let condition = match scaled.lu().try_inverse() {
        Some(inv) => norm1(&scaled) * norm1(&inv),
        None => f64::INFINITY,
    };
    // NaN (from an overflow) must fail too.
    if condition.is_nan() || condition > MAX_CONDITION {
        return Err(SolveError::SingularPose { condition });
    }
    *ws.jz_inv = jz_inv;

    // R = [E; -J_z^-1 J_a], tau_a = R^T (M s'' + v + g).
    let ja = js.fixed_view::<NR, NA>(0, 0);
    let x = jz_inv * ja;
    let r = &mut *ws.r;
    r.fill(0.0);
    r.fixed_view_mut::<NA, NA>(0, 0).fill_with_identity();
    r.fixed_view_mut::<NR, NA>(NA, 0).copy_from(&(-x));
    let w = *mass * ws.s_ddot + ws.v + ws.g;
    let tau = r.transpose() * w;
    let lambda = -(jz_inv.transpose() * w.fixed_rows::<NR>(NA));

    let mut sol = Solution { condition, ..Solution::default() };
    sol.tau.copy_from_slice(tau.as_slice());
    sol.lambda.copy_from_slice(lambda.as_slice());
    for (i, limb) in (0..LIMBS).map(|i| (i, kin.limb(i))) {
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
