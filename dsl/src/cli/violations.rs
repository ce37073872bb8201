//! Where a solve that did not meet its constraints left them, in the model's terms: each
//! violated constraint with its source line and the row and mesh point of its worst entry
//! (printed after a solve that failed, listed in solution.json's `violations`).

use std::fmt::Write as _;

use brace_solvers::Nlp;
use serde_json::{Value, json};

use crate::diagnostics::SourceMap;
use crate::transcribe::stages::DEFECT_LABEL;
use crate::transcribe::{Transcription, Violation};

/// Rows further than this from their bounds are reported by the constraint they belong to.
pub(super) const VIOLATION_TOL: f64 = 1e-6;
/// The constraints printed after a solve that did not succeed (solution.json lists all).
pub(super) const SHOWN: usize = 5;

/// The model's constraints off their bounds at `x`, the worst first (none if the
/// constraints cannot be evaluated there).
pub fn at(transcription: &mut Transcription, x: &[f64]) -> Vec<Violation> {
    let nlp = &mut transcription.nlp;
    let mut g = vec![0.0; nlp.num_constraints()];
    if nlp.constraints(x, &mut g).is_err() {
        return Vec::new();
    }
    nlp.violations(&g, VIOLATION_TOL)
}

/// Where in the mesh a violation is, in words.
fn violation_place(v: &Violation) -> String {
    let at = match v.point {
        None => "summed over the mesh".to_string(),
        Some(k) if v.interval => format!("interval {k}"),
        Some(k) => format!("mesh point {k}"),
    };
    if v.rows > 1 {
        format!("{at}, row {} of {}", v.row + 1, v.rows)
    } else {
        at
    }
}

/// Where a violated constraint is written (`file:line:col`) and its source text (the
/// dynamics by name: the defect's span is only the first equation's).
fn violation_source(sources: &SourceMap, v: &Violation) -> (Option<String>, String) {
    match v.span {
        Some(span) if v.label == DEFECT_LABEL => (Some(sources.place(span)), "the dynamics".into()),
        Some(span) => (Some(sources.place(span)), sources.excerpt(span)),
        None => (None, v.label.clone()),
    }
}

/// The `SHOWN` worst constraints, one line each: where in the model, the source, by how
/// much and where in the mesh.
pub fn report(sources: &SourceMap, violations: &[Violation]) -> String {
    let mut out =
        String::from("brace: the constraints furthest from their bounds where the solver stopped:");
    for v in violations.iter().take(SHOWN) {
        let source = match violation_source(sources, v) {
            (Some(at), text) => format!("{at}  {text}"),
            (None, text) => text,
        };
        let amount = if v.amount.is_finite() {
            format!("by {:.3e}", v.amount)
        } else {
            "not finite".to_string()
        };
        let _ = write!(out, "\n  {source}  {amount} ({})", violation_place(v));
    }
    and_more(&mut out, violations.len(), "violations");
    out
}

/// The line that says how many of `listed` a report left out, and where they all are.
pub(super) fn and_more(out: &mut String, listed: usize, key: &str) {
    if listed > SHOWN {
        let _ = write!(
            out,
            "\n  and {} more (solution.json `{key}`)",
            listed - SHOWN
        );
    }
}

pub fn to_json(sources: &SourceMap, violations: &[Violation]) -> Value {
    Value::Array(
        violations
            .iter()
            .map(|v| {
                let (at, source) = violation_source(sources, v);
                json!({
                    "constraint": v.label,
                    "at": at,
                    "source": source,
                    "where": violation_place(v),
                    "violation": v.amount,
                })
            })
            .collect(),
    )
}
