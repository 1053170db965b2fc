//! The paper's seven reference trajectories as requests of each kind, for
//! examples, tests and benchmarks in C: what `sgp load` and `sgp bench`
//! send (`::sgp_client::requests::request_inputs`). Set-up only: it allocates.

use sgp_core::{Case, Sample};
use sgp_ipc::wire::Kind;

use crate::error::{borrow, fail, guard, sgp_result, slice_mut};
use crate::model::sgp_model;
use sgp_ipc::wire::SampleIn;

/// Fills `out[k]` (k < n) with the request sample of `kind` for reference
/// case `case_number` (1 to 7, the paper's Table 1) at time t = k * `dt`
/// (s): the trajectory sample itself (inverse); its state and the forces of
/// its inverse solve on `model` (forward); its limb lengths, rates and
/// accelerations (fk). Allocates (set-up only, not for a control loop).
///
/// # Safety
/// `model`: NULL or a live model; `out`: NULL or `n` writable elements.
#[no_mangle]
pub unsafe extern "C" fn sgp_case_requests(
    model: *const sgp_model,
    case_number: u32,
    kind: u32,
    dt: f64,
    out: *mut SampleIn,
    n: usize,
) -> sgp_result {
    guard(|| {
        // SAFETY: the caller's contract.
        let model = unsafe { borrow(model, "model")? };
        // SAFETY: the caller's contract.
        let out = unsafe { slice_mut(out, n, "out")? };
        let case = u8::try_from(case_number).ok().and_then(Case::new).ok_or_else(|| {
            fail(sgp_result::SGP_BAD_ARGUMENT, format_args!("no reference case {case_number} (1 to 7)"))
        })?;
        let kind = Kind::from_code(kind).ok_or_else(|| {
            fail(
                sgp_result::SGP_BAD_ARGUMENT,
                format_args!("unknown request kind {kind} (1 inverse, 2 forward, 3 fk, 4 cue)"),
            )
        })?;
        if !(dt.is_finite() && dt >= 0.0) {
            return Err(fail(sgp_result::SGP_BAD_ARGUMENT, format_args!("dt = {dt}: not a time step")));
        }
        let traj = case.trajectory();
        let samples: Vec<Sample> = (0..n).map(|k| traj.sample(k as f64 * dt)).collect();
        let inputs = ::sgp_client::requests::request_inputs(kind, &model.platform, &samples);
        out.copy_from_slice(&inputs);
        Ok(())
    })
}
