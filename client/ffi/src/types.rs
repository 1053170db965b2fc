//! The plain C types of the API: the samples and answers (the wire structs
//! of `sgp_ipc::wire` themselves), the request's own fields, the cue's
//! vehicle sample (`sgp_core`'s itself) and answer, the constants, and the conversions to and
//! from the wire types.

use sgp_ipc::wire::{RequestHeader, SampleOut};

/// The ABI version of this header and library: bumped whenever a type's
/// layout or a function's signature changes. A program can compare
/// `sgp_abi_version()` (the library's) with this (its header's).
pub const SGP_ABI_VERSION: u32 = 1;

/// The most samples one request carries (the wire's `WINDOW`).
pub const SGP_WINDOW: usize = 64;
/// The most requests one client has in flight at once.
pub const SGP_MAX_IN_FLIGHT: usize = 8;
/// The bytes of a platform content hash (SHA-256).
pub const SGP_HASH_LEN: usize = 32;

/// Request flag: do not fill `lambda` (written as zeros).
pub const SGP_FLAG_SKIP_LAMBDA: u32 = 1;
/// Request flag (forward kinematics): start the first sample from the
/// request's `guess` instead of the previous answer.
pub const SGP_FLAG_FK_GUESS: u32 = 2;
/// Request flag (forward kinematics): start the first sample cold (the
/// platform's home pose, or the derived default).
pub const SGP_FLAG_FK_COLD: u32 = 4;

/// Request flag (cue): reset this client's (or workspace's) cueing state
/// (the neutral pose at rest) before the first sample.
pub const SGP_FLAG_CUE_RESET: u32 = 8;

/// `sgp_cue_answer.cue_flags` bit: the tilt coordination was capped at `tilt_max`.
pub const SGP_CUE_TILT_CLIPPED: u32 = 1;
/// `sgp_cue_answer.cue_flags` bit: the governor cut the input (kappa < 1).
pub const SGP_CUE_GOVERNED: u32 = 2;
/// `sgp_cue_answer.cue_flags` bit: no cut was admissible; the input was held (kappa = 0).
pub const SGP_CUE_HELD: u32 = 4;

/// `sgp_sample_out.warnings` bit: tau_i outside the force limit.
pub const SGP_WARNING_FORCE_LIMIT: u32 = 1;
/// `sgp_sample_out.warnings` bit: abs(d_i') above the speed limit.
pub const SGP_WARNING_SPEED_LIMIT: u32 = 2;
/// `sgp_sample_out.warnings` bit: a universal joint bent past its limit.
pub const SGP_WARNING_UNIVERSAL_JOINT_LIMIT: u32 = 4;
/// `sgp_sample_out.warnings` bit: a spherical joint bent past its limit.
pub const SGP_WARNING_SPHERICAL_JOINT_LIMIT: u32 = 8;
/// `sgp_sample_out.warnings` bit: neighbouring limbs closer than the limit.
pub const SGP_WARNING_LIMB_COLLISION: u32 = 16;

const _: () = {
    assert!(SGP_WARNING_FORCE_LIMIT == sgp_core::limits::LimitKind::Force as u32);
    assert!(SGP_WARNING_SPEED_LIMIT == sgp_core::limits::LimitKind::Speed as u32);
    assert!(SGP_WARNING_UNIVERSAL_JOINT_LIMIT == sgp_core::limits::LimitKind::UniversalJoint as u32);
    assert!(SGP_WARNING_SPHERICAL_JOINT_LIMIT == sgp_core::limits::LimitKind::SphericalJoint as u32);
    assert!(SGP_WARNING_LIMB_COLLISION == sgp_core::limits::LimitKind::Collision as u32);
    assert!(SGP_WINDOW == sgp_ipc::wire::WINDOW);
    assert!(SGP_MAX_IN_FLIGHT == sgp_ipc::service::MAX_IN_FLIGHT);
    assert!(SGP_FLAG_SKIP_LAMBDA == sgp_ipc::wire::flags::SKIP_LAMBDA);
    assert!(SGP_FLAG_FK_GUESS == sgp_ipc::wire::flags::FK_GUESS);
    assert!(SGP_FLAG_FK_COLD == sgp_ipc::wire::flags::FK_COLD);
    assert!(SGP_FLAG_CUE_RESET == sgp_ipc::wire::flags::CUE_RESET);
    assert!(SGP_CUE_TILT_CLIPPED == sgp_core::cueing::CueFlags::TILT_CLIPPED);
    assert!(SGP_CUE_GOVERNED == sgp_core::cueing::CueFlags::GOVERNED);
    assert!(SGP_CUE_HELD == sgp_core::cueing::CueFlags::HELD);
};

/// What a request asks (`sgp_request.kind`): the wire's own [`sgp_ipc::wire::Kind`],
/// which the header names `sgp_kind`, its variants `SGP_KIND_INVERSE`,
/// `SGP_KIND_FORWARD`, `SGP_KIND_FK`, `SGP_KIND_CUE` (cbindgen.toml, and
/// the rename rule on `Kind`).
pub use sgp_ipc::wire::Kind as sgp_kind;

/// Why one sample has no answer (`sgp_sample_out.status`), the wire's
/// status codes; `sgp_status_str` names them.
#[allow(non_camel_case_types)]
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum sgp_status {
    /// Solved.
    SGP_STATUS_OK = 0,
    /// An input number is NaN or infinite (`detail_index`: its column).
    SGP_STATUS_NON_FINITE_INPUT = 1,
    /// A limb length is (close to) zero.
    SGP_STATUS_LIMB_TOO_SHORT = 2,
    /// A limb length lies outside the platform's stroke.
    SGP_STATUS_OUT_OF_STROKE = 3,
    /// A limb is (nearly) vertical.
    SGP_STATUS_LIMB_VERTICAL = 4,
    /// The platform's 6x6 system is singular or too badly conditioned.
    SGP_STATUS_SINGULAR_POSE = 5,
    /// Pitch at +-90 deg.
    SGP_STATUS_PITCH_SINGULAR = 6,
    /// A result overflowed.
    SGP_STATUS_NON_FINITE_RESULT = 7,
    /// The request could not be read (unknown kind or flags).
    SGP_STATUS_BAD_REQUEST = 8,
    /// Forward kinematics: Newton did not converge.
    SGP_STATUS_NOT_CONVERGED = 9,
    /// Forward kinematics: singular Jacobian.
    SGP_STATUS_SINGULAR_JACOBIAN = 10,
    /// Forward kinematics: converged to another assembly mode.
    SGP_STATUS_ASSEMBLY_MODE = 11,
    /// Forward dynamics: singular mass matrix.
    SGP_STATUS_SINGULAR_MASS = 12,
    /// Cue: the platform has no neutral pose; nothing is cued.
    SGP_STATUS_NO_NEUTRAL = 13,
    /// Cue: the neutral pose at rest breaks a limit with the governor's margin.
    SGP_STATUS_NEUTRAL_INADMISSIBLE = 14,
    /// Cue: t is not the previous cued t plus the cueing time step; not cued.
    SGP_STATUS_BAD_TIME_STEP = 15,
}

/// How a client waits for its answers (`sgp_client_options.wait`).
#[allow(non_camel_case_types)]
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum sgp_wait_mode {
    /// Busy-poll: the lowest latency, a core at 100 %.
    SGP_WAIT_SPIN = 0,
    /// Busy-poll for `spin_us`, then block on the daemon's wake-up.
    SGP_WAIT_HYBRID = 1,
    /// Block at once.
    SGP_WAIT_EVENT = 2,
}

/// The sample and answer structs of the C API are the wire's own (the same
/// types, so the same names, units, offsets and sizes; the header names
/// them `sgp_sample_in`, `sgp_sample_out` and `sgp_response_header`:
/// cbindgen.toml's `[export.rename]`): a window is answered where it lies,
/// with no copy and no conversion. The signatures of the entry points use
/// the wire names, which cbindgen reads from `sgp-ipc`; these are the C
/// names for Rust callers of the library.
pub use sgp_ipc::wire::{
    ResponseHeader as sgp_response_header, SampleIn as sgp_sample_in, SampleOut as sgp_sample_out,
};

/// One vehicle sample for motion cueing is `sgp_core::maneuver::VehicleSample`
/// itself (`#[repr(C)]`), which the header names `sgp_vehicle_sample`
/// (cbindgen.toml's `[export.rename]`); this is the C name for Rust callers.
pub use sgp_core::maneuver::VehicleSample as sgp_vehicle_sample;

/// The answer to one cue sample, read out of its `sgp_sample_out`
/// (`sgp_cue_answer_of`; docs/wire.md "Motion cueing"): the columns `sgp
/// cue` writes.
#[allow(non_camel_case_types)]
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct sgp_cue_answer {
    /// `sgp_status`: for a cued sample 0 or its inverse solve's failure;
    /// else why it was not cued.
    pub status: u32,
    /// 1: cued (the state advanced; the motion below is valid even when
    /// `status` is a solve failure); 0: refused, the state kept.
    pub cued: u32,
    /// `SGP_CUE_*` bits: what the cueing did.
    pub cue_flags: u32,
    /// `SGP_WARNING_*` bits: the design limits the sample breaks.
    pub warnings: u32,
    /// What the status or the first warning is about (docs/wire.md).
    pub detail_index: u32,
    /// 0.
    pub reserved: u32,
    /// The value the status or the first warning is about; else NaN.
    pub detail_value: f64,
    /// The platform sample: t (s), x (m, rad), x', x''.
    pub t: f64,
    /// Pose.
    pub x: [f64; 6],
    /// Its rates.
    pub xd: [f64; 6],
    /// Its accelerations.
    pub xdd: [f64; 6],
    /// Actuator forces (N); zeros when the solve failed.
    pub tau: [f64; 6],
    /// Limb lengths (m); zeros when the solve failed.
    pub d: [f64; 6],
    /// Specific force delivered at the head (m/s^2, platform frame).
    pub f_d: [f64; 3],
    /// Angular velocity of the platform (rad/s, platform frame).
    pub omega_d: [f64; 3],
    /// The governor's kappa in [0, 1] (1: no cut); NaN when not cued.
    pub kappa: f64,
    /// Condition number of the platform's system; NaN when not computed.
    pub condition: f64,
}

impl sgp_cue_answer {
    /// The cue answer in the wire answer `o`.
    pub(crate) fn of(o: &SampleOut) -> Self {
        let mut a = Self {
            status: o.status,
            detail_index: o.detail_index,
            detail_value: o.detail_value,
            t: o.t,
            kappa: o.extra,
            condition: o.condition,
            ..Self::default()
        };
        if let Some(c) = o.cue_answer() {
            a.cued = 1;
            a.cue_flags = c.flags.0;
            a.warnings = c.limits.flags;
            (a.x, a.xd, a.xdd) = (c.sample.x, c.sample.xd, c.sample.xdd);
            (a.tau, a.d, a.f_d, a.omega_d) = (c.tau, c.d, c.delivered.f, c.delivered.omega);
        }
        a
    }
}

/// What a request asks: the caller's fields of the wire's `RequestHeader`
/// (the same names; its sequence number, tag and wake-up id are the client's).
#[allow(non_camel_case_types)]
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct sgp_request {
    /// `sgp_kind` code.
    pub kind: u32,
    /// `SGP_FLAG_*` bits.
    pub flags: u32,
    /// With `SGP_FLAG_FK_GUESS`: the first sample's start [x, y, z (m),
    /// phi_x, phi_y, phi_z (rad)]; else ignored.
    pub guess: [f64; 6],
}

/// The fields of [`sgp_request`]: those of the wire's `RequestHeader` that
/// the caller sets (the same names and types).
pub const REQUEST_FIELDS: &[&str] = &["kind", "flags", "guess"];

impl sgp_request {
    /// Writes its fields into a wire header.
    pub(crate) fn apply(&self, h: &mut RequestHeader) {
        h.kind = self.kind;
        h.flags = self.flags;
        h.guess = self.guess;
    }
}
