//! Transcribed problems with closed-form optima, and the equivalence of the explicit and
//! implicit forms of the same dynamics. Release mode:
//! `cargo test --release -p brace-dsl --test solve_known_optima`.

mod solve_common;

use brace_solvers::Status;
use solve_common::*;

/// Double integrator `x'' = u` from rest at 0 to rest at `d` in time `T`, minimising
/// `integral(u^2)`: the optimum is `12 d^2 / T^3` (u linear in t).
fn double_integrator(
    integrator: &str,
    intervals: usize,
    d: f64,
    horizon: f64,
    implicit: bool,
) -> String {
    let dynamics = if implicit {
        "der(x[0]) == x[1]\n        2 * der(x[1]) - 2 * u == 0"
    } else {
        "der(x) == [x[1], u]"
    };
    format!(
        "problem di {{
    horizon {horizon}
    mesh {intervals}
    integrator {integrator}
    state x: vec[2] init linspace([0, 0], [{d}, 0])
    control u: real init 0
    dynamics {{
        {dynamics}
    }}
    at start: x == [0, 0]
    at end: x == [{d}, 0]
    minimize integral(u^2)
}}"
    )
}

#[test]
fn double_integrator_effort_matches_the_closed_form() {
    let (d, horizon) = (1.5, 2.0);
    let exact = 12.0 * d * d / (horizon * horizon * horizon);
    // Relative tolerances at 100 intervals (the discretisation error of piecewise-constant
    // controls, measured 1.0e-4 for every integrator).
    for (integrator, tol) in [
        ("euler", 1e-3),
        ("backward_euler", 1e-3),
        ("trapezoidal", 1e-3),
        ("hermite_simpson", 1e-3),
    ] {
        for implicit in [false, true] {
            let (_, mut t) = transcribed(&double_integrator(integrator, 100, d, horizon, implicit));
            let s = solve(&mut t);
            assert_eq!(s.status, Status::Optimal, "{integrator}");
            let err = (s.objective - exact).abs() / exact;
            eprintln!(
                "double integrator {integrator} (implicit {implicit}): {:.8} vs {exact:.8}, rel. error {err:.2e}, {} iterations",
                s.objective, s.iterations
            );
            assert!(err < tol, "{integrator}: {} vs {exact}", s.objective);
        }
    }
}

/// The pendulum written with `der(omega)` explicit and in the example's implicit form
/// `m l^2 der(omega) == ...` has the same discrete optimum for every integrator.
#[test]
fn implicit_and_explicit_dynamics_give_the_same_optimum() {
    // On the example's 80 intervals: with 40 or fewer, backward Euler's numerical damping
    // leaves the weak torque unable to swing the pendulum up (both forms end infeasible).
    let implicit = example_source("pendulum");
    let explicit = edit(
        &implicit,
        "m * l^2 * der(omega) == u - m * g * l * sin(theta) - b * omega",
        "der(omega) == (u - m * g * l * sin(theta) - b * omega) / (m * l^2)",
    );
    for integrator in ["euler", "backward_euler", "trapezoidal", "hermite_simpson"] {
        let (_, mut ti) = transcribed(&with_integrator(&implicit, integrator));
        let (_, mut te) = transcribed(&with_integrator(&explicit, integrator));
        assert!(ti.implicit && !te.implicit);
        let (si, se) = (solve(&mut ti), solve(&mut te));
        assert_eq!(si.status, Status::Optimal, "{integrator} implicit");
        assert_eq!(se.status, Status::Optimal, "{integrator} explicit");
        eprintln!(
            "pendulum {integrator}: implicit {:.10} ({} it), explicit {:.10} ({} it)",
            si.objective, si.iterations, se.objective, se.iterations
        );
        assert!(
            (si.objective - se.objective).abs() <= 1e-6 * se.objective.abs(),
            "{integrator}: {} vs {}",
            si.objective,
            se.objective
        );
    }
}

/// Maximising `final(x)` with `der(x) == u`, `u in [-1, 1]` over T = 2 reaches x = 2; the
/// reported objective is in the user's sense.
#[test]
fn maximize_reports_the_users_objective() {
    let src = "problem hop {
    horizon 2
    mesh 10
    state x: real
    control u: real in [-1, 1] init 0
    dynamics { der(x) == u }
    at start: x == 0
    maximize final(x) - 0.5 * sum(u^2) * 0
}";
    let (model, mut t) = transcribed(src);
    let s = solve(&mut t);
    assert_eq!(s.status, Status::Optimal);
    assert!(
        (t.objective_sign * s.objective - 2.0).abs() < 1e-6,
        "{}",
        s.objective
    );
    let traj = t.trajectory(&model, &s.x);
    assert!((traj.states[0].values[10][0] - 2.0).abs() < 1e-6);
    assert!((traj.times[10] - 2.0).abs() < 1e-12);
}
