//! The client's hot path allocates nothing of sgp's own: a counting global
//! allocator over thousands of round trips with the real daemon, in every
//! wait mode (iceoryx2's own allocations are counted apart and reported).

use std::time::Duration;

use sgp_client::client::{Client, ClientOptions};
use sgp_core::alloc_count::{counts, CountingAllocator};
use sgp_core::Case;
use sgp_ipc::wait::WaitMode;
use sgp_tests::{unique_service, watchdog, Daemon};

#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

#[test]
fn round_trips_allocate_nothing_of_sgps_own() {
    let _watchdog = watchdog("client-alloc", 120);
    let service = unique_service("client-alloc");
    let daemon = Daemon::start(&service, &["--wait", "hybrid"]);
    let samples = Case::new(3).unwrap().samples(201);
    for wait in WaitMode::ALL {
        let mut c = Client::connect(&service, ClientOptions { wait: wait.into(), ..Default::default() }).unwrap();
        let timeout = Duration::from_secs(2);
        let mut check = 0.0;
        // Warm up: the first requests set up connections inside iceoryx2.
        for s in &samples[..20] {
            check += c.solve_in_place(|r| r.set_sample(s), timeout, |r| r.tau[0]).unwrap();
        }
        let n = if wait == WaitMode::Event { 1000 } else { 5000 };
        let before = counts();
        for k in 0..n {
            let s = &samples[k % samples.len()];
            check += c.solve_in_place(|r| r.set_sample(s), timeout, |r| r.tau[0] + r.lambda[17]).unwrap();
            // The copying forms too: a Response copy lives on the stack.
            let r = c.call(s, timeout).unwrap();
            check += r.tau[5];
        }
        let used = counts() - before;
        assert!(check.is_finite());
        assert_eq!(used.ours, 0, "{wait}: sgp allocated {} times in {} round trips", used.ours, 2 * n);
        let per = used.theirs as f64 / (2 * n) as f64;
        println!("{wait}: iceoryx2 allocations per round trip: {per:.2}");
        assert!(per < 10.0, "{wait}: iceoryx2 allocated {per} per round trip (expected about 1)");
    }
    daemon.stop();
}
