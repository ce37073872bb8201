//! [`SymmetricLinearSolver`] on faer's sparse LDL^T with an AMD ordering.
//!
//! faer's LDL^T does not pivot (the elimination follows the static AMD order), which is
//! reliable for quasi-definite matrices; the KKT system is built to be one (a positive
//! shift on the primal block from inertia correction, a negative one on the dual block),
//! and iterative refinement recovers the accuracy static pivoting loses.

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::ldlt::factor::LdltRegularization;
use faer::perm::PermRef;
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, LdltRef, SymbolicCholesky, SymbolicCholeskyRaw, SymmetricOrdering,
    factorize_symbolic_cholesky, simplicial, supernodal,
};
use faer::sparse::utils::permute_self_adjoint_to_unsorted;
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use faer::{Conj, MatMut, Par, Side};

use super::linear_solver::{Inertia, LinearSolverError, SymmetricLinearSolver, SymmetricPattern};

/// Which of faer's two numeric kernels to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FactorVariant {
    /// Supernodal when the factorisation's flops per factor entry exceed
    /// [`AUTO_SUPERNODAL_FLOPS_PER_ENTRY`], else simplicial.
    #[default]
    Auto,
    /// Column by column (best for very sparse factors).
    Simplicial,
    /// Dense blocks of columns with the same pattern.
    Supernodal,
}

/// The `Auto` switch to the supernodal kernel, in flops per entry of L (faer's own rule
/// switches at 40). Measured with `brace solve --option ldl_kernel=...`: at 32-34 (ANYmal,
/// 10 and 40 intervals; dense 24-column blocks) supernodal factorises 1.4x faster and
/// solves 1.3-1.8x slower, a net gain; at 3-6 (the examples) it factorises 3-4x slower.
pub const AUTO_SUPERNODAL_FLOPS_PER_ENTRY: f64 = 20.0;

/// The flops per entry at which faer's `SupernodalThreshold(1.0)` switches (its
/// `CHOLESKY_SUPERNODAL_RATIO_FACTOR`, private): thresholds are multiples of it.
const FAER_SUPERNODAL_FLOPS_PER_ENTRY: f64 = 40.0;

/// faer's sparse LDL^T: one symbolic analysis, numeric factorisations into a fixed buffer.
#[derive(Default)]
pub struct FaerLdl {
    variant: FactorVariant,
    state: Option<Analysed>,
    factored: bool,
}

struct Analysed {
    symbolic: SymbolicCholesky<usize>,
    /// The matrix in the elimination order, as faer's numeric kernels take it.
    permuted: Permuted,
    l_values: Vec<f64>,
    factor_scratch: MemBuffer,
    solve_scratch: MemBuffer,
}

impl FaerLdl {
    pub fn new() -> Self {
        Self::default()
    }

    pub fn with_variant(variant: FactorVariant) -> Self {
        Self {
            variant,
            ..Self::default()
        }
    }

    /// Non-zeros of the factor L (fill), known after `analyse`.
    pub fn factor_nnz(&self) -> Option<usize> {
        self.state.as_ref().map(|s| s.symbolic.len_val())
    }

    /// Whether faer chose its supernodal (rather than simplicial) factorisation.
    pub fn is_supernodal(&self) -> Option<bool> {
        self.state
            .as_ref()
            .map(|s| matches!(s.symbolic.raw(), SymbolicCholeskyRaw::Supernodal(_)))
    }
}

impl SymmetricLinearSolver for FaerLdl {
    fn analyse(&mut self, pattern: &SymmetricPattern) -> Result<(), LinearSolverError> {
        let n = pattern.order;
        let csc = SymbolicSparseColMat::<usize>::new_checked(
            n,
            n,
            pattern.col_ptr.clone(),
            None,
            pattern.row_idx.clone(),
        );
        let params = CholeskySymbolicParams {
            supernodal_flop_ratio_threshold: match self.variant {
                FactorVariant::Auto => SupernodalThreshold(
                    AUTO_SUPERNODAL_FLOPS_PER_ENTRY / FAER_SUPERNODAL_FLOPS_PER_ENTRY,
                ),
                FactorVariant::Simplicial => SupernodalThreshold::FORCE_SIMPLICIAL,
                FactorVariant::Supernodal => SupernodalThreshold::FORCE_SUPERNODAL,
            },
            ..CholeskySymbolicParams::default()
        };
        let symbolic =
            factorize_symbolic_cholesky(csc.as_ref(), Side::Lower, SymmetricOrdering::Amd, params)
                .map_err(|e| LinearSolverError::Analysis(format!("{e:?}")))?;
        let factor_req =
            symbolic.factorize_numeric_ldlt_scratch::<f64>(Par::Seq, Default::default());
        let solve_req: StackReq = symbolic.solve_in_place_scratch::<f64>(1, Par::Seq);
        let l_values = vec![0.0; symbolic.len_val()];
        let permuted = Permuted::new(&csc, &symbolic);
        self.state = Some(Analysed {
            permuted,
            symbolic,
            l_values,
            factor_scratch: MemBuffer::new(factor_req),
            solve_scratch: MemBuffer::new(solve_req),
        });
        self.factored = false;
        Ok(())
    }

    fn factor(&mut self, values: &[f64]) -> Result<Inertia, LinearSolverError> {
        self.factored = false;
        let st = self.state.as_mut().ok_or(LinearSolverError::NotReady)?;
        if values.iter().any(|v| !v.is_finite()) {
            return Err(LinearSolverError::Singular);
        }
        let p = &mut st.permuted;
        for (v, &k) in p.values.iter_mut().zip(&p.source) {
            *v = values[k];
        }
        let a = SparseColMatRef::new(p.pattern.as_ref(), &p.values);
        let stack = MemStack::new(&mut st.factor_scratch);
        let factored = match st.symbolic.raw() {
            SymbolicCholeskyRaw::Simplicial(s) => simplicial::factorize_simplicial_numeric_ldlt(
                &mut st.l_values,
                a,
                LdltRegularization::default(),
                s,
                stack,
            ),
            SymbolicCholeskyRaw::Supernodal(s) => supernodal::factorize_supernodal_numeric_ldlt(
                &mut st.l_values,
                a,
                LdltRegularization::default(),
                s,
                Par::Seq,
                stack,
                Default::default(),
            ),
        };
        factored.map_err(|_| LinearSolverError::Singular)?;
        let inertia = pivot_inertia(&st.symbolic, &st.l_values);
        if inertia.zero > 0 {
            return Err(LinearSolverError::Singular);
        }
        self.factored = true;
        Ok(inertia)
    }

    fn solve(&mut self, rhs: &mut [f64]) -> Result<(), LinearSolverError> {
        if !self.factored {
            return Err(LinearSolverError::NotReady);
        }
        let st = self.state.as_mut().ok_or(LinearSolverError::NotReady)?;
        let n = rhs.len();
        let ldlt = LdltRef::new(&st.symbolic, &st.l_values);
        let stack = MemStack::new(&mut st.solve_scratch);
        ldlt.solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(rhs, n, 1),
            Par::Seq,
            stack,
        );
        Ok(())
    }

    fn factor_nnz(&self) -> Option<usize> {
        FaerLdl::factor_nnz(self)
    }
}

/// The KKT pattern permuted once into the elimination order (and to the triangle the
/// kernel reads), with the source of every value: each factorisation then only gathers
/// the values, where faer's `factorize_numeric_ldlt` would permute the whole matrix again
/// (5 % of a flagship-sized solve).
struct Permuted {
    pattern: SymbolicSparseColMat<usize>,
    /// `values[k] = kkt_values[source[k]]`.
    source: Vec<usize>,
    values: Vec<f64>,
}

impl Permuted {
    fn new(lower: &SymbolicSparseColMat<usize>, symbolic: &SymbolicCholesky<usize>) -> Self {
        let n = lower.nrows();
        let nnz = lower.row_idx().len();
        // Permuting the value indices (exact in f64) tells where every value goes.
        let indices: Vec<f64> = (0..nnz).map(|k| k as f64).collect();
        let mut moved = vec![0.0; nnz];
        let mut col_ptr = vec![0usize; n + 1];
        let mut row_idx = vec![0usize; nnz];
        let out_side = match symbolic.raw() {
            SymbolicCholeskyRaw::Simplicial(_) => Side::Upper,
            SymbolicCholeskyRaw::Supernodal(_) => Side::Lower,
        };
        let identity: Vec<usize>;
        let perm = match symbolic.perm() {
            Some(perm) => perm,
            None => {
                identity = (0..n).collect();
                PermRef::new_checked(&identity, &identity, n)
            }
        };
        let mut scratch = MemBuffer::new(StackReq::new::<usize>(n));
        permute_self_adjoint_to_unsorted(
            &mut moved,
            &mut col_ptr,
            &mut row_idx,
            SparseColMatRef::new(lower.as_ref(), &indices),
            perm,
            Side::Lower,
            out_side,
            MemStack::new(&mut scratch),
        );
        Permuted {
            pattern: SymbolicSparseColMat::new_unsorted_checked(n, n, col_ptr, None, row_idx),
            source: moved.iter().map(|&k| k as usize).collect(),
            values: vec![0.0; nnz],
        }
    }
}

/// Sign counts of the diagonal D of an LDL^T factor (simplicial or supernodal layout).
fn pivot_inertia(symbolic: &SymbolicCholesky<usize>, l_values: &[f64]) -> Inertia {
    let mut inertia = Inertia::default();
    let mut count = |d: f64| {
        if !d.is_finite() || d == 0.0 {
            inertia.zero += 1;
        } else if d > 0.0 {
            inertia.positive += 1;
        } else {
            inertia.negative += 1;
        }
    };
    match symbolic.raw() {
        SymbolicCholeskyRaw::Simplicial(s) => {
            let col_ptr = s.col_ptr();
            for k in 0..s.nrows() {
                count(l_values[col_ptr[k]]);
            }
        }
        SymbolicCholeskyRaw::Supernodal(s) => {
            let l = supernodal::SupernodalLdltRef::new(s, l_values);
            for sn in 0..s.n_supernodes() {
                let block = l.supernode(sn).val();
                for j in 0..block.ncols() {
                    count(block[(j, j)]);
                }
            }
        }
    }
    inertia
}
