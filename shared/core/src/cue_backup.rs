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
//!
//! The walk of the brake law between the solved samples (up to a thousand
//! states at 1 kHz) runs the eight double integrators of the four axes on
//! two AVX2 registers where the CPU has it ([`Backup::tail`]): the same
//! operations lane by lane, so the same samples to the bit as the state by
//! state walk of [`Backup::brake`] and [`Backup::advance`] (tested).
//!
//! The tail's samples after the plan's are built by
//! [`axes_sample_lanes`] (`HeadFrame::sample_lanes`: the sines and cosines
//! by `sincos::sin_cos3` on SIMD lanes, within an ulp of the library's,
//! none different on the tests' random plans): they are checked, never
//! emitted, and an ulp is far inside the tightened model's margin, which
//! covers the samples between the solved ones. The plan's own sample, the
//! one emitted, is built by the library ([`axes_sample`]) as the step
//! emits it, so the check of the emitted sample on the model itself
//! ([`emitted_clear`], flag `breach`) reuses its solve.

use crate::cue_envelope::HeadFrame;
use crate::cue_mpc::{advance_state, brake_input, brake_time, in_invariant_set, AxisBounds};
use crate::cue_tail::{clear_limits, Bends, Rotation, TailWorkspace};
use crate::lanes::Simd;
use crate::platform::Platform;
use crate::substructure;
use crate::trajectory::Sample;
use crate::window::LANES;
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
    let (p, ang) = axes_motion(s, u);
    frame.sample(t, p, ang)
}

/// [`axes_sample`] by [`HeadFrame::sample_lanes`] (the sines and cosines
/// on SIMD lanes, within an ulp of the library's), with its rotation: the
/// brake tail's samples after the plan's, checked and never emitted.
pub fn axes_sample_lanes(frame: &HeadFrame, t: f64, s: &States, u: &Inputs) -> (Sample, Rotation) {
    let (p, ang) = axes_motion(s, u);
    frame.sample_lanes(t, p, ang)
}

/// The head's translation and the angles (pose, rate, acceleration) of the
/// axes' states and inputs, as [`HeadFrame::sample`] takes them.
#[inline(always)]
fn axes_motion(s: &States, u: &Inputs) -> ([[f64; 3]; 3], [[f64; 3]; 3]) {
    let [x, y, z, yaw] = s;
    let p = [[x[0], y[0], z[0]], [x[1], y[1], z[1]], [u[0][0], u[1][0], u[2][0]]];
    let ang = [[y[2], -x[2], yaw[0]], [y[3], -x[3], yaw[1]], [u[1][1], -u[0][1], u[3][0]]];
    (p, ang)
}

/// Whether `s` solves on `model` with no limit broken (allocation-free):
/// `limits::check`'s answer, by [`clear_limits`] (no arc tangents).
pub fn clear(model: &Platform, ws: &mut Workspace, s: &Sample) -> bool {
    clear_by(model, &Bends::new(model), ws, s)
}

/// [`clear`] with `model`'s [`Bends`] given (built once by the caller).
fn clear_by(model: &Platform, bends: &Bends, ws: &mut Workspace, s: &Sample) -> bool {
    substructure::solve(model, ws, s).is_ok() && clear_limits(model, bends, &s.x, ws.solution())
}

/// [`clear`] of an emitted sample `s` on `model` (the model itself, flag
/// `breach`), reusing `tw`'s solve of the same sample where there is one:
/// when the last check of `tw` found its first sample (the plan's own)
/// clear and `s` is that sample (x, x', x'' the same to the bit), its
/// solution is `model`'s too (`tw` is built for `model` with its stroke
/// and limits tightened, the geometry and inertia the same: the same
/// solution to the bit, tested), so only what differs is checked: the limb
/// lengths against `model`'s stroke (the solve's one check that depends on
/// it) and `model`'s limits ([`clear_limits`]). The same answer as
/// [`clear`], without a second solve of the sample. `bends` are
/// `Bends::new(model)`, built once by the caller (not per step).
pub fn emitted_clear(model: &Platform, bends: &Bends, ws: &mut Workspace, tw: &TailWorkspace, s: &Sample) -> bool {
    match tw.first_clear() {
        Some((first, sol)) if first.same_motion_bits(s) => {
            let in_stroke = model.stroke().is_none_or(|st| sol.d.iter().all(|d| (st.min..=st.max).contains(d)));
            in_stroke && clear_limits(model, bends, &s.x, sol)
        }
        _ => clear_by(model, bends, ws, s),
    }
}

/// The safe and the reach bounds of the four axes and the brake law
/// (built by [`Backup::new`], whose walk's constants come from them).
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
    /// The walk's constants by lane.
    walk: WalkBounds,
    /// Whether the walk runs its AVX2 build.
    avx2: bool,
}

impl Backup {
    /// The check of `reach` plans with fallback `safe` at step `dt` (s).
    pub fn new(safe: [AxisBounds; 4], reach: [AxisBounds; 4], dt: f64) -> Self {
        let stride = ((TAIL_SPACING / dt).round() as usize).max(1);
        let walk = WalkBounds::new(&safe, &reach, dt);
        Self { safe, reach, dt, stride, walk, avx2: Simd::detect() != Simd::Portable }
    }

    /// The same with the walk of the tail on `simd`'s build: AVX2 for
    /// [`Simd::Avx2`] and [`Simd::Avx512`] where this CPU has it, else the
    /// portable one (the same samples, bit for bit; for the tests).
    pub fn with_simd(mut self, simd: Simd) -> Self {
        self.avx2 = simd != Simd::Portable && Simd::Avx2.available();
        self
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
    /// the samples of [`Self::tail`] collected in `tw`, each chunk of
    /// [`LANES`] solved and checked (`cue_tail`) as soon as the walk has
    /// collected it, so that a plan refused by a sample stops walking at
    /// the first chunk that fails (the same answer as collecting them all
    /// first: false when the tail is too long or any sample fails). `tw`'s
    /// first solution ([`TailWorkspace::first_clear`]) is kept when the
    /// plan's own sample is clear, whatever the samples after it (as
    /// [`TailWorkspace::all_clear`] keeps it), unless the walk was found too long.
    pub fn verified(
        &self,
        model: &Platform,
        tw: &mut TailWorkspace,
        frame: &HeadFrame,
        s: &States,
        u: &Inputs,
    ) -> bool {
        self.collect(Some(model), frame, tw, s, u)
    }

    /// The samples [`Self::verified`] checks, into `tw`: the sample of
    /// state `s` with input `u`, then from the state after it the brake
    /// law at the reach's accelerations, every [`Self::stride`]-th sample,
    /// until the state is in the safe set or at rest (the pose held, its
    /// sample added). False when that takes more than [`MAX_TAIL_SOLVES`]
    /// samples (the plan is refused: `tw` then holds the first ones).
    pub fn tail(&self, frame: &HeadFrame, tw: &mut TailWorkspace, s: &States, u: &Inputs) -> bool {
        self.collect(None, frame, tw, s, u)
    }

    /// [`Self::tail`], and with `model` [`Self::verified`]: the walk runs
    /// until it has collected the points that fill `tw`'s chunk of
    /// [`LANES`] (the plan's sample is the first chunk's first), their
    /// samples are built, and with `model` the chunk is checked; then on.
    fn collect(
        &self,
        model: Option<&Platform>,
        frame: &HeadFrame,
        tw: &mut TailWorkspace,
        s: &States,
        u: &Inputs,
    ) -> bool {
        tw.clear();
        tw.push(axes_sample(frame, 0.0, s, u));
        let mut walker = Walker::new(&self.advance(s, u));
        let mut points = [Point::default(); LANES];
        loop {
            let room = LANES - tw.len() % LANES;
            let (stop, n) = self.walk(&mut walker, &mut points[..room]);
            for pt in &points[..n] {
                let (s, rot) = axes_sample_lanes(frame, 0.0, &pt.states(), &pt.inputs());
                tw.push_rotated(s, rot);
            }
            match (stop, model) {
                (Stop::TooLong, _) => return false,
                (Stop::Full, Some(m)) if !tw.clear_so_far(m, false) => return false,
                (Stop::Full, _) => {}
                (Stop::Ended, Some(m)) => return tw.clear_so_far(m, true),
                (Stop::Ended, None) => return true,
            }
        }
    }

    /// The walk from `w` until `out` is full or the walk ends, on the
    /// build [`Self::with_simd`] picked: its stop and the points written.
    fn walk(&self, w: &mut Walker, out: &mut [Point]) -> (Stop, usize) {
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: `avx2` is true only where this CPU has AVX2 (`Simd::detect`, in `new`).
            return unsafe { walk_avx2(self, w, out) };
        }
        walk(self, w, out)
    }
}

/// A point of the walk whose sample the tail checks, by lane as the walk
/// holds it (lane 2 i axis i's translation, 2 i + 1 its tilt): p, v (m or
/// rad, m/s or rad/s) and the brake law's accelerations a there (m/s^2 or
/// rad/s^2; zero at rest, the pose held).
#[derive(Debug, Clone, Copy, Default)]
struct Point {
    p: Lanes,
    v: Lanes,
    a: Lanes,
}

impl Point {
    fn new(st: &States, u: &Inputs) -> Self {
        let lane = |f: &dyn Fn(usize, usize) -> f64| -> Lanes { std::array::from_fn(|l| f(l / 2, l % 2)) };
        Self { p: lane(&|i, j| st[i][2 * j]), v: lane(&|i, j| st[i][2 * j + 1]), a: lane(&|i, j| u[i][j]) }
    }

    fn states(&self) -> States {
        std::array::from_fn(|i| [self.p[2 * i], self.v[2 * i], self.p[2 * i + 1], self.v[2 * i + 1]])
    }

    fn inputs(&self) -> Inputs {
        std::array::from_fn(|i| [self.a[2 * i], self.a[2 * i + 1]])
    }
}

/// Where a walk stopped: the points asked for written (more to walk), the
/// tail ended (in the safe set, or at rest with the pose held written),
/// or too long (more than [`MAX_TAIL_SOLVES`] points).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Stop {
    Full,
    Ended,
    TooLong,
}

/// The walk's state between its stops: the axes' states by lane (as
/// [`Point`]), the points written and the states to the next one.
#[derive(Debug, Clone, Copy)]
struct Walker {
    p: Lanes,
    v: Lanes,
    solves: usize,
    until: usize,
}

impl Walker {
    fn new(st: &States) -> Self {
        let pt = Point::new(st, &[[0.0; 2]; 4]);
        Self { p: pt.p, v: pt.v, solves: 0, until: 0 }
    }
}

/// The brake law's walk by lane: lane 2 i is axis i's translation (p, v),
/// lane 2 i + 1 its tilt (theta, omega).
const LANES8: usize = 8;
type Lanes = [f64; LANES8];

/// The constants of the walk by lane (see [`Backup::verified`]): the safe
/// set's test as [`in_invariant_set`] makes it and the reach's
/// accelerations of the brake law.
#[derive(Debug, Clone, Copy, PartialEq)]
struct WalkBounds {
    /// |p|, |v| bounds of the safe set times `in_invariant_set`'s 1 + 1e-9.
    p_tol: Lanes,
    v_tol: Lanes,
    /// Its v_max and a_max (a_max 1 where a_max <= 0: the braking room is not tested there).
    v_max: Lanes,
    a_max: Lanes,
    /// Whether the braking room is not tested (a_max <= 0).
    no_room: [bool; LANES8],
    /// The reach's |a|, |alpha| (the brake law outside the safe set).
    reach: Lanes,
    /// The reciprocals of the brake law's time constants there
    /// (`cue_mpc::brake_time`), and of dt, as `cue_mpc::brake_rate` rounds them.
    inv_tau: Lanes,
    inv_dt: f64,
    /// The rate at or below which it stops in one step (`cue_mpc::brake_rate`).
    stop: Lanes,
}

impl WalkBounds {
    fn new(safe: &[AxisBounds; 4], reach: &[AxisBounds; 4], dt: f64) -> Self {
        // As `in_invariant_set`: bounds compared with a relative 1e-9.
        let tol = 1.0 + 1e-9;
        let lane = |f: &dyn Fn(&AxisBounds, bool) -> f64, b: &[AxisBounds; 4]| -> Lanes {
            std::array::from_fn(|l| f(&b[l / 2], l % 2 == 1))
        };
        let p = |b: &AxisBounds, tilt: bool| if tilt { b.tilt } else { b.p };
        let v = |b: &AxisBounds, tilt: bool| if tilt { b.tilt_rate } else { b.v };
        let a = |b: &AxisBounds, tilt: bool| if tilt { b.tilt_acc } else { b.a };
        let a_safe = lane(&a, safe);
        let a_reach = lane(&a, reach);
        let tau = lane(&|b, t| brake_time(v(b, t), a(b, t), dt), reach);
        Self {
            p_tol: lane(&|b, t| p(b, t) * tol, safe),
            v_tol: lane(&|b, t| v(b, t) * tol, safe),
            v_max: lane(&v, safe),
            a_max: a_safe.map(|a| if a <= 0.0 { 1.0 } else { a }),
            no_room: a_safe.map(|a| a <= 0.0),
            reach: a_reach,
            inv_tau: tau.map(|t| 1.0 / t),
            inv_dt: 1.0 / dt,
            stop: std::array::from_fn(|l| a_reach[l] * dt * dt / tau[l]),
        }
    }
}

/// The tail's points after the plan's into `out` from `w`, one state at a
/// time: [`Backup::in_safe`], [`Backup::brake`] (the reach's
/// accelerations: outside the safe set), [`Backup::advance`]; stopped when
/// `out` is full (`w` then holds the state after the last point), the
/// tail ends, or it is too long.
fn walk(b: &Backup, w: &mut Walker, out: &mut [Point]) -> (Stop, usize) {
    let mut st = Point { p: w.p, v: w.v, a: [0.0; LANES8] }.states();
    let mut n = 0;
    loop {
        if b.in_safe(&st) {
            return (Stop::Ended, n);
        }
        if st.iter().all(|a| a[1].abs() <= 1e-12 && a[3].abs() <= 1e-12) {
            out[n] = Point::new(&st, &[[0.0; 2]; 4]);
            return (Stop::Ended, n + 1);
        }
        // Outside the safe set: the brake law at the reach's accelerations.
        let ub: Inputs = std::array::from_fn(|i| brake_input(&st[i], &b.reach[i], b.dt));
        if w.until == 0 {
            // A longer tail is refused, whatever its samples.
            if w.solves == MAX_TAIL_SOLVES {
                return (Stop::TooLong, n);
            }
            out[n] = Point::new(&st, &ub);
            n += 1;
            w.solves += 1;
            w.until = b.stride;
        }
        w.until -= 1;
        st = b.advance(&st, &ub);
        if n == out.len() {
            let pt = Point::new(&st, &ub);
            (w.p, w.v) = (pt.p, pt.v);
            return (Stop::Full, n);
        }
    }
}

/// [`walk`] on AVX2 registers: the eight double integrators of the four
/// axes by lane (lane 2 i + j of `p`, `v`: axis i's translation for j = 0,
/// its tilt for j = 1), two registers each, every operation of
/// [`in_invariant_set`], [`brake_input`] and [`advance_state`] lane by lane
/// in the same order (no FMA: the same bits), the brake law's quotient a
/// product by the reciprocal (`cue_mpc::brake_rate`'s), the braking room's only
/// where the bounds of p and v hold, and no test of the safe set or the
/// rest while some lane's |v| is above both bounds (then neither holds).
/// The brake law is computed on every lane every state, saturated or
/// not, its clamp by max and min: the selects that took a saturated lane's
/// answer and products from the bound cost more than they saved (12 %
/// fewer cycles in the walk without them, `docs/cueing.md` section 10,
/// "The step's cost").
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn walk_avx2(b: &Backup, wk: &mut Walker, out: &mut [Point]) -> (Stop, usize) {
    use std::arch::x86_64::*;
    let w = &b.walk;
    let lanes = |f: &dyn Fn(usize) -> f64| -> [__m256d; 2] {
        [0, 1].map(|h| _mm256_setr_pd(f(4 * h), f(4 * h + 1), f(4 * h + 2), f(4 * h + 3)))
    };
    let mut p = lanes(&|l| wk.p[l]);
    let mut v = lanes(&|l| wk.v[l]);
    let [p_tol, v_tol, v_max, a_max, reach, inv_tau, stop] =
        [w.p_tol, w.v_tol, w.v_max, w.a_max, w.reach, w.inv_tau, w.stop].map(|x| lanes(&|l| x[l]));
    let inv_dt = _mm256_set1_pd(w.inv_dt);
    let no_room = lanes(&|l| if w.no_room[l] { f64::from_bits(u64::MAX) } else { 0.0 });
    let sign = _mm256_set1_pd(-0.0);
    let (dt, half, rest) = (_mm256_set1_pd(b.dt), _mm256_set1_pd(0.5), _mm256_set1_pd(1e-12));
    let moving_above = v_tol.map(|t| _mm256_max_pd(t, rest));
    let (lo, minus_inv_tau) = (reach.map(|r| _mm256_xor_pd(r, sign)), inv_tau.map(|r| _mm256_xor_pd(r, sign)));
    let minus_inv_dt = _mm256_xor_pd(inv_dt, sign);
    let unpack = |x: &[__m256d; 2]| -> [f64; 8] {
        let mut out = [0.0; 8];
        // SAFETY: `out` holds eight doubles, two registers' worth.
        unsafe {
            _mm256_storeu_pd(out.as_mut_ptr(), x[0]);
            _mm256_storeu_pd(out.as_mut_ptr().add(4), x[1]);
        }
        out
    };
    let all = |m: [__m256d; 2]| _mm256_movemask_pd(_mm256_and_pd(m[0], m[1])) == 0xf;
    let mut n = 0;
    loop {
        let va = v.map(|v| _mm256_andnot_pd(sign, v));
        // A lane with |v| > max(v_tol, rest) (or NaN) is neither in the
        // safe set nor at rest: then every lane's tests are skipped.
        let moving = [0, 1].map(|h| _mm256_cmp_pd::<_CMP_NLE_UQ>(va[h], moving_above[h]));
        if _mm256_movemask_pd(_mm256_or_pd(moving[0], moving[1])) == 0 {
            // in_invariant_set: |p| <= p_tol, |v| <= v_tol and, where tested,
            // |p + v v_max / a_max| <= p_tol, on every lane.
            let bounded = [0, 1].map(|h| {
                let pa = _mm256_andnot_pd(sign, p[h]);
                _mm256_and_pd(_mm256_cmp_pd::<_CMP_LE_OQ>(pa, p_tol[h]), _mm256_cmp_pd::<_CMP_LE_OQ>(va[h], v_tol[h]))
            });
            if all(bounded) {
                let room = [0, 1].map(|h| {
                    let q = _mm256_add_pd(p[h], _mm256_div_pd(_mm256_mul_pd(v[h], v_max[h]), a_max[h]));
                    let ok = _mm256_cmp_pd::<_CMP_LE_OQ>(_mm256_andnot_pd(sign, q), p_tol[h]);
                    _mm256_or_pd(ok, no_room[h])
                });
                if all(room) {
                    return (Stop::Ended, n);
                }
            }
            if all([0, 1].map(|h| _mm256_cmp_pd::<_CMP_LE_OQ>(va[h], rest))) {
                out[n] = Point { p: unpack(&p), v: unpack(&v), a: [0.0; LANES8] };
                return (Stop::Ended, n + 1);
            }
        }
        // brake_rate: clamp(-v (1 / tau), -reach, reach), tau dt where
        // |v| <= stop (-v where v = +-0: -v times a positive reciprocal).
        // -v by is v (-by), rounding being symmetric (LLVM selects the
        // reciprocal and takes one product), the clamp by max(lo, x) and
        // min(hi, x), which give x where x is NaN, as `f64::clamp` (no
        // compares and selects for it).
        // With a dt (`adt`) and 0.5 a dt dt (`add`) for the advance.
        let mut a = [_mm256_setzero_pd(); 2];
        let (mut adt, mut add) = ([_mm256_setzero_pd(); 2], [_mm256_setzero_pd(); 2]);
        for h in 0..2 {
            let now = _mm256_cmp_pd::<_CMP_LE_OQ>(va[h], stop[h]);
            let x = _mm256_blendv_pd(_mm256_mul_pd(v[h], minus_inv_tau[h]), _mm256_mul_pd(v[h], minus_inv_dt), now);
            a[h] = _mm256_min_pd(reach[h], _mm256_max_pd(lo[h], x));
            adt[h] = _mm256_mul_pd(a[h], dt);
            add[h] = _mm256_mul_pd(_mm256_mul_pd(_mm256_mul_pd(half, a[h]), dt), dt);
        }
        if wk.until == 0 {
            // A longer tail is refused, whatever its samples.
            if wk.solves == MAX_TAIL_SOLVES {
                return (Stop::TooLong, n);
            }
            out[n] = Point { p: unpack(&p), v: unpack(&v), a: unpack(&a) };
            n += 1;
            wk.solves += 1;
            wk.until = b.stride;
        }
        wk.until -= 1;
        // advance_state: p + v dt + 0.5 a dt dt, v + a dt.
        for h in 0..2 {
            let drift = _mm256_add_pd(p[h], _mm256_mul_pd(v[h], dt));
            p[h] = _mm256_add_pd(drift, add[h]);
            v[h] = _mm256_add_pd(v[h], adt[h]);
        }
        if n == out.len() {
            (wk.p, wk.v) = (unpack(&p), unpack(&v));
            return (Stop::Full, n);
        }
    }
}
