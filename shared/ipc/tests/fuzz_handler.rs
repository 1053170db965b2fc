//! A fuzz harness over the daemon's request handler (`handler::handle`, the
//! whole request path without the IPC): arbitrary bytes as a request, every
//! f64 class, poses outside the workspace, at singularities, limbs vertical.
//! Invariants: no panic; a known status on every response; finite outputs
//! when the status is ok and zeros otherwise; seq, tag and t echoed; and the
//! workspace still gives the exact answer to a good request afterwards.
//! `arbitrary_bytes` counts how many requests reach the solver and how many
//! solve, and fails below a floor (80 % and 30 %; about 90 % and 45 % seen).
//!
//! Runs 5000 cases per property in CI; longer on demand:
//! `PROPTEST_CASES=1000000 cargo test --release -p sgp-ipc --test fuzz_handler`.

#[path = "../../core/tests/common/mod.rs"]
mod common;

use common::{home, platform, reach};
use proptest::prelude::*;
use sgp_core::{Platform, Sample, Status, Workspace};
use sgp_ipc::handler::handle;
use sgp_ipc::wire::{Request, Response};

fn cases() -> u32 {
    std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(5000)
}

/// A request from 176 arbitrary bytes (every bit pattern is a valid Request:
/// its fields are integers and floats).
fn from_bytes(bytes: &[u8; 176]) -> Request {
    // SAFETY: Request is repr(C), 176 bytes, all fields plain numbers; any
    // byte pattern is a valid value. read_unaligned: the array has alignment 1.
    unsafe { std::ptr::read_unaligned(bytes.as_ptr().cast::<Request>()) }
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

fn check(
    model: &Platform,
    ws: &mut Workspace,
    req: &Request,
    good: &Request,
    want: &Response,
) -> Result<(), TestCaseError> {
    let r = handle(model, ws, req);
    let status = Status::from_code(r.status);
    prop_assert!(status.is_some(), "unknown status code {}", r.status);
    prop_assert_eq!(r.seq, req.seq);
    prop_assert_eq!(r.tag, req.tag);
    prop_assert_eq!(r.t.to_bits(), req.t.to_bits());
    let numbers = r.tau.iter().chain(&r.lambda).chain(&r.d).chain(&r.d_dot);
    if status == Some(Status::Ok) {
        prop_assert!(numbers.clone().all(|v| v.is_finite()), "ok with a non-finite output");
        prop_assert!(r.condition.is_finite() && r.condition >= 1.0);
    } else {
        prop_assert!(numbers.clone().all(|v| *v == 0.0), "failure with non-zero outputs");
    }
    // The workspace is still good: the next good request gets the exact answer.
    let again = handle(model, ws, good);
    prop_assert_eq!(again.tau.map(f64::to_bits), want.tau.map(f64::to_bits));
    prop_assert_eq!(again.lambda.map(f64::to_bits), want.lambda.map(f64::to_bits));
    Ok(())
}

fn good_request(plat: &str) -> Request {
    let mut s = Sample::at_rest(0.25, home(plat));
    s.xd[0] = 0.01;
    s.xdd[2] = -0.3;
    Request::new(1, 2, &s, 0)
}

/// One case of `arbitrary_bytes`: 176 random bytes; 9 in 10 get valid
/// flags (0 or SKIP_LAMBDA) and reserved = 0, so that the request reaches the
/// solver; in half of those the sample is a plausible motion around the
/// platform's home pose with 0..3 of its bytes then overwritten at random
/// (so that some requests solve and some are near misses).
/// A plausible x, x', x'' (in units of the reach) and byte overwrites (offset, byte).
type Plausible = ([f64; 6], [f64; 6], [f64; 6], Vec<(usize, u8)>);

#[derive(Debug, Clone)]
struct BytesCase {
    desk6: bool,
    bytes: Vec<u8>,
    valid_header: bool,
    skip_lambda: bool,
    plausible: Option<Plausible>,
}

fn bytes_case() -> impl Strategy<Value = BytesCase> {
    let plausible = (
        proptest::array::uniform6(-1.0..1.0f64),
        proptest::array::uniform6(-1.0..1.0f64),
        proptest::array::uniform6(-1.0..1.0f64),
        proptest::collection::vec((16usize..168, any::<u8>()), 0..4),
    );
    (
        any::<bool>(),
        proptest::collection::vec(any::<u8>(), 176),
        proptest::bool::weighted(0.9),
        any::<bool>(),
        proptest::option::of(plausible),
    )
        .prop_map(|(desk6, bytes, valid_header, skip_lambda, plausible)| BytesCase {
            desk6,
            bytes,
            valid_header,
            skip_lambda,
            plausible,
        })
}

impl BytesCase {
    fn platform(&self) -> &'static str {
        if self.desk6 {
            "desk6"
        } else {
            "tsai2000"
        }
    }

    fn request(&self) -> Request {
        let mut all = [0u8; 176];
        all.copy_from_slice(&self.bytes);
        if let Some((x, xd, xdd, flips)) = &self.plausible {
            let (h, r) = (home(self.platform()), reach(self.platform()));
            let mut req = from_bytes(&all);
            req.x = std::array::from_fn(|k| h[k] + x[k] * r[k]);
            req.xd = std::array::from_fn(|k| xd[k] * r[k] * 5.0);
            req.xdd = std::array::from_fn(|k| xdd[k] * r[k] * 50.0);
            req.t = x[0] + 1.0;
            // SAFETY: Request is repr(C), 176 bytes of plain numbers.
            all = unsafe { std::mem::transmute::<Request, [u8; 176]>(req) };
            for &(at, byte) in flips {
                all[at] = byte;
            }
        }
        let mut req = from_bytes(&all);
        if self.valid_header {
            req.flags = if self.skip_lambda { sgp_ipc::wire::flags::SKIP_LAMBDA } else { 0 };
            req.reserved = 0;
        }
        req
    }
}

/// Arbitrary requests; counts how many reach the solver (status not
/// bad_request) and how many solve, and asserts floors on both: a fuzz run
/// that never reaches the solver tests nothing.
#[test]
fn arbitrary_bytes() {
    use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};
    let (total, reached, solved) = (AtomicUsize::new(0), AtomicUsize::new(0), AtomicUsize::new(0));
    let mut runner =
        proptest::test_runner::TestRunner::new(ProptestConfig { cases: cases(), ..ProptestConfig::default() });
    runner
        .run(&bytes_case(), |case| {
            let req = case.request();
            let model = platform(case.platform());
            let mut ws = Workspace::new(&model);
            let good = good_request(case.platform());
            let want = handle(&model, &mut ws, &good);
            prop_assert_eq!(want.status, 0);
            let r = handle(&model, &mut ws, &req);
            total.fetch_add(1, Relaxed);
            if r.status != Status::BadRequest.code() {
                reached.fetch_add(1, Relaxed);
            }
            if r.status == Status::Ok.code() {
                solved.fetch_add(1, Relaxed);
            }
            check(&model, &mut ws, &req, &good, &want)
        })
        .unwrap();
    let (n, reached, solved) = (total.into_inner(), reached.into_inner(), solved.into_inner());
    common::assert_coverage("arbitrary_bytes", n, reached, solved, (0.8, 0.3));
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(), ..ProptestConfig::default() })]

    #[test]
    fn every_f64_class_in_every_field(
        x in proptest::array::uniform6(any_class()),
        xd in proptest::array::uniform6(any_class()),
        xdd in proptest::array::uniform6(any_class()),
        t in any_class(),
        flags in prop_oneof![Just(0u32), Just(1u32), any::<u32>()],
        reserved in prop_oneof![Just(0u32), any::<u32>()],
    ) {
        let req = Request { seq: 9, tag: 10, t, x, xd, xdd, flags, reserved };
        let model = platform("tsai2000");
        let mut ws = Workspace::new(&model);
        let good = good_request("tsai2000");
        let want = handle(&model, &mut ws, &good);
        check(&model, &mut ws, &req, &good, &want)?;
    }

    #[test]
    fn poses_outside_the_workspace_and_at_singularities(
        scale in prop_oneof![Just(1.0), Just(3.0), Just(20.0), Just(1e6)],
        offsets in proptest::array::uniform6(-1.0..1.0f64),
        pitch_at_90 in any::<bool>(),
        vertical_limb in 0usize..7,
        rates in proptest::array::uniform6(-100.0..100.0f64),
    ) {
        for plat in ["tsai2000", "desk6"] {
            let model = platform(plat);
            let (h, r) = (home(plat), reach(plat));
            let mut x: [f64; 6] = std::array::from_fn(|k| h[k] + offsets[k] * r[k] * scale);
            if pitch_at_90 {
                x[4] = std::f64::consts::FRAC_PI_2 * offsets[0].signum();
            }
            if vertical_limb < 6 {
                // Put B_i straight above (or below) A_i.
                let (a, b) = (model.base_joint(vertical_limb), model.platform_joint(vertical_limb));
                let p = a + nalgebra::Vector3::new(0.0, 0.0, offsets[1] * 2.0) - b;
                x = [p.x, p.y, p.z, 0.0, 0.0, 0.0];
            }
            let mut s = Sample::at_rest(0.0, x);
            s.xd = rates;
            s.xdd = rates.map(|v| v * 10.0);
            let req = Request::new(3, 4, &s, 0);
            let mut ws = Workspace::new(&model);
            let good = good_request(plat);
            let want = handle(&model, &mut ws, &good);
            check(&model, &mut ws, &req, &good, &want)?;
        }
    }
}
