//! Latency over time: per time interval, the number of requests, the sum
//! and the largest of their latencies. A fixed number of intervals,
//! preallocated; when a run outlasts them, neighbouring intervals are merged
//! in pairs (the interval doubles), so recording never allocates and any run
//! length fits.
//!
//! Times are CLOCK_MONOTONIC nanoseconds, which every process of a run
//! shares, measured from an origin the parent chooses.

use super::error::ReadError;

/// Intervals kept.
pub const CAPACITY: usize = 4096;
/// The first interval is 2^20 ns (about 1.05 ms).
pub const FIRST_SHIFT: u32 = 20;

/// One interval.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Bucket {
    /// Requests answered in the interval.
    pub count: u64,
    /// Sum of their latencies (ns).
    pub sum_ns: u64,
    /// The largest (ns).
    pub max_ns: u64,
}

impl Bucket {
    fn merge(&mut self, o: &Bucket) {
        self.count += o.count;
        self.sum_ns = self.sum_ns.saturating_add(o.sum_ns);
        self.max_ns = self.max_ns.max(o.max_ns);
    }
}

/// A latency-over-time series.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Monotonic time (ns) of the first interval's start.
    pub origin_ns: u64,
    /// Interval = 2^shift ns.
    pub shift: u32,
    /// The intervals (at most [`CAPACITY`]); empty ones have count 0.
    pub buckets: Vec<Bucket>,
}

/// CLOCK_MONOTONIC now, in ns (what `Instant` reads on Linux).
pub fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime writes the timespec we pass; CLOCK_MONOTONIC always exists.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

impl Series {
    /// An empty series starting at `origin_ns`, all memory allocated.
    pub fn new(origin_ns: u64) -> Self {
        Self { origin_ns, shift: FIRST_SHIFT, buckets: Vec::with_capacity(CAPACITY) }
    }

    /// The interval length (ns).
    pub fn interval_ns(&self) -> u64 {
        1 << self.shift
    }

    /// Doubles the interval: merges neighbours in pairs.
    fn coarsen(&mut self) {
        let n = self.buckets.len();
        for i in 0..n.div_ceil(2) {
            let mut b = self.buckets[2 * i];
            if let Some(o) = self.buckets.get(2 * i + 1) {
                b.merge(o);
            }
            self.buckets[i] = b;
        }
        self.buckets.truncate(n.div_ceil(2));
        self.shift += 1;
    }

    /// Coarsens to interval 2^`shift` (no-op when already as coarse).
    pub fn coarsen_to(&mut self, shift: u32) {
        while self.shift < shift {
            self.coarsen();
        }
    }

    /// Records one latency at monotonic time `t_ns`. Allocation-free.
    #[inline]
    pub fn record(&mut self, t_ns: u64, latency_ns: u64) {
        let mut idx = (t_ns.saturating_sub(self.origin_ns) >> self.shift) as usize;
        while idx >= CAPACITY {
            self.coarsen();
            idx = (t_ns.saturating_sub(self.origin_ns) >> self.shift) as usize;
        }
        while self.buckets.len() <= idx {
            self.buckets.push(Bucket::default()); // within the preallocated capacity
        }
        let b = &mut self.buckets[idx];
        b.count += 1;
        b.sum_ns = b.sum_ns.saturating_add(latency_ns);
        b.max_ns = b.max_ns.max(latency_ns);
    }

    /// Adds `other` into this series, at the coarser interval of the two.
    /// Both must have the same origin (every series of one run has the
    /// parent's).
    pub fn merge(&mut self, other: &Series) {
        debug_assert_eq!(self.origin_ns, other.origin_ns);
        let mut other = other.clone();
        self.coarsen_to(other.shift);
        other.coarsen_to(self.shift);
        if self.buckets.len() < other.buckets.len() {
            self.buckets.resize(other.buckets.len(), Bucket::default());
        }
        for (a, b) in self.buckets.iter_mut().zip(&other.buckets) {
            a.merge(b);
        }
    }

    /// The non-empty intervals as (start time after origin (s), bucket).
    pub fn points(&self) -> impl Iterator<Item = (f64, &Bucket)> {
        let w = self.interval_ns() as f64 * 1e-9;
        self.buckets.iter().enumerate().filter(|(_, b)| b.count > 0).map(move |(i, b)| (i as f64 * w, b))
    }

    /// Writes the series as `series ORIGIN SHIFT N` and N lines `INDEX COUNT SUM MAX` (non-empty intervals).
    pub fn write<W: std::io::Write>(&self, w: &mut W) -> std::io::Result<()> {
        let used = self.buckets.iter().filter(|b| b.count > 0).count();
        writeln!(w, "series {} {} {used}", self.origin_ns, self.shift)?;
        for (i, b) in self.buckets.iter().enumerate().filter(|(_, b)| b.count > 0) {
            writeln!(w, "{i} {} {} {}", b.count, b.sum_ns, b.max_ns)?;
        }
        Ok(())
    }

    /// Reads what [`Series::write`] wrote; `lines` yields (line number, text).
    pub fn read<'a>(lines: &mut impl Iterator<Item = (usize, &'a str)>) -> Result<Series, ReadError> {
        let (n, head) = lines.next().ok_or(ReadError::EndsEarly("`series ...`"))?;
        let f: Vec<u64> = head
            .strip_prefix("series ")
            .map(|r| r.split_whitespace().filter_map(|x| x.parse().ok()).collect())
            .unwrap_or_default();
        let [origin_ns, shift, used] = f[..] else {
            return Err(ReadError::Unexpected {
                line: n,
                expected: "`series ORIGIN SHIFT N`".into(),
                found: head.to_string(),
            });
        };
        if !(FIRST_SHIFT as u64..64).contains(&shift) {
            return Err(ReadError::OutOfRange { line: n, what: format!("interval shift {shift}") });
        }
        let mut s = Series { origin_ns, shift: shift as u32, buckets: Vec::with_capacity(CAPACITY) };
        for _ in 0..used {
            let (n, line) = lines.next().ok_or(ReadError::EndsEarly("the rows of `series`"))?;
            let f: Vec<u64> = line.split_whitespace().filter_map(|x| x.parse().ok()).collect();
            let [i, count, sum_ns, max_ns] = f[..] else {
                return Err(ReadError::Unexpected {
                    line: n,
                    expected: "`INDEX COUNT SUM MAX`".into(),
                    found: line.to_string(),
                });
            };
            let i = i as usize;
            if i >= CAPACITY {
                return Err(ReadError::OutOfRange { line: n, what: format!("interval {i} (of {CAPACITY})") });
            }
            if s.buckets.len() <= i {
                s.buckets.resize(i + 1, Bucket::default());
            }
            s.buckets[i] = Bucket { count, sum_ns, max_ns };
        }
        Ok(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn records_into_intervals_and_coarsens_without_growing() {
        let mut s = Series::new(1_000);
        let cap = s.buckets.capacity();
        let w = s.interval_ns();
        s.record(1_000, 5);
        s.record(1_000 + w - 1, 7);
        s.record(1_000 + w, 100);
        assert_eq!(s.buckets[0], Bucket { count: 2, sum_ns: 12, max_ns: 7 });
        assert_eq!(s.buckets[1].max_ns, 100);
        // Far beyond the capacity: the interval doubles until it fits.
        s.record(1_000 + w * (CAPACITY as u64) * 3, 9);
        assert_eq!(s.shift, FIRST_SHIFT + 2);
        assert_eq!(s.buckets.capacity(), cap);
        assert_eq!(s.buckets[0], Bucket { count: 3, sum_ns: 112, max_ns: 100 });
        assert_eq!(s.points().map(|(_, b)| b.count).sum::<u64>(), 4);
    }

    #[test]
    fn merge_and_text_round_trip() {
        let mut a = Series::new(0);
        let mut b = Series::new(0);
        a.record(10, 1);
        b.record(10, 3);
        b.record(a.interval_ns() * 5000, 8);
        a.merge(&b);
        assert_eq!(a.shift, FIRST_SHIFT + 1);
        assert_eq!(a.buckets[0], Bucket { count: 2, sum_ns: 4, max_ns: 3 });
        let mut buf = Vec::new();
        a.write(&mut buf).unwrap();
        let text = String::from_utf8(buf).unwrap();
        let back = Series::read(&mut text.lines().enumerate()).unwrap();
        assert_eq!(back.points().collect::<Vec<_>>(), a.points().collect::<Vec<_>>());
        assert!(Series::read(&mut "series 0 20 1\n1 2 3\n".lines().enumerate()).is_err());
        assert!(Series::read(&mut "series 0 2 0\n".lines().enumerate()).is_err());
    }
}
