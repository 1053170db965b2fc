//! Criterion benchmark of the daemon's whole request handler without IPC
//! (request -> checks -> solve -> response), per sample, on the paper's
//! seven cases; in the group `per_sample` of `sgp-core`'s `solvers` bench,
//! so that `scripts/bench-report.sh` reports them side by side.
//!
//! `cargo bench -p sgp-ipc --bench handler`.

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use sgp_core::{Case, Platform};
use sgp_ipc::handler::{handle_into, Physics};
use sgp_ipc::wire::{RequestHeader, SampleIn, SampleOut};

fn benches(c: &mut Criterion) {
    let model = Platform::preset("tsai2000").expect("built-in platform");
    let mut group = c.benchmark_group("per_sample");
    group.warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(2)).sample_size(50);
    for case in Case::all() {
        let requests: Vec<SampleIn> = case.samples(201).iter().map(SampleIn::inverse).collect();
        let mut physics = Physics::new(model.clone(), 1);
        let header = RequestHeader::for_listener(0);
        let mut out = [SampleOut::default()];
        let (n, mut k) = (requests.len(), 0usize);
        let mut next = move || {
            k = (k + 1) % n;
            k
        };
        group.bench_function(BenchmarkId::new("handler", case.number()), |b| {
            b.iter(|| {
                let req = std::slice::from_ref(black_box(&requests[next()]));
                black_box(handle_into(&mut physics, 1, &header, req, &mut out));
                black_box(out[0].a[0])
            })
        });
    }
    group.finish();
}

criterion_group!(handler, benches);
criterion_main!(handler);
