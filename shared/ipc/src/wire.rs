//! The zero-copy wire protocol between `sgpd` and its clients: fixed-size
//! `#[repr(C)]` request, request header and response, with pinned, versioned
//! iceoryx2 type names, and the iceoryx2 service settings every process must
//! use. The byte-by-byte layout is documented in `docs/wire.md`; the tests
//! below hold the layout to that page.
//!
//! iceoryx2 compares only a type's name, size and alignment: two layouts
//! with the same size and another field order would connect and misread each
//! other. So the type names carry [`WIRE_VERSION`], and the layout test pins
//! every field's offset: changing a field without bumping the version fails
//! the build's tests.
//!
//! Conversion between these arrays and the nalgebra types of the solver
//! happens here and only here.

use iceoryx2::prelude::ZeroCopySend;

use sgp_core::status::{InputField, SolveError, Status};
use sgp_core::trajectory::Sample;
use sgp_core::workspace::Solution;

/// The layout version, part of every type name.
pub const WIRE_VERSION: u32 = 1;
/// iceoryx2 type name of [`Request`].
pub const REQUEST_TYPE_NAME: &str = "sgp.Request.v1";
/// iceoryx2 type name of [`RequestHeader`].
pub const REQUEST_HEADER_TYPE_NAME: &str = "sgp.RequestHeader.v1";
/// iceoryx2 type name of [`Response`].
pub const RESPONSE_TYPE_NAME: &str = "sgp.Response.v1";

pub use crate::service::{DEFAULT_MAX_CLIENTS, DEFAULT_SERVICE, MAX_IN_FLIGHT};

/// Request flag bits.
pub mod flags {
    /// Do not fill `lambda` (it is written as zeros): saves the copy of 18
    /// numbers for controllers that only need tau.
    pub const SKIP_LAMBDA: u32 = 1 << 0;
    /// Every flag this version defines; any other bit set gives `bad_request`.
    pub const KNOWN: u32 = SKIP_LAMBDA;
}

/// One trajectory sample to solve. 176 bytes, alignment 8.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("sgp.Request.v1")]
pub struct Request {
    /// The client's sequence number, echoed in the response.
    pub seq: u64,
    /// The client's own tag, echoed in the response.
    pub tag: u64,
    /// Sample time (s), echoed.
    pub t: f64,
    /// Pose [x_P, y_P, z_P (m), phi_x, phi_y, phi_z (rad)], A_P = Rz Ry Rx.
    pub x: [f64; 6],
    /// Its time derivative (m/s, rad/s: RPY angle rates).
    pub xd: [f64; 6],
    /// Its second time derivative (m/s^2, rad/s^2).
    pub xdd: [f64; 6],
    /// [`flags`] bits.
    pub flags: u32,
    /// Must be 0.
    pub reserved: u32,
}

/// The request's user header: how the daemon wakes the client. 16 bytes.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
#[type_name("sgp.RequestHeader.v1")]
pub struct RequestHeader {
    /// The client's iceoryx2 listener id on the response-ready event service
    /// (u128 as [low, high] 64-bit halves); [0, 0] asks for no wake-up (a
    /// client that spins).
    pub listener_id: [u64; 2],
}

impl RequestHeader {
    /// The header for listener id `id` (0: no wake-up).
    pub fn for_listener(id: u128) -> Self {
        Self { listener_id: [id as u64, (id >> 64) as u64] }
    }

    /// The listener id (0: no wake-up).
    pub fn listener(&self) -> u128 {
        self.listener_id[0] as u128 | ((self.listener_id[1] as u128) << 64)
    }
}

/// The answer to one request. 352 bytes, alignment 8.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("sgp.Response.v1")]
pub struct Response {
    /// The request's sequence number.
    pub seq: u64,
    /// The request's tag.
    pub tag: u64,
    /// [`Status`] code: 0 ok; otherwise tau, lambda, d, d' are 0.
    pub status: u32,
    /// Which item the status is about: the limb (1..6) for limb statuses;
    /// the CSV column of the first non-finite input (0 = t, 1..6 = x,
    /// 7..12 = x', 13..18 = x''); the unknown flag bits for `bad_request`;
    /// else 0.
    pub detail_index: u32,
    /// The request's sample time (s).
    pub t: f64,
    /// Actuator forces tau_1..tau_6 (N, positive extends the limb).
    pub tau: [f64; 6],
    /// lambda = [X_B1, Y_B1, Z_B1, ..., Z_B6]: force of limb i on the
    /// platform (N, world frame). Zeros when `SKIP_LAMBDA` was asked.
    pub lambda: [f64; 18],
    /// Limb lengths d_i (m).
    pub d: [f64; 6],
    /// Limb rates d_i' (m/s).
    pub d_dot: [f64; 6],
    /// 1-norm condition number of the platform's 6x6 system (NaN when the
    /// solve stopped before it).
    pub condition: f64,
    /// The value the status is about: limb length (m) for `limb_too_short`
    /// and `out_of_stroke`, tilt (rad) for `limb_vertical`, pitch (rad) for
    /// `pitch_singular`, the condition number for `singular_pose`; else NaN.
    pub detail_value: f64,
    /// The daemon's own service time for this request (ns): from taking the
    /// request to having written the response, before sending it.
    pub service_ns: u64,
    /// Must be 0.
    pub reserved: u64,
}

impl Default for Response {
    fn default() -> Self {
        Self {
            seq: 0,
            tag: 0,
            status: 0,
            detail_index: 0,
            t: 0.0,
            tau: [0.0; 6],
            lambda: [0.0; 18],
            d: [0.0; 6],
            d_dot: [0.0; 6],
            condition: f64::NAN,
            detail_value: f64::NAN,
            service_ns: 0,
            reserved: 0,
        }
    }
}

impl Request {
    /// A request for sample `s`.
    pub fn new(seq: u64, tag: u64, s: &Sample, flags: u32) -> Self {
        Self { seq, tag, t: s.t, x: s.x, xd: s.xd, xdd: s.xdd, flags, reserved: 0 }
    }

    /// The sample it carries.
    pub fn sample(&self) -> Sample {
        Sample { t: self.t, x: self.x, xd: self.xd, xdd: self.xdd }
    }

    /// Writes sample `s` into this (loaned) request, keeping seq, tag and flags.
    pub fn set_sample(&mut self, s: &Sample) {
        self.t = s.t;
        self.x = s.x;
        self.xd = s.xd;
        self.xdd = s.xdd;
    }
}

/// The detail fields of a failure.
fn detail(e: &SolveError) -> (u32, f64) {
    match *e {
        SolveError::NonFiniteInput { field } => (
            match field {
                InputField::T => 0,
                InputField::X(k) => 1 + k as u32,
                InputField::Xd(k) => 7 + k as u32,
                InputField::Xdd(k) => 13 + k as u32,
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

impl Response {
    /// The response to `req` for a solve's outcome. `skip_lambda` leaves
    /// lambda at zero. `service_ns` is stamped by the caller.
    pub fn answer(req: &Request, outcome: Result<&Solution, &SolveError>) -> Self {
        let mut r = Response { seq: req.seq, tag: req.tag, t: req.t, ..Response::default() };
        match outcome {
            Ok(sol) => {
                r.tau = sol.tau;
                if req.flags & flags::SKIP_LAMBDA == 0 {
                    r.lambda = sol.lambda;
                }
                r.d = sol.d;
                r.d_dot = sol.d_dot;
                r.condition = sol.condition;
            }
            Err(e) => {
                r.status = e.status().code();
                (r.detail_index, r.detail_value) = detail(e);
                r.condition = e.condition();
            }
        }
        r
    }

    /// The response to a request this version cannot read (unknown flags or
    /// reserved bits set).
    pub fn bad_request(req: &Request) -> Self {
        Response {
            seq: req.seq,
            tag: req.tag,
            t: req.t,
            status: Status::BadRequest.code(),
            detail_index: req.flags & !flags::KNOWN,
            ..Response::default()
        }
    }

    /// The status, if the code is one this build knows.
    pub fn status(&self) -> Option<Status> {
        Status::from_code(self.status)
    }

    /// The solution it carries (meaningful when the status is ok).
    pub fn solution(&self) -> Solution {
        Solution { tau: self.tau, lambda: self.lambda, d: self.d, d_dot: self.d_dot, condition: self.condition }
    }
}

/// Whether a request can be read by this protocol version.
pub fn is_well_formed(req: &Request) -> bool {
    req.flags & !flags::KNOWN == 0 && req.reserved == 0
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

/// The layout of [`Request`], version 1 (held to the struct by the tests).
pub const REQUEST_FIELDS: [Field; 8] = [
    Field::new("seq", 0, Scalar::U64, 1),
    Field::new("tag", 8, Scalar::U64, 1),
    Field::new("t", 16, Scalar::F64, 1),
    Field::new("x", 24, Scalar::F64, 6),
    Field::new("xd", 72, Scalar::F64, 6),
    Field::new("xdd", 120, Scalar::F64, 6),
    Field::new("flags", 168, Scalar::U32, 1),
    Field::new("reserved", 172, Scalar::U32, 1),
];

/// The layout of [`RequestHeader`], version 1.
pub const REQUEST_HEADER_FIELDS: [Field; 1] = [Field::new("listener_id", 0, Scalar::U64, 2)];

/// The layout of [`Response`], version 1.
pub const RESPONSE_FIELDS: [Field; 13] = [
    Field::new("seq", 0, Scalar::U64, 1),
    Field::new("tag", 8, Scalar::U64, 1),
    Field::new("status", 16, Scalar::U32, 1),
    Field::new("detail_index", 20, Scalar::U32, 1),
    Field::new("t", 24, Scalar::F64, 1),
    Field::new("tau", 32, Scalar::F64, 6),
    Field::new("lambda", 80, Scalar::F64, 18),
    Field::new("d", 224, Scalar::F64, 6),
    Field::new("d_dot", 272, Scalar::F64, 6),
    Field::new("condition", 320, Scalar::F64, 1),
    Field::new("detail_value", 328, Scalar::F64, 1),
    Field::new("service_ns", 336, Scalar::U64, 1),
    Field::new("reserved", 344, Scalar::U64, 1),
];

#[cfg(test)]
mod tests {
    use super::*;
    use core::mem::{align_of, offset_of, size_of};

    fn table(fields: &[Field]) -> Vec<(&'static str, usize, usize)> {
        fields.iter().map(|f| (f.name, f.offset, f.size())).collect()
    }
    static REQUEST_V1: std::sync::LazyLock<Vec<(&str, usize, usize)>> =
        std::sync::LazyLock::new(|| table(&REQUEST_FIELDS));
    static RESPONSE_V1: std::sync::LazyLock<Vec<(&str, usize, usize)>> =
        std::sync::LazyLock::new(|| table(&RESPONSE_FIELDS));

    #[test]
    fn request_layout_is_version_1() {
        let offsets = [
            offset_of!(Request, seq),
            offset_of!(Request, tag),
            offset_of!(Request, t),
            offset_of!(Request, x),
            offset_of!(Request, xd),
            offset_of!(Request, xdd),
            offset_of!(Request, flags),
            offset_of!(Request, reserved),
        ];
        for ((name, off, _), got) in REQUEST_V1.iter().zip(offsets) {
            assert_eq!(got, *off, "Request.{name}");
        }
        assert_eq!(size_of::<Request>(), 176);
        assert_eq!(align_of::<Request>(), 8);
        assert_eq!(unsafe { <Request as ZeroCopySend>::type_name() }, REQUEST_TYPE_NAME);
    }

    #[test]
    fn header_layout_is_version_1() {
        assert_eq!(offset_of!(RequestHeader, listener_id), 0);
        assert_eq!(size_of::<RequestHeader>(), 16);
        assert_eq!(align_of::<RequestHeader>(), 8);
        assert_eq!(unsafe { <RequestHeader as ZeroCopySend>::type_name() }, REQUEST_HEADER_TYPE_NAME);
        let id = 0x0123_4567_89ab_cdef_fedc_ba98_7654_3210u128;
        assert_eq!(RequestHeader::for_listener(id).listener(), id);
        assert_eq!(RequestHeader::for_listener(id).listener_id[0], 0xfedc_ba98_7654_3210);
    }

    #[test]
    fn response_layout_is_version_1() {
        let offsets = [
            offset_of!(Response, seq),
            offset_of!(Response, tag),
            offset_of!(Response, status),
            offset_of!(Response, detail_index),
            offset_of!(Response, t),
            offset_of!(Response, tau),
            offset_of!(Response, lambda),
            offset_of!(Response, d),
            offset_of!(Response, d_dot),
            offset_of!(Response, condition),
            offset_of!(Response, detail_value),
            offset_of!(Response, service_ns),
            offset_of!(Response, reserved),
        ];
        for ((name, off, _), got) in RESPONSE_V1.iter().zip(offsets) {
            assert_eq!(got, *off, "Response.{name}");
        }
        assert_eq!(size_of::<Response>(), 352);
        assert_eq!(align_of::<Response>(), 8);
        assert_eq!(unsafe { <Response as ZeroCopySend>::type_name() }, RESPONSE_TYPE_NAME);
    }

    #[test]
    fn the_layout_tables_tile_the_structs() {
        for (table, size) in [(&REQUEST_V1[..], 176), (&RESPONSE_V1[..], 352), (&table(&REQUEST_HEADER_FIELDS)[..], 16)]
        {
            let mut end = 0;
            for (name, off, len) in table {
                assert_eq!(*off, end, "{name} does not follow the previous field");
                end = off + len;
            }
            assert_eq!(end, size);
        }
    }

    #[test]
    fn docs_wire_md_lists_the_same_layout() {
        let doc = include_str!("../../../docs/wire.md");
        for (table, ty) in [(&REQUEST_V1[..], "Request"), (&RESPONSE_V1[..], "Response")] {
            for (name, off, len) in table {
                let row = format!("| {off} | {len} | `{name}` |");
                assert!(doc.contains(&row), "docs/wire.md lacks the {ty} row `{row}`");
            }
        }
        for name in [REQUEST_TYPE_NAME, REQUEST_HEADER_TYPE_NAME, RESPONSE_TYPE_NAME, DEFAULT_SERVICE] {
            assert!(doc.contains(name), "docs/wire.md lacks {name}");
        }
        for s in Status::ALL {
            let row = format!("| {} | `{}` |", s.code(), s.name());
            assert!(doc.contains(&row), "docs/wire.md lacks the status row `{row}`");
        }
    }

    #[test]
    fn bad_flags_are_refused() {
        let mut req = Request { flags: 1 << 7, ..Default::default() };
        assert!(!is_well_formed(&req));
        assert_eq!(Response::bad_request(&req).detail_index, 1 << 7);
        req.flags = flags::SKIP_LAMBDA;
        assert!(is_well_formed(&req));
        req.reserved = 1;
        assert!(!is_well_formed(&req));
    }
}
