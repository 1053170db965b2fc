//! The command line's errors: a message and a code of the one exit-code
//! table ([`sgp_ipc::exit`], shared with sgpd).

use std::process::ExitCode;

pub use sgp_ipc::exit::{BAD_INPUT, BUDGET_EXCEEDED, INFEASIBLE, OK, RUNTIME, WRONG_ANSWERS};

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
