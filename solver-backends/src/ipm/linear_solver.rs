//! The linear algebra the interior-point method needs, behind one small trait.
//!
//! The KKT matrix keeps one sparsity pattern for the whole solve, so a backend does its
//! symbolic analysis (ordering, elimination tree) once in [`SymmetricLinearSolver::analyse`]
//! and refactors the values every iteration. The inertia of each factorisation drives the
//! inertia correction of Waechter & Biegler (2006), section 3.1.

use std::fmt;

use super::dense_ldl::DenseLdl;
use super::faer_ldl::{FactorVariant, FaerLdl};
use super::settings::LinearSolverKind;

/// Lower triangle (row >= col) of a symmetric matrix in compressed sparse column form,
/// rows sorted and unique within each column.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SymmetricPattern {
    pub order: usize,
    /// `col_ptr[j]..col_ptr[j + 1]` index the entries of column j (length order + 1).
    pub col_ptr: Vec<usize>,
    pub row_idx: Vec<usize>,
}

impl SymmetricPattern {
    /// Builds the pattern of `entries` (lower-triangle `(row, col)` pairs, duplicates
    /// allowed) and returns, for every entry, the slot of the value array it adds into.
    pub fn from_entries(order: usize, entries: &[(usize, usize)]) -> (Self, Vec<usize>) {
        let mut by_col: Vec<(usize, usize, usize)> = entries
            .iter()
            .enumerate()
            .map(|(k, &(r, c))| (c, r, k))
            .collect();
        by_col.sort_unstable();
        let mut col_ptr = vec![0usize; order + 1];
        let mut row_idx = Vec::with_capacity(by_col.len());
        let mut slot_of = vec![0usize; entries.len()];
        let mut last: Option<(usize, usize)> = None;
        for &(c, r, k) in &by_col {
            debug_assert!(r >= c && r < order);
            if last != Some((c, r)) {
                row_idx.push(r);
                col_ptr[c + 1] += 1;
                last = Some((c, r));
            }
            slot_of[k] = row_idx.len() - 1;
        }
        for j in 0..order {
            col_ptr[j + 1] += col_ptr[j];
        }
        (
            Self {
                order,
                col_ptr,
                row_idx,
            },
            slot_of,
        )
    }

    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }
}

/// Counts of positive, negative and zero pivots of an LDL^T factorisation, which by
/// Sylvester's law of inertia are the eigenvalue sign counts of the matrix.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Inertia {
    pub positive: usize,
    pub negative: usize,
    pub zero: usize,
}

impl Inertia {
    /// The inertia of a KKT matrix whose step is a descent direction: `n` positive
    /// (primal) and `m` negative (constraint) eigenvalues, none zero.
    pub fn is_kkt(&self, n: usize, m: usize) -> bool {
        self.positive == n && self.negative == m && self.zero == 0
    }
}

/// A factorisation that could not be completed.
#[derive(Debug, Clone, PartialEq)]
pub enum LinearSolverError {
    /// The symbolic analysis failed (out of memory, index overflow).
    Analysis(String),
    /// A pivot was zero or not finite: the matrix is singular to working precision.
    Singular,
    /// `factor` or `solve` was called before a successful `analyse` / `factor`.
    NotReady,
}

impl fmt::Display for LinearSolverError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LinearSolverError::Analysis(m) => write!(f, "symbolic analysis failed: {m}"),
            LinearSolverError::Singular => f.write_str("matrix is singular"),
            LinearSolverError::NotReady => f.write_str("factorisation not available"),
        }
    }
}

impl std::error::Error for LinearSolverError {}

/// A sparse symmetric (indefinite) direct solver.
pub trait SymmetricLinearSolver {
    /// Symbolic analysis of `pattern` (fill-reducing ordering, elimination tree), once
    /// per solve. Allocates every workspace `factor` and `solve` will need.
    fn analyse(&mut self, pattern: &SymmetricPattern) -> Result<(), LinearSolverError>;
    /// Numeric LDL^T of the matrix with the analysed pattern and these values (one per
    /// pattern entry). Returns the inertia; must not allocate.
    fn factor(&mut self, values: &[f64]) -> Result<Inertia, LinearSolverError>;
    /// Overwrites `rhs` with the solution of A x = rhs for the last factorisation.
    fn solve(&mut self, rhs: &mut [f64]) -> Result<(), LinearSolverError>;
    /// Entries stored by the factor (the fill), once analysed, if the backend knows it.
    fn factor_nnz(&self) -> Option<usize> {
        None
    }
}

/// The linear solver the `linear_solver` option chooses (static dispatch: the iteration
/// calls it a few times per iteration, every call a factorisation or a solve). One per
/// solve, so the size of the variants does not matter.
#[allow(clippy::large_enum_variant)]
pub enum ChosenSolver {
    /// `ldl`: faer's sparse LDL^T ([`FaerLdl`]), the default.
    Ldl(FaerLdl),
    /// `dense`: faer's dense Bunch-Kaufman ([`DenseLdl`]), for small problems.
    Dense(DenseLdl),
}

impl ChosenSolver {
    pub fn new(kind: LinearSolverKind, variant: FactorVariant) -> Self {
        match kind {
            LinearSolverKind::Ldl => ChosenSolver::Ldl(FaerLdl::with_variant(variant)),
            LinearSolverKind::Dense => ChosenSolver::Dense(DenseLdl::new()),
        }
    }
}

impl SymmetricLinearSolver for ChosenSolver {
    fn analyse(&mut self, pattern: &SymmetricPattern) -> Result<(), LinearSolverError> {
        match self {
            ChosenSolver::Ldl(s) => s.analyse(pattern),
            ChosenSolver::Dense(s) => s.analyse(pattern),
        }
    }

    fn factor(&mut self, values: &[f64]) -> Result<Inertia, LinearSolverError> {
        match self {
            ChosenSolver::Ldl(s) => s.factor(values),
            ChosenSolver::Dense(s) => s.factor(values),
        }
    }

    fn solve(&mut self, rhs: &mut [f64]) -> Result<(), LinearSolverError> {
        match self {
            ChosenSolver::Ldl(s) => s.solve(rhs),
            ChosenSolver::Dense(s) => s.solve(rhs),
        }
    }

    fn factor_nnz(&self) -> Option<usize> {
        match self {
            ChosenSolver::Ldl(s) => s.factor_nnz(),
            ChosenSolver::Dense(s) => SymmetricLinearSolver::factor_nnz(s),
        }
    }
}
