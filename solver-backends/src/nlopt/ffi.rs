//! The small C API of NLopt (`nlopt.h`, 2.7 on Debian 12), loaded from `libnlopt.so` at
//! run time, like Ipopt, so builds and users without NLopt are unaffected.

use std::ffi::{c_char, c_int, c_uint, c_void};
use std::sync::OnceLock;

use crate::backend::open_library;
use crate::solution::SolveError;

/// Opaque `nlopt_opt` handle.
pub type Opt = *mut c_void;
/// `nlopt_algorithm` (a C enum).
pub type Algorithm = c_int;
/// `nlopt_result` (a C enum): positive is success, negative failure.
pub type ResultCode = c_int;

/// `f(n, x, grad or NULL, data)`.
pub type Func = unsafe extern "C" fn(c_uint, *const f64, *mut f64, *mut c_void) -> f64;
/// `c(m, result, n, x, grad (m x n, row-major) or NULL, data)`.
pub type MFunc = unsafe extern "C" fn(c_uint, *mut f64, c_uint, *const f64, *mut f64, *mut c_void);

pub const SUCCESS: ResultCode = 1;
pub const STOPVAL_REACHED: ResultCode = 2;
pub const FTOL_REACHED: ResultCode = 3;
pub const XTOL_REACHED: ResultCode = 4;
pub const MAXEVAL_REACHED: ResultCode = 5;
pub const MAXTIME_REACHED: ResultCode = 6;
pub const FAILURE: ResultCode = -1;
pub const INVALID_ARGS: ResultCode = -2;
pub const ROUNDOFF_LIMITED: ResultCode = -4;
pub const FORCED_STOP: ResultCode = -5;

/// The entry points used by the backend; the library stays loaded for the process.
pub struct Api {
    _library: libloading::Library,
    pub algorithm_from_string: unsafe extern "C" fn(*const c_char) -> Algorithm,
    pub create: unsafe extern "C" fn(Algorithm, c_uint) -> Opt,
    pub destroy: unsafe extern "C" fn(Opt),
    pub optimize: unsafe extern "C" fn(Opt, *mut f64, *mut f64) -> ResultCode,
    pub set_min_objective: unsafe extern "C" fn(Opt, Func, *mut c_void) -> ResultCode,
    pub set_lower_bounds: unsafe extern "C" fn(Opt, *const f64) -> ResultCode,
    pub set_upper_bounds: unsafe extern "C" fn(Opt, *const f64) -> ResultCode,
    pub add_inequality_mconstraint:
        unsafe extern "C" fn(Opt, c_uint, MFunc, *mut c_void, *const f64) -> ResultCode,
    pub add_equality_mconstraint:
        unsafe extern "C" fn(Opt, c_uint, MFunc, *mut c_void, *const f64) -> ResultCode,
    pub set_ftol_rel: unsafe extern "C" fn(Opt, f64) -> ResultCode,
    pub set_ftol_abs: unsafe extern "C" fn(Opt, f64) -> ResultCode,
    pub set_xtol_rel: unsafe extern "C" fn(Opt, f64) -> ResultCode,
    pub set_maxeval: unsafe extern "C" fn(Opt, c_int) -> ResultCode,
    pub set_maxtime: unsafe extern "C" fn(Opt, f64) -> ResultCode,
    pub set_local_optimizer: unsafe extern "C" fn(Opt, Opt) -> ResultCode,
    pub force_stop: unsafe extern "C" fn(Opt) -> ResultCode,
    pub get_numevals: unsafe extern "C" fn(Opt) -> c_int,
}

// SAFETY: plain function pointers into a library that is never unloaded; every NLopt
// object is used by one thread only.
unsafe impl Send for Api {}
unsafe impl Sync for Api {}

const LIBRARY_NAMES: &[&str] = &[
    "libnlopt.so.0",
    "libnlopt.so",
    "libnlopt.dylib",
    "nlopt.dll",
];

/// Loads NLopt once per process; later calls return the same result.
pub fn api() -> Result<&'static Api, SolveError> {
    static API: OnceLock<Result<Api, SolveError>> = OnceLock::new();
    API.get_or_init(load).as_ref().map_err(Clone::clone)
}

fn load() -> Result<Api, SolveError> {
    let library = open_library("NLopt", "BRACE_NLOPT_LIB", LIBRARY_NAMES, "libnlopt-dev")?;
    let missing = |e: libloading::Error| {
        SolveError::Unavailable(format!(
            "the loaded NLopt library lacks a symbol (NLopt >= 2.7 is needed): {e}"
        ))
    };
    macro_rules! symbol {
        ($name:literal) => {
            // SAFETY: the field types match the declarations in nlopt.h (NLopt 2.7).
            *unsafe { library.get(concat!($name, "\0").as_bytes()) }.map_err(missing)?
        };
    }
    Ok(Api {
        algorithm_from_string: symbol!("nlopt_algorithm_from_string"),
        create: symbol!("nlopt_create"),
        destroy: symbol!("nlopt_destroy"),
        optimize: symbol!("nlopt_optimize"),
        set_min_objective: symbol!("nlopt_set_min_objective"),
        set_lower_bounds: symbol!("nlopt_set_lower_bounds"),
        set_upper_bounds: symbol!("nlopt_set_upper_bounds"),
        add_inequality_mconstraint: symbol!("nlopt_add_inequality_mconstraint"),
        add_equality_mconstraint: symbol!("nlopt_add_equality_mconstraint"),
        set_ftol_rel: symbol!("nlopt_set_ftol_rel"),
        set_ftol_abs: symbol!("nlopt_set_ftol_abs"),
        set_xtol_rel: symbol!("nlopt_set_xtol_rel"),
        set_maxeval: symbol!("nlopt_set_maxeval"),
        set_maxtime: symbol!("nlopt_set_maxtime"),
        set_local_optimizer: symbol!("nlopt_set_local_optimizer"),
        force_stop: symbol!("nlopt_force_stop"),
        get_numevals: symbol!("nlopt_get_numevals"),
        _library: library,
    })
}
