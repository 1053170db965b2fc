//! Criterion benchmarks of `sgp_core::retime` on 1,000 grid points with a
//! force and a speed limit (case 1 on tsai2000, 40 N and 1 m/s; p1 on desk6
//! with its `[limits]`): the TOPP-RA passes alone, with the coefficients
//! (three window solves per grid point), and the whole `retime` (the timing
//! sampled at 1 ms and every sample solved and checked).
//!
//! `cargo bench -p sgp-core --bench retime`; `scripts/retime-report.sh`
//! runs it beside toppra on the same problem.

use std::hint::black_box;
use std::path::PathBuf;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use sgp_core::path::Path;
use sgp_core::platform_file::load_platform_file;
use sgp_core::retime::{coefficients, parameterize, retime, RetimeLimits, RetimeWorkspace};
use sgp_core::trajectory::load_trajectory;
use sgp_core::{Case, Platform};

fn data(file: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/data").join(file)
}

fn benches(c: &mut Criterion) {
    let mut group = c.benchmark_group("retime");
    group.warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(3)).sample_size(50);
    let grid = 1000;
    let problems: [(&str, Platform, Path, RetimeLimits); 2] = [
        (
            "case1",
            Platform::preset("tsai2000").unwrap(),
            Path::from_case(Case::new(1).unwrap()),
            RetimeLimits { force: Some([-40.0, 40.0]), speed: Some(1.0) },
        ),
        {
            let model = load_platform_file(&data("desk6_limits.toml")).unwrap();
            let limits = RetimeLimits::of(&model);
            ("p1", model, Path::from_samples(&load_trajectory(&data("p1.csv")).unwrap()).unwrap(), limits)
        },
    ];
    for (name, model, path, limits) in &problems {
        let mut rws = RetimeWorkspace::new(model, grid).unwrap();
        coefficients(model, &mut rws, path).unwrap();
        group.bench_with_input(BenchmarkId::new("parameterize", name), &(), |b, _| {
            b.iter(|| parameterize(&mut rws, black_box(limits)).unwrap())
        });
        group.bench_with_input(BenchmarkId::new("coefficients_parameterize", name), &(), |b, _| {
            b.iter(|| {
                coefficients(model, &mut rws, black_box(path)).unwrap();
                parameterize(&mut rws, limits).unwrap()
            })
        });
        let mut out = Vec::new();
        group.bench_with_input(BenchmarkId::new("retime_1ms", name), &(), |b, _| {
            b.iter(|| retime(model, &mut rws, black_box(path), limits, 1e-3, &mut out).unwrap())
        });
    }
    group.finish();
}

criterion_group!(retime_benches, benches);
criterion_main!(retime_benches);
