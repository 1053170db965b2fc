//! Why a sample has no answer: the status of every solve, with the named
//! thresholds that decide it. A sample that fails gets one of these, never NaN.
//!
//! The numeric codes are part of the wire protocol (`docs/wire.md`): never
//! renumber, only append.

/// A limb shorter than this (m) counts as zero length (B_i on top of A_i).
pub const MIN_LIMB_LENGTH: f64 = 1e-9;

/// A limb within this angle (rad) of the vertical has no defined azimuth phi_i
/// (the universal joint's gimbal lock): its rates blow up as 1/sin(theta_i).
/// 1e-3 rad = 0.057 deg.
pub const MIN_LIMB_TILT: f64 = 1e-3;

/// Pitch within this angle (rad) of +-90 deg makes the roll-pitch-yaw rates
/// singular (det Q = cos(phi_y)). 1e-3 rad = 0.057 deg.
pub const MIN_PITCH_MARGIN: f64 = 1e-3;

/// sin([`MIN_LIMB_TILT`]), the threshold on sin(theta_i) (checked by a test).
pub const SIN_MIN_LIMB_TILT: f64 = 9.999998333333417e-4;

/// sin([`MIN_PITCH_MARGIN`]), the threshold on |cos(phi_y)| (checked by a test).
pub const SIN_MIN_PITCH_MARGIN: f64 = 9.999998333333417e-4;

/// Largest accepted 1-norm condition number of the platform's 6x6 system
/// (moment rows divided by the platform radius, so that it does not depend on
/// units). Past it, rounding alone could move the answers by more than 1e-10
/// relative, and the pose is at, or next to, a singularity of the mechanism.
pub const MAX_CONDITION: f64 = 1e6;

/// Declares [`Status`] from one table: each status's doc, wire code and
/// name (CSV output, reports) side by side; [`Status::ALL`] and
/// [`Status::name`] are made from it.
macro_rules! statuses {
    ($($(#[$doc:meta])+ $status:ident = $code:literal, $name:literal;)+) => {
        /// Status codes, one per kind of failure. `Ok` is 0. The values are stable
        /// (wire protocol).
        #[repr(u32)]
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub enum Status {
            $($(#[$doc])+ $status = $code,)+
        }

        impl Status {
            /// Every status, in code order.
            pub const ALL: [Status; [$($code),+].len()] = [$(Status::$status),+];

            /// The name used in CSV output and reports (`ok`, `non_finite_input`, ...).
            pub fn name(self) -> &'static str {
                match self {
                    $(Status::$status => $name,)+
                }
            }
        }
    };
}

statuses! {
    /// Solved: tau and lambda are valid.
    Ok = 0, "ok";
    /// An input number (t, x, x' or x'') is NaN or infinite.
    NonFiniteInput = 1, "non_finite_input";
    /// A limb length is (close to) zero: d_i <= [`MIN_LIMB_LENGTH`].
    LimbTooShort = 2, "limb_too_short";
    /// A limb length lies outside the platform's stroke [d_min, d_max].
    OutOfStroke = 3, "out_of_stroke";
    /// A limb is within [`MIN_LIMB_TILT`] of the vertical.
    LimbVertical = 4, "limb_vertical";
    /// The platform's 6x6 system is singular or its condition number exceeds [`MAX_CONDITION`].
    SingularPose = 5, "singular_pose";
    /// Pitch within [`MIN_PITCH_MARGIN`] of +-90 deg.
    PitchSingular = 6, "pitch_singular";
    /// The inputs were finite but so large that a result overflowed.
    NonFiniteResult = 7, "non_finite_result";
    /// Wire protocol only: the request sets flag bits or reserved fields
    /// this protocol version does not define. Nothing was solved.
    BadRequest = 8, "bad_request";
    /// Forward kinematics: Newton did not reach the lengths (they may
    /// belong to no pose).
    NotConverged = 9, "not_converged";
    /// Forward kinematics: the Jacobian was singular or too badly
    /// conditioned on the way or at the answer.
    SingularJacobian = 10, "singular_jacobian";
    /// Forward kinematics: converged to another assembly mode than its start.
    AssemblyMode = 11, "assembly_mode";
    /// Forward dynamics: the actuator-space mass matrix is singular or too
    /// badly conditioned.
    SingularMass = 12, "singular_mass";
    /// Motion cueing: the platform has no neutral pose (neither `[cueing]
    /// neutral` nor `[home] pose`); nothing is cued.
    NoNeutral = 13, "no_neutral";
    /// Motion cueing (sgp algorithm): the neutral pose at rest breaks the
    /// stroke or a limit with the governor's margin; nothing is cued.
    NeutralInadmissible = 14, "neutral_inadmissible";
    /// Motion cueing: the sample's t is not the previous sample's plus the
    /// cueing time step (within its 1e-6 relative tolerance); not cued.
    BadTimeStep = 15, "bad_time_step";
}

impl Status {
    /// The wire code.
    pub fn code(self) -> u32 {
        self as u32
    }

    /// The status for a wire code, if it is one this build knows.
    pub fn from_code(code: u32) -> Option<Status> {
        Self::ALL.get(code as usize).copied()
    }

    /// The status whose [`Status::name`] is `name`.
    pub fn from_name(name: &str) -> Option<Status> {
        Self::ALL.iter().copied().find(|s| s.name() == name)
    }
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Why one sample could not be solved, with the detail that locates it.
/// `Copy` and allocation-free: it is produced on the real-time path.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum SolveError {
    /// An input number is NaN or infinite.
    #[error("input {field} is not finite")]
    NonFiniteInput {
        /// Which input: `t`, `x[k]`, `xd[k]` or `xdd[k]`.
        field: InputField,
    },
    /// Limb `limb` (1-based) has (close to) zero length.
    #[error("limb {limb} has length {length} m (<= {MIN_LIMB_LENGTH} m)")]
    LimbTooShort {
        /// 1-based limb number.
        limb: u8,
        /// Its length (m).
        length: f64,
    },
    /// Limb `limb` is outside the stroke.
    #[error("limb {limb} has length {length} m, outside the stroke [{min}, {max}] m")]
    OutOfStroke {
        /// 1-based limb number.
        limb: u8,
        /// Its length (m).
        length: f64,
        /// d_min (m).
        min: f64,
        /// d_max (m).
        max: f64,
    },
    /// Limb `limb` is (nearly) vertical.
    #[error("limb {limb} is {tilt} rad from the vertical (< {MIN_LIMB_TILT} rad): its azimuth is undefined")]
    LimbVertical {
        /// 1-based limb number.
        limb: u8,
        /// Its angle from the vertical, theta_i (rad).
        tilt: f64,
    },
    /// The platform's 6x6 system is singular or badly conditioned.
    #[error("the pose is singular: condition number {condition:e} (> {MAX_CONDITION:e})")]
    SingularPose {
        /// The 1-norm condition number (infinite when exactly singular).
        condition: f64,
    },
    /// Pitch at +-90 deg.
    #[error("pitch {pitch} rad is within {MIN_PITCH_MARGIN} rad of +-90 deg (roll-pitch-yaw singular)")]
    PitchSingular {
        /// phi_y (rad).
        pitch: f64,
    },
    /// A result overflowed.
    #[error("a result is not finite (inputs too large)")]
    NonFiniteResult,
}

impl SolveError {
    /// The status code of this failure.
    pub fn status(&self) -> Status {
        match self {
            SolveError::NonFiniteInput { .. } => Status::NonFiniteInput,
            SolveError::LimbTooShort { .. } => Status::LimbTooShort,
            SolveError::OutOfStroke { .. } => Status::OutOfStroke,
            SolveError::LimbVertical { .. } => Status::LimbVertical,
            SolveError::SingularPose { .. } => Status::SingularPose,
            SolveError::PitchSingular { .. } => Status::PitchSingular,
            SolveError::NonFiniteResult => Status::NonFiniteResult,
        }
    }

    /// The condition estimate this failure carries (NaN when none was computed).
    pub fn condition(&self) -> f64 {
        match self {
            SolveError::SingularPose { condition } => *condition,
            _ => f64::NAN,
        }
    }
}

/// Names one input number of a sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InputField {
    /// The sample time.
    T,
    /// Pose x[k]: 0..3 position (m), 3..6 RPY angles (rad).
    X(u8),
    /// Velocity x'[k].
    Xd(u8),
    /// Acceleration x''[k].
    Xdd(u8),
}

impl std::fmt::Display for InputField {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            InputField::T => write!(f, "t"),
            InputField::X(k) => write!(f, "x[{k}]"),
            InputField::Xd(k) => write!(f, "xd[{k}]"),
            InputField::Xdd(k) => write!(f, "xdd[{k}]"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn precomputed_sines_match_their_angles() {
        assert_eq!(SIN_MIN_LIMB_TILT, MIN_LIMB_TILT.sin());
        assert_eq!(SIN_MIN_PITCH_MARGIN, MIN_PITCH_MARGIN.sin());
    }

    #[test]
    fn codes_are_dense_and_round_trip() {
        for (i, s) in Status::ALL.iter().enumerate() {
            assert_eq!(s.code() as usize, i);
            assert_eq!(Status::from_code(s.code()), Some(*s));
            assert_eq!(Status::from_name(s.name()), Some(*s));
        }
        assert_eq!(Status::from_code(Status::ALL.len() as u32), None);
    }
}
