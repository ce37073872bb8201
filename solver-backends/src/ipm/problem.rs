//! The NLP as the iteration sees it: fixed variables and unbounded rows removed,
//! objective and rows scaled, every evaluation timed and checked for NaN/Inf.
//!
//! Gradient-based scaling (Waechter & Biegler 2006, section 3.8): at the starting point,
//! `s_f = min(1, g_max / ||grad f||_inf)` and `s_j = min(1, g_max / ||grad g_j||_inf)`.
//! The solver sees `s_f f(x)` and `s_j g_j(x)`; multipliers are mapped back at the end.

use std::time::{Duration, Instant};

use crate::backend::ProblemShape;
use crate::nlp::{EvalError, Nlp};
use crate::solution::SolveError;

/// Bounds beyond this magnitude count as infinite (Ipopt's `nlp_lower/upper_bound_inf`).
pub const INFINITE_BOUND: f64 = 1e19;

pub struct ScaledProblem<'a> {
    nlp: &'a mut dyn Nlp,
    pub n_full: usize,
    pub m_full: usize,
    /// Free variable k is `x_full[free_vars[k]]`; fixed ones keep `x_fixed`.
    pub free_vars: Vec<usize>,
    pub fixed_vars: Vec<usize>,
    /// Kept row r is `g_full[kept_rows[r]]`; rows without finite bounds are dropped.
    pub kept_rows: Vec<usize>,
    pub is_equality: Vec<bool>,
    /// Bounds in the scaled, reduced problem (infinite where absent).
    pub x_l: Vec<f64>,
    pub x_u: Vec<f64>,
    pub g_l: Vec<f64>,
    pub g_u: Vec<f64>,
    pub obj_scale: f64,
    pub row_scale: Vec<f64>,
    /// Reduced sparsity and where each entry comes from in the full triplet lists.
    pub jac_structure: Vec<(usize, usize)>,
    jac_source: Vec<usize>,
    pub hess_structure: Vec<(usize, usize)>,
    hess_source: Vec<usize>,
    // full-size workspaces
    x_full: Vec<f64>,
    g_full: Vec<f64>,
    grad_full: Vec<f64>,
    lambda_full: Vec<f64>,
    jac_full: Vec<f64>,
    hess_full: Vec<f64>,
    pub eval_time: Duration,
    pub full_x_l: Vec<f64>,
    pub full_x_u: Vec<f64>,
    pub full_g_l: Vec<f64>,
    pub full_g_u: Vec<f64>,
}

fn finite_or(v: f64, inf: f64) -> f64 {
    if v.abs() >= INFINITE_BOUND { inf } else { v }
}

fn check_finite(what: &str, values: &[f64]) -> Result<(), EvalError> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(i) => Err(EvalError::new(format!("{what}[{i}] is {}", values[i]))),
        None => Ok(()),
    }
}

impl<'a> ScaledProblem<'a> {
    /// Reads and validates the problem's structure. Scaling is set later by
    /// [`ScaledProblem::compute_scaling`].
    pub fn new(nlp: &'a mut dyn Nlp) -> Result<Self, SolveError> {
        // the one structure check of every backend
        let ProblemShape {
            n,
            m,
            x_l: mut xl,
            x_u: mut xu,
            g_l: mut gl,
            g_u: mut gu,
            jac_structure: jac,
            hess_structure: hess,
            ..
        } = ProblemShape::read(&*nlp)?;
        for i in 0..n {
            xl[i] = finite_or(xl[i], f64::NEG_INFINITY);
            xu[i] = finite_or(xu[i], f64::INFINITY);
        }
        for j in 0..m {
            gl[j] = finite_or(gl[j], f64::NEG_INFINITY);
            gu[j] = finite_or(gu[j], f64::INFINITY);
        }
        let mut var_pos = vec![usize::MAX; n];
        let mut free_vars = Vec::new();
        let mut fixed_vars = Vec::new();
        for i in 0..n {
            if xl[i] == xu[i] {
                fixed_vars.push(i);
            } else {
                var_pos[i] = free_vars.len();
                free_vars.push(i);
            }
        }
        let mut row_pos = vec![usize::MAX; m];
        let mut kept_rows = Vec::new();
        for j in 0..m {
            if gl[j].is_finite() || gu[j].is_finite() {
                row_pos[j] = kept_rows.len();
                kept_rows.push(j);
            }
        }
        let mut jac_structure = Vec::new();
        let mut jac_source = Vec::new();
        for (k, &(r, c)) in jac.iter().enumerate() {
            if row_pos[r] != usize::MAX && var_pos[c] != usize::MAX {
                jac_structure.push((row_pos[r], var_pos[c]));
                jac_source.push(k);
            }
        }
        let mut hess_structure = Vec::new();
        let mut hess_source = Vec::new();
        for (k, &(r, c)) in hess.iter().enumerate() {
            if var_pos[r] != usize::MAX && var_pos[c] != usize::MAX {
                // lower triangle (checked), and the free variables keep their order
                hess_structure.push((var_pos[r], var_pos[c]));
                hess_source.push(k);
            }
        }
        let mr = kept_rows.len();
        Ok(Self {
            x_l: free_vars.iter().map(|&i| xl[i]).collect(),
            x_u: free_vars.iter().map(|&i| xu[i]).collect(),
            g_l: kept_rows.iter().map(|&j| gl[j]).collect(),
            g_u: kept_rows.iter().map(|&j| gu[j]).collect(),
            is_equality: kept_rows.iter().map(|&j| gl[j] == gu[j]).collect(),
            obj_scale: 1.0,
            row_scale: vec![1.0; mr],
            jac_structure,
            jac_source,
            hess_structure,
            hess_source,
            x_full: {
                let mut x0 = vec![0.0; n];
                for &i in &fixed_vars {
                    x0[i] = xl[i];
                }
                x0
            },
            g_full: vec![0.0; m],
            grad_full: vec![0.0; n],
            lambda_full: vec![0.0; m],
            jac_full: vec![0.0; jac.len()],
            hess_full: vec![0.0; hess.len()],
            eval_time: Duration::ZERO,
            full_x_l: xl,
            full_x_u: xu,
            full_g_l: gl,
            full_g_u: gu,
            nlp,
            n_full: n,
            m_full: m,
            free_vars,
            fixed_vars,
            kept_rows,
        })
    }

    pub fn n(&self) -> usize {
        self.free_vars.len()
    }

    pub fn m(&self) -> usize {
        self.kept_rows.len()
    }

    /// The problem's starting point, reduced to the free variables.
    pub fn initial_point(&mut self, x: &mut [f64]) {
        let mut full = vec![0.0; self.n_full];
        self.nlp.initial_point(&mut full);
        for (k, &i) in self.free_vars.iter().enumerate() {
            x[k] = full[i];
        }
    }

    /// Warm-start multipliers in the scaled, reduced problem, if the problem has them.
    /// `z_l`, `z_u` are per free variable.
    pub fn initial_multipliers(
        &mut self,
        lambda: &mut [f64],
        z_l: &mut [f64],
        z_u: &mut [f64],
    ) -> bool {
        let mut lf = vec![0.0; self.m_full];
        let mut zlf = vec![0.0; self.n_full];
        let mut zuf = vec![0.0; self.n_full];
        if !self.nlp.initial_multipliers(&mut lf, &mut zlf, &mut zuf) {
            return false;
        }
        for (r, &j) in self.kept_rows.iter().enumerate() {
            lambda[r] = lf[j] * self.obj_scale / self.row_scale[r];
        }
        for (k, &i) in self.free_vars.iter().enumerate() {
            z_l[k] = zlf[i] * self.obj_scale;
            z_u[k] = zuf[i] * self.obj_scale;
        }
        true
    }

    fn expand(&mut self, x: &[f64]) {
        for (k, &i) in self.free_vars.iter().enumerate() {
            self.x_full[i] = x[k];
        }
    }

    /// Gradient-based scaling at `x` (a point inside the bounds). Bounds of the rows are
    /// scaled with them. Call once, before the iteration.
    pub fn compute_scaling(&mut self, x: &[f64], max_gradient: f64) -> Result<(), EvalError> {
        self.expand(x);
        let t = Instant::now();
        let result = self
            .nlp
            .gradient(&self.x_full, &mut self.grad_full)
            .and_then(|_| self.nlp.jacobian_values(&self.x_full, &mut self.jac_full));
        self.eval_time += t.elapsed();
        result?;
        check_finite("gradient", &self.grad_full)?;
        check_finite("Jacobian", &self.jac_full)?;
        let gmax = self
            .free_vars
            .iter()
            .fold(0.0f64, |a, &i| a.max(self.grad_full[i].abs()));
        self.obj_scale = if gmax > max_gradient {
            max_gradient / gmax
        } else {
            1.0
        };
        let mut row_max = vec![0.0f64; self.m()];
        for (k, &(r, _)) in self.jac_structure.iter().enumerate() {
            row_max[r] = row_max[r].max(self.jac_full[self.jac_source[k]].abs());
        }
        for (r, &row_max) in row_max.iter().enumerate() {
            let s = if row_max > max_gradient {
                max_gradient / row_max
            } else {
                1.0
            };
            self.row_scale[r] = s;
            self.g_l[r] *= s;
            self.g_u[r] *= s;
        }
        Ok(())
    }

    /// Back to unit scaling (after a failed `compute_scaling`).
    pub fn reset_scaling(&mut self) {
        for r in 0..self.m() {
            self.g_l[r] /= self.row_scale[r];
            self.g_u[r] /= self.row_scale[r];
            self.row_scale[r] = 1.0;
        }
        self.obj_scale = 1.0;
    }

    fn timed<T>(
        &mut self,
        f: impl FnOnce(&mut Self) -> Result<T, EvalError>,
    ) -> Result<T, EvalError> {
        let t = Instant::now();
        let r = f(self);
        self.eval_time += t.elapsed();
        r
    }

    /// Scaled objective.
    pub fn objective(&mut self, x: &[f64]) -> Result<f64, EvalError> {
        self.expand(x);
        let f = self.timed(|p| p.nlp.objective(&p.x_full))?;
        if !f.is_finite() {
            return Err(EvalError::new(format!("objective is {f}")));
        }
        Ok(f * self.obj_scale)
    }

    /// Scaled gradient over the free variables.
    pub fn gradient(&mut self, x: &[f64], grad: &mut [f64]) -> Result<(), EvalError> {
        self.expand(x);
        self.timed(|p| p.nlp.gradient(&p.x_full, &mut p.grad_full))?;
        check_finite("gradient", &self.grad_full)?;
        for (k, &i) in self.free_vars.iter().enumerate() {
            grad[k] = self.grad_full[i] * self.obj_scale;
        }
        Ok(())
    }

    /// Scaled values of the kept rows.
    pub fn constraints(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
        self.expand(x);
        self.timed(|p| p.nlp.constraints(&p.x_full, &mut p.g_full))?;
        check_finite("constraint", &self.g_full)?;
        for (r, &j) in self.kept_rows.iter().enumerate() {
            g[r] = self.g_full[j] * self.row_scale[r];
        }
        Ok(())
    }

    /// Scaled Jacobian values in the order of `jac_structure`.
    pub fn jacobian(&mut self, x: &[f64], values: &mut [f64]) -> Result<(), EvalError> {
        self.expand(x);
        self.timed(|p| p.nlp.jacobian_values(&p.x_full, &mut p.jac_full))?;
        check_finite("Jacobian", &self.jac_full)?;
        for (k, &(r, _)) in self.jac_structure.iter().enumerate() {
            values[k] = self.jac_full[self.jac_source[k]] * self.row_scale[r];
        }
        Ok(())
    }

    /// Hessian of `sigma * s_f f + lambda' (S g)` in the order of `hess_structure`.
    pub fn hessian(
        &mut self,
        x: &[f64],
        sigma: f64,
        lambda: &[f64],
        values: &mut [f64],
    ) -> Result<(), EvalError> {
        self.expand(x);
        for (r, &j) in self.kept_rows.iter().enumerate() {
            self.lambda_full[j] = lambda[r] * self.row_scale[r];
        }
        let obj_factor = sigma * self.obj_scale;
        self.timed(|p| {
            p.nlp
                .hessian_values(&p.x_full, obj_factor, &p.lambda_full, &mut p.hess_full)
        })?;
        check_finite("Hessian", &self.hess_full)?;
        for (k, &src) in self.hess_source.iter().enumerate() {
            values[k] = self.hess_full[src];
        }
        Ok(())
    }

    /// The full (unscaled) point for `x`.
    pub fn full_x(&mut self, x: &[f64]) -> Vec<f64> {
        self.expand(x);
        self.x_full.clone()
    }

    /// The unscaled constraints g(x) alone: for the report of a solve that ends where
    /// the objective (or a derivative) cannot be evaluated.
    pub fn unscaled_constraints(&mut self, x_full: &[f64]) -> Result<Vec<f64>, EvalError> {
        let t = Instant::now();
        let mut g = vec![0.0; self.m_full];
        let r = self.nlp.constraints(x_full, &mut g);
        self.eval_time += t.elapsed();
        r.map(|()| g)
    }

    /// Unscaled objective, constraints, gradient and Jacobian-transpose product at the
    /// full point, for the solution report.
    pub fn unscaled_at(
        &mut self,
        x_full: &[f64],
        lambda_full: &[f64],
    ) -> Result<(f64, Vec<f64>, Vec<f64>), EvalError> {
        let t = Instant::now();
        let mut g = vec![0.0; self.m_full];
        let mut grad = vec![0.0; self.n_full];
        let f = self.nlp.objective(x_full);
        let r = f.and_then(|f| {
            self.nlp.constraints(x_full, &mut g)?;
            self.nlp.gradient(x_full, &mut grad)?;
            self.nlp.jacobian_values(x_full, &mut self.jac_full)?;
            Ok(f)
        });
        self.eval_time += t.elapsed();
        let f = r?;
        // grad_L = grad f + J' lambda (over all variables)
        let jac = self.nlp.jacobian_structure();
        for (k, &(row, col)) in jac.iter().enumerate() {
            grad[col] += self.jac_full[k] * lambda_full[row];
        }
        Ok((f, g, grad))
    }
}
