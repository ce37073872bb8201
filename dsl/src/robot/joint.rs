//! One-dof joints in their own frame, with the model's constants kept as `f64` so that
//! products with structural zeros of the URDF (axes, placements, inertias) are skipped.
//! The skipping branches only on model constants, never on scalar values, so traced
//! scalars record the same operations whatever the state.

use super::model::{Body, JointKind};
use super::spatial::{Force, Inertia, Mat3, Motion, Transform, Vec3, axis_rotation};
use crate::scalar::Scalar;

/// `s * c` with a constant `c`, `None` when `c` is a structural zero.
#[inline]
fn term<S: Scalar>(s: S, c: f64) -> Option<S> {
    if c == 0.0 {
        None
    } else if c == 1.0 {
        Some(s)
    } else if c == -1.0 {
        Some(-s)
    } else {
        Some(s * c)
    }
}

/// Sum of `s_k * c_k`, skipping constant zeros.
#[inline]
fn dot_c<S: Scalar, const N: usize>(s: [S; N], c: [f64; N]) -> S {
    let mut acc: Option<S> = None;
    for k in 0..N {
        if let Some(t) = term(s[k], c[k]) {
            acc = Some(match acc {
                Some(a) => a + t,
                None => t,
            });
        }
    }
    acc.unwrap_or_else(S::zero)
}

/// `m v` for a constant matrix.
#[inline]
fn mat_c<S: Scalar>(m: &Mat3<f64>, v: &Vec3<S>) -> Vec3<S> {
    Vec3(std::array::from_fn(|r| dot_c(v.0, m.0[r])))
}

/// `c x v` for a constant vector.
#[inline]
fn cross_c<S: Scalar>(c: &Vec3<f64>, v: &Vec3<S>) -> Vec3<S> {
    let [c0, c1, c2] = c.0;
    let [v0, v1, v2] = v.0;
    Vec3([
        dot_c([v2, v1], [c1, -c2]),
        dot_c([v0, v2], [c2, -c0]),
        dot_c([v1, v0], [c0, -c1]),
    ])
}

/// `I m`: momentum of a constant inertia moving with twist `m` (see
/// [`Inertia::mul_motion`]).
#[inline]
pub(crate) fn inertia_times<S: Scalar>(i: &Inertia<f64>, m: &Motion<S>) -> Force<S> {
    let force = m.linear.scale_f64(i.mass) - cross_c(&i.first_moment, &m.angular);
    let torque = mat_c(&i.rotational, &m.angular) + cross_c(&i.first_moment, &m.linear);
    Force { force, torque }
}

/// Columns of `r * rot` where `rot` is an elementary rotation by (s, c) about a
/// coordinate axis: two columns mix, the third stays.
fn rotate_columns<S: Scalar>(r: &Mat3<f64>, a: usize, b: usize, s: S, c: S) -> Mat3<S> {
    // (r rot)[:, a] = c r[:, a] + s r[:, b];  (r rot)[:, b] = -s r[:, a] + c r[:, b].
    let mut out = Mat3::<S>::zero();
    for row in 0..3 {
        let (ra, rb) = (r.0[row][a], r.0[row][b]);
        out.0[row][a] = dot_c([c, s], [ra, rb]);
        out.0[row][b] = dot_c([c, s], [rb, -ra]);
        let k = 3 - a - b;
        out.0[row][k] = S::from_f64(r.0[row][k]);
    }
    out
}

/// Parent body frame <- body frame at joint position `q`: the joint placement followed
/// by the joint's own motion.
pub(crate) fn local_placement<S: Scalar>(body: &Body, q: S) -> Transform<S> {
    let p = &body.placement;
    let translation = Vec3::from_f64(p.translation.0);
    match body.joint.expect("non-root bodies have a joint") {
        JointKind::Revolute { axis } => {
            let (s, c) = (q.sin(), q.cos());
            let rotation = match axis {
                // Rx mixes columns 1, 2; Ry mixes 2, 0; Rz mixes 0, 1.
                [1.0, 0.0, 0.0] => rotate_columns(&p.rotation, 1, 2, s, c),
                [0.0, 1.0, 0.0] => rotate_columns(&p.rotation, 2, 0, s, c),
                [0.0, 0.0, 1.0] => rotate_columns(&p.rotation, 0, 1, s, c),
                _ => Mat3::from_f64(p.rotation.0).mul_mat(&axis_rotation(axis, s, c)),
            };
            Transform {
                rotation,
                translation,
            }
        }
        JointKind::Prismatic { axis } => {
            let shift = p.rotation.mul_vec(&Vec3(axis));
            Transform {
                rotation: Mat3::from_f64(p.rotation.0),
                translation: translation
                    + Vec3(shift.0.map(|d| term(q, d).unwrap_or_else(S::zero))),
            }
        }
    }
}

/// The joint twist `S x` in the body frame for joint velocity `x`.
#[inline]
pub(crate) fn subspace_times<S: Scalar>(kind: &JointKind, x: S) -> Motion<S> {
    let along = |axis: [f64; 3]| Vec3(axis.map(|d| term(x, d).unwrap_or_else(S::zero)));
    match *kind {
        JointKind::Revolute { axis } => Motion {
            linear: Vec3::zero(),
            angular: along(axis),
        },
        JointKind::Prismatic { axis } => Motion {
            linear: along(axis),
            angular: Vec3::zero(),
        },
    }
}

/// `S' f`: the generalised force of a body-frame wrench on the joint.
#[inline]
pub(crate) fn subspace_dot<S: Scalar>(kind: &JointKind, f: &Force<S>) -> S {
    match *kind {
        JointKind::Revolute { axis } => dot_c(f.torque.0, axis),
        JointKind::Prismatic { axis } => dot_c(f.force.0, axis),
    }
}
