//! `brace suf FILE [--solution SOL.json]`: the independent check of a robust block at
//! every interval: its radius, the best radius over affine gains (`suf_affine`, an exact
//! SOCP) and an upper estimate over any recourse (`suf_lp`, LPs per direction), solved
//! by clarabel with no code shared with the counterpart (docs/robust.md, "brace suf").
//!
//! Exit codes: 0 the check passes; 1 the program is wrong or has no robust block;
//! 2 bad arguments or a solution that does not fit the problem; 3 the check fails (an
//! optimised radius above `suf_affine`, or `suf_affine` above `suf_lp`, beyond the
//! tolerances) or could not be made.

use std::fmt::Write as _;
use std::path::PathBuf;

use serde_json::{Value, json};

use super::{FAILURE, SUCCESS, USAGE_ERROR, USER_ERROR};
use crate::check::Override;
use crate::suf::{self, Report, SufError};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The problem file.
    pub file: PathBuf,
    /// A solution.json of `brace solve` (of this problem or another with the same names
    /// and mesh); default: the file's initial guess.
    #[arg(long, value_name = "SOL.json")]
    pub solution: Option<PathBuf>,
    /// Override a param: `--set NAME=VALUE` (VALUE in brace syntax, e.g. 2.5 or [0, 1]).
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<Override>,
    /// Print the result as JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// The robust block to check, numbered from 0 in file order.
    #[arg(long, default_value_t = 0)]
    pub block: usize,
    /// Sampled directions for the LP bound of ball and ellipsoid sets.
    #[arg(long, default_value_t = 1000)]
    pub directions: usize,
    /// Solve every direction's LP, also those whose affine lower bound shows they
    /// cannot lower `suf_lp` (slower; the same result).
    #[arg(long)]
    pub every_direction: bool,
}

fn exit_code(e: &SufError) -> u8 {
    match e {
        SufError::NoRobustBlock | SufError::Model(_) => USER_ERROR,
        SufError::NoSuchBlock { .. } | SufError::Solution(_) => USAGE_ERROR,
        SufError::Unsupported(_) | SufError::Solver(_) => FAILURE,
    }
}

pub fn run(args: &Args, color: bool) -> u8 {
    let options = crate::Options {
        overrides: args.set.clone(),
        ..Default::default()
    };
    // The robust block is looked for before the (slower) transcription.
    match crate::load_file_with(&args.file, &options) {
        Ok(c) if c.model.robust.is_empty() => {
            eprintln!(
                "error: {}: {}",
                args.file.display(),
                SufError::NoRobustBlock
            );
            return USER_ERROR;
        }
        Ok(c) if args.block >= c.model.robust.len() => {
            let e = SufError::NoSuchBlock {
                index: args.block,
                count: c.model.robust.len(),
            };
            eprintln!("error: {e}");
            return USAGE_ERROR;
        }
        _ => {}
    }
    // The transcription gives the layout of `nlp.x` and the initial guess; its options
    // (gain elimination, smoothing) change neither.
    let transcribe = crate::transcribe::Options::default();
    let (compiled, transcription) =
        match super::load_and_transcribe(&args.file, &args.set, &transcribe, color) {
            Ok(loaded) => loaded,
            Err(code) => return code,
        };
    let model = &compiled.model;
    let nominal = match &args.solution {
        None => suf::nominal::from_guess(model, &transcription),
        Some(path) => {
            let value = crate::limits::read_json(path);
            let value = match value {
                Ok(v) => v,
                Err(e) => {
                    eprintln!("error: cannot read `{}`: {e}", path.display());
                    return USAGE_ERROR;
                }
            };
            if let Some(w) = super::provenance::other_model(&value, &args.file, model) {
                eprintln!("warning: --solution `{}`: {w}", path.display());
            }
            let required = suf::required_names(model, args.block);
            match suf::nominal::from_solution(model, &transcription, &value, &required) {
                Ok(n) => {
                    for m in &n.param_mismatches {
                        eprintln!("warning: {m}");
                    }
                    n
                }
                Err(e) => {
                    eprintln!("error: `{}` does not fit the problem: {e}", path.display());
                    return USAGE_ERROR;
                }
            }
        }
    };
    let options = suf::Options {
        block: args.block,
        directions: args.directions.max(1),
        prune: !args.every_direction,
        lp: true,
    };
    let report = match suf::check(model, &nominal, &compiled.sources, &options) {
        Ok(r) => r,
        Err(SufError::Model(d)) => {
            eprint!(
                "{}",
                crate::diagnostics::render_all(&compiled.sources, &[*d], color)
            );
            return USER_ERROR;
        }
        Err(e) => {
            eprintln!("error: {e}");
            return exit_code(&e);
        }
    };
    let source = match &args.solution {
        Some(p) => format!("the solution `{}`", p.display()),
        None => "the initial guess".to_string(),
    };
    if args.json {
        match serde_json::to_string_pretty(&report_json(&report)) {
            Ok(text) => println!("{text}"),
            Err(e) => {
                eprintln!("error: {e}");
                return FAILURE;
            }
        }
    } else {
        print!("{}", table(&report, &model.name, &source));
    }
    let failures = report.failures();
    if failures.is_empty() {
        SUCCESS
    } else {
        for f in &failures {
            eprintln!("FAILED: {f}");
        }
        FAILURE
    }
}

/// A number for JSON: `null` for an infinite or NaN value.
fn num(x: f64) -> Value {
    if x.is_finite() { json!(x) } else { Value::Null }
}

/// `{"block": 0, "points": [{"k", "t", "radius", "optimised", "suf_affine", "suf_lp",
/// "gains": {"K": [[...]]}, ...}], ...}`; infinite values are `null` (with `unbounded`).
pub fn report_json(r: &Report) -> Value {
    let points: Vec<Value> = r
        .points
        .iter()
        .map(|p| {
            let mut gains = serde_json::Map::new();
            for ((name, rows, cols), k) in r.gains.iter().zip(&p.gains) {
                let value = match k {
                    Some(k) => Value::Array(
                        (0..*rows)
                            .map(|i| Value::Array((0..*cols).map(|j| num(k[i * cols + j])).collect()))
                            .collect(),
                    ),
                    None => Value::Null,
                };
                gains.insert(name.clone(), value);
            }
            json!({
                "k": p.k,
                "t": p.t,
                "radius": p.radius.map_or(Value::Null, num),
                "optimised": r.optimised,
                "suf_affine": num(p.suf_affine),
                "suf_lp": num(p.suf_lp),
                "unbounded": p.suf_affine.is_infinite(),
                "gains": Value::Object(gains),
                "tol_radius": num(p.tol_radius),
                "tol_lp": num(p.tol_lp),
                "nominal_violation": p.nominal_violation.as_ref().map(|(what, v)| json!({"row": what, "value": v})),
                "lps": p.lps,
                "worst_direction": p.worst_direction,
                "reduced_accuracy": p.reduced_accuracy,
                "failures": p.failures(r.optimised),
            })
        })
        .collect();
    let (affine, lp) = ratios(r);
    json!({
        "block": r.block,
        "set": r.set,
        "optimised": r.optimised,
        "lp_exact": r.lp_exact,
        "constraint_violation": r.violation,
        "points": points,
        "summary": {
            "radius_over_suf_affine": stats_json(&affine),
            "suf_lp_over_suf_affine": stats_json(&lp),
        },
        "ok": r.failures().is_empty(),
        "seconds": r.seconds,
    })
}

/// The finite ratios radius / suf_affine and suf_lp / suf_affine over the points.
fn ratios(r: &Report) -> (Vec<f64>, Vec<f64>) {
    let finite = |x: f64| x.is_finite().then_some(x);
    let affine = r
        .points
        .iter()
        .filter_map(|p| finite(p.radius? / p.suf_affine))
        .collect();
    let lp = r
        .points
        .iter()
        .filter_map(|p| finite(p.lp_ratio()))
        .collect();
    (affine, lp)
}

fn stats(xs: &[f64]) -> Option<(f64, f64, f64)> {
    if xs.is_empty() {
        return None;
    }
    let mean = xs.iter().sum::<f64>() / xs.len() as f64;
    let min = xs.iter().copied().fold(f64::INFINITY, f64::min);
    let max = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    Some((mean, min, max))
}

fn stats_json(xs: &[f64]) -> Value {
    match stats(xs) {
        Some((mean, min, max)) => json!({"mean": mean, "min": min, "max": max}),
        None => Value::Null,
    }
}

fn cell(x: Option<f64>, width: usize) -> String {
    match x {
        Some(v) if v.is_infinite() => format!("{:>width$}", "inf"),
        Some(v) if v.is_nan() => format!("{:>width$}", "-"),
        Some(v) => format!("{v:>width$.9}"),
        None => format!("{:>width$}", "-"),
    }
}

/// The table of `brace suf` without `--json`.
pub fn table(r: &Report, problem: &str, source: &str) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "brace suf: {problem}, robust block {} ({} set, radius {}), at {source} (constraint violation {:.3e})",
        r.block,
        r.set,
        if r.optimised { "optimised" } else { "fixed" },
        r.violation
    );
    let _ = writeln!(
        out,
        "{:>4} {:>10} {:>18} {:>18} {:>18} {:>12}",
        "k", "t", "radius", "suf_affine", "suf_lp", "lp/affine"
    );
    for p in &r.points {
        let ratio = p.lp_ratio();
        let _ = write!(
            out,
            "{:>4} {:>10.5} {} {} {} {}",
            p.k,
            p.t,
            cell(p.radius, 18),
            cell(Some(p.suf_affine), 18),
            cell(Some(p.suf_lp), 18),
            if ratio.is_finite() {
                format!("{ratio:>12.6}")
            } else {
                format!("{:>12}", "-")
            }
        );
        if let Some((what, v)) = &p.nominal_violation {
            let _ = write!(out, "  nominal row violated by {v:.3e}: {what}");
        }
        if !p.failures(r.optimised).is_empty() {
            out.push_str("  FAILED");
        } else if p.radius.is_some_and(|x| x > p.suf_affine + p.tol_radius) {
            out.push_str("  radius above suf_affine (not robust there)");
        }
        out.push('\n');
    }
    let (affine, lp) = ratios(r);
    let line = |name: &str, xs: &[f64]| match stats(xs) {
        Some((mean, min, max)) => {
            format!("{name}: mean {mean:.6}, min {min:.6}, max {max:.6}")
        }
        None => format!("{name}: -"),
    };
    let _ = writeln!(out, "{}", line("radius / suf_affine", &affine));
    let _ = writeln!(out, "{}", line("suf_lp / suf_affine", &lp));
    let lps: usize = r.points.iter().map(|p| p.lps).sum();
    let _ = writeln!(
        out,
        "suf_lp: {} ({lps} LPs); time {:.3} s",
        if r.lp_exact {
            "exact (every vertex or end point)"
        } else {
            "sampled directions, an upper bound"
        },
        r.seconds
    );
    let failures = r.failures();
    let radius_known = r.points.iter().any(|p| p.radius.is_some());
    if failures.is_empty() {
        let _ = writeln!(
            out,
            "check: passed ({}suf_affine <= suf_lp within the tolerances at every point)",
            match (r.optimised, radius_known) {
                (true, true) => "radius <= suf_affine and ",
                (_, false) => "the radius is not in the solution; ",
                (false, true) => "",
            }
        );
    } else {
        let _ = writeln!(out, "check: FAILED at {} point(s)", failures.len());
    }
    out
}
