//! Node controls (`control c: T at nodes`): the NLP's size rule, derivatives against finite
//! differences for every integrator, solves with each integrator, the outputs (one value
//! per mesh point), guesses and warm starts, and the accuracy gained on the
//! brachistochrone. Run in release mode: `cargo test --release -p brace-dsl --test
//! node_controls`.

mod solve_common;

use brace_dsl::check::ir::Integrator;
use brace_solvers::{Nlp, Status};
use solve_common::*;

const INTEGRATORS: [&str; 4] = ["euler", "backward_euler", "trapezoidal", "hermite_simpson"];

/// Node controls everywhere they may go: nonlinearly in the dynamics, in `integral`,
/// `final`, `at end` and `always` (alone: N + 1 points; with a piecewise-constant control:
/// N), beside a piecewise-constant control, with a free final time.
const SMALL: &str = "problem small {
    horizon free T in [0.5, 3] init 1.5
    mesh 6
    integrator trapezoidal
    state x: vec[2] init linspace([0, 0], [1, 0])
    control u: real in [-3, 3] init 0.2
    control c: vec[2] at nodes in [-2, 2] init [0.3 * t, 0.1 - 0.2 * t]
    dynamics {
        der(x[0]) == x[1] + 0.2 * sin(c[1])
        der(x[1]) == u + c[0] * cos(x[0]) - 0.1 * c[1]^2
    }
    at start: x == [0, 0]
    at end: x[0] == 1
    at end: c[0] == 0.5
    always: c[0]^2 + c[1]^2 <= 3
    always: c[1] + u <= 2.5
    minimize T + integral(u^2 + dot(c, c)) + final(c[1]^2 + x[1]^2)
}";

/// The same with the second dynamics row written as a residual, so that the slopes are
/// unknowns (and Hermite-Simpson's midpoint state too).
fn implicit(src: &str) -> String {
    edit(
        src,
        "der(x[1]) == u + c[0] * cos(x[0]) - 0.1 * c[1]^2",
        "(1 + 0.5 * c[1]^2) * der(x[1]) == u + c[0] * cos(x[0]) - 0.1 * c[1]^2",
    )
}

fn variants() -> Vec<(String, String)> {
    let mut out = Vec::new();
    for integrator in INTEGRATORS {
        let explicit = with_integrator(SMALL, integrator);
        out.push((format!("{integrator}, implicit"), implicit(&explicit)));
        out.push((format!("{integrator}, explicit"), explicit));
    }
    out
}

/// The documented rule (docs/language.md, "Checking and counting"): node-control entries
/// at the N + 1 points and, for Hermite-Simpson, at the N midpoints; `always` rows with a
/// node control but no piecewise-constant control at N + 1 points.
#[test]
fn sizes_follow_the_documented_rule_for_every_integrator() {
    let n = 6;
    let (nx, nu, nc, nv) = (2, 1, 2, 1);
    for (label, src) in variants() {
        let compiled = brace_dsl::compile(&src).unwrap();
        let model = &compiled.model;
        let (_, t) = transcribed(&src);
        let midpoints = if model.integrator.has_midpoint() {
            n
        } else {
            0
        };
        let (nw, defect_rows) = if model.has_implicit_dynamics() {
            let k = model.integrator.implicit_unknowns();
            (k * nx, (k + 1) * nx)
        } else {
            (0, nx)
        };
        let variables = nx * (n + 1) + nu * n + nc * (n + 1 + midpoints) + nw * n + nv;
        // Defects; at start (2), the two `at end` rows; `always` on c alone at N + 1
        // points, with u at N.
        let constraints = defect_rows * n + 2 + 1 + 1 + (n + 1) + n;
        assert_eq!(t.nlp.num_variables(), variables, "{label}");
        assert_eq!(t.nlp.num_constraints(), constraints, "{label}");
        let summary = compiled.summary().unwrap().to_string();
        assert!(
            summary.contains(&format!(
                "1 node control (2), 1 var (1), 6 intervals ({}); NLP: {variables} variables, {constraints} constraints",
                model.integrator.name()
            )),
            "{label}: {summary}"
        );
    }
}

/// A node control costs N + 1 values (plus N midpoints with Hermite-Simpson) where the
/// piecewise-constant form costs N, and changes no constraint count but `always`.
#[test]
fn a_node_control_adds_one_point_or_the_midpoints_over_its_piecewise_constant_form() {
    for integrator in INTEGRATORS {
        let nodes = with_integrator(&example_source("brachistochrone_nodes"), integrator);
        let steps = edit(&nodes, "real at nodes in", "real in");
        let (_, a) = transcribed(&nodes);
        let (_, b) = transcribed(&steps);
        let extra = if integrator == "hermite_simpson" {
            21
        } else {
            1
        };
        assert_eq!(
            a.nlp.num_variables(),
            b.nlp.num_variables() + extra,
            "{integrator}"
        );
        assert_eq!(a.nlp.num_constraints(), b.nlp.num_constraints());
    }
}

/// Gradient, Jacobian and Hessian of the Lagrangian against central differences, for
/// every integrator with explicit and implicit dynamics, away from the initial guess.
#[test]
fn derivatives_match_finite_differences_for_every_integrator() {
    for (label, src) in variants() {
        let (_, mut t) = transcribed(&src);
        let mut x0 = vec![0.0; t.nlp.num_variables()];
        t.nlp.initial_point(&mut x0);
        let x = perturbed(&t.nlp, &x0);
        let compared = finite_difference_check(&mut t.nlp, &x, 1e-5);
        assert!(compared > 0, "{label}");
    }
}

/// Every integrator solves the small problem; the node control exists at the last point
/// (`at end: c[0] == 0.5` holds there) and `always` holds at every point.
#[test]
fn the_small_problem_solves_with_every_integrator() {
    for (label, src) in variants() {
        let (model, mut t) = transcribed(&src);
        let s = solve(&mut t);
        assert_eq!(s.status, Status::Optimal, "{label}");
        let traj = t.trajectory(&model, &s.x);
        let c = traj.get("c").unwrap();
        assert_eq!(c.values.len(), 7, "{label}");
        assert!(
            (c.values[6][0] - 0.5).abs() < 1e-8,
            "{label}: {:?}",
            c.values[6]
        );
        for v in &c.values {
            assert!(v[0] * v[0] + v[1] * v[1] <= 3.0 + 1e-8, "{label}");
        }
        assert_eq!(traj.get("u").unwrap().values.len(), 6, "{label}");
    }
}

/// The acceptance check of node controls. The cycloid takes T* = 0.8243386694 s; on 20
/// intervals (figures of this test, also in the example and docs/solve.md):
/// piecewise-constant theta T = 0.8244636672 (error 1.25e-4; every integrator is exact
/// for a constant angle, so all give this), node theta with trapezoidal 0.8244544007
/// (1.16e-4), with Hermite-Simpson 0.8243386771 (7.7e-9).
#[test]
fn node_controls_bring_the_brachistochrone_closer_to_the_cycloid() {
    let exact = cycloid_time(2.0, 2.0, 9.81);
    let error = |src: &str| {
        let (model, mut t) = transcribed(src);
        let s = solve(&mut t);
        assert_eq!(s.status, Status::Optimal);
        ((s.objective - exact).abs(), model, t, s)
    };
    let nodes = example_source("brachistochrone_nodes");
    let trapezoidal = with_integrator(&nodes, "trapezoidal");
    let steps = edit(&trapezoidal, "real at nodes in", "real in");
    let (e_steps, ..) = error(&steps);
    let (e_trapezoidal, ..) = error(&trapezoidal);
    let (e_hermite, model, t, s) = error(&nodes);
    eprintln!(
        "T* = {exact:.10}: piecewise constant {e_steps:.3e}, node trapezoidal {e_trapezoidal:.3e}, node Hermite-Simpson {e_hermite:.3e}"
    );
    assert!(e_steps > 1e-4, "the piecewise-constant error {e_steps:e}");
    assert!(
        e_trapezoidal < 0.95 * e_steps,
        "trapezoidal: node {e_trapezoidal:e} vs piecewise constant {e_steps:e}"
    );
    assert!(e_hermite < 1e-7, "Hermite-Simpson: {e_hermite:e}");
    // The angle follows the cycloid's, linear in time, away from the start (where the
    // speed is 0 and the angle barely matters): measured within 1.1e-4 of it.
    let rate = cycloid_angle_rate(2.0, 2.0, 9.81);
    let traj = t.trajectory(&model, &s.x);
    let theta = traj.get("theta").unwrap();
    let worst = (2..=20)
        .map(|k| (theta.values[k][0] - rate * traj.times[k]).abs())
        .fold(0.0, f64::max);
    eprintln!("largest angle error on k = 2..=20: {worst:.2e}");
    assert!(worst < 3e-4, "angle error {worst:e}");
}

/// The guess of a node control is taken at each mesh point, and for Hermite-Simpson at
/// each midpoint; `brace derivatives` names the midpoint values `midpoint(c[i])@k`.
#[test]
fn guesses_hold_at_the_nodes_and_the_midpoints() {
    let src = with_integrator(SMALL, "hermite_simpson");
    let compiled = brace_dsl::compile(&src).unwrap();
    let t = brace_dsl::transcribe::transcribe(&compiled.model).unwrap();
    let mut z = vec![0.0; t.nlp.num_variables()];
    t.nlp.initial_point(&mut z);
    let traj = t.trajectory(&compiled.model, &z);
    let c = traj.get("c").unwrap();
    let horizon = 1.5;
    for k in 0..=6 {
        let tk = horizon * k as f64 / 6.0;
        assert!((c.values[k][0] - 0.3 * tk).abs() < 1e-14);
        assert!((c.values[k][1] - (0.1 - 0.2 * tk)).abs() < 1e-14);
    }
    let names = brace_dsl::cli::derivatives::Names::of(&compiled, &t);
    for k in 0..6 {
        let col = names
            .variables
            .iter()
            .position(|n| *n == format!("midpoint(c[1])@{k}"))
            .unwrap_or_else(|| panic!("no midpoint(c[1])@{k} in {:?}", names.variables));
        let tm = horizon * (k as f64 + 0.5) / 6.0;
        assert!((z[col] - (0.1 - 0.2 * tm)).abs() < 1e-14, "k = {k}");
    }
    assert!(names.variables.contains(&"c[0]@6".to_string()));
    assert!(!names.variables.contains(&"u@6".to_string()));
}

/// `solution.json` lists a node control's N + 1 values under `controls`, the CSV has its
/// value on the last row, and a warm start on another mesh interpolates it.
#[test]
fn outputs_and_warm_starts_carry_the_node_values() {
    let src = example_source("brachistochrone_nodes");
    let (model, mut t) = transcribed(&src);
    let s = solve(&mut t);
    assert_eq!(s.status, Status::Optimal);
    let json = brace_dsl::cli::solve::solution_json(&model, &t, &s, "ipm");
    let theta: Vec<f64> = json["controls"]["theta"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(theta.len(), 21);
    let csv = brace_dsl::cli::solve::trajectory_csv(&model, &t, &s.x);
    let last = csv.lines().last().unwrap();
    let value: f64 = last.rsplit(',').next().unwrap().parse().unwrap();
    assert_eq!(value, theta[20]);
    assert!(csv.lines().next().unwrap().ends_with(",theta"));

    // Another mesh: the node values are interpolated at the new mesh points, the
    // Hermite-Simpson midpoints are the averages of their neighbours.
    let coarse = with_mesh(&src, 10);
    let (coarse_model, mut c) = transcribed(&coarse);
    c.warm_start(&coarse_model, &json).unwrap();
    let mut z = vec![0.0; c.nlp.num_variables()];
    c.nlp.initial_point(&mut z);
    let l = c.layout;
    for k in 0..=10 {
        assert!((z[l.c(k)] - theta[2 * k]).abs() < 1e-12, "k = {k}");
    }
    for k in 0..10 {
        let mid = z[l.w(k) + c.node_midpoints];
        assert!((mid - 0.5 * (theta[2 * k] + theta[2 * k + 2])).abs() < 1e-12);
    }
    assert_eq!(coarse_model.integrator, Integrator::HermiteSimpson);
    let warm = solve(&mut c);
    assert_eq!(warm.status, Status::Optimal);
    assert!((warm.objective - s.objective).abs() < 1e-5);
}

/// `brace solve` draws a node control as a line through its N + 1 values (a step plot
/// would have two points per interval), and `brace resample` interpolates it linearly.
#[test]
fn plots_and_resampling_treat_a_node_control_as_piecewise_linear() {
    let dir = std::env::temp_dir().join(format!("brace-node-controls-{}", std::process::id()));
    let run = |args: &[&str]| {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_brace"))
            .args(args)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    let file = example_path("brachistochrone_nodes");
    let out = dir.to_str().unwrap();
    run(&["solve", &file, "--out", out, "--option", "print_level=0"]);
    let svg = std::fs::read_to_string(dir.join("controls.svg")).unwrap();
    let line = svg
        .lines()
        .find(|l| l.starts_with("<polyline"))
        .expect("a curve");
    assert_eq!(line.matches(',').count(), 21, "{line}");
    assert!(svg.contains(">theta<"));

    let solution: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("solution.json")).unwrap()).unwrap();
    let times: Vec<f64> = solution["time"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let theta: Vec<f64> = solution["controls"]["theta"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let csv = dir.join("resampled.csv");
    run(&[
        "resample",
        dir.join("solution.json").to_str().unwrap(),
        "--rate",
        "1000",
        "--out",
        csv.to_str().unwrap(),
    ]);
    let text = std::fs::read_to_string(&csv).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "theta").unwrap();
    let mut between = 0;
    for row in text.lines().skip(1) {
        let cells: Vec<f64> = row.split(',').map(|c| c.parse().unwrap()).collect();
        let t = cells[0];
        let k = times
            .partition_point(|&tk| tk <= t)
            .saturating_sub(1)
            .min(19);
        let s = (t - times[k]) / (times[k + 1] - times[k]);
        let want = theta[k] + s * (theta[k + 1] - theta[k]);
        assert!(
            (cells[col] - want).abs() < 1e-12,
            "t = {t}: {} vs {want}",
            cells[col]
        );
        if s > 0.1 && s < 0.9 {
            between += 1;
        }
    }
    assert!(between > 100, "{between} samples inside intervals");
    let _ = std::fs::remove_dir_all(&dir);
}
