//! Runs the daemon's request handler (check, solve, response) over case 1
//! many times: a fixed workload for `valgrind --tool=callgrind` or `perf`
//! (instruction counts are deterministic where timings are not).
//! `cargo run --release -p sgp-ipc --example profile_handler [N]`

use sgp_ipc::handler::{handle_into, Physics};
use sgp_ipc::wire::{RequestHeader, SampleIn, SampleOut};

fn main() {
    let n: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(100_000);
    let model = sgp_core::Platform::preset("tsai2000").expect("preset");
    let requests: Vec<SampleIn> =
        sgp_core::Case::new(1).expect("case 1").samples(201).iter().map(SampleIn::inverse).collect();
    let mut physics = Physics::new(model, 1);
    let header = RequestHeader::for_listener(0);
    let mut out = [SampleOut::default()];
    let mut sum = 0.0;
    let t = std::time::Instant::now();
    for k in 0..n {
        let req = std::slice::from_ref(&requests[k % requests.len()]);
        std::hint::black_box(handle_into(&mut physics, 1, &header, req, &mut out));
        sum += out[0].a[0];
    }
    let per = t.elapsed().as_nanos() as f64 / n as f64;
    println!("{n} requests, {per:.0} ns per request (checksum {sum})");
}
