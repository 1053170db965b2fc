//! The samples of one check of `cue_backup` (a plan's sample and its brake
//! tail), solved together: collected first, then solved by the window
//! solver ([`crate::window`]) [`LANES`] at a time, each sample's answer bit
//! for bit the single solve's, and checked against the limits in order.
//! The first sample that fails ends the check, as the one-by-one check
//! ended, so the answer is the same; the window solver takes about 1,450
//! instructions a sample with AVX2 against about 3,500 for the single solve.

use crate::cue_backup::MAX_TAIL_SOLVES;
use crate::limits;
use crate::platform::Platform;
use crate::trajectory::Sample;
use crate::window::{solve_window, WindowWorkspace, LANES};

/// The most samples of one check: the plan's, [`MAX_TAIL_SOLVES`] of the
/// tail and the pose held at its end.
pub const TAIL_MAX: usize = MAX_TAIL_SOLVES + 2;

/// The samples of one check and the window solver's workspace, built once
/// (a clone keeps the room: the samples are a fixed array, not a `Vec`).
#[derive(Debug, Clone)]
pub struct TailWorkspace {
    samples: Box<[Sample]>,
    len: usize,
    window: WindowWorkspace,
}

impl TailWorkspace {
    /// A workspace for checks on `model`.
    pub fn new(model: &Platform) -> Self {
        Self {
            samples: vec![Sample::default(); TAIL_MAX].into_boxed_slice(),
            len: 0,
            window: WindowWorkspace::new(model),
        }
    }

    /// Starts a check: no samples.
    pub fn clear(&mut self) {
        self.len = 0;
    }

    /// Adds a sample to check; false (and nothing added) when the check
    /// holds [`TAIL_MAX`] already.
    pub fn push(&mut self, s: Sample) -> bool {
        let Some(slot) = self.samples.get_mut(self.len) else { return false };
        *slot = s;
        self.len += 1;
        true
    }

    /// Samples added since [`Self::clear`].
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether no sample was added since [`Self::clear`].
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Whether every sample added solves on `model` with no limit broken
    /// (what `cue_backup::clear` says of each, in order); allocation-free.
    pub fn all_clear(&mut self, model: &Platform) -> bool {
        for chunk in self.samples[..self.len].chunks(LANES) {
            // A chunk is never longer than the window (LANES <= WINDOW_MAX).
            if solve_window(model, &mut self.window, chunk).is_err() {
                return false;
            }
            for (j, s) in chunk.iter().enumerate() {
                match self.window.outcome(j) {
                    Ok(sol) if limits::check(model, &s.x, sol).is_clear() => {}
                    _ => return false,
                }
            }
        }
        true
    }
}
