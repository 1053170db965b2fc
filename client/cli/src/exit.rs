//! The command line's errors: [`sgp_ipc::exit::Failure`] (a message and a
//! code of the one exit-code table, shared with sgpd and the profiler) and
//! how the process ends with one.

use std::process::ExitCode;

pub use sgp_ipc::exit::{Failure, BAD_INPUT, BUDGET_EXCEEDED, INFEASIBLE, OK, RUNTIME, WRONG_ANSWERS};

/// Prints the error (if any) and turns the outcome into the process exit code.
pub fn finish(result: Result<u8, Failure>) -> ExitCode {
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
