//! The offline baseline of a bench run: the daemon's own handler
//! ([`Physics`]) answering the same windows of the same requests in this
//! process, without IPC, measured right after the run.

use std::time::{Duration, Instant};

use sgp_core::cueing::Algorithm;
use sgp_core::Platform;
use sgp_ipc::handler::{handle_into, Physics};
use sgp_ipc::latency::{new_histogram, record, Percentiles};
use sgp_ipc::wire::{flags, Kind, RequestHeader, SampleIn, SampleOut, WINDOW};

/// Blocks measured; the median block's rate is reported.
pub const BLOCKS: usize = 5;
/// Length of one block.
pub const BLOCK: Duration = Duration::from_millis(100);

/// Samples per second of the daemon's handler on windows of `window` of
/// `inputs` (taken in turn, as the bench client sends them): the median of
/// [`BLOCKS`] blocks of [`BLOCK`]; the cue kind at time step `dt` (s).
pub fn samples_per_second(model: &Platform, kind: Kind, window: usize, inputs: &[SampleIn], dt: f64) -> f64 {
    let fallback = [SampleIn::default()];
    let inputs = if inputs.is_empty() { &fallback[..] } else { inputs };
    let window = window.clamp(1, WINDOW);
    let mut physics = Physics::with_cue_rate(model.clone(), 1, 1.0 / dt);
    let header = RequestHeader { kind: kind.code(), ..RequestHeader::default() };
    let mut request = [SampleIn::default(); WINDOW];
    let mut out = [SampleOut::default(); WINDOW];
    let mut cursor = 0;
    let mut rates = [0.0; BLOCKS];
    for rate in &mut rates {
        let (start, mut samples) = (Instant::now(), 0u64);
        while start.elapsed() < BLOCK {
            // Cue: one stream, as the bench client sends it (a window never
            // wraps; starting the inputs again resets the stream).
            let mut header = header;
            if kind == Kind::Cue {
                if cursor + window > inputs.len() {
                    cursor = 0;
                }
                if cursor == 0 {
                    header.flags |= flags::CUE_RESET;
                }
            }
            for r in &mut request[..window] {
                *r = inputs[cursor];
                cursor = (cursor + 1) % inputs.len();
            }
            handle_into(&mut physics, 1, &header, &request[..window], &mut out);
            std::hint::black_box(&out);
            samples += window as u64;
        }
        *rate = samples as f64 / start.elapsed().as_secs_f64();
    }
    rates.sort_by(f64::total_cmp);
    rates[BLOCKS / 2]
}

/// About the longest a cue step measurement runs per algorithm: the
/// untimed round runs the steps that fit in a `1 / (CUE_ROUNDS + 1)` share
/// of it, and no timed round starts after it (the first always runs).
pub const CUE_TIME: Duration = Duration::from_secs(2);

/// Timed rounds of the cue stream per algorithm, after one untimed round
/// that warms the caches and the branch predictors: each round from a
/// reset, so the same steps with the same work each round.
pub const CUE_ROUNDS: usize = 5;

/// The cost of one cueing step (ns) with one algorithm.
#[derive(Debug, Clone)]
pub struct CueStepCost {
    /// The algorithm's name (`sgp`, `classical`).
    pub name: &'static str,
    /// Steps per round.
    pub steps: usize,
    /// Rounds timed.
    pub rounds: usize,
    /// Each step's least time over the rounds: the step's own cost (a step
    /// another process preempted in one round runs unpreempted in another).
    pub least: Percentiles,
    /// Every step of every round: what a stream sees on this machine.
    pub all: Percentiles,
}

/// The cost of one cueing step with each algorithm, the served one first
/// (the platform's `[cueing] algorithm`, then the other): the daemon's
/// handler in this process at time step `dt` (s), one sample of `inputs`
/// per call in order (one stream from a reset), each call timed alone, in
/// one untimed round and up to [`CUE_ROUNDS`] timed ones of the same steps
/// within about [`CUE_TIME`]. The algorithm's own cost plus the inverse
/// solve of its answer and its limit checks, as the daemon serves a `cue`
/// request.
pub fn cue_step_costs(model: &Platform, inputs: &[SampleIn], dt: f64) -> Vec<CueStepCost> {
    let served = model.cueing().algorithm;
    let other = Algorithm::ALL.into_iter().find(|a| *a != served).unwrap_or(served);
    [served, other]
        .into_iter()
        .filter_map(|alg| {
            let mut spec = model.spec();
            let mut cue = spec.cueing.clone().unwrap_or_default();
            cue.algorithm = Some(alg.name().to_string());
            spec.cueing = Some(cue);
            let model = Platform::new(&spec).ok()?;
            let mut physics = Physics::with_cue_rate(model, 1, 1.0 / dt);
            let mut out = [SampleOut::default()];
            let header = |k: usize| RequestHeader {
                kind: Kind::Cue.code(),
                flags: if k == 0 { flags::CUE_RESET } else { 0 },
                ..RequestHeader::default()
            };
            // The untimed round: the whole stream, or the steps that fit in
            // a share of CUE_TIME; every timed round runs the same steps.
            let start = Instant::now();
            let share = CUE_TIME / (CUE_ROUNDS as u32 + 1);
            let mut steps = inputs.len();
            for (k, s) in inputs.iter().enumerate() {
                handle_into(&mut physics, 1, &header(k), std::slice::from_ref(s), &mut out);
                std::hint::black_box(&out);
                if start.elapsed() > share {
                    steps = k + 1;
                    break;
                }
            }
            // rounds[r][k]: step k's time (ns) in timed round r.
            let mut rounds: Vec<Vec<u64>> = Vec::with_capacity(CUE_ROUNDS);
            while rounds.len() < CUE_ROUNDS && (rounds.is_empty() || start.elapsed() < CUE_TIME) {
                let mut ns = Vec::with_capacity(steps);
                for (k, s) in inputs[..steps].iter().enumerate() {
                    let header = header(k);
                    let t0 = Instant::now();
                    handle_into(&mut physics, 1, &header, std::slice::from_ref(s), &mut out);
                    ns.push(t0.elapsed().as_nanos() as u64);
                    std::hint::black_box(&out);
                }
                rounds.push(ns);
            }
            let (mut least, mut all) = (new_histogram(), new_histogram());
            for k in 0..steps {
                record(&mut least, rounds.iter().map(|ns| ns[k]).min().unwrap_or(0));
            }
            for ns in rounds.iter().flatten() {
                record(&mut all, *ns);
            }
            Some(CueStepCost {
                name: alg.name(),
                steps,
                rounds: rounds.len(),
                least: Percentiles::of(&least),
                all: Percentiles::of(&all),
            })
        })
        .collect()
}
