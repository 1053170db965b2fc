//! The solve output CSV: the columns of the reference `*_out.csv`
//! (`t,tau1..tau6,fx1,fy1,fz1,...,fz6`) followed by `status`. Numbers are
//! written in full precision (shortest text that reads back bit for bit);
//! a failed sample has empty number fields and its status name.

use std::io::{self, Write};

use crate::platform::LIMBS;
use crate::status::Status;
use crate::workspace::Solution;

/// The output header fields, in order.
pub fn solution_header() -> Vec<String> {
    let mut h = vec!["t".to_string()];
    h.extend((1..=LIMBS).map(|i| format!("tau{i}")));
    for i in 1..=LIMBS {
        for c in ["fx", "fy", "fz"] {
            h.push(format!("{c}{i}"));
        }
    }
    h.push("status".to_string());
    h
}

/// Writes the header line.
pub fn write_solution_header<W: Write>(w: &mut W) -> io::Result<()> {
    writeln!(w, "{}", solution_header().join(","))
}

/// Writes one row: the sample time and either the solution or the failure.
pub fn write_solution_row<W: Write>(w: &mut W, t: f64, result: Result<&Solution, Status>) -> io::Result<()> {
    write!(w, "{t:?}")?;
    match result {
        Ok(sol) => {
            for v in sol.tau.iter().chain(sol.lambda.iter()) {
                write!(w, ",{v:?}")?;
            }
            writeln!(w, ",{}", Status::Ok.name())
        }
        Err(status) => {
            for _ in 0..4 * LIMBS {
                w.write_all(b",")?;
            }
            writeln!(w, ",{}", status.name())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_matches_the_reference_plus_status() {
        let h = solution_header();
        assert_eq!(h.len(), 1 + 6 + 18 + 1);
        assert_eq!(h[..3], ["t", "tau1", "tau2"]);
        assert_eq!(h[7..10], ["fx1", "fy1", "fz1"]);
        assert_eq!(h[24], "fz6");
        assert_eq!(h[25], "status");
    }

    #[test]
    fn failed_rows_have_empty_numbers() {
        let mut buf = Vec::new();
        write_solution_row(&mut buf, 0.5, Err(Status::NonFiniteResult)).unwrap();
        let line = String::from_utf8(buf).unwrap();
        assert_eq!(line.trim_end().split(',').count(), 26);
        assert!(line.starts_with("0.5,,"));
        assert!(line.trim_end().ends_with(",non_finite_result"));
    }
}
