//! How a bench client paces its requests: a closed loop, or a rate on the
//! absolute-deadline periodic loop of [`crate::pacing::Pacer`].

use std::time::Duration;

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
}
