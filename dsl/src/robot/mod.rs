//! Robots from URDF and rigid-body algorithms generic over the scalar type.

mod summary;

pub use summary::{RobotError, RobotSummary, summarize_urdf};

/// How the robot's root is attached to the world.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BaseKind {
    /// The root link is welded to the world.
    Fixed,
    /// A 6-dof floating base: position (3) and orientation as modified Rodrigues
    /// parameters (3) in q; linear velocity in the world frame (3) and angular velocity
    /// in the base frame (3) in v (the paper's eq. 1).
    FloatingMrp,
}
