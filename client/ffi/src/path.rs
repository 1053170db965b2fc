//! `sgp_path`: a geometric path (`sgp_core::path::Path`), the input of
//! `sgp_retime_run`: one of the paper's cases, a trajectory's samples
//! (quintic Hermite between them) or waypoints (the clamped cubic spline
//! through them). Set-up only: making a path allocates. Immutable once
//! made: one path may be retimed by any number of threads at once.

use sgp_core::path::{Path, PathError};
use sgp_core::{Case, Sample};

use crate::error::{construct, fail, free_boxed, guard, put, sgp_result, slice, Failure};

/// One instant of a motion is `sgp_core::Sample` itself (`#[repr(C)]`;
/// t, the pose, its rates and accelerations: the columns of a trajectory
/// CSV file), which the header names `sgp_motion_sample` (cbindgen.toml's
/// `[export.rename]`); this is the C name for Rust callers of the library.
pub use sgp_core::Sample as sgp_motion_sample;

/// A pose to pass at a time, without rates (`sgp_path_from_waypoints`).
#[allow(non_camel_case_types)]
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct sgp_waypoint {
    /// Time (s): the path parameter, strictly increasing.
    pub t: f64,
    /// Pose [x, y, z (m), phi_x, phi_y, phi_z (rad)].
    pub x: [f64; 6],
}

/// A geometric path x(s) (docs/retime.md "Where the path comes from").
/// Opaque; made by `sgp_path_from_case`, `sgp_path_from_samples` or
/// `sgp_path_from_waypoints`, freed by `sgp_path_free`. Immutable:
/// shareable between threads.
#[allow(non_camel_case_types)]
#[derive(Debug)]
pub struct sgp_path {
    pub(crate) path: Path,
}

/// The result code of a path error (`SGP_PATH_INVALID`, its message in
/// the last error) and the 1-based row it names (0: none, too few rows).
pub(crate) fn path_failure(e: &PathError) -> (Failure, usize) {
    let row = match e {
        PathError::TooShort { .. } => 0,
        PathError::NotIncreasing { row, .. } | PathError::NonFinite { row, .. } => *row,
    };
    (fail(sgp_result::SGP_PATH_INVALID, format_args!("{e}")), row)
}

/// A built path as a new `sgp_path`; on a path error writes its row to
/// `row` (when not NULL; 0 first either way).
///
/// # Safety
/// `row`: NULL or writable.
unsafe fn path_of(built: Result<Path, PathError>, row: *mut usize) -> Result<sgp_path, Failure> {
    if !row.is_null() {
        // SAFETY: non-NULL and writable (the caller's contract).
        unsafe { put(row, 0, "row")? };
    }
    let path = built.map_err(|e| {
        let (failure, r) = path_failure(&e);
        if !row.is_null() {
            // SAFETY: non-NULL and writable (the caller's contract).
            unsafe { row.write(r) };
        }
        failure
    })?;
    Ok(sgp_path { path })
}

/// The body of the constructors from rows: `n` rows at `rows` (named
/// `what`), built by `f`.
///
/// # Safety
/// `rows`: NULL or `n` readable elements; `out`, `row`: NULL or writable.
unsafe fn build<T>(
    rows: *const T,
    n: usize,
    what: &str,
    out: *mut *mut sgp_path,
    row: *mut usize,
    f: impl FnOnce(&[T]) -> Result<Path, PathError>,
) -> sgp_result {
    // SAFETY: the caller's contract.
    unsafe { construct(out, || path_of(f(slice(rows, n, what)?), row)) }
}

/// The path of reference case `case_number` (1 to 7, the paper's Table 1)
/// over one period, s = its time (s): exact, by the harmonic formulas.
/// `*out` is the new path (NULL on failure; `SGP_BAD_ARGUMENT` for another
/// number).
///
/// # Safety
/// `out`: NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn sgp_path_from_case(case_number: u32, out: *mut *mut sgp_path) -> sgp_result {
    // SAFETY: the caller's contract.
    unsafe {
        construct(out, || {
            let case = u8::try_from(case_number).ok().and_then(Case::new).ok_or_else(|| {
                fail(sgp_result::SGP_BAD_ARGUMENT, format_args!("no reference case {case_number} (1 to 7)"))
            })?;
            Ok(sgp_path { path: Path::from_case(case) })
        })
    }
}

/// The path of a trajectory's `n` samples: s = their t (strictly
/// increasing), x_s = their xd and x_ss = their xdd at every sample, the
/// quintic Hermite polynomial between them. `*out` is the new path (NULL
/// on failure). Fewer than two samples, a t that does not increase or a
/// number not finite is `SGP_PATH_INVALID`: the message names the row and
/// the column, and `*row` (may be NULL) gets the 1-based row (0 when there
/// are too few). Allocates (set-up).
///
/// # Safety
/// `samples`: NULL or `n` readable elements; `out`: NULL or writable;
/// `row`: NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn sgp_path_from_samples(
    samples: *const Sample,
    n: usize,
    out: *mut *mut sgp_path,
    row: *mut usize,
) -> sgp_result {
    // SAFETY: forwarded from this function's contract.
    unsafe { build(samples, n, "samples", out, row, Path::from_samples) }
}

/// The clamped cubic spline through `n` waypoints (zero rates at both
/// ends; s = their t, strictly increasing). `*out` is the new path (NULL
/// on failure); errors as `sgp_path_from_samples`. Allocates (set-up).
///
/// # Safety
/// `points`: NULL or `n` readable elements; `out`: NULL or writable;
/// `row`: NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn sgp_path_from_waypoints(
    points: *const sgp_waypoint,
    n: usize,
    out: *mut *mut sgp_path,
    row: *mut usize,
) -> sgp_result {
    let spline = |p: &[sgp_waypoint]| Path::from_waypoints(&p.iter().map(|p| (p.t, p.x)).collect::<Vec<_>>());
    // SAFETY: forwarded from this function's contract.
    unsafe { build(points, n, "points", out, row, spline) }
}

/// The path parameter's range [`*start`, `*end`] (s for every source).
///
/// # Safety
/// `path`: NULL or a live path; `start`, `end`: NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn sgp_path_range(path: *const sgp_path, start: *mut f64, end: *mut f64) -> sgp_result {
    guard(|| {
        // SAFETY: the caller's contract.
        let path = unsafe { crate::error::borrow(path, "path")? };
        // SAFETY: the caller's contract.
        unsafe { put(start, path.path.start(), "start")? };
        // SAFETY: the caller's contract.
        unsafe { put(end, path.path.end(), "end") }
    })
}

/// Frees a path (NULL: nothing).
///
/// # Safety
/// `path` must be NULL or a path from this library, not freed before, and
/// not in use by another thread.
#[no_mangle]
pub unsafe extern "C" fn sgp_path_free(path: *mut sgp_path) {
    // SAFETY: forwarded from the caller's contract.
    unsafe { free_boxed(path) }
}
