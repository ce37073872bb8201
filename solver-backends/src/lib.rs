//! brace-solvers: the [`Nlp`] trait and the solvers that take it.
//!
//! This crate knows nothing of the brace language: anything that can describe a smooth
//! nonlinear program `min f(x) s.t. g_l <= g(x) <= g_u, x_l <= x <= x_u` with sparse
//! first and second derivatives can be solved here.
//!
//! - [`ipm`]: brace's own primal-dual interior-point method (pure Rust, the default).
//! - [`ipopt`]: the system Ipopt through its C interface, loaded at run time.
//! - [`nlopt`]: NLopt's algorithms for small dense problems, loaded at run time.
//! - [`testset`]: classic NLPs with known optima, the conformance suite of every backend.

pub mod nlp;
pub mod solution;
pub mod solver;

mod backend;
pub mod ipm;
pub mod ipopt;
pub mod nlopt;
pub mod testset;

pub use nlp::{EvalError, Nlp};
pub use solution::{
    IterationCallback, IterationInfo, LinearAlgebraStats, Solution, SolveError, Status,
};
pub use solver::Solver;
