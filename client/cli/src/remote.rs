//! `--remote`: the options of the commands that can ask a running sgpd
//! instead of solving in this process (`sgp solve`, `sgp fk`, `sgp
//! forward`), and the one way they connect: requiring the daemon to serve
//! the command's `--platform` (by content hash, from the service's
//! attributes), so that a daemon serving another platform is refused at
//! connect, before any answer is believed.

use std::time::Duration;

use clap::Args;
use sgp_client::client::{Client, ClientOptions, ConnectError, PlatformId, SolveError};
use sgp_core::Platform;
use sgp_ipc::wait::{WaitMode, WaitPolicy};

/// The daemon to ask instead of solving in this process.
#[derive(Debug, Clone, Args)]
pub struct RemoteArgs {
    /// Solve through a running sgpd instead of in this process (the output is
    /// the same, bit for bit; the daemon must serve the same --platform, by
    /// content hash, or it is refused at connect, exit 4).
    #[arg(long)]
    pub remote: bool,
    /// The daemon's service name (with --remote).
    #[arg(long, default_value = sgp_ipc::wire::DEFAULT_SERVICE, requires = "remote")]
    pub service: String,
    /// How long to wait for the daemon to be found, and then for each
    /// answer, in milliseconds (with --remote).
    #[arg(long, default_value_t = 1000, requires = "remote")]
    pub timeout_ms: u64,
}

/// A validated remote: the service, the timeout and the platform required.
#[derive(Debug, Clone)]
pub struct Remote {
    /// The daemon's service name.
    pub service: String,
    /// The connect timeout, and then each answer's.
    pub timeout: Duration,
    /// The platform the daemon must serve (the command's `--platform`).
    pub platform: PlatformId,
}

impl RemoteArgs {
    /// The remote, if `--remote` was given, requiring a daemon that serves
    /// `platform`.
    pub fn remote(&self, platform: &Platform) -> Option<Remote> {
        self.remote.then(|| Remote {
            service: self.service.clone(),
            timeout: Duration::from_millis(self.timeout_ms),
            platform: PlatformId::of(platform),
        })
    }
}

impl Remote {
    /// Connects, spinning for answers (a command-line batch wants them at
    /// once), to a daemon serving [`Remote::platform`]: another platform is
    /// [`ConnectError::PlatformMismatch`], a daemon that names none
    /// [`ConnectError::PlatformUnknown`] (both name the two platforms).
    pub fn connect(&self) -> Result<Client, ConnectError> {
        let options = ClientOptions {
            wait: WaitPolicy { mode: WaitMode::Spin, ..WaitPolicy::default() },
            connect_timeout: self.timeout,
            require_platform: Some(self.platform.clone()),
            ..ClientOptions::default()
        };
        Client::connect(&self.service, options)
    }
}

/// A daemon's answer to one row: the solution, or the row's failure (its
/// status name and a description, written as the offline run writes a
/// failed row); `Err` when there is no answer at all (the run stops).
pub fn row_outcome<T>(answer: Result<T, SolveError>) -> Result<Result<T, (&'static str, String)>, String> {
    match answer {
        Ok(sol) => Ok(Ok(sol)),
        Err(SolveError::Status { status, detail_index, detail_value }) => {
            Ok(Err((status.name(), format!("the daemon: {status} (detail {detail_index}, {detail_value})"))))
        }
        Err(e) => Err(e.to_string()),
    }
}
