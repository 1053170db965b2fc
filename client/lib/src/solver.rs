//! What `sgp solve` runs each sample through: the local solvers, or the
//! daemon (`sgp solve --remote`, here or through a bridge). One trait, so
//! that the output path is the same whichever answers.

use sgp_core::dense::{self, DenseWorkspace};
use sgp_core::limits::{self, LimitCheck};
use sgp_core::{substructure, Platform, Sample, Solution, SolveError, Solver, Status, Workspace};

/// Why one sample has no solution.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SampleFailure {
    /// The local solver refused it, with the detail.
    #[error("{0}")]
    Local(SolveError),
    /// The daemon answered with this status.
    #[error("{0}")]
    Remote(Status),
}

impl SampleFailure {
    /// The status code of this failure.
    pub fn status(&self) -> Status {
        match self {
            SampleFailure::Local(e) => e.status(),
            SampleFailure::Remote(s) => *s,
        }
    }
}

/// Anything that turns a sample into a solution.
pub trait SampleSolver {
    /// Solves one sample. `Err(SampleFailure)` is a per-sample status; a fatal
    /// problem (the daemon vanished) is reported through `Err(Fatal)` of
    /// [`SampleSolver::try_solve`].
    fn try_solve(&mut self, s: &Sample) -> Result<Result<Solution, SampleFailure>, Fatal>;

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
    fn try_solve(&mut self, s: &Sample) -> Result<Result<Solution, SampleFailure>, Fatal> {
        let result = self.solve(s).map_err(SampleFailure::Local);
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
