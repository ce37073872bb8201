//! Shared helpers of the transcription tests: loading examples (optionally edited) and a
//! finite-difference check of an assembled NLP.

#![allow(dead_code)]

use brace_dsl::transcribe::{Transcription, transcribe};
use brace_solvers::ipm::IpmSolver;
use brace_solvers::{Nlp, Solution, Solver};

pub fn example_path(name: &str) -> String {
    format!("{}/../examples/{name}.brace", env!("CARGO_MANIFEST_DIR"))
}

pub fn example_source(name: &str) -> String {
    std::fs::read_to_string(example_path(name)).expect("example file")
}

/// Compiles and transcribes a source; panics with the diagnostics on failure.
pub fn transcribed(source: &str) -> (brace_dsl::Model, Transcription) {
    let compiled = match brace_dsl::compile(source) {
        Ok(c) => c,
        Err(e) => panic!("compile failed: {e}"),
    };
    let t = match transcribe(&compiled.model) {
        Ok(t) => t,
        Err(d) => panic!("transcription failed: {}", d.message),
    };
    (compiled.model, t)
}

pub fn solve(t: &mut Transcription) -> Solution {
    let mut solver = IpmSolver::default();
    solver.set_option("print_level", "0").unwrap();
    solver.solve(&mut t.nlp, None).expect("solver starts")
}

/// Replaces exactly one occurrence of `from` in `source`.
pub fn edit(source: &str, from: &str, to: &str) -> String {
    assert_eq!(source.matches(from).count(), 1, "`{from}` must occur once");
    source.replace(from, to)
}

/// A deterministic point near `x` (inside the bounds where possible) so that checks do
/// not sit on special values of the initial guess.
pub fn perturbed(nlp: &dyn Nlp, x: &[f64]) -> Vec<f64> {
    let n = nlp.num_variables();
    let (mut lo, mut hi) = (vec![0.0; n], vec![0.0; n]);
    nlp.variable_bounds(&mut lo, &mut hi);
    x.iter()
        .enumerate()
        .map(|(i, &v)| {
            let p = v + 0.01 * ((i * 7919 % 13) as f64 - 6.0) / 6.0;
            if p > lo[i] && p < hi[i] { p } else { v }
        })
        .collect()
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * (1.0 + a.abs().max(b.abs()))
}

/// Checks the gradient, the Jacobian and the Hessian of the Lagrangian of `nlp` at `x`
/// against central differences (of f, g and of the Lagrangian gradient). Returns the
/// number of entries compared.
pub fn finite_difference_check(nlp: &mut dyn Nlp, x: &[f64], tol: f64) -> usize {
    let (n, m) = (nlp.num_variables(), nlp.num_constraints());
    let step = 1e-6;
    let mut compared = 0;

    let mut grad = vec![0.0; n];
    nlp.gradient(x, &mut grad).unwrap();
    let jac_s = nlp.jacobian_structure();
    let mut jac_v = vec![0.0; jac_s.len()];
    nlp.jacobian_values(x, &mut jac_v).unwrap();
    let mut jac = vec![vec![0.0; n]; m];
    for (&(r, c), &v) in jac_s.iter().zip(&jac_v) {
        jac[r][c] += v;
    }

    let sigma = 0.7;
    let lambda: Vec<f64> = (0..m).map(|j| ((j * 31 % 17) as f64 - 8.0) / 8.0).collect();
    let hess_s = nlp.hessian_structure();
    assert!(
        hess_s.iter().all(|&(r, c)| r >= c),
        "Hessian entries must be lower triangle"
    );
    let mut hess_v = vec![0.0; hess_s.len()];
    nlp.hessian_values(x, sigma, &lambda, &mut hess_v).unwrap();
    let mut hess = vec![vec![0.0; n]; n];
    for (&(r, c), &v) in hess_s.iter().zip(&hess_v) {
        hess[r][c] += v;
        if r != c {
            hess[c][r] += v;
        }
    }

    // Gradient of the Lagrangian sigma f + lambda' g, from the assembled derivatives.
    let lagrangian_gradient = |nlp: &mut dyn Nlp, x: &[f64]| {
        let mut gl = vec![0.0; n];
        nlp.gradient(x, &mut gl).unwrap();
        gl.iter_mut().for_each(|v| *v *= sigma);
        let mut jv = vec![0.0; jac_s.len()];
        nlp.jacobian_values(x, &mut jv).unwrap();
        for (&(r, c), &v) in jac_s.iter().zip(&jv) {
            gl[c] += lambda[r] * v;
        }
        gl
    };

    let mut xp = x.to_vec();
    let (mut gp, mut gm) = (vec![0.0; m], vec![0.0; m]);
    for i in 0..n {
        xp[i] = x[i] + step;
        let fp = nlp.objective(&xp).unwrap();
        nlp.constraints(&xp, &mut gp).unwrap();
        let lp = lagrangian_gradient(nlp, &xp);
        xp[i] = x[i] - step;
        let fm = nlp.objective(&xp).unwrap();
        nlp.constraints(&xp, &mut gm).unwrap();
        let lm = lagrangian_gradient(nlp, &xp);
        xp[i] = x[i];

        let d = (fp - fm) / (2.0 * step);
        assert!(
            close(grad[i], d, tol),
            "df/d{}: {} vs fd {d}",
            nlp.variable_name(i),
            grad[i]
        );
        for j in 0..m {
            let d = (gp[j] - gm[j]) / (2.0 * step);
            assert!(
                close(jac[j][i], d, tol),
                "d {} / d {}: {} vs fd {d}",
                nlp.constraint_name(j),
                nlp.variable_name(i),
                jac[j][i]
            );
        }
        for r in 0..n {
            let d = (lp[r] - lm[r]) / (2.0 * step);
            assert!(
                close(hess[r][i], d, tol),
                "Hessian ({}, {}): {} vs fd {d}",
                nlp.variable_name(r),
                nlp.variable_name(i),
                hess[r][i]
            );
        }
        compared += 1 + m + n;
    }
    compared
}

/// The cycloid from the origin through `(x_f, y_f)` (y downwards) under gravity `g`:
/// `x = R (th - sin th)`, `y = R (1 - cos th)`; returns the final parameter th_f and R.
fn cycloid(x_f: f64, y_f: f64) -> (f64, f64) {
    let ratio = |th: f64| (1.0 - th.cos()) / (th - th.sin()) - y_f / x_f;
    let (mut lo, mut hi) = (1e-6, 2.0 * std::f64::consts::PI - 1e-9);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if ratio(mid) > 0.0 { lo = mid } else { hi = mid }
    }
    (lo, y_f / (1.0 - lo.cos()))
}

/// The brachistochrone's minimal time is that of the cycloid through the end point:
/// `T = th_f sqrt(R / g)`.
pub fn cycloid_time(x_f: f64, y_f: f64, g: f64) -> f64 {
    let (th_f, r) = cycloid(x_f, y_f);
    th_f * (r / g).sqrt()
}

/// Along the cycloid the path's angle to the vertical is `th / 2` with `th = t sqrt(g / R)`:
/// linear in time at this rate.
pub fn cycloid_angle_rate(x_f: f64, y_f: f64, g: f64) -> f64 {
    let (_, r) = cycloid(x_f, y_f);
    0.5 * (g / r).sqrt()
}

/// The source with its `mesh N` line set to `intervals`.
pub fn with_mesh(source: &str, intervals: usize) -> String {
    let line = source
        .lines()
        .find(|l| l.trim_start().starts_with("mesh "))
        .expect("a mesh line");
    edit(source, line, &format!("    mesh {intervals}"))
}

/// The source with its `integrator` line set to `name`.
pub fn with_integrator(source: &str, name: &str) -> String {
    let line = source
        .lines()
        .find(|l| l.trim_start().starts_with("integrator "))
        .expect("an integrator line");
    edit(source, line, &format!("    integrator {name}"))
}
