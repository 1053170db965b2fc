//! What `sgp solve` runs each sample through: the local solvers, or (see
//! [`crate::client`]) the daemon. One trait, so that the output path is the
//! same whichever answers.

use sgp_core::dense::{self, DenseWorkspace};
use sgp_core::limits::{self, LimitCheck};
use sgp_core::{substructure, Platform, Sample, Solution, SolveError, Solver, Status, Workspace};

/// Why one sample has no solution.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Failure {
    /// The local solver refused it, with the detail.
    #[error("{0}")]
    Local(SolveError),
    /// The daemon answered with this status.
    #[error("{0}")]
    Remote(Status),
}

impl Failure {
    /// The status code of this failure.
    pub fn status(&self) -> Status {
        match self {
            Failure::Local(e) => e.status(),
            Failure::Remote(s) => *s,
        }
    }
}

/// Anything that turns a sample into a solution.
pub trait SampleSolver {
    /// Solves one sample. `Err(Failure)` is a per-sample status; a fatal
    /// problem (the daemon vanished) is reported through `Err(Fatal)` of
    /// [`SampleSolver::try_solve`].
    fn try_solve(&mut self, s: &Sample) -> Result<Result<Solution, Failure>, Fatal>;

    /// The design limits (`[limits]`) that the last sample solved by
    /// [`SampleSolver::try_solve`] breaks: clear when it broke none, failed,
    /// or the platform has no limits.
    fn last_limits(&self) -> LimitCheck {
        LimitCheck::default()
    }
}

/// A problem that ends the whole run (not one sample's status).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct Fatal(pub String);

/// The solvers of `sgp-core`, in this process.
#[derive(Debug)]
pub struct LocalSolver {
    model: Platform,
    solver: Solver,
    ws: Workspace,
    dense: Option<Box<DenseWorkspace>>,
    limits: LimitCheck,
}

impl LocalSolver {
    /// A solver for `model` by route `solver`, with its workspace built.
    pub fn new(model: Platform, solver: Solver) -> Self {
        let ws = Workspace::new(&model);
        let dense = (solver == Solver::Dense).then(|| Box::new(DenseWorkspace::new(&model)));
        Self { model, solver, ws, dense, limits: LimitCheck::default() }
    }

    /// Solves one sample.
    pub fn solve(&mut self, s: &Sample) -> Result<Solution, SolveError> {
        match (self.solver, self.dense.as_deref_mut()) {
            (Solver::Dense, Some(dws)) => dense::solve(&self.model, dws, s).map(|()| *dws.solution()),
            _ => substructure::solve(&self.model, &mut self.ws, s).map(|()| *self.ws.solution()),
        }
    }
}

impl SampleSolver for LocalSolver {
    fn try_solve(&mut self, s: &Sample) -> Result<Result<Solution, Failure>, Fatal> {
        let result = self.solve(s).map_err(Failure::Local);
        self.limits = match &result {
            Ok(sol) => limits::check(&self.model, &s.x, sol),
            Err(_) => LimitCheck::default(),
        };
        Ok(result)
    }

    fn last_limits(&self) -> LimitCheck {
        self.limits
    }
}

/// The daemon, through [`crate::client::Client`]: the same output as the
/// local solver, bit for bit, when it serves the same platform. Which
/// platform it serves is the connection's business: connect with
/// [`crate::client::ClientOptions::require_platform`] (as `sgp solve
/// --remote` does with its `--platform`), and a daemon serving another one
/// is refused before any answer is believed.
#[derive(Debug)]
pub struct RemoteSolver {
    client: crate::client::Client,
    timeout: std::time::Duration,
    limits: LimitCheck,
}

impl RemoteSolver {
    /// A remote solver on `client`, waiting up to `timeout` for each answer.
    pub fn new(client: crate::client::Client, timeout: std::time::Duration) -> Self {
        Self { client, timeout, limits: LimitCheck::default() }
    }
}

impl SampleSolver for RemoteSolver {
    fn try_solve(&mut self, s: &Sample) -> Result<Result<Solution, Failure>, Fatal> {
        let (r, _) = self.client.call(s, self.timeout).map_err(|e| Fatal(e.to_string()))?;
        self.limits = r.limit_check();
        match r.status() {
            Some(Status::Ok) => Ok(Ok(r.solution())),
            Some(status) => Ok(Err(Failure::Remote(status))),
            None => Err(Fatal(format!("the daemon answered unknown status code {}", r.status))),
        }
    }

    fn last_limits(&self) -> LimitCheck {
        self.limits
    }
}
