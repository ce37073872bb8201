//! Issue 13's scale check: the README's double integrator (move 1 m in 1 s from rest to
//! rest, least integral of a^2; optimum 12) at 10^3 to 10^6 mesh intervals, with ipm and,
//! when its library is installed, Ipopt on the same NLP in the same run: status,
//! iterations, transcription and solve times, the time per interval relative to the
//! smallest mesh, and the objective's distance from 12.
//!
//! Run: `cargo bench -p brace-dsl --bench mesh_scaling` (about two minutes, and 5 GB at
//! 10^6). Ipopt runs up to 10^5 intervals only (48 s there with its MUMPS, against 2.7 s
//! for ipm; 10^6 would take many minutes). `BRACE_MESH_MAX=100000` stops earlier.

use std::time::Instant;

use brace_dsl::transcribe::transcribe;
use brace_solvers::Solver;
use brace_solvers::ipm::IpmSolver;
use brace_solvers::ipopt::Ipopt;

/// The largest mesh Ipopt is run at.
const IPOPT_MAX: usize = 100_000;

fn model(intervals: usize) -> String {
    format!(
        "problem move {{
    horizon 1.0
    mesh {intervals}
    state p: real
    state v: real
    control a: real in [-10, 10]
    dynamics {{ der(p) == v; der(v) == a }}
    at start: [p, v] == [0, 0]
    at end: [p, v] == [1, 0]
    minimize integral(a^2)
}}
"
    )
}

fn main() {
    let max: usize = std::env::var("BRACE_MESH_MAX")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1_000_000);
    let ipopt = Ipopt::unavailable_reason().is_none();
    if !ipopt {
        println!("Ipopt is not installed: ipm alone");
    }
    println!(
        "{:>9} {:<6} {:<18} {:>5} {:>12} {:>10} {:>15} {:>12}",
        "N", "solver", "status", "iter", "transcribe s", "solve s", "solve/N vs 1e3", "f - 12"
    );
    let mut per_interval: Vec<(&str, f64)> = Vec::new();
    let mut n = 1_000;
    while n <= max {
        let source = model(n);
        let compiled = brace_dsl::compile(&source).expect("the model compiles");
        type MakeSolver = Box<dyn Fn() -> Box<dyn Solver>>;
        let solvers: Vec<(&str, MakeSolver)> = {
            let mut v: Vec<(&str, MakeSolver)> = vec![(
                "ipm",
                Box::new(|| {
                    let mut s = IpmSolver::default();
                    s.set_option("print_level", "0").unwrap();
                    Box::new(s) as Box<dyn Solver>
                }),
            )];
            if ipopt && n <= IPOPT_MAX {
                v.push((
                    "ipopt",
                    Box::new(|| {
                        let mut s = Ipopt::new();
                        s.set_option("print_level", "0").unwrap();
                        Box::new(s) as Box<dyn Solver>
                    }),
                ));
            }
            v
        };
        for (name, make) in &solvers {
            let started = Instant::now();
            let mut t = transcribe(&compiled.model).expect("transcribes");
            let transcribe_s = started.elapsed().as_secs_f64();
            let s = make().solve(&mut t.nlp, None).expect("solver starts");
            let solve_s = s.solve_time.as_secs_f64();
            let rate = solve_s / n as f64;
            let base = match per_interval.iter().find(|(k, _)| k == name) {
                Some(&(_, r)) => r,
                None => {
                    per_interval.push((name, rate));
                    rate
                }
            };
            println!(
                "{n:>9} {name:<6} {:<18} {:>5} {transcribe_s:>12.3} {solve_s:>10.3} {:>15.2} {:>12.2e}",
                s.status.to_string(),
                s.iterations,
                rate / base,
                s.objective - 12.0
            );
        }
        n *= 10;
    }
}
