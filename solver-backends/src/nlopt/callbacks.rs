//! The C callbacks NLopt calls: objective, equality and inequality constraint blocks.
//!
//! Constraint values and the Jacobian are evaluated once per point and shared by both
//! blocks (NLopt asks for them separately at the same x). An evaluation error stops NLopt
//! (`nlopt_force_stop`); nothing unwinds across the C boundary.

use std::ffi::{c_uint, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::slice;
use std::time::{Duration, Instant};

use super::ffi::{self, Opt};
use crate::backend::ProblemShape;
use crate::nlp::{EvalError, Nlp};
use crate::solution::{IterationCallback, IterationInfo};

/// One NLopt constraint: `sign * (g_row - bound)` (<= 0 or = 0).
#[derive(Debug, Clone, Copy)]
pub struct Row {
    pub row: usize,
    pub sign: f64,
    pub bound: f64,
}

/// Our rows as NLopt's equality and inequality blocks.
pub struct RowMap {
    pub equalities: Vec<Row>,
    pub inequalities: Vec<Row>,
}

impl RowMap {
    pub fn new(shape: &ProblemShape) -> Self {
        let (mut equalities, mut inequalities) = (Vec::new(), Vec::new());
        for i in 0..shape.m {
            let (lo, hi) = (shape.g_l[i], shape.g_u[i]);
            if lo == hi {
                equalities.push(Row {
                    row: i,
                    sign: 1.0,
                    bound: lo,
                });
                continue;
            }
            if hi.is_finite() {
                inequalities.push(Row {
                    row: i,
                    sign: 1.0,
                    bound: hi,
                });
            }
            if lo.is_finite() {
                inequalities.push(Row {
                    row: i,
                    sign: -1.0,
                    bound: lo,
                });
            }
        }
        Self {
            equalities,
            inequalities,
        }
    }
}

pub struct CallbackData<'a, 'cb> {
    nlp: &'a mut dyn Nlp,
    shape: &'a ProblemShape,
    pub rows: RowMap,
    user: Option<&'a mut IterationCallback<'cb>>,
    opt: Opt,
    /// The point of `g` and `jac`, and whether each is current for it.
    at: Vec<f64>,
    g: Vec<f64>,
    g_current: bool,
    jac: Vec<f64>,
    jac_current: bool,
    previous_x: Vec<f64>,
    evaluations: usize,
    pub eval_time: Duration,
    pub evaluation_failed: bool,
    /// NLopt itself produced a NaN/Inf iterate (its subproblem broke down).
    pub nonfinite_iterate: bool,
    pub panic_message: Option<String>,
    pub final_objective: f64,
}

impl<'a, 'cb> CallbackData<'a, 'cb> {
    pub fn new(
        nlp: &'a mut dyn Nlp,
        shape: &'a ProblemShape,
        rows: RowMap,
        user: Option<&'a mut IterationCallback<'cb>>,
        opt: Opt,
    ) -> Self {
        Self {
            nlp,
            shape,
            rows,
            user,
            opt,
            at: vec![f64::NAN; shape.n],
            g: vec![0.0; shape.m],
            g_current: false,
            jac: vec![0.0; shape.jac_structure.len()],
            jac_current: false,
            previous_x: shape.x0.clone(),
            evaluations: 0,
            eval_time: Duration::ZERO,
            evaluation_failed: false,
            nonfinite_iterate: false,
            panic_message: None,
            final_objective: f64::NAN,
        }
    }

    /// Times an evaluation; an error or panic stops NLopt and returns `None`.
    fn guarded<T>(&mut self, eval: impl FnOnce(&mut Self) -> Result<T, EvalError>) -> Option<T> {
        let start = Instant::now();
        let result = catch_unwind(AssertUnwindSafe(|| eval(&mut *self)));
        self.eval_time += start.elapsed();
        let failed = match result {
            Ok(Ok(v)) => return Some(v),
            Ok(Err(_)) => true,
            Err(panic) => {
                self.panic_message = Some(
                    panic
                        .downcast_ref::<&str>()
                        .map(|s| s.to_string())
                        .or_else(|| panic.downcast_ref::<String>().cloned())
                        .unwrap_or_else(|| "unknown panic".into()),
                );
                true
            }
        };
        self.evaluation_failed |= failed;
        // SAFETY: `opt` is the live optimiser running this callback.
        unsafe { (ffi::api().expect("loaded").force_stop)(self.opt) };
        None
    }

    /// `false` (and NLopt stopped) when NLopt hands us a NaN/Inf point.
    fn finite_point(&mut self, x: &[f64]) -> bool {
        if x.iter().all(|v| v.is_finite()) {
            return true;
        }
        self.nonfinite_iterate = true;
        // SAFETY: `opt` is the live optimiser running this callback.
        unsafe { (ffi::api().expect("loaded").force_stop)(self.opt) };
        false
    }

    /// Makes `g` (and `jac` when asked) current for `x`.
    fn update(&mut self, x: &[f64], need_jac: bool) -> Result<(), EvalError> {
        if self.at != x {
            self.at.copy_from_slice(x);
            self.g_current = false;
            self.jac_current = false;
        }
        if !self.g_current {
            self.nlp.constraints(x, &mut self.g)?;
            self.g_current = true;
        }
        if need_jac && !self.jac_current {
            self.nlp.jacobian_values(x, &mut self.jac)?;
            self.jac_current = true;
        }
        Ok(())
    }

    /// One constraint block: values `sign (g - bound)` and dense gradient rows.
    fn block(&mut self, equalities: bool, x: &[f64], result: &mut [f64], grad: Option<&mut [f64]>) {
        let need_jac = grad.is_some();
        if !self.finite_point(x) || self.guarded(|d| d.update(x, need_jac)).is_none() {
            result.fill(f64::NAN);
            return;
        }
        let rows = if equalities {
            &self.rows.equalities
        } else {
            &self.rows.inequalities
        };
        for (k, r) in rows.iter().enumerate() {
            result[k] = r.sign * (self.g[r.row] - r.bound);
        }
        if let Some(grad) = grad {
            let n = self.shape.n;
            grad.fill(0.0);
            for (k, r) in rows.iter().enumerate() {
                for (&(row, col), v) in self.shape.jac_structure.iter().zip(&self.jac) {
                    if row == r.row {
                        grad[k * n + col] += r.sign * v;
                    }
                }
            }
        }
    }

    /// Objective and constraint values at NLopt's answer, freshly evaluated; the flag is
    /// set when they could not be evaluated.
    pub fn final_point(&mut self, x: &[f64]) -> (f64, Vec<f64>, bool) {
        let mut g = vec![f64::NAN; self.shape.m];
        let f = self.nlp.objective(x);
        let ok = f.is_ok() && self.nlp.constraints(x, &mut g).is_ok();
        (f.unwrap_or(self.final_objective), g, !ok)
    }

    /// Objective gradient and Jacobian values at `x`, for the multiplier estimate.
    pub fn final_derivatives(&mut self, x: &[f64]) -> Option<(Vec<f64>, Vec<f64>)> {
        let mut grad = vec![0.0; self.shape.n];
        let mut jac = vec![0.0; self.shape.jac_structure.len()];
        let ok = self.nlp.gradient(x, &mut grad).is_ok()
            && self.nlp.jacobian_values(x, &mut jac).is_ok();
        ok.then_some((grad, jac))
    }

    fn report(&mut self, x: &[f64], f: f64) {
        self.evaluations += 1;
        let step = x
            .iter()
            .zip(&self.previous_x)
            .fold(0.0f64, |a, (u, v)| a.max((u - v).abs()));
        self.previous_x.copy_from_slice(x);
        if self.user.is_none() {
            return;
        }
        let Some(()) = self.guarded(|d| d.update(x, false)) else {
            return;
        };
        let info = IterationInfo {
            iteration: self.evaluations,
            objective: f,
            inf_pr: self.shape.violation(x, &self.g),
            inf_du: f64::NAN,
            mu: 0.0,
            step_norm: step,
            regularization: 0.0,
            alpha_primal: 0.0,
            alpha_dual: 0.0,
            line_search_trials: 0,
            restoration: false,
        };
        let user = self.user.as_mut().expect("checked above");
        if !user(&info) {
            // SAFETY: `opt` is the live optimiser running this callback.
            unsafe { (ffi::api().expect("loaded").force_stop)(self.opt) };
        }
    }
}

/// # Safety
/// `data` is the `CallbackData` registered with the optimiser, alive during `optimize`.
unsafe fn data<'x>(data: *mut c_void) -> &'x mut CallbackData<'x, 'x> {
    // SAFETY: guaranteed by the caller; NLopt calls back on the optimising thread.
    unsafe { &mut *data.cast::<CallbackData<'x, 'x>>() }
}

pub unsafe extern "C" fn objective(
    n: c_uint,
    x: *const f64,
    grad: *mut f64,
    user_data: *mut c_void,
) -> f64 {
    // SAFETY: NLopt passes n-vectors (grad may be NULL) and our data.
    unsafe {
        let d = data(user_data);
        let x = slice::from_raw_parts(x, n as usize);
        let grad = (!grad.is_null()).then(|| slice::from_raw_parts_mut(grad, n as usize));
        if !d.finite_point(x) {
            return f64::NAN;
        }
        let value = d.guarded(|d| {
            let f = d.nlp.objective(x)?;
            if let Some(grad) = grad {
                d.nlp.gradient(x, grad)?;
            }
            Ok(f)
        });
        match value {
            Some(f) => {
                d.report(x, f);
                f
            }
            None => f64::NAN,
        }
    }
}

unsafe fn block(
    equalities: bool,
    m: c_uint,
    result: *mut f64,
    n: c_uint,
    x: *const f64,
    grad: *mut f64,
    user_data: *mut c_void,
) {
    // SAFETY: NLopt passes an m-vector, an n-vector and an m x n gradient (or NULL).
    unsafe {
        let d = data(user_data);
        let (m, n) = (m as usize, n as usize);
        let result = slice::from_raw_parts_mut(result, m);
        let x = slice::from_raw_parts(x, n);
        let grad = (!grad.is_null()).then(|| slice::from_raw_parts_mut(grad, m * n));
        d.block(equalities, x, result, grad);
    }
}

pub unsafe extern "C" fn equalities(
    m: c_uint,
    result: *mut f64,
    n: c_uint,
    x: *const f64,
    grad: *mut f64,
    user_data: *mut c_void,
) {
    // SAFETY: see `block`.
    unsafe { block(true, m, result, n, x, grad, user_data) }
}

pub unsafe extern "C" fn inequalities(
    m: c_uint,
    result: *mut f64,
    n: c_uint,
    x: *const f64,
    grad: *mut f64,
    user_data: *mut c_void,
) {
    // SAFETY: see `block`.
    unsafe { block(false, m, result, n, x, grad, user_data) }
}
