//! Small problems written with dense derivatives, exposed through the sparse [`Nlp`] API.
//!
//! Each classic problem is a handful of plain functions (objective, gradient, constraints,
//! dense Jacobian, dense Hessian of the Lagrangian). The sparsity patterns are the entries
//! found nonzero at a few pseudo-random points, so the problems also exercise sparse
//! handling; `tests/testset_derivatives.rs` compares every value against dense central
//! differences at other points, so a pattern that missed an entry would be caught there.

use crate::nlp::{EvalError, Nlp};

/// A dense `m x n` Jacobian, row-major, filled by a problem's `jac` function.
pub struct Jac<'a> {
    n: usize,
    values: &'a mut [f64],
}

impl Jac<'_> {
    /// `dg_row / dx_col = v`.
    pub fn set(&mut self, row: usize, col: usize, v: f64) {
        self.values[row * self.n + col] = v;
    }
}

/// A dense symmetric `n x n` Hessian; only the lower triangle is stored, so `add(i, j, v)`
/// and `add(j, i, v)` mean the same entry. Problems add `sigma * d2f` and `lambda_j * d2g_j`.
pub struct Hess<'a> {
    n: usize,
    values: &'a mut [f64],
}

impl Hess<'_> {
    pub fn add(&mut self, i: usize, j: usize, v: f64) {
        let (r, c) = if i >= j { (i, j) } else { (j, i) };
        self.values[r * self.n + c] += v;
    }
}

pub type ObjectiveFn = fn(&[f64]) -> f64;
pub type VectorFn = fn(&[f64], &mut [f64]);
pub type JacobianFn = fn(&[f64], &mut Jac);
/// `(x, sigma, lambda, hessian)`: add `sigma * d2f(x) + sum_j lambda_j d2g_j(x)`.
pub type HessianFn = fn(&[f64], f64, &[f64], &mut Hess);

/// A problem's data and functions. Infinite bounds are `f64::INFINITY` / `NEG_INFINITY`.
pub struct DenseSpec {
    pub x_l: Vec<f64>,
    pub x_u: Vec<f64>,
    pub g_l: Vec<f64>,
    pub g_u: Vec<f64>,
    pub x0: Vec<f64>,
    pub f: ObjectiveFn,
    pub grad: VectorFn,
    /// Constraint values; ignored when there are none.
    pub g: VectorFn,
    pub jac: JacobianFn,
    pub hess: HessianFn,
}

/// No constraints: for the `g`/`jac` slots of bound-constrained problems.
pub fn no_g(_: &[f64], _: &mut [f64]) {}
pub fn no_jac(_: &[f64], _: &mut Jac) {}

/// A [`DenseSpec`] with its detected sparsity, implementing [`Nlp`].
pub struct DenseNlp {
    spec: DenseSpec,
    jac_pattern: Vec<(usize, usize)>,
    hess_pattern: Vec<(usize, usize)>,
    jac_dense: Vec<f64>,
    hess_dense: Vec<f64>,
}

impl DenseNlp {
    pub fn new(spec: DenseSpec) -> Self {
        let n = spec.x0.len();
        let m = spec.g_l.len();
        assert!(spec.x_l.len() == n && spec.x_u.len() == n && spec.g_u.len() == m);
        let mut nlp = Self {
            spec,
            jac_pattern: Vec::new(),
            hess_pattern: Vec::new(),
            jac_dense: vec![0.0; m * n],
            hess_dense: vec![0.0; n * n],
        };
        let mut jac_seen = vec![false; m * n];
        let mut hess_seen = vec![false; n * n];
        let mut rng = SplitMix(0x5eed_0f_b4ace);
        let mut lambda = vec![0.0; m];
        for _ in 0..4 {
            let x: Vec<f64> = nlp
                .spec
                .x0
                .iter()
                .map(|&v| v + rng.uniform(-1.5, 1.5))
                .collect();
            lambda.iter_mut().for_each(|l| *l = rng.uniform(-2.0, 2.0));
            let sigma = rng.uniform(0.5, 2.0);
            nlp.fill_dense(&x, sigma, &lambda);
            for (seen, v) in jac_seen.iter_mut().zip(&nlp.jac_dense) {
                *seen |= *v != 0.0;
            }
            for (seen, v) in hess_seen.iter_mut().zip(&nlp.hess_dense) {
                *seen |= *v != 0.0;
            }
        }
        nlp.jac_pattern = (0..m)
            .flat_map(|r| (0..n).map(move |c| (r, c)))
            .filter(|&(r, c)| jac_seen[r * n + c])
            .collect();
        nlp.hess_pattern = (0..n)
            .flat_map(|r| (0..=r).map(move |c| (r, c)))
            .filter(|&(r, c)| hess_seen[r * n + c])
            .collect();
        nlp
    }

    fn n(&self) -> usize {
        self.spec.x0.len()
    }

    fn fill_dense(&mut self, x: &[f64], sigma: f64, lambda: &[f64]) {
        let n = self.n();
        self.jac_dense.iter_mut().for_each(|v| *v = 0.0);
        (self.spec.jac)(
            x,
            &mut Jac {
                n,
                values: &mut self.jac_dense,
            },
        );
        self.hess_dense.iter_mut().for_each(|v| *v = 0.0);
        (self.spec.hess)(
            x,
            sigma,
            lambda,
            &mut Hess {
                n,
                values: &mut self.hess_dense,
            },
        );
    }
}

/// NaN or Inf in an evaluation becomes an [`EvalError`], as the trait asks.
fn finite(values: &[f64], what: &str) -> Result<(), EvalError> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(EvalError::new(format!("{what} is not finite")))
    }
}

impl Nlp for DenseNlp {
    fn num_variables(&self) -> usize {
        self.n()
    }
    fn num_constraints(&self) -> usize {
        self.spec.g_l.len()
    }
    fn variable_bounds(&self, x_l: &mut [f64], x_u: &mut [f64]) {
        x_l.copy_from_slice(&self.spec.x_l);
        x_u.copy_from_slice(&self.spec.x_u);
    }
    fn constraint_bounds(&self, g_l: &mut [f64], g_u: &mut [f64]) {
        g_l.copy_from_slice(&self.spec.g_l);
        g_u.copy_from_slice(&self.spec.g_u);
    }
    fn initial_point(&self, x: &mut [f64]) {
        x.copy_from_slice(&self.spec.x0);
    }
    fn objective(&mut self, x: &[f64]) -> Result<f64, EvalError> {
        let f = (self.spec.f)(x);
        finite(&[f], "objective")?;
        Ok(f)
    }
    fn gradient(&mut self, x: &[f64], grad: &mut [f64]) -> Result<(), EvalError> {
        (self.spec.grad)(x, grad);
        finite(grad, "gradient")
    }
    fn constraints(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
        (self.spec.g)(x, g);
        finite(g, "constraints")
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        self.jac_pattern.clone()
    }
    fn jacobian_values(&mut self, x: &[f64], values: &mut [f64]) -> Result<(), EvalError> {
        let n = self.n();
        self.jac_dense.iter_mut().for_each(|v| *v = 0.0);
        (self.spec.jac)(
            x,
            &mut Jac {
                n,
                values: &mut self.jac_dense,
            },
        );
        for (v, &(r, c)) in values.iter_mut().zip(&self.jac_pattern) {
            *v = self.jac_dense[r * n + c];
        }
        finite(values, "Jacobian")
    }
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        self.hess_pattern.clone()
    }
    fn hessian_values(
        &mut self,
        x: &[f64],
        sigma: f64,
        lambda: &[f64],
        values: &mut [f64],
    ) -> Result<(), EvalError> {
        let n = self.n();
        self.hess_dense.iter_mut().for_each(|v| *v = 0.0);
        (self.spec.hess)(
            x,
            sigma,
            lambda,
            &mut Hess {
                n,
                values: &mut self.hess_dense,
            },
        );
        for (v, &(r, c)) in values.iter_mut().zip(&self.hess_pattern) {
            *v = self.hess_dense[r * n + c];
        }
        finite(values, "Hessian")
    }
}

/// A tiny deterministic generator (SplitMix64), so patterns do not depend on a crate.
pub struct SplitMix(pub u64);

impl SplitMix {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// Uniform in `[lo, hi)`.
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        let unit = (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        lo + (hi - lo) * unit
    }
}
