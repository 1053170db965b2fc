//! `sgp fk`: forward kinematics of a table of limb lengths (and, when the
//! file has them, their rates): the platform's pose (and its rates) per
//! row, as full-precision CSV, with a summary on stderr and an optional plot
//! of the pose against time.
//!
//! Its output file and plot go through [`crate::output`], as those of
//! `sgp solve` and `sgp forward` do.

use std::fmt;
use std::io::Write;
use std::path::PathBuf;

use clap::Args;
use plotters::coord::Shift;
use plotters::prelude::*;
use sgp_client::client::FkStart;
use sgp_core::csv_columns::{load_columns, ColumnError, ColumnSpec};
use sgp_core::forward_kinematics::{forward_kinematics, FkError, FkWorkspace, Guess, LimbInput};
use sgp_core::platform_file::PlatformError;
use sgp_core::{Platform, Status};

use crate::exit::{Failure, BAD_INPUT, INFEASIBLE, OK};
use crate::output::{finish_output, open_output, write_failed_row, OutputError, Outputs};
use crate::remote::connect_first;
use crate::summary::RowCounts;
use sgp_plot::{
    line_panel, padded_range, page_halves, segments, time_span, write_figure, Figure, Line, PanelStyle, PlotError,
    PALETTE, PANEL,
};

/// Arguments of `sgp fk`.
#[derive(Debug, Clone, Args)]
pub struct FkArgs {
    #[command(flatten)]
    pub platform: crate::platform_arg::PlatformArg,
    /// The limb lengths: a CSV with the columns t,d1..d6 and, optionally,
    /// dot_d1..dot_d6 and ddot_d1..ddot_d6 (other columns are ignored: a
    /// reference `*_kin.csv` is valid input).
    #[arg(long, value_name = "FILE.csv")]
    pub lengths: PathBuf,
    /// The first row's start, x,y,z (m),phi_x,phi_y,phi_z (rad) (used until
    /// a row is solved; then each row starts from the previous answer).
    #[arg(long, value_name = "x,y,z,phi_x,phi_y,phi_z", allow_hyphen_values = true, conflicts_with = "cold")]
    pub guess: Option<String>,
    /// Solve every row from the default start (the platform level, centred
    /// above the base) instead of the previous row's answer.
    #[arg(long)]
    pub cold: bool,
    /// The output CSV (--out).
    #[command(flatten)]
    pub out: crate::output::OutArg,
    /// Write a plot of the pose against time (.svg or .png).
    #[arg(long, value_name = "FILE.svg|FILE.png")]
    pub plot: Option<PathBuf>,
    /// The daemon to ask instead (--remote).
    #[command(flatten)]
    pub remote: crate::remote::RemoteArgs,
}

/// The columns `sgp fk` reads: t and the lengths, then the optional groups
/// of the rates and of their derivatives.
pub const FK_COLUMNS: ColumnSpec = ColumnSpec {
    required: &["t", "d1", "d2", "d3", "d4", "d5", "d6"],
    optional: &[
        &["dot_d1", "dot_d2", "dot_d3", "dot_d4", "dot_d5", "dot_d6"],
        &["ddot_d1", "ddot_d2", "ddot_d3", "ddot_d4", "ddot_d5", "ddot_d6"],
    ],
};

/// The names of the guess's six numbers, for its error messages.
const POSE_NAMES: [&str; 6] = ["x", "y", "z", "phi_x", "phi_y", "phi_z"];

/// Why `sgp fk` could not run at all (rows that have no answer are not
/// errors: they are written with their status).
#[derive(Debug, thiserror::Error)]
pub enum FkCmdError {
    /// `--platform` is no preset and no valid platform file (exit 2).
    #[error(transparent)]
    Platform(#[from] PlatformError),
    /// The lengths file is missing or malformed (exit 2; file, line and column named).
    #[error(transparent)]
    Lengths(#[from] ColumnError),
    /// The file has ddot_d1..ddot_d6 but not dot_d1..dot_d6 (exit 2):
    /// accelerations need the rates.
    #[error("{path}:1: the columns ddot_d1..ddot_d6 need dot_d1..dot_d6 as well")]
    AccelerationsWithoutRates {
        /// The lengths file.
        path: String,
    },
    /// `--guess` is not six finite numbers (exit 2).
    #[error("--guess `{text}`: {reason}")]
    Guess {
        /// The text given.
        text: String,
        /// What is wrong with it.
        reason: String,
    },
    /// The output or the plot (exit 2 or 4, see [`OutputError`]).
    #[error(transparent)]
    Output(#[from] OutputError),
    /// `--remote`: the daemon could not be reached or gave no answer (exit 4).
    #[error("{0}")]
    Remote(String),
}

impl FkCmdError {
    /// The exit code.
    pub fn code(&self) -> u8 {
        match self {
            FkCmdError::Platform(_)
            | FkCmdError::Lengths(_)
            | FkCmdError::AccelerationsWithoutRates { .. }
            | FkCmdError::Guess { .. } => BAD_INPUT,
            FkCmdError::Output(e) => e.code(),
            FkCmdError::Remote(_) => sgp_ipc::exit::RUNTIME,
        }
    }
}

impl From<FkCmdError> for Failure {
    fn from(e: FkCmdError) -> Self {
        match e {
            FkCmdError::Output(e) => e.into(),
            e => Failure { code: e.code(), message: e.to_string() },
        }
    }
}

/// Parses `--guess`: six finite numbers separated by commas.
pub fn parse_guess(text: &str) -> Result<[f64; 6], FkCmdError> {
    let fail = |reason: String| FkCmdError::Guess { text: text.to_string(), reason };
    let fields: Vec<&str> = text.split(',').map(str::trim).collect();
    if fields.len() != 6 {
        return Err(fail(format!("expected 6 numbers x,y,z,phi_x,phi_y,phi_z, found {}", fields.len())));
    }
    let mut x = [0.0; 6];
    for (k, f) in fields.iter().enumerate() {
        x[k] = match f.parse::<f64>() {
            Ok(v) if v.is_finite() => v,
            Ok(_) => return Err(fail(format!("{} = `{f}` is not finite", POSE_NAMES[k]))),
            Err(_) => return Err(fail(format!("{} = `{f}` is not a number", POSE_NAMES[k]))),
        };
    }
    Ok(x)
}

/// The name a failed row gets in the `status` column: the inverse solve's
/// [`Status`] names where they apply (`non_finite_input`,
/// `limb_too_short`, `out_of_stroke`, `pitch_singular`, `limb_vertical`,
/// ..., `non_finite_result`), and three of forward kinematics' own:
/// `not_converged` (Newton did not reach the lengths: they may belong to no
/// pose), `singular_jacobian` (a singular pose of the mechanism on the way
/// or at the answer), `assembly_mode` (converged to another assembly mode
/// than its start).
pub fn fk_status(e: &FkError) -> &'static str {
    e.status().name()
}

/// How each row starts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Start {
    /// From the previous row's answer (the first row, and every row until
    /// one is solved, from the default guess).
    Warm,
    /// From this pose until a row is solved, then warm.
    Guess([f64; 6]),
    /// Every row from the default guess.
    Cold,
}

/// A validated `sgp fk` configuration.
#[derive(Debug, Clone)]
pub struct FkConfig {
    /// The model.
    pub platform: Platform,
    /// The lengths file.
    pub path: PathBuf,
    /// Which rates the file gives: (d', d'').
    pub rates: (bool, bool),
    /// Per row: the 1-based line, t and the limb input.
    pub rows: Vec<(u64, f64, LimbInput)>,
    /// How rows start.
    pub start: Start,
    /// The output CSV and the plot.
    pub outputs: Outputs,
    /// Through the daemon instead of in this process.
    pub remote: Option<crate::remote::Remote>,
}

impl FkConfig {
    /// Validates the arguments: loads the platform and the lengths, checks
    /// the guess and the plot's path.
    pub fn from_args(a: &FkArgs) -> Result<Self, FkCmdError> {
        let platform = a.platform.load()?;
        let start = match (&a.guess, a.cold) {
            (Some(g), _) => Start::Guess(parse_guess(g)?),
            (None, true) => Start::Cold,
            (None, false) => Start::Warm,
        };
        let table = load_columns(&a.lengths, &FK_COLUMNS)?;
        let rates = (table.groups[0], table.groups[1]);
        if rates.1 && !rates.0 {
            return Err(FkCmdError::AccelerationsWithoutRates { path: a.lengths.display().to_string() });
        }
        let rows = table
            .rows
            .iter()
            .map(|(line, v)| {
                let mut input = LimbInput::lengths(std::array::from_fn(|i| v[1 + i]));
                if rates.0 {
                    input.d_dot = std::array::from_fn(|i| v[7 + i]);
                }
                if rates.1 {
                    input.d_ddot = std::array::from_fn(|i| v[13 + i]);
                }
                (*line, v[0], input)
            })
            .collect();
        let outputs = Outputs::from_args(&a.out.name, a.plot.as_deref())?;
        let remote = a.remote.remote(&platform);
        Ok(Self { platform, path: a.lengths.clone(), rates, rows, start, outputs, remote })
    }

    /// A title for the plot and the summary.
    pub fn title(&self) -> String {
        let start = match self.start {
            Start::Warm => "warm start",
            Start::Guess(_) => "warm start from --guess",
            Start::Cold => "cold start",
        };
        format!("{}: {} ({start})", self.platform.name(), self.path.display())
    }
}

/// The output header: t, the pose, the rates the input has, iterations, status.
pub fn fk_header(rates: (bool, bool)) -> Vec<&'static str> {
    let mut h = vec!["t", "x", "y", "z", "phi_x", "phi_y", "phi_z"];
    if rates.0 {
        h.extend(["vx", "vy", "vz", "dphi_x", "dphi_y", "dphi_z"]);
    }
    if rates.1 {
        h.extend(["ax", "ay", "az", "ddphi_x", "ddphi_y", "ddphi_z"]);
    }
    h.extend(["iterations", "status"]);
    h
}

/// Accumulates the outcome of `sgp fk`, row by row.
#[derive(Debug, Clone, Default)]
pub struct FkSummary {
    /// Rows, failures by status, the first failure.
    pub rows: RowCounts,
    /// The largest length residual max_i |d_i(x) - d_i| of a solved row (m).
    pub worst_residual: f64,
    /// The most Newton steps a solved row took.
    pub max_iterations: u32,
    /// The Newton steps of every solved row, summed.
    pub total_iterations: u64,
    /// The largest condition of the scaled Jacobian at an answer.
    pub worst_condition: f64,
}

impl fmt::Display for FkSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.rows)?;
        if self.rows.ok() > 0 {
            writeln!(f, "worst length residual: {:.3e} m", self.worst_residual)?;
            let mean = self.total_iterations as f64 / self.rows.ok() as f64;
            writeln!(f, "Newton steps: at most {} (mean {mean:.2})", self.max_iterations)?;
            writeln!(f, "worst Jacobian condition: {:.3e}", self.worst_condition)?;
        }
        Ok(())
    }
}

/// `sgp fk`: solves every row, writes the CSV, the summary and the plot.
/// Returns the exit code: 0, or 1 when some rows have no answer.
pub fn run(config: &FkConfig) -> Result<u8, FkCmdError> {
    let model = &config.platform;
    let mut client = connect_first(&config.remote).map_err(FkCmdError::Remote)?;
    let mut out = open_output(config.outputs.out.as_deref())?;
    let w = OutputError::Write;
    writeln!(out, "{}", fk_header(config.rates).join(",")).map_err(w)?;
    let mut fws = FkWorkspace::new(model);
    let mut summary = FkSummary::default();
    let mut plot = PosePlot { title: config.title(), points: Vec::new() };
    let numbers = 6 * (1 + config.rates.0 as usize + config.rates.1 as usize) + 1;
    let mut solved_one = false;
    for (line, t, input) in &config.rows {
        let guess = match config.start {
            Start::Cold => Guess::Default,
            Start::Guess(x) if !solved_one => Guess::Pose(x),
            _ => Guess::Previous,
        };
        summary.rows.row();
        let result = match &mut client {
            // The daemon keeps this client's warm start, and checks t too.
            Some((c, timeout)) => {
                let start = match guess {
                    Guess::Default => FkStart::Cold,
                    Guess::Pose(x) => FkStart::Guess(x),
                    Guess::Previous => FkStart::Previous,
                };
                c.fk(*t, input, start, *timeout).map_err(FkCmdError::Remote)?
            }
            None if t.is_finite() => forward_kinematics(model, &mut fws, input, guess)
                .map(|()| *fws.solution())
                .map_err(|e| (fk_status(&e), e.to_string())),
            None => Err((Status::NonFiniteInput.name(), format!("t = {t} is not finite"))),
        };
        write!(out, "{t:?}").map_err(w)?;
        match result {
            Ok(sol) => {
                solved_one = true;
                let sol = &sol;
                let mut fields: Vec<&[f64; 6]> = vec![&sol.x];
                if config.rates.0 {
                    fields.push(&sol.xd);
                }
                if config.rates.1 {
                    fields.push(&sol.xdd);
                }
                for v in fields.into_iter().flatten() {
                    write!(out, ",{v:?}").map_err(w)?;
                }
                writeln!(out, ",{},{}", sol.iterations, Status::Ok.name()).map_err(w)?;
                summary.worst_residual = summary.worst_residual.max(sol.residual);
                summary.max_iterations = summary.max_iterations.max(sol.iterations);
                summary.total_iterations += u64::from(sol.iterations);
                summary.worst_condition = summary.worst_condition.max(sol.condition);
                plot.points.push((*t, Some(sol.x)));
            }
            Err((status, what)) => {
                write_failed_row(&mut out, numbers, status)?;
                summary.rows.fail(*line, *t, status, || what);
                plot.points.push((*t, None));
            }
        }
    }
    finish_output(out, &config.title(), &summary)?;
    if let Some(path) = &config.outputs.plot {
        match write_figure(path, &plot) {
            Ok(()) => eprintln!("plot written to {}", path.display()),
            // Every row failed: the rows say why, and the exit code is 1.
            Err(PlotError::Empty) => eprintln!("no plot: no row was solved"),
            Err(e) => return Err(OutputError::Plot(e).into()),
        }
    }
    Ok(if summary.rows.failed() > 0 { INFEASIBLE } else { OK })
}

/// The series of the pose plot: per row its time and, when solved, its pose.
#[derive(Debug, Clone, Default)]
pub struct PosePlot {
    /// Title above the plot.
    pub title: String,
    /// Per row: t (s) and the pose (m, rad) when it was solved.
    pub points: Vec<(f64, Option<[f64; 6]>)>,
}

fn draw_pose<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, data: &PosePlot, s: u32) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let (t0, t1) = time_span(data.points.iter().map(|(t, _)| *t));
    let areas = page_halves(&root, &data.title, 22, s)?;
    let panels = [("position of P (m)", 0), ("roll-pitch-yaw angles (rad)", 3)];
    // The rows solved at a finite time; the others break the lines.
    let solved = |k: usize| data.points.iter().map(move |(t, x)| (*t, x.filter(|_| t.is_finite()).map(|x| x[k])));
    for (area, (ylabel, first)) in areas.iter().zip(panels) {
        let values = data.points.iter().filter_map(|(_, x)| x.as_ref()).flat_map(|x| x[first..first + 3].to_vec());
        let y = padded_range(values, 1e-9).unwrap_or((0.0, 1.0));
        let lines: Vec<Line> = (0..3)
            .map(|j| Line {
                name: Some(POSE_NAMES[first + j].to_string()),
                color: PALETTE[j],
                // Narrower line by line, so that coincident curves stay visible.
                width: 3.0 - 0.75 * j as f64,
                dashed: false,
                segments: segments(solved(first + j)),
            })
            .collect();
        line_panel(area, ((t0, t1), y), ["time t (s)", ylabel], &lines, &PanelStyle { legend_width: 110, ..PANEL }, s)?;
    }
    root.present().map_err(|e| e.to_string())
}

impl Figure for PosePlot {
    fn size(&self) -> (u32, u32) {
        (1100, 800)
    }
    fn has_data(&self) -> bool {
        self.points.iter().any(|(t, x)| x.is_some() && t.is_finite())
    }
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>, s: u32) -> Result<(), String>
    where
        DB::ErrorType: 'static,
    {
        draw_pose(root, self, s)
    }
}
