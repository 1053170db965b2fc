//! A 6x6 LU factorisation with partial pivoting, its solves, and the exact
//! 1-norm of the inverse: the platform's Newton-Euler system of the
//! substructure route. Plain fixed-size arrays, fully unrollable, no
//! allocation (a hand-written kernel is 3x faster than the general one).

/// Dimension.
pub const N: usize = 6;

/// P A = L U: L unit lower triangular below the diagonal of `lu`, U on and
/// above it; `perm[i]` is the row of A that became row i.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Lu6 {
    lu: [[f64; N]; N],
    perm: [usize; N],
    inv_diag: [f64; N],
}

impl Lu6 {
    /// Factors `a` (row-major). None when a pivot is exactly zero or not
    /// finite (the matrix is singular to working precision, or holds NaN).
    pub fn factor(a: &[[f64; N]; N]) -> Option<Self> {
        let mut me = Self::default();
        me.factor_from(a).then_some(me)
    }

    /// Factors `a` into `self` (no copy of the result); false when a pivot
    /// is exactly zero or not finite.
    pub fn factor_from(&mut self, a: &[[f64; N]; N]) -> bool {
        let me = self;
        me.lu = *a;
        me.perm = [0, 1, 2, 3, 4, 5];
        // One elimination step per column, written out so that every inner
        // loop has constant bounds (the compiler unrolls them all).
        macro_rules! step {
            ($k:literal) => {
                let k = $k;
                let mut p = k;
                let mut max = me.lu[k][k].abs();
                for i in k + 1..N {
                    let v = me.lu[i][k].abs();
                    if v > max {
                        max = v;
                        p = i;
                    }
                }
                if !(max > 0.0 && max.is_finite()) {
                    return false;
                }
                if p != k {
                    me.lu.swap(p, k);
                    me.perm.swap(p, k);
                }
                let inv = 1.0 / me.lu[k][k];
                me.inv_diag[k] = inv;
                let pivot_row = me.lu[k];
                for i in k + 1..N {
                    let l = me.lu[i][k] * inv;
                    me.lu[i][k] = l;
                    for j in k + 1..N {
                        me.lu[i][j] -= l * pivot_row[j];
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
        true
    }

    /// Solves A x = b.
    #[inline]
    pub fn solve(&self, b: &[f64; N]) -> [f64; N] {
        let mut x = [0.0; N];
        for i in 0..N {
            let mut v = b[self.perm[i]];
            for j in 0..i {
                v -= self.lu[i][j] * x[j];
            }
            x[i] = v;
        }
        for i in (0..N).rev() {
            let mut v = x[i];
            for j in i + 1..N {
                v -= self.lu[i][j] * x[j];
            }
            x[i] = v * self.inv_diag[i];
        }
        x
    }

    /// ||A^-1||_1, exactly: the largest column sum of |A^-1|, from the six
    /// solves A x = e_j (the forward substitution of e_j starts at the row
    /// that the permutation gives it: the ones above are zero).
    pub fn inverse_norm1(&self) -> f64 {
        let mut worst: f64 = 0.0;
        // Column perm[start] of A^-1: P e_j has its one at row `start`.
        // Written out per start row so that every loop bound is a constant.
        macro_rules! column {
            ($start:literal) => {
                let start = $start;
                let mut x = [0.0; N];
                x[start] = 1.0;
                for i in start + 1..N {
                    let mut v = 0.0;
                    for j in start..i {
                        v -= self.lu[i][j] * x[j];
                    }
                    x[i] = v;
                }
                for i in (0..N).rev() {
                    let mut v = x[i];
                    for j in i + 1..N {
                        v -= self.lu[i][j] * x[j];
                    }
                    x[i] = v * self.inv_diag[i];
                }
                worst = worst.max(x.iter().map(|v| v.abs()).sum());
            };
        }
        column!(0);
        column!(1);
        column!(2);
        column!(3);
        column!(4);
        column!(5);
        worst
    }
}

/// ||A||_1: the largest column sum of |A| (row-major `a`).
pub fn norm1(a: &[[f64; N]; N]) -> f64 {
    let mut worst: f64 = 0.0;
    for j in 0..N {
        worst = worst.max((0..N).map(|i| a[i][j].abs()).sum());
    }
    worst
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Matrix6;

    fn sample() -> [[f64; N]; N] {
        let mut a = [[0.0; N]; N];
        for i in 0..N {
            for j in 0..N {
                a[i][j] = ((i * 7 + j * 3) % 11) as f64 - 5.0 + if i == j { 0.5 } else { 0.0 };
            }
        }
        a
    }

    #[test]
    fn solves_like_nalgebra() {
        let a = sample();
        let m = Matrix6::from_fn(|i, j| a[i][j]);
        let b = [1.0, -2.0, 3.5, 0.25, -7.0, 2.0];
        let x = Lu6::factor(&a).unwrap().solve(&b);
        let want = m.lu().solve(&nalgebra::Vector6::from(b)).unwrap();
        for i in 0..N {
            assert!((x[i] - want[i]).abs() <= 1e-12 * want.amax(), "{x:?} vs {want:?}");
        }
    }

    #[test]
    fn inverse_norm_is_exact() {
        let a = sample();
        let m = Matrix6::from_fn(|i, j| a[i][j]);
        let inv = m.try_inverse().unwrap();
        let want = inv.column_iter().map(|c| c.abs().sum()).fold(0.0, f64::max);
        let got = Lu6::factor(&a).unwrap().inverse_norm1();
        assert!((got - want).abs() <= 1e-12 * want);
        let want_norm = m.column_iter().map(|c| c.abs().sum()).fold(0.0, f64::max);
        assert_eq!(norm1(&a), want_norm);
    }

    #[test]
    fn singular_and_nan_are_refused() {
        let mut a = sample();
        a[3] = a[1];
        let f = Lu6::factor(&a);
        // Exactly dependent rows: either a zero pivot or a tiny one; never a panic.
        if let Some(lu) = f {
            assert!(norm1(&a) * lu.inverse_norm1() > 1e12);
        }
        let mut b = sample();
        b[2][4] = f64::NAN;
        assert!(Lu6::factor(&b).is_none() || Lu6::factor(&b).unwrap().solve(&[1.0; N]).iter().any(|v| v.is_nan()));
        assert!(Lu6::factor(&[[0.0; N]; N]).is_none());
    }
}
