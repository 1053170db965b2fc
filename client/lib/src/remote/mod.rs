//! The daemon's services over Zenoh (cargo feature `zenoh`, off by
//! default: the local path never links Zenoh): the remote client and what
//! it shares with the bridge, `sgp bridge zenoh` (`docs/remote.md`).
//!
//! - [`protocol`]: key expressions, the client id, error replies, the platform description.
//! - [`config`]: the Zenoh configurations (named endpoints, no scouting).
//! - [`client`]: [`client::RemoteClient`], the local client's calls over the network.

pub mod client;
pub mod config;
pub mod protocol;

pub use client::{
    RemoteCallError, RemoteClient, RemoteConnectError, RemoteOptions, RemoteSolveError, RemoteSubmitError,
    RemoteWaitError,
};
