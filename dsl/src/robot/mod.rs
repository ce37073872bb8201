//! Robots from URDF and rigid-body algorithms generic over the scalar type.
//!
//! A [`Model`] (loaded once, never changed) holds the tree; the algorithms take it with a
//! [`Configuration`] and vectors in body-velocity coordinates and run on any
//! [`crate::scalar::Scalar`]: `f64` for speed and checks, [`crate::scalar::dual::Dual`]
//! for derivatives, traced graph nodes for the expression graph.
//!
//! # Conventions (those of Pinocchio, so results compare entry by entry)
//! * Joint order: depth first from the root link, siblings in alphabetical order of the
//!   joint name; fixed joints are merged into their moving parent (inertias added, the
//!   child link kept as a [`Frame`]). v = [base (0 or 6); one entry per moving joint].
//! * Gravity (0, 0, -9.81) m/s^2, world z up. Motions are (linear, angular), forces
//!   (force, torque).
//! * **Body coordinates** (what [`rnea`], [`mass_matrix`], [`frame_jacobian_lwa`],
//!   [`rnea_derivatives`] take): the base velocity is the base-origin velocity and the
//!   angular velocity, both in base axes; the first six entries of tau are the base wrench
//!   in base axes. This is `golden_rbd.json`'s layout.
//! * **Paper coordinates** (eq. 1; [`Model::configuration`], [`Model::qdot`],
//!   [`rnea_mrp`], [`mass_matrix_mrp`], [`bias_mrp`], [`gravity_mrp`],
//!   [`frame_jacobian_mrp`]): q = [p; MRP psi; joints], v = [p_dot in world axes; omega in
//!   base axes; joint rates]. [`body_velocity`] and [`body_acceleration`] convert.
//!
//! | want | call |
//! | --- | --- |
//! | load | [`Model::from_urdf_file`], [`Model::postures_from_srdf_file`] |
//! | frame pose, Jacobian | [`forward_kinematics`] then [`frame_placement`], [`frame_jacobian_lwa`] |
//! | tau = M a + h | [`rnea_into`] (no allocation) / [`rnea`] |
//! | M | [`crba_into`] / [`mass_matrix`] |
//! | h, g, com | [`nonlinear_effects`], [`generalized_gravity`], [`center_of_mass`] |
//! | the algorithms as graph functions (for AD and tapes) | [`traced`] |
//! | one mesh interval's dynamics defect (transcription) | [`dynamics_defect_function`] |
//! | CLI | [`robot_info_text`], [`robot_eval_json`] |
//!
//! ```
//! use brace_dsl::robot::{BaseKind, Model, rnea};
//! let urdf = r#"<robot name="pendulum">
//!   <link name="world_link"/>
//!   <link name="arm"><inertial><origin xyz="0 0 -1"/><mass value="2"/>
//!     <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>
//!   <joint name="hinge" type="continuous"><parent link="world_link"/><child link="arm"/>
//!     <axis xyz="1 0 0"/></joint></robot>"#;
//! let model = Model::from_urdf_str(urdf, BaseKind::Fixed, "pendulum.urdf").unwrap();
//! let q = [std::f64::consts::FRAC_PI_2]; // arm horizontal, along +y
//! let tau = rnea(&model, &model.configuration(&q), &[0.0], &[0.0]);
//! assert!((tau[0] - 2.0 * 9.81).abs() < 1e-12); // holding torque m g l
//! ```

mod defect;
mod derivatives;
mod dynamics;
mod error;
mod floating;
mod io;
mod joint;
mod kinematics;
mod load;
mod model;
pub mod spatial;
mod srdf;
mod summary;
pub mod traced;
mod validate;
mod xml_depth;

pub use defect::{ANYMAL_FEET, dynamics_defect, dynamics_defect_function};
pub use derivatives::rnea_derivatives;
pub use dynamics::{
    body_kinetic_energies, center_of_mass, crba_into, generalized_gravity, mass_matrix,
    nonlinear_effects, rnea, rnea_into,
};
pub use error::RobotError;
pub use floating::{
    bias_mrp, body_acceleration, body_velocity, frame_jacobian_mrp, gravity_mrp, mass_matrix_mrp,
    mrp_from_quaternion, mrp_rate, mrp_shadow, quaternion_from_mrp, rnea_mrp, rotation_from_mrp,
    rotation_from_quaternion,
};
pub use io::{State, robot_eval, robot_eval_json, robot_info_text};
pub use kinematics::{
    Configuration, Workspace, forward_kinematics, frame_jacobian_lwa, frame_placement,
    frame_position, frame_rotation,
};
pub use load::{GRAVITY, UrdfSource};
pub use model::{Body, Frame, JointKind, JointLimits, Model};
pub use srdf::{NamedPosture, named_postures};
pub use summary::{RobotSummary, summarize_urdf};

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
