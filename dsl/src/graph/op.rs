//! The one operation table: every operation's value and its partial derivatives, side by
//! side (in the manner of CasADi). Numeric evaluation, numeric partials and symbolic
//! partials (new graph nodes) are three views of the same table, kept in the same order.
//!
//! Derivative conventions at points where the function is not differentiable:
//! - `abs` at 0: derivative 0 (the subgradient of least norm), via `sign(0) = 0`.
//! - `sqrt` at 0: derivative `0.5 / sqrt(0) = +Inf`. This is the honest limit; an infinite
//!   derivative is reported by the caller's NaN/Inf check rather than silently replaced by a
//!   finite number. Constraints that need a norm at zero use [`super::Graph::smooth_norm`].
//! - `pow(a, b)` with a variable exponent: the exponent partial is `a^b ln a`, NaN for
//!   `a <= 0` (reported, not hidden).
//! - `asin`, `acos` at +-1: derivative `+-1 / sqrt(0) = +-Inf`, as for `sqrt` at 0.
//! - `atan2(0, 0)`: both partials `0 / 0 = NaN` (the angle is undefined there).

use super::{Graph, NodeId};

/// An operation of the graph. Leaves carry their payload; operations with a numeric
/// parameter (integer or constant power) carry it too, so that hash-consing sees it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Op {
    /// A constant, stored as its IEEE bits so the node can be hashed.
    Const(u64),
    /// An input of the graph, numbered in creation order.
    Input(u32),
    Add,
    Sub,
    Mul,
    Div,
    Neg,
    /// `a^n` for an integer `n` (specialised: `n = 2` is one multiplication).
    PowI(i32),
    /// `a^c` for a constant real `c` (IEEE bits).
    PowC(u64),
    /// `a^b` with a variable exponent.
    Pow,
    Sin,
    Cos,
    Tan,
    Asin,
    Acos,
    Atan,
    /// `atan2(a, b)`: the angle of the point `(b, a)`, as `f64::atan2` (`a` is y).
    Atan2,
    /// The hyperbolic functions are operations of their own (not sums of `exp`): libm's
    /// are accurate near 0, where `(e^x - e^-x) / 2` cancels, and finite where `e^x`
    /// overflows.
    Sinh,
    Cosh,
    Tanh,
    Exp,
    Log,
    Sqrt,
    Abs,
    /// `sign(a)` in {-1, 0, 1}; the derivative of `abs`. Its own derivative is 0.
    Sign,
}

/// How many graph arguments an operation takes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Arity {
    Leaf,
    Unary,
    Binary,
}

impl Op {
    pub fn constant(value: f64) -> Op {
        Op::Const(value.to_bits())
    }

    pub fn arity(self) -> Arity {
        use Op::*;
        match self {
            Const(_) | Input(_) => Arity::Leaf,
            Add | Sub | Mul | Div | Pow | Atan2 => Arity::Binary,
            Neg | PowI(_) | PowC(_) | Sin | Cos | Tan | Asin | Acos | Atan | Sinh | Cosh | Tanh
            | Exp | Log | Sqrt | Abs | Sign => Arity::Unary,
        }
    }

    /// `a op b` commutes, so arguments are stored in canonical (sorted) order.
    pub fn is_commutative(self) -> bool {
        matches!(self, Op::Add | Op::Mul)
    }

    /// The value of the operation. Leaves are not evaluated here (`Input` has no value
    /// of its own); for unary operations `b` is ignored.
    #[inline(always)]
    pub fn eval(self, a: f64, b: f64) -> f64 {
        use Op::*;
        match self {
            Const(bits) => f64::from_bits(bits),
            Input(_) => f64::NAN,
            Add => a + b,
            Sub => a - b,
            Mul => a * b,
            Div => a / b,
            Neg => -a,
            PowI(2) => a * a,
            PowI(n) => a.powi(n),
            PowC(c) => a.powf(f64::from_bits(c)),
            Pow => a.powf(b),
            Sin => a.sin(),
            Cos => a.cos(),
            Tan => a.tan(),
            Asin => a.asin(),
            Acos => a.acos(),
            Atan => a.atan(),
            Atan2 => a.atan2(b),
            Sinh => a.sinh(),
            Cosh => a.cosh(),
            Tanh => a.tanh(),
            Exp => a.exp(),
            Log => a.ln(),
            Sqrt => a.sqrt(),
            Abs => a.abs(),
            Sign => sign(a),
        }
    }

    /// Numeric partial derivatives `(dy/da, dy/db)` at arguments `a`, `b` with value `y`.
    pub fn partials(self, a: f64, b: f64, y: f64) -> (f64, f64) {
        use Op::*;
        match self {
            Const(_) | Input(_) => (0.0, 0.0),
            Add => (1.0, 1.0),
            Sub => (1.0, -1.0),
            Mul => (b, a),
            Div => (1.0 / b, -y / b),
            Neg => (-1.0, 0.0),
            PowI(n) => (f64::from(n) * a.powi(n - 1), 0.0),
            PowC(c) => {
                let c = f64::from_bits(c);
                (c * a.powf(c - 1.0), 0.0)
            }
            Pow => (b * a.powf(b - 1.0), y * a.ln()),
            Sin => (a.cos(), 0.0),
            Cos => (-a.sin(), 0.0),
            Tan => (1.0 + y * y, 0.0),
            Asin => (1.0 / (1.0 - a * a).sqrt(), 0.0),
            Acos => (-(1.0 / (1.0 - a * a).sqrt()), 0.0),
            Atan => (1.0 / (1.0 + a * a), 0.0),
            Atan2 => {
                let r2 = a * a + b * b;
                (b / r2, -(a / r2))
            }
            Sinh => (a.cosh(), 0.0),
            Cosh => (a.sinh(), 0.0),
            Tanh => (1.0 - y * y, 0.0),
            Exp => (y, 0.0),
            Log => (1.0 / a, 0.0),
            Sqrt => (0.5 / y, 0.0),
            Abs => (sign(a), 0.0),
            Sign => (0.0, 0.0),
        }
    }

    /// Symbolic partial derivative of node `y = op(a, b)` with respect to `a`
    /// (`wrt_b == false`) or `b`, built as nodes of `g`. Mirrors [`Op::partials`] line by
    /// line; only the requested partial is built, so no unused nodes are created.
    pub fn partial_symbolic(
        self,
        g: &mut Graph,
        wrt_b: bool,
        a: NodeId,
        b: NodeId,
        y: NodeId,
    ) -> NodeId {
        use Op::*;
        let one = g.one();
        match (self, wrt_b) {
            (Const(_) | Input(_) | Sign, _) => g.zero(),
            (Add, _) => one,
            (Sub, false) => one,
            (Sub, true) => g.constant(-1.0),
            (Mul, false) => b,
            (Mul, true) => a,
            (Div, false) => g.div(one, b),
            (Div, true) => {
                let y_over_b = g.div(y, b);
                g.neg(y_over_b)
            }
            (Neg, false) => g.constant(-1.0),
            (PowI(n), false) => {
                let p = g.powi(a, n - 1);
                let n = g.constant(f64::from(n));
                g.mul(n, p)
            }
            (PowC(c), false) => {
                let c = f64::from_bits(c);
                let p = g.powc(a, c - 1.0);
                let c = g.constant(c);
                g.mul(c, p)
            }
            (Pow, false) => {
                let b_minus_1 = g.sub(b, one);
                let p = g.pow(a, b_minus_1);
                g.mul(b, p)
            }
            (Pow, true) => {
                let ln_a = g.log(a);
                g.mul(y, ln_a)
            }
            (Sin, false) => g.cos(a),
            (Cos, false) => {
                let s = g.sin(a);
                g.neg(s)
            }
            (Tan, false) => {
                let y2 = g.powi(y, 2);
                g.add(one, y2)
            }
            (Asin, false) => inverse_sqrt_one_minus_square(g, a),
            (Acos, false) => {
                let d = inverse_sqrt_one_minus_square(g, a);
                g.neg(d)
            }
            (Atan, false) => {
                let a2 = g.powi(a, 2);
                let den = g.add(one, a2);
                g.div(one, den)
            }
            (Atan2, false) => {
                let r2 = squared_radius(g, a, b);
                g.div(b, r2)
            }
            (Atan2, true) => {
                let r2 = squared_radius(g, a, b);
                let q = g.div(a, r2);
                g.neg(q)
            }
            (Sinh, false) => g.cosh(a),
            (Cosh, false) => g.sinh(a),
            (Tanh, false) => {
                let y2 = g.powi(y, 2);
                g.sub(one, y2)
            }
            (Exp, false) => y,
            (Log, false) => g.div(one, a),
            (Sqrt, false) => {
                let half = g.constant(0.5);
                g.div(half, y)
            }
            (Abs, false) => g.sign(a),
            // Unary operations have no second argument.
            (
                Neg | PowI(_) | PowC(_) | Sin | Cos | Tan | Asin | Acos | Atan | Sinh | Cosh | Tanh
                | Exp | Log | Sqrt | Abs,
                true,
            ) => g.zero(),
        }
    }
}

/// `1 / sqrt(1 - a^2)`, the derivative of `asin` (and minus that of `acos`).
fn inverse_sqrt_one_minus_square(g: &mut Graph, a: NodeId) -> NodeId {
    let one = g.one();
    let a2 = g.powi(a, 2);
    let d = g.sub(one, a2);
    let s = g.sqrt(d);
    g.div(one, s)
}

/// `a^2 + b^2`, the denominator of both partials of `atan2(a, b)`.
fn squared_radius(g: &mut Graph, a: NodeId, b: NodeId) -> NodeId {
    let a2 = g.powi(a, 2);
    let b2 = g.powi(b, 2);
    g.add(a2, b2)
}

/// `sign(a)`: -1, 0 or 1 (NaN stays NaN).
#[inline(always)]
pub fn sign(a: f64) -> f64 {
    if a > 0.0 {
        1.0
    } else if a < 0.0 {
        -1.0
    } else if a == 0.0 {
        0.0
    } else {
        f64::NAN
    }
}
