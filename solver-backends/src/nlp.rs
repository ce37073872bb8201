//! The nonlinear program a solver sees.
//!
//! Structure (dimensions, bounds, sparsity patterns) is asked for once; values every
//! iteration. Sparse matrices are triplet lists: the structure call returns `(row, col)`
//! pairs and the values call fills a slice of the same length in the same order.
//! Duplicate pairs are allowed and summed (as Ipopt does).

use std::fmt;

/// An evaluation that produced no usable number (NaN, Inf, a domain error).
///
/// Solvers treat it as a signal to cut the step, not as a crash.
#[derive(Debug, Clone, PartialEq)]
pub struct EvalError {
    pub message: String,
}

impl EvalError {
    pub fn new(message: impl Into<String>) -> Self {
        Self {
            message: message.into(),
        }
    }
}

impl fmt::Display for EvalError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for EvalError {}

/// `min f(x)  s.t.  g_l <= g(x) <= g_u,  x_l <= x <= x_u`.
///
/// An equality row has `g_l == g_u`; infinite bounds are `f64::INFINITY` /
/// `f64::NEG_INFINITY`. Evaluation takes `&mut self` so implementations can keep
/// workspaces and caches without interior mutability.
pub trait Nlp {
    /// Number of variables, n.
    fn num_variables(&self) -> usize;
    /// Number of constraint rows, m.
    fn num_constraints(&self) -> usize;

    /// Variable bounds `x_l`, `x_u` (each of length n).
    fn variable_bounds(&self, x_l: &mut [f64], x_u: &mut [f64]);
    /// Constraint bounds `g_l`, `g_u` (each of length m).
    fn constraint_bounds(&self, g_l: &mut [f64], g_u: &mut [f64]);

    /// Starting point (length n).
    fn initial_point(&self, x: &mut [f64]);
    /// Starting multipliers for a warm start: constraint multipliers `lambda` (length m)
    /// and bound multipliers `z_l`, `z_u` (length n, both >= 0). Return `false` (the
    /// default) when there are none.
    fn initial_multipliers(&self, _lambda: &mut [f64], _z_l: &mut [f64], _z_u: &mut [f64]) -> bool {
        false
    }

    /// Objective f(x).
    fn objective(&mut self, x: &[f64]) -> Result<f64, EvalError>;
    /// Dense gradient of f (length n).
    fn gradient(&mut self, x: &[f64], grad: &mut [f64]) -> Result<(), EvalError>;
    /// Constraint values g(x) (length m).
    fn constraints(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError>;

    /// Sparsity of the constraint Jacobian as `(row, col)` pairs, row < m, col < n.
    fn jacobian_structure(&self) -> Vec<(usize, usize)>;
    /// Jacobian values in the order of [`Nlp::jacobian_structure`].
    fn jacobian_values(&mut self, x: &[f64], values: &mut [f64]) -> Result<(), EvalError>;

    /// Sparsity of the lower triangle (row >= col) of the Hessian of the Lagrangian
    /// `sigma * f(x) + lambda' g(x)`.
    fn hessian_structure(&self) -> Vec<(usize, usize)>;
    /// Hessian values in the order of [`Nlp::hessian_structure`], for objective factor
    /// `sigma` and constraint multipliers `lambda` (length m).
    fn hessian_values(
        &mut self,
        x: &[f64],
        sigma: f64,
        lambda: &[f64],
        values: &mut [f64],
    ) -> Result<(), EvalError>;

    /// Human-readable names of variables and constraints, for diagnostics and logs.
    fn variable_name(&self, i: usize) -> String {
        format!("x[{i}]")
    }
    fn constraint_name(&self, j: usize) -> String {
        format!("g[{j}]")
    }
}
