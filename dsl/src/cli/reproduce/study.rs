//! One solve of the study and its SUF: the flagship compiled for a case, solved (from the
//! G1 solution for G2 and G3, as the solve chain does), and checked by `brace suf`.

use std::time::Instant;

use serde_json::{Value, json};

use crate::suf;

/// The flagship model, as shipped in `std-lib/models/anymal_kinova/`.
pub const MODEL: &str =
    include_str!("../../../../std-lib/models/anymal_kinova/pick_and_place.brace");

/// The study's solver settings beyond the defaults. The reference solutions used Ipopt
/// with the adaptive barrier update throughout (with the monotone one several G3
/// instances reach the iteration limit, as they do here). ipm takes it for G1, a
/// feasibility problem where the monotone update crawls at mu = 0.02 (flat ground, M = 11 /
/// 21 / 41: 16 / 23 / 10 iterations against 59 / 210 / 70), and keeps its monotone update
/// for G2 and G3, which start from G1 (G3 through the smoothing continuation: 83 / 43 /
/// 67 iterations from those G1 plans; adaptive G3 needed 257 / 466 / 385 without it).
/// BENCHMARKS.md, "The smoothing continuation".
fn study_settings(solver: &str, objective: &str) -> &'static [(&'static str, &'static str)] {
    match (solver, objective) {
        ("ipopt", _) | ("ipm", "G1") => &[("mu_strategy", "adaptive")],
        _ => &[],
    }
}

/// One scenario of the study: its `--set` values, how often Table IV repeats it, and its
/// name in the report.
#[derive(Debug, Clone)]
pub struct Scenario {
    pub scenario: &'static str,
    pub incline_deg: f64,
    pub intervals: usize,
    /// Solves of each objective (Table IV's mean and deviation); the first is the one the
    /// figures show.
    pub reps: usize,
}

impl Scenario {
    pub fn label(&self) -> String {
        match self.scenario {
            "ramp" => format!("ramp {} deg, M = {}", self.incline_deg, self.intervals + 1),
            _ => format!("{}, M = {}", self.scenario, self.intervals + 1),
        }
    }

    /// A file name part: `flat_0_M11`.
    pub fn file_stem(&self) -> String {
        format!(
            "{}_{}_M{}",
            self.scenario,
            self.incline_deg,
            self.intervals + 1
        )
    }

    /// The same scenario on another mesh.
    pub fn with_intervals(&self, intervals: usize) -> Scenario {
        Scenario {
            intervals,
            ..self.clone()
        }
    }
}

/// One solve with the SUF per interval.
pub struct Run {
    pub record: Value,
    /// The SUF the report shows: the affine SUF of `brace suf` for G1 and G2, the radius
    /// for G3.
    pub suf: Vec<f64>,
    /// `brace suf`'s affine and LP SUF per interval (the conservatism of the affine
    /// policy is their ratio).
    pub suf_affine: Vec<f64>,
    pub suf_lp: Vec<f64>,
    pub solution: Option<Value>,
}

/// Where the built-in model lives in the repository: what a solution records as its model
/// file, so that `brace simulate`, `view` or `suf` find it (from the repository's root,
/// else with `--model`).
pub const MODEL_PATH: &str = "std-lib/models/anymal_kinova/pick_and_place.brace";

/// The `--set` values of objective `objective` of `s`.
fn sets(s: &Scenario, objective: &str) -> Vec<crate::check::Override> {
    [
        ("scenario", s.scenario.to_string()),
        ("objective", objective.to_string()),
        ("incline_deg", s.incline_deg.to_string()),
        ("intervals", s.intervals.to_string()),
    ]
    .into_iter()
    .map(|(name, value)| crate::check::Override {
        name: name.to_string(),
        value,
    })
    .collect()
}

pub fn compile(s: &Scenario, objective: &str) -> Result<crate::Compiled, String> {
    let mut options = crate::Options {
        name: Some("pick_and_place.brace".into()),
        ..Default::default()
    };
    for o in sets(s, objective) {
        options = options.set(&o.name, &o.value);
    }
    crate::compile_with(MODEL, &options).map_err(|e| e.to_string())
}

/// Solves one objective of scenario `s`, from `previous` (the G1 solution) when given,
/// and with `second` also from that solution (a second start, as `brace solve
/// --also-from`: its radius and gains afresh from its trajectory's SUF under this case);
/// the better result is returned, with `second_start` saying what each start reached and
/// the iterations and times summed over both.
fn solve(
    s: &Scenario,
    objective: &str,
    solver_name: &str,
    previous: Option<&Value>,
    second: Option<&Value>,
    threads: usize,
) -> Result<Value, String> {
    let first = solve_from(s, objective, solver_name, previous, &[], threads);
    let Some(second) = second else {
        return first;
    };
    let model = compile(s, objective)?.model;
    let start = super::super::chain::without_radii(&model, second);
    let extra = super::super::chain::second_start_options(solver_name);
    let other = solve_from(s, objective, solver_name, Some(&start), extra, threads);
    let maximize = model.objective.sense == crate::check::ir::Sense::Maximize;
    let summary = |r: &Result<Value, String>| match r {
        Ok(v) => json!({
            "status": v["status"], "objective": v["objective"], "iterations": v["iterations"],
            "total_time_s": v["reproduce"]["total_time_s"],
        }),
        Err(e) => json!({ "status": format!("error: {e}") }),
    };
    let record = json!({ "chain": summary(&first), "also_from": summary(&other) });
    let sum = |key: &str| {
        [&first, &other]
            .iter()
            .filter_map(|r| r.as_ref().ok())
            .map(|v| {
                v["reproduce"][key]
                    .as_f64()
                    .or(v[key].as_f64())
                    .unwrap_or(0.0)
            })
            .sum::<f64>()
    };
    let (compile_time, total_time, solve_time) = (
        sum("compile_time_s"),
        sum("total_time_s"),
        sum("solve_time_s"),
    );
    let iterations: u64 = [&first, &other]
        .iter()
        .filter_map(|r| r.as_ref().ok())
        .filter_map(|v| v["iterations"].as_u64())
        .sum();
    let (kept, name) = match (first, other) {
        (Ok(a), Ok(b)) if super::super::chain::better(maximize, &a, &b) => (b, "also_from"),
        (Ok(a), _) => (a, "chain"),
        (Err(_), Ok(b)) => (b, "also_from"),
        (Err(e), Err(_)) => return Err(e),
    };
    let mut kept = kept;
    kept["second_start"] = record;
    kept["second_start"]["kept"] = json!(name);
    kept["iterations"] = json!(iterations);
    kept["solve_time_s"] = json!(solve_time);
    kept["reproduce"]["compile_time_s"] = json!(compile_time);
    kept["reproduce"]["total_time_s"] = json!(total_time);
    Ok(kept)
}

/// One solve of objective `objective` of `s`, from `previous` when given (a solution of
/// another case: by name, with a robust radius it lacks from its SUF), with the study's
/// settings and then `extra` options.
fn solve_from(
    s: &Scenario,
    objective: &str,
    solver_name: &str,
    previous: Option<&Value>,
    extra: &[(&str, &str)],
    threads: usize,
) -> Result<Value, String> {
    let started = Instant::now();
    let compiled = compile(s, objective)?;
    let model = &compiled.model;
    let mut t = crate::transcribe::transcribe(model).map_err(|d| d.message.clone())?;
    let start = match previous {
        Some(previous) => {
            let (start, _) =
                super::super::chain::with_robust_start(model, &t, &compiled.sources, previous)?;
            t.start_from_case(model, &start)?;
            Some(start)
        }
        None => None,
    };
    let compile_time = started.elapsed().as_secs_f64();
    let mut options = vec![("print_level".to_string(), "0".to_string())];
    options.extend(
        study_settings(solver_name, objective)
            .iter()
            .chain(extra)
            .map(|(k, v)| (k.to_string(), v.to_string())),
    );
    let build = |warm: bool| {
        super::super::solve::build_solver(solver_name, warm, &options)
            .map(|(solver, _)| solver)
            .map_err(|e| e.to_string())
    };
    // The smoothing continuation, as `brace solve` runs it (cli/continuation.rs).
    use super::super::continuation;
    let floor = continuation::DEFAULT_FLOOR;
    let stages = continuation::stages(model, &Default::default(), floor);
    let mut model_stage = Some(t);
    let mut answer = None;
    let solve = |stage: Option<&continuation::Stage>, warm: Option<&Value>| {
        let mut t = match stage {
            Some(stage) => {
                let mut t = crate::transcribe::transcribe_with(model, &stage.options)
                    .map_err(|d| d.message.clone())?;
                if let (None, Some(start)) = (warm, &start) {
                    t.start_from_case(model, start)?;
                }
                t
            }
            None => model_stage.take().expect("the model's stage runs once"),
        };
        if let Some(warm) = warm {
            t.warm_start(model, warm)?;
        }
        let solution = build(warm.is_some())?
            .solve(&mut t.nlp, None)
            .map_err(|e| e.to_string())?;
        let json = super::super::solve::solution_json(model, &t, &solution, solver_name);
        if stage.is_none() {
            answer = Some((solution, t));
        }
        Ok::<Value, String>(json)
    };
    let mut json = continuation::run(&stages, floor, solve, || false)?;
    let (solution, t) = answer.expect("the model's stage ran");
    // What `brace solve` records beside a solution: the model file, the `--set` values,
    // the solver and its options.
    let provenance = |json: &mut Value, t: &crate::transcribe::Transcription, x: &[f64]| {
        if let Value::Object(map) = json {
            map.extend(super::super::provenance::describe(
                std::path::Path::new(MODEL_PATH),
                &sets(s, objective),
                model,
                solver_name,
                &options,
                previous.is_some(),
                &t.trajectory(model, x).states,
            ));
        }
    };
    provenance(&mut json, &t, &solution.x);
    // Sums over the continuation's stages; the smoother stages' transcriptions count as
    // compilation.
    let mut solve_time = json["solve_time_s"].as_f64().unwrap_or(0.0);
    let mut compile_time =
        compile_time + json["compile_time_s"].as_f64().unwrap_or(0.0) - t.compile_seconds;
    if model.objective.second.is_some() && solution.status.is_success() {
        // A lexicographic objective: the second stage from the first's solution.
        let started = Instant::now();
        let options = crate::transcribe::Options::default();
        let (mut second, stage) =
            super::super::solve::second_stage(&compiled, &options, solution.objective)?;
        second.start_from_case(model, &json)?;
        compile_time += started.elapsed().as_secs_f64();
        let first_iterations = json["iterations"].as_u64().unwrap_or(0);
        let continuation = json["continuation"].take();
        let solution = build(false)?
            .solve(&mut second.nlp, None)
            .map_err(|e| e.to_string())?;
        solve_time += solution.solve_time.as_secs_f64();
        json = super::super::solve::solution_json(model, &second, &solution, solver_name);
        provenance(&mut json, &second, &solution.x);
        json["lexicographic"] = stage;
        json["lexicographic"]["first_stage_iterations"] = json!(first_iterations);
        json["iterations"] = json!(first_iterations + solution.iterations as u64);
        if !continuation.is_null() {
            json["continuation"] = continuation;
        }
    }
    json["reproduce"] = json!({
        "compile_time_s": compile_time,
        "total_time_s": compile_time + solve_time,
        "threads": threads,
    });
    Ok(json)
}

/// v'v (rates of the base and the joints) at each mesh point of a solution.
pub fn speeds_squared(solution: &Value) -> Vec<f64> {
    solution["states"]["v"]
        .as_array()
        .map(|points| {
            points
                .iter()
                .filter_map(Value::as_array)
                .map(|v| v.iter().filter_map(Value::as_f64).map(|x| x * x).sum())
                .collect()
        })
        .unwrap_or_default()
}

/// The motion of a solution: the sum over the intervals of v'v at their start, the calm
/// stage's objective.
pub fn motion(solution: &Value) -> f64 {
    let v2 = speeds_squared(solution);
    if v2.is_empty() {
        return f64::NAN;
    }
    v2[..v2.len() - 1].iter().sum()
}

/// The SUF check of `brace suf` on `solution` under the G3 case's robust block.
pub struct SufCheck {
    pub affine: Vec<f64>,
    pub lp: Vec<f64>,
    pub failures: Vec<String>,
}

/// How [`suf_of`] reads a solution.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Read {
    /// Everything it has: a radius and gains of the robust block are checked too.
    Whole,
    /// Only the trajectory the block's rows see (a resampled plan, whose radius was
    /// optimised for the original mesh points).
    Trajectory,
}

/// [`SufCheck`] of `solution` on scenario `s`'s mesh; `lp: false` skips the LP bound.
pub fn suf_of(
    s: &Scenario,
    solution: &Value,
    read: Read,
    directions: usize,
    lp: bool,
) -> Result<SufCheck, String> {
    let compiled = compile(s, "G3")?;
    let model = &compiled.model;
    let t = crate::transcribe::transcribe(model).map_err(|d| d.message.clone())?;
    let required = suf::required_names(model, 0);
    let mut solution = solution.clone();
    if read == Read::Trajectory {
        for section in ["states", "controls", "vars"] {
            if let Some(map) = solution[section].as_object_mut() {
                map.retain(|name, _| required.contains(name));
            }
        }
    }
    let nominal = suf::nominal::from_solution(model, &t, &solution, &required)?;
    let options = suf::Options {
        directions,
        lp,
        ..Default::default()
    };
    let report =
        suf::check(model, &nominal, &compiled.sources, &options).map_err(|e| e.to_string())?;
    Ok(SufCheck {
        affine: report.points.iter().map(|p| p.suf_affine).collect(),
        lp: report.points.iter().map(|p| p.suf_lp).collect(),
        failures: report.failures(),
    })
}

/// Mean, population standard deviation, min and max (NaN for none).
pub fn stats(xs: &[f64]) -> (f64, f64, f64, f64) {
    if xs.is_empty() {
        return (f64::NAN, f64::NAN, f64::NAN, f64::NAN);
    }
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    let std = (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n).sqrt();
    let min = xs.iter().copied().fold(f64::INFINITY, f64::min);
    let max = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (mean, std, min, max)
}

/// Solves `objective` of `s` (repetition `rep`), also from `second` when given (see
/// [`solve`]), and checks its SUF.
pub fn one_run(
    s: &Scenario,
    objective: &str,
    solver: &str,
    previous: Option<&Value>,
    second: Option<&Value>,
    rep: usize,
    directions: usize,
) -> Run {
    let threads = rayon::current_num_threads();
    let base = json!({
        "scenario": s.scenario,
        "incline_deg": s.incline_deg,
        "objective": objective,
        "mesh_points": s.intervals + 1,
        "solver": solver,
        "threads": threads,
        "rep": rep,
    });
    let failed = |status: String| Run {
        record: {
            let mut r = base.clone();
            r["status"] = json!(status);
            r
        },
        suf: Vec::new(),
        suf_affine: Vec::new(),
        suf_lp: Vec::new(),
        solution: None,
    };
    let solution = match solve(s, objective, solver, previous, second, threads) {
        Ok(v) => v,
        Err(e) => return failed(format!("error: {e}")),
    };
    // Repetitions check the affine SUF only: the LP bound is the first one's concern.
    let check =
        suf_of(s, &solution, Read::Whole, directions, rep == 0).unwrap_or_else(|e| SufCheck {
            affine: Vec::new(),
            lp: Vec::new(),
            failures: vec![format!("the SUF check failed: {e}")],
        });
    // G3's SUF is its radius (checked against the SUF of its trajectory above).
    let reported: Vec<f64> = match objective {
        "G3" | "G3calm" => solution["controls"]["rho"]
            .as_array()
            .map(|a| a.iter().filter_map(Value::as_f64).collect())
            .unwrap_or_default(),
        _ => check.affine.clone(),
    };
    let (mean, _, min, max) = stats(&reported);
    let mut record = base;
    record["status"] = solution["status"].clone();
    record["total_time_s"] = solution["reproduce"]["total_time_s"].clone();
    record["compile_time_s"] = solution["reproduce"]["compile_time_s"].clone();
    record["solve_time_s"] = solution["solve_time_s"].clone();
    record["iterations"] = solution["iterations"].clone();
    record["objective_value"] = solution["objective"].clone();
    record["suf_mean"] = json!(mean);
    record["suf_min"] = json!(min);
    record["suf_max"] = json!(max);
    record["suf_check_failures"] = json!(check.failures);
    record["motion_vv"] = json!(motion(&solution));
    record["audit"] = match compile(s, objective)
        .and_then(|c| crate::audit::audit(&c.model, &solution, crate::audit::DEFAULT_TOLERANCE))
    {
        Ok(audit) => audit.to_json(),
        Err(e) => json!({ "passed": false, "error": e }),
    };
    if let Some(second) = solution.get("second_start") {
        record["second_start"] = second.clone();
    }
    Run {
        record,
        suf: reported,
        suf_affine: check.affine,
        suf_lp: check.lp,
        solution: Some(solution),
    }
}
