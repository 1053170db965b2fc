//! Motion cueing: the vehicle's specific force and angular velocity
//! ([`crate::maneuver::VehicleSample`]) to the platform motion that a driver
//! on the platform feels as that vehicle, within what the actuators can do.
//! Every equation, the signs and the literature are in `docs/cueing.md`.
//!
//! Two algorithms share one filter bank (the classical washout of Reid and
//! Nahon, 1985), discretized by Tustin's rule at the input rate:
//! - translational channel, per world axis: the specific force minus
//!   gravity, times the gain, through a third-order high-pass
//!   s^3 / ((s^2 + 2 zeta w s + w^2)(s + w_b)) gives the head point's
//!   acceleration; the same state space gives its velocity and position;
//! - tilt coordination: fx, fy through a second-order low-pass, tilted
//!   into pitch = -asin(fx_lp / g), roll = asin(fy_lp / g) (capped at
//!   `tilt_max`), at most `tilt_rate_max` per second;
//! - rotational channel: the angular velocity through a second-order
//!   high-pass s^2 / (s^2 + 2 zeta w s + w^2), integrated to angles.
//!
//! [`Algorithm::Classical`] feeds the bank the vehicle's signal times the
//! common gain and knows nothing of the actuators. [`Algorithm::Sgp`] is a
//! model-predictive cueing: within a box of poses, rates and accelerations
//! fitted once by the inverse dynamics to keep the stroke and every
//! `[limits]` entry ([`crate::cue_envelope`]), one MPC per axis (x and y
//! with their tilt, z, yaw; [`crate::cue_mpc`]) chooses the input that
//! delivers the vehicle's specific force best over a move-blocked horizon,
//! an exact QP ([`crate::cue_qp`]) per axis and step.
//!
//! Model/Data: a validated [`Cueing`] (the platform file's `[cueing]`), a
//! [`CueWorkspace`] built once (filters; the envelope and the axes' QPs)
//! and [`CueWorkspace::step`] writing into it, allocation-free.

use nalgebra::{SMatrix, SVector, Vector3};

use crate::cue_envelope::{self, Envelope, HeadFrame};
use crate::cue_mpc::{AxisBounds, AxisMpc, AxisWeights, Plan, Track};
use crate::limits;
use crate::maneuver::{VehicleMotion, VehicleSample, VEHICLE_COLUMNS};
use crate::platform::{InvalidPlatform, Platform};
use crate::rotation::RpyTrig;
use crate::substructure;
use crate::trajectory::Sample;
use crate::workspace::Workspace;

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
    /// reachability is checked by [`Platform::new`]. Errors name the key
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
}

/// A transfer function s^m / (s^N + a_{N-1} s^{N-1} + ... + a_0) in
/// controllable canonical form (states z, z', ..., z^(N-1), z^(N) = u - a.z),
/// discretized by the trapezoidal rule s_k = s_{k-1} + h/2 (s'_{k-1} + s'_k),
/// which is Tustin's substitution s = (2/h)(z - 1)/(z + 1) for every output
/// C s: s_k = Ad s_{k-1} + Bh (u_{k-1} + u_k).
#[derive(Debug, Clone, PartialEq)]
pub struct Tustin<const N: usize> {
    /// The denominator's coefficients a_0..a_{N-1}.
    pub a: [f64; N],
    /// (I - hA/2)^-1 (I + hA/2).
    pub ad: SMatrix<f64, N, N>,
    /// (I - hA/2)^-1 B h/2.
    pub bh: SVector<f64, N>,
}

impl<const N: usize> Tustin<N> {
    /// The discretization at step `h` (s) of the denominator `a`.
    pub fn new(a: [f64; N], h: f64) -> Self {
        let mut am = SMatrix::<f64, N, N>::zeros();
        for i in 0..N - 1 {
            am[(i, i + 1)] = 1.0;
        }
        for (j, aj) in a.iter().enumerate() {
            am[(N - 1, j)] = -aj;
        }
        let eye = SMatrix::<f64, N, N>::identity();
        // I - hA/2 is singular only if 2/h > 0 is an eigenvalue of A; the
        // filters here are stable (every eigenvalue in the left half plane).
        let inv = (eye - am * (h / 2.0)).try_inverse().unwrap_or(eye);
        let mut b = SVector::<f64, N>::zeros();
        b[N - 1] = h / 2.0;
        Self { a, ad: inv * (eye + am * (h / 2.0)), bh: inv * b }
    }

    /// The state after one step from `s` with inputs `u_prev`, `u`.
    #[inline]
    pub fn step(&self, s: &SVector<f64, N>, u_prev: f64, u: f64) -> SVector<f64, N> {
        self.ad * s + self.bh * (u_prev + u)
    }

    /// z^(N) = u - a.s, the highest derivative.
    #[inline]
    pub fn top(&self, s: &SVector<f64, N>, u: f64) -> f64 {
        let mut v = u;
        for j in 0..N {
            v -= self.a[j] * s[j];
        }
        v
    }

    /// (Ad^m, sum_{j<m} Ad^j 2 Bh): m steps ahead under a held input, s_{k+m} = P s_k + G u.
    pub fn ahead(&self, m: usize) -> (SMatrix<f64, N, N>, SVector<f64, N>) {
        let mut p = SMatrix::<f64, N, N>::identity();
        let mut g = SVector::<f64, N>::zeros();
        for _ in 0..m {
            g += p * self.bh * 2.0;
            p = self.ad * p;
        }
        (p, g)
    }
}

/// The translational channel's denominator (s^2 + 2 zeta w s + w^2)(s + w_b).
pub fn translation_denominator(w: f64, zeta: f64, wb: f64) -> [f64; 3] {
    [w * w * wb, w * w + 2.0 * zeta * w * wb, 2.0 * zeta * w + wb]
}

/// A second-order denominator s^2 + 2 zeta w s + w^2.
pub fn second_order(w: f64, zeta: f64) -> [f64; 2] {
    [w * w, 2.0 * zeta * w]
}

/// What happened to a cued sample, as bits (several can be set).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CueFlags(pub u32);

impl CueFlags {
    /// The tilt coordination asked for more than `tilt_max` and was capped.
    pub const TILT_CLIPPED: u32 = 1 << 0;
    /// The sgp algorithm: an axis's full-horizon QP had no answer; its input
    /// keeps only the next sample within the envelope (the relaxed QP).
    pub const GOVERNED: u32 = 1 << 1;
    /// The sgp algorithm: neither QP of an axis had an answer; it braked
    /// every rate toward zero.
    pub const HELD: u32 = 1 << 2;
    /// The cued sample breaks the stroke or a limit of the model (the sgp
    /// algorithm checks each; its envelope should make this never happen).
    pub const BREACH: u32 = 1 << 3;
    const NAMES: [(u32, &'static str); 4] = [
        (Self::TILT_CLIPPED, "tilt_clipped"),
        (Self::GOVERNED, "governed"),
        (Self::HELD, "held"),
        (Self::BREACH, "breach"),
    ];

    /// `ok`, or the names of the set bits joined by `+`.
    pub fn name(self) -> String {
        if self.0 == 0 {
            return "ok".into();
        }
        Self::NAMES.iter().filter(|(b, _)| self.0 & b != 0).map(|(_, n)| *n).collect::<Vec<_>>().join("+")
    }

    /// Whether `bit` is set.
    pub fn has(self, bit: u32) -> bool {
        self.0 & bit != 0
    }
}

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

/// One cued sample: the platform's motion, what it delivers, what happened.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CueSample {
    /// The platform sample (the trajectory file's t, x, x', x'').
    pub sample: Sample,
    /// What it delivers at the head.
    pub delivered: Delivered,
    /// What happened.
    pub flags: CueFlags,
    /// 1 (the governor of earlier versions; kept for the output's layout).
    pub kappa: f64,
}

/// Why cueing could not run or a sample was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CueError {
    /// Neither `[cueing] neutral` nor `[home] pose` gives the neutral pose.
    #[error("no neutral pose: give `[cueing] neutral = [x, y, z, phi_x, phi_y, phi_z]` or `[home] pose`")]
    NoNeutral,
    /// The time step is not a positive finite number.
    #[error("the time step {dt} s is not a positive finite number")]
    BadStep {
        /// The step given (s).
        dt: f64,
    },
    /// A vehicle value is NaN or infinite (the state is kept: the next good sample continues).
    #[error("`{column}` is not a finite number")]
    NonFinite {
        /// Its column in `t,fx,fy,fz,wx,wy,wz`.
        column: &'static str,
    },
    /// The neutral pose at rest breaks the stroke or a limit (with the sgp
    /// algorithm's margin), or no envelope about it is clear: no motion
    /// would be admissible.
    #[error("the neutral pose at rest is not admissible with a margin of {margin}: {reason}")]
    NeutralInadmissible {
        /// The margin fraction.
        margin: f64,
        /// The status or the limit broken.
        reason: String,
    },
    /// `--fit-gain`: even the smallest gain tried breaks a limit.
    #[error("no gain down to {gain} keeps this motion within the stroke and limits ({violations} samples break one)")]
    NoFeasibleGain {
        /// The smallest gain tried.
        gain: f64,
        /// Samples that break a limit at that gain.
        violations: usize,
    },
}

/// The outputs of the filter bank for one candidate input.
#[derive(Debug, Clone, Copy, Default)]
struct Bank {
    trans: [SVector<f64, 3>; 3],
    tilt: [SVector<f64, 2>; 2],
    rot: [SVector<f64, 2>; 3],
    tilt_angle: [f64; 2],
    tilt_rate: [f64; 2],
    rot_rate: [f64; 3],
    /// The translational (0..3) and rotational (3..6) channels' input.
    v: [f64; 6],
    /// The tilt coordination's input (fx, fy).
    vt: [f64; 2],
}

/// The preallocated state of one cueing stream (Pinocchio's "Data"): the
/// filters, the governed input, the prediction tables and a window workspace.
#[derive(Debug, Clone)]
pub struct CueWorkspace {
    cue: Cueing,
    dt: f64,
    g: f64,
    neutral: [f64; 6],
    trans: Tustin<3>,
    tilt: Tustin<2>,
    rot: Tustin<2>,
    state: Bank,
    frame: HeadFrame,
    /// The sgp algorithm's MPC (none for the classical).
    mpc: Option<Box<Mpc>>,
    steps: u64,
}

/// The sgp algorithm's state: the envelope, one MPC per axis (x, y, z,
/// yaw), the model and workspace that check each cued sample.
#[derive(Debug, Clone)]
struct Mpc {
    envelope: Envelope,
    axes: [AxisMpc; 4],
    model: Platform,
    ws: Workspace,
}

/// `model` with its stroke and limits tightened by the fraction `margin`:
/// stroke and force ranges shrunk by margin * half their width at each end,
/// the speed times 1 - margin; the geometric limits, which the prediction
/// gets nearly exact (poses, not accelerations), by a tenth of it: joint
/// bends times 1 - margin / 10, the limb distance times 1 + margin / 10.
fn tightened(model: &Platform, margin: f64) -> Platform {
    let mut spec = model.spec();
    spec.home = None;
    spec.cueing = None;
    if let Some([lo, hi]) = spec.stroke {
        let d = margin * (hi - lo) / 2.0;
        spec.stroke = Some([lo + d, hi - d]);
    }
    if let Some(l) = spec.limits.as_mut() {
        if let Some([lo, hi]) = l.force {
            let d = margin * (hi - lo) / 2.0;
            l.force = Some([lo + d, hi - d]);
        }
        let k = 1.0 - margin;
        l.speed_max = l.speed_max.map(|v| v * k);
        let kg = 1.0 - margin / 10.0;
        l.universal_joint_max = l.universal_joint_max.map(|v| v * kg);
        l.spherical_joint_max = l.spherical_joint_max.map(|v| v * kg);
        l.limb_distance_min = l.limb_distance_min.map(|v| v * (1.0 + margin / 10.0));
    }
    // Shrinking valid ranges keeps them valid (margin < 1).
    Platform::new(&spec).unwrap_or_else(|_| model.clone())
}

/// The cost weights of every axis's MPC (`docs/cueing.md` section 5).
pub const MPC_WEIGHTS: AxisWeights =
    AxisWeights { position: 0.5, velocity: 0.5, accel: 1e-3, tilt_acc: 1e-2, reference_time: 1.0 };

impl Mpc {
    /// The envelope on the model tightened by the margin and the four axes' MPCs.
    fn new(model: &Platform, cue: &Cueing, frame: &HeadFrame, dt: f64, g: f64) -> Result<Self, CueError> {
        let tight = tightened(model, cue.margin);
        let inadmissible = |reason: String| CueError::NeutralInadmissible { margin: cue.margin, reason };
        admissible(&tight, &mut Workspace::new(&tight), &Sample::at_rest(0.0, frame.neutral)).map_err(inadmissible)?;
        let e = cue_envelope::fit(&tight, frame, cue.tilt_max, cue.tilt_rate_max)
            .ok_or_else(|| inadmissible("no motion envelope about it stays within the limits".into()))?;
        let axis = |track, b| {
            AxisMpc::new(track, b, &MPC_WEIGHTS, cue.horizon_points, cue.horizon, dt, g)
                .map_err(|q| inadmissible(q.to_string()))
        };
        let horizontal = |j: usize, tilt: usize| AxisBounds {
            p: e.pose[j],
            v: e.rate[j],
            a: e.accel[j],
            tilt: e.pose[tilt],
            tilt_rate: e.rate[tilt].min(cue.tilt_rate_max),
            tilt_acc: e.accel[tilt],
        };
        let single = |j: usize| AxisBounds { p: e.pose[j], v: e.rate[j], a: e.accel[j], ..AxisBounds::default() };
        let axes = [
            axis(Track::Force { tilt: true }, horizontal(0, 4))?,
            axis(Track::Force { tilt: true }, horizontal(1, 3))?,
            axis(Track::Force { tilt: false }, single(2))?,
            axis(Track::Rate, single(5))?,
        ];
        Ok(Self { envelope: e, axes, ws: Workspace::new(model), model: model.clone() })
    }
}

/// Whether `s` solves on `model` within its stroke and every limit; the
/// reason when not.
fn admissible(model: &Platform, ws: &mut Workspace, s: &Sample) -> Result<(), String> {
    substructure::solve(model, ws, s).map_err(|e| e.to_string())?;
    let check = limits::check(model, &s.x, ws.solution());
    match check.first {
        None => Ok(()),
        Some(b) => Err(format!("{} of limb {} at {}", b.kind.name(), b.limb, b.value)),
    }
}

impl CueWorkspace {
    /// The workspace of a stream at time step `dt` (s) cued by `cue` on `model`.
    pub fn new(model: &Platform, cue: &Cueing, dt: f64) -> Result<Self, CueError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(CueError::BadStep { dt });
        }
        let neutral = cue.neutral.ok_or(CueError::NoNeutral)?;
        let [tw, tz, tb] = cue.translation;
        let trans = Tustin::new(translation_denominator(tw, tz, tb), dt);
        let tilt = Tustin::new(second_order(cue.tilt[0], cue.tilt[1]), dt);
        let rot = Tustin::new(second_order(cue.rotation[0], cue.rotation[1]), dt);
        let frame = HeadFrame::new(neutral, cue.head);
        let g = model.gravity();
        let mpc = match cue.algorithm {
            Algorithm::Classical => None,
            Algorithm::Sgp => Some(Box::new(Mpc::new(model, cue, &frame, dt, g)?)),
        };
        Ok(Self { cue: *cue, dt, g, neutral, trans, tilt, rot, state: Bank::default(), frame, mpc, steps: 0 })
    }

    /// Constraint rows active in the last step's MPC plans, over the axes
    /// (0 for the classical algorithm).
    pub fn active_constraints(&self) -> usize {
        self.mpc.as_ref().map_or(0, |m| m.axes.iter().map(AxisMpc::active).sum())
    }

    /// The sgp algorithm's motion envelope (none for the classical).
    pub fn envelope(&self) -> Option<&Envelope> {
        self.mpc.as_ref().map(|m| &m.envelope)
    }

    /// Back to the neutral pose at rest, the vehicle taken as at rest before
    /// the next sample (every filter state zero).
    pub fn reset(&mut self) {
        self.state = Bank::default();
        if let Some(m) = self.mpc.as_mut() {
            m.axes.iter_mut().for_each(AxisMpc::reset);
        }
        self.steps = 0;
    }

    /// The parameters.
    pub fn cueing(&self) -> &Cueing {
        &self.cue
    }

    /// The time step (s).
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Samples cued since the last reset.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The neutral pose (m, rad).
    pub fn neutral(&self) -> [f64; 6] {
        self.neutral
    }

    /// The filter inputs of a vehicle sample with gain k: the translational
    /// and rotational channels' [k fx, k fy, k (fz - g), k wx, k wy, k wz]
    /// and the tilt coordination's [k fx, k fy].
    fn input(&self, v: &VehicleSample) -> ([f64; 6], [f64; 2]) {
        let k = self.cue.gain;
        ([k * v.f[0], k * v.f[1], k * (v.f[2] - self.g), k * v.w[0], k * v.w[1], k * v.w[2]], [k * v.f[0], k * v.f[1]])
    }

    /// The tilt that delivers the low-passed fx, fy: [roll, pitch] (rad),
    /// capped at tilt_max; whether it was capped.
    fn tilt_target(&self, f_lp: [f64; 2]) -> ([f64; 2], bool) {
        let cap = self.cue.tilt_max.sin();
        let sx = (f_lp[1] / self.g).clamp(-cap, cap);
        let sy = (f_lp[0] / self.g).clamp(-cap, cap);
        let clipped = (f_lp[1] / self.g).abs() > cap || (f_lp[0] / self.g).abs() > cap;
        ([sx.asin(), -sy.asin()], clipped)
    }

    /// One step of the filter bank from the current state with input `v`.
    fn advance(&self, v: &[f64; 6], vt: &[f64; 2]) -> (Bank, bool) {
        let st = &self.state;
        let mut b = Bank { v: *v, vt: *vt, ..Bank::default() };
        for j in 0..3 {
            b.trans[j] = self.trans.step(&st.trans[j], st.v[j], v[j]);
            b.rot[j] = self.rot.step(&st.rot[j], st.v[3 + j], v[3 + j]);
            b.rot_rate[j] = self.rot.top(&b.rot[j], v[3 + j]);
        }
        let w2 = self.cue.tilt[0] * self.cue.tilt[0];
        for j in 0..2 {
            b.tilt[j] = self.tilt.step(&st.tilt[j], st.vt[j], vt[j]);
        }
        let (target, clipped) = self.tilt_target([w2 * b.tilt[0][0], w2 * b.tilt[1][0]]);
        let step = self.cue.tilt_rate_max * self.dt;
        for j in 0..2 {
            b.tilt_angle[j] = st.tilt_angle[j] + (target[j] - st.tilt_angle[j]).clamp(-step, step);
            b.tilt_rate[j] = (b.tilt_angle[j] - st.tilt_angle[j]) / self.dt;
        }
        (b, clipped)
    }

    /// The platform sample of bank `b` (the next sample) at time `t`.
    fn next_sample(&self, t: f64, b: &Bank) -> Sample {
        let st = &self.state;
        let mut p = [[0.0; 3]; 3];
        let mut ang = [[0.0; 3]; 3];
        for j in 0..3 {
            p[0][j] = b.trans[j][1];
            p[1][j] = b.trans[j][2];
            p[2][j] = self.trans.top(&b.trans[j], b.v[j]);
            ang[0][j] = b.rot[j][1];
            ang[1][j] = b.rot_rate[j];
            ang[2][j] = (b.rot_rate[j] - st.rot_rate[j]) / self.dt;
        }
        for j in 0..2 {
            // Tilt j = 0 is the roll (phi_x, from fy), j = 1 the pitch (phi_y, from fx).
            ang[0][j] += b.tilt_angle[j];
            ang[1][j] += b.tilt_rate[j];
            ang[2][j] += (b.tilt_rate[j] - st.tilt_rate[j]) / self.dt;
        }
        self.frame.sample(t, p, ang)
    }

    /// The sgp algorithm's step: each axis's MPC plans from its state for
    /// the vehicle's value held, the sample is the state now with the first
    /// block's input, and the axes advance one step.
    fn predictive(&mut self, u: &[f64; 6], t: f64) -> (Sample, u32) {
        let Some(m) = self.mpc.as_mut() else { return (Sample::at_rest(t, self.neutral), 0) };
        // References: fx, fy, fz - g (gain applied), the yaw rate.
        let refs = [u[0], u[1], u[2], u[5]];
        let mut flags = 0;
        for (ax, r) in m.axes.iter_mut().zip(refs) {
            flags |= match ax.plan(r) {
                Plan::Full => 0,
                Plan::Next => CueFlags::GOVERNED,
                Plan::Brake => CueFlags::HELD,
            };
        }
        let [x, y, z, yaw] = &m.axes;
        let p = [
            [x.state[0], y.state[0], z.state[0]],
            [x.state[1], y.state[1], z.state[1]],
            [x.input[0], y.input[0], z.input[0]],
        ];
        // The y axis's tilt is the roll, the x axis's the pitch (negative: nose up reads as forward).
        let ang = [
            [y.state[2], -x.state[2], yaw.state[0]],
            [y.state[3], -x.state[3], yaw.state[1]],
            [y.input[1], -x.input[1], yaw.input[0]],
        ];
        let sample = self.frame.sample(t, p, ang);
        // Solved and checked on the model itself (allocation-free, unlike `admissible`'s reason).
        let clear = substructure::solve(&m.model, &mut m.ws, &sample).is_ok()
            && limits::check(&m.model, &sample.x, m.ws.solution()).is_clear();
        if !clear {
            flags |= CueFlags::BREACH;
        }
        m.axes.iter_mut().for_each(AxisMpc::advance);
        (sample, flags)
    }

    /// Cues one vehicle sample: the next platform sample. A NaN or infinite
    /// value is refused with the state kept. Allocation-free.
    pub fn step(&mut self, vehicle: &VehicleSample) -> Result<CueSample, CueError> {
        if let Some(k) = vehicle.first_non_finite() {
            return Err(CueError::NonFinite { column: VEHICLE_COLUMNS[k] });
        }
        let (u, ut) = self.input(vehicle);
        let t = vehicle.t;
        let (bank, sample, clipped, flags, kappa) = match self.cue.algorithm {
            Algorithm::Classical => {
                let (b, clipped) = self.advance(&u, &ut);
                let s = self.next_sample(t, &b);
                (b, s, clipped, 0, 1.0)
            }
            Algorithm::Sgp => {
                let (s, flags) = self.predictive(&u, t);
                (self.state, s, false, flags, 1.0)
            }
        };
        self.state = bank;
        self.steps += 1;
        let flags = CueFlags(flags | if clipped { CueFlags::TILT_CLIPPED } else { 0 });
        Ok(CueSample { sample, delivered: delivered(self.g, &self.cue.head, &sample), flags, kappa })
    }
}

/// Cues every sample of `motion` from the neutral pose at rest.
pub fn run(model: &Platform, cue: &Cueing, motion: &VehicleMotion) -> Result<Vec<CueSample>, CueError> {
    let mut cws = CueWorkspace::new(model, cue, motion.dt)?;
    motion.samples.iter().map(|v| cws.step(v)).collect()
}

/// How many samples of `out` break the stroke or a limit of `model` (what
/// `sgp solve` of the output would flag).
pub fn violations(model: &Platform, out: &[CueSample]) -> usize {
    let mut ws = Workspace::new(model);
    out.iter().filter(|c| admissible(model, &mut ws, &c.sample).is_err()).count()
}

/// The smallest gain `--fit-gain` tries.
pub const FIT_GAIN_MIN: f64 = 1e-3;
/// Bisection rounds of `--fit-gain` (resolution 2^-20 of the bracket).
pub const FIT_GAIN_ROUNDS: u32 = 20;

/// The largest gain in [FIT_GAIN_MIN, 1] at which cueing `motion` by `cue`
/// (its algorithm, other parameters as given) breaks no stroke and no
/// limit of `model`, by bisection: 1 if 1 is within them.
pub fn fit_gain(model: &Platform, cue: &Cueing, motion: &VehicleMotion) -> Result<f64, CueError> {
    let count =
        |gain: f64| -> Result<usize, CueError> { Ok(violations(model, &run(model, &cue.with_gain(gain), motion)?)) };
    if count(1.0)? == 0 {
        return Ok(1.0);
    }
    let worst = count(FIT_GAIN_MIN)?;
    if worst > 0 {
        return Err(CueError::NoFeasibleGain { gain: FIT_GAIN_MIN, violations: worst });
    }
    let (mut lo, mut hi) = (FIT_GAIN_MIN, 1.0);
    for _ in 0..FIT_GAIN_ROUNDS {
        let mid = 0.5 * (lo + hi);
        if count(mid)? == 0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok(lo)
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flags_name_every_bit() {
        assert_eq!(CueFlags(0).name(), "ok");
        assert_eq!(CueFlags(CueFlags::TILT_CLIPPED | CueFlags::HELD).name(), "tilt_clipped+held");
    }
}
