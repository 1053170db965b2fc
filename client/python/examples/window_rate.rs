//! The Rust baseline of `scripts/python-native-report.sh`: the window
//! solver (`sgp_core::window::solve_window`) on N samples (a trajectory CSV
//! repeated), in windows of 64, each answer's tau, lambda and status
//! stored into preallocated arrays (what `sgp.inverse(..., out=...)` does),
//! on 1 and more threads (one window workspace each, contiguous parts).
//! Prints one JSON line per thread count: the best of `--repeat` runs of
//! `--calls` batches each (one thread: on the calling thread, no spawn).
//!
//! Usage: window_rate [--platform P] --trajectory FILE.csv [--n N] [--threads 1,2] [--repeat R] [--calls C]

use std::time::Instant;

/// This thread's CPU time (s): what the solve cost, whatever else the
/// host runs (the wall time of one thread counts the waits for a core too).
fn thread_cpu() -> f64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: a valid clock id and a valid pointer to a timespec.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

use sgp_core::platform_file::load_platform;
use sgp_core::trajectory::load_trajectory;
use sgp_core::window::{solve_window, WindowWorkspace, WINDOW_MAX};
use sgp_core::{Platform, Sample};

/// One part's answers: tau, lambda, status per sample.
struct Out<'a> {
    tau: &'a mut [[f64; 6]],
    lam: &'a mut [[f64; 18]],
    status: &'a mut [u32],
}

fn solve_part(model: &Platform, wws: &mut WindowWorkspace, samples: &[Sample], out: Out<'_>) {
    for (k, chunk) in samples.chunks(WINDOW_MAX).enumerate() {
        let _ = solve_window(model, wws, chunk);
        for j in 0..chunk.len() {
            let i = k * WINDOW_MAX + j;
            match wws.outcome(j) {
                Ok(sol) => {
                    out.tau[i] = sol.tau;
                    out.lam[i] = sol.lambda;
                    out.status[i] = 0;
                }
                Err(e) => {
                    out.tau[i] = [f64::NAN; 6];
                    out.lam[i] = [f64::NAN; 18];
                    out.status[i] = e.status().code();
                }
            }
        }
    }
}

fn main() {
    let mut args = std::env::args().skip(1);
    let (mut platform, mut trajectory, mut n, mut threads, mut repeat, mut calls) =
        ("tsai2000".to_string(), None, 1_000_000usize, vec![1usize, 2], 3usize, 1usize);
    while let Some(a) = args.next() {
        let mut value = || args.next().unwrap_or_else(|| panic!("{a} needs a value"));
        match a.as_str() {
            "--platform" => platform = value(),
            "--trajectory" => trajectory = Some(value()),
            "--n" => n = value().parse().expect("--n: a number"),
            "--threads" => threads = value().split(',').map(|k| k.parse().expect("--threads: numbers")).collect(),
            "--repeat" => repeat = value().parse().expect("--repeat: a number"),
            "--calls" => calls = value().parse().expect("--calls: a number"),
            _ => panic!("unknown argument {a}"),
        }
    }
    let model = load_platform(&platform).unwrap_or_else(|e| panic!("{e}"));
    let path = trajectory.expect("--trajectory FILE.csv");
    let base = load_trajectory(std::path::Path::new(&path)).unwrap_or_else(|e| panic!("{e}"));
    let samples: Vec<Sample> = base.iter().cycle().take(n).copied().collect();
    let (mut tau, mut lam, mut status) = (vec![[0.0; 6]; n], vec![[0.0; 18]; n], vec![0u32; n]);
    // One workspace for the calling thread, made once (sgp.inverse takes
    // one from its pool); a part on another thread makes its own.
    let mut wws = WindowWorkspace::new(&model);
    for &k in &threads {
        let (mut best, mut best_cpu) = (f64::INFINITY, f64::INFINITY);
        for _ in 0..repeat {
            let (started, cpu) = (Instant::now(), thread_cpu());
            for _ in 0..calls {
                if k == 1 {
                    solve_part(&model, &mut wws, &samples, Out { tau: &mut tau, lam: &mut lam, status: &mut status });
                    continue;
                }
                // Parts of whole windows, as sgp.inverse splits them.
                let size = n.div_ceil(k).next_multiple_of(WINDOW_MAX);
                std::thread::scope(|s| {
                    let parts = samples
                        .chunks(size)
                        .zip(tau.chunks_mut(size))
                        .zip(lam.chunks_mut(size))
                        .zip(status.chunks_mut(size));
                    for (((part, tau), lam), status) in parts {
                        let model = &model;
                        s.spawn(move || {
                            solve_part(model, &mut WindowWorkspace::new(model), part, Out { tau, lam, status })
                        });
                    }
                });
            }
            best = best.min(started.elapsed().as_secs_f64() / calls as f64);
            best_cpu = best_cpu.min((thread_cpu() - cpu) / calls as f64);
        }
        let failed = status.iter().filter(|&&s| s != 0).count();
        println!(
            "{{\"solver\": \"rust-window\", \"n\": {n}, \"threads\": {k}, \"seconds\": {best:.9}, \"samples_per_s\": {:.1}, \"thread_cpu_seconds\": {best_cpu:.9}, \"failed\": {failed}}}",
            n as f64 / best
        );
    }
}
