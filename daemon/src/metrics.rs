//! `sgpd --metrics ADDR`: the live statistics in the Prometheus text
//! format (version 0.0.4) over HTTP, on a thread of its own.
//!
//! It renders the latest [`Snapshot`] the housekeeping thread made
//! ([`crate::live`]); it never touches the request thread. Metric names
//! are listed in `docs/metrics.md` (prefix `sgpd_`, counters end in
//! `_total`, times in seconds).
//!
//! One thread serves every connection without blocking: non-blocking
//! sockets polled every [`TICK`]; at most [`MAX_CONNECTIONS`] open (a new
//! one closes the oldest), each given [`DEADLINE`] to send its request and
//! take the answer (a scrape that never finishes is closed), requests
//! longer than [`MAX_REQUEST`] or not HTTP answered 400 and closed.

use std::fmt::Write as _;
use std::io::{self, Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use sgp_ipc::attributes::Serves;
use sgp_ipc::stats_wire::{
    self, kind_slot_name, limit_slot_name, status_slot_name, DaemonStats, Latency, Snapshot, BUCKET_BOUNDS_NS,
};

use crate::live::SharedSnapshot;

/// How often the thread polls its sockets.
pub const TICK: Duration = Duration::from_millis(5);
/// Connections open at once.
pub const MAX_CONNECTIONS: usize = 64;
/// Time a connection has from accept to the end of its answer.
pub const DEADLINE: Duration = Duration::from_secs(5);
/// Longest request head read (bytes).
pub const MAX_REQUEST: usize = 8192;
/// The default address of `--metrics` without a value.
pub const DEFAULT_ADDR: &str = "127.0.0.1:9464";
/// The content type of the Prometheus text format.
pub const CONTENT_TYPE: &str = "text/plain; version=0.0.4; charset=utf-8";

/// Parses `--metrics`: `HOST:PORT`, or a port alone (then on loopback).
pub fn parse_addr(s: &str) -> Result<SocketAddr, String> {
    if let Ok(port) = s.parse::<u16>() {
        return Ok(SocketAddr::from(([127, 0, 0, 1], port)));
    }
    s.parse::<SocketAddr>()
        .map_err(|_| format!("`{s}` is not an address HOST:PORT (for instance {DEFAULT_ADDR}) or a port"))
}

/// What the info metric says.
#[derive(Debug, Clone)]
pub struct Info {
    /// The service name.
    pub service: String,
    /// What the daemon serves.
    pub serves: Serves,
}

/// The running endpoint.
#[derive(Debug)]
pub struct Metrics {
    stop: Arc<AtomicBool>,
    handle: JoinHandle<()>,
    addr: SocketAddr,
}

impl Metrics {
    /// The bound address.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Stops the thread.
    pub fn finish(self) {
        self.stop.store(true, Ordering::SeqCst);
        let _ = self.handle.join();
    }
}

/// Binds `addr` (an error here is an error at start-up) and starts the
/// endpoint's thread.
pub fn start(addr: SocketAddr, shared: SharedSnapshot, info: Info) -> io::Result<Metrics> {
    let listener = TcpListener::bind(addr)?;
    listener.set_nonblocking(true)?;
    let addr = listener.local_addr()?;
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    let handle =
        std::thread::Builder::new().name("sgpd-metrics".into()).spawn(move || serve(listener, shared, info, s))?;
    Ok(Metrics { stop, handle, addr })
}

struct Conn {
    stream: TcpStream,
    since: Instant,
    head: Vec<u8>,
    out: Vec<u8>,
    sent: usize,
}

fn serve(listener: TcpListener, shared: SharedSnapshot, info: Info, stop: Arc<AtomicBool>) {
    let mut conns: Vec<Conn> = Vec::with_capacity(MAX_CONNECTIONS);
    while !stop.load(Ordering::SeqCst) {
        loop {
            match listener.accept() {
                Ok((stream, _)) => {
                    if stream.set_nonblocking(true).is_err() {
                        continue;
                    }
                    if conns.len() == MAX_CONNECTIONS {
                        conns.remove(0);
                    }
                    conns.push(Conn { stream, since: Instant::now(), head: Vec::new(), out: Vec::new(), sent: 0 });
                }
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => break,
                // Out of descriptors and the like: try again next tick.
                Err(_) => break,
            }
        }
        conns.retain_mut(|c| step(c, &shared, &info));
        std::thread::sleep(TICK);
    }
}

/// Advances one connection; false when it is done (closed).
fn step(c: &mut Conn, shared: &SharedSnapshot, info: &Info) -> bool {
    if c.since.elapsed() > DEADLINE {
        return false;
    }
    if c.out.is_empty() {
        let mut buf = [0u8; 2048];
        loop {
            match c.stream.read(&mut buf) {
                Ok(0) => return false,
                Ok(n) => {
                    c.head.extend_from_slice(&buf[..n]);
                    if c.head.len() > MAX_REQUEST {
                        c.out = response("400 Bad Request", "text/plain", "request too long\n");
                        break;
                    }
                    if let Some(end) = find(&c.head, b"\r\n\r\n").or_else(|| find(&c.head, b"\n\n")) {
                        c.out = answer(&c.head[..end], shared, info);
                        break;
                    }
                }
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => return true,
                Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                Err(_) => return false,
            }
        }
    }
    while c.sent < c.out.len() {
        match c.stream.write(&c.out[c.sent..]) {
            Ok(0) => return false,
            Ok(n) => c.sent += n,
            Err(e) if e.kind() == io::ErrorKind::WouldBlock => return true,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
            Err(_) => return false,
        }
    }
    let _ = c.stream.shutdown(std::net::Shutdown::Both);
    false
}

fn find(hay: &[u8], needle: &[u8]) -> Option<usize> {
    hay.windows(needle.len()).position(|w| w == needle)
}

fn response(status: &str, content_type: &str, body: &str) -> Vec<u8> {
    format!(
        "HTTP/1.1 {status}\r\nContent-Type: {content_type}\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    )
    .into_bytes()
}

/// The answer to request head `head`.
fn answer(head: &[u8], shared: &SharedSnapshot, info: &Info) -> Vec<u8> {
    let line = head.split(|&b| b == b'\n').next().unwrap_or_default();
    let Ok(line) = std::str::from_utf8(line) else {
        return response("400 Bad Request", "text/plain", "not an HTTP request\n");
    };
    let mut parts = line.trim_end().split(' ');
    let (method, target, version) = (parts.next(), parts.next(), parts.next());
    if !version.is_some_and(|v| v.starts_with("HTTP/1.")) || parts.next().is_some() {
        return response("400 Bad Request", "text/plain", "not an HTTP request\n");
    }
    if method != Some("GET") && method != Some("HEAD") {
        return response("405 Method Not Allowed", "text/plain", "GET only\n");
    }
    match target.map(|t| t.split('?').next().unwrap_or_default()) {
        Some("/metrics") => {
            let snap = shared.lock().ok().and_then(|s| s.clone());
            let snap = snap.unwrap_or_else(|| Snapshot { daemon: DaemonStats::default(), clients: Vec::new() });
            let mut r = response("200 OK", CONTENT_TYPE, &render(&snap, info));
            if method == Some("HEAD") {
                if let Some(end) = find(&r, b"\r\n\r\n") {
                    r.truncate(end + 4);
                }
            }
            r
        }
        Some("/") => response("200 OK", "text/plain", "sgpd: the metrics are at /metrics\n"),
        _ => response("404 Not Found", "text/plain", "not found; the metrics are at /metrics\n"),
    }
}

/// A label value, escaped (backslash, double quote, newline).
fn escape(v: &str) -> String {
    v.replace('\\', "\\\\").replace('"', "\\\"").replace('\n', "\\n")
}

fn seconds(ns: u64) -> f64 {
    ns as f64 / 1e9
}

fn family(out: &mut String, name: &str, kind: &str, help: &str) {
    let _ = writeln!(out, "# HELP {name} {help}\n# TYPE {name} {kind}");
}

fn labeled<'a>(out: &mut String, name: &str, label: &str, values: impl Iterator<Item = (&'a str, u64)>) {
    for (v, n) in values {
        let _ = writeln!(out, "{name}{{{label}=\"{v}\"}} {n}");
    }
}

fn quantiles(out: &mut String, name: &str, l: &Latency) {
    for (q, v) in [("50", l.p50), ("90", l.p90), ("99", l.p99), ("99.9", l.p999), ("max", l.max)] {
        let _ = writeln!(out, "{name}{{percentile=\"{q}\"}} {}", seconds(v));
    }
}

/// The Prometheus text of `snap`.
pub fn render(snap: &Snapshot, info: &Info) -> String {
    let d = &snap.daemon;
    let mut o = String::with_capacity(8192 + 600 * snap.clients.len());
    family(&mut o, "sgpd_build_info", "gauge", "What this sgpd is and serves (always 1).");
    let (serves, name, hash) = match &info.serves {
        Serves::Physics(p) => ("physics", p.name.as_str(), p.hash.to_string()),
        Serves::Echo => ("echo", "", String::new()),
    };
    let _ = writeln!(
        o,
        "sgpd_build_info{{version=\"{}\",wire_version=\"{}\",service=\"{}\",serves=\"{serves}\",platform=\"{}\",platform_hash=\"{hash}\"}} 1",
        env!("CARGO_PKG_VERSION"),
        sgp_ipc::wire::WIRE_VERSION,
        escape(&info.service),
        escape(name)
    );
    family(&mut o, "sgpd_uptime_seconds", "gauge", "Time since the request loop started.");
    let _ = writeln!(o, "sgpd_uptime_seconds {}", seconds(d.uptime_ns));
    family(&mut o, "sgpd_cpu_seconds_total", "counter", "CPU time of the daemon process, all threads.");
    let _ = writeln!(o, "sgpd_cpu_seconds_total {}", seconds(d.cpu_time_ns));
    family(&mut o, "sgpd_stats_period_seconds", "gauge", "How often the live statistics are refreshed.");
    let _ = writeln!(o, "sgpd_stats_period_seconds {}", seconds(d.period_ns));
    // The counters by slot: (name, help, label, the slots, each slot's label value).
    type SlotName = fn(usize) -> Option<&'static str>;
    let by_slot: [(&str, &str, &str, &[u64], SlotName); 4] = [
        (
            "sgpd_requests_total",
            "Requests (windows of samples) answered, by kind.",
            "kind",
            &d.requests_by_kind,
            kind_slot_name,
        ),
        ("sgpd_kind_samples_total", "Samples answered, by request kind.", "kind", &d.samples_by_kind, kind_slot_name),
        ("sgpd_samples_total", "Samples answered, by status.", "status", &d.samples_by_status, status_slot_name),
        (
            "sgpd_limit_warnings_total",
            "Samples answered with a design limit broken, by limit.",
            "limit",
            &d.warnings_by_limit,
            limit_slot_name,
        ),
    ];
    for (name, help, label, slots, slot_name) in by_slot {
        family(&mut o, name, "counter", help);
        labeled(&mut o, name, label, slots.iter().enumerate().filter_map(|(i, &n)| slot_name(i).map(|v| (v, n))));
    }
    for (name, help, v) in [
        ("sgpd_unanswered_requests_total", "Requests taken but not answered (client gone mid-request).", d.unanswered),
        ("sgpd_receive_errors_total", "iceoryx2 receive errors.", d.receive_errors),
        ("sgpd_blocking_waits_total", "Times the request loop blocked on its listener.", d.blocking_waits),
        (
            "sgpd_dropped_records_total",
            "Requests counted but missing from service times and client rows (ring full).",
            d.dropped_records,
        ),
    ] {
        family(&mut o, name, "counter", help);
        let _ = writeln!(o, "{name} {v}");
    }
    family(&mut o, "sgpd_wakeups_total", "counter", "Wake-ups of blocked clients, by result.");
    labeled(&mut o, "sgpd_wakeups_total", "result", [("sent", d.notifies), ("failed", d.notify_failures)].into_iter());
    family(
        &mut o,
        "sgpd_request_thread_allocations_total",
        "counter",
        "Heap allocations on the request thread since the loop started, by whose code (sgp must stay 0).",
    );
    let by = [("sgp", d.allocations_sgp), ("iceoryx2", d.allocations_iceoryx2)];
    labeled(&mut o, "sgpd_request_thread_allocations_total", "by", by.into_iter());
    family(&mut o, "sgpd_service_time_seconds", "histogram", "Service time of a request, since start.");
    let mut cumulative = 0;
    for (i, n) in d.buckets_total.iter().enumerate() {
        cumulative += n;
        match BUCKET_BOUNDS_NS.get(i) {
            Some(b) => {
                let _ = writeln!(o, "sgpd_service_time_seconds_bucket{{le=\"{}\"}} {cumulative}", seconds(*b));
            }
            None => {
                let _ = writeln!(o, "sgpd_service_time_seconds_bucket{{le=\"+Inf\"}} {cumulative}");
            }
        }
    }
    let _ = writeln!(o, "sgpd_service_time_seconds_sum {}", seconds(d.service_total.sum));
    let _ = writeln!(o, "sgpd_service_time_seconds_count {cumulative}");
    family(
        &mut o,
        "sgpd_service_time_last_period_seconds",
        "gauge",
        "Service-time percentiles over the last statistics period (and its maximum); 0 without requests.",
    );
    quantiles(&mut o, "sgpd_service_time_last_period_seconds", &d.service_period);
    family(
        &mut o,
        "sgpd_round_trip_seconds",
        "summary",
        "Round trip of a request, the client's send to its receive, since start (clients of the state page: Rust, C, C++).",
    );
    let rt = &d.round_trip_total;
    for (q, v) in [("0.5", rt.p50), ("0.9", rt.p90), ("0.99", rt.p99), ("0.999", rt.p999)] {
        let _ = writeln!(o, "sgpd_round_trip_seconds{{quantile=\"{q}\"}} {}", seconds(v));
    }
    let _ = writeln!(o, "sgpd_round_trip_seconds_sum {}", seconds(rt.sum));
    let _ = writeln!(o, "sgpd_round_trip_seconds_count {}", rt.count);
    family(
        &mut o,
        "sgpd_round_trip_last_period_seconds",
        "gauge",
        "Round-trip percentiles over the last statistics period (and its maximum); 0 without requests.",
    );
    quantiles(&mut o, "sgpd_round_trip_last_period_seconds", &d.round_trip_period);
    family(&mut o, "sgpd_clients", "gauge", "Client rows (gone ones included until dropped).");
    let _ = writeln!(o, "sgpd_clients {}", snap.clients.len());
    family(&mut o, "sgpd_max_clients", "gauge", "--max-clients.");
    let _ = writeln!(o, "sgpd_max_clients {}", d.max_clients);
    client_families(&mut o, snap);
    o
}

fn client_families(o: &mut String, snap: &Snapshot) {
    let label = |r: &stats_wire::ClientStats| format!("client=\"{:032x}\",pid=\"{}\"", stats_wire::whole(r.id), r.pid);
    for (name, kind, help) in [
        ("sgpd_client_requests_total", "counter", "Requests answered, per client."),
        ("sgpd_client_samples_total", "counter", "Samples answered, per client."),
        ("sgpd_client_failed_samples_total", "counter", "Samples answered with a status other than ok, per client."),
        ("sgpd_client_limit_warnings_total", "counter", "Samples answered with a design limit broken, per client."),
        ("sgpd_client_last_request_age_seconds", "gauge", "Time since the client's last request was answered."),
        ("sgpd_client_blocks", "gauge", "1 when the client blocks on a listener for its answers, 0 when it spins."),
    ] {
        family(o, name, kind, help);
        for r in &snap.clients {
            let value = match name {
                "sgpd_client_requests_total" => r.requests.to_string(),
                "sgpd_client_samples_total" => r.samples.to_string(),
                "sgpd_client_failed_samples_total" => (r.samples - r.samples_by_status[0].min(r.samples)).to_string(),
                "sgpd_client_limit_warnings_total" => r.warnings.to_string(),
                "sgpd_client_last_request_age_seconds" if r.last_request_age_ns == stats_wire::NEVER => "NaN".into(),
                "sgpd_client_last_request_age_seconds" => seconds(r.last_request_age_ns).to_string(),
                _ => r.blocks.to_string(),
            };
            let _ = writeln!(o, "{name}{{{}}} {value}", label(r));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn addresses_parse_with_loopback_for_a_port() {
        assert_eq!(parse_addr("9464").unwrap(), "127.0.0.1:9464".parse().unwrap());
        assert_eq!(parse_addr("0.0.0.0:1234").unwrap(), "0.0.0.0:1234".parse().unwrap());
        assert_eq!(parse_addr("[::1]:9").unwrap(), "[::1]:9".parse().unwrap());
        assert!(parse_addr("localhost").unwrap_err().contains("HOST:PORT"));
    }

    #[test]
    fn the_text_has_every_family_once_and_cumulative_buckets() {
        let mut d = DaemonStats { requests: 5, ..DaemonStats::default() };
        d.requests_by_kind[0] = 5;
        d.buckets_total[0] = 2;
        d.buckets_total[3] = 3;
        d.service_total.sum = 4_000;
        d.round_trip_total =
            Latency { count: 3, p50: 2_000, p90: 3_000, p99: 3_000, p999: 3_000, max: 3_000, sum: 6_000 };
        let row = stats_wire::ClientStats { requests: 5, samples: 7, pid: 42, ..Default::default() };
        let text =
            render(&Snapshot { daemon: d, clients: vec![row] }, &Info { service: "a\"b".into(), serves: Serves::Echo });
        assert!(text.contains("sgpd_requests_total{kind=\"inverse\"} 5\n"), "{text}");
        assert!(text.contains("sgpd_service_time_seconds_bucket{le=\"0.00000025\"} 2\n"), "{text}");
        assert!(text.contains("sgpd_service_time_seconds_bucket{le=\"+Inf\"} 5\n"), "{text}");
        assert!(text.contains("sgpd_service_time_seconds_count 5\n"));
        assert!(text.contains("service=\"a\\\"b\""));
        assert!(text.contains("sgpd_round_trip_seconds{quantile=\"0.5\"} 0.000002\n"), "{text}");
        assert!(text.contains("sgpd_round_trip_seconds_count 3\n"), "{text}");
        assert!(text.contains("sgpd_client_samples_total{client=\"00000000000000000000000000000000\",pid=\"42\"} 7\n"));
        assert!(text.contains(
            "sgpd_client_last_request_age_seconds{client=\"00000000000000000000000000000000\",pid=\"42\"} NaN\n"
        ));
        let mut types: Vec<&str> = text.lines().filter(|l| l.starts_with("# TYPE ")).collect();
        let n = types.len();
        types.dedup();
        assert_eq!(types.len(), n);
    }

    #[test]
    fn docs_metrics_md_lists_every_family() {
        let doc = include_str!("../../docs/metrics.md");
        let text = render(
            &Snapshot { daemon: DaemonStats::default(), clients: Vec::new() },
            &Info { service: "s".into(), serves: Serves::Echo },
        );
        for l in text.lines().filter_map(|l| l.strip_prefix("# TYPE ")) {
            let (name, kind) = l.split_once(' ').unwrap();
            assert!(
                doc.contains(&format!("| `{name}` | {kind}")),
                "docs/metrics.md lacks the row of `{name}` ({kind})"
            );
        }
    }

    #[test]
    fn bad_requests_get_an_answer_not_a_panic() {
        let shared = SharedSnapshot::default();
        let info = Info { service: "s".into(), serves: Serves::Echo };
        let status =
            |head: &[u8]| String::from_utf8(answer(head, &shared, &info)).unwrap().lines().next().unwrap().to_string();
        assert_eq!(status(b"GET /metrics HTTP/1.1"), "HTTP/1.1 200 OK");
        assert_eq!(status(b"GET /nope HTTP/1.1"), "HTTP/1.1 404 Not Found");
        assert_eq!(status(b"POST /metrics HTTP/1.1"), "HTTP/1.1 405 Method Not Allowed");
        assert_eq!(status(b"\xff\xfe garbage"), "HTTP/1.1 400 Bad Request");
        assert_eq!(status(b"GET"), "HTTP/1.1 400 Bad Request");
        assert_eq!(status(b""), "HTTP/1.1 400 Bad Request");
    }
}
