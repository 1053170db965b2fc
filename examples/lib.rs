//! What the two examples share: starting a daemon when none runs, and the
//! summary a motion controller hands to `fan_in` (counts and a lossless
//! histogram, in a small text file).

use std::fmt;
use std::path::Path;
use std::time::Duration;

use hdrhistogram::Histogram;
use sgp_client::spawn::{server_present, DaemonChild};
use sgp_ipc::latency::{new_histogram, read_counts, write_counts, Percentiles};
use sgp_ipc::wait::WaitPolicy;

/// Returns None when a daemon serves `service`; otherwise starts one (and
/// says so on stderr), stopped when the returned value is dropped.
pub fn ensure_daemon(service: &str, wait: WaitPolicy) -> Result<Option<DaemonChild>, String> {
    if server_present(service) {
        return Ok(None);
    }
    let args = wait.to_args();
    eprintln!("no sgpd serves `{service}`: starting one (sgpd --service {service} {}) for this run", args.join(" "));
    DaemonChild::spawn(service, &args, true, Duration::from_secs(10)).map(Some).map_err(|e| e.to_string())
}

/// What one controller run counted.
#[derive(Debug, Clone)]
pub struct RunSummary {
    /// Its name.
    pub name: String,
    /// Cycles run (one request each).
    pub cycles: u64,
    /// Answers later than the budget.
    pub late_responses: u64,
    /// Cycles that started late.
    pub late_starts: u64,
    /// Requests without an answer (timeout).
    pub lost: u64,
    /// Answers that belonged to another request.
    pub misrouted: u64,
    /// Answers with a failure status.
    pub failed: u64,
    /// Round trip (ns), from each cycle's due time.
    pub rtt: Histogram<u64>,
}

impl RunSummary {
    /// An empty summary.
    pub fn new(name: &str) -> Self {
        Self {
            name: name.to_string(),
            cycles: 0,
            late_responses: 0,
            late_starts: 0,
            lost: 0,
            misrouted: 0,
            failed: 0,
            rtt: new_histogram(),
        }
    }

    /// Adds another run (for the merged report).
    pub fn add(&mut self, o: &RunSummary) {
        self.cycles += o.cycles;
        self.late_responses += o.late_responses;
        self.late_starts += o.late_starts;
        self.lost += o.lost;
        self.misrouted += o.misrouted;
        self.failed += o.failed;
        let _ = self.rtt.add(&o.rtt); // same bounds: cannot fail
    }

    /// Writes it to `path`.
    pub fn save(&self, path: &Path) -> std::io::Result<()> {
        let mut buf = Vec::new();
        use std::io::Write;
        writeln!(buf, "name {}", self.name)?;
        writeln!(
            buf,
            "cycles {} late_responses {} late_starts {} lost {} misrouted {} failed {}",
            self.cycles, self.late_responses, self.late_starts, self.lost, self.misrouted, self.failed
        )?;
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
        let f: Vec<&str> = counts.split_whitespace().collect();
        for pair in f.chunks(2) {
            let [key, value] = pair else { return Err(bad("odd counts line")) };
            let v: u64 = value.parse().map_err(|_| bad(&format!("`{value}` is not a count")))?;
            match *key {
                "cycles" => s.cycles = v,
                "late_responses" => s.late_responses = v,
                "late_starts" => s.late_starts = v,
                "lost" => s.lost = v,
                "misrouted" => s.misrouted = v,
                "failed" => s.failed = v,
                _ => return Err(bad(&format!("unknown count `{key}`"))),
            }
        }
        s.rtt = read_counts(&mut lines).map_err(|e| bad(&e.to_string()))?;
        Ok(s)
    }
}

impl fmt::Display for RunSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let p = Percentiles::of(&self.rtt);
        let us = |ns: u64| ns as f64 / 1000.0;
        writeln!(
            f,
            "{}: {} cycles; round trip from the due time (us): p50 {:.2}  p90 {:.2}  p99 {:.2}  p99.9 {:.2}  max {:.2}  mean {:.2}",
            self.name,
            self.cycles,
            us(p.p50),
            us(p.p90),
            us(p.p99),
            us(p.p999),
            us(p.max),
            p.mean / 1000.0
        )?;
        write!(
            f,
            "  deadline misses: {} answers over budget, {} cycles started late; {} lost, {} mis-routed, {} failed status",
            self.late_responses, self.late_starts, self.lost, self.misrouted, self.failed
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summaries_round_trip_and_merge() {
        let mut a = RunSummary::new("controller 1");
        a.cycles = 3;
        a.late_starts = 1;
        for v in [1_000u64, 2_000, 300_000] {
            sgp_ipc::latency::record(&mut a.rtt, v);
        }
        let path = std::env::temp_dir().join(format!("sgp-example-summary-{}.txt", std::process::id()));
        a.save(&path).unwrap();
        let b = RunSummary::load(&path).unwrap();
        let _ = std::fs::remove_file(&path);
        assert_eq!((b.name.as_str(), b.cycles, b.late_starts), ("controller 1", 3, 1));
        assert_eq!(Percentiles::of(&b.rtt), Percentiles::of(&a.rtt));
        let mut m = RunSummary::new("all");
        m.add(&a);
        m.add(&b);
        assert_eq!((m.cycles, m.rtt.len()), (6, 6));
        assert!(m.to_string().contains("2 cycles started late"));
    }
}
