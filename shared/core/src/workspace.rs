//! The preallocated workspace (Pinocchio's "Data"): everything a solve
//! writes, built once from a [`Platform`] and reused for every sample. Nothing
//! here allocates after [`Workspace::new`].

use nalgebra::{Matrix3, Vector3};

use crate::lanes::{Lanes, Vec3Lanes};
use crate::platform::{Platform, LIMBS};

/// The answer for one sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Solution {
    /// Actuator forces tau_1..tau_6 (N, positive extends the limb).
    pub tau: [f64; LIMBS],
    /// lambda = [X_B1, Y_B1, Z_B1, ..., Z_B6]: the force of limb i ON the
    /// platform at B_i (N, world frame).
    pub lambda: [f64; 3 * LIMBS],
    /// Limb lengths d_i (m).
    pub d: [f64; LIMBS],
    /// Limb extension rates d_i' (m/s).
    pub d_dot: [f64; LIMBS],
    /// 1-norm condition number of the platform system that was solved
    /// (see [`crate::status::MAX_CONDITION`]).
    pub condition: f64,
}

impl Default for Solution {
    fn default() -> Self {
        Self { tau: [0.0; LIMBS], lambda: [0.0; 3 * LIMBS], d: [0.0; LIMBS], d_dot: [0.0; LIMBS], condition: f64::NAN }
    }
}

impl Solution {
    /// The constraint force F_i of limb `i` (0-based) on the platform (N, world frame).
    pub fn force(&self, i: usize) -> Vector3<f64> {
        Vector3::new(self.lambda[3 * i], self.lambda[3 * i + 1], self.lambda[3 * i + 2])
    }
}

/// The motion of the moving platform at the sample (from Step 1).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlatformMotion {
    /// A_P: platform frame to world frame.
    pub rotation: Matrix3<f64>,
    /// Q(phi): omega^(P) = Q phi'.
    pub rate_matrix: Matrix3<f64>,
    /// dQ/dt.
    pub rate_matrix_dot: Matrix3<f64>,
    /// Angular velocity omega^(P), platform frame (rad/s).
    pub omega: Vector3<f64>,
    /// Angular acceleration alpha^(P), platform frame (rad/s^2).
    pub alpha: Vector3<f64>,
}

/// Limb i's kinematics (Step 1) and substructure terms, as one struct: a
/// copy taken out of the workspace's lanes by [`Workspace::limb`]. World
/// frame unless noted.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LimbState {
    /// r_i = A_P b_i: platform joint relative to P (m).
    pub r: Vector3<f64>,
    /// Velocity of B_i (m/s).
    pub b_dot: Vector3<f64>,
    /// Acceleration of B_i (m/s^2).
    pub b_ddot: Vector3<f64>,
    /// Limb axis u_i = A_i e_z (the limb frame's z axis), from A_i to B_i.
    pub u: Vector3<f64>,
    /// The limb frame's x axis, e_theta = du/dtheta.
    pub e_theta: Vector3<f64>,
    /// The limb frame's y axis, e_phi = du/dphi / sin(theta).
    pub e_phi: Vector3<f64>,
    /// sin(theta_i), > 0.
    pub sin_theta: f64,
    /// cos(theta_i).
    pub cos_theta: f64,
    /// Limb length d_i (m). The angles theta_i and phi_i are kept as their
    /// sines and cosines (that is all the dynamics needs); [`LimbState::q`]
    /// gives q^(i) = [theta_i, phi_i, d_i].
    pub d: f64,
    /// 1 / d_i (1/m).
    pub inv_d: f64,
    /// 1 / (d_i sin(theta_i)) (1/m).
    pub inv_d_sin_theta: f64,
    /// q^(i)' = [theta_i', phi_i', d_i'] (rad/s, rad/s, m/s).
    pub q_dot: Vector3<f64>,
    /// q^(i)'' (rad/s^2, rad/s^2, m/s^2).
    pub q_ddot: Vector3<f64>,
    /// The diagonal of M^(i) (2.16): [kg m^2, kg m^2, kg].
    pub mass: Vector3<f64>,
    /// C^(i) q' (2.18)-(2.19): [N m, N m, N].
    pub coriolis: Vector3<f64>,
    /// g^(i) (2.21): [N m, N m, N].
    pub gravity: Vector3<f64>,
    /// M q'' + C q' + g: the left side of (2.26) [N m, N m, N].
    pub generalized: Vector3<f64>,
    /// The part of F_i across the limb (N): from the theta and phi equations.
    pub f_transverse: Vector3<f64>,
    /// The axial component u_i . F_i (N): from the platform's 6x6 system.
    pub f_axial: f64,
}

impl LimbState {
    /// theta_i (rad, in [0, pi]): the limb's angle from the vertical.
    pub fn theta(&self) -> f64 {
        self.sin_theta.atan2(self.cos_theta)
    }

    /// phi_i (rad, in (-pi, pi]): the limb's azimuth.
    pub fn phi(&self) -> f64 {
        // e_phi = [-sin(phi), cos(phi), 0].
        (-self.e_phi.x).atan2(self.e_phi.y)
    }

    /// q^(i) = [theta_i (rad), phi_i (rad), d_i (m)].
    pub fn q(&self) -> Vector3<f64> {
        Vector3::new(self.theta(), self.phi(), self.d)
    }
}

/// The six limbs' substructure workspaces, stored by lane (see
/// [`crate::lanes`]): the same quantities as [`LimbState`], with the same
/// meaning and units, limb i at index i of every array.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Limbs {
    /// r_i = A_P b_i (m).
    pub r: Vec3Lanes,
    /// Velocity of B_i (m/s).
    pub b_dot: Vec3Lanes,
    /// Acceleration of B_i (m/s^2).
    pub b_ddot: Vec3Lanes,
    /// Limb axis u_i.
    pub u: Vec3Lanes,
    /// e_theta_i.
    pub e_theta: Vec3Lanes,
    /// e_phi_i (its z component is 0).
    pub e_phi: Vec3Lanes,
    /// sin(theta_i).
    pub sin_theta: Lanes,
    /// cos(theta_i).
    pub cos_theta: Lanes,
    /// d_i (m).
    pub d: Lanes,
    /// 1 / d_i (1/m).
    pub inv_d: Lanes,
    /// 1 / (d_i sin(theta_i)) (1/m).
    pub inv_d_sin_theta: Lanes,
    /// q^(i)' = [theta_i', phi_i', d_i'] as (x, y, z).
    pub q_dot: Vec3Lanes,
    /// q^(i)''.
    pub q_ddot: Vec3Lanes,
    /// The diagonal of M^(i).
    pub mass: Vec3Lanes,
    /// C^(i) q'.
    pub coriolis: Vec3Lanes,
    /// g^(i).
    pub gravity: Vec3Lanes,
    /// M q'' + C q' + g.
    pub generalized: Vec3Lanes,
    /// The part of F_i across the limb (N).
    pub f_transverse: Vec3Lanes,
    /// u_i . F_i (N).
    pub f_axial: Lanes,
}

impl Limbs {
    /// Limb `i` (0-based) as one struct.
    pub fn get(&self, i: usize) -> LimbState {
        LimbState {
            r: self.r.at(i),
            b_dot: self.b_dot.at(i),
            b_ddot: self.b_ddot.at(i),
            u: self.u.at(i),
            e_theta: self.e_theta.at(i),
            e_phi: self.e_phi.at(i),
            sin_theta: self.sin_theta[i],
            cos_theta: self.cos_theta[i],
            d: self.d[i],
            inv_d: self.inv_d[i],
            inv_d_sin_theta: self.inv_d_sin_theta[i],
            q_dot: self.q_dot.at(i),
            q_ddot: self.q_ddot.at(i),
            mass: self.mass.at(i),
            coriolis: self.coriolis.at(i),
            gravity: self.gravity.at(i),
            generalized: self.generalized.at(i),
            f_transverse: self.f_transverse.at(i),
            f_axial: self.f_axial[i],
        }
    }
}

/// Everything a solve writes: six limb workspaces, the platform's 6x6 system
/// and the solution.
#[derive(Debug, Clone)]
pub struct Workspace {
    /// The platform's motion.
    pub motion: PlatformMotion,
    /// Per-limb substructure workspaces, by lane; [`Workspace::limb`] gives one.
    pub limbs: Limbs,
    /// The platform's Newton-Euler system H f = rhs in the six axial forces,
    /// row-major: column i is [u_i; (r_i x u_i) / radius].
    pub system: [[f64; 6]; 6],
    /// Its right-hand side [N; N].
    pub rhs: [f64; 6],
    /// The inverse of `system` (of the last solve that got this far).
    pub inverse: crate::inverse6::Inverse6,
    /// The solution of the last successful solve.
    pub solution: Solution,
    pub(crate) radius: f64,
}

impl Workspace {
    /// A workspace for `model`. The only allocation-free-after-this promise
    /// sgp makes: every solve writes into it and allocates nothing.
    pub fn new(model: &Platform) -> Self {
        Self {
            motion: PlatformMotion::default(),
            limbs: Limbs::default(),
            system: [[0.0; 6]; 6],
            rhs: [0.0; 6],
            inverse: crate::inverse6::Inverse6::default(),
            solution: Solution::default(),
            radius: if model.radius() > 0.0 { model.radius() } else { 1.0 },
        }
    }

    /// The answer of the last successful solve.
    pub fn solution(&self) -> &Solution {
        &self.solution
    }

    /// Limb `i` (0-based) of the last solve (or of the last inverse
    /// kinematics alone: then only its kinematic part is current).
    pub fn limb(&self, i: usize) -> LimbState {
        self.limbs.get(i)
    }
}
