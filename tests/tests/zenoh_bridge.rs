//! The Zenoh bridge with the real binaries, on loopback only: every test
//! starts its own sgpd and `sgp bridge zenoh --listen tcp/127.0.0.1:0` (the
//! kernel picks the port; the bridge's ready line says which), on its own
//! service name.

use std::time::{Duration, Instant};

use sgp_client::calls::Calls;
use sgp_client::client::FkStart;
use sgp_client::remote::protocol::{self, BridgeError, BridgeErrorCode};
use sgp_client::remote::{RemoteCallError, RemoteClient, RemoteConnectError, RemoteOptions, RemoteWaitError};
use sgp_core::Platform;
use sgp_ipc::attributes::PlatformId;
use sgp_ipc::handler::{handle_into, Physics};
use sgp_ipc::wire::{flags, Kind, RequestHeader, SampleIn, SampleOut, MAX_IN_FLIGHT, WINDOW};
use sgp_ipc::wire_bytes::{bytes_of, RequestFrame};
use sgp_tests::fk_chain::{assert_restarted_chain, fk_warm_start};
use sgp_tests::{bin, data, poll_until, sgp, Daemon, Proc, Scope};
use zenoh::Wait;

/// A bridge on `scope`'s service, listening on a port of the kernel's choice.
struct Bridge {
    proc: Proc,
    endpoint: String,
}

fn bridge(scope: &Scope, extra: &[&str]) -> Bridge {
    let mut args = vec!["bridge", "zenoh", "--service", &scope.service, "--listen", "tcp/127.0.0.1:0"];
    args.extend_from_slice(extra);
    let mut proc = scope.spawn(&bin("sgp"), &args, true);
    let line = proc.wait_stderr(&format!("sgp bridge: ready on `{}`", scope.service), Duration::from_secs(20));
    let at = line.find("tcp/127.0.0.1:").unwrap_or_else(|| panic!("no endpoint in `{line}`"));
    let endpoint: String =
        line[at..].chars().take_while(|c| !matches!(c, ',' | ' ')).collect::<String>().trim_end_matches(',').into();
    Bridge { proc, endpoint }
}

fn remote(scope: &Scope, endpoint: &str, require: Option<&Platform>) -> Result<RemoteClient, RemoteConnectError> {
    let mut o = RemoteOptions::new(endpoint);
    o.connect_timeout = Duration::from_secs(5);
    o.require_platform = require.map(PlatformId::of);
    RemoteClient::connect(&scope.service, o)
}

/// `sgp solve --case CASE` through bridge `b` gives the offline output byte for byte.
fn assert_served_byte_for_byte(scope: &Scope, b: &Bridge, case: &str) {
    let solve = ["solve", "--case", case, "--out", "-"];
    let mut over = solve.to_vec();
    over.extend(["--remote", "--service", &scope.service, "--zenoh", &b.endpoint]);
    let out = scope.sgp(&over);
    assert!(out.status.success(), "{}", text(&out));
    assert!(out.stdout == sgp(&solve).stdout, "case {case}: the remote output differs from the offline one");
}

/// The platform at rest 0.6 m above the base (a reachable pose).
fn at_rest() -> sgp_core::Sample {
    sgp_core::Sample { x: [0.0, 0.0, 0.6, 0.0, 0.0, 0.0], ..Default::default() }
}

fn text(out: &std::process::Output) -> String {
    format!(
        "status {}\nstdout:\n{}\nstderr:\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

#[test]
fn remote_commands_give_the_offline_output_byte_for_byte_for_every_kind() {
    let scope = Scope::new("zenoh-commands").watched(120);
    let _daemon = scope.daemon(&[]);
    let b = bridge(&scope, &[]);
    let case1_kin = data("case1_kin.csv");
    let case1_fd = data("fd/case1_fd.csv");
    let runs: [(&str, Vec<String>); 4] = [
        ("solve", vec!["solve".into(), "--case".into(), "1".into()]),
        ("solve p1", vec!["solve".into(), "--trajectory".into(), data("case2.csv").display().to_string()]),
        ("fk", vec!["fk".into(), "--lengths".into(), case1_kin.display().to_string()]),
        ("forward", vec!["forward".into(), "--input".into(), case1_fd.display().to_string()]),
    ];
    for (what, args) in runs {
        let mut offline: Vec<&str> = args.iter().map(String::as_str).collect();
        offline.extend(["--out", "-"]);
        let local = sgp(&offline);
        assert!(local.status.success(), "{what} offline: {}", text(&local));
        let mut over = offline.clone();
        over.extend(["--remote", "--service", &scope.service, "--zenoh", &b.endpoint]);
        let remote = scope.sgp(&over);
        assert!(remote.status.success(), "{what} over zenoh: {}", text(&remote));
        assert!(!local.stdout.is_empty());
        assert!(local.stdout == remote.stdout, "{what}: the remote output differs from the offline one");
    }
}

/// Request samples of every kind for the case-1 trajectory, with some bad ones.
fn inputs(model: &Platform, kind: Kind) -> Vec<SampleIn> {
    let traj = sgp_core::trajectory::load_trajectory(&data("case1.csv")).expect("case1.csv");
    let mut v = sgp_client::requests::request_inputs(kind, model, &traj);
    v[17].a[2] = f64::NAN;
    v
}

/// The bridge's summary numbers: (answered, answered while the receiving thread waited).
fn answered_counts(summary: &str) -> (u64, u64) {
    let num = |after: &str| -> u64 {
        let at = summary.find(after).unwrap_or_else(|| panic!("no `{after}` in `{summary}`")) + after.len();
        summary[at..].split(|c: char| !c.is_ascii_digit()).next().and_then(|n| n.parse().ok()).unwrap_or(u64::MAX)
    };
    (num("answered "), num("requests ("))
}

#[test]
fn four_remote_clients_pipelining_windows_get_every_answer_bit_for_bit() {
    // Answered by the receiving thread (the default), and every answer by
    // the relay thread (`--inline-us 0`).
    for (inline, path) in [(None, "receiving thread"), (Some("0"), "relay thread")] {
        let extra: Vec<&str> = inline.map(|us| vec!["--inline-us", us]).unwrap_or_default();
        let summary = four_remote_clients(&extra);
        let (answered, by_receiver) = answered_counts(&summary);
        assert_eq!(answered, 4 * 96, "{path}: {summary}");
        match inline {
            // Most answers come within 200 us (all but a loaded machine's).
            None => assert!(by_receiver > 0, "{path}: none by the receiving thread: {summary}"),
            Some(_) => assert_eq!(by_receiver, 0, "{path}: {summary}"),
        }
    }
}

/// 4 remote clients x 12 rounds x 8 pipelined windows through a bridge
/// with `extra` options; returns the bridge's summary line.
fn four_remote_clients(extra: &[&str]) -> String {
    let scope = Scope::new("zenoh-four").watched(180);
    let _daemon = scope.daemon(&[]);
    let b = bridge(&scope, extra);
    let model = Platform::preset("tsai2000").unwrap();
    let per_kind: Vec<(Kind, Vec<SampleIn>)> = Kind::ALL.iter().map(|&k| (k, inputs(&model, k))).collect();
    std::thread::scope(|s| {
        for c in 0..4usize {
            let (endpoint, model, per_kind, scope) = (&b.endpoint, &model, &per_kind, &scope);
            s.spawn(move || {
                let mut client = remote(scope, endpoint, Some(model)).expect("connect");
                // The oracle: the daemon's own handler, one per client (the
                // forward-kinematics warm start is per client).
                let mut oracle = Physics::new(model.clone(), 1);
                let mut expected: std::collections::VecDeque<(u64, Vec<SampleOut>)> = Default::default();
                let (mut sent, mut answered) = (0u64, 0u64);
                let mut out = [SampleOut::default(); WINDOW];
                for round in 0..12usize {
                    let (kind, samples) = &per_kind[(c + round) % 3];
                    let mut at = (round * 7) % 50;
                    // Up to MAX_IN_FLIGHT windows of 1..=WINDOW samples in flight.
                    for w in 0..MAX_IN_FLIGHT {
                        let n = [1, 8, 32, WINDOW, 3, 17, 64, 2][(w + c) % 8].min(samples.len() - at);
                        let window = &samples[at..at + n];
                        at = (at + n) % (samples.len() - WINDOW);
                        let seq = client.submit(*kind, 0, window).expect("submit");
                        let h = RequestHeader { kind: kind.code(), seq, tag: client.tag(), ..Default::default() };
                        let rh = handle_into(&mut oracle, 1, &h, window, &mut out);
                        assert_eq!(rh.count as usize, n);
                        expected.push_back((seq, out[..n].to_vec()));
                        sent += 1;
                    }
                    while let Some((seq, want)) = expected.pop_front() {
                        let got = client
                            .wait_for(seq, Duration::from_secs(5), |h, a| {
                                assert_eq!((h.seq, h.tag), (seq, client_tag_of(h)), "routed to its request");
                                a.to_vec()
                            })
                            .unwrap_or_else(|e| panic!("client {c}: request {seq}: {e}"));
                        assert!(bytes_of(&got) == bytes_of(&want), "client {c}: request {seq}: answers differ");
                        answered += 1;
                    }
                }
                assert_eq!((sent, answered), (96, 96), "client {c}: 0 lost");
            });
        }
    });
    let err = summary_of(b);
    err.lines().find(|l| l.starts_with("sgp bridge: answered")).unwrap_or_else(|| panic!("no summary: {err}")).into()
}

/// The response's tag (checked against the client's by the client itself).
fn client_tag_of(h: &sgp_ipc::wire::ResponseHeader) -> u64 {
    h.tag
}

#[test]
fn forward_kinematics_keeps_each_remote_clients_warm_start() {
    let scope = Scope::new("zenoh-fk").watched(120);
    let _daemon = scope.daemon(&[]);
    let b = bridge(&scope, &[]);
    let model = Platform::preset("tsai2000").unwrap();
    let traj = sgp_core::trajectory::load_trajectory(&data("case1.csv")).unwrap();
    let fk_in = sgp_client::requests::request_inputs(Kind::Fk, &model, &traj);
    // Two clients, interleaved, each warm-started along its own half: each
    // answer is what one client alone gets offline.
    let mut a = remote(&scope, &b.endpoint, None).unwrap();
    let mut z = remote(&scope, &b.endpoint, None).unwrap();
    let mut oa = Physics::new(model.clone(), 1);
    let mut oz = Physics::new(model.clone(), 1);
    let mut out = [SampleOut::default()];
    for k in 0..60 {
        for (c, o, s) in [(&mut a, &mut oa, fk_in[k]), (&mut z, &mut oz, fk_in[100 + k])] {
            let got = c
                .call_in_place(
                    1,
                    |h, r| {
                        h.kind = Kind::Fk.code();
                        r[0] = s;
                    },
                    Duration::from_secs(5),
                    |_, a| a[0],
                )
                .unwrap();
            let h = RequestHeader { kind: Kind::Fk.code(), ..Default::default() };
            handle_into(o, 1, &h, &[s], &mut out);
            assert!(bytes_of(&[got]) == bytes_of(&out), "sample {k}: the remote fk answer is not the warm-started one");
        }
    }
    let sol = a.fk(fk_in[60].t, &fk_in[60].limb_input(), FkStart::Cold, Duration::from_secs(5)).unwrap();
    assert!(sol.iterations > 0);
}

/// A daemon killed and restarted behind a live bridge between two fk
/// calls, none in flight: the remote client's next call is answered with
/// no error (the bridge's next send reaches the new daemon on the same
/// port, as a local client's does), and the answer's attachment tells it
/// came through another daemon session (`server_changes`). The new daemon
/// has no warm start for this connection: its answer to a request that
/// says to go on from the previous one is the offline chain started cold
/// there, bit for bit, and the chain goes on warm from it. Before the
/// restart, the same session answered every call (no change counted).
#[test]
fn a_daemon_restarted_behind_the_bridge_between_two_requests_is_told_by_its_answer() {
    let scope = Scope::new("zenoh-fk-restart").watched(120);
    let daemon = scope.daemon(&[]);
    let b = bridge(&scope, &[]);
    let model = Platform::preset("tsai2000").unwrap();
    let mut c = remote(&scope, &b.endpoint, None).unwrap();
    let chain = fk_warm_start(&mut c, &model);
    assert_eq!(c.server_changes(), 0, "one daemon session answered");
    daemon.kill();
    let _daemon = scope.daemon(&[]);
    assert_restarted_chain(&mut c, RemoteClient::server_changes, &model, chain);
}

#[test]
fn malformed_queries_get_an_error_reply_and_the_bridge_serves_on() {
    let scope = Scope::new("zenoh-malformed").watched(120);
    let _daemon = scope.daemon(&[]);
    let b = bridge(&scope, &[]);
    let cfg = sgp_client::remote::config::client(
        &sgp_client::remote::config::Endpoints { connect: vec![b.endpoint.clone()], ..Default::default() },
        Duration::from_secs(5),
    )
    .unwrap();
    let session = zenoh::open(cfg).wait().unwrap();
    let good =
        RequestFrame::new(RequestHeader { kind: Kind::Inverse.code(), ..Default::default() }, &[SampleIn::default()])
            .encode();
    let forward_on_inverse =
        RequestFrame::new(RequestHeader { kind: Kind::Forward.code(), ..Default::default() }, &[SampleIn::default()])
            .encode();
    let garbage: Vec<u8> = (0..1000u32).map(|i| (i.wrapping_mul(2654435761) >> 13) as u8).collect();
    let cases: [(&str, Option<Vec<u8>>); 6] = [
        ("no payload", None),
        ("10 bytes", Some(vec![7; 10])),
        ("a header alone", Some(good[..88].to_vec())),
        ("a partial sample", Some(good[..good.len() - 1].to_vec())),
        ("garbage", Some(garbage)),
        ("another kind's header", Some(forward_on_inverse)),
    ];
    let key = protocol::kind_key(&scope.service, Kind::Inverse);
    for (what, payload) in cases {
        let mut get = session.get(&key).timeout(Duration::from_secs(5));
        if let Some(p) = payload {
            get = get.payload(p);
        }
        let replies = get.wait().unwrap();
        let reply = replies.recv().unwrap_or_else(|_| panic!("{what}: no reply at all"));
        let err = match reply.result() {
            Ok(_) => panic!("{what}: answered as a request"),
            Err(e) => {
                BridgeError::parse(&e.payload().to_bytes()).unwrap_or_else(|| panic!("{what}: not the bridge's error"))
            }
        };
        assert_eq!(err.code, BridgeErrorCode::Malformed, "{what}: {err}");
    }
    // A request with bad numbers is a request: per-sample statuses, not an error.
    let mut c = remote(&scope, &b.endpoint, None).unwrap();
    let s = SampleIn { t: f64::NAN, ..Default::default() };
    let o = c.call_in_place(1, |_, r| r[0] = s, Duration::from_secs(5), |_, a| a[0]).unwrap();
    assert_eq!(o.status(), Some(sgp_core::Status::NonFiniteInput));
    let mut bad_flags = [SampleOut::default()];
    let h =
        c.call_window(Kind::Inverse, 1 << 30, &[SampleIn::default()], Duration::from_secs(5), &mut bad_flags).unwrap();
    assert_eq!(h.status, sgp_core::Status::BadRequest.code());
    // And the bridge serves on.
    assert_served_byte_for_byte(&scope, &b, "3");
}

/// The inodes of the UDP sockets of this network namespace.
fn udp_inodes() -> std::collections::BTreeSet<String> {
    let mut set = std::collections::BTreeSet::new();
    for file in ["/proc/net/udp", "/proc/net/udp6"] {
        for line in std::fs::read_to_string(file).unwrap_or_default().lines().skip(1) {
            if let Some(inode) = line.split_whitespace().nth(9) {
                set.insert(inode.to_string());
            }
        }
    }
    set
}

/// The socket inodes process `pid` holds.
fn socket_inodes(pid: u32) -> Vec<String> {
    let mut v = Vec::new();
    for e in std::fs::read_dir(format!("/proc/{pid}/fd")).unwrap().flatten() {
        if let Ok(target) = std::fs::read_link(e.path()) {
            let t = target.display().to_string();
            if let Some(inode) = t.strip_prefix("socket:[").and_then(|r| r.strip_suffix(']')) {
                v.push(inode.to_string());
            }
        }
    }
    v
}

#[test]
fn the_bridge_and_its_clients_open_no_udp_socket() {
    let scope = Scope::new("zenoh-udp").watched(120);
    let _daemon = scope.daemon(&[]);
    let b = bridge(&scope, &[]);
    // A client process in the middle of its run, and the bridge serving it.
    let mut c = remote(&scope, &b.endpoint, None).unwrap();
    let _ = c.call(&sgp_core::Sample::default(), Duration::from_secs(5)).unwrap();
    let udp = udp_inodes();
    let bridge_sockets = socket_inodes(b.proc.pid());
    assert!(!bridge_sockets.is_empty(), "the bridge holds its TCP sockets");
    let mine = socket_inodes(std::process::id());
    for (who, sockets) in [("bridge", &bridge_sockets), ("remote client", &mine)] {
        let open: Vec<_> = sockets.iter().filter(|i| udp.contains(*i)).collect();
        assert!(open.is_empty(), "the {who} holds UDP sockets {open:?}");
    }
    // The check can fail: a UDP socket of ours is seen.
    let probe = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    assert!(socket_inodes(std::process::id()).iter().any(|i| udp_inodes().contains(i)));
    drop(probe);
}

#[test]
fn connect_errors_name_what_is_missing() {
    let scope = Scope::new("zenoh-connect").watched(120);
    // No bridge: nothing listens on the port.
    let free = std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
    let mut o = RemoteOptions::new(&format!("tcp/127.0.0.1:{free}"));
    o.connect_timeout = Duration::from_millis(300);
    let e = RemoteClient::connect(&scope.service, o).unwrap_err();
    assert!(matches!(e, RemoteConnectError::NoBridge { .. }), "{e}");
    // A bridge without a daemon: it answers at once that none is there; the
    // timeout only bounds a bridge slow to answer on a loaded machine (at
    // 300 ms the answer came too late in 2 of 6 runs at load 10, and the
    // client rightly reported no bridge).
    let b = bridge(&scope, &[]);
    let mut o = RemoteOptions::new(&b.endpoint);
    o.connect_timeout = Duration::from_secs(5);
    let e = RemoteClient::connect(&scope.service, o).unwrap_err();
    assert!(matches!(e, RemoteConnectError::NoDaemon { .. }), "{e}");
    // A bridge on another service at that endpoint: no bridge for ours.
    let mut o = RemoteOptions::new(&b.endpoint);
    o.connect_timeout = Duration::from_millis(300);
    let e = RemoteClient::connect("another-service", o).unwrap_err();
    assert!(matches!(e, RemoteConnectError::NoBridge { .. }), "{e}");
    // A daemon of another platform: refused, naming both.
    let desk6 = data("desk6.toml");
    let _daemon = scope.daemon(&["--platform", desk6.to_str().unwrap()]);
    let tsai = Platform::preset("tsai2000").unwrap();
    let e = remote(&scope, &b.endpoint, Some(&tsai)).unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, RemoteConnectError::PlatformMismatch { .. }), "{msg}");
    assert!(msg.contains("desk6") && msg.contains("tsai2000"), "{msg}");
    #[rustfmt::skip]
    let out = scope.sgp(&[
        "solve",
        "--case", "1",
        "--out", "-",
        "--remote",
        "--service", &scope.service,
        "--zenoh", &b.endpoint,
    ]);
    assert_eq!(out.status.code(), Some(4), "{}", text(&out));
    assert!(String::from_utf8_lossy(&out.stderr).contains("desk6"), "{}", text(&out));
    let c = remote(&scope, &b.endpoint, None).unwrap();
    assert_eq!(c.platform().map(|p| p.name.as_str()), Some("desk6"));
}

fn is_daemon_gone(e: &RemoteCallError) -> bool {
    matches!(e, RemoteCallError::Wait(RemoteWaitError::DaemonGone { .. }))
}

#[test]
fn a_daemon_killed_behind_a_live_bridge_is_reported_then_served_again() {
    let scope = Scope::new("zenoh-daemon-kill").watched(120);
    let daemon = scope.daemon(&[]);
    let b = bridge(&scope, &["--daemon-timeout-ms", "100"]);
    let mut c = remote(&scope, &b.endpoint, None).unwrap();
    let s = at_rest();
    let before = c.call(&s, Duration::from_secs(5)).unwrap().0;
    daemon.kill();
    // The documented reply: daemon unavailable (within the daemon timeout).
    let started = Instant::now();
    let e = c.call(&s, Duration::from_secs(5)).unwrap_err();
    assert!(is_daemon_gone(&e), "{e}");
    assert!(started.elapsed() < Duration::from_secs(2), "reported after {:?}", started.elapsed());
    let again = c.call(&s, Duration::from_secs(5)).unwrap_err();
    assert!(is_daemon_gone(&again), "{again}");
    // A new daemon, the same bridge: served again, the same answer.
    let _daemon = Daemon::start(&scope, &[]);
    let (r, ok) = poll_until(Duration::from_secs(10), || c.call(&s, Duration::from_secs(5)), Result::is_ok);
    assert!(ok, "not served again: {:?}", r.err());
    assert!(bytes_of(&[r.unwrap().0]) == bytes_of(&[before]));
    assert_eq!(c.server_changes(), 1, "served again by another daemon");
    let err = summary_of(b);
    assert!(err.contains("reconnects 1"), "{err}");
}

#[test]
fn a_killed_bridge_is_reported_within_the_clients_timeout() {
    let scope = Scope::new("zenoh-bridge-kill").watched(120);
    let _daemon = scope.daemon(&[]);
    let b = bridge(&scope, &[]);
    let mut c = remote(&scope, &b.endpoint, None).unwrap();
    let s = sgp_core::Sample::default();
    c.call(&s, Duration::from_secs(5)).unwrap();
    b.proc.signal(libc::SIGKILL);
    let killed = Instant::now();
    let _ = b.proc.finish(Duration::from_secs(10));
    // The client can tell only once its Zenoh session has dropped the dead
    // peer's queryables (when it sees the link close: about 1 - 10 ms here,
    // but in 3 of some 100 runs on a loaded 2-core machine more than
    // 500 ms); before that a call's timeout says a bridge still serves.
    let q = c.session().declare_querier(protocol::kind_key(&scope.service, Kind::Inverse)).wait().unwrap();
    // (15 s: longer than Zenoh's 10 s lease, after which a peer whose link
    // close went unseen is dropped anyway.)
    let gone = |m: &zenoh::Result<zenoh::matching::MatchingStatus>| m.as_ref().is_ok_and(|m| !m.matching());
    let (_, dropped) = poll_until(Duration::from_secs(15), || q.matching_status().wait(), gone);
    eprintln!("the client's session dropped the killed bridge's queryables {:?} after the kill", killed.elapsed());
    assert!(dropped, "the client's session still sees the killed bridge");
    let timeout = Duration::from_millis(500);
    let started = Instant::now();
    let e = c.call(&s, timeout).unwrap_err();
    let took = started.elapsed();
    assert!(matches!(e, RemoteCallError::Wait(RemoteWaitError::BridgeGone { .. })), "{e}");
    assert!(took <= timeout + Duration::from_millis(250), "reported after {took:?}");
}

#[test]
fn a_remote_client_vanishing_mid_query_harms_nobody() {
    let scope = Scope::new("zenoh-vanish").watched(120);
    let _daemon = scope.daemon(&[]);
    let b = bridge(&scope, &[]);
    let model = Platform::preset("tsai2000").unwrap();
    let samples = inputs(&model, Kind::Inverse);
    for _ in 0..5 {
        let mut gone = remote(&scope, &b.endpoint, None).unwrap();
        for k in 0..MAX_IN_FLIGHT {
            gone.submit(Kind::Inverse, flags::SKIP_LAMBDA, &samples[k..k + WINDOW]).unwrap();
        }
        drop(gone);
    }
    assert_served_byte_for_byte(&scope, &b, "2");
}

#[test]
fn the_local_path_links_no_zenoh() {
    for package in ["sgp-client", "sgpd", "sgp-ffi", "sgp-ipc", "sgp-core", "sgp-plot", "sgp-bench"] {
        let out = std::process::Command::new(env!("CARGO"))
            .args(["tree", "--offline", "-e", "normal", "-p", package])
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .expect("cargo tree");
        let tree = String::from_utf8_lossy(&out.stdout);
        assert!(out.status.success(), "cargo tree -p {package}: {}", String::from_utf8_lossy(&out.stderr));
        assert!(tree.lines().count() > 1, "{package}: {tree}");
        assert!(!tree.contains("zenoh"), "{package} depends on zenoh:\n{tree}");
    }
    let out = std::process::Command::new(env!("CARGO"))
        .args(["tree", "--offline", "-e", "normal", "-p", "sgp-client", "--features", "zenoh"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("cargo tree");
    assert!(String::from_utf8_lossy(&out.stdout).contains("zenoh v1.10.2"), "the check can see zenoh");
}

/// With `daemon` stopped, `a` sends `s` (its request stays in flight) and,
/// behind it on `a`'s Zenoh session, a query of `s` as another remote
/// client (id 7...7), which the bridge takes after `a`'s (one link, one
/// receiving thread); then the daemon goes on, and `a` gets its answer,
/// `want` bit for bit. Returns the other client's error reply.
fn refused_while_in_flight(
    daemon: &Daemon,
    a: &mut RemoteClient,
    s: &sgp_core::Sample,
    want: SampleOut,
) -> BridgeError {
    daemon.proc.signal(libc::SIGSTOP);
    let seq = a.submit(Kind::Inverse, 0, &[SampleIn::inverse(s)]).unwrap();
    let key = protocol::kind_key(a.service(), Kind::Inverse);
    let frame =
        RequestFrame::new(RequestHeader { kind: Kind::Inverse.code(), ..Default::default() }, &[SampleIn::inverse(s)]);
    let replies = a
        .session()
        .get(&key)
        .payload(frame.encode())
        .attachment(vec![7; protocol::CLIENT_ID_LEN])
        .timeout(Duration::from_secs(10))
        .wait()
        .unwrap();
    let reply = replies.recv().expect("no reply at all");
    let error = match reply.result() {
        Ok(_) => panic!("answered, not refused"),
        Err(e) => BridgeError::parse(&e.payload().to_bytes()).expect("not the bridge's error"),
    };
    daemon.proc.signal(libc::SIGCONT);
    let answer = a.wait(Duration::from_secs(10)).unwrap();
    assert_eq!(answer.header.seq, seq);
    assert!(bytes_of(answer.samples()) == bytes_of(&[want]), "{:?}", answer.header);
    error
}

/// What the bridge writes to stderr, its summary last, when stopped by SIGINT.
fn summary_of(b: Bridge) -> String {
    b.proc.signal(libc::SIGINT);
    String::from_utf8_lossy(&b.proc.finish(Duration::from_secs(10)).stderr).into_owned()
}

#[test]
fn a_full_bridge_answers_busy_and_an_idle_connection_makes_room() {
    let scope = Scope::new("zenoh-full").watched(120);
    let daemon = scope.daemon(&[]);
    // One daemon connection at most; the stopped daemon below is not taken for a dead one.
    let b = bridge(&scope, &["--max-remote-clients", "1", "--daemon-timeout-ms", "60000"]);
    let s = at_rest();
    let t = Duration::from_secs(10);
    let mut a = remote(&scope, &b.endpoint, None).unwrap();
    let mut c = remote(&scope, &b.endpoint, None).unwrap();
    let want = a.call(&s, t).unwrap().0;
    // `a`'s connection is idle: `c`'s first query closes it to make room, and back.
    assert!(bytes_of(&[c.call(&s, t).unwrap().0]) == bytes_of(&[want]));
    assert!(bytes_of(&[a.call(&s, t).unwrap().0]) == bytes_of(&[want]));
    // `a` was answered through a new connection of the bridge (a daemon
    // warm start of its own): its answer says so.
    assert_eq!((a.server_changes(), c.server_changes()), (1, 0));
    // `a` has a request in flight: no room for another.
    let error = refused_while_in_flight(&daemon, &mut a, &s, want);
    assert_eq!(error.code, BridgeErrorCode::Busy, "{error}");
    assert!(error.message.contains("1 remote clients are busy (--max-remote-clients)"), "{error}");
    assert!(bytes_of(&[c.call(&s, t).unwrap().0]) == bytes_of(&[want]));
    assert_eq!((a.server_changes(), c.server_changes()), (1, 1), "`c` through a new connection too");
    let err = summary_of(b);
    assert!(err.contains("answered 5 requests") && err.contains("busy 1;"), "{err}");
}

/// Every place taken by an idle connection: a newcomer's takes the least
/// recently used one's. The client whose connection that was is answered
/// through a new one at its next call (its answer says so), and the one
/// it then makes room with is again the least recently used.
#[test]
fn a_newcomer_takes_the_place_of_the_least_recently_used_idle_connection() {
    let scope = Scope::new("zenoh-lru").watched(120);
    let _daemon = scope.daemon(&[]);
    let b = bridge(&scope, &["--max-remote-clients", "2"]);
    let s = at_rest();
    let t = Duration::from_secs(10);
    let (mut a, mut c, mut n) = (
        remote(&scope, &b.endpoint, None).unwrap(),
        remote(&scope, &b.endpoint, None).unwrap(),
        remote(&scope, &b.endpoint, None).unwrap(),
    );
    let want = a.call(&s, t).unwrap().0;
    let answer = |x: &mut RemoteClient| bytes_of(&[x.call(&s, t).unwrap().0]) == bytes_of(&[want]);
    // Both places: `a`'s and `c`'s; then `a` again, so that `c`'s is the older.
    assert!(answer(&mut c) && answer(&mut a));
    let changes = |a: &RemoteClient, c: &RemoteClient, n: &RemoteClient| {
        (a.server_changes(), c.server_changes(), n.server_changes())
    };
    assert_eq!(changes(&a, &c, &n), (0, 0, 0));
    // `n` takes `c`'s place; `c` then takes `a`'s (used before `n`'s).
    assert!(answer(&mut n) && answer(&mut c));
    assert_eq!(changes(&a, &c, &n), (0, 1, 0), "`c` through a new connection, nobody else");
    // And `a` takes `n`'s.
    assert!(answer(&mut a) && answer(&mut n));
    assert_eq!(changes(&a, &c, &n), (1, 1, 1));
    let err = summary_of(b);
    assert!(err.contains("answered 7 requests"), "{err}");
}

/// One remote client's queries beyond what the bridge holds for it (8 in
/// flight and 64 queued, docs/remote.md) are told `busy`, the ones within
/// are all answered once the daemon goes on: a raw Zenoh client (its own
/// id, no in-flight limit of its own) sends 73 while the daemon is stopped.
#[test]
fn a_client_past_its_queue_is_told_busy_and_every_query_within_is_answered() {
    const QUEUE_DEPTH: usize = 64;
    let scope = Scope::new("zenoh-queue").watched(120);
    let daemon = scope.daemon(&[]);
    let b = bridge(&scope, &["--daemon-timeout-ms", "60000"]);
    let a = remote(&scope, &b.endpoint, None).unwrap();
    let key = protocol::kind_key(&scope.service, Kind::Inverse);
    let frame = RequestFrame::new(
        RequestHeader { kind: Kind::Inverse.code(), ..Default::default() },
        &[SampleIn::inverse(&at_rest())],
    )
    .encode();
    let query = || {
        a.session()
            .get(&key)
            .payload(frame.clone())
            .attachment(vec![9; protocol::CLIENT_ID_LEN])
            .timeout(Duration::from_secs(20))
            .wait()
            .unwrap()
    };
    // The client's connection opened while the daemon runs.
    assert!(query().recv().unwrap().result().is_ok());
    daemon.proc.signal(libc::SIGSTOP);
    let held: Vec<_> = (0..MAX_IN_FLIGHT + QUEUE_DEPTH).map(|_| query()).collect();
    let refused = match query().recv().expect("no reply to the query past the queue").result() {
        Ok(_) => panic!("answered past the queue"),
        Err(e) => BridgeError::parse(&e.payload().to_bytes()).expect("not the bridge's error"),
    };
    assert_eq!(refused.code, BridgeErrorCode::Busy, "{refused}");
    assert!(
        refused.message.contains(&format!("{MAX_IN_FLIGHT} requests in flight and {QUEUE_DEPTH} queued")),
        "{refused}"
    );
    daemon.proc.signal(libc::SIGCONT);
    for (k, replies) in held.into_iter().enumerate() {
        let reply = replies.recv().unwrap_or_else(|_| panic!("query {k}: no reply"));
        assert!(
            reply.result().is_ok(),
            "query {k}: {:?}",
            reply.result().err().map(|e| e.payload().to_bytes().into_owned())
        );
    }
    let err = summary_of(b);
    assert!(err.contains("busy 1;"), "{err}");
}

#[test]
fn a_remote_client_beyond_the_daemons_max_clients_is_told_busy_and_harms_nobody() {
    let scope = Scope::new("zenoh-daemon-full").watched(120);
    // Two places: the bridge's first connection and `a`'s.
    let daemon = scope.daemon(&["--max-clients", "2"]);
    let b = bridge(&scope, &["--daemon-timeout-ms", "60000"]);
    let s = at_rest();
    let t = Duration::from_secs(10);
    let mut a = remote(&scope, &b.endpoint, None).unwrap();
    let want = a.call(&s, t).unwrap().0;
    let error = refused_while_in_flight(&daemon, &mut a, &s, want);
    assert_eq!(error.code, BridgeErrorCode::Busy, "{error}");
    assert!(error.message.contains("sgpd --max-clients"), "{error}");
    assert!(bytes_of(&[a.call(&s, t).unwrap().0]) == bytes_of(&[want]));
    let err = summary_of(b);
    assert!(err.contains("answered 3 requests") && err.contains("replied daemon_unavailable 0,"), "{err}");
    assert!(err.contains("busy 1;") && err.contains("reconnects 0"), "{err}");
}

#[test]
fn remote_clients_joining_at_once_share_the_bridges_places_and_all_are_served() {
    let scope = Scope::new("zenoh-joins").watched(180);
    // As many as the bridge's places (its first connection, made before
    // any remote client's, is idle and makes room for one): a bridge that
    // opened a connection before closing the one it makes room with, or
    // more than its places, would be refused by the daemon, and its
    // clients told so.
    let _daemon = scope.daemon(&["--max-clients", "2"]);
    let b = bridge(&scope, &["--max-remote-clients", "2"]);
    let model = Platform::preset("tsai2000").unwrap();
    let samples = inputs(&model, Kind::Inverse);
    const CLIENTS: usize = 6;
    const CALLS: usize = 40;
    let busy: u64 = std::thread::scope(|threads| {
        let workers: Vec<_> = (0..CLIENTS)
            .map(|c| {
                let (endpoint, model, samples, scope) = (&b.endpoint, &model, &samples, &scope);
                threads.spawn(move || {
                    let mut client = remote(scope, endpoint, Some(model)).expect("connect");
                    let mut oracle = Physics::new(model.clone(), 1);
                    let (mut want, mut got) = ([SampleOut::default()], [SampleOut::default()]);
                    let deadline = Instant::now() + Duration::from_secs(60);
                    let (mut answered, mut busy) = (0usize, 0u64);
                    while answered < CALLS {
                        let s = &samples[(c * CALLS + answered) % samples.len()..][..1];
                        match client.call_window(Kind::Inverse, 0, s, Duration::from_secs(10), &mut got) {
                            Ok(_) => {
                                let h = RequestHeader { kind: Kind::Inverse.code(), ..Default::default() };
                                handle_into(&mut oracle, 1, &h, s, &mut want);
                                assert!(bytes_of(&got) == bytes_of(&want), "client {c}: call {answered} differs");
                                answered += 1;
                            }
                            Err(RemoteCallError::Wait(RemoteWaitError::Refused { error, .. }))
                                if error.code == BridgeErrorCode::Busy =>
                            {
                                assert!(error.message.contains("(--max-remote-clients)"), "client {c}: {error}");
                                busy += 1;
                                assert!(Instant::now() < deadline, "client {c}: {answered} answered, {busy} refused");
                                std::thread::yield_now();
                            }
                            Err(e) => panic!("client {c}: call {answered}: {e}"),
                        }
                    }
                    busy
                })
            })
            .collect();
        workers.into_iter().map(|w| w.join().expect("a remote client failed")).sum()
    });
    let err = summary_of(b);
    let line =
        err.lines().find(|l| l.starts_with("sgp bridge: answered")).unwrap_or_else(|| panic!("no summary: {err}"));
    eprintln!("{CLIENTS} clients x {CALLS} calls through 2 places: {busy} refused busy; {line}");
    assert!(err.contains(&format!("answered {} requests", CLIENTS * CALLS)), "{err}");
    assert!(err.contains(&format!("busy {busy};")) && err.contains("daemon_unavailable 0,"), "{err}");
    // The places were contended for, not taken in turn.
    assert!(busy > 0, "no client was ever refused: {err}");
}

#[test]
fn a_bridge_whose_connections_all_closed_idle_looks_through_a_new_one() {
    let scope = Scope::new("zenoh-all-idle").watched(120);
    let _daemon = scope.daemon(&[]);
    // `a`'s connection takes the bridge's first one's place, then closes idle.
    let mut b = bridge(&scope, &["--max-remote-clients", "1", "--idle-s", "1"]);
    let s = at_rest();
    let t = Duration::from_secs(10);
    let mut a = remote(&scope, &b.endpoint, None).unwrap();
    let want = a.call(&s, t).unwrap().0;
    b.proc.wait_stderr("sgp bridge: closed 1 remote clients' connections, idle for --idle-s", Duration::from_secs(20));
    // No connection left: a new client's platform query is still answered
    // from a live daemon, which was never gone.
    let mut c = remote(&scope, &b.endpoint, None).unwrap();
    assert!(bytes_of(&[c.call(&s, t).unwrap().0]) == bytes_of(&[want]));
    let err = summary_of(b);
    assert!(!err.contains("is gone") && err.contains("reconnects 0"), "{err}");
    assert!(err.contains("answered 2 requests") && err.contains("replied daemon_unavailable 0,"), "{err}");
}

/// A connection with a request in flight is not closed as idle, however far
/// past `--idle-s`: with the daemon stopped, the request waits out the
/// daemon timeout (3 s, while the housekeeping looks every few ms, well past
/// `--idle-s 1`) and is then told `daemon_unavailable` by the bridge. Closed
/// as idle, its connection would have dropped the query unanswered.
#[test]
fn a_connection_with_a_request_in_flight_is_not_closed_idle() {
    let scope = Scope::new("zenoh-busy-idle").watched(120);
    let daemon = scope.daemon(&[]);
    let b = bridge(&scope, &["--idle-s", "1", "--daemon-timeout-ms", "3000"]);
    let s = at_rest();
    let mut a = remote(&scope, &b.endpoint, None).unwrap();
    a.call(&s, Duration::from_secs(10)).unwrap();
    daemon.proc.signal(libc::SIGSTOP);
    let started = Instant::now();
    let e = a.call(&s, Duration::from_secs(30)).unwrap_err();
    let waited = started.elapsed();
    daemon.proc.signal(libc::SIGCONT);
    assert!(is_daemon_gone(&e) && e.to_string().contains("the daemon did not answer"), "{e}");
    assert!(waited >= Duration::from_secs(3), "told after {waited:?}, before the daemon timeout");
    let err = summary_of(b);
    assert!(err.contains("replied daemon_unavailable 1,"), "{err}");
}
