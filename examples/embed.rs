//! Embedding the brace compiler: compile a problem file, list and override its params,
//! transcribe, solve with ipm and an option, and read the solution by name.
//!
//! Run: `cargo run --release -p brace-dsl --example embed`.

use std::path::Path;
use std::process::ExitCode;

use brace_dsl::transcribe::transcribe;
use brace_solvers::ipm::IpmSolver;
use brace_solvers::{Solver, Status};

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::FAILURE
        }
    }
}

fn run() -> Result<(), String> {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/cart_pole.brace");

    // The params with their shapes and default values.
    let defaults = brace_dsl::load_file(&file).map_err(|e| e.to_string())?;
    println!("params of `{}`:", defaults.model.name);
    for (name, value) in &defaults.model.params {
        println!("  {name}: {} = {value}", value.shape);
    }

    // Recompile with a tighter force limit (the value is brace syntax, as for `--set`).
    let options = brace_dsl::Options::default().set("u_max", "10");
    let compiled = brace_dsl::load_file_with(&file, &options).map_err(|e| e.to_string())?;
    let model = &compiled.model;
    let mut transcription = transcribe(model)
        .map_err(|d| brace_dsl::diagnostics::render_all(&compiled.sources, &[*d], false))?;

    let mut solver = IpmSolver::default();
    solver
        .set_option("print_level", "0")
        .map_err(|e| e.to_string())?;
    let solution = solver
        .solve(&mut transcription.nlp, None)
        .map_err(|e| e.to_string())?;
    // The NLP minimises; `objective_sign` restores the user's sense for `maximize`.
    let objective = transcription.objective_sign * solution.objective;
    println!(
        "status: {}, objective: {objective:.6}, iterations: {}",
        solution.status, solution.iterations
    );
    if solution.status != Status::Optimal {
        return Err(format!("not solved: {}", solution.status));
    }

    let trajectory = transcription.trajectory(model, &solution.x);
    let u = trajectory.get("u").ok_or("no control `u`")?;
    let x = trajectory.get("x").ok_or("no state `x`")?;
    let peak = u.values.iter().map(|v| v[0].abs()).fold(0.0, f64::max);
    println!("max |u| = {peak:.4} N over {} intervals", u.values.len());
    for k in [0, model.intervals / 2, model.intervals] {
        let [p, theta, ..] = x.values[k][..] else {
            return Err("`x` has fewer than 2 entries".into());
        };
        println!(
            "t = {:.2} s: cart at {p:+.4} m, pole at {theta:+.4} rad",
            trajectory.times[k]
        );
    }
    Ok(())
}
