//! The cost of one motion-cueing step (`CueWorkspace::step`), per step, as
//! percentiles: every built-in maneuver at 1 kHz (the daemon's rate) on
//! tsai2000 and desk6 with their test limits (`tests/data/*_limits.toml`,
//! a `[home]` at the cueing tests' neutral pose), both algorithms. Each
//! step is timed alone (`Instant` around the call), so the tail shows:
//! the sgp algorithm's steps whose plan within the reach has a long brake
//! tail to check, or is refused (the safe box's QPs solved too). The
//! workspace (the envelope fit) is built outside the timing. Every
//! maneuver runs [`ROUNDS`] times, the same steps each time; the rows
//! `all` take every step of every round, the rows `least` each step's least
//! time over the rounds: on a loaded machine a step that another process
//! preempted in one round is timed unpreempted in another, so `least` shows
//! the step's own cost (and `all` what a stream would see there).
//! `SGP_CUE_ROUNDS=N` runs N rounds instead (more: a steadier `least` on a
//! loaded machine).
//!
//! `cargo bench -p sgp-core --bench cueing [-- WORD...]`: only the
//! platforms and algorithms named by a WORD (e.g. `tsai2000 sgp`, for a
//! profile), all without. With `SGP_CUE_DUMP=FILE` nothing is timed: FILE
//! gets one line per platform, rate (50, 100, 1000 Hz), algorithm and
//! maneuver with a hash of the bits of every cued sample and its flags, so
//! that a change meant to keep the outputs can be checked by `diff` of two
//! builds' files; with `SGP_CUE_SAMPLES=FILE` as well, FILE gets every cued
//! sample (platform, rate, algorithm, maneuver, step, flags, then x, the
//! pose, m and rad, to 17 digits), to count which samples two builds' files
//! differ in and by how much.

use std::hint::black_box;
use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;

use sgp_core::cueing::{Algorithm, CueSample, CueWorkspace};
use sgp_core::maneuver::Maneuver;
use sgp_core::platform::Platform;
use sgp_core::platform_file::parse_platform;

/// FNV-1a over the bits of the cued sample's t, x, x', x'', f_d, omega and flags.
fn hash(h: &mut u64, c: &CueSample) {
    let s = &c.sample;
    let values = std::iter::once(s.t).chain(s.x).chain(s.xd).chain(s.xdd).chain(c.delivered.f).chain(c.delivered.omega);
    for bits in values.map(f64::to_bits).chain([u64::from(c.flags.0)]) {
        for b in bits.to_le_bytes() {
            *h = (*h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3);
        }
    }
}

/// The dump of `SGP_CUE_DUMP` (see the module doc) for one platform.
fn dump(
    out: &mut impl Write,
    mut samples: Option<&mut std::fs::File>,
    name: &str,
    model: &Platform,
    algorithms: &[Algorithm],
) {
    for rate in [50.0, 100.0, 1000.0] {
        for &algorithm in algorithms {
            let cue = model.cueing().with_algorithm(algorithm);
            for m in Maneuver::ALL {
                let motion = m.samples(model.gravity(), 1.0 / rate);
                let mut cws = CueWorkspace::new(model, &cue, motion.dt).expect("workspace");
                let (mut h, mut errors) = (0xcbf2_9ce4_8422_2325u64, 0);
                let (alg, steps) = (algorithm.name(), motion.samples.len());
                for (i, v) in motion.samples.iter().enumerate() {
                    match cws.step(v) {
                        Ok(c) => {
                            hash(&mut h, &c);
                            if let Some(f) = samples.as_mut() {
                                let x = c.sample.x.map(|v| format!("{v:.17e}")).join(" ");
                                writeln!(f, "{name} {rate} {alg} {} {i} {} {x}", m.name(), c.flags.0)
                                    .expect("samples file");
                            }
                        }
                        Err(_) => errors += 1,
                    }
                }
                writeln!(out, "{name} {rate} {alg} {} {steps} {errors} {h:016x}", m.name()).expect("dump file");
            }
        }
    }
}

/// Rounds of every maneuver (each from a new workspace: the same steps),
/// unless `SGP_CUE_ROUNDS` says otherwise.
const ROUNDS: usize = 3;

fn main() {
    let data = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/data");
    let platforms = [("tsai2000", "[-1.5, 0.0, 1.0, 0.0, 0.0, 0.0]"), ("desk6", "[0.0, 0.0, 0.21, 0.0, 0.0, 0.0]")];
    // Words after `--` (cargo's own `--bench` flag aside) select.
    let words: Vec<String> = std::env::args().skip(1).filter(|a| !a.starts_with("--")).collect();
    let names = |n: &str| words.is_empty() || words.iter().any(|w| w == n);
    let picked = |n: &str, all: &[&str]| names(n) || !all.iter().any(|a| names(a));
    let platform_names: Vec<&str> = platforms.iter().map(|p| p.0).collect();
    let algorithm_names: Vec<&str> = Algorithm::ALL.iter().map(|a| a.name()).collect();
    let algorithms: Vec<Algorithm> =
        Algorithm::ALL.into_iter().filter(|a| picked(a.name(), &algorithm_names)).collect();
    let rounds_env = std::env::var("SGP_CUE_ROUNDS").ok();
    let n_rounds =
        rounds_env.map_or(ROUNDS, |r| r.parse().ok().filter(|&n| n > 0).expect("SGP_CUE_ROUNDS: a count > 0"));
    let mut dump_file = std::env::var_os("SGP_CUE_DUMP").map(|p| std::fs::File::create(p).expect("dump file"));
    let mut samples_file = std::env::var_os("SGP_CUE_SAMPLES").map(|p| std::fs::File::create(p).expect("samples file"));
    if dump_file.is_none() {
        println!(
            "{:10} {:10} {:9} {:>8} {:>9} {:>9} {:>9} {:>9} {:>9}",
            "platform", "algorithm", "statistic", "steps", "p50 us", "p99 us", "p99.9 us", "max us", "mean us"
        );
    }
    for (name, pose) in platforms.into_iter().filter(|p| picked(p.0, &platform_names)) {
        let text = std::fs::read_to_string(data.join(format!("{name}_limits.toml"))).expect("limits file");
        let model = parse_platform(&format!("{text}\n[home]\npose = {pose}\n"), name).expect("platform");
        if let Some(f) = dump_file.as_mut() {
            dump(f, samples_file.as_mut(), name, &model, &algorithms);
            continue;
        }
        for &algorithm in &algorithms {
            let cue = model.cueing().with_algorithm(algorithm);
            // rounds[r][i]: step i's time (ns) in round r (the same steps each round).
            let rounds: Vec<Vec<f64>> = (0..n_rounds)
                .map(|_| {
                    let mut ns = Vec::new();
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
                    ns
                })
                .collect();
            let all: Vec<f64> = rounds.concat();
            let least: Vec<f64> =
                (0..rounds[0].len()).map(|i| rounds.iter().map(|r| r[i]).fold(f64::INFINITY, f64::min)).collect();
            for (statistic, mut ns) in [("all", all), ("least", least)] {
                ns.sort_by(f64::total_cmp);
                let q = |p: f64| ns[((ns.len() - 1) as f64 * p).round() as usize] / 1e3;
                let mean = ns.iter().sum::<f64>() / ns.len() as f64 / 1e3;
                println!(
                    "{name:10} {:10} {statistic:9} {:>8} {:>9.2} {:>9.2} {:>9.2} {:>9.2} {:>9.2}",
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
}
