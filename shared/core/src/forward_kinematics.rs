//! Forward kinematics: from the six limb lengths d (m) to the platform's
//! pose x = [x_P, y_P, z_P (m), phi_x, phi_y, phi_z (rad)], and from the
//! rates d', d'' to x', x''.
//!
//! Newton-Raphson on the inverse kinematics d_i(x) = |p + A_P b_i - a_i|.
//! Its Jacobian, row i (d(d_i)/dx): with r_i = A_P b_i, u_i the limb axis,
//!   d_i' = u_i . B_i' = u_i . (p' + omega x r_i) = u_i . p' + (r_i x u_i) . omega,
//! and omega (world) = A_P Q(phi) phi', so
//!   J_i = [u_i^T, (r_i x u_i)^T A_P Q] = [u_i^T, (Q^T (b_i x A_P^T u_i))^T].
//! The rates: J x' = d'; differentiating once more, d'' = J x'' + J' x', and
//! J' x' is the inverse kinematics' d_i'' at (x, x', x'' = 0), so
//!   x'' = J^-1 (d'' - d''|_{x''=0}).
//!
//! A Jacobian inverse is reused while it works (the chord method): a warm
//! start's steps use the previous answer's inverse as long as each shrinks
//! the largest length error at least [`FK_CHORD_RATIO`]-fold, and a step that
//! does not is undone and retaken with the Jacobian built where it started
//! (a full Newton step, damped by halving). After convergence, chord steps
//! polish the pose to rounding, and the Jacobian of the answer is built
//! once, for the rates, the condition and the next warm start. A warm start
//! that follows another on lengths moving along a smooth path starts from
//! the line through the last two answers (see [`forward_kinematics`]): on
//! case 1 that took a warm call from about 8,500 to 6,500 instructions
//! (callgrind, `scripts/instructions-report.sh`), with one Jacobian per
//! call as before.
//!
//! The Jacobian is solved in a dimensionless form, J~ = J S with
//! S = diag(1, 1, 1, 1/r, 1/r, 1/r), r the platform radius
//! ([`Platform::radius`]): its 1-norm condition is checked against
//! [`MAX_CONDITION`], as the inverse solve checks its platform system.
//!
//! The start: the previous solution (warm start, the real-time case), an
//! explicit pose, or [`default_guess`] (the platform level and centred above
//! the base at the height that matches the lengths), or the platform's home
//! pose when its file has a `[home]` table ([`Platform::home`],
//! [`FkWorkspace::set_home`]).

use nalgebra::{Matrix3, Vector3};

use crate::inverse6::{Inverse6, Mat6};
use crate::kinematics::{check_length, check_limbs, limb_kinematics, motion_from_trig};
use crate::lanes::{self, Simd, Vec3Lanes};
use crate::platform::{Platform, LIMBS};
use crate::rotation::{RpyTrig, SHORT_ANGLE_STEP, SMALL_ANGLE_STEP};
use crate::status::{SolveError, Status, MAX_CONDITION, SIN_MIN_PITCH_MARGIN};
use crate::trajectory::Sample;
use crate::workspace::Workspace;

/// Newton stops when every |d_i(x) - d_i| is at most this (m).
pub const FK_TOLERANCE: f64 = 1e-12;

/// Newton gives up after this many steps (a warm start needs 2-4, a cold
/// start from [`default_guess`] on the reference cases at most about 8).
pub const FK_MAX_ITERATIONS: u32 = 50;

/// A step that does not reduce the sum of squared length errors is halved,
/// at most this many times per step (a damped Newton step).
pub const FK_MAX_HALVINGS: u32 = 20;

/// The largest Newton step (before halving), in the scaled coordinates:
/// max(|dp_k| / r, |dphi_k|) <= this, r the platform radius (a longer
/// step is shortened along its direction): keeps a start far from the
/// answer, or lengths of no pose, from sending the angles round the circle.
pub const FK_MAX_STEP: f64 = 0.5;

/// A step with a Jacobian inverse built at an earlier iterate (or at the
/// previous answer: a chord step) is kept when it shrinks the largest length
/// error to at most this fraction; otherwise it is undone and the Jacobian is
/// built where the step started (a full Newton step). Building and inverting
/// the 6x6 costs about three chord steps, and one Jacobian carries a warm
/// start at 1-10 ms sample spacing to the answer.
pub const FK_CHORD_RATIO: f64 = 0.1;

/// Chord steps taken after convergence, while they shrink the residual,
/// before the Jacobian of the answer is built (see [`FK_POLISH_SKIP`]).
pub const FK_POLISH_CHORDS: u32 = 1;

/// The final Newton correction (the polish after convergence) is applied
/// without rebuilding the Jacobian when it is at most this, in the scaled
/// coordinates of [`FK_MAX_STEP`] (the Jacobian then moves by ~1e-14
/// relative, below what the rates can see).
pub const FK_POLISH_SKIP: f64 = 1e-14;

impl FkError {
    /// The status code of this failure (the inverse solve's where they
    /// apply).
    pub fn status(&self) -> Status {
        match self {
            FkError::NonFiniteInput { .. } => Status::NonFiniteInput,
            FkError::NotConverged { .. } => Status::NotConverged,
            FkError::SingularJacobian { .. } => Status::SingularJacobian,
            FkError::Pose(e) => e.status(),
            FkError::AssemblyMode { .. } => Status::AssemblyMode,
            FkError::NonFiniteResult => Status::NonFiniteResult,
        }
    }
}

/// The limb lengths and their rates to be turned into a pose.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LimbInput {
    /// Limb lengths d_i (m).
    pub d: [f64; LIMBS],
    /// Their rates d_i' (m/s).
    pub d_dot: [f64; LIMBS],
    /// Their second derivatives d_i'' (m/s^2).
    pub d_ddot: [f64; LIMBS],
}

impl LimbInput {
    /// Lengths only, at rest (x' and x'' come out zero).
    pub fn lengths(d: [f64; LIMBS]) -> Self {
        Self { d, ..Default::default() }
    }
}

/// Where Newton starts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Guess {
    /// The last solution of this workspace (the real-time case); the
    /// [`Guess::Default`] when there is none yet.
    Previous,
    /// This pose [x, y, z (m), phi_x, phi_y, phi_z (rad)].
    Pose([f64; 6]),
    /// [`default_guess`] (or the workspace's home pose, if set).
    Default,
}

/// The answer of one forward-kinematics call.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FkSolution {
    /// The pose (m, rad).
    pub x: [f64; 6],
    /// Its rate (m/s, rad/s: RPY angle rates).
    pub xd: [f64; 6],
    /// Its second derivative (m/s^2, rad/s^2).
    pub xdd: [f64; 6],
    /// Newton steps taken (chord steps included; the polish after
    /// convergence not).
    pub iterations: u32,
    /// max_i |d_i(x) - d_i| at the answer (m).
    pub residual: f64,
    /// 1-norm condition of the scaled Jacobian J~ at the answer.
    pub condition: f64,
}

/// Names one input number of a forward-kinematics call.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FkField {
    /// d[k] (0-based limb).
    D(u8),
    /// d'[k].
    DDot(u8),
    /// d''[k].
    DDdot(u8),
    /// guess[k] of an explicit [`Guess::Pose`].
    Guess(u8),
}

impl std::fmt::Display for FkField {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FkField::D(k) => write!(f, "d[{k}]"),
            FkField::DDot(k) => write!(f, "d_dot[{k}]"),
            FkField::DDdot(k) => write!(f, "d_ddot[{k}]"),
            FkField::Guess(k) => write!(f, "guess[{k}]"),
        }
    }
}

/// Why forward kinematics has no answer. `Copy`, allocation-free.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum FkError {
    /// An input number is NaN or infinite.
    #[error("input {field} is not finite")]
    NonFiniteInput {
        /// Which one.
        field: FkField,
    },
    /// Newton did not reach [`FK_TOLERANCE`] within [`FK_MAX_ITERATIONS`]
    /// (the lengths may belong to no pose at all).
    #[error("no convergence after {iterations} steps: length residual {residual:e} m")]
    NotConverged {
        /// Steps taken.
        iterations: u32,
        /// max_i |d_i(x) - d_i| at the last iterate (m; NaN if it overflowed).
        residual: f64,
    },
    /// The Jacobian was singular or worse conditioned than [`MAX_CONDITION`]
    /// at an iterate or at the answer (a singular pose of the mechanism).
    #[error("singular Jacobian: condition number {condition:e} (> {MAX_CONDITION:e}) after {iterations} steps")]
    SingularJacobian {
        /// 1-norm condition of J~ (infinite when exactly singular).
        condition: f64,
        /// Steps taken when it was met.
        iterations: u32,
    },
    /// A status of the inverse kinematics: a length given is too short or
    /// outside the stroke (`LimbTooShort`, `OutOfStroke`, found before any
    /// iteration), or the pose found (or an iterate on the way, for the
    /// pitch) has a status of its own (pitch near +-90 deg, a limb vertical).
    #[error("{0}")]
    Pose(SolveError),
    /// Newton converged, but to another assembly mode than its start: the
    /// platform's centre crossed the base plane (the mirror pose below the
    /// base), or the platform's z axis turned over. The pose found is given.
    #[error("converged to another assembly mode than the guess: {x:?}")]
    AssemblyMode {
        /// The pose found (m, rad).
        x: [f64; 6],
    },
    /// The inputs were finite but so large that a result overflowed.
    #[error("a result is not finite (inputs too large)")]
    NonFiniteResult,
}

/// The forward-kinematics workspace: the Newton state and an inverse
/// kinematics [`Workspace`], built once from the model. Nothing allocates
/// after [`FkWorkspace::new`].
#[derive(Debug, Clone)]
pub struct FkWorkspace {
    /// The inverse kinematics at the answer, with its rates, after a call
    /// whose answer came near a limb limit (a limb length within 1e-9
    /// relative of [`crate::status::MIN_LIMB_LENGTH`] or the stroke, or a
    /// limb within that of [`crate::status::MIN_LIMB_TILT`]): the limb
    /// checks of the inverse kinematics then decide, with their details.
    /// Elsewhere the rates come from the last evaluation's axes and arms
    /// (see [`forward_kinematics`]) and this is not written.
    pub ik: Workspace,
    /// The scaled Jacobian J~ = J S of the last iterate, row-major.
    pub jacobian: Mat6,
    /// Its inverse (or, at a warm start's first steps, the inverse
    /// extrapolated along the path from the last two answers').
    pub inverse: Inverse6,
    /// The current iterate.
    pub x: [f64; 6],
    /// d - d(x) at the current iterate (m).
    pub residual: [f64; 6],
    /// The limb axes u_i at the current iterate (world frame).
    u: Vec3Lanes,
    /// r_i = A_P b_i at the current iterate (m).
    r: Vec3Lanes,
    /// 1 / d_i(x) at the current iterate (1/m).
    inv_len: [f64; LIMBS],
    /// The last successful solution (the warm start), if any.
    previous: Option<[f64; 6]>,
    /// A home pose that replaces [`default_guess`], if set.
    home: Option<[f64; 6]>,
    /// `inverse` holds J~^-1 at `previous` (the last call succeeded): a
    /// warm start's first Newton step uses it instead of inverting again.
    inverse_at_previous: bool,
    /// The answer before `previous`, when `previous` came from a warm start
    /// that followed it (two answers of one chain): the predictor's other
    /// point.
    before_previous: Option<[f64; 6]>,
    /// The answer before `before_previous`, when all three are one chain:
    /// the quadratic predictor's third point.
    third: Option<[f64; 6]>,
    /// The lengths `previous`, `before_previous` and `third` answered (m).
    previous_d: [f64; LIMBS],
    before_previous_d: [f64; LIMBS],
    third_d: [f64; LIMBS],
    /// J~^-1 at `before_previous`, when `inverse_before_valid`: a warm start
    /// that predicts its start along the path starts with the inverse
    /// extrapolated from it and the previous answer's.
    inverse_before: Inverse6,
    inverse_before_valid: bool,
    /// The angles whose trig `evaluate` last computed in full
    /// (`RpyTrig::new_lanes`), and that trig: an iterate within
    /// [`SMALL_ANGLE_STEP`] of them takes its trig by [`RpyTrig::step`] from
    /// there (always one step from a full evaluation: no error adds up).
    /// Kept from call to call along a warm chain, reset by every other call
    /// (a cold answer does not depend on the calls before it).
    trig_base: Option<([f64; 3], RpyTrig)>,
    /// The assembly mode of `previous` ([`assembly_mode`]).
    previous_mode: (bool, bool),
    /// The answer of the last successful call.
    pub solution: FkSolution,
}

impl FkWorkspace {
    /// A workspace for `model`; its cold start is the model's home pose
    /// ([`Platform::home`]) if it has one, else [`default_guess`].
    pub fn new(model: &Platform) -> Self {
        Self {
            ik: Workspace::new(model),
            jacobian: [[0.0; 6]; 6],
            inverse: Inverse6::default(),
            x: [0.0; 6],
            residual: [0.0; 6],
            u: Vec3Lanes::default(),
            r: Vec3Lanes::default(),
            inv_len: [0.0; LIMBS],
            previous: None,
            home: model.home(),
            inverse_at_previous: false,
            before_previous: None,
            third: None,
            previous_d: [0.0; LIMBS],
            before_previous_d: [0.0; LIMBS],
            third_d: [0.0; LIMBS],
            inverse_before: Inverse6::default(),
            inverse_before_valid: false,
            trig_base: None,
            previous_mode: (true, true),
            solution: FkSolution::default(),
        }
    }

    /// The home pose that [`Guess::Default`] starts from instead of
    /// [`default_guess`] (by default the platform file's `[home]`); `None`
    /// makes it the derived default.
    pub fn set_home(&mut self, home: Option<[f64; 6]>) {
        self.home = home;
    }

    /// Forgets the warm start: the next [`Guess::Previous`] starts cold.
    pub fn reset(&mut self) {
        self.previous = None;
        self.trig_base = None;
        self.before_previous = None;
        self.third = None;
    }

    /// The warm start [`Guess::Previous`] would use, if any.
    pub fn previous(&self) -> Option<[f64; 6]> {
        self.previous
    }

    /// The answer of the last successful call.
    pub fn solution(&self) -> &FkSolution {
        &self.solution
    }
}

/// The default start for lengths `d`: no rotation, the centroid of the
/// platform joints above the centroid of the base joints, at the height z_P
/// for which the mean square limb length equals that of `d` (a closed form:
/// with c_i = b_iz - a_iz and h_i the horizontal joint distances,
/// mean((z + c_i)^2) = mean(d_i^2) - mean(h_i^2)); z_P on the base plane
/// when the lengths are too short for any level pose.
pub fn default_guess(model: &Platform, d: &[f64; LIMBS]) -> [f64; 6] {
    let n = LIMBS as f64;
    let mut a_mean = Vector3::zeros();
    let mut b_mean = Vector3::zeros();
    for i in 0..LIMBS {
        a_mean += model.base_joint(i);
        b_mean += model.platform_joint(i);
    }
    a_mean /= n;
    b_mean /= n;
    let p_xy = a_mean - b_mean;
    let (mut d2, mut h2, mut c1, mut c2) = (0.0, 0.0, 0.0, 0.0);
    for i in 0..LIMBS {
        let a = model.base_joint(i);
        let b = model.platform_joint(i);
        let (hx, hy) = (p_xy.x + b.x - a.x, p_xy.y + b.y - a.y);
        let c = b.z - a.z;
        d2 += d[i] * d[i];
        h2 += hx * hx + hy * hy;
        c1 += c;
        c2 += c * c;
    }
    let (d2, h2, c1, c2) = (d2 / n, h2 / n, c1 / n, c2 / n);
    // mean((z + c)^2) = z'^2 + var(c), z' = z + mean(c).
    let z = -c1 + (d2 - h2 - (c2 - c1 * c1)).max(0.0).sqrt();
    [p_xy.x, p_xy.y, z, 0.0, 0.0, 0.0]
}

/// Checks the input: finite (the first bad number in column order: d, d',
/// d''), every length > [`crate::status::MIN_LIMB_LENGTH`] and within the
/// stroke (the lowest limb first).
#[inline(always)]
pub fn check_input(model: &Platform, input: &LimbInput) -> Result<(), FkError> {
    // The first bad number in column order: every d, then d', then d''.
    // Every number and length at once, branch-free (v * 0 is 0 for a finite
    // v and NaN else; the comparisons of `check_length`); only an input that
    // fails looks for its first failure.
    let (lo, hi) = model.stroke().map_or((f64::NEG_INFINITY, f64::INFINITY), |s| (s.min, s.max));
    let mut zero = 0.0;
    let mut bad = false;
    for k in 0..LIMBS {
        let d = input.d[k];
        zero += d * 0.0 + input.d_dot[k] * 0.0 + input.d_ddot[k] * 0.0;
        bad |= (d <= crate::status::MIN_LIMB_LENGTH) | (d < lo) | (d > hi);
    }
    if zero == 0.0 && !bad {
        return Ok(());
    }
    type Group<'a> = (&'a [f64; LIMBS], fn(u8) -> FkField);
    let groups: [Group; 3] = [(&input.d, FkField::D), (&input.d_dot, FkField::DDot), (&input.d_ddot, FkField::DDdot)];
    for (values, field) in groups {
        if let Some(k) = values.iter().position(|v| !v.is_finite()) {
            return Err(FkError::NonFiniteInput { field: field(k as u8) });
        }
    }
    for k in 0..LIMBS {
        check_length(model, k, input.d[k]).map_err(FkError::Pose)?;
    }
    Ok(())
}

/// Which side of the base the platform is on, and which way up: the
/// assembly mode, as far as the flags of [`FkError::AssemblyMode`] go.
/// (z_P above the mean base joint height, platform z axis pointing up.)
pub fn assembly_mode(model: &Platform, x: &[f64; 6]) -> (bool, bool) {
    mode_of(model, x[2], &RpyTrig::new(&Vector3::new(x[3], x[4], x[5])))
}

/// [`assembly_mode`] of a pose with height `z` (m) and angles' trig `t`.
#[inline(always)]
fn mode_of(model: &Platform, z: f64, t: &RpyTrig) -> (bool, bool) {
    let base_z = crate::lanes::sum(&model.base_lanes.z) / LIMBS as f64;
    // A_P[2][2] = cos(phi_x) cos(phi_y): the platform z axis's vertical component.
    (z > base_z, t.cx * t.cy > 0.0)
}

/// Evaluates the lengths at `fws.x`: the residual d - d(x), the axes and the
/// arms, all six limbs at once (by lane, so that it vectorizes). Returns
/// max |residual|, the sum of squares and the angles' trig, or the pitch
/// status.
#[inline(always)]
fn evaluate(model: &Platform, fws: &mut FkWorkspace, d: &[f64; LIMBS]) -> Result<(f64, f64, RpyTrig), FkError> {
    let x = &fws.x;
    let phi = [x[3], x[4], x[5]];
    // From the last full evaluation when the angles moved little (one test
    // of all three; a NaN takes the full path).
    // The largest step; NaN when an angle is NaN (f64::max would pass it).
    let far = |base: &[f64; 3]| {
        (0..3).fold(0.0f64, |m, k| {
            let v = (phi[k] - base[k]).abs();
            if v > m || v.is_nan() {
                v
            } else {
                m
            }
        })
    };
    let trig = match fws.trig_base {
        Some((base, t)) if far(&base) <= SHORT_ANGLE_STEP => t.step_short(std::array::from_fn(|k| phi[k] - base[k])),
        Some((base, t)) if far(&base) <= SMALL_ANGLE_STEP => t.step(std::array::from_fn(|k| phi[k] - base[k])),
        _ => {
            let t = RpyTrig::new_lanes(&Vector3::new(phi[0], phi[1], phi[2]));
            fws.trig_base = Some((phi, t));
            t
        }
    };
    if trig.cy.abs() < SIN_MIN_PITCH_MARGIN || trig.cy.is_nan() {
        return Err(FkError::Pose(SolveError::PitchSingular { pitch: x[4] }));
    }
    let rot = trig.matrix();
    let m = |r: usize, c: usize| rot[(r, c)];
    let (m00, m01, m02, m10, m11, m12, m20, m21, m22) =
        (m(0, 0), m(0, 1), m(0, 2), m(1, 0), m(1, 1), m(1, 2), m(2, 0), m(2, 1), m(2, 2));
    let (px, py, pz) = (x[0], x[1], x[2]);
    let (jp, base) = (&model.joint_lanes, &model.base_lanes);
    let (u, r, inv_len) = (&mut fws.u, &mut fws.r, &mut fws.inv_len);
    lanes::each_lane!(|i| {
        // r = A_P b_i; e = p + r - a_i; u = e / |e|.
        let (bx, by, bz) = (jp.x[i], jp.y[i], jp.z[i]);
        let rx = m00 * bx + m01 * by + m02 * bz;
        let ry = m10 * bx + m11 * by + m12 * bz;
        let rz = m20 * bx + m21 * by + m22 * bz;
        let ex = px + rx - base.x[i];
        let ey = py + ry - base.y[i];
        let ez = pz + rz - base.z[i];
        let len = (ex * ex + ey * ey + ez * ez).sqrt();
        let inv = 1.0 / len;
        (r.x[i], r.y[i], r.z[i]) = (rx, ry, rz);
        (u.x[i], u.y[i], u.z[i]) = (ex * inv, ey * inv, ez * inv);
        inv_len[i] = inv;
        fws.residual[i] = d[i] - len;
    });
    let (mut max, mut sq, mut nan) = (0.0f64, 0.0, false);
    for &res in &fws.residual {
        max = if res.abs() > max { res.abs() } else { max };
        // A NaN residual must not pass as small: the maximum is then NaN.
        nan |= res.is_nan();
        sq += res * res;
    }
    Ok((if nan { f64::NAN } else { max }, sq, trig))
}

/// Builds J~ at the current iterate from the stored axes and arms and
/// inverts it; its condition, or the singular status.
#[inline(always)]
fn jacobian<const AVX2: bool>(
    model: &Platform,
    fws: &mut FkWorkspace,
    trig: &RpyTrig,
    iterations: u32,
) -> Result<f64, FkError> {
    // (r x u)^T A_P Q / r = ((A_P Q)^T (r x u))^T / r, with (A_P Q) / r
    // formed once, all six limbs at once (by lane).
    let aq = rotation_times_rate_matrix(trig, 1.0 / model.radius());
    let (u, r) = (&fws.u, &fws.r);
    let mut w = [[0.0; LIMBS]; 3];
    // A_P Q's entries as numbers of their own, each product written out (a
    // loop over k indexing the matrix in the lane loop kept it scalar).
    let [a00, a01, a02, a10, a11, a12, a20, a21, a22] =
        [aq[(0, 0)], aq[(0, 1)], aq[(0, 2)], aq[(1, 0)], aq[(1, 1)], aq[(1, 2)], aq[(2, 0)], aq[(2, 1)], aq[(2, 2)]];
    let [w0, w1, w2] = &mut w;
    lanes::each_lane!(|i| {
        let cx = r.y[i] * u.z[i] - r.z[i] * u.y[i];
        let cy = r.z[i] * u.x[i] - r.x[i] * u.z[i];
        let cz = r.x[i] * u.y[i] - r.y[i] * u.x[i];
        w0[i] = a00 * cx + a10 * cy + a20 * cz;
        w1[i] = a01 * cx + a11 * cy + a21 * cz;
        w2[i] = a02 * cx + a12 * cy + a22 * cz;
    });
    let mut column_sum = [0.0; 6];
    lanes::each_lane!(|i| {
        let row = [u.x[i], u.y[i], u.z[i], w[0][i], w[1][i], w[2][i]];
        for c in 0..6 {
            column_sum[c] += row[c].abs();
        }
        fws.jacobian[i] = row;
    });
    let singular = |condition| FkError::SingularJacobian { condition, iterations };
    if !fws.inverse.compute_in::<AVX2>(&fws.jacobian) {
        return Err(singular(f64::INFINITY));
    }
    let norm = column_sum.iter().fold(0.0, |m: f64, &s| m.max(s));
    let condition = norm * fws.inverse.norm1();
    if condition.is_nan() || condition > MAX_CONDITION {
        return Err(singular(condition));
    }
    Ok(condition)
}

/// A_P Q scale, written out over Q's non-zero entries (Q = [1, 0, -s_y;
/// 0, c_x, s_x c_y; 0, -s_x, c_x c_y]): nalgebra's 3x3 product was a call
/// of its own, not inlined into the builds (about 120 instructions per
/// call, callgrind), and multiplied the zeros too (a + b 0 is a: the
/// same sums less their zero terms).
#[inline(always)]
fn rotation_times_rate_matrix(trig: &RpyTrig, scale: f64) -> Matrix3<f64> {
    let a = trig.matrix();
    let (q02, q12, q21, q22) = (-trig.sy, trig.sx * trig.cy, -trig.sx, trig.cx * trig.cy);
    // Row by row, in a loop (a closure, without the build's target
    // feature, was not inlined either).
    let mut m = [[0.0; 3]; 3];
    for (r, row) in m.iter_mut().enumerate() {
        let (a0, a1, a2) = (a[(r, 0)], a[(r, 1)], a[(r, 2)]);
        *row = [a0 * scale, (a1 * trig.cx + a2 * q21) * scale, (a0 * q02 + a1 * q12 + a2 * q22) * scale];
    }
    let [[m00, m01, m02], [m10, m11, m12], [m20, m21, m22]] = m;
    Matrix3::new(m00, m01, m02, m10, m11, m12, m20, m21, m22)
}

/// Whether every limb of the last evaluation clears the limb checks of the
/// inverse kinematics (`check_limbs`: length above
/// [`crate::status::MIN_LIMB_LENGTH`], within the stroke, more than
/// [`crate::status::MIN_LIMB_TILT`] from the vertical) by at least 1e-9
/// relative: then `check_limbs` at the answer (at most [`FK_POLISH_SKIP`]
/// away, its lengths and tilts within ~1e-14 of these) passes too, and is not
/// run. One branch-free test of all six limbs; a NaN clears it, as it passes
/// `check_limbs` (the final finiteness test refuses it).
#[inline(always)]
fn limbs_clear(model: &Platform, fws: &FkWorkspace, d: &[f64; LIMBS]) -> bool {
    const MARGIN: f64 = 1e-9;
    let (lo, hi) = model.stroke().map_or((f64::NEG_INFINITY, f64::INFINITY), |s| (s.min, s.max));
    let tilt = crate::status::SIN_MIN_LIMB_TILT * (1.0 + MARGIN);
    let u = &fws.u;
    let mut near = false;
    lanes::each_lane!(|i| {
        // The length d(x) = d - residual, and sin(tilt)^2 = u_x^2 + u_y^2.
        let len = d[i] - fws.residual[i];
        let (low, high) = (len * (1.0 - MARGIN), len * (1.0 + MARGIN));
        let sin2 = u.x[i] * u.x[i] + u.y[i] * u.y[i];
        near |= (low <= crate::status::MIN_LIMB_LENGTH) | (low < lo) | (high > hi) | (sin2 < tilt * tilt);
    });
    !near
}

/// d_i'' at (x, x', x'' = 0) for every limb (m/s^2), the J' x' of the rates,
/// from the axes u_i, arms r_i and 1/d_i of the last evaluation and the
/// angles' trig there: with omega = A_P Q phi' and alpha = A_P Q' phi'
/// (world; phi'' = 0), B_i' = p' + omega x r_i, B_i'' = alpha x r_i +
/// omega x (omega x r_i), and
///   d_i'' = u_i . B_i'' + |u_i x B_i'|^2 / d_i
/// (the inverse kinematics' u . B'' + d (theta'^2 + sin^2(theta) phi'^2):
/// the transverse velocity squared over the length).
#[inline(always)]
fn length_accelerations(fws: &FkWorkspace, trig: &RpyTrig, xd: &[f64; 6]) -> [f64; LIMBS] {
    let dphi = Vector3::new(xd[3], xd[4], xd[5]);
    let rot = trig.matrix();
    let w = rot * (trig.rate_matrix() * dphi);
    let al = rot * (trig.rate_matrix_dot(&dphi) * dphi);
    let (u, r) = (&fws.u, &fws.r);
    let mut out = [0.0; LIMBS];
    lanes::each_lane!(|i| {
        let (rx, ry, rz) = (r.x[i], r.y[i], r.z[i]);
        let (ux, uy, uz) = (u.x[i], u.y[i], u.z[i]);
        let (wrx, wry, wrz) = (w.y * rz - w.z * ry, w.z * rx - w.x * rz, w.x * ry - w.y * rx);
        let (bdx, bdy, bdz) = (xd[0] + wrx, xd[1] + wry, xd[2] + wrz);
        let bddx = (al.y * rz - al.z * ry) + (w.y * wrz - w.z * wry);
        let bddy = (al.z * rx - al.x * rz) + (w.z * wrx - w.x * wrz);
        let bddz = (al.x * ry - al.y * rx) + (w.x * wry - w.y * wrx);
        let (cx, cy, cz) = (uy * bdz - uz * bdy, uz * bdx - ux * bdz, ux * bdy - uy * bdx);
        out[i] = (ux * bddx + uy * bddy + uz * bddz) + (cx * cx + cy * cy + cz * cz) * fws.inv_len[i];
    });
    out
}

/// dx = S J~^-1 v.
#[inline(always)]
fn solve_scaled(model: &Platform, fws: &FkWorkspace, v: &[f64; 6]) -> [f64; 6] {
    let mut y = fws.inverse.solve(v);
    let inv_radius = 1.0 / model.radius();
    for v in &mut y[3..] {
        *v *= inv_radius;
    }
    y
}

/// Forward kinematics: the pose, rate and acceleration of the platform whose
/// limbs have the lengths and rates of `input`, by Newton from `guess`.
/// Writes [`FkWorkspace::solution`]; on success the answer becomes the next
/// warm start. The rates: x' = S J~^-1 d' and x'' = S J~^-1 (d'' - J' x'),
/// with J' x' (`length_accelerations`) and the limb checks at the answer from
/// the last evaluation's axes and arms; near a limb limit the inverse
/// kinematics at the answer (`fws.ik`) checks the limbs instead.
/// Allocation-free. Runs the AVX2 build where the CPU has it, else the
/// portable one; both give the same bits ([`Simd`]).
#[inline]
pub fn forward_kinematics(
    model: &Platform,
    fws: &mut FkWorkspace,
    input: &LimbInput,
    guess: Guess,
) -> Result<(), FkError> {
    forward_kinematics_with(Simd::Avx2, model, fws, input, guess)
}

crate::lanes::single_builds! {
    /// [`forward_kinematics`] by the build `simd` runs for the single solves
    /// ([`Simd::single_avx2`]): the benchmarks and the tests compare the builds.
    pub fn forward_kinematics_with, forward_kinematics_avx2 => forward_kinematics_lanes(
        model: &Platform,
        fws: &mut FkWorkspace,
        input: &LimbInput,
        guess: Guess,
    ) -> Result<(), FkError>
}

/// The body of [`forward_kinematics`], inlined into each build.
#[inline(always)]
fn forward_kinematics_lanes<const AVX2: bool>(
    model: &Platform,
    fws: &mut FkWorkspace,
    input: &LimbInput,
    guess: Guess,
) -> Result<(), FkError> {
    // A warm start's first step reuses the answer's Jacobian inverse.
    let warm = guess == Guess::Previous && fws.previous.is_some();
    let reuse = warm && fws.inverse_at_previous;
    fws.inverse_at_previous = false;
    if !warm {
        fws.trig_base = None;
    }
    let before_valid = std::mem::take(&mut fws.inverse_before_valid);
    // The predictor's points, taken before anything can fail: a failed call
    // ends the chain.
    let chain = if warm { fws.before_previous.take() } else { None };
    let third = if warm { fws.third.take() } else { None };
    check_input(model, input)?;
    let start = match guess {
        Guess::Pose(x) => {
            if let Some(k) = x.iter().position(|v| !v.is_finite()) {
                return Err(FkError::NonFiniteInput { field: FkField::Guess(k as u8) });
            }
            x
        }
        Guess::Previous if fws.previous.is_some() => fws.previous.unwrap_or_default(),
        Guess::Previous | Guess::Default => match fws.home {
            Some(h) => h,
            None => default_guess(model, &input.d),
        },
    };
    if start.iter().any(|v| !v.is_finite()) {
        return Err(FkError::NonFiniteResult);
    }
    let d = &input.d;
    // A warm start that follows another, on lengths that move along a
    // smooth path (the new lengths within FK_CHORD_RATIO of the step
    // d_n - d_(n-1) from the line through the last two), starts from the
    // line through the last two answers, 2 x_n - x_(n-1): at even sample
    // spacing its error is of the second order in the spacing, the previous
    // answer's of the first. It is kept when its largest length error is
    // below FK_CHORD_RATIO times the previous answer's, max_i |d_i -
    // d_i(previous)|; else the start is the previous answer. (Lengths that
    // jump, e.g. poses one after another, never take the line: it could
    // lead to another assembly mode.) The mode to keep is the previous
    // answer's.
    //
    // With a third answer of the same chain, the parabola through the last
    // three, 3 x_n - 3 x_(n-1) + x_(n-2), is tried first, on the same test
    // of the lengths (the new ones within FK_CHORD_RATIO of the step from
    // the parabola through the last three lengths): its error is of the
    // third order in the spacing, and on case 1 it saves about one chord
    // step per call.
    let mut predicted = None;
    if let (Some(x0), Some(x1)) = (chain, fws.previous.filter(|_| warm)) {
        let (d1, d0, dm) = (&fws.previous_d, &fws.before_previous_d, &fws.third_d);
        let (mut jump, mut off_line, mut off_parabola) = (0.0f64, 0.0f64, 0.0f64);
        for i in 0..LIMBS {
            jump = jump.max((d[i] - d1[i]).abs());
            let (s1, s0) = (d1[i] - d0[i], d0[i] - dm[i]);
            off_line = off_line.max((d[i] - (d1[i] + s1)).abs());
            off_parabola = off_parabola.max((d[i] - (d1[i] + s1 + (s1 - s0))).abs());
        }
        let parabola = third.filter(|_| off_parabola <= FK_CHORD_RATIO * jump);
        if let Some(xm) = parabola {
            fws.x = std::array::from_fn(|k| {
                let (s1, s0) = (x1[k] - x0[k], x0[k] - xm[k]);
                x1[k] + s1 + (s1 - s0)
            });
        } else if off_line <= FK_CHORD_RATIO * jump {
            fws.x = std::array::from_fn(|k| x1[k] + (x1[k] - x0[k]));
        }
        if parabola.is_some() || off_line <= FK_CHORD_RATIO * jump {
            if let Ok((m, s, t)) = evaluate(model, fws, d) {
                if m < FK_CHORD_RATIO * jump {
                    predicted = Some((m, s, t));
                }
            }
        }
    }
    let (mut max, mut sq, mut trig, start_mode) = match predicted {
        Some((m, s, t)) => (m, s, t, fws.previous_mode),
        None => {
            fws.x = start;
            let (m, s, t) = evaluate(model, fws, d)?;
            (m, s, t, mode_of(model, start[2], &t))
        }
    };
    let mut iterations = 0;
    // Whether `fws.inverse` holds the inverse of a Jacobian near the
    // iterate (the previous answer's, or one built on the way): a step with
    // it is a chord step, kept only while it contracts by FK_CHORD_RATIO.
    let mut have_inverse = reuse;
    // A start on the line or parabola through the last answers also takes
    // the line through their last two Jacobian inverses: its error is of the
    // second order in the spacing, the previous inverse's of the first, and
    // each chord step contracts the length error by about that much more.
    // Either way `inverse_before` becomes the previous answer's inverse, for
    // the next call.
    if reuse && before_valid && predicted.is_some() {
        fws.inverse.extrapolate(&mut fws.inverse_before);
    } else if reuse {
        fws.inverse_before = fws.inverse;
    }
    while max > FK_TOLERANCE || max.is_nan() {
        if iterations == FK_MAX_ITERATIONS || !max.is_finite() {
            return Err(FkError::NotConverged { iterations, residual: max });
        }
        let chord = have_inverse;
        if !chord {
            jacobian::<AVX2>(model, fws, &trig, iterations)?;
            have_inverse = true;
        }
        let step = solve_scaled(model, fws, &fws.residual);
        let from = fws.x;
        let inv_radius = 1.0 / model.radius();
        let size = (0..6).fold(0.0f64, |m, k| m.max(step[k].abs() * if k < 3 { inv_radius } else { 1.0 }));
        let mut scale = if size > FK_MAX_STEP { FK_MAX_STEP / size } else { 1.0 };
        let mut halvings = 0;
        loop {
            for k in 0..6 {
                fws.x[k] = from[k] + scale * step[k];
            }
            let (m, s, t) = if chord {
                // A chord step that contracts too little (or fails) is undone:
                // the Jacobian is built at its start instead.
                match evaluate(model, fws, d) {
                    Ok((m, s, t)) if m <= FK_CHORD_RATIO * max => (m, s, t),
                    _ => {
                        fws.x = from;
                        (max, sq, trig) = evaluate(model, fws, d)?;
                        have_inverse = false;
                        break;
                    }
                }
            } else {
                evaluate(model, fws, d)?
            };
            // Accept a decrease (or the smallest step tried; rounding alone
            // may not decrease once converged).
            if chord || s <= sq || halvings == FK_MAX_HALVINGS || s.is_nan() {
                (max, sq, trig) = (m, s, t);
                iterations += 1;
                break;
            }
            scale *= 0.5;
            halvings += 1;
        }
    }
    // The residual is <= FK_TOLERANCE: chord steps (cheap) take the pose on
    // to rounding while they shrink it, so that the Jacobian below is built
    // where the rates need it.
    let mut polished = 0;
    while have_inverse && polished < FK_POLISH_CHORDS && max > 0.0 {
        let from = fws.x;
        let step = solve_scaled(model, fws, &fws.residual);
        for k in 0..6 {
            fws.x[k] += step[k];
        }
        match evaluate(model, fws, d) {
            Ok((m, _, t)) if m < max => (max, trig) = (m, t),
            _ => {
                // Undone: the state at `from` again (the same evaluation, the
                // same bits; rarer than a copy of the state would be dear).
                fws.x = from;
                evaluate(model, fws, d)?;
                break;
            }
        }
        polished += 1;
    }
    let mut condition = jacobian::<AVX2>(model, fws, &trig, iterations)?;
    // One more Newton correction with the Jacobian just built: the pose to
    // rounding rather than to cond(J) times the chord's last residual. If
    // the step was not negligible, the Jacobian is rebuilt there, so that
    // the rates see the pose's Jacobian.
    let polish = solve_scaled(model, fws, &fws.residual);
    let inv_radius = 1.0 / model.radius();
    let size = (0..6).fold(0.0f64, |m, k| m.max(polish[k].abs() * if k < 3 { inv_radius } else { 1.0 }));
    for k in 0..6 {
        fws.x[k] += polish[k];
    }
    if size > FK_POLISH_SKIP {
        (max, _, trig) = evaluate(model, fws, d)?;
        condition = jacobian::<AVX2>(model, fws, &trig, iterations)?;
    }
    let x = fws.x;
    // The assembly mode of the start.
    let mode = mode_of(model, x[2], &trig);
    if mode != start_mode {
        return Err(FkError::AssemblyMode { x });
    }
    // x' = S J~^-1 d'; x'' = S J~^-1 (d'' - J' x'), J' x' = d''(x, x', 0).
    let xd = solve_scaled(model, fws, &input.d_dot);
    let mut s = Sample { t: 0.0, x, xd, xdd: [0.0; 6] };
    // The limb checks at the answer: only near a limit does the inverse
    // kinematics decide (with its details); elsewhere they pass.
    if !limbs_clear(model, fws, d) {
        motion_from_trig(&trig, &s, &mut fws.ik.motion);
        limb_kinematics(model, &fws.ik.motion, &s, &mut fws.ik.limbs);
        check_limbs(model, &fws.ik.limbs).map_err(FkError::Pose)?;
    }
    // J' x' from the last evaluation (before the polish step, at most
    // FK_POLISH_SKIP away: below what the rates can see).
    let dd = length_accelerations(fws, &trig, &s.xd);
    let rhs: [f64; 6] = std::array::from_fn(|i| input.d_ddot[i] - dd[i]);
    s.xdd = solve_scaled(model, fws, &rhs);
    // v * 0 is 0 for a finite v and NaN else: one branch-free sum (the
    // iterator chain's `any` was a call of its own, about 100 instructions).
    let mut zero = 0.0;
    for k in 0..6 {
        zero += s.xd[k] * 0.0 + s.xdd[k] * 0.0;
    }
    if zero != 0.0 {
        return Err(FkError::NonFiniteResult);
    }
    fws.solution = FkSolution { x, xd: s.xd, xdd: s.xdd, iterations, residual: max, condition };
    fws.third = if warm { chain } else { None };
    fws.before_previous = if warm { fws.previous } else { None };
    fws.previous = Some(x);
    fws.third_d = fws.before_previous_d;
    fws.before_previous_d = fws.previous_d;
    fws.previous_d = *d;
    fws.previous_mode = mode;
    fws.inverse_at_previous = true;
    // `inverse_before` holds the inverse at `before_previous` (the chain).
    fws.inverse_before_valid = reuse && fws.before_previous.is_some();
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::inverse_kinematics;

    /// `limbs_clear` passes a limb only where `check_limbs` at the answer
    /// passes too: with the stroke's ends put at the answer's own lengths (by
    /// the inverse kinematics there) and a few ulps and 1e-12 either side,
    /// every stroke that `check_limbs` refuses is one that `limbs_clear`
    /// leaves to it (and one 1e-6 wider is clear).
    #[test]
    fn the_fast_limb_test_leaves_every_refusal_to_the_limb_checks() {
        let model = Platform::preset("tsai2000").unwrap();
        let poses =
            [[-1.4, 0.1, 0.95, 0.2, -0.15, 0.3], [-1.5, 0.0, 1.0, 0.0, 0.0, 0.0], [-1.3, 0.2, 1.1, -0.1, 0.1, -0.2]];
        let (mut refused, mut cleared) = (0, 0);
        for x in poses {
            let mut ws = Workspace::new(&model);
            inverse_kinematics(&model, &mut ws, &Sample { t: 0.0, x, xd: [0.0; 6], xdd: [0.0; 6] }).unwrap();
            let mut fws = FkWorkspace::new(&model);
            let input = LimbInput::lengths(ws.limbs.d);
            forward_kinematics(&model, &mut fws, &input, Guess::Pose(x)).unwrap();
            let answer = Sample { t: 0.0, x: fws.solution.x, xd: [0.0; 6], xdd: [0.0; 6] };
            inverse_kinematics(&model, &mut ws, &answer).unwrap();
            let (lo, hi) = ws.limbs.d.iter().fold((f64::INFINITY, 0.0f64), |(l, h), &d| (l.min(d), h.max(d)));
            let nudges = [-1e-12, -4.0 * f64::EPSILON, -f64::EPSILON, 0.0, f64::EPSILON, 4.0 * f64::EPSILON, 1e-12];
            for a in nudges {
                for b in nudges {
                    let mut spec = model.spec();
                    spec.stroke = Some([lo * (1.0 + a), hi * (1.0 + b)]);
                    let stroked = Platform::new(&spec).unwrap();
                    if check_limbs(&stroked, &ws.limbs).is_err() {
                        refused += 1;
                        assert!(!limbs_clear(&stroked, &fws, &input.d), "{x:?}, stroke {:?}", spec.stroke);
                    }
                }
            }
            let mut spec = model.spec();
            spec.stroke = Some([lo * (1.0 - 1e-6), hi * (1.0 + 1e-6)]);
            if limbs_clear(&Platform::new(&spec).unwrap(), &fws, &input.d) {
                cleared += 1;
            }
        }
        assert!(refused >= 3 * 24, "{refused} strokes refused");
        assert_eq!(cleared, poses.len());
    }
}
