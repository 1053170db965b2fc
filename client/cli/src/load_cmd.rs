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
//!   next request says `FK_COLD` too. A daemon that loses this client's warm
//!   start without any loss (restarted between two requests; more than
//!   `--max-clients` clients asking forward kinematics) answers cold where
//!   warm is expected: reported as wrong answers.

use std::time::{Duration, Instant};

use clap::Args;
use hdrhistogram::Histogram;
use sgp_core::forward_dynamics::{forward_dynamics, FdWorkspace};
use sgp_core::forward_kinematics::{forward_kinematics, FkWorkspace, Guess};
use sgp_core::platform_file::load_platform;
use sgp_core::status::{InputField, SolveError};
use sgp_core::trajectory::load_trajectory;
use sgp_core::{Case, Platform, Sample, Status};
use sgp_ipc::latency::{new_histogram, record, Percentiles};
use sgp_ipc::wait::WaitPolicy;
use sgp_ipc::wire::{
    flags, Kind, RequestHeader, ResponseHeader, SampleIn, SampleOut, DEFAULT_SERVICE, MAX_IN_FLIGHT, WINDOW,
};

use crate::exit::{CliError, OK};
use sgp_client::client::{CallError, Client, ClientOptions, SubmitError, WaitError};
use sgp_client::counts::{InvalidRun, RunCounts};
use sgp_client::pacing::Pacer;
use sgp_client::requests::request_inputs;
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

/// Whether two answers are the same, bit for bit, in every field.
pub fn same_bits(got: &SampleOut, want: &SampleOut) -> bool {
    let bits = |x: &[f64], y: &[f64]| x.iter().zip(y).all(|(a, b)| a.to_bits() == b.to_bits());
    got.status == want.status
        && got.detail_index == want.detail_index
        && got.iterations == want.iterations
        && got.warnings == want.warnings
        && bits(
            &[got.t, got.condition, got.detail_value, got.extra],
            &[want.t, want.condition, want.detail_value, want.extra],
        )
        && bits(&got.a, &want.a)
        && bits(&got.b, &want.b)
        && bits(&got.c, &want.c)
        && bits(&got.lambda, &want.lambda)
}

/// How an answer after an incident told what the daemon had done, when the
/// incident left its warm start for this client in doubt.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Origin {
    /// The lost requests were never solved: iceoryx2 hands a server no
    /// request whose client has stopped waiting for it, so a request the
    /// daemon had not taken when its client gave up is skipped.
    Skipped,
    /// The first of them were solved (taken by the daemon before their
    /// client gave up, for instance in the batch it had in hand when it
    /// stalled), the others skipped.
    Solved,
    /// The daemon had no warm start for this client: a daemon restarted
    /// behind the same port.
    Fresh,
}

/// Forward kinematics after an incident: the daemon's workspace for this
/// client is one of several, until an answer tells them apart.
struct Doubt {
    /// The chain before the first request lost.
    base: FkWorkspace,
    /// The requests since, in send order, and whether each was answered.
    since: Vec<(Flight, bool)>,
}

/// The offline answers: what the daemon must answer, solved in this process
/// through `sgp-core` as the daemon's handler does (the same checks first).
struct Oracle {
    kind: Kind,
    model: Platform,
    /// The request sample of each trajectory sample.
    inputs: Vec<SampleIn>,
    /// Every N-th sample of the stream is bad (0: none).
    bad_every: u64,
    /// Inverse and forward: the answer to each of `inputs` (they do not
    /// depend on the order).
    table: Vec<SampleOut>,
    local: LocalSolver,
    fd: FdWorkspace,
    /// The expected answers of the request in hand, and a scratch buffer.
    want: Vec<SampleOut>,
    scratch: Vec<SampleOut>,
    /// Forward kinematics: the daemon's workspace for this client (the
    /// chain of every request sent and answered).
    chain: FkWorkspace,
    /// Forward kinematics: after an incident, the possibilities.
    doubt: Option<Doubt>,
    /// Forward kinematics: the next request sent starts cold (`FK_COLD`).
    cold: bool,
    /// Forward kinematics: incidents whose answers told the possibilities
    /// apart, by [`Origin`] (a cold start solved at once does not).
    resolved: [u64; 3],
}

/// A non-finite t: the daemon's one input check that is the same for every kind.
const BAD_TIME: SolveError = SolveError::NonFiniteInput { field: InputField::T };

/// Sample number `k` of the stream: the trajectory's, repeated; every
/// `bad_every`-th bad (NaN in its first number).
fn stream_input(inputs: &[SampleIn], bad_every: u64, k: u64) -> SampleIn {
    let mut s = inputs[(k % inputs.len() as u64) as usize];
    if bad_every > 0 && (k + 1).is_multiple_of(bad_every) {
        s.a[0] = f64::NAN;
    }
    s
}

/// Forward kinematics of the samples of request `f` in workspace `fk`, as
/// the daemon's handler does: the first from the request's start, each
/// other from the previous answer; a non-finite t is refused before and
/// leaves the workspace as it is.
fn fk_answers(
    model: &Platform,
    inputs: &[SampleIn],
    bad_every: u64,
    fk: &mut FkWorkspace,
    f: &Flight,
    out: &mut [SampleOut],
) {
    for (j, o) in out[..f.n].iter_mut().enumerate() {
        let s = stream_input(inputs, bad_every, f.first + j as u64);
        let guess = if f.cold && j == 0 { Guess::Default } else { Guess::Previous };
        *o = if s.t.is_finite() {
            let r = forward_kinematics(model, fk, &s.limb_input(), guess);
            SampleOut::fk(s.t, r.as_ref().map(|_| fk.solution()))
        } else {
            SampleOut::inverse(s.t, Err(&BAD_TIME), true)
        };
    }
}

/// Whether a response is the expected one, every answer bit for bit.
fn all_same(h: &ResponseHeader, kind: Kind, got: &[SampleOut], want: &[SampleOut]) -> bool {
    h.kind == kind.code() && h.status == 0 && got.iter().zip(want).all(|(g, w)| same_bits(g, w))
}

impl Oracle {
    fn new(kind: Kind, model: Platform, samples: &[Sample], bad_every: u64) -> Self {
        let inputs = request_inputs(kind, &model, samples);
        let mut me = Self {
            kind,
            inputs: Vec::new(),
            bad_every,
            table: Vec::new(),
            local: LocalSolver::new(model.clone(), sgp_core::Solver::Substructure),
            fd: FdWorkspace::new(&model),
            want: vec![SampleOut::default(); WINDOW],
            scratch: vec![SampleOut::default(); WINDOW],
            chain: FkWorkspace::new(&model),
            doubt: None,
            model,
            cold: true,
            resolved: [0; 3],
        };
        if kind != Kind::Fk {
            me.table = inputs.iter().map(|s| me.solve(s)).collect();
        }
        me.inputs = inputs;
        me
    }

    /// Sample number `k` of the stream.
    fn input(&self, k: u64) -> SampleIn {
        stream_input(&self.inputs, self.bad_every, k)
    }

    /// Inverse and forward: solves one sample as the daemon's handler does.
    fn solve(&mut self, s: &SampleIn) -> SampleOut {
        match self.kind {
            Kind::Forward if !s.t.is_finite() => SampleOut::inverse(s.t, Err(&BAD_TIME), false),
            Kind::Forward => {
                let (state, tau) = s.state_and_tau();
                let r = forward_dynamics(&self.model, &mut self.fd, &state, &tau);
                SampleOut::forward(s.t, r.as_ref().map(|_| self.fd.solution()), false)
            }
            _ => SampleOut::inverse(s.t, self.local.solve(&s.sample()).as_ref(), false),
        }
    }

    /// Whether the next request sent says `FK_COLD` (fk: the first one, and
    /// the next one after an incident).
    fn take_start(&mut self) -> bool {
        self.kind == Kind::Fk && std::mem::take(&mut self.cold)
    }

    /// Reconnected: a new port, so no warm start at the daemon.
    fn reconnected(&mut self) {
        self.chain = FkWorkspace::new(&self.model);
        self.doubt = None;
        self.cold = true;
    }

    /// Request `f` got no (usable) answer. Forward kinematics: the daemon
    /// may have solved it or not, or may be another daemon; the next request
    /// starts cold.
    fn lost(&mut self, f: &Flight) {
        if self.kind != Kind::Fk {
            return;
        }
        self.cold = true;
        let chain = &self.chain;
        self.doubt.get_or_insert_with(|| Doubt { base: chain.clone(), since: Vec::new() }).since.push((*f, false));
    }

    /// The expected answers to request `f`, given its response (header `h`,
    /// answers `got`), and whether they are all right. Forward kinematics:
    /// the chain's; after an incident, those of the first possibility that
    /// gives this response (all of them kept while more than one does and
    /// no sample was solved); when none does, the first's, and the next
    /// request starts cold.
    fn expected(&mut self, f: &Flight, h: &ResponseHeader, got: &[SampleOut]) -> (&[SampleOut], bool) {
        let (kind, n) = (self.kind, f.n);
        if kind != Kind::Fk {
            for j in 0..n {
                let k = f.first + j as u64;
                let s = self.input(k);
                // The bad samples are solved now (the table holds the good ones).
                self.want[j] =
                    if s.a[0].is_nan() { self.solve(&s) } else { self.table[(k % self.table.len() as u64) as usize] };
            }
            let right = all_same(h, kind, got, &self.want[..n]);
            return (&self.want[..n], right);
        }
        let (model, inputs, bad_every) = (&self.model, &self.inputs, self.bad_every);
        let Some(doubt) = &mut self.doubt else {
            fk_answers(model, inputs, bad_every, &mut self.chain, f, &mut self.want);
            let right = all_same(h, kind, got, &self.want[..n]);
            self.cold |= !right;
            return (&self.want[..n], right);
        };
        doubt.since.push((*f, true));
        // The possibilities, each as the workspace it leaves and its answers
        // to `f` (the last of `since`): none of the lost requests solved;
        // the first k of them; a fresh daemon (only those answered).
        let replay = |mut fk: FkWorkspace, from: usize, out: &mut [SampleOut]| {
            for (g, _) in doubt.since[from..].iter().filter(|(_, answered)| *answered) {
                fk_answers(model, inputs, bad_every, &mut fk, g, out);
            }
            fk
        };
        let mut first: Option<(Origin, FkWorkspace)> = None;
        let mut matching = 0;
        let mut fallback = None;
        let mut consider = |origin: Origin, fk: FkWorkspace, out: &mut Vec<SampleOut>, want: &mut Vec<SampleOut>| {
            let same = all_same(h, kind, got, &out[..n]);
            matching += same as usize;
            if same && first.is_none() {
                std::mem::swap(out, want);
                first = Some((origin, fk));
            } else if fallback.is_none() && first.is_none() {
                // The first possibility's answers, counted against when none matches.
                want[..n].copy_from_slice(&out[..n]);
                fallback = Some(fk);
            }
        };
        let (want, scratch) = (&mut self.want, &mut self.scratch);
        consider(Origin::Skipped, replay(doubt.base.clone(), 0, scratch), scratch, want);
        let mut solved = doubt.base.clone();
        for t in 0..doubt.since.len() - 1 {
            let (g, answered) = doubt.since[t];
            fk_answers(model, inputs, bad_every, &mut solved, &g, scratch);
            if !answered {
                consider(Origin::Solved, replay(solved.clone(), t + 1, scratch), scratch, want);
            }
        }
        consider(Origin::Fresh, replay(FkWorkspace::new(model), 0, scratch), scratch, want);
        let any_solved = got.iter().any(|g| g.status == Status::Ok.code());
        let right = first.is_some();
        match first {
            Some((origin, fk)) if matching == 1 || any_solved => {
                if matching == 1 {
                    self.resolved[origin as usize] += 1;
                }
                self.chain = fk;
                self.doubt = None;
            }
            // Still in doubt: the next request starts cold again.
            Some(_) => self.cold = true,
            None => {
                self.chain = fallback.unwrap_or_else(|| FkWorkspace::new(model));
                self.doubt = None;
                self.cold = true;
            }
        }
        (&self.want[..n], right)
    }
}

/// One request in flight.
#[derive(Debug, Clone, Copy)]
struct Flight {
    seq: u64,
    /// Its samples.
    n: usize,
    /// The stream number of its first sample.
    first: u64,
    /// Forward kinematics: it said `FK_COLD`.
    cold: bool,
    /// Its intended send time.
    intended: Instant,
}

struct Run {
    client: Client,
    oracle: Oracle,
    window: usize,
    timeout: Duration,
    reconnect_within: Duration,
    report: RunCounts,
    requests: u64,
    hist: Histogram<u64>,
    /// The stream number of the next sample.
    next: u64,
    /// The requests in flight, oldest first: a ring of `MAX_IN_FLIGHT`.
    ring: [Option<Flight>; MAX_IN_FLIGHT],
    head: usize,
    n_in_flight: usize,
    /// The response being checked: its header and a copy of its answers.
    got_header: ResponseHeader,
    got: Vec<SampleOut>,
    first_wrong: Option<String>,
}

impl Run {
    /// Sends one request; false when the daemon went away and could not be reached again.
    fn send(&mut self, intended: Instant) -> Result<bool, CliError> {
        let n = self.window;
        let first = self.next;
        let cold = self.oracle.take_start();
        let mut samples = [SampleIn::default(); WINDOW];
        for (j, s) in samples[..n].iter_mut().enumerate() {
            *s = self.oracle.input(first + j as u64);
        }
        self.next += n as u64;
        self.requests += 1;
        self.report.sent += n as u64;
        let request_flags = if cold { flags::FK_COLD } else { 0 };
        match self.client.submit(self.oracle.kind, request_flags, &samples[..n]) {
            Ok(seq) => {
                let pos = (self.head + self.n_in_flight) % MAX_IN_FLIGHT;
                self.ring[pos] = Some(Flight { seq, n, first, cold, intended });
                self.n_in_flight += 1;
                Ok(true)
            }
            Err(SubmitError::DaemonGone { .. }) => {
                self.report.lost_in_outage += n as u64;
                self.outage()
            }
            Err(e) => Err(CliError::runtime(e)),
        }
    }

    /// The samples of the requests in flight.
    fn samples_in_flight(&self) -> u64 {
        (0..self.n_in_flight).filter_map(|i| self.ring[(self.head + i) % MAX_IN_FLIGHT]).map(|f| f.n as u64).sum()
    }

    /// Waits for the oldest request in flight and checks its answers (the
    /// expected ones solved now: in the order the daemon solved them).
    fn receive(&mut self) -> Result<bool, CliError> {
        let Some(f) = self.ring[self.head].take() else { return Ok(true) };
        self.head = (self.head + 1) % MAX_IN_FLIGHT;
        self.n_in_flight -= 1;
        let n = f.n as u64;
        let (head, got) = (&mut self.got_header, &mut self.got);
        let outcome = self.client.wait_for(f.seq, self.timeout, |h, answers| {
            *head = *h;
            got[..answers.len()].copy_from_slice(answers);
        });
        match outcome {
            Ok(()) => {
                record(&mut self.hist, f.intended.elapsed().as_nanos() as u64);
                self.check(&f);
                return Ok(true);
            }
            Err(WaitError::Timeout { .. }) => self.report.lost += n,
            Err(WaitError::Mismatch { .. }) => self.report.misrouted += n,
            Err(WaitError::Duplicate { .. }) => {
                self.report.answered += n;
                self.report.duplicated += n;
            }
            // Another number of answers than samples: none of them is usable.
            Err(WaitError::Count { .. }) => self.report.wrong += n,
            Err(WaitError::DaemonGone { .. }) => {
                self.report.lost_in_outage += n + self.samples_in_flight();
                return self.outage();
            }
            Err(e) => return Err(CliError::runtime(e)),
        }
        self.oracle.lost(&f);
        Ok(true)
    }

    /// Checks the response to `f` (in `got`), counting each sample.
    fn check(&mut self, f: &Flight) {
        let h = self.got_header;
        let got = &self.got[..f.n];
        let header_ok = h.kind == self.oracle.kind.code() && h.status == 0;
        let (want, _) = self.oracle.expected(f, &h, got);
        for (j, (g, w)) in got.iter().zip(want).enumerate() {
            self.report.answer(g.status);
            if !(header_ok && same_bits(g, w)) {
                self.report.wrong += 1;
                if self.first_wrong.is_none() {
                    let header = if header_ok { String::new() } else { format!(" (response header {h:?})") };
                    self.first_wrong = Some(format!(
                        "request {}, sample {j} of its window (stream sample {}){header}:\n  got  {g:?}\n  want {w:?}",
                        h.seq,
                        f.first + j as u64
                    ));
                }
            }
        }
    }

    /// The daemon went away: reconnect if allowed. Returns whether to go on.
    fn outage(&mut self) -> Result<bool, CliError> {
        self.report.daemon_gone += 1;
        self.ring = [None; MAX_IN_FLIGHT];
        self.n_in_flight = 0;
        if self.reconnect_within.is_zero() {
            return Ok(false);
        }
        let started = Instant::now();
        loop {
            match self.client.reconnect() {
                Ok(()) => {
                    self.report.reconnects += 1;
                    self.oracle.reconnected();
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
fn never_read(client: &mut Client, oracle: &Oracle, window: usize, until: Instant) -> Result<u8, CliError> {
    let samples: Vec<SampleIn> = (0..window as u64).map(|k| oracle.input(k)).collect();
    let request_flags = if oracle.kind == Kind::Fk { flags::FK_COLD } else { 0 };
    let (mut requests, mut sent) = (0u64, 0u64);
    while Instant::now() < until {
        match client.submit(oracle.kind, request_flags, &samples) {
            Ok(_) => {
                requests += 1;
                sent += window as u64;
            }
            Err(SubmitError::TooManyInFlight) => std::thread::sleep(Duration::from_millis(1)),
            Err(e) => return Err(CliError::runtime(e)),
        }
    }
    println!("sent={sent} answered=0 requests={requests} never_read=1");
    Ok(OK)
}

/// Whether a garbage answer keeps the invariants every answer keeps: a
/// known status, `bad_request` exactly when the header is unreadable, the
/// sample's t, finite numbers when ok (lambda zero for fk), zeros when not
/// (but the pose found of `assembly_mode`).
fn sane(sent: &SampleIn, r: &SampleOut, header: &RequestHeader, unreadable: bool) -> bool {
    let Some(status) = Status::from_code(r.status) else { return false };
    if r.t.to_bits() != sent.t.to_bits() || unreadable != (status == Status::BadRequest) {
        return false;
    }
    let all = |v: &[f64], p: fn(&f64) -> bool| v.iter().all(p);
    let zero = |v: &f64| *v == 0.0;
    match status {
        Status::Ok => {
            let fk = header.kind == Kind::Fk.code();
            all(&r.a, |v| v.is_finite())
                && all(&r.b, |v| v.is_finite())
                && all(&r.c, |v| v.is_finite())
                && if fk { all(&r.lambda, zero) } else { all(&r.lambda, |v| v.is_finite()) }
        }
        Status::AssemblyMode => all(&r.b, zero) && all(&r.c, zero) && all(&r.lambda, zero),
        _ => all(&r.a, zero) && all(&r.b, zero) && all(&r.c, zero) && all(&r.lambda, zero),
    }
}

/// Special values a garbage sample may carry in one field.
const SPECIAL: [f64; 8] = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 0.0, -0.0, 1e300, -1e-300, f64::MAX];

/// One garbage sample: random bytes (one time in four), else `base` (a
/// real input of the request's kind) with relative noise of a random
/// scale (2^-52 .. 2^4) on every number, and one time in eight one number
/// replaced by a [`SPECIAL`] value.
fn garbage_sample(rng: &mut Rng, base: &SampleIn) -> SampleIn {
    let mut s = *base;
    if rng.next().is_multiple_of(4) {
        s.t = f64::from_bits(rng.next());
        for k in 0..6 {
            s.a[k] = f64::from_bits(rng.next());
            s.b[k] = f64::from_bits(rng.next());
            s.c[k] = f64::from_bits(rng.next());
        }
        return s;
    }
    let scale = (-((rng.next() % 57) as i32) + 4) as f64;
    let noise = |v: &mut f64, rng: &mut Rng| {
        let u = (rng.next() >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0;
        *v *= 1.0 + u * scale.exp2();
    };
    for k in 0..6 {
        noise(&mut s.a[k], rng);
        noise(&mut s.b[k], rng);
        noise(&mut s.c[k], rng);
    }
    if rng.next().is_multiple_of(8) {
        let v = SPECIAL[(rng.next() % SPECIAL.len() as u64) as usize];
        let field = (rng.next() % 19) as usize;
        match field {
            0 => s.t = v,
            1..=6 => s.a[field - 1] = v,
            7..=12 => s.b[field - 7] = v,
            _ => s.c[field - 13] = v,
        }
    }
    s
}

/// `--garbage`: garbage requests ([`garbage_sample`] on `pool`, the real
/// inputs of each kind), each answer checked for its invariants.
fn garbage(
    client: &mut Client,
    pool: &[Vec<SampleIn>; 4],
    n: u64,
    until: Option<Instant>,
    timeout: Duration,
    max_window: usize,
    json: bool,
) -> Result<u8, CliError> {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15 ^ std::process::id() as u64);
    let mut report = RunCounts::default();
    let mut requests = 0u64;
    let started = Instant::now();
    let mut samples = [SampleIn::default(); WINDOW];
    loop {
        if until.map_or(requests >= n, |t| Instant::now() >= t) {
            break;
        }
        let len = 1 + (rng.next() % max_window as u64) as usize;
        let (kind_bits, flag_bits) = (rng.next(), rng.next());
        // Kind codes 1..=4 (inverse, forward, fk, cue) in pool order.
        let known = (kind_bits >> 8) % pool.len() as u64;
        let inputs = &pool[known as usize];
        let from = (rng.next() % inputs.len() as u64) as usize;
        for (j, s) in samples[..len].iter_mut().enumerate() {
            *s = garbage_sample(&mut rng, &inputs[(from + j) % inputs.len()]);
        }
        let mut header = RequestHeader {
            // Mostly a known kind, sometimes any code.
            kind: if kind_bits % 16 == 0 { (kind_bits >> 32) as u32 } else { 1 + known as u32 },
            // Mostly valid flags; one time in 16 any bits, one in 16 both
            // forward-kinematics starts (both refused as bad_request).
            flags: match flag_bits % 16 {
                0 => (flag_bits >> 32) as u32,
                1 => flags::FK_GUESS | flags::FK_COLD,
                _ => {
                    let f = (flag_bits >> 8) as u32 & flags::KNOWN;
                    if f & (flags::FK_GUESS | flags::FK_COLD) == flags::FK_GUESS | flags::FK_COLD {
                        f & !flags::FK_COLD
                    } else {
                        f
                    }
                }
            },
            ..RequestHeader::default()
        };
        for g in &mut header.guess {
            *g = f64::from_bits(rng.next());
        }
        let both = flags::FK_GUESS | flags::FK_COLD;
        let unreadable =
            Kind::from_code(header.kind).is_none() || header.flags & !flags::KNOWN != 0 || header.flags & both == both;
        let sent = &samples[..len];
        let fill = |h: &mut RequestHeader, r: &mut [SampleIn]| {
            h.kind = header.kind;
            h.flags = header.flags;
            h.guess = header.guess;
            r.copy_from_slice(sent);
        };
        report.sent += len as u64;
        requests += 1;
        let checked = client.call_in_place(len, fill, timeout, |h, answers| {
            let head_ok = (h.status == Status::BadRequest.code()) == unreadable && h.kind == header.kind;
            let mut bad = 0u64;
            for (s, r) in sent.iter().zip(answers) {
                report.answer(r.status);
                bad += !(head_ok && sane(s, r, &header, unreadable)) as u64;
            }
            bad
        });
        let len = len as u64;
        match checked {
            Ok(bad) => report.wrong += bad,
            Err(CallError::Wait(WaitError::Timeout { .. })) => report.lost += len,
            Err(CallError::Wait(WaitError::Mismatch { .. })) => report.misrouted += len,
            Err(CallError::Wait(WaitError::Duplicate { .. })) => {
                report.answered += len;
                report.duplicated += len;
            }
            Err(CallError::Wait(WaitError::Count { .. })) => report.wrong += len,
            Err(e) => return Err(CliError::runtime(e)),
        }
    }
    let report = LoadReport {
        counts: report,
        requests,
        kind: "garbage",
        window: max_window,
        round_trip: Percentiles::default(),
        elapsed_s: started.elapsed().as_secs_f64(),
    };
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
    if samples.is_empty() {
        return Err(CliError::input("the trajectory has no samples"));
    }
    if !(a.rate >= 0.0 && a.rate.is_finite()) {
        return Err(CliError::input(format!("--rate must be >= 0, found {}", a.rate)));
    }
    let options = ClientOptions { wait, tag: a.tag, ..ClientOptions::default() };
    let until = a.duration.map(|d| Instant::now() + Duration::from_secs_f64(d.max(0.0)));
    if a.garbage {
        let mut client = Client::connect(&a.service, options).map_err(CliError::runtime)?;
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

    let mut client = Client::connect(&a.service, options).map_err(CliError::runtime)?;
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
        return Err(CliError::runtime(format!("the daemon serving `{}` went away", a.service)));
    }
    Ok(report.exit_code())
}

#[cfg(test)]
mod tests {
    //! The oracle against the daemon's own handler, in this process, through
    //! the incidents that leave the daemon's forward-kinematics warm start in
    //! doubt (what a real daemon does there is in `tests/cli_load_kinds.rs`).

    use super::*;
    use sgp_ipc::handler::{handle_into, Physics};

    /// A client's requests: the oracle, the flights sent, the daemon.
    struct Sim {
        oracle: Oracle,
        daemon: Physics,
        next: u64,
        seq: u64,
    }

    const W: usize = 2;

    impl Sim {
        /// Windows of 2, every third sample bad: request r starts with a bad
        /// sample when r % 3 == 1.
        fn new() -> Self {
            let model = load_platform("tsai2000").unwrap();
            let samples = Case::new(1).unwrap().samples(201);
            Self {
                oracle: Oracle::new(Kind::Fk, model.clone(), &samples, 3),
                daemon: Physics::new(model, 4),
                next: 0,
                seq: 0,
            }
        }

        fn send(&mut self) -> Flight {
            let cold = self.oracle.take_start();
            let f = Flight { seq: self.seq, n: W, first: self.next, cold, intended: Instant::now() };
            (self.seq, self.next) = (self.seq + 1, self.next + W as u64);
            f
        }

        /// The daemon solves `f` (as sgpd's handler does).
        fn solve(&mut self, f: &Flight) -> (ResponseHeader, Vec<SampleOut>) {
            let samples: Vec<SampleIn> = (0..f.n as u64).map(|j| self.oracle.input(f.first + j)).collect();
            let h = RequestHeader {
                seq: f.seq,
                kind: Kind::Fk.code(),
                flags: if f.cold { flags::FK_COLD } else { 0 },
                ..RequestHeader::default()
            };
            let mut out = vec![SampleOut::default(); f.n];
            let head = handle_into(&mut self.daemon, 7, &h, &samples, &mut out);
            (head, out)
        }

        /// The daemon solves `f` and the oracle checks the answers.
        fn answered(&mut self, f: &Flight) -> bool {
            let (h, got) = self.solve(f);
            self.oracle.expected(f, &h, &got).1
        }

        /// Sends requests up to request number `r` (excluded), each answered.
        fn run_to(&mut self, r: u64) {
            while self.seq < r {
                let f = self.send();
                assert!(self.answered(&f), "request {}", f.seq);
            }
        }
    }

    /// The inputs are the trajectory's own: forward dynamics under the
    /// inverse solve's forces gives back x'', forward kinematics of the
    /// limbs gives back x, x', x'' (to rounding).
    #[test]
    fn the_inputs_of_forward_and_fk_give_the_trajectory_back() {
        let model = load_platform("tsai2000").unwrap();
        let samples = Case::new(3).unwrap().samples(201);
        let close =
            |a: &[f64; 6], b: &[f64; 6], tol: f64| a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tol * (1.0 + y.abs()));
        let oracle = Oracle::new(Kind::Forward, model.clone(), &samples, 0);
        for (k, s) in samples.iter().enumerate() {
            let o = oracle.table[k];
            assert!(o.status == 0 && close(&o.a, &s.xdd, 1e-9), "forward, sample {k}: {:?} vs {:?}", o.a, s.xdd);
        }
        let inputs = request_inputs(Kind::Fk, &model, &samples);
        let mut fk = FkWorkspace::new(&model);
        let mut out = [SampleOut::default()];
        for (k, s) in samples.iter().enumerate() {
            let f = Flight { seq: 0, n: 1, first: k as u64, cold: k == 0, intended: Instant::now() };
            fk_answers(&model, &inputs, 0, &mut fk, &f, &mut out);
            let o = &out[0];
            assert!(o.status == 0 && close(&o.a, &s.x, 1e-12), "fk x, sample {k}");
            assert!(close(&o.b, &s.xd, 1e-9) && close(&o.c, &s.xdd, 1e-9), "fk rates, sample {k}: {o:?} vs {s:?}");
        }
    }

    #[test]
    fn the_chain_is_the_daemons_request_after_request() {
        let mut sim = Sim::new();
        sim.run_to(40);
        assert!(sim.oracle.doubt.is_none());
    }

    /// Request 9 is lost with 10 and 11 in flight (sent warm): the daemon
    /// skipped it or solved it; 10 tells which, and 12 starts cold.
    #[test]
    fn a_lost_request_the_daemon_skipped_or_solved_is_told_apart() {
        for solved in [false, true] {
            let mut sim = Sim::new();
            sim.run_to(9);
            let (lost, a, b) = (sim.send(), sim.send(), sim.send());
            if solved {
                sim.solve(&lost);
            }
            sim.oracle.lost(&lost);
            let c = sim.send();
            assert!(c.cold, "after a loss the next request starts cold");
            for f in [a, b, c] {
                assert!(sim.answered(&f), "solved {solved}: request {}", f.seq);
            }
            let origin = if solved { Origin::Solved } else { Origin::Skipped };
            assert_eq!(sim.oracle.resolved[origin as usize], 1, "solved {solved}: {:?}", sim.oracle.resolved);
            assert!(sim.oracle.doubt.is_none());
            sim.run_to(30);
        }
    }

    /// A daemon that stalled with the first of three lost requests in its
    /// batch: it solved that one (late) and skipped the two others; the
    /// request after them, sent warm, starts from the first one's answer.
    #[test]
    fn lost_requests_of_which_the_first_were_solved_are_told_apart() {
        let mut sim = Sim::new();
        sim.run_to(9);
        let lost: Vec<Flight> = (0..3).map(|_| sim.send()).collect();
        let after = sim.send();
        sim.solve(&lost[0]);
        for f in &lost {
            sim.oracle.lost(f);
        }
        assert!(sim.answered(&after), "request {}", after.seq);
        assert_eq!(sim.oracle.resolved, [0, 1, 0]);
        sim.run_to(30);
    }

    /// The daemon restarted behind the same port: every request in flight
    /// is lost; the next ones start cold, the first of them (13) with a bad
    /// sample, so that its second sample starts from nothing at the new
    /// daemon.
    #[test]
    fn a_restarted_daemon_is_told_apart_when_a_cold_start_begins_with_a_bad_sample() {
        let mut sim = Sim::new();
        sim.run_to(12);
        let lost = sim.send();
        sim.oracle.lost(&lost);
        sim.daemon = Physics::new(load_platform("tsai2000").unwrap(), 4);
        let f = sim.send();
        assert!(f.cold && sim.oracle.input(f.first).a[0].is_nan(), "request {} starts cold with a bad sample", f.seq);
        assert!(sim.answered(&f));
        assert_eq!(sim.oracle.resolved, [0, 0, 1]);
        sim.run_to(30);
    }

    /// Without an incident there is no doubt: a daemon that lost this
    /// client's warm start (restarted, none of its requests lost) gives
    /// wrong answers, and the next request starts cold.
    #[test]
    fn a_warm_start_lost_without_an_incident_is_wrong() {
        let mut sim = Sim::new();
        sim.run_to(10);
        sim.daemon = Physics::new(load_platform("tsai2000").unwrap(), 4);
        let f = sim.send();
        assert!(!f.cold);
        assert!(!sim.answered(&f));
        let g = sim.send();
        assert!(g.cold);
        assert!(sim.answered(&g));
        sim.run_to(20);
    }
}
