//! The one wait policy of sgp: how the daemon waits for requests and how a
//! client waits for its response. Both poll first; what differs is when
//! they stop spinning and block on their iceoryx2 event listener.
//!
//! The policy only decides; the caller polls and blocks (each on its own
//! port), at most [`WAIT_SLICE`] at a time so that it can look at its stop
//! flag or deadline in between.

use std::time::Duration;

/// Longest single blocking wait (ms range): a blocked server or client
/// re-checks its stop flag or deadline at least this often.
pub const WAIT_SLICE: Duration = Duration::from_millis(20);
/// Shortest blocking wait (iceoryx2 0.10 treats a zero timeout as "forever").
pub const MIN_WAIT: Duration = Duration::from_millis(1);
/// Default hybrid spin window (us).
pub const DEFAULT_SPIN_US: u64 = 50;

/// How a process waits for the other side (the daemon for requests, a
/// client for its response).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum WaitMode {
    /// Busy-poll: the lowest latency, a core at 100 %.
    Spin,
    /// Busy-poll for a while (`--spin-us`), then block on the event.
    #[default]
    Hybrid,
    /// Block on the event at once (wake-ups cost tens of microseconds on a VM).
    Event,
}

// `ALL` is Rust's: cbindgen, which reads this crate for the C header's
// wire structs (client/ffi/cbindgen.toml), skips this block.
/// cbindgen:ignore
impl WaitMode {
    /// All modes, in order.
    pub const ALL: [WaitMode; 3] = [WaitMode::Spin, WaitMode::Hybrid, WaitMode::Event];

    /// `spin`, `hybrid` or `event`.
    pub fn name(self) -> &'static str {
        match self {
            WaitMode::Spin => "spin",
            WaitMode::Hybrid => "hybrid",
            WaitMode::Event => "event",
        }
    }
}

impl std::fmt::Display for WaitMode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for WaitMode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Self::ALL.into_iter().find(|m| m.name() == s).ok_or_else(|| format!("`{s}` is not one of spin, hybrid, event"))
    }
}

/// A wait mode with its hybrid spin window: the whole policy.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct WaitPolicy {
    /// Wait strategy: spin (busy-poll, a core at 100 %), hybrid (spin for
    /// --spin-us after the last activity, then block on the event), event
    /// (block whenever idle).
    #[cfg_attr(feature = "clap", arg(long = "wait", default_value = "hybrid", value_name = "spin|hybrid|event"))]
    pub mode: WaitMode,
    /// Hybrid mode: spin this long after the last activity before blocking.
    #[cfg_attr(
        feature = "clap",
        arg(long = "spin-us", value_name = "US", default_value = "50", value_parser = parse_spin_us)
    )]
    pub spin: Duration,
}

impl Default for WaitPolicy {
    fn default() -> Self {
        Self { mode: WaitMode::Hybrid, spin: Duration::from_micros(DEFAULT_SPIN_US) }
    }
}

/// Longest hybrid spin window (us): 10 s.
pub const MAX_SPIN_US: u64 = 10_000_000;

/// Parses `--spin-us` (whole microseconds, 0..=10 s).
pub fn parse_spin_us(s: &str) -> Result<Duration, String> {
    match s.parse::<u64>() {
        Ok(us) if us <= MAX_SPIN_US => Ok(Duration::from_micros(us)),
        _ => Err(format!("`{s}` is not a number of microseconds in 0..={MAX_SPIN_US}")),
    }
}

impl WaitPolicy {
    /// A policy of `mode` with spin window `spin`.
    pub fn new(mode: WaitMode, spin: Duration) -> Self {
        Self { mode, spin }
    }

    /// Whether to block (rather than spin) after `idle` without progress:
    /// since the last request (the daemon) or since sending (a client).
    #[inline]
    pub fn blocks_after(&self, idle: Duration) -> bool {
        match self.mode {
            WaitMode::Spin => false,
            WaitMode::Hybrid => idle >= self.spin,
            WaitMode::Event => true,
        }
    }

    /// Whether a client with this policy needs a response-ready listener
    /// (a spinning one asks the daemon for no wake-up).
    pub fn needs_listener(&self) -> bool {
        self.mode != WaitMode::Spin
    }

    /// The command-line arguments that give this policy to sgpd or a worker.
    pub fn to_args(&self) -> [String; 4] {
        ["--wait".into(), self.mode.name().into(), "--spin-us".into(), self.spin.as_micros().to_string()]
    }
}

impl From<WaitMode> for WaitPolicy {
    /// `mode` with the default spin window.
    fn from(mode: WaitMode) -> Self {
        Self { mode, ..Self::default() }
    }
}

impl std::fmt::Display for WaitPolicy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.mode {
            WaitMode::Hybrid => write!(f, "hybrid (spin {} us)", self.spin.as_micros()),
            m => write!(f, "{m}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_mode_blocks_when_it_should() {
        let p = |mode| WaitPolicy::new(mode, Duration::from_micros(50));
        assert!(!p(WaitMode::Spin).blocks_after(Duration::from_secs(100)));
        assert!(p(WaitMode::Event).blocks_after(Duration::ZERO));
        assert!(!p(WaitMode::Hybrid).blocks_after(Duration::from_micros(49)));
        assert!(p(WaitMode::Hybrid).blocks_after(Duration::from_micros(50)));
        assert_eq!("event".parse::<WaitMode>(), Ok(WaitMode::Event));
        assert!("busy".parse::<WaitMode>().unwrap_err().contains("spin, hybrid, event"));
        assert_eq!(parse_spin_us("0"), Ok(Duration::ZERO));
        assert!(parse_spin_us("10000001").is_err());
        assert!(parse_spin_us("-1").is_err());
    }
}
