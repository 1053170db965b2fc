//! A fuzz harness over the daemon's request handler (`Physics`, the whole
//! request path without the IPC): requests of every kind (inverse, forward,
//! fk) with windows of 1 to 8 samples, from arbitrary bytes, every f64
//! class, plausible motions with bytes overwritten. Invariants: no panic; a
//! known status on every answer; finite outputs when the status is ok and
//! zeros otherwise (but the pose `assembly_mode` reports); seq, tag, kind,
//! count and each t echoed; and the workspaces still give the exact answers
//! to good requests afterwards (inverse, and fk from cold, bit for bit
//! against a fresh handler). `arbitrary_windows` counts the samples that
//! reach a solver and that solve, and fails below a floor.
//!
//! Runs 3000 cases per property in CI; longer on demand:
//! `PROPTEST_CASES=1000000 cargo test --release -p sgp-ipc --test fuzz_handler`.

#[path = "../../core/tests/common/mod.rs"]
mod common;

use common::{home, platform, reach};
use proptest::prelude::*;
use sgp_core::forward_kinematics::LimbInput;
use sgp_core::{substructure, Platform, Sample, Status, Workspace};
use sgp_ipc::handler::{handle_into, Physics};
use sgp_ipc::wire::{flags, Kind, RequestHeader, SampleIn, SampleOut, WINDOW};

fn cases() -> u32 {
    std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(3000)
}

/// A sample from 152 arbitrary bytes (every bit pattern is a valid SampleIn).
fn sample_from_bytes(bytes: &[u8]) -> SampleIn {
    let mut all = [0u8; 152];
    all.copy_from_slice(&bytes[..152]);
    // SAFETY: SampleIn is repr(C), 152 bytes of f64; any bit pattern is valid.
    unsafe { std::ptr::read_unaligned(all.as_ptr().cast::<SampleIn>()) }
}

/// The limb lengths and rates of a motion (the forward-kinematics input).
fn limbs_of(model: &Platform, s: &Sample) -> Option<LimbInput> {
    let mut ws = Workspace::new(model);
    substructure::solve(model, &mut ws, s).ok()?;
    let l = &ws.limbs;
    Some(LimbInput { d: l.d, d_dot: l.q_dot.z, d_ddot: l.q_ddot.z })
}

/// Checks one answered request against the invariants.
fn check_answers(header: &RequestHeader, samples: &[SampleIn], out: &[SampleOut]) -> Result<(), TestCaseError> {
    for (s, o) in samples.iter().zip(out) {
        let status = Status::from_code(o.status);
        prop_assert!(status.is_some(), "unknown status code {}", o.status);
        prop_assert_eq!(o.t.to_bits(), s.t.to_bits());
        let outputs = o.a.iter().chain(&o.b).chain(&o.c).chain(&o.lambda);
        match status {
            Some(Status::Ok) => {
                prop_assert!(outputs.clone().all(|v| v.is_finite()), "ok with a non-finite output: {o:?}");
                prop_assert!(o.condition.is_finite() && o.condition >= 1.0, "condition {}", o.condition);
            }
            Some(Status::AssemblyMode) => {
                prop_assert!(o.b.iter().chain(&o.c).chain(&o.lambda).all(|v| *v == 0.0));
            }
            _ => prop_assert!(outputs.clone().all(|v| *v == 0.0), "failure with non-zero outputs: {o:?}"),
        }
        if header.kind != Kind::Fk.code() {
            prop_assert_eq!(o.iterations, 0);
        }
    }
    Ok(())
}

/// Runs `header` + `samples` through `physics`, checks the invariants, then
/// shows that good requests still get their exact answers.
fn run(
    physics: &mut Physics,
    model: &Platform,
    header: &RequestHeader,
    samples: &[SampleIn],
) -> Result<Vec<SampleOut>, TestCaseError> {
    let mut out = vec![SampleOut::default(); samples.len()];
    let head = handle_into(physics, 7, header, samples, &mut out);
    prop_assert_eq!((head.seq, head.tag, head.kind), (header.seq, header.tag, header.kind));
    prop_assert_eq!(head.count as usize, samples.len());
    check_answers(header, samples, &out)?;
    // The workspaces are still good.
    let plat = if model.name() == "desk6" { "desk6" } else { "tsai2000" };
    let mut good = Sample::at_rest(0.25, home(plat));
    good.xd[0] = 0.01;
    let mut fresh = Physics::new(model.clone(), 2);
    for (kind, start, sample) in [
        (Kind::Inverse, 0, SampleIn::inverse(&good)),
        (Kind::Fk, flags::FK_COLD, SampleIn::fk(0.25, &limbs_of(model, &good).expect("a good pose"))),
    ] {
        let h = RequestHeader { kind: kind.code(), flags: start, ..RequestHeader::default() };
        let (mut a, mut b) = ([SampleOut::default()], [SampleOut::default()]);
        handle_into(physics, 7, &h, std::slice::from_ref(&sample), &mut a);
        handle_into(&mut fresh, 7, &h, std::slice::from_ref(&sample), &mut b);
        prop_assert_eq!(a[0].status, 0);
        prop_assert_eq!(format!("{:?}", a[0]), format!("{:?}", b[0]), "{:?} after the fuzz request", kind);
    }
    Ok(out)
}

/// A plausible motion (x, x', x'' in units of the reach; forces in N) and
/// byte overwrites (offset, byte).
type Plausible = ([f64; 6], [f64; 6], [f64; 6], Vec<(usize, u8)>);

/// One case of `arbitrary_windows`.
#[derive(Debug, Clone)]
struct WindowCase {
    desk6: bool,
    kind: u32,
    flags: u32,
    guess: [f64; 6],
    /// Per sample: its bytes, and optionally a plausible motion.
    samples: Vec<(Vec<u8>, Option<Plausible>)>,
}

fn window_case() -> impl Strategy<Value = WindowCase> {
    let plausible = (
        proptest::array::uniform6(-1.0..1.0f64),
        proptest::array::uniform6(-1.0..1.0f64),
        proptest::array::uniform6(-1.0..1.0f64),
        proptest::collection::vec((0usize..152, any::<u8>()), 0..3),
    );
    let sample = (proptest::collection::vec(any::<u8>(), 152), proptest::option::weighted(0.8, plausible));
    (
        any::<bool>(),
        // Mostly a valid kind, sometimes not.
        prop_oneof![8 => 1u32..4, 1 => any::<u32>()],
        prop_oneof![
            4 => Just(0u32),
            2 => Just(flags::SKIP_LAMBDA),
            2 => Just(flags::FK_COLD),
            1 => Just(flags::FK_GUESS),
            1 => any::<u32>(),
        ],
        proptest::array::uniform6(-1.0..1.0f64),
        proptest::collection::vec(sample, 1..9),
    )
        .prop_map(|(desk6, kind, flags, guess, samples)| WindowCase { desk6, kind, flags, guess, samples })
}

impl WindowCase {
    fn platform(&self) -> &'static str {
        if self.desk6 {
            "desk6"
        } else {
            "tsai2000"
        }
    }

    fn request(&self, model: &Platform) -> (RequestHeader, Vec<SampleIn>) {
        let (h, r) = (home(self.platform()), reach(self.platform()));
        let guess = std::array::from_fn(|k| h[k] + 0.1 * self.guess[k] * r[k]);
        let header = RequestHeader { seq: 9, tag: 10, kind: self.kind, flags: self.flags, guess, ..Default::default() };
        let samples = self
            .samples
            .iter()
            .enumerate()
            .map(|(j, (bytes, plausible))| {
                let Some((x, xd, xdd, flips)) = plausible else { return sample_from_bytes(bytes) };
                let motion = Sample {
                    t: 0.01 * j as f64,
                    x: std::array::from_fn(|k| h[k] + 0.3 * x[k] * r[k]),
                    xd: std::array::from_fn(|k| xd[k] * r[k]),
                    xdd: std::array::from_fn(|k| xdd[k] * r[k] * 10.0),
                };
                let s = match Kind::from_code(self.kind) {
                    Some(Kind::Forward) => SampleIn::forward(&motion, &xdd.map(|v| v * 100.0)),
                    Some(Kind::Fk) => match limbs_of(model, &motion) {
                        Some(l) => SampleIn::fk(motion.t, &l),
                        None => SampleIn::inverse(&motion),
                    },
                    _ => SampleIn::inverse(&motion),
                };
                // SAFETY: SampleIn is repr(C), 152 bytes of f64.
                let mut all = unsafe { std::mem::transmute::<SampleIn, [u8; 152]>(s) };
                for &(at, byte) in flips {
                    all[at] = byte;
                }
                sample_from_bytes(&all)
            })
            .collect();
        (header, samples)
    }
}

/// Arbitrary windows of every kind; counts the samples that reach a solver
/// (not bad_request) and that solve, with floors on both: a fuzz run that
/// never reaches the solvers tests nothing.
#[test]
fn arbitrary_windows() {
    use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};
    let (total, reached, solved) = (AtomicUsize::new(0), AtomicUsize::new(0), AtomicUsize::new(0));
    let kinds_solved = [AtomicUsize::new(0), AtomicUsize::new(0), AtomicUsize::new(0)];
    let mut runner =
        proptest::test_runner::TestRunner::new(ProptestConfig { cases: cases(), ..ProptestConfig::default() });
    runner
        .run(&window_case(), |case| {
            let model = platform(case.platform());
            let mut physics = Physics::new(model.clone(), 2);
            let (header, samples) = case.request(&model);
            let out = run(&mut physics, &model, &header, &samples)?;
            for o in &out {
                total.fetch_add(1, Relaxed);
                reached.fetch_add((o.status != Status::BadRequest.code()) as usize, Relaxed);
                if o.status == Status::Ok.code() {
                    solved.fetch_add(1, Relaxed);
                    kinds_solved[(header.kind - 1) as usize].fetch_add(1, Relaxed);
                }
            }
            Ok(())
        })
        .unwrap();
    let (n, reached, solved) = (total.into_inner(), reached.into_inner(), solved.into_inner());
    common::assert_coverage("arbitrary_windows", n, reached, solved, (0.6, 0.25));
    for (k, c) in Kind::ALL.iter().zip(&kinds_solved) {
        let c = c.load(Relaxed);
        println!("{}: {c} samples solved", k.name());
        assert!(c * 20 > n, "{}: only {c} of {n} samples solved", k.name());
    }
}

/// Every class of f64: NaN (quiet, signalling, negative), +-inf, +-0,
/// subnormals, the extremes, huge and tiny normals, and plain values.
fn any_class() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(f64::NAN),
        Just(-f64::NAN),
        Just(f64::from_bits(0x7ff0_0000_0000_0001)),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(0.0),
        Just(-0.0),
        Just(f64::MIN_POSITIVE / 4.0),
        Just(-5e-324),
        Just(f64::MAX),
        Just(f64::MIN),
        Just(1e300),
        Just(-1e-300),
        -10.0..10.0f64,
        proptest::num::f64::ANY,
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(), ..ProptestConfig::default() })]

    #[test]
    fn every_f64_class_in_every_field_of_every_kind(
        a in proptest::array::uniform6(any_class()),
        b in proptest::array::uniform6(any_class()),
        c in proptest::array::uniform6(any_class()),
        t in any_class(),
        guess in proptest::array::uniform6(any_class()),
        kind in 1u32..4,
        request_flags in prop_oneof![Just(0u32), Just(flags::FK_GUESS), Just(flags::FK_COLD), any::<u32>()],
        n in 1usize..4,
    ) {
        let model = platform("tsai2000");
        let mut physics = Physics::new(model.clone(), 2);
        let header = RequestHeader { seq: 9, tag: 10, kind, flags: request_flags, guess, ..Default::default() };
        let samples = vec![SampleIn { t, a, b, c }; n];
        run(&mut physics, &model, &header, &samples)?;
    }

    #[test]
    fn full_windows_of_plausible_motion(desk6 in any::<bool>(), kind in 1u32..4, seed in proptest::array::uniform6(-1.0..1.0f64)) {
        let plat = if desk6 { "desk6" } else { "tsai2000" };
        let model = platform(plat);
        let (h, r) = (home(plat), reach(plat));
        let samples: Vec<SampleIn> = (0..WINDOW)
            .map(|j| {
                let w = j as f64 / WINDOW as f64;
                let s = Sample {
                    t: w,
                    x: std::array::from_fn(|k| h[k] + 0.2 * seed[k] * r[k] * w),
                    xd: std::array::from_fn(|k| 0.2 * seed[k] * r[k]),
                    xdd: [0.0; 6],
                };
                match Kind::from_code(kind) {
                    Some(Kind::Forward) => SampleIn::forward(&s, &[10.0; 6]),
                    Some(Kind::Fk) => SampleIn::fk(s.t, &limbs_of(&model, &s).expect("a plausible pose")),
                    _ => SampleIn::inverse(&s),
                }
            })
            .collect();
        let mut physics = Physics::new(model.clone(), 2);
        let header = RequestHeader { kind, flags: flags::FK_COLD, ..Default::default() };
        let out = run(&mut physics, &model, &header, &samples)?;
        prop_assert!(out.iter().all(|o| o.status == 0), "{:?}", out.iter().map(|o| o.status).collect::<Vec<_>>());
    }
}
