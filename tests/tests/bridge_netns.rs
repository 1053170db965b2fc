//! The Zenoh bridge across a real network hop: the remote client, the
//! proxy that delays and stalls the path, and the bridge with its daemon
//! each in a network namespace of its own, with their own addresses on
//! veth links (`sgp_tests::link_cuts`, `sgp_tests::netns`). Needs root (CI
//! is); elsewhere these tests fail unless `SGP_NO_NETNS=1` says to leave
//! them out. The full run (20 cuts) is `scripts/bridge-netns-report.sh`.

use std::path::Path;
use std::time::Duration;

use sgp_tests::link_cuts::{self, Config, Figures};
use sgp_tests::netns::{self, ip, Lab};
use sgp_tests::{watchdog, Scope};

#[test]
fn across_a_slow_hop_every_answer_is_right_or_a_timeout_and_service_returns_after_each_cut() {
    if !netns::available("bridge_netns") {
        return;
    }
    let _w = watchdog("bridge-netns-cuts", 150);
    let config = Config { cuts: 2, ..Config::default() };
    let run = link_cuts::run(&config);
    let figures = Figures::of(&run);
    eprintln!("{}", figures.text(&config));
    let problems = figures.problems(&config, Duration::from_millis(250));
    assert!(
        problems.is_empty(),
        "{problems:#?}\n{}\nbridge:\n{}\nproxy:\n{}\nclient:\n{}",
        figures.text(&config),
        run.bridge,
        run.proxy,
        run.client
    );
}

/// The namespaces of this test process now.
fn mine() -> Vec<String> {
    let prefix = format!("sgpns-{}-", std::process::id());
    std::fs::read_dir("/run/netns")
        .map(|d| {
            d.flatten()
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n.starts_with(&prefix))
                .collect()
        })
        .unwrap_or_default()
}

#[test]
fn a_lab_goes_with_its_processes_when_its_test_panics() {
    if !netns::available("bridge_netns") {
        return;
    }
    let scope = Scope::new("netns-lab").watched(60);
    let (pid, names) = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let lab = Lab::new(&["a", "b"]);
        lab.link(
            netns::End { host: "a", interface: "x0", address: "10.78.0.1/24" },
            netns::End { host: "b", interface: "x1", address: "10.78.0.2/24" },
        );
        // The namespaces exist, each with its own address.
        let shown = String::from_utf8_lossy(&ip(&["-n", lab.ns("b"), "addr", "show", "x1"]).stdout).into_owned();
        assert!(shown.contains("10.78.0.2/24"), "{shown}");
        assert!(!String::from_utf8_lossy(&ip(&["addr"]).stdout).contains("10.78.0."), "an address outside the lab");
        // A process in one, which would outlive the test.
        let mut p = lab.spawn(&scope, "a", Path::new("/bin/sh"), &["-c", "echo started; exec sleep 600"], false);
        p.wait_stdout("started", Duration::from_secs(10));
        let pid = p.pid();
        std::mem::forget(p);
        let names = vec![lab.ns("a").to_string(), lab.ns("b").to_string()];
        assert!(names.iter().all(|n| mine().contains(n)), "{names:?} not in {:?}", mine());
        std::panic::panic_any((pid, names));
    }))
    .expect_err("the closure panics")
    .downcast::<(u32, Vec<String>)>()
    .map(|b| *b)
    .expect("the panic's payload");
    let left: Vec<_> = mine().into_iter().filter(|n| names.contains(n)).collect();
    assert!(left.is_empty(), "left behind: {left:?}");
    // Killed (a zombie until reaped: its state says so).
    let state = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
    assert!(state.is_empty() || state.split(") ").nth(1).is_some_and(|s| s.starts_with('Z')), "still alive: {state}");
}
