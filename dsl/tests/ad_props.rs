//! Property tests on random graphs of 50-500 nodes: numeric forward mode, numeric reverse
//! mode, the symbolic derivatives compiled to tapes and finite differences agree, and the
//! symbolic sparsity patterns contain every numerically non-zero entry.
//!
//! Tolerances, relative as `|a - b| <= tol (1 + max(|a|, |b|))`:
//! - between exact modes (forward, reverse, tapes): 1e-9 (they differ only by rounding);
//! - against finite differences: Richardson-extrapolated central differences with steps
//!   h = 1e-4 and h/2 (error O(h^4)), tolerance 1e-6 for Jacobians and 1e-5 for Hessians
//!   (differences of exact reverse-mode gradients), plus the gap between the two
//!   unextrapolated estimates. Random compositions can oscillate fast (sin of a large
//!   value); that gap bounds the differencing error where truncation dominates, so a
//!   wrong derivative is still caught wherever differencing is informative.
//!
//! Cases use a fixed seed so CI is reproducible; set `PROPTEST_RNG_SEED` to explore.

#![allow(clippy::needless_range_loop)] // index loops mirror the matrix notation

mod graph_common;

use brace_dsl::ad::{differentiate, numeric};
use brace_dsl::eval::CompiledFunction;
use brace_dsl::graph::{Function, Op};
use graph_common::{build, close, point, recipe, well_conditioned};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

const EXACT: f64 = 1e-9;
const FD_JACOBIAN: f64 = 1e-6;
const FD_HESSIAN: f64 = 1e-5;
const H: f64 = 1e-4;

fn config() -> ProptestConfig {
    let mut config = ProptestConfig {
        cases: 64,
        max_shrink_iters: 200,
        failure_persistence: None,
        ..ProptestConfig::default()
    };
    if std::env::var_os("PROPTEST_RNG_SEED").is_none() {
        config.rng_seed = RngSeed::Fixed(0x0062_7261_6365);
    }
    config
}

/// Finite-difference derivatives `d f_i / d x_j` with an error estimate.
struct Differences {
    value: Vec<Vec<f64>>,
    error: Vec<Vec<f64>>,
}

impl Differences {
    fn agrees(&self, i: usize, j: usize, exact: f64, tol: f64) -> bool {
        let fd = self.value[i][j];
        (exact - fd).abs() <= tol * (1.0 + exact.abs().max(fd.abs())) + self.error[i][j]
    }

    fn finite(&self) -> bool {
        self.value.iter().flatten().all(|v| v.is_finite())
    }
}

fn central(x: &[f64], m: usize, h: f64, f: &impl Fn(&[f64]) -> Vec<f64>) -> Vec<Vec<f64>> {
    let mut fd = vec![vec![0.0; x.len()]; m];
    for j in 0..x.len() {
        let (mut xp, mut xm) = (x.to_vec(), x.to_vec());
        xp[j] += h;
        xm[j] -= h;
        let (fp, fm) = (f(&xp), f(&xm));
        for i in 0..m {
            fd[i][j] = (fp[i] - fm[i]) / (2.0 * h);
        }
    }
    fd
}

/// Richardson extrapolation of central differences with steps `H` and `H/2`.
fn central_differences(x: &[f64], m: usize, f: impl Fn(&[f64]) -> Vec<f64>) -> Differences {
    let coarse = central(x, m, H, &f);
    let fine = central(x, m, H / 2.0, &f);
    let combine = |op: fn(f64, f64) -> f64| -> Vec<Vec<f64>> {
        coarse
            .iter()
            .zip(&fine)
            .map(|(c, f)| c.iter().zip(f).map(|(&c, &f)| op(c, f)).collect())
            .collect()
    };
    Differences {
        value: combine(|c, f| (4.0 * f - c) / 3.0),
        error: combine(|c, f| (c - f).abs()),
    }
}

fn all_finite(rows: &[Vec<f64>]) -> bool {
    rows.iter()
        .flatten()
        .all(|v| v.is_finite() && v.abs() < 1e8)
}

fn graph_size_ok(f: &Function) -> bool {
    (50..=2000).contains(&f.graph().len())
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn jacobian_modes_agree_with_each_other_and_finite_differences(
        r in recipe(40, 250), seed in any::<u64>()
    ) {
        let f = build(&r);
        prop_assume!(graph_size_ok(&f));
        let x = point(f.n_inputs(), seed);
        let forward = numeric::jacobian_forward(&f, &x);
        let reverse = numeric::jacobian_reverse(&f, &x);
        prop_assume!(well_conditioned(&f, &x));

        let c = CompiledFunction::new(f.clone()).unwrap();
        let mut work = vec![0.0; c.work_len()];
        let mut values = vec![0.0; c.n_outputs()];
        c.value(&x, &mut values, &mut work);
        let mut jac = vec![0.0; c.jacobian_pattern().nnz()];
        c.jacobian(&x, &mut jac, &mut work);
        let tape = c.jacobian_pattern().to_dense(&jac);
        let mut both = vec![0.0; c.n_outputs() + jac.len()];
        c.value_and_jacobian_tape().eval(&x, &mut both, &mut work);

        let interpreted = f.eval(&x);
        for i in 0..f.n_outputs() {
            prop_assert!(close(values[i], interpreted[i], EXACT), "value {i}: tape {} vs graph {}", values[i], interpreted[i]);
            prop_assert!(close(both[i], interpreted[i], EXACT));
        }
        for (k, &v) in jac.iter().enumerate() {
            prop_assert!(close(both[f.n_outputs() + k], v, EXACT));
        }
        let fd = central_differences(&x, f.n_outputs(), |x| f.eval(x));
        for i in 0..f.n_outputs() {
            for j in 0..f.n_inputs() {
                let (fw, rv, tp, fdv) = (forward[i][j], reverse[i][j], tape[i][j], fd.value[i][j]);
                prop_assert!(close(fw, rv, EXACT), "J[{i}][{j}]: forward {fw} vs reverse {rv}");
                prop_assert!(close(fw, tp, EXACT), "J[{i}][{j}]: forward {fw} vs tape {tp}");
                prop_assert!(fd.agrees(i, j, fw, FD_JACOBIAN), "J[{i}][{j}]: forward {fw} vs central difference {fdv}");
                // Sparsity: every numerically non-zero entry is in the pattern.
                if fw != 0.0 {
                    prop_assert!(c.jacobian_pattern().position(i, j).is_some(), "J[{i}][{j}] = {fw} missing from the pattern");
                }
            }
        }
    }

    #[test]
    fn hessian_of_lagrangian_agrees_with_forward_mode_and_finite_differences(
        r in recipe(40, 200), seed in any::<u64>()
    ) {
        let f = build(&r);
        prop_assume!(graph_size_ok(&f));
        let (n, m) = (f.n_inputs(), f.n_outputs());
        let x = point(n, seed);
        let lambda = point(m, seed ^ 0x5eed);
        prop_assume!(well_conditioned(&f, &x));
        let mut differentiated = f.clone();
        let d = differentiate(&mut differentiated);
        let c = CompiledFunction::compile(f.clone(), &differentiated, &d).unwrap();
        let mut x_lambda = x.clone();
        x_lambda.extend_from_slice(&lambda);
        let mut hess = vec![0.0; c.hessian_pattern().nnz()];
        let mut work = vec![0.0; c.work_len()];
        c.hessian(&x_lambda, &mut hess, &mut work);
        let tape = c.hessian_pattern().to_dense(&hess);
        prop_assume!(all_finite(&tape));
        // The all-in-one tape gives the same values, Jacobian and Hessian bit for bit.
        let mut all = vec![0.0; c.all_tape().n_outputs()];
        c.all_tape().eval(&x_lambda, &mut all, &mut work);
        let (nj, nh) = (c.jacobian_pattern().nnz(), hess.len());
        let mut values = vec![0.0; m];
        c.value(&x, &mut values, &mut work);
        let mut jac = vec![0.0; nj];
        c.jacobian(&x, &mut jac, &mut work);
        let expected: Vec<f64> = values.iter().chain(&jac).chain(&hess).copied().collect();
        prop_assert_eq!(all.len(), m + nj + nh);
        for (a, e) in all.iter().zip(&expected) {
            prop_assert!(a.to_bits() == e.to_bits(), "all-in-one tape {} vs separate {}", a, e);
        }

        // Reference 1: central differences of the exact reverse-mode gradient of lambda' f.
        let fd = central_differences(&x, n, |x| numeric::weighted_gradient(&f, x, &lambda));
        prop_assume!(fd.finite());
        // Reference 2: numeric forward mode through the symbolic gradient nodes.
        let g = differentiated.graph();
        let mut graph_inputs = vec![0.0; g.n_inputs()];
        for (&node, &v) in c.function().input_nodes().iter().chain(&d.multipliers).zip(&x_lambda) {
            let Op::Input(k) = g.node(node).op else { unreachable!() };
            graph_inputs[k as usize] = v;
        }
        let values = g.eval_all(&graph_inputs);
        for k in 0..n {
            let mut seed_t = vec![0.0; g.n_inputs()];
            let Op::Input(idx) = g.node(c.function().input_nodes()[k]).op else { unreachable!() };
            seed_t[idx as usize] = 1.0;
            let tangents = numeric::forward(g, &values, &seed_t);
            for j in k..n {
                let fw = tangents[d.lagrangian_gradient[j].index()];
                let tp = tape[j][k];
                prop_assert!(close(fw, tp, EXACT), "H[{j}][{k}]: forward-over-symbolic {fw} vs tape {tp}");
                let fdv = fd.value[j][k];
                prop_assert!(fd.agrees(j, k, tp, FD_HESSIAN) && fd.agrees(k, j, tp, FD_HESSIAN), "H[{j}][{k}]: tape {tp} vs central difference {fdv}");
                if fw != 0.0 {
                    prop_assert!(c.hessian_pattern().position(j, k).is_some(), "H[{j}][{k}] = {fw} missing from the pattern");
                }
            }
        }
        // No entry above the diagonal.
        prop_assert!(c.hessian_pattern().entries().all(|(r, col)| r >= col));
    }

    #[test]
    fn parallel_batch_matches_sequential_evaluation(r in recipe(40, 150), seed in any::<u64>()) {
        let f = build(&r);
        let c = CompiledFunction::new(f).unwrap();
        let tape = c.jacobian_tape();
        let points = 7;
        let n_out = tape.n_outputs();
        let inputs: Vec<f64> = (0..points).flat_map(|k| point(c.n_inputs(), seed.wrapping_add(k))).collect();
        // Blocks with gaps between them, which must stay untouched.
        let offsets: Vec<usize> = (0..points as usize).map(|k| k * (n_out + 2) + 1).collect();
        let mut out = vec![-7.0; points as usize * (n_out + 2) + 1];
        tape.eval_points(&inputs, &mut out, &offsets).unwrap();
        let mut work = vec![0.0; tape.work_len()];
        let mut expected = vec![0.0; n_out];
        for (k, x) in inputs.chunks(c.n_inputs()).enumerate() {
            tape.eval(x, &mut expected, &mut work);
            let block = &out[offsets[k]..offsets[k] + n_out];
            for (a, b) in block.iter().zip(&expected) {
                prop_assert!(a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()));
            }
            prop_assert_eq!(out[offsets[k] - 1], -7.0);
        }
    }
}

/// Guards the property tests against becoming vacuous: most generated cases must pass the
/// size and conditioning filters, and the sizes must span the intended 50-500 nodes.
#[test]
fn generated_cases_are_mostly_usable() {
    use proptest::strategy::ValueTree;
    use proptest::test_runner::TestRunner;
    let mut runner = TestRunner::new(config());
    let strategy = recipe(40, 250);
    let (mut usable, mut smallest, mut largest) = (0, usize::MAX, 0);
    let total = 100;
    for seed in 0..total {
        let f = build(&strategy.new_tree(&mut runner).unwrap().current());
        let size = f.graph().len();
        smallest = smallest.min(size);
        largest = largest.max(size);
        if graph_size_ok(&f) && well_conditioned(&f, &point(f.n_inputs(), seed)) {
            usable += 1;
        }
    }
    assert!(usable >= 70, "only {usable} of {total} random cases usable");
    assert!(
        smallest < 150 && largest > 400,
        "sizes {smallest}..{largest}"
    );
}
