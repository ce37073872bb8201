//! The one error type of the robot module: a robot file or a state that cannot be used.

use std::fmt;

/// A robot file that could not be used.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotError {
    pub message: String,
}

impl fmt::Display for RobotError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for RobotError {}

impl RobotError {
    pub(crate) fn new(message: impl Into<String>) -> Self {
        RobotError {
            message: message.into(),
        }
    }
}
