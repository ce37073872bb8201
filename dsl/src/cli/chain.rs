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

/// `solution` without the radius decisions of `model`'s robust blocks: started from it,
/// [`with_robust_start`] gives each radius and its gains afresh from the affine SUF of the
/// solution's trajectory under `model`'s blocks. A second start (`--also-from`) from a
/// solution of another case (another incline, say) thus starts inside this case's robust
/// rows, where that case's own radius and gains could violate them.
pub fn without_radii(model: &Model, solution: &Value) -> Value {
    let mut start = solution.clone();
    for block in &model.robust {
        let (section, name) = match &block.set.radius.kind {
            ExprKind::Control(id) => ("controls", &model.controls[id.0].name),
            ExprKind::Var(id) => ("vars", &model.vars[id.0].name),
            _ => continue,
        };
        if let Some(map) = start[section].as_object_mut() {
            map.remove(name);
        }
    }
    start
}

/// The solver options of a second start, before the user's `--option`s: the adaptive
/// barrier update for the barrier methods (NLopt has none). The start is near a solution
/// of a neighbouring case with the multipliers afresh, and the monotone update, from
/// `mu_init` = 0.1, first drives the iterate far from it: the flagship's G3 on the 40
/// degree ramp (M = 11) from Ipopt's optimum (75.83 N throughout), ipm monotone ended at
/// 3000 iterations with sum(rho) 550.5, adaptive took 19 iterations to 758.29.
pub fn second_start_options(solver: &str) -> &'static [(&'static str, &'static str)] {
    match solver {
        "ipm" | "ipopt" => &[("mu_strategy", "adaptive")],
        _ => &[],
    }
}

/// Whether the solution `other` is better than `first` for a problem that maximises
/// (`maximize`) or minimises: it ended `optimal` or `acceptable` and either `first` did
/// not or its objective (in the problem's sense, as solution.json holds it) is better by
/// more than 1e-9 relatively. A tie keeps `first`.
pub fn better(maximize: bool, first: &Value, other: &Value) -> bool {
    let solved = |v: &Value| matches!(v["status"].as_str(), Some("optimal" | "acceptable"));
    let objective = |v: &Value| v["objective"].as_f64().filter(|o| o.is_finite());
    let (Some(b), true) = (objective(other), solved(other)) else {
        return false;
    };
    let Some(a) = objective(first).filter(|_| solved(first)) else {
        return true;
    };
    let margin = 1e-9 * a.abs().max(b.abs()).max(1.0);
    if maximize {
        b > a + margin
    } else {
        b < a - margin
    }
}

fn model_len(model: &Model, control: &str) -> usize {
    model
        .controls
        .iter()
        .find(|c| c.name == control)
        .map_or(0, |c| c.shape.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn result(status: &str, objective: f64) -> Value {
        json!({"status": status, "objective": objective})
    }

    #[test]
    fn the_better_result_is_solved_and_ahead_by_more_than_a_tie() {
        let (a, b) = (result("optimal", 744.2), result("acceptable", 758.3));
        assert!(better(true, &a, &b));
        assert!(!better(true, &b, &a));
        assert!(better(false, &b, &a));
        // A tie (to 1e-9) keeps the first; an unsolved result never wins.
        assert!(!better(true, &a, &result("optimal", 744.2 * (1.0 + 1e-12))));
        assert!(!better(true, &a, &result("max_iterations", 900.0)));
        assert!(better(true, &result("locally_infeasible", 900.0), &a));
        assert!(!better(
            true,
            &a,
            &json!({"status": "optimal", "objective": null})
        ));
    }
}
