//! One runner, every backend, every problem of the conformance suite.
//!
//! Each backend must reach the known optimum of every feasible problem (within that
//! problem's tolerance, with a feasible x) and call the infeasible ones infeasible. A
//! backend whose system library is missing is skipped with a message, unless
//! `BRACE_REQUIRE_BACKENDS=1` (set by scripts/test.sh and CI), where that is a failure.
//!
//! Adding a backend is one entry in [`backends`].

use brace_solvers::ipm::IpmSolver;
use brace_solvers::ipopt::Ipopt;
use brace_solvers::nlopt::Nlopt;
use brace_solvers::testset::{self, Expected, TestProblem, Tolerance};
use brace_solvers::{IterationInfo, Nlp, Solution, Solver, Status};

/// A backend under test.
struct Backend {
    /// Label in reports (a backend may appear with several algorithms).
    label: &'static str,
    make: fn() -> Box<dyn Solver>,
    /// `Err(reason)` when the backend cannot run on this machine.
    available: fn() -> Result<(), String>,
    /// Dense methods: only problems with `is_small()`.
    small_only: bool,
    /// Tolerance of the KKT stationarity check with the returned multipliers (None: the
    /// backend returns none).
    multipliers: Option<f64>,
    /// Which problems the method applies to (MMA takes no equality constraints).
    accepts: fn(&TestProblem) -> bool,
    /// Problems this backend is known not to solve, with the reason (reported, not hidden).
    known_failures: &'static [(&'static str, &'static str)],
}

fn ipopt_available() -> Result<(), String> {
    Ipopt::unavailable_reason().map_or(Ok(()), Err)
}
fn nlopt_available() -> Result<(), String> {
    Nlopt::unavailable_reason().map_or(Ok(()), Err)
}

fn any_problem(_: &TestProblem) -> bool {
    true
}

fn no_equalities(p: &TestProblem) -> bool {
    let m = p.nlp.num_constraints();
    let (mut lo, mut hi) = (vec![0.0; m], vec![0.0; m]);
    p.nlp.constraint_bounds(&mut lo, &mut hi);
    lo.iter().zip(&hi).all(|(l, h)| l != h)
}

fn nlopt_with(algorithm: &'static str) -> Box<dyn Solver> {
    let mut s = Nlopt::new();
    s.set_option("algorithm", algorithm).unwrap();
    Box::new(s)
}

fn always_available() -> Result<(), String> {
    Ok(())
}

fn ipm_with(strategy: &'static str) -> Box<dyn Solver> {
    let mut s = IpmSolver::default();
    s.set_option("print_level", "0").unwrap();
    s.set_option("mu_strategy", strategy).unwrap();
    Box::new(s)
}

fn backends() -> Vec<Backend> {
    vec![
        Backend {
            label: "ipm-monotone",
            make: || ipm_with("monotone"),
            available: always_available,
            small_only: false,
            multipliers: Some(1e-5),
            accepts: any_problem,
            known_failures: &[],
        },
        Backend {
            label: "ipm-adaptive",
            make: || ipm_with("adaptive"),
            available: always_available,
            small_only: false,
            multipliers: Some(1e-5),
            accepts: any_problem,
            known_failures: &[],
        },
        Backend {
            label: "ipm-adaptive-quality",
            make: || {
                let mut s = IpmSolver::default();
                s.set_option("print_level", "0").unwrap();
                s.set_option("mu_strategy", "adaptive").unwrap();
                s.set_option("mu_oracle", "quality-function").unwrap();
                Box::new(s)
            },
            available: always_available,
            small_only: false,
            multipliers: Some(1e-5),
            accepts: any_problem,
            // hs013 (a degenerate cusp without KKT multipliers) was a known failure here
            // until the l1 restoration: it ends acceptable as with probing
            known_failures: &[],
        },
        Backend {
            label: "ipopt",
            make: || Box::new(Ipopt::new()),
            available: ipopt_available,
            small_only: false,
            multipliers: Some(1e-5),
            accepts: any_problem,
            known_failures: &[],
        },
        Backend {
            label: "nlopt-slsqp",
            make: || nlopt_with("slsqp"),
            available: nlopt_available,
            small_only: true,
            // SLSQP stops on its own test with x good to ~1e-5: HS-size residuals to 3e-4.
            multipliers: Some(1e-3),
            accepts: any_problem,
            known_failures: &[(
                "hs028_redundant",
                "SLSQP's least-squares subproblem stalls on linearly dependent equalities \
                 and reports convergence at a feasible, non-optimal point",
            )],
        },
        Backend {
            label: "nlopt-auglag",
            make: || nlopt_with("auglag"),
            available: nlopt_available,
            small_only: true,
            multipliers: None,
            accepts: any_problem,
            known_failures: &[
                (
                    "hs013",
                    "no KKT point: the penalty subproblems stop on roundoff near f = 0.9994",
                ),
                (
                    "infeasible_sum_of_squares",
                    "the penalty grows without end: stops at the evaluation limit, no verdict",
                ),
            ],
        },
        Backend {
            label: "nlopt-mma",
            make: || nlopt_with("mma"),
            available: nlopt_available,
            small_only: true,
            multipliers: None,
            accepts: no_equalities,
            known_failures: &[
                (
                    "hs015",
                    "MMA stops on its x tolerance at a non-optimal point (f = 441.95)",
                ),
                (
                    "hs022",
                    "MMA stops on its x tolerance at a non-optimal point (f = 2.78)",
                ),
                (
                    "hanging_chain_10",
                    "MMA stops with x accurate to ~1e-4 only (the tolerance)",
                ),
            ],
        },
    ]
}

/// `BRACE_REQUIRE_BACKENDS=1`: a missing backend fails instead of being skipped.
fn backends_required() -> bool {
    std::env::var("BRACE_REQUIRE_BACKENDS").is_ok_and(|v| v == "1")
}

/// The available backends; prints a skip line (or panics, when required) for the others.
fn runnable_backends() -> Vec<Backend> {
    let mut runnable = Vec::new();
    for b in backends() {
        match (b.available)() {
            Ok(()) => runnable.push(b),
            Err(reason) if backends_required() => {
                panic!(
                    "backend {} is required (BRACE_REQUIRE_BACKENDS=1): {reason}",
                    b.label
                )
            }
            Err(reason) => eprintln!("SKIPPED backend {}: {reason}", b.label),
        }
    }
    runnable
}

/// Why `sol` does not meet `p`'s expectation, if it does not.
fn judge(p: &mut TestProblem, sol: &Solution, multipliers: Option<f64>) -> Option<String> {
    match &p.expected {
        Expected::Infeasible => (sol.status != Status::LocallyInfeasible)
            .then(|| format!("status {} (expected locally_infeasible)", sol.status)),
        Expected::Optimum { objective, x } => {
            if !sol.status.is_success() {
                return Some(format!("status {} (f = {:.9})", sol.status, sol.objective));
            }
            if !Tolerance::matches(p.tolerance.objective, sol.objective, *objective) {
                return Some(format!(
                    "f = {:.10}, expected {objective:.10}",
                    sol.objective
                ));
            }
            if sol.constraint_violation > 1e-6 {
                return Some(format!(
                    "constraint violation {:.2e}",
                    sol.constraint_violation
                ));
            }
            if let Some(x_star) = x {
                let worst = sol
                    .x
                    .iter()
                    .zip(x_star)
                    .enumerate()
                    .find(|(_, (v, r))| !Tolerance::matches(p.tolerance.x, **v, **r));
                if let Some((j, (v, r))) = worst {
                    return Some(format!("x[{j}] = {v:.8}, expected {r:.8}"));
                }
            }
            if let Some(tol) = multipliers.filter(|_| p.category != testset::Category::Degenerate) {
                let r = stationarity(p.nlp.as_mut(), sol);
                if r > tol {
                    return Some(format!(
                        "KKT stationarity residual {r:.2e} with returned multipliers"
                    ));
                }
            }
            None
        }
    }
}

/// `max |grad f + J' lambda - z_l + z_u|`, relative to `1 + max |grad f|`.
fn stationarity(nlp: &mut dyn Nlp, sol: &Solution) -> f64 {
    let n = nlp.num_variables();
    let mut r = vec![0.0; n];
    nlp.gradient(&sol.x, &mut r).unwrap();
    let scale = 1.0 + r.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let pattern = nlp.jacobian_structure();
    let mut values = vec![0.0; pattern.len()];
    nlp.jacobian_values(&sol.x, &mut values).unwrap();
    for (&(i, j), v) in pattern.iter().zip(&values) {
        r[j] += sol.lambda[i] * v;
    }
    for (j, r) in r.iter_mut().enumerate() {
        *r += sol.z_u[j] - sol.z_l[j];
    }
    r.iter().fold(0.0f64, |a, v| a.max(v.abs())) / scale
}

#[test]
fn every_backend_solves_the_suite() {
    let mut failures = Vec::new();
    let mut report = Vec::new();
    for backend in runnable_backends() {
        let mut solved = 0;
        let mut total = 0;
        for mut p in testset::all() {
            if (backend.small_only && !p.is_small()) || !(backend.accepts)(&p) {
                continue;
            }
            total += 1;
            let mut solver = (backend.make)();
            let verdict = match solver.solve(p.nlp.as_mut(), None) {
                Err(e) => Some(format!("error: {e}")),
                Ok(sol) => {
                    report.push(format!(
                        "{:<12} {:<28} {:<20} iter {:>4}  f = {:>16.9e}",
                        backend.label, p.name, sol.status, sol.iterations, sol.objective
                    ));
                    judge(&mut p, &sol, backend.multipliers)
                }
            };
            let known = backend
                .known_failures
                .iter()
                .find(|(name, _)| *name == p.name);
            match (verdict, known) {
                (None, None) => solved += 1,
                (None, Some(_)) => failures.push(format!(
                    "{} {}: listed as a known failure but now passes; remove it from the list",
                    backend.label, p.name
                )),
                (Some(why), Some((_, reason))) => {
                    eprintln!(
                        "KNOWN FAILURE {} {}: {why} ({reason})",
                        backend.label, p.name
                    )
                }
                (Some(why), None) => failures.push(format!("{} {}: {why}", backend.label, p.name)),
            }
        }
        eprintln!("{}: {solved}/{total} problems solved", backend.label);
    }
    eprintln!("{}", report.join("\n"));
    assert!(
        failures.is_empty(),
        "{} failures:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

/// Sparse backends on large instances of the banded problems (n = 6,002 and 3,998).
#[test]
fn sparse_backends_solve_the_large_banded_problems() {
    let mut failures = Vec::new();
    for backend in runnable_backends().iter().filter(|b| !b.small_only) {
        for mut p in [
            testset::double_integrator(2000),
            testset::hanging_chain(2000),
        ] {
            let sol = (backend.make)().solve(p.nlp.as_mut(), None);
            let verdict = match sol {
                Err(e) => Some(format!("error: {e}")),
                Ok(sol) => judge(&mut p, &sol, backend.multipliers),
            };
            if let Some(why) = verdict {
                failures.push(format!("{} {}: {why}", backend.label, p.name));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The iteration callback sees progress and can stop the solve.
#[test]
fn every_backend_stops_when_the_callback_says_so() {
    for backend in runnable_backends() {
        let mut p = testset::all()
            .into_iter()
            .find(|p| (backend.accepts)(p) && p.name != "hs004")
            .unwrap();
        let mut seen = Vec::new();
        let mut stop_after_two = |info: &IterationInfo| {
            seen.push(info.objective);
            seen.len() < 3
        };
        let sol = (backend.make)()
            .solve(p.nlp.as_mut(), Some(&mut stop_after_two))
            .unwrap();
        assert_eq!(sol.status, Status::UserStop, "{}", backend.label);
        assert_eq!(seen.len(), 3, "{}: callback calls", backend.label);
        assert!(
            seen.iter().all(|f| f.is_finite()),
            "{}: {seen:?}",
            backend.label
        );
    }
}

/// Unknown options are errors, never ignored.
#[test]
fn every_backend_rejects_an_unknown_option() {
    for backend in runnable_backends() {
        let mut solver = (backend.make)();
        let mut p = testset::by_name("hs043").unwrap();
        let result = solver
            .set_option("no_such_option_xyz", "1")
            .and_then(|_| solver.solve(p.nlp.as_mut(), None));
        assert!(
            result.is_err(),
            "{}: unknown option accepted",
            backend.label
        );
    }
}

/// The problem of `inner`, started from a given primal-dual point.
struct WarmStarted<'a> {
    inner: &'a mut dyn Nlp,
    x: Vec<f64>,
    lambda: Vec<f64>,
    z_l: Vec<f64>,
    z_u: Vec<f64>,
}

impl<'a> WarmStarted<'a> {
    /// `inner` started from `solution`'s primal-dual point.
    fn at(inner: &'a mut dyn Nlp, solution: &Solution) -> Self {
        WarmStarted {
            inner,
            x: solution.x.clone(),
            lambda: solution.lambda.clone(),
            z_l: solution.z_l.clone(),
            z_u: solution.z_u.clone(),
        }
    }
}

impl Nlp for WarmStarted<'_> {
    fn num_variables(&self) -> usize {
        self.inner.num_variables()
    }
    fn num_constraints(&self) -> usize {
        self.inner.num_constraints()
    }
    fn variable_bounds(&self, x_l: &mut [f64], x_u: &mut [f64]) {
        self.inner.variable_bounds(x_l, x_u)
    }
    fn constraint_bounds(&self, g_l: &mut [f64], g_u: &mut [f64]) {
        self.inner.constraint_bounds(g_l, g_u)
    }
    fn initial_point(&self, x: &mut [f64]) {
        x.copy_from_slice(&self.x)
    }
    fn initial_multipliers(&self, lambda: &mut [f64], z_l: &mut [f64], z_u: &mut [f64]) -> bool {
        lambda.copy_from_slice(&self.lambda);
        z_l.copy_from_slice(&self.z_l);
        z_u.copy_from_slice(&self.z_u);
        true
    }
    fn objective(&mut self, x: &[f64]) -> Result<f64, brace_solvers::EvalError> {
        self.inner.objective(x)
    }
    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), brace_solvers::EvalError> {
        self.inner.gradient(x, g)
    }
    fn constraints(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), brace_solvers::EvalError> {
        self.inner.constraints(x, g)
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        self.inner.jacobian_structure()
    }
    fn jacobian_values(
        &mut self,
        x: &[f64],
        v: &mut [f64],
    ) -> Result<(), brace_solvers::EvalError> {
        self.inner.jacobian_values(x, v)
    }
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        self.inner.hessian_structure()
    }
    fn hessian_values(
        &mut self,
        x: &[f64],
        sigma: f64,
        lambda: &[f64],
        v: &mut [f64],
    ) -> Result<(), brace_solvers::EvalError> {
        self.inner.hessian_values(x, sigma, lambda, v)
    }
}

/// Ipopt started from its own primal-dual optimum (warm_start_init_point, set because the
/// problem gives multipliers) needs far fewer iterations than cold, and stays there.
#[test]
fn ipopt_warm_start_uses_the_given_multipliers() {
    if runnable_backends().iter().all(|b| b.label != "ipopt") {
        return;
    }
    let mut p = testset::by_name("hs071").unwrap();
    let cold = Ipopt::new().solve(p.nlp.as_mut(), None).unwrap();
    let mut warm_nlp = WarmStarted::at(p.nlp.as_mut(), &cold);
    let mut solver = Ipopt::new();
    for (k, v) in [
        ("warm_start_bound_push", "1e-9"),
        ("warm_start_mult_bound_push", "1e-9"),
    ] {
        solver.set_option(k, v).unwrap();
    }
    solver.set_option("mu_init", "1e-9").unwrap();
    let warm = solver.solve(&mut warm_nlp, None).unwrap();
    assert_eq!(warm.status, Status::Optimal);
    assert!(
        warm.iterations * 2 < cold.iterations,
        "warm start took {} iterations, cold {}",
        warm.iterations,
        cold.iterations
    );
    assert!((warm.objective - cold.objective).abs() < 1e-7);
    for (a, b) in warm.lambda.iter().zip(&cold.lambda) {
        assert!((a - b).abs() < 1e-5 * (1.0 + b.abs()), "lambda {a} vs {b}");
    }
}

/// ipm re-started from its own primal-dual optimum of each feasible problem of the suite,
/// with a small initial barrier, ends in at most max(5, a third of the cold start's)
/// iterations, at the same objective.
#[test]
fn ipm_warm_starts_from_each_optimum_in_a_few_iterations() {
    let mut failures = Vec::new();
    let mut rows = Vec::new();
    for mut p in testset::all() {
        if matches!(p.expected, Expected::Infeasible) {
            continue;
        }
        let mut solver = IpmSolver::default();
        solver.set_option("print_level", "0").unwrap();
        let cold = solver.solve(p.nlp.as_mut(), None).unwrap();
        if !cold.status.is_success() {
            continue;
        }
        let mut warm_nlp = WarmStarted::at(p.nlp.as_mut(), &cold);
        solver.set_option("mu_init", "1e-9").unwrap();
        let warm = solver.solve(&mut warm_nlp, None).unwrap();
        let bound = 5.max(cold.iterations / 3);
        rows.push(format!(
            "{:<28} cold {:>4}  warm {:>4} {}",
            p.name, cold.iterations, warm.iterations, warm.status
        ));
        let scale = 1.0 + cold.objective.abs();
        if !warm.status.is_success()
            || warm.iterations > bound
            || (warm.objective - cold.objective).abs() > 1e-6 * scale
        {
            failures.push(format!(
                "{}: warm {} in {} iterations (bound {bound}), f {} against {}",
                p.name, warm.status, warm.iterations, warm.objective, cold.objective
            ));
        }
    }
    eprintln!("{}", rows.join("\n"));
    assert!(rows.len() > 10, "too few problems ran");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
