//! The daemon SIGKILLed under load, again and again, measured from the
//! clients' side: how long after its timeout each client reports the
//! daemon gone, and how long after the restarted daemon is ready each
//! client has an answer again; every answer checked against the offline
//! solve, bit for bit. One implementation for the measurement
//! (`tests/examples/daemon_kills.rs`, run by `scripts/daemon-kill-report.sh`)
//! and for the short version in `tests/tests/faults.rs`.
//!
//! The clients are threads of this process, each with its own
//! [`Client`], so that their instants and the kill's are on one clock. Each
//! one runs an absolute-deadline 1 kHz loop (one request per cycle, answer
//! timeout T). Per kill:
//!
//! 1. every client has had `settle` answers from the daemon since it
//!    (re)connected (so has the last daemon, before the run ends);
//! 2. SIGKILL (the instant noted just before), the daemon reaped;
//! 3. each client's unanswered request times out after T; the client finds
//!    the daemon's node dead ([`CallError::is_daemon_gone`]) and reports it:
//!    the figure is `report - (submitted + T)`, `submitted` the instant the
//!    request's submit returned (the client's timeout runs from there; the
//!    submit's own time is recorded beside it), and beside it what the
//!    machine took from the client's thread meanwhile (its run-queue wait,
//!    the steal: [`crate::cpu_wait`]);
//! 4. once all have reported, a new daemon is started; it is ready when it
//!    prints `sgpd: ready on ...` (the instant the harness reads that
//!    line); each client, in [`Client::reconnect`] since its report, gets
//!    back to it and sends at once: the figure is `first answer - ready`.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, Sender};
use std::sync::Arc;
use std::time::{Duration, Instant};

use sgp_client::client::{CallError, Client, ClientOptions, ConnectError, WaitError};
use sgp_client::pacing::Pacer;
use sgp_client::solver::LocalSolver;
use sgp_core::{Case, Platform, Sample, Solution, Status};
use sgp_ipc::wait::WaitMode;
use sgp_ipc::wire::SampleIn;

use crate::cpu_wait::{self, RunQueueWait};
use sgp_ipc::wire::SampleOut;

use crate::{poll_until, Daemon, Scope};

/// What to run.
#[derive(Debug, Clone)]
pub struct Config {
    /// How many times the daemon is killed (and restarted).
    pub kills: usize,
    /// One client per entry, waiting for its answers this way.
    pub waits: Vec<WaitMode>,
    /// Requests per second of each client (absolute-deadline loop).
    pub rate_hz: f64,
    /// The answer timeout T of every request.
    pub timeout: Duration,
    /// Answers each client gets from a daemon before that daemon is killed.
    pub settle: u64,
    /// `sgpd` arguments (after `--service`).
    pub daemon_args: Vec<String>,
}

impl Default for Config {
    fn default() -> Self {
        Self {
            kills: 20,
            waits: vec![WaitMode::Spin, WaitMode::Hybrid, WaitMode::Event],
            rate_hz: 1000.0,
            timeout: Duration::from_millis(100),
            settle: 200,
            daemon_args: vec!["--wait".into(), "hybrid".into()],
        }
    }
}

/// One client at one kill.
#[derive(Debug, Clone)]
pub struct Record {
    /// The kill, 1-based.
    pub kill: usize,
    /// The client, 0-based.
    pub client: usize,
    /// Its wait mode.
    pub wait: WaitMode,
    /// Whether the daemon was reported gone at the send (no server left)
    /// rather than after the timeout.
    pub at_send: bool,
    /// Send of the unanswered request minus the kill (ms; negative: sent before).
    pub sent_after_kill_ms: f64,
    /// How long the unanswered request's submit took (ms): the client's
    /// timeout runs from the submit's end.
    pub submit_ms: f64,
    /// Report minus (end of the unanswered request's submit + T) (ms): the
    /// goal is <= 10.
    pub over_deadline_ms: f64,
    /// Of the time from that request's send to the report, how long the
    /// client's thread was runnable but not running (ms, its run-queue
    /// wait: [`crate::cpu_wait`]).
    pub runnable_ms: f64,
    /// The most steal any one CPU had from the kill to the last client's
    /// report (ms): an upper bound of the hypervisor's share.
    pub steal_ms: f64,
    /// Report minus the kill (ms).
    pub report_after_kill_ms: f64,
    /// The restarted daemon's start-up: spawn to its ready line (ms).
    pub restart_ms: f64,
    /// `Client::reconnect` returned, minus the daemon's readiness (ms; it
    /// can be negative: the client may connect before the harness has read
    /// the ready line).
    pub reconnect_after_ready_ms: f64,
    /// First answer after the restart minus the daemon's readiness (ms):
    /// the goal is <= 100.
    pub back_after_ready_ms: f64,
}

impl Record {
    /// The lateness of the report that the machine does not explain (ms):
    /// [`Record::over_deadline_ms`] less the thread's run-queue wait and the
    /// steal bound. A client whose own code waits too long (a sleep past
    /// its deadline, a second timeout) is not on a run queue meanwhile, so
    /// this still shows it.
    pub fn unexplained_ms(&self) -> f64 {
        self.over_deadline_ms - self.runnable_ms - self.steal_ms
    }
}

/// One client over the whole run.
#[derive(Debug, Clone, Default)]
pub struct ClientCounts {
    /// Its wait mode.
    pub wait: Option<WaitMode>,
    /// Requests sent.
    pub sent: u64,
    /// Answers, all equal to the offline solve unless counted in `wrong`.
    pub answered: u64,
    /// Answers that differ from the offline solve (any bit, or the status).
    pub wrong: u64,
    /// Answers from a restarted daemon (after the first kill).
    pub answered_after_restart: u64,
    /// Of those, wrong.
    pub wrong_after_restart: u64,
    /// Reports of a gone daemon.
    pub daemon_gone: u64,
    /// Reconnections.
    pub reconnects: u64,
    /// Timeouts with the daemon alive (an answer lost).
    pub timeouts: u64,
    /// Any other error (the first few, in words).
    pub errors: Vec<String>,
    /// How many other errors there were.
    pub error_count: u64,
}

/// What a run measured.
#[derive(Debug, Clone)]
pub struct Report {
    /// The configuration.
    pub config: Config,
    /// One per kill and client, in that order.
    pub records: Vec<Record>,
    /// Per client.
    pub clients: Vec<ClientCounts>,
    /// The last daemon's stderr (its summary).
    pub daemon_summary: String,
    /// The whole run.
    pub elapsed: Duration,
}

/// What a client thread tells the harness.
enum Event {
    /// The first answer since (re)connecting.
    Up { client: usize, at: Instant },
    /// The daemon is gone: the unanswered request's send (before the
    /// submit), the end of its submit, and the report.
    Gone { client: usize, sent: Instant, submitted: Instant, report: Instant, at_send: bool, runnable_ns: u64 },
    /// `reconnect` returned.
    Reconnected { client: usize, at: Instant },
    /// The client cannot go on.
    Failed { client: usize, why: String },
}

/// One sample with the offline answer.
struct Expected {
    sample: Sample,
    answer: Result<Solution, Status>,
}

fn expected_answers() -> Vec<Expected> {
    let platform = Platform::preset("tsai2000").expect("the built-in platform");
    let mut local = LocalSolver::new(platform, sgp_core::Solver::Substructure);
    Case::all()
        .flat_map(|c| c.samples(201))
        .map(|s| Expected { sample: s, answer: local.solve(&s).map_err(|e| e.status()) })
        .collect()
}

fn bits_equal(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

/// Whether an answer is the offline one, bit for bit (or the same status).
fn same(r: &SampleOut, want: &Result<Solution, Status>) -> bool {
    match want {
        Ok(w) => {
            let got = r.solution();
            r.status == Status::Ok.code()
                && bits_equal(&got.tau, &w.tau)
                && bits_equal(&got.lambda, &w.lambda)
                && bits_equal(&got.d, &w.d)
                && bits_equal(&got.d_dot, &w.d_dot)
                && got.condition.to_bits() == w.condition.to_bits()
        }
        Err(status) => r.status == status.code(),
    }
}

/// `a - b` in milliseconds, signed.
fn ms(a: Instant, b: Instant) -> f64 {
    if a >= b {
        (a - b).as_secs_f64() * 1e3
    } else {
        -(b - a).as_secs_f64() * 1e3
    }
}

struct ClientThread {
    client: usize,
    wait: WaitMode,
    service: String,
    rate_hz: f64,
    timeout: Duration,
    expected: Arc<Vec<Expected>>,
    stop: Arc<AtomicBool>,
    answered: Arc<AtomicU64>,
    events: Sender<Event>,
}

impl ClientThread {
    fn run(self) -> ClientCounts {
        let k = self.client;
        let mut counts = ClientCounts { wait: Some(self.wait), ..ClientCounts::default() };
        let options = ClientOptions {
            wait: self.wait.into(),
            connect_timeout: Duration::from_secs(2),
            tag: Some(0x6b11_0000 + k as u64),
            ..ClientOptions::default()
        };
        let fail = |why: String| {
            let _ = self.events.send(Event::Failed { client: k, why });
        };
        let mut c = match Client::connect(&self.service, options) {
            Ok(c) => c,
            Err(e) => {
                fail(format!("connect: {e}"));
                return counts;
            }
        };
        c.set_strict(true);
        let period = Duration::from_secs_f64(1.0 / self.rate_hz);
        let mut pacer = Pacer::new(period);
        let (mut up_pending, mut restarted) = (true, false);
        let mut next = k * 467;
        // When this client last (re)connected, and the seq of its next request then.
        let mut connected = (Instant::now(), 1u64);
        let mut run_queue = RunQueueWait::of_this_thread();
        while !self.stop.load(Ordering::Relaxed) {
            pacer.wait_next();
            let e = &self.expected[next % self.expected.len()];
            next += 1;
            let waited = run_queue.read();
            let sent = Instant::now();
            counts.sent += 1;
            // `Calls::call` in its two steps, to time the submit apart.
            let mut submitted = sent;
            let answer = c
                .submit_in_place(1, |_, r| r[0] = SampleIn::inverse(&e.sample))
                .map_err(CallError::Submit)
                .and_then(|seq| {
                    submitted = Instant::now();
                    c.wait_for(seq, self.timeout, |h, a| (a[0], h.service_ns)).map_err(CallError::Wait)
                });
            if submitted == sent {
                submitted = Instant::now();
            }
            match answer {
                Ok((out, _)) => {
                    let now = Instant::now();
                    let right = same(&out, &e.answer);
                    counts.answered += 1;
                    counts.wrong += u64::from(!right);
                    if restarted {
                        counts.answered_after_restart += 1;
                        counts.wrong_after_restart += u64::from(!right);
                    }
                    self.answered.fetch_add(1, Ordering::Relaxed);
                    if up_pending {
                        up_pending = false;
                        let _ = self.events.send(Event::Up { client: k, at: now });
                    }
                }
                Err(err) if err.is_daemon_gone() => {
                    let report = Instant::now();
                    let runnable_ns = run_queue.read().saturating_sub(waited);
                    counts.daemon_gone += 1;
                    let at_send = matches!(err, CallError::Submit(_));
                    let _ = self.events.send(Event::Gone { client: k, sent, submitted, report, at_send, runnable_ns });
                    // Wait for a daemon to be back (reconnect polls for one).
                    loop {
                        if self.stop.load(Ordering::Relaxed) {
                            return counts;
                        }
                        match c.reconnect() {
                            Ok(()) => break,
                            Err(ConnectError::NoDaemon { .. }) => {}
                            Err(e) => {
                                fail(format!("reconnect: {e}"));
                                return counts;
                            }
                        }
                    }
                    let _ = self.events.send(Event::Reconnected { client: k, at: Instant::now() });
                    connected = (Instant::now(), counts.sent + 1);
                    counts.reconnects += 1;
                    (up_pending, restarted) = (true, true);
                    // Send at once, then on a fresh schedule (no burst of
                    // the cycles missed while the daemon was away).
                    pacer = Pacer::starting_at(Instant::now(), period);
                }
                Err(CallError::Wait(WaitError::Timeout { seq, .. })) => {
                    counts.timeouts += 1;
                    if counts.errors.len() < 5 {
                        let (at, first) = connected;
                        let when = format!(
                            "request {} after (re)connecting, sent {:.3} ms after it",
                            seq.saturating_sub(first),
                            ms(sent, at)
                        );
                        counts.errors.push(format!("{} client {k}: timeout of seq {seq}, {when}", self.wait));
                    }
                }
                Err(e) => {
                    counts.error_count += 1;
                    if counts.errors.len() < 5 {
                        counts.errors.push(e.to_string());
                    }
                }
            }
        }
        counts
    }
}

/// Runs the kills of `config` against `sgpd` in `scope` (an in-process
/// scope: the clients are threads of this process). `progress` gets a line
/// per kill. Err when a client or the daemon could not go on.
pub fn run(scope: &Scope, config: &Config, mut progress: impl FnMut(&str)) -> Result<Report, String> {
    let started = Instant::now();
    let expected = Arc::new(expected_answers());
    let args: Vec<&str> = config.daemon_args.iter().map(String::as_str).collect();
    let mut daemon: Option<Daemon> = Some(scope.daemon(&args));
    let stop = Arc::new(AtomicBool::new(false));
    let (tx, rx) = mpsc::channel();
    let n = config.waits.len();
    let answered: Vec<Arc<AtomicU64>> = (0..n).map(|_| Arc::new(AtomicU64::new(0))).collect();
    let threads: Vec<_> = config
        .waits
        .iter()
        .enumerate()
        .map(|(k, &wait)| {
            let t = ClientThread {
                client: k,
                wait,
                service: scope.service.clone(),
                rate_hz: config.rate_hz,
                timeout: config.timeout,
                expected: expected.clone(),
                stop: stop.clone(),
                answered: answered[k].clone(),
                events: tx.clone(),
            };
            std::thread::Builder::new().name(format!("client-{k}")).spawn(move || t.run()).expect("a client thread")
        })
        .collect();
    drop(tx);
    let measured = kill_rounds(scope, config, &args, &mut daemon, &rx, &answered, &mut progress);
    // Stop the clients (also after a failure), then the daemon.
    stop.store(true, Ordering::Relaxed);
    let clients: Vec<ClientCounts> = threads.into_iter().map(|t| t.join().unwrap_or_default()).collect();
    let daemon_summary = daemon.map(|d| String::from_utf8_lossy(&d.stop().stderr).into_owned()).unwrap_or_default();
    let records = measured?;
    Ok(Report { config: config.clone(), records, clients, daemon_summary, elapsed: started.elapsed() })
}

/// Waits for one event of `kind` from each of the `n` clients.
fn each_client<T>(
    rx: &Receiver<Event>,
    n: usize,
    within: Duration,
    what: &str,
    mut take: impl FnMut(Event) -> Result<Option<(usize, T)>, String>,
) -> Result<Vec<T>, String> {
    let deadline = Instant::now() + within;
    let mut got: Vec<Option<T>> = (0..n).map(|_| None).collect();
    while got.iter().any(Option::is_none) {
        let left = deadline.saturating_duration_since(Instant::now());
        let event = rx.recv_timeout(left).map_err(|_| {
            let missing: Vec<usize> = (0..n).filter(|&k| got[k].is_none()).collect();
            format!("clients {missing:?}: no {what} within {within:?}")
        })?;
        if let Event::Failed { client, why } = event {
            return Err(format!("client {client}: {why}"));
        }
        if let Some((k, v)) = take(event)? {
            got[k] = Some(v);
        }
    }
    Ok(got.into_iter().flatten().collect())
}

fn unexpected<T>(what: &str) -> Result<T, String> {
    Err(format!("unexpected {what} event"))
}

fn kill_rounds(
    scope: &Scope,
    config: &Config,
    args: &[&str],
    daemon: &mut Option<Daemon>,
    rx: &Receiver<Event>,
    answered: &[Arc<AtomicU64>],
    progress: &mut impl FnMut(&str),
) -> Result<Vec<Record>, String> {
    let n = config.waits.len();
    // Everyone connected and answered.
    each_client(rx, n, Duration::from_secs(20), "first answer", |e| match e {
        Event::Up { client, at } => Ok(Some((client, at))),
        Event::Gone { .. } => unexpected("gone"),
        _ => Ok(None),
    })?;
    // Under load: each client has been answered `settle` times by this daemon.
    let settle = |when: &str| {
        let base: Vec<u64> = answered.iter().map(|a| a.load(Ordering::Relaxed)).collect();
        let loaded = || answered.iter().zip(&base).all(|(a, b)| a.load(Ordering::Relaxed) >= b + config.settle);
        let (_, ok) = poll_until(Duration::from_secs(30), loaded, |ok| *ok);
        if ok {
            Ok(())
        } else {
            Err(format!("{when}: the clients were not answered {} times each", config.settle))
        }
    };
    let mut records = Vec::with_capacity(config.kills * n);
    for kill in 1..=config.kills {
        settle(&format!("before kill {kill}"))?;
        let steal_before = cpu_wait::steal_per_cpu();
        let killed = Instant::now();
        daemon.take().expect("a daemon runs").kill();
        let gone = each_client(rx, n, config.timeout + Duration::from_secs(20), "report of the kill", |e| match e {
            Event::Gone { client, sent, submitted, report, at_send, runnable_ns } => {
                Ok(Some((client, (sent, submitted, report, at_send, runnable_ns))))
            }
            Event::Up { .. } | Event::Reconnected { .. } => unexpected("up or reconnected"),
            Event::Failed { .. } => Ok(None),
        })?;
        let steal_ms = cpu_wait::max_steal_ms(&steal_before, &cpu_wait::steal_per_cpu());
        let spawned = Instant::now();
        let restarted = scope.daemon(args);
        let ready = restarted.ready_at;
        *daemon = Some(restarted);
        let mut reconnected: Vec<Option<Instant>> = vec![None; n];
        let up = each_client(rx, n, Duration::from_secs(20), "answer after the restart", |e| match e {
            Event::Reconnected { client, at } => {
                reconnected[client] = Some(at);
                Ok(None)
            }
            Event::Up { client, at } => Ok(Some((client, at))),
            Event::Gone { .. } => unexpected("gone"),
            Event::Failed { .. } => Ok(None),
        })?;
        for k in 0..n {
            let (sent, submitted, report, at_send, runnable_ns) = gone[k];
            records.push(Record {
                kill,
                client: k,
                wait: config.waits[k],
                at_send,
                sent_after_kill_ms: ms(sent, killed),
                submit_ms: ms(submitted, sent),
                over_deadline_ms: ms(report, submitted + config.timeout),
                runnable_ms: runnable_ns as f64 / 1e6,
                steal_ms,
                report_after_kill_ms: ms(report, killed),
                restart_ms: ms(ready, spawned),
                reconnect_after_ready_ms: reconnected[k].map_or(f64::NAN, |t| ms(t, ready)),
                back_after_ready_ms: ms(up[k], ready),
            });
        }
        let worst = |f: fn(&Record) -> f64| records[records.len() - n..].iter().map(f).fold(f64::MIN, f64::max);
        progress(&format!(
            "kill {kill}/{}: reported gone <= {:.2} ms after send + T, answered again <= {:.2} ms after ready (restart {:.1} ms)",
            config.kills,
            worst(|r| r.over_deadline_ms),
            worst(|r| r.back_after_ready_ms),
            ms(ready, spawned),
        ));
    }
    // The last daemon serves its `settle` answers too.
    settle("after the last restart")?;
    Ok(records)
}

/// Nearest-rank percentile `q` (0..=1) of sorted values.
fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let rank = (q * sorted.len() as f64).ceil().max(1.0) as usize;
    sorted[rank.min(sorted.len()) - 1]
}

/// min, p50, p90, max and an ASCII distribution (linear buckets) of `values`.
pub fn histogram(title: &str, values: &[f64], buckets: usize) -> String {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    let mut out = format!("{title} (ms), n = {}", v.len());
    if v.is_empty() {
        return out + "\n";
    }
    let (lo, hi) = (v[0], v[v.len() - 1]);
    out += &format!(": min {lo:.3}  p50 {:.3}  p90 {:.3}  max {hi:.3}\n", percentile(&v, 0.5), percentile(&v, 0.9));
    let buckets = if hi > lo { buckets.max(1) } else { 1 };
    let width = (hi - lo) / buckets as f64;
    let mut counts = vec![0usize; buckets];
    for x in &v {
        let b = if width > 0.0 { ((x - lo) / width) as usize } else { 0 };
        counts[b.min(buckets - 1)] += 1;
    }
    let most = counts.iter().copied().max().unwrap_or(1).max(1);
    for (b, c) in counts.iter().enumerate() {
        let from = lo + width * b as f64;
        let bar = "#".repeat((c * 50).div_ceil(most));
        out += &format!("  {:>9.3} .. {:>9.3} | {bar:<50} {c}\n", from, from + width);
    }
    out
}

impl Report {
    /// The clients' counts added up.
    pub fn totals(&self) -> ClientCounts {
        let mut t = ClientCounts::default();
        for c in &self.clients {
            t.sent += c.sent;
            t.answered += c.answered;
            t.wrong += c.wrong;
            t.answered_after_restart += c.answered_after_restart;
            t.wrong_after_restart += c.wrong_after_restart;
            t.daemon_gone += c.daemon_gone;
            t.reconnects += c.reconnects;
            t.timeouts += c.timeouts;
            t.error_count += c.error_count;
            t.errors.extend(c.errors.iter().cloned());
        }
        t
    }

    /// The whole report in words: configuration, counts, both histograms.
    pub fn summary(&self) -> String {
        let c = &self.config;
        let t = self.totals();
        let waits: Vec<&str> = c.waits.iter().map(|w| w.name()).collect();
        let mut out = format!(
            "sgpd ({}) SIGKILLed {} times under load: {} clients ({}) at {} Hz each, answer timeout T = {} ms; {:.1} s in all\n",
            c.daemon_args.join(" "),
            c.kills,
            c.waits.len(),
            waits.join(", "),
            c.rate_hz,
            c.timeout.as_millis(),
            self.elapsed.as_secs_f64(),
        );
        out += &format!(
            "answers: {} sent, {} answered, {} wrong; after a restart {} answered, {} wrong (bit for bit against the offline solve); \
             {} reports of a gone daemon, {} reconnects; {} timeouts with the daemon alive, {} other errors\n",
            t.sent,
            t.answered,
            t.wrong,
            t.answered_after_restart,
            t.wrong_after_restart,
            t.daemon_gone,
            t.reconnects,
            t.timeouts,
            t.error_count,
        );
        for e in &t.errors {
            out += &format!("  error: {e}\n");
        }
        let at_send = self.records.iter().filter(|r| r.at_send).count();
        if at_send > 0 {
            out += &format!("({at_send} reports came at the send: no server left)\n");
        }
        let col = |f: fn(&Record) -> f64| self.records.iter().map(f).collect::<Vec<_>>();
        let over = col(|r| r.over_deadline_ms);
        let back = col(|r| r.back_after_ready_ms);
        out += "\n";
        out += &histogram("reported gone: report - (end of the unanswered request's submit + T)", &over, 10);
        out += &goal("<= 10 ms", &over, 10.0);
        out += "\n";
        out += &histogram("answered again: first answer - the restarted daemon's ready line", &back, 10);
        out += &goal("<= 100 ms", &back, 100.0);
        out += "\n";
        let mut also = String::new();
        for (title, v) in [
            ("unanswered request sent, from the kill", col(|r| r.sent_after_kill_ms)),
            ("its submit took", col(|r| r.submit_ms)),
            ("its thread runnable, not running, from send to report", col(|r| r.runnable_ms)),
            ("steal of the busiest CPU, from the kill to the last report", col(|r| r.steal_ms)),
            ("reported gone, less the two above", col(Record::unexplained_ms)),
            ("reported gone, from the kill", col(|r| r.report_after_kill_ms)),
            ("reconnect returned, from ready", col(|r| r.reconnect_after_ready_ms)),
            ("daemon start-up (spawn to ready line)", col(|r| r.restart_ms)),
        ] {
            let mut s: Vec<f64> = v.into_iter().filter(|x| x.is_finite()).collect();
            s.sort_by(f64::total_cmp);
            if let (Some(lo), Some(hi)) = (s.first(), s.last()) {
                also += &format!(
                    "  {title}: min {lo:.3}  p50 {:.3}  p90 {:.3}  max {hi:.3} ms\n",
                    percentile(&s, 0.5),
                    percentile(&s, 0.9)
                );
            }
        }
        out += "also:\n";
        out += &also;
        out += "per wait mode (max report - (send + T), max answered again):\n";
        for w in &c.waits {
            let mine: Vec<&Record> = self.records.iter().filter(|r| r.wait == *w).collect();
            let max = |f: fn(&Record) -> f64| mine.iter().map(|r| f(r)).fold(f64::NAN, f64::max);
            out += &format!("  {w}: {:.3} ms, {:.3} ms\n", max(|r| r.over_deadline_ms), max(|r| r.back_after_ready_ms));
        }
        out
    }

    /// One CSV row per kill and client.
    pub fn csv(&self) -> String {
        let mut out = String::from(
            "kill,client,wait,at_send,sent_after_kill_ms,submit_ms,over_deadline_ms,runnable_ms,steal_ms,report_after_kill_ms,restart_ms,reconnect_after_ready_ms,back_after_ready_ms\n",
        );
        for r in &self.records {
            out += &format!(
                "{},{},{},{},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4}\n",
                r.kill,
                r.client,
                r.wait,
                r.at_send as u8,
                r.sent_after_kill_ms,
                r.submit_ms,
                r.over_deadline_ms,
                r.runnable_ms,
                r.steal_ms,
                r.report_after_kill_ms,
                r.restart_ms,
                r.reconnect_after_ready_ms,
                r.back_after_ready_ms
            );
        }
        out
    }
}

fn goal(what: &str, values: &[f64], limit: f64) -> String {
    let over = values.iter().filter(|v| v.is_nan() || **v > limit).count();
    if over == 0 {
        format!("goal {what}: met ({} of {})\n", values.len(), values.len())
    } else {
        format!("goal {what}: NOT met, {over} of {} above\n", values.len())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_are_nearest_rank() {
        let v: Vec<f64> = (1..=10).map(f64::from).collect();
        assert_eq!(percentile(&v, 0.5), 5.0);
        assert_eq!(percentile(&v, 0.9), 9.0);
        assert_eq!(percentile(&v, 1.0), 10.0);
        assert_eq!(percentile(&v, 0.0), 1.0);
        let h = histogram("x", &v, 3);
        assert!(h.contains("min 1.000  p50 5.000  p90 9.000  max 10.000"), "{h}");
        assert_eq!(h.lines().count(), 4, "{h}");
    }
}
