//! Time-optimal motion along a path under the actuators' force and speed
//! limits (`sgp retime`): the fastest timing s(t) of a geometric path
//! ([`crate::path::Path`]) at which no |tau_i| exceeds the force limit and
//! no |d_i'| the speed limit, with the full inverse dynamics of the model.
//!
//! The method (derived in `docs/retime.md`):
//!
//! 1. Along a fixed path x(s), x' = x_s s' and x'' = x_s s'' + x_ss s'^2,
//!    and the substructure solution is linear in x'' and quadratic in x'
//!    (no friction; every velocity term is a product of two rates), so
//!    tau(s) = a(s) s'' + b(s) s'^2 + c(s) exactly, with
//!    c = tau(x, 0, 0), a = tau(x, 0, x_s) - c, b = tau(x, x_s, x_ss) - c;
//!    the limb rates are d_i' = d_s,i s' with d_s = the rates of
//!    (x, x_s). [`coefficients`] solves these three samples per grid point
//!    on the window solver.
//! 2. TOPP-RA (Pham and Pham, IEEE T-RO 34(3), 2018) on the grid
//!    s_0 < ... < s_N with the unknowns x_i = s'^2 at s_i and u_i = s'' on
//!    [s_i, s_{i+1}] (x_{i+1} = x_i + 2 (s_{i+1} - s_i) u_i), constraints at
//!    both ends of every interval (toppra's "interpolation" scheme):
//!    a backward pass gives the controllable sets K_i (the s'^2 from which
//!    the end can be reached at rest), a forward pass from rest takes the
//!    largest u_i that stays controllable ([`parameterize`]). Each set is
//!    the projection onto x of a polygon in (u, x), a linear program in
//!    two variables: solved by Newton steps on the concave g(x) = U(x) -
//!    L(x) (the range of admissible u), each step's root computed as
//!    Fourier-Motzkin elimination of u computes it, with the exact
//!    elimination as the fallback (no LP solver).
//! 3. The timing on the grid gives s(t) piecewise quadratic; the motion is
//!    sampled at a fixed rate, and every sample is solved again and checked
//!    against the limits ([`retime`]): between grid points the constraints
//!    hold to O(h^2) only, so where a sample exceeds a limit the limits at
//!    that interval's two grid points are tightened by twice the excess and
//!    the timing computed again (margins of the order 1e-4 of the limit at
//!    a few grid points, at 1,000 grid points).
//!
//! Like the rest of the crate: a [`RetimeWorkspace`] is built once for a
//! grid size (its only allocations), and [`coefficients`] and
//! [`parameterize`] write into it without allocating.

use crate::limits::{check_geometry, LimitKind};
use crate::path::{Path, PathError};
use crate::platform::{Platform, LIMBS};
use crate::status::SolveError;
use crate::trajectory::Sample;
use crate::window::{solve_window, WindowWorkspace, WINDOW_MAX};

mod topp_ra;
use topp_ra::topp_ra;

/// The grid size of `sgp retime` without `--grid`: points (intervals + 1).
pub const DEFAULT_GRID: usize = 1000;
/// The output's sampling period without `--dt` (s).
pub const DEFAULT_DT: f64 = 1e-3;
/// The largest s'^2 a grid point may take (per unit of s squared, where
/// nothing else bounds it: a stationary point of the path with a speed
/// limit only).
pub const X_CAP: f64 = 1e12;
/// A constraint is active when its slack is at most this share of its
/// bound (force: of max(|min|, |max|); speed: of the speed limit).
pub const ACTIVE: f64 = 1e-3;
/// Rounds of the check-and-tighten loop of [`retime`] before it gives up.
pub const MAX_ROUNDS: usize = 8;
/// The most [`retime`]'s check takes off a limit at a grid point (a share
/// of the limit): beyond it the grid is too coarse for the path.
pub const MAX_MARGIN: f64 = 0.5;

/// Grid points per window: three samples each (c, a + c, b + c).
const POINTS_PER_WINDOW: usize = WINDOW_MAX / 3;

/// The limits a timing must respect.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RetimeLimits {
    /// tau_i in [min, max] (N), every limb.
    pub force: Option<[f64; 2]>,
    /// |d_i'| <= this (m/s), every limb.
    pub speed: Option<f64>,
}

impl RetimeLimits {
    /// The limits of the model's `[limits]` table (none without one).
    pub fn of(model: &Platform) -> Self {
        model.limits().map_or(Self::default(), |l| Self { force: l.force, speed: l.speed })
    }

    /// Checks them: at least one limit, a force range min < max of finite
    /// numbers, a finite speed limit > 0.
    pub fn validate(&self) -> Result<(), RetimeError> {
        if self.force.is_none() && self.speed.is_none() {
            return Err(RetimeError::NoLimits);
        }
        if let Some([lo, hi]) = self.force {
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(RetimeError::BadLimit { name: "force", value: [lo, hi] });
            }
        }
        if let Some(v) = self.speed {
            if !(v.is_finite() && v > 0.0) {
                return Err(RetimeError::BadLimit { name: "speed", value: [v, v] });
            }
        }
        Ok(())
    }
}

/// The constraint that bounds a timing at a grid interval or an output sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Binding {
    /// None within [`ACTIVE`] (a switching point, or a cap).
    #[default]
    None,
    /// Limb `.0` (0-based) at its force maximum.
    ForceMax(u8),
    /// Limb `.0` (0-based) at its force minimum.
    ForceMin(u8),
    /// Limb `.0` (0-based) at its speed limit.
    Speed(u8),
}

impl std::fmt::Display for Binding {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Binding::None => f.write_str("none"),
            Binding::ForceMax(i) => write!(f, "force_limb{}_max", i + 1),
            Binding::ForceMin(i) => write!(f, "force_limb{}_min", i + 1),
            Binding::Speed(i) => write!(f, "speed_limb{}", i + 1),
        }
    }
}

/// Why a path has no timing, or could not be retimed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RetimeError {
    /// Neither a force nor a speed limit: the fastest timing is instantaneous.
    #[error("no limit to retime against: give a force limit, a speed limit or both")]
    NoLimits,
    /// A limit is not a finite force range min < max or a speed > 0.
    #[error("the {name} limit {value:?} is not valid (force: finite min < max in N; speed: finite > 0 in m/s)")]
    BadLimit {
        /// `force` or `speed`.
        name: &'static str,
        /// The value ([min, max]; a speed twice).
        value: [f64; 2],
    },
    /// The grid has fewer than two points.
    #[error("the grid needs at least 2 points, found {0}")]
    GridTooSmall(usize),
    /// The output sampling period is not a finite number > 0.
    #[error("the sampling period must be a finite number > 0 s, found {0}")]
    BadPeriod(f64),
    /// The path could not be built.
    #[error(transparent)]
    Path(#[from] PathError),
    /// The path passes a pose that no timing can serve (out of stroke,
    /// singular, ...): `error` is the solver's reason at grid point `index`.
    #[error("grid point {index} (s = {s}): {error} ({status}): no timing can pass it", status = error.status())]
    Pose {
        /// 0-based grid point (or output sample, when found by the check).
        index: usize,
        /// Its path parameter.
        s: f64,
        /// Why the solver refused the pose.
        error: SolveError,
    },
    /// The path breaks a geometric limit (joint bend, limb distance), which
    /// no timing changes.
    #[error("grid point {index} (s = {s}): {kind} on limb {limb} ({value} {unit}): no timing can pass it", kind = kind.name(), unit = kind.unit())]
    Geometry {
        /// 0-based grid point.
        index: usize,
        /// Its path parameter.
        s: f64,
        /// Which limit.
        kind: LimitKind,
        /// 1-based limb (for a collision, the first of the pair).
        limb: u8,
        /// The value that breaks it.
        value: f64,
    },
    /// No timing keeps every force and speed within the limits: from grid
    /// point `index` on (the first point whose own constraints admit no
    /// motion, or the first whose controllable set is empty), not even the
    /// slowest motion stays within them (gravity alone may exceed a force
    /// limit).
    #[error("grid point {index} (s = {s}): no timing keeps the forces and speeds within the limits ({why})")]
    Infeasible {
        /// 0-based grid point.
        index: usize,
        /// Its path parameter.
        s: f64,
        /// What was found there.
        why: &'static str,
    },
    /// The check of the sampled motion found a limit still exceeded after
    /// [`MAX_ROUNDS`] rounds of tightening, or the tightening would take
    /// more than [`MAX_MARGIN`] off a limit, or made the grid's problem
    /// infeasible: the grid is too coarse for the path (between two grid
    /// points the forces or speeds bend away from the straight line).
    #[error("the sampled motion exceeds a limit by {excess:e} of it between grid points, and tightening the limits there does not help: the grid is too coarse for this path (give more grid points)")]
    NotVerified {
        /// The largest excess, as a share of the limit.
        excess: f64,
    },
}

/// Per grid point: x = s'^2 (per unit of s squared) and its bounds, the
/// timing, the inverse-dynamics coefficients.
#[derive(Debug, Clone)]
pub struct RetimeWorkspace {
    n: usize,
    wws: WindowWorkspace,
    batch: Vec<Sample>,
    /// The grid's path parameters.
    s: Vec<f64>,
    /// tau = a s'' + b s'^2 + c, per limb (N s^2, N s^2, N per unit of s).
    a: Vec<[f64; LIMBS]>,
    b: Vec<[f64; LIMBS]>,
    c: Vec<[f64; LIMBS]>,
    /// d_i' per unit of s' (m per unit of s).
    ds: Vec<[f64; LIMBS]>,
    /// The speed limit's bound on s'^2 (X_CAP where none).
    x_speed: Vec<f64>,
    /// The maximum-velocity curve: the largest s'^2 at which point i's own
    /// constraints admit some s''.
    mvc: Vec<f64>,
    /// The controllable sets [lo, hi] of s'^2.
    k_lo: Vec<f64>,
    k_hi: Vec<f64>,
    /// The timing: s'^2 at each point, s'' on each interval, the time at each point.
    x: Vec<f64>,
    u: Vec<f64>,
    t: Vec<f64>,
    /// The constraint that binds on interval i.
    binding: Vec<Binding>,
    /// Per grid point, the share by which [`retime`] tightened the limits
    /// there (0 until a check found an output sample past a limit nearby).
    margin: Vec<f64>,
    /// The limits of the last [`parameterize`].
    limits: RetimeLimits,
}

impl RetimeWorkspace {
    /// A workspace for grids of `grid` points on `model`.
    pub fn new(model: &Platform, grid: usize) -> Result<Self, RetimeError> {
        if grid < 2 {
            return Err(RetimeError::GridTooSmall(grid));
        }
        let z = [0.0; LIMBS];
        Ok(Self {
            n: grid,
            wws: WindowWorkspace::new(model),
            batch: Vec::with_capacity(WINDOW_MAX),
            s: vec![0.0; grid],
            a: vec![z; grid],
            b: vec![z; grid],
            c: vec![z; grid],
            ds: vec![z; grid],
            x_speed: vec![0.0; grid],
            mvc: vec![0.0; grid],
            k_lo: vec![0.0; grid],
            k_hi: vec![0.0; grid],
            x: vec![0.0; grid],
            u: vec![0.0; grid - 1],
            t: vec![0.0; grid],
            binding: vec![Binding::None; grid - 1],
            margin: vec![0.0; grid],
            limits: RetimeLimits::default(),
        })
    }

    /// Grid points.
    pub fn grid(&self) -> usize {
        self.n
    }

    /// The heap bytes of the grid's arrays and the sample batch: O(grid).
    /// Besides them the workspace holds one window solver's workspace,
    /// whose size does not depend on the grid.
    pub fn grid_bytes(&self) -> usize {
        let f = std::mem::size_of::<f64>();
        let l = std::mem::size_of::<[f64; LIMBS]>();
        self.n * (4 * l + 8 * f)
            + (self.n - 1) * (f + std::mem::size_of::<Binding>())
            + self.batch.capacity() * std::mem::size_of::<Sample>()
    }

    /// The grid's path parameters.
    pub fn s(&self) -> &[f64] {
        &self.s
    }
    /// s'^2 at each grid point (per unit of s squared) of the last timing.
    pub fn x(&self) -> &[f64] {
        &self.x
    }
    /// s'' on each interval of the last timing.
    pub fn u(&self) -> &[f64] {
        &self.u
    }
    /// The time at each grid point (s) of the last timing.
    pub fn t(&self) -> &[f64] {
        &self.t
    }
    /// The constraint that binds on each interval of the last timing.
    pub fn binding(&self) -> &[Binding] {
        &self.binding
    }
    /// The maximum-velocity curve (s'^2 per grid point; [`X_CAP`] where
    /// nothing bounds it).
    pub fn mvc(&self) -> &[f64] {
        &self.mvc
    }
    /// The controllable sets' upper bounds (s'^2 per grid point).
    pub fn controllable(&self) -> &[f64] {
        &self.k_hi
    }
    /// The coefficients at grid point i: (a, b, c, d_s) per limb.
    pub fn coefficients_at(&self, i: usize) -> ([f64; LIMBS], [f64; LIMBS], [f64; LIMBS], [f64; LIMBS]) {
        (self.a[i], self.b[i], self.c[i], self.ds[i])
    }
    /// The duration of the last timing (s).
    pub fn duration(&self) -> f64 {
        self.t[self.n - 1]
    }
    /// The limits the last timing was computed with (before the margins).
    pub fn limits(&self) -> RetimeLimits {
        self.limits
    }
    /// Per grid point, the share of the limits that [`retime`]'s check
    /// took off there (0 where the first timing held).
    pub fn margins(&self) -> &[f64] {
        &self.margin
    }
    /// The force range [min, max] (N) and speed limit (m/s) at grid point
    /// `k`: the limits less its margin.
    fn limits_at(&self, k: usize) -> (Option<[f64; 2]>, Option<f64>) {
        let m = self.margin[k];
        (
            self.limits.force.map(|[lo, hi]| {
                let d = m * lo.abs().max(hi.abs());
                [lo + d, hi - d]
            }),
            self.limits.speed.map(|v| v * (1.0 - m)),
        )
    }

    /// The motion at time `t` (s, clamped to [0, duration]) of the last
    /// timing: the pose on the path at s(t), x' = x_s s', x'' = x_s s'' +
    /// x_ss s'^2, with the interval's binding constraint. Allocation-free.
    pub fn sample_at(&self, path: &Path, t: f64) -> (Sample, Binding) {
        let (sample, i) = self.sample_in(path, t);
        (sample, self.binding[i])
    }

    /// [`RetimeWorkspace::sample_at`] with the interval's index.
    fn sample_in(&self, path: &Path, t: f64) -> (Sample, usize) {
        let t = t.clamp(0.0, self.duration());
        // The interval [t_i, t_{i+1}] holding t (the last one at the end).
        let i = (self.t.partition_point(|&ti| ti <= t).max(1) - 1).min(self.n - 2);
        let tau = t - self.t[i];
        let v0 = self.x[i].sqrt();
        let u = self.u[i];
        let v = (v0 + u * tau).max(0.0);
        let s = (self.s[i] + v0 * tau + 0.5 * u * tau * tau).clamp(self.s[i], self.s[i + 1]);
        let p = path.eval(s);
        let mut out = Sample { t, x: p.x, ..Default::default() };
        for k in 0..6 {
            out.xd[k] = p.xs[k] * v;
            out.xdd[k] = p.xs[k] * u + p.xss[k] * v * v;
        }
        (out, i)
    }
}

/// The grid on `path` (points evenly spaced in s) and, at every point, the
/// coefficients a, b, c of tau and the limb rates per unit of s', from
/// three samples per point on the window solver. Fails at the first point
/// that the solver refuses or that breaks a geometric limit of the model.
/// Allocation-free.
pub fn coefficients(model: &Platform, rws: &mut RetimeWorkspace, path: &Path) -> Result<(), RetimeError> {
    let n = rws.n;
    let (s0, s1) = (path.start(), path.end());
    for i in 0..n {
        rws.s[i] = if i == n - 1 { s1 } else { s0 + (s1 - s0) * (i as f64 / (n - 1) as f64) };
    }
    let mut first = 0;
    while first < n {
        let count = POINTS_PER_WINDOW.min(n - first);
        rws.batch.clear();
        for i in first..first + count {
            let p = path.eval(rws.s[i]);
            rws.batch.push(Sample::at_rest(p.s, p.x));
            rws.batch.push(Sample { t: p.s, x: p.x, xd: [0.0; 6], xdd: p.xs });
            rws.batch.push(Sample { t: p.s, x: p.x, xd: p.xs, xdd: p.xss });
        }
        // A window of at most WINDOW_MAX samples: never too long.
        let _ = solve_window(model, &mut rws.wws, &rws.batch);
        for k in 0..count {
            let i = first + k;
            let rest = rws.wws.outcome(3 * k).map_err(|e| RetimeError::Pose { index: i, s: rws.s[i], error: *e })?;
            let geometry = check_geometry(model, &rws.batch[3 * k].x);
            if let Some(b) = geometry.first {
                return Err(RetimeError::Geometry {
                    index: i,
                    s: rws.s[i],
                    kind: b.kind,
                    limb: b.limb,
                    value: b.value,
                });
            }
            let c = rest.tau;
            let acc = rws.wws.outcome(3 * k + 1).map_err(|e| RetimeError::Pose { index: i, s: rws.s[i], error: *e })?;
            let vel = rws.wws.outcome(3 * k + 2).map_err(|e| RetimeError::Pose { index: i, s: rws.s[i], error: *e })?;
            for j in 0..LIMBS {
                rws.a[i][j] = acc.tau[j] - c[j];
                rws.b[i][j] = vel.tau[j] - c[j];
            }
            rws.c[i] = c;
            rws.ds[i] = vel.d_dot;
        }
        first += count;
    }
    Ok(())
}

/// The time-optimal timing of the grid's path under `limits`, from rest to
/// rest, into `rws` (after [`coefficients`]): TOPP-RA's backward pass (the
/// controllable sets) and forward pass (the largest admissible s'' at each
/// interval), then the time of each grid point. Allocation-free.
pub fn parameterize(rws: &mut RetimeWorkspace, limits: &RetimeLimits) -> Result<(), RetimeError> {
    limits.validate()?;
    rws.margin.fill(0.0);
    rws.limits = *limits;
    topp_ra(rws)
}

/// What [`retime`] found.
#[derive(Debug, Clone, PartialEq)]
pub struct RetimeReport {
    /// The timing's duration (s).
    pub duration: f64,
    /// The path parameter's range (the input's duration, s, for a trajectory).
    pub input_duration: f64,
    /// Rounds of the check-and-tighten loop (1: the first timing held).
    pub rounds: usize,
    /// The largest margin taken off the limits at a grid point (a share of
    /// the limit; 0 when the first timing held).
    pub margin: f64,
    /// Grid points with a margin.
    pub margin_points: usize,
    /// Per limb, the share of the output samples at its force limit (within [`ACTIVE`]).
    pub force_share: [f64; LIMBS],
    /// Per limb, the share of the output samples at its speed limit (within [`ACTIVE`]).
    pub speed_share: [f64; LIMBS],
    /// The largest |tau_i| of the output samples (N).
    pub peak_force: f64,
    /// The largest |d_i'| of the output samples (m/s).
    pub peak_speed: f64,
}

/// One output sample of [`retime`], with what binds it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RetimedSample {
    /// The motion (t from 0, at the fixed rate).
    pub sample: Sample,
    /// The grid interval it lies in (0-based).
    pub interval: usize,
    /// The constraint that binds that interval.
    pub binding: Binding,
    /// Its actuator forces (N), from the check's solve.
    pub tau: [f64; LIMBS],
    /// Its limb rates (m/s), from the check's solve.
    pub d_dot: [f64; LIMBS],
}

/// The time-optimal motion along `path` under `limits`, sampled every `dt`
/// seconds from t = 0 to the first multiple of `dt` at or after the end
/// (rows past the end are the end at rest), into `out` (cleared first).
/// Every output sample is solved and checked: where one exceeds a limit,
/// the limits at the two grid points of its interval are tightened by
/// twice the excess and the timing computed again (at most
/// [`MAX_ROUNDS`] rounds), so that the timing stays on the limits
/// everywhere else. `out` grows to the number of samples; nothing else
/// allocates.
pub fn retime(
    model: &Platform,
    rws: &mut RetimeWorkspace,
    path: &Path,
    limits: &RetimeLimits,
    dt: f64,
    out: &mut Vec<RetimedSample>,
) -> Result<RetimeReport, RetimeError> {
    limits.validate()?;
    if !(dt.is_finite() && dt > 0.0) {
        return Err(RetimeError::BadPeriod(dt));
    }
    out.clear();
    coefficients(model, rws, path)?;
    rws.margin.fill(0.0);
    rws.limits = *limits;
    let mut excess = 0.0;
    for round in 1..=MAX_ROUNDS {
        if let Err(e) = topp_ra(rws) {
            out.clear();
            // After the first round only the margins can have made it infeasible.
            return Err(if round == 1 { e } else { RetimeError::NotVerified { excess } });
        }
        let duration = rws.duration();
        let rows = (duration / dt).ceil() as usize + 1;
        out.clear();
        out.reserve(rows);
        let end = path.eval(path.end());
        for k in 0..rows {
            let t = k as f64 * dt;
            let (mut sample, interval) = rws.sample_in(path, t);
            sample.t = t;
            if t >= duration {
                sample = Sample::at_rest(t, end.x);
            }
            let binding = rws.binding[interval];
            out.push(RetimedSample { sample, interval, binding, tau: [0.0; LIMBS], d_dot: [0.0; LIMBS] });
        }
        let check = match check_samples(model, rws, out) {
            Ok(c) => c,
            Err(e) => {
                out.clear();
                return Err(e);
            }
        };
        excess = check.excess;
        if rws.margin.iter().any(|m| *m > MAX_MARGIN) {
            break;
        }
        if check.excess <= 0.0 {
            let count = out.len() as f64;
            return Ok(RetimeReport {
                duration,
                input_duration: path.end() - path.start(),
                rounds: round,
                margin: rws.margin.iter().fold(0.0, |m: f64, v| m.max(*v)),
                margin_points: rws.margin.iter().filter(|m| **m > 0.0).count(),
                force_share: check.at_force.map(|c| c as f64 / count),
                speed_share: check.at_speed.map(|c| c as f64 / count),
                peak_force: check.peak_force,
                peak_speed: check.peak_speed,
            });
        }
    }
    out.clear();
    Err(RetimeError::NotVerified { excess })
}

#[derive(Debug, Default)]
struct SampleCheck {
    /// The largest excess over a limit, as a share of it (<= 0 within).
    excess: f64,
    at_force: [usize; LIMBS],
    at_speed: [usize; LIMBS],
    peak_force: f64,
    peak_speed: f64,
}

/// Solves every sample of `out` (writing tau and d' into it), measures
/// them against the limits of `rws`, and raises the margins of the grid
/// points around every sample past a limit.
fn check_samples(
    model: &Platform,
    rws: &mut RetimeWorkspace,
    out: &mut [RetimedSample],
) -> Result<SampleCheck, RetimeError> {
    let mut check = SampleCheck { excess: f64::NEG_INFINITY, ..Default::default() };
    let limits = rws.limits;
    for (w, chunk) in out.chunks_mut(WINDOW_MAX).enumerate() {
        rws.batch.clear();
        rws.batch.extend(chunk.iter().map(|r| r.sample));
        let _ = solve_window(model, &mut rws.wws, &rws.batch);
        for (k, row) in chunk.iter_mut().enumerate() {
            let index = w * WINDOW_MAX + k;
            let sol = rws.wws.outcome(k).map_err(|e| RetimeError::Pose { index, s: row.sample.t, error: *e })?;
            row.tau = sol.tau;
            row.d_dot = sol.d_dot;
            let mut worst = f64::NEG_INFINITY;
            for j in 0..LIMBS {
                check.peak_force = check.peak_force.max(sol.tau[j].abs());
                check.peak_speed = check.peak_speed.max(sol.d_dot[j].abs());
                if let Some([lo, hi]) = limits.force {
                    let scale = lo.abs().max(hi.abs());
                    let excess = ((sol.tau[j] - hi) / scale).max((lo - sol.tau[j]) / scale);
                    worst = worst.max(excess);
                    if excess >= -ACTIVE {
                        check.at_force[j] += 1;
                    }
                }
                if let Some(v) = limits.speed {
                    let excess = (sol.d_dot[j].abs() - v) / v;
                    worst = worst.max(excess);
                    if excess >= -ACTIVE {
                        check.at_speed[j] += 1;
                    }
                }
            }
            check.excess = check.excess.max(worst);
            if worst > 0.0 {
                let i = row.interval;
                for m in &mut rws.margin[i..=i + 1] {
                    *m += 2.0 * worst + 4.0 * f64::EPSILON;
                }
            }
        }
    }
    Ok(check)
}

/// What `sgp retime --check` finds of a given timing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimingCheck {
    /// The largest uniform time scale k (t -> t / k: k > 1 is faster) at
    /// which every sample stays within the limits; None when no k does
    /// (a sample breaks one even infinitely slowly).
    pub k_max: Option<f64>,
    /// The share of the path (of its parameter's range) executable at the
    /// original timing: up to the first sample that breaks a limit (1 when
    /// none does).
    pub executable: f64,
    /// Samples within every limit at the original timing.
    pub within: usize,
    /// The first sample that breaks a limit at the original timing: its
    /// index, its t, and what it breaks (or the solver's reason).
    pub first_breach: Option<(usize, f64, TimingBreach)>,
}

/// What a sample breaks at the original timing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TimingBreach {
    /// A force or speed limit: which, and the value (N or m/s).
    Limit(Binding, f64),
    /// The solver refuses the sample.
    Pose(SolveError),
}

/// Checks the timing of `samples` (a trajectory, t increasing) against
/// `limits` on `model`: the largest uniform time scale and the share
/// executable as it is. For a scale k, x'' scales by k^2 and x' by k, so
/// tau_i = b_i k^2 + c_i with c the forces at rest and b + c the sample's
/// own, and d_i' = k d_i'(sample): each sample bounds k^2 to an interval.
/// `rws` is only the solver's scratch (any grid size).
pub fn check_timing(
    model: &Platform,
    rws: &mut RetimeWorkspace,
    samples: &[Sample],
    limits: &RetimeLimits,
) -> Result<TimingCheck, RetimeError> {
    limits.validate()?;
    let (mut k2_lo, mut k2_hi) = (0.0f64, f64::INFINITY);
    let mut result = TimingCheck { k_max: None, executable: 1.0, within: 0, first_breach: None };
    let (t0, t1) = (samples.first().map_or(0.0, |s| s.t), samples.last().map_or(0.0, |s| s.t));
    let mut feasible = true;
    for (w, chunk) in samples.chunks(POINTS_PER_WINDOW).enumerate() {
        rws.batch.clear();
        for s in chunk {
            rws.batch.push(Sample::at_rest(s.t, s.x));
            rws.batch.push(*s);
        }
        let _ = solve_window(model, &mut rws.wws, &rws.batch);
        for (k, s) in chunk.iter().enumerate() {
            let index = w * POINTS_PER_WINDOW + k;
            let (rest, own) = match (rws.wws.outcome(2 * k), rws.wws.outcome(2 * k + 1)) {
                (Ok(r), Ok(o)) => (r, o),
                (Err(e), _) | (_, Err(e)) => {
                    feasible = false;
                    if result.first_breach.is_none() {
                        result.first_breach = Some((index, s.t, TimingBreach::Pose(*e)));
                    }
                    continue;
                }
            };
            let mut breach = None;
            for j in 0..LIMBS {
                if let Some([lo, hi]) = limits.force {
                    let (b, c) = (own.tau[j] - rest.tau[j], rest.tau[j]);
                    // lo <= b k^2 + c <= hi.
                    for (bound, upper) in [(hi, true), (lo, false)] {
                        let r = bound - c;
                        // upper: b k2 <= r; lower: b k2 >= r.
                        let (bb, rr) = if upper { (b, r) } else { (-b, -r) };
                        if bb > 0.0 {
                            k2_hi = k2_hi.min(rr / bb);
                        } else if bb < 0.0 {
                            k2_lo = k2_lo.max(rr / bb);
                        } else if rr < 0.0 {
                            feasible = false;
                        }
                    }
                    if breach.is_none() && !(lo..=hi).contains(&own.tau[j]) {
                        let which =
                            if own.tau[j] > hi { Binding::ForceMax(j as u8) } else { Binding::ForceMin(j as u8) };
                        breach = Some(TimingBreach::Limit(which, own.tau[j]));
                    }
                }
                if let Some(v) = limits.speed {
                    let d = own.d_dot[j];
                    if d != 0.0 {
                        k2_hi = k2_hi.min(v * v / (d * d));
                    }
                    if breach.is_none() && d.abs() > v {
                        breach = Some(TimingBreach::Limit(Binding::Speed(j as u8), d));
                    }
                }
            }
            match breach {
                None => result.within += 1,
                Some(b) if result.first_breach.is_none() => result.first_breach = Some((index, s.t, b)),
                Some(_) => {}
            }
        }
    }
    if let Some((_, t, _)) = result.first_breach {
        result.executable = if t1 > t0 { (t - t0) / (t1 - t0) } else { 0.0 };
    }
    if feasible && k2_lo <= k2_hi {
        result.k_max = Some(k2_hi.sqrt());
    }
    Ok(result)
}
