//! The steps of `examples/embed.rs` through the library: cart-pole with its default force
//! limit and with a tighter one set from Rust.
//! Run in release mode: `cargo test --release -p brace-dsl --test embed_example`.

use std::path::{Path, PathBuf};

use brace_dsl::transcribe::transcribe;
use brace_solvers::ipm::IpmSolver;
use brace_solvers::{Solver, Status};

fn cart_pole() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/cart_pole.brace")
}

/// The param `name` of a compiled model as a scalar.
fn param(compiled: &brace_dsl::Compiled, name: &str) -> f64 {
    let (_, value) = compiled
        .model
        .params
        .iter()
        .find(|(n, _)| n == name)
        .unwrap_or_else(|| panic!("no param `{name}`"));
    value.as_scalar().expect("a scalar param")
}

/// Solves cart-pole with `u_max` overridden (or the default) and returns the objective
/// and the control on each interval.
fn solve(u_max: Option<&str>) -> (f64, Vec<f64>) {
    let mut options = brace_dsl::Options::default();
    if let Some(v) = u_max {
        options = options.set("u_max", v);
    }
    let compiled = brace_dsl::load_file_with(&cart_pole(), &options).expect("compiles");
    let mut t = transcribe(&compiled.model).expect("transcribes");
    let mut solver = IpmSolver::default();
    solver.set_option("print_level", "0").unwrap();
    let s = solver.solve(&mut t.nlp, None).expect("starts");
    assert_eq!(s.status, Status::Optimal, "u_max = {u_max:?}");
    let traj = t.trajectory(&compiled.model, &s.x);
    let u = traj.get("u").expect("a control `u`");
    assert_eq!(u.len, 1);
    assert_eq!(u.values.len(), compiled.model.intervals);
    let x = traj.get("x").expect("a state `x`");
    // The boundary conditions hold in the solution read by name.
    let end = &x.values[compiled.model.intervals];
    for (got, want) in end.iter().zip([1.0, std::f64::consts::PI, 0.0, 0.0]) {
        assert!((got - want).abs() < 1e-6, "x(T) = {end:?}");
    }
    (
        t.objective_sign * s.objective,
        u.values.iter().map(|v| v[0]).collect(),
    )
}

#[test]
fn params_are_listed_with_defaults_and_overrides() {
    let defaults = brace_dsl::load_file(&cart_pole()).unwrap();
    let names: Vec<&str> = defaults
        .model
        .params
        .iter()
        .map(|(n, _)| n.as_str())
        .collect();
    assert_eq!(names, ["m_cart", "m_pole", "l", "d_max", "u_max"]);
    assert_eq!(param(&defaults, "u_max"), 20.0);
    let options = brace_dsl::Options::default().set("u_max", "10");
    let tighter = brace_dsl::load_file_with(&cart_pole(), &options).unwrap();
    assert_eq!(param(&tighter, "u_max"), 10.0);
    assert_eq!(param(&tighter, "m_pole"), 0.3);
}

#[test]
fn unknown_param_override_is_an_error() {
    let options = brace_dsl::Options::default().set("u_maxx", "10");
    let err = brace_dsl::load_file_with(&cart_pole(), &options).unwrap_err();
    assert!(err.report().is_some(), "{err}");
    assert!(err.to_string().contains("u_maxx"), "{err}");
}

#[test]
fn a_tighter_force_limit_binds_and_cannot_lower_the_cost() {
    let (free_cost, free_u) = solve(None);
    let (tight_cost, tight_u) = solve(Some("10"));
    // With the default limit (20 N) the swing-up needs more than 10 N somewhere, so the
    // override changes the problem.
    let free_peak = free_u.iter().fold(0.0f64, |m, u| m.max(u.abs()));
    assert!(free_peak > 10.5 && free_peak < 20.0, "peak {free_peak}");
    // |u| <= u_max at every interval, and the tighter limit is active.
    for (k, u) in tight_u.iter().enumerate() {
        assert!(u.abs() <= 10.0 + 1e-6, "u[{k}] = {u}");
    }
    let tight_peak = tight_u.iter().fold(0.0f64, |m, u| m.max(u.abs()));
    assert!(tight_peak > 10.0 - 1e-4, "peak {tight_peak}");
    // A smaller feasible set cannot lower the minimum; here it raises it.
    assert!(tight_cost > free_cost + 1e-3, "{tight_cost} vs {free_cost}");
}
