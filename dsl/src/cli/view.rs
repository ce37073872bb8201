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
    /// The motion's name on the page (default: `planned`, or with --compare its model's
    /// choices, as the others are named).
    #[arg(long)]
    pub name: Option<String>,
    /// Another solution of the same robot to replay beside it (e.g. G1 beside G3), from
    /// its own provenance; named by its model's choices. May be given several times.
    #[arg(long, value_name = "SOLUTION")]
    pub compare: Vec<PathBuf>,
}

pub fn run(args: &Args, color: bool) -> u8 {
    run_with(args, color, Vec::new())
}

/// [`run`] with more motions after the solution's (and `--compare`'s): the hook of
/// `brace simulate --view`, whose simulated run is drawn beside the plan. Each motion
/// has the robot's frames ([`motion::from_configurations`]) and, if any, forces per
/// contact of the first solution's model.
pub fn run_with(args: &Args, color: bool, extra: Vec<motion::Motion>) -> u8 {
    match view(args, color, extra) {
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

/// A solution with its model case, the roles of its decisions and its robot.
struct Loaded {
    solution: Value,
    compiled: crate::Compiled,
    roles: crate::replay::Roles,
    robot: crate::robot::Model,
    urdf: String,
}

fn view(args: &Args, color: bool, extra: Vec<motion::Motion>) -> Result<(), Failure> {
    if !(args.rate.is_finite() && args.rate > 0.0) {
        return Err((
            USAGE_ERROR,
            "--rate must be a positive number of samples per second".into(),
        ));
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| args.solution.with_file_name("replay.html"));
    check_out(&out, &args.solution).map_err(|e| (USAGE_ERROR, e))?;
    for other in &args.compare {
        check_out(&out, other).map_err(|e| (USAGE_ERROR, e))?;
    }
    let first = load(&args.solution, args.model.as_deref(), &args.set, color)?;
    let name = match (&args.name, args.compare.is_empty()) {
        (Some(name), _) => name.clone(),
        (None, true) => "planned".to_string(),
        (None, false) => {
            choices(&first.compiled.model).unwrap_or_else(|| args.solution.display().to_string())
        }
    };
    let mut motions = vec![motion_of(&first, &args.solution, &name, args.rate)?];
    for path in &args.compare {
        let other = load(path, None, &[], color)?;
        let frames =
            |r: &crate::robot::Model| r.frames.iter().map(|f| f.name.clone()).collect::<Vec<_>>();
        if frames(&other.robot) != frames(&first.robot) {
            return Err((
                USAGE_ERROR,
                format!(
                    "`{}` moves robot `{}`, whose frames are not those of `{}` in `{}`; one page replays one robot",
                    path.display(),
                    other.robot.name,
                    first.robot.name,
                    args.solution.display()
                ),
            ));
        }
        let mut name = choices(&other.compiled.model).unwrap_or_else(|| path.display().to_string());
        while motions.iter().any(|m| m.name == name) {
            name.push('\'');
        }
        let mut m = motion_of(&other, path, &name, args.rate)?;
        let contacts = |l: &Loaded| {
            l.roles
                .contacts
                .iter()
                .map(|c| c.frame.clone())
                .collect::<Vec<_>>()
        };
        if contacts(&other) != contacts(&first) {
            eprintln!(
                "warning: `{}` has other contacts than `{}`; its forces are not drawn",
                path.display(),
                args.solution.display()
            );
            m.forces = None;
        }
        motions.push(m);
    }
    for m in extra {
        let width = 7 * first.robot.frames.len();
        if m.poses.iter().any(|p| p.len() != width) {
            return Err((
                FAILURE,
                format!(
                    "motion `{}` does not have robot `{}`'s frames",
                    m.name, first.robot.name
                ),
            ));
        }
        if motions.iter().any(|other| other.name == m.name) {
            return Err((FAILURE, format!("two motions are named `{}`", m.name)));
        }
        motions.push(m);
    }
    let samples = motions[0].times.len();
    let (roles, robot, model) = (&first.roles, &first.robot, &first.compiled.model);
    let replay = Replay {
        title: title(&first.solution, model, &args.solution),
        checked: model,
        roles,
        robot,
        urdf: &first.urdf,
        motions,
    };
    let (html, meshes) = replay.html().map_err(|e| (USER_ERROR, e))?;
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .map_err(|e| (FAILURE, format!("cannot create `{}`: {e}", dir.display())))?;
    }
    super::out_dir::write_whole(&out, &html)
        .map_err(|e| (FAILURE, format!("cannot write `{}`: {e}", out.display())))?;
    let cones = roles.contacts.iter().filter(|c| c.cone.is_some()).count();
    let names: Vec<String> = replay
        .motions
        .iter()
        .map(|m| format!("`{}`", m.name))
        .collect();
    eprintln!(
        "wrote {} ({} bytes): motion {} of robot `{}` ({} frames), {samples} samples at {} Hz; {} contacts ({cones} with friction cones), {}, {} targets{}",
        out.display(),
        html.len(),
        names.join(", "),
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

/// Reads `path`, loads its model (from the provenance, or `model`) with the recorded and
/// the given `set` values, and checks that the one fits the other.
fn load(
    path: &Path,
    model_arg: Option<&Path>,
    set: &[Override],
    color: bool,
) -> Result<Loaded, Failure> {
    let shown = path.display();
    let solution = crate::limits::read_json(path)
        .map_err(|e| (USAGE_ERROR, format!("cannot read `{shown}`: {e}")))?;
    if !solution.is_object() {
        return Err((
            USAGE_ERROR,
            format!("`{shown}` is not a JSON object, so not a solution.json"),
        ));
    }
    let (model_file, overrides) = model_and_sets(&solution, path, model_arg, set)?;
    let options = crate::Options {
        overrides,
        ..Default::default()
    };
    let compiled = match crate::load_file_with(&model_file, &options) {
        Ok(c) => c,
        Err(crate::Error::Io {
            path: file,
            message,
        }) => {
            let hint = if model_arg.is_none() {
                format!(" (the model file that `{shown}` records; give another with --model FILE)")
            } else {
                String::new()
            };
            return Err((
                USAGE_ERROR,
                format!("cannot read `{}`: {message}{hint}", file.display()),
            ));
        }
        Err(crate::Error::Invalid(report)) => {
            eprint!("{}", report.render(color));
            return Err((USER_ERROR, String::new()));
        }
    };
    let model = &compiled.model;
    if let Some(other) = super::provenance::other_model(&solution, &model_file, model) {
        if model_arg.is_none() {
            return Err((
                USAGE_ERROR,
                format!(
                    "`{shown}`: {other}; give the model with --model FILE to replay the solution with it anyway"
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
        UrdfSource::File(file) => crate::limits::read_text(file, crate::limits::Input::Robot)
            .map_err(|e| {
                (
                    USAGE_ERROR,
                    format!("cannot read robot file `{}`: {e}", file.display()),
                )
            })?,
        UrdfSource::Text { text, .. } => text.to_string(),
    };
    Ok(Loaded {
        solution,
        compiled,
        roles,
        robot,
        urdf,
    })
}

/// The planned motion of a loaded solution.
fn motion_of(l: &Loaded, path: &Path, name: &str, rate: f64) -> Result<motion::Motion, Failure> {
    let shown = path.display();
    let series = series(&l.solution).map_err(|e| (USAGE_ERROR, format!("`{shown}`: {e}")))?;
    let q_name = &l.compiled.model.states[l.roles.q.0].name;
    motion::planned(name, &series, &l.roles, q_name, &l.robot, rate)
        .map_err(|e| (USAGE_ERROR, format!("`{shown}`: {e}")))
}

/// `scenario=flat, objective=G1`, or `None` for a model without choices.
fn choices(model: &crate::Model) -> Option<String> {
    let sets: Vec<String> = model
        .choices
        .iter()
        .map(|c| format!("{}={}", c.param, c.value))
        .collect();
    (!sets.is_empty()).then(|| sets.join(", "))
}

/// The model file and the overrides: the solution's provenance, or `--model`, then
/// `--set` over the recorded values.
fn model_and_sets(
    solution: &Value,
    file: &Path,
    model: Option<&Path>,
    set: &[Override],
) -> Result<(PathBuf, Vec<Override>), Failure> {
    let provenance = &solution["provenance"];
    let model_file = match (model, provenance["model"]["path"].as_str()) {
        (Some(path), _) => path.to_path_buf(),
        (None, Some(path)) => PathBuf::from(path),
        (None, None) => {
            return Err((
                USAGE_ERROR,
                format!(
                    "`{}` records no model file (no `provenance.model.path`: written by a brace before provenance?); give it with --model FILE",
                    file.display()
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
    for o in set {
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
    let status = solution["status"].as_str().unwrap_or("?");
    let name = file.display();
    match choices(model) {
        None => format!("{} ({status}): {name}", model.name),
        Some(sets) => format!("{} ({sets}; {status}): {name}", model.name),
    }
}
