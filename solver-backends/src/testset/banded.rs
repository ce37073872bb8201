//! A scalable, banded, optimal-control-shaped NLP with a known optimum.
//!
//! Minimum-energy transfer of a double integrator from rest at p = 0 to rest at p = 1 in
//! time T = 1 over N intervals of length h = 1/N, with piecewise-constant control u and the
//! exact (zero-order-hold) discretisation
//! `p_{k+1} = p_k + h v_k + h^2/2 u_k`, `v_{k+1} = v_k + h u_k`,
//! objective `1/2 h sum_k u_k^2`, control bounds `|u_k| <= U` and a nonlinear path
//! constraint `p_k^2 + v_k^2 <= R^2` at every node. U and R are chosen from the closed-form
//! optimum (1.5 to 2 times its extreme values) so they stay inactive: the optimum is the
//! minimum-norm control of two linear conditions, computed exactly in O(N).
//!
//! Variables are ordered by stage, `[p_0 v_0 u_0 p_1 v_1 u_1 ... p_N v_N]` (n = 3N + 2),
//! so the KKT matrix is banded. Rows: 2N dynamics, 4 boundary conditions, N + 1 path rows.

use super::{Category, Expected, TestProblem, Tolerance};
use crate::nlp::{EvalError, Nlp};

/// The double-integrator problem with `n_intervals` intervals (n = 3N + 2 variables,
/// m = 3N + 5 rows). N >= 3334 gives more than 10,000 variables.
pub fn double_integrator(n_intervals: usize) -> TestProblem {
    let problem = DoubleIntegrator::new(n_intervals.max(1));
    let (x_star, f_star) = problem.closed_form_optimum();
    TestProblem {
        name: format!("double_integrator_{}", problem.n),
        category: Category::Banded,
        expected: Expected::Optimum {
            objective: f_star,
            x: Some(x_star),
        },
        tolerance: Tolerance::DEFAULT,
        note: "banded; closed-form optimum; bounds and path constraints inactive",
        nlp: Box::new(problem),
    }
}

struct DoubleIntegrator {
    /// Number of intervals N.
    n: usize,
    h: f64,
    u_max: f64,
    r_squared: f64,
}

impl DoubleIntegrator {
    fn new(n: usize) -> Self {
        let mut problem = Self {
            n,
            h: 1.0 / n as f64,
            u_max: f64::INFINITY,
            r_squared: 0.0,
        };
        let (x, _) = problem.closed_form_optimum();
        let peak_u = (0..n).map(|k| x[problem.u(k)].abs()).fold(0.0, f64::max);
        let peak_state = (0..=n)
            .map(|k| x[problem.p(k)].powi(2) + x[problem.v(k)].powi(2))
            .fold(0.0, f64::max);
        problem.u_max = 2.0 * peak_u;
        problem.r_squared = 1.5 * peak_state;
        problem
    }

    fn p(&self, k: usize) -> usize {
        3 * k
    }
    fn v(&self, k: usize) -> usize {
        3 * k + 1
    }
    fn u(&self, k: usize) -> usize {
        3 * k + 2
    }
    fn dynamics_rows(&self) -> usize {
        2 * self.n
    }
    fn path_row(&self, k: usize) -> usize {
        2 * self.n + 4 + k
    }

    /// The minimum-norm u with `h sum u_k = 0` (final velocity) and
    /// `sum h^2 (N - k - 1/2) u_k = 1` (final position): `u = A' mu`, `(A A') mu = b`.
    fn closed_form_optimum(&self) -> (Vec<f64>, f64) {
        let (n, h) = (self.n, self.h);
        let c = |k: usize| h * h * (n as f64 - k as f64 - 0.5);
        let (mut s_c, mut s_cc) = (0.0, 0.0);
        for k in 0..n {
            s_c += c(k);
            s_cc += c(k) * c(k);
        }
        // [[h^2 N, h s_c], [h s_c, s_cc]] mu = [0, 1].
        let (a11, a12, a22) = (h * h * n as f64, h * s_c, s_cc);
        let det = a11 * a22 - a12 * a12;
        let mu = [-a12 / det, a11 / det];
        let mut x = vec![0.0; 3 * n + 2];
        let (mut p, mut v, mut objective) = (0.0, 0.0, 0.0);
        for k in 0..n {
            let u = mu[0] * h + mu[1] * c(k);
            x[self.p(k)] = p;
            x[self.v(k)] = v;
            x[self.u(k)] = u;
            objective += 0.5 * h * u * u;
            p += h * v + 0.5 * h * h * u;
            v += h * u;
        }
        x[self.p(n)] = p;
        x[self.v(n)] = v;
        (x, objective)
    }
}

impl Nlp for DoubleIntegrator {
    fn num_variables(&self) -> usize {
        3 * self.n + 2
    }
    fn num_constraints(&self) -> usize {
        3 * self.n + 5
    }
    fn variable_bounds(&self, x_l: &mut [f64], x_u: &mut [f64]) {
        x_l.fill(f64::NEG_INFINITY);
        x_u.fill(f64::INFINITY);
        for k in 0..self.n {
            x_l[self.u(k)] = -self.u_max;
            x_u[self.u(k)] = self.u_max;
        }
    }
    fn constraint_bounds(&self, g_l: &mut [f64], g_u: &mut [f64]) {
        let d = self.dynamics_rows();
        g_l[..d + 4].fill(0.0);
        g_u[..d + 4].fill(0.0);
        // Boundary rows: p_0 = 0, v_0 = 0, p_N = 1, v_N = 0.
        g_l[d + 2] = 1.0;
        g_u[d + 2] = 1.0;
        g_l[d + 4..].fill(f64::NEG_INFINITY);
        g_u[d + 4..].fill(self.r_squared);
    }
    fn initial_point(&self, x: &mut [f64]) {
        x.fill(0.0);
        for k in 0..=self.n {
            x[self.p(k)] = k as f64 * self.h;
        }
    }
    fn objective(&mut self, x: &[f64]) -> Result<f64, EvalError> {
        let f = (0..self.n)
            .map(|k| 0.5 * self.h * x[self.u(k)].powi(2))
            .sum::<f64>();
        if f.is_finite() {
            Ok(f)
        } else {
            Err(EvalError::new("objective is not finite"))
        }
    }
    fn gradient(&mut self, x: &[f64], grad: &mut [f64]) -> Result<(), EvalError> {
        grad.fill(0.0);
        for k in 0..self.n {
            grad[self.u(k)] = self.h * x[self.u(k)];
        }
        Ok(())
    }
    fn constraints(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
        let (n, h) = (self.n, self.h);
        for k in 0..n {
            let (p, v, u) = (x[self.p(k)], x[self.v(k)], x[self.u(k)]);
            g[2 * k] = x[self.p(k + 1)] - p - h * v - 0.5 * h * h * u;
            g[2 * k + 1] = x[self.v(k + 1)] - v - h * u;
        }
        let d = self.dynamics_rows();
        g[d] = x[self.p(0)];
        g[d + 1] = x[self.v(0)];
        g[d + 2] = x[self.p(n)];
        g[d + 3] = x[self.v(n)];
        for k in 0..=n {
            g[self.path_row(k)] = x[self.p(k)].powi(2) + x[self.v(k)].powi(2);
        }
        Ok(())
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        let n = self.n;
        let mut s = Vec::with_capacity(9 * n + 6);
        for k in 0..n {
            s.extend([
                (2 * k, self.p(k + 1)),
                (2 * k, self.p(k)),
                (2 * k, self.v(k)),
            ]);
            s.push((2 * k, self.u(k)));
            s.extend([
                (2 * k + 1, self.v(k + 1)),
                (2 * k + 1, self.v(k)),
                (2 * k + 1, self.u(k)),
            ]);
        }
        let d = self.dynamics_rows();
        s.extend([
            (d, self.p(0)),
            (d + 1, self.v(0)),
            (d + 2, self.p(n)),
            (d + 3, self.v(n)),
        ]);
        for k in 0..=n {
            s.extend([(self.path_row(k), self.p(k)), (self.path_row(k), self.v(k))]);
        }
        s
    }
    fn jacobian_values(&mut self, x: &[f64], values: &mut [f64]) -> Result<(), EvalError> {
        let h = self.h;
        let mut i = 0;
        for _ in 0..self.n {
            values[i..i + 7].copy_from_slice(&[1.0, -1.0, -h, -0.5 * h * h, 1.0, -1.0, -h]);
            i += 7;
        }
        values[i..i + 4].fill(1.0);
        i += 4;
        for k in 0..=self.n {
            values[i] = 2.0 * x[self.p(k)];
            values[i + 1] = 2.0 * x[self.v(k)];
            i += 2;
        }
        Ok(())
    }
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        let mut s = Vec::with_capacity(3 * self.n + 2);
        for k in 0..=self.n {
            s.extend([(self.p(k), self.p(k)), (self.v(k), self.v(k))]);
            if k < self.n {
                s.push((self.u(k), self.u(k)));
            }
        }
        s
    }
    fn hessian_values(
        &mut self,
        _x: &[f64],
        sigma: f64,
        lambda: &[f64],
        values: &mut [f64],
    ) -> Result<(), EvalError> {
        let mut i = 0;
        for k in 0..=self.n {
            let l = lambda[self.path_row(k)];
            values[i] = 2.0 * l;
            values[i + 1] = 2.0 * l;
            i += 2;
            if k < self.n {
                values[i] = sigma * self.h;
                i += 1;
            }
        }
        Ok(())
    }
}
