//! The smoothing continuation of robust cases (docs/solve.md, "The smoothing
//! continuation").
//!
//! A robust counterpart smooths its norms, `sqrt(norm(c)^2 + eps^2)`, whose curvature at
//! `c = 0` is `1/eps`. The barrier pulls an iterate toward the analytic centre of the
//! rows, and a sum of norms is least where many of them vanish, so at the model's small
//! eps (1e-3) the iterate is drawn to points where Newton's model of those rows breaks:
//! the flagship's G3 ran to its iteration limit on the handstand and on the 40 degree
//! ramp. With every eps first raised to a floor the same case solves in tens to a few
//! hundred iterations, and from that solution, which also satisfies the rows at the
//! smaller eps (a larger smoothing is the stricter row), the model's eps takes a few more
//! (BENCHMARKS.md, "The smoothing continuation").

use serde_json::{Value, json};

use crate::Model;
use crate::check::sets::UnitSet;
use crate::transcribe::Options;

/// The floor on every smoothing in the first stage, in the units of the rows (N and N m
/// in the flagship, whose rows' slacks are tens of units).
pub const DEFAULT_FLOOR: f64 = 1.0;

/// The transcription options of the first stage: `options` with every smoothing raised
/// to `floor`; `None` when no robust ball of `model` is smoothed below it (nothing to
/// continue from) or for a lexicographic second stage (it starts at the first's optimum).
pub fn first_stage(model: &Model, options: &Options, floor: f64) -> Option<Options> {
    let smoothed_below = model.robust.iter().any(|block| {
        block.set.def.unit == UnitSet::Ball && options.robust_eps.unwrap_or(block.eps) < floor
    });
    (smoothed_below && options.first_objective_bound.is_none()).then(|| Options {
        robust_eps_floor: Some(floor),
        ..options.clone()
    })
}

/// Folds the first stage's solution.json into the second's (the answer): `continuation`
/// says what each stage reached, and the iterations and times become sums over both, so
/// that every reader of solution.json (reproduce's tables too) counts the whole solve.
pub fn record(floor: f64, first: &Value, second: &mut Value, from_first: bool) {
    let summary = |v: &Value| {
        json!({
            "status": v["status"], "objective": v["objective"], "iterations": v["iterations"],
            "compile_time_s": v["compile_time_s"], "solve_time_s": v["solve_time_s"],
        })
    };
    let stages = json!({
        "eps_floor": floor,
        "smoothed": summary(first),
        "model_eps": summary(second),
        "model_eps_from": if from_first { "smoothed" } else { "start" },
    });
    for key in ["compile_time_s", "solve_time_s", "eval_time_s"] {
        let total = first[key].as_f64().unwrap_or(0.0) + second[key].as_f64().unwrap_or(0.0);
        second[key] = json!(total);
    }
    let iterations =
        first["iterations"].as_u64().unwrap_or(0) + second["iterations"].as_u64().unwrap_or(0);
    second["iterations"] = json!(iterations);
    if second["linear_algebra"].is_object() {
        let la = &first["linear_algebra"];
        for key in ["factorizations", "solves", "refinement_steps"] {
            let total =
                la[key].as_u64().unwrap_or(0) + second["linear_algebra"][key].as_u64().unwrap_or(0);
            second["linear_algebra"][key] = json!(total);
        }
        for key in ["factor_time_s", "solve_time_s"] {
            let total = la[key].as_f64().unwrap_or(0.0)
                + second["linear_algebra"][key].as_f64().unwrap_or(0.0);
            second["linear_algebra"][key] = json!(total);
        }
        let per = second["linear_algebra"]["factorizations"]
            .as_f64()
            .unwrap_or(0.0)
            / (iterations.max(1) as f64);
        second["linear_algebra"]["factorizations_per_iteration"] = json!(per);
    }
    second["continuation"] = stages;
}
