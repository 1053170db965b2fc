//! Poses as [`glam`] types and back (cargo feature `glam`, off by default).
//!
//! sgp's pose is `x = [x_P, y_P, z_P (m), phi_x, phi_y, phi_z (rad)]`
//! ([`Sample::x`](crate::Sample)): the position of the platform's reference
//! point and roll-pitch-yaw angles with A_P = Rz(phi_z) Ry(phi_y) Rx(phi_x)
//! ([`rotation`](crate::rotation)), platform frame to world frame. Here it is
//! a [`DVec3`] and a unit [`DQuat`] rotating platform-frame vectors into the
//! world frame (`q * v == A_P v`).
//!
//! From a quaternion back to angles ([`quat_to_rpy`], [`pose_from_glam`]):
//! - `q` and `-q` are the same rotation and give bit-for-bit the same angles
//!   (only products of two components are used); `q` need not be normalised.
//! - Away from pitch +-90 deg the angles are unique with phi_y in
//!   (-pi/2, pi/2) and phi_x, phi_z in [-pi, pi].
//! - Within [`MIN_PITCH_MARGIN`] (1e-3 rad) of pitch +-90 deg, the margin
//!   within which the solver refuses a pose ([`Status::PitchSingular`]: the
//!   roll-pitch-yaw rates are singular), the result is
//!   `Err(`[`PitchSingular`]`)`. It still carries angles, by a documented
//!   choice: phi_x = 0 (the roll is folded into the yaw; at +-90 deg only
//!   phi_z - phi_x, or phi_z + phi_x, is defined), phi_y the pitch. Exactly at
//!   +-90 deg they are the rotation of `q`; inside the margin they differ from
//!   it by less than the margin.

use glam::{DMat3, DQuat, DVec3};

use crate::status::{Status, MIN_PITCH_MARGIN, SIN_MIN_PITCH_MARGIN};

/// A rotation within [`MIN_PITCH_MARGIN`] of pitch +-90 deg: its roll-pitch-yaw
/// angles are not unique (and the solver refuses the pose).
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("pitch {} rad is within {MIN_PITCH_MARGIN} rad of +-90 deg: roll and yaw are not unique (chosen: phi_x = 0)", .phi[1])]
pub struct PitchSingular {
    /// The chosen angles [phi_x = 0, phi_y, phi_z] (rad), see the module documentation.
    pub phi: [f64; 3],
}

impl PitchSingular {
    /// The solver's status for such a pose: [`Status::PitchSingular`].
    pub fn status(&self) -> Status {
        Status::PitchSingular
    }
}

/// A pose at pitch +-90 deg (within the margin), as [`pose_from_glam`] reports it.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("{reason}")]
pub struct PosePitchSingular {
    /// The pose with the chosen angles (phi_x = 0).
    pub x: [f64; 6],
    /// Why.
    pub reason: PitchSingular,
}

/// The unit quaternion of A_P = Rz(phi_z) Ry(phi_y) Rx(phi_x), `phi` = [phi_x, phi_y, phi_z] (rad).
pub fn rpy_to_quat(phi: [f64; 3]) -> DQuat {
    DQuat::from_rotation_z(phi[2]) * DQuat::from_rotation_y(phi[1]) * DQuat::from_rotation_x(phi[0])
}

/// A_P = Rz(phi_z) Ry(phi_y) Rx(phi_x) as a glam matrix.
pub fn rpy_to_mat3(phi: [f64; 3]) -> DMat3 {
    DMat3::from_quat(rpy_to_quat(phi))
}

/// The roll-pitch-yaw angles [phi_x, phi_y, phi_z] (rad) of the rotation `q`;
/// `Err` within [`MIN_PITCH_MARGIN`] of pitch +-90 deg (module documentation).
pub fn quat_to_rpy(q: DQuat) -> Result<[f64; 3], PitchSingular> {
    // The entries of A_P that the angles need, from the normalised q: every
    // term a product of two components, so q and -q give the same bits.
    let n = q.length_squared();
    let (w, x, y, z) = (q.w, q.x, q.y, q.z);
    let s = 2.0 / n;
    let r00 = 1.0 - s * (y * y + z * z);
    let r10 = s * (x * y + w * z);
    let r20 = s * (x * z - w * y);
    let r21 = s * (y * z + w * x);
    let r22 = 1.0 - s * (x * x + y * y);
    // A_P = [cz cy, ., .; sz cy, ., .; -sy, cy sx, cy cx].
    let cy = r00.hypot(r10);
    let pitch = (-r20).atan2(cy);
    // |pitch - (+-90 deg)| < margin  <=>  |cos(pitch)| < sin(margin), as the solver checks.
    if cy < SIN_MIN_PITCH_MARGIN {
        // phi_x = 0: A_P = Rz(phi_z) Ry(pitch), whose second column is
        // [-sin phi_z, cos phi_z, 0].
        let r01 = s * (x * y - w * z);
        let r11 = 1.0 - s * (x * x + z * z);
        return Err(PitchSingular { phi: [0.0, pitch, (-r01).atan2(r11)] });
    }
    Ok([r21.atan2(r22), pitch, r10.atan2(r00)])
}

/// The pose `x` as (position, orientation).
pub fn pose_to_glam(x: &[f64; 6]) -> (DVec3, DQuat) {
    (DVec3::new(x[0], x[1], x[2]), rpy_to_quat([x[3], x[4], x[5]]))
}

/// The pose `x` of a position and an orientation; `Err` (with the chosen
/// angles) within [`MIN_PITCH_MARGIN`] of pitch +-90 deg.
pub fn pose_from_glam(position: DVec3, orientation: DQuat) -> Result<[f64; 6], PosePitchSingular> {
    let pose = |phi: [f64; 3]| [position.x, position.y, position.z, phi[0], phi[1], phi[2]];
    quat_to_rpy(orientation).map(pose).map_err(|reason| PosePitchSingular { x: pose(reason.phi), reason })
}

#[cfg(test)]
mod tests {
    use std::f64::consts::{FRAC_PI_2, PI};

    use nalgebra::Vector3;
    use proptest::prelude::*;

    use super::*;
    use crate::rotation::rpy_matrix;

    /// Largest entry difference between glam's and nalgebra's matrix.
    fn matrix_gap(g: DMat3, n: &nalgebra::Matrix3<f64>) -> f64 {
        let cols = g.to_cols_array_2d(); // cols[c][r]
        (0..3)
            .flat_map(|r| (0..3).map(move |c| (r, c)))
            .map(|(r, c)| (cols[c][r] - n[(r, c)]).abs())
            .fold(0.0, f64::max)
    }

    /// The angle of the rotation taking `a` to `b` (rad), sign-blind.
    fn rotation_gap(a: DQuat, b: DQuat) -> f64 {
        // atan2, not acos of the dot product: accurate for tiny angles.
        let d = a.normalize().conjugate() * b.normalize();
        2.0 * d.xyz().length().atan2(d.w.abs())
    }

    /// |a - b| modulo 2 pi.
    fn angle_gap(a: f64, b: f64) -> f64 {
        let d = (a - b).rem_euclid(2.0 * PI);
        d.min(2.0 * PI - d)
    }

    fn angles() -> impl Strategy<Value = [f64; 3]> {
        // Pitch kept 2 margins away from +-90 deg: there the angles are unique.
        let m = 2.0 * MIN_PITCH_MARGIN;
        (-PI..PI, (-FRAC_PI_2 + m)..(FRAC_PI_2 - m), -PI..PI).prop_map(|(x, y, z)| [x, y, z])
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]

        #[test]
        fn angles_round_trip(phi in angles()) {
            let back = quat_to_rpy(rpy_to_quat(phi)).unwrap();
            // cos(pitch) >= sin(2e-3) ~ 2e-3: the roll and yaw come back to
            // about 1e-16 / 2e-3.
            for k in 0..3 {
                prop_assert!(angle_gap(back[k], phi[k]) < 1e-12, "{phi:?} -> {back:?}");
            }
        }

        #[test]
        fn the_matrix_is_the_solver_a_p(phi in angles()) {
            let n = rpy_matrix(&Vector3::new(phi[0], phi[1], phi[2]));
            let gap = matrix_gap(rpy_to_mat3(phi), &n);
            prop_assert!(gap < 8.0 * f64::EPSILON, "{phi:?}: {gap:e}");
            // and q rotates vectors as A_P does
            let v = DVec3::new(0.3, -1.2, 0.7);
            let w = n * Vector3::new(v.x, v.y, v.z);
            // A quaternion rotation rounds a few times per component: 16 ulps of |v|.
            let off = (rpy_to_quat(phi) * v - DVec3::new(w.x, w.y, w.z)).abs().max_element();
            prop_assert!(off < 16.0 * f64::EPSILON * v.length(), "{phi:?}: {off:e}");
        }

        #[test]
        fn any_quaternion_round_trips_and_its_negation_gives_the_same_angles(
            c in prop::array::uniform4(-1.0f64..1.0),
            scale in 0.1f64..10.0,
        ) {
            let q = DQuat::from_xyzw(c[0], c[1], c[2], c[3]);
            prop_assume!(q.length() > 1e-3);
            let q = q * scale; // not normalised: the same rotation
            let (a, b) = (quat_to_rpy(q), quat_to_rpy(-q));
            prop_assert_eq!(a.map(|p| p.map(f64::to_bits)), b.map(|p| p.map(f64::to_bits)));
            let phi = match a { Ok(phi) => phi, Err(e) => e.phi };
            let tol = if a.is_ok() { 1e-12 } else { 2.0 * MIN_PITCH_MARGIN };
            prop_assert!(rotation_gap(rpy_to_quat(phi), q) < tol, "{q:?} -> {phi:?}");
        }
    }

    #[test]
    fn at_pitch_plus_minus_90_deg_roll_is_folded_into_yaw() {
        for pitch in [FRAC_PI_2, -FRAC_PI_2] {
            for (roll, yaw) in [(0.0, 0.0), (0.4, 1.1), (-2.5, 0.3), (3.0, -3.0)] {
                let q = rpy_to_quat([roll, pitch, yaw]);
                let e = quat_to_rpy(q).unwrap_err();
                assert_eq!(e.status(), Status::PitchSingular);
                assert_eq!(e.phi[0], 0.0);
                assert!((e.phi[1] - pitch).abs() < 1e-7, "{e:?}");
                // only yaw - roll (pitch +90) or yaw + roll (pitch -90) is defined
                let folded = if pitch > 0.0 { yaw - roll } else { yaw + roll };
                assert!(angle_gap(e.phi[2], folded) < 1e-12, "{roll} {yaw}: {e:?}");
                assert!(rotation_gap(rpy_to_quat(e.phi), q) < 1e-12);
                assert!(e.to_string().contains("within 0.001 rad of +-90 deg"), "{e}");
            }
        }
    }

    #[test]
    fn the_threshold_is_the_solvers() {
        // Inside the margin: refused, as the solver refuses the pose.
        for inside in [0.0, 0.5e-3, 0.999e-3] {
            for pitch in [FRAC_PI_2 - inside, -FRAC_PI_2 + inside] {
                let q = rpy_to_quat([0.7, pitch, -0.4]);
                let e = quat_to_rpy(q).unwrap_err();
                assert!(rotation_gap(rpy_to_quat(e.phi), q) < MIN_PITCH_MARGIN, "{pitch}: {e:?}");
                let s = crate::Sample { t: 0.0, x: [0.0, 0.0, 1.0, 0.7, pitch, -0.4], xd: [0.0; 6], xdd: [0.0; 6] };
                let mut m = crate::workspace::PlatformMotion::default();
                assert!(crate::kinematics::platform_motion(&s, &mut m).is_err(), "{pitch}");
            }
        }
        // Just outside: unique angles, which the solver accepts.
        for pitch in [FRAC_PI_2 - 1.001e-3, -FRAC_PI_2 + 1.001e-3] {
            let phi = quat_to_rpy(rpy_to_quat([0.7, pitch, -0.4])).unwrap();
            assert!((phi[0] - 0.7).abs() < 1e-10 && (phi[1] - pitch).abs() < 1e-12 && (phi[2] + 0.4).abs() < 1e-10);
        }
    }

    #[test]
    fn poses_round_trip() {
        let x = [0.1, -0.2, 1.05, 0.05, -0.1, 0.3];
        let (p, q) = pose_to_glam(&x);
        assert_eq!(p, DVec3::new(0.1, -0.2, 1.05));
        let back = pose_from_glam(p, q).unwrap();
        assert!(back.iter().zip(x).all(|(a, b)| (a - b).abs() < 1e-15), "{back:?}");
        let locked = pose_from_glam(p, rpy_to_quat([0.2, FRAC_PI_2, 0.5])).unwrap_err();
        assert_eq!(&locked.x[..3], &x[..3]);
        assert_eq!(locked.x[3], 0.0);
        assert_eq!(locked.reason.status(), Status::PitchSingular);
    }
}
