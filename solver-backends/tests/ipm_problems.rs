//! `ipm` on a few small problems with known solutions (the full conformance suite lives in
//! `brace_solvers::testset`). Run with `--release`.

use brace_solvers::ipm::IpmSolver;
mod ipm_common;

use brace_solvers::{EvalError, IterationInfo, Nlp, Solution, Solver, Status};
use ipm_common::{Dense, INF};

fn solve_with(p: &mut Dense, options: &[(&str, &str)]) -> Solution {
    let mut solver = IpmSolver::default();
    solver.set_option("print_level", "3").unwrap();
    for (k, v) in options {
        solver.set_option(k, v).unwrap();
    }
    solver.solve(p, None).unwrap()
}

fn both_strategies(make: fn() -> Dense, check: impl Fn(&Solution, &str)) {
    for strategy in ["monotone", "adaptive"] {
        let sol = solve_with(&mut make(), &[("mu_strategy", strategy)]);
        eprintln!(
            "{strategy}: {} in {} iterations",
            sol.status, sol.iterations
        );
        check(&sol, strategy);
    }
}

/// Hock & Schittkowski problem 71.
fn hs071() -> Dense {
    Dense {
        nan_evaluations: 0,
        multipliers: None,
        upper_triangle: false,
        n: 4,
        m: 2,
        x_l: vec![1.0; 4],
        x_u: vec![5.0; 4],
        g_l: vec![25.0, 40.0],
        g_u: vec![INF, 40.0],
        x0: vec![1.0, 5.0, 5.0, 1.0],
        f: |x| x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2],
        grad: |x, g| {
            g[0] = x[3] * (2.0 * x[0] + x[1] + x[2]);
            g[1] = x[0] * x[3];
            g[2] = x[0] * x[3] + 1.0;
            g[3] = x[0] * (x[0] + x[1] + x[2]);
        },
        g: |x, g| {
            g[0] = x[0] * x[1] * x[2] * x[3];
            g[1] = x.iter().map(|v| v * v).sum();
        },
        jac: |x, j| {
            j[0] = x[1] * x[2] * x[3];
            j[1] = x[0] * x[2] * x[3];
            j[2] = x[0] * x[1] * x[3];
            j[3] = x[0] * x[1] * x[2];
            for i in 0..4 {
                j[4 + i] = 2.0 * x[i];
            }
        },
        hess: |x, s, l, h| {
            let mut set = |r: usize, c: usize, v: f64| {
                h[r * 4 + c] += v;
                if r != c {
                    h[c * 4 + r] += v;
                }
            };
            set(0, 0, s * 2.0 * x[3]);
            set(1, 0, s * x[3]);
            set(2, 0, s * x[3]);
            set(3, 0, s * (2.0 * x[0] + x[1] + x[2]));
            set(3, 1, s * x[0]);
            set(3, 2, s * x[0]);
            set(1, 0, l[0] * x[2] * x[3]);
            set(2, 0, l[0] * x[1] * x[3]);
            set(3, 0, l[0] * x[1] * x[2]);
            set(2, 1, l[0] * x[0] * x[3]);
            set(3, 1, l[0] * x[0] * x[2]);
            set(3, 2, l[0] * x[0] * x[1]);
            for i in 0..4 {
                set(i, i, l[1] * 2.0);
            }
        },
    }
}

#[test]
fn hs071_reaches_the_known_optimum() {
    both_strategies(hs071, |sol, _| {
        assert_eq!(sol.status, Status::Optimal);
        assert!(
            (sol.objective - 17.0140173).abs() < 1e-6,
            "objective {}",
            sol.objective
        );
        let expected = [1.0, 4.74299963, 3.82114998, 1.37940829];
        for (x, e) in sol.x.iter().zip(expected) {
            assert!((x - e).abs() < 1e-6, "x = {:?}", sol.x);
        }
        // Ipopt's multipliers for HS071 (Lagrangian f + lambda' g).
        assert!(
            (sol.lambda[0] + 0.55229366).abs() < 1e-5,
            "lambda = {:?}",
            sol.lambda
        );
        assert!(
            (sol.lambda[1] - 0.16146857).abs() < 1e-5,
            "lambda = {:?}",
            sol.lambda
        );
        assert!(
            (sol.z_l[0] - 1.08787121).abs() < 1e-5,
            "z_l = {:?}",
            sol.z_l
        );
        assert!(sol.constraint_violation < 1e-8);
        assert!(sol.iterations < 30);
    });
}

/// Rosenbrock from (-1.2, 1), unconstrained.
fn rosenbrock() -> Dense {
    Dense {
        nan_evaluations: 0,
        multipliers: None,
        upper_triangle: false,
        n: 2,
        m: 0,
        x_l: vec![-INF; 2],
        x_u: vec![INF; 2],
        g_l: vec![],
        g_u: vec![],
        x0: vec![-1.2, 1.0],
        f: |x| 100.0 * (x[1] - x[0] * x[0]).powi(2) + (1.0 - x[0]).powi(2),
        grad: |x, g| {
            g[0] = -400.0 * x[0] * (x[1] - x[0] * x[0]) - 2.0 * (1.0 - x[0]);
            g[1] = 200.0 * (x[1] - x[0] * x[0]);
        },
        g: |_, _| {},
        jac: |_, _| {},
        hess: |x, s, _, h| {
            h[0] = s * (1200.0 * x[0] * x[0] - 400.0 * x[1] + 2.0);
            h[1] = s * (-400.0 * x[0]);
            h[2] = h[1];
            h[3] = s * 200.0;
        },
    }
}

#[test]
fn rosenbrock_converges_despite_indefinite_hessian() {
    both_strategies(rosenbrock, |sol, _| {
        assert_eq!(sol.status, Status::Optimal);
        assert!(
            (sol.x[0] - 1.0).abs() < 1e-6 && (sol.x[1] - 1.0).abs() < 1e-6,
            "x = {:?}",
            sol.x
        );
        assert!(sol.objective < 1e-12);
    });
}

/// Equalities only: min x0^2 + 2 x1^2 + 3 x2^2 s.t. x0 + x1 + x2 = 1, x0 - x1 = 0.5 x2^2.
/// Stationarity in closed form is checked through the multipliers.
fn equality_only() -> Dense {
    Dense {
        nan_evaluations: 0,
        multipliers: None,
        upper_triangle: false,
        n: 3,
        m: 2,
        x_l: vec![-INF; 3],
        x_u: vec![INF; 3],
        g_l: vec![1.0, 0.0],
        g_u: vec![1.0, 0.0],
        x0: vec![0.0, 0.0, 0.0],
        f: |x| x[0] * x[0] + 2.0 * x[1] * x[1] + 3.0 * x[2] * x[2],
        grad: |x, g| {
            g[0] = 2.0 * x[0];
            g[1] = 4.0 * x[1];
            g[2] = 6.0 * x[2];
        },
        g: |x, g| {
            g[0] = x[0] + x[1] + x[2];
            g[1] = x[0] - x[1] - 0.5 * x[2] * x[2];
        },
        jac: |x, j| {
            j.copy_from_slice(&[1.0, 1.0, 1.0, 1.0, -1.0, -x[2]]);
        },
        hess: |_, s, l, h| {
            h[0] = 2.0 * s;
            h[4] = 4.0 * s;
            h[8] = 6.0 * s - l[1];
        },
    }
}

#[test]
fn equality_only_problem_satisfies_kkt() {
    both_strategies(equality_only, |sol, _| {
        assert_eq!(sol.status, Status::Optimal);
        let x = &sol.x;
        let l = &sol.lambda;
        // grad f + J' lambda = 0 and g = b, checked independently of the solver.
        let r = [
            2.0 * x[0] + l[0] + l[1],
            4.0 * x[1] + l[0] - l[1],
            6.0 * x[2] + l[0] - x[2] * l[1],
        ];
        assert!(
            r.iter().all(|v| v.abs() < 1e-7),
            "stationarity residual {r:?}"
        );
        assert!((x[0] + x[1] + x[2] - 1.0).abs() < 1e-8);
        assert!((x[0] - x[1] - 0.5 * x[2] * x[2]).abs() < 1e-8);
        assert!(sol.iterations < 15, "{} iterations", sol.iterations);
    });
}

/// Bounds only: min sum (x_i - c_i)^2 with c = (-1, 0.5, 3) on [0, 2]^3: x* = (0, 0.5, 2),
/// z_l = (2, 0, 0), z_u = (0, 0, 2).
fn bound_only() -> Dense {
    Dense {
        nan_evaluations: 0,
        multipliers: None,
        upper_triangle: false,
        n: 3,
        m: 0,
        x_l: vec![0.0; 3],
        x_u: vec![2.0; 3],
        g_l: vec![],
        g_u: vec![],
        x0: vec![1.0, 1.0, 1.0],
        f: |x| (x[0] + 1.0).powi(2) + (x[1] - 0.5).powi(2) + (x[2] - 3.0).powi(2),
        grad: |x, g| {
            g[0] = 2.0 * (x[0] + 1.0);
            g[1] = 2.0 * (x[1] - 0.5);
            g[2] = 2.0 * (x[2] - 3.0);
        },
        g: |_, _| {},
        jac: |_, _| {},
        hess: |_, s, _, h| {
            h[0] = 2.0 * s;
            h[4] = 2.0 * s;
            h[8] = 2.0 * s;
        },
    }
}

#[test]
fn bound_only_problem_finds_active_bounds_and_multipliers() {
    both_strategies(bound_only, |sol, _| {
        assert_eq!(sol.status, Status::Optimal);
        let expected = [0.0, 0.5, 2.0];
        for (x, e) in sol.x.iter().zip(expected) {
            assert!((x - e).abs() < 1e-7, "x = {:?}", sol.x);
        }
        assert!(
            (sol.z_l[0] - 2.0).abs() < 1e-6 && sol.z_l[1].abs() < 1e-6,
            "z_l = {:?}",
            sol.z_l
        );
        assert!(
            (sol.z_u[2] - 2.0).abs() < 1e-6 && sol.z_u[1].abs() < 1e-6,
            "z_u = {:?}",
            sol.z_u
        );
    });
}

/// x0^2 + x1^2 <= 1 and x0 + x1 >= 3 cannot both hold.
fn infeasible() -> Dense {
    Dense {
        nan_evaluations: 0,
        multipliers: None,
        upper_triangle: false,
        n: 2,
        m: 2,
        x_l: vec![-INF; 2],
        x_u: vec![INF; 2],
        g_l: vec![-INF, 3.0],
        g_u: vec![1.0, INF],
        x0: vec![0.5, 0.0],
        f: |x| x[0] + 2.0 * x[1],
        grad: |_, g| {
            g[0] = 1.0;
            g[1] = 2.0;
        },
        g: |x, g| {
            g[0] = x[0] * x[0] + x[1] * x[1];
            g[1] = x[0] + x[1];
        },
        jac: |x, j| j.copy_from_slice(&[2.0 * x[0], 2.0 * x[1], 1.0, 1.0]),
        hess: |_, _, l, h| {
            h[0] = 2.0 * l[0];
            h[3] = 2.0 * l[0];
        },
    }
}

#[test]
fn infeasible_problem_is_reported_locally_infeasible() {
    both_strategies(infeasible, |sol, _| {
        assert_eq!(sol.status, Status::LocallyInfeasible);
        // The least violation is at x0 = x1 (the symmetric point between the two sets).
        assert!((sol.x[0] - sol.x[1]).abs() < 1e-3, "x = {:?}", sol.x);
        assert!(sol.constraint_violation > 0.1);
    });
}

/// Inconsistent equalities: x0 + x1 = 1 and x0 + x1 = 2 with x in [0, 5]^2.
fn inconsistent_equalities() -> Dense {
    Dense {
        nan_evaluations: 0,
        multipliers: None,
        upper_triangle: false,
        n: 2,
        m: 2,
        x_l: vec![0.0; 2],
        x_u: vec![5.0; 2],
        g_l: vec![1.0, 2.0],
        g_u: vec![1.0, 2.0],
        x0: vec![0.0, 0.0],
        f: |x| (x[0] - 3.0).powi(2) + x[1] * x[1],
        grad: |x, g| {
            g[0] = 2.0 * (x[0] - 3.0);
            g[1] = 2.0 * x[1];
        },
        g: |x, g| {
            g[0] = x[0] + x[1];
            g[1] = x[0] + x[1];
        },
        jac: |_, j| j.copy_from_slice(&[1.0, 1.0, 1.0, 1.0]),
        hess: |_, s, _, h| {
            h[0] = 2.0 * s;
            h[3] = 2.0 * s;
        },
    }
}

#[test]
fn inconsistent_equalities_are_locally_infeasible() {
    both_strategies(inconsistent_equalities, |sol, _| {
        assert_eq!(sol.status, Status::LocallyInfeasible);
        // The restoration minimises the l1 violation |s - 1| + |s - 2| of s = x0 + x1:
        // every s in [1, 2] does (violation 1), nothing outside.
        let s = sol.x[0] + sol.x[1];
        assert!((1.0 - 1e-4..=2.0 + 1e-4).contains(&s), "x = {:?}", sol.x);
        let l1 = (s - 1.0).abs() + (s - 2.0).abs();
        assert!((l1 - 1.0).abs() < 1e-4, "l1 violation {l1}");
    });
}

/// `f_scale f(x)` and `g_scale_j g_j(x)` of another problem: badly scaled on purpose, so
/// that gradient-based scaling is active and the results must be unscaled correctly.
struct Rescaled {
    inner: Dense,
    f_scale: f64,
    g_scale: Vec<f64>,
    jac_rows: Vec<usize>,
}

impl Rescaled {
    fn new(inner: Dense, f_scale: f64, g_scale: Vec<f64>) -> Self {
        let jac_rows = inner.jacobian_structure().iter().map(|&(r, _)| r).collect();
        Self {
            inner,
            f_scale,
            g_scale,
            jac_rows,
        }
    }
}

impl Nlp for Rescaled {
    fn num_variables(&self) -> usize {
        self.inner.num_variables()
    }
    fn num_constraints(&self) -> usize {
        self.inner.num_constraints()
    }
    fn variable_bounds(&self, l: &mut [f64], u: &mut [f64]) {
        self.inner.variable_bounds(l, u);
    }
    fn constraint_bounds(&self, l: &mut [f64], u: &mut [f64]) {
        self.inner.constraint_bounds(l, u);
        for j in 0..l.len() {
            l[j] *= self.g_scale[j];
            u[j] *= self.g_scale[j];
        }
    }
    fn initial_point(&self, x: &mut [f64]) {
        self.inner.initial_point(x);
    }
    fn objective(&mut self, x: &[f64]) -> Result<f64, EvalError> {
        Ok(self.f_scale * self.inner.objective(x)?)
    }
    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
        self.inner.gradient(x, g)?;
        g.iter_mut().for_each(|v| *v *= self.f_scale);
        Ok(())
    }
    fn constraints(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
        self.inner.constraints(x, g)?;
        for (g, s) in g.iter_mut().zip(&self.g_scale) {
            *g *= s;
        }
        Ok(())
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        self.inner.jacobian_structure()
    }
    fn jacobian_values(&mut self, x: &[f64], v: &mut [f64]) -> Result<(), EvalError> {
        self.inner.jacobian_values(x, v)?;
        for (k, &r) in self.jac_rows.iter().enumerate() {
            v[k] *= self.g_scale[r];
        }
        Ok(())
    }
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        self.inner.hessian_structure()
    }
    fn hessian_values(
        &mut self,
        x: &[f64],
        sigma: f64,
        lambda: &[f64],
        v: &mut [f64],
    ) -> Result<(), EvalError> {
        let scaled: Vec<f64> = lambda
            .iter()
            .zip(&self.g_scale)
            .map(|(l, s)| l * s)
            .collect();
        self.inner
            .hessian_values(x, sigma * self.f_scale, &scaled, v)
    }
}

#[test]
fn results_are_unscaled_when_scaling_is_active() {
    let plain = solve_with(&mut hs071(), &[]);
    let (fs, gs) = (1e4, vec![1e3, 0.5]);
    let mut solver = IpmSolver::default();
    solver.set_option("print_level", "0").unwrap();
    let sol = solver
        .solve(&mut Rescaled::new(hs071(), fs, gs.clone()), None)
        .unwrap();
    assert_eq!(sol.status, Status::Optimal);
    assert!(
        (sol.objective / fs - 17.0140173).abs() < 1e-6,
        "f = {}",
        sol.objective
    );
    for i in 0..4 {
        assert!((sol.x[i] - plain.x[i]).abs() < 1e-6, "x = {:?}", sol.x);
        assert!(
            (sol.z_l[i] - fs * plain.z_l[i]).abs() < 1e-5 * fs,
            "z_l = {:?}",
            sol.z_l
        );
    }
    for (j, &scale) in gs.iter().enumerate() {
        let expected = plain.lambda[j] * fs / scale;
        assert!(
            (sol.lambda[j] - expected).abs() < 1e-5 * expected.abs().max(1.0),
            "lambda = {:?}",
            sol.lambda
        );
        assert!(
            (sol.g[j] / scale - plain.g[j]).abs() < 1e-6,
            "g = {:?}",
            sol.g
        );
    }
}

/// min x0^4 - 2 x0^2 + x1^2 from x0 = 0.1, where the Hessian is indefinite: without
/// inertia correction Newton's method heads for the stationary point x0 = 0 (a saddle).
fn double_well() -> Dense {
    Dense {
        nan_evaluations: 0,
        multipliers: None,
        upper_triangle: false,
        n: 2,
        m: 0,
        x_l: vec![-INF; 2],
        x_u: vec![INF; 2],
        g_l: vec![],
        g_u: vec![],
        x0: vec![0.1, 1.0],
        f: |x| x[0].powi(4) - 2.0 * x[0] * x[0] + x[1] * x[1],
        grad: |x, g| {
            g[0] = 4.0 * x[0].powi(3) - 4.0 * x[0];
            g[1] = 2.0 * x[1];
        },
        g: |_, _| {},
        jac: |_, _| {},
        hess: |x, s, _, h| {
            h[0] = s * (12.0 * x[0] * x[0] - 4.0);
            h[3] = 2.0 * s;
        },
    }
}

#[test]
fn inertia_correction_avoids_the_saddle() {
    let mut regularized = 0;
    let mut cb = |info: &IterationInfo| {
        if info.regularization > 0.0 {
            regularized += 1;
        }
        true
    };
    let mut solver = IpmSolver::default();
    solver.set_option("print_level", "0").unwrap();
    let sol = solver.solve(&mut double_well(), Some(&mut cb)).unwrap();
    assert_eq!(sol.status, Status::Optimal);
    assert!(
        (sol.x[0] - 1.0).abs() < 1e-8 && sol.x[1].abs() < 1e-8,
        "x = {:?}",
        sol.x
    );
    assert!((sol.objective + 1.0).abs() < 1e-10);
    assert!(regularized > 0, "the Hessian shift was never used");
}

/// The same equality twice (rank-deficient Jacobian, as the flagship's friction rows):
/// min x0^2 + x1^2 s.t. x0 + 2 x1 = 1 (twice): x* = (0.2, 0.4).
fn duplicated_rows() -> Dense {
    Dense {
        nan_evaluations: 0,
        multipliers: None,
        upper_triangle: false,
        n: 2,
        m: 2,
        x_l: vec![-INF; 2],
        x_u: vec![INF; 2],
        g_l: vec![1.0, 1.0],
        g_u: vec![1.0, 1.0],
        x0: vec![3.0, -1.0],
        f: |x| x[0] * x[0] + x[1] * x[1],
        grad: |x, g| {
            g[0] = 2.0 * x[0];
            g[1] = 2.0 * x[1];
        },
        g: |x, g| {
            g[0] = x[0] + 2.0 * x[1];
            g[1] = x[0] + 2.0 * x[1];
        },
        jac: |_, j| j.copy_from_slice(&[1.0, 2.0, 1.0, 2.0]),
        hess: |_, s, _, h| {
            h[0] = 2.0 * s;
            h[3] = 2.0 * s;
        },
    }
}

#[test]
fn dependent_equality_rows_are_handled() {
    both_strategies(duplicated_rows, |sol, _| {
        assert_eq!(sol.status, Status::Optimal);
        assert!(
            (sol.x[0] - 0.2).abs() < 1e-7 && (sol.x[1] - 0.4).abs() < 1e-7,
            "x = {:?}",
            sol.x
        );
        // Only the sum of the two multipliers is determined: lambda_1 + lambda_2 = -0.4.
        assert!(
            (sol.lambda[0] + sol.lambda[1] + 0.4).abs() < 1e-6,
            "lambda = {:?}",
            sol.lambda
        );
    });
}

/// min -x0 - x1 s.t. x0 - x1 = 0, x >= 0: unbounded below.
fn unbounded() -> Dense {
    Dense {
        nan_evaluations: 0,
        multipliers: None,
        upper_triangle: false,
        n: 2,
        m: 1,
        x_l: vec![0.0; 2],
        x_u: vec![INF; 2],
        g_l: vec![0.0],
        g_u: vec![0.0],
        x0: vec![1.0, 1.0],
        f: |x| -x[0] - x[1],
        grad: |_, g| g.fill(-1.0),
        g: |x, g| g[0] = x[0] - x[1],
        jac: |_, j| j.copy_from_slice(&[1.0, -1.0]),
        hess: |_, _, _, _| {},
    }
}

#[test]
fn diverging_iterates_are_reported_unbounded() {
    both_strategies(unbounded, |sol, _| {
        assert_eq!(sol.status, Status::Unbounded);
        assert!(sol.x[0] > 1e20 && sol.objective < -1e20, "x = {:?}", sol.x);
    });
}

/// Four contacts sharing a load with friction pyramids, shaped like the flagship's contact
/// constraints: forces `(fx, fy, fz)` per contact (n = 12), `sum fx = 2`, `sum fy = 0`,
/// `sum fz >= 1` and four pyramid rows `|fx|, |fy| <= 0.5 fz` per contact (m = 19 > n).
/// min sum |f|^2: by symmetry and strict convexity fx = 0.5, fy = 0, fz = 1 at every
/// contact (the pyramid row fx <= 0.5 fz active everywhere), f* = 5.
fn friction_pyramids() -> Dense {
    Dense {
        nan_evaluations: 0,
        multipliers: None,
        upper_triangle: false,
        n: 12,
        m: 19,
        x_l: vec![-INF; 12],
        x_u: vec![INF; 12],
        g_l: [vec![2.0, 0.0, 1.0], vec![-INF; 16]].concat(),
        g_u: [vec![2.0, 0.0, INF], vec![0.0; 16]].concat(),
        x0: [0.0, 0.0, 0.1].repeat(4),
        f: |x| x.iter().map(|v| v * v).sum(),
        grad: |x, g| {
            for i in 0..12 {
                g[i] = 2.0 * x[i];
            }
        },
        g: |x, g| {
            for a in 0..3 {
                g[a] = (0..4).map(|c| x[3 * c + a]).sum();
            }
            for c in 0..4 {
                let (fx, fy, fz) = (x[3 * c], x[3 * c + 1], x[3 * c + 2]);
                g[3 + 4 * c] = fx - 0.5 * fz;
                g[4 + 4 * c] = -fx - 0.5 * fz;
                g[5 + 4 * c] = fy - 0.5 * fz;
                g[6 + 4 * c] = -fy - 0.5 * fz;
            }
        },
        jac: |_, j| {
            j.fill(0.0);
            for a in 0..3 {
                for c in 0..4 {
                    j[a * 12 + 3 * c + a] = 1.0;
                }
            }
            for c in 0..4 {
                let rows = [(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)];
                for (k, (sx, sy)) in rows.iter().enumerate() {
                    let r = 3 + 4 * c + k;
                    j[r * 12 + 3 * c] = *sx;
                    j[r * 12 + 3 * c + 1] = *sy;
                    j[r * 12 + 3 * c + 2] = -0.5;
                }
            }
        },
        hess: |_, s, _, h| {
            for i in 0..12 {
                h[i * 12 + i] = 2.0 * s;
            }
        },
    }
}

#[test]
fn more_rows_than_variables_with_dependent_pyramids() {
    both_strategies(friction_pyramids, |sol, _| {
        assert_eq!(sol.status, Status::Optimal);
        assert!((sol.objective - 5.0).abs() < 1e-7, "f = {}", sol.objective);
        for c in 0..4 {
            let f = &sol.x[3 * c..3 * c + 3];
            assert!(
                (f[0] - 0.5).abs() < 1e-6 && f[1].abs() < 1e-6 && (f[2] - 1.0).abs() < 1e-6,
                "contact {c}: {f:?}"
            );
        }
        // KKT by hand: 2 x + J' lambda = 0 at the solution.
        let l = &sol.lambda;
        for c in 0..4 {
            let p = &l[3 + 4 * c..7 + 4 * c];
            let rx = 2.0 * sol.x[3 * c] + l[0] + p[0] - p[1];
            let ry = 2.0 * sol.x[3 * c + 1] + l[1] + p[2] - p[3];
            let rz = 2.0 * sol.x[3 * c + 2] + l[2] - 0.5 * (p[0] + p[1] + p[2] + p[3]);
            assert!(
                rx.abs() < 1e-6 && ry.abs() < 1e-6 && rz.abs() < 1e-6,
                "stationarity at contact {c}"
            );
        }
        // inequality multipliers have the sign of an upper bound (g <= 0): lambda >= 0
        assert!(l[3..].iter().all(|&v| v > -1e-8), "lambda = {l:?}");
    });
}

/// min x0 - ln(x0) + (x1 - 2)^2, NaN for x0 < 0 (no bound tells the solver): from
/// x0 = 3 the full Newton step lands at x0 = -3 and must be cut. Optimum (1, 2).
fn nan_region() -> Dense {
    Dense {
        nan_evaluations: 0,
        multipliers: None,
        upper_triangle: false,
        n: 2,
        m: 0,
        x_l: vec![-INF; 2],
        x_u: vec![INF; 2],
        g_l: vec![],
        g_u: vec![],
        x0: vec![3.0, 0.0],
        f: |x| x[0] - x[0].ln() + (x[1] - 2.0).powi(2),
        grad: |x, g| {
            g[0] = 1.0 - 1.0 / x[0];
            g[1] = 2.0 * (x[1] - 2.0);
        },
        g: |_, _| {},
        jac: |_, _| {},
        hess: |x, s, _, h| {
            h[0] = s / (x[0] * x[0]);
            h[3] = 2.0 * s;
        },
    }
}

#[test]
fn nan_regions_are_left_by_cutting_the_step() {
    for strategy in ["monotone", "adaptive"] {
        let mut p = nan_region();
        let sol = solve_with(&mut p, &[("mu_strategy", strategy)]);
        assert_eq!(sol.status, Status::Optimal);
        assert!(
            (sol.x[0] - 1.0).abs() < 1e-8 && (sol.x[1] - 2.0).abs() < 1e-8,
            "x = {:?}",
            sol.x
        );
        assert!(p.nan_evaluations > 0, "the test must reach the NaN region");
    }
}

/// min x0^4 + x1^2 from (-3, 1), whose Hessian cannot be evaluated (NaN) for
/// x0 in (-0.9, -0.85): Newton's iterates x0 <- 2 x0 / 3 land there at the third step,
/// which must be cut rather than end the solve.
fn hessian_nan_region() -> Dense {
    Dense {
        nan_evaluations: 0,
        multipliers: None,
        upper_triangle: false,
        n: 2,
        m: 0,
        x_l: vec![-INF; 2],
        x_u: vec![INF; 2],
        g_l: vec![],
        g_u: vec![],
        x0: vec![-3.0, 1.0],
        f: |x| x[0].powi(4) + x[1] * x[1],
        grad: |x, g| {
            g[0] = 4.0 * x[0].powi(3);
            g[1] = 2.0 * x[1];
        },
        g: |_, _| {},
        jac: |_, _| {},
        hess: |x, s, _, h| {
            h[0] = if x[0] > -0.9 && x[0] < -0.85 {
                f64::NAN
            } else {
                12.0 * s * x[0] * x[0]
            };
            h[3] = 2.0 * s;
        },
    }
}

#[test]
fn nan_hessians_at_trial_points_cut_the_step() {
    let mut p = hessian_nan_region();
    let sol = solve_with(&mut p, &[]);
    assert_eq!(sol.status, Status::Optimal);
    assert!(
        sol.x[0].abs() < 1e-2 && sol.x[1].abs() < 1e-8 && sol.objective < 1e-8,
        "x = {:?}",
        sol.x
    );
    assert!(p.nan_evaluations > 0, "the test must reach the NaN region");
}

#[test]
fn nan_at_the_start_is_an_evaluation_error() {
    let mut p = nan_region();
    p.x0 = vec![-1.0, 0.0];
    let sol = solve_with(&mut p, &[]);
    assert_eq!(sol.status, Status::EvaluationError);
}

#[test]
fn unreachable_tolerance_ends_acceptable() {
    let sol = solve_with(&mut hs071(), &[("tol", "1e-30"), ("acceptable_iter", "3")]);
    assert_eq!(sol.status, Status::Acceptable);
    assert!(
        (sol.objective - 17.0140173).abs() < 1e-5,
        "objective {}",
        sol.objective
    );
}

#[test]
fn warm_start_from_the_solution_takes_few_iterations() {
    let cold = solve_with(&mut hs071(), &[]);
    assert_eq!(cold.status, Status::Optimal);
    let mut p = hs071();
    p.x0 = cold.x.clone();
    p.multipliers = Some((cold.lambda.clone(), cold.z_l.clone(), cold.z_u.clone()));
    let warm = solve_with(
        &mut p,
        &[
            ("mu_init", "1e-8"),
            ("bound_push", "1e-9"),
            ("bound_frac", "1e-9"),
        ],
    );
    eprintln!(
        "cold {} iterations, warm {}",
        cold.iterations, warm.iterations
    );
    assert_eq!(warm.status, Status::Optimal);
    assert!((warm.objective - 17.0140173).abs() < 1e-6);
    assert!(
        warm.iterations <= 3 && warm.iterations < cold.iterations,
        "warm {} vs cold {}",
        warm.iterations,
        cold.iterations
    );
}

#[test]
fn callback_sees_every_iteration_and_can_stop() {
    let mut seen = Vec::new();
    let mut cb = |info: &IterationInfo| {
        seen.push(info.iteration);
        info.iteration < 3
    };
    let mut solver = IpmSolver::default();
    solver.set_option("print_level", "0").unwrap();
    let sol = solver.solve(&mut hs071(), Some(&mut cb)).unwrap();
    assert_eq!(sol.status, Status::UserStop);
    assert_eq!(seen, vec![0, 1, 2, 3]);
}

#[test]
fn iteration_and_time_limits_end_the_solve() {
    let sol = solve_with(&mut rosenbrock(), &[("max_iter", "3")]);
    assert_eq!(sol.status, Status::MaxIterations);
    assert_eq!(sol.iterations, 3);
    let sol = solve_with(&mut rosenbrock(), &[("max_wall_time", "1e-9")]);
    assert_eq!(sol.status, Status::TimeLimit);
}

#[test]
fn options_are_validated() {
    let mut s = IpmSolver::default();
    assert!(s.set_option("tol", "1e-10").is_ok());
    assert!(s.set_option("tol", "-1").is_err());
    assert!(s.set_option("tol", "abc").is_err());
    assert!(s.set_option("mu_strategy", "adaptive").is_ok());
    assert!(s.set_option("mu_strategy", "fast").is_err());
    assert!(s.set_option("no_such_option", "1").is_err());
    assert!(s.set_option("max_iter", "2.5").is_err());
    assert!(s.set_option("ldl_kernel", "supernodal").is_ok());
    assert!(s.set_option("ldl_kernel", "dense").is_err());
    // A literal beyond f64 is refused; `inf` itself only where it is allowed.
    assert!(s.set_option("acceptable_tol", "1e400").is_err());
    assert!(s.set_option("acceptable_tol", "inf").is_ok());
    assert!(s.set_option("tol", "inf").is_err());
}

#[test]
fn bad_problems_are_errors_not_panics() {
    let mut p = hs071();
    p.x_l[0] = 6.0; // above the upper bound
    let mut solver = IpmSolver::default();
    assert!(solver.solve(&mut p, None).is_err());
}

/// The Hessian structure in the upper triangle: ipm refuses it as Ipopt and NLopt do
/// (one structure check, `backend::ProblemShape::read`), rather than mirroring it.
#[test]
fn an_upper_triangle_hessian_entry_is_an_invalid_problem() {
    let mut upper = Dense {
        upper_triangle: true,
        ..rosenbrock()
    };
    let mut solver = IpmSolver::default();
    solver.set_option("print_level", "0").unwrap();
    match solver.solve(&mut upper, None) {
        Err(brace_solvers::SolveError::InvalidProblem(message)) => {
            assert!(
                message.contains("(0, 1) not in the lower triangle"),
                "{message}"
            )
        }
        other => panic!("expected an invalid problem, got {other:?}"),
    }
}

/// The same check refuses it in every backend, with the same message: Ipopt and NLopt
/// read the problem through `backend::ProblemShape::read` too (skipped where the library
/// is missing, unless `BRACE_REQUIRE_BACKENDS=1`).
#[test]
fn every_backend_refuses_an_upper_triangle_hessian_entry_alike() {
    use brace_solvers::ipopt::Ipopt;
    use brace_solvers::nlopt::Nlopt;
    let required = std::env::var("BRACE_REQUIRE_BACKENDS").is_ok_and(|v| v == "1");
    let backends: Vec<(&str, Option<String>, Box<dyn Solver>)> = vec![
        ("ipm", None, Box::new(IpmSolver::default())),
        ("ipopt", Ipopt::unavailable_reason(), Box::new(Ipopt::new())),
        ("nlopt", Nlopt::unavailable_reason(), Box::new(Nlopt::new())),
    ];
    let mut checked = 0;
    for (name, unavailable, mut solver) in backends {
        if let Some(reason) = unavailable {
            assert!(!required, "{name} is required but unavailable: {reason}");
            eprintln!("skipping {name}: {reason}");
            continue;
        }
        let mut upper = Dense {
            upper_triangle: true,
            ..rosenbrock()
        };
        match solver.solve(&mut upper, None) {
            Err(brace_solvers::SolveError::InvalidProblem(message)) => assert_eq!(
                message, "Hessian entry (0, 1) not in the lower triangle of 2 x 2",
                "{name}"
            ),
            other => panic!("{name}: expected an invalid problem, got {other:?}"),
        }
        checked += 1;
    }
    assert!(checked >= 1);
}
