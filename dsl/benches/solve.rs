//! Compile and solve times of every example with every integrator: ipm (with the share of
//! the solve spent in NLP evaluations, and its time relative to the example's own
//! integrator) and Ipopt on the same NLP in the same run, with the ratio ipm / Ipopt; then
//! the std-lib's ANYmal model (`base_shift`) at 10, 20 and 40 intervals, the same way.
//! Ipopt is skipped with a note when its library is not installed.
//!
//! Run: `cargo bench -p brace-dsl --bench solve`. Times are the best of 5 runs.

use std::time::Instant;

use brace_dsl::transcribe::transcribe;
use brace_solvers::ipm::IpmSolver;
use brace_solvers::ipopt::Ipopt;
use brace_solvers::{Solver, Status};

const EXAMPLES: [&str; 6] = [
    "brachistochrone",
    "cart_pole",
    "goddard",
    "pendulum",
    "robust_two_link_arm",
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

/// Best-of-5 solve time (s) and the last run's status and iterations.
fn best_solve(
    make: &dyn Fn() -> Box<dyn Solver>,
    model: &brace_dsl::Model,
) -> (f64, f64, Status, usize) {
    let (mut best, mut best_eval, mut status, mut iterations) =
        (f64::MAX, f64::MAX, Status::UserStop, 0);
    for _ in 0..5 {
        let mut t = transcribe(model).expect("transcribes");
        let s = make().solve(&mut t.nlp, None).expect("solver starts");
        best = best.min(s.solve_time.as_secs_f64());
        best_eval = best_eval.min(s.eval_time.as_secs_f64());
        status = s.status;
        iterations = s.iterations;
    }
    (best, best_eval, status, iterations)
}

fn main() {
    let ipopt = Ipopt::unavailable_reason().is_none();
    if !ipopt {
        eprintln!(
            "Ipopt not available: {}",
            Ipopt::unavailable_reason().unwrap_or_default()
        );
    }
    println!(
        "{:<16} {:<16} {:>6} {:>6} {:>11} {:>10} {:>10} {:>6} {:>16} {:>9} {:>10} {:>6} {:>10}",
        "example",
        "integrator",
        "n",
        "m",
        "compile ms",
        "solve ms",
        "eval ms",
        "iter",
        "status",
        "vs own",
        "ipopt ms",
        "iter",
        "ipm/ipopt"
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
            let mut best_compile = f64::MAX;
            let mut sizes = (0, 0);
            for _ in 0..5 {
                let start = Instant::now();
                let t = transcribe(&compiled.model).expect("transcribes");
                best_compile = best_compile.min(start.elapsed().as_secs_f64());
                use brace_solvers::Nlp;
                sizes = (t.nlp.num_variables(), t.nlp.num_constraints());
            }
            let ipm = || -> Box<dyn Solver> {
                let mut solver = IpmSolver::default();
                solver.set_option("print_level", "0").unwrap();
                Box::new(solver)
            };
            let (best_solve, best_eval, status, iterations) = best_solve(&ipm, &compiled.model);
            let reference = ipopt.then(|| best_solve_ipopt(&compiled.model));
            rows.push((
                integrator,
                sizes,
                best_compile,
                best_solve,
                best_eval,
                iterations,
                status,
                reference,
            ));
        }
        let baseline = rows.iter().find(|r| r.0 == own).map_or(1.0, |r| r.3);
        for (integrator, (n, m), c, s, e, it, st, reference) in rows {
            let ipopt_columns = match reference {
                Some((t, _, ist, iit)) => format!(
                    "{:>10.2} {iit:>6} {:>9.2}x{}",
                    t * 1e3,
                    s / t,
                    if ist == st {
                        ""
                    } else {
                        " (ipopt: other status)"
                    }
                ),
                None => format!("{:>10} {:>6} {:>10}", "-", "-", "-"),
            };
            println!(
                "{name:<16} {integrator:<16} {n:>6} {m:>6} {:>11.2} {:>10.2} {:>10.2} {it:>6} {:>16} {:>8.2}x {ipopt_columns}",
                c * 1e3,
                s * 1e3,
                e * 1e3,
                st.as_str(),
                s / baseline
            );
        }
    }
    anymal_rows(ipopt);
}

/// The std-lib's floating-base ANYmal model at the paper's mesh sizes (M = N + 1 = 11,
/// 21, 41): ipm and Ipopt on the same NLP, each with its objective (they may find
/// different local minima).
fn anymal_rows(ipopt: bool) {
    let path = std::path::PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../std-lib/models/anymal_kinova/base_shift.brace"
    ));
    println!();
    println!(
        "{:<24} {:>6} {:>6} {:>10} {:>10} {:>6} {:>14} {:>10} {:>6} {:>14} {:>10}",
        "std-lib model",
        "n",
        "m",
        "solve ms",
        "eval ms",
        "iter",
        "objective",
        "ipopt ms",
        "iter",
        "objective",
        "ipm/ipopt"
    );
    for intervals in [10, 20, 40] {
        let options = brace_dsl::Options::default().set("intervals", &intervals.to_string());
        let compiled = brace_dsl::load_file_with(&path, &options).expect("base_shift compiles");
        let model = &compiled.model;
        let (n, m) = {
            use brace_solvers::Nlp;
            let t = transcribe(model).expect("transcribes");
            (t.nlp.num_variables(), t.nlp.num_constraints())
        };
        let ipm = || -> Box<dyn Solver> {
            let mut solver = IpmSolver::default();
            solver.set_option("print_level", "0").unwrap();
            Box::new(solver)
        };
        let objective = |make: &dyn Fn() -> Box<dyn Solver>| {
            let mut t = transcribe(model).expect("transcribes");
            let s = make().solve(&mut t.nlp, None).expect("solver starts");
            s.objective
        };
        let (s, e, st, it) = best_solve(&ipm, model);
        let f = objective(&ipm);
        let reference = ipopt.then(|| {
            let r = best_solve_ipopt(model);
            (r, objective(&|| Box::new(Ipopt::new())))
        });
        let ipopt_columns = match reference {
            Some(((t, _, _, iit), g)) => {
                format!("{:>10.1} {iit:>6} {g:>14.6e} {:>9.2}x", t * 1e3, s / t)
            }
            None => format!("{:>10} {:>6} {:>14} {:>10}", "-", "-", "-", "-"),
        };
        println!(
            "{:<24} {n:>6} {m:>6} {:>10.1} {:>10.1} {it:>6} {f:>14.6e} {ipopt_columns}   ({})",
            format!("base_shift N={intervals}"),
            s * 1e3,
            e * 1e3,
            st.as_str()
        );
    }
}

fn best_solve_ipopt(model: &brace_dsl::Model) -> (f64, f64, Status, usize) {
    best_solve(&|| Box::new(Ipopt::new()), model)
}
