//! The client's hot path allocates nothing of sgp's own per request, against
//! a real sgpd, in every wait mode: `Client::solve_in_place` and the copying
//! `Client::call`, and (spin and hybrid) the whole measuring loop of
//! `sgp bench`, closed loop and paced, for every request kind and in
//! windows. iceoryx2's own allocations are
//! counted apart, reported and bounded. The daemon's summary is held to the
//! same rule. The one counting-allocator test of the workspace's clients;
//! the harness is `sgp-tests` (watchdog, a root of the process's own).

use std::sync::atomic::AtomicU64;
use std::sync::Arc;
use std::time::Duration;

use sgp_bench::harness::{Amount, Harness, LoopConfig, Recorder, Target};
use sgp_bench::session::samples;
use sgp_client::client::{Client, ClientOptions};
use sgp_client::pacing::Pacing;
use sgp_client::requests::request_inputs;
use sgp_core::alloc_count::{counts, CountingAllocator};
use sgp_core::Case;
use sgp_ipc::wait::WaitMode;
use sgp_ipc::wire::{Kind, SampleIn};
use sgp_tests::{watchdog, Scope};

#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

fn check(wait: WaitMode, name: &'static str) {
    let _serial = sgp_tests::exclusive();
    let _watchdog = watchdog(name, 120);
    // The test process connects itself: the process's root.
    let scope = Scope::in_process(name);
    let daemon = scope.daemon(&["--wait", wait.name()]);
    let options = ClientOptions { wait: wait.into(), ..ClientOptions::default() };
    let mut client = Client::connect(&scope.service, options).expect("connect");
    let traj = samples(Case::new(3).unwrap(), Pacing::ClosedLoop);
    let timeout = Duration::from_secs(2);

    // Warm up: the first requests set up connections inside iceoryx2.
    for s in traj.iter().take(200) {
        client.call_in_place(1, |_, r| r[0] = SampleIn::inverse(s), timeout, |_, _| ()).unwrap();
    }
    // call_in_place, and the copying form (a SampleOut copy on the stack).
    let n: u64 = if wait == WaitMode::Event { 1000 } else { 2000 };
    let before = counts();
    let (mut ok, mut check) = (0u64, 0.0);
    for s in traj.iter().cycle().take(n as usize) {
        ok += client
            .call_in_place(1, |_, r| r[0] = SampleIn::inverse(s), timeout, |_, a| (a[0].status == 0) as u64)
            .unwrap();
        let (r, _) = client.call(s, timeout).unwrap();
        check += r.a[5] + r.lambda[17];
    }
    let a = counts() - before;
    assert_eq!(ok, n);
    assert!(check.is_finite());
    let per = a.theirs as f64 / (2 * n) as f64;
    eprintln!(
        "{wait}: call_in_place + call: sgp {} allocations, iceoryx2 {} ({per:.2} per round trip)",
        a.ours, a.theirs
    );
    assert_eq!(a.ours, 0, "{wait}: sgp allocated {} times in {} round trips", a.ours, 2 * n);
    assert!(a.theirs > 0, "iceoryx2's allocations were not counted (is the counting allocator installed?)");
    assert!(per < 10.0, "{wait}: iceoryx2 allocated {per} per round trip (expected about 1-3)");

    // The bench's measuring loop: closed loop for every kind (windows of 1,
    // 8 and 64), then paced at 20 kHz.
    if wait != WaitMode::Event {
        let done = Arc::new(AtomicU64::new(0));
        let model = sgp_core::platform_file::load_platform("tsai2000").unwrap();
        let rate = Pacing::rate(20_000.0).unwrap();
        for (pacing, kind, window) in [
            (Pacing::ClosedLoop, Kind::Inverse, 1),
            (Pacing::ClosedLoop, Kind::Fk, 8),
            (Pacing::ClosedLoop, Kind::Forward, 64),
            (rate, Kind::Inverse, 1),
        ] {
            let config =
                LoopConfig { pacing, deadline: None, timeout, warmup: 100, phase: Duration::ZERO, kind, window };
            let mut harness = Harness::new(config, request_inputs(kind, &model, &traj), done.clone());
            let mut rec = Recorder::new(0);
            let before = counts();
            harness.run_block(&mut client, Target::Daemon, &mut rec, Amount::Requests(n)).unwrap();
            let outer = counts() - before;
            let c = rec.counts;
            eprintln!(
                "{wait}, {pacing:?}, {kind:?} x {window}: loop counted sgp {} / iceoryx2 {}",
                c.allocs_ours, c.allocs_theirs
            );
            let samples = n * window as u64;
            assert_eq!((c.requests, c.run.sent, c.run.ok(), c.run.lost, c.run.misrouted), (n, samples, samples, 0, 0));
            assert_eq!(rec.rtt.len(), n);
            assert_eq!(c.allocs_ours, 0, "the bench loop allocated {} times ({pacing:?})", c.allocs_ours);
            assert!(c.allocs_theirs >= n, "iceoryx2 allocates per request in 0.10; counted {}", c.allocs_theirs);
            // What the loop counted is what happened around it (warm-up included outside).
            assert!(outer.ours == 0 && outer.theirs >= c.allocs_theirs, "{outer:?} vs {c:?}");
        }
    }

    drop(client);
    let summary = String::from_utf8_lossy(&daemon.stop().stderr).into_owned();
    let line = summary
        .lines()
        .find(|l| l.starts_with("heap allocations in the request loop:"))
        .unwrap_or_else(|| panic!("{summary}"));
    assert!(line.starts_with("heap allocations in the request loop: sgp 0 (0.00 per request), iceoryx2 "), "{line}");
}

#[test]
fn no_allocation_of_sgp_per_request_spin() {
    check(WaitMode::Spin, "alloc-spin");
}

#[test]
fn no_allocation_of_sgp_per_request_hybrid() {
    check(WaitMode::Hybrid, "alloc-hybrid");
}

#[test]
fn no_allocation_of_sgp_per_request_event() {
    check(WaitMode::Event, "alloc-event");
}
