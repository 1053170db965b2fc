//! The sgp cueing algorithm's check of a plan beyond the safe envelope
//! (`docs/cueing.md` section 5, "The reach and its check").
//!
//! The four axes' MPCs (x, y, z, yaw) plan first within the **reach**, the
//! envelope of `cue_envelope` scaled up (not every corner of it is
//! admissible). A plan is taken only if its sample now and the **brake
//! tail** after it solve within the stroke and every limit of the
//! tightened model: from the next state, every rate braked toward zero by
//! [`Backup::brake`] until the state is in the safe envelope's invariant set
//! (from there braking stays in the safe box, every point of which is
//! admissible) or at rest (a pose held). Otherwise the step falls back: to
//! the safe box's MPC when the state is in its invariant set, else to the
//! brake law itself, whose sample now and tail were checked when the plan
//! that led here was taken (the brake law is a function of the state, so
//! the tail of a checked tail is the checked tail): by induction every
//! cued state has a checked way back, and no sample is emitted that was
//! not checked or inside the safe box.
//!
//! The tail is solved every [`Backup::stride`] samples, [`TAIL_SPACING`]
//! apart (every sample at 50 Hz and slower, every other at 100 Hz, every
//! twentieth at 1 kHz: the tightened model's margin covers the samples
//! between, as it covers the points between the envelope's grid; at 10 ms
//! the sgp step's median at 1 kHz was 28 us on tsai2000, at 20 ms 22 us),
//! at most [`MAX_TAIL_SOLVES`] solves: a longer tail refuses the plan. The
//! plan's own sample, the one emitted, is always solved.

use crate::cue_envelope::HeadFrame;
use crate::cue_mpc::{advance_state, brake_input, in_invariant_set, AxisBounds};
use crate::cue_tail::TailWorkspace;
use crate::limits;
use crate::platform::Platform;
use crate::substructure;
use crate::trajectory::Sample;
use crate::workspace::Workspace;

/// The four axes' states [p, v, theta, omega] (x, y, z, yaw; m or rad).
pub type States = [[f64; 4]; 4];
/// The four axes' inputs [a, alpha] (m/s^2 or rad/s^2).
pub type Inputs = [[f64; 2]; 4];

/// The longest tail solved (a plan with a longer one is refused).
pub const MAX_TAIL_SOLVES: usize = 48;
/// The spacing of the tail's solves (s): every sample when the step is at
/// least this long.
pub const TAIL_SPACING: f64 = 0.02;

/// The platform sample at time `t` of the axes' states and inputs: the x
/// axis's tilt is the pitch (negative: nose up reads as forward), the y
/// axis's the roll, the yaw axis's p the yaw angle.
pub fn axes_sample(frame: &HeadFrame, t: f64, s: &States, u: &Inputs) -> Sample {
    let [x, y, z, yaw] = s;
    let p = [[x[0], y[0], z[0]], [x[1], y[1], z[1]], [u[0][0], u[1][0], u[2][0]]];
    let ang = [[y[2], -x[2], yaw[0]], [y[3], -x[3], yaw[1]], [u[1][1], -u[0][1], u[3][0]]];
    frame.sample(t, p, ang)
}

/// Whether `s` solves on `model` with no limit broken (allocation-free).
pub fn clear(model: &Platform, ws: &mut Workspace, s: &Sample) -> bool {
    substructure::solve(model, ws, s).is_ok() && limits::check(model, &s.x, ws.solution()).is_clear()
}

/// The safe and the reach bounds of the four axes and the brake law.
#[derive(Debug, Clone)]
pub struct Backup {
    /// The safe envelope's bounds (every point of the box admissible).
    pub safe: [AxisBounds; 4],
    /// The reach's bounds (the brake law's accelerations outside the safe set).
    pub reach: [AxisBounds; 4],
    /// The time step (s).
    pub dt: f64,
    /// Samples between the tail's solves.
    pub stride: usize,
}

impl Backup {
    /// The check of `reach` plans with fallback `safe` at step `dt` (s).
    pub fn new(safe: [AxisBounds; 4], reach: [AxisBounds; 4], dt: f64) -> Self {
        let stride = ((TAIL_SPACING / dt).round() as usize).max(1);
        Self { safe, reach, dt, stride }
    }

    /// Whether every axis's state is in the safe box's invariant set.
    pub fn in_safe(&self, s: &States) -> bool {
        s.iter().zip(&self.safe).all(|(a, b)| in_invariant_set(a, b))
    }

    /// The brake law: every rate toward zero at the safe box's
    /// accelerations inside its invariant set (so it stays there), at the
    /// reach's outside it.
    pub fn brake(&self, s: &States) -> Inputs {
        let b = if self.in_safe(s) { &self.safe } else { &self.reach };
        std::array::from_fn(|i| brake_input(&s[i], &b[i], self.dt))
    }

    /// The states one step later under `u`.
    pub fn advance(&self, s: &States, u: &Inputs) -> States {
        std::array::from_fn(|i| advance_state(&s[i], &u[i], self.dt))
    }

    /// Whether the sample of state `s` with input `u` and the brake tail
    /// from the state after it are clear on `model` (see the module doc):
    /// the samples collected in `tw`, then solved together (`cue_tail`).
    pub fn verified(
        &self,
        model: &Platform,
        tw: &mut TailWorkspace,
        frame: &HeadFrame,
        s: &States,
        u: &Inputs,
    ) -> bool {
        tw.clear();
        tw.push(axes_sample(frame, 0.0, s, u));
        let mut st = self.advance(s, u);
        let (mut solves, mut k) = (0, 0usize);
        loop {
            if self.in_safe(&st) {
                break;
            }
            if st.iter().all(|a| a[1].abs() <= 1e-12 && a[3].abs() <= 1e-12) {
                tw.push(axes_sample(frame, 0.0, &st, &[[0.0; 2]; 4]));
                break;
            }
            // Outside the safe set: the brake law at the reach's accelerations.
            let ub: Inputs = std::array::from_fn(|i| brake_input(&st[i], &self.reach[i], self.dt));
            if k % self.stride == 0 {
                // A longer tail is refused, whatever its samples.
                if solves == MAX_TAIL_SOLVES {
                    return false;
                }
                tw.push(axes_sample(frame, 0.0, &st, &ub));
                solves += 1;
            }
            st = self.advance(&st, &ub);
            k += 1;
        }
        tw.all_clear(model)
    }
}
