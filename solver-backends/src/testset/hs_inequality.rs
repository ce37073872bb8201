//! Problems with inequality rows (and some equalities and bounds): HS071 and friends.

use super::dense::{DenseSpec, Hess, HessianFn, Jac, JacobianFn, ObjectiveFn, VectorFn};
use super::hs_unconstrained::{rosenbrock, rosenbrock_grad, rosenbrock_hess};
use super::{Category, INF, TestProblem};

pub fn problems() -> Vec<TestProblem> {
    vec![
        hs071(),
        hs010(),
        hs011(),
        hs012(),
        hs014(),
        hs015(),
        hs018(),
        hs021(),
        hs022(),
        hs023(),
        hs035(),
        hs043(),
        hs065(),
        hs076(),
    ]
}

/// Bounds `x_l, x_u` and rows `g_l <= g(x) <= g_u`.
#[allow(clippy::too_many_arguments)]
pub fn spec(
    x_l: Vec<f64>,
    x_u: Vec<f64>,
    g_l: Vec<f64>,
    g_u: Vec<f64>,
    x0: Vec<f64>,
    f: ObjectiveFn,
    grad: VectorFn,
    g: VectorFn,
    jac: JacobianFn,
    hess: HessianFn,
) -> DenseSpec {
    DenseSpec {
        x_l,
        x_u,
        g_l,
        g_u,
        x0,
        f,
        grad,
        g,
        jac,
        hess,
    }
}

/// `g(x) >= 0` for all `m` rows, free variables.
fn nonneg_rows(x0: Vec<f64>, m: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) {
    let n = x0.len();
    (vec![-INF; n], vec![INF; n], vec![0.0; m], vec![INF; m], x0)
}

/// The Ipopt tutorial problem (HS71): `min x1 x4 (x1 + x2 + x3) + x3` with a product
/// inequality, a sphere equality and box bounds.
fn hs071() -> TestProblem {
    fn f(x: &[f64]) -> f64 {
        x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2]
    }
    fn grad(x: &[f64], g: &mut [f64]) {
        g[0] = x[3] * (2.0 * x[0] + x[1] + x[2]);
        g[1] = x[0] * x[3];
        g[2] = x[0] * x[3] + 1.0;
        g[3] = x[0] * (x[0] + x[1] + x[2]);
    }
    fn g(x: &[f64], c: &mut [f64]) {
        c[0] = x[0] * x[1] * x[2] * x[3];
        c[1] = x.iter().map(|v| v * v).sum();
    }
    fn jac(x: &[f64], j: &mut Jac) {
        j.set(0, 0, x[1] * x[2] * x[3]);
        j.set(0, 1, x[0] * x[2] * x[3]);
        j.set(0, 2, x[0] * x[1] * x[3]);
        j.set(0, 3, x[0] * x[1] * x[2]);
        for i in 0..4 {
            j.set(1, i, 2.0 * x[i]);
        }
    }
    fn hess(x: &[f64], s: f64, l: &[f64], h: &mut Hess) {
        h.add(0, 0, s * 2.0 * x[3]);
        h.add(1, 0, s * x[3] + l[0] * x[2] * x[3]);
        h.add(2, 0, s * x[3] + l[0] * x[1] * x[3]);
        h.add(3, 0, s * (2.0 * x[0] + x[1] + x[2]) + l[0] * x[1] * x[2]);
        h.add(2, 1, l[0] * x[0] * x[3]);
        h.add(3, 1, s * x[0] + l[0] * x[0] * x[2]);
        h.add(3, 2, s * x[0] + l[0] * x[0] * x[1]);
        for i in 0..4 {
            h.add(i, i, 2.0 * l[1]);
        }
    }
    let spec = spec(
        vec![1.0; 4],
        vec![5.0; 4],
        vec![25.0, 40.0],
        vec![INF, 40.0],
        vec![1.0, 5.0, 5.0, 1.0],
        f,
        grad,
        g,
        jac,
        hess,
    );
    TestProblem::optimum(
        "hs071",
        Category::Inequality,
        spec,
        17.014_017_3,
        Some(&[1.0, 4.742_999_63, 3.821_149_98, 1.379_408_29]),
    )
}

fn hs010() -> TestProblem {
    fn f(x: &[f64]) -> f64 {
        x[0] - x[1]
    }
    fn grad(_: &[f64], g: &mut [f64]) {
        g.copy_from_slice(&[1.0, -1.0]);
    }
    fn g(x: &[f64], c: &mut [f64]) {
        c[0] = -3.0 * x[0] * x[0] + 2.0 * x[0] * x[1] - x[1] * x[1] + 1.0;
    }
    fn jac(x: &[f64], j: &mut Jac) {
        j.set(0, 0, -6.0 * x[0] + 2.0 * x[1]);
        j.set(0, 1, 2.0 * x[0] - 2.0 * x[1]);
    }
    fn hess(_: &[f64], _: f64, l: &[f64], h: &mut Hess) {
        h.add(0, 0, -6.0 * l[0]);
        h.add(1, 0, 2.0 * l[0]);
        h.add(1, 1, -2.0 * l[0]);
    }
    let (xl, xu, gl, gu, x0) = nonneg_rows(vec![-10.0, 10.0], 1);
    let spec = spec(xl, xu, gl, gu, x0, f, grad, g, jac, hess);
    TestProblem::optimum("hs010", Category::Inequality, spec, -1.0, Some(&[0.0, 1.0]))
}

fn hs011() -> TestProblem {
    fn f(x: &[f64]) -> f64 {
        (x[0] - 5.0).powi(2) + x[1] * x[1] - 25.0
    }
    fn grad(x: &[f64], g: &mut [f64]) {
        g[0] = 2.0 * (x[0] - 5.0);
        g[1] = 2.0 * x[1];
    }
    fn g(x: &[f64], c: &mut [f64]) {
        c[0] = -x[0] * x[0] + x[1];
    }
    fn jac(x: &[f64], j: &mut Jac) {
        j.set(0, 0, -2.0 * x[0]);
        j.set(0, 1, 1.0);
    }
    fn hess(_: &[f64], s: f64, l: &[f64], h: &mut Hess) {
        h.add(0, 0, 2.0 * s - 2.0 * l[0]);
        h.add(1, 1, 2.0 * s);
    }
    let (xl, xu, gl, gu, x0) = nonneg_rows(vec![4.9, 0.1], 1);
    let spec = spec(xl, xu, gl, gu, x0, f, grad, g, jac, hess);
    // x1* solves 2 x1^3 + x1 - 5 = 0 (Newton, to machine precision); x2* = x1*^2.
    let x1: f64 = 1.234_772_825_053_297;
    TestProblem::optimum(
        "hs011",
        Category::Inequality,
        spec,
        -8.498_464_223_154_677,
        Some(&[x1, x1 * x1]),
    )
}

fn hs012() -> TestProblem {
    fn f(x: &[f64]) -> f64 {
        0.5 * x[0] * x[0] + x[1] * x[1] - x[0] * x[1] - 7.0 * x[0] - 7.0 * x[1]
    }
    fn grad(x: &[f64], g: &mut [f64]) {
        g[0] = x[0] - x[1] - 7.0;
        g[1] = 2.0 * x[1] - x[0] - 7.0;
    }
    fn g(x: &[f64], c: &mut [f64]) {
        c[0] = 25.0 - 4.0 * x[0] * x[0] - x[1] * x[1];
    }
    fn jac(x: &[f64], j: &mut Jac) {
        j.set(0, 0, -8.0 * x[0]);
        j.set(0, 1, -2.0 * x[1]);
    }
    fn hess(_: &[f64], s: f64, l: &[f64], h: &mut Hess) {
        h.add(0, 0, s - 8.0 * l[0]);
        h.add(1, 0, -s);
        h.add(1, 1, 2.0 * s - 2.0 * l[0]);
    }
    let (xl, xu, gl, gu, x0) = nonneg_rows(vec![0.0, 0.0], 1);
    let spec = spec(xl, xu, gl, gu, x0, f, grad, g, jac, hess);
    TestProblem::optimum(
        "hs012",
        Category::Inequality,
        spec,
        -30.0,
        Some(&[2.0, 3.0]),
    )
}

/// One equality and one inequality.
fn hs014() -> TestProblem {
    fn f(x: &[f64]) -> f64 {
        (x[0] - 2.0).powi(2) + (x[1] - 1.0).powi(2)
    }
    fn grad(x: &[f64], g: &mut [f64]) {
        g[0] = 2.0 * (x[0] - 2.0);
        g[1] = 2.0 * (x[1] - 1.0);
    }
    fn g(x: &[f64], c: &mut [f64]) {
        c[0] = x[0] - 2.0 * x[1] + 1.0;
        c[1] = -0.25 * x[0] * x[0] - x[1] * x[1] + 1.0;
    }
    fn jac(x: &[f64], j: &mut Jac) {
        j.set(0, 0, 1.0);
        j.set(0, 1, -2.0);
        j.set(1, 0, -0.5 * x[0]);
        j.set(1, 1, -2.0 * x[1]);
    }
    fn hess(_: &[f64], s: f64, l: &[f64], h: &mut Hess) {
        h.add(0, 0, 2.0 * s - 0.5 * l[1]);
        h.add(1, 1, 2.0 * s - 2.0 * l[1]);
    }
    let spec = spec(
        vec![-INF; 2],
        vec![INF; 2],
        vec![0.0, 0.0],
        vec![0.0, INF],
        vec![2.0, 2.0],
        f,
        grad,
        g,
        jac,
        hess,
    );
    let r7 = 7f64.sqrt();
    TestProblem::optimum(
        "hs014",
        Category::Inequality,
        spec,
        9.0 - 2.875 * r7,
        Some(&[0.5 * (r7 - 1.0), 0.25 * (r7 + 1.0)]),
    )
}

fn hs015() -> TestProblem {
    fn g(x: &[f64], c: &mut [f64]) {
        c[0] = x[0] * x[1] - 1.0;
        c[1] = x[0] + x[1] * x[1];
    }
    fn jac(x: &[f64], j: &mut Jac) {
        j.set(0, 0, x[1]);
        j.set(0, 1, x[0]);
        j.set(1, 0, 1.0);
        j.set(1, 1, 2.0 * x[1]);
    }
    fn hess(x: &[f64], s: f64, l: &[f64], h: &mut Hess) {
        rosenbrock_hess(x, s, h);
        h.add(1, 0, l[0]);
        h.add(1, 1, 2.0 * l[1]);
    }
    let spec = spec(
        vec![-INF, -INF],
        vec![0.5, INF],
        vec![0.0, 0.0],
        vec![INF, INF],
        vec![-2.0, 1.0],
        rosenbrock,
        rosenbrock_grad,
        g,
        jac,
        hess,
    );
    TestProblem::optimum(
        "hs015",
        Category::Inequality,
        spec,
        306.5,
        Some(&[0.5, 2.0]),
    )
}

fn hs018() -> TestProblem {
    fn f(x: &[f64]) -> f64 {
        0.01 * x[0] * x[0] + x[1] * x[1]
    }
    fn grad(x: &[f64], g: &mut [f64]) {
        g[0] = 0.02 * x[0];
        g[1] = 2.0 * x[1];
    }
    fn g(x: &[f64], c: &mut [f64]) {
        c[0] = x[0] * x[1] - 25.0;
        c[1] = x[0] * x[0] + x[1] * x[1] - 25.0;
    }
    fn jac(x: &[f64], j: &mut Jac) {
        j.set(0, 0, x[1]);
        j.set(0, 1, x[0]);
        j.set(1, 0, 2.0 * x[0]);
        j.set(1, 1, 2.0 * x[1]);
    }
    fn hess(_: &[f64], s: f64, l: &[f64], h: &mut Hess) {
        h.add(0, 0, 0.02 * s + 2.0 * l[1]);
        h.add(1, 0, l[0]);
        h.add(1, 1, 2.0 * s + 2.0 * l[1]);
    }
    let spec = spec(
        vec![2.0, 0.0],
        vec![50.0, 50.0],
        vec![0.0, 0.0],
        vec![INF, INF],
        vec![2.0, 2.0],
        f,
        grad,
        g,
        jac,
        hess,
    );
    TestProblem::optimum(
        "hs018",
        Category::Inequality,
        spec,
        5.0,
        Some(&[250f64.sqrt(), 2.5f64.sqrt()]),
    )
}

fn hs021() -> TestProblem {
    fn f(x: &[f64]) -> f64 {
        0.01 * x[0] * x[0] + x[1] * x[1] - 100.0
    }
    fn grad(x: &[f64], g: &mut [f64]) {
        g[0] = 0.02 * x[0];
        g[1] = 2.0 * x[1];
    }
    fn g(x: &[f64], c: &mut [f64]) {
        c[0] = 10.0 * x[0] - x[1] - 10.0;
    }
    fn jac(_: &[f64], j: &mut Jac) {
        j.set(0, 0, 10.0);
        j.set(0, 1, -1.0);
    }
    fn hess(_: &[f64], s: f64, _: &[f64], h: &mut Hess) {
        h.add(0, 0, 0.02 * s);
        h.add(1, 1, 2.0 * s);
    }
    let spec = spec(
        vec![2.0, -50.0],
        vec![50.0, 50.0],
        vec![0.0],
        vec![INF],
        vec![-1.0, -1.0],
        f,
        grad,
        g,
        jac,
        hess,
    );
    TestProblem::optimum(
        "hs021",
        Category::Inequality,
        spec,
        -99.96,
        Some(&[2.0, 0.0]),
    )
}

fn hs022() -> TestProblem {
    fn f(x: &[f64]) -> f64 {
        (x[0] - 2.0).powi(2) + (x[1] - 1.0).powi(2)
    }
    fn grad(x: &[f64], g: &mut [f64]) {
        g[0] = 2.0 * (x[0] - 2.0);
        g[1] = 2.0 * (x[1] - 1.0);
    }
    fn g(x: &[f64], c: &mut [f64]) {
        c[0] = -x[0] - x[1] + 2.0;
        c[1] = -x[0] * x[0] + x[1];
    }
    fn jac(x: &[f64], j: &mut Jac) {
        j.set(0, 0, -1.0);
        j.set(0, 1, -1.0);
        j.set(1, 0, -2.0 * x[0]);
        j.set(1, 1, 1.0);
    }
    fn hess(_: &[f64], s: f64, l: &[f64], h: &mut Hess) {
        h.add(0, 0, 2.0 * s - 2.0 * l[1]);
        h.add(1, 1, 2.0 * s);
    }
    let (xl, xu, gl, gu, x0) = nonneg_rows(vec![2.0, 2.0], 2);
    let spec = spec(xl, xu, gl, gu, x0, f, grad, g, jac, hess);
    TestProblem::optimum("hs022", Category::Inequality, spec, 1.0, Some(&[1.0, 1.0]))
}

/// Five inequalities, a non-convex feasible set.
fn hs023() -> TestProblem {
    fn f(x: &[f64]) -> f64 {
        x[0] * x[0] + x[1] * x[1]
    }
    fn grad(x: &[f64], g: &mut [f64]) {
        g[0] = 2.0 * x[0];
        g[1] = 2.0 * x[1];
    }
    fn g(x: &[f64], c: &mut [f64]) {
        c[0] = x[0] + x[1] - 1.0;
        c[1] = x[0] * x[0] + x[1] * x[1] - 1.0;
        c[2] = 9.0 * x[0] * x[0] + x[1] * x[1] - 9.0;
        c[3] = x[0] * x[0] - x[1];
        c[4] = x[1] * x[1] - x[0];
    }
    fn jac(x: &[f64], j: &mut Jac) {
        j.set(0, 0, 1.0);
        j.set(0, 1, 1.0);
        j.set(1, 0, 2.0 * x[0]);
        j.set(1, 1, 2.0 * x[1]);
        j.set(2, 0, 18.0 * x[0]);
        j.set(2, 1, 2.0 * x[1]);
        j.set(3, 0, 2.0 * x[0]);
        j.set(3, 1, -1.0);
        j.set(4, 0, -1.0);
        j.set(4, 1, 2.0 * x[1]);
    }
    fn hess(_: &[f64], s: f64, l: &[f64], h: &mut Hess) {
        h.add(0, 0, 2.0 * s + 2.0 * l[1] + 18.0 * l[2] + 2.0 * l[3]);
        h.add(1, 1, 2.0 * s + 2.0 * l[1] + 2.0 * l[2] + 2.0 * l[4]);
    }
    let spec = spec(
        vec![-50.0; 2],
        vec![50.0; 2],
        vec![0.0; 5],
        vec![INF; 5],
        vec![3.0, 1.0],
        f,
        grad,
        g,
        jac,
        hess,
    );
    TestProblem::optimum("hs023", Category::Inequality, spec, 2.0, Some(&[1.0, 1.0]))
}

/// A convex QP with one linear inequality and nonnegative variables.
fn hs035() -> TestProblem {
    fn f(x: &[f64]) -> f64 {
        9.0 - 8.0 * x[0] - 6.0 * x[1] - 4.0 * x[2]
            + 2.0 * x[0] * x[0]
            + 2.0 * x[1] * x[1]
            + x[2] * x[2]
            + 2.0 * x[0] * x[1]
            + 2.0 * x[0] * x[2]
    }
    fn grad(x: &[f64], g: &mut [f64]) {
        g[0] = -8.0 + 4.0 * x[0] + 2.0 * x[1] + 2.0 * x[2];
        g[1] = -6.0 + 4.0 * x[1] + 2.0 * x[0];
        g[2] = -4.0 + 2.0 * x[2] + 2.0 * x[0];
    }
    fn g(x: &[f64], c: &mut [f64]) {
        c[0] = 3.0 - x[0] - x[1] - 2.0 * x[2];
    }
    fn jac(_: &[f64], j: &mut Jac) {
        j.set(0, 0, -1.0);
        j.set(0, 1, -1.0);
        j.set(0, 2, -2.0);
    }
    fn hess(_: &[f64], s: f64, _: &[f64], h: &mut Hess) {
        h.add(0, 0, 4.0 * s);
        h.add(1, 0, 2.0 * s);
        h.add(1, 1, 4.0 * s);
        h.add(2, 0, 2.0 * s);
        h.add(2, 2, 2.0 * s);
    }
    let spec = spec(
        vec![0.0; 3],
        vec![INF; 3],
        vec![0.0],
        vec![INF],
        vec![0.5; 3],
        f,
        grad,
        g,
        jac,
        hess,
    );
    TestProblem::optimum(
        "hs035",
        Category::Inequality,
        spec,
        1.0 / 9.0,
        Some(&[4.0 / 3.0, 7.0 / 9.0, 4.0 / 9.0]),
    )
}

/// Rosen-Suzuki: three convex quadratic inequalities.
fn hs043() -> TestProblem {
    fn f(x: &[f64]) -> f64 {
        x[0] * x[0] + x[1] * x[1] + 2.0 * x[2] * x[2] + x[3] * x[3]
            - 5.0 * x[0]
            - 5.0 * x[1]
            - 21.0 * x[2]
            + 7.0 * x[3]
    }
    fn grad(x: &[f64], g: &mut [f64]) {
        g[0] = 2.0 * x[0] - 5.0;
        g[1] = 2.0 * x[1] - 5.0;
        g[2] = 4.0 * x[2] - 21.0;
        g[3] = 2.0 * x[3] + 7.0;
    }
    fn g(x: &[f64], c: &mut [f64]) {
        let sq: Vec<f64> = x.iter().map(|v| v * v).collect();
        c[0] = 8.0 - sq[0] - sq[1] - sq[2] - sq[3] - x[0] + x[1] - x[2] + x[3];
        c[1] = 10.0 - sq[0] - 2.0 * sq[1] - sq[2] - 2.0 * sq[3] + x[0] + x[3];
        c[2] = 5.0 - 2.0 * sq[0] - sq[1] - sq[2] - 2.0 * x[0] + x[1] + x[3];
    }
    fn jac(x: &[f64], j: &mut Jac) {
        let rows = [
            [
                -2.0 * x[0] - 1.0,
                -2.0 * x[1] + 1.0,
                -2.0 * x[2] - 1.0,
                -2.0 * x[3] + 1.0,
            ],
            [
                -2.0 * x[0] + 1.0,
                -4.0 * x[1],
                -2.0 * x[2],
                -4.0 * x[3] + 1.0,
            ],
            [-4.0 * x[0] - 2.0, -2.0 * x[1] + 1.0, -2.0 * x[2], 1.0],
        ];
        for (r, row) in rows.iter().enumerate() {
            for (c, &v) in row.iter().enumerate() {
                j.set(r, c, v);
            }
        }
    }
    fn hess(_: &[f64], s: f64, l: &[f64], h: &mut Hess) {
        let d2f = [2.0, 2.0, 4.0, 2.0];
        let d2g = [
            [-2.0, -2.0, -2.0, -2.0],
            [-2.0, -4.0, -2.0, -4.0],
            [-4.0, -2.0, -2.0, 0.0],
        ];
        for i in 0..4 {
            let v = s * d2f[i] + (0..3).map(|r| l[r] * d2g[r][i]).sum::<f64>();
            h.add(i, i, v);
        }
    }
    let (xl, xu, gl, gu, x0) = nonneg_rows(vec![0.0; 4], 3);
    let spec = spec(xl, xu, gl, gu, x0, f, grad, g, jac, hess);
    TestProblem::optimum(
        "hs043",
        Category::Inequality,
        spec,
        -44.0,
        Some(&[0.0, 1.0, 2.0, -1.0]),
    )
}

/// A ball constraint with box bounds; the start violates the bounds.
fn hs065() -> TestProblem {
    fn f(x: &[f64]) -> f64 {
        (x[0] - x[1]).powi(2) + (x[0] + x[1] - 10.0).powi(2) / 9.0 + (x[2] - 5.0).powi(2)
    }
    fn grad(x: &[f64], g: &mut [f64]) {
        let a = 2.0 * (x[0] - x[1]);
        let b = 2.0 * (x[0] + x[1] - 10.0) / 9.0;
        g[0] = a + b;
        g[1] = -a + b;
        g[2] = 2.0 * (x[2] - 5.0);
    }
    fn g(x: &[f64], c: &mut [f64]) {
        c[0] = 48.0 - x[0] * x[0] - x[1] * x[1] - x[2] * x[2];
    }
    fn jac(x: &[f64], j: &mut Jac) {
        for i in 0..3 {
            j.set(0, i, -2.0 * x[i]);
        }
    }
    fn hess(_: &[f64], s: f64, l: &[f64], h: &mut Hess) {
        h.add(0, 0, s * (2.0 + 2.0 / 9.0) - 2.0 * l[0]);
        h.add(1, 0, s * (-2.0 + 2.0 / 9.0));
        h.add(1, 1, s * (2.0 + 2.0 / 9.0) - 2.0 * l[0]);
        h.add(2, 2, 2.0 * s - 2.0 * l[0]);
    }
    let spec = spec(
        vec![-4.5, -4.5, -5.0],
        vec![4.5, 4.5, 5.0],
        vec![0.0],
        vec![INF],
        vec![-5.0, 5.0, 0.0],
        f,
        grad,
        g,
        jac,
        hess,
    );
    // By symmetry x1 = x2 = a with 2 a^2 + x3^2 = 48; minimised over x3 to 1e-9.
    let a = 3.650_461_720_231_599;
    TestProblem::optimum(
        "hs065",
        Category::Inequality,
        spec,
        0.953_528_856_8,
        Some(&[a, a, 4.620_417_563_191_396]),
    )
}

/// A convex QP whose solution has x3 = 0 at its bound: x* = (3, 23, 0, 6) / 11.
fn hs076() -> TestProblem {
    fn f(x: &[f64]) -> f64 {
        x[0] * x[0] + 0.5 * x[1] * x[1] + x[2] * x[2] + 0.5 * x[3] * x[3] - x[0] * x[2]
            + x[2] * x[3]
            - x[0]
            - 3.0 * x[1]
            + x[2]
            - x[3]
    }
    fn grad(x: &[f64], g: &mut [f64]) {
        g[0] = 2.0 * x[0] - x[2] - 1.0;
        g[1] = x[1] - 3.0;
        g[2] = 2.0 * x[2] - x[0] + x[3] + 1.0;
        g[3] = x[3] + x[2] - 1.0;
    }
    fn g(x: &[f64], c: &mut [f64]) {
        c[0] = 5.0 - x[0] - 2.0 * x[1] - x[2] - x[3];
        c[1] = 4.0 - 3.0 * x[0] - x[1] - 2.0 * x[2] + x[3];
        c[2] = x[1] + 4.0 * x[2] - 1.5;
    }
    fn jac(_: &[f64], j: &mut Jac) {
        let rows = [
            [-1.0, -2.0, -1.0, -1.0],
            [-3.0, -1.0, -2.0, 1.0],
            [0.0, 1.0, 4.0, 0.0],
        ];
        for (r, row) in rows.iter().enumerate() {
            for (c, &v) in row.iter().enumerate() {
                if v != 0.0 {
                    j.set(r, c, v);
                }
            }
        }
    }
    fn hess(_: &[f64], s: f64, _: &[f64], h: &mut Hess) {
        h.add(0, 0, 2.0 * s);
        h.add(1, 1, s);
        h.add(2, 0, -s);
        h.add(2, 2, 2.0 * s);
        h.add(3, 2, s);
        h.add(3, 3, s);
    }
    let spec = spec(
        vec![0.0; 4],
        vec![INF; 4],
        vec![0.0; 3],
        vec![INF; 3],
        vec![0.5; 4],
        f,
        grad,
        g,
        jac,
        hess,
    );
    TestProblem::optimum(
        "hs076",
        Category::Inequality,
        spec,
        -103.0 / 22.0,
        Some(&[3.0 / 11.0, 23.0 / 11.0, 0.0, 6.0 / 11.0]),
    )
}
