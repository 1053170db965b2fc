//! The daemon proper: its iceoryx2 ports and the request loop.
//!
//! The loop works in rounds. A round answers the first waiting request at
//! once (so that a lone request never waits behind another poll), then takes
//! every other request that is waiting, from every client, into a
//! preallocated batch before answering any (a client's connection counts as
//! busy once it has `MAX_IN_FLIGHT` requests borrowed, so iceoryx2's receive,
//! which always scans connections in the same order, moves on to the next
//! client: no client can starve another). Then it answers the batch in
//! order. Each answer: solve in the one preallocated workspace, write the
//! response in place in shared memory, send, wake the client if it asked to
//! be woken.
//! Nothing in the loop allocates, locks or logs on sgp's side; the calls into
//! iceoryx2 are wrapped in [`foreign`] so that their own allocations are
//! counted apart.

use std::time::{Duration, Instant};

use iceoryx2::active_request::ActiveRequest;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::{ListenerKey, Notifier};
use iceoryx2::port::server::Server;
use iceoryx2::port::ReceiveError;
use iceoryx2::prelude::{ipc, CallbackProgression, PortFactory};
use sgp_shared::alloc_count::{counts, foreign};
use sgp_shared::service::{self, IpcNode, RequestResponse, ServiceError};
use sgp_shared::wire::{self, Request, RequestHeader, Response, MAX_IN_FLIGHT};
use sgp_shared::{Platform, Workspace};

use crate::config::{Config, WaitMode};
use crate::stats::{self, Recorder, Summary};
use crate::{realtime, signals};

type Active = ActiveRequest<ipc::Service, Request, RequestHeader, Response, ()>;

/// How long a blocking wait lasts at most before the loop looks at the stop flag.
pub const WAIT_SLICE: Duration = Duration::from_millis(50);

/// Why the daemon could not start or stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum DaemonError {
    /// The signal handlers could not be installed.
    #[error("cannot install the SIGINT/SIGTERM handlers: {0}")]
    Signals(std::io::Error),
    /// A node or service could not be made.
    #[error(transparent)]
    Service(#[from] ServiceError),
    /// Another live daemon serves this service.
    #[error("another sgpd already serves `{service}`{}; stop it first or pick another --service", holder.as_ref().map(|h| format!(" (node {h})")).unwrap_or_default())]
    AlreadyRunning {
        /// The service name.
        service: String,
        /// The other daemon's iceoryx2 node name, when it could be read.
        holder: Option<String>,
    },
    /// The server, listener or notifier port could not be created.
    #[error("cannot create the {port} port of `{service}`: {reason}")]
    Port {
        /// Which port.
        port: &'static str,
        /// The service name.
        service: String,
        /// iceoryx2's reason.
        reason: String,
    },
    /// The housekeeping thread could not be started.
    #[error("cannot start the housekeeping thread: {0}")]
    Thread(std::io::Error),
    /// The histogram file could not be written.
    #[error("{path}: cannot write the histogram: {source}")]
    Histogram {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
}

/// The name of the node serving `rr`, if another process holds the server port.
fn server_holder(rr: &RequestResponse) -> Option<String> {
    let mut id = None;
    rr.dynamic_config().list_servers(|d| {
        id = Some(d.node_id);
        CallbackProgression::Stop
    });
    let id = id?;
    let mut name = None;
    let _ = iceoryx2::node::Node::<ipc::Service>::list(&service::config(), |state| {
        use iceoryx2::node::{NodeState, NodeView};
        if let NodeState::Alive(view) = &state {
            if view.id() == &id {
                name = view.details().as_ref().map(|d| d.name().to_string());
                return CallbackProgression::Stop;
            }
        }
        CallbackProgression::Continue
    });
    name.or_else(|| Some("unknown".into()))
}

/// The daemon's ports, built at start-up.
struct Ports {
    // Field order is drop order: ports before the services and the node.
    server: Server<ipc::Service, Request, RequestHeader, Response, ()>,
    listener: Listener<ipc::Service>,
    notifier: Notifier<ipc::Service>,
    _rr: RequestResponse,
    _events: [service::Events; 2],
    _node: IpcNode,
}

fn open_ports(config: &Config) -> Result<Ports, DaemonError> {
    let pid = std::process::id();
    let node = service::node(&format!("sgpd.{pid}"))?;
    let cleaned = node.try_cleanup_dead_nodes();
    if cleaned.cleanups > 0 || cleaned.failed_cleanups > 0 {
        tracing::info!(
            "cleaned up after {} dead processes at start-up ({} could not be cleaned)",
            cleaned.cleanups,
            cleaned.failed_cleanups
        );
    }
    let name = &config.service;
    let rr = service::create_request_response(&node, name, config.max_clients)?;
    let already =
        |rr: &RequestResponse| DaemonError::AlreadyRunning { service: name.clone(), holder: server_holder(rr) };
    if rr.dynamic_config().number_of_servers() > 0 {
        return Err(already(&rr));
    }
    let server = match rr.server_builder().create() {
        Ok(s) => s,
        Err(iceoryx2::service::port_factory::server::ServerCreateError::ExceedsMaxSupportedServers) => {
            return Err(already(&rr))
        }
        Err(e) => return Err(DaemonError::Port { port: "server", service: name.clone(), reason: format!("{e:?}") }),
    };
    let req_ready = service::create_events(&node, &service::request_ready_name(name), config.max_clients)?;
    let resp_ready = service::create_events(&node, &service::response_ready_name(name), config.max_clients)?;
    let listener = req_ready.listener_builder().create().map_err(|e| DaemonError::Port {
        port: "request-ready listener",
        service: name.clone(),
        reason: format!("{e:?}"),
    })?;
    let notifier = resp_ready.notifier_builder().create().map_err(|e| DaemonError::Port {
        port: "response-ready notifier",
        service: name.clone(),
        reason: format!("{e:?}"),
    })?;
    Ok(Ports { server, listener, notifier, _rr: rr, _events: [req_ready, resp_ready], _node: node })
}

/// A listener that could not be found is not looked up again for this long
/// (each lookup walks every listener inside iceoryx2, which logs about the
/// half-gone ones of killed clients).
const UNREACHABLE_RETRY: Duration = Duration::from_millis(100);

/// Listener id -> key cache for waking single clients. Preallocated; a
/// client's first request costs one lookup (inside iceoryx2). Public for
/// the raw iceoryx2 echo server of `sgp bench --raw`, which wakes its
/// clients the same way.
#[derive(Debug)]
pub struct Wakers {
    keys: Vec<(u128, ListenerKey)>,
    unreachable: Vec<(u128, Instant)>,
}

impl Wakers {
    /// A cache for `capacity` listeners.
    pub fn new(capacity: usize) -> Self {
        Self { keys: Vec::with_capacity(capacity), unreachable: Vec::with_capacity(capacity) }
    }

    /// Wakes the listener `id`. Returns false when it cannot be reached.
    pub fn wake(&mut self, notifier: &Notifier<ipc::Service>, id: u128) -> bool {
        if let Some(pos) = self.unreachable.iter().position(|(k, _)| *k == id) {
            if self.unreachable[pos].1.elapsed() < UNREACHABLE_RETRY {
                return false;
            }
            self.unreachable.swap_remove(pos);
        }
        for _ in 0..2 {
            if let Some(pos) = self.keys.iter().position(|(k, _)| *k == id) {
                let key = self.keys[pos].1;
                if foreign(|| notifier.notify_single_listener(&key)).is_ok() {
                    return true;
                }
                self.keys.swap_remove(pos); // that listener is gone
            }
            if self.keys.len() == self.keys.capacity() {
                self.keys.clear(); // stale entries of clients that left; rebuilt lazily
            }
            let keys = &mut self.keys;
            let mut found = false;
            foreign(|| {
                notifier.for_each_listener(|m, details| {
                    if details.listener_id.value() == id {
                        keys.push((id, m.listener_key()));
                        found = true;
                        CallbackProgression::Stop
                    } else {
                        CallbackProgression::Continue
                    }
                })
            });
            if !found {
                if self.unreachable.len() == self.unreachable.capacity() {
                    self.unreachable.clear();
                }
                self.unreachable.push((id, Instant::now()));
                return false;
            }
        }
        false
    }
}

/// The request loop's state: the model, the one workspace, the batch.
struct Loop<'a> {
    model: &'a Platform,
    ws: Workspace,
    batch: Vec<Active>,
    wakers: Wakers,
    recorder: Recorder,
}

type ServerPort = Server<ipc::Service, Request, RequestHeader, Response, ()>;

impl Loop<'_> {
    /// One waiting request, if there is one.
    fn receive(&mut self, server: &ServerPort) -> Option<Active> {
        match foreign(|| server.receive()) {
            Ok(Some(active)) => Some(active),
            Ok(None) | Err(ReceiveError::ExceedsMaxBorrows) => None,
            Err(ReceiveError::ConnectionFailure(_)) => {
                self.recorder.counters().receive_errors.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                None
            }
        }
    }

    /// One round (see the module's documentation). Returns how many requests it answered.
    fn serve(&mut self, server: &ServerPort, notifier: &Notifier<ipc::Service>) -> usize {
        let Some(first) = self.receive(server) else { return 0 };
        self.answer(first, notifier);
        while self.batch.len() < self.batch.capacity() {
            match self.receive(server) {
                Some(active) => self.batch.push(active),
                None => break,
            }
        }
        let n = self.batch.len();
        // Taken out and put back: the preallocated buffer is kept, nothing allocates.
        let mut batch = std::mem::take(&mut self.batch);
        for active in batch.drain(..) {
            self.answer(active, notifier);
        }
        self.batch = batch;
        n + 1
    }

    /// Answers and releases one request.
    fn answer(&mut self, active: Active, notifier: &Notifier<ipc::Service>) {
        use std::sync::atomic::Ordering::Relaxed;
        let start = Instant::now();
        let req: &Request = active.payload();
        let listener = active.user_header().listener();
        let mut response = wire::handle(self.model, &mut self.ws, req);
        let Ok(mut loan) = foreign(|| active.loan_uninit()) else {
            self.recorder.counters().unanswered.fetch_add(1, Relaxed);
            foreign(|| drop(active));
            return;
        };
        response.service_ns = start.elapsed().as_nanos() as u64;
        loan.payload_mut().write(response);
        // SAFETY: the whole payload was written on the line above.
        let loan = unsafe { loan.assume_init() };
        if foreign(|| loan.send()).is_err() {
            self.recorder.counters().unanswered.fetch_add(1, Relaxed);
        } else {
            self.recorder.answered(response.status, response.service_ns);
            if listener != 0 && !self.wakers.wake(notifier, listener) {
                self.recorder.counters().notify_failures.fetch_add(1, Relaxed);
            }
        }
        foreign(|| drop(active));
    }
}

fn apply_realtime(config: &Config) {
    if let Some(cpu) = config.cpu {
        match realtime::pin_to_cpu(cpu) {
            Ok(()) => tracing::info!("request thread pinned to CPU {cpu}"),
            Err(e) => tracing::warn!("could not set {}: {}", e.what, e.why),
        }
    }
    if let Some(p) = config.rt_priority {
        match realtime::set_fifo(p) {
            Ok(()) => tracing::info!("request thread runs SCHED_FIFO at priority {p}"),
            Err(e) => tracing::warn!("could not set {}: {}", e.what, e.why),
        }
    }
    if config.mlock {
        match realtime::lock_memory() {
            Ok(()) => tracing::info!("memory locked (mlockall)"),
            Err(e) => tracing::warn!("could not set {}: {}", e.what, e.why),
        }
    }
}

/// Runs the daemon until SIGINT or SIGTERM; returns its summary.
pub fn run(config: &Config) -> Result<Summary, DaemonError> {
    signals::install().map_err(DaemonError::Signals)?;
    let ports = open_ports(config)?;
    let (recorder, housekeeping) =
        stats::start(&config.service, config.stats_every, config.cpu).map_err(DaemonError::Thread)?;
    let model = &config.platform;
    let mut lp = Loop {
        model,
        ws: Workspace::new(model),
        batch: Vec::with_capacity(config.max_clients * MAX_IN_FLIGHT),
        wakers: Wakers::new(2 * config.max_clients),
        recorder,
    };
    apply_realtime(config);
    tracing::info!(
        "sgpd {} serving `{}`: platform {} (m_P = {} kg, g = {} m/s^2), wait {:?}{}, max {} clients x {} requests in flight",
        env!("CARGO_PKG_VERSION"),
        config.service,
        model.name(),
        model.mass(),
        model.gravity(),
        config.wait,
        if config.wait == WaitMode::Hybrid { format!(" (spin {} us)", config.spin.as_micros()) } else { String::new() },
        config.max_clients,
        MAX_IN_FLIGHT,
    );
    eprintln!("sgpd: ready on `{}` (pid {})", config.service, std::process::id());

    let started = Instant::now();
    let mut last_request = Instant::now();
    let before = counts();
    while !signals::stop_requested() {
        if lp.serve(&ports.server, &ports.notifier) > 0 {
            last_request = Instant::now();
            continue;
        }
        let block = match config.wait {
            WaitMode::Spin => false,
            WaitMode::Hybrid => last_request.elapsed() >= config.spin,
            WaitMode::Event => true,
        };
        if block {
            // A stale notification only makes the wait return early: the
            // loop polls again either way.
            let _ = foreign(|| ports.listener.timed_wait(|_| {}, WAIT_SLICE));
        } else {
            std::hint::spin_loop();
        }
    }
    let allocations = counts() - before;
    let uptime = started.elapsed();
    drop(ports);
    let (hist, mut summary) = housekeeping.finish(&lp.recorder, &config.service, uptime);
    summary.allocations = Some(allocations);
    if let Some(path) = &config.hgrm_out {
        let write = || -> std::io::Result<()> {
            let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
            sgp_shared::latency::write_hgrm(&mut f, &hist, 1000.0)?;
            std::io::Write::flush(&mut f)
        };
        write().map_err(|source| DaemonError::Histogram { path: path.display().to_string(), source })?;
    }
    Ok(summary)
}
