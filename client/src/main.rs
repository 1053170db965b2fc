//! `sgp`: the sgp command line. Parses the arguments into a validated
//! configuration and calls the command's `run`.

use std::process::ExitCode;

use clap::{Parser, Subcommand};
use sgp_client::exit::finish;
use sgp_client::solve_cmd::{self, SolveArgs, SolveConfig};
use sgp_client::wire_cmd::{self, WireArgs};

/// Real-time inverse dynamics of Stewart-Gough platforms.
#[derive(Debug, Parser)]
#[command(name = "sgp", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Solve the inverse dynamics of a trajectory: tau_a and lambda per sample, as CSV.
    Solve(SolveArgs),
    /// Print the wire protocol as JSON, or as the Python client's ctypes module.
    Wire(WireArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    finish(match cli.command {
        Command::Solve(args) => SolveConfig::from_args(&args).and_then(|c| solve_cmd::run(&c)),
        Command::Wire(args) => wire_cmd::run(&args),
    })
}
