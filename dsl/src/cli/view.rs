//! `brace view SOLUTION.json [--out replay.html]`: the solution's motion replayed in 3D in
//! one self-contained HTML file (docs/view.md). The model and its `--set` values come from
//! the solution's provenance (or `--model`); the robot's frames are computed here with
//! brace's forward kinematics and the page only draws them.

use std::path::{Path, PathBuf};

use serde_json::Value;

use super::{FAILURE, SUCCESS, USAGE_ERROR, USER_ERROR};
use crate::check::Override;
use crate::replay::{Replay, motion};
use crate::robot::UrdfSource;
use crate::solution_file::{Match, check_for_model, series};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// A solution.json written by `brace solve`.
    pub solution: PathBuf,
    /// The page to write (default: replay.html next to the solution).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// The problem file, instead of the one the solution's provenance names (a file that
    /// differs from the recorded one is then a warning, not an error).
    #[arg(long, value_name = "FILE")]
    pub model: Option<PathBuf>,
    /// Override a param, after the `--set` values the solution records.
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<Override>,
    /// Samples per second of the replay (the page interpolates between them).
    #[arg(long, default_value_t = 50.0)]
    pub rate: f64,
    /// The motion's name on the page.
    #[arg(long, default_value = "planned")]
    pub name: String,
}

pub fn run(args: &Args, color: bool) -> u8 {
    match view(args, color) {
        Ok(()) => SUCCESS,
        Err((code, message)) => {
            if !message.is_empty() {
                eprintln!("error: {message}");
            }
            code
        }
    }
}

type Failure = (u8, String);

fn view(args: &Args, color: bool) -> Result<(), Failure> {
    if !(args.rate.is_finite() && args.rate > 0.0) {
        return Err((
            USAGE_ERROR,
            "--rate must be a positive number of samples per second".into(),
        ));
    }
    let shown = args.solution.display();
    let solution = crate::limits::read_json(&args.solution)
        .map_err(|e| (USAGE_ERROR, format!("cannot read `{shown}`: {e}")))?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| args.solution.with_file_name("replay.html"));
    check_out(&out, &args.solution).map_err(|e| (USAGE_ERROR, e))?;
    let (model_file, overrides) = model_and_sets(&solution, args)?;
    let options = crate::Options {
        overrides,
        ..Default::default()
    };
    let compiled = match crate::load_file_with(&model_file, &options) {
        Ok(c) => c,
        Err(crate::Error::Io { path, message }) => {
            let hint = if args.model.is_none() {
                " (the model file the solution's provenance names; give another with --model FILE)"
            } else {
                ""
            };
            return Err((
                USAGE_ERROR,
                format!("cannot read `{}`: {message}{hint}", path.display()),
            ));
        }
        Err(crate::Error::Invalid(report)) => {
            eprint!("{}", report.render(color));
            return Err((USER_ERROR, String::new()));
        }
    };
    let model = &compiled.model;
    if let Some(other) = super::provenance::other_model(&solution, &model_file, model) {
        if args.model.is_none() {
            return Err((
                USAGE_ERROR,
                format!(
                    "{other}; give the model with --model FILE to replay the solution with it anyway"
                ),
            ));
        }
        eprintln!("warning: {other}");
    }
    check_for_model(
        &solution,
        model,
        Match::SameModel {
            series_needed: true,
        },
    )
    .map_err(|e| {
        (
            USAGE_ERROR,
            format!("`{shown}` does not fit `{}`: {e}", model_file.display()),
        )
    })?;
    let roles = crate::replay::roles(model)
        .map_err(|e| (USER_ERROR, format!("cannot replay `{shown}`: {e}")))?;
    let checked_robot = &model.robots[roles.robot.0];
    let robot = checked_robot
        .source
        .load(checked_robot.base)
        .map_err(|e| (USER_ERROR, e.to_string()))?;
    let urdf = match &checked_robot.source {
        UrdfSource::File(path) => crate::limits::read_text(path, crate::limits::Input::Robot)
            .map_err(|e| {
                (
                    USAGE_ERROR,
                    format!("cannot read robot file `{}`: {e}", path.display()),
                )
            })?,
        UrdfSource::Text { text, .. } => text.to_string(),
    };
    let series = series(&solution).map_err(|e| (USAGE_ERROR, format!("`{shown}`: {e}")))?;
    let q_name = &model.states[roles.q.0].name;
    let planned = motion::planned(&args.name, &series, &roles, q_name, &robot, args.rate)
        .map_err(|e| (USAGE_ERROR, format!("`{shown}`: {e}")))?;
    let samples = planned.times.len();
    let replay = Replay {
        title: title(&solution, model, &args.solution),
        checked: model,
        roles: &roles,
        robot: &robot,
        urdf: &urdf,
        motions: vec![planned],
    };
    let (html, meshes) = replay.html().map_err(|e| (USER_ERROR, e))?;
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .map_err(|e| (FAILURE, format!("cannot create `{}`: {e}", dir.display())))?;
    }
    super::solve::write_whole(&out, &html)
        .map_err(|e| (FAILURE, format!("cannot write `{}`: {e}", out.display())))?;
    let cones = roles.contacts.iter().filter(|c| c.cone.is_some()).count();
    eprintln!(
        "wrote {} ({} bytes): motion `{}` of robot `{}` ({} frames), {samples} samples at {} Hz; {} contacts ({cones} with friction cones), {}, {} targets{}",
        out.display(),
        html.len(),
        args.name,
        robot.name,
        robot.frames.len(),
        args.rate,
        roles.contacts.len(),
        roles
            .disturbance
            .as_ref()
            .map_or("no robust disturbance".to_string(), |d| format!(
                "disturbance at `{}`",
                d.frame
            )),
        roles.targets.len(),
        if meshes > 0 {
            format!("; {meshes} mesh shape(s) of the URDF left out")
        } else {
            String::new()
        }
    );
    Ok(())
}

/// The model file and the overrides: the solution's provenance, or `--model`, then
/// `--set` over the recorded values.
fn model_and_sets(solution: &Value, args: &Args) -> Result<(PathBuf, Vec<Override>), Failure> {
    let provenance = &solution["provenance"];
    let model_file = match (&args.model, provenance["model"]["path"].as_str()) {
        (Some(path), _) => path.clone(),
        (None, Some(path)) => PathBuf::from(path),
        (None, None) => {
            return Err((
                USAGE_ERROR,
                format!(
                    "`{}` records no model file (no `provenance.model.path`: written by a brace before provenance?); give it with --model FILE",
                    args.solution.display()
                ),
            ));
        }
    };
    let mut overrides: Vec<Override> = Vec::new();
    if let Some(recorded) = provenance["set"].as_object() {
        for (name, value) in recorded {
            let Some(value) = value.as_str() else {
                return Err((
                    USAGE_ERROR,
                    format!("`provenance.set.{name}` is {value}, not the text of a value"),
                ));
            };
            overrides.push(Override {
                name: name.clone(),
                value: value.to_string(),
            });
        }
    }
    for o in &args.set {
        overrides.retain(|r| r.name != o.name);
        overrides.push(o.clone());
    }
    Ok((model_file, overrides))
}

/// Refuses an output that is a folder or the solution itself.
fn check_out(out: &Path, solution: &Path) -> Result<(), String> {
    if out.is_dir() {
        return Err(format!(
            "--out `{}` is a folder; name the page's file",
            out.display()
        ));
    }
    let same = match (std::fs::canonicalize(out), std::fs::canonicalize(solution)) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    };
    if same {
        return Err(format!("--out `{}` is the solution itself", out.display()));
    }
    Ok(())
}

/// `pick_and_place (objective=G3, scenario=flat): solution.json`.
fn title(solution: &Value, model: &crate::Model, file: &Path) -> String {
    let sets: Vec<String> = model
        .choices
        .iter()
        .map(|c| format!("{}={}", c.param, c.value))
        .collect();
    let status = solution["status"].as_str().unwrap_or("?");
    let name = file.display();
    if sets.is_empty() {
        format!("{} ({status}): {name}", model.name)
    } else {
        format!("{} ({}; {status}): {name}", model.name, sets.join(", "))
    }
}
