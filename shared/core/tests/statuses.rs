//! Every bad-input status has a sample that triggers it, through both
//! solvers, and the workspace keeps working afterwards.

mod common;

use common::{home, platform};
use sgp_core::dense::{self, DenseWorkspace};
use sgp_core::{substructure, Platform, PlatformSpec, Sample, SolveError, Status, Workspace};

fn both(model: &Platform, s: &Sample) -> (Result<(), SolveError>, Result<(), SolveError>) {
    let mut ws = Workspace::new(model);
    let mut dws = DenseWorkspace::new(model);
    let a = substructure::solve(model, &mut ws, s);
    let b = dense::solve(model, &mut dws, s);
    // The workspaces are still good for the next sample.
    let good = Sample::at_rest(0.0, if model.name() == "desk6" { home("desk6") } else { home("tsai2000") });
    substructure::solve(model, &mut ws, &good).unwrap();
    dense::solve(model, &mut dws, &good).unwrap();
    (a, b)
}

fn expect(model: &Platform, s: &Sample, status: Status) -> SolveError {
    let (a, b) = both(model, s);
    let ea = a.expect_err("substructure accepted a bad sample");
    let eb = b.expect_err("dense accepted a bad sample");
    assert_eq!(ea.status(), status, "substructure: {ea}");
    assert_eq!(eb.status(), status, "dense: {eb}");
    ea
}

#[test]
fn non_finite_input() {
    let model = platform("tsai2000");
    let base = Sample::at_rest(0.0, home("tsai2000"));
    let mut s = base;
    s.x[2] = f64::NAN;
    assert_eq!(expect(&model, &s, Status::NonFiniteInput).to_string(), "input x[2] is not finite");
    let mut s = base;
    s.xdd[5] = f64::NEG_INFINITY;
    assert_eq!(expect(&model, &s, Status::NonFiniteInput).to_string(), "input xdd[5] is not finite");
    let mut s = base;
    s.xd[0] = f64::INFINITY;
    expect(&model, &s, Status::NonFiniteInput);
    let mut s = base;
    s.t = f64::NAN;
    expect(&model, &s, Status::NonFiniteInput);
}

#[test]
fn limb_too_short() {
    // Put B_1 on A_1: p = a_1 - b_1 with no rotation.
    let model = platform("tsai2000");
    let (a, b) = (model.base_joint(0), model.platform_joint(0));
    let p = a - b;
    let e = expect(&model, &Sample::at_rest(0.0, [p.x, p.y, p.z, 0.0, 0.0, 0.0]), Status::LimbTooShort);
    assert!(matches!(e, SolveError::LimbTooShort { limb: 1, .. }), "{e}");
}

#[test]
fn out_of_stroke() {
    let mut spec: PlatformSpec = platform("tsai2000").spec();
    spec.stroke = Some([1.2, 1.5]);
    let model = Platform::new(&spec).unwrap();
    let mut x = home("tsai2000");
    x[2] = 1.8; // every limb longer than 1.5 m
    let e = expect(&model, &Sample::at_rest(0.0, x), Status::OutOfStroke);
    assert!(matches!(e, SolveError::OutOfStroke { limb: 1, .. }), "{e}");
    x[2] = 0.7; // every limb shorter than 1.2 m
    expect(&model, &Sample::at_rest(0.0, x), Status::OutOfStroke);
}

#[test]
fn limb_vertical() {
    // B_3 straight above A_3.
    let model = platform("tsai2000");
    let p = model.base_joint(2) + nalgebra::Vector3::new(0.0, 0.0, 1.2) - model.platform_joint(2);
    let e = expect(&model, &Sample::at_rest(0.0, [p.x, p.y, p.z, 0.0, 0.0, 0.0]), Status::LimbVertical);
    assert!(matches!(e, SolveError::LimbVertical { limb: 3, .. }), "{e}");
    // ... and just inside the threshold.
    let q = p + nalgebra::Vector3::new(1.2 * 0.9e-3, 0.0, 0.0);
    expect(&model, &Sample::at_rest(0.0, [q.x, q.y, q.z, 0.0, 0.0, 0.0]), Status::LimbVertical);
    // ... and just outside it, it solves.
    let q = p + nalgebra::Vector3::new(1.2 * 1.1e-3, 0.0, 0.0);
    let (a, _) = both(&model, &Sample::at_rest(0.0, [q.x, q.y, q.z, 0.0, 0.0, 0.0]));
    assert!(!matches!(a, Err(SolveError::LimbVertical { .. })), "{a:?}");
}

#[test]
fn singular_pose() {
    // The platform joints in the base plane: every limb horizontal, nothing
    // can carry the weight (u_z = 0 for all six).
    let model = platform("tsai2000");
    let mut x = home("tsai2000");
    x[2] = 0.4;
    let e = expect(&model, &Sample::at_rest(0.0, x), Status::SingularPose);
    assert!(e.condition() > sgp_core::status::MAX_CONDITION, "{e}");
    // Close to it but not on it: badly conditioned, still refused.
    x[2] = 0.4 + 1e-7;
    let e = expect(&model, &Sample::at_rest(0.0, x), Status::SingularPose);
    assert!(e.condition().is_finite(), "{e}");
}

#[test]
fn pitch_singular() {
    let model = platform("desk6");
    let mut x = home("desk6");
    x[4] = std::f64::consts::FRAC_PI_2;
    expect(&model, &Sample::at_rest(0.0, x), Status::PitchSingular);
    x[4] = -std::f64::consts::FRAC_PI_2 + 0.5e-3;
    expect(&model, &Sample::at_rest(0.0, x), Status::PitchSingular);
}

#[test]
fn non_finite_result() {
    let model = platform("tsai2000");
    let mut s = Sample::at_rest(0.0, home("tsai2000"));
    s.xd[0] = 1e200; // finite, but its square overflows
    expect(&model, &s, Status::NonFiniteResult);
}
