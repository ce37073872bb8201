//! Solve one problem of the conformance suite with `ipm`, printing the iteration table:
//! `cargo run --release -p brace-solvers --example ipm_one -- hs071 [key=value ...]`.

use brace_solvers::Solver;
use brace_solvers::ipm::IpmSolver;
use brace_solvers::testset;

fn main() {
    let mut args = std::env::args().skip(1);
    let Some(name) = args.next() else {
        eprintln!("usage: ipm_one PROBLEM [key=value ...]");
        std::process::exit(2);
    };
    let Some(mut problem) = testset::by_name(&name) else {
        eprintln!("no problem `{name}` in the suite");
        std::process::exit(2);
    };
    let mut solver = IpmSolver::default();
    for option in args {
        let Some((k, v)) = option.split_once('=') else {
            eprintln!("options are key=value, got `{option}`");
            std::process::exit(2);
        };
        if let Err(e) = solver.set_option(k, v) {
            eprintln!("{e}");
            std::process::exit(2);
        }
    }
    match solver.solve(problem.nlp.as_mut(), None) {
        Ok(sol) => println!(
            "{}: {} in {} iterations, f = {:.12e}, x = {:?}",
            name, sol.status, sol.iterations, sol.objective, sol.x
        ),
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(1);
        }
    }
}
