//! `sgp solve`: the inverse dynamics of a trajectory, offline (or through
//! the daemon with `--remote`), to CSV, with a summary and an optional plot.

use std::path::PathBuf;

use clap::{Args, ValueEnum};
use sgp_core::output::{write_solution_header_limits, write_solution_row_limits};
use sgp_core::trajectory::{load_trajectory, CASE_SAMPLES};
use sgp_core::{Case, Platform, Sample, Solver};

use crate::exit::{Failure, INFEASIBLE, OK};
use crate::output::{finish_output, open_output, OutputError, Outputs};
use crate::remote::RemoteSolver;
use crate::solve_plot::{write_plot, PlotData};
use crate::summary::Summary;
use sgp_client::solver::{LocalSolver, SampleSolver};

/// The most samples `--plot` draws (it keeps each in memory, about 110 bytes).
pub const MAX_PLOT_SAMPLES: usize = 1_000_000;

/// The inverse-dynamics route.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SolverArg {
    /// Per-limb elimination and one 6x6 solve (fast path).
    Substructure,
    /// The paper's 24x24 route, equation (3.16) (cross-check).
    Dense,
}

/// Arguments of `sgp solve`.
#[derive(Debug, Clone, Args)]
#[command(group = clap::ArgGroup::new("source").required(true).args(["case", "trajectory"]))]
pub struct SolveArgs {
    #[command(flatten)]
    pub platform: crate::platform_arg::PlatformArg,
    /// One of the paper's seven trajectories (Table 1).
    #[arg(long, value_parser = clap::value_parser!(u8).range(1..=7))]
    pub case: Option<u8>,
    /// A trajectory CSV in the reference format.
    #[arg(long, value_name = "FILE.csv")]
    pub trajectory: Option<PathBuf>,
    /// Number of samples: evenly spaced over the case's period (default 201),
    /// or the first N rows of the trajectory file (default: all).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=100_000_000))]
    pub samples: Option<u64>,
    /// The solver.
    #[arg(long, value_enum, default_value_t = SolverArg::Substructure)]
    pub solver: SolverArg,
    /// The output CSV (--out).
    #[command(flatten)]
    pub out: crate::output::OutArg,
    /// Write a plot of tau_i and |F_i| against time (.svg or .png); of at
    /// most 1,000,000 samples (the plot keeps every sample in memory; the
    /// CSV is written row by row, in constant memory, whatever --samples).
    #[arg(long, value_name = "FILE.svg|FILE.png")]
    pub plot: Option<PathBuf>,
    /// The daemon to ask instead (--remote).
    #[command(flatten)]
    pub remote: crate::remote::RemoteArgs,
}

/// Where the samples come from.
#[derive(Debug, Clone)]
pub enum Source {
    /// A built-in case, sampled `n` times.
    Case(Case, usize),
    /// Samples read from a file (already truncated to `--samples`).
    File(PathBuf, Vec<Sample>),
}

/// A validated `sgp solve` configuration.
#[derive(Debug, Clone)]
pub struct SolveConfig {
    /// The model.
    pub platform: Platform,
    /// The trajectory.
    pub source: Source,
    /// The route (ignored when remote).
    pub solver: Solver,
    /// The output CSV and the plot.
    pub outputs: Outputs,
    /// Solve through the daemon on this service, with this timeout (to
    /// connect, and for each answer).
    pub remote: Option<crate::remote::Remote>,
}

impl SolveConfig {
    /// Validates the arguments: loads the platform and the trajectory.
    pub fn from_args(a: &SolveArgs) -> Result<Self, Failure> {
        let platform = a.platform.load().map_err(Failure::input)?;
        let source = match (a.case, &a.trajectory) {
            (Some(n), None) => {
                let case = Case::new(n).ok_or_else(|| Failure::input(format!("no case {n} (1..7)")))?;
                Source::Case(case, a.samples.map_or(CASE_SAMPLES, |n| n as usize))
            }
            (None, Some(path)) => {
                let mut samples = load_trajectory(path).map_err(Failure::input)?;
                if let Some(n) = a.samples {
                    samples.truncate(n as usize);
                }
                Source::File(path.clone(), samples)
            }
            _ => return Err(Failure::input("give exactly one of --case and --trajectory")),
        };
        let outputs = Outputs::from_args(&a.out.name, a.plot.as_deref())?;
        if a.plot.is_some() {
            let n = match &source {
                Source::Case(_, n) => *n,
                Source::File(_, samples) => samples.len(),
            };
            if n > MAX_PLOT_SAMPLES {
                return Err(Failure::input(format!(
                    "--plot draws at most {MAX_PLOT_SAMPLES} samples, and this run has {n}: \
                     give fewer --samples, or no --plot (the CSV alone needs no more memory for more samples)"
                )));
            }
        }
        let remote = a.remote.remote(&platform);
        Ok(Self {
            platform,
            source,
            solver: match a.solver {
                SolverArg::Substructure => Solver::Substructure,
                SolverArg::Dense => Solver::Dense,
            },
            outputs,
            remote,
        })
    }

    /// The samples to solve, one at a time (a case's are computed as they
    /// are taken: constant memory, whatever `--samples`).
    pub fn samples(&self) -> Box<dyn Iterator<Item = Sample> + '_> {
        match &self.source {
            Source::Case(case, n) => Box::new(case.sample_iter(*n)),
            Source::File(_, samples) => Box::new(samples.iter().copied()),
        }
    }

    /// A title for the plot and the summary.
    pub fn title(&self) -> String {
        match &self.source {
            Source::Case(case, _) => {
                format!("{}: case {}, {}", self.platform.name(), case.number(), case.title())
            }
            Source::File(path, _) => format!("{}: {}", self.platform.name(), path.display()),
        }
    }
}

/// Runs every sample through `solver`, writes the CSV, the summary and the plot.
/// Returns the exit code: 0, or 1 when some samples are infeasible.
pub fn run_with(config: &SolveConfig, solver: &mut dyn SampleSolver) -> Result<u8, Failure> {
    let mut out = open_output(config.outputs.out.as_deref())?;
    // A reader that went away (`| head`) ends the run quietly (exit 0).
    let io = |e: std::io::Error| Failure::from(OutputError::Write(e));
    let limited = config.platform.limits().is_some();
    write_solution_header_limits(&mut out, limited).map_err(io)?;
    let mut summary = Summary { limited, ..Summary::default() };
    let mut plot = config.outputs.plot.as_ref().map(|_| PlotData { title: config.title(), points: Vec::new() });
    for s in config.samples() {
        let s = &s;
        let result = solver.try_solve(s).map_err(Failure::runtime)?;
        let status = result.as_ref().map_err(|f| f.status());
        if limited {
            let check = solver.last_limits();
            write_solution_row_limits(&mut out, s.t, status, &check).map_err(io)?;
            summary.add_limits(s.t, &check);
        } else {
            sgp_core::output::write_solution_row(&mut out, s.t, status).map_err(io)?;
        }
        summary.add(s.t, &result);
        if let Some(p) = plot.as_mut() {
            p.add(s.t, result.as_ref().ok());
        }
    }
    finish_output(out, &config.title(), &summary)?;
    if let (Some(path), Some(data)) = (&config.outputs.plot, &plot) {
        write_plot(path, data).map_err(Failure::runtime)?;
        eprintln!("plot written to {}", path.display());
    }
    Ok(if summary.failed() > 0 { INFEASIBLE } else { OK })
}

/// `sgp solve`: with the local solver, or through the daemon.
pub fn run(config: &SolveConfig) -> Result<u8, Failure> {
    match &config.remote {
        None => run_with(config, &mut LocalSolver::new(config.platform.clone(), config.solver)),
        Some(remote) => {
            let connection = remote.connect().map_err(Failure::runtime)?;
            run_with(config, &mut RemoteSolver::new(connection, remote.timeout))
        }
    }
}
