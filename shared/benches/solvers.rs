//! Criterion benchmarks of the compute, per sample, on the paper's seven
//! cases: inverse kinematics alone, the substructure solve, the dense
//! (paper's literal) solve, and the daemon's whole request handler without
//! IPC (request -> checks -> solve -> response).
//!
//! `cargo bench -p sgp-shared --bench solvers`; `scripts/bench-report.sh`
//! turns the results into the medians and the dense/substructure ratio.

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use sgp_shared::dense::{self, DenseWorkspace};
use sgp_shared::kinematics::inverse_kinematics;
use sgp_shared::wire::{handle, Request};
use sgp_shared::{substructure, Case, Platform, Workspace};

fn benches(c: &mut Criterion) {
    let model = Platform::preset("tsai2000").expect("built-in platform");
    let mut group = c.benchmark_group("per_sample");
    group.warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(2)).sample_size(50);
    for case in Case::all() {
        let samples = case.samples(201);
        let requests: Vec<Request> = samples.iter().enumerate().map(|(i, s)| Request::new(i as u64, 7, s, 0)).collect();
        let n = case.number();
        let mut ws = Workspace::new(&model);
        let mut dws = DenseWorkspace::new(&model);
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
        group.bench_function(BenchmarkId::new("handler", n), |b| {
            b.iter(|| black_box(handle(&model, &mut ws, black_box(&requests[next()]))))
        });
    }
    group.finish();
}

criterion_group!(solvers, benches);
criterion_main!(solvers);
