//! ipm's feasibility restoration (the l1 problem of Waechter & Biegler 2006, section 3.3)
//! on two small problems: one infeasible, whose verdict must be a minimiser of the l1
//! violation (not of the squared one), and one whose barrier iteration fails at the start
//! and must recover to the optimum. Every barrier strategy; the callback counts the
//! restoration's iterations. Run with `--release`.

use brace_solvers::ipm::IpmSolver;
mod ipm_common;

use brace_solvers::{IterationInfo, Solution, Solver, Status};
use ipm_common::{Dense, INF};

/// Solves with each barrier strategy; returns the solution and the number of iterations
/// the callback saw in restoration, and whether two successive rows were identical.
fn solve_each(make: fn() -> Dense) -> Vec<(String, Solution, usize)> {
    let strategies: [&[(&str, &str)]; 3] = [
        &[("mu_strategy", "monotone")],
        &[("mu_strategy", "adaptive")],
        &[
            ("mu_strategy", "adaptive"),
            ("mu_oracle", "quality-function"),
        ],
    ];
    strategies
        .iter()
        .map(|options| {
            let mut solver = IpmSolver::default();
            solver.set_option("print_level", "0").unwrap();
            for (k, v) in options.iter() {
                solver.set_option(k, v).unwrap();
            }
            let mut restoration = 0;
            let mut last: Option<IterationInfo> = None;
            let mut repeats = 0;
            let mut callback = |info: &IterationInfo| {
                restoration += info.restoration as usize;
                if let Some(l) = last
                    && (l.objective, l.inf_pr, l.inf_du, l.step_norm)
                        == (info.objective, info.inf_pr, info.inf_du, info.step_norm)
                {
                    repeats += 1;
                }
                last = Some(*info);
                true
            };
            let sol = solver.solve(&mut make(), Some(&mut callback)).unwrap();
            let label = format!("{options:?}");
            eprintln!(
                "{label}: {} in {} iterations ({restoration} in restoration)",
                sol.status, sol.iterations
            );
            assert!(repeats <= 3, "{label}: {repeats} identical rows in a row");
            (label, sol, restoration)
        })
        .collect()
}

/// `x = 0`, `x = 1`, `x = 1` with `min x^2`: infeasible. The l1 violation
/// `|x| + 2 |x - 1|` is least at the median, x = 1 (violation 1); the squared violation
/// `x^2 + 2 (x - 1)^2` at x = 2/3. The verdict must come from the l1 restoration.
fn contradicting_rows() -> Dense {
    Dense {
        nan_evaluations: 0,
        multipliers: None,
        upper_triangle: false,
        n: 1,
        m: 3,
        x_l: vec![-INF],
        x_u: vec![INF],
        g_l: vec![0.0, 1.0, 1.0],
        g_u: vec![0.0, 1.0, 1.0],
        x0: vec![-0.5],
        f: |x| x[0] * x[0],
        grad: |x, g| g[0] = 2.0 * x[0],
        g: |x, g| g.fill(x[0]),
        jac: |_, j| j.fill(1.0),
        hess: |_, s, _, h| h[0] = 2.0 * s,
    }
}

#[test]
fn an_infeasible_problem_ends_at_a_minimiser_of_the_l1_violation_in_few_iterations() {
    for (label, sol, restoration) in solve_each(contradicting_rows) {
        assert_eq!(sol.status, Status::LocallyInfeasible, "{label}");
        assert!(
            restoration > 0,
            "{label}: the verdict comes from the restoration"
        );
        assert!((sol.x[0] - 1.0).abs() < 1e-5, "{label}: x = {}", sol.x[0]);
        assert!(
            sol.iterations <= 40,
            "{label}: {} iterations",
            sol.iterations
        );
        assert!((sol.constraint_violation - 1.0).abs() < 1e-5, "{label}");
    }
}

/// Waechter & Biegler's example (Math. Prog. 88, 2000) on which interior-point methods
/// with line searches can fail to converge: `min x1` s.t. `x1^2 - x2 - 1 = 0`,
/// `x1 - x3 - 1/2 = 0`, `x2, x3 >= 0`, from (-2, 1, 1). The Newton steps from there run
/// into the bounds at once, so the barrier iteration needs the restoration phase; the
/// solution is (1, 0, 1/2).
fn waechter_biegler() -> Dense {
    Dense {
        nan_evaluations: 0,
        multipliers: None,
        upper_triangle: false,
        n: 3,
        m: 2,
        x_l: vec![-INF, 0.0, 0.0],
        x_u: vec![INF; 3],
        g_l: vec![1.0, 0.5],
        g_u: vec![1.0, 0.5],
        x0: vec![-2.0, 1.0, 1.0],
        f: |x| x[0],
        grad: |_, g| g.copy_from_slice(&[1.0, 0.0, 0.0]),
        g: |x, g| {
            g[0] = x[0] * x[0] - x[1];
            g[1] = x[0] - x[2];
        },
        jac: |x, j| j.copy_from_slice(&[2.0 * x[0], -1.0, 0.0, 1.0, 0.0, -1.0]),
        hess: |_, _, l, h| {
            h.fill(0.0);
            h[0] = 2.0 * l[0];
        },
    }
}

#[test]
fn a_problem_that_needs_the_restoration_recovers_to_the_optimum() {
    for (label, sol, restoration) in solve_each(waechter_biegler) {
        assert_eq!(sol.status, Status::Optimal, "{label}");
        assert!(restoration > 0, "{label}: the restoration was needed");
        for (x, want) in sol.x.iter().zip([1.0, 0.0, 0.5]) {
            assert!((x - want).abs() < 1e-6, "{label}: x = {:?}", sol.x);
        }
        assert!(
            sol.iterations <= 60,
            "{label}: {} iterations",
            sol.iterations
        );
    }
}
