//! The window solver: the inverse dynamics of up to [`WINDOW_MAX`] samples
//! at once (a planner's window of future samples), each sample's answer bit
//! for bit the one [`crate::substructure::solve`] gives it.
//!
//! ```
//! use sgp_core::window::{solve_window, WindowWorkspace};
//! use sgp_core::{Case, Platform};
//!
//! let model = Platform::preset("tsai2000").unwrap();
//! let mut wws = WindowWorkspace::new(&model);
//! let samples = Case::new(1).unwrap().samples(201);
//! let solved = solve_window(&model, &mut wws, &samples[..32]).unwrap();
//! assert_eq!(solved, 32);
//! let tau = wws.outcome(5).unwrap().tau; // sample 5's actuator forces (N)
//! # assert!(tau[0].is_finite());
//! ```
//!
//! # Layout: by sample lane
//!
//! The single solve vectorizes across the six limbs (`crate::lanes`), but
//! its platform part is one sample's chain of dependent steps: the sums over
//! the limbs, the 6x6 Gauss-Jordan elimination with its pivot searches and
//! row swaps, the 1-norms, the checks; it waits on itself. The samples of a
//! window depend on nothing of each other, so the window is cut into chunks
//! of [`LANES`] = 8 consecutive samples and every quantity of a chunk is
//! stored by sample lane (structure of arrays: one `[f64; 8]` per quantity,
//! sample j of the chunk at index j; see `ChunkLanes`). Every step is then
//! a loop over the eight lanes with no branch, which the compiler runs on
//! SIMD registers, and the steps of eight samples overlap instead of waiting
//! on each other. The platform's motion is computed by lane, then the six
//! limbs (the limb loop outside, the lanes inside), then the 6x6 system,
//! `x[row][col]` with a lane array in each entry, and its inverse in place.
//!
//! The pivoting is per lane: each lane finds its own pivot row (the first
//! strictly larger |value|, as [`crate::inverse6::Inverse6::compute`] does)
//! and swaps it in by per-lane selects (a row that no lane takes is left
//! alone); the right-hand side takes the same swaps, which gives the P b
//! that `Inverse6::solve` gathers.
//!
//! The lane loops are compiled three times ([`Simd`]): portable (SSE2 on
//! x86_64, two lanes per instruction), AVX2 (four) and AVX-512 (eight),
//! chosen at run time; a [`WindowWorkspace`] runs AVX2 where the CPU has
//! it. Why it pays: with AVX2 a sample takes about 1,380 instructions
//! against 2,600 for the single solve (callgrind, case 1, windows of 32;
//! the single solve runs its own AVX2 build, four of its six limb lanes per
//! instruction, but its 6x6 elimination is one sample's chain of dependent
//! steps); the portable build takes about as many as the portable single
//! solve (both are two lanes wide) and gains only from the overlap. A last chunk of at most
//! [`SCALAR_TAIL`] samples is solved by the single solve instead: a chunk
//! costs the same however few of its lanes hold a sample. The last chunk of
//! more fills its empty lanes with copies of its first sample and writes
//! nothing for them.
//!
//! # Bit for bit
//!
//! Each lane does the floating-point operations of the single solve in the
//! same order (the comments name the function each step mirrors; a 3x3
//! matrix times a vector is summed as nalgebra's `gemv` sums it, left to
//! right), and Rust does not contract a * b + c into a fused multiply-add,
//! in any build (none enables FMA), so each lane gives the bits the scalar
//! code gives. The checks run in the same order with the same thresholds,
//! so each sample gets the same `Solution` or the same `SolveError` with
//! the same detail. Scalar per sample, by the single solve's own code: the
//! sines and cosines of the three angles (`RpyTrig::new`, library calls),
//! and, for a lane known to fail, the detail of its status ([`check_finite`]
//! for the first non-finite input, [`check_limb`] for the first failing
//! limb). A lane with a status still computes (on whatever its numbers
//! are) and its results are thrown away: lanes never mix, so it disturbs no
//! other sample. `tests/window.rs` and this module's tests hold every build
//! to that, sample by sample (a NaN detail, e.g. the condition number of an
//! overflowed system, is equal to any NaN: its payload is not a promise).
//!
//! Like the rest of the crate: a constant [`Platform`], a [`WindowWorkspace`]
//! built once from it, and [`solve_window`] writing into it without
//! allocating.

use nalgebra::Vector3;

use crate::kinematics::{check_finite, check_limb};
use crate::platform::{Platform, LIMBS};
use crate::rotation::RpyTrig;
use crate::status::{SolveError, MAX_CONDITION, MIN_LIMB_LENGTH, SIN_MIN_LIMB_TILT, SIN_MIN_PITCH_MARGIN};
use crate::substructure;
use crate::trajectory::Sample;
use crate::workspace::{Solution, Workspace};

pub use crate::lanes::Simd;
use pack::{Mask, F};

/// The largest window a [`WindowWorkspace`] holds (samples).
pub const WINDOW_MAX: usize = 64;

/// Samples per chunk: the lane count of every by-lane array.
pub const LANES: usize = 8;

/// A last chunk of at most this many samples is solved one sample at a
/// time by [`crate::substructure::solve`] itself: a chunk costs about as
/// much as five single solves however few of its lanes hold a sample.
pub const SCALAR_TAIL: usize = 4;

/// What one sample of a window got: its solution or why it has none.
pub type Outcome = Result<Solution, SolveError>;

/// A window longer than [`WINDOW_MAX`]: nothing was solved.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("a window of {len} samples is longer than the {max} a window workspace holds")]
pub struct WindowTooLong {
    /// The samples asked for.
    pub len: usize,
    /// [`WINDOW_MAX`].
    pub max: usize,
}

/// Everything [`solve_window`] writes: one outcome per sample of the last
/// window, and the chunk being solved. Built once (its only allocations);
/// every window reuses it.
#[derive(Debug, Clone)]
pub struct WindowWorkspace {
    /// Sample j's outcome at index j; the first `len` are the last window's.
    outcomes: Box<[Outcome]>,
    /// Samples in the last window.
    len: usize,
    /// The chunk being solved, by lane (reused chunk after chunk).
    chunk: Box<ChunkLanes>,
    /// The build that runs; always one that [`Simd::available`] accepts.
    simd: Simd,
    /// The single solve's workspace, for a short last chunk.
    ws: Workspace,
}

impl WindowWorkspace {
    /// A workspace for windows of up to [`WINDOW_MAX`] samples on `model`,
    /// running the build [`Simd::detect`] picks.
    pub fn new(model: &Platform) -> Self {
        let none = Err(SolveError::NonFiniteResult);
        Self {
            outcomes: vec![none; WINDOW_MAX].into_boxed_slice(),
            len: 0,
            chunk: Box::new(ChunkLanes::new()),
            simd: Simd::detect(),
            ws: Workspace::new(model),
        }
    }

    /// The build that runs.
    pub fn simd(&self) -> Simd {
        self.simd
    }

    /// Runs `simd` from now on; false (and no change) when this CPU does not
    /// have it.
    #[must_use]
    pub fn set_simd(&mut self, simd: Simd) -> bool {
        let ok = simd.available();
        if ok {
            self.simd = simd;
        }
        ok
    }

    /// Samples in the last window.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the last window was empty (or none was solved yet).
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Sample `j`'s outcome in the last window: exactly what
    /// [`crate::substructure::solve`] gives that sample (its
    /// `ws.solution()` on `Ok`). Panics when `j >= self.len()`.
    pub fn outcome(&self, j: usize) -> Result<&Solution, &SolveError> {
        self.outcomes()[j].as_ref()
    }

    /// Every outcome of the last window, in sample order.
    pub fn outcomes(&self) -> &[Outcome] {
        &self.outcomes[..self.len]
    }
}

/// Solves the inverse dynamics of every sample of `samples` (at most
/// [`WINDOW_MAX`]) into `wws`: sample j's outcome is
/// [`WindowWorkspace::outcome`]`(j)`, bit for bit what
/// [`crate::substructure::solve`] gives it. Returns how many solved.
/// Allocation-free.
pub fn solve_window(model: &Platform, wws: &mut WindowWorkspace, samples: &[Sample]) -> Result<usize, WindowTooLong> {
    let n = samples.len();
    if n > WINDOW_MAX {
        return Err(WindowTooLong { len: n, max: WINDOW_MAX });
    }
    wws.len = n;
    // Full chunks, and a last one of more than SCALAR_TAIL samples, by lane;
    // the rest one by one.
    let by_lane = if n % LANES > SCALAR_TAIL { n } else { n - n % LANES };
    let (lanes, tail) = samples.split_at(by_lane);
    let (out, tail_out) = wws.outcomes[..n].split_at_mut(by_lane);
    let chunk = &mut *wws.chunk;
    let mut solved = match wws.simd {
        _ if lanes.is_empty() => 0,
        // SAFETY: `wws.simd` is only ever a build this CPU runs
        // (`Simd::available`, checked by `new` and `set_simd`).
        #[cfg(target_arch = "x86_64")]
        Simd::Avx512 => unsafe { x86::solve_chunks_avx512(model, chunk, lanes, out) },
        // SAFETY: as above.
        #[cfg(target_arch = "x86_64")]
        Simd::Avx2 => unsafe { x86::solve_chunks_avx2(model, chunk, lanes, out) },
        _ => solve_chunks(model, chunk, lanes, out),
    };
    for (s, o) in tail.iter().zip(tail_out) {
        match substructure::solve(model, &mut wws.ws, s) {
            Ok(()) => {
                // Field by field: small copies stay inline (a whole
                // `Solution` is a `memcpy` call, which waits for the
                // solve's stores to land).
                let (sol, src) = (solution_slot(o), wws.ws.solution());
                (sol.tau, sol.d, sol.d_dot, sol.condition) = (src.tau, src.d, src.d_dot, src.condition);
                sol.lambda[..9].copy_from_slice(&src.lambda[..9]);
                sol.lambda[9..].copy_from_slice(&src.lambda[9..]);
                solved += 1;
            }
            Err(e) => *o = Err(e),
        }
    }
    Ok(solved)
}

/// The builds of [`solve_chunks`] for wider registers than the portable
/// one: the same source, compiled with more target features (not FMA: the
/// operations stay the same).
#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::*;

    #[target_feature(enable = "avx2")]
    pub(super) fn solve_chunks_avx2(
        model: &Platform,
        c: &mut ChunkLanes,
        samples: &[Sample],
        out: &mut [Outcome],
    ) -> usize {
        solve_chunks(model, c, samples, out)
    }

    #[target_feature(enable = "avx512f")]
    pub(super) fn solve_chunks_avx512(
        model: &Platform,
        c: &mut ChunkLanes,
        samples: &[Sample],
        out: &mut [Outcome],
    ) -> usize {
        solve_chunks(model, c, samples, out)
    }
}

/// The solution in `o`, to be overwritten field by field in place (`o`
/// becomes `Ok` first if it held an error): no copy of a whole `Solution`.
#[inline(always)]
fn solution_slot(o: &mut Outcome) -> &mut Solution {
    if o.is_err() {
        *o = Ok(Solution::default());
    }
    match o {
        Ok(sol) => sol,
        Err(_) => unreachable!("made Ok above"),
    }
}

/// Every chunk of `samples` into `out`; how many solved.
#[inline(always)]
fn solve_chunks(model: &Platform, c: &mut ChunkLanes, samples: &[Sample], out: &mut [Outcome]) -> usize {
    let mut solved = 0;
    for (chunk, out) in samples.chunks(LANES).zip(out.chunks_mut(LANES)) {
        solved += solve_chunk(model, c, chunk, out);
    }
    solved
}

/// Row and column count of the platform system.
const N: usize = LIMBS;

/// Everything a chunk computes, by lane.
#[derive(Debug, Clone)]
struct ChunkLanes {
    /// Each lane's first failure so far.
    status: [Option<SolveError>; LANES],
    /// The platform's motion.
    platform: PlatformLanes,
    /// The six limbs.
    limbs: [LimbLanes; LIMBS],
    /// The platform system (row-major; column i is [u_i; (r_i x u_i) /
    /// radius], dimensionless), inverted in place into X = (P A)^-1
    /// (`Inverse6`'s).
    x: [[F; N]; N],
    /// The system's right-hand side [N; N] (the moment rows divided by the
    /// radius), then P b.
    rhs: [F; N],
    /// The lanes where a pivot was zero or not finite.
    singular: Mask,
}

impl ChunkLanes {
    fn new() -> Self {
        let limb = LimbLanes {
            u: [F::ZERO; 3],
            column_sum: F::ZERO,
            ft: [F::ZERO; 3],
            torque: [F::ZERO; 3],
            gen_z: F::ZERO,
            d: F::ZERO,
            d_dot: F::ZERO,
            sin_theta: F::ZERO,
            cos_theta: F::ZERO,
        };
        Self {
            status: [None; LANES],
            platform: PlatformLanes {
                p: [F::ZERO; 3],
                v: [F::ZERO; 3],
                a: [F::ZERO; 3],
                rot: [F::ZERO; 9],
                omega: [F::ZERO; 3],
                alpha: [F::ZERO; 3],
                moment: [F::ZERO; 3],
            },
            limbs: [limb; LIMBS],
            x: [[F::ZERO; N]; N],
            rhs: [F::ZERO; N],
            singular: Mask::NONE,
        }
    }
}

/// Solves `samples` (1..=[`LANES`] of them) into `out`, one lane each, in
/// `c`; returns how many solved.
#[inline(always)]
fn solve_chunk(model: &Platform, c: &mut ChunkLanes, samples: &[Sample], out: &mut [Outcome]) -> usize {
    debug_assert!((1..=LANES).contains(&samples.len()) && out.len() == samples.len());
    platform_lanes(model, c, samples);
    for i in 0..LIMBS {
        limb_lanes(model, c, i);
    }
    check_limb_lanes(model, c, samples.len());
    right_hand_side(model, c);
    invert(c);
    finish(c, out)
}

/// The platform's motion of every lane, by lane.
#[derive(Debug, Clone, Copy)]
struct PlatformLanes {
    /// x_P, x_P', x_P'' (m, m/s, m/s^2).
    p: [F; 3],
    v: [F; 3],
    a: [F; 3],
    /// A_P, row-major.
    rot: [F; 9],
    /// omega and alpha in the world frame (rad/s, rad/s^2).
    omega: [F; 3],
    alpha: [F; 3],
    /// The platform's moment (N m).
    moment: [F; 3],
}

/// The platform's motion by lane (`kinematics::platform_motion`, the
/// world-frame rates of `kinematics::limb_kinematics` and the moment of
/// `substructure::solve`, with nalgebra's order of operations: a 3x3 times
/// a 3-vector sums its three products left to right), and into `c.status`
/// the input and pitch checks. Scalar per sample: the sines and cosines
/// (`RpyTrig::new`) and the detail of a non-finite input
/// ([`check_finite`]). Empty lanes copy the first sample.
#[inline(always)]
fn platform_lanes(model: &Platform, c: &mut ChunkLanes, samples: &[Sample]) {
    let n = samples.len();
    let (mut t, mut x, mut xd, mut xdd) = (F::ZERO, [F::ZERO; 6], [F::ZERO; 6], [F::ZERO; 6]);
    for j in 0..LANES {
        let s = &samples[if j < n { j } else { 0 }];
        t.0[j] = s.t;
        for k in 0..6 {
            (x[k].0[j], xd[k].0[j], xdd[k].0[j]) = (s.x[k], s.xd[k], s.xdd[k]);
        }
    }
    let mut finite = t.is_finite();
    for k in 0..6 {
        finite = finite & x[k].is_finite() & xd[k].is_finite() & xdd[k].is_finite();
    }
    let mut trig = [F::ZERO; 6];
    for j in 0..LANES {
        let tr = RpyTrig::new(&Vector3::new(x[3].0[j], x[4].0[j], x[5].0[j]));
        (trig[0].0[j], trig[1].0[j], trig[2].0[j]) = (tr.sx, tr.cx, tr.sy);
        (trig[3].0[j], trig[4].0[j], trig[5].0[j]) = (tr.cy, tr.sz, tr.cz);
    }
    let [sx, cx, sy, cy, sz, cz] = trig;
    // |pitch - (+-90 deg)| < margin  <=>  |cos(pitch)| < sin(margin).
    let pitch_singular = cy.abs().lt(SIN_MIN_PITCH_MARGIN);
    for j in 0..n {
        c.status[j] = if !finite.lane(j) {
            check_finite(&samples[j]).err()
        } else if pitch_singular.lane(j) {
            Some(SolveError::PitchSingular { pitch: x[4].0[j] })
        } else {
            None
        };
    }

    // `RpyTrig::matrix`, `rate_matrix`, `rate_matrix_dot`, row-major.
    let rot = [
        cz * cy,
        -sz * cx + cz * sy * sx,
        sz * sx + cz * sy * cx,
        sz * cy,
        cz * cx + sz * sy * sx,
        -cz * sx + sz * sy * cx,
        -sy,
        cy * sx,
        cy * cx,
    ];
    let (one, zero) = (F::splat(1.0), F::ZERO);
    let rate = [one, zero, -sy, zero, cx, sx * cy, zero, -sx, cx * cy];
    let dphi = [xd[3], xd[4], xd[5]];
    let ddphi = [xdd[3], xdd[4], xdd[5]];
    let (dx, dy) = (dphi[0], dphi[1]);
    let rate_dot = [
        zero,
        zero,
        -cy * dy,
        zero,
        -sx * dx,
        cx * cy * dx - sx * sy * dy,
        zero,
        -cx * dx,
        -sx * cy * dx - cx * sy * dy,
    ];
    // `motion_from_trig`: omega^(P), alpha^(P) (rad/s, rad/s^2).
    let omega = mat_vec(&rate, &dphi);
    let alpha = add3(mat_vec(&rate, &ddphi), mat_vec(&rate_dot, &dphi));
    // `substructure::solve`: A_P (I_P alpha + omega x I_P omega) (N m).
    let i = model.inertia();
    let inertia = [i[(0, 0)], i[(0, 1)], i[(0, 2)], i[(1, 0)], i[(1, 1)], i[(1, 2)], i[(2, 0)], i[(2, 1)], i[(2, 2)]];
    let i_omega = const_mat_vec(&inertia, &omega);
    let i_alpha = const_mat_vec(&inertia, &alpha);
    let [wx, wy, wz] = omega;
    let [iwx, iwy, iwz] = i_omega;
    let gyro = [wy * iwz - wz * iwy, wz * iwx - wx * iwz, wx * iwy - wy * iwx];
    let pl = &mut c.platform;
    pl.moment = mat_vec(&rot, &add3(i_alpha, gyro));
    // `limb_kinematics`: omega and alpha in the world frame.
    pl.omega = mat_vec(&rot, &omega);
    pl.alpha = mat_vec(&rot, &alpha);
    pl.p = [x[0], x[1], x[2]];
    pl.v = [xd[0], xd[1], xd[2]];
    pl.a = [xdd[0], xdd[1], xdd[2]];
    pl.rot = rot;
}

/// M v, M row-major by lane: each row's three products summed left to
/// right (nalgebra's `gemv` for a 3x3).
#[inline(always)]
fn mat_vec(m: &[F; 9], v: &[F; 3]) -> [F; 3] {
    let row = |r: usize| m[3 * r] * v[0] + m[3 * r + 1] * v[1] + m[3 * r + 2] * v[2];
    [row(0), row(1), row(2)]
}

/// [`mat_vec`] for a constant matrix.
#[inline(always)]
fn const_mat_vec(m: &[f64; 9], v: &[F; 3]) -> [F; 3] {
    let row = |r: usize| m[3 * r] * v[0] + m[3 * r + 1] * v[1] + m[3 * r + 2] * v[2];
    [row(0), row(1), row(2)]
}

/// a + b, component by component.
#[inline(always)]
fn add3(a: [F; 3], b: [F; 3]) -> [F; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// What limb i leaves for the platform system, by lane.
#[derive(Debug, Clone, Copy)]
struct LimbLanes {
    /// The limb's axis u_i.
    u: [F; 3],
    /// The |sum| of column i of the platform system.
    column_sum: F,
    /// The transverse part of F_i (N).
    ft: [F; 3],
    /// r_i x F_t,i (N m).
    torque: [F; 3],
    /// (M q'' + C q' + g)_d (N).
    gen_z: F,
    /// d_i (m), d_i' (m/s), sin(theta_i), cos(theta_i).
    d: F,
    d_dot: F,
    sin_theta: F,
    cos_theta: F,
}

/// By lane, limb `i`: kinematics (`kinematics::limb_kinematics`), dynamics
/// (`substructure::limb_dynamics`), column i of the system and the
/// right-hand side's terms (`substructure::solve`), the same operations in
/// the same order.
#[inline(always)]
fn limb_lanes(model: &Platform, ch: &mut ChunkLanes, i: usize) {
    let pl = &ch.platform;
    let [px, py, pz] = pl.p;
    let [vx, vy, vz] = pl.v;
    let [ax, ay, az] = pl.a;
    let [wx, wy, wz] = pl.omega;
    let [lx, ly, lz] = pl.alpha;
    let [m00, m01, m02, m10, m11, m12, m20, m21, m22] = pl.rot;
    let c = &model.limb_terms;
    let g = model.gravity();
    let inv_radius = 1.0 / model.radius();
    let (jp, base) = (&model.joint_lanes, &model.base_lanes);

    // r = A_P b_i; B = p + r; B' = v + w x r; B'' = a + alpha x r + w x (w x r).
    let (bx, by, bz) = (jp.x[i], jp.y[i], jp.z[i]);
    let rx = m00 * bx + m01 * by + m02 * bz;
    let ry = m10 * bx + m11 * by + m12 * bz;
    let rz = m20 * bx + m21 * by + m22 * bz;
    let (wrx, wry, wrz) = (wy * rz - wz * ry, wz * rx - wx * rz, wx * ry - wy * rx);
    let bdx = vx + wrx;
    let bdy = vy + wry;
    let bdz = vz + wrz;
    let bddx = ax + (ly * rz - lz * ry) + (wy * wrz - wz * wry);
    let bddy = ay + (lz * rx - lx * rz) + (wz * wrx - wx * wrz);
    let bddz = az + (lx * ry - ly * rx) + (wx * wry - wy * wrx);
    let ex = px + rx - base.x[i];
    let ey = py + ry - base.y[i];
    let ez = pz + rz - base.z[i];
    let h2 = ex * ex + ey * ey;
    let d = (h2 + ez * ez).sqrt();
    let h = h2.sqrt();
    let inv_d = 1.0 / d;
    let inv_dst = 1.0 / h;
    let (ux, uy, uz) = (ex * inv_d, ey * inv_d, ez * inv_d);
    let st = h * inv_d;
    let ct = uz;
    let (cp, sp) = (ex * inv_dst, ey * inv_dst);
    let (etx, ety, etz) = (cp * ct, sp * ct, -st);
    // e_phi = [-sp, cp, 0].
    let (epx, epy) = (-sp, cp);
    let d_dot = ux * bdx + uy * bdy + uz * bdz;
    let theta_dot = (etx * bdx + ety * bdy + etz * bdz) * inv_d;
    let phi_dot = (cp * bdy - sp * bdx) * inv_dst;
    let u_bdd = ux * bddx + uy * bddy + uz * bddz;
    let et_bdd = etx * bddx + ety * bddy + etz * bddz;
    let ep_bdd = cp * bddy - sp * bddx;
    let d_ddot = u_bdd + d * (theta_dot * theta_dot + st * st * phi_dot * phi_dot);
    let theta_ddot = (et_bdd - 2.0 * d_dot * theta_dot) * inv_d + st * ct * phi_dot * phi_dot;
    let phi_ddot = (ep_bdd - 2.0 * d_dot * st * phi_dot - 2.0 * d * ct * theta_dot * phi_dot) * inv_dst;

    // The limb's generalized forces and the transverse part of F_i.
    let (td, pd, dd) = (theta_dot, phi_dot, d_dot);
    let de = d - c.e2;
    let m2de = c.m2 * de;
    let m2de2 = m2de * de;
    let kx = c.kx0 + m2de2;
    let ky = c.ky0 + m2de2;
    let kxz = kx - c.iz;
    let s2 = st * st;
    let stct = st * ct;
    let mass = (ky, kx * s2 + c.iz * ct * ct, c.m2);
    let coriolis = (
        2.0 * m2de * dd * td - kxz * stct * pd * pd,
        (2.0 * m2de * dd * s2 + 2.0 * kxz * stct * td) * pd,
        -m2de * (td * td + s2 * pd * pd),
    );
    let gravity = (-(c.m1e1g + m2de * g) * st, 0.0, c.m2g * ct);
    let gen = (
        mass.0 * theta_ddot + coriolis.0 + gravity.0,
        mass.1 * phi_ddot + coriolis.1 + gravity.1,
        mass.2 * d_ddot + coriolis.2 + gravity.2,
    );
    let f_theta = -gen.0 * inv_d;
    let f_phi = -gen.1 * inv_dst;
    let ftx = etx * f_theta + epx * f_phi;
    let fty = ety * f_theta + epy * f_phi;
    let ftz = etz * f_theta;

    // Column i of the system, its |sum|, and the moment of the transverse force.
    let arm0 = (ry * uz - rz * uy) * inv_radius;
    let arm1 = (rz * ux - rx * uz) * inv_radius;
    let arm2 = (rx * uy - ry * ux) * inv_radius;
    (ch.x[0][i], ch.x[1][i], ch.x[2][i], ch.x[3][i], ch.x[4][i], ch.x[5][i]) = (ux, uy, uz, arm0, arm1, arm2);
    ch.limbs[i] = LimbLanes {
        u: [ux, uy, uz],
        column_sum: ux.abs() + uy.abs() + uz.abs() + arm0.abs() + arm1.abs() + arm2.abs(),
        ft: [ftx, fty, ftz],
        torque: [ry * ftz - rz * fty, rz * ftx - rx * ftz, rx * fty - ry * ftx],
        gen_z: gen.2,
        d,
        d_dot,
        sin_theta: st,
        cos_theta: ct,
    };
}

/// The limb checks (`kinematics::check_limbs`) of the first `n` lanes that
/// have no status yet: a mask of the lanes where some limb fails, then the
/// scalar check for that lane's first failure.
#[inline(always)]
fn check_limb_lanes(model: &Platform, c: &mut ChunkLanes, n: usize) {
    let (limbs, status) = (&c.limbs, &mut c.status);
    let stroke = model.stroke();
    let mut bad = Mask::NONE;
    for l in limbs {
        bad = bad | l.d.le(MIN_LIMB_LENGTH) | l.sin_theta.lt(SIN_MIN_LIMB_TILT);
        if let Some(s) = stroke {
            bad = bad | l.d.lt(s.min) | l.d.gt(s.max);
        }
    }
    if bad.any() {
        for j in 0..n {
            if status[j].is_none() && bad.lane(j) {
                status[j] = (0..LIMBS).find_map(|i| {
                    let l = &limbs[i];
                    check_limb(model, i, l.d.0[j], l.sin_theta.0[j], l.cos_theta.0[j]).err()
                });
            }
        }
    }
}

/// The right-hand side of the platform system [N; N] (the moment rows
/// divided by the radius), as `substructure::solve` sums it (in limb order,
/// from -0.0 as `Iterator::sum` does).
#[inline(always)]
fn right_hand_side(model: &Platform, c: &mut ChunkLanes) {
    let (pl, limbs) = (&c.platform, &c.limbs);
    let (m, g) = (model.mass(), model.gravity());
    let inv_radius = 1.0 / model.radius();
    let sum = |f: fn(&LimbLanes) -> F| {
        let mut acc = F::splat(-0.0);
        for l in limbs {
            acc = acc + f(l);
        }
        acc
    };
    let [ax, ay, az] = pl.a;
    let [mx, my, mz] = pl.moment;
    c.rhs = [
        m * ax - sum(|l| l.ft[0]),
        m * ay - sum(|l| l.ft[1]),
        m * (az + g) - sum(|l| l.ft[2]),
        (mx - sum(|l| l.torque[0])) * inv_radius,
        (my - sum(|l| l.torque[1])) * inv_radius,
        (mz - sum(|l| l.torque[2])) * inv_radius,
    ];
}

/// Gauss-Jordan in place with partial pivoting, every lane its own pivots
/// (`Inverse6::compute`, step by step); `c.rhs` takes the same row swaps and
/// becomes `Inverse6::solve`'s P b.
#[inline(always)]
fn invert(c: &mut ChunkLanes) {
    c.singular = Mask::NONE;
    eliminate::<0>(c);
    eliminate::<1>(c);
    eliminate::<2>(c);
    eliminate::<3>(c);
    eliminate::<4>(c);
    eliminate::<5>(c);
}

/// Step `K` of [`invert`]: turns column K of the pivot row's matrix into
/// column K of the inverse, in place, lane by lane.
#[inline(always)]
fn eliminate<const K: usize>(c: &mut ChunkLanes) {
    let (x, rhs) = (&mut c.x, &mut c.rhs);
    // The pivot row: the first strictly larger |value| below row K.
    let mut p = F::splat(K as f64);
    let mut max = x[K][K].abs();
    for i in K + 1..N {
        let v = x[i][K].abs();
        let larger = v.gt_lanes(max);
        max = larger.select(v, max);
        p = larger.select(F::splat(i as f64), p);
    }
    c.singular = c.singular | !(max.gt(0.0) & max.is_finite());
    // Swap rows p and K, lane by lane (at most one i is p); a row no lane
    // takes is left alone.
    for i in K + 1..N {
        let here = p.eq(i as f64);
        if here.any() {
            for col in 0..N {
                let (a, b) = (x[K][col], x[i][col]);
                x[K][col] = here.select(b, a);
                x[i][col] = here.select(a, b);
            }
            let (a, b) = (rhs[K], rhs[i]);
            rhs[K] = here.select(b, a);
            rhs[i] = here.select(a, b);
        }
    }
    let s = 1.0 / x[K][K];
    // Row K / pivot, with s where the pivot was.
    x[K][K] = F::splat(1.0);
    let mut pk = x[K];
    for v in pk.iter_mut() {
        *v = *v * s;
    }
    x[K] = pk;
    // Every other row loses its column-K multiple of row K; its column K
    // becomes -m s.
    for i in 0..N {
        if i != K {
            let mi = x[i][K];
            x[i][K] = F::ZERO;
            for col in 0..N {
                x[i][col] = x[i][col] - mi * pk[col];
            }
        }
    }
}

/// The condition number, the axial forces X (P b), tau and lambda, and each
/// lane's outcome into `out` (its first failure in the single solve's
/// order); returns how many solved.
#[inline(always)]
fn finish(c: &ChunkLanes, out: &mut [Outcome]) -> usize {
    let (limbs, x, pb) = (&c.limbs, &c.x, &c.rhs);
    // ||system||_1 ||X||_1 (`substructure::solve`, `inverse6::norm1`).
    let system_norm = limbs.iter().fold(F::ZERO, |worst, l| worst.max(l.column_sum));
    let mut sums = [F::ZERO; N];
    for row in x {
        for col in 0..N {
            sums[col] = sums[col] + row[col].abs();
        }
    }
    let mut inverse_norm = F::ZERO;
    for s in sums {
        inverse_norm = inverse_norm.max(s);
    }
    let condition = system_norm * inverse_norm;
    let ill = condition.is_nan() | condition.gt(MAX_CONDITION);

    // X (P b), summed from -0.0 (`Inverse6::solve`).
    let mut axial = [F::splat(-0.0); N];
    for r in 0..N {
        for col in 0..N {
            axial[r] = axial[r] + x[r][col] * pb[col];
        }
    }
    let mut tau = [F::ZERO; LIMBS];
    let mut lambda = [F::ZERO; 3 * LIMBS];
    for i in 0..LIMBS {
        let l = &limbs[i];
        tau[i] = l.gen_z + axial[i];
        for k in 0..3 {
            lambda[3 * i + k] = l.ft[k] + l.u[k] * axial[i];
        }
    }
    let mut finite = Mask::ALL;
    for i in 0..LIMBS {
        let fin = lambda[3 * i].is_finite() & lambda[3 * i + 1].is_finite() & lambda[3 * i + 2].is_finite();
        finite = finite & fin & tau[i].is_finite();
    }

    let mut solved = 0;
    for (j, o) in out.iter_mut().enumerate() {
        let failure = if let Some(e) = c.status[j] {
            Some(e)
        } else if c.singular.lane(j) {
            Some(SolveError::SingularPose { condition: f64::INFINITY })
        } else if ill.lane(j) {
            Some(SolveError::SingularPose { condition: condition.0[j] })
        } else if !finite.lane(j) {
            Some(SolveError::NonFiniteResult)
        } else {
            None
        };
        if let Some(e) = failure {
            *o = Err(e);
            continue;
        }
        solved += 1;
        let sol = solution_slot(o);
        sol.condition = condition.0[j];
        for i in 0..LIMBS {
            (sol.tau[i], sol.d[i], sol.d_dot[i]) = (tau[i].0[j], limbs[i].d.0[j], limbs[i].d_dot.0[j]);
        }
        for k in 0..3 * LIMBS {
            sol.lambda[k] = lambda[k].0[j];
        }
    }
    solved
}

/// The by-lane number [`F`] (one `f64` per sample lane of a chunk) and its
/// [`Mask`], with the operators the solver uses: each one lane by lane,
/// exactly the scalar operation in every lane. A mask lane is all ones or
/// all zeros (as SIMD compares give them), so that a select is three
/// bitwise operations.
mod pack {
    use super::LANES;
    use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

    /// One `f64` per lane.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub(super) struct F(pub(super) [f64; LANES]);

    /// One all-ones (true) or all-zeros (false) `u64` per lane.
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    pub(super) struct Mask([u64; LANES]);

    #[inline(always)]
    fn map(a: F, f: impl Fn(f64) -> f64) -> F {
        let mut r = a.0;
        for v in r.iter_mut() {
            *v = f(*v);
        }
        F(r)
    }

    #[inline(always)]
    fn zip(a: F, b: F, f: impl Fn(f64, f64) -> f64) -> F {
        let mut r = a.0;
        for j in 0..LANES {
            r[j] = f(r[j], b.0[j]);
        }
        F(r)
    }

    #[inline(always)]
    fn test(a: F, b: F, f: impl Fn(f64, f64) -> bool) -> Mask {
        let mut r = [0; LANES];
        for j in 0..LANES {
            r[j] = if f(a.0[j], b.0[j]) { u64::MAX } else { 0 };
        }
        Mask(r)
    }

    impl F {
        /// Every lane zero.
        pub(super) const ZERO: F = F([0.0; LANES]);

        /// `v` in every lane.
        #[inline(always)]
        pub(super) fn splat(v: f64) -> F {
            F([v; LANES])
        }

        #[inline(always)]
        pub(super) fn abs(self) -> F {
            map(self, f64::abs)
        }

        #[inline(always)]
        pub(super) fn sqrt(self) -> F {
            map(self, f64::sqrt)
        }

        /// `f64::max` lane by lane (NaN loses).
        #[inline(always)]
        pub(super) fn max(self, o: F) -> F {
            zip(self, o, f64::max)
        }

        #[inline(always)]
        pub(super) fn lt(self, v: f64) -> Mask {
            test(self, F::splat(v), |a, b| a < b)
        }

        #[inline(always)]
        pub(super) fn le(self, v: f64) -> Mask {
            test(self, F::splat(v), |a, b| a <= b)
        }

        #[inline(always)]
        pub(super) fn gt(self, v: f64) -> Mask {
            test(self, F::splat(v), |a, b| a > b)
        }

        #[inline(always)]
        pub(super) fn eq(self, v: f64) -> Mask {
            test(self, F::splat(v), |a, b| a == b)
        }

        /// self > o, lane by lane.
        #[inline(always)]
        pub(super) fn gt_lanes(self, o: F) -> Mask {
            test(self, o, |a, b| a > b)
        }

        /// `f64::is_finite`, as v - v == 0 (NaN for an infinity or a NaN):
        /// one subtraction and one compare per register, where the
        /// compiler turns |v| < infinity into integer tests lane by lane.
        #[inline(always)]
        #[allow(clippy::eq_op)]
        pub(super) fn is_finite(self) -> Mask {
            (self - self).eq(0.0)
        }

        /// `f64::is_nan`: v != v.
        #[inline(always)]
        pub(super) fn is_nan(self) -> Mask {
            test(self, self, |a, b| a != b)
        }
    }

    impl Mask {
        /// No lane.
        pub(super) const NONE: Mask = Mask([0; LANES]);
        /// Every lane.
        pub(super) const ALL: Mask = Mask([u64::MAX; LANES]);

        /// `a` where set, `b` elsewhere.
        #[inline(always)]
        pub(super) fn select(self, a: F, b: F) -> F {
            let mut r = b.0;
            for j in 0..LANES {
                r[j] = if self.0[j] != 0 { a.0[j] } else { b.0[j] };
            }
            F(r)
        }

        /// Whether lane `j` is set.
        #[inline(always)]
        pub(super) fn lane(self, j: usize) -> bool {
            self.0[j] != 0
        }

        /// Whether any lane is set.
        #[inline(always)]
        pub(super) fn any(self) -> bool {
            self.0.iter().fold(0, |a, &m| a | m) != 0
        }
    }

    macro_rules! binary {
        ($($tr:ident $f:ident $op:tt),*) => {$(
            impl $tr for F {
                type Output = F;
                #[inline(always)]
                fn $f(self, o: F) -> F {
                    zip(self, o, |a, b| a $op b)
                }
            }
            impl $tr<f64> for F {
                type Output = F;
                #[inline(always)]
                fn $f(self, o: f64) -> F {
                    map(self, |a| a $op o)
                }
            }
            impl $tr<F> for f64 {
                type Output = F;
                #[inline(always)]
                fn $f(self, o: F) -> F {
                    map(o, |b| self $op b)
                }
            }
        )*};
    }
    binary!(Add add +, Sub sub -, Mul mul *, Div div /);

    impl Neg for F {
        type Output = F;
        #[inline(always)]
        fn neg(self) -> F {
            map(self, |a| -a)
        }
    }

    macro_rules! logic {
        ($($tr:ident $f:ident $op:tt),*) => {$(
            impl $tr for Mask {
                type Output = Mask;
                #[inline(always)]
                fn $f(self, o: Mask) -> Mask {
                    let mut r = self.0;
                    for j in 0..LANES {
                        r[j] $op o.0[j];
                    }
                    Mask(r)
                }
            }
        )*};
    }
    logic!(BitAnd bitand &=, BitOr bitor |=);

    impl Not for Mask {
        type Output = Mask;
        #[inline(always)]
        fn not(self) -> Mask {
            Mask(self.0.map(|m| !m))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::inverse6::{Inverse6, Mat6};

    /// A small deterministic generator (xorshift64*).
    struct Rng(u64);

    impl Rng {
        fn next(&mut self) -> u64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
        }

        /// An integer in -k..=k, as f64.
        fn small(&mut self, k: u64) -> f64 {
            (self.next() % (2 * k + 1)) as f64 - k as f64
        }
    }

    /// Matrices whose pivot columns hold equal |values| (small integers,
    /// signed copies of one row, permutations), exactly singular ones, ones
    /// with NaN or an infinity, and plain random ones.
    fn matrices() -> Vec<Mat6> {
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
        let mut all = Vec::new();
        for case in 0..4000 {
            let mut a = [[0.0; N]; N];
            for row in a.iter_mut() {
                for v in row.iter_mut() {
                    *v = match case % 4 {
                        0 => rng.small(1),
                        1 => rng.small(2),
                        2 => rng.small(1) * 0.5 + rng.small(1) * 0.25,
                        _ => (rng.next() >> 11) as f64 / (1u64 << 53) as f64 - 0.5,
                    };
                }
            }
            match case % 13 {
                // Rows equal up to sign: every pivot search sees ties.
                3 => {
                    for r in 1..N {
                        let sign = if rng.next().is_multiple_of(2) { 1.0 } else { -1.0 };
                        for c in 0..N {
                            a[r][c] = sign * a[0][c] + if r == c { 1.0 } else { 0.0 };
                        }
                    }
                }
                5 => a[4] = a[1],
                7 => a[(rng.next() % 6) as usize][(rng.next() % 6) as usize] = f64::NAN,
                11 => a[(rng.next() % 6) as usize][(rng.next() % 6) as usize] = f64::NEG_INFINITY,
                _ => {}
            }
            all.push(a);
        }
        // A permutation with +-2: every diagonal entry zero.
        let mut p = [[0.0; N]; N];
        for i in 0..N {
            p[i][(i + 1) % N] = if i % 2 == 0 { 2.0 } else { -2.0 };
        }
        all.push(p);
        all
    }

    /// The lane-wise elimination against `Inverse6` on [`LANES`] matrices at
    /// once (a different one in each lane): the same singular verdict and,
    /// where it inverts, the same X = (P A)^-1 and P b bit for bit, so the
    /// same pivots, ties included.
    #[test]
    fn lane_elimination_pivots_like_inverse6() {
        let all = matrices();
        let mut c = ChunkLanes::new();
        let (mut inverted, mut singular, mut ties) = (0, 0, 0);
        for group in all.chunks(LANES) {
            for j in 0..LANES {
                let a = &group[j % group.len()];
                for r in 0..N {
                    for col in 0..N {
                        c.x[r][col].0[j] = a[r][col];
                    }
                    c.rhs[r].0[j] = (r + 1) as f64 * 10.0 + j as f64;
                }
            }
            invert(&mut c);
            for (j, a) in group.iter().enumerate() {
                ties += usize::from(
                    (0..N).any(|col| (0..N).any(|r| (r + 1..N).any(|s| a[r][col].abs() == a[s][col].abs()))),
                );
                let mut inv = Inverse6::default();
                let ok = inv.compute(a);
                assert_eq!(!ok, c.singular.lane(j), "singular verdict of {a:?}");
                if !ok {
                    singular += 1;
                    continue;
                }
                inverted += 1;
                let (x, perm) = inv.parts();
                for r in 0..N {
                    for col in 0..N {
                        assert_eq!(x[r][col].to_bits(), c.x[r][col].0[j].to_bits(), "X[{r}][{col}] of {a:?}");
                    }
                    let b = (perm[r] + 1) as f64 * 10.0 + j as f64;
                    assert_eq!(b.to_bits(), c.rhs[r].0[j].to_bits(), "(P b)[{r}] of {a:?}");
                }
            }
        }
        println!("{inverted} inverted, {singular} singular, {ties} with equal |values| in a column");
        assert!(inverted > 2000 && singular > 300 && ties > 2000);
    }
}
