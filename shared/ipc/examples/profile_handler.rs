//! Runs the daemon's request handler (check, solve, response) over case 1
//! many times: a fixed workload for `valgrind --tool=callgrind` or `perf`
//! (instruction counts are deterministic where timings are not).
//! `cargo run --release -p sgp-ipc --example profile_handler [N]`

use sgp_ipc::handler::handle;
use sgp_ipc::wire::Request;

fn main() {
    let n: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(100_000);
    let model = sgp_core::Platform::preset("tsai2000").expect("preset");
    let requests: Vec<Request> = sgp_core::Case::new(1)
        .expect("case 1")
        .samples(201)
        .iter()
        .enumerate()
        .map(|(i, s)| Request::new(i as u64, 7, s, 0))
        .collect();
    let mut ws = sgp_core::Workspace::new(&model);
    let mut sum = 0.0;
    let t = std::time::Instant::now();
    for k in 0..n {
        sum += std::hint::black_box(handle(&model, &mut ws, &requests[k % requests.len()])).tau[0];
    }
    let per = t.elapsed().as_nanos() as f64 / n as f64;
    println!("{n} requests, {per:.0} ns per request (checksum {sum})");
}
