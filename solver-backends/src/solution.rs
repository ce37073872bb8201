//! What a solve returns: a status (how it ended) and the last iterate.
//!
//! Non-convergence is a [`Status`], never an error; [`SolveError`] is reserved for a
//! problem that cannot be started (bad dimensions, inconsistent bounds, a missing
//! library, an unknown option).

use std::fmt;
use std::time::Duration;

/// How a solve ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Status {
    /// Converged to the requested tolerances.
    Optimal,
    /// Converged to the looser "acceptable" tolerances only.
    Acceptable,
    /// The constraints appear to have no feasible point near the iterates.
    LocallyInfeasible,
    /// The objective decreases without bound on the feasible set.
    Unbounded,
    MaxIterations,
    TimeLimit,
    /// The iteration stopped making progress (steps at rounding level of the iterate, or
    /// the barrier parameter at its floor after a tiny step) short of the tolerances,
    /// even the acceptable ones: the tolerance may be below what the arithmetic reaches.
    Stalled,
    /// Evaluation kept failing (NaN/Inf) and the step could not be cut further.
    EvaluationError,
    /// The linear algebra or line search broke down.
    NumericalError,
    /// The iteration callback asked to stop (in `brace solve`: Ctrl-C).
    UserStop,
}

impl Status {
    /// A stable lower-case name, used in solution files.
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Optimal => "optimal",
            Status::Acceptable => "acceptable",
            Status::LocallyInfeasible => "locally_infeasible",
            Status::Unbounded => "unbounded",
            Status::MaxIterations => "max_iterations",
            Status::TimeLimit => "time_limit",
            Status::Stalled => "stalled",
            Status::EvaluationError => "evaluation_error",
            Status::NumericalError => "numerical_error",
            Status::UserStop => "interrupted",
        }
    }

    pub fn is_success(self) -> bool {
        matches!(self, Status::Optimal | Status::Acceptable)
    }
}

impl fmt::Display for Status {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The solver's state after an iteration, for progress output and stopping.
#[derive(Debug, Clone, Copy, Default)]
pub struct IterationInfo {
    pub iteration: usize,
    pub objective: f64,
    /// Primal infeasibility (max-norm of the constraint violation).
    pub inf_pr: f64,
    /// Dual infeasibility (max-norm of the Lagrangian gradient).
    pub inf_du: f64,
    /// Barrier parameter (0 for solvers without one).
    pub mu: f64,
    /// Max-norm of the primal step.
    pub step_norm: f64,
    /// Hessian regularisation delta_w used for this step.
    pub regularization: f64,
    pub alpha_primal: f64,
    pub alpha_dual: f64,
    pub line_search_trials: usize,
    /// The iteration belongs to a feasibility restoration phase.
    pub restoration: bool,
}

/// Called after every iteration; return `false` to stop the solve ([`Status::UserStop`]).
pub type IterationCallback<'a> = dyn FnMut(&IterationInfo) -> bool + 'a;

/// The result of a solve. All vectors refer to the original (unscaled) problem.
#[derive(Debug, Clone)]
pub struct Solution {
    pub status: Status,
    pub x: Vec<f64>,
    pub objective: f64,
    /// Constraint values g(x).
    pub g: Vec<f64>,
    /// Constraint multipliers, sign convention of the Lagrangian `f + lambda' g`.
    pub lambda: Vec<f64>,
    /// Lower and upper bound multipliers (>= 0).
    pub z_l: Vec<f64>,
    pub z_u: Vec<f64>,
    pub iterations: usize,
    /// Wall time of the whole solve, and the part spent in [`crate::Nlp`] callbacks.
    pub solve_time: Duration,
    pub eval_time: Duration,
    /// Max-norm constraint violation (constraints and bounds) at `x`.
    pub constraint_violation: f64,
    /// The linear algebra's work, from backends that count it (ipm).
    pub linear_algebra: Option<LinearAlgebraStats>,
}

/// Work of the Newton systems in one solve: the numbers that decide its cost on large
/// problems, reported in the solve summary and the solution file.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LinearAlgebraStats {
    /// Numeric factorisations (inertia-correction retries included).
    pub factorizations: usize,
    /// Solves with a factor, and the iterative-refinement steps among them.
    pub solves: usize,
    pub refinement_steps: usize,
    pub factor_time: Duration,
    pub solve_time: Duration,
}

impl LinearAlgebraStats {
    /// Factorisations per iteration (the iteration count of the same solve).
    pub fn per_iteration(&self, iterations: usize) -> f64 {
        self.factorizations as f64 / iterations.max(1) as f64
    }
}

/// A solve that could not start.
#[derive(Debug, Clone, PartialEq)]
pub enum SolveError {
    /// The problem is malformed (dimensions, bounds, sparsity out of range).
    InvalidProblem(String),
    /// An option name or value was not accepted.
    InvalidOption(String),
    /// The backend is not available in this build or on this machine.
    Unavailable(String),
}

impl fmt::Display for SolveError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SolveError::InvalidProblem(m) => write!(f, "invalid problem: {m}"),
            SolveError::InvalidOption(m) => write!(f, "invalid option: {m}"),
            SolveError::Unavailable(m) => write!(f, "solver unavailable: {m}"),
        }
    }
}

impl std::error::Error for SolveError {}
