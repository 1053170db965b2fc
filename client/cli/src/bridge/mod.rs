//! `sgp bridge zenoh`: the daemon's services over Zenoh, for clients on
//! other hosts (`docs/remote.md`). The bridge is an iceoryx2 client of the
//! local sgpd (so the daemon's real-time loop never meets Zenoh's async
//! runtime) and a Zenoh peer that declares one queryable per request kind,
//! `sgp/<service>/inverse|forward|fk`, and `sgp/<service>/platform`.
//!
//! - [`relay`]: takes the queries and relays them to the daemon, one
//!   connection per remote client, reconnecting when the daemon comes back.
//!
//! Zenoh's callback sends each query's request to the daemon itself and
//! replies the answer if it comes within `--inline-us`; the relay thread
//! replies the answers that come later (it waits for such hand-overs by the
//! one wait policy, `--wait`, `--spin-us`, and polls the daemon's
//! connections while requests are in flight).

pub mod relay;

use std::path::PathBuf;
use std::time::Duration;

use clap::{Args, Subcommand};
use sgp_client::remote::config::{self, Endpoints};
use sgp_client::remote::protocol;
use sgp_ipc::wait::WaitPolicy;
use sgp_ipc::wire::{Kind, DEFAULT_SERVICE};
use zenoh::Wait;

use crate::exit::{Failure, OK};
use relay::{Incoming, Shared, Target};

/// `sgp bridge`: the daemon's services over a network transport.
#[derive(Debug, Args)]
pub struct BridgeArgs {
    /// The transport.
    #[command(subcommand)]
    pub transport: Transport,
}

/// The transports a bridge can serve.
#[derive(Debug, Subcommand)]
pub enum Transport {
    /// Serve the local sgpd over Zenoh: one queryable per request kind
    /// (`sgp/<service>/<kind>`) and the platform (`sgp/<service>/platform`).
    #[command(after_help = sgp_ipc::exit::TABLE)]
    Zenoh(ZenohBridgeArgs),
}

/// `sgp bridge zenoh` options.
#[derive(Debug, Clone, Args)]
pub struct ZenohBridgeArgs {
    /// The local daemon's service name, also the key expressions' second chunk.
    #[arg(long, default_value = DEFAULT_SERVICE)]
    pub service: String,
    /// Zenoh endpoint to listen on (repeatable) [default: tcp/127.0.0.1:7447,
    /// loopback only; see docs/remote.md to open it to a network]. Port 0
    /// (`tcp/127.0.0.1:0`) takes a free port, which the ready line names.
    #[arg(long = "listen", value_name = "ENDPOINT", value_parser = sgp_client::remote::config::endpoint)]
    pub listen: Vec<String>,
    /// Zenoh endpoint to connect to, for instance a Zenoh router (repeatable).
    #[arg(long = "connect", value_name = "ENDPOINT", value_parser = sgp_client::remote::config::endpoint)]
    pub connect: Vec<String>,
    /// A Zenoh configuration file (JSON5) for what these options do not set
    /// (TLS, access control, ...); scouting stays off whatever it says.
    #[arg(long = "zenoh-config", value_name = "FILE")]
    pub zenoh_config: Option<PathBuf>,
    /// How long the daemon may take to answer a request before the query is
    /// answered `daemon_unavailable` (ms).
    #[arg(long, default_value_t = 250)]
    pub daemon_timeout_ms: u64,
    /// At most this many remote clients at once (each has its own
    /// connection to the daemon, and so its own forward-kinematics warm start).
    #[arg(long, default_value_t = 8)]
    pub max_remote_clients: usize,
    /// A remote client's connection to the daemon is closed after this long
    /// without a query (s).
    #[arg(long, default_value_t = 30)]
    pub idle_s: u64,
    /// How long Zenoh's receiving thread looks for the daemon's answer to a
    /// query it has just sent, to reply itself (us; it yields the CPU
    /// between looks); a later answer is replied by the relay thread.
    /// 0: every answer by the relay thread.
    #[arg(long, default_value_t = 200)]
    pub inline_us: u64,
    /// Answer every request query with its own payload, with no daemon: the
    /// raw Zenoh get/reply baseline of `sgp bench --zenoh` (internal).
    #[arg(long, hide = true)]
    pub raw_echo: bool,
    /// How the relay thread waits for the queries the receiving thread
    /// leaves it (answers later than --inline-us).
    #[command(flatten)]
    pub wait: WaitPolicy,
}

/// A validated bridge configuration.
#[derive(Debug, Clone)]
pub struct BridgeConfig {
    /// The daemon's service.
    pub service: String,
    /// The Zenoh endpoints and file.
    pub endpoints: Endpoints,
    /// The daemon's answer timeout.
    pub daemon_timeout: Duration,
    /// Remote clients at once.
    pub max_remote_clients: usize,
    /// Idle time after which a remote client's connection is closed.
    pub idle: Duration,
    /// How long a callback waits for its query's answer (`--inline-us`).
    pub inline: Duration,
    /// Echo mode (no daemon).
    pub raw_echo: bool,
    /// The relay thread's wait policy.
    pub wait: WaitPolicy,
}

impl BridgeConfig {
    /// Checks the options.
    pub fn from_args(a: &ZenohBridgeArgs) -> Result<Self, Failure> {
        protocol::check_service(&a.service).map_err(Failure::input)?;
        if a.daemon_timeout_ms == 0 {
            return Err(Failure::input("--daemon-timeout-ms must be at least 1"));
        }
        let max = sgp_ipc::service::DEFAULT_MAX_CLIENTS;
        if a.max_remote_clients == 0 || a.max_remote_clients > max {
            return Err(Failure::input(format!(
                "--max-remote-clients must be 1 to {max} (the daemon's default --max-clients)"
            )));
        }
        if a.idle_s == 0 {
            return Err(Failure::input("--idle-s must be at least 1"));
        }
        let endpoints =
            Endpoints { listen: a.listen.clone(), connect: a.connect.clone(), file: a.zenoh_config.clone() };
        // The configuration is made (and so checked) here, before anything starts.
        config::bridge(&endpoints).map_err(Failure::input)?;
        Ok(Self {
            service: a.service.clone(),
            endpoints,
            daemon_timeout: Duration::from_millis(a.daemon_timeout_ms),
            max_remote_clients: a.max_remote_clients,
            idle: Duration::from_secs(a.idle_s),
            inline: Duration::from_micros(a.inline_us),
            raw_echo: a.raw_echo,
            wait: a.wait,
        })
    }
}

/// `tcp/HOST:0` as `tcp/HOST:PORT` with a port the kernel has free now
/// (the ready line then names it); any other endpoint as it is.
fn free_port(endpoint: &str) -> Result<String, Failure> {
    let Some(host) = endpoint.strip_prefix("tcp/").and_then(|r| r.strip_suffix(":0")) else {
        return Ok(endpoint.to_string());
    };
    let port = std::net::TcpListener::bind((host.trim_start_matches('[').trim_end_matches(']'), 0))
        .and_then(|l| l.local_addr())
        .map_err(|e| Failure::runtime(format!("cannot find a free port for {endpoint}: {e}")))?
        .port();
    Ok(format!("tcp/{host}:{port}"))
}

/// Runs the bridge until SIGINT or SIGTERM.
pub fn run(config: &BridgeConfig) -> Result<u8, Failure> {
    sgp_ipc::signals::install().map_err(Failure::runtime)?;
    let mut endpoints = config.endpoints.clone();
    endpoints.listen = endpoints.listen.iter().map(|e| free_port(e)).collect::<Result<_, _>>()?;
    let zconfig = config::bridge(&endpoints).map_err(Failure::input)?;
    let listen = zconfig.get_json("listen/endpoints").unwrap_or_default();
    let listen = serde_json::from_str::<Vec<String>>(&listen).map(|v| v.join(", ")).unwrap_or(listen);
    let session = zenoh::open(zconfig).wait().map_err(|e| Failure::runtime(format!("zenoh: {e}")))?;
    let (shared, woken) = Shared::new(config);
    let shared = std::sync::Arc::new(shared);
    let mut queryables = Vec::new();
    let targets = Kind::ALL.into_iter().map(Target::Kind).chain([Target::Platform]);
    for target in targets {
        let key = match target {
            Target::Kind(k) => protocol::kind_key(&config.service, k),
            Target::Platform => protocol::platform_key(&config.service),
        };
        let shared = shared.clone();
        let raw_echo = config.raw_echo;
        let q = session
            .declare_queryable(&key)
            .callback(move |query| {
                if raw_echo {
                    let payload = query.payload().map(|p| p.to_bytes().into_owned()).unwrap_or_default();
                    let _ = query.reply(query.key_expr().clone(), payload).wait();
                    return;
                }
                shared.serve(Incoming { target, query });
            })
            .wait()
            .map_err(|e| Failure::runtime(format!("zenoh: cannot declare the queryable `{key}`: {e}")))?;
        queryables.push(q);
    }
    eprintln!(
        "sgp bridge: ready on `{}` (pid {}): zenoh listening on {listen}, keys sgp/{}/{{inverse,forward,fk,platform}}{}",
        config.service,
        std::process::id(),
        config.service,
        if config.raw_echo { ", raw echo (no daemon)" } else { "" }
    );
    if config.raw_echo {
        while !sgp_ipc::signals::stop_requested() {
            std::thread::sleep(Duration::from_millis(20));
        }
    } else {
        relay::run(&shared, &woken, config.wait);
    }
    for q in queryables {
        let _ = q.undeclare().wait();
    }
    if !config.raw_echo {
        eprintln!("sgp bridge: {}", shared.summary());
    }
    let _ = session.close().wait();
    Ok(OK)
}
