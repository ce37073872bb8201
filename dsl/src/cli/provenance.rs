//! Where a solution came from and what its entries are (docs/solve.md, "Provenance and
//! layout"): `schema_version`, `provenance` (the model file and its content hash, the
//! `--set` values, the robot files and hashes, the solver and its options) and `layout`
//! (per robot, the names of q, v and tau in brace's order, which is not the URDF's), and
//! the base orientation of each state that is a floating robot's q as a quaternion.
//! Commands that read a solution with a model warn when it came from another model file.

use std::path::{Path, PathBuf};

use serde_json::{Map, Value, json};

use crate::check::Override;
use crate::check::ir::Model;
use crate::robot::spatial::Vec3;
use crate::robot::{BaseKind, UrdfSource, quaternion_from_mrp};
use crate::transcribe::readout::Series;

/// The version of solution.json's layout; raised when an entry changes meaning.
pub const SCHEMA_VERSION: u64 = 1;

/// FNV-1a, 64 bits, as `fnv1a64:` and 16 hex digits: tells files apart (not a
/// cryptographic hash).
pub fn content_hash(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("fnv1a64:{h:016x}")
}

fn file_hash(path: &Path) -> Value {
    crate::limits::read(path, crate::limits::Input::Source)
        .or_else(|_| crate::limits::read(path, crate::limits::Input::Robot))
        .map_or(Value::Null, |bytes| json!(content_hash(&bytes)))
}

/// The entries `brace solve` adds to solution.json beside the solution itself.
pub fn describe(
    model_file: &Path,
    set: &[Override],
    model: &Model,
    solver: &str,
    options: &[(String, String)],
    warm_start: bool,
    states: &[Series],
) -> Map<String, Value> {
    let sets: Map<String, Value> = set
        .iter()
        .map(|o| (o.name.clone(), json!(o.value)))
        .collect();
    let robots: Vec<Value> = model
        .robots
        .iter()
        .map(|r| {
            let (source, hash) = match &r.source {
                UrdfSource::File(path) => (path.display().to_string(), file_hash(path)),
                UrdfSource::Text { name, text } => {
                    (name.clone(), json!(content_hash(text.as_bytes())))
                }
            };
            json!({"name": r.name, "source": source, "hash": hash, "base": base_name(r.base)})
        })
        .collect();
    let options: Vec<Value> = options.iter().map(|(k, v)| json!([k, v])).collect();
    let mut layout = Map::new();
    for r in &model.robots {
        let names =
            |member| crate::check::robots::entry_names(member, &r.summary).unwrap_or_default();
        let (q, v, tau) = (names("nq"), names("nv"), names("nu"));
        layout.insert(
            r.name.clone(),
            json!({
                "q": q,
                "v": v,
                "tau": tau,
                "frames": {
                    "base_position": "world",
                    "base_mrp": "modified Rodrigues parameters of the base's rotation to the world",
                    "base_linear_velocity": "world axes",
                    "base_angular_velocity": "base axes",
                },
            }),
        );
    }
    let mut out = Map::new();
    out.insert("schema_version".into(), json!(SCHEMA_VERSION));
    out.insert(
        "provenance".into(),
        json!({
            "model": {"path": model_file.display().to_string(), "hash": file_hash(model_file)},
            "set": sets,
            "robots": robots,
            "solver": {"name": solver, "options": options, "warm_start": warm_start},
        }),
    );
    // The contact forces (crate::roles): which rows of which control push on which frame.
    let robots = 0..model.robots.len();
    let contacts: Vec<Value> = robots
        .flat_map(|r| crate::roles::contacts(model, crate::check::ir::RobotId(r)))
        .collect::<Vec<_>>()
        .iter()
        .map(|c| {
            json!({
                "frame": c.frame,
                "control": c.control,
                "rows": [c.row, c.row + 1, c.row + 2],
                "names": c.entry_names(),
                "axes": "world",
            })
        })
        .collect();
    out.insert(
        "layout".into(),
        json!({"robots": layout, "contact_forces": contacts}),
    );
    out.insert(
        "base_quaternion_xyzw".into(),
        Value::Object(base_quaternions(model, states)),
    );
    out
}

/// Per state that is a floating robot's q (a vector of its nq entries), the base
/// orientation at each mesh point as a unit quaternion (x, y, z, w) from entries 3..6, the
/// MRP: what tools without MRPs read.
fn base_quaternions(model: &Model, states: &[Series]) -> Map<String, Value> {
    let mut out = Map::new();
    for r in model
        .robots
        .iter()
        .filter(|r| r.base == BaseKind::FloatingMrp)
    {
        for s in states.iter().filter(|s| s.len == r.summary.nq) {
            let values: Vec<[f64; 4]> = s
                .values
                .iter()
                .map(|q| quaternion_from_mrp(&Vec3([q[3], q[4], q[5]])))
                .collect();
            out.insert(s.name.clone(), json!({"robot": r.name, "values": values}));
        }
    }
    out
}

fn base_name(base: BaseKind) -> &'static str {
    match base {
        BaseKind::Fixed => "fixed",
        BaseKind::FloatingMrp => "floating_mrp",
    }
}

/// A warning when `solution` records another model file or problem than `model_file`'s
/// `model` (files of brace before provenance record none: no warning).
pub fn other_model(solution: &Value, model_file: &Path, model: &Model) -> Option<String> {
    if let Some(problem) = solution["problem"].as_str()
        && problem != model.name
    {
        return Some(format!(
            "the solution is of problem `{problem}`, not `{}`",
            model.name
        ));
    }
    let recorded = &solution["provenance"]["model"];
    let hash = recorded["hash"].as_str()?;
    let now = file_hash(model_file);
    (now.as_str() != Some(hash)).then(|| {
        format!(
            "the solution came from another version of the model (`{}`, {hash}; this file is {})",
            recorded["path"].as_str().unwrap_or("?"),
            now.as_str().unwrap_or("unreadable")
        )
    })
}

/// The model file and `--set` values a solution records.
fn recorded_case(
    solution: &Value,
    model: Option<&Path>,
) -> Result<(PathBuf, Vec<(String, String)>), String> {
    let recorded = solution["provenance"]["model"]["path"].as_str();
    let path = match (model, recorded) {
        (Some(p), _) => p.to_path_buf(),
        (None, Some(p)) => PathBuf::from(p),
        (None, None) => return Err("the solution records no model file (give --model FILE)".into()),
    };
    let sets = solution["provenance"]["set"]
        .as_object()
        .map(|m| {
            m.iter()
                .map(|(k, v)| {
                    (
                        k.clone(),
                        v.as_str().map_or_else(|| v.to_string(), str::to_string),
                    )
                })
                .collect()
        })
        .unwrap_or_default();
    Ok((path, sets))
}

/// The model a solution came from: its file, the `--set` values and the compiled case.
pub struct SolvedModel {
    pub file: PathBuf,
    pub sets: Vec<(String, String)>,
    pub compiled: crate::Compiled,
}

/// The model that solved `solution` (read from `solution_path`): `model` if given, else
/// the file its provenance records, compiled with its `--set` values, and checked to fit
/// the solution (its series included). `verb` names the command in the hints (`simulate`).
/// Errors carry their exit code.
pub fn model_of(
    solution: &Value,
    solution_path: &Path,
    model: Option<&Path>,
    verb: &str,
) -> Result<SolvedModel, (u8, String)> {
    use super::{USAGE_ERROR, USER_ERROR};
    let usage = |m: String| (USAGE_ERROR, m);
    let (model_file, sets) = recorded_case(solution, model).map_err(usage)?;
    let mut options = crate::Options::default();
    for (name, value) in &sets {
        options = options.set(name, value);
    }
    if model.is_none() && !model_file.exists() {
        return Err(usage(format!(
            "the model file the solution records, `{}`, does not exist from here (a relative \
             path is as `brace solve` was given it); give it with --model FILE",
            model_file.display()
        )));
    }
    let compiled = crate::load_file_with(&model_file, &options).map_err(|e| {
        (
            USER_ERROR,
            format!("cannot compile `{}`: {e}", model_file.display()),
        )
    })?;
    if let Some(mismatch) = other_model(solution, &model_file, &compiled.model) {
        return Err(usage(format!(
            "{mismatch}; {verb} it with the model it was solved from"
        )));
    }
    let how = crate::solution_file::Match::SameModel {
        series_needed: true,
    };
    crate::solution_file::check_for_model(solution, &compiled.model, how).map_err(|e| {
        usage(format!(
            "`{}` does not fit `{}`: {e}",
            solution_path.display(),
            model_file.display()
        ))
    })?;
    Ok(SolvedModel {
        file: model_file,
        sets,
        compiled,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_hash_tells_contents_apart() {
        assert_eq!(content_hash(b""), "fnv1a64:cbf29ce484222325");
        assert_ne!(content_hash(b"mesh 10"), content_hash(b"mesh 11"));
    }
}
