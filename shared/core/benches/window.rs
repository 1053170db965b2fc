//! The window solver against single solves, in the same run: for W = 1, 8,
//! 32, 64 samples of case 1 (tsai2000), W calls of `substructure::solve`
//! (`window/single/W`) and one `solve_window` of the same W samples with
//! the build a workspace runs by default (`window/window/W`, AVX2 where the
//! CPU has it) and with the portable build (`window/portable/W`, what a CPU
//! without AVX2 runs). Each iteration takes the next window of the case
//! (201 samples, wrapping), the same sequence for all three.
//!
//! `cargo bench -p sgp-core --bench window`; `scripts/window-report.sh`
//! runs it and prints the per-sample medians and the ratios.

use std::hint::black_box;
use std::time::Duration;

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
}

criterion_group!(window, benches);
criterion_main!(window);
