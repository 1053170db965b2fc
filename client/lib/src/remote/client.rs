//! [`RemoteClient`]: the daemon's calls over Zenoh, through `sgp bridge
//! zenoh` on another host (or this one). The same calls as the local
//! [`crate::client::Client`] ([`Calls`]: inverse, forward, fk, windows;
//! several requests in flight), the same answers bit for bit, and errors of the
//! same kinds: a timeout, no bridge, no daemon behind the bridge.

use std::time::{Duration, Instant};

use sgp_ipc::attributes::{PlatformId, Refusal, Serves};
use sgp_ipc::service::MAX_IN_FLIGHT;
use sgp_ipc::wire::{Kind, RequestHeader, SampleIn, WINDOW};
use sgp_ipc::wire_bytes::{FrameError, RequestFrame, ResponseFrame};
use zenoh::handlers::FifoChannelHandler;
use zenoh::query::{Querier, Reply};
use zenoh::Wait;

use super::config::{self, zenoh_reason, ConfigError, Endpoints};
use super::protocol::{self, BridgeError, BridgeErrorCode, DescriptionError};
use crate::calls::SolveError;
use crate::client::CallError;
use crate::in_flight::{self, client_calls, Answer, Fill, Flight, NoRoom, Read, Slots};

/// How long Zenoh itself keeps a query open (the client's own deadline,
/// the `timeout` of each call, is usually far shorter; this only bounds
/// how long an abandoned query's state lives in the session).
const ZENOH_QUERY_TIMEOUT: Duration = Duration::from_secs(30);
/// How often `connect` asks for the platform while it waits for a bridge
/// with a daemon behind it.
const CONNECT_POLL: Duration = Duration::from_millis(20);

/// How a remote client connects.
#[derive(Debug, Clone)]
pub struct RemoteOptions {
    /// The bridge's endpoints (`connect`) and an optional Zenoh
    /// configuration file; `listen` is ignored (a remote client listens on nothing).
    pub endpoints: Endpoints,
    /// `connect` waits this long for a bridge with a daemon behind it.
    pub connect_timeout: Duration,
    /// The tag every request carries (echoed in the response). Default: the
    /// process id in the upper 32 bits, a per-process counter below.
    pub tag: Option<u64>,
    /// Connect only to a daemon that serves this platform, as
    /// [`crate::client::ClientOptions::require_platform`].
    pub require_platform: Option<PlatformId>,
}

impl RemoteOptions {
    /// Options for the bridge at `endpoint` (for instance `tcp/127.0.0.1:7447`).
    pub fn new(endpoint: &str) -> Self {
        Self {
            endpoints: Endpoints { connect: vec![endpoint.to_string()], ..Endpoints::default() },
            connect_timeout: Duration::from_secs(2),
            tag: None,
            require_platform: None,
        }
    }
}

/// Why [`RemoteClient::connect`] failed.
#[derive(Debug, thiserror::Error)]
pub enum RemoteConnectError {
    /// The service name cannot be a key expression.
    #[error(transparent)]
    Service(#[from] protocol::BadServiceName),
    /// The Zenoh configuration cannot be made (a bad endpoint or file).
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// No bridge answered: Zenoh could not connect to the endpoints, or no
    /// bridge serves the service there, within the connect timeout.
    #[error("no sgp bridge serves `{service}` at {endpoints} (waited {:.1} s): {reason}", waited.as_secs_f64())]
    NoBridge {
        /// The service name.
        service: String,
        /// The endpoints tried.
        endpoints: String,
        /// How long the client waited.
        waited: Duration,
        /// What Zenoh or the wait said.
        reason: String,
    },
    /// The bridge answered, but has no daemon behind it.
    #[error("the bridge at {endpoints} has no daemon serving `{service}`: {message}")]
    NoDaemon {
        /// The service name.
        service: String,
        /// The endpoints.
        endpoints: String,
        /// The bridge's message.
        message: String,
    },
    /// The bridge's description cannot be used (another wire version, or
    /// no platform this client can read).
    #[error("the bridge serving `{service}`: {reason}")]
    Incompatible {
        /// The service name.
        service: String,
        /// Why.
        reason: DescriptionError,
    },
    /// The daemon behind the bridge serves another platform.
    #[error("the daemon behind the bridge on `{service}` serves {served}, not {required}, which this client requires")]
    PlatformMismatch {
        /// The service name.
        service: String,
        /// The platform served.
        served: Box<PlatformId>,
        /// The platform required.
        required: Box<PlatformId>,
    },
    /// The daemon behind the bridge names no platform (`sgpd --echo`).
    #[error("the daemon behind the bridge on `{service}` serves no platform this client can check ({reason}), and this client requires {required}")]
    PlatformUnknown {
        /// The service name.
        service: String,
        /// What it serves instead.
        reason: String,
        /// The platform required.
        required: Box<PlatformId>,
    },
    /// Zenoh failed for another reason (declaring the queriers).
    #[error("zenoh: {0}")]
    Zenoh(String),
}

/// Why a request was not sent.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RemoteSubmitError {
    /// [`MAX_IN_FLIGHT`] requests are already in flight.
    #[error("{MAX_IN_FLIGHT} requests are already in flight: poll or wait first")]
    TooManyInFlight,
    /// A request must carry 1 to [`WINDOW`] samples.
    #[error("a request carries 1 to {WINDOW} samples, not {0}")]
    WindowSize(usize),
    /// A request's kind is not one of [`Kind`].
    #[error("unknown request kind code {0}")]
    Kind(u32),
    /// Zenoh refused to send the query.
    #[error("zenoh could not send the query: {0}")]
    Zenoh(String),
}

/// Why a request got no (usable) answer. The request is no longer in
/// flight afterwards, except for [`RemoteWaitError::NothingInFlight`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RemoteWaitError {
    /// No answer within the timeout, and a bridge still serves the key.
    #[error("no answer to request {seq} within {:.3} ms (a bridge serves the service)", after.as_secs_f64() * 1e3)]
    Timeout {
        /// The request's sequence number.
        seq: u64,
        /// The timeout.
        after: Duration,
    },
    /// No bridge serves the service any more (gone, or unreachable).
    #[error("no sgp bridge serves `{service}` any more (request {seq} unanswered)")]
    BridgeGone {
        /// The service name.
        service: String,
        /// The request's sequence number.
        seq: u64,
    },
    /// The bridge says its daemon is gone (it reconnects by itself once one
    /// is back: ask again later).
    #[error("the bridge has no daemon serving `{service}`: {message}")]
    DaemonGone {
        /// The service name.
        service: String,
        /// The bridge's message.
        message: String,
    },
    /// The bridge refused the request ([`BridgeErrorCode::Malformed`] or
    /// [`BridgeErrorCode::Busy`]).
    #[error("the bridge refused request {seq}: {error}")]
    Refused {
        /// The request's sequence number.
        seq: u64,
        /// The bridge's error.
        error: BridgeError,
    },
    /// An error reply that is not the bridge's (from Zenoh, or another program).
    #[error("request {seq} got an error reply: {message}")]
    ErrorReply {
        /// The request's sequence number.
        seq: u64,
        /// The reply's payload as text.
        message: String,
    },
    /// A reply that is not a response message.
    #[error("request {seq} got a reply that is not a response: {reason}")]
    BadReply {
        /// The request's sequence number.
        seq: u64,
        /// Why.
        reason: FrameError,
    },
    /// A response for another request, or with another number of answers.
    #[error("request {seq} (tag {tag:#x}, {sent} samples) got the response of seq {got_seq} (tag {got_tag:#x}, {got} answers)")]
    Mismatch {
        /// The request's seq.
        seq: u64,
        /// The request's tag.
        tag: u64,
        /// Samples sent.
        sent: usize,
        /// The response's seq.
        got_seq: u64,
        /// The response's tag.
        got_tag: u64,
        /// Answers received.
        got: usize,
    },
    /// No such request in flight.
    #[error("no request in flight")]
    NothingInFlight,
}

/// Why a call (a submit, then a wait) got no answer: the local client's
/// [`CallError`] over the remote errors (`Submit`, `Wait`).
pub type RemoteCallError = CallError<RemoteSubmitError, RemoteWaitError>;

impl From<RemoteWaitError> for RemoteCallError {
    fn from(e: RemoteWaitError) -> Self {
        CallError::Wait(e)
    }
}

/// Why [`Calls::inverse`], `forward` or `fk` of a [`RemoteClient`] returned no solution.
pub type RemoteSolveError = SolveError<RemoteCallError>;

struct InFlight {
    seq: u64,
    count: usize,
    kind: Kind,
    sent: Instant,
    replies: FifoChannelHandler<Reply>,
}

impl Flight for InFlight {
    fn seq(&self) -> u64 {
        self.seq
    }
}

impl From<NoRoom> for RemoteSubmitError {
    fn from(e: NoRoom) -> Self {
        match e {
            NoRoom::WindowSize(n) => RemoteSubmitError::WindowSize(n),
            NoRoom::Full => RemoteSubmitError::TooManyInFlight,
        }
    }
}

/// A connection to a daemon through the Zenoh bridge. Unlike the local
/// client it is `Send` (Zenoh's session is).
pub struct RemoteClient {
    in_flight: Slots<InFlight>,
    queriers: Vec<Querier<'static>>,
    session: zenoh::Session,
    service: String,
    endpoints: String,
    served: Serves,
    id: [u8; protocol::CLIENT_ID_LEN],
    tag: u64,
    next_seq: u64,
    /// As the local client's: the daemon's warm start for this client is
    /// unknown after a timeout or a failed answer, so forward-kinematics
    /// requests without a start of their own go cold until an fk answer.
    fk_in_doubt: bool,
    /// The attachment of the last answer (`protocol::SESSION_LEN`; None
    /// before the first, or from a bridge that sends none).
    session_of_last: Option<[u8; protocol::SESSION_LEN]>,
    /// Answers through another daemon session than the answer before them.
    server_changes: u64,
}

impl std::fmt::Debug for RemoteClient {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RemoteClient")
            .field("service", &self.service)
            .field("endpoints", &self.endpoints)
            .field("tag", &self.tag)
            .field("next_seq", &self.next_seq)
            .finish()
    }
}

/// The client's id: its Zenoh session's id and a per-process counter, so
/// that two remote clients never share one (even in one process).
fn client_id(session: &zenoh::Session) -> [u8; protocol::CLIENT_ID_LEN] {
    use std::sync::atomic::{AtomicU64, Ordering};
    static COUNTER: AtomicU64 = AtomicU64::new(1);
    let zid = session.zid().to_le_bytes();
    let mut id = [0u8; protocol::CLIENT_ID_LEN];
    id[..zid.len().min(16)].copy_from_slice(&zid[..zid.len().min(16)]);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed).to_le_bytes();
    for (k, b) in n.iter().enumerate() {
        id[8 + k] ^= b;
    }
    id
}

/// The payload of a reply as text (for messages).
fn text_of(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).chars().take(300).collect()
}

impl RemoteClient {
    /// Connects to the bridge serving `service` at `options.endpoints`,
    /// waiting up to the connect timeout for it and for a daemon behind it,
    /// and checks the platform it serves.
    pub fn connect(service: &str, options: RemoteOptions) -> Result<Self, RemoteConnectError> {
        protocol::check_service(service)?;
        let started = Instant::now();
        let endpoints = config::describe(&options.endpoints.connect);
        let no_bridge = |reason: String| RemoteConnectError::NoBridge {
            service: service.to_string(),
            endpoints: endpoints.clone(),
            waited: started.elapsed(),
            reason,
        };
        let cfg = config::client(&options.endpoints, options.connect_timeout)?;
        let session = zenoh::open(cfg).wait().map_err(|e| no_bridge(zenoh_reason(e)))?;
        // The platform: ask until a bridge with a daemon answers.
        let platform_key = protocol::platform_key(service);
        let served = loop {
            let left = options.connect_timeout.saturating_sub(started.elapsed());
            let replies = session
                .get(&platform_key)
                .timeout(left.max(CONNECT_POLL))
                .wait()
                .map_err(|e| RemoteConnectError::Zenoh(zenoh_reason(e)))?;
            // The first reply (one bridge answers; Zenoh closes the query after it).
            let last = replies.recv().ok().map(|reply| match reply.result() {
                Ok(sample) => Ok(sample.payload().to_bytes().into_owned()),
                Err(e) => Err(e.payload().to_bytes().into_owned()),
            });
            match last {
                Some(Ok(description)) => {
                    break protocol::parse_description(&description)
                        .map_err(|reason| RemoteConnectError::Incompatible { service: service.to_string(), reason })?
                }
                Some(Err(payload)) => match BridgeError::parse(&payload) {
                    Some(e)
                        if e.code == BridgeErrorCode::DaemonUnavailable
                            && started.elapsed() >= options.connect_timeout =>
                    {
                        return Err(RemoteConnectError::NoDaemon {
                            service: service.to_string(),
                            endpoints: endpoints.clone(),
                            message: e.message,
                        });
                    }
                    Some(e) if e.code == BridgeErrorCode::DaemonUnavailable => {}
                    _ if started.elapsed() >= options.connect_timeout => {
                        return Err(no_bridge(format!("the platform query got `{}`", text_of(&payload))))
                    }
                    _ => {}
                },
                None if started.elapsed() >= options.connect_timeout => {
                    return Err(no_bridge(format!("nothing answers `{platform_key}`")))
                }
                None => {}
            }
            std::thread::sleep(CONNECT_POLL);
        };
        if let Some(required) = &options.require_platform {
            if let Some(refusal) = sgp_ipc::attributes::refusal(Ok(&served), required) {
                let (service, required) = (service.to_string(), Box::new(required.clone()));
                return Err(match refusal {
                    Refusal::Mismatch(p) => {
                        RemoteConnectError::PlatformMismatch { service, served: Box::new(p), required }
                    }
                    Refusal::Unknown(reason) => RemoteConnectError::PlatformUnknown { service, reason, required },
                });
            }
        }
        let mut queriers = Vec::with_capacity(Kind::ALL.len());
        for kind in Kind::ALL {
            let q = session
                .declare_querier(protocol::kind_key(service, kind))
                .timeout(ZENOH_QUERY_TIMEOUT)
                .wait()
                .map_err(|e| RemoteConnectError::Zenoh(zenoh_reason(e)))?;
            queriers.push(q);
        }
        let id = client_id(&session);
        Ok(Self {
            in_flight: Slots::new(),
            queriers,
            session,
            service: service.to_string(),
            endpoints,
            served,
            id,
            tag: options.tag.unwrap_or_else(in_flight::default_tag),
            next_seq: 1,
            fk_in_doubt: false,
            session_of_last: None,
            server_changes: 0,
        })
    }

    /// The service name.
    pub fn service(&self) -> &str {
        &self.service
    }

    /// The platform the daemon behind the bridge serves (None for `sgpd --echo`).
    pub fn platform(&self) -> Option<&PlatformId> {
        self.served.platform()
    }

    /// What the daemon behind the bridge serves.
    pub fn serves(&self) -> &Serves {
        &self.served
    }

    /// The tag every request of this client carries.
    pub fn tag(&self) -> u64 {
        self.tag
    }

    /// Answers that came through another daemon session than the answer
    /// before them, as [`crate::client::Client::server_changes`] counts for
    /// a local client: a daemon restarted behind the bridge between two
    /// requests (no error: the bridge's next send reaches the new daemon),
    /// or a new connection of the bridge to the daemon for this client
    /// (after an outage, or its idle one closed to make room). Either way
    /// the daemon had no forward-kinematics warm start for this client, so
    /// such an fk answer started from the default guess. Read from each
    /// answer's attachment (`protocol::SESSION_LEN`); a bridge that sends
    /// none is never counted.
    pub fn server_changes(&self) -> u64 {
        self.server_changes
    }

    /// Sends one request of `n` samples (1 to [`WINDOW`]), filled by `fill`
    /// as [`crate::client::Client::submit_in_place`]'s (the header's kind,
    /// flags and guess; seq and tag are the client's). Returns its seq.
    pub fn submit_in_place(&mut self, n: usize, fill: impl Fill) -> Result<u64, RemoteSubmitError> {
        let slot = self.in_flight.room(n)?;
        let mut frame = RequestFrame::new(RequestHeader::for_listener(0), &[SampleIn::default(); WINDOW][..n]);
        let (header, samples) = frame.parts_mut();
        fill(header, samples);
        let kind = Kind::from_code(frame.header.kind).ok_or(RemoteSubmitError::Kind(frame.header.kind))?;
        let seq = self.next_seq;
        in_flight::seal(&mut frame.header, self.fk_in_doubt, [0, 0], seq, self.tag);
        let replies = self.queriers[kind.code() as usize - 1]
            .get()
            .payload(frame.encode())
            .attachment(self.id.to_vec())
            .wait()
            .map_err(|e| RemoteSubmitError::Zenoh(zenoh_reason(e)))?;
        self.next_seq += 1;
        self.in_flight.0[slot] = Some(InFlight { seq, count: n, kind, sent: Instant::now(), replies });
        Ok(seq)
    }

    /// What reply `reply` to in-flight request `f` says.
    fn answer_of<R>(&mut self, f: &InFlight, reply: Reply, read: impl Read<R>) -> Result<R, RemoteWaitError> {
        let seq = f.seq;
        match reply.result() {
            Ok(sample) => {
                let bytes = sample.payload().to_bytes();
                let frame =
                    ResponseFrame::decode(&bytes).map_err(|reason| RemoteWaitError::BadReply { seq, reason })?;
                let h = &frame.header;
                let answers = frame.samples();
                if h.seq != seq || h.tag != self.tag || answers.len() != f.count || h.count as usize != f.count {
                    return Err(RemoteWaitError::Mismatch {
                        seq,
                        tag: self.tag,
                        sent: f.count,
                        got_seq: h.seq,
                        got_tag: h.tag,
                        got: answers.len(),
                    });
                }
                let session =
                    sample.attachment().and_then(|a| <[u8; protocol::SESSION_LEN]>::try_from(&*a.to_bytes()).ok());
                if let Some(now) = session {
                    self.server_changes += self.session_of_last.is_some_and(|last| last != now) as u64;
                    self.session_of_last = Some(now);
                }
                Ok(read(h, answers))
            }
            Err(e) => {
                let payload = e.payload().to_bytes();
                Err(match BridgeError::parse(&payload) {
                    Some(b) if b.code == BridgeErrorCode::DaemonUnavailable => {
                        RemoteWaitError::DaemonGone { service: self.service.clone(), message: b.message }
                    }
                    Some(error) => RemoteWaitError::Refused { seq, error },
                    None => RemoteWaitError::ErrorReply { seq, message: text_of(&payload) },
                })
            }
        }
    }

    /// Whether a bridge's queryable matches `kind`'s key now.
    fn bridge_present(&self, kind: Kind) -> bool {
        self.queriers[kind.code() as usize - 1].matching_status().wait().is_ok_and(|m| m.matching())
    }

    /// Waits for the response to request `seq`, up to `timeout` after it
    /// was sent, and reads it with `read`.
    pub fn wait_for<R>(&mut self, seq: u64, timeout: Duration, read: impl Read<R>) -> Result<R, RemoteWaitError> {
        let slot = self.in_flight.find(seq).ok_or(RemoteWaitError::NothingInFlight)?;
        let Some(f) = self.in_flight.0[slot].take() else { return Err(RemoteWaitError::NothingInFlight) };
        let deadline = f.sent + timeout;
        let result = match f.replies.recv_deadline(deadline) {
            Ok(Some(reply)) => self.answer_of(&f, reply, read),
            // No reply within the timeout, or the query ended without one
            // (no queryable took it): which, the bridge's presence tells.
            Ok(None) | Err(_) => match self.bridge_present(f.kind) {
                true => Err(RemoteWaitError::Timeout { seq, after: timeout }),
                false => Err(RemoteWaitError::BridgeGone { service: self.service.clone(), seq }),
            },
        };
        // What the answer says about the daemon's warm start for this client.
        let fk_answered = result.is_ok() && f.kind == Kind::Fk;
        self.fk_in_doubt = in_flight::fk_in_doubt_after(self.fk_in_doubt, result.is_err(), fk_answered);
        result
    }

    /// The Zenoh session (for instance to close it early).
    pub fn session(&self) -> &zenoh::Session {
        &self.session
    }
}

// `in_flight`, `submit`, `wait`, `call_in_place` and the `Calls` primitive.
client_calls!(impl[] RemoteClient, RemoteSubmitError, RemoteWaitError, RemoteCallError);
