//! The hard set of issue 13 (`tests/inputs/hard/`): infeasible, degenerate, unbounded and
//! badly scaled problems. Each asserts ipm's status and an iteration bound (with the default
//! monotone barrier rule and with the quality-function oracle); where Ipopt is
//! installed it is solved too, and the table of both iteration counts is printed
//! (`cargo test --release --workspace --test solve_hard -- --nocapture`).
//! `BRACE_REQUIRE_BACKENDS=1` makes a missing Ipopt a failure.

mod solve_common;

use brace_solvers::ipm::IpmSolver;
use brace_solvers::ipopt::Ipopt;
use brace_solvers::{Solution, Solver, Status};
use solve_common::transcribed;

/// What ipm must report on one problem.
#[derive(Clone, Copy)]
struct Case {
    file: &'static str,
    status: &'static [Status],
    max_iterations: usize,
    /// The objective ipm must reach (relative 1e-4), for the solvable ones.
    objective: Option<f64>,
    /// Other statuses and iteration bound with the quality-function oracle.
    quality_function: Option<(&'static [Status], usize)>,
}

const CASES: &[Case] = &[
    Case {
        file: "bryson_path_infeasible",
        status: &[Status::LocallyInfeasible],
        max_iterations: 80,
        objective: None,
        quality_function: None,
    },
    Case {
        file: "bryson_bound_infeasible",
        status: &[Status::LocallyInfeasible],
        max_iterations: 80,
        objective: None,
        quality_function: None,
    },
    Case {
        file: "path_vs_dynamics",
        status: &[Status::LocallyInfeasible],
        max_iterations: 30,
        objective: None,
        quality_function: None,
    },
    Case {
        file: "contradicting_equalities",
        status: &[Status::LocallyInfeasible],
        max_iterations: 30,
        objective: None,
        quality_function: None,
    },
    Case {
        file: "redundant_equalities",
        status: &[Status::Optimal],
        max_iterations: 10,
        // the discrete optimum of the 40-interval double integrator (continuous: 12)
        objective: Some(12.0075046904),
        quality_function: None,
    },
    Case {
        file: "complementarity_pair",
        status: &[Status::Optimal],
        // 25 (Ipopt 30) since the pivot shift; 245 with the constraint shift it replaced
        max_iterations: 45,
        objective: Some(14.0296752),
        // 186 (185 before the pivot shift)
        quality_function: Some((&[Status::Optimal, Status::Acceptable], 200)),
    },
    Case {
        file: "badly_scaled",
        status: &[Status::Optimal],
        // 12 (Ipopt 9) since the pivot shift, 22 before
        max_iterations: 20,
        // the same discrete optimum as redundant_equalities (ipm's optimal point is 9e-5
        // above it relatively: its scaled dual tolerance, under the 1e-4 asked here)
        objective: Some(12.0075046904),
        quality_function: None,
    },
    Case {
        file: "unbounded",
        status: &[Status::Unbounded],
        max_iterations: 60,
        objective: None,
        quality_function: None,
    },
];

/// In the folder, printed against Ipopt, but not asserted: ipm still gets it wrong.
/// (`badly_scaled` was one until the l1 restoration.)
const KNOWN_GAPS: &[&str] = &[];

fn source(file: &str) -> String {
    let path = format!(
        "{}/../tests/inputs/hard/{file}.brace",
        env!("CARGO_MANIFEST_DIR")
    );
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn solve(file: &str, mut solver: Box<dyn Solver>) -> Solution {
    let (_, mut t) = transcribed(&source(file));
    solver.solve(&mut t.nlp, None).expect("solver starts")
}

fn ipm() -> Box<dyn Solver> {
    ipm_with(&[])
}

fn ipm_with(options: &[(&str, &str)]) -> Box<dyn Solver> {
    let mut s = IpmSolver::default();
    s.set_option("print_level", "0").unwrap();
    for (k, v) in options {
        s.set_option(k, v).unwrap();
    }
    Box::new(s)
}

fn ipopt() -> Option<Box<dyn Solver>> {
    if let Some(reason) = Ipopt::unavailable_reason() {
        if std::env::var("BRACE_REQUIRE_BACKENDS").as_deref() == Ok("1") {
            panic!("BRACE_REQUIRE_BACKENDS=1 but Ipopt is unavailable: {reason}");
        }
        eprintln!("Ipopt unavailable ({reason}): ipm only");
        return None;
    }
    let mut s = Ipopt::new();
    s.set_option("print_level", "0").unwrap();
    Some(Box::new(s))
}

#[test]
fn ipm_reports_the_hard_set_truthfully_within_its_iteration_bounds() {
    let mut failures = Vec::new();
    eprintln!(
        "{:<26} {:>20} {:>5} | {:>20} {:>5} | ratio",
        "problem", "ipm", "iter", "ipopt", "iter"
    );
    let files = CASES
        .iter()
        .map(|c| c.file)
        .chain(KNOWN_GAPS.iter().copied());
    for file in files {
        let ours = solve(file, ipm());
        let theirs = ipopt().map(|s| solve(file, s));
        match &theirs {
            Some(t) => eprintln!(
                "{file:<26} {:>20} {:>5} | {:>20} {:>5} | {:.2}",
                ours.status.as_str(),
                ours.iterations,
                t.status.as_str(),
                t.iterations,
                ours.iterations as f64 / t.iterations.max(1) as f64
            ),
            None => eprintln!(
                "{file:<26} {:>20} {:>5}",
                ours.status.as_str(),
                ours.iterations
            ),
        }
        let Some(case) = CASES.iter().find(|c| c.file == file) else {
            continue;
        };
        check(case, &ours, &mut failures);
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

/// The quality-function oracle of adaptive mode meets the same statuses and bounds (it
/// did not before the l1 restoration: `bryson_path_infeasible` took 1303 iterations).
#[test]
fn the_quality_function_oracle_reports_the_hard_set_truthfully_too() {
    let options = [
        ("mu_strategy", "adaptive"),
        ("mu_oracle", "quality-function"),
    ];
    let mut failures = Vec::new();
    for case in CASES {
        let case = &match case.quality_function {
            Some((status, max_iterations)) => Case {
                status,
                max_iterations,
                ..*case
            },
            None => *case,
        };
        let ours = solve(case.file, ipm_with(&options));
        eprintln!(
            "{:<26} {:>20} {:>5}",
            case.file,
            ours.status.as_str(),
            ours.iterations
        );
        check(case, &ours, &mut failures);
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

/// Tolerances below the default reach `optimal` where the arithmetic allows it: the
/// barrier parameter's floor follows `tol`. Before, mu stopped at 1e-11 and these ended
/// `stalled` (the robust hover, at rho = 10.37999988) or `acceptable` (cart_pole, 27
/// iterations; two_link_arm, 42-48). Tolerances the arithmetic cannot reach end
/// `acceptable` at the optimum, where the line search first fails: before, a
/// restoration walked away from it (the hover at 1e-15: max_iterations, 10.37965).
#[test]
fn tight_tolerances_end_optimal_at_the_optimum() {
    let examples = |file: &str| {
        let path = format!("{}/../examples/{file}.brace", env!("CARGO_MANIFEST_DIR"));
        std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
    };
    // (source, the optimum, iteration bound): the hover's radius by hand, the examples'
    // optima as ipm and Ipopt reach them at the default tolerance (solve_examples.rs).
    let cases = [
        (
            "robust_hover_box",
            source("robust_hover_box"),
            // maximised: the NLP minimises -rho
            Some(-10.38),
            45,
        ),
        ("cart_pole", examples("cart_pole"), None, 40),
        ("two_link_arm", examples("two_link_arm"), None, 70),
    ];
    let mut failures = Vec::new();
    for (name, text, known, bound) in cases {
        let (_, mut t) = transcribed(&text);
        let reference = ipm().solve(&mut t.nlp, None).expect("solver starts");
        assert_eq!(
            reference.status,
            Status::Optimal,
            "{name} at the default tol"
        );
        let optimum = known.unwrap_or(reference.objective);
        for (tol, status) in [
            ("1e-11", Status::Optimal),
            ("1e-12", Status::Optimal),
            ("1e-15", Status::Acceptable),
            ("1e-20", Status::Acceptable),
        ] {
            let (_, mut t) = transcribed(&text);
            let sol = ipm_with(&[("tol", tol)])
                .solve(&mut t.nlp, None)
                .expect("solver starts");
            eprintln!(
                "{name} tol {tol}: {} after {} iterations, {}",
                sol.status, sol.iterations, sol.objective
            );
            if sol.status != status
                || sol.iterations > bound
                || (sol.objective - optimum).abs() > 1e-7 * optimum.abs().max(1.0)
            {
                failures.push(format!(
                    "{name} tol {tol}: {} after {} iterations at {} (optimum {optimum})",
                    sol.status, sol.iterations, sol.objective
                ));
            }
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

/// Status, iteration bound and objective of one solve against its case.
fn check(case: &Case, ours: &Solution, failures: &mut Vec<String>) {
    let file = case.file;
    if !case.status.contains(&ours.status) {
        failures.push(format!(
            "{file}: {} (expected {:?})",
            ours.status, case.status
        ));
    }
    if ours.iterations > case.max_iterations {
        failures.push(format!(
            "{file}: {} iterations > {}",
            ours.iterations, case.max_iterations
        ));
    }
    if let Some(f) = case.objective
        && (ours.objective - f).abs() > 1e-4 * f.abs().max(1.0)
    {
        failures.push(format!(
            "{file}: objective {} (expected {f})",
            ours.objective
        ));
    }
    // A feasible end point is never called infeasible.
    if ours.status == Status::LocallyInfeasible {
        assert!(ours.constraint_violation > 1e-4, "{file}");
    }
}
