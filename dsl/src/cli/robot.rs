//! `brace robot info URDF` and `brace robot eval URDF --state STATE.json`: robot facts and
//! rigid-body values, for checking a robot file against another library.

use std::path::{Path, PathBuf};

use super::{SUCCESS, USAGE_ERROR, USER_ERROR};
use crate::robot::{BaseKind, robot_eval_json, robot_info_text};

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    pub command: RobotCommand,
}

#[derive(Debug, clap::Subcommand)]
pub enum RobotCommand {
    /// Joints in the order of v with their limits, frames, total mass, nq and nv.
    Info {
        /// The robot file (URDF).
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
        /// The robot file (URDF).
        urdf: PathBuf,
        /// The state as JSON.
        #[arg(long)]
        state: PathBuf,
    },
}

pub fn run(args: &Args) -> u8 {
    match &args.command {
        RobotCommand::Info { urdf, base } => {
            if let Some(code) = missing(urdf) {
                return code;
            }
            let base = if base == "fixed" {
                BaseKind::Fixed
            } else {
                BaseKind::FloatingMrp
            };
            match robot_info_text(urdf, base) {
                Ok(text) => {
                    print!("{text}");
                    SUCCESS
                }
                Err(e) => report(&e),
            }
        }
        RobotCommand::Eval { urdf, state } => {
            if let Some(code) = missing(urdf).or_else(|| missing(state)) {
                return code;
            }
            let value = match crate::limits::read_json(state) {
                Ok(v) => v,
                Err(e) => {
                    eprintln!("error: cannot read `{}`: {e}", state.display());
                    return USER_ERROR;
                }
            };
            match robot_eval_json(urdf, &value) {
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
