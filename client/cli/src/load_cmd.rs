//! `sgp load`: one client process that streams samples to the daemon and
//! checks every answer: its sequence number and tag (the library refuses a
//! response that is not its own), no second answer to one request (strict
//! mode), and its values against the offline solve of the same sample, bit
//! for bit. It counts what was sent, answered, lost, duplicated, mis-routed
//! and wrong, and prints one `key=value` line on stdout for scripts (the
//! fan-in tests and `scripts/soak.sh` read it) and a summary on stderr.

use std::time::{Duration, Instant};

use clap::Args;
use hdrhistogram::Histogram;
use sgp_core::platform_file::load_platform;
use sgp_core::trajectory::load_trajectory;
use sgp_core::{Case, Sample, Solution, Status};
use sgp_ipc::latency::{new_histogram, record, Percentiles};
use sgp_ipc::wait::WaitPolicy;
use sgp_ipc::wire::{Kind, SampleIn, SampleOut, DEFAULT_SERVICE, MAX_IN_FLIGHT};

use crate::exit::{CliError, OK};
use sgp_client::client::{CallError, Client, ClientOptions, SubmitError, WaitError};
use sgp_client::counts::{InvalidRun, RunCounts};
use sgp_client::pacing::Pacer;
use sgp_client::solver::LocalSolver;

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
    /// Requests to send (the samples repeat).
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
    /// Make every N-th request a bad one (NaN in the pose), expecting
    /// `non_finite_input` back (0: none).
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
    /// Fault injection: send requests of random bytes (every field, flags and
    /// reserved included) and check only that each answer has a known status,
    /// its own seq and tag, and finite numbers when ok.
    #[arg(long)]
    pub garbage: bool,
    /// Print the report as one JSON object instead of the key=value line.
    #[arg(long)]
    pub json: bool,
}

/// What `sgp load` prints: the counts, the round trip and the run time.
#[derive(Debug, Clone, serde::Serialize)]
pub struct LoadReport {
    /// The counts.
    #[serde(flatten)]
    pub counts: RunCounts,
    /// Round trip, from each request's intended send time (ns).
    pub round_trip: Percentiles,
    /// Wall time of the run (s).
    pub elapsed_s: f64,
}

impl LoadReport {
    /// The `key=value` line: the counts, then `p50_ns` .. `max_ns` and `elapsed_s`.
    pub fn line(&self) -> String {
        let rt = &self.round_trip;
        format!(
            "{} p50_ns={} p90_ns={} p99_ns={} p999_ns={} max_ns={} elapsed_s={:.3}",
            self.counts, rt.p50, rt.p90, rt.p99, rt.p999, rt.max, self.elapsed_s
        )
    }

    /// Prints it on stdout, as the line or as JSON.
    pub fn print(&self, json: bool) -> Result<(), CliError> {
        let text = if json {
            serde_json::to_string(self).map_err(|e| CliError::runtime(format!("the JSON report: {e}")))?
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

/// One sample to play, with its expected answer.
struct Expected {
    sample: Sample,
    answer: Result<Solution, Status>,
}

fn same(r: &SampleOut, want: &Result<Solution, Status>) -> bool {
    match want {
        Ok(sol) => {
            r.status == 0
                && sol.tau.iter().zip(&r.a).all(|(a, b)| a.to_bits() == b.to_bits())
                && sol.lambda.iter().zip(&r.lambda).all(|(a, b)| a.to_bits() == b.to_bits())
        }
        Err(st) => r.status == st.code(),
    }
}

struct Run<'a> {
    client: Client,
    expected: &'a [Expected],
    bad: Expected,
    bad_every: u64,
    timeout: Duration,
    reconnect_within: Duration,
    report: RunCounts,
    hist: Histogram<u64>,
    next: u64,
    /// (seq, which expected answer (usize::MAX: the bad one), intended send time)
    in_flight: [(u64, usize, Instant); MAX_IN_FLIGHT],
    n_in_flight: usize,
}

impl Run<'_> {
    fn pick(&mut self) -> usize {
        let k = self.next;
        self.next += 1;
        if self.bad_every > 0 && (k + 1).is_multiple_of(self.bad_every) {
            usize::MAX
        } else {
            (k % self.expected.len() as u64) as usize
        }
    }

    fn expected(&self, idx: usize) -> &Expected {
        if idx == usize::MAX {
            &self.bad
        } else {
            &self.expected[idx]
        }
    }

    /// Sends one request; false when the daemon went away and could not be reached again.
    fn send(&mut self, intended: Instant) -> Result<bool, CliError> {
        let idx = self.pick();
        let sample = self.expected(idx).sample;
        match self.client.submit(Kind::Inverse, 0, &[SampleIn::inverse(&sample)]) {
            Ok(seq) => {
                self.report.sent += 1;
                self.in_flight[self.n_in_flight] = (seq, idx, intended);
                self.n_in_flight += 1;
                Ok(true)
            }
            Err(SubmitError::DaemonGone { .. }) => {
                self.report.sent += 1;
                self.report.lost_in_outage += 1;
                self.outage()
            }
            Err(e) => Err(CliError::runtime(e)),
        }
    }

    /// Waits for the oldest request in flight and checks its answer.
    fn receive(&mut self) -> Result<bool, CliError> {
        let (seq, idx, intended) = self.in_flight[0];
        self.in_flight.copy_within(1..self.n_in_flight, 0);
        self.n_in_flight -= 1;
        let want = match idx {
            usize::MAX => self.bad.answer,
            i => self.expected[i].answer,
        };
        match self.client.wait_for(seq, self.timeout, |_, r| (r[0].status, same(&r[0], &want))) {
            Ok((status, ok)) => {
                record(&mut self.hist, intended.elapsed().as_nanos() as u64);
                self.report.answer(status);
                if !ok {
                    self.report.wrong += 1;
                }
                Ok(true)
            }
            Err(WaitError::Timeout { .. }) => {
                self.report.lost += 1;
                Ok(true)
            }
            Err(WaitError::Mismatch { .. }) => {
                self.report.misrouted += 1;
                Ok(true)
            }
            Err(WaitError::Duplicate { .. }) => {
                self.report.answered += 1;
                self.report.duplicated += 1;
                Ok(true)
            }
            Err(WaitError::DaemonGone { .. }) => {
                self.report.lost_in_outage += 1 + self.n_in_flight as u64;
                self.n_in_flight = 0;
                self.outage()
            }
            Err(e) => Err(CliError::runtime(e)),
        }
    }

    /// The daemon went away: reconnect if allowed. Returns whether to go on.
    fn outage(&mut self) -> Result<bool, CliError> {
        self.report.daemon_gone += 1;
        self.n_in_flight = 0;
        if self.reconnect_within.is_zero() {
            return Ok(false);
        }
        let started = Instant::now();
        loop {
            match self.client.reconnect() {
                Ok(()) => {
                    self.report.reconnects += 1;
                    return Ok(true);
                }
                Err(e) if started.elapsed() >= self.reconnect_within => {
                    return Err(CliError::runtime(format!("the daemon did not come back: {e}")))
                }
                Err(_) => std::thread::sleep(Duration::from_millis(20)),
            }
        }
    }
}

/// xorshift64*: a small, fast pseudo-random source for the fault injectors.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
}

/// `--never-read`: fills the in-flight slots and never takes an answer.
fn never_read(client: &mut Client, until: Instant) -> Result<u8, CliError> {
    let s = Case::new(1).map(|c| c.samples(2)[0]).unwrap_or_default();
    let mut sent = 0u64;
    while Instant::now() < until {
        match client.submit(Kind::Inverse, 0, &[SampleIn::inverse(&s)]) {
            Ok(_) => sent += 1,
            Err(SubmitError::TooManyInFlight) => std::thread::sleep(Duration::from_millis(1)),
            Err(e) => return Err(CliError::runtime(e)),
        }
    }
    println!("sent={sent} answered=0 never_read=1");
    Ok(OK)
}

/// `--garbage`: random bytes as requests, each answer checked for its invariants.
fn garbage(client: &mut Client, n: u64, until: Option<Instant>, timeout: Duration, json: bool) -> Result<u8, CliError> {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15 ^ std::process::id() as u64);
    let mut report = RunCounts::default();
    loop {
        if until.map_or(report.sent >= n, |t| Instant::now() >= t) {
            break;
        }
        let mut bits = [0u64; 21];
        for b in &mut bits {
            *b = rng.next();
        }
        let fill = |h: &mut sgp_ipc::wire::RequestHeader, r: &mut [SampleIn]| {
            let r = &mut r[0];
            r.t = f64::from_bits(bits[0]);
            for k in 0..6 {
                r.a[k] = f64::from_bits(bits[1 + k]);
                r.b[k] = f64::from_bits(bits[7 + k]);
                r.c[k] = f64::from_bits(bits[13 + k]);
            }
            // Mostly valid flags, sometimes not.
            h.flags = if bits[19] % 4 == 0 { bits[19] as u32 } else { (bits[19] & 1) as u32 };
        };
        report.sent += 1;
        let checked = client.call_in_place(1, fill, timeout, |_, r| {
            let r = &r[0];
            let known = Status::from_code(r.status).is_some();
            let numbers = r.a.iter().chain(&r.lambda).chain(&r.b).chain(&r.c);
            let sane =
                if r.status == 0 { numbers.clone().all(|v| v.is_finite()) } else { numbers.clone().all(|v| *v == 0.0) };
            (r.status, known && sane)
        });
        match checked {
            Ok((status, ok)) => {
                report.answer(status);
                report.wrong += !ok as u64;
            }
            Err(CallError::Wait(WaitError::Timeout { .. })) => report.lost += 1,
            Err(CallError::Wait(WaitError::Mismatch { .. })) => report.misrouted += 1,
            Err(CallError::Wait(WaitError::Duplicate { .. })) => report.duplicated += 1,
            Err(e) => return Err(CliError::runtime(e)),
        }
    }
    let report = LoadReport { counts: report, round_trip: Percentiles::default(), elapsed_s: 0.0 };
    report.print(json)?;
    Ok(report.exit_code())
}

/// `sgp load`.
pub fn run(a: &LoadArgs) -> Result<u8, CliError> {
    let wait = a.wait;
    let platform = load_platform(&a.platform).map_err(CliError::input)?;
    let samples: Vec<Sample> = match (&a.trajectory, a.case) {
        (Some(path), _) => load_trajectory(path).map_err(CliError::input)?,
        (None, Some(n)) => Case::new(n).map(|c| c.samples(201)).unwrap_or_default(),
        (None, None) => Case::all().flat_map(|c| c.samples(201)).collect(),
    };
    if !(a.rate >= 0.0 && a.rate.is_finite()) {
        return Err(CliError::input(format!("--rate must be >= 0, found {}", a.rate)));
    }
    let mut local = LocalSolver::new(platform, sgp_core::Solver::Substructure);
    let expected: Vec<Expected> =
        samples.iter().map(|s| Expected { sample: *s, answer: local.solve(s).map_err(|e| e.status()) }).collect();
    let mut bad_sample = samples[0];
    bad_sample.x[0] = f64::NAN;
    let bad = Expected { sample: bad_sample, answer: Err(Status::NonFiniteInput) };

    let options = ClientOptions { wait, tag: a.tag, ..ClientOptions::default() };
    let mut client = Client::connect(&a.service, options).map_err(CliError::runtime)?;
    client.set_strict(true);
    let until = a.duration.map(|d| Instant::now() + Duration::from_secs_f64(d.max(0.0)));
    if a.never_read {
        return never_read(&mut client, until.unwrap_or_else(|| Instant::now() + Duration::from_secs(10)));
    }
    if a.garbage {
        return garbage(&mut client, a.requests, until, Duration::from_millis(a.timeout_ms), a.json);
    }
    let mut run = Run {
        client,
        expected: &expected,
        bad,
        bad_every: a.bad_every,
        timeout: Duration::from_millis(a.timeout_ms),
        reconnect_within: Duration::from_secs_f64(a.reconnect_within.max(0.0)),
        report: RunCounts::default(),
        hist: new_histogram(),
        next: 0,
        in_flight: [(0, 0, Instant::now()); MAX_IN_FLIGHT],
        n_in_flight: 0,
    };
    let started = Instant::now();
    let stop_at = a.duration.map(|d| started + Duration::from_secs_f64(d.max(0.0)));
    let more = |run: &Run<'_>| match stop_at {
        Some(t) => Instant::now() < t,
        None => run.report.sent < a.requests,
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
    let report = LoadReport { counts: run.report, round_trip: rt, elapsed_s: elapsed.as_secs_f64() };
    report.print(a.json)?;
    eprintln!(
        "sgp load on `{}` (tag {:#x}): {} sent, {} answered, {} lost, {} duplicated, {} mis-routed, {} wrong; round trip {rt}{}",
        a.service,
        run.client.tag(),
        run.report.sent,
        run.report.answered,
        run.report.lost,
        run.report.duplicated,
        run.report.misrouted,
        run.report.wrong,
        if a.rate > 0.0 { format!("; {late_cycles} cycles started late") } else { String::new() }
    );
    if run.report.daemon_gone > run.report.reconnects {
        return Err(CliError::runtime(format!("the daemon serving `{}` went away", a.service)));
    }
    Ok(report.exit_code())
}
