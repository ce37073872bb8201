//! Symbolic differentiation on the graph: derivative expressions become new nodes of the
//! same hash-consed graph, so common subexpressions between values, Jacobian and Hessian
//! are shared when they are compiled together.
//!
//! Both sweeps visit only the nodes that carry a non-zero tangent or adjoint (a heap
//! ordered by node id), so one sweep costs time proportional to the cone it touches, not
//! to the whole graph.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use crate::graph::op::Arity;
use crate::graph::{Graph, NodeId};

fn is_zero(g: &Graph, id: NodeId) -> bool {
    g.constant_value(id) == Some(0.0)
}

fn is_constant(g: &Graph, id: NodeId) -> bool {
    g.constant_value(id).is_some()
}

/// Reverse accumulation building adjoint nodes; reusable across sweeps (its buffers are
/// reset after each sweep).
#[derive(Default)]
pub struct ReverseSweep {
    adjoints: Vec<NodeId>,
    touched: Vec<u32>,
    heap: BinaryHeap<u32>,
}

impl ReverseSweep {
    /// Adjoint nodes `d (sum_s w_s * s) / d wrt_j` for seeds `(s, w_s)` (weights are nodes).
    pub fn gradient(
        &mut self,
        g: &mut Graph,
        seeds: &[(NodeId, NodeId)],
        wrt: &[NodeId],
    ) -> Vec<NodeId> {
        let n0 = g.len();
        if self.adjoints.len() < n0 {
            self.adjoints.resize(n0, NodeId::NONE);
        }
        for &(s, w) in seeds {
            self.accumulate(g, s, w);
        }
        while let Some(i) = self.heap.pop() {
            let i = NodeId(i);
            let node = g.node(i);
            let bar = self.adjoints[i.index()];
            if node.op.arity() == Arity::Leaf || is_zero(g, bar) {
                continue;
            }
            let args: &[(NodeId, bool)] = match node.op.arity() {
                Arity::Binary => &[(node.a, false), (node.b, true)],
                _ => &[(node.a, false)],
            };
            for &(arg, wrt_b) in args {
                if is_constant(g, arg) {
                    continue;
                }
                let d = node.op.partial_symbolic(g, wrt_b, node.a, node.b, i);
                let contribution = g.mul(bar, d);
                self.accumulate(g, arg, contribution);
            }
        }
        let result = wrt
            .iter()
            .map(|w| match self.adjoints.get(w.index()) {
                Some(&a) if a != NodeId::NONE => a,
                _ => g.zero(),
            })
            .collect();
        for &t in &self.touched {
            self.adjoints[t as usize] = NodeId::NONE;
        }
        self.touched.clear();
        result
    }

    fn accumulate(&mut self, g: &mut Graph, target: NodeId, contribution: NodeId) {
        if is_zero(g, contribution) {
            return;
        }
        let slot = &mut self.adjoints[target.index()];
        if *slot == NodeId::NONE {
            *slot = contribution;
            self.touched.push(target.0);
            self.heap.push(target.0);
        } else {
            let sum = g.add(*slot, contribution);
            self.adjoints[target.index()] = sum;
        }
    }
}

/// Forward propagation of tangent nodes from one input at a time, restricted to the cone
/// of a list of target nodes (nodes outside it are never differentiated). A sweep may ask
/// only for the targets from some index on (the lower triangle of a Hessian column), and
/// then skips nodes that only earlier targets depend on.
pub struct ForwardSweep {
    targets: Vec<NodeId>,
    /// The largest index `t` such that the node is in the cone of `targets[t]`.
    last_target: Vec<u32>,
    /// `users[user_start[i]..user_start[i+1]]`: nodes of the cone that take node `i` as
    /// an argument.
    user_start: Vec<u32>,
    users: Vec<u32>,
    tangents: Vec<NodeId>,
    /// Partial derivative nodes `[dy/da, dy/db]`, built on first use and shared by all
    /// sweeps (saves a hash lookup per edge and sweep).
    partials: Vec<[NodeId; 2]>,
    queued: Vec<bool>,
    touched: Vec<u32>,
    heap: BinaryHeap<Reverse<u32>>,
}

const OUTSIDE: u32 = u32::MAX;

impl ForwardSweep {
    /// Prepares sweeps whose results are read at `targets`.
    pub fn new(g: &Graph, targets: &[NodeId]) -> ForwardSweep {
        let n = g.len();
        let mut last_target = vec![OUTSIDE; n];
        for (t, target) in targets.iter().enumerate() {
            last_target[target.index()] = t as u32;
        }
        let args = |i: usize| {
            let node = g.nodes()[i];
            let a = (node.op.arity() != Arity::Leaf).then_some(node.a);
            let b = (node.op.arity() == Arity::Binary && node.b != node.a).then_some(node.b);
            [a, b].into_iter().flatten()
        };
        for i in (0..n).rev() {
            let t = last_target[i];
            if t != OUTSIDE {
                for arg in args(i) {
                    let slot = &mut last_target[arg.index()];
                    if *slot == OUTSIDE || *slot < t {
                        *slot = t;
                    }
                }
            }
        }
        let in_cone = |i: usize| last_target[i] != OUTSIDE;
        let mut count = vec![0u32; n + 1];
        for i in (0..n).filter(|&i| in_cone(i)) {
            for arg in args(i) {
                count[arg.index() + 1] += 1;
            }
        }
        for i in 0..n {
            count[i + 1] += count[i];
        }
        let mut fill = count.clone();
        let mut users = vec![0u32; count[n] as usize];
        for i in (0..n).filter(|&i| in_cone(i)) {
            for arg in args(i) {
                users[fill[arg.index()] as usize] = i as u32;
                fill[arg.index()] += 1;
            }
        }
        ForwardSweep {
            targets: targets.to_vec(),
            last_target,
            user_start: count,
            users,
            tangents: vec![NodeId::NONE; n],
            partials: vec![[NodeId::NONE; 2]; n],
            queued: vec![false; n],
            touched: Vec::new(),
            heap: BinaryHeap::new(),
        }
    }

    /// Tangent nodes `d targets[t] / d seed` for `t >= from`.
    pub fn directional(&mut self, g: &mut Graph, seed: NodeId, from: usize) -> Vec<NodeId> {
        let from = from as u32;
        self.tangents[seed.index()] = g.one();
        self.touched.push(seed.0);
        self.push_users(seed, from);
        while let Some(Reverse(i)) = self.heap.pop() {
            let i = NodeId(i);
            let node = g.node(i);
            let mut tangent = g.zero();
            let args: &[(NodeId, bool)] = match node.op.arity() {
                Arity::Binary => &[(node.a, false), (node.b, true)],
                _ => &[(node.a, false)],
            };
            for &(arg, wrt_b) in args {
                let t_arg = self.tangents[arg.index()];
                if t_arg == NodeId::NONE {
                    continue;
                }
                let cached = &mut self.partials[i.index()][usize::from(wrt_b)];
                if *cached == NodeId::NONE {
                    *cached = node.op.partial_symbolic(g, wrt_b, node.a, node.b, i);
                }
                let term = g.mul(*cached, t_arg);
                tangent = g.add(tangent, term);
            }
            if !is_zero(g, tangent) {
                self.tangents[i.index()] = tangent;
                self.touched.push(i.0);
                self.push_users(i, from);
            }
        }
        let result = self.targets[from as usize..]
            .iter()
            .map(|t| match self.tangents[t.index()] {
                NodeId::NONE => g.zero(),
                tangent => tangent,
            })
            .collect();
        for &t in &self.touched {
            self.tangents[t as usize] = NodeId::NONE;
            self.queued[t as usize] = false;
        }
        self.touched.clear();
        result
    }

    /// How many nodes of the cone depend on `seed`: the cost of one sweep from it,
    /// counted without building nodes.
    pub fn influence(&mut self, seed: NodeId) -> usize {
        self.influence_from(seed, 0)
    }

    /// [`ForwardSweep::influence`] of a sweep that reads only `targets[from..]`.
    pub fn influence_from(&mut self, seed: NodeId, from: usize) -> usize {
        let from = from as u32;
        let mut stack = vec![seed.0];
        while let Some(i) = stack.pop() {
            let (start, end) = (self.user_start[i as usize], self.user_start[i as usize + 1]);
            for k in start..end {
                let user = self.users[k as usize];
                if !self.queued[user as usize] && self.last_target[user as usize] >= from {
                    self.queued[user as usize] = true;
                    self.touched.push(user);
                    stack.push(user);
                }
            }
        }
        let count = self.touched.len();
        for &t in &self.touched {
            self.queued[t as usize] = false;
        }
        self.touched.clear();
        count
    }

    fn push_users(&mut self, i: NodeId, from: u32) {
        let (start, end) = (self.user_start[i.index()], self.user_start[i.index() + 1]);
        for k in start..end {
            let user = self.users[k as usize] as usize;
            if !self.queued[user] && self.last_target[user] >= from {
                self.queued[user] = true;
                self.heap.push(Reverse(user as u32));
                // Remember to clear the flag even if the user's tangent turns out zero.
                self.touched.push(user as u32);
            }
        }
    }
}
