//! The daemon's rounds are fair: a client that keeps every request slot
//! full (pipelining) does not starve a closed-loop client, and every answer
//! reaches its own client. Against a real sgpd, with a watchdog.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use sgp_client::client::{CallError, Client, ClientOptions, WaitError};
use sgp_client::spawn::{find_sgpd, DaemonChild};
use sgp_core::Case;
use sgp_ipc::wait::WaitMode;
use sgp_ipc::wire::MAX_IN_FLIGHT;

#[test]
fn a_pipelining_client_does_not_starve_a_closed_loop_one() {
    std::thread::spawn(|| {
        std::thread::sleep(Duration::from_secs(60));
        eprintln!("watchdog: the fairness test did not finish within 60 s");
        std::process::abort(); // the daemon gets SIGTERM from the kernel
    });
    assert!(
        find_sgpd().is_some(),
        "sgpd is not built: run `cargo build --workspace --bins` first (scripts/test.sh does)"
    );
    let service = format!("sgp-test/daemon-rounds/{}", std::process::id());
    let _daemon =
        DaemonChild::spawn(&service, &["--wait".into(), "spin".into()], true, Duration::from_secs(10)).expect("sgpd");
    let options = ClientOptions { wait: WaitMode::Spin.into(), ..ClientOptions::default() };
    let samples = Case::new(5).unwrap().samples(64);
    let stop = Arc::new(AtomicBool::new(false));

    let flood = {
        let (service, options, samples, stop) = (service.clone(), options.clone(), samples.clone(), stop.clone());
        std::thread::spawn(move || {
            let mut c = Client::connect(&service, options).expect("connect the flooding client");
            let (mut answered, mut k) = (0u64, 0usize);
            while !stop.load(Ordering::Relaxed) {
                // Keep every slot full, take whatever is done.
                while c.in_flight().len() < MAX_IN_FLIGHT {
                    c.submit(&samples[k % samples.len()]).expect("submit");
                    k += 1;
                }
                while let Some(r) = c.poll().expect("poll") {
                    assert_eq!(r.tag, c.tag(), "an answer for another client");
                    answered += 1;
                }
            }
            answered
        })
    };
    // Let the flood start.
    std::thread::sleep(Duration::from_millis(200));
    let mut c = Client::connect(&service, options).expect("connect the closed-loop client");
    let n = 3000;
    let started = Instant::now();
    let mut worst = Duration::ZERO;
    for (i, s) in samples.iter().cycle().take(n).enumerate() {
        let t = Instant::now();
        match c.solve_in_place(|r| r.set_sample(s), Duration::from_secs(2), |r| r.status) {
            Ok(0) => {}
            Ok(status) => panic!("request {i}: status {status}"),
            Err(e @ CallError::Wait(WaitError::Timeout { .. })) => panic!("starved at request {i}: {e}"),
            Err(e) => panic!("request {i}: {e}"),
        }
        worst = worst.max(t.elapsed());
    }
    let elapsed = started.elapsed();
    stop.store(true, Ordering::Relaxed);
    let flooded = flood.join().expect("the flooding client failed");
    eprintln!("closed loop: {n} answers in {elapsed:?}, worst {worst:?}; the flooding client got {flooded} answers");
    assert!(flooded > n as u64 / 10, "the flooding client was barely served: {flooded}");
}
