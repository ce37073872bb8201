//! Two rules of the transcription, pinned on its NLP: controls inside `final(e)` are
//! those of the last interval, and in initial guesses the free final time `T` stands for
//! its own guess.

use std::collections::HashMap;

use brace_solvers::{Nlp, Solver, Status, ipm::IpmSolver};

/// The transcribed NLP of `src` and its variables' indices by name (`u at k = 3`, `T`).
fn transcribe(src: &str) -> (brace_dsl::transcribe::Transcription, HashMap<String, usize>) {
    let compiled = brace_dsl::compile(src).unwrap_or_else(|e| panic!("{e}"));
    let t = brace_dsl::transcribe::transcribe(&compiled.model).unwrap();
    let names = (0..t.nlp.num_variables())
        .map(|i| (t.nlp.variable_name(i), i))
        .collect();
    (t, names)
}

const FINAL_WITH_CONTROL: &str = "problem p {
    horizon 1
    mesh 4
    state x: real
    control u: real in [-1, 1]
    dynamics { der(x) == u }
    at start: x == 0
    maximize final(x + 10 * u)
}";

#[test]
fn controls_inside_final_are_those_of_the_last_interval() {
    let (mut t, names) = transcribe(FINAL_WITH_CONTROL);
    let mut x = vec![0.0; t.nlp.num_variables()];
    for k in 0..4 {
        x[names[&format!("u at k = {k}")]] = 100.0 + k as f64;
    }
    x[names["x at k = 4"]] = 4.0;
    // minimize -(x_N + 10 u_{N-1}).
    assert_eq!(t.nlp.objective(&x).unwrap(), -(4.0 + 10.0 * 103.0));
    // Solved: every u at its upper bound, x_N = 1, so the maximum is 1 + 10.
    let mut solver = IpmSolver::default();
    solver.set_option("print_level", "0").unwrap();
    let s = solver.solve(&mut t.nlp, None).unwrap();
    assert_eq!(s.status, Status::Optimal);
    assert!((-s.objective - 11.0).abs() < 1e-6, "{}", -s.objective);
}

#[test]
fn the_free_final_time_stands_for_its_guess_in_other_guesses() {
    let (t, names) = transcribe(
        "problem p {
    horizon free T in [0.5, 4] init 2
    mesh 4
    state p: real init (t / T)^2
    state q: real init linspace(0, T)
    control u: real in [-1, 1] init T / 4
    var w: real init 3 * T
    dynamics { der(p) == u; der(q) == 1 }
    at start: p == 0
    minimize T + w^2
}",
    );
    let mut x0 = vec![0.0; t.nlp.num_variables()];
    t.nlp.initial_point(&mut x0);
    let at = |name: &str| x0[names[name]];
    assert_eq!(at("T"), 2.0);
    for k in 0..=4 {
        let s = k as f64 / 4.0;
        assert_eq!(at(&format!("p at k = {k}")), s * s);
        assert_eq!(at(&format!("q at k = {k}")), 2.0 * s);
    }
    assert_eq!(at("u at k = 0"), 0.5);
    assert_eq!(at("w"), 6.0);
    // A guess outside the bounds is moved into them, for `T` and where it stands.
    let (t, names) = transcribe(
        "problem p {
    horizon free T in [0.5, 4] init 10
    mesh 2
    state p: real init t / T
    control u: real
    dynamics { der(p) == u }
    minimize T
}",
    );
    let mut x0 = vec![0.0; t.nlp.num_variables()];
    t.nlp.initial_point(&mut x0);
    assert_eq!(x0[names["T"]], 4.0);
    assert_eq!(x0[names["p at k = 2"]], 1.0);
}
