//! The floating base in the paper's coordinates (eq. 1) and its relation to the
//! body-velocity coordinates the algorithms use.
//!
//! * q = [p; psi; q_j] (nq = nv): p the world position of the base origin, psi the
//!   modified Rodrigues parameters (MRP) of R = world_R_base, q_j the joints.
//! * v = [p_dot; omega; q_j_dot]: p_dot in **world** axes, omega in **base** axes
//!   (R_dot = R [omega]x).
//! * The algorithms (and Pinocchio) take nu = [R^T p_dot; omega; q_j_dot] instead; use
//!   [`body_velocity`] and [`body_acceleration`] to convert.
//!
//! MRP: with the unit quaternion (x, y, z, w) of R, psi = (x, y, z) / (1 + w), i.e.
//! psi = e tan(theta / 4). The set is singular at theta = 360 deg. The *shadow set*
//! psi_s = -psi / |psi|^2 describes the same rotation; switching to it whenever
//! |psi| > 1 keeps |psi| <= 1 (theta <= 180 deg). brace never switches inside a model
//! function (that would make q jump in an optimisation); [`mrp_from_quaternion`] returns
//! the |psi| <= 1 member and [`mrp_shadow`] is there for callers that re-centre.

use super::kinematics::Configuration;
use super::model::Model;
use super::spatial::{Mat3, Transform, Vec3};
use crate::scalar::Scalar;

/// `R = I + (8 S^2 + 4 (1 - s^2) S) / (1 + s^2)^2` with `S = [psi]x`, `s^2 = psi'psi`.
pub fn rotation_from_mrp<S: Scalar>(psi: &Vec3<S>) -> Mat3<S> {
    let s2 = psi.dot(psi);
    let sk = Mat3::skew(psi);
    let sk2 = sk.mul_mat(&sk);
    let d = S::one() + s2;
    let inv = S::one() / (d * d);
    let c1 = inv * 8.0;
    let c2 = (S::one() - s2) * inv * 4.0;
    let mut r = Mat3::identity();
    for i in 0..3 {
        for j in 0..3 {
            r.0[i][j] += sk2.0[i][j] * c1 + sk.0[i][j] * c2;
        }
    }
    r
}

/// Rotation matrix of a unit quaternion (x, y, z, w).
pub fn rotation_from_quaternion<S: Scalar>(q: [S; 4]) -> Mat3<S> {
    let [x, y, z, w] = q;
    let two = 2.0;
    let o = S::one();
    Mat3([
        [
            o - (y * y + z * z) * two,
            (x * y - z * w) * two,
            (x * z + y * w) * two,
        ],
        [
            (x * y + z * w) * two,
            o - (x * x + z * z) * two,
            (y * z - x * w) * two,
        ],
        [
            (x * z - y * w) * two,
            (y * z + x * w) * two,
            o - (x * x + y * y) * two,
        ],
    ])
}

/// MRP of a unit quaternion (x, y, z, w); q and -q are the same rotation, and the one
/// with w >= 0 is used so that |psi| <= 1.
pub fn mrp_from_quaternion(q: [f64; 4]) -> [f64; 3] {
    let [x, y, z, w] = if q[3] < 0.0 { q.map(|c| -c) } else { q };
    let d = 1.0 + w;
    [x / d, y / d, z / d]
}

/// Unit quaternion (x, y, z, w) of an MRP: w = (1 - s^2)/(1 + s^2), xyz = 2 psi/(1 + s^2).
pub fn quaternion_from_mrp<S: Scalar>(psi: &Vec3<S>) -> [S; 4] {
    let s2 = psi.dot(psi);
    let inv = S::one() / (S::one() + s2);
    let [x, y, z] = psi.0;
    [
        x * inv * 2.0,
        y * inv * 2.0,
        z * inv * 2.0,
        (S::one() - s2) * inv,
    ]
}

/// The shadow MRP -psi / |psi|^2 (same rotation; |psi_s| = 1 / |psi|). Undefined at 0.
pub fn mrp_shadow(psi: [f64; 3]) -> [f64; 3] {
    let s2 = psi[0] * psi[0] + psi[1] * psi[1] + psi[2] * psi[2];
    psi.map(|c| -c / s2)
}

/// MRP kinematics: psi_dot = 1/4 [(1 - s^2) omega + 2 psi x omega + 2 psi (psi'omega)],
/// omega in base axes.
pub fn mrp_rate<S: Scalar>(psi: &Vec3<S>, omega: &Vec3<S>) -> Vec3<S> {
    let s2 = psi.dot(psi);
    let a = omega.scale(S::one() - s2);
    let b = psi.cross(omega).scale_f64(2.0);
    let c = psi.scale(psi.dot(omega) * 2.0);
    (a + b + c).scale_f64(0.25)
}

impl Model {
    /// The configuration described by q (dim nq): [p; psi; joints] for a floating base,
    /// the joints for a fixed one. Panics on a wrong length (callers check user input).
    pub fn configuration<S: Scalar>(&self, q: &[S]) -> Configuration<S> {
        assert_eq!(q.len(), self.nq(), "q must have dim nq");
        if self.base_dofs() == 6 {
            let psi = Vec3([q[3], q[4], q[5]]);
            Configuration {
                base: Transform {
                    rotation: rotation_from_mrp(&psi),
                    translation: Vec3([q[0], q[1], q[2]]),
                },
                joints: q[6..].to_vec(),
            }
        } else {
            Configuration {
                base: Transform::identity(),
                joints: q.to_vec(),
            }
        }
    }

    /// dq/dt for the paper's v (both dim nv): [p_dot; psi_dot(psi, omega); q_j_dot].
    pub fn qdot<S: Scalar>(&self, q: &[S], v: &[S]) -> Vec<S> {
        assert!(
            q.len() == self.nq() && v.len() == self.nv(),
            "qdot: q, v must have dims nq, nv"
        );
        let mut dq = v.to_vec();
        if self.base_dofs() == 6 {
            let rate = mrp_rate(&Vec3([q[3], q[4], q[5]]), &Vec3([v[3], v[4], v[5]]));
            dq[3..6].copy_from_slice(&rate.0);
        }
        dq
    }
}

/// nu = [R^T p_dot; omega; q_j_dot] from the paper's v and the base rotation R (for a
/// fixed base nu = v).
pub fn body_velocity<S: Scalar>(model: &Model, rotation: &Mat3<S>, v: &[S]) -> Vec<S> {
    let mut nu = v.to_vec();
    if model.base_dofs() == 0 {
        return nu;
    }
    let lin = rotation.tr_mul_vec(&Vec3([v[0], v[1], v[2]]));
    nu[0..3].copy_from_slice(&lin.0);
    nu
}

/// The acceleration in body coordinates from the paper's dv/dt: linear part
/// R^T p_ddot - omega x (R^T p_dot), the rest unchanged.
pub fn body_acceleration<S: Scalar>(
    model: &Model,
    rotation: &Mat3<S>,
    v: &[S],
    dv: &[S],
) -> Vec<S> {
    let mut alpha = dv.to_vec();
    if model.base_dofs() == 0 {
        return alpha;
    }
    let lin_local = rotation.tr_mul_vec(&Vec3([v[0], v[1], v[2]]));
    let omega = Vec3([v[3], v[4], v[5]]);
    let lin = rotation.tr_mul_vec(&Vec3([dv[0], dv[1], dv[2]])) - omega.cross(&lin_local);
    alpha[0..3].copy_from_slice(&lin.0);
    alpha
}

// ---------------------------------------------------------------------------------------
// Dynamics in the paper's coordinates (eq. 1, 2).
//
// With T(q) = blockdiag(R^T, I, I) the body velocity is nu = T v, and
// alpha = T v_dot + T_dot v (see [`body_acceleration`]). Multiplying the body-coordinate
// equations of motion by T^T gives eq. 2 in the paper's coordinates:
//   M_p = T^T M T,   h_p = T^T (M T_dot v + h(nu)),   J_p = J T,
// and T^T [0; tau] = [0; tau], so the actuation is unchanged. The first three rows of a
// generalised force become the base force in world axes. For a fixed base T = I.

/// Left-multiplies the base-linear rows (0..3) of a generalised force by R (T^T f).
fn rotate_base_rows<S: Scalar>(rotation: &Mat3<S>, f: &mut [S]) {
    let lin = rotation.mul_vec(&Vec3([f[0], f[1], f[2]]));
    f[0..3].copy_from_slice(&lin.0);
}

/// eq. 2's left side M(q) v_dot + h(q, v) in the paper's coordinates: q, v, v_dot of
/// dims nq, nv, nv (q = [p; psi; joints], v = [p_dot world; omega base; joint rates]).
pub fn rnea_mrp<S: Scalar>(model: &Model, q: &[S], v: &[S], v_dot: &[S]) -> Vec<S> {
    let config = model.configuration(q);
    if model.base_dofs() == 0 {
        return super::dynamics::rnea(model, &config, v, v_dot);
    }
    let r = config.base.rotation;
    let nu = body_velocity(model, &r, v);
    let alpha = body_acceleration(model, &r, v, v_dot);
    let mut tau = super::dynamics::rnea(model, &config, &nu, &alpha);
    rotate_base_rows(&r, &mut tau);
    tau
}

/// h(q, v) in the paper's coordinates (Coriolis, centrifugal and gravity terms).
pub fn bias_mrp<S: Scalar>(model: &Model, q: &[S], v: &[S]) -> Vec<S> {
    let zero = vec![S::zero(); model.nv()];
    rnea_mrp(model, q, v, &zero)
}

/// g(q) in the paper's coordinates.
pub fn gravity_mrp<S: Scalar>(model: &Model, q: &[S]) -> Vec<S> {
    let zero = vec![S::zero(); model.nv()];
    rnea_mrp(model, q, &zero, &zero)
}

/// M(q) in the paper's coordinates, T^T M T (rows, nv x nv).
pub fn mass_matrix_mrp<S: Scalar>(model: &Model, q: &[S]) -> Vec<Vec<S>> {
    let config = model.configuration(q);
    let mut m = super::dynamics::mass_matrix(model, &config);
    if model.base_dofs() == 6 {
        let r = config.base.rotation;
        for row in m.iter_mut() {
            // M T: columns 0..3 times R^T, i.e. each row's base-linear part times R^T.
            let x = r.mul_vec(&Vec3([row[0], row[1], row[2]]));
            row[0..3].copy_from_slice(&x.0);
        }
        // Column `j` of the matrix: rows 0..3 of it.
        #[allow(clippy::needless_range_loop)]
        for j in 0..m.len() {
            let x = r.mul_vec(&Vec3([m[0][j], m[1][j], m[2][j]]));
            for i in 0..3 {
                m[i][j] = x.0[i];
            }
        }
    }
    m
}

/// Frame Jacobian (6 x nv, world-aligned: linear then angular rows) whose columns
/// multiply the paper's v, J T.
pub fn frame_jacobian_mrp<S: Scalar>(model: &Model, q: &[S], frame: usize) -> Vec<Vec<S>> {
    let config = model.configuration(q);
    let mut ws = super::kinematics::Workspace::new(model);
    super::kinematics::forward_kinematics(model, &mut ws, &config);
    let mut jac = super::kinematics::frame_jacobian_lwa(model, &ws, frame);
    if model.base_dofs() == 6 {
        let r = config.base.rotation;
        for row in jac.iter_mut() {
            let x = r.mul_vec(&Vec3([row[0], row[1], row[2]]));
            row[0..3].copy_from_slice(&x.0);
        }
    }
    jac
}
