//! What one bench client hands back: per target its histograms, counts and
//! time series, in a line-oriented text form (lossless for the histograms),
//! written by a `sgp bench-worker` process on its stdout and merged by the
//! parent.

use std::io::Write;

use sgp_ipc::latency::{read_counts, write_counts};

use sgp_client::counts::RunCounts;

use super::error::ReadError;
use super::harness::{Recorder, Target};
use super::series::Series;

/// First line of a result.
pub const BEGIN: &str = "sgp-bench-result v1";
/// Last line of a result.
pub const END: &str = "end";

fn take<'a>(
    lines: &mut impl Iterator<Item = (usize, &'a str)>,
    what: &'static str,
) -> Result<(usize, &'a str), ReadError> {
    lines.next().ok_or(ReadError::EndsEarly(what))
}

fn unexpected(line: usize, expected: impl Into<String>, found: &str) -> ReadError {
    ReadError::Unexpected { line, expected: expected.into(), found: found.to_string() }
}

/// One client's measurements, per target.
#[derive(Debug, Clone)]
pub struct ClientResult {
    /// 1-based client number.
    pub client: usize,
    /// The targets it measured.
    pub targets: Vec<(Target, Recorder)>,
}

impl ClientResult {
    /// Its recorder for `t`.
    pub fn get(&self, t: Target) -> Option<&Recorder> {
        self.targets.iter().find(|(x, _)| *x == t).map(|(_, r)| r)
    }

    /// Writes the text form.
    pub fn write<W: Write>(&self, w: &mut W) -> std::io::Result<()> {
        writeln!(w, "{BEGIN} client {} targets {}", self.client, self.targets.len())?;
        for (t, r) in &self.targets {
            writeln!(w, "target {}", t.name())?;
            let extra: Vec<String> = r.counts.extra_fields().iter().map(|(k, v)| format!("{k}={v}")).collect();
            writeln!(w, "counts-of {} {}", r.counts.run, extra.join(" "))?;
            for (name, h) in
                [("rtt", &r.rtt), ("rtt_uncorrected", &r.rtt_uncorrected), ("service", &r.service), ("ipc", &r.ipc)]
            {
                writeln!(w, "histogram {name}")?;
                write_counts(w, h)?;
            }
            r.series.write(w)?;
        }
        writeln!(w, "{END}")
    }

    /// Reads the text form (from its first line on).
    pub fn read(text: &str) -> Result<ClientResult, ReadError> {
        let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l));
        let (n, head) = take(&mut lines, "the header")?;
        let f: Vec<&str> = head.strip_prefix(BEGIN).unwrap_or("").split_whitespace().collect();
        let (client, count) = match f[..] {
            ["client", c, "targets", t] => (c.parse::<usize>(), t.parse::<usize>()),
            _ => return Err(unexpected(n, format!("`{BEGIN} client N targets M`"), head)),
        };
        let (Ok(client), Ok(count)) = (client, count) else {
            return Err(unexpected(n, format!("`{BEGIN} client N targets M`"), head));
        };
        let mut targets = Vec::with_capacity(count);
        for _ in 0..count {
            let (n, line) = take(&mut lines, "`target NAME`")?;
            let t = line
                .strip_prefix("target ")
                .and_then(Target::from_name)
                .ok_or_else(|| unexpected(n, "`target daemon|scraped|raw`", line))?;
            let mut rec = Recorder::new(0);
            let (n, line) = take(&mut lines, "`counts-of ...`")?;
            let kv = line.strip_prefix("counts-of ").ok_or_else(|| unexpected(n, "`counts-of ...`", line))?;
            let (run, rest) =
                RunCounts::parse_kv(kv).map_err(|e| ReadError::BadCount { line: n, field: e.to_string() })?;
            rec.counts.run = run;
            for (k, v) in rest {
                let ok = k == "failed" || v.parse::<u64>().is_ok_and(|v| rec.counts.set_extra(&k, v));
                if !ok {
                    return Err(ReadError::BadCount { line: n, field: format!("{k}={v}") });
                }
            }
            for name in ["rtt", "rtt_uncorrected", "service", "ipc"] {
                let (n, line) = take(&mut lines, "`histogram NAME`")?;
                if line != format!("histogram {name}") {
                    return Err(unexpected(n, format!("`histogram {name}`"), line));
                }
                let h = read_counts(&mut lines)?;
                match name {
                    "rtt" => rec.rtt = h,
                    "rtt_uncorrected" => rec.rtt_uncorrected = h,
                    "service" => rec.service = h,
                    _ => rec.ipc = h,
                }
            }
            rec.series = Series::read(&mut lines)?;
            targets.push((t, rec));
        }
        match lines.next() {
            Some((_, END)) => Ok(ClientResult { client, targets }),
            Some((n, l)) => Err(unexpected(n, format!("`{END}`"), l)),
            None => Err(ReadError::EndsEarly("`end`")),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sgp_ipc::latency::{record, Percentiles};

    fn sample_result() -> ClientResult {
        let mut rec = Recorder::new(5_000);
        for v in [1_500u64, 2_000, 2_000, 9_000, 1_000_000] {
            record(&mut rec.rtt, v);
            record(&mut rec.rtt_uncorrected, v - 100);
            record(&mut rec.service, 700);
            record(&mut rec.ipc, v - 800);
            rec.series.record(5_000 + v * 1000, v);
        }
        rec.counts.run.sent = 5;
        for status in [0, 0, 0, 0, 3] {
            rec.counts.run.answer(status);
        }
        rec.counts.run.late_responses = 1;
        rec.counts.busy_ns = 123_456;
        rec.counts.allocs_theirs = 5;
        ClientResult {
            client: 3,
            targets: vec![(Target::Daemon, rec.clone()), (Target::Scraped, rec.clone()), (Target::Raw, rec)],
        }
    }

    #[test]
    fn results_round_trip() {
        let r = sample_result();
        let mut buf = Vec::new();
        r.write(&mut buf).unwrap();
        let text = String::from_utf8(buf).unwrap();
        let back = ClientResult::read(&text).unwrap();
        assert_eq!(back.client, 3);
        assert_eq!(back.targets.len(), 3);
        for t in Target::ALL {
            let (a, b) = (r.get(t).unwrap(), back.get(t).unwrap());
            assert_eq!(a.counts, b.counts);
            for (x, y) in
                [(&a.rtt, &b.rtt), (&a.rtt_uncorrected, &b.rtt_uncorrected), (&a.service, &b.service), (&a.ipc, &b.ipc)]
            {
                assert_eq!(Percentiles::of(x), Percentiles::of(y));
            }
            assert_eq!(a.series, b.series);
        }
    }

    #[test]
    fn broken_results_are_refused_with_the_line() {
        let mut buf = Vec::new();
        sample_result().write(&mut buf).unwrap();
        let text = String::from_utf8(buf).unwrap();
        let e = ClientResult::read(&text.replace("target raw", "target other")).unwrap_err();
        assert!(matches!(&e, ReadError::Unexpected { found, .. } if found == "target other"), "{e}");
        let e = ClientResult::read(&text.replace("status_ok=4", "status_ok=four")).unwrap_err();
        assert!(matches!(&e, ReadError::BadCount { field, .. } if field.contains("status_ok=four")), "{e}");
        let cut: String = text.lines().take(8).map(|l| format!("{l}\n")).collect();
        assert!(ClientResult::read(&cut).is_err());
        assert!(ClientResult::read("nonsense").is_err());
    }
}
