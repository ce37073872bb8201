//! `ipopt`: the system Ipopt (Debian `coinor-libipopt-dev`, Ipopt 3.11 with MUMPS) through
//! its C interface.
//!
//! The library is loaded at run time (see [`ffi`]): a build never links it, and a user who
//! never asks for Ipopt never needs it. Without it, [`Solver::solve`] returns
//! [`SolveError::Unavailable`] naming the package.
//!
//! Options are passed through to Ipopt unchanged (`set_option("tol", "1e-9")`). Ipopt's own
//! output is off (`print_level 0`, banner suppressed) unless `print_level` is set.

mod callbacks;
mod ffi;

use std::ffi::CString;
use std::sync::Mutex;
use std::time::Instant;

use crate::backend::{ProblemShape, finite_infinity};
use crate::nlp::Nlp;
use crate::solution::{IterationCallback, Solution, SolveError, Status};
use crate::solver::Solver;
use callbacks::CallbackData;

/// Ipopt's value for "no bound" (its `nlp_upper_bound_inf` default is 1e19).
const IPOPT_INFINITY: f64 = 2e19;

/// Ipopt options whose type is Integer; any other numeric value is passed as a Number and
/// any non-numeric one as a String (Ipopt itself rejects a wrong name or type).
const INTEGER_OPTIONS: &[&str] = &[
    "print_level",
    "file_print_level",
    "print_frequency_iter",
    "max_iter",
    "acceptable_iter",
    "max_soc",
    "max_resto_iter",
    "max_refinement_steps",
    "min_refinement_steps",
    "limited_memory_max_history",
    "limited_memory_max_skipping",
    "watchdog_shortened_iter_trigger",
    "watchdog_trial_iter_max",
    "accept_after_max_steps",
    "max_filter_resets",
    "filter_reset_trigger",
    "soc_method",
    "num_linear_variables",
    "mumps_permuting_scaling",
    "mumps_pivot_order",
    "mumps_scaling",
    "max_hessian_perturbation_trials",
    "derivative_test_first_index",
    "mumps_mem_percent",
    "quality_function_max_section_steps",
    "adaptive_mu_kkt_norm_type",
];

/// Ipopt 3.11 with MUMPS is not reentrant: one solve at a time per process.
static SOLVE_LOCK: Mutex<()> = Mutex::new(());

/// The Ipopt backend; holds the options to pass to every solve.
#[derive(Debug, Clone, Default)]
pub struct Ipopt {
    options: Vec<(String, String)>,
}

impl Ipopt {
    pub fn new() -> Self {
        Self::default()
    }

    /// `true` when the Ipopt library can be loaded on this machine.
    pub fn is_available() -> bool {
        ffi::api().is_ok()
    }

    /// The reason Ipopt cannot be used here, if it cannot.
    pub fn unavailable_reason() -> Option<String> {
        ffi::api().err().map(|e| e.to_string())
    }

    fn option(&self, key: &str) -> Option<&str> {
        self.options
            .iter()
            .rev()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }
}

impl Solver for Ipopt {
    fn name(&self) -> &'static str {
        "ipopt"
    }

    fn set_option(&mut self, key: &str, value: &str) -> Result<(), SolveError> {
        if key.is_empty() || key.contains(char::is_whitespace) || value.is_empty() {
            return Err(SolveError::InvalidOption(format!(
                "ipopt option `{key}={value}`"
            )));
        }
        if INTEGER_OPTIONS.contains(&key) && value.parse::<i32>().is_err() {
            return Err(SolveError::InvalidOption(format!(
                "ipopt option `{key}` takes an integer, not `{value}`"
            )));
        }
        self.options.push((key.to_string(), value.to_string()));
        Ok(())
    }

    fn solve(
        &mut self,
        nlp: &mut dyn Nlp,
        callback: Option<&mut IterationCallback<'_>>,
    ) -> Result<Solution, SolveError> {
        let api = ffi::api()?;
        // Ipopt 3.11 with MUMPS is not reentrant; the solve time starts once we hold the lock.
        let _guard = SOLVE_LOCK
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        let start = Instant::now();
        let shape = ProblemShape::read(nlp)?;
        let (n, m) = (shape.n, shape.m);
        let too_big = |what: &str| SolveError::InvalidProblem(format!("too many {what} for Ipopt"));
        let n_i = i32::try_from(n).map_err(|_| too_big("variables"))?;
        let m_i = i32::try_from(m).map_err(|_| too_big("constraints"))?;
        let nnz_jac = i32::try_from(shape.jac_structure.len()).map_err(|_| too_big("entries"))?;
        let nnz_hess = i32::try_from(shape.hess_structure.len()).map_err(|_| too_big("entries"))?;
        let big = |v: &[f64]| {
            v.iter()
                .map(|&b| finite_infinity(b, IPOPT_INFINITY))
                .collect()
        };
        let (mut x_l, mut x_u): (Vec<f64>, Vec<f64>) = (big(&shape.x_l), big(&shape.x_u));
        let (mut g_l, mut g_u): (Vec<f64>, Vec<f64>) = (big(&shape.g_l), big(&shape.g_u));

        let mut x = shape.x0.clone();
        let mut g = vec![0.0; m];
        let mut objective = f64::NAN;
        let (mut lambda, mut z_l, mut z_u) = (vec![0.0; m], vec![0.0; n], vec![0.0; n]);
        let warm = nlp.initial_multipliers(&mut lambda, &mut z_l, &mut z_u);

        // SAFETY: the arrays have the lengths Ipopt is told; CreateIpoptProblem copies them.
        let problem = unsafe {
            (api.create)(
                n_i,
                x_l.as_mut_ptr(),
                x_u.as_mut_ptr(),
                m_i,
                g_l.as_mut_ptr(),
                g_u.as_mut_ptr(),
                nnz_jac,
                nnz_hess,
                0,
                callbacks::eval_f,
                callbacks::eval_g,
                callbacks::eval_grad_f,
                callbacks::eval_jac_g,
                callbacks::eval_h,
            )
        };
        if problem.is_null() {
            return Err(SolveError::InvalidProblem(
                "Ipopt refused the problem".into(),
            ));
        }
        let problem = ProblemHandle { api, raw: problem };
        self.apply_options(&problem, warm)?;
        // SAFETY: `problem` is live; the callback has the C signature Ipopt expects.
        unsafe { (api.set_intermediate_callback)(problem.raw, callbacks::intermediate) };

        let mut data = CallbackData::new(nlp, &shape, callback);
        // SAFETY: every array has length n or m as declared at creation; `data` outlives
        // the call and is only reached through the user-data pointer during it.
        let code = unsafe {
            (api.solve)(
                problem.raw,
                x.as_mut_ptr(),
                g.as_mut_ptr(),
                &mut objective,
                lambda.as_mut_ptr(),
                z_l.as_mut_ptr(),
                z_u.as_mut_ptr(),
                (&mut data as *mut CallbackData).cast(),
            )
        };
        drop(problem);
        let status = map_status(code, &data)?;
        let iterations = data.iterations;
        let eval_time = data.eval_time;
        let constraint_violation = shape.violation(&x, &g);
        Ok(Solution {
            status,
            x,
            objective,
            g,
            lambda,
            z_l,
            z_u,
            iterations,
            solve_time: start.elapsed(),
            eval_time,
            constraint_violation,
            linear_algebra: None,
        })
    }
}

impl Ipopt {
    fn apply_options(&self, problem: &ProblemHandle, warm: bool) -> Result<(), SolveError> {
        let quiet = self.option("print_level").is_none();
        if quiet {
            problem.add("print_level", "0")?;
        }
        if quiet
            || self
                .option("print_level")
                .and_then(|v| v.parse::<i32>().ok())
                == Some(0)
        {
            problem.add("sb", "yes")?;
        }
        if warm && self.option("warm_start_init_point").is_none() {
            problem.add("warm_start_init_point", "yes")?;
        }
        for (key, value) in &self.options {
            problem.add(key, value)?;
        }
        Ok(())
    }
}

/// Frees the Ipopt problem on every path out of `solve`.
struct ProblemHandle {
    api: &'static ffi::Api,
    raw: ffi::Problem,
}

impl ProblemHandle {
    /// Sets one option with the C function of its type (see [`INTEGER_OPTIONS`]).
    fn add(&self, key: &str, value: &str) -> Result<(), SolveError> {
        let bad = || SolveError::InvalidOption(format!("ipopt rejected `{key}={value}`"));
        let c_key = CString::new(key).map_err(|_| bad())?;
        // Ipopt 3.11 takes `char*`: the CStrings live until the call returns.
        let key_ptr = c_key.as_ptr().cast_mut();
        // SAFETY: `raw` is a live problem; the strings are NUL-terminated and outlive the call.
        let accepted = unsafe {
            if INTEGER_OPTIONS.contains(&key) {
                let v: i32 = value.parse().map_err(|_| bad())?;
                (self.api.add_int_option)(self.raw, key_ptr, v)
            } else if let Ok(v) = value.parse::<f64>() {
                (self.api.add_num_option)(self.raw, key_ptr, v)
            } else {
                let c_value = CString::new(value).map_err(|_| bad())?;
                (self.api.add_str_option)(self.raw, key_ptr, c_value.as_ptr().cast_mut())
            }
        };
        if accepted != 0 { Ok(()) } else { Err(bad()) }
    }
}

impl Drop for ProblemHandle {
    fn drop(&mut self) {
        // SAFETY: created by CreateIpoptProblem and freed exactly once.
        unsafe { (self.api.free)(self.raw) }
    }
}

/// Ipopt's `ApplicationReturnStatus` as our [`Status`]; codes that mean the problem could
/// not be solved at all become errors.
fn map_status(code: i32, data: &CallbackData) -> Result<Status, SolveError> {
    Ok(match code {
        0 | 6 => Status::Optimal,
        1 => Status::Acceptable,
        2 => Status::LocallyInfeasible,
        4 => Status::Unbounded,
        5 if data.stopped_by_error => Status::EvaluationError,
        5 => Status::UserStop,
        -1 => Status::MaxIterations,
        -4 => Status::TimeLimit,
        -13 => Status::EvaluationError,
        // 3: search direction too small (a stall); -2: restoration failed; -3: step
        // computation.
        3 => Status::Stalled,
        -2 | -3 => Status::NumericalError,
        -10 => {
            return Err(SolveError::InvalidProblem(
                "not enough degrees of freedom (more equality constraints than free variables)"
                    .into(),
            ));
        }
        -11 => {
            return Err(SolveError::InvalidProblem(
                "Ipopt: invalid problem definition".into(),
            ));
        }
        -12 => {
            return Err(SolveError::InvalidOption(
                "Ipopt rejected an option value".into(),
            ));
        }
        _ if data.panic_message.is_some() => {
            return Err(SolveError::InvalidProblem(format!(
                "the problem's evaluation panicked: {}",
                data.panic_message.as_deref().unwrap_or("")
            )));
        }
        _ => Status::NumericalError,
    })
}
