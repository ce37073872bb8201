//! Every example transcribes, its assembled derivatives agree with finite differences for
//! every integrator, and it solves with ipm to the known optimum where one exists.
//! Run in release mode: `cargo test --release -p brace-dsl --test solve_examples`.

mod solve_common;

use brace_solvers::{Nlp, Status};
use solve_common::*;

const EXAMPLES: [&str; 7] = [
    "brachistochrone",
    "brachistochrone_nodes",
    "cart_pole",
    "goddard",
    "pendulum",
    "robust_two_link_arm",
    "two_link_arm",
];
const INTEGRATORS: [&str; 4] = ["euler", "backward_euler", "trapezoidal", "hermite_simpson"];

/// Gradient, Jacobian and Hessian of the NLP of every example and integrator (on a mesh
/// of 3 intervals: the assembly is the same for any N) vs central differences.
#[test]
fn derivatives_match_finite_differences_for_every_example_and_integrator() {
    for name in EXAMPLES {
        for integrator in INTEGRATORS {
            let src = with_integrator(&with_mesh(&example_source(name), 3), integrator);
            let (_, mut t) = transcribed(&src);
            let mut x0 = vec![0.0; t.nlp.num_variables()];
            t.nlp.initial_point(&mut x0);
            let x = perturbed(&t.nlp, &x0);
            let compared = finite_difference_check(&mut t.nlp, &x, 1e-5);
            assert!(compared > 0, "{name} / {integrator}");
        }
    }
}

#[test]
fn brachistochrone_time_converges_to_the_cycloid() {
    let exact = cycloid_time(2.0, 2.0, 9.81);
    let mut errors = Vec::new();
    for n in [25, 50, 100] {
        let (_, mut t) = transcribed(&with_mesh(&example_source("brachistochrone"), n));
        let s = solve(&mut t);
        assert_eq!(s.status, Status::Optimal, "N = {n}");
        let err = (s.objective - exact).abs() / exact;
        eprintln!(
            "brachistochrone N = {n}: T = {:.8} (cycloid {exact:.8}), rel. error {err:.2e}, {} iterations",
            s.objective, s.iterations
        );
        errors.push(err);
    }
    assert!(errors[2] < 0.01, "within 1% at 100 intervals: {errors:?}");
    assert!(
        errors[1] < errors[0] && errors[2] < errors[1],
        "converging: {errors:?}"
    );
}

/// Every example solves with ipm from its own initial guess (Goddard on 50 intervals;
/// see `goddard_at_100_intervals`).
#[test]
fn every_example_solves_with_ipm() {
    for name in EXAMPLES {
        let mut src = example_source(name);
        if name == "goddard" {
            src = with_mesh(&src, 50);
        }
        let (_, mut t) = transcribed(&src);
        let s = solve(&mut t);
        eprintln!(
            "{name}: {} in {} iterations, objective {:.8}, {:.3} s ({:.3} s in evaluation), violation {:.1e}",
            s.status,
            s.iterations,
            t.objective_sign * s.objective,
            s.solve_time.as_secs_f64(),
            s.eval_time.as_secs_f64(),
            s.constraint_violation
        );
        assert_eq!(s.status, Status::Optimal, "{name}");
        assert!(s.constraint_violation < 1e-6, "{name}");
    }
}

/// COPS Goddard rocket: final altitude about 1.0128 (Dolan, More and Munson 2004).
#[test]
fn goddard_reaches_the_known_altitude_on_50_intervals() {
    let (_, mut t) = transcribed(&with_mesh(&example_source("goddard"), 50));
    let s = solve(&mut t);
    assert_eq!(s.status, Status::Optimal);
    let h_final = t.objective_sign * s.objective;
    assert!((h_final - 1.0128).abs() < 2e-4, "final altitude {h_final}");
}

/// The example's 100 and 200 intervals from ipm's default options (`mu_init = 0.1`).
/// Regression: with the KKT's static constraint shift (1e-8) left in the refined system,
/// steps missed `J dx = -c` by `1e-8 dlambda`, the line search stalled at a violation of
/// about 1e-5 and the restoration ended `locally_infeasible` at 1e-4.
#[test]
fn goddard_at_100_intervals() {
    for n in [100, 200] {
        let (_, mut t) = transcribed(&with_mesh(&example_source("goddard"), n));
        let s = solve(&mut t);
        assert_eq!(s.status, Status::Optimal, "N = {n}");
        let h_final = t.objective_sign * s.objective;
        assert!(
            (h_final - 1.0128).abs() < 2e-4,
            "N = {n}: final altitude {h_final}"
        );
    }
}

/// With a smaller initial barrier (`mu_init = 1e-3`) ipm solves the example's 100
/// intervals to the known altitude.
#[test]
fn goddard_at_100_intervals_with_a_small_initial_barrier() {
    use brace_solvers::Solver;
    let (_, mut t) = transcribed(&example_source("goddard"));
    let mut solver = brace_solvers::ipm::IpmSolver::default();
    solver.set_option("print_level", "0").unwrap();
    solver.set_option("mu_init", "1e-3").unwrap();
    let s = solver.solve(&mut t.nlp, None).unwrap();
    assert_eq!(s.status, Status::Optimal);
    let h_final = t.objective_sign * s.objective;
    assert!((h_final - 1.0128).abs() < 2e-4, "final altitude {h_final}");
}

/// Variables ordered mesh point by mesh point: every constraint row touches columns of
/// one interval (two neighbouring mesh points and its unknowns) or the vars, and the
/// number of Jacobian and Hessian entries grows by the same amount per interval.
#[test]
fn structure_is_banded_and_linear_in_the_mesh() {
    for name in EXAMPLES {
        let mut counts = Vec::new();
        for n in [10, 20, 40] {
            let (_, t) = transcribed(&with_mesh(&example_source(name), n));
            let l = t.layout;
            let band = 2 * l.point() + l.nu + l.nw;
            let m = t.nlp.num_constraints();
            let (mut lo, mut hi) = (vec![usize::MAX; m], vec![0; m]);
            for (r, c) in t.nlp.jacobian_structure() {
                if c < l.vars() {
                    lo[r] = lo[r].min(c);
                    hi[r] = hi[r].max(c);
                }
            }
            for r in 0..m {
                if lo[r] != usize::MAX {
                    assert!(
                        hi[r] - lo[r] < band,
                        "{name}: row {r} spans {}..={}",
                        lo[r],
                        hi[r]
                    );
                }
            }
            for (r, c) in t.nlp.hessian_structure() {
                assert!(r >= c, "{name}: upper entry ({r}, {c})");
                assert!(
                    c >= l.vars() || r >= l.vars() || r - c < band,
                    "{name}: ({r}, {c})"
                );
            }
            counts.push((
                t.nlp.jacobian_structure().len(),
                t.nlp.hessian_structure().len(),
            ));
        }
        assert_eq!(
            counts[1].0 - counts[0].0,
            (counts[2].0 - counts[1].0) / 2,
            "{name}: {counts:?}"
        );
        assert_eq!(
            counts[1].1 - counts[0].1,
            (counts[2].1 - counts[1].1) / 2,
            "{name}: {counts:?}"
        );
    }
}

/// `brace check`'s NLP size is the transcription's, explicit or implicit dynamics alike:
/// every example under every integrator, and the implicit ANYmal model (mass-matrix
/// equations of motion: slopes become unknowns) under every integrator.
#[test]
fn check_summary_counts_what_the_transcription_builds() {
    let anymal = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../std-lib/models/anymal_kinova/base_shift.brace"
    ))
    .unwrap()
    .replace("    mesh intervals", "    mesh 2\n    integrator euler");
    let sources = EXAMPLES
        .iter()
        .map(|name| with_mesh(&example_source(name), 3))
        .chain([anymal]);
    for source in sources {
        for integrator in INTEGRATORS {
            let src = with_integrator(&source, integrator);
            let compiled = brace_dsl::compile(&src).unwrap_or_else(|e| panic!("{e}"));
            let summary = compiled.summary().unwrap();
            let (_, t) = transcribed(&src);
            assert_eq!(
                (summary.decision_variables, summary.constraints),
                (t.nlp.num_variables(), t.nlp.num_constraints()),
                "{} ({integrator})",
                summary.name
            );
        }
    }
}
