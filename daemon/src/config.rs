//! `sgpd`'s command line and its validated configuration.

use std::path::PathBuf;
use std::time::Duration;

use clap::Parser;
use sgp_core::platform_file::{load_platform, PlatformError};
use sgp_core::Platform;
use sgp_ipc::attributes::{PlatformId, Serves};
use sgp_ipc::service::{DEFAULT_MAX_CLIENTS, DEFAULT_SERVICE};
pub use sgp_ipc::wait::{WaitMode, WaitPolicy};

/// Answers inverse-dynamics requests of Stewart-Gough platforms over
/// iceoryx2 shared memory: the six actuator forces and the 18 joint
/// constraint forces of each sample, for many client processes at once.
#[derive(Debug, Clone, Parser)]
#[command(name = "sgpd", version, about, after_help = sgp_ipc::exit::TABLE)]
pub struct Args {
    /// Built-in platform name (tsai2000) or a platform TOML file.
    #[arg(long, default_value = "tsai2000", value_name = "tsai2000|FILE.toml", conflicts_with = "echo")]
    pub platform: String,
    /// Answer every request with its seq, tag and t and zeros, without
    /// solving: the same server loop as the physics, the raw baseline of
    /// `sgp bench --raw`.
    #[arg(long)]
    pub echo: bool,
    /// The iceoryx2 service name.
    #[arg(long, default_value = DEFAULT_SERVICE)]
    pub service: String,
    /// How the request loop waits.
    #[command(flatten)]
    pub wait: WaitPolicy,
    /// Pin the request thread to this CPU (best effort).
    #[arg(long)]
    pub cpu: Option<usize>,
    /// Run the request thread SCHED_FIFO at this priority, 1..99 (best effort).
    #[arg(long, value_parser = clap::value_parser!(i32).range(1..=99))]
    pub rt_priority: Option<i32>,
    /// Lock all memory (mlockall; best effort).
    #[arg(long)]
    pub mlock: bool,
    /// The rate (Hz) of the `cue` kind: its time step is 1 / HZ, and each
    /// client's samples must come that far apart in t (docs/wire.md,
    /// "Motion cueing"). 1 to 100000.
    #[arg(long, default_value_t = sgp_ipc::handler::DEFAULT_CUE_RATE, value_name = "HZ")]
    pub cue_rate: f64,
    /// Most clients served at once; bounds the shared-memory footprint.
    #[arg(long, default_value_t = DEFAULT_MAX_CLIENTS, value_parser = parse_max_clients)]
    pub max_clients: usize,
    /// Log the summary every SECS seconds (0: never).
    #[arg(long, default_value_t = 0.0, value_name = "SECS")]
    pub stats_every: f64,
    /// Write the service-time histogram (.hgrm, microseconds) here at shutdown.
    #[arg(long, value_name = "FILE")]
    pub hgrm_out: Option<PathBuf>,
    /// Publish the live statistics (service `N/stats`, and `--metrics`)
    /// every SECS seconds; at least 0.01.
    #[arg(long, default_value_t = 1.0, value_name = "SECS")]
    pub stats_period: f64,
    /// Serve the live statistics as Prometheus metrics over HTTP on this
    /// address (HOST:PORT, or a port on 127.0.0.1; 127.0.0.1:9464 without a
    /// value). Off by default.
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = crate::metrics::DEFAULT_ADDR, value_parser = crate::metrics::parse_addr)]
    pub metrics: Option<std::net::SocketAddr>,
    /// Write the final summary as JSON here at shutdown: requests by status,
    /// service-time percentiles (ns), unanswered, receive errors, failed
    /// wake-ups, heap allocations (sgp, iceoryx2), uptime (s), requests.
    #[arg(long, value_name = "FILE")]
    pub stats_json: Option<PathBuf>,
}

fn parse_max_clients(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(n) if (1..=256).contains(&n) => Ok(n),
        _ => Err(format!("`{s}` is not a number of clients in 1..=256")),
    }
}

/// Why the arguments do not make a configuration.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The platform could not be loaded.
    #[error(transparent)]
    Platform(#[from] PlatformError),
    /// `--stats-every` is negative or not a number.
    #[error("--stats-every must be >= 0 seconds, found {0}")]
    StatsEvery(f64),
    /// `--stats-period` is under 10 ms or not a number.
    #[error("--stats-period must be at least 0.01 seconds, found {0}")]
    StatsPeriod(f64),
    /// The service name is empty.
    #[error("--service must not be empty")]
    Service,
    /// `--cue-rate` is not in 1..=100000 Hz.
    #[error("--cue-rate must be in [1, 100000] Hz, found {0}")]
    CueRate(f64),
}

/// What the daemon answers with.
#[derive(Debug, Clone)]
pub enum Serve {
    /// The inverse dynamics of this model.
    Physics(Box<Platform>),
    /// Zeros (`--echo`).
    Echo,
}

impl Serve {
    /// What the service's attributes say the daemon serves: the platform's
    /// name and content hash, or echo. `--echo` claims no platform on
    /// purpose: it answers zeros, and a client that requires a platform
    /// must be refused by it, not handed zeros (docs/wire.md, "Service
    /// attributes").
    pub fn identity(&self) -> Serves {
        match self {
            Serve::Physics(model) => Serves::Physics(PlatformId::of(model)),
            Serve::Echo => Serves::Echo,
        }
    }
}

/// A validated daemon configuration.
#[derive(Debug, Clone)]
pub struct Config {
    /// What it answers with.
    pub serve: Serve,
    /// The iceoryx2 service name.
    pub service: String,
    /// How the request loop waits.
    pub wait: WaitPolicy,
    /// CPU to pin the request thread to.
    pub cpu: Option<usize>,
    /// SCHED_FIFO priority of the request thread.
    pub rt_priority: Option<i32>,
    /// mlockall.
    pub mlock: bool,
    /// Client bound.
    pub max_clients: usize,
    /// The `cue` kind's rate (Hz): time step 1 / cue_rate.
    pub cue_rate: f64,
    /// Periodic summary interval.
    pub stats_every: Option<Duration>,
    /// Histogram file.
    pub hgrm_out: Option<PathBuf>,
    /// JSON summary file.
    pub stats_json: Option<PathBuf>,
    /// The live statistics' period.
    pub stats_period: Duration,
    /// The metrics endpoint's address, if on.
    pub metrics: Option<std::net::SocketAddr>,
}

impl Config {
    /// Validates the arguments and loads the platform.
    pub fn from_args(a: &Args) -> Result<Self, ConfigError> {
        if !(a.stats_every >= 0.0 && a.stats_every.is_finite()) {
            return Err(ConfigError::StatsEvery(a.stats_every));
        }
        if !(a.stats_period.is_finite() && a.stats_period >= sgp_ipc::stats_wire::MIN_PERIOD.as_secs_f64()) {
            return Err(ConfigError::StatsPeriod(a.stats_period));
        }
        if a.service.is_empty() {
            return Err(ConfigError::Service);
        }
        if !(a.cue_rate.is_finite() && (1.0..=100_000.0).contains(&a.cue_rate)) {
            return Err(ConfigError::CueRate(a.cue_rate));
        }
        Ok(Self {
            serve: if a.echo { Serve::Echo } else { Serve::Physics(Box::new(load_platform(&a.platform)?)) },
            service: a.service.clone(),
            wait: a.wait,
            cpu: a.cpu,
            rt_priority: a.rt_priority,
            mlock: a.mlock,
            max_clients: a.max_clients,
            cue_rate: a.cue_rate,
            stats_every: (a.stats_every > 0.0).then(|| Duration::from_secs_f64(a.stats_every)),
            hgrm_out: a.hgrm_out.clone(),
            stats_json: a.stats_json.clone(),
            stats_period: Duration::from_secs_f64(a.stats_period),
            metrics: a.metrics,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `sgpd ARGS` as a configuration, or the reason it is not one (a
    /// clap error's text, or the `ConfigError`'s).
    fn config(args: &[&str]) -> Result<Config, String> {
        let a = Args::try_parse_from(std::iter::once("sgpd").chain(args.iter().copied())).map_err(|e| e.to_string())?;
        Config::from_args(&a).map_err(|e| e.to_string())
    }

    #[test]
    fn each_bound_is_taken_and_the_next_value_refused() {
        let cases: [(&[&str], &[&str], &str); 6] = [
            (
                &["--stats-period", "0.01"],
                &["--stats-period", "0.0099"],
                "--stats-period must be at least 0.01 seconds",
            ),
            (&["--cue-rate", "100000"], &["--cue-rate", "100000.5"], "--cue-rate must be in [1, 100000] Hz"),
            (&["--cue-rate", "1"], &["--cue-rate", "0.99"], "--cue-rate must be in [1, 100000] Hz"),
            (&["--max-clients", "256"], &["--max-clients", "257"], "is not a number of clients in 1..=256"),
            (&["--max-clients", "1"], &["--max-clients", "0"], "is not a number of clients in 1..=256"),
            (&["--stats-every", "0"], &["--stats-every=-0.5"], "--stats-every must be >= 0 seconds"),
        ];
        for (ok, bad, why) in cases {
            assert!(config(ok).is_ok(), "{ok:?}: {:?}", config(ok).err());
            let e = config(bad).err().unwrap_or_else(|| panic!("{bad:?} taken"));
            assert!(e.contains(why), "{bad:?}: {e}");
        }
    }

    #[test]
    fn the_options_are_carried_into_the_configuration() {
        let c = config(&["--cpu", "1", "--rt-priority", "5", "--mlock", "--max-clients", "7", "--cue-rate", "250"])
            .unwrap();
        assert_eq!((c.cpu, c.rt_priority, c.mlock, c.max_clients, c.cue_rate), (Some(1), Some(5), true, 7, 250.0));
        // --stats-every 0 (the default) is never; a period is that period.
        assert_eq!(config(&[]).unwrap().stats_every, None);
        assert_eq!(config(&["--stats-every", "2.5"]).unwrap().stats_every, Some(Duration::from_millis(2500)));
        assert_eq!(config(&["--stats-period", "0.25"]).unwrap().stats_period, Duration::from_millis(250));
        assert!(matches!(config(&["--echo"]).unwrap().serve, Serve::Echo));
        assert!(matches!(config(&[]).unwrap().serve, Serve::Physics(m) if m.name() == "tsai2000"));
    }
}
