//! MJCF from brace's own robot model: the bodies, joints and merged inertias brace's
//! dynamics uses, written with full precision (`{}` of an f64 round-trips), so MuJoCo
//! simulates the robot the plan was made for rather than its import of the URDF (which
//! rounds to 6 digits, fuses frames and needs `balanceinertia`).
//!
//! What is added: a free joint on the base; a sphere at each contact frame (the only robot
//! geoms: the plans have no collision constraints); a motor per actuated joint (torque,
//! clamped at the URDF's effort limit); and the terrain, a box per stationary contact
//! whose face passes through the contact point with the contact's normal. Collisions are
//! filtered to feet against terrain by contype/conaffinity bits.

use std::fmt::Write;

use super::settings::ContactSettings;
use super::terrain::StationaryContact;
use crate::robot::spatial::{Mat3, Vec3};
use crate::robot::{BaseKind, JointKind, Model, frame_rotation};

/// Half extents of a terrain box: in-plane (m) and thickness (m).
const TERRAIN_HALF_SIDE: f64 = 0.25;
const TERRAIN_HALF_THICKNESS: f64 = 0.05;
/// contype/conaffinity bits: feet collide with terrain only.
const FOOT_BITS: (u32, u32) = (1, 2);
const TERRAIN_BITS: (u32, u32) = (2, 1);

/// The MJCF of `robot` standing on `contacts`' terrain. `q0` (brace coordinates) places
/// the base and orients each foot sphere: its centre sits `foot_radius` from the contact
/// frame along the surface normal as seen from the foot at `q0`, so that at `q0` the
/// sphere touches the surface exactly at the planned contact point.
pub fn write_mjcf(
    robot: &Model,
    contacts: &[StationaryContact],
    q0: &[f64],
    settings: &ContactSettings,
) -> Result<String, String> {
    if robot.base != BaseKind::FloatingMrp {
        return Err("simulating needs a floating-base robot (`base = floating_mrp`)".into());
    }
    if q0.len() != robot.nq() {
        return Err(format!(
            "the initial configuration has {} entries, the robot {}",
            q0.len(),
            robot.nq()
        ));
    }
    let config = robot.configuration(q0);
    // Foot spheres per body: (body, centre in body frame, contact index).
    let mut spheres: Vec<(usize, [f64; 3], usize)> = Vec::new();
    for (k, contact) in contacts.iter().enumerate() {
        let frame = robot.frame_index(&contact.frame).ok_or_else(|| {
            format!(
                "the robot has no frame `{}` (a contact of the plan)",
                contact.frame
            )
        })?;
        let f = &robot.frames[frame];
        // The normal in the contact frame's axes at q0, then in its body's.
        let world_r_frame = frame_rotation(robot, &config, frame);
        let n_frame = world_r_frame.tr_mul_vec(&Vec3(contact.normal));
        let offset = f
            .placement
            .rotation
            .mul_vec(&n_frame.scale(settings.foot_radius));
        let centre = f.placement.translation + offset;
        spheres.push((f.body, centre.0, k));
    }

    let mut x = String::new();
    let s = settings;
    let g = robot.gravity;
    let _ = writeln!(x, "<mujoco model=\"{}\">", escape(&robot.name));
    let _ = writeln!(x, "  <compiler angle=\"radian\"/>");
    let _ = writeln!(
        x,
        "  <option timestep=\"{}\" gravity=\"{} {} {}\" cone=\"{}\" impratio=\"{}\" integrator=\"Euler\"/>",
        s.timestep, g[0], g[1], g[2], s.cone, s.impratio
    );
    let _ = writeln!(x, "  <size njmax=\"500\" nconmax=\"100\"/>");
    let _ = writeln!(x, "  <worldbody>");
    for (k, c) in contacts.iter().enumerate() {
        let quat = quaternion_z_to(c.normal);
        let centre: [f64; 3] =
            std::array::from_fn(|i| c.point[i] - TERRAIN_HALF_THICKNESS * c.normal[i]);
        let _ = writeln!(
            x,
            "    <geom name=\"terrain_{k}\" type=\"box\" size=\"{h} {h} {t}\" pos=\"{} {} {}\" quat=\"{} {} {} {}\" friction=\"{} 0 0\" condim=\"3\" contype=\"{}\" conaffinity=\"{}\" solref=\"{} {}\" solimp=\"{} {} {} {} {}\"/>",
            centre[0],
            centre[1],
            centre[2],
            quat[0],
            quat[1],
            quat[2],
            quat[3],
            c.mu,
            TERRAIN_BITS.0,
            TERRAIN_BITS.1,
            s.solref[0],
            s.solref[1],
            s.solimp[0],
            s.solimp[1],
            s.solimp[2],
            s.solimp[3],
            s.solimp[4],
            h = TERRAIN_HALF_SIDE,
            t = TERRAIN_HALF_THICKNESS,
        );
    }
    write_body(&mut x, robot, 0, q0, &spheres, contacts, settings, 2)?;
    let _ = writeln!(x, "  </worldbody>");
    let _ = writeln!(x, "  <actuator>");
    for body in &robot.bodies[1..] {
        let name = escape(&body.joint_name);
        let effort = body.limits.map_or(f64::INFINITY, |l| l.effort);
        if effort.is_finite() && effort > 0.0 {
            let _ = writeln!(
                x,
                "    <motor name=\"{name}\" joint=\"{name}\" gear=\"1\" ctrllimited=\"true\" ctrlrange=\"{} {effort}\"/>",
                -effort
            );
        } else {
            let _ = writeln!(
                x,
                "    <motor name=\"{name}\" joint=\"{name}\" gear=\"1\"/>"
            );
        }
    }
    let _ = writeln!(x, "  </actuator>");
    let _ = writeln!(x, "</mujoco>");
    Ok(x)
}

#[allow(clippy::too_many_arguments)]
fn write_body(
    x: &mut String,
    robot: &Model,
    index: usize,
    q0: &[f64],
    spheres: &[(usize, [f64; 3], usize)],
    contacts: &[StationaryContact],
    settings: &ContactSettings,
    depth: usize,
) -> Result<(), String> {
    let body = &robot.bodies[index];
    let pad = " ".repeat(2 * depth);
    let (pos, quat) = if index == 0 {
        let config = robot.configuration(q0);
        (config.base.translation.0, quaternion(&config.base.rotation))
    } else {
        (
            body.placement.translation.0,
            quaternion(&body.placement.rotation),
        )
    };
    let _ = writeln!(
        x,
        "{pad}<body name=\"{}\" pos=\"{} {} {}\" quat=\"{} {} {} {}\">",
        escape(&body.link),
        pos[0],
        pos[1],
        pos[2],
        quat[0],
        quat[1],
        quat[2],
        quat[3]
    );
    match body.joint {
        None => {
            let _ = writeln!(
                x,
                "{pad}  <freejoint name=\"{}\"/>",
                escape(&body.joint_name)
            );
        }
        Some(JointKind::Revolute { axis }) | Some(JointKind::Prismatic { axis }) => {
            let kind = if matches!(body.joint, Some(JointKind::Revolute { .. })) {
                "hinge"
            } else {
                "slide"
            };
            let _ = writeln!(
                x,
                "{pad}  <joint name=\"{}\" type=\"{kind}\" axis=\"{} {} {}\" pos=\"0 0 0\" limited=\"false\"/>",
                escape(&body.joint_name),
                axis[0],
                axis[1],
                axis[2]
            );
        }
    }
    let inertia = &body.inertia;
    let m = inertia.mass;
    if m <= 0.0 {
        return Err(format!(
            "body `{}` has no mass: MuJoCo needs a mass on every moving body",
            body.link
        ));
    }
    let c = inertia.first_moment.scale(1.0 / m);
    // I_c = I_o + m [c]x [c]x (the inverse of Inertia::from_com).
    let sc = Mat3::skew(&c);
    let scsc = sc.mul_mat(&sc);
    let i_c: [[f64; 3]; 3] = std::array::from_fn(|a| {
        std::array::from_fn(|b| inertia.rotational.0[a][b] + m * scsc.0[a][b])
    });
    let (principal, axes) = principal_axes(i_c);
    if principal.iter().any(|&d| d <= 0.0) {
        return Err(format!(
            "body `{}` has an inertia that is not positive definite (principal moments {principal:?})",
            body.link
        ));
    }
    let iquat = quaternion(&axes);
    let _ = writeln!(
        x,
        "{pad}  <inertial pos=\"{} {} {}\" quat=\"{} {} {} {}\" mass=\"{m}\" diaginertia=\"{} {} {}\"/>",
        c.0[0],
        c.0[1],
        c.0[2],
        iquat[0],
        iquat[1],
        iquat[2],
        iquat[3],
        principal[0],
        principal[1],
        principal[2]
    );
    for &(_, centre, k) in spheres.iter().filter(|s| s.0 == index) {
        let _ = writeln!(
            x,
            "{pad}  <geom name=\"foot_{}\" type=\"sphere\" size=\"{}\" pos=\"{} {} {}\" friction=\"0 0 0\" condim=\"3\" contype=\"{}\" conaffinity=\"{}\" solref=\"{} {}\" solimp=\"{} {} {} {} {}\"/>",
            escape(&contacts[k].frame),
            settings.foot_radius,
            centre[0],
            centre[1],
            centre[2],
            FOOT_BITS.0,
            FOOT_BITS.1,
            settings.solref[0],
            settings.solref[1],
            settings.solimp[0],
            settings.solimp[1],
            settings.solimp[2],
            settings.solimp[3],
            settings.solimp[4],
        );
    }
    for child in (index + 1..robot.bodies.len()).filter(|&b| robot.bodies[b].parent == Some(index))
    {
        write_body(x, robot, child, q0, spheres, contacts, settings, depth + 1)?;
    }
    let _ = writeln!(x, "{pad}</body>");
    Ok(())
}

/// Principal moments and axes (columns, a proper rotation) of a symmetric inertia, in
/// f64 with nalgebra's eigensolver: MuJoCo's own diagonalisation of `fullinertia` is
/// accurate to about 1e-7 only, which shows in the mass matrix.
fn principal_axes(i: [[f64; 3]; 3]) -> ([f64; 3], Mat3<f64>) {
    let m = nalgebra::Matrix3::from_fn(|a, b| i[a][b]);
    let eigen = nalgebra::SymmetricEigen::new(m);
    let mut axes = eigen.eigenvectors;
    if axes.determinant() < 0.0 {
        axes.column_mut(2).neg_mut();
    }
    let r = Mat3(std::array::from_fn(|a| {
        std::array::from_fn(|b| axes[(a, b)])
    }));
    (std::array::from_fn(|k| eigen.eigenvalues[k]), r)
}

/// The unit quaternion `[w, x, y, z]` of a rotation matrix (Shepperd's method: the
/// largest of the four candidates, for accuracy).
pub fn quaternion(r: &Mat3<f64>) -> [f64; 4] {
    let m = &r.0;
    let trace = m[0][0] + m[1][1] + m[2][2];
    let q = if trace > m[0][0].max(m[1][1]).max(m[2][2]) {
        let s = (1.0 + trace).sqrt() * 2.0;
        [
            0.25 * s,
            (m[2][1] - m[1][2]) / s,
            (m[0][2] - m[2][0]) / s,
            (m[1][0] - m[0][1]) / s,
        ]
    } else if m[0][0] >= m[1][1] && m[0][0] >= m[2][2] {
        let s = (1.0 + m[0][0] - m[1][1] - m[2][2]).sqrt() * 2.0;
        [
            (m[2][1] - m[1][2]) / s,
            0.25 * s,
            (m[0][1] + m[1][0]) / s,
            (m[0][2] + m[2][0]) / s,
        ]
    } else if m[1][1] >= m[2][2] {
        let s = (1.0 + m[1][1] - m[0][0] - m[2][2]).sqrt() * 2.0;
        [
            (m[0][2] - m[2][0]) / s,
            (m[0][1] + m[1][0]) / s,
            0.25 * s,
            (m[1][2] + m[2][1]) / s,
        ]
    } else {
        let s = (1.0 + m[2][2] - m[0][0] - m[1][1]).sqrt() * 2.0;
        [
            (m[1][0] - m[0][1]) / s,
            (m[0][2] + m[2][0]) / s,
            (m[1][2] + m[2][1]) / s,
            0.25 * s,
        ]
    };
    let norm = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    let q = q.map(|v| v / norm);
    if q[0] < 0.0 { q.map(|v| -v) } else { q }
}

/// The rotation taking the z axis onto the unit vector `n` (shortest arc), `[w, x, y, z]`.
fn quaternion_z_to(n: [f64; 3]) -> [f64; 4] {
    // q = (1 + z.n, z x n) normalised; z x n = (-n_y, n_x, 0).
    let w = 1.0 + n[2];
    if w < 1e-12 {
        return [0.0, 1.0, 0.0, 0.0]; // n = -z: half a turn about x
    }
    let q = [w, -n[1], n[0], 0.0];
    let norm = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    q.map(|v| v / norm)
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('"', "&quot;")
        .replace('<', "&lt;")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::rotation_from_quaternion;

    #[test]
    fn quaternions_round_trip_through_rotations() {
        for q in [
            [1.0, 0.0, 0.0, 0.0],
            [0.0, 1.0, 0.0, 0.0],
            [0.1, 0.0, -0.995, 0.0],
            [0.5, 0.5, -0.5, 0.5],
            [0.3, 0.1, 0.2, -0.927],
        ] {
            let norm = q.iter().map(|v: &f64| v * v).sum::<f64>().sqrt();
            let q: [f64; 4] = q.map(|v| v / norm);
            // rotation_from_quaternion takes (x, y, z, w).
            let r = rotation_from_quaternion([q[1], q[2], q[3], q[0]]);
            let back = quaternion(&r);
            let sign = if q[0] < 0.0 { -1.0 } else { 1.0 };
            for k in 0..4 {
                assert!((back[k] - sign * q[k]).abs() < 1e-12, "{q:?} -> {back:?}");
            }
        }
    }

    #[test]
    fn z_goes_to_the_normal() {
        for n in [
            [0.0, 0.0, 1.0],
            [0.0, 0.0, -1.0],
            [-0.342, 0.0, 0.9397],
            [0.6, 0.0, 0.8],
        ] {
            let norm: f64 = n[0] * n[0] + n[1] * n[1] + n[2] * n[2];
            let n: [f64; 3] = n.map(|v| v / norm.sqrt());
            let q = quaternion_z_to(n);
            let r = rotation_from_quaternion([q[1], q[2], q[3], q[0]]);
            for k in 0..3 {
                assert!((r.0[k][2] - n[k]).abs() < 1e-12, "{n:?}");
            }
        }
    }
}
