//! Named postures from an SRDF file (`<group_state>`), as configurations q in the
//! model's coordinates (for a floating base: position, MRP, joints).
//!
//! Only `group_state` elements are read; everything else in the SRDF (groups, collision
//! pairs, end effectors) is ignored. A joint a posture does not mention is 0. A floating
//! base is given by the joint `root_joint` with value `x y z qx qy qz qw`.

use super::error::RobotError;
use super::floating::mrp_from_quaternion;
use super::model::Model;

/// A named configuration from the SRDF.
#[derive(Debug, Clone, PartialEq)]
pub struct NamedPosture {
    pub name: String,
    /// dim nq.
    pub q: Vec<f64>,
}

/// Removes `<!-- ... -->` comments (they may contain anything).
fn strip_comments(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(start) = rest.find("<!--") {
        out.push_str(&rest[..start]);
        match rest[start..].find("-->") {
            Some(end) => rest = &rest[start + end + 3..],
            None => return out,
        }
    }
    out.push_str(rest);
    out
}

/// The value of attribute `name` in the text of one start tag.
fn attribute<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
    let mut search = tag;
    loop {
        let at = search.find(name)?;
        let before = search[..at].chars().last();
        let after = &search[at + name.len()..];
        let after_trim = after.trim_start();
        if before.is_some_and(char::is_whitespace) && after_trim.starts_with('=') {
            let value = after_trim[1..].trim_start();
            let quote = value.chars().next()?;
            if quote == '"' || quote == '\'' {
                let end = value[1..].find(quote)?;
                return Some(&value[1..1 + end]);
            }
            return None;
        }
        search = &search[at + name.len()..];
    }
}

/// Reads every `<group_state>` of the SRDF text `srdf` for `model`; `source` names the
/// file in errors.
pub fn named_postures(
    model: &Model,
    srdf: &str,
    source: &str,
) -> Result<Vec<NamedPosture>, RobotError> {
    let text = strip_comments(srdf);
    let err = |m: String| RobotError::new(format!("`{source}`: {m}"));
    let joint_names = model.joint_names();
    let nb = model.base_dofs();
    let mut postures = Vec::new();
    let mut rest = text.as_str();
    while let Some(start) = rest.find("<group_state") {
        let block_end = rest[start..]
            .find("</group_state>")
            .ok_or_else(|| err("a <group_state> is not closed".into()))?;
        let block = &rest[start..start + block_end];
        rest = &rest[start + block_end..];
        let head_end = block
            .find('>')
            .ok_or_else(|| err("a <group_state> tag is not closed".into()))?;
        let name = attribute(&block[..head_end], "name")
            .ok_or_else(|| err("a <group_state> has no name".into()))?
            .to_string();
        let mut q = vec![0.0; model.nq()];
        let mut joints = &block[head_end..];
        while let Some(j) = joints.find("<joint") {
            let tag_end = joints[j..]
                .find('>')
                .ok_or_else(|| err(format!("group_state `{name}`: a <joint> tag is not closed")))?;
            let tag = &joints[j..j + tag_end];
            joints = &joints[j + tag_end..];
            let jname = attribute(tag, "name")
                .ok_or_else(|| err(format!("group_state `{name}`: a <joint> has no name")))?;
            let value = attribute(tag, "value").ok_or_else(|| {
                err(format!(
                    "group_state `{name}`: joint `{jname}` has no value"
                ))
            })?;
            let numbers: Vec<f64> = value
                .split_whitespace()
                .map(|x| x.parse::<f64>())
                .collect::<Result<_, _>>()
                .map_err(|_| {
                    err(format!(
                        "group_state `{name}`: joint `{jname}` has value `{value}`, not numbers"
                    ))
                })?;
            if jname == "root_joint" {
                if nb != 6 || numbers.len() != 7 {
                    return Err(err(format!(
                        "group_state `{name}`: `root_joint` needs a floating base and 7 numbers (x y z qx qy qz qw)"
                    )));
                }
                let quat = [numbers[3], numbers[4], numbers[5], numbers[6]];
                let norm = quat.iter().map(|c| c * c).sum::<f64>().sqrt();
                if (norm - 1.0).abs() > 1e-6 {
                    return Err(err(format!(
                        "group_state `{name}`: `root_joint` quaternion has norm {norm}"
                    )));
                }
                q[0..3].copy_from_slice(&numbers[0..3]);
                q[3..6].copy_from_slice(&mrp_from_quaternion(quat.map(|c| c / norm)));
            } else {
                let index = joint_names
                    .iter()
                    .position(|n| *n == jname)
                    .ok_or_else(|| err(format!("group_state `{name}` sets `{jname}`, which is not a moving joint of the robot")))?;
                if numbers.len() != 1 {
                    return Err(err(format!(
                        "group_state `{name}`: joint `{jname}` needs one value"
                    )));
                }
                q[nb + index] = numbers[0];
            }
        }
        postures.push(NamedPosture { name, q });
    }
    Ok(postures)
}

impl Model {
    /// The named postures of the SRDF file at `path`.
    pub fn postures_from_srdf_file(
        &self,
        path: &std::path::Path,
    ) -> Result<Vec<NamedPosture>, RobotError> {
        let text = crate::limits::read_text(path, crate::limits::Input::Robot).map_err(|e| {
            RobotError::new(format!("cannot read SRDF file `{}`: {e}", path.display()))
        })?;
        named_postures(self, &text, &path.display().to_string())
    }
}
