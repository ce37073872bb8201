//! Compiled evaluation: flat instruction tapes over a work array, run by an interpreter
//! or, once translated in the background, as machine code (`tape/native.rs`).
//!
//! [`Tape`] evaluates a set of graph nodes with no allocation; [`CompiledFunction`] holds
//! the value, Jacobian and Hessian-of-Lagrangian tapes of a function with their sparsity
//! patterns. NaN or Inf in results is found with [`first_non_finite`].
//!
//! ```
//! use brace_dsl::eval::CompiledFunction;
//! use brace_dsl::graph::Function;
//! use brace_dsl::scalar::Scalar;
//! let f = Function::trace("f", &[("x", 2)], |a| vec![a[0][0] * a[0][1].exp()]).unwrap();
//! let c = CompiledFunction::new(f).unwrap();
//! let mut work = vec![0.0; c.work_len()];
//! let mut jac = vec![0.0; c.jacobian_pattern().nnz()];
//! c.jacobian(&[2.0, 0.0], &mut jac, &mut work);
//! assert_eq!(jac, vec![1.0, 2.0]);
//! ```

mod compiled;
mod parallel;
mod tape;

pub use compiled::CompiledFunction;
pub use parallel::BatchError;
pub use tape::{
    CompileError, NATIVE_MAX_INSTRUCTIONS, NATIVE_MIN_INSTRUCTIONS, Tape, native_enabled,
};

/// The index of the first NaN or infinite value, if any: one pass, no allocation.
pub fn first_non_finite(values: &[f64]) -> Option<usize> {
    values.iter().position(|v| !v.is_finite())
}
