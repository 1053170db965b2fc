//! The `[limits]` table: parsing and validation (key and line), the hash
//! (unchanged without limits, extended with them), and every limit kind
//! against values computed independently of `sgp_core::limits`.

mod common;

use common::{data_dir, platform, trajectory};
use nalgebra::Vector3;
use proptest::prelude::*;
use sgp_core::identity::{canonical_bytes, content_hash};
use sgp_core::limits::{self, segment_distance, LimitKind};
use sgp_core::platform_file::{parse_platform, PlatformError};
use sgp_core::{substructure, Platform, Sample, Workspace};

fn text(name: &str) -> String {
    std::fs::read_to_string(data_dir().join(name)).unwrap()
}

/// tsai2000.toml with `table` appended.
fn tsai_with(table: &str) -> Result<Platform, PlatformError> {
    parse_platform(&format!("{}\n{table}", text("tsai2000.toml")), "lim.toml")
}

/// The key and 1-based line of an `Invalid` error.
fn key_and_line(e: PlatformError) -> (String, usize) {
    match e {
        PlatformError::Invalid { line, source, .. } => (source.key().to_string(), line),
        other => panic!("expected Invalid, got {other}"),
    }
}

#[test]
fn a_full_limits_table_is_read_and_validated() {
    let m = platform("desk6_limits");
    let l = m.limits().expect("limits");
    assert_eq!(l.force, Some([-30.0, 40.0]));
    assert_eq!(l.speed, Some(0.6));
    assert_eq!(l.universal_joint, Some(0.8));
    assert_eq!(l.spherical_joint, Some(0.9));
    assert_eq!(l.universal_axis, [0.0, 0.0, 1.0], "normalized");
    assert_eq!(l.limb_distance, Some(0.044));
    let t = tsai_with("[limits]\nforce_max = 20.0\n").unwrap();
    assert_eq!(t.limits().unwrap().force, Some([-20.0, 20.0]));
    assert_eq!(t.limits().unwrap().speed, None);
    // The spec round-trips.
    assert_eq!(Platform::new(&m.spec()).unwrap(), m);
    assert!(platform("tsai2000").limits().is_none());
}

#[test]
fn a_bad_limit_names_its_key_and_line() {
    let base_lines = text("tsai2000.toml").lines().count() + 1;
    let cases = [
        ("speed_max = 0.0", "limits.speed_max"),
        ("speed_max = -1.0", "limits.speed_max"),
        ("force_max = nan", "limits.force_max"),
        ("force = [5.0, 1.0]", "limits.force"),
        ("universal_joint_max = 4.0", "limits.universal_joint_max"),
        ("spherical_joint_max = 0.0", "limits.spherical_joint_max"),
        ("spherical_axis = [0.0, 0.0, 0.0]", "limits.spherical_axis"),
        ("universal_axis = [0.0, inf, 1.0]", "limits.universal_axis[1]"),
        ("limb_distance_min = -0.1", "limits.limb_distance_min"),
    ];
    for (line, key) in cases {
        let e = tsai_with(
            &format!("[limits]\nforce_max = 20.0\n{line}\n").replace("force_max = 20.0\nforce_max", "force_max"),
        );
        let e = e.expect_err(line);
        let msg = e.to_string();
        let (k, at) = key_and_line(e);
        assert_eq!(k, key, "{line}: {msg}");
        let want = if line.starts_with("force_max") { base_lines + 2 } else { base_lines + 3 };
        assert_eq!(at, want, "{line}: {msg}");
        assert!(msg.contains(&format!("`{key}`")), "{msg}");
    }
    // Both force forms: refused, at the second.
    let e = tsai_with("[limits]\nforce_max = 20.0\nforce = [-1.0, 1.0]\n").unwrap_err();
    let msg = e.to_string();
    assert_eq!(key_and_line(e), ("limits.force".to_string(), base_lines + 3), "{msg}");
    // An unknown key is a syntax error that names it, at its line.
    let e = tsai_with("[limits]\ntorque_max = 3.0\n").unwrap_err();
    assert!(matches!(&e, PlatformError::Syntax { line, .. } if *line == base_lines + 2), "{e}");
    assert!(e.to_string().contains("unknown field `torque_max`"), "{e}");
}

#[test]
fn the_hash_is_unchanged_without_limits_and_extended_with_them() {
    let plain = platform("tsai2000");
    let limited = tsai_with("[limits]\nforce_max = 20.0\nspherical_axis = [0.0, 0.0, 3.0]\n").unwrap();
    let (a, b) = (canonical_bytes(&plain), canonical_bytes(&limited));
    assert_eq!(a.len(), 481);
    assert_eq!(&b[..481], &a[..], "the limits are appended, nothing before them changes");
    // The documented row 10, written out by hand.
    let mut row = vec![1u8, 1];
    for v in [-20.0f64, 20.0] {
        row.extend_from_slice(&v.to_le_bytes());
    }
    row.extend([0u8, 0, 0]);
    for v in [0.0f64, 0.0, 1.0, 0.0, 0.0, 1.0] {
        row.extend_from_slice(&v.to_le_bytes());
    }
    row.push(0);
    assert_eq!(&b[481..], &row[..]);
    assert_ne!(content_hash(&plain), content_hash(&limited));
    // Pinned (and equal to client/python/sgp/identity.py's, its test compares them).
    assert_eq!(
        content_hash(&platform("tsai2000_limits")).to_string(),
        "3aee4690a912eeac47bd6df9841ad70ba599268ab22556a3cc889d08bc0bf4b2"
    );
    assert_eq!(
        content_hash(&platform("desk6_limits")).to_string(),
        "3132459b2a9a2aa31f62d44a38efbb1e40e1b7665eb5b4890ff9dc9fc9974f26"
    );
    // Every limit value changes the hash.
    let variants = [
        "force_max = 21.0",
        "force = [-20.0, 21.0]",
        "force_max = 20.0\nspeed_max = 1.0",
        "force_max = 20.0\nuniversal_joint_max = 1.0",
        "force_max = 20.0\nspherical_joint_max = 1.0",
        "force_max = 20.0\nlimb_distance_min = 0.1",
        "force_max = 20.0\nuniversal_axis = [0.0, 0.1, 1.0]",
        "force_max = 20.0\nspherical_axis = [0.1, 0.0, 1.0]",
    ];
    let mut seen = std::collections::HashSet::new();
    seen.insert(content_hash(&limited));
    seen.insert(content_hash(&tsai_with("[limits]\nforce_max = 20.0\n").unwrap()));
    for v in variants {
        assert!(seen.insert(content_hash(&tsai_with(&format!("[limits]\n{v}\n")).unwrap())), "{v}");
    }
}

/// Every sample of `case` on `model`, solved: (sample, solution).
fn solved(model: &Platform, case: &str) -> Vec<(Sample, sgp_core::Solution)> {
    let mut ws = Workspace::new(model);
    trajectory(case)
        .into_iter()
        .map(|s| {
            substructure::solve(model, &mut ws, &s).unwrap();
            (s, *ws.solution())
        })
        .collect()
}

#[test]
fn force_and_speed_limits_flag_exactly_the_samples_past_them() {
    let model = tsai_with("[limits]\nforce = [-12.0, 14.0]\nspeed_max = 0.9\n").unwrap();
    let (mut forces, mut speeds) = (0, 0);
    for (s, sol) in solved(&model, "case1") {
        let c = limits::check(&model, &s.x, &sol);
        let over_f = sol.tau.iter().position(|&t| !(-12.0..=14.0).contains(&t));
        let over_v = sol.d_dot.iter().position(|v| v.abs() > 0.9);
        assert_eq!(c.flags & LimitKind::Force.bit() != 0, over_f.is_some(), "t = {}", s.t);
        assert_eq!(c.flags & LimitKind::Speed.bit() != 0, over_v.is_some(), "t = {}", s.t);
        assert_eq!(c.flags & !(LimitKind::Force.bit() | LimitKind::Speed.bit()), 0);
        let first = c.first;
        match (over_f, over_v) {
            (Some(i), _) => {
                forces += 1;
                assert_eq!(first.map(|b| (b.kind, b.limb, b.value)), Some((LimitKind::Force, i as u8 + 1, sol.tau[i])));
            }
            (None, Some(i)) => {
                assert_eq!(
                    first.map(|b| (b.kind, b.limb, b.value)),
                    Some((LimitKind::Speed, i as u8 + 1, sol.d_dot[i]))
                );
            }
            (None, None) => assert!(c.is_clear() && first.is_none()),
        }
        speeds += over_v.is_some() as usize;
    }
    assert!(forces > 0 && speeds > 0, "the limits are reached on case 1: {forces} {speeds}");
}

#[test]
fn the_universal_joint_bend_is_the_limb_tilt_theta_with_the_default_axis() {
    let model = tsai_with("[limits]\nuniversal_joint_max = 1.2\n").unwrap();
    let mut ws = Workspace::new(&model);
    let mut flagged = 0;
    for s in trajectory("case1") {
        substructure::solve(&model, &mut ws, &s).unwrap();
        let m = limits::measure(&model, model.limits(), &s.x);
        let c = limits::check(&model, &s.x, ws.solution());
        for i in 0..6 {
            let theta = ws.limb(i).theta();
            assert!(
                (m.universal_bend[i] - theta).abs() <= 4.0 * f64::EPSILON * theta,
                "{} vs {theta}",
                m.universal_bend[i]
            );
        }
        let over = (0..6).find(|&i| m.universal_bend[i] > 1.2);
        assert_eq!(c.first.map(|b| b.limb as usize - 1), over);
        assert_eq!(c.flags, if over.is_some() { LimitKind::UniversalJoint.bit() } else { 0 });
        flagged += over.is_some() as usize;
    }
    assert!(flagged > 0);
}

#[test]
fn the_joint_bends_of_a_hand_computed_pose() {
    // tsai2000 at p = (-1.5, 0, 1), pitch q = 0.2 rad: A_P = Ry(q), limb 1
    // from a_1 = (-2.12, 1.374, 0) to B_1 = p + Ry(q) b_1, b_1 = (0.17, 0.595, -0.4).
    let q: f64 = 0.2;
    let (s, c) = q.sin_cos();
    let b1 = Vector3::new(-1.5 + 0.17 * c - 0.4 * s, 0.595, 1.0 - 0.17 * s - 0.4 * c);
    let e = b1 - Vector3::new(-2.12, 1.374, 0.0);
    let universal = (e.z / e.norm()).acos();
    let spherical = ((e.x * s + e.z * c) / e.norm()).acos();
    let model = tsai_with("[limits]\nspherical_joint_max = 1.0\n").unwrap();
    let m = limits::measure(&model, model.limits(), &[-1.5, 0.0, 1.0, 0.0, q, 0.0]);
    assert!((m.universal_bend[0] - universal).abs() < 1e-15, "{} {universal}", m.universal_bend[0]);
    assert!((m.spherical_bend[0] - spherical).abs() < 1e-15, "{} {spherical}", m.spherical_bend[0]);
    assert!((spherical - universal).abs() > 0.1, "the pitch moves the platform normal");
    // A neutral axis along limb 1 itself (platform frame) bends it by 0.
    let axis = nalgebra::Rotation3::from_euler_angles(0.0, q, 0.0).inverse() * e;
    let model = tsai_with(&format!(
        "[limits]\nspherical_joint_max = 1.0\nspherical_axis = [{:?}, {:?}, {:?}]\n",
        axis.x, axis.y, axis.z
    ))
    .unwrap();
    let m = limits::measure(&model, model.limits(), &[-1.5, 0.0, 1.0, 0.0, q, 0.0]);
    assert!(m.spherical_bend[0] < 1e-7, "{}", m.spherical_bend[0]);
}

#[test]
fn the_spherical_joint_limit_flags_the_bent_limb() {
    let model = tsai_with("[limits]\nspherical_joint_max = 1.0\n").unwrap();
    let x = [-1.5, 0.0, 1.0, 0.0, 0.2, 0.0];
    let mut ws = Workspace::new(&model);
    substructure::solve(&model, &mut ws, &Sample::at_rest(0.0, x)).unwrap();
    let m = limits::measure(&model, model.limits(), &x);
    let c = limits::check(&model, &x, ws.solution());
    let over: Vec<usize> = (0..6).filter(|&i| m.spherical_bend[i] > 1.0).collect();
    assert!(!over.is_empty() && over.len() < 6, "{m:?}");
    assert_eq!(c.flags, LimitKind::SphericalJoint.bit());
    assert_eq!(c.first.unwrap().limb as usize, over[0] + 1);
    assert_eq!(c.first.unwrap().value, m.spherical_bend[over[0]]);
}

#[test]
fn the_collision_limit_is_the_distance_of_neighbouring_limbs() {
    // Limbs 1 and 2 of tsai2000 start 0.3 m apart at the base and diverge:
    // their distance is |a_1 - a_2| all along case 1.
    let model = tsai_with("[limits]\nlimb_distance_min = 0.31\n").unwrap();
    let gap = (model.base_joint(0) - model.base_joint(1)).norm();
    for (s, sol) in solved(&model, "case1") {
        let c = limits::check(&model, &s.x, &sol);
        let first = c.first.expect("limbs 1 and 2 are closer than 0.31 m");
        assert_eq!((c.flags, first.kind, first.limb), (LimitKind::Collision.bit(), LimitKind::Collision, 1));
        assert!((first.value - gap).abs() < 1e-15, "{} vs {gap}", first.value);
    }
    let model = tsai_with("[limits]\nlimb_distance_min = 0.29\n").unwrap();
    for (s, sol) in solved(&model, "case1") {
        assert!(limits::check(&model, &s.x, &sol).is_clear());
    }
}

#[test]
fn a_platform_without_limits_checks_nothing() {
    let model = platform("tsai2000");
    for (s, sol) in solved(&model, "case6") {
        assert_eq!(limits::check(&model, &s.x, &sol), limits::LimitCheck::default());
    }
}

proptest! {
    /// The segment distance against a brute-force search over both
    /// segments' parameters: never above it, and below it by at most what
    /// the search's step can miss.
    #[test]
    fn segment_distance_is_the_minimum_over_both_segments(
        p in prop::array::uniform12(-1.0f64..1.0),
    ) {
        let v = |k: usize| Vector3::new(p[k], p[k + 1], p[k + 2]);
        let (p0, p1, q0, q1) = (v(0), v(3), v(6), v(9));
        let exact = segment_distance(&p0, &p1, &q0, &q1);
        let n = 200;
        let mut brute = f64::INFINITY;
        for i in 0..=n {
            let a = p0 + (p1 - p0) * (i as f64 / n as f64);
            for j in 0..=n {
                brute = brute.min((a - (q0 + (q1 - q0) * (j as f64 / n as f64))).norm());
            }
        }
        let step = ((p1 - p0).norm() + (q1 - q0).norm()) / n as f64;
        prop_assert!(exact <= brute + 1e-12, "{exact} > {brute}");
        prop_assert!(brute - exact <= step, "{exact} vs {brute}");
    }
}

/// A value equal to its limit is within it (a retimed motion sits exactly
/// on its limits): for `force_max`, `force = [min, max]`, `speed_max`, the
/// joint bends and the limb distance, a limit set to the sample's own value
/// is clear, and the next representable value inward breaks it.
#[test]
fn a_value_exactly_on_its_limit_is_within_it_and_one_ulp_past_is_not() {
    let (s, sol) = solved(&Platform::preset("tsai2000").unwrap(), "case1")[37];
    let m = limits::measure(&platform("tsai2000"), None, &s.x);
    let (tau_hi, tau_lo) =
        (sol.tau.iter().fold(f64::MIN, |a, &b| a.max(b)), sol.tau.iter().fold(f64::MAX, |a, &b| a.min(b)));
    let tau_abs = sol.tau.iter().fold(0.0f64, |a, &b| a.max(b.abs()));
    let speed = sol.d_dot.iter().fold(0.0f64, |a, &b| a.max(b.abs()));
    let ubend = m.universal_bend.iter().fold(0.0f64, |a, &b| a.max(b));
    let sbend = m.spherical_bend.iter().fold(0.0f64, |a, &b| a.max(b));
    let gap = m.neighbour_distance.iter().fold(f64::MAX, |a, &b| a.min(b));
    let inward = |v: f64| f64::from_bits(v.to_bits() - 1); // next value towards 0 (v > 0)
    let outward = |v: f64| f64::from_bits(v.to_bits() + 1);
    let cases: Vec<(String, LimitKind, String)> = vec![
        (format!("force_max = {tau_abs:?}"), LimitKind::Force, format!("force_max = {:?}", inward(tau_abs))),
        (
            format!("force = [{tau_lo:?}, {tau_hi:?}]"),
            LimitKind::Force,
            format!("force = [{tau_lo:?}, {:?}]", if tau_hi > 0.0 { inward(tau_hi) } else { outward(tau_hi) }),
        ),
        (
            format!("force = [{tau_lo:?}, {tau_hi:?}]"),
            LimitKind::Force,
            format!("force = [{:?}, {tau_hi:?}]", if tau_lo > 0.0 { outward(tau_lo) } else { inward(tau_lo) }),
        ),
        (format!("speed_max = {speed:?}"), LimitKind::Speed, format!("speed_max = {:?}", inward(speed))),
        (
            format!("universal_joint_max = {ubend:?}"),
            LimitKind::UniversalJoint,
            format!("universal_joint_max = {:?}", inward(ubend)),
        ),
        (
            format!("spherical_joint_max = {sbend:?}"),
            LimitKind::SphericalJoint,
            format!("spherical_joint_max = {:?}", inward(sbend)),
        ),
        (
            format!("limb_distance_min = {gap:?}"),
            LimitKind::Collision,
            format!("limb_distance_min = {:?}", outward(gap)),
        ),
    ];
    for (on, kind, past) in cases {
        let model = tsai_with(&format!("[limits]\n{on}\n")).unwrap();
        let c = limits::check(&model, &s.x, &sol);
        assert!(c.is_clear(), "`{on}`: a value equal to the limit must be within it, got {c:?}");
        let model = tsai_with(&format!("[limits]\n{past}\n")).unwrap();
        let c = limits::check(&model, &s.x, &sol);
        assert_eq!(c.flags, kind.bit(), "`{past}`: one ulp past must break {kind:?}");
    }
}
