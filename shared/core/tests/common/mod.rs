//! Helpers shared by the integration tests: the reference data copied into
//! `tests/data/` (from `../shared/reference/`, see `tests/data/README.md`).
#![allow(dead_code)]

use std::path::PathBuf;

use proptest::prelude::*;

use nalgebra::{Matrix3, Rotation3, Vector3};

use sgp_core::platform_file::load_platform_file;
use sgp_core::trajectory::load_trajectory;
use sgp_core::{Platform, Sample};

/// This thread's allocations so far, as sgp's counting allocator counts
/// them (a test file that counts installs it as its `#[global_allocator]`).
pub fn allocations() -> u64 {
    sgp_core::alloc_count::counts().ours
}

/// The counter counts in this test binary, so that an "allocates nothing"
/// test of it can fail: loading a model allocates (its name).
pub fn assert_allocations_are_counted() {
    let before = allocations();
    let model = platform("desk6");
    assert!(allocations() > before && model.name() == "desk6", "the counting allocator is not installed");
}

/// The reference cases: (name, platform file).
pub const CASES: [(&str, &str); 10] = [
    ("case1", "tsai2000"),
    ("case2", "tsai2000"),
    ("case3", "tsai2000"),
    ("case4", "tsai2000"),
    ("case5", "tsai2000"),
    ("case6", "tsai2000"),
    ("case7", "tsai2000"),
    ("p1", "desk6"),
    ("p2", "desk6"),
    ("static", "tsai2000"),
];

pub fn data_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/data")
}

pub fn platform(name: &str) -> Platform {
    load_platform_file(&data_dir().join(format!("{name}.toml"))).unwrap()
}

pub fn trajectory(case: &str) -> Vec<Sample> {
    load_trajectory(&data_dir().join(format!("{case}.csv"))).unwrap()
}

/// A numeric CSV with a header: (header, rows).
pub fn table(file: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut rdr = csv::Reader::from_path(data_dir().join(file)).unwrap();
    let header = rdr.headers().unwrap().iter().map(str::to_string).collect();
    let rows = rdr.records().map(|r| r.unwrap().iter().map(|v| v.parse::<f64>().unwrap()).collect()).collect();
    (header, rows)
}

/// Per column: max |a - b| / max |b| (max |b| floored at `floor`). Returns the
/// worst column's (name, relative error).
pub fn worst_column(header: &[String], got: &[Vec<f64>], want: &[Vec<f64>], floor: f64) -> (String, f64) {
    assert_eq!(got.len(), want.len());
    let mut worst = (String::new(), 0.0f64);
    for c in 0..header.len() {
        let scale = want.iter().map(|r| r[c].abs()).fold(floor, f64::max);
        let err = got.iter().zip(want).map(|(g, w)| (g[c] - w[c]).abs()).fold(0.0, f64::max);
        let rel = err / scale;
        if rel > worst.1 || worst.0.is_empty() {
            worst = (header[c].clone(), rel);
        }
    }
    worst
}

/// Weights of the 8th-order central difference for the first derivative at
/// offsets -4h..4h.
pub const FD8: [f64; 9] =
    [1.0 / 280.0, -4.0 / 105.0, 1.0 / 5.0, -4.0 / 5.0, 0.0, 4.0 / 5.0, -1.0 / 5.0, 4.0 / 105.0, -1.0 / 280.0];

/// d/dt f at t by the 8th-order central difference with step h.
pub fn derivative(f: impl Fn(f64) -> f64, t: f64, h: f64) -> f64 {
    FD8.iter().enumerate().map(|(k, w)| w * f(t + (k as f64 - 4.0) * h)).sum::<f64>() / h
}

/// The home pose (the middle of the motions tested) of a reference platform.
pub fn home(plat: &str) -> [f64; 6] {
    match plat {
        "tsai2000" => [-1.5, 0.0, 1.0, 0.0, 0.0, 0.0],
        _ => [0.0, 0.0, 0.2, 0.0, 0.0, 0.0],
    }
}

/// Half-widths of the box of poses tested around `home`: 3 positions (m), 3 angles (rad).
pub fn reach(plat: &str) -> [f64; 6] {
    match plat {
        "tsai2000" => [0.25, 0.25, 0.25, 0.3, 0.3, 0.4],
        _ => [0.02, 0.02, 0.02, 0.12, 0.12, 0.2],
    }
}

/// desk6 with all six axes moving at different frequencies (exercises the
/// rotations that the paper's cases leave out).
pub fn desk6_all_axes() -> sgp_core::trajectory::HarmonicTrajectory {
    use sgp_core::trajectory::{Harmonic, HarmonicTrajectory};
    let h = |offset, a_sin, a_cos, omega| Harmonic { offset, a_sin, a_cos, ramp: 0.0, omega };
    HarmonicTrajectory {
        axes: [
            h(0.003, 0.01, 0.004, 2.1),
            h(-0.002, 0.008, -0.006, 2.9),
            h(0.2, 0.012, 0.005, 3.7),
            h(0.02, 0.1, 0.03, 2.3),
            h(-0.01, 0.09, -0.04, 3.1),
            h(0.05, 0.15, 0.05, 1.7),
        ],
    }
}

/// A_P = Rz(phi_z) Ry(phi_y) Rx(phi_x) from the pose's RPY angles, built with
/// nalgebra's axis rotations (not with the crate's own `rotation` module).
pub fn rotation(x: &[f64; 6]) -> Matrix3<f64> {
    let rx = Rotation3::from_axis_angle(&Vector3::x_axis(), x[3]);
    let ry = Rotation3::from_axis_angle(&Vector3::y_axis(), x[4]);
    let rz = Rotation3::from_axis_angle(&Vector3::z_axis(), x[5]);
    (rz * ry * rx).into_inner()
}

/// The limb vectors A_i -> B_i = p + A_P b_i - a_i at pose `x`, from the
/// model's joints alone (no solver code).
pub fn limb_vectors(model: &Platform, x: &[f64; 6]) -> [Vector3<f64>; 6] {
    let rot = rotation(x);
    let p = Vector3::new(x[0], x[1], x[2]);
    std::array::from_fn(|i| p + rot * model.platform_joint(i) - model.base_joint(i))
}

/// Reports what share of a property test's `n` cases reached the solver
/// and solved, and asserts the floors that make the test mean something (a
/// generator whose cases almost never reach the code under test proves
/// nothing).
pub fn assert_coverage(what: &str, n: usize, reached: usize, solved: usize, floors: (f64, f64)) {
    let share = |k: usize| k as f64 / n as f64;
    println!(
        "{what}: {n} cases, {:.1} % reached the solver, {:.1} % solved",
        100.0 * share(reached),
        100.0 * share(solved)
    );
    assert!(share(reached) >= floors.0, "{what}: only {reached} of {n} cases reached the solver");
    assert!(share(solved) >= floors.1, "{what}: only {solved} of {n} cases solved");
}

/// Special values injected into the garbage rows: every class of f64 that
/// is not a plain number in range.
pub const SPECIALS: [f64; 12] = [
    f64::NAN,
    -f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    0.0,
    -0.0,
    5e-324,
    f64::MIN_POSITIVE,
    f64::MAX,
    f64::MIN,
    1e300,
    -1e300,
];

/// One garbage row for `plat`: every number in a physically meaningful range
/// (t in 0..10 s, x within 1.5 reach of home, x' up to 10 reach/s, x'' up to
/// 100 reach/s^2), then each one replaced by a special value with
/// probability 1/10.
pub fn garbage_row(plat: &'static str) -> impl Strategy<Value = [f64; 19]> {
    let (h, r) = (home(plat), reach(plat));
    let field = mostly_finite;
    (
        field(0.0, 10.0),
        proptest::array::uniform6(field(-1.5, 1.5)),
        proptest::array::uniform6(field(-10.0, 10.0)),
        proptest::array::uniform6(field(-100.0, 100.0)),
    )
        .prop_map(move |(t, x, xd, xdd)| {
            let mut row = [0.0; 19];
            row[0] = t;
            // A special value stays as it is; a number in range is scaled to
            // the platform.
            let scale = |v: f64, k: usize, base: f64| {
                if is_special(v) {
                    v
                } else {
                    base + v * r[k]
                }
            };
            for k in 0..6 {
                row[1 + k] = scale(x[k], k, h[k]);
                row[7 + k] = scale(xd[k], k, 0.0);
                row[13 + k] = scale(xdd[k], k, 0.0);
            }
            row
        })
}

/// A number in lo..hi, or (with probability 1/10) one of [`SPECIALS`].
pub fn mostly_finite(lo: f64, hi: f64) -> impl Strategy<Value = f64> {
    prop_oneof![9 => lo..hi, 1 => proptest::sample::select(&SPECIALS[..])]
}

/// Whether `v` is one of [`SPECIALS`] (bit for bit).
pub fn is_special(v: f64) -> bool {
    SPECIALS.iter().any(|s| s.to_bits() == v.to_bits())
}

/// What one case of a counted property did.
#[derive(Debug, Clone, Copy)]
pub struct Reach {
    /// Its input reached the solver (passed the input checks).
    pub reached: bool,
    /// It solved.
    pub solved: bool,
}

/// Either reference platform, by name.
pub fn either_platform() -> impl Strategy<Value = &'static str> {
    any::<bool>().prop_map(|desk| if desk { "desk6" } else { "tsai2000" })
}

/// Runs `check` on `cases` values of `strategy` (a property test that fails
/// on the first failing case, as proptest's do), counts how many reached the
/// solver and solved, and holds those shares to `floors` with
/// [`assert_coverage`].
pub fn run_counted<S: Strategy>(
    what: &str,
    cases: u32,
    strategy: S,
    floors: (f64, f64),
    check: impl Fn(S::Value) -> Result<Reach, proptest::test_runner::TestCaseError>,
) {
    use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};
    let (total, reached, solved) = (AtomicUsize::new(0), AtomicUsize::new(0), AtomicUsize::new(0));
    let mut runner = proptest::test_runner::TestRunner::new(ProptestConfig { cases, ..ProptestConfig::default() });
    runner
        .run(&strategy, |v| {
            let r = check(v)?;
            total.fetch_add(1, Relaxed);
            reached.fetch_add(usize::from(r.reached), Relaxed);
            solved.fetch_add(usize::from(r.solved), Relaxed);
            Ok(())
        })
        .unwrap();
    assert_coverage(what, total.into_inner(), reached.into_inner(), solved.into_inner(), floors);
}

/// A xorshift64 generator of test inputs (seeded; no dependency).
pub struct Rng(pub u64);

impl Rng {
    /// Uniform in [-1, 1).
    pub fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}
