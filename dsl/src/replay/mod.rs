//! Replays of robot motions in the browser (`brace view`, docs/view.md): what a model's
//! decisions mean ([`crate::roles`]), the robot's shapes ([`shapes`]), its frames along a
//! motion from brace's own forward kinematics ([`motion`]), and the self-contained page
//! that draws them ([`page`]). The page computes nothing; a second motion (a simulated
//! run beside the plan) is one more entry of [`Replay::motions`].

pub mod motion;
pub mod page;
pub mod shapes;

use serde_json::{Value, json};

pub use crate::roles::{Roles, roles};
pub use motion::Motion;

use crate::check::ir::{Model as Checked, Timing};
use crate::robot::Model as Robot;

/// The version of the page's data (`format: "brace-replay"`); raised when an entry
/// changes meaning.
pub const FORMAT_VERSION: u64 = 1;

/// A scene and its motions.
pub struct Replay<'a> {
    pub title: String,
    pub checked: &'a Checked,
    pub roles: &'a Roles,
    pub robot: &'a Robot,
    /// The robot's URDF text, for its shapes.
    pub urdf: &'a str,
    pub motions: Vec<Motion>,
}

/// What the page needs beside the motions: the robot's frames, shapes and bones, the
/// contacts, the disturbance and the targets.
impl Replay<'_> {
    /// The page's data (docs/view.md, "The page's data"), and how many mesh shapes of
    /// the URDF were left out.
    pub fn data(&self) -> Result<(Value, usize), String> {
        let robot = self.robot;
        let (links, meshes) =
            shapes::link_shapes(self.urdf).map_err(|e| format!("robot `{}`: {e}", robot.name))?;
        let shapes: Vec<Value> = robot
            .frames
            .iter()
            .map(|f| {
                links
                    .iter()
                    .find(|(name, _)| *name == f.name)
                    .map_or(json!([]), |(_, s)| json!(s))
            })
            .collect();
        let frame = |name: &str| {
            robot
                .frame_index(name)
                .ok_or_else(|| format!("robot `{}` has no frame `{name}`", robot.name))
        };
        let mut bones = Vec::new();
        for b in robot.bodies.iter().filter(|b| b.parent.is_some()) {
            let parent = &robot.bodies[b.parent.unwrap_or(0)];
            bones.push(json!([frame(&parent.link)?, frame(&b.link)?]));
        }
        let contacts = self
            .roles
            .contacts
            .iter()
            .map(|c| {
                Ok(json!({
                    "name": c.frame,
                    "frame": frame(&c.frame)?,
                    "force": format!("{}[{}..{}]", c.control, c.row, c.row + 3),
                    "normal": c.cone.map(|cone| cone.normal),
                    "mu": c.cone.map(|cone| cone.mu),
                }))
            })
            .collect::<Result<Vec<_>, String>>()?;
        let disturbance = match &self.roles.disturbance {
            Some(d) => json!({
                "name": d.frame,
                "frame": frame(&d.frame)?,
                "radius": match &d.radius {
                    crate::roles::Radius::Control(name) => json!(name),
                    crate::roles::Radius::Constant(r) => json!(r),
                    crate::roles::Radius::Other => Value::Null,
                },
            }),
            None => Value::Null,
        };
        let duration = self
            .motions
            .first()
            .and_then(|m| m.times.last().copied())
            .unwrap_or(0.0);
        let intervals = self.checked.intervals.max(1) as f64;
        let targets = self
            .roles
            .targets
            .iter()
            .map(|t| {
                let (time, when) = match t.when {
                    Timing::Start => (0.0, "start".to_string()),
                    Timing::End => (duration, "end".to_string()),
                    Timing::At(k) => (duration * k as f64 / intervals, format!("mesh point {k}")),
                    Timing::Always => (0.0, "always".to_string()),
                };
                Ok(json!({
                    "name": t.frame,
                    "frame": frame(&t.frame)?,
                    "position": t.position,
                    "time": time,
                    "label": format!("{} at {when}", t.frame),
                }))
            })
            .collect::<Result<Vec<_>, String>>()?;
        let data = json!({
            "format": "brace-replay",
            "version": FORMAT_VERSION,
            "title": self.title,
            "robot": robot.name,
            "frames": robot.frames.iter().map(|f| &f.name).collect::<Vec<_>>(),
            "shapes": shapes,
            "bones": bones,
            "contacts": contacts,
            "disturbance": disturbance,
            "targets": targets,
            "force_scale": force_scale(&self.motions),
            "motions": self.motions.iter().map(Motion::to_json).collect::<Vec<_>>(),
        });
        Ok((data, meshes))
    }

    /// The page, whole.
    pub fn html(&self) -> Result<(String, usize), String> {
        let (data, meshes) = self.data()?;
        Ok((page::html(&self.title, &data), meshes))
    }
}

/// Newtons per metre of arrow: a round number (1, 2 or 5 times a power of ten) at which
/// the largest force or SUF of the motions is at most half a metre long.
pub fn force_scale(motions: &[Motion]) -> f64 {
    let mut largest: f64 = 0.0;
    for m in motions {
        for row in m.forces.iter().flatten() {
            for f in row {
                largest = largest.max((f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt());
            }
        }
        for &r in m.suf.iter().flatten() {
            largest = largest.max(r);
        }
    }
    let want = largest / 0.5;
    if !(want.is_finite() && want > 0.0) {
        return 100.0;
    }
    let decade = 10f64.powf(want.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * decade)
        .find(|&s| s >= want)
        .unwrap_or(10.0 * decade)
}
