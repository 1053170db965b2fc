//! `--budget "p99=20us,p99.99=100us,max=1ms"`: latency budgets, and how a
//! run's histogram holds them. Also the duration syntax of every bench
//! option (`20us`, `1.5ms`, `2s`).

use std::fmt;
use std::time::Duration;

use hdrhistogram::Histogram;

use super::error::{BudgetError, DurationError};

/// Parses a duration with a unit: `ns`, `us` (or `µs`), `ms`, `s`.
pub fn parse_duration(text: &str) -> Result<Duration, DurationError> {
    let t = text.trim();
    let split = t.find(|c: char| !(c.is_ascii_digit() || c == '.')).unwrap_or(t.len());
    let (number, unit) = t.split_at(split);
    let scale = match unit.trim() {
        "ns" => 1e-9,
        "us" | "µs" => 1e-6,
        "ms" => 1e-3,
        "s" => 1.0,
        "" => return Err(DurationError::NoUnit(text.to_string())),
        other => return Err(DurationError::BadUnit { unit: other.to_string(), text: text.to_string() }),
    };
    let value: f64 = number.parse().map_err(|_| DurationError::NotANumber(text.to_string()))?;
    let secs = value * scale;
    if !(secs.is_finite() && secs < 1e6) {
        return Err(DurationError::OutOfRange(text.to_string()));
    }
    Ok(Duration::from_secs_f64(secs))
}

/// Formats a duration in the unit that reads best (`850 ns`, `20 us`, `1.5 ms`, `2 s`).
pub fn format_duration(d: Duration) -> String {
    format_ns(d.as_nanos() as f64)
}

/// Formats nanoseconds as [`format_duration`] does.
pub fn format_ns(ns: f64) -> String {
    let (v, unit) = if ns < 1e3 {
        (ns, "ns")
    } else if ns < 1e6 {
        (ns / 1e3, "us")
    } else if ns < 1e9 {
        (ns / 1e6, "ms")
    } else {
        (ns / 1e9, "s")
    };
    let s = format!("{v:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    format!("{s} {unit}")
}

/// What a budget entry bounds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Level {
    /// A percentile, 0 < p <= 100.
    Percentile(f64),
    /// The largest value.
    Max,
    /// The mean.
    Mean,
}

impl Level {
    /// The value at this level (ns).
    pub fn of(self, h: &Histogram<u64>) -> f64 {
        match self {
            Level::Percentile(p) => h.value_at_percentile(p) as f64,
            Level::Max => h.max() as f64,
            Level::Mean => h.mean(),
        }
    }
}

/// One `LEVEL=DURATION` entry.
#[derive(Debug, Clone, PartialEq)]
pub struct Entry {
    /// The level as written (`p99.99`, `max`, `mean`).
    pub name: String,
    /// What it bounds.
    pub level: Level,
    /// The bound.
    pub limit: Duration,
}

/// A set of latency budgets.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Budget {
    /// The entries, in the order given.
    pub entries: Vec<Entry>,
}

impl std::str::FromStr for Budget {
    type Err = BudgetError;

    fn from_str(spec: &str) -> Result<Self, BudgetError> {
        let mut entries: Vec<Entry> = Vec::new();
        for part in spec.split(',').map(str::trim) {
            if part.is_empty() {
                return Err(BudgetError::EmptyEntry(spec.to_string()));
            }
            let (name, value) = part.split_once('=').ok_or_else(|| BudgetError::NotAnEntry(part.to_string()))?;
            let name = name.trim();
            let level = match name {
                "max" => Level::Max,
                "mean" => Level::Mean,
                _ => match name.strip_prefix('p').map(str::parse::<f64>) {
                    Some(Ok(p)) if p > 0.0 && p <= 100.0 => Level::Percentile(p),
                    _ => return Err(BudgetError::BadLevel(name.to_string())),
                },
            };
            if entries.iter().any(|e| e.level == level) {
                return Err(BudgetError::Twice(name.to_string()));
            }
            let limit =
                parse_duration(value).map_err(|source| BudgetError::Limit { level: name.to_string(), source })?;
            entries.push(Entry { name: name.to_string(), level, limit });
        }
        Ok(Self { entries })
    }
}

/// One entry's outcome.
#[derive(Debug, Clone, PartialEq)]
pub struct Verdict {
    /// The entry.
    pub entry: Entry,
    /// The measured value (ns).
    pub measured_ns: f64,
}

impl Verdict {
    /// Whether the measured value is within the bound.
    pub fn holds(&self) -> bool {
        self.measured_ns <= self.entry.limit.as_nanos() as f64
    }
}

impl fmt::Display for Verdict {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let op = if self.holds() { "<=" } else { ">" };
        write!(f, "{} = {} {op} {}", self.entry.name, format_ns(self.measured_ns), format_duration(self.entry.limit))
    }
}

impl Budget {
    /// Checks every entry against `h` (values in ns).
    pub fn check(&self, h: &Histogram<u64>) -> Vec<Verdict> {
        self.entries.iter().map(|e| Verdict { entry: e.clone(), measured_ns: e.level.of(h) }).collect()
    }

    /// The `max` entry's bound, if there is one.
    pub fn max(&self) -> Option<Duration> {
        self.entries.iter().find(|e| e.level == Level::Max).map(|e| e.limit)
    }
}

/// The message for the broken entries of `verdicts`, or None when all hold.
pub fn broken_message(verdicts: &[Verdict]) -> Option<String> {
    let broken: Vec<String> = verdicts.iter().filter(|v| !v.holds()).map(Verdict::to_string).collect();
    (!broken.is_empty()).then(|| format!("latency budget exceeded: {}", broken.join(", ")))
}

#[cfg(test)]
mod tests {
    use super::*;
    use sgp_ipc::latency::{new_histogram, record};

    #[test]
    fn durations_parse_with_units_only() {
        assert_eq!(parse_duration("20us").unwrap(), Duration::from_micros(20));
        assert_eq!(parse_duration("20µs").unwrap(), Duration::from_micros(20));
        assert_eq!(parse_duration("1.5ms").unwrap(), Duration::from_micros(1500));
        assert_eq!(parse_duration(" 2 s").unwrap(), Duration::from_secs(2));
        assert_eq!(parse_duration("850ns").unwrap(), Duration::from_nanos(850));
        for bad in ["20", "", "us", "-1ms", "1e3us", "3 hours", "1..2ms", "nanms"] {
            assert!(parse_duration(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn durations_format_in_the_best_unit() {
        assert_eq!(format_duration(Duration::from_micros(20)), "20 us");
        assert_eq!(format_duration(Duration::from_micros(1500)), "1.5 ms");
        assert_eq!(format_ns(850.0), "850 ns");
        assert_eq!(format_ns(2.5e9), "2.5 s");
    }

    #[test]
    fn budgets_parse() {
        let b: Budget = "p99=20us, p99.99=100us,max=1ms,mean=5us".parse().unwrap();
        assert_eq!(b.entries.len(), 4);
        assert_eq!(b.entries[0].level, Level::Percentile(99.0));
        assert_eq!(b.entries[1].name, "p99.99");
        assert_eq!(b.entries[1].limit, Duration::from_micros(100));
        assert_eq!(b.max(), Some(Duration::from_millis(1)));
        assert_eq!(b.entries[3].level, Level::Mean);
        for bad in
            ["", "p99", "p99=20", "p101=1ms", "p0=1ms", "q99=1ms", "p99=1ms,,max=2ms", "max=1ms,max=2ms", "p99=x"]
        {
            assert!(bad.parse::<Budget>().is_err(), "{bad}");
        }
    }

    #[test]
    fn known_latencies_hold_or_break_the_budget() {
        let mut h = new_histogram();
        for us in 1..=1000u64 {
            record(&mut h, us * 1000); // 1 us .. 1 ms, uniform
        }
        let ok: Budget = "p50=501us,p99=991us,max=1001us".parse().unwrap();
        assert!(ok.check(&h).iter().all(Verdict::holds), "{:?}", ok.check(&h));
        assert_eq!(broken_message(&ok.check(&h)), None);
        let tight: Budget = "p50=600us,p99=900us,max=999us".parse().unwrap();
        let v = tight.check(&h);
        assert!(v[0].holds());
        assert!(!v[1].holds() && !v[2].holds());
        let msg = broken_message(&v).unwrap();
        assert!(msg.contains("p99 = 990") && msg.contains("> 900 us"), "{msg}");
        assert!(msg.contains("max = 1 ms > 999 us") || msg.contains("max = 1.001 ms > 999 us"), "{msg}");
        assert!(!msg.contains("p50"), "{msg}");
    }
}
