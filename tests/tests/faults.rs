//! Faults, with the real binaries, bounded in time: clients killed with
//! requests in flight, the daemon killed under load, clients that never
//! read, garbage-sending clients, clients built for another layout, another
//! user.

use std::time::{Duration, Instant};

use iceoryx2::prelude::*;
use sgp_ipc::wire::MAX_IN_FLIGHT;
use sgp_ipc::wire::{RequestHeader, ResponseHeader, SampleIn, SampleOut};
use sgp_tests::{
    bin, count, daemon_kills, daemon_maps_all_of, node_states, parse_kv, poll_until, shm_files, shm_footprint,
    watchdog, Proc, Scope,
};

fn kv(out: &std::process::Output) -> std::collections::HashMap<String, String> {
    parse_kv(&String::from_utf8_lossy(&out.stdout))
}

fn assert_clean(out: &std::process::Output, who: &str) {
    let kv = kv(out);
    assert!(out.status.success(), "{who}: {}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(count(&kv, "answered"), count(&kv, "sent"), "{who}: {kv:?}");
    for key in ["lost", "duplicated", "misrouted", "wrong"] {
        assert_eq!(count(&kv, key), 0, "{who}: {key} in {kv:?}");
    }
}

/// How many client kills in a row: `SGP_CLIENT_KILLS` (default 50;
/// `scripts/client-kill-report.sh` runs 100).
fn client_kills() -> usize {
    match std::env::var("SGP_CLIENT_KILLS") {
        Ok(v) => v.parse().ok().filter(|&n| n > 0).unwrap_or_else(|| panic!("SGP_CLIENT_KILLS={v} is not a count")),
        Err(_) => 50,
    }
}

/// `segments (bytes B)` of a [`shm_footprint`].
fn footprint_text((segments, bytes): (usize, u64)) -> String {
    format!("{segments} segments ({bytes} B)")
}

#[test]
fn clients_killed_with_requests_in_flight_again_and_again_leave_no_trace() {
    use std::os::unix::process::ExitStatusExt;
    let kills = client_kills();
    let scope = Scope::new("client-kills").serial(120 + 3 * kills as u64);
    let daemon = scope.daemon(&["--wait", "hybrid"]);
    let pid = daemon.pid();
    let alone = shm_files(pid);
    let alone_footprint = shm_footprint(pid);
    // The observer runs through all the kills and the cleanup after them
    // (checked below): 20 s for 50 kills, longer for more. It blocks for
    // every answer (event mode), so the daemon maps its wake-up listener
    // from the first answer on: the baseline below is complete at once (a
    // hybrid observer is woken, and its listener mapped, only the first
    // time an answer takes longer than its spin window: on a loaded
    // machine that can be after the baseline was taken).
    let observer_s = (20 + kills.saturating_sub(50) / 5).to_string();
    let observer = scope.start_load(&[
        "--duration",
        &observer_s,
        "--rate",
        "500",
        "--timeout-ms",
        "2000",
        "--wait",
        "event",
        "--tag",
        "1",
    ]);
    // The baseline: the daemon with the observer, once it maps all of the
    // observer, its wake-up listener (`*.event_mgmt`, which the daemon maps
    // when it first wakes the observer) included.
    let listener_too = || {
        let own = shm_files(observer.pid());
        let daemons = shm_files(pid);
        let added: Vec<&String> = own.difference(&alone).collect();
        added.iter().any(|f| f.ends_with(".event_mgmt"))
            && added.iter().all(|f| daemons.contains(*f))
            && daemon_maps_all_of(pid, observer.pid(), &alone)
    };
    let (_, connected) = poll_until(Duration::from_secs(20), listener_too, |ok| *ok);
    assert!(connected, "the daemon never mapped the observer's segments: {:?}", shm_files(pid));
    let baseline = shm_files(pid);
    let baseline_footprint = shm_footprint(pid);
    assert!(baseline.len() > alone.len(), "the observer added nothing: {alone:?} -> {baseline:?}");
    assert_eq!(baseline_footprint.0, baseline.len(), "{baseline:?}");
    let inflight = bin("sgp-inflight");
    let mut peak = baseline_footprint;
    let started = Instant::now();
    for k in 0..kills {
        // Even victims keep their pipeline full, odd ones hold it unread.
        let args: &[&str] = if k % 2 == 0 { &[&scope.service] } else { &[&scope.service, "hold"] };
        let mut victim = scope.start(&inflight, args);
        let line = victim.wait_stdout("in-flight ", Duration::from_secs(30));
        assert_eq!(line.split_whitespace().nth(1), Some(MAX_IN_FLIGHT.to_string().as_str()), "victim {k}: {line}");
        // Its requests reached the daemon: the daemon maps all of its segments.
        let (_, mapped) =
            poll_until(Duration::from_secs(10), || daemon_maps_all_of(pid, victim.pid(), &baseline), |ok| *ok);
        assert!(mapped, "victim {k}: the daemon does not map its segments");
        let with = shm_footprint(pid);
        assert!(with.0 > baseline.len() && with.1 > baseline_footprint.1, "victim {k}: {with:?} {baseline:?}");
        peak = peak.max(with);
        victim.signal(libc::SIGKILL);
        let out = victim.finish(Duration::from_secs(10));
        assert_eq!(out.status.signal(), Some(libc::SIGKILL), "victim {k} ended before it was killed: {:?}", out.status);
    }
    let killed_in = started.elapsed();
    // The housekeeping thread cleans up after dead clients every second; the
    // observer's traffic makes the daemon's ports drop what they held of them.
    let cleanup = Instant::now();
    let probe = || (shm_files(pid), shm_footprint(pid));
    let (after, clean) =
        poll_until(Duration::from_secs(8), probe, |(f, fp)| *f == baseline && *fp == baseline_footprint);
    let cleaned_in = cleanup.elapsed();
    println!(
        "client kills: {kills} in a row ({MAX_IN_FLIGHT} requests in flight each, half of them unread) in {:.1} s, an observer at 500 Hz (event wait)",
        killed_in.as_secs_f64()
    );
    println!(
        "daemon shared memory: peak {}\ndaemon shared memory: alone {}, with the observer (baseline) {}, after cleanup {} ({:.2} s after the last kill)",
        footprint_text(peak),
        footprint_text(alone_footprint),
        footprint_text(baseline_footprint),
        footprint_text(after.1),
        cleaned_in.as_secs_f64()
    );
    let mut observer = observer;
    let observer_running = observer.child.try_wait().ok().flatten().is_none();
    assert!(peak.0 > baseline.len(), "the victims never raised the daemon's shared memory: {peak:?}");
    assert!(
        observer_running,
        "the observer ended before the cleanup was checked ({kills} kills took {killed_in:?}): the baseline is not comparable"
    );
    let observer_files = shm_files(observer.pid());
    assert!(
        clean,
        "leak: {baseline_footprint:?} -> {:?}; more: {:?}, fewer: {:?}; the observer maps {observer_files:?}",
        after.1,
        after.0.difference(&baseline).collect::<Vec<_>>(),
        baseline.difference(&after.0).collect::<Vec<_>>()
    );
    let out = observer.finish(Duration::from_secs(120));
    let seen = kv(&out);
    println!(
        "observer: sent={} answered={} lost={} wrong={} duplicated={} misrouted={}; round trip from the intended send p50 {:.1} us, p99 {:.1} us, max {:.1} us",
        count(&seen, "sent"),
        count(&seen, "answered"),
        count(&seen, "lost"),
        count(&seen, "wrong"),
        count(&seen, "duplicated"),
        count(&seen, "misrouted"),
        count(&seen, "p50_ns") as f64 / 1e3,
        count(&seen, "p99_ns") as f64 / 1e3,
        count(&seen, "max_ns") as f64 / 1e3,
    );
    assert_clean(&out, "observer");
    let out = scope.load(&["--requests", "2000", "--in-flight", "4"]);
    assert_clean(&out, "a new client");
    let summary = daemon.stop_summary();
    assert!(summary.contains("sgp 0 (0.00 per request)"), "{summary}");
}

#[test]
fn a_daemon_killed_three_times_under_load_is_reported_after_its_timeout_and_answers_right_again() {
    // The clients are threads of this process: the process's root.
    let scope = Scope::in_process("daemon-kills").serial(180);
    // T = 250 ms (the measurement's is 100 ms): an answer that takes longer
    // on a loaded machine would be lost, and none may be.
    let config =
        daemon_kills::Config { kills: 3, timeout: Duration::from_millis(250), ..daemon_kills::Config::default() };
    let report = daemon_kills::run(&scope, &config, |line| println!("{line}")).unwrap_or_else(|e| panic!("{e}"));
    let summary = report.summary();
    println!("{summary}");
    let t = report.totals();
    assert_eq!(report.records.len(), 3 * config.waits.len(), "{summary}");
    // The goals are 10 ms and 100 ms (scripts/daemon-kill-report.sh
    // measures them); the margins hold on a loaded 2-core machine.
    let (late, slow) = (50.0, 1000.0);
    for r in &report.records {
        let who = format!("kill {}, client {} ({})", r.kill, r.client, r.wait);
        // Not before the harness's send + T (the client's own send is later).
        assert!(r.at_send || r.submit_ms + r.over_deadline_ms >= 0.0, "{who}: reported before its timeout: {r:?}");
        assert!(r.submit_ms <= late, "{who}: its submit took {:.1} ms\n{summary}", r.submit_ms);
        // Less what the machine took from the thread (its run-queue wait,
        // the hypervisor's steal: tests/src/cpu_wait.rs).
        assert!(
            r.unexplained_ms() <= late,
            "{who}: reported {:.1} ms after the submit's end + T, {:.1} ms of it unexplained by the machine\n{summary}",
            r.over_deadline_ms,
            r.unexplained_ms()
        );
        assert!(
            r.back_after_ready_ms <= slow,
            "{who}: answered {:.1} ms after ready\n{summary}",
            r.back_after_ready_ms
        );
    }
    assert_eq!(t.wrong, 0, "{summary}");
    assert!(t.answered_after_restart >= 3 * config.settle * config.waits.len() as u64, "{summary}");
    assert_eq!(t.daemon_gone, 3 * config.waits.len() as u64, "{summary}");
    assert_eq!(t.reconnects, t.daemon_gone, "{summary}");
    assert_eq!((t.timeouts, t.error_count), (0, 0), "{summary}");
    assert!(report.daemon_summary.contains("sgp 0 (0.00 per request)"), "{}", report.daemon_summary);
}

#[test]
fn a_daemon_killed_under_load_is_reported_and_every_request_after_the_restart_is_right() {
    let scope = Scope::new("kill-daemon-load").serial(120);
    let daemon = scope.daemon(&["--wait", "hybrid"]);
    let before = shm_files(daemon.pid());
    let clients: Vec<Proc> = (0..3)
        .map(|k| {
            let wait = ["spin", "hybrid", "event"][k];
            scope.start_load(&[
                "--duration",
                "6",
                "--rate",
                "500",
                "--timeout-ms",
                "300",
                "--wait",
                wait,
                "--reconnect-within",
                "20",
                "--tag",
                &(40 + k).to_string(),
            ])
        })
        .collect();
    // Under load: the daemon serves all three (it maps all of each).
    for c in &clients {
        let (_, ok) =
            poll_until(Duration::from_secs(20), || daemon_maps_all_of(daemon.pid(), c.pid(), &before), |ok| *ok);
        assert!(ok, "client {} was never served", c.pid());
    }
    daemon.kill();
    // The clients found it gone: looking for a daemon again, they cleaned up
    // after the dead one (its two nodes) before the new one starts.
    let (states, gone) = poll_until(Duration::from_secs(20), || node_states(scope.root()), |&(_, dead)| dead == 0);
    assert!(gone, "nobody cleaned up after the killed daemon: {states:?} (alive, dead)");
    let daemon = scope.daemon(&["--wait", "hybrid"]);
    for (k, c) in clients.into_iter().enumerate() {
        let out = c.finish(Duration::from_secs(60));
        let kv = kv(&out);
        assert!(out.status.success(), "client {k}: {}", String::from_utf8_lossy(&out.stderr));
        assert!(count(&kv, "daemon_gone") >= 1, "client {k} did not notice: {kv:?}");
        assert_eq!(count(&kv, "reconnects"), count(&kv, "daemon_gone"), "client {k}: {kv:?}");
        for key in ["lost", "duplicated", "misrouted", "wrong"] {
            assert_eq!(count(&kv, key), 0, "client {k}: {key} in {kv:?}");
        }
        assert!(count(&kv, "answered") > 1000, "client {k}: {kv:?}");
    }
    daemon.stop();
}

#[test]
fn clients_that_never_read_do_not_block_the_others() {
    let scope = Scope::new("never-read").serial(60);
    let daemon = scope.daemon(&["--wait", "hybrid"]);
    let before = shm_files(daemon.pid());
    let hogs: Vec<Proc> = (0..3)
        .map(|k| scope.start_load(&["--never-read", "--duration", "5", "--tag", &(70 + k).to_string()]))
        .collect();
    // The hogs are in: the daemon maps all of each.
    for h in &hogs {
        let (_, ok) =
            poll_until(Duration::from_secs(20), || daemon_maps_all_of(daemon.pid(), h.pid(), &before), |ok| *ok);
        assert!(ok, "hog {} never reached the daemon", h.pid());
    }
    let observer = scope.load(&["--duration", "3", "--rate", "1000", "--timeout-ms", "1000"]);
    assert_clean(&observer, "observer");
    let closed = scope.load(&["--requests", "20000", "--in-flight", "8"]);
    assert_clean(&closed, "closed-loop client");
    for h in hogs {
        assert!(h.finish(Duration::from_secs(30)).status.success());
    }
    daemon.stop();
}

#[test]
fn garbage_from_one_client_never_touches_anothers_answers() {
    let scope = Scope::new("garbage").serial(60);
    let daemon = scope.daemon(&["--wait", "hybrid"]);
    let vandals: Vec<Proc> =
        (0..2).map(|k| scope.start_load(&["--garbage", "--duration", "4", "--tag", &(90 + k).to_string()])).collect();
    let observer = scope.load(&["--duration", "3", "--rate", "1000", "--timeout-ms", "1000"]);
    assert_clean(&observer, "observer");
    for v in vandals {
        let out = v.finish(Duration::from_secs(30));
        assert_clean(&out, "garbage client");
        assert!(count(&kv(&out), "answered") > 100);
    }
    let summary = daemon.stop_summary();
    assert!(summary.contains("non_finite_input"), "{summary}");
}

/// The version-1 request, kept here as it was (176 bytes): a v1 client.
#[repr(C)]
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("sgp.Request.v1")]
struct RequestV1 {
    raw: [u64; 22],
}

/// The version-1 request header (16 bytes).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, ZeroCopySend)]
#[type_name("sgp.RequestHeader.v1")]
struct RequestHeaderV1 {
    listener_id: [u64; 2],
}

/// The version-1 response (352 bytes).
#[repr(C)]
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("sgp.Response.v1")]
struct ResponseV1 {
    raw: [u64; 44],
}

/// Same size and fields as sgp.SampleIn.v2, another type name.
#[repr(C)]
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("sgp.SampleIn.v3")]
struct RenamedSample {
    raw: [u64; 19],
}

/// The v2 name with another size.
#[repr(C)]
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("sgp.SampleIn.v2")]
struct ResizedSample {
    raw: [u64; 20],
}

#[test]
fn a_client_built_for_another_layout_is_refused_at_connect() {
    // The test process opens the service itself: the process's root.
    let scope = Scope::in_process("layout").watched(30);
    let service = scope.service.clone();
    let daemon = scope.daemon(&[]);
    let node = sgp_ipc::service::node("sgp-test-layout").unwrap();
    let name = ServiceName::new(&service).unwrap();
    // A version-1 client (its structs as they were) is refused, never misread.
    let v1 = node
        .service_builder(&name)
        .request_response::<RequestV1, ResponseV1>()
        .request_user_header::<RequestHeaderV1>()
        .enable_fire_and_forget_requests(false)
        .enable_safe_overflow_for_requests(true)
        .enable_safe_overflow_for_responses(true)
        .open();
    assert!(format!("{:?}", v1.err()).contains("IncompatibleRequestOrResponseType"));
    // The sgp client reports it in words.
    let e = sgp_ipc::service::open_request_response(&node, &service).map(|_| ());
    assert!(e.is_ok(), "a v2 client opens it: {e:?}");
    let renamed = node
        .service_builder(&name)
        .request_response::<[RenamedSample], [SampleOut]>()
        .request_user_header::<RequestHeader>()
        .response_user_header::<ResponseHeader>()
        .open();
    assert!(format!("{:?}", renamed.err()).contains("IncompatibleRequestOrResponseType"));
    let resized = node
        .service_builder(&name)
        .request_response::<[ResizedSample], [SampleOut]>()
        .request_user_header::<RequestHeader>()
        .response_user_header::<ResponseHeader>()
        .open();
    assert!(format!("{:?}", resized.err()).contains("IncompatibleRequestOrResponseType"));
    // Without the header types, or as a fixed-size payload: refused too.
    let headerless = node.service_builder(&name).request_response::<[SampleIn], [SampleOut]>().open();
    assert!(headerless.is_err());
    let fixed = node
        .service_builder(&name)
        .request_response::<SampleIn, SampleOut>()
        .request_user_header::<RequestHeader>()
        .response_user_header::<ResponseHeader>()
        .open();
    assert!(fixed.is_err());
    // The daemon keeps serving correct clients.
    assert!(scope.load(&["--requests", "500"]).status.success());
    daemon.stop();
}

#[test]
fn another_user_can_neither_read_nor_write_the_service() {
    let _watchdog = watchdog("other-user", 60);
    // The check switches to `nobody`, which only root can do.
    // SAFETY: geteuid has no preconditions.
    let euid = unsafe { libc::geteuid() };
    if euid != 0 {
        println!("skipped: needs root to switch users (setpriv --reuid=65534); running as uid {euid}");
        return;
    }
    let scope = Scope::new("other-user");
    let service = scope.service.clone();
    let daemon = scope.daemon(&[]);
    let out = scope
        .command(std::path::Path::new("setpriv"))
        .args(["--reuid=65534", "--regid=65534", "--clear-groups"])
        .arg(bin("sgp"))
        .args(["load", "--service", &service, "--requests", "10", "--timeout-ms", "200"])
        .output()
        .expect("setpriv (util-linux) is needed for this test");
    assert_eq!(
        out.status.code(),
        Some(4),
        "another user reached the service: {}",
        String::from_utf8_lossy(&out.stdout)
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("owner-only"), "{stderr}");
    // Every shared-memory segment of the daemon is owner-only.
    use std::os::unix::fs::PermissionsExt;
    let maps = std::fs::read_to_string(format!("/proc/{}/maps", daemon.proc.child.id())).unwrap();
    let mut checked = 0;
    for path in maps.lines().filter_map(|l| l.split_whitespace().last()).filter(|p| p.starts_with("/dev/shm/")) {
        let mode = std::fs::metadata(path).unwrap().permissions().mode() & 0o777;
        if path.ends_with(".global_mgmt") {
            continue; // iceoryx2's 16-byte node counter: 0666 by design (see docs/security.md)
        }
        assert_eq!(mode & 0o077, 0, "{path} is {mode:o}");
        checked += 1;
    }
    assert!(checked >= 2, "no shared memory found in the daemon's maps");
    // The daemon is unharmed.
    assert!(scope.load(&["--requests", "500"]).status.success());
    daemon.stop();
}

/// A foreign client whose port sends more than `WINDOW` samples (more than
/// a response can hold) gets an answer all the same: its header alone,
/// `bad_request`, no samples; the next request of the right size is
/// answered as usual.
#[test]
fn a_window_larger_than_the_protocol_s_gets_bad_request_and_no_samples() {
    use sgp_ipc::wire::{Kind, WINDOW};
    let scope = Scope::in_process("oversize").serial(30);
    let daemon = scope.daemon(&[]);
    let node = sgp_ipc::service::node("sgp-test-oversize").unwrap();
    let rr = sgp_ipc::service::open_request_response(&node, &scope.service).unwrap();
    let port = rr.client_builder().initial_max_slice_len(2 * WINDOW).create().unwrap();
    let sample = SampleIn::inverse(&sgp_core::Case::new(1).unwrap().samples(3)[1]);
    let ask = |n: usize, seq: u64| -> (ResponseHeader, usize, u32) {
        let mut loan = port.loan_slice_uninit(n).unwrap();
        for s in loan.payload_mut() {
            s.write(sample);
        }
        *loan.user_header_mut() = RequestHeader { seq, tag: 77, kind: Kind::Inverse.code(), ..Default::default() };
        // SAFETY: every element was written above.
        let pending = unsafe { loan.assume_init() }.send().unwrap();
        let deadline = Instant::now() + Duration::from_secs(5);
        loop {
            if let Some(r) = pending.receive().unwrap() {
                let first = r.payload().first().map_or(u32::MAX, |o| o.status);
                return (*r.user_header(), r.payload().len(), first);
            }
            assert!(Instant::now() < deadline, "no answer to {n} samples");
            std::hint::spin_loop();
        }
    };
    let (h, len, _) = ask(WINDOW + 1, 1);
    assert_eq!((h.seq, h.tag, h.status, h.count, len), (1, 77, sgp_core::Status::BadRequest.code(), 0, 0));
    let (h, len, first) = ask(WINDOW, 2);
    assert_eq!((h.seq, h.status, h.count, len, first), (2, 0, WINDOW as u32, WINDOW, 0));
    drop(port);
    daemon.stop();
}
