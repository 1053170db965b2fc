//! A motion controller: streams one of the paper's trajectories (or a
//! trajectory CSV) to sgpd at a fixed rate and gets the actuator forces
//! back every cycle, with an absolute-deadline periodic loop: cycle k is
//! due at start + k / rate; the loop sleeps until shortly before that
//! instant, then spins to it, sends the sample written in place in shared
//! memory, and waits for the answer in its own wait strategy.
//!
//! It counts deadline misses: an answer not back within the budget (default
//! one period, measured from the cycle's due time), and a cycle that started
//! late (more than a tenth of the period after its due time). It prints
//! nothing per cycle and a summary at the end.
//!
//! cargo run --release --example motion_controller -- --case 3 --rate 1000 --duration 5

use std::path::PathBuf;
use std::time::{Duration, Instant};

use clap::Parser;
use sgp_client::client::{Client, ClientOptions};
use sgp_client::pacing::Pacer;
use sgp_client::pacing::Pacing;
use sgp_core::trajectory::load_trajectory;
use sgp_core::{Case, Sample};
use sgp_examples::{ensure_daemon, RunSummary};
use sgp_ipc::latency::record;
use sgp_ipc::wait::WaitPolicy;
use sgp_ipc::wire::SampleIn;

/// Streams a trajectory to sgpd at a fixed rate, like a motion controller.
#[derive(Debug, Parser)]
struct Args {
    /// The daemon's service (a daemon is started when none serves it).
    #[arg(long, default_value = sgp_ipc::wire::DEFAULT_SERVICE)]
    service: String,
    /// One of the paper's seven trajectories.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u8).range(1..=7))]
    case: u8,
    /// A trajectory CSV instead (its rows are sent in turn, one per cycle).
    #[arg(long, value_name = "FILE.csv")]
    trajectory: Option<PathBuf>,
    /// Control rate (Hz).
    #[arg(long, default_value_t = 1000.0)]
    rate: f64,
    /// How long to run (s).
    #[arg(long, default_value_t = 5.0)]
    duration: f64,
    /// How to wait for each answer.
    #[command(flatten)]
    wait: WaitPolicy,
    /// An answer later than this after its due time is a deadline miss (us) [default: one period].
    #[arg(long)]
    budget_us: Option<u64>,
    /// Name in the summary.
    #[arg(long, default_value = "motion_controller")]
    name: String,
    /// Also write the summary (with the whole histogram) here, for fan_in.
    #[arg(long, value_name = "FILE")]
    summary_out: Option<PathBuf>,
    /// Print the summary as one JSON object (name, counts, round trip) instead of text.
    #[arg(long)]
    json: bool,
}

/// Exit code 0; 5 when an answer was lost or mis-routed; 1 on another error.
fn main() -> std::process::ExitCode {
    sgp_examples::exit_code(run(Args::parse()))
}

fn run(args: Args) -> Result<RunSummary, String> {
    let wait = args.wait;
    let period = Pacing::rate(args.rate).map_err(|e| e.to_string())?.period().ok_or("a rate has a period")?;
    if !(args.duration > 0.0 && args.duration < 1e6) {
        return Err(format!("--duration {}: must be a positive number of seconds", args.duration));
    }
    let budget = args.budget_us.map_or(period, Duration::from_micros);
    // One cycle's worth of trajectory per sample.
    let (what, samples): (String, Vec<Sample>) = match &args.trajectory {
        Some(path) => (path.display().to_string(), load_trajectory(path).map_err(|e| e.to_string())?),
        None => {
            let case = Case::new(args.case).ok_or("no such case")?;
            let traj = case.trajectory();
            let n = (sgp_core::trajectory::CASE_DURATION / period.as_secs_f64()).round().max(1.0) as usize;
            let samples = (0..n).map(|k| traj.sample(k as f64 * period.as_secs_f64())).collect();
            (format!("case {} ({})", case.number(), case.title()), samples)
        }
    };
    let _daemon = ensure_daemon(&args.service, wait)?;
    let mut client = Client::connect(&args.service, ClientOptions { wait, ..ClientOptions::default() })
        .map_err(|e| e.to_string())?;

    let cycles = (args.duration * args.rate).round().max(1.0) as u64;
    let mut summary = RunSummary::new(&args.name);
    let mut tau_range = [(f64::INFINITY, f64::NEG_INFINITY); 6];
    let mut pacer = Pacer::starting_at(Instant::now() + Duration::from_millis(10), period);
    let started = Instant::now();
    for k in 0..cycles {
        // Sleep to 200 us before the due time, then spin to it.
        let (due, late) = pacer.wait_next();
        summary.counts.late_starts += late as u64;
        let s = &samples[(k % samples.len() as u64) as usize];
        // The sample is written straight into its shared-memory slot and the
        // answer read where it lies: no copy, no allocation.
        let answer = client.call_in_place(
            1,
            |_, r| r[0] = SampleIn::inverse(s),
            Duration::from_secs(1),
            |_, a| (a[0].status, a[0].a),
        );
        let rtt = due.elapsed();
        summary.counts.sent += 1;
        match answer {
            Ok((status, tau)) => {
                record(&mut summary.rtt, rtt.as_nanos() as u64);
                summary.counts.answer(status);
                summary.counts.late_responses += (rtt > budget) as u64;
                if status == 0 {
                    for (r, t) in tau_range.iter_mut().zip(tau) {
                        *r = (r.0.min(t), r.1.max(t));
                    }
                }
            }
            // A timeout is lost (and late), a mis-routed answer counted; anything else ends the run.
            Err(e) if !summary.counts.failure(&e) => return Err(format!("cycle {k}: {e}")),
            Err(_) => {}
        }
    }
    let elapsed = started.elapsed().as_secs_f64();
    if args.json {
        println!("{}", summary.to_json());
    } else {
        println!(
            "{}: {what} at {} Hz, wait {wait}, budget {} us, {cycles} cycles in {elapsed:.2} s",
            args.name,
            args.rate,
            budget.as_micros()
        );
        println!("{summary}");
        let ranges: Vec<String> = tau_range.iter().map(|(lo, hi)| format!("[{lo:.1}, {hi:.1}]")).collect();
        println!("  tau_1..6 ranges (N): {}", ranges.join(" "));
    }
    if let Some(path) = &args.summary_out {
        summary.save(path).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    Ok(summary)
}
