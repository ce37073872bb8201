//! brace's own primal-dual interior-point method, in the manner of Waechter & Biegler,
//! "On the implementation of an interior-point filter line-search algorithm for
//! large-scale nonlinear programming", Math. Prog. 106 (2006).
//!
//! - inequality rows get slacks, bounds get multipliers, the fraction-to-the-boundary
//!   rule keeps the iterates interior;
//! - the barrier parameter follows the monotone (Fiacco-McCormick) rule or an adaptive
//!   oracle (Mehrotra probing or Ipopt's quality function) with a monotone fallback (Nocedal, Waechter & Waltz 2009);
//! - a filter line search with second-order corrections and a watchdog (off by default), and a feasibility restoration
//!   phase on the l1 violation (section 3.3) that also delivers the `LocallyInfeasible`
//!   verdict, its Newton system reduced onto the KKT matrix's pattern;
//! - the KKT matrix `[H + Sigma + dw I, J'; J, -dc I]` is factorised by faer's sparse
//!   LDL^T ([`faer_ldl`], behind [`linear_solver::SymmetricLinearSolver`]; the option
//!   `linear_solver = dense` takes the dense Bunch-Kaufman of [`dense_ldl`] instead) with
//!   inertia correction, and each step is refined on the full primal-dual system ([`kkt`];
//!   by flexible GMRES where refinement with a pivot-shifted factor stalls, `krylov.rs`);
//! - gradient-based scaling of objective and rows; results are unscaled.
//!
//! The iteration (`algorithm.rs`) is made of named parts: the scaled problem and its
//! `Shape`, the settings, the `Iterates`, their `Evaluations`, a `Workspace`, the KKT
//! system with its inertia correction, the `Barrier` (the only owner of mu: monotone or
//! adaptive, `barrier.rs`), the filter and the watchdog of the line search (`step.rs`,
//! `watchdog.rs`), the restoration phase (`restoration.rs`, entered at one place of the
//! loop) and the `Info` of the run (counts, clock, table).
//!
//! Where it departs from Ipopt: fixed variables (`x_l = x_u`) and rows without finite
//! bounds are removed before the iteration; the restoration phase (`restoration.rs`) keeps
//! the l1 problem's slack pairs at their closed-form minimisers for the current point (so
//! its filter becomes an Armijo search on the l1 merit), its multipliers primal-dual; the
//! adaptive mode's default oracle is Mehrotra probing (Ipopt's is the quality function,
//! `mu_oracle`); there is no bound relaxation. A step below rounding level
//! ends the barrier subproblem (mu decreases; at its floor the solve ends `Acceptable` or
//! `Stalled`), ten iterations in a row that move neither x nor mu end it likewise, ten
//! whose shortened steps reduce neither the violation nor the barrier function at an
//! infeasible point hand over to the restoration phase, and iterates that grow until the
//! constraints are met only to their rounding level end `Unbounded`. Options and their defaults: [`IpmSettings`] (set
//! from text with [`Solver::set_option`]).
//!
//! ```
//! use brace_solvers::{Nlp, EvalError, Solver, Status, ipm::IpmSolver};
//! /// min (x - 2)^2 s.t. x <= 1
//! struct P;
//! impl Nlp for P {
//!     fn num_variables(&self) -> usize { 1 }
//!     fn num_constraints(&self) -> usize { 0 }
//!     fn variable_bounds(&self, l: &mut [f64], u: &mut [f64]) { l[0] = f64::NEG_INFINITY; u[0] = 1.0; }
//!     fn constraint_bounds(&self, _: &mut [f64], _: &mut [f64]) {}
//!     fn initial_point(&self, x: &mut [f64]) { x[0] = 0.0; }
//!     fn objective(&mut self, x: &[f64]) -> Result<f64, EvalError> { Ok((x[0] - 2.0).powi(2)) }
//!     fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> { g[0] = 2.0 * (x[0] - 2.0); Ok(()) }
//!     fn constraints(&mut self, _: &[f64], _: &mut [f64]) -> Result<(), EvalError> { Ok(()) }
//!     fn jacobian_structure(&self) -> Vec<(usize, usize)> { vec![] }
//!     fn jacobian_values(&mut self, _: &[f64], _: &mut [f64]) -> Result<(), EvalError> { Ok(()) }
//!     fn hessian_structure(&self) -> Vec<(usize, usize)> { vec![(0, 0)] }
//!     fn hessian_values(&mut self, _: &[f64], s: f64, _: &[f64], h: &mut [f64]) -> Result<(), EvalError> { h[0] = 2.0 * s; Ok(()) }
//! }
//! let mut solver = IpmSolver::default();
//! solver.set_option("print_level", "0").unwrap();
//! let sol = solver.solve(&mut P, None).unwrap();
//! assert_eq!(sol.status, Status::Optimal);
//! assert!((sol.x[0] - 1.0).abs() < 1e-6 && (sol.z_u[0] - 2.0).abs() < 1e-5);
//! ```

mod algorithm;
mod barrier;
pub mod dense_ldl;
pub mod faer_ldl;
pub mod filter;
pub mod inertia;
pub mod kkt;
mod krylov;
pub mod linear_solver;
mod log;
pub mod primal_dual;
mod problem;
mod restoration;
pub mod settings;
mod step;
mod watchdog;

pub use settings::{IpmSettings, LinearSolverKind, MuStrategy};

use crate::nlp::Nlp;
use crate::solution::{IterationCallback, Solution, SolveError};
use crate::solver::Solver;
use linear_solver::SymmetricLinearSolver;

/// The `ipm` backend: settings plus [`Solver`].
#[derive(Debug, Clone, Default)]
pub struct IpmSolver {
    pub settings: IpmSettings,
}

impl IpmSolver {
    pub fn new(settings: IpmSettings) -> Self {
        Self { settings }
    }
}

impl Solver for IpmSolver {
    fn name(&self) -> &'static str {
        "ipm"
    }

    fn set_option(&mut self, key: &str, value: &str) -> Result<(), SolveError> {
        self.settings.set(key, value)
    }

    fn option_names(&self) -> Option<&'static [&'static str]> {
        Some(settings::OPTION_NAMES)
    }

    fn solve(
        &mut self,
        nlp: &mut dyn Nlp,
        callback: Option<&mut IterationCallback<'_>>,
    ) -> Result<Solution, SolveError> {
        let problem = problem::ScaledProblem::new(nlp)?;
        let print_level = self.settings.print_level;
        let mut ipm = algorithm::Ipm::new(problem, self.settings.clone())?;
        if print_level >= 5 {
            eprintln!(
                "ipm: {} variables ({} fixed), {} constraints ({} inequalities), nnz(J) = {}, nnz(H) = {}, nnz(L) = {}",
                ipm.shape.n,
                ipm.prob.fixed_vars.len(),
                ipm.shape.m,
                ipm.shape.slack_rows.len(),
                ipm.prob.jac_structure.len(),
                ipm.prob.hess_structure.len(),
                ipm.kkt.linear_solver().factor_nnz().unwrap_or(0)
            );
        }
        let status = ipm.run(callback);
        let solution = ipm.solution(status);
        if print_level >= 5
            && let Some(la) = &solution.linear_algebra
        {
            eprintln!(
                "ipm: {} factorisations ({:.2} per iteration) in {:.3} s, {} solves with {} refinement steps in {:.3} s",
                la.factorizations,
                la.per_iteration(solution.iterations),
                la.factor_time.as_secs_f64(),
                la.solves,
                la.refinement_steps,
                la.solve_time.as_secs_f64()
            );
        }
        if print_level >= 1 {
            eprintln!(
                "ipm: {} after {} iterations, objective {:.10e}, constraint violation {:.2e}, {:.3} s ({:.3} s in evaluations)",
                solution.status,
                solution.iterations,
                solution.objective,
                solution.constraint_violation,
                solution.solve_time.as_secs_f64(),
                solution.eval_time.as_secs_f64()
            );
        }
        Ok(solution)
    }
}
