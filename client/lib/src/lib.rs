//! `sgp-client`: the Rust client library of sgpd.
//!
//! - [`client`]: the client of sgpd ([`client::Client`]).
//! - [`in_flight`]: what the local and remote clients do alike with a request (slots, seal, the calls made of submit and wait).
//! - [`calls`]: the calls of every client (local or remote), written once on one primitive.
//! - [`solver`]: one trait for "turn a sample into a solution", local or remote.
//! - [`spawn`]: starting sgpd as a child process.
//! - [`services`]: the sgpd services running, for "did you mean ...?".
//! - [`counts`]: [`counts::RunCounts`], what every client run counts, and whether it is valid.
//! - [`pacing`]: the absolute-deadline periodic loop of a motion controller.
//! - [`requests`]: the request samples of each kind for a trajectory.
//! - `remote` (feature `zenoh`): the remote client, through `sgp bridge zenoh`.
//!
//! It links neither the daemon nor the command line (no plotting, no font):
//! `cargo tree -p sgp-client -e normal` shows what it brings.

pub mod calls;
pub mod client;
pub mod counts;
pub mod in_flight;
pub mod pacing;
#[cfg(feature = "zenoh")]
pub mod remote;
pub mod requests;
pub mod services;
pub mod solver;
pub mod spawn;
