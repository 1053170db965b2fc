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

mod convert;
mod layout;

pub use layout::{
    Field, Scalar, REQUEST_FIELDS, REQUEST_HEADER_FIELDS, RESPONSE_FIELDS, RESPONSE_HEADER_FIELDS, STRUCTS,
};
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
/// a command-line value (`--kind inverse|forward|fk`). The C API's
/// `sgp_kind` is this enum, its variants `SGP_KIND_INVERSE`, ... (cbindgen
/// names them: `client/ffi/cbindgen.toml` and this rename rule).
/// cbindgen:rename-all=QualifiedScreamingSnakeCase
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

// `ALL` is Rust's: cbindgen, which reads this crate for the C header's
// wire structs (client/ffi/cbindgen.toml), skips this block.
/// cbindgen:ignore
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
///
/// x = [x, y, z (m), phi_x, phi_y, phi_z (rad, A_P = Rz Ry Rx)]. The C API's
/// `sgp_sample_in` is this struct.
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

/// The response's user header. 48 bytes, alignment 8. The C API's
/// `sgp_response_header` is this struct (from an in-process workspace:
/// `seq`, `tag` and `service_ns` 0).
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
///
/// The C API's `sgp_sample_out` is this struct.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("sgp.SampleOut.v2")]
pub struct SampleOut {
    /// [`Status`] code (C: `sgp_status`): 0 ok; otherwise `a`, `b`, `c`,
    /// `lambda` are 0.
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
    /// platform (N, world frame); zeros for fk and with [`flags::SKIP_LAMBDA`]
    /// (C: `SGP_FLAG_SKIP_LAMBDA`).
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
    /// [`LimitKind`] bits (C: `SGP_WARNING_*`; docs/wire.md "Warnings"; 0
    /// when within them, and always 0 on a platform without `[limits]`);
    /// then `detail_index` is the first breach's limb and `detail_value`
    /// its value. Else 0.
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
