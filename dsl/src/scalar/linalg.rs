//! Small dense linear systems over any [`Scalar`]: `solve(A, B)` and `inv(A)` of the
//! language, folded on `f64` and traced on `Sym` by the same code.
//!
//! The method is QR by modified Gram-Schmidt, with the right-hand sides carried along as
//! extra columns (Bjorck's form, backward stable like Householder QR), then back
//! substitution. It is chosen for traced graphs, where nothing may depend on values:
//! - no pivot choice: a pivot order chosen at trace time is wrong once values change, and
//!   elimination without pivoting divides by zero on invertible matrices such as
//!   `[0, 1; 1, 0]`;
//! - the only divisions are by `r_ii`, the norm of column `i` minus its projection on the
//!   earlier columns, which is positive exactly when `A` is invertible; so the result is
//!   defined and smooth (derivatives of every order) on every invertible matrix;
//! - Householder QR needs a sign choice (a branch) to avoid cancellation; Givens
//!   rotations divide by norms of partial columns, which can vanish for invertible `A`.
//!
//! The cost is about `2 n^3 + 2 n^2 k` operations, so the graph and its derivatives grow
//! as `n^3`: the language allows `n <= ` [`MAX_SOLVE_SIZE`]. A singular `A` gives
//! infinite or NaN entries, which the NLP's evaluation checks report.

use super::Scalar;

/// The largest `n` of `solve(A, B)` and `inv(A)`: a dense 12 x 12 solve traces to about
/// 4,400 graph nodes, its derivatives to far more.
pub const MAX_SOLVE_SIZE: usize = 12;

/// `A^-1 B` for `a` (n x n) and `b` (n x k), both row-major; the result is n x k,
/// row-major.
///
/// ```
/// use brace_dsl::scalar::linalg::solve;
/// // A zero on the diagonal needs no pivoting.
/// let x = solve(2, &[0.0, 2.0, 1.0, 0.0], 1, &[4.0, 3.0]);
/// assert!((x[0] - 3.0).abs() < 1e-15 && (x[1] - 2.0).abs() < 1e-15);
/// ```
pub fn solve<S: Scalar>(n: usize, a: &[S], k: usize, b: &[S]) -> Vec<S> {
    assert!(
        a.len() == n * n && b.len() == n * k,
        "solve: a is {n} x {n} and b is {n} x {k}"
    );
    let column =
        |m: &[S], cols: usize, j: usize| -> Vec<S> { (0..n).map(|i| m[i * cols + j]).collect() };
    // Columns of A, orthogonalised in place against the earlier q_i (row-oriented MGS).
    let mut v: Vec<Vec<S>> = (0..n).map(|j| column(a, n, j)).collect();
    let mut c: Vec<Vec<S>> = (0..k).map(|j| column(b, k, j)).collect();
    let mut r = vec![vec![S::zero(); n]; n];
    // z = Q' B, row i computed against the right-hand sides orthogonalised so far.
    let mut z = vec![vec![S::zero(); k]; n];
    for i in 0..n {
        let norm = dot(&v[i], &v[i]).sqrt();
        r[i][i] = norm;
        let q: Vec<S> = v[i].iter().map(|&x| x / norm).collect();
        let last = i + 1 == n;
        for j in i + 1..n {
            r[i][j] = project_out(&q, &mut v[j], true);
        }
        for j in 0..k {
            z[i][j] = project_out(&q, &mut c[j], !last);
        }
    }
    // Back substitution R X = Z.
    let mut x = vec![S::zero(); n * k];
    for j in 0..k {
        for i in (0..n).rev() {
            let mut acc = z[i][j];
            for l in i + 1..n {
                acc -= r[i][l] * x[l * k + j];
            }
            x[i * k + j] = acc / r[i][i];
        }
    }
    x
}

/// `A^-1` for `a` (n x n, row-major): [`solve`] with the identity.
pub fn inverse<S: Scalar>(n: usize, a: &[S]) -> Vec<S> {
    let identity: Vec<S> = (0..n * n)
        .map(|k| S::from_f64(if k / n == k % n { 1.0 } else { 0.0 }))
        .collect();
    solve(n, a, n, &identity)
}

/// `x' y`, summed from the first term (no leading `0 +`).
fn dot<S: Scalar>(x: &[S], y: &[S]) -> S {
    let mut acc = x[0] * y[0];
    for l in 1..x.len() {
        acc += x[l] * y[l];
    }
    acc
}

/// `p = q' w`, then `w -= p q` when `update`; returns `p`.
fn project_out<S: Scalar>(q: &[S], w: &mut [S], update: bool) -> S {
    let p = dot(q, w);
    if update {
        for (wl, &ql) in w.iter_mut().zip(q) {
            *wl -= p * ql;
        }
    }
    p
}
