//! `sgpd`: the shared-memory inverse-dynamics daemon.
//!
//! - [`config`]: the command line and its validated configuration.
//! - [`server`]: the iceoryx2 ports and the request loop.
//! - [`stats`]: counters, the housekeeping thread, the summary.
//! - [`realtime`]: CPU affinity, SCHED_FIFO, mlockall (best effort).
//! - [`signals`]: SIGINT and SIGTERM.

pub mod config;
pub mod realtime;
pub mod server;
pub mod signals;
pub mod stats;

pub use config::{Args, Config, WaitMode};
pub use server::{run, DaemonError};
