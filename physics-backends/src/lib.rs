//! brace-physics: physics engines to run plans in, knowing nothing of brace's models.
//!
//! [`Simulation`] is MuJoCo 2.2.2 (Debian `libmujoco-dev`), loaded at run time like the
//! Ipopt backend of brace-solvers: the default build needs only cargo, and a machine
//! without the library gets [`PhysicsError::Unavailable`] naming the package. A model is
//! an MJCF string; the caller reads and writes the state, controls and applied forces,
//! and steps.

mod error;
mod mujoco;

pub use error::PhysicsError;
pub use mujoco::{Contact, Simulation, is_available, unavailable_reason};
