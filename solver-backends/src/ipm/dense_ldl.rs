//! [`SymmetricLinearSolver`] on faer's dense Bunch-Kaufman `L B L^T` (partial pivoting
//! with a diagonal search), for small problems.
//!
//! The KKT matrix is scattered into a dense column-major matrix every factorisation
//! (order^2 memory, order^3 / 3 flops): worth it only for a few hundred unknowns, where
//! the pivoting makes it independent of quasi-definiteness. `B` is block diagonal with
//! 1x1 and 2x2 blocks; the inertia is counted from their eigenvalue signs (Sylvester).

use faer::diag::Diag;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::lblt::{factor, solve};
use faer::perm::PermRef;
use faer::{Conj, Mat, MatMut, Par};

use super::linear_solver::{Inertia, LinearSolverError, SymmetricLinearSolver, SymmetricPattern};

/// The largest matrix order `analyse` accepts (a dense matrix of 5,000 unknowns takes
/// 200 MB and about 4e10 flops per factorisation).
pub const MAX_ORDER: usize = 5000;

/// Dense Bunch-Kaufman: workspaces sized by `analyse`, no allocation afterwards.
pub struct DenseLdl {
    /// `(row, col)` of every value of the pattern, in pattern order.
    entries: Vec<(usize, usize)>,
    /// The factor: L below the diagonal, B's diagonal on it.
    matrix: Mat<f64>,
    /// B's subdiagonal (non-zero at the first row of a 2x2 block).
    subdiag: Diag<f64>,
    perm: Vec<usize>,
    perm_inv: Vec<usize>,
    factor_scratch: Option<MemBuffer>,
    solve_scratch: Option<MemBuffer>,
    factored: bool,
}

impl Default for DenseLdl {
    fn default() -> Self {
        Self {
            entries: Vec::new(),
            matrix: Mat::new(),
            subdiag: Diag::zeros(0),
            perm: Vec::new(),
            perm_inv: Vec::new(),
            factor_scratch: None,
            solve_scratch: None,
            factored: false,
        }
    }
}

impl DenseLdl {
    pub fn new() -> Self {
        Self::default()
    }

    fn order(&self) -> usize {
        self.perm.len()
    }
}

impl SymmetricLinearSolver for DenseLdl {
    fn analyse(&mut self, pattern: &SymmetricPattern) -> Result<(), LinearSolverError> {
        let n = pattern.order;
        if n > MAX_ORDER {
            return Err(LinearSolverError::Analysis(format!(
                "the dense solver takes at most {MAX_ORDER} unknowns, this KKT matrix has {n}: \
                 use `linear_solver = ldl`"
            )));
        }
        self.entries.clear();
        for col in 0..n {
            for &row in &pattern.row_idx[pattern.col_ptr[col]..pattern.col_ptr[col + 1]] {
                self.entries.push((row, col));
            }
        }
        self.matrix = Mat::zeros(n, n);
        self.subdiag = Diag::zeros(n);
        self.perm = vec![0; n];
        self.perm_inv = vec![0; n];
        self.factor_scratch = Some(MemBuffer::new(factor::cholesky_in_place_scratch::<
            usize,
            f64,
        >(n, Par::Seq, Default::default())));
        self.solve_scratch = Some(MemBuffer::new(solve::solve_in_place_scratch::<usize, f64>(
            n,
            1,
            Par::Seq,
        )));
        self.factored = false;
        Ok(())
    }

    fn factor(&mut self, values: &[f64]) -> Result<Inertia, LinearSolverError> {
        self.factored = false;
        let scratch = self
            .factor_scratch
            .as_mut()
            .ok_or(LinearSolverError::NotReady)?;
        if values.iter().any(|v| !v.is_finite()) {
            return Err(LinearSolverError::Singular);
        }
        self.matrix.fill(0.0);
        for (&(row, col), &v) in self.entries.iter().zip(values) {
            self.matrix[(row, col)] = v;
            self.matrix[(col, row)] = v;
        }
        factor::cholesky_in_place(
            self.matrix.as_mut(),
            self.subdiag.as_mut(),
            &mut self.perm,
            &mut self.perm_inv,
            Par::Seq,
            MemStack::new(scratch),
            Default::default(),
        );
        let inertia = block_inertia(&self.matrix, &self.subdiag);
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
        let n = self.order();
        let scratch = self
            .solve_scratch
            .as_mut()
            .ok_or(LinearSolverError::NotReady)?;
        solve::solve_in_place_with_conj(
            self.matrix.as_ref(),
            self.matrix.diagonal(),
            self.subdiag.as_ref(),
            Conj::No,
            PermRef::new_checked(&self.perm, &self.perm_inv, n),
            MatMut::from_column_major_slice_mut(rhs, n, 1),
            Par::Seq,
            MemStack::new(scratch),
        );
        Ok(())
    }

    fn factor_nnz(&self) -> Option<usize> {
        let n = self.order();
        Some(n * (n + 1) / 2)
    }
}

/// Eigenvalue sign counts of the block diagonal B: a 1x1 block's sign, a 2x2 block's from
/// its determinant (negative: one of each sign; positive: both of its diagonal's sign).
fn block_inertia(factor: &Mat<f64>, subdiag: &Diag<f64>) -> Inertia {
    let n = factor.nrows();
    let sub = subdiag.column_vector();
    let mut inertia = Inertia::default();
    let mut i = 0;
    while i < n {
        let a = factor[(i, i)];
        if sub[i] == 0.0 || i + 1 == n {
            if !a.is_finite() || a == 0.0 {
                inertia.zero += 1;
            } else if a > 0.0 {
                inertia.positive += 1;
            } else {
                inertia.negative += 1;
            }
            i += 1;
        } else {
            let (b, c) = (sub[i], factor[(i + 1, i + 1)]);
            let det = a * c - b * b;
            if !det.is_finite() || det == 0.0 {
                inertia.zero += 1;
                inertia.positive += usize::from(a + c > 0.0);
                inertia.negative += usize::from(a + c < 0.0);
                inertia.zero += usize::from(a + c == 0.0);
            } else if det < 0.0 {
                inertia.positive += 1;
                inertia.negative += 1;
            } else if a > 0.0 {
                inertia.positive += 2;
            } else {
                inertia.negative += 2;
            }
            i += 2;
        }
    }
    inertia
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ipm::faer_ldl::FaerLdl;

    /// A 5x5 indefinite KKT-shaped matrix `[H J'; J -dc]` (H with a negative eigenvalue),
    /// lower triangle.
    fn kkt_matrix() -> (SymmetricPattern, Vec<f64>) {
        let entries = [
            ((0, 0), 4.0),
            ((1, 0), 1.0),
            ((1, 1), -3.0),
            ((2, 2), 2.0),
            ((3, 0), 1.0),
            ((3, 1), 2.0),
            ((3, 3), -1e-8),
            ((4, 1), 1.0),
            ((4, 2), -1.0),
            ((4, 4), -1e-8),
        ];
        let pairs: Vec<(usize, usize)> = entries.iter().map(|e| e.0).collect();
        let (pattern, slots) = SymmetricPattern::from_entries(5, &pairs);
        let mut values = vec![0.0; pattern.nnz()];
        for (k, e) in entries.iter().enumerate() {
            values[slots[k]] += e.1;
        }
        (pattern, values)
    }

    #[test]
    fn inertia_and_solution_match_the_sparse_ldl() {
        let (pattern, values) = kkt_matrix();
        let mut dense = DenseLdl::new();
        let mut sparse = FaerLdl::new();
        dense.analyse(&pattern).unwrap();
        sparse.analyse(&pattern).unwrap();
        let di = dense.factor(&values).unwrap();
        let si = sparse.factor(&values).unwrap();
        assert_eq!(di, si);
        assert_eq!(di.positive + di.negative, 5);
        assert!(di.negative >= 2, "{di:?}");
        let b = [1.0, -2.0, 0.5, 3.0, -1.0];
        let (mut xd, mut xs) = (b.to_vec(), b.to_vec());
        dense.solve(&mut xd).unwrap();
        sparse.solve(&mut xs).unwrap();
        for (d, s) in xd.iter().zip(&xs) {
            assert!((d - s).abs() <= 1e-6 * s.abs().max(1.0), "{xd:?} vs {xs:?}");
        }
    }

    #[test]
    fn a_matrix_too_large_is_refused_with_the_alternative() {
        let n = MAX_ORDER + 1;
        let pairs: Vec<(usize, usize)> = (0..n).map(|i| (i, i)).collect();
        let (pattern, _) = SymmetricPattern::from_entries(n, &pairs);
        let err = DenseLdl::new().analyse(&pattern).unwrap_err();
        assert!(err.to_string().contains("linear_solver = ldl"), "{err}");
    }

    #[test]
    fn a_singular_matrix_is_reported() {
        let (pattern, _) = kkt_matrix();
        let mut dense = DenseLdl::new();
        dense.analyse(&pattern).unwrap();
        assert_eq!(
            dense.factor(&vec![0.0; pattern.nnz()]),
            Err(LinearSolverError::Singular)
        );
        assert_eq!(dense.solve(&mut [0.0; 5]), Err(LinearSolverError::NotReady));
    }
}
