//! Where a solve that did not meet its constraints left them: each violated constraint of
//! the model with its worst row, mesh point and amount (`TranscribedNlp::violations`),
//! printed after a failed `brace solve` and listed in solution.json.

mod cli_common;
mod solve_common;

use brace_dsl::transcribe::stages::DEFECT_LABEL;
use brace_solvers::Nlp;
use cli_common::{brace, read_json, scratch, text};
use solve_common::transcribed;

/// At the guess (x = 0, u = 1 everywhere, 4 intervals of 0.25) the start condition misses
/// by 0.5, the path bound by 0.25 at every point, every Euler defect x1 - x0 - h u by
/// 0.25; the end condition holds.
const GUESS_VIOLATES: &str = r#"
problem guess {
    horizon 1.0
    mesh 4
    state x: real init 0
    control u: real init 1
    dynamics { der(x) == u }
    at start: x == 0.5
    always: x <= -0.25
    at end: x == 0
    minimize integral(u^2)
}
"#;

#[test]
fn each_violated_constraint_is_reported_at_its_worst_row_by_hand() {
    let (_, t) = transcribed(GUESS_VIOLATES);
    let nlp = &t.nlp;
    let mut x = vec![0.0; nlp.num_variables()];
    nlp.initial_point(&mut x);
    let mut nlp = t.nlp;
    let mut g = vec![0.0; nlp.num_constraints()];
    nlp.constraints(&x, &mut g).unwrap();
    let found = nlp.violations(&g, 1e-9);
    let summary: Vec<(String, Option<usize>, bool, f64)> = found
        .iter()
        .map(|v| (v.label.clone(), v.point, v.interval, v.amount))
        .collect();
    assert_eq!(found.len(), 3, "{summary:?}");
    let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
    // the largest first; of equal ones the first in the mesh
    assert!(found[0].label.contains("at start") && found[0].point == Some(0));
    assert!(close(found[0].amount, 0.5), "{summary:?}");
    for v in &found[1..] {
        assert!(close(v.amount, 0.25), "{summary:?}");
        assert_eq!(v.point, Some(0), "{summary:?}");
        assert_eq!((v.row, v.rows), (0, 1));
    }
    assert!(
        found
            .iter()
            .any(|v| v.label.contains("always") && !v.interval)
    );
    assert!(found.iter().any(|v| v.label == DEFECT_LABEL && v.interval));
    assert!(
        !found.iter().any(|v| v.label.contains("at end")),
        "{summary:?}"
    );
    // a tolerance above an amount leaves that constraint out
    assert_eq!(nlp.violations(&g, 0.3).len(), 1);
    // a row that could not be evaluated (NaN) comes first, as infinitely far
    let last = g.len() - 1;
    g[last] = f64::NAN;
    let with_nan = nlp.violations(&g, 0.3);
    assert_eq!(with_nan.len(), 2, "{with_nan:?}");
    assert_eq!(with_nan[0].amount, f64::INFINITY);
    assert!(with_nan[1].label.contains("at start"));
}

/// A robust block's rows come from several constraints; a violated row is reported at its
/// own constraint, not at the block's header, and each violated constraint of the block
/// is listed. At the guess tau = 0 the nominal balance `tau + f == [1, 2]` misses by 2
/// (its second row), and `tau[0] >= 5` with K = -I eliminated (the push 1 against it) by
/// 6; the torque limits hold.
const ROBUST_GUESS_VIOLATES: &str = r#"
problem held {
    horizon 1.0
    mesh 2
    state x: real
    control tau: vec[2] init [0, 0]
    control K: mat[2, 2]
    dynamics { der(x) == 0 }
    at start: x == 0
    robust for f: vec[2] in ball(1) with tau += K * f {
        tau + f == [1, 2]
        -10 <= tau <= 10
        tau[0] >= 5
    }
    minimize sum(dot(tau, tau))
}
"#;

#[test]
fn a_violated_robust_row_is_reported_at_its_own_constraint() {
    let (_, t) = transcribed(ROBUST_GUESS_VIOLATES);
    let mut x = vec![0.0; t.nlp.num_variables()];
    t.nlp.initial_point(&mut x);
    let mut nlp = t.nlp;
    let mut g = vec![0.0; nlp.num_constraints()];
    nlp.constraints(&x, &mut g).unwrap();
    let found = nlp.violations(&g, 1e-9);
    let robust: Vec<_> = found
        .iter()
        .filter(|v| v.label == "robust block 0")
        .collect();
    assert_eq!(robust.len(), 2, "{found:?}");
    let written = |v: &brace_dsl::transcribe::Violation| {
        let span = v.span.expect("a source");
        &ROBUST_GUESS_VIOLATES[span.start as usize..span.end as usize]
    };
    // the worst first
    assert_eq!(written(robust[0]), "tau[0] >= 5");
    assert!((robust[0].amount - 6.0).abs() < 1e-5, "{found:?}");
    assert_eq!(written(robust[1]), "tau + f == [1, 2]");
    assert!((robust[1].amount - 2.0).abs() < 1e-12, "{found:?}");
}

/// `brace solve FILE` (a path from the repository's root) quietly into a scratch folder:
/// the exit code, stderr and solution.json.
fn solve(name: &str, file: &str) -> (Option<i32>, String, serde_json::Value) {
    let dir = scratch(name);
    let file = format!("{}/../{file}", env!("CARGO_MANIFEST_DIR"));
    let out = dir.join("out");
    let run = brace(&[
        "solve",
        &file,
        "--option",
        "print_level=0",
        "--out",
        out.to_str().unwrap(),
    ]);
    let json = read_json(&out.join("solution.json"));
    (run.status.code(), text(&run.stderr), json)
}

/// An infeasible problem (the hard set's state bound against the boundary conditions):
/// the summary names the constraints that cannot be met, by source line, and
/// solution.json lists them, the worst being the solver's constraint violation.
#[test]
fn a_locally_infeasible_solve_names_the_constraints_it_could_not_meet() {
    let (code, stderr, json) = solve(
        "violations",
        "tests/inputs/hard/bryson_path_infeasible.brace",
    );
    assert_eq!(code, Some(5), "{stderr}");
    assert!(stderr.contains("status: locally_infeasible"), "{stderr}");
    let report = stderr
        .split("the constraints furthest from their bounds")
        .nth(1)
        .unwrap_or_else(|| panic!("no report: {stderr}"));
    assert!(
        report.contains("bryson_path_infeasible.brace:10:15  [x, v] == [0, 1]  by ")
            && report.contains("(mesh point 0, row 1 of 2)"),
        "{report}"
    );
    assert!(report.contains("x <= l  by "), "{report}");
    let listed = json["violations"].as_array().expect("violations");
    let amounts: Vec<f64> = listed
        .iter()
        .map(|v| v["violation"].as_f64().unwrap())
        .collect();
    assert!(amounts.windows(2).all(|w| w[0] >= w[1]), "{amounts:?}");
    let reported = json["constraint_violation"].as_f64().unwrap();
    assert!(
        (amounts[0] - reported).abs() <= 1e-9 * reported,
        "{} vs {reported}",
        amounts[0]
    );
    let at = listed[0]["at"].as_str().unwrap_or_default();
    assert!(at.ends_with("bryson_path_infeasible.brace:10:15"), "{at}");
}

/// What keeps a row violated can be a bound written elsewhere: here the state bound
/// p <= 1 against the end condition p == 2. The end condition alone was named; now the
/// bound is, at the mesh point where it holds the row off, and so is the hard set's
/// control bound u >= 1 that drives x past x <= 0.5 at every interval.
#[test]
fn a_locally_infeasible_solve_names_the_bounds_that_hold_its_constraints_off() {
    let dir = scratch("held_bounds");
    let file = dir.join("bound.brace");
    std::fs::write(
        &file,
        "problem bound {\n    horizon 1\n    mesh 10\n    state p: real in [0, 1]\n    state v: real\n    \
         control a: real in [-10, 10]\n    dynamics { der(p) == v; der(v) == a }\n    \
         at start: [p, v] == [0, 0]\n    at end: [p, v] == [2, 0]\n    minimize integral(a^2)\n}\n",
    )
    .unwrap();
    let out = dir.join("out");
    let run = brace(&[
        "solve",
        file.to_str().unwrap(),
        "--option",
        "print_level=0",
        "--out",
        out.to_str().unwrap(),
    ]);
    let stderr = text(&run.stderr);
    assert_eq!(run.status.code(), Some(5), "{stderr}");
    assert!(
        stderr.contains("bound.brace:4:5  state `p` at its upper bound 1 (mesh point 10)"),
        "{stderr}"
    );
    let json = read_json(&out.join("solution.json"));
    let held = json["held_bounds"].as_array().expect("held_bounds");
    assert_eq!(held.len(), 1, "{held:?}");
    assert_eq!(held[0]["side"], "upper");
    assert_eq!(held[0]["bound"].as_f64(), Some(1.0));

    let (code, stderr, json) = solve(
        "held_bounds_hard",
        "tests/inputs/hard/path_vs_dynamics.brace",
    );
    assert_eq!(code, Some(5), "{stderr}");
    assert!(
        stderr.contains("control `u` at its lower bound 1 (intervals 0-39)"),
        "{stderr}"
    );
    assert_eq!(json["held_bounds"].as_array().map(Vec::len), Some(1));
}

/// A solve that succeeds prints no report, and solution.json's list is empty.
#[test]
fn an_optimal_solve_lists_no_violations() {
    let (code, stderr, json) = solve("no-violations", "examples/brachistochrone.brace");
    assert_eq!(code, Some(0), "{stderr}");
    assert!(!stderr.contains("furthest from their bounds"), "{stderr}");
    assert_eq!(
        json["violations"].as_array().map(Vec::len),
        Some(0),
        "{json}"
    );
}
