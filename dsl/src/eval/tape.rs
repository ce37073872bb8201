//! A flat instruction tape `(op, in0, in1, out)` over a work array, compiled from a set of
//! output nodes of a graph. Work slots are reused: a slot is freed after the last
//! instruction that reads it (liveness-based register allocation in one forward pass, as
//! node ids are a topological order).

use std::fmt;

use crate::graph::op::{Arity, Op};
use crate::graph::{Graph, NodeId};

/// Instruction codes: the graph operations plus loads and stores.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
enum Code {
    /// `work[out] = constants[a]`
    Const,
    /// `work[out] = inputs[a]`
    Input,
    /// `outputs[out] = work[a]`
    Store,
    Add,
    Sub,
    Mul,
    Div,
    Neg,
    Square,
    /// `work[a]^n`, `n = b as i32`
    PowI,
    /// `work[a]^constants[b]`
    PowC,
    Pow,
    Sin,
    Cos,
    Tan,
    Exp,
    Log,
    Sqrt,
    Abs,
    Sign,
}

#[derive(Clone, Copy, Debug)]
struct Instr {
    code: Code,
    a: u32,
    b: u32,
    out: u32,
}

/// Why a tape could not be compiled.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum CompileError {
    /// An output depends on an input node that is not among the tape's arguments.
    MissingArgument(NodeId),
    /// An argument node is not an input node of the graph, or appears twice.
    BadArgument(NodeId),
    NodeOutOfRange(NodeId),
}

impl fmt::Display for CompileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CompileError::MissingArgument(n) => {
                write!(
                    f,
                    "an output depends on input node #{} which is not an argument",
                    n.0
                )
            }
            CompileError::BadArgument(n) => {
                write!(f, "argument node #{} is not a distinct input node", n.0)
            }
            CompileError::NodeOutOfRange(n) => write!(f, "node #{} is not in the graph", n.0),
        }
    }
}

impl std::error::Error for CompileError {}

/// A compiled evaluator of some output nodes as a function of some argument nodes.
#[derive(Clone, Debug)]
pub struct Tape {
    instrs: Vec<Instr>,
    constants: Vec<f64>,
    n_inputs: usize,
    n_outputs: usize,
    work_len: usize,
}

impl Tape {
    /// Compiles `outputs` as a function of `args` (input nodes, in argument order).
    pub fn compile(
        graph: &Graph,
        args: &[NodeId],
        outputs: &[NodeId],
    ) -> Result<Tape, CompileError> {
        let n = graph.len();
        if let Some(&bad) = outputs.iter().find(|o| o.index() >= n) {
            return Err(CompileError::NodeOutOfRange(bad));
        }
        const NOT_ARG: u32 = u32::MAX;
        let mut arg_position = vec![NOT_ARG; n];
        for (pos, &arg) in args.iter().enumerate() {
            let ok = arg.index() < n
                && matches!(graph.node(arg).op, Op::Input(_))
                && arg_position[arg.index()] == NOT_ARG;
            if !ok {
                return Err(CompileError::BadArgument(arg));
            }
            arg_position[arg.index()] = pos as u32;
        }
        let needed = graph.cone(outputs);

        // Liveness: the last node (in id order) that reads each node.
        const NEVER: u32 = u32::MAX;
        let mut last_use = vec![NEVER; n];
        for i in (0..n).filter(|&i| needed[i]) {
            let node = graph.nodes()[i];
            for arg in node_args(graph, i) {
                last_use[arg.index()] = i as u32;
            }
            if let Op::Input(_) = node.op
                && arg_position[i] == NOT_ARG
            {
                return Err(CompileError::MissingArgument(NodeId(i as u32)));
            }
        }
        // Outputs computed by each node (a node may be several outputs).
        let mut stores: Vec<(u32, u32)> = outputs
            .iter()
            .enumerate()
            .map(|(k, o)| (o.0, k as u32))
            .collect();
        stores.sort_unstable();

        let mut instrs = Vec::new();
        let mut constants = Vec::new();
        let mut slot_of = vec![u32::MAX; n];
        let mut free: Vec<u32> = Vec::new();
        let mut work_len = 0u32;
        let mut next_store = 0;
        for i in (0..n).filter(|&i| needed[i]) {
            let node = graph.nodes()[i];
            // Free arguments read for the last time here before choosing the result slot:
            // an instruction reads its arguments before writing its result.
            let (a_slot, b_slot) = (slot(&slot_of, node.a), slot(&slot_of, node.b));
            for arg in node_args(graph, i) {
                if last_use[arg.index()] == i as u32 {
                    free.push(slot_of[arg.index()]);
                }
            }
            let out = free.pop().unwrap_or_else(|| {
                work_len += 1;
                work_len - 1
            });
            slot_of[i] = out;
            let (code, a, b) = match node.op {
                Op::Const(bits) => {
                    constants.push(f64::from_bits(bits));
                    (Code::Const, (constants.len() - 1) as u32, 0)
                }
                Op::Input(_) => (Code::Input, arg_position[i], 0),
                Op::Add => (Code::Add, a_slot, b_slot),
                Op::Sub => (Code::Sub, a_slot, b_slot),
                Op::Mul => (Code::Mul, a_slot, b_slot),
                Op::Div => (Code::Div, a_slot, b_slot),
                Op::Pow => (Code::Pow, a_slot, b_slot),
                Op::Neg => (Code::Neg, a_slot, 0),
                Op::PowI(2) => (Code::Square, a_slot, 0),
                Op::PowI(k) => (Code::PowI, a_slot, k as u32),
                Op::PowC(bits) => {
                    constants.push(f64::from_bits(bits));
                    (Code::PowC, a_slot, (constants.len() - 1) as u32)
                }
                Op::Sin => (Code::Sin, a_slot, 0),
                Op::Cos => (Code::Cos, a_slot, 0),
                Op::Tan => (Code::Tan, a_slot, 0),
                Op::Exp => (Code::Exp, a_slot, 0),
                Op::Log => (Code::Log, a_slot, 0),
                Op::Sqrt => (Code::Sqrt, a_slot, 0),
                Op::Abs => (Code::Abs, a_slot, 0),
                Op::Sign => (Code::Sign, a_slot, 0),
            };
            instrs.push(Instr { code, a, b, out });
            while next_store < stores.len() && stores[next_store].0 == i as u32 {
                instrs.push(Instr {
                    code: Code::Store,
                    a: out,
                    b: 0,
                    out: stores[next_store].1,
                });
                next_store += 1;
            }
            if last_use[i] == NEVER {
                free.push(out);
            }
        }
        Ok(Tape {
            instrs,
            constants,
            n_inputs: args.len(),
            n_outputs: outputs.len(),
            work_len: work_len as usize,
        })
    }

    pub fn n_inputs(&self) -> usize {
        self.n_inputs
    }

    pub fn n_outputs(&self) -> usize {
        self.n_outputs
    }

    /// Length of the work buffer [`Tape::eval`] needs.
    pub fn work_len(&self) -> usize {
        self.work_len
    }

    /// Number of instructions (loads and stores included).
    pub fn len(&self) -> usize {
        self.instrs.len()
    }

    pub fn is_empty(&self) -> bool {
        self.instrs.is_empty()
    }

    /// Evaluates the tape: `outputs[k]` receives output `k`. Allocates nothing.
    ///
    /// # Panics
    /// If a slice is shorter than [`Tape::n_inputs`], [`Tape::n_outputs`] or
    /// [`Tape::work_len`] (a programmer error; checked once per call).
    pub fn eval(&self, inputs: &[f64], outputs: &mut [f64], work: &mut [f64]) {
        assert!(inputs.len() >= self.n_inputs, "tape input slice too short");
        assert!(
            outputs.len() >= self.n_outputs,
            "tape output slice too short"
        );
        assert!(work.len() >= self.work_len, "tape work buffer too short");
        let c = &self.constants;
        for ins in &self.instrs {
            let (a, b, out) = (ins.a as usize, ins.b as usize, ins.out as usize);
            let value = match ins.code {
                Code::Const => c[a],
                Code::Input => inputs[a],
                Code::Store => {
                    outputs[out] = work[a];
                    continue;
                }
                Code::Add => work[a] + work[b],
                Code::Sub => work[a] - work[b],
                Code::Mul => work[a] * work[b],
                Code::Div => work[a] / work[b],
                Code::Neg => -work[a],
                Code::Square => work[a] * work[a],
                Code::PowI => work[a].powi(ins.b as i32),
                Code::PowC => work[a].powf(c[b]),
                Code::Pow => work[a].powf(work[b]),
                Code::Sin => work[a].sin(),
                Code::Cos => work[a].cos(),
                Code::Tan => work[a].tan(),
                Code::Exp => work[a].exp(),
                Code::Log => work[a].ln(),
                Code::Sqrt => work[a].sqrt(),
                Code::Abs => work[a].abs(),
                Code::Sign => crate::graph::op::sign(work[a]),
            };
            work[out] = value;
        }
    }

    /// Convenience: evaluates into a fresh vector (allocates; for tests and tools).
    pub fn eval_to_vec(&self, inputs: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; self.n_outputs];
        let mut work = vec![0.0; self.work_len];
        self.eval(inputs, &mut out, &mut work);
        out
    }
}

fn slot(slot_of: &[u32], arg: NodeId) -> u32 {
    if arg == NodeId::NONE {
        0
    } else {
        slot_of[arg.index()]
    }
}

/// The distinct arguments of node `i`.
fn node_args(graph: &Graph, i: usize) -> impl Iterator<Item = NodeId> {
    let node = graph.nodes()[i];
    let a = (node.op.arity() != Arity::Leaf).then_some(node.a);
    let b = (node.op.arity() == Arity::Binary && node.b != node.a).then_some(node.b);
    [a, b].into_iter().flatten()
}
