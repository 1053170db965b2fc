//! Simulation: the platform's motion under actuator forces, by the classical
//! fourth-order Runge-Kutta method (RK4) with a fixed time step on the state
//! y = (x, x'), with x'' = [`forward_dynamics`] of the state and the forces.
//!
//! The forces ([`Force`]) are evaluated at each of the four stage times
//! t, t + h/2, t + h/2, t + h, at each stage's state:
//! - [`Force::Table`]: a table `t,tau1..tau6` held constant from one row to
//!   the next (zero-order hold, [`TauTable::at`]). A force that jumps inside
//!   a step costs RK4 its order on that step (the jump is a discontinuity of
//!   x''); rows on step boundaries keep it.
//! - [`Force::FeedForward`]: the inverse solution of a [`Reference`]
//!   trajectory at the stage time, on the controller's model (which knows no
//!   payload, see below), optionally with a joint-space PD loop [`Pd`] on
//!   top: tau_i += kp (d_i,ref - d_i) + kd (d_i,ref' - d_i'), d and d' from
//!   the inverse kinematics of the reference and of the stage's state.
//!
//! What-ifs ([`Options`]): a payload (kg), a point mass at the platform's
//! centre of mass ([`Platform::with_payload`]), that the plant carries but
//! the feed-forward does not know about; and a symmetric saturation of every
//! tau_i at +-`tau_limit` (N), applied after the PD loop, at every stage.
//! An actuator cannot push past its force limit: when the platform file's
//! `[limits]` has one (`force_max` or `force = [min, max]`), every tau_i is
//! also clamped to it (after `tau_limit`), at every stage; without one
//! nothing changes.
//!
//! Step size: [`DEFAULT_DT`] = 1 ms. Open loop, the platform under fixed
//! forces is unstable (the largest eigenvalue of d x''/d x at fixed tau is
//! 99.6 s^-2 on tsai2000: errors grow as exp(10 t / s), 1e9-fold over a
//! case's period), so an exact feed-forward replay meets 1e-9 m / rad for
//! 0.6 s at 1 ms (2.6e-10 on case 1, 1.9e-10 on case 3 at 0.6 s) and,
//! held by a PD loop that is zero on the exact trajectory, over the whole
//! period (4.6e-11 to 2.6e-10); the error falls 15.8 to 16.5 times per
//! halving of dt (see `tests/simulate.rs`).
//!
//! Like every algorithm of the crate, [`Simulator`] is built once (model,
//! workspaces, force input) and then steps without allocating.

// SimError carries the failing state (it is Copy, so that a failure on the
// stepping path allocates nothing): larger than clippy's default, on purpose.
#![allow(clippy::result_large_err)]

use std::ops::ControlFlow;
use std::path::Path;

use crate::csv_columns::{read_columns, ColumnError, ColumnSpec};
use crate::forward_dynamics::{forward_dynamics, FdError, FdWorkspace};
use crate::kinematics::inverse_kinematics;
use crate::platform::{Platform, LIMBS};
use crate::status::{SolveError, Status};
use crate::substructure;
use crate::trajectory::{Case, Sample};
use crate::workspace::Workspace;

/// The default time step (s): 1 ms, at which every built-in case replays to
/// within 1e-9 m / rad (see the module notes for the horizon).
pub const DEFAULT_DT: f64 = 1e-3;

/// The state of the platform at time `t`: pose x and its rate x'.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct State {
    /// Time (s).
    pub t: f64,
    /// Pose (m, rad: RPY angles).
    pub x: [f64; 6],
    /// d/dt of the pose (m/s, rad/s).
    pub xd: [f64; 6],
}

impl State {
    /// The state of a sample (its x'' is dropped).
    pub fn of(s: &Sample) -> Self {
        Self { t: s.t, x: s.x, xd: s.xd }
    }

    /// A sample of this state with acceleration `xdd`.
    pub fn with_xdd(&self, xdd: [f64; 6]) -> Sample {
        Sample { t: self.t, x: self.x, xd: self.xd, xdd }
    }
}

/// One instant of a simulation: the state with its acceleration (a
/// trajectory sample) and the actuator forces that act there.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepRecord {
    /// t, x, x' and the x'' that forward dynamics gives under `tau`.
    pub sample: Sample,
    /// The actuator forces at that instant (N), after saturation.
    pub tau: [f64; LIMBS],
}

// ---------------------------------------------------------------------------
// Payload.

/// Why a payload cannot be added.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum PayloadError {
    /// The mass is NaN or infinite.
    #[error("the payload mass is not a finite number")]
    NonFinite,
    /// The mass is negative.
    #[error("the payload mass must be >= 0 kg, found {0}")]
    Negative(f64),
}

impl Platform {
    /// This platform carrying a payload of `mass` kg: a point mass at the
    /// platform's centre of mass. The platform mass becomes m_P + `mass`;
    /// its inertia about the centre of mass, which does not move, is
    /// unchanged (a point mass has none about itself). The name gets
    /// ` + <mass> kg payload`. A zero payload gives an equal model.
    pub fn with_payload(&self, mass: f64) -> Result<Platform, PayloadError> {
        if !mass.is_finite() {
            return Err(PayloadError::NonFinite);
        }
        if mass < 0.0 {
            return Err(PayloadError::Negative(mass));
        }
        if mass == 0.0 {
            return Ok(self.clone());
        }
        let mut spec = self.spec();
        spec.platform_mass += mass;
        // The plant carries it: it is no longer a what-if of the model.
        spec.payload_mass = None;
        spec.name = format!("{} + {mass} kg payload", spec.name);
        // The spec came from a valid model and only its mass grew.
        Ok(Platform::new(&spec).unwrap_or_else(|_| self.clone()))
    }
}

// ---------------------------------------------------------------------------
// Force tables.

/// The columns of a force table; others are ignored.
pub const TAU_COLUMNS: ColumnSpec =
    ColumnSpec { required: &["t", "tau1", "tau2", "tau3", "tau4", "tau5", "tau6"], optional: &[] };

/// Why a force table is not valid.
#[derive(Debug, thiserror::Error)]
pub enum TauTableError {
    /// The CSV could not be read (the error names file, line and column).
    #[error(transparent)]
    Columns(#[from] ColumnError),
    /// A number is NaN or infinite.
    #[error("{path}:{line}: field `{field}` is not a finite number")]
    NonFinite {
        /// File path.
        path: String,
        /// 1-based line.
        line: u64,
        /// Column name.
        field: &'static str,
    },
    /// A row's time is not after the previous row's.
    #[error("{path}:{line}: `t` = {t} s is not after the previous row's {previous} s (times must increase)")]
    NotIncreasing {
        /// File path.
        path: String,
        /// 1-based line.
        line: u64,
        /// This row's time (s).
        t: f64,
        /// The previous row's time (s).
        previous: f64,
    },
}

/// Actuator forces against time, held constant between rows (zero-order
/// hold): at time t the forces are those of the last row with t_k <= t;
/// before the first row those of the first row, after the last row those of
/// the last. Times strictly increase.
#[derive(Debug, Clone, PartialEq)]
pub struct TauTable {
    times: Vec<f64>,
    taus: Vec<[f64; LIMBS]>,
}

impl TauTable {
    /// A table from (line, t, tau) rows; `origin` names it in errors.
    fn build(origin: &str, rows: impl Iterator<Item = (u64, f64, [f64; LIMBS])>) -> Result<Self, TauTableError> {
        let (mut times, mut taus) = (Vec::new(), Vec::new());
        for (line, t, tau) in rows {
            let bad = |field| TauTableError::NonFinite { path: origin.to_string(), line, field };
            if !t.is_finite() {
                return Err(bad(TAU_COLUMNS.required[0]));
            }
            if let Some(k) = tau.iter().position(|v| !v.is_finite()) {
                return Err(bad(TAU_COLUMNS.required[1 + k]));
            }
            if let Some(&previous) = times.last() {
                if t <= previous {
                    return Err(TauTableError::NotIncreasing { path: origin.to_string(), line, t, previous });
                }
            }
            times.push(t);
            taus.push(tau);
        }
        Ok(Self { times, taus })
    }

    /// A table from rows (t (s), tau (N)); errors count rows from 1 as lines.
    pub fn from_rows(rows: &[(f64, [f64; LIMBS])]) -> Result<Self, TauTableError> {
        if rows.is_empty() {
            return Err(ColumnError::NoRows { path: "(rows)".into() }.into());
        }
        Self::build("(rows)", rows.iter().enumerate().map(|(k, (t, tau))| (k as u64 + 1, *t, *tau)))
    }

    /// Reads a table CSV (columns `t,tau1..tau6` in any order, others
    /// ignored) from any reader; `origin` names it in errors.
    pub fn read<R: std::io::Read>(reader: R, origin: &str) -> Result<Self, TauTableError> {
        let table = read_columns(reader, origin, &TAU_COLUMNS)?;
        Self::build(origin, table.rows.iter().map(|(line, v)| (*line, v[0], std::array::from_fn(|k| v[1 + k]))))
    }

    /// Reads a table CSV file.
    pub fn load(path: &Path) -> Result<Self, TauTableError> {
        let origin = path.display().to_string();
        let file = std::fs::File::open(path).map_err(|source| ColumnError::Read { path: origin.clone(), source })?;
        Self::read(file, &origin)
    }

    /// The first row's time (s).
    pub fn start(&self) -> f64 {
        self.times[0]
    }

    /// The forces at time `t` (zero-order hold). Allocation-free.
    pub fn at(&self, t: f64) -> &[f64; LIMBS] {
        let k = self.times.partition_point(|&tk| tk <= t);
        &self.taus[k.saturating_sub(1)]
    }
}

// ---------------------------------------------------------------------------
// Reference trajectories.

/// Why a sampled trajectory cannot be a reference.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReferenceError {
    /// Fewer than two samples: nothing to interpolate.
    #[error("{origin}: a reference needs at least 2 samples, found {found}")]
    TooFew {
        /// File path.
        origin: String,
        /// Samples found.
        found: usize,
    },
    /// A sample's time is not after the previous one's.
    #[error("{origin}: sample {sample} (1-based, after the header): `t` = {t} s is not after the previous sample's {previous} s")]
    NotIncreasing {
        /// File path.
        origin: String,
        /// 1-based sample number.
        sample: usize,
        /// Its time (s).
        t: f64,
        /// The previous sample's time (s).
        previous: f64,
    },
    /// A number is NaN or infinite.
    #[error("{origin}: sample {sample} (1-based, after the header): field `{field}` is not a finite number")]
    NonFinite {
        /// File path.
        origin: String,
        /// 1-based sample number.
        sample: usize,
        /// The column name.
        field: &'static str,
    },
}

/// A trajectory known at samples, interpolated between them: on each
/// interval [t_k, t_k+1] the pose is the cubic Hermite polynomial through
/// x_k and x_k+1 with slopes x'_k and x'_k+1, the velocity is that
/// polynomial's derivative, and the acceleration is linear between x''_k
/// and x''_k+1. At the samples it gives the samples exactly. The pose and
/// velocity errors are O(h^4) and O(h^3) in the spacing h, the
/// acceleration's O(h^2).
#[derive(Debug, Clone, PartialEq)]
pub struct SampledTrajectory {
    samples: Vec<Sample>,
}

impl SampledTrajectory {
    /// Validates `samples` (at least two, finite, increasing times);
    /// `origin` names them in errors.
    pub fn new(samples: Vec<Sample>, origin: &str) -> Result<Self, ReferenceError> {
        if samples.len() < 2 {
            return Err(ReferenceError::TooFew { origin: origin.into(), found: samples.len() });
        }
        for (k, s) in samples.iter().enumerate() {
            let row = s.to_row();
            if let Some(c) = row.iter().position(|v| !v.is_finite()) {
                return Err(ReferenceError::NonFinite {
                    origin: origin.into(),
                    sample: k + 1,
                    field: crate::trajectory::TRAJECTORY_HEADER[c],
                });
            }
            if k > 0 && s.t <= samples[k - 1].t {
                return Err(ReferenceError::NotIncreasing {
                    origin: origin.into(),
                    sample: k + 1,
                    t: s.t,
                    previous: samples[k - 1].t,
                });
            }
        }
        Ok(Self { samples })
    }

    /// The samples.
    pub fn samples(&self) -> &[Sample] {
        &self.samples
    }

    /// The interpolated sample at `t`, for t in [first t, last t] (a time
    /// outside by at most 1e-9 of the span is taken as the nearest end's
    /// interval, extrapolated); None further out. Allocation-free.
    pub fn sample(&self, t: f64) -> Option<Sample> {
        let s = &self.samples;
        let (t0, t1) = (s[0].t, s[s.len() - 1].t);
        let tol = 1e-9 * (t1 - t0);
        if !(t >= t0 - tol && t <= t1 + tol) {
            return None;
        }
        // The interval [k, k + 1] holding t.
        let k = s.partition_point(|p| p.t <= t).clamp(1, s.len() - 1) - 1;
        let (a, b) = (&s[k], &s[k + 1]);
        let h = b.t - a.t;
        let u = (t - a.t) / h;
        let (u2, u3) = (u * u, u * u * u);
        // Hermite basis and their derivatives in u.
        let (h00, h10, h01, h11) = (2.0 * u3 - 3.0 * u2 + 1.0, u3 - 2.0 * u2 + u, -2.0 * u3 + 3.0 * u2, u3 - u2);
        let (d00, d10, d01, d11) =
            (6.0 * u2 - 6.0 * u, 3.0 * u2 - 4.0 * u + 1.0, -6.0 * u2 + 6.0 * u, 3.0 * u2 - 2.0 * u);
        let mut out = Sample { t, ..Sample::default() };
        for c in 0..6 {
            out.x[c] = h00 * a.x[c] + h10 * h * a.xd[c] + h01 * b.x[c] + h11 * h * b.xd[c];
            out.xd[c] = (d00 * a.x[c] + d01 * b.x[c]) / h + d10 * a.xd[c] + d11 * b.xd[c];
            out.xdd[c] = (1.0 - u) * a.xdd[c] + u * b.xdd[c];
        }
        Some(out)
    }
}

/// The trajectory a simulation follows or is compared with.
#[derive(Debug, Clone, PartialEq)]
pub enum Reference {
    /// A built-in case: exact, at any time (it repeats with period 2 pi / omega).
    Case(Case),
    /// Samples, interpolated ([`SampledTrajectory`]).
    Sampled(SampledTrajectory),
}

impl Reference {
    /// Its first time (s): 0 for a case.
    pub fn start(&self) -> f64 {
        match self {
            Reference::Case(_) => 0.0,
            Reference::Sampled(s) => s.samples[0].t,
        }
    }

    /// Its last time (s), None for a case (defined at any time).
    pub fn end(&self) -> Option<f64> {
        match self {
            Reference::Case(_) => None,
            Reference::Sampled(s) => Some(s.samples[s.samples.len() - 1].t),
        }
    }

    /// Its first sample.
    pub fn first(&self) -> Sample {
        match self {
            Reference::Case(c) => c.trajectory().sample(0.0),
            Reference::Sampled(s) => s.samples[0],
        }
    }

    /// The sample at `t` (None outside a sampled reference). Allocation-free.
    pub fn sample(&self, t: f64) -> Option<Sample> {
        match self {
            Reference::Case(c) => Some(c.trajectory().sample(t)),
            Reference::Sampled(s) => s.sample(t),
        }
    }
}

// ---------------------------------------------------------------------------
// Force inputs and the simulator.

/// A joint-space PD loop on top of the feed-forward.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pd {
    /// Stiffness per limb (N/m), on d_ref - d.
    pub kp: f64,
    /// Damping per limb (N s/m), on d_ref' - d'.
    pub kd: f64,
}

/// The actuator forces of a simulation, evaluated at every RK stage.
#[derive(Debug, Clone, PartialEq)]
pub enum Force {
    /// A table, zero-order hold ([`TauTable::at`]).
    Table(TauTable),
    /// The inverse solution of `reference` at the stage time on the
    /// simulator's model, plus the PD loop if any.
    FeedForward {
        /// The trajectory to follow.
        reference: Reference,
        /// The feedback on the limbs' lengths and rates.
        pd: Option<Pd>,
    },
}

/// What-ifs and the step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Options {
    /// The time step h (s), > 0.
    pub dt: f64,
    /// A payload the plant carries (kg, >= 0), unknown to the feed-forward;
    /// `None`: the model's own what-if ([`Platform::payload_mass`], the
    /// platform file's `[payload]`, 0 without one).
    pub payload: Option<f64>,
    /// Saturation: every tau_i is clamped to [-limit, limit] (N, > 0).
    pub tau_limit: Option<f64>,
}

impl Default for Options {
    fn default() -> Self {
        Self { dt: DEFAULT_DT, payload: None, tau_limit: None }
    }
}

/// Why a simulator cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SetupError {
    /// The time step is not a finite number > 0.
    #[error("the time step dt must be a finite number > 0 s, found {0}")]
    Dt(f64),
    /// The tau limit is not a finite number > 0.
    #[error("the tau limit must be a finite number > 0 N, found {0}")]
    TauLimit(f64),
    /// A PD gain is negative or not finite.
    #[error("the PD gain {name} must be a finite number >= 0, found {value}")]
    Gain {
        /// `kp` or `kd`.
        name: &'static str,
        /// The value given.
        value: f64,
    },
    /// The payload is not valid.
    #[error(transparent)]
    Payload(#[from] PayloadError),
}

impl SetupError {
    /// The option it is about: the name of its field of [`Options`] (`dt`,
    /// `tau_limit`, `payload`) or of [`Pd`] (`kp`, `kd`). Each front end
    /// names that option in its own words (`--dt`, `` `dt` ``).
    pub fn option(&self) -> &'static str {
        match self {
            SetupError::Dt(_) => "dt",
            SetupError::TauLimit(_) => "tau_limit",
            SetupError::Gain { name, .. } => name,
            SetupError::Payload(_) => "payload",
        }
    }
}

/// Why a simulation stopped before its end.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum SimError {
    /// Forward dynamics (or, for the PD loop, the inverse kinematics) has
    /// no answer at a state: the step's start (stage 1) or one of its RK
    /// stages (2..4), at `state`.
    #[error("t = {t} s (RK stage {stage}): {status}: {source}")]
    Infeasible {
        /// The stage time (s).
        t: f64,
        /// 1..=4.
        stage: u8,
        /// The status of the failure.
        status: Status,
        /// The state that has no answer.
        state: State,
        /// What forward dynamics said.
        source: FdError,
    },
    /// The reference's inverse solve failed (the reference itself is
    /// infeasible for the model at that time).
    #[error("t = {t} s: the reference has no inverse solution: {status}: {source}")]
    Reference {
        /// The stage time (s).
        t: f64,
        /// Its status.
        status: Status,
        /// What the inverse solve said.
        source: SolveError,
    },
    /// A stage time lies outside a sampled reference.
    #[error("t = {t} s is outside the reference's [{start}, {end}] s")]
    OutsideReference {
        /// The stage time (s).
        t: f64,
        /// The reference's first time (s).
        start: f64,
        /// Its last time (s).
        end: f64,
    },
}

impl SimError {
    /// The time of the failure (s).
    pub fn t(&self) -> f64 {
        match self {
            SimError::Infeasible { t, .. } | SimError::Reference { t, .. } | SimError::OutsideReference { t, .. } => *t,
        }
    }

    /// Its status (an outside-reference time is a non-finite input).
    pub fn status(&self) -> Status {
        match self {
            SimError::Infeasible { status, .. } | SimError::Reference { status, .. } => *status,
            SimError::OutsideReference { .. } => Status::NonFiniteInput,
        }
    }
}

/// The status of a forward-dynamics failure.
pub fn fd_status(e: &FdError) -> Status {
    match e {
        FdError::State(s) => s.status(),
        FdError::SingularMass { .. } => Status::SingularPose,
        FdError::NonFiniteTau { .. } | FdError::NonFiniteResult => Status::NonFiniteResult,
    }
}

/// How a [`Simulator::run`] ended without error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunEnd {
    /// Steps taken.
    pub steps: usize,
    /// The last state.
    pub last: State,
}

/// An RK4 simulation: the model, the plant (model + payload), the force
/// input and every workspace, built once. [`Simulator::step`] allocates
/// nothing.
#[derive(Debug, Clone)]
pub struct Simulator {
    model: Platform,
    plant: Platform,
    force: Force,
    options: Options,
    fd: FdWorkspace,
    reference_ws: Workspace,
    state_ws: Workspace,
}

fn add(a: &[f64; 6], h: f64, b: &[f64; 6]) -> [f64; 6] {
    std::array::from_fn(|k| a[k] + h * b[k])
}

impl Simulator {
    /// A simulator of `model` (carrying `options.payload`, or the model's
    /// own payload) under `force`.
    /// The feed-forward is the inverse solution on `model` itself (without
    /// the payload).
    pub fn new(model: Platform, force: Force, options: Options) -> Result<Self, SetupError> {
        if !(options.dt.is_finite() && options.dt > 0.0) {
            return Err(SetupError::Dt(options.dt));
        }
        if let Some(l) = options.tau_limit {
            if !(l.is_finite() && l > 0.0) {
                return Err(SetupError::TauLimit(l));
            }
        }
        if let Force::FeedForward { pd: Some(pd), .. } = &force {
            for (name, value) in [("kp", pd.kp), ("kd", pd.kd)] {
                if !(value.is_finite() && value >= 0.0) {
                    return Err(SetupError::Gain { name, value });
                }
            }
        }
        let plant = model.with_payload(options.payload.unwrap_or(model.payload_mass()))?;
        Ok(Self {
            fd: FdWorkspace::new(&plant),
            reference_ws: Workspace::new(&model),
            state_ws: Workspace::new(&plant),
            model,
            plant,
            force,
            options,
        })
    }

    /// The model the feed-forward uses.
    pub fn model(&self) -> &Platform {
        &self.model
    }

    /// The plant: the model with the payload.
    pub fn plant(&self) -> &Platform {
        &self.plant
    }

    /// The options.
    pub fn options(&self) -> &Options {
        &self.options
    }

    /// The force input.
    pub fn force(&self) -> &Force {
        &self.force
    }

    /// The actuator forces at a state (after saturation); `stage` only
    /// labels errors. Allocation-free.
    pub fn tau(&mut self, t: f64, x: &[f64; 6], xd: &[f64; 6], stage: u8) -> Result<[f64; LIMBS], SimError> {
        let Self { model, plant, force, options, reference_ws, state_ws, .. } = self;
        let mut tau = match force {
            Force::Table(table) => *table.at(t),
            Force::FeedForward { reference, pd } => {
                let r = reference.sample(t).ok_or(SimError::OutsideReference {
                    t,
                    start: reference.start(),
                    end: reference.end().unwrap_or(f64::INFINITY),
                })?;
                substructure::solve(model, reference_ws, &r).map_err(|source| SimError::Reference {
                    t,
                    status: source.status(),
                    source,
                })?;
                let sol = &reference_ws.solution;
                let mut tau = sol.tau;
                if let Some(pd) = pd {
                    let s = Sample { t, x: *x, xd: *xd, xdd: [0.0; 6] };
                    inverse_kinematics(plant, state_ws, &s).map_err(|e| SimError::Infeasible {
                        t,
                        stage,
                        status: e.status(),
                        state: State { t, x: *x, xd: *xd },
                        source: FdError::State(e),
                    })?;
                    let l = &state_ws.limbs;
                    for i in 0..LIMBS {
                        tau[i] += pd.kp * (sol.d[i] - l.d[i]) + pd.kd * (sol.d_dot[i] - l.q_dot.z[i]);
                    }
                }
                tau
            }
        };
        if let Some(limit) = options.tau_limit {
            for v in &mut tau {
                *v = v.clamp(-limit, limit);
            }
        }
        if let Some(limits) = plant.limits() {
            for v in &mut tau {
                *v = limits.saturate(*v);
            }
        }
        Ok(tau)
    }

    /// x'' and tau at a state. Allocation-free.
    fn derivative(&mut self, t: f64, x: &[f64; 6], xd: &[f64; 6], stage: u8) -> Result<StepRecord, SimError> {
        let tau = self.tau(t, x, xd, stage)?;
        let state = State { t, x: *x, xd: *xd };
        let sample = state.with_xdd([0.0; 6]);
        forward_dynamics(&self.plant, &mut self.fd, &sample, &tau).map_err(|source| SimError::Infeasible {
            t,
            stage,
            status: fd_status(&source),
            state,
            source,
        })?;
        Ok(StepRecord { sample: state.with_xdd(self.fd.solution.xdd), tau })
    }

    /// The record of a state: its x'' and tau (stage 1 of a step from it).
    pub fn evaluate(&mut self, state: &State) -> Result<StepRecord, SimError> {
        self.derivative(state.t, &state.x, &state.xd, 1)
    }

    /// One RK4 step of `dt` from `state`: the record of `state` (stage 1)
    /// and the state at t + dt. Allocation-free.
    pub fn step(&mut self, state: &State) -> Result<(StepRecord, State), SimError> {
        let h = self.options.dt;
        let (t, x, v) = (state.t, &state.x, &state.xd);
        let r1 = self.derivative(t, x, v, 1)?;
        let a1 = r1.sample.xdd;
        let (x2, v2) = (add(x, 0.5 * h, v), add(v, 0.5 * h, &a1));
        let a2 = self.derivative(t + 0.5 * h, &x2, &v2, 2)?.sample.xdd;
        let (x3, v3) = (add(x, 0.5 * h, &v2), add(v, 0.5 * h, &a2));
        let a3 = self.derivative(t + 0.5 * h, &x3, &v3, 3)?.sample.xdd;
        let (x4, v4) = (add(x, h, &v3), add(v, h, &a3));
        let a4 = self.derivative(t + h, &x4, &v4, 4)?.sample.xdd;
        let h6 = h / 6.0;
        let next = State {
            t: t + h,
            x: std::array::from_fn(|k| x[k] + h6 * (v[k] + 2.0 * v2[k] + 2.0 * v3[k] + v4[k])),
            xd: std::array::from_fn(|k| v[k] + h6 * (a1[k] + 2.0 * a2[k] + 2.0 * a3[k] + a4[k])),
        };
        Ok((r1, next))
    }

    /// `steps` steps from `initial`, at times t_k = t_0 + k dt (computed,
    /// not summed); `each` sees the records of t_0 .. t_steps (steps + 1 of
    /// them) and may stop the run early (Break). Stops at the first
    /// infeasible state with its error. Allocates nothing of its own.
    pub fn run(
        &mut self,
        initial: State,
        steps: usize,
        mut each: impl FnMut(&StepRecord) -> ControlFlow<()>,
    ) -> Result<RunEnd, SimError> {
        let t0 = initial.t;
        let mut state = initial;
        for k in 0..steps {
            let (record, mut next) = self.step(&state)?;
            if each(&record).is_break() {
                return Ok(RunEnd { steps: k, last: state });
            }
            next.t = t0 + (k + 1) as f64 * self.options.dt;
            state = next;
        }
        let record = self.evaluate(&state)?;
        let _ = each(&record);
        Ok(RunEnd { steps, last: state })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_order_hold_takes_the_last_row_at_or_before_t() {
        let table = TauTable::from_rows(&[(0.0, [1.0; 6]), (0.5, [2.0; 6]), (1.0, [3.0; 6])]).unwrap();
        for (t, want) in [(-1.0, 1.0), (0.0, 1.0), (0.49, 1.0), (0.5, 2.0), (0.99, 2.0), (1.0, 3.0), (7.0, 3.0)] {
            assert_eq!(table.at(t)[0], want, "t = {t}");
        }
        let e = TauTable::from_rows(&[(0.0, [1.0; 6]), (0.0, [2.0; 6])]).unwrap_err();
        assert!(matches!(e, TauTableError::NotIncreasing { line: 2, .. }), "{e}");
        let e = TauTable::read("t,tau1,tau2,tau3,tau4,tau5\n0,1,2,3,4,5\n".as_bytes(), "f.csv").unwrap_err();
        assert_eq!(e.to_string(), "f.csv:1: no column `tau6` (the header needs t,tau1,tau2,tau3,tau4,tau5,tau6)");
        let e = TauTable::read("t,tau1,tau2,tau3,tau4,tau5,tau6\n0,1,2,3,inf,5,6\n".as_bytes(), "f.csv").unwrap_err();
        assert_eq!(e.to_string(), "f.csv:2: field `tau4` is not a finite number");
    }

    #[test]
    fn hermite_interpolation_is_exact_at_the_samples_and_for_cubics() {
        // x = t^3 - 2 t^2 + t / 2: a cubic, reproduced exactly with its
        // derivative; x'' = 6 t - 4 is linear, reproduced too.
        let f = |t: f64| {
            let mut s = Sample { t, ..Sample::default() };
            for c in 0..6 {
                let k = c as f64 + 1.0;
                s.x[c] = k * (t * t * t - 2.0 * t * t + 0.5 * t);
                s.xd[c] = k * (3.0 * t * t - 4.0 * t + 0.5);
                s.xdd[c] = k * (6.0 * t - 4.0);
            }
            s
        };
        let samples: Vec<Sample> = [0.0, 0.3, 0.5, 1.1].iter().map(|&t| f(t)).collect();
        let r = SampledTrajectory::new(samples.clone(), "mem").unwrap();
        for s in &samples {
            assert_eq!(r.sample(s.t).unwrap(), *s);
        }
        for t in [0.01, 0.2, 0.41, 0.77, 1.05] {
            let (got, want) = (r.sample(t).unwrap(), f(t));
            for c in 0..6 {
                assert!((got.x[c] - want.x[c]).abs() < 1e-14, "x t={t}");
                assert!((got.xd[c] - want.xd[c]).abs() < 1e-13, "xd t={t}");
                assert!((got.xdd[c] - want.xdd[c]).abs() < 1e-13, "xdd t={t}");
            }
        }
        assert!(r.sample(1.2).is_none() && r.sample(-0.1).is_none());
        let e = SampledTrajectory::new(vec![f(0.0), f(0.0)], "mem").unwrap_err();
        assert!(matches!(e, ReferenceError::NotIncreasing { sample: 2, .. }), "{e}");
    }

    #[test]
    fn a_payload_adds_mass_only() {
        let p = Platform::preset("tsai2000").unwrap();
        let q = p.with_payload(0.3).unwrap();
        assert_eq!(q.mass(), p.mass() + 0.3);
        assert_eq!(q.inertia(), p.inertia());
        assert_eq!(q.platform_joint(2), p.platform_joint(2));
        assert_eq!(p.with_payload(0.0).unwrap(), p);
        assert_eq!(p.with_payload(-1.0).unwrap_err(), PayloadError::Negative(-1.0));
        assert_eq!(p.with_payload(f64::NAN).unwrap_err(), PayloadError::NonFinite);
    }
}
