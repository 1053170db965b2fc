//! Geometric paths x(s): a platform motion with its timing taken away, the
//! input of [`crate::retime`].
//!
//! A [`Path`] gives, at a path parameter s in [`Path::start`, `Path::end`],
//! the pose x(s) (m, rad) and its first and second derivatives x_s, x_ss
//! with respect to s (per unit of s and per unit of s squared). Three
//! sources:
//!
//! - [`Path::from_case`]: one of the paper's seven cases, s = its time:
//!   exact, by the harmonic formulas.
//! - [`Path::from_samples`]: a trajectory file, s = the file's t, x_s = its
//!   x' and x_ss = its x'' at every row; between rows the quintic Hermite
//!   polynomial that takes the row's x, x', x'' at both ends (C2, and
//!   exact wherever the motion is a polynomial of degree <= 5 between rows).
//! - [`Path::from_waypoints`]: poses without rates, s = their t: per
//!   coordinate the clamped cubic spline through them with zero first
//!   derivative at both ends (C2; among all C2 interpolants with those end
//!   slopes the one of least integral of x_ss^2, i.e. the least bending,
//!   and with zero end rates it starts and ends without a jerk in the
//!   path's own timing). It is stored as the same rows (x, x_s, x_ss at
//!   each waypoint), and the quintic Hermite of a cubic is the cubic
//!   itself, so there is one evaluator.

use crate::trajectory::{HarmonicTrajectory, Sample, CASE_DURATION};
use crate::Case;

/// The pose and its derivatives with respect to the path parameter.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PathPoint {
    /// The path parameter s.
    pub s: f64,
    /// x(s) (m, rad).
    pub x: [f64; 6],
    /// dx/ds (m, rad per unit of s).
    pub xs: [f64; 6],
    /// d^2x/ds^2 (m, rad per unit of s squared).
    pub xss: [f64; 6],
}

/// Why a path could not be built. Rows are 1-based indices into the input
/// rows (the command line adds the file's line).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PathError {
    /// Fewer than two rows: a path needs a start and an end.
    #[error("a path needs at least two rows, found {found}")]
    TooShort {
        /// How many rows there are.
        found: usize,
    },
    /// A row's t is not larger than the previous row's.
    #[error("row {row}: t = {t} does not increase (previous row: t = {previous})")]
    NotIncreasing {
        /// 1-based row.
        row: usize,
        /// Its t.
        t: f64,
        /// The t of the row before.
        previous: f64,
    },
    /// A number of a row is NaN or infinite.
    #[error("row {row}: `{field}` is not a finite number ({value})")]
    NonFinite {
        /// 1-based row.
        row: usize,
        /// The column's name (`t`, `x`, ..., `ddphi_z`).
        field: &'static str,
        /// The value found.
        value: f64,
    },
}

/// A geometric path (see the module documentation).
#[derive(Debug, Clone, PartialEq)]
pub enum Path {
    /// A built-in case: exact at every s in [0, its period].
    Harmonic(Box<HarmonicTrajectory>),
    /// Rows of (s, x, x_s, x_ss), s strictly increasing; quintic Hermite between them.
    Rows(Vec<PathPoint>),
}

const FIELDS: [&str; 19] = crate::trajectory::TRAJECTORY_HEADER;

impl Path {
    /// The path of case `case` over one period, s = its time (s).
    pub fn from_case(case: Case) -> Self {
        Path::Harmonic(Box::new(case.trajectory()))
    }

    /// The path of a trajectory's samples, s = their t, x_s = x', x_ss = x''.
    pub fn from_samples(samples: &[Sample]) -> Result<Self, PathError> {
        check_rows(samples.len(), |k| samples[k].to_row(), 19)?;
        Ok(Path::Rows(samples.iter().map(|s| PathPoint { s: s.t, x: s.x, xs: s.xd, xss: s.xdd }).collect()))
    }

    /// The clamped cubic spline through waypoints `(t, x)` (see the module
    /// documentation), s = their t.
    pub fn from_waypoints(points: &[(f64, [f64; 6])]) -> Result<Self, PathError> {
        check_rows(
            points.len(),
            |k| {
                let mut row = [0.0; 19];
                row[0] = points[k].0;
                row[1..7].copy_from_slice(&points[k].1);
                row
            },
            7,
        )?;
        let n = points.len();
        let t: Vec<f64> = points.iter().map(|p| p.0).collect();
        let mut rows: Vec<PathPoint> = points.iter().map(|&(s, x)| PathPoint { s, x, ..Default::default() }).collect();
        let mut y = vec![0.0; n];
        let mut moments = vec![0.0; n];
        let mut scratch = vec![0.0; n];
        for k in 0..6 {
            for (j, p) in points.iter().enumerate() {
                y[j] = p.1[k];
            }
            clamped_spline_moments(&t, &y, &mut moments, &mut scratch);
            for j in 0..n {
                let slope = if j + 1 < n {
                    let h = t[j + 1] - t[j];
                    (y[j + 1] - y[j]) / h - h * (2.0 * moments[j] + moments[j + 1]) / 6.0
                } else {
                    let h = t[j] - t[j - 1];
                    (y[j] - y[j - 1]) / h + h * (moments[j - 1] + 2.0 * moments[j]) / 6.0
                };
                rows[j].xs[k] = slope;
                rows[j].xss[k] = moments[j];
            }
            // The end slopes are zero by construction; make them exactly so.
            rows[0].xs[k] = 0.0;
            rows[n - 1].xs[k] = 0.0;
        }
        Ok(Path::Rows(rows))
    }

    /// The first value of s.
    pub fn start(&self) -> f64 {
        match self {
            Path::Harmonic(_) => 0.0,
            Path::Rows(rows) => rows[0].s,
        }
    }

    /// The last value of s.
    pub fn end(&self) -> f64 {
        match self {
            Path::Harmonic(_) => CASE_DURATION,
            Path::Rows(rows) => rows[rows.len() - 1].s,
        }
    }

    /// x, x_s and x_ss at `s` (clamped to [start, end]). Allocation-free;
    /// the rows are found by bisection.
    pub fn eval(&self, s: f64) -> PathPoint {
        let s = s.clamp(self.start(), self.end());
        match self {
            Path::Harmonic(h) => {
                let m = h.sample(s);
                PathPoint { s, x: m.x, xs: m.xd, xss: m.xdd }
            }
            Path::Rows(rows) => {
                // The segment [rows[k], rows[k + 1]] holding s.
                let k = rows.partition_point(|r| r.s <= s).clamp(1, rows.len() - 1) - 1;
                let (p, q) = (&rows[k], &rows[k + 1]);
                if s == p.s {
                    return *p;
                }
                if s == q.s {
                    return *q;
                }
                quintic_hermite(p, q, s)
            }
        }
    }
}

/// Checks `n` rows (19 numbers each as a trajectory row, of which the
/// first `width` are read): at least two, finite, t strictly increasing.
fn check_rows(n: usize, row: impl Fn(usize) -> [f64; 19], width: usize) -> Result<(), PathError> {
    if n < 2 {
        return Err(PathError::TooShort { found: n });
    }
    let mut previous = f64::NEG_INFINITY;
    for k in 0..n {
        let r = row(k);
        for (j, &v) in r[..width].iter().enumerate() {
            if !v.is_finite() {
                return Err(PathError::NonFinite { row: k + 1, field: FIELDS[j], value: v });
            }
        }
        if r[0] <= previous {
            return Err(PathError::NotIncreasing { row: k + 1, t: r[0], previous });
        }
        previous = r[0];
    }
    Ok(())
}

/// The second derivatives M_j of the cubic spline through (t_j, y_j) with
/// zero first derivative at both ends (the tridiagonal system of the
/// moments, solved by the Thomas algorithm; it is strictly diagonally
/// dominant, so no pivoting is needed).
fn clamped_spline_moments(t: &[f64], y: &[f64], m: &mut [f64], c: &mut [f64]) {
    let n = t.len();
    let h = |j: usize| t[j + 1] - t[j];
    // Row j: sub * M_{j-1} + diag * M_j + sup * M_{j+1} = rhs.
    let row = |j: usize| -> (f64, f64, f64, f64) {
        if j == 0 {
            let h0 = h(0);
            (0.0, 2.0 * h0, h0, 6.0 * ((y[1] - y[0]) / h0))
        } else if j == n - 1 {
            let hl = h(n - 2);
            (hl, 2.0 * hl, 0.0, -6.0 * ((y[n - 1] - y[n - 2]) / hl))
        } else {
            let (hp, hn) = (h(j - 1), h(j));
            (hp, 2.0 * (hp + hn), hn, 6.0 * ((y[j + 1] - y[j]) / hn - (y[j] - y[j - 1]) / hp))
        }
    };
    // Forward sweep: c = modified super-diagonal, m = modified right-hand side.
    let (_, d0, s0, r0) = row(0);
    c[0] = s0 / d0;
    m[0] = r0 / d0;
    for j in 1..n {
        let (sub, diag, sup, rhs) = row(j);
        let denom = diag - sub * c[j - 1];
        c[j] = sup / denom;
        m[j] = (rhs - sub * m[j - 1]) / denom;
    }
    for j in (0..n - 1).rev() {
        m[j] -= c[j] * m[j + 1];
    }
}

/// The quintic Hermite interpolant between rows `p` and `q` at `s`.
fn quintic_hermite(p: &PathPoint, q: &PathPoint, s: f64) -> PathPoint {
    let h = q.s - p.s;
    let tau = (s - p.s) / h;
    let mut out = PathPoint { s, ..Default::default() };
    for k in 0..6 {
        // p(tau) = c0 + c1 tau + ... + c5 tau^5 on tau in [0, 1].
        let dp = q.x[k] - p.x[k];
        let (v0, v1) = (h * p.xs[k], h * q.xs[k]);
        let (a0, a1) = (h * h * p.xss[k], h * h * q.xss[k]);
        let c0 = p.x[k];
        let c1 = v0;
        let c2 = 0.5 * a0;
        let c3 = 10.0 * dp - 6.0 * v0 - 4.0 * v1 - 1.5 * a0 + 0.5 * a1;
        let c4 = -15.0 * dp + 8.0 * v0 + 7.0 * v1 + 1.5 * a0 - a1;
        let c5 = 6.0 * dp - 3.0 * v0 - 3.0 * v1 - 0.5 * a0 + 0.5 * a1;
        let value = c0 + tau * (c1 + tau * (c2 + tau * (c3 + tau * (c4 + tau * c5))));
        let d1 = c1 + tau * (2.0 * c2 + tau * (3.0 * c3 + tau * (4.0 * c4 + tau * 5.0 * c5)));
        let d2 = 2.0 * c2 + tau * (6.0 * c3 + tau * (12.0 * c4 + tau * 20.0 * c5));
        out.x[k] = value;
        out.xs[k] = d1 / h;
        out.xss[k] = d2 / (h * h);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol * (1.0 + a.abs().max(b.abs()))
    }

    #[test]
    fn quintic_hermite_reproduces_a_quintic_and_its_derivatives() {
        // y = 1 + 2 s - s^2 + 0.5 s^3 - 0.25 s^4 + 0.1 s^5 on two rows 0.3 and 1.7.
        let f = |s: f64| 1.0 + 2.0 * s - s * s + 0.5 * s.powi(3) - 0.25 * s.powi(4) + 0.1 * s.powi(5);
        let df = |s: f64| 2.0 - 2.0 * s + 1.5 * s * s - s.powi(3) + 0.5 * s.powi(4);
        let ddf = |s: f64| -2.0 + 3.0 * s - 3.0 * s * s + 2.0 * s.powi(3);
        let row = |s: f64| PathPoint { s, x: [f(s); 6], xs: [df(s); 6], xss: [ddf(s); 6] };
        let path = Path::Rows(vec![row(0.3), row(1.7)]);
        for k in 0..=20 {
            let s = 0.3 + 1.4 * k as f64 / 20.0;
            let p = path.eval(s);
            assert!(close(p.x[0], f(s), 1e-14), "{s}: {} vs {}", p.x[0], f(s));
            assert!(close(p.xs[3], df(s), 1e-13), "{s}");
            assert!(close(p.xss[5], ddf(s), 1e-12), "{s}");
        }
    }

    #[test]
    fn rows_are_taken_exactly_and_s_is_clamped() {
        let samples = Case::new(3).unwrap().samples(11);
        let path = Path::from_samples(&samples).unwrap();
        for s in &samples {
            let p = path.eval(s.t);
            assert_eq!((p.x, p.xs, p.xss), (s.x, s.xd, s.xdd));
        }
        assert_eq!(path.eval(-1.0).x, samples[0].x);
        assert_eq!(path.eval(1e9).x, samples[10].x);
    }

    #[test]
    fn a_sampled_case_is_close_to_the_exact_case_between_rows() {
        let case = Case::new(7).unwrap();
        let exact = Path::from_case(case);
        let sampled = Path::from_samples(&case.samples(201)).unwrap();
        let mut worst: f64 = 0.0;
        for k in 0..1000 {
            let s = CASE_DURATION * (k as f64 + 0.37) / 1000.0;
            let (a, b) = (exact.eval(s), sampled.eval(s));
            for j in 0..6 {
                worst = worst.max((a.x[j] - b.x[j]).abs()).max((a.xs[j] - b.xs[j]).abs() * 0.1);
            }
        }
        // Rows 0.031 s apart, |x^(6)| <= 0.2 * 3^6: error <= h^6/(6!*64) ... well below 1e-9.
        assert!(worst < 1e-9, "{worst}");
    }

    #[test]
    fn the_clamped_spline_interpolates_with_zero_end_rates_and_is_c2() {
        let pts: Vec<(f64, [f64; 6])> = vec![
            (0.0, [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]),
            (0.5, [0.1, -0.05, 1.02, 0.01, 0.0, 0.05]),
            (1.5, [0.2, 0.05, 0.98, -0.02, 0.03, 0.1]),
            (2.0, [0.15, 0.1, 1.0, 0.0, 0.0, 0.0]),
        ];
        let path = Path::from_waypoints(&pts).unwrap();
        let Path::Rows(rows) = &path else { panic!() };
        assert_eq!(rows[0].xs, [0.0; 6]);
        assert_eq!(rows[3].xs, [0.0; 6]);
        for (s, x) in &pts {
            assert_eq!(path.eval(*s).x, *x);
        }
        // Continuity of x_s and x_ss across the inner waypoints (left and right limits).
        for &(s, _) in &pts[1..3] {
            let (l, r) = (path.eval(s - 1e-9), path.eval(s + 1e-9));
            for k in 0..6 {
                assert!((l.xs[k] - r.xs[k]).abs() < 1e-7, "{s} {k}");
                assert!((l.xss[k] - r.xss[k]).abs() < 1e-6, "{s} {k}");
            }
        }
        // x_s is the derivative of x, x_ss of x_s (central differences inside a segment).
        let (s, e) = (1.1, 1e-5);
        let (m, p, c) = (path.eval(s - e), path.eval(s + e), path.eval(s));
        for k in 0..6 {
            assert!((c.xs[k] - (p.x[k] - m.x[k]) / (2.0 * e)).abs() < 1e-8);
            assert!((c.xss[k] - (p.xs[k] - m.xs[k]) / (2.0 * e)).abs() < 1e-7);
        }
        // Between waypoints it is a cubic: x_ss is linear in s (a cubic's third derivative is constant).
        let (a, b, mid) = (path.eval(0.6), path.eval(1.4), path.eval(1.0));
        for k in 0..6 {
            assert!((mid.xss[k] - 0.5 * (a.xss[k] + b.xss[k])).abs() < 1e-12);
        }
    }

    #[test]
    fn two_waypoints_give_the_smooth_step() {
        let path = Path::from_waypoints(&[(0.0, [0.0; 6]), (2.0, [1.0; 6])]).unwrap();
        // 3 (s/2)^2 - 2 (s/2)^3.
        for k in 0..=10 {
            let s = 0.2 * k as f64;
            let u = s / 2.0;
            assert!(close(path.eval(s).x[2], 3.0 * u * u - 2.0 * u * u * u, 1e-15));
        }
    }

    #[test]
    fn bad_rows_are_named() {
        let w = |t: f64, v: f64| (t, [v, 0.0, 1.0, 0.0, 0.0, 0.0]);
        assert_eq!(Path::from_waypoints(&[w(0.0, 0.0)]), Err(PathError::TooShort { found: 1 }));
        assert_eq!(
            Path::from_waypoints(&[w(0.0, 0.0), w(1.0, 0.0), w(1.0, 0.1)]),
            Err(PathError::NotIncreasing { row: 3, t: 1.0, previous: 1.0 })
        );
        let e = Path::from_waypoints(&[w(0.0, 0.0), w(1.0, f64::NAN)]).unwrap_err();
        assert!(matches!(e, PathError::NonFinite { row: 2, field: "x", .. }), "{e}");
        let mut samples = Case::new(1).unwrap().samples(3);
        samples[1].xdd[2] = f64::INFINITY;
        let e = Path::from_samples(&samples).unwrap_err();
        assert!(matches!(e, PathError::NonFinite { row: 2, field: "az", .. }), "{e}");
    }
}
