//! Checks that need no reference: the energy balance along every case (and
//! along an all-axes motion of the asymmetric desk6), and statics.

mod common;

use common::{derivative, desk6_all_axes, home, platform, table, trajectory};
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

/// At rest: sum Z_Bi = m_P g (plus nothing else: the limbs' weight is carried
/// at the base), the x and y sums vanish, and the moments of F_i about P vanish.
fn check_statics(model: &Platform, s: &Sample) {
    let mut ws = Workspace::new(model);
    substructure::solve(model, &mut ws, s).unwrap();
    let sol = ws.solution();
    let rot = sgp_core::rotation::rpy_matrix(&nalgebra::Vector3::new(s.x[3], s.x[4], s.x[5]));
    let mut force = nalgebra::Vector3::zeros();
    let mut moment = nalgebra::Vector3::zeros();
    let mut scale = 0.0;
    for i in 0..6 {
        let f = sol.force(i);
        let r = rot * model.platform_joint(i);
        force += f;
        moment += r.cross(&f);
        scale += f.norm() * r.norm();
    }
    let weight = model.mass() * model.gravity();
    assert!((force.z - weight).abs() <= 1e-13 * weight, "sum Z = {} vs m_P g = {weight}", force.z);
    assert!(force.x.abs() <= 1e-13 * weight && force.y.abs() <= 1e-13 * weight, "{force:?}");
    assert!(moment.norm() <= 1e-13 * scale, "moment about P {moment:?}");
}

#[test]
fn statics_at_the_reference_rest_poses() {
    let model = platform("tsai2000");
    for s in trajectory("static") {
        check_statics(&model, &s);
    }
    let desk = platform("desk6");
    check_statics(&desk, &Sample::at_rest(0.0, home("desk6")));
    check_statics(&desk, &Sample::at_rest(0.0, [0.01, -0.015, 0.19, 0.1, -0.08, 0.2]));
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
