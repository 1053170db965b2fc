//! Runs the substructure solve over case 1 many times: a fixed workload for
//! `valgrind --tool=callgrind` or `perf` (instruction counts per function).
//! `cargo run --release -p sgp-core --example profile_solve [N]`

fn main() {
    let n: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(100_000);
    let model = sgp_core::Platform::preset("tsai2000").expect("preset");
    let samples = sgp_core::Case::new(1).expect("case 1").samples(201);
    let mut ws = sgp_core::Workspace::new(&model);
    let mut sum = 0.0;
    let t = std::time::Instant::now();
    for k in 0..n {
        if sgp_core::substructure::solve(&model, &mut ws, &samples[k % samples.len()]).is_ok() {
            sum += ws.solution().tau[0];
        }
    }
    let per = t.elapsed().as_nanos() as f64 / n as f64;
    println!("{n} solves, {per:.0} ns per solve (checksum {sum})");
}
