//! What `brace robot info` and `brace robot eval` print: a text summary of a model, and
//! rigid-body values at one state as JSON in the layout of `golden_rbd.json`.
//!
//! A state is `{"q": {...}, "v": {...}, "a": {...}}` as the records of `golden_rbd.json`:
//! `q.base_position` (3), `q.base_quaternion_xyzw` (4, unit, world_R_base),
//! `q.joints` (name -> angle); `v.base_linear_local`, `v.base_angular_local` (base
//! axes), `v.joints` (name -> rate); `a` likewise. The base fields are present exactly
//! for a floating base. `v` and `a` may be left out (zero). An optional `"frames"` list
//! chooses the frames reported (default: every frame).

use std::fmt::Write;

use serde_json::{Value, json};

use super::BaseKind;
use super::derivatives::rnea_derivatives;
use super::dynamics::{center_of_mass, generalized_gravity, mass_matrix, nonlinear_effects, rnea};
use super::error::RobotError;
use super::floating::rotation_from_quaternion;
use super::kinematics::{
    Configuration, Workspace, forward_kinematics, frame_jacobian_lwa, frame_placement,
};
use super::load::UrdfSource;
use super::model::{JointKind, Model};
use super::spatial::{Transform, Vec3};

/// One state in body-velocity coordinates (see the module doc for the JSON form).
#[derive(Debug, Clone, PartialEq)]
pub struct State {
    pub config: Configuration<f64>,
    /// dim nv: base linear and angular velocity in base axes, then joint rates.
    pub v: Vec<f64>,
    /// dim nv: dv/dt in the same coordinates.
    pub a: Vec<f64>,
}

fn numbers(value: &Value, what: &str, len: usize) -> Result<Vec<f64>, RobotError> {
    let bad = || RobotError::new(format!("state: `{what}` must be a list of {len} numbers"));
    let list = value.as_array().ok_or_else(bad)?;
    if list.len() != len {
        return Err(bad());
    }
    list.iter().map(|x| x.as_f64().ok_or_else(bad)).collect()
}

impl State {
    /// Reads a state for `model`; every joint must be given by name, and no others.
    pub fn from_json(model: &Model, state: &Value) -> Result<State, RobotError> {
        let floating = model.base_dofs() == 6;
        let q = state
            .get("q")
            .ok_or_else(|| RobotError::new("state: missing `q`"))?;
        let base = if floating {
            let p = numbers(
                q.get("base_position").unwrap_or(&Value::Null),
                "q.base_position",
                3,
            )?;
            let quat = numbers(
                q.get("base_quaternion_xyzw").unwrap_or(&Value::Null),
                "q.base_quaternion_xyzw",
                4,
            )?;
            let norm = quat.iter().map(|c| c * c).sum::<f64>().sqrt();
            if (norm - 1.0).abs() > 1e-6 {
                return Err(RobotError::new(format!(
                    "state: `q.base_quaternion_xyzw` must be a unit quaternion (its norm is {norm})"
                )));
            }
            let unit = [
                quat[0] / norm,
                quat[1] / norm,
                quat[2] / norm,
                quat[3] / norm,
            ];
            Transform {
                rotation: rotation_from_quaternion(unit),
                translation: Vec3([p[0], p[1], p[2]]),
            }
        } else {
            for key in ["base_position", "base_quaternion_xyzw"] {
                if q.get(key).is_some() {
                    return Err(RobotError::new(format!(
                        "state: `q.{key}` given, but the robot's base is fixed"
                    )));
                }
            }
            Transform::identity()
        };
        let joints = joint_values(model, q, "q")?;
        let velocity = |key: &str| -> Result<Vec<f64>, RobotError> {
            let Some(rec) = state.get(key) else {
                return Ok(vec![0.0; model.nv()]);
            };
            let mut out = Vec::with_capacity(model.nv());
            if floating {
                let lin = numbers(
                    rec.get("base_linear_local").unwrap_or(&Value::Null),
                    &format!("{key}.base_linear_local"),
                    3,
                )?;
                let ang = numbers(
                    rec.get("base_angular_local").unwrap_or(&Value::Null),
                    &format!("{key}.base_angular_local"),
                    3,
                )?;
                out.extend(lin);
                out.extend(ang);
            }
            out.extend(joint_values(model, rec, key)?);
            Ok(out)
        };
        Ok(State {
            config: Configuration { base, joints },
            v: velocity("v")?,
            a: velocity("a")?,
        })
    }
}

/// `record.joints` as a vector in model order.
fn joint_values(model: &Model, record: &Value, key: &str) -> Result<Vec<f64>, RobotError> {
    let map = record
        .get("joints")
        .and_then(Value::as_object)
        .ok_or_else(|| {
            RobotError::new(format!(
                "state: `{key}.joints` must be an object name -> number"
            ))
        })?;
    let names = model.joint_names();
    if let Some(unknown) = map.keys().find(|k| !names.contains(&k.as_str())) {
        return Err(RobotError::new(format!(
            "state: `{key}.joints` names `{unknown}`, which is not a joint of the robot"
        )));
    }
    names
        .iter()
        .map(|n| {
            map.get(*n)
                .ok_or_else(|| RobotError::new(format!("state: `{key}.joints` lacks joint `{n}`")))?
                .as_f64()
                .ok_or_else(|| {
                    RobotError::new(format!("state: `{key}.joints.{n}` must be a number"))
                })
        })
        .collect()
}

fn finite(what: &str, xs: &[f64]) -> Result<(), RobotError> {
    if xs.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(RobotError::new(format!(
            "evaluation of `{what}` gave NaN or infinity"
        )))
    }
}

fn rows(what: &str, m: &[Vec<f64>]) -> Result<Value, RobotError> {
    for r in m {
        finite(what, r)?;
    }
    Ok(json!(m))
}

/// Rigid-body values of `model` at `state` with the keys of golden_rbd.json's `outputs`
/// plus `v_names`. `frames`: names to report (`None`: every frame).
pub fn robot_eval(
    model: &Model,
    state: &State,
    frames: Option<&[String]>,
) -> Result<Value, RobotError> {
    let c = &state.config;
    let tau = rnea(model, c, &state.v, &state.a);
    finite("tau", &tau)?;
    let h = nonlinear_effects(model, c, &state.v);
    finite("h", &h)?;
    let g = generalized_gravity(model, c);
    finite("g", &g)?;
    let com = center_of_mass(model, c).0;
    finite("com", &com)?;
    let (dtau_dq, dtau_dv) = rnea_derivatives(model, c, &state.v, &state.a);

    let mut ws = Workspace::new(model);
    forward_kinematics(model, &mut ws, c);
    let mut frame_values = serde_json::Map::new();
    let all: Vec<String>;
    let names = match frames {
        Some(names) => names,
        None => {
            all = model.frames.iter().map(|f| f.name.clone()).collect();
            &all
        }
    };
    for name in names {
        let index = model
            .frame_index(name)
            .ok_or_else(|| RobotError::new(format!("unknown frame `{name}`")))?;
        let placement = frame_placement(model, &ws, index);
        let jac = frame_jacobian_lwa(model, &ws, index);
        frame_values.insert(
            name.clone(),
            json!({
                "position": placement.translation.0,
                "rotation": placement.rotation.0,
                "jacobian_lwa": rows("jacobian_lwa", &jac)?,
            }),
        );
    }
    Ok(json!({
        "v_names": model.v_names(),
        "tau": tau,
        "M": rows("M", &mass_matrix(model, c))?,
        "h": h,
        "g": g,
        "com": com,
        "dtau_dq": rows("dtau_dq", &dtau_dq)?,
        "dtau_dv": rows("dtau_dv", &dtau_dv)?,
        "frames": frame_values,
    }))
}

/// `brace robot eval`: loads the URDF of `source` (floating base when the state gives
/// base fields, else fixed) and evaluates it at `state`.
pub fn robot_eval_json(source: &UrdfSource, state: &Value) -> Result<Value, RobotError> {
    let q = state
        .get("q")
        .ok_or_else(|| RobotError::new("state: missing `q`"))?;
    let base = if q.get("base_quaternion_xyzw").is_some() || q.get("base_position").is_some() {
        BaseKind::FloatingMrp
    } else {
        BaseKind::Fixed
    };
    let model = source.load(base)?;
    let parsed = State::from_json(&model, state)?;
    let frames: Option<Vec<String>> = match state.get("frames") {
        None => None,
        Some(list) => Some(
            list.as_array()
                .and_then(|l| l.iter().map(|x| x.as_str().map(str::to_string)).collect())
                .ok_or_else(|| RobotError::new("state: `frames` must be a list of frame names"))?,
        ),
    };
    robot_eval(&model, &parsed, frames.as_deref())
}

/// The SRDF beside a robot (the same name, `.srdf`), where it is and its postures.
fn srdf_postures(
    model: &Model,
    source: &UrdfSource,
) -> Option<(String, Result<Vec<super::srdf::NamedPosture>, RobotError>)> {
    match source {
        UrdfSource::File(path) => {
            let srdf = path.with_extension("srdf");
            srdf.is_file().then(|| {
                (
                    srdf.display().to_string(),
                    model.postures_from_srdf_file(&srdf),
                )
            })
        }
        UrdfSource::Text { name, .. } => {
            let bare = name.strip_prefix("std.")?;
            let rel = crate::std_lib::robot_file(bare).replace(".urdf", ".srdf");
            let text = crate::std_lib::text(&rel)?;
            let where_ = format!("{name}'s SRDF");
            let postures = super::srdf::named_postures(model, &text, &where_);
            Some((where_, postures))
        }
    }
}

/// `brace robot info`: sizes, joints in v order with limits, frames and total mass, and
/// the named postures of an SRDF file next to the URDF (same name, `.srdf`) if there is one.
pub fn robot_info_text(source: &UrdfSource, base: BaseKind) -> Result<String, RobotError> {
    let model = source.load(base)?;
    let mut out = String::new();
    let base_name = match base {
        BaseKind::Fixed => "fixed",
        BaseKind::FloatingMrp => {
            "floating_mrp (q: position, MRP, joints; v: world linear, base angular, joint rates)"
        }
    };
    let _ = writeln!(out, "robot `{}` from {source}", model.name);
    let _ = writeln!(out, "base: {base_name}");
    let _ = writeln!(
        out,
        "nq = {}, nv = {}, nu = {}",
        model.nq(),
        model.nv(),
        model.nu()
    );
    let _ = writeln!(out, "total mass: {} kg", model.total_mass());
    let _ = writeln!(out, "bodies (fixed links merged): {}", model.bodies.len());
    let _ = writeln!(
        out,
        "\njoints in v order (after the 6 base velocities when floating):"
    );
    let _ = writeln!(
        out,
        "  {:>3}  {:<22} {:<10} {:<16} {:>15} {:>15} {:>15} {:>8}",
        "v", "joint", "type", "axis", "lower", "upper", "velocity", "effort"
    );
    for body in &model.bodies[1..] {
        let (kind, axis) = match body.joint {
            Some(JointKind::Revolute { axis }) => ("revolute", axis),
            Some(JointKind::Prismatic { axis }) => ("prismatic", axis),
            None => continue,
        };
        let l = body.limits.expect("moving joints have limits");
        let _ = writeln!(
            out,
            "  {:>3}  {:<22} {:<10} {:<16} {:>15} {:>15} {:>15} {:>8}",
            body.v_start,
            body.joint_name,
            kind,
            format!("({}, {}, {})", axis[0], axis[1], axis[2]),
            l.lower,
            l.upper,
            l.velocity,
            l.effort
        );
    }
    if let Some((where_, postures)) = srdf_postures(&model, source) {
        let names = match postures {
            Ok(postures) => postures
                .iter()
                .map(|p| p.name.clone())
                .collect::<Vec<_>>()
                .join(", "),
            Err(e) => format!("(unreadable: {e})"),
        };
        let _ = writeln!(out, "\nnamed postures ({where_}): {names}");
    }
    let _ = writeln!(
        out,
        "\nframes ({}), each on the body of a moving link:",
        model.frames.len()
    );
    for f in &model.frames {
        let body = &model.bodies[f.body];
        let _ = writeln!(out, "  {:<34} on {}", f.name, body.link);
    }
    Ok(out)
}
