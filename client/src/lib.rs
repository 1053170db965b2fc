//! `sgp-client`: the client side of sgp.
//!
//! - [`bench`]: `sgp bench`, latency profiling against sgpd and raw iceoryx2.
//! - [`client`]: the Rust client of sgpd ([`client::Client`]).
//! - [`solver`]: one trait for "turn a sample into a solution", local or remote.
//! - [`spawn`]: starting sgpd as a child process.
//! - [`summary`], [`plot`]: what `sgp solve` reports.
//! - [`demo_cmd`]: `sgp demo`, the main job in one command.
//! - [`solve_cmd`]: `sgp solve`.
//! - [`load_cmd`]: `sgp load`, a checking load generator (one client process).
//! - [`pacing`]: the absolute-deadline periodic loop of a motion controller.
//! - [`wire_cmd`]: `sgp wire`, the protocol as JSON or as the Python module.
//! - [`exit`]: the command line's exit codes.

pub mod bench;
pub mod client;
pub mod demo_cmd;
pub mod exit;
pub mod load_cmd;
pub mod pacing;
pub mod plot;
pub mod solve_cmd;
pub mod solver;
pub mod spawn;
pub mod summary;
pub mod wire_cmd;
