//! Forward kinematics: the reference limb lengths (and rates) of every
//! `*_kin.csv` give back the trajectory beside it, warm and cold; random poses
//! round-trip through inverse then forward kinematics; the Jacobian matches
//! finite differences of the inverse kinematics; every status has a trigger;
//! garbage gets a status; nothing allocates.

mod common;

use std::cell::Cell;

use common::{allocations, assert_allocations_are_counted, data_dir, home, platform, reach, table};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use sgp_core::alloc_count::CountingAllocator;
use sgp_core::forward_kinematics::{
    default_guess, forward_kinematics, FkError, FkField, FkWorkspace, Guess, LimbInput, FK_TOLERANCE,
};
use sgp_core::kinematics::inverse_kinematics;
use sgp_core::status::SolveError;
use sgp_core::trajectory::load_trajectory;
use sgp_core::{Platform, Sample, Workspace};

/// sgp's counting allocator: `common::allocations()` counts this thread's.
#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

/// The limb inputs of a `*_kin.csv` (columns d1..d6, dot_d1.., ddot_d1..).
fn limb_inputs(case: &str) -> Vec<LimbInput> {
    let (header, rows) = table(&format!("{case}_kin.csv"));
    let col = |name: String| header.iter().position(|h| *h == name).unwrap();
    let (d, dd, ddd): (Vec<_>, Vec<_>, Vec<_>) = (
        (1..=6).map(|i| col(format!("d{i}"))).collect(),
        (1..=6).map(|i| col(format!("dot_d{i}"))).collect(),
        (1..=6).map(|i| col(format!("ddot_d{i}"))).collect(),
    );
    rows.iter()
        .map(|r| LimbInput {
            d: std::array::from_fn(|i| r[d[i]]),
            d_dot: std::array::from_fn(|i| r[dd[i]]),
            d_ddot: std::array::from_fn(|i| r[ddd[i]]),
        })
        .collect()
}

/// Worst relative error over the six columns of a rate: per column
/// max |got - want| / max |want|, the scale floored at 1e-3 of the largest
/// column's (a column that stays zero is compared with the others' size).
fn worst_relative(got: &[[f64; 6]], want: &[[f64; 6]]) -> f64 {
    let col_max: Vec<f64> = (0..6).map(|k| want.iter().map(|w| w[k].abs()).fold(0.0, f64::max)).collect();
    let all = col_max.iter().copied().fold(1e-300, f64::max);
    (0..6)
        .map(|k| {
            let err = got.iter().zip(want).map(|(g, w)| (g[k] - w[k]).abs()).fold(0.0, f64::max);
            err / col_max[k].max(1e-3 * all)
        })
        .fold(0.0, f64::max)
}

#[test]
fn reference_lengths_give_back_the_trajectory_warm_and_cold() {
    for (case, plat) in common::CASES {
        let model = platform(plat);
        let samples = load_trajectory(&data_dir().join(format!("{case}.csv"))).unwrap();
        let inputs = limb_inputs(case);
        assert_eq!(samples.len(), inputs.len());
        for warm in [true, false] {
            let mut fws = FkWorkspace::new(&model);
            let (mut xs, mut xds, mut xdds) = (vec![], vec![], vec![]);
            let (mut pose_err, mut most_iterations) = (0.0f64, 0);
            for (s, input) in samples.iter().zip(&inputs) {
                let guess = if warm { Guess::Previous } else { Guess::Default };
                forward_kinematics(&model, &mut fws, input, guess).unwrap_or_else(|e| panic!("{case} t={}: {e}", s.t));
                let sol = fws.solution();
                assert!(sol.residual <= FK_TOLERANCE);
                most_iterations = most_iterations.max(sol.iterations);
                for k in 0..6 {
                    pose_err = pose_err.max((sol.x[k] - s.x[k]).abs());
                }
                xs.push(sol.x);
                xds.push(sol.xd);
                xdds.push(sol.xdd);
            }
            let want_xd: Vec<_> = samples.iter().map(|s| s.xd).collect();
            let want_xdd: Vec<_> = samples.iter().map(|s| s.xdd).collect();
            let (e1, e2) = (worst_relative(&xds, &want_xd), worst_relative(&xdds, &want_xdd));
            println!(
                "{case} {}: pose {pose_err:.1e} m|rad, x' {e1:.1e}, x'' {e2:.1e} relative, at most {most_iterations} steps",
                if warm { "warm" } else { "cold" }
            );
            assert!(pose_err <= 1e-10, "{case}: pose error {pose_err:e}");
            assert!(e1 <= 1e-9, "{case}: x' relative error {e1:e}");
            assert!(e2 <= 1e-9, "{case}: x'' relative error {e2:e}");
        }
    }
}

/// The lengths of pose x, straight from the geometry (no inverse-kinematics
/// checks, so that a pose the inverse kinematics refuses has lengths too).
fn lengths(model: &Platform, x: &[f64; 6]) -> [f64; 6] {
    let rot = sgp_core::rotation::rpy_matrix(&nalgebra::Vector3::new(x[3], x[4], x[5]));
    let p = nalgebra::Vector3::new(x[0], x[1], x[2]);
    std::array::from_fn(|i| (p + rot * model.platform_joint(i) - model.base_joint(i)).norm())
}

#[test]
fn jacobian_matches_finite_differences_of_the_inverse_kinematics() {
    for (plat, x) in
        [("tsai2000", [-1.4, 0.1, 0.95, 0.2, -0.15, 0.3]), ("desk6", [0.01, -0.005, 0.21, 0.1, 0.08, -0.15])]
    {
        let model = platform(plat);
        let mut fws = FkWorkspace::new(&model);
        forward_kinematics(&model, &mut fws, &LimbInput::lengths(lengths(&model, &x)), Guess::Default).unwrap();
        let h = 1e-6;
        for k in 0..6 {
            let (mut xp, mut xm) = (x, x);
            xp[k] += h;
            xm[k] -= h;
            let (dp, dm) = (lengths(&model, &xp), lengths(&model, &xm));
            // J~ = J S: the angle columns are scaled by the platform radius.
            let scale = if k < 3 { 1.0 } else { 1.0 / model.radius() };
            for i in 0..6 {
                let fd = (dp[i] - dm[i]) / (2.0 * h) * scale;
                let got = fws.jacobian[i][k];
                assert!((got - fd).abs() <= 1e-8, "{plat}: J[{i}][{k}] = {got} vs {fd}");
            }
        }
    }
}

/// A random pose in the box home +- reach, and random rates: x' up to
/// 2 reach/s, x'' up to 10 reach/s^2.
fn state(plat: &'static str) -> impl Strategy<Value = Sample> {
    let (h, r) = (home(plat), reach(plat));
    (
        proptest::array::uniform6(-1.0..1.0f64),
        proptest::array::uniform6(-2.0..2.0f64),
        proptest::array::uniform6(-10.0..10.0f64),
    )
        .prop_map(move |(a, b, c)| Sample {
            t: 0.0,
            x: std::array::from_fn(|k| h[k] + a[k] * r[k]),
            xd: std::array::from_fn(|k| b[k] * r[k]),
            xdd: std::array::from_fn(|k| c[k] * r[k]),
        })
}

#[test]
fn random_poses_round_trip_through_inverse_then_forward_kinematics() {
    for plat in ["tsai2000", "desk6"] {
        let model = platform(plat);
        // The runner takes a `Fn`: the workspaces and counts in cells.
        let ws = std::cell::RefCell::new(Workspace::new(&model));
        let fws = std::cell::RefCell::new(FkWorkspace::new(&model));
        let (cases, reachable, other) = (Cell::new(0u32), Cell::new(0u32), Cell::new(0u32));
        let other_near = Cell::new(0u32);
        let (singular, singular_on_way) = (Cell::new(0u32), Cell::new(0u32));
        let worst_condition = Cell::new(0.0f64);
        let mut runner = TestRunner::new(Config { cases: 2000, ..Config::default() });
        runner
            .run(&state(plat), |s| {
                cases.set(cases.get() + 1);
                let mut ws = ws.borrow_mut();
                let mut fws = fws.borrow_mut();
                if inverse_kinematics(&model, &mut ws, &s).is_err() {
                    return Ok(());
                }
                reachable.set(reachable.get() + 1);
                let l = &ws.limbs;
                let input = LimbInput { d: l.d, d_dot: l.q_dot.z, d_ddot: l.q_ddot.z };
                // The pose's own condition, from the pose itself as the guess
                // (no step taken): a singular pose is rightly refused.
                let condition = match forward_kinematics(&model, &mut fws, &input, Guess::Pose(s.x)) {
                    Ok(()) => fws.solution().condition,
                    Err(FkError::SingularJacobian { iterations: 0, .. }) => {
                        singular.set(singular.get() + 1);
                        return Ok(());
                    }
                    Err(e) => return Err(TestCaseError::fail(format!("{s:?} from itself: {e}"))),
                };
                // From a guess 1 % of the reach off: the pose itself. From the
                // default (cold): the pose, or another pose of the same lengths
                // (counted: there may be several assembly modes above the base).
                let near = std::array::from_fn(|k| s.x[k] + 0.01 * reach(plat)[k]);
                for guess in [Guess::Pose(near), Guess::Default] {
                    match forward_kinematics(&model, &mut fws, &input, guess) {
                        Ok(()) => {}
                        // Next to a singular pose an iterate on the way may
                        // be past the threshold: refused, and counted.
                        Err(FkError::SingularJacobian { .. }) if condition > 1e4 => {
                            singular_on_way.set(singular_on_way.get() + 1);
                            continue;
                        }
                        Err(e) => {
                            return Err(TestCaseError::fail(format!("{s:?} {guess:?} (condition {condition:.0}): {e}")))
                        }
                    }
                    let sol = fws.solution();
                    if (0..6).any(|k| (sol.x[k] - s.x[k]).abs() > 1e-10) {
                        // Another pose with the same lengths: a genuine root;
                        // from the near guess only next to a singular pose
                        // (where two roots lie closer than the guess's offset).
                        let got = lengths(&model, &sol.x);
                        prop_assert!((0..6).all(|i| (got[i] - input.d[i]).abs() <= 2.0 * FK_TOLERANCE));
                        if guess == Guess::Default {
                            other.set(other.get() + 1);
                        } else {
                            prop_assert!(sol.condition > 1e3, "near guess: {:?} for {:?}", sol.x, s.x);
                            other_near.set(other_near.get() + 1);
                        }
                        continue;
                    }
                    // Rates relative to the largest component (m and rad
                    // compared as the platforms are about 0.1-1 m across);
                    // x'' also to |x'|^2, its velocity-product part.
                    let inf = |v: &[f64; 6]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
                    let sx = inf(&s.xd).max(1e-3);
                    let sxx = inf(&s.xdd).max(sx * sx);
                    // The rates are known to ~eps cond^2 (x'' goes through J
                    // twice): 1e-9 up to cond 100, looser near singular poses.
                    let tol = 1e-9f64.max(1e-13 * sol.condition * sol.condition);
                    worst_condition.set(worst_condition.get().max(sol.condition));
                    for k in 0..6 {
                        prop_assert!((sol.x[k] - s.x[k]).abs() <= 1e-10, "x[{k}]: {:?} vs {:?}", sol.x, s.x);
                        prop_assert!((sol.xd[k] - s.xd[k]).abs() <= tol * sx, "xd[{k}]: {:?} vs {:?}", sol.xd, s.xd);
                        prop_assert!((sol.xdd[k] - s.xdd[k]).abs() <= tol * sxx, "xdd[{k}]: {:?}", sol.xdd);
                    }
                }
                Ok(())
            })
            .unwrap();
        let (cases, reachable, other, other_near) = (cases.get(), reachable.get(), other.get(), other_near.get());
        let (singular, singular_on_way) = (singular.get(), singular_on_way.get());
        println!(
            "{plat}: {reachable} of {cases} random poses reachable, {singular} of them singular; another pose of \
             the same lengths found by {other} cold starts and {other_near} near guesses; {singular_on_way} \
             starts met a singular iterate; worst condition {:.0}",
            worst_condition.get()
        );
        // Singular poses, and starts that meet one on the way, are rare.
        assert!(singular * 100 <= reachable, "{plat}: {singular} of {reachable} poses singular");
        assert!(singular_on_way * 100 <= reachable, "{plat}: {singular_on_way} starts met a singular iterate");
        // Cold starts find the pose itself nearly always, near guesses all but always.
        assert!(other * 20 <= reachable, "{plat}: {other} of {reachable} cold starts found another pose");
        assert!(other_near * 200 <= reachable, "{plat}: {other_near} of {reachable} near guesses found another pose");
        // The generator's poses are mostly reachable (the test tests something).
        assert!(reachable * 10 >= cases * 9, "{plat}: only {reachable} of {cases} reachable");
    }
}

/// A random pose that CI met (tsai2000, condition 1.5e6 > MAX_CONDITION):
/// refused as singular from itself, from a guess 1 % of the reach off and
/// from the default, and the workspace still works afterwards.
#[test]
fn a_singular_pose_is_refused_from_every_start() {
    let model = platform("tsai2000");
    let x = [
        -1.6627441217462002,
        0.08729540005810596,
        0.7928705886073801,
        0.23061961297167743,
        0.28241781889388706,
        0.12658836913609547,
    ];
    let input = LimbInput::lengths(lengths(&model, &x));
    let near = std::array::from_fn(|k| x[k] + 0.01 * reach("tsai2000")[k]);
    for guess in [Guess::Pose(x), Guess::Pose(near), Guess::Default] {
        match expect_err(&model, &input, guess) {
            FkError::SingularJacobian { condition, iterations } => {
                assert!(condition > 1e6, "{guess:?}: condition {condition}");
                assert_eq!(iterations == 0, guess == Guess::Pose(x), "{guess:?}: {iterations} steps");
            }
            e => panic!("{guess:?}: {e}"),
        }
    }
}

/// Runs one call and returns its error, after checking that the workspace
/// still works for a good sample afterwards.
fn expect_err(model: &Platform, input: &LimbInput, guess: Guess) -> FkError {
    let mut fws = FkWorkspace::new(model);
    let e = forward_kinematics(model, &mut fws, input, guess).expect_err("accepted");
    let x = if model.name() == "desk6" { home("desk6") } else { home("tsai2000") };
    forward_kinematics(model, &mut fws, &LimbInput::lengths(lengths(model, &x)), Guess::Previous).unwrap();
    e
}

#[test]
fn every_status_has_a_trigger() {
    let model = platform("tsai2000");
    let good = LimbInput::lengths(lengths(&model, &home("tsai2000")));

    let mut bad = good;
    bad.d[2] = f64::NAN;
    let e = expect_err(&model, &bad, Guess::Default);
    assert_eq!(e, FkError::NonFiniteInput { field: FkField::D(2) });
    assert_eq!(e.to_string(), "input d[2] is not finite");
    let mut bad = good;
    bad.d_dot[4] = f64::INFINITY;
    assert_eq!(expect_err(&model, &bad, Guess::Default), FkError::NonFiniteInput { field: FkField::DDot(4) });
    let mut bad = good;
    bad.d_ddot[0] = f64::NEG_INFINITY;
    assert_eq!(expect_err(&model, &bad, Guess::Default), FkError::NonFiniteInput { field: FkField::DDdot(0) });
    let mut g = home("tsai2000");
    g[5] = f64::NAN;
    assert_eq!(expect_err(&model, &good, Guess::Pose(g)), FkError::NonFiniteInput { field: FkField::Guess(5) });

    for length in [0.0, -0.0, -1.5, 1e-10] {
        let mut bad = good;
        bad.d[3] = length;
        assert!(matches!(
            expect_err(&model, &bad, Guess::Default),
            FkError::Pose(SolveError::LimbTooShort { limb: 4, .. })
        ));
    }

    let mut spec = model.spec();
    spec.stroke = Some([0.8, 2.0]);
    let stroked = Platform::new(&spec).unwrap();
    let mut bad = good;
    bad.d[5] = 2.5;
    assert!(matches!(
        expect_err(&stroked, &bad, Guess::Default),
        FkError::Pose(SolveError::OutOfStroke { limb: 6, .. })
    ));
    bad.d[5] = 0.5;
    assert!(matches!(
        expect_err(&stroked, &bad, Guess::Default),
        FkError::Pose(SolveError::OutOfStroke { limb: 6, .. })
    ));

    // Lengths of no pose: limb 1 far too short for its neighbours.
    let mut bad = good;
    bad.d[0] = 0.2;
    let e = expect_err(&model, &bad, Guess::Default);
    assert!(matches!(e, FkError::NotConverged { iterations: 50, .. }), "{e}");

    // Started with the platform joints in the base plane: every limb
    // horizontal, the z column of J is zero.
    let mut flat = home("tsai2000");
    flat[2] = 0.4;
    let e = expect_err(&model, &good, Guess::Pose(flat));
    assert!(matches!(e, FkError::SingularJacobian { iterations: 0, .. }), "{e}");

    // Started at pitch 90 deg.
    let mut pitched = home("tsai2000");
    pitched[4] = std::f64::consts::FRAC_PI_2;
    let e = expect_err(&model, &good, Guess::Pose(pitched));
    assert!(matches!(e, FkError::Pose(SolveError::PitchSingular { .. })), "{e}");

    // A pose with limb 1 vertical (B_1 straight above A_1).
    let (a, b) = (model.base_joint(0), model.platform_joint(0));
    let vertical = [a.x - b.x, a.y - b.y, 1.0, 0.0, 0.0, 0.0];
    let e = expect_err(&model, &LimbInput::lengths(lengths(&model, &vertical)), Guess::Default);
    assert!(matches!(e, FkError::Pose(SolveError::LimbVertical { limb: 1, .. })), "{e}");

    // Started with the platform joints just below the base plane (P above
    // it): Newton finds the mirror pose, P below the base.
    let mut low = home("tsai2000");
    low[2] = 0.3;
    let e = expect_err(&model, &good, Guess::Pose(low));
    let FkError::AssemblyMode { x } = e else { panic!("{e}") };
    assert!((x[2] - -0.2).abs() < 1e-9, "{x:?}");
    // The mirror itself is a valid answer when asked for from below.
    let mut fws = FkWorkspace::new(&model);
    let mut below = home("tsai2000");
    below[2] = -0.3;
    forward_kinematics(&model, &mut fws, &good, Guess::Pose(below)).unwrap();
    assert!((fws.solution().x[2] - -0.2).abs() < 1e-9);

    let e = expect_err(&model, &LimbInput::lengths([1e300; 6]), Guess::Default);
    assert_eq!(e, FkError::NonFiniteResult);
}

#[test]
fn warm_start_follows_a_failure_from_the_last_good_answer() {
    let model = platform("desk6");
    let mut fws = FkWorkspace::new(&model);
    let good = LimbInput::lengths(lengths(&model, &home("desk6")));
    forward_kinematics(&model, &mut fws, &good, Guess::Previous).unwrap();
    let before = fws.previous();
    let mut bad = good;
    bad.d[1] = f64::NAN;
    assert!(forward_kinematics(&model, &mut fws, &bad, Guess::Previous).is_err());
    assert_eq!(fws.previous(), before);
    // The home hook replaces the derived default.
    fws.reset();
    fws.set_home(Some(home("desk6")));
    forward_kinematics(&model, &mut fws, &good, Guess::Previous).unwrap();
    assert_eq!(fws.solution().iterations, 0);
    // The default guess is level and centred.
    let g = default_guess(&model, &good.d);
    assert_eq!(&g[3..], &[0.0; 3]);
    assert!((g[2] - 0.2).abs() < 0.02, "{g:?}");
}

/// Every class of f64, for the garbage tests.
const GARBAGE: [f64; 12] =
    [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 0.0, -0.0, 5e-324, -5e-324, f64::MAX, f64::MIN, 1e-300, -1.0, 1e300];

#[test]
fn garbage_lengths_get_a_status_never_a_panic() {
    for plat in ["tsai2000", "desk6"] {
        let model = platform(plat);
        let good = LimbInput::lengths(lengths(&model, &home(plat)));
        let mut fws = FkWorkspace::new(&model);
        for &v in &GARBAGE {
            for k in 0..6 {
                for which in 0..3 {
                    let mut bad = good;
                    [&mut bad.d, &mut bad.d_dot, &mut bad.d_ddot][which][k] = v;
                    let r = forward_kinematics(&model, &mut fws, &bad, Guess::Default);
                    if which == 0 || !v.is_finite() {
                        assert!(r.is_err(), "{plat}: {v} at {which}/{k} accepted");
                    }
                    if r.is_ok() {
                        let s = fws.solution();
                        assert!(s.x.iter().chain(&s.xd).chain(&s.xdd).all(|v| v.is_finite()));
                    }
                }
            }
            let r = forward_kinematics(&model, &mut fws, &LimbInput::lengths([v; 6]), Guess::Default);
            assert!(r.is_err() || fws.solution().x.iter().all(|v| v.is_finite()));
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    #[test]
    fn plausible_lengths_get_a_status_or_the_pose_of_those_lengths(
        d in proptest::array::uniform6(0.5..2.5f64),
    ) {
        let model = platform("tsai2000");
        let mut fws = FkWorkspace::new(&model);
        if forward_kinematics(&model, &mut fws, &LimbInput::lengths(d), Guess::Default).is_ok() {
            let got = lengths(&model, &fws.solution().x);
            for i in 0..6 {
                prop_assert!((got[i] - d[i]).abs() <= 2.0 * FK_TOLERANCE);
            }
        }
    }
}

#[test]
fn forward_kinematics_allocates_nothing() {
    for (case, plat) in [("case2", "tsai2000"), ("p1", "desk6")] {
        let model = platform(plat);
        let mut inputs = limb_inputs(case);
        let mut nan = inputs[0];
        nan.d[3] = f64::NAN;
        let mut unreachable = inputs[0];
        unreachable.d[0] *= 0.1;
        inputs.extend([nan, unreachable]);
        let mut fws = FkWorkspace::new(&model);
        let before = allocations();
        let mut solved = 0;
        for _ in 0..5 {
            for input in &inputs {
                solved += forward_kinematics(&model, &mut fws, input, Guess::Previous).is_ok() as usize;
                solved += forward_kinematics(&model, &mut fws, input, Guess::Default).is_ok() as usize;
            }
        }
        let after = allocations();
        assert_eq!(solved, 5 * 2 * (inputs.len() - 2));
        assert_eq!(after - before, 0, "{case}: {} allocations", after - before);
    }
    // The counter does count: building a workspace's model allocates (its name).
    assert_allocations_are_counted();
}

/// Garbage lengths and rates (mostly plausible lengths around the home
/// pose's, with special values injected): a status or a finite answer,
/// never a panic. The shares that reach the Newton solve and converge are
/// counted and held to floors.
#[test]
fn garbage_lengths_get_a_status_or_a_finite_answer() {
    let field = || proptest::array::uniform6(common::mostly_finite(-1.0, 1.0));
    let cases = (common::either_platform(), field(), field(), field());
    common::run_counted("forward-kinematics garbage", 4096, cases, (0.4, 0.1), |(plat, d, dd, ddd)| {
        let model = platform(plat);
        let home_d = lengths(&model, &home(plat));
        // Lengths within +-20 % of home's, rates up to 1 m/s, 10 m/s^2.
        let scaled = |v: [f64; 6], k: f64, base: &[f64; 6]| {
            std::array::from_fn(|i| if common::is_special(v[i]) { v[i] } else { base[i] + k * v[i] * home_d[i] })
        };
        let input = LimbInput {
            d: scaled(d, 0.2, &home_d),
            d_dot: scaled(dd, 1.0, &[0.0; 6]),
            d_ddot: scaled(ddd, 10.0, &[0.0; 6]),
        };
        let reached = input.d.iter().chain(&input.d_dot).chain(&input.d_ddot).all(|v| v.is_finite());
        let mut fws = FkWorkspace::new(&model);
        let result = forward_kinematics(&model, &mut fws, &input, Guess::Default);
        prop_assert!(reached || result.is_err(), "{plat}: non-finite input solved");
        if result.is_ok() {
            let s = fws.solution();
            prop_assert!(s.x.iter().chain(&s.xd).chain(&s.xdd).all(|v| v.is_finite()));
        }
        Ok(common::Reach { reached, solved: result.is_ok() })
    });
}

/// The warm start's predictor: along each reference case, warm-started call
/// after call, the parabola through the last three answers (see
/// `forward_kinematics`) takes fewer Newton and chord steps than the line
/// through the last two did: STEPS_WITH_LINE were taken before the parabola
/// came in, STEPS_WITH_PARABOLA with it, STEPS_WITH_INVERSE_LINE once the
/// first chord steps also took the line through the last two Jacobian
/// inverses (counted on these cases); the test holds the count to below the
/// midpoint of the last two, so a predictor that is off (or not used) fails
/// it.
#[test]
fn the_parabola_predictor_saves_steps_along_a_path() {
    const STEPS_WITH_LINE: u32 = 8378;
    const STEPS_WITH_PARABOLA: u32 = 7172;
    // And with the Jacobian inverse extrapolated along the path too.
    const STEPS_WITH_INVERSE_LINE: u32 = 4871;
    let mut steps = 0;
    for (case, plat) in common::CASES {
        let model = platform(plat);
        let mut fws = FkWorkspace::new(&model);
        for input in limb_inputs(case) {
            forward_kinematics(&model, &mut fws, &input, Guess::Previous).unwrap();
            steps += fws.solution().iterations;
        }
    }
    println!(
        "{steps} steps (line: {STEPS_WITH_LINE}, parabola: {STEPS_WITH_PARABOLA}, \
         and the inverse's line: {STEPS_WITH_INVERSE_LINE})"
    );
    assert!(steps <= (STEPS_WITH_PARABOLA + STEPS_WITH_INVERSE_LINE) / 2, "{steps} steps");
}
