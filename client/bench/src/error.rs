//! The errors of `sgp bench`, one enum per operation, and the one place
//! that maps them to exit codes ([`From`] into [`Failure`]): what the user
//! gave is wrong, exit 2; the run could not be carried out, exit 4.

use std::path::PathBuf;

use sgp_client::client::ConnectError;
use sgp_client::spawn::SpawnError;

use super::harness::{Fatal, Target};
use sgp_ipc::exit::{Failure, BAD_INPUT, RUNTIME};

/// Why a duration (`20us`, `1.5ms`, `2s`) does not read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DurationError {
    /// A number without a unit.
    #[error("`{0}` has no unit (write for instance 20us, 1.5ms or 2s)")]
    NoUnit(String),
    /// A unit that is none of ns, us, ms, s.
    #[error("`{unit}` in `{text}` is not a unit (ns, us, ms, s)")]
    BadUnit {
        /// The unit given.
        unit: String,
        /// The whole text.
        text: String,
    },
    /// The number does not read.
    #[error("`{0}` is not a duration (for instance 20us, 1.5ms, 2s)")]
    NotANumber(String),
    /// Not finite, or a million seconds or more.
    #[error("`{0}` is out of range")]
    OutOfRange(String),
    /// A bare number of seconds that is not positive.
    #[error("`{0}` must be a positive number of seconds")]
    NotPositive(String),
}

/// Why a `--budget` does not read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BudgetError {
    /// An empty entry (`p99=20us,,max=1ms`).
    #[error("--budget `{0}`: empty entry (write for instance p99=20us,max=1ms)")]
    EmptyEntry(String),
    /// An entry without `=`.
    #[error("--budget: `{0}` is not LEVEL=DURATION (for instance p99=20us)")]
    NotAnEntry(String),
    /// A level that is no percentile, max or mean.
    #[error("--budget: `{0}` is not a level (p50, p99, p99.99, ..., any pX with 0 < X <= 100, max, mean)")]
    BadLevel(String),
    /// One level twice.
    #[error("--budget: `{0}` is given twice")]
    Twice(String),
    /// The limit of a level does not read.
    #[error("--budget: {level}: {source}")]
    Limit {
        /// The level.
        level: String,
        /// Why.
        source: DurationError,
    },
}

/// Why `--cpu` does not read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("--cpu `{text}`: `{part}` is not a CPU number or range (for instance 0,1 or 0,1-3)")]
pub struct CpuPlanError {
    /// The whole option.
    pub text: String,
    /// The part that does not read.
    pub part: String,
}

/// Why the arguments of `sgp bench` (or of a bench worker) make no configuration.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ArgsError {
    /// A duration option (`--duration`, `--deadline`).
    #[error("{option}: {source}")]
    Duration {
        /// The option.
        option: &'static str,
        /// Why.
        source: DurationError,
    },
    /// `--budget`.
    #[error(transparent)]
    Budget(#[from] BudgetError),
    /// `--cpu`.
    #[error(transparent)]
    Cpu(#[from] CpuPlanError),
    /// A worker's `--target` is not TARGET=SERVICE with a known target.
    #[error("--target `{0}`: expected TARGET=SERVICE with TARGET daemon, scraped or raw")]
    Target(String),
    /// `--rate`.
    #[error(transparent)]
    Rate(#[from] sgp_client::pacing::RateError),
    /// `--case` out of 1..7.
    #[error("no case {0} (1..7)")]
    Case(u8),
}

/// Why a bench worker's result (its stdout) does not read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReadError {
    /// The text ends before `expected`.
    #[error("result ends early: expected {0}")]
    EndsEarly(&'static str),
    /// A line is not what was expected.
    #[error("line {line}: expected {expected}, found `{found}`")]
    Unexpected {
        /// 1-based line.
        line: usize,
        /// What was expected.
        expected: String,
        /// The line.
        found: String,
    },
    /// A count does not read.
    #[error("line {line}: bad count `{field}`")]
    BadCount {
        /// 1-based line.
        line: usize,
        /// The `key=value` field.
        field: String,
    },
    /// A value is out of its range.
    #[error("line {line}: {what} out of range")]
    OutOfRange {
        /// 1-based line.
        line: usize,
        /// Which value.
        what: String,
    },
    /// A histogram does not read.
    #[error(transparent)]
    Histogram(#[from] sgp_ipc::latency::HgrmError),
}

/// Why a bench client (in this process or a worker) could not measure.
#[derive(Debug, thiserror::Error)]
pub enum SessionError {
    /// It could not connect to a target's server.
    #[error("{}: {source}", target.name())]
    Connect {
        /// The target.
        target: Target,
        /// Why.
        source: ConnectError,
    },
    /// It was asked to measure a target it has no connection to.
    #[error("client {client} does not measure the {} target", target.name())]
    NotMeasured {
        /// The client (1-based).
        client: usize,
        /// The target.
        target: Target,
    },
    /// A request could not be carried out at all.
    #[error(transparent)]
    Fatal(#[from] Fatal),
    /// The platform of the requests could not be loaded (`--platform`).
    #[error(transparent)]
    Platform(sgp_core::platform_file::PlatformError),
}

/// Why a run of `sgp bench` could not be carried out (after its arguments were checked).
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// A bench client failed.
    #[error(transparent)]
    Session(#[from] SessionError),
    /// The echo server (`sgpd --echo`) did not start.
    #[error("the echo server (sgpd --echo): {0}")]
    Echo(SpawnError),
    /// A `.hgrm` file could not be written.
    #[error("{}: {source}", path.display())]
    Hgrm {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
}

/// The one mapping of bench errors to exit codes: arguments 2.
impl From<ArgsError> for Failure {
    fn from(e: ArgsError) -> Self {
        Failure { code: BAD_INPUT, message: e.to_string() }
    }
}

/// The one mapping of bench errors to exit codes: a run that could not be carried out 4.
impl From<RunError> for Failure {
    fn from(e: RunError) -> Self {
        Failure { code: RUNTIME, message: e.to_string() }
    }
}

impl From<SessionError> for Failure {
    fn from(e: SessionError) -> Self {
        RunError::from(e).into()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn argument_errors_exit_2_and_run_errors_4() {
        let args: Failure =
            ArgsError::Duration { option: "--deadline", source: DurationError::NoUnit("5".into()) }.into();
        assert_eq!(
            (args.code, args.message.as_str()),
            (2, "--deadline: `5` has no unit (write for instance 20us, 1.5ms or 2s)")
        );
        let cpu: Failure = ArgsError::from(CpuPlanError { text: "x".into(), part: "x".into() }).into();
        assert_eq!(cpu.code, 2);
        let run: Failure =
            RunError::Hgrm { path: "/x/y.hgrm".into(), source: std::io::Error::from(std::io::ErrorKind::NotFound) }
                .into();
        assert_eq!(run.code, 4);
        assert!(run.message.starts_with("/x/y.hgrm: "), "{}", run.message);
        let session: Failure = SessionError::NotMeasured { client: 2, target: Target::Raw }.into();
        assert_eq!((session.code, session.message.as_str()), (4, "client 2 does not measure the raw target"));
    }
}
