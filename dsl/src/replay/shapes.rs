//! The primitive shapes of a URDF's links (boxes, cylinders, capsules, spheres), which
//! the replay page draws; meshes are left out (the files are not shipped with the robot).

use serde_json::{Value, json};

use crate::robot::spatial::rpy_matrix;

/// Per URDF link, its name and its shapes as the page's JSON.
pub type LinkShapes = Vec<(String, Vec<Value>)>;

/// Per URDF link (by name), its shapes as the page's JSON: `{"type": "box", "size":
/// [x, y, z]}`, `{"type": "cylinder" | "capsule", "radius", "length"}` (along the link's
/// z axis, as URDF has it), `{"type": "sphere", "radius"}`, each with `origin`, its
/// pose in the link frame (`p`, and `q` a unit quaternion x, y, z, w). A link's visual
/// primitives if it has any, else its collision primitives. Also how many meshes were
/// left out.
pub fn link_shapes(urdf_text: &str) -> Result<(LinkShapes, usize), String> {
    let urdf =
        urdf_rs::read_from_string(urdf_text).map_err(|e| format!("not a valid URDF: {e}"))?;
    let mut meshes = 0;
    let mut out = Vec::new();
    for link in &urdf.links {
        let visual: Vec<_> = link
            .visual
            .iter()
            .map(|v| (&v.origin, &v.geometry))
            .collect();
        let collision: Vec<_> = link
            .collision
            .iter()
            .map(|c| (&c.origin, &c.geometry))
            .collect();
        let primitive = |g: &&urdf_rs::Geometry| !matches!(g, urdf_rs::Geometry::Mesh { .. });
        let chosen = if visual.iter().any(|(_, g)| primitive(g)) {
            visual
        } else {
            collision
        };
        let mut shapes = Vec::new();
        for (origin, geometry) in chosen {
            let mut shape = match geometry {
                urdf_rs::Geometry::Box { size } => json!({"type": "box", "size": size.0}),
                urdf_rs::Geometry::Cylinder { radius, length } => {
                    json!({"type": "cylinder", "radius": radius, "length": length})
                }
                urdf_rs::Geometry::Capsule { radius, length } => {
                    json!({"type": "capsule", "radius": radius, "length": length})
                }
                urdf_rs::Geometry::Sphere { radius } => json!({"type": "sphere", "radius": radius}),
                urdf_rs::Geometry::Mesh { .. } => {
                    meshes += 1;
                    continue;
                }
            };
            let r = rpy_matrix(origin.rpy.0);
            shape["origin"] = json!({"p": origin.xyz.0, "q": quaternion_from_rotation(&r.0)});
            shapes.push(shape);
        }
        out.push((link.name.clone(), shapes));
    }
    Ok((out, meshes))
}

/// The unit quaternion (x, y, z, w) of a rotation matrix, w >= 0 (Shepperd's method: the
/// largest of the four squares first, for accuracy near half turns).
pub fn quaternion_from_rotation(m: &[[f64; 3]; 3]) -> [f64; 4] {
    let trace = m[0][0] + m[1][1] + m[2][2];
    let q = if trace > 0.0 {
        let s = 2.0 * (1.0 + trace).sqrt();
        [
            (m[2][1] - m[1][2]) / s,
            (m[0][2] - m[2][0]) / s,
            (m[1][0] - m[0][1]) / s,
            s / 4.0,
        ]
    } else if m[0][0] > m[1][1] && m[0][0] > m[2][2] {
        let s = 2.0 * (1.0 + m[0][0] - m[1][1] - m[2][2]).sqrt();
        [
            s / 4.0,
            (m[0][1] + m[1][0]) / s,
            (m[0][2] + m[2][0]) / s,
            (m[2][1] - m[1][2]) / s,
        ]
    } else if m[1][1] > m[2][2] {
        let s = 2.0 * (1.0 + m[1][1] - m[0][0] - m[2][2]).sqrt();
        [
            (m[0][1] + m[1][0]) / s,
            s / 4.0,
            (m[1][2] + m[2][1]) / s,
            (m[0][2] - m[2][0]) / s,
        ]
    } else {
        let s = 2.0 * (1.0 + m[2][2] - m[0][0] - m[1][1]).sqrt();
        [
            (m[0][2] + m[2][0]) / s,
            (m[1][2] + m[2][1]) / s,
            s / 4.0,
            (m[1][0] - m[0][1]) / s,
        ]
    };
    let sign = if q[3] < 0.0 { -1.0 } else { 1.0 };
    let n = q.iter().map(|x| x * x).sum::<f64>().sqrt();
    q.map(|x| sign * x / n)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::rotation_from_quaternion;

    #[test]
    fn the_quaternion_gives_back_its_rotation_in_every_branch() {
        // One rotation per branch of the method: small, and half turns about x, y and z.
        for rpy in [
            [0.1, -0.2, 0.3],
            [3.1, 0.05, 0.02],
            [0.02, 3.1, -0.05],
            [0.05, 0.02, 3.1],
        ] {
            let m = rpy_matrix(rpy);
            let back = rotation_from_quaternion(quaternion_from_rotation(&m.0));
            for i in 0..3 {
                for j in 0..3 {
                    assert!((back.0[i][j] - m.0[i][j]).abs() < 1e-12, "{rpy:?}");
                }
            }
        }
    }
}
