//! The defect stage function of a problem file and a generic point of its inputs: what the
//! tests that compare lowered dynamics graphs share (inverse_dynamics_form, robot_params).

#![allow(dead_code)]

use brace_dsl::graph::Function;
use brace_dsl::transcribe::stages::Builder;

/// The defect stage function of the problem in `source` (panics with the diagnostics).
pub fn defect_of(source: &str) -> Function {
    let compiled = brace_dsl::compile(source).unwrap_or_else(|e| panic!("{e}"));
    let builder = Builder::new(&compiled.model).unwrap_or_else(|e| panic!("{e:?}"));
    builder
        .defect()
        .unwrap_or_else(|e| panic!("{e:?}"))
        .function
}

/// A generic point of `f`'s inputs, every entry in [-0.3, 0.3] (for a floating base's
/// MRPs, |psi| < 1: away from their singularity).
pub fn point(f: &Function) -> Vec<f64> {
    (0..f.n_inputs())
        .map(|i| 0.3 * ((i as f64) * 0.77).sin())
        .collect()
}
