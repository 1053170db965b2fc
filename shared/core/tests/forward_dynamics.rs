//! Forward dynamics: against the reference (`tests/data/fd/`), against the
//! seven-solve route (b = ID(x'' = 0), column k of A = ID(e_k) - b), and as
//! the inverse of the inverse solve both ways; every status; garbage gets a
//! status; nothing allocates.

mod common;

use common::{allocations, assert_allocations_are_counted, home, platform, reach, table, worst_column};
use proptest::prelude::*;
use sgp_core::alloc_count::CountingAllocator;
use sgp_core::forward_dynamics::{forward_dynamics, FdError, FdWorkspace};
use sgp_core::status::{SolveError, MAX_CONDITION};
use sgp_core::{substructure, Platform, Sample, Workspace};

/// sgp's counting allocator: `common::allocations()` counts this thread's.
#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

/// The reference input rows as (state, tau).
fn fd_inputs(case: &str) -> Vec<(Sample, [f64; 6])> {
    let (header, rows) = table(&format!("fd/{case}_fd.csv"));
    assert_eq!(header.len(), 19);
    rows.iter()
        .map(|r| {
            let s = Sample {
                t: r[0],
                x: std::array::from_fn(|k| r[1 + k]),
                xd: std::array::from_fn(|k| r[7 + k]),
                xdd: [0.0; 6],
            };
            (s, std::array::from_fn(|k| r[13 + k]))
        })
        .collect()
}

#[test]
fn reference_accelerations_and_forces() {
    for (case, plat) in [("case1", "tsai2000"), ("p1", "desk6")] {
        let model = platform(plat);
        let mut fws = FdWorkspace::new(&model);
        let (header, want) = table(&format!("fd/{case}_fd_out.csv"));
        let inputs = fd_inputs(case);
        assert_eq!(inputs.len(), want.len());
        let mut got = Vec::new();
        let mut worst_mass_condition = 0.0f64;
        for (s, tau) in &inputs {
            forward_dynamics(&model, &mut fws, s, tau).unwrap();
            let sol = fws.solution();
            worst_mass_condition = worst_mass_condition.max(sol.mass_condition);
            let mut row = vec![s.t];
            row.extend_from_slice(&sol.xdd);
            row.extend_from_slice(&sol.lambda);
            got.push(row);
        }
        // Per column of x'' and lambda: max |error| / max |reference|.
        let (col, rel) = worst_column(&header[1..], &strip(&got), &strip(&want), 1e-300);
        println!("{case}: worst column {col}: {rel:.1e} relative; A~ condition up to {worst_mass_condition:.0}");
        assert!(rel <= 1e-9, "{case}: column {col} relative error {rel:e}");
        // Every 5th sample carries the inverse solution's tau: x'' is the trajectory's.
        let traj = common::trajectory(case);
        for (k, row) in got.iter().enumerate().step_by(5) {
            for j in 0..6 {
                let scale = traj.iter().map(|s| s.xdd[j].abs()).fold(1.0, f64::max);
                assert!((row[1 + j] - traj[k].xdd[j]).abs() <= 1e-9 * scale, "{case} row {k} x''[{j}]");
            }
        }
    }
}

fn strip(rows: &[Vec<f64>]) -> Vec<Vec<f64>> {
    rows.iter().map(|r| r[1..].to_vec()).collect()
}

/// tau of the inverse solve at (x, x', x'').
fn inverse(model: &Platform, ws: &mut Workspace, x: [f64; 6], xd: [f64; 6], xdd: [f64; 6]) -> [f64; 6] {
    substructure::solve(model, ws, &Sample { t: 0.0, x, xd, xdd }).unwrap();
    ws.solution().tau
}

/// The fast route's A against the seven-solve route, and x'' against an LU
/// solve of the seven-solve A.
fn check_seven_solves(model: &Platform, s: &Sample, tau: &[f64; 6]) -> Result<(), TestCaseError> {
    let mut fws = FdWorkspace::new(model);
    let mut ws = Workspace::new(model);
    forward_dynamics(model, &mut fws, s, tau).map_err(|e| TestCaseError::fail(format!("{e}")))?;
    let b = inverse(model, &mut ws, s.x, s.xd, [0.0; 6]);
    let a_fast = fws.matrix(model);
    let mut a = nalgebra::Matrix6::zeros();
    for k in 0..6 {
        let mut e = [0.0; 6];
        e[k] = 1.0;
        let t = inverse(model, &mut ws, s.x, s.xd, e);
        for i in 0..6 {
            a[(i, k)] = t[i] - b[i];
        }
    }
    let scale = a.amax();
    for i in 0..6 {
        prop_assert!((fws.bias[i] - b[i]).abs() <= 1e-14 * b.iter().fold(1.0, |m: f64, v| m.max(v.abs())));
        for k in 0..6 {
            // The seven-solve A is a difference of taus: rounding of |tau|.
            let tol = 1e-12 * scale.max(b.iter().fold(0.0, |m: f64, v| m.max(v.abs())));
            prop_assert!((a_fast[i][k] - a[(i, k)]).abs() <= tol, "A[{i}][{k}] {} vs {}", a_fast[i][k], a[(i, k)]);
        }
    }
    let rhs = nalgebra::Vector6::from_fn(|i, _| tau[i] - b[i]);
    let xdd = a.lu().solve(&rhs).unwrap();
    let got = fws.solution().xdd;
    let sx = xdd.amax().max(1.0);
    for k in 0..6 {
        prop_assert!((got[k] - xdd[k]).abs() <= 1e-9 * sx, "x''[{k}]: {got:?} vs {xdd:?}");
    }
    Ok(())
}

#[test]
fn fast_route_matches_the_seven_solve_route_on_the_reference() {
    for (case, plat) in [("case1", "tsai2000"), ("p1", "desk6")] {
        let model = platform(plat);
        for (s, tau) in fd_inputs(case).iter().step_by(7) {
            check_seven_solves(&model, s, tau).unwrap();
        }
    }
}

/// A random state around home (pose within the reach box, rates up to 2
/// reach/s), random forces of 0..30 N either sign, and a random x''.
fn state(plat: &'static str) -> impl Strategy<Value = (Sample, [f64; 6])> {
    let (h, r) = (home(plat), reach(plat));
    (
        proptest::array::uniform6(-1.0..1.0f64),
        proptest::array::uniform6(-2.0..2.0f64),
        proptest::array::uniform6(-10.0..10.0f64),
        proptest::array::uniform6(-30.0..30.0f64),
    )
        .prop_map(move |(a, b, c, tau)| {
            let s = Sample {
                t: 0.0,
                x: std::array::from_fn(|k| h[k] + a[k] * r[k]),
                xd: std::array::from_fn(|k| b[k] * r[k]),
                xdd: std::array::from_fn(|k| c[k] * r[k]),
            };
            (s, tau)
        })
}

/// inverse(forward(tau)) = tau, with the same lambda; forward(inverse(x'')) = x''.
fn check_round_trips(model: &Platform, s: &Sample, tau: &[f64; 6]) -> Result<(), TestCaseError> {
    let mut fws = FdWorkspace::new(model);
    let mut ws = Workspace::new(model);
    if substructure::solve(model, &mut ws, s).is_err() {
        return Ok(()); // not a valid state: counted by the caller
    }
    let id = *ws.solution();
    forward_dynamics(model, &mut fws, s, &id.tau).map_err(|e| TestCaseError::fail(format!("{e}")))?;
    let sol = *fws.solution();
    let sx = s.xdd.iter().chain(&s.xd).fold(1.0, |m: f64, v| m.max(v.abs()));
    for k in 0..6 {
        prop_assert!((sol.xdd[k] - s.xdd[k]).abs() <= 1e-10 * sx, "x''[{k}]: {:?} vs {:?}", sol.xdd, s.xdd);
    }
    // Forward with random forces, then inverse at that x''.
    forward_dynamics(model, &mut fws, s, tau).map_err(|e| TestCaseError::fail(format!("{e}")))?;
    let sol = *fws.solution();
    let back = inverse(model, &mut ws, s.x, s.xd, sol.xdd);
    let st = tau.iter().chain(&id.tau).fold(1.0, |m: f64, v| m.max(v.abs()));
    // Beyond 1e-10 relative, the rounding of A x'' itself: A is built
    // through the platform system's inverse, so its entries carry
    // eps cond(H) relative error, and a large x'' (random forces at a pose
    // near a singular one) multiplies it (a proptest state reached cond(H)
    // 1.9e4, |A x''| terms of ~1e3 N and a tau error of 2.3e-9 N; see
    // forward_dynamics.proptest-regressions).
    let a = fws.matrix(model);
    let terms =
        a.iter().map(|row| row.iter().zip(&sol.xdd).map(|(a, x)| (a * x).abs()).sum::<f64>()).fold(0.0, f64::max);
    let bound = 1e-10 * st + 16.0 * f64::EPSILON * id.condition * terms;
    for i in 0..6 {
        prop_assert!((back[i] - tau[i]).abs() <= bound, "tau[{i}]: {back:?} vs {tau:?}");
    }
    let lambda = ws.solution().lambda;
    let sl = lambda.iter().fold(1.0, |m: f64, v| m.max(v.abs()));
    let bound = 1e-10 * sl + 16.0 * f64::EPSILON * id.condition * terms;
    for j in 0..18 {
        prop_assert!((sol.lambda[j] - lambda[j]).abs() <= bound, "lambda[{j}]");
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    #[test]
    fn tsai2000_round_trips((s, tau) in state("tsai2000")) {
        check_round_trips(&platform("tsai2000"), &s, &tau)?;
    }

    #[test]
    fn desk6_round_trips((s, tau) in state("desk6")) {
        check_round_trips(&platform("desk6"), &s, &tau)?;
    }

    #[test]
    fn tsai2000_fast_route_matches_seven_solves((s, tau) in state("tsai2000")) {
        let model = platform("tsai2000");
        if substructure::solve(&model, &mut Workspace::new(&model), &s).is_ok() {
            check_seven_solves(&model, &s, &tau)?;
        }
    }

    #[test]
    fn desk6_fast_route_matches_seven_solves((s, tau) in state("desk6")) {
        let model = platform("desk6");
        if substructure::solve(&model, &mut Workspace::new(&model), &s).is_ok() {
            check_seven_solves(&model, &s, &tau)?;
        }
    }
}

#[test]
fn the_random_states_are_mostly_valid() {
    // The round-trip properties skip invalid states: check they are few.
    use proptest::strategy::ValueTree;
    for plat in ["tsai2000", "desk6"] {
        let model = platform(plat);
        let mut runner = proptest::test_runner::TestRunner::deterministic();
        let strategy = state(plat);
        let mut valid = 0;
        for _ in 0..1000 {
            let (s, _) = strategy.new_tree(&mut runner).unwrap().current();
            valid += substructure::solve(&model, &mut Workspace::new(&model), &s).is_ok() as u32;
        }
        println!("{plat}: {valid} of 1000 random states valid");
        assert!(valid >= 900, "{plat}: {valid}");
    }
}

fn expect_err(model: &Platform, s: &Sample, tau: &[f64; 6]) -> FdError {
    let mut fws = FdWorkspace::new(model);
    let e = forward_dynamics(model, &mut fws, s, tau).expect_err("accepted");
    // The workspace still works afterwards.
    let good = Sample::at_rest(0.0, home(model.name()));
    forward_dynamics(model, &mut fws, &good, &[7.0; 6]).unwrap();
    e
}

#[test]
fn every_status_has_a_trigger() {
    let model = platform("tsai2000");
    let good = Sample::at_rest(0.0, home("tsai2000"));
    let tau = [7.2; 6];

    let mut bad = tau;
    bad[3] = f64::NAN;
    let e = expect_err(&model, &good, &bad);
    assert_eq!(e, FdError::NonFiniteTau { limb: 3 });
    assert_eq!(e.to_string(), "tau[3] is not finite");
    bad[3] = f64::INFINITY;
    assert_eq!(expect_err(&model, &good, &bad), FdError::NonFiniteTau { limb: 3 });

    let mut s = good;
    s.xd[1] = f64::NAN;
    assert!(matches!(expect_err(&model, &s, &tau), FdError::State(SolveError::NonFiniteInput { .. })));
    let mut s = good;
    s.x[4] = std::f64::consts::FRAC_PI_2;
    assert!(matches!(expect_err(&model, &s, &tau), FdError::State(SolveError::PitchSingular { .. })));
    // The inverse solve's singular pose, by the same threshold on the same system.
    let mut s = good;
    s.x[2] = 0.4 + 1e-7;
    let e = expect_err(&model, &s, &tau);
    assert!(matches!(e, FdError::State(SolveError::SingularPose { condition }) if condition > MAX_CONDITION), "{e}");
    let mut s = good;
    s.x[2] = 0.4; // B_i in the base plane, limbs horizontal
    assert!(matches!(expect_err(&model, &s, &tau), FdError::State(SolveError::SingularPose { .. })));
    let mut s = good;
    s.x = [-2.12 - 0.17, 1.374 - 0.595, 1.0, 0.0, 0.0, 0.0]; // limb 1 vertical
    assert!(matches!(expect_err(&model, &s, &tau), FdError::State(SolveError::LimbVertical { limb: 1, .. })));

    // A platform whose rotations cost (almost) nothing: A~ is singular.
    let mut spec = model.spec();
    spec.platform_inertia = [[1e-12, 0.0, 0.0], [0.0, 1e-12, 0.0], [0.0, 0.0, 1e-12]];
    spec.cylinder_mass = 1e-12;
    spec.piston_mass = 1e-12;
    spec.cylinder_inertia = [0.0; 3];
    spec.piston_inertia = [0.0; 3];
    let light = Platform::new(&spec).unwrap();
    let mut fws = FdWorkspace::new(&light);
    let e = forward_dynamics(&light, &mut fws, &good, &tau).expect_err("accepted");
    assert!(matches!(e, FdError::SingularMass { condition } if condition > MAX_CONDITION), "{e}");
    // ... while the inverse solve is fine there.
    substructure::solve(&light, &mut Workspace::new(&light), &good).unwrap();

    let e = expect_err(&model, &good, &[f64::MAX, -f64::MAX, f64::MAX, -f64::MAX, f64::MAX, -f64::MAX]);
    assert_eq!(e, FdError::NonFiniteResult);
}

#[test]
fn forward_dynamics_allocates_nothing() {
    for (case, plat) in [("case1", "tsai2000"), ("p1", "desk6")] {
        let model = platform(plat);
        let mut inputs = fd_inputs(case);
        let (s0, tau0) = inputs[0];
        let mut nan = tau0;
        nan[2] = f64::NAN;
        let mut pitched = s0;
        pitched.x[4] = std::f64::consts::FRAC_PI_2;
        inputs.extend([(s0, nan), (pitched, tau0), (s0, [f64::MAX; 6])]);
        let mut fws = FdWorkspace::new(&model);
        let before = allocations();
        let mut solved = 0;
        for _ in 0..5 {
            for (s, tau) in &inputs {
                solved += forward_dynamics(&model, &mut fws, s, tau).is_ok() as usize;
            }
        }
        let after = allocations();
        assert_eq!(solved, 5 * (inputs.len() - 3));
        assert_eq!(after - before, 0, "{case}: {} allocations", after - before);
    }
    assert_allocations_are_counted();
}

/// Garbage states and forces (mostly finite, in ranges that reach the
/// solver, with special values injected): a status, never a panic; finite
/// answers when solved. The shares that reach the solver and solve are
/// counted and held to floors.
#[test]
fn garbage_gets_a_status_never_a_panic() {
    let cases = common::either_platform().prop_flat_map(|plat| {
        (Just(plat), common::garbage_row(plat), proptest::array::uniform6(common::mostly_finite(-200.0, 200.0)))
    });
    common::run_counted("forward-dynamics garbage", 4096, cases, (0.4, 0.25), |(plat, row, tau)| {
        let model = platform(plat);
        let mut fws = FdWorkspace::new(&model);
        let s = Sample { xdd: [0.0; 6], ..Sample::from_row(&row) };
        let reached = s.x.iter().chain(&s.xd).chain(&tau).all(|v| v.is_finite());
        let result = forward_dynamics(&model, &mut fws, &s, &tau);
        prop_assert!(reached || result.is_err(), "{plat}: non-finite input solved");
        if result.is_ok() {
            let sol = fws.solution();
            prop_assert!(sol.xdd.iter().chain(&sol.lambda).all(|v| v.is_finite()));
        }
        Ok(common::Reach { reached, solved: result.is_ok() })
    });
}
