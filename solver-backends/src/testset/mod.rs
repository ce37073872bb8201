//! Classic NLPs with known optima: the conformance suite every backend must pass.
//!
//! [`all`] returns the suite: a Hock-Schittkowski subset (optima from Hock & Schittkowski,
//! "Test Examples for Nonlinear Programming Codes", 1981, several recomputed to more
//! digits), degenerate and non-convex problems, infeasible ones, and a small instance of
//! the scalable banded [`double_integrator`] (large instances are for benchmarks).
//! Every problem has exact first and second derivatives; `tests/testset_derivatives.rs`
//! checks them against finite differences and checks each stated optimum.

mod banded;
mod dense;
mod hs_equality;
mod hs_inequality;
mod hs_unconstrained;
mod special;

pub use banded::double_integrator;
pub use dense::{DenseNlp, DenseSpec, Hess, Jac};

use crate::nlp::Nlp;

/// What kind of constraints a problem has; for reports and for picking subsets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Category {
    /// No constraints, or variable bounds only.
    BoundsOnly,
    /// Equality constraints only (plus, possibly, bounds).
    Equality,
    /// Inequality rows, possibly with equalities and bounds.
    Inequality,
    /// Constraint qualifications or strict complementarity fail at the solution.
    Degenerate,
    /// Several local optima; the expected one is the one reached from the given start.
    NonConvex,
    /// No feasible point exists.
    Infeasible,
    /// Sparse, banded, optimal-control-shaped; scalable in size.
    Banded,
}

/// The outcome a correct solver must report.
#[derive(Debug, Clone, PartialEq)]
pub enum Expected {
    /// A (local) optimum with objective `objective`; `x` when the minimiser is unique
    /// (or the one reached from the start is stated).
    Optimum { objective: f64, x: Option<Vec<f64>> },
    /// The constraints cannot be satisfied; the solver must say so.
    Infeasible,
}

/// Acceptance tolerances, relative with a floor of one: a value `v` matches the
/// reference `r` when `|v - r| <= tol * max(1, |r|)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerance {
    pub objective: f64,
    /// Max-norm tolerance on `x - x*` (same relative rule, per component).
    pub x: f64,
}

impl Tolerance {
    /// Loose enough for every backend's default termination tolerances (Ipopt's tol =
    /// 1e-8 on the scaled KKT error; NLopt's relative tolerances), tight enough to tell
    /// optima apart.
    pub const DEFAULT: Tolerance = Tolerance {
        objective: 1e-6,
        x: 1e-4,
    };

    pub fn matches(tol: f64, value: f64, reference: f64) -> bool {
        (value - reference).abs() <= tol * reference.abs().max(1.0)
    }
}

/// One problem of the suite.
pub struct TestProblem {
    pub name: String,
    pub category: Category,
    pub expected: Expected,
    pub tolerance: Tolerance,
    /// Why the problem is here, or what to expect from the start (for non-convex ones).
    pub note: &'static str,
    pub nlp: Box<dyn Nlp + Send>,
}

impl TestProblem {
    fn optimum(
        name: &'static str,
        category: Category,
        spec: DenseSpec,
        objective: f64,
        x: Option<&[f64]>,
    ) -> Self {
        Self {
            name: name.to_string(),
            category,
            expected: Expected::Optimum {
                objective,
                x: x.map(<[f64]>::to_vec),
            },
            tolerance: Tolerance::DEFAULT,
            note: "",
            nlp: Box::new(DenseNlp::new(spec)),
        }
    }

    fn infeasible(name: &'static str, spec: DenseSpec, note: &'static str) -> Self {
        Self {
            name: name.to_string(),
            category: Category::Infeasible,
            expected: Expected::Infeasible,
            tolerance: Tolerance::DEFAULT,
            note,
            nlp: Box::new(DenseNlp::new(spec)),
        }
    }

    fn tolerance(mut self, objective: f64, x: f64) -> Self {
        self.tolerance = Tolerance { objective, x };
        self
    }

    fn note(mut self, note: &'static str) -> Self {
        self.note = note;
        self
    }

    /// `true` for problems small enough for dense methods (NLopt): at most 50 variables.
    pub fn is_small(&self) -> bool {
        self.nlp.num_variables() <= 50
    }
}

impl std::fmt::Debug for TestProblem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TestProblem")
            .field("name", &self.name)
            .field("category", &self.category)
            .field("expected", &self.expected)
            .field("n", &self.nlp.num_variables())
            .field("m", &self.nlp.num_constraints())
            .finish()
    }
}

/// The whole conformance suite, in a fixed order.
pub fn all() -> Vec<TestProblem> {
    let mut problems = Vec::new();
    problems.extend(hs_unconstrained::problems());
    problems.extend(hs_equality::problems());
    problems.extend(hs_inequality::problems());
    problems.extend(special::problems());
    problems.push(double_integrator(10));
    problems
}

/// The problem called `name`, if the suite has it.
pub fn by_name(name: &str) -> Option<TestProblem> {
    all().into_iter().find(|p| p.name == name)
}

const INF: f64 = f64::INFINITY;
