//! The report of a bench run: the percentile tables per client and merged,
//! the daemon/raw ratio, throughput, deadline misses, response accounting,
//! allocations, and the `.hgrm` files.

use super::error::RunError;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use hdrhistogram::Histogram;
use sgp_ipc::latency::{write_hgrm, Percentiles, LEVELS};

use super::budget::format_duration;
use super::harness::{Recorder, Target};
use super::result::ClientResult;
use sgp_client::pacing::late_threshold;
use sgp_client::pacing::Pacing;

/// Every client's results and their merge, per target.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// Per client, in client order.
    pub clients: Vec<ClientResult>,
    /// Merged over the clients, per target measured.
    pub merged: Vec<(Target, Recorder)>,
}

impl Outcome {
    /// Merges `clients` (off the hot path).
    pub fn new(mut clients: Vec<ClientResult>, targets: &[Target]) -> Self {
        clients.sort_by_key(|c| c.client);
        let origin = clients.iter().flat_map(|c| &c.targets).map(|(_, r)| r.series.origin_ns).next().unwrap_or(0);
        let merged = targets
            .iter()
            .map(|&t| {
                let mut m = Recorder::new(origin);
                for r in clients.iter().filter_map(|c| c.get(t)) {
                    m.add(r);
                }
                (t, m)
            })
            .collect();
        Self { clients, merged }
    }

    /// The merged recorder of `t`.
    pub fn get(&self, t: Target) -> Option<&Recorder> {
        self.merged.iter().find(|(x, _)| *x == t).map(|(_, r)| r)
    }
}

/// `ratio daemon/raw: p50 1.08 p90 1.10 ... max 0.95`.
pub fn ratio_line(daemon: &Histogram<u64>, raw: &Histogram<u64>) -> String {
    ratio("ratio daemon/raw:", daemon, raw)
}

/// `LABEL p50 a/b p90 a/b ... max a/b` (`-` where b is 0).
pub fn ratio(label: &str, a: &Histogram<u64>, b: &Histogram<u64>) -> String {
    let (d, r) = (Percentiles::of(a), Percentiles::of(b));
    let mut s = String::from(label);
    for name in LEVELS.iter().map(|(n, _)| *n).chain(["max"]) {
        let (a, b) = (d.get(name).unwrap_or(0.0), r.get(name).unwrap_or(0.0));
        if b > 0.0 {
            let _ = write!(s, " {name} {:.2}", a / b);
        } else {
            let _ = write!(s, " {name} -");
        }
    }
    s
}

const LABEL: usize = 36;

fn row(out: &mut String, label: &str, h: &Histogram<u64>) {
    let _ = writeln!(out, "{label:<LABEL$}{}", Percentiles::of(h).row());
}

/// What the report says besides the measurements.
#[derive(Debug, Clone)]
pub struct Context {
    /// The first lines: what ran.
    pub title: String,
    /// Closed loop or a rate.
    pub pacing: Pacing,
    /// Show the uncorrected rows.
    pub uncorrected: bool,
    /// The deadline of the misses.
    pub deadline: Option<std::time::Duration>,
    /// The allocation line of each server this run started (from its
    /// `--stats-json` summary).
    pub server_allocations: Vec<(Target, String)>,
    /// The offline line: the daemon's handler on the same windows in this
    /// process, when measured.
    pub offline: Option<String>,
    /// `--scrape`: the scraped/unscraped ratios and what the scraper did.
    pub scrape: Option<String>,
}

/// The text report.
pub fn render(ctx: &Context, o: &Outcome) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "{}", ctx.title);
    let _ = match ctx.pacing {
        Pacing::ClosedLoop => writeln!(
            s,
            "closed loop: each request goes when the previous answer is back; latency from the actual send"
        ),
        Pacing::Rate { hz, .. } => writeln!(
            s,
            "paced at {hz} Hz per client: latency from the intended send time (corrected for coordinated omission, as wrk2 does){}",
            if ctx.uncorrected { "; `uncorrected` rows: from the actual send" } else { "" }
        ),
    };
    let multi = o.clients.len() > 1;
    let _ = writeln!(s);
    let _ = writeln!(s, "{:<LABEL$}{}", "latency (us)", Percentiles::header());
    for (t, m) in &o.merged {
        let name = t.name();
        let merged = if multi { ", merged" } else { "" };
        row(&mut s, &format!("{name} round trip{merged}"), &m.rtt);
        if multi {
            for c in &o.clients {
                if let Some(r) = c.get(*t) {
                    row(&mut s, &format!("  client {}", c.client), &r.rtt);
                }
            }
        }
        if ctx.uncorrected {
            row(&mut s, &format!("{name} round trip, uncorrected"), &m.rtt_uncorrected);
        }
        if t.is_daemon() {
            row(&mut s, &format!("{name} service time (in response)"), &m.service);
        }
        row(&mut s, &format!("{name} IPC (round trip - service)"), &m.ipc);
    }
    let _ = writeln!(s);
    if let (Some(d), Some(r)) = (o.get(Target::Daemon), o.get(Target::Raw)) {
        let _ = writeln!(s, "{}", ratio_line(&d.rtt, &r.rtt));
        // What the daemon adds besides its solve: its IPC part against the bare round trip.
        let _ = writeln!(s, "{}", ratio("ratio daemon IPC (round trip - service time)/raw:", &d.ipc, &r.rtt));
    }
    if let Some(line) = &ctx.scrape {
        let _ = writeln!(s, "{line}");
    }
    // Samples/s first, so that `throughput: N samples/s` reads the first target's.
    let mut throughput = Vec::new();
    for (t, _) in &o.merged {
        let per: Vec<String> = o
            .clients
            .iter()
            .filter_map(|c| c.get(*t).map(|r| format!("client {} {:.0}", c.client, r.counts.rate())))
            .collect();
        let mine = || o.clients.iter().filter_map(|c| c.get(*t));
        let total: f64 = mine().map(|r| r.counts.rate()).sum();
        let requests: f64 = mine().map(|r| r.counts.request_rate()).sum();
        let detail = if multi { format!("; {}", per.join(", ")) } else { String::new() };
        throughput.push(format!("{total:.0} samples/s ({}: {requests:.0} requests/s{detail})", t.name()));
    }
    let _ = writeln!(s, "throughput: {}", throughput.join("; "));
    if let Some(line) = &ctx.offline {
        let _ = writeln!(s, "{line}");
    }
    let misses: Vec<String> = o
        .merged
        .iter()
        .map(|(t, m)| {
            let (c, r) = (&m.counts, &m.counts.run);
            let pct = if c.requests > 0 { 100.0 * r.late_responses as f64 / c.requests as f64 } else { 0.0 };
            let mut x = format!("{} {} of {} ({pct:.3} %)", t.name(), r.late_responses, c.requests);
            if let Some(p) = ctx.pacing.period() {
                let _ = write!(
                    x,
                    ", late starts {} (> {} after due), largest start lag {}",
                    r.late_starts,
                    format_duration(late_threshold(p)),
                    format_duration(std::time::Duration::from_nanos(c.max_start_lag_ns))
                );
            }
            x
        })
        .collect();
    match ctx.deadline {
        Some(d) => {
            let _ = writeln!(
                s,
                "deadline misses (answer later than {} after due): {}",
                format_duration(d),
                misses.join("; ")
            );
        }
        None => {
            let _ = writeln!(s, "deadline misses: not counted (closed loop without --deadline or a max budget)");
        }
    }
    for (t, m) in &o.merged {
        let c = &m.counts.run;
        let _ = writeln!(
            s,
            "responses ({}): {} samples sent in {} requests, {} ok, {} failed status, {} lost (no answer within the timeout), {} mis-routed",
            t.name(),
            c.sent,
            m.counts.requests,
            c.ok(),
            c.failed(),
            c.lost,
            c.misrouted
        );
    }
    for (t, m) in &o.merged {
        let c = &m.counts;
        let per = |n: u64| if c.requests > 0 { n as f64 / c.requests as f64 } else { 0.0 };
        let _ = writeln!(
            s,
            "client heap allocations per request ({}, measured loop): sgp {} ({:.3}), iceoryx2 {} ({:.3})",
            t.name(),
            c.allocs_ours,
            per(c.allocs_ours),
            c.allocs_theirs,
            per(c.allocs_theirs)
        );
    }
    for (t, line) in &ctx.server_allocations {
        let who = match t {
            Target::Daemon | Target::Scraped => "sgpd",
            Target::Raw => "sgpd --echo",
        };
        let _ = writeln!(s, "{} ({who}: {line})", t.name());
    }
    s
}

/// Writes the `.hgrm` files into `dir` (created); returns their paths.
/// Per target T: `T-rtt.hgrm` (merged round trip), `T-rtt-client<i>.hgrm`
/// (several clients), `T-rtt-uncorrected.hgrm` (paced), `T-service.hgrm`
/// (daemon), `T-ipc.hgrm`.
pub fn write_hgrms(dir: &Path, o: &Outcome, paced: bool) -> Result<Vec<PathBuf>, RunError> {
    std::fs::create_dir_all(dir).map_err(|source| RunError::Hgrm { path: dir.to_path_buf(), source })?;
    let mut written = Vec::new();
    let mut put = |name: String, h: &Histogram<u64>| -> Result<(), RunError> {
        let path = dir.join(name);
        let mut buf = Vec::new();
        let written_ok = write_hgrm(&mut buf, h, 1000.0).and_then(|()| std::fs::write(&path, buf));
        written_ok.map_err(|source| RunError::Hgrm { path: path.clone(), source })?;
        written.push(path);
        Ok(())
    };
    for (t, m) in &o.merged {
        let n = t.name();
        put(format!("{n}-rtt.hgrm"), &m.rtt)?;
        if o.clients.len() > 1 {
            for c in &o.clients {
                if let Some(r) = c.get(*t) {
                    put(format!("{n}-rtt-client{}.hgrm", c.client), &r.rtt)?;
                }
            }
        }
        if paced {
            put(format!("{n}-rtt-uncorrected.hgrm"), &m.rtt_uncorrected)?;
        }
        if t.is_daemon() {
            put(format!("{n}-service.hgrm"), &m.service)?;
        }
        put(format!("{n}-ipc.hgrm"), &m.ipc)?;
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;
    use sgp_ipc::latency::{read_hgrm, record};

    fn client(i: usize, offset_ns: u64) -> ClientResult {
        let mut targets = Vec::new();
        for (t, scale) in [(Target::Daemon, 2u64), (Target::Raw, 1)] {
            let mut r = Recorder::new(0);
            for v in 1..=1000u64 {
                let ns = (v * 10 + offset_ns) * scale;
                record(&mut r.rtt, ns);
                record(&mut r.rtt_uncorrected, ns);
                record(&mut r.service, 100);
                record(&mut r.ipc, ns.saturating_sub(100));
            }
            // 1000 requests of 4 samples.
            r.counts.requests = 1000;
            r.counts.run.sent = 4000;
            for _ in 0..4000 {
                r.counts.run.answer(0);
            }
            r.counts.busy_ns = 1_000_000_000;
            targets.push((t, r));
        }
        ClientResult { client: i, targets }
    }

    #[test]
    fn merged_percentiles_and_the_ratio() {
        let o = Outcome::new(vec![client(2, 5), client(1, 0)], &[Target::Daemon, Target::Raw]);
        assert_eq!(o.clients[0].client, 1);
        let d = o.get(Target::Daemon).unwrap();
        assert_eq!(d.rtt.len(), 2000);
        assert_eq!((d.counts.run.sent, d.counts.requests), (8000, 2000));
        let p = Percentiles::of(&d.rtt);
        assert!((p.p50 as f64 - 10_010.0).abs() <= 10.0, "{}", p.p50); // the 1000th of 20, 30, ..., 20010 ns
        assert!((p.max as f64 - 20_010.0).abs() <= 20.0, "{}", p.max);
        let line = ratio_line(&d.rtt, &o.get(Target::Raw).unwrap().rtt);
        assert!(line.starts_with("ratio daemon/raw: p50 2.00 p90 2.00 p99 2.00 p99.9 2.00"), "{line}");
        assert!(line.ends_with("max 2.00"), "{line}");
        assert_eq!(
            ratio_line(&d.rtt, &new_empty()),
            "ratio daemon/raw: p50 - p90 - p99 - p99.9 - p99.99 - p99.999 - max -"
        );
    }

    fn new_empty() -> Histogram<u64> {
        sgp_ipc::latency::new_histogram()
    }

    #[test]
    fn the_report_shows_every_client_and_the_accounting() {
        let o = Outcome::new(vec![client(1, 0), client(2, 5)], &[Target::Daemon, Target::Raw]);
        let ctx = Context {
            title: "sgp bench: test".into(),
            pacing: Pacing::rate(1000.0).unwrap(),
            uncorrected: true,
            deadline: Some(std::time::Duration::from_millis(1)),
            server_allocations: vec![(Target::Daemon, "sgp 0".into())],
            offline: Some("offline: 9 samples/s".into()),
            scrape: None,
        };
        let text = render(&ctx, &o);
        for want in [
            "daemon round trip, merged",
            "  client 2",
            "raw round trip, uncorrected",
            "daemon service time",
            "ratio daemon/raw: p50 2.00",
            "ratio daemon IPC (round trip - service time)/raw: p50 ",
            "throughput: 8000 samples/s (daemon: 2000 requests/s; client 1 4000, client 2 4000); 8000 samples/s (raw: ",
            "\noffline: 9 samples/s\n",
            "deadline misses (answer later than 1 ms after due): daemon 0 of 2000 (0.000 %), late starts 0 (> 100 us after due)",
            "responses (daemon): 8000 samples sent in 2000 requests, 8000 ok, 0 failed status, 0 lost",
            "client heap allocations per request (daemon, measured loop): sgp 0 (0.000), iceoryx2 0 (0.000)",
            "daemon (sgpd: sgp 0)",
        ] {
            assert!(text.contains(want), "report lacks `{want}`:\n{text}");
        }
        // The merged row: p50 10.01 us (bucket top 10.015), count 2000.
        let merged = text.lines().find(|l| l.starts_with("daemon round trip, merged")).unwrap();
        let cols: Vec<&str> = merged[LABEL..].split_whitespace().collect();
        assert_eq!(cols[0], "10.02"); // 10.015 us, within the resolution
        assert_eq!(cols[9], "2000");
    }

    #[test]
    fn hgrm_files_parse_back() {
        let o = Outcome::new(vec![client(1, 0), client(2, 5)], &[Target::Daemon, Target::Raw]);
        let dir = std::env::temp_dir().join(format!("sgp-report-test-{}", std::process::id()));
        let files = write_hgrms(&dir, &o, true).unwrap();
        let names: Vec<String> = files.iter().map(|p| p.file_name().unwrap().to_string_lossy().into_owned()).collect();
        for want in [
            "daemon-rtt.hgrm",
            "daemon-rtt-client2.hgrm",
            "daemon-service.hgrm",
            "raw-rtt-uncorrected.hgrm",
            "raw-ipc.hgrm",
        ] {
            assert!(names.iter().any(|n| n == want), "{names:?} lacks {want}");
        }
        assert!(!names.iter().any(|n| n == "raw-service.hgrm"));
        let parsed = read_hgrm(&std::fs::read_to_string(dir.join("daemon-rtt.hgrm")).unwrap()).unwrap();
        assert_eq!(parsed.total_count, 2000);
        assert!((parsed.max - 20.01).abs() < 0.03, "{}", parsed.max);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
