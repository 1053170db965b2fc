//! `--remote`: the options of the commands that can ask a running sgpd
//! instead of solving in this process (`sgp solve`, `sgp fk`, `sgp
//! forward`), and the one way they connect: requiring the daemon to serve
//! the command's `--platform` (by content hash, from the service's
//! attributes), so that a daemon serving another platform is refused at
//! connect, before any answer is believed.

use std::time::Duration;

use clap::Args;
use sgp_client::calls::Calls;
use sgp_client::client::{Client, ClientOptions, ConnectError, FkStart, PlatformId, SolveError};
use sgp_client::services::no_daemon_hint;
use sgp_client::solver::{Fatal, SampleFailure, SampleSolver};
use sgp_core::forward_dynamics::FdSolution;
use sgp_core::forward_kinematics::{FkSolution, LimbInput};
use sgp_core::limits::LimitCheck;
use sgp_core::{Platform, Sample, Solution, Status};
use sgp_ipc::wait::{WaitMode, WaitPolicy};
use sgp_ipc::wire::SampleOut;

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
    /// With --remote: ask the daemon on another host, through its `sgp bridge
    /// zenoh` at this Zenoh endpoint (for instance tcp/127.0.0.1:7447).
    #[cfg(feature = "zenoh")]
    #[arg(long, value_name = "ENDPOINT", requires = "remote", value_parser = sgp_client::remote::config::endpoint)]
    pub zenoh: Option<String>,
    /// With --zenoh: a Zenoh configuration file (JSON5) for what the endpoint
    /// does not say (TLS, ...); scouting stays off.
    #[cfg(feature = "zenoh")]
    #[arg(long, value_name = "FILE", requires = "zenoh")]
    pub zenoh_config: Option<std::path::PathBuf>,
}

/// How the daemon is reached.
#[derive(Debug, Clone)]
pub enum Route {
    /// On this host, over iceoryx2.
    Local,
    /// Through a bridge, over Zenoh.
    #[cfg(feature = "zenoh")]
    Zenoh(sgp_client::remote::config::Endpoints),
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
    /// How it is reached.
    pub route: Route,
}

impl RemoteArgs {
    /// The remote, if `--remote` was given, requiring a daemon that serves
    /// `platform`.
    pub fn remote(&self, platform: &Platform) -> Option<Remote> {
        #[cfg(feature = "zenoh")]
        let route = match &self.zenoh {
            Some(e) => Route::Zenoh(sgp_client::remote::config::Endpoints {
                connect: vec![e.clone()],
                file: self.zenoh_config.clone(),
                ..Default::default()
            }),
            None => Route::Local,
        };
        #[cfg(not(feature = "zenoh"))]
        let route = Route::Local;
        self.remote.then(|| Remote {
            service: self.service.clone(),
            timeout: Duration::from_millis(self.timeout_ms),
            platform: PlatformId::of(platform),
            route,
        })
    }
}

/// A connection to the daemon, here or through a bridge: the same calls,
/// each answer as a row's outcome (see [`row_outcome`]).
#[derive(Debug)]
// Connected once per command: the local client's size (its in-flight table) costs nothing.
#[allow(clippy::large_enum_variant)]
pub enum Connection {
    /// Over iceoryx2.
    Local(Client),
    /// Over Zenoh.
    #[cfg(feature = "zenoh")]
    Zenoh(sgp_client::remote::RemoteClient),
}

/// One row's outcome: the solution, or the row's failure (its status name
/// and a description, written as the offline run writes a failed row);
/// `Err` when there is no answer at all (the run stops).
pub type RowOutcome<T> = Result<Result<T, (&'static str, String)>, String>;

fn status_row<T>(status: Status, detail_index: u32, detail_value: f64) -> RowOutcome<T> {
    Ok(Err((status.name(), format!("the daemon: {status} (detail {detail_index}, {detail_value})"))))
}

/// A daemon's answer to one row (through either client).
pub fn row_outcome<T, E: std::fmt::Display>(answer: Result<T, SolveError<E>>) -> RowOutcome<T> {
    match answer {
        Ok(sol) => Ok(Ok(sol)),
        Err(SolveError::Status { status, detail_index, detail_value }) => {
            status_row(status, detail_index, detail_value)
        }
        Err(e) => Err(e.to_string()),
    }
}

impl Connection {
    /// Inverse dynamics of one sample: the answer (any status).
    pub fn call(&mut self, s: &Sample, timeout: Duration) -> Result<SampleOut, String> {
        match self {
            Connection::Local(c) => c.call(s, timeout).map(|(o, _)| o).map_err(|e| e.to_string()),
            #[cfg(feature = "zenoh")]
            Connection::Zenoh(c) => c.call(s, timeout).map(|(o, _)| o).map_err(|e| e.to_string()),
        }
    }

    /// Forward dynamics of one row.
    pub fn forward(&mut self, s: &Sample, tau: &[f64; 6], timeout: Duration) -> RowOutcome<FdSolution> {
        match self {
            Connection::Local(c) => row_outcome(c.forward(s, tau, timeout)),
            #[cfg(feature = "zenoh")]
            Connection::Zenoh(c) => row_outcome(c.forward(s, tau, timeout)),
        }
    }

    /// Forward kinematics of one row.
    pub fn fk(&mut self, t: f64, input: &LimbInput, start: FkStart, timeout: Duration) -> RowOutcome<FkSolution> {
        match self {
            Connection::Local(c) => row_outcome(c.fk(t, input, start, timeout)),
            #[cfg(feature = "zenoh")]
            Connection::Zenoh(c) => row_outcome(c.fk(t, input, start, timeout)),
        }
    }
}

/// `sgp solve --remote`: the daemon as the sample solver, waiting up to
/// the remote's timeout for each answer.
#[derive(Debug)]
pub struct RemoteSolver {
    /// The connection.
    pub connection: Connection,
    /// Each answer's timeout.
    pub timeout: Duration,
    /// The limits the last answer broke (its warnings).
    pub limits: LimitCheck,
}

impl RemoteSolver {
    /// A remote solver on `connection`, waiting up to `timeout` for each answer.
    pub fn new(connection: Connection, timeout: Duration) -> Self {
        Self { connection, timeout, limits: LimitCheck::default() }
    }
}

impl SampleSolver for RemoteSolver {
    fn last_limits(&self) -> LimitCheck {
        self.limits
    }

    fn try_solve(&mut self, s: &Sample) -> Result<Result<Solution, SampleFailure>, Fatal> {
        let r = self.connection.call(s, self.timeout).map_err(Fatal)?;
        self.limits = r.limit_check();
        match r.status() {
            Some(Status::Ok) => Ok(Ok(r.solution())),
            Some(status) => Ok(Err(SampleFailure::Remote(status))),
            None => Err(Fatal(format!("the daemon answered unknown status code {}", r.status))),
        }
    }
}

/// Connects first, when `--remote` was given (a daemon that is absent or
/// serves another platform leaves no output behind): the connection and
/// each answer's timeout.
pub fn connect_first(remote: &Option<Remote>) -> Result<Option<(Connection, Duration)>, String> {
    remote.as_ref().map(|r| Ok((r.connect()?, r.timeout))).transpose()
}

impl Remote {
    /// Connects to a daemon serving [`Remote::platform`] (spinning for
    /// answers when local: a command-line batch wants them at once): another
    /// platform is refused at connect, and the error names both.
    pub fn connect(&self) -> Result<Connection, String> {
        match &self.route {
            Route::Local => {
                let options = ClientOptions {
                    wait: WaitPolicy { mode: WaitMode::Spin, ..WaitPolicy::default() },
                    connect_timeout: self.timeout,
                    require_platform: Some(self.platform.clone()),
                    ..ClientOptions::default()
                };
                Client::connect(&self.service, options).map(Connection::Local).map_err(|e| match e {
                    ConnectError::NoDaemon { .. } => format!("{e}; {}", no_daemon_hint(&self.service)),
                    e => e.to_string(),
                })
            }
            #[cfg(feature = "zenoh")]
            Route::Zenoh(endpoints) => {
                let options = sgp_client::remote::RemoteOptions {
                    endpoints: endpoints.clone(),
                    connect_timeout: self.timeout,
                    tag: None,
                    require_platform: Some(self.platform.clone()),
                };
                sgp_client::remote::RemoteClient::connect(&self.service, options)
                    .map(Connection::Zenoh)
                    .map_err(|e| e.to_string())
            }
        }
    }
}
