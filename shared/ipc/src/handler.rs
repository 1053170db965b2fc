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
//! Two kinds keep state per client, in a table of `max_clients` slots
//! built at start-up ([`ClientSlots`]): forward kinematics is warm-started
//! (each sample from the previous answer, and a window's first sample from
//! this client's previous answer, unless the header asks for a guess or a
//! cold start), one [`FkWorkspace`] per client; motion cueing keeps its
//! filters and governor per client, one [`CueWorkspace`] (built once at the
//! daemon's cueing rate and cloned into every slot) and the previous
//! sample's t. A client that has not asked for that kind since
//! `max_clients` others did loses its slot (most likely it has gone) and
//! starts afresh (cold, or at the neutral pose at rest).
//!
//! Both handlers are allocation-free.

use std::mem::MaybeUninit;

use sgp_core::cue_tail::{clear_limits, Bends};
use sgp_core::cueing::{CueError, CueWorkspace};
use sgp_core::forward_dynamics::{forward_dynamics, FdWorkspace};
use sgp_core::forward_kinematics::{forward_kinematics, FkWorkspace, Guess};
use sgp_core::limits::{self, LimitCheck};
use sgp_core::maneuver::{VehicleSample, UNIFORM_T_TOLERANCE, VEHICLE_COLUMNS};
use sgp_core::status::{InputField, SolveError};
use sgp_core::window::{solve_window, WindowWorkspace, SCALAR_TAIL};
use sgp_core::{substructure, Platform, Sample, Solution, Workspace};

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

/// The default rate (Hz) of the `cue` kind's time step, 1 / dt: the
/// daemon's `--cue-rate`.
pub const DEFAULT_CUE_RATE: f64 = 1000.0;

/// One client's state of a stateful kind.
#[derive(Debug)]
struct Slot<W> {
    /// The client's id (0: free).
    client: u128,
    /// When it was last used (a counter of the kind's requests).
    used: u64,
    state: W,
}

/// Per-client states of one kind (forward kinematics' warm start, motion
/// cueing's filters), one slot per client, every slot built at start-up.
/// A client keeps its slot while it asks; one that has not asked since as
/// many others as there are slots did loses it to the next newcomer, who
/// gets it to reset. Allocation-free after [`ClientSlots::new`].
#[derive(Debug)]
struct ClientSlots<W> {
    slots: Vec<Slot<W>>,
    /// Requests of the kind so far (the clock of "least recently").
    requests: u64,
}

impl<W> ClientSlots<W> {
    /// `n` (at least 1) slots, each `make()`.
    fn new(n: usize, mut make: impl FnMut() -> W) -> Self {
        Self { slots: (0..n.max(1)).map(|_| Slot { client: 0, used: 0, state: make() }).collect(), requests: 0 }
    }

    /// The state of `client`: its own (false), or the least recently used
    /// one, taken over (true: the caller resets it).
    fn get(&mut self, client: u128) -> (&mut W, bool) {
        self.requests += 1;
        let (k, fresh) = match self.slots.iter().position(|s| s.client == client) {
            Some(k) => (k, false),
            None => {
                let k = (0..self.slots.len()).min_by_key(|&k| self.slots[k].used).unwrap_or(0);
                self.slots[k].client = client;
                (k, true)
            }
        };
        self.slots[k].used = self.requests;
        (&mut self.slots[k].state, fresh)
    }
}

/// One client's motion-cueing state: the stream's workspace and the
/// previous cued sample's t (None after a reset: any t starts the stream).
#[derive(Debug, Clone)]
struct CueSlot {
    cws: CueWorkspace,
    last_t: Option<f64>,
}

impl CueSlot {
    fn reset(&mut self) {
        self.cws.reset();
        self.last_t = None;
    }
}

/// sgpd's handler: the platform and its workspaces.
#[derive(Debug)]
pub struct Physics {
    model: Platform,
    /// The cosines of the model's largest joint bends, for [`limit_check`].
    bends: Bends,
    ws: Workspace,
    window: WindowWorkspace,
    fd: FdWorkspace,
    fk: ClientSlots<FkWorkspace>,
    /// The cueing slots, or why the platform cannot be cued (no neutral
    /// pose, the neutral pose inadmissible): then every cue sample gets
    /// that status.
    cue: Result<ClientSlots<CueSlot>, CueError>,
}

impl Physics {
    /// A handler for `model` with forward-kinematics and cueing slots for
    /// `max_clients` clients, every workspace built; cueing at
    /// [`DEFAULT_CUE_RATE`].
    pub fn new(model: Platform, max_clients: usize) -> Self {
        Self::with_cue_rate(model, max_clients, DEFAULT_CUE_RATE)
    }

    /// [`Physics::new`] with the `cue` kind's time step 1 / `cue_rate` (Hz).
    pub fn with_cue_rate(model: Platform, max_clients: usize, cue_rate: f64) -> Self {
        let fk = ClientSlots::new(max_clients, || FkWorkspace::new(&model));
        let cue = CueWorkspace::new(&model, model.cueing(), 1.0 / cue_rate).map(|cws| {
            let first = CueSlot { cws, last_t: None };
            ClientSlots::new(max_clients, || first.clone())
        });
        Self {
            bends: Bends::new(&model),
            ws: Workspace::new(&model),
            window: WindowWorkspace::new(&model),
            fd: FdWorkspace::new(&model),
            fk,
            cue,
            model,
        }
    }

    /// The model served.
    pub fn model(&self) -> &Platform {
        &self.model
    }

    /// The `cue` kind's time step (s), or why the platform cannot be cued.
    pub fn cue_dt(&self) -> Result<f64, &CueError> {
        match &self.cue {
            Ok(slots) => Ok(slots.slots[0].state.cws.dt()),
            Err(e) => Err(e),
        }
    }
}

/// The answer to cue sample `s` of a client whose state is `slot`: the
/// input checks (a non-finite number, then the time step), then one
/// cueing step and the inverse solve of the platform sample it gives (the
/// step's own where it has one: [`CueWorkspace::clear_solution`]).
/// Allocation-free.
fn cue_answer(model: &Platform, bends: &Bends, ws: &mut Workspace, slot: &mut CueSlot, s: &SampleIn) -> SampleOut {
    let v: VehicleSample = s.vehicle();
    if let Some(k) = v.first_non_finite() {
        return SampleOut::not_cued(s.t, &CueError::NonFinite { column: VEHICLE_COLUMNS[k] });
    }
    if let Some(prev) = slot.last_t {
        let (step, dt) = (v.t - prev, slot.cws.dt());
        // Not uniform (or not increasing): refused, the state and the
        // previous t kept, as if the sample had not come (both t finite here).
        if (step - dt).abs() > UNIFORM_T_TOLERANCE * dt {
            return SampleOut::not_cued(s.t, &CueError::BadStep { dt: step });
        }
    }
    match slot.cws.step(&v) {
        Err(e) => SampleOut::not_cued(s.t, &e),
        Ok(cued) => {
            slot.last_t = Some(v.t);
            // The sgp step solved and checked its clear sample on this model
            // already: its solution, within every limit (the empty check).
            if let Some(sol) = slot.cws.clear_solution(&cued) {
                let clear = model.limits().is_some().then(LimitCheck::default);
                return SampleOut::cue(&cued, Ok(sol), clear.as_ref());
            }
            let solved = substructure::solve(model, ws, &cued.sample);
            let sol = solved.as_ref().map(|_| ws.solution());
            let check = match sol {
                Ok(sol) if model.limits().is_some() => Some(limit_check(model, bends, &cued.sample.x, sol)),
                _ => None,
            };
            SampleOut::cue(&cued, sol, check.as_ref())
        }
    }
}

/// The design limits that solved sample `sol` at pose `x` breaks:
/// [`limits::check`]'s answer, asked only when [`clear_limits`] (the same
/// verdict, `limits::check(..).is_clear()`, with the joint bends decided
/// without their arc tangents; `bends` the model's) finds a breach, so a
/// clear sample, the common case, costs no arc tangent. Allocation-free.
fn limit_check(model: &Platform, bends: &Bends, x: &[f64; 6], sol: &Solution) -> LimitCheck {
    if clear_limits(model, bends, x, sol) {
        LimitCheck::default()
    } else {
        limits::check(model, x, sol)
    }
}

/// A non-finite t: the one input check that is the same for every kind.
fn bad_time(t: f64) -> Option<SolveError> {
    (!t.is_finite()).then_some(SolveError::NonFiniteInput { field: InputField::T })
}

/// Writes the answer to inverse-dynamics sample `s` into `out`, with the
/// design limits it breaks when solved (`warnings`; nothing on a platform
/// without `[limits]`), in place: the answer is written once, where the
/// client reads it. Allocation-free.
fn write_inverse_answer(
    model: &Platform,
    bends: &Bends,
    s: &SampleIn,
    outcome: Result<&Solution, &SolveError>,
    skip_lambda: bool,
    out: &mut MaybeUninit<SampleOut>,
) {
    let answer = SampleOut::write_inverse(out, s.t, outcome, skip_lambda);
    if let Ok(sol) = outcome {
        if model.limits().is_some() {
            answer.mark_limits(&limit_check(model, bends, &s.a, sol));
        }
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
                    write_inverse_answer(model, &self.bends, s, self.window.outcome(j), skip_lambda, o);
                }
            }
            Some(Kind::Inverse) | None => {
                for (s, o) in samples.iter().zip(out.iter_mut()) {
                    let outcome = substructure::solve(model, &mut self.ws, &s.sample());
                    write_inverse_answer(
                        model,
                        &self.bends,
                        s,
                        outcome.as_ref().map(|_| self.ws.solution()),
                        skip_lambda,
                        o,
                    );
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
                let (fk, fresh) = self.fk.get(client);
                if fresh {
                    fk.reset();
                }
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
            Some(Kind::Cue) => match &mut self.cue {
                Err(e) => {
                    for (s, o) in samples.iter().zip(out.iter_mut()) {
                        o.write(SampleOut::not_cued(s.t, e));
                    }
                }
                Ok(slots) => {
                    let (slot, fresh) = slots.get(client);
                    if fresh || header.flags & flags::CUE_RESET != 0 {
                        slot.reset();
                    }
                    for (s, o) in samples.iter().zip(out.iter_mut()) {
                        o.write(cue_answer(model, &self.bends, &mut self.ws, slot, s));
                    }
                }
            },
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
