//! Functions over the graph: named input vectors mapped to one output vector.
//!
//! A function is built once (a stage function of an optimal control problem is
//! independent of the number of mesh points) and then differentiated and compiled.

use std::fmt;

use super::op::Op;
use super::trace::{Sym, trace};
use super::{Graph, NodeId};

/// One named input vector of a [`Function`].
#[derive(Clone, Debug)]
pub struct InputVector {
    pub name: String,
    pub nodes: Vec<NodeId>,
}

/// Why a function could not be built.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum FunctionError {
    DuplicateInputName(String),
    /// A declared input node is not an input of the graph, or is declared twice.
    NotAnInput {
        name: String,
        node: NodeId,
    },
    /// An output depends on an input node that was not declared.
    UndeclaredInput {
        output: usize,
        node: NodeId,
    },
    NodeOutOfRange(NodeId),
}

impl fmt::Display for FunctionError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FunctionError::DuplicateInputName(name) => {
                write!(f, "input vector `{name}` is declared twice")
            }
            FunctionError::NotAnInput { name, node } => write!(
                f,
                "input vector `{name}` contains node #{} which is not a distinct graph input",
                node.0
            ),
            FunctionError::UndeclaredInput { output, node } => write!(
                f,
                "output {output} depends on input node #{} which is not a declared input",
                node.0
            ),
            FunctionError::NodeOutOfRange(node) => {
                write!(f, "node #{} is not in the graph", node.0)
            }
        }
    }
}

impl std::error::Error for FunctionError {}

/// A function `out = f(x)` where `x` is the concatenation of its named input vectors in
/// declaration order.
#[derive(Clone, Debug)]
pub struct Function {
    name: String,
    graph: Graph,
    inputs: Vec<InputVector>,
    outputs: Vec<NodeId>,
}

impl Function {
    /// Builds a function from a graph, checking that the inputs are distinct input nodes
    /// and that the outputs depend on declared inputs only.
    pub fn from_graph(
        name: impl Into<String>,
        graph: Graph,
        inputs: Vec<InputVector>,
        outputs: Vec<NodeId>,
    ) -> Result<Function, FunctionError> {
        let mut declared = vec![false; graph.len()];
        for (i, input) in inputs.iter().enumerate() {
            if inputs[..i].iter().any(|other| other.name == input.name) {
                return Err(FunctionError::DuplicateInputName(input.name.clone()));
            }
            for &node in &input.nodes {
                let ok = node.index() < graph.len()
                    && matches!(graph.node(node).op, Op::Input(_))
                    && !declared[node.index()];
                if !ok {
                    return Err(FunctionError::NotAnInput {
                        name: input.name.clone(),
                        node,
                    });
                }
                declared[node.index()] = true;
            }
        }
        for &out in &outputs {
            if out.index() >= graph.len() {
                return Err(FunctionError::NodeOutOfRange(out));
            }
        }
        let undeclared = |cone: &[bool]| {
            (0..cone.len())
                .find(|&i| cone[i] && matches!(graph.nodes()[i].op, Op::Input(_)) && !declared[i])
        };
        // One pass over the cone of all outputs; only on error find the culprit output.
        if let Some(node) = undeclared(&graph.cone(&outputs)) {
            let output = (0..outputs.len())
                .find(|&k| undeclared(&graph.cone(&outputs[k..=k])).is_some())
                .unwrap_or(0);
            return Err(FunctionError::UndeclaredInput {
                output,
                node: NodeId(node as u32),
            });
        }
        Ok(Function {
            name: name.into(),
            graph,
            inputs,
            outputs,
        })
    }

    /// Traces `body` over fresh input vectors of the given names and lengths.
    ///
    /// ```
    /// use brace_dsl::graph::Function;
    /// use brace_dsl::scalar::Scalar;
    /// let f = Function::trace("f", &[("x", 2), ("p", 1)], |args| {
    ///     let (x, p) = (&args[0], args[1][0]);
    ///     vec![x[0] * x[1] + p, (x[0] * p).sin()]
    /// })
    /// .unwrap();
    /// assert_eq!(f.eval(&[2.0, 3.0, 1.0]), vec![7.0, 2.0_f64.sin()]);
    /// ```
    pub fn trace(
        name: impl Into<String>,
        inputs: &[(&str, usize)],
        body: impl FnOnce(&[Vec<Sym>]) -> Vec<Sym>,
    ) -> Result<Function, FunctionError> {
        let (graph, (input_nodes, outputs)) = trace(|| {
            let args: Vec<Vec<Sym>> = inputs.iter().map(|&(_, n)| Sym::inputs(n)).collect();
            let outputs: Vec<NodeId> = body(&args).into_iter().map(Sym::node).collect();
            let input_nodes: Vec<Vec<NodeId>> = args
                .iter()
                .map(|v| v.iter().map(|s| s.node()).collect())
                .collect();
            (input_nodes, outputs)
        });
        let inputs = inputs
            .iter()
            .zip(input_nodes)
            .map(|(&(name, _), nodes)| InputVector {
                name: name.to_string(),
                nodes,
            })
            .collect();
        Function::from_graph(name, graph, inputs, outputs)
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    pub fn graph(&self) -> &Graph {
        &self.graph
    }

    /// The graph, for adding derivative nodes (existing nodes never change).
    pub fn graph_mut(&mut self) -> &mut Graph {
        &mut self.graph
    }

    pub fn inputs(&self) -> &[InputVector] {
        &self.inputs
    }

    pub fn outputs(&self) -> &[NodeId] {
        &self.outputs
    }

    /// The input nodes in argument order (the concatenated `x`).
    pub fn input_nodes(&self) -> Vec<NodeId> {
        self.inputs
            .iter()
            .flat_map(|v| v.nodes.iter().copied())
            .collect()
    }

    /// Where the named input vector starts in the concatenated `x`.
    pub fn input_offset(&self, name: &str) -> Option<usize> {
        let mut offset = 0;
        for v in &self.inputs {
            if v.name == name {
                return Some(offset);
            }
            offset += v.nodes.len();
        }
        None
    }

    /// Length of the concatenated input `x`.
    pub fn n_inputs(&self) -> usize {
        self.inputs.iter().map(|v| v.nodes.len()).sum()
    }

    pub fn n_outputs(&self) -> usize {
        self.outputs.len()
    }

    /// Graph input values (indexed by `Input(i)`) for the argument vector `x`.
    ///
    /// # Panics
    /// If `x` does not have [`Function::n_inputs`] values (a programmer error).
    pub fn graph_inputs(&self, x: &[f64]) -> Vec<f64> {
        assert_eq!(
            x.len(),
            self.n_inputs(),
            "argument length of function `{}`",
            self.name
        );
        let mut values = vec![0.0; self.graph.n_inputs()];
        for (&node, &xi) in self.input_nodes().iter().zip(x) {
            if let Op::Input(k) = self.graph.node(node).op {
                values[k as usize] = xi;
            }
        }
        values
    }

    /// Evaluates the outputs by interpreting the graph (slow; for checks).
    pub fn eval(&self, x: &[f64]) -> Vec<f64> {
        let values = self.graph.eval_all(&self.graph_inputs(x));
        self.outputs.iter().map(|o| values[o.index()]).collect()
    }
}
