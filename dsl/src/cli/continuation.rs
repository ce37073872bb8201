//! The smoothing continuation of robust cases (docs/solve.md, "The smoothing
//! continuation").
//!
//! A robust counterpart smooths its norms, `sqrt(norm(c)^2 + eps^2)`, whose curvature at
//! `c = 0` is `1/eps`. The barrier pulls an iterate toward the analytic centre of the
//! rows, and a sum of norms is least where many of them vanish, so at the model's small
//! eps (1e-3) the iterate is drawn to points where Newton's model of those rows breaks:
//! the flagship's G3 ran to its iteration limit on the handstand and on the 40 degree
//! ramp. With every eps first raised to a floor the same case solves in tens to a few
//! hundred iterations; each later stage, with a smaller eps, starts from the last solved
//! one, whose solution also satisfies its rows (a larger smoothing is the stricter row),
//! and takes a few more (BENCHMARKS.md, "The smoothing continuation").

use serde_json::{Value, json};

use crate::Model;
use crate::check::sets::UnitSet;
use crate::transcribe::Options;

/// The floor on every smoothing in the first stage, in the units of the rows (N and N m
/// in the flagship, whose rows' slacks are tens of units).
pub const DEFAULT_FLOOR: f64 = 1.0;

/// The largest ratio between the smoothings of two stages in a row: from 1 to the
/// default 1e-3 that is 1, 0.0316, 1e-3. One step of 1000 failed on the 60 degree ramp at
/// M = 21 (1,500 iterations), where the two steps take 134 + 30.
const STEP: f64 = 31.7;

/// One stage before the model's own: every smoothing raised to `eps`.
pub struct Stage {
    pub eps: f64,
    pub options: Options,
}

/// The stages before the model's: from `floor` down toward the model's smallest eps,
/// each at most [`STEP`] below the one before; none when no robust ball of `model` is
/// smoothed below `floor`, and none for a lexicographic second stage (it starts at the
/// first's optimum).
pub fn stages(model: &Model, options: &Options, floor: f64) -> Vec<Stage> {
    let target = model
        .robust
        .iter()
        .filter(|block| block.set.def.unit == UnitSet::Ball)
        .map(|block| options.robust_eps.unwrap_or(block.eps))
        .fold(f64::INFINITY, f64::min);
    if !(floor > 0.0 && target < floor) || options.first_objective_bound.is_some() {
        return Vec::new();
    }
    let count = ((floor / target).ln() / STEP.ln()).ceil().max(1.0) as usize;
    (0..count)
        .map(|k| {
            let eps = floor * (target / floor).powf(k as f64 / count as f64);
            Stage {
                eps,
                options: Options {
                    robust_eps_floor: Some(eps),
                    ..options.clone()
                },
            }
        })
        .collect()
}

/// A smoothing as a folder name and in messages: four significant digits.
pub fn label(eps: f64) -> String {
    let digits = 3 - eps.log10().floor().min(3.0) as i32;
    let scale = 10f64.powi(digits.max(0));
    format!("{}", (eps * scale).round() / scale)
}

/// Whether a solution.json ended solved (a start for the next stage).
pub fn solved(solution: &Value) -> bool {
    matches!(solution["status"].as_str(), Some("optimal" | "acceptable"))
}

/// Runs the stages, then the model's own: `solve(stage, warm)` solves a stage (`None`:
/// the model's) warm-started from `warm`, the last solved stage's solution.json, or from
/// the case's own start when there is none, and returns its solution.json. A stage that
/// ends unsolved ends the schedule: the model's stage comes next. `stop` ends the run
/// after a stage (Ctrl-C). The answer is the model's stage, with `continuation`
/// folded in by [`record`].
pub fn run<E>(
    stages: &[Stage],
    floor: f64,
    mut solve: impl FnMut(Option<&Stage>, Option<&Value>) -> Result<Value, E>,
    stop: impl Fn() -> bool,
) -> Result<Value, E> {
    let mut done: Vec<(f64, Value)> = Vec::new();
    let mut warm: Option<usize> = None;
    for stage in stages {
        let solution = solve(Some(stage), warm.map(|k| &done[k].1))?;
        if stop() {
            return Ok(solution);
        }
        let ok = solved(&solution);
        if !ok {
            eprintln!(
                "brace: the stage smoothed by {} ended {}; the model's smoothing next, from {}",
                label(stage.eps),
                solution["status"].as_str().unwrap_or("unsolved"),
                warm.map_or("the case's own start".to_string(), |k| format!(
                    "the stage smoothed by {}",
                    label(done[k].0)
                ))
            );
        }
        done.push((stage.eps, solution));
        if !ok {
            // A smaller smoothing from the same point is no easier: one more solve, not
            // one per stage left.
            break;
        }
        warm = Some(done.len() - 1);
    }
    let mut answer = solve(None, warm.map(|k| &done[k].1))?;
    if !done.is_empty() {
        record(floor, &done, warm.map(|k| done[k].0), &mut answer);
    }
    Ok(answer)
}

/// Folds the stages' solution.json into the answer's: `continuation` says what each
/// stage reached and where the model's stage started, and the iterations, times and
/// linear-algebra counts become sums over every stage, so that every reader of
/// solution.json (reproduce's tables too) counts the whole solve.
fn record(floor: f64, stages: &[(f64, Value)], from: Option<f64>, answer: &mut Value) {
    let summary = |v: &Value| {
        json!({
            "status": v["status"], "objective": v["objective"], "iterations": v["iterations"],
            "compile_time_s": v["compile_time_s"], "solve_time_s": v["solve_time_s"],
        })
    };
    let smoothed: Vec<Value> = stages
        .iter()
        .map(|(eps, v)| {
            let mut s = summary(v);
            s["eps"] = json!(eps);
            s
        })
        .collect();
    let record = json!({
        "eps_floor": floor,
        "smoothed": smoothed,
        "model_eps": summary(answer),
        "model_eps_from": from.map_or(json!("start"), |eps| json!(eps)),
    });
    let all: Vec<&Value> = stages.iter().map(|(_, v)| v).collect();
    let add = |answer: &mut Value, path: &[&str], integer: bool| {
        let get = |v: &Value| {
            path.iter()
                .fold(v, |v, key| &v[*key])
                .as_f64()
                .unwrap_or(0.0)
        };
        let total = all.iter().map(|v| get(v)).sum::<f64>() + get(answer);
        let slot = path.iter().fold(&mut *answer, |v, key| &mut v[*key]);
        *slot = if integer {
            json!(total as u64)
        } else {
            json!(total)
        };
    };
    for key in ["compile_time_s", "solve_time_s", "eval_time_s"] {
        add(answer, &[key], false);
    }
    add(answer, &["iterations"], true);
    if answer["linear_algebra"].is_object() {
        for key in ["factorizations", "solves", "refinement_steps"] {
            add(answer, &["linear_algebra", key], true);
        }
        for key in ["factor_time_s", "solve_time_s"] {
            add(answer, &["linear_algebra", key], false);
        }
        let la = &answer["linear_algebra"];
        let per = la["factorizations"].as_f64().unwrap_or(0.0)
            / answer["iterations"].as_f64().unwrap_or(0.0).max(1.0);
        answer["linear_algebra"]["factorizations_per_iteration"] = json!(per);
    }
    answer["continuation"] = record;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_keep_four_significant_digits() {
        assert_eq!(label(1.0), "1");
        assert_eq!(label(0.031622776), "0.03162");
        assert_eq!(label(100.0), "100");
    }

    #[test]
    fn the_answer_counts_every_stage() {
        let stage = |status: &str, it: u64| {
            json!({"status": status, "objective": 1.0, "iterations": it, "solve_time_s": 1.0,
                   "compile_time_s": 0.5, "eval_time_s": 0.25,
                   "linear_algebra": {"factorizations": it * 2, "solves": it, "refinement_steps": 0,
                                      "factor_time_s": 0.1, "solve_time_s": 0.1}})
        };
        let stages = vec![
            (1.0, stage("optimal", 10)),
            (0.03, stage("max_iterations", 20)),
        ];
        let mut answer = stage("optimal", 3);
        record(1.0, &stages, Some(1.0), &mut answer);
        assert_eq!(answer["iterations"], 33);
        assert_eq!(answer["linear_algebra"]["factorizations"], 66);
        assert_eq!(
            answer["linear_algebra"]["factorizations_per_iteration"],
            2.0
        );
        assert_eq!(answer["solve_time_s"], 3.0);
        assert_eq!(answer["continuation"]["model_eps_from"], 1.0);
        assert_eq!(
            answer["continuation"]["smoothed"][1]["status"],
            "max_iterations"
        );
        assert_eq!(answer["continuation"]["model_eps"]["iterations"], 3);
    }
}
