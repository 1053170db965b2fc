//! `sgpd`: the shared-memory inverse-dynamics daemon.
//!
//! - [`config`]: the command line and its validated configuration.
//! - [`server`]: the iceoryx2 ports and the one request loop (physics or echo).
//! - [`stats`]: counters, the housekeeping thread, the summary.
//! - [`live`]: the live statistics the housekeeping thread publishes (`N/stats`).
//! - [`metrics`]: `--metrics`, the live statistics over HTTP for Prometheus.
//!
//! The real-time settings, the signal flag, the wait policy and the
//! wake-ups are `sgp-ipc`'s, shared with the clients.

pub mod config;
pub mod live;
pub mod metrics;
pub mod server;
pub mod stats;

pub use config::{Args, Config, Serve};
pub use server::{run, DaemonError};
