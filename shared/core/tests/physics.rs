//! Checks that need no reference: the energy balance along every case (and
//! along an all-axes motion of the asymmetric desk6, and on every sample of
//! every reference case), and statics by virtual work.

mod common;

use common::{derivative, desk6_all_axes, home, limb_vectors, platform, table, trajectory, CASES};
use sgp_core::dense::{self, DenseWorkspace};
use sgp_core::energy::{actuator_power, energy};
use sgp_core::trajectory::HarmonicTrajectory;
use sgp_core::{substructure, Case, Platform, Sample, Workspace};

/// Relative tolerance of the energy balance: the 8th-order finite
/// difference of T + V is itself good to a few 1e-13 here.
const ENERGY_TOLERANCE: f64 = 1e-11;

/// max |sum tau_i d_i' - d(T+V)/dt| / max (sum |tau_i d_i'| + |dT/dt| + |dV/dt|)
/// along `traj` at `n` times in [0, duration], for both solvers (the maxima
/// over the trajectory, as for the reference comparison: at a turning point
/// every term vanishes).
fn energy_balance(model: &Platform, traj: &HarmonicTrajectory, duration: f64, n: usize) -> f64 {
    let mut ws = Workspace::new(model);
    let mut dws = DenseWorkspace::new(model);
    let h = 1e-3;
    let (mut worst, mut peak): (f64, f64) = (0.0, 0.0);
    for k in 0..n {
        let t = duration * k as f64 / (n - 1) as f64;
        let s = traj.sample(t);
        substructure::solve(model, &mut ws, &s).unwrap();
        dense::solve(model, &mut dws, &s).unwrap();
        let dt = derivative(|tt| energy(model, &traj.sample(tt)).kinetic, t, h);
        let dv = derivative(|tt| energy(model, &traj.sample(tt)).potential, t, h);
        for sol in [ws.solution(), dws.solution()] {
            let power = actuator_power(&sol.tau, &sol.d_dot);
            let scale = sol.tau.iter().zip(&sol.d_dot).map(|(a, b)| (a * b).abs()).sum::<f64>() + dt.abs() + dv.abs();
            worst = worst.max((power - dt - dv).abs());
            peak = peak.max(scale);
        }
    }
    worst / peak
}

#[test]
fn energy_balance_holds_along_every_case() {
    let model = platform("tsai2000");
    for case in Case::all() {
        let err = energy_balance(&model, &case.trajectory(), sgp_core::trajectory::CASE_DURATION, 41);
        println!("case {}: energy balance {err:.1e}", case.number());
        assert!(err <= ENERGY_TOLERANCE, "case {}: energy balance off by {err:e}", case.number());
    }
}

#[test]
fn energy_balance_holds_on_desk6_with_all_axes_moving() {
    let model = platform("desk6");
    let traj = desk6_all_axes();
    let err = energy_balance(&model, &traj, 2.0, 81);
    println!("desk6 all axes: energy balance {err:.1e}");
    assert!(err <= ENERGY_TOLERANCE, "desk6: energy balance off by {err:e}");
}

/// x + h e_k.
fn shifted(x: &[f64; 6], k: usize, h: f64) -> [f64; 6] {
    let mut y = *x;
    y[k] += h;
    y
}

/// Virtual work at rest (x' = x'' = 0): for every virtual motion dx of the
/// pose coordinates x (positions and RPY angles), sum tau_i dd_i = dV, i.e.
/// J(x)^T tau = grad_x V(x) with J = d(d)/dx. Both sides by 8th-order
/// central differences of functions that use no solver code: V from
/// `energy` (body by body), the limb lengths |p + A_P b_i - a_i| with
/// nalgebra's rotations. Returns max_k |J^T tau - grad V|_k / max_k
/// (sum_i |J_ik tau_i| + |grad V|_k) for both solvers.
fn virtual_work(model: &Platform, x: &[f64; 6]) -> [f64; 2] {
    let h = 1e-3;
    let potential = |y: [f64; 6]| energy(model, &Sample::at_rest(0.0, y)).potential;
    let lengths = |y: [f64; 6]| limb_vectors(model, &y).map(|l| l.norm());
    let grad: [f64; 6] = std::array::from_fn(|k| derivative(|e| potential(shifted(x, k, e)), 0.0, h));
    let jac: [[f64; 6]; 6] =
        std::array::from_fn(|i| std::array::from_fn(|k| derivative(|e| lengths(shifted(x, k, e))[i], 0.0, h)));
    let s = Sample::at_rest(0.0, *x);
    let mut ws = Workspace::new(model);
    let mut dws = DenseWorkspace::new(model);
    substructure::solve(model, &mut ws, &s).unwrap();
    dense::solve(model, &mut dws, &s).unwrap();
    [ws.solution(), dws.solution()].map(|sol| {
        let (mut worst, mut scale): (f64, f64) = (0.0, 0.0);
        for k in 0..6 {
            let work: f64 = (0..6).map(|i| jac[i][k] * sol.tau[i]).sum();
            let size: f64 = (0..6).map(|i| (jac[i][k] * sol.tau[i]).abs()).sum::<f64>() + grad[k].abs();
            worst = worst.max((work - grad[k]).abs());
            scale = scale.max(size);
        }
        worst / scale
    })
}

/// Relative tolerance of the virtual work balance: the finite differences
/// of V and of d_i are good to about eps |V| / h (worst seen 1.5e-13).
const STATICS_TOLERANCE: f64 = 1e-12;

#[test]
fn statics_by_virtual_work_at_rest_poses() {
    let mut poses: Vec<(&str, [f64; 6])> = trajectory("static").iter().map(|s| ("tsai2000", s.x)).collect();
    poses.push(("desk6", home("desk6")));
    poses.push(("desk6", [0.01, -0.015, 0.19, 0.1, -0.08, 0.2]));
    poses.push(("desk6", [-0.012, 0.008, 0.215, -0.11, 0.09, -0.18]));
    // Every pose of the tumbling p2 and of p1, frozen at rest.
    for case in ["p1", "p2"] {
        poses.extend(trajectory(case).iter().step_by(25).map(|s| ("desk6", s.x)));
    }
    let mut worst: f64 = 0.0;
    for (plat, x) in poses {
        let model = platform(plat);
        let [sub, den] = virtual_work(&model, &x);
        assert!(sub <= STATICS_TOLERANCE, "{plat} {x:?}: substructure virtual work off by {sub:e}");
        assert!(den <= STATICS_TOLERANCE, "{plat} {x:?}: dense virtual work off by {den:e}");
        worst = worst.max(sub).max(den);
    }
    println!("statics by virtual work: worst {worst:.1e}");
}

/// Energy balance on every sample of every reference case: dE/dt at the
/// sample is the derivative of E(x + h x', x' + h x'') at h = 0 (the chain
/// rule), so no continuous trajectory is needed. Relative to the same scale as
/// [`energy_balance`], over the case.
#[test]
fn energy_balance_holds_on_every_reference_sample() {
    // `static` is at rest: every term is zero (its statics are checked by
    // virtual work above).
    for (case, plat) in CASES.into_iter().filter(|(case, _)| *case != "static") {
        let model = platform(plat);
        let mut ws = Workspace::new(&model);
        let mut dws = DenseWorkspace::new(&model);
        let (mut worst, mut peak): (f64, f64) = (0.0, 0.0);
        for s in trajectory(case) {
            let along = |h: f64| Sample {
                t: s.t + h,
                x: std::array::from_fn(|k| s.x[k] + h * s.xd[k]),
                xd: std::array::from_fn(|k| s.xd[k] + h * s.xdd[k]),
                xdd: s.xdd,
            };
            let dt = derivative(|h| energy(&model, &along(h)).kinetic, 0.0, 1e-3);
            let dv = derivative(|h| energy(&model, &along(h)).potential, 0.0, 1e-3);
            substructure::solve(&model, &mut ws, &s).unwrap();
            dense::solve(&model, &mut dws, &s).unwrap();
            for sol in [ws.solution(), dws.solution()] {
                let power = actuator_power(&sol.tau, &sol.d_dot);
                let scale =
                    sol.tau.iter().zip(&sol.d_dot).map(|(a, b)| (a * b).abs()).sum::<f64>() + dt.abs() + dv.abs();
                worst = worst.max((power - dt - dv).abs());
                peak = peak.max(scale);
            }
        }
        let err = worst / peak;
        println!("{case}: energy balance {err:.1e}");
        assert!(err <= ENERGY_TOLERANCE, "{case}: energy balance off by {err:e}");
    }
}

#[test]
fn at_rest_in_the_home_pose_every_tau_is_about_7_21_newton() {
    // The figure the reference README gives for orientation.
    let model = platform("tsai2000");
    let mut ws = Workspace::new(&model);
    substructure::solve(&model, &mut ws, &Sample::at_rest(0.0, home("tsai2000"))).unwrap();
    for tau in ws.solution().tau {
        assert!((tau - 7.21).abs() < 0.01, "{tau}");
    }
    let (_, rows) = table("static_out.csv");
    assert!((rows[0][1] - ws.solution().tau[0]).abs() < 1e-12);
}
