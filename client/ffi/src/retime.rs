//! `sgp_retime`: the time-optimal motion along a path under the actuators'
//! force and speed limits (`sgp_core::retime`, docs/retime.md) for C and
//! C++: a workspace made once for a grid size on a model, then
//! `sgp_retime_run` (the timing, sampled at a fixed rate, every sample
//! checked) and `sgp_retime_check` (how far a given timing is from the
//! limits). The workspace's grid arrays are allocated by `sgp_retime_new`;
//! the only allocation of a run is the growth of the handle's own sample
//! vector (to the largest number of samples a run has had), which the
//! caller's buffer then receives by copy.

use sgp_core::path::Path;
use sgp_core::retime::{
    check_timing, retime, Binding, RetimeError, RetimeLimits, RetimeReport, RetimeWorkspace, RetimedSample,
    TimingBreach,
};
use sgp_core::{Platform, Sample, SolveError};

use crate::error::{
    borrow, borrow_mut, construct, fail, free_boxed, guard, put, sgp_result, slice, slice_mut, Failure, Outcome,
};
use crate::model::sgp_model;
use crate::path::{path_failure, sgp_path};

/// `sgp retime`'s grid size without `--grid` (points).
pub const SGP_RETIME_GRID: usize = 1000;
/// `sgp retime`'s output sampling period without `--dt` (s).
pub const SGP_RETIME_DT: f64 = 1e-3;

const _: () = {
    assert!(SGP_RETIME_GRID == sgp_core::retime::DEFAULT_GRID);
    assert!(SGP_RETIME_DT == sgp_core::retime::DEFAULT_DT);
};

/// What bounds a timing (`sgp_retimed_sample.binding`,
/// `sgp_timing_check.breach_binding`).
#[allow(non_camel_case_types)]
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum sgp_binding {
    /// No constraint within 1e-3 of its bound (a switch between two, or a cap).
    SGP_BINDING_NONE = 0,
    /// A limb at its force maximum.
    SGP_BINDING_FORCE_MAX = 1,
    /// A limb at its force minimum.
    SGP_BINDING_FORCE_MIN = 2,
    /// A limb at its speed limit.
    SGP_BINDING_SPEED = 3,
}

/// (`sgp_binding` code, 1-based limb or 0) of a binding constraint.
fn binding_code(b: Binding) -> (u32, u32) {
    match b {
        Binding::None => (sgp_binding::SGP_BINDING_NONE as u32, 0),
        Binding::ForceMax(j) => (sgp_binding::SGP_BINDING_FORCE_MAX as u32, u32::from(j) + 1),
        Binding::ForceMin(j) => (sgp_binding::SGP_BINDING_FORCE_MIN as u32, u32::from(j) + 1),
        Binding::Speed(j) => (sgp_binding::SGP_BINDING_SPEED as u32, u32::from(j) + 1),
    }
}

/// The limits a timing must respect. A limit counts only with its flag
/// set (then its numbers are checked: a NaN is `SGP_RETIME_BAD_LIMIT`, never
/// "no limit"); at least one must be set.
#[allow(non_camel_case_types)]
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct sgp_retime_limits {
    /// With `use_force`: every tau_i >= this (N).
    pub force_min: f64,
    /// With `use_force`: every tau_i <= this (N).
    pub force_max: f64,
    /// With `use_speed`: every abs(d_i') <= this (m/s).
    pub speed_max: f64,
    /// Whether the force range [force_min, force_max] applies.
    pub use_force: bool,
    /// Whether the speed limit applies.
    pub use_speed: bool,
}

impl From<&sgp_retime_limits> for RetimeLimits {
    fn from(l: &sgp_retime_limits) -> Self {
        RetimeLimits {
            force: l.use_force.then_some([l.force_min, l.force_max]),
            speed: l.use_speed.then_some(l.speed_max),
        }
    }
}

impl From<RetimeLimits> for sgp_retime_limits {
    fn from(l: RetimeLimits) -> Self {
        let [force_min, force_max] = l.force.unwrap_or([0.0; 2]);
        sgp_retime_limits {
            force_min,
            force_max,
            speed_max: l.speed.unwrap_or(0.0),
            use_force: l.force.is_some(),
            use_speed: l.speed.is_some(),
        }
    }
}

/// One output sample of `sgp_retime_run`: the motion at t (from 0, every
/// dt), its forces and limb rates as the check solved them, and what bounds
/// its grid interval.
#[allow(non_camel_case_types)]
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct sgp_retimed_sample {
    /// Time (s): k * dt.
    pub t: f64,
    /// Pose [x, y, z (m), phi_x, phi_y, phi_z (rad)].
    pub x: [f64; 6],
    /// Its rates (m/s, rad/s).
    pub xd: [f64; 6],
    /// Its accelerations (m/s^2, rad/s^2).
    pub xdd: [f64; 6],
    /// The actuator forces tau_i (N).
    pub tau: [f64; 6],
    /// The limb rates d_i' (m/s).
    pub d_dot: [f64; 6],
    /// The grid interval it lies in (0-based).
    pub interval: u64,
    /// `sgp_binding` code of that interval's binding constraint.
    pub binding: u32,
    /// Its limb (1-based; 0 with `SGP_BINDING_NONE`).
    pub binding_limb: u32,
}

impl From<&RetimedSample> for sgp_retimed_sample {
    fn from(r: &RetimedSample) -> Self {
        let (binding, binding_limb) = binding_code(r.binding);
        let s = &r.sample;
        sgp_retimed_sample {
            t: s.t,
            x: s.x,
            xd: s.xd,
            xdd: s.xdd,
            tau: r.tau,
            d_dot: r.d_dot,
            interval: r.interval as u64,
            binding,
            binding_limb,
        }
    }
}

/// Where and why a retime failed (`sgp_retime_report.failure`); zeros and
/// NaN after a success.
#[allow(non_camel_case_types)]
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct sgp_retime_failure {
    /// `SGP_RETIME_POSE`, `_GEOMETRY`, `_INFEASIBLE`: the 0-based grid point
    /// (for a pose the check found, the output sample); else 0.
    pub index: u64,
    /// Its path parameter (for a sample the check found: its t); else NaN.
    pub s: f64,
    /// `SGP_RETIME_POSE`: the solver's value (a limb's length (m) or tilt
    /// (rad), the condition number, the pitch (rad)); `_GEOMETRY`: the
    /// value that breaks the limit (rad, m); `_NOT_VERIFIED`: the largest
    /// excess as a share of the limit; `_BAD_LIMIT`, `_BAD_PERIOD`: the
    /// value refused (the force limit's min); else NaN.
    pub value: f64,
    /// `SGP_RETIME_POSE`: the solver's `sgp_status` code; else 0.
    pub status: u32,
    /// `SGP_RETIME_GEOMETRY`: the limit's `SGP_WARNING_*` bit; else 0.
    pub limit: u32,
    /// The 1-based limb (geometry: for a collision, the first of the pair;
    /// pose: the limb the solver names, 0 for a whole-platform status); else 0.
    pub limb: u32,
    /// `SGP_PATH_INVALID`: the 1-based row; else 0.
    pub row: u32,
}

impl Default for sgp_retime_failure {
    fn default() -> Self {
        sgp_retime_failure { index: 0, s: f64::NAN, value: f64::NAN, status: 0, limit: 0, limb: 0, row: 0 }
    }
}

/// What `sgp_retime_run` found: the timing's figures after a success (or
/// `SGP_BUFFER_TOO_SMALL`), where it failed after a failure.
#[allow(non_camel_case_types)]
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct sgp_retime_report {
    /// The timing's duration (s); NaN after a failure.
    pub duration: f64,
    /// The path parameter's range (the input's duration, s).
    pub input_duration: f64,
    /// The largest margin taken off the limits at a grid point (a share of
    /// the limit; 0 when the first timing held).
    pub margin: f64,
    /// The largest abs(tau_i) of the output samples (N).
    pub peak_force: f64,
    /// The largest abs(d_i') of the output samples (m/s).
    pub peak_speed: f64,
    /// Per limb, the share of the output samples at its force limit (within 1e-3).
    pub force_share: [f64; 6],
    /// Per limb, the share of the output samples at its speed limit (within 1e-3).
    pub speed_share: [f64; 6],
    /// Rounds of the check-and-tighten loop (1: the first timing held).
    pub rounds: u32,
    /// Grid points with a margin.
    pub margin_points: u32,
    /// Where and why it failed.
    pub failure: sgp_retime_failure,
}

impl sgp_retime_report {
    /// The report of a failure (`failure` filled by the caller).
    fn failed(input_duration: f64) -> Self {
        sgp_retime_report {
            duration: f64::NAN,
            input_duration,
            margin: f64::NAN,
            peak_force: f64::NAN,
            peak_speed: f64::NAN,
            force_share: [f64::NAN; 6],
            speed_share: [f64::NAN; 6],
            rounds: 0,
            margin_points: 0,
            failure: sgp_retime_failure::default(),
        }
    }
}

impl From<&RetimeReport> for sgp_retime_report {
    fn from(r: &RetimeReport) -> Self {
        sgp_retime_report {
            duration: r.duration,
            input_duration: r.input_duration,
            margin: r.margin,
            peak_force: r.peak_force,
            peak_speed: r.peak_speed,
            force_share: r.force_share,
            speed_share: r.speed_share,
            rounds: u32::try_from(r.rounds).unwrap_or(u32::MAX),
            margin_points: u32::try_from(r.margin_points).unwrap_or(u32::MAX),
            failure: sgp_retime_failure::default(),
        }
    }
}

/// The limb a solver failure names (1-based; 0 for a whole-platform status)
/// and its value.
fn solve_detail(e: &SolveError) -> (u32, f64) {
    match *e {
        SolveError::LimbTooShort { limb, length } | SolveError::OutOfStroke { limb, length, .. } => {
            (u32::from(limb), length)
        }
        SolveError::LimbVertical { limb, tilt } => (u32::from(limb), tilt),
        SolveError::SingularPose { condition } => (0, condition),
        SolveError::PitchSingular { pitch } => (0, pitch),
        SolveError::NonFiniteInput { .. } | SolveError::NonFiniteResult => (0, f64::NAN),
    }
}

/// The result code of a retime error (its message in the last error) and
/// its details.
pub(crate) fn retime_failure(e: &RetimeError) -> (Failure, sgp_retime_failure) {
    let mut d = sgp_retime_failure::default();
    let code = match e {
        RetimeError::NoLimits => sgp_result::SGP_RETIME_NO_LIMITS,
        RetimeError::BadLimit { value, .. } => {
            d.value = value[0];
            sgp_result::SGP_RETIME_BAD_LIMIT
        }
        RetimeError::GridTooSmall(_) => sgp_result::SGP_RETIME_GRID_TOO_SMALL,
        RetimeError::BadPeriod(dt) => {
            d.value = *dt;
            sgp_result::SGP_RETIME_BAD_PERIOD
        }
        RetimeError::Path(p) => {
            let (Failure(code), row) = path_failure(p);
            d.row = u32::try_from(row).unwrap_or(u32::MAX);
            code
        }
        RetimeError::Pose { index, s, error } => {
            (d.index, d.s, d.status) = (*index as u64, *s, error.status().code());
            (d.limb, d.value) = solve_detail(error);
            sgp_result::SGP_RETIME_POSE
        }
        RetimeError::Geometry { index, s, kind, limb, value } => {
            (d.index, d.s, d.limit, d.limb, d.value) = (*index as u64, *s, kind.bit(), u32::from(*limb), *value);
            sgp_result::SGP_RETIME_GEOMETRY
        }
        RetimeError::Infeasible { index, s, .. } => {
            (d.index, d.s) = (*index as u64, *s);
            sgp_result::SGP_RETIME_INFEASIBLE
        }
        RetimeError::NotVerified { excess } => {
            d.value = *excess;
            sgp_result::SGP_RETIME_NOT_VERIFIED
        }
    };
    (fail(code, format_args!("{e}")), d)
}

/// A retime workspace: the model, the grid's preallocated arrays, and the
/// last run's samples. Opaque; made by `sgp_retime_new`, freed by
/// `sgp_retime_free`. One thread at a time (it may move between threads
/// between calls).
#[allow(non_camel_case_types)]
#[derive(Debug)]
pub struct sgp_retime {
    model: Platform,
    rws: RetimeWorkspace,
    /// The last successful run's samples (empty after a failure).
    samples: Vec<RetimedSample>,
}

/// Copies `samples` into the caller's buffer of `capacity` (NULL allowed
/// when 0) and writes their number to `count`: `SGP_BUFFER_TOO_SMALL` when
/// they do not fit (nothing copied, `*count` still the number needed).
///
/// # Safety
/// `out`: NULL or `capacity` writable elements; `count`: checked writable.
unsafe fn copy_samples(
    samples: &[RetimedSample],
    out: *mut sgp_retimed_sample,
    capacity: usize,
    count: *mut usize,
) -> Outcome {
    // SAFETY: the caller's contract.
    unsafe { put(count, samples.len(), "count")? };
    if capacity < samples.len() {
        return Err(fail(
            sgp_result::SGP_BUFFER_TOO_SMALL,
            format_args!("the output holds {capacity} samples and the timing has {}", samples.len()),
        ));
    }
    if samples.is_empty() {
        return Ok(());
    }
    // SAFETY: the caller's contract: `capacity` writable elements (NULL refused).
    let out = unsafe { slice_mut(out, capacity, "out")? };
    for (o, s) in out.iter_mut().zip(samples) {
        *o = s.into();
    }
    Ok(())
}

/// Makes a retime workspace for grids of `grid` points (`SGP_RETIME_GRID`,
/// 1000, is `sgp retime`'s default; at least 2) on `model` (which may be
/// freed afterwards: the workspace keeps its own copy). `*out` is the new
/// workspace (NULL on failure; `SGP_RETIME_GRID_TOO_SMALL` below 2 points).
/// Allocates the grid's arrays: O(grid).
///
/// # Safety
/// `model`: NULL or a live model; `out`: NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn sgp_retime_new(model: *const sgp_model, grid: usize, out: *mut *mut sgp_retime) -> sgp_result {
    // SAFETY: the caller's contract.
    unsafe {
        construct(out, || {
            let platform = borrow(model, "model")?.platform.clone();
            let rws = RetimeWorkspace::new(&platform, grid).map_err(|e| retime_failure(&e).0)?;
            Ok(sgp_retime { model: platform, rws, samples: Vec::new() })
        })
    }
}

/// Frees a retime workspace (NULL: nothing).
///
/// # Safety
/// `rt` must be NULL or a retime workspace from this library, not freed
/// before, and not in use by another thread.
#[no_mangle]
pub unsafe extern "C" fn sgp_retime_free(rt: *mut sgp_retime) {
    // SAFETY: forwarded from the caller's contract.
    unsafe { free_boxed(rt) }
}

/// The model's own limits (its `[limits]` table's force range and speed
/// limit; neither flag set without one) into `*limits`.
///
/// # Safety
/// `model`: NULL or a live model; `limits`: NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn sgp_retime_limits_of(model: *const sgp_model, limits: *mut sgp_retime_limits) -> sgp_result {
    guard(|| {
        // SAFETY: the caller's contract.
        let model = unsafe { borrow(model, "model")? };
        // SAFETY: the caller's contract.
        unsafe { put(limits, RetimeLimits::of(&model.platform).into(), "limits") }
    })
}

/// The time-optimal motion along `path` under `limits`, sampled every `dt`
/// seconds from t = 0 to the first multiple of `dt` at or after the end
/// (samples past the end are the end at rest): exactly
/// `sgp_core::retime::retime` on the workspace's grid (docs/retime.md).
/// Every sample is solved and checked within the limits.
///
/// The samples go into `out` (room for `capacity`; NULL allowed when 0),
/// their number into `*count`. When they do not fit, the result is
/// `SGP_BUFFER_TOO_SMALL`, `*count` is the number needed, `*report` is
/// filled, and the timing is kept in the workspace: `sgp_retime_samples`
/// copies it out without computing it again. A failure is one of the
/// `SGP_RETIME_*` codes (`*count` 0), `report->failure` says where, and
/// the message says why. `report` may be NULL.
///
/// Allocation: the workspace's sample vector grows to the largest number
/// of samples a run has had (the caller's buffer receives a copy); nothing
/// else.
///
/// # Safety
/// `rt`: NULL or a live workspace used by no other thread; `path`: NULL or
/// a live path; `limits`: NULL or valid; `out`: NULL or `capacity`
/// writable elements; `count`: NULL or writable; `report`: NULL or writable.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn sgp_retime_run(
    rt: *mut sgp_retime,
    path: *const sgp_path,
    limits: *const sgp_retime_limits,
    dt: f64,
    out: *mut sgp_retimed_sample,
    capacity: usize,
    count: *mut usize,
    report: *mut sgp_retime_report,
) -> sgp_result {
    guard(|| {
        // SAFETY: the caller's contract.
        unsafe { put(count, 0, "count")? };
        // SAFETY: the caller's contract.
        let rt = unsafe { borrow_mut(rt, "rt")? };
        // SAFETY: the caller's contract.
        let path: &Path = unsafe { &borrow(path, "path")?.path };
        // SAFETY: the caller's contract.
        let limits = RetimeLimits::from(unsafe { borrow(limits, "limits")? });
        let result = retime(&rt.model, &mut rt.rws, path, &limits, dt, &mut rt.samples);
        let (outcome, found) = match &result {
            Ok(r) => (Ok(()), r.into()),
            Err(e) => {
                let (failure, detail) = retime_failure(e);
                (
                    Err(failure),
                    sgp_retime_report { failure: detail, ..sgp_retime_report::failed(path.end() - path.start()) },
                )
            }
        };
        if !report.is_null() {
            // SAFETY: non-NULL and writable (the caller's contract).
            unsafe { put(report, found, "report")? };
        }
        outcome?;
        // SAFETY: the caller's contract.
        unsafe { copy_samples(&rt.samples, out, capacity, count) }
    })
}

/// Copies the samples of the workspace's last successful `sgp_retime_run`
/// (none after a failure, or before any run) into `out` (room for
/// `capacity`; NULL allowed when 0), their number into `*count`;
/// `SGP_BUFFER_TOO_SMALL` when they do not fit (`*count` the number
/// needed). Allocation-free.
///
/// # Safety
/// `rt`: NULL or a live workspace used by no other thread; `out`: NULL or
/// `capacity` writable elements; `count`: NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn sgp_retime_samples(
    rt: *const sgp_retime,
    out: *mut sgp_retimed_sample,
    capacity: usize,
    count: *mut usize,
) -> sgp_result {
    guard(|| {
        // SAFETY: the caller's contract.
        unsafe { put(count, 0, "count")? };
        // SAFETY: the caller's contract.
        let rt = unsafe { borrow(rt, "rt")? };
        // SAFETY: the caller's contract.
        unsafe { copy_samples(&rt.samples, out, capacity, count) }
    })
}

/// What `sgp_retime_check` finds of a given timing (`sgp retime --check`).
#[allow(non_camel_case_types)]
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct sgp_timing_check {
    /// The largest uniform time scale k (t -> t / k: k > 1 is faster) at
    /// which every sample stays within the limits; NaN when none does (a
    /// sample breaks one even infinitely slowly).
    pub k_max: f64,
    /// The share of the path (of its t range) executable at the given
    /// timing: up to the first sample that breaks a limit (1 when none does).
    pub executable: f64,
    /// The first sample that breaks a limit (with `breached`): its t (s).
    pub breach_t: f64,
    /// The value that breaks the limit (N or m/s); NaN for a pose the solver refuses.
    pub breach_value: f64,
    /// Samples within every limit at the given timing.
    pub within: u64,
    /// The first sample that breaks a limit (0-based, with `breached`).
    pub breach_index: u64,
    /// The `sgp_binding` code of the limit it breaks (`SGP_BINDING_NONE`
    /// when the solver refuses the pose).
    pub breach_binding: u32,
    /// Its limb (1-based; for a pose refused, the limb the solver names or 0).
    pub breach_limb: u32,
    /// The solver's `sgp_status` code when it refuses the pose; else 0.
    pub breach_status: u32,
    /// Whether a sample breaks a limit (then the `breach_*` fields say which).
    pub breached: bool,
}

/// Checks the timing of `n` samples (a trajectory, t increasing) against
/// `limits` on the workspace's model: the largest uniform time scale at
/// which every sample stays within them, and the share executable as it is
/// (`sgp_core::retime::check_timing`). Result into `*check`. Errors:
/// `SGP_RETIME_NO_LIMITS`, `SGP_RETIME_BAD_LIMIT`. The samples are read
/// where they lie (`sgp_motion_sample` is `sgp_core::Sample`): no copy.
///
/// # Safety
/// `rt`: NULL or a live workspace used by no other thread; `samples`: NULL
/// or `n` readable elements; `limits`: NULL or valid; `check`: NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn sgp_retime_check(
    rt: *mut sgp_retime,
    samples: *const Sample,
    n: usize,
    limits: *const sgp_retime_limits,
    check: *mut sgp_timing_check,
) -> sgp_result {
    guard(|| {
        // SAFETY: the caller's contract.
        let rt = unsafe { borrow_mut(rt, "rt")? };
        // SAFETY: the caller's contract.
        let samples = unsafe { slice(samples, n, "samples")? };
        // SAFETY: the caller's contract.
        let limits = RetimeLimits::from(unsafe { borrow(limits, "limits")? });
        if check.is_null() {
            return Err(crate::error::null("check"));
        }
        let c = check_timing(&rt.model, &mut rt.rws, samples, &limits).map_err(|e| retime_failure(&e).0)?;
        let mut found = sgp_timing_check {
            k_max: c.k_max.unwrap_or(f64::NAN),
            executable: c.executable,
            breach_t: f64::NAN,
            breach_value: f64::NAN,
            within: c.within as u64,
            breach_index: 0,
            breach_binding: 0,
            breach_limb: 0,
            breach_status: 0,
            breached: false,
        };
        if let Some((index, t, breach)) = c.first_breach {
            (found.breached, found.breach_index, found.breach_t) = (true, index as u64, t);
            match breach {
                TimingBreach::Limit(b, value) => {
                    (found.breach_binding, found.breach_limb) = binding_code(b);
                    found.breach_value = value;
                }
                TimingBreach::Pose(e) => {
                    found.breach_status = e.status().code();
                    found.breach_limb = solve_detail(&e).0;
                }
            }
        }
        // SAFETY: non-NULL (checked above) and writable (the caller's contract).
        unsafe { put(check, found, "check") }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use sgp_core::limits::LimitKind;
    use sgp_core::path::PathError;

    #[test]
    fn every_retime_error_has_its_code_and_details() {
        // NotVerified (and a path error inside a retime) no path on the
        // reference platforms is known to reach: held here, by variant.
        let cases: [(RetimeError, sgp_result); 10] = [
            (RetimeError::NoLimits, sgp_result::SGP_RETIME_NO_LIMITS),
            (RetimeError::BadLimit { name: "speed", value: [-1.0, -1.0] }, sgp_result::SGP_RETIME_BAD_LIMIT),
            (RetimeError::GridTooSmall(1), sgp_result::SGP_RETIME_GRID_TOO_SMALL),
            (RetimeError::BadPeriod(0.0), sgp_result::SGP_RETIME_BAD_PERIOD),
            (
                RetimeError::Path(PathError::NonFinite { row: 7, field: "x", value: f64::NAN }),
                sgp_result::SGP_PATH_INVALID,
            ),
            (
                RetimeError::Pose { index: 3, s: 0.5, error: SolveError::LimbVertical { limb: 2, tilt: 0.01 } },
                sgp_result::SGP_RETIME_POSE,
            ),
            (
                RetimeError::Geometry { index: 4, s: 0.25, kind: LimitKind::Collision, limb: 5, value: 0.01 },
                sgp_result::SGP_RETIME_GEOMETRY,
            ),
            (RetimeError::Infeasible { index: 9, s: 1.5, why: "test" }, sgp_result::SGP_RETIME_INFEASIBLE),
            (RetimeError::NotVerified { excess: 2e-4 }, sgp_result::SGP_RETIME_NOT_VERIFIED),
            (RetimeError::Path(PathError::TooShort { found: 1 }), sgp_result::SGP_PATH_INVALID),
        ];
        for (e, code) in cases {
            let (Failure(got), d) = retime_failure(&e);
            assert_eq!(got, code, "{e}");
            match e {
                RetimeError::BadLimit { .. } => assert_eq!(d.value, -1.0),
                RetimeError::BadPeriod(_) => assert_eq!(d.value, 0.0),
                RetimeError::Path(PathError::NonFinite { .. }) => assert_eq!(d.row, 7),
                RetimeError::Path(_) => assert_eq!(d.row, 0),
                RetimeError::Pose { .. } => {
                    assert_eq!((d.index, d.s, d.status, d.limb, d.value), (3, 0.5, 4, 2, 0.01));
                }
                RetimeError::Geometry { .. } => {
                    assert_eq!((d.index, d.s, d.limit, d.limb, d.value), (4, 0.25, 16, 5, 0.01));
                }
                RetimeError::Infeasible { .. } => assert_eq!((d.index, d.s), (9, 1.5)),
                RetimeError::NotVerified { .. } => assert_eq!(d.value, 2e-4),
                _ => assert!(d.value.is_nan() && d.s.is_nan()),
            }
        }
    }
}
