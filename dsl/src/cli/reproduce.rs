//! `brace reproduce [--quick] [--out DIR]`: the evaluation of the flagship study (Ferrolho
//! et al., IROS 2020) on the flagship model built into the binary: G1, then G2 and G3
//! started from G1 (the solve chain), for each scenario, mesh size and solver; the SUF of
//! every solution by the independent check of `brace suf` (G3's radius checked against
//! it); `results.json`, `report.md` and one SVG figure of the SUF over time per scenario
//! (the paper's Fig. 3).
//!
//! `--quick` is flat ground at M = 11. The full run adds the slabs, the handstand, the
//! ramp at 0, 20, 40 and 60 degrees (M = 11) and flat ground at M = 21 and 41.
//! Not yet here: Fig. 4 (the ramp sweep's mean and deviation), Table III (per-family
//! evaluation times), Table IV's five repetitions, Fig. 7 (resampled SUF).

use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

use serde_json::{Value, json};

use super::plot::{Curve, Panel, Plot};
use super::{FAILURE, SUCCESS, USAGE_ERROR};
use crate::suf;

/// The flagship model, as shipped in `std-lib/models/anymal_kinova/`.
const MODEL: &str = include_str!("../../../std-lib/models/anymal_kinova/pick_and_place.brace");

/// The SUF ceiling that joint 5's torque limit sets: 20 N m over the 0.26375 m lever from
/// its axis to the gripper, whatever the posture (the model's specification, section 5).
const CEILING: f64 = 20.0 / 0.26375;

/// The study's solver settings beyond the defaults: the reference solutions used Ipopt
/// with the adaptive barrier update (with the monotone one several G3 instances reach the
/// iteration limit, as they do here).
fn study_settings(solver: &str) -> &'static [(&'static str, &'static str)] {
    match solver {
        "ipopt" => &[("mu_strategy", "adaptive")],
        _ => &[],
    }
}

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Flat ground at M = 11 only (about a minute; part of the tests).
    #[arg(long)]
    pub quick: bool,
    /// Output folder.
    #[arg(long, default_value = "reproduce")]
    pub out: PathBuf,
    /// Threads for the evaluations (the paper's runs are single-threaded).
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// Solvers to compare, each on every case.
    #[arg(long, value_delimiter = ',', default_value = "ipm,ipopt", value_parser = super::solve::SOLVERS)]
    pub solvers: Vec<String>,
    /// Sampled directions of `brace suf`'s LP bound per mesh point.
    #[arg(long, default_value_t = 200)]
    pub directions: usize,
}

/// One scenario of the study: its `--set` values and its name in the report.
struct Scenario {
    label: String,
    scenario: &'static str,
    incline_deg: f64,
    intervals: usize,
}

fn scenarios(quick: bool) -> Vec<Scenario> {
    let at = |scenario: &'static str, incline_deg: f64, intervals: usize| Scenario {
        label: match scenario {
            "ramp" => format!("ramp {incline_deg} deg, M = {}", intervals + 1),
            _ => format!("{scenario}, M = {}", intervals + 1),
        },
        scenario,
        incline_deg,
        intervals,
    };
    let mut out = vec![at("flat", 0.0, 10)];
    if !quick {
        out.extend([at("slabs", 0.0, 10), at("handstand", 0.0, 10)]);
        out.extend([0.0, 20.0, 40.0, 60.0].map(|a| at("ramp", a, 10)));
        out.extend([at("flat", 0.0, 20), at("flat", 0.0, 40)]);
    }
    out
}

/// One solve of the study with its SUF per interval.
struct Run {
    record: Value,
    suf: Vec<f64>,
    solution: Option<Value>,
}

fn compile(s: &Scenario, objective: &str) -> Result<crate::Compiled, String> {
    let options = crate::Options {
        name: Some("pick_and_place.brace".into()),
        ..Default::default()
    }
    .set("scenario", s.scenario)
    .set("objective", objective)
    .set("incline_deg", &s.incline_deg.to_string())
    .set("intervals", &s.intervals.to_string());
    crate::compile_with(MODEL, &options).map_err(|e| e.to_string())
}

/// Solves one objective of scenario `s`, from `previous` (the G1 solution) when given.
fn solve(
    s: &Scenario,
    objective: &str,
    solver_name: &str,
    previous: Option<&Value>,
    threads: usize,
) -> Result<Value, String> {
    let started = Instant::now();
    let compiled = compile(s, objective)?;
    let model = &compiled.model;
    let mut t = crate::transcribe::transcribe(model).map_err(|d| d.message.clone())?;
    if let Some(previous) = previous {
        let (start, _) = super::chain::with_robust_start(model, &t, &compiled.sources, previous)?;
        t.start_from_case(model, &start)?;
    }
    let compile_time = started.elapsed().as_secs_f64();
    let mut options = vec![("print_level".to_string(), "0".to_string())];
    options.extend(
        study_settings(solver_name)
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string())),
    );
    let (mut solver, _) =
        super::solve::build_solver(solver_name, false, &options).map_err(|e| e.to_string())?;
    let solution = solver.solve(&mut t.nlp, None).map_err(|e| e.to_string())?;
    let mut json = super::solve::solution_json(model, &t, &solution, solver_name);
    let solve_time = solution.solve_time.as_secs_f64();
    json["reproduce"] = json!({
        "compile_time_s": compile_time,
        "total_time_s": compile_time + solve_time,
        "threads": threads,
    });
    Ok(json)
}

/// The SUF of `solution` per interval by the independent check, under the G3 case's
/// robust block: the affine SUF, and the failures of `rho <= suf_affine <= suf_lp`.
fn suf_of(
    s: &Scenario,
    solution: &Value,
    directions: usize,
) -> Result<(Vec<f64>, Vec<String>), String> {
    let compiled = compile(s, "G3")?;
    let model = &compiled.model;
    let t = crate::transcribe::transcribe(model).map_err(|d| d.message.clone())?;
    let required = suf::required_names(model, 0);
    let nominal = suf::nominal::from_solution(model, &t, solution, &required)?;
    let options = suf::Options {
        directions,
        ..Default::default()
    };
    let report =
        suf::check(model, &nominal, &compiled.sources, &options).map_err(|e| e.to_string())?;
    Ok((
        report.points.iter().map(|p| p.suf_affine).collect(),
        report.failures(),
    ))
}

fn stats(xs: &[f64]) -> (f64, f64, f64) {
    if xs.is_empty() {
        return (f64::NAN, f64::NAN, f64::NAN);
    }
    let mean = xs.iter().sum::<f64>() / xs.len() as f64;
    let min = xs.iter().copied().fold(f64::INFINITY, f64::min);
    let max = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (mean, min, max)
}

fn one_run(
    s: &Scenario,
    objective: &str,
    solver: &str,
    previous: Option<&Value>,
    args: &Args,
) -> Run {
    let threads = rayon::current_num_threads();
    let base = json!({
        "scenario": s.scenario,
        "incline_deg": s.incline_deg,
        "objective": objective,
        "mesh_points": s.intervals + 1,
        "solver": solver,
        "threads": threads,
    });
    let failed = |status: String| Run {
        record: {
            let mut r = base.clone();
            r["status"] = json!(status);
            r
        },
        suf: Vec::new(),
        solution: None,
    };
    let solution = match solve(s, objective, solver, previous, threads) {
        Ok(v) => v,
        Err(e) => return failed(format!("error: {e}")),
    };
    let (suf, failures) = match suf_of(s, &solution, args.directions) {
        Ok(found) => found,
        Err(e) => (Vec::new(), vec![format!("the SUF check failed: {e}")]),
    };
    // G3's SUF is its radius (checked against the SUF of its trajectory above).
    let reported: Vec<f64> = match objective {
        "G3" => solution["controls"]["rho"]
            .as_array()
            .map(|a| a.iter().filter_map(Value::as_f64).collect())
            .unwrap_or_default(),
        _ => suf.clone(),
    };
    let (mean, min, max) = stats(&reported);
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
    record["suf_check_failures"] = json!(failures);
    Run {
        record,
        suf: reported,
        solution: Some(solution),
    }
}

pub fn run(args: &Args) -> u8 {
    if args.threads == 0 {
        eprintln!("error: --threads must be at least 1");
        return USAGE_ERROR;
    }
    // The global pool exists once per process; a second build is refused and ignored.
    let _ = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads)
        .build_global();
    let started = Instant::now();
    let mut records = Vec::new();
    let mut figures = Vec::new();
    let solutions = args.out.join("solutions");
    if let Err(e) = std::fs::create_dir_all(&solutions) {
        eprintln!("error: cannot create `{}`: {e}", solutions.display());
        return FAILURE;
    }
    for s in scenarios(args.quick) {
        for solver in &args.solvers {
            eprintln!("brace reproduce: {} with {solver}", s.label);
            let g1 = one_run(&s, "G1", solver, None, args);
            let mut runs = vec![("G1", g1)];
            if let Some(start) = runs[0].1.solution.clone() {
                for objective in ["G2", "G3"] {
                    runs.push((
                        objective,
                        one_run(&s, objective, solver, Some(&start), args),
                    ));
                }
            }
            for (objective, r) in &runs {
                eprintln!(
                    "  {objective}: {} after {} iterations, {:.2} s; SUF mean {:.2} N",
                    r.record["status"].as_str().unwrap_or("?"),
                    r.record["iterations"],
                    r.record["total_time_s"].as_f64().unwrap_or(f64::NAN),
                    r.record["suf_mean"].as_f64().unwrap_or(f64::NAN)
                );
                if let Some(sol) = &r.solution {
                    let name = format!(
                        "{}_{}_M{}_{solver}_{objective}.json",
                        s.scenario,
                        s.incline_deg,
                        s.intervals + 1
                    );
                    let text = serde_json::to_string(sol).unwrap_or_default();
                    if let Err(e) = super::solve::write_whole(&solutions.join(name), &text) {
                        eprintln!("error: cannot write a solution: {e}");
                        return FAILURE;
                    }
                }
                records.push(r.record.clone());
            }
            if solver == &args.solvers[0] {
                figures.push(figure(&s, &runs));
            }
        }
    }
    let results = json!({
        "model": "std-lib/models/anymal_kinova/pick_and_place.brace",
        "quick": args.quick,
        "threads": rayon::current_num_threads(),
        "suf_directions": args.directions,
        "wall_time_s": started.elapsed().as_secs_f64(),
        "runs": records,
    });
    let mut report = report_text(&results);
    for (file, svg) in &figures {
        let _ = writeln!(report, "\n![{file}]({file})");
        if let Err(e) = super::solve::write_whole(&args.out.join(file), svg) {
            eprintln!("error: cannot write `{file}`: {e}");
            return FAILURE;
        }
    }
    let written = super::solve::write_whole(
        &args.out.join("results.json"),
        &serde_json::to_string_pretty(&results).unwrap_or_default(),
    )
    .and_then(|()| super::solve::write_whole(&args.out.join("report.md"), &report));
    if let Err(e) = written {
        eprintln!("error: cannot write the report: {e}");
        return FAILURE;
    }
    eprintln!(
        "wrote report.md, results.json, {} figure(s) and the solutions to {}",
        figures.len(),
        args.out.display()
    );
    let all_solved = records
        .iter()
        .all(|r| matches!(r["status"].as_str(), Some("optimal" | "acceptable")));
    if all_solved { SUCCESS } else { FAILURE }
}

/// Fig. 3 for one scenario: the SUF over time of G1, G2 and G3, and the ceiling.
fn figure(s: &Scenario, runs: &[(&str, Run)]) -> (String, String) {
    let mut curves = Vec::new();
    let mut t_end = 1.0;
    for (objective, r) in runs {
        let Some(sol) = &r.solution else { continue };
        let times: Vec<f64> = sol["time"]
            .as_array()
            .map(|a| a.iter().filter_map(Value::as_f64).collect())
            .unwrap_or_default();
        t_end = times.last().copied().unwrap_or(1.0);
        curves.push(Curve {
            label: objective.to_string(),
            points: times.iter().copied().zip(r.suf.iter().copied()).collect(),
            steps: Some(t_end),
            lower: f64::NEG_INFINITY,
            upper: f64::INFINITY,
        });
    }
    curves.push(Curve {
        label: "ceiling".into(),
        points: vec![(0.0, CEILING), (t_end, CEILING)],
        steps: None,
        lower: f64::NEG_INFINITY,
        upper: f64::INFINITY,
    });
    let plot = Plot {
        panels: vec![Panel {
            title: format!("SUF at the gripper (N), {}", s.label),
            curves,
        }],
        not_drawn: Vec::new(),
    };
    let file = format!(
        "fig3_{}_{}_M{}.svg",
        s.scenario,
        s.incline_deg,
        s.intervals + 1
    );
    let svg = super::plot::svg("Fig. 3: SUF over time", &plot);
    (file, svg)
}

fn report_text(results: &Value) -> String {
    let mut out = String::from(
        "# The flagship study reproduced\n\n\
         `brace reproduce` on std-lib/models/anymal_kinova/pick_and_place.brace: G1, then G2 and \
         G3 from the G1 solution. SUF in N per interval: the independent check of `brace suf` \
         (affine SUF) for G1 and G2, the radius rho for G3 (checked: rho <= suf_affine <= suf_lp). \
         Times in s: compile (check and transcription) + solve.\n\n\
         | scenario | incline | M | solver | objective | status | iterations | total s | solve s | SUF mean | min | max | check |\n\
         | --- | ---: | ---: | --- | --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | --- |\n",
    );
    let num = |v: &Value, digits: usize| {
        v.as_f64()
            .map_or("-".to_string(), |x| format!("{x:.digits$}"))
    };
    for r in results["runs"].as_array().into_iter().flatten() {
        let failures = r["suf_check_failures"].as_array().map_or(0, Vec::len);
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            r["scenario"].as_str().unwrap_or("?"),
            r["incline_deg"],
            r["mesh_points"],
            r["solver"].as_str().unwrap_or("?"),
            r["objective"].as_str().unwrap_or("?"),
            r["status"].as_str().unwrap_or("?"),
            r["iterations"],
            num(&r["total_time_s"], 2),
            num(&r["solve_time_s"], 2),
            num(&r["suf_mean"], 2),
            num(&r["suf_min"], 2),
            num(&r["suf_max"], 2),
            if failures == 0 {
                "ok".to_string()
            } else {
                format!("{failures} failures")
            }
        );
    }
    out
}
