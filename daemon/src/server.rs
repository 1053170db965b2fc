//! The one server loop of sgp: its iceoryx2 ports and the request loop,
//! generic over what it does with a request ([`Handler`]): sgpd's physics,
//! or the echo of `sgpd --echo`, the raw baseline of `sgp bench --raw`.
//!
//! The loop works in rounds. A round answers the first waiting request at
//! once (so that a lone request never waits behind another poll), then takes
//! every other request that is waiting, from every client, into a
//! preallocated batch before answering any (a client's connection counts as
//! busy once it has `MAX_IN_FLIGHT` requests borrowed, so iceoryx2's receive,
//! which always scans connections in the same order, moves on to the next
//! client: no client can starve another). Then it answers the batch in
//! order. Each answer: the handler's response (sgpd: solve in the one
//! preallocated workspace), write the
//! response in place in shared memory, send, wake the client if it is
//! blocked on its listener (its flag in the state page, [`sgp_ipc::state`]).
//! While the loop polls, the state page says so, and clients skip their
//! request-ready notify; before it blocks, it says so first and polls once
//! more.
//! Nothing in the loop allocates, locks or logs on sgp's side; the calls into
//! iceoryx2 are wrapped in [`foreign`] so that their own allocations are
//! counted apart.

use std::time::Instant;

use iceoryx2::active_request::ActiveRequest;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::ReceiveError;
use iceoryx2::prelude::{ipc, CallbackProgression, PortFactory};
use sgp_core::alloc_count::{counts, foreign};
use sgp_core::Status;
use sgp_ipc::handler::{Echo, Handler, Physics};
use sgp_ipc::service::{self, IpcNode, RequestResponse, ServerPort, ServiceError, MAX_IN_FLIGHT};
use sgp_ipc::state::{Idle, Idler, StateMap};
use sgp_ipc::wait::WAIT_SLICE;
use sgp_ipc::wakers::Wakers;
use sgp_ipc::wire::{RequestHeader, ResponseHeader, SampleIn, SampleOut, WINDOW};
use sgp_ipc::{realtime, signals};

use crate::config::{Config, Serve};
use crate::live::{LiveSettings, SharedSnapshot};
use crate::metrics;
use crate::stats::{self, Recorder, Summary};

type Active = ActiveRequest<ipc::Service, [SampleIn], RequestHeader, [SampleOut], ResponseHeader>;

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
    /// The state page (`/dev/shm/sgp_*.state`) could not be created.
    #[error("cannot create the state page of `{service}`: {source}")]
    StatePage {
        /// The service name.
        service: String,
        /// Why.
        source: std::io::Error,
    },
    /// The metrics endpoint's address could not be bound (in use, not
    /// this host's, or a privileged port).
    #[error("--metrics {addr}: cannot listen: {source}")]
    Metrics {
        /// The address.
        addr: std::net::SocketAddr,
        /// Why.
        source: std::io::Error,
    },
    /// The JSON summary (`--stats-json`) could not be written.
    #[error("{path}: cannot write the JSON summary: {source}")]
    StatsJson {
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
    // Field order is drop order: the state page first (clients then notify
    // again), ports before the services and the node.
    state: StateMap,
    server: ServerPort,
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
    let rr = service::create_request_response(&node, name, config.max_clients, &config.serve.identity())?;
    let already =
        |rr: &RequestResponse| DaemonError::AlreadyRunning { service: name.clone(), holder: server_holder(rr) };
    if rr.dynamic_config().number_of_servers() > 0 {
        return Err(already(&rr));
    }
    let server = match service::server_port(&rr) {
        Ok(s) => s,
        Err(iceoryx2::service::port_factory::server::ServerCreateError::ExceedsMaxSupportedServers) => {
            return Err(already(&rr))
        }
        Err(e) => return Err(DaemonError::Port { port: "server", service: name.clone(), reason: format!("{e:?}") }),
    };
    let req_ready = service::create_events(&node, &service::request_ready_name(name), config.max_clients)?;
    let resp_ready = service::create_events(&node, &service::response_ready_name(name), config.max_clients)?;
    let notifier = resp_ready.notifier_builder().create().map_err(|e| DaemonError::Port {
        port: "response-ready notifier",
        service: name.clone(),
        reason: format!("{e:?}"),
    })?;
    let state = StateMap::create(name).map_err(|source| DaemonError::StatePage { service: name.clone(), source })?;
    // Last: its existence is the readiness signal clients wait for
    // (docs/wire.md, "Readiness").
    let listener = req_ready.listener_builder().create().map_err(|e| DaemonError::Port {
        port: "request-ready listener",
        service: name.clone(),
        reason: format!("{e:?}"),
    })?;
    Ok(Ports { state, server, listener, notifier, _rr: rr, _events: [req_ready, resp_ready], _node: node })
}

/// After a wait that its slice ended unwoken found requests: whether a
/// request-ready notify has come since (the daemon ran late after its
/// slice, on a busy host: no wake-up was lost). Taken, so that the next
/// wait does not return at once for it; its request is found by the polls
/// before that wait (a client notifies after sending). Not the hot path:
/// it follows a wait of a whole slice.
fn notify_pending(listener: &Listener<ipc::Service>) -> bool {
    let mut pending = false;
    let _ = foreign(|| listener.try_wait(|_| pending = true));
    pending
}

/// The request loop's state: the handler, the batch, the wake-ups, the counters.
struct Loop<H> {
    handler: H,
    batch: Vec<Active>,
    wakers: Wakers,
    recorder: Recorder,
}

impl<H: Handler> Loop<H> {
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
    fn serve(&mut self, ports: &Ports) -> usize {
        let Some(first) = self.receive(&ports.server) else { return 0 };
        self.answer(first, ports);
        while self.batch.len() < self.batch.capacity() {
            match self.receive(&ports.server) {
                Some(active) => self.batch.push(active),
                None => break,
            }
        }
        let n = self.batch.len();
        // Taken out and put back: the preallocated buffer is kept, nothing allocates.
        let mut batch = std::mem::take(&mut self.batch);
        for active in batch.drain(..) {
            self.answer(active, ports);
        }
        self.batch = batch;
        n + 1
    }

    /// Answers and releases one request: the handler writes the response's
    /// samples in place in shared memory.
    fn answer(&mut self, active: Active, ports: &Ports) {
        use std::sync::atomic::Ordering::Relaxed;
        let start = Instant::now();
        let header: RequestHeader = *active.user_header();
        let samples: &[SampleIn] = active.payload();
        let client = active.origin().value();
        // A foreign client's port may send more than WINDOW samples, more
        // than a response can hold: answered by its header alone,
        // `bad_request` with no samples (docs/wire.md).
        let samples = if samples.len() > WINDOW { &samples[..0] } else { samples };
        let Ok(mut loan) = foreign(|| active.loan_slice_uninit(samples.len())) else {
            self.recorder.counters().unanswered.fetch_add(1, Relaxed);
            foreign(|| drop(active));
            return;
        };
        let mut head: ResponseHeader = if samples.is_empty() {
            ResponseHeader {
                seq: header.seq,
                tag: header.tag,
                kind: header.kind,
                status: Status::BadRequest.code(),
                ..Default::default()
            }
        } else {
            self.handler.handle(client, &header, samples, loan.payload_mut())
        };
        head.service_ns = start.elapsed().as_nanos() as u64;
        *loan.user_header_mut() = head;
        // SAFETY: the handler wrote every sample of the payload (its contract).
        let loan = unsafe { loan.assume_init() };
        let outs = loan.payload().iter().map(|o| (o.status, o.warnings));
        self.recorder.answered(client, header.kind, header.listener() != 0, outs, head.service_ns);
        if foreign(|| loan.send()).is_err() {
            self.recorder.counters().unanswered.fetch_add(1, Relaxed);
        } else {
            let listener = header.listener();
            if listener != 0 && ports.state.wants_wake(listener) {
                if self.wakers.wake(&ports.notifier, listener) {
                    self.recorder.counters().notifies.fetch_add(1, Relaxed);
                } else {
                    self.recorder.counters().notify_failures.fetch_add(1, Relaxed);
                }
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
    match &config.serve {
        Serve::Physics(model) => {
            let physics = Physics::with_cue_rate((**model).clone(), config.max_clients, config.cue_rate);
            match physics.cue_dt() {
                Ok(dt) => tracing::info!(
                    "cue requests at {} Hz (dt = {dt} s), {} cueing",
                    config.cue_rate,
                    model.cueing().algorithm.name()
                ),
                Err(e) => tracing::info!("cue requests answered with a status: {e}"),
            }
            serve(config, physics)
        }
        Serve::Echo => serve(config, Echo),
    }
}

/// The one loop, with `handler`.
fn serve<H: Handler>(config: &Config, handler: H) -> Result<Summary, DaemonError> {
    signals::install().map_err(DaemonError::Signals)?;
    // The metrics endpoint listens before the service appears: a client
    // that sees the daemon ready (its service) can scrape at once.
    let shared = config.metrics.map(|_| SharedSnapshot::default());
    let metrics = match config.metrics {
        Some(addr) => {
            let info = metrics::Info { service: config.service.clone(), serves: config.serve.identity() };
            let m = metrics::start(addr, shared.clone().unwrap_or_default(), info)
                .map_err(|source| DaemonError::Metrics { addr, source })?;
            tracing::info!("metrics on http://{}/metrics", m.addr());
            Some(m)
        }
        None => None,
    };
    let ports = open_ports(config)?;
    let (recorder, housekeeping) = stats::start(stats::HousekeepingSettings {
        service: config.service.clone(),
        stats_every: config.stats_every,
        avoid_cpu: config.cpu,
        live: LiveSettings {
            period: config.stats_period,
            max_clients: config.max_clients,
            serves: config.serve.identity(),
            wait: config.wait,
            cpu: config.cpu,
            shared,
        },
        state_page: StateMap::open(&config.service).ok(),
    })
    .map_err(DaemonError::Thread)?;
    let mut lp = Loop {
        handler,
        batch: Vec::with_capacity(config.max_clients * MAX_IN_FLIGHT),
        wakers: Wakers::new(2 * config.max_clients),
        recorder,
    };
    apply_realtime(config);
    let what = match &config.serve {
        Serve::Physics(m) => format!("platform {} (m_P = {} kg, g = {} m/s^2)", m.name(), m.mass(), m.gravity()),
        Serve::Echo => "echo (zeros: the raw baseline of sgp bench --raw)".to_string(),
    };
    tracing::info!(
        "sgpd {} serving `{}`: {what}, wait {}, max {} clients x {} requests in flight",
        env!("CARGO_PKG_VERSION"),
        config.service,
        config.wait,
        config.max_clients,
        MAX_IN_FLIGHT,
    );
    eprintln!("sgpd: ready on `{}` (pid {})", config.service, std::process::id());

    let started = Instant::now();
    let mut last_request = Instant::now();
    let mut idler = Idler::new();
    let before = counts();
    lp.recorder.loop_starts();
    // The last blocking wait ended by its slice, no wake-up received.
    let mut expired = false;
    while !signals::stop_requested() {
        let served = lp.serve(&ports);
        if std::mem::take(&mut expired) && served > 0 && !notify_pending(&ports.listener) {
            lp.recorder.counters().slice_expired_on_work.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        }
        if served > 0 {
            last_request = Instant::now();
            continue;
        }
        match idler.step(&ports.state, config.wait.blocks_after(last_request.elapsed())) {
            Idle::Spin => std::hint::spin_loop(),
            // The page says it blocks now: poll once more first (a client
            // that sent just before saw it polling and did not notify).
            Idle::Recheck => {}
            Idle::Block => {
                // A stale notification only makes the wait return early:
                // the loop polls again either way.
                // (iceoryx2's wait may also return early with no event.)
                let (mut woken, start) = (false, Instant::now());
                let _ = foreign(|| ports.listener.timed_wait(|_| woken = true, WAIT_SLICE));
                expired = !woken && start.elapsed() >= WAIT_SLICE;
                lp.recorder.counters().blocking_waits.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            }
        }
    }
    let allocations = counts() - before;
    let uptime = started.elapsed();
    drop(ports);
    let (hist, mut summary) = housekeeping.finish(&lp.recorder, &config.service, uptime);
    if let Some(m) = metrics {
        m.finish();
    }
    summary.allocations = Some(allocations);
    if let Some(path) = &config.hgrm_out {
        let write = || -> std::io::Result<()> {
            let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
            sgp_ipc::latency::write_hgrm(&mut f, &hist, 1000.0)?;
            std::io::Write::flush(&mut f)
        };
        write().map_err(|source| DaemonError::Histogram { path: path.display().to_string(), source })?;
    }
    if let Some(path) = &config.stats_json {
        std::fs::write(path, summary.to_json() + "\n")
            .map_err(|source| DaemonError::StatsJson { path: path.display().to_string(), source })?;
    }
    Ok(summary)
}
