//! Faults, with the real binaries, bounded in time: clients killed with
//! requests in flight, the daemon killed under load, clients that never
//! read, garbage-sending clients, clients built for another layout, another
//! user.

use std::time::{Duration, Instant};

use iceoryx2::prelude::*;
use sgp_ipc::wire::{RequestHeader, Response};
use sgp_tests::{bin, count, exclusive, parse_kv, sgp, shm_footprint, unique_service, watchdog, Daemon, Proc};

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

#[test]
fn clients_killed_with_requests_in_flight_fifty_times_leave_no_trace() {
    let _serial = exclusive();
    let _watchdog = watchdog("kill-50", 180);
    let service = unique_service("kill-50");
    let daemon = Daemon::start(&service, &["--wait", "hybrid"]);
    let pid = daemon.proc.child.id();
    let sgp_bin = bin("sgp");
    let observer = Proc::start(
        &sgp_bin,
        &["load", "--service", &service, "--duration", "16", "--rate", "500", "--timeout-ms", "2000", "--tag", "1"],
    );
    std::thread::sleep(Duration::from_millis(500));
    let baseline = shm_footprint(pid);
    for k in 0..50 {
        let victim = Proc::start(
            &sgp_bin,
            &[
                "load",
                "--service",
                &service,
                "--requests",
                "1000000000",
                "--in-flight",
                "8",
                "--tag",
                &(100 + k).to_string(),
            ],
        );
        std::thread::sleep(Duration::from_millis(150 + 10 * (k % 5)));
        victim.signal(libc::SIGKILL);
        let _ = victim.finish(Duration::from_secs(10));
    }
    let peak = shm_footprint(pid);
    // The housekeeping thread cleans up after dead clients every second.
    let started = Instant::now();
    let mut after = shm_footprint(pid);
    while after > baseline && started.elapsed() < Duration::from_secs(10) {
        std::thread::sleep(Duration::from_millis(200));
        after = shm_footprint(pid);
    }
    println!("daemon shared memory: baseline {baseline:?}, after 50 kills {peak:?}, after cleanup {after:?}");
    assert!(after.0 <= baseline.0 && after.1 <= baseline.1, "leak: {baseline:?} -> {after:?}");
    assert_clean(&observer.finish(Duration::from_secs(60)), "observer");
    let out = sgp(&["load", "--service", &service, "--requests", "2000", "--in-flight", "4"]);
    assert_clean(&out, "a new client");
    let summary = String::from_utf8_lossy(&daemon.stop().stderr).into_owned();
    assert!(summary.contains("sgp 0 (0.00 per request)"), "{summary}");
}

#[test]
fn a_daemon_killed_under_load_is_reported_and_every_request_after_the_restart_is_right() {
    let _serial = exclusive();
    let _watchdog = watchdog("kill-daemon-load", 120);
    let service = unique_service("kill-daemon-load");
    let daemon = Daemon::start(&service, &["--wait", "hybrid"]);
    let sgp_bin = bin("sgp");
    let clients: Vec<Proc> = (0..3)
        .map(|k| {
            let wait = ["spin", "hybrid", "event"][k];
            Proc::start(
                &sgp_bin,
                &[
                    "load",
                    "--service",
                    &service,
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
                ],
            )
        })
        .collect();
    std::thread::sleep(Duration::from_millis(1500));
    daemon.kill();
    std::thread::sleep(Duration::from_millis(500));
    let daemon = Daemon::start(&service, &["--wait", "hybrid"]);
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
    let _serial = exclusive();
    let _watchdog = watchdog("never-read", 60);
    let service = unique_service("never-read");
    let daemon = Daemon::start(&service, &["--wait", "hybrid"]);
    let sgp_bin = bin("sgp");
    let hogs: Vec<Proc> = (0..3)
        .map(|k| {
            Proc::start(
                &sgp_bin,
                &["load", "--service", &service, "--never-read", "--duration", "5", "--tag", &(70 + k).to_string()],
            )
        })
        .collect();
    std::thread::sleep(Duration::from_millis(300));
    let observer = sgp(&["load", "--service", &service, "--duration", "3", "--rate", "1000", "--timeout-ms", "1000"]);
    assert_clean(&observer, "observer");
    let closed = sgp(&["load", "--service", &service, "--requests", "20000", "--in-flight", "8"]);
    assert_clean(&closed, "closed-loop client");
    for h in hogs {
        assert!(h.finish(Duration::from_secs(30)).status.success());
    }
    daemon.stop();
}

#[test]
fn garbage_from_one_client_never_touches_anothers_answers() {
    let _serial = exclusive();
    let _watchdog = watchdog("garbage", 60);
    let service = unique_service("garbage");
    let daemon = Daemon::start(&service, &["--wait", "hybrid"]);
    let sgp_bin = bin("sgp");
    let vandals: Vec<Proc> = (0..2)
        .map(|k| {
            Proc::start(
                &sgp_bin,
                &["load", "--service", &service, "--garbage", "--duration", "4", "--tag", &(90 + k).to_string()],
            )
        })
        .collect();
    let observer = sgp(&["load", "--service", &service, "--duration", "3", "--rate", "1000", "--timeout-ms", "1000"]);
    assert_clean(&observer, "observer");
    for v in vandals {
        let out = v.finish(Duration::from_secs(30));
        assert_clean(&out, "garbage client");
        assert!(count(&kv(&out), "answered") > 100);
    }
    let summary = String::from_utf8_lossy(&daemon.stop().stderr).into_owned();
    assert!(summary.contains("non_finite_input"), "{summary}");
}

/// Same size and fields as sgp.Request.v1, another type name.
#[repr(C)]
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("sgp.Request.v2")]
struct RenamedRequest {
    raw: [u64; 22],
}

/// The v1 name with another size.
#[repr(C)]
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("sgp.Request.v1")]
struct ResizedRequest {
    raw: [u64; 23],
}

#[test]
fn a_client_built_for_another_layout_is_refused_at_connect() {
    let _watchdog = watchdog("layout", 30);
    let service = unique_service("layout");
    let daemon = Daemon::start(&service, &[]);
    let node = sgp_ipc::service::node("sgp-test-layout").unwrap();
    let name = ServiceName::new(&service).unwrap();
    let renamed = node
        .service_builder(&name)
        .request_response::<RenamedRequest, Response>()
        .request_user_header::<RequestHeader>()
        .open();
    assert!(format!("{:?}", renamed.err()).contains("IncompatibleRequestOrResponseType"));
    let resized = node
        .service_builder(&name)
        .request_response::<ResizedRequest, Response>()
        .request_user_header::<RequestHeader>()
        .open();
    assert!(format!("{:?}", resized.err()).contains("IncompatibleRequestOrResponseType"));
    // Without the header type, or creating with other settings: refused too.
    let headerless = node.service_builder(&name).request_response::<sgp_ipc::wire::Request, Response>().open();
    assert!(headerless.is_err());
    // The daemon keeps serving correct clients.
    assert!(sgp(&["load", "--service", &service, "--requests", "500"]).status.success());
    daemon.stop();
}

#[test]
fn another_user_can_neither_read_nor_write_the_service() {
    let _watchdog = watchdog("other-user", 60);
    // This workplace runs tests as root; the check switches to `nobody`.
    assert_eq!(unsafe { libc::geteuid() }, 0, "this test needs root to switch to another user (setpriv)");
    let service = unique_service("other-user");
    let daemon = Daemon::start(&service, &[]);
    let out = std::process::Command::new("setpriv")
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
    assert!(sgp(&["load", "--service", &service, "--requests", "500"]).status.success());
    daemon.stop();
}
