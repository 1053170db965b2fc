//! Criterion benchmarks of the forward problems, per sample, beside the
//! inverse solve measured in the same run: forward kinematics warm-started
//! from the previous sample (the real-time case) and cold from the default
//! guess, and forward dynamics, on case 1 (tsai2000) and p1 (desk6).
//!
//! `cargo bench -p sgp-core --bench forward`.

use std::hint::black_box;
use std::path::PathBuf;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use sgp_core::forward_dynamics::{forward_dynamics, FdWorkspace};
use sgp_core::forward_kinematics::{forward_kinematics, FkWorkspace, Guess, LimbInput};
use sgp_core::platform_file::load_platform_file;
use sgp_core::trajectory::load_trajectory;
use sgp_core::{substructure, Workspace};

fn data(file: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/data").join(file)
}

fn benches(c: &mut Criterion) {
    let mut group = c.benchmark_group("forward");
    group.warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(2)).sample_size(50);
    for (case, plat) in [("case1", "tsai2000"), ("p1", "desk6")] {
        let model = load_platform_file(&data(&format!("{plat}.toml"))).expect("platform");
        let samples = load_trajectory(&data(&format!("{case}.csv"))).expect("trajectory");
        let n = samples.len();
        // The limb lengths and rates of every sample, from the inverse kinematics.
        let mut ws = Workspace::new(&model);
        let inputs: Vec<LimbInput> = samples
            .iter()
            .map(|s| {
                substructure::solve(&model, &mut ws, s).expect("reference sample");
                let l = &ws.limbs;
                LimbInput { d: l.d, d_dot: l.q_dot.z, d_ddot: l.q_ddot.z }
            })
            .collect();
        let taus: Vec<[f64; 6]> = samples
            .iter()
            .map(|s| {
                substructure::solve(&model, &mut ws, s).expect("reference sample");
                ws.solution().tau
            })
            .collect();
        let mut fk = FkWorkspace::new(&model);
        let mut fd = FdWorkspace::new(&model);
        let mut k = 0usize;
        let mut next = move || {
            k = (k + 1) % n;
            k
        };
        group.bench_function(BenchmarkId::new("inverse_solve", case), |b| {
            b.iter(|| black_box(substructure::solve(&model, &mut ws, black_box(&samples[next()]))))
        });
        // Warm: the samples in order, each started from the previous answer.
        let mut j = 0usize;
        group.bench_function(BenchmarkId::new("fk_warm", case), |b| {
            b.iter(|| {
                j = (j + 1) % n;
                black_box(forward_kinematics(&model, &mut fk, black_box(&inputs[j]), Guess::Previous))
            })
        });
        group.bench_function(BenchmarkId::new("fk_cold", case), |b| {
            b.iter(|| black_box(forward_kinematics(&model, &mut fk, black_box(&inputs[next()]), Guess::Default)))
        });
        group.bench_function(BenchmarkId::new("fd", case), |b| {
            b.iter(|| {
                let i = next();
                black_box(forward_dynamics(&model, &mut fd, black_box(&samples[i]), black_box(&taus[i])))
            })
        });
    }
    group.finish();
}

criterion_group!(forward, benches);
criterion_main!(forward);
