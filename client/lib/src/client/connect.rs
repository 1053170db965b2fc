//! How the local client connects: its options, and the opening of the
//! daemon's services and ports (waiting for the daemon's readiness).

use std::time::{Duration, Instant};

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::prelude::PortFactory;
use iceoryx2::service::builder::event::EventOpenError;
use iceoryx2::service::builder::request_response::RequestResponseOpenError;
use iceoryx2::service::port_factory::client::ClientCreateError;
use iceoryx2::service::Service;
use sgp_ipc::attributes::{PlatformId, Refusal, Serves, Unidentified};
use sgp_ipc::service::{self, ClientPort, IpcNode, RequestResponse, ServiceError};
use sgp_ipc::state::ClientState;
use sgp_ipc::wait::WaitPolicy;

use super::ConnectError;

/// How often `connect` looks for the daemon while it waits for one.
const CONNECT_POLL: Duration = Duration::from_millis(10);

/// How a client connects and waits.
#[derive(Debug, Clone)]
pub struct ClientOptions {
    /// How to wait for responses (spin never sleeps; hybrid spins for its
    /// window after sending, then blocks).
    pub wait: WaitPolicy,
    /// `connect` and `reconnect` wait this long for a daemon to appear.
    pub connect_timeout: Duration,
    /// The tag every request carries (echoed in the response). Default: the
    /// process id in the upper 32 bits, a per-process counter below.
    pub tag: Option<u64>,
    /// Connect only to a daemon that serves this platform (compared by
    /// content hash; the name is for messages): another platform is
    /// [`ConnectError::PlatformMismatch`], a daemon that names none (`sgpd
    /// --echo`, another build) [`ConnectError::PlatformUnknown`], at
    /// `connect` and at every `reconnect`. `PlatformId::of(&model)`, or
    /// `hash.into()` for a bare [`sgp_core::identity::PlatformHash`].
    /// Default: any daemon.
    pub require_platform: Option<PlatformId>,
}

impl Default for ClientOptions {
    fn default() -> Self {
        Self { wait: WaitPolicy::default(), connect_timeout: Duration::from_secs(2), tag: None, require_platform: None }
    }
}

/// The ports of one connection. Field order is drop order.
pub(super) struct Connection<S: Service> {
    /// The state page (None: the daemon has none; then notify every time).
    pub(super) state: Option<ClientState>,
    pub(super) port: ClientPort<S>,
    pub(super) notifier: Notifier<S>,
    pub(super) listener: Option<Listener<S>>,
    pub(super) rr: RequestResponse<S>,
    pub(super) _events: Vec<service::Events<S>>,
    pub(super) node: IpcNode<S>,
    /// What the service's attributes say the daemon serves.
    pub(super) served: Result<Serves, Unidentified>,
}

pub(super) fn open<S: Service>(service_name: &str, options: &ClientOptions) -> Result<Connection<S>, ConnectError> {
    use std::sync::atomic::{AtomicU32, Ordering};
    static NODES: AtomicU32 = AtomicU32::new(0);
    let node =
        service::node_of::<S>(&format!("sgp-client.{}.{}", std::process::id(), NODES.fetch_add(1, Ordering::Relaxed)))?;
    let started = Instant::now();
    let no_daemon = || ConnectError::NoDaemon { service: service_name.to_string(), waited: started.elapsed() };
    let expired = || started.elapsed() >= options.connect_timeout;
    // The request-response service, with a daemon on it.
    let rr = loop {
        match service::open_request_response(&node, service_name) {
            Ok(rr) if rr.dynamic_config().number_of_servers() > 0 => break rr,
            Ok(_) | Err(ServiceError::Open { source: RequestResponseOpenError::DoesNotExist, .. }) => {
                if expired() {
                    return Err(no_daemon());
                }
                // A dead daemon's service lingers until someone cleans up.
                node.try_cleanup_dead_nodes();
                std::thread::sleep(CONNECT_POLL);
            }
            Err(ServiceError::Open { source: RequestResponseOpenError::VersionMismatch, .. }) => {
                return Err(ConnectError::VersionMismatch { service: service_name.to_string() })
            }
            Err(ServiceError::Open { source, .. }) => {
                return Err(ConnectError::Incompatible { service: service_name.to_string(), reason: source })
            }
            Err(e) => return Err(e.into()),
        }
    };
    // What it serves (its attributes, set when the daemon created it), and
    // whether that is what this client requires.
    let served = sgp_ipc::attributes::served(rr.attributes());
    if let Some(required) = &options.require_platform {
        if let Some(refusal) = sgp_ipc::attributes::refusal(served.as_ref(), required) {
            let (service, required) = (service_name.to_string(), Box::new(required.clone()));
            return Err(match refusal {
                Refusal::Mismatch(p) => ConnectError::PlatformMismatch { service, served: Box::new(p), required },
                Refusal::Unknown(reason) => ConnectError::PlatformUnknown { service, reason, required },
            });
        }
    }
    // The event services (the daemon creates them just after the server port).
    let mut events = Vec::with_capacity(2);
    for name in [service::request_ready_name(service_name), service::response_ready_name(service_name)] {
        loop {
            match service::open_events(&node, &name) {
                Ok(ev) => {
                    events.push(ev);
                    break;
                }
                Err(ServiceError::OpenEvents { source: EventOpenError::DoesNotExist, .. }) if !expired() => {
                    std::thread::sleep(CONNECT_POLL)
                }
                Err(ServiceError::OpenEvents { source: EventOpenError::DoesNotExist, .. }) => return Err(no_daemon()),
                Err(e) => return Err(e.into()),
            }
        }
    }
    // Ready: the daemon creates its request-ready listener last, after its
    // server port and both event services (docs/wire.md, "Readiness").
    while events[0].dynamic_config().number_of_listeners() == 0 {
        if expired() {
            return Err(no_daemon());
        }
        std::thread::sleep(CONNECT_POLL);
    }
    let port = service::client_port(&rr).map_err(|e| match e {
        ClientCreateError::ExceedsMaxSupportedClients => {
            ConnectError::TooManyClients { service: service_name.to_string() }
        }
        e => ConnectError::Port { port: "client", service: service_name.to_string(), reason: format!("{e:?}") },
    })?;
    let port_err =
        |port: &'static str, e: String| ConnectError::Port { port, service: service_name.to_string(), reason: e };
    let notifier =
        events[0].notifier_builder().create().map_err(|e| port_err("request-ready notifier", format!("{e:?}")))?;
    let listener = match options.wait.needs_listener() {
        false => None,
        true => Some(
            events[1].listener_builder().create().map_err(|e| port_err("response-ready listener", format!("{e:?}")))?,
        ),
    };
    // The state page: created by the daemon before its readiness signal.
    let state = ClientState::open(service_name, listener.as_ref().map(|l| l.id().value())).ok();
    Ok(Connection { state, port, notifier, listener, rr, _events: events, node, served })
}
