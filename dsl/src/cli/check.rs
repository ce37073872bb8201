//! `brace check FILE`: parse and check; a one-line summary or the diagnostics. A model
//! with choice params is checked in every case (each assignment of the params that
//! `--set` leaves open), one summary line each.

use std::path::PathBuf;

use super::{SUCCESS, USAGE_ERROR, USER_ERROR};
use crate::check::Override;
use crate::check::cases::{MAX_CASES, assignments};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The problem file.
    pub file: PathBuf,
    /// Override a param: `--set NAME=VALUE` (VALUE in brace syntax, e.g. 2.5 or [0, 1]).
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<Override>,
}

pub fn run(args: &Args, color: bool) -> u8 {
    let options = crate::Options {
        overrides: args.set.clone(),
        ..Default::default()
    };
    let first = match crate::load_file_with(&args.file, &options) {
        Ok(compiled) => compiled,
        Err(e) => return report_failure(args, &e, color),
    };
    eprint!("{}", first.render_warnings(color));
    if first.model.choices.is_empty() {
        return summarise(&first, None, color);
    }
    let Some(cases) = assignments(&first.model.choices, &args.set) else {
        eprintln!(
            "note: more than {MAX_CASES} cases; only the one chosen by the defaults and --set is checked"
        );
        return summarise(&first, Some(&case_label(&first.model)), color);
    };
    let mut status = SUCCESS;
    for case in cases {
        let mut options = options.clone();
        for (name, value) in &case {
            options = options.set(name, value);
        }
        let label = case
            .iter()
            .map(|(n, v)| format!("{n}={v}"))
            .collect::<Vec<_>>()
            .join(", ");
        let code = match crate::load_file_with(&args.file, &options) {
            Ok(compiled) => summarise(&compiled, Some(&label), color),
            Err(e) => {
                eprintln!("in the case {label}:");
                report_failure(args, &e, color)
            }
        };
        status = status.max(code);
    }
    status
}

/// The case a compiled model is: its choice params and their values.
fn case_label(m: &crate::check::ir::Model) -> String {
    m.choices
        .iter()
        .map(|c| format!("{}={}", c.param, c.value))
        .collect::<Vec<_>>()
        .join(", ")
}

fn summarise(compiled: &crate::Compiled, case: Option<&str>, color: bool) -> u8 {
    match compiled.summary() {
        Ok(summary) => {
            match case {
                Some(label) => println!("[{label}] {summary}"),
                None => println!("{summary}"),
            }
            SUCCESS
        }
        Err(d) => {
            eprint!(
                "{}",
                crate::diagnostics::render_all(&compiled.sources, &[*d], color)
            );
            USER_ERROR
        }
    }
}

fn report_failure(args: &Args, e: &crate::Error, color: bool) -> u8 {
    match e {
        crate::Error::Io { path, message } => {
            eprintln!("error: cannot read `{}`: {message}", path.display());
            USAGE_ERROR
        }
        crate::Error::Invalid(report) => {
            eprint!("{}", report.render(color));
            let n = report.error_count();
            eprintln!(
                "error: {} has {n} error{}",
                args.file.display(),
                if n == 1 { "" } else { "s" }
            );
            USER_ERROR
        }
    }
}
