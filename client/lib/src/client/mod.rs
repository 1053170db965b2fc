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

mod connect;
mod errors;

use std::time::{Duration, Instant};

use crate::in_flight::{self, client_calls, Fill, Flight, Read, Slots};
use iceoryx2::identifiers::UniqueServerId;
use iceoryx2::node::NodeState;
use iceoryx2::pending_response::PendingResponse;
use iceoryx2::port::client::RequestSendError;
use iceoryx2::prelude::{ipc, CallbackProgression, PortFactory};
use iceoryx2::service::Service;
use sgp_core::alloc_count::foreign;
use sgp_core::forward_dynamics::FdSolution;
use sgp_core::forward_kinematics::{FkSolution, LimbInput};
use sgp_core::{Sample, Solution};
pub use sgp_ipc::attributes::{PlatformId, Serves, Unidentified};
use sgp_ipc::service::{self, MAX_IN_FLIGHT};
use sgp_ipc::state::ClientState;
use sgp_ipc::wait::{MIN_WAIT, WAIT_SLICE};
use sgp_ipc::wire::{Kind, RequestHeader, ResponseHeader, SampleIn, SampleOut};

use crate::calls::Calls;
pub use connect::ClientOptions;
use connect::{open, Connection};
pub use errors::{CallError, ConnectError, SubmitError, WaitError};
pub use in_flight::{Answer, FkStart};

type Pending<S> = PendingResponse<S, [SampleIn], RequestHeader, [SampleOut], ResponseHeader>;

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

pub use crate::calls::SolveError;

struct InFlight<S: Service> {
    seq: u64,
    /// Samples sent.
    count: usize,
    sent: Instant,
    pending: Pending<S>,
}

impl<S: Service> Flight for InFlight<S> {
    fn seq(&self) -> u64 {
        self.seq
    }
}

/// A connection to `sgpd`, generic over iceoryx2's service type `S`: with
/// the default `ipc::Service` not `Send` (its ports are per thread); a
/// `Client<ipc_threadsafe::Service>` ([`Client::connect_as`]) is `Send`,
/// and reaches the same daemon (the same shared memory).
pub struct Client<S: Service = ipc::Service> {
    in_flight: Slots<InFlight<S>>,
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
    /// The server port of the last answer since connecting (None before the
    /// first).
    server: Option<UniqueServerId>,
    /// Answers from another server port than the answer before them.
    server_changes: u64,
}

impl<S: Service> std::fmt::Debug for Client<S> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Client")
            .field("service", &self.service)
            .field("tag", &self.tag)
            .field("next_seq", &self.next_seq)
            .field("in_flight", &self.in_flight.seqs().len())
            .finish()
    }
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
        let tag = options.tag.unwrap_or_else(in_flight::default_tag);
        Ok(Self {
            in_flight: Slots::new(),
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
            server: None,
            server_changes: 0,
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
        self.in_flight = Slots::new();
        self.fk_in_doubt = true;
        // The new node cleans up after dead ones as it is created.
        self.cleanup_due = false;
        // A new port: its first answer is from a new server, as expected.
        self.server = None;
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

    /// Answers that came from another daemon than the answer before them, on
    /// this connection: a daemon restarted behind the same service between
    /// two requests, with none of them lost (iceoryx2 takes the client's
    /// next send to the new server). The new daemon had no forward-kinematics
    /// warm start for this client, so such an fk answer started from the
    /// default guess even if the request said to go on from the previous
    /// one. Not counted across [`Client::reconnect`].
    pub fn server_changes(&self) -> u64 {
        self.server_changes
    }

    /// The iceoryx2 id of the server port that sent the last answer on this
    /// connection (None before the first, and after [`Client::reconnect`]):
    /// which daemon answered. The Zenoh bridge passes it on to its remote
    /// clients (`docs/remote.md`).
    pub fn last_server_id(&self) -> Option<u128> {
        self.server.map(|s| s.value())
    }

    /// The iceoryx2 id of this client's port: unique on the host, and a new
    /// one after [`Client::reconnect`] (the daemon keeps a warm start per port).
    pub fn port_id(&self) -> u128 {
        self.conn.port.id().value()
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

    /// The sequence numbers in flight, with when each was sent.
    pub fn in_flight_since(&self) -> Vec<(u64, Instant)> {
        self.in_flight.iter().map(|f| (f.seq, f.sent)).collect()
    }

    /// Sends one request of `n` samples (1 to [`WINDOW`]), filled in place
    /// by `fill`: it gets the header (set `kind`, `flags`, `guess`; seq,
    /// tag and the listener are the client's) and the samples (zeroed).
    /// Returns its sequence number. Allocation-free on sgp's side.
    pub fn submit_in_place(&mut self, n: usize, fill: impl Fill) -> Result<u64, SubmitError> {
        let slot = self.in_flight.room(n)?;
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
        in_flight::seal(&mut header, self.fk_in_doubt, self.header.listener_id, seq, self.tag);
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
        self.in_flight.0[slot] = Some(InFlight { seq, count: n, sent: Instant::now(), pending });
        Ok(seq)
    }

    /// Checks in-flight slot `slot` once; `read` sees the response in place.
    fn try_take<R>(&mut self, slot: usize, read: &mut Option<impl Read<R>>) -> Result<Option<R>, WaitError> {
        let Some(f) = &self.in_flight.0[slot] else { return Ok(None) };
        let received = foreign(|| f.pending.receive()).map_err(WaitError::Receive)?;
        let Some(resp) = received else { return Ok(None) };
        // The round trip, send to receive, for the daemon's live statistics.
        if let Some(state) = &self.conn.state {
            state.record_round_trip(f.sent.elapsed().as_nanos() as u64);
        }
        let server = resp.header().server_id();
        self.server_changes += self.server.is_some_and(|s| s != server) as u64;
        self.server = Some(server);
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
        let f = self.in_flight.0[slot].take();
        foreign(|| drop(f));
        // What the answer says about the daemon's warm start for this client.
        let fk_answered = matches!(result, Ok(Some(_))) && kind == Kind::Fk.code();
        self.fk_in_doubt = in_flight::fk_in_doubt_after(self.fk_in_doubt, result.is_err(), fk_answered);
        result
    }

    /// Returns a copy of the response of any finished request, or None.
    pub fn poll(&mut self) -> Result<Option<Answer>, WaitError> {
        self.poll_with(Answer::of)
    }

    /// Reads the response of any finished request in place with `read`
    /// (it sees the header, whose `seq` says which), or returns None.
    pub fn poll_with<R>(&mut self, read: impl Read<R>) -> Result<Option<R>, WaitError> {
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
    pub fn wait_for<R>(&mut self, seq: u64, timeout: Duration, read: impl Read<R>) -> Result<R, WaitError> {
        let slot = self.in_flight.find(seq).ok_or(WaitError::NothingInFlight)?;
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
        read: impl Read<R>,
        blocked: &mut bool,
    ) -> Result<R, WaitError> {
        let sent = self.in_flight.0[slot].as_ref().map_or_else(Instant::now, |f| f.sent);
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
        let f = self.in_flight.0[slot].take();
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

// `in_flight`, `submit`, `wait`, `call_in_place` (its shared-memory slot
// written and read in place: no copy, no allocation of sgp's own) and the
// `Calls` primitive.
client_calls!(impl[S: Service] Client<S>, SubmitError, WaitError, CallError);
