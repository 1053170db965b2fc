//! `sgp`: the sgp command line. Parses the arguments into a validated
//! configuration and calls the command's `run`.

use std::process::ExitCode;

use clap::{Parser, Subcommand};
use sgp_bench::{self as bench, worker::WorkerArgs, BenchArgs, BenchConfig};
#[cfg(feature = "zenoh")]
use sgp_cli::bridge::{self, BridgeArgs, BridgeConfig, Transport};
use sgp_cli::cue_cmd::{self, CueArgs, CueConfig};
use sgp_cli::demo_cmd::{self, DemoArgs};
use sgp_cli::exit::finish;
use sgp_cli::fk_cmd::{self, FkArgs, FkConfig};
use sgp_cli::forward_cmd::{self, ForwardArgs, ForwardConfig};
use sgp_cli::load::{self, LoadArgs};
use sgp_cli::platform_cmd::{self, PlatformArgs};
use sgp_cli::report_cmd::{self, ReportArgs};
use sgp_cli::retime_cmd::{self, RetimeArgs, RetimeConfig};
use sgp_cli::simulate_cmd::{self, SimulateArgs, SimulateConfig};
use sgp_cli::solve_cmd::{self, SolveArgs, SolveConfig};
use sgp_cli::sweep_cmd::{self, SweepArgs, SweepConfig};
use sgp_cli::top::{self, TopArgs, TopConfig};
use sgp_cli::wire_cmd::{self, WireArgs};
use sgp_cli::workspace_cmd::{self, WorkspaceArgs};
use sgp_core::alloc_count::CountingAllocator;

/// Counts heap allocations per thread, so that `sgp bench` can show that its
/// request loop makes none of its own.
#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

/// Inverse dynamics of Stewart-Gough platforms: solve trajectories offline
/// or through sgpd, play them as a motion controller, measure the latency.
#[derive(Debug, Parser)]
#[command(name = "sgp", version, about, after_help = sgp_ipc::exit::TABLE)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Start sgpd (unless one runs), play the paper's seven trajectories
    /// through it as a 1 kHz motion controller, print a table per case.
    #[command(after_help = sgp_ipc::exit::TABLE)]
    Demo(DemoArgs),
    /// Solve the inverse dynamics of a trajectory: tau_a and lambda per sample, as CSV.
    ///
    /// Columns: t, tau1..tau6, fx1,fy1,fz1..fz6, status (`ok` or why the
    /// sample has no answer). When the platform file has `[limits]`, three
    /// more: `limit` (the limits the solved sample breaks, joined by `+`:
    /// force_limit, speed_limit, universal_joint_limit, spherical_joint_limit,
    /// limb_collision; empty within them), `limit_limb` (the first breach's
    /// limb; for limb_collision the first of the pair i, i+1) and
    /// `limit_value` (its value: N, m/s, rad or m). A broken limit is a
    /// warning: the status stays `ok`, the forces are valid, the exit code
    /// is unchanged. Without `[limits]` the output is as it always was.
    #[command(after_help = sgp_ipc::exit::TABLE)]
    Solve(SolveArgs),
    /// Motion cueing: a vehicle's specific force and angular velocity (CSV or
    /// a built-in maneuver) to platform motion within the stroke and limits.
    #[command(after_help = sgp_ipc::exit::TABLE)]
    Cue(CueArgs),
    /// Forward kinematics of limb lengths (and rates) from a CSV: the pose (and its rates) per row.
    #[command(after_help = sgp_ipc::exit::TABLE)]
    Fk(FkArgs),
    /// Forward dynamics of states and actuator forces from a CSV: x'' and lambda per row.
    #[command(after_help = sgp_ipc::exit::TABLE)]
    Forward(ForwardArgs),
    /// The time-optimal motion along a path under the actuators' force and
    /// speed limits (TOPP-RA on the full inverse dynamics), or with
    /// --check how far a given timing is from them.
    ///
    /// Output: the trajectory columns at a fixed rate (so `sgp solve
    /// --trajectory` and `sgp simulate` take it as it is) and `binding`, the
    /// constraint that binds the row (force_limb3_max, force_limb2_min,
    /// speed_limb1, or none at a switch).
    #[command(after_help = sgp_ipc::exit::TABLE)]
    Retime(RetimeArgs),
    /// Simulate the motion under actuator forces (a table, or feed-forward + PD) by RK4 on forward dynamics.
    #[command(after_help = sgp_ipc::exit::TABLE)]
    Simulate(SimulateArgs),
    /// Stream samples to the daemon from this process and check every answer
    /// (sequence, tag, values against the offline solve); prints key=value counts.
    #[command(after_help = sgp_ipc::exit::TABLE)]
    Load(LoadArgs),
    /// Print a platform's name, content hash (its identity) and a short summary, or one JSON object.
    #[command(after_help = sgp_ipc::exit::TABLE)]
    Platform(PlatformArgs),
    /// Print the wire protocol as JSON, or as the Python client's ctypes module.
    #[command(after_help = sgp_ipc::exit::TABLE)]
    Wire(WireArgs),
    /// Size actuators and joints over motions: peak and RMS force, speed, power, stroke, joint bends, limb distances, verdicts per limit (HTML, Markdown, CSV).
    #[command(after_help = sgp_ipc::exit::TABLE)]
    Report(ReportArgs),
    /// Map the reachable workspace at rest: x-y grids at z slices and orientations, roll-pitch at a position; CSV and SVG heat maps.
    #[command(after_help = sgp_ipc::exit::TABLE)]
    Workspace(WorkspaceArgs),
    /// Sweep a design space (geometry, stroke, masses, payload) over motions and limits on Dask:
    /// per design peak force and speed, stroke, conditioning, workspace share, limits; Pareto page,
    /// CSV, Parquet (runs `python3 -m sgp.sweep`; docs/sweep.md).
    #[command(after_help = sgp_ipc::exit::TABLE)]
    Sweep(SweepArgs),
    /// Measure the daemon's latency (HdrHistogram percentiles, budgets, plots), against raw iceoryx2 with --raw.
    #[command(after_help = sgp_ipc::exit::TABLE)]
    Bench(BenchArgs),
    /// Watch running daemons live: requests, statuses, service times, clients (--once, --json for scripts).
    #[command(after_help = sgp_ipc::exit::TABLE)]
    Top(TopArgs),
    /// Serve the local sgpd to other hosts: `sgp bridge zenoh --service NAME --listen ENDPOINT`.
    #[cfg(feature = "zenoh")]
    Bridge(BridgeArgs),
    /// One client process of `sgp bench --clients N` (internal).
    #[command(hide = true, after_help = sgp_ipc::exit::TABLE)]
    BenchWorker(WorkerArgs),
}

/// The command-line reference, `docs/cli.md`: every command's `--help`, from
/// the same definitions the parser uses (`sgp --markdown-help`, hidden;
/// `scripts/cli-doc.sh` writes the page, a test holds it equal).
fn markdown_help() -> String {
    let options = clap_markdown::MarkdownOptions::new().title("sgp command-line reference".into()).show_footer(false);
    let generated = clap_markdown::help_markdown_custom::<Cli>(&options);
    format!("<!-- Generated by `scripts/cli-doc.sh` (`sgp --markdown-help`): do not edit by hand. -->\n\n{generated}")
}

fn main() -> ExitCode {
    if std::env::args_os().nth(1).is_some_and(|a| a == "--markdown-help") {
        print!("{}", markdown_help());
        return ExitCode::SUCCESS;
    }
    let cli = Cli::parse();
    finish(match cli.command {
        Command::Solve(args) => SolveConfig::from_args(&args).and_then(|c| solve_cmd::run(&c)),
        Command::Cue(args) => CueConfig::from_args(&args).and_then(|c| cue_cmd::run(&c)),
        Command::Fk(args) => {
            FkConfig::from_args(&args).map_err(Into::into).and_then(|c| fk_cmd::run(&c).map_err(Into::into))
        }
        Command::Forward(args) => {
            ForwardConfig::from_args(&args).map_err(Into::into).and_then(|c| forward_cmd::run(&c).map_err(Into::into))
        }
        Command::Simulate(args) => SimulateConfig::from_args(&args).and_then(|c| simulate_cmd::run(&c)),
        Command::Retime(args) => RetimeConfig::from_args(&args).and_then(|c| retime_cmd::run(&c)),
        Command::Platform(args) => platform_cmd::run(&args),
        Command::Wire(args) => wire_cmd::run(&args),
        Command::Workspace(args) => workspace_cmd::run(&args),
        Command::Report(args) => report_cmd::run(&args),
        Command::Sweep(args) => SweepConfig::from_args(&args).and_then(|c| sweep_cmd::run(&c)),
        Command::Demo(args) => demo_cmd::run(&args),
        Command::Load(args) => load::run(&args),
        #[cfg(feature = "zenoh")]
        Command::Bench(args) if args.zenoh.is_some() => {
            let endpoint = args.zenoh.clone().unwrap_or_default();
            bench::zenoh::ZenohBench::from_args(&args, &endpoint).and_then(|c| bench::zenoh::run(&c))
        }
        Command::Bench(args) => BenchConfig::from_args(&args).and_then(|c| bench::run(&c)),
        Command::BenchWorker(args) => bench::worker::run(&args),
        Command::Top(args) => TopConfig::from_args(&args).and_then(|c| top::run(&c)),
        #[cfg(feature = "zenoh")]
        Command::Bridge(BridgeArgs { transport: Transport::Zenoh(args) }) => {
            BridgeConfig::from_args(&args).and_then(|c| bridge::run(&c))
        }
    })
}
