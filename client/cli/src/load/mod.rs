//! `sgp load`: one client process that streams samples to the daemon and
//! checks every answer: its sequence number and tag (the library refuses a
//! response that is not its own), no second answer to one request (strict
//! mode), and each sample's answer against the offline solve of the same
//! sample, bit for bit (every field of `SampleOut`). It counts what was
//! sent, answered, lost, duplicated, mis-routed and wrong, sample by sample,
//! and prints one `key=value` line on stdout for scripts (the fan-in tests
//! and `scripts/soak.sh` read it) and a summary on stderr.
//!
//! `--kind` says what is asked, `--window` how many samples one request
//! carries:
//! - `inverse`: the trajectory's samples (x, x', x''). A window of more
//!   than a few samples is solved by the daemon by sample lane; the answers
//!   are checked against the single solve.
//! - `forward`: each sample's state (x, x') under the forces of its inverse
//!   solve ([`sgp_client::requests::request_inputs`]); the answer is x'' and lambda.
//! - `fk`: each sample's limb lengths, rates and accelerations (its inverse
//!   kinematics); the answer is the pose and its rates. The daemon
//!   warm-starts every sample from this client's previous answer, across
//!   windows, so the expected answers are the same chain of
//!   `forward_kinematics` calls run here, request by request in the order
//!   they were sent, as each answer comes back (one client's requests
//!   reach the daemon, and come back, in that order). The first request
//!   says `FK_COLD`, every other one starts from the previous answer, and a
//!   bad sample is in the chain as in the daemon's (the daemon keeps the
//!   previous good answer as the start, but the failed call drops the reuse
//!   of its Jacobian inverse, which changes the last bits of the next
//!   answer: so the bad sample is solved here too, in its place).
//!
//!   A lost request leaves the daemon's warm start in doubt: iceoryx2 hands
//!   a server no request whose client has stopped waiting for it, so the
//!   daemon skipped it, unless it had taken it already (a stalled daemon's
//!   batch: then it solved it, late); or the daemon was restarted behind
//!   the same port and has no warm start for this client at all. So after a
//!   loss the next request says `FK_COLD`, and until an answer tells them
//!   apart the chain is each of these possibilities (none of the lost
//!   requests solved, the first k of them, a fresh daemon); an answer that
//!   none gives is wrong. After a wrong answer, and after a reconnect, the
//!   next request says `FK_COLD` too. A daemon restarted between two
//!   requests, none of them lost, answers from another server port
//!   ([`sgp_client::client::Client::server_changes`]): the same doubt from
//!   that answer on. A daemon that loses this client's warm start unseen
//!   (more than `--max-clients` clients asking forward kinematics) answers
//!   cold where warm is expected: reported as wrong answers.

//!
//! Files: [`oracle`] (the offline answers, the forward-kinematics chain
//! and its doubts), [`stream`] (the requests in flight and their
//! checks), [`faults`] (`--never-read`, `--garbage`), this one the
//! command line, the report and the run.

mod faults;
mod oracle;
mod stream;

use faults::{garbage, never_read};
use oracle::Oracle;
use std::time::{Duration, Instant};
use stream::Run;

use clap::Args;
use sgp_core::platform_file::load_platform;
use sgp_core::trajectory::load_trajectory;
use sgp_core::{Case, Sample};
use sgp_ipc::latency::{new_histogram, Percentiles};
use sgp_ipc::wait::WaitPolicy;
use sgp_ipc::wire::{Kind, ResponseHeader, SampleIn, SampleOut, DEFAULT_SERVICE, MAX_IN_FLIGHT, WINDOW};

use crate::exit::{Failure, OK};
use sgp_client::client::{Client, ClientOptions};
use sgp_client::counts::{InvalidRun, RunCounts};
use sgp_client::pacing::Pacer;
use sgp_client::requests::request_inputs;

/// Arguments of `sgp load`.
#[derive(Debug, Clone, Args)]
pub struct LoadArgs {
    /// The daemon's service name.
    #[arg(long, default_value = DEFAULT_SERVICE)]
    pub service: String,
    /// The platform the daemon serves (for the offline check).
    #[arg(long, default_value = "tsai2000")]
    pub platform: String,
    /// Play this case (1..7); default: all seven in turn.
    #[arg(long, value_parser = clap::value_parser!(u8).range(1..=7), conflicts_with = "trajectory")]
    pub case: Option<u8>,
    /// Play this trajectory CSV instead.
    #[arg(long)]
    pub trajectory: Option<std::path::PathBuf>,
    /// What to ask: inverse dynamics, forward dynamics (each sample's state
    /// under the forces of its inverse solve) or forward kinematics (each
    /// sample's limb lengths and rates; warm-started from the previous
    /// answer, as the daemon does per client).
    #[arg(long, value_enum, default_value_t = Kind::Inverse)]
    pub kind: Kind,
    /// Samples per request, 1..64 [default: 1; with --garbage, the largest
    /// of the random lengths, default 64].
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=WINDOW as u64))]
    pub window: Option<u64>,
    /// Requests to send, of --window samples each (the samples repeat).
    #[arg(long, default_value_t = 10_000)]
    pub requests: u64,
    /// Or: send for this long (s); overrides --requests.
    #[arg(long)]
    pub duration: Option<f64>,
    /// Requests per second, one per cycle of an absolute-deadline loop; 0:
    /// closed loop (the next request as soon as an answer is back).
    #[arg(long, default_value_t = 0.0)]
    pub rate: f64,
    /// Requests in flight at once in closed loop (1..8).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=MAX_IN_FLIGHT as u64))]
    pub in_flight: u64,
    /// How to wait for answers.
    #[command(flatten)]
    pub wait: WaitPolicy,
    /// Answer timeout (ms).
    #[arg(long, default_value_t = 1000)]
    pub timeout_ms: u64,
    /// The tag of every request (default: derived from the process id).
    #[arg(long)]
    pub tag: Option<u64>,
    /// Make every N-th sample a bad one (NaN in its first number: x_P, or
    /// d_1 for fk), expecting `non_finite_input` for that sample and the
    /// normal answers for its window neighbours (0: none).
    #[arg(long, default_value_t = 0)]
    pub bad_every: u64,
    /// When the daemon goes away, reconnect for up to this long (s) and go on
    /// (0: stop at the first loss of the daemon).
    #[arg(long, default_value_t = 0.0)]
    pub reconnect_within: f64,
    /// Fault injection: send, but never read a response (fills its in-flight
    /// slots and keeps retrying), for --duration seconds.
    #[arg(long, conflicts_with = "garbage")]
    pub never_read: bool,
    /// Fault injection: send garbage requests (kind code, flags, guess and
    /// window length at random, mostly valid; each sample random bytes one
    /// time in four, else a trajectory sample's input of the kind with
    /// random relative noise and now and then a special value, so that the
    /// solvers run; --kind is ignored) and check only that each answer has
    /// its own seq and tag, a known status (`bad_request` exactly when the
    /// header is unreadable), the sample's t, and finite numbers when ok,
    /// zeros when not.
    #[arg(long)]
    pub garbage: bool,
    /// Print the report as one JSON object instead of the key=value line.
    #[arg(long)]
    pub json: bool,
}

/// What `sgp load` prints: the counts, the requests, the round trip and the run time.
#[derive(Debug, Clone, serde::Serialize)]
pub struct LoadReport {
    /// The counts (of samples: a request of W samples counts W).
    #[serde(flatten)]
    pub counts: RunCounts,
    /// Requests sent.
    pub requests: u64,
    /// What was asked: `inverse`, `forward`, `fk`, or `garbage`.
    pub kind: &'static str,
    /// Samples per request (with --garbage: the largest random length).
    pub window: usize,
    /// Round trip of each request, from its intended send time (ns).
    pub round_trip: Percentiles,
    /// Wall time of the run (s).
    pub elapsed_s: f64,
}

impl LoadReport {
    /// The `key=value` line: the counts, `requests`, `kind`, `window`, then
    /// `p50_ns` .. `max_ns` and `elapsed_s`.
    pub fn line(&self) -> String {
        let rt = &self.round_trip;
        format!(
            "{} requests={} kind={} window={} p50_ns={} p90_ns={} p99_ns={} p999_ns={} max_ns={} elapsed_s={:.3}",
            self.counts, self.requests, self.kind, self.window, rt.p50, rt.p90, rt.p99, rt.p999, rt.max, self.elapsed_s
        )
    }

    /// Prints it on stdout, as the line or as JSON.
    pub fn print(&self, json: bool) -> Result<(), Failure> {
        let text = if json {
            serde_json::to_string(self).map_err(|e| Failure::runtime(format!("the JSON report: {e}")))?
        } else {
            self.line()
        };
        println!("{text}");
        Ok(())
    }

    /// The exit code of the counts: 0, or 5 when the run is not valid.
    pub fn exit_code(&self) -> u8 {
        match self.counts.verdict() {
            Ok(()) => OK,
            Err(e) => {
                eprintln!("error: {e}");
                InvalidRun::EXIT_CODE
            }
        }
    }
}

/// `sgp load`.
pub fn run(a: &LoadArgs) -> Result<u8, Failure> {
    let wait = a.wait;
    let platform = load_platform(&a.platform).map_err(Failure::input)?;
    let samples: Vec<Sample> = match (&a.trajectory, a.case) {
        (Some(path), _) => load_trajectory(path).map_err(Failure::input)?,
        (None, Some(n)) => Case::new(n).map(|c| c.samples(201)).unwrap_or_default(),
        (None, None) => Case::all().flat_map(|c| c.samples(201)).collect(),
    };
    if samples.is_empty() {
        return Err(Failure::input("the trajectory has no samples"));
    }
    if !(a.rate >= 0.0 && a.rate.is_finite()) {
        return Err(Failure::input(format!("--rate must be >= 0, found {}", a.rate)));
    }
    let options = ClientOptions { wait, tag: a.tag, ..ClientOptions::default() };
    let until = a.duration.map(|d| Instant::now() + Duration::from_secs_f64(d.max(0.0)));
    if a.garbage {
        let mut client = Client::connect(&a.service, options).map_err(Failure::runtime)?;
        client.set_strict(true);
        let max_window = a.window.map_or(WINDOW, |w| w as usize);
        // Every kind's real inputs: the trajectory's for the physics
        // kinds, a braking maneuver's vehicle samples (1 kHz) for `cue`.
        let [inverse, forward, fk] =
            [Kind::Inverse, Kind::Forward, Kind::Fk].map(|k| request_inputs(k, &platform, &samples));
        let vehicle = sgp_core::maneuver::Maneuver::Braking.samples(platform.gravity(), 1e-3);
        let cue = vehicle.samples.iter().map(SampleIn::cue).collect();
        let pool = [inverse, forward, fk, cue];
        return garbage(&mut client, &pool, a.requests, until, Duration::from_millis(a.timeout_ms), max_window, a.json);
    }
    let window = a.window.map_or(1, |w| w as usize);
    let kind = a.kind;
    let oracle = Oracle::new(kind, platform, &samples, a.bad_every);

    let mut client = Client::connect(&a.service, options).map_err(Failure::runtime)?;
    client.set_strict(true);
    if a.never_read {
        return never_read(
            &mut client,
            &oracle,
            window,
            until.unwrap_or_else(|| Instant::now() + Duration::from_secs(10)),
        );
    }
    let mut run = Run {
        client,
        oracle,
        window,
        timeout: Duration::from_millis(a.timeout_ms),
        reconnect_within: Duration::from_secs_f64(a.reconnect_within.max(0.0)),
        report: RunCounts::default(),
        requests: 0,
        hist: new_histogram(),
        next: 0,
        ring: [None; MAX_IN_FLIGHT],
        head: 0,
        n_in_flight: 0,
        got_header: ResponseHeader::default(),
        got: vec![SampleOut::default(); WINDOW],
        first_wrong: None,
        server_changes: 0,
    };
    let started = Instant::now();
    let stop_at = a.duration.map(|d| started + Duration::from_secs_f64(d.max(0.0)));
    let more = |run: &Run| match stop_at {
        Some(t) => Instant::now() < t,
        None => run.requests < a.requests,
    };
    let mut late_cycles = 0u64;
    if a.rate > 0.0 {
        let mut pacer = Pacer::new(Duration::from_secs_f64(1.0 / a.rate));
        while more(&run) {
            let (intended, late) = pacer.wait_next();
            late_cycles += late as u64;
            if !run.send(intended)? || (run.n_in_flight > 0 && !run.receive()?) {
                break;
            }
        }
    } else {
        let depth = a.in_flight as usize;
        'outer: loop {
            while run.n_in_flight < depth && more(&run) {
                if !run.send(Instant::now())? {
                    break 'outer;
                }
            }
            if run.n_in_flight == 0 {
                break;
            }
            if !run.receive()? {
                break;
            }
        }
        while run.n_in_flight > 0 {
            if !run.receive()? {
                break;
            }
        }
    }
    let elapsed = started.elapsed();
    let rt = Percentiles::of(&run.hist);
    run.report.late_starts = late_cycles;
    let report = LoadReport {
        counts: run.report,
        requests: run.requests,
        kind: kind.name(),
        window,
        round_trip: rt,
        elapsed_s: elapsed.as_secs_f64(),
    };
    report.print(a.json)?;
    let c = &run.report;
    eprintln!(
        "sgp load on `{}` (tag {:#x}): {} requests of {window} {} sample{}: {} samples sent, {} answered, {} lost, {} duplicated, {} mis-routed, {} wrong; round trip {rt}{}",
        a.service,
        run.client.tag(),
        run.requests,
        kind.name(),
        if window == 1 { "" } else { "s" },
        c.sent,
        c.answered,
        c.lost,
        c.duplicated,
        c.misrouted,
        c.wrong,
        if a.rate > 0.0 { format!("; {late_cycles} cycles started late") } else { String::new() }
    );
    let [skipped, solved, fresh] = run.oracle.resolved;
    if skipped + solved + fresh > 0 {
        eprintln!(
            "after lost answers, the daemon's warm start was told apart {} times: the lost requests never solved {skipped}, the first of them solved {solved}, none (a daemon restarted behind the same port) {fresh}",
            skipped + solved + fresh
        );
    }
    if let Some(w) = &run.first_wrong {
        eprintln!("first wrong answer: {w}");
    }
    if run.report.daemon_gone > run.report.reconnects {
        return Err(Failure::runtime(format!("the daemon serving `{}` went away", a.service)));
    }
    Ok(report.exit_code())
}
