//! What the examples share: starting a daemon when none runs, the
//! summary a motion controller hands to `fan_in` (counts and a lossless
//! histogram, in a small text file), and the exit code of a run.

use std::fmt;
use std::path::Path;
use std::time::Duration;

use hdrhistogram::Histogram;
use sgp_client::counts::RunCounts;
use sgp_client::spawn::{server_present, DaemonChild};
use sgp_ipc::latency::{new_histogram, read_counts, write_counts, Percentiles};
use sgp_ipc::wait::WaitPolicy;

/// Returns None when a daemon serves `service`; otherwise starts one (and
/// says so on stderr), stopped when the returned value is dropped.
pub fn ensure_daemon(service: &str, wait: WaitPolicy) -> Result<Option<DaemonChild>, String> {
    ensure_daemon_with(service, wait, &[])
}

/// [`ensure_daemon`], a daemon it starts also given `extra` arguments
/// (`--platform`, `--cue-rate`).
pub fn ensure_daemon_with(service: &str, wait: WaitPolicy, extra: &[&str]) -> Result<Option<DaemonChild>, String> {
    if server_present(service) {
        return Ok(None);
    }
    let mut args = wait.to_args().to_vec();
    args.extend(extra.iter().map(|a| a.to_string()));
    eprintln!("no sgpd serves `{service}`: starting one (sgpd --service {service} {}) for this run", args.join(" "));
    DaemonChild::spawn(service, &args, true, Duration::from_secs(10)).map(Some).map_err(|e| e.to_string())
}

/// The exit code of an example: 0; 5 (`sgp_ipc::exit::WRONG_ANSWERS`) when
/// the run is not valid (an answer lost, duplicated, mis-routed or wrong);
/// 1 for any other error (printed), as before.
pub fn exit_code(result: Result<RunSummary, String>) -> std::process::ExitCode {
    match result {
        Ok(s) => match s.counts.verdict() {
            Ok(()) => std::process::ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("error: {}: {e}", s.name);
                std::process::ExitCode::from(sgp_client::counts::InvalidRun::EXIT_CODE)
            }
        },
        Err(e) => {
            eprintln!("error: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}

/// What one controller run counted: the [`RunCounts`] of every sgp run
/// (`sent` is the number of cycles, one request each) and the round trip.
#[derive(Debug, Clone)]
pub struct RunSummary {
    /// Its name.
    pub name: String,
    /// The counts.
    pub counts: RunCounts,
    /// Round trip (ns), from each cycle's due time.
    pub rtt: Histogram<u64>,
}

/// The JSON form of a [`RunSummary`] (`--json`): name, counts, percentiles.
#[derive(Debug, serde::Serialize)]
struct SummaryJson<'a> {
    name: &'a str,
    #[serde(flatten)]
    counts: &'a RunCounts,
    round_trip: Percentiles,
}

impl RunSummary {
    /// An empty summary.
    pub fn new(name: &str) -> Self {
        Self { name: name.to_string(), counts: RunCounts::default(), rtt: new_histogram() }
    }

    /// Adds another run (for the merged report).
    pub fn add(&mut self, o: &RunSummary) {
        self.counts.add(&o.counts);
        let _ = self.rtt.add(&o.rtt); // same bounds: cannot fail
    }

    /// Writes it to `path`: the name, the counts' `key=value` line, the histogram.
    pub fn save(&self, path: &Path) -> std::io::Result<()> {
        let mut buf = Vec::new();
        use std::io::Write;
        writeln!(buf, "name {}", self.name)?;
        writeln!(buf, "{}", self.counts)?;
        write_counts(&mut buf, &self.rtt)?;
        std::fs::write(path, buf)
    }

    /// Reads what [`RunSummary::save`] wrote.
    pub fn load(path: &Path) -> Result<Self, String> {
        let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let bad = |what: &str| format!("{}: {what}", path.display());
        let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l));
        let name = lines.next().and_then(|(_, l)| l.strip_prefix("name ")).ok_or_else(|| bad("no name line"))?;
        let mut s = RunSummary::new(name);
        let counts = lines.next().map(|(_, l)| l).ok_or_else(|| bad("no counts line"))?;
        let (counts, rest) = RunCounts::parse_kv(counts).map_err(|e| bad(&e.to_string()))?;
        if let Some((k, _)) = rest.iter().find(|(k, _)| k != "failed") {
            return Err(bad(&format!("unknown count `{k}`")));
        }
        s.counts = counts;
        s.rtt = read_counts(&mut lines).map_err(|e| bad(&e.to_string()))?;
        Ok(s)
    }

    /// The JSON form: name, the counts, the round-trip percentiles (ns).
    pub fn to_json(&self) -> String {
        let j = SummaryJson { name: &self.name, counts: &self.counts, round_trip: Percentiles::of(&self.rtt) };
        serde_json::to_string(&j).unwrap_or_default()
    }
}

impl fmt::Display for RunSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let p = Percentiles::of(&self.rtt);
        let us = |ns: u64| ns as f64 / 1000.0;
        let c = &self.counts;
        writeln!(
            f,
            "{}: {} cycles; round trip from the due time (us): p50 {:.2}  p90 {:.2}  p99 {:.2}  p99.9 {:.2}  max {:.2}  mean {:.2}",
            self.name,
            c.sent,
            us(p.p50),
            us(p.p90),
            us(p.p99),
            us(p.p999),
            us(p.max),
            p.mean / 1000.0
        )?;
        writeln!(
            f,
            "  deadline misses: {} answers over budget, {} cycles started late; {} lost, {} mis-routed, {} failed status",
            c.late_responses,
            c.late_starts,
            c.lost,
            c.misrouted,
            c.failed()
        )?;
        write!(f, "  counts: {c}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summaries_round_trip_and_merge() {
        let mut a = RunSummary::new("controller 1");
        a.counts.sent = 3;
        a.counts.late_starts = 1;
        for v in [1_000u64, 2_000, 300_000] {
            sgp_ipc::latency::record(&mut a.rtt, v);
        }
        let path = std::env::temp_dir().join(format!("sgp-example-summary-{}.txt", std::process::id()));
        a.save(&path).unwrap();
        let b = RunSummary::load(&path).unwrap();
        let _ = std::fs::remove_file(&path);
        assert_eq!((b.name.as_str(), b.counts.sent, b.counts.late_starts), ("controller 1", 3, 1));
        assert_eq!(Percentiles::of(&b.rtt), Percentiles::of(&a.rtt));
        let mut m = RunSummary::new("all");
        m.add(&a);
        m.add(&b);
        assert_eq!((m.counts.sent, m.rtt.len()), (6, 6));
        assert!(m.to_string().contains("2 cycles started late"));
        let json: serde_json::Value = serde_json::from_str(&m.to_json()).unwrap();
        assert_eq!(
            (json["name"].as_str(), json["sent"].as_u64(), json["late_starts"].as_u64()),
            (Some("all"), Some(6), Some(2))
        );
    }
}
