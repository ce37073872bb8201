//! The sparse first and second derivatives of a [`Function`], as graph nodes with their
//! sparsity patterns.

use super::sparsity::SparsityPattern;
use super::symbolic::{ForwardSweep, ReverseSweep};
use crate::graph::{Function, Graph, NodeId};

/// Derivatives of `out = f(x)` (`m` outputs, `n` inputs), all nodes of the function's graph:
/// - the Jacobian `J = d out / d x` (`m x n`);
/// - the Hessian of the Lagrangian `L(x, lambda) = sum_i lambda_i out_i`, lower triangle
///   (`n x n`, row >= col), where `lambda` are new input nodes of the graph.
///
/// Patterns are structural: an entry is present unless its derivative expression
/// simplified to the constant 0, so every numerically non-zero entry is in the pattern.
#[derive(Clone, Debug)]
pub struct SparseDerivatives {
    pub jacobian: SparsityPattern,
    /// One node per Jacobian pattern entry, in pattern order.
    pub jacobian_nodes: Vec<NodeId>,
    /// The multiplier inputs `lambda` (one per output).
    pub multipliers: Vec<NodeId>,
    /// `grad_x L`, one node per input.
    pub lagrangian_gradient: Vec<NodeId>,
    pub hessian: SparsityPattern,
    /// One node per Hessian pattern entry, in pattern order.
    pub hessian_nodes: Vec<NodeId>,
}

/// Differentiates `f` symbolically, adding the derivative nodes to its graph.
pub fn differentiate(f: &mut Function) -> SparseDerivatives {
    let x = f.input_nodes();
    let outputs = f.outputs().to_vec();
    let (n, m) = (x.len(), outputs.len());
    let g = f.graph_mut();

    let (jacobian, jacobian_nodes) = jacobian(g, &outputs, &x);

    let multipliers: Vec<NodeId> = (0..m).map(|_| g.input()).collect();
    let seeds: Vec<(NodeId, NodeId)> = outputs
        .iter()
        .copied()
        .zip(multipliers.iter().copied())
        .collect();
    let lagrangian_gradient = ReverseSweep::default().gradient(g, &seeds, &x);

    let mut entries = Vec::new();
    let mut forward = ForwardSweep::new(g, &lagrangian_gradient);
    for (k, &xk) in x.iter().enumerate() {
        // Column k of the Hessian: d grad_j / d x_k for j >= k.
        let column = forward.directional(g, xk, k);
        for (offset, node) in column.into_iter().enumerate() {
            if g.constant_value(node) != Some(0.0) {
                entries.push(((k + offset) as u32, k as u32, node));
            }
        }
    }
    entries.sort_unstable_by_key(|&(r, c, _)| (r, c));
    let hessian_nodes = entries.iter().map(|&(_, _, node)| node).collect();
    let hessian =
        SparsityPattern::from_entries(n, n, entries.iter().map(|&(r, c, _)| (r, c)).collect());

    SparseDerivatives {
        jacobian,
        jacobian_nodes,
        multipliers,
        lagrangian_gradient,
        hessian,
        hessian_nodes,
    }
}

/// The Jacobian of `outputs` with respect to `x`: one reverse sweep per output.
fn jacobian(g: &mut Graph, outputs: &[NodeId], x: &[NodeId]) -> (SparsityPattern, Vec<NodeId>) {
    let one = g.one();
    let mut sweep = ReverseSweep::default();
    let mut entries = Vec::new();
    let mut nodes = Vec::new();
    for (i, &out) in outputs.iter().enumerate() {
        let row = sweep.gradient(g, &[(out, one)], x);
        for (j, node) in row.into_iter().enumerate() {
            if g.constant_value(node) != Some(0.0) {
                entries.push((i as u32, j as u32));
                nodes.push(node);
            }
        }
    }
    (
        SparsityPattern::from_entries(outputs.len(), x.len(), entries),
        nodes,
    )
}
