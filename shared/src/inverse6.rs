//! The inverse of a 6x6 matrix by Gauss-Jordan elimination with partial
//! pivoting, and the 1-norm: the kernel of the substructure route, which
//! needs the platform system's inverse for its condition number anyway and
//! then solves by one matrix-vector product. Plain fixed-size arrays, every
//! row operation over all six columns at once (it vectorizes), no allocation.

/// Dimension.
pub const N: usize = 6;

/// A 6x6 matrix, row-major.
pub type Mat6 = [[f64; N]; N];

/// Writes A^-1 into `inv`. False when a pivot is exactly zero or not finite
/// (the matrix is singular to working precision, or holds NaN or an
/// infinity); `inv` then holds nothing useful.
// The last step's write-back of its pivot row into `a` is never read.
#[allow(unused_assignments)]
pub fn invert(a: &Mat6, inv: &mut Mat6) -> bool {
    // [a | b] starts as [A | I]; row operations take it to [I | A^-1].
    let mut a = *a;
    let b = inv;
    *b = [[0.0; N]; N];
    for (i, row) in b.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    // One elimination step per column, written out so that every loop has
    // constant bounds (the compiler unrolls them all).
    macro_rules! step {
        ($k:literal) => {
            let k = $k;
            let mut p = k;
            let mut max = a[k][k].abs();
            for i in k + 1..N {
                let v = a[i][k].abs();
                if v > max {
                    max = v;
                    p = i;
                }
            }
            if !(max > 0.0 && max.is_finite()) {
                return false;
            }
            a.swap(p, k);
            b.swap(p, k);
            let s = 1.0 / a[k][k];
            let (mut ak, mut bk) = (a[k], b[k]);
            for c in 0..N {
                ak[c] *= s;
                bk[c] *= s;
            }
            for i in 0..N {
                if i != k {
                    let m = a[i][k];
                    for c in 0..N {
                        a[i][c] -= m * ak[c];
                        b[i][c] -= m * bk[c];
                    }
                }
            }
            a[k] = ak;
            b[k] = bk;
        };
    }
    step!(0);
    step!(1);
    step!(2);
    step!(3);
    step!(4);
    step!(5);
    true
}

/// ||A||_1: the largest column sum of |A| (row-major `a`). The maximum
/// passes over a column whose sum is NaN: callers check what they compute
/// with the matrix.
pub fn norm1(a: &Mat6) -> f64 {
    let mut sums = [0.0; N];
    for row in a {
        for c in 0..N {
            sums[c] += row[c].abs();
        }
    }
    sums.iter().fold(0.0, |worst: f64, &s| worst.max(s))
}

/// A x.
#[inline]
pub fn mul_vec(a: &Mat6, x: &[f64; N]) -> [f64; N] {
    let mut y = [0.0; N];
    for (yi, row) in y.iter_mut().zip(a) {
        *yi = row.iter().zip(x).map(|(a, x)| a * x).sum();
    }
    y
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
        let mut inv = [[0.0; N]; N];
        invert(a, &mut inv).then_some(inv)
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
        let x = mul_vec(&got, &b);
        let want_x = m.lu().solve(&nalgebra::Vector6::from(b)).unwrap();
        for i in 0..N {
            assert!((x[i] - want_x[i]).abs() <= 1e-12 * want_x.amax(), "{x:?} vs {want_x:?}");
        }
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
        let inv = inverse(&a).unwrap();
        let want_inv = m.try_inverse().unwrap().column_iter().map(|c| c.abs().sum()).fold(0.0, f64::max);
        assert!((norm1(&inv) - want_inv).abs() <= 1e-12 * want_inv);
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
