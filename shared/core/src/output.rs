//! The solve output CSV: the columns of the reference `*_out.csv`
//! (`t,tau1..tau6,fx1,fy1,fz1,...,fz6`) followed by `status`. Numbers are
//! written in full precision (shortest text that reads back bit for bit);
//! a failed sample has empty number fields and its status name.

use std::io::{self, Write};

use crate::limits::{LimitCheck, LimitKind};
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

/// The columns that follow `status` when the platform has `[limits]`:
/// `limit` (the names of the limits the sample breaks, joined by `+`, in
/// [`LimitKind::ALL`] order; empty when none or failed), `limit_limb` (the
/// first breach's limb, 1-based; for `limb_collision` the first of the pair
/// i, i + 1) and `limit_value` (its value in the limit's unit: N, m/s, rad
/// or m).
pub const LIMIT_COLUMNS: [&str; 3] = ["limit", "limit_limb", "limit_value"];

/// Writes the header line, with [`LIMIT_COLUMNS`] when `limits`.
pub fn write_solution_header_limits<W: Write>(w: &mut W, limits: bool) -> io::Result<()> {
    let mut h = solution_header();
    if limits {
        h.extend(LIMIT_COLUMNS.map(String::from));
    }
    writeln!(w, "{}", h.join(","))
}

/// Writes one row: the sample time and either the solution or the failure.
pub fn write_solution_row<W: Write>(w: &mut W, t: f64, result: Result<&Solution, Status>) -> io::Result<()> {
    write_solution_fields(w, t, result)?;
    writeln!(w)
}

/// Writes one row with the [`LIMIT_COLUMNS`] of `check` (empty fields for
/// a failed sample or a clear check).
pub fn write_solution_row_limits<W: Write>(
    w: &mut W,
    t: f64,
    result: Result<&Solution, Status>,
    check: &LimitCheck,
) -> io::Result<()> {
    write_solution_fields(w, t, result)?;
    match (result, check.first) {
        (Ok(_), Some(first)) => {
            w.write_all(b",")?;
            for (k, kind) in LimitKind::in_flags(check.flags).enumerate() {
                if k > 0 {
                    w.write_all(b"+")?;
                }
                w.write_all(kind.name().as_bytes())?;
            }
            writeln!(w, ",{},{:?}", first.limb, first.value)
        }
        _ => writeln!(w, ",,,"),
    }
}

fn write_solution_fields<W: Write>(w: &mut W, t: f64, result: Result<&Solution, Status>) -> io::Result<()> {
    write!(w, "{t:?}")?;
    match result {
        Ok(sol) => {
            for v in sol.tau.iter().chain(sol.lambda.iter()) {
                write!(w, ",{v:?}")?;
            }
            write!(w, ",{}", Status::Ok.name())
        }
        Err(status) => {
            for _ in 0..4 * LIMBS {
                w.write_all(b",")?;
            }
            write!(w, ",{}", status.name())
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
