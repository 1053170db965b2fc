//! The `cue` request kind end to end, with the real `sgpd` and `sgp`
//! binaries: a drive through the daemon is `sgp cue`'s output bit for bit
//! (one sample per request and in windows), a reset starts the stream
//! again, a NaN or a wrong time step is refused with the state kept, two
//! clients have their own state, a bad request harms no other client, a
//! platform without a neutral pose answers a status, and the request loop
//! allocates nothing.

use std::time::Duration;

use sgp_client::client::{Client, ClientOptions, SolveError};
use sgp_core::cueing::CueWorkspace;
use sgp_core::maneuver::{Maneuver, VehicleSample};
use sgp_core::platform_file::load_platform;
use sgp_core::{substructure, Platform, Status, Workspace};
use sgp_ipc::wire::{CueAnswer, Kind, SampleIn, SampleOut};
use sgp_tests::{data, Scope};

const T: Duration = Duration::from_secs(5);
const ALLOC_FREE: &str = "heap allocations in the request loop: sgp 0 (0.00 per request)";

fn platform() -> (String, Platform) {
    let path = data("tsai2000_cue.toml").display().to_string();
    let model = load_platform(&path).unwrap();
    (path, model)
}

/// The answers of `sgp cue` offline, one stream from rest: the workspace
/// at `rate` and the inverse solve of each sample, as the daemon answers.
fn offline(model: &Platform, rate: f64, drive: &[VehicleSample]) -> Vec<CueAnswer> {
    let mut cws = CueWorkspace::new(model, model.cueing(), 1.0 / rate).unwrap();
    let mut ws = Workspace::new(model);
    drive
        .iter()
        .map(|v| {
            let cued = cws.step(v).unwrap();
            let solved = substructure::solve(model, &mut ws, &cued.sample);
            let sol = solved.as_ref().map(|_| ws.solution());
            let check = sol.ok().map(|s| sgp_core::limits::check(model, &cued.sample.x, s));
            SampleOut::cue(&cued, sol, check.as_ref()).cue_answer().unwrap()
        })
        .collect()
}

/// Bit-for-bit equality of two answers (NaN equal to NaN), naming `what`.
fn same(got: &CueAnswer, want: &CueAnswer, what: &str) {
    let bits = |a: &CueAnswer| -> Vec<u64> {
        let s = &a.sample;
        [s.t]
            .iter()
            .chain(&s.x)
            .chain(&s.xd)
            .chain(&s.xdd)
            .chain(&a.delivered.f)
            .chain(&a.delivered.omega)
            .chain(&a.tau)
            .chain(&a.d)
            .chain([a.kappa, a.condition].iter())
            .map(|v| v.to_bits())
            .collect()
    };
    assert_eq!(bits(got), bits(want), "{what}: {got:?} vs {want:?}");
    assert_eq!((got.flags, got.status, got.limits.flags), (want.flags, want.status, want.limits.flags), "{what}");
}

/// The vehicle samples of `m` at `rate`.
fn drive(m: Maneuver, model: &Platform, rate: f64) -> Vec<VehicleSample> {
    m.samples(model.gravity(), 1.0 / rate).samples
}

/// `sgp cue` writes, for a drive replayed sample by sample through the
/// daemon (and in windows of 64), the same numbers: the CSV's every
/// number parsed back is the daemon's answer bit for bit; and the request
/// loop allocated nothing.
#[test]
fn a_drive_through_the_daemon_is_sgp_cue_bit_for_bit() {
    let scope = Scope::in_process("cue-e2e").serial(180);
    let (path, model) = platform();
    let rate = 200.0;
    let daemon = scope.daemon(&["--platform", &path, "--cue-rate", "200"]);
    let mut c = Client::connect(&scope.service, ClientOptions::default()).unwrap();
    let vehicle = drive(Maneuver::Braking, &model, rate);
    let split = 1000;
    let mut got: Vec<CueAnswer> =
        vehicle[..split].iter().enumerate().map(|(k, v)| c.cue(v, k == 0, T).unwrap()).collect();
    for chunk in vehicle[split..].chunks(64) {
        let inputs: Vec<SampleIn> = chunk.iter().map(SampleIn::cue).collect();
        let mut out = vec![SampleOut::default(); chunk.len()];
        c.call_window(Kind::Cue, 0, &inputs, T, &mut out).unwrap();
        got.extend(out.iter().map(|o| o.cue_answer().unwrap()));
    }
    let want = offline(&model, rate, &vehicle);
    for (k, (g, w)) in got.iter().zip(&want).enumerate() {
        same(g, w, &format!("sample {k}"));
    }
    assert_eq!(got.len(), vehicle.len());
    // Not a weak test: the platform really moves (translates and tilts
    // with the braking), so every filter and the MPC's answers are compared.
    let span = |f: &dyn Fn(&CueAnswer) -> f64| {
        let (lo, hi) = got.iter().map(f).fold((f64::MAX, f64::MIN), |(l, h), v| (l.min(v), h.max(v)));
        hi - lo
    };
    assert!(span(&|a| a.sample.x[0]) > 1e-3 && span(&|a| a.sample.x[4]) > 1e-3, "the drive hardly moves the platform");

    // `sgp cue` itself: its CSV, number by number.
    let out = scope.sgp(&[
        "cue",
        "--platform",
        &path,
        "--maneuver",
        "braking",
        "--rate",
        "200",
        "--preview",
        "0",
        "--out",
        "-",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap_or_else(|| panic!("no column {name}"));
    let (fx_d, tau1, d1, kappa, cue, status) =
        (col("fx_d"), col("tau1"), col("d1"), col("kappa"), col("cue"), col("status"));
    let mut rows = 0;
    for (k, (line, a)) in lines.zip(&got).enumerate() {
        let f: Vec<&str> = line.split(',').collect();
        let num = |i: usize| f[i].parse::<f64>().unwrap_or_else(|_| panic!("row {k}: `{}`", f[i])).to_bits();
        let s = &a.sample;
        let traj: Vec<f64> = [s.t].iter().chain(&s.x).chain(&s.xd).chain(&s.xdd).copied().collect();
        for (i, v) in traj.iter().enumerate() {
            assert_eq!(num(i), v.to_bits(), "row {k}, column {}", header[i]);
        }
        let delivered = [a.delivered.f[0], a.delivered.f[1], a.delivered.f[2], a.delivered.omega[2]];
        for (i, v) in delivered.iter().enumerate() {
            assert_eq!(num(fx_d + i), v.to_bits(), "row {k}, column {}", header[fx_d + i]);
        }
        for i in 0..6 {
            assert_eq!(num(tau1 + i), a.tau[i].to_bits(), "row {k}, tau{}", i + 1);
            assert_eq!(num(d1 + i), a.d[i].to_bits(), "row {k}, d{}", i + 1);
        }
        assert_eq!(num(kappa), a.kappa.to_bits(), "row {k}, kappa");
        assert_eq!(f[cue], a.flags.name(), "row {k}");
        assert_eq!(f[status], a.status.name(), "row {k}");
        rows += 1;
    }
    assert_eq!(rows, got.len());
    drop(c);
    let summary = daemon.stop_summary();
    assert!(summary.contains(ALLOC_FREE), "{summary}");
}

/// A reset starts the stream again (the first answer again, bit for bit);
/// a NaN and a wrong time step are refused with their status and the state
/// kept (the next good sample is the offline chain's, as if they had not
/// come); two clients interleaved each get their own chain; another
/// client's bad requests (unknown flags, a NaN, a wrong step) leave them
/// alone.
#[test]
fn reset_nan_time_steps_and_two_clients_keep_their_own_state() {
    let scope = Scope::in_process("cue-state").serial(180);
    let (path, model) = platform();
    let rate = 1000.0;
    let daemon = scope.daemon(&["--platform", &path]);
    let (mut a, mut b, mut bad) = (
        Client::connect(&scope.service, ClientOptions::default()).unwrap(),
        Client::connect(&scope.service, ClientOptions::default()).unwrap(),
        Client::connect(&scope.service, ClientOptions::default()).unwrap(),
    );
    let n = 1500;
    let (va, vb) = (&drive(Maneuver::LaneChange, &model, rate)[..n], &drive(Maneuver::Slalom, &model, rate)[..n]);
    let (wa, wb) = (offline(&model, rate, va), offline(&model, rate, vb));
    let status = |e: SolveError| match e {
        SolveError::Status { status, detail_index, .. } => (status, detail_index),
        e => panic!("{e}"),
    };
    for k in 0..n {
        same(&a.cue(&va[k], k == 0, T).unwrap(), &wa[k], &format!("client a, sample {k}"));
        same(&b.cue(&vb[k], k == 0, T).unwrap(), &wb[k], &format!("client b, sample {k}"));
        if k % 100 == 50 {
            // The third client's bad input between the others' requests.
            let mut nan = vb[k];
            nan.f[1] = f64::NAN;
            assert_eq!(status(bad.cue(&nan, false, T).unwrap_err()), (Status::NonFiniteInput, 2));
            let h = bad.call_window(Kind::Cue, 1 << 9, &[SampleIn::cue(&vb[k])], T, &mut [SampleOut::default()]);
            assert_eq!(h.unwrap().status, Status::BadRequest.code());
        }
    }
    // Client b: a NaN, then a t half a step off, then an earlier t: each
    // refused, and the chain goes on with the next sample as if none had come.
    let k = n - 100;
    b.cue(&vb[0], true, T).unwrap();
    for j in 1..k {
        b.cue(&vb[j], false, T).unwrap();
    }
    let mut nan = vb[k];
    nan.w[2] = f64::INFINITY;
    assert_eq!(status(b.cue(&nan, false, T).unwrap_err()), (Status::NonFiniteInput, 6));
    let mut nan_t = vb[k];
    nan_t.t = f64::NAN;
    assert_eq!(status(b.cue(&nan_t, false, T).unwrap_err()), (Status::NonFiniteInput, 0));
    let mut off = vb[k];
    off.t += 0.5 / rate;
    let e = b.cue(&off, false, T).unwrap_err();
    assert!(
        matches!(e, SolveError::Status { status: Status::BadTimeStep, detail_value, .. }
        if (detail_value - 1.5 / rate).abs() < 1e-12),
        "{e}"
    );
    assert_eq!(status(b.cue(&vb[k - 1], false, T).unwrap_err()).0, Status::BadTimeStep);
    for j in k..k + 20 {
        same(&b.cue(&vb[j], false, T).unwrap(), &wb[j], &format!("client b after the refusals, sample {j}"));
    }
    // A reset: the first answer again, then the chain from it.
    for j in 0..3 {
        same(&a.cue(&va[j], j == 0, T).unwrap(), &wa[j], &format!("client a after a reset, sample {j}"));
    }
    drop((a, b, bad));
    let summary = daemon.stop_summary();
    assert!(summary.contains(ALLOC_FREE), "{summary}");
}

/// A platform without a neutral pose (the built-in tsai2000 has no
/// `[home]`): every cue sample answers `no_neutral`, and the same daemon
/// serves inverse dynamics as before. A bad `--cue-rate` is refused at
/// start-up with exit 2.
#[test]
fn a_platform_without_a_neutral_pose_answers_a_status() {
    let scope = Scope::in_process("cue-none").serial(60);
    let daemon = scope.daemon(&[]);
    let mut c = Client::connect(&scope.service, ClientOptions::default()).unwrap();
    let v = VehicleSample::at_rest(0.0, 9.8);
    for reset in [true, false] {
        match c.cue(&v, reset, T) {
            Err(SolveError::Status { status: Status::NoNeutral, .. }) => {}
            other => panic!("{other:?}"),
        }
    }
    let s = sgp_core::Case::new(1).unwrap().samples(1)[0];
    assert!(c.inverse(&s, T).is_ok());
    drop(c);
    daemon.stop();
    let out = scope.command(&sgp_tests::bin("sgpd")).args(["--cue-rate", "0"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--cue-rate must be in [1, 100000] Hz, found 0"));
}
