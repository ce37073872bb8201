//! The graph store: hash-consing, constant folding and cheap algebraic simplification.
//!
//! Invariants (relied on by AD and compilation):
//! - a node's arguments have smaller ids than the node, so id order is a topological order;
//! - two nodes with the same operation and arguments are the same node (commutative
//!   operations store their arguments sorted by id);
//! - no operation node has only constant arguments (it is folded to a constant), so every
//!   non-constant node depends on at least one input.
//!
//! Simplifications are the algebraic identities `x*0 = 0`, `0/x = 0`, `x-x = 0`, `x*1 = x`,
//! `x+0 = x`, `x/1 = x`, `--x = x`, `x*x = x^2`, `(-a) b = -(a b)`, `c1 (c2 x) = (c1 c2) x`,
//! `x + (-y) = x - y`, ... As in other symbolic tools they hold for finite `x` only: a
//! structural zero stays zero even where `x` would evaluate to NaN or Inf (which is what
//! makes sparsity patterns structural). Constant folding itself follows IEEE arithmetic
//! (`log(-1)` folds to a NaN constant, reported at evaluation).

use std::hash::Hasher;

use super::intern::NodeTable;

use super::op::{Arity, Op};

/// A node of a [`Graph`]: an index into its node array.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct NodeId(pub u32);

impl NodeId {
    /// The placeholder argument of leaves and unary operations.
    pub const NONE: NodeId = NodeId(u32::MAX);

    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// One node: an operation and up to two arguments (unused ones are [`NodeId::NONE`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Node {
    pub op: Op,
    pub a: NodeId,
    pub b: NodeId,
}

/// A small multiplicative hasher (FxHash-style) for node keys: the keys are a few small
/// integers, so SipHash's protection against adversarial keys buys nothing here.
#[derive(Default)]
pub struct NodeHasher(u64);

impl Hasher for NodeHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &byte in bytes {
            self.write_u64(u64::from(byte));
        }
    }
    fn write_u8(&mut self, i: u8) {
        self.write_u64(u64::from(i));
    }
    fn write_u32(&mut self, i: u32) {
        self.write_u64(u64::from(i));
    }
    fn write_i32(&mut self, i: i32) {
        self.write_u64(i as u32 as u64);
    }
    fn write_usize(&mut self, i: usize) {
        self.write_u64(i as u64);
    }
    fn write_isize(&mut self, i: isize) {
        self.write_u64(i as u64);
    }
    #[inline]
    fn write_u64(&mut self, i: u64) {
        self.0 = (self.0.rotate_left(5) ^ i).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
}

/// Default smoothing of [`Graph::smooth_norm`]: `sqrt(x'x + eps^2)` over-estimates `|x|` by
/// at most `eps` (so a robust constraint `a + rho |c| <= b` stays conservative) and has
/// curvature at most `1/eps` at `x = 0`. 1e-6 (in the units of `x`, newtons for the SUF
/// rows) is far below any physically meaningful force while keeping the Hessian entries
/// bounded by 1e6.
pub const SMOOTH_NORM_EPS: f64 = 1e-6;

/// A hash-consed scalar expression DAG.
#[derive(Clone, Debug)]
pub struct Graph {
    nodes: Vec<Node>,
    lookup: NodeTable,
    n_inputs: u32,
}

impl Default for Graph {
    fn default() -> Self {
        Graph::new()
    }
}

impl Graph {
    /// An empty graph; constants 0 and 1 are nodes 0 and 1.
    pub fn new() -> Graph {
        let mut g = Graph {
            nodes: Vec::new(),
            lookup: NodeTable::default(),
            n_inputs: 0,
        };
        g.constant(0.0);
        g.constant(1.0);
        g
    }

    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    pub fn node(&self, id: NodeId) -> Node {
        self.nodes[id.index()]
    }

    pub fn nodes(&self) -> &[Node] {
        &self.nodes
    }

    /// Number of input nodes created so far.
    pub fn n_inputs(&self) -> usize {
        self.n_inputs as usize
    }

    pub fn zero(&self) -> NodeId {
        NodeId(0)
    }

    pub fn one(&self) -> NodeId {
        NodeId(1)
    }

    /// The value of a constant node, `None` for any other node.
    pub fn constant_value(&self, id: NodeId) -> Option<f64> {
        match self.nodes[id.index()].op {
            Op::Const(bits) => Some(f64::from_bits(bits)),
            _ => None,
        }
    }

    /// `Some(x)` when node `id` is `-x`.
    fn negated(&self, id: NodeId) -> Option<NodeId> {
        let node = self.nodes[id.index()];
        (node.op == Op::Neg).then_some(node.a)
    }

    fn is_const(&self, id: NodeId, value: f64) -> bool {
        self.constant_value(id) == Some(value)
    }

    /// Inserts `node` unless an identical node exists (hash-consing).
    fn intern(&mut self, node: Node) -> NodeId {
        self.lookup.find_or_insert(&mut self.nodes, node)
    }

    /// A constant node. `-0.0` is stored as `0.0` so that both are one node.
    pub fn constant(&mut self, value: f64) -> NodeId {
        let value = if value == 0.0 { 0.0 } else { value };
        self.intern(Node {
            op: Op::constant(value),
            a: NodeId::NONE,
            b: NodeId::NONE,
        })
    }

    /// A new input node (never merged with another input).
    pub fn input(&mut self) -> NodeId {
        let index = self.n_inputs;
        self.n_inputs += 1;
        self.intern(Node {
            op: Op::Input(index),
            a: NodeId::NONE,
            b: NodeId::NONE,
        })
    }

    /// Applies `op` to `a` (and `b` for binary operations), folding and simplifying.
    /// Leaves cannot be applied; use [`Graph::constant`] and [`Graph::input`].
    pub fn apply(&mut self, op: Op, a: NodeId, b: NodeId) -> NodeId {
        match op.arity() {
            Arity::Leaf => panic!("Graph::apply called with leaf operation {op:?}"),
            Arity::Unary => self.unary(op, a),
            Arity::Binary => self.binary(op, a, b),
        }
    }

    fn unary(&mut self, op: Op, a: NodeId) -> NodeId {
        if let Some(x) = self.constant_value(a) {
            return self.constant(op.eval(x, 0.0));
        }
        let arg = self.nodes[a.index()];
        match (op, arg.op) {
            (Op::Neg, Op::Neg) => return arg.a,
            (Op::Neg, Op::Sub) => return self.sub(arg.b, arg.a),
            (Op::Abs, Op::Abs | Op::Neg) => return self.abs(arg.a),
            (Op::Sign, Op::Sign) => return a,
            (Op::PowI(n), Op::Neg) => {
                // (-x)^n = x^n for even n, -(x^n) for odd n.
                let p = self.powi(arg.a, n);
                return if n % 2 == 0 { p } else { self.neg(p) };
            }
            (Op::PowI(0), _) => return self.one(),
            (Op::PowI(1), _) => return a,
            (Op::PowC(c), _) => {
                let c = f64::from_bits(c);
                if c == c.trunc() && c.abs() <= 64.0 {
                    return self.powi(a, c as i32);
                }
                if c == 0.5 {
                    return self.sqrt(a);
                }
            }
            _ => {}
        }
        self.intern(Node {
            op,
            a,
            b: NodeId::NONE,
        })
    }

    fn binary(&mut self, op: Op, a: NodeId, b: NodeId) -> NodeId {
        if let (Some(x), Some(y)) = (self.constant_value(a), self.constant_value(b)) {
            return self.constant(op.eval(x, y));
        }
        match op {
            Op::Add => {
                if self.is_const(a, 0.0) {
                    return b;
                }
                if self.is_const(b, 0.0) {
                    return a;
                }
                if self.nodes[b.index()].op == Op::Neg {
                    let nb = self.nodes[b.index()].a;
                    return self.sub(a, nb);
                }
                if self.nodes[a.index()].op == Op::Neg {
                    let na = self.nodes[a.index()].a;
                    return self.sub(b, na);
                }
            }
            Op::Sub => {
                if a == b {
                    return self.zero();
                }
                if self.is_const(b, 0.0) {
                    return a;
                }
                if self.is_const(a, 0.0) {
                    return self.neg(b);
                }
                if self.nodes[b.index()].op == Op::Neg {
                    let nb = self.nodes[b.index()].a;
                    return self.add(a, nb);
                }
                if let Some(inner) = self.negated(a) {
                    // -a - b = -(a + b)
                    let sum = self.add(inner, b);
                    return self.neg(sum);
                }
            }
            Op::Mul => {
                if self.is_const(a, 0.0) || self.is_const(b, 0.0) {
                    return self.zero();
                }
                if self.is_const(a, 1.0) {
                    return b;
                }
                if self.is_const(b, 1.0) {
                    return a;
                }
                if self.is_const(a, -1.0) {
                    return self.neg(b);
                }
                if self.is_const(b, -1.0) {
                    return self.neg(a);
                }
                if a == b {
                    return self.powi(a, 2);
                }
                // Signs move outward, where sums absorb them: (-a) b = -(a b).
                if let Some(inner) = self.negated(a) {
                    let p = self.mul(inner, b);
                    return self.neg(p);
                }
                if let Some(inner) = self.negated(b) {
                    let p = self.mul(a, inner);
                    return self.neg(p);
                }
                for (c, x) in [(a, b), (b, a)] {
                    let Some(c) = self.constant_value(c) else {
                        continue;
                    };
                    if c < 0.0 {
                        let positive = self.constant(-c);
                        let p = self.mul(positive, x);
                        return self.neg(p);
                    }
                    // Constant factors gather: c1 (c2 x) = (c1 c2) x.
                    let inner = self.nodes[x.index()];
                    if inner.op == Op::Mul {
                        for (c2, y) in [(inner.a, inner.b), (inner.b, inner.a)] {
                            if let Some(c2) = self.constant_value(c2) {
                                let product = self.constant(c * c2);
                                return self.mul(product, y);
                            }
                        }
                    }
                }
            }
            Op::Div => {
                if self.is_const(b, 1.0) {
                    return a;
                }
                if self.is_const(b, -1.0) {
                    return self.neg(a);
                }
                if self.is_const(a, 0.0) {
                    return self.zero();
                }
                if let Some(inner) = self.negated(a) {
                    let q = self.div(inner, b);
                    return self.neg(q);
                }
                if let Some(inner) = self.negated(b) {
                    let q = self.div(a, inner);
                    return self.neg(q);
                }
            }
            Op::Pow => {
                if let Some(c) = self.constant_value(b) {
                    return self.powc(a, c);
                }
            }
            _ => {}
        }
        let (a, b) = if op.is_commutative() && b < a {
            (b, a)
        } else {
            (a, b)
        };
        self.intern(Node { op, a, b })
    }

    pub fn add(&mut self, a: NodeId, b: NodeId) -> NodeId {
        self.binary(Op::Add, a, b)
    }
    pub fn sub(&mut self, a: NodeId, b: NodeId) -> NodeId {
        self.binary(Op::Sub, a, b)
    }
    /// `a * b`; `x * 0` simplifies to 0 even where `x` would be NaN or infinite (the usual
    /// algebraic convention of symbolic tools: a structural zero stays zero).
    pub fn mul(&mut self, a: NodeId, b: NodeId) -> NodeId {
        self.binary(Op::Mul, a, b)
    }
    pub fn div(&mut self, a: NodeId, b: NodeId) -> NodeId {
        self.binary(Op::Div, a, b)
    }
    pub fn neg(&mut self, a: NodeId) -> NodeId {
        self.unary(Op::Neg, a)
    }
    pub fn powi(&mut self, a: NodeId, n: i32) -> NodeId {
        self.unary(Op::PowI(n), a)
    }
    pub fn powc(&mut self, a: NodeId, c: f64) -> NodeId {
        self.unary(Op::PowC(c.to_bits()), a)
    }
    /// `a^b`; a constant `b` becomes a constant (or integer) power.
    pub fn pow(&mut self, a: NodeId, b: NodeId) -> NodeId {
        self.binary(Op::Pow, a, b)
    }
    pub fn sin(&mut self, a: NodeId) -> NodeId {
        self.unary(Op::Sin, a)
    }
    pub fn cos(&mut self, a: NodeId) -> NodeId {
        self.unary(Op::Cos, a)
    }
    pub fn tan(&mut self, a: NodeId) -> NodeId {
        self.unary(Op::Tan, a)
    }
    pub fn asin(&mut self, a: NodeId) -> NodeId {
        self.unary(Op::Asin, a)
    }
    pub fn acos(&mut self, a: NodeId) -> NodeId {
        self.unary(Op::Acos, a)
    }
    pub fn atan(&mut self, a: NodeId) -> NodeId {
        self.unary(Op::Atan, a)
    }
    /// `atan2(y, x)`, as `f64::atan2`.
    pub fn atan2(&mut self, y: NodeId, x: NodeId) -> NodeId {
        self.binary(Op::Atan2, y, x)
    }
    pub fn sinh(&mut self, a: NodeId) -> NodeId {
        self.unary(Op::Sinh, a)
    }
    pub fn cosh(&mut self, a: NodeId) -> NodeId {
        self.unary(Op::Cosh, a)
    }
    pub fn tanh(&mut self, a: NodeId) -> NodeId {
        self.unary(Op::Tanh, a)
    }
    pub fn exp(&mut self, a: NodeId) -> NodeId {
        self.unary(Op::Exp, a)
    }
    pub fn log(&mut self, a: NodeId) -> NodeId {
        self.unary(Op::Log, a)
    }
    pub fn sqrt(&mut self, a: NodeId) -> NodeId {
        self.unary(Op::Sqrt, a)
    }
    pub fn abs(&mut self, a: NodeId) -> NodeId {
        self.unary(Op::Abs, a)
    }
    pub fn sign(&mut self, a: NodeId) -> NodeId {
        self.unary(Op::Sign, a)
    }

    /// The sum of `terms` (0 when empty).
    pub fn sum(&mut self, terms: &[NodeId]) -> NodeId {
        terms.iter().fold(self.zero(), |acc, &t| self.add(acc, t))
    }

    /// `x' y`.
    pub fn dot(&mut self, x: &[NodeId], y: &[NodeId]) -> NodeId {
        assert_eq!(
            x.len(),
            y.len(),
            "dot product of vectors of different lengths"
        );
        let mut acc = self.zero();
        for (&xi, &yi) in x.iter().zip(y) {
            let p = self.mul(xi, yi);
            acc = self.add(acc, p);
        }
        acc
    }

    /// The smooth norm `sqrt(x'x + eps^2)`: differentiable everywhere (also at `x = 0`,
    /// where `|x|` is not), an over-estimate of `|x|` by at most `eps`. See
    /// [`SMOOTH_NORM_EPS`] for the default choice of `eps`.
    pub fn smooth_norm(&mut self, x: &[NodeId], eps: f64) -> NodeId {
        let mut acc = self.constant(eps * eps);
        for &xi in x {
            let sq = self.powi(xi, 2);
            acc = self.add(acc, sq);
        }
        self.sqrt(acc)
    }

    /// Values of all nodes at the given input values (`inputs[i]` for `Input(i)`): the
    /// node-by-node interpreter, used by numeric AD and as a baseline for compiled tapes.
    pub fn eval_all(&self, inputs: &[f64]) -> Vec<f64> {
        let mut values = vec![0.0; self.nodes.len()];
        self.eval_all_into(inputs, &mut values);
        values
    }

    /// [`Graph::eval_all`] into a caller-provided buffer of at least `len()` values.
    pub fn eval_all_into(&self, inputs: &[f64], values: &mut [f64]) {
        assert!(
            inputs.len() >= self.n_inputs(),
            "too few input values for the graph"
        );
        assert!(
            values.len() >= self.nodes.len(),
            "value buffer shorter than the graph"
        );
        for (i, node) in self.nodes.iter().enumerate() {
            values[i] = match node.op {
                Op::Input(k) => inputs[k as usize],
                Op::Const(bits) => f64::from_bits(bits),
                op => match op.arity() {
                    Arity::Unary => op.eval(values[node.a.index()], 0.0),
                    _ => op.eval(values[node.a.index()], values[node.b.index()]),
                },
            };
        }
    }

    /// Marks every node that some node of `roots` depends on (including the roots).
    pub fn cone(&self, roots: &[NodeId]) -> Vec<bool> {
        let mut needed = vec![false; self.nodes.len()];
        for &r in roots {
            needed[r.index()] = true;
        }
        for i in (0..self.nodes.len()).rev() {
            if needed[i] {
                let node = self.nodes[i];
                for arg in [node.a, node.b] {
                    if arg != NodeId::NONE {
                        needed[arg.index()] = true;
                    }
                }
            }
        }
        needed
    }
}
