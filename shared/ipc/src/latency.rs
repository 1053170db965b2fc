//! Latency histograms (HdrHistogram): one shape for every recorder in sgp,
//! the percentile summary of the reports, and the standard `.hgrm`
//! percentile-distribution text format (as HdrHistogram's
//! `outputPercentileDistribution` writes it), with a reader for it.
//!
//! Values are recorded in nanoseconds; reports print microseconds.

use std::fmt;
use std::io::{self, Write};

use hdrhistogram::Histogram;

/// Lowest recordable value (ns).
pub const LOWEST_NS: u64 = 1;
/// Highest recordable value (ns): 100 s. Larger values are clamped to it.
pub const HIGHEST_NS: u64 = 100_000_000_000;
/// Significant decimal digits kept (resolution 0.1 % of the value).
pub const SIGFIG: u8 = 3;

/// A new, empty histogram with sgp's fixed bounds. All memory is allocated
/// here; recording never resizes (auto-resize is off) and never allocates.
pub fn new_histogram() -> Histogram<u64> {
    // The bounds are constants well inside HdrHistogram's limits.
    Histogram::new_with_bounds(LOWEST_NS, HIGHEST_NS, SIGFIG).unwrap_or_else(|_| unreachable!())
}

/// Records one value (ns), clamping it into the histogram's range.
#[inline]
pub fn record(h: &mut Histogram<u64>, ns: u64) {
    h.saturating_record(ns.clamp(LOWEST_NS, HIGHEST_NS));
}

/// The percentiles every sgp report shows (ns).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Percentiles {
    /// Number of values.
    pub count: u64,
    /// Mean (ns).
    pub mean: f64,
    /// Standard deviation (ns).
    pub stdev: f64,
    /// Median (ns).
    pub p50: u64,
    /// 90th percentile (ns).
    pub p90: u64,
    /// 99th percentile (ns).
    pub p99: u64,
    /// 99.9th percentile (ns).
    pub p999: u64,
    /// 99.99th percentile (ns).
    pub p9999: u64,
    /// 99.999th percentile (ns).
    pub p99999: u64,
    /// Maximum (ns).
    pub max: u64,
}

/// The percentile levels of [`Percentiles`], with their names.
pub const LEVELS: [(&str, f64); 6] =
    [("p50", 50.0), ("p90", 90.0), ("p99", 99.0), ("p99.9", 99.9), ("p99.99", 99.99), ("p99.999", 99.999)];

impl Percentiles {
    /// The summary of `h` (all zeros when it is empty).
    pub fn of(h: &Histogram<u64>) -> Self {
        if h.is_empty() {
            return Self::default();
        }
        let at = |p: f64| h.value_at_percentile(p);
        Self {
            count: h.len(),
            mean: h.mean(),
            stdev: h.stdev(),
            p50: at(50.0),
            p90: at(90.0),
            p99: at(99.0),
            p999: at(99.9),
            p9999: at(99.99),
            p99999: at(99.999),
            max: h.max(),
        }
    }

    /// The value at a named level (`p50` ... `p99.999`, `max`, `mean`), in ns.
    pub fn get(&self, name: &str) -> Option<f64> {
        Some(match name {
            "p50" => self.p50 as f64,
            "p90" => self.p90 as f64,
            "p99" => self.p99 as f64,
            "p99.9" => self.p999 as f64,
            "p99.99" => self.p9999 as f64,
            "p99.999" => self.p99999 as f64,
            "max" => self.max as f64,
            "mean" => self.mean,
            _ => return None,
        })
    }

    /// The header of [`Percentiles::row`] (microseconds).
    pub fn header() -> &'static str {
        "     p50      p90      p99    p99.9   p99.99  p99.999      max     mean    stdev      count"
    }

    /// One table row, values in microseconds.
    pub fn row(&self) -> String {
        let us = |ns: u64| ns as f64 / 1000.0;
        format!(
            "{:8.2} {:8.2} {:8.2} {:8.2} {:8.2} {:8.2} {:8.2} {:8.2} {:8.2} {:10}",
            us(self.p50),
            us(self.p90),
            us(self.p99),
            us(self.p999),
            us(self.p9999),
            us(self.p99999),
            us(self.max),
            self.mean / 1000.0,
            self.stdev / 1000.0,
            self.count
        )
    }
}

impl fmt::Display for Percentiles {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let us = |ns: u64| ns as f64 / 1000.0;
        write!(
            f,
            "p50 {:.2} us, p90 {:.2} us, p99 {:.2} us, p99.9 {:.2} us, p99.99 {:.2} us, max {:.2} us (n = {})",
            us(self.p50),
            us(self.p90),
            us(self.p99),
            us(self.p999),
            us(self.p9999),
            us(self.max),
            self.count
        )
    }
}

/// Writes `h` as an HdrHistogram percentile distribution (`.hgrm`), values
/// divided by `scale` (1000.0: microseconds), 5 ticks per half distance.
pub fn write_hgrm<W: Write>(w: &mut W, h: &Histogram<u64>, scale: f64) -> io::Result<()> {
    writeln!(w, "{:>12} {:>14} {:>10} {:>14}", "Value", "Percentile", "TotalCount", "1/(1-Percentile)")?;
    writeln!(w)?;
    if !h.is_empty() {
        let mut cumulative = 0u64;
        for v in h.iter_quantiles(5) {
            cumulative += v.count_since_last_iteration();
            let q = v.quantile_iterated_to();
            let value = h.highest_equivalent(v.value_iterated_to()) as f64 / scale;
            if q < 1.0 {
                writeln!(w, "{value:12.3} {q:2.12} {cumulative:10} {:14.2}", 1.0 / (1.0 - q))?;
            } else {
                writeln!(w, "{value:12.3} {q:2.12} {cumulative:10}")?;
            }
        }
    }
    let sub_buckets = (2.0 * 10f64.powi(SIGFIG as i32)).log2().ceil().exp2() as u64;
    writeln!(w, "#[Mean    = {:12.3}, StdDeviation   = {:12.3}]", h.mean() / scale, h.stdev() / scale)?;
    writeln!(w, "#[Max     = {:12.3}, Total count    = {:12}]", h.max() as f64 / scale, h.len())?;
    writeln!(w, "#[Buckets = {:12}, SubBuckets     = {:12}]", h.buckets(), sub_buckets)
}

/// One row of a `.hgrm` file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HgrmRow {
    /// The value (in the file's unit).
    pub value: f64,
    /// The percentile level, 0..1.
    pub quantile: f64,
    /// Values at or below it.
    pub total_count: u64,
}

/// A parsed `.hgrm` file.
#[derive(Debug, Clone, PartialEq)]
pub struct Hgrm {
    /// The distribution rows.
    pub rows: Vec<HgrmRow>,
    /// The footer's mean.
    pub mean: f64,
    /// The footer's maximum.
    pub max: f64,
    /// The footer's total count.
    pub total_count: u64,
}

/// Why a `.hgrm` text could not be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("line {line}: {problem}")]
pub struct HgrmError {
    /// 1-based line.
    pub line: usize,
    /// What is wrong.
    pub problem: String,
}

/// Reads a percentile distribution written by [`write_hgrm`] (or by
/// HdrHistogram's own tools).
pub fn read_hgrm(text: &str) -> Result<Hgrm, HgrmError> {
    let mut out = Hgrm { rows: Vec::new(), mean: f64::NAN, max: f64::NAN, total_count: 0 };
    let err = |line: usize, problem: &str| HgrmError { line, problem: problem.to_string() };
    let footer_value = |s: &str, key: &str| -> Option<f64> {
        let rest = &s[s.find(key)? + key.len()..];
        let rest = rest.trim_start().strip_prefix('=')?;
        rest.split([',', ']']).next()?.trim().parse().ok()
    };
    for (i, line) in text.lines().enumerate() {
        let n = i + 1;
        let t = line.trim();
        if t.is_empty() || t.starts_with("Value") {
            continue;
        }
        if t.starts_with("#[Mean") {
            out.mean = footer_value(t, "Mean").ok_or_else(|| err(n, "bad Mean footer"))?;
        } else if t.starts_with("#[Max") {
            out.max = footer_value(t, "Max").ok_or_else(|| err(n, "bad Max footer"))?;
            out.total_count = footer_value(t, "Total count").ok_or_else(|| err(n, "bad Total count"))? as u64;
        } else if t.starts_with('#') {
            continue;
        } else {
            let f: Vec<&str> = t.split_whitespace().collect();
            if f.len() < 3 {
                return Err(err(n, "expected Value Percentile TotalCount [1/(1-Percentile)]"));
            }
            let num = |k: usize| f[k].parse::<f64>().map_err(|_| err(n, &format!("`{}` is not a number", f[k])));
            out.rows.push(HgrmRow { value: num(0)?, quantile: num(1)?, total_count: num(2)? as u64 });
        }
    }
    if out.rows.is_empty() && out.total_count > 0 {
        return Err(err(text.lines().count(), "no distribution rows"));
    }
    Ok(out)
}

/// Writes the histogram's recorded buckets, losslessly, as
/// `counts N` followed by N lines `VALUE COUNT` (values in ns): the form in
/// which one process hands its histogram to another to be merged.
pub fn write_counts<W: Write>(w: &mut W, h: &Histogram<u64>) -> io::Result<()> {
    writeln!(w, "counts {}", h.iter_recorded().count())?;
    for v in h.iter_recorded() {
        writeln!(w, "{} {}", v.value_iterated_to(), v.count_at_value())?;
    }
    Ok(())
}

/// Reads what [`write_counts`] wrote, from the line `counts N` on; `lines`
/// yields (1-based line number, text). Returns a histogram of sgp's shape.
pub fn read_counts<'a>(lines: &mut impl Iterator<Item = (usize, &'a str)>) -> Result<Histogram<u64>, HgrmError> {
    let err = |line: usize, problem: String| HgrmError { line, problem };
    let (n, first) = lines.next().ok_or_else(|| err(0, "expected `counts N`, found the end".into()))?;
    let rows: usize = first
        .strip_prefix("counts ")
        .and_then(|k| k.trim().parse().ok())
        .ok_or_else(|| err(n, format!("expected `counts N`, found `{first}`")))?;
    let mut h = new_histogram();
    let mut last = n;
    for _ in 0..rows {
        let (n, line) = lines.next().ok_or_else(|| err(last + 1, format!("expected {rows} rows, found the end")))?;
        last = n;
        let mut f = line.split_whitespace().map(str::parse::<u64>);
        match (f.next(), f.next(), f.next()) {
            (Some(Ok(value)), Some(Ok(count)), None) if value > 0 => {
                h.record_n(value.min(HIGHEST_NS), count).map_err(|e| err(n, format!("{e:?}")))?
            }
            _ => return Err(err(n, format!("expected `VALUE COUNT` (two whole numbers, value > 0), found `{line}`"))),
        }
    }
    Ok(h)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_latencies_give_the_expected_percentiles() {
        let mut h = new_histogram();
        for v in 1..=10_000u64 {
            record(&mut h, v * 1000); // 1 us .. 10 ms
        }
        let p = Percentiles::of(&h);
        assert_eq!(p.count, 10_000);
        let close = |got: u64, want: u64| (got as f64 - want as f64).abs() <= want as f64 * 1e-3;
        assert!(close(p.p50, 5_000_000), "{}", p.p50);
        assert!(close(p.p90, 9_000_000), "{}", p.p90);
        assert!(close(p.p99, 9_900_000), "{}", p.p99);
        assert!(close(p.p999, 9_990_000), "{}", p.p999);
        assert!(close(p.max, 10_000_000), "{}", p.max);
        assert!((p.mean - 5_000_500.0).abs() < 5_000.0, "{}", p.mean);
    }

    #[test]
    fn out_of_range_values_are_clamped_not_lost() {
        let mut h = new_histogram();
        record(&mut h, 0);
        record(&mut h, u64::MAX);
        assert_eq!(h.len(), 2);
        assert!(h.max() >= HIGHEST_NS);
    }

    #[test]
    fn hgrm_round_trips() {
        let mut h = new_histogram();
        for v in [1_500u64, 2_000, 2_100, 2_200, 3_000, 40_000, 1_000_000] {
            for _ in 0..100 {
                record(&mut h, v);
            }
        }
        let mut buf = Vec::new();
        write_hgrm(&mut buf, &h, 1000.0).unwrap();
        let text = String::from_utf8(buf).unwrap();
        assert!(text.starts_with("       Value     Percentile TotalCount 1/(1-Percentile)\n\n"));
        let parsed = read_hgrm(&text).unwrap();
        assert_eq!(parsed.total_count, 700);
        assert_eq!(parsed.rows.last().unwrap().total_count, 700);
        assert_eq!(parsed.rows.last().unwrap().quantile, 1.0);
        assert!((parsed.max - 1000.0).abs() < 1.0, "{}", parsed.max);
        assert!((parsed.mean - h.mean() / 1000.0).abs() < 1e-3);
        // The median (the 350th of 700 values) is 2.2 us, within the resolution.
        let median = parsed.rows.iter().find(|r| r.quantile >= 0.5).unwrap();
        assert!((median.value - 2.2).abs() < 0.01, "{median:?}");
        assert!(parsed.rows.windows(2).all(|w| w[0].quantile <= w[1].quantile && w[0].value <= w[1].value));
    }

    #[test]
    fn broken_hgrm_names_the_line() {
        let e = read_hgrm("       Value     Percentile TotalCount 1/(1-Percentile)\n\n1.0 abc 3\n").unwrap_err();
        assert_eq!(e.line, 3);
    }

    #[test]
    fn counts_round_trip_losslessly() {
        let mut h = new_histogram();
        for v in [1u64, 999, 1_000, 1_234_567, 3_000, 40_000, HIGHEST_NS] {
            for k in 0..(v % 7 + 1) {
                record(&mut h, v + k);
            }
        }
        let mut buf = Vec::new();
        write_counts(&mut buf, &h).unwrap();
        let text = String::from_utf8(buf).unwrap();
        let back = read_counts(&mut text.lines().enumerate().map(|(i, l)| (i + 1, l))).unwrap();
        assert_eq!(back.len(), h.len());
        assert_eq!((back.min(), back.max()), (h.min(), h.max()));
        assert_eq!(Percentiles::of(&back), Percentiles::of(&h));
        assert!(back
            .iter_recorded()
            .zip(h.iter_recorded())
            .all(|(a, b)| a.value_iterated_to() == b.value_iterated_to() && a.count_at_value() == b.count_at_value()));
    }

    #[test]
    fn broken_counts_name_the_line() {
        let read = |t: &str| read_counts(&mut t.lines().enumerate().map(|(i, l)| (i + 1, l)));
        assert_eq!(read("counts 2\n5 1\n").unwrap_err().line, 3);
        assert_eq!(read("counts 1\n5 x\n").unwrap_err().line, 2);
        assert_eq!(read("counts 1\n0 3\n").unwrap_err().line, 2);
        assert_eq!(read("count 1\n").unwrap_err().line, 1);
        assert_eq!(read("counts 0\n").unwrap().len(), 0);
    }
}
