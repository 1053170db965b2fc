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

use crate::wire::{Request, RequestHeader, Response};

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
