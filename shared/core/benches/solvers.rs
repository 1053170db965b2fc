//! Criterion benchmarks of the compute, per sample, on the paper's seven
//! cases, side by side in one run (issue 26's time goals): inverse
//! kinematics alone, the substructure solve, the dense (paper's literal
//! 24x24) solve, forward kinematics warm-started from the previous sample
//! (the samples in order), forward dynamics of the solve's own forces, and
//! the window solver per sample (`window32`: windows of 32, the time of one
//! window divided by 32, throughput in samples). The daemon's request
//! handler is measured beside them by `sgp-ipc`'s `handler` bench, in the
//! same criterion group.
//!
//! `cargo bench -p sgp-core --bench solvers`; `scripts/bench-report.sh`
//! runs both and turns the results into the medians and the
//! dense/substructure ratio.

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use sgp_core::dense::{self, DenseWorkspace};
use sgp_core::forward_dynamics::{forward_dynamics, FdWorkspace};
use sgp_core::forward_kinematics::{forward_kinematics, FkWorkspace, Guess, LimbInput};
use sgp_core::kinematics::inverse_kinematics;
use sgp_core::window::{solve_window, WindowWorkspace};
use sgp_core::{substructure, Case, Platform, Sample, Workspace};

/// Samples per window of the `window32` benchmark.
const W: usize = 32;

fn benches(c: &mut Criterion) {
    let model = Platform::preset("tsai2000").expect("built-in platform");
    let mut group = c.benchmark_group("per_sample");
    group.warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(2)).sample_size(50);
    for case in Case::all() {
        let samples = case.samples(201);
        let n = case.number();
        let mut ws = Workspace::new(&model);
        let mut dws = DenseWorkspace::new(&model);
        // Per sample (window32 sets 32 per iteration below).
        group.throughput(Throughput::Elements(1));
        let mut k = 0usize;
        let mut next = move || {
            k = (k + 1) % 201;
            k
        };
        group.bench_function(BenchmarkId::new("ik", n), |b| {
            b.iter(|| black_box(inverse_kinematics(&model, &mut ws, black_box(&samples[next()]))))
        });
        group.bench_function(BenchmarkId::new("substructure", n), |b| {
            b.iter(|| black_box(substructure::solve(&model, &mut ws, black_box(&samples[next()]))))
        });
        group.bench_function(BenchmarkId::new("dense", n), |b| {
            b.iter(|| black_box(dense::solve(&model, &mut dws, black_box(&samples[next()]))))
        });
        // The limb lengths and rates, and the forces, of every sample.
        let (mut inputs, mut taus) = (Vec::new(), Vec::new());
        for s in &samples {
            substructure::solve(&model, &mut ws, s).expect("reference sample");
            let l = &ws.limbs;
            inputs.push(LimbInput { d: l.d, d_dot: l.q_dot.z, d_ddot: l.q_ddot.z });
            taus.push(ws.solution().tau);
        }
        let mut fk = FkWorkspace::new(&model);
        let mut j = 0usize;
        group.bench_function(BenchmarkId::new("fk_warm", n), |b| {
            b.iter(|| {
                j = (j + 1) % samples.len();
                black_box(forward_kinematics(&model, &mut fk, black_box(&inputs[j]), Guess::Previous))
            })
        });
        let mut fd = FdWorkspace::new(&model);
        group.bench_function(BenchmarkId::new("fd", n), |b| {
            b.iter(|| {
                let i = next();
                black_box(forward_dynamics(&model, &mut fd, black_box(&samples[i]), black_box(&taus[i])))
            })
        });
        // Windows of W consecutive samples (the case, then its first W again).
        let all: Vec<Sample> = samples.iter().chain(&samples[..W]).copied().collect();
        let mut wws = WindowWorkspace::new(&model);
        let mut start = 0usize;
        group.throughput(Throughput::Elements(W as u64));
        group.bench_function(BenchmarkId::new("window32", n), |b| {
            b.iter(|| {
                start = (start + W) % samples.len();
                black_box(solve_window(&model, &mut wws, black_box(&all[start..start + W])))
            })
        });
    }
    group.finish();
}

criterion_group!(solvers, benches);
criterion_main!(solvers);
