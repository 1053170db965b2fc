//! A small dense strictly convex quadratic program with a fixed Hessian and
//! fixed constraint matrix, solved exactly by the dual active-set method:
//!
//! ```text
//! min_u  1/2 u^T H u + f^T u   subject to   G u <= h
//! ```
//!
//! H (n x n, symmetric positive definite) and G (m x n) are given once
//! ([`DualQp::new`] factors H and forms the dual Hessian M = G H^-1 G^T);
//! each [`DualQp::solve`] takes a new f and h. The dual problem
//!
//! ```text
//! min_{lambda >= 0}  1/2 lambda^T M lambda + d^T lambda,   d = h - G u0,   u0 = -H^-1 f
//! ```
//!
//! is a non-negative least-squares problem (M = B^T B with B = L^-1 G^T, H = L L^T),
//! solved by Lawson and Hanson's active-set algorithm (Solving Least Squares
//! Problems, 1974, ch. 23; the same method as Goldfarb and Idnani's dual
//! QP in its simplest form): finite, exact to rounding, and warm-started
//! from the previous call's active set (its rows whose multipliers are
//! still positive). The primal answer is
//! u = u0 - H^-1 G^T lambda. This is the model-predictive cueing's solver
//! (`cue_mpc`); it allocates only in `new`.
//!
//! On an ill-conditioned H that difference cancels large terms (u0 is
//! large along H's soft directions), and its rounding can leave the
//! answer outside a row by more than [`FEASIBILITY_TOL`] although the
//! problem is feasible. Such an answer is corrected before it is refused
//! (`DualQp::correct_primal`): the active rows' residual measured from u
//! itself, removed by the dual's own steps (a row whose multiplier crosses
//! zero leaving the active set), then, where u still exceeds a row, the
//! loop again from the active set and those rows ([`PRIMAL_PASSES`]).
//! Every answer the check passes at once keeps its bits. Random feasible
//! problems at condition number 1e7 were refused 12 times in 2,000 before
//! and once after, at 1e8 242 and 11 times (`tests/cue_qp.rs`,
//! `an_ill_conditioned_hessian_is_solved_not_refused`); desk6's braking
//! and slalom at 1 kHz plan every sample with the full QP now (2 and 4
//! samples relaxed before: `tests/cueing.rs`).

use std::cmp::Ordering;

use crate::lanes::Simd;

/// Why a QP has no answer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum QpError {
    /// H is not symmetric positive definite (`new`).
    #[error("the Hessian is not positive definite")]
    NotPositiveDefinite,
    /// The constraints admit no point (the dual is unbounded), or the active
    /// set grew dependent: no answer within the iteration cap, or none that
    /// meets every row to [`FEASIBILITY_TOL`] after its corrections.
    #[error("the constraints admit no point")]
    Infeasible,
}

/// The dual's diagonal regularization, relative to its largest diagonal entry.
pub const REGULARIZATION: f64 = 1e-12;

/// Outer rounds per variable before a problem counts as infeasible.
const MAX_ROUNDS_PER_VARIABLE: usize = 3;

/// Refinement steps of the active multipliers at most (see `refine`).
pub const REFINE_STEPS: usize = 4;

/// How far the answer may exceed a row, relative to the largest |h|.
pub const FEASIBILITY_TOL: f64 = 1e-7;

/// Corrections of a refused primal answer at most, per pass (see
/// `DualQp::correct_primal`).
pub const PRIMAL_STEPS: usize = 4;

/// Passes of the dual loop after the first, each warm-started from the
/// last one's active set and the rows its corrected answer exceeded, before
/// a problem whose answer exceeds a row counts as infeasible.
pub const PRIMAL_PASSES: usize = 2;

/// The workspace of one QP shape (see the module doc). A clone keeps the
/// room of the active-set lists (a derived clone would not: `Vec::clone`
/// allocates the length only), so that a cloned workspace, like the daemon's
/// one per client, never allocates when its set grows.
#[derive(Debug)]
pub struct DualQp {
    n: usize,
    m: usize,
    /// H^-1 (n x n, row-major).
    hinv: Vec<f64>,
    /// (H^-1)^T (n x n, row-major), for H^-1 f by [`add_columns`].
    hinv_t: Vec<f64>,
    /// H^-1 G^T (n x m, row-major).
    hinv_gt: Vec<f64>,
    /// M = G H^-1 G^T (m x m, row-major).
    mm: Vec<f64>,
    /// M^T (m x m, row-major: row c is column c of M), so that the dual
    /// gradient's sums run down contiguous memory (M is symmetric only to
    /// rounding: the copy keeps M's own bits).
    mt: Vec<f64>,
    /// G^T (n x m, row-major), for the sums over the rows.
    gt: Vec<f64>,
    /// Per column c of G (row c of `gt`): its first row with a nonzero
    /// entry (m when none). The rows before it are exact zeros, whose
    /// products the sums over the rows skip (see [`Self::solve`]).
    gt_start: Vec<usize>,
    /// Zeros (max(m, n)): every column from its first row, the plain sums.
    no_start: Vec<usize>,
    /// (H^-1 G^T)^T (m x n, row-major), for the primal answer.
    hinv_gt_t: Vec<f64>,
    /// Per row: the running sums of the dual gradient, then of G u.
    acc: Vec<f64>,
    /// G u0 of this solve (m), for the rows' check when u = u0 (see
    /// [`Self::solve`]).
    gu0: Vec<f64>,
    /// The free (active) set of the dual, in the order added.
    free: Vec<usize>,
    /// The active set of the last answer (the next call's warm start).
    warm: Vec<usize>,
    lam: Vec<f64>,
    d: Vec<f64>,
    u0: Vec<f64>,
    u: Vec<f64>,
    z: Vec<f64>,
    /// The Cholesky factor of M_FF (lower, stride m): its first `factored`
    /// rows are those of the free set's first `factored` rows (a row of the
    /// factor depends only on the rows before it, so a grown set keeps
    /// them and a shrunk one keeps those before the first row removed).
    chol: Vec<f64>,
    factored: usize,
    /// The forward substitution L y = -d_F of [`Self::free_solve`]: its
    /// first `forward` rows are the current free set's in this solve.
    fwd: Vec<f64>,
    forward: usize,
    /// Rows found dependent on the free set in this solve (not tried again).
    skip: Vec<bool>,
    /// Whether a row is in the free set.
    in_free: Vec<bool>,
    /// The dual gradient of the rows that may enter ([`entering`]).
    w: Vec<f64>,
    /// The rows whose multiplier is not zero (room for m).
    nonzero: Vec<usize>,
    /// Rows of the last active set the warm start dropped in the last call.
    dropped: usize,
    /// Refinement steps taken in the last call (see [`Self::refine`]).
    refined: usize,
    /// Corrections of the primal answer in the last call (see
    /// [`Self::correct_primal`]).
    corrected: usize,
    /// Largest |M_ii|, the scale of the tolerances.
    scale: f64,
    /// Whether the CPU runs [`add_columns`]'s AVX2 build.
    avx2: bool,
    /// Whether [`Self::solve`] takes its shortcuts (the same answer to the
    /// bit: [`Self::with_shortcuts`]).
    shortcuts: bool,
    /// Whether G and H^-1 G^T are finite (a skipped term is then a zero
    /// wherever the vector it multiplies is finite).
    finite: bool,
}

impl Clone for DualQp {
    fn clone(&self) -> Self {
        let with_room = |v: &Vec<usize>| {
            let mut c = Vec::with_capacity(self.m.max(v.capacity()));
            c.extend_from_slice(v);
            c
        };
        Self {
            n: self.n,
            m: self.m,
            hinv: self.hinv.clone(),
            hinv_t: self.hinv_t.clone(),
            hinv_gt: self.hinv_gt.clone(),
            mm: self.mm.clone(),
            mt: self.mt.clone(),
            gt: self.gt.clone(),
            gt_start: self.gt_start.clone(),
            no_start: self.no_start.clone(),
            hinv_gt_t: self.hinv_gt_t.clone(),
            acc: self.acc.clone(),
            gu0: self.gu0.clone(),
            free: with_room(&self.free),
            warm: with_room(&self.warm),
            lam: self.lam.clone(),
            d: self.d.clone(),
            u0: self.u0.clone(),
            u: self.u.clone(),
            z: self.z.clone(),
            chol: self.chol.clone(),
            factored: self.factored,
            fwd: self.fwd.clone(),
            forward: self.forward,
            skip: self.skip.clone(),
            in_free: self.in_free.clone(),
            w: self.w.clone(),
            nonzero: with_room(&self.nonzero),
            dropped: self.dropped,
            refined: self.refined,
            corrected: self.corrected,
            scale: self.scale,
            avx2: self.avx2,
            shortcuts: self.shortcuts,
            finite: self.finite,
        }
    }
}

/// Rows `from..k` of the Cholesky factor of the k x k symmetric matrix
/// `a(i, j)` into `l` (lower, row-major, stride `stride`), rows `..from`
/// already there; `Err(i)` when row i shows it is not positive definite to
/// `tol` (rows `..i` are then the factor's).
fn cholesky(
    a: impl Fn(usize, usize) -> f64,
    from: usize,
    k: usize,
    l: &mut [f64],
    stride: usize,
    tol: f64,
) -> Result<(), usize> {
    for i in from..k {
        for j in 0..=i {
            let mut s = a(i, j);
            for p in 0..j {
                s -= l[i * stride + p] * l[j * stride + p];
            }
            if i == j {
                if s <= tol {
                    return Err(i);
                }
                l[i * stride + i] = s.sqrt();
            } else {
                l[i * stride + j] = s / l[j * stride + j];
            }
        }
    }
    Ok(())
}

/// Solves L L^T x = b in place (L from [`cholesky`], k x k of stride `stride`).
fn chol_solve(l: &[f64], stride: usize, k: usize, x: &mut [f64]) {
    forward_solve(l, stride, 0, k, x);
    back_solve(l, stride, k, x);
}

/// Rows `from..k` of L y = b in place (rows `..from` of `x` already y's).
fn forward_solve(l: &[f64], stride: usize, from: usize, k: usize, x: &mut [f64]) {
    for i in from..k {
        let mut s = x[i];
        for p in 0..i {
            s -= l[i * stride + p] * x[p];
        }
        x[i] = s / l[i * stride + i];
    }
}

/// L^T x = y in place.
fn back_solve(l: &[f64], stride: usize, k: usize, x: &mut [f64]) {
    for i in (0..k).rev() {
        let mut s = x[i];
        for p in i + 1..k {
            s -= l[p * stride + i] * x[p];
        }
        x[i] = s / l[i * stride + i];
    }
}

/// The columns a sum over the rows takes, in order (run over once per tile).
trait Cols: Iterator<Item = usize> + Clone {}
impl<I: Iterator<Item = usize> + Clone> Cols for I {}

/// `acc[r] += a[c * m + r] * x[c]` for every r from `start[c]` on, over c
/// in `cols` in order (a: row-major, stride m = acc.len()): the sums of a
/// matrix-vector product term by term in the order `Iterator::sum` adds
/// them, with the rows side by side (they vectorize; each row's sum keeps
/// its bits). `start[c]` 0 gives every term; a larger one skips terms
/// whose entry a[c * m + r] is an exact zero (see [`DualQp::solve`] for
/// when that keeps the sum's bits). With `avx2`, the AVX2 build (four rows
/// per instruction; no FMA, so the same operations and bits); with
/// `tiled`, [`add_tiles`] (the same bits), else one column at a time.
fn add_columns(avx2: bool, tiled: bool, acc: &mut [f64], a: &[f64], x: &[f64], cols: impl Cols, start: &[usize]) {
    #[cfg(target_arch = "x86_64")]
    if avx2 {
        // SAFETY: `avx2` is true only where the CPU has AVX2
        // (`Simd::detect()`, in `DualQp::new`: AVX2 or portable).
        return unsafe { add_columns_avx2(tiled, acc, a, x, cols, start) };
    }
    let _ = avx2;
    add_columns_lanes(tiled, acc, a, x, cols, start);
}

/// [`add_columns_lanes`] compiled with AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn add_columns_avx2(tiled: bool, acc: &mut [f64], a: &[f64], x: &[f64], cols: impl Cols, start: &[usize]) {
    add_columns_lanes(tiled, acc, a, x, cols, start);
}

/// The loops of [`add_columns`].
#[inline(always)]
fn add_columns_lanes(tiled: bool, acc: &mut [f64], a: &[f64], x: &[f64], cols: impl Cols, start: &[usize]) {
    if tiled {
        return add_tiles(acc, a, x, cols, start);
    }
    let m = acc.len();
    for c in cols {
        let (col, xc, from) = (&a[c * m..(c + 1) * m], x[c], start[c].min(m));
        for (s, &v) in acc[from..].iter_mut().zip(&col[from..]) {
            *s += v * xc;
        }
    }
}

/// Rows of [`add_columns`] summed together in registers (four AVX2 ones).
const TILE: usize = 16;

/// [`add_columns`] with the rows in tiles of [`TILE`], then the rows left
/// (fewer than a tile) in one tile of their own, whose sums stay in
/// registers over the columns (each row's terms in column order, as one
/// column at a time adds them: the same bits), a column skipped in a tile
/// wholly before its `start` and taken in full in a tile it starts in (the
/// terms before `start` are the plain sum's). The rows left in one tile,
/// not in fours one after another: a sum of n rows (n < 16: u0 = -H^-1 f
/// and H^-1 G^T lambda) is then one pass over the columns whose chains of
/// additions interleave, not n / 4 chains in turn.
#[inline(always)]
fn add_tiles(acc: &mut [f64], a: &[f64], x: &[f64], cols: impl Cols, start: &[usize]) {
    let m = acc.len();
    let big = m - m % TILE;
    add_tiles_of::<TILE>(&mut acc[..big], 0, m, a, x, cols.clone(), start);
    let rest = &mut acc[big..];
    // One monomorphization per count of rows left (1 to 15).
    macro_rules! rest_tile {
        ($($t:literal)*) => {
            match rest.len() {
                $($t => add_tiles_of::<$t>(rest, big, m, a, x, cols, start),)*
                _ => {}
            }
        };
    }
    rest_tile!(1 2 3 4 5 6 7 8 9 10 11 12 13 14 15);
}

/// The tiles of `T` rows of [`add_tiles`]: `acc` holds rows `r0..` (a
/// whole number of tiles) of the sums over columns of stride `m`.
#[inline(always)]
fn add_tiles_of<const T: usize>(
    acc: &mut [f64],
    r0: usize,
    m: usize,
    a: &[f64],
    x: &[f64],
    cols: impl Cols,
    start: &[usize],
) {
    for (t, tile) in acc.chunks_exact_mut(T).enumerate() {
        let r = r0 + t * T;
        let mut sum: [f64; T] = (&*tile).try_into().expect("a tile");
        for c in cols.clone() {
            if start[c] >= r + T {
                continue;
            }
            let (col, xc): (&[f64; T], f64) = (a[c * m + r..][..T].try_into().expect("a tile"), x[c]);
            for (s, &v) in sum.iter_mut().zip(col) {
                *s += v * xc;
            }
        }
        tile.copy_from_slice(&sum);
    }
}

/// The row that enters the free set: the first r out of neither list of
/// `out` (the rows skipped, the free set) whose
/// dual gradient d_r + acc_r is the least, when that is below -`tol`. One
/// row at a time, or (`fast`) the gradients into `w` (+inf where out),
/// their least in four lanes (a minimum is exact in any order; a NaN never
/// replaces a value, as it never compares below one), then the first row
/// that has it: the same row.
#[inline(always)]
fn entering(fast: bool, d: &[f64], acc: &[f64], out: [&[bool]; 2], tol: f64, w: &mut [f64]) -> Option<usize> {
    let m = acc.len();
    let [skip, in_free] = out;
    if !fast {
        let mut best = (None, -tol);
        for r in 0..m {
            if skip[r] | in_free[r] {
                continue;
            }
            let w = d[r] + acc[r];
            if w < best.1 {
                best = (Some(r), w);
            }
        }
        return best.0;
    }
    let w = &mut w[..m];
    let rows = w.iter_mut().zip(&d[..m]).zip(acc).zip(&skip[..m]).zip(&in_free[..m]);
    for ((((w, &d), &s), &skip), &in_free) in rows {
        *w = if skip | in_free { f64::INFINITY } else { d + s };
    }
    let less = |a: f64, b: f64| if b < a { b } else { a };
    let mut lanes = [f64::INFINITY; 4];
    let mut chunks = w.chunks_exact(4);
    for c in &mut chunks {
        for (l, &v) in lanes.iter_mut().zip(c) {
            *l = less(*l, v);
        }
    }
    let least = chunks.remainder().iter().chain(&lanes).fold(f64::INFINITY, |a, &v| less(a, v));
    if least < -tol {
        w.iter().position(|&v| v == least)
    } else {
        None
    }
}

/// The rows `c` of `lam[c] != 0` in order into `rows` (cleared first; room
/// for every row, so it never allocates): per eight rows one mask of the
/// eight tests (no branch per row: it vectorizes), then its set bits in
/// order; the same list as `filter`.
#[inline(always)]
fn nonzero_rows(lam: &[f64], rows: &mut Vec<usize>) {
    rows.clear();
    let mut chunks = lam.chunks_exact(8);
    let mut base = 0;
    for c in &mut chunks {
        let mut mask = c.iter().enumerate().fold(0u32, |mask, (i, &v)| mask | (u32::from(v != 0.0) << i));
        while mask != 0 {
            rows.push(base + mask.trailing_zeros() as usize);
            mask &= mask - 1;
        }
        base += 8;
    }
    rows.extend(chunks.remainder().iter().enumerate().filter(|(_, &v)| v != 0.0).map(|(i, _)| base + i));
}

/// The largest |v_i| (0 for none; NaNs ignored, as `f64::max` ignores
/// them), in four lanes: a maximum is exact in any order, and of values
/// that are all +0 or more (|v| never gives -0) it has one answer, so the
/// lanes give the fold's bits in a quarter of its chain of dependent
/// comparisons (each QP takes two, of its m rows).
#[inline(always)]
fn largest_abs(v: &[f64]) -> f64 {
    let more = |a: f64, b: f64| if b > a { b } else { a };
    let mut lanes = [0.0f64; 4];
    let mut chunks = v.chunks_exact(4);
    for c in &mut chunks {
        for (l, &x) in lanes.iter_mut().zip(c) {
            *l = more(*l, x.abs());
        }
    }
    chunks.remainder().iter().map(|x| x.abs()).chain(lanes).fold(0.0, more)
}

/// Whether a sum of `sums` that ends zero (of either sign, as a sum with
/// terms skipped may end: see [`DualQp::solve`]) is subtracted from an
/// operand of `from` where the zero's sign shows: x - (+0) and x - (-0)
/// are both x for a finite x that is not zero, so only a zero or
/// non-finite x needs the plain sum's sign.
///
/// Every pair is tested (no early exit, no branch per pair: the loop
/// vectorizes), the same verdict as a search that stops at the first.
#[inline(always)]
fn zero_sign_matters(sums: &[f64], from: &[f64]) -> bool {
    sums.iter().zip(from).fold(false, |any, (&s, &x)| any | ((s == 0.0) & ((x == 0.0) | !x.is_finite())))
}

impl DualQp {
    /// The QP of Hessian `h` (n x n, row-major) and constraint matrix `g`
    /// (m x n, row-major).
    pub fn new(h: &[f64], n: usize, g: &[f64], m: usize) -> Result<Self, QpError> {
        assert!(h.len() == n * n && g.len() == m * n, "shapes");
        let mut l = vec![0.0; n * n];
        let hscale = (0..n).map(|i| h[i * n + i].abs()).fold(0.0, f64::max);
        let sym = |i: usize, j: usize| 0.5 * (h[i * n + j] + h[j * n + i]);
        if cholesky(sym, 0, n, &mut l, n, 1e-14 * hscale.max(f64::MIN_POSITIVE)).is_err() {
            return Err(QpError::NotPositiveDefinite);
        }
        let mut hinv = vec![0.0; n * n];
        let mut col = vec![0.0; n];
        for j in 0..n {
            col.fill(0.0);
            col[j] = 1.0;
            chol_solve(&l, n, n, &mut col);
            for i in 0..n {
                hinv[i * n + j] = col[i];
            }
        }
        let mut hinv_gt = vec![0.0; n * m];
        for i in 0..n {
            for r in 0..m {
                hinv_gt[i * m + r] = (0..n).map(|p| hinv[i * n + p] * g[r * n + p]).sum();
            }
        }
        let mut mm = vec![0.0; m * m];
        for r in 0..m {
            for c in 0..m {
                mm[r * m + c] = (0..n).map(|p| g[r * n + p] * hinv_gt[p * m + c]).sum();
            }
        }
        let scale = (0..m).map(|i| mm[i * m + i]).fold(0.0, f64::max).max(f64::MIN_POSITIVE);
        // M is only semidefinite (m > n rows): a diagonal of REGULARIZATION
        // times its scale makes every M_FF definite, so the entering row's
        // multiplier is positive and the active set never cycles; it lets a
        // row be exceeded by REGULARIZATION * scale * lambda at most.
        for i in 0..m {
            mm[i * m + i] += REGULARIZATION * scale;
        }
        let transpose = |a: &[f64], rows: usize, cols: usize| -> Vec<f64> {
            let mut t = vec![0.0; rows * cols];
            for r in 0..rows {
                for c in 0..cols {
                    t[c * rows + r] = a[r * cols + c];
                }
            }
            t
        };
        let gt_start = (0..n).map(|c| (0..m).find(|&r| g[r * n + c] != 0.0).unwrap_or(m)).collect();
        let finite = g.iter().chain(&hinv_gt).all(|v| v.is_finite());
        Ok(Self {
            n,
            m,
            hinv_t: transpose(&hinv, n, n),
            hinv,
            mt: transpose(&mm, m, m),
            gt: transpose(g, m, n),
            gt_start,
            no_start: vec![0; m.max(n)],
            hinv_gt_t: transpose(&hinv_gt, n, m),
            acc: vec![0.0; m.max(n)],
            gu0: vec![0.0; m],
            hinv_gt,
            mm,
            free: Vec::with_capacity(m),
            warm: Vec::with_capacity(m),
            lam: vec![0.0; m],
            d: vec![0.0; m],
            u0: vec![0.0; n],
            u: vec![0.0; n],
            z: vec![0.0; m],
            chol: vec![0.0; m * m],
            factored: 0,
            fwd: vec![0.0; m],
            forward: 0,
            skip: vec![false; m],
            in_free: vec![false; m],
            w: vec![0.0; m],
            nonzero: Vec::with_capacity(m),
            dropped: 0,
            refined: 0,
            corrected: 0,
            scale,
            avx2: Simd::detect() != Simd::Portable,
            shortcuts: true,
            finite,
        })
    }

    /// The same QP with [`Self::solve`]'s shortcuts on (the default) or
    /// off: the factor of the warm start kept from the last call, the
    /// sums over the rows without G's leading zeros and H^-1 G^T lambda
    /// over the rows whose multiplier is not zero, the sums over the rows
    /// in tiles held in registers ([`add_tiles`]). Each gives the same
    /// answer to the bit (the tests compare both).
    pub fn with_shortcuts(mut self, on: bool) -> Self {
        self.shortcuts = on;
        self
    }

    /// The same QP with its sums over the rows on `simd`'s build: AVX2 for
    /// [`Simd::Avx2`] and [`Simd::Avx512`] where this CPU has it, else the
    /// portable one (the same bits; for the tests).
    pub fn with_simd(mut self, simd: Simd) -> Self {
        self.avx2 = simd != Simd::Portable && Simd::Avx2.available();
        self
    }

    /// Variables.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Constraint rows.
    pub fn m(&self) -> usize {
        self.m
    }

    /// Forgets the warm start.
    pub fn reset(&mut self) {
        self.warm.clear();
        self.factored = 0;
    }

    /// Rows active (multiplier > 0) in the last answer.
    pub fn active(&self) -> usize {
        self.warm.len()
    }

    /// The rows active in the last answer, in the order they entered (the
    /// next call's warm start; empty after [`Self::reset`] and after a
    /// refusal by the dual's loop; after one by the rows' check, the active
    /// set of the answer refused).
    pub fn active_rows(&self) -> &[usize] {
        &self.warm
    }

    /// Rows of the last active set that the last call's warm start dropped
    /// (their multipliers no longer positive, or dependent).
    pub fn warm_dropped(&self) -> usize {
        self.dropped
    }

    /// Refinement steps (solves with the factor) the last call took, at most
    /// [`REFINE_STEPS`]: none where no row is active or the residual is
    /// already at rounding (see [`Self::solve`]).
    pub fn refine_steps(&self) -> usize {
        self.refined
    }

    /// Corrections of a refused primal answer the last call took (steps
    /// of [`Self::correct_primal`], over all its passes): none unless
    /// rounding on an ill-conditioned H left the dual's answer outside a
    /// row (see [`PRIMAL_STEPS`], [`PRIMAL_PASSES`]).
    pub fn primal_corrections(&self) -> usize {
        self.corrected
    }

    /// The multipliers of the last answer (one per row, >= 0).
    pub fn multipliers(&self) -> &[f64] {
        &self.lam
    }

    /// Solves M_FF z_F = -d_F for the current free set into `self.z[..k]`;
    /// false when M_FF is not positive definite (dependent rows).
    ///
    /// With the shortcuts the forward substitution's first rows are kept
    /// from the last call ([`Self::forward`]): y_i depends only on the
    /// factor's rows up to i and d of the free set's rows up to i, which
    /// a call keeps where it keeps the factor's rows (and d within a
    /// solve), so only the rows after them are substituted: the same
    /// operations on the same values as substituting all, the same bits.
    fn free_solve(&mut self) -> bool {
        let k = self.free.len();
        if !self.shortcuts {
            self.forward = 0;
        }
        if !self.factor() {
            return false;
        }
        let from = self.forward.min(k);
        for i in from..k {
            self.fwd[i] = -self.d[self.free[i]];
        }
        forward_solve(&self.chol, self.m, from, k, &mut self.fwd);
        self.forward = k;
        self.z[..k].copy_from_slice(&self.fwd[..k]);
        back_solve(&self.chol, self.m, k, &mut self.z[..k]);
        true
    }

    /// Factors M_FF (regularized) into `self.chol`, the rows not already
    /// there; false when not positive definite (dependent rows).
    fn factor(&mut self) -> bool {
        let (m, free, mm) = (self.m, &self.free, &self.mm);
        let k = free.len();
        let from = self.factored.min(k);
        // The forward substitution's rows past the factor's kept ones are stale.
        self.forward = self.forward.min(from);
        match cholesky(|i, j| mm[free[i] * m + free[j]], from, k, &mut self.chol, m, 0.5 * REGULARIZATION * self.scale)
        {
            Ok(()) => {
                self.factored = k;
                true
            }
            Err(i) => {
                self.factored = i;
                false
            }
        }
    }

    /// Iterative refinement of the free multipliers toward the solution of
    /// the unregularized M_FF lambda_F = -d_F (proximal-point steps on the
    /// regularized factor), kept only while they stay positive: removes
    /// the regularization's bias from the active rows. It stops, before
    /// its solve, when the residual r = -d_F - M_FF lambda_F is at the
    /// rounding of its own sum (|r_i| <= (k + 2) eps times the sum of its
    /// terms' magnitudes, the bound on a (k + 2)-term sum's rounding error:
    /// Higham 2002, sec. 3.1): lambda_F then solves the unregularized
    /// system as exactly as a double can show, and a step would move it
    /// only by rounding (times M_FF's conditioning). The regularization's
    /// bias is 1e-12 of the scale (`REGULARIZATION`) and each step leaves
    /// the residual 1e-12 times that step's change, so one step usually
    /// suffices; at most [`REFINE_STEPS`].
    fn refine(&mut self) {
        self.refined = 0;
        let k = self.free.len();
        if k == 0 {
            return;
        }
        let (m, eps) = (self.m, REGULARIZATION * self.scale);
        if !self.factor() {
            return;
        }
        let bound = (k + 2) as f64 * f64::EPSILON;
        for _ in 0..REFINE_STEPS {
            let mut rounding = true;
            for i in 0..k {
                let ri = self.free[i];
                let e = eps * self.lam[ri];
                let mut v = -self.d[ri] + e;
                let mut size = self.d[ri].abs() + e.abs();
                for &rj in &self.free {
                    let t = self.mm[ri * m + rj] * self.lam[rj];
                    v -= t;
                    size += t.abs();
                }
                self.z[i] = v;
                rounding &= v.abs() <= bound * size;
            }
            if rounding {
                return;
            }
            self.refined += 1;
            chol_solve(&self.chol, m, k, &mut self.z[..k]);
            if (0..k).any(|i| self.lam[self.free[i]] + self.z[i] <= 0.0) {
                return;
            }
            for i in 0..k {
                self.lam[self.free[i]] += self.z[i];
            }
        }
    }

    /// The minimizer for linear term `f` (n) and bounds `h` (m); allocation-free.
    ///
    /// Its shortcuts ([`Self::with_shortcuts`]) give the same answer to the
    /// bit. The warm start's factor is the last call's (M is fixed, and a
    /// factor's rows depend only on M's entries of the rows before them:
    /// the same rows in the same order, the same bits). The sums over the
    /// rows skip terms whose factor is an exact zero: G's leading zeros of
    /// each column (the horizon's rows of a block before a variable's own
    /// do not depend on it) and the rows whose multiplier is zero in
    /// H^-1 G^T lambda. For finite operands a skipped term is a zero,
    /// and adding a zero to a sum that is not zero leaves it as it is, so
    /// the partial sums with and without it are equal or both zero (of
    /// either sign): a sum that ends nonzero has the plain sum's bits; one
    /// that ends zero is summed again in full where its sign matters: in
    /// d = h - G u0 and u = u0 - H^-1 G^T lambda, only where the operand
    /// it is subtracted from is zero or not finite ([`zero_sign_matters`];
    /// G u is only compared, where -0 = +0, and is G u0's sums again where
    /// u is u0 to the bit: an empty active set).
    ///
    /// Where the CPU has AVX2 (and [`Self::with_simd`] does not say
    /// otherwise) the whole solve is compiled with it, its per-row passes
    /// four rows per instruction: the same operations (no FMA), the same bits.
    pub fn solve(&mut self, f: &[f64], h: &[f64]) -> Result<&[f64], QpError> {
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: `avx2` is true only where the CPU has AVX2
            // (`Simd::detect()` in `new`, `Simd::available()` in `with_simd`).
            return unsafe { self.solve_avx2(f, h) };
        }
        self.solve_lanes(f, h)
    }

    /// [`Self::solve_lanes`] compiled with AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn solve_avx2(&mut self, f: &[f64], h: &[f64]) -> Result<&[f64], QpError> {
        self.solve_lanes(f, h)
    }

    /// The body of [`Self::solve`].
    #[inline(always)]
    fn solve_lanes(&mut self, f: &[f64], h: &[f64]) -> Result<&[f64], QpError> {
        let (n, m) = (self.n, self.m);
        self.refined = 0;
        self.corrected = 0;
        if self.shortcuts {
            // Each row's sum over p in order from -0.0, as `sum` adds it.
            self.acc[..n].fill(-0.0);
            add_columns(self.avx2, true, &mut self.acc[..n], &self.hinv_t, f, 0..n, &self.no_start);
            for i in 0..n {
                self.u0[i] = -self.acc[i];
            }
        } else {
            for i in 0..n {
                self.u0[i] = -(0..n).map(|p| self.hinv[i * n + p] * f[p]).sum::<f64>();
            }
        }
        let skip = self.shortcuts && self.finite;
        let skip_d = skip && self.u0.iter().all(|v| v.is_finite());
        let start = if skip_d { &self.gt_start } else { &self.no_start };
        self.acc[..m].fill(-0.0);
        add_columns(self.avx2, self.shortcuts, &mut self.acc[..m], &self.gt, &self.u0, 0..n, start);
        if skip_d && zero_sign_matters(&self.acc[..m], h) {
            self.acc[..m].fill(-0.0);
            add_columns(self.avx2, self.shortcuts, &mut self.acc[..m], &self.gt, &self.u0, 0..n, &self.no_start);
        }
        for ((d, &h), &s) in self.d.iter_mut().zip(&h[..m]).zip(&self.acc[..m]) {
            *d = h - s;
        }
        self.gu0.copy_from_slice(&self.acc[..m]);
        let dscale = largest_abs(&self.d).max(1e-300);
        // With the shortcuts the first `factored` rows of the factor are
        // those of the warm start (the last call's free set, factored by
        // its `refine`; `reset` and a refusal by the loop leave no warm start).
        if !self.shortcuts || self.warm.is_empty() {
            self.factored = 0;
        }
        let htol = FEASIBILITY_TOL * largest_abs(h);
        for pass in 0..=PRIMAL_PASSES {
            self.dual_from_warm(dscale)?;
            // A pass whose loop dropped every row it was given to add ends
            // where the last one did: refused (a problem the rows truly
            // exclude ends here after one pass more, not two).
            if pass > 0 && self.nonzero.iter().all(|&r| !self.in_free[r]) {
                break;
            }
            if !self.exceeds(h, skip, htol) || self.correct_primal(h, htol) {
                return Ok(&self.u);
            }
            // Rounding, not the problem: again from the active set and the
            // rows the corrected answer exceeds, nothing of this pass kept.
            if pass < PRIMAL_PASSES {
                self.warm.clear();
                self.warm.extend_from_slice(&self.free);
                self.warm.extend_from_slice(&self.nonzero);
                self.factored = 0;
            }
        }
        Err(QpError::Infeasible)
    }

    /// The dual's active-set loop from the warm start `self.warm` (for d
    /// of this solve, whose largest |d_r| is `dscale`), then [`Self::refine`]:
    /// the multipliers of the optimum into `self.lam`, its active set into
    /// `self.free` and `self.warm`. Refused when the loop finds no answer.
    #[inline(always)]
    fn dual_from_warm(&mut self, dscale: f64) -> Result<(), QpError> {
        let m = self.m;
        let tol = 1e-10 * dscale;
        self.skip.fill(false);
        self.lam.fill(0.0);
        self.free.clear();
        // d is new: no forward substitution kept.
        self.forward = 0;
        self.in_free.fill(false);
        // Warm start: the last active set without its rows whose multipliers
        // are no longer positive (dropped, the rest solved again, until all
        // are positive or none is left; a row dependent on those before it
        // dropped too): a set of independent rows with positive multipliers,
        // from which Lawson and Hanson's loop (Goldfarb and Idnani's dual
        // method alike) reaches the unique optimum as from an empty one.
        self.dropped = 0;
        if !self.warm.is_empty() {
            self.free.extend_from_slice(&self.warm);
            while !self.free.is_empty() {
                if !self.free_solve() {
                    // Row `factored` is dependent on the rows before it.
                    self.free.remove(self.factored);
                    self.dropped += 1;
                    continue;
                }
                let k = self.free.len();
                if self.z[..k].iter().all(|&v| v > 0.0) {
                    for (i, &r) in self.free.iter().enumerate() {
                        self.lam[r] = self.z[i];
                        self.in_free[r] = true;
                    }
                    break;
                }
                let z = &self.z;
                let (mut pos, mut first_out) = (0, usize::MAX);
                self.free.retain(|_| {
                    pos += 1;
                    let keep = z[pos - 1] > 0.0;
                    if !keep {
                        first_out = first_out.min(pos - 1);
                    }
                    keep
                });
                self.dropped += k - self.free.len();
                self.factored = self.factored.min(first_out);
            }
        }
        let mut ok = false;
        // Lawson and Hanson's loop ends after about as many rounds as rows
        // end active (at most n independent ones); more means no answer.
        for _ in 0..MAX_ROUNDS_PER_VARIABLE * self.n + 10 {
            // The dual gradient w = M lambda + d; the most negative outside F enters.
            self.acc[..m].fill(-0.0);
            add_columns(
                self.avx2,
                self.shortcuts,
                &mut self.acc[..m],
                &self.mt,
                &self.lam,
                self.free.iter().copied(),
                &self.no_start,
            );
            let out = [&self.skip[..], &self.in_free[..]];
            let Some(enter) = entering(self.shortcuts, &self.d, &self.acc[..m], out, tol, &mut self.w) else {
                ok = true;
                break;
            };
            self.free.push(enter);
            self.in_free[enter] = true;
            // Inner loop: keep the multipliers non-negative.
            let mut inner_ok = false;
            for _ in 0..m + 1 {
                if !self.free_solve() {
                    // Dependent on the free set (rounding at a degenerate
                    // vertex): drop it; the primal check below decides.
                    if let Some(pos) = self.free.iter().position(|&r| r == enter) {
                        self.free.remove(pos);
                        self.factored = self.factored.min(pos);
                        self.in_free[enter] = false;
                        self.skip[enter] = true;
                        inner_ok = self.free_solve();
                        if inner_ok {
                            for (i, &r) in self.free.iter().enumerate() {
                                self.lam[r] = self.z[i];
                            }
                        }
                    }
                    break;
                }
                let k = self.free.len();
                if self.z[..k].iter().all(|&v| v > 0.0) {
                    for (i, &r) in self.free.iter().enumerate() {
                        self.lam[r] = self.z[i];
                    }
                    inner_ok = true;
                    break;
                }
                let mut alpha = f64::INFINITY;
                for (i, &r) in self.free.iter().enumerate() {
                    if self.z[i] <= 0.0 {
                        let l = self.lam[r];
                        alpha = alpha.min(l / (l - self.z[i]));
                    }
                }
                for (i, &r) in self.free.iter().enumerate() {
                    self.lam[r] += alpha * (self.z[i] - self.lam[r]);
                }
                self.drop_free_rows(1e-15 * dscale);
            }
            if !inner_ok {
                break;
            }
        }
        self.warm.clear();
        if !ok {
            return Err(QpError::Infeasible);
        }
        self.warm.extend_from_slice(&self.free);
        self.refine();
        Ok(())
    }

    /// The primal answer u = u0 - H^-1 G^T lambda into `self.u`, and
    /// whether it exceeds a row of `h` by more than `htol`; `skip`: the
    /// sums may skip their zero terms (see [`Self::solve`]).
    #[inline(always)]
    fn exceeds(&mut self, h: &[f64], skip: bool, htol: f64) -> bool {
        let (n, m) = (self.n, self.m);
        self.acc[..n].fill(-0.0);
        let lam = &self.lam;
        if skip {
            // The rows of nonzero multipliers, in order, listed once (the
            // tiles run over them several times).
            nonzero_rows(lam, &mut self.nonzero);
            let nonzero = self.nonzero.iter().copied();
            add_columns(self.avx2, self.shortcuts, &mut self.acc[..n], &self.hinv_gt_t, lam, nonzero, &self.no_start);
        }
        if !skip || zero_sign_matters(&self.acc[..n], &self.u0) {
            self.acc[..n].fill(-0.0);
            add_columns(self.avx2, self.shortcuts, &mut self.acc[..n], &self.hinv_gt_t, lam, 0..m, &self.no_start);
        }
        for i in 0..n {
            self.u[i] = self.u0[i] - self.acc[i];
        }
        // The primal answer must satisfy the rows (the dual's optimality says
        // so, rounding and the regularization aside: to FEASIBILITY_TOL of
        // the largest |h|). Where u is u0 to the bit (no row active, or
        // H^-1 G^T lambda below u0's last bit), G u is G u0's sums again:
        // with the shortcuts the ones kept from above (the same terms in the
        // same order, zeros skipped or not: equal as numbers, which is all
        // the comparison sees).
        let gu = if self.shortcuts && self.u.iter().zip(&self.u0).all(|(a, b)| a.to_bits() == b.to_bits()) {
            &self.gu0[..]
        } else {
            self.acc[..m].fill(-0.0);
            let skip_u = skip && self.u.iter().all(|v| v.is_finite());
            let start = if skip_u { &self.gt_start } else { &self.no_start };
            add_columns(self.avx2, self.shortcuts, &mut self.acc[..m], &self.gt, &self.u, 0..n, start);
            &self.acc[..m]
        };
        // Every row tested, no branch per row (the loop vectorizes): the
        // verdict of a search that stops at the first row exceeded.
        gu.iter().zip(&h[..m]).fold(false, |any, (&g, &h)| any | (g > h + htol))
    }

    /// Corrects an answer [`Self::exceeds`] refused: on an ill-conditioned
    /// H, u = u0 - H^-1 G^T lambda is a difference of large terms (u0 =
    /// -H^-1 f is large along H's soft directions), whose rounding leaves
    /// the active rows G_F u = h_F by more than the tolerance, and the
    /// dual's gradient (M lambda + d, rounded otherwise) may then miss a
    /// row that u exceeds. The correction measures the active rows'
    /// residual r = G_F u - h_F from u itself and moves u and lambda_F
    /// along the dual's step: M_FF delta = r, lambda_F += delta, u -=
    /// H^-1 G_F^T delta (then G_F u - h_F = r - M_FF delta = 0, and u stays
    /// u0 - H^-1 G^T lambda). Where a multiplier would cross zero the step
    /// stops there and its row leaves the active set, as in the dual's own
    /// loop. [`PRIMAL_STEPS`] steps at most (and one per row that leaves),
    /// stopping once every row holds. True when every row holds to `htol`
    /// with the multipliers positive; else false, with the rows u exceeds
    /// outside the active set in `self.nonzero` for the next pass. Only
    /// refused answers come here: every answer the check passes keeps its
    /// bits.
    #[cold]
    fn correct_primal(&mut self, h: &[f64], htol: f64) -> bool {
        let (n, m) = (self.n, self.m);
        // G u into `self.acc`, the rows it exceeds into `self.nonzero`.
        let mut exceeded = self.rows_exceeded(h, htol);
        let mut steps = 0;
        // Each step is a full one or drops a row: at most PRIMAL_STEPS + m.
        for _ in 0..PRIMAL_STEPS + m {
            if exceeded == 0 {
                // NaN is not positive either.
                return self.free.iter().all(|&r| self.lam[r] > 0.0);
            }
            if steps == PRIMAL_STEPS || self.free.is_empty() || !self.factor() {
                break;
            }
            let k = self.free.len();
            self.corrected += 1;
            for i in 0..k {
                let r = self.free[i];
                self.z[i] = self.acc[r] - h[r];
            }
            chol_solve(&self.chol, m, k, &mut self.z[..k]);
            // The longest step in [0, 1] that keeps every multiplier >= 0,
            // and the row whose multiplier it takes to zero.
            let (mut alpha, mut block) = (1.0f64, k);
            for i in 0..k {
                let l = self.lam[self.free[i]];
                if l + self.z[i] <= 0.0 && l / -self.z[i] <= alpha {
                    (alpha, block) = (l / -self.z[i], i);
                }
            }
            for p in 0..n {
                self.u[p] -= alpha * (0..k).map(|i| self.hinv_gt[p * m + self.free[i]] * self.z[i]).sum::<f64>();
            }
            for i in 0..k {
                self.lam[self.free[i]] += alpha * self.z[i];
            }
            if block < k {
                // The blocking row leaves, and any other whose multiplier
                // the step's rounding left at zero or below.
                self.lam[self.free[block]] = 0.0;
                self.drop_free_rows(0.0);
            } else {
                steps += 1;
            }
            exceeded = self.rows_exceeded(h, htol);
        }
        false
    }

    /// Removes from the free set the rows whose multiplier is at most
    /// `floor` (a NaN stays), in order, their multipliers set to zero; the
    /// factor keeps its rows before the first one removed.
    #[inline(always)]
    fn drop_free_rows(&mut self, floor: f64) {
        let (lam, in_free) = (&mut self.lam, &mut self.in_free);
        let (mut pos, mut first_out) = (0, usize::MAX);
        self.free.retain(|&r| {
            pos += 1;
            let drop = lam[r] <= floor;
            if drop {
                (lam[r], in_free[r]) = (0.0, false);
                first_out = first_out.min(pos - 1);
            }
            !drop
        });
        self.factored = self.factored.min(first_out);
    }

    /// G u into `self.acc` (the sums of [`Self::solve`]'s check, in full),
    /// and the rows outside the active set that `self.u` exceeds by more
    /// than `htol` into `self.nonzero` (room for m: it never allocates);
    /// how many rows it exceeds, active ones too.
    fn rows_exceeded(&mut self, h: &[f64], htol: f64) -> usize {
        let (n, m) = (self.n, self.m);
        self.acc[..m].fill(-0.0);
        add_columns(self.avx2, self.shortcuts, &mut self.acc[..m], &self.gt, &self.u, 0..n, &self.no_start);
        self.nonzero.clear();
        let mut count = 0;
        for r in 0..m {
            // NaN counts as exceeded (it compares as neither).
            let within = matches!(self.acc[r].partial_cmp(&(h[r] + htol)), Some(Ordering::Less | Ordering::Equal));
            if !within {
                count += 1;
                if !self.in_free[r] {
                    self.nonzero.push(r);
                }
            }
        }
        count
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `nonzero_rows` by masks lists `filter`'s rows in its order: every
    /// length up to 27 (whole masks of eight and remainders), every row
    /// nonzero, none, and patterns between, with -0 (a zero), NaN and
    /// subnormals (not zeros).
    #[test]
    fn the_nonzero_rows_by_masks_are_the_filters() {
        let pool = [0.0, 1.5, -0.0, f64::NAN, 0.0, 5e-324, -2.0, 0.0, 0.0, f64::INFINITY, 0.0];
        let mut rows = Vec::with_capacity(32);
        for len in 0..28 {
            for shift in 0..pool.len() {
                let v: Vec<f64> = (0..len).map(|i| pool[(i * 5 + shift) % pool.len()]).collect();
                for w in [v.clone(), vec![0.0; len], vec![-3.0; len]] {
                    nonzero_rows(&w, &mut rows);
                    let filtered: Vec<usize> = (0..len).filter(|&c| w[c] != 0.0).collect();
                    assert_eq!(rows, filtered, "{w:?}");
                }
            }
        }
    }

    /// `largest_abs` in lanes is the fold's answer to the bit: every length
    /// up to 19 (whole lanes and remainders), the largest anywhere, with
    /// NaNs (ignored), -0, infinities and subnormals among the values.
    #[test]
    fn the_largest_in_lanes_is_the_folds() {
        let fold = |v: &[f64]| v.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        let pool = [0.5, -3.0, f64::NAN, -0.0, 2.5e-310, -7.25, f64::INFINITY, 1e300, -1e-3, 0.0];
        for len in 0..20 {
            for shift in 0..pool.len() {
                let v: Vec<f64> = (0..len).map(|i| pool[(i * 7 + shift) % pool.len()] * (1.0 + i as f64)).collect();
                assert_eq!(largest_abs(&v).to_bits(), fold(&v).to_bits(), "{v:?}");
                // Without the infinities and the huge values, the largest moves.
                let w: Vec<f64> =
                    v.iter().map(|&x| if x.abs() > 1e10 { -x.signum() * (len as f64) } else { x }).collect();
                assert_eq!(largest_abs(&w).to_bits(), fold(&w).to_bits(), "{w:?}");
            }
        }
    }
}
