//! The retime entry points (`sgp_path_*`, `sgp_retime_*`), called as C
//! calls them: the timing of case 1 on tsai2000 under 40 N and 1 m/s is
//! `sgp_core::retime::retime`'s bit for bit (duration, report, every
//! sample); a buffer too small gets `SGP_BUFFER_TOO_SMALL` with the count
//! needed and the kept timing; paths from samples and waypoints are the
//! core's; every failure is its own result code with its details and
//! message; `sgp_retime_check` is `check_timing`.

mod common;

use std::ptr;

use common::{last_error, Model};
use sgp::*;
use sgp_core::limits::LimitKind;
use sgp_core::path::Path;
use sgp_core::platform_file::{load_platform_file, parse_platform};
use sgp_core::retime::{
    check_timing, retime, Binding, RetimeError, RetimeLimits, RetimeReport, RetimeWorkspace, RetimedSample,
    TimingBreach,
};
use sgp_core::trajectory::load_trajectory;
use sgp_core::{Case, Platform, Sample, Status};

fn data_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/data")
}

/// 40 N both ways and 1 m/s (docs/retime.md's example on tsai2000).
fn limits_40_1() -> sgp_retime_limits {
    sgp_retime_limits { force_min: -40.0, force_max: 40.0, speed_max: 1.0, use_force: true, use_speed: true }
}

/// The C handles of case 1 on tsai2000 under [`limits_40_1`]: the model,
/// a retime workspace of `grid` points and the path.
fn case_1_handles(grid: usize) -> (Model, Rt, PathH, sgp_retime_limits) {
    let model = Model::tsai();
    let rt = Rt::new(&model, grid);
    (model, rt, PathH::case(1), limits_40_1())
}

/// The core's timing of case 1 on tsai2000 under `limits`, on `grid`
/// points, sampled every `dt` s.
fn core_case_1(limits: &sgp_retime_limits, grid: usize, dt: f64) -> (RetimeReport, Vec<RetimedSample>) {
    let platform = Platform::preset("tsai2000").unwrap();
    core_run(&platform, &Path::from_case(Case::new(1).unwrap()), &limits.into(), grid, dt).unwrap()
}

/// A retime workspace handle, freed on drop.
struct Rt(*mut sgp_retime);

impl Rt {
    fn new(model: &Model, grid: usize) -> Self {
        let mut rt = ptr::null_mut();
        // SAFETY: a live model and a valid out-pointer.
        assert_eq!(unsafe { sgp_retime_new(model.0, grid, &mut rt) }, sgp_result::SGP_OK, "{}", last_error());
        Rt(rt)
    }

    /// `sgp_retime_run` into a buffer of `capacity`: (code, count, report, samples).
    fn run(
        &self,
        path: &PathH,
        limits: &sgp_retime_limits,
        dt: f64,
        capacity: usize,
    ) -> (sgp_result, usize, sgp_retime_report, Vec<sgp_retimed_sample>) {
        let mut out = vec![sgp_retimed_sample::default(); capacity];
        let mut count = usize::MAX;
        let mut report = std::mem::MaybeUninit::<sgp_retime_report>::uninit();
        // SAFETY: live handles, valid pointers, `capacity` writable samples.
        let code = unsafe {
            sgp_retime_run(self.0, path.0, limits, dt, out.as_mut_ptr(), capacity, &mut count, report.as_mut_ptr())
        };
        // SAFETY: written by every call that gets past its NULL checks (all of these).
        let report = unsafe { report.assume_init() };
        out.truncate(count.min(capacity));
        (code, count, report, out)
    }
}

impl Drop for Rt {
    fn drop(&mut self) {
        // SAFETY: made by the library, freed once.
        unsafe { sgp_retime_free(self.0) };
    }
}

/// A path handle, freed on drop.
struct PathH(*mut sgp_path);

impl PathH {
    fn case(n: u32) -> Self {
        let mut p = ptr::null_mut();
        // SAFETY: a valid out-pointer.
        assert_eq!(unsafe { sgp_path_from_case(n, &mut p) }, sgp_result::SGP_OK, "{}", last_error());
        PathH(p)
    }

    fn samples(samples: &[Sample]) -> Result<Self, (sgp_result, usize)> {
        let c: &[sgp_motion_sample] = samples;
        // SAFETY: `c.len()` readable samples, valid out-pointers.
        Self::built(|p, row| unsafe { sgp_path_from_samples(c.as_ptr(), c.len(), p, row) })
    }

    fn waypoints(points: &[(f64, [f64; 6])]) -> Result<Self, (sgp_result, usize)> {
        let c: Vec<sgp_waypoint> = points.iter().map(|&(t, x)| sgp_waypoint { t, x }).collect();
        // SAFETY: `c.len()` readable waypoints, valid out-pointers.
        Self::built(|p, row| unsafe { sgp_path_from_waypoints(c.as_ptr(), c.len(), p, row) })
    }

    /// A constructor's path, or its code and row (the path then NULL).
    fn built(make: impl FnOnce(&mut *mut sgp_path, &mut usize) -> sgp_result) -> Result<Self, (sgp_result, usize)> {
        let (mut p, mut row) = (ptr::null_mut(), usize::MAX);
        match make(&mut p, &mut row) {
            sgp_result::SGP_OK => Ok(PathH(p)),
            code => {
                assert!(p.is_null());
                Err((code, row))
            }
        }
    }
}

impl Drop for PathH {
    fn drop(&mut self) {
        // SAFETY: made by the library, freed once.
        unsafe { sgp_path_free(self.0) };
    }
}

/// The core's timing (what the C call must give bit for bit).
fn core_run(
    model: &Platform,
    path: &Path,
    limits: &RetimeLimits,
    grid: usize,
    dt: f64,
) -> Result<(RetimeReport, Vec<RetimedSample>), RetimeError> {
    let mut rws = RetimeWorkspace::new(model, grid).unwrap();
    let mut out = Vec::new();
    retime(model, &mut rws, path, limits, dt, &mut out).map(|r| (r, out))
}

fn bits6(v: &[f64; 6]) -> [u64; 6] {
    v.map(f64::to_bits)
}

/// Every field of every sample, bit for bit.
fn assert_same_samples(got: &[sgp_retimed_sample], want: &[RetimedSample], what: &str) {
    assert_eq!(got.len(), want.len(), "{what}: sample count");
    for (k, (g, w)) in got.iter().zip(want).enumerate() {
        let s = &w.sample;
        assert_eq!(g.t.to_bits(), s.t.to_bits(), "{what}: sample {k} t");
        for (name, a, b) in [
            ("x", &g.x, &s.x),
            ("xd", &g.xd, &s.xd),
            ("xdd", &g.xdd, &s.xdd),
            ("tau", &g.tau, &w.tau),
            ("d_dot", &g.d_dot, &w.d_dot),
        ] {
            assert_eq!(bits6(a), bits6(b), "{what}: sample {k} {name}");
        }
        assert_eq!(g.interval, w.interval as u64, "{what}: sample {k} interval");
        let (code, limb) = match w.binding {
            Binding::None => (sgp_binding::SGP_BINDING_NONE, 0),
            Binding::ForceMax(j) => (sgp_binding::SGP_BINDING_FORCE_MAX, j + 1),
            Binding::ForceMin(j) => (sgp_binding::SGP_BINDING_FORCE_MIN, j + 1),
            Binding::Speed(j) => (sgp_binding::SGP_BINDING_SPEED, j + 1),
        };
        assert_eq!((g.binding, g.binding_limb), (code as u32, u32::from(limb)), "{what}: sample {k} binding");
    }
}

fn assert_same_report(got: &sgp_retime_report, want: &RetimeReport, what: &str) {
    let f = |v: f64| v.to_bits();
    assert_eq!(f(got.duration), f(want.duration), "{what}: duration");
    assert_eq!(f(got.input_duration), f(want.input_duration), "{what}: input duration");
    assert_eq!(f(got.margin), f(want.margin), "{what}: margin");
    assert_eq!(f(got.peak_force), f(want.peak_force), "{what}: peak force");
    assert_eq!(f(got.peak_speed), f(want.peak_speed), "{what}: peak speed");
    assert_eq!(bits6(&got.force_share), bits6(&want.force_share), "{what}: force share");
    assert_eq!(bits6(&got.speed_share), bits6(&want.speed_share), "{what}: speed share");
    assert_eq!(got.rounds as usize, want.rounds, "{what}: rounds");
    assert_eq!(got.margin_points as usize, want.margin_points, "{what}: margin points");
    assert_eq!(got.failure.status, 0);
    assert!(got.failure.s.is_nan() && got.failure.value.is_nan());
}

#[test]
fn case_1_under_40_n_and_1_m_per_s_is_the_cores_timing_bit_for_bit() {
    let (_model, rt, path, limits) = case_1_handles(SGP_RETIME_GRID);
    let (report, want) = core_case_1(&limits, SGP_RETIME_GRID, SGP_RETIME_DT);
    let (code, count, got_report, got) = rt.run(&path, &limits, SGP_RETIME_DT, want.len() + 10);
    assert_eq!(code, sgp_result::SGP_OK, "{}", last_error());
    assert_eq!(last_error(), "");
    assert_eq!(count, want.len());
    assert_same_report(&got_report, &report, "case 1");
    assert_same_samples(&got, &want, "case 1");
    // The figures docs/retime.md gives for this run: faster than the case's 2.094 s, on the limits.
    assert!(report.duration > 0.5 && report.duration < 2.0, "{}", report.duration);
    assert!(report.peak_force <= 40.0 && report.peak_speed <= 1.0, "{report:?}");
    assert!(report.peak_force > 39.9 || report.peak_speed > 0.999, "on a limit: {report:?}");
    eprintln!("case 1: {} s in {count} samples, {} rounds", report.duration, report.rounds);
    // The same workspace again: the same answer (nothing left over from the first run).
    let (code, _, again, got2) = rt.run(&path, &limits, SGP_RETIME_DT, count);
    assert_eq!(code, sgp_result::SGP_OK);
    assert_same_report(&again, &report, "case 1 again");
    assert_same_samples(&got2, &want, "case 1 again");
}

#[test]
fn a_buffer_too_small_gets_the_count_needed_and_the_kept_timing() {
    let (_model, rt, path, limits) = case_1_handles(300);
    let (_, want) = core_case_1(&limits, 300, 2e-3);
    let n = want.len();
    // One short: the count needed, the report filled, nothing written.
    let (code, count, report, _) = rt.run(&path, &limits, 2e-3, n - 1);
    assert_eq!(code, sgp_result::SGP_BUFFER_TOO_SMALL);
    assert_eq!(count, n);
    assert!(last_error().contains(&format!("holds {} samples and the timing has {n}", n - 1)), "{}", last_error());
    assert!(report.duration > 0.0 && report.rounds >= 1);
    // A size query: no buffer at all.
    let mut count = 0;
    // SAFETY: live handles; NULL with capacity 0 is allowed.
    let code = unsafe { sgp_retime_run(rt.0, path.0, &limits, 2e-3, ptr::null_mut(), 0, &mut count, ptr::null_mut()) };
    assert_eq!((code, count), (sgp_result::SGP_BUFFER_TOO_SMALL, n));
    // The kept timing, copied out without running again: the core's.
    let mut out = vec![sgp_retimed_sample::default(); n];
    let mut short = vec![sgp_retimed_sample::default(); n - 1];
    // SAFETY: live handle, buffers of the capacities given.
    unsafe {
        assert_eq!(sgp_retime_samples(rt.0, short.as_mut_ptr(), n - 1, &mut count), sgp_result::SGP_BUFFER_TOO_SMALL);
        assert_eq!(count, n);
        assert_eq!(sgp_retime_samples(rt.0, out.as_mut_ptr(), n, &mut count), sgp_result::SGP_OK);
    }
    assert_eq!(count, n);
    assert_same_samples(&out, &want, "kept");
    // Exactly the right size is enough.
    let (code, count, _, got) = rt.run(&path, &limits, 2e-3, n);
    assert_eq!((code, count), (sgp_result::SGP_OK, n));
    assert_same_samples(&got, &want, "exact size");
}

#[test]
fn paths_from_samples_and_waypoints_are_the_cores() {
    let model = Model::tsai();
    let platform = Platform::preset("tsai2000").unwrap();
    let rt = Rt::new(&model, 200);
    let limits = limits_40_1();
    let samples = Case::new(3).unwrap().samples(101);
    let points: Vec<(f64, [f64; 6])> = vec![
        (0.0, [0.0, 0.0, 1.9, 0.0, 0.0, 0.0]),
        (0.5, [0.05, -0.03, 1.95, 0.02, 0.0, 0.05]),
        (1.5, [0.1, 0.03, 1.9, -0.02, 0.03, 0.1]),
        (2.0, [0.0, 0.0, 1.9, 0.0, 0.0, 0.0]),
    ];
    for (what, path, core) in [
        ("samples", PathH::samples(&samples).unwrap(), Path::from_samples(&samples).unwrap()),
        ("waypoints", PathH::waypoints(&points).unwrap(), Path::from_waypoints(&points).unwrap()),
    ] {
        let (mut start, mut end) = (f64::NAN, f64::NAN);
        // SAFETY: a live path, valid out-pointers.
        assert_eq!(unsafe { sgp_path_range(path.0, &mut start, &mut end) }, sgp_result::SGP_OK);
        assert_eq!((start, end), (core.start(), core.end()), "{what}");
        let (report, want) = core_run(&platform, &core, &(&limits).into(), 200, 1e-3).unwrap();
        let (code, _, got_report, got) = rt.run(&path, &limits, 1e-3, want.len());
        assert_eq!(code, sgp_result::SGP_OK, "{what}: {}", last_error());
        assert_same_report(&got_report, &report, what);
        assert_same_samples(&got, &want, what);
    }
}

#[test]
fn the_models_own_limits_are_read() {
    let mut m = ptr::null_mut();
    let file = common::c(data_dir().join("desk6_limits.toml").to_str().unwrap());
    let mut limits = limits_40_1();
    // SAFETY: valid strings and out-pointers.
    unsafe {
        assert_eq!(sgp_model_from_file(file.as_ptr(), &mut m), sgp_result::SGP_OK, "{}", last_error());
        assert_eq!(sgp_retime_limits_of(m, &mut limits), sgp_result::SGP_OK);
        sgp_model_free(m);
    }
    let want =
        sgp_retime_limits { force_min: -30.0, force_max: 40.0, speed_max: 0.6, use_force: true, use_speed: true };
    assert_eq!(limits, want);
    let tsai = Model::tsai();
    // SAFETY: a live model, a valid out-pointer.
    assert_eq!(unsafe { sgp_retime_limits_of(tsai.0, &mut limits) }, sgp_result::SGP_OK);
    assert!(!limits.use_force && !limits.use_speed, "tsai2000 has no [limits]: {limits:?}");
}

/// A failed run: its code, its report's failure, and the message the core's error gives.
fn failed(rt: &Rt, path: &PathH, limits: &sgp_retime_limits, dt: f64, want: sgp_result) -> sgp_retime_failure {
    let (code, count, report, _) = rt.run(path, limits, dt, 10_000);
    assert_eq!(code, want, "{}", last_error());
    assert_eq!(count, 0);
    assert!(report.duration.is_nan());
    report.failure
}

#[test]
fn every_failure_is_its_own_code_with_its_details_and_message() {
    let model = Model::tsai();
    let platform = Platform::preset("tsai2000").unwrap();
    let rt = Rt::new(&model, 1001);
    let case1 = PathH::case(1);
    let ok = limits_40_1();

    // The grid.
    let mut p = ptr::dangling_mut();
    // SAFETY: a live model, a valid out-pointer.
    assert_eq!(unsafe { sgp_retime_new(model.0, 1, &mut p) }, sgp_result::SGP_RETIME_GRID_TOO_SMALL);
    assert!(p.is_null());
    assert_eq!(last_error(), RetimeError::GridTooSmall(1).to_string());

    // The limits and the period.
    let none = sgp_retime_limits { use_force: false, use_speed: false, ..ok };
    failed(&rt, &case1, &none, 1e-3, sgp_result::SGP_RETIME_NO_LIMITS);
    assert_eq!(last_error(), RetimeError::NoLimits.to_string());
    let flat = sgp_retime_limits { force_min: 5.0, force_max: 5.0, use_speed: false, ..ok };
    assert_eq!(failed(&rt, &case1, &flat, 1e-3, sgp_result::SGP_RETIME_BAD_LIMIT).value, 5.0);
    assert!(last_error().contains("the force limit [5.0, 5.0] is not valid"), "{}", last_error());
    // A NaN is a bad limit, never "no limit".
    let nan = sgp_retime_limits { speed_max: f64::NAN, ..ok };
    failed(&rt, &case1, &nan, 1e-3, sgp_result::SGP_RETIME_BAD_LIMIT);
    assert!(last_error().contains("the speed limit [NaN, NaN]"), "{}", last_error());
    for dt in [0.0, -1e-3, f64::NAN, f64::INFINITY] {
        let f = failed(&rt, &case1, &ok, dt, sgp_result::SGP_RETIME_BAD_PERIOD);
        assert_eq!(f.value.to_bits(), dt.to_bits());
        assert_eq!(last_error(), RetimeError::BadPeriod(dt).to_string());
    }

    // The paths' rows.
    let w = |t: f64, v: f64| (t, [v, 0.0, 1.9, 0.0, 0.0, 0.0]);
    assert_eq!(PathH::waypoints(&[w(0.0, 0.0)]).err(), Some((sgp_result::SGP_PATH_INVALID, 0)));
    assert!(last_error().contains("at least two rows, found 1"), "{}", last_error());
    let err = PathH::waypoints(&[w(0.0, 0.0), w(1.0, 0.0), w(1.0, 0.1)]).err();
    assert_eq!(err, Some((sgp_result::SGP_PATH_INVALID, 3)));
    assert!(last_error().starts_with("row 3: t = 1 does not increase"), "{}", last_error());
    let mut samples = Case::new(1).unwrap().samples(5);
    samples[3].xdd[2] = f64::INFINITY;
    assert_eq!(PathH::samples(&samples).err(), Some((sgp_result::SGP_PATH_INVALID, 4)));
    assert!(last_error().starts_with("row 4: `az` is not a finite number"), "{}", last_error());
    let mut p = ptr::dangling_mut();
    // SAFETY: a valid out-pointer; NULL row is allowed.
    unsafe {
        assert_eq!(sgp_path_from_case(8, &mut p), sgp_result::SGP_BAD_ARGUMENT);
        assert!(p.is_null());
        let one = [sgp_waypoint::default()];
        assert_eq!(sgp_path_from_waypoints(one.as_ptr(), 1, &mut p, ptr::null_mut()), sgp_result::SGP_PATH_INVALID);
    }

    // A pose no timing can serve: tsai2000 is singular at z = 0.4 m.
    let line = [(0.0, [0.0, 0.0, 0.3, 0.0, 0.0, 0.0]), (1.0, [0.0, 0.0, 0.5, 0.0, 0.0, 0.0])];
    let path = PathH::waypoints(&line).unwrap();
    let f = failed(&rt, &path, &ok, 1e-3, sgp_result::SGP_RETIME_POSE);
    let core = core_run(&platform, &Path::from_waypoints(&line).unwrap(), &(&ok).into(), 1001, 1e-3).unwrap_err();
    assert_eq!(last_error(), core.to_string());
    let RetimeError::Pose { index, s, error } = core else { panic!("{core}") };
    assert_eq!(f.status, sgp_status::SGP_STATUS_SINGULAR_POSE as u32);
    assert_eq!(error.status(), Status::SingularPose);
    assert_eq!((f.index, f.s.to_bits(), f.value.to_bits()), (index as u64, s.to_bits(), error.condition().to_bits()));
    assert!(index > 0 && index < 1000 && f.limb == 0, "{f:?}");

    // Out of stroke: the limb the solver names, and its length.
    let text = std::fs::read_to_string(data_dir().join("tsai2000.toml")).unwrap();
    let stroked = text.replace("[limb]\n", "[limb]\nstroke = [1.0, 2.3]\n");
    let stroked_model = model_from_toml(&stroked);
    let srt = Rt::new(&stroked_model, 1001);
    let f = failed(&srt, &case1, &ok, 1e-3, sgp_result::SGP_RETIME_POSE);
    let core = core_run(
        &parse_platform(&stroked, "s.toml").unwrap(),
        &Path::from_case(Case::new(1).unwrap()),
        &(&ok).into(),
        1001,
        1e-3,
    )
    .unwrap_err();
    let RetimeError::Pose { index, error: sgp_core::SolveError::OutOfStroke { limb, length, .. }, .. } = core else {
        panic!("{core}")
    };
    assert_eq!(f.status, sgp_status::SGP_STATUS_OUT_OF_STROKE as u32);
    assert_eq!((f.index, f.limb, f.value.to_bits()), (index as u64, u32::from(limb), length.to_bits()));

    // A joint limit the path breaks (desk6 with a 0.05 rad universal joint, public case p1).
    let strict = std::fs::read_to_string(data_dir().join("desk6_limits.toml"))
        .unwrap()
        .replace("universal_joint_max = 0.8", "universal_joint_max = 0.05");
    let strict_model = model_from_toml(&strict);
    let grt = Rt::new(&strict_model, 200);
    let p1 = load_trajectory(&data_dir().join("p1.csv")).unwrap();
    let p1_path = PathH::samples(&p1).unwrap();
    let desk_limits: sgp_retime_limits =
        RetimeLimits::of(&load_platform_file(&data_dir().join("desk6_limits.toml")).unwrap()).into();
    let f = failed(&grt, &p1_path, &desk_limits, 1e-3, sgp_result::SGP_RETIME_GEOMETRY);
    let core = core_run(
        &parse_platform(&strict, "j.toml").unwrap(),
        &Path::from_samples(&p1).unwrap(),
        &(&desk_limits).into(),
        200,
        1e-3,
    )
    .unwrap_err();
    assert_eq!(last_error(), core.to_string());
    let RetimeError::Geometry { index, s, kind, limb, value } = core else { panic!("{core}") };
    assert_eq!(kind, LimitKind::UniversalJoint);
    assert_eq!(f.limit, SGP_WARNING_UNIVERSAL_JOINT_LIMIT);
    assert_eq!(
        (f.index, f.s.to_bits(), f.limb, f.value.to_bits()),
        (index as u64, s.to_bits(), u32::from(limb), value.to_bits())
    );
    assert!(last_error().contains("universal_joint_limit on limb"), "{}", last_error());

    // A force limit that gravity alone exceeds (tsai2000 needs about 25 N at rest).
    let weak = sgp_retime_limits { force_min: -5.0, force_max: 5.0, use_speed: false, ..ok };
    let f = failed(&rt, &case1, &weak, 1e-3, sgp_result::SGP_RETIME_INFEASIBLE);
    let core = core_run(&platform, &Path::from_case(Case::new(1).unwrap()), &(&weak).into(), 1001, 1e-3).unwrap_err();
    assert_eq!(last_error(), core.to_string());
    let RetimeError::Infeasible { index, s, .. } = core else { panic!("{core}") };
    assert_eq!((f.index, f.s.to_bits(), f.status, f.limit), (index as u64, s.to_bits(), 0, 0));
    assert_eq!(index, 0);

    // After a failure the workspace keeps no samples; it still retimes.
    let mut count = usize::MAX;
    // SAFETY: a live handle, NULL with capacity 0.
    assert_eq!(unsafe { sgp_retime_samples(rt.0, ptr::null_mut(), 0, &mut count) }, sgp_result::SGP_OK);
    assert_eq!(count, 0);
    let (code, count, _, _) = rt.run(&case1, &ok, 1e-3, 10_000);
    assert_eq!(code, sgp_result::SGP_OK, "{}", last_error());
    assert!(count > 100);
}

fn model_from_toml(text: &str) -> Model {
    let mut m = ptr::null_mut();
    let text = common::c(text);
    // SAFETY: valid strings and out-pointer.
    assert_eq!(
        unsafe { sgp_model_from_toml(text.as_ptr(), ptr::null(), &mut m) },
        sgp_result::SGP_OK,
        "{}",
        last_error()
    );
    Model(m)
}

#[test]
fn null_pointers_are_result_codes() {
    let (model, rt, path, ok) = case_1_handles(100);
    let null = sgp_result::SGP_NULL_ARGUMENT;
    let mut count = 0;
    let mut out = [sgp_retimed_sample::default(); 4];
    // SAFETY (every call below): the pointers are NULL or valid.
    unsafe {
        let mut p = ptr::null_mut();
        assert_eq!(sgp_retime_new(ptr::null(), 10, &mut p), null);
        assert_eq!(sgp_retime_new(model.0, 10, ptr::null_mut()), null);
        let run = |rt, path, limits, out: *mut sgp_retimed_sample, count| {
            sgp_retime_run(rt, path, limits, 1e-3, out, 4, count, ptr::null_mut())
        };
        assert_eq!(run(ptr::null_mut(), path.0, &ok, out.as_mut_ptr(), &mut count), null);
        assert!(last_error().contains("`rt` is NULL"), "{}", last_error());
        assert_eq!(run(rt.0, ptr::null(), &ok, out.as_mut_ptr(), &mut count), null);
        assert!(last_error().contains("`path` is NULL"), "{}", last_error());
        assert_eq!(run(rt.0, path.0, ptr::null(), out.as_mut_ptr(), &mut count), null);
        assert_eq!(run(rt.0, path.0, &ok, out.as_mut_ptr(), ptr::null_mut()), null);
        assert!(last_error().contains("`count` is NULL"), "{}", last_error());
        // A buffer of capacity > 0 at NULL: refused, the timing kept.
        assert_eq!(run(rt.0, path.0, &ok, ptr::null_mut(), &mut count), sgp_result::SGP_BUFFER_TOO_SMALL);
        let n = count;
        assert_eq!(sgp_retime_run(rt.0, path.0, &ok, 1e-3, ptr::null_mut(), n, &mut count, ptr::null_mut()), null);
        assert!(last_error().contains("`out` is NULL"), "{}", last_error());
        assert_eq!(sgp_retime_samples(ptr::null(), out.as_mut_ptr(), 4, &mut count), null);
        assert_eq!(sgp_retime_limits_of(ptr::null(), &mut sgp_retime_limits::default()), null);
        assert_eq!(sgp_retime_limits_of(model.0, ptr::null_mut()), null);
        assert_eq!(sgp_path_from_case(1, ptr::null_mut()), null);
        assert_eq!(sgp_path_from_samples(ptr::null(), 2, &mut ptr::null_mut(), ptr::null_mut()), null);
        assert_eq!(sgp_path_from_waypoints(ptr::null(), 2, &mut ptr::null_mut(), ptr::null_mut()), null);
        assert_eq!(sgp_path_range(ptr::null(), &mut 0.0, &mut 0.0), null);
        let s = [sgp_motion_sample::default(); 2];
        let mut check = std::mem::MaybeUninit::uninit();
        assert_eq!(sgp_retime_check(ptr::null_mut(), s.as_ptr(), 2, &ok, check.as_mut_ptr()), null);
        assert_eq!(sgp_retime_check(rt.0, ptr::null(), 2, &ok, check.as_mut_ptr()), null);
        assert_eq!(sgp_retime_check(rt.0, s.as_ptr(), 2, ptr::null(), check.as_mut_ptr()), null);
        assert_eq!(sgp_retime_check(rt.0, s.as_ptr(), 2, &ok, ptr::null_mut()), null);
        sgp_retime_free(ptr::null_mut());
        sgp_path_free(ptr::null_mut());
    }
}

#[test]
fn check_is_the_cores_check_timing() {
    let model = Model::tsai();
    let platform = Platform::preset("tsai2000").unwrap();
    let rt = Rt::new(&model, 2);
    let samples = Case::new(4).unwrap().samples(201);
    let c: &[sgp_motion_sample] = &samples;
    let mut rws = RetimeWorkspace::new(&platform, 2).unwrap();
    let run = |limits: &sgp_retime_limits| {
        let mut check = std::mem::MaybeUninit::<sgp_timing_check>::uninit();
        // SAFETY: a live handle, `c.len()` samples, valid pointers.
        let code = unsafe { sgp_retime_check(rt.0, c.as_ptr(), c.len(), limits, check.as_mut_ptr()) };
        assert_eq!(code, sgp_result::SGP_OK, "{}", last_error());
        // SAFETY: written on success.
        unsafe { check.assume_init() }
    };
    // Case 4 needs 22.9 N at its own timing: a scale below 1, a first breach.
    let tight = sgp_retime_limits { force_min: -22.0, force_max: 22.0, use_speed: false, ..limits_40_1() };
    let got = run(&tight);
    let want = check_timing(&platform, &mut rws, &samples, &(&tight).into()).unwrap();
    assert_eq!(got.k_max.to_bits(), want.k_max.unwrap().to_bits());
    assert_eq!(got.executable.to_bits(), want.executable.to_bits());
    assert_eq!(got.within, want.within as u64);
    let (index, t, breach) = want.first_breach.unwrap();
    assert!(got.breached);
    assert_eq!((got.breach_index, got.breach_t.to_bits()), (index as u64, t.to_bits()));
    let TimingBreach::Limit(b, value) = breach else { panic!("{breach:?}") };
    let (code, limb) = match b {
        Binding::ForceMax(j) => (sgp_binding::SGP_BINDING_FORCE_MAX, j + 1),
        Binding::ForceMin(j) => (sgp_binding::SGP_BINDING_FORCE_MIN, j + 1),
        other => panic!("{other:?}"),
    };
    assert_eq!((got.breach_binding, got.breach_limb, got.breach_status), (code as u32, u32::from(limb), 0));
    assert_eq!(got.breach_value.to_bits(), value.to_bits());
    assert!(got.k_max < 1.0 && got.executable < 1.0);
    // Loose limits: all of it executable, faster possible.
    let loose = sgp_retime_limits { force_min: -30.0, force_max: 30.0, speed_max: 5.0, ..limits_40_1() };
    let got = run(&loose);
    let want = check_timing(&platform, &mut rws, &samples, &(&loose).into()).unwrap();
    assert!(!got.breached && got.breach_t.is_nan() && got.executable == 1.0 && got.within == 201);
    assert_eq!(got.k_max.to_bits(), want.k_max.unwrap().to_bits());
    // No limit: its code.
    let none = sgp_retime_limits { use_force: false, use_speed: false, ..loose };
    let mut check = std::mem::MaybeUninit::<sgp_timing_check>::uninit();
    // SAFETY: as above.
    let code = unsafe { sgp_retime_check(rt.0, c.as_ptr(), c.len(), &none, check.as_mut_ptr()) };
    assert_eq!(code, sgp_result::SGP_RETIME_NO_LIMITS);
}
