//! Fan-in: N motion-controller processes at once (default 4) on one
//! daemon, each with its own trajectory (the paper's cases in turn) and its
//! own rate; then one report per controller and one merged. Every answer is
//! checked against its request (seq and tag), so a lost or mis-routed
//! response shows.
//!
//! cargo run --release --example fan_in -- --clients 4 --duration 5
//!
//! The controllers are the `motion_controller` example's binary, found next
//! to this one (target/release/examples/); it is built first when missing.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use clap::Parser;
use sgp_examples::{ensure_daemon, RunSummary};
use sgp_ipc::wait::WaitPolicy;

/// N motion controllers at once on one daemon, then a merged report.
#[derive(Debug, Parser)]
struct Args {
    /// The daemon's service (a daemon is started when none serves it).
    #[arg(long, default_value = sgp_ipc::wire::DEFAULT_SERVICE)]
    service: String,
    /// Number of controller processes.
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u32).range(1..=16))]
    clients: u32,
    /// Their rates (Hz), used in turn.
    #[arg(long, value_delimiter = ',', default_value = "1000,500,250,2000")]
    rates: Vec<f64>,
    /// How long each runs (s).
    #[arg(long, default_value_t = 5.0)]
    duration: f64,
    /// How every controller waits for its answers.
    #[command(flatten)]
    wait: WaitPolicy,
    /// Print only the merged summary, as one JSON object (name, counts, round trip).
    #[arg(long)]
    json: bool,
}

/// The motion_controller binary next to this one, built when missing.
fn controller_binary() -> Result<PathBuf, String> {
    let me = std::env::current_exe().map_err(|e| format!("cannot find this executable: {e}"))?;
    let path = me.with_file_name(format!("motion_controller{}", std::env::consts::EXE_SUFFIX));
    if path.is_file() {
        return Ok(path);
    }
    let release = me.components().any(|c| c.as_os_str() == "release");
    eprintln!("building the motion_controller example first");
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR")).join("Cargo.toml");
    let mut cmd = Command::new(cargo);
    cmd.args(["build", "--example", "motion_controller", "--manifest-path"]).arg(&manifest);
    if release {
        cmd.arg("--release");
    }
    let status = cmd.status().map_err(|e| format!("cannot run cargo: {e}"))?;
    if !status.success() || !path.is_file() {
        return Err(format!("could not build {}", path.display()));
    }
    Ok(path)
}

/// Exit code 0; 5 when an answer was lost or mis-routed; 1 on another error.
fn main() -> std::process::ExitCode {
    sgp_examples::exit_code(run(Args::parse()))
}

fn run(args: Args) -> Result<RunSummary, String> {
    let wait = args.wait;
    if args.rates.is_empty() || args.rates.iter().any(|r| !(r.is_finite() && *r > 0.0 && *r <= 1e6)) {
        return Err("--rates: every rate must be in (0, 1000000] Hz".into());
    }
    let binary = controller_binary()?;
    let _daemon = ensure_daemon(&args.service, wait)?;
    let dir = std::env::temp_dir().join(format!("sgp-fan-in-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let mut children = Vec::new();
    for i in 0..args.clients as usize {
        let rate = args.rates[i % args.rates.len()];
        let case = (i % 7 + 1).to_string();
        let summary = dir.join(format!("controller{}.txt", i + 1));
        let child = Command::new(&binary)
            .args(["--service", &args.service, "--case", &case, "--rate", &rate.to_string()])
            .args(["--duration", &args.duration.to_string()])
            .args(wait.to_args())
            .args(["--name", &format!("controller {}", i + 1), "--summary-out"])
            .arg(&summary)
            .stdout(Stdio::piped())
            .spawn()
            .map_err(|e| format!("cannot start {}: {e}", binary.display()))?;
        children.push((child, summary));
    }
    let mut merged = RunSummary::new(&format!("all {} controllers", args.clients));
    let mut failures = Vec::new();
    for (i, (child, summary)) in children.into_iter().enumerate() {
        let out = child.wait_with_output().map_err(|e| format!("controller {}: {e}", i + 1))?;
        if !args.json {
            print!("{}", String::from_utf8_lossy(&out.stdout));
        }
        if !out.status.success() {
            failures.push(format!("controller {} failed ({})", i + 1, out.status));
            // A controller that found lost or mis-routed answers still wrote its summary.
            if out.status.code() != Some(sgp_client::counts::InvalidRun::EXIT_CODE as i32) {
                continue;
            }
        }
        merged.add(&RunSummary::load(&summary)?);
    }
    let _ = std::fs::remove_dir_all(&dir);
    if args.json {
        println!("{}", merged.to_json());
    } else {
        println!();
        println!("{merged}");
    }
    if merged.counts.verdict().is_err() {
        return Ok(merged);
    }
    if !failures.is_empty() {
        return Err(failures.join("; "));
    }
    if !args.json {
        println!("every answer reached its own controller: 0 lost, 0 mis-routed");
    }
    Ok(merged)
}
