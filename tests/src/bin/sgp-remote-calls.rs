//! A test-only remote client for the network-hop tests
//! (`sgp_tests::link_cuts`): `sgp-remote-calls SERVICE ENDPOINT DEADLINE_MS PERIOD_MS`.
//!
//! Connects to the bridge serving SERVICE at the Zenoh ENDPOINT, prints
//! `sgp-remote-calls: connected` on stdout, then makes one call at a time,
//! call k's request being `link_cuts::request(k)`, paced every PERIOD_MS
//! (sooner calls wait, later ones go at once), each with a deadline of
//! DEADLINE_MS, and prints one line per call ([`Call::line`]: the times on
//! CLOCK_MONOTONIC, the answer's bytes or the error). Runs until it is
//! killed; bad arguments exit 2, a failed connection 4.

use std::time::{Duration, Instant};

use sgp_client::remote::{RemoteCallError, RemoteClient, RemoteOptions, RemoteWaitError};
use sgp_core::Platform;
use sgp_ipc::attributes::PlatformId;
use sgp_ipc::wire_bytes::bytes_of;
use sgp_tests::link_cuts::{request, Call, Outcome};
use sgp_tests::netns::monotonic_ns;

fn fail(code: u8, what: &str) -> ! {
    eprintln!("sgp-remote-calls: {what}");
    std::process::exit(i32::from(code));
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [service, endpoint, deadline, period] = args.as_slice() else {
        fail(sgp_ipc::exit::BAD_INPUT, "usage: sgp-remote-calls SERVICE ENDPOINT DEADLINE_MS PERIOD_MS")
    };
    let ms = |n: &str| {
        n.parse().map(Duration::from_millis).unwrap_or_else(|e| fail(sgp_ipc::exit::BAD_INPUT, &format!("`{n}`: {e}")))
    };
    let (deadline, period) = (ms(deadline), ms(period));
    let mut options = RemoteOptions::new(endpoint);
    options.connect_timeout = Duration::from_secs(20);
    options.require_platform = Platform::preset("tsai2000").as_ref().map(PlatformId::of);
    let mut c =
        RemoteClient::connect(service, options).unwrap_or_else(|e| fail(sgp_ipc::exit::RUNTIME, &e.to_string()));
    println!("sgp-remote-calls: connected");
    let mut next = Instant::now();
    for k in 0.. {
        let (kind, sample) = request(k);
        let sent_ns = monotonic_ns();
        let (seq, outcome) = match c.submit(kind, 0, &[sample]) {
            Err(e) => (0, Err(RemoteCallError::Submit(e))),
            Ok(seq) => {
                (seq, c.wait_for(seq, deadline, |h, a| (h.seq, bytes_of(a).to_vec())).map_err(RemoteCallError::Wait))
            }
        };
        let done_ns = monotonic_ns();
        let outcome = match outcome {
            Ok((seq, bytes)) => Outcome::Answered { seq, bytes },
            Err(RemoteCallError::Wait(RemoteWaitError::Timeout { .. })) => Outcome::Timeout,
            Err(RemoteCallError::Wait(RemoteWaitError::BridgeGone { .. })) => Outcome::BridgeGone,
            Err(e) => Outcome::Failed(e.to_string()),
        };
        println!("{}", Call { k, seq, sent_ns, done_ns, outcome }.line());
        next += period;
        let now = Instant::now();
        match next.checked_duration_since(now) {
            Some(wait) => std::thread::sleep(wait),
            None => next = now,
        }
    }
}
