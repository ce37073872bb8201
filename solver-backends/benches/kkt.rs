//! Benchmark: faer LDL^T on the flagship's KKT matrices (symbolic analysis, numeric
//! factorisation, refined solve), and `ipm` on a large banded optimal-control NLP.
//!
//! `cargo bench -p brace-solvers --bench kkt` (set `BRACE_SHARED_DIR` if `shared/` is
//! not next to the repository; `OCP_INTERVALS` to change the NLP size).

#[path = "../tests/kkt_common/mod.rs"]
mod kkt_common;

use std::time::Instant;

use brace_solvers::ipm::IpmSolver;
use brace_solvers::ipm::faer_ldl::FaerLdl;
use brace_solvers::ipm::inertia::{InertiaCorrector, InertiaSettings};
use brace_solvers::ipm::kkt::KktSystem;
use brace_solvers::{EvalError, Nlp, Solver};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn bench_kkt() {
    println!("faer LDL^T (AMD) on the flagship KKT matrices, Sigma = 1 on bounded entries");
    println!(
        "{:<20} {:>7} {:>8} {:>8} {:>5} {:>10} {:>11} {:>10} {:>10} {:>4}",
        "case", "n+m", "nnz(K)", "nnz(L)", "kind", "symbolic", "numeric", "solve", "dw", "fact"
    );
    for name in kkt_common::CASES {
        let case = kkt_common::load(name);
        let st = case.structure();
        let nw = st.n + st.slack_rows.len();
        let (z_l, z_u) = case.multipliers_for_sigma(&st, &vec![1.0; nw]);
        let t = Instant::now();
        let mut kkt = KktSystem::new(st.clone(), FaerLdl::new()).expect("analysis");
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
        let numeric: Vec<f64> = (0..20)
            .map(|_| {
                let t = Instant::now();
                kkt.factor(reg.delta_w, reg.delta_c).unwrap();
                t.elapsed().as_secs_f64()
            })
            .collect();
        let mut rhs = st.zeros();
        rhs.fill(1.0);
        let mut sol = st.zeros();
        let solves: Vec<f64> = (0..20)
            .map(|_| {
                let t = Instant::now();
                kkt.solve(&rhs, &mut sol).unwrap();
                t.elapsed().as_secs_f64()
            })
            .collect();
        let ldl = kkt.linear_solver();
        println!(
            "{:<20} {:>7} {:>8} {:>8} {:>5} {:>8.2}ms {:>9.2}ms {:>8.2}ms {:>10.3e} {:>4}",
            name,
            st.n + st.m,
            kkt.pattern().nnz(),
            ldl.factor_nnz().unwrap_or(0),
            if ldl.is_supernodal() == Some(true) {
                "super"
            } else {
                "simpl"
            },
            symbolic * 1e3,
            median(numeric) * 1e3,
            median(solves) * 1e3,
            reg.delta_w,
            reg.factorizations
        );
    }
}

/// Pendulum brought to rest: states (theta, omega) at N+1 mesh points, torque u on N
/// intervals, semi-implicit Euler defects, `|u| <= u_max`, a speed limit `|omega + omega^3 / 20| <= 40`
/// as an inequality row, the initial state fixed. Banded Jacobian and diagonal Hessian.
struct Pendulum {
    intervals: usize,
    h: f64,
}

impl Pendulum {
    fn theta(k: usize) -> usize {
        3 * k
    }
    fn omega(k: usize) -> usize {
        3 * k + 1
    }
    fn u(k: usize) -> usize {
        3 * k + 2
    }
}

impl Nlp for Pendulum {
    fn num_variables(&self) -> usize {
        3 * self.intervals + 2
    }
    fn num_constraints(&self) -> usize {
        3 * self.intervals
    }
    fn variable_bounds(&self, l: &mut [f64], u: &mut [f64]) {
        l.fill(f64::NEG_INFINITY);
        u.fill(f64::INFINITY);
        for k in 0..self.intervals {
            l[Self::u(k)] = -0.6;
            u[Self::u(k)] = 0.6;
        }
        l[0] = 1.0;
        u[0] = 1.0;
        l[1] = 0.0;
        u[1] = 0.0;
    }
    fn constraint_bounds(&self, l: &mut [f64], u: &mut [f64]) {
        for k in 0..self.intervals {
            l[3 * k] = 0.0;
            u[3 * k] = 0.0;
            l[3 * k + 1] = 0.0;
            u[3 * k + 1] = 0.0;
            l[3 * k + 2] = -40.0;
            u[3 * k + 2] = 40.0;
        }
    }
    fn initial_point(&self, x: &mut [f64]) {
        // the initial posture held (a static guess, as for the flagship)
        x.fill(0.0);
        for k in 0..=self.intervals {
            x[Self::theta(k)] = 1.0;
        }
    }
    fn objective(&mut self, x: &[f64]) -> Result<f64, EvalError> {
        let mut f = 0.0;
        for k in 0..self.intervals {
            let (t, w, u) = (x[Self::theta(k + 1)], x[Self::omega(k + 1)], x[Self::u(k)]);
            f += self.h * (t * t + 0.1 * w * w + 0.01 * u * u);
        }
        Ok(f)
    }
    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
        g.fill(0.0);
        for k in 0..self.intervals {
            g[Self::theta(k + 1)] = 2.0 * self.h * x[Self::theta(k + 1)];
            g[Self::omega(k + 1)] = 0.2 * self.h * x[Self::omega(k + 1)];
            g[Self::u(k)] = 0.02 * self.h * x[Self::u(k)];
        }
        Ok(())
    }
    fn constraints(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
        let h = self.h;
        for k in 0..self.intervals {
            let (t, w, u) = (x[Self::theta(k)], x[Self::omega(k)], x[Self::u(k)]);
            g[3 * k] = x[Self::theta(k + 1)] - t - h * x[Self::omega(k + 1)];
            g[3 * k + 1] = x[Self::omega(k + 1)] - w - h * (-9.81 * t.sin() - 0.1 * w + u);
            let w1 = x[Self::omega(k + 1)];
            g[3 * k + 2] = w1 + 0.05 * w1.powi(3);
        }
        Ok(())
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        let mut s = Vec::new();
        for k in 0..self.intervals {
            let r = 3 * k;
            s.extend([
                (r, Self::theta(k + 1)),
                (r, Self::theta(k)),
                (r, Self::omega(k + 1)),
            ]);
            s.extend([
                (r + 1, Self::omega(k + 1)),
                (r + 1, Self::omega(k)),
                (r + 1, Self::theta(k)),
                (r + 1, Self::u(k)),
            ]);
            s.push((r + 2, Self::omega(k + 1)));
        }
        s
    }
    fn jacobian_values(&mut self, x: &[f64], v: &mut [f64]) -> Result<(), EvalError> {
        let h = self.h;
        for k in 0..self.intervals {
            let t = x[Self::theta(k)];
            let o = 8 * k;
            v[o..o + 8].copy_from_slice(&[
                1.0,
                -1.0,
                -h,
                1.0,
                -1.0 + 0.1 * h,
                9.81 * h * t.cos(),
                -h,
                1.0 + 0.15 * x[Self::omega(k + 1)].powi(2),
            ]);
        }
        Ok(())
    }
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        (0..self.num_variables()).map(|i| (i, i)).collect()
    }
    fn hessian_values(
        &mut self,
        x: &[f64],
        sigma: f64,
        lambda: &[f64],
        v: &mut [f64],
    ) -> Result<(), EvalError> {
        v.fill(0.0);
        let h = self.h;
        for k in 0..self.intervals {
            v[Self::theta(k + 1)] += sigma * 2.0 * h;
            v[Self::omega(k + 1)] +=
                sigma * 0.2 * h + 0.3 * x[Self::omega(k + 1)] * lambda[3 * k + 2];
            v[Self::u(k)] += sigma * 0.02 * h;
            v[Self::theta(k)] += lambda[3 * k + 1] * (-h) * (-9.81 * (-x[Self::theta(k)].sin()));
        }
        Ok(())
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
        let mut nlp = Pendulum {
            intervals,
            h: horizon / intervals as f64,
        };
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
