//! The solve chain of a model with choice params (docs/solve.md, "Cases and the solve
//! chain"): when the case to solve has a variant declared `G3 from G1`, the case G1 is
//! solved first and the next case starts from its solution, following `from` to a case
//! that starts from its own guess.
//!
//! A case starts from the previous solution's decisions that it shares by name; its other
//! decisions keep their guesses, except a robust block's radius and gains when the radius
//! is a decision the previous case did not have: those start from the affine SUF of the
//! previous solution (the paper's section 7: radius `START_FRACTION * suf`, the gains of
//! that SUF), a point that satisfies the block's rows strictly.

use serde_json::{Value, json};

use crate::check::Override;
use crate::check::ir::{DecisionId, ExprKind, Model};
use crate::suf;
use crate::transcribe::Transcription;

/// The fraction of the previous solution's SUF that a radius decision starts from.
pub const START_FRACTION: f64 = 0.9;

/// The cases before the requested one, first first, as the `--set` overrides that select
/// each (the user's overrides, then the choice params the chain changed).
pub fn earlier_cases(
    user: &[Override],
    compile: &mut dyn FnMut(&[Override]) -> Option<Model>,
    requested: &Model,
) -> Vec<Vec<Override>> {
    let mut chain = Vec::new();
    let mut overrides = user.to_vec();
    let mut model = requested.clone();
    // Each step follows one acyclic `from` edge; the bound only guards against a bug.
    let bound: usize = requested.choices.iter().map(|c| c.variants.len()).sum();
    for _ in 0..bound {
        let Some(step) = model.choices.iter().find_map(|c| {
            c.from.as_ref().map(|from| Override {
                name: c.param.clone(),
                value: from.clone(),
            })
        }) else {
            break;
        };
        overrides.retain(|o| o.name != step.name);
        overrides.push(step);
        let Some(next) = compile(&overrides) else {
            break;
        };
        chain.push(overrides.clone());
        model = next;
    }
    chain.reverse();
    chain
}

/// The label of a case: its choice params and their values.
pub fn label(model: &Model) -> String {
    model
        .choices
        .iter()
        .map(|c| format!("{}={}", c.param, c.value))
        .collect::<Vec<_>>()
        .join(", ")
}

/// `previous` (a solution.json of the case before) with the radius and gains of every
/// robust block whose radius is a decision that `previous` lacks, from the affine SUF of
/// the previous trajectory under `model`'s block; notes what was started how.
pub fn with_robust_start(
    model: &Model,
    t: &Transcription,
    sources: &crate::diagnostics::SourceMap,
    previous: &Value,
) -> Result<(Value, Vec<String>), String> {
    let mut start = previous.clone();
    let mut notes = Vec::new();
    for (b, block) in model.robust.iter().enumerate() {
        let radius = match &block.set.radius.kind {
            ExprKind::Control(id) => DecisionId::Control(*id),
            ExprKind::Var(id) => DecisionId::Var(*id),
            _ => continue,
        };
        let (section, name) = match radius {
            DecisionId::Control(id) => ("controls", &model.controls[id.0].name),
            DecisionId::Var(id) => ("vars", &model.vars[id.0].name),
        };
        if previous[section].get(name).is_some() {
            continue;
        }
        let required = suf::required_names(model, b);
        let nominal = suf::nominal::from_solution(model, t, previous, &required)?;
        let options = suf::Options {
            block: b,
            lp: false,
            ..Default::default()
        };
        let report = suf::check(model, &nominal, sources, &options).map_err(|e| e.to_string())?;
        let sufs: Vec<f64> = report.points.iter().map(|p| p.suf_affine).collect();
        let radii: Vec<f64> = sufs
            .iter()
            .map(|s| {
                if s.is_finite() {
                    START_FRACTION * s.max(0.0)
                } else {
                    0.0
                }
            })
            .collect();
        match radius {
            DecisionId::Control(_) => start[section][name] = json!(radii),
            // A var radius holds at every interval: the smallest SUF.
            DecisionId::Var(_) => {
                start[section][name] = json!(radii.iter().copied().fold(f64::INFINITY, f64::min))
            }
        }
        for (g, (gain, _, _)) in report.gains.iter().enumerate() {
            let values: Vec<Value> = report
                .points
                .iter()
                .map(|p| match &p.gains[g] {
                    Some(k) => json!(k),
                    None => json!(vec![0.0; model_len(model, gain)]),
                })
                .collect();
            if model.controls.iter().any(|c| &c.name == gain) {
                start["controls"][gain] = Value::Array(values);
            }
        }
        let (lo, hi) = sufs
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &s| {
                (a.min(s), b.max(s))
            });
        notes.push(format!(
            "`{name}` starts at {START_FRACTION} x the SUF of the previous solution ({lo:.4} to {hi:.4}), the gains at that SUF's"
        ));
    }
    Ok((start, notes))
}

fn model_len(model: &Model, control: &str) -> usize {
    model
        .controls
        .iter()
        .find(|c| c.name == control)
        .map_or(0, |c| c.shape.len())
}
