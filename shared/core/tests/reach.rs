//! The workspace map's classification (`sgp_core::reach`) against single
//! solves: for random poses around both reference platforms' workspaces
//! (with a stroke and `[limits]`), the class is what `substructure::solve`
//! and `limits::check` say of the pose at rest, and the threaded map is the
//! one-thread map.

mod common;

use common::platform;
use proptest::prelude::*;
use sgp_core::limits::{self, LimitKind};
use sgp_core::reach::{axis, classify, classify_all, Reach, DEFAULT_MAX_CONDITION};
use sgp_core::{substructure, Platform, Sample, Status, Workspace};

/// The class of pose `x` derived from a single solve, independently of `classify`.
fn by_solve(model: &Platform, x: &[f64; 6], max_condition: f64) -> (Reach, Status) {
    let mut ws = Workspace::new(model);
    match substructure::solve(model, &mut ws, &Sample::at_rest(0.0, *x)) {
        Err(e) => {
            let r = match e.status() {
                Status::OutOfStroke => Reach::OutOfStroke,
                Status::SingularPose => Reach::NearSingular,
                _ => Reach::Infeasible,
            };
            (r, e.status())
        }
        Ok(()) => {
            let sol = ws.solution();
            let c = limits::check(model, x, sol);
            let joint = LimitKind::UniversalJoint.bit() | LimitKind::SphericalJoint.bit();
            let r = if sol.condition > max_condition {
                Reach::NearSingular
            } else if c.flags & joint != 0 {
                Reach::JointLimit
            } else if c.flags & LimitKind::Collision.bit() != 0 {
                Reach::Collision
            } else if c.flags & LimitKind::Force.bit() != 0 {
                Reach::ForceLimit
            } else {
                Reach::Reachable
            };
            (r, Status::Ok)
        }
    }
}

/// A box of poses around each platform's workspace: (centre, half-widths).
fn pose_box(name: &str) -> ([f64; 6], [f64; 6]) {
    match name {
        "tsai2000_limits" => ([-1.5, 0.0, 1.1, 0.0, 0.0, 0.0], [1.9, 1.9, 0.5, 0.6, 0.6, 0.8]),
        _ => ([0.0, 0.0, 0.2, 0.0, 0.0, 0.0], [0.2, 0.2, 0.08, 0.8, 0.8, 0.8]),
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]
    #[test]
    fn the_class_is_what_a_single_solve_says(
        which in 0usize..2,
        u in prop::array::uniform6(-1.0f64..1.0),
        threshold in prop::sample::select(vec![DEFAULT_MAX_CONDITION, 30.0, 1e6]),
    ) {
        let name = ["tsai2000_limits", "desk6_limits"][which];
        let model = platform(name);
        let (c, h) = pose_box(name);
        let x: [f64; 6] = std::array::from_fn(|k| c[k] + h[k] * u[k]);
        let cell = classify(&model, &mut Workspace::new(&model), &x, threshold);
        let (want, status) = by_solve(&model, &x, threshold);
        prop_assert_eq!(cell.reach, want, "{} at {:?} ({})", name, x, status);
        // Reachable: solved, within every limit; anything else is not.
        let mut ws = Workspace::new(&model);
        let ok = substructure::solve(&model, &mut ws, &Sample::at_rest(0.0, x)).is_ok();
        let clear = ok && limits::check(&model, &x, ws.solution()).is_clear() && ws.solution().condition <= threshold;
        prop_assert_eq!(cell.reach == Reach::Reachable, clear);
    }
}

#[test]
fn every_class_occurs_and_the_threaded_map_is_the_one_thread_map() {
    let mut seen = std::collections::BTreeSet::new();
    // Limbs 1 and 2 of tsai2000 are 0.3 m apart at the base: a collision
    // limit above that shows everywhere the joint limits leave free.
    let text = std::fs::read_to_string(common::data_dir().join("tsai2000.toml")).unwrap();
    let close =
        sgp_core::platform_file::parse_platform(&format!("{text}\n[limits]\nlimb_distance_min = 0.31\n"), "c").unwrap();
    let models = [
        ("tsai2000_limits", platform("tsai2000_limits")),
        ("desk6_limits", platform("desk6_limits")),
        ("tsai2000_limits", close),
    ];
    for (name, model) in models {
        let (c, h) = pose_box(name);
        let (xs, ys, rolls) =
            (axis(c[0] - h[0], c[0] + h[0], 41), axis(c[1] - h[1], c[1] + h[1], 37), axis(-0.6, 0.6, 5));
        let mut poses = Vec::new();
        for &r in &rolls {
            for &z in &[c[2] - 0.5 * h[2], c[2], c[2] + h[2]] {
                for &y in &ys {
                    for &x in &xs {
                        poses.push([x, y, z, r, 0.5 * r, 0.0]);
                    }
                }
            }
        }
        let one = classify_all(&model, &poses, DEFAULT_MAX_CONDITION, 1);
        for threads in [2, 3, 7] {
            let many = classify_all(&model, &poses, DEFAULT_MAX_CONDITION, threads);
            assert_eq!(format!("{one:?}"), format!("{many:?}"), "{name}: {threads} threads");
        }
        seen.extend(one.iter().map(|c| c.reach));
    }
    for r in [Reach::Reachable, Reach::OutOfStroke, Reach::NearSingular, Reach::JointLimit, Reach::Collision] {
        assert!(seen.contains(&r), "no {} point: {seen:?}", r.name());
    }
}

#[test]
fn the_axis_ends_exactly_at_its_bounds() {
    let a = axis(-1.3, 2.7, 7);
    assert_eq!((a[0], a[6], a.len()), (-1.3, 2.7, 7));
    assert_eq!(axis(0.5, 1.0, 1), vec![0.5]);
    assert!(axis(0.0, 1.0, 0).is_empty());
}

/// A pose that breaks several limits is classed by the first of joint,
/// collision, force: on tsai2000 with a collision limit above its base
/// limbs' 0.3 m and a force limit below its static loads, nearly every pose
/// of the grid breaks both of the last two (673 of 675), and most of those
/// a universal joint too (647): the reference platforms' own limits almost
/// never break two at once, so the property test above does not reach
/// this order.
#[test]
fn a_pose_breaking_several_limits_is_classed_by_the_first_in_order() {
    let text = std::fs::read_to_string(common::data_dir().join("tsai2000.toml")).unwrap();
    let limits = "[limits]\nlimb_distance_min = 0.31\nforce_max = 1.0\nuniversal_joint_max = 1.2\n";
    let model = sgp_core::platform_file::parse_platform(&format!("{text}\n{limits}"), "test").unwrap();
    let (c, h) = pose_box("tsai2000_limits");
    let (mut both, mut all_three) = (0, 0);
    let mut ws = Workspace::new(&model);
    for &x in &axis(c[0] - h[0], c[0] + h[0], 15) {
        for &y in &axis(c[1] - h[1], c[1] + h[1], 15) {
            for &roll in &axis(-0.6, 0.6, 3) {
                let pose = [x, y, c[2], roll, 0.0, 0.0];
                let cell = classify(&model, &mut ws, &pose, DEFAULT_MAX_CONDITION);
                assert_eq!(cell.reach, by_solve(&model, &pose, DEFAULT_MAX_CONDITION).0, "{pose:?}");
                let mut w = Workspace::new(&model);
                if substructure::solve(&model, &mut w, &Sample::at_rest(0.0, pose)).is_ok() {
                    let flags = limits::check(&model, &pose, w.solution()).flags;
                    let has = |k: LimitKind| flags & k.bit() != 0;
                    let conditioned = w.solution().condition <= DEFAULT_MAX_CONDITION;
                    if conditioned && has(LimitKind::Collision) && has(LimitKind::Force) {
                        both += 1;
                        let joint = has(LimitKind::UniversalJoint) || has(LimitKind::SphericalJoint);
                        all_three += usize::from(joint);
                        let want = if joint { Reach::JointLimit } else { Reach::Collision };
                        assert_eq!(cell.reach, want, "{pose:?}");
                    }
                }
            }
        }
    }
    assert!(both > all_three && all_three > 0, "{both} poses break collision and force, {all_three} a joint too");
}
