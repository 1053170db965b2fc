//! `sgpd --echo` (the raw baseline of `sgp bench --raw`) is the daemon's own
//! loop with the echo handler: it takes the same wire types (a client of
//! the daemon connects to it unchanged), answers every request of every
//! kind, in every wait mode, with the request's seq, tag and t and zeros,
//! and its summary counts like the daemon's.

use std::time::Duration;

use sgp_client::client::{Client, ClientOptions};
use sgp_core::{Case, Status};
use sgp_ipc::wait::WaitMode;
use sgp_ipc::wire::{flags, Kind, ResponseHeader, SampleIn, SampleOut};
use sgp_tests::{serial, Scope};

fn answers(
    service: &str,
    wait: WaitMode,
    requests: &[(sgp_core::Sample, u32)],
) -> Vec<(u64, (ResponseHeader, SampleOut))> {
    let options = ClientOptions { wait: wait.into(), ..Default::default() };
    let mut c = Client::connect(service, options).unwrap();
    requests
        .iter()
        .map(|(s, f)| {
            let seq = c
                .submit_in_place(1, |h, r| {
                    r[0] = SampleIn::inverse(s);
                    h.flags = *f;
                })
                .unwrap();
            (seq, c.wait_for(seq, Duration::from_secs(5), |h, a| (*h, a[0])).unwrap())
        })
        .collect()
}

#[test]
fn the_echo_mode_answers_like_the_daemon_with_zeros() {
    let _serial = serial("echo", 60);
    let mut requests: Vec<(sgp_core::Sample, u32)> =
        Case::new(2).unwrap().samples(20).into_iter().map(|s| (s, 0)).collect();
    let mut bad = requests[3].0;
    bad.x[0] = f64::NAN;
    requests.push((bad, 0)); // the daemon: non_finite_input; the echo: zeros
    requests.push((requests[4].0, flags::SKIP_LAMBDA));
    requests.push((requests[5].0, 1 << 9)); // the daemon: bad_request
    for wait in WaitMode::ALL {
        let (physics_scope, echo_scope) = (Scope::in_process("echo-physics"), Scope::in_process("echo"));
        let (physics, echo) = (physics_scope.service.clone(), echo_scope.service.clone());
        let daemon = physics_scope.daemon(&["--wait", wait.name()]);
        let raw = echo_scope.daemon(&["--echo", "--wait", wait.name()]);
        let from_daemon = answers(&physics, wait, &requests);
        let from_echo = answers(&echo, wait, &requests);
        assert_eq!(from_daemon.len(), from_echo.len());
        let mut solved = 0;
        for (((seq_d, (dh, d)), (seq_e, (eh, e))), (s, _)) in from_daemon.iter().zip(&from_echo).zip(&requests) {
            // The same routing: each answer belongs to its request.
            assert_eq!((dh.seq, eh.seq), (*seq_d, *seq_e), "{wait}");
            assert_eq!(d.t.to_bits(), s.t.to_bits(), "{wait}");
            assert_eq!(e.t.to_bits(), s.t.to_bits(), "{wait}");
            assert_ne!(eh.tag, 0);
            // The echo's answer is SampleOut::default() but for t, and its
            // header the request's seq, tag and kind, one sample, its own
            // service time.
            let want = ResponseHeader {
                seq: eh.seq,
                tag: eh.tag,
                kind: Kind::Inverse.code(),
                count: 1,
                service_ns: eh.service_ns,
                ..ResponseHeader::default()
            };
            assert_eq!(*eh, want, "{wait}: the echo's header");
            let want = SampleOut { t: e.t, ..SampleOut::default() };
            assert_eq!(format!("{e:?}"), format!("{want:?}"), "{wait}: the echo answers zeros");
            assert_eq!(e.status(), Some(Status::Ok));
            solved += usize::from(d.status() == Some(Status::Ok) && d.a.iter().any(|v| *v != 0.0));
        }
        // The daemon really solved (so the comparison is not of two echoes).
        assert_eq!(solved, requests.len() - 2, "{wait}");
        assert_eq!(from_daemon[20].1 .1.status(), Some(Status::NonFiniteInput));
        assert_eq!(from_daemon[22].1 .1.status(), Some(Status::BadRequest));
        assert_eq!(from_daemon[22].1 .0.status, Status::BadRequest.code());
        let summary = raw.stop_summary();
        let n = requests.len();
        assert!(summary.contains(&format!("{echo}: {n} requests, {n} samples")), "{summary}");
        assert!(summary.contains("sgp 0 (0.00 per request)"), "{summary}");
        daemon.stop();
    }
}
