//! `sgp-client`: the client side of sgp.
//!
//! - [`client`]: the Rust client of sgpd ([`client::Client`]).
//! - [`solver`]: one trait for "turn a sample into a solution", local or remote.
//! - [`summary`], [`plot`]: what `sgp solve` reports.
//! - [`solve_cmd`]: `sgp solve`.
//! - [`exit`]: the command line's exit codes.

pub mod client;
pub mod exit;
pub mod plot;
pub mod solve_cmd;
pub mod solver;
pub mod summary;
