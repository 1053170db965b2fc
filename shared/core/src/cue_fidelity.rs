//! What a platform motion delivers to the driver, and how well: the
//! specific force and angular velocity at the head point ([`delivered`]),
//! and the fidelity metric of `docs/cueing.md` section 6 ([`fidelity`]:
//! RMSE, correlation, yaw-rate error, phase lag). Re-exported by
//! [`crate::cueing`].

use nalgebra::Vector3;

use crate::maneuver::VehicleSample;
use crate::rotation::RpyTrig;
use crate::trajectory::Sample;

/// The platform's specific force and angular velocity at the head, as the
/// driver feels them (platform frame).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Delivered {
    /// f_d = A_P^T (a_head + g e_z) (m/s^2).
    pub f: [f64; 3],
    /// omega^(P) = Q(phi) phi' (rad/s).
    pub omega: [f64; 3],
}

/// The specific force and angular velocity delivered at `head` (platform
/// frame, m) by the platform motion `s` under gravity `g`:
/// f_d = A_P^T (x_P'' + g e_z) + alpha^(P) x r + omega^(P) x (omega^(P) x r),
/// the platform-frame form of A_P^T (a_head + g e_z).
pub fn delivered(g: f64, head: &[f64; 3], s: &Sample) -> Delivered {
    let trig = RpyTrig::new(&Vector3::new(s.x[3], s.x[4], s.x[5]));
    let rot = trig.matrix();
    let dphi = Vector3::new(s.xd[3], s.xd[4], s.xd[5]);
    let ddphi = Vector3::new(s.xdd[3], s.xdd[4], s.xdd[5]);
    let q = trig.rate_matrix();
    let omega = q * dphi;
    let alpha = q * ddphi + trig.rate_matrix_dot(&dphi) * dphi;
    let r = Vector3::from(*head);
    let a = Vector3::new(s.xdd[0], s.xdd[1], s.xdd[2] + g);
    let f = rot.transpose() * a + alpha.cross(&r) + omega.cross(&omega.cross(&r));
    Delivered { f: f.into(), omega: omega.into() }
}

/// The fidelity metric of `docs/cueing.md`: delivered against vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fidelity {
    /// sqrt(mean over samples and the x, y axes of (f_d - f)^2) (m/s^2).
    pub rmse_xy: f64,
    /// Pearson correlation of f_d and f over the x and y series together
    /// (NaN when f has no variance there).
    pub correlation_xy: f64,
    /// RMS of omega_d,z - wz (rad/s).
    pub yaw_rate_rmse: f64,
    /// Phase lag (deg, > 0: f_d behind f) at [`LAG_FREQUENCIES`], from the
    /// cross spectrum of the mean-removed x and y series at that frequency
    /// (NaN when f has almost no content there).
    pub lag_deg: [f64; 2],
}

/// The frequencies (Hz) of [`Fidelity::lag_deg`].
pub const LAG_FREQUENCIES: [f64; 2] = [0.5, 1.0];

/// The fidelity of `delivered` against `vehicle` (same length, same times).
pub fn fidelity(vehicle: &[VehicleSample], delivered: &[Delivered]) -> Fidelity {
    let n = vehicle.len().min(delivered.len());
    let (vehicle, delivered) = (&vehicle[..n], &delivered[..n]);
    let mut sq = 0.0;
    let mut yaw = 0.0;
    for (v, d) in vehicle.iter().zip(delivered) {
        sq += (d.f[0] - v.f[0]).powi(2) + (d.f[1] - v.f[1]).powi(2);
        yaw += (d.omega[2] - v.w[2]).powi(2);
    }
    let nn = n as f64;
    let mean = |axis: usize, of_vehicle: bool| -> f64 {
        let sum: f64 = vehicle.iter().zip(delivered).map(|(v, d)| if of_vehicle { v.f[axis] } else { d.f[axis] }).sum();
        sum / nn
    };
    let means = [[mean(0, true), mean(1, true)], [mean(0, false), mean(1, false)]];
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (v, d) in vehicle.iter().zip(delivered) {
        for a in 0..2 {
            let (x, y) = (v.f[a] - means[0][a], d.f[a] - means[1][a]);
            sxy += x * y;
            sxx += x * x;
            syy += y * y;
        }
    }
    let correlation = if sxx > 1e-12 * nn && syy > 0.0 { sxy / (sxx * syy).sqrt() } else { f64::NAN };
    let lag_deg = LAG_FREQUENCIES.map(|hz| {
        let w = 2.0 * std::f64::consts::PI * hz;
        // Sum over axes of Y_a conj(X_a), X_a = sum_k x_a(t_k) e^{-i w t_k}.
        let (mut re, mut im, mut power) = (0.0, 0.0, 0.0);
        for a in 0..2 {
            let (mut xr, mut xi, mut yr, mut yi) = (0.0, 0.0, 0.0, 0.0);
            for (v, d) in vehicle.iter().zip(delivered) {
                let (s, c) = (w * v.t).sin_cos();
                let (x, y) = (v.f[a] - means[0][a], d.f[a] - means[1][a]);
                (xr, xi, yr, yi) = (xr + x * c, xi - x * s, yr + y * c, yi - y * s);
            }
            re += yr * xr + yi * xi;
            im += yi * xr - yr * xi;
            power += xr * xr + xi * xi;
        }
        // Content below 1e-3 (m/s^2)^2 per sample squared is no signal.
        if power < 1e-6 * nn * nn {
            f64::NAN
        } else {
            -im.atan2(re).to_degrees()
        }
    });
    Fidelity {
        rmse_xy: (sq / (2.0 * nn)).sqrt(),
        correlation_xy: correlation,
        yaw_rate_rmse: (yaw / nn).sqrt(),
        lag_deg,
    }
}
