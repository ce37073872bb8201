//! The scalar expression graph: a hash-consed DAG of operations.
//!
//! - [`Graph`] stores nodes (ids are `u32`, arguments before users), merges identical
//!   subexpressions, folds constants and applies cheap simplifications (`x*0`, `x*1`,
//!   `x+0`, `x-x`, `x/1`, `--x`, ...).
//! - [`op`] is the one operation table: value and partial derivatives side by side.
//! - [`trace`] runs code generic over [`crate::scalar::Scalar`] on [`Sym`] handles and
//!   records the graph; [`Function`] maps named input vectors to an output vector.
//!
//! ```
//! use brace_dsl::graph::Graph;
//! let mut g = Graph::new();
//! let x = g.input();
//! let y = g.input();
//! let a = g.mul(x, y);
//! let b = g.mul(y, x); // commutative: the same node
//! assert_eq!(a, b);
//! let zero = g.sub(a, b); // x*y - y*x simplifies to the constant 0
//! assert_eq!(g.constant_value(zero), Some(0.0));
//! ```

mod build;
mod function;
mod intern;
mod matrix;
pub mod op;
mod trace;

pub use build::{Graph, Node, NodeId, SMOOTH_NORM_EPS};
pub use function::{Function, FunctionError, InputVector};
pub use matrix::NodeMatrix;
pub use op::Op;
pub use trace::{Sym, is_tracing, trace, with_active_graph};
