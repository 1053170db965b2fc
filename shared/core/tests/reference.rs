//! Both solvers against the independent reference (Pinocchio) on every
//! reference case: max |error| / max |reference| <= 5e-14 per column of tau and
//! lambda; and the substructure and dense routes against each other.

mod common;

use common::{platform, table, trajectory, worst_column, CASES};
use sgp_core::dense::{self, DenseWorkspace};
use sgp_core::{substructure, Solution, Workspace};

const REFERENCE_TOLERANCE: f64 = 5e-14;
const CROSS_TOLERANCE: f64 = 5e-14;

fn row(t: f64, s: &Solution) -> Vec<f64> {
    let mut r = vec![t];
    r.extend_from_slice(&s.tau);
    r.extend_from_slice(&s.lambda);
    r
}

fn solve_all(case: &str, plat: &str) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let model = platform(plat);
    let mut ws = Workspace::new(&model);
    let mut dws = DenseWorkspace::new(&model);
    let mut sub = Vec::new();
    let mut den = Vec::new();
    for s in trajectory(case) {
        substructure::solve(&model, &mut ws, &s).unwrap_or_else(|e| panic!("{case} t={}: {e}", s.t));
        dense::solve(&model, &mut dws, &s).unwrap_or_else(|e| panic!("{case} t={} (dense): {e}", s.t));
        sub.push(row(s.t, ws.solution()));
        den.push(row(s.t, dws.solution()));
    }
    (sub, den)
}

#[test]
fn both_solvers_match_the_reference_on_every_case() {
    // Every case is solved and reported before any assertion, so that a
    // failure shows which cases see the mistake.
    let mut report = Vec::new();
    let mut failures = Vec::new();
    for (case, plat) in CASES {
        let (header, want) = table(&format!("{case}_out.csv"));
        let (sub, den) = solve_all(case, plat);
        let (col_s, err_s) = worst_column(&header, &sub, &want, 1e-300);
        let (col_d, err_d) = worst_column(&header, &den, &want, 1e-300);
        let (col_x, err_x) = worst_column(&header, &sub, &den, 1e-300);
        report.push(format!(
            "{case}: substructure {err_s:.2e} ({col_s}), dense {err_d:.2e} ({col_d}), cross {err_x:.2e} ({col_x})"
        ));
        if err_s > REFERENCE_TOLERANCE {
            failures.push(format!("{case}: substructure vs reference {err_s:e} in {col_s}"));
        }
        if err_d > REFERENCE_TOLERANCE {
            failures.push(format!("{case}: dense vs reference {err_d:e} in {col_d}"));
        }
        if err_x > CROSS_TOLERANCE {
            failures.push(format!("{case}: substructure vs dense {err_x:e} in {col_x}"));
        }
    }
    println!("{}", report.join("\n"));
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
