//! The condition number the substructure route reports (and refuses poses
//! by) against an independent computation, and the refusal threshold
//! `MAX_CONDITION` pinned from both sides at its documented 1e6.
//!
//! Independent: the 6x6 matrix whose column i is [u_i; (A_P b_i) x u_i / r]
//! (r = max_i |b_i|, the platform radius), built from the pose with
//! nalgebra's rotations, inverted explicitly by nalgebra, and its 1-norm
//! condition ||H||_1 ||H^-1||_1 (1-norm = largest column sum of |.|).

mod common;

use common::{home, limb_vectors, platform, reach, rotation, trajectory, CASES};
use nalgebra::{Matrix6, Vector3};
use proptest::prelude::*;

/// The refusal threshold as documented (docs/wire.md, docs/platforms.md: "its
/// condition number exceeds 1e6"), written out: the test must not move with
/// `sgp_core::status::MAX_CONDITION`.
const DOCUMENTED_MAX_CONDITION: f64 = 1e6;
use sgp_core::{substructure, Platform, Sample, SolveError, Workspace};

/// Rounding level of a condition number: two computations of ||H|| ||H^-1||
/// by different eliminations differ by about eps * condition relative.
/// (Measured worst: see `condition_matches_on_every_reference_sample`'s output.)
const CONDITION_ULPS: f64 = 4.0;

fn norm1(m: &Matrix6<f64>) -> f64 {
    m.column_iter().map(|c| c.abs().sum()).fold(0.0, f64::max)
}

/// The platform system H of pose `x`, independently of the solver.
fn system(model: &Platform, x: &[f64; 6]) -> Matrix6<f64> {
    let rot = rotation(x);
    let radius = (0..6).map(|i| model.platform_joint(i).norm()).fold(0.0, f64::max);
    let limbs = limb_vectors(model, x);
    let mut h = Matrix6::zeros();
    for i in 0..6 {
        let u = limbs[i].normalize();
        let arm: Vector3<f64> = (rot * model.platform_joint(i)).cross(&u) / radius;
        h.fixed_view_mut::<3, 1>(0, i).copy_from(&u);
        h.fixed_view_mut::<3, 1>(3, i).copy_from(&arm);
    }
    h
}

/// ||H||_1 ||H^-1||_1 (infinite when nalgebra cannot invert H).
fn condition(model: &Platform, x: &[f64; 6]) -> f64 {
    let h = system(model, x);
    match h.try_inverse() {
        Some(inv) => norm1(&h) * norm1(&inv),
        None => f64::INFINITY,
    }
}

/// The reported condition (from the solution, or from the error) over the
/// independent one, as a multiple of eps * condition.
fn ulps(reported: f64, want: f64) -> f64 {
    (reported - want).abs() / want / (f64::EPSILON * want)
}

/// Solves `s` and returns (reported condition, independent condition, ok?).
fn reported(model: &Platform, ws: &mut Workspace, s: &Sample) -> (f64, f64, bool) {
    let want = condition(model, &s.x);
    match substructure::solve(model, ws, s) {
        Ok(()) => (ws.solution().condition, want, true),
        Err(e @ SolveError::SingularPose { .. }) => (e.condition(), want, false),
        Err(e) => panic!("{s:?}: unexpected {e}"),
    }
}

#[test]
fn condition_matches_on_every_reference_sample() {
    let mut report = Vec::new();
    for (case, plat) in CASES {
        let model = platform(plat);
        let mut ws = Workspace::new(&model);
        let (mut worst, mut range) = (0.0f64, (f64::INFINITY, 0.0f64));
        for s in trajectory(case) {
            let (got, want, ok) = reported(&model, &mut ws, &s);
            assert!(ok, "{case} t={}: refused", s.t);
            let u = ulps(got, want);
            assert!(u <= CONDITION_ULPS, "{case} t={}: condition {got} vs {want} ({u:.1} eps * condition)", s.t);
            worst = worst.max(u);
            range = (range.0.min(want), range.1.max(want));
        }
        report.push(format!(
            "{case}: condition {:.3e} .. {:.3e}, worst error {worst:.2} eps * condition",
            range.0, range.1
        ));
    }
    println!("{}", report.join("\n"));
}

/// The pose at parameter `s` of the path from `home` straight down to the
/// pose where the platform joints lie in the base plane (every limb
/// horizontal: nothing carries the weight, H is singular).
fn descent(plat: &str, s: f64) -> [f64; 6] {
    let model = platform(plat);
    let base_z = model.base_joint(0).z;
    let joint_z = model.platform_joint(0).z;
    let mut x = home(plat);
    let z_singular = base_z - joint_z;
    x[2] += s * (z_singular - x[2]);
    x
}

/// The parameter of `path` where the independent condition crosses `level`
/// (bisection, to the last bit of s): (below, above) with condition(below) <
/// level < condition(above).
fn crossing(model: &Platform, path: impl Fn(f64) -> [f64; 6], level: f64) -> (f64, f64) {
    let (mut lo, mut hi) = (0.0, 1.0);
    assert!(condition(model, &path(lo)) < level && condition(model, &path(hi)) > level);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if condition(model, &path(mid)) < level {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    (lo, hi)
}

#[test]
fn the_threshold_sits_at_max_condition() {
    // Just below (1e6 / 1.001) the pose solves, just above (1e6 * 1.001) it
    // is refused: moving MAX_CONDITION by more than 0.1 % either way, or
    // computing the condition another way, fails here.
    for plat in ["tsai2000", "desk6"] {
        let model = platform(plat);
        let mut ws = Workspace::new(&model);
        let path = |s| descent(plat, s);
        for (level, want_ok) in [(DOCUMENTED_MAX_CONDITION / 1.001, true), (DOCUMENTED_MAX_CONDITION * 1.001, false)] {
            let (lo, hi) = crossing(&model, path, level);
            let at = if want_ok { lo } else { hi };
            let (got, want, ok) = reported(&model, &mut ws, &Sample::at_rest(0.0, path(at)));
            println!(
                "{plat}: at s = {at:.15}, independent condition {want:.6e}, reported {got:.6e} ({:.2} eps * condition), ok {ok}",
                ulps(got, want)
            );
            assert_eq!(
                ok, want_ok,
                "{plat}: condition {got:e} (independent {want:e}), threshold {DOCUMENTED_MAX_CONDITION:e}"
            );
            assert!(
                ulps(got, want) <= CONDITION_ULPS,
                "{plat}: condition {got} vs {want}: {:.1} eps * condition",
                ulps(got, want)
            );
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    /// Random poses in twice the tested box (some of them refused).
    #[test]
    fn condition_matches_on_random_poses(
        desk in any::<bool>(),
        offsets in proptest::array::uniform6(-2.0..2.0f64),
    ) {
        let plat = if desk { "desk6" } else { "tsai2000" };
        let model = platform(plat);
        let (h, r) = (home(plat), reach(plat));
        let x: [f64; 6] = std::array::from_fn(|k| h[k] + offsets[k] * r[k]);
        let mut ws = Workspace::new(&model);
        let s = Sample::at_rest(0.0, x);
        let want = condition(&model, &x);
        match substructure::solve(&model, &mut ws, &s) {
            Ok(()) => {
                let got = ws.solution().condition;
                prop_assert!(ulps(got, want) <= CONDITION_ULPS, "{x:?}: {got} vs {want}");
            }
            Err(e @ SolveError::SingularPose { .. }) => {
                let got = e.condition();
                prop_assert!(ulps(got, want) <= CONDITION_ULPS, "{x:?}: {got} vs {want}");
            }
            // Limbs vertical or out of reach: no condition computed.
            Err(e) => prop_assert!(e.condition().is_nan()),
        }
    }
}
