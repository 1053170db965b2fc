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
//! # Files
//!
//! This file drives the chunks (the workspace, [`solve_window`], the
//! builds); `window/motion.rs` holds the platform motion and the limbs by
//! lane, `window/system.rs` the platform system (right-hand side,
//! elimination, outcomes), `window/pack.rs` the by-lane number. The per-limb
//! arithmetic is the single solve's own, generic over `crate::lanes::Real`
//! (`kinematics::limb_motion`, `substructure::limb_equations`,
//! `rotation::rpy_entries`), so there is one copy of it.
//!
//! Like the rest of the crate: a constant [`Platform`], a [`WindowWorkspace`]
//! built once from it, and [`solve_window`] writing into it without
//! allocating.

use crate::platform::{Platform, LIMBS};
use crate::status::SolveError;
use crate::substructure;
use crate::trajectory::Sample;
use crate::workspace::{Solution, Workspace};

pub use crate::lanes::Simd;
use motion::{check_limb_lanes, limb_lanes, platform_lanes, LimbLanes, PlatformLanes};
use pack::{Mask, F};
use system::{finish, invert, right_hand_side};

mod motion;
mod pack;
mod system;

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

    /// `solve_chunks` compiled with the target feature `$feature`.
    macro_rules! build {
        ($name:ident, $feature:literal) => {
            #[target_feature(enable = $feature)]
            pub(super) fn $name(
                model: &Platform,
                c: &mut ChunkLanes,
                samples: &[Sample],
                out: &mut [Outcome],
            ) -> usize {
                solve_chunks(model, c, samples, out)
            }
        };
    }

    build!(solve_chunks_avx2, "avx2");
    build!(solve_chunks_avx512, "avx512f");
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
