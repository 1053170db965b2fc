//! The inverse of a 6x6 matrix by Gauss-Jordan elimination in place, with
//! partial pivoting, and the 1-norm: the kernel of the substructure route,
//! which needs the platform system's inverse for its condition number anyway
//! and then solves by one matrix-vector product. Plain fixed-size arrays,
//! every row operation over all six columns at once (it vectorizes), no
//! allocation.

/// Dimension.
pub const N: usize = 6;

/// A 6x6 matrix, row-major.
pub type Mat6 = [[f64; N]; N];

/// The inverse of A, kept as X = (P A)^-1 with P the row permutation of
/// the pivoting: A^-1 = X P, so A^-1 has the columns of X in another order.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Inverse6 {
    x: Mat6,
    /// (P A)[i] = A[perm[i]].
    perm: [usize; N],
}

impl Inverse6 {
    /// Inverts `a` into `self`. False when a pivot is exactly zero or not
    /// finite (the matrix is singular to working precision, or holds NaN or
    /// an infinity); `self` then holds nothing useful.
    ///
    /// One function, not inlined (the window solver's checks and the
    /// tests call it). The single solves inline its body
    /// ([`Inverse6::compute_lanes`]) into each of their builds: forward
    /// kinematics and dynamics called this one, the portable build, also
    /// from their AVX2 builds until 2026-12-24, when perf gave it a fifth
    /// of forward dynamics' time; inlined, forward dynamics takes 5,339
    /// instructions per call instead of 5,523 and forward kinematics warm
    /// 4,294 instead of 4,443 (callgrind, case 1), and valgrind 3.19 decodes
    /// both builds.
    #[inline(never)]
    pub fn compute(&mut self, a: &Mat6) -> bool {
        self.compute_lanes(a)
    }

    /// The body of [`Inverse6::compute`], inlined where it is called (the
    /// builds of the inverse solve, `crate::substructure`, of forward
    /// kinematics and of forward dynamics).
    #[inline(always)]
    pub(crate) fn compute_lanes(&mut self, a: &Mat6) -> bool {
        let x = &mut self.x;
        self.perm = [0, 1, 2, 3, 4, 5];
        // Every |pivot|: a zero, NaN or infinite one refuses the matrix at
        // the end (the steps run on, on whatever numbers they have; one test
        // of all six, not one per step).
        let mut pivots = [0.0; N];
        // Step 0 reads `a` and writes `x` (no copy of `a` first): its row
        // swap is a choice of which row of `a` each row of `x` comes from.
        {
            let mut p = 0;
            let mut max = a[0][0].abs();
            for i in 1..N {
                let v = a[i][0].abs();
                if v > max {
                    max = v;
                    p = i;
                }
            }
            pivots[0] = max;
            self.perm.swap(p, 0);
            let s = 1.0 / a[p][0];
            let mut pk = a[p];
            pk[0] = 1.0;
            for v in pk.iter_mut() {
                *v *= s;
            }
            x[0] = pk;
            for i in 1..N {
                x[i] = if i == p { a[0] } else { a[i] };
                let m = x[i][0];
                x[i][0] = 0.0;
                for c in 0..N {
                    x[i][c] -= m * pk[c];
                }
            }
        }
        // Then one step per column, written out so that every loop has
        // constant bounds (the compiler unrolls them all). Step k turns
        // column k of the pivot row's matrix into column k of the inverse,
        // in place (step 0 above is the same, from `a` into `x`).
        macro_rules! step {
            ($k:literal) => {
                let k = $k;
                // The pivot row: the first strictly larger |value| below row k.
                let mut p = k;
                let mut max = x[k][k].abs();
                for i in k + 1..N {
                    let v = x[i][k].abs();
                    if v > max {
                        max = v;
                        p = i;
                    }
                }
                pivots[k] = max;
                // The pivot row taken out and row k moved to its place (a
                // swap whose half that row k overwrites next is not stored).
                let mut pk = x[p];
                x[p] = x[k];
                self.perm.swap(p, k);
                let s = 1.0 / pk[k];
                // Row k / pivot, with s where the pivot was.
                pk[k] = 1.0;
                for v in pk.iter_mut() {
                    *v *= s;
                }
                x[k] = pk;
                // Every other row loses its column-k multiple of row k; its
                // column k becomes 0 - m s.
                for i in 0..N {
                    if i != k {
                        let m = x[i][k];
                        x[i][k] = 0.0;
                        for c in 0..N {
                            x[i][c] -= m * pk[c];
                        }
                    }
                }
            };
        }
        step!(1);
        step!(2);
        step!(3);
        step!(4);
        step!(5);
        usable(&pivots)
    }

    /// [`Inverse6::compute_lanes`] in the single solves' build `AVX2`
    /// (`crate::lanes::single_builds`): the portable build runs it as
    /// written, the AVX2 build by [`Inverse6::compute_avx2`].
    #[inline(always)]
    pub(crate) fn compute_in<const AVX2: bool>(&mut self, a: &Mat6) -> bool {
        #[cfg(target_arch = "x86_64")]
        if AVX2 {
            // Checked in the test builds only: a run-time test here (std's
            // cached bit) cost fk 35 and fd 27 instructions per call.
            debug_assert!(std::arch::is_x86_feature_detected!("avx2"));
            // SAFETY: only the AVX2 builds of `single_builds` pass `true`
            // (crate-internal), and they run only where the CPU has AVX2.
            return unsafe { self.compute_avx2(a) };
        }
        self.compute_lanes(a)
    }

    /// [`Inverse6::compute_lanes`] with the matrix in registers (AVX2): each
    /// row a 4-wide and a 2-wide half, the pivot row found and swapped by
    /// masks (no row loaded or stored at a computed address), every entry
    /// the same operations in the same order, so the same bits, the same
    /// permutation and the same answer (`tests::the_register_build_is_the_portable_one`).
    /// Forward kinematics' and dynamics' AVX2 builds call it (5 - 10 %
    /// faster there); the inverse solve keeps the compiler's elimination.
    ///
    /// # Safety
    /// The CPU has AVX2. No `target_feature` of its own: it is inlined
    /// whole into the callers' AVX2 builds, where its intrinsics are
    /// inlined too (a `target_feature` function cannot be
    /// `#[inline(always)]`, and called out of line it was slower).
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    pub(crate) unsafe fn compute_avx2(&mut self, a: &Mat6) -> bool {
        use std::arch::x86_64::*;
        // SAFETY: the caller's CPU has AVX2; the loads and stores below
        // address a row's six f64 (columns 0..4 and 4..6).
        unsafe {
            let mut lo = [_mm256_setzero_pd(); N];
            let mut hi = [_mm_setzero_pd(); N];
            for i in 0..N {
                lo[i] = _mm256_loadu_pd(a[i].as_ptr());
                hi[i] = _mm_loadu_pd(a[i].as_ptr().add(4));
            }
            // Column k of a row (its two halves) in every lane.
            macro_rules! column {
                ($lo:expr, $hi:expr, 0) => {
                    _mm256_broadcastsd_pd(_mm256_castpd256_pd128($lo))
                };
                ($lo:expr, $hi:expr, 1) => {
                    _mm256_permute4x64_pd::<0x55>($lo)
                };
                ($lo:expr, $hi:expr, 2) => {
                    _mm256_permute4x64_pd::<0xAA>($lo)
                };
                ($lo:expr, $hi:expr, 3) => {
                    _mm256_permute4x64_pd::<0xFF>($lo)
                };
                ($lo:expr, $hi:expr, 4) => {
                    _mm256_broadcastsd_pd($hi)
                };
                ($lo:expr, $hi:expr, 5) => {
                    _mm256_broadcastsd_pd(_mm_unpackhi_pd($hi, $hi))
                };
            }
            // Column k of a row set to that column of vl (columns 0 - 3)
            // or of vh (4, 5).
            macro_rules! set_column {
                ($lo:expr, $hi:expr, $vl:expr, $vh:expr, 0) => {
                    $lo = _mm256_blend_pd::<1>($lo, $vl)
                };
                ($lo:expr, $hi:expr, $vl:expr, $vh:expr, 1) => {
                    $lo = _mm256_blend_pd::<2>($lo, $vl)
                };
                ($lo:expr, $hi:expr, $vl:expr, $vh:expr, 2) => {
                    $lo = _mm256_blend_pd::<4>($lo, $vl)
                };
                ($lo:expr, $hi:expr, $vl:expr, $vh:expr, 3) => {
                    $lo = _mm256_blend_pd::<8>($lo, $vl)
                };
                ($lo:expr, $hi:expr, $vl:expr, $vh:expr, 4) => {
                    $hi = _mm_blend_pd::<1>($hi, $vh)
                };
                ($lo:expr, $hi:expr, $vl:expr, $vh:expr, 5) => {
                    $hi = _mm_blend_pd::<2>($hi, $vh)
                };
            }
            // A row minus m times the pivot row (pl, ph), its column k
            // 0 - m s.
            macro_rules! eliminate {
                // Column 5 subtracted from a zero: a zero blended in first
                // becomes a `vmovq` there, which Debian 12's valgrind 3.19
                // cannot decode.
                ($lo:expr, $hi:expr, $m:expr, $pl:expr, $ph:expr, 5) => {
                    let mh = _mm_mul_pd(_mm256_castpd256_pd128($m), $ph);
                    $lo = _mm256_sub_pd($lo, _mm256_mul_pd($m, $pl));
                    $hi = _mm_blend_pd::<2>(_mm_sub_pd($hi, mh), _mm_sub_pd(_mm_setzero_pd(), mh));
                };
                ($lo:expr, $hi:expr, $m:expr, $pl:expr, $ph:expr, $k:tt) => {
                    set_column!($lo, $hi, _mm256_setzero_pd(), _mm_setzero_pd(), $k);
                    $lo = _mm256_sub_pd($lo, _mm256_mul_pd($m, $pl));
                    $hi = _mm_sub_pd($hi, _mm_mul_pd(_mm256_castpd256_pd128($m), $ph));
                };
            }
            let magnitude = _mm256_set1_pd(f64::from_bits(!(1u64 << 63)));
            let one = _mm256_set1_pd(1.0);
            let zero = _mm256_setzero_pd();
            let mut perm = [0usize, 1, 2, 3, 4, 5];
            let mut pivots = [0.0; N];
            macro_rules! step {
                ($k:tt) => {
                    let k: usize = $k;
                    // The pivot row: the first strictly larger |value| below row
                    // k (max(v, m) is v > m ? v : m, as the portable test).
                    let mut max = _mm256_and_pd(column!(lo[k], hi[k], $k), magnitude);
                    let (mut plo, mut phi) = (lo[k], hi[k]);
                    let mut p = k;
                    let mut larger = [zero; N];
                    for i in k + 1..N {
                        let v = _mm256_and_pd(column!(lo[i], hi[i], $k), magnitude);
                        let gt = _mm256_cmp_pd::<_CMP_GT_OQ>(v, max);
                        max = _mm256_max_pd(v, max);
                        plo = _mm256_blendv_pd(plo, lo[i], gt);
                        phi = _mm_blendv_pd(phi, hi[i], _mm256_castpd256_pd128(gt));
                        if _mm256_movemask_pd(gt) & 1 != 0 {
                            p = i;
                        }
                        larger[i] = gt;
                    }
                    pivots[k] = _mm256_cvtsd_f64(max);
                    // Row k moves to the pivot row's place: the last row whose
                    // |value| was larger than all before it.
                    let mut later = zero;
                    for i in (k + 1..N).rev() {
                        let here = _mm256_andnot_pd(later, larger[i]);
                        later = _mm256_or_pd(later, larger[i]);
                        lo[i] = _mm256_blendv_pd(lo[i], lo[k], here);
                        hi[i] = _mm_blendv_pd(hi[i], hi[k], _mm256_castpd256_pd128(here));
                    }
                    perm.swap(p, k);
                    let s = _mm256_div_pd(one, column!(plo, phi, $k));
                    // Row k / pivot, with s where the pivot was.
                    set_column!(plo, phi, one, _mm256_castpd256_pd128(one), $k);
                    plo = _mm256_mul_pd(plo, s);
                    phi = _mm_mul_pd(phi, _mm256_castpd256_pd128(s));
                    lo[k] = plo;
                    hi[k] = phi;
                    // Every other row loses its column-k multiple of row k; its
                    // column k becomes 0 - m s.
                    for i in 0..N {
                        if i != k {
                            let m = column!(lo[i], hi[i], $k);
                            eliminate!(lo[i], hi[i], m, plo, phi, $k);
                        }
                    }
                };
            }
            step!(0);
            step!(1);
            step!(2);
            step!(3);
            step!(4);
            step!(5);
            for i in 0..N {
                _mm256_storeu_pd(self.x[i].as_mut_ptr(), lo[i]);
                _mm_storeu_pd(self.x[i].as_mut_ptr().add(4), hi[i]);
            }
            self.perm = perm;
            usable(&pivots)
        }
    }

    /// `self` (the inverse of A_1) becomes the line through `before` (of
    /// A_0) and `self`, 2 A_1^-1 - A_0^-1 (entry by entry, X_1 + (X_1 -
    /// X_0)), when both pivoted alike (the same permutation), and `before`
    /// becomes A_1^-1 (in the same pass: no copy of the whole); else
    /// `before` becomes A_1^-1 and `self` is unchanged (false). Forward
    /// kinematics' guess of the next Jacobian inverse along a path.
    #[inline(always)]
    pub fn extrapolate(&mut self, before: &mut Inverse6) -> bool {
        let same = self.perm == before.perm;
        if same {
            for (row, old) in self.x.iter_mut().zip(before.x.iter_mut()) {
                for (v, o) in row.iter_mut().zip(old.iter_mut()) {
                    let now = *v;
                    *v = now + (now - *o);
                    *o = now;
                }
            }
        } else {
            *before = *self;
        }
        same
    }

    /// ||A^-1||_1 (the columns of X are those of A^-1 in another order).
    #[inline(always)]
    pub fn norm1(&self) -> f64 {
        norm1(&self.x)
    }

    /// A^-1 b = X (P b).
    #[inline(always)]
    pub fn solve(&self, b: &[f64; N]) -> [f64; N] {
        // P b, gathered from b padded to eight (an index masked to 0..8
        // needs no bounds check; `perm` holds 0..6 only).
        let mut b8 = [0.0; 8];
        b8[..N].copy_from_slice(b);
        // A loop, not `std::array::from_fn`: that was a call of its own
        // from forward kinematics' builds (about 14 instructions a solve).
        let mut pb = [0.0; N];
        for (v, &k) in pb.iter_mut().zip(&self.perm) {
            *v = b8[k & 7];
        }
        let mut y = [0.0; N];
        for (yi, row) in y.iter_mut().zip(&self.x) {
            *yi = row.iter().zip(&pb).map(|(a, x)| a * x).sum();
        }
        y
    }

    /// A^-1 B for a 6x6 B given by rows, `b[row][column]`: column by column
    /// the bits of [`Inverse6::solve`] (X (P B), each sum from -0.0 in
    /// column order), all six columns at once (a row of B is a vector).
    #[inline(always)]
    pub fn solve_rows(&self, b: &Mat6) -> Mat6 {
        let mut y = [[-0.0; N]; N];
        for (yr, xr) in y.iter_mut().zip(&self.x) {
            for (c, &xc) in xr.iter().enumerate() {
                let pb = &b[self.perm[c]];
                for k in 0..N {
                    yr[k] += xc * pb[k];
                }
            }
        }
        y
    }

    /// X = (P A)^-1 and the permutation `perm` ((P A)[i] = A[perm[i]]), as
    /// they are stored: the window solver's tests compare its lane-wise
    /// elimination with them bit for bit.
    #[cfg(test)]
    pub(crate) fn parts(&self) -> (&Mat6, &[usize; N]) {
        (&self.x, &self.perm)
    }

    /// A^-1 itself, in its own column order.
    pub fn matrix(&self) -> Mat6 {
        let mut inv = [[0.0; N]; N];
        for (r, row) in self.x.iter().enumerate() {
            for (i, &v) in row.iter().enumerate() {
                inv[r][self.perm[i]] = v;
            }
        }
        inv
    }
}

/// ||A||_1: the largest column sum of |A| (row-major `a`). The maximum
/// passes over a column whose sum is NaN: callers check what they compute
/// with the matrix.
#[inline(always)]
pub fn norm1(a: &Mat6) -> f64 {
    let mut sums = [0.0; N];
    for row in a {
        for c in 0..N {
            sums[c] += row[c].abs();
        }
    }
    crate::lanes::max_magnitude(&sums)
}

/// Whether an elimination's pivots (their magnitudes) make it usable:
/// every one finite (m * 0 is 0 for a finite m and NaN else, and a NaN sum
/// is not 0) and the smallest > 0. Two folds that vectorize, not twelve
/// compares; both eliminations end with it.
#[inline(always)]
fn usable(pivots: &[f64; N]) -> bool {
    let (mut zero, mut min) = (0.0, f64::INFINITY);
    for &m in pivots {
        zero += m * 0.0;
        min = min.min(m);
    }
    (zero == 0.0) & (min > 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Matrix6;

    fn sample() -> Mat6 {
        let mut a = [[0.0; N]; N];
        for (i, row) in a.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                *v = ((i * 7 + j * 3) % 11) as f64 - 5.0 + if i == j { 0.5 } else { 0.0 };
            }
        }
        a
    }

    fn inverse(a: &Mat6) -> Option<Mat6> {
        let mut inv = Inverse6::default();
        inv.compute(a).then(|| inv.matrix())
    }

    #[test]
    fn inverts_and_solves_like_nalgebra() {
        let a = sample();
        let m = Matrix6::from_fn(|i, j| a[i][j]);
        let want = m.try_inverse().unwrap();
        let got = inverse(&a).unwrap();
        for i in 0..N {
            for j in 0..N {
                assert!((got[i][j] - want[(i, j)]).abs() <= 1e-13 * want.amax(), "{got:?} vs {want}");
            }
        }
        let b = [1.0, -2.0, 3.5, 0.25, -7.0, 2.0];
        let mut inv = Inverse6::default();
        assert!(inv.compute(&a));
        let x = inv.solve(&b);
        let want_x = m.lu().solve(&nalgebra::Vector6::from(b)).unwrap();
        for i in 0..N {
            assert!((x[i] - want_x[i]).abs() <= 1e-12 * want_x.amax(), "{x:?} vs {want_x:?}");
        }
    }

    /// Matrices that reach every branch of the pivot search: random
    /// entries, small integers (ties of |value| between rows, in every
    /// step), zero columns and rows, dependent rows, NaN and infinities.
    fn hard_matrices() -> Vec<Mat6> {
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut next = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            seed
        };
        let mut out = vec![sample(), [[0.0; N]; N]];
        for n in 0..20_000 {
            let mut a = [[0.0; N]; N];
            for row in a.iter_mut() {
                for v in row.iter_mut() {
                    let r = next();
                    *v = match n % 4 {
                        // Small integers of either sign: ties everywhere.
                        0 | 1 => (r % 5) as f64 - 2.0,
                        2 => (r >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0,
                        _ => ((r % 3) as f64 - 1.0) * [0.5, 1.0, 2.0, 1e-300][(r >> 8) as usize % 4],
                    };
                }
            }
            match next() % 8 {
                0 => a[(next() % 6) as usize] = a[(next() % 6) as usize],
                1 => {
                    a[(next() % 6) as usize][(next() % 6) as usize] =
                        [f64::NAN, f64::INFINITY, -f64::INFINITY][(next() % 3) as usize]
                }
                2 => {
                    let c = (next() % 6) as usize;
                    a.iter_mut().for_each(|row| row[c] = 0.0);
                }
                _ => {}
            }
            out.push(a);
        }
        out
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn the_register_build_is_the_portable_one() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
        let (mut refused, mut swapped) = (0, 0);
        for a in hard_matrices() {
            let (mut want, mut got) = (Inverse6::default(), Inverse6::default());
            let ok = want.compute_lanes(&a);
            // SAFETY: this CPU has AVX2 (tested above).
            let got_ok = unsafe { got.compute_avx2(&a) };
            assert_eq!(ok, got_ok, "{a:?}");
            refused += usize::from(!ok);
            swapped += usize::from(want.perm != [0, 1, 2, 3, 4, 5]);
            assert_eq!(want.perm, got.perm, "{a:?}");
            for (w, g) in want.x.iter().flatten().zip(got.x.iter().flatten()) {
                assert!(w.to_bits() == g.to_bits() || (w.is_nan() && g.is_nan()), "{a:?}: {w} against {g}");
            }
        }
        // Both outcomes and the pivoting are reached.
        assert!(refused > 1000 && swapped > 10_000, "{refused} refused, {swapped} pivoted");
    }

    #[test]
    fn pivots_where_a_zero_sits_on_the_diagonal() {
        // A permutation matrix: every diagonal entry is zero.
        let mut a = [[0.0; N]; N];
        for i in 0..N {
            a[i][(i + 1) % N] = 2.0;
        }
        let inv = inverse(&a).unwrap();
        for i in 0..N {
            for j in 0..N {
                assert_eq!(inv[i][j], if i == (j + 1) % N { 0.5 } else { 0.0 });
            }
        }
    }

    #[test]
    fn norms_are_column_sums() {
        let a = sample();
        let m = Matrix6::from_fn(|i, j| a[i][j]);
        let want = m.column_iter().map(|c| c.abs().sum()).fold(0.0, f64::max);
        assert_eq!(norm1(&a), want);
        let mut inv = Inverse6::default();
        assert!(inv.compute(&a));
        let want_inv = m.try_inverse().unwrap().column_iter().map(|c| c.abs().sum()).fold(0.0, f64::max);
        assert!((inv.norm1() - want_inv).abs() <= 1e-12 * want_inv);
    }

    #[test]
    fn singular_and_non_finite_are_refused() {
        let mut a = sample();
        a[3] = a[1];
        // Exactly dependent rows: either a zero pivot or a tiny one; never a panic.
        if let Some(inv) = inverse(&a) {
            assert!(norm1(&a) * norm1(&inv) > 1e12);
        }
        for bad in [f64::NAN, f64::INFINITY] {
            let mut b = sample();
            b[2][4] = bad;
            assert!(inverse(&b).is_none_or(|inv| inv.iter().flatten().any(|v| !v.is_finite())));
        }
        assert!(inverse(&[[0.0; N]; N]).is_none());
    }
}
