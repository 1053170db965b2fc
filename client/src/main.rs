//! `sgp`: the sgp command line. Parses the arguments into a validated
//! configuration and calls the command's `run`.

use std::process::ExitCode;

use clap::{Parser, Subcommand};
use sgp_client::bench::{self, echo::EchoArgs, worker::WorkerArgs, BenchArgs, BenchConfig};
use sgp_client::demo_cmd::{self, DemoArgs};
use sgp_client::exit::finish;
use sgp_client::load_cmd::{self, LoadArgs};
use sgp_client::solve_cmd::{self, SolveArgs, SolveConfig};
use sgp_client::wire_cmd::{self, WireArgs};
use sgp_shared::alloc_count::CountingAllocator;

/// Counts heap allocations per thread, so that `sgp bench` can show that its
/// request loop makes none of its own.
#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

/// Real-time inverse dynamics of Stewart-Gough platforms.
#[derive(Debug, Parser)]
#[command(name = "sgp", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Start sgpd (unless one runs), play the paper's seven trajectories
    /// through it as a 1 kHz motion controller, print a table per case.
    Demo(DemoArgs),
    /// Solve the inverse dynamics of a trajectory: tau_a and lambda per sample, as CSV.
    Solve(SolveArgs),
    /// Stream samples to the daemon from this process and check every answer
    /// (sequence, tag, values against the offline solve); prints key=value counts.
    Load(LoadArgs),
    /// Print the wire protocol as JSON, or as the Python client's ctypes module.
    Wire(WireArgs),
    /// Measure the daemon's latency (HdrHistogram percentiles, budgets, plots), against raw iceoryx2 with --raw.
    Bench(BenchArgs),
    /// One client process of `sgp bench --clients N` (internal).
    #[command(hide = true)]
    BenchWorker(WorkerArgs),
    /// The bare iceoryx2 echo server of `sgp bench --raw` (internal).
    #[command(hide = true)]
    EchoServer(EchoArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    finish(match cli.command {
        Command::Solve(args) => SolveConfig::from_args(&args).and_then(|c| solve_cmd::run(&c)),
        Command::Wire(args) => wire_cmd::run(&args),
        Command::Demo(args) => demo_cmd::run(&args),
        Command::Load(args) => load_cmd::run(&args),
        Command::Bench(args) => BenchConfig::from_args(&args).and_then(|c| bench::run(&c)),
        Command::BenchWorker(args) => bench::worker::run(&args),
        Command::EchoServer(args) => bench::echo::run(&args),
    })
}
