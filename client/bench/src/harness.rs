//! The measuring loop of one bench client: requests of one kind and window
//! through [`Client::call_in_place`] (written and read in shared memory), timed
//! around the whole call, recorded into preallocated histograms. Nothing in
//! the loop allocates on sgp's side; the loop counts that itself (with the
//! counting allocator of `sgp` installed).
//!
//! Closed loop: a request goes when the previous answer is back; latency =
//! answer - send. Paced: request k is due at start + k / rate; latency =
//! answer - due time (coordinated omission corrected, as wrk2 does: a stall
//! delays the requests behind it, and they are charged for it), and the
//! uncorrected answer - actual send is kept beside it.

use std::sync::atomic::{AtomicU64, Ordering::Relaxed};
use std::time::{Duration, Instant};

use hdrhistogram::Histogram;
use sgp_core::alloc_count::counts;
use sgp_ipc::latency::{new_histogram, record};
use sgp_ipc::wire::{Kind, RequestHeader, SampleIn};

use sgp_client::client::{CallError, Client, WaitError};
use sgp_client::counts::RunCounts;

use super::budget::format_duration;
use super::series::{monotonic_ns, Series};
use sgp_client::pacing::Pacer;
use sgp_client::pacing::Pacing;

/// Which server a request goes to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Target {
    /// sgpd.
    Daemon,
    /// sgpd while its metrics endpoint is scraped (`--scrape`): a second
    /// connection to the same daemon.
    Scraped,
    /// The bare iceoryx2 echo server.
    Raw,
}

impl Target {
    /// Every target, in report (and block) order.
    pub const ALL: [Target; 3] = [Target::Daemon, Target::Scraped, Target::Raw];

    /// `daemon`, `scraped` or `raw`.
    pub fn name(self) -> &'static str {
        match self {
            Target::Daemon => "daemon",
            Target::Scraped => "scraped",
            Target::Raw => "raw",
        }
    }

    /// Served by sgpd solving (not the echo server): the daemon, scraped or not.
    pub fn is_daemon(self) -> bool {
        self != Target::Raw
    }

    /// The target called `name`.
    pub fn from_name(name: &str) -> Option<Target> {
        Self::ALL.into_iter().find(|t| t.name() == name)
    }
}

/// How much one block runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Amount {
    /// This many measured requests.
    Requests(u64),
    /// For this long.
    Time(Duration),
}

impl Amount {
    /// In words, for the report and the plot's title: "N requests" or the duration.
    pub fn words(self) -> String {
        match self {
            Amount::Requests(k) => format!("{k} requests"),
            Amount::Time(d) => format_duration(d),
        }
    }
}

/// A run's pacing in words: "closed loop", or its rate with `per` after it
/// (" per client").
pub fn pacing_words(pacing: &Pacing, per: &str) -> String {
    match pacing {
        Pacing::ClosedLoop => "closed loop".to_string(),
        Pacing::Rate { hz, .. } => format!("{hz} Hz{per}"),
    }
}

/// What one client counted for one target: the [`RunCounts`] every run
/// of sgp counts, and what only the bench measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Counts {
    /// Samples sent, answered by status, lost, mis-routed (a request's every
    /// sample; an answer of another kind than asked is mis-routed too); late
    /// answers (later than the period, or `--deadline`) and late starts
    /// (paced: more than a tenth of the period after their due time) count
    /// requests.
    pub run: RunCounts,
    /// Requests (windows) sent.
    pub requests: u64,
    /// Paced: the largest start lag (actual send - due time, ns).
    pub max_start_lag_ns: u64,
    /// Time spent in measured blocks (ns).
    pub busy_ns: u64,
    /// Heap allocations of sgp's own in the measured loop.
    pub allocs_ours: u64,
    /// Heap allocations inside iceoryx2 in the measured loop.
    pub allocs_theirs: u64,
}

impl Counts {
    /// The bench's own fields and values, in a fixed order (after the run's
    /// counts in the text form of results).
    pub fn extra_fields(&self) -> [(&'static str, u64); 5] {
        [
            ("requests", self.requests),
            ("max_start_lag_ns", self.max_start_lag_ns),
            ("busy_ns", self.busy_ns),
            ("allocs_ours", self.allocs_ours),
            ("allocs_theirs", self.allocs_theirs),
        ]
    }

    /// Sets the bench's own field `name`; false when there is none.
    pub fn set_extra(&mut self, name: &str, v: u64) -> bool {
        let slot = match name {
            "requests" => &mut self.requests,
            "max_start_lag_ns" => &mut self.max_start_lag_ns,
            "busy_ns" => &mut self.busy_ns,
            "allocs_ours" => &mut self.allocs_ours,
            "allocs_theirs" => &mut self.allocs_theirs,
            _ => return false,
        };
        *slot = v;
        true
    }

    /// Adds another client's counts (the max lag is the larger).
    pub fn add(&mut self, o: &Counts) {
        self.run.add(&o.run);
        self.requests += o.requests;
        self.max_start_lag_ns = self.max_start_lag_ns.max(o.max_start_lag_ns);
        self.busy_ns += o.busy_ns;
        self.allocs_ours += o.allocs_ours;
        self.allocs_theirs += o.allocs_theirs;
    }

    /// Answered samples per second of measured time.
    pub fn rate(&self) -> f64 {
        self.per_second(self.run.answered)
    }

    /// Requests (windows) sent per second of measured time.
    pub fn request_rate(&self) -> f64 {
        self.per_second(self.requests)
    }

    fn per_second(&self, n: u64) -> f64 {
        if self.busy_ns == 0 {
            0.0
        } else {
            n as f64 / (self.busy_ns as f64 * 1e-9)
        }
    }
}

/// Everything one client measured against one target. All memory is
/// allocated by [`Recorder::new`].
#[derive(Debug, Clone)]
pub struct Recorder {
    /// Round trip as the client sees it (ns): from the due time when paced.
    pub rtt: Histogram<u64>,
    /// Round trip from the actual send (ns); the same as `rtt` in closed loop.
    pub rtt_uncorrected: Histogram<u64>,
    /// The daemon's service time, carried in each response (ns).
    pub service: Histogram<u64>,
    /// Round trip from the actual send minus the service time (ns).
    pub ipc: Histogram<u64>,
    /// `rtt` over time.
    pub series: Series,
    /// The counts.
    pub counts: Counts,
}

impl Recorder {
    /// An empty recorder; its time series starts at `origin_ns` (monotonic).
    pub fn new(origin_ns: u64) -> Self {
        Self {
            rtt: new_histogram(),
            rtt_uncorrected: new_histogram(),
            service: new_histogram(),
            ipc: new_histogram(),
            series: Series::new(origin_ns),
            counts: Counts::default(),
        }
    }

    /// Adds another client's recorder (merging, off the hot path).
    pub fn add(&mut self, o: &Recorder) {
        for (a, b) in [
            (&mut self.rtt, &o.rtt),
            (&mut self.rtt_uncorrected, &o.rtt_uncorrected),
            (&mut self.service, &o.service),
            (&mut self.ipc, &o.ipc),
        ] {
            // Same bounds on both sides: adding cannot fail.
            let _ = a.add(b);
        }
        self.series.merge(&o.series);
        self.counts.add(&o.counts);
    }
}

/// The settings of the loop.
#[derive(Debug, Clone, Copy)]
pub struct LoopConfig {
    /// Closed loop or a rate.
    pub pacing: Pacing,
    /// An answer later than this (after its due time) is a deadline miss.
    pub deadline: Option<Duration>,
    /// Give up on one answer after this long (counted as lost).
    pub timeout: Duration,
    /// Unmeasured closed-loop requests at the start of every block.
    pub warmup: u64,
    /// Paced: this client's schedule starts this much later (spreads clients over the period).
    pub phase: Duration,
    /// What the requests ask.
    pub kind: Kind,
    /// Samples per request (1 to `WINDOW`).
    pub window: usize,
}

/// A request that could not be carried out at all (the run stops).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{target}: {error}")]
pub struct Fatal {
    /// `daemon` or `raw`.
    pub target: &'static str,
    /// Why.
    pub error: CallError,
}

/// The measuring loop's state: the request samples it sends and the clock mapping.
#[derive(Debug)]
pub struct Harness {
    config: LoopConfig,
    inputs: Vec<SampleIn>,
    cursor: usize,
    /// `Instant` and monotonic ns of one moment (Instant is CLOCK_MONOTONIC, opaque).
    clock: (Instant, u64),
    /// Requests completed, for the progress display.
    done: std::sync::Arc<AtomicU64>,
}

impl Harness {
    /// A loop sending `inputs` in turn, `config.window` at a time (an empty
    /// list sends zeros: the platform at rest at the origin for inverse).
    pub fn new(config: LoopConfig, inputs: Vec<SampleIn>, done: std::sync::Arc<AtomicU64>) -> Self {
        let inputs = if inputs.is_empty() { vec![SampleIn::default()] } else { inputs };
        Self { config, inputs, cursor: 0, clock: (Instant::now(), monotonic_ns()), done }
    }

    /// Writes the next request: its kind, and the next samples in turn.
    /// Cue: a window never wraps (the stream's t must go on by one step),
    /// and the request that starts the inputs again resets the client's
    /// cueing state (`CUE_RESET`).
    #[inline]
    fn fill(inputs: &[SampleIn], cursor: &mut usize, kind: Kind, h: &mut RequestHeader, out: &mut [SampleIn]) {
        h.kind = kind.code();
        if kind == Kind::Cue {
            if *cursor + out.len() > inputs.len() {
                *cursor = 0;
            }
            if *cursor == 0 {
                h.flags |= sgp_ipc::wire::flags::CUE_RESET;
            }
        }
        for o in out {
            *o = inputs[*cursor];
            *cursor = if *cursor + 1 == inputs.len() { 0 } else { *cursor + 1 };
        }
    }

    /// One unmeasured request.
    fn warm(&mut self, client: &mut Client, target: Target) -> Result<(), Fatal> {
        let LoopConfig { kind, window, timeout, .. } = self.config;
        let (inputs, cursor) = (&self.inputs, &mut self.cursor);
        match client.call_in_place(window, |h, r| Self::fill(inputs, cursor, kind, h, r), timeout, |_, _| ()) {
            Ok(()) | Err(CallError::Wait(WaitError::Timeout { .. } | WaitError::Mismatch { .. })) => Ok(()),
            Err(error) => Err(Fatal { target: target.name(), error }),
        }
    }

    /// Runs one block against `client`, recording into `rec`.
    pub fn run_block(
        &mut self,
        client: &mut Client,
        target: Target,
        rec: &mut Recorder,
        amount: Amount,
    ) -> Result<(), Fatal> {
        for _ in 0..self.config.warmup {
            self.warm(client, target)?;
        }
        let c = self.config;
        let timeout = c.timeout;
        let deadline_ns = c.deadline.map_or(u64::MAX, |d| d.as_nanos() as u64);
        let (clock_instant, clock_ns) = self.clock;
        let start = Instant::now();
        let mut schedule = c.pacing.period().map(|p| Pacer::starting_at(start + p + c.phase, p));
        let first = schedule.as_ref().map_or(start, Pacer::next_due);
        let end = match amount {
            Amount::Time(d) => Some(first + d),
            Amount::Requests(_) => None,
        };
        let limit = match amount {
            Amount::Requests(n) => n,
            Amount::Time(_) => u64::MAX,
        };
        let before = counts();
        let mut last = first;
        let mut k = 0u64;
        while k < limit {
            let (due, late) = match &mut schedule {
                Some(s) => {
                    if end.is_some_and(|e| s.next_due() >= e) {
                        break;
                    }
                    s.wait_next()
                }
                None => {
                    if end.is_some_and(|e| last >= e) {
                        break;
                    }
                    (Instant::now(), false)
                }
            };
            let sent = if schedule.is_some() { Instant::now() } else { due };
            let (inputs, cursor, run) = (&self.inputs, &mut self.cursor, &mut rec.counts.run);
            let result = client.call_in_place(
                c.window,
                |h, r| Self::fill(inputs, cursor, c.kind, h, r),
                timeout,
                |h, a| {
                    // An answer of another kind than asked is not this request's.
                    if h.kind != c.kind.code() {
                        run.answered += a.len() as u64;
                        run.misrouted += a.len() as u64;
                    } else {
                        for s in a {
                            run.answer(s.status);
                        }
                    }
                    h.service_ns
                },
            );
            let answered = Instant::now();
            last = answered;
            k += 1;
            let w = c.window as u64;
            let n = &mut rec.counts;
            n.requests += 1;
            n.run.sent += w;
            if schedule.is_some() {
                let lag = sent.saturating_duration_since(due).as_nanos() as u64;
                n.max_start_lag_ns = n.max_start_lag_ns.max(lag);
                n.run.late_starts += late as u64;
            }
            match result {
                Ok(service_ns) => {
                    let rtt = answered.saturating_duration_since(due).as_nanos() as u64;
                    let actual = answered.saturating_duration_since(sent).as_nanos() as u64;
                    n.run.late_responses += (rtt > deadline_ns) as u64;
                    record(&mut rec.rtt, rtt);
                    record(&mut rec.rtt_uncorrected, actual);
                    record(&mut rec.service, service_ns);
                    record(&mut rec.ipc, actual.saturating_sub(service_ns));
                    let t = clock_ns + answered.saturating_duration_since(clock_instant).as_nanos() as u64;
                    rec.series.record(t, rtt);
                }
                Err(CallError::Wait(WaitError::Timeout { .. })) => {
                    n.run.lost += w;
                    n.run.late_responses += 1;
                }
                Err(CallError::Wait(WaitError::Mismatch { .. })) => n.run.misrouted += w,
                Err(error) => return Err(Fatal { target: target.name(), error }),
            }
            self.done.store(self.done.load(Relaxed) + 1, Relaxed);
        }
        let allocs = counts() - before;
        let n = &mut rec.counts;
        n.busy_ns += last.saturating_duration_since(first).as_nanos() as u64;
        n.allocs_ours += allocs.ours;
        n.allocs_theirs += allocs.theirs;
        Ok(())
    }
}
