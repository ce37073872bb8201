//! The C callbacks Ipopt calls during a solve; each finds its [`CallbackData`] through the
//! user-data pointer. An evaluation error or a panic returns `FALSE` to Ipopt (which then
//! cuts the step or stops); nothing unwinds across the C boundary.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::slice;
use std::time::{Duration, Instant};

use super::ffi::{Bool, Index, Number, UserData};
use crate::backend::ProblemShape;
use crate::nlp::{EvalError, Nlp};
use crate::solution::{IterationCallback, IterationInfo};

pub struct CallbackData<'a, 'cb> {
    nlp: &'a mut dyn Nlp,
    jac_rows: Vec<Index>,
    jac_cols: Vec<Index>,
    hess_rows: Vec<Index>,
    hess_cols: Vec<Index>,
    user: Option<&'a mut IterationCallback<'cb>>,
    /// Last iteration number Ipopt reported.
    pub iterations: usize,
    pub eval_time: Duration,
    /// The user callback asked to stop because an evaluation could not be recovered.
    pub stopped_by_error: bool,
    pub panic_message: Option<String>,
}

impl<'a, 'cb> CallbackData<'a, 'cb> {
    pub fn new(
        nlp: &'a mut dyn Nlp,
        shape: &ProblemShape,
        user: Option<&'a mut IterationCallback<'cb>>,
    ) -> Self {
        let split = |s: &[(usize, usize)]| -> (Vec<Index>, Vec<Index>) {
            s.iter().map(|&(r, c)| (r as Index, c as Index)).unzip()
        };
        let (jac_rows, jac_cols) = split(&shape.jac_structure);
        let (hess_rows, hess_cols) = split(&shape.hess_structure);
        Self {
            nlp,
            jac_rows,
            jac_cols,
            hess_rows,
            hess_cols,
            user,
            iterations: 0,
            eval_time: Duration::ZERO,
            stopped_by_error: false,
            panic_message: None,
        }
    }

    /// Runs an evaluation, timing it; `Err` and panics become `FALSE`.
    fn evaluate(&mut self, eval: impl FnOnce(&mut dyn Nlp) -> Result<(), EvalError>) -> Bool {
        let start = Instant::now();
        let result = catch_unwind(AssertUnwindSafe(|| eval(&mut *self.nlp)));
        self.eval_time += start.elapsed();
        match result {
            Ok(Ok(())) => 1,
            Ok(Err(_)) => 0,
            Err(panic) => {
                self.panic_message = Some(panic_text(&panic));
                0
            }
        }
    }
}

fn panic_text(panic: &Box<dyn std::any::Any + Send>) -> String {
    if let Some(s) = panic.downcast_ref::<&str>() {
        s.to_string()
    } else if let Some(s) = panic.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic".into()
    }
}

/// # Safety
/// `user_data` is the `CallbackData` passed to `IpoptSolve`, alive for the whole solve.
unsafe fn data<'x>(user_data: UserData) -> &'x mut CallbackData<'x, 'x> {
    // SAFETY: guaranteed by the caller (see above); Ipopt calls back on one thread.
    unsafe { &mut *user_data.cast::<CallbackData<'x, 'x>>() }
}

/// # Safety
/// `ptr` points to `len` valid numbers.
unsafe fn view<'x>(ptr: *const Number, len: Index) -> &'x [Number] {
    // SAFETY: guaranteed by the caller.
    unsafe { slice::from_raw_parts(ptr, len as usize) }
}

/// # Safety
/// `ptr` points to `len` writable numbers.
unsafe fn view_mut<'x>(ptr: *mut Number, len: Index) -> &'x mut [Number] {
    // SAFETY: guaranteed by the caller.
    unsafe { slice::from_raw_parts_mut(ptr, len as usize) }
}

pub unsafe extern "C" fn eval_f(
    n: Index,
    x: *mut Number,
    _new_x: Bool,
    obj: *mut Number,
    user_data: UserData,
) -> Bool {
    // SAFETY: Ipopt passes arrays of the declared sizes and our user data.
    unsafe {
        let x = view(x, n);
        data(user_data).evaluate(|nlp| {
            *obj = nlp.objective(x)?;
            Ok(())
        })
    }
}

pub unsafe extern "C" fn eval_grad_f(
    n: Index,
    x: *mut Number,
    _new_x: Bool,
    grad: *mut Number,
    user_data: UserData,
) -> Bool {
    // SAFETY: as in `eval_f`.
    unsafe {
        let (x, grad) = (view(x, n), view_mut(grad, n));
        data(user_data).evaluate(|nlp| nlp.gradient(x, grad))
    }
}

pub unsafe extern "C" fn eval_g(
    n: Index,
    x: *mut Number,
    _new_x: Bool,
    m: Index,
    g: *mut Number,
    user_data: UserData,
) -> Bool {
    if m == 0 {
        return 1;
    }
    // SAFETY: as in `eval_f`.
    unsafe {
        let (x, g) = (view(x, n), view_mut(g, m));
        data(user_data).evaluate(|nlp| nlp.constraints(x, g))
    }
}

/// Structure call when `values` is null, values call otherwise.
pub unsafe extern "C" fn eval_jac_g(
    n: Index,
    x: *mut Number,
    _new_x: Bool,
    _m: Index,
    nele: Index,
    i_row: *mut Index,
    j_col: *mut Index,
    values: *mut Number,
    user_data: UserData,
) -> Bool {
    if nele == 0 {
        return 1; // nothing to fill (the arrays may be null)
    }
    // SAFETY: as in `eval_f`; index arrays have `nele` entries.
    unsafe {
        let d = data(user_data);
        if values.is_null() {
            let len = nele as usize;
            slice::from_raw_parts_mut(i_row, len).copy_from_slice(&d.jac_rows);
            slice::from_raw_parts_mut(j_col, len).copy_from_slice(&d.jac_cols);
            return 1;
        }
        let (x, values) = (view(x, n), view_mut(values, nele));
        d.evaluate(|nlp| nlp.jacobian_values(x, values))
    }
}

pub unsafe extern "C" fn eval_h(
    n: Index,
    x: *mut Number,
    _new_x: Bool,
    obj_factor: Number,
    m: Index,
    lambda: *mut Number,
    _new_lambda: Bool,
    nele: Index,
    i_row: *mut Index,
    j_col: *mut Index,
    values: *mut Number,
    user_data: UserData,
) -> Bool {
    if nele == 0 {
        return 1; // a linear problem: no Hessian entries
    }
    // SAFETY: as in `eval_jac_g`.
    unsafe {
        let d = data(user_data);
        if values.is_null() {
            let len = nele as usize;
            slice::from_raw_parts_mut(i_row, len).copy_from_slice(&d.hess_rows);
            slice::from_raw_parts_mut(j_col, len).copy_from_slice(&d.hess_cols);
            return 1;
        }
        let x = view(x, n);
        let lambda: &[Number] = if m == 0 { &[] } else { view(lambda, m) };
        let values = view_mut(values, nele);
        d.evaluate(|nlp| nlp.hessian_values(x, obj_factor, lambda, values))
    }
}

/// Records the iteration count and forwards Ipopt's progress to the user's callback.
pub unsafe extern "C" fn intermediate(
    alg_mod: Index,
    iter_count: Index,
    obj_value: Number,
    inf_pr: Number,
    inf_du: Number,
    mu: Number,
    d_norm: Number,
    regularization_size: Number,
    alpha_du: Number,
    alpha_pr: Number,
    ls_trials: Index,
    user_data: UserData,
) -> Bool {
    // SAFETY: as in `eval_f`.
    let d = unsafe { data(user_data) };
    d.iterations = iter_count.max(0) as usize;
    let Some(user) = d.user.as_mut() else {
        return 1;
    };
    let info = IterationInfo {
        iteration: d.iterations,
        objective: obj_value,
        inf_pr,
        inf_du,
        mu,
        step_norm: d_norm,
        regularization: regularization_size,
        alpha_primal: alpha_pr,
        alpha_dual: alpha_du,
        line_search_trials: ls_trials.max(0) as usize,
        // Ipopt's mode: 0 regular, 1 restoration
        restoration: alg_mod == 1,
    };
    match catch_unwind(AssertUnwindSafe(|| user(&info))) {
        Ok(go_on) => go_on as Bool,
        Err(panic) => {
            d.panic_message = Some(panic_text(&panic));
            0
        }
    }
}
