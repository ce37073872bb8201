//! Random expression graphs for property tests, built from domain-safe compositions
//! (`log(a^2 + 0.5)`, `sqrt(a^2 + 0.25)`, ...) so that values stay finite at random points.
#![allow(dead_code)]

use brace_dsl::graph::{Function, Graph, InputVector, NodeId};
use proptest::prelude::*;

/// One construction step: an operation kind, two argument selectors and a parameter.
#[derive(Clone, Debug)]
pub struct Step {
    kind: u8,
    a: usize,
    b: usize,
    c: f64,
    recent: bool,
}

/// A recipe for a random function: inputs, steps, outputs.
#[derive(Clone, Debug)]
pub struct Recipe {
    pub n_inputs: usize,
    steps: Vec<Step>,
    outputs: Vec<usize>,
}

pub const KINDS: u8 = 27;

pub fn recipe(min_steps: usize, max_steps: usize) -> impl Strategy<Value = Recipe> {
    let step = (
        0..KINDS,
        any::<usize>(),
        any::<usize>(),
        -1.5..1.5f64,
        any::<bool>(),
    )
        .prop_map(|(kind, a, b, c, recent)| Step {
            kind,
            a,
            b,
            c,
            recent,
        });
    (
        1usize..=4,
        prop::collection::vec(step, min_steps..=max_steps),
        prop::collection::vec(any::<usize>(), 1..=5),
    )
        .prop_map(|(n_inputs, steps, outputs)| Recipe {
            n_inputs,
            steps,
            outputs,
        })
}

fn pick(pool: &[NodeId], sel: usize, recent: bool) -> NodeId {
    if recent {
        let window = pool.len().min(8);
        pool[pool.len() - 1 - sel % window]
    } else {
        pool[sel % pool.len()]
    }
}

/// `a^2 + c`, a positive argument for log, sqrt and fractional powers.
fn positive(g: &mut Graph, a: NodeId, c: f64) -> NodeId {
    let sq = g.powi(a, 2);
    let c = g.constant(c);
    g.add(sq, c)
}

fn apply(g: &mut Graph, s: &Step, a: NodeId, b: NodeId) -> NodeId {
    match s.kind {
        0 => g.add(a, b),
        1 => g.sub(a, b),
        2 => {
            let sb = g.sin(b);
            g.mul(a, sb)
        }
        3 => {
            let den = positive(g, b, 1.0);
            g.div(a, den)
        }
        4 => g.neg(a),
        5 => g.sin(a),
        6 => g.cos(a),
        7 => {
            let ca = g.cos(a);
            g.exp(ca)
        }
        8 => {
            let p = positive(g, a, 0.5);
            g.log(p)
        }
        9 => {
            let p = positive(g, a, 0.25);
            g.sqrt(p)
        }
        10 => {
            let n = (s.c * 2.0).round() as i32; // -3..=3
            if n < 0 {
                let p = positive(g, a, 0.5);
                g.powi(p, n)
            } else {
                let sa = g.sin(a);
                g.powi(sa, n)
            }
        }
        11 => {
            let p = positive(g, a, 0.5);
            g.powc(p, s.c)
        }
        12 => {
            let p = positive(g, a, 0.5);
            let e = g.sin(b);
            g.pow(p, e)
        }
        13 => {
            let sa = g.sin(a);
            let half = g.constant(0.5);
            let arg = g.mul(half, sa);
            g.tan(arg)
        }
        14 => {
            // abs away from its kink: |a| + ... is exercised where a is not near 0.
            let one = g.constant(1.5);
            let shifted = g.add(a, one);
            let sq = g.powi(shifted, 2);
            let small = g.constant(0.1);
            let off = g.add(sq, small);
            g.abs(off)
        }
        15 => g.smooth_norm(&[a, b], 0.1),
        16 => {
            let c = g.constant(s.c);
            g.mul(a, c)
        }
        17 => {
            let c = g.constant(s.c);
            g.add(a, c)
        }
        // Inverse trigonometric functions inside their domains, atan2 off its branch cut
        // (the negative x axis), hyperbolic functions of bounded arguments.
        19 => {
            let s = g.sin(a);
            let c = g.constant(0.9);
            let arg = g.mul(c, s);
            g.asin(arg)
        }
        20 => {
            let s = g.cos(a);
            let c = g.constant(0.8);
            let arg = g.mul(c, s);
            g.acos(arg)
        }
        21 => g.atan(a),
        22 => {
            let x = positive(g, b, 0.5);
            g.atan2(a, x)
        }
        23 => {
            let y = positive(g, a, 0.5);
            g.atan2(y, b)
        }
        24 => {
            let s = g.sin(a);
            let c = g.constant(1.5);
            let arg = g.mul(c, s);
            g.sinh(arg)
        }
        25 => {
            let s = g.cos(a);
            g.cosh(s)
        }
        26 => g.tanh(a),
        _ => g.mul(a, b),
    }
}

/// Builds the function of a recipe: inputs `x` (one vector), outputs from the pool.
pub fn build(r: &Recipe) -> Function {
    let mut g = Graph::new();
    let inputs: Vec<NodeId> = (0..r.n_inputs).map(|_| g.input()).collect();
    let mut pool = inputs.clone();
    for s in &r.steps {
        let a = pick(&pool, s.a, s.recent);
        let b = pick(&pool, s.b, !s.recent);
        let mut node = apply(&mut g, s, a, b);
        // Keep magnitudes moderate: products of products would overflow quickly.
        if s.kind == 18 || s.kind == 0 {
            node = g.sin(node);
        }
        pool.push(node);
    }
    let mut outputs: Vec<NodeId> = r.outputs.iter().map(|&o| pool[o % pool.len()]).collect();
    outputs.push(*pool.last().unwrap());
    let x = InputVector {
        name: "x".into(),
        nodes: inputs,
    };
    Function::from_graph("random", g, vec![x], outputs).expect("random function is well formed")
}

/// A deterministic point in [-1.5, 1.5]^n from a seed.
pub fn point(n: usize, seed: u64) -> Vec<f64> {
    let mut state = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    (0..n)
        .map(|_| {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 11) as f64 / (1u64 << 53) as f64) * 3.0 - 1.5
        })
        .collect()
}

/// `|a - b| <= tol * (1 + max(|a|, |b|))`.
pub fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * (1.0 + a.abs().max(b.abs()))
}

/// Whether finite differences are informative for `f` at `x`: every node value and every
/// node tangent (numeric forward mode) is moderate. Random compositions occasionally
/// build fast oscillations (sin of values ~1e3) where any finite difference is noise.
pub fn well_conditioned(f: &Function, x: &[f64]) -> bool {
    let g = f.graph();
    let inputs = f.graph_inputs(x);
    let values = g.eval_all(&inputs);
    if values.iter().any(|v| !v.is_finite() || v.abs() > 1e6) {
        return false;
    }
    (0..g.n_inputs()).all(|k| {
        let mut seed = vec![0.0; g.n_inputs()];
        seed[k] = 1.0;
        brace_dsl::ad::numeric::forward(g, &values, &seed)
            .iter()
            .all(|t| t.abs() < 1e3)
    })
}
