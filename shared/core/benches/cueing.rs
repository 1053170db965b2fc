//! The cost of one motion-cueing step (`CueWorkspace::step`), per step, as
//! percentiles: every built-in maneuver at 1 kHz (the daemon's rate) on
//! tsai2000 and desk6 with their test limits (`tests/data/*_limits.toml`,
//! a `[home]` at the cueing tests' neutral pose), both algorithms. Each
//! step is timed alone (`Instant` around the call), so the tail shows:
//! the sgp algorithm's steps whose plan within the reach has a long brake
//! tail to check, or is refused (the safe box's QPs solved too). The
//! workspace (the envelope fit) is built outside the timing.
//!
//! `cargo bench -p sgp-core --bench cueing`

use std::hint::black_box;
use std::path::PathBuf;
use std::time::Instant;

use sgp_core::cueing::{Algorithm, CueWorkspace};
use sgp_core::maneuver::Maneuver;
use sgp_core::platform_file::parse_platform;

fn main() {
    let data = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/data");
    let platforms = [("tsai2000", "[-1.5, 0.0, 1.0, 0.0, 0.0, 0.0]"), ("desk6", "[0.0, 0.0, 0.21, 0.0, 0.0, 0.0]")];
    println!(
        "{:10} {:10} {:>8} {:>9} {:>9} {:>9} {:>9} {:>9}",
        "platform", "algorithm", "steps", "p50 us", "p99 us", "p99.9 us", "max us", "mean us"
    );
    for (name, pose) in platforms {
        let text = std::fs::read_to_string(data.join(format!("{name}_limits.toml"))).expect("limits file");
        let model = parse_platform(&format!("{text}\n[home]\npose = {pose}\n"), name).expect("platform");
        for algorithm in Algorithm::ALL {
            let cue = model.cueing().with_algorithm(algorithm);
            let mut ns: Vec<f64> = Vec::new();
            for _round in 0..2 {
                for m in Maneuver::ALL {
                    let motion = m.samples(model.gravity(), 0.001);
                    let mut cws = CueWorkspace::new(&model, &cue, motion.dt).expect("workspace");
                    for v in &motion.samples {
                        let t0 = Instant::now();
                        let out = cws.step(black_box(v));
                        ns.push(t0.elapsed().as_nanos() as f64);
                        black_box(out.ok());
                    }
                }
            }
            ns.sort_by(f64::total_cmp);
            let q = |p: f64| ns[((ns.len() - 1) as f64 * p).round() as usize] / 1e3;
            let mean = ns.iter().sum::<f64>() / ns.len() as f64 / 1e3;
            println!(
                "{name:10} {:10} {:>8} {:>9.2} {:>9.2} {:>9.2} {:>9.2} {:>9.2}",
                algorithm.name(),
                ns.len(),
                q(0.5),
                q(0.99),
                q(0.999),
                q(1.0),
                mean
            );
        }
    }
}
