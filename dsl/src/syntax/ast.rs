//! The abstract syntax tree. Every node carries the [`Span`] of the text it came from;
//! nothing here is resolved or evaluated.

pub use crate::diagnostics::Span;

/// A name as written, with its span.
#[derive(Debug, Clone, PartialEq)]
pub struct Ident {
    pub name: String,
    pub span: Span,
}

/// A parsed source file: its top-level items in order.
#[derive(Debug, Clone, PartialEq)]
pub struct File {
    pub items: Vec<Item>,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub enum Item {
    Import(Import),
    Const(ConstDecl),
    Param(ParamDecl),
    Fn(FnDecl),
    Block(BlockDecl),
    Robot(RobotDecl),
    Problem(Problem),
}

/// `block NAME(params) { problem items }`: items that `use NAME(args)` puts into a problem.
#[derive(Debug, Clone, PartialEq)]
pub struct BlockDecl {
    pub name: Ident,
    pub params: Vec<FnParam>,
    pub items: Vec<ProblemItem>,
    pub span: Span,
}

/// `use NAME(args)` in a problem: the block's items with its parameters bound to `args`.
#[derive(Debug, Clone, PartialEq)]
pub struct Use {
    pub block: Ident,
    pub args: Vec<Expr>,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub enum ImportTarget {
    /// `import std.rotations`: a file of the embedded standard library.
    Std(Vec<Ident>),
    /// `import "other.brace"`: relative to the importing file.
    Path(String),
}

#[derive(Debug, Clone, PartialEq)]
pub struct Import {
    pub target: ImportTarget,
    /// The span of the target (the string or the `std.NAME` path).
    pub target_span: Span,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub struct ConstDecl {
    pub name: Ident,
    pub value: Expr,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub struct ParamDecl {
    pub name: Ident,
    pub ty: TypeExpr,
    pub value: Expr,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub struct FnParam {
    pub name: Ident,
    pub ty: TypeExpr,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Let {
    pub name: Ident,
    pub value: Expr,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub struct FnDecl {
    pub name: Ident,
    pub params: Vec<FnParam>,
    pub ret: TypeExpr,
    pub lets: Vec<Let>,
    pub body: Expr,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub enum RobotSource {
    /// `urdf("path/to.urdf")`: relative to the problem file, or `std:NAME` for a robot of
    /// the standard library.
    Path(String),
    /// `urdf(std.anymal_kinova)`.
    Std(Vec<Ident>),
}

#[derive(Debug, Clone, PartialEq)]
pub struct RobotDecl {
    pub name: Ident,
    pub source: RobotSource,
    pub source_span: Span,
    /// `base = fixed | floating_mrp`; `None` means fixed.
    pub base: Option<Ident>,
    pub span: Span,
}

/// `real`, `vec[n]` or `mat[r, c]`, sizes as unevaluated expressions; `enum[a, b]` for a
/// choice param; `robot`, `frame` and `frames` for a function's parameters.
#[derive(Debug, Clone, PartialEq)]
pub enum TypeKind {
    Real,
    Vec(Box<Expr>),
    Mat(Box<Expr>, Box<Expr>),
    Enum(Vec<Variant>),
    /// A robot, bound at each call to a declared robot.
    Robot,
    /// A frame name, bound at each call to a string.
    Frame,
    /// A list of frame names, `["LF_FOOT", "RF_FOOT"]`.
    Frames,
    /// A block's parameter: the name of a state or of a control of the problem.
    State,
    Control,
}

impl TypeKind {
    /// Whether a parameter of this type is bound when a call is checked (a robot or its
    /// frames) rather than passed as a value.
    pub fn is_binding(&self) -> bool {
        matches!(self, TypeKind::Robot | TypeKind::Frame | TypeKind::Frames)
    }
}

/// A variant of a choice param; `G3 from G1`: the case G3 starts from the solution of G1.
#[derive(Debug, Clone, PartialEq)]
pub struct Variant {
    pub name: Ident,
    pub from: Option<Ident>,
}

/// `scenario == ramp`, `scenario != flat` (negated) or `objective in [G2, G3]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Condition {
    pub param: Ident,
    pub negated: bool,
    pub variants: Vec<Ident>,
    pub span: Span,
}

/// `if CONDITION { .. } else { .. }` around problem items or constraints; `else if` nests
/// in `otherwise`.
#[derive(Debug, Clone, PartialEq)]
pub struct IfBlock<T> {
    pub condition: Condition,
    pub then: Vec<T>,
    pub otherwise: Vec<T>,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub struct TypeExpr {
    pub kind: TypeKind,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    pub name: Ident,
    pub items: Vec<ProblemItem>,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub enum ProblemItem {
    Horizon(Horizon),
    Mesh(Expr, Span),
    Integrator(Ident, Span),
    Decl(Decl),
    Let(Let),
    Dynamics(Vec<Relation>, Span),
    Objective(Objective),
    Constraint(ConstraintStmt),
    If(IfBlock<ProblemItem>),
    Use(Use),
}

// A problem has one horizon (the checker rejects a second), so its size does not matter;
// boxing `Free`'s fields would touch the parser and every reader for nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum Horizon {
    /// `horizon 2.5`: a fixed duration.
    Fixed { duration: Expr, span: Span },
    /// `horizon free T in [lo, hi] init g`: the final time is a decision variable.
    Free {
        name: Ident,
        bounds: Bounds,
        init: Option<Expr>,
        span: Span,
    },
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DeclKind {
    State,
    Control,
    Var,
}

impl DeclKind {
    pub fn word(self) -> &'static str {
        match self {
            DeclKind::State => "state",
            DeclKind::Control => "control",
            DeclKind::Var => "var",
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Bounds {
    pub lo: Expr,
    pub hi: Expr,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Decl {
    pub kind: DeclKind,
    pub name: Ident,
    pub ty: TypeExpr,
    /// `at nodes`: a control at every mesh point (piecewise linear), with its span.
    pub at_nodes: Option<Span>,
    pub bounds: Option<Bounds>,
    pub init: Option<Expr>,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub enum ObjectiveKind {
    Minimize(Expr),
    Maximize(Expr),
    Feasible,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Objective {
    pub kind: ObjectiveKind,
    /// `then minimize e within tol`: the lexicographic second stage.
    pub then: Option<ThenStage>,
    pub span: Span,
}

/// The second objective of a lexicographic pair and the tolerance on the first.
#[derive(Debug, Clone, PartialEq)]
pub struct ThenStage {
    /// `Minimize` or `Maximize`.
    pub kind: ObjectiveKind,
    pub within: Expr,
    pub span: Span,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RelOp {
    Eq,
    Le,
    Ge,
}

impl RelOp {
    pub fn symbol(self) -> &'static str {
        match self {
            RelOp::Eq => "==",
            RelOp::Le => "<=",
            RelOp::Ge => ">=",
        }
    }
}

/// `a op b` or the chained `a op b op c`.
#[derive(Debug, Clone, PartialEq)]
pub struct Relation {
    pub first: Expr,
    pub rest: Vec<(RelOp, Span, Expr)>,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub enum Timing {
    Start,
    End,
    Always,
    /// `at K`: the mesh point with index K (0 is the start, N the end).
    Index(Expr),
}

#[derive(Debug, Clone, PartialEq)]
pub enum ConstraintStmt {
    Relation(Relation),
    Timed {
        timing: Timing,
        timing_span: Span,
        body: Vec<ConstraintStmt>,
        span: Span,
    },
    /// `for i in a..b { ... }`, `for foot in ["A", "B"] { ... }` or
    /// `for i, foot in ["A", "B"] { ... }` (index and name).
    For {
        index: Option<Ident>,
        var: Option<Ident>,
        iter: ForIter,
        body: Vec<ConstraintStmt>,
        span: Span,
    },
    Robust(Robust),
    If(IfBlock<ConstraintStmt>),
}

impl ConstraintStmt {
    pub fn span(&self) -> Span {
        match self {
            ConstraintStmt::Relation(r) => r.span,
            ConstraintStmt::Timed { span, .. } | ConstraintStmt::For { span, .. } => *span,
            ConstraintStmt::Robust(r) => r.span,
            ConstraintStmt::If(b) => b.span,
        }
    }
}

/// What a `for` loop iterates over.
#[derive(Debug, Clone, PartialEq)]
pub enum ForIter {
    /// The integers a, a + 1, ..., b - 1.
    Range(Expr, Expr),
    /// Frame names, each with its span.
    Names(Vec<(String, Span)>),
    /// The frame names of a `const` list, `for foot in feet`.
    Named(Ident),
}

/// `robust for f: TYPE in SET(radius, ...) with u += G * f, ... { constraints }`.
#[derive(Debug, Clone, PartialEq)]
pub struct Robust {
    pub var: Ident,
    pub ty: TypeExpr,
    pub set: Ident,
    /// The set's arguments, the radius first; the set's table entry checks their number.
    pub set_args: Vec<Expr>,
    /// The span of the whole set, name and arguments.
    pub set_span: Span,
    pub recourse: Vec<Recourse>,
    pub body: Vec<ConstraintStmt>,
    pub span: Span,
}

/// `target += gain_expression` inside a robust block's `with` list.
#[derive(Debug, Clone, PartialEq)]
pub struct Recourse {
    pub target: Ident,
    pub delta: Expr,
    pub span: Span,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BinOp {
    Add,
    Sub,
    /// `*`: matrix product, or scaling when one side is a scalar.
    Mul,
    /// `/`: division by a scalar.
    Div,
    /// `.*` element-wise product.
    ElemMul,
    /// `./` element-wise division.
    ElemDiv,
    /// `^` power with a scalar exponent (element-wise on a base array).
    Pow,
}

impl BinOp {
    pub fn symbol(self) -> &'static str {
        match self {
            BinOp::Add => "+",
            BinOp::Sub => "-",
            BinOp::Mul => "*",
            BinOp::Div => "/",
            BinOp::ElemMul => ".*",
            BinOp::ElemDiv => "./",
            BinOp::Pow => "^",
        }
    }
}

/// One argument inside `x[...]`: a single index or a half-open range `a..b`.
#[derive(Debug, Clone, PartialEq)]
pub enum IndexArg {
    At(Expr),
    Range(Expr, Expr, Span),
}

#[derive(Debug, Clone, PartialEq)]
pub enum ExprKind {
    Number(f64),
    Str(String),
    /// A name, or a dotted path such as `anymal.nv`.
    Path(Vec<Ident>),
    Call {
        callee: Vec<Ident>,
        args: Vec<Expr>,
    },
    Neg(Box<Expr>),
    Binary(BinOp, Box<Expr>, Box<Expr>),
    Index(Box<Expr>, Vec<IndexArg>),
    Transpose(Box<Expr>),
    /// `[a, b, c]` (a vector, vector entries concatenated) or `[a, b; c, d]` (a matrix,
    /// rows separated by `;`; a trailing `;` makes a one-row matrix).
    Matrix {
        rows: Vec<Vec<Expr>>,
        is_matrix: bool,
    },
    /// `if scenario == ramp { a } else { b }`: one branch, chosen when the file is checked.
    If {
        condition: Condition,
        then: Box<Expr>,
        otherwise: Box<Expr>,
    },
}

#[derive(Debug, Clone, PartialEq)]
pub struct Expr {
    pub kind: ExprKind,
    pub span: Span,
}

impl Expr {
    pub fn new(kind: ExprKind, span: Span) -> Expr {
        Expr { kind, span }
    }
}

impl From<IfBlock<ProblemItem>> for ProblemItem {
    fn from(b: IfBlock<ProblemItem>) -> ProblemItem {
        ProblemItem::If(b)
    }
}

impl From<IfBlock<ConstraintStmt>> for ConstraintStmt {
    fn from(b: IfBlock<ConstraintStmt>) -> ConstraintStmt {
        ConstraintStmt::If(b)
    }
}
