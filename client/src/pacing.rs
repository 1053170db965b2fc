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
        Self { start: Instant::now() + period, period, cycle: 0 }
    }

    /// The period.
    pub fn period(&self) -> Duration {
        self.period
    }

    /// Waits for the next cycle's deadline; returns (its intended start,
    /// whether the loop reached it late).
    pub fn wait_next(&mut self) -> (Instant, bool) {
        let deadline = self.start + Duration::from_nanos((self.period.as_nanos() * self.cycle as u128) as u64);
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
