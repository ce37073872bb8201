//! Errors of the physics layer.

use std::fmt;

#[derive(Debug, Clone, PartialEq)]
pub enum PhysicsError {
    /// The engine's library cannot be loaded (the message names the package).
    Unavailable(String),
    /// The engine rejected the model (its own message).
    Load(String),
    /// The loaded model disagrees with the MJCF or with the mirrored struct layout.
    Layout(String),
    /// A body, joint, geom or actuator name the model does not have.
    UnknownName(String),
    /// The state became invalid (NaN or divergence the engine detected).
    Unstable(String),
}

impl fmt::Display for PhysicsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Unavailable(m) => write!(f, "{m}"),
            Self::Load(m) => write!(f, "MuJoCo rejected the model: {m}"),
            Self::Layout(m) => write!(f, "MuJoCo model check failed: {m}"),
            Self::UnknownName(m) => write!(f, "the MuJoCo model has no {m}"),
            Self::Unstable(m) => write!(f, "the simulation became unstable: {m}"),
        }
    }
}

impl std::error::Error for PhysicsError {}
