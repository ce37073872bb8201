//! The checked model: what later stages (expression graph, transcription, robust
//! counterpart) consume. Names are resolved to ids, every expression carries its shape and
//! span, constants are folded, loops are unrolled.

use std::fmt;

pub use super::sets::SetDef;
use crate::diagnostics::Span;
use crate::robot::{BaseKind, RobotSummary, UrdfSource};
use crate::scalar::Scalar;
pub use crate::scalar::linalg::MAX_SOLVE_SIZE;
pub use crate::syntax::ast::{BinOp, RelOp};

/// The shape of a value: `real` is 1 x 1, `vec[n]` is n x 1 (a column), `mat[r, c]` is r x c.
/// A `vec[1]` and a `mat[1, 1]` are the same as `real`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Shape {
    pub rows: usize,
    pub cols: usize,
}

impl Shape {
    pub const SCALAR: Shape = Shape { rows: 1, cols: 1 };

    pub fn vec(n: usize) -> Shape {
        Shape { rows: n, cols: 1 }
    }

    pub fn mat(rows: usize, cols: usize) -> Shape {
        Shape { rows, cols }
    }

    pub fn len(self) -> usize {
        self.rows * self.cols
    }

    pub fn is_empty(self) -> bool {
        self.len() == 0
    }

    pub fn is_scalar(self) -> bool {
        self.rows == 1 && self.cols == 1
    }

    /// A column vector (a scalar counts as `vec[1]`).
    pub fn is_vec(self) -> bool {
        self.cols == 1
    }

    pub fn transposed(self) -> Shape {
        Shape {
            rows: self.cols,
            cols: self.rows,
        }
    }
}

impl fmt::Display for Shape {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (self.rows, self.cols) {
            (1, 1) => f.write_str("real"),
            (n, 1) => write!(f, "vec[{n}]"),
            (r, c) => write!(f, "mat[{r}, {c}]"),
        }
    }
}

/// A shape and its entries in row-major order: a constant (`f64`), or a traced value
/// (`Sym`) while lowering, so that folding and lowering share one definition of every
/// operation (`ops.rs`).
#[derive(Debug, Clone, PartialEq)]
pub struct Value<S = f64> {
    pub shape: Shape,
    pub data: Vec<S>,
}

impl<S: Copy> Value<S> {
    pub fn scalar(x: S) -> Value<S> {
        Value {
            shape: Shape::SCALAR,
            data: vec![x],
        }
    }

    pub fn filled(shape: Shape, x: S) -> Value<S> {
        Value {
            shape,
            data: vec![x; shape.len()],
        }
    }

    pub fn get(&self, r: usize, c: usize) -> S {
        self.data[r * self.shape.cols + c]
    }

    pub fn as_scalar(&self) -> Option<S> {
        self.shape.is_scalar().then(|| self.data[0])
    }

    /// The same entries with the shape broadcast to `shape` (a scalar fills it).
    pub fn broadcast(&self, shape: Shape) -> Option<Value<S>> {
        if self.shape == shape {
            Some(self.clone())
        } else if self.shape.is_scalar() {
            Some(Value::filled(shape, self.data[0]))
        } else {
            None
        }
    }

    /// `f` applied to every entry.
    pub fn map<T>(&self, f: impl Fn(S) -> T) -> Value<T> {
        Value {
            shape: self.shape,
            data: self.data.iter().map(|&x| f(x)).collect(),
        }
    }
}

impl fmt::Display for Value {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let num = |x: f64| {
            if x == f64::INFINITY {
                "inf".to_string()
            } else if x == f64::NEG_INFINITY {
                "-inf".to_string()
            } else {
                format!("{x}")
            }
        };
        if self.shape.is_scalar() {
            return f.write_str(&num(self.data[0]));
        }
        f.write_str("[")?;
        for r in 0..self.shape.rows {
            if r > 0 {
                f.write_str(if self.shape.cols == 1 { ", " } else { "; " })?;
            }
            for c in 0..self.shape.cols {
                if c > 0 {
                    f.write_str(", ")?;
                }
                f.write_str(&num(self.get(r, c)))?;
            }
        }
        f.write_str("]")
    }
}

/// What an expression depends on, as bit flags; computed bottom-up while checking.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
pub struct Uses(pub u16);

impl Uses {
    pub const NONE: Uses = Uses(0);
    pub const STATE: Uses = Uses(1);
    pub const CONTROL: Uses = Uses(2);
    pub const VAR: Uses = Uses(4);
    pub const TIME: Uses = Uses(8);
    pub const DER: Uses = Uses(16);
    pub const DISTURBANCE: Uses = Uses(32);
    pub const AGGREGATE: Uses = Uses(64);
    /// A function parameter: the value is known only at a call.
    pub const LOCAL: Uses = Uses(128);
    /// A robot function: numerics come from the rigid-body module, never folded here.
    pub const ROBOT: Uses = Uses(256);
    /// A node control (`control u: real at nodes`): it exists at every mesh point, unlike
    /// [`Uses::CONTROL`] (piecewise constant, none at the last point).
    pub const NODE_CONTROL: Uses = Uses(512);

    pub fn has(self, other: Uses) -> bool {
        self.0 & other.0 != 0
    }

    /// Depends on nothing that varies: can be folded to a constant.
    pub fn is_constant(self) -> bool {
        self.0 == 0
    }

    /// Varies along the trajectory (states, controls, time or derivatives).
    pub fn is_time_varying(self) -> bool {
        self.has(Uses(
            Uses::STATE.0 | Uses::CONTROL.0 | Uses::NODE_CONTROL.0 | Uses::TIME.0 | Uses::DER.0,
        ))
    }
}

impl std::ops::BitOr for Uses {
    type Output = Uses;
    fn bitor(self, rhs: Uses) -> Uses {
        Uses(self.0 | rhs.0)
    }
}

impl std::ops::BitOrAssign for Uses {
    fn bitor_assign(&mut self, rhs: Uses) {
        self.0 |= rhs.0;
    }
}

impl std::ops::BitAnd for Uses {
    type Output = Uses;
    fn bitand(self, rhs: Uses) -> Uses {
        Uses(self.0 & rhs.0)
    }
}

impl std::ops::Not for Uses {
    type Output = Uses;
    fn not(self) -> Uses {
        Uses(!self.0)
    }
}

impl Uses {
    /// States, controls and time: what an objective aggregate consumes.
    pub const TIME_VARYING: Uses =
        Uses(Uses::STATE.0 | Uses::CONTROL.0 | Uses::NODE_CONTROL.0 | Uses::TIME.0);
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct StateId(pub usize);
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ControlId(pub usize);
/// A control at the mesh points ([`Model::node_controls`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct NodeControlId(pub usize);
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct VarId(pub usize);
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct LetId(pub usize);
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct FnId(pub usize);
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct RobotId(pub usize);

/// Element-wise functions of one argument. With [`Builtin`] this is the one table of the
/// functions an expression may call: the checker accepts their names and nothing else,
/// and folding and lowering run the same definitions (`ops.rs`), so whatever checks can
/// be transcribed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Unary {
    Sin,
    Cos,
    Tan,
    Asin,
    Acos,
    Atan,
    Sinh,
    Cosh,
    Tanh,
    Exp,
    Log,
    Sqrt,
    Abs,
}

impl Unary {
    pub fn name(self) -> &'static str {
        match self {
            Unary::Sin => "sin",
            Unary::Cos => "cos",
            Unary::Tan => "tan",
            Unary::Asin => "asin",
            Unary::Acos => "acos",
            Unary::Atan => "atan",
            Unary::Sinh => "sinh",
            Unary::Cosh => "cosh",
            Unary::Tanh => "tanh",
            Unary::Exp => "exp",
            Unary::Log => "log",
            Unary::Sqrt => "sqrt",
            Unary::Abs => "abs",
        }
    }

    /// The function on any scalar: `f64` when folding, `Sym` when lowering.
    pub fn apply<S: Scalar>(self, x: S) -> S {
        match self {
            Unary::Sin => x.sin(),
            Unary::Cos => x.cos(),
            Unary::Tan => x.tan(),
            Unary::Asin => x.asin(),
            Unary::Acos => x.acos(),
            Unary::Atan => x.atan(),
            Unary::Sinh => x.sinh(),
            Unary::Cosh => x.cosh(),
            Unary::Tanh => x.tanh(),
            Unary::Exp => x.exp(),
            Unary::Log => x.ln(),
            Unary::Sqrt => x.sqrt(),
            Unary::Abs => x.abs(),
        }
    }

    pub const ALL: [Unary; 13] = [
        Unary::Sin,
        Unary::Cos,
        Unary::Tan,
        Unary::Asin,
        Unary::Acos,
        Unary::Atan,
        Unary::Sinh,
        Unary::Cosh,
        Unary::Tanh,
        Unary::Exp,
        Unary::Log,
        Unary::Sqrt,
        Unary::Abs,
    ];
}

/// Built-in functions other than the element-wise ones; shape rules and values in `ops.rs`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Builtin {
    /// Element-wise `atan2(y, x)`.
    Atan2,
    /// `dot(a, b)`: the sum of the element-wise product (same shapes).
    Dot,
    /// `norm(a)`: the Euclidean (Frobenius) norm.
    Norm,
    /// `cross(a, b)` of two `vec[3]`.
    Cross,
    /// `sum(a)`: the sum of the entries.
    Sum,
    /// `diag(v)`: the square matrix with `v` on its diagonal.
    Diag,
    /// `solve(A, B)`: `A^-1 B` for a square `A` of at most [`MAX_SOLVE_SIZE`] rows.
    Solve,
    /// `inv(A)`: `A^-1` for a square `A` of at most [`MAX_SOLVE_SIZE`] rows.
    Inv,
}

impl Builtin {
    pub const ALL: [Builtin; 8] = [
        Builtin::Atan2,
        Builtin::Dot,
        Builtin::Norm,
        Builtin::Cross,
        Builtin::Sum,
        Builtin::Diag,
        Builtin::Solve,
        Builtin::Inv,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Builtin::Atan2 => "atan2",
            Builtin::Dot => "dot",
            Builtin::Norm => "norm",
            Builtin::Cross => "cross",
            Builtin::Sum => "sum",
            Builtin::Diag => "diag",
            Builtin::Solve => "solve",
            Builtin::Inv => "inv",
        }
    }

    /// The number of arguments.
    pub fn arity(self) -> usize {
        match self {
            Builtin::Atan2 | Builtin::Dot | Builtin::Cross | Builtin::Solve => 2,
            Builtin::Norm | Builtin::Sum | Builtin::Diag | Builtin::Inv => 1,
        }
    }
}

/// The names of every function an expression may call: [`Unary`] and [`Builtin`].
pub fn function_names() -> impl Iterator<Item = &'static str> {
    Unary::ALL
        .iter()
        .map(|f| f.name())
        .chain(Builtin::ALL.iter().map(|f| f.name()))
}

/// A function of a robot model: numerics come from the rigid-body module.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RobotFn {
    /// `dq/dt` from `(q, v)`: the MRP rates of a floating base, v elsewhere; vec[nq].
    Qdot,
    /// `M(q)`: mat[nv, nv].
    MassMatrix,
    /// `h(q, v)`: Coriolis, centrifugal and gravity terms, vec[nv].
    Bias,
    /// `g(q)`: gravity terms, vec[nv].
    Gravity,
    /// `M(q) a + h(q, v)`: vec[nv].
    InverseDynamics,
    /// The world position of a frame's origin, vec[3].
    Position,
    /// The world orientation of a frame, mat[3, 3].
    Rotation,
    /// The linear velocity Jacobian of a frame's origin in world axes, mat[3, nv].
    Jacobian,
    /// The angular velocity Jacobian of a frame in world axes, mat[3, nv].
    AngularJacobian,
    /// The actuation selection matrix S (tau enters as S' tau), mat[nu, nv].
    Selection,
}

/// Sums over time, allowed only in the objective.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Aggregate {
    /// `sum(e)`: sum of e over the intervals k = 0..N-1, no step size (eq. 6, 31).
    MeshSum,
    /// `integral(e)`: the integrator's quadrature of e over the horizon.
    Integral,
    /// `final(e)`: e at the last mesh point.
    Final,
}

#[derive(Debug, Clone, PartialEq)]
pub enum ExprKind {
    Const(Value),
    State(StateId),
    Control(ControlId),
    /// A control at the mesh points.
    NodeControl(NodeControlId),
    Var(VarId),
    /// A problem-level `let`, shared by every use.
    Let(LetId),
    /// The time t at the current mesh point.
    Time,
    /// `der(x)`: the time derivative of a whole state; `der(x[i])` is an index of it.
    Der(StateId),
    /// The disturbance of the enclosing robust block.
    Disturbance,
    /// A parameter of the enclosing function (index into its parameters).
    Param(usize),
    /// A `let` of the enclosing function (index into its lets).
    FnLet(usize),
    Neg(Box<Expr>),
    Binary(BinOp, Box<Expr>, Box<Expr>),
    Transpose(Box<Expr>),
    /// Rows `rows.0..rows.1` and columns `cols.0..cols.1` of the base; the result has the
    /// shape of the selected block (a single entry is a scalar).
    Slice {
        base: Box<Expr>,
        rows: (usize, usize),
        cols: (usize, usize),
    },
    /// Vertical stacking (`[a, b, c]`): scalars and vectors into a vector, matrices with
    /// equal column counts into a taller matrix. Row-major data simply concatenates.
    Concat(Vec<Expr>),
    /// A matrix literal of scalars, row-major.
    Matrix {
        rows: usize,
        cols: usize,
        entries: Vec<Expr>,
    },
    Unary(Unary, Box<Expr>),
    Builtin(Builtin, Vec<Expr>),
    /// A call of a user function; the id indexes [`Model::functions`].
    Call(FnId, Vec<Expr>),
    Robot {
        robot: RobotId,
        func: RobotFn,
        args: Vec<Expr>,
        /// The frame named by the call, for kinematic functions.
        frame: Option<String>,
    },
    Aggregate(Aggregate, Box<Expr>),
}

#[derive(Debug, Clone, PartialEq)]
pub struct Expr {
    pub kind: ExprKind,
    pub shape: Shape,
    pub uses: Uses,
    pub span: Span,
}

impl Expr {
    pub fn constant(value: Value, span: Span) -> Expr {
        Expr {
            shape: value.shape,
            kind: ExprKind::Const(value),
            uses: Uses::NONE,
            span,
        }
    }

    pub fn as_const(&self) -> Option<&Value> {
        match &self.kind {
            ExprKind::Const(v) => Some(v),
            _ => None,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Integrator {
    Euler,
    BackwardEuler,
    Trapezoidal,
    HermiteSimpson,
}

impl Integrator {
    pub fn name(self) -> &'static str {
        match self {
            Integrator::Euler => "euler",
            Integrator::BackwardEuler => "backward_euler",
            Integrator::Trapezoidal => "trapezoidal",
            Integrator::HermiteSimpson => "hermite_simpson",
        }
    }

    pub const ALL: [Integrator; 4] = [
        Integrator::Euler,
        Integrator::BackwardEuler,
        Integrator::Trapezoidal,
        Integrator::HermiteSimpson,
    ];

    /// Whether each interval has a collocation point inside it (the midpoint), where
    /// node controls get a value of their own as a decision (Betts' Hermite-Simpson).
    pub fn has_midpoint(self) -> bool {
        self == Integrator::HermiteSimpson
    }

    /// Unknown state-sized vectors per interval under implicit dynamics: the slopes at the
    /// collocation points (start, midpoint, end) and, for Hermite-Simpson, the midpoint
    /// state. Each slope brings one residual of the dynamics; every interval also has its
    /// step equation (and Hermite-Simpson its midpoint equation).
    pub fn implicit_unknowns(self) -> usize {
        match self {
            Integrator::Euler | Integrator::BackwardEuler => 1,
            Integrator::Trapezoidal => 2,
            Integrator::HermiteSimpson => 4,
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub enum Horizon {
    Fixed(f64),
    /// The final time is the given `var`.
    Free(VarId),
}

/// An initial guess.
#[derive(Debug, Clone, PartialEq)]
pub enum Init {
    Const(Value),
    /// Linear from the first value at t = 0 to the second at the final time.
    Linspace(Value, Value),
    /// An expression in the time `t` (and constants).
    OfTime(Expr),
}

/// A decision: a state, control or var, with element-wise bounds (already broadcast to
/// its shape; `inf` where unbounded).
#[derive(Debug, Clone, PartialEq)]
pub struct Decl {
    pub name: String,
    pub shape: Shape,
    pub lower: Value,
    pub upper: Value,
    pub init: Init,
    /// Names of the entries when the type is sized by a robot (`vec[anymal.nq]`,
    /// `vec[anymal.nv]`, `vec[anymal.nu]`): its coordinates, velocities or joints.
    pub entry_names: Option<Vec<String>>,
    pub span: Span,
}

impl Decl {
    /// The label of entry `i`: `q.LF_HAA` for a robot-sized vector, `lambda[3]`, `rho`.
    pub fn entry_label(&self, i: usize) -> String {
        match &self.entry_names {
            Some(names) => format!("{}.{}", self.name, names[i]),
            None if self.shape.len() == 1 => self.name.clone(),
            None if self.shape.rows > 1 && self.shape.cols > 1 => {
                format!(
                    "{}[{}, {}]",
                    self.name,
                    i / self.shape.cols,
                    i % self.shape.cols
                )
            }
            None => format!("{}[{i}]", self.name),
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct LetDef {
    pub name: String,
    pub value: Expr,
    pub span: Span,
}

/// `lhs == rhs` with at least one `der`.
#[derive(Debug, Clone, PartialEq)]
pub struct Equation {
    pub lhs: Expr,
    pub rhs: Expr,
    pub span: Span,
}

impl Equation {
    /// For an explicit equation `der(x) == f` or `der(x[a..b]) == f` (no `der` in f):
    /// the state and the entries (row range) it defines. `None` for implicit forms such as
    /// `M(q) * der(v) + h == tau`, which transcription keeps as residuals.
    pub fn explicit(&self) -> Option<(StateId, std::ops::Range<usize>)> {
        if self.rhs.uses.has(Uses::DER) {
            return None;
        }
        match &self.lhs.kind {
            ExprKind::Der(id) => Some((*id, 0..self.lhs.shape.rows)),
            ExprKind::Slice { base, rows, cols } if cols.1 - cols.0 == 1 => match base.kind {
                ExprKind::Der(id) => Some((id, rows.0..rows.1)),
                _ => None,
            },
            _ => None,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Timing {
    Start,
    End,
    /// Every mesh point where the constraint's variables exist: 0..=N with only states,
    /// node controls and vars, 0..N with piecewise-constant controls.
    Always,
    /// The mesh point with this index (0..=N).
    At(usize),
}

#[derive(Debug, Clone, PartialEq)]
pub enum ConstraintKind {
    /// `lhs op rhs`; one side may be a scalar broadcast to the other's shape.
    Compare { lhs: Expr, op: RelOp, rhs: Expr },
    /// `lower <= body <= upper` (a `>=` chain is stored in this order too).
    Between {
        lower: Expr,
        body: Expr,
        upper: Expr,
    },
}

#[derive(Debug, Clone, PartialEq)]
pub struct Constraint {
    pub timing: Timing,
    pub kind: ConstraintKind,
    /// Number of scalar rows (the larger side's size).
    pub rows: usize,
    pub uses: Uses,
    pub span: Span,
}

impl Constraint {
    /// The mesh points where the constraint holds on a mesh of `intervals`: the one
    /// rule that `brace check` counts and the transcription places. `always` holds where
    /// its decisions exist: 0..N-1 with a piecewise-constant control, 0..=N with states,
    /// node controls or `t` only, once on vars alone.
    pub fn points(&self, intervals: usize) -> Vec<usize> {
        match self.timing {
            Timing::Start => vec![0],
            Timing::End => vec![intervals],
            Timing::At(k) => vec![k],
            Timing::Always if !self.uses.is_time_varying() => vec![0],
            Timing::Always if self.uses.has(Uses::CONTROL) => (0..intervals).collect(),
            Timing::Always => (0..=intervals).collect(),
        }
    }

    /// How many [`Self::points`] there are, without listing them (`brace check` counts
    /// 100,000 unrolled constraints on a mesh of 1,000,000 intervals).
    pub fn point_count(&self, intervals: usize) -> usize {
        match self.timing {
            Timing::Start | Timing::End | Timing::At(_) => 1,
            Timing::Always if !self.uses.is_time_varying() => 1,
            Timing::Always if self.uses.has(Uses::CONTROL) => intervals,
            Timing::Always => intervals + 1,
        }
    }
}

/// The uncertainty set of a robust block: `f = radius * embedding * φ` with φ in the
/// unit set of its table row ([`super::sets`]).
#[derive(Debug, Clone, PartialEq)]
pub struct UncertaintySet {
    pub def: &'static SetDef,
    /// A scalar: a constant, a param, or an expression of decisions (then `scaled`).
    pub radius: Expr,
    /// `E`, nf x nφ: the identity for `ball` and `box`, the matrix of an `ellipsoid`, the
    /// unit direction of a `segment`.
    pub embedding: Value,
    pub span: Span,
}

/// A decision that is not a state: a control (per interval) or a var (once).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DecisionId {
    Control(ControlId),
    Var(VarId),
}

/// `target += delta`: affine recourse of a control, `delta` linear in the disturbance.
#[derive(Debug, Clone, PartialEq)]
pub struct Recourse {
    pub target: ControlId,
    pub delta: Expr,
    pub span: Span,
}

/// A robust block: its constraints hold at every interval for every disturbance of the
/// set, with the recourse applied. Its equations may use `der` (the nominal slopes).
#[derive(Debug, Clone, PartialEq)]
pub struct RobustBlock {
    pub disturbance: String,
    pub shape: Shape,
    pub set: UncertaintySet,
    pub recourse: Vec<Recourse>,
    pub constraints: Vec<Constraint>,
    /// The decisions that appear in the recourse (the gains), each only there.
    pub gains: Vec<DecisionId>,
    /// The radius depends on decisions: the gains' NLP entries hold `radius * K`
    /// (the paper's eq. 26-28), so that no row is bilinear in the radius and a gain.
    pub scaled: bool,
    /// Smoothing of norms in the counterpart: `sqrt(norm(c)^2 + eps^2)`, in the units of
    /// the rows.
    pub eps: f64,
    pub span: Span,
}

/// Default smoothing of the counterpart's norms (`RobustBlock::eps`).
pub const ROBUST_EPS: f64 = 1e-3;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sense {
    Minimize,
    Maximize,
    Feasible,
}

impl Sense {
    /// The factor that makes the objective one to minimise: -1 for `maximize` (the NLP
    /// minimises `-e`, and an NLP objective value maps back by the same factor).
    pub fn sign(self) -> f64 {
        if self == Sense::Maximize { -1.0 } else { 1.0 }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Objective {
    pub sense: Sense,
    /// `None` for `find feasible`.
    pub expr: Option<Expr>,
    /// `then minimize e within tol`: solved after this objective, which then may get
    /// worse by at most `tol x max(|optimum|, 1)`.
    pub second: Option<Box<SecondStage>>,
    pub span: Span,
}

/// The second objective of a lexicographic pair.
#[derive(Debug, Clone, PartialEq)]
pub struct SecondStage {
    pub sense: Sense,
    pub expr: Expr,
    /// The relative tolerance on the first objective, in [0, 1).
    pub within: f64,
    pub span: Span,
}

/// A checked user function: parameters with their shapes, lets, and the body.
#[derive(Debug, Clone, PartialEq)]
pub struct Function {
    pub name: String,
    pub params: Vec<(String, Shape)>,
    pub lets: Vec<Expr>,
    pub body: Expr,
    pub ret: Shape,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Robot {
    pub name: String,
    pub source: UrdfSource,
    pub base: BaseKind,
    pub summary: RobotSummary,
    pub span: Span,
}

/// A checked problem.
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    pub name: String,
    pub horizon: Horizon,
    /// N, the number of intervals; there are N + 1 mesh points.
    pub intervals: usize,
    pub integrator: Integrator,
    pub states: Vec<Decl>,
    /// Piecewise-constant controls: one value per interval (mesh points 0..N-1).
    pub controls: Vec<Decl>,
    /// Controls at the mesh points (`at nodes`): one value per point 0..N, linear in
    /// between; Hermite-Simpson adds each interval's midpoint value as a decision.
    pub node_controls: Vec<Decl>,
    pub vars: Vec<Decl>,
    pub lets: Vec<LetDef>,
    pub dynamics: Vec<Equation>,
    pub constraints: Vec<Constraint>,
    pub robust: Vec<RobustBlock>,
    pub objective: Objective,
    pub functions: Vec<Function>,
    pub robots: Vec<Robot>,
    /// Final values of every `param` (after `--set` overrides), in declaration order.
    pub params: Vec<(String, Value)>,
    /// The choice params and the variant of each in this case.
    pub choices: Vec<Choice>,
    pub span: Span,
}

/// A choice param's value in one case of the model (check/cases.rs).
#[derive(Debug, Clone, PartialEq)]
pub struct Choice {
    pub param: String,
    pub value: String,
    pub variants: Vec<String>,
    /// The variant whose solution this case starts from (`G3 from G1`).
    pub from: Option<String>,
}

impl Model {
    /// Whether some dynamics equation is not of the form `der(x) == f`, so that the
    /// transcription keeps residuals with the slopes as unknowns.
    pub fn has_implicit_dynamics(&self) -> bool {
        !self.dynamics.iter().all(|eq| eq.explicit().is_some())
    }
}
