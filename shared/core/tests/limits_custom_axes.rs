//! The joint bends against neutral axes other than the defaults: a tilted
//! `universal_axis` (world frame) and a tilted `spherical_axis` (platform
//! frame, turned with the platform) on poses that roll, pitch and yaw, each
//! bend against the angle computed here from the limb vectors and the
//! normalised axis (acos of the cosine, independently of
//! `sgp_core::limits`), and the limit flags against those angles. The axes
//! are given unnormalised (so that a bend measured against the raw vector's
//! length, or against the default axis, shows), and the poses are chosen
//! so that the default axis would flag other limbs than the configured one.

mod common;

use common::{data_dir, trajectory};
use nalgebra::{Rotation3, Vector3};
use sgp_core::limits::{self, LimitKind};
use sgp_core::platform_file::parse_platform;
use sgp_core::{substructure, Platform, Sample, Workspace, LIMBS};

/// tsai2000 with `table` appended.
fn tsai_with(table: &str) -> Platform {
    let text = std::fs::read_to_string(data_dir().join("tsai2000.toml")).unwrap();
    parse_platform(&format!("{text}\n{table}"), "axes.toml").unwrap()
}

/// The limb vectors B_i - A_i (m) at pose `x`, and A_P.
fn limbs(model: &Platform, x: &[f64; 6]) -> ([Vector3<f64>; LIMBS], Rotation3<f64>) {
    // nalgebra's (roll, pitch, yaw) is Rz(yaw) Ry(pitch) Rx(roll): A_P.
    let rot = Rotation3::from_euler_angles(x[3], x[4], x[5]);
    let p = Vector3::new(x[0], x[1], x[2]);
    (std::array::from_fn(|i| p + rot * model.platform_joint(i) - model.base_joint(i)), rot)
}

/// The angle (rad) between `u` and `n`, by acos of the normalised dot product.
fn angle(u: &Vector3<f64>, n: &Vector3<f64>) -> f64 {
    (u.dot(n) / (u.norm() * n.norm())).clamp(-1.0, 1.0).acos()
}

/// Poses of tsai2000 around case 1, turned about every axis (m, rad).
fn poses() -> Vec<[f64; 6]> {
    let mut out: Vec<[f64; 6]> = trajectory("case1").iter().step_by(10).map(|s| s.x).collect();
    for (k, s) in trajectory("case3").iter().step_by(20).enumerate() {
        let t = k as f64;
        out.push([s.x[0], s.x[1], s.x[2], 0.3 * (0.7 * t).sin(), -0.25 * (0.4 * t).cos(), 0.5 * (0.3 * t).sin()]);
    }
    out
}

/// The bends (rad) computed here agree with `limits::measure` to rounding;
/// acos loses accuracy near 0 (bends here are far from it).
fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12
}

/// Each limb's measured bend `got` is `want` (rad) to rounding, at pose `x`.
fn assert_bends(x: &[f64; 6], got: &[f64; LIMBS], want: &[f64; LIMBS]) {
    for i in 0..LIMBS {
        assert!(close(got[i], want[i]), "{x:?} limb {}: {} vs {}", i + 1, got[i], want[i]);
    }
}

/// The limits check of pose `x` (solved at rest) names the first limb whose
/// bend `want` is over `max` (rad) as its first breach, with `kind`'s bit
/// alone, or none; returns that limb (0-based).
fn assert_check(
    model: &Platform,
    ws: &mut Workspace,
    x: &[f64; 6],
    want: &[f64; LIMBS],
    max: f64,
    kind: LimitKind,
) -> Option<usize> {
    substructure::solve(model, ws, &Sample::at_rest(0.0, *x)).unwrap();
    let c = limits::check(model, x, ws.solution());
    let over = (0..LIMBS).find(|&i| want[i] > max);
    assert_eq!(c.first.map(|b| b.limb as usize - 1), over, "{x:?}");
    assert_eq!(c.flags, if over.is_some() { kind.bit() } else { 0 }, "{x:?}");
    over
}

#[test]
fn the_universal_bend_is_measured_against_the_configured_axis() {
    // Tilted towards +x by 45 deg, given with length 2 sqrt(2).
    let raw = Vector3::new(2.0, 0.0, 2.0);
    let model = tsai_with("[limits]\nuniversal_joint_max = 0.7\nuniversal_axis = [2.0, 0.0, 2.0]\n");
    let (mut differ, mut flagged) = (0, 0);
    let mut ws = Workspace::new(&model);
    for x in poses() {
        let (u, _) = limbs(&model, &x);
        let m = limits::measure(&model, model.limits(), &x);
        let want: [f64; LIMBS] = std::array::from_fn(|i| angle(&u[i], &raw));
        assert_bends(&x, &m.universal_bend, &want);
        let over = assert_check(&model, &mut ws, &x, &want, 0.7, LimitKind::UniversalJoint);
        flagged += over.is_some() as usize;
        let default_over = (0..LIMBS).find(|&i| angle(&u[i], &Vector3::z()) > 0.7);
        differ += (default_over != over) as usize;
    }
    assert!(flagged > 0, "no pose breaks the limit: the test shows nothing");
    assert!(differ > 0, "the default axis flags the same limbs: the test cannot tell the axes apart");
}

#[test]
fn the_spherical_bend_is_measured_against_the_configured_axis_turned_with_the_platform() {
    let raw = Vector3::new(0.0, -1.0, 3.0);
    let model = tsai_with("[limits]\nspherical_joint_max = 0.9\nspherical_axis = [0.0, -1.0, 3.0]\n");
    let (mut differ, mut unturned, mut flagged) = (0, 0, 0);
    let mut ws = Workspace::new(&model);
    for x in poses() {
        let (u, rot) = limbs(&model, &x);
        let n = rot * raw;
        let m = limits::measure(&model, model.limits(), &x);
        let want: [f64; LIMBS] = std::array::from_fn(|i| angle(&u[i], &n));
        assert_bends(&x, &m.spherical_bend, &want);
        unturned += (0..LIMBS).filter(|&i| !close(angle(&u[i], &raw), want[i])).count();
        let over = assert_check(&model, &mut ws, &x, &want, 0.9, LimitKind::SphericalJoint);
        flagged += over.is_some() as usize;
        differ += ((0..LIMBS).find(|&i| angle(&u[i], &(rot * Vector3::z())) > 0.9) != over) as usize;
    }
    assert!(flagged > 0, "no pose breaks the limit: the test shows nothing");
    assert!(differ > 0, "the default axis flags the same limbs: the test cannot tell the axes apart");
    assert!(unturned > 0, "no pose turns the axis: the test cannot tell a world-frame axis from it");
}

#[test]
fn the_workspace_map_classes_a_bend_past_the_configured_axis_as_a_joint_limit() {
    // A limit between the largest bend from +z and the largest from the
    // tilted axis: the map says joint_limit with the axis whose bend is
    // past it, and reachable with the other.
    let x = [-1.5, 0.0, 1.0, 0.0, 0.0, 0.0];
    let (u, _) = limbs(&tsai_with(""), &x);
    let tilted = Vector3::new(2.0, 0.0, 2.0);
    let largest = |n: &Vector3<f64>| u.iter().map(|u| angle(u, n)).fold(0.0, f64::max);
    let (from_z, from_tilted) = (largest(&Vector3::z()), largest(&tilted));
    assert!((from_z - from_tilted).abs() > 0.05, "{from_z} {from_tilted}: the axes bend the limbs alike");
    let limit = 0.5 * (from_z + from_tilted);
    let classify = |axis: &str| {
        let model = tsai_with(&format!("[limits]\nuniversal_joint_max = {limit:?}\n{axis}"));
        sgp_core::reach::classify(&model, &mut Workspace::new(&model), &x, 1e6).reach
    };
    use sgp_core::reach::Reach;
    let (on_z, on_tilted) = if from_tilted > from_z {
        (Reach::Reachable, Reach::JointLimit)
    } else {
        (Reach::JointLimit, Reach::Reachable)
    };
    assert_eq!(classify(""), on_z);
    assert_eq!(classify("universal_axis = [2.0, 0.0, 2.0]\n"), on_tilted);
}
