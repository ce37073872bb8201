//! Problems shared by the `ipm` tests and the benchmark.
#![allow(dead_code)]

use brace_solvers::{EvalError, Nlp};

/// A small dense NLP given by plain functions: every Jacobian entry and every
/// lower-triangle Hessian entry is structurally present.
pub struct Dense {
    /// Objective and Hessian evaluations that returned NaN/Inf (the solver must have cut
    /// those steps).
    pub nan_evaluations: usize,
    /// Warm-start multipliers (lambda, z_l, z_u).
    pub multipliers: Option<(Vec<f64>, Vec<f64>, Vec<f64>)>,
    pub n: usize,
    pub m: usize,
    pub x_l: Vec<f64>,
    pub x_u: Vec<f64>,
    pub g_l: Vec<f64>,
    pub g_u: Vec<f64>,
    pub x0: Vec<f64>,
    pub f: fn(&[f64]) -> f64,
    pub grad: fn(&[f64], &mut [f64]),
    pub g: fn(&[f64], &mut [f64]),
    /// Row-major m x n.
    pub jac: fn(&[f64], &mut [f64]),
    /// Dense n x n (row-major) Hessian of `sigma f + lambda' g`.
    pub hess: fn(&[f64], f64, &[f64], &mut [f64]),
    /// Give the Hessian's structure in the upper triangle (an invalid problem, which the
    /// solvers must refuse) instead of the lower.
    pub upper_triangle: bool,
}

pub const INF: f64 = f64::INFINITY;

fn finite(v: f64, what: &str) -> Result<f64, EvalError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(EvalError::new(format!("{what} is {v}")))
    }
}

impl Nlp for Dense {
    fn num_variables(&self) -> usize {
        self.n
    }
    fn num_constraints(&self) -> usize {
        self.m
    }
    fn variable_bounds(&self, l: &mut [f64], u: &mut [f64]) {
        l.copy_from_slice(&self.x_l);
        u.copy_from_slice(&self.x_u);
    }
    fn constraint_bounds(&self, l: &mut [f64], u: &mut [f64]) {
        l.copy_from_slice(&self.g_l);
        u.copy_from_slice(&self.g_u);
    }
    fn initial_point(&self, x: &mut [f64]) {
        x.copy_from_slice(&self.x0);
    }
    fn initial_multipliers(&self, lambda: &mut [f64], z_l: &mut [f64], z_u: &mut [f64]) -> bool {
        match &self.multipliers {
            Some((l, zl, zu)) => {
                lambda.copy_from_slice(l);
                z_l.copy_from_slice(zl);
                z_u.copy_from_slice(zu);
                true
            }
            None => false,
        }
    }
    fn objective(&mut self, x: &[f64]) -> Result<f64, EvalError> {
        let f = (self.f)(x);
        if !f.is_finite() {
            self.nan_evaluations += 1;
        }
        finite(f, "f")
    }
    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
        (self.grad)(x, g);
        Ok(())
    }
    fn constraints(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
        (self.g)(x, g);
        Ok(())
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        (0..self.m)
            .flat_map(|r| (0..self.n).map(move |c| (r, c)))
            .collect()
    }
    fn jacobian_values(&mut self, x: &[f64], v: &mut [f64]) -> Result<(), EvalError> {
        (self.jac)(x, v);
        Ok(())
    }
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        let upper = self.upper_triangle;
        (0..self.n)
            .flat_map(|r| (0..=r).map(move |c| if upper { (c, r) } else { (r, c) }))
            .collect()
    }
    fn hessian_values(
        &mut self,
        x: &[f64],
        sigma: f64,
        lambda: &[f64],
        v: &mut [f64],
    ) -> Result<(), EvalError> {
        let n = self.n;
        let mut full = vec![0.0; n * n];
        (self.hess)(x, sigma, lambda, &mut full);
        if full.iter().any(|v| !v.is_finite()) {
            self.nan_evaluations += 1;
        }
        let mut k = 0;
        for r in 0..n {
            for c in 0..=r {
                v[k] = full[r * n + c];
                k += 1;
            }
        }
        Ok(())
    }
}

/// Pendulum brought to rest: states (theta, omega) at N+1 mesh points, torque u on N
/// intervals, semi-implicit Euler defects, `|u| <= u_max`, a speed limit `|omega + omega^3 / 20| <= 40`
/// as an inequality row, the initial state fixed. Banded Jacobian and diagonal Hessian.
pub struct Pendulum {
    pub intervals: usize,
    pub h: f64,
    /// Initial angle (rad), also the static initial guess of every mesh point.
    pub theta0: f64,
}

impl Pendulum {
    pub fn new(intervals: usize, horizon: f64) -> Self {
        Self {
            intervals,
            h: horizon / intervals as f64,
            theta0: 1.0,
        }
    }
    pub fn theta(k: usize) -> usize {
        3 * k
    }
    pub fn omega(k: usize) -> usize {
        3 * k + 1
    }
    pub fn u(k: usize) -> usize {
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
        l[0] = self.theta0;
        u[0] = self.theta0;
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
            x[Self::theta(k)] = self.theta0;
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
