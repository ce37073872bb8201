//! Tracing generic code into a graph: [`Sym`] is a `Copy` handle into the thread-local
//! active graph and implements [`Scalar`], so code written over `Scalar` (rigid-body
//! algorithms, model functions) records its expression graph when run on `Sym`.
//!
//! Rules (programmer errors, not user input, so they panic with a message saying what
//! went wrong):
//! - a `Sym` is only valid inside the [`trace`] call that created it, on its thread; using
//!   it after the trace ended, inside another (nested) trace or on another thread (e.g.
//!   in a rayon closure) panics with a message;
//! - nested traces are independent: `trace` inside `trace` records a fresh graph, and the
//!   outer trace resumes when the inner one returns (a stack of active graphs).

use std::cell::RefCell;
use std::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};
use std::sync::atomic::{AtomicU32, Ordering};

use super::{Graph, NodeId};
use crate::scalar::Scalar;

/// A traced scalar: a node of the active graph, tagged with the trace it belongs to.
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
pub struct Sym {
    node: NodeId,
    trace: u32,
}

struct ActiveTrace {
    id: u32,
    graph: Graph,
}

thread_local! {
    static ACTIVE: RefCell<Vec<ActiveTrace>> = const { RefCell::new(Vec::new()) };
}

/// Trace ids are unique across threads, so a handle moved to another thread is caught too.
static NEXT_TRACE_ID: AtomicU32 = AtomicU32::new(1);

/// Pops the trace when `trace` returns or unwinds.
struct PopOnDrop;

impl Drop for PopOnDrop {
    fn drop(&mut self) {
        ACTIVE.with(|stack| {
            stack.borrow_mut().pop();
        });
    }
}

/// Runs `body` with a fresh active graph and returns the graph it recorded with the
/// body's result. Convert result handles with [`Sym::node`] before the trace ends.
///
/// ```
/// use brace_dsl::graph::{trace, Sym};
/// use brace_dsl::scalar::Scalar;
/// let (graph, (x, y)) = trace(|| {
///     let x = Sym::input();
///     let y = (x * x + 1.0).sin();
///     (x.node(), y.node())
/// });
/// let values = graph.eval_all(&[2.0]);
/// assert_eq!(values[y.index()], 5.0_f64.sin());
/// # let _ = x;
/// ```
pub fn trace<R>(body: impl FnOnce() -> R) -> (Graph, R) {
    let id = NEXT_TRACE_ID.fetch_add(1, Ordering::Relaxed);
    ACTIVE.with(|stack| {
        stack.borrow_mut().push(ActiveTrace {
            id,
            graph: Graph::new(),
        })
    });
    let guard = PopOnDrop;
    let result = body();
    let graph = ACTIVE.with(|stack| {
        let mut stack = stack.borrow_mut();
        let top = stack
            .last_mut()
            .expect("trace stack is never empty inside trace");
        std::mem::take(&mut top.graph)
    });
    drop(guard);
    (graph, result)
}

/// Whether a trace is active on this thread.
pub fn is_tracing() -> bool {
    ACTIVE.with(|stack| !stack.borrow().is_empty())
}

/// Runs `f` on the active trace's graph, for code that builds nodes directly inside a
/// trace (derivative sweeps); wrap the nodes it returns with [`Sym::from_node`] after it.
///
/// # Panics
/// With no active trace, or if `f` itself uses a [`Sym`] (the graph is borrowed).
pub fn with_active_graph<R>(f: impl FnOnce(&mut Graph) -> R) -> R {
    with_active(|g, _| f(g))
}

/// Runs `f` on the innermost active graph, returning its trace id too.
fn with_active<R>(f: impl FnOnce(&mut Graph, u32) -> R) -> R {
    ACTIVE.with(|stack| {
        let mut stack = stack.borrow_mut();
        let top = stack.last_mut().expect(
            "a traced scalar (Sym) was used with no active trace: call it inside graph::trace",
        );
        f(&mut top.graph, top.id)
    })
}

impl Sym {
    /// A new input of the active graph.
    pub fn input() -> Sym {
        with_active(|g, trace| Sym {
            node: g.input(),
            trace,
        })
    }

    /// `n` new inputs of the active graph.
    pub fn inputs(n: usize) -> Vec<Sym> {
        (0..n).map(|_| Sym::input()).collect()
    }

    /// A constant of the active graph.
    pub fn constant(value: f64) -> Sym {
        with_active(|g, trace| Sym {
            node: g.constant(value),
            trace,
        })
    }

    /// The handle of node `node` of the active graph (for code that mixes direct graph
    /// building with tracing).
    pub fn from_node(node: NodeId) -> Sym {
        with_active(|g, trace| {
            assert!(
                node.index() < g.len(),
                "node {node:?} is not in the active graph"
            );
            Sym { node, trace }
        })
    }

    /// The graph node this handle refers to.
    pub fn node(self) -> NodeId {
        self.node
    }

    fn check(self, active: u32) -> NodeId {
        assert!(
            self.trace == active,
            "a traced scalar (Sym) from another trace was used: handles are only valid inside \
             the graph::trace call that created them"
        );
        self.node
    }

    fn unary(self, f: impl FnOnce(&mut Graph, NodeId) -> NodeId) -> Sym {
        with_active(|g, trace| {
            let a = self.check(trace);
            Sym {
                node: f(g, a),
                trace,
            }
        })
    }

    fn binary(self, other: Sym, f: impl FnOnce(&mut Graph, NodeId, NodeId) -> NodeId) -> Sym {
        with_active(|g, trace| {
            let a = self.check(trace);
            let b = other.check(trace);
            Sym {
                node: f(g, a, b),
                trace,
            }
        })
    }

    fn with_constant(self, c: f64, f: impl FnOnce(&mut Graph, NodeId, NodeId) -> NodeId) -> Sym {
        with_active(|g, trace| {
            let a = self.check(trace);
            let c = g.constant(c);
            Sym {
                node: f(g, a, c),
                trace,
            }
        })
    }

    /// The smooth norm `sqrt(x'x + eps^2)` of traced values (see [`Graph::smooth_norm`]).
    pub fn smooth_norm(x: &[Sym], eps: f64) -> Sym {
        with_active(|g, trace| {
            let nodes: Vec<NodeId> = x.iter().map(|s| s.check(trace)).collect();
            Sym {
                node: g.smooth_norm(&nodes, eps),
                trace,
            }
        })
    }
}

impl std::fmt::Debug for Sym {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Sym(#{} of trace {})", self.node.0, self.trace)
    }
}

macro_rules! binary_ops {
    ($($trait:ident $method:ident $assign_trait:ident $assign:ident => $graph_fn:ident;)*) => {$(
        impl $trait for Sym {
            type Output = Sym;
            fn $method(self, rhs: Sym) -> Sym {
                self.binary(rhs, Graph::$graph_fn)
            }
        }
        impl $trait<f64> for Sym {
            type Output = Sym;
            fn $method(self, rhs: f64) -> Sym {
                self.with_constant(rhs, Graph::$graph_fn)
            }
        }
        impl $trait<Sym> for f64 {
            type Output = Sym;
            fn $method(self, rhs: Sym) -> Sym {
                Sym::constant(self).binary(rhs, Graph::$graph_fn)
            }
        }
        impl $assign_trait for Sym {
            fn $assign(&mut self, rhs: Sym) {
                *self = self.binary(rhs, Graph::$graph_fn);
            }
        }
        impl $assign_trait<f64> for Sym {
            fn $assign(&mut self, rhs: f64) {
                *self = self.with_constant(rhs, Graph::$graph_fn);
            }
        }
    )*};
}

binary_ops! {
    Add add AddAssign add_assign => add;
    Sub sub SubAssign sub_assign => sub;
    Mul mul MulAssign mul_assign => mul;
    Div div DivAssign div_assign => div;
}

impl Neg for Sym {
    type Output = Sym;
    fn neg(self) -> Sym {
        self.unary(Graph::neg)
    }
}

impl Scalar for Sym {
    fn from_f64(value: f64) -> Self {
        Sym::constant(value)
    }
    fn as_constant(&self) -> Option<f64> {
        with_active(|g, trace| g.constant_value(self.check(trace)))
    }
    fn sin(self) -> Self {
        self.unary(Graph::sin)
    }
    fn cos(self) -> Self {
        self.unary(Graph::cos)
    }
    fn tan(self) -> Self {
        self.unary(Graph::tan)
    }
    fn asin(self) -> Self {
        self.unary(Graph::asin)
    }
    fn acos(self) -> Self {
        self.unary(Graph::acos)
    }
    fn atan(self) -> Self {
        self.unary(Graph::atan)
    }
    fn atan2(self, x: Self) -> Self {
        self.binary(x, Graph::atan2)
    }
    fn sinh(self) -> Self {
        self.unary(Graph::sinh)
    }
    fn cosh(self) -> Self {
        self.unary(Graph::cosh)
    }
    fn tanh(self) -> Self {
        self.unary(Graph::tanh)
    }
    fn exp(self) -> Self {
        self.unary(Graph::exp)
    }
    fn ln(self) -> Self {
        self.unary(Graph::log)
    }
    fn sqrt(self) -> Self {
        self.unary(Graph::sqrt)
    }
    fn abs(self) -> Self {
        self.unary(Graph::abs)
    }
    fn powf(self, exponent: Self) -> Self {
        self.binary(exponent, Graph::pow)
    }
    fn powi(self, exponent: i32) -> Self {
        self.unary(|g, a| g.powi(a, exponent))
    }
}
