//! The motion envelope of the sgp cueing algorithm (`docs/cueing.md`
//! section 5): per-axis bounds on the head point's translation, the
//! platform's angles and their rates and accelerations, found once per
//! workspace, within which every combination of them solves within the
//! stroke and every `[limits]` entry of the tightened model.
//!
//! The box is [p; v; a] with p = s_p P0, v = s_v V0 (+ the tilt rate limit),
//! a = s_a A0 for fixed shapes P0, V0, A0, the scales found in turn:
//! - s_p: the largest (bisection) at which every pose of the grid
//!   {-1, 0, 1}^6 (729 poses) solves at rest with no limit broken;
//! - s_v: at each grid pose the limb speeds are linear in the rates,
//!   d' = J x' (J from six solves), so the largest |d'_i| over the rate box is
//!   sum_j |J_ij| V_j exactly: s_v is the largest that keeps it within
//!   `speed_max`;
//! - s_a: at each grid pose tau is affine in the accelerations,
//!   tau = tau(x, x', 0) + M(x) x'' (M from six solves), so over the
//!   acceleration box tau_i ranges over tau_i(x, x', 0) +- sum_j |M_ij| A_j
//!   exactly; tau(x, x', 0) is taken at the 64 corners of the rate box
//!   (its velocity terms, small, are quadratic).
//!
//! What lies between grid poses is covered by the tightened model's margin;
//! every cued sample is also solved and checked (`CueFlags::BREACH`).

use nalgebra::{Matrix3, Vector3};

use crate::cue_backup::clear;
use crate::platform::Platform;
use crate::rotation::RpyTrig;
use crate::substructure;
use crate::trajectory::Sample;
use crate::workspace::Workspace;

/// The head point's frame: builds platform samples from the head point's
/// translation and the angles about the neutral pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeadFrame {
    /// The neutral pose (m, rad).
    pub neutral: [f64; 6],
    /// The head point, platform frame (m).
    pub head: [f64; 3],
    /// The head point at the neutral pose, world frame (m).
    pub head_neutral: Vector3<f64>,
}

impl HeadFrame {
    /// The frame of `head` about `neutral`.
    pub fn new(neutral: [f64; 6], head: [f64; 3]) -> Self {
        let trig = RpyTrig::new(&Vector3::new(neutral[3], neutral[4], neutral[5]));
        let head_neutral = Vector3::new(neutral[0], neutral[1], neutral[2]) + trig.matrix() * Vector3::from(head);
        Self { neutral, head, head_neutral }
    }

    /// The platform sample at time `t` of head translation p, p', p''
    /// (world, from the neutral head point, m) and angles, rates,
    /// accelerations (added to the neutral angles, rad): x_P = p_head - A_P r,
    /// x_P' = p_head' - omega x r_w, x_P'' = p_head'' - alpha x r_w - omega x (omega x r_w).
    /// The angles' sines and cosines by the library (`f64::sin_cos`): every
    /// emitted sample is built here.
    pub fn sample(&self, t: f64, p: [[f64; 3]; 3], ang: [[f64; 3]; 3]) -> Sample {
        self.sample_by(t, p, ang, RpyTrig::new).0
    }

    /// [`Self::sample`] with the angles' sines and cosines by
    /// [`crate::sincos::sin_cos3`] (fdlibm's method on SIMD lanes, within
    /// one unit in the last place of the library's, the same bits in every
    /// build): the brake tails' samples, which are checked, never emitted
    /// (`cue_backup`), at about a sixth of the library's cost (three calls,
    /// each saving and restoring the rounding mode). With the sample's
    /// rotation A_P, `RpyTrig::new_lanes` of its angles' `matrix()` bit for
    /// bit (the tail's limits check takes it: `cue_tail`).
    pub fn sample_lanes(&self, t: f64, p: [[f64; 3]; 3], ang: [[f64; 3]; 3]) -> (Sample, Matrix3<f64>) {
        self.sample_by(t, p, ang, RpyTrig::new_lanes)
    }

    /// The body of [`Self::sample`] and [`Self::sample_lanes`], the angles'
    /// sines and cosines by `trig`.
    #[inline(always)]
    fn sample_by(
        &self,
        t: f64,
        p: [[f64; 3]; 3],
        ang: [[f64; 3]; 3],
        trig: impl Fn(&Vector3<f64>) -> RpyTrig,
    ) -> (Sample, Matrix3<f64>) {
        let n = &self.neutral;
        let phi = Vector3::new(n[3] + ang[0][0], n[4] + ang[0][1], n[5] + ang[0][2]);
        let dphi = Vector3::from(ang[1]);
        let ddphi = Vector3::from(ang[2]);
        let trig = trig(&phi);
        let rot = trig.matrix();
        let q = trig.rate_matrix();
        let omega = rot * (q * dphi);
        let alpha = rot * (q * ddphi + trig.rate_matrix_dot(&dphi) * dphi);
        let r = rot * Vector3::from(self.head);
        let x = self.head_neutral + Vector3::from(p[0]) - r;
        let xd = Vector3::from(p[1]) - omega.cross(&r);
        let xdd = Vector3::from(p[2]) - alpha.cross(&r) - omega.cross(&omega.cross(&r));
        let sample = Sample {
            t,
            x: [x.x, x.y, x.z, phi.x, phi.y, phi.z],
            xd: [xd.x, xd.y, xd.z, dphi.x, dphi.y, dphi.z],
            xdd: [xdd.x, xdd.y, xdd.z, ddphi.x, ddphi.y, ddphi.z],
        };
        (sample, rot)
    }

    /// The sample of 6-vectors [translation (m), angles (rad)] of pose, rate, acceleration.
    pub fn sample6(&self, pose: &[f64; 6], rate: &[f64; 6], acc: &[f64; 6]) -> Sample {
        let split = |v: &[f64; 6]| ([v[0], v[1], v[2]], [v[3], v[4], v[5]]);
        let (p0, a0) = split(pose);
        let (p1, a1) = split(rate);
        let (p2, a2) = split(acc);
        self.sample(0.0, [p0, p1, p2], [a0, a1, a2])
    }
}

/// The envelope: per coordinate [x, y, z (m), roll, pitch, yaw (rad)] the
/// largest |value| of the pose, its rate and its acceleration.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Envelope {
    /// Pose bounds (m, rad).
    pub pose: [f64; 6],
    /// Rate bounds (m/s, rad/s).
    pub rate: [f64; 6],
    /// Acceleration bounds (m/s^2, rad/s^2).
    pub accel: [f64; 6],
}

/// The heave's share of the translation box (heave is not in the fidelity metric).
const Z_SHARE: f64 = 0.1;
/// The yaw's share of the tilt box.
const YAW_SHARE: f64 = 0.2;
/// The pose shapes tried: [translation, tilt] fractions of the stroke's
/// half width (z: half of it) and `tilt_max` (yaw: half of it).
const POSE_SHAPES: [[f64; 2]; 5] = [[1.0, 1.0], [0.4, 1.0], [0.15, 1.0], [0.05, 1.0], [0.4, 0.5]];
/// The fractions of the largest geometric pose box tried (room left for forces).
const POSE_FRACTIONS: [f64; 3] = [1.0, 0.7, 0.45];
/// Translational and yaw rate shape per unit s_v (m/s; yaw rad/s per m/s).
const RATE_SHAPE: [f64; 6] = [1.0, 1.0, 0.2, 0.0, 0.0, 0.5];
/// Largest s_v (m/s).
const RATE_MAX: f64 = 0.5;
/// Acceleration shape per unit s_a (m/s^2; angles rad/s^2 per m/s^2).
const ACCEL_SHAPE: [f64; 6] = [1.0, 1.0, 0.2, 0.3, 0.3, 0.2];
/// Largest s_a (m/s^2).
const ACCEL_MAX: f64 = 20.0;

/// The corner `k` (base 3 digits: -1, 0, 1) of the box `b`.
fn grid3(k: usize, b: &[f64; 6]) -> [f64; 6] {
    let mut out = [0.0; 6];
    let mut r = k;
    for (o, bj) in out.iter_mut().zip(b) {
        *o = ((r % 3) as f64 - 1.0) * bj;
        r /= 3;
    }
    out
}

/// The corner `k` < 64 of the box `b` (k = 64: its centre).
fn corner(k: usize, b: &[f64; 6]) -> [f64; 6] {
    std::array::from_fn(|j| {
        if k == 64 {
            0.0
        } else if k >> j & 1 == 1 {
            b[j]
        } else {
            -b[j]
        }
    })
}

/// How much a box delivers, to choose among shapes: the largest constant
/// acceleration held for 1 s and then braked at `a` within `p` (m/s^2),
/// plus half the tilt's g sin(tilt).
fn score(e: &Envelope, g: f64) -> f64 {
    let (p, a) = (e.pose[0].min(e.pose[1]), e.accel[0].min(e.accel[1]));
    // a1/2 + a1^2/(2a) <= p.
    let onset = if a > 0.0 { (a * (-0.5 + (0.25 + 2.0 * p / a).sqrt())).min(a) } else { 0.0 };
    onset + 0.5 * g * e.pose[3].min(e.pose[4]).sin()
}

/// The envelope of `frame` on the (tightened) `model` with tilt limits
/// `tilt_max` (rad) and `tilt_rate_max` (rad/s): of the boxes tried (the
/// shapes [`POSE_SHAPES`] at the fractions [`POSE_FRACTIONS`] of their
/// largest clear size), the one of the best [`score`]; `None` when none is
/// clear.
pub fn fit(model: &Platform, frame: &HeadFrame, tilt_max: f64, tilt_rate_max: f64) -> Option<Envelope> {
    let mut ws = Workspace::new(model);
    let half = model.stroke().map_or(0.5, |s| 0.5 * (s.max - s.min));
    let mut best: Option<(f64, Envelope)> = None;
    for [ft, fr] in POSE_SHAPES {
        let shape =
            [ft * half, ft * half, Z_SHARE * ft * half, fr * tilt_max, fr * tilt_max, YAW_SHARE * fr * tilt_max];
        let Some(s_p) = largest_pose_scale(model, &mut ws, frame, &shape) else { continue };
        for c in POSE_FRACTIONS {
            let pose = shape.map(|v| v * s_p * c);
            if let Some(e) = rates_and_accels(model, &mut ws, frame, pose, tilt_rate_max) {
                let sc = score(&e, model.gravity());
                if best.is_none_or(|(b, _)| sc > b) {
                    best = Some((sc, e));
                }
            }
        }
    }
    best.map(|(_, e)| e)
}

/// The largest s in [1e-3, 1] (bisection) at which every pose of the grid
/// {-1, 0, 1}^6 times s `shape` is clear at rest.
fn largest_pose_scale(model: &Platform, ws: &mut Workspace, frame: &HeadFrame, shape: &[f64; 6]) -> Option<f64> {
    let zero = [0.0; 6];
    let mut poses_clear = |s: f64| {
        let b = shape.map(|v| v * s);
        (0..729).all(|k| clear(model, ws, &frame.sample6(&grid3(k, &b), &zero, &zero)))
    };
    if !poses_clear(1e-3) {
        return None;
    }
    if poses_clear(1.0) {
        return Some(1.0);
    }
    let (mut lo, mut hi) = (1e-3, 1.0);
    for _ in 0..12 {
        let mid = 0.5 * (lo + hi);
        if poses_clear(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(lo)
}

/// The rate and acceleration bounds of the pose box `pose` (see the module doc).
fn rates_and_accels(
    model: &Platform,
    ws: &mut Workspace,
    frame: &HeadFrame,
    pose: [f64; 6],
    tilt_rate_max: f64,
) -> Option<Envelope> {
    let zero = [0.0; 6];
    let tilt_rate = [0.0, 0.0, 0.0, tilt_rate_max, tilt_rate_max, 0.0];
    // Speeds: d' = J x' at each grid pose.
    let mut s_v = RATE_MAX;
    let speed = model.limits().and_then(|l| l.speed);
    let mut jac = [[0.0; 6]; 6];
    if let Some(max) = speed {
        for k in 0..729 {
            let x = grid3(k, &pose);
            for j in 0..6 {
                let mut e = [0.0; 6];
                e[j] = 1.0;
                substructure::solve(model, ws, &frame.sample6(&x, &e, &zero)).ok()?;
                for (i, row) in jac.iter_mut().enumerate() {
                    row[j] = ws.solution().d_dot[i];
                }
            }
            for row in &jac {
                let fixed: f64 = (0..6).map(|j| row[j].abs() * tilt_rate[j]).sum();
                let per: f64 = (0..6).map(|j| row[j].abs() * RATE_SHAPE[j]).sum();
                if per > 0.0 {
                    s_v = s_v.min((max - fixed) / per);
                }
            }
        }
    }
    if s_v <= 0.0 {
        return None;
    }
    let rate: [f64; 6] = std::array::from_fn(|j| s_v * RATE_SHAPE[j] + tilt_rate[j]);
    let mut s_a = ACCEL_MAX;
    if let Some([flo, fhi]) = model.limits().and_then(|l| l.force) {
        let mut tau_m = [[0.0; 6]; 6];
        // The corners of the pose box and its centre.
        for k in 0..65 {
            let x = corner(k, &pose);
            substructure::solve(model, ws, &frame.sample6(&x, &zero, &zero)).ok()?;
            let base = ws.solution().tau;
            for j in 0..6 {
                let mut e = [0.0; 6];
                e[j] = 1.0;
                substructure::solve(model, ws, &frame.sample6(&x, &zero, &e)).ok()?;
                for (i, row) in tau_m.iter_mut().enumerate() {
                    row[j] = ws.solution().tau[i] - base[i];
                }
            }
            let (mut tmax, mut tmin) = ([f64::NEG_INFINITY; 6], [f64::INFINITY; 6]);
            for c in 0..64 {
                substructure::solve(model, ws, &frame.sample6(&x, &corner(c, &rate), &zero)).ok()?;
                for i in 0..6 {
                    tmax[i] = tmax[i].max(ws.solution().tau[i]);
                    tmin[i] = tmin[i].min(ws.solution().tau[i]);
                }
            }
            for i in 0..6 {
                let per: f64 = (0..6).map(|j| tau_m[i][j].abs() * ACCEL_SHAPE[j]).sum();
                if per > 0.0 {
                    s_a = s_a.min((fhi - tmax[i]) / per).min((tmin[i] - flo) / per);
                }
            }
        }
    }
    if s_a <= 0.0 {
        return None;
    }
    // No more speed than the box can brake: v^2 <= a p per axis.
    let accel = ACCEL_SHAPE.map(|v| v * s_a);
    let rate = std::array::from_fn(|j| {
        if RATE_SHAPE[j] > 0.0 && pose[j] > 0.0 {
            rate[j].min((accel[j] * pose[j]).sqrt())
        } else {
            rate[j]
        }
    });
    Some(Envelope { pose, rate, accel })
}
