//! The backends agree: every example solved with ipm and with Ipopt reaches the same
//! objective (within 1e-6 relatively) and the same trajectory, and NLopt's SLSQP agrees
//! with ipm on small meshes. Each backend is built by name through `brace solve`'s own
//! [`build_solver`], so these are the solvers the CLI runs.
//!
//! Ipopt and NLopt are system libraries loaded at run time. When one is missing the
//! comparison is skipped with a message, unless `BRACE_REQUIRE_BACKENDS=1` (set by
//! scripts/test.sh), which makes it a failure.
//!
//! Release mode: `cargo test --release -p brace-dsl --test solve_backends`.

mod solve_common;

mod cli_common;
use brace_dsl::cli::solve::{build_solver, solution_json};
use brace_dsl::transcribe::readout::Series;
use brace_solvers::ipopt::Ipopt;
use brace_solvers::nlopt::Nlopt;
use brace_solvers::{Solution, Status};
use cli_common::{brace_in, scratch};
use solve_common::*;

/// `|f_ipm - f_other| / max(1, |f_ipm|)`: the issue's requirement for ipm vs Ipopt.
const OBJECTIVE_RTOL: f64 = 1e-6;
/// Per state or control: max over the mesh of `|a - b|`, over `max(1, max |a|)` of the
/// series. Both solvers stop at `tol = 1e-8` on the scaled KKT error, which fixes the
/// primal point to about the square root of that where the problem is flat.
const TRAJECTORY_RTOL: f64 = 1e-4;

/// `true` when `reason` is `None`; otherwise a skip (`false`) or, when the backends are
/// required, a failure.
fn backend_present(name: &str, reason: Option<String>) -> bool {
    let Some(reason) = reason else { return true };
    if std::env::var("BRACE_REQUIRE_BACKENDS").as_deref() == Ok("1") {
        panic!("BRACE_REQUIRE_BACKENDS=1 but {name} is unavailable: {reason}");
    }
    eprintln!("skipped: {name} is unavailable here ({reason})");
    false
}

/// The example `name` on `intervals` intervals (its own mesh when `None`).
fn example_at(name: &str, intervals: Option<usize>) -> String {
    let src = example_source(name);
    match intervals {
        Some(n) => with_mesh(&src, n),
        None => src,
    }
}

/// One backend's answer: the solution, the problem's objective (a maximum for
/// `maximize`), the trajectory (states, controls, vars) and its solution.json.
struct Outcome {
    solution: Solution,
    objective: f64,
    series: Vec<Series>,
    json: serde_json::Value,
}

/// Solves `source` with the backend `solver` at its default options (plus `options`),
/// from the problem's initial guess or, like `brace solve --init`, from `init`.
fn solve_with(
    source: &str,
    solver: &str,
    options: &[(&str, &str)],
    init: Option<&serde_json::Value>,
) -> Outcome {
    let (model, mut t) = transcribed(source);
    if let Some(previous) = init {
        t.warm_start(&model, previous).expect("warm start");
    }
    let mut options: Vec<(String, String)> = options
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    if solver == "ipm" {
        options.push(("print_level".into(), "0".into()));
    }
    let (mut backend, _) =
        build_solver(solver, init.is_some(), &options).expect("options accepted");
    let solution = backend.solve(&mut t.nlp, None).expect("solver starts");
    let traj = t.trajectory(&model, &solution.x);
    let controls = traj.all_controls();
    let mut series = traj.states;
    series.extend(controls);
    series.extend(traj.vars);
    Outcome {
        objective: t.objective_sign * solution.objective,
        json: solution_json(&model, &t, &solution, solver),
        solution,
        series,
    }
}

/// The largest scaled difference between two trajectories, with the series' name.
fn trajectory_difference(a: &[Series], b: &[Series]) -> (f64, String) {
    assert_eq!(a.len(), b.len());
    let mut worst = (0.0, String::new());
    for (sa, sb) in a.iter().zip(b) {
        assert_eq!(sa.name, sb.name);
        let scale = sa
            .values
            .iter()
            .flatten()
            .fold(1.0_f64, |m, v| m.max(v.abs()));
        let diff = sa
            .values
            .iter()
            .flatten()
            .zip(sb.values.iter().flatten())
            .fold(0.0_f64, |m, (u, v)| m.max((u - v).abs()));
        assert!(diff.is_finite(), "{}: NaN in a trajectory", sa.name);
        if diff / scale > worst.0 {
            worst = (diff / scale, sa.name.clone());
        }
    }
    worst
}

/// Asserts both optimal, the objectives within [`OBJECTIVE_RTOL`] and the trajectories
/// within `trajectory_rtol`; prints the figures.
fn assert_same(what: &str, a: (&str, &Outcome), b: (&str, &Outcome), trajectory_rtol: f64) {
    let ((name_a, a), (name_b, b)) = (a, b);
    assert_eq!(a.solution.status, Status::Optimal, "{what}: {name_a}");
    assert_eq!(b.solution.status, Status::Optimal, "{what}: {name_b}");
    let rel = (a.objective - b.objective).abs() / a.objective.abs().max(1.0);
    let (traj_rel, worst) = trajectory_difference(&a.series, &b.series);
    eprintln!(
        "{what}: {name_a} {:.12e} ({} it), {name_b} {:.12e} ({} it): objective rel. diff \
         {rel:.1e}, trajectory {traj_rel:.1e} (worst: {worst})",
        a.objective, a.solution.iterations, b.objective, b.solution.iterations
    );
    assert!(
        rel <= OBJECTIVE_RTOL,
        "{what}: objectives differ by {rel:.2e} ({name_a} {}, {name_b} {})",
        a.objective,
        b.objective
    );
    assert!(
        traj_rel <= trajectory_rtol,
        "{what}: trajectories differ by {traj_rel:.2e} in {worst}"
    );
}

/// Solves `name` (on `intervals`, or the file's mesh) with ipm and with `other` from the
/// file's initial guess; they must reach the same optimum.
fn assert_agree(
    name: &str,
    intervals: Option<usize>,
    other: &str,
    options: &[(&str, &str)],
    trajectory_rtol: f64,
) {
    let src = example_at(name, intervals);
    let ipm = solve_with(&src, "ipm", &[], None);
    let theirs = solve_with(&src, other, options, None);
    let what = format!(
        "{name} (N = {})",
        intervals.map_or("file".into(), |n| n.to_string())
    );
    assert_same(&what, ("ipm", &ipm), (other, &theirs), trajectory_rtol);
}

/// For an example with several local minima, where ipm and `other` started alike end in
/// different ones: each backend started at the other's answer (`--init`) must stay
/// there, which shows both answers are local optima for both solvers.
fn assert_each_confirms_the_other(
    name: &str,
    intervals: Option<usize>,
    other: &str,
    options: &[(&str, &str)],
    trajectory_rtol: f64,
) {
    let src = example_at(name, intervals);
    let ipm = solve_with(&src, "ipm", &[], None);
    let theirs = solve_with(&src, other, options, None);
    let what = format!(
        "{name} (N = {})",
        intervals.map_or("file".into(), |n| n.to_string())
    );
    eprintln!(
        "{what}: from the file's guess ipm reaches {:.10e}, {other} {:.10e}",
        ipm.objective, theirs.objective
    );
    let other_from_ipm = solve_with(&src, other, options, Some(&ipm.json));
    assert_same(
        &format!("{what}, {other} from ipm's answer"),
        ("ipm", &ipm),
        (other, &other_from_ipm),
        trajectory_rtol,
    );
    let ipm_from_other = solve_with(&src, "ipm", &[], Some(&theirs.json));
    assert_same(
        &format!("{what}, ipm from {other}'s answer"),
        (other, &theirs),
        ("ipm", &ipm_from_other),
        trajectory_rtol,
    );
}

#[test]
fn brachistochrone_ipm_and_ipopt_agree() {
    if backend_present("Ipopt", Ipopt::unavailable_reason()) {
        assert_agree("brachistochrone", None, "ipopt", &[], TRAJECTORY_RTOL);
    }
}

/// The brachistochrone with its angle at the mesh points (Hermite-Simpson midpoints as
/// decisions): the node values are compared too.
#[test]
fn brachistochrone_nodes_ipm_and_ipopt_agree() {
    if backend_present("Ipopt", Ipopt::unavailable_reason()) {
        assert_agree("brachistochrone_nodes", None, "ipopt", &[], TRAJECTORY_RTOL);
    }
}

#[test]
fn cart_pole_ipm_and_ipopt_agree() {
    if backend_present("Ipopt", Ipopt::unavailable_reason()) {
        assert_agree("cart_pole", None, "ipopt", &[], TRAJECTORY_RTOL);
    }
}

/// Goddard on 50 intervals: on the file's 100 the objectives agree too (2.2e-7 relative)
/// but the thrust on the singular arc is weakly determined and differs by about 1e-2
/// between the two solvers, beyond the trajectory tolerance.
#[test]
fn goddard_ipm_and_ipopt_agree_on_50_intervals() {
    if backend_present("Ipopt", Ipopt::unavailable_reason()) {
        assert_agree("goddard", Some(50), "ipopt", &[], TRAJECTORY_RTOL);
    }
}

#[test]
fn pendulum_ipm_and_ipopt_agree() {
    if backend_present("Ipopt", Ipopt::unavailable_reason()) {
        assert_agree("pendulum", None, "ipopt", &[], TRAJECTORY_RTOL);
    }
}

/// The swing-up has several local minima; from the file's guess (q along a straight
/// line, dq at the matching constant rate) both reach the same one.
#[test]
fn two_link_arm_ipm_and_ipopt_agree() {
    if backend_present("Ipopt", Ipopt::unavailable_reason()) {
        assert_agree("two_link_arm", None, "ipopt", &[], TRAJECTORY_RTOL);
    }
}

#[test]
fn robust_two_link_arm_ipm_and_ipopt_agree() {
    if backend_present("Ipopt", Ipopt::unavailable_reason()) {
        assert_agree("robust_two_link_arm", None, "ipopt", &[], TRAJECTORY_RTOL);
    }
}

/// SLSQP (dense, BFGS) on 10 intervals. It stops on `xtol_rel`, with no dual test, so
/// its trajectory is held to 1e-3. On the pendulum both reach the same optimum; on the
/// cart-pole SLSQP finds a lower local minimum (64.49 vs ipm's 66.10), and each backend
/// started at the other's answer stays there.
#[test]
fn nlopt_slsqp_agrees_with_ipm_on_small_meshes() {
    if !backend_present("NLopt", Nlopt::unavailable_reason()) {
        return;
    }
    let slsqp = [("algorithm", "slsqp")];
    assert_agree("pendulum", Some(10), "nlopt", &slsqp, 1e-3);
    assert_each_confirms_the_other("cart_pole", Some(10), "nlopt", &slsqp, 1e-3);
}

/// `brace solve --solver ipopt` writes an optimal solution.json, at the objective ipm
/// reaches through the library, and prints the iteration table from the callback.
#[test]
fn cli_solves_the_cart_pole_with_ipopt() {
    if !backend_present("Ipopt", Ipopt::unavailable_reason()) {
        return;
    }
    let dir = scratch("ipopt");
    let out = brace_in(
        &dir,
        &[
            "solve",
            &example_path("cart_pole"),
            "--solver",
            "ipopt",
            "--out",
            "result",
        ],
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "stderr: {stderr}");
    assert!(stderr.contains("solver: ipopt"), "{stderr}");
    assert!(
        stderr.contains("iter      objective    inf_pr"),
        "no iteration table: {stderr}"
    );
    let text = std::fs::read_to_string(dir.join("result/solution.json")).expect("solution.json");
    let sol: serde_json::Value = serde_json::from_str(&text).expect("valid JSON");
    assert_eq!(sol["status"], "optimal");
    assert_eq!(sol["solver"], "ipopt");
    let f = sol["objective"].as_f64().expect("objective");
    let ipm = solve_with(&example_source("cart_pole"), "ipm", &[], None);
    assert!(
        (f - ipm.objective).abs() <= OBJECTIVE_RTOL * ipm.objective.abs(),
        "CLI ipopt {f} vs ipm {}",
        ipm.objective
    );
}

/// Options reach the backend: one NLopt does not have is refused (exit 2; the CLI checks
/// the backend's list of keys) and an evaluation limit is honoured (a run stopped early
/// is not optimal: exit 5).
#[test]
fn cli_passes_options_to_nlopt() {
    if !backend_present("NLopt", Nlopt::unavailable_reason()) {
        return;
    }
    let dir = scratch("nlopt");
    let source = dir.join("pendulum10.brace");
    std::fs::write(&source, example_at("pendulum", Some(10))).unwrap();
    let source = source.to_str().unwrap();
    let out = brace_in(
        &dir,
        &[
            "solve",
            source,
            "--solver",
            "nlopt",
            "--option",
            "mu_init=0.1",
        ],
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("`mu_init` is not an option of nlopt"));
    let out = brace_in(
        &dir,
        &[
            "solve",
            source,
            "--solver",
            "nlopt",
            "--option",
            "max_eval=3",
            "--out",
            "r",
        ],
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(5), "stderr: {stderr}");
    assert!(stderr.contains("iterations: 3"), "{stderr}");
}

#[test]
fn cli_rejects_an_unknown_solver_with_exit_2() {
    let dir = scratch("unknown");
    let out = brace_in(
        &dir,
        &["solve", &example_path("cart_pole"), "--solver", "snopt"],
    );
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("snopt") && stderr.contains("ipopt"),
        "{stderr}"
    );
    assert!(!dir.join("cart_pole").exists(), "nothing is written");
}

/// An option Ipopt rejects (it checks them when the solve starts) is a usage error.
#[test]
fn cli_reports_an_option_ipopt_rejects_with_exit_2() {
    if !backend_present("Ipopt", Ipopt::unavailable_reason()) {
        return;
    }
    let dir = scratch("ipopt-option");
    let out = brace_in(
        &dir,
        &[
            "solve",
            &example_path("cart_pole"),
            "--solver",
            "ipopt",
            "--option",
            "no_such_option=1",
        ],
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr: {stderr}");
    assert!(stderr.contains("no_such_option"), "{stderr}");
}
