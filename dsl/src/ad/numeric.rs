//! Numeric forward and reverse mode on the graph, straight from the operation table.
//! These are the reference the symbolic derivatives and compiled tapes are checked
//! against; they allocate and are not meant for inner loops.
//!
//! Zero tangents/adjoints are skipped rather than multiplied, so a NaN partial of a
//! branch that does not depend on the seed (e.g. `log` of a constant-in-the-seed negative
//! value) does not pollute the result; the symbolic derivatives skip structural zeros
//! the same way.

use crate::graph::op::{Arity, Op};
use crate::graph::{Function, Graph, NodeId};

/// Tangents of every node given the values of every node and tangents of the inputs
/// (`input_tangents[k]` for `Input(k)`).
pub fn forward(graph: &Graph, values: &[f64], input_tangents: &[f64]) -> Vec<f64> {
    let mut tangents = vec![0.0; graph.len()];
    for (i, node) in graph.nodes().iter().enumerate() {
        tangents[i] = match node.op {
            Op::Input(k) => input_tangents[k as usize],
            Op::Const(_) => 0.0,
            op => {
                let (ta, tb, vb) = match op.arity() {
                    Arity::Binary => (
                        tangents[node.a.index()],
                        tangents[node.b.index()],
                        values[node.b.index()],
                    ),
                    _ => (tangents[node.a.index()], 0.0, 0.0),
                };
                if ta == 0.0 && tb == 0.0 {
                    0.0
                } else {
                    let (da, db) = op.partials(values[node.a.index()], vb, values[i]);
                    let mut t = 0.0;
                    if ta != 0.0 {
                        t += da * ta;
                    }
                    if tb != 0.0 {
                        t += db * tb;
                    }
                    t
                }
            }
        };
    }
    tangents
}

/// Adjoints of every node for the weighted sum `sum w * node` of the seeds.
pub fn reverse(graph: &Graph, values: &[f64], seeds: &[(NodeId, f64)]) -> Vec<f64> {
    let mut adjoints = vec![0.0; graph.len()];
    for &(node, w) in seeds {
        adjoints[node.index()] += w;
    }
    for i in (0..graph.len()).rev() {
        let bar = adjoints[i];
        let node = graph.nodes()[i];
        if bar == 0.0 || node.op.arity() == Arity::Leaf {
            continue;
        }
        let binary = node.op.arity() == Arity::Binary;
        let vb = if binary { values[node.b.index()] } else { 0.0 };
        let (da, db) = node.op.partials(values[node.a.index()], vb, values[i]);
        adjoints[node.a.index()] += bar * da;
        if binary {
            adjoints[node.b.index()] += bar * db;
        }
    }
    adjoints
}

/// Dense Jacobian `d out / d x` (rows: outputs) of `f` at `x` by forward mode.
pub fn jacobian_forward(f: &Function, x: &[f64]) -> Vec<Vec<f64>> {
    let g = f.graph();
    let values = g.eval_all(&f.graph_inputs(x));
    let inputs = f.input_nodes();
    let mut jac = vec![vec![0.0; inputs.len()]; f.n_outputs()];
    let mut seed = vec![0.0; g.n_inputs()];
    for (j, &input) in inputs.iter().enumerate() {
        let Op::Input(k) = g.node(input).op else {
            unreachable!("checked by Function")
        };
        seed[k as usize] = 1.0;
        let tangents = forward(g, &values, &seed);
        seed[k as usize] = 0.0;
        for (row, &out) in jac.iter_mut().zip(f.outputs()) {
            row[j] = tangents[out.index()];
        }
    }
    jac
}

/// Gradient of `sum_i w_i out_i` with respect to `x` by reverse mode.
pub fn weighted_gradient(f: &Function, x: &[f64], weights: &[f64]) -> Vec<f64> {
    assert_eq!(weights.len(), f.n_outputs(), "one weight per output");
    let g = f.graph();
    let values = g.eval_all(&f.graph_inputs(x));
    let seeds: Vec<(NodeId, f64)> = f
        .outputs()
        .iter()
        .copied()
        .zip(weights.iter().copied())
        .collect();
    let adjoints = reverse(g, &values, &seeds);
    f.input_nodes()
        .iter()
        .map(|n| adjoints[n.index()])
        .collect()
}

/// Dense Jacobian of `f` at `x` by reverse mode (one sweep per output).
pub fn jacobian_reverse(f: &Function, x: &[f64]) -> Vec<Vec<f64>> {
    let m = f.n_outputs();
    (0..m)
        .map(|i| {
            let mut w = vec![0.0; m];
            w[i] = 1.0;
            weighted_gradient(f, x, &w)
        })
        .collect()
}
