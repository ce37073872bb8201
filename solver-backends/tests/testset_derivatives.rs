//! The conformance suite checks itself: every problem's derivatives against central finite
//! differences, and every stated optimum for feasibility, objective value and stationarity.

use brace_solvers::Nlp;
use brace_solvers::testset::{self, Category, Expected, TestProblem, Tolerance};

/// Deterministic pseudo-random numbers in [-1, 1) (SplitMix64), to pick test points.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        2.0 * ((z >> 11) as f64 / (1u64 << 53) as f64) - 1.0
    }
}

fn dims(nlp: &dyn Nlp) -> (usize, usize) {
    (nlp.num_variables(), nlp.num_constraints())
}

/// A dense `rows x cols` matrix (row-major) from triplets, duplicates summed.
fn scatter(rows: usize, cols: usize, pattern: &[(usize, usize)], values: &[f64]) -> Vec<f64> {
    let mut dense = vec![0.0; rows * cols];
    for (&(r, c), v) in pattern.iter().zip(values) {
        dense[r * cols + c] += v;
    }
    dense
}

fn constraints(nlp: &mut dyn Nlp, x: &[f64]) -> Vec<f64> {
    let mut g = vec![0.0; nlp.num_constraints()];
    nlp.constraints(x, &mut g).unwrap();
    g
}

fn jacobian(nlp: &mut dyn Nlp, x: &[f64]) -> Vec<f64> {
    let (n, m) = dims(nlp);
    let pattern = nlp.jacobian_structure();
    let mut values = vec![0.0; pattern.len()];
    nlp.jacobian_values(x, &mut values).unwrap();
    scatter(m, n, &pattern, &values)
}

/// `sigma * grad f(x) + J(x)' lambda`, from the problem's own first derivatives.
fn lagrangian_gradient(nlp: &mut dyn Nlp, x: &[f64], sigma: f64, lambda: &[f64]) -> Vec<f64> {
    let (n, m) = dims(nlp);
    let mut grad = vec![0.0; n];
    nlp.gradient(x, &mut grad).unwrap();
    let jac = jacobian(nlp, x);
    (0..n)
        .map(|j| sigma * grad[j] + (0..m).map(|i| lambda[i] * jac[i * n + j]).sum::<f64>())
        .collect()
}

/// Central difference of `fun` along coordinate `j`.
fn central(x: &[f64], j: usize, mut fun: impl FnMut(&[f64]) -> Vec<f64>) -> Vec<f64> {
    let h = 1e-6 * x[j].abs().max(1.0);
    let mut xp = x.to_vec();
    xp[j] += h;
    let plus = fun(&xp);
    xp[j] = x[j] - h;
    let minus = fun(&xp);
    plus.iter()
        .zip(&minus)
        .map(|(a, b)| (a - b) / (2.0 * h))
        .collect()
}

/// `|a - fd| <= 1e-6 (1 + |fd|) + 1e-9 scale`: scale covers rounding in the difference
/// quotient of a function of magnitude `scale`.
fn close(a: f64, fd: f64, scale: f64) -> bool {
    (a - fd).abs() <= 1e-6 * (1.0 + fd.abs()) + 1e-9 * scale
}

fn check_derivatives_at(p: &mut TestProblem, x: &[f64], rng: &mut Rng) -> Vec<String> {
    let name = p.name.clone();
    let nlp = p.nlp.as_mut();
    let (n, m) = dims(nlp);
    let mut errors = Vec::new();

    let mut grad = vec![0.0; n];
    nlp.gradient(x, &mut grad).unwrap();
    let f_scale = 1.0 + nlp.objective(x).unwrap().abs();
    for j in 0..n {
        let fd = central(x, j, |y| vec![nlp.objective(y).unwrap()])[0];
        if !close(grad[j], fd, f_scale) {
            errors.push(format!(
                "{name}: df/dx{j} = {} but finite difference {fd}",
                grad[j]
            ));
        }
    }

    let jac = jacobian(nlp, x);
    let g_scale = 1.0
        + constraints(nlp, x)
            .iter()
            .fold(0.0f64, |a, v| a.max(v.abs()));
    for j in 0..n {
        let fd = central(x, j, |y| constraints(nlp, y));
        for i in 0..m {
            if !close(jac[i * n + j], fd[i], g_scale) {
                errors.push(format!(
                    "{name}: dg{i}/dx{j} = {} but finite difference {}",
                    jac[i * n + j],
                    fd[i]
                ));
            }
        }
    }

    let sigma = 0.5 + rng.next().abs();
    let lambda: Vec<f64> = (0..m).map(|_| 2.0 * rng.next()).collect();
    let pattern = nlp.hessian_structure();
    let mut values = vec![0.0; pattern.len()];
    nlp.hessian_values(x, sigma, &lambda, &mut values).unwrap();
    let lower = scatter(n, n, &pattern, &values);
    let l_scale = 1.0
        + lagrangian_gradient(nlp, x, sigma, &lambda)
            .iter()
            .fold(0.0f64, |a, v| a.max(v.abs()));
    for j in 0..n {
        let fd = central(x, j, |y| lagrangian_gradient(nlp, y, sigma, &lambda));
        for i in 0..n {
            let exact = if i >= j {
                lower[i * n + j]
            } else {
                lower[j * n + i]
            };
            if !close(exact, fd[i], l_scale) {
                errors.push(format!(
                    "{name}: d2L/dx{i}dx{j} = {exact} but finite difference {}",
                    fd[i]
                ));
            }
        }
    }
    errors
}

fn check_structure(p: &TestProblem) -> Vec<String> {
    let (n, m) = dims(p.nlp.as_ref());
    let mut errors = Vec::new();
    for (r, c) in p.nlp.jacobian_structure() {
        if r >= m || c >= n {
            errors.push(format!(
                "{}: Jacobian entry ({r}, {c}) out of range",
                p.name
            ));
        }
    }
    for (r, c) in p.nlp.hessian_structure() {
        if r >= n || c > r {
            errors.push(format!(
                "{}: Hessian entry ({r}, {c}) not in the lower triangle",
                p.name
            ));
        }
    }
    errors
}

#[test]
fn suite_has_every_kind_of_problem() {
    let problems = testset::all();
    assert!(problems.len() >= 30, "only {} problems", problems.len());
    let count = |c: Category| problems.iter().filter(|p| p.category == c).count();
    for c in [
        Category::BoundsOnly,
        Category::Equality,
        Category::Inequality,
        Category::Degenerate,
        Category::NonConvex,
        Category::Banded,
    ] {
        assert!(count(c) >= 1, "no {c:?} problem");
    }
    assert!(count(Category::Infeasible) >= 2);
    let hs071 = testset::by_name("hs071").expect("hs071 is in the suite");
    assert_eq!(
        hs071.expected,
        Expected::Optimum {
            objective: 17.014_017_3,
            x: Some(vec![1.0, 4.742_999_63, 3.821_149_98, 1.379_408_29])
        }
    );
    let mut names: Vec<_> = problems.iter().map(|p| p.name.clone()).collect();
    names.sort();
    names.dedup();
    assert_eq!(names.len(), problems.len(), "duplicate problem names");
}

#[test]
fn derivatives_match_finite_differences() {
    let mut errors = Vec::new();
    let mut rng = Rng(42);
    for mut p in testset::all()
        .into_iter()
        .chain([testset::double_integrator(25)])
    {
        errors.extend(check_structure(&p));
        let n = p.nlp.num_variables();
        let mut x0 = vec![0.0; n];
        p.nlp.initial_point(&mut x0);
        let mut points = vec![x0.clone()];
        for _ in 0..3 {
            points.push(
                x0.iter()
                    .map(|v| v + 0.7 * rng.next() * v.abs().max(1.0))
                    .collect(),
            );
        }
        if let Expected::Optimum { x: Some(x), .. } = &p.expected {
            points.push(x.clone());
        }
        for x in &points {
            errors.extend(check_derivatives_at(&mut p, x, &mut rng));
        }
    }
    assert!(
        errors.is_empty(),
        "{} derivative errors:\n{}",
        errors.len(),
        errors.join("\n")
    );
}

/// Orthogonal projection residual of `v` onto the span of `basis` (modified Gram-Schmidt).
fn residual_after_projection(v: &[f64], basis: &[Vec<f64>]) -> Vec<f64> {
    let mut orth: Vec<Vec<f64>> = Vec::new();
    for b in basis {
        let mut q = b.clone();
        for o in &orth {
            let d: f64 = q.iter().zip(o).map(|(a, b)| a * b).sum();
            q.iter_mut().zip(o).for_each(|(a, b)| *a -= d * b);
        }
        let norm = q.iter().map(|a| a * a).sum::<f64>().sqrt();
        if norm > 1e-10 * b.iter().map(|a| a * a).sum::<f64>().sqrt().max(1e-300) {
            q.iter_mut().for_each(|a| *a /= norm);
            orth.push(q);
        }
    }
    let mut r = v.to_vec();
    for o in &orth {
        let d: f64 = r.iter().zip(o).map(|(a, b)| a * b).sum();
        r.iter_mut().zip(o).for_each(|(a, b)| *a -= d * b);
    }
    r
}

#[test]
fn stated_optima_are_feasible_stationary_and_have_the_stated_objective() {
    let mut errors = Vec::new();
    for mut p in testset::all()
        .into_iter()
        .chain([testset::double_integrator(100)])
    {
        let Expected::Optimum { objective, x } = p.expected.clone() else {
            continue;
        };
        let Some(x) = x else { continue };
        let nlp = p.nlp.as_mut();
        let (n, m) = dims(nlp);
        let name = &p.name;
        let f = nlp.objective(&x).unwrap();
        // The stated objective must match f(x*) far more tightly than solvers are asked to.
        let tol = (p.tolerance.objective * 1e-2).max(1e-8);
        if !Tolerance::matches(tol, f, objective) {
            errors.push(format!(
                "{name}: f(x*) = {f:.12} but stated optimum {objective:.12}"
            ));
        }
        let (mut x_l, mut x_u) = (vec![0.0; n], vec![0.0; n]);
        nlp.variable_bounds(&mut x_l, &mut x_u);
        let (mut g_l, mut g_u) = (vec![0.0; m], vec![0.0; m]);
        nlp.constraint_bounds(&mut g_l, &mut g_u);
        let g = constraints(nlp, &x);
        let mut active: Vec<Vec<f64>> = Vec::new();
        let jac = jacobian(nlp, &x);
        const FEAS: f64 = 1e-7;
        for j in 0..n {
            if x[j] < x_l[j] - FEAS || x[j] > x_u[j] + FEAS {
                errors.push(format!("{name}: x*[{j}] = {} outside its bounds", x[j]));
            }
            if (x[j] - x_l[j]).abs() <= FEAS || (x[j] - x_u[j]).abs() <= FEAS {
                let mut e = vec![0.0; n];
                e[j] = 1.0;
                active.push(e);
            }
        }
        for i in 0..m {
            let scale = 1.0 + g_l[i].abs().min(g_u[i].abs());
            if g[i] < g_l[i] - FEAS * scale || g[i] > g_u[i] + FEAS * scale {
                errors.push(format!(
                    "{name}: g{i}(x*) = {} outside [{}, {}]",
                    g[i], g_l[i], g_u[i]
                ));
            }
            if (g[i] - g_l[i]).abs() <= 1e-6 * scale || (g[i] - g_u[i]).abs() <= 1e-6 * scale {
                active.push(jac[i * n..(i + 1) * n].to_vec());
            }
        }
        // Stationarity: grad f(x*) lies in the span of the active constraint gradients.
        // (Sign conditions are left to the solvers; Kuhn-Tucker's hs013 has no multipliers.)
        if p.category != Category::Degenerate || p.name != "hs013" {
            let mut grad = vec![0.0; n];
            nlp.gradient(&x, &mut grad).unwrap();
            let r = residual_after_projection(&grad, &active);
            let r_max = r.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            let g_max = grad.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            if r_max > 1e-6 * (1.0 + g_max) {
                errors.push(format!("{name}: x* not stationary, residual {r_max:.3e}"));
            }
        }
    }
    assert!(errors.is_empty(), "{}", errors.join("\n"));
}
