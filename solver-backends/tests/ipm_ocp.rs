//! `ipm` on the banded pendulum optimal-control problem of the benchmark, at a size that
//! runs quickly: the problem's own derivatives checked by central differences, then both
//! barrier strategies solved to the same optimum. Run with `--release`.

mod ipm_common;

use brace_solvers::ipm::IpmSolver;
use brace_solvers::{Nlp, Solver, Status};
use ipm_common::Pendulum;

fn test_point(nlp: &Pendulum) -> Vec<f64> {
    let n = nlp.num_variables();
    (0..n)
        .map(|i| 0.3 * ((i as f64) * 0.7).sin() + 0.1)
        .collect()
}

#[test]
fn pendulum_derivatives_match_central_differences() {
    let mut nlp = Pendulum::new(20, 2.0);
    let (n, m) = (nlp.num_variables(), nlp.num_constraints());
    let x = test_point(&nlp);
    let lambda: Vec<f64> = (0..m).map(|j| ((j as f64) * 1.3).cos()).collect();
    let sigma = 0.7;
    let eps = 1e-6;
    let mut grad = vec![0.0; n];
    nlp.gradient(&x, &mut grad).unwrap();
    let js = nlp.jacobian_structure();
    let mut jv = vec![0.0; js.len()];
    nlp.jacobian_values(&x, &mut jv).unwrap();
    let mut jac = vec![vec![0.0; n]; m];
    for (k, &(r, c)) in js.iter().enumerate() {
        jac[r][c] += jv[k];
    }
    // grad of the Lagrangian sigma f + lambda' g, for the Hessian check
    let lagrangian_gradient = |nlp: &mut Pendulum, x: &[f64]| -> Vec<f64> {
        let mut g = vec![0.0; n];
        nlp.gradient(x, &mut g).unwrap();
        g.iter_mut().for_each(|v| *v *= sigma);
        let mut jv = vec![0.0; js.len()];
        nlp.jacobian_values(x, &mut jv).unwrap();
        for (k, &(r, c)) in js.iter().enumerate() {
            g[c] += lambda[r] * jv[k];
        }
        g
    };
    let hs = nlp.hessian_structure();
    let mut hv = vec![0.0; hs.len()];
    nlp.hessian_values(&x, sigma, &lambda, &mut hv).unwrap();
    let mut hess = vec![vec![0.0; n]; n];
    for (k, &(r, c)) in hs.iter().enumerate() {
        hess[r][c] += hv[k];
        if r != c {
            hess[c][r] += hv[k];
        }
    }
    let mut worst = 0.0f64;
    for i in 0..n {
        let mut xp = x.clone();
        let mut xm = x.clone();
        xp[i] += eps;
        xm[i] -= eps;
        let fd = (nlp.objective(&xp).unwrap() - nlp.objective(&xm).unwrap()) / (2.0 * eps);
        worst = worst.max((fd - grad[i]).abs());
        let (mut gp, mut gm) = (vec![0.0; m], vec![0.0; m]);
        nlp.constraints(&xp, &mut gp).unwrap();
        nlp.constraints(&xm, &mut gm).unwrap();
        for r in 0..m {
            worst = worst.max(((gp[r] - gm[r]) / (2.0 * eps) - jac[r][i]).abs());
        }
        let lp = lagrangian_gradient(&mut nlp, &xp);
        let lm = lagrangian_gradient(&mut nlp, &xm);
        for r in 0..n {
            worst = worst.max(((lp[r] - lm[r]) / (2.0 * eps) - hess[r][i]).abs());
        }
    }
    assert!(worst < 1e-6, "largest derivative error {worst:.3e}");
}

#[test]
fn both_barrier_strategies_reach_the_same_optimum() {
    let mut results = Vec::new();
    for (strategy, kernel) in [("monotone", "auto"), ("adaptive", "supernodal")] {
        let mut nlp = Pendulum::new(400, 10.0);
        let mut solver = IpmSolver::default();
        solver.set_option("print_level", "3").unwrap();
        solver.set_option("mu_strategy", strategy).unwrap();
        solver.set_option("ldl_kernel", kernel).unwrap();
        let sol = solver.solve(&mut nlp, None).unwrap();
        eprintln!(
            "{strategy}: {} in {} iterations, f = {:.12e}",
            sol.status, sol.iterations, sol.objective
        );
        assert_eq!(sol.status, Status::Optimal, "{strategy}");
        assert!(
            sol.constraint_violation < 1e-8,
            "{strategy}: violation {}",
            sol.constraint_violation
        );
        assert!(
            sol.iterations < 60,
            "{strategy}: {} iterations",
            sol.iterations
        );
        // The torque limit is active somewhere and its multiplier has the right sign.
        let active = (0..400)
            .filter(|&k| sol.x[Pendulum::u(k)].abs() > 0.6 - 1e-6)
            .count();
        assert!(active > 0, "{strategy}: the torque bound never binds");
        assert!(sol.z_l.iter().chain(&sol.z_u).all(|&z| z >= 0.0));
        results.push(sol.objective);
    }
    let rel = (results[0] - results[1]).abs() / results[0].abs();
    assert!(rel < 1e-5, "objectives {results:?}");
}
