//! The exit codes of `sgp` and `sgpd`: one table for both programs, printed
//! in their `--help` ([`TABLE`]) and in `docs/commands.md`, "Exit codes" (a
//! test holds the two together).
//!
//! The rule for files: anything wrong with what the user gave (a missing,
//! unreadable or malformed input file, an unknown platform, a bad option)
//! is [`BAD_INPUT`]; anything that fails while carrying the run out (an
//! output that cannot be written, a daemon that cannot be reached or went
//! away, a service that cannot be created) is [`RUNTIME`].

/// Everything worked.
pub const OK: u8 = 0;
/// The run completed, but some samples are infeasible (written with their status).
pub const INFEASIBLE: u8 = 1;
/// Bad usage or bad input: a missing or malformed input file (the message
/// names file, line and field), an unknown platform, conflicting options.
pub const BAD_INPUT: u8 = 2;
/// `sgp bench`: a latency budget was exceeded.
pub const BUDGET_EXCEEDED: u8 = 3;
/// The run could not be carried out: an output could not be written, the
/// daemon could not be reached or went away, a service or port could not
/// be created.
pub const RUNTIME: u8 = 4;
/// A lost, duplicated, mis-routed or wrong answer (`sgp demo`, `sgp load`,
/// `sgp bench`, the examples): the run is not valid.
pub const WRONG_ANSWERS: u8 = 5;

/// Every code with its meaning, in order.
pub const CODES: [(u8, &str); 6] = [
    (OK, "success"),
    (INFEASIBLE, "some samples infeasible (written with their status)"),
    (BAD_INPUT, "bad usage or input: missing or malformed input file (file, line and field named), unknown platform, bad option"),
    (BUDGET_EXCEEDED, "a latency budget exceeded (sgp bench)"),
    (RUNTIME, "could not run: output not writable, daemon unreachable or gone, service or port not created"),
    (WRONG_ANSWERS, "an answer lost, duplicated, mis-routed or wrong (the run is not valid)"),
];

/// The table as `--help` prints it (after the options).
pub const TABLE: &str = "Exit codes (sgp and sgpd):
  0  success
  1  some samples infeasible (written with their status)
  2  bad usage or input: missing or malformed input file (file, line and field named), unknown platform, bad option
  3  a latency budget exceeded (sgp bench)
  4  could not run: output not writable, daemon unreachable or gone, service or port not created
  5  an answer lost, duplicated, mis-routed or wrong (the run is not valid)";

/// A failed run of `sgp` (any command, the profiler too): what went wrong
/// and its code of the table above.
#[derive(Debug)]
pub struct Failure {
    /// The exit code (one of [`CODES`]).
    pub code: u8,
    /// What went wrong, for stderr (empty: print nothing).
    pub message: String,
}

impl Failure {
    /// Bad usage or input ([`BAD_INPUT`]).
    pub fn input(e: impl std::fmt::Display) -> Self {
        Self { code: BAD_INPUT, message: e.to_string() }
    }
    /// Stop with `code` and print nothing.
    pub fn quiet(code: u8) -> Self {
        Self { code, message: String::new() }
    }
    /// The run could not be carried out ([`RUNTIME`]).
    pub fn runtime(e: impl std::fmt::Display) -> Self {
        Self { code: RUNTIME, message: e.to_string() }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_help_table_is_the_code_list() {
        let lines: Vec<String> = CODES.iter().map(|(c, m)| format!("  {c}  {m}")).collect();
        assert_eq!(TABLE, format!("Exit codes (sgp and sgpd):\n{}", lines.join("\n")));
    }

    #[test]
    fn the_command_line_page_lists_every_code() {
        let page = include_str!("../../../docs/commands.md");
        for (c, m) in CODES {
            let row = format!("| {c} | {m} |");
            assert!(page.contains(&row), "docs/commands.md lacks the exit-code row `{row}`");
        }
    }
}
