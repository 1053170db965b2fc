//! Property tests over random poses and motions inside the workspace of both
//! reference platforms (the two solvers agree, the energy balance holds), and
//! over random garbage input (a status, never a panic).

mod common;

use common::{derivative, garbage_row, home, platform, reach};
use proptest::prelude::*;
use sgp_core::dense::{self, DenseWorkspace};
use sgp_core::energy::{actuator_power, energy};
use sgp_core::status::InputField;
use sgp_core::trajectory::{Harmonic, HarmonicTrajectory};
use sgp_core::{substructure, Platform, Sample, Solution, SolveError, Status, Workspace};

/// A random motion around the home pose of `plat`: every axis an offset
/// within 0.7 of the reach plus a harmonic of up to 0.3 of the reach at
/// 0.5..6 rad/s.
fn motion(plat: &'static str) -> impl Strategy<Value = HarmonicTrajectory> {
    let (h, r) = (home(plat), reach(plat));
    let axis = move |k: usize| {
        (-0.7..0.7f64, -0.3..0.3f64, -0.3..0.3f64, 0.5..6.0f64).prop_map(move |(o, s, c, w)| Harmonic {
            offset: h[k] + o * r[k],
            a_sin: s * r[k],
            a_cos: c * r[k],
            ramp: 0.0,
            omega: w,
        })
    };
    (axis(0), axis(1), axis(2), axis(3), axis(4), axis(5))
        .prop_map(|(a, b, c, d, e, f)| HarmonicTrajectory { axes: [a, b, c, d, e, f] })
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).fold(0.0, |m, (x, y)| m.max((x - y).abs()))
}

fn agree(a: &Solution, b: &Solution) -> Result<(), TestCaseError> {
    let tau = max_diff(&a.tau, &b.tau) / max_abs(&b.tau);
    let lambda = max_diff(&a.lambda, &b.lambda) / max_abs(&b.lambda);
    prop_assert!(tau <= 1e-10, "tau differs by {tau:e} relative");
    prop_assert!(lambda <= 1e-10, "lambda differs by {lambda:e} relative");
    Ok(())
}

fn check_motion(model: &Platform, traj: &HarmonicTrajectory, t: f64) -> Result<(), TestCaseError> {
    let s = traj.sample(t);
    let mut ws = Workspace::new(model);
    let mut dws = DenseWorkspace::new(model);
    let a = substructure::solve(model, &mut ws, &s);
    let b = dense::solve(model, &mut dws, &s);
    // Random motions may touch a singularity; both routes must then say so.
    prop_assume!(a.is_ok());
    prop_assert!(b.is_ok(), "dense failed where substructure solved: {b:?}");
    agree(ws.solution(), dws.solution())?;

    let sol = ws.solution();
    let h = 1e-3;
    let dt = derivative(|tt| energy(model, &traj.sample(tt)).kinetic, t, h);
    let dv = derivative(|tt| energy(model, &traj.sample(tt)).potential, t, h);
    let power = actuator_power(&sol.tau, &sol.d_dot);
    let scale = sol.tau.iter().zip(&sol.d_dot).map(|(x, y)| (x * y).abs()).sum::<f64>() + dt.abs() + dv.abs();
    let err = (power - dt - dv).abs();
    prop_assert!(err <= 1e-10 * scale + 1e-12, "energy balance: P={power} dT/dt={dt} dV/dt={dv}");
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn tsai2000_solvers_agree_and_energy_balances(traj in motion("tsai2000"), t in 0.0..3.0f64) {
        check_motion(&platform("tsai2000"), &traj, t)?;
    }

    #[test]
    fn desk6_solvers_agree_and_energy_balances(traj in motion("desk6"), t in 0.0..3.0f64) {
        check_motion(&platform("desk6"), &traj, t)?;
    }

    #[test]
    fn near_garbage_gets_a_status_never_a_panic(
        x in proptest::array::uniform6(-5.0..5.0f64),
        xd in proptest::array::uniform6(-1e3..1e3f64),
        xdd in proptest::array::uniform6(-1e6..1e6f64),
    ) {
        let model = platform("tsai2000");
        let s = Sample { t: 0.0, x, xd, xdd };
        let mut ws = Workspace::new(&model);
        if substructure::solve(&model, &mut ws, &s).is_ok() {
            let sol = ws.solution();
            prop_assert!(sol.tau.iter().chain(&sol.lambda).all(|v| v.is_finite()));
            prop_assert!(sol.condition <= sgp_core::status::MAX_CONDITION);
        }
    }
}

/// The input field of CSV column `c` (0 = t, 1..6 = x, 7..12 = x', 13..18 = x'').
fn column_field(c: usize) -> InputField {
    match c {
        0 => InputField::T,
        1..=6 => InputField::X((c - 1) as u8),
        7..=12 => InputField::Xd((c - 7) as u8),
        _ => InputField::Xdd((c - 13) as u8),
    }
}

/// Garbage rows through both solvers: a status, never a panic; a row with
/// a non-finite number gets `non_finite_input` naming its first one (CSV
/// column order); finite rows reach the solver, and a good share of them
/// solve (with finite answers and condition <= MAX_CONDITION). The shares
/// are counted and held to floors.
#[test]
fn garbage_gets_a_status_never_a_panic() {
    let rows = common::either_platform().prop_flat_map(|plat| (Just(plat), garbage_row(plat)));
    common::run_counted("garbage rows", 4096, rows, (0.4, 0.25), |(plat, row)| {
        let model = platform(plat);
        let s = Sample::from_row(&row);
        let first_bad = row.iter().position(|v| !v.is_finite());
        let mut ws = Workspace::new(&model);
        let mut dws = DenseWorkspace::new(&model);
        let results = [
            (substructure::solve(&model, &mut ws, &s).map(|()| *ws.solution()), "substructure"),
            (dense::solve(&model, &mut dws, &s).map(|()| *dws.solution()), "dense"),
        ];
        let solved = results[0].0.is_ok();
        for (result, route) in results {
            match (first_bad, result) {
                (Some(c), r) => {
                    let want = SolveError::NonFiniteInput { field: column_field(c) };
                    prop_assert_eq!(r.err(), Some(want), "{}: column {} is {}", route, c, row[c]);
                }
                (None, Ok(sol)) => {
                    prop_assert!(sol.tau.iter().chain(&sol.lambda).all(|v| v.is_finite()), "{}", route);
                    prop_assert!(sol.condition <= sgp_core::status::MAX_CONDITION, "{}", route);
                }
                (None, Err(e)) => {
                    prop_assert_ne!(e.status(), Status::NonFiniteInput, "{}: {} on a finite row", route, e);
                }
            }
        }
        Ok(common::Reach { reached: first_bad.is_none(), solved })
    });
}

/// Forward kinematics (warm chains, with the predictor) and forward dynamics
/// give the same bits in every build the CPU runs (portable, AVX2), on
/// every reference trajectory and on random motions of both platforms.
#[test]
fn forward_builds_agree_bit_for_bit() {
    use sgp_core::forward_dynamics::{forward_dynamics_with, FdWorkspace};
    use sgp_core::forward_kinematics::{forward_kinematics_with, FkWorkspace, Guess, LimbInput};
    use sgp_core::lanes::Simd;
    let builds: Vec<Simd> = Simd::ALL.into_iter().filter(|s| s.available()).collect();
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    let mut compared = (0usize, 0usize);
    for (case, plat) in common::CASES {
        let model = platform(plat);
        let samples = common::trajectory(case);
        let mut ws = Workspace::new(&model);
        let mut answers: Vec<Vec<(Vec<u64>, Vec<u64>)>> = Vec::new();
        for &simd in &builds {
            let mut fk = FkWorkspace::new(&model);
            let mut fd = FdWorkspace::new(&model);
            let mut out = Vec::new();
            for s in &samples {
                substructure::solve(&model, &mut ws, s).unwrap();
                let l = &ws.limbs;
                let input = LimbInput { d: l.d, d_dot: l.q_dot.z, d_ddot: l.q_ddot.z };
                let tau = ws.solution().tau;
                forward_kinematics_with(simd, &model, &mut fk, &input, Guess::Previous).unwrap();
                forward_dynamics_with(simd, &model, &mut fd, s, &tau).unwrap();
                let (k, d) = (fk.solution(), fd.solution());
                let fk_bits = bits(&[&k.x[..], &k.xd, &k.xdd, &[k.residual, k.condition]].concat());
                let fd_bits = bits(&[&d.xdd[..], &d.lambda, &[d.condition, d.mass_condition]].concat());
                out.push((fk_bits, fd_bits));
            }
            answers.push(out);
        }
        for (b, other) in answers.iter().enumerate().skip(1) {
            for (k, (x, y)) in answers[0].iter().zip(other).enumerate() {
                assert_eq!(x.0, y.0, "{case} sample {k}: fk, {} against portable", builds[b].name());
                assert_eq!(x.1, y.1, "{case} sample {k}: fd, {} against portable", builds[b].name());
                compared.0 += 1;
            }
        }
        compared.1 += samples.len();
    }
    println!("builds {builds:?}: {} sample pairs compared over {} samples", compared.0, compared.1);
    assert!(builds.len() < 2 || compared.0 >= compared.1);
}
