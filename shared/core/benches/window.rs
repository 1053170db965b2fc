//! The window solver against single solves, in the same run: for W = 1, 8,
//! 32, 64 samples of case 1 (tsai2000), W calls of `substructure::solve`
//! (`window/single/W`) and one `solve_window` of the same W samples with
//! the build a workspace runs by default (`window/window/W`, AVX2 where the
//! CPU has it) and with the portable build (`window/portable/W`, what a CPU
//! without AVX2 runs). Each iteration takes the next window of the case
//! (201 samples, wrapping), the same sequence for all three.
//!
//! On a shared machine the load moves between criterion's measurements of
//! one function and the next, so the bench also measures each W paired
//! (`paired`, printed after criterion's results): 301 rounds, each timing
//! about 0.2 ms of single solves and the same windows by `solve_window`
//! back to back (in alternating order); it prints the median per-sample
//! times and the median of the rounds' ratios.
//!
//! `cargo bench -p sgp-core --bench window`; `scripts/window-report.sh`
//! runs it and prints criterion's per-sample medians and the ratios.

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use sgp_core::window::{solve_window, Simd, WindowWorkspace, WINDOW_MAX};
use sgp_core::{substructure, Case, Platform, Sample, Workspace};

fn benches(c: &mut Criterion) {
    let model = Platform::preset("tsai2000").expect("built-in platform");
    let case: Vec<Sample> = Case::new(1).expect("case 1").samples(201);
    // The case and its first WINDOW_MAX samples again: every window is one slice.
    let samples: Vec<Sample> = case.iter().chain(&case[..WINDOW_MAX]).copied().collect();
    let mut ws = Workspace::new(&model);
    let mut wws = WindowWorkspace::new(&model);
    let mut portable = WindowWorkspace::new(&model);
    assert!(portable.set_simd(Simd::Portable));
    eprintln!("window/window runs the {} build", wws.simd().name());
    let mut group = c.benchmark_group("window");
    group.warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(3)).sample_size(60);
    for w in [1usize, 8, 32, 64] {
        group.throughput(Throughput::Elements(w as u64));
        let mut start = 0usize;
        group.bench_function(BenchmarkId::new("single", w), |b| {
            b.iter(|| {
                start = (start + w) % case.len();
                let mut solved = 0u32;
                for s in black_box(&samples[start..start + w]) {
                    solved += u32::from(substructure::solve(&model, &mut ws, s).is_ok());
                    black_box(ws.solution());
                }
                solved
            })
        });
        for (name, wws) in [("window", &mut wws), ("portable", &mut portable)] {
            let mut start = 0usize;
            group.bench_function(BenchmarkId::new(name, w), |b| {
                b.iter(|| {
                    start = (start + w) % case.len();
                    let solved = solve_window(&model, wws, black_box(&samples[start..start + w]));
                    black_box(wws.outcomes());
                    solved
                })
            });
        }
    }
    group.finish();
    paired(&model, &case, &samples);
}

/// The paired measurement (see the top of the file).
fn paired(model: &Platform, case: &[Sample], samples: &[Sample]) {
    let mut ws = Workspace::new(model);
    let mut wws = WindowWorkspace::new(model);
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    eprintln!("paired ({} build), median of 301 rounds, ns per sample:", wws.simd().name());
    eprintln!("{:>4} {:>9} {:>9} {:>14}", "W", "single", "window", "single/window");
    for w in [1usize, 8, 32, 64] {
        // About 600 samples a side per round: 0.2 ms.
        let windows = 600usize.div_ceil(w);
        let (mut single, mut window, mut ratio) = (Vec::new(), Vec::new(), Vec::new());
        for round in 0..301 {
            let mut time_single = || {
                let t = Instant::now();
                for k in 0..windows {
                    let start = (k * w) % case.len();
                    for s in &samples[start..start + w] {
                        black_box(substructure::solve(model, &mut ws, black_box(s)).is_ok());
                    }
                }
                t.elapsed().as_nanos() as f64
            };
            let mut time_window = || {
                let t = Instant::now();
                for k in 0..windows {
                    let start = (k * w) % case.len();
                    black_box(solve_window(model, &mut wws, black_box(&samples[start..start + w])).ok());
                }
                t.elapsed().as_nanos() as f64
            };
            let (a, b) = if round % 2 == 0 {
                let a = time_single();
                (a, time_window())
            } else {
                let b = time_window();
                (time_single(), b)
            };
            let n = (windows * w) as f64;
            single.push(a / n);
            window.push(b / n);
            ratio.push(a / b);
        }
        let (s, win, r) = (median(&mut single), median(&mut window), median(&mut ratio));
        eprintln!("{w:>4} {s:9.1} {win:9.1} {r:13.2}x");
    }
}

criterion_group!(window, benches);
criterion_main!(window);
