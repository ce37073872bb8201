//! Problems with variable bounds only (or none): HS1-HS5, HS38, HS45 and Beale's function.

use super::dense::{DenseSpec, Hess, no_g, no_jac};
use super::{Category, INF, TestProblem};
use std::f64::consts::PI;

pub fn problems() -> Vec<TestProblem> {
    vec![
        hs001(),
        hs002(),
        hs003(),
        hs004(),
        hs005(),
        hs038(),
        hs045(),
        beale(),
    ]
}

fn bounds_only(
    x_l: Vec<f64>,
    x_u: Vec<f64>,
    x0: Vec<f64>,
) -> impl FnOnce(super::dense::ObjectiveFn, super::dense::VectorFn, super::dense::HessianFn) -> DenseSpec
{
    move |f, grad, hess| DenseSpec {
        x_l,
        x_u,
        g_l: vec![],
        g_u: vec![],
        x0,
        f,
        grad,
        g: no_g,
        jac: no_jac,
        hess,
    }
}

/// Rosenbrock's function `100 (x2 - x1^2)^2 + (1 - x1)^2`, shared by HS1, HS2 and HS15.
pub fn rosenbrock(x: &[f64]) -> f64 {
    100.0 * (x[1] - x[0] * x[0]).powi(2) + (1.0 - x[0]).powi(2)
}
pub fn rosenbrock_grad(x: &[f64], g: &mut [f64]) {
    g[0] = -400.0 * x[0] * (x[1] - x[0] * x[0]) - 2.0 * (1.0 - x[0]);
    g[1] = 200.0 * (x[1] - x[0] * x[0]);
}
/// Adds `sigma * Hessian(rosenbrock)`.
pub fn rosenbrock_hess(x: &[f64], sigma: f64, h: &mut Hess) {
    h.add(0, 0, sigma * (1200.0 * x[0] * x[0] - 400.0 * x[1] + 2.0));
    h.add(1, 0, sigma * (-400.0 * x[0]));
    h.add(1, 1, sigma * 200.0);
}
fn rosenbrock_lagrangian(x: &[f64], sigma: f64, _: &[f64], h: &mut Hess) {
    rosenbrock_hess(x, sigma, h);
}

fn hs001() -> TestProblem {
    let spec = bounds_only(vec![-INF, -1.5], vec![INF, INF], vec![-2.0, 1.0])(
        rosenbrock,
        rosenbrock_grad,
        rosenbrock_lagrangian,
    );
    TestProblem::optimum("hs001", Category::BoundsOnly, spec, 0.0, Some(&[1.0, 1.0]))
}

fn hs002() -> TestProblem {
    let spec = bounds_only(vec![-INF, 1.5], vec![INF, INF], vec![-2.0, 1.0])(
        rosenbrock,
        rosenbrock_grad,
        rosenbrock_lagrangian,
    );
    // x1* solves -400 x1 (1.5 - x1^2) - 2 (1 - x1) = 0 (Newton, to machine precision).
    TestProblem::optimum(
        "hs002",
        Category::BoundsOnly,
        spec,
        0.050_426_187_893_607_075,
        Some(&[1.224_370_748_736_352_4, 1.5]),
    )
    .note("bound x2 >= 1.5 active; a second local minimum lies near x1 = -1.22 (f ~ 4.94)")
}

fn hs003() -> TestProblem {
    fn f(x: &[f64]) -> f64 {
        x[1] + 1e-5 * (x[1] - x[0]).powi(2)
    }
    fn grad(x: &[f64], g: &mut [f64]) {
        g[0] = -2e-5 * (x[1] - x[0]);
        g[1] = 1.0 + 2e-5 * (x[1] - x[0]);
    }
    fn hess(_: &[f64], sigma: f64, _: &[f64], h: &mut Hess) {
        h.add(0, 0, sigma * 2e-5);
        h.add(1, 0, -sigma * 2e-5);
        h.add(1, 1, sigma * 2e-5);
    }
    let spec = bounds_only(vec![-INF, 0.0], vec![INF, INF], vec![10.0, 1.0])(f, grad, hess);
    // The curvature in x1 is 2e-5: a dual tolerance of 1e-8 fixes x1 only to ~5e-4.
    TestProblem::optimum("hs003", Category::BoundsOnly, spec, 0.0, Some(&[0.0, 0.0]))
        .tolerance(1e-6, 1e-2)
        .note("very flat in x1 (curvature 2e-5)")
}

fn hs004() -> TestProblem {
    fn f(x: &[f64]) -> f64 {
        (x[0] + 1.0).powi(3) / 3.0 + x[1]
    }
    fn grad(x: &[f64], g: &mut [f64]) {
        g[0] = (x[0] + 1.0).powi(2);
        g[1] = 1.0;
    }
    fn hess(x: &[f64], sigma: f64, _: &[f64], h: &mut Hess) {
        h.add(0, 0, sigma * 2.0 * (x[0] + 1.0));
    }
    let spec = bounds_only(vec![1.0, 0.0], vec![INF, INF], vec![1.125, 0.125])(f, grad, hess);
    TestProblem::optimum(
        "hs004",
        Category::BoundsOnly,
        spec,
        8.0 / 3.0,
        Some(&[1.0, 0.0]),
    )
}

fn hs005() -> TestProblem {
    fn f(x: &[f64]) -> f64 {
        (x[0] + x[1]).sin() + (x[0] - x[1]).powi(2) - 1.5 * x[0] + 2.5 * x[1] + 1.0
    }
    fn grad(x: &[f64], g: &mut [f64]) {
        let c = (x[0] + x[1]).cos();
        g[0] = c + 2.0 * (x[0] - x[1]) - 1.5;
        g[1] = c - 2.0 * (x[0] - x[1]) + 2.5;
    }
    fn hess(x: &[f64], sigma: f64, _: &[f64], h: &mut Hess) {
        let s = (x[0] + x[1]).sin();
        h.add(0, 0, sigma * (2.0 - s));
        h.add(1, 0, sigma * (-2.0 - s));
        h.add(1, 1, sigma * (2.0 - s));
    }
    let spec = bounds_only(vec![-1.5, -3.0], vec![4.0, 3.0], vec![0.0, 0.0])(f, grad, hess);
    TestProblem::optimum(
        "hs005",
        Category::BoundsOnly,
        spec,
        -(3f64.sqrt()) / 2.0 - PI / 3.0,
        Some(&[0.5 - PI / 3.0, -0.5 - PI / 3.0]),
    )
}

/// Colville's (Wood's) function in four variables.
fn hs038() -> TestProblem {
    fn f(x: &[f64]) -> f64 {
        100.0 * (x[1] - x[0] * x[0]).powi(2)
            + (1.0 - x[0]).powi(2)
            + 90.0 * (x[3] - x[2] * x[2]).powi(2)
            + (1.0 - x[2]).powi(2)
            + 10.1 * ((x[1] - 1.0).powi(2) + (x[3] - 1.0).powi(2))
            + 19.8 * (x[1] - 1.0) * (x[3] - 1.0)
    }
    fn grad(x: &[f64], g: &mut [f64]) {
        g[0] = -400.0 * x[0] * (x[1] - x[0] * x[0]) - 2.0 * (1.0 - x[0]);
        g[1] = 200.0 * (x[1] - x[0] * x[0]) + 20.2 * (x[1] - 1.0) + 19.8 * (x[3] - 1.0);
        g[2] = -360.0 * x[2] * (x[3] - x[2] * x[2]) - 2.0 * (1.0 - x[2]);
        g[3] = 180.0 * (x[3] - x[2] * x[2]) + 20.2 * (x[3] - 1.0) + 19.8 * (x[1] - 1.0);
    }
    fn hess(x: &[f64], s: f64, _: &[f64], h: &mut Hess) {
        h.add(0, 0, s * (1200.0 * x[0] * x[0] - 400.0 * x[1] + 2.0));
        h.add(1, 0, s * (-400.0 * x[0]));
        h.add(1, 1, s * 220.2);
        h.add(2, 2, s * (1080.0 * x[2] * x[2] - 360.0 * x[3] + 2.0));
        h.add(3, 2, s * (-360.0 * x[2]));
        h.add(3, 3, s * 200.2);
        h.add(3, 1, s * 19.8);
    }
    let spec =
        bounds_only(vec![-10.0; 4], vec![10.0; 4], vec![-3.0, -1.0, -3.0, -1.0])(f, grad, hess);
    TestProblem::optimum("hs038", Category::BoundsOnly, spec, 0.0, Some(&[1.0; 4]))
}

/// `2 - prod(x) / 120` on the box `0 <= x_i <= i`: every upper bound active.
fn hs045() -> TestProblem {
    fn product_except(x: &[f64], skip: &[usize]) -> f64 {
        (0..x.len())
            .filter(|i| !skip.contains(i))
            .map(|i| x[i])
            .product()
    }
    fn f(x: &[f64]) -> f64 {
        2.0 - product_except(x, &[]) / 120.0
    }
    fn grad(x: &[f64], g: &mut [f64]) {
        for (i, gi) in g.iter_mut().enumerate() {
            *gi = -product_except(x, &[i]) / 120.0;
        }
    }
    fn hess(x: &[f64], sigma: f64, _: &[f64], h: &mut Hess) {
        for i in 0..5 {
            for j in 0..i {
                h.add(i, j, -sigma * product_except(x, &[i, j]) / 120.0);
            }
        }
    }
    let spec =
        bounds_only(vec![0.0; 5], vec![1.0, 2.0, 3.0, 4.0, 5.0], vec![2.0; 5])(f, grad, hess);
    TestProblem::optimum(
        "hs045",
        Category::BoundsOnly,
        spec,
        1.0,
        Some(&[1.0, 2.0, 3.0, 4.0, 5.0]),
    )
}

/// Beale's function, unconstrained: `sum_i (c_i - x1 (1 - x2^i))^2`.
fn beale() -> TestProblem {
    const C: [f64; 3] = [1.5, 2.25, 2.625];
    /// Residual r_i, its gradient and its Hessian entries (d2/dx1dx2, d2/dx2^2).
    fn residual(x: &[f64], i: usize) -> (f64, [f64; 2], f64, f64) {
        let p = (i + 1) as i32;
        let r = C[i] - x[0] + x[0] * x[1].powi(p);
        let grad = [x[1].powi(p) - 1.0, p as f64 * x[0] * x[1].powi(p - 1)];
        let h12 = p as f64 * x[1].powi(p - 1);
        let h22 = if p >= 2 {
            (p * (p - 1)) as f64 * x[0] * x[1].powi(p - 2)
        } else {
            0.0
        };
        (r, grad, h12, h22)
    }
    fn f(x: &[f64]) -> f64 {
        (0..3).map(|i| residual(x, i).0.powi(2)).sum()
    }
    fn grad(x: &[f64], g: &mut [f64]) {
        g.fill(0.0);
        for i in 0..3 {
            let (r, dr, _, _) = residual(x, i);
            g[0] += 2.0 * r * dr[0];
            g[1] += 2.0 * r * dr[1];
        }
    }
    fn hess(x: &[f64], s: f64, _: &[f64], h: &mut Hess) {
        for i in 0..3 {
            let (r, dr, h12, h22) = residual(x, i);
            h.add(0, 0, s * 2.0 * dr[0] * dr[0]);
            h.add(1, 0, s * 2.0 * (dr[0] * dr[1] + r * h12));
            h.add(1, 1, s * 2.0 * (dr[1] * dr[1] + r * h22));
        }
    }
    let spec = bounds_only(vec![-INF; 2], vec![INF; 2], vec![1.0, 1.0])(f, grad, hess);
    TestProblem::optimum("beale", Category::BoundsOnly, spec, 0.0, Some(&[3.0, 0.5]))
}
