//! `sgp bench --scrape PERIOD`: a Prometheus-like scraper of the daemon's
//! `--metrics` endpoint, on a thread of the bench's parent process, that
//! runs during the blocks of the `scraped` target only.
//!
//! Every PERIOD (and once at the start of each scraped block) it GETs
//! `/metrics` over plain HTTP/1.1 (one connection per scrape, as
//! Prometheus without keep-alive), checks the status (200), the length
//! and that every line of the body is one of the text format's (a
//! `# HELP`/`# TYPE` comment or a sample `name{labels} value
//! [timestamp]`), and counts scrapes, bytes, time and failures. Between
//! scraped blocks it waits on a condition variable: no polling, no sleep.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use hdrhistogram::Histogram;
use sgp_ipc::latency::Percentiles;

use super::budget::format_duration;

/// Connect, read and write timeout of one scrape.
pub const SCRAPE_TIMEOUT: Duration = Duration::from_secs(2);

/// What the scraper did over the run.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ScrapeStats {
    /// Scrapes tried (successful and failed).
    pub scrapes: u64,
    /// Scrapes that failed (no connection, not 200, a body that does not parse).
    pub failures: u64,
    /// Body bytes of the successful scrapes.
    pub bytes: u64,
    /// Time of the successful scrapes, connect to the last byte (ns).
    pub busy_ns: u64,
    /// Why the first failed scrape failed.
    pub first_failure: Option<String>,
}

impl ScrapeStats {
    fn ok(&self) -> u64 {
        self.scrapes - self.failures
    }
}

#[derive(Debug, Default)]
struct State {
    /// Scrape now (a scraped block runs).
    active: bool,
    /// End the thread.
    stop: bool,
    /// A scrape is under way.
    busy: bool,
    /// Scrapes since the last resume.
    since_resume: u64,
    stats: ScrapeStats,
}

type Shared = Arc<(Mutex<State>, Condvar)>;

fn lock(shared: &Shared) -> MutexGuard<'_, State> {
    // The state stays consistent even if a holder panicked.
    shared.0.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// The scraper thread, paused until [`Scraper::resume`].
#[derive(Debug)]
pub struct Scraper {
    addr: SocketAddr,
    period: Duration,
    shared: Shared,
    handle: Option<JoinHandle<()>>,
}

impl Scraper {
    /// Checks the endpoint with one scrape (not counted: an address that
    /// serves no metrics is an error before the run, not failures in it),
    /// then starts the thread, paused.
    pub fn start(addr: SocketAddr, period: Duration) -> Result<Self, String> {
        scrape(addr).map_err(|e| format!("http://{addr}/metrics: {e}"))?;
        let shared: Shared = Arc::default();
        let s = shared.clone();
        let handle = std::thread::Builder::new()
            .name("sgp-bench-scraper".into())
            .spawn(move || run(addr, period, &s))
            .map_err(|e| format!("cannot start the scraper thread: {e}"))?;
        Ok(Self { addr, period, shared, handle: Some(handle) })
    }

    /// The endpoint scraped.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// The period.
    pub fn period(&self) -> Duration {
        self.period
    }

    /// Starts scraping: at once, then every period.
    pub fn resume(&self) {
        let mut g = lock(&self.shared);
        g.active = true;
        g.since_resume = 0;
        self.shared.1.notify_all();
    }

    /// Stops scraping; returns once no scrape is under way. A block
    /// shorter than the scraper's wake-up still gets its one scrape: this
    /// waits for it (after the block's measurements, so it costs them nothing).
    pub fn pause(&self) {
        let cv = &self.shared.1;
        let mut g = lock(&self.shared);
        while g.active && g.since_resume == 0 && !g.stop {
            g = cv.wait(g).unwrap_or_else(std::sync::PoisonError::into_inner);
        }
        g.active = false;
        cv.notify_all();
        while g.busy {
            g = cv.wait(g).unwrap_or_else(std::sync::PoisonError::into_inner);
        }
    }

    /// Ends the thread; what it did.
    pub fn finish(mut self) -> ScrapeStats {
        self.stop_thread();
        lock(&self.shared).stats.clone()
    }

    fn stop_thread(&mut self) {
        {
            let mut g = lock(&self.shared);
            g.stop = true;
            self.shared.1.notify_all();
        }
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

impl Drop for Scraper {
    fn drop(&mut self) {
        self.stop_thread();
    }
}

fn run(addr: SocketAddr, period: Duration, shared: &Shared) {
    let cv = &shared.1;
    let mut g = lock(shared);
    loop {
        while !g.active && !g.stop {
            g = cv.wait(g).unwrap_or_else(std::sync::PoisonError::into_inner);
        }
        if g.stop {
            return;
        }
        g.busy = true;
        drop(g);
        let started = Instant::now();
        let result = scrape(addr);
        let took = started.elapsed();
        g = lock(shared);
        g.busy = false;
        g.since_resume += 1;
        let s = &mut g.stats;
        s.scrapes += 1;
        match result {
            Ok(bytes) => {
                s.bytes += bytes as u64;
                s.busy_ns += took.as_nanos() as u64;
            }
            Err(e) => {
                s.failures += 1;
                s.first_failure.get_or_insert(e);
            }
        }
        cv.notify_all();
        // The next scrape is due one period after this one started.
        let due = started + period;
        while g.active && !g.stop {
            let now = Instant::now();
            if now >= due {
                break;
            }
            g = cv.wait_timeout(g, due - now).unwrap_or_else(std::sync::PoisonError::into_inner).0;
        }
    }
}

/// One scrape: GET /metrics, a checked answer; the body's length (bytes).
pub fn scrape(addr: SocketAddr) -> Result<usize, String> {
    let mut s = TcpStream::connect_timeout(&addr, SCRAPE_TIMEOUT).map_err(|e| format!("connect: {e}"))?;
    s.set_read_timeout(Some(SCRAPE_TIMEOUT))
        .and_then(|()| s.set_write_timeout(Some(SCRAPE_TIMEOUT)))
        .map_err(|e| format!("socket: {e}"))?;
    let request = format!("GET /metrics HTTP/1.1\r\nHost: {addr}\r\nAccept: text/plain\r\nConnection: close\r\n\r\n");
    s.write_all(request.as_bytes()).map_err(|e| format!("sending the request: {e}"))?;
    let mut answer = Vec::with_capacity(16 * 1024);
    s.read_to_end(&mut answer).map_err(|e| format!("reading the answer: {e}"))?;
    let body = http_body(&answer)?;
    check_text_format(body)?;
    Ok(body.len())
}

/// The body of an HTTP/1.x answer with status 200 (and a `Content-Length`
/// that matches, when there is one).
pub fn http_body(answer: &[u8]) -> Result<&str, String> {
    let text = std::str::from_utf8(answer).map_err(|_| "the answer is not UTF-8".to_string())?;
    let (head, body) = text.split_once("\r\n\r\n").ok_or_else(|| "the answer has no end of head".to_string())?;
    let mut lines = head.split("\r\n");
    let status = lines.next().unwrap_or_default();
    let mut parts = status.splitn(3, ' ');
    if !parts.next().is_some_and(|v| v.starts_with("HTTP/1.")) {
        return Err(format!("not an HTTP answer: `{status}`"));
    }
    if parts.next() != Some("200") {
        return Err(format!("status `{status}`"));
    }
    for line in lines {
        if let Some((k, v)) = line.split_once(':') {
            if k.trim().eq_ignore_ascii_case("content-length") {
                let n: usize = v.trim().parse().map_err(|_| format!("bad header `{line}`"))?;
                if n != body.len() {
                    return Err(format!("Content-Length {n}, body {} bytes", body.len()));
                }
            }
        }
    }
    Ok(body)
}

fn is_name(s: &str) -> bool {
    let mut c = s.chars();
    c.next().is_some_and(|f| f.is_ascii_alphabetic() || f == '_' || f == ':')
        && c.all(|x| x.is_ascii_alphanumeric() || x == '_' || x == ':')
}

/// Checks that every line of `body` is one of the Prometheus text format's
/// (version 0.0.4): blank, a comment (`# HELP name text`, `# TYPE name
/// kind`, any other `#` line), or a sample `name{l="v",...} value
/// [timestamp]`. The number of samples, at least one.
pub fn check_text_format(body: &str) -> Result<usize, String> {
    let mut samples = 0;
    for (i, line) in body.lines().enumerate() {
        let bad = |why: &str| format!("line {}: {why}: `{line}`", i + 1);
        if line.trim().is_empty() {
            continue;
        }
        if let Some(comment) = line.strip_prefix('#') {
            let f: Vec<&str> = comment.split_whitespace().collect();
            match f.first() {
                Some(&"HELP") if f.len() < 2 || !is_name(f[1]) => return Err(bad("HELP without a metric name")),
                Some(&"TYPE") => {
                    let ok = f.len() == 3
                        && is_name(f[1])
                        && ["counter", "gauge", "histogram", "summary", "untyped"].contains(&f[2]);
                    if !ok {
                        return Err(bad("not `# TYPE name counter|gauge|histogram|summary|untyped`"));
                    }
                }
                _ => {}
            }
            continue;
        }
        let end = line.find(['{', ' ']).ok_or_else(|| bad("a sample without a value"))?;
        if !is_name(&line[..end]) {
            return Err(bad("not a metric name"));
        }
        let mut rest = &line[end..];
        if let Some(labels) = rest.strip_prefix('{') {
            rest = check_labels(labels).map_err(|why| bad(&why))?;
        }
        let mut f = rest.split_whitespace();
        let value = f.next().ok_or_else(|| bad("no value"))?;
        if value.parse::<f64>().is_err() {
            return Err(bad("the value is not a number"));
        }
        if let Some(ts) = f.next() {
            if ts.parse::<i64>().is_err() {
                return Err(bad("the timestamp is not an integer"));
            }
        }
        if f.next().is_some() {
            return Err(bad("more than a value and a timestamp"));
        }
        samples += 1;
    }
    if samples == 0 {
        return Err("the body has no sample".to_string());
    }
    Ok(samples)
}

/// Reads `l="v",...}` (after the `{`); what follows the `}`.
fn check_labels(mut s: &str) -> Result<&str, String> {
    loop {
        if let Some(after) = s.strip_prefix('}') {
            return Ok(after);
        }
        let eq = s.find('=').ok_or("a label without `=`")?;
        if !is_name(s[..eq].trim_start_matches(',')) {
            return Err("not a label name".into());
        }
        let v = s[eq + 1..].strip_prefix('"').ok_or("a label value without quotes")?;
        let mut escaped = false;
        let close = v
            .char_indices()
            .find(|&(_, c)| {
                let end = c == '"' && !escaped;
                escaped = c == '\\' && !escaped;
                end
            })
            .map(|(k, _)| k)
            .ok_or("an unterminated label value")?;
        s = &v[close + 1..];
        s = s.strip_prefix(',').unwrap_or(s);
        if !s.starts_with('}') && s.find('=').is_none() {
            return Err("labels without `}`".into());
        }
    }
}

/// The report's line: the round trip scraped against unscraped at p50 and
/// p99, and what the scraper did.
pub fn report_line(s: &ScrapeStats, period: Duration, unscraped: &Histogram<u64>, scraped: &Histogram<u64>) -> String {
    let (u, c) = (Percentiles::of(unscraped), Percentiles::of(scraped));
    let ratio = |name: &str| match (c.get(name), u.get(name)) {
        (Some(a), Some(b)) if b > 0.0 => format!("{:.3}", a / b),
        _ => "-".to_string(),
    };
    let ok = s.ok();
    let mean = s.busy_ns.checked_div(ok).map_or("-".into(), |ns| format_duration(Duration::from_nanos(ns)));
    let bytes = s.bytes.checked_div(ok).map_or("-".into(), |b| b.to_string());
    let mut line = format!(
        "scraped/unscraped round trip: p50 {} p99 {}; scrapes (GET /metrics every {} in the scraped blocks): {} ({} failed), mean {mean}, {bytes} B per scrape",
        ratio("p50"),
        ratio("p99"),
        format_duration(period),
        s.scrapes,
        s.failures
    );
    if let Some(e) = &s.first_failure {
        line.push_str(&format!("; first failure: {e}"));
    }
    line
}

#[cfg(test)]
mod tests {
    use super::*;

    const BODY: &str = "# HELP sgpd_requests_total Requests.\n# TYPE sgpd_requests_total counter\nsgpd_requests_total{kind=\"inverse\"} 12\nsgpd_uptime_seconds 3.5\nsgpd_x{a=\"q\\\"uo,te\",b=\"\"} NaN 1700000000\nsgpd_y{le=\"+Inf\"} +Inf\n";

    #[test]
    fn the_text_format_is_checked_line_by_line() {
        assert_eq!(check_text_format(BODY), Ok(4));
        for (bad, why) in [
            ("sgpd_a 1 2 3\n", "more than"),
            ("sgpd_a one\n", "not a number"),
            ("9a 1\n", "metric name"),
            ("sgpd_a{k=\"v\" 1\n", "label"),
            ("sgpd_a{k=v} 1\n", "quotes"),
            ("# TYPE sgpd_a meter\n", "TYPE"),
            ("sgpd_a\n", "without a value"),
            ("# HELP x y\n", "no sample"),
            ("<html>not found</html>\n", "metric name"),
        ] {
            let e = check_text_format(bad).unwrap_err();
            assert!(e.contains(why), "{bad:?}: {e}");
        }
    }

    #[test]
    fn http_answers_are_checked() {
        let ok = format!("HTTP/1.1 200 OK\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{BODY}", BODY.len());
        assert_eq!(http_body(ok.as_bytes()), Ok(BODY));
        let e = http_body(b"HTTP/1.1 404 Not Found\r\nContent-Length: 0\r\n\r\n").unwrap_err();
        assert!(e.contains("404"), "{e}");
        let e = http_body(b"HTTP/1.1 200 OK\r\nContent-Length: 99\r\n\r\nshort").unwrap_err();
        assert!(e.contains("Content-Length 99"), "{e}");
        assert!(http_body(b"SSH-2.0-OpenSSH\r\n").is_err());
    }

    /// A one-shot endpoint on loopback: answers each connection with `answer`.
    fn endpoint(answer: &'static str, connections: usize) -> SocketAddr {
        let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        let addr = l.local_addr().unwrap();
        std::thread::spawn(move || {
            for s in l.incoming().take(connections) {
                let mut s = s.unwrap();
                let mut head = Vec::new();
                let mut b = [0u8; 1];
                while !head.ends_with(b"\r\n\r\n") && s.read(&mut b).unwrap() == 1 {
                    head.push(b[0]);
                }
                assert!(head.starts_with(b"GET /metrics HTTP/1.1\r\n"));
                s.write_all(answer.as_bytes()).unwrap();
            }
        });
        addr
    }

    #[test]
    fn the_scraper_scrapes_only_while_resumed() {
        const OK: &str = "HTTP/1.1 200 OK\r\nConnection: close\r\n\r\nsgpd_up 1\n";
        let addr = endpoint(OK, 100);
        let s = Scraper::start(addr, Duration::from_millis(1)).unwrap();
        s.resume();
        s.pause();
        let after_first = lock(&s.shared).stats.scrapes;
        assert!(after_first >= 1);
        // Paused: nothing more, however long.
        std::thread::sleep(Duration::from_millis(20));
        assert_eq!(lock(&s.shared).stats.scrapes, after_first);
        s.resume();
        s.pause();
        let st = s.finish();
        assert!(st.scrapes > after_first, "{st:?}");
        assert_eq!((st.failures, st.bytes), (0, 10 * st.scrapes), "{st:?}");
    }

    #[test]
    fn a_failing_endpoint_is_counted_and_a_missing_one_refused() {
        let addr = endpoint("HTTP/1.1 500 Oops\r\n\r\n", 1);
        assert!(Scraper::start(addr, Duration::from_millis(1)).unwrap_err().contains("500"));
        const OK: &str = "HTTP/1.1 200 OK\r\n\r\nsgpd_up 1\n";
        let addr = endpoint(OK, 1);
        let s = Scraper::start(addr, Duration::from_millis(1)).unwrap();
        s.resume();
        s.pause();
        let st = s.finish();
        assert!(st.failures >= 1 && st.first_failure.is_some(), "{st:?}");
    }
}
