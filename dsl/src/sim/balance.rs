//! Static balance at a posture (std.legged's `balance_tau`, computed in Rust): the
//! contact forces of least norm that carry the base's share of gravity, and the joint
//! torques that carry the rest. The feed-forward torque of a robot held at a posture.

use crate::robot::{Model, frame_jacobian_mrp, gravity_mrp};

/// Joint torques (brace's joint order) holding `q` at rest on point contacts at `frames`.
pub fn static_balance_torques(
    robot: &Model,
    q: &[f64],
    frames: &[usize],
) -> Result<Vec<f64>, String> {
    let nv = robot.nv();
    let g = gravity_mrp(robot, q);
    // Jc: 3 rows per contact (world axes), nv columns.
    let rows: Vec<Vec<f64>> = frames
        .iter()
        .flat_map(|&f| frame_jacobian_mrp(robot, q, f).into_iter().take(3))
        .collect();
    let jc = nalgebra::DMatrix::from_fn(rows.len(), nv, |i, j| rows[i][j]);
    let jb = jc.columns(0, 6).into_owned();
    let g_base = nalgebra::DVector::from_fn(6, |i, _| g[i]);
    let normal = jb.transpose() * &jb;
    let y = normal
        .lu()
        .solve(&g_base)
        .ok_or("the contacts cannot carry the base (their base Jacobian is singular)")?;
    let lambda = &jb * y;
    let rest = nalgebra::DVector::from_vec(g) - jc.transpose() * lambda;
    Ok(rest.iter().skip(6).copied().collect())
}
