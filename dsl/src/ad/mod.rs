//! Sparse automatic differentiation of expression graphs: Jacobian and Hessian patterns and values.
//!
//! [`differentiate`] builds the Jacobian and the lower triangle of the Hessian of the
//! Lagrangian as new nodes of the function's graph (reverse accumulation for first
//! derivatives, forward-over-reverse for second), with sparsity patterns computed
//! symbolically once; [`crate::eval`] compiles them to tapes. [`numeric`] holds plain
//! forward and reverse mode on the graph, the reference for checks. No finite differences.
//!
//! Costs, for `m` outputs and `n` inputs: the Jacobian takes `min(m, n)` sweeps (reverse
//! per output when `m <= n`, else forward per input), each limited to the cone it
//! touches, so its tape is roughly `min(m, n)` times the function's size for dense
//! Jacobians and much less for sparse ones. The Hessian takes `n` forward sweeps over the
//! gradient graph, each skipping the nodes only upper-triangle entries need. Hash-consing
//! shares every partial derivative (`cos x`, `1/b`, ...) between sweeps.
//!
//! ```
//! use brace_dsl::ad::differentiate;
//! use brace_dsl::graph::Function;
//! use brace_dsl::scalar::Scalar;
//! let mut f = Function::trace("f", &[("x", 2)], |x| vec![x[0][0] * x[0][1].sin()]).unwrap();
//! let d = differentiate(&mut f);
//! assert_eq!(d.jacobian.nnz(), 2);
//! // d2/dx0^2 = 0 is structurally absent; (1,0) and (1,1) remain.
//! assert_eq!(d.hessian.entries().collect::<Vec<_>>(), vec![(1, 0), (1, 1)]);
//! ```

mod derivatives;
pub mod numeric;
mod sparsity;
pub mod symbolic;

pub use derivatives::{SparseDerivatives, differentiate};
pub use sparsity::SparsityPattern;
