//! The iceoryx2 services of sgp and the one set of builder settings every
//! process uses. The daemon creates (or reopens) them with every limit; a
//! client only opens them, passing the types and the behaviour flags, never
//! the limits (iceoryx2 treats an opener's limits as minimums, and a client
//! cannot know the daemon's `--max-clients`).
//!
//! Three services per name N:
//! - N: request-response, [`Request`] + [`RequestHeader`] -> [`Response`];
//! - N + [`REQUEST_READY_SUFFIX`]: event, clients notify after sending;
//! - N + [`RESPONSE_READY_SUFFIX`]: event, the daemon notifies the one client
//!   whose listener id the request header carries.

use iceoryx2::config::Config;
use iceoryx2::node::{Node, NodeBuilder, NodeCreationFailure};
use iceoryx2::prelude::{ipc, NodeName, ServiceName, SignalHandlingMode};
use iceoryx2::service::builder::event::{EventOpenError, EventOpenOrCreateError};
use iceoryx2::service::builder::request_response::{RequestResponseOpenError, RequestResponseOpenOrCreateError};

use crate::wire::{
    Request, RequestHeader, Response, EXTRA_NODES, MAX_IN_FLIGHT, MAX_LOANED_REQUESTS, REQUEST_READY_SUFFIX,
    RESPONSE_BUFFER, RESPONSE_READY_SUFFIX,
};

/// The request-response port factory of sgp.
pub type RequestResponse =
    iceoryx2::service::port_factory::request_response::PortFactory<ipc::Service, Request, RequestHeader, Response, ()>;
/// An event port factory.
pub type Events = iceoryx2::service::port_factory::event::PortFactory<ipc::Service>;
/// The node type (one per process).
pub type IpcNode = Node<ipc::Service>;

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

/// The iceoryx2 configuration of every sgp process: iceoryx2's built-in
/// defaults (root `/tmp/iceoryx2/`, shared-memory prefix `iox2_`), not read
/// from a config file, so that every process agrees.
pub fn config() -> Config {
    Config::default()
}

/// This process's node, named `name`, with iceoryx2's own signal handling
/// off (sgp polls its own flag instead).
pub fn node(name: &str) -> Result<IpcNode, ServiceError> {
    let node_name = NodeName::new(name).map_err(|_| ServiceError::BadName(name.to_string()))?;
    NodeBuilder::new()
        .config(&config())
        .name(&node_name)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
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

/// The daemon's side: creates the request-response service (or opens one
/// that clients still hold) with every limit.
pub fn create_request_response(
    node: &IpcNode,
    name: &str,
    max_clients: usize,
) -> Result<RequestResponse, ServiceError> {
    node.service_builder(&service_name(name)?)
        .request_response::<Request, Response>()
        .request_user_header::<RequestHeader>()
        .enable_fire_and_forget_requests(false)
        .enable_safe_overflow_for_requests(true)
        .enable_safe_overflow_for_responses(true)
        .max_servers(1)
        .max_clients(max_clients)
        .max_nodes(max_nodes(max_clients))
        .max_active_requests_per_client(MAX_IN_FLIGHT)
        .max_loaned_requests(MAX_LOANED_REQUESTS)
        .max_response_buffer_size(RESPONSE_BUFFER)
        .max_borrowed_responses_per_pending_response(RESPONSE_BUFFER)
        .open_or_create()
        .map_err(|source| ServiceError::Create { name: name.to_string(), source })
}

/// A client's side: opens the request-response service with the same types
/// and behaviour flags (the limits are the daemon's).
pub fn open_request_response(node: &IpcNode, name: &str) -> Result<RequestResponse, ServiceError> {
    node.service_builder(&service_name(name)?)
        .request_response::<Request, Response>()
        .request_user_header::<RequestHeader>()
        .enable_fire_and_forget_requests(false)
        .enable_safe_overflow_for_requests(true)
        .enable_safe_overflow_for_responses(true)
        .open()
        .map_err(|source| ServiceError::Open { name: name.to_string(), source })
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
pub fn open_events(node: &IpcNode, name: &str) -> Result<Events, ServiceError> {
    node.service_builder(&service_name(name)?)
        .event()
        .open()
        .map_err(|source| ServiceError::OpenEvents { name: name.to_string(), source })
}

/// How a process waits for the other side (the daemon for requests, a
/// client for its response).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum WaitMode {
    /// Busy-poll: the lowest latency, a core at 100 %.
    Spin,
    /// Busy-poll for a while (`--spin-us`), then block on the event.
    #[default]
    Hybrid,
    /// Block on the event at once (wake-ups cost tens of microseconds on a VM).
    Event,
}

impl WaitMode {
    /// All modes, in order.
    pub const ALL: [WaitMode; 3] = [WaitMode::Spin, WaitMode::Hybrid, WaitMode::Event];

    /// `spin`, `hybrid` or `event`.
    pub fn name(self) -> &'static str {
        match self {
            WaitMode::Spin => "spin",
            WaitMode::Hybrid => "hybrid",
            WaitMode::Event => "event",
        }
    }
}

impl std::fmt::Display for WaitMode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for WaitMode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Self::ALL.into_iter().find(|m| m.name() == s).ok_or_else(|| format!("`{s}` is not one of spin, hybrid, event"))
    }
}
