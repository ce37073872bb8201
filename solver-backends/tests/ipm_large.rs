//! `ipm` on large banded problems: the iteration count must not grow with the grid.
//! Run with `--release` (a few seconds); in debug builds the large cases are skipped.
//!
//! Regression: with N = 10,000 intervals the double integrator took 290 iterations
//! (restoration from the first step) where Ipopt takes 7. The KKT solves kept the static
//! constraint shift of the factorisation in the system they refined against, so each step
//! solved `J dx - dc dlambda = -c`; with per-row violations ~ 1/N and multipliers ~ N that
//! perturbation matched the violation itself, and the first step failed the line search.

use brace_solvers::ipm::IpmSolver;
use brace_solvers::{Solver, Status, testset};

/// Solves `double_integrator(n)` with the given barrier strategy and checks the optimum
/// against the closed form; returns the iteration count.
fn solve_double_integrator(n: usize, strategy: &str) -> usize {
    let mut problem = testset::double_integrator(n);
    let mut solver = IpmSolver::default();
    solver.set_option("print_level", "0").unwrap();
    solver.set_option("mu_strategy", strategy).unwrap();
    let solution = solver.solve(problem.nlp.as_mut(), None).unwrap();
    assert_eq!(
        solution.status,
        Status::Optimal,
        "{} ({strategy})",
        problem.name
    );
    let testset::Expected::Optimum { objective, x } = &problem.expected else {
        panic!("{}: the test set gives a known optimum", problem.name);
    };
    assert!(
        (solution.objective - objective).abs() <= 1e-6 * objective.abs().max(1.0),
        "{} ({strategy}): f = {}, expected {objective}",
        problem.name,
        solution.objective
    );
    let x_star = x.as_ref().expect("closed-form x");
    let max_error = solution
        .x
        .iter()
        .zip(x_star)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(
        max_error < 1e-4,
        "{} ({strategy}): max |x - x*| = {max_error:.3e}",
        problem.name
    );
    eprintln!(
        "{} ({strategy}): {} iterations, {:.3} s",
        problem.name,
        solution.iterations,
        solution.solve_time.as_secs_f64()
    );
    solution.iterations
}

/// Ipopt needs 7 iterations on every grid size; allow some slack, not a factor of 40.
const MAX_ITERATIONS: usize = 20;

#[test]
fn double_integrator_iterations_do_not_grow_with_the_grid() {
    let sizes: &[usize] = if cfg!(debug_assertions) {
        &[1000]
    } else {
        &[1000, 10_000, 50_000]
    };
    for &n in sizes {
        for strategy in ["monotone", "adaptive"] {
            let iterations = solve_double_integrator(n, strategy);
            assert!(
                iterations <= MAX_ITERATIONS,
                "double_integrator_{n} ({strategy}): {iterations} iterations (Ipopt: 7)"
            );
        }
    }
}
