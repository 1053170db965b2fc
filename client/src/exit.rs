//! Exit codes of the `sgp` command line.

use std::process::ExitCode;

/// Everything worked.
pub const OK: u8 = 0;
/// The run completed, but some samples are infeasible (written with their status).
pub const INFEASIBLE: u8 = 1;
/// Bad usage or bad input: a malformed file (the message names file, line
/// and field), an unknown platform, conflicting options.
pub const BAD_INPUT: u8 = 2;
/// `sgp bench`: a latency budget was exceeded.
pub const BUDGET_EXCEEDED: u8 = 3;
/// The run could not be carried out: an output could not be written, the
/// daemon could not be reached or went away.
pub const RUNTIME: u8 = 4;

/// A failed command: its message and exit code.
#[derive(Debug)]
pub struct CliError {
    /// The exit code.
    pub code: u8,
    /// What went wrong, for stderr.
    pub message: String,
}

impl CliError {
    /// Bad usage or input (exit 2).
    pub fn input(e: impl std::fmt::Display) -> Self {
        Self { code: BAD_INPUT, message: e.to_string() }
    }
    /// Stop with `code` and print nothing.
    pub fn quiet(code: u8) -> Self {
        Self { code, message: String::new() }
    }
    /// The run could not be carried out (exit 4).
    pub fn runtime(e: impl std::fmt::Display) -> Self {
        Self { code: RUNTIME, message: e.to_string() }
    }
}

/// Prints the error (if any) and turns the outcome into the process exit code.
pub fn finish(result: Result<u8, CliError>) -> ExitCode {
    match result {
        Ok(code) => ExitCode::from(code),
        Err(e) => {
            if !e.message.is_empty() {
                eprintln!("error: {}", e.message);
            }
            ExitCode::from(e.code)
        }
    }
}
