//! The fixed robot description: bodies in depth-first order, their joints, merged
//! inertias, frames and limits. It never changes after loading; algorithms take it by
//! reference next to a per-call [`super::Workspace`].

use super::BaseKind;
use super::spatial::{Inertia, Transform};

/// What a body's joint (to its parent) lets it do. Every non-root body has one degree of
/// freedom; the root has none (fixed base) or six (floating base).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum JointKind {
    /// Rotation about the unit axis (joint-frame coordinates).
    Revolute { axis: [f64; 3] },
    /// Translation along the unit axis (joint-frame coordinates).
    Prismatic { axis: [f64; 3] },
}

/// Position, velocity and effort limits of an actuated joint (URDF `<limit>`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    pub lower: f64,
    pub upper: f64,
    pub velocity: f64,
    pub effort: f64,
}

/// A moving body: one URDF link with every link welded to it by fixed joints.
#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    /// The URDF link that the body frame sits on.
    pub link: String,
    /// Parent body index (`None` for the root, body 0). Parents come before children.
    pub parent: Option<usize>,
    /// Name of the joint to the parent (the free-flyer has `root_joint`).
    pub joint_name: String,
    /// Parent body frame -> joint frame at zero joint position (fixed joints merged in).
    pub placement: Transform<f64>,
    /// `None` for the root body.
    pub joint: Option<JointKind>,
    pub limits: Option<JointLimits>,
    /// Merged inertia in the body frame.
    pub inertia: Inertia<f64>,
    /// First velocity index of this body's joint and how many it has (0, 1 or 6).
    pub v_start: usize,
    pub v_count: usize,
}

/// A named frame: a URDF link, possibly merged into a moving body.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    pub name: String,
    pub body: usize,
    /// Body frame -> frame.
    pub placement: Transform<f64>,
}

/// A robot ready for the rigid-body algorithms.
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    pub name: String,
    pub base: BaseKind,
    /// Depth first from the root, siblings in alphabetical order of joint name.
    pub bodies: Vec<Body>,
    /// One per URDF link, in URDF file order.
    pub frames: Vec<Frame>,
    /// World gravity (m/s^2), `(0, 0, -9.81)`.
    pub gravity: [f64; 3],
}

impl Model {
    /// Number of velocities (= number of configuration coordinates with MRP).
    pub fn nv(&self) -> usize {
        self.bodies.iter().map(|b| b.v_count).sum()
    }
    /// Configuration coordinates `q = [p; psi; joints]` (floating) or `joints` (fixed).
    pub fn nq(&self) -> usize {
        self.nv()
    }
    /// Number of actuated joints.
    pub fn nu(&self) -> usize {
        self.bodies.len() - 1
    }
    /// Velocities taken by the base (0 or 6).
    pub fn base_dofs(&self) -> usize {
        self.bodies[0].v_count
    }
    /// Actuated joint names in v order (after the base).
    pub fn joint_names(&self) -> Vec<&str> {
        self.bodies[1..]
            .iter()
            .map(|b| b.joint_name.as_str())
            .collect()
    }
    /// Names of the rows and columns of v: `base_vx .. base_wz` then the joints.
    pub fn v_names(&self) -> Vec<String> {
        let mut names: Vec<String> = Vec::new();
        if self.base_dofs() == 6 {
            for n in [
                "base_vx", "base_vy", "base_vz", "base_wx", "base_wy", "base_wz",
            ] {
                names.push(n.to_string());
            }
        }
        names.extend(self.joint_names().iter().map(|s| s.to_string()));
        names
    }
    pub fn frame(&self, name: &str) -> Option<&Frame> {
        self.frames.iter().find(|f| f.name == name)
    }
    pub fn frame_index(&self, name: &str) -> Option<usize> {
        self.frames.iter().position(|f| f.name == name)
    }
    pub fn total_mass(&self) -> f64 {
        self.bodies.iter().map(|b| b.inertia.mass).sum()
    }
    /// Is body `a` an ancestor of (or equal to) body `b`?
    pub fn supports(&self, a: usize, mut b: usize) -> bool {
        loop {
            if a == b {
                return true;
            }
            match self.bodies[b].parent {
                Some(p) => b = p,
                None => return false,
            }
        }
    }
}
