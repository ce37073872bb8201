//! A function with its derivatives, compiled: value, Jacobian and Hessian tapes.

use super::{CompileError, Tape};
use crate::ad::{SparseDerivatives, SparsityPattern, differentiate};
use crate::graph::{Function, NodeId};

/// `out = f(x)`, its Jacobian values and the values of the lower triangle of the Hessian
/// of `L = lambda' out`, each a tape; patterns give the positions of the values.
///
/// Only the tapes, the patterns and the (small) original function are kept: the graph
/// with the derivative nodes, often a hundred times the function's size, is dropped
/// after compilation.
#[derive(Clone, Debug)]
pub struct CompiledFunction {
    function: Function,
    jacobian_pattern: SparsityPattern,
    hessian_pattern: SparsityPattern,
    value: Tape,
    jacobian: Tape,
    value_and_jacobian: Tape,
    hessian: Tape,
    all: Tape,
}

impl CompiledFunction {
    /// Differentiates and compiles `f` (done once per stage function).
    pub fn new(function: Function) -> Result<CompiledFunction, CompileError> {
        let mut differentiated = function.clone();
        let derivatives = differentiate(&mut differentiated);
        CompiledFunction::compile(function, &differentiated, &derivatives)
    }

    /// Compiles the tapes of `function` from its differentiated copy and derivatives (for
    /// callers that also want the derivative graph, e.g. to inspect or check it).
    pub fn compile(
        function: Function,
        differentiated: &Function,
        derivatives: &SparseDerivatives,
    ) -> Result<CompiledFunction, CompileError> {
        let x = differentiated.input_nodes();
        let mut x_lambda = x.clone();
        x_lambda.extend_from_slice(&derivatives.multipliers);
        let g = differentiated.graph();
        let outputs = differentiated.outputs();
        let value = Tape::compile(g, &x, outputs)?;
        let jacobian = Tape::compile(g, &x, &derivatives.jacobian_nodes)?;
        let both: Vec<NodeId> = outputs
            .iter()
            .chain(&derivatives.jacobian_nodes)
            .copied()
            .collect();
        let value_and_jacobian = Tape::compile(g, &x, &both)?;
        let hessian = Tape::compile(g, &x_lambda, &derivatives.hessian_nodes)?;
        let everything: Vec<NodeId> = both
            .iter()
            .chain(&derivatives.hessian_nodes)
            .copied()
            .collect();
        let all = Tape::compile(g, &x_lambda, &everything)?;
        Ok(CompiledFunction {
            function,
            jacobian_pattern: derivatives.jacobian.clone(),
            hessian_pattern: derivatives.hessian.clone(),
            value,
            jacobian,
            value_and_jacobian,
            hessian,
            all,
        })
    }

    /// The function as given (without derivative nodes).
    pub fn function(&self) -> &Function {
        &self.function
    }

    pub fn n_inputs(&self) -> usize {
        self.function.n_inputs()
    }

    pub fn n_outputs(&self) -> usize {
        self.function.n_outputs()
    }

    pub fn jacobian_pattern(&self) -> &SparsityPattern {
        &self.jacobian_pattern
    }

    pub fn hessian_pattern(&self) -> &SparsityPattern {
        &self.hessian_pattern
    }

    pub fn value_tape(&self) -> &Tape {
        &self.value
    }

    pub fn jacobian_tape(&self) -> &Tape {
        &self.jacobian
    }

    /// Outputs then Jacobian values, sharing common subexpressions.
    pub fn value_and_jacobian_tape(&self) -> &Tape {
        &self.value_and_jacobian
    }

    /// Inputs `[x, lambda]`, outputs the Hessian values.
    pub fn hessian_tape(&self) -> &Tape {
        &self.hessian
    }

    /// Inputs `[x, lambda]`; outputs the values, then the Jacobian values, then the
    /// Hessian values, all from one tape that computes each shared subexpression once
    /// (for callers that need everything at the same point).
    pub fn all_tape(&self) -> &Tape {
        &self.all
    }

    /// A work buffer length sufficient for every tape of this function.
    pub fn work_len(&self) -> usize {
        [
            &self.value,
            &self.jacobian,
            &self.value_and_jacobian,
            &self.hessian,
            &self.all,
        ]
        .iter()
        .map(|t| t.work_len())
        .max()
        .unwrap_or(0)
    }

    /// `out = f(x)`.
    pub fn value(&self, x: &[f64], out: &mut [f64], work: &mut [f64]) {
        self.value.eval(x, out, work);
    }

    /// Jacobian values at `x`, in [`CompiledFunction::jacobian_pattern`] order.
    pub fn jacobian(&self, x: &[f64], values: &mut [f64], work: &mut [f64]) {
        self.jacobian.eval(x, values, work);
    }

    /// Lower-triangle Hessian values of `lambda' f` at `x`, in
    /// [`CompiledFunction::hessian_pattern`] order. `x_lambda` is `x` followed by `lambda`.
    pub fn hessian(&self, x_lambda: &[f64], values: &mut [f64], work: &mut [f64]) {
        self.hessian.eval(x_lambda, values, work);
    }
}
