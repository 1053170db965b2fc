//! Why the local client's calls fail: one error enum per operation
//! (connect, submit, wait, and a call made of both), matched by variant.

use std::time::Duration;

use iceoryx2::port::client::RequestSendError;
use iceoryx2::port::{LoanError, ReceiveError};
use iceoryx2::service::builder::request_response::RequestResponseOpenError;
use sgp_ipc::attributes::PlatformId;
use sgp_ipc::service::{ServiceError, MAX_IN_FLIGHT};
use sgp_ipc::wire::WINDOW;

use crate::in_flight::NoRoom;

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
/// wait) got no answer: the local client's [`SubmitError`] or [`WaitError`].
/// The remote client's is the same enum over its own errors
/// ([`crate::remote::RemoteCallError`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CallError<S = SubmitError, W = WaitError> {
    /// The request was not sent.
    #[error(transparent)]
    Submit(#[from] S),
    /// The request was sent but got no (usable) answer.
    #[error(transparent)]
    Wait(W),
}

// (`#[from]` can be on one generic variant only: the two would overlap.)
impl From<WaitError> for CallError {
    fn from(e: WaitError) -> Self {
        CallError::Wait(e)
    }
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

impl From<NoRoom> for SubmitError {
    fn from(e: NoRoom) -> Self {
        match e {
            NoRoom::WindowSize(n) => SubmitError::WindowSize(n),
            NoRoom::Full => SubmitError::TooManyInFlight,
        }
    }
}
