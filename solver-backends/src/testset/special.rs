//! Degenerate, non-convex and infeasible problems.

use super::dense::{DenseSpec, Hess, Jac};
use super::hs_equality::{HS028_X0, HS028_XSTAR, hs028_f, hs028_grad, hs028_hess};
use super::hs_inequality::spec;
use super::{Category, INF, TestProblem};

pub fn problems() -> Vec<TestProblem> {
    vec![
        hs013(),
        hs028_redundant(),
        zero_multipliers(),
        six_hump_camel(),
        infeasible_disk_halfplane(),
        infeasible_sum_of_squares(),
        infeasible_box_equality(),
    ]
}

/// Kuhn and Tucker's example: at x* = (1, 0) the constraint gradients of
/// `(1 - x1)^3 - x2 >= 0` and `x2 >= 0` are parallel, no multipliers exist (LICQ and
/// MFCQ fail), so solvers converge slowly and to loose accuracy.
fn hs013() -> TestProblem {
    fn f(x: &[f64]) -> f64 {
        (x[0] - 2.0).powi(2) + x[1] * x[1]
    }
    fn grad(x: &[f64], g: &mut [f64]) {
        g[0] = 2.0 * (x[0] - 2.0);
        g[1] = 2.0 * x[1];
    }
    fn g(x: &[f64], c: &mut [f64]) {
        c[0] = (1.0 - x[0]).powi(3) - x[1];
    }
    fn jac(x: &[f64], j: &mut Jac) {
        j.set(0, 0, -3.0 * (1.0 - x[0]).powi(2));
        j.set(0, 1, -1.0);
    }
    fn hess(x: &[f64], s: f64, l: &[f64], h: &mut Hess) {
        h.add(0, 0, 2.0 * s + l[0] * 6.0 * (1.0 - x[0]));
        h.add(1, 1, 2.0 * s);
    }
    let spec = spec(
        vec![0.0, 0.0],
        vec![INF, INF],
        vec![0.0],
        vec![INF],
        vec![-2.0, -2.0],
        f,
        grad,
        g,
        jac,
        hess,
    );
    TestProblem::optimum("hs013", Category::Degenerate, spec, 1.0, Some(&[1.0, 0.0]))
        .tolerance(1e-2, 2e-2)
        .note("no KKT point: multipliers diverge; accepted to 1e-2")
}

/// HS28 with its constraint given three times (once scaled by 2): the Jacobian has rank 1
/// everywhere, so LICQ fails but the problem is consistent.
fn hs028_redundant() -> TestProblem {
    fn g(x: &[f64], c: &mut [f64]) {
        let row = x[0] + 2.0 * x[1] + 3.0 * x[2];
        c[0] = row - 1.0;
        c[1] = row - 1.0;
        c[2] = 2.0 * row - 2.0;
    }
    fn jac(_: &[f64], j: &mut Jac) {
        for (r, scale) in [(0, 1.0), (1, 1.0), (2, 2.0)] {
            j.set(r, 0, scale);
            j.set(r, 1, 2.0 * scale);
            j.set(r, 2, 3.0 * scale);
        }
    }
    let spec = DenseSpec {
        x_l: vec![-INF; 3],
        x_u: vec![INF; 3],
        g_l: vec![0.0; 3],
        g_u: vec![0.0; 3],
        x0: HS028_X0.to_vec(),
        f: hs028_f,
        grad: hs028_grad,
        g,
        jac,
        hess: hs028_hess,
    };
    TestProblem::optimum(
        "hs028_redundant",
        Category::Degenerate,
        spec,
        0.0,
        Some(&HS028_XSTAR),
    )
    .note("redundant equalities: rank-deficient Jacobian, multipliers not unique")
}

/// `min x1^2 + (x2 - 1)^2` s.t. `x1 + x2 <= 1`, `x1 >= 0`, `x2 <= 1`: at x* = (0, 1) the
/// row and both bounds are active with zero multipliers (strict complementarity fails).
fn zero_multipliers() -> TestProblem {
    fn f(x: &[f64]) -> f64 {
        x[0] * x[0] + (x[1] - 1.0).powi(2)
    }
    fn grad(x: &[f64], g: &mut [f64]) {
        g[0] = 2.0 * x[0];
        g[1] = 2.0 * (x[1] - 1.0);
    }
    fn g(x: &[f64], c: &mut [f64]) {
        c[0] = x[0] + x[1];
    }
    fn jac(_: &[f64], j: &mut Jac) {
        j.set(0, 0, 1.0);
        j.set(0, 1, 1.0);
    }
    fn hess(_: &[f64], s: f64, _: &[f64], h: &mut Hess) {
        h.add(0, 0, 2.0 * s);
        h.add(1, 1, 2.0 * s);
    }
    let spec = spec(
        vec![0.0, -INF],
        vec![INF, 1.0],
        vec![-INF],
        vec![1.0],
        vec![0.5, 0.2],
        f,
        grad,
        g,
        jac,
        hess,
    );
    TestProblem::optimum(
        "zero_multipliers",
        Category::Degenerate,
        spec,
        0.0,
        Some(&[0.0, 1.0]),
    )
    .tolerance(1e-6, 1e-3)
    .note("strict complementarity fails: all active constraints have zero multipliers")
}

/// The six-hump camel back function on a box: six local minima (global f = -1.0316 at
/// (0.0898, -0.7127) and its mirror). From (1.6, -0.9) a local method must stop at the
/// local minimum (1.7036, -0.7961), f = -0.21546, computed here by Newton's method.
fn six_hump_camel() -> TestProblem {
    fn f(x: &[f64]) -> f64 {
        let (a, b) = (x[0], x[1]);
        4.0 * a * a - 2.1 * a.powi(4) + a.powi(6) / 3.0 + a * b - 4.0 * b * b + 4.0 * b.powi(4)
    }
    fn grad(x: &[f64], g: &mut [f64]) {
        let (a, b) = (x[0], x[1]);
        g[0] = 8.0 * a - 8.4 * a.powi(3) + 2.0 * a.powi(5) + b;
        g[1] = a - 8.0 * b + 16.0 * b.powi(3);
    }
    fn hess(x: &[f64], s: f64, _: &[f64], h: &mut Hess) {
        let (a, b) = (x[0], x[1]);
        h.add(0, 0, s * (8.0 - 25.2 * a * a + 10.0 * a.powi(4)));
        h.add(1, 0, s);
        h.add(1, 1, s * (-8.0 + 48.0 * b * b));
    }
    let spec = DenseSpec {
        x_l: vec![-3.0, -2.0],
        x_u: vec![3.0, 2.0],
        g_l: vec![],
        g_u: vec![],
        x0: vec![1.6, -0.9],
        f,
        grad,
        g: super::dense::no_g,
        jac: super::dense::no_jac,
        hess,
    };
    TestProblem::optimum(
        "six_hump_camel",
        Category::NonConvex,
        spec,
        -0.215_463_824_383_717_7,
        Some(&[1.703_606_714_969_980_5, -0.796_083_568_672_625_1]),
    )
    .note("expected: the local minimum nearest the start, not the global one (-1.0316)")
}

/// `x1^2 + x2^2 <= 1` and `x1 + x2 >= 3`: the disk and the half-plane do not meet.
fn infeasible_disk_halfplane() -> TestProblem {
    fn f(x: &[f64]) -> f64 {
        x[0] + 2.0 * x[1]
    }
    fn grad(_: &[f64], g: &mut [f64]) {
        g.copy_from_slice(&[1.0, 2.0]);
    }
    fn g(x: &[f64], c: &mut [f64]) {
        c[0] = x[0] * x[0] + x[1] * x[1];
        c[1] = x[0] + x[1];
    }
    fn jac(x: &[f64], j: &mut Jac) {
        j.set(0, 0, 2.0 * x[0]);
        j.set(0, 1, 2.0 * x[1]);
        j.set(1, 0, 1.0);
        j.set(1, 1, 1.0);
    }
    fn hess(_: &[f64], _: f64, l: &[f64], h: &mut Hess) {
        h.add(0, 0, 2.0 * l[0]);
        h.add(1, 1, 2.0 * l[0]);
    }
    let spec = spec(
        vec![-INF; 2],
        vec![INF; 2],
        vec![-INF, 3.0],
        vec![1.0, INF],
        vec![0.0, 0.0],
        f,
        grad,
        g,
        jac,
        hess,
    );
    TestProblem::infeasible(
        "infeasible_disk_halfplane",
        spec,
        "convex: globally infeasible",
    )
}

/// `x1^2 + x2^2 + 1 = 0` has no real solution; the violation is least at x = 0, where the
/// constraint gradient vanishes.
fn infeasible_sum_of_squares() -> TestProblem {
    fn f(x: &[f64]) -> f64 {
        (x[0] - 1.0).powi(2) + (x[1] - 2.0).powi(2)
    }
    fn grad(x: &[f64], g: &mut [f64]) {
        g[0] = 2.0 * (x[0] - 1.0);
        g[1] = 2.0 * (x[1] - 2.0);
    }
    fn g(x: &[f64], c: &mut [f64]) {
        c[0] = x[0] * x[0] + x[1] * x[1] + 1.0;
    }
    fn jac(x: &[f64], j: &mut Jac) {
        j.set(0, 0, 2.0 * x[0]);
        j.set(0, 1, 2.0 * x[1]);
    }
    fn hess(_: &[f64], s: f64, l: &[f64], h: &mut Hess) {
        h.add(0, 0, 2.0 * s + 2.0 * l[0]);
        h.add(1, 1, 2.0 * s + 2.0 * l[0]);
    }
    let spec = spec(
        vec![-INF; 2],
        vec![INF; 2],
        vec![0.0],
        vec![0.0],
        vec![1.0, 1.0],
        f,
        grad,
        g,
        jac,
        hess,
    );
    TestProblem::infeasible(
        "infeasible_sum_of_squares",
        spec,
        "an equality with no real root",
    )
}

/// `x1 + x2 = 5` with `0 <= x <= 1`: the bounds allow at most 2.
fn infeasible_box_equality() -> TestProblem {
    fn f(x: &[f64]) -> f64 {
        x[0] * x[0] + x[1] * x[1]
    }
    fn grad(x: &[f64], g: &mut [f64]) {
        g[0] = 2.0 * x[0];
        g[1] = 2.0 * x[1];
    }
    fn g(x: &[f64], c: &mut [f64]) {
        c[0] = x[0] + x[1];
    }
    fn jac(_: &[f64], j: &mut Jac) {
        j.set(0, 0, 1.0);
        j.set(0, 1, 1.0);
    }
    fn hess(_: &[f64], s: f64, _: &[f64], h: &mut Hess) {
        h.add(0, 0, 2.0 * s);
        h.add(1, 1, 2.0 * s);
    }
    let spec = spec(
        vec![0.0; 2],
        vec![1.0; 2],
        vec![5.0],
        vec![5.0],
        vec![0.5, 0.5],
        f,
        grad,
        g,
        jac,
        hess,
    );
    TestProblem::infeasible(
        "infeasible_box_equality",
        spec,
        "a linear equality outside the box",
    )
}
