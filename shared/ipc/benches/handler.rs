//! Criterion benchmark of the daemon's whole request handler without IPC
//! (request -> checks -> solve -> response), per sample, on the paper's
//! seven cases; in the group `per_sample` of `sgp-core`'s `solvers` bench,
//! so that `scripts/bench-report.sh` reports them side by side.
//!
//! `cargo bench -p sgp-ipc --bench handler`.

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use sgp_core::{Case, Platform, Workspace};
use sgp_ipc::handler::handle;
use sgp_ipc::wire::Request;

fn benches(c: &mut Criterion) {
    let model = Platform::preset("tsai2000").expect("built-in platform");
    let mut group = c.benchmark_group("per_sample");
    group.warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(2)).sample_size(50);
    for case in Case::all() {
        let requests: Vec<Request> =
            case.samples(201).iter().enumerate().map(|(i, s)| Request::new(i as u64, 7, s, 0)).collect();
        let mut ws = Workspace::new(&model);
        let (n, mut k) = (requests.len(), 0usize);
        let mut next = move || {
            k = (k + 1) % n;
            k
        };
        group.bench_function(BenchmarkId::new("handler", case.number()), |b| {
            b.iter(|| black_box(handle(&model, &mut ws, black_box(&requests[next()]))))
        });
    }
    group.finish();
}

criterion_group!(handler, benches);
criterion_main!(handler);
