//! The daemon's rounds are fair: a client that keeps every request slot
//! full (pipelining) does not starve a closed-loop client, and every answer
//! reaches its own client. Against a real sgpd, with the harness's watchdog.
//!
//! Fairness is measured, not only timed out on: for each closed-loop
//! request, how many answers the pipelining client received while it was
//! waiting. A round takes every waiting request of every client, so a
//! waiting closed-loop request is answered within about one round, during
//! which the other client gets at most `MAX_IN_FLIGHT` (+1) answers; a
//! daemon that served one client until it had nothing waiting would let the
//! pipelining client, which refills at once, be answered over and over
//! first.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use sgp_client::client::{CallError, Client, ClientOptions, WaitError};
use sgp_core::Case;
use sgp_ipc::wait::WaitMode;
use sgp_ipc::wire::{Kind, SampleIn, MAX_IN_FLIGHT};
use sgp_tests::Scope;

#[test]
fn a_pipelining_client_does_not_starve_a_closed_loop_one() {
    // Both clients live in this process: the process's root.
    let scope = Scope::in_process("daemon-rounds").watched(120);
    let daemon = scope.daemon(&["--wait", "spin"]);
    let options = ClientOptions { wait: WaitMode::Spin.into(), ..ClientOptions::default() };
    let samples = Case::new(5).unwrap().samples(64);
    let stop = Arc::new(AtomicBool::new(false));
    let flooded = Arc::new(AtomicU64::new(0));
    let (started_tx, started_rx) = std::sync::mpsc::channel();

    const FLOODS: usize = 1;
    let floods: Vec<_> = (0..FLOODS)
        .map(|_| {
            let started_tx = started_tx.clone();
            let (service, options, samples) = (scope.service.clone(), options.clone(), samples.clone());
            let (stop, flooded) = (stop.clone(), flooded.clone());
            std::thread::spawn(move || {
                let mut c = Client::connect(&service, options).expect("connect the flooding client");
                let (mut k, mut mine) = (0usize, 0usize);
                while !stop.load(Ordering::Relaxed) {
                    // Keep every slot full, take whatever is done.
                    while c.in_flight().len() < MAX_IN_FLIGHT {
                        c.submit(Kind::Inverse, 0, &[SampleIn::inverse(&samples[k % samples.len()])]).expect("submit");
                        k += 1;
                    }
                    while let Some(r) = c.poll().expect("poll") {
                        assert_eq!(r.header.tag, c.tag(), "an answer for another client");
                        flooded.fetch_add(1, Ordering::Relaxed);
                        mine += 1;
                        if mine == MAX_IN_FLIGHT {
                            let _ = started_tx.send(());
                        }
                    }
                }
            })
        })
        .collect();
    // The flood is on: it has had a full pipeline answered.
    for _ in 0..FLOODS {
        started_rx.recv_timeout(Duration::from_secs(20)).expect("a flooding client was never served");
    }
    let mut c = Client::connect(&scope.service, options).expect("connect the closed-loop client");
    // At least `n` closed-loop requests, and on until the flood has had
    // `flood_min` answers of its own while the closed loop ran: three
    // spinning threads (the daemon, the flood, this one) share two cores
    // here, and the scheduler may keep the flood off the CPU for tens of
    // milliseconds, longer than `n` closed-loop requests take. A daemon that
    // starved the flood fails at the deadline, a slow scheduler does not.
    let (n, flood_min) = (3000usize, 300u64);
    let deadline = Duration::from_secs(30);
    // For each closed-loop request: the flooding client's answers during its wait.
    let mut during = Vec::with_capacity(4 * n);
    let started = Instant::now();
    let flood_at_start = flooded.load(Ordering::Relaxed);
    let mut worst = Duration::ZERO;
    for (i, s) in samples.iter().cycle().enumerate() {
        if i >= n && (flooded.load(Ordering::Relaxed) - flood_at_start >= flood_min || started.elapsed() > deadline) {
            break;
        }
        let (t, before) = (Instant::now(), flooded.load(Ordering::Relaxed));
        match c.call_in_place(1, |_, r| r[0] = SampleIn::inverse(s), Duration::from_secs(2), |_, a| a[0].status) {
            Ok(0) => {}
            Ok(status) => panic!("request {i}: status {status}"),
            Err(e @ CallError::Wait(WaitError::Timeout { .. })) => panic!("starved at request {i}: {e}"),
            Err(e) => panic!("request {i}: {e}"),
        }
        during.push(flooded.load(Ordering::Relaxed) - before);
        worst = worst.max(t.elapsed());
    }
    let elapsed = started.elapsed();
    let flood_total = flooded.load(Ordering::Relaxed) - flood_at_start;
    let answered = during.len();
    stop.store(true, Ordering::Relaxed);
    for flood in floods {
        flood.join().expect("a flooding client failed");
    }
    daemon.stop();
    during.sort_unstable();
    let q = |p: f64| during[((during.len() - 1) as f64 * p) as usize];
    let (median, p90, max) = (q(0.5), q(0.9), during[during.len() - 1]);
    eprintln!(
        "closed loop: {answered} answers in {elapsed:?}, worst wait {worst:?}; the flooding client got {flood_total} answers meanwhile, \
         per closed-loop wait: median {median}, p90 {p90}, max {max}"
    );
    assert!(
        flood_total >= flood_min,
        "the flooding client was barely served: {flood_total} answers in {elapsed:?} beside {answered} closed-loop ones"
    );
    // Interleaved: while one closed-loop request waits, the flood gets about
    // one round's worth (its own pipeline, answered before or with it). The
    // bounds leave room for a thread of this process losing the CPU for a
    // while on a loaded machine (then the other one's count runs on), which
    // moves the tail, not the bulk.
    let round = (FLOODS * MAX_IN_FLIGHT) as u64 + 1;
    assert!(median <= round, "the closed-loop client waited through {median} flood answers (median) per request");
    assert!(p90 <= 3 * round, "the closed-loop client waited through {p90} flood answers (p90) per request");
}
