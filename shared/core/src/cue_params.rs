//! The platform file's `[cueing]` table: the algorithm, the neutral pose,
//! the head point, the gain, the washout filters' frequencies and damping,
//! the tilt limits and the MPC's horizon and margin, each key optional with
//! its default and unit (`docs/cueing.md`, section 2), validated into a
//! [`Cueing`] that is part of the [`Platform`](crate::Platform) model (and of
//! its content hash, `crate::identity`). Re-exported by [`crate::cueing`].

use crate::platform::InvalidPlatform;

/// Which cueing algorithm.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Algorithm {
    /// Force-aware: model-predictive cueing of the delivered specific force
    /// within an envelope verified against the stroke and the limits.
    #[default]
    Sgp,
    /// The classical washout (Reid and Nahon 1985), gain times the vehicle's signal.
    Classical,
}

/// cbindgen:ignore
impl Algorithm {
    /// Both, the default first.
    pub const ALL: [Algorithm; 2] = [Algorithm::Sgp, Algorithm::Classical];

    /// Its name in `[cueing] algorithm` and `--algorithm`.
    pub fn name(self) -> &'static str {
        match self {
            Algorithm::Sgp => "sgp",
            Algorithm::Classical => "classical",
        }
    }

    /// The algorithm called `name`.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|a| a.name() == name)
    }
}

/// Default `head`: the platform's reference point (m, platform frame).
pub const DEFAULT_HEAD: [f64; 3] = [0.0; 3];
/// Default `gain` (1: the vehicle's motion one to one).
pub const DEFAULT_GAIN: f64 = 1.0;
/// Default `translation_omega` (rad/s): the second-order part of the translational high-pass.
pub const DEFAULT_TRANSLATION_OMEGA: f64 = 2.5;
/// Default `translation_zeta`.
pub const DEFAULT_TRANSLATION_ZETA: f64 = 1.0;
/// Default `translation_break` (rad/s): the first-order part of the translational high-pass.
pub const DEFAULT_TRANSLATION_BREAK: f64 = 0.25;
/// Default `tilt_omega` (rad/s): the tilt coordination's low-pass.
pub const DEFAULT_TILT_OMEGA: f64 = 2.5;
/// Default `tilt_zeta`.
pub const DEFAULT_TILT_ZETA: f64 = 1.0;
/// Default `tilt_rate_max` (rad/s): 3 deg/s, the usual threshold of perceived rotation.
pub const DEFAULT_TILT_RATE_MAX: f64 = 3.0 * std::f64::consts::PI / 180.0;
/// Default `tilt_max` (rad): 20 deg.
pub const DEFAULT_TILT_MAX: f64 = 20.0 * std::f64::consts::PI / 180.0;
/// Default `rotation_omega` (rad/s): the rotational high-pass.
pub const DEFAULT_ROTATION_OMEGA: f64 = 1.0;
/// Default `rotation_zeta`.
pub const DEFAULT_ROTATION_ZETA: f64 = 1.0;
/// Default `horizon` (s) of the sgp algorithm's MPC.
pub const DEFAULT_HORIZON: f64 = 4.0;
/// Default `horizon_points`: the MPC's move blocks (the first one sample long).
pub const DEFAULT_HORIZON_POINTS: usize = 6;
/// The largest `horizon_points` (move blocks of the MPC).
pub const MAX_BLOCKS: usize = 16;
/// Default `margin`: the fraction of each limit the envelope keeps free.
pub const DEFAULT_MARGIN: f64 = 0.05;
/// Default `governor_rounds` (accepted and ignored: the governor of earlier versions).
pub const DEFAULT_GOVERNOR_ROUNDS: u32 = 6;
/// Default `reach`: the factor of the safe envelope the sgp algorithm's
/// first plan of every step may use, subject to its check.
pub const DEFAULT_REACH: f64 = 2.0;
/// Default `slow_time` (s): T_s, the time constant of the references' slow
/// part, predicted held over the horizon.
pub const DEFAULT_SLOW_TIME: f64 = 8.0;
/// Default `reference_time` (s): T_r, the decay of the rest of the reference over the horizon.
pub const DEFAULT_REFERENCE_TIME: f64 = 1.0;
/// Default `washout_position` (1/s^4): w_p, the MPC's weight on the translation (the washout).
pub const DEFAULT_WASHOUT_POSITION: f64 = 0.5;
/// Default `washout_velocity` (1/s^2): w_v, the MPC's weight on the velocity.
pub const DEFAULT_WASHOUT_VELOCITY: f64 = 0.5;
/// Default `accel_weight`: rho_a, the MPC's weight on the acceleration.
pub const DEFAULT_ACCEL_WEIGHT: f64 = 1e-3;
/// Default `tilt_accel_weight` ((m/s^2)^2 per (rad/s^2)^2): rho_alpha, on the tilt's acceleration.
pub const DEFAULT_TILT_ACCEL_WEIGHT: f64 = 1e-2;
/// Default `preview` (s): the default horizon, 4 s: offline (`cueing::run`,
/// `sgp cue` of a whole drive) the MPC tracks the drive's known future over
/// all of its horizon. 0 is the causal algorithm, what the live step (the
/// daemon's `cue` kind) does whatever this says.
pub const DEFAULT_PREVIEW: f64 = DEFAULT_HORIZON;

/// Default `slope_time` (s): T_d, the decay over the horizon of the causal
/// prediction's slope term (0: none; measured best with T_f 0.05 s among
/// 0.5, 0.75, 1: `docs/cueing.md` section 10).
pub const DEFAULT_SLOPE_TIME: f64 = 0.5;
/// Default `slope_filter` (s): T_f, the low-pass of the reference's slope.
pub const DEFAULT_SLOPE_FILTER: f64 = 0.05;

/// The `[cueing]` table as written: plain values, not yet checked
/// ([`Cueing::new`] validates them). Every entry is optional; the defaults
/// are the `DEFAULT_*` constants.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CueingSpec {
    /// `algorithm`: `sgp` (default) or `classical`.
    pub algorithm: Option<String>,
    /// `neutral`: the pose the motion is about [x, y, z (m), phi_x, phi_y, phi_z (rad)]; default `[home] pose`.
    pub neutral: Option<[f64; 6]>,
    /// `head`: the driver's head, platform frame (m); default [0, 0, 0].
    pub head: Option<[f64; 3]>,
    /// `gain`: common gain of every channel (>= 0).
    pub gain: Option<f64>,
    /// `translation_omega` (rad/s, > 0).
    pub translation_omega: Option<f64>,
    /// `translation_zeta` (> 0).
    pub translation_zeta: Option<f64>,
    /// `translation_break` (rad/s, > 0).
    pub translation_break: Option<f64>,
    /// `tilt_omega` (rad/s, > 0).
    pub tilt_omega: Option<f64>,
    /// `tilt_zeta` (> 0).
    pub tilt_zeta: Option<f64>,
    /// `tilt_rate_max` (rad/s, > 0).
    pub tilt_rate_max: Option<f64>,
    /// `tilt_max` (rad, in (0, pi/2)).
    pub tilt_max: Option<f64>,
    /// `rotation_omega` (rad/s, > 0).
    pub rotation_omega: Option<f64>,
    /// `rotation_zeta` (> 0).
    pub rotation_zeta: Option<f64>,
    /// `horizon` (s, > 0): how far the sgp algorithm looks ahead.
    pub horizon: Option<f64>,
    /// `horizon_points` (2..=16): the MPC's move blocks.
    pub horizon_points: Option<i64>,
    /// `margin` (in [0, 1)): the fraction of each limit the envelope keeps free.
    pub margin: Option<f64>,
    /// `governor_rounds` (0..=30): accepted and ignored.
    pub governor_rounds: Option<i64>,
    /// `reach` (>= 1): the sgp algorithm's reach, a factor of its safe envelope.
    pub reach: Option<f64>,
    /// `slow_time` (s, > 0): T_s.
    pub slow_time: Option<f64>,
    /// `reference_time` (s, > 0): T_r.
    pub reference_time: Option<f64>,
    /// `washout_position` (1/s^4, >= 0): w_p.
    pub washout_position: Option<f64>,
    /// `washout_velocity` (1/s^2, >= 0): w_v.
    pub washout_velocity: Option<f64>,
    /// `accel_weight` (> 0): rho_a.
    pub accel_weight: Option<f64>,
    /// `tilt_accel_weight` (> 0): rho_alpha.
    pub tilt_accel_weight: Option<f64>,
    /// `preview` (s, >= 0): how much of the vehicle's known future the sgp
    /// algorithm's MPC tracks offline (0: causal).
    pub preview: Option<f64>,
    /// `slope_time` (s, >= 0): T_d, the decay of the causal prediction's slope term (0: none).
    pub slope_time: Option<f64>,
    /// `slope_filter` (s, > 0): T_f, the low-pass of the reference's measured slope.
    pub slope_filter: Option<f64>,
}

/// Validated cueing parameters (see [`CueingSpec`] for units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cueing {
    /// The algorithm.
    pub algorithm: Algorithm,
    /// The neutral pose, if the file gives one (`[cueing] neutral` or `[home] pose`).
    pub neutral: Option<[f64; 6]>,
    /// The head point, platform frame (m).
    pub head: [f64; 3],
    /// The common gain.
    pub gain: f64,
    /// Translational high-pass: w (rad/s), zeta, w_b (rad/s).
    pub translation: [f64; 3],
    /// Tilt low-pass: w (rad/s), zeta.
    pub tilt: [f64; 2],
    /// Largest tilt rate (rad/s).
    pub tilt_rate_max: f64,
    /// Largest tilt (rad).
    pub tilt_max: f64,
    /// Rotational high-pass: w (rad/s), zeta.
    pub rotation: [f64; 2],
    /// Prediction horizon (s).
    pub horizon: f64,
    /// The MPC's move blocks.
    pub horizon_points: usize,
    /// Margin fraction of each limit.
    pub margin: f64,
    /// Accepted and ignored (the governor of earlier versions).
    pub governor_rounds: u32,
    /// The reach, a factor (>= 1) of the safe envelope.
    pub reach: f64,
    /// T_s (s).
    pub slow_time: f64,
    /// T_r (s).
    pub reference_time: f64,
    /// w_p (1/s^4), w_v (1/s^2).
    pub washout: [f64; 2],
    /// rho_a, rho_alpha.
    pub effort: [f64; 2],
    /// The preview (s): offline (`cueing::run`), the MPC's reference over
    /// the first `preview` seconds of its horizon is the vehicle's known
    /// future; 0 is causal. Default [`DEFAULT_PREVIEW`], 4 s. The live step ([`crate::cueing::CueWorkspace::step`],
    /// the daemon's `cue` kind) has no future and ignores it.
    pub preview: f64,
    /// The causal prediction's slope term: T_d (s, 0: none), T_f (s).
    pub slope: [f64; 2],
}

impl Default for Cueing {
    fn default() -> Self {
        Self {
            algorithm: Algorithm::Sgp,
            neutral: None,
            head: DEFAULT_HEAD,
            gain: DEFAULT_GAIN,
            translation: [DEFAULT_TRANSLATION_OMEGA, DEFAULT_TRANSLATION_ZETA, DEFAULT_TRANSLATION_BREAK],
            tilt: [DEFAULT_TILT_OMEGA, DEFAULT_TILT_ZETA],
            tilt_rate_max: DEFAULT_TILT_RATE_MAX,
            tilt_max: DEFAULT_TILT_MAX,
            rotation: [DEFAULT_ROTATION_OMEGA, DEFAULT_ROTATION_ZETA],
            horizon: DEFAULT_HORIZON,
            horizon_points: DEFAULT_HORIZON_POINTS,
            margin: DEFAULT_MARGIN,
            governor_rounds: DEFAULT_GOVERNOR_ROUNDS,
            reach: DEFAULT_REACH,
            slow_time: DEFAULT_SLOW_TIME,
            reference_time: DEFAULT_REFERENCE_TIME,
            washout: [DEFAULT_WASHOUT_POSITION, DEFAULT_WASHOUT_VELOCITY],
            effort: [DEFAULT_ACCEL_WEIGHT, DEFAULT_TILT_ACCEL_WEIGHT],
            preview: DEFAULT_PREVIEW,
            slope: [DEFAULT_SLOPE_TIME, DEFAULT_SLOPE_FILTER],
        }
    }
}

fn bad(key: &str, found: impl std::fmt::Display, rule: &'static str) -> InvalidPlatform {
    InvalidPlatform::BadCueing { key: format!("cueing.{key}"), found: found.to_string(), rule }
}

fn finite(key: &str, v: f64) -> Result<f64, InvalidPlatform> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(InvalidPlatform::NonFinite { key: format!("cueing.{key}") })
    }
}

fn non_negative(key: &str, v: Option<f64>, default: f64) -> Result<f64, InvalidPlatform> {
    let v = finite(key, v.unwrap_or(default))?;
    if v >= 0.0 {
        Ok(v)
    } else {
        Err(bad(key, v, ">= 0"))
    }
}

fn positive(key: &str, v: Option<f64>, default: f64) -> Result<f64, InvalidPlatform> {
    let v = finite(key, v.unwrap_or(default))?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err(bad(key, v, "> 0"))
    }
}

impl Cueing {
    /// Validates `spec` (`None`: every default); `home` is the platform's
    /// `[home] pose`, the neutral pose's default. The neutral pose's
    /// reachability is checked by [`Platform::new`](crate::Platform::new). Errors name the key
    /// (`cueing.tilt_max`).
    pub fn new(spec: Option<&CueingSpec>, home: Option<[f64; 6]>) -> Result<Self, InvalidPlatform> {
        let d = CueingSpec::default();
        let s = spec.unwrap_or(&d);
        let algorithm = match &s.algorithm {
            None => Algorithm::default(),
            Some(name) => Algorithm::from_name(name).ok_or_else(|| bad("algorithm", name, "`sgp` or `classical`"))?,
        };
        if let Some(n) = &s.neutral {
            for (k, v) in n.iter().enumerate() {
                finite(&format!("neutral[{k}]"), *v)?;
            }
        }
        let head = s.head.unwrap_or(DEFAULT_HEAD);
        for (k, v) in head.iter().enumerate() {
            finite(&format!("head[{k}]"), *v)?;
        }
        let gain = finite("gain", s.gain.unwrap_or(DEFAULT_GAIN))?;
        if gain < 0.0 {
            return Err(bad("gain", gain, ">= 0"));
        }
        let tilt_max = positive("tilt_max", s.tilt_max, DEFAULT_TILT_MAX)?;
        if tilt_max >= std::f64::consts::FRAC_PI_2 {
            return Err(bad("tilt_max", tilt_max, "an angle in (0, pi/2) rad"));
        }
        let horizon_points = s.horizon_points.unwrap_or(DEFAULT_HORIZON_POINTS as i64);
        if !(2..=MAX_BLOCKS as i64).contains(&horizon_points) {
            return Err(bad("horizon_points", horizon_points, "an integer in 2..=16"));
        }
        let margin = finite("margin", s.margin.unwrap_or(DEFAULT_MARGIN))?;
        if !(0.0..1.0).contains(&margin) {
            return Err(bad("margin", margin, "in [0, 1)"));
        }
        let rounds = s.governor_rounds.unwrap_or(DEFAULT_GOVERNOR_ROUNDS as i64);
        if !(0..=30).contains(&rounds) {
            return Err(bad("governor_rounds", rounds, "an integer in 0..=30"));
        }
        let reach = finite("reach", s.reach.unwrap_or(DEFAULT_REACH))?;
        if reach < 1.0 {
            return Err(bad("reach", reach, ">= 1"));
        }
        Ok(Self {
            algorithm,
            neutral: s.neutral.or(home),
            head,
            gain,
            translation: [
                positive("translation_omega", s.translation_omega, DEFAULT_TRANSLATION_OMEGA)?,
                positive("translation_zeta", s.translation_zeta, DEFAULT_TRANSLATION_ZETA)?,
                positive("translation_break", s.translation_break, DEFAULT_TRANSLATION_BREAK)?,
            ],
            tilt: [
                positive("tilt_omega", s.tilt_omega, DEFAULT_TILT_OMEGA)?,
                positive("tilt_zeta", s.tilt_zeta, DEFAULT_TILT_ZETA)?,
            ],
            tilt_rate_max: positive("tilt_rate_max", s.tilt_rate_max, DEFAULT_TILT_RATE_MAX)?,
            tilt_max,
            rotation: [
                positive("rotation_omega", s.rotation_omega, DEFAULT_ROTATION_OMEGA)?,
                positive("rotation_zeta", s.rotation_zeta, DEFAULT_ROTATION_ZETA)?,
            ],
            horizon: positive("horizon", s.horizon, DEFAULT_HORIZON)?,
            horizon_points: horizon_points as usize,
            margin,
            governor_rounds: rounds as u32,
            reach,
            slow_time: positive("slow_time", s.slow_time, DEFAULT_SLOW_TIME)?,
            reference_time: positive("reference_time", s.reference_time, DEFAULT_REFERENCE_TIME)?,
            washout: [
                non_negative("washout_position", s.washout_position, DEFAULT_WASHOUT_POSITION)?,
                non_negative("washout_velocity", s.washout_velocity, DEFAULT_WASHOUT_VELOCITY)?,
            ],
            effort: [
                positive("accel_weight", s.accel_weight, DEFAULT_ACCEL_WEIGHT)?,
                positive("tilt_accel_weight", s.tilt_accel_weight, DEFAULT_TILT_ACCEL_WEIGHT)?,
            ],
            preview: non_negative("preview", s.preview, DEFAULT_PREVIEW)?,
            slope: [
                non_negative("slope_time", s.slope_time, DEFAULT_SLOPE_TIME)?,
                positive("slope_filter", s.slope_filter, DEFAULT_SLOPE_FILTER)?,
            ],
        })
    }

    /// The spec that gives these parameters back (every key written; the
    /// neutral only when it is not the home's).
    pub fn spec(&self, home: Option<[f64; 6]>) -> CueingSpec {
        CueingSpec {
            algorithm: Some(self.algorithm.name().to_string()),
            neutral: self.neutral.filter(|n| Some(*n) != home),
            head: Some(self.head),
            gain: Some(self.gain),
            translation_omega: Some(self.translation[0]),
            translation_zeta: Some(self.translation[1]),
            translation_break: Some(self.translation[2]),
            tilt_omega: Some(self.tilt[0]),
            tilt_zeta: Some(self.tilt[1]),
            tilt_rate_max: Some(self.tilt_rate_max),
            tilt_max: Some(self.tilt_max),
            rotation_omega: Some(self.rotation[0]),
            rotation_zeta: Some(self.rotation[1]),
            horizon: Some(self.horizon),
            horizon_points: Some(self.horizon_points as i64),
            margin: Some(self.margin),
            governor_rounds: Some(self.governor_rounds as i64),
            reach: Some(self.reach),
            slow_time: Some(self.slow_time),
            reference_time: Some(self.reference_time),
            washout_position: Some(self.washout[0]),
            washout_velocity: Some(self.washout[1]),
            accel_weight: Some(self.effort[0]),
            tilt_accel_weight: Some(self.effort[1]),
            preview: Some(self.preview),
            slope_time: Some(self.slope[0]),
            slope_filter: Some(self.slope[1]),
        }
    }

    /// The same parameters with another algorithm.
    pub fn with_algorithm(mut self, algorithm: Algorithm) -> Self {
        self.algorithm = algorithm;
        self
    }

    /// The same parameters with another gain.
    pub fn with_gain(mut self, gain: f64) -> Self {
        self.gain = gain;
        self
    }

    /// The same parameters with another preview (s).
    pub fn with_preview(mut self, preview: f64) -> Self {
        self.preview = preview;
        self
    }
}
