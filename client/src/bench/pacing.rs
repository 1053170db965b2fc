//! The absolute-deadline periodic loop of a motion controller: cycle k is
//! due at start + k * period. The loop sleeps until shortly before that
//! instant (the OS's wake-up latency on a VM is 70-150 us), then spins to
//! it. Deadlines are absolute: a late cycle does not shift the ones after it.

use std::time::{Duration, Instant};

/// How long before a deadline the loop stops sleeping and starts spinning.
pub const SPIN_BEFORE: Duration = Duration::from_micros(200);

/// A cycle counts as started late when it begins more than this after its
/// intended time: a tenth of the period, at least 10 us.
pub fn late_threshold(period: Duration) -> Duration {
    (period / 10).max(Duration::from_micros(10))
}

/// How requests are paced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Pacing {
    /// Each request goes as soon as the previous answer is back.
    ClosedLoop,
    /// One request per period, on an absolute schedule.
    Rate {
        /// Requests per second.
        hz: f64,
        /// 1 / hz.
        period: Duration,
    },
}

impl Pacing {
    /// Paced at `hz` requests per second (0 < hz <= 1 MHz).
    pub fn rate(hz: f64) -> Result<Self, String> {
        if !(hz.is_finite() && hz > 0.0 && hz <= 1e6) {
            return Err(format!("--rate {hz}: must be a rate in (0, 1000000] Hz"));
        }
        Ok(Pacing::Rate { hz, period: Duration::from_secs_f64(1.0 / hz) })
    }

    /// The period, when paced.
    pub fn period(&self) -> Option<Duration> {
        match self {
            Pacing::ClosedLoop => None,
            Pacing::Rate { period, .. } => Some(*period),
        }
    }
}

/// The periodic clock of one paced run.
#[derive(Debug, Clone, Copy)]
pub struct Schedule {
    start: Instant,
    period_ns: u64,
    late_after: Duration,
}

impl Schedule {
    /// Cycle 0 is due at `start`.
    pub fn new(start: Instant, period: Duration) -> Self {
        Self { start, period_ns: period.as_nanos().max(1) as u64, late_after: late_threshold(period) }
    }

    /// When cycle `k` is due.
    #[inline]
    pub fn due(&self, k: u64) -> Instant {
        self.start + Duration::from_nanos(self.period_ns.saturating_mul(k))
    }

    /// Waits for cycle `k`'s due time (sleep, then spin). Returns the due
    /// time and whether the loop got there late (see [`late_threshold`]).
    #[inline]
    pub fn wait(&self, k: u64) -> (Instant, bool) {
        let due = self.due(k);
        let now = Instant::now();
        if now >= due {
            return (due, now - due > self.late_after);
        }
        if due - now > SPIN_BEFORE {
            std::thread::sleep(due - now - SPIN_BEFORE);
        }
        while Instant::now() < due {
            std::hint::spin_loop();
        }
        (due, false)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rates_are_checked() {
        assert!(Pacing::rate(0.0).is_err());
        assert!(Pacing::rate(-5.0).is_err());
        assert!(Pacing::rate(f64::NAN).is_err());
        assert!(Pacing::rate(2e6).is_err());
        assert_eq!(Pacing::rate(1000.0).unwrap().period(), Some(Duration::from_millis(1)));
        assert_eq!(Pacing::ClosedLoop.period(), None);
    }

    #[test]
    fn the_schedule_is_absolute_and_reports_late_cycles() {
        let start = Instant::now() + Duration::from_millis(2);
        let s = Schedule::new(start, Duration::from_millis(1));
        assert_eq!(s.due(5) - s.due(2), Duration::from_millis(3));
        let (due, late) = s.wait(0);
        assert_eq!(due, start);
        assert!(!late);
        assert!(Instant::now() >= start);
        // Fall 5 ms behind: cycle 1 is long overdue, and reported late.
        std::thread::sleep(Duration::from_millis(5));
        let (due, late) = s.wait(1);
        assert_eq!(due, start + Duration::from_millis(1));
        assert!(late);
        // The schedule does not slip: cycle 10 is still due at start + 10 ms.
        let (due, _) = s.wait(10);
        assert_eq!(due, start + Duration::from_millis(10));
    }

    #[test]
    fn late_threshold_is_a_tenth_of_the_period_at_least_10_us() {
        assert_eq!(late_threshold(Duration::from_millis(1)), Duration::from_micros(100));
        assert_eq!(late_threshold(Duration::from_micros(50)), Duration::from_micros(10));
    }
}
