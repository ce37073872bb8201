//! Benchmark: faer LDL^T on the flagship's KKT matrices (symbolic analysis, numeric
//! factorisation, refined solve), and `ipm` on a large banded optimal-control NLP.
//!
//! `cargo bench -p brace-solvers --bench kkt` (the matrices are `tests/data/kkt/`, or `kkt/`
//! under `BRACE_SHARED_DIR` if set; `OCP_INTERVALS` changes the NLP size).

#[path = "../tests/ipm_common/mod.rs"]
mod ipm_common;
#[path = "../tests/kkt_common/mod.rs"]
mod kkt_common;

use std::time::Instant;

use brace_solvers::Solver;
use brace_solvers::ipm::IpmSolver;
use brace_solvers::ipm::faer_ldl::{FactorVariant, FaerLdl};
use brace_solvers::ipm::inertia::{InertiaCorrector, InertiaSettings};
use brace_solvers::ipm::kkt::KktSystem;
use ipm_common::Pendulum;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn bench_kkt() {
    println!("faer LDL^T (AMD) on the flagship KKT matrices, Sigma = 1 on bounded entries");
    println!(
        "(symbolic: pattern + analysis; numeric and solve: median of 20; ratio: numeric vs auto)"
    );
    println!(
        "{:<20} {:>6} {:>7} {:>8} {:>8} {:>10} {:>10} {:>8} {:>10} {:>4} {:>6}",
        "case",
        "kernel",
        "n+m",
        "nnz(K)",
        "nnz(L)",
        "symbolic",
        "numeric",
        "solve",
        "dw",
        "fact",
        "ratio"
    );
    for name in kkt_common::CASES {
        let case = kkt_common::load(name);
        let st = case.structure();
        let nw = st.n + st.slack_rows.len();
        let (z_l, z_u) = case.multipliers_for_sigma(&st, &vec![1.0; nw]);
        let mut auto_numeric = 0.0;
        for variant in [
            FactorVariant::Auto,
            FactorVariant::Simplicial,
            FactorVariant::Supernodal,
        ] {
            let t = Instant::now();
            let mut kkt =
                KktSystem::new(st.clone(), FaerLdl::with_variant(variant)).expect("analysis");
            let symbolic = t.elapsed().as_secs_f64();
            kkt.set_point(
                &case.h,
                &case.j,
                &vec![1.0; st.lower.len()],
                &vec![1.0; st.upper.len()],
                &z_l,
                &z_u,
            );
            let mut corrector = InertiaCorrector::new(InertiaSettings::default());
            let reg = corrector
                .factor(&mut kkt, 0.1, false, 0.0)
                .expect("inertia correction");
            let numeric = median(
                (0..20)
                    .map(|_| {
                        let t = Instant::now();
                        kkt.factor(reg.delta_w, reg.delta_c).unwrap();
                        t.elapsed().as_secs_f64()
                    })
                    .collect(),
            );
            let mut rhs = st.zeros();
            rhs.fill(1.0);
            let mut sol = st.zeros();
            let solve = median(
                (0..20)
                    .map(|_| {
                        let t = Instant::now();
                        kkt.solve(&rhs, &mut sol).unwrap();
                        t.elapsed().as_secs_f64()
                    })
                    .collect(),
            );
            if variant == FactorVariant::Auto {
                auto_numeric = numeric;
            }
            let ldl = kkt.linear_solver();
            let kernel = match (variant, ldl.is_supernodal()) {
                (FactorVariant::Auto, Some(true)) => "auto:S",
                (FactorVariant::Auto, _) => "auto:s",
                (FactorVariant::Simplicial, _) => "simpl",
                (FactorVariant::Supernodal, _) => "super",
            };
            println!(
                "{:<20} {:>6} {:>7} {:>8} {:>8} {:>8.2}ms {:>8.2}ms {:>6.2}ms {:>10.3e} {:>4} {:>6.2}",
                name,
                kernel,
                st.n + st.m,
                kkt.pattern().nnz(),
                ldl.factor_nnz().unwrap_or(0),
                symbolic * 1e3,
                numeric * 1e3,
                solve * 1e3,
                reg.delta_w,
                reg.factorizations,
                numeric / auto_numeric
            );
        }
    }
}

fn bench_ocp() {
    let intervals: usize = std::env::var("OCP_INTERVALS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(4000);
    let horizon = 10.0;
    println!();
    println!(
        "ipm on a banded pendulum OCP: {intervals} intervals, {} variables, {} constraints",
        3 * intervals + 2,
        3 * intervals
    );
    println!(
        "{:<10} {:>14} {:>6} {:>10} {:>10} {:>20}",
        "mu", "status", "iter", "wall", "eval", "objective"
    );
    for strategy in ["monotone", "adaptive"] {
        let mut nlp = Pendulum::new(intervals, horizon);
        if let Some(t) = std::env::var("OCP_THETA0")
            .ok()
            .and_then(|v| v.parse().ok())
        {
            nlp.theta0 = t;
        }
        let mut solver = IpmSolver::default();
        let print_level = std::env::var("OCP_PRINT_LEVEL").unwrap_or_else(|_| "0".into());
        solver.set_option("print_level", &print_level).unwrap();
        solver.set_option("mu_strategy", strategy).unwrap();
        let sol = solver.solve(&mut nlp, None).expect("solve");
        println!(
            "{:<10} {:>14} {:>6} {:>8.3} s {:>8.3} s {:>20.12e}",
            strategy,
            sol.status.as_str(),
            sol.iterations,
            sol.solve_time.as_secs_f64(),
            sol.eval_time.as_secs_f64(),
            sol.objective
        );
    }
}

fn main() {
    bench_kkt();
    bench_ocp();
}
