//! The client's hot path allocates nothing of sgp's own per request, against
//! a real sgpd: `Client::solve_in_place` alone, and the whole measuring loop
//! of `sgp bench` (closed loop and paced), in spin and hybrid mode.
//! iceoryx2's own allocations are counted apart and reported. The daemon's
//! summary is held to the same rule. A watchdog aborts after 60 s.

use std::process::Stdio;
use std::sync::atomic::AtomicU64;
use std::sync::Arc;
use std::time::Duration;

use sgp_cli::bench::harness::{Amount, Harness, LoopConfig, Recorder, Target};
use sgp_cli::bench::session::samples;
use sgp_client::client::{Client, ClientOptions};
use sgp_client::pacing::Pacing;
use sgp_client::spawn::{find_sgpd, DaemonChild};
use sgp_core::alloc_count::{counts, CountingAllocator};
use sgp_core::Case;
use sgp_ipc::wait::WaitMode;

#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

fn watchdog() {
    std::thread::spawn(|| {
        std::thread::sleep(Duration::from_secs(60));
        eprintln!("watchdog: the allocation test did not finish within 60 s");
        std::process::abort(); // the daemon gets SIGTERM from the kernel (parent death signal)
    });
}

fn daemon(name: &str, wait: WaitMode, log: &std::path::Path) -> DaemonChild {
    assert!(
        find_sgpd().is_some(),
        "sgpd is not built: build the workspace's binaries first (`cargo build --workspace --bins`, as scripts/test.sh does)"
    );
    let service = format!("sgp-test/bench-alloc/{}/{name}", std::process::id());
    let file = std::fs::File::create(log).unwrap();
    DaemonChild::spawn_with_stderr(
        &service,
        &["--wait".into(), wait.name().into()],
        Stdio::from(file),
        libc::SIGTERM,
        Duration::from_secs(10),
    )
    .expect("start sgpd")
}

fn check(wait: WaitMode) {
    watchdog();
    let log = std::env::temp_dir().join(format!("sgp-bench-alloc-{}-{}.log", std::process::id(), wait.name()));
    let mut d = daemon(wait.name(), wait, &log);
    let options = ClientOptions { wait: wait.into(), ..ClientOptions::default() };
    let mut client = Client::connect(&d.service, options).expect("connect");
    let traj = samples(Case::new(3).unwrap(), Pacing::ClosedLoop);
    let timeout = Duration::from_secs(1);

    // solve_in_place alone, after a warm-up.
    for s in traj.iter().take(200) {
        client.solve_in_place(|r| r.set_sample(s), timeout, |_| ()).unwrap();
    }
    let n = 2000u64;
    let before = counts();
    let mut ok = 0u64;
    for s in traj.iter().cycle().take(n as usize) {
        ok += client.solve_in_place(|r| r.set_sample(s), timeout, |r| (r.status == 0) as u64).unwrap();
    }
    let a = counts() - before;
    assert_eq!(ok, n);
    eprintln!(
        "{wait}: solve_in_place: sgp {} allocations, iceoryx2 {} ({:.2} per request)",
        a.ours,
        a.theirs,
        a.theirs as f64 / n as f64
    );
    assert_eq!(a.ours, 0, "sgp allocated {} times in {n} requests", a.ours);
    assert!(a.theirs > 0, "iceoryx2's allocations were not counted (is the counting allocator installed?)");

    // The bench's measuring loop: closed loop, then paced at 20 kHz.
    let done = Arc::new(AtomicU64::new(0));
    for pacing in [Pacing::ClosedLoop, Pacing::rate(20_000.0).unwrap()] {
        let config = LoopConfig { pacing, deadline: None, timeout, warmup: 100, phase: Duration::ZERO };
        let mut harness = Harness::new(config, traj.clone(), done.clone());
        let mut rec = Recorder::new(0);
        let before = counts();
        harness.run_block(&mut client, Target::Daemon, &mut rec, Amount::Requests(n)).unwrap();
        let outer = counts() - before;
        let c = rec.counts;
        eprintln!("{wait}, {pacing:?}: loop counted sgp {} / iceoryx2 {}", c.allocs_ours, c.allocs_theirs);
        assert_eq!((c.run.sent, c.run.ok(), c.run.lost, c.run.misrouted), (n, n, 0, 0));
        assert_eq!(rec.rtt.len(), n);
        assert_eq!(c.allocs_ours, 0, "the bench loop allocated {} times ({pacing:?})", c.allocs_ours);
        assert!(c.allocs_theirs >= n, "iceoryx2 allocates per request in 0.10; counted {}", c.allocs_theirs);
        // What the loop counted is what happened around it (warm-up included outside).
        assert!(outer.ours == 0 && outer.theirs >= c.allocs_theirs, "{outer:?} vs {c:?}");
    }

    drop(client);
    d.stop();
    let summary = std::fs::read_to_string(&log).unwrap();
    let _ = std::fs::remove_file(&log);
    let line = summary
        .lines()
        .find(|l| l.starts_with("heap allocations in the request loop:"))
        .unwrap_or_else(|| panic!("{summary}"));
    assert!(line.starts_with("heap allocations in the request loop: sgp 0 (0.00 per request), iceoryx2 "), "{line}");
}

#[test]
fn no_allocation_of_sgp_per_request_spin() {
    check(WaitMode::Spin);
}

#[test]
fn no_allocation_of_sgp_per_request_hybrid() {
    check(WaitMode::Hybrid);
}
