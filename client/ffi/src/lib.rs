//! `libsgp`: the C ABI of sgp, for C and C++ controllers (`docs/c-api.md`).
//!
//! Two ways in, through one library:
//! 1. In-process: [`model`] (`sgp_model`, a validated platform) and
//!    [`workspace`] (`sgp_workspace`, the daemon's own request handler in
//!    the caller's thread): inverse dynamics, forward dynamics and forward
//!    kinematics, no IPC, no allocation after set-up.
//! 2. Through `sgpd`: [`client`] (`sgp_client`, over the Rust client
//!    `sgp_client::client::Client`): call with a timeout, or submit and
//!    poll/wait, every request kind, windows of up to `SGP_WINDOW` samples,
//!    the platform-hash check at connect.
//! 3. Motion cueing through either: [`cue`] (`sgp_client_cue`, one
//!    vehicle sample through the daemon; `sgp_cue_sample` and
//!    `sgp_cue_answer_of` for windows and the in-process workspace).
//! 4. Motion generation: [`path`] (`sgp_path`) and [`retime`]
//!    (`sgp_retime`): the time-optimal motion along a path under force and
//!    speed limits (`sgp_core::retime`).
//!
//! In the style of rustls-ffi: opaque handles made and freed by the
//! library; every fallible function returns an [`error::sgp_result`] code
//! (`sgp_result_str` names it, `sgp_last_error` says more); outputs go
//! through caller-provided structs; the sample and answer structs
//! ([`types`]) are the wire structs themselves. Every entry point runs
//! its body under `catch_unwind`: no panic crosses the boundary.
//!
//! The header `include/sgp.h` is generated from this crate by cbindgen
//! (`tests/header.rs` fails when the committed one is stale;
//! `SGP_BLESS=1 cargo test -p sgp-ffi --test header` rewrites it).

pub mod case;
pub mod client;
pub mod cue;
pub mod error;
pub mod model;
pub mod path;
pub mod retime;
pub mod types;
pub mod workspace;

use std::ffi::c_char;

use sgp_core::Status;
use sgp_ipc::wire::Kind;

pub use case::sgp_case_requests;
pub use client::*;
pub use cue::*;
pub use error::{sgp_debug_inject_panic, sgp_last_error, sgp_result, sgp_result_str, SGP_LAST_ERROR_CAPACITY};
pub use model::*;
pub use path::*;
pub use retime::*;
pub use types::*;
pub use workspace::*;

/// The library's version (the sgp workspace's), NUL-terminated, static.
#[no_mangle]
pub extern "C" fn sgp_version() -> *const c_char {
    concat!(env!("CARGO_PKG_VERSION"), "\0").as_ptr().cast()
}

/// The library's ABI version: `SGP_ABI_VERSION` of the header it was built
/// with. A program that finds another value than its own header's was
/// linked against an incompatible library.
#[no_mangle]
pub extern "C" fn sgp_abi_version() -> u32 {
    SGP_ABI_VERSION
}

/// The name of request kind `kind` (`inverse`, `forward`, `fk`, `cue`: the
/// names of docs/wire.md and of `sgp load --kind`), NUL-terminated, static;
/// "unknown" for a code that is none.
#[no_mangle]
pub extern "C" fn sgp_kind_str(kind: u32) -> *const c_char {
    let name = match Kind::from_code(kind) {
        Some(Kind::Inverse) => "inverse\0",
        Some(Kind::Forward) => "forward\0",
        Some(Kind::Fk) => "fk\0",
        Some(Kind::Cue) => "cue\0",
        None => "unknown\0",
    };
    name.as_ptr().cast()
}

/// Exit code of a program that did all it was asked (the table of `sgp`,
/// `sgpd` and the examples: `sgp_ipc::exit`, docs/cli.md).
pub const SGP_EXIT_OK: u8 = 0;
/// Exit code: some samples were infeasible (answered with a status other than ok).
pub const SGP_EXIT_INFEASIBLE: u8 = 1;
/// Exit code: bad usage or input (flags, files, platform).
pub const SGP_EXIT_BAD_INPUT: u8 = 2;
/// Exit code: a latency or time budget was exceeded.
pub const SGP_EXIT_BUDGET_EXCEEDED: u8 = 3;
/// Exit code: a runtime failure: no daemon, the daemon went away or did not
/// answer, an output that cannot be written.
pub const SGP_EXIT_RUNTIME: u8 = 4;
/// Exit code: an answer lost, duplicated, mis-routed or wrong.
pub const SGP_EXIT_WRONG_ANSWERS: u8 = 5;

/// The name of sample status `status` (`ok`, `non_finite_input`,
/// `limb_too_short`, ...: the names of `sgp solve`'s CSV and of
/// docs/wire.md), NUL-terminated, static; "unknown" for a code that is none.
#[no_mangle]
pub extern "C" fn sgp_status_str(status: u32) -> *const c_char {
    let name = match Status::from_code(status) {
        Some(Status::Ok) => "ok\0",
        Some(Status::NonFiniteInput) => "non_finite_input\0",
        Some(Status::LimbTooShort) => "limb_too_short\0",
        Some(Status::OutOfStroke) => "out_of_stroke\0",
        Some(Status::LimbVertical) => "limb_vertical\0",
        Some(Status::SingularPose) => "singular_pose\0",
        Some(Status::PitchSingular) => "pitch_singular\0",
        Some(Status::NonFiniteResult) => "non_finite_result\0",
        Some(Status::BadRequest) => "bad_request\0",
        Some(Status::NotConverged) => "not_converged\0",
        Some(Status::SingularJacobian) => "singular_jacobian\0",
        Some(Status::AssemblyMode) => "assembly_mode\0",
        Some(Status::SingularMass) => "singular_mass\0",
        Some(Status::NoNeutral) => "no_neutral\0",
        Some(Status::NeutralInadmissible) => "neutral_inadmissible\0",
        Some(Status::BadTimeStep) => "bad_time_step\0",
        None => "unknown\0",
    };
    name.as_ptr().cast()
}
