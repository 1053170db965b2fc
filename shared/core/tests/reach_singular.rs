//! The workspace map's classes of the poses where the solve fails, each
//! class from a pose that truly fails that way (the random boxes of
//! `tests/reach.rs` never hit an exactly singular pose): tsai2000 at its
//! singular height, where every limb lies in the base plane and nothing
//! holds the platform up (`near_singular`, with an infinite or huge
//! condition number, whatever the map's threshold); a pitch of 90 deg and a
//! vertical limb (`infeasible`); a limb past its stroke (`out_of_stroke`).

mod common;

use common::{data_dir, platform};
use nalgebra::{Rotation3, Vector3};
use sgp_core::platform_file::parse_platform;
use sgp_core::reach::{classify, classify_all, Reach, DEFAULT_MAX_CONDITION};
use sgp_core::status::MAX_CONDITION;
use sgp_core::{substructure, Platform, Sample, Status, Workspace, LIMBS};

/// The limb vectors B_i - A_i (m) at pose `x`.
fn limbs(model: &Platform, x: &[f64; 6]) -> [Vector3<f64>; LIMBS] {
    let rot = Rotation3::from_euler_angles(x[3], x[4], x[5]);
    let p = Vector3::new(x[0], x[1], x[2]);
    std::array::from_fn(|i| p + rot * model.platform_joint(i) - model.base_joint(i))
}

fn status_of(model: &Platform, x: &[f64; 6]) -> Status {
    let mut ws = Workspace::new(model);
    substructure::solve(model, &mut ws, &Sample::at_rest(0.0, *x)).map_or_else(|e| e.status(), |()| Status::Ok)
}

/// tsai2000's platform joints are 0.4 m below its frame: at z = 0.4 m,
/// level, they lie in the base plane.
const SINGULAR_Z: f64 = 0.4;

#[test]
fn the_singular_height_is_near_singular_at_every_threshold() {
    let model = platform("tsai2000");
    let at = |x: f64, y: f64| [x, y, SINGULAR_Z, 0.0, 0.0, 0.0];
    for (x, y) in [(-1.5, 0.0), (-1.0, 0.3), (-2.0, -0.4)] {
        let pose = at(x, y);
        // Independently of the solver: every limb is horizontal, so no limb
        // force has a vertical part and gravity cannot be held.
        assert!(limbs(&model, &pose).iter().all(|u| u.z == 0.0 && u.norm() > 0.1), "{pose:?}");
        assert_eq!(status_of(&model, &pose), Status::SingularPose, "{pose:?}");
        for threshold in [1.0, DEFAULT_MAX_CONDITION, MAX_CONDITION, 1e300] {
            let cell = classify(&model, &mut Workspace::new(&model), &pose, threshold);
            assert_eq!(cell.reach, Reach::NearSingular, "{pose:?} at threshold {threshold}");
            assert!(cell.condition > MAX_CONDITION, "{pose:?}: condition {}", cell.condition);
        }
    }
    // A map through the singular height: the slice there is near-singular
    // throughout, those beside it are not.
    let poses: Vec<[f64; 6]> = [SINGULAR_Z - 0.1, SINGULAR_Z, SINGULAR_Z + 0.1]
        .iter()
        .flat_map(|&z| (0..5).map(move |k| [-1.5 + 0.1 * k as f64, 0.0, z, 0.0, 0.0, 0.0]))
        .collect();
    let cells = classify_all(&model, &poses, DEFAULT_MAX_CONDITION, 2);
    for (p, c) in poses.iter().zip(&cells) {
        let singular = p[2] == SINGULAR_Z;
        assert_eq!(c.reach == Reach::NearSingular, singular, "{p:?}: {}", c.reach.name());
    }
}

#[test]
fn a_badly_conditioned_solved_pose_is_near_singular_only_past_the_threshold() {
    // Just off the singular height the pose solves, badly conditioned.
    let model = platform("tsai2000");
    let pose = [-1.5, 0.0, SINGULAR_Z + 1e-4, 0.0, 0.0, 0.0];
    let mut ws = Workspace::new(&model);
    substructure::solve(&model, &mut ws, &Sample::at_rest(0.0, pose)).unwrap();
    let condition = ws.solution().condition;
    assert!(condition > DEFAULT_MAX_CONDITION && condition < MAX_CONDITION, "{condition}");
    let class = |t: f64| classify(&model, &mut Workspace::new(&model), &pose, t);
    assert_eq!(class(condition * 0.5).reach, Reach::NearSingular);
    assert_eq!(class(condition * 2.0).reach, Reach::Reachable);
    assert_eq!(class(condition * 2.0).condition, condition);
}

#[test]
fn other_failures_are_infeasible_and_a_stroke_is_out_of_stroke() {
    let model = platform("tsai2000");
    let classify1 = |m: &Platform, x: [f64; 6]| classify(m, &mut Workspace::new(m), &x, DEFAULT_MAX_CONDITION).reach;
    // Pitch at 90 deg: the roll-pitch-yaw rates are singular.
    let pitch = [-1.5, 0.0, 1.0, 0.0, std::f64::consts::FRAC_PI_2, 0.0];
    assert_eq!(status_of(&model, &pitch), Status::PitchSingular);
    assert_eq!(classify1(&model, pitch), Reach::Infeasible);
    // Limb 5 vertical: B_5 straight above a_5 = (0, -0.15, 0).
    let b5 = model.platform_joint(4);
    let vertical = [-b5.x, -0.15 - b5.y, 1.0, 0.0, 0.0, 0.0];
    let u5 = limbs(&model, &vertical)[4];
    assert!(u5.x.hypot(u5.y) < 1e-15 && u5.z > 0.5, "{u5:?}");
    assert_eq!(status_of(&model, &vertical), Status::LimbVertical);
    assert_eq!(classify1(&model, vertical), Reach::Infeasible);
    // A stroke [0.7, 1.7] m and a pose whose limbs are all longer.
    let text = std::fs::read_to_string(data_dir().join("tsai2000.toml")).unwrap();
    let stroked = parse_platform(&text.replace("[limb]\n", "[limb]\nstroke = [0.7, 1.7]\n"), "s.toml").unwrap();
    let far = [-1.5, 0.0, 2.5, 0.0, 0.0, 0.0];
    assert!(limbs(&stroked, &far).iter().all(|u| u.norm() > 1.7));
    assert_eq!(status_of(&stroked, &far), Status::OutOfStroke);
    assert_eq!(classify1(&stroked, far), Reach::OutOfStroke);
    // The same pose without a stroke is reachable: the class is the stroke's.
    assert_eq!(classify1(&model, far), Reach::Reachable);
}
