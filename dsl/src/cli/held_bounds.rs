//! After a solve ends `locally_infeasible`: the bounds of the model's decisions that hold
//! the violated constraints off. A decision at one of its bounds is named when moving it
//! past that bound would reduce the violation (the sign of the l1 violation's gradient
//! there). The violation report names only rows; what keeps them violated is often a
//! bound written elsewhere (a state bound against an end condition).

use std::collections::BTreeMap;
use std::fmt::Write as _;

use brace_solvers::Nlp;
use serde_json::{Value, json};

use crate::check::ir::{Decl, Model};
use crate::diagnostics::{FileId, SourceMap, Span};
use crate::transcribe::Transcription;

use super::violations::{SHOWN, VIOLATION_TOL, and_more};

/// A decision this close to a bound (relative to max(1, |bound|)) is at it.
const AT_BOUND: f64 = 1e-6;

/// One bound of one entry of a declaration that holds the violation, at the mesh points
/// (or intervals) where it does.
#[derive(Debug, Clone, PartialEq)]
pub struct HeldBound {
    /// `state`, `control`, `node control` or `var`.
    pub kind: &'static str,
    pub entry: String,
    pub span: Span,
    pub upper: bool,
    pub bound: f64,
    /// Mesh points or intervals (empty for a var).
    pub points: Vec<usize>,
    pub interval: bool,
}

/// Where decision `i` comes from: its kind of declaration, the declaration and its entry,
/// and its mesh point or interval.
struct Source<'m> {
    kind: &'static str,
    decl: &'m Decl,
    entry: usize,
    k: Option<usize>,
    interval: bool,
}

/// The source of decision `i` (`None` for the unknowns the transcription adds: slopes,
/// midpoints, robust auxiliaries).
fn decision<'m>(model: &'m Model, t: &Transcription, i: usize) -> Option<Source<'m>> {
    let l = &t.layout;
    let of = |kind, decls: &'m [Decl], mut r: usize, k, interval| {
        decls.iter().find_map(|decl| {
            if r < decl.shape.len() {
                Some(Source {
                    kind,
                    decl,
                    entry: r,
                    k,
                    interval,
                })
            } else {
                r -= decl.shape.len();
                None
            }
        })
    };
    if i >= l.vars() {
        return of("var", &model.vars, i - l.vars(), None, false);
    }
    let stride = l.point() + l.nu + l.nw;
    let (k, r) = (i / stride, i % stride);
    if r < l.nx {
        of("state", &model.states, r, Some(k), false)
    } else if r < l.point() {
        of(
            "node control",
            &model.node_controls,
            r - l.nx,
            Some(k),
            false,
        )
    } else if r < l.point() + l.nu {
        of("control", &model.controls, r - l.point(), Some(k), true)
    } else {
        None
    }
}

/// The bounds holding the violated rows at `x`, grouped by entry and side (none if the
/// constraints or their Jacobian cannot be evaluated there).
pub fn at(model: &Model, t: &mut Transcription, x: &[f64]) -> Vec<HeldBound> {
    let nlp = &mut t.nlp;
    let (n, m) = (nlp.num_variables(), nlp.num_constraints());
    let mut g = vec![0.0; m];
    let structure = nlp.jacobian_structure();
    let mut jac = vec![0.0; structure.len()];
    if nlp.constraints(x, &mut g).is_err() || nlp.jacobian_values(x, &mut jac).is_err() {
        return Vec::new();
    }
    let (mut g_l, mut g_u) = (vec![0.0; m], vec![0.0; m]);
    nlp.constraint_bounds(&mut g_l, &mut g_u);
    let (mut x_l, mut x_u) = (vec![0.0; n], vec![0.0; n]);
    nlp.variable_bounds(&mut x_l, &mut x_u);
    // the gradient of sum of |violation| over the violated rows
    let sign: Vec<f64> = (0..m)
        .map(|r| {
            if g[r] > g_u[r] + VIOLATION_TOL {
                1.0
            } else if g[r] < g_l[r] - VIOLATION_TOL {
                -1.0
            } else {
                0.0
            }
        })
        .collect();
    let mut grad = vec![0.0; n];
    for (&(r, c), v) in structure.iter().zip(&jac) {
        grad[c] += sign[r] * v;
    }
    let scale = grad.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    // keyed by declaration (its source file and position), entry and side
    let mut groups: BTreeMap<(FileId, u32, usize, bool), HeldBound> = BTreeMap::new();
    for i in 0..n {
        if x_l[i] == x_u[i] || grad[i].abs() <= 1e-6 * scale || grad[i] == 0.0 {
            continue;
        }
        let near = |b: f64| b.is_finite() && (x[i] - b).abs() <= AT_BOUND * b.abs().max(1.0);
        // past the upper bound is +x: it helps where the gradient is negative
        let upper = if grad[i] < 0.0 && near(x_u[i]) {
            true
        } else if grad[i] > 0.0 && near(x_l[i]) {
            false
        } else {
            continue;
        };
        let Some(source) = decision(model, t, i) else {
            continue;
        };
        let span = source.decl.span;
        let key = (span.file, span.start, source.entry, upper);
        let held = groups.entry(key).or_insert(HeldBound {
            kind: source.kind,
            entry: source.decl.entry_label(source.entry),
            span: source.decl.span,
            upper,
            bound: if upper { x_u[i] } else { x_l[i] },
            points: Vec::new(),
            interval: source.interval,
        });
        held.points.extend(source.k);
    }
    groups.into_values().collect()
}

/// Mesh points as runs: `3-10, 12`.
fn runs(points: &[usize]) -> String {
    let mut out = String::new();
    let mut i = 0;
    while i < points.len() {
        let mut j = i;
        while j + 1 < points.len() && points[j + 1] == points[j] + 1 {
            j += 1;
        }
        if !out.is_empty() {
            out.push_str(", ");
        }
        let _ = if j > i {
            write!(out, "{}-{}", points[i], points[j])
        } else {
            write!(out, "{}", points[i])
        };
        i = j + 1;
    }
    out
}

fn describe(h: &HeldBound) -> String {
    let side = if h.upper { "upper" } else { "lower" };
    let place = match (h.points.len(), h.interval) {
        (0, _) => String::new(),
        (1, true) => format!(" (interval {})", runs(&h.points)),
        (1, false) => format!(" (mesh point {})", runs(&h.points)),
        (_, true) => format!(" (intervals {})", runs(&h.points)),
        (_, false) => format!(" (mesh points {})", runs(&h.points)),
    };
    format!(
        "{} `{}` at its {side} bound {}{place}",
        h.kind, h.entry, h.bound
    )
}

/// The `SHOWN` first held bounds, one line each, under a heading.
pub fn report(sources: &SourceMap, held: &[HeldBound]) -> String {
    let mut out = String::from(
        "brace: bounds that hold those constraints off (moving past them would reduce the violation):",
    );
    for h in held.iter().take(SHOWN) {
        let _ = write!(out, "\n  {}  {}", sources.place(h.span), describe(h));
    }
    and_more(&mut out, held.len(), "held_bounds");
    out
}

pub fn to_json(sources: &SourceMap, held: &[HeldBound]) -> Value {
    Value::Array(
        held.iter()
            .map(|h| {
                json!({
                    "decision": h.entry,
                    "kind": h.kind,
                    "at": sources.place(h.span),
                    "side": if h.upper { "upper" } else { "lower" },
                    "bound": h.bound,
                    "where": describe(h),
                })
            })
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::runs;

    #[test]
    fn mesh_points_read_as_runs() {
        assert_eq!(runs(&[3, 4, 5, 7, 9, 10]), "3-5, 7, 9-10");
        assert_eq!(runs(&[0]), "0");
        assert_eq!(runs(&[]), "");
    }
}
