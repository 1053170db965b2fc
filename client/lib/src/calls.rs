//! The calls every client of the daemon has, written once: [`Calls`] turns
//! one primitive, "send a request filled in place, then read its response
//! in place", into windows, single samples of each kind and their
//! solutions. The local client ([`crate::client::Client`], over iceoryx2)
//! and the remote one (`crate::remote::RemoteClient`, over Zenoh) implement
//! the primitive; everything else is here.

use std::time::Duration;

use sgp_core::forward_dynamics::FdSolution;
use sgp_core::forward_kinematics::{FkSolution, LimbInput};
use sgp_core::maneuver::VehicleSample;
use sgp_core::{Sample, Solution, Status};
use sgp_ipc::wire::{flags, CueAnswer, Kind, RequestHeader, ResponseHeader, SampleIn, SampleOut};

use crate::client::CallError;
use crate::in_flight::{copying, Fill, FkStart, Read};

/// Why a call returned no solution: no answer (`E`, the client's
/// [`Calls::Error`]), or an answer with a failure status.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SolveError<E = CallError> {
    /// No answer (see the client's call error).
    #[error(transparent)]
    Call(#[from] E),
    /// The daemon answered with a failure status.
    #[error("the daemon answered `{status}` (detail {detail_index}, {detail_value})")]
    Status {
        /// The status.
        status: Status,
        /// The answer's `detail_index`.
        detail_index: u32,
        /// The answer's `detail_value`.
        detail_value: f64,
    },
    /// The daemon answered with a status code this build does not know.
    #[error("the daemon answered unknown status code {0}")]
    UnknownStatus(u32),
}

/// The solution of one answer, or its failure status.
fn solution<T, E>(o: &SampleOut, get: impl FnOnce(&SampleOut) -> T) -> Result<T, SolveError<E>> {
    match o.status() {
        Some(Status::Ok) => Ok(get(o)),
        Some(status) => Err(SolveError::Status { status, detail_index: o.detail_index, detail_value: o.detail_value }),
        None => Err(SolveError::UnknownStatus(o.status)),
    }
}

/// The cue answer of `o`, or the status that says why it was not cued.
fn cued<E>(o: &SampleOut) -> Result<CueAnswer, SolveError<E>> {
    o.cue_answer().ok_or(match o.status() {
        Some(status) => SolveError::Status { status, detail_index: o.detail_index, detail_value: o.detail_value },
        None => SolveError::UnknownStatus(o.status),
    })
}

/// A client of the daemon: one primitive, and the calls made of it.
pub trait Calls {
    /// Why a call got no answer.
    type Error: std::error::Error + 'static;

    /// The primitive: `fill` writes the request of `n` samples (the header's
    /// kind, flags and guess; seq and tag are the client's), `read` reads
    /// the response where it lies; waits up to `timeout` after the send.
    fn call_in_place<R>(
        &mut self,
        n: usize,
        fill: impl Fill,
        timeout: Duration,
        read: impl Read<R>,
    ) -> Result<R, Self::Error>;

    /// One request of `kind` for the window `samples`; the answers are
    /// copied into `out` (as long as `samples`). Returns the response header.
    fn call_window(
        &mut self,
        kind: Kind,
        request_flags: u32,
        samples: &[SampleIn],
        timeout: Duration,
        out: &mut [SampleOut],
    ) -> Result<ResponseHeader, Self::Error> {
        self.call_in_place(samples.len(), copying(kind, request_flags, samples), timeout, |h, answers| {
            for (o, a) in out.iter_mut().zip(answers) {
                *o = *a;
            }
            *h
        })
    }

    /// Inverse dynamics of one sample: a copy of the answer (any status)
    /// and the daemon's service time (ns).
    fn call(&mut self, s: &Sample, timeout: Duration) -> Result<(SampleOut, u64), Self::Error> {
        self.call_in_place(1, |_, r| r[0] = SampleIn::inverse(s), timeout, |h, a| (a[0], h.service_ns))
    }

    /// Inverse dynamics of one sample: the solution, or the daemon's failure
    /// status as [`SolveError::Status`].
    fn inverse(&mut self, s: &Sample, timeout: Duration) -> Result<Solution, SolveError<Self::Error>> {
        solution(&self.call(s, timeout)?.0, SampleOut::solution)
    }

    /// Forward dynamics of the state (x, x' of `state`) under the forces
    /// `tau` (N): x'' and lambda, or the failure status.
    fn forward(
        &mut self,
        state: &Sample,
        tau: &[f64; 6],
        timeout: Duration,
    ) -> Result<FdSolution, SolveError<Self::Error>> {
        let fill = |h: &mut RequestHeader, r: &mut [SampleIn]| {
            h.kind = Kind::Forward.code();
            r[0] = SampleIn::forward(state, tau);
        };
        let o = self.call_in_place(1, fill, timeout, |_, a| a[0])?;
        solution(&o, SampleOut::fd_solution)
    }

    /// Forward kinematics of the limb lengths (and rates) `input` at time
    /// `t` (s), started as `start` says: the pose and its rates, or the
    /// failure status. (`Previous` starts cold after a timeout, a failed
    /// answer or a reconnect: the client's own rule.)
    fn fk(
        &mut self,
        t: f64,
        input: &LimbInput,
        start: FkStart,
        timeout: Duration,
    ) -> Result<FkSolution, SolveError<Self::Error>> {
        let fill = |h: &mut RequestHeader, r: &mut [SampleIn]| {
            h.kind = Kind::Fk.code();
            start.apply(h);
            r[0] = SampleIn::fk(t, input);
        };
        let o = self.call_in_place(1, fill, timeout, |_, a| a[0])?;
        solution(&o, SampleOut::fk_solution)
    }

    /// Motion cueing of one vehicle sample through this client's cueing
    /// state in the daemon (`reset`: back to the neutral pose at rest
    /// first): the next platform sample, what it delivers, its forces and
    /// lengths, its solve status and limits (as `sgp cue` writes them).
    /// [`SolveError::Status`] when the sample was not cued (a non-finite
    /// number, a time step other than the daemon's, a platform without a
    /// neutral pose): the daemon kept the state. After a timeout the state
    /// is unknown (the request may have been cued late): reset.
    fn cue(&mut self, v: &VehicleSample, reset: bool, timeout: Duration) -> Result<CueAnswer, SolveError<Self::Error>> {
        let fill = |h: &mut RequestHeader, r: &mut [SampleIn]| {
            h.kind = Kind::Cue.code();
            if reset {
                h.flags |= flags::CUE_RESET;
            }
            r[0] = SampleIn::cue(v);
        };
        let o = self.call_in_place(1, fill, timeout, |_, a| a[0])?;
        cued(&o)
    }
}
