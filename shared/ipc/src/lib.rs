//! `sgp-ipc`: what the processes of sgp (the daemon, the clients, the
//! command line) share, on top of the physics of `sgp-core`.
//!
//! - [`wire`]: the zero-copy request and response structs and their layout tables.
//! - [`wire_bytes`]: the wire structs as bytes, for transports that carry bytes (the Zenoh bridge).
//! - [`handler`]: the daemon's request handler (check, solve, answer), without the IPC.
//! - [`service`]: the iceoryx2 services, their settings and limits.
//! - [`attributes`]: what the daemon's service says it serves (platform hash, name, wire version).
//! - [`wait`]: the one wait policy of the daemon and of the clients.
//! - [`wakers`]: the listener-id wake-up cache of a server.
//! - [`state`]: the state page: the daemon's spinning flag and the clients' blocked flags.
//! - [`stats_wire`]: the daemon's live statistics service `N/stats` and its layout.
//! - [`realtime`]: CPU affinity, SCHED_FIFO, mlockall (best effort).
//! - [`signals`]: SIGINT and SIGTERM as a flag.
//! - [`latency`]: latency histograms, percentile summaries, `.hgrm` files.
//! - [`exit`]: the exit codes of `sgp` and `sgpd`, one table.

pub mod attributes;
pub mod exit;
pub mod handler;
pub mod latency;
pub mod realtime;
pub mod service;
pub mod signals;
pub mod state;
pub mod stats_wire;
pub mod wait;
pub mod wakers;
pub mod wire;
pub mod wire_bytes;
