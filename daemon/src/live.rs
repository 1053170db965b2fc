//! The live statistics: what the housekeeping thread makes of the request
//! thread's records every `--stats-period`, published on `N/stats`
//! ([`sgp_ipc::stats_wire`]) and handed to the `--metrics` endpoint as a
//! [`Snapshot`].
//!
//! Runs on the housekeeping thread only. The per-client table holds at
//! most `--max-clients` entries, preallocated: a client is added when its
//! port appears in the service's client list or when its first record
//! arrives; it is marked gone when its port leaves the list or its process
//! is dead, published once as gone, then dropped.

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use hdrhistogram::Histogram;
use iceoryx2::prelude::{ipc, CallbackProgression, PortFactory};
use sgp_core::alloc_count::AllocCounts;
use sgp_ipc::attributes::Serves;
use sgp_ipc::latency::{new_histogram, record, Percentiles};
use sgp_ipc::service::{self, IpcNode, RequestResponse};
use sgp_ipc::state::{rt_bucket_mid, StateMap, RT_BUCKETS, STATE_SLOTS};
use sgp_ipc::stats_wire::{
    self, halves, kind_slot, ClientStats, DaemonStats, Latency, Snapshot, StatsPublisher, StatsService, BUCKETS,
    BUCKET_BOUNDS_NS, NO_CPU,
};
use sgp_ipc::wait::{WaitMode, WaitPolicy};

use crate::stats::{Counters, Record, STATUSES};

/// The latest snapshot, shared with the metrics endpoint (locked by the
/// housekeeping and metrics threads only, never by the request thread).
pub type SharedSnapshot = Arc<Mutex<Option<Snapshot>>>;

/// What the live statistics are made with.
#[derive(Debug, Clone)]
pub struct LiveSettings {
    /// How often a sample is published.
    pub period: Duration,
    /// `--max-clients`: the table's size.
    pub max_clients: usize,
    /// What the daemon serves (the statistics service's attributes).
    pub serves: Serves,
    /// The request loop's wait policy.
    pub wait: WaitPolicy,
    /// The request thread's CPU, if pinned.
    pub cpu: Option<usize>,
    /// Where the metrics endpoint reads the latest snapshot, if it runs.
    pub shared: Option<SharedSnapshot>,
}

/// What the housekeeping last read of one state-page slot's round trips.
#[derive(Debug, Clone, Copy)]
struct SeenRoundTrips {
    epoch: u64,
    count: u64,
    sum_ns: u64,
    buckets: [u64; RT_BUCKETS],
}

impl SeenRoundTrips {
    const NONE: Self = Self { epoch: 0, count: 0, sum_ns: 0, buckets: [0; RT_BUCKETS] };
}

/// The clients' round trips, from the state page's slots
/// ([`sgp_ipc::state::RoundTrips`]): differences of their counters per
/// period.
#[derive(Debug)]
struct RoundTripsRead {
    /// The daemon's page, mapped again on this thread (None until it opens).
    page: Option<StateMap>,
    service: String,
    seen: Vec<SeenRoundTrips>,
    period: Histogram<u64>,
    total: Histogram<u64>,
    count_period: u64,
    count_total: u64,
    sum_period: u64,
    sum_total: u64,
    max_period: u64,
    max_total: u64,
}

impl RoundTripsRead {
    fn new(service: &str, page: Option<StateMap>) -> Self {
        Self {
            page,
            service: service.to_string(),
            seen: vec![SeenRoundTrips::NONE; STATE_SLOTS],
            period: new_histogram(),
            total: new_histogram(),
            count_period: 0,
            count_total: 0,
            sum_period: 0,
            sum_total: 0,
            max_period: 0,
            max_total: 0,
        }
    }

    /// Takes in what every slot's client recorded since the last read.
    fn read(&mut self) {
        use std::sync::atomic::Ordering::{Acquire, Relaxed};
        if self.page.is_none() {
            self.page = StateMap::open(&self.service).ok();
        }
        let Some(page) = &self.page else { return };
        for (k, seen) in self.seen.iter_mut().enumerate() {
            let rt = page.round_trips(k);
            let epoch = rt.epoch.load(Acquire);
            if epoch != seen.epoch {
                // A new client in the slot (its counters start from 0), or
                // a claim under way (epoch 0).
                *seen = SeenRoundTrips { epoch, ..SeenRoundTrips::NONE };
            }
            let count = rt.count.load(Relaxed);
            if epoch == 0 {
                continue;
            }
            if count == seen.count {
                // Nothing new; a gone client's counts are all read.
                if page.retire_round_trips(k, epoch) {
                    *seen = SeenRoundTrips::NONE;
                }
                continue;
            }
            let max = rt.max_ns.swap(0, Relaxed);
            let sum = rt.sum_ns.load(Relaxed);
            let mut buckets = [0u64; RT_BUCKETS];
            for (b, n) in buckets.iter_mut().enumerate() {
                *n = rt.buckets[b].load(Relaxed);
            }
            if rt.epoch.load(Acquire) != epoch {
                // Claimed meanwhile: these counters may be half cleared.
                *seen = SeenRoundTrips::NONE;
                continue;
            }
            for (b, (s, now)) in seen.buckets.iter_mut().zip(buckets).enumerate() {
                let d = now.saturating_sub(*s);
                if d > 0 {
                    let v = rt_bucket_mid(b);
                    let _ = self.period.record_n(v.clamp(self.period.low(), self.period.high()), d);
                    let _ = self.total.record_n(v.clamp(self.total.low(), self.total.high()), d);
                }
                *s = now;
            }
            let (dc, ds) = (count.saturating_sub(seen.count), sum.saturating_sub(seen.sum_ns));
            (seen.count, seen.sum_ns) = (count, sum);
            self.count_period += dc;
            self.count_total += dc;
            self.sum_period += ds;
            self.sum_total += ds;
            self.max_period = self.max_period.max(max);
            self.max_total = self.max_total.max(max);
        }
    }

    /// Percentiles from the buckets; count, sum and max exact.
    fn latency(h: &Histogram<u64>, count: u64, sum: u64, max: u64) -> Latency {
        if count == 0 {
            return Latency::default();
        }
        let l = latency(h, sum);
        // The bucket middles may pass the exact max: none is above it.
        let cap = |v: u64| v.min(max);
        Latency { count, p50: cap(l.p50), p90: cap(l.p90), p99: cap(l.p99), p999: cap(l.p999), max, sum }
    }

    fn period(&self) -> Latency {
        Self::latency(&self.period, self.count_period, self.sum_period, self.max_period)
    }

    fn total(&self) -> Latency {
        Self::latency(&self.total, self.count_total, self.sum_total, self.max_total)
    }

    fn next_period(&mut self) {
        self.period.reset();
        (self.count_period, self.sum_period, self.max_period) = (0, 0, 0);
    }
}

#[derive(Debug, Clone, Copy)]
struct Entry {
    row: ClientStats,
    last: Option<Instant>,
    listed: bool,
}

/// The live statistics' state.
#[derive(Debug)]
pub struct Live {
    settings: LiveSettings,
    publisher: Option<StatsPublisher>,
    rr: Option<RequestResponse>,
    // After the publisher (drop order).
    _stats: Option<StatsService>,
    table: Vec<Entry>,
    /// (client id, node id, pid) of the service's client ports.
    listed: Vec<(u128, u128, u64)>,
    rows: Vec<ClientStats>,
    period_hist: Histogram<u64>,
    buckets_period: [u64; BUCKETS],
    buckets_total: [u64; BUCKETS],
    sum_period: u64,
    sum_total: u64,
    allocations: AllocCounts,
    untracked: u64,
    seq: u64,
    last_publish: Instant,
    round_trips: RoundTripsRead,
}

/// Whether process `pid` is alive.
fn alive(pid: u64) -> bool {
    // SAFETY: signal 0 only checks for the process.
    let r = unsafe { libc::kill(pid as libc::pid_t, 0) };
    r == 0 || std::io::Error::last_os_error().raw_os_error() != Some(libc::ESRCH)
}

/// CPU time of this process, all threads (ns).
fn cpu_time_ns() -> u64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: ts is a valid timespec to write into.
    if unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut ts) } != 0 {
        return 0;
    }
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// The bucket of [`BUCKET_BOUNDS_NS`] a service time falls in.
pub fn bucket_of(ns: u64) -> usize {
    BUCKET_BOUNDS_NS.partition_point(|&b| b < ns)
}

/// The percentiles of `h` with the exact sum `sum` (ns).
fn latency(h: &Histogram<u64>, sum: u64) -> Latency {
    if h.is_empty() {
        return Latency::default();
    }
    let p = Percentiles::of(h);
    Latency { count: p.count, p50: p.p50, p90: p.p90, p99: p.p99, p999: p.p999, max: p.max, sum }
}

impl Live {
    /// Opens the statistics service on `node` (none: only the snapshot for
    /// the metrics endpoint is made). A failure is logged, not fatal: the
    /// daemon serves its clients without live statistics.
    /// `state_page`: the daemon's state page, mapped for the round trips
    /// (None: mapped at the first period).
    pub fn new(
        node: Option<&IpcNode>,
        service_name: &str,
        settings: LiveSettings,
        state_page: Option<StateMap>,
    ) -> Self {
        let mut stats = None;
        let mut publisher = None;
        let mut rr = None;
        if let Some(node) = node {
            match stats_wire::create_stats(node, service_name, &settings.serves) {
                Ok(s) => {
                    match s.publisher_builder().initial_max_slice_len(settings.max_clients).create() {
                        Ok(p) => publisher = Some(p),
                        Err(e) => tracing::warn!("no live statistics: cannot create their publisher: {e:?}"),
                    }
                    stats = Some(s);
                }
                Err(e) => tracing::warn!("no live statistics: {e}"),
            }
            match service::open_request_response(node, service_name) {
                Ok(s) => rr = Some(s),
                Err(e) => tracing::warn!("live statistics: clients are not listed: {e}"),
            }
        }
        let n = settings.max_clients;
        Self {
            settings,
            publisher,
            rr,
            _stats: stats,
            table: Vec::with_capacity(n),
            listed: Vec::with_capacity(2 * n),
            rows: Vec::with_capacity(n),
            period_hist: new_histogram(),
            buckets_period: [0; BUCKETS],
            buckets_total: [0; BUCKETS],
            sum_period: 0,
            sum_total: 0,
            allocations: AllocCounts::default(),
            untracked: 0,
            seq: 0,
            last_publish: Instant::now(),
            round_trips: RoundTripsRead::new(service_name, state_page),
        }
    }

    /// The table entry of client `id`, added when new (None: the table is
    /// full of live clients).
    fn entry(&mut self, id: u128) -> Option<&mut Entry> {
        let k = match self.table.iter().position(|e| stats_wire::whole(e.row.id) == id) {
            Some(k) => k,
            None => {
                if self.table.len() == self.table.capacity() {
                    // Make room: a gone client goes first.
                    match self.table.iter().position(|e| e.row.gone == 1) {
                        Some(g) => {
                            self.table.swap_remove(g);
                        }
                        None => {
                            self.untracked += 1;
                            return None;
                        }
                    }
                }
                let row = ClientStats { id: halves(id), ..ClientStats::default() };
                self.table.push(Entry { row, last: None, listed: false });
                self.table.len() - 1
            }
        };
        self.table.get_mut(k)
    }

    /// Takes one record drained at `now`.
    pub fn record(&mut self, rec: &Record, now: Instant) {
        record(&mut self.period_hist, rec.service_ns);
        let b = bucket_of(rec.service_ns);
        self.buckets_period[b] += 1;
        self.buckets_total[b] += 1;
        self.sum_period += rec.service_ns;
        self.sum_total += rec.service_ns;
        self.allocations = rec.allocations;
        if let Some(e) = self.entry(rec.client) {
            let r = &mut e.row;
            r.requests += 1;
            r.samples += u64::from(rec.samples);
            r.samples_by_kind[kind_slot(rec.kind)] += u64::from(rec.samples);
            for (c, n) in r.samples_by_status.iter_mut().zip(rec.statuses.iter()).take(STATUSES) {
                *c += u64::from(*n);
            }
            r.warnings += u64::from(rec.warnings);
            r.blocks = rec.blocks as u32;
            r.service_max_period_ns = r.service_max_period_ns.max(rec.service_ns);
            e.last = Some(now);
        }
    }

    /// Publishes a sample when a period has passed since the last one.
    pub fn tick(&mut self, counters: &Counters, total: &Histogram<u64>, started: Instant) {
        if self.last_publish.elapsed() < self.settings.period {
            return;
        }
        self.last_publish = Instant::now();
        self.refresh_clients();
        self.round_trips.read();
        let now = Instant::now();
        self.rows.clear();
        for e in &mut self.table {
            let mut row = e.row;
            row.last_request_age_ns =
                e.last.map_or(stats_wire::NEVER, |t| now.saturating_duration_since(t).as_nanos() as u64);
            self.rows.push(row);
            e.row.service_max_period_ns = 0;
        }
        let daemon = self.daemon_stats(counters, total, started);
        self.publish(&daemon);
        if let Some(shared) = &self.settings.shared {
            if let Ok(mut s) = shared.lock() {
                match s.as_mut() {
                    Some(snap) => {
                        snap.daemon = daemon;
                        snap.clients.clear();
                        snap.clients.extend_from_slice(&self.rows);
                    }
                    None => *s = Some(Snapshot { daemon, clients: self.rows.clone() }),
                }
            }
        }
        self.period_hist.reset();
        self.buckets_period = [0; BUCKETS];
        self.sum_period = 0;
        self.round_trips.next_period();
    }

    /// Lists the service's client ports: adds the new ones, marks the ones
    /// gone whose port left or whose process died; drops those already
    /// published as gone.
    fn refresh_clients(&mut self) {
        self.table.retain(|e| e.row.gone == 0);
        let Some(rr) = &self.rr else { return };
        self.listed.clear();
        let listed = &mut self.listed;
        rr.dynamic_config().list_clients(|d| {
            let pid = d.node_id.pid::<ipc::Service>().map_or(0, |p| p.value() as u64);
            listed.push((d.client_id.value(), d.node_id.value(), pid));
            CallbackProgression::Continue
        });
        for e in &mut self.table {
            e.listed = false;
        }
        for k in 0..self.listed.len() {
            let (id, node, pid) = self.listed[k];
            // A dead process's port stays listed until iceoryx2's cleanup:
            // not added again once dropped.
            let known = self.table.iter().any(|e| stats_wire::whole(e.row.id) == id);
            if !known && pid != 0 && !alive(pid) {
                continue;
            }
            if let Some(e) = self.entry(id) {
                e.listed = true;
                e.row.node_id = halves(node);
                e.row.pid = pid;
            }
        }
        for e in &mut self.table {
            let dead = e.row.pid != 0 && !alive(e.row.pid);
            if !e.listed || dead {
                e.row.gone = 1;
            }
        }
    }

    fn daemon_stats(&self, c: &Counters, total: &Histogram<u64>, started: Instant) -> DaemonStats {
        use std::sync::atomic::Ordering::Relaxed;
        let load = |a: &std::sync::atomic::AtomicU64| a.load(Relaxed);
        let mut d = DaemonStats {
            seq: self.seq + 1,
            pid: u64::from(std::process::id()),
            period_ns: self.settings.period.as_nanos() as u64,
            uptime_ns: started.elapsed().as_nanos() as u64,
            cpu_time_ns: cpu_time_ns(),
            requests: load(&c.requests),
            samples: c.answered(),
            service_period: latency(&self.period_hist, self.sum_period),
            service_total: latency(total, self.sum_total),
            buckets_period: self.buckets_period,
            buckets_total: self.buckets_total,
            notifies: load(&c.notifies),
            notify_failures: load(&c.notify_failures),
            blocking_waits: load(&c.blocking_waits),
            unanswered: load(&c.unanswered),
            receive_errors: load(&c.receive_errors),
            dropped_records: load(&c.dropped_times),
            allocations_sgp: self.allocations.ours,
            allocations_iceoryx2: self.allocations.theirs,
            untracked_clients: self.untracked,
            spin_us: self.settings.wait.spin.as_micros() as u64,
            clients: self.rows.len() as u32,
            max_clients: self.settings.max_clients as u32,
            wait_mode: match self.settings.wait.mode {
                WaitMode::Spin => 0,
                WaitMode::Hybrid => 1,
                WaitMode::Event => 2,
            },
            cpu: self.settings.cpu.map_or(NO_CPU, |c| c as u32),
            round_trip_period: self.round_trips.period(),
            round_trip_total: self.round_trips.total(),
            ..DaemonStats::default()
        };
        // The kinds of this build: code order, unknown last (stats::KINDS).
        let kinds = c.by_kind.len();
        for (i, n) in c.by_kind.iter().enumerate() {
            let slot = if i + 1 == kinds { stats_wire::KIND_SLOTS - 1 } else { i };
            d.requests_by_kind[slot] = load(n);
        }
        for (s, n) in d.samples_by_kind.iter_mut().zip(&c.samples_by_kind) {
            *s = load(n);
        }
        for (s, n) in d.samples_by_status.iter_mut().zip(&c.by_status) {
            *s = load(n);
        }
        for (s, n) in d.warnings_by_limit.iter_mut().zip(&c.by_limit) {
            *s = load(n);
        }
        d
    }

    fn publish(&mut self, daemon: &DaemonStats) {
        self.seq += 1;
        let Some(publisher) = &self.publisher else { return };
        let rows = &self.rows;
        let sent = publisher.loan_slice_uninit(rows.len()).map_err(|e| format!("{e:?}")).and_then(|mut sample| {
            *sample.user_header_mut() = *daemon;
            let sample = sample.write_from_fn(|i| rows[i]);
            sample.send().map(|_| ()).map_err(|e| format!("{e:?}"))
        });
        if let Err(e) = sent {
            tracing::warn!("live statistics: sample {} not sent: {e}", self.seq);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn service_times_fall_in_their_bucket() {
        assert_eq!(bucket_of(0), 0);
        assert_eq!(bucket_of(250), 0);
        assert_eq!(bucket_of(251), 1);
        assert_eq!(bucket_of(1_000), 3);
        assert_eq!(bucket_of(100_000_000), BUCKETS - 2);
        assert_eq!(bucket_of(100_000_001), BUCKETS - 1);
        assert_eq!(bucket_of(u64::MAX), BUCKETS - 1);
    }

    fn settings(max_clients: usize) -> LiveSettings {
        LiveSettings {
            period: Duration::ZERO,
            max_clients,
            serves: Serves::Echo,
            wait: WaitPolicy::default(),
            cpu: None,
            shared: Some(SharedSnapshot::default()),
        }
    }

    fn rec(client: u128, statuses: &[(usize, u8)], service_ns: u64) -> Record {
        let mut r = Record { client, service_ns, kind: 1, ..Record::default() };
        for &(s, n) in statuses {
            r.statuses[s] = n;
            r.samples += u32::from(n);
        }
        r
    }

    #[test]
    fn records_become_rows_and_the_table_stays_bounded() {
        let mut live = Live::new(None, "unused", settings(2), None);
        let now = Instant::now();
        // The longer service time first: the row keeps the largest, not the last.
        live.record(&rec(7, &[(0, 1)], 2_000), now);
        live.record(&rec(7, &[(0, 3), (2, 1)], 1_000), now);
        live.record(&rec(9, &[(0, 64)], 500), now);
        // A third client finds the table full of live ones: untracked.
        live.record(&rec(11, &[(0, 1)], 500), now);
        // The housekeeping thread's histogram of every service time.
        let (counters, mut total) = (Counters::default(), new_histogram());
        for ns in [2_000, 1_000, 500, 500] {
            sgp_ipc::latency::record(&mut total, ns);
        }
        live.tick(&counters, &total, now);
        let snap = live.settings.shared.as_ref().unwrap().lock().unwrap().clone().unwrap();
        assert_eq!(snap.clients.len(), 2);
        let a = snap.clients.iter().find(|r| stats_wire::whole(r.id) == 7).unwrap();
        assert_eq!((a.requests, a.samples, a.samples_by_status[0], a.samples_by_status[2]), (2, 5, 4, 1));
        assert_eq!(a.samples_by_kind[0], 5);
        assert_eq!(a.service_max_period_ns, 2_000);
        assert!(a.last_request_age_ns < 1_000_000_000);
        assert_eq!(snap.daemon.untracked_clients, 1);
        assert_eq!(snap.daemon.service_period.count, 4);
        assert_eq!(snap.daemon.service_period.sum, 4_000);
        assert_eq!(snap.daemon.buckets_period[bucket_of(500)], 2);
        assert_eq!(snap.daemon.seq, 1);
        // The next period starts empty; the totals stay.
        live.tick(&counters, &total, now);
        let snap = live.settings.shared.as_ref().unwrap().lock().unwrap().clone().unwrap();
        assert_eq!(snap.daemon.service_period.count, 0);
        assert_eq!(snap.daemon.buckets_total[bucket_of(500)], 2);
        assert_eq!((snap.daemon.service_total.count, snap.daemon.service_total.sum), (4, 4_000));
        assert_eq!(snap.clients.iter().map(|r| r.service_max_period_ns).max(), Some(0));
        assert_eq!(snap.daemon.seq, 2);
    }

    #[test]
    fn round_trips_are_read_from_the_state_page_exactly() {
        use sgp_ipc::state::{rt_bucket, rt_bucket_mid, ClientState};
        let service = format!("sgp-test/live-rt/{}", std::process::id());
        let daemon_page = StateMap::create(&service).unwrap();
        let mut live = Live::new(None, &service, settings(4), StateMap::open(&service).ok());
        let (counters, total) = (Counters::default(), new_histogram());
        let snap = |live: &Live| live.settings.shared.as_ref().unwrap().lock().unwrap().clone().unwrap();
        let client = ClientState::open(&service, None).unwrap();
        for ns in [1_000, 2_000, 3_000, 40_000] {
            client.record_round_trip(ns);
        }
        live.tick(&counters, &total, Instant::now());
        let d = snap(&live).daemon;
        let p = d.round_trip_period;
        assert_eq!((p.count, p.sum, p.max), (4, 46_000, 40_000));
        // The median of 4 is the second value, read at its bucket's middle
        // (to HdrHistogram's own precision, 0.1 %).
        let near = |v: u64, want: u64| (v as f64 - want as f64).abs() <= 1e-3 * want as f64;
        assert!(near(p.p50, rt_bucket_mid(rt_bucket(2_000))), "{p:?}");
        assert!(near(p.p999, rt_bucket_mid(rt_bucket(40_000))) && p.p999 <= p.max, "{p:?}");
        client.record_round_trip(500);
        live.tick(&counters, &total, Instant::now());
        let d = snap(&live).daemon;
        assert_eq!((d.round_trip_period.count, d.round_trip_period.sum, d.round_trip_period.max), (1, 500, 500));
        assert_eq!((d.round_trip_total.count, d.round_trip_total.sum, d.round_trip_total.max), (5, 46_500, 40_000));
        // Gone after one more: its last count is read, then the slot retired.
        let k = client.slot().unwrap();
        client.record_round_trip(700);
        drop(client);
        live.tick(&counters, &total, Instant::now());
        assert_eq!(snap(&live).daemon.round_trip_total.count, 6);
        live.tick(&counters, &total, Instant::now());
        let d = snap(&live).daemon;
        assert_eq!((d.round_trip_period.count, d.round_trip_total.count), (0, 6));
        assert_eq!(daemon_page.round_trips(k).epoch.load(std::sync::atomic::Ordering::SeqCst), 0, "retired");
    }
}
