//! The daemon's live statistics on the wire: a publish-subscribe service
//! `N/stats` beside the request service `N`, on which sgpd's housekeeping
//! thread publishes one sample every `--stats-period`: a [`DaemonStats`]
//! user header and a slice of one [`ClientStats`] per client (at most
//! `--max-clients`). `sgp top` reads it; so can any language with iceoryx2
//! bindings (layout in `docs/wire.md`, "Live statistics"; a test holds the
//! page to the tables here).
//!
//! Counters are totals since the daemon started (a reader takes
//! differences for rates); the percentiles and the histogram are given
//! both over the last period and since start. Times in nanoseconds.
//!
//! The arrays have room for more kinds, statuses and limits than this
//! version defines ([`KIND_SLOTS`], [`STATUS_SLOTS`], [`LIMIT_SLOTS`]): a
//! new code fills a slot, not a new layout.

use iceoryx2::prelude::{ipc, ServiceName, ZeroCopySend};
use iceoryx2::service::builder::publish_subscribe::{PublishSubscribeOpenError, PublishSubscribeOpenOrCreateError};

use crate::attributes::{self, Serves};
use crate::service::IpcNode;
use crate::wire::Kind;
use sgp_core::limits::LimitKind;
use sgp_core::Status;

/// Suffix of the statistics service of service `N`.
pub const STATS_SUFFIX: &str = "/stats";
/// Layout version of the statistics types (in their type names).
pub const STATS_VERSION: u32 = 2;
/// iceoryx2 type name of [`DaemonStats`] (the sample's user header).
pub const DAEMON_STATS_TYPE_NAME: &str = "sgp.DaemonStats.v2";
/// iceoryx2 type name of [`ClientStats`] (the sample's slice element).
pub const CLIENT_STATS_TYPE_NAME: &str = "sgp.ClientStats.v1";
/// Slots of the by-kind arrays: index `code - 1` for kind codes 1..=7, the
/// last slot for unknown codes.
pub const KIND_SLOTS: usize = 8;
/// Slots of the by-status arrays: index = status code.
pub const STATUS_SLOTS: usize = 32;
/// Slots of the by-limit arrays: index = the bit's position in `warnings`.
pub const LIMIT_SLOTS: usize = 8;
/// Upper bounds (ns, inclusive) of the service-time histogram's buckets;
/// one more bucket above the last.
pub const BUCKET_BOUNDS_NS: [u64; 23] = [
    250,
    500,
    750,
    1_000,
    1_250,
    1_500,
    2_000,
    2_500,
    3_000,
    4_000,
    5_000,
    7_500,
    10_000,
    20_000,
    50_000,
    100_000,
    200_000,
    500_000,
    1_000_000,
    2_000_000,
    5_000_000,
    10_000_000,
    100_000_000,
];
/// Buckets of the service-time histogram.
pub const BUCKETS: usize = BUCKET_BOUNDS_NS.len() + 1;
/// Shortest statistics period.
pub const MIN_PERIOD: std::time::Duration = std::time::Duration::from_millis(10);
/// Subscribers the service admits (`sgp top` instances and other readers).
pub const MAX_SUBSCRIBERS: usize = 8;
/// `last_request_age_ns` of a client that has sent nothing yet.
pub const NEVER: u64 = u64::MAX;
/// `cpu` of a daemon not pinned to a CPU.
pub const NO_CPU: u32 = u32::MAX;

/// The slot of kind code `code` in the by-kind arrays.
pub fn kind_slot(code: u32) -> usize {
    match Kind::from_code(code) {
        Some(k) if (k.code() as usize) < KIND_SLOTS => k.code() as usize - 1,
        _ => KIND_SLOTS - 1,
    }
}

/// The name of by-kind slot `slot` (`inverse`, ..., `unknown`), if used.
pub fn kind_slot_name(slot: usize) -> Option<&'static str> {
    match Kind::ALL.iter().find(|k| k.code() as usize == slot + 1) {
        Some(k) => Some(k.name()),
        None if slot == KIND_SLOTS - 1 => Some("unknown"),
        None => None,
    }
}

/// The name of by-limit slot `slot`, if used.
pub fn limit_slot_name(slot: usize) -> Option<&'static str> {
    LimitKind::ALL.iter().find(|l| l.bit() == 1 << slot).map(|l| l.name())
}

/// The name of by-status slot `slot`, if used.
pub fn status_slot_name(slot: usize) -> Option<&'static str> {
    Status::from_code(slot as u32).map(|s| s.name())
}

/// Percentiles of a latency distribution (ns); all 0 when `count` is 0.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend, serde::Serialize, serde::Deserialize)]
#[type_name("sgp.Latency.v1")]
pub struct Latency {
    /// Values recorded.
    pub count: u64,
    /// Median.
    pub p50: u64,
    /// 90th percentile.
    pub p90: u64,
    /// 99th percentile.
    pub p99: u64,
    /// 99.9th percentile.
    pub p999: u64,
    /// Largest value.
    pub max: u64,
    /// Sum of the values (ns), for a mean and Prometheus' `_sum`.
    pub sum: u64,
}

/// The daemon's figures: the sample's user header. 1208 bytes, alignment 8.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("sgp.DaemonStats.v2")]
pub struct DaemonStats {
    /// Sample number, from 1.
    pub seq: u64,
    /// The daemon's process id.
    pub pid: u64,
    /// The statistics period (ns).
    pub period_ns: u64,
    /// Time since the request loop started (ns).
    pub uptime_ns: u64,
    /// CPU time the daemon's process used, all threads (ns).
    pub cpu_time_ns: u64,
    /// Requests answered.
    pub requests: u64,
    /// Samples answered.
    pub samples: u64,
    /// Requests answered, by kind ([`kind_slot`]).
    pub requests_by_kind: [u64; KIND_SLOTS],
    /// Samples answered, by kind.
    pub samples_by_kind: [u64; KIND_SLOTS],
    /// Samples answered, by status code.
    pub samples_by_status: [u64; STATUS_SLOTS],
    /// Samples answered with a design limit broken, by limit (a sample
    /// breaking two limits counts in both).
    pub warnings_by_limit: [u64; LIMIT_SLOTS],
    /// Service time over the last period.
    pub service_period: Latency,
    /// Service time since start.
    pub service_total: Latency,
    /// Service times of the last period per bucket of [`BUCKET_BOUNDS_NS`].
    pub buckets_period: [u64; BUCKETS],
    /// Service times since start per bucket.
    pub buckets_total: [u64; BUCKETS],
    /// Wake-ups sent to blocked clients.
    pub notifies: u64,
    /// Wake-ups that failed (listener gone).
    pub notify_failures: u64,
    /// Times the request loop blocked on its listener.
    pub blocking_waits: u64,
    /// Requests taken but not answered (client gone mid-request).
    pub unanswered: u64,
    /// iceoryx2 receive errors.
    pub receive_errors: u64,
    /// Requests whose record found the housekeeping ring full: in the
    /// totals above, not in the service times nor in the client rows.
    pub dropped_records: u64,
    /// Heap allocations by sgp's own code on the request thread since the
    /// loop started (as of its last answered request).
    pub allocations_sgp: u64,
    /// Heap allocations inside iceoryx2 calls on the request thread.
    pub allocations_iceoryx2: u64,
    /// Clients seen that found the table full (not in the rows).
    pub untracked_clients: u64,
    /// The spin time of the hybrid wait (us).
    pub spin_us: u64,
    /// Client rows in this sample's slice.
    pub clients: u32,
    /// `--max-clients`.
    pub max_clients: u32,
    /// Wait mode: 0 spin, 1 hybrid, 2 event.
    pub wait_mode: u32,
    /// The CPU the request thread is pinned to, or [`NO_CPU`].
    pub cpu: u32,
    /// Round trips (a client's send to its receive of the answer) over the
    /// last period, as the clients of the state page record them
    /// ([`crate::state::RoundTrips`]: the Rust, C and C++ clients; not the
    /// Python client). Percentiles within 6.25 % (eighth-octave buckets);
    /// count, sum and max exact.
    pub round_trip_period: Latency,
    /// Round trips since start (of the clients seen while connected).
    pub round_trip_total: Latency,
}

/// One client: an element of the sample's slice. 400 bytes, alignment 8.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[type_name("sgp.ClientStats.v1")]
pub struct ClientStats {
    /// iceoryx2's id of the client port (u128 as [low, high]).
    pub id: [u64; 2],
    /// iceoryx2's id of the client's node (u128 as [low, high]; 0 unknown).
    pub node_id: [u64; 2],
    /// The client's process id (0: unknown).
    pub pid: u64,
    /// Requests answered.
    pub requests: u64,
    /// Samples answered.
    pub samples: u64,
    /// Samples answered, by kind ([`kind_slot`]).
    pub samples_by_kind: [u64; KIND_SLOTS],
    /// Samples answered, by status code.
    pub samples_by_status: [u64; STATUS_SLOTS],
    /// Samples answered with a design limit broken.
    pub warnings: u64,
    /// Time since its last request was answered (ns), or [`NEVER`].
    pub last_request_age_ns: u64,
    /// The largest service time of its requests over the last period (ns).
    pub service_max_period_ns: u64,
    /// 1: its last request asked for a wake-up (it blocks on a listener,
    /// hybrid or event mode); 0: it spins (or has sent nothing).
    pub blocks: u32,
    /// 1: the client is gone (its port or process); the row is dropped
    /// from the next sample.
    pub gone: u32,
}

impl Default for DaemonStats {
    fn default() -> Self {
        Self {
            seq: 0,
            pid: 0,
            period_ns: 0,
            uptime_ns: 0,
            cpu_time_ns: 0,
            requests: 0,
            samples: 0,
            requests_by_kind: [0; KIND_SLOTS],
            samples_by_kind: [0; KIND_SLOTS],
            samples_by_status: [0; STATUS_SLOTS],
            warnings_by_limit: [0; LIMIT_SLOTS],
            service_period: Latency::default(),
            service_total: Latency::default(),
            buckets_period: [0; BUCKETS],
            buckets_total: [0; BUCKETS],
            notifies: 0,
            notify_failures: 0,
            blocking_waits: 0,
            unanswered: 0,
            receive_errors: 0,
            dropped_records: 0,
            allocations_sgp: 0,
            allocations_iceoryx2: 0,
            untracked_clients: 0,
            spin_us: 0,
            clients: 0,
            max_clients: 0,
            wait_mode: 0,
            cpu: NO_CPU,
            round_trip_period: Latency::default(),
            round_trip_total: Latency::default(),
        }
    }
}

impl Default for ClientStats {
    fn default() -> Self {
        Self {
            id: [0; 2],
            node_id: [0; 2],
            pid: 0,
            requests: 0,
            samples: 0,
            samples_by_kind: [0; KIND_SLOTS],
            samples_by_status: [0; STATUS_SLOTS],
            warnings: 0,
            last_request_age_ns: NEVER,
            service_max_period_ns: 0,
            blocks: 0,
            gone: 0,
        }
    }
}

/// A u128 as [low, high].
pub fn halves(v: u128) -> [u64; 2] {
    [v as u64, (v >> 64) as u64]
}

/// [low, high] as a u128.
pub fn whole(h: [u64; 2]) -> u128 {
    h[0] as u128 | ((h[1] as u128) << 64)
}

/// One received sample, owned: what readers work with.
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot {
    /// The daemon's figures.
    pub daemon: DaemonStats,
    /// One row per client.
    pub clients: Vec<ClientStats>,
}

/// A statistics publish-subscribe port factory.
pub type StatsService =
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, [ClientStats], DaemonStats>;
/// The daemon's publisher.
pub type StatsPublisher = iceoryx2::port::publisher::Publisher<ipc::Service, [ClientStats], DaemonStats>;
/// A reader's subscriber.
pub type StatsSubscriber = iceoryx2::port::subscriber::Subscriber<ipc::Service, [ClientStats], DaemonStats>;

/// The name of the statistics service of service `name`.
pub fn stats_name(name: &str) -> String {
    format!("{name}{STATS_SUFFIX}")
}

/// Why the statistics service could not be made or opened.
#[derive(Debug, thiserror::Error)]
pub enum StatsServiceError {
    /// Not a valid service name.
    #[error("`{0}` is not a valid service name")]
    BadName(String),
    /// The daemon could not create it.
    #[error("cannot create the statistics service `{name}`: {source:?}")]
    Create {
        /// Service name.
        name: String,
        /// iceoryx2's reason.
        source: PublishSubscribeOpenOrCreateError,
    },
    /// A reader could not open it (most often: no daemon serves `N`).
    #[error("cannot open the statistics service `{name}`: {source:?}")]
    Open {
        /// Service name.
        name: String,
        /// iceoryx2's reason.
        source: PublishSubscribeOpenError,
    },
}

fn stats_service_name(service: &str) -> Result<(String, ServiceName), StatsServiceError> {
    let name = stats_name(service);
    let sn = ServiceName::new(&name).map_err(|_| StatsServiceError::BadName(name.clone()))?;
    Ok((name, sn))
}

/// The daemon's side: creates (or reopens) `service`'s statistics service,
/// with the attributes of the request service (what it serves).
pub fn create_stats(node: &IpcNode, service: &str, serves: &Serves) -> Result<StatsService, StatsServiceError> {
    let (name, sn) = stats_service_name(service)?;
    node.service_builder(&sn)
        .publish_subscribe::<[ClientStats]>()
        .user_header::<DaemonStats>()
        .enable_safe_overflow(true)
        .history_size(1)
        .subscriber_max_buffer_size(1)
        .subscriber_max_borrowed_samples(1)
        .max_publishers(1)
        .max_subscribers(MAX_SUBSCRIBERS)
        .max_nodes(MAX_SUBSCRIBERS + 1)
        .open_or_create_with_attributes(&attributes::verifier(serves))
        .map_err(|source| StatsServiceError::Create { name, source })
}

/// A reader's side: opens `service`'s statistics service (types and the
/// overflow flag only, no limits).
pub fn open_stats(node: &IpcNode, service: &str) -> Result<StatsService, StatsServiceError> {
    let (name, sn) = stats_service_name(service)?;
    node.service_builder(&sn)
        .publish_subscribe::<[ClientStats]>()
        .user_header::<DaemonStats>()
        .enable_safe_overflow(true)
        .open()
        .map_err(|source| StatsServiceError::Open { name, source })
}

/// One field of a statistics struct, for the layout tables and the docs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StatsField {
    /// Field name.
    pub name: &'static str,
    /// Byte offset.
    pub offset: usize,
    /// Element type (`u32`, `u64`, or `Latency`).
    pub ty: &'static str,
    /// Elements.
    pub count: usize,
}

const fn f(name: &'static str, offset: usize, ty: &'static str, count: usize) -> StatsField {
    StatsField { name, offset, ty, count }
}

/// The layout of [`Latency`].
pub const LATENCY_FIELDS: [StatsField; 7] = [
    f("count", 0, "u64", 1),
    f("p50", 8, "u64", 1),
    f("p90", 16, "u64", 1),
    f("p99", 24, "u64", 1),
    f("p999", 32, "u64", 1),
    f("max", 40, "u64", 1),
    f("sum", 48, "u64", 1),
];

/// The layout of [`DaemonStats`].
pub const DAEMON_STATS_FIELDS: [StatsField; 31] = [
    f("seq", 0, "u64", 1),
    f("pid", 8, "u64", 1),
    f("period_ns", 16, "u64", 1),
    f("uptime_ns", 24, "u64", 1),
    f("cpu_time_ns", 32, "u64", 1),
    f("requests", 40, "u64", 1),
    f("samples", 48, "u64", 1),
    f("requests_by_kind", 56, "u64", KIND_SLOTS),
    f("samples_by_kind", 120, "u64", KIND_SLOTS),
    f("samples_by_status", 184, "u64", STATUS_SLOTS),
    f("warnings_by_limit", 440, "u64", LIMIT_SLOTS),
    f("service_period", 504, "Latency", 1),
    f("service_total", 560, "Latency", 1),
    f("buckets_period", 616, "u64", BUCKETS),
    f("buckets_total", 808, "u64", BUCKETS),
    f("notifies", 1000, "u64", 1),
    f("notify_failures", 1008, "u64", 1),
    f("blocking_waits", 1016, "u64", 1),
    f("unanswered", 1024, "u64", 1),
    f("receive_errors", 1032, "u64", 1),
    f("dropped_records", 1040, "u64", 1),
    f("allocations_sgp", 1048, "u64", 1),
    f("allocations_iceoryx2", 1056, "u64", 1),
    f("untracked_clients", 1064, "u64", 1),
    f("spin_us", 1072, "u64", 1),
    f("clients", 1080, "u32", 1),
    f("max_clients", 1084, "u32", 1),
    f("wait_mode", 1088, "u32", 1),
    f("cpu", 1092, "u32", 1),
    f("round_trip_period", 1096, "Latency", 1),
    f("round_trip_total", 1152, "Latency", 1),
];

/// The layout of [`ClientStats`].
pub const CLIENT_STATS_FIELDS: [StatsField; 12] = [
    f("id", 0, "u64", 2),
    f("node_id", 16, "u64", 2),
    f("pid", 32, "u64", 1),
    f("requests", 40, "u64", 1),
    f("samples", 48, "u64", 1),
    f("samples_by_kind", 56, "u64", KIND_SLOTS),
    f("samples_by_status", 120, "u64", STATUS_SLOTS),
    f("warnings", 376, "u64", 1),
    f("last_request_age_ns", 384, "u64", 1),
    f("service_max_period_ns", 392, "u64", 1),
    f("blocks", 400, "u32", 1),
    f("gone", 404, "u32", 1),
];

/// Every statistics struct: (name, iceoryx2 type name, fields, size).
pub const STATS_STRUCTS: [(&str, &str, &[StatsField], usize); 3] = [
    ("Latency", "sgp.Latency.v1", &LATENCY_FIELDS, 56),
    ("DaemonStats", DAEMON_STATS_TYPE_NAME, &DAEMON_STATS_FIELDS, 1208),
    ("ClientStats", CLIENT_STATS_TYPE_NAME, &CLIENT_STATS_FIELDS, 408),
];

impl StatsField {
    /// Size in bytes.
    pub fn size(&self) -> usize {
        self.count
            * match self.ty {
                "u32" => 4,
                "u64" => 8,
                "Latency" => 56,
                _ => 0,
            }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::mem::{align_of, size_of};

    #[test]
    fn the_tables_tile_the_structs() {
        let sizes = [
            (size_of::<Latency>(), align_of::<Latency>(), unsafe { <Latency as ZeroCopySend>::type_name() }),
            (size_of::<DaemonStats>(), align_of::<DaemonStats>(), unsafe {
                <DaemonStats as ZeroCopySend>::type_name()
            }),
            (size_of::<ClientStats>(), align_of::<ClientStats>(), unsafe {
                <ClientStats as ZeroCopySend>::type_name()
            }),
        ];
        for ((name, type_name, fields, size), (got_size, align, got_name)) in STATS_STRUCTS.iter().zip(sizes) {
            assert_eq!((got_size, align, got_name), (*size, 8, *type_name), "{name}");
            let mut end = 0;
            for fl in fields.iter() {
                assert_eq!(fl.offset, end, "{name}.{} does not follow the previous field", fl.name);
                end = fl.offset + fl.size();
            }
            assert_eq!(end, *size, "{name}");
        }
        use core::mem::offset_of;
        assert_eq!(offset_of!(DaemonStats, buckets_total), 808);
        assert_eq!(offset_of!(DaemonStats, cpu), 1092);
        assert_eq!(offset_of!(ClientStats, last_request_age_ns), 384);
        assert_eq!(offset_of!(ClientStats, gone), 404);
    }

    #[test]
    fn the_slots_hold_every_code() {
        assert!(Kind::ALL.iter().all(|k| (k.code() as usize) < KIND_SLOTS));
        assert!(Status::ALL.len() <= STATUS_SLOTS);
        assert!(LimitKind::ALL.iter().all(|l| l.bit() < 1 << LIMIT_SLOTS));
        for k in Kind::ALL {
            assert_eq!(kind_slot_name(kind_slot(k.code())), Some(k.name()));
        }
        assert_eq!(kind_slot(0), KIND_SLOTS - 1);
        assert_eq!(kind_slot(99), KIND_SLOTS - 1);
        assert_eq!(kind_slot_name(KIND_SLOTS - 1), Some("unknown"));
        assert_eq!(limit_slot_name(0), Some(LimitKind::Force.name()));
        assert_eq!(status_slot_name(0), Some("ok"));
        assert!(BUCKET_BOUNDS_NS.windows(2).all(|w| w[0] < w[1]));
        assert_eq!(whole(halves(0x0123_4567_89ab_cdef_fedc_ba98_7654_3210)), 0x0123_4567_89ab_cdef_fedc_ba98_7654_3210);
    }

    #[test]
    fn docs_wire_md_lists_the_statistics_layout() {
        let doc = include_str!("../../../docs/wire.md");
        for (name, type_name, fields, size) in STATS_STRUCTS {
            assert!(
                doc.contains(&format!("`{type_name}` ({size} bytes")),
                "docs/wire.md lacks {type_name} ({size} bytes"
            );
            for fl in fields {
                let row = format!("| {} | {} | `{}` | {} |", fl.offset, fl.size(), fl.name, fl.ty);
                assert!(doc.contains(&row), "docs/wire.md lacks the {name} row `{row}`");
            }
        }
        assert!(doc.contains(&format!("`N{STATS_SUFFIX}`")));
        for b in BUCKET_BOUNDS_NS {
            assert!(doc.contains(&format!(" {b},")) || doc.contains(&format!(" {b}.")), "bucket bound {b}");
        }
    }
}
