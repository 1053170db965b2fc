//! `sgp load --kind inverse|forward|fk --window W` against a real `sgpd`:
//! every sample of every window answered, each answer equal bit for bit to
//! the offline one of its kind (forward kinematics along the daemon's warm
//! start, request after request), bad samples answered `non_finite_input`
//! without touching their window neighbours, garbage of every kind and
//! length answered with the invariants, and a daemon serving another
//! platform caught for every kind.

use std::collections::HashMap;
use std::process::Output;

use sgp_tests::{count, data, exclusive, parse_kv, watchdog, Scope};

mod common;
use common::stderr;

const KINDS: [&str; 3] = ["inverse", "forward", "fk"];
const WINDOWS: [u64; 3] = [1, 7, 64];

fn kv(out: &Output) -> HashMap<String, String> {
    parse_kv(&String::from_utf8_lossy(&out.stdout))
}

/// Requests of `window` samples: about 1500 samples (more than the seven
/// cases' 1407, so that the stream wraps around), at least 30 requests.
fn requests_for(window: u64) -> u64 {
    (1500 / window).clamp(30, 300)
}

/// A valid run's counts: every sample sent answered, nothing lost,
/// duplicated, mis-routed or wrong; returns the counts.
fn assert_valid(out: &Output, what: &str, requests: u64, window: u64) -> HashMap<String, String> {
    let kv = kv(out);
    assert!(
        out.status.success(),
        "{what}: exit {:?}\n{}\n{}",
        out.status.code(),
        String::from_utf8_lossy(&out.stdout),
        stderr(out)
    );
    assert_eq!(count(&kv, "requests"), requests, "{what}: {kv:?}");
    assert_eq!(count(&kv, "sent"), requests * window, "{what}: samples sent, {kv:?}");
    assert_eq!(count(&kv, "answered"), count(&kv, "sent"), "{what}: {kv:?}");
    for key in ["lost", "duplicated", "misrouted", "wrong", "lost_in_outage"] {
        assert_eq!(count(&kv, key), 0, "{what}: {key} in {kv:?}\n{}", stderr(out));
    }
    assert_eq!(kv.get("window").map(String::as_str), Some(window.to_string().as_str()), "{what}");
    kv
}

#[test]
fn every_kind_in_windows_of_1_7_64_is_the_offline_answer_bit_for_bit() {
    let scope = Scope::new("load-kinds").serial(600);
    let daemon = scope.daemon(&["--wait", "hybrid"]);
    for (i, kind) in KINDS.iter().enumerate() {
        for (j, window) in WINDOWS.iter().enumerate() {
            let requests = requests_for(*window);
            // 1, 4 and 8 requests in flight: the warm start follows the send order.
            let depth = ["1", "4", "8"][(i + j) % 3];
            let (r, w) = (requests.to_string(), window.to_string());
            let args = ["--kind", kind, "--window", &w, "--requests", &r, "--in-flight", depth, "--timeout-ms", "5000"];
            let out = scope.load(&args);
            let what = format!("{kind} window {window} in flight {depth}");
            let kv = assert_valid(&out, &what, requests, *window);
            assert_eq!(kv.get("kind").map(String::as_str), Some(*kind), "{what}");
            // The seven cases are feasible for every kind, the warm start
            // across the jumps between cases included.
            assert_eq!(count(&kv, "status_ok"), requests * window, "{what}: {kv:?}");
        }
    }
    let summary = stderr(&daemon.stop());
    assert!(summary.contains("sgp 0 (0.00 per request)"), "{summary}");
    // The daemon counts them by kind, as sent.
    let each: u64 = WINDOWS.iter().map(|w| requests_for(*w)).sum();
    let by_kind = format!("requests by kind: inverse {each}, forward {each}, fk {each}, cue 0, unknown 0");
    assert!(summary.contains(&by_kind), "no `{by_kind}` in {summary}");
}

#[test]
fn a_bad_sample_is_non_finite_input_and_its_window_neighbours_are_answered() {
    let scope = Scope::new("load-bad").serial(600);
    let daemon = scope.daemon(&["--wait", "hybrid"]);
    for kind in KINDS {
        for window in WINDOWS {
            let requests = requests_for(window) / 2;
            let (r, w) = (requests.to_string(), window.to_string());
            for bad_every in [5u64, 64] {
                let b = bad_every.to_string();
                let args = ["--kind", kind, "--window", &w, "--requests", &r, "--bad-every", &b, "--in-flight", "3"];
                let out = scope.load(&args);
                let what = format!("{kind} window {window} bad every {bad_every}");
                let kv = assert_valid(&out, &what, requests, window);
                let sent = requests * window;
                assert_eq!(count(&kv, "status_non_finite_input"), sent / bad_every, "{what}: {kv:?}");
                assert_eq!(count(&kv, "status_ok"), sent - sent / bad_every, "{what}: {kv:?}");
                assert_eq!(count(&kv, "failed"), sent / bad_every, "{what}: {kv:?}");
            }
        }
    }
    // Paced, with one bad sample in each window of 7: the same.
    let out = scope.load(&["--kind", "fk", "--window", "7", "--requests", "100", "--bad-every", "7", "--rate", "500"]);
    let kv = assert_valid(&out, "fk paced", 100, 7);
    assert_eq!(count(&kv, "status_non_finite_input"), 100, "{kv:?}");
    daemon.stop();
}

#[test]
fn garbage_of_every_kind_and_length_is_answered_with_the_invariants() {
    let scope = Scope::new("load-garbage").serial(300);
    let daemon = scope.daemon(&["--wait", "hybrid"]);
    let out = scope.load(&["--garbage", "--requests", "400", "--timeout-ms", "5000"]);
    let kv = kv(&out);
    assert!(out.status.success(), "{kv:?}\n{}", stderr(&out));
    assert_eq!(count(&kv, "requests"), 400);
    assert!(count(&kv, "sent") > 400 * 16, "windows of 1..64 samples: {kv:?}");
    assert_eq!(count(&kv, "answered"), count(&kv, "sent"), "{kv:?}");
    for key in ["lost", "duplicated", "misrouted", "wrong"] {
        assert_eq!(count(&kv, key), 0, "{key} in {kv:?}");
    }
    // Unknown kinds and flags among them, and numbers of every size.
    for key in ["status_bad_request", "status_non_finite_input"] {
        assert!(count(&kv, key) > 0, "{key} in {kv:?}");
    }
    assert_eq!(kv.get("kind").map(String::as_str), Some("garbage"));
    // Windows of one sample, as before.
    let out = scope.load(&["--garbage", "--requests", "200", "--window", "1"]);
    let one = self::kv(&out);
    assert!(out.status.success(), "{one:?}\n{}", stderr(&out));
    assert_eq!((count(&one, "sent"), count(&one, "answered")), (200, 200), "{one:?}");
    // The daemon saw every kind, unknown codes (1 in 16) among them.
    let summary = stderr(&daemon.stop());
    let line =
        summary.lines().find_map(|l| l.strip_prefix("requests by kind: ")).unwrap_or_else(|| panic!("{summary}"));
    let by_kind: Vec<(&str, u64)> = line
        .split(", ")
        .map(|f| f.split_once(' ').map(|(k, n)| (k, n.parse().unwrap_or(0))).unwrap_or_else(|| panic!("{line}")))
        .collect();
    assert_eq!(
        by_kind.iter().map(|(k, _)| *k).collect::<Vec<_>>(),
        ["inverse", "forward", "fk", "cue", "unknown"],
        "{line}"
    );
    assert_eq!(by_kind.iter().map(|(_, n)| n).sum::<u64>(), 600, "{line}");
    assert!(by_kind.iter().all(|(_, n)| *n > 0), "{line}");
}

/// The check is a real one: a daemon serving another platform (desk6) gives
/// other answers for every kind, and the run is not valid (exit 5).
#[test]
fn a_daemon_serving_another_platform_is_caught_for_every_kind() {
    let scope = Scope::new("load-other").serial(300);
    let desk = data("desk6.toml").display().to_string();
    let daemon = scope.daemon(&["--platform", &desk, "--wait", "hybrid"]);
    for kind in KINDS {
        for window in ["1", "64"] {
            let out = scope.load(&["--kind", kind, "--window", window, "--requests", "10", "--case", "1"]);
            let kv = kv(&out);
            assert_eq!(out.status.code(), Some(5), "{kind} {window}: {kv:?}\n{}", stderr(&out));
            assert_eq!(count(&kv, "answered"), count(&kv, "sent"), "{kv:?}");
            assert_eq!(count(&kv, "wrong"), count(&kv, "sent"), "{kind} {window}: every answer differs, {kv:?}");
            assert!(stderr(&out).contains("first wrong answer: request 1, sample 0"), "{}", stderr(&out));
        }
    }
    daemon.stop();
}

#[test]
fn the_window_and_the_kind_are_checked_and_reported() {
    let scope = Scope::new("load-args").serial(120);
    for bad in [["--window", "0"], ["--window", "65"], ["--kind", "dense"]] {
        let out = scope.load(&bad);
        assert_eq!(out.status.code(), Some(2), "{bad:?}: {}", stderr(&out));
    }
    let daemon = scope.daemon(&["--wait", "hybrid"]);
    let out = scope.load(&["--kind", "forward", "--window", "8", "--requests", "5", "--json"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let j: serde_json::Value =
        serde_json::from_str(String::from_utf8_lossy(&out.stdout).trim()).expect("one JSON object");
    assert_eq!((j["kind"].as_str(), j["window"].as_u64(), j["requests"].as_u64()), (Some("forward"), Some(8), Some(5)));
    assert_eq!(
        (j["sent"].as_u64(), j["answered"].as_u64(), j["by_status"]["ok"].as_u64()),
        (Some(40), Some(40), Some(40))
    );
    // The defaults: inverse, one sample per request.
    let out = scope.load(&["--requests", "3"]);
    let kv = assert_valid(&out, "defaults", 3, 1);
    assert_eq!(kv.get("kind").map(String::as_str), Some("inverse"));
    daemon.stop();
}

/// `sgp load --kind fk` through incidents, with the daemon's warm start in
/// doubt: a daemon killed and started again at once (the load's port
/// reaches the new one: its requests in flight are lost, and the new daemon
/// has no warm start for it), and a daemon paused longer than the timeout
/// (the same daemon, which solves the lost requests later: its warm start
/// goes through them). Windows of 2 with every third sample bad: some
/// requests that start cold after the incident begin with a bad sample, so
/// that their second sample starts from whatever warm start the daemon
/// still has. Nothing may be counted wrong, mis-routed or duplicated.
#[test]
fn fk_load_stays_right_through_a_restarted_and_a_paused_daemon() {
    use sgp_tests::{bin, daemon_maps_all_of, poll_until, shm_files};
    use std::time::Duration;
    let _serial = exclusive();
    let _watchdog = watchdog("load-fk-incidents", 300);
    for incident in ["restart", "pause"] {
        let scope = Scope::new(&format!("load-fk-{incident}"));
        let daemon = scope.daemon(&["--wait", "hybrid"]);
        let before = shm_files(daemon.pid());
        let timeout_ms = if incident == "restart" { "2000" } else { "300" };
        let args = [
            "load",
            "--service",
            &scope.service,
            "--kind",
            "fk",
            "--window",
            "2",
            "--bad-every",
            "3",
            "--in-flight",
            "8",
            "--duration",
            "5",
            "--timeout-ms",
            timeout_ms,
            "--reconnect-within",
            "20",
        ];
        let load = scope.start(&bin("sgp"), &args);
        let (_, served) =
            poll_until(Duration::from_secs(20), || daemon_maps_all_of(daemon.pid(), load.pid(), &before), |ok| *ok);
        assert!(served, "{incident}: the load client was never served");
        let daemon = if incident == "restart" {
            daemon.kill();
            scope.daemon(&["--wait", "hybrid"])
        } else {
            daemon.proc.signal(libc::SIGSTOP);
            // The fault itself: paused for three timeouts.
            std::thread::sleep(Duration::from_millis(900));
            daemon.proc.signal(libc::SIGCONT);
            daemon
        };
        let out = load.finish(Duration::from_secs(120));
        let kv = kv(&out);
        assert!(matches!(out.status.code(), Some(0 | 5)), "{incident}: {kv:?}\n{}", stderr(&out));
        assert!(count(&kv, "lost") + count(&kv, "daemon_gone") > 0, "{incident}: no incident seen, {kv:?}");
        assert_eq!(count(&kv, "reconnects"), count(&kv, "daemon_gone"), "{incident}: {kv:?}");
        // Every sample sent is accounted for, those in flight when the
        // daemon was found gone included.
        let accounted = count(&kv, "answered") + count(&kv, "lost") + count(&kv, "lost_in_outage");
        assert_eq!(count(&kv, "sent"), accounted, "{incident}: {kv:?}");
        for key in ["wrong", "misrouted", "duplicated"] {
            assert_eq!(count(&kv, key), 0, "{incident}: {key} in {kv:?}\n{}", stderr(&out));
        }
        assert!(count(&kv, "status_ok") > 1000, "{incident}: {kv:?}");
        daemon.stop();
    }
}
