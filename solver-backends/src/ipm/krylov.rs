//! Flexible GMRES on the full primal-dual system, preconditioned by the KKT factor. Where
//! the factor carries the pivot shift and iterative refinement converges too slowly (the
//! shift times ||K^-1|| near 1: the double integrator at 10^6 intervals), the shift spoils
//! only a few directions, and a Krylov space of a few solves removes them (3 steps there,
//! to a residual ratio of 4e-16, where refinement stalled at 1e-8). Flexible (each
//! preconditioned vector kept), as a triangular solve with a factor of large entries is
//! not quite a linear map in floating point.

use super::kkt::KktSystem;
use super::linear_solver::{LinearSolverError, SymmetricLinearSolver};
use super::primal_dual::PrimalDual;

/// At most this many steps (each a solve and a product with K, and two vectors of
/// memory: 1.1 GB at 10^6 intervals).
pub const MAX_STEPS: usize = 10;

/// Improves `sol` of `K sol = rhs` (K: [`KktSystem::multiply_full`]) by at most
/// [`MAX_STEPS`] steps, stopping once the 2-norm of the residual is estimated below `tol`
/// times the right-hand side's. Returns the steps taken and the size of the last step's
/// part of the change (`|y_k| ||z_k||_inf`, as refinement's last correction).
pub fn polish<L: SymmetricLinearSolver>(
    kkt: &mut KktSystem<L>,
    rhs: &PrimalDual,
    sol: &mut PrimalDual,
    tol: f64,
) -> Result<(usize, f64), LinearSolverError> {
    let mut residual = rhs.clone();
    kkt.multiply_full(sol, &mut residual);
    residual.scale(-1.0);
    residual.axpy(1.0, rhs);
    let beta = residual.dot(&residual).sqrt();
    let target = tol * rhs.dot(rhs).sqrt();
    // NaN ends the polish as reaching the target does.
    let at_target = |r: f64| r.is_nan() || r <= target;
    if at_target(beta) {
        return Ok((0, 0.0));
    }
    residual.scale(1.0 / beta);
    // Arnoldi basis, preconditioned vectors, Hessenberg columns (Givens-rotated), the
    // rotations and the rotated right-hand side beta e1.
    let mut basis = vec![residual];
    let mut preconditioned: Vec<PrimalDual> = Vec::new();
    let mut columns: Vec<Vec<f64>> = Vec::new();
    let mut rotations: Vec<(f64, f64)> = Vec::new();
    let mut g = vec![beta];
    for j in 0..MAX_STEPS {
        let mut z = rhs.clone();
        kkt.solve_reduced(&basis[j], &mut z)?;
        let mut w = rhs.clone();
        kkt.multiply_full(&z, &mut w);
        preconditioned.push(z);
        let mut column = vec![0.0; j + 2];
        for (i, v) in basis.iter().enumerate() {
            column[i] = w.dot(v);
            w.axpy(-column[i], v);
        }
        let sub = w.dot(&w).sqrt();
        column[j + 1] = sub;
        for (i, &(c, s)) in rotations.iter().enumerate() {
            let (a, b) = (column[i], column[i + 1]);
            column[i] = c * a + s * b;
            column[i + 1] = -s * a + c * b;
        }
        let d = column[j].hypot(column[j + 1]);
        let (c, s) = (column[j] / d, column[j + 1] / d);
        rotations.push((c, s));
        column[j] = d;
        column[j + 1] = 0.0;
        g.push(-s * g[j]);
        g[j] *= c;
        columns.push(column);
        if at_target(g[j + 1].abs()) || sub.is_nan() || sub <= 0.0 || j + 1 == MAX_STEPS {
            break;
        }
        w.scale(1.0 / sub);
        basis.push(w);
    }
    // the upper-triangular system R y = g
    let k = columns.len();
    let mut y = vec![0.0; k];
    for i in (0..k).rev() {
        let tail: f64 = (i + 1..k).map(|l| columns[l][i] * y[l]).sum();
        y[i] = (g[i] - tail) / columns[i][i];
    }
    if !y.iter().all(|v| v.is_finite()) {
        return Ok((k, f64::INFINITY));
    }
    for (yi, z) in y.iter().zip(&preconditioned) {
        sol.axpy(*yi, z);
    }
    Ok((k, y[k - 1].abs() * preconditioned[k - 1].norm_inf()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ipm::kkt::two_variable_system;

    /// K = [[0, 0, 1], [0, 1, 1], [1, 1, 0]] factorised with a pivot shift of 0.5 (far
    /// from the matrix): one solve with that factor is wrong in its first digit, the
    /// polish gives K's solution of K [x0, x1, l] = [1, 2, 3] = (2, 1, 1) in at most
    /// three steps (the order of K).
    #[test]
    fn the_polish_removes_a_large_pivot_shift() {
        let mut kkt = two_variable_system(&[0, 1]);
        kkt.set_point(&[0.0, 1.0], &[1.0, 1.0], &[], &[], &[], &[]);
        kkt.factor_with_pivot_shift(0.0, 0.0, 0.5).unwrap();
        let mut rhs = PrimalDual::zeros(2, 0, 1, 0, 0);
        rhs.x.copy_from_slice(&[1.0, 2.0]);
        rhs.lambda[0] = 3.0;
        let mut sol = rhs.clone();
        kkt.solve_reduced(&rhs, &mut sol).unwrap();
        assert!((sol.x[0] - 2.0).abs() > 1e-2, "{sol:?}");
        let (steps, last) = polish(&mut kkt, &rhs, &mut sol, 1e-14).unwrap();
        assert!(steps <= 3, "{steps}");
        for (got, want) in [(sol.x[0], 2.0), (sol.x[1], 1.0), (sol.lambda[0], 1.0)] {
            assert!((got - want).abs() < 1e-12, "{got} vs {want}");
        }
        assert!(last.is_finite());
        // From the solution itself there is nothing to do.
        assert_eq!(polish(&mut kkt, &rhs, &mut sol, 1e-10).unwrap().0, 0);
    }
}
