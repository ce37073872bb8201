//! `brace audit SOLUTION.json`: the solution's motion re-evaluated in plain f64
//! rigid-body code (crate::audit), one line per family of constraints; exit 1 when one is
//! violated beyond its tolerance.

use std::path::PathBuf;

use super::{SUCCESS, USAGE_ERROR, USER_ERROR};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// A solution.json written by `brace solve`.
    pub solution: PathBuf,
    /// The model file (default: the one in the solution's provenance).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// The largest violation accepted, in metres and radians; forces and torques relative
    /// to the plan's largest (times 1 + max |lambda|, |tau|).
    #[arg(long, default_value_t = crate::audit::DEFAULT_TOLERANCE)]
    pub tolerance: f64,
    /// Print the audit as JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: &Args) -> u8 {
    match execute(args) {
        Ok(code) => code,
        Err((code, message)) => {
            eprintln!("error: {message}");
            code
        }
    }
}

fn execute(args: &Args) -> Result<u8, (u8, String)> {
    if !(args.tolerance.is_finite() && args.tolerance > 0.0) {
        return Err((USAGE_ERROR, "--tolerance must be a positive number".into()));
    }
    let solution = crate::limits::read_json(&args.solution).map_err(|e| {
        (
            USAGE_ERROR,
            format!("cannot read `{}`: {e}", args.solution.display()),
        )
    })?;
    let solved =
        super::provenance::model_of(&solution, &args.solution, args.model.as_deref(), "audit")?;
    let audit =
        crate::audit::audit(&solved.compiled.model, &solution, args.tolerance).map_err(|e| {
            (
                USER_ERROR,
                format!("cannot audit `{}`: {e}", args.solution.display()),
            )
        })?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&audit.to_json()).unwrap_or_default()
        );
    } else {
        println!(
            "{} re-evaluated in plain f64 rigid-body code (worst violation per family):",
            args.solution.display()
        );
        print!("{}", audit.table());
    }
    if audit.passed() {
        Ok(SUCCESS)
    } else {
        eprintln!("error: the solution violates its physics beyond the tolerance (above)");
        Ok(USER_ERROR)
    }
}
