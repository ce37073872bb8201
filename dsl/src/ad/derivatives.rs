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
    let m = outputs.len();
    let g = f.graph_mut();

    let (jacobian, jacobian_nodes) = jacobian(g, &outputs, &x);

    let multipliers: Vec<NodeId> = (0..m).map(|_| g.input()).collect();
    let seeds: Vec<(NodeId, NodeId)> = outputs
        .iter()
        .copied()
        .zip(multipliers.iter().copied())
        .collect();
    let lagrangian_gradient = ReverseSweep::default().gradient(g, &seeds, &x);

    let (hessian, hessian_nodes) = hessian(g, &lagrangian_gradient, &x);

    SparseDerivatives {
        jacobian,
        jacobian_nodes,
        multipliers,
        lagrangian_gradient,
        hessian,
        hessian_nodes,
    }
}

/// The lower triangle of `d gradient / d x`, a symmetric matrix: one forward sweep per
/// input. Sweeping `x_k` yields `d gradient_j / d x_k` for the inputs `j` not swept yet,
/// and skips nodes that only swept inputs' entries need, so the order of the sweeps
/// matters (a serial chain is 1.5x cheaper one way round than the other): of the natural
/// and the reversed order, the one that touches fewer nodes is used (counted first).
fn hessian(g: &mut Graph, gradient: &[NodeId], x: &[NodeId]) -> (SparsityPattern, Vec<NodeId>) {
    let natural: Vec<usize> = (0..x.len()).collect();
    let reversed: Vec<usize> = (0..x.len()).rev().collect();
    let cost = |order: &[usize]| {
        let targets: Vec<NodeId> = order.iter().map(|&j| gradient[j]).collect();
        let mut sweep = ForwardSweep::new(g, &targets);
        order
            .iter()
            .enumerate()
            .map(|(t, &k)| sweep.influence_from(x[k], t))
            .sum::<usize>()
    };
    let order = if cost(&reversed) < cost(&natural) {
        reversed
    } else {
        natural
    };
    hessian_in_order(g, gradient, x, &order)
}

fn hessian_in_order(
    g: &mut Graph,
    gradient: &[NodeId],
    x: &[NodeId],
    order: &[usize],
) -> (SparsityPattern, Vec<NodeId>) {
    let targets: Vec<NodeId> = order.iter().map(|&j| gradient[j]).collect();
    let mut forward = ForwardSweep::new(g, &targets);
    let mut entries = Vec::new();
    for (t, &k) in order.iter().enumerate() {
        let column = forward.directional(g, x[k], t);
        for (offset, node) in column.into_iter().enumerate() {
            if g.constant_value(node) != Some(0.0) {
                let j = order[t + offset];
                entries.push((j.max(k) as u32, j.min(k) as u32, node));
            }
        }
    }
    entries.sort_unstable_by_key(|&(r, c, _)| (r, c));
    let nodes = entries.iter().map(|&(_, _, node)| node).collect();
    let n = x.len();
    let pattern =
        SparsityPattern::from_entries(n, n, entries.iter().map(|&(r, c, _)| (r, c)).collect());
    (pattern, nodes)
}

/// The Jacobian of `outputs` with respect to `x`: one reverse sweep per output, or one
/// forward sweep per input, whichever touches fewer nodes (counted first, without
/// building anything).
fn jacobian(g: &mut Graph, outputs: &[NodeId], x: &[NodeId]) -> (SparsityPattern, Vec<NodeId>) {
    let mut forward = ForwardSweep::new(g, outputs);
    let reverse_cost: usize = cone_sizes(g, outputs).iter().sum();
    let forward_cost: usize = x.iter().map(|&xj| forward.influence(xj)).sum();
    let direction = if reverse_cost <= forward_cost {
        Direction::Reverse
    } else {
        Direction::Forward
    };
    jacobian_by(g, outputs, x, direction)
}

/// How a Jacobian is accumulated: by rows (reverse) or by columns (forward).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Direction {
    Reverse,
    Forward,
}

fn jacobian_by(
    g: &mut Graph,
    outputs: &[NodeId],
    x: &[NodeId],
    direction: Direction,
) -> (SparsityPattern, Vec<NodeId>) {
    let mut entries = Vec::new();
    if direction == Direction::Reverse {
        let one = g.one();
        let mut sweep = ReverseSweep::default();
        for (i, &out) in outputs.iter().enumerate() {
            let row = sweep.gradient(g, &[(out, one)], x);
            entries.extend(
                row.into_iter()
                    .enumerate()
                    .map(|(j, node)| (i as u32, j as u32, node)),
            );
        }
    } else {
        let mut forward = ForwardSweep::new(g, outputs);
        for (j, &xj) in x.iter().enumerate() {
            let column = forward.directional(g, xj, 0);
            entries.extend(
                column
                    .into_iter()
                    .enumerate()
                    .map(|(i, node)| (i as u32, j as u32, node)),
            );
        }
    }
    entries.retain(|&(_, _, node)| g.constant_value(node) != Some(0.0));
    entries.sort_unstable_by_key(|&(r, c, _)| (r, c));
    let nodes = entries.iter().map(|&(_, _, node)| node).collect();
    let pattern = SparsityPattern::from_entries(
        outputs.len(),
        x.len(),
        entries.iter().map(|&(r, c, _)| (r, c)).collect(),
    );
    (pattern, nodes)
}

/// The number of nodes each root depends on (itself included).
fn cone_sizes(g: &Graph, roots: &[NodeId]) -> Vec<usize> {
    let mut stamp = vec![u32::MAX; g.len()];
    let mut stack = Vec::new();
    roots
        .iter()
        .enumerate()
        .map(|(r, &root)| {
            let r = r as u32;
            let mut size = 0;
            stamp[root.index()] = r;
            stack.push(root);
            while let Some(id) = stack.pop() {
                size += 1;
                let node = g.node(id);
                for arg in [node.a, node.b] {
                    if arg != NodeId::NONE && stamp[arg.index()] != r {
                        stamp[arg.index()] = r;
                        stack.push(arg);
                    }
                }
            }
            size
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Both accumulation directions give the same pattern and values.
    #[test]
    fn forward_and_reverse_jacobians_agree() {
        let mut g = Graph::new();
        let x: Vec<NodeId> = (0..4).map(|_| g.input()).collect();
        let mut outputs = Vec::new();
        for i in 0..3 {
            let s = g.sin(x[i]);
            let p = g.mul(s, x[i + 1]);
            let e = g.exp(p);
            let q = g.powi(x[0], 3);
            outputs.push(g.add(e, q));
        }
        let zero_row = g.constant(2.0);
        outputs.push(zero_row);
        let (rp, rn) = jacobian_by(&mut g, &outputs, &x, Direction::Reverse);
        let (fp, fn_) = jacobian_by(&mut g, &outputs, &x, Direction::Forward);
        assert_eq!(rp, fp);
        // The two Hessian sweep orders agree too (on the gradient of output 1).
        let one = g.one();
        let grad = ReverseSweep::default().gradient(&mut g, &[(outputs[1], one)], &x);
        let (hp, hn) = hessian_in_order(&mut g, &grad, &x, &[0, 1, 2, 3]);
        let (hq, hm) = hessian_in_order(&mut g, &grad, &x, &[3, 2, 1, 0]);
        assert_eq!(hp, hq);
        assert_eq!(
            hp.entries().collect::<Vec<_>>(),
            [(0, 0), (1, 1), (2, 1), (2, 2)]
        );
        let hv = g.eval_all(&[0.3, -0.4, 0.8, 1.1]);
        for (a, b) in hn.iter().zip(&hm) {
            let (a, b) = (hv[a.index()], hv[b.index()]);
            assert!((a - b).abs() <= 1e-14 * (1.0 + a.abs()), "{a} vs {b}");
        }
        // Row i depends on x0, x_i and x_{i+1}; the constant row on nothing.
        assert_eq!(rp.nnz(), 2 + 3 + 3);
        let values = g.eval_all(&[0.3, -0.4, 0.8, 1.1]);
        for (r, f) in rn.iter().zip(&fn_) {
            let (a, b) = (values[r.index()], values[f.index()]);
            assert!((a - b).abs() <= 1e-15 * (1.0 + a.abs()), "{a} vs {b}");
        }
    }
}
