//! `nlopt`: NLopt's gradient-based local methods for small dense problems, through its C
//! API (Debian `libnlopt-dev`), loaded at run time like Ipopt.
//!
//! Algorithms (option `algorithm`): `slsqp` (default; SQP with BFGS, equalities and
//! inequalities), `auglag` (augmented Lagrangian around the bound-constrained local method
//! of option `local_algorithm`, default `slsqp`; with `lbfgs` it stopped on roundoff in
//! HS14 and HS18), `mma` and `ccsaq` (Svanberg's moving
//! asymptotes and its quadratic variant; inequalities only).
//!
//! Rows `g_l <= g(x) <= g_u` become NLopt constraints: an equality `g - g_l = 0` when
//! `g_l == g_u`, otherwise `g - g_u <= 0` and/or `g_l - g <= 0` (two-sided rows give two).
//! Jacobian rows are made dense (O(m n) per evaluation): meant for small problems.
//!
//! **Statuses.** NLopt has no infeasibility verdict. A run that ends, converged or not, at
//! a point whose constraint violation exceeds `feasibility_tol` (default 1e-6) is reported
//! [`Status::LocallyInfeasible`]: the methods minimise the violation when they cannot
//! remove it, so that is where they stop. A feasible stop on NLopt's tolerances is
//! `Optimal`; a run stopped because NLopt produced a NaN point (its subproblem broke
//! down) is `LocallyInfeasible` when that point is infeasible, else `NumericalError`; a stop limited by roundoff is `NumericalError` (it may be anywhere). NLopt returns no
//! multipliers: `lambda`, `z_l` and `z_u` are least-squares estimates over the rows and
//! bounds active at the answer (NaN when the derivatives could not be evaluated there). Iterations are counted
//! as objective evaluations, and the iteration callback is called after each one.

mod callbacks;
mod ffi;

use std::ffi::CString;
use std::time::Instant;

use crate::backend::{ProblemShape, least_squares_multipliers};
use crate::nlp::Nlp;
use crate::solution::{IterationCallback, Solution, SolveError, Status};
use crate::solver::Solver;
use callbacks::{CallbackData, RowMap};

/// A row or bound this close (relatively) to its limit at the answer counts as active for
/// the multiplier estimate: SLSQP stops with active rows satisfied to ~1e-5 only.
const ACTIVE_TOL: f64 = 1e-4;

/// The NLopt backend and its settings (all settable with [`Solver::set_option`]).
#[derive(Debug, Clone)]
pub struct Nlopt {
    /// `slsqp`, `auglag`, `mma` or `ccsaq`.
    pub algorithm: String,
    /// The subsidiary method of `auglag`: `slsqp` (default), `lbfgs`, `mma`, `ccsaq` or
    /// `tnewton`.
    pub local_algorithm: String,
    /// Stop when f changes by less than this, relatively (default 0: off, since NLopt's f
    /// test also fires on a constant objective before the constraints are met).
    pub ftol_rel: f64,
    /// ... or absolutely (default 0: off).
    pub ftol_abs: f64,
    /// Stop when x changes by less than this, relatively (default 1e-10).
    pub xtol_rel: f64,
    /// Maximum objective evaluations (default 20,000).
    pub max_eval: i32,
    /// Wall-time limit in seconds (default: none).
    pub max_time: f64,
    /// Tolerance NLopt applies to each constraint (default 1e-7). NLopt returns the best point it saw within this tolerance, so it must be reachable: at 1e-8 SLSQP on HS26 returned its start.
    pub constraint_tol: f64,
    /// Above this violation at the end, the result is `LocallyInfeasible` (default 1e-6).
    pub feasibility_tol: f64,
}

impl Default for Nlopt {
    fn default() -> Self {
        Self {
            algorithm: "slsqp".into(),
            local_algorithm: "slsqp".into(),
            ftol_rel: 0.0,
            ftol_abs: 0.0,
            xtol_rel: 1e-10,
            max_eval: 20_000,
            max_time: 0.0,
            constraint_tol: 1e-7,
            feasibility_tol: 1e-6,
        }
    }
}

/// NLopt's own names of the algorithms we offer.
fn nlopt_name(algorithm: &str) -> Option<&'static str> {
    Some(match algorithm {
        "slsqp" => "LD_SLSQP",
        "auglag" => "AUGLAG",
        "mma" => "LD_MMA",
        "ccsaq" => "LD_CCSAQ",
        "lbfgs" => "LD_LBFGS",
        "tnewton" => "LD_TNEWTON_PRECOND_RESTART",
        _ => return None,
    })
}

impl Nlopt {
    pub fn new() -> Self {
        Self::default()
    }

    /// The reason NLopt cannot be used here, if it cannot.
    pub fn unavailable_reason() -> Option<String> {
        ffi::api().err().map(|e| e.to_string())
    }

    fn create(
        &self,
        api: &'static ffi::Api,
        algorithm: &str,
        n: usize,
    ) -> Result<Handle, SolveError> {
        let name = nlopt_name(algorithm).ok_or_else(|| {
            SolveError::InvalidOption(format!("unknown nlopt algorithm `{algorithm}`"))
        })?;
        let c_name = CString::new(name).expect("static name");
        // SAFETY: a NUL-terminated string; n fits (checked by the caller).
        let raw = unsafe { (api.create)((api.algorithm_from_string)(c_name.as_ptr()), n as u32) };
        if raw.is_null() {
            return Err(SolveError::Unavailable(format!(
                "this NLopt has no algorithm {name}"
            )));
        }
        let handle = Handle { api, raw };
        // SAFETY: a live optimiser.
        unsafe {
            (api.set_ftol_rel)(raw, self.ftol_rel);
            (api.set_ftol_abs)(raw, self.ftol_abs);
            (api.set_xtol_rel)(raw, self.xtol_rel);
        }
        Ok(handle)
    }
}

/// Destroys an NLopt optimiser on every path.
struct Handle {
    api: &'static ffi::Api,
    raw: ffi::Opt,
}

impl Drop for Handle {
    fn drop(&mut self) {
        // SAFETY: created by nlopt_create and destroyed once.
        unsafe { (self.api.destroy)(self.raw) }
    }
}

fn parse<T: std::str::FromStr>(key: &str, value: &str) -> Result<T, SolveError> {
    value.parse().map_err(|_| {
        SolveError::InvalidOption(format!("nlopt option `{key}`: bad value `{value}`"))
    })
}

/// The option keys `set_option` accepts (`max_iter` is `max_eval`).
pub const OPTION_NAMES: &[&str] = &[
    "algorithm",
    "local_algorithm",
    "ftol_rel",
    "ftol_abs",
    "xtol_rel",
    "max_eval",
    "max_iter",
    "max_time",
    "constraint_tol",
    "feasibility_tol",
];

impl Solver for Nlopt {
    fn name(&self) -> &'static str {
        "nlopt"
    }

    fn option_names(&self) -> Option<&'static [&'static str]> {
        Some(OPTION_NAMES)
    }

    fn set_option(&mut self, key: &str, value: &str) -> Result<(), SolveError> {
        let positive = |v: f64| {
            if v >= 0.0 && v.is_finite() {
                Ok(v)
            } else {
                Err(SolveError::InvalidOption(format!(
                    "nlopt option `{key}` must be >= 0"
                )))
            }
        };
        match key {
            "algorithm" | "local_algorithm" => {
                let ok = match key {
                    "algorithm" => ["slsqp", "auglag", "mma", "ccsaq"].contains(&value),
                    _ => ["lbfgs", "slsqp", "mma", "ccsaq", "tnewton"].contains(&value),
                };
                if !ok {
                    return Err(SolveError::InvalidOption(format!(
                        "nlopt {key} `{value}` is not one of slsqp, auglag, mma, ccsaq \
                         (local: lbfgs, slsqp, mma, ccsaq, tnewton)"
                    )));
                }
                if key == "algorithm" {
                    self.algorithm = value.into();
                } else {
                    self.local_algorithm = value.into();
                }
            }
            "ftol_rel" => self.ftol_rel = positive(parse(key, value)?)?,
            "ftol_abs" => self.ftol_abs = positive(parse(key, value)?)?,
            "xtol_rel" => self.xtol_rel = positive(parse(key, value)?)?,
            "max_eval" | "max_iter" => self.max_eval = parse(key, value)?,
            "max_time" => self.max_time = positive(parse(key, value)?)?,
            "constraint_tol" => self.constraint_tol = positive(parse(key, value)?)?,
            "feasibility_tol" => self.feasibility_tol = positive(parse(key, value)?)?,
            _ => {
                return Err(SolveError::InvalidOption(format!(
                    "unknown nlopt option `{key}` (known: {})",
                    OPTION_NAMES.join(", ")
                )));
            }
        }
        Ok(())
    }

    fn solve(
        &mut self,
        nlp: &mut dyn Nlp,
        callback: Option<&mut IterationCallback<'_>>,
    ) -> Result<Solution, SolveError> {
        let api = ffi::api()?;
        let start = Instant::now();
        let shape = ProblemShape::read(nlp)?;
        let n = shape.n;
        if u32::try_from(n).is_err() {
            return Err(SolveError::InvalidProblem(
                "too many variables for NLopt".into(),
            ));
        }
        let rows = RowMap::new(&shape);
        if !rows.equalities.is_empty() && matches!(self.algorithm.as_str(), "mma" | "ccsaq") {
            return Err(SolveError::InvalidProblem(format!(
                "nlopt algorithm {} takes no equality constraints ({} here): use slsqp or auglag",
                self.algorithm,
                rows.equalities.len()
            )));
        }
        let opt = self.create(api, &self.algorithm, n)?;
        if self.algorithm == "auglag" {
            let local = self.create(api, &self.local_algorithm, n)?;
            // SAFETY: both live; NLopt copies the local optimiser.
            unsafe { (api.set_local_optimizer)(opt.raw, local.raw) };
        }
        let lower: Vec<f64> = shape.x_l.clone();
        let upper: Vec<f64> = shape.x_u.clone();
        let mut x: Vec<f64> = (0..n)
            .map(|j| shape.x0[j].clamp(lower[j], upper[j]))
            .collect();

        let mut data = CallbackData::new(nlp, &shape, rows, callback, opt.raw);
        let data_ptr = (&mut data as *mut CallbackData).cast();
        let eq_tol = vec![self.constraint_tol; data.rows.equalities.len()];
        let ineq_tol = vec![self.constraint_tol; data.rows.inequalities.len()];
        // SAFETY: arrays have the lengths NLopt is told; `data` outlives `optimize`.
        let code = unsafe {
            (api.set_lower_bounds)(opt.raw, lower.as_ptr());
            (api.set_upper_bounds)(opt.raw, upper.as_ptr());
            (api.set_maxeval)(opt.raw, self.max_eval);
            if self.max_time > 0.0 {
                (api.set_maxtime)(opt.raw, self.max_time);
            }
            (api.set_min_objective)(opt.raw, callbacks::objective, data_ptr);
            let added = [
                (!eq_tol.is_empty()).then(|| {
                    let m = eq_tol.len() as u32;
                    (api.add_equality_mconstraint)(
                        opt.raw,
                        m,
                        callbacks::equalities,
                        data_ptr,
                        eq_tol.as_ptr(),
                    )
                }),
                (!ineq_tol.is_empty()).then(|| {
                    let m = ineq_tol.len() as u32;
                    (api.add_inequality_mconstraint)(
                        opt.raw,
                        m,
                        callbacks::inequalities,
                        data_ptr,
                        ineq_tol.as_ptr(),
                    )
                }),
            ];
            if added.iter().flatten().any(|&r| r < 0) {
                return Err(SolveError::InvalidProblem(format!(
                    "nlopt algorithm {} does not accept these constraints",
                    self.algorithm
                )));
            }
            let mut f = f64::NAN;
            let code = (api.optimize)(opt.raw, x.as_mut_ptr(), &mut f);
            data.final_objective = f;
            code
        };
        // SAFETY: a live optimiser.
        let evaluations = unsafe { (api.get_numevals)(opt.raw) }.max(0) as usize;
        if let Some(message) = data.panic_message.take() {
            return Err(SolveError::InvalidProblem(format!(
                "the problem's evaluation panicked: {message}"
            )));
        }
        if code == ffi::INVALID_ARGS {
            return Err(SolveError::InvalidProblem(format!(
                "NLopt rejected the problem or settings (algorithm {})",
                self.algorithm
            )));
        }
        let (objective, g, eval_error) = data.final_point(&x);
        let violation = shape.violation(&x, &g);
        let feasible = violation <= self.feasibility_tol;
        let status = match code {
            _ if eval_error => Status::EvaluationError,
            _ if data.nonfinite_iterate && !feasible => Status::LocallyInfeasible,
            _ if data.nonfinite_iterate => Status::NumericalError,
            ffi::FORCED_STOP if data.evaluation_failed => Status::EvaluationError,
            ffi::FORCED_STOP => Status::UserStop,
            ffi::MAXEVAL_REACHED => Status::MaxIterations,
            ffi::MAXTIME_REACHED => Status::TimeLimit,
            _ if !feasible => Status::LocallyInfeasible,
            ffi::SUCCESS | ffi::STOPVAL_REACHED | ffi::FTOL_REACHED | ffi::XTOL_REACHED => {
                Status::Optimal
            }
            // Roundoff stopped progress: the point may or may not be optimal.
            ffi::ROUNDOFF_LIMITED => Status::NumericalError,
            ffi::FAILURE => Status::NumericalError,
            _ => Status::NumericalError,
        };
        let (lambda, z_l, z_u) = match data.final_derivatives(&x) {
            Some((grad, jac)) if !eval_error => {
                least_squares_multipliers(&shape, &x, &g, &grad, &jac, ACTIVE_TOL)
            }
            _ => (
                vec![f64::NAN; shape.m],
                vec![f64::NAN; n],
                vec![f64::NAN; n],
            ),
        };
        Ok(Solution {
            status,
            x,
            objective,
            g,
            lambda,
            z_l,
            z_u,
            iterations: evaluations,
            solve_time: start.elapsed(),
            eval_time: data.eval_time,
            constraint_violation: violation,
            linear_algebra: None,
        })
    }
}
