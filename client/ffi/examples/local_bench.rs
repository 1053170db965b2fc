//! The Rust half of the in-process comparison of `scripts/c-bench-report.sh`:
//! the daemon's handler (`sgp_ipc::handler::Physics`, what
//! `sgp_workspace_solve` runs) called from Rust on one inverse-dynamics
//! sample of case 3 at a time, timed in blocks exactly as
//! `examples/c/roundtrip.c --local` times the C call; one JSON line.
//!
//! ```text
//! cargo run --release -p sgp-ffi --example local_bench -- --blocks 2000 --block 1000
//! ```

use std::time::Instant;

use sgp_core::Case;
use sgp_ipc::handler::{handle_into, Physics};
use sgp_ipc::wire::{Kind, RequestHeader, SampleIn, SampleOut};

fn arg(name: &str, default: u64) -> Result<u64, String> {
    let args: Vec<String> = std::env::args().collect();
    match args.iter().position(|a| a == name) {
        None => Ok(default),
        Some(k) => args.get(k + 1).and_then(|v| v.parse().ok()).ok_or_else(|| format!("{name} needs a number")),
    }
}

fn main() -> Result<(), String> {
    let (blocks, block) = (arg("--blocks", 2000)?.max(1) as usize, arg("--block", 1000)?.max(1));
    let model = sgp_core::platform_file::preset("tsai2000").ok_or("no preset")?;
    let samples: Vec<SampleIn> = Case::new(3).ok_or("no case 3")?.samples(201).iter().map(SampleIn::inverse).collect();
    let mut physics = Physics::new(model, 1);
    let header = RequestHeader { kind: Kind::Inverse.code(), ..RequestHeader::default() };
    let mut out = [SampleOut::default()];
    let mut per_call = vec![0u64; blocks];
    let (mut check, mut k) = (0.0, 0);
    for b in -(blocks as i64 / 10)..blocks as i64 {
        let t0 = Instant::now();
        for _ in 0..block {
            handle_into(&mut physics, 1, &header, std::slice::from_ref(&samples[k]), &mut out);
            if out[0].status != 0 {
                return Err(format!("sample {k}: status {}", out[0].status));
            }
            check += out[0].a[5];
            k = (k + 1) % samples.len();
        }
        let elapsed = t0.elapsed().as_nanos() as u64;
        if b >= 0 {
            per_call[b as usize] = elapsed * 1000 / block; // ps per call
        }
    }
    per_call.sort_unstable();
    let pct = |p: f64| per_call[((p / 100.0 * blocks as f64).ceil() as usize).clamp(1, blocks) - 1] as f64 / 1e3;
    println!(
        "{{\"client\": \"rust\", \"path\": \"in-process\", \"calls\": {}, \"p50_ns\": {:.1}, \"p99_ns\": {:.1}, \"check\": {check:.3}}}",
        blocks as u64 * block,
        pct(50.0),
        pct(99.0)
    );
    Ok(())
}
