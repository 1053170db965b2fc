//! The samples of one check of `cue_backup` (a plan's sample and its brake
//! tail), solved together by the window solver ([`crate::window`])
//! [`LANES`] at a time, each chunk as soon as the walk has collected it
//! ([`TailWorkspace::clear_so_far`]) or all at once
//! ([`TailWorkspace::all_clear`]), each sample's answer bit for bit the
//! single solve's, and checked against the limits in order. The first
//! sample that fails ends the check (and the walk), as the one-by-one
//! check ended, so the answer is the same; the window solver takes about half
//! the single solve's instructions a sample with AVX2 (`crate::window`).
//!
//! The limits are checked by [`clear_limits`]: the forces and speeds as
//! [`limits::check`] does, the joint bends without their arc tangent
//! (profiled: a fifth of the step's time was `atan2` in the bends) by the
//! sign of a sine, the limb distances by the same closest points as
//! there; the bends and distances of the six limbs side by side (SIMD
//! registers, AVX2 where the CPU has it); a pose within a relative 1e-9 of
//! a geometric limit goes to [`limits::check`] itself, so the answer is
//! its answer. A sample pushed with its rotation ([`TailWorkspace::push_rotated`],
//! the one its builder computed) is checked without computing it again,
//! and the first sample's solution is kept when clear
//! ([`TailWorkspace::first_clear`]: the plan's own sample, which the step
//! emits and checks on the model itself).

use nalgebra::{Matrix3, Vector3};

use crate::cue_backup::MAX_TAIL_SOLVES;
use crate::lanes::Simd;
use crate::limits::{self, Limits};
use crate::platform::{Platform, LIMBS};
use crate::rotation::RpyTrig;
use crate::sincos::sin_cos3;
use crate::trajectory::Sample;
use crate::window::{solve_window, WindowWorkspace, LANES};
use crate::workspace::Solution;

/// A sample's rotation A_P (world from platform), as
/// `RpyTrig::new_lanes(angles).matrix()` gives it.
pub type Rotation = Matrix3<f64>;

/// How near (relative) a geometric limit a pose goes to [`limits::check`]:
/// far above the rounding of the two computations (about 1e-15) and of
/// the arc tangent (an ulp).
const UNSURE: f64 = 1e-9;

/// The cosines of a model's largest bends (universal, spherical joints),
/// for [`clear_limits`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bends([Option<f64>; 2]);

impl Bends {
    /// Those of `model`'s limits, by [`sin_cos3`] (one call for both, a
    /// tenth of the library's two; built once per workspace):
    /// within an ulp of the library's, far inside [`UNSURE`], so the answer
    /// of [`clear_limits`] is the same.
    pub fn new(model: &Platform) -> Self {
        let l = model.limits();
        let max = [l.and_then(|l| l.universal_joint), l.and_then(|l| l.spherical_joint)];
        let (_, c) = sin_cos3([max[0].unwrap_or(0.0), max[1].unwrap_or(0.0), 0.0]);
        Self([0, 1].map(|k| max[k].map(|_| c[k])))
    }
}

/// Whether the solved sample at pose `x` with solution `sol` breaks no
/// limit of `model` (whose [`Bends`] are `bends`):
/// `limits::check(model, x, sol).is_clear()`, the geometric limits decided
/// without their arc tangents where they are not within [`UNSURE`] (see
/// the module doc). Allocation-free.
pub fn clear_limits(model: &Platform, bends: &Bends, x: &[f64; 6], sol: &Solution) -> bool {
    clear_limits_at(Simd::Avx2, model, bends, x, None, sol)
}

/// [`clear_limits`] by the build `simd` asks for: the AVX2 one for
/// [`Simd::Avx2`] and [`Simd::Avx512`] where this CPU has it, else the
/// portable one (the same answer; for the tests).
pub fn clear_limits_with(simd: Simd, model: &Platform, bends: &Bends, x: &[f64; 6], sol: &Solution) -> bool {
    clear_limits_at(simd, model, bends, x, None, sol)
}

/// [`clear_limits`] with the pose's rotation `rot` when the caller has it
/// (`RpyTrig::new_lanes` of `x`'s angles, bit for bit: a tail's sample
/// built by `HeadFrame::sample_lanes`), else computed here.
fn clear_limits_at(
    simd: Simd,
    model: &Platform,
    bends: &Bends,
    x: &[f64; 6],
    rot: Option<&Rotation>,
    sol: &Solution,
) -> bool {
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
    let rot = rot.copied().unwrap_or_else(|| RpyTrig::new_lanes(&Vector3::new(x[3], x[4], x[5])).matrix());
    let pose = Pose { x, rot, len: &sol.d };
    #[cfg(target_arch = "x86_64")]
    let geometry = if simd != Simd::Portable && Simd::Avx2.available() {
        // SAFETY: this CPU has AVX2.
        unsafe { geometry_avx2(model, l, bends, &pose) }
    } else {
        geometry_lanes(model, l, bends, &pose)
    };
    #[cfg(not(target_arch = "x86_64"))]
    let geometry = geometry_lanes(model, l, bends, &pose);
    match geometry {
        Some(clear) => clear,
        None => limits::check(model, x, sol).is_clear(),
    }
}

/// A solved pose as [`geometry_lanes`] takes it.
struct Pose<'a> {
    /// The pose (m, rad).
    x: &'a [f64; 6],
    /// Its rotation, `RpyTrig::new_lanes` of its angles.
    rot: Rotation,
    /// The solved limb lengths (m).
    len: &'a [f64; LIMBS],
}

/// [`geometry_lanes`] compiled with AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn geometry_avx2(model: &Platform, l: &Limits, bends: &Bends, pose: &Pose) -> Option<bool> {
    geometry_lanes(model, l, bends, pose)
}

/// The geometric limits of [`clear_limits`] at `pose`: Some(false) when
/// a joint bend or a limb distance is past its limit, Some(true) when
/// every one is within it, None when one is within [`UNSURE`] of it (or a
/// limb is degenerate: the caller asks `limits::check`). A bend
/// angle(u, n) = atan2(|u x n|, u . n) of a joint whose largest bend is
/// max is past it when e = |u| cos(max) - u . n > 0 (the angle and max are
/// in [0, pi], where the cosine decreases strictly, so angle > max exactly
/// when cos(angle) = u . n / |u| < cos(max); |u| is the solved limb length
/// `len`, |n| = 1: no cross product, no square root), within [`UNSURE`]
/// when |e| <= UNSURE (|u| + |u . n|) (a change of the angle of at least
/// UNSURE: far above the rounding of u, of `len` and of the arc tangent);
/// the distances of neighbours i, i + 1 as
/// [`limits::segment_distance`] (Ericson's closest points, the clamps as selects),
/// by limb: loops over the six limbs with no branches (SIMD registers).
#[inline(always)]
fn geometry_lanes(model: &Platform, l: &Limits, bends: &Bends, pose: &Pose) -> Option<bool> {
    let (x, rot, len) = (pose.x, pose.rot, pose.len);
    // Base joints a and limbs u = b - a (b = p + R q) by component, limb i
    // at index i; `uj`, `aj` those of limb i + 1.
    let (mut a, mut u) = ([[0.0; LIMBS]; 3], [[0.0; LIMBS]; 3]);
    for i in 0..LIMBS {
        let b = Vector3::new(x[0], x[1], x[2]) + rot * model.platform_joint(i);
        let ai = model.base_joint(i);
        for c in 0..3 {
            a[c][i] = ai[c];
            u[c][i] = b[c] - ai[c];
        }
    }
    let next = |v: &[f64; LIMBS]| -> [f64; LIMBS] { std::array::from_fn(|i| v[(i + 1) % LIMBS]) };
    let (mut past, mut unsure) = (false, false);
    let ns = rot * Vector3::from(l.spherical_axis);
    for (n, max) in [(Vector3::from(l.universal_axis), bends.0[0]), (ns, bends.0[1])] {
        let Some(c) = max else { continue };
        for i in 0..LIMBS {
            let d = u[0][i] * n.x + u[1][i] * n.y + u[2][i] * n.z;
            let e = len[i] * c - d;
            let tol = UNSURE * (len[i] + d.abs());
            past |= e > tol;
            unsure |= e.abs() <= tol;
        }
    }
    if let Some(min) = l.limb_distance {
        let (uj, aj) = (u.map(|v| next(&v)), a.map(|v| next(&v)));
        let dot = |p: &[[f64; LIMBS]; 3], q: &[[f64; LIMBS]; 3], i: usize| {
            p[0][i] * q[0][i] + p[1][i] * q[1][i] + p[2][i] * q[2][i]
        };
        let r: [[f64; LIMBS]; 3] = std::array::from_fn(|c| std::array::from_fn(|i| a[c][i] - aj[c][i]));
        let clamp01 = |t: f64| t.clamp(0.0, 1.0);
        for i in 0..LIMBS {
            let (aa, e, f) = (dot(&u, &u, i), dot(&uj, &uj, i), dot(&uj, &r, i));
            let (c, b) = (dot(&u, &r, i), dot(&u, &uj, i));
            let denom = aa * e - b * b;
            let s0 = if denom > 0.0 { clamp01((b * f - c * e) / denom) } else { 0.0 };
            let t0 = (b * s0 + f) / e;
            let s = if t0 < 0.0 {
                clamp01(-c / aa)
            } else if t0 > 1.0 {
                clamp01((b - c) / aa)
            } else {
                s0
            };
            let t = clamp01(t0);
            let w: [f64; 3] = std::array::from_fn(|k| (a[k][i] + u[k][i] * s) - (aj[k][i] + uj[k][i] * t));
            let dist = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
            let degenerate = aa <= f64::EPSILON || e <= f64::EPSILON;
            past |= !degenerate & (dist < min * (1.0 - UNSURE));
            unsure |= degenerate | (dist < min * (1.0 + UNSURE));
        }
    }
    if past {
        Some(false)
    } else if unsure {
        None
    } else {
        Some(true)
    }
}

/// The most samples of one check: the plan's, [`MAX_TAIL_SOLVES`] of the
/// tail and the pose held at its end.
pub const TAIL_MAX: usize = MAX_TAIL_SOLVES + 2;

/// The samples of one check and the window solver's workspace, built once
/// (a clone keeps the room: the samples are a fixed array, not a `Vec`).
#[derive(Debug, Clone)]
pub struct TailWorkspace {
    samples: Box<[Sample]>,
    /// Each sample's rotation where its builder gave it ([`Self::push_rotated`]).
    rotations: Box<[Option<Rotation>]>,
    len: usize,
    /// Samples checked since [`Self::clear`] (a multiple of [`LANES`] but at the end).
    checked: usize,
    window: WindowWorkspace,
    /// The bends of the model it was built for.
    bends: Bends,
    /// The first sample's solution when the last [`Self::all_clear`] found
    /// it clear (the plan's own sample: [`Self::first_clear`]).
    first: Option<Solution>,
}

impl TailWorkspace {
    /// A workspace for checks on `model` (the one [`Self::all_clear`] takes).
    pub fn new(model: &Platform) -> Self {
        let samples = vec![Sample::default(); TAIL_MAX].into_boxed_slice();
        let rotations = vec![None; TAIL_MAX].into_boxed_slice();
        let (window, bends) = (WindowWorkspace::new(model), Bends::new(model));
        Self { samples, rotations, len: 0, checked: 0, window, bends, first: None }
    }

    /// Starts a check: no samples.
    pub fn clear(&mut self) {
        self.len = 0;
        self.checked = 0;
        self.first = None;
    }

    /// Adds a sample to check; false (and nothing added) when the check
    /// holds [`TAIL_MAX`] already.
    pub fn push(&mut self, s: Sample) -> bool {
        self.push_with(s, None)
    }

    /// [`Self::push`] of a sample with its rotation `rot`, which must be
    /// `RpyTrig::new_lanes` of its angles' `matrix()` bit for bit (what
    /// `HeadFrame::sample_lanes` builds it with): the limits check then
    /// uses it instead of computing it again.
    pub fn push_rotated(&mut self, s: Sample, rot: Rotation) -> bool {
        self.push_with(s, Some(rot))
    }

    fn push_with(&mut self, s: Sample, rot: Option<Rotation>) -> bool {
        let (Some(slot), Some(r)) = (self.samples.get_mut(self.len), self.rotations.get_mut(self.len)) else {
            return false;
        };
        (*slot, *r) = (s, rot);
        self.len += 1;
        true
    }

    /// The solution of the first sample added since [`Self::clear`], on the
    /// model this workspace was built for, when the last [`Self::all_clear`]
    /// (or [`Self::clear_so_far`] since [`Self::clear`]) found that sample
    /// clear; with the sample (its t aside: the solve does not read it).
    pub fn first_clear(&self) -> Option<(&Sample, &Solution)> {
        self.first.as_ref().map(|sol| (&self.samples[0], sol))
    }

    /// Samples added since [`Self::clear`].
    pub fn len(&self) -> usize {
        self.len
    }

    /// The samples added since [`Self::clear`], in order.
    pub fn samples(&self) -> &[Sample] {
        &self.samples[..self.len]
    }

    /// Whether no sample was added since [`Self::clear`].
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Whether every sample added solves on `model` (the one it was built
    /// for) with no limit broken
    /// (what `cue_backup::clear` says of each, in order); allocation-free.
    pub fn all_clear(&mut self, model: &Platform) -> bool {
        (self.checked, self.first) = (0, None);
        self.clear_so_far(model, true)
    }

    /// [`Self::all_clear`] of the samples added since the last check (or
    /// [`Self::clear`]), [`LANES`] at a time: with `last`, all of them;
    /// without, only whole chunks (the rest waits for more samples), so
    /// that checking as samples come gives the chunks of checking them
    /// all at once. False at the first sample that fails (those after it
    /// then unchecked).
    pub fn clear_so_far(&mut self, model: &Platform, last: bool) -> bool {
        let end = if last { self.len } else { self.len - (self.len - self.checked) % LANES };
        let from = self.checked;
        self.checked = end;
        let (samples, rotations) = (&self.samples[from..end], &self.rotations[from..end]);
        for (k, (chunk, rots)) in samples.chunks(LANES).zip(rotations.chunks(LANES)).enumerate() {
            // A chunk is never longer than the window (LANES <= WINDOW_MAX).
            if solve_window(model, &mut self.window, chunk).is_err() {
                return false;
            }
            for (j, (s, rot)) in chunk.iter().zip(rots).enumerate() {
                match self.window.outcome(j) {
                    Ok(sol) if clear_limits_at(Simd::Avx2, model, &self.bends, &s.x, rot.as_ref(), sol) => {
                        if from == 0 && k == 0 && j == 0 {
                            self.first = Some(*sol);
                        }
                    }
                    _ => return false,
                }
            }
        }
        true
    }
}
