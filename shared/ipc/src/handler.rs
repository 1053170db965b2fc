//! What a server does with one request: the [`Handler`] the daemon's one
//! server loop is generic over, and its two implementations.
//!
//! - [`Physics`]: sgpd's own: check the header, then answer each sample of
//!   the window by its kind (inverse dynamics, forward dynamics, forward
//!   kinematics) in preallocated workspaces ([`handle`]).
//! - [`Echo`]: the baseline of `sgp bench --raw` (`sgpd --echo`): the
//!   header's seq, tag and kind, each sample's t, everything else as
//!   [`SampleOut::default`]. The same loop with this handler costs exactly
//!   the IPC, so the daemon's round trip over the echo's is the solve.
//!
//! Forward kinematics is warm-started: each sample from the previous
//! answer, and a window's first sample from this client's previous answer
//! (unless the header asks for a guess or a cold start). So the daemon keeps
//! one [`FkWorkspace`] per client, in a table of `max_clients` slots built
//! at start-up; a client that has not asked for forward kinematics since
//! `max_clients` others did loses its slot (most likely it has gone) and
//! starts cold.
//!
//! Both handlers are allocation-free.

use std::mem::MaybeUninit;

use sgp_core::forward_dynamics::{forward_dynamics, FdWorkspace};
use sgp_core::forward_kinematics::{forward_kinematics, FkWorkspace, Guess};
use sgp_core::status::{InputField, SolveError};
use sgp_core::window::{solve_window, WindowWorkspace, SCALAR_TAIL};
use sgp_core::{limits, substructure, Platform, Sample, Solution, Workspace};

use crate::wire::{flags, header_problem, Kind, RequestHeader, ResponseHeader, SampleIn, SampleOut, WINDOW};

/// Turns one request into its response (service time not yet stamped).
pub trait Handler {
    /// Answers request `header` + `samples` of client `client` (its
    /// iceoryx2 id) into `out` (as long as `samples`; every element is
    /// written). Must not allocate, lock or log.
    fn handle(
        &mut self,
        client: u128,
        header: &RequestHeader,
        samples: &[SampleIn],
        out: &mut [MaybeUninit<SampleOut>],
    ) -> ResponseHeader;
}

/// The response header for `header` with `count` samples.
fn response_header(header: &RequestHeader, count: usize) -> ResponseHeader {
    ResponseHeader { seq: header.seq, tag: header.tag, kind: header.kind, count: count as u32, ..Default::default() }
}

/// One client's forward-kinematics state.
#[derive(Debug)]
struct FkSlot {
    /// The client's id (0: free).
    client: u128,
    /// When it was last used (a counter of forward-kinematics requests).
    used: u64,
    fk: FkWorkspace,
}

/// sgpd's handler: the platform and its workspaces.
#[derive(Debug)]
pub struct Physics {
    model: Platform,
    ws: Workspace,
    window: WindowWorkspace,
    fd: FdWorkspace,
    fk: Vec<FkSlot>,
    fk_requests: u64,
}

impl Physics {
    /// A handler for `model` with forward-kinematics slots for `max_clients`
    /// clients, every workspace built.
    pub fn new(model: Platform, max_clients: usize) -> Self {
        let fk = (0..max_clients.max(1)).map(|_| FkSlot { client: 0, used: 0, fk: FkWorkspace::new(&model) }).collect();
        Self {
            ws: Workspace::new(&model),
            window: WindowWorkspace::new(&model),
            fd: FdWorkspace::new(&model),
            fk,
            fk_requests: 0,
            model,
        }
    }

    /// The model served.
    pub fn model(&self) -> &Platform {
        &self.model
    }
}

/// The forward-kinematics workspace of `client` among `slots`: its own, or
/// the least recently used one, reset. `counter` counts the requests that
/// asked (the clock of "least recently"). Allocation-free.
fn fk_slot<'a>(slots: &'a mut [FkSlot], counter: &mut u64, client: u128) -> &'a mut FkWorkspace {
    *counter += 1;
    let k = match slots.iter().position(|s| s.client == client) {
        Some(k) => k,
        None => {
            let k = (0..slots.len()).min_by_key(|&k| slots[k].used).unwrap_or(0);
            slots[k].client = client;
            slots[k].fk.reset();
            k
        }
    };
    slots[k].used = *counter;
    &mut slots[k].fk
}

/// A non-finite t: the one input check that is the same for every kind.
fn bad_time(t: f64) -> Option<SolveError> {
    (!t.is_finite()).then_some(SolveError::NonFiniteInput { field: InputField::T })
}

/// The answer to inverse-dynamics sample `s`, with the design limits it
/// breaks when solved (`warnings`; nothing on a platform without
/// `[limits]`). Allocation-free.
fn inverse_answer(
    model: &Platform,
    s: &SampleIn,
    outcome: Result<&Solution, &SolveError>,
    skip_lambda: bool,
) -> SampleOut {
    let answer = SampleOut::inverse(s.t, outcome, skip_lambda);
    match outcome {
        Ok(sol) if model.limits().is_some() => answer.with_limits(&limits::check(model, &s.a, sol)),
        _ => answer,
    }
}

impl Handler for Physics {
    fn handle(
        &mut self,
        client: u128,
        header: &RequestHeader,
        samples: &[SampleIn],
        out: &mut [MaybeUninit<SampleOut>],
    ) -> ResponseHeader {
        let mut resp = response_header(header, samples.len());
        if let Some(unknown) = header_problem(header, samples.len()) {
            resp.status = sgp_core::Status::BadRequest.code();
            resp.detail_index = unknown;
            for (s, o) in samples.iter().zip(out.iter_mut()) {
                o.write(SampleOut::bad_request(s.t, unknown));
            }
            return resp;
        }
        let skip_lambda = header.flags & flags::SKIP_LAMBDA != 0;
        let model = &self.model;
        match Kind::from_code(header.kind) {
            Some(Kind::Inverse) | None if samples.len() > SCALAR_TAIL => {
                // A window: solved by sample lane (bit for bit the single solve).
                let mut batch = [Sample::default(); WINDOW];
                for (b, s) in batch.iter_mut().zip(samples) {
                    *b = s.sample();
                }
                let _ = solve_window(model, &mut self.window, &batch[..samples.len()]);
                for (j, (s, o)) in samples.iter().zip(out.iter_mut()).enumerate() {
                    o.write(inverse_answer(model, s, self.window.outcome(j), skip_lambda));
                }
            }
            Some(Kind::Inverse) | None => {
                for (s, o) in samples.iter().zip(out.iter_mut()) {
                    let outcome = substructure::solve(model, &mut self.ws, &s.sample());
                    o.write(inverse_answer(model, s, outcome.as_ref().map(|_| self.ws.solution()), skip_lambda));
                }
            }
            Some(Kind::Forward) => {
                for (s, o) in samples.iter().zip(out.iter_mut()) {
                    let (state, tau) = s.state_and_tau();
                    let answer = match bad_time(s.t) {
                        Some(e) => SampleOut::inverse(s.t, Err(&e), skip_lambda),
                        None => {
                            let outcome = forward_dynamics(model, &mut self.fd, &state, &tau);
                            SampleOut::forward(s.t, outcome.as_ref().map(|_| self.fd.solution()), skip_lambda)
                        }
                    };
                    o.write(answer);
                }
            }
            Some(Kind::Fk) => {
                let mut guess = if header.flags & flags::FK_GUESS != 0 {
                    Guess::Pose(header.guess)
                } else if header.flags & flags::FK_COLD != 0 {
                    Guess::Default
                } else {
                    Guess::Previous
                };
                let fk = fk_slot(&mut self.fk, &mut self.fk_requests, client);
                for (s, o) in samples.iter().zip(out.iter_mut()) {
                    let answer = match bad_time(s.t) {
                        Some(e) => SampleOut::inverse(s.t, Err(&e), true),
                        None => {
                            let outcome = forward_kinematics(model, fk, &s.limb_input(), guess);
                            SampleOut::fk(s.t, outcome.as_ref().map(|_| fk.solution()))
                        }
                    };
                    o.write(answer);
                    guess = Guess::Previous;
                }
            }
        }
        resp
    }
}

/// The echo handler: the header's seq, tag and kind, each sample's t, the
/// rest zeros (and NaN where [`SampleOut::default`] has NaN).
#[derive(Debug, Clone, Copy, Default)]
pub struct Echo;

impl Handler for Echo {
    #[inline]
    fn handle(
        &mut self,
        _client: u128,
        header: &RequestHeader,
        samples: &[SampleIn],
        out: &mut [MaybeUninit<SampleOut>],
    ) -> ResponseHeader {
        for (s, o) in samples.iter().zip(out.iter_mut()) {
            o.write(SampleOut { t: s.t, ..SampleOut::default() });
        }
        response_header(header, samples.len())
    }
}

/// [`Handler::handle`] into an initialized buffer (tests, benchmarks, and
/// offline callers that want the daemon's exact answers): `out` must be at
/// least as long as `samples`; its first `samples.len()` elements are
/// overwritten. Allocation-free.
pub fn handle_into<H: Handler>(
    handler: &mut H,
    client: u128,
    header: &RequestHeader,
    samples: &[SampleIn],
    out: &mut [SampleOut],
) -> ResponseHeader {
    let out = &mut out[..samples.len()];
    // SAFETY: MaybeUninit<T> has T's layout, and the handler only writes
    // whole, valid SampleOut values into it, so `out` stays initialized.
    let uninit = unsafe { &mut *(out as *mut [SampleOut] as *mut [MaybeUninit<SampleOut>]) };
    handler.handle(client, header, samples, uninit)
}
