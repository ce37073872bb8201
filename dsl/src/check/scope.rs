//! What a name means where it is used, and which kinds of expression a context allows.

use super::ir::{ControlId, LetId, NodeControlId, Shape, StateId, Value, VarId};
use crate::diagnostics::Span;

/// What a resolved name refers to.
#[derive(Debug, Clone, PartialEq)]
pub enum Sym {
    /// A `const` or `param`, already folded.
    Const(Value),
    Fn(usize),
    Robot(usize),
    State(StateId),
    Control(ControlId),
    NodeControl(NodeControlId),
    Var(VarId),
    Let(LetId, Shape),
    FnParam(usize, Shape),
    FnLet(usize, Shape),
    /// A `for` loop variable: a constant integer within one unrolled iteration.
    Loop(f64),
    Disturbance(Shape),
    /// A frame name bound by `for foot in ["A", "B"]` or by a call of a function with a
    /// `frame` parameter, with the span of its string.
    Frame(String, Span),
    /// A list of frame names bound by a call of a function with a `frames` parameter.
    Frames(Vec<(String, Span)>),
}

impl Sym {
    /// How the symbol is described in messages ("state `x`").
    pub fn kind_word(&self) -> &'static str {
        match self {
            Sym::Const(_) => "constant",
            Sym::Fn(_) => "function",
            Sym::Robot(_) => "robot",
            Sym::State(_) => "state",
            Sym::Control(_) => "control",
            Sym::NodeControl(_) => "node control",
            Sym::Var(_) => "var",
            Sym::Let(..) | Sym::FnLet(..) => "let binding",
            Sym::FnParam(..) => "function parameter",
            Sym::Loop(_) => "loop variable",
            Sym::Disturbance(_) => "disturbance",
            Sym::Frame(..) => "frame name",
            Sym::Frames(..) => "frame list",
        }
    }
}

/// What a parameter of a function instance is bound to: a robot or frames known when the
/// call is checked, or a value passed at run time.
#[derive(Debug, Clone, PartialEq)]
pub enum Binding {
    Robot(usize),
    Frame(String, Span),
    Frames(Vec<(String, Span)>),
    Value,
}

impl Binding {
    /// What tells two instances apart: the robot and the frame names, not their spans.
    pub fn key(&self) -> String {
        match self {
            Binding::Robot(r) => format!("robot {r}"),
            Binding::Frame(f, _) => format!("frame {f}"),
            Binding::Frames(fs) => {
                let names: Vec<&str> = fs.iter().map(|f| f.0.as_str()).collect();
                format!("frames {}", names.join(","))
            }
            Binding::Value => "value".to_string(),
        }
    }
}

/// A local name: a function parameter or let, a loop variable, a disturbance.
#[derive(Debug, Clone)]
pub struct Local {
    pub name: String,
    pub sym: Sym,
    pub span: Span,
}

/// Where an expression appears, which decides what it may contain.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Place {
    /// A constant: `const`, `param`, sizes, bounds, indices. Only constants.
    Constant,
    /// A function body: parameters and constants.
    Function,
    /// An initial guess: constants, `t`, `linspace` and the free final time (its guess).
    Init,
    /// A problem-level `let`, constraint or radius: decisions and `t`.
    Stage,
    /// The dynamics or a robust block: also `der`.
    Dynamics,
    /// The objective, outside `sum`/`integral`/`final`: only vars and constants.
    Objective,
    /// Inside an objective's `sum`/`integral`/`final`: decisions and `t`.
    Aggregated,
}

impl Place {
    pub fn problem_names(self) -> bool {
        !matches!(self, Place::Constant | Place::Function)
    }

    pub fn allows_der(self) -> bool {
        self == Place::Dynamics
    }

    pub fn allows_trajectory(self) -> bool {
        matches!(self, Place::Stage | Place::Dynamics | Place::Aggregated)
    }

    pub fn allows_time(self) -> bool {
        matches!(
            self,
            Place::Stage | Place::Dynamics | Place::Aggregated | Place::Init
        )
    }
}
