//! The `brace` command line.
//!
//! Each subcommand is a module with an `Args` struct (clap) and a `run` function; adding
//! one means adding a variant to [`Command`] and a line to [`dispatch`].
//!
//! Exit codes: [`SUCCESS`] 0, [`USER_ERROR`] 1 (the program or its data is wrong),
//! [`USAGE_ERROR`] 2 (bad arguments, missing files), [`FAILURE`] 3 (the work could not be
//! done, e.g. a solver failed; for `brace suf`, also: the check failed); `brace solve`
//! adds [`solve::ACCEPTABLE`] 4 and [`solve::NOT_SOLVED`] 5.

pub mod audit;
mod chain;
mod check;
mod continuation;
pub mod derivatives;
mod eval_record;
mod held_bounds;
pub mod inspect;
mod interrupt;
mod out_dir;
pub mod plot;
mod provenance;
pub mod reproduce;
pub mod resample;
mod robot;
pub mod simulate;
pub mod solve;
pub mod suf;
mod view;
mod violations;

use std::io::IsTerminal;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

pub const SUCCESS: u8 = 0;
pub const USER_ERROR: u8 = 1;
pub const USAGE_ERROR: u8 = 2;
pub const FAILURE: u8 = 3;

#[derive(Debug, Parser)]
#[command(
    name = "brace",
    version,
    about = "Robust optimal control: model, check, transcribe and solve"
)]
pub struct Cli {
    /// Colour diagnostics: auto (when stderr is a terminal), always or never.
    #[arg(long, global = true, default_value = "auto", value_parser = ["auto", "always", "never"])]
    pub color: String,
    #[command(subcommand)]
    pub command: Command,
}

/// Every command takes negative numbers as values (`--robust-eps -1` is then refused by
/// its own check, where clap would read `-1` as a flag).
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Parse and check a problem file; print its size or the diagnostics.
    #[command(allow_negative_numbers = true)]
    Check(check::Args),
    /// Transcribe and solve a problem; write solution.json and trajectory.csv.
    #[command(allow_negative_numbers = true)]
    Solve(solve::Args),
    /// The NLP's values and derivatives at a point, as a diffable JSON file.
    #[command(allow_negative_numbers = true)]
    Derivatives(derivatives::Args),
    /// Resample a solution.json on a uniform grid (e.g. 400 Hz playback) as CSV.
    #[command(allow_negative_numbers = true)]
    Resample(resample::Args),
    /// Robot facts and rigid-body values from a URDF.
    #[command(allow_negative_numbers = true)]
    Robot(robot::Args),
    /// What the compiler derived: `--robust` shows each robust block's counterpart.
    #[command(allow_negative_numbers = true)]
    Inspect(inspect::Args),
    /// Check a robust block independently: its radius against the best affine radius
    /// (an exact SOCP) and an upper estimate over any recourse (LPs), at every interval.
    #[command(allow_negative_numbers = true)]
    Suf(suf::Args),
    /// The flagship study's evaluation: G1, G2, G3 per scenario and solver, the SUF of
    /// each solution; report.md, results.json and figures.
    #[command(allow_negative_numbers = true)]
    Reproduce(reproduce::Args),
    /// Replay a solution's motion in 3D: one self-contained HTML page (docs/view.md).
    #[command(allow_negative_numbers = true)]
    View(view::Args),
    /// Run a solution in MuJoCo under the paper's tracking controller, with an optional
    /// push, payload or lower friction; sim.json and plots of plan against simulation.
    #[command(allow_negative_numbers = true)]
    Simulate(simulate::Args),
    /// Re-evaluate a solution's motion in plain f64 rigid-body code (not the NLP's graph
    /// or tapes): contacts, friction, URDF limits, the integrator, eq. 2, targets.
    #[command(allow_negative_numbers = true)]
    Audit(audit::Args),
}

/// The transcription's options on the command line (`brace solve`, `brace inspect`).
#[derive(Debug, Clone, clap::Args)]
pub struct TranscriptionArgs {
    /// Keep every robust gain a decision and every coefficient equation, instead of
    /// solving the gains that coefficient equations select (docs/robust.md).
    #[arg(long)]
    pub no_eliminate: bool,
    /// The smoothing of the robust counterpart's norms, sqrt(norm(c)^2 + eps^2), in the
    /// units of the rows (default 1e-3).
    #[arg(long, value_name = "EPS", value_parser = positive_eps)]
    pub robust_eps: Option<f64>,
}

fn positive_eps(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(x) if x > 0.0 && x.is_finite() => Ok(x),
        _ => Err(format!("expected a positive finite number, found `{text}`")),
    }
}

impl TranscriptionArgs {
    pub fn options(&self) -> crate::transcribe::Options {
        crate::transcribe::Options {
            eliminate_gains: !self.no_eliminate,
            robust_eps: self.robust_eps,
            robust_eps_floor: None,
            first_objective_bound: None,
        }
    }
}

/// Loads `file` with the `--set` overrides and transcribes it, printing warnings; on
/// failure prints the diagnostics and returns the exit code (2: unreadable file, 1: the
/// program is wrong). Shared by the commands that need the NLP.
fn load_and_transcribe(
    file: &std::path::Path,
    set: &[crate::check::Override],
    transcription: &crate::transcribe::Options,
    color: bool,
) -> Result<(crate::Compiled, crate::transcribe::Transcription), u8> {
    let options = crate::Options {
        overrides: set.to_vec(),
        ..Default::default()
    };
    let compiled = match crate::load_file_with(file, &options) {
        Ok(c) => c,
        Err(crate::Error::Io { path, message }) => {
            eprintln!("error: cannot read `{}`: {message}", path.display());
            return Err(USAGE_ERROR);
        }
        Err(crate::Error::Invalid(report)) => {
            eprint!("{}", report.render(color));
            return Err(USER_ERROR);
        }
    };
    eprint!("{}", compiled.render_warnings(color));
    match crate::transcribe::transcribe_with(&compiled.model, transcription) {
        Ok(t) => Ok((compiled, t)),
        Err(d) => {
            eprint!(
                "{}",
                crate::diagnostics::render_all(&compiled.sources, &[*d], color)
            );
            Err(USER_ERROR)
        }
    }
}

/// Whether diagnostics should be coloured.
pub fn use_color(choice: &str) -> bool {
    match choice {
        "always" => true,
        "never" => false,
        _ => std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none(),
    }
}

fn dispatch(cli: Cli) -> u8 {
    let color = use_color(&cli.color);
    match cli.command {
        Command::Check(args) => check::run(&args, color),
        Command::Solve(args) => solve::run(&args, color),
        Command::Derivatives(args) => derivatives::run(&args, color),
        Command::Resample(args) => resample::run(&args),
        Command::Robot(args) => robot::run(&args),
        Command::Inspect(args) => inspect::run(&args, color),
        Command::Suf(args) => suf::run(&args, color),
        Command::Reproduce(args) => reproduce::run(&args),
        Command::View(args) => view::run(&args, color),
        Command::Simulate(args) => simulate::run(&args),
        Command::Audit(args) => audit::run(&args),
    }
}

/// Entry point of the `brace` binary.
pub fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let code = if e.use_stderr() { USAGE_ERROR } else { SUCCESS };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    // A panic is a bug in brace, never the user's fault: say so and exit cleanly.
    match std::panic::catch_unwind(|| dispatch(cli)) {
        Ok(code) => ExitCode::from(code),
        Err(_) => {
            eprintln!(
                "brace: internal error (this is a bug in brace; please report it with the input)"
            );
            ExitCode::from(FAILURE)
        }
    }
}
