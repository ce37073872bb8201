//! The facts about a robot that the checker needs (sizes, joint and frame names, limits),
//! taken from the loaded [`Model`] so that the joint order is defined in one place.

use std::path::Path;

use super::BaseKind;
use super::error::RobotError;
use super::model::{JointLimits, Model};

#[derive(Debug, Clone, PartialEq)]
pub struct RobotSummary {
    pub name: String,
    pub base: BaseKind,
    /// Generalised coordinates, velocities and actuated joints.
    pub nq: usize,
    pub nv: usize,
    pub nu: usize,
    /// Actuated (non-fixed) joints in the order of v after the base: depth first from the
    /// root, siblings in alphabetical order of the joint name (as Pinocchio orders them).
    pub joint_names: Vec<String>,
    /// Every link name; each is a frame that kinematic functions can refer to.
    pub frame_names: Vec<String>,
    /// Per actuated joint: position limits, velocity and effort limits.
    pub position_lower: Vec<f64>,
    pub position_upper: Vec<f64>,
    pub velocity_limit: Vec<f64>,
    pub effort_limit: Vec<f64>,
}

/// Reads `path` and summarises the robot rooted at its single root link (the joint
/// order is the [`Model`]'s).
pub fn summarize_urdf(path: &Path, base: BaseKind) -> Result<RobotSummary, RobotError> {
    let model = Model::from_urdf_file(path, base)?;
    Ok(RobotSummary::of(&model))
}

impl RobotSummary {
    pub fn of(model: &Model) -> RobotSummary {
        let joints = &model.bodies[1..];
        let limits = |f: fn(&JointLimits) -> f64| -> Vec<f64> {
            joints
                .iter()
                .map(|b| b.limits.as_ref().map_or(f64::NAN, f))
                .collect()
        };
        RobotSummary {
            name: model.name.clone(),
            base: model.base,
            nq: model.nq(),
            nv: model.nv(),
            nu: model.nu(),
            joint_names: model.joint_names().iter().map(|s| s.to_string()).collect(),
            frame_names: model.frames.iter().map(|f| f.name.clone()).collect(),
            position_lower: limits(|l| l.lower),
            position_upper: limits(|l| l.upper),
            velocity_limit: limits(|l| l.velocity),
            effort_limit: limits(|l| l.effort),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn anymal_kinova_sizes_and_joint_order() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../std-lib/robots/anymal_kinova/anymal_kinova.urdf");
        let s = summarize_urdf(&path, BaseKind::FloatingMrp).unwrap();
        assert_eq!((s.nq, s.nv, s.nu), (24, 24, 18));
        assert_eq!(
            &s.joint_names[..4],
            ["LF_HAA", "LF_HFE", "LF_KFE", "LH_HAA"]
        );
        assert_eq!(s.joint_names[17], "j2s6s200_joint_6");
    }
}
