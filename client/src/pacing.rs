//! An absolute-deadline periodic loop, as a motion controller runs: cycle k
//! starts at start + k * period; the loop sleeps until shortly before that
//! instant, then spins to it. Deadlines are absolute, so a late cycle does
//! not shift the ones after it.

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

    #[test]
    fn late_threshold_is_a_tenth_of_the_period_at_least_10_us() {
        assert_eq!(late_threshold(Duration::from_millis(1)), Duration::from_micros(100));
        assert_eq!(late_threshold(Duration::from_micros(50)), Duration::from_micros(10));
    }
}
