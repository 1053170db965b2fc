//! The preallocated workspace (Pinocchio's "Data"): everything a solve
//! writes, built once from a [`Platform`] and reused for every sample. Nothing
//! here allocates after [`Workspace::new`].

use nalgebra::{Matrix3, Vector3};

use crate::inverse6::{Inverse6, Mat6};
use crate::lanes::{Lane, Lanes, Vec3Lanes};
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

/// Declares the six limbs' workspace [`Limbs`], stored by lane (see
/// [`crate::lanes`]: limb i at index i of every array), and its one-limb
/// view [`LimbState`] with the same fields as plain values, from one field
/// list: a field added here is in both, with the same documentation.
macro_rules! limb_fields {
    ($($(#[$doc:meta])* $name:ident: $lanes:ty,)*) => {
        /// The six limbs' kinematics (Step 1) and substructure terms, stored
        /// by lane; [`Workspace::limb`] takes one limb out as a [`LimbState`].
        /// World frame unless noted.
        #[derive(Debug, Clone, Copy, PartialEq, Default)]
        pub struct Limbs {
            $($(#[$doc])* pub $name: $lanes,)*
        }

        /// Limb i's kinematics (Step 1) and substructure terms, as one
        /// struct: a copy taken out of the workspace's lanes by
        /// [`Workspace::limb`]. World frame unless noted.
        #[derive(Debug, Clone, Copy, PartialEq, Default)]
        pub struct LimbState {
            $($(#[$doc])* pub $name: <$lanes as Lane>::One,)*
        }

        impl Limbs {
            /// Limb `i` (0-based) as one struct.
            pub fn get(&self, i: usize) -> LimbState {
                LimbState { $($name: self.$name.lane(i),)* }
            }
        }
    };
}

limb_fields! {
    /// r_i = A_P b_i: platform joint relative to P (m).
    r: Vec3Lanes,
    /// Velocity of B_i (m/s).
    b_dot: Vec3Lanes,
    /// Acceleration of B_i (m/s^2).
    b_ddot: Vec3Lanes,
    /// Limb axis u_i = A_i e_z (the limb frame's z axis), from A_i to B_i.
    u: Vec3Lanes,
    /// The limb frame's x axis, e_theta = du/dtheta.
    e_theta: Vec3Lanes,
    /// The limb frame's y axis, e_phi = du/dphi / sin(theta) (its z component is 0).
    e_phi: Vec3Lanes,
    /// sin(theta_i), > 0.
    sin_theta: Lanes,
    /// cos(theta_i).
    cos_theta: Lanes,
    /// Limb length d_i (m). The angles theta_i and phi_i are kept as their
    /// sines and cosines (that is all the dynamics needs); [`LimbState::q`]
    /// gives q^(i) = [theta_i, phi_i, d_i].
    d: Lanes,
    /// 1 / d_i (1/m).
    inv_d: Lanes,
    /// 1 / (d_i sin(theta_i)) (1/m).
    inv_d_sin_theta: Lanes,
    /// q^(i)' = [theta_i', phi_i', d_i'] (rad/s, rad/s, m/s), as (x, y, z).
    q_dot: Vec3Lanes,
    /// q^(i)'' (rad/s^2, rad/s^2, m/s^2).
    q_ddot: Vec3Lanes,
    /// The diagonal of M^(i) (2.16): [kg m^2, kg m^2, kg].
    mass: Vec3Lanes,
    /// C^(i) q' (2.18)-(2.19): [N m, N m, N].
    coriolis: Vec3Lanes,
    /// g^(i) (2.21): [N m, N m, N].
    gravity: Vec3Lanes,
    /// M q'' + C q' + g: the left side of (2.26) [N m, N m, N].
    generalized: Vec3Lanes,
    /// The part of F_i across the limb (N): from the theta and phi equations.
    f_transverse: Vec3Lanes,
    /// The axial component u_i . F_i (N): from the platform's 6x6 system.
    f_axial: Lanes,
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

/// Everything a solve writes: six limb workspaces, the platform's 6x6 system
/// and the solution.
#[derive(Debug, Clone)]
pub struct Workspace {
    /// The platform's motion.
    pub motion: PlatformMotion,
    /// Per-limb substructure workspaces, by lane; [`Workspace::limb`] gives one.
    pub limbs: Limbs,
    /// The platform's Newton-Euler system H f = rhs in the six axial forces,
    /// row-major: column i is [u_i; (r_i x u_i) / r], r the platform radius
    /// ([`Platform::radius`]), so that every entry is dimensionless.
    pub system: Mat6,
    /// Its right-hand side [N; N] (the moment rows divided by r).
    pub rhs: [f64; LIMBS],
    /// The inverse of `system` (of the last solve that got this far).
    pub inverse: Inverse6,
    /// The solution of the last successful solve.
    pub solution: Solution,
}

impl Workspace {
    /// A workspace for `model` (its shape is fixed by [`LIMBS`]; the model is
    /// taken so that a workspace is always made for one). The only allocation-free-after-this promise
    /// sgp makes: every solve writes into it and allocates nothing.
    pub fn new(_model: &Platform) -> Self {
        Self {
            motion: PlatformMotion::default(),
            limbs: Limbs::default(),
            system: [[0.0; LIMBS]; LIMBS],
            rhs: [0.0; LIMBS],
            inverse: Inverse6::default(),
            solution: Solution::default(),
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
