//! What the daemon counts, and the housekeeping thread that turns it into
//! summaries and live statistics without touching the request path.
//!
//! The request thread only bumps relaxed atomic counters and pushes one
//! [`Record`] per answered request (its client, kind, statuses, service
//! time) into a preallocated wait-free ring ([`rtrb`]). The housekeeping
//! thread drains the ring into the HdrHistogram and the per-client table
//! ([`crate::live`]), publishes the live statistics every `--stats-period`
//! (`N/stats`, and the snapshot `--metrics` serves), logs the summary every
//! `--stats-every`, and cleans up the resources of dead client processes
//! (iceoryx2's cleanup allocates thousands of objects: never on the
//! request thread).

use std::fmt;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use hdrhistogram::Histogram;
use sgp_core::alloc_count::{counts, AllocCounts};
use sgp_core::limits::LimitKind;
use sgp_core::Status;
use sgp_ipc::latency::{new_histogram, record, Percentiles};
use sgp_ipc::stats_wire::{kind_slot, KIND_SLOTS, LIMIT_SLOTS};
use sgp_ipc::wire::Kind;

use sgp_ipc::state::StateMap;

use crate::live::{Live, LiveSettings};

/// Number of status codes.
pub const STATUSES: usize = Status::ALL.len();
/// Records the ring holds between two drains (10 ms apart).
pub const RING_CAPACITY: usize = 1 << 15;
/// Request kinds counted apart: every [`Kind`], then "unknown" (a code that
/// is none, answered `bad_request`).
pub const KINDS: usize = Kind::ALL.len() + 1;
/// How often the housekeeping thread drains the ring.
pub const DRAIN_EVERY: Duration = Duration::from_millis(10);
/// How often it cleans up after dead client processes.
pub const CLEANUP_EVERY: Duration = Duration::from_secs(1);
/// How soon it cleans up again after the request thread saw a receive error.
pub const URGENT_CLEANUP_EVERY: Duration = Duration::from_millis(20);

/// Counters shared between the request thread (writer) and the
/// housekeeping thread (reader). Relaxed atomics: no locks. These are
/// exact; the ring's records (per client, service times) may be dropped
/// when it is full (counted).
#[derive(Debug, Default)]
pub struct Counters {
    /// Samples answered, by status code.
    pub by_status: [AtomicU64; STATUSES],
    /// Requests (windows of samples) answered.
    pub requests: AtomicU64,
    /// Requests answered, by kind ([`KINDS`]: code order, unknown last).
    pub by_kind: [AtomicU64; KINDS],
    /// Samples answered, by kind slot ([`kind_slot`]).
    pub samples_by_kind: [AtomicU64; KIND_SLOTS],
    /// Samples answered with a design limit broken, by the limit's bit position.
    pub by_limit: [AtomicU64; LIMIT_SLOTS],
    /// Records that found the ring full (in the counts, not in the
    /// histogram nor the client table).
    pub dropped_times: AtomicU64,
    /// Requests taken but not answered because iceoryx2 refused the response
    /// loan or send (the client vanished mid-request).
    pub unanswered: AtomicU64,
    /// iceoryx2 receive errors (for instance a client connection that failed).
    pub receive_errors: AtomicU64,
    /// Wake-ups sent to clients that failed (the listener is gone).
    pub notify_failures: AtomicU64,
    /// Wake-ups sent to clients (blocked on their listener, or without a
    /// slot in the state page).
    pub notifies: AtomicU64,
    /// Times the request loop blocked on its listener (a wait of at most
    /// `WAIT_SLICE`).
    pub blocking_waits: AtomicU64,
    /// Polls that found requests right after a blocking wait that ended by
    /// its time slice, no wake-up received nor pending by then: requests
    /// that waited for the slice (a lost or missing wake-up; or one sent in
    /// the instant the slice ended, its notify not yet come).
    pub slice_expired_on_work: AtomicU64,
}

impl Counters {
    /// Samples answered.
    pub fn answered(&self) -> u64 {
        self.by_status.iter().map(|c| c.load(Ordering::Relaxed)).sum()
    }

    fn snapshot(&self) -> [u64; STATUSES] {
        std::array::from_fn(|i| self.by_status[i].load(Ordering::Relaxed))
    }
}

/// One answered request, as the request thread hands it to housekeeping.
#[derive(Debug, Clone, Copy, Default)]
pub struct Record {
    /// The client port's iceoryx2 id.
    pub client: u128,
    /// Service time (ns).
    pub service_ns: u64,
    /// The request thread's heap allocations since the loop started.
    pub allocations: AllocCounts,
    /// The request's kind code (as sent).
    pub kind: u32,
    /// Samples answered.
    pub samples: u32,
    /// Samples with a design limit broken.
    pub warnings: u32,
    /// The request asked for a wake-up (the client blocks on a listener).
    pub blocks: bool,
    /// Samples per status code (a window holds at most 64).
    pub statuses: [u8; STATUSES],
}

/// The request thread's side: counters and the ring's producer.
#[derive(Debug)]
pub struct Recorder {
    counters: Arc<Counters>,
    ring: rtrb::Producer<Record>,
    alloc_base: AllocCounts,
}

impl Recorder {
    /// Marks the start of the request loop: the records' allocation counts
    /// are this thread's from now on. Call on the request thread.
    pub fn loop_starts(&mut self) {
        self.alloc_base = counts();
    }

    /// Records one answered request of `client`: its kind code, whether it
    /// asked for a wake-up, its samples' (status, warnings) and its service
    /// time (ns). Wait-free, allocation-free.
    #[inline]
    pub fn answered(
        &mut self,
        client: u128,
        kind: u32,
        blocks: bool,
        outs: impl Iterator<Item = (u32, u32)>,
        service_ns: u64,
    ) {
        let k = Kind::from_code(kind).map_or(KINDS - 1, |k| k.code() as usize - 1);
        self.counters.by_kind[k].fetch_add(1, Ordering::Relaxed);
        let mut rec = Record { client, service_ns, kind, blocks, ..Record::default() };
        for (status, warnings) in outs {
            rec.samples += 1;
            if let Some(c) = self.counters.by_status.get(status as usize) {
                c.fetch_add(1, Ordering::Relaxed);
                rec.statuses[status as usize] = rec.statuses[status as usize].saturating_add(1);
            }
            if warnings != 0 {
                rec.warnings += 1;
                for l in LimitKind::ALL {
                    if warnings & l.bit() != 0 {
                        let slot = l.bit().trailing_zeros() as usize;
                        if let Some(c) = self.counters.by_limit.get(slot) {
                            c.fetch_add(1, Ordering::Relaxed);
                        }
                    }
                }
            }
        }
        self.counters.samples_by_kind[kind_slot(kind)].fetch_add(u64::from(rec.samples), Ordering::Relaxed);
        self.counters.requests.fetch_add(1, Ordering::Relaxed);
        rec.allocations = counts() - self.alloc_base;
        if self.ring.push(rec).is_err() {
            self.counters.dropped_times.fetch_add(1, Ordering::Relaxed);
        }
    }

    /// The shared counters.
    pub fn counters(&self) -> &Counters {
        &self.counters
    }
}

/// The daemon's summary: counts, service-time percentiles, allocations.
/// Its JSON form (`sgpd --stats-json`) has these fields, `by_status` as an
/// object from status name to count (of samples), `by_kind` as an object
/// from kind name (`inverse`, `forward`, `fk`, `unknown`) to count (of
/// requests), `uptime` as `uptime_s`
/// (seconds), and `samples` (answered, all statuses).
#[derive(Debug, Clone, serde::Serialize)]
pub struct Summary {
    /// The service name.
    pub service: String,
    /// Samples answered, by status code.
    #[serde(serialize_with = "status_names")]
    pub by_status: [u64; STATUSES],
    /// Requests answered (each a window of one or more samples).
    pub requests: u64,
    /// Requests answered, by kind (code order, unknown last).
    #[serde(serialize_with = "kind_names")]
    pub by_kind: [u64; KINDS],
    /// Service-time percentiles (ns).
    pub service_time: Percentiles,
    /// Service times not recorded (ring full).
    pub dropped_times: u64,
    /// Requests taken but not answered (client gone mid-request).
    pub unanswered: u64,
    /// iceoryx2 receive errors.
    pub receive_errors: u64,
    /// Failed wake-ups.
    pub notify_failures: u64,
    /// Wake-ups sent to clients.
    pub notifies: u64,
    /// Times the request loop blocked.
    pub blocking_waits: u64,
    /// Requests found right after a blocking wait that ended by its time
    /// slice (see [`Counters::slice_expired_on_work`]).
    pub slice_expired_on_work: u64,
    /// Heap allocations on the request thread during the request loop
    /// (sgp's own apart from iceoryx2's); None while the loop runs.
    pub allocations: Option<AllocCounts>,
    /// Wall time the loop ran.
    #[serde(rename = "uptime_s", serialize_with = "seconds")]
    pub uptime: Duration,
}

fn status_names<S: serde::Serializer>(v: &[u64; STATUSES], s: S) -> Result<S::Ok, S::Error> {
    use serde::ser::SerializeMap;
    let mut m = s.serialize_map(Some(STATUSES))?;
    for st in Status::ALL {
        m.serialize_entry(st.name(), &v[st.code() as usize])?;
    }
    m.end()
}

fn kind_names<S: serde::Serializer>(v: &[u64; KINDS], s: S) -> Result<S::Ok, S::Error> {
    use serde::ser::SerializeMap;
    let mut m = s.serialize_map(Some(KINDS))?;
    for (i, n) in v.iter().enumerate() {
        m.serialize_entry(Kind::ALL.get(i).map_or("unknown", |k| k.name()), n)?;
    }
    m.end()
}

fn seconds<S: serde::Serializer>(d: &Duration, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_f64(d.as_secs_f64())
}

impl Summary {
    fn new(service: &str, counters: &Counters, hist: &Histogram<u64>, uptime: Duration) -> Self {
        Self {
            service: service.to_string(),
            by_status: counters.snapshot(),
            requests: counters.requests.load(Ordering::Relaxed),
            by_kind: std::array::from_fn(|i| counters.by_kind[i].load(Ordering::Relaxed)),
            service_time: Percentiles::of(hist),
            dropped_times: counters.dropped_times.load(Ordering::Relaxed),
            unanswered: counters.unanswered.load(Ordering::Relaxed),
            receive_errors: counters.receive_errors.load(Ordering::Relaxed),
            notify_failures: counters.notify_failures.load(Ordering::Relaxed),
            notifies: counters.notifies.load(Ordering::Relaxed),
            blocking_waits: counters.blocking_waits.load(Ordering::Relaxed),
            slice_expired_on_work: counters.slice_expired_on_work.load(Ordering::Relaxed),
            allocations: None,
            uptime,
        }
    }

    /// Samples answered.
    pub fn samples(&self) -> u64 {
        self.by_status.iter().sum()
    }

    /// The JSON form (one object; `samples` added), for `--stats-json`.
    pub fn to_json(&self) -> String {
        let mut v = serde_json::to_value(self).unwrap_or_default();
        if let Some(m) = v.as_object_mut() {
            m.insert("samples".into(), self.samples().into());
        }
        v.to_string()
    }
}

impl fmt::Display for Summary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let total = self.samples();
        let ok = self.by_status[0];
        write!(
            f,
            "{}: {} requests, {total} samples in {:.1} s ({ok} ok, {} failed",
            self.service,
            self.requests,
            self.uptime.as_secs_f64(),
            total - ok
        )?;
        for (code, n) in self.by_status.iter().enumerate().skip(1).filter(|(_, n)| **n > 0) {
            let name = Status::from_code(code as u32).map_or("unknown", |s| s.name());
            write!(f, "; {name} {n}")?;
        }
        writeln!(f, ")")?;
        write!(f, "requests by kind:")?;
        for (i, n) in self.by_kind.iter().enumerate() {
            write!(f, "{} {} {n}", if i == 0 { "" } else { "," }, Kind::ALL.get(i).map_or("unknown", |k| k.name()))?;
        }
        writeln!(f)?;
        match self.requests {
            0 => writeln!(f, "service time: no requests")?,
            _ => writeln!(f, "service time: {}", self.service_time)?,
        }
        writeln!(
            f,
            "wake-ups: {} sent to blocked clients, {} blocking waits of the loop",
            self.notifies, self.blocking_waits
        )?;
        if self.slice_expired_on_work > 0 {
            writeln!(
                f,
                "{} times requests were found after a wait that ended by its {} ms slice, not woken",
                self.slice_expired_on_work,
                sgp_ipc::wait::WAIT_SLICE.as_millis()
            )?;
        }
        if self.unanswered + self.receive_errors + self.notify_failures + self.dropped_times > 0 {
            writeln!(
                f,
                "unanswered {} (client gone), receive errors {}, failed wake-ups {}, unrecorded times {}",
                self.unanswered, self.receive_errors, self.notify_failures, self.dropped_times
            )?;
        }
        if let Some(a) = self.allocations {
            let per = |n: u64| if self.requests > 0 { n as f64 / self.requests as f64 } else { 0.0 };
            writeln!(
                f,
                "heap allocations in the request loop: sgp {} ({:.2} per request), iceoryx2 {} ({:.2} per request)",
                a.ours,
                per(a.ours),
                a.theirs,
                per(a.theirs)
            )?;
        }
        Ok(())
    }
}

/// The housekeeping thread.
#[derive(Debug)]
pub struct Housekeeping {
    stop: Arc<AtomicBool>,
    handle: JoinHandle<Histogram<u64>>,
}

/// What the housekeeping thread is told at start.
#[derive(Debug)]
pub struct HousekeepingSettings {
    /// The service name.
    pub service: String,
    /// Log the summary this often.
    pub stats_every: Option<Duration>,
    /// Keep the thread off this CPU (the request thread's).
    pub avoid_cpu: Option<usize>,
    /// The live statistics' settings.
    pub live: LiveSettings,
    /// The state page, mapped for the clients' round trips before the
    /// daemon says it is ready (so that its shared memory does not grow
    /// after), or None (then mapped at the first period).
    pub state_page: Option<StateMap>,
}

/// Creates the recorder for the request thread and starts the housekeeping
/// thread.
pub fn start(settings: HousekeepingSettings) -> std::io::Result<(Recorder, Housekeeping)> {
    let counters = Arc::new(Counters::default());
    let (producer, mut consumer) = rtrb::RingBuffer::<Record>::new(RING_CAPACITY);
    let stop = Arc::new(AtomicBool::new(false));
    let (c, s) = (counters.clone(), stop.clone());
    let handle = std::thread::Builder::new().name("sgpd-housekeeping".into()).spawn(move || {
        let HousekeepingSettings { service: name, stats_every, avoid_cpu, live, state_page } = settings;
        if let Some(cpu) = avoid_cpu {
            if let Err(e) = sgp_ipc::realtime::avoid_cpu(cpu) {
                tracing::warn!("housekeeping thread: could not set {}: {}", e.what, e.why);
            }
        }
        let node = match sgp_ipc::service::node(&format!("sgpd-housekeeping.{}", std::process::id())) {
            Ok(n) => Some(n),
            Err(e) => {
                tracing::warn!(
                    "housekeeping thread: no iceoryx2 node, dead clients are cleaned only by new clients and no live statistics are published: {e}"
                );
                None
            }
        };
        let mut live = Live::new(node.as_ref(), &name, live, state_page);
        let mut hist = new_histogram();
        let started = Instant::now();
        let (mut last_stats, mut last_cleanup) = (Instant::now(), Instant::now());
        // A receive error means iceoryx2 could not connect to some client
        // (most often one that died while connecting): every receive fails
        // until its resources are cleaned, so clean at once, not in a second.
        let mut errors_seen = 0;
        // Nodes that cannot be cleaned stay; report a change, not every second.
        let mut last_failed = 0;
        loop {
            let stopping = s.load(Ordering::SeqCst);
            let now = Instant::now();
            while let Ok(rec) = consumer.pop() {
                record(&mut hist, rec.service_ns);
                live.record(&rec, now);
            }
            if stopping {
                return hist;
            }
            live.tick(&c, &hist, started);
            if let Some(every) = stats_every {
                if last_stats.elapsed() >= every {
                    last_stats = Instant::now();
                    let summary = Summary::new(&name, &c, &hist, started.elapsed());
                    tracing::info!("{}", summary.to_string().trim_end().replace('\n', "; "));
                }
            }
            if let Some(node) = &node {
                let errors = c.receive_errors.load(Ordering::Relaxed);
                let urgent = errors != errors_seen && last_cleanup.elapsed() >= URGENT_CLEANUP_EVERY;
                if urgent {
                    errors_seen = errors;
                }
                if urgent || last_cleanup.elapsed() >= CLEANUP_EVERY {
                    last_cleanup = Instant::now();
                    let state = node.try_cleanup_dead_nodes();
                    if state.cleanups > 0 || state.failed_cleanups != last_failed {
                        last_failed = state.failed_cleanups;
                        tracing::info!(
                            "cleaned up after {} dead processes ({} could not be cleaned)",
                            state.cleanups,
                            state.failed_cleanups
                        );
                    }
                }
            }
            std::thread::sleep(DRAIN_EVERY);
        }
    })?;
    Ok((Recorder { counters, ring: producer, alloc_base: counts() }, Housekeeping { stop, handle }))
}

impl Housekeeping {
    /// Stops the thread; returns the service-time histogram and the summary
    /// of the whole run.
    pub fn finish(self, recorder: &Recorder, service: &str, uptime: Duration) -> (Histogram<u64>, Summary) {
        self.stop.store(true, Ordering::SeqCst);
        let hist = self.handle.join().unwrap_or_else(|_| new_histogram());
        let summary = Summary::new(service, recorder.counters(), &hist, uptime);
        (hist, summary)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn summary(requests: u64) -> Summary {
        let counters = Counters::default();
        counters.by_status[0].store(requests, Ordering::Relaxed);
        counters.by_status[1].store(requests / 10, Ordering::Relaxed);
        // Windows of 11 samples on average.
        counters.requests.store(requests / 10, Ordering::Relaxed);
        counters.receive_errors.store(2, Ordering::Relaxed);
        counters.slice_expired_on_work.store(3, Ordering::Relaxed);
        let mut hist = new_histogram();
        for k in 0..requests {
            record(&mut hist, 1000 + k);
        }
        let mut s = Summary::new("s/x", &counters, &hist, Duration::from_millis(1500));
        s.allocations = Some(AllocCounts { ours: 0, theirs: 24 });
        s
    }

    #[test]
    fn the_json_summary_has_every_figure() {
        let s = summary(100);
        let j: serde_json::Value = serde_json::from_str(&s.to_json()).unwrap();
        assert_eq!(j["service"], "s/x");
        assert_eq!((j["samples"].as_u64(), j["by_status"]["ok"].as_u64()), (Some(110), Some(100)));
        assert_eq!(j["requests"].as_u64(), Some(10));
        assert_eq!(j["by_status"]["non_finite_input"].as_u64(), Some(10));
        assert_eq!(j["service_time"]["count"].as_u64(), Some(100));
        assert!(j["service_time"]["p50"].as_u64().is_some_and(|p| (1000..1100).contains(&p)), "{j}");
        assert_eq!((j["receive_errors"].as_u64(), j["unanswered"].as_u64()), (Some(2), Some(0)));
        assert_eq!(j["notify_failures"].as_u64(), Some(0));
        assert_eq!((j["notifies"].as_u64(), j["blocking_waits"].as_u64()), (Some(0), Some(0)));
        assert_eq!(j["slice_expired_on_work"].as_u64(), Some(3));
        assert_eq!((j["allocations"]["ours"].as_u64(), j["allocations"]["theirs"].as_u64()), (Some(0), Some(24)));
        assert_eq!(j["uptime_s"].as_f64(), Some(1.5));
    }

    /// One answered window through the recorder: the counters by status,
    /// kind and broken limit (a sample breaking two counts under each), and
    /// the record the housekeeping thread gets (samples with a warning).
    #[test]
    fn an_answered_window_is_counted_by_status_kind_and_broken_limit() {
        let (ring, mut consumer) = rtrb::RingBuffer::<Record>::new(4);
        let mut r = Recorder { counters: Arc::new(Counters::default()), ring, alloc_base: counts() };
        let (force, speed, collision) = (LimitKind::Force.bit(), LimitKind::Speed.bit(), LimitKind::Collision.bit());
        let outs = [(0, 0), (0, force | collision), (Status::NonFiniteInput.code(), 0), (0, speed), (0, collision)];
        r.answered(7, Kind::Cue.code(), true, outs.into_iter(), 1_234);
        let c = r.counters();
        let load = |a: &AtomicU64| a.load(Ordering::Relaxed);
        let slot = |l: LimitKind| l.bit().trailing_zeros() as usize;
        let by_limit: Vec<u64> = c.by_limit.iter().map(load).collect();
        let mut want = vec![0; LIMIT_SLOTS];
        (want[slot(LimitKind::Force)], want[slot(LimitKind::Speed)], want[slot(LimitKind::Collision)]) = (1, 1, 2);
        assert_eq!(by_limit, want);
        assert_eq!((load(&c.by_status[0]), load(&c.by_status[1]), load(&c.requests)), (4, 1, 1));
        assert_eq!(load(&c.by_kind[Kind::Cue.code() as usize - 1]), 1);
        assert_eq!(load(&c.samples_by_kind[kind_slot(Kind::Cue.code())]), 5);
        let rec = consumer.pop().unwrap();
        assert_eq!((rec.client, rec.service_ns, rec.kind, rec.blocks), (7, 1_234, Kind::Cue.code(), true));
        assert_eq!((rec.samples, rec.warnings, rec.statuses[0], rec.statuses[1]), (5, 3, 4, 1));
        assert!(consumer.pop().is_err());
    }

    #[test]
    fn no_request_at_all_says_so() {
        let text = summary(0).to_string();
        assert!(text.contains("service time: no requests"), "{text}");
        assert!(!text.contains("n = 0"), "{text}");
        let text = summary(50).to_string();
        assert!(text.contains("service time: p50"), "{text}");
        assert!(text.contains("s/x: 5 requests, 55 samples in 1.5 s"), "{text}");
        assert!(text.contains("3 times requests were found after a wait that ended by its 20 ms slice"), "{text}");
    }
}
