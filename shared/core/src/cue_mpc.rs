//! The sgp cueing algorithm's model-predictive controller of one axis
//! (`docs/cueing.md` section 5): a condensed quadratic program over a
//! move-blocked horizon, solved exactly by [`crate::cue_qp::DualQp`].
//!
//! An axis is a double integrator of the head point's translation p
//! (m; p' = v, v' = a) and, on the horizontal axes, a second one of the tilt
//! theta (rad; theta' = omega, omega' = alpha) that delivers g theta of
//! specific force (small angles: a pitch of -theta reads as forward
//! acceleration). The inputs a, alpha are held over each of `blocks` blocks,
//! the first one sample long (the input applied now), the others growing
//! geometrically to the horizon. The cost, over the blocks, weighted by
//! their lengths tau_k:
//!
//! ```text
//! sum_k tau_k [ (y_k - r)^2 + w_p p_k^2 + w_v v_k^2 + rho_a a_k^2 + rho_alpha alpha_k^2 ]
//! ```
//!
//! with y_k the tracked output at the block's middle (force axes:
//! a_k + g theta; the yaw axis: its rate v) and r the reference: causal
//! ([`AxisMpc::plan`]), the vehicle's value now predicted as its slow part
//! held plus the rest decaying with T_r; with a preview
//! ([`AxisMpc::plan_ahead`], `crate::cue_preview`), one value per block
//! given by the caller (the vehicle's known future, the mean over the
//! block); the p, v terms are the washout that brings
//! the platform back to neutral. Constraints: |p|, |v|, |theta|, |omega| at
//! every block's end and |a|, |alpha| within the axis's [`AxisBounds`] (the
//! verified envelope of `cue_envelope`). The first block's end is the next
//! sample, so every executed sample is within the bounds exactly.
//!
//! The Hessian and the constraint matrix depend on the horizon only and are
//! factored once; a step forms the linear term and the bounds from the
//! state and the reference (affine maps built once) and solves.

use crate::cue_qp::{DualQp, QpError};

/// The fraction of each bound the QP keeps free (above the solver's tolerance).
pub const BOUND_SHRINK: f64 = 1e-5;

/// What an axis tracks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Track {
    /// A specific force: a (+ g theta when the axis tilts).
    Force {
        /// Whether the axis has a tilt (x, y).
        tilt: bool,
    },
    /// A rate: v (the yaw axis tracks the yaw rate).
    Rate,
}

/// The bounds of one axis (all >= 0; 0 pins the quantity at zero).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AxisBounds {
    /// |p| (m or rad).
    pub p: f64,
    /// |v| (m/s or rad/s).
    pub v: f64,
    /// |a| (m/s^2 or rad/s^2).
    pub a: f64,
    /// |theta| (rad).
    pub tilt: f64,
    /// |omega| (rad/s).
    pub tilt_rate: f64,
    /// |alpha| (rad/s^2).
    pub tilt_acc: f64,
}

/// The cost weights (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisWeights {
    /// w_p (1/s^4 on force axes).
    pub position: f64,
    /// w_v (1/s^2 on force axes).
    pub velocity: f64,
    /// rho_a.
    pub accel: f64,
    /// rho_alpha ((m/s^2)^2 per (rad/s^2)^2).
    pub tilt_acc: f64,
    /// T_r (s): the reference predicted as r e^(-t / T_r) over the horizon
    /// (infinite: held).
    pub reference_time: f64,
}

/// The block lengths (s): the first `dt`, then geometric, summing to `horizon`
/// (or `dt` each when the horizon is shorter than that).
pub fn block_lengths(blocks: usize, horizon: f64, dt: f64) -> Vec<f64> {
    let total = horizon.max(blocks as f64 * dt);
    let sum = |q: f64| (0..blocks).map(|k| dt * q.powi(k as i32)).sum::<f64>();
    let (mut lo, mut hi) = (1.0, 2.0);
    while sum(hi) < total {
        hi *= 2.0;
    }
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if sum(mid) < total {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    (0..blocks).map(|k| dt * hi.powi(k as i32)).collect()
}

/// The MPC of one axis: its QP, its affine maps, its state.
#[derive(Debug, Clone)]
pub struct AxisMpc {
    nu: usize,
    dt: f64,
    bounds: AxisBounds,
    /// Every block's constraints.
    full: Rows,
    /// The relaxed QP: the inputs' bounds and the next sample's state only
    /// (when the full one has no answer: move blocking does not keep the
    /// last plan's tail feasible).
    next: Rows,
    /// f = fz [s (4), r, a_prev, r_slow] (n x 7, row-major).
    fz: Vec<f64>,
    /// The reference's part of f with one reference per block (the
    /// preview): f = fz [s, 0, a_prev, 0] + fr refs (n x blocks, row-major).
    fr: Vec<f64>,
    blocks: usize,
    f: Vec<f64>,
    /// [p, v, theta, omega] now.
    pub state: [f64; 4],
    /// [a, alpha] applied now (the last step's answer).
    pub input: [f64; 2],
}

/// An affine function of [s (4), u (n), r, a_prev, r_slow].
type Affine = Vec<f64>;

/// A QP's constraint rows G u <= h0 + hs s and its solver.
#[derive(Debug, Clone)]
struct Rows {
    qp: DualQp,
    h0: Vec<f64>,
    /// m x 4, column-major (column c: the m rows' coefficients of s_c), so
    /// that h's sums run four rows per instruction.
    hs: Vec<f64>,
    h: Vec<f64>,
}

impl Rows {
    /// The rows (coefficients over [s, u, ..], bound) with Hessian `hess` (n x n).
    fn new(rows: &[(Affine, f64)], hess: &[f64], n: usize) -> Result<Self, QpError> {
        let m = rows.len();
        let mut gm = vec![0.0; m * n];
        let mut h0 = vec![0.0; m];
        let mut hs = vec![0.0; m * 4];
        for (r, (q, b)) in rows.iter().enumerate() {
            gm[r * n..(r + 1) * n].copy_from_slice(&q[4..4 + n]);
            h0[r] = *b;
            for c in 0..4 {
                hs[c * m + r] = -q[c];
            }
        }
        Ok(Self { qp: DualQp::new(hess, n, &gm, m)?, h0, hs, h: vec![0.0; m] })
    }

    /// The minimizer for linear term `f` at state `s`.
    fn solve(&mut self, f: &[f64], s: &[f64; 4]) -> Result<&[f64], QpError> {
        // h0 + the sum over c of hs s_c as `Iterator::sum` adds it (from
        // -0.0, which leaves its first term as it is), without its indexing.
        let m = self.h.len();
        let (c0, rest) = self.hs.split_at(m);
        let (c1, rest) = rest.split_at(m);
        let (c2, c3) = rest.split_at(m);
        let rows = self.h.iter_mut().zip(&self.h0).zip(c0).zip(c1).zip(c2).zip(c3);
        for (((((h, h0), a0), a1), a2), a3) in rows {
            *h = h0 + (((a0 * s[0] + a1 * s[1]) + a2 * s[2]) + a3 * s[3]);
        }
        self.qp.solve(f, &self.h)
    }
}

/// How a step's input was found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Plan {
    /// The full QP: every block's constraints.
    Full,
    /// The relaxed QP: the next sample's constraints only.
    Next,
    /// Neither had an answer (rounding at the invariant set's edge): every
    /// rate braked toward zero within the input bounds.
    Brake,
}

impl AxisMpc {
    /// The MPC of an axis tracking `track` within `bounds` at step `dt` (s)
    /// with `blocks` blocks over `horizon` (s); `g` (m/s^2) for the tilt.
    pub fn new(
        track: Track,
        bounds: AxisBounds,
        weights: &AxisWeights,
        blocks: usize,
        horizon: f64,
        dt: f64,
        g: f64,
    ) -> Result<Self, QpError> {
        let tilt = track == Track::Force { tilt: true };
        let nu = if tilt { 2 } else { 1 };
        let n = nu * blocks;
        let len = 4 + n + 3;
        let (ir, iprev, islow) = (4 + n, 4 + n + 1, 4 + n + 2);
        let unit = |i: usize| -> Affine {
            let mut v = vec![0.0; len];
            v[i] = 1.0;
            v
        };
        let comb = |a: &Affine, ca: f64, b: &Affine, cb: f64| -> Affine {
            a.iter().zip(b).map(|(x, y)| ca * x + cb * y).collect()
        };
        let mut s: [Affine; 4] = std::array::from_fn(unit);
        let zero = vec![0.0; len];
        // Residual rows (least squares) and constraint rows (coefficient, bound).
        let mut res: Vec<Affine> = Vec::new();
        let mut rows: Vec<(Affine, f64)> = Vec::new();
        let mut rows_next: Vec<(Affine, f64)> = Vec::new();
        // Per block, the tracking residual's coefficients of the inputs (its
        // reference's coefficient is -sqrt(tau)).
        let mut tracking: Vec<(Affine, f64)> = Vec::new();
        let mut t0 = 0.0;
        for (k, &tau) in block_lengths(blocks, horizon, dt).iter().enumerate() {
            let decay = (-(t0 + 0.5 * tau) / weights.reference_time).exp();
            t0 += tau;
            let a = unit(4 + k * nu);
            let alpha = if tilt { unit(4 + k * nu + 1) } else { zero.clone() };
            let at = |s: &[Affine; 4], t: f64| -> [Affine; 4] {
                let p = comb(&comb(&s[0], 1.0, &s[1], t), 1.0, &a, 0.5 * t * t);
                let v = comb(&s[1], 1.0, &a, t);
                let th = comb(&comb(&s[2], 1.0, &s[3], t), 1.0, &alpha, 0.5 * t * t);
                let om = comb(&s[3], 1.0, &alpha, t);
                [p, v, th, om]
            };
            let mid = at(&s, 0.5 * tau);
            let end = at(&s, tau);
            let y = match track {
                Track::Force { tilt: true } => comb(&a, 1.0, &mid[2], g),
                Track::Force { tilt: false } => a.clone(),
                Track::Rate => mid[1].clone(),
            };
            let sq = tau.sqrt();
            // y - (r_slow + (r - r_slow) e^(-t / T_r)).
            let reference = comb(&unit(ir), decay, &unit(islow), 1.0 - decay);
            res.push(comb(&y, sq, &reference, -sq));
            tracking.push((y.iter().map(|c| c * sq).collect(), -sq));
            res.push(end[0].iter().map(|c| c * (tau * weights.position).sqrt()).collect());
            res.push(end[1].iter().map(|c| c * (tau * weights.velocity).sqrt()).collect());
            res.push(a.iter().map(|c| c * (tau * weights.accel).sqrt()).collect());
            if tilt {
                res.push(alpha.iter().map(|c| c * (tau * weights.tilt_acc).sqrt()).collect());
            }
            // The QP's rows keep BOUND_SHRINK of each bound free: what the
            // solver's tolerance may exceed them by stays within the bound.
            // `next`: whether the relaxed QP keeps the row too (the inputs
            // and the next sample's state).
            // Level 0, 1: the full and the relaxed QP keep the row; 2: the full only.
            let mut bound = |q: &Affine, b: f64, level: u8| {
                let b = b * (1.0 - BOUND_SHRINK);
                for sign in [1.0, -1.0] {
                    let row: Affine = q.iter().map(|c| sign * c).collect();
                    if level <= 1 {
                        rows_next.push((row.clone(), b));
                    }
                    rows.push((row, b));
                }
            };
            let state_level = if k == 0 { 1 } else { 2 };
            bound(&end[0], bounds.p, state_level);
            bound(&end[1], bounds.v, state_level);
            // Braking room: |p + v v_max / a_max| <= p_max, so braking at
            // a_max from there stays within |p| <= p_max (an invariant set:
            // the relaxed QP always has the braking input).
            if bounds.a > 0.0 {
                bound(&comb(&end[0], 1.0, &end[1], bounds.v / bounds.a), bounds.p, state_level);
            }
            bound(&a, bounds.a, 0);
            if tilt {
                bound(&end[2], bounds.tilt, state_level);
                bound(&end[3], bounds.tilt_rate, state_level);
                if bounds.tilt_acc > 0.0 {
                    let tb = bounds.tilt_rate / bounds.tilt_acc;
                    bound(&comb(&end[2], 1.0, &end[3], tb), bounds.tilt, state_level);
                }
                bound(&alpha, bounds.tilt_acc, 0);
            }
            s = end;
        }
        let mut h = vec![0.0; n * n];
        let mut fz = vec![0.0; n * 7];
        let zidx = [0, 1, 2, 3, ir, iprev, islow];
        for r in &res {
            for i in 0..n {
                let ri = r[4 + i];
                if ri == 0.0 {
                    continue;
                }
                for j in 0..n {
                    h[i * n + j] += ri * r[4 + j];
                }
                for (c, &zi) in zidx.iter().enumerate() {
                    fz[i * 7 + c] += ri * r[zi];
                }
            }
        }
        let mut fr = vec![0.0; n * blocks];
        for (k, (y, c)) in tracking.iter().enumerate() {
            for i in 0..n {
                fr[i * blocks + k] = y[4 + i] * c;
            }
        }
        let full = Rows::new(&rows, &h, n)?;
        let next = Rows::new(&rows_next, &h, n)?;
        let f = vec![0.0; n];
        Ok(Self { nu, dt, bounds, full, next, fz, fr, blocks, f, state: [0.0; 4], input: [0.0; 2] })
    }

    /// Back to rest at zero.
    pub fn reset(&mut self) {
        self.state = [0.0; 4];
        self.input = [0.0; 2];
        self.full.qp.reset();
        self.next.qp.reset();
    }

    /// Rows active in the full QP's last answer.
    pub fn active(&self) -> usize {
        self.full.qp.active()
    }

    /// The bounds.
    pub fn bounds(&self) -> &AxisBounds {
        &self.bounds
    }

    /// The input to apply now for reference `r` now whose slow part is
    /// `slow` (predicted as slow + (r - slow) e^(-t / T_r)), into
    /// `self.input`, and how it was found: the full QP, else the relaxed
    /// one, else braking.
    pub fn plan(&mut self, r: f64, slow: f64) -> Plan {
        let z = [self.state[0], self.state[1], self.state[2], self.state[3], r, self.input[0], slow];
        for (i, f) in self.f.iter_mut().enumerate() {
            *f = (0..7).map(|c| self.fz[i * 7 + c] * z[c]).sum();
        }
        self.choose()
    }

    /// The input to apply now for the reference `refs[k]` over block k
    /// (one value per block, e.g. the vehicle's known future averaged over
    /// the block: `crate::cue_preview`), as [`AxisMpc::plan`] does.
    pub fn plan_ahead(&mut self, refs: &[f64]) -> Plan {
        let z = [self.state[0], self.state[1], self.state[2], self.state[3], 0.0, self.input[0], 0.0];
        let b = self.blocks;
        for (i, f) in self.f.iter_mut().enumerate() {
            let own: f64 = [0, 1, 2, 3, 5].iter().map(|&c| self.fz[i * 7 + c] * z[c]).sum();
            *f = own + self.fr[i * b..(i + 1) * b].iter().zip(refs).map(|(c, r)| c * r).sum::<f64>();
        }
        self.choose()
    }

    /// The step's input for the linear term in `self.f`: the full QP, else
    /// the relaxed one, else braking.
    fn choose(&mut self) -> Plan {
        let two = self.nu == 2;
        if let Ok(u) = self.full.solve(&self.f, &self.state) {
            self.input = [u[0], if two { u[1] } else { 0.0 }];
            return Plan::Full;
        }
        if let Ok(u) = self.next.solve(&self.f, &self.state) {
            self.input = [u[0], if two { u[1] } else { 0.0 }];
            return Plan::Next;
        }
        self.input = brake_input(&self.state, &self.bounds, self.dt);
        Plan::Brake
    }

    /// The state one step later under the input held (exact for the double integrators).
    pub fn advance(&mut self) {
        self.state = advance_state(&self.state, &self.input, self.dt);
    }
}

/// The longest time constant (s) of the brake law ([`brake_time`]): at a
/// step of this or longer the law stops a rate in one step where it can,
/// as it always did at 100 and 50 Hz (no plan refused on either reference
/// platform there); at a shorter step it brakes as at this one, not harder
/// (at 1 kHz, a = -v / dt put every acceleration at the reach's bound at
/// once, which desk6's force limit refuses: `docs/cueing.md` section 5).
pub const BRAKE_TIME: f64 = 0.01;

/// The brake law's time constant (s) of a rate bounded by `v_max` with the
/// acceleration bound `a_max` at step `dt` (s): tau = max(dt, min(BRAKE_TIME,
/// v_max / a_max)), dt where a_max <= 0. Exactly dt when dt >= BRAKE_TIME.
/// tau <= v_max / a_max + dt / 2 keeps the invariant set of
/// [`in_invariant_set`] invariant under a = clamp(-v / tau, -a_max, a_max):
/// p' + v' v_max / a_max - (p + v v_max / a_max) = v dt (1 - dt / (2 tau) -
/// v_max / (a_max tau)) <= 0 for v > 0 unsaturated, h (v - v_max) - a_max
/// dt^2 / 2 <= 0 saturated (and alike for v < 0).
pub fn brake_time(v_max: f64, a_max: f64, dt: f64) -> f64 {
    if a_max > 0.0 {
        dt.max(BRAKE_TIME.min(v_max / a_max))
    } else {
        dt
    }
}

/// The brake law's rate of change of a rate `v` bounded by `v_max` with
/// the acceleration bound `a_max` at step `dt` (s): clamp(-v / tau, -a_max,
/// a_max) with tau = [`brake_time`], and -v / dt (zero in this step) where
/// that is at most a_max dt / tau (|v| <= a_max dt^2 / tau): a rate is at
/// rest in a finite number of steps, none braked harder than a_max dt / tau
/// by the stop. At 100 Hz and slower tau = dt: clamp(-v / dt, -a_max, a_max).
/// The quotient is -v times the rounded 1 / tau (1 / dt): the reciprocal
/// does not depend on v, so the brake tail's walk (`cue_backup`) takes it
/// once and multiplies, off the chain from one state to the next (a
/// division's latency there was most of a step of the walk).
pub fn brake_rate(v: f64, v_max: f64, a_max: f64, dt: f64) -> f64 {
    let tau = brake_time(v_max, a_max, dt);
    let by = if v.abs() <= a_max * dt * dt / tau { dt } else { tau };
    (-v * (1.0 / by)).clamp(-a_max, a_max)
}

/// The braking input of an axis at `state` [p, v, theta, omega] within
/// `bounds`: every rate toward zero by [`brake_rate`], at most |a|, |alpha|
/// of the bounds.
pub fn brake_input(state: &[f64; 4], bounds: &AxisBounds, dt: f64) -> [f64; 2] {
    [brake_rate(state[1], bounds.v, bounds.a, dt), brake_rate(state[3], bounds.tilt_rate, bounds.tilt_acc, dt)]
}

/// The state [p, v, theta, omega] one step `dt` (s) later under `input`
/// [a, alpha] held (exact for the double integrators).
pub fn advance_state(state: &[f64; 4], input: &[f64; 2], dt: f64) -> [f64; 4] {
    let [a, al] = *input;
    let [p, v, th, om] = *state;
    [p + v * dt + 0.5 * a * dt * dt, v + a * dt, th + om * dt + 0.5 * al * dt * dt, om + al * dt]
}

/// Whether `state` [p, v, theta, omega] is in the invariant set of
/// `bounds`: |p|, |v|, |theta|, |omega| within them and the braking room
/// |p + v v_max / a_max| <= p_max, |theta + omega omega_max / alpha_max| <=
/// theta_max (from there braking at the bounds' accelerations stays inside;
/// `docs/cueing.md` section 5). Bounds are compared with a relative 1e-9
/// (rounding of the advance against the QP's prediction).
pub fn in_invariant_set(state: &[f64; 4], bounds: &AxisBounds) -> bool {
    let room = |p: f64, v: f64, pm: f64, vm: f64, am: f64| {
        let tol = 1.0 + 1e-9;
        p.abs() <= pm * tol && v.abs() <= vm * tol && (am <= 0.0 || (p + v * vm / am).abs() <= pm * tol)
    };
    room(state[0], state[1], bounds.p, bounds.v, bounds.a)
        && room(state[2], state[3], bounds.tilt, bounds.tilt_rate, bounds.tilt_acc)
}
