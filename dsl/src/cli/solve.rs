//! `brace solve FILE`: check, transcribe, solve; the iteration table and a summary on
//! stderr, `solution.json`, `trajectory.csv`, `states.svg` and `controls.svg` in the
//! output folder.
//!
//! Exit codes: 0 optimal; 1 the program is wrong (diagnostics); 2 bad arguments or
//! files; 3 the solver could not start or the output could not be written;
//! 4 solved only to the acceptable tolerances; 5 not solved (infeasible, iteration
//! limit, numerical trouble, ...).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use brace_solvers::ipm::IpmSolver;
use brace_solvers::ipopt::Ipopt;
use brace_solvers::nlopt::Nlopt;
use brace_solvers::{IterationInfo, Nlp, Solution, SolveError, Solver, Status};
use serde_json::{Map, Value, json};

use super::out_dir::{write_set, write_whole};
use super::{FAILURE, SUCCESS, USAGE_ERROR};
use crate::check::Override;
use crate::transcribe::Transcription;
use crate::transcribe::readout::Series;

/// Solved to the acceptable (looser) tolerances only.
pub const ACCEPTABLE: u8 = 4;
/// The solver ended without a solution.
pub const NOT_SOLVED: u8 = 5;

/// Solver options applied before `--option` when starting from `--init`.
const WARM_START_OPTIONS: [(&str, &str); 3] = [
    ("mu_init", "1e-6"),
    ("bound_push", "1e-8"),
    ("bound_frac", "1e-8"),
];

/// The backends `--solver` accepts.
pub const SOLVERS: [&str; 3] = ["ipm", "ipopt", "nlopt"];

/// A backend chosen by name, with the options of `--option` (and the warm-start ones
/// when `warm`) applied. Which output the user sees is decided here too: `true` in the
/// pair when brace must print the iteration table from the callback because the backend
/// prints none (Ipopt unless `print_level` is given, NLopt always; ipm prints its own).
pub fn build_solver(
    name: &str,
    warm: bool,
    options: &[(String, String)],
) -> Result<(Box<dyn Solver>, bool), SolveError> {
    let mut solver: Box<dyn Solver> = match name {
        "ipm" => Box::new(IpmSolver::default()),
        "ipopt" => Box::new(Ipopt::new()),
        "nlopt" => Box::new(Nlopt::new()),
        _ => {
            return Err(SolveError::InvalidOption(format!(
                "unknown solver `{name}` (known: {})",
                SOLVERS.join(", ")
            )));
        }
    };
    // Near a solution: a small barrier and little push away from the bounds (as for
    // Ipopt's warm starts); `--option` still overrides. NLopt has no barrier.
    if warm && name != "nlopt" {
        for (key, value) in WARM_START_OPTIONS {
            solver.set_option(key, value)?;
        }
    }
    for (key, value) in options {
        if let Some(known) = solver.option_names()
            && !known.contains(&key.as_str())
        {
            return Err(SolveError::InvalidOption(unknown_option(name, key, known)));
        }
        solver.set_option(key, value)?;
    }
    let table = match name {
        "ipopt" => !options.iter().any(|(k, _)| k == "print_level"),
        "nlopt" => true,
        _ => false,
    };
    Ok((solver, table))
}

/// "not an option": the closest few keys and where the docs list them all.
fn unknown_option(solver: &str, key: &str, known: &[&str]) -> String {
    let guess = crate::check::suggest::did_you_mean(key, known.iter().copied())
        .map_or_else(String::new, |help| format!("\nhelp: {help}"));
    format!(
        "`{key}` is not an option of {solver}{guess}\nnote: docs/solve.md (\"Solver options\") lists all {}",
        known.len()
    )
}

/// The header of the table brace prints for backends without one of their own.
fn table_header() -> String {
    format!(
        "{:>4} {:>14} {:>9} {:>9} {:>7} {:>9} {:>9} {:>9}",
        "iter", "objective", "inf_pr", "inf_du", "lg(mu)", "||d||", "alpha_du", "alpha_pr"
    )
}

/// `v` as C's `%.{digits}e` (sign and two exponent digits), right-aligned in `width`.
fn sci(v: f64, digits: usize, width: usize) -> String {
    let text = format!("{v:.digits$e}");
    let text = match text.split_once('e') {
        Some((mantissa, exp)) if v.is_finite() => {
            let e: i32 = exp.parse().unwrap_or(0);
            format!("{mantissa}e{}{:02}", if e < 0 { '-' } else { '+' }, e.abs())
        }
        _ => format!("{v}"),
    };
    format!("{text:>width$}")
}

/// One row of that table (NaN where the backend does not report the figure, e.g. NLopt's
/// dual infeasibility).
fn table_row(info: &IterationInfo) -> String {
    let lg_mu = if info.mu > 0.0 {
        format!("{:7.1}", info.mu.log10())
    } else {
        "      -".to_string()
    };
    format!(
        "{:4} {} {} {} {lg_mu} {} {} {}",
        info.iteration,
        sci(info.objective, 7, 14),
        sci(info.inf_pr, 2, 9),
        sci(info.inf_du, 2, 9),
        sci(info.step_norm, 2, 9),
        sci(info.alpha_dual, 2, 9),
        sci(info.alpha_primal, 2, 9)
    )
}

/// The exit code of a solve that could not start: a rejected option is the user's
/// argument (Ipopt checks its options only when the solve starts), a missing library or
/// a malformed NLP means the work could not be done.
pub fn start_failure_code(error: &SolveError) -> u8 {
    match error {
        SolveError::InvalidOption(_) => USAGE_ERROR,
        SolveError::Unavailable(_) | SolveError::InvalidProblem(_) => FAILURE,
    }
}

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The problem file.
    pub file: PathBuf,
    /// Override a param: `--set NAME=VALUE` (VALUE in brace syntax, e.g. 2.5 or [0, 1]).
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<Override>,
    /// The NLP solver: ipm (brace's own), ipopt or nlopt (system libraries, loaded at
    /// run time).
    #[arg(long, default_value = "ipm", value_parser = SOLVERS)]
    pub solver: String,
    /// A solver option: `--option KEY=VALUE` (e.g. tol=1e-9, max_iter=500, print_level=0).
    #[arg(long = "option", value_name = "KEY=VALUE")]
    pub option: Vec<String>,
    /// Start from a previous solution.json (primal and dual on the same mesh; states
    /// interpolated and controls resampled on another).
    #[arg(long, value_name = "SOLUTION.json")]
    pub init: Option<PathBuf>,
    /// Output folder (default: a folder named after the problem). The cases solved
    /// before this one (the solve chain) write theirs to `OUT/stages/PARAM=VARIANT/`.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Solve only the case asked for, from its own initial guess, not first the cases
    /// its choice variants start from (`G3 from G1`).
    #[arg(long)]
    pub no_chain: bool,
    /// A second start: solve the case asked for also from this solution's states,
    /// controls and vars (of any case of the model: another incline), its robust radii
    /// and gains afresh from that trajectory's SUF (on this mesh), and keep the better
    /// result. The other goes to `OUT/stages/start=.../`.
    #[arg(long, value_name = "SOLUTION.json", conflicts_with = "init")]
    pub also_from: Option<PathBuf>,
    /// Solve a case with robust norms first with every smoothing raised to EPS (in the
    /// units of its rows), then at the model's smoothing from that solution; `off` solves
    /// at the model's smoothing at once (docs/solve.md, "The smoothing continuation").
    #[arg(long, value_name = "EPS|off", default_value = "1", value_parser = continuation_floor)]
    pub eps_continuation: f64,
    #[command(flatten)]
    pub transcription: super::TranscriptionArgs,
}

/// `off` (0: no continuation) or a positive floor.
fn continuation_floor(text: &str) -> Result<f64, String> {
    if text == "off" {
        return Ok(0.0);
    }
    match text.parse::<f64>() {
        Ok(x) if x > 0.0 && x.is_finite() => Ok(x),
        _ => Err(format!(
            "expected `off` or a positive finite number, found `{text}`"
        )),
    }
}

pub fn run(args: &Args, color: bool) -> u8 {
    // Options first: a mistyped one is reported before a long compilation.
    let mut options = Vec::new();
    for opt in &args.option {
        let Some((key, value)) = opt.split_once('=') else {
            eprintln!("error: `--option {opt}` is not of the form KEY=VALUE");
            return USAGE_ERROR;
        };
        options.push((key.trim().to_string(), value.trim().to_string()));
    }
    if let Err(e) = build_solver(&args.solver, args.init.is_some(), &options) {
        eprintln!("error: {e}");
        return USAGE_ERROR;
    }
    // The second start's file is read and checked before the long solves.
    let also_from = match &args.also_from {
        Some(path) => match crate::limits::read_json(path) {
            Ok(v) => Some(v),
            Err(e) => {
                eprintln!("error: cannot read `{}`: {e}", path.display());
                return USAGE_ERROR;
            }
        },
        None => None,
    };
    let (compiled, transcription) = match super::load_and_transcribe(
        &args.file,
        &args.set,
        &args.transcription.options(),
        color,
    ) {
        Ok(loaded) => loaded,
        Err(code) => return code,
    };
    if let (Some(v), Some(path)) = (&also_from, &args.also_from) {
        let how = crate::solution_file::Match::OtherCase;
        // The radius's start (the SUF of the file's trajectory) is tried here too: a file
        // it cannot use is the user's, refused before the chain's solves.
        let model = &compiled.model;
        let checked = crate::solution_file::check_for_model(v, model, how).and_then(|()| {
            let start = super::chain::without_radii(model, v);
            super::chain::with_robust_start(model, &transcription, &compiled.sources, &start)
        });
        if let Err(e) = checked {
            let help = match v["intervals"].as_u64() {
                Some(n) if n as usize != model.intervals => format!(
                    "\nhelp: bring it onto this mesh of {} intervals first: `brace resample {} --format json --rate R` (R intervals per unit of time)",
                    model.intervals,
                    path.display()
                ),
                _ => String::new(),
            };
            eprintln!("error: cannot start from `{}`: {e}{help}", path.display());
            return USAGE_ERROR;
        }
    }
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(&compiled.model.name));
    if let Err(e) = super::out_dir::check(&dir) {
        eprintln!("error: cannot write the results there: {e}");
        return USAGE_ERROR;
    }
    // The cases this one starts from, unless told where to start.
    let earlier = if args.init.is_some() || args.no_chain {
        Vec::new()
    } else {
        let mut compile = |set: &[Override]| {
            let options = crate::Options {
                overrides: set.to_vec(),
                ..Default::default()
            };
            crate::load_file_with(&args.file, &options)
                .ok()
                .map(|c| c.model)
        };
        super::chain::earlier_cases(&args.set, &mut compile, &compiled.model)
    };
    let mut previous: Option<Value> = None;
    for set in &earlier {
        let (c, t) =
            match super::load_and_transcribe(&args.file, set, &args.transcription.options(), color)
            {
                Ok(loaded) => loaded,
                Err(code) => return code,
            };
        let label = super::chain::label(&c.model);
        let stage_dir = dir.join("stages").join(label.replace(", ", "_"));
        eprintln!(
            "brace: the case {label} first (`from` in its choice param; --no-chain skips it)"
        );
        let case = Case {
            set,
            previous: previous.as_ref(),
            dir: &stage_dir,
            lexicographic: None,
        };
        let (code, json) = solve_case(args, &options, &c, t, case);
        match code {
            SUCCESS | ACCEPTABLE => previous = json,
            _ => {
                eprintln!("error: the case {label} was not solved; the chain stops there");
                return code;
            }
        }
    }
    if compiled.model.objective.second.is_none() {
        let case = Case {
            set: &args.set,
            previous: previous.as_ref(),
            dir: &dir,
            lexicographic: None,
        };
        return solve_starts(args, &options, &compiled, transcription, case, &also_from).0;
    }
    // A lexicographic objective: the first stage, then the second from its solution.
    let first_dir = dir.join("stages").join("first_objective");
    eprintln!("brace: the first objective first (`then ...` solves the second from it)");
    let sign = transcription.objective_sign;
    let case = Case {
        set: &args.set,
        previous: previous.as_ref(),
        dir: &first_dir,
        lexicographic: None,
    };
    let (code, first) = solve_starts(args, &options, &compiled, transcription, case, &also_from);
    let first = match (code, first) {
        (SUCCESS | ACCEPTABLE, Some(first)) => first,
        (code, _) => {
            eprintln!("error: the first objective was not solved; the second stage is not tried");
            return code;
        }
    };
    let optimum = first["objective"].as_f64().unwrap_or(f64::NAN);
    let (second, stage) =
        match second_stage(&compiled, &args.transcription.options(), sign * optimum) {
            Ok(found) => found,
            Err(e) => {
                eprintln!("error: {e}");
                return FAILURE;
            }
        };
    eprintln!(
        "brace: the second objective, the first objective kept within {} of its optimum {optimum:.10e} (bound {:.10e})",
        stage["within"],
        stage["first_objective_bound"].as_f64().unwrap_or(f64::NAN)
    );
    let case = Case {
        set: &args.set,
        previous: Some(&first),
        dir: &dir,
        lexicographic: Some(stage),
    };
    solve_case(args, &options, &compiled, second, case).0
}

/// The second stage of `compiled`'s lexicographic objective after a first stage whose
/// optimum is `optimum` (in the NLP's minimising sign): its transcription and what
/// solution.json says of it (`lexicographic`).
pub(super) fn second_stage(
    compiled: &crate::Compiled,
    options: &crate::transcribe::Options,
    optimum: f64,
) -> Result<(Transcription, Value), String> {
    let model = &compiled.model;
    let bound = crate::transcribe::first_objective_bound(model, optimum)
        .ok_or("the model has no second objective")?;
    if !bound.is_finite() {
        return Err(format!(
            "the first objective's optimum {optimum} is not finite"
        ));
    }
    let options = crate::transcribe::Options {
        first_objective_bound: Some(bound),
        ..options.clone()
    };
    let t = crate::transcribe::transcribe_with(model, &options).map_err(|d| d.message.clone())?;
    let sign = model.objective.sense.sign();
    let within = model.objective.second.as_ref().map_or(0.0, |s| s.within);
    Ok((
        t,
        json!({
            "first_objective_optimum": sign * optimum,
            "first_objective_bound": sign * bound,
            "within": within,
        }),
    ))
}

/// [`solve_case`], and with `--also-from` (`second`) the same case again from that
/// solution (its radii stripped: `chain::without_radii`); the better of the two
/// (`chain::better`) is written to `case.dir` with `second_start` saying what was tried,
/// each start's own results stay in `case.dir/stages/start=chain|also_from/`.
fn solve_starts(
    args: &Args,
    options: &[(String, String)],
    compiled: &crate::Compiled,
    transcription: Transcription,
    case: Case<'_>,
    second: &Option<Value>,
) -> (u8, Option<Value>) {
    let Some(second) = second else {
        return solve_case(args, options, compiled, transcription, case);
    };
    let model = &compiled.model;
    let stages = case.dir.join("stages");
    let first_dir = stages.join("start=chain");
    let (first_code, first) = solve_case(
        args,
        options,
        compiled,
        transcription,
        Case {
            dir: &first_dir,
            ..case
        },
    );
    // Ctrl-C during the first start: no second one; the first's results are the answer.
    if super::interrupt::requested()
        && let Some(first) = &first
    {
        if let Err(e) = copy_outputs(&first_dir, case.dir, first) {
            eprintln!(
                "error: cannot write the results to `{}`: {e}",
                case.dir.display()
            );
            return (FAILURE, None);
        }
        return (first_code, Some(first.clone()));
    }
    let other = match crate::transcribe::transcribe_with(model, &args.transcription.options()) {
        Ok(t) => t,
        Err(d) => {
            eprintln!("error: {}", d.message);
            return (FAILURE, None);
        }
    };
    let start = super::chain::without_radii(model, second);
    let second_dir = stages.join("start=also_from");
    eprintln!("brace: the same case again from --also-from (a second start; the better is kept)");
    let mut second_options: Vec<(String, String)> =
        super::chain::second_start_options(&args.solver)
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
    second_options.extend(options.iter().cloned());
    let (second_code, second) = solve_case(
        args,
        &second_options,
        compiled,
        other,
        Case {
            set: case.set,
            previous: Some(&start),
            dir: &second_dir,
            lexicographic: None,
        },
    );
    // A start that could not be made (or written) is an error, not a worse result.
    if first.is_none() {
        return (first_code, None);
    }
    if second.is_none() {
        return (second_code, None);
    }
    let maximize = model.objective.sense == crate::check::ir::Sense::Maximize;
    let objective = |v: &Option<Value>| v.as_ref().map_or(Value::Null, |v| v["objective"].clone());
    let summary = |v: &Option<Value>| {
        let v = v.as_ref().unwrap_or(&Value::Null);
        json!({"status": v["status"], "objective": v["objective"],
               "iterations": v["iterations"], "solve_time_s": v["solve_time_s"]})
    };
    let record = |kept: &str| {
        json!({
            "from": args.also_from.as_ref().map(|p| p.display().to_string()),
            "kept": kept,
            "chain": summary(&first),
            "also_from": summary(&second),
        })
    };
    let (code, kept, from, name) = match (&first, &second) {
        (Some(a), Some(b)) if super::chain::better(maximize, a, b) => {
            (second_code, second.clone(), &second_dir, "also_from")
        }
        _ => (first_code, first.clone(), &first_dir, "chain"),
    };
    let Some(mut kept) = kept else {
        return (code, None);
    };
    kept["second_start"] = record(name);
    eprintln!(
        "brace: kept the start from {name} (objectives: chain {}, also_from {})",
        objective(&first),
        objective(&second)
    );
    if let Err(e) = copy_outputs(from, case.dir, &kept) {
        eprintln!(
            "error: cannot write the results to `{}`: {e}",
            case.dir.display()
        );
        return (FAILURE, None);
    }
    (code, Some(kept))
}

/// The output files of one start copied to `dir`, its solution.json as `json`.
fn copy_outputs(from: &Path, dir: &Path, json: &Value) -> std::io::Result<()> {
    let json = serde_json::to_string_pretty(json).map_err(std::io::Error::other)?;
    let mut files = vec![("solution.json", json)];
    for file in ["trajectory.csv", "states.svg", "controls.svg"] {
        files.push((file, std::fs::read_to_string(from.join(file))?));
    }
    let files: Vec<(&str, &str)> = files.iter().map(|(n, c)| (*n, c.as_str())).collect();
    write_set(dir, &files)
}

/// `dir/solution.json`, written whole.
fn write_solution(dir: &Path, json: &Value) -> std::io::Result<()> {
    let json = serde_json::to_string_pretty(json).map_err(std::io::Error::other)?;
    write_whole(&dir.join("solution.json"), &json)
}

/// Where one case of a solve stands: its `--set` values (those of a stage of the chain
/// differ from the command line's), the solution it starts from, where its results go,
/// and, for a lexicographic second stage, what solution.json says of it.
struct Case<'a> {
    set: &'a [Override],
    previous: Option<&'a Value>,
    dir: &'a Path,
    lexicographic: Option<Value>,
}

/// Solves one case and writes its results to `case.dir`, through the smoothing
/// continuation where the case has smoothed robust norms (cli/continuation.rs): the
/// stages with the smoothing raised write theirs to `case.dir/stages/eps_floor=EPS/`,
/// each starting from the last one solved (the first from the case's own start), then
/// the model's own. The exit code and the solution.json written.
fn solve_case(
    args: &Args,
    options: &[(String, String)],
    compiled: &crate::Compiled,
    transcription: Transcription,
    case: Case<'_>,
) -> (u8, Option<Value>) {
    use super::continuation::{label, run, stages};
    let model = &compiled.model;
    let floor = args.eps_continuation;
    let stages = if args.init.is_none() && case.lexicographic.is_none() {
        stages(model, &args.transcription.options(), floor)
    } else {
        Vec::new()
    };
    if stages.is_empty() {
        return solve_once(args, options, compiled, transcription, case, None);
    }
    let schedule: Vec<String> = stages.iter().map(|s| label(s.eps)).collect();
    eprintln!(
        "brace: the robust norms smoothed by at least {}, then as the model says, each from the last solved (--eps-continuation)",
        schedule.join(", then ")
    );
    let Case {
        set,
        previous,
        dir,
        lexicographic,
    } = case;
    let mut model_stage = Some((transcription, lexicographic));
    let mut last_code = SUCCESS;
    let mut last_dir = dir.to_path_buf();
    let solve = |stage: Option<&super::continuation::Stage>, warm: Option<&Value>| {
        let stage_dir;
        let (t, lexicographic, dir) = match stage {
            Some(stage) => {
                let t = crate::transcribe::transcribe_with(model, &stage.options).map_err(|d| {
                    eprintln!("error: {}", d.message);
                    FAILURE
                })?;
                eprintln!(
                    "brace: the robust norms smoothed by at least {}",
                    label(stage.eps)
                );
                stage_dir = dir
                    .join("stages")
                    .join(format!("eps_floor={}", label(stage.eps)));
                (t, None, stage_dir.as_path())
            }
            None => {
                eprintln!("brace: the robust norms as the model smooths them");
                let (t, lexicographic) = model_stage.take().expect("the model's stage runs once");
                (t, lexicographic, dir)
            }
        };
        let case = Case {
            set,
            previous: if warm.is_some() { None } else { previous },
            dir,
            lexicographic,
        };
        let (code, json) = solve_once(args, options, compiled, t, case, warm);
        last_code = code;
        last_dir = dir.to_path_buf();
        json.ok_or(code)
    };
    let answer = match run(&stages, floor, solve, super::interrupt::requested) {
        Ok(answer) => answer,
        Err(code) => return (code, None),
    };
    if super::interrupt::requested() {
        // Ctrl-C in a smoother stage: its iterate is the answer, in `dir` as always.
        if last_dir != dir
            && let Err(e) = copy_outputs(&last_dir, dir, &answer)
        {
            eprintln!(
                "error: cannot write the results to `{}`: {e}",
                dir.display()
            );
            return (FAILURE, None);
        }
        return (last_code, Some(answer));
    }
    if let Err(e) = write_solution(dir, &answer) {
        eprintln!(
            "error: cannot write the results to `{}`: {e}",
            dir.display()
        );
        return (FAILURE, None);
    }
    (last_code, Some(answer))
}

/// Solves one case once and writes its results to `case.dir`: from `warm` (a solution of
/// the same NLP, primal and dual), from `--init`, from the previous case of the chain, or
/// from the model's guess.
fn solve_once(
    args: &Args,
    options: &[(String, String)],
    compiled: &crate::Compiled,
    mut transcription: Transcription,
    case: Case<'_>,
    warm: Option<&Value>,
) -> (u8, Option<Value>) {
    let Case {
        set,
        previous,
        dir,
        lexicographic,
    } = case;
    let model = &compiled.model;
    if let Some(solution) = warm {
        if let Err(e) = transcription.warm_start(model, solution) {
            eprintln!("error: cannot start from the smoother stage's solution: {e}");
            return (FAILURE, None);
        }
    } else if let Some(path) = &args.init {
        let previous = crate::limits::read_json(path);
        if let Some(w) = previous
            .as_ref()
            .ok()
            .and_then(|v| super::provenance::other_model(v, &args.file, model))
        {
            eprintln!("warning: --init `{}`: {w}", path.display());
        }
        let applied = previous.and_then(|v| transcription.warm_start(model, &v));
        if let Err(e) = applied {
            eprintln!("error: cannot start from `{}`: {e}", path.display());
            return (USAGE_ERROR, None);
        }
    } else if let Some(previous) = previous {
        let started =
            super::chain::with_robust_start(model, &transcription, &compiled.sources, previous)
                .and_then(|(start, notes)| {
                    transcription.start_from_case(model, &start)?;
                    Ok(notes)
                });
        match started {
            Ok(notes) => {
                for n in notes {
                    eprintln!("brace: {n}");
                }
            }
            Err(e) => {
                eprintln!("error: cannot start from the previous case: {e}");
                return (FAILURE, None);
            }
        }
    }
    let warm_start = args.init.is_some() || warm.is_some();
    let (mut solver, print_table) = match build_solver(&args.solver, warm_start, options) {
        Ok(built) => built,
        Err(e) => {
            eprintln!("error: {e}");
            return (USAGE_ERROR, None);
        }
    };
    let case = super::chain::label(model);
    eprintln!(
        "brace: {}{} with {} intervals ({}), {} variables, {} constraints, compiled in {:.3} s",
        model.name,
        if case.is_empty() {
            String::new()
        } else {
            format!(" [{case}]")
        },
        model.intervals,
        model.integrator.name(),
        transcription.nlp.num_variables(),
        transcription.nlp.num_constraints(),
        transcription.compile_seconds
    );
    let started = Instant::now();
    let mut rows = 0usize;
    let mut print_row = |info: &IterationInfo| {
        if print_table {
            if rows.is_multiple_of(10) {
                eprintln!("{}", table_header());
            }
            rows += 1;
            eprintln!("{}", table_row(info));
        }
        // Ctrl-C: stop here, at the end of an iteration (cli/interrupt.rs).
        !super::interrupt::requested()
    };
    let interrupt = super::interrupt::install();
    let mut recording = super::eval_record::Recording::new(&mut transcription.nlp);
    let solved = solver.solve(&mut recording, Some(&mut print_row));
    let last_eval_error = recording.last_error().cloned();
    drop(interrupt);
    let solution = match solved {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {} could not start: {e}", solver.name());
            return (start_failure_code(&e), None);
        }
    };
    if let (Status::EvaluationError, Some(e)) = (solution.status, &last_eval_error) {
        eprintln!("brace: the last evaluation that failed: {e}");
    }
    let wall = started.elapsed().as_secs_f64();
    let objective = transcription.objective_sign * solution.objective;
    eprintln!(
        "solver: {}\nstatus: {}\nobjective: {objective:.10e}\niterations: {}\ntime: {wall:.3} s ({:.3} s in evaluation, {:.3} s in the solver)\nconstraint violation: {:.3e}",
        solver.name(),
        solution.status,
        solution.iterations,
        solution.eval_time.as_secs_f64(),
        (solution.solve_time - solution.eval_time.min(solution.solve_time)).as_secs_f64(),
        solution.constraint_violation
    );
    if let Some(la) = &solution.linear_algebra {
        eprintln!(
            "linear algebra: {} factorisations ({:.2} per iteration), {} solves, {} refinement steps",
            la.factorizations,
            la.per_iteration(solution.iterations),
            la.solves,
            la.refinement_steps
        );
    }
    let violations = super::violations::at(&mut transcription, &solution.x);
    if !matches!(solution.status, Status::Optimal | Status::Acceptable) && !violations.is_empty() {
        eprintln!(
            "{}",
            super::violations::report(&compiled.sources, &violations)
        );
    }
    let held = if solution.status == Status::LocallyInfeasible {
        super::held_bounds::at(model, &mut transcription, &solution.x)
    } else {
        Vec::new()
    };
    if !held.is_empty() {
        eprintln!("{}", super::held_bounds::report(&compiled.sources, &held));
    }
    let mut json = solution_json(model, &transcription, &solution, solver.name());
    json["violations"] = super::violations::to_json(&compiled.sources, &violations);
    json["held_bounds"] = super::held_bounds::to_json(&compiled.sources, &held);
    if let Value::Object(map) = &mut json {
        map.extend(super::provenance::describe(
            &args.file,
            set,
            model,
            solver.name(),
            options,
            warm_start,
            &transcription.trajectory(model, &solution.x).states,
        ));
    }
    if let Some(mut stage) = lexicographic {
        // The first objective at the second stage's solution, from its shared row.
        let mut g = vec![0.0; transcription.nlp.num_constraints()];
        if let Some(row) = transcription.nlp.shared_row()
            && transcription.nlp.constraints(&solution.x, &mut g).is_ok()
        {
            stage["first_objective"] = json!(model.objective.sense.sign() * g[row]);
        }
        json["lexicographic"] = stage;
    }
    if let Err(e) = write_outputs(dir, model, &transcription, &solution, &json) {
        eprintln!(
            "error: cannot write the results to `{}`: {e}",
            dir.display()
        );
        return (FAILURE, None);
    }
    eprintln!(
        "wrote solution.json, trajectory.csv, states.svg and controls.svg to {}",
        dir.display()
    );
    let code = match solution.status {
        Status::Optimal => SUCCESS,
        Status::Acceptable => ACCEPTABLE,
        _ => NOT_SOLVED,
    };
    (code, Some(json))
}

fn value_json(v: &crate::check::ir::Value) -> Value {
    if v.shape.is_scalar() {
        json!(v.data[0])
    } else {
        json!(v.data)
    }
}

/// Per mesh point: a number for a real, an array for a vector or matrix (row-major).
fn series_json(series: &[Series]) -> Value {
    let mut map = Map::new();
    for s in series {
        let values: Vec<Value> = s
            .values
            .iter()
            .map(|v| if s.len == 1 { json!(v[0]) } else { json!(v) })
            .collect();
        map.insert(s.name.clone(), Value::Array(values));
    }
    Value::Object(map)
}

/// The solution file's contents.
pub fn solution_json(
    model: &crate::Model,
    transcription: &Transcription,
    solution: &Solution,
    solver: &str,
) -> Value {
    let traj = transcription.trajectory(model, &solution.x);
    let mut params = Map::new();
    for (name, v) in &model.params {
        params.insert(name.clone(), value_json(v));
    }
    for c in &model.choices {
        params.insert(c.param.clone(), json!(c.value));
    }
    let mut vars = Map::new();
    for s in &traj.vars {
        let v = &s.values[0];
        vars.insert(
            s.name.clone(),
            if s.len == 1 { json!(v[0]) } else { json!(v) },
        );
    }
    let nlp = &transcription.nlp;
    let constraint_names: Vec<String> = (0..nlp.num_constraints())
        .map(|j| nlp.constraint_name(j))
        .collect();
    json!({
        "status": solution.status.as_str(),
        "solver": solver,
        "objective": transcription.objective_sign * solution.objective,
        "iterations": solution.iterations,
        "solve_time_s": solution.solve_time.as_secs_f64(),
        "eval_time_s": solution.eval_time.as_secs_f64(),
        "compile_time_s": transcription.compile_seconds,
        "constraint_violation": solution.constraint_violation,
        "linear_algebra": solution.linear_algebra.map(|la| json!({
            "factorizations": la.factorizations,
            "factorizations_per_iteration": la.per_iteration(solution.iterations),
            "solves": la.solves,
            "refinement_steps": la.refinement_steps,
            "factor_time_s": la.factor_time.as_secs_f64(),
            "solve_time_s": la.solve_time.as_secs_f64(),
        })),
        "problem": model.name,
        "integrator": model.integrator.name(),
        "intervals": model.intervals,
        "parameters": Value::Object(params),
        "time": traj.times,
        "states": series_json(&traj.states),
        "controls": series_json(&traj.all_controls()),
        "vars": Value::Object(vars),
        "nlp": { "x": solution.x },
        "multipliers": {
            "constraints": solution.lambda,
            "constraint_names": constraint_names,
            "bounds_lower": solution.z_l,
            "bounds_upper": solution.z_u,
        },
    })
}

/// One row per mesh point: time, every state entry, every control entry (empty at the
/// last point for piecewise-constant controls; node controls have a value there).
pub fn trajectory_csv(model: &crate::Model, transcription: &Transcription, x: &[f64]) -> String {
    let traj = transcription.trajectory(model, x);
    let controls = traj.all_controls();
    let mut out = String::from("t");
    let header = |out: &mut String, series: &[Series]| {
        for s in series {
            for label in &s.labels {
                // A comma inside a matrix entry's label would split the column.
                let _ = write!(out, ",{}", label.replace(", ", ";"));
            }
        }
    };
    header(&mut out, &traj.states);
    header(&mut out, &controls);
    out.push('\n');
    for (k, t) in traj.times.iter().enumerate() {
        let _ = write!(out, "{t}");
        for s in &traj.states {
            for v in &s.values[k] {
                let _ = write!(out, ",{v}");
            }
        }
        for s in &controls {
            for i in 0..s.len {
                match s.values.get(k) {
                    Some(v) => {
                        let _ = write!(out, ",{}", v[i]);
                    }
                    None => out.push(','),
                }
            }
        }
        out.push('\n');
    }
    out
}

fn write_outputs(
    dir: &Path,
    model: &crate::Model,
    transcription: &Transcription,
    solution: &Solution,
    json: &Value,
) -> std::io::Result<()> {
    let json = serde_json::to_string_pretty(json).map_err(std::io::Error::other)?;
    let csv = trajectory_csv(model, transcription, &solution.x);
    let traj = transcription.trajectory(model, &solution.x);
    let states = super::plot::plot(&traj.states, &traj.times, false);
    let mut controls = super::plot::plot(&traj.controls, &traj.times, true);
    let nodes = super::plot::plot(&traj.node_controls, &traj.times, false);
    controls.panels.extend(nodes.panels);
    controls.not_drawn.extend(nodes.not_drawn);
    write_set(
        dir,
        &[
            ("solution.json", &json),
            ("trajectory.csv", &csv),
            ("states.svg", &super::plot::svg("states", &states)),
            ("controls.svg", &super::plot::svg("controls", &controls)),
        ],
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_missing_library_exits_3_and_a_rejected_option_2() {
        let missing = SolveError::Unavailable("apt-get install coinor-libipopt-dev".into());
        assert_eq!(start_failure_code(&missing), 3);
        assert_eq!(
            start_failure_code(&SolveError::InvalidOption("tol".into())),
            2
        );
    }

    #[test]
    fn every_listed_solver_builds_and_others_are_refused() {
        for name in SOLVERS {
            let (solver, _) = build_solver(name, false, &[]).expect(name);
            assert_eq!(solver.name(), name);
        }
        assert!(build_solver("snopt", false, &[]).is_err());
    }

    #[test]
    fn the_table_is_printed_for_backends_that_print_none() {
        let table = |name, opts: &[(String, String)]| build_solver(name, false, opts).unwrap().1;
        assert!(!table("ipm", &[]));
        assert!(table("ipopt", &[]));
        assert!(!table("ipopt", &[("print_level".into(), "5".into())]));
        assert!(table("nlopt", &[]));
    }

    #[test]
    fn warm_start_options_go_to_the_barrier_methods_only() {
        assert!(build_solver("ipm", true, &[]).is_ok());
        assert!(build_solver("ipopt", true, &[]).is_ok());
        // NLopt rejects mu_init, so it must get none.
        assert!(Nlopt::new().set_option("mu_init", "1e-6").is_err());
        assert!(build_solver("nlopt", true, &[]).is_ok());
    }

    #[test]
    fn table_rows_use_c_style_exponents() {
        assert_eq!(sci(59.727, 2, 9), " 5.97e+01");
        assert_eq!(sci(1.5e-13, 2, 9), " 1.50e-13");
        assert_eq!(sci(f64::NAN, 2, 9), "      NaN");
    }
}
