//! Motion cueing through the C ABI (docs/wire.md "Motion cueing",
//! docs/cueing.md): `sgp_client_cue`, one vehicle sample through the
//! daemon's cueing state of this client; `sgp_cue_sample` and
//! `sgp_cue_answer_of` to send windows (`sgp_client_call` with
//! `SGP_KIND_CUE`) or to cue in-process (`sgp_workspace_solve`: the
//! workspace keeps one cueing state, at the daemon's default rate
//! `SGP_CUE_RATE` Hz).

use std::time::Duration;

use crate::client::sgp_client;
use crate::error::{borrow, guard, put, sgp_result};
use sgp_ipc::wire::{SampleIn, SampleOut};

use crate::types::{sgp_cue_answer, sgp_request, SGP_FLAG_CUE_RESET};
use crate::workspace::Request;
use sgp_core::maneuver::VehicleSample;

/// The cueing rate (Hz) of an in-process workspace and of `sgpd` without
/// `--cue-rate`: the vehicle samples' time step is 1 / this.
pub const SGP_CUE_RATE: u32 = 1000;

const _: () = assert!(SGP_CUE_RATE as f64 == sgp_ipc::handler::DEFAULT_CUE_RATE);

/// The request sample of kind cue for vehicle sample `*vehicle` into `*out`.
///
/// # Safety
/// `vehicle`: NULL or valid; `out`: NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn sgp_cue_sample(vehicle: *const VehicleSample, out: *mut SampleIn) -> sgp_result {
    guard(|| {
        // SAFETY: the caller's contract.
        let v = unsafe { borrow(vehicle, "vehicle")? };
        // SAFETY: the caller's contract.
        unsafe { put(out, SampleIn::cue(v), "out") }
    })
}

/// The cue answer carried by `*answer` (an answer to a `SGP_KIND_CUE`
/// sample) into `*out`: `cued` 0 when the sample was refused (then only
/// `status`, `detail_*` and `t` mean something).
///
/// # Safety
/// `answer`: NULL or valid; `out`: NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn sgp_cue_answer_of(answer: *const SampleOut, out: *mut sgp_cue_answer) -> sgp_result {
    guard(|| {
        // SAFETY: the caller's contract.
        let a = unsafe { borrow(answer, "answer")? };
        // SAFETY: the caller's contract.
        unsafe { put(out, sgp_cue_answer::of(a), "out") }
    })
}

/// Motion cueing of one vehicle sample through this client's cueing state
/// in the daemon, waiting up to `timeout_ns`: the next platform sample,
/// what it delivers, its forces, lengths and limits into `*out`. `reset`:
/// back to the neutral pose at rest first (send it with the first sample,
/// and after a timeout, when the daemon's state is unknown). A sample the
/// daemon refuses (a NaN, a time step other than its `--cue-rate`'s, a
/// platform without a neutral pose) is not an error: `out->cued` is 0 and
/// `out->status` says why; the daemon kept the state. Allocation-free on
/// sgp's side.
///
/// # Safety
/// `client`: NULL or a live client; `vehicle`: NULL or valid; `out`: NULL
/// or writable.
#[no_mangle]
pub unsafe extern "C" fn sgp_client_cue(
    client: *mut sgp_client,
    vehicle: *const VehicleSample,
    reset: bool,
    timeout_ns: u64,
    out: *mut sgp_cue_answer,
) -> sgp_result {
    guard(|| {
        // SAFETY: the caller's contract.
        let v = unsafe { borrow(vehicle, "vehicle")? };
        if out.is_null() {
            return Err(crate::error::null("out"));
        }
        let request = sgp_request {
            kind: sgp_ipc::wire::Kind::Cue.code(),
            flags: if reset { SGP_FLAG_CUE_RESET } else { 0 },
            guess: [0.0; 6],
        };
        let sample = SampleIn::cue(v);
        let req = Request { request: &request, samples: std::slice::from_ref(&sample) };
        let mut answer = SampleOut::default();
        // SAFETY: the caller's contract (client); `answer` is one writable element.
        unsafe { sgp_client::call_one(client, &req, Duration::from_nanos(timeout_ns), &mut answer)? };
        // SAFETY: non-NULL (checked) and writable (the caller's contract).
        unsafe { put(out, sgp_cue_answer::of(&answer), "out") }
    })
}
