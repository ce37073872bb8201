//! Equality-constrained problems: HS6-HS9, HS26-HS28, HS39, HS40, HS46, HS48, HS51.

use super::dense::{DenseSpec, Hess, HessianFn, Jac, JacobianFn, ObjectiveFn, VectorFn};
use super::{Category, INF, TestProblem};

pub fn problems() -> Vec<TestProblem> {
    vec![
        hs006(),
        hs007(),
        hs008(),
        hs009(),
        hs026(),
        hs027(),
        hs028(),
        hs039(),
        hs040(),
        hs046(),
        hs048(),
        hs051(),
    ]
}

/// Free variables, `m` equality rows `g(x) = 0`.
fn equalities(
    x0: Vec<f64>,
    m: usize,
    f: ObjectiveFn,
    grad: VectorFn,
    g: VectorFn,
    jac: JacobianFn,
    hess: HessianFn,
) -> DenseSpec {
    let n = x0.len();
    DenseSpec {
        x_l: vec![-INF; n],
        x_u: vec![INF; n],
        g_l: vec![0.0; m],
        g_u: vec![0.0; m],
        x0,
        f,
        grad,
        g,
        jac,
        hess,
    }
}

fn hs006() -> TestProblem {
    fn f(x: &[f64]) -> f64 {
        (1.0 - x[0]).powi(2)
    }
    fn grad(x: &[f64], g: &mut [f64]) {
        g[0] = -2.0 * (1.0 - x[0]);
        g[1] = 0.0;
    }
    fn g(x: &[f64], c: &mut [f64]) {
        c[0] = 10.0 * (x[1] - x[0] * x[0]);
    }
    fn jac(x: &[f64], j: &mut Jac) {
        j.set(0, 0, -20.0 * x[0]);
        j.set(0, 1, 10.0);
    }
    fn hess(_: &[f64], s: f64, l: &[f64], h: &mut Hess) {
        h.add(0, 0, 2.0 * s - 20.0 * l[0]);
    }
    let spec = equalities(vec![-1.2, 1.0], 1, f, grad, g, jac, hess);
    TestProblem::optimum("hs006", Category::Equality, spec, 0.0, Some(&[1.0, 1.0]))
}

fn hs007() -> TestProblem {
    fn f(x: &[f64]) -> f64 {
        (1.0 + x[0] * x[0]).ln() - x[1]
    }
    fn grad(x: &[f64], g: &mut [f64]) {
        g[0] = 2.0 * x[0] / (1.0 + x[0] * x[0]);
        g[1] = -1.0;
    }
    fn g(x: &[f64], c: &mut [f64]) {
        c[0] = (1.0 + x[0] * x[0]).powi(2) + x[1] * x[1] - 4.0;
    }
    fn jac(x: &[f64], j: &mut Jac) {
        j.set(0, 0, 4.0 * x[0] * (1.0 + x[0] * x[0]));
        j.set(0, 1, 2.0 * x[1]);
    }
    fn hess(x: &[f64], s: f64, l: &[f64], h: &mut Hess) {
        let q = 1.0 + x[0] * x[0];
        h.add(
            0,
            0,
            s * 2.0 * (1.0 - x[0] * x[0]) / (q * q) + l[0] * (4.0 + 12.0 * x[0] * x[0]),
        );
        h.add(1, 1, l[0] * 2.0);
    }
    let spec = equalities(vec![2.0, 2.0], 1, f, grad, g, jac, hess);
    let r3 = 3f64.sqrt();
    TestProblem::optimum("hs007", Category::Equality, spec, -r3, Some(&[0.0, r3]))
}

/// A feasibility problem (constant objective); four solutions.
fn hs008() -> TestProblem {
    fn f(_: &[f64]) -> f64 {
        -1.0
    }
    fn grad(_: &[f64], g: &mut [f64]) {
        g.fill(0.0);
    }
    fn g(x: &[f64], c: &mut [f64]) {
        c[0] = x[0] * x[0] + x[1] * x[1] - 25.0;
        c[1] = x[0] * x[1] - 9.0;
    }
    fn jac(x: &[f64], j: &mut Jac) {
        j.set(0, 0, 2.0 * x[0]);
        j.set(0, 1, 2.0 * x[1]);
        j.set(1, 0, x[1]);
        j.set(1, 1, x[0]);
    }
    fn hess(_: &[f64], _: f64, l: &[f64], h: &mut Hess) {
        h.add(0, 0, 2.0 * l[0]);
        h.add(1, 1, 2.0 * l[0]);
        h.add(1, 0, l[1]);
    }
    let spec = equalities(vec![2.0, 1.0], 2, f, grad, g, jac, hess);
    TestProblem::optimum("hs008", Category::Equality, spec, -1.0, None)
        .note("constant objective: any of the four intersection points is optimal")
}

/// `sin(pi x1 / 12) cos(pi x2 / 16)` on the line `4 x1 = 3 x2`: minima at x1 = 12k - 3.
fn hs009() -> TestProblem {
    const A: f64 = std::f64::consts::PI / 12.0;
    const B: f64 = std::f64::consts::PI / 16.0;
    fn f(x: &[f64]) -> f64 {
        (A * x[0]).sin() * (B * x[1]).cos()
    }
    fn grad(x: &[f64], g: &mut [f64]) {
        g[0] = A * (A * x[0]).cos() * (B * x[1]).cos();
        g[1] = -B * (A * x[0]).sin() * (B * x[1]).sin();
    }
    fn g(x: &[f64], c: &mut [f64]) {
        c[0] = 4.0 * x[0] - 3.0 * x[1];
    }
    fn jac(_: &[f64], j: &mut Jac) {
        j.set(0, 0, 4.0);
        j.set(0, 1, -3.0);
    }
    fn hess(x: &[f64], s: f64, _: &[f64], h: &mut Hess) {
        let (sa, ca) = (A * x[0]).sin_cos();
        let (sb, cb) = (B * x[1]).sin_cos();
        h.add(0, 0, -s * A * A * sa * cb);
        h.add(1, 0, -s * A * B * ca * sb);
        h.add(1, 1, -s * B * B * sa * cb);
    }
    let spec = equalities(vec![0.0, 0.0], 1, f, grad, g, jac, hess);
    TestProblem::optimum(
        "hs009",
        Category::NonConvex,
        spec,
        -0.5,
        Some(&[-3.0, -4.0]),
    )
    .note("minima at x = (12k - 3, 16k - 4), all with f = -0.5; from (0, 0) the nearest is k = 0")
}

/// Degenerate at the solution (the reduced Hessian is singular); two global minimisers
/// with f = 0 (x1 = x2 = x3 = 1 and = -1.81), so x* is not stated.
fn hs026() -> TestProblem {
    fn f(x: &[f64]) -> f64 {
        (x[0] - x[1]).powi(2) + (x[1] - x[2]).powi(4)
    }
    fn grad(x: &[f64], g: &mut [f64]) {
        let d = 4.0 * (x[1] - x[2]).powi(3);
        g[0] = 2.0 * (x[0] - x[1]);
        g[1] = -2.0 * (x[0] - x[1]) + d;
        g[2] = -d;
    }
    fn g(x: &[f64], c: &mut [f64]) {
        c[0] = (1.0 + x[1] * x[1]) * x[0] + x[2].powi(4) - 3.0;
    }
    fn jac(x: &[f64], j: &mut Jac) {
        j.set(0, 0, 1.0 + x[1] * x[1]);
        j.set(0, 1, 2.0 * x[1] * x[0]);
        j.set(0, 2, 4.0 * x[2].powi(3));
    }
    fn hess(x: &[f64], s: f64, l: &[f64], h: &mut Hess) {
        let q = 12.0 * (x[1] - x[2]).powi(2);
        h.add(0, 0, 2.0 * s);
        h.add(1, 0, -2.0 * s + l[0] * 2.0 * x[1]);
        h.add(1, 1, s * (2.0 + q) + l[0] * 2.0 * x[0]);
        h.add(2, 1, -s * q);
        h.add(2, 2, s * q + l[0] * 12.0 * x[2] * x[2]);
    }
    let spec = equalities(vec![-2.6, 2.0, 2.0], 1, f, grad, g, jac, hess);
    TestProblem::optimum("hs026", Category::Equality, spec, 0.0, None)
        .note("singular reduced Hessian at the solution: slow (linear) convergence")
}

fn hs027() -> TestProblem {
    fn f(x: &[f64]) -> f64 {
        0.01 * (x[0] - 1.0).powi(2) + (x[1] - x[0] * x[0]).powi(2)
    }
    fn grad(x: &[f64], g: &mut [f64]) {
        g[0] = 0.02 * (x[0] - 1.0) - 4.0 * x[0] * (x[1] - x[0] * x[0]);
        g[1] = 2.0 * (x[1] - x[0] * x[0]);
        g[2] = 0.0;
    }
    fn g(x: &[f64], c: &mut [f64]) {
        c[0] = x[0] + x[2] * x[2] + 1.0;
    }
    fn jac(x: &[f64], j: &mut Jac) {
        j.set(0, 0, 1.0);
        j.set(0, 2, 2.0 * x[2]);
    }
    fn hess(x: &[f64], s: f64, l: &[f64], h: &mut Hess) {
        h.add(0, 0, s * (0.02 - 4.0 * x[1] + 12.0 * x[0] * x[0]));
        h.add(1, 0, -4.0 * s * x[0]);
        h.add(1, 1, 2.0 * s);
        h.add(2, 2, 2.0 * l[0]);
    }
    let spec = equalities(vec![2.0, 2.0, 2.0], 1, f, grad, g, jac, hess);
    TestProblem::optimum(
        "hs027",
        Category::Equality,
        spec,
        0.04,
        Some(&[-1.0, 1.0, 0.0]),
    )
}

pub fn hs028_f(x: &[f64]) -> f64 {
    (x[0] + x[1]).powi(2) + (x[1] + x[2]).powi(2)
}
pub fn hs028_grad(x: &[f64], g: &mut [f64]) {
    g[0] = 2.0 * (x[0] + x[1]);
    g[1] = 2.0 * (x[0] + x[1]) + 2.0 * (x[1] + x[2]);
    g[2] = 2.0 * (x[1] + x[2]);
}
/// The Hessian of HS28's objective (its constraints are linear).
pub fn hs028_hess(_: &[f64], s: f64, _: &[f64], h: &mut Hess) {
    h.add(0, 0, 2.0 * s);
    h.add(1, 0, 2.0 * s);
    h.add(1, 1, 4.0 * s);
    h.add(2, 1, 2.0 * s);
    h.add(2, 2, 2.0 * s);
}
pub const HS028_X0: [f64; 3] = [-4.0, 1.0, 1.0];
pub const HS028_XSTAR: [f64; 3] = [0.5, -0.5, 0.5];

fn hs028() -> TestProblem {
    fn g(x: &[f64], c: &mut [f64]) {
        c[0] = x[0] + 2.0 * x[1] + 3.0 * x[2] - 1.0;
    }
    fn jac(_: &[f64], j: &mut Jac) {
        j.set(0, 0, 1.0);
        j.set(0, 1, 2.0);
        j.set(0, 2, 3.0);
    }
    let spec = equalities(
        HS028_X0.to_vec(),
        1,
        hs028_f,
        hs028_grad,
        g,
        jac,
        hs028_hess,
    );
    TestProblem::optimum("hs028", Category::Equality, spec, 0.0, Some(&HS028_XSTAR))
}

fn hs039() -> TestProblem {
    fn f(x: &[f64]) -> f64 {
        -x[0]
    }
    fn grad(_: &[f64], g: &mut [f64]) {
        g.copy_from_slice(&[-1.0, 0.0, 0.0, 0.0]);
    }
    fn g(x: &[f64], c: &mut [f64]) {
        c[0] = x[1] - x[0].powi(3) - x[2] * x[2];
        c[1] = x[0] * x[0] - x[1] - x[3] * x[3];
    }
    fn jac(x: &[f64], j: &mut Jac) {
        j.set(0, 0, -3.0 * x[0] * x[0]);
        j.set(0, 1, 1.0);
        j.set(0, 2, -2.0 * x[2]);
        j.set(1, 0, 2.0 * x[0]);
        j.set(1, 1, -1.0);
        j.set(1, 3, -2.0 * x[3]);
    }
    fn hess(x: &[f64], _: f64, l: &[f64], h: &mut Hess) {
        h.add(0, 0, -6.0 * x[0] * l[0] + 2.0 * l[1]);
        h.add(2, 2, -2.0 * l[0]);
        h.add(3, 3, -2.0 * l[1]);
    }
    let spec = equalities(vec![2.0; 4], 2, f, grad, g, jac, hess);
    TestProblem::optimum(
        "hs039",
        Category::Equality,
        spec,
        -1.0,
        Some(&[1.0, 1.0, 0.0, 0.0]),
    )
}

fn hs040() -> TestProblem {
    fn f(x: &[f64]) -> f64 {
        -x[0] * x[1] * x[2] * x[3]
    }
    fn grad(x: &[f64], g: &mut [f64]) {
        g[0] = -x[1] * x[2] * x[3];
        g[1] = -x[0] * x[2] * x[3];
        g[2] = -x[0] * x[1] * x[3];
        g[3] = -x[0] * x[1] * x[2];
    }
    fn g(x: &[f64], c: &mut [f64]) {
        c[0] = x[0].powi(3) + x[1] * x[1] - 1.0;
        c[1] = x[0] * x[0] * x[3] - x[2];
        c[2] = x[3] * x[3] - x[1];
    }
    fn jac(x: &[f64], j: &mut Jac) {
        j.set(0, 0, 3.0 * x[0] * x[0]);
        j.set(0, 1, 2.0 * x[1]);
        j.set(1, 0, 2.0 * x[0] * x[3]);
        j.set(1, 2, -1.0);
        j.set(1, 3, x[0] * x[0]);
        j.set(2, 1, -1.0);
        j.set(2, 3, 2.0 * x[3]);
    }
    fn hess(x: &[f64], s: f64, l: &[f64], h: &mut Hess) {
        h.add(1, 0, -s * x[2] * x[3]);
        h.add(2, 0, -s * x[1] * x[3]);
        h.add(3, 0, -s * x[1] * x[2] + l[1] * 2.0 * x[0]);
        h.add(2, 1, -s * x[0] * x[3]);
        h.add(3, 1, -s * x[0] * x[2]);
        h.add(3, 2, -s * x[0] * x[1]);
        h.add(0, 0, l[0] * 6.0 * x[0] + l[1] * 2.0 * x[3]);
        h.add(1, 1, l[0] * 2.0);
        h.add(3, 3, l[2] * 2.0);
    }
    let spec = equalities(vec![0.8; 4], 3, f, grad, g, jac, hess);
    let x = [
        2f64.powf(-1.0 / 3.0),
        2f64.powf(-0.5),
        2f64.powf(-11.0 / 12.0),
        2f64.powf(-0.25),
    ];
    TestProblem::optimum("hs040", Category::Equality, spec, -0.25, Some(&x))
}

/// Quartic and sextic terms make the solution degenerate: x converges slowly.
fn hs046() -> TestProblem {
    fn f(x: &[f64]) -> f64 {
        (x[0] - x[1]).powi(2) + (x[2] - 1.0).powi(2) + (x[3] - 1.0).powi(4) + (x[4] - 1.0).powi(6)
    }
    fn grad(x: &[f64], g: &mut [f64]) {
        g[0] = 2.0 * (x[0] - x[1]);
        g[1] = -2.0 * (x[0] - x[1]);
        g[2] = 2.0 * (x[2] - 1.0);
        g[3] = 4.0 * (x[3] - 1.0).powi(3);
        g[4] = 6.0 * (x[4] - 1.0).powi(5);
    }
    fn g(x: &[f64], c: &mut [f64]) {
        c[0] = x[0] * x[0] * x[3] + (x[3] - x[4]).sin() - 1.0;
        c[1] = x[1] + x[2].powi(4) * x[3] * x[3] - 2.0;
    }
    fn jac(x: &[f64], j: &mut Jac) {
        let c = (x[3] - x[4]).cos();
        j.set(0, 0, 2.0 * x[0] * x[3]);
        j.set(0, 3, x[0] * x[0] + c);
        j.set(0, 4, -c);
        j.set(1, 1, 1.0);
        j.set(1, 2, 4.0 * x[2].powi(3) * x[3] * x[3]);
        j.set(1, 3, 2.0 * x[2].powi(4) * x[3]);
    }
    fn hess(x: &[f64], s: f64, l: &[f64], h: &mut Hess) {
        let sn = (x[3] - x[4]).sin();
        h.add(0, 0, 2.0 * s + l[0] * 2.0 * x[3]);
        h.add(1, 0, -2.0 * s);
        h.add(1, 1, 2.0 * s);
        h.add(2, 2, 2.0 * s + l[1] * 12.0 * x[2] * x[2] * x[3] * x[3]);
        h.add(
            3,
            3,
            s * 12.0 * (x[3] - 1.0).powi(2) - l[0] * sn + l[1] * 2.0 * x[2].powi(4),
        );
        h.add(4, 4, s * 30.0 * (x[4] - 1.0).powi(4) - l[0] * sn);
        h.add(3, 0, l[0] * 2.0 * x[0]);
        h.add(4, 3, l[0] * sn);
        h.add(3, 2, l[1] * 8.0 * x[2].powi(3) * x[3]);
    }
    let x0 = vec![0.5 * 2f64.sqrt(), 1.75, 0.5, 2.0, 2.0];
    let spec = equalities(x0, 2, f, grad, g, jac, hess);
    TestProblem::optimum("hs046", Category::Equality, spec, 0.0, Some(&[1.0; 5]))
        .tolerance(1e-6, 0.1)
        .note("f is flat to sixth order in x5 at the solution: x is accurate only to ~1e-1")
}

fn hs048() -> TestProblem {
    fn f(x: &[f64]) -> f64 {
        (x[0] - 1.0).powi(2) + (x[1] - x[2]).powi(2) + (x[3] - x[4]).powi(2)
    }
    fn grad(x: &[f64], g: &mut [f64]) {
        g[0] = 2.0 * (x[0] - 1.0);
        g[1] = 2.0 * (x[1] - x[2]);
        g[2] = -2.0 * (x[1] - x[2]);
        g[3] = 2.0 * (x[3] - x[4]);
        g[4] = -2.0 * (x[3] - x[4]);
    }
    fn g(x: &[f64], c: &mut [f64]) {
        c[0] = x.iter().sum::<f64>() - 5.0;
        c[1] = x[2] - 2.0 * (x[3] + x[4]) + 3.0;
    }
    fn jac(_: &[f64], j: &mut Jac) {
        for i in 0..5 {
            j.set(0, i, 1.0);
        }
        j.set(1, 2, 1.0);
        j.set(1, 3, -2.0);
        j.set(1, 4, -2.0);
    }
    fn hess(_: &[f64], s: f64, _: &[f64], h: &mut Hess) {
        for i in 0..5 {
            h.add(i, i, 2.0 * s);
        }
        h.add(2, 1, -2.0 * s);
        h.add(4, 3, -2.0 * s);
    }
    let spec = equalities(vec![3.0, 5.0, -3.0, 2.0, -2.0], 2, f, grad, g, jac, hess);
    TestProblem::optimum("hs048", Category::Equality, spec, 0.0, Some(&[1.0; 5]))
}

fn hs051() -> TestProblem {
    fn f(x: &[f64]) -> f64 {
        (x[0] - x[1]).powi(2)
            + (x[1] + x[2] - 2.0).powi(2)
            + (x[3] - 1.0).powi(2)
            + (x[4] - 1.0).powi(2)
    }
    fn grad(x: &[f64], g: &mut [f64]) {
        let a = 2.0 * (x[0] - x[1]);
        let b = 2.0 * (x[1] + x[2] - 2.0);
        g[0] = a;
        g[1] = -a + b;
        g[2] = b;
        g[3] = 2.0 * (x[3] - 1.0);
        g[4] = 2.0 * (x[4] - 1.0);
    }
    fn g(x: &[f64], c: &mut [f64]) {
        c[0] = x[0] + 3.0 * x[1] - 4.0;
        c[1] = x[2] + x[3] - 2.0 * x[4];
        c[2] = x[1] - x[4];
    }
    fn jac(_: &[f64], j: &mut Jac) {
        j.set(0, 0, 1.0);
        j.set(0, 1, 3.0);
        j.set(1, 2, 1.0);
        j.set(1, 3, 1.0);
        j.set(1, 4, -2.0);
        j.set(2, 1, 1.0);
        j.set(2, 4, -1.0);
    }
    fn hess(_: &[f64], s: f64, _: &[f64], h: &mut Hess) {
        h.add(0, 0, 2.0 * s);
        h.add(1, 0, -2.0 * s);
        h.add(1, 1, 4.0 * s);
        h.add(2, 1, 2.0 * s);
        h.add(2, 2, 2.0 * s);
        h.add(3, 3, 2.0 * s);
        h.add(4, 4, 2.0 * s);
    }
    let spec = equalities(vec![2.5, 0.5, 2.0, -1.0, 0.5], 3, f, grad, g, jac, hess);
    TestProblem::optimum("hs051", Category::Equality, spec, 0.0, Some(&[1.0; 5]))
}
