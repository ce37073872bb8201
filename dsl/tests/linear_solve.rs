//! `solve(A, B)` and `inv(A)` (scalar/linalg.rs: QR by modified Gram-Schmidt, no
//! pivoting) on random well-conditioned matrices up to the 12 x 12 limit, among them
//! matrices with zeros on the diagonal, where elimination without pivoting fails:
//! - values against nalgebra's LU with partial pivoting, relative to the condition number;
//! - the traced graph, compiled to a tape, against the same code on `f64`;
//! - Jacobians against the closed form `d(A^-1 B) = -A^-1 dA A^-1 B` and against central
//!   differences, Hessians of `lambda' x` against central differences of the gradient;
//! - a two-link arm whose dynamics are `der(v) == solve(M(q), tau - h(q, v))` solves to the
//!   optimum of the same problem with the 2 x 2 inverse written out, and of the residual
//!   form `M(q) * der(v) + h(q, v) == tau`.
//!
//! Release mode: `cargo test --release -p brace-dsl --test linear_solve`.

#![allow(clippy::needless_range_loop)] // index loops mirror the matrix notation

mod solve_common;

use brace_dsl::ad::{differentiate, numeric};
use brace_dsl::eval::{CompiledFunction, Tape};
use brace_dsl::graph::Function;
use brace_dsl::scalar::linalg::{MAX_SOLVE_SIZE, inverse, solve};
use brace_solvers::Status;
use nalgebra::DMatrix;
use solve_common::{solve as solve_nlp, transcribed};

/// Uniform numbers in [-1, 1] from a seed (a linear congruential generator).
fn uniform(seed: u64) -> impl FnMut() -> f64 {
    let mut state = seed.wrapping_mul(6364136223846793005) ^ 0x9e37_79b9_7f4a_7c15;
    move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

/// How the random matrices are made.
#[derive(Clone, Copy, Debug)]
enum Kind {
    /// Random entries plus `(n + 1) I`.
    DiagonallyDominant,
    /// A cyclic shift with entries of size about 2 plus a small perturbation, and exact
    /// zeros on the whole diagonal (n >= 2).
    ZeroDiagonal,
    /// Random entries.
    General,
}

const KINDS: [Kind; 3] = [Kind::DiagonallyDominant, Kind::ZeroDiagonal, Kind::General];

/// A random n x n matrix (row-major) of `kind` with singular values at least 0.1 and a
/// 2-norm condition number below `max_cond`, and that condition number.
fn matrix(n: usize, kind: Kind, seed: u64, max_cond: f64) -> (Vec<f64>, f64) {
    for attempt in 0..1000 {
        let mut r = uniform(seed.wrapping_add(attempt * 7919));
        let mut a: Vec<f64> = (0..n * n).map(|_| r()).collect();
        match kind {
            Kind::DiagonallyDominant => (0..n).for_each(|i| a[i * n + i] += (n + 1) as f64),
            Kind::ZeroDiagonal => {
                for x in a.iter_mut() {
                    *x *= 0.3 / n as f64;
                }
                for i in 0..n {
                    let j = (i + 1) % n;
                    a[i * n + j] = (2.0 + 0.5 * r()).copysign(r());
                    a[i * n + i] = 0.0;
                }
            }
            Kind::General => {}
        }
        let s = DMatrix::from_row_slice(n, n, &a).singular_values();
        if s.min() >= 0.1 && s.max() / s.min() < max_cond {
            return (a, s.max() / s.min());
        }
    }
    panic!("no {kind:?} matrix of size {n} with condition below {max_cond}");
}

/// `A^-1 B` by nalgebra's LU with partial pivoting, row-major.
fn reference_solve(n: usize, a: &[f64], k: usize, b: &[f64]) -> Vec<f64> {
    let x = DMatrix::from_row_slice(n, n, a)
        .lu()
        .solve(&DMatrix::from_row_slice(n, k, b))
        .expect("invertible");
    (0..n * k).map(|i| x[(i / k, i % k)]).collect()
}

fn max_abs(x: &[f64]) -> f64 {
    x.iter().fold(0.0, |m, v| m.max(v.abs()))
}

/// `max |x - y| <= tol * max |y|`.
fn assert_close(x: &[f64], y: &[f64], tol: f64, what: &str) {
    let err = x
        .iter()
        .zip(y)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(
        err <= tol * max_abs(y).max(1e-300),
        "{what}: error {err:e} > {tol:e} * {:e}\n{x:?}\n{y:?}",
        max_abs(y)
    );
}

/// Sizes 1 to 12 of every kind (no zero diagonal for 1 x 1).
fn cases() -> impl Iterator<Item = (usize, Kind, u64)> {
    (1..=MAX_SOLVE_SIZE).flat_map(|n| {
        KINDS
            .into_iter()
            .filter(move |k| n > 1 || !matches!(k, Kind::ZeroDiagonal))
            .flat_map(move |kind| (0..3).map(move |s| (n, kind, 1000 * n as u64 + s)))
    })
}

#[test]
fn values_match_lu_with_partial_pivoting() {
    for (n, kind, seed) in cases() {
        let (a, cond) = matrix(n, kind, seed, 1e3);
        let mut r = uniform(seed ^ 0xb);
        for k in [1, 3] {
            let b: Vec<f64> = (0..n * k).map(|_| r()).collect();
            let x = solve(n, &a, k, &b);
            let tol = 1e-14 * (n as f64) * cond;
            let what = format!("solve {n} x {n} ({kind:?}, k = {k}, cond {cond:.1})");
            assert_close(&x, &reference_solve(n, &a, k, &b), tol, &what);
        }
        let inv = DMatrix::from_row_slice(n, n, &a).try_inverse().unwrap();
        let reference: Vec<f64> = (0..n * n).map(|i| inv[(i / n, i % n)]).collect();
        let what = format!("inv {n} x {n} ({kind:?}, cond {cond:.1})");
        assert_close(
            &inverse(n, &a),
            &reference,
            1e-14 * (n as f64) * cond,
            &what,
        );
    }
}

/// `solve(A, b)` traced with inputs `a` (row-major) and `b`.
fn traced_solve(n: usize, k: usize) -> Function {
    Function::trace("solve", &[("a", n * n), ("b", n * k)], |x| {
        solve(n, &x[0], k, &x[1])
    })
    .unwrap()
}

fn traced_inverse(n: usize) -> Function {
    Function::trace("inv", &[("a", n * n)], |x| inverse(n, &x[0])).unwrap()
}

/// The value tape of `f` at `x` (no derivatives: differentiating a 12 x 12 inverse takes
/// a minute).
fn tape_value(f: &Function, x: &[f64]) -> Vec<f64> {
    Tape::compile(f.graph(), &f.input_nodes(), f.outputs())
        .unwrap()
        .eval_to_vec(x)
}

#[test]
fn the_traced_graph_computes_what_the_f64_code_does() {
    for (n, kind, seed) in cases().filter(|&(_, _, s)| s % 1000 == 0) {
        let (a, _) = matrix(n, kind, seed, 1e3);
        let b: Vec<f64> = (0..n).map(|i| 0.5 - i as f64 / n as f64).collect();
        let x: Vec<f64> = a.iter().chain(&b).copied().collect();
        // Hash-consing and simplification may reassociate a constant factor; nothing more.
        let what = format!("solve {n} x {n} ({kind:?})");
        assert_close(
            &tape_value(&traced_solve(n, 1), &x),
            &solve(n, &a, 1, &b),
            1e-14,
            &what,
        );
        let what = format!("inv {n} x {n} ({kind:?})");
        assert_close(
            &tape_value(&traced_inverse(n), &a),
            &inverse(n, &a),
            1e-14,
            &what,
        );
    }
}

/// The traced graph of a dense 12 x 12 solve stays near the size the module documents.
#[test]
fn a_dense_twelve_by_twelve_solve_traces_to_a_few_thousand_operations() {
    let f = traced_solve(MAX_SOLVE_SIZE, 1);
    let nodes = f.graph().len();
    eprintln!("solve 12 x 12: {nodes} nodes");
    assert!(nodes < 5000, "{nodes} nodes");
}

/// Central differences `d out_i / d x_j` with step `h`.
fn central(f: impl Fn(&[f64]) -> Vec<f64>, x: &[f64], h: f64) -> Vec<Vec<f64>> {
    let m = f(x).len();
    let mut d = vec![vec![0.0; x.len()]; m];
    for j in 0..x.len() {
        let (mut xp, mut xm) = (x.to_vec(), x.to_vec());
        xp[j] += h;
        xm[j] -= h;
        let (fp, fm) = (f(&xp), f(&xm));
        for i in 0..m {
            d[i][j] = (fp[i] - fm[i]) / (2.0 * h);
        }
    }
    d
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * (1.0 + a.abs().max(b.abs()))
}

/// The compiled Jacobian (dense) and the lower triangle of the Hessian of `lambda' f`.
fn derivatives(f: &Function, x: &[f64], lambda: &[f64]) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let mut differentiated = f.clone();
    let d = differentiate(&mut differentiated);
    let c = CompiledFunction::compile(f.clone(), &differentiated, &d).unwrap();
    let mut work = vec![0.0; c.work_len()];
    let mut jac = vec![0.0; c.jacobian_pattern().nnz()];
    c.jacobian(x, &mut jac, &mut work);
    let mut x_lambda = x.to_vec();
    x_lambda.extend_from_slice(lambda);
    let mut hess = vec![0.0; c.hessian_pattern().nnz()];
    c.hessian(&x_lambda, &mut hess, &mut work);
    (
        c.jacobian_pattern().to_dense(&jac),
        c.hessian_pattern().to_dense(&hess),
    )
}

/// Finite differences of second derivatives err by about h^2 cond^3: derivative checks
/// use matrices with condition numbers below this.
const DERIVATIVE_COND: f64 = 30.0;

/// Sizes 1 to 6 of every kind, the 12 x 12 limit with zeros on the diagonal.
fn derivative_cases() -> impl Iterator<Item = (usize, Kind, u64)> {
    cases().filter(|&(n, kind, s)| {
        s % 1000 == 0 && (n <= 6 || (n == MAX_SOLVE_SIZE && matches!(kind, Kind::ZeroDiagonal)))
    })
}

#[test]
fn solve_derivatives_match_the_closed_form_and_finite_differences() {
    for (n, kind, seed) in derivative_cases() {
        let (a, cond) = matrix(n, kind, seed, DERIVATIVE_COND);
        let mut r = uniform(seed ^ 0xd);
        let b: Vec<f64> = (0..n).map(|_| r()).collect();
        let lambda: Vec<f64> = (0..n).map(|_| r()).collect();
        let f = traced_solve(n, 1);
        let x: Vec<f64> = a.iter().chain(&b).copied().collect();
        let (jac, hess) = derivatives(&f, &x, &lambda);
        let sol = solve(n, &a, 1, &b);
        let ainv = inverse(n, &a);
        let what = format!("{n} x {n} ({kind:?}, cond {cond:.1})");
        // dx/dA_ij = -A^-1 e_i x_j, dx/db = A^-1.
        let tol = 1e-13 * cond * cond;
        for p in 0..n {
            for i in 0..n {
                for j in 0..n {
                    let exact = -ainv[p * n + i] * sol[j];
                    let got = jac[p][i * n + j];
                    assert!(
                        close(got, exact, tol),
                        "{what}: dx{p}/dA{i}{j} {got} vs {exact}"
                    );
                }
                let (got, exact) = (jac[p][n * n + i], ainv[p * n + i]);
                assert!(
                    close(got, exact, tol),
                    "{what}: dx{p}/db{i} {got} vs {exact}"
                );
            }
        }
        let fd = central(|x| f.eval(x), &x, 1e-6);
        for p in 0..n {
            for j in 0..x.len() {
                assert!(
                    close(jac[p][j], fd[p][j], 1e-6),
                    "{what}: J[{p}][{j}] {} vs central difference {}",
                    jac[p][j],
                    fd[p][j]
                );
            }
        }
        // Hessian of lambda' x against differences of its exact gradient.
        let fd = central(|x| numeric::weighted_gradient(&f, x, &lambda), &x, 1e-5);
        for i in 0..x.len() {
            for j in 0..=i {
                assert!(
                    close(hess[i][j], fd[i][j], 1e-6) && close(hess[i][j], fd[j][i], 1e-6),
                    "{what}: H[{i}][{j}] {} vs central difference {}",
                    hess[i][j],
                    fd[i][j]
                );
            }
        }
    }
}

#[test]
fn inverse_derivatives_match_the_closed_form() {
    for (n, kind, seed) in derivative_cases().filter(|&(n, _, _)| n <= 4) {
        let (a, cond) = matrix(n, kind, seed, DERIVATIVE_COND);
        let lambda: Vec<f64> = {
            let mut r = uniform(seed ^ 0xe);
            (0..n * n).map(|_| r()).collect()
        };
        let f = traced_inverse(n);
        let (jac, hess) = derivatives(&f, &a, &lambda);
        let ainv = inverse(n, &a);
        let what = format!("inv {n} x {n} ({kind:?}, cond {cond:.1})");
        // d(A^-1)_rc / dA_ij = -(A^-1)_ri (A^-1)_jc.
        for rc in 0..n * n {
            let (r, c) = (rc / n, rc % n);
            for ij in 0..n * n {
                let (i, j) = (ij / n, ij % n);
                let exact = -ainv[r * n + i] * ainv[j * n + c];
                assert!(
                    close(jac[rc][ij], exact, 1e-13 * cond * cond),
                    "{what}: d inv{r}{c} / dA{i}{j} {} vs {exact}",
                    jac[rc][ij]
                );
            }
        }
        let fd = central(|x| numeric::weighted_gradient(&f, x, &lambda), &a, 1e-5);
        for i in 0..n * n {
            for j in 0..=i {
                assert!(
                    close(hess[i][j], fd[i][j], 1e-6),
                    "{what}: H[{i}][{j}] {} vs central difference {}",
                    hess[i][j],
                    fd[i][j]
                );
            }
        }
    }
}

/// A planar two-link arm (unit masses and lengths) in one of three forms of its
/// dynamics: `solve`, the 2 x 2 inverse written out, or the residual `M a + h == tau`.
fn arm(form: &str) -> String {
    let accel = match form {
        "solve" => "der(v) == solve(mass(q), tau - bias(q, v))",
        "explicit" => "der(v) == explicit_accel(mass(q), tau - bias(q, v))",
        _ => "mass(q) * der(v) + bias(q, v) == tau",
    };
    format!(
        "fn mass(q: vec[2]) -> mat[2, 2] {{
    let c = cos(q[1])
    [3 + 2 * c, 1 + c; 1 + c, 1]
}}

fn bias(q: vec[2], v: vec[2]) -> vec[2] {{
    let s = sin(q[1])
    [-s * (2 * v[0] * v[1] + v[1]^2), s * v[0]^2]
}}

fn explicit_accel(m: mat[2, 2], r: vec[2]) -> vec[2] {{
    let d = m[0, 0] * m[1, 1] - m[0, 1] * m[1, 0]
    [m[1, 1] * r[0] - m[0, 1] * r[1], m[0, 0] * r[1] - m[1, 0] * r[0]] / d
}}

problem arm {{
    horizon 1
    mesh 20
    integrator trapezoidal
    state q: vec[2] init linspace([0, 0], [1, 0.5])
    state v: vec[2] init [1, 0.5]
    control tau: vec[2] init 0
    dynamics {{
        der(q) == v
        {accel}
    }}
    at start: q == [0, 0]
    at start: v == [0, 0]
    at end: q == [1, 0.5]
    at end: v == [0, 0]
    minimize integral(dot(tau, tau))
}}"
    )
}

#[test]
fn dynamics_through_solve_reach_the_optimum_of_the_written_out_inverse() {
    let mut results = Vec::new();
    for form in ["solve", "explicit", "residual"] {
        let (_, mut t) = transcribed(&arm(form));
        let mut x0 = vec![0.0; brace_solvers::Nlp::num_variables(&t.nlp)];
        brace_solvers::Nlp::initial_point(&t.nlp, &mut x0);
        let x = solve_common::perturbed(&t.nlp, &x0);
        let compared = solve_common::finite_difference_check(&mut t.nlp, &x, 1e-5);
        assert!(compared > 0);
        let s = solve_nlp(&mut t);
        eprintln!(
            "arm ({form}): objective {:.10}, {} iterations",
            s.objective, s.iterations
        );
        assert_eq!(s.status, Status::Optimal, "{form}");
        results.push((form, s));
    }
    let (solve_form, explicit, residual) = (&results[0].1, &results[1].1, &results[2].1);
    // The same NLP up to rounding: the same optimum and the same point.
    assert!(
        (solve_form.objective - explicit.objective).abs() <= 1e-8 * explicit.objective,
        "{} vs {}",
        solve_form.objective,
        explicit.objective
    );
    assert_eq!(solve_form.x.len(), explicit.x.len());
    assert_close(&solve_form.x, &explicit.x, 1e-6, "solution");
    // The residual form adds the slopes as unknowns; the optimum is the same.
    assert!(
        (residual.objective - explicit.objective).abs() <= 1e-6 * explicit.objective,
        "{} vs {}",
        residual.objective,
        explicit.objective
    );
}
