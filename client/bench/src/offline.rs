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

/// The longest a cue step measurement runs per algorithm.
pub const CUE_TIME: Duration = Duration::from_secs(2);

/// The cost of one cueing step (ns) with each algorithm, the served one
/// first (the platform's `[cueing] algorithm`, then the other): the
/// daemon's handler in this process at time step `dt` (s), one sample of
/// `inputs` per call in order (one stream from a reset), each call timed
/// alone, for the whole stream or [`CUE_TIME`]. The algorithm's own cost
/// plus the inverse solve of its answer.
pub fn cue_step_costs(model: &Platform, inputs: &[SampleIn], dt: f64) -> Vec<(&'static str, Percentiles)> {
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
            let mut hist = new_histogram();
            let mut out = [SampleOut::default()];
            let start = Instant::now();
            for (k, s) in inputs.iter().enumerate() {
                let flags = if k == 0 { flags::CUE_RESET } else { 0 };
                let header = RequestHeader { kind: Kind::Cue.code(), flags, ..RequestHeader::default() };
                let t0 = Instant::now();
                handle_into(&mut physics, 1, &header, std::slice::from_ref(s), &mut out);
                record(&mut hist, t0.elapsed().as_nanos() as u64);
                std::hint::black_box(&out);
                if start.elapsed() > CUE_TIME {
                    break;
                }
            }
            Some((alg.name(), Percentiles::of(&hist)))
        })
        .collect()
}
