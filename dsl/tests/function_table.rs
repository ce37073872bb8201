//! One notion of what can be solved: every function the checker accepts (the one table,
//! `check::function_names`) is transcribed and solved in a tiny problem, where the NLP's
//! gradient, Jacobian and Hessian match central differences; a function added to the
//! table without a case here fails the test, and a name outside it does not check.
//!
//! Release mode: `cargo test --release -p brace-dsl --test function_table`.

mod solve_common;

use brace_dsl::check::function_names;
use brace_solvers::{Nlp, Status};
use solve_common::{finite_difference_check, perturbed, solve, transcribed};

/// An expression calling `name` on the state `x: vec[2]` (within [-0.8, 0.8]) and the
/// control `u: vec[2]`, inside the function's domain and away from its kinks.
fn case(name: &str) -> Option<&'static str> {
    Some(match name {
        "sin" => "sin(x)",
        "cos" => "cos(x)",
        "tan" => "tan(x)",
        "asin" => "asin(x)",
        "acos" => "acos(x)",
        "atan" => "atan(2 * x)",
        "sinh" => "sinh(x)",
        "cosh" => "cosh(x)",
        "tanh" => "tanh(2 * x)",
        "exp" => "exp(x)",
        "log" => "log(x + 1)",
        "sqrt" => "sqrt(x + 1)",
        "abs" => "abs(x - 2)",
        // Both signs of x near the y axis, off the branch cut (the negative x axis).
        "atan2" => "atan2(x, [1, -1] .* (x .* x) + 1)",
        "dot" => "dot(x, u)",
        "norm" => "norm(x + [1, 1])",
        "cross" => "cross([x[0], x[1], 1], [u[0], 1, x[0]])",
        "sum" => "sum(x .* u)",
        "diag" => "diag(x) * u",
        // A zero on the diagonal; the determinant -(2 + x0) never vanishes here.
        "solve" => "solve([0, 2 + x[0]; 1, x[1]], u)",
        "inv" => "inv([2 + x[0], x[1]; -x[1], 1])",
        _ => return None,
    })
}

/// A tiny problem with `e` in the dynamics, a path constraint and the objective.
fn problem(e: &str) -> String {
    format!(
        "problem uses {{
    horizon 1
    mesh 6
    state x: vec[2] in [-0.8, 0.8] init linspace([0.3, -0.2], [0.5, 0.1])
    control u: vec[2] in [-2, 2] init 0.1
    dynamics {{
        der(x) == u + 0.1 * [sum({e}), 0]
    }}
    at start: x == [0.3, -0.2]
    at end: x == [0.5, 0.1]
    always: dot({e}, {e}) <= 100
    minimize integral(dot(u, u) + 0.1 * dot({e}, {e}))
}}"
    )
}

#[test]
fn every_function_the_checker_accepts_solves_with_correct_derivatives() {
    let names: Vec<&str> = function_names().collect();
    let missing: Vec<&str> = names
        .iter()
        .copied()
        .filter(|n| case(n).is_none())
        .collect();
    assert!(missing.is_empty(), "functions without a case: {missing:?}");
    for name in names {
        let e = case(name).unwrap();
        let (_, mut t) = transcribed(&problem(e));
        let mut x0 = vec![0.0; t.nlp.num_variables()];
        t.nlp.initial_point(&mut x0);
        let x = perturbed(&t.nlp, &x0);
        let compared = finite_difference_check(&mut t.nlp, &x, 1e-5);
        let s = solve(&mut t);
        eprintln!(
            "{name}: {compared} derivative entries checked; {:?} in {} iterations, objective {:.6}",
            s.status, s.iterations, s.objective
        );
        assert_eq!(s.status, Status::Optimal, "{name}: {e}");
    }
}

/// Names outside the table are unknown functions, even ones the graph could compute.
#[test]
fn a_function_outside_the_table_does_not_check() {
    for name in ["asinh", "atanh", "log10", "det", "sign"] {
        assert!(
            !function_names().any(|n| n == name),
            "{name} is in the table"
        );
        let src = problem(&format!("{name}(x)"));
        let err = brace_dsl::compile(&src).expect_err(name).to_string();
        assert!(
            err.contains(&format!("unknown function `{name}`")),
            "{name}: {err}"
        );
    }
}
