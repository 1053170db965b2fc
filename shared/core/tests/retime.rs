//! `sgp_core::retime`: the affine form of the inverse dynamics along a path
//! (against the solver itself at other speeds and accelerations), the
//! timing's output within the limits (solved again by the substructure and
//! the dense routes), bang-bang structure, convergence in the grid, the
//! motion's own consistency (x' and x'' the derivatives of x), the uniform
//! time scale of `--check`, and every way a path can be infeasible.

mod common;

use common::{data_dir, platform, trajectory};
use sgp_core::path::Path;
use sgp_core::platform_file::parse_platform;
use sgp_core::retime::{
    check_timing, coefficients, parameterize, retime, Binding, RetimeError, RetimeLimits, RetimeWorkspace,
    RetimedSample, TimingBreach, ACTIVE,
};
use sgp_core::{dense, substructure, Case, Platform, Sample, Status, Workspace};

/// tsai2000: 40 N and 1 m/s (case 6 needs 25.5 N at rest, more with 0.8 kg); desk6 with its own `[limits]` table.
fn tsai_limits() -> RetimeLimits {
    RetimeLimits { force: Some([-40.0, 40.0]), speed: Some(1.0) }
}

fn desk6_limits() -> RetimeLimits {
    RetimeLimits::of(&platform("desk6_limits"))
}

fn run(model: &Platform, path: &Path, limits: &RetimeLimits, grid: usize) -> (Vec<RetimedSample>, f64, usize) {
    let mut rws = RetimeWorkspace::new(model, grid).unwrap();
    let mut out = Vec::new();
    let report = retime(model, &mut rws, path, limits, 1e-3, &mut out).unwrap();
    (out, report.duration, report.rounds)
}

/// Every output sample, solved again by both routes, within the limits x (1 + 1e-6).
fn assert_within(model: &Platform, out: &[RetimedSample], limits: &RetimeLimits, what: &str) {
    let mut ws = Workspace::new(model);
    let mut dws = dense::DenseWorkspace::new(model);
    let mut peak: f64 = 0.0;
    for r in out {
        substructure::solve(model, &mut ws, &r.sample).unwrap_or_else(|e| panic!("{what} t = {}: {e}", r.sample.t));
        let sol = *ws.solution();
        assert_eq!(sol.tau, r.tau, "{what}: the check's window solve is the single solve");
        dense::solve(model, &mut dws, &r.sample).unwrap();
        for j in 0..6 {
            let d = dws.solution().tau[j];
            assert!((d - sol.tau[j]).abs() <= 1e-9 * (1.0 + d.abs()), "{what}: dense {d} vs {}", sol.tau[j]);
            if let Some([lo, hi]) = limits.force {
                let tol = 1e-6 * lo.abs().max(hi.abs());
                assert!(
                    sol.tau[j] <= hi + tol && sol.tau[j] >= lo - tol,
                    "{what} t = {}: tau{} = {}",
                    r.sample.t,
                    j + 1,
                    sol.tau[j]
                );
                // Within them exactly, as the limit checks count.
                assert!((lo..=hi).contains(&sol.tau[j]), "{what}: tau{} = {} outside [{lo}, {hi}]", j + 1, sol.tau[j]);
            }
            if let Some(v) = limits.speed {
                assert!(sol.d_dot[j].abs() <= v * (1.0 + 1e-6), "{what}: d{}' = {}", j + 1, sol.d_dot[j]);
                assert!(sol.d_dot[j].abs() <= v, "{what}: d{}' = {} > {v}", j + 1, sol.d_dot[j]);
            }
            peak = peak.max(sol.tau[j].abs());
        }
    }
    assert!(peak > 0.0);
}

#[test]
fn the_inverse_dynamics_is_affine_in_the_path_acceleration_and_the_squared_path_speed() {
    for (model, path) in [
        (Platform::preset("tsai2000").unwrap(), Path::from_case(Case::new(7).unwrap())),
        (platform("desk6"), Path::from_samples(&trajectory("p1")).unwrap()),
    ] {
        let mut rws = RetimeWorkspace::new(&model, 101).unwrap();
        coefficients(&model, &mut rws, &path).unwrap();
        let mut ws = Workspace::new(&model);
        let mut worst: f64 = 0.0;
        for (i, &s) in rws.s().iter().enumerate() {
            let (a, b, c, ds) = rws.coefficients_at(i);
            let p = path.eval(s);
            for (v, acc) in [(0.7, -2.3), (2.1, 0.4), (0.0, 3.0), (1.3, 0.0)] {
                let sample = Sample {
                    t: s,
                    x: p.x,
                    xd: std::array::from_fn(|k| p.xs[k] * v),
                    xdd: std::array::from_fn(|k| p.xs[k] * acc + p.xss[k] * v * v),
                };
                substructure::solve(&model, &mut ws, &sample).unwrap();
                let sol = ws.solution();
                for j in 0..6 {
                    let affine = a[j] * acc + b[j] * v * v + c[j];
                    let scale = 1.0 + a[j].abs() * acc.abs() + b[j].abs() * v * v + c[j].abs();
                    worst = worst.max((sol.tau[j] - affine).abs() / scale);
                    assert!((sol.d_dot[j] - ds[j] * v).abs() <= 1e-14 * (1.0 + ds[j].abs() * v));
                }
            }
        }
        assert!(worst < 1e-13, "{}: worst relative error of the affine form {worst:e}", model.name());
    }
}

#[test]
fn retimed_cases_stay_within_the_limits_with_and_without_payload() {
    let base = Platform::preset("tsai2000").unwrap();
    for payload in [0.0, 0.8] {
        let model = base.with_payload(payload).unwrap();
        for case in Case::all() {
            let path = Path::from_case(case);
            let (out, duration, rounds) = run(&model, &path, &tsai_limits(), 1000);
            eprintln!("tsai2000 + {payload} kg, case {}: {duration:.6} s, {rounds} rounds", case.number());
            assert_within(&model, &out, &tsai_limits(), &format!("case {} + {payload} kg", case.number()));
        }
    }
    let desk = platform("desk6_limits");
    for payload in [0.0, 1.5] {
        let model = desk.with_payload(payload).unwrap();
        for name in ["p1", "p2"] {
            let path = Path::from_samples(&trajectory(name)).unwrap();
            let (out, duration, rounds) = run(&model, &path, &desk6_limits(), 1000);
            eprintln!("desk6 + {payload} kg, {name}: {duration:.6} s, {rounds} rounds");
            assert_within(&model, &out, &desk6_limits(), &format!("{name} + {payload} kg"));
        }
    }
}

#[test]
fn the_timing_is_bang_bang_one_constraint_active_at_every_interval_but_the_switches() {
    let model = Platform::preset("tsai2000").unwrap();
    for (limits, case) in [(tsai_limits(), 1), (RetimeLimits { force: Some([-25.0, 25.0]), speed: None }, 4)] {
        let path = Path::from_case(Case::new(case).unwrap());
        let mut rws = RetimeWorkspace::new(&model, 1000).unwrap();
        coefficients(&model, &mut rws, &path).unwrap();
        parameterize(&mut rws, &limits).unwrap();
        let b = rws.binding();
        let free: Vec<usize> = (0..b.len()).filter(|&i| b[i] == Binding::None).collect();
        // A switch: accelerating (s'' > 0) on one side, decelerating on the other.
        let u = rws.u();
        let switches = (1..u.len()).filter(|&i| (u[i - 1] > 0.0) != (u[i] > 0.0)).count();
        eprintln!("case {case}: {} intervals, {} with no active constraint, {switches} switches", b.len(), free.len());
        for &i in &free {
            let near_switch = (i.saturating_sub(2)..(i + 3).min(u.len() - 1)).any(|k| (u[k] > 0.0) != (u[k + 1] > 0.0));
            assert!(near_switch, "case {case}: interval {i} (s = {}) has no constraint within {ACTIVE}", rws.s()[i]);
        }
        assert!(
            free.len() <= 3 * switches.max(1),
            "case {case}: {} free intervals for {switches} switches",
            free.len()
        );
    }
}

#[test]
fn the_duration_converges_as_the_grid_refines() {
    let model = Platform::preset("tsai2000").unwrap();
    let path = Path::from_case(Case::new(1).unwrap());
    let mut durations = Vec::new();
    for grid in [100, 200, 500, 1000, 2000] {
        let mut rws = RetimeWorkspace::new(&model, grid).unwrap();
        coefficients(&model, &mut rws, &path).unwrap();
        parameterize(&mut rws, &tsai_limits()).unwrap();
        durations.push((grid, rws.duration()));
    }
    eprintln!("durations by grid: {durations:?}");
    let last = durations.last().unwrap().1;
    let errors: Vec<f64> = durations.iter().map(|(_, d)| (d - last).abs() / last).collect();
    // Each refinement closer to the finest grid's, and within 0.1 % from 500 points on.
    for k in 1..errors.len() - 1 {
        assert!(errors[k] < errors[k - 1], "{durations:?}");
    }
    assert!(errors[2] < 1e-3, "{durations:?}");
}

#[test]
fn the_retimed_motion_is_consistent_its_rates_are_the_derivatives_of_its_pose() {
    let model = platform("desk6");
    let path = Path::from_samples(&trajectory("p1")).unwrap();
    let mut rws = RetimeWorkspace::new(&model, 1000).unwrap();
    let mut out = Vec::new();
    let duration = retime(&model, &mut rws, &path, &desk6_limits(), 1e-3, &mut out).unwrap().duration;
    // Starts and ends at rest at the path's ends.
    let (first, last) = (out[0].sample, out[out.len() - 1].sample);
    assert_eq!(first.x, path.eval(path.start()).x);
    assert_eq!(first.xd, [0.0; 6]);
    assert_eq!(last.x, path.eval(path.end()).x);
    assert_eq!(last.xd, [0.0; 6]);
    assert!(last.t >= duration && last.t < duration + 1e-3 + 1e-12);
    assert_eq!(rws.t().len(), 1000);
    // x' and x'' are the derivatives of x and x' (central differences of
    // h = 1e-6 s at 3,000 instants; x'' jumps at the grid's times, so
    // instants within h of one are not differenced for x'').
    let (h, mut worst_v, mut worst_a, mut differenced) = (1e-6, 0.0f64, 0.0f64, 0);
    let (mut vmax, mut amax) = (0.0f64, 0.0f64);
    for k in 0..3000 {
        let t = duration * (k as f64 + 0.5) / 3000.0;
        let (c, _) = rws.sample_at(&path, t);
        let ((m, _), (p, _)) = (rws.sample_at(&path, t - h), rws.sample_at(&path, t + h));
        let jump = rws.t().iter().any(|&ti| (ti - t).abs() <= h);
        for j in 0..6 {
            worst_v = worst_v.max(((p.x[j] - m.x[j]) / (2.0 * h) - c.xd[j]).abs());
            vmax = vmax.max(c.xd[j].abs());
            amax = amax.max(c.xdd[j].abs());
            if !jump {
                worst_a = worst_a.max(((p.xd[j] - m.xd[j]) / (2.0 * h) - c.xdd[j]).abs());
            }
        }
        differenced += !jump as usize;
    }
    eprintln!("x': {worst_v:e} of {vmax}; x'': {worst_a:e} of {amax} ({differenced} instants)");
    assert!(worst_v < 1e-6 * vmax, "x' vs differences of x: {worst_v:e} (peak |x'| {vmax})");
    assert!(worst_a < 1e-5 * amax, "x'' vs differences of x': {worst_a:e} (peak |x''| {amax})");
    assert!(differenced > 2500);
}

#[test]
fn check_finds_the_largest_uniform_time_scale_and_the_executable_share() {
    let model = Platform::preset("tsai2000").unwrap();
    let case = Case::new(4).unwrap();
    let samples = case.samples(201);
    let limits = RetimeLimits { force: Some([-22.0, 22.0]), speed: None };
    let mut rws = RetimeWorkspace::new(&model, 2).unwrap();
    let check = check_timing(&model, &mut rws, &samples, &limits).unwrap();
    let k = check.k_max.unwrap();
    // Case 4 needs 22.9 N at its own timing: slower than it is.
    assert!(k < 1.0 && k > 0.5, "{k}");
    assert!(check.executable < 1.0 && check.first_breach.is_some());
    let (index, t, breach) = check.first_breach.unwrap();
    assert!(matches!(breach, TimingBreach::Limit(Binding::ForceMax(_) | Binding::ForceMin(_), _)));
    assert_eq!(t, samples[index].t);
    assert!(check.within < samples.len());
    // The case played at scale k: t -> t / k, x' * k, x'' * k^2: the peak force is the limit.
    let mut ws = Workspace::new(&model);
    let mut peak: f64 = 0.0;
    for s in &samples {
        let scaled = Sample { t: s.t / k, x: s.x, xd: s.xd.map(|v| v * k), xdd: s.xdd.map(|v| v * k * k) };
        substructure::solve(&model, &mut ws, &scaled).unwrap();
        peak = ws.solution().tau.iter().fold(peak, |m, t| m.max(t.abs()));
    }
    assert!((peak - 22.0).abs() < 1e-9, "peak at k = {k}: {peak}");
    // A looser limit: the whole path executable, a scale above 1.
    let loose = RetimeLimits { force: Some([-30.0, 30.0]), speed: Some(5.0) };
    let check = check_timing(&model, &mut rws, &samples, &loose).unwrap();
    assert_eq!(check.executable, 1.0);
    assert!(check.first_breach.is_none() && check.within == samples.len());
    assert!(check.k_max.unwrap() > 1.0);
}

/// A speed limit bounds |d_i'|: a limb retracting too fast breaks it as one
/// extending too fast does. The case is checked as it is and played
/// backwards (t -> T - t, x' -> -x', x'' unchanged: the same forces, every
/// d_i' of the other sign), against the counts taken from the solver's own
/// limb rates.
#[test]
fn the_speed_check_takes_a_limb_retracting_too_fast_as_one_extending_too_fast() {
    let model = Platform::preset("tsai2000").unwrap();
    let forward = Case::new(4).unwrap().samples(201);
    let end = forward.last().unwrap().t;
    let backward: Vec<Sample> =
        forward.iter().rev().map(|s| Sample { t: end - s.t, x: s.x, xd: s.xd.map(|v| -v), xdd: s.xdd }).collect();
    let mut ws = Workspace::new(&model);
    let rates = |samples: &[Sample], ws: &mut Workspace| -> Vec<[f64; 6]> {
        samples
            .iter()
            .map(|s| {
                substructure::solve(&model, ws, s).unwrap();
                ws.solution().d_dot
            })
            .collect()
    };
    let fast = rates(&forward, &mut ws).iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    let limits = RetimeLimits { force: None, speed: Some(0.6 * fast) };
    let v = 0.6 * fast;
    let mut rws = RetimeWorkspace::new(&model, 2).unwrap();
    let mut retracting = 0;
    for (what, samples) in [("forward", &forward), ("backward", &backward)] {
        let d_dot = rates(samples, &mut ws);
        let check = check_timing(&model, &mut rws, samples, &limits).unwrap();
        let breaking = |d: &[f64; 6]| d.iter().position(|x| x.abs() > v);
        let within = d_dot.iter().filter(|d| breaking(d).is_none()).count();
        assert_eq!(check.within, within, "{what}: samples within the speed limit");
        assert!(within < samples.len() && within > 0, "{what}: {within} of {}", samples.len());
        let first = d_dot.iter().position(|d| breaking(d).is_some()).unwrap();
        let limb = breaking(&d_dot[first]).unwrap();
        let (index, t, breach) = check.first_breach.unwrap();
        assert_eq!((index, t), (first, samples[first].t), "{what}: the first breach");
        assert_eq!(breach, TimingBreach::Limit(Binding::Speed(limb as u8), d_dot[first][limb]), "{what}");
        retracting += d_dot.iter().flatten().filter(|x| **x < -v).count();
        // The largest uniform scale brings the fastest limb to the limit.
        close_to(check.k_max.unwrap(), 0.6, what);
    }
    assert!(retracting > 0, "no limb retracts faster than the limit: the test misses its case");
}

fn close_to(a: f64, b: f64, what: &str) {
    assert!((a - b).abs() <= 1e-12, "{what}: {a} against {b}");
}

/// The report's peaks are of magnitudes: on a path that only lowers the
/// platform every limb shortens, and the peak speed is the largest |d_i'|
/// of the output samples (the peak force likewise of |tau_i|).
#[test]
fn the_reports_peaks_are_magnitudes_on_a_path_where_every_limb_shortens() {
    let model = Platform::preset("tsai2000").unwrap();
    let w = |t: f64, z: f64| (t, [-1.5, 0.0, z, 0.0, 0.0, 0.0]);
    let path = Path::from_waypoints(&[w(0.0, 1.3), w(1.0, 0.9)]).unwrap();
    let mut rws = RetimeWorkspace::new(&model, 201).unwrap();
    let mut out = Vec::new();
    let report = retime(&model, &mut rws, &path, &tsai_limits(), 1e-3, &mut out).unwrap();
    let rates = out.iter().flat_map(|r| r.d_dot);
    assert!(rates.clone().all(|v| v <= 0.0), "a limb extends on the way down");
    assert_eq!(report.peak_speed, rates.fold(0.0f64, |m, v| m.max(v.abs())));
    assert!(report.peak_speed > 0.0);
    assert_eq!(report.peak_force, out.iter().flat_map(|r| r.tau).fold(0.0f64, |m, v| m.max(v.abs())));
}

#[test]
fn a_path_through_a_pose_no_timing_can_serve_is_named() {
    let model = Platform::preset("tsai2000").unwrap();
    // tsai2000 is singular at z = 0.4 m: a straight line from z = 0.3 to 0.5.
    let w = |t: f64, z: f64| (t, [0.0, 0.0, z, 0.0, 0.0, 0.0]);
    let path = Path::from_waypoints(&[w(0.0, 0.3), w(1.0, 0.5)]).unwrap();
    let mut rws = RetimeWorkspace::new(&model, 1001).unwrap();
    let mut out = Vec::new();
    let e = retime(&model, &mut rws, &path, &tsai_limits(), 1e-3, &mut out).unwrap_err();
    match e {
        RetimeError::Pose { index, error, .. } => {
            assert_eq!(error.status(), Status::SingularPose);
            assert!(index > 0 && index < 1000, "{index}");
        }
        other => panic!("expected a singular pose, got {other}"),
    }
    assert!(out.is_empty());
    // Out of stroke: the same platform with a stroke that the path leaves.
    let text = std::fs::read_to_string(data_dir().join("tsai2000.toml")).unwrap();
    let stroked = parse_platform(&text.replace("[limb]\n", "[limb]\nstroke = [1.0, 2.3]\n"), "s.toml").unwrap();
    let path = Path::from_case(Case::new(1).unwrap());
    let e = retime(&stroked, &mut rws, &path, &tsai_limits(), 1e-3, &mut out).unwrap_err();
    assert!(matches!(e, RetimeError::Pose { error, .. } if error.status() == Status::OutOfStroke), "{e}");
    // A joint limit the path breaks.
    let bent = platform("desk6_limits");
    let path = Path::from_samples(&trajectory("p1")).unwrap();
    let mut rws = RetimeWorkspace::new(&bent, 200).unwrap();
    let strict = parse_platform(
        &std::fs::read_to_string(data_dir().join("desk6_limits.toml"))
            .unwrap()
            .replace("universal_joint_max = 0.8", "universal_joint_max = 0.05"),
        "j.toml",
    )
    .unwrap();
    let e = retime(&strict, &mut rws, &path, &desk6_limits(), 1e-3, &mut out).unwrap_err();
    assert!(matches!(e, RetimeError::Geometry { kind: sgp_core::limits::LimitKind::UniversalJoint, .. }), "{e}");
}

#[test]
fn a_force_limit_that_gravity_alone_exceeds_is_infeasible_at_the_first_point() {
    let model = Platform::preset("tsai2000").unwrap();
    let path = Path::from_case(Case::new(1).unwrap());
    let mut rws = RetimeWorkspace::new(&model, 500).unwrap();
    coefficients(&model, &mut rws, &path).unwrap();
    // The static forces along the path.
    let statics = (0..500)
        .map(|i| rws.coefficients_at(i).2.iter().fold(0.0f64, |m, c| m.max(c.abs())))
        .fold(f64::INFINITY, f64::min);
    let limits = RetimeLimits { force: Some([-0.5 * statics, 0.5 * statics]), speed: None };
    let e = parameterize(&mut rws, &limits).unwrap_err();
    assert!(matches!(e, RetimeError::Infeasible { index: 0, .. }), "{e}");
}

#[test]
fn limits_and_grids_are_validated() {
    let model = Platform::preset("tsai2000").unwrap();
    assert_eq!(RetimeWorkspace::new(&model, 1).unwrap_err(), RetimeError::GridTooSmall(1));
    let mut rws = RetimeWorkspace::new(&model, 10).unwrap();
    let path = Path::from_case(Case::new(1).unwrap());
    let mut out = Vec::new();
    for (limits, want) in [
        (RetimeLimits::default(), RetimeError::NoLimits),
        (
            RetimeLimits { force: Some([5.0, 5.0]), speed: None },
            RetimeError::BadLimit { name: "force", value: [5.0, 5.0] },
        ),
        (RetimeLimits { force: None, speed: Some(-1.0) }, RetimeError::BadLimit { name: "speed", value: [-1.0, -1.0] }),
    ] {
        assert_eq!(retime(&model, &mut rws, &path, &limits, 1e-3, &mut out).unwrap_err(), want);
    }
    assert_eq!(
        retime(&model, &mut rws, &path, &tsai_limits(), 0.0, &mut out).unwrap_err(),
        RetimeError::BadPeriod(0.0)
    );
}

#[test]
fn a_grid_too_coarse_for_the_path_is_said_so_not_called_infeasible() {
    let model = Platform::preset("tsai2000").unwrap();
    let path = Path::from_case(Case::new(1).unwrap());
    for grid in [4, 10, 50] {
        let mut rws = RetimeWorkspace::new(&model, grid).unwrap();
        coefficients(&model, &mut rws, &path).unwrap();
        parameterize(&mut rws, &tsai_limits()).unwrap();
        let mut out = Vec::new();
        let e = retime(&model, &mut rws, &path, &tsai_limits(), 1e-3, &mut out).unwrap_err();
        assert!(matches!(e, RetimeError::NotVerified { excess } if excess > 0.0), "grid {grid}: {e}");
        assert!(out.is_empty());
    }
}
