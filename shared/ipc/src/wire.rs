//! The zero-copy wire protocol between `sgpd` and its clients, version 2:
//! one request-response service for every request kind, a request being a
//! header and a window of up to [`WINDOW`] samples (an iceoryx2 slice), its
//! response a header and one answer per sample. The byte-by-byte layout is
//! documented in `docs/wire.md`; the tests below hold the layout to that
//! page.
//!
//! One service, not one per kind: every kind takes 19 numbers per sample
//! (t and three 6-vectors) and answers in the same shape, so one layout
//! serves all three at no cost; a client needs one connection for all its
//! questions; and the daemon's one server loop keeps its fairness and its
//! per-client order across kinds for free.
//!
//! iceoryx2 compares only a type's name, size and alignment: two layouts
//! with the same size and another field order would connect and misread each
//! other. So the type names carry [`WIRE_VERSION`], and the layout test pins
//! every field's offset: changing a field without bumping the version fails
//! the build's tests. A version-1 client has other type names and is refused
//! when it opens the service.
//!
//! Conversion between these arrays and the solver's types happens here and
//! only here.

use iceoryx2::prelude::ZeroCopySend;

use sgp_core::cueing::{CueError, CueFlags, CueSample, Delivered};
use sgp_core::forward_dynamics::{FdError, FdSolution};
use sgp_core::forward_kinematics::{FkError, FkField, FkSolution, LimbInput};
use sgp_core::limits::{Breach, LimitCheck, LimitKind};
use sgp_core::maneuver::{VehicleSample, VEHICLE_COLUMNS};
use sgp_core::status::{InputField, SolveError, Status};
use sgp_core::trajectory::Sample;
use sgp_core::workspace::Solution;

/// The layout version, part of every type name.
pub const WIRE_VERSION: u32 = 2;
/// The most samples one request may carry (the services' slice length).
pub const WINDOW: usize = 64;
/// iceoryx2 type name of [`SampleIn`], the request's slice element.
pub const REQUEST_TYPE_NAME: &str = "sgp.SampleIn.v2";
/// iceoryx2 type name of [`RequestHeader`].
pub const REQUEST_HEADER_TYPE_NAME: &str = "sgp.RequestHeader.v2";
/// iceoryx2 type name of [`SampleOut`], the response's slice element.
pub const RESPONSE_TYPE_NAME: &str = "sgp.SampleOut.v2";
/// iceoryx2 type name of [`ResponseHeader`].
pub const RESPONSE_HEADER_TYPE_NAME: &str = "sgp.ResponseHeader.v2";

pub use crate::service::{DEFAULT_MAX_CLIENTS, DEFAULT_SERVICE, MAX_IN_FLIGHT};

/// What a request asks (the header's `kind`); with the `clap` feature also
/// a command-line value (`--kind inverse|forward|fk`).
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Kind {
    /// Inverse dynamics: (x, x', x'') -> tau, lambda.
    Inverse = 1,
    /// Forward dynamics: (x, x', tau) -> x'', lambda.
    Forward = 2,
    /// Forward kinematics: (d, d', d'') -> x, x', x''.
    Fk = 3,
    /// Motion cueing: one vehicle sample (t, f, w) -> the next platform
    /// sample (x, x', x''), its tau, d and what it delivers, per client state.
    Cue = 4,
}

impl Kind {
    /// Every kind, in code order.
    pub const ALL: [Kind; 4] = [Kind::Inverse, Kind::Forward, Kind::Fk, Kind::Cue];

    /// The wire code.
    pub fn code(self) -> u32 {
        self as u32
    }

    /// The kind of a wire code, if it is one.
    pub fn from_code(code: u32) -> Option<Kind> {
        Self::ALL.into_iter().find(|k| k.code() == code)
    }

    /// Its name (`inverse`, `forward`, `fk`, `cue`).
    pub fn name(self) -> &'static str {
        match self {
            Kind::Inverse => "inverse",
            Kind::Forward => "forward",
            Kind::Fk => "fk",
            Kind::Cue => "cue",
        }
    }
}

/// Request flag bits.
pub mod flags {
    /// Do not fill `lambda` (it is written as zeros): saves the copy of 18
    /// numbers per sample for controllers that only need tau.
    pub const SKIP_LAMBDA: u32 = 1 << 0;
    /// Forward kinematics: start the window's first sample from the
    /// header's `guess` instead of this client's previous answer.
    pub const FK_GUESS: u32 = 1 << 1;
    /// Forward kinematics: start the window's first sample cold (the
    /// platform's home pose, or the derived default) instead of this
    /// client's previous answer.
    pub const FK_COLD: u32 = 1 << 2;
    /// Motion cueing: reset this client's cueing state (the neutral pose at
    /// rest, the vehicle taken as at rest before) before the window's first
    /// sample; that sample's t starts the time steps afresh.
    pub const CUE_RESET: u32 = 1 << 3;
    /// Every flag this version defines; any other bit set gives `bad_request`.
    pub const KNOWN: u32 = SKIP_LAMBDA | FK_GUESS | FK_COLD | CUE_RESET;
}

/// The request's user header: what is asked, and how the daemon wakes the
/// client. 88 bytes, alignment 8.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("sgp.RequestHeader.v2")]
pub struct RequestHeader {
    /// The client's iceoryx2 listener id on the response-ready event service
    /// (u128 as [low, high] 64-bit halves); [0, 0] asks for no wake-up (a
    /// client that spins).
    pub listener_id: [u64; 2],
    /// The client's sequence number, echoed in the response.
    pub seq: u64,
    /// The client's own tag, echoed in the response.
    pub tag: u64,
    /// [`Kind`] code.
    pub kind: u32,
    /// [`flags`] bits.
    pub flags: u32,
    /// Forward kinematics with [`flags::FK_GUESS`]: the first sample's start
    /// [x, y, z (m), phi_x, phi_y, phi_z (rad)]; else ignored.
    pub guess: [f64; 6],
}

impl RequestHeader {
    /// The header for listener id `id` (0: no wake-up), kind inverse.
    pub fn for_listener(id: u128) -> Self {
        Self { listener_id: [id as u64, (id >> 64) as u64], kind: Kind::Inverse.code(), ..Self::default() }
    }

    /// The listener id (0: no wake-up).
    pub fn listener(&self) -> u128 {
        self.listener_id[0] as u128 | ((self.listener_id[1] as u128) << 64)
    }
}

/// One sample of a request: t and three 6-vectors whose meaning depends on
/// the kind. 152 bytes, alignment 8.
///
/// | kind | `a` | `b` | `c` |
/// |---|---|---|---|
/// | inverse | x (m, rad) | x' | x'' |
/// | forward | x | x' | tau (N) |
/// | fk | d (m) | d' (m/s) | d'' (m/s^2) |
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("sgp.SampleIn.v2")]
pub struct SampleIn {
    /// Sample time (s), echoed.
    pub t: f64,
    /// x (inverse, forward) or d (fk).
    pub a: [f64; 6],
    /// x' (inverse, forward) or d' (fk).
    pub b: [f64; 6],
    /// x'' (inverse), tau (forward) or d'' (fk).
    pub c: [f64; 6],
}

/// The response's user header. 48 bytes, alignment 8.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
#[type_name("sgp.ResponseHeader.v2")]
pub struct ResponseHeader {
    /// The request's sequence number.
    pub seq: u64,
    /// The request's tag.
    pub tag: u64,
    /// The request's kind code (as sent, even when unknown).
    pub kind: u32,
    /// `ok` (0), or `bad_request` when the header could not be read
    /// (unknown kind, unknown flag bits, no samples): then every sample's
    /// status is `bad_request` too.
    pub status: u32,
    /// For `bad_request`: the unknown flag bits, else 0.
    pub detail_index: u32,
    /// Samples answered (= samples sent).
    pub count: u32,
    /// The daemon's own service time for the whole window (ns): from taking
    /// the request to having written the response, before sending it.
    pub service_ns: u64,
    /// Must be 0.
    pub reserved: u64,
}

/// The answer to one sample. 336 bytes, alignment 8.
///
/// | kind | `a` | `b` | `c` | `lambda` | `condition` | `extra` | `iterations` |
/// |---|---|---|---|---|---|---|---|
/// | inverse | tau (N) | d (m) | d' (m/s) | yes | platform system | NaN | 0 |
/// | forward | x'' | zeros | zeros | yes | platform system | A~'s condition | 0 |
/// | fk | x | x' | x'' | zeros | Jacobian J~ | length residual (m) | Newton steps |
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("sgp.SampleOut.v2")]
pub struct SampleOut {
    /// [`Status`] code: 0 ok; otherwise `a`, `b`, `c`, `lambda` are 0.
    pub status: u32,
    /// Which item the status is about (see `docs/wire.md`).
    pub detail_index: u32,
    /// The sample's time (s).
    pub t: f64,
    /// tau (inverse), x'' (forward) or x (fk).
    pub a: [f64; 6],
    /// d (inverse), zeros (forward) or x' (fk).
    pub b: [f64; 6],
    /// d' (inverse), zeros (forward) or x'' (fk).
    pub c: [f64; 6],
    /// lambda = [X_B1, Y_B1, Z_B1, ..., Z_B6]: force of limb i on the
    /// platform (N, world frame); zeros for fk and with `SKIP_LAMBDA`.
    pub lambda: [f64; 18],
    /// 1-norm condition number: of the platform's 6x6 system (inverse,
    /// forward), of the scaled Jacobian (fk); NaN when not computed.
    pub condition: f64,
    /// The value the status is about (see `docs/wire.md`); else NaN.
    pub detail_value: f64,
    /// forward: the condition of the scaled mass matrix A~; fk: the largest
    /// length residual (m); else NaN.
    pub extra: f64,
    /// fk: Newton steps taken; else 0.
    pub iterations: u32,
    /// Inverse dynamics, solved: the design limits the sample breaks, as
    /// [`LimitKind`] bits (0 when within them, and always 0 on a platform
    /// without `[limits]`); then `detail_index` is the first breach's limb
    /// and `detail_value` its value. Else 0.
    pub warnings: u32,
}

impl Default for SampleOut {
    fn default() -> Self {
        Self {
            status: 0,
            detail_index: 0,
            t: 0.0,
            a: [0.0; 6],
            b: [0.0; 6],
            c: [0.0; 6],
            lambda: [0.0; 18],
            condition: f64::NAN,
            detail_value: f64::NAN,
            extra: f64::NAN,
            iterations: 0,
            warnings: 0,
        }
    }
}

impl SampleIn {
    /// An inverse-dynamics sample.
    pub fn inverse(s: &Sample) -> Self {
        Self { t: s.t, a: s.x, b: s.xd, c: s.xdd }
    }

    /// A forward-dynamics sample: the state (x, x' of `state`; its x'' is
    /// not sent) and the actuator forces (N).
    pub fn forward(state: &Sample, tau: &[f64; 6]) -> Self {
        Self { t: state.t, a: state.x, b: state.xd, c: *tau }
    }

    /// A forward-kinematics sample at time `t` (s).
    pub fn fk(t: f64, input: &LimbInput) -> Self {
        Self { t, a: input.d, b: input.d_dot, c: input.d_ddot }
    }

    /// The inverse-dynamics sample it carries.
    pub fn sample(&self) -> Sample {
        Sample { t: self.t, x: self.a, xd: self.b, xdd: self.c }
    }

    /// The forward-dynamics state (x'' zero) and forces it carries.
    pub fn state_and_tau(&self) -> (Sample, [f64; 6]) {
        (Sample { t: self.t, x: self.a, xd: self.b, xdd: [0.0; 6] }, self.c)
    }

    /// The limb lengths and rates it carries.
    pub fn limb_input(&self) -> LimbInput {
        LimbInput { d: self.a, d_dot: self.b, d_ddot: self.c }
    }

    /// A motion-cueing sample: t, then `a` = [fx, fy, fz, wx, wy, wz]
    /// (m/s^2, rad/s, vehicle frame); `b`, `c` zeros (ignored).
    pub fn cue(v: &VehicleSample) -> Self {
        Self { t: v.t, a: [v.f[0], v.f[1], v.f[2], v.w[0], v.w[1], v.w[2]], ..Self::default() }
    }

    /// The vehicle sample it carries (`a` = [fx, fy, fz, wx, wy, wz]).
    pub fn vehicle(&self) -> VehicleSample {
        VehicleSample { t: self.t, f: [self.a[0], self.a[1], self.a[2]], w: [self.a[3], self.a[4], self.a[5]] }
    }
}

/// Where a `cue` answer keeps its numbers in `SampleOut::lambda` (which the
/// cue kind does not fill with limb forces): the index of the first of each.
pub mod cue_slot {
    /// tau_1..tau_6 (N), the cued sample's actuator forces.
    pub const TAU: usize = 0;
    /// d_1..d_6 (m), its limb lengths.
    pub const D: usize = 6;
    /// f_d: the specific force delivered at the head (m/s^2, platform frame), 3 numbers.
    pub const F_D: usize = 12;
    /// omega_d: the platform's angular velocity (rad/s, platform frame), 3 numbers.
    pub const OMEGA_D: usize = 15;
}

/// The bits of a `cue` answer's `iterations`: the [`CueFlags`] bits, in order.
pub const CUE_FLAG_BITS: [u32; 3] = [CueFlags::TILT_CLIPPED, CueFlags::GOVERNED, CueFlags::HELD];

/// A `cue` answer read back: what `sgp cue` writes for the same sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CueAnswer {
    /// The next platform sample: t, x (m, rad), x', x''.
    pub sample: Sample,
    /// What it delivers at the head.
    pub delivered: Delivered,
    /// What the cueing did ([`CueFlags`] bits).
    pub flags: CueFlags,
    /// The governor's kappa in [0, 1] (1: no cut; always 1 for classical).
    pub kappa: f64,
    /// The inverse solve of the sample: `Ok`, or its failure (then `tau`
    /// and `d` are zeros).
    pub status: Status,
    /// The actuator forces (N).
    pub tau: [f64; 6],
    /// The limb lengths (m).
    pub d: [f64; 6],
    /// The condition number of the platform's system (NaN when not computed).
    pub condition: f64,
    /// The design limits the sample breaks.
    pub limits: LimitCheck,
}

/// `detail_index` of an input number: its column in [`SampleIn`]'s order
/// (0 = t, 1..6 = a, 7..12 = b, 13..18 = c; 19..24: the header's guess).
pub mod column {
    /// t.
    pub const T: u32 = 0;
    /// a[k] is A + k.
    pub const A: u32 = 1;
    /// b[k] is B + k.
    pub const B: u32 = 7;
    /// c[k] is C + k.
    pub const C: u32 = 13;
    /// The header's guess[k] is GUESS + k.
    pub const GUESS: u32 = 19;
}

/// The detail fields of an inverse-solve failure.
fn solve_detail(e: &SolveError) -> (u32, f64) {
    match *e {
        SolveError::NonFiniteInput { field } => (
            match field {
                InputField::T => column::T,
                InputField::X(k) => column::A + k as u32,
                InputField::Xd(k) => column::B + k as u32,
                InputField::Xdd(k) => column::C + k as u32,
            },
            f64::NAN,
        ),
        SolveError::LimbTooShort { limb, length } | SolveError::OutOfStroke { limb, length, .. } => {
            (limb as u32, length)
        }
        SolveError::LimbVertical { limb, tilt } => (limb as u32, tilt),
        SolveError::SingularPose { condition } => (0, condition),
        SolveError::PitchSingular { pitch } => (0, pitch),
        SolveError::NonFiniteResult => (0, f64::NAN),
    }
}

impl SampleOut {
    fn failed(t: f64, status: Status, (detail_index, detail_value): (u32, f64), condition: f64) -> Self {
        Self { status: status.code(), detail_index, detail_value, condition, t, ..Self::default() }
    }

    /// The answer to an inverse-dynamics sample at time `t` (s).
    pub fn inverse(t: f64, outcome: Result<&Solution, &SolveError>, skip_lambda: bool) -> Self {
        match outcome {
            Ok(sol) => Self {
                t,
                a: sol.tau,
                b: sol.d,
                c: sol.d_dot,
                lambda: if skip_lambda { [0.0; 18] } else { sol.lambda },
                condition: sol.condition,
                ..Self::default()
            },
            Err(e) => Self::failed(t, e.status(), solve_detail(e), e.condition()),
        }
    }

    /// The answer to a forward-dynamics sample at time `t` (s).
    pub fn forward(t: f64, outcome: Result<&FdSolution, &FdError>, skip_lambda: bool) -> Self {
        match outcome {
            Ok(sol) => Self {
                t,
                a: sol.xdd,
                lambda: if skip_lambda { [0.0; 18] } else { sol.lambda },
                condition: sol.condition,
                extra: sol.mass_condition,
                ..Self::default()
            },
            Err(e) => {
                let detail = match *e {
                    FdError::NonFiniteTau { limb } => (column::C + limb as u32, f64::NAN),
                    FdError::State(ref s) => solve_detail(s),
                    FdError::SingularMass { condition } => (0, condition),
                    FdError::NonFiniteResult => (0, f64::NAN),
                };
                let condition = match e {
                    FdError::State(s) => s.condition(),
                    _ => f64::NAN,
                };
                Self::failed(t, e.status(), detail, condition)
            }
        }
    }

    /// The answer to a forward-kinematics sample at time `t` (s). For
    /// `assembly_mode`, `a` holds the pose found.
    pub fn fk(t: f64, outcome: Result<&FkSolution, &FkError>) -> Self {
        match outcome {
            Ok(sol) => Self {
                t,
                a: sol.x,
                b: sol.xd,
                c: sol.xdd,
                condition: sol.condition,
                extra: sol.residual,
                iterations: sol.iterations,
                ..Self::default()
            },
            Err(e) => {
                let (detail, condition) = match *e {
                    FkError::NonFiniteInput { field } => (
                        (
                            match field {
                                FkField::D(k) => column::A + k as u32,
                                FkField::DDot(k) => column::B + k as u32,
                                FkField::DDdot(k) => column::C + k as u32,
                                FkField::Guess(k) => column::GUESS + k as u32,
                            },
                            f64::NAN,
                        ),
                        f64::NAN,
                    ),
                    FkError::NotConverged { iterations, residual } => ((iterations, residual), f64::NAN),
                    FkError::SingularJacobian { condition, iterations } => ((iterations, condition), condition),
                    FkError::Pose(ref s) => (solve_detail(s), s.condition()),
                    FkError::AssemblyMode { .. } | FkError::NonFiniteResult => ((0, f64::NAN), f64::NAN),
                };
                let mut out = Self::failed(t, e.status(), detail, condition);
                if let FkError::AssemblyMode { x } = e {
                    out.a = *x;
                }
                out
            }
        }
    }

    /// This answer with the design limits `check` marked: the
    /// [`LimitKind`] bits in `warnings`, the first breach's limb in
    /// `detail_index` and its value in `detail_value`. A clear check
    /// changes nothing. Allocation-free.
    pub fn with_limits(mut self, check: &LimitCheck) -> Self {
        if let Some(first) = check.first {
            self.warnings = check.flags;
            self.detail_index = first.limb as u32;
            self.detail_value = first.value;
        }
        self
    }

    /// The design limits this answer reports broken (see
    /// [`SampleOut::with_limits`]): clear without warnings.
    pub fn limit_check(&self) -> LimitCheck {
        let first = LimitKind::in_flags(self.warnings).next().map(|kind| Breach {
            kind,
            limb: self.detail_index as u8,
            value: self.detail_value,
        });
        LimitCheck { flags: self.warnings, first }
    }

    /// The answer to a cued sample: `cued` the cueing step's result, `solved`
    /// the inverse solve of its platform sample, `check` the design limits
    /// it breaks (when solved on a platform with `[limits]`). The sample
    /// and what it delivers are given even when the solve failed.
    pub fn cue(cued: &CueSample, solved: Result<&Solution, &SolveError>, check: Option<&LimitCheck>) -> Self {
        let s = &cued.sample;
        let mut out = match solved {
            Ok(sol) => {
                let mut o = Self { condition: sol.condition, ..Self::default() };
                o.lambda[cue_slot::TAU..cue_slot::TAU + 6].copy_from_slice(&sol.tau);
                o.lambda[cue_slot::D..cue_slot::D + 6].copy_from_slice(&sol.d);
                match check {
                    Some(c) => o.with_limits(c),
                    None => o,
                }
            }
            Err(e) => Self::failed(s.t, e.status(), solve_detail(e), e.condition()),
        };
        out.t = s.t;
        out.a = s.x;
        out.b = s.xd;
        out.c = s.xdd;
        out.lambda[cue_slot::F_D..cue_slot::F_D + 3].copy_from_slice(&cued.delivered.f);
        out.lambda[cue_slot::OMEGA_D..cue_slot::OMEGA_D + 3].copy_from_slice(&cued.delivered.omega);
        out.extra = cued.kappa;
        out.iterations = cued.flags.0;
        out
    }

    /// The answer to a cue sample that was not cued (the client's state
    /// kept): `kappa` (`extra`) NaN, everything else as a failure.
    pub fn not_cued(t: f64, e: &CueError) -> Self {
        let (status, detail) = match e {
            CueError::NonFinite { column } => (
                Status::NonFiniteInput,
                (VEHICLE_COLUMNS.iter().position(|c| c == column).unwrap_or(0) as u32, f64::NAN),
            ),
            CueError::NoNeutral => (Status::NoNeutral, (0, f64::NAN)),
            CueError::NeutralInadmissible { margin, .. } => (Status::NeutralInadmissible, (0, *margin)),
            CueError::BadStep { dt } => (Status::BadTimeStep, (0, *dt)),
            // Offline only (`--fit-gain`), never from a step.
            CueError::NoFeasibleGain { gain, .. } => (Status::BadRequest, (0, *gain)),
        };
        Self::failed(t, status, detail, f64::NAN)
    }

    /// The cue answer it carries, or None when the sample was not cued
    /// (`extra`, kappa, is NaN: the status says why; the state was kept).
    pub fn cue_answer(&self) -> Option<CueAnswer> {
        if self.extra.is_nan() {
            return None;
        }
        let l = &self.lambda;
        let pick = |k: usize| -> [f64; 6] { std::array::from_fn(|j| l[k + j]) };
        let three = |k: usize| -> [f64; 3] { std::array::from_fn(|j| l[k + j]) };
        Some(CueAnswer {
            sample: Sample { t: self.t, x: self.a, xd: self.b, xdd: self.c },
            delivered: Delivered { f: three(cue_slot::F_D), omega: three(cue_slot::OMEGA_D) },
            flags: CueFlags(self.iterations),
            kappa: self.extra,
            status: Status::from_code(self.status).unwrap_or(Status::NonFiniteResult),
            tau: pick(cue_slot::TAU),
            d: pick(cue_slot::D),
            condition: self.condition,
            limits: self.limit_check(),
        })
    }

    /// The answer to a sample of a request this version cannot read.
    pub fn bad_request(t: f64, unknown_flags: u32) -> Self {
        Self { t, status: Status::BadRequest.code(), detail_index: unknown_flags, ..Self::default() }
    }

    /// The status, if the code is one this build knows.
    pub fn status(&self) -> Option<Status> {
        Status::from_code(self.status)
    }

    /// The inverse-dynamics solution it carries (meaningful when ok).
    pub fn solution(&self) -> Solution {
        Solution { tau: self.a, lambda: self.lambda, d: self.b, d_dot: self.c, condition: self.condition }
    }

    /// The forward-dynamics solution it carries (meaningful when ok).
    pub fn fd_solution(&self) -> FdSolution {
        FdSolution { xdd: self.a, lambda: self.lambda, condition: self.condition, mass_condition: self.extra }
    }

    /// The forward-kinematics solution it carries (meaningful when ok).
    pub fn fk_solution(&self) -> FkSolution {
        FkSolution {
            x: self.a,
            xd: self.b,
            xdd: self.c,
            iterations: self.iterations,
            residual: self.extra,
            condition: self.condition,
        }
    }
}

/// Why a request header cannot be read: `None` when it can, else the
/// unknown flag bits (0 for an unknown kind or no samples, or both FK
/// start flags).
pub fn header_problem(h: &RequestHeader, count: usize) -> Option<u32> {
    let unknown = h.flags & !flags::KNOWN;
    if unknown != 0 {
        return Some(unknown);
    }
    let both = flags::FK_GUESS | flags::FK_COLD;
    if h.flags & both == both {
        return Some(both);
    }
    if Kind::from_code(h.kind).is_none() || count == 0 || count > WINDOW {
        return Some(0);
    }
    None
}

/// The element type of a wire field.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scalar {
    /// Unsigned 32-bit integer.
    U32,
    /// Unsigned 64-bit integer.
    U64,
    /// IEEE 754 binary64.
    F64,
}

impl Scalar {
    /// Size in bytes.
    pub const fn size(self) -> usize {
        match self {
            Scalar::U32 => 4,
            Scalar::U64 | Scalar::F64 => 8,
        }
    }
    /// The Rust name (`u32`, `u64`, `f64`).
    pub const fn name(self) -> &'static str {
        match self {
            Scalar::U32 => "u32",
            Scalar::U64 => "u64",
            Scalar::F64 => "f64",
        }
    }
}

/// One field of a wire struct: the single description from which the docs
/// test, the layout test and the generated Python structs all read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Field {
    /// Field name.
    pub name: &'static str,
    /// Byte offset.
    pub offset: usize,
    /// Element type.
    pub scalar: Scalar,
    /// Number of elements (1 for a scalar).
    pub count: usize,
}

impl Field {
    const fn new(name: &'static str, offset: usize, scalar: Scalar, count: usize) -> Self {
        Self { name, offset, scalar, count }
    }
    /// Size in bytes.
    pub const fn size(&self) -> usize {
        self.scalar.size() * self.count
    }
}

/// The layout of [`RequestHeader`] (held to the struct by the tests).
pub const REQUEST_HEADER_FIELDS: [Field; 6] = [
    Field::new("listener_id", 0, Scalar::U64, 2),
    Field::new("seq", 16, Scalar::U64, 1),
    Field::new("tag", 24, Scalar::U64, 1),
    Field::new("kind", 32, Scalar::U32, 1),
    Field::new("flags", 36, Scalar::U32, 1),
    Field::new("guess", 40, Scalar::F64, 6),
];

/// The layout of [`SampleIn`].
pub const REQUEST_FIELDS: [Field; 4] = [
    Field::new("t", 0, Scalar::F64, 1),
    Field::new("a", 8, Scalar::F64, 6),
    Field::new("b", 56, Scalar::F64, 6),
    Field::new("c", 104, Scalar::F64, 6),
];

/// The layout of [`ResponseHeader`].
pub const RESPONSE_HEADER_FIELDS: [Field; 8] = [
    Field::new("seq", 0, Scalar::U64, 1),
    Field::new("tag", 8, Scalar::U64, 1),
    Field::new("kind", 16, Scalar::U32, 1),
    Field::new("status", 20, Scalar::U32, 1),
    Field::new("detail_index", 24, Scalar::U32, 1),
    Field::new("count", 28, Scalar::U32, 1),
    Field::new("service_ns", 32, Scalar::U64, 1),
    Field::new("reserved", 40, Scalar::U64, 1),
];

/// The layout of [`SampleOut`].
pub const RESPONSE_FIELDS: [Field; 12] = [
    Field::new("status", 0, Scalar::U32, 1),
    Field::new("detail_index", 4, Scalar::U32, 1),
    Field::new("t", 8, Scalar::F64, 1),
    Field::new("a", 16, Scalar::F64, 6),
    Field::new("b", 64, Scalar::F64, 6),
    Field::new("c", 112, Scalar::F64, 6),
    Field::new("lambda", 160, Scalar::F64, 18),
    Field::new("condition", 304, Scalar::F64, 1),
    Field::new("detail_value", 312, Scalar::F64, 1),
    Field::new("extra", 320, Scalar::F64, 1),
    Field::new("iterations", 328, Scalar::U32, 1),
    Field::new("warnings", 332, Scalar::U32, 1),
];

/// Every wire struct: (Rust and Python name, iceoryx2 type name, fields,
/// size in bytes).
pub const STRUCTS: [(&str, &str, &[Field], usize); 4] = [
    ("RequestHeader", REQUEST_HEADER_TYPE_NAME, &REQUEST_HEADER_FIELDS, 88),
    ("SampleIn", REQUEST_TYPE_NAME, &REQUEST_FIELDS, 152),
    ("ResponseHeader", RESPONSE_HEADER_TYPE_NAME, &RESPONSE_HEADER_FIELDS, 48),
    ("SampleOut", RESPONSE_TYPE_NAME, &RESPONSE_FIELDS, 336),
];

#[cfg(test)]
mod tests {
    use super::*;
    use core::mem::{align_of, offset_of, size_of};

    #[test]
    fn the_layout_tables_are_the_structs() {
        let offsets: [&[usize]; 4] = [
            &[
                offset_of!(RequestHeader, listener_id),
                offset_of!(RequestHeader, seq),
                offset_of!(RequestHeader, tag),
                offset_of!(RequestHeader, kind),
                offset_of!(RequestHeader, flags),
                offset_of!(RequestHeader, guess),
            ],
            &[offset_of!(SampleIn, t), offset_of!(SampleIn, a), offset_of!(SampleIn, b), offset_of!(SampleIn, c)],
            &[
                offset_of!(ResponseHeader, seq),
                offset_of!(ResponseHeader, tag),
                offset_of!(ResponseHeader, kind),
                offset_of!(ResponseHeader, status),
                offset_of!(ResponseHeader, detail_index),
                offset_of!(ResponseHeader, count),
                offset_of!(ResponseHeader, service_ns),
                offset_of!(ResponseHeader, reserved),
            ],
            &[
                offset_of!(SampleOut, status),
                offset_of!(SampleOut, detail_index),
                offset_of!(SampleOut, t),
                offset_of!(SampleOut, a),
                offset_of!(SampleOut, b),
                offset_of!(SampleOut, c),
                offset_of!(SampleOut, lambda),
                offset_of!(SampleOut, condition),
                offset_of!(SampleOut, detail_value),
                offset_of!(SampleOut, extra),
                offset_of!(SampleOut, iterations),
                offset_of!(SampleOut, warnings),
            ],
        ];
        let sizes = [
            (size_of::<RequestHeader>(), align_of::<RequestHeader>(), unsafe {
                <RequestHeader as ZeroCopySend>::type_name()
            }),
            (size_of::<SampleIn>(), align_of::<SampleIn>(), unsafe { <SampleIn as ZeroCopySend>::type_name() }),
            (size_of::<ResponseHeader>(), align_of::<ResponseHeader>(), unsafe {
                <ResponseHeader as ZeroCopySend>::type_name()
            }),
            (size_of::<SampleOut>(), align_of::<SampleOut>(), unsafe { <SampleOut as ZeroCopySend>::type_name() }),
        ];
        for (((name, type_name, fields, size), offsets), (got_size, align, got_name)) in
            STRUCTS.iter().zip(offsets).zip(sizes)
        {
            assert_eq!(fields.len(), offsets.len(), "{name}: a field is missing from the table");
            for (f, got) in fields.iter().zip(offsets) {
                assert_eq!(*got, f.offset, "{name}.{}", f.name);
            }
            assert_eq!((got_size, align), (*size, 8), "{name}");
            assert_eq!(got_name, *type_name, "{name}");
            assert!(type_name.ends_with(&format!(".v{WIRE_VERSION}")), "{type_name}");
            // The fields tile the struct.
            let mut end = 0;
            for f in fields.iter() {
                assert_eq!(f.offset, end, "{name}.{} does not follow the previous field", f.name);
                end = f.offset + f.size();
            }
            assert_eq!(end, *size, "{name}");
        }
        let id = 0x0123_4567_89ab_cdef_fedc_ba98_7654_3210u128;
        assert_eq!(RequestHeader::for_listener(id).listener(), id);
        assert_eq!(RequestHeader::for_listener(id).listener_id[0], 0xfedc_ba98_7654_3210);
    }

    #[test]
    fn docs_wire_md_lists_the_same_layout() {
        let doc = include_str!("../../../docs/wire.md");
        for (name, type_name, fields, _) in STRUCTS {
            for f in fields {
                let row = format!("| {} | {} | `{}` |", f.offset, f.size(), f.name);
                assert!(doc.contains(&row), "docs/wire.md lacks the {name} row `{row}`");
            }
            assert!(doc.contains(type_name), "docs/wire.md lacks {type_name}");
        }
        assert!(doc.contains(DEFAULT_SERVICE), "docs/wire.md lacks {DEFAULT_SERVICE}");
        for s in Status::ALL {
            let row = format!("| {} | `{}` |", s.code(), s.name());
            assert!(doc.contains(&row), "docs/wire.md lacks the status row `{row}`");
        }
        for k in Kind::ALL {
            let row = format!("| {} | `{}` |", k.code(), k.name());
            assert!(doc.contains(&row), "docs/wire.md lacks the kind row `{row}`");
        }
    }

    #[test]
    fn bad_headers_are_refused() {
        let ok = RequestHeader { kind: Kind::Fk.code(), flags: flags::FK_COLD, ..Default::default() };
        assert_eq!(header_problem(&ok, 1), None);
        assert_eq!(header_problem(&ok, WINDOW), None);
        assert_eq!(header_problem(&ok, 0), Some(0));
        assert_eq!(header_problem(&ok, WINDOW + 1), Some(0));
        assert_eq!(header_problem(&RequestHeader { kind: 0, ..ok }, 1), Some(0));
        assert_eq!(header_problem(&RequestHeader { kind: 5, ..ok }, 1), Some(0));
        assert_eq!(header_problem(&RequestHeader { flags: 1 << 7 | flags::SKIP_LAMBDA, ..ok }, 1), Some(1 << 7));
        let both = flags::FK_GUESS | flags::FK_COLD;
        assert_eq!(header_problem(&RequestHeader { flags: both, ..ok }, 1), Some(both));
        assert_eq!(SampleOut::bad_request(2.0, 1 << 7).detail_index, 1 << 7);
        for k in Kind::ALL {
            assert_eq!(Kind::from_code(k.code()), Some(k));
        }
    }
}
