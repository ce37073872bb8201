//! The `linear_solver` option of ipm: the dense Bunch-Kaufman factorisation (`dense`) and
//! faer's sparse LDL^T (`ldl`, the default) lead to the same answer on every small problem
//! of the conformance suite, and to the same iterations on all but a few listed ones; an
//! unknown value is refused with the valid ones named. Run with `--release`.

use brace_solvers::ipm::IpmSolver;
use brace_solvers::testset::{self, TestProblem, Tolerance};
use brace_solvers::{Solution, SolveError, Solver};

/// Problems on which the two take different paths, all fewer iterations with `dense`:
/// their KKT matrix is nonsingular, but the sparse LDL^T, which does not pivot, meets a
/// zero pivot in its fill-reducing order and reports it singular; Bunch-Kaufman pivots
/// past it. The inertia correction's pivot shift gets the sparse LDL^T through such
/// pivots (hs028 3 -> 1, hs048 2 -> 1 iterations with it, as dense and Ipopt), but not
/// where the pivot-shifted matrix first shows negative curvature, after which the
/// constraint block is shifted as before: hs006 10 (dense 5), hs027 59 (dense 56; Ipopt
/// 5, 56). (hs026 took 24 with `ldl` against 25 while its pivot-shifted solves that did
/// not refine to 1e-10 of their right-hand side were rejected; the retry that confirms
/// them gives dense's path.)
const PIVOTING_DIFFERS: &[&str] = &["hs006", "hs027"];

fn solve(p: &mut TestProblem, linear_solver: &str) -> Solution {
    let mut solver = IpmSolver::default();
    solver.set_option("print_level", "0").unwrap();
    solver.set_option("linear_solver", linear_solver).unwrap();
    solver.solve(p.nlp.as_mut(), None).unwrap()
}

fn factorisations(s: &Solution) -> usize {
    s.linear_algebra.as_ref().map_or(0, |l| l.factorizations)
}

#[test]
fn dense_and_sparse_factorisations_reach_the_same_answer_by_the_same_path() {
    let mut compared = 0;
    let mut same_path = 0;
    let mut failures = Vec::new();
    for mut p in testset::all() {
        if !p.is_small() {
            continue;
        }
        let sparse = solve(&mut p, "ldl");
        let mut p = testset::by_name(&p.name).unwrap();
        let dense = solve(&mut p, "dense");
        compared += 1;
        let tol = p.tolerance;
        let x_agrees = sparse
            .x
            .iter()
            .zip(&dense.x)
            .all(|(s, d)| Tolerance::matches(tol.x, *d, *s));
        let f_agrees = Tolerance::matches(tol.objective, dense.objective, sparse.objective)
            || (sparse.objective.is_nan() && dense.objective.is_nan());
        eprintln!(
            "{:<28} ldl {} in {:>3} ({:>2} factorisations), dense {} in {:>3} ({:>2})",
            p.name,
            sparse.status,
            sparse.iterations,
            factorisations(&sparse),
            dense.status,
            dense.iterations,
            factorisations(&dense)
        );
        let listed = PIVOTING_DIFFERS.contains(&p.name.as_str());
        let path_ok = if listed {
            dense.iterations < sparse.iterations
        } else {
            dense.iterations == sparse.iterations
        };
        same_path += usize::from(!listed && path_ok);
        if sparse.status != dense.status || !x_agrees || !f_agrees || !path_ok {
            failures.push(format!(
                "{}: ldl {} in {} (f {}), dense {} in {} (f {}){}",
                p.name,
                sparse.status,
                sparse.iterations,
                sparse.objective,
                dense.status,
                dense.iterations,
                dense.objective,
                if listed {
                    " (listed: dense should need fewer)"
                } else {
                    ""
                }
            ));
        }
    }
    assert!(compared >= 40, "only {compared} small problems");
    assert!(
        same_path >= compared - PIVOTING_DIFFERS.len(),
        "{same_path}"
    );
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn an_unknown_linear_solver_names_the_valid_ones() {
    let mut solver = IpmSolver::default();
    let Err(SolveError::InvalidOption(message)) = solver.set_option("linear_solver", "ma27") else {
        panic!("ma27 accepted");
    };
    assert!(
        message.contains("ma27") && message.contains("`ldl`") && message.contains("`dense`"),
        "{message}"
    );
    assert!(solver.set_option("linear_solver", "dense").is_ok());
    assert!(solver.set_option("linear_solver", "ldl").is_ok());
}

/// A problem too large for the dense matrix is refused before the iteration, with the
/// alternative named (a 30,002-variable double integrator: 60,000 KKT unknowns).
#[test]
fn the_dense_solver_refuses_a_large_problem() {
    let mut p = testset::double_integrator(10_000);
    let mut solver = IpmSolver::default();
    solver.set_option("print_level", "0").unwrap();
    solver.set_option("linear_solver", "dense").unwrap();
    let Err(SolveError::InvalidProblem(message)) = solver.solve(p.nlp.as_mut(), None) else {
        panic!("solved with a dense matrix of order 60,000");
    };
    assert!(message.contains("linear_solver = ldl"), "{message}");
}
