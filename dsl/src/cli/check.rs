//! `brace check FILE`: parse and check; a one-line summary or the diagnostics.

use std::path::PathBuf;

use super::{SUCCESS, USAGE_ERROR, USER_ERROR};
use crate::check::Override;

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
    match crate::load_file_with(&args.file, &options) {
        Ok(compiled) => {
            eprint!("{}", compiled.render_warnings(color));
            match compiled.summary() {
                Ok(summary) => {
                    println!("{summary}");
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
        Err(crate::Error::Io { path, message }) => {
            eprintln!("error: cannot read `{}`: {message}", path.display());
            USAGE_ERROR
        }
        Err(crate::Error::Invalid(report)) => {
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
