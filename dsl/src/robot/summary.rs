//! The facts about a robot that the checker needs (sizes, joint and frame names, limits),
//! read from its URDF without building the dynamics model.

use std::collections::HashMap;
use std::fmt;
use std::path::Path;

use super::BaseKind;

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

/// Reads `path` and summarises the robot rooted at its single root link.
pub fn summarize_urdf(path: &Path, base: BaseKind) -> Result<RobotSummary, RobotError> {
    let err = |message: String| RobotError { message };
    let text = std::fs::read_to_string(path)
        .map_err(|e| err(format!("cannot read robot file `{}`: {e}", path.display())))?;
    let urdf = urdf_rs::read_from_string(&text)
        .map_err(|e| err(format!("`{}` is not a valid URDF: {e}", path.display())))?;

    let mut children: HashMap<&str, Vec<&urdf_rs::Joint>> = HashMap::new();
    for joint in &urdf.joints {
        children.entry(joint.parent.link.as_str()).or_default().push(joint);
    }
    let is_child: std::collections::HashSet<&str> =
        urdf.joints.iter().map(|j| j.child.link.as_str()).collect();
    let roots: Vec<&str> = urdf
        .links
        .iter()
        .map(|l| l.name.as_str())
        .filter(|n| !is_child.contains(n))
        .collect();
    let root = match roots.as_slice() {
        [root] => *root,
        [] => return Err(err(format!("`{}` has no root link (a cycle?)", path.display()))),
        many => {
            return Err(err(format!(
                "`{}` has {} root links ({}); a robot must be one tree",
                path.display(),
                many.len(),
                many.join(", ")
            )));
        }
    };

    let mut summary = RobotSummary {
        name: urdf.name.clone(),
        base,
        nq: 0,
        nv: 0,
        nu: 0,
        joint_names: Vec::new(),
        frame_names: urdf.links.iter().map(|l| l.name.clone()).collect(),
        position_lower: Vec::new(),
        position_upper: Vec::new(),
        velocity_limit: Vec::new(),
        effort_limit: Vec::new(),
    };
    // Depth first from the root, siblings alphabetically: a stack of joints, each link's
    // children pushed in reverse order so the first sibling is visited first.
    let sorted_children = |link: &str| {
        let mut kids = children.get(link).cloned().unwrap_or_default();
        kids.sort_by(|a, b| b.name.cmp(&a.name));
        kids
    };
    let mut stack = sorted_children(root);
    while let Some(joint) = stack.pop() {
        match joint.joint_type {
            urdf_rs::JointType::Fixed => {}
            urdf_rs::JointType::Revolute
            | urdf_rs::JointType::Continuous
            | urdf_rs::JointType::Prismatic => {
                let continuous = joint.joint_type == urdf_rs::JointType::Continuous;
                let (lo, hi) = if continuous {
                    (f64::NEG_INFINITY, f64::INFINITY)
                } else {
                    (joint.limit.lower, joint.limit.upper)
                };
                summary.joint_names.push(joint.name.clone());
                summary.position_lower.push(lo);
                summary.position_upper.push(hi);
                summary.velocity_limit.push(joint.limit.velocity);
                summary.effort_limit.push(joint.limit.effort);
            }
            ref other => {
                return Err(err(format!(
                    "joint `{}` has type {other:?}; brace supports revolute, continuous, \
                     prismatic and fixed joints",
                    joint.name
                )));
            }
        }
        stack.extend(sorted_children(joint.child.link.as_str()));
    }
    let nj = summary.joint_names.len();
    let base_dofs = match base {
        BaseKind::Fixed => 0,
        BaseKind::FloatingMrp => 6,
    };
    summary.nq = base_dofs + nj;
    summary.nv = base_dofs + nj;
    summary.nu = nj;
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn anymal_kinova_sizes_and_joint_order() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../shared/models/anymal_kinova/anymal_kinova.urdf");
        let s = summarize_urdf(&path, BaseKind::FloatingMrp).unwrap();
        assert_eq!((s.nq, s.nv, s.nu), (24, 24, 18));
        assert_eq!(&s.joint_names[..4], ["LF_HAA", "LF_HFE", "LF_KFE", "LH_HAA"]);
        assert_eq!(s.joint_names[17], "j2s6s200_joint_6");
    }
}
