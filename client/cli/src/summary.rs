//! The run summary `sgp solve` prints on stderr: samples, failures by kind,
//! and the peak |tau_i| of each limb with the time it occurs.

use std::collections::BTreeMap;
use std::fmt;

use sgp_core::limits::{LimitCheck, LimitKind};
use sgp_core::{Solution, Status, LIMBS};

use sgp_client::solver::SampleFailure;

use crate::peak::LargestMagnitude;

/// Accumulates a run's outcome, sample by sample.
#[derive(Debug, Clone, Default)]
pub struct Summary {
    /// Samples seen.
    pub samples: usize,
    /// Failed samples by status.
    pub failures: BTreeMap<Status, usize>,
    /// The first failure's description and its time (s).
    pub first_failure: Option<(f64, String)>,
    /// Per limb: the tau_i (N) of the largest magnitude, signed, and its time (s).
    pub peaks: [LargestMagnitude; LIMBS],
    /// The platform has `[limits]`: the summary lists the limits broken.
    pub limited: bool,
    /// Samples that break each limit, and the first breach of each
    /// (t (s), limb, value).
    pub limits: BTreeMap<LimitKind, (usize, f64, u8, f64)>,
}

impl Summary {
    /// Records one sample's outcome.
    pub fn add(&mut self, t: f64, result: &Result<Solution, SampleFailure>) {
        self.samples += 1;
        match result {
            Ok(sol) => {
                for (p, &tau) in self.peaks.iter_mut().zip(&sol.tau) {
                    p.add(tau, t);
                }
            }
            Err(f) => {
                *self.failures.entry(f.status()).or_default() += 1;
                if self.first_failure.is_none() {
                    self.first_failure = Some((t, f.to_string()));
                }
            }
        }
    }

    /// Records the design limits one solved sample at `t` (s) breaks.
    pub fn add_limits(&mut self, t: f64, check: &LimitCheck) {
        for kind in LimitKind::in_flags(check.flags) {
            let first = check.first.filter(|b| b.kind == kind).map_or((0, f64::NAN), |b| (b.limb, b.value));
            self.limits.entry(kind).or_insert((0, t, first.0, first.1)).0 += 1;
        }
    }

    /// Number of failed samples.
    pub fn failed(&self) -> usize {
        self.failures.values().sum()
    }
}

impl fmt::Display for Summary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "samples: {} ({} ok, {} failed)", self.samples, self.samples - self.failed(), self.failed())?;
        for (status, n) in &self.failures {
            writeln!(f, "  {status}: {n}")?;
        }
        if let Some((t, what)) = &self.first_failure {
            writeln!(f, "  first failure at t = {t} s: {what}")?;
        }
        if self.limited {
            let broken: usize = self.limits.values().map(|v| v.0).sum();
            writeln!(f, "limits: {}", if broken == 0 { "none broken" } else { "broken (samples, first)" })?;
            for (kind, (n, t, limb, value)) in &self.limits {
                let at = if *limb > 0 { format!(", limb {limb}: {value} {}", kind.unit()) } else { String::new() };
                writeln!(f, "  {}: {n} (first at t = {t} s{at})", kind.name())?;
            }
        }
        writeln!(f, "peak |tau_i| (N):")?;
        for (i, p) in self.peaks.iter().enumerate() {
            match p.get() {
                Some((tau, t)) => writeln!(f, "  limb {}: {tau:10.4} N at t = {t:.6} s", i + 1)?,
                None => writeln!(f, "  limb {}: (no solved sample)", i + 1)?,
            }
        }
        Ok(())
    }
}

/// The row accounting of the commands that read a table (`sgp fk`, `sgp
/// forward`): rows, failed rows by status name, the first failure.
#[derive(Debug, Clone, Default)]
pub struct RowCounts {
    /// Rows seen.
    pub rows: usize,
    /// Failed rows by status name.
    pub failures: BTreeMap<&'static str, usize>,
    /// The first failure: its line, t (s) and description.
    pub first_failure: Option<(u64, f64, String)>,
}

impl RowCounts {
    /// Counts one row more.
    pub fn row(&mut self) {
        self.rows += 1;
    }

    /// Records a failed row: its line, t (s), status name and description.
    pub fn fail(&mut self, line: u64, t: f64, status: &'static str, what: impl FnOnce() -> String) {
        *self.failures.entry(status).or_default() += 1;
        if self.first_failure.is_none() {
            self.first_failure = Some((line, t, what()));
        }
    }

    /// Number of failed rows.
    pub fn failed(&self) -> usize {
        self.failures.values().sum()
    }

    /// Number of solved rows.
    pub fn ok(&self) -> usize {
        self.rows - self.failed()
    }
}

impl fmt::Display for RowCounts {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "rows: {} ({} ok, {} failed)", self.rows, self.ok(), self.failed())?;
        for (status, n) in &self.failures {
            writeln!(f, "  {status}: {n}")?;
        }
        if let Some((line, t, what)) = &self.first_failure {
            writeln!(f, "  first failure at line {line} (t = {t} s): {what}")?;
        }
        Ok(())
    }
}
