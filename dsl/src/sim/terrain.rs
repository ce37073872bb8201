//! The terrain a model stands on: its stationary contacts (crate::roles, rule 7), each a
//! robot frame held at a constant point by an `always` position constraint, whose contact
//! force has a friction cone of constant normal and coefficient (`friction_pyramid_on`,
//! std.contact). That reproduces the ground, the slabs, the ramp and the handstand's
//! ceiling of the flagship without naming them.

use serde_json::Value;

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

impl StationaryContact {
    /// The force's component along the surface normal and the length of the rest (N).
    pub fn split(&self, force: &[f64; 3]) -> (f64, f64) {
        let n = self.normal;
        let normal = force[0] * n[0] + force[1] * n[1] + force[2] * n[2];
        let tangential = (0..3)
            .map(|i| (force[i] - normal * n[i]).powi(2))
            .sum::<f64>()
            .sqrt();
        (normal, tangential)
    }

    /// How much of the friction cone a force uses: |f_t| / (mu f_n), 1 at the cone's
    /// surface (MuJoCo's elliptic cone; the plan's pyramid is inscribed in it, so a plan
    /// reaches 1 only at a pyramid's corner). `None` without a pushing normal force.
    pub fn friction_use(&self, force: &[f64; 3]) -> Option<f64> {
        let (normal, tangential) = self.split(force);
        (normal > 1e-6 && self.mu > 0.0).then(|| tangential / (self.mu * normal))
    }
}

/// The planned contact force of each contact (in `contacts`' order) per interval, from the
/// solution's contact-force control.
pub fn planned_contact_forces(
    model: &Model,
    solution: &Value,
) -> Result<Vec<Vec<[f64; 3]>>, String> {
    let roles = crate::roles::roles(model)?;
    let series = crate::solution_file::series(solution)?;
    crate::audit::contact_forces(&roles, &series)
}

/// The most of its cone any contact's force uses over the intervals (`forces` per contact,
/// in `contacts`' order, as [`planned_contact_forces`] gives them).
pub fn friction_use_max(contacts: &[StationaryContact], forces: &[Vec<[f64; 3]>]) -> f64 {
    contacts
        .iter()
        .zip(forces)
        .flat_map(|(c, fs)| fs.iter().filter_map(|f| c.friction_use(f)))
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_force_splits_along_a_tilted_normal_and_uses_its_share_of_the_cone() {
        let angle = 0.3f64;
        let contact = StationaryContact {
            frame: "foot".into(),
            point: [0.0; 3],
            normal: [-angle.sin(), 0.0, angle.cos()],
            mu: 0.5,
        };
        // 40 N along the normal, 6 N along the surface's x tangent and 8 N along y.
        let t = [angle.cos(), 0.0, angle.sin()];
        let n = contact.normal;
        let f = [
            40.0 * n[0] + 6.0 * t[0],
            40.0 * n[1] + 8.0,
            40.0 * n[2] + 6.0 * t[2],
        ];
        let (normal, tangential) = contact.split(&f);
        assert!((normal - 40.0).abs() < 1e-12 && (tangential - 10.0).abs() < 1e-12);
        assert!((contact.friction_use(&f).unwrap() - 10.0 / 20.0).abs() < 1e-12);
        // A force pulling away from the surface uses no cone.
        assert_eq!(contact.friction_use(&f.map(|x| -x)), None);
    }
}
