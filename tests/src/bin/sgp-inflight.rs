//! A test-only client for the fault tests: `sgp-inflight SERVICE [hold]`.
//!
//! Connects to SERVICE (in the iceoryx2 root of `$SGP_IOX2_ROOT`), fills its
//! pipeline with `MAX_IN_FLIGHT` requests, waits for the daemon's first
//! answer (so the daemon is known to have taken this client's requests),
//! fills the pipeline again and prints `in-flight N answered A` on stdout:
//! from then on it has requests in flight until it dies. Without `hold` it
//! keeps the pipeline full (answers read, checked, replaced); with `hold` it
//! stops reading and sleeps with its N requests outstanding. Either way it
//! runs until it is killed; errors exit 5 with a message.

use std::io::Write;
use std::time::Duration;

use sgp_client::client::{Client, ClientOptions};
use sgp_core::Case;
use sgp_ipc::wire::{Kind, SampleIn, MAX_IN_FLIGHT};

fn fail(what: &str) -> ! {
    eprintln!("sgp-inflight: {what}");
    std::process::exit(i32::from(sgp_ipc::exit::WRONG_ANSWERS));
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (service, hold) = match args.as_slice() {
        [s] => (s.clone(), false),
        [s, h] if h == "hold" => (s.clone(), true),
        _ => fail("usage: sgp-inflight SERVICE [hold]"),
    };
    let options = ClientOptions { connect_timeout: Duration::from_secs(10), ..ClientOptions::default() };
    let mut c = Client::connect(&service, options).unwrap_or_else(|e| fail(&e.to_string()));
    let samples = Case::new(2).expect("case 2").samples(64);
    let timeout = Duration::from_secs(10);
    let (mut k, mut answered) = (0usize, 0u64);
    let mut fill = |c: &mut Client| {
        while c.in_flight().len() < MAX_IN_FLIGHT {
            c.submit(Kind::Inverse, 0, &[SampleIn::inverse(&samples[k % samples.len()])])
                .unwrap_or_else(|e| fail(&format!("submit: {e}")));
            k += 1;
        }
    };
    fill(&mut c);
    let first = c.wait(timeout).unwrap_or_else(|e| fail(&format!("first answer: {e}")));
    if first.header.tag != c.tag() {
        fail("an answer for another client");
    }
    answered += 1;
    fill(&mut c);
    println!("in-flight {} answered {answered}", c.in_flight().len());
    std::io::stdout().flush().unwrap_or_else(|e| fail(&format!("stdout: {e}")));
    if hold {
        loop {
            std::thread::park();
        }
    }
    loop {
        while let Some(r) = c.poll().unwrap_or_else(|e| fail(&format!("poll: {e}"))) {
            if r.header.tag != c.tag() {
                fail("an answer for another client");
            }
        }
        fill(&mut c);
    }
}
