//! brace-dsl: the brace modelling language and its compiler.
//!
//! Data flow: text -> [`syntax`] (pest grammar, AST with spans) -> [`check`] (names,
//! shapes, diagnostics) -> OCP IR -> [`graph`] (expression DAG) -> [`ad`] (sparse
//! derivatives) -> [`eval`] (compiled tapes) -> an NLP for brace-solvers (transcription adds that dependency).
//! [`robot`] holds rigid-body algorithms written once over any [`scalar::Scalar`].

pub mod scalar;

pub mod ad;
pub mod check;
pub mod cli;
pub mod diagnostics;
pub mod eval;
pub mod graph;
pub mod robot;
pub mod syntax;
