//! Compile and solve times of every example with every integrator (ipm), and the share
//! of the solve spent in NLP evaluations; the baseline for the ratio column is the
//! example's own integrator in the same run.
//!
//! Run: `cargo bench -p brace-dsl --bench solve`. Times are the best of 5 runs.

use std::time::Instant;

use brace_dsl::transcribe::transcribe;
use brace_solvers::ipm::IpmSolver;
use brace_solvers::{Solver, Status};

const EXAMPLES: [&str; 5] = [
    "brachistochrone",
    "cart_pole",
    "goddard",
    "pendulum",
    "two_link_arm",
];
const INTEGRATORS: [&str; 4] = ["euler", "backward_euler", "trapezoidal", "hermite_simpson"];

fn with_integrator(source: &str, name: &str) -> String {
    source
        .lines()
        .map(|l| {
            if l.trim_start().starts_with("integrator ") {
                format!("    integrator {name}")
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

fn main() {
    println!(
        "{:<16} {:<16} {:>6} {:>6} {:>11} {:>10} {:>10} {:>6} {:>16} {:>9}",
        "example",
        "integrator",
        "n",
        "m",
        "compile ms",
        "solve ms",
        "eval ms",
        "iter",
        "status",
        "vs own"
    );
    for name in EXAMPLES {
        let path = format!("{}/../examples/{name}.brace", env!("CARGO_MANIFEST_DIR"));
        let source = std::fs::read_to_string(&path).expect("example");
        let own = source
            .lines()
            .find_map(|l| l.trim_start().strip_prefix("integrator "))
            .unwrap_or("euler")
            .trim()
            .to_string();
        let mut rows = Vec::new();
        for integrator in INTEGRATORS {
            let src = with_integrator(&source, integrator);
            let compiled = brace_dsl::compile(&src).expect("compiles");
            let (mut best_compile, mut best_solve, mut best_eval) = (f64::MAX, f64::MAX, f64::MAX);
            let (mut status, mut iterations, mut sizes) = (Status::UserStop, 0, (0, 0));
            for _ in 0..5 {
                let start = Instant::now();
                let mut t = transcribe(&compiled.model).expect("transcribes");
                best_compile = best_compile.min(start.elapsed().as_secs_f64());
                let mut solver = IpmSolver::default();
                solver.set_option("print_level", "0").unwrap();
                let s = solver.solve(&mut t.nlp, None).expect("solves");
                best_solve = best_solve.min(s.solve_time.as_secs_f64());
                best_eval = best_eval.min(s.eval_time.as_secs_f64());
                status = s.status;
                iterations = s.iterations;
                use brace_solvers::Nlp;
                sizes = (t.nlp.num_variables(), t.nlp.num_constraints());
            }
            rows.push((
                integrator,
                sizes,
                best_compile,
                best_solve,
                best_eval,
                iterations,
                status,
            ));
        }
        let baseline = rows.iter().find(|r| r.0 == own).map_or(1.0, |r| r.3);
        for (integrator, (n, m), c, s, e, it, st) in rows {
            println!(
                "{name:<16} {integrator:<16} {n:>6} {m:>6} {:>11.2} {:>10.2} {:>10.2} {it:>6} {:>16} {:>8.2}x",
                c * 1e3,
                s * 1e3,
                e * 1e3,
                st.as_str(),
                s / baseline
            );
        }
    }
}
