//! The classical washout's linear filters (`docs/cueing.md`, sections 3
//! and 4): a transfer function in controllable canonical form discretized
//! by Tustin's rule, and the denominators of the translational, tilt and
//! rotational channels. Re-exported by [`crate::cueing`].

use nalgebra::{SMatrix, SVector};

/// A transfer function s^m / (s^N + a_{N-1} s^{N-1} + ... + a_0) in
/// controllable canonical form (states z, z', ..., z^(N-1), z^(N) = u - a.z),
/// discretized by the trapezoidal rule s_k = s_{k-1} + h/2 (s'_{k-1} + s'_k),
/// which is Tustin's substitution s = (2/h)(z - 1)/(z + 1) for every output
/// C s: s_k = Ad s_{k-1} + Bh (u_{k-1} + u_k).
#[derive(Debug, Clone, PartialEq)]
pub struct Tustin<const N: usize> {
    /// The denominator's coefficients a_0..a_{N-1}.
    pub a: [f64; N],
    /// (I - hA/2)^-1 (I + hA/2).
    pub ad: SMatrix<f64, N, N>,
    /// (I - hA/2)^-1 B h/2.
    pub bh: SVector<f64, N>,
}

impl<const N: usize> Tustin<N> {
    /// The discretization at step `h` (s) of the denominator `a`.
    pub fn new(a: [f64; N], h: f64) -> Self {
        let mut am = SMatrix::<f64, N, N>::zeros();
        for i in 0..N - 1 {
            am[(i, i + 1)] = 1.0;
        }
        for (j, aj) in a.iter().enumerate() {
            am[(N - 1, j)] = -aj;
        }
        let eye = SMatrix::<f64, N, N>::identity();
        // I - hA/2 is singular only if 2/h > 0 is an eigenvalue of A; the
        // filters here are stable (every eigenvalue in the left half plane).
        let inv = (eye - am * (h / 2.0)).try_inverse().unwrap_or(eye);
        let mut b = SVector::<f64, N>::zeros();
        b[N - 1] = h / 2.0;
        Self { a, ad: inv * (eye + am * (h / 2.0)), bh: inv * b }
    }

    /// The state after one step from `s` with inputs `u_prev`, `u`.
    #[inline]
    pub fn step(&self, s: &SVector<f64, N>, u_prev: f64, u: f64) -> SVector<f64, N> {
        self.ad * s + self.bh * (u_prev + u)
    }

    /// z^(N) = u - a.s, the highest derivative.
    #[inline]
    pub fn top(&self, s: &SVector<f64, N>, u: f64) -> f64 {
        let mut v = u;
        for j in 0..N {
            v -= self.a[j] * s[j];
        }
        v
    }

    /// (Ad^m, sum_{j<m} Ad^j 2 Bh): m steps ahead under a held input, s_{k+m} = P s_k + G u.
    pub fn ahead(&self, m: usize) -> (SMatrix<f64, N, N>, SVector<f64, N>) {
        let mut p = SMatrix::<f64, N, N>::identity();
        let mut g = SVector::<f64, N>::zeros();
        for _ in 0..m {
            g += p * self.bh * 2.0;
            p = self.ad * p;
        }
        (p, g)
    }
}

/// The translational channel's denominator (s^2 + 2 zeta w s + w^2)(s + w_b).
pub fn translation_denominator(w: f64, zeta: f64, wb: f64) -> [f64; 3] {
    [w * w * wb, w * w + 2.0 * zeta * w * wb, 2.0 * zeta * w + wb]
}

/// A second-order denominator s^2 + 2 zeta w s + w^2.
pub fn second_order(w: f64, zeta: f64) -> [f64; 2] {
    [w * w, 2.0 * zeta * w]
}
