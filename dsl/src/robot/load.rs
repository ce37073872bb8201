//! URDF -> [`Model`]: the kinematic tree in depth-first order (siblings alphabetical by
//! joint name, as Pinocchio's URDF parser visits them), fixed joints merged into their
//! moving parent (placements composed, inertias added), one frame per link.

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

use super::BaseKind;
use super::error::RobotError;
use super::model::{Body, Frame, JointKind, JointLimits, Model};
use super::spatial::{Inertia, Mat3, Transform, Vec3, rpy_matrix};

/// Standard gravity pointing down the world z axis.
pub const GRAVITY: [f64; 3] = [0.0, 0.0, -9.81];

impl Model {
    /// Reads and loads the URDF at `path`.
    pub fn from_urdf_file(path: &Path, base: BaseKind) -> Result<Model, RobotError> {
        let text = crate::limits::read_text(path, crate::limits::Input::Robot).map_err(|e| {
            RobotError::new(format!("cannot read robot file `{}`: {e}", path.display()))
        })?;
        Model::from_urdf_str(&text, base, &path.display().to_string())
    }

    /// Loads a URDF given as text; `source` names it in error messages.
    pub fn from_urdf_str(text: &str, base: BaseKind, source: &str) -> Result<Model, RobotError> {
        if let Err(line) = super::xml_depth::check_depth(text) {
            return Err(RobotError::new(format!(
                "`{source}` nests elements more than {} deep (line {line}); a URDF needs 5",
                super::xml_depth::MAX_XML_DEPTH
            )));
        }
        let urdf = urdf_rs::read_from_string(text)
            .map_err(|e| RobotError::new(format!("`{source}` is not a valid URDF: {e}")))?;
        build(&urdf, base, source)
    }
}

/// Where a URDF comes from: a file, or text built into brace (a std-lib robot) with the
/// name errors give it (`std.anymal_kinova`).
#[derive(Debug, Clone, PartialEq)]
pub enum UrdfSource {
    File(PathBuf),
    Text { name: String, text: &'static str },
}

impl UrdfSource {
    pub fn load(&self, base: BaseKind) -> Result<Model, RobotError> {
        match self {
            UrdfSource::File(path) => Model::from_urdf_file(path, base),
            UrdfSource::Text { name, text } => Model::from_urdf_str(text, base, name),
        }
    }
}

impl std::fmt::Display for UrdfSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            UrdfSource::File(path) => write!(f, "{}", path.display()),
            UrdfSource::Text { name, .. } => f.write_str(name),
        }
    }
}

fn pose_transform(pose: &urdf_rs::Pose) -> Transform<f64> {
    Transform {
        rotation: rpy_matrix(pose.rpy.0),
        translation: Vec3(pose.xyz.0),
    }
}

fn link_inertia(link: &urdf_rs::Link) -> Inertia<f64> {
    let inertial = &link.inertial;
    let t = pose_transform(&inertial.origin);
    let i = &inertial.inertia;
    let tensor = Mat3([
        [i.ixx, i.ixy, i.ixz],
        [i.ixy, i.iyy, i.iyz],
        [i.ixz, i.iyz, i.izz],
    ]);
    let i_c = t.rotation.mul_mat(&tensor).mul_mat(&t.rotation.transpose());
    Inertia::from_com(inertial.mass.value, t.translation, i_c)
}

fn build(urdf: &urdf_rs::Robot, base: BaseKind, source: &str) -> Result<Model, RobotError> {
    let links: HashMap<&str, &urdf_rs::Link> =
        urdf.links.iter().map(|l| (l.name.as_str(), l)).collect();
    if links.len() != urdf.links.len() {
        return Err(RobotError::new(format!(
            "`{source}` declares a link name twice"
        )));
    }
    for link in &urdf.links {
        super::validate::link(link, source)?;
    }
    let mut children: HashMap<&str, Vec<&urdf_rs::Joint>> = HashMap::new();
    let mut has_parent: HashSet<&str> = HashSet::new();
    for joint in &urdf.joints {
        for end in [&joint.parent.link, &joint.child.link] {
            if !links.contains_key(end.as_str()) {
                return Err(RobotError::new(format!(
                    "`{source}`: joint `{}` refers to link `{end}`, which is not declared",
                    joint.name
                )));
            }
        }
        if joint.parent.link == joint.child.link {
            return Err(RobotError::new(format!(
                "`{source}`: joint `{}` has link `{}` as both parent and child",
                joint.name, joint.child.link
            )));
        }
        if !has_parent.insert(joint.child.link.as_str()) {
            return Err(RobotError::new(format!(
                "`{source}`: link `{}` is the child of more than one joint (a loop); a \
                 robot must be a tree",
                joint.child.link
            )));
        }
        children
            .entry(joint.parent.link.as_str())
            .or_default()
            .push(joint);
    }
    for kids in children.values_mut() {
        kids.sort_by(|a, b| a.name.cmp(&b.name));
    }
    let roots: Vec<&str> = urdf
        .links
        .iter()
        .map(|l| l.name.as_str())
        .filter(|n| !has_parent.contains(n))
        .collect();
    let root = match roots.as_slice() {
        [root] => *root,
        [] => {
            return Err(RobotError::new(format!(
                "`{source}` has no root link: its joints form a loop"
            )));
        }
        many => {
            return Err(RobotError::new(format!(
                "`{source}` has {} root links ({}); a robot must be one tree",
                many.len(),
                many.join(", ")
            )));
        }
    };

    let root_dofs = match base {
        BaseKind::Fixed => 0,
        BaseKind::FloatingMrp => 6,
    };
    let mut bodies = vec![Body {
        link: root.to_string(),
        parent: None,
        joint_name: match base {
            BaseKind::Fixed => "universe".to_string(),
            BaseKind::FloatingMrp => "root_joint".to_string(),
        },
        placement: Transform::identity(),
        joint: None,
        limits: None,
        inertia: link_inertia(links[root]),
        v_start: 0,
        v_count: root_dofs,
    }];
    // Where each link sits: (body, body -> link).
    let mut link_frames: HashMap<&str, (usize, Transform<f64>)> = HashMap::new();
    link_frames.insert(root, (0, Transform::identity()));
    let mut next_v = root_dofs;

    // Depth first; children pushed in reverse so the alphabetically first is visited first.
    let mut stack: Vec<&urdf_rs::Joint> = children
        .get(root)
        .map(|k| k.iter().rev().copied().collect())
        .unwrap_or_default();
    while let Some(joint) = stack.pop() {
        let (parent_body, body_t_parent_link) = link_frames[joint.parent.link.as_str()];
        let parent_t_joint = body_t_parent_link.compose(&pose_transform(&joint.origin));
        let child = links[joint.child.link.as_str()];
        let kind = match joint.joint_type {
            urdf_rs::JointType::Fixed => None,
            urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => {
                Some(JointKind::Revolute {
                    axis: unit_axis(joint, source)?,
                })
            }
            urdf_rs::JointType::Prismatic => Some(JointKind::Prismatic {
                axis: unit_axis(joint, source)?,
            }),
            ref other => {
                return Err(RobotError::new(format!(
                    "`{source}`: joint `{}` has type {other:?}; brace supports revolute, \
                     continuous, prismatic and fixed joints",
                    joint.name
                )));
            }
        };
        match kind {
            None => {
                // Weld the child to the parent's body.
                bodies[parent_body].inertia += parent_t_joint.act_inertia(&link_inertia(child));
                link_frames.insert(child.name.as_str(), (parent_body, parent_t_joint));
            }
            Some(kind) => {
                let limits = joint_limits(joint, source)?;
                bodies.push(Body {
                    link: child.name.clone(),
                    parent: Some(parent_body),
                    joint_name: joint.name.clone(),
                    placement: parent_t_joint,
                    joint: Some(kind),
                    limits: Some(limits),
                    inertia: link_inertia(child),
                    v_start: next_v,
                    v_count: 1,
                });
                next_v += 1;
                link_frames.insert(
                    child.name.as_str(),
                    (bodies.len() - 1, Transform::identity()),
                );
            }
        }
        if let Some(kids) = children.get(joint.child.link.as_str()) {
            stack.extend(kids.iter().rev().copied());
        }
    }

    // A link the traversal from the root never reached hangs on a loop of joints.
    if let Some(l) = urdf
        .links
        .iter()
        .find(|l| !link_frames.contains_key(l.name.as_str()))
    {
        return Err(RobotError::new(format!(
            "`{source}`: link `{}` is not connected to the root link `{root}` (its joints \
             form a loop); a robot must be a tree",
            l.name
        )));
    }
    let frames = urdf
        .links
        .iter()
        .map(|l| {
            let (body, placement) = link_frames[l.name.as_str()];
            Frame {
                name: l.name.clone(),
                body,
                placement,
            }
        })
        .collect();
    let model = Model {
        name: urdf.name.clone(),
        base,
        bodies,
        frames,
        gravity: GRAVITY,
    };
    super::validate::bodies(&model, source)?;
    check_moving_mass(&model, source)?;
    Ok(model)
}

/// The URDF limits of a moving joint. urdf-rs reads a missing `<limit>` as all zeros:
/// for a continuous joint that means unlimited, for revolute and prismatic joints (which
/// must have one) it is an error rather than a frozen joint.
fn joint_limits(joint: &urdf_rs::Joint, source: &str) -> Result<JointLimits, RobotError> {
    let l = &joint.limit;
    let absent = l.lower == 0.0 && l.upper == 0.0 && l.effort == 0.0 && l.velocity == 0.0;
    if joint.joint_type == urdf_rs::JointType::Continuous {
        let or_unlimited = |x: f64| if absent { f64::INFINITY } else { x };
        return Ok(JointLimits {
            lower: f64::NEG_INFINITY,
            upper: f64::INFINITY,
            velocity: or_unlimited(l.velocity),
            effort: or_unlimited(l.effort),
        });
    }
    if absent {
        return Err(RobotError::new(format!(
            "`{source}`: joint `{}` is {:?} but has no <limit> (lower, upper, effort, velocity);              use type=\"continuous\" for an unlimited rotation",
            joint.name, joint.joint_type
        )));
    }
    if l.lower > l.upper {
        return Err(RobotError::new(format!(
            "`{source}`: joint `{}` has lower limit {} above its upper limit {}",
            joint.name, l.lower, l.upper
        )));
    }
    Ok(JointLimits {
        lower: l.lower,
        upper: l.upper,
        velocity: l.velocity,
        effort: l.effort,
    })
}

fn unit_axis(joint: &urdf_rs::Joint, source: &str) -> Result<[f64; 3], RobotError> {
    let a = joint.axis.xyz.0;
    let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    if !(n.is_finite() && n > 0.0) {
        return Err(RobotError::new(format!(
            "`{source}`: joint `{}` has axis ({}, {}, {}), which has no direction",
            joint.name, a[0], a[1], a[2]
        )));
    }
    Ok(if n == 1.0 { a } else { a.map(|x| x / n) })
}

/// Every joint must move some inertia, or the mass matrix is singular: that happens when
/// the links beyond a joint have no `<inertial>` (urdf-rs reads a missing one as zero).
fn check_moving_mass(model: &Model, source: &str) -> Result<(), RobotError> {
    let mut subtree: Vec<Inertia<f64>> = vec![Inertia::zero(); model.bodies.len()];
    for (i, body) in model.bodies.iter().enumerate().rev() {
        subtree[i] += body.inertia;
        let moved = &subtree[i];
        let empty = moved.mass == 0.0 && moved.rotational.0.iter().flatten().all(|&x| x == 0.0);
        if empty && body.v_count > 0 {
            return Err(RobotError::new(format!(
                "`{source}`: joint `{}` moves link `{}` and its children, which have no \
                 mass or inertia (missing <inertial>?); the mass matrix would be singular",
                body.joint_name, body.link
            )));
        }
        if let Some(p) = body.parent {
            let child = model.bodies[i].placement;
            // Only emptiness matters here, so the joint position does not.
            let moved_up = child.act_inertia(&subtree[i]);
            subtree[p] += moved_up;
        }
    }
    Ok(())
}
