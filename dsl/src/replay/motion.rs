//! One motion of a replay: the robot's frames at uniformly spaced times, computed with
//! brace's own forward kinematics, and the contact forces and SUF at those times.

use serde_json::{Value, json};

use super::shapes::quaternion_from_rotation;
use crate::robot::{Model, Workspace, forward_kinematics, frame_placement};
use crate::roles::{Radius, Roles};
use crate::solution_file::Series;

/// At most this many frame poses per motion (samples times frames): about 25 MB of page;
/// 200 s of the flagship's 37 frames at 50 Hz.
pub const MAX_POSES: usize = 400_000;

/// A named motion, ready for the page (docs/view.md, "The page's data").
#[derive(Debug, Clone)]
pub struct Motion {
    pub name: String,
    pub times: Vec<f64>,
    /// Per sample, per frame of the robot model (in its order): x, y, z, qx, qy, qz, qw.
    pub poses: Vec<Vec<f64>>,
    /// Per sample, per contact of the roles: the world force (N); `None` when the
    /// motion has no forces (a simulated motion may have others).
    pub forces: Option<Vec<Vec<[f64; 3]>>>,
    /// Per sample, the disturbance radius (N): the SUF.
    pub suf: Option<Vec<f64>>,
}

/// The times from 0 to `t_end` at `rate` per second, the end included, for a robot of
/// `frames` frames (within [`MAX_POSES`]).
pub fn sample_times(t_end: f64, rate: f64, frames: usize) -> Result<Vec<f64>, String> {
    if !(t_end > 0.0 && t_end.is_finite()) {
        return Err(format!(
            "the motion must end after t = 0, but it ends at {t_end}"
        ));
    }
    let count = (t_end * rate).floor() + 1.0;
    let limit = (MAX_POSES / frames.max(1)).max(2);
    if !(count.is_finite() && count <= limit as f64) {
        return Err(format!(
            "--rate {rate} over {t_end} s gives {count:.3e} samples of {frames} frames, more than the {limit} a page holds; lower --rate"
        ));
    }
    let mut times: Vec<f64> = (0..count as usize).map(|j| j as f64 / rate).collect();
    if t_end - times[times.len() - 1] > 1e-9 * t_end.max(1.0) {
        times.push(t_end);
    }
    Ok(times)
}

/// The planned motion of a solution: q linear between mesh points (as `brace resample`
/// does), forces and SUF held on each interval (they are piecewise constant; node
/// controls are linear).
pub fn planned(
    name: &str,
    series: &Series,
    roles: &Roles,
    q_name: &str,
    robot: &Model,
    rate: f64,
) -> Result<Motion, String> {
    let mesh = &series.times;
    if mesh[0] != 0.0 {
        return Err(format!(
            "the solution's `time` starts at {}, not 0",
            mesh[0]
        ));
    }
    let times = sample_times(mesh[mesh.len() - 1], rate, robot.frames.len())?;
    let column = |name: &str| {
        series
            .states
            .iter()
            .chain(&series.controls)
            .find(|(n, _)| n == name)
            .map(|(_, rows)| rows)
    };
    let q_rows =
        column(q_name).ok_or_else(|| format!("the solution has no values for state `{q_name}`"))?;
    if q_rows[0].len() != robot.nq() {
        return Err(format!(
            "state `{q_name}` has {} entries, but robot `{}` has nq = {}",
            q_rows[0].len(),
            robot.name,
            robot.nq()
        ));
    }
    // The value of a control row set at time t: interval k's value, or linear for a node
    // control (one value per mesh point).
    let at = |rows: &Vec<Vec<f64>>, i: usize, t: f64| -> f64 {
        if rows.len() == mesh.len() {
            let ys: Vec<f64> = rows.iter().map(|r| r[i]).collect();
            return crate::cli::resample::interpolate(mesh, &ys, t, false);
        }
        let k = mesh
            .partition_point(|&tk| tk <= t)
            .saturating_sub(1)
            .min(rows.len() - 1);
        rows[k][i]
    };
    let columns: Vec<Vec<f64>> = (0..robot.nq())
        .map(|i| q_rows.iter().map(|r| r[i]).collect())
        .collect();
    let qs: Vec<Vec<f64>> = times
        .iter()
        .map(|&t| {
            columns
                .iter()
                .map(|ys| crate::cli::resample::interpolate(mesh, ys, t, false))
                .collect()
        })
        .collect();
    let poses = poses(robot, &qs)?;
    let mut forces = None;
    if !roles.contacts.is_empty() {
        let mut per_sample = Vec::with_capacity(times.len());
        for &t in &times {
            let mut row = Vec::with_capacity(roles.contacts.len());
            for c in &roles.contacts {
                let rows = column(&c.control).ok_or_else(|| {
                    format!("the solution has no values for control `{}`", c.control)
                })?;
                if rows[0].len() < c.row + 3 {
                    return Err(format!(
                        "control `{}` has {} entries, but the model's contact at `{}` reads entries {}..{}",
                        c.control,
                        rows[0].len(),
                        c.frame,
                        c.row,
                        c.row + 3
                    ));
                }
                row.push([
                    at(rows, c.row, t),
                    at(rows, c.row + 1, t),
                    at(rows, c.row + 2, t),
                ]);
            }
            per_sample.push(row);
        }
        forces = Some(per_sample);
    }
    let suf = match roles.disturbance.as_ref().map(|d| &d.radius) {
        Some(Radius::Control(name)) => {
            let rows = column(name)
                .ok_or_else(|| format!("the solution has no values for control `{name}`"))?;
            Some(times.iter().map(|&t| at(rows, 0, t)).collect())
        }
        Some(Radius::Constant(r)) => Some(vec![*r; times.len()]),
        _ => None,
    };
    Ok(Motion {
        name: name.to_string(),
        times,
        poses,
        forces,
        suf,
    })
}

/// A motion from configurations at given times (e.g. a simulated run: `brace simulate
/// --view` puts it beside the plan), with its forces per contact of the page's roles and
/// its SUF if it has them.
pub fn from_configurations(
    name: &str,
    times: Vec<f64>,
    qs: &[Vec<f64>],
    robot: &Model,
    forces: Option<Vec<Vec<[f64; 3]>>>,
    suf: Option<Vec<f64>>,
) -> Result<Motion, String> {
    if times.len() != qs.len() || times.is_empty() {
        return Err(format!(
            "{} times for {} configurations",
            times.len(),
            qs.len()
        ));
    }
    // NaN must count as not increasing, so not `w[1] <= w[0]`.
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    let not_increasing = times.windows(2).position(|w| !(w[1] > w[0]));
    if let Some(k) = not_increasing {
        return Err(format!(
            "the times must increase, but entry {} does not",
            k + 1
        ));
    }
    let samples = times.len();
    if forces.as_ref().is_some_and(|f| f.len() != samples)
        || suf.as_ref().is_some_and(|s| s.len() != samples)
    {
        return Err(format!(
            "forces and SUF need one entry per time ({samples})"
        ));
    }
    Ok(Motion {
        name: name.to_string(),
        poses: poses(robot, qs)?,
        times,
        forces,
        suf,
    })
}

/// Every frame's pose at each configuration (each of nq finite entries).
fn poses(robot: &Model, qs: &[Vec<f64>]) -> Result<Vec<Vec<f64>>, String> {
    let mut ws = Workspace::<f64>::new(robot);
    qs.iter()
        .enumerate()
        .map(|(k, q)| {
            if q.len() != robot.nq() || !q.iter().all(|x| x.is_finite()) {
                return Err(format!(
                    "configuration {k} is not {} finite numbers (robot `{}`'s nq)",
                    robot.nq(),
                    robot.name
                ));
            }
            Ok(frame_poses(robot, &mut ws, q))
        })
        .collect()
}

/// Every frame's world pose at q: position and unit quaternion, 7 numbers per frame.
pub fn frame_poses(robot: &Model, ws: &mut Workspace<f64>, q: &[f64]) -> Vec<f64> {
    forward_kinematics(robot, ws, &robot.configuration(q));
    let mut out = Vec::with_capacity(7 * robot.frames.len());
    for f in 0..robot.frames.len() {
        let x = frame_placement(robot, ws, f);
        out.extend(x.translation.0);
        out.extend(quaternion_from_rotation(&x.rotation.0));
    }
    out
}

/// Rounds to 1e-6 (a micrometre, a micronewton): the page draws, it does not compute.
fn round(x: f64) -> f64 {
    (x * 1e6).round() / 1e6
}

impl Motion {
    pub fn to_json(&self) -> Value {
        let r3 = |v: &[f64; 3]| v.map(round);
        json!({
            "name": self.name,
            "times": self.times.iter().map(|&t| round(t)).collect::<Vec<_>>(),
            "poses": self.poses.iter().map(|p| p.iter().map(|&x| round(x)).collect::<Vec<_>>()).collect::<Vec<_>>(),
            "forces": self.forces.as_ref().map(|fs| fs.iter().map(|row| row.iter().map(r3).collect::<Vec<_>>()).collect::<Vec<_>>()),
            "suf": self.suf.as_ref().map(|s| s.iter().map(|&x| round(x)).collect::<Vec<_>>()),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::BaseKind;

    const PENDULUM: &str = r#"<robot name="pend">
      <link name="base"/>
      <joint name="hinge" type="revolute">
        <parent link="base"/><child link="rod"/><axis xyz="0 1 0"/>
        <limit lower="-10" upper="10" effort="100" velocity="100"/>
      </joint>
      <link name="rod"><inertial><mass value="1"/>
        <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
      <joint name="tip_joint" type="fixed">
        <parent link="rod"/><child link="tip"/><origin xyz="0 0 -1"/>
      </joint>
      <link name="tip"/>
    </robot>"#;

    #[test]
    fn configurations_give_the_frames_where_the_hinge_puts_them() {
        let robot = Model::from_urdf_str(PENDULUM, BaseKind::Fixed, "pend").unwrap();
        let tip = robot.frame_index("tip").unwrap();
        let qs: Vec<Vec<f64>> = [0.0, 0.5, std::f64::consts::FRAC_PI_2]
            .iter()
            .map(|&a| vec![a])
            .collect();
        let m = from_configurations("sim", vec![0.0, 0.1, 0.2], &qs, &robot, None, None).unwrap();
        for (k, q) in qs.iter().enumerate() {
            let p = &m.poses[k][7 * tip..7 * tip + 3];
            let expected = [-q[0].sin(), 0.0, -q[0].cos()];
            for i in 0..3 {
                assert!((p[i] - expected[i]).abs() < 1e-12, "{k}: {p:?}");
            }
        }
        let err = from_configurations("sim", vec![0.0, 0.1], &qs, &robot, None, None).unwrap_err();
        assert!(err.contains("2 times for 3 configurations"), "{err}");
        let bad = vec![vec![0.0], vec![f64::NAN], vec![1.0]];
        let err =
            from_configurations("sim", vec![0.0, 0.1, 0.2], &bad, &robot, None, None).unwrap_err();
        assert!(err.contains("configuration 1"), "{err}");
        let err =
            from_configurations("sim", vec![0.0, 0.2, 0.1], &qs, &robot, None, None).unwrap_err();
        assert!(err.contains("increase"), "{err}");
    }

    #[test]
    fn sample_times_end_at_the_end_and_stay_within_the_page() {
        assert_eq!(
            sample_times(1.0, 4.0, 3).unwrap(),
            [0.0, 0.25, 0.5, 0.75, 1.0]
        );
        assert_eq!(sample_times(0.9, 2.0, 3).unwrap(), [0.0, 0.5, 0.9]);
        assert!(
            sample_times(1e6, 50.0, 37)
                .unwrap_err()
                .contains("lower --rate")
        );
        assert!(sample_times(0.0, 50.0, 37).is_err());
    }
}
