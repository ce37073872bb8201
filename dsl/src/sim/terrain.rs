//! The terrain a model stands on: its stationary contacts (crate::roles, rule 7), each a
//! robot frame held at a constant point by an `always` position constraint, whose contact
//! force has a friction cone of constant normal and coefficient (`friction_pyramid_on`,
//! std.contact). That reproduces the ground, the slabs, the ramp and the handstand's
//! ceiling of the flagship without naming them.

use crate::check::ir::Model;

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

/// The stationary contacts of `model`, in the order of its contact forces.
pub fn stationary_contacts(model: &Model) -> Result<Vec<StationaryContact>, String> {
    let roles = crate::roles::roles(model)?;
    let mut out = Vec::new();
    for c in &roles.contacts {
        match (c.point, c.cone) {
            (Some(point), Some(cone)) => out.push(StationaryContact {
                frame: c.frame.clone(),
                point,
                normal: cone.normal,
                mu: cone.mu,
            }),
            (None, _) => {
                return Err(format!(
                    "the contact force on `{}` has no `always: robot.position(q, \"{}\") == POINT` \
                     constraint, so the terrain under it is unknown",
                    c.frame, c.frame
                ));
            }
            (Some(_), None) => {
                return Err(format!(
                    "the contact force on `{}` has no `friction_pyramid_on` constraint with a \
                     constant normal and friction, so its surface is unknown",
                    c.frame
                ));
            }
        }
    }
    if out.is_empty() {
        return Err(
            "the model has no stationary contact (a contact force `J' * lambda` in the dynamics \
             on a frame held by `always: robot.position(q, FRAME) == POINT`), so there is no \
             terrain to simulate on"
                .into(),
        );
    }
    Ok(out)
}
