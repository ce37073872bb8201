//! Physical validity of a loaded robot's inertias (docs/language.md, "Robots").
//!
//! Each URDF link's mass and inertia must be finite, and the mass not negative; then, once
//! fixed links are merged into their moving body (a tiny or singular link welded to a
//! heavier one is fine, e.g. anymal's `base` into its trunk), each body's inertia about its
//! centre of mass must be positive semi-definite with principal moments that satisfy the
//! triangle inequality, as any distribution of mass has; a body with rotational inertia has
//! mass. Point masses and thin rods (singular inertias) are accepted: they are physical, and
//! whether a joint moves any inertia at all is its own check.

use nalgebra::Matrix3;

use super::error::RobotError;
use super::model::Model;
use super::spatial::{Inertia, Mat3};

/// Relative slack of the semi-definite and triangle tests, against rounding in the file's
/// numbers and in merging.
const SLACK: f64 = 1e-6;

/// The link's own inertial, before merging: finite numbers and a mass that is not negative.
pub(super) fn link(link: &urdf_rs::Link, source: &str) -> Result<(), RobotError> {
    let i = &link.inertial;
    let mass = i.mass.value;
    if !mass.is_finite() || mass < 0.0 {
        return Err(RobotError::new(format!(
            "`{source}`: link `{}` has mass {mass}; a mass is a finite number >= 0",
            link.name
        )));
    }
    let t = &i.inertia;
    let numbers = [t.ixx, t.ixy, t.ixz, t.iyy, t.iyz, t.izz];
    let pose = i.origin.xyz.0.iter().chain(&i.origin.rpy.0);
    if !numbers.iter().chain(pose).all(|x| x.is_finite()) {
        return Err(RobotError::new(format!(
            "`{source}`: link `{}` has an inertia or inertial origin that is not finite",
            link.name
        )));
    }
    Ok(())
}

/// Each body's inertia, fixed links merged, about its centre of mass.
pub(super) fn bodies(model: &Model, source: &str) -> Result<(), RobotError> {
    for body in &model.bodies {
        let why = match body_defect(&body.inertia) {
            Some(why) => why,
            None => continue,
        };
        return Err(RobotError::new(format!(
            "`{source}`: link `{}` (with the links fixed to it) {why}",
            body.link
        )));
    }
    Ok(())
}

fn body_defect(inertia: &Inertia<f64>) -> Option<String> {
    let m = inertia.mass;
    let rotational = Matrix3::from_fn(|a, b| inertia.rotational.0[a][b]);
    if m <= 0.0 {
        let scale = rotational.abs().max();
        return (scale > 0.0).then(|| "has rotational inertia but no mass".to_string());
    }
    // About the centre of mass c = h / m: I_c = I_o + m [c]x [c]x.
    let c = inertia.first_moment.scale(1.0 / m);
    let s = Mat3::skew(&c);
    let ss = s.mul_mat(&s);
    let about_com = rotational + Matrix3::from_fn(|a, b| m * ss.0[a][b]);
    let mut moments: Vec<f64> = about_com.symmetric_eigenvalues().iter().copied().collect();
    moments.sort_by(f64::total_cmp);
    let (a, b, c) = (moments[0], moments[1], moments[2]);
    let tol = SLACK * (a.abs() + b.abs() + c.abs()).max(f64::MIN_POSITIVE);
    let listed = format!("{a:.6e}, {b:.6e}, {c:.6e}");
    if a < -tol {
        Some(format!(
            "has an inertia about its centre of mass that is not positive semi-definite \
             (principal moments {listed})"
        ))
    } else if a + b < c - tol {
        Some(format!(
            "has principal moments of inertia {listed}, which break the triangle \
             inequality (the two smaller must add up to at least the largest)"
        ))
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::spatial::Vec3;

    fn body(mass: f64, moments: [f64; 3], com: [f64; 3]) -> Inertia<f64> {
        let i_c = Mat3([
            [moments[0], 0.0, 0.0],
            [0.0, moments[1], 0.0],
            [0.0, 0.0, moments[2]],
        ]);
        Inertia::from_com(mass, Vec3(com), i_c)
    }

    #[test]
    fn physical_inertias_pass_wherever_the_centre_of_mass_is() {
        assert_eq!(
            body_defect(&body(2.0, [0.3, 0.4, 0.5], [0.5, -1.0, 2.0])),
            None
        );
        // A point mass and a thin rod are singular but physical.
        assert_eq!(body_defect(&body(2.0, [0.0; 3], [0.0, 0.0, -1.0])), None);
        assert_eq!(
            body_defect(&body(1.0, [0.1, 0.1, 0.0], [1.0, 0.0, 0.0])),
            None
        );
        assert_eq!(body_defect(&Inertia::zero()), None);
    }

    #[test]
    fn unphysical_inertias_say_what_is_wrong() {
        let d = body_defect(&body(1.0, [1.0, 1.0, 3.0], [0.2, 0.0, 0.0])).unwrap();
        assert!(d.contains("triangle inequality"), "{d}");
        let d = body_defect(&body(1.0, [-0.1, 1.0, 1.0], [0.0, 0.3, 0.0])).unwrap();
        assert!(d.contains("not positive semi-definite"), "{d}");
        let d = body_defect(&body(0.0, [1.0, 1.0, 1.0], [0.0; 3])).unwrap();
        assert!(d.contains("no mass"), "{d}");
    }
}
