//! `brace reproduce [--quick] [--out DIR]`: the evaluation of the flagship study (Ferrolho
//! et al., IROS 2020) on the flagship model built into the binary: G1, then G2 and G3
//! started from G1 (the solve chain), for each scenario, mesh size and solver; the SUF of
//! every solution by the independent check of `brace suf` (G3's radius checked against
//! it); `results.json`, `report.md` and the SVG figures:
//! - Fig. 3, the SUF over time per scenario, and the conservatism of the affine recourse
//!   (`suf_lp / suf_affine`) beside it;
//! - Fig. 4, the ramp at 0, 10, ..., 60 degrees;
//! - Table IV, flat ground at M = 11, 21, 41, each solve repeated `--reps` times;
//! - Table III, the constraint families' evaluation times on the finest flat mesh;
//! - Fig. 7, the finest G3 plan's SUF when resampled at 10 to 200 Hz against 400 Hz;
//! - beyond the paper, the calm G3 (`G3calm`: G3, then the least motion that keeps
//!   sum(rho) within 1% of its optimum), its SUF and motion beside plain G3's;
//! - the flat-ground plans in physics (MuJoCo, when installed): tracking, the failure
//!   force per push direction, and a push of 0.9 x SUF on the robust plans.
//!
//! `--quick` is flat ground at M = 11, once, with Table III and Fig. 7 on that mesh, and
//! the calm G3 with the first solver only.

mod evaluation_times;
mod figures;
mod physics;
mod report;
mod sampling;
mod study;

use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

use serde_json::{Value, json};

use super::{FAILURE, SUCCESS, USAGE_ERROR};
use study::{Run, Scenario, one_run, stats};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Flat ground at M = 11 only, once (a few minutes; part of the tests).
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
    /// Solves of each flat-ground case for Table IV's mean and deviation (default 5, the
    /// paper's; 1 with --quick).
    #[arg(long)]
    pub reps: Option<usize>,
    /// Repetitions of each evaluation for Table III.
    #[arg(long, default_value_t = 20)]
    pub eval_reps: usize,
    /// Leave out the plans in physics (MuJoCo; left out anyway, with a note, when
    /// libmujoco-dev is not installed).
    #[arg(long)]
    pub no_physics: bool,
}

/// The study's scenarios: flat ground on each mesh of Table IV (repeated), the other
/// scenarios of Fig. 3 and the ramp sweep of Fig. 4 at M = 11.
fn plan(quick: bool, reps: usize) -> Vec<Scenario> {
    let at = |scenario: &'static str, incline_deg: f64, intervals: usize, reps: usize| Scenario {
        scenario,
        incline_deg,
        intervals,
        reps,
    };
    let mut out = vec![at("flat", 0.0, 10, reps)];
    if !quick {
        out.extend([at("slabs", 0.0, 10, 1), at("handstand", 0.0, 10, 1)]);
        out.extend((0..=6).map(|i| at("ramp", 10.0 * i as f64, 10, 1)));
        out.extend([at("flat", 0.0, 20, reps), at("flat", 0.0, 40, reps)]);
    }
    out
}

/// Whether Fig. 3 shows scenario `s`: every scenario at M = 11, the ramp at 20 degrees.
fn in_fig3(s: &Scenario) -> bool {
    s.intervals == 10 && (s.scenario != "ramp" || s.incline_deg == 20.0)
}

/// G1, then G2 and G3 from it, then the calm G3, of `s` with `solver`, repetition `rep`;
/// G3 also from `second` when given (the ramp sweep's previous incline), keeping the
/// better.
fn objectives(
    s: &Scenario,
    solver: &str,
    rep: usize,
    calm: bool,
    second: Option<&Value>,
    args: &Args,
) -> Vec<(&'static str, Run)> {
    let g1 = one_run(s, "G1", solver, None, None, rep, args.directions);
    let mut runs = vec![("G1", g1)];
    if let Some(start) = runs[0].1.solution.clone() {
        for objective in ["G2", "G3"] {
            let second = second.filter(|_| objective == "G3");
            let r = one_run(
                s,
                objective,
                solver,
                Some(&start),
                second,
                rep,
                args.directions,
            );
            runs.push((objective, r));
        }
    }
    // The calm stage: its first stage (G3) starts from the G3 solution, so that only
    // the second stage is new work.
    if let Some(g3) = runs.iter().find(|(o, r)| calm && *o == "G3" && solved(r)) {
        let start = g3.1.solution.clone();
        let r = one_run(
            s,
            "G3calm",
            solver,
            start.as_ref(),
            None,
            rep,
            args.directions,
        );
        runs.push(("G3calm", r));
    }
    runs
}

fn solved(r: &Run) -> bool {
    matches!(r.record["status"].as_str(), Some("optimal" | "acceptable"))
}

pub fn run(args: &Args) -> u8 {
    if args.threads == 0 || args.reps == Some(0) || args.eval_reps == 0 {
        eprintln!("error: --threads, --reps and --eval-reps must be at least 1");
        return USAGE_ERROR;
    }
    // The global pool exists once per process; a second build is refused and ignored.
    let _ = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads)
        .build_global();
    let started = Instant::now();
    let reps = args.reps.unwrap_or(if args.quick { 1 } else { 5 });
    let mut records = Vec::new();
    let mut figures = Vec::new();
    let mut sweep = Vec::new();
    // The ramp sweep's second starts: incline, intervals and what each start reached.
    let mut starts = Vec::new();
    // The finest flat G3 solution of the first solver (Table III, Fig. 7).
    let mut finest: Option<(Scenario, Value)> = None;
    // The first solver's G3 solution of the ramp's previous incline: the sweep's second
    // start (a continuation in the incline; docs/reproduce.md, "Second starts"). Fig. 4
    // shows the first solver only, and Ipopt's second start can be slow: from its 0
    // degree solution on 10 degrees, 3,000 iterations (19 minutes) to no gain.
    let mut previous_incline: Option<Value> = None;
    // The plans in physics, or why they are left out.
    let physics_left_out = if args.no_physics {
        Some("--no-physics".to_string())
    } else {
        physics::unavailable()
    };
    let mut physics_rows = Vec::new();
    let solutions = args.out.join("solutions");
    if let Err(e) = std::fs::create_dir_all(&solutions) {
        eprintln!("error: cannot create `{}`: {e}", solutions.display());
        return FAILURE;
    }
    for s in plan(args.quick, reps) {
        for solver in &args.solvers {
            let first_solver = solver == &args.solvers[0];
            for rep in 0..s.reps {
                eprintln!(
                    "brace reproduce: {} with {solver}{}",
                    s.label(),
                    if s.reps > 1 {
                        format!(", run {} of {}", rep + 1, s.reps)
                    } else {
                        String::new()
                    }
                );
                // The calm stage is shown beside G3, not timed in Table IV: the first
                // solver's first run only (Ipopt needs about 1,800 iterations, 3 minutes,
                // for it at M = 11).
                let calm = first_solver && rep == 0;
                let second = previous_incline
                    .as_ref()
                    .filter(|_| first_solver && s.scenario == "ramp");
                let runs = objectives(&s, solver, rep, calm, second, args);
                if first_solver
                    && s.scenario == "ramp"
                    && let Some(g3) = runs.iter().find(|(o, r)| *o == "G3" && solved(r))
                    && let Some(solution) = &g3.1.solution
                {
                    previous_incline = Some(solution.clone());
                }
                for (objective, r) in &runs {
                    eprintln!(
                        "  {objective}: {} after {} iterations, {:.2} s; SUF mean {:.2} N",
                        r.record["status"].as_str().unwrap_or("?"),
                        r.record["iterations"],
                        r.record["total_time_s"].as_f64().unwrap_or(f64::NAN),
                        r.record["suf_mean"].as_f64().unwrap_or(f64::NAN)
                    );
                    records.push(r.record.clone());
                }
                if rep > 0 {
                    continue;
                }
                for (objective, r) in &runs {
                    let Some(sol) = &r.solution else { continue };
                    let name = format!("{}_{solver}_{objective}.json", s.file_stem());
                    let text = serde_json::to_string(sol).unwrap_or_default();
                    if let Err(e) = super::out_dir::write_whole(&solutions.join(name), &text) {
                        eprintln!("error: cannot write a solution: {e}");
                        return FAILURE;
                    }
                }
                if !first_solver {
                    continue;
                }
                if in_fig3(&s) {
                    figures.push(figures::fig3(&s, &runs));
                    figures.push(figures::conservatism(&s, &runs));
                    figures.push(figures::motion(&s, &runs));
                }
                if s.scenario == "flat" && physics_left_out.is_none() {
                    physics_rows.extend(physics::study(&s, &runs));
                }
                if s.scenario == "ramp" {
                    for (objective, r) in &runs {
                        sweep.push((s.incline_deg, objective.to_string(), r.suf.clone()));
                        if let Some(second) = r.record.get("second_start") {
                            starts.push((s.incline_deg, s.intervals, second.clone()));
                        }
                    }
                }
                if s.scenario == "flat"
                    && let Some((_, g3)) = runs.iter().find(|(o, r)| *o == "G3" && solved(r))
                    && finest
                        .as_ref()
                        .is_none_or(|(f, _)| f.intervals < s.intervals)
                {
                    finest = g3.solution.clone().map(|sol| (s.clone(), sol));
                }
            }
        }
    }
    let mut results = json!({
        "model": "std-lib/models/anymal_kinova/pick_and_place.brace",
        "quick": args.quick,
        "threads": rayon::current_num_threads(),
        "suf_directions": args.directions,
        "runs": records,
    });
    if !sweep.is_empty() {
        figures.push(figures::fig4(&sweep));
        results["ramp_sweep"] = ramp_sweep(&sweep, &starts);
    }
    results["physics"] = match &physics_left_out {
        None => json!({ "plans": physics_rows }),
        Some(reason) => json!({ "left_out": reason }),
    };
    let mut problems = Vec::new();
    if let Some((s, g3)) = &finest {
        eprintln!("brace reproduce: Table III on {}", s.label());
        match evaluation_times::table(s, Some(g3), args.eval_reps) {
            Ok(families) => results["evaluation_times"] = json!(families),
            Err(e) => problems.push(format!("Table III: {e}")),
        }
        eprintln!("brace reproduce: Fig. 7 on {}", s.label());
        match sampling::study(s, g3) {
            Ok((reference, rates)) => {
                figures.push(figures::fig7(s, &reference, &rates));
                results["sampling"] = sampling::record(s, &reference, &rates);
            }
            Err(e) => problems.push(format!("Fig. 7: {e}")),
        }
    } else {
        problems.push("no flat G3 solve succeeded: Table III and Fig. 7 are left out".into());
    }
    results["problems"] = json!(problems);
    results["wall_time_s"] = json!(started.elapsed().as_secs_f64());
    let mut report = report::text(&results, &args.solvers);
    for p in &problems {
        let _ = writeln!(report, "\n**Left out:** {p}");
        eprintln!("warning: {p}");
    }
    for (file, svg) in &figures {
        let _ = writeln!(report, "\n![{file}]({file})");
        if let Err(e) = super::out_dir::write_whole(&args.out.join(file), svg) {
            eprintln!("error: cannot write `{file}`: {e}");
            return FAILURE;
        }
    }
    let written = super::out_dir::write_whole(
        &args.out.join("results.json"),
        &serde_json::to_string_pretty(&results).unwrap_or_default(),
    )
    .and_then(|()| super::out_dir::write_whole(&args.out.join("report.md"), &report));
    if let Err(e) = written {
        eprintln!("error: cannot write the report: {e}");
        return FAILURE;
    }
    eprintln!(
        "wrote report.md, results.json, {} figure(s) and the solutions to {} ({:.0} s)",
        figures.len(),
        args.out.display(),
        started.elapsed().as_secs_f64()
    );
    let all_solved = results["runs"]
        .as_array()
        .into_iter()
        .flatten()
        .all(|r| matches!(r["status"].as_str(), Some("optimal" | "acceptable")));
    if all_solved && problems.is_empty() {
        SUCCESS
    } else {
        FAILURE
    }
}

/// Fig. 4's numbers: per incline, each objective's mean and deviation of the SUF; where G3
/// had a second start, `G3_starts`: which start was kept and each one's mean radius
/// (sum(rho), the objective, over the intervals).
fn ramp_sweep(sweep: &[(f64, String, Vec<f64>)], starts: &[(f64, usize, Value)]) -> Value {
    let mut inclines: Vec<f64> = sweep.iter().map(|(a, _, _)| *a).collect();
    inclines.dedup();
    json!(
        inclines
            .iter()
            .map(|&a| {
                let mut row = json!({ "incline_deg": a });
                for (_, objective, suf) in sweep.iter().filter(|(x, _, _)| *x == a) {
                    let (mean, std, _, _) = stats(suf);
                    row[objective.as_str()] = json!({ "mean": mean, "std": std });
                }
                if let Some((_, n, second)) = starts.iter().find(|(x, _, _)| *x == a) {
                    let mean =
                        |start: &str| second[start]["objective"].as_f64().map(|o| o / *n as f64);
                    row["G3_starts"] = json!({
                        "kept": second["kept"],
                        "chain_mean": mean("chain"),
                        "also_from_mean": mean("also_from"),
                    });
                }
                row
            })
            .collect::<Vec<_>>()
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sweep_gives_each_start_its_mean_radius_where_there_were_two() {
        let sweep = vec![
            (0.0, "G3".to_string(), vec![75.0, 76.0]),
            (10.0, "G3".to_string(), vec![70.0, 80.0]),
        ];
        let second = json!({"kept": "also_from", "chain": {"objective": 140.0},
                            "also_from": {"objective": 150.0}});
        let rows = ramp_sweep(&sweep, &[(10.0, 2, second)]);
        assert_eq!(rows[0]["G3"]["mean"], 75.5);
        assert!(rows[0].get("G3_starts").is_none());
        assert_eq!(rows[1]["G3"]["std"], 5.0);
        assert_eq!(rows[1]["G3_starts"]["kept"], "also_from");
        assert_eq!(rows[1]["G3_starts"]["chain_mean"], 70.0);
        assert_eq!(rows[1]["G3_starts"]["also_from_mean"], 75.0);
    }
}
