//! `sgp_client`: a connection to `sgpd`, over `sgp_client::client::Client`
//! (the Rust client: the same protocol code, the same timeouts, the same
//! detection of a daemon gone).

use std::ffi::c_char;
use std::time::Duration;

use ::sgp_client::client::{Client, ClientOptions, ConnectError, SubmitError, WaitError};
use sgp_core::identity::PlatformHash;
use sgp_ipc::attributes::PlatformId;
use sgp_ipc::wait::{WaitMode, WaitPolicy, MAX_SPIN_US};
use sgp_ipc::wire::{ResponseHeader, SampleIn, SampleOut, DEFAULT_SERVICE};

use crate::error::{
    borrow, borrow_mut, c_str_or, construct, fail, guard, put, sgp_result, slice_mut, Failure, Outcome,
};
use crate::types::{sgp_request, sgp_wait_mode, SGP_HASH_LEN, SGP_MAX_IN_FLIGHT};
use crate::workspace::{answers, Request};

/// How `sgp_client_connect` connects and how the client waits. Fill it
/// with `sgp_client_options_default`, then change what you need.
#[allow(non_camel_case_types)]
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct sgp_client_options {
    /// `sgp_wait_mode` code (default `SGP_WAIT_HYBRID`).
    pub wait: u32,
    /// `SGP_WAIT_HYBRID`: spin this long after sending before blocking (us, default 50).
    pub spin_us: u32,
    /// Connect (and reconnect) wait this long for a daemon to appear (ns, default 2 s).
    pub connect_timeout_ns: u64,
    /// The tag every request carries (echoed in the answers); 0: the
    /// default (the process id in the upper 32 bits, a counter below).
    pub tag: u64,
    /// Connect only to a daemon that serves the platform whose content
    /// hash is `platform_hash` (`sgp_model_hash`): another platform is
    /// `SGP_PLATFORM_MISMATCH`, a daemon that names none
    /// `SGP_PLATFORM_UNKNOWN`, at connect and at every reconnect.
    pub require_platform: bool,
    /// The hash required when `require_platform`.
    pub platform_hash: [u8; SGP_HASH_LEN],
}

/// A connection to the daemon. Opaque; made by `sgp_client_connect`, freed
/// by `sgp_client_free`. It belongs to the thread that connected it
/// (iceoryx2's ports are per thread): any call on another thread returns
/// `SGP_WRONG_THREAD` and does nothing.
#[allow(non_camel_case_types)]
#[derive(Debug)]
pub struct sgp_client {
    client: Client,
    thread: libc::pthread_t,
    /// (seq, samples) of the requests in flight (seq 0: free), to check an
    /// output buffer before an answer is taken.
    in_flight: [(u64, usize); SGP_MAX_IN_FLIGHT],
}

/// The defaults of `sgp_client_connect`'s options into `*options`.
///
/// # Safety
/// `options`: NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn sgp_client_options_default(options: *mut sgp_client_options) -> sgp_result {
    guard(|| {
        let d = ClientOptions::default();
        let o = sgp_client_options {
            wait: sgp_wait_mode::SGP_WAIT_HYBRID as u32,
            spin_us: d.wait.spin.as_micros() as u32,
            connect_timeout_ns: d.connect_timeout.as_nanos() as u64,
            tag: 0,
            require_platform: false,
            platform_hash: [0; SGP_HASH_LEN],
        };
        // SAFETY: the caller's contract.
        unsafe { put(options, o, "options") }
    })
}

impl sgp_client_options {
    /// The Rust client's options.
    fn to_rust(self) -> Result<ClientOptions, Failure> {
        let mode = match self.wait {
            0 => WaitMode::Spin,
            1 => WaitMode::Hybrid,
            2 => WaitMode::Event,
            w => {
                return Err(fail(
                    sgp_result::SGP_BAD_ARGUMENT,
                    format_args!("wait mode {w} is none of SGP_WAIT_SPIN (0), SGP_WAIT_HYBRID (1), SGP_WAIT_EVENT (2)"),
                ))
            }
        };
        if self.spin_us as u64 > MAX_SPIN_US {
            return Err(fail(sgp_result::SGP_BAD_ARGUMENT, format_args!("spin_us {} > {MAX_SPIN_US}", self.spin_us)));
        }
        Ok(ClientOptions {
            wait: WaitPolicy::new(mode, Duration::from_micros(self.spin_us as u64)),
            connect_timeout: Duration::from_nanos(self.connect_timeout_ns),
            tag: (self.tag != 0).then_some(self.tag),
            require_platform: self.require_platform.then(|| PlatformId::from_hash(PlatformHash(self.platform_hash))),
        })
    }
}

fn connect_failure(e: &ConnectError) -> Failure {
    let code = match e {
        ConnectError::NoDaemon { .. } => sgp_result::SGP_NO_DAEMON,
        ConnectError::Incompatible { .. } => sgp_result::SGP_INCOMPATIBLE,
        ConnectError::VersionMismatch { .. } => sgp_result::SGP_VERSION_MISMATCH,
        ConnectError::TooManyClients { .. } => sgp_result::SGP_TOO_MANY_CLIENTS,
        ConnectError::PlatformMismatch { .. } => sgp_result::SGP_PLATFORM_MISMATCH,
        ConnectError::PlatformUnknown { .. } => sgp_result::SGP_PLATFORM_UNKNOWN,
        ConnectError::Service(_) | ConnectError::Port { .. } => sgp_result::SGP_IPC_ERROR,
    };
    fail(code, format_args!("{e}"))
}

fn submit_failure(e: &SubmitError) -> Failure {
    let code = match e {
        SubmitError::TooManyInFlight => sgp_result::SGP_TOO_MANY_IN_FLIGHT,
        SubmitError::DaemonGone { .. } => sgp_result::SGP_DAEMON_GONE,
        SubmitError::WindowSize(_) => sgp_result::SGP_BAD_LENGTH,
        SubmitError::Loan(_) | SubmitError::Send(_) => sgp_result::SGP_IPC_ERROR,
    };
    fail(code, format_args!("{e}"))
}

fn wait_failure(e: &WaitError) -> Failure {
    let code = match e {
        WaitError::Timeout { .. } => sgp_result::SGP_TIMEOUT,
        WaitError::DaemonGone { .. } => sgp_result::SGP_DAEMON_GONE,
        WaitError::NothingInFlight => sgp_result::SGP_NOTHING_IN_FLIGHT,
        WaitError::Count { .. } | WaitError::Mismatch { .. } | WaitError::Duplicate { .. } => {
            sgp_result::SGP_PROTOCOL_ERROR
        }
        WaitError::Receive(_) => sgp_result::SGP_IPC_ERROR,
    };
    fail(code, format_args!("{e}"))
}

/// Copies answers out of shared memory into the caller's buffer (checked
/// to be long enough before the wait); returns the header.
fn copy_answers(h: &ResponseHeader, answers: &[SampleOut], out: &mut [SampleOut]) -> ResponseHeader {
    let n = answers.len().min(out.len());
    out[..n].copy_from_slice(&answers[..n]);
    *h
}

/// Writes the header of an answer when the caller asked for it.
///
/// # Safety
/// `header`: NULL or writable.
unsafe fn give_header(header: *mut ResponseHeader, h: ResponseHeader) -> Outcome {
    match header.is_null() {
        true => Ok(()),
        // SAFETY: non-NULL and writable (the caller's contract).
        false => unsafe { put(header, h, "header") },
    }
}

impl sgp_client {
    /// The client, if this is its thread.
    ///
    /// # Safety
    /// `client`: NULL or a live client.
    unsafe fn on_this_thread<'a>(client: *mut sgp_client) -> Result<&'a mut sgp_client, Failure> {
        // SAFETY: the caller's contract.
        let c = unsafe { borrow_mut(client, "client")? };
        // SAFETY: pthread_self and pthread_equal have no preconditions.
        if unsafe { libc::pthread_equal(c.thread, libc::pthread_self()) } == 0 {
            return Err(fail(
                sgp_result::SGP_WRONG_THREAD,
                format_args!("the client of `{}` was connected on another thread", c.client.service()),
            ));
        }
        Ok(c)
    }

    /// Sends a request; returns its sequence number.
    fn submit(&mut self, req: &Request<'_>) -> Result<u64, Failure> {
        // A forward-kinematics request that would start from the daemon's
        // warm start starts cold while that is in doubt: the Rust client's
        // rule (`Client::submit_in_place`).
        let samples = req.samples;
        let seq = self
            .client
            .submit_in_place(samples.len(), |h, dst| {
                req.request.apply(h);
                dst.copy_from_slice(samples);
            })
            .map_err(|e| submit_failure(&e))?;
        if let Some(slot) = self.in_flight.iter_mut().min_by_key(|(s, _)| *s) {
            *slot = (seq, samples.len());
        }
        Ok(seq)
    }

    /// One request of one sample, blocking: its answer into `out`.
    ///
    /// # Safety
    /// `client`: NULL or a live client.
    pub(crate) unsafe fn call_one(
        client: *mut sgp_client,
        req: &Request<'_>,
        timeout: Duration,
        out: &mut SampleOut,
    ) -> Result<ResponseHeader, Failure> {
        // SAFETY: the caller's contract.
        let c = unsafe { sgp_client::on_this_thread(client)? };
        let seq = c.submit(req)?;
        // SAFETY: `out` is one writable element.
        unsafe { c.wait(seq, timeout, out, 1) }
    }

    /// Forgets request `seq` (answered, or dropped by the client).
    fn done(&mut self, seq: u64) {
        for slot in self.in_flight.iter_mut().filter(|(s, _)| *s == seq) {
            *slot = (0, 0);
        }
    }

    /// Waits for request `seq` up to `timeout` after it was sent, copying
    /// its answers into `out` (checked to be long enough).
    ///
    /// # Safety
    /// `out` NULL or `out_len` writable elements.
    unsafe fn wait(
        &mut self,
        seq: u64,
        timeout: Duration,
        out: *mut SampleOut,
        out_len: usize,
    ) -> Result<ResponseHeader, Failure> {
        let expected = self.in_flight.iter().find(|(s, _)| *s == seq).map_or(0, |(_, n)| *n);
        // SAFETY: the caller's contract.
        let out = unsafe { answers(out, out_len, expected, &format_args!("request {seq}"))? };
        let result = self.client.wait_for(seq, timeout, |h, answers| copy_answers(h, answers, out));
        if !matches!(result, Err(WaitError::NothingInFlight)) {
            self.done(seq);
        }
        result.map_err(|e| wait_failure(&e))
    }

    /// [`sgp_client::wait`] with a timeout in ns, the response header then
    /// written to `header` (may be NULL): what `sgp_client_call` and
    /// `sgp_client_wait` end with.
    ///
    /// # Safety
    /// `out` NULL or `out_len` writable elements; `header` NULL or writable.
    unsafe fn wait_into(
        &mut self,
        seq: u64,
        timeout_ns: u64,
        (out, out_len): (*mut SampleOut, usize),
        header: *mut ResponseHeader,
    ) -> Outcome {
        // SAFETY: the caller's contract.
        let h = unsafe { self.wait(seq, Duration::from_nanos(timeout_ns), out, out_len)? };
        // SAFETY: the caller's contract.
        unsafe { give_header(header, h) }
    }
}

/// Connects to the daemon serving `service` (NULL: the default service,
/// `sgp/inverse-dynamics`), with `options` (NULL: the defaults), waiting up
/// to the connect timeout for one to appear. `*out` is the new client (NULL
/// on failure: `SGP_NO_DAEMON`, `SGP_PLATFORM_MISMATCH`, ...). The client
/// belongs to the calling thread.
///
/// # Safety
/// `service`: NULL or a NUL-terminated string; `options`: NULL or valid;
/// `out`: NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn sgp_client_connect(
    service: *const c_char,
    options: *const sgp_client_options,
    out: *mut *mut sgp_client,
) -> sgp_result {
    // SAFETY: the caller's contract (`service` NULL or NUL-terminated,
    // `options` NULL or valid, `out` NULL or writable); pthread_self has no
    // preconditions.
    unsafe {
        construct(out, || {
            let service = c_str_or(service, "service", DEFAULT_SERVICE)?;
            let options =
                if options.is_null() { ClientOptions::default() } else { borrow(options, "options")?.to_rust()? };
            let client = Client::connect(service, options).map_err(|e| connect_failure(&e))?;
            Ok(sgp_client { client, thread: libc::pthread_self(), in_flight: [(0, 0); SGP_MAX_IN_FLIGHT] })
        })
    }
}

/// Frees a client (NULL: nothing), dropping whatever is in flight. On
/// another thread than its own it is not freed (returns `SGP_WRONG_THREAD`:
/// freeing there would touch another thread's iceoryx2 ports).
///
/// # Safety
/// `client` must be NULL or a client from this library, not freed before.
#[no_mangle]
pub unsafe extern "C" fn sgp_client_free(client: *mut sgp_client) -> sgp_result {
    if client.is_null() {
        return sgp_result::SGP_OK;
    }
    guard(|| {
        // SAFETY: the caller's contract.
        unsafe { sgp_client::on_this_thread(client)? };
        // SAFETY: made by Box::into_raw in this library, freed once, on its thread.
        drop(unsafe { Box::from_raw(client) });
        Ok(())
    })
}

/// One request, blocking: sends `n` (1 to `SGP_WINDOW`) samples of
/// `request->kind` and waits up to `timeout_ns` for the answers, copied
/// into `out` (room for `out_len >= n`); the response header into `header`
/// (may be NULL). A sample without an answer is not an error: its `status`
/// says why. No answer in time: `SGP_TIMEOUT` (the daemon is alive) or
/// `SGP_DAEMON_GONE` (it is not), reported within the timeout.
/// Allocation-free on sgp's side.
///
/// # Safety
/// `client`: NULL or a live client; `request`: NULL or valid; `samples`:
/// NULL or `n` readable elements; `out`: NULL or `out_len` writable
/// elements; `header`: NULL or writable.
#[no_mangle]
#[allow(clippy::too_many_arguments)] // the C signature: one request, its answers, a timeout
pub unsafe extern "C" fn sgp_client_call(
    client: *mut sgp_client,
    request: *const sgp_request,
    samples: *const SampleIn,
    n: usize,
    timeout_ns: u64,
    out: *mut SampleOut,
    out_len: usize,
    header: *mut ResponseHeader,
) -> sgp_result {
    guard(|| {
        // SAFETY: the caller's contract.
        let c = unsafe { sgp_client::on_this_thread(client)? };
        // SAFETY: the caller's contract.
        let req = unsafe { Request::new(request, samples, n)? };
        // The buffer is checked before anything is sent.
        // SAFETY: the caller's contract.
        unsafe { answers(out, out_len, n, &"the request")? };
        let seq = c.submit(&req)?;
        // SAFETY: the caller's contract.
        unsafe { c.wait_into(seq, timeout_ns, (out, out_len), header) }
    })
}

/// Sends one request without waiting: `n` (1 to `SGP_WINDOW`) samples of
/// `request->kind`; `*seq` gets its sequence number (for
/// `sgp_client_wait`). Up to `SGP_MAX_IN_FLIGHT` requests may be in flight.
///
/// # Safety
/// `client`: NULL or a live client; `request`: NULL or valid; `samples`:
/// NULL or `n` readable elements; `seq`: NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn sgp_client_submit(
    client: *mut sgp_client,
    request: *const sgp_request,
    samples: *const SampleIn,
    n: usize,
    seq: *mut u64,
) -> sgp_result {
    guard(|| {
        // SAFETY: the caller's contract.
        let c = unsafe { sgp_client::on_this_thread(client)? };
        if seq.is_null() {
            return Err(crate::error::null("seq"));
        }
        // SAFETY: the caller's contract.
        let req = unsafe { Request::new(request, samples, n)? };
        let s = c.submit(&req)?;
        // SAFETY: non-NULL (checked above) and writable.
        unsafe { put(seq, s, "seq") }
    })
}

/// Waits up to `timeout_ns` after it was sent for the answers to request
/// `seq`, copied into `out` (room for `out_len` >= its samples); the
/// response header into `header` (may be NULL). After `SGP_TIMEOUT` or
/// `SGP_DAEMON_GONE` the request is no longer in flight.
///
/// # Safety
/// `client`: NULL or a live client; `out`: NULL or `out_len` writable
/// elements; `header`: NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn sgp_client_wait(
    client: *mut sgp_client,
    seq: u64,
    timeout_ns: u64,
    out: *mut SampleOut,
    out_len: usize,
    header: *mut ResponseHeader,
) -> sgp_result {
    guard(|| {
        // SAFETY: the caller's contract.
        let c = unsafe { sgp_client::on_this_thread(client)? };
        // SAFETY: the caller's contract.
        unsafe { c.wait_into(seq, timeout_ns, (out, out_len), header) }
    })
}

/// Takes the answers of any request in flight that has been answered,
/// without waiting: `SGP_OK` with the answers in `out` (room for at least
/// the samples of every request in flight) and the header in `*header`
/// (whose `seq` says which request), or `SGP_NOT_READY`.
///
/// # Safety
/// `client`: NULL or a live client; `out`: NULL or `out_len` writable
/// elements; `header`: NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn sgp_client_poll(
    client: *mut sgp_client,
    out: *mut SampleOut,
    out_len: usize,
    header: *mut ResponseHeader,
) -> sgp_result {
    guard(|| {
        // SAFETY: the caller's contract.
        let c = unsafe { sgp_client::on_this_thread(client)? };
        let longest = c.in_flight.iter().map(|(_, n)| *n).max().unwrap_or(0);
        // SAFETY: the caller's contract.
        let out = unsafe { answers(out, out_len, longest, &"a request in flight")? };
        // SAFETY: the caller's contract.
        let header = unsafe { borrow_mut(header, "header")? };
        let polled = c.client.poll();
        let answer = match polled {
            Ok(None) => return Err(fail(sgp_result::SGP_NOT_READY, format_args!("no answer yet"))),
            Ok(Some(answer)) => Ok(answer),
            Err(e) => Err(e),
        };
        let answer = answer.map_err(|e| wait_failure(&e))?;
        c.done(answer.header.seq);
        *header = copy_answers(&answer.header, answer.samples(), out);
        Ok(())
    })
}

/// Drops everything in flight and connects again (to a restarted daemon),
/// waiting up to the connect timeout; the platform requirement is checked
/// again.
///
/// # Safety
/// `client`: NULL or a live client.
#[no_mangle]
pub unsafe extern "C" fn sgp_client_reconnect(client: *mut sgp_client) -> sgp_result {
    guard(|| {
        // SAFETY: the caller's contract.
        let c = unsafe { sgp_client::on_this_thread(client)? };
        c.in_flight = [(0, 0); SGP_MAX_IN_FLIGHT];
        c.client.reconnect().map_err(|e| connect_failure(&e))
    })
}

/// The answers that came from another daemon than the answer before them:
/// a daemon restarted behind the service between two requests, with none
/// of them lost (the next send reaches the new daemon, no error). Such an
/// `fk` answer started from the default guess: the new daemon had no warm
/// start for this client. `*changes` gets the count since the client was
/// made (the first answer after `sgp_client_reconnect` is not counted).
///
/// # Safety
/// `client`: NULL or a live client; `changes`: NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn sgp_client_server_changes(client: *mut sgp_client, changes: *mut u64) -> sgp_result {
    guard(|| {
        // SAFETY: the caller's contract.
        let c = unsafe { sgp_client::on_this_thread(client)? };
        if changes.is_null() {
            return Err(crate::error::null("changes"));
        }
        // SAFETY: non-NULL (checked above) and writable.
        unsafe { put(changes, c.client.server_changes(), "changes") }
    })
}

/// The content hash of the platform the daemon serves (as its service
/// says): `SGP_HASH_LEN` bytes into `hash`, or `SGP_PLATFORM_UNKNOWN` for
/// a daemon that names none (`sgpd --echo`).
///
/// # Safety
/// `client`: NULL or a live client; `hash`: NULL or `SGP_HASH_LEN` writable bytes.
#[no_mangle]
pub unsafe extern "C" fn sgp_client_platform_hash(client: *mut sgp_client, hash: *mut u8) -> sgp_result {
    guard(|| {
        // SAFETY: the caller's contract.
        let c = unsafe { sgp_client::on_this_thread(client)? };
        // SAFETY: the caller's contract.
        let out = unsafe { slice_mut(hash, SGP_HASH_LEN, "hash")? };
        let id = c.client.platform().ok_or_else(|| {
            fail(
                sgp_result::SGP_PLATFORM_UNKNOWN,
                format_args!("the daemon on `{}` names no platform", c.client.service()),
            )
        })?;
        out.copy_from_slice(id.hash.as_bytes());
        Ok(())
    })
}
