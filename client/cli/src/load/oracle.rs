//! What the daemon must answer: every kind solved in this process through
//! `sgp-core` as the daemon's handler does, and the forward-kinematics warm
//! start with its doubts after an incident.

use super::stream::Flight;

use sgp_core::forward_dynamics::{forward_dynamics, FdWorkspace};
use sgp_core::forward_kinematics::{forward_kinematics, FkWorkspace, Guess};
use sgp_core::status::{InputField, SolveError};
use sgp_core::{Platform, Sample, Status};
use sgp_ipc::wire::{Kind, ResponseHeader, SampleIn, SampleOut, WINDOW};

use sgp_client::requests::request_inputs;
use sgp_client::solver::LocalSolver;

/// Whether two answers are the same, bit for bit, in every field.
pub fn same_bits(got: &SampleOut, want: &SampleOut) -> bool {
    let bits = |x: &[f64], y: &[f64]| x.iter().zip(y).all(|(a, b)| a.to_bits() == b.to_bits());
    got.status == want.status
        && got.detail_index == want.detail_index
        && got.iterations == want.iterations
        && got.warnings == want.warnings
        && bits(
            &[got.t, got.condition, got.detail_value, got.extra],
            &[want.t, want.condition, want.detail_value, want.extra],
        )
        && bits(&got.a, &want.a)
        && bits(&got.b, &want.b)
        && bits(&got.c, &want.c)
        && bits(&got.lambda, &want.lambda)
}

/// How an answer after an incident told what the daemon had done, when the
/// incident left its warm start for this client in doubt.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Origin {
    /// The lost requests were never solved: iceoryx2 hands a server no
    /// request whose client has stopped waiting for it, so a request the
    /// daemon had not taken when its client gave up is skipped.
    Skipped,
    /// The first of them were solved (taken by the daemon before their
    /// client gave up, for instance in the batch it had in hand when it
    /// stalled), the others skipped.
    Solved,
    /// The daemon had no warm start for this client: a daemon restarted
    /// behind the same port.
    Fresh,
}

/// Forward kinematics after an incident: the daemon's workspace for this
/// client is one of several, until an answer tells them apart.
pub(super) struct Doubt {
    /// The chain before the first request lost.
    pub(super) base: FkWorkspace,
    /// The requests since, in send order, and whether each was answered.
    pub(super) since: Vec<(Flight, bool)>,
}

/// The offline answers: what the daemon must answer, solved in this process
/// through `sgp-core` as the daemon's handler does (the same checks first).
pub(super) struct Oracle {
    pub(super) kind: Kind,
    pub(super) model: Platform,
    /// The request sample of each trajectory sample.
    pub(super) inputs: Vec<SampleIn>,
    /// Every N-th sample of the stream is bad (0: none).
    pub(super) bad_every: u64,
    /// Inverse and forward: the answer to each of `inputs` (they do not
    /// depend on the order).
    pub(super) table: Vec<SampleOut>,
    pub(super) local: LocalSolver,
    pub(super) fd: FdWorkspace,
    /// The expected answers of the request in hand, and a scratch buffer.
    pub(super) want: Vec<SampleOut>,
    pub(super) scratch: Vec<SampleOut>,
    /// Forward kinematics: the daemon's workspace for this client (the
    /// chain of every request sent and answered).
    pub(super) chain: FkWorkspace,
    /// Forward kinematics: after an incident, the possibilities.
    pub(super) doubt: Option<Doubt>,
    /// Forward kinematics: the next request sent starts cold (`FK_COLD`).
    pub(super) cold: bool,
    /// Forward kinematics: incidents whose answers told the possibilities
    /// apart, by [`Origin`] (a cold start solved at once does not).
    pub(super) resolved: [u64; 3],
}

/// A non-finite t: the daemon's one input check that is the same for every kind.
pub(super) const BAD_TIME: SolveError = SolveError::NonFiniteInput { field: InputField::T };

/// Sample number `k` of the stream: the trajectory's, repeated; every
/// `bad_every`-th bad (NaN in its first number).
pub(super) fn stream_input(inputs: &[SampleIn], bad_every: u64, k: u64) -> SampleIn {
    let mut s = inputs[(k % inputs.len() as u64) as usize];
    if bad_every > 0 && (k + 1).is_multiple_of(bad_every) {
        s.a[0] = f64::NAN;
    }
    s
}

/// Forward kinematics of the samples of request `f` in workspace `fk`, as
/// the daemon's handler does: the first from the request's start, each
/// other from the previous answer; a non-finite t is refused before and
/// leaves the workspace as it is.
pub(super) fn fk_answers(
    model: &Platform,
    inputs: &[SampleIn],
    bad_every: u64,
    fk: &mut FkWorkspace,
    f: &Flight,
    out: &mut [SampleOut],
) {
    for (j, o) in out[..f.n].iter_mut().enumerate() {
        let s = stream_input(inputs, bad_every, f.first + j as u64);
        let guess = if f.cold && j == 0 { Guess::Default } else { Guess::Previous };
        *o = if s.t.is_finite() {
            let r = forward_kinematics(model, fk, &s.limb_input(), guess);
            SampleOut::fk(s.t, r.as_ref().map(|_| fk.solution()))
        } else {
            SampleOut::inverse(s.t, Err(&BAD_TIME), true)
        };
    }
}

/// Whether a response is the expected one, every answer bit for bit.
pub(super) fn all_same(h: &ResponseHeader, kind: Kind, got: &[SampleOut], want: &[SampleOut]) -> bool {
    h.kind == kind.code() && h.status == 0 && got.iter().zip(want).all(|(g, w)| same_bits(g, w))
}

impl Oracle {
    pub(super) fn new(kind: Kind, model: Platform, samples: &[Sample], bad_every: u64) -> Self {
        let inputs = request_inputs(kind, &model, samples);
        let mut me = Self {
            kind,
            inputs: Vec::new(),
            bad_every,
            table: Vec::new(),
            local: LocalSolver::new(model.clone(), sgp_core::Solver::Substructure),
            fd: FdWorkspace::new(&model),
            want: vec![SampleOut::default(); WINDOW],
            scratch: vec![SampleOut::default(); WINDOW],
            chain: FkWorkspace::new(&model),
            doubt: None,
            model,
            cold: true,
            resolved: [0; 3],
        };
        if kind != Kind::Fk {
            me.table = inputs.iter().map(|s| me.solve(s)).collect();
        }
        me.inputs = inputs;
        me
    }

    /// Sample number `k` of the stream.
    pub(super) fn input(&self, k: u64) -> SampleIn {
        stream_input(&self.inputs, self.bad_every, k)
    }

    /// Inverse and forward: solves one sample as the daemon's handler does.
    pub(super) fn solve(&mut self, s: &SampleIn) -> SampleOut {
        match self.kind {
            Kind::Forward if !s.t.is_finite() => SampleOut::inverse(s.t, Err(&BAD_TIME), false),
            Kind::Forward => {
                let (state, tau) = s.state_and_tau();
                let r = forward_dynamics(&self.model, &mut self.fd, &state, &tau);
                SampleOut::forward(s.t, r.as_ref().map(|_| self.fd.solution()), false)
            }
            _ => SampleOut::inverse(s.t, self.local.solve(&s.sample()).as_ref(), false),
        }
    }

    /// Whether the next request sent says `FK_COLD` (fk: the first one, and
    /// the next one after an incident).
    pub(super) fn take_start(&mut self) -> bool {
        self.kind == Kind::Fk && std::mem::take(&mut self.cold)
    }

    /// Reconnected: a new port, so no warm start at the daemon.
    pub(super) fn reconnected(&mut self) {
        self.chain = FkWorkspace::new(&self.model);
        self.doubt = None;
        self.cold = true;
    }

    /// An answer came from another daemon than the answer before it, with
    /// no request lost: a daemon restarted behind the same service between
    /// two requests ([`sgp_client::client::Client::server_changes`]).
    /// Forward kinematics: from this answer on the chain is in doubt as
    /// after a loss (the new daemon answers from a fresh workspace).
    pub(super) fn new_daemon(&mut self) {
        if self.kind != Kind::Fk {
            return;
        }
        let chain = &self.chain;
        self.doubt.get_or_insert_with(|| Doubt { base: chain.clone(), since: Vec::new() });
    }

    /// Request `f` got no (usable) answer. Forward kinematics: the daemon
    /// may have solved it or not, or may be another daemon; the next request
    /// starts cold.
    pub(super) fn lost(&mut self, f: &Flight) {
        if self.kind != Kind::Fk {
            return;
        }
        self.cold = true;
        let chain = &self.chain;
        self.doubt.get_or_insert_with(|| Doubt { base: chain.clone(), since: Vec::new() }).since.push((*f, false));
    }

    /// The expected answers to request `f`, given its response (header `h`,
    /// answers `got`), and whether they are all right. Forward kinematics:
    /// the chain's; after an incident, those of the first possibility that
    /// gives this response (all of them kept while more than one does and
    /// no sample was solved); when none does, the first's, and the next
    /// request starts cold.
    pub(super) fn expected(&mut self, f: &Flight, h: &ResponseHeader, got: &[SampleOut]) -> (&[SampleOut], bool) {
        let (kind, n) = (self.kind, f.n);
        if kind != Kind::Fk {
            for j in 0..n {
                let k = f.first + j as u64;
                let s = self.input(k);
                // The bad samples are solved now (the table holds the good ones).
                self.want[j] =
                    if s.a[0].is_nan() { self.solve(&s) } else { self.table[(k % self.table.len() as u64) as usize] };
            }
            let right = all_same(h, kind, got, &self.want[..n]);
            return (&self.want[..n], right);
        }
        let (model, inputs, bad_every) = (&self.model, &self.inputs, self.bad_every);
        let Some(doubt) = &mut self.doubt else {
            fk_answers(model, inputs, bad_every, &mut self.chain, f, &mut self.want);
            let right = all_same(h, kind, got, &self.want[..n]);
            self.cold |= !right;
            return (&self.want[..n], right);
        };
        doubt.since.push((*f, true));
        // The possibilities, each as the workspace it leaves and its answers
        // to `f` (the last of `since`): none of the lost requests solved;
        // the first k of them; a fresh daemon (only those answered).
        let replay = |mut fk: FkWorkspace, from: usize, out: &mut [SampleOut]| {
            for (g, _) in doubt.since[from..].iter().filter(|(_, answered)| *answered) {
                fk_answers(model, inputs, bad_every, &mut fk, g, out);
            }
            fk
        };
        let mut first: Option<(Origin, FkWorkspace)> = None;
        let mut matching = 0;
        let mut fallback = None;
        let mut consider = |origin: Origin, fk: FkWorkspace, out: &mut Vec<SampleOut>, want: &mut Vec<SampleOut>| {
            let same = all_same(h, kind, got, &out[..n]);
            matching += same as usize;
            if same && first.is_none() {
                std::mem::swap(out, want);
                first = Some((origin, fk));
            } else if fallback.is_none() && first.is_none() {
                // The first possibility's answers, counted against when none matches.
                want[..n].copy_from_slice(&out[..n]);
                fallback = Some(fk);
            }
        };
        let (want, scratch) = (&mut self.want, &mut self.scratch);
        consider(Origin::Skipped, replay(doubt.base.clone(), 0, scratch), scratch, want);
        let mut solved = doubt.base.clone();
        for t in 0..doubt.since.len() - 1 {
            let (g, answered) = doubt.since[t];
            fk_answers(model, inputs, bad_every, &mut solved, &g, scratch);
            if !answered {
                consider(Origin::Solved, replay(solved.clone(), t + 1, scratch), scratch, want);
            }
        }
        consider(Origin::Fresh, replay(FkWorkspace::new(model), 0, scratch), scratch, want);
        let any_solved = got.iter().any(|g| g.status == Status::Ok.code());
        let right = first.is_some();
        match first {
            Some((origin, fk)) if matching == 1 || any_solved => {
                if matching == 1 {
                    self.resolved[origin as usize] += 1;
                }
                self.chain = fk;
                self.doubt = None;
            }
            // Still in doubt: the next request starts cold again.
            Some(_) => self.cold = true,
            None => {
                self.chain = fallback.unwrap_or_else(|| FkWorkspace::new(model));
                self.doubt = None;
                self.cold = true;
            }
        }
        (&self.want[..n], right)
    }
}

#[cfg(test)]
mod tests {
    //! The oracle against the daemon's own handler, in this process, through
    //! the incidents that leave the daemon's forward-kinematics warm start in
    //! doubt (what a real daemon does there is in `tests/cli_load_kinds.rs`).

    use super::*;
    use sgp_core::platform_file::load_platform;
    use sgp_core::Case;
    use sgp_ipc::handler::{handle_into, Physics};
    use sgp_ipc::wire::{flags, RequestHeader};
    use std::time::Instant;

    /// A client's requests: the oracle, the flights sent, the daemon.
    struct Sim {
        oracle: Oracle,
        daemon: Physics,
        next: u64,
        seq: u64,
    }

    const W: usize = 2;

    impl Sim {
        /// Windows of 2, every third sample bad: request r starts with a bad
        /// sample when r % 3 == 1.
        fn new() -> Self {
            let model = load_platform("tsai2000").unwrap();
            let samples = Case::new(1).unwrap().samples(201);
            Self {
                oracle: Oracle::new(Kind::Fk, model.clone(), &samples, 3),
                daemon: Physics::new(model, 4),
                next: 0,
                seq: 0,
            }
        }

        fn send(&mut self) -> Flight {
            let cold = self.oracle.take_start();
            let f = Flight { seq: self.seq, n: W, first: self.next, cold, intended: Instant::now() };
            (self.seq, self.next) = (self.seq + 1, self.next + W as u64);
            f
        }

        /// The daemon solves `f` (as sgpd's handler does).
        fn solve(&mut self, f: &Flight) -> (ResponseHeader, Vec<SampleOut>) {
            let samples: Vec<SampleIn> = (0..f.n as u64).map(|j| self.oracle.input(f.first + j)).collect();
            let h = RequestHeader {
                seq: f.seq,
                kind: Kind::Fk.code(),
                flags: if f.cold { flags::FK_COLD } else { 0 },
                ..RequestHeader::default()
            };
            let mut out = vec![SampleOut::default(); f.n];
            let head = handle_into(&mut self.daemon, 7, &h, &samples, &mut out);
            (head, out)
        }

        /// The daemon solves `f` and the oracle checks the answers.
        fn answered(&mut self, f: &Flight) -> bool {
            let (h, got) = self.solve(f);
            self.oracle.expected(f, &h, &got).1
        }

        /// Sends requests up to request number `r` (excluded), each answered.
        fn run_to(&mut self, r: u64) {
            while self.seq < r {
                let f = self.send();
                assert!(self.answered(&f), "request {}", f.seq);
            }
        }
    }

    /// The inputs are the trajectory's own: forward dynamics under the
    /// inverse solve's forces gives back x'', forward kinematics of the
    /// limbs gives back x, x', x'' (to rounding).
    #[test]
    fn the_inputs_of_forward_and_fk_give_the_trajectory_back() {
        let model = load_platform("tsai2000").unwrap();
        let samples = Case::new(3).unwrap().samples(201);
        let close =
            |a: &[f64; 6], b: &[f64; 6], tol: f64| a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tol * (1.0 + y.abs()));
        let oracle = Oracle::new(Kind::Forward, model.clone(), &samples, 0);
        for (k, s) in samples.iter().enumerate() {
            let o = oracle.table[k];
            assert!(o.status == 0 && close(&o.a, &s.xdd, 1e-9), "forward, sample {k}: {:?} vs {:?}", o.a, s.xdd);
        }
        let inputs = request_inputs(Kind::Fk, &model, &samples);
        let mut fk = FkWorkspace::new(&model);
        let mut out = [SampleOut::default()];
        for (k, s) in samples.iter().enumerate() {
            let f = Flight { seq: 0, n: 1, first: k as u64, cold: k == 0, intended: Instant::now() };
            fk_answers(&model, &inputs, 0, &mut fk, &f, &mut out);
            let o = &out[0];
            assert!(o.status == 0 && close(&o.a, &s.x, 1e-12), "fk x, sample {k}");
            assert!(close(&o.b, &s.xd, 1e-9) && close(&o.c, &s.xdd, 1e-9), "fk rates, sample {k}: {o:?} vs {s:?}");
        }
    }

    #[test]
    fn the_chain_is_the_daemons_request_after_request() {
        let mut sim = Sim::new();
        sim.run_to(40);
        assert!(sim.oracle.doubt.is_none());
    }

    /// Request 9 is lost with 10 and 11 in flight (sent warm): the daemon
    /// skipped it or solved it; 10 tells which, and 12 starts cold.
    #[test]
    fn a_lost_request_the_daemon_skipped_or_solved_is_told_apart() {
        for solved in [false, true] {
            let mut sim = Sim::new();
            sim.run_to(9);
            let (lost, a, b) = (sim.send(), sim.send(), sim.send());
            if solved {
                sim.solve(&lost);
            }
            sim.oracle.lost(&lost);
            let c = sim.send();
            assert!(c.cold, "after a loss the next request starts cold");
            for f in [a, b, c] {
                assert!(sim.answered(&f), "solved {solved}: request {}", f.seq);
            }
            let origin = if solved { Origin::Solved } else { Origin::Skipped };
            assert_eq!(sim.oracle.resolved[origin as usize], 1, "solved {solved}: {:?}", sim.oracle.resolved);
            assert!(sim.oracle.doubt.is_none());
            sim.run_to(30);
        }
    }

    /// A daemon that stalled with the first of three lost requests in its
    /// batch: it solved that one (late) and skipped the two others; the
    /// request after them, sent warm, starts from the first one's answer.
    #[test]
    fn lost_requests_of_which_the_first_were_solved_are_told_apart() {
        let mut sim = Sim::new();
        sim.run_to(9);
        let lost: Vec<Flight> = (0..3).map(|_| sim.send()).collect();
        let after = sim.send();
        sim.solve(&lost[0]);
        for f in &lost {
            sim.oracle.lost(f);
        }
        assert!(sim.answered(&after), "request {}", after.seq);
        assert_eq!(sim.oracle.resolved, [0, 1, 0]);
        sim.run_to(30);
    }

    /// The daemon restarted behind the same port: every request in flight
    /// is lost; the next ones start cold, the first of them (13) with a bad
    /// sample, so that its second sample starts from nothing at the new
    /// daemon.
    #[test]
    fn a_restarted_daemon_is_told_apart_when_a_cold_start_begins_with_a_bad_sample() {
        let mut sim = Sim::new();
        sim.run_to(12);
        let lost = sim.send();
        sim.oracle.lost(&lost);
        sim.daemon = Physics::new(load_platform("tsai2000").unwrap(), 4);
        let f = sim.send();
        assert!(f.cold && sim.oracle.input(f.first).a[0].is_nan(), "request {} starts cold with a bad sample", f.seq);
        assert!(sim.answered(&f));
        assert_eq!(sim.oracle.resolved, [0, 0, 1]);
        sim.run_to(30);
    }

    /// A daemon restarted between two requests, none of them lost. Told
    /// (the client saw the answer come from another server port), the fresh
    /// daemon's answer to the warm request is the right one and the chain
    /// goes on warm from it. Not told (no incident, so no doubt), it is
    /// wrong, and the next request starts cold.
    #[test]
    fn a_daemon_restarted_between_two_requests_is_right_only_when_told() {
        for told in [true, false] {
            let mut sim = Sim::new();
            sim.run_to(10);
            sim.daemon = Physics::new(load_platform("tsai2000").unwrap(), 4);
            let f = sim.send();
            assert!(!f.cold);
            let (h, got) = sim.solve(&f);
            if told {
                sim.oracle.new_daemon();
            }
            assert_eq!(sim.oracle.expected(&f, &h, &got).1, told, "told {told}: request {}", f.seq);
            assert_eq!(sim.oracle.resolved, [0, 0, told as u64]);
            assert!(sim.oracle.doubt.is_none());
            let g = sim.send();
            assert_eq!(g.cold, !told, "told {told}");
            assert!(sim.answered(&g));
            sim.run_to(30);
        }
    }
}
