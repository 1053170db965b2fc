//! Kinetic and potential energy of all 13 bodies (platform, six cylinders,
//! six pistons), computed from the model and the platform's pose and velocity
//! alone: body by body from positions and velocities, not from any solver's
//! mass matrices. The energy balance sum tau_i d_i' = d(T + V)/dt is the
//! solver-independent check of the dynamics.

use nalgebra::{Matrix3, Vector3};

use crate::platform::{Platform, LIMBS};
use crate::rotation::{rate_matrix, rpy_matrix};
use crate::trajectory::Sample;

/// Energy of the whole mechanism (J).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Energy {
    /// Kinetic energy T (J).
    pub kinetic: f64,
    /// Potential energy V (J), zero at z = 0.
    pub potential: f64,
}

impl Energy {
    /// T + V (J).
    pub fn total(&self) -> f64 {
        self.kinetic + self.potential
    }
}

/// T and V at the sample's pose and velocity (its acceleration is not used).
pub fn energy(model: &Platform, s: &Sample) -> Energy {
    let phi = Vector3::new(s.x[3], s.x[4], s.x[5]);
    let dphi = Vector3::new(s.xd[3], s.xd[4], s.xd[5]);
    let rot = rpy_matrix(&phi);
    let omega_p = rate_matrix(&phi) * dphi;
    let omega = rot * omega_p;
    let p = Vector3::new(s.x[0], s.x[1], s.x[2]);
    let v = Vector3::new(s.xd[0], s.xd[1], s.xd[2]);
    let g = model.gravity();

    let mut kinetic = 0.5 * model.mass() * v.norm_squared() + 0.5 * omega_p.dot(&(model.inertia() * omega_p));
    let mut potential = model.mass() * g * p.z;

    let lp = model.limb();
    for i in 0..LIMBS {
        let r = rot * model.platform_joint(i);
        let b = p + r;
        let bd = v + omega.cross(&r);
        let l = b - model.base_joint(i);
        let d = l.norm();
        let u = l / d;
        let d_dot = u.dot(&bd);
        let u_dot = (bd - u * d_dot) / d;
        // The universal joint lets the limb spin about its axis only with the
        // azimuth: omega . u = cos(theta) phi', phi = atan2(u_y, u_x).
        let rho2 = u.x * u.x + u.y * u.y;
        let phi_dot = (u.x * u_dot.y - u.y * u_dot.x) / rho2;
        let w = u.cross(&u_dot) + u * (u.z * phi_dot);
        // Limb frame: x = e_theta, y = e_phi, z = u.
        let e_phi = Vector3::new(-u.y, u.x, 0.0) / rho2.sqrt();
        let e_theta = e_phi.cross(&u);
        let frame = Matrix3::from_columns(&[e_theta, e_phi, u]);
        let w_limb = frame.transpose() * w;
        let a = model.base_joint(i);
        // Cylinder: centre of mass e1 from A_i; piston: e2 from B_i.
        let v1 = u_dot * lp.cylinder_com;
        let v2 = u * d_dot + u_dot * (d - lp.piston_com);
        let rot_energy = |moments: &Vector3<f64>| 0.5 * w_limb.dot(&moments.component_mul(&w_limb));
        kinetic += 0.5 * lp.cylinder_mass * v1.norm_squared() + rot_energy(&lp.cylinder_inertia);
        kinetic += 0.5 * lp.piston_mass * v2.norm_squared() + rot_energy(&lp.piston_inertia);
        let z1 = a.z + u.z * lp.cylinder_com;
        let z2 = a.z + u.z * (d - lp.piston_com);
        potential += g * (lp.cylinder_mass * z1 + lp.piston_mass * z2);
    }
    Energy { kinetic, potential }
}

/// The mechanical power the actuators deliver, sum tau_i d_i' (W).
pub fn actuator_power(tau: &[f64; LIMBS], d_dot: &[f64; LIMBS]) -> f64 {
    tau.iter().zip(d_dot).map(|(t, v)| t * v).sum()
}
