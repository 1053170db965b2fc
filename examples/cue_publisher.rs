//! A motion-cueing publisher: replays a drive (a built-in maneuver or a
//! vehicle CSV `t,fx,fy,fz,wx,wy,wz`) through sgpd's `cue` kind at a fixed
//! rate (default 1 kHz), one vehicle sample per cycle, as a driving
//! simulator's motion loop would, with the absolute-deadline loop of
//! `motion_controller`: the daemon keeps this client's washout filters and
//! governor, and answers the next platform sample with its actuator forces
//! and limb lengths.
//!
//! It prints every late cycle (an answer over the budget, default one
//! period from the due time; a cycle started more than a tenth of a period
//! late) and every violation (a cued sample whose solve fails, such as
//! `out_of_stroke`, or that breaks a `[limits]` entry), the first 20 of
//! each kind, then a summary: cycles, governed and held samples, the
//! round trip. A sample the daemon refuses (no neutral pose, another
//! rate) ends the run with exit 1.
//!
//! The daemon must serve a platform with a neutral pose at the drive's
//! rate (`sgpd --platform tests/data/tsai2000_cue.toml --cue-rate 1000`);
//! when none serves the service, the publisher starts one with `--platform`
//! and `--cue-rate` = `--rate`.
//!
//! cargo run --release --example cue_publisher -- --platform tests/data/tsai2000_cue.toml --maneuver lane_change

use std::path::PathBuf;
use std::time::{Duration, Instant};

use clap::Parser;
use sgp_client::client::{Client, ClientOptions};
use sgp_client::pacing::{Pacer, Pacing};
use sgp_core::cueing::CueFlags;
use sgp_core::maneuver::{load_vehicle, Maneuver, VehicleSample, UNIFORM_T_TOLERANCE};
use sgp_core::Status;
use sgp_examples::{ensure_daemon_with, RunSummary};
use sgp_ipc::latency::record;
use sgp_ipc::wait::WaitPolicy;
use sgp_ipc::wire::{flags, Kind, SampleIn};

/// Replays a drive through sgpd's motion cueing at a fixed rate.
#[derive(Debug, Parser)]
struct Args {
    /// The daemon's service (a daemon is started when none serves it).
    #[arg(long, default_value = sgp_ipc::wire::DEFAULT_SERVICE)]
    service: String,
    /// The platform of a daemon this publisher starts (a built-in name or
    /// a TOML file with a neutral pose).
    #[arg(long, default_value = "tests/data/tsai2000_cue.toml", value_name = "tsai2000|FILE.toml")]
    platform: String,
    /// A built-in maneuver (braking, slalom, lane_change, acceleration,
    /// multisine, yaw_turn, heave_bumps), sampled at --rate.
    #[arg(long, default_value = "lane_change", conflicts_with = "input")]
    maneuver: String,
    /// A vehicle CSV instead (t,fx,fy,fz,wx,wy,wz; its time step must be 1 / --rate).
    #[arg(long, value_name = "FILE.csv")]
    input: Option<PathBuf>,
    /// Cycle rate (Hz): one vehicle sample per cycle; the daemon's --cue-rate.
    #[arg(long, default_value_t = 1000.0)]
    rate: f64,
    /// How long to run (s) [default: the whole drive].
    #[arg(long)]
    duration: Option<f64>,
    /// How to wait for each answer.
    #[command(flatten)]
    wait: WaitPolicy,
    /// An answer later than this after its due time is a late cycle (us) [default: one period].
    #[arg(long)]
    budget_us: Option<u64>,
    /// Late cycles and violations printed one by one (then only counted).
    #[arg(long, default_value_t = 20)]
    print_max: u64,
}

/// Exit code 0; 5 when an answer was lost or mis-routed; 1 on another
/// error (the daemon refusing a sample included: no neutral pose, another
/// rate).
fn main() -> std::process::ExitCode {
    sgp_examples::exit_code(run(Args::parse()))
}

/// The drive: its name and its vehicle samples at `dt` (s).
fn drive(args: &Args, dt: f64, g: f64) -> Result<(String, Vec<VehicleSample>), String> {
    match &args.input {
        Some(path) => {
            let motion = load_vehicle(path).map_err(|e| e.to_string())?;
            if (motion.dt - dt).abs() > UNIFORM_T_TOLERANCE * dt {
                return Err(format!(
                    "{}: its time step {} s is not 1 / --rate = {dt} s (the daemon cues at one rate)",
                    path.display(),
                    motion.dt
                ));
            }
            Ok((path.display().to_string(), motion.samples))
        }
        None => {
            let m = Maneuver::from_name(&args.maneuver)
                .ok_or_else(|| format!("no maneuver `{}` (the maneuvers: {})", args.maneuver, Maneuver::names()))?;
            Ok((m.name().to_string(), m.samples(g, dt).samples))
        }
    }
}

fn run(args: Args) -> Result<RunSummary, String> {
    let wait = args.wait;
    let period = Pacing::rate(args.rate).map_err(|e| e.to_string())?.period().ok_or("a rate has a period")?;
    let budget = args.budget_us.map_or(period, Duration::from_micros);
    // The platform's gravity for the maneuver; 9.81 when it cannot be read here.
    let g = sgp_core::platform_file::load_platform(&args.platform).map(|p| p.gravity()).unwrap_or(9.81);
    let (what, samples) = drive(&args, 1.0 / args.rate, g)?;
    let cycles = match args.duration {
        Some(d) if d > 0.0 && d < 1e6 => ((d * args.rate).round() as usize).clamp(1, samples.len()),
        Some(d) => return Err(format!("--duration {d}: must be a positive number of seconds")),
        None => samples.len(),
    };
    let rate = args.rate.to_string();
    let extra = ["--platform", args.platform.as_str(), "--cue-rate", rate.as_str()];
    let _daemon = ensure_daemon_with(&args.service, wait, &extra)?;
    let mut client = Client::connect(&args.service, ClientOptions { wait, ..ClientOptions::default() })
        .map_err(|e| e.to_string())?;

    let mut summary = RunSummary::new("cue_publisher");
    let (mut governed, mut held, mut violations, mut late) = (0u64, 0u64, 0u64, 0u64);
    let mut pacer = Pacer::starting_at(Instant::now() + Duration::from_millis(10), period);
    let started = Instant::now();
    for (k, v) in samples[..cycles].iter().enumerate() {
        let (due, late_start) = pacer.wait_next();
        summary.counts.late_starts += late_start as u64;
        // The vehicle sample written into its shared-memory slot; the answer
        // read where it lies: no copy, no allocation.
        let answer = client.call_in_place(
            1,
            |h, r| {
                h.kind = Kind::Cue.code();
                h.flags = if k == 0 { flags::CUE_RESET } else { 0 };
                r[0] = SampleIn::cue(v);
            },
            Duration::from_secs(1),
            |_, a| (a[0].status, a[0].cue_answer(), a[0].detail_index, a[0].detail_value),
        );
        let rtt = due.elapsed();
        summary.counts.sent += 1;
        let over = rtt > budget;
        if over || late_start {
            late += 1;
            if late <= args.print_max {
                let why = if over { "answer over budget" } else { "started late" };
                println!("late cycle {k} (t = {:.3} s): {why}, round trip {:.1} us", v.t, rtt.as_secs_f64() * 1e6);
            }
        }
        match answer {
            Ok((status, cued, detail_index, detail_value)) => {
                record(&mut summary.rtt, rtt.as_nanos() as u64);
                summary.counts.answer(status);
                summary.counts.late_responses += over as u64;
                let Some(c) = cued else {
                    let name = Status::from_code(status).map_or("unknown", Status::name);
                    return Err(format!(
                        "cycle {k} (t = {} s): the daemon refused the sample: {name} ({detail_index}, {detail_value}); \
                         does it serve a platform with a neutral pose at --cue-rate {}?",
                        v.t, args.rate
                    ));
                };
                governed += c.flags.has(CueFlags::GOVERNED) as u64;
                held += c.flags.has(CueFlags::HELD) as u64;
                if c.status != Status::Ok || c.limits.flags != 0 {
                    violations += 1;
                    if violations <= args.print_max {
                        let what = match c.limits.first {
                            _ if c.status != Status::Ok => format!("{} ({detail_index}, {detail_value})", c.status),
                            Some(b) => format!("{} of limb {} at {}", b.kind.name(), b.limb, b.value),
                            None => "a limit".into(),
                        };
                        println!("violation at cycle {k} (t = {:.3} s): {what}", v.t);
                    }
                }
            }
            // A timeout is lost (and late), a mis-routed answer counted; anything else ends the run.
            Err(e) if !summary.counts.failure(&e) => return Err(format!("cycle {k}: {e}")),
            Err(_) => {}
        }
    }
    let elapsed = started.elapsed().as_secs_f64();
    println!(
        "cue_publisher: {what} at {} Hz, wait {wait}, budget {} us, {cycles} cycles in {elapsed:.2} s",
        args.rate,
        budget.as_micros()
    );
    println!("  late cycles {late}, violations {violations}, governed {governed}, held {held}");
    println!("{summary}");
    Ok(summary)
}
