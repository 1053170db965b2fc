//! The Rust client of `sgpd`: connect to the daemon's service, ask it
//! inverse dynamics, forward dynamics or forward kinematics, one sample or
//! a window of up to [`WINDOW`] samples per request.
//!
//! - [`Client::inverse`], [`Client::forward`], [`Client::fk`]: one sample,
//!   blocking, with a timeout; [`Client::call_window`]: a window.
//! - [`Client::submit`] / [`Client::poll`] / [`Client::wait`]: several
//!   requests in flight (up to [`MAX_IN_FLIGHT`]).
//! - [`Client::call_in_place`] (and `submit_in_place` / `wait_for`): the
//!   hot-path form: the request is written straight into its shared-memory
//!   slot and the response read where it lies; no copy, no allocation of
//!   sgp's own.
//!
//! A daemon that dies is not announced by iceoryx2: the pending response
//! just stays empty. On a timeout the client looks at the daemon's node and,
//! if it is dead, reports [`WaitError::DaemonGone`] at once; the next send
//! first cleans up after the dead daemon (a cleanup takes 3-40 ms on a
//! loaded machine: not part of the report), and from then on every send
//! sees no server at once. [`Client::reconnect`] waits for a daemon to be
//! back (its new node cleans up too).
//!
//! The daemon's service says which platform it serves (its iceoryx2
//! attributes, [`sgp_ipc::attributes`]): [`Client::platform`] after
//! connecting, and [`ClientOptions::require_platform`] to refuse any other
//! at connect ([`ConnectError::PlatformMismatch`],
//! [`ConnectError::PlatformUnknown`]).

use std::time::{Duration, Instant};

use crate::calls::Calls;
use iceoryx2::node::NodeState;
use iceoryx2::pending_response::PendingResponse;
use iceoryx2::port::client::RequestSendError;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::{LoanError, ReceiveError};
use iceoryx2::prelude::{ipc, CallbackProgression, PortFactory};
use iceoryx2::service::builder::event::EventOpenError;
use iceoryx2::service::builder::request_response::RequestResponseOpenError;
use iceoryx2::service::port_factory::client::ClientCreateError;
use iceoryx2::service::Service;
use sgp_core::alloc_count::foreign;
use sgp_core::forward_dynamics::FdSolution;
use sgp_core::forward_kinematics::{FkSolution, LimbInput};
use sgp_core::{Sample, Solution};
use sgp_ipc::attributes::Refusal;
pub use sgp_ipc::attributes::{PlatformId, Serves, Unidentified};
use sgp_ipc::service::{self, ClientPort, IpcNode, RequestResponse, ServiceError, MAX_IN_FLIGHT};
use sgp_ipc::state::ClientState;
use sgp_ipc::wait::{WaitPolicy, MIN_WAIT, WAIT_SLICE};
use sgp_ipc::wire::{flags, Kind, RequestHeader, ResponseHeader, SampleIn, SampleOut, WINDOW};

type Pending<S> = PendingResponse<S, [SampleIn], RequestHeader, [SampleOut], ResponseHeader>;

/// How often `connect` looks for the daemon while it waits for one.
const CONNECT_POLL: Duration = Duration::from_millis(10);

/// How late iceoryx2 0.10's `Listener::timed_wait` may end after its
/// timeout: its Linux event is a socket, whose receive timeout the kernel
/// rounds up to whole timer ticks (4-7 ms late on the development VM,
/// whatever the timeout). A waiting client blocks only until this long
/// before its deadline, and sleeps the rest in [`DEADLINE_STEP`]s, so that
/// it reports a timeout (and a daemon gone) on time, not up to 7 ms after.
const LISTENER_LATE: Duration = Duration::from_millis(10);

/// The sleeps of the last [`LISTENER_LATE`] before a deadline (a late
/// answer that arrives in them is found within a step).
const DEADLINE_STEP: Duration = Duration::from_micros(200);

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

/// Why [`Client::connect`] failed.
#[derive(Debug, thiserror::Error)]
pub enum ConnectError {
    /// No daemon serves the service (none appeared within the connect timeout).
    #[error("no sgpd serves `{service}` (waited {:.1} s); start one with `sgpd --service {service}`", waited.as_secs_f64())]
    NoDaemon {
        /// The service name.
        service: String,
        /// How long the client waited.
        waited: Duration,
    },
    /// The daemon speaks another wire layout or has other service settings.
    #[error(
        "the daemon on `{service}` is incompatible with this client (wire v{}): {reason:?}",
        sgp_ipc::wire::WIRE_VERSION
    )]
    Incompatible {
        /// The service name.
        service: String,
        /// iceoryx2's reason (for instance `IncompatibleRequestOrResponseType`).
        reason: RequestResponseOpenError,
    },
    /// The daemon runs another iceoryx2 version.
    #[error("the daemon on `{service}` uses another iceoryx2 version (this client: 0.10.0)")]
    VersionMismatch {
        /// The service name.
        service: String,
    },
    /// The daemon already serves `--max-clients` clients.
    #[error("the daemon on `{service}` already serves its maximum number of clients (sgpd --max-clients)")]
    TooManyClients {
        /// The service name.
        service: String,
    },
    /// A node, service or port could not be made for another reason.
    #[error(transparent)]
    Service(#[from] ServiceError),
    /// [`ClientOptions::require_platform`]: the daemon serves another
    /// platform (another content hash).
    #[error("the daemon on `{service}` serves {served}, not {required}, which this client requires")]
    PlatformMismatch {
        /// The service name.
        service: String,
        /// The platform the daemon serves (its name and hash; boxed, as
        /// is `required`, to keep the error small).
        served: Box<PlatformId>,
        /// The platform required.
        required: Box<PlatformId>,
    },
    /// [`ClientOptions::require_platform`]: the daemon does not say that it
    /// serves a platform (`sgpd --echo`, or an sgpd of another build,
    /// without the attributes).
    #[error("the daemon on `{service}` serves no platform this client can check ({reason}), and this client requires {required}")]
    PlatformUnknown {
        /// The service name.
        service: String,
        /// What the daemon's service says instead.
        reason: String,
        /// The platform required.
        required: Box<PlatformId>,
    },
    /// A port could not be created for another reason.
    #[error("cannot create the {port} port on `{service}`: {reason}")]
    Port {
        /// Which port.
        port: &'static str,
        /// The service name.
        service: String,
        /// iceoryx2's reason.
        reason: String,
    },
}

/// Why [`Client::submit`] or [`Client::submit_in_place`] sent nothing.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SubmitError {
    /// [`MAX_IN_FLIGHT`] requests are already in flight.
    #[error("{MAX_IN_FLIGHT} requests are already in flight: poll or wait first")]
    TooManyInFlight,
    /// The daemon process is gone: the request reached no server.
    #[error("the daemon serving `{service}` is gone; call reconnect() once it is back")]
    DaemonGone {
        /// The service name.
        service: String,
    },
    /// A request must carry 1 to [`WINDOW`] samples.
    #[error("a request carries 1 to {WINDOW} samples, not {0}")]
    WindowSize(usize),
    /// iceoryx2 lent no shared-memory slot for the request.
    #[error("iceoryx2 could not lend a request slot: {0:?}")]
    Loan(LoanError),
    /// iceoryx2 refused to send the request.
    #[error("iceoryx2 could not send the request: {0:?}")]
    Send(RequestSendError),
}

/// Why [`Client::wait`], [`Client::wait_for`] or [`Client::poll`] got no
/// answer (the request is no longer in flight afterwards, except for
/// [`WaitError::NothingInFlight`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WaitError {
    /// No answer within the timeout, and the daemon is alive.
    #[error("no answer to request {seq} within {:.3} ms (the daemon is alive)", after.as_secs_f64() * 1e3)]
    Timeout {
        /// The request's sequence number.
        seq: u64,
        /// The timeout.
        after: Duration,
    },
    /// The daemon process is gone (dead, or no server on the service).
    #[error("the daemon serving `{service}` is gone; call reconnect() once it is back")]
    DaemonGone {
        /// The service name.
        service: String,
    },
    /// No such request in flight (wait() with nothing submitted).
    #[error("no request in flight")]
    NothingInFlight,
    /// A response carried another number of samples than its request
    /// (never expected; reported, not used).
    #[error("request {seq} sent {sent} samples and got {got} answers")]
    Count {
        /// The request's seq.
        seq: u64,
        /// Samples sent.
        sent: usize,
        /// Answers received.
        got: usize,
    },
    /// A response did not match its request (never expected; reported, not used).
    #[error("response for seq {got_seq} tag {got_tag:#x} arrived for request seq {seq} tag {tag:#x}")]
    Mismatch {
        /// The request's seq.
        seq: u64,
        /// The request's tag.
        tag: u64,
        /// The response's seq.
        got_seq: u64,
        /// The response's tag.
        got_tag: u64,
    },
    /// A second response arrived for one request (strict mode only).
    #[error("a second response arrived for request {seq}")]
    Duplicate {
        /// The request's seq.
        seq: u64,
    },
    /// iceoryx2 failed to receive a response.
    #[error("iceoryx2 could not receive the response: {0:?}")]
    Receive(ReceiveError),
}

/// Why [`Client::call`] or [`Client::solve_in_place`] (a submit, then a
/// wait) got no answer.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CallError {
    /// The request was not sent.
    #[error(transparent)]
    Submit(#[from] SubmitError),
    /// The request was sent but got no (usable) answer.
    #[error(transparent)]
    Wait(#[from] WaitError),
}

impl CallError {
    /// Whether the daemon is gone (before or after the send).
    pub fn is_daemon_gone(&self) -> bool {
        matches!(
            self,
            CallError::Submit(SubmitError::DaemonGone { .. }) | CallError::Wait(WaitError::DaemonGone { .. })
        )
    }
}

pub use crate::calls::SolveError;

struct InFlight<S: Service> {
    seq: u64,
    /// Samples sent.
    count: usize,
    sent: Instant,
    pending: Pending<S>,
}

/// Where forward kinematics starts the first sample of a request.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FkStart {
    /// This client's previous answer (the daemon keeps it; cold the first
    /// time). After a timeout, a failed answer or a reconnect, the client
    /// sends such requests cold instead until a forward-kinematics answer
    /// arrives ([`Client::submit_in_place`]): the daemon's state is unknown
    /// then (`docs/wire.md`, "Kinds").
    Previous,
    /// Cold: the platform's home pose, or the derived default.
    Cold,
    /// This pose [x, y, z (m), phi_x, phi_y, phi_z (rad)].
    Guess([f64; 6]),
}

impl FkStart {
    /// The header's flags and guess for this start.
    pub(crate) fn apply(self, h: &mut RequestHeader) {
        match self {
            FkStart::Previous => {}
            FkStart::Cold => h.flags |= flags::FK_COLD,
            FkStart::Guess(x) => {
                h.flags |= flags::FK_GUESS;
                h.guess = x;
            }
        }
    }
}

/// A copy of one response: its header and its answers.
#[derive(Debug, Clone)]
pub struct Answer {
    /// The response header.
    pub header: ResponseHeader,
    len: usize,
    samples: [SampleOut; WINDOW],
}

impl Answer {
    /// A copy of `header` and `samples` (at most [`WINDOW`]).
    pub fn of(header: &ResponseHeader, samples: &[SampleOut]) -> Self {
        let mut out = Self { header: *header, len: samples.len().min(WINDOW), samples: [SampleOut::default(); WINDOW] };
        out.samples[..out.len].copy_from_slice(&samples[..out.len]);
        out
    }

    /// The answers, one per sample sent.
    pub fn samples(&self) -> &[SampleOut] {
        &self.samples[..self.len]
    }
}

/// The ports of one connection. Field order is drop order.
struct Connection<S: Service> {
    /// The state page (None: the daemon has none; then notify every time).
    state: Option<ClientState>,
    port: ClientPort<S>,
    notifier: Notifier<S>,
    listener: Option<Listener<S>>,
    rr: RequestResponse<S>,
    _events: Vec<service::Events<S>>,
    node: IpcNode<S>,
    /// What the service's attributes say the daemon serves.
    served: Result<Serves, Unidentified>,
}

/// A connection to `sgpd`, generic over iceoryx2's service type `S`: with
/// the default `ipc::Service` not `Send` (its ports are per thread); a
/// `Client<ipc_threadsafe::Service>` ([`Client::connect_as`]) is `Send`,
/// and reaches the same daemon (the same shared memory).
pub struct Client<S: Service = ipc::Service> {
    in_flight: [Option<InFlight<S>>; MAX_IN_FLIGHT],
    conn: Connection<S>,
    service: String,
    options: ClientOptions,
    header: RequestHeader,
    tag: u64,
    next_seq: u64,
    strict: bool,
    /// Request-ready notifies sent (the rest were skipped: the daemon polled).
    notifies: u64,
    /// Responses found right after a wait its slice ended, not woken.
    slice_expired_on_response: u64,
    /// A request timed out or failed, or the client reconnected, since the
    /// last forward-kinematics answer: the daemon's warm start is unknown,
    /// and forward-kinematics requests without a start of their own are
    /// sent cold ([`Client::submit_in_place`]).
    fk_in_doubt: bool,
    /// A timeout found the daemon dead: the next send first cleans up after
    /// it ([`Client::timed_out`]).
    cleanup_due: bool,
}

impl<S: Service> std::fmt::Debug for Client<S> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Client")
            .field("service", &self.service)
            .field("tag", &self.tag)
            .field("next_seq", &self.next_seq)
            .field("in_flight", &self.in_flight().len())
            .finish()
    }
}

/// A new tag: the process id in the upper 32 bits, a per-process counter
/// below (every client of this process, local or remote, gets its own).
pub(crate) fn default_tag() -> u64 {
    use std::sync::atomic::{AtomicU32, Ordering};
    static COUNTER: AtomicU32 = AtomicU32::new(0);
    ((std::process::id() as u64) << 32) | COUNTER.fetch_add(1, Ordering::Relaxed) as u64
}

fn open<S: Service>(service_name: &str, options: &ClientOptions) -> Result<Connection<S>, ConnectError> {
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

impl Client {
    /// Connects to the daemon serving `service`, waiting up to
    /// `options.connect_timeout` for one to appear.
    pub fn connect(service: &str, options: ClientOptions) -> Result<Self, ConnectError> {
        Self::connect_as(service, options)
    }

    /// The header flags and guess of `start` (for [`Client::submit_in_place`]
    /// and [`Client::call_in_place`] users asking forward kinematics).
    pub fn apply_fk_start(start: FkStart, header: &mut RequestHeader) {
        start.apply(header);
    }
}

impl<S: Service> Client<S> {
    /// [`Client::connect`] with iceoryx2 service type `S`
    /// (`Client::<ipc_threadsafe::Service>::connect_as`: a client that is `Send`).
    pub fn connect_as(service: &str, options: ClientOptions) -> Result<Self, ConnectError> {
        let conn = open(service, &options)?;
        let header = RequestHeader::for_listener(conn.listener.as_ref().map_or(0, |l| l.id().value()));
        let tag = options.tag.unwrap_or_else(default_tag);
        Ok(Self {
            in_flight: std::array::from_fn(|_| None),
            conn,
            service: service.to_string(),
            options,
            header,
            tag,
            next_seq: 1,
            strict: false,
            notifies: 0,
            slice_expired_on_response: 0,
            fk_in_doubt: false,
            cleanup_due: false,
        })
    }

    /// Strict mode (for test and soak tools): after each response, look once
    /// more for a second one to the same request and report it as
    /// [`WaitError::Duplicate`]. Costs one more receive per request.
    pub fn set_strict(&mut self, strict: bool) {
        self.strict = strict;
    }

    /// Drops everything in flight and connects again (to a restarted
    /// daemon), waiting up to the connect timeout. Sequence numbers go on.
    pub fn reconnect(&mut self) -> Result<(), ConnectError> {
        self.in_flight = std::array::from_fn(|_| None);
        self.fk_in_doubt = true;
        // The new node cleans up after dead ones as it is created.
        self.cleanup_due = false;
        let conn = open(&self.service, &self.options)?;
        self.header = RequestHeader::for_listener(conn.listener.as_ref().map_or(0, |l| l.id().value()));
        self.conn = conn;
        Ok(())
    }

    /// The service name.
    pub fn service(&self) -> &str {
        &self.service
    }

    /// The platform the daemon serves (its name and content hash), as its
    /// service says; None for `sgpd --echo` and for a daemon whose service
    /// says nothing this build reads (see [`Client::serves`]).
    pub fn platform(&self) -> Option<&PlatformId> {
        self.conn.served.as_ref().ok().and_then(Serves::platform)
    }

    /// What the daemon's service says it serves: a platform, echo, or why
    /// it says nothing usable (an sgpd of another build).
    pub fn serves(&self) -> Result<&Serves, &Unidentified> {
        self.conn.served.as_ref()
    }

    /// The tag every request of this client carries.
    pub fn tag(&self) -> u64 {
        self.tag
    }

    /// Request-ready notifies this client has sent: one per request unless
    /// the daemon was polling when it sent (the state page said so).
    pub fn notifies(&self) -> u64 {
        self.notifies
    }

    /// Responses this client found right after a blocking wait that ended
    /// by its time slice with no wake-up received: responses that waited
    /// for the slice (a lost wake-up; or one that came in the instant the
    /// slice ended). 0 while the daemon's wake-ups all arrive.
    pub fn slice_expired_on_response(&self) -> u64 {
        self.slice_expired_on_response
    }

    /// Whether this client found the daemon's state page (and, when it
    /// blocks on a listener, a slot in it): without it, every request is
    /// notified and every response wakes it.
    pub fn has_state_page(&self) -> (bool, bool) {
        match &self.conn.state {
            Some(s) => (true, s.slot().is_some()),
            None => (false, false),
        }
    }

    /// The sequence numbers in flight.
    pub fn in_flight(&self) -> Vec<u64> {
        self.in_flight.iter().flatten().map(|f| f.seq).collect()
    }

    /// The sequence numbers in flight, with when each was sent.
    pub fn in_flight_since(&self) -> Vec<(u64, Instant)> {
        self.in_flight.iter().flatten().map(|f| (f.seq, f.sent)).collect()
    }

    /// Sends one request of `n` samples (1 to [`WINDOW`]), filled in place
    /// by `fill`: it gets the header (set `kind`, `flags`, `guess`; seq,
    /// tag and the listener are the client's) and the samples (zeroed).
    /// Returns its sequence number. Allocation-free on sgp's side.
    pub fn submit_in_place(
        &mut self,
        n: usize,
        fill: impl FnOnce(&mut RequestHeader, &mut [SampleIn]),
    ) -> Result<u64, SubmitError> {
        if n == 0 || n > WINDOW {
            return Err(SubmitError::WindowSize(n));
        }
        let slot = self.in_flight.iter().position(Option::is_none).ok_or(SubmitError::TooManyInFlight)?;
        if self.cleanup_due {
            // After a dead daemon (not on the hot path): its ports are
            // removed, so this send sees no server.
            self.cleanup_due = false;
            self.conn.node.try_cleanup_dead_nodes();
        }
        let seq = self.next_seq;
        let mut loan = foreign(|| self.conn.port.loan_slice_uninit(n)).map_err(SubmitError::Loan)?;
        let mut header = RequestHeader { kind: Kind::Inverse.code(), ..self.header };
        let samples = loan.payload_mut();
        for s in samples.iter_mut() {
            s.write(SampleIn::default());
        }
        // SAFETY: every element was written just above.
        let samples = unsafe { &mut *(samples as *mut [std::mem::MaybeUninit<SampleIn>] as *mut [SampleIn]) };
        fill(&mut header, samples);
        // A forward-kinematics request that would start from the daemon's
        // warm start starts cold while that is in doubt (docs/wire.md,
        // "Kinds"): the one place this rule lives, for every caller.
        let starts = flags::FK_GUESS | flags::FK_COLD;
        if self.fk_in_doubt && header.kind == Kind::Fk.code() && header.flags & starts == 0 {
            header.flags |= flags::FK_COLD;
        }
        header.listener_id = self.header.listener_id;
        header.seq = seq;
        header.tag = self.tag;
        *loan.user_header_mut() = header;
        // SAFETY: the payload was fully written above.
        let loan = unsafe { loan.assume_init() };
        let pending = match foreign(|| loan.send()) {
            Ok(p) => p,
            Err(RequestSendError::ExceedsMaxActiveRequests) => return Err(SubmitError::TooManyInFlight),
            Err(e) => return Err(SubmitError::Send(e)),
        };
        self.next_seq += 1;
        if pending.number_of_server_connections() == 0 {
            return Err(SubmitError::DaemonGone { service: self.service.clone() });
        }
        // No wake-up that nobody waits for: a polling daemon finds the request.
        if !self.conn.state.as_ref().is_some_and(ClientState::server_spinning) {
            let _ = foreign(|| self.conn.notifier.notify());
            self.notifies += 1;
        }
        self.in_flight[slot] = Some(InFlight { seq, count: n, sent: Instant::now(), pending });
        Ok(seq)
    }

    /// Sends one request: `samples` (1 to [`WINDOW`]) of `kind`, with
    /// `flags`. Returns its sequence number.
    pub fn submit(&mut self, kind: Kind, request_flags: u32, samples: &[SampleIn]) -> Result<u64, SubmitError> {
        self.submit_in_place(samples.len(), |h, out| {
            h.kind = kind.code();
            h.flags = request_flags;
            out.copy_from_slice(samples);
        })
    }

    /// Checks in-flight slot `slot` once; `read` sees the response in place.
    fn try_take<R>(
        &mut self,
        slot: usize,
        read: &mut Option<impl FnOnce(&ResponseHeader, &[SampleOut]) -> R>,
    ) -> Result<Option<R>, WaitError> {
        let Some(f) = &self.in_flight[slot] else { return Ok(None) };
        let received = foreign(|| f.pending.receive()).map_err(WaitError::Receive)?;
        let Some(resp) = received else { return Ok(None) };
        // The round trip, send to receive, for the daemon's live statistics.
        if let Some(state) = &self.conn.state {
            state.record_round_trip(f.sent.elapsed().as_nanos() as u64);
        }
        let h: &ResponseHeader = resp.user_header();
        let answers: &[SampleOut] = resp.payload();
        let (seq, tag, kind) = (f.seq, self.tag, h.kind);
        let mut result = if h.seq != seq || h.tag != tag {
            Err(WaitError::Mismatch { seq, tag, got_seq: h.seq, got_tag: h.tag })
        } else if answers.len() != f.count || h.count as usize != f.count {
            Err(WaitError::Count { seq, sent: f.count, got: answers.len() })
        } else {
            match read.take() {
                Some(read) => Ok(Some(read(h, answers))),
                None => Ok(None),
            }
        };
        foreign(|| drop(resp));
        if self.strict && result.is_ok() && matches!(foreign(|| f.pending.receive()), Ok(Some(_))) {
            result = Err(WaitError::Duplicate { seq });
        }
        let f = self.in_flight[slot].take();
        foreign(|| drop(f));
        // What the answer says about the daemon's warm start for this client.
        match &result {
            Ok(Some(_)) if kind == Kind::Fk.code() => self.fk_in_doubt = false,
            Ok(_) => {}
            Err(_) => self.fk_in_doubt = true,
        }
        result
    }

    /// Returns a copy of the response of any finished request, or None.
    pub fn poll(&mut self) -> Result<Option<Answer>, WaitError> {
        self.poll_with(Answer::of)
    }

    /// Reads the response of any finished request in place with `read`
    /// (it sees the header, whose `seq` says which), or returns None.
    pub fn poll_with<R>(
        &mut self,
        read: impl FnOnce(&ResponseHeader, &[SampleOut]) -> R,
    ) -> Result<Option<R>, WaitError> {
        let mut read = Some(read);
        for slot in 0..MAX_IN_FLIGHT {
            if let Some(r) = self.try_take(slot, &mut read)? {
                return Ok(Some(r));
            }
        }
        Ok(None)
    }

    /// Waits for the response to request `seq` (reading it in place with
    /// `read`), in the client's wait mode, up to `timeout` after it was sent.
    pub fn wait_for<R>(
        &mut self,
        seq: u64,
        timeout: Duration,
        read: impl FnOnce(&ResponseHeader, &[SampleOut]) -> R,
    ) -> Result<R, WaitError> {
        let slot = self
            .in_flight
            .iter()
            .position(|f| f.as_ref().is_some_and(|f| f.seq == seq))
            .ok_or(WaitError::NothingInFlight)?;
        let mut blocked = false;
        let result = self.wait_in_slot(slot, timeout, read, &mut blocked);
        if blocked {
            if let Some(state) = &self.conn.state {
                state.set_blocked(false);
            }
        }
        result
    }

    /// [`Client::wait_for`]'s loop; `blocked` is set once this client's
    /// blocked flag is up (the caller lowers it).
    fn wait_in_slot<R>(
        &mut self,
        slot: usize,
        timeout: Duration,
        read: impl FnOnce(&ResponseHeader, &[SampleOut]) -> R,
        blocked: &mut bool,
    ) -> Result<R, WaitError> {
        let sent = self.in_flight[slot].as_ref().map_or_else(Instant::now, |f| f.sent);
        let deadline = sent + timeout;
        let mut read = Some(read);
        // The last blocking wait ended by its slice, no wake-up received.
        let mut expired = false;
        loop {
            if let Some(r) = self.try_take(slot, &mut read)? {
                self.slice_expired_on_response += u64::from(expired);
                return Ok(r);
            }
            expired = false;
            let now = Instant::now();
            if now >= deadline {
                return Err(self.timed_out(slot, timeout));
            }
            match (&self.conn.listener, self.options.wait.blocks_after(now - sent)) {
                (Some(listener), true) => {
                    // Raise the flag (the daemon then notifies), look once
                    // more, then block (docs/wire.md, "The state page").
                    if !*blocked {
                        *blocked = true;
                        if self.conn.state.as_ref().is_some_and(|s| s.set_blocked(true)) {
                            continue;
                        }
                    }
                    let left = deadline - now;
                    if left > LISTENER_LATE + MIN_WAIT {
                        let wait = (left - LISTENER_LATE).min(WAIT_SLICE);
                        // (iceoryx2's wait may also return early, no event.)
                        let (mut woken, start) = (false, Instant::now());
                        let _ = foreign(|| listener.timed_wait(|_| woken = true, wait));
                        expired = !woken && wait == WAIT_SLICE && start.elapsed() >= WAIT_SLICE;
                    } else {
                        // The last stretch before the deadline, in short
                        // sleeps (a wake-up meanwhile is found at the next).
                        std::thread::sleep(left.min(DEADLINE_STEP));
                    }
                }
                _ => std::hint::spin_loop(),
            }
        }
    }

    /// Waits for the oldest request in flight; returns a copy of its response.
    pub fn wait(&mut self, timeout: Duration) -> Result<Answer, WaitError> {
        let seq = self.in_flight.iter().flatten().map(|f| f.seq).min().ok_or(WaitError::NothingInFlight)?;
        self.wait_for(seq, timeout, Answer::of)
    }

    /// The hot-path form: `fill` writes the request of `n` samples in its
    /// shared-memory slot, `read` reads the response where it lies. No
    /// copy, no allocation of sgp's own.
    pub fn call_in_place<R>(
        &mut self,
        n: usize,
        fill: impl FnOnce(&mut RequestHeader, &mut [SampleIn]),
        timeout: Duration,
        read: impl FnOnce(&ResponseHeader, &[SampleOut]) -> R,
    ) -> Result<R, CallError> {
        let seq = self.submit_in_place(n, fill)?;
        Ok(self.wait_for(seq, timeout, read)?)
    }

    /// [`Calls::call_window`]: one request of `kind` for the window
    /// `samples`, the answers copied into `out`.
    pub fn call_window(
        &mut self,
        kind: Kind,
        request_flags: u32,
        samples: &[SampleIn],
        timeout: Duration,
        out: &mut [SampleOut],
    ) -> Result<ResponseHeader, CallError> {
        Calls::call_window(self, kind, request_flags, samples, timeout, out)
    }

    /// [`Calls::call`]: inverse dynamics of one sample, the answer and the
    /// daemon's service time (ns).
    pub fn call(&mut self, s: &Sample, timeout: Duration) -> Result<(SampleOut, u64), CallError> {
        Calls::call(self, s, timeout)
    }

    /// [`Calls::inverse`]: inverse dynamics of one sample, or the failure status.
    pub fn inverse(&mut self, s: &Sample, timeout: Duration) -> Result<Solution, SolveError> {
        Calls::inverse(self, s, timeout)
    }

    /// [`Client::inverse`] under its version-1 name.
    pub fn solve(&mut self, s: &Sample, timeout: Duration) -> Result<Solution, SolveError> {
        Calls::inverse(self, s, timeout)
    }

    /// [`Calls::forward`]: forward dynamics of `state` under `tau` (N).
    pub fn forward(&mut self, state: &Sample, tau: &[f64; 6], timeout: Duration) -> Result<FdSolution, SolveError> {
        Calls::forward(self, state, tau, timeout)
    }

    /// [`Calls::fk`]: forward kinematics of `input` at `t` (s), from `start`.
    pub fn fk(
        &mut self,
        t: f64,
        input: &LimbInput,
        start: FkStart,
        timeout: Duration,
    ) -> Result<FkSolution, SolveError> {
        Calls::fk(self, t, input, start, timeout)
    }

    /// [`Calls::cue`]: motion cueing of one vehicle sample (`reset`: this
    /// client's cueing state back to the neutral pose at rest first).
    pub fn cue(
        &mut self,
        v: &sgp_core::maneuver::VehicleSample,
        reset: bool,
        timeout: Duration,
    ) -> Result<sgp_ipc::wire::CueAnswer, SolveError> {
        Calls::cue(self, v, reset, timeout)
    }

    /// After a timeout: is the daemon dead (or absent), or just slow?
    /// Drops the request either way. Not on the hot path: it lists nodes.
    /// A dead daemon is reported at once; the cleanup after it is left to
    /// the next send (or the reconnect), so that it does not delay the report.
    fn timed_out(&mut self, slot: usize, timeout: Duration) -> WaitError {
        self.fk_in_doubt = true;
        let f = self.in_flight[slot].take();
        let seq = f.as_ref().map_or(0, |f| f.seq);
        let connections = f.as_ref().map_or(0, |f| f.pending.number_of_server_connections());
        drop(f);
        if connections == 0 || !self.daemon_alive() {
            self.cleanup_due = true;
            return WaitError::DaemonGone { service: self.service.clone() };
        }
        WaitError::Timeout { seq, after: timeout }
    }

    /// Whether a live daemon process holds the service's server port
    /// (lists iceoryx2 nodes: not for the hot path).
    pub fn daemon_alive(&self) -> bool {
        let mut ids = Vec::new();
        self.conn.rr.dynamic_config().list_servers(|d| {
            ids.push(d.node_id);
            CallbackProgression::Continue
        });
        ids.iter().any(|id| {
            matches!(iceoryx2::node::Node::<S>::state_of(&service::config(), *id), Ok(Some(NodeState::Alive(_))))
        })
    }
}

impl<S: Service> Calls for Client<S> {
    type Error = CallError;

    fn call_in_place<R>(
        &mut self,
        n: usize,
        fill: impl FnOnce(&mut RequestHeader, &mut [SampleIn]),
        timeout: Duration,
        read: impl FnOnce(&ResponseHeader, &[SampleOut]) -> R,
    ) -> Result<R, CallError> {
        Client::call_in_place(self, n, fill, timeout, read)
    }
}
