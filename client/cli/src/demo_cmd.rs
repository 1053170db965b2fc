//! `sgp demo`: the product's main job in one command. Starts `sgpd` on the
//! built-in platform (as a child process, unless one already serves the
//! service), plays the paper's seven trajectories through it as a motion
//! controller at a fixed rate (default 1 kHz, real time), checks every
//! answer against the offline solve, and prints a table per case and the
//! round-trip percentiles. Stops the daemon it started.

use std::fmt::Write as _;
use std::time::Duration;

use clap::Args;
use hdrhistogram::Histogram;
use sgp_core::platform_file::load_platform;
use sgp_core::trajectory::CASE_DURATION;
use sgp_core::{Case, Sample, Status, LIMBS};
use sgp_ipc::latency::{new_histogram, record, Percentiles};
use sgp_ipc::wait::WaitPolicy;

use crate::exit::{Failure, INFEASIBLE, OK};
use crate::peak::LargestMagnitude;
use sgp_client::client::{CallError, Client, ClientOptions, WaitError};
use sgp_client::counts::{InvalidRun, RunCounts};
use sgp_client::pacing::Pacer;
use sgp_client::solver::LocalSolver;
use sgp_client::spawn::{server_present, DaemonChild};

/// Arguments of `sgp demo`.
#[derive(Debug, Clone, Args)]
pub struct DemoArgs {
    /// The service name (a daemon is started on it unless one runs).
    #[arg(long, default_value = sgp_ipc::wire::DEFAULT_SERVICE)]
    pub service: String,
    /// The platform (for a daemon this command starts, and for the offline check).
    #[arg(long, default_value = "tsai2000")]
    pub platform: String,
    /// Control rate (Hz): one request per cycle.
    #[arg(long, default_value_t = 1000.0)]
    pub rate: f64,
    /// How the controller and a daemon it starts wait.
    #[command(flatten)]
    pub wait: WaitPolicy,
    /// Play only these cases (default: 1..7).
    #[arg(long, value_delimiter = ',', value_parser = clap::value_parser!(u8).range(1..=7))]
    pub cases: Vec<u8>,
    /// Print only the counts of the whole run, as one JSON object, on stdout
    /// (the tables go to stderr).
    #[arg(long)]
    pub json: bool,
}

struct CaseResult {
    case: Case,
    samples: usize,
    failed: usize,
    mismatched: usize,
    late: u64,
    missed: u64,
    /// Per limb: the peak tau_i (N, signed) and when.
    peaks: [LargestMagnitude; LIMBS],
    round_trip: Percentiles,
}

/// `sgp demo`.
pub fn run(a: &DemoArgs) -> Result<u8, Failure> {
    let wait = a.wait;
    if !(a.rate > 0.0 && a.rate <= 100_000.0) {
        return Err(Failure::input(format!("--rate must be in (0, 100000] Hz, found {}", a.rate)));
    }
    let platform = load_platform(&a.platform).map_err(Failure::input)?;
    let cases: Vec<Case> =
        if a.cases.is_empty() { Case::all().collect() } else { a.cases.iter().filter_map(|&n| Case::new(n)).collect() };

    let mut daemon = None;
    if server_present(&a.service) {
        eprintln!("using the sgpd already serving `{}`", a.service);
    } else {
        let mut args = vec!["--platform".to_string(), a.platform.clone()];
        args.extend(wait.to_args());
        let d = DaemonChild::spawn(&a.service, &args, true, Duration::from_secs(10)).map_err(Failure::runtime)?;
        eprintln!("started sgpd (pid {}) on `{}` with platform {}", d.pid().unwrap_or(0), a.service, platform.name());
        daemon = Some(d);
    }
    let options = ClientOptions { wait, ..ClientOptions::default() };
    let mut client = Client::connect(&a.service, options).map_err(Failure::runtime)?;
    let mut local = LocalSolver::new(platform.clone(), sgp_core::Solver::Substructure);

    let period = Duration::from_secs_f64(1.0 / a.rate);
    let timeout = period.max(Duration::from_millis(100));
    let n = (CASE_DURATION * a.rate).floor() as usize + 1;
    eprintln!(
        "playing {} trajectories at {} Hz ({} samples each, {:.2} s), wait {wait}, budget per answer {:.0} us",
        cases.len(),
        a.rate,
        n,
        CASE_DURATION,
        period.as_secs_f64() * 1e6
    );
    let mut all_rt = new_histogram();
    let mut all_service = new_histogram();
    let mut results = Vec::new();
    let mut counts = RunCounts::default();
    for case in cases {
        let traj = case.trajectory();
        let samples: Vec<Sample> = (0..n).map(|k| traj.sample(k as f64 / a.rate)).collect();
        let expected: Vec<_> = samples.iter().map(|s| local.solve(s)).collect();
        let mut rt: Histogram<u64> = new_histogram();
        let mut res = CaseResult {
            case,
            samples: n,
            failed: 0,
            mismatched: 0,
            late: 0,
            missed: 0,
            peaks: [LargestMagnitude::default(); LIMBS],
            round_trip: Percentiles::default(),
        };
        let mut pacer = Pacer::new(period);
        for (s, want) in samples.iter().zip(&expected) {
            let (intended, late) = pacer.wait_next();
            res.late += late as u64;
            counts.late_starts += late as u64;
            counts.sent += 1;
            let (r, service_ns) = match client.call(s, timeout) {
                Ok(r) => r,
                Err(CallError::Wait(WaitError::Timeout { .. })) => {
                    counts.lost += 1;
                    counts.late_responses += 1;
                    res.failed += 1;
                    continue;
                }
                Err(CallError::Wait(WaitError::Mismatch { .. })) => {
                    counts.misrouted += 1;
                    res.failed += 1;
                    continue;
                }
                Err(e) => return Err(Failure::runtime(e)),
            };
            counts.answer(r.status);
            let elapsed = intended.elapsed();
            record(&mut rt, elapsed.as_nanos() as u64);
            record(&mut all_service, service_ns);
            res.missed += (elapsed > period) as u64;
            counts.late_responses += (elapsed > period) as u64;
            match (r.status(), want) {
                (Some(Status::Ok), Ok(sol)) => {
                    let same = sol
                        .tau
                        .iter()
                        .chain(&sol.lambda)
                        .zip(r.a.iter().chain(&r.lambda))
                        .all(|(x, y)| x.to_bits() == y.to_bits());
                    res.mismatched += !same as usize;
                    counts.wrong += !same as u64;
                    for (p, &tau) in res.peaks.iter_mut().zip(&r.a) {
                        p.add(tau, s.t);
                    }
                }
                (Some(st), Err(e)) if st == e.status() => res.failed += 1,
                _ => {
                    res.failed += 1;
                    res.mismatched += 1;
                    counts.wrong += 1;
                }
            }
        }
        res.round_trip = Percentiles::of(&rt);
        let _ = all_rt.add(&rt);
        results.push(res);
    }
    drop(client);
    let daemon_status = daemon.as_mut().and_then(DaemonChild::stop);

    let mut out = String::new();
    // Writing to a String cannot fail.
    macro_rules! w {
        ($($t:tt)*) => {
            let _ = writeln!(out, $($t)*);
        };
    }
    w!("sgp demo: platform {}, {} Hz motion controller through sgpd on `{}`", platform.name(), a.rate, a.service);
    w!();
    w!("case  trajectory                            samples  failed  offline  late  over budget   peak tau_1..tau_6 (N)"
    );
    let mut infeasible = false;
    for r in &results {
        let peaks: Vec<String> =
            r.peaks.iter().map(|p| format!("{:7.3}", p.get().map_or(0.0, |(tau, _)| tau))).collect();
        w!(
            "{:>4}  {:<36} {:>8} {:>7} {:>8} {:>5} {:>12}   {}",
            r.case.number(),
            r.case.title(),
            r.samples,
            r.failed,
            if r.mismatched == 0 { "same" } else { "DIFFERS" },
            r.late,
            r.missed,
            peaks.join(" ")
        );
        infeasible |= r.failed > 0;
    }
    w!();
    w!("round trip per case (us, from the cycle's deadline):");
    w!("case {}", Percentiles::header());
    for r in &results {
        w!("{:>4} {}", r.case.number(), r.round_trip.row());
    }
    w!(" all {}", Percentiles::of(&all_rt).row());
    w!("daemon service time (us): {}", Percentiles::of(&all_service));
    w!();
    w!("\"offline\": every answer equals the offline solve of the same sample bit for bit (`same`).");
    w!("\"late\": cycles that started late; \"over budget\": answers not back within one period.");
    if let Some(status) = daemon_status {
        w!("the daemon this demo started was stopped ({status})");
    }
    w!("counts: {counts}");
    if a.json {
        eprint!("{out}");
        let json = serde_json::to_string(&counts).map_err(|e| Failure::runtime(format!("the JSON counts: {e}")))?;
        println!("{json}");
    } else {
        print!("{out}");
    }
    if let Err(e) = counts.verdict() {
        eprintln!("error: {e}");
        return Ok(InvalidRun::EXIT_CODE);
    }
    Ok(if infeasible { INFEASIBLE } else { OK })
}
