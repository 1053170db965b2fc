//! The samples of one check of `cue_backup` (a plan's sample and its brake
//! tail), solved together: collected first, then solved by the window
//! solver ([`crate::window`]) [`LANES`] at a time, each sample's answer bit
//! for bit the single solve's, and checked against the limits in order.
//! The first sample that fails ends the check, as the one-by-one check
//! ended, so the answer is the same; the window solver takes about half
//! the single solve's instructions a sample with AVX2 (`crate::window`).
//!
//! The limits are checked by [`clear_limits`]: the forces and speeds as
//! [`limits::check`] does, the joint bends without their arc tangent
//! (profiled: a fifth of the step's time was `atan2` in the bends) by the
//! sign of a sine, the limb distances as there; a pose within a relative
//! 1e-9 of a geometric limit goes to [`limits::check`] itself, so the
//! answer is its answer.

use nalgebra::Vector3;

use crate::cue_backup::MAX_TAIL_SOLVES;
use crate::limits::{self, segment_distance};
use crate::platform::{Platform, LIMBS};
use crate::rotation::RpyTrig;
use crate::trajectory::Sample;
use crate::window::{solve_window, WindowWorkspace, LANES};
use crate::workspace::Solution;

/// How near (relative) a geometric limit a pose goes to [`limits::check`]:
/// far above the rounding of the two computations (about 1e-15) and of
/// the arc tangent (an ulp).
const UNSURE: f64 = 1e-9;

/// Whether the bend angle(u, n) = atan2(|u x n|, u . n) of the joint whose
/// largest bend is `max` (cos, sin) is past it: Some(true) past,
/// Some(false) within, None within [`UNSURE`]. The angle and `max` are in
/// [0, pi], so angle > max exactly when sin(angle - max) > 0, and
/// |u| |n| sin(angle - max) = |u x n| cos(max) - (u . n) sin(max).
fn bend_past(u: &Vector3<f64>, n: &Vector3<f64>, (c, s): (f64, f64)) -> Option<bool> {
    let (y, x) = (u.cross(n).norm(), u.dot(n));
    let e = y * c - x * s;
    let tol = UNSURE * (y + x.abs());
    (e.abs() > tol).then_some(e > 0.0)
}

/// The cosine and sine of a model's largest bends (universal, spherical
/// joints), for [`clear_limits`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bends([Option<(f64, f64)>; 2]);

impl Bends {
    /// Those of `model`'s limits.
    pub fn new(model: &Platform) -> Self {
        let cs = |m: Option<f64>| m.map(|m| (m.cos(), m.sin()));
        let l = model.limits();
        Self([cs(l.and_then(|l| l.universal_joint)), cs(l.and_then(|l| l.spherical_joint))])
    }
}

/// Whether the solved sample at pose `x` with solution `sol` breaks no
/// limit of `model` (whose [`Bends`] are `bends`):
/// `limits::check(model, x, sol).is_clear()`, the geometric limits decided
/// without their arc tangents where they are not within [`UNSURE`] (see
/// the module doc). Allocation-free.
pub fn clear_limits(model: &Platform, bends: &Bends, x: &[f64; 6], sol: &Solution) -> bool {
    let Some(l) = model.limits() else { return true };
    if let Some([lo, hi]) = l.force {
        if sol.tau.iter().any(|t| !(lo..=hi).contains(t)) {
            return false;
        }
    }
    if let Some(max) = l.speed {
        if sol.d_dot.iter().any(|v| v.abs() > max) {
            return false;
        }
    }
    if l.universal_joint.is_none() && l.spherical_joint.is_none() && l.limb_distance.is_none() {
        return true;
    }
    let rot = RpyTrig::new(&Vector3::new(x[3], x[4], x[5])).matrix();
    let p = Vector3::new(x[0], x[1], x[2]);
    let (nu, ns) = (Vector3::from(l.universal_axis), rot * Vector3::from(l.spherical_axis));
    let a: [Vector3<f64>; LIMBS] = std::array::from_fn(|i| *model.base_joint(i));
    let b: [Vector3<f64>; LIMBS] = std::array::from_fn(|i| p + rot * model.platform_joint(i));
    let [cu, csph] = bends.0;
    let mut unsure = false;
    for i in 0..LIMBS {
        let u = b[i] - a[i];
        for (n, max) in [(&nu, cu), (&ns, csph)] {
            match max.map(|m| bend_past(&u, n, m)) {
                Some(Some(true)) => return false,
                Some(None) => unsure = true,
                _ => {}
            }
        }
        if let Some(min) = l.limb_distance {
            let j = (i + 1) % LIMBS;
            let d = segment_distance(&a[i], &b[i], &a[j], &b[j]);
            if d < min * (1.0 - UNSURE) {
                return false;
            }
            unsure |= d < min * (1.0 + UNSURE);
        }
    }
    !unsure || limits::check(model, x, sol).is_clear()
}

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
    /// The bends of the model it was built for.
    bends: Bends,
}

impl TailWorkspace {
    /// A workspace for checks on `model` (the one [`Self::all_clear`] takes).
    pub fn new(model: &Platform) -> Self {
        let samples = vec![Sample::default(); TAIL_MAX].into_boxed_slice();
        Self { samples, len: 0, window: WindowWorkspace::new(model), bends: Bends::new(model) }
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

    /// Whether every sample added solves on `model` (the one it was built
    /// for) with no limit broken
    /// (what `cue_backup::clear` says of each, in order); allocation-free.
    pub fn all_clear(&mut self, model: &Platform) -> bool {
        for chunk in self.samples[..self.len].chunks(LANES) {
            // A chunk is never longer than the window (LANES <= WINDOW_MAX).
            if solve_window(model, &mut self.window, chunk).is_err() {
                return false;
            }
            for (j, s) in chunk.iter().enumerate() {
                match self.window.outcome(j) {
                    Ok(sol) if clear_limits(model, &self.bends, &s.x, sol) => {}
                    _ => return false,
                }
            }
        }
        true
    }
}
