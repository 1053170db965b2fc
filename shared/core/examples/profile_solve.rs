//! Runs one solver over case 1 many times: a fixed workload for
//! `valgrind --tool=callgrind` or `perf` (instruction counts per function).
//! `cargo run --release -p sgp-core --example profile_solve [N] [inverse|fk|fd [portable|avx2]|dense]`
//! `... profile_solve [N] window [W [portable|avx2|avx512]]`
//! (default inverse): the inverse solve; forward kinematics warm-started from
//! the previous sample, with the rates; forward dynamics of the reference's
//! own forces (each in the build the CPU runs, as the daemon does, unless a
//! build is named: `sgp_core::lanes::Simd`); the inverse solve by windows of
//! W samples (default 32, `sgp_core::window`, AVX2 where the CPU has it
//! unless named: N samples in all, the time per sample); the dense 24x24
//! route (`sgp_core::dense`, code that has not changed since 2026-12-15:
//! the yardstick of the host's speed in `scripts/instructions-report.sh
//! --time`).

use sgp_core::forward_dynamics::{forward_dynamics_with, FdWorkspace};
use sgp_core::forward_kinematics::{forward_kinematics_with, FkWorkspace, Guess, LimbInput};
use sgp_core::lanes::Simd;
use sgp_core::substructure::solve_with;

fn main() {
    let mut args = std::env::args().skip(1);
    let n: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(100_000);
    let which = args.next().unwrap_or_else(|| "inverse".into());
    let model = sgp_core::Platform::preset("tsai2000").expect("preset");
    let samples = sgp_core::Case::new(1).expect("case 1").samples(201);
    let mut ws = sgp_core::Workspace::new(&model);
    // The limb lengths and rates, and the forces, of every sample.
    let mut inputs = Vec::new();
    let mut taus = Vec::new();
    for s in &samples {
        sgp_core::substructure::solve(&model, &mut ws, s).expect("reference sample");
        let l = &ws.limbs;
        inputs.push(LimbInput { d: l.d, d_dot: l.q_dot.z, d_ddot: l.q_ddot.z });
        taus.push(ws.solution().tau);
    }
    if which == "window" {
        let w: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(32);
        let all: Vec<sgp_core::Sample> = samples.iter().chain(&samples[..w]).copied().collect();
        let mut wws = sgp_core::window::WindowWorkspace::new(&model);
        if let Some(name) = args.next() {
            let simd = Simd::ALL.into_iter().find(|s| s.name() == name).expect("a build name");
            assert!(wws.set_simd(simd), "this CPU has no {name}");
        }
        let mut sum = 0.0;
        let t = std::time::Instant::now();
        for k in 0..n / w {
            let start = (k * w) % samples.len();
            sgp_core::window::solve_window(&model, &mut wws, &all[start..start + w]).expect("window length");
            sum += wws.outcomes().iter().map(|o| o.as_ref().map_or(0.0, |s| s.tau[0])).sum::<f64>();
        }
        let per = t.elapsed().as_nanos() as f64 / (n / w * w) as f64;
        println!("{n} samples by windows of {w} ({}), {per:.0} ns per sample (checksum {sum})", wws.simd().name());
        return;
    }
    // The single solves' build: the dispatching functions run AVX2 where
    // the CPU has it, as `Simd::Avx2` asks.
    let simd = match args.next() {
        Some(name) => {
            let simd = Simd::ALL.into_iter().find(|s| s.name() == name).expect("a build name");
            assert!(simd.available(), "this CPU has no {name}");
            simd
        }
        None => Simd::Avx2,
    };
    if which == "dense" {
        let mut dws = sgp_core::dense::DenseWorkspace::new(&model);
        let mut sum = 0.0;
        let t = std::time::Instant::now();
        for k in 0..n {
            let s = &samples[k % samples.len()];
            sum += sgp_core::dense::solve(&model, &mut dws, s).map_or(0.0, |_| dws.solution().tau[0]);
        }
        let per = t.elapsed().as_nanos() as f64 / n as f64;
        println!("{n} dense calls, {per:.0} ns per call (checksum {sum})");
        return;
    }
    let mut fk = FkWorkspace::new(&model);
    let mut fd = FdWorkspace::new(&model);
    let mut sum = 0.0;
    let t = std::time::Instant::now();
    for k in 0..n {
        let i = k % samples.len();
        sum += match which.as_str() {
            "fk" => forward_kinematics_with(simd, &model, &mut fk, &inputs[i], Guess::Previous)
                .map_or(0.0, |_| fk.solution().x[0]),
            "fd" => forward_dynamics_with(simd, &model, &mut fd, &samples[i], &taus[i])
                .map_or(0.0, |_| fd.solution().xdd[0]),
            _ => solve_with(simd, &model, &mut ws, &samples[i]).map_or(0.0, |_| ws.solution().tau[0]),
        };
    }
    let per = t.elapsed().as_nanos() as f64 / n as f64;
    let build = if simd.single_avx2() { "avx2" } else { "portable" };
    println!("{n} {which} calls ({build} build), {per:.0} ns per call (checksum {sum})");
}
