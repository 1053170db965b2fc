//! An absolute-deadline periodic loop, as a motion controller runs: cycle k
//! starts at start + k * period; the loop sleeps until shortly before that
//! instant, then spins to it. Deadlines are absolute, so a late cycle does
//! not shift the ones after it. [`Pacing`] says whether a client runs on
//! such a loop or closed loop (each request as soon as the previous answer
//! is back).

use std::time::{Duration, Instant};

/// How long before a deadline the loop stops sleeping and starts spinning
/// (covers the OS's wake-up latency on these VMs).
pub const SPIN_BEFORE: Duration = Duration::from_micros(200);

/// A cycle counts as started late when it begins this long after its deadline.
pub fn late_threshold(period: Duration) -> Duration {
    (period / 10).max(Duration::from_micros(10))
}

/// The periodic clock.
#[derive(Debug, Clone, Copy)]
pub struct Pacer {
    start: Instant,
    period: Duration,
    cycle: u64,
}

impl Pacer {
    /// A clock whose first cycle starts one period from now.
    pub fn new(period: Duration) -> Self {
        Self::starting_at(Instant::now() + period, period)
    }

    /// A clock whose first cycle starts at `first`.
    pub fn starting_at(first: Instant, period: Duration) -> Self {
        Self { start: first, period, cycle: 0 }
    }

    /// When the next cycle is due.
    pub fn next_due(&self) -> Instant {
        self.start + Duration::from_nanos((self.period.as_nanos() * self.cycle as u128) as u64)
    }

    /// The period.
    pub fn period(&self) -> Duration {
        self.period
    }

    /// Waits for the next cycle's deadline; returns (its intended start,
    /// whether the loop reached it late).
    pub fn wait_next(&mut self) -> (Instant, bool) {
        let deadline = self.next_due();
        self.cycle += 1;
        let now = Instant::now();
        if now > deadline {
            return (deadline, now - deadline > late_threshold(self.period));
        }
        if deadline - now > SPIN_BEFORE {
            std::thread::sleep(deadline - now - SPIN_BEFORE);
        }
        while Instant::now() < deadline {
            std::hint::spin_loop();
        }
        (deadline, false)
    }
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

/// Highest request rate a client can be paced at (Hz).
pub const MAX_RATE_HZ: f64 = 1e6;

/// A rate that cannot pace a loop: not a number in (0, [`MAX_RATE_HZ`]] Hz.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("--rate {0}: must be a rate in (0, 1000000] Hz")]
pub struct RateError(pub f64);

impl Pacing {
    /// Paced at `hz` requests per second (0 < hz <= 1 MHz).
    pub fn rate(hz: f64) -> Result<Self, RateError> {
        if !(hz.is_finite() && hz > 0.0 && hz <= MAX_RATE_HZ) {
            return Err(RateError(hz));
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_schedule_is_absolute_and_reports_late_cycles() {
        let start = Instant::now() + Duration::from_millis(2);
        let mut p = Pacer::starting_at(start, Duration::from_millis(1));
        assert_eq!(p.next_due(), start);
        let (due, late) = p.wait_next();
        assert_eq!(due, start);
        assert!(!late && Instant::now() >= start);
        // Fall 5 ms behind: cycle 1 is long overdue, and reported late.
        std::thread::sleep(Duration::from_millis(5));
        let (due, late) = p.wait_next();
        assert_eq!(due, start + Duration::from_millis(1));
        assert!(late);
        // The schedule does not slip.
        assert_eq!(p.next_due(), start + Duration::from_millis(2));
    }

    /// A cycle begun after its deadline but within the threshold is on
    /// time: the deadline 1 us ago, the threshold 1 s (a tenth of 10 s).
    #[test]
    fn a_cycle_begun_within_the_threshold_is_not_late() {
        let period = Duration::from_secs(10);
        let start = Instant::now() - Duration::from_micros(1);
        let mut p = Pacer::starting_at(start, period);
        let (due, late) = p.wait_next();
        assert!(Instant::now() - due < late_threshold(period), "this test was descheduled for a second");
        assert_eq!((due, late), (start, false));
        assert_eq!(p.next_due(), start + period);
    }

    #[test]
    fn late_threshold_is_a_tenth_of_the_period_at_least_10_us() {
        assert_eq!(late_threshold(Duration::from_millis(1)), Duration::from_micros(100));
        assert_eq!(late_threshold(Duration::from_micros(50)), Duration::from_micros(10));
    }

    #[test]
    fn rates_are_checked() {
        assert!(Pacing::rate(0.0).is_err());
        assert!(Pacing::rate(-5.0).is_err());
        assert!(Pacing::rate(f64::NAN).is_err());
        assert!(Pacing::rate(2e6).is_err());
        assert_eq!(Pacing::rate(1000.0).unwrap().period(), Some(Duration::from_millis(1)));
        assert_eq!(Pacing::ClosedLoop.period(), None);
    }
}
