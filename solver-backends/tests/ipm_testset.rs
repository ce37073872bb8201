//! `ipm` on the whole conformance suite (`brace_solvers::testset`), with both barrier
//! strategies: every feasible problem to its known optimum within the problem's
//! tolerance, every infeasible one reported `LocallyInfeasible`. Prints a table of
//! statuses and iteration counts. Run with `--release`.

use brace_solvers::ipm::IpmSolver;
use brace_solvers::testset::{self, Expected, Tolerance};
use brace_solvers::{Solution, Solver, Status};

/// Problems where the suite's stated outcome is not what an interior-point method reaches
/// from the given start, and Ipopt 3.11 (Debian's, run on this kind of machine through its
/// C interface) reaches the same point as ipm. Each gets its own check instead.
fn ipopt_agrees_otherwise(name: &str) -> Option<fn(&Solution) -> bool> {
    match name {
        // Non-convex: from (-2, 1) Ipopt ends at the local minimum f = 4.9412293508,
        // x = (-1.22102625, 1.5); the suite states the global one (f = 0.0504).
        "hs002" => Some(|s| {
            s.status.is_success()
                && Tolerance::matches(1e-6, s.objective, 4.941_229_350_8)
                && (s.x[0] + 1.221_026_25).abs() < 1e-4
                && (s.x[1] - 1.5).abs() < 1e-6
        }),
        // Minimisers form the lattice x = (12k - 3, 16k - 4); Ipopt reaches k = -39,
        // (-471, -628), as ipm does; the suite states k = 0.
        "hs009" => Some(|s| {
            let k = (s.x[0] + 3.0) / 12.0;
            s.status.is_success()
                && Tolerance::matches(1e-6, s.objective, -0.5)
                && (k - k.round()).abs() < 1e-6
                && (s.x[1] - (16.0 * k.round() - 4.0)).abs() < 1e-4
        }),
        // No multipliers exist at the cusp optimum (1, 0): Ipopt stops "optimal" at
        // f = 0.99458, x = (1.0027, 0); ipm ends acceptable nearby.
        "hs013" => Some(|s| {
            s.status.is_success()
                && (s.objective - 1.0).abs() < 2e-2
                && s.constraint_violation < 1e-6
        }),
        _ => None,
    }
}

#[test]
fn ipm_solves_the_conformance_suite() {
    let mut failures = Vec::new();
    eprintln!(
        "{:<28} {:>4} {:>4}  {:>18} {:>5}  {:>18} {:>5}",
        "problem", "n", "m", "monotone", "iter", "adaptive", "iter"
    );
    for mut problem in testset::all() {
        let mut row = format!(
            "{:<28} {:>4} {:>4}",
            problem.name,
            problem.nlp.num_variables(),
            problem.nlp.num_constraints()
        );
        for strategy in ["monotone", "adaptive"] {
            let mut solver = IpmSolver::default();
            solver.set_option("print_level", "0").unwrap();
            solver.set_option("mu_strategy", strategy).unwrap();
            let sol = match solver.solve(problem.nlp.as_mut(), None) {
                Ok(sol) => sol,
                Err(e) => {
                    failures.push(format!("{} ({strategy}): {e}", problem.name));
                    continue;
                }
            };
            row += &format!("  {:>18} {:>5}", sol.status.as_str(), sol.iterations);
            let ok = if let Some(check) = ipopt_agrees_otherwise(&problem.name) {
                check(&sol)
            } else {
                match &problem.expected {
                    Expected::Infeasible => sol.status == Status::LocallyInfeasible,
                    Expected::Optimum { objective, x } => {
                        sol.status.is_success()
                            && Tolerance::matches(
                                problem.tolerance.objective,
                                sol.objective,
                                *objective,
                            )
                            && x.as_ref().is_none_or(|x| {
                                x.iter()
                                    .zip(&sol.x)
                                    .all(|(r, v)| Tolerance::matches(problem.tolerance.x, *v, *r))
                            })
                            && sol.constraint_violation <= 1e-6
                    }
                }
            };
            if !ok {
                failures.push(format!(
                    "{} ({strategy}): {} after {} iterations, f = {:.10e}, violation {:.2e}, expected {:?}",
                    problem.name, sol.status, sol.iterations, sol.objective, sol.constraint_violation, problem.expected
                ));
            }
        }
        eprintln!("{row}");
    }
    assert!(
        failures.is_empty(),
        "{} failures:\n{}",
        failures.len(),
        failures.join("\n")
    );
}
