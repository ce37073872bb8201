//! Benchmark: every backend on the conformance suite and on the large banded NLPs (the
//! double integrator and the hanging chain, N intervals each); prints iterations and wall
//! time per problem and, for every backend, the ratio to the baseline (Ipopt).
//!
//! `cargo bench -p brace-solvers --bench suite [-- --sizes 1000,4000,10000 --repeat 3]`
//!
//! Adding a backend is one entry in [`backends`].

use std::time::{Duration, Instant};

use brace_solvers::ipm::IpmSolver;
use brace_solvers::ipopt::Ipopt;
use brace_solvers::nlopt::Nlopt;
use brace_solvers::testset::{self, TestProblem};
use brace_solvers::{Solution, Solver};

struct Backend {
    label: &'static str,
    make: fn() -> Box<dyn Solver>,
    available: fn() -> bool,
    /// Dense methods are run on problems with at most 50 variables only.
    small_only: bool,
}

/// The backend the others are compared with.
const BASELINE: &str = "ipopt";

fn backends() -> Vec<Backend> {
    vec![
        Backend {
            label: "ipopt",
            make: || Box::new(Ipopt::new()),
            available: || Ipopt::unavailable_reason().is_none(),
            small_only: false,
        },
        Backend {
            label: "ipm",
            make: || {
                let mut s = IpmSolver::default();
                s.set_option("print_level", "0").unwrap();
                Box::new(s)
            },
            available: || true,
            small_only: false,
        },
        Backend {
            label: "nlopt-slsqp",
            make: || Box::new(Nlopt::new()),
            available: || Nlopt::unavailable_reason().is_none(),
            small_only: true,
        },
    ]
}

struct Options {
    sizes: Vec<usize>,
    repeat: usize,
}

fn parse_args() -> Options {
    let mut options = Options {
        sizes: vec![1000, 4000, 10000],
        repeat: 3,
    };
    let args: Vec<String> = std::env::args().collect();
    let mut i = 1;
    while i < args.len() {
        match (args[i].as_str(), args.get(i + 1)) {
            ("--sizes", Some(v)) => {
                options.sizes = v.split(',').filter_map(|s| s.trim().parse().ok()).collect();
                i += 1;
            }
            ("--repeat", Some(v)) => {
                options.repeat = v.parse().unwrap_or(3).max(1);
                i += 1;
            }
            _ => {} // cargo passes `--bench`
        }
        i += 1;
    }
    options
}

/// One backend on one problem: the fastest of `repeat` solves (a fresh problem each time).
struct Run {
    status: String,
    iterations: usize,
    time: Duration,
}

fn run(backend: &Backend, make_problem: &dyn Fn() -> TestProblem, repeat: usize) -> Run {
    let mut best: Option<Run> = None;
    for _ in 0..repeat {
        let mut p = make_problem();
        let mut solver = (backend.make)();
        let start = Instant::now();
        let result: Result<Solution, _> = solver.solve(p.nlp.as_mut(), None);
        let time = start.elapsed();
        let run = match result {
            Ok(sol) => Run {
                status: sol.status.to_string(),
                iterations: sol.iterations,
                time,
            },
            Err(e) => Run {
                status: format!("error: {e}"),
                iterations: 0,
                time,
            },
        };
        if best.as_ref().is_none_or(|b| run.time < b.time) {
            best = Some(run);
        }
    }
    best.expect("repeat >= 1")
}

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let k = v.len() / 2;
    if v.len() % 2 == 1 {
        v[k]
    } else {
        0.5 * (v[k - 1] + v[k])
    }
}

fn main() {
    let options = parse_args();
    let backends: Vec<Backend> = backends()
        .into_iter()
        .filter(|b| {
            let ok = (b.available)();
            if !ok {
                eprintln!("skipping {}: library not available", b.label);
            }
            ok
        })
        .collect();
    let names: Vec<String> = testset::all().into_iter().map(|p| p.name).collect();
    let mut cases: Vec<(String, Box<dyn Fn() -> TestProblem>)> = names
        .iter()
        .map(|name| {
            let owned = name.clone();
            let make: Box<dyn Fn() -> TestProblem> =
                Box::new(move || testset::by_name(&owned).expect("suite problem"));
            (name.clone(), make)
        })
        .collect();
    for &n in &options.sizes {
        let make: Box<dyn Fn() -> TestProblem> = Box::new(move || testset::double_integrator(n));
        cases.push((format!("double_integrator_{n}"), make));
        let make: Box<dyn Fn() -> TestProblem> = Box::new(move || testset::hanging_chain(n));
        cases.push((format!("hanging_chain_{n}"), make));
    }

    print!("{:<26} {:>6} {:>6}", "problem", "n", "m");
    for b in &backends {
        print!(" | {:>20} {:>5} {:>10}", b.label, "iter", "ms");
    }
    for b in backends.iter().filter(|b| b.label != BASELINE) {
        print!(
            " | {:>9} {:>9}",
            format!("it/{BASELINE}"),
            format!("t/{BASELINE}")
        );
        let _ = b;
    }
    println!();

    let mut ratios: Vec<(Vec<f64>, Vec<f64>)> = vec![(Vec::new(), Vec::new()); backends.len()];
    for (name, make) in &cases {
        let probe = make();
        let (n, m) = (probe.nlp.num_variables(), probe.nlp.num_constraints());
        let small = probe.is_small();
        drop(probe);
        print!("{name:<26} {n:>6} {m:>6}");
        let runs: Vec<Option<Run>> = backends
            .iter()
            .map(|b| (!b.small_only || small).then(|| run(b, make.as_ref(), options.repeat)))
            .collect();
        for r in &runs {
            match r {
                Some(r) => print!(
                    " | {:>20} {:>5} {:>10.3}",
                    r.status,
                    r.iterations,
                    r.time.as_secs_f64() * 1e3
                ),
                None => print!(" | {:>20} {:>5} {:>10}", "-", "-", "-"),
            }
        }
        let base = backends
            .iter()
            .position(|b| b.label == BASELINE)
            .and_then(|i| runs[i].as_ref());
        for (i, b) in backends.iter().enumerate() {
            if b.label == BASELINE {
                continue;
            }
            match (&runs[i], base) {
                (Some(r), Some(base)) if base.iterations > 0 => {
                    let it = r.iterations as f64 / base.iterations as f64;
                    let t = r.time.as_secs_f64() / base.time.as_secs_f64();
                    ratios[i].0.push(it);
                    ratios[i].1.push(t);
                    print!(" | {it:>9.2} {t:>9.2}");
                }
                _ => print!(" | {:>9} {:>9}", "-", "-"),
            }
        }
        println!();
    }
    println!();
    for (i, b) in backends.iter().enumerate() {
        if b.label != BASELINE && !ratios[i].0.is_empty() {
            println!(
                "{}: median iterations / {BASELINE} = {:.2}, median time / {BASELINE} = {:.2} over {} problems",
                b.label,
                median(ratios[i].0.clone()),
                median(ratios[i].1.clone()),
                ratios[i].0.len()
            );
        }
    }
    println!(
        "(NLopt counts objective evaluations as iterations; times are the best of {} runs)",
        options.repeat
    );
}
