//! `brace robot info URDF` and `brace robot eval URDF --state STATE.json`: robot facts and
//! rigid-body values, for checking a robot file against another library.

use std::path::{Path, PathBuf};

use super::{SUCCESS, USAGE_ERROR, USER_ERROR};
use crate::robot::{BaseKind, UrdfSource, robot_eval_json, robot_info_text};

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    pub command: RobotCommand,
}

#[derive(Debug, clap::Subcommand)]
pub enum RobotCommand {
    /// Joints in the order of v with their limits, frames, total mass, nq and nv.
    Info {
        /// The robot file (URDF), or a robot of the standard library (`std.anymal_kinova`).
        urdf: PathBuf,
        /// How the root is attached: `floating_mrp` (6-dof base) or `fixed`.
        #[arg(long, default_value = "floating_mrp", value_parser = ["floating_mrp", "fixed"])]
        base: String,
    },
    /// Evaluate tau, M, h, g, com, frame placements and Jacobians, dtau/dq and dtau/dv at one
    /// state; prints JSON. The state has `q` (base_position, base_quaternion_xyzw, joints by
    /// name), and optionally `v` and `a` (base velocities in the base frame, joints by name),
    /// as the records of `golden_rbd.json`; the base is floating when `q` has base fields.
    Eval {
        /// The robot file (URDF), or a robot of the standard library (`std.anymal_kinova`).
        urdf: PathBuf,
        /// The state as JSON.
        #[arg(long)]
        state: PathBuf,
    },
}

pub fn run(args: &Args) -> u8 {
    match &args.command {
        RobotCommand::Info { urdf, base } => {
            let source = match source(urdf) {
                Ok(source) => source,
                Err(code) => return code,
            };
            let base = if base == "fixed" {
                BaseKind::Fixed
            } else {
                BaseKind::FloatingMrp
            };
            match robot_info_text(&source, base) {
                Ok(text) => {
                    print!("{text}");
                    SUCCESS
                }
                Err(e) => report(&e),
            }
        }
        RobotCommand::Eval { urdf, state } => {
            let source = match source(urdf) {
                Ok(source) => source,
                Err(code) => return code,
            };
            if let Some(code) = missing(state) {
                return code;
            }
            let value = match crate::limits::read_json(state) {
                Ok(v) => v,
                Err(e) => {
                    eprintln!("error: cannot read `{}`: {e}", state.display());
                    return USER_ERROR;
                }
            };
            match robot_eval_json(&source, &value) {
                Ok(out) => match serde_json::to_string_pretty(&out) {
                    Ok(s) => {
                        println!("{s}");
                        SUCCESS
                    }
                    Err(e) => report(&e),
                },
                Err(e) => report(&e),
            }
        }
    }
}

/// The robot named on the command line: a file, else `std.NAME` of the standard library
/// (as in `urdf(std.NAME)` of a problem file). Neither is a usage error (exit 2).
fn source(arg: &Path) -> Result<UrdfSource, u8> {
    if arg.is_file() {
        return Ok(UrdfSource::File(arg.to_path_buf()));
    }
    let text = arg.to_string_lossy();
    let Some(name) = text.strip_prefix("std.") else {
        return Err(missing(arg).unwrap_or(USAGE_ERROR));
    };
    match crate::std_lib::locate(&crate::std_lib::robot_file(name)) {
        Some(crate::std_lib::Located::Embedded(urdf)) => Ok(UrdfSource::Text {
            name: text.into_owned(),
            text: urdf,
        }),
        Some(crate::std_lib::Located::Disk(path)) => Ok(UrdfSource::File(path)),
        None => {
            eprintln!(
                "error: the standard library has no robot `{text}`; it has {}",
                crate::std_lib::robot_names().join(", ")
            );
            Err(USAGE_ERROR)
        }
    }
}

/// A file that does not exist is a usage error (exit 2), as for every command.
fn missing(path: &Path) -> Option<u8> {
    if path.is_file() {
        None
    } else {
        eprintln!("error: no such file `{}`", path.display());
        Some(USAGE_ERROR)
    }
}

fn report(e: &dyn std::fmt::Display) -> u8 {
    eprintln!("error: {e}");
    USER_ERROR
}
