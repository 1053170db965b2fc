//! `sgp forward`: forward dynamics of a table of states and actuator
//! forces (the reference `fd/*_fd.csv` format): the platform's acceleration
//! and the constraint forces lambda per row, as full-precision CSV, with a
//! summary on stderr.

use std::fmt;
use std::io::Write;
use std::path::PathBuf;

use clap::Args;
use sgp_core::csv_columns::{load_columns, ColumnError, ColumnSpec};
use sgp_core::forward_dynamics::{forward_dynamics, FdError, FdWorkspace};
use sgp_core::platform_file::PlatformError;
use sgp_core::{Platform, Sample, Status, LIMBS};

use crate::exit::{Failure, BAD_INPUT, INFEASIBLE, OK};
use crate::output::{finish_output, open_output, write_failed_row, OutputError, Outputs};
use crate::remote::connect_first;
use crate::summary::RowCounts;

/// Arguments of `sgp forward`.
#[derive(Debug, Clone, Args)]
pub struct ForwardArgs {
    #[command(flatten)]
    pub platform: crate::platform_arg::PlatformArg,
    /// The states and forces: a CSV with the columns
    /// t,x,y,z,phi_x,phi_y,phi_z,vx,vy,vz,dphi_x,dphi_y,dphi_z,tau1..tau6
    /// (other columns are ignored).
    #[arg(long, value_name = "FILE.csv")]
    pub input: PathBuf,
    /// The output CSV (--out).
    #[command(flatten)]
    pub out: crate::output::OutArg,
    /// The daemon to ask instead (--remote).
    #[command(flatten)]
    pub remote: crate::remote::RemoteArgs,
}

/// The columns `sgp forward` reads, in this order: t, the pose, its rate, tau.
pub const FORWARD_COLUMNS: ColumnSpec = ColumnSpec {
    required: &[
        "t", "x", "y", "z", "phi_x", "phi_y", "phi_z", "vx", "vy", "vz", "dphi_x", "dphi_y", "dphi_z", "tau1", "tau2",
        "tau3", "tau4", "tau5", "tau6",
    ],
    optional: &[],
};

/// Why `sgp forward` could not run at all (rows that have no answer are
/// not errors: they are written with their status).
#[derive(Debug, thiserror::Error)]
pub enum ForwardCmdError {
    /// `--platform` is no preset and no valid platform file (exit 2).
    #[error(transparent)]
    Platform(#[from] PlatformError),
    /// The input file is missing or malformed (exit 2; file, line and column named).
    #[error(transparent)]
    Input(#[from] ColumnError),
    /// The output could not be written (exit 4, see [`OutputError`]).
    #[error(transparent)]
    Output(#[from] OutputError),
    /// `--remote`: the daemon could not be reached or gave no answer (exit 4).
    #[error("{0}")]
    Remote(String),
}

impl ForwardCmdError {
    /// The exit code.
    pub fn code(&self) -> u8 {
        match self {
            ForwardCmdError::Platform(_) | ForwardCmdError::Input(_) => BAD_INPUT,
            ForwardCmdError::Output(e) => e.code(),
            ForwardCmdError::Remote(_) => sgp_ipc::exit::RUNTIME,
        }
    }
}

impl From<ForwardCmdError> for Failure {
    fn from(e: ForwardCmdError) -> Self {
        match e {
            ForwardCmdError::Output(e) => e.into(),
            e => Failure { code: e.code(), message: e.to_string() },
        }
    }
}

/// The name a failed row gets in the `status` column: the inverse solve's
/// [`Status`] names for the state (`non_finite_input` also for a
/// non-finite tau_i, `pitch_singular`, `singular_pose`, `limb_vertical`,
/// ..., `non_finite_result`), and `singular_mass` when the actuator-space
/// mass matrix is singular.
pub fn fd_status(e: &FdError) -> &'static str {
    e.status().name()
}

/// A validated `sgp forward` configuration.
#[derive(Debug, Clone)]
pub struct ForwardConfig {
    /// The model.
    pub platform: Platform,
    /// The input file.
    pub path: PathBuf,
    /// Per row: the 1-based line, the state (its `xdd` zero) and tau (N).
    pub rows: Vec<(u64, Sample, [f64; LIMBS])>,
    /// Output file, None for stdout.
    pub out: Option<PathBuf>,
    /// Through the daemon instead of in this process.
    pub remote: Option<crate::remote::Remote>,
}

impl ForwardConfig {
    /// Validates the arguments: loads the platform and the input.
    pub fn from_args(a: &ForwardArgs) -> Result<Self, ForwardCmdError> {
        let platform = a.platform.load()?;
        let table = load_columns(&a.input, &FORWARD_COLUMNS)?;
        let rows = table
            .rows
            .iter()
            .map(|(line, v)| {
                let s = Sample {
                    t: v[0],
                    x: std::array::from_fn(|k| v[1 + k]),
                    xd: std::array::from_fn(|k| v[7 + k]),
                    xdd: [0.0; 6],
                };
                (*line, s, std::array::from_fn(|i| v[13 + i]))
            })
            .collect();
        let remote = a.remote.remote(&platform);
        Ok(Self { platform, path: a.input.clone(), rows, out: Outputs::from_args(&a.out.name, None)?.out, remote })
    }

    /// A title for the summary.
    pub fn title(&self) -> String {
        format!("{}: {}", self.platform.name(), self.path.display())
    }
}

/// The output header: t, x'', lambda, status.
pub fn forward_header() -> Vec<String> {
    let mut h: Vec<String> = ["t", "ax", "ay", "az", "ddphi_x", "ddphi_y", "ddphi_z"].map(String::from).to_vec();
    for i in 1..=LIMBS {
        for c in ["fx", "fy", "fz"] {
            h.push(format!("{c}{i}"));
        }
    }
    h.push("status".into());
    h
}

/// Accumulates the outcome of `sgp forward`, row by row.
#[derive(Debug, Clone, Default)]
pub struct ForwardSummary {
    /// Rows, failures by status, the first failure.
    pub rows: RowCounts,
    /// The largest condition of the platform system H of a solved row.
    pub worst_condition: f64,
    /// The largest condition of the scaled actuator-space mass matrix.
    pub worst_mass_condition: f64,
}

impl fmt::Display for ForwardSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.rows)?;
        if self.rows.ok() > 0 {
            writeln!(
                f,
                "worst condition: platform system {:.3e}, mass matrix {:.3e}",
                self.worst_condition, self.worst_mass_condition
            )?;
        }
        Ok(())
    }
}

/// `sgp forward`: solves every row, writes the CSV and the summary.
/// Returns the exit code: 0, or 1 when some rows have no answer.
pub fn run(config: &ForwardConfig) -> Result<u8, ForwardCmdError> {
    let model = &config.platform;
    let mut client = connect_first(&config.remote).map_err(ForwardCmdError::Remote)?;
    let mut out = open_output(config.out.as_deref())?;
    let w = OutputError::Write;
    writeln!(out, "{}", forward_header().join(",")).map_err(w)?;
    let mut fws = FdWorkspace::new(model);
    let mut summary = ForwardSummary::default();
    for (line, s, tau) in &config.rows {
        summary.rows.row();
        let result = match &mut client {
            // The daemon checks t too, as below.
            Some((c, timeout)) => c.forward(s, tau, *timeout).map_err(ForwardCmdError::Remote)?,
            None if s.t.is_finite() => forward_dynamics(model, &mut fws, s, tau)
                .map(|()| *fws.solution())
                .map_err(|e| (fd_status(&e), e.to_string())),
            None => Err((Status::NonFiniteInput.name(), format!("t = {} is not finite", s.t))),
        };
        write!(out, "{:?}", s.t).map_err(w)?;
        match result {
            Ok(sol) => {
                for v in sol.xdd.iter().chain(&sol.lambda) {
                    write!(out, ",{v:?}").map_err(w)?;
                }
                writeln!(out, ",{}", Status::Ok.name()).map_err(w)?;
                summary.worst_condition = summary.worst_condition.max(sol.condition);
                summary.worst_mass_condition = summary.worst_mass_condition.max(sol.mass_condition);
            }
            Err((status, what)) => {
                write_failed_row(&mut out, 6 + 3 * LIMBS, status)?;
                summary.rows.fail(*line, s.t, status, || what);
            }
        }
    }
    finish_output(out, &config.title(), &summary)?;
    Ok(if summary.rows.failed() > 0 { INFEASIBLE } else { OK })
}
