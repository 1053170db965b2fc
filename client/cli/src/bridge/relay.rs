//! The bridge's relay: queries in, requests to the daemon, replies out, on
//! one thread (iceoryx2's ports are per thread).
//!
//! - One connection ([`Client`]) to the daemon per remote client, by the
//!   client id of the query's attachment (queries without one share one
//!   connection): the daemon keeps each connection's forward-kinematics
//!   warm start, so each remote client keeps its own. At most
//!   `--max-remote-clients`; an idle one makes room, and is closed after
//!   `--idle-s` anyway.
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
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};

use sgp_client::client::{Client, ClientOptions, ConnectError, SubmitError, WaitError};
use sgp_client::remote::protocol::{self, BridgeError, BridgeErrorCode};
use sgp_ipc::attributes::{Serves, Unidentified};
use sgp_ipc::service::MAX_IN_FLIGHT;
use sgp_ipc::wait::{WaitMode, WaitPolicy, WAIT_SLICE};
use sgp_ipc::wire::{Kind, ResponseHeader, SampleOut};
use sgp_ipc::wire_bytes::{encode_response, RequestFrame};
use zenoh::query::Query;
use zenoh::Wait;

use super::BridgeConfig;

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

/// A query, handed from Zenoh's callback to the relay.
#[derive(Debug)]
pub struct Incoming {
    /// Its key's meaning.
    pub target: Target,
    /// The query (answered, then dropped, by the relay).
    pub query: Query,
}

type ClientId = Option<[u8; protocol::CLIENT_ID_LEN]>;

#[derive(Debug)]
struct Job {
    query: Query,
    frame: RequestFrame,
}

#[derive(Debug)]
struct Pending {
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
    fn idle(&self) -> bool {
        self.pending.is_empty() && self.queue.is_empty()
    }
}

/// What the relay counts (its summary at exit).
#[derive(Debug, Default, Clone, Copy)]
struct Counts {
    answered: u64,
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
    wait: WaitPolicy,
    /// What the first daemon served: required of every later one.
    identity: Option<Serves>,
    /// The connections while a daemon is up (empty, with `down` set, while not).
    conns: Vec<Conn>,
    /// Why there is no daemon (None: connected).
    down: Option<String>,
    next_attempt: Instant,
    counts: Counts,
    out: Vec<u8>,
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
            wait: config.wait,
            identity: None,
            conns: Vec::new(),
            down: Some("not connected yet".into()),
            next_attempt: Instant::now(),
            counts: Counts::default(),
            out: Vec::with_capacity(48 + 64 * 336),
        }
    }

    /// Relays until SIGINT or SIGTERM (or until Zenoh's side is gone).
    pub fn run(&mut self, rx: &Receiver<Incoming>) {
        let mut last_activity = Instant::now();
        let mut last_housekeeping = Instant::now();
        while !sgp_ipc::signals::stop_requested() {
            let busy = self.conns.iter().any(|c| !c.pending.is_empty());
            let incoming = if busy || !self.wait.blocks_after(last_activity.elapsed()) {
                rx.try_recv().ok()
            } else {
                match rx.recv_timeout(WAIT_SLICE) {
                    Ok(i) => Some(i),
                    Err(RecvTimeoutError::Timeout) => None,
                    Err(RecvTimeoutError::Disconnected) => break,
                }
            };
            if let Some(i) = incoming {
                last_activity = Instant::now();
                self.take(i);
            }
            if busy && self.poll() {
                last_activity = Instant::now();
            }
            if last_housekeeping.elapsed() >= WAIT_SLICE {
                last_housekeeping = Instant::now();
                self.housekeeping();
            }
            if busy && self.wait.mode == WaitMode::Spin {
                std::hint::spin_loop();
            }
        }
    }

    /// The counts, as one line.
    pub fn summary(&self) -> String {
        let c = self.counts;
        format!(
            "answered {} requests; replied daemon_unavailable {}, malformed {}, busy {}; platform queries {}; reconnects {}",
            c.answered, c.daemon_unavailable, c.malformed, c.busy, c.platform, c.reconnects
        )
    }

    /// One connection to the daemon (the first also learns what it serves).
    fn open(&mut self) -> Result<Client, String> {
        let options = ClientOptions {
            wait: WaitPolicy::from(WaitMode::Spin),
            connect_timeout: Duration::ZERO,
            require_platform: self.identity.as_ref().and_then(Serves::platform).cloned(),
            ..ClientOptions::default()
        };
        match Client::connect(&self.service, options) {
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
                self.conns.push(Conn {
                    id: None,
                    client,
                    last_used: Instant::now(),
                    pending: Vec::new(),
                    queue: VecDeque::new(),
                });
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

    fn take(&mut self, incoming: Incoming) {
        let Incoming { target, query } = incoming;
        self.try_up();
        let kind = match target {
            Target::Platform => {
                self.counts.platform += 1;
                // A remote client connecting is told the truth: is the
                // daemon alive now (a look at its node, not on the request path)?
                if self.down.is_none() && !self.conns.first().is_some_and(|c| c.client.daemon_alive()) {
                    self.fail_all(format!("the daemon serving `{}` is gone", self.service));
                    self.try_up();
                }
                match (&self.down, &self.identity) {
                    (None, Some(serves)) => {
                        let _ = query.reply(query.key_expr().clone(), protocol::describe(serves)).wait();
                    }
                    (down, _) => {
                        reply_error(query, BridgeErrorCode::DaemonUnavailable, down.as_deref().unwrap_or("no daemon"))
                    }
                }
                return;
            }
            Target::Kind(k) => k,
        };
        let frame = match query.payload().map(|p| RequestFrame::decode(&p.to_bytes())) {
            None => {
                self.counts.malformed += 1;
                return reply_error(query, BridgeErrorCode::Malformed, "the query has no payload (a request message)");
            }
            Some(Err(e)) => {
                self.counts.malformed += 1;
                return reply_error(query, BridgeErrorCode::Malformed, &format!("not a request message: {e}"));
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
            return reply_error(query, BridgeErrorCode::Malformed, &msg);
        }
        if let Some(why) = &self.down {
            self.counts.daemon_unavailable += 1;
            let why = why.clone();
            return reply_error(query, BridgeErrorCode::DaemonUnavailable, &why);
        }
        let id = attachment_id(&query);
        let Some(k) = self.conn_for(id) else {
            if let Some(why) = self.down.clone() {
                self.counts.daemon_unavailable += 1;
                return reply_error(query, BridgeErrorCode::DaemonUnavailable, &why);
            }
            self.counts.busy += 1;
            let msg = format!("{} remote clients are busy (--max-remote-clients)", self.max_conns);
            return reply_error(query, BridgeErrorCode::Busy, &msg);
        };
        let conn = &mut self.conns[k];
        conn.last_used = Instant::now();
        if conn.queue.len() >= QUEUE_DEPTH {
            self.counts.busy += 1;
            let msg = format!("this client has {MAX_IN_FLIGHT} requests in flight and {QUEUE_DEPTH} queued");
            return reply_error(query, BridgeErrorCode::Busy, &msg);
        }
        conn.queue.push_back(Job { query, frame });
        self.pump(k);
    }

    /// The connection of remote client `id` (made when it has none yet).
    fn conn_for(&mut self, id: ClientId) -> Option<usize> {
        if let Some(k) = self.conns.iter().position(|c| c.id == id) {
            return Some(k);
        }
        if self.conns.len() >= self.max_conns {
            // The least recently used idle connection makes room.
            let k = (0..self.conns.len()).filter(|&k| self.conns[k].idle()).min_by_key(|&k| self.conns[k].last_used)?;
            self.conns.swap_remove(k);
        }
        match self.open() {
            Ok(client) => {
                self.conns.push(Conn {
                    id,
                    client,
                    last_used: Instant::now(),
                    pending: Vec::new(),
                    queue: VecDeque::new(),
                });
                Some(self.conns.len() - 1)
            }
            Err(why) => {
                self.fail_all(why);
                None
            }
        }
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
                    conn.pending.push(Pending { seq, remote, query: job.query });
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

    /// Replies to every answered request, and gives up on late ones.
    /// Returns whether anything was answered.
    fn poll(&mut self) -> bool {
        let mut progress = false;
        let mut gone = None;
        for k in 0..self.conns.len() {
            loop {
                let conn = &mut self.conns[k];
                let out = &mut self.out;
                match conn.client.poll_with(|h, answers| encode_for(&conn.pending, out, h, answers)) {
                    Ok(Some(Some(at))) => {
                        let p = conn.pending.swap_remove(at);
                        let _ = p.query.reply(p.query.key_expr().clone(), self.out.as_slice()).wait();
                        self.counts.answered += 1;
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
                        let _ = p.query.reply(p.query.key_expr().clone(), self.out.as_slice()).wait();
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

    /// Reconnects when down, closes idle connections.
    fn housekeeping(&mut self) {
        if self.down.is_some() {
            self.try_up();
            return;
        }
        let idle = self.idle;
        self.conns.retain(|c| !(c.idle() && c.id.is_some() && c.last_used.elapsed() >= idle));
    }
}
