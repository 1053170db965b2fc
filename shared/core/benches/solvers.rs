//! Criterion benchmarks of the compute, per sample, on the paper's seven
//! cases: inverse kinematics alone, the substructure solve and the dense
//! (paper's literal) solve. The daemon's request handler is measured beside
//! them by `sgp-ipc`'s `handler` bench, in the same criterion group.
//!
//! `cargo bench -p sgp-core --bench solvers`; `scripts/bench-report.sh`
//! runs both and turns the results into the medians and the
//! dense/substructure ratio.

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use sgp_core::dense::{self, DenseWorkspace};
use sgp_core::kinematics::inverse_kinematics;
use sgp_core::{substructure, Case, Platform, Workspace};

fn benches(c: &mut Criterion) {
    let model = Platform::preset("tsai2000").expect("built-in platform");
    let mut group = c.benchmark_group("per_sample");
    group.warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(2)).sample_size(50);
    for case in Case::all() {
        let samples = case.samples(201);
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
    }
    group.finish();
}

criterion_group!(solvers, benches);
criterion_main!(solvers);
