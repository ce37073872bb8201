//! The terrain a model stands on, read from its constraints: each stationary contact is
//! an `always: robot.position(q, FRAME) == POINT` constraint, and its surface's normal and
//! friction are the constant arguments of the `friction_pyramid_on(lambda[3k..3k+3],
//! NORMAL, MU)` constraint (std.contact) on the contact's force. That reproduces the
//! ground, the slabs, the ramp and the handstand's ceiling of the flagship without naming
//! them.

use crate::check::ir::{ConstraintKind, Expr, ExprKind, Model, RelOp, RobotFn, Timing};

/// One stationary point contact of the plan.
#[derive(Debug, Clone, PartialEq)]
pub struct StationaryContact {
    /// The robot frame that stays at `point` (a foot).
    pub frame: String,
    /// World position of the contact.
    pub point: [f64; 3],
    /// Unit normal of the surface, pointing away from it (into the robot's side).
    pub normal: [f64; 3],
    /// Friction coefficient of the surface.
    pub mu: f64,
}

/// The std.contact function whose arguments give a contact's surface.
const FRICTION_FN: &str = "friction_pyramid_on";

/// The stationary contacts of `model`, in the order of its position constraints; the k-th
/// is paired with the friction constraint on the k-th force (rows 3k..3k+3 of the force
/// vector), the order the flagship stacks its contact Jacobians in.
pub fn stationary_contacts(model: &Model) -> Result<Vec<StationaryContact>, String> {
    let mut points: Vec<(String, [f64; 3])> = Vec::new();
    let mut surfaces: Vec<(usize, [f64; 3], f64)> = Vec::new();
    for constraint in &model.constraints {
        let ConstraintKind::Compare { lhs, op, rhs } = &constraint.kind else {
            continue;
        };
        if constraint.timing == Timing::Always && *op == RelOp::Eq {
            if let (Some(frame), Some(point)) = (position_frame(lhs), vec3(rhs)) {
                points.push((frame, point));
            }
        }
        if *op == RelOp::Le {
            if let Some(surface) = friction_surface(model, lhs) {
                surfaces.push(surface);
            }
        }
    }
    if points.is_empty() {
        return Err(
            "the model has no stationary contact (an `always: robot.position(q, FRAME) == \
             POINT` constraint), so there is no terrain to simulate on"
                .into(),
        );
    }
    surfaces.sort_by_key(|s| s.0);
    if surfaces.len() != points.len() {
        return Err(format!(
            "the model has {} stationary contacts but {} `{FRICTION_FN}` constraints with a \
             constant normal and friction: each contact's surface is read from one",
            points.len(),
            surfaces.len()
        ));
    }
    Ok(points
        .into_iter()
        .zip(surfaces)
        .map(|((frame, point), (_, normal, mu))| StationaryContact {
            frame,
            point,
            normal,
            mu,
        })
        .collect())
}

/// `robot.position(q, FRAME)` of a state: the frame's name.
fn position_frame(e: &Expr) -> Option<String> {
    match &e.kind {
        ExprKind::Robot {
            func: RobotFn::Position,
            frame: Some(frame),
            ..
        } => Some(frame.clone()),
        _ => None,
    }
}

fn vec3(e: &Expr) -> Option<[f64; 3]> {
    let value = e.as_const()?;
    (value.data.len() == 3).then(|| [value.data[0], value.data[1], value.data[2]])
}

/// `friction_pyramid_on(x[a..a+3], NORMAL, MU)`: `(a, unit normal, mu)`.
fn friction_surface(model: &Model, e: &Expr) -> Option<(usize, [f64; 3], f64)> {
    let ExprKind::Call(id, args) = &e.kind else {
        return None;
    };
    if model.functions.get(id.0)?.name != FRICTION_FN || args.len() != 3 {
        return None;
    }
    let ExprKind::Slice { rows, .. } = &args[0].kind else {
        return None;
    };
    let n = vec3(&args[1])?;
    let mu = *args[2].as_const()?.data.first()?;
    let norm = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
    (norm > 0.0).then(|| (rows.0, n.map(|x| x / norm), mu))
}
