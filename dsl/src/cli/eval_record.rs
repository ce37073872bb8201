//! The NLP as the solver sees it, keeping the message of the last failed evaluation: the
//! backends end with `evaluation_error` but do not say why, while brace's evaluation
//! errors name the function, the interval and the entry that gave NaN or Inf.

use brace_solvers::{EvalError, Nlp};

/// Forwards every call to `inner`; remembers the last [`EvalError`]. (Trial points that
/// fail and are cut back are normal: only the last failure explains an
/// `evaluation_error`.)
pub struct Recording<'a> {
    inner: &'a mut dyn Nlp,
    last_error: Option<EvalError>,
}

impl<'a> Recording<'a> {
    pub fn new(inner: &'a mut dyn Nlp) -> Recording<'a> {
        Recording {
            inner,
            last_error: None,
        }
    }

    pub fn last_error(&self) -> Option<&EvalError> {
        self.last_error.as_ref()
    }

    fn record<T>(&mut self, result: Result<T, EvalError>) -> Result<T, EvalError> {
        if let Err(e) = &result {
            self.last_error = Some(e.clone());
        }
        result
    }
}

impl Nlp for Recording<'_> {
    fn num_variables(&self) -> usize {
        self.inner.num_variables()
    }
    fn num_constraints(&self) -> usize {
        self.inner.num_constraints()
    }
    fn variable_bounds(&self, x_l: &mut [f64], x_u: &mut [f64]) {
        self.inner.variable_bounds(x_l, x_u)
    }
    fn constraint_bounds(&self, g_l: &mut [f64], g_u: &mut [f64]) {
        self.inner.constraint_bounds(g_l, g_u)
    }
    fn initial_point(&self, x: &mut [f64]) {
        self.inner.initial_point(x)
    }
    fn initial_multipliers(&self, lambda: &mut [f64], z_l: &mut [f64], z_u: &mut [f64]) -> bool {
        self.inner.initial_multipliers(lambda, z_l, z_u)
    }
    fn objective(&mut self, x: &[f64]) -> Result<f64, EvalError> {
        let r = self.inner.objective(x);
        self.record(r)
    }
    fn gradient(&mut self, x: &[f64], grad: &mut [f64]) -> Result<(), EvalError> {
        let r = self.inner.gradient(x, grad);
        self.record(r)
    }
    fn constraints(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
        let r = self.inner.constraints(x, g);
        self.record(r)
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        self.inner.jacobian_structure()
    }
    fn jacobian_values(&mut self, x: &[f64], values: &mut [f64]) -> Result<(), EvalError> {
        let r = self.inner.jacobian_values(x, values);
        self.record(r)
    }
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        self.inner.hessian_structure()
    }
    fn hessian_values(
        &mut self,
        x: &[f64],
        sigma: f64,
        lambda: &[f64],
        values: &mut [f64],
    ) -> Result<(), EvalError> {
        let r = self.inner.hessian_values(x, sigma, lambda, values);
        self.record(r)
    }
    fn variable_name(&self, i: usize) -> String {
        self.inner.variable_name(i)
    }
    fn constraint_name(&self, j: usize) -> String {
        self.inner.constraint_name(j)
    }
}
