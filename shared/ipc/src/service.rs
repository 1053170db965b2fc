//! The iceoryx2 services of sgp and the one set of builder settings every
//! process uses. The daemon creates (or reopens) them with every limit; a
//! client only opens them, passing the types and the behaviour flags, never
//! the limits (iceoryx2 treats an opener's limits as minimums, and a client
//! cannot know the daemon's `--max-clients`).
//!
//! Three services per name N:
//! - N: request-response, [`RequestHeader`] + a slice of up to [`WINDOW`]
//!   [`SampleIn`] -> [`ResponseHeader`] + as many [`SampleOut`];
//! - N + [`REQUEST_READY_SUFFIX`]: event, clients notify after sending;
//! - N + [`RESPONSE_READY_SUFFIX`]: event, the daemon notifies the one client
//!   whose listener id the request header carries.

use iceoryx2::config::Config;
use iceoryx2::node::{Node, NodeBuilder, NodeCreationFailure};
use iceoryx2::prelude::{ipc, NodeName, ServiceName, SignalHandlingMode};
use iceoryx2::service::builder::event::{EventOpenError, EventOpenOrCreateError};
use iceoryx2::service::builder::request_response::{RequestResponseOpenError, RequestResponseOpenOrCreateError};
use iceoryx2::service::Service;

use crate::attributes::{self, Serves};
use crate::wire::{RequestHeader, ResponseHeader, SampleIn, SampleOut, WINDOW};

/// The daemon's default service name.
pub const DEFAULT_SERVICE: &str = "sgp/inverse-dynamics";
/// Suffix of the event service clients notify after sending a request.
pub const REQUEST_READY_SUFFIX: &str = "/request-ready";
/// Suffix of the event service the daemon notifies a client on after answering.
pub const RESPONSE_READY_SUFFIX: &str = "/response-ready";

/// Requests one client may have in flight at once (pipelining depth).
pub const MAX_IN_FLIGHT: usize = 8;
/// Request loans one client may hold at once.
pub const MAX_LOANED_REQUESTS: usize = 2;
/// Responses buffered per pending request.
pub const RESPONSE_BUFFER: usize = 2;
/// Default bound on concurrent clients (`sgpd --max-clients`).
pub const DEFAULT_MAX_CLIENTS: usize = 16;
/// Nodes (processes) the service admits beyond its clients: the daemon and
/// up to three observers (status tools).
pub const EXTRA_NODES: usize = 4;

// Every type below is generic over iceoryx2's service type `S`: `ipc::Service`
// by default (ports for one thread), or `ipc_threadsafe::Service`, whose
// ports are `Send` and `Sync` and whose shared memory is the same (the
// Zenoh bridge's clients, which its callbacks and its relay thread share).

/// The request-response port factory of sgp.
pub type RequestResponse<S = ipc::Service> = iceoryx2::service::port_factory::request_response::PortFactory<
    S,
    [SampleIn],
    RequestHeader,
    [SampleOut],
    ResponseHeader,
>;
/// The daemon's server port.
pub type ServerPort<S = ipc::Service> =
    iceoryx2::port::server::Server<S, [SampleIn], RequestHeader, [SampleOut], ResponseHeader>;
/// A client's port.
pub type ClientPort<S = ipc::Service> =
    iceoryx2::port::client::Client<S, [SampleIn], RequestHeader, [SampleOut], ResponseHeader>;
/// An event port factory.
pub type Events<S = ipc::Service> = iceoryx2::service::port_factory::event::PortFactory<S>;
/// The node type (one per process).
pub type IpcNode<S = ipc::Service> = Node<S>;

/// Why a node or service could not be made. Each variant says which.
#[derive(Debug, thiserror::Error)]
pub enum ServiceError {
    /// The service name is not a valid iceoryx2 service name.
    #[error("`{0}` is not a valid service name")]
    BadName(String),
    /// iceoryx2 could not create this process's node (an `InternalError`
    /// here is most often a permission problem: iceoryx2's files under
    /// /tmp/iceoryx2 and /dev/shm belong to the user who created them and are
    /// owner-only).
    #[error("cannot create the iceoryx2 node: {0:?} (iceoryx2's files in /tmp/iceoryx2 and /dev/shm are owner-only: is the daemon run by another user?)")]
    Node(NodeCreationFailure),
    /// The daemon could not create or open the request-response service.
    #[error("cannot create service `{name}`: {source:?}")]
    Create {
        /// Service name.
        name: String,
        /// iceoryx2's reason.
        source: RequestResponseOpenOrCreateError,
    },
    /// The daemon found the request-response service already there (held
    /// by clients of an earlier daemon, or served by a live one) with other
    /// attributes than its own: it serves another platform, echo instead of
    /// physics, or is of another build (see [`crate::attributes`]).
    #[error(
        "{}",
        match live {
            true => format!("another sgpd already serves `{name}`, as {theirs}; this one would serve {ours}: stop it first or pick another --service"),
            false => format!("service `{name}` is still held by clients of an earlier sgpd that served {theirs}; this one serves {ours}, and a service's platform cannot change while it exists: stop those clients or pick another --service"),
        }
    )]
    OtherIdentity {
        /// Service name.
        name: String,
        /// What this daemon serves.
        ours: Serves,
        /// What the existing service says (or why it says nothing usable).
        theirs: String,
        /// Whether a live daemon serves it.
        live: bool,
    },
    /// The daemon found the request-response service already there without
    /// any sgp attributes (no `sgp.serves`): no sgpd of this build created
    /// it. Most often a client created it instead of opening it (with the
    /// daemon's settings, but without the attributes), else an sgpd of a
    /// build before the attributes.
    #[error(
        "service `{name}` exists but carries no sgp attributes, so no sgpd of this build created it: most likely a client created it instead of opening it (a client must open, never create), or an sgpd of an older build did; {}: stop the processes that hold it or pick another --service",
        match live { true => "a server port is open on it", false => "its processes still hold it" }
    )]
    ForeignService {
        /// Service name.
        name: String,
        /// Whether a server port is open on it.
        live: bool,
    },
    /// A client could not open the request-response service.
    #[error("cannot open service `{name}`: {source:?}")]
    Open {
        /// Service name.
        name: String,
        /// iceoryx2's reason.
        source: RequestResponseOpenError,
    },
    /// The daemon could not create or open an event service.
    #[error("cannot create event service `{name}`: {source:?}")]
    CreateEvents {
        /// Service name.
        name: String,
        /// iceoryx2's reason.
        source: EventOpenOrCreateError,
    },
    /// A client could not open an event service.
    #[error("cannot open event service `{name}`: {source:?}")]
    OpenEvents {
        /// Service name.
        name: String,
        /// iceoryx2's reason.
        source: EventOpenError,
    },
}

/// The environment variable that gives sgp's processes their own iceoryx2
/// root (see [`config`]).
pub const ROOT_ENV: &str = "SGP_IOX2_ROOT";

/// The iceoryx2 configuration of every sgp process: iceoryx2's built-in
/// defaults (root `/tmp/iceoryx2/`, shared-memory prefix `iox2_`), not read
/// from a config file, so that every process agrees.
///
/// With `SGP_IOX2_ROOT` ([`ROOT_ENV`]) set to an absolute directory, for
/// instance `/tmp/sgp-iox2/test-42`, the processes live in a world of their
/// own: iceoryx2's `global.root_path` (its service and node files) is that
/// directory, and its `global.prefix` (the names of its files in /dev/shm,
/// which are not under the root) is `iox2_` followed by a hash of it
/// (`iox2_1a2b3c4d_`). Processes with the same value share services; a
/// process with another value, or without the variable, sees none of them,
/// even under the same service name. The cross-process tests give each test
/// its own root this way (the Python client reads the same variable:
/// `sgp.client.iceoryx2_config`). Unset or empty: the defaults above. A value that is not an absolute path iceoryx2
/// accepts panics, naming the variable: quietly falling back to the shared
/// default would defeat the point of setting it.
pub fn config() -> Config {
    match std::env::var_os(ROOT_ENV).filter(|v| !v.is_empty()) {
        None => Config::default(),
        Some(root) => config_in(root.to_str().unwrap_or_else(|| panic!("{ROOT_ENV}={root:?} is not UTF-8"))),
    }
}

/// The configuration [`config`] makes when `SGP_IOX2_ROOT` is `root` (for a
/// process that looks into another root than its own, such as a test
/// harness cleaning up after a test).
pub fn config_in(root: &str) -> Config {
    use iceoryx2::prelude::{FileName, Path, SemanticString};
    let mut config = Config::default();
    let dir = if root.ends_with('/') { root.to_string() } else { format!("{root}/") };
    let path = Path::new(dir.as_bytes())
        .ok()
        .filter(|_| dir.starts_with('/'))
        .unwrap_or_else(|| panic!("{ROOT_ENV}={root:?} is not an absolute directory path iceoryx2 accepts"));
    config.global.set_root_path(&path);
    // FNV-1a of the directory: a short, stable shared-memory prefix per root.
    let hash = dir.bytes().fold(0x811c_9dc5u32, |h, b| (h ^ u32::from(b)).wrapping_mul(0x0100_0193));
    config.global.prefix =
        FileName::new(format!("iox2_{hash:08x}_").as_bytes()).expect("iox2_, 8 hex digits, _: a valid file name");
    config
}

/// This process's node, named `name`, with iceoryx2's own signal handling
/// off (sgp polls its own flag instead).
pub fn node(name: &str) -> Result<IpcNode, ServiceError> {
    node_of::<ipc::Service>(name)
}

/// [`node`] of service type `S` (`ipc_threadsafe::Service` for ports that
/// move between threads).
pub fn node_of<S: Service>(name: &str) -> Result<IpcNode<S>, ServiceError> {
    let node_name = NodeName::new(name).map_err(|_| ServiceError::BadName(name.to_string()))?;
    NodeBuilder::new()
        .config(&config())
        .name(&node_name)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<S>()
        .map_err(ServiceError::Node)
}

fn service_name(name: &str) -> Result<ServiceName, ServiceError> {
    ServiceName::new(name).map_err(|_| ServiceError::BadName(name.to_string()))
}

/// Name of the request-ready event service of service `name`.
pub fn request_ready_name(name: &str) -> String {
    format!("{name}{REQUEST_READY_SUFFIX}")
}

/// Name of the response-ready event service of service `name`.
pub fn response_ready_name(name: &str) -> String {
    format!("{name}{RESPONSE_READY_SUFFIX}")
}

/// Nodes admitted for `max_clients` clients.
pub fn max_nodes(max_clients: usize) -> usize {
    max_clients + EXTRA_NODES
}

/// The request-response service `name`'s builder with what every side
/// declares alike: the wire types ([`crate::wire`]) and the behaviour
/// flags (no fire-and-forget, safe overflow both ways). iceoryx2 refuses
/// an opener whose types or flags differ from the creator's.
pub fn builder<S: Service>(node: &IpcNode<S>, name: &str) -> Result<RequestResponseBuilder<S>, ServiceError> {
    Ok(node
        .service_builder(&service_name(name)?)
        .request_response::<[SampleIn], [SampleOut]>()
        .request_user_header::<RequestHeader>()
        .response_user_header::<ResponseHeader>()
        .enable_fire_and_forget_requests(false)
        .enable_safe_overflow_for_requests(true)
        .enable_safe_overflow_for_responses(true))
}

/// [`builder`]'s type.
pub type RequestResponseBuilder<S> =
    iceoryx2::service::builder::request_response::Builder<[SampleIn], RequestHeader, [SampleOut], ResponseHeader, S>;

/// The daemon's side: creates the request-response service (or opens one
/// that clients still hold) with every limit, and with the attributes that
/// say what it `serves` ([`crate::attributes`]; a service that is already
/// there must carry the same, else [`ServiceError::OtherIdentity`], or
/// [`ServiceError::ForeignService`] when it carries none).
pub fn create_request_response(
    node: &IpcNode,
    name: &str,
    max_clients: usize,
    serves: &Serves,
) -> Result<RequestResponse, ServiceError> {
    builder(node, name)?
        .max_servers(1)
        .max_clients(max_clients)
        .max_nodes(max_nodes(max_clients))
        .max_active_requests_per_client(MAX_IN_FLIGHT)
        .max_loaned_requests(MAX_LOANED_REQUESTS)
        .max_response_buffer_size(RESPONSE_BUFFER)
        .max_borrowed_responses_per_pending_response(RESPONSE_BUFFER)
        .open_or_create_with_attributes(&attributes::verifier(serves))
        .map_err(|source| match source {
            RequestResponseOpenOrCreateError::RequestResponseOpenError(
                RequestResponseOpenError::IncompatibleAttributes,
            ) => other_identity(node, name, serves),
            source => ServiceError::Create { name: name.to_string(), source },
        })
}

/// The error of a daemon that found `name` with other attributes: what the
/// service says, and whether a live daemon serves it.
fn other_identity(node: &IpcNode, name: &str, serves: &Serves) -> ServiceError {
    let (theirs, live) = match open_request_response(node, name) {
        Ok(rr) => {
            use iceoryx2::prelude::PortFactory;
            let live = rr.dynamic_config().number_of_servers() > 0;
            if attributes::value_of(rr.attributes(), attributes::KEY_SERVES).is_none() {
                return ServiceError::ForeignService { name: name.to_string(), live };
            }
            let theirs = match attributes::served(rr.attributes()) {
                Ok(s) => s.to_string(),
                Err(why) => format!("nothing this build reads ({why})"),
            };
            (theirs, live)
        }
        Err(e) => (format!("something this daemon cannot read ({e})"), false),
    };
    ServiceError::OtherIdentity { name: name.to_string(), ours: serves.clone(), theirs, live }
}

/// A client's side: opens the request-response service with the same types
/// and behaviour flags (the limits are the daemon's).
pub fn open_request_response<S: Service>(node: &IpcNode<S>, name: &str) -> Result<RequestResponse<S>, ServiceError> {
    builder(node, name)?.open().map_err(|source| ServiceError::Open { name: name.to_string(), source })
}

/// The daemon's server port on `rr`: responses of up to [`WINDOW`] samples.
pub fn server_port(
    rr: &RequestResponse,
) -> Result<ServerPort, iceoryx2::service::port_factory::server::ServerCreateError> {
    rr.server_builder().initial_max_slice_len(WINDOW).create()
}

/// A client's port on `rr`: requests of up to [`WINDOW`] samples.
pub fn client_port<S: Service>(
    rr: &RequestResponse<S>,
) -> Result<ClientPort<S>, iceoryx2::service::port_factory::client::ClientCreateError> {
    rr.client_builder().initial_max_slice_len(WINDOW).create()
}

/// The daemon's side of an event service: one listener or notifier for the
/// daemon plus one per client.
pub fn create_events(node: &IpcNode, name: &str, max_clients: usize) -> Result<Events, ServiceError> {
    node.service_builder(&service_name(name)?)
        .event()
        .max_listeners(max_clients + 1)
        .max_notifiers(max_clients + 1)
        .max_nodes(max_nodes(max_clients))
        .open_or_create()
        .map_err(|source| ServiceError::CreateEvents { name: name.to_string(), source })
}

/// A client's side of an event service.
pub fn open_events<S: Service>(node: &IpcNode<S>, name: &str) -> Result<Events<S>, ServiceError> {
    node.service_builder(&service_name(name)?)
        .event()
        .open()
        .map_err(|source| ServiceError::OpenEvents { name: name.to_string(), source })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_root_sets_the_root_path_and_a_prefix_of_its_own() {
        let a = config_in("/tmp/sgp-iox2/a");
        assert_eq!(a.global.root_path().to_string(), "/tmp/sgp-iox2/a/");
        assert_eq!(a, config_in("/tmp/sgp-iox2/a/"), "a trailing slash is the same root");
        let b = config_in("/tmp/sgp-iox2/b");
        let (pa, pb, default) = (a.global.prefix.to_string(), b.global.prefix.to_string(), Config::default());
        assert!(pa.starts_with("iox2_") && pa.len() == "iox2_".len() + 9, "{pa}");
        assert_ne!(pa, pb, "two roots share their shared-memory names");
        assert_ne!(pa, default.global.prefix.to_string());
        // Everything else is iceoryx2's default.
        let mut back = a.clone();
        back.global.set_root_path(default.global.root_path());
        back.global.prefix = default.global.prefix;
        assert_eq!(back, default);
    }

    #[test]
    fn without_the_variable_the_defaults_are_unchanged() {
        if std::env::var_os(ROOT_ENV).is_some_and(|v| !v.is_empty()) {
            println!("skipped: {ROOT_ENV} is set in this environment");
            return;
        }
        assert_eq!(config(), Config::default());
        assert_eq!(config().global.root_path().to_string(), "/tmp/iceoryx2/");
        assert_eq!(config().global.prefix.to_string(), "iox2_");
    }

    #[test]
    #[should_panic(expected = "SGP_IOX2_ROOT=\"relative/dir\" is not an absolute directory path")]
    fn a_relative_root_is_refused() {
        let _ = config_in("relative/dir");
    }
}
