//! The offline baseline of a bench run: the daemon's own handler
//! ([`Physics`]) answering the same windows of the same requests in this
//! process, without IPC, measured right after the run.

use std::time::{Duration, Instant};

use sgp_core::Platform;
use sgp_ipc::handler::{handle_into, Physics};
use sgp_ipc::wire::{Kind, RequestHeader, SampleIn, SampleOut, WINDOW};

/// Blocks measured; the median block's rate is reported.
pub const BLOCKS: usize = 5;
/// Length of one block.
pub const BLOCK: Duration = Duration::from_millis(100);

/// Samples per second of the daemon's handler on windows of `window` of
/// `inputs` (taken in turn, as the bench client sends them): the median of
/// [`BLOCKS`] blocks of [`BLOCK`].
pub fn samples_per_second(model: &Platform, kind: Kind, window: usize, inputs: &[SampleIn]) -> f64 {
    let fallback = [SampleIn::default()];
    let inputs = if inputs.is_empty() { &fallback[..] } else { inputs };
    let window = window.clamp(1, WINDOW);
    let mut physics = Physics::new(model.clone(), 1);
    let header = RequestHeader { kind: kind.code(), ..RequestHeader::default() };
    let mut request = [SampleIn::default(); WINDOW];
    let mut out = [SampleOut::default(); WINDOW];
    let mut cursor = 0;
    let mut rates = [0.0; BLOCKS];
    for rate in &mut rates {
        let (start, mut samples) = (Instant::now(), 0u64);
        while start.elapsed() < BLOCK {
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
