//! The C interface of Ipopt 3.11 (`IpStdCInterface.h`), loaded from `libipopt.so` at run
//! time so that builds and users without Ipopt are unaffected until they ask for it.

use std::ffi::{c_char, c_int, c_void};
use std::sync::OnceLock;

use crate::backend::open_library;
use crate::solution::SolveError;

pub type Number = f64;
pub type Index = c_int;
pub type Bool = c_int;
pub type UserData = *mut c_void;
/// Opaque `IpoptProblem` handle.
pub type Problem = *mut c_void;

pub type EvalF = unsafe extern "C" fn(Index, *mut Number, Bool, *mut Number, UserData) -> Bool;
pub type EvalGradF = unsafe extern "C" fn(Index, *mut Number, Bool, *mut Number, UserData) -> Bool;
pub type EvalG =
    unsafe extern "C" fn(Index, *mut Number, Bool, Index, *mut Number, UserData) -> Bool;
pub type EvalJacG = unsafe extern "C" fn(
    Index,
    *mut Number,
    Bool,
    Index,
    Index,
    *mut Index,
    *mut Index,
    *mut Number,
    UserData,
) -> Bool;
pub type EvalH = unsafe extern "C" fn(
    Index,
    *mut Number,
    Bool,
    Number,
    Index,
    *mut Number,
    Bool,
    Index,
    *mut Index,
    *mut Index,
    *mut Number,
    UserData,
) -> Bool;
/// `(alg_mod, iter_count, obj_value, inf_pr, inf_du, mu, d_norm, regularization_size,
/// alpha_du, alpha_pr, ls_trials, user_data)`.
pub type Intermediate = unsafe extern "C" fn(
    Index,
    Index,
    Number,
    Number,
    Number,
    Number,
    Number,
    Number,
    Number,
    Number,
    Index,
    UserData,
) -> Bool;

type CreateFn = unsafe extern "C" fn(
    Index,
    *mut Number,
    *mut Number,
    Index,
    *mut Number,
    *mut Number,
    Index,
    Index,
    Index,
    EvalF,
    EvalG,
    EvalGradF,
    EvalJacG,
    EvalH,
) -> Problem;
type FreeFn = unsafe extern "C" fn(Problem);
type StrOptionFn = unsafe extern "C" fn(Problem, *mut c_char, *mut c_char) -> Bool;
type NumOptionFn = unsafe extern "C" fn(Problem, *mut c_char, Number) -> Bool;
type IntOptionFn = unsafe extern "C" fn(Problem, *mut c_char, c_int) -> Bool;
type SetIntermediateFn = unsafe extern "C" fn(Problem, Intermediate) -> Bool;
type SolveFn = unsafe extern "C" fn(
    Problem,
    *mut Number,
    *mut Number,
    *mut Number,
    *mut Number,
    *mut Number,
    *mut Number,
    UserData,
) -> c_int;

/// The entry points used by the backend; the library stays loaded for the process.
pub struct Api {
    _library: libloading::Library,
    pub create: CreateFn,
    pub free: FreeFn,
    pub add_str_option: StrOptionFn,
    pub add_num_option: NumOptionFn,
    pub add_int_option: IntOptionFn,
    pub set_intermediate_callback: SetIntermediateFn,
    pub solve: SolveFn,
}

// SAFETY: the struct holds plain function pointers into a library that is never unloaded;
// calls are serialised by the backend (Ipopt with MUMPS is not reentrant).
unsafe impl Send for Api {}
unsafe impl Sync for Api {}

/// Library names tried in order (Debian ships `libipopt.so.1` in `coinor-libipopt1v5`,
/// the unversioned link in `coinor-libipopt-dev`).
const LIBRARY_NAMES: &[&str] = &[
    "libipopt.so.1",
    "libipopt.so",
    "libipopt.so.3",
    "libipopt.dylib",
    "libipopt-3.dll",
];

/// Loads Ipopt once per process; later calls return the same result.
pub fn api() -> Result<&'static Api, SolveError> {
    static API: OnceLock<Result<Api, SolveError>> = OnceLock::new();
    API.get_or_init(load).as_ref().map_err(Clone::clone)
}

fn load() -> Result<Api, SolveError> {
    let library = open_library(
        "Ipopt",
        "BRACE_IPOPT_LIB",
        LIBRARY_NAMES,
        "coinor-libipopt-dev",
    )?;
    let missing = |e: libloading::Error| {
        SolveError::Unavailable(format!(
            "the loaded Ipopt library lacks a C-interface symbol: {e}"
        ))
    };
    // SAFETY: the symbol types match IpStdCInterface.h of Ipopt 3.11 (and later 3.x, whose
    // option functions take const char*, which is ABI-compatible).
    unsafe {
        Ok(Api {
            create: *library
                .get::<CreateFn>(b"CreateIpoptProblem\0")
                .map_err(missing)?,
            free: *library
                .get::<FreeFn>(b"FreeIpoptProblem\0")
                .map_err(missing)?,
            add_str_option: *library
                .get::<StrOptionFn>(b"AddIpoptStrOption\0")
                .map_err(missing)?,
            add_num_option: *library
                .get::<NumOptionFn>(b"AddIpoptNumOption\0")
                .map_err(missing)?,
            add_int_option: *library
                .get::<IntOptionFn>(b"AddIpoptIntOption\0")
                .map_err(missing)?,
            set_intermediate_callback: *library
                .get::<SetIntermediateFn>(b"SetIntermediateCallback\0")
                .map_err(missing)?,
            solve: *library.get::<SolveFn>(b"IpoptSolve\0").map_err(missing)?,
            _library: library,
        })
    }
}
