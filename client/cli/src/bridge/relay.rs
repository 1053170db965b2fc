//! The bridge's relay: queries in, requests to the daemon, replies out.
//!
//! - Zenoh's receiving thread does the work itself ([`Shared::serve`]): it
//!   sends the query's request to the daemon and waits up to `--inline-us`
//!   for the answer, replying from the same thread (no hand-over to another
//!   thread, which on this VM costs a wake-up of a sleeping thread per
//!   query). An answer that takes longer, and every answer of the requests
//!   pipelined behind it, is replied by the relay thread ([`run`]), which
//!   the callback wakes. Whichever thread holds the relay's lock drives
//!   every connection's completions, so several requests stay in flight.
//! - One connection ([`Client`]) to the daemon per remote client, by the
//!   client id of the query's attachment (queries without one share one
//!   connection): the daemon keeps each connection's forward-kinematics
//!   warm start, so each remote client keeps its own. At most
//!   `--max-remote-clients`; an idle one makes room, and is closed after
//!   `--idle-s` anyway. A remote client's connection is opened, and
//!   closed, outside the relay's lock (an iceoryx2 node and its ports take
//!   milliseconds, which would stall every other remote client's answers);
//!   only while no connection is up (none yet, the daemon gone, all closed)
//!   does the relay open one holding it.
//! - Up to [`MAX_IN_FLIGHT`] requests in flight per connection, the rest
//!   queued (at most [`QUEUE_DEPTH`], then `busy`).
//! - The daemon gone (a send reaches no server, or an answer is late and
//!   its node is dead): every query in flight or queued is answered
//!   `daemon_unavailable`, the connections are dropped, and the relay
//!   tries to connect again every [`RETRY`], answering `daemon_unavailable`
//!   meanwhile. A daemon that comes back serving another platform than the
//!   first one is refused (a remote client checked the first at connect).
//! - The reply carries the remote client's own seq and tag: the bridge's
//!   connection numbers its requests itself.

use std::collections::VecDeque;
use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender};
use std::sync::{Mutex, MutexGuard, PoisonError};
use std::time::{Duration, Instant};

use iceoryx2::prelude::ipc_threadsafe;
use sgp_client::client::{ClientOptions, ConnectError, SubmitError, WaitError};
use sgp_client::remote::protocol::{self, BridgeError, BridgeErrorCode};
use sgp_ipc::attributes::{Serves, Unidentified};
use sgp_ipc::service::MAX_IN_FLIGHT;
use sgp_ipc::wait::{WaitMode, WaitPolicy, WAIT_SLICE};
use sgp_ipc::wire::{Kind, ResponseHeader, SampleOut};
use sgp_ipc::wire_bytes::{encode_response, RequestFrame};
use zenoh::query::Query;
use zenoh::Wait;

use super::BridgeConfig;

/// The relay's connection to the daemon: iceoryx2's thread-safe service
/// type, whose ports are `Send` (Zenoh's callbacks and the relay thread take
/// turns at the relay, behind its mutex) and whose shared memory is the
/// same as the daemon's `ipc::Service`.
type Client = sgp_client::client::Client<ipc_threadsafe::Service>;

/// Requests queued per remote client behind its [`MAX_IN_FLIGHT`].
pub const QUEUE_DEPTH: usize = 64;
/// How often the relay tries to reach a daemon while it has none.
pub const RETRY: Duration = Duration::from_millis(50);

/// What a query asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Target {
    /// A request of this kind.
    Kind(Kind),
    /// The platform description.
    Platform,
}

/// A query, as Zenoh's callback gives it to the relay.
#[derive(Debug)]
pub struct Incoming {
    /// Its key's meaning.
    pub target: Target,
    /// The query (answered, then dropped, by the relay).
    pub query: Query,
}

type ClientId = Option<[u8; protocol::CLIENT_ID_LEN]>;

/// The relay's number for a query it took (unique in the bridge's life).
type Ticket = u64;

/// A request of a remote client that has no connection yet: [`Shared::serve`]
/// drops `closed`, opens a connection outside the lock, and [`Relay::adopt`]
/// queues the request on it.
#[derive(Debug)]
struct Newcomer {
    id: ClientId,
    query: Query,
    frame: RequestFrame,
    /// The idle connection closed to make room for this one (dropped
    /// before the new one is opened: the daemon counts both against its
    /// `--max-clients`).
    closed: Option<Box<Client>>,
}

/// A place for a new connection ([`Relay::make_room`]).
enum Room {
    /// Fewer connections than `--max-remote-clients`.
    Free,
    /// An idle connection was taken out for it (the caller drops it
    /// outside the lock; boxed, a `Client` is large).
    Made(Box<Client>),
    /// Every connection has requests in flight.
    Full,
}

/// What [`Relay::take`] did with a query.
#[derive(Debug)]
enum Taken {
    /// Replied at once (the platform, an error): nothing waits.
    Replied,
    /// Queued on its remote client's connection.
    Queued(ClientId, Ticket),
    /// Its remote client needs a connection first; its place among
    /// `--max-remote-clients` is taken (boxed: a query and a window's
    /// samples; made once per remote client).
    Connect(Box<Newcomer>),
}

#[derive(Debug)]
struct Job {
    ticket: Ticket,
    query: Query,
    frame: RequestFrame,
}

#[derive(Debug)]
struct Pending {
    ticket: Ticket,
    /// The connection's seq.
    seq: u64,
    /// The remote client's seq and tag.
    remote: (u64, u64),
    query: Query,
}

/// One remote client's connection to the daemon.
#[derive(Debug)]
struct Conn {
    id: ClientId,
    client: Client,
    last_used: Instant,
    pending: Vec<Pending>,
    queue: VecDeque<Job>,
}

impl Conn {
    fn new(id: ClientId, client: Client) -> Self {
        Self { id, client, last_used: Instant::now(), pending: Vec::new(), queue: VecDeque::new() }
    }

    fn idle(&self) -> bool {
        self.pending.is_empty() && self.queue.is_empty()
    }
}

/// What the relay counts (its summary at exit).
#[derive(Debug, Default, Clone, Copy)]
struct Counts {
    answered: u64,
    /// Of `answered`: by the callback that took the query, within `--inline-us`.
    inline: u64,
    daemon_unavailable: u64,
    malformed: u64,
    busy: u64,
    platform: u64,
    reconnects: u64,
}

/// The relay's state.
#[derive(Debug)]
pub struct Relay {
    service: String,
    timeout: Duration,
    max_conns: usize,
    idle: Duration,
    /// What the first daemon served: required of every later one.
    identity: Option<Serves>,
    /// The connections while a daemon is up (empty, with `down` set, while not).
    conns: Vec<Conn>,
    /// Connections being opened outside the lock (places taken among
    /// `--max-remote-clients`, not yet in `conns`).
    connecting: usize,
    /// Why there is no daemon (None: connected).
    down: Option<String>,
    next_attempt: Instant,
    counts: Counts,
    out: Vec<u8>,
    next_ticket: Ticket,
}

fn reply_error(query: Query, code: BridgeErrorCode, message: &str) {
    let _ = query.reply_err(BridgeError::new(code, message).to_json()).wait();
}

/// Encodes the response `h` + `answers` into `out` with the remote
/// client's seq and tag, if a query waits for it; returns its index in `pending`.
fn encode_for(pending: &[Pending], out: &mut Vec<u8>, h: &ResponseHeader, answers: &[SampleOut]) -> Option<usize> {
    let at = pending.iter().position(|p| p.seq == h.seq)?;
    let mut header = *h;
    (header.seq, header.tag) = pending[at].remote;
    out.clear();
    encode_response(&header, answers, out);
    Some(at)
}

/// The attachment of an answer that came through connection `client`
/// (`protocol::SESSION_LEN`): the daemon's server port that answered (its
/// last answer's) and the connection's own port.
fn session_of(client: &Client) -> Vec<u8> {
    protocol::session_bytes(client.last_server_id().unwrap_or(0), client.port_id()).to_vec()
}

fn attachment_id(query: &Query) -> ClientId {
    let bytes = query.attachment()?.to_bytes();
    <[u8; protocol::CLIENT_ID_LEN]>::try_from(bytes.as_ref()).ok()
}

impl Relay {
    /// A relay for `config` (it connects on its first query or retry).
    pub fn new(config: &BridgeConfig) -> Self {
        Self {
            service: config.service.clone(),
            timeout: config.daemon_timeout,
            max_conns: config.max_remote_clients,
            idle: config.idle,
            identity: None,
            conns: Vec::new(),
            connecting: 0,
            down: Some("not connected yet".into()),
            next_attempt: Instant::now(),
            counts: Counts::default(),
            out: Vec::with_capacity(48 + 64 * 336),
            next_ticket: 0,
        }
    }

    /// Whether a request waits for the daemon's answer.
    fn busy(&self) -> bool {
        self.conns.iter().any(|c| !c.pending.is_empty())
    }

    /// Whether the query of `ticket` (from remote client `id`) is not answered yet.
    fn waits_for(&self, id: ClientId, ticket: Ticket) -> bool {
        self.conns
            .iter()
            .find(|c| c.id == id)
            .is_some_and(|c| c.pending.iter().any(|p| p.ticket == ticket) || c.queue.iter().any(|j| j.ticket == ticket))
    }

    /// The counts, as one line.
    pub fn summary(&self) -> String {
        let c = self.counts;
        format!(
            "answered {} requests ({} while the receiving thread waited, --inline-us); replied daemon_unavailable {}, malformed {}, busy {}; platform queries {}; reconnects {}",
            c.answered, c.inline, c.daemon_unavailable, c.malformed, c.busy, c.platform, c.reconnects
        )
    }

    /// The service and the options of a new connection to the daemon.
    fn connect_options(&self) -> (String, ClientOptions) {
        let options = ClientOptions {
            // The relay looks for answers itself (it never waits in the client).
            wait: WaitPolicy::from(WaitMode::Spin),
            connect_timeout: Duration::ZERO,
            require_platform: self.identity.as_ref().and_then(Serves::platform).cloned(),
            ..ClientOptions::default()
        };
        (self.service.clone(), options)
    }

    /// One connection to the daemon, opened while holding the relay (only
    /// while there is no daemon: nobody's answers wait then).
    fn open(&mut self) -> Result<Client, String> {
        let (service, options) = self.connect_options();
        self.check(Client::connect_as(&service, options))
    }

    /// A connection made by [`Self::connect_options`], checked against what
    /// the first daemon served (the first one also learns it).
    fn check(&mut self, opened: Result<Client, ConnectError>) -> Result<Client, String> {
        match opened {
            Ok(c) => {
                let serves: Result<Serves, &Unidentified> = c.serves().cloned();
                match (&self.identity, serves) {
                    (None, Ok(s)) => {
                        eprintln!("sgp bridge: the daemon on `{}` serves {s}", self.service);
                        self.identity = Some(s);
                    }
                    (Some(Serves::Echo), Ok(Serves::Physics(p))) => {
                        return Err(format!(
                            "the daemon on `{}` now serves {p}, not echo as when this bridge started; restart the bridge",
                            self.service
                        ))
                    }
                    (None, Err(why)) => return Err(format!("the daemon on `{}` says nothing usable: {why}", self.service)),
                    _ => {}
                }
                Ok(c)
            }
            Err(ConnectError::PlatformMismatch { served, required, .. }) => Err(format!(
                "the daemon on `{}` now serves {served}, not {required} as when this bridge started; restart the bridge",
                self.service
            )),
            Err(e) => Err(e.to_string()),
        }
    }

    /// Tries to reach the daemon, at most every [`RETRY`].
    fn try_up(&mut self) {
        if self.down.is_none() || Instant::now() < self.next_attempt {
            return;
        }
        self.next_attempt = Instant::now() + RETRY;
        match self.open() {
            Ok(client) => {
                if self.counts.answered > 0 || self.counts.daemon_unavailable > 0 {
                    self.counts.reconnects += 1;
                    eprintln!("sgp bridge: connected to the daemon on `{}` again", self.service);
                }
                self.down = None;
                self.conns.push(Conn::new(None, client));
            }
            Err(why) => self.down = Some(why),
        }
    }

    /// The daemon is gone: answer everything, drop every connection.
    fn fail_all(&mut self, why: String) {
        eprintln!("sgp bridge: {why}");
        for c in self.conns.drain(..) {
            for p in c.pending {
                reply_error(p.query, BridgeErrorCode::DaemonUnavailable, &why);
                self.counts.daemon_unavailable += 1;
            }
            for j in c.queue {
                reply_error(j.query, BridgeErrorCode::DaemonUnavailable, &why);
                self.counts.daemon_unavailable += 1;
            }
        }
        self.down = Some(why);
        self.next_attempt = Instant::now();
    }

    /// Takes a query: answers it at once (the platform, an error), queues
    /// its request and sends what the connection has room for, or asks for
    /// a connection for a remote client that has none.
    fn take(&mut self, incoming: Incoming) -> Taken {
        let Incoming { target, query } = incoming;
        self.try_up();
        let kind = match target {
            Target::Platform => {
                self.counts.platform += 1;
                self.look_at_daemon();
                match (&self.down, &self.identity) {
                    (None, Some(serves)) => {
                        let _ = query.reply(query.key_expr().clone(), protocol::describe(serves)).wait();
                    }
                    (down, _) => {
                        reply_error(query, BridgeErrorCode::DaemonUnavailable, down.as_deref().unwrap_or("no daemon"))
                    }
                }
                return Taken::Replied;
            }
            Target::Kind(k) => k,
        };
        let frame = match query.payload().map(|p| RequestFrame::decode(&p.to_bytes())) {
            None => {
                self.counts.malformed += 1;
                reply_error(query, BridgeErrorCode::Malformed, "the query has no payload (a request message)");
                return Taken::Replied;
            }
            Some(Err(e)) => {
                self.counts.malformed += 1;
                reply_error(query, BridgeErrorCode::Malformed, &format!("not a request message: {e}"));
                return Taken::Replied;
            }
            Some(Ok(f)) => f,
        };
        if frame.header.kind != kind.code() {
            self.counts.malformed += 1;
            let msg = format!(
                "the header's kind {} arrived on the key of `{}` ({})",
                frame.header.kind,
                kind.name(),
                kind.code()
            );
            reply_error(query, BridgeErrorCode::Malformed, &msg);
            return Taken::Replied;
        }
        if let Some(why) = &self.down {
            self.counts.daemon_unavailable += 1;
            let why = why.clone();
            reply_error(query, BridgeErrorCode::DaemonUnavailable, &why);
            return Taken::Replied;
        }
        let id = attachment_id(&query);
        match self.conns.iter().position(|c| c.id == id) {
            Some(k) => match self.enqueue(k, query, frame) {
                Some((id, ticket)) => Taken::Queued(id, ticket),
                None => Taken::Replied,
            },
            None => match self.make_room() {
                Room::Free => self.connect(Newcomer { id, query, frame, closed: None }),
                Room::Made(closed) => self.connect(Newcomer { id, query, frame, closed: Some(closed) }),
                Room::Full => {
                    self.reply_full(query);
                    Taken::Replied
                }
            },
        }
    }

    /// A remote client connecting is told the truth: is the daemon alive
    /// now (a look at its node, not on the request path)?
    fn look_at_daemon(&mut self) {
        if self.down.is_some() {
            return;
        }
        let gone = if self.conns.is_empty() && self.connecting < self.max_conns {
            // Every connection was closed (idle, or to make room): a new
            // one looks. (With places being opened, those connects will tell.)
            match self.open() {
                Ok(client) => {
                    self.conns.push(Conn::new(None, client));
                    return;
                }
                Err(why) => why,
            }
        } else if self.conns.first().is_some_and(|c| !c.client.daemon_alive()) {
            format!("the daemon serving `{}` is gone", self.service)
        } else {
            return;
        };
        self.fail_all(gone);
        self.try_up();
    }

    /// Takes a place for `newcomer`'s connection, which [`Shared::serve`] opens.
    fn connect(&mut self, newcomer: Newcomer) -> Taken {
        self.connecting += 1;
        Taken::Connect(Box::new(newcomer))
    }

    /// A place for a new connection among `--max-remote-clients`: a free
    /// one, or the least recently used idle connection's, taken out.
    fn make_room(&mut self) -> Room {
        if self.conns.len() + self.connecting < self.max_conns {
            return Room::Free;
        }
        let lru = (0..self.conns.len()).filter(|&k| self.conns[k].idle()).min_by_key(|&k| self.conns[k].last_used);
        match lru {
            Some(k) => Room::Made(Box::new(self.conns.swap_remove(k).client)),
            None => Room::Full,
        }
    }

    fn reply_full(&mut self, query: Query) {
        self.counts.busy += 1;
        let msg = format!("{} remote clients are busy (--max-remote-clients)", self.max_conns);
        reply_error(query, BridgeErrorCode::Busy, &msg);
    }

    /// Queues a request on connection `k` and sends what it has room for;
    /// returns its remote client and ticket (None: replied `busy`).
    fn enqueue(&mut self, k: usize, query: Query, frame: RequestFrame) -> Option<(ClientId, Ticket)> {
        let conn = &mut self.conns[k];
        conn.last_used = Instant::now();
        if conn.queue.len() >= QUEUE_DEPTH {
            self.counts.busy += 1;
            let msg = format!("this client has {MAX_IN_FLIGHT} requests in flight and {QUEUE_DEPTH} queued");
            reply_error(query, BridgeErrorCode::Busy, &msg);
            return None;
        }
        let ticket = self.next_ticket;
        self.next_ticket += 1;
        conn.queue.push_back(Job { ticket, query, frame });
        let id = conn.id;
        self.pump(k);
        Some((id, ticket))
    }

    /// The connection [`Shared::serve`] opened for `newcomer`, outside the
    /// lock: queues its request on it, or on the connection another query
    /// of the same remote client opened meanwhile. Returns its remote client
    /// and ticket as [`Self::enqueue`] (None: replied), and a connection the
    /// caller drops once it has let go of the lock (the one not needed, or
    /// an idle one closed to make room).
    fn adopt(
        &mut self,
        newcomer: Box<Newcomer>,
        opened: Result<Client, ConnectError>,
    ) -> (Option<(ClientId, Ticket)>, Option<Box<Client>>) {
        let Newcomer { id, query, frame, closed } = *newcomer;
        debug_assert!(closed.is_none(), "dropped before connecting");
        self.connecting -= 1;
        if let Some(why) = self.down.clone() {
            self.counts.daemon_unavailable += 1;
            reply_error(query, BridgeErrorCode::DaemonUnavailable, &why);
            return (None, opened.ok().map(Box::new));
        }
        if let Some(k) = self.conns.iter().position(|c| c.id == id) {
            return (self.enqueue(k, query, frame), opened.ok().map(Box::new));
        }
        if let Err(ConnectError::TooManyClients { .. }) = opened {
            // Local clients hold the daemon's other places: this remote
            // client waits, the others are served on.
            self.counts.busy += 1;
            let msg = "the daemon serves its maximum number of clients (sgpd --max-clients)";
            reply_error(query, BridgeErrorCode::Busy, msg);
            return (None, None);
        }
        let client = match self.check(opened) {
            Ok(client) => client,
            Err(why) => {
                self.fail_all(why.clone());
                self.counts.daemon_unavailable += 1;
                reply_error(query, BridgeErrorCode::DaemonUnavailable, &why);
                return (None, None);
            }
        };
        // The place taken in `take` is still there, except after a
        // reconnection meanwhile (its first connection took one).
        let closed = match self.make_room() {
            Room::Free => None,
            Room::Made(closed) => Some(closed),
            Room::Full => {
                self.reply_full(query);
                return (None, Some(Box::new(client)));
            }
        };
        self.conns.push(Conn::new(id, client));
        let k = self.conns.len() - 1;
        (self.enqueue(k, query, frame), closed)
    }

    /// Sends connection `k`'s queued requests while it has room in flight.
    fn pump(&mut self, k: usize) {
        while self.conns[k].pending.len() < MAX_IN_FLIGHT {
            let conn = &mut self.conns[k];
            let Some(job) = conn.queue.pop_front() else { return };
            let f = &job.frame;
            let sent = conn.client.submit_in_place(f.samples().len(), |h, s| {
                h.kind = f.header.kind;
                h.flags = f.header.flags;
                h.guess = f.header.guess;
                s.copy_from_slice(f.samples());
            });
            match sent {
                Ok(seq) => {
                    let remote = (job.frame.header.seq, job.frame.header.tag);
                    conn.pending.push(Pending { ticket: job.ticket, seq, remote, query: job.query });
                }
                Err(SubmitError::DaemonGone { .. }) => {
                    conn.queue.push_front(job);
                    let why = format!("the daemon serving `{}` is gone", self.service);
                    return self.fail_all(why);
                }
                Err(e) => {
                    self.counts.busy += 1;
                    reply_error(job.query, BridgeErrorCode::Busy, &format!("cannot send to the daemon: {e}"));
                }
            }
        }
    }

    /// Replies to every answered request, and gives up on late ones;
    /// `mine` is the ticket of the calling callback's own query (counted
    /// apart when answered here). Returns whether anything was answered.
    fn poll(&mut self, mine: Option<Ticket>) -> bool {
        let mut progress = false;
        let mut gone = None;
        for k in 0..self.conns.len() {
            loop {
                let conn = &mut self.conns[k];
                let out = &mut self.out;
                match conn.client.poll_with(|h, answers| encode_for(&conn.pending, out, h, answers)) {
                    Ok(Some(Some(at))) => {
                        let p = conn.pending.swap_remove(at);
                        let session = session_of(&conn.client);
                        let _ =
                            p.query.reply(p.query.key_expr().clone(), self.out.as_slice()).attachment(session).wait();
                        self.counts.answered += 1;
                        self.counts.inline += u64::from(mine == Some(p.ticket));
                        progress = true;
                    }
                    // An answer to a request no query waits for (none expected).
                    Ok(Some(None)) => {}
                    Ok(None) => break,
                    Err(e) => {
                        eprintln!("sgp bridge: a response could not be used: {e}");
                        break;
                    }
                }
            }
            if progress {
                self.pump(k);
                if self.down.is_some() {
                    return true;
                }
            }
            // Late answers: the daemon is dead, or alive and not answering.
            let conn = &mut self.conns[k];
            let now = Instant::now();
            for (seq, sent) in conn.client.in_flight_since() {
                if now.duration_since(sent) < self.timeout {
                    continue;
                }
                let out = &mut self.out;
                match conn.client.wait_for(seq, self.timeout, |h, answers| encode_for(&conn.pending, out, h, answers)) {
                    Ok(Some(at)) => {
                        let p = conn.pending.swap_remove(at);
                        let session = session_of(&conn.client);
                        let _ =
                            p.query.reply(p.query.key_expr().clone(), self.out.as_slice()).attachment(session).wait();
                        self.counts.answered += 1;
                        progress = true;
                    }
                    Ok(None) => {}
                    Err(WaitError::DaemonGone { .. }) => {
                        gone = Some(format!("the daemon serving `{}` is gone", self.service));
                    }
                    Err(e) => {
                        if let Some(at) = conn.pending.iter().position(|p| p.seq == seq) {
                            let p = conn.pending.swap_remove(at);
                            let msg = format!("the daemon did not answer: {e}");
                            reply_error(p.query, BridgeErrorCode::DaemonUnavailable, &msg);
                            self.counts.daemon_unavailable += 1;
                        }
                    }
                }
            }
            // Requests the connection dropped without an answer.
            let live = conn.client.in_flight();
            let mut i = 0;
            while i < conn.pending.len() {
                if live.contains(&conn.pending[i].seq) {
                    i += 1;
                } else {
                    let p = conn.pending.swap_remove(i);
                    reply_error(p.query, BridgeErrorCode::DaemonUnavailable, "the daemon's answer was lost");
                    self.counts.daemon_unavailable += 1;
                }
            }
            if gone.is_some() {
                break;
            }
        }
        if let Some(why) = gone {
            self.fail_all(why);
            return true;
        }
        progress
    }

    /// Reconnects when down; takes out the connections idle for
    /// `--idle-s`, which the caller drops once it has let go of the lock.
    fn housekeeping(&mut self) -> Vec<Conn> {
        if self.down.is_some() {
            self.try_up();
            return Vec::new();
        }
        let idle = self.idle;
        self.conns.extract_if(.., |c| c.idle() && c.id.is_some() && c.last_used.elapsed() >= idle).collect()
    }
}

/// The relay, shared by Zenoh's callbacks and the relay thread.
#[derive(Debug)]
pub struct Shared {
    relay: Mutex<Relay>,
    /// How long a callback waits for its own answer before it leaves the
    /// query to the relay thread.
    inline: Duration,
    /// Wakes the relay thread: a callback left a request in flight.
    wake: SyncSender<()>,
}

impl Shared {
    /// The relay of `config`, and the receiver the relay thread ([`run`]) waits on.
    pub fn new(config: &BridgeConfig) -> (Self, Receiver<()>) {
        let (wake, woken) = std::sync::mpsc::sync_channel(1);
        let shared = Self { relay: Mutex::new(Relay::new(config)), inline: config.inline, wake };
        (shared, woken)
    }

    fn lock(&self) -> MutexGuard<'_, Relay> {
        // A panic while holding the lock leaves the relay usable: its
        // state is consistent between any two of its calls.
        self.relay.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// Zenoh's callback: takes the query, and looks for its answer until
    /// `--inline-us` have passed, replying it, and every other answer that
    /// has arrived, itself; then leaves what is still in flight to the relay
    /// thread. It never blocks holding the relay (a block on the daemon's
    /// notify would stall every other remote client's callback): between
    /// two looks it yields the CPU, which a woken daemon may be waiting for.
    /// A remote client's first query opens its daemon connection outside
    /// the lock, so that the other remote clients' answers keep flowing.
    pub fn serve(&self, incoming: Incoming) {
        let mut relay = self.lock();
        let (id, ticket) = match relay.take(incoming) {
            Taken::Replied => return,
            Taken::Queued(id, ticket) => (id, ticket),
            Taken::Connect(mut newcomer) => {
                let (service, options) = relay.connect_options();
                drop(relay);
                drop(newcomer.closed.take());
                let opened = Client::connect_as(&service, options);
                relay = self.lock();
                let (queued, spare) = relay.adopt(newcomer, opened);
                if spare.is_some() {
                    drop(relay);
                    drop(spare);
                    relay = self.lock();
                }
                let Some(queued) = queued else { return };
                queued
            }
        };
        let deadline = Instant::now() + self.inline;
        while Instant::now() < deadline {
            relay.poll(Some(ticket));
            if !relay.waits_for(id, ticket) {
                return;
            }
            // Let the daemon (woken onto this CPU, perhaps), another
            // callback or the relay thread in between two looks.
            drop(relay);
            std::thread::yield_now();
            relay = self.lock();
        }
        drop(relay);
        // Full: the relay thread has a wake-up coming already.
        let _ = self.wake.try_send(());
    }

    /// The counts, as one line.
    pub fn summary(&self) -> String {
        self.lock().summary()
    }
}

/// The relay thread, until SIGINT or SIGTERM (or until Zenoh's side is
/// gone): answers what the callbacks left in flight, reconnects to a daemon
/// that went away, closes idle connections. Between hand-overs it waits by
/// `wait` (`--wait`, `--spin-us`).
pub fn run(shared: &Shared, woken: &Receiver<()>, wait: WaitPolicy) {
    let mut last_activity = Instant::now();
    let mut last_housekeeping = Instant::now();
    while !sgp_ipc::signals::stop_requested() {
        let busy = {
            let mut relay = shared.lock();
            if relay.busy() && relay.poll(None) {
                last_activity = Instant::now();
            }
            let closed = if last_housekeeping.elapsed() >= WAIT_SLICE {
                last_housekeeping = Instant::now();
                relay.housekeeping()
            } else {
                Vec::new()
            };
            let busy = relay.busy();
            drop(relay);
            if !closed.is_empty() {
                eprintln!("sgp bridge: closed {} remote clients' connections, idle for --idle-s", closed.len());
            }
            drop(closed);
            busy
        };
        if busy {
            std::hint::spin_loop();
            continue;
        }
        if wait.blocks_after(last_activity.elapsed()) {
            match woken.recv_timeout(WAIT_SLICE) {
                Ok(()) => last_activity = Instant::now(),
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => break,
            }
        } else {
            if woken.try_recv().is_ok() {
                last_activity = Instant::now();
            }
            std::hint::spin_loop();
        }
    }
}
