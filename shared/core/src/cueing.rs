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
//! an exact QP ([`crate::cue_qp`]) per axis and step. The MPCs plan first
//! within a reach twice that box ([`REACH`]), a plan taken only when the
//! inverse dynamics clear its sample and its brake tail
//! ([`crate::cue_backup`]); else the box's own MPCs plan, or the brake law.
//! Offline ([`run`], the whole drive known) with `[cueing] preview` > 0 the
//! MPCs track the vehicle's actual future over the preview
//! ([`crate::cue_preview`]); the live [`CueWorkspace::step`] is causal.
//!
//! Model/Data: a validated [`Cueing`] (the platform file's `[cueing]`), a
//! [`CueWorkspace`] built once (filters; the envelope and the axes' QPs)
//! and [`CueWorkspace::step`] writing into it, allocation-free.

use nalgebra::SVector;

use crate::cue_backup::{axes_sample, emitted_clear, Backup, Inputs, States};
use crate::cue_envelope::{self, Envelope, HeadFrame};
use crate::cue_mpc::{AxisBounds, AxisMpc, AxisWeights, Plan, Track};
use crate::cue_preview::{Preview, PreviewBlocks};
use crate::cue_tail::{Bends, TailWorkspace};
use crate::limits;
use crate::maneuver::{VehicleMotion, VehicleSample, VEHICLE_COLUMNS};
use crate::platform::Platform;
use crate::substructure;
use crate::trajectory::Sample;
use crate::workspace::{Solution, Workspace};

pub use crate::cue_fidelity::{delivered, fidelity, Delivered, Fidelity, LAG_FREQUENCIES};
pub use crate::cue_filters::{second_order, translation_denominator, Tustin};
pub use crate::cue_params::*;

/// What happened to a cued sample, as bits (several can be set).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CueFlags(pub u32);

/// cbindgen:ignore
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

/// The sgp algorithm's state: the safe envelope and the reach, one MPC per
/// axis (x, y, z, yaw) within each, the check of reach plans on the
/// tightened model, the model and workspace that check each cued sample.
#[derive(Debug, Clone)]
struct Mpc {
    envelope: Envelope,
    reach: Envelope,
    /// Within the safe envelope; their states are the axes' states.
    axes: [AxisMpc; 4],
    /// Within the reach (their states copied from `axes` before planning).
    wide: [AxisMpc; 4],
    backup: Backup,
    /// The references' slow parts (first-order low-pass, `MPC_SLOW_TIME`).
    slow: [f64; 4],
    /// Its factor per step, 1 - e^(-dt / T_s).
    slow_gain: f64,
    /// The preview's blocks (`[cueing] preview` > 0; used by [`run`] only).
    ahead: Option<PreviewBlocks>,
    /// The causal prediction's slope term (`[cueing] slope_time` > 0):
    /// per block k, e^(-t_k / T_r) and t_k e^(-t_k / T_d) at its middle t_k.
    slope: Option<Slope>,
    /// The state is the safe box's MPC's next state (or rest): in its
    /// invariant set up to the QP's tolerance, which [`Backup::in_safe`]'s
    /// test of the numbers may miss by rounding where a bound is small.
    safe_state: bool,
    tight: Platform,
    tws: TailWorkspace,
    model: Platform,
    /// The model's largest bends, for the check of each cued sample.
    bends: Bends,
    ws: Workspace,
}

/// The causal prediction with a slope term (`docs/cueing.md` section 5):
/// r_k = r_s + (r - r_s) e^(-t_k / T_r) + r' t_k e^(-t_k / T_d), r' the
/// reference's difference over one sample through a first-order low-pass
/// of time constant T_f.
#[derive(Debug, Clone)]
struct Slope {
    /// Blocks.
    n: usize,
    /// e^(-t_k / T_r) per block.
    decay: [f64; MAX_BLOCKS],
    /// t_k e^(-t_k / T_d) per block (s).
    ramp: [f64; MAX_BLOCKS],
    /// The low-pass's factor per step, 1 - e^(-dt / T_f).
    gain: f64,
    /// The step (s).
    dt: f64,
    /// The last references and their filtered slopes (per s); whether
    /// there is a last one (not after a reset).
    last: [f64; 4],
    rate: [f64; 4],
    primed: bool,
}

impl Slope {
    fn new(cue: &Cueing, dt: f64) -> Option<Self> {
        (cue.slope[0] > 0.0).then(|| {
            let (mut decay, mut ramp) = ([0.0; MAX_BLOCKS], [0.0; MAX_BLOCKS]);
            let mut t0 = 0.0;
            let lengths = crate::cue_mpc::block_lengths(cue.horizon_points, cue.horizon, dt);
            for (k, tau) in lengths.iter().enumerate() {
                let t = t0 + 0.5 * tau;
                decay[k] = (-t / cue.reference_time).exp();
                ramp[k] = t * (-t / cue.slope[0]).exp();
                t0 += tau;
            }
            let gain = 1.0 - (-dt / cue.slope[1]).exp();
            Self { n: lengths.len(), decay, ramp, gain, dt, last: [0.0; 4], rate: [0.0; 4], primed: false }
        })
    }

    /// Takes this sample's references `refs`; the blocks' predicted
    /// references per axis into `blocks` (slow parts `slow`).
    fn predict(&mut self, refs: &[f64; 4], slow: &[f64; 4], blocks: &mut [[f64; MAX_BLOCKS]; 4]) -> usize {
        for i in 0..4 {
            if self.primed {
                let d = (refs[i] - self.last[i]) / self.dt;
                self.rate[i] += self.gain * (d - self.rate[i]);
            }
            self.last[i] = refs[i];
            for k in 0..self.n {
                blocks[i][k] = slow[i] + (refs[i] - slow[i]) * self.decay[k] + self.rate[i] * self.ramp[k];
            }
        }
        self.primed = true;
        self.n
    }

    fn reset(&mut self) {
        (self.last, self.rate, self.primed) = ([0.0; 4], [0.0; 4], false);
    }
}

/// The default reach (`[cueing] reach`): the factor of the safe envelope
/// (pose, rate, acceleration) the first plan of every step may use, subject
/// to the check of `cue_backup` (the tilt stays within `tilt_max` and
/// `tilt_rate_max`).
pub const REACH: f64 = DEFAULT_REACH;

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

/// The default T_s (s, `[cueing] slow_time`): the time constant of the
/// references' slow part, predicted held over the horizon (the rest decays
/// with T_r).
pub const MPC_SLOW_TIME: f64 = DEFAULT_SLOW_TIME;

/// The default cost weights of every axis's MPC (`docs/cueing.md` section
/// 5; `[cueing] washout_position`, `washout_velocity`, `accel_weight`,
/// `tilt_accel_weight`, `reference_time`).
pub const MPC_WEIGHTS: AxisWeights = AxisWeights {
    position: DEFAULT_WASHOUT_POSITION,
    velocity: DEFAULT_WASHOUT_VELOCITY,
    accel: DEFAULT_ACCEL_WEIGHT,
    tilt_acc: DEFAULT_TILT_ACCEL_WEIGHT,
    reference_time: DEFAULT_REFERENCE_TIME,
};

/// The MPC's cost weights of `cue`.
fn weights(cue: &Cueing) -> AxisWeights {
    AxisWeights {
        position: cue.washout[0],
        velocity: cue.washout[1],
        accel: cue.effort[0],
        tilt_acc: cue.effort[1],
        reference_time: cue.reference_time,
    }
}

impl Mpc {
    /// The envelope on the model tightened by the margin and the four axes' MPCs.
    fn new(model: &Platform, cue: &Cueing, frame: &HeadFrame, dt: f64, g: f64) -> Result<Self, CueError> {
        let tight = tightened(model, cue.margin);
        let inadmissible = |reason: String| CueError::NeutralInadmissible { margin: cue.margin, reason };
        admissible(&tight, &mut Workspace::new(&tight), &Sample::at_rest(0.0, frame.neutral)).map_err(inadmissible)?;
        let e = cue_envelope::fit(&tight, frame, cue.tilt_max, cue.tilt_rate_max)
            .ok_or_else(|| inadmissible("no motion envelope about it stays within the limits".into()))?;
        let w = weights(cue);
        let axis = |track, b| {
            AxisMpc::new(track, b, &w, cue.horizon_points, cue.horizon, dt, g).map_err(|q| inadmissible(q.to_string()))
        };
        // The four axes' bounds of envelope `e` scaled by `k` (the tilt
        // within tilt_max, its rate within tilt_rate_max).
        let bounds = |e: &Envelope, k: f64| -> [AxisBounds; 4] {
            let horizontal = |j: usize, tilt: usize| AxisBounds {
                p: k * e.pose[j],
                v: k * e.rate[j],
                a: k * e.accel[j],
                tilt: (k * e.pose[tilt]).min(cue.tilt_max),
                tilt_rate: (k * e.rate[tilt]).min(cue.tilt_rate_max),
                tilt_acc: k * e.accel[tilt],
            };
            let single = |j: usize| AxisBounds {
                p: k * e.pose[j],
                v: k * e.rate[j],
                a: k * e.accel[j],
                ..AxisBounds::default()
            };
            [horizontal(0, 4), horizontal(1, 3), single(2), single(5)]
        };
        let tracks =
            [Track::Force { tilt: true }, Track::Force { tilt: true }, Track::Force { tilt: false }, Track::Rate];
        let safe = bounds(&e, 1.0);
        let reach_bounds = bounds(&e, cue.reach);
        let [ax, ay, az, ayaw] = std::array::from_fn(|i| axis(tracks[i], safe[i]));
        let axes = [ax?, ay?, az?, ayaw?];
        let [wx, wy, wz, wyaw] = std::array::from_fn(|i| axis(tracks[i], reach_bounds[i]));
        let wide = [wx?, wy?, wz?, wyaw?];
        let r = &reach_bounds;
        let reach = Envelope {
            pose: [r[0].p, r[1].p, r[2].p, r[1].tilt, r[0].tilt, r[3].p],
            rate: [r[0].v, r[1].v, r[2].v, r[1].tilt_rate, r[0].tilt_rate, r[3].v],
            accel: [r[0].a, r[1].a, r[2].a, r[1].tilt_acc, r[0].tilt_acc, r[3].a],
        };
        Ok(Self {
            envelope: e,
            reach,
            axes,
            wide,
            backup: Backup::new(safe, reach_bounds, dt),
            slow: [0.0; 4],
            safe_state: true,
            slow_gain: 1.0 - (-dt / cue.slow_time).exp(),
            ahead: (cue.preview > 0.0)
                .then(|| PreviewBlocks::new(cue.horizon_points, cue.horizon, dt, cue.preview, cue.reference_time)),
            slope: Slope::new(cue, dt),
            tws: TailWorkspace::new(&tight),
            tight,
            ws: Workspace::new(model),
            bends: Bends::new(model),
            model: model.clone(),
        })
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

    /// Constraint rows active in the last step's MPC plans (the reach's and
    /// the safe box's), over the axes (0 for the classical algorithm).
    pub fn active_constraints(&self) -> usize {
        self.mpc.as_ref().map_or(0, |m| m.axes.iter().chain(&m.wide).map(AxisMpc::active).sum())
    }

    /// The sgp algorithm's safe motion envelope (none for the classical).
    pub fn envelope(&self) -> Option<&Envelope> {
        self.mpc.as_ref().map(|m| &m.envelope)
    }

    /// The sgp algorithm's safe and reach bounds per axis and its brake law
    /// (none for the classical).
    pub fn backup(&self) -> Option<&Backup> {
        self.mpc.as_ref().map(|m| &m.backup)
    }

    /// The sgp algorithm's reach: the bounds of its checked plans, which
    /// every cued sample is within (none for the classical).
    pub fn reach(&self) -> Option<&Envelope> {
        self.mpc.as_ref().map(|m| &m.reach)
    }

    /// The solution on the model of `cued`, the sample the last
    /// [`CueWorkspace::step`] of the sgp algorithm returned, when its check
    /// on the model found it clear (no [`CueFlags::BREACH`]): the step
    /// solved it already (the tail's first sample, or its own solve of the
    /// emitted sample), and this is that solution, the same to the bit as
    /// `substructure::solve` of `cued.sample` on the model gives, within its
    /// stroke and every limit. None for the classical algorithm, a breach,
    /// or before the first step since the last reset (solve it then).
    pub fn clear_solution(&self, cued: &CueSample) -> Option<&Solution> {
        let m = self.mpc.as_ref().filter(|_| self.steps > 0 && !cued.flags.has(CueFlags::BREACH))?;
        // As `emitted_clear` chose: the tail's first sample when it is this
        // one to the bit, else the workspace that solved this one.
        Some(match m.tws.first_clear() {
            Some((first, sol)) if first.same_motion_bits(&cued.sample) => sol,
            _ => m.ws.solution(),
        })
    }

    /// Back to the neutral pose at rest, the vehicle taken as at rest before
    /// the next sample (every filter state zero).
    pub fn reset(&mut self) {
        self.state = Bank::default();
        if let Some(m) = self.mpc.as_mut() {
            m.axes.iter_mut().chain(m.wide.iter_mut()).for_each(AxisMpc::reset);
            m.slow = [0.0; 4];
            m.safe_state = true;
            if let Some(s) = m.slope.as_mut() {
                s.reset();
            }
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

    /// The sgp algorithm's step (`docs/cueing.md` section 5): each axis's
    /// MPC plans within the reach; the plan is taken when its sample and
    /// its brake tail are clear (`cue_backup`), else the safe box's MPCs
    /// plan (flag `governed`) when the state is in the safe invariant set,
    /// else the brake law acts (flag `held`). The sample is the state now
    /// with the input chosen; the axes advance one step. With `ahead`
    /// (the drive's preview and this sample's index in it) the MPCs track
    /// the previewed reference per block, else the causal prediction.
    fn predictive(&mut self, u: &[f64; 6], t: f64, ahead: Option<(&Preview, usize)>) -> (Sample, u32) {
        let Some(m) = self.mpc.as_mut() else { return (Sample::at_rest(t, self.neutral), 0) };
        // References: fx, fy, fz - g (gain applied), the yaw rate.
        let refs = [u[0], u[1], u[2], u[5]];
        for (s, r) in m.slow.iter_mut().zip(refs) {
            *s += m.slow_gain * (r - *s);
        }
        let slow = m.slow;
        // The previewed references per axis and block.
        let mut blocks = [[0.0; MAX_BLOCKS]; 4];
        let ahead = match (ahead, m.ahead.as_ref(), m.slope.as_mut()) {
            (Some((preview, now)), Some(pb), _) => {
                pb.references(preview, now, &slow, &mut blocks);
                Some(pb.blocks())
            }
            (_, _, Some(s)) => Some(s.predict(&refs, &slow, &mut blocks)),
            _ => None,
        };
        let plan = |mpc: &mut AxisMpc, i: usize| match ahead {
            Some(n) => mpc.plan_ahead(&blocks[i][..n]),
            None => mpc.plan(refs[i], slow[i]),
        };
        let states: States = std::array::from_fn(|i| m.axes[i].state);
        for (w, a) in m.wide.iter_mut().zip(&m.axes) {
            w.state = a.state;
            w.input = a.input;
        }
        let mut flags = 0;
        let mut inputs: Inputs = [[0.0; 2]; 4];
        for (i, (w, u)) in m.wide.iter_mut().zip(inputs.iter_mut()).enumerate() {
            flags |= match plan(w, i) {
                Plan::Full => 0,
                Plan::Next => CueFlags::GOVERNED,
                Plan::Brake => CueFlags::HELD,
            };
            *u = w.input;
        }
        let checked = m.backup.verified(&m.tight, &mut m.tws, &self.frame, &states, &inputs);
        // The safe box plans when the plan is refused and the state is in
        // its invariant set: by the numbers, or as its own last answer.
        let safe_state = !checked && (m.safe_state || m.backup.in_safe(&states));
        m.safe_state = safe_state;
        if !checked {
            if safe_state {
                flags = CueFlags::GOVERNED;
                for (i, (ax, u)) in m.axes.iter_mut().zip(inputs.iter_mut()).enumerate() {
                    if plan(ax, i) == Plan::Brake {
                        flags |= CueFlags::HELD;
                    }
                    *u = ax.input;
                }
            } else {
                flags = CueFlags::HELD;
                inputs = m.backup.brake(&states);
            }
        }
        for (ax, u) in m.axes.iter_mut().zip(&inputs) {
            ax.input = *u;
        }
        let sample = axes_sample(&self.frame, t, &states, &inputs);
        // Solved and checked on the model itself (the plan's own solve reused).
        if !emitted_clear(&m.model, &m.bends, &mut m.ws, &m.tws, &sample) {
            flags |= CueFlags::BREACH;
        }
        m.axes.iter_mut().for_each(AxisMpc::advance);
        (sample, flags)
    }

    /// Cues one vehicle sample: the next platform sample. A NaN or infinite
    /// value is refused with the state kept. Allocation-free. Causal: the
    /// live path (the daemon's `cue` kind), whatever `[cueing] preview` says.
    pub fn step(&mut self, vehicle: &VehicleSample) -> Result<CueSample, CueError> {
        self.step_with(vehicle, None)
    }

    /// The references of the sgp algorithm's axes over a whole drive, for
    /// [`CueWorkspace::step_ahead`] (built once per drive: it allocates);
    /// [`CueError::NonFinite`] naming the column of the first NaN or
    /// infinite value.
    pub fn preview(&self, motion: &VehicleMotion) -> Result<Preview, CueError> {
        let mut values = Vec::with_capacity(motion.samples.len());
        for v in &motion.samples {
            if let Some(k) = v.first_non_finite() {
                return Err(CueError::NonFinite { column: VEHICLE_COLUMNS[k] });
            }
            let (u, _) = self.input(v);
            values.push([u[0], u[1], u[2], u[5]]);
        }
        Ok(Preview::new(&values, motion.dt))
    }

    /// Cues sample `now` of the drive whose references are `preview`
    /// ([`CueWorkspace::preview`] of it, at this workspace's gain and step):
    /// as [`CueWorkspace::step`], the sgp algorithm's MPCs tracking the
    /// drive's future over `[cueing] preview` seconds (causal when it is 0).
    /// Allocation-free.
    pub fn step_ahead(
        &mut self,
        vehicle: &VehicleSample,
        preview: &Preview,
        now: usize,
    ) -> Result<CueSample, CueError> {
        self.step_with(vehicle, Some((preview, now)))
    }

    fn step_with(&mut self, vehicle: &VehicleSample, ahead: Option<(&Preview, usize)>) -> Result<CueSample, CueError> {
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
                let (s, flags) = self.predictive(&u, t, ahead);
                (self.state, s, false, flags, 1.0)
            }
        };
        self.state = bank;
        self.steps += 1;
        let flags = CueFlags(flags | if clipped { CueFlags::TILT_CLIPPED } else { 0 });
        Ok(CueSample { sample, delivered: delivered(self.g, &self.cue.head, &sample), flags, kappa })
    }
}

/// Cues every sample of `motion` from the neutral pose at rest; the sgp
/// algorithm with `cue.preview` > 0 tracks the drive's future over the
/// preview ([`CueWorkspace::step_ahead`]), else causally as the live step.
pub fn run(model: &Platform, cue: &Cueing, motion: &VehicleMotion) -> Result<Vec<CueSample>, CueError> {
    let mut cws = CueWorkspace::new(model, cue, motion.dt)?;
    if cue.preview > 0.0 && cue.algorithm == Algorithm::Sgp {
        let preview = cws.preview(motion)?;
        return motion.samples.iter().enumerate().map(|(k, v)| cws.step_ahead(v, &preview, k)).collect();
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flags_name_every_bit() {
        assert_eq!(CueFlags(0).name(), "ok");
        assert_eq!(CueFlags(CueFlags::TILT_CLIPPED | CueFlags::HELD).name(), "tilt_clipped+held");
    }
}
