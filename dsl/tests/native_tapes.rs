//! Tapes as machine code (eval/tape/native.rs) against the interpreter: every result bit
//! for bit the same, for both tiers of code (quick and fully optimised), on random graphs
//! (every operation but `sign`), on a graph with every operation including `sign` and its
//! kinks, on a long tape whose values cross the generated functions, and on the
//! flagship's dynamics defect (30,000-instruction Jacobian); and the background
//! translation is seen to finish. Fixed proptest seed, as in ad_props. With `BRACE_JIT=0`
//! the tests check instead that no tape is translated.

mod graph_common;

use brace_dsl::eval::{
    CompiledFunction, NATIVE_MAX_INSTRUCTIONS, NATIVE_MIN_INSTRUCTIONS, Tape, native_enabled,
};
use brace_dsl::graph::{Function, Graph, InputVector, NodeId};
use brace_dsl::robot::{ANYMAL_FEET, BaseKind, Model, dynamics_defect_function};
use graph_common::{build, point, recipe};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

fn same(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
}

/// Runs `tape` interpreted and as machine code of both tiers (quick, then full) at `x`;
/// returns the tier and index of the first output that differs.
fn first_difference(tape: &Tape, x: &[f64]) -> Option<(&'static str, usize)> {
    let translatable = native_enabled()
        && (NATIVE_MIN_INSTRUCTIONS..=NATIVE_MAX_INSTRUCTIONS).contains(&tape.len());
    // A fresh copy, so that no code of either tier exists yet.
    let fresh = tape.clone_untranslated();
    assert_eq!(
        fresh.prepare_quick_native(),
        translatable,
        "a tape of {} instructions is native exactly when its length is in range",
        tape.len()
    );
    if let Some(k) = first_difference_now(&fresh, x) {
        return Some(("quick", k));
    }
    assert_eq!(fresh.prepare_native(), translatable);
    first_difference_now(&fresh, x).map(|k| ("full", k))
}

fn first_difference_now(tape: &Tape, x: &[f64]) -> Option<usize> {
    let mut native = vec![f64::NAN; tape.n_outputs()];
    let mut interpreted = vec![f64::NAN; tape.n_outputs()];
    // Garbage in the work buffer must not leak into results.
    let mut work = vec![1e300; tape.work_len()];
    tape.eval(x, &mut native, &mut work);
    work.fill(-3.0);
    tape.interpret(x, &mut interpreted, &mut work);
    (0..native.len()).find(|&k| !same(native[k], interpreted[k]))
}

fn all_tapes(c: &CompiledFunction) -> [&Tape; 5] {
    [
        c.value_tape(),
        c.jacobian_tape(),
        c.value_and_jacobian_tape(),
        c.hessian_tape(),
        c.all_tape(),
    ]
}

fn config() -> ProptestConfig {
    let mut config = ProptestConfig {
        cases: 48,
        failure_persistence: None,
        ..ProptestConfig::default()
    };
    if std::env::var_os("PROPTEST_RNG_SEED").is_none() {
        config.rng_seed = RngSeed::Fixed(0x6e61_7469_7665);
    }
    config
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn random_graphs_run_the_same_native_and_interpreted(r in recipe(40, 400), seed in any::<u64>()) {
        let c = CompiledFunction::new(build(&r)).unwrap();
        for tape in all_tapes(&c) {
            let n = tape.n_inputs();
            for k in 0..3 {
                let x = point(n, seed.wrapping_add(k));
                prop_assert_eq!(first_difference(tape, &x), None, "tape of {} instructions", tape.len());
            }
        }
    }
}

/// Every operation of the graph, `sign` and `abs` at and around their kinks, division by
/// zero, negative integer powers and fractional powers of negative numbers (NaN), inverse
/// trigonometric functions inside and outside their domains, `atan2` on its branch cut
/// and at signed zeros, hyperbolic functions past overflow.
#[test]
fn every_operation_runs_the_same_native_and_interpreted() {
    let mut g = Graph::new();
    let x: Vec<NodeId> = (0..3).map(|_| g.input()).collect();
    let mut outputs = Vec::new();
    for &a in &x {
        for &b in &x {
            let ops = [
                g.add(a, b),
                g.sub(a, b),
                g.mul(a, b),
                g.div(a, b),
                g.neg(a),
                g.powi(a, 2),
                g.powi(a, -3),
                g.powi(a, 7),
                g.powc(a, 0.37),
                g.pow(a, b),
                g.sin(a),
                g.cos(a),
                g.tan(a),
                g.asin(a),
                g.acos(a),
                g.atan(a),
                g.atan2(a, b),
                g.sinh(a),
                g.cosh(a),
                g.tanh(a),
                g.exp(a),
                g.log(a),
                g.sqrt(a),
                g.abs(a),
                g.sign(a),
            ];
            let ab = g.mul(a, b);
            let fused = [g.add(ab, a), g.sub(ab, b), g.sub(b, ab)];
            outputs.extend(ops);
            outputs.extend(fused);
        }
    }
    let inputs = InputVector {
        name: "x".into(),
        nodes: x,
    };
    let f = Function::from_graph("ops", g, vec![inputs], outputs).unwrap();
    let c = CompiledFunction::new(f).unwrap();
    assert!(c.value_tape().len() >= NATIVE_MIN_INSTRUCTIONS);
    let points = [
        [0.7, -1.3, 2.1],
        [0.0, -0.0, 1.0],
        [-2.5, 0.0, 1e-300],
        [1e300, -1e-300, f64::INFINITY],
        [f64::NAN, 3.0, -4.0],
        [0.5, -0.99, 1.0],
        [-1.0, 1.0, 1.5],
        [0.0, -0.0, -2.0],
        [800.0, -800.0, 0.25],
    ];
    // The derivative tapes run every operation's partials (and theirs) too.
    for tape in all_tapes(&c) {
        for p in points {
            let x: Vec<f64> = p.iter().cycle().take(tape.n_inputs()).copied().collect();
            assert_eq!(
                first_difference(tape, &x),
                None,
                "tape of {} instructions at {x:?}",
                tape.len()
            );
        }
    }
}

/// Values made early and read only at the end cross several generated functions (each
/// holds 4,096 instructions): they must survive in their work slots.
#[test]
fn values_live_across_generated_functions() {
    let mut g = Graph::new();
    let x: Vec<NodeId> = (0..4).map(|_| g.input()).collect();
    let early: Vec<NodeId> = (0..300)
        .map(|k| {
            let c = g.constant(0.01 * k as f64 + 0.5);
            let s = g.mul(x[k % 4], c);
            g.sin(s)
        })
        .collect();
    let mut chain = x[0];
    for k in 0..15_000 {
        let c = g.constant(1.0 + 1e-6 * k as f64);
        let t = g.mul(chain, c);
        chain = g.cos(t);
    }
    let mut outputs: Vec<NodeId> = early.iter().map(|&e| g.add(e, chain)).collect();
    outputs.push(chain);
    let inputs = InputVector {
        name: "x".into(),
        nodes: x,
    };
    let f = Function::from_graph("long", g, vec![inputs], outputs).unwrap();
    let c = CompiledFunction::new(f).unwrap();
    let tape = c.value_tape();
    assert!(tape.len() > 3 * 4096, "the tape spans several functions");
    assert_eq!(first_difference(tape, &[0.3, -0.8, 1.7, 0.05]), None);
    assert_eq!(
        first_difference(c.jacobian_tape(), &[0.3, -0.8, 1.7, 0.05]),
        None
    );
}

#[test]
fn flagship_dynamics_defect_runs_the_same_native_and_interpreted() {
    let urdf = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../std-lib/robots/anymal_kinova/anymal_kinova.urdf"
    );
    let model = Model::from_urdf_file(std::path::Path::new(urdf), BaseKind::FloatingMrp).unwrap();
    let f = dynamics_defect_function(&model, &ANYMAL_FEET, 0.05).unwrap();
    let c = CompiledFunction::new(f).unwrap();
    for tape in [c.value_tape(), c.jacobian_tape(), c.hessian_tape()] {
        let n = tape.n_inputs();
        for seed in [1, 2] {
            let x: Vec<f64> = point(n, seed).iter().map(|v| 0.5 * v).collect();
            assert_eq!(
                first_difference(tape, &x),
                None,
                "tape of {} instructions",
                tape.len()
            );
        }
    }
}

/// The first evaluation queues the translation; the background thread finishes it, after
/// which evaluation is native without anyone waiting for it.
#[test]
fn first_evaluation_queues_a_background_translation() {
    let mut g = Graph::new();
    let x: Vec<NodeId> = (0..2).map(|_| g.input()).collect();
    let mut acc = x[0];
    for k in 0..200 {
        let c = g.constant(0.5 + 0.001 * k as f64);
        let t = g.mul(acc, c);
        let s = g.sin(t);
        acc = g.add(s, x[1]);
    }
    let inputs = InputVector {
        name: "x".into(),
        nodes: x,
    };
    let f = Function::from_graph("queued", g, vec![inputs], vec![acc]).unwrap();
    let tape = CompiledFunction::new(f).unwrap().value_tape().clone();
    assert!(
        !tape.runs_native(),
        "nothing is translated before the first evaluation"
    );
    let mut out = [0.0];
    let mut work = vec![0.0; tape.work_len()];
    tape.eval(&[0.3, 0.1], &mut out, &mut work);
    if !native_enabled() {
        std::thread::sleep(std::time::Duration::from_millis(200));
        assert!(!tape.runs_native(), "BRACE_JIT=0 translates nothing");
        return;
    }
    let start = std::time::Instant::now();
    while !tape.runs_native() {
        assert!(
            start.elapsed().as_secs() < 60,
            "the background translation did not finish within a minute"
        );
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    let mut again = [0.0];
    tape.eval(&[0.3, 0.1], &mut again, &mut work);
    assert_eq!(out[0].to_bits(), again[0].to_bits());
}
