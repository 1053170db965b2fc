//! The coefficients of `sgp_core::retime` on a grid, as CSV on stdout: per
//! grid point s, then a1..a6, b1..b6, c1..c6 (tau = a s'' + b s'^2 + c, N)
//! and ds1..ds6 (d_i' per unit of s'), for giving another TOPP-RA
//! implementation (toppra) exactly sgp's problem: `scripts/retime-report.sh`.
//!
//! `cargo run --release -p sgp-core --example retime_coefficients -- CASE GRID`

use sgp_core::path::Path;
use sgp_core::retime::{coefficients, RetimeWorkspace};
use sgp_core::{Case, Platform};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let case = args.get(1).and_then(|a| a.parse().ok()).and_then(Case::new).unwrap_or_else(|| Case::new(1).unwrap());
    let grid: usize = args.get(2).and_then(|a| a.parse().ok()).unwrap_or(1000);
    let model = Platform::preset("tsai2000").expect("built-in platform");
    let mut rws = RetimeWorkspace::new(&model, grid).expect("grid >= 2");
    coefficients(&model, &mut rws, &Path::from_case(case)).expect("a feasible path");
    let names = |p: &str| (1..=6).map(|i| format!("{p}{i}")).collect::<Vec<_>>().join(",");
    println!("s,{},{},{},{}", names("a"), names("b"), names("c"), names("ds"));
    for (i, s) in rws.s().iter().enumerate() {
        let (a, b, c, ds) = rws.coefficients_at(i);
        let row: Vec<String> = [a, b, c, ds].iter().flat_map(|v| v.iter().map(|x| format!("{x:?}"))).collect();
        println!("{s:?},{}", row.join(","));
    }
}
