//! The constant, validated model of a Stewart-Gough platform (Pinocchio's
//! "Model"): geometry, masses and inertias. Built once, never changed; every
//! algorithm takes it by shared reference.
//!
//! Conventions (see `../shared/paper/ERRATA.md`): world frame O with z up,
//! gravity along -z; platform orientation roll-pitch-yaw
//! A_P = Rz(phi_z) Ry(phi_y) Rx(phi_x); link 1 (cylinder) is hinged at the base
//! joint A_i with its centre of mass e1 from A_i, link 2 (piston) ends at the
//! platform joint B_i with its centre of mass e2 from B_i.

use nalgebra::{Matrix3, Vector3};

use crate::cueing::{Cueing, CueingSpec};
use crate::kinematics::inverse_kinematics;
use crate::lanes::Vec3Lanes;
use crate::limits::{Limits, LimitsSpec};
use crate::status::SolveError;
use crate::trajectory::Sample;
use crate::workspace::Workspace;

/// Number of limbs (and of actuators) of a Stewart-Gough platform.
pub const LIMBS: usize = 6;

/// Two joints closer than this (m) are taken as coincident.
pub const MIN_JOINT_SEPARATION: f64 = 1e-9;

/// Relative asymmetry of the platform inertia tolerated as rounding:
/// |I - I^T| <= this * max|I|.
pub const INERTIA_SYMMETRY_TOLERANCE: f64 = 1e-12;

/// Raw platform parameters, as read from a file or written in code. Plain
/// values, not yet checked: [`Platform::new`] validates them.
#[derive(Debug, Clone, PartialEq)]
pub struct PlatformSpec {
    /// A name for reports.
    pub name: String,
    /// Magnitude of gravity (m/s^2), acting along -z.
    pub gravity: f64,
    /// Mass of the moving platform (kg).
    pub platform_mass: f64,
    /// Inertia of the moving platform about its centre of mass, platform frame (kg m^2).
    pub platform_inertia: [[f64; 3]; 3],
    /// Mass of each cylinder, link 1 (kg).
    pub cylinder_mass: f64,
    /// e1: distance from the base joint A_i to the cylinder's centre of mass (m).
    pub cylinder_com: f64,
    /// Principal moments [Ix, Iy, Iz] of the cylinder about its centre of mass, limb frame (kg m^2).
    pub cylinder_inertia: [f64; 3],
    /// Mass of each piston, link 2 (kg).
    pub piston_mass: f64,
    /// e2: distance from the platform joint B_i to the piston's centre of mass (m).
    pub piston_com: f64,
    /// Principal moments [Ix, Iy, Iz] of the piston about its centre of mass, limb frame (kg m^2).
    pub piston_inertia: [f64; 3],
    /// Optional stroke [d_min, d_max] (m), the same for all six limbs.
    pub stroke: Option<[f64; 2]>,
    /// The base joints a_i, world frame (m). Must hold exactly six.
    pub base: Vec<[f64; 3]>,
    /// The platform joints b_i, platform frame, relative to the platform's centre of mass (m).
    /// Must hold exactly six.
    pub platform: Vec<[f64; 3]>,
    /// Optional home pose [x, y, z (m), phi_x, phi_y, phi_z (rad)]: where
    /// forward kinematics starts from cold instead of its derived default.
    /// It must be a pose the inverse kinematics accepts.
    pub home: Option<[f64; 6]>,
    /// Optional payload (kg, >= 0) at the platform's centre of mass: the
    /// what-if load that `sgp simulate`'s plant carries and its
    /// feed-forward does not know. No other answer depends on it.
    pub payload_mass: Option<f64>,
    /// Optional design limits (the file's `[limits]`, see [`crate::limits`]):
    /// they add warnings to solved samples, never change an answer.
    pub limits: Option<LimitsSpec>,
    /// Optional motion-cueing parameters (the file's `[cueing]`, see
    /// [`crate::cueing`]): only `sgp cue` and the `cue` request use them.
    pub cueing: Option<CueingSpec>,
}

/// Why a [`PlatformSpec`] is not a valid model. Each names the offending key
/// by its TOML path (see [`InvalidPlatform::key`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InvalidPlatform {
    /// A number is NaN or infinite.
    #[error("`{key}` is not a finite number")]
    NonFinite {
        /// TOML path of the value, e.g. `joints.base[2][1]`.
        key: String,
    },
    /// A joint list does not hold exactly six joints.
    #[error("`{key}` must list exactly 6 joints, found {found}")]
    JointCount {
        /// `joints.base` or `joints.platform`.
        key: String,
        /// How many were given.
        found: usize,
    },
    /// A mass is zero or negative.
    #[error("`{key}` must be > 0 kg, found {value}")]
    NonPositiveMass {
        /// The mass key.
        key: String,
        /// The value given (kg).
        value: f64,
    },
    /// The platform inertia is not symmetric.
    #[error("`{key}` is not symmetric (entries [{row}][{col}] and [{col}][{row}] differ)")]
    InertiaNotSymmetric {
        /// `platform.inertia`.
        key: String,
        /// Row of the first asymmetric pair.
        row: usize,
        /// Column of the first asymmetric pair.
        col: usize,
    },
    /// The platform inertia is not positive definite.
    #[error("`{key}` is not positive definite")]
    InertiaNotPositiveDefinite {
        /// `platform.inertia`.
        key: String,
    },
    /// A limb link's principal moment is negative.
    #[error("`{key}` must be >= 0 kg m^2, found {value}")]
    NegativeMoment {
        /// e.g. `limb.cylinder_inertia[1]`.
        key: String,
        /// The value given (kg m^2).
        value: f64,
    },
    /// e1 or e2 is negative.
    #[error("`{key}` must be >= 0 m, found {value}")]
    NegativeOffset {
        /// `limb.cylinder_com` or `limb.piston_com`.
        key: String,
        /// The value given (m).
        value: f64,
    },
    /// Gravity is negative (it is a magnitude, acting along -z).
    #[error("`{key}` is the magnitude of gravity (acting along -z) and must be >= 0, found {value}")]
    NegativeGravity {
        /// `gravity`.
        key: String,
        /// The value given (m/s^2).
        value: f64,
    },
    /// Two joints of one list coincide.
    #[error("`{key}`: joints {first} and {second} (1-based) coincide (closer than {MIN_JOINT_SEPARATION:e} m)")]
    CoincidentJoints {
        /// The second joint of the pair, e.g. `joints.platform[1]` (0-based index).
        key: String,
        /// 1-based index of the first joint.
        first: usize,
        /// 1-based index of the second joint.
        second: usize,
    },
    /// The payload mass is negative.
    #[error("`{key}` must be >= 0 kg, found {value}")]
    NegativePayload {
        /// `payload.mass`.
        key: String,
        /// The value given (kg).
        value: f64,
    },
    /// The home pose is not a pose of this platform: the inverse
    /// kinematics gives it a status (a limb too short, out of stroke or
    /// vertical, pitch at +-90 deg).
    #[error("`{key}` is not a reachable pose: {reason}")]
    UnreachableHome {
        /// `home.pose`.
        key: String,
        /// The inverse kinematics' status at the home pose.
        reason: SolveError,
    },
    /// The stroke is not 0 < d_min < d_max.
    #[error("`{key}` must satisfy 0 < d_min < d_max, found [{min}, {max}]")]
    BadStroke {
        /// `limb.stroke`.
        key: String,
        /// d_min given (m).
        min: f64,
        /// d_max given (m).
        max: f64,
    },
    /// A `[limits]` value is out of its range (see [`crate::limits::LimitsSpec`]).
    #[error("`{key}` must be {rule}, found {found}")]
    BadLimit {
        /// e.g. `limits.speed_max`.
        key: String,
        /// The value given, as text.
        found: String,
        /// What it must be.
        rule: &'static str,
    },
    /// A `[cueing]` value is out of its range (see [`crate::cueing::CueingSpec`]).
    #[error("`{key}` must be {rule}, found {found}")]
    BadCueing {
        /// e.g. `cueing.tilt_max`.
        key: String,
        /// The value given, as text.
        found: String,
        /// What it must be.
        rule: &'static str,
    },
    /// The cueing's neutral pose is not a pose of this platform.
    #[error("`{key}` is not a reachable pose: {reason}")]
    UnreachableNeutral {
        /// `cueing.neutral`.
        key: String,
        /// The inverse kinematics' status at the neutral pose.
        reason: SolveError,
    },
}

impl InvalidPlatform {
    /// The TOML path of the offending value.
    pub fn key(&self) -> &str {
        match self {
            Self::NonFinite { key }
            | Self::JointCount { key, .. }
            | Self::NonPositiveMass { key, .. }
            | Self::InertiaNotSymmetric { key, .. }
            | Self::InertiaNotPositiveDefinite { key }
            | Self::NegativeMoment { key, .. }
            | Self::NegativeOffset { key, .. }
            | Self::NegativeGravity { key, .. }
            | Self::CoincidentJoints { key, .. }
            | Self::NegativePayload { key, .. }
            | Self::UnreachableHome { key, .. }
            | Self::BadStroke { key, .. }
            | Self::BadLimit { key, .. }
            | Self::BadCueing { key, .. }
            | Self::UnreachableNeutral { key, .. } => key,
        }
    }
}

/// Parameters shared by the six limbs.
#[derive(Debug, Clone, PartialEq)]
pub struct LimbParams {
    /// m1 (kg).
    pub cylinder_mass: f64,
    /// e1 (m).
    pub cylinder_com: f64,
    /// [Ix1, Iy1, Iz1] (kg m^2).
    pub cylinder_inertia: Vector3<f64>,
    /// m2 (kg).
    pub piston_mass: f64,
    /// e2 (m).
    pub piston_com: f64,
    /// [Ix2, Iy2, Iz2] (kg m^2).
    pub piston_inertia: Vector3<f64>,
}

/// Admissible limb lengths (m), the same for all limbs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stroke {
    /// Shortest admissible length d_min (m).
    pub min: f64,
    /// Longest admissible length d_max (m).
    pub max: f64,
}

/// A validated Stewart-Gough platform model. Construct with [`Platform::new`],
/// [`Platform::preset`] or the loaders in [`crate::platform_file`].
#[derive(Debug, Clone, PartialEq)]
pub struct Platform {
    name: String,
    gravity: f64,
    mass: f64,
    inertia: Matrix3<f64>,
    limb: LimbParams,
    stroke: Option<Stroke>,
    base: [Vector3<f64>; LIMBS],
    joints: [Vector3<f64>; LIMBS],
    /// The home pose (m, rad), if the spec gives one.
    home: Option<[f64; 6]>,
    /// The what-if payload (kg), 0 without one.
    payload_mass: f64,
    /// The design limits, if the spec gives them.
    limits: Option<Limits>,
    /// The cueing parameters (every default without `[cueing]`).
    cueing: Cueing,
    /// The `[cueing]` table as given, for [`Platform::spec`].
    cueing_spec: Option<CueingSpec>,
    /// max_i |b_i| (m): the length that makes the platform's moment rows
    /// comparable to its force rows in the condition estimate.
    radius: f64,
    /// Constants of the limb equations, derived once.
    pub(crate) limb_terms: LimbTerms,
    /// `base` by lane, for the solver.
    pub(crate) base_lanes: Vec3Lanes,
    /// `joints` by lane, for the solver.
    pub(crate) joint_lanes: Vec3Lanes,
}

/// The constant parts of the limb equations (2.16)-(2.21), derived once from
/// [`LimbParams`] and gravity so that the solver does not recompute them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct LimbTerms {
    /// Ix1 + Ix2 + m1 e1^2 (kg m^2).
    pub kx0: f64,
    /// Iy1 + Iy2 + m1 e1^2 (kg m^2).
    pub ky0: f64,
    /// Iz1 + Iz2 (kg m^2).
    pub iz: f64,
    /// m2 (kg).
    pub m2: f64,
    /// e2 (m).
    pub e2: f64,
    /// m1 e1 g (N m).
    pub m1e1g: f64,
    /// m2 g (N).
    pub m2g: f64,
}

impl LimbTerms {
    fn new(l: &LimbParams, g: f64) -> Self {
        let m1e1e1 = l.cylinder_mass * l.cylinder_com * l.cylinder_com;
        Self {
            kx0: l.cylinder_inertia.x + l.piston_inertia.x + m1e1e1,
            ky0: l.cylinder_inertia.y + l.piston_inertia.y + m1e1e1,
            iz: l.cylinder_inertia.z + l.piston_inertia.z,
            m2: l.piston_mass,
            e2: l.piston_com,
            m1e1g: l.cylinder_mass * l.cylinder_com * g,
            m2g: l.piston_mass * g,
        }
    }
}

fn check_finite(key: impl FnOnce() -> String, v: f64) -> Result<f64, InvalidPlatform> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(InvalidPlatform::NonFinite { key: key() })
    }
}

fn check_mass(key: &str, v: f64) -> Result<f64, InvalidPlatform> {
    check_finite(|| key.to_string(), v)?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err(InvalidPlatform::NonPositiveMass { key: key.to_string(), value: v })
    }
}

fn check_offset(key: &str, v: f64) -> Result<f64, InvalidPlatform> {
    check_finite(|| key.to_string(), v)?;
    if v >= 0.0 {
        Ok(v)
    } else {
        Err(InvalidPlatform::NegativeOffset { key: key.to_string(), value: v })
    }
}

fn check_moments(key: &str, m: [f64; 3]) -> Result<Vector3<f64>, InvalidPlatform> {
    for (k, &v) in m.iter().enumerate() {
        check_finite(|| format!("{key}[{k}]"), v)?;
        if v < 0.0 {
            return Err(InvalidPlatform::NegativeMoment { key: format!("{key}[{k}]"), value: v });
        }
    }
    Ok(Vector3::from(m))
}

fn check_joints(key: &str, joints: &[[f64; 3]]) -> Result<[Vector3<f64>; LIMBS], InvalidPlatform> {
    if joints.len() != LIMBS {
        return Err(InvalidPlatform::JointCount { key: key.to_string(), found: joints.len() });
    }
    let mut out = [Vector3::zeros(); LIMBS];
    for (i, j) in joints.iter().enumerate() {
        for (k, &v) in j.iter().enumerate() {
            check_finite(|| format!("{key}[{i}][{k}]"), v)?;
        }
        out[i] = Vector3::from(*j);
    }
    for i in 0..LIMBS {
        for j in i + 1..LIMBS {
            if (out[i] - out[j]).norm() < MIN_JOINT_SEPARATION {
                return Err(InvalidPlatform::CoincidentJoints {
                    key: format!("{key}[{j}]"),
                    first: i + 1,
                    second: j + 1,
                });
            }
        }
    }
    Ok(out)
}

fn check_inertia(key: &str, m: [[f64; 3]; 3]) -> Result<Matrix3<f64>, InvalidPlatform> {
    let mut scale: f64 = 0.0;
    for (r, row) in m.iter().enumerate() {
        for (c, &v) in row.iter().enumerate() {
            check_finite(|| format!("{key}[{r}][{c}]"), v)?;
            scale = scale.max(v.abs());
        }
    }
    for (r, c) in [(0, 1), (0, 2), (1, 2)] {
        if (m[r][c] - m[c][r]).abs() > INERTIA_SYMMETRY_TOLERANCE * scale {
            return Err(InvalidPlatform::InertiaNotSymmetric { key: key.to_string(), row: r, col: c });
        }
    }
    let inertia = Matrix3::from_fn(|r, c| 0.5 * (m[r][c] + m[c][r]));
    if inertia.cholesky().is_none() {
        return Err(InvalidPlatform::InertiaNotPositiveDefinite { key: key.to_string() });
    }
    Ok(inertia)
}

impl Platform {
    /// Validates `spec` and builds the model. Errors name the offending key.
    pub fn new(spec: &PlatformSpec) -> Result<Self, InvalidPlatform> {
        let gravity = check_finite(|| "gravity".into(), spec.gravity)?;
        if gravity < 0.0 {
            return Err(InvalidPlatform::NegativeGravity { key: "gravity".into(), value: gravity });
        }
        let mass = check_mass("platform.mass", spec.platform_mass)?;
        let inertia = check_inertia("platform.inertia", spec.platform_inertia)?;
        let limb = LimbParams {
            cylinder_mass: check_mass("limb.cylinder_mass", spec.cylinder_mass)?,
            cylinder_com: check_offset("limb.cylinder_com", spec.cylinder_com)?,
            cylinder_inertia: check_moments("limb.cylinder_inertia", spec.cylinder_inertia)?,
            piston_mass: check_mass("limb.piston_mass", spec.piston_mass)?,
            piston_com: check_offset("limb.piston_com", spec.piston_com)?,
            piston_inertia: check_moments("limb.piston_inertia", spec.piston_inertia)?,
        };
        let stroke = match spec.stroke {
            None => None,
            Some([min, max]) => {
                check_finite(|| "limb.stroke[0]".into(), min)?;
                check_finite(|| "limb.stroke[1]".into(), max)?;
                if !(min > 0.0 && min < max) {
                    return Err(InvalidPlatform::BadStroke { key: "limb.stroke".into(), min, max });
                }
                Some(Stroke { min, max })
            }
        };
        let base = check_joints("joints.base", &spec.base)?;
        let joints = check_joints("joints.platform", &spec.platform)?;
        let payload_mass = match spec.payload_mass {
            None => 0.0,
            Some(m) => {
                check_finite(|| "payload.mass".into(), m)?;
                if m < 0.0 {
                    return Err(InvalidPlatform::NegativePayload { key: "payload.mass".into(), value: m });
                }
                m
            }
        };
        if let Some(home) = &spec.home {
            for (k, &v) in home.iter().enumerate() {
                check_finite(|| format!("home.pose[{k}]"), v)?;
            }
        }
        let limits = spec.limits.as_ref().map(Limits::new).transpose()?;
        let cueing = Cueing::new(spec.cueing.as_ref(), spec.home)?;
        let radius = joints.iter().map(|b| b.norm()).fold(0.0, f64::max);
        let limb_terms = LimbTerms::new(&limb, gravity);
        let base_lanes = Vec3Lanes::from_fn(|i| base[i]);
        let joint_lanes = Vec3Lanes::from_fn(|i| joints[i]);
        let mut model = Self {
            name: spec.name.clone(),
            gravity,
            mass,
            inertia,
            limb,
            stroke,
            base,
            joints,
            home: None,
            payload_mass,
            limits,
            cueing,
            cueing_spec: spec.cueing.clone(),
            radius,
            limb_terms,
            base_lanes,
            joint_lanes,
        };
        if let Some(x) = spec.home {
            let at_home = Sample { t: 0.0, x, xd: [0.0; 6], xdd: [0.0; 6] };
            inverse_kinematics(&model, &mut Workspace::new(&model), &at_home)
                .map_err(|reason| InvalidPlatform::UnreachableHome { key: "home.pose".into(), reason })?;
            model.home = Some(x);
        }
        if let Some(x) = spec.cueing.as_ref().and_then(|c| c.neutral) {
            let at_neutral = Sample::at_rest(0.0, x);
            inverse_kinematics(&model, &mut Workspace::new(&model), &at_neutral)
                .map_err(|reason| InvalidPlatform::UnreachableNeutral { key: "cueing.neutral".into(), reason })?;
        }
        Ok(model)
    }

    /// A built-in platform by name (`tsai2000`), embedded in the binary.
    pub fn preset(name: &str) -> Option<Self> {
        crate::platform_file::preset(name)
    }

    /// Name for reports.
    pub fn name(&self) -> &str {
        &self.name
    }
    /// Magnitude of gravity (m/s^2), along -z.
    pub fn gravity(&self) -> f64 {
        self.gravity
    }
    /// Platform mass m_P (kg).
    pub fn mass(&self) -> f64 {
        self.mass
    }
    /// Platform inertia I_P about its centre of mass, platform frame (kg m^2).
    pub fn inertia(&self) -> &Matrix3<f64> {
        &self.inertia
    }
    /// Limb parameters (the same for all six limbs).
    pub fn limb(&self) -> &LimbParams {
        &self.limb
    }
    /// Optional stroke of the limbs.
    pub fn stroke(&self) -> Option<Stroke> {
        self.stroke
    }
    /// Base joint a_i, world frame (m).
    pub fn base_joint(&self, i: usize) -> &Vector3<f64> {
        &self.base[i]
    }
    /// Platform joint b_i, platform frame (m).
    pub fn platform_joint(&self, i: usize) -> &Vector3<f64> {
        &self.joints[i]
    }
    /// The home pose [x, y, z (m), phi_x, phi_y, phi_z (rad)] of the
    /// platform file's `[home]`, if any: forward kinematics' cold start.
    pub fn home(&self) -> Option<[f64; 6]> {
        self.home
    }
    /// The what-if payload (kg) of the platform file's `[payload]`, 0
    /// without one: carried by `sgp simulate`'s plant only.
    pub fn payload_mass(&self) -> f64 {
        self.payload_mass
    }
    /// The design limits of the platform file's `[limits]`, if any
    /// (see [`crate::limits`]).
    pub fn limits(&self) -> Option<&Limits> {
        self.limits.as_ref()
    }
    /// The motion-cueing parameters of the platform file's `[cueing]`
    /// (every default without one; see [`crate::cueing`]).
    pub fn cueing(&self) -> &Cueing {
        &self.cueing
    }
    /// Whether the platform file has a `[cueing]` table (even an empty one):
    /// only then is [`Platform::cueing`] part of the content hash.
    pub fn has_cueing_table(&self) -> bool {
        self.cueing_spec.is_some()
    }
    /// max_i |b_i| (m), used to scale moments in the condition estimate.
    pub fn radius(&self) -> f64 {
        self.radius
    }

    /// The spec this model was built from (for writing it back, or editing).
    pub fn spec(&self) -> PlatformSpec {
        let l = &self.limb;
        PlatformSpec {
            name: self.name.clone(),
            gravity: self.gravity,
            platform_mass: self.mass,
            platform_inertia: [0, 1, 2].map(|r| [0, 1, 2].map(|c| self.inertia[(r, c)])),
            cylinder_mass: l.cylinder_mass,
            cylinder_com: l.cylinder_com,
            cylinder_inertia: l.cylinder_inertia.into(),
            piston_mass: l.piston_mass,
            piston_com: l.piston_com,
            piston_inertia: l.piston_inertia.into(),
            stroke: self.stroke.map(|s| [s.min, s.max]),
            base: self.base.iter().map(|v| (*v).into()).collect(),
            platform: self.joints.iter().map(|v| (*v).into()).collect(),
            home: self.home,
            payload_mass: (self.payload_mass > 0.0).then_some(self.payload_mass),
            limits: self.limits.map(|l| l.spec()),
            cueing: self.cueing_spec.clone(),
        }
    }
}
