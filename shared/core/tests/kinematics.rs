//! Inverse kinematics against the reference limb kinematics (`*_kin.csv`)
//! and against finite differences of itself.

mod common;

use std::f64::consts::PI;

use common::{derivative, desk6_all_axes, platform, table, trajectory, CASES};
use sgp_core::kinematics::inverse_kinematics;
use sgp_core::trajectory::HarmonicTrajectory;
use sgp_core::{Case, Workspace};

/// Wraps an angle difference into (-pi, pi].
fn wrap(a: f64) -> f64 {
    let r = (a + PI).rem_euclid(2.0 * PI) - PI;
    if r == -PI {
        PI
    } else {
        r
    }
}

/// 18 kinematic quantities in the `*_kin.csv` order for one derivative order:
/// [d1..d6, theta1..theta6, phi1..phi6].
fn kin_row(ws: &Workspace, order: usize) -> [f64; 18] {
    let mut r = [0.0; 18];
    for (i, l) in (0..6).map(|i| (i, ws.limb(i))) {
        let q = [l.q(), l.q_dot, l.q_ddot][order];
        r[i] = q.z;
        r[6 + i] = q.x;
        r[12 + i] = q.y;
    }
    r
}

#[test]
fn limb_kinematics_match_the_reference() {
    for (case, plat) in CASES {
        let model = platform(plat);
        let mut ws = Workspace::new(&model);
        let (header, want) = table(&format!("{case}_kin.csv"));
        let samples = trajectory(case);
        let mut got = Vec::new();
        for s in &samples {
            inverse_kinematics(&model, &mut ws, s).unwrap();
            let mut row = vec![s.t];
            for order in 0..3 {
                row.extend_from_slice(&kin_row(&ws, order));
            }
            got.push(row);
        }
        for c in 1..header.len() {
            let is_phi = header[c].starts_with("phi");
            let scale = want.iter().map(|r| r[c].abs()).fold(1e-300, f64::max);
            let err = got
                .iter()
                .zip(&want)
                .map(|(g, w)| if is_phi { wrap(g[c] - w[c]).abs() } else { (g[c] - w[c]).abs() })
                .fold(0.0, f64::max);
            assert!(err / scale <= 1e-9, "{case}: column {} relative error {:e}", header[c], err / scale);
        }
    }
}

/// Checks q' and q'' against 8th-order finite differences of q and q' along
/// `traj` at the times `ts`.
fn check_against_finite_differences(plat: &str, traj: &HarmonicTrajectory, ts: &[f64]) {
    let model = platform(plat);
    let mut ws = Workspace::new(&model);
    let h = 1e-3;
    for &t in ts {
        inverse_kinematics(&model, &mut ws, &traj.sample(t)).unwrap();
        let at: Vec<_> = (0..6).map(|i| ws.limb(i)).collect();
        for i in 0..6 {
            for k in 0..3 {
                let q0 = at[i].q()[k];
                let coord = |tt: f64, order: usize| {
                    let mut w = Workspace::new(&model);
                    inverse_kinematics(&model, &mut w, &traj.sample(tt)).unwrap();
                    let l = w.limb(i);
                    let v = [l.q(), l.q_dot][order][k];
                    // phi is continuous near t: unwrap against its value at t.
                    if order == 0 && k == 1 {
                        q0 + wrap(v - q0)
                    } else {
                        v
                    }
                };
                let fd_v = derivative(|tt| coord(tt, 0), t, h);
                let fd_a = derivative(|tt| coord(tt, 1), t, h);
                let (v, a) = (at[i].q_dot[k], at[i].q_ddot[k]);
                assert!((fd_v - v).abs() <= 1e-8 * (1.0 + v.abs()), "{plat} t={t} limb {i} coord {k}: v {v} vs {fd_v}");
                assert!((fd_a - a).abs() <= 1e-8 * (1.0 + a.abs()), "{plat} t={t} limb {i} coord {k}: a {a} vs {fd_a}");
            }
        }
    }
}

#[test]
fn limb_rates_match_finite_differences_on_the_cases() {
    for case in Case::all() {
        check_against_finite_differences("tsai2000", &case.trajectory(), &[0.0, 0.37, 1.1, 1.9]);
    }
}

#[test]
fn limb_rates_match_finite_differences_with_all_axes_moving() {
    // desk6, all six axes moving at different frequencies: exercises rotations.
    let traj = desk6_all_axes();
    check_against_finite_differences("desk6", &traj, &[0.0, 0.21, 0.8, 1.33, 1.97]);
}
