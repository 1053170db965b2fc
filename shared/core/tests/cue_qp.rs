//! The cueing MPC's QP solver (`sgp_core::cue_qp`) against an exact
//! enumeration of active sets on small random problems: the same minimizer
//! to rounding, the KKT conditions, and infeasible problems refused; its
//! shortcuts against the plain solve (to the bit), and its warm start
//! against the cold solve (the same optimum); the refinement stops only
//! where the active rows' residual is at rounding.

mod common;

use common::Rng;
use sgp_core::cue_qp::{DualQp, QpError, FEASIBILITY_TOL, REFINE_STEPS};
use sgp_core::lanes::Simd;

/// Solves the dense system a x = b (Gaussian elimination with partial
/// pivoting); None when singular.
fn solve_dense(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Option<Vec<f64>> {
    let n = b.len();
    for c in 0..n {
        let p = (c..n).max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))?;
        if a[p][c].abs() < 1e-12 {
            return None;
        }
        a.swap(c, p);
        b.swap(c, p);
        for r in c + 1..n {
            let k = a[r][c] / a[c][c];
            for j in c..n {
                a[r][j] -= k * a[c][j];
            }
            b[r] -= k * b[c];
        }
    }
    let mut x = vec![0.0; n];
    for r in (0..n).rev() {
        x[r] = (b[r] - (r + 1..n).map(|j| a[r][j] * x[j]).sum::<f64>()) / a[r][r];
    }
    Some(x)
}

/// The minimizer by enumeration: every subset S of rows as equalities
/// (the KKT system [H G_S^T; G_S 0]), kept when primal feasible with
/// multipliers >= 0 (strictly convex: that point is the unique minimizer).
fn brute_force(h: &[f64], n: usize, g: &[f64], m: usize, f: &[f64], b: &[f64]) -> Option<Vec<f64>> {
    for mask in 0u32..1 << m {
        let rows: Vec<usize> = (0..m).filter(|r| mask >> r & 1 == 1).collect();
        if rows.len() > n {
            continue;
        }
        let k = n + rows.len();
        let mut a = vec![vec![0.0; k]; k];
        let mut rhs = vec![0.0; k];
        for i in 0..n {
            for j in 0..n {
                a[i][j] = h[i * n + j];
            }
            rhs[i] = -f[i];
        }
        for (s, &r) in rows.iter().enumerate() {
            for j in 0..n {
                a[n + s][j] = g[r * n + j];
                a[j][n + s] = g[r * n + j];
            }
            rhs[n + s] = b[r];
        }
        let Some(x) = solve_dense(a, rhs) else { continue };
        let u = &x[..n];
        let feasible = (0..m).all(|r| (0..n).map(|j| g[r * n + j] * u[j]).sum::<f64>() <= b[r] + 1e-10);
        if feasible && x[n..].iter().all(|&l| l >= -1e-10) {
            return Some(u.to_vec());
        }
    }
    None
}

fn random_problem(rng: &mut Rng, n: usize, m: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) {
    let a: Vec<f64> = (0..n * n).map(|_| rng.next()).collect();
    let mut h = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..n {
            h[i * n + j] = (0..n).map(|p| a[i * n + p] * a[j * n + p]).sum::<f64>() + if i == j { 0.1 } else { 0.0 };
        }
    }
    let g: Vec<f64> = (0..m * n).map(|_| rng.next()).collect();
    let f: Vec<f64> = (0..n).map(|_| 3.0 * rng.next()).collect();
    let b: Vec<f64> = (0..m).map(|_| 0.5 * rng.next()).collect();
    (h, g, f, b)
}

/// A random problem shaped like the MPC's: `per_block` rows per variable,
/// a row of block k not depending on the variables of later blocks (G's
/// columns start with zeros).
fn mpc_shaped(rng: &mut Rng, n: usize, per_block: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) {
    let m = n * per_block;
    let (h, mut g, f, b) = random_problem(rng, n, m);
    for r in 0..m {
        for c in r / per_block + 1..n {
            g[r * n + c] = 0.0;
        }
    }
    (h, g, f, b)
}

/// An MPC-shaped problem's linear term and bounds drifting in time, as the
/// cueing's do from step to step: f = f0 + t df and
/// b = |b0| + 0.1 + swing sin(t db), with df and db drawn once.
struct Drift {
    f0: Vec<f64>,
    b0: Vec<f64>,
    df: Vec<f64>,
    db: Vec<f64>,
}

impl Drift {
    /// The drift from `f0` and `b0`, its rates drawn from `rng` (n, then m).
    fn new(rng: &mut Rng, f0: Vec<f64>, b0: Vec<f64>) -> Self {
        let df = (0..f0.len()).map(|_| rng.next()).collect();
        let db = (0..b0.len()).map(|_| rng.next()).collect();
        Self { f0, b0, df, db }
    }

    /// (f, b) at time `t`.
    fn at(&self, t: f64, swing: f64) -> (Vec<f64>, Vec<f64>) {
        let f = self.f0.iter().zip(&self.df).map(|(f0, df)| f0 + t * df).collect();
        let b = self.b0.iter().zip(&self.db).map(|(b0, db)| b0.abs() + 0.1 + swing * (t * db).sin()).collect();
        (f, b)
    }
}

#[test]
fn matches_the_enumeration_of_active_sets() {
    let mut rng = Rng(0x2545_f491_4f6c_dd1d);
    let (mut solved, mut infeasible, mut active) = (0, 0, 0);
    for trial in 0..400 {
        let n = 2 + trial % 3;
        let m = 3 + trial % 5;
        let (h, g, f, b) = random_problem(&mut rng, n, m);
        let mut qp = DualQp::new(&h, n, &g, m).unwrap();
        let want = brute_force(&h, n, &g, m, &f, &b);
        // Twice: cold, then warm-started from its own active set.
        for _ in 0..2 {
            match (qp.solve(&f, &b).map(|u| u.to_vec()), &want) {
                (Ok(u), Some(w)) => {
                    for j in 0..n {
                        assert!((u[j] - w[j]).abs() < 1e-7 * (1.0 + w[j].abs()), "trial {trial}: {u:?} vs {w:?}");
                    }
                    // KKT: H u + f + G^T lambda = 0, lambda >= 0, complementarity.
                    let lam = qp.multipliers();
                    for i in 0..n {
                        let r = (0..n).map(|j| h[i * n + j] * u[j]).sum::<f64>()
                            + f[i]
                            + (0..m).map(|r| g[r * n + i] * lam[r]).sum::<f64>();
                        assert!(r.abs() < 1e-7, "trial {trial}: stationarity {r}");
                    }
                    for r in 0..m {
                        let slack = b[r] - (0..n).map(|j| g[r * n + j] * u[j]).sum::<f64>();
                        assert!(lam[r] >= 0.0 && (lam[r] * slack).abs() < 1e-7, "trial {trial}: row {r}");
                    }
                }
                (Err(QpError::Infeasible), None) => {}
                (got, want) => panic!("trial {trial}: {got:?} vs {want:?}"),
            }
        }
        match want {
            Some(_) => {
                solved += 1;
                active += (qp.active() > 0) as usize;
            }
            None => infeasible += 1,
        }
    }
    // The draw covers both kinds and active constraints.
    assert!(solved > 100 && infeasible > 10 && active > 100, "{solved} {infeasible} {active}");
}

#[test]
fn a_hessian_that_is_not_positive_definite_is_refused() {
    let h = [1.0, 0.0, 0.0, -1.0];
    assert_eq!(DualQp::new(&h, 2, &[1.0, 0.0], 1).unwrap_err(), QpError::NotPositiveDefinite);
}

/// The solver's shortcuts (`DualQp::with_shortcuts`: the warm start's
/// factor kept from the last call, G's leading zeros and the zero
/// multipliers skipped in the sums over the rows) give the same answer to
/// the bit as the plain solve: on sequences of drifting problems shaped
/// like the MPC's (a row of block k does not depend on the variables of
/// later blocks, so G's columns start with zeros), warm-started call after
/// call, with resets, a clone in the middle, and problems whose sums are
/// exact zeros (f = 0, bounds of either zero), infeasible ones among them;
/// the plain solve on the portable build, the shortcuts on both.
#[test]
fn the_shortcuts_give_the_plain_answer_to_the_bit() {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    let (mut answers, mut refused, mut warm) = (0, 0, 0);
    for trial in 0..60 {
        let n = 2 + trial % 7;
        let per_block = 2 + trial % 3;
        let m = n * per_block;
        let (h, g, f0, b0) = mpc_shaped(&mut rng, n, per_block);
        // The plain solve on the portable build against the shortcuts on
        // the AVX2 build (where the CPU has it) and on the portable one.
        let simd = if trial % 2 == 0 { Simd::Avx2 } else { Simd::Portable };
        let mut plain = DualQp::new(&h, n, &g, m).unwrap().with_shortcuts(false).with_simd(Simd::Portable);
        let mut fast = DualQp::new(&h, n, &g, m).unwrap().with_simd(simd);
        let drift = Drift::new(&mut rng, f0, b0);
        for step in 0..40 {
            let (mut f, mut b) = drift.at(0.15 * step as f64, 0.3);
            match step % 13 {
                // Exact zeros: u0 = 0, d = h, bounds of either zero.
                5 => {
                    f.fill(0.0);
                    b.iter_mut().enumerate().for_each(|(r, v)| *v = if r % 2 == 0 { -0.0 } else { v.abs() });
                }
                9 => {
                    fast.reset();
                    plain.reset();
                }
                11 => fast = fast.clone(),
                _ => {}
            }
            match (fast.solve(&f, &b).map(bits), plain.solve(&f, &b).map(bits)) {
                (Ok(a), Ok(p)) => {
                    assert_eq!(a, p, "trial {trial} step {step}: the answer");
                    assert_eq!(bits(fast.multipliers()), bits(plain.multipliers()), "trial {trial} step {step}");
                    answers += 1;
                    warm += (fast.active() > 0) as usize;
                }
                (Err(a), Err(p)) => {
                    assert_eq!(a, p);
                    refused += 1;
                }
                (a, p) => panic!("trial {trial} step {step}: {a:?} vs {p:?}"),
            }
            assert_eq!(fast.active(), plain.active(), "trial {trial} step {step}: the warm start");
        }
    }
    // Both kinds, and warm starts with active rows.
    assert!(answers > 1000 && refused > 50 && warm > 500, "{answers} {refused} {warm}");
}

/// The warm start (the last active set without its rows whose multipliers
/// are no longer positive) reaches the cold solve's optimum: on sequences of
/// drifting MPC-shaped problems, call after call, the warm-started answer
/// has the active set of a cold solve (a workspace reset before every
/// call), and both refuse the same infeasible problems. The answers agree
/// to 1e-12 of their size in nearly every call and to `FEASIBILITY_TOL` in
/// all: the rest is the regularization's and the free set's order's
/// rounding in ill-conditioned sets, the same with a warm start that kept
/// every row (the first kind below) as with one that dropped rows (where the
/// solver used to start cold: the second). The draw covers both kinds,
/// drops that kept rows, and refusals.
#[test]
fn the_warm_start_reaches_the_cold_optimum() {
    let mut rng = Rng(0x0bad_5eed_1234_5678);
    // Per kind (kept all, dropped some, no warm start): answers, within 1e-12.
    let (mut answers, mut close) = ([0usize; 3], [0usize; 3]);
    let (mut refused, mut partial) = (0, 0);
    let sorted = |v: &[usize]| {
        let mut v = v.to_vec();
        v.sort_unstable();
        v
    };
    for trial in 0..80 {
        let n = 2 + trial % 11;
        let per_block = 2 + trial % 7;
        let m = n * per_block;
        let (h, g, f0, b0) = mpc_shaped(&mut rng, n, per_block);
        let mut warm = DualQp::new(&h, n, &g, m).unwrap();
        let mut cold = DualQp::new(&h, n, &g, m).unwrap();
        let drift = Drift::new(&mut rng, f0, b0);
        for step in 0..60 {
            let (f, b) = drift.at(0.2 * step as f64, 0.4);
            let had = warm.active();
            cold.reset();
            match (warm.solve(&f, &b).map(|u| u.to_vec()), cold.solve(&f, &b).map(|u| u.to_vec())) {
                (Ok(a), Ok(c)) => {
                    let at = format!("trial {trial} step {step}");
                    assert_eq!(sorted(warm.active_rows()), sorted(cold.active_rows()), "{at}: the active set");
                    let size = |v: &[f64]| v.iter().fold(1.0f64, |s, x| s.max(x.abs()));
                    let apart =
                        |a: &[f64], c: &[f64]| a.iter().zip(c).fold(0.0f64, |s, (x, y)| s.max((x - y).abs())) / size(c);
                    let (du, dl) = (apart(&a, &c), apart(warm.multipliers(), cold.multipliers()));
                    assert!(du <= FEASIBILITY_TOL && dl <= FEASIBILITY_TOL, "{at}: {a:?} vs {c:?}");
                    let kind = if warm.warm_dropped() > 0 {
                        1
                    } else if had > 0 {
                        0
                    } else {
                        2
                    };
                    answers[kind] += 1;
                    close[kind] += (du <= 1e-12 && dl <= 1e-12) as usize;
                    partial += (warm.warm_dropped() > 0 && warm.active() > 0 && warm.warm_dropped() < had) as usize;
                }
                (Err(a), Err(c)) => {
                    assert_eq!(a, c);
                    refused += 1;
                }
                (a, c) => panic!("trial {trial} step {step}: {a:?} vs {c:?}"),
            }
        }
    }
    eprintln!("answers {answers:?}, within 1e-12 {close:?}, refused {refused}, partial drops {partial}");
    for kind in 0..2 {
        assert!(answers[kind] > 200 && close[kind] * 10 >= answers[kind] * 9, "{answers:?} {close:?}");
    }
    assert!(refused > 100 && partial > 100, "{refused} {partial}");
}

/// The refinement's stop (`DualQp::refine_steps`): a call that stops before
/// `REFINE_STEPS` leaves multipliers that solve the unregularized active
/// system M_FF lambda_F = -d_F to rounding, the residual within a few
/// times eps of the size of its terms (M = G H^-1 G^T, d = h - G u0 and
/// u0 = -H^-1 f formed here apart, densely: their own rounding is within
/// that size), while the regularized solve alone leaves 1e-12 of it (the
/// regularization's bias, `cue_qp::REGULARIZATION`); and most calls with
/// active rows stop after a step or two. On drifting MPC-shaped problems,
/// warm-started.
#[test]
fn the_refinement_stops_only_at_rounding() {
    let mut rng = Rng(0x5151_2024_dead_beef);
    let (mut active_calls, mut early, mut steps, mut worst) = (0usize, 0usize, 0usize, 0.0f64);
    for trial in 0..40 {
        let n = 3 + trial % 10;
        let per_block = 2 + trial % 6;
        let m = n * per_block;
        let (h, g, f0, b0) = mpc_shaped(&mut rng, n, per_block);
        let hinv: Vec<Vec<f64>> = (0..n)
            .map(|j| {
                let a = (0..n).map(|r| h[r * n..(r + 1) * n].to_vec()).collect();
                solve_dense(a, (0..n).map(|i| if i == j { 1.0 } else { 0.0 }).collect()).unwrap()
            })
            .collect();
        // hinv[j] is column j of H^-1 (H symmetric: also its row j).
        let hg: Vec<Vec<f64>> =
            (0..m).map(|r| (0..n).map(|i| (0..n).map(|p| hinv[p][i] * g[r * n + p]).sum()).collect()).collect();
        let mm = |r: usize, c: usize| -> f64 { (0..n).map(|p| g[r * n + p] * hg[c][p]).sum() };
        let mut qp = DualQp::new(&h, n, &g, m).unwrap();
        let drift = Drift::new(&mut rng, f0, b0);
        for step in 0..40 {
            let (f, b) = drift.at(0.2 * step as f64, 0.4);
            if qp.solve(&f, &b).is_err() || qp.active() == 0 {
                continue;
            }
            active_calls += 1;
            steps += qp.refine_steps();
            if qp.refine_steps() == REFINE_STEPS {
                continue;
            }
            early += 1;
            let u0: Vec<f64> = (0..n).map(|i| -(0..n).map(|p| hinv[p][i] * f[p]).sum::<f64>()).collect();
            let lam = qp.multipliers();
            let rows = qp.active_rows();
            for &r in rows {
                let gu0: Vec<f64> = (0..n).map(|p| g[r * n + p] * u0[p]).collect();
                let terms: Vec<f64> = rows.iter().map(|&c| mm(r, c) * lam[c]).collect();
                let d = b[r] - gu0.iter().sum::<f64>();
                let residual = d + terms.iter().sum::<f64>();
                let size = b[r].abs() + gu0.iter().chain(&terms).map(|v| v.abs()).sum::<f64>();
                let rel = residual.abs() / size;
                worst = worst.max(rel);
                assert!(rel <= 64.0 * f64::EPSILON, "trial {trial} step {step}: residual {rel:e} of its size");
            }
        }
    }
    eprintln!("{active_calls} calls with active rows, {early} stopped early, {steps} steps, worst {worst:e}");
    assert!(active_calls > 500 && early * 10 >= active_calls * 9, "{active_calls} {early}");
    assert!(steps <= 2 * active_calls, "{steps} steps in {active_calls} calls");
}

/// A random H = Q diag(1, .., kappa^-1) Q^T of condition number `kappa`
/// (Q orthonormal: Gram-Schmidt of a random matrix, the eigenvalues
/// spread evenly in log), symmetric to the bit.
fn ill_conditioned(rng: &mut Rng, n: usize, kappa: f64) -> Vec<f64> {
    let mut q: Vec<Vec<f64>> = (0..n).map(|_| (0..n).map(|_| rng.next()).collect()).collect();
    for i in 0..n {
        for j in 0..i {
            let d: f64 = (0..n).map(|p| q[i][p] * q[j][p]).sum();
            for p in 0..n {
                q[i][p] -= d * q[j][p];
            }
        }
        let norm = q[i].iter().map(|v| v * v).sum::<f64>().sqrt();
        q[i].iter_mut().for_each(|v| *v /= norm);
    }
    let ev: Vec<f64> = (0..n).map(|i| kappa.powf(-(i as f64) / (n - 1) as f64)).collect();
    let mut h = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..=i {
            let v = (0..n).map(|p| q[p][i] * ev[p] * q[p][j]).sum();
            (h[i * n + j], h[j * n + i]) = (v, v);
        }
    }
    h
}

/// Feasible problems (a strictly feasible point by construction) on an
/// ill-conditioned H, kappa 1e6 - 1e8 (the cueing MPC's own Hessians have
/// 4e3 - 9.3e6 with the default weights). u = u0 - H^-1 G^T lambda cancels
/// large terms there, and before the primal correction
/// (`DualQp::primal_corrections`) its rounding refused 2 of 1,539 such
/// problems at 1e6, 8 at 1e7 and 175 at 1e8 (this test's draw of 2,000
/// each: 0, 12 and 242; with the correction but a single pass: 0, 8, 80).
/// Now none is refused at 1e6, at most 1 in 1,000 at 1e7 and 1 in 100 at
/// 1e8 (the draw: 0, 1, 11); every answer meets the KKT conditions, and
/// the corrected ones with up to 10 rows are the enumeration's minimizer.
#[test]
fn an_ill_conditioned_hessian_is_solved_not_refused() {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let (mut corrected, mut enumerated, mut worst_u, mut worst_kkt) = (0, 0, 0.0f64, 0.0f64);
    let (mut refused, mut tried) = ([0; 3], [0; 3]);
    for trial in 0..6000 {
        let n = 2 + trial % 4;
        let m = 2 * n + 2;
        let e = trial / 4 % 3;
        let h = ill_conditioned(&mut rng, n, 10f64.powi(6 + e as i32));
        let g: Vec<f64> = (0..m * n).map(|_| rng.next()).collect();
        let f: Vec<f64> = (0..n).map(|_| 3.0 * rng.next()).collect();
        let inside: Vec<f64> = (0..n).map(|_| rng.next()).collect();
        let b: Vec<f64> =
            (0..m).map(|r| (0..n).map(|p| g[r * n + p] * inside[p]).sum::<f64>() + 0.5 * rng.next().abs()).collect();
        let mut qp = DualQp::new(&h, n, &g, m).unwrap();
        tried[e] += 1;
        let Ok(u) = qp.solve(&f, &b).map(|u| u.to_vec()) else {
            refused[e] += 1;
            continue;
        };
        let lam = qp.multipliers();
        let bmax = b.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let lmax = lam.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        for r in 0..m {
            let slack = b[r] - (0..n).map(|j| g[r * n + j] * u[j]).sum::<f64>();
            assert!(slack >= -FEASIBILITY_TOL * bmax, "trial {trial}: row {r} exceeded by {:e}", -slack);
            assert!(lam[r] >= 0.0, "trial {trial}: lambda {r} = {}", lam[r]);
            worst_kkt = worst_kkt.max((lam[r] * slack).abs() / (1.0 + lmax) / bmax);
        }
        for i in 0..n {
            let terms =
                [(0..n).map(|j| h[i * n + j] * u[j]).sum::<f64>(), f[i], (0..m).map(|r| g[r * n + i] * lam[r]).sum()];
            let size: f64 = terms.iter().map(|v| v.abs()).sum();
            worst_kkt = worst_kkt.max(terms.iter().sum::<f64>().abs() / size);
        }
        if qp.primal_corrections() == 0 {
            continue;
        }
        corrected += 1;
        if m <= 10 {
            enumerated += 1;
            let want = brute_force(&h, n, &g, m, &f, &b).expect("a feasible problem");
            let scale = 1.0 + want.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            worst_u = worst_u.max(u.iter().zip(&want).map(|(a, w)| (a - w).abs()).fold(0.0, f64::max) / scale);
        }
    }
    eprintln!(
        "refused {refused:?} of {tried:?}; corrected {corrected} ({enumerated} enumerated), worst apart {worst_u:e}, worst KKT {worst_kkt:e}"
    );
    let within = refused[0] == 0 && refused[1] * 1000 <= tried[1] && refused[2] * 100 <= tried[2];
    assert!(within, "refused {refused:?} of {tried:?}");
    assert!(worst_kkt < 1e-6 && worst_u < 1e-6, "{worst_kkt:e} {worst_u:e}");
    // The draw reaches the correction.
    assert!(corrected > 50 && enumerated > 20, "{corrected} {enumerated}");
}
