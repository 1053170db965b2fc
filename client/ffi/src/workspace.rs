//! `sgp_workspace`: the in-process path. A workspace is the daemon's own
//! request handler (`sgp_ipc::handler::Physics`) for one platform: a request answered here is answered by the code `sgpd` runs,
//! bit for bit the daemon's answer to the same request (windows by sample
//! lane, forward kinematics warm-started from this workspace's previous
//! answer). The caller's samples and answers are the wire structs (the
//! same layout), read and written where they lie. Everything is allocated
//! by `sgp_workspace_new`; a solve allocates nothing.

use sgp_ipc::handler::{handle_into, Physics};
use sgp_ipc::wire::{header_problem, Kind, RequestHeader, ResponseHeader, SampleIn, SampleOut};

use crate::error::{
    borrow, borrow_mut, construct, fail, free_boxed, guard, put, sgp_result, slice, slice_mut, Failure, Outcome,
};
use crate::model::sgp_model;
use crate::types::{sgp_request, SGP_WINDOW};

/// The client id the handler sees for a workspace (its one
/// forward-kinematics slot).
const LOCAL_CLIENT: u128 = 1;

/// A solver for one platform and its preallocated state (the forward
/// kinematics' warm start among it). Opaque; made by `sgp_workspace_new`,
/// freed by `sgp_workspace_free`. One thread at a time: a workspace may
/// move between threads, but two threads must not use one at once (give
/// each control thread its own).
#[allow(non_camel_case_types)]
#[derive(Debug)]
pub struct sgp_workspace {
    physics: Physics,
}

/// Checks a request of `n` samples: the same rules as the daemon's (1 to
/// `SGP_WINDOW` samples, a known kind, known flags, not both
/// forward-kinematics starts), reported as result codes instead of
/// `bad_request` answers.
pub(crate) fn check_request(req: &sgp_request, n: usize) -> Outcome {
    if n == 0 || n > SGP_WINDOW {
        return Err(fail(
            sgp_result::SGP_BAD_LENGTH,
            format_args!("a request carries 1 to {SGP_WINDOW} samples, not {n}"),
        ));
    }
    let mut header = RequestHeader::default();
    req.apply(&mut header);
    match header_problem(&header, n) {
        None => Ok(()),
        Some(_) if Kind::from_code(req.kind).is_none() => Err(fail(
            sgp_result::SGP_BAD_ARGUMENT,
            format_args!("unknown request kind {} (1 inverse, 2 forward, 3 fk, 4 cue)", req.kind),
        )),
        Some(bits) => Err(fail(
            sgp_result::SGP_BAD_ARGUMENT,
            format_args!("request flags {:#x}: bits {bits:#x} are unknown or exclude each other", req.flags),
        )),
    }
}

/// A request and its samples, checked (NULL pointers, length, kind, flags).
pub(crate) struct Request<'a> {
    pub(crate) request: &'a sgp_request,
    pub(crate) samples: &'a [SampleIn],
}

impl Request<'_> {
    /// # Safety
    /// `request` NULL or valid; `samples` NULL or `n` readable elements.
    pub(crate) unsafe fn new<'a>(
        request: *const sgp_request,
        samples: *const SampleIn,
        n: usize,
    ) -> Result<Request<'a>, Failure> {
        // SAFETY: the caller's contract.
        let request = unsafe { borrow(request, "request")? };
        // SAFETY: the caller's contract.
        let samples = unsafe { slice(samples, n, "samples")? };
        check_request(request, n)?;
        Ok(Request { request, samples })
    }
}

/// The caller's answer buffer: `out_len` answers at `out`, at least `n`.
///
/// # Safety
/// `out` NULL or `out_len` writable elements.
pub(crate) unsafe fn answers<'a>(
    out: *mut SampleOut,
    out_len: usize,
    n: usize,
    what: &dyn std::fmt::Display,
) -> Result<&'a mut [SampleOut], Failure> {
    // SAFETY: the caller's contract.
    let out = unsafe { slice_mut(out, out_len, "out")? };
    if out_len < n {
        return Err(fail(
            sgp_result::SGP_BAD_LENGTH,
            format_args!("the output holds {out_len} answers and {what} has {n} samples"),
        ));
    }
    Ok(out)
}

/// Makes a workspace for `model` (which may be freed afterwards: the
/// workspace keeps its own copy). `*out` is the new workspace (NULL on failure).
///
/// # Safety
/// `model`: NULL or a live model; `out`: NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn sgp_workspace_new(model: *const sgp_model, out: *mut *mut sgp_workspace) -> sgp_result {
    // SAFETY: the caller's contract.
    unsafe {
        construct(out, || Ok(sgp_workspace { physics: Physics::new(borrow(model, "model")?.platform.clone(), 1) }))
    }
}

/// Frees a workspace (NULL: nothing).
///
/// # Safety
/// `ws` must be NULL or a workspace from this library, not freed before,
/// and not in use by another thread.
#[no_mangle]
pub unsafe extern "C" fn sgp_workspace_free(ws: *mut sgp_workspace) {
    // SAFETY: forwarded from the caller's contract.
    unsafe { free_boxed(ws) }
}

/// Answers one request in this thread: `n` (1 to `SGP_WINDOW`) samples of
/// `request->kind` into `out` (room for `out_len >= n` answers), and the
/// response header into `header` (may be NULL). Exactly the daemon's
/// answers to the same request. A sample that has no answer is not an
/// error: its `status` says why (`SGP_OK` is returned). Forward kinematics
/// starts the window's first sample from this workspace's previous answer
/// (cold the first time), unless `request->flags` has `SGP_FLAG_FK_COLD`
/// or `SGP_FLAG_FK_GUESS`; each next sample starts from the one before.
/// Allocation-free.
///
/// # Safety
/// `ws`: NULL or a live workspace used by no other thread; `request`: NULL
/// or valid; `samples`: NULL or `n` readable elements; `out`: NULL or
/// `out_len` writable elements, not overlapping `samples`; `header`: NULL
/// or writable.
#[no_mangle]
pub unsafe extern "C" fn sgp_workspace_solve(
    ws: *mut sgp_workspace,
    request: *const sgp_request,
    samples: *const SampleIn,
    n: usize,
    out: *mut SampleOut,
    out_len: usize,
    header: *mut ResponseHeader,
) -> sgp_result {
    guard(|| {
        // SAFETY: the caller's contract.
        let ws = unsafe { borrow_mut(ws, "ws")? };
        // SAFETY: the caller's contract.
        let req = unsafe { Request::new(request, samples, n)? };
        // SAFETY: the caller's contract.
        let out = unsafe { answers(out, out_len, n, &"the request")? };
        let mut wire = RequestHeader::default();
        req.request.apply(&mut wire);
        // The caller's structs are the wire's: answered where they lie.
        let resp = handle_into(&mut ws.physics, LOCAL_CLIENT, &wire, req.samples, out);
        if !header.is_null() {
            // SAFETY: non-NULL and writable (the caller's contract).
            unsafe { put(header, resp, "header")? };
        }
        Ok(())
    })
}
