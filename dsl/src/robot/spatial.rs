//! Small spatial-algebra types over any [`Scalar`]: 3-vectors, 3x3 matrices, rigid
//! transforms, twists (motions), wrenches (forces) and spatial inertias.
//!
//! Conventions follow Pinocchio: a motion is `(linear, angular)`, a force is
//! `(force, torque)`; a transform `(R, p)` maps child coordinates to parent coordinates,
//! `x_parent = R x_child + p`. Written by hand (not nalgebra) so that traced graph nodes,
//! which are only `Scalar`, can flow through the same code.

use crate::scalar::Scalar;
use std::ops::{Add, AddAssign, Neg, Sub};

/// A 3-vector.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Vec3<S>(pub [S; 3]);

/// A 3x3 matrix, row major: `self.0[row][col]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mat3<S>(pub [[S; 3]; 3]);

impl<S: Scalar> Vec3<S> {
    pub fn new(x: S, y: S, z: S) -> Self {
        Vec3([x, y, z])
    }
    pub fn zero() -> Self {
        Vec3([S::zero(); 3])
    }
    pub fn from_f64(v: [f64; 3]) -> Self {
        Vec3(v.map(S::from_f64))
    }
    pub fn dot(&self, o: &Self) -> S {
        self.0[0] * o.0[0] + self.0[1] * o.0[1] + self.0[2] * o.0[2]
    }
    pub fn cross(&self, o: &Self) -> Self {
        let [a0, a1, a2] = self.0;
        let [b0, b1, b2] = o.0;
        Vec3([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])
    }
    pub fn scale(&self, s: S) -> Self {
        Vec3(self.0.map(|x| x * s))
    }
    pub fn scale_f64(&self, s: f64) -> Self {
        Vec3(self.0.map(|x| x * s))
    }
}

impl<S: Scalar> Add for Vec3<S> {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        Vec3([self.0[0] + o.0[0], self.0[1] + o.0[1], self.0[2] + o.0[2]])
    }
}
impl<S: Scalar> AddAssign for Vec3<S> {
    fn add_assign(&mut self, o: Self) {
        for k in 0..3 {
            self.0[k] += o.0[k];
        }
    }
}
impl<S: Scalar> Sub for Vec3<S> {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        Vec3([self.0[0] - o.0[0], self.0[1] - o.0[1], self.0[2] - o.0[2]])
    }
}
impl<S: Scalar> Neg for Vec3<S> {
    type Output = Self;
    fn neg(self) -> Self {
        Vec3(self.0.map(|x| -x))
    }
}

impl<S: Scalar> Mat3<S> {
    pub fn identity() -> Self {
        let (o, z) = (S::one(), S::zero());
        Mat3([[o, z, z], [z, o, z], [z, z, o]])
    }
    pub fn zero() -> Self {
        Mat3([[S::zero(); 3]; 3])
    }
    pub fn from_f64(m: [[f64; 3]; 3]) -> Self {
        Mat3(m.map(|row| row.map(S::from_f64)))
    }
    /// The skew matrix `[a]x` with `[a]x b = a x b`.
    pub fn skew(a: &Vec3<S>) -> Self {
        let z = S::zero();
        let [x, y, w] = a.0;
        Mat3([[z, -w, y], [w, z, -x], [-y, x, z]])
    }
    pub fn transpose(&self) -> Self {
        let m = &self.0;
        Mat3([
            [m[0][0], m[1][0], m[2][0]],
            [m[0][1], m[1][1], m[2][1]],
            [m[0][2], m[1][2], m[2][2]],
        ])
    }
    pub fn mul_vec(&self, v: &Vec3<S>) -> Vec3<S> {
        let m = &self.0;
        Vec3([
            m[0][0] * v.0[0] + m[0][1] * v.0[1] + m[0][2] * v.0[2],
            m[1][0] * v.0[0] + m[1][1] * v.0[1] + m[1][2] * v.0[2],
            m[2][0] * v.0[0] + m[2][1] * v.0[1] + m[2][2] * v.0[2],
        ])
    }
    /// `self^T v` without forming the transpose.
    pub fn tr_mul_vec(&self, v: &Vec3<S>) -> Vec3<S> {
        let m = &self.0;
        Vec3([
            m[0][0] * v.0[0] + m[1][0] * v.0[1] + m[2][0] * v.0[2],
            m[0][1] * v.0[0] + m[1][1] * v.0[1] + m[2][1] * v.0[2],
            m[0][2] * v.0[0] + m[1][2] * v.0[1] + m[2][2] * v.0[2],
        ])
    }
    pub fn mul_mat(&self, o: &Self) -> Self {
        let mut r = Self::zero();
        for i in 0..3 {
            for j in 0..3 {
                r.0[i][j] =
                    self.0[i][0] * o.0[0][j] + self.0[i][1] * o.0[1][j] + self.0[i][2] * o.0[2][j];
            }
        }
        r
    }
    pub fn column(&self, j: usize) -> Vec3<S> {
        Vec3([self.0[0][j], self.0[1][j], self.0[2][j]])
    }
    pub fn add(&self, o: &Self) -> Self {
        let mut r = *self;
        for i in 0..3 {
            for j in 0..3 {
                r.0[i][j] += o.0[i][j];
            }
        }
        r
    }
    pub fn scale(&self, s: S) -> Self {
        Mat3(self.0.map(|row| row.map(|x| x * s)))
    }
}

/// Rotation matrix from URDF roll-pitch-yaw: `R = Rz(yaw) Ry(pitch) Rx(roll)`.
pub fn rpy_matrix(rpy: [f64; 3]) -> Mat3<f64> {
    let (sr, cr) = rpy[0].sin_cos();
    let (sp, cp) = rpy[1].sin_cos();
    let (sy, cy) = rpy[2].sin_cos();
    Mat3([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])
}

/// Rotation by angle `(sin, cos)` about a constant unit `axis`. Coordinate axes get the
/// short closed forms (no multiplications by structural zeros).
pub fn axis_rotation<S: Scalar>(axis: [f64; 3], s: S, c: S) -> Mat3<S> {
    let (o, z) = (S::one(), S::zero());
    match axis {
        [1.0, 0.0, 0.0] => Mat3([[o, z, z], [z, c, -s], [z, s, c]]),
        [0.0, 1.0, 0.0] => Mat3([[c, z, s], [z, o, z], [-s, z, c]]),
        [0.0, 0.0, 1.0] => Mat3([[c, -s, z], [s, c, z], [z, z, o]]),
        [x, y, w] => {
            // Rodrigues: R = c I + s [a]x + (1 - c) a a^T.
            let t = o - c;
            let a = [x, y, w];
            let mut r = Mat3::zero();
            for i in 0..3 {
                for j in 0..3 {
                    r.0[i][j] = t * (a[i] * a[j]);
                }
                r.0[i][i] += c;
            }
            let sk = [[0.0, -w, y], [w, 0.0, -x], [-y, x, 0.0]];
            // Entry (i, j) of both matrices.
            #[allow(clippy::needless_range_loop)]
            for i in 0..3 {
                for j in 0..3 {
                    if sk[i][j] != 0.0 {
                        r.0[i][j] += s * sk[i][j];
                    }
                }
            }
            r
        }
    }
}

/// A rigid transform `(R, p)`: `x_parent = R x_child + p`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transform<S> {
    pub rotation: Mat3<S>,
    pub translation: Vec3<S>,
}

impl<S: Scalar> Transform<S> {
    pub fn identity() -> Self {
        Transform {
            rotation: Mat3::identity(),
            translation: Vec3::zero(),
        }
    }
    pub fn from_f64(t: &Transform<f64>) -> Self {
        Transform {
            rotation: Mat3::from_f64(t.rotation.0),
            translation: Vec3::from_f64(t.translation.0),
        }
    }
    /// `self * o`: first `o`, then `self`.
    pub fn compose(&self, o: &Self) -> Self {
        Transform {
            rotation: self.rotation.mul_mat(&o.rotation),
            translation: self.rotation.mul_vec(&o.translation) + self.translation,
        }
    }
    pub fn inverse(&self) -> Self {
        let rt = self.rotation.transpose();
        Transform {
            rotation: rt,
            translation: -rt.mul_vec(&self.translation),
        }
    }
    pub fn apply_point(&self, x: &Vec3<S>) -> Vec3<S> {
        self.rotation.mul_vec(x) + self.translation
    }
    /// A motion given in child coordinates, expressed in parent coordinates.
    pub fn act_motion(&self, m: &Motion<S>) -> Motion<S> {
        let angular = self.rotation.mul_vec(&m.angular);
        let linear = self.rotation.mul_vec(&m.linear) + self.translation.cross(&angular);
        Motion { linear, angular }
    }
    /// A motion given in parent coordinates, expressed in child coordinates.
    pub fn inv_act_motion(&self, m: &Motion<S>) -> Motion<S> {
        let angular = self.rotation.tr_mul_vec(&m.angular);
        let linear = self
            .rotation
            .tr_mul_vec(&(m.linear - self.translation.cross(&m.angular)));
        Motion { linear, angular }
    }
    /// A force given in child coordinates, expressed in parent coordinates.
    pub fn act_force(&self, f: &Force<S>) -> Force<S> {
        let force = self.rotation.mul_vec(&f.force);
        let torque = self.rotation.mul_vec(&f.torque) + self.translation.cross(&force);
        Force { force, torque }
    }
    /// A force given in parent coordinates, expressed in child coordinates.
    pub fn inv_act_force(&self, f: &Force<S>) -> Force<S> {
        let force = self.rotation.tr_mul_vec(&f.force);
        let torque = self
            .rotation
            .tr_mul_vec(&(f.torque - self.translation.cross(&f.force)));
        Force { force, torque }
    }
    /// A spatial inertia given in child coordinates, expressed in parent coordinates.
    pub fn act_inertia(&self, i: &Inertia<S>) -> Inertia<S> {
        // With h' = R h and [a]x[b]x = b a' - (a.b) I:
        // I_o' = R I_o R' - [h']x[p]x - [p]x[h']x - m [p]x^2
        //      = R I_o R' - (p h'' + h' p') + 2 (h'.p) I - m (p p' - (p.p) I).
        // Only the upper triangle is computed; the result is exactly symmetric.
        let r = &self.rotation;
        let p = &self.translation;
        let hr = r.mul_vec(&i.first_moment);
        let ri = r.mul_mat(&i.rotational);
        let diag = (hr.dot(p) * 2.0) + i.mass * p.dot(p);
        let mut rotational = Mat3::zero();
        for a in 0..3 {
            for b in a..3 {
                let rir = ri.0[a][0] * r.0[b][0] + ri.0[a][1] * r.0[b][1] + ri.0[a][2] * r.0[b][2];
                let mut x = rir - (p.0[a] * hr.0[b] + hr.0[a] * p.0[b]) - i.mass * p.0[a] * p.0[b];
                if a == b {
                    x += diag;
                }
                rotational.0[a][b] = x;
                rotational.0[b][a] = x;
            }
        }
        Inertia {
            mass: i.mass,
            first_moment: hr + p.scale(i.mass),
            rotational,
        }
    }
}

/// A twist `(linear, angular)` (spatial velocity, acceleration or joint axis).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motion<S> {
    pub linear: Vec3<S>,
    pub angular: Vec3<S>,
}

/// A wrench `(force, torque)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Force<S> {
    pub force: Vec3<S>,
    pub torque: Vec3<S>,
}

impl<S: Scalar> Motion<S> {
    pub fn zero() -> Self {
        Motion {
            linear: Vec3::zero(),
            angular: Vec3::zero(),
        }
    }
    pub fn scale(&self, s: S) -> Self {
        Motion {
            linear: self.linear.scale(s),
            angular: self.angular.scale(s),
        }
    }
    /// Motion cross product `self x m`.
    pub fn cross_motion(&self, m: &Motion<S>) -> Motion<S> {
        Motion {
            linear: self.angular.cross(&m.linear) + self.linear.cross(&m.angular),
            angular: self.angular.cross(&m.angular),
        }
    }
    /// Force cross product `self x* f`.
    pub fn cross_force(&self, f: &Force<S>) -> Force<S> {
        Force {
            force: self.angular.cross(&f.force),
            torque: self.angular.cross(&f.torque) + self.linear.cross(&f.force),
        }
    }
    /// The power pairing `m . f`.
    pub fn dot_force(&self, f: &Force<S>) -> S {
        self.linear.dot(&f.force) + self.angular.dot(&f.torque)
    }
}

impl<S: Scalar> Add for Motion<S> {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        Motion {
            linear: self.linear + o.linear,
            angular: self.angular + o.angular,
        }
    }
}
impl<S: Scalar> AddAssign for Motion<S> {
    fn add_assign(&mut self, o: Self) {
        self.linear += o.linear;
        self.angular += o.angular;
    }
}

impl<S: Scalar> Force<S> {
    pub fn zero() -> Self {
        Force {
            force: Vec3::zero(),
            torque: Vec3::zero(),
        }
    }
}
impl<S: Scalar> Add for Force<S> {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        Force {
            force: self.force + o.force,
            torque: self.torque + o.torque,
        }
    }
}
impl<S: Scalar> AddAssign for Force<S> {
    fn add_assign(&mut self, o: Self) {
        self.force += o.force;
        self.torque += o.torque;
    }
}

/// A spatial inertia about the frame origin, stored as mass `m`, first moment `h = m c`
/// (c the centre of mass) and rotational inertia `I_o` about the origin. This form adds
/// by plain addition and never divides by the mass (massless bodies are fine).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inertia<S> {
    pub mass: S,
    pub first_moment: Vec3<S>,
    pub rotational: Mat3<S>,
}

impl<S: Scalar> Inertia<S> {
    pub fn zero() -> Self {
        Inertia {
            mass: S::zero(),
            first_moment: Vec3::zero(),
            rotational: Mat3::zero(),
        }
    }
    pub fn from_f64(i: &Inertia<f64>) -> Self {
        Inertia {
            mass: S::from_f64(i.mass),
            first_moment: Vec3::from_f64(i.first_moment.0),
            rotational: Mat3::from_f64(i.rotational.0),
        }
    }
    /// Momentum `I m`: linear `m v - h x w`, angular `I_o w + h x v`.
    pub fn mul_motion(&self, m: &Motion<S>) -> Force<S> {
        let force = m.linear.scale(self.mass) - self.first_moment.cross(&m.angular);
        let torque = self.rotational.mul_vec(&m.angular) + self.first_moment.cross(&m.linear);
        Force { force, torque }
    }
}

impl Inertia<f64> {
    /// From mass, centre of mass `c` and rotational inertia `i_c` about `c`, all in the
    /// frame's coordinates: `I_o = I_c + m [c]x^T [c]x`.
    pub fn from_com(mass: f64, c: Vec3<f64>, i_c: Mat3<f64>) -> Self {
        let sc = Mat3::skew(&c);
        let mut rotational = i_c;
        let scsc = sc.mul_mat(&sc);
        for a in 0..3 {
            for b in 0..3 {
                rotational.0[a][b] -= mass * scsc.0[a][b];
            }
        }
        Inertia {
            mass,
            first_moment: c.scale(mass),
            rotational,
        }
    }
}

impl<S: Scalar> Add for Inertia<S> {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        Inertia {
            mass: self.mass + o.mass,
            first_moment: self.first_moment + o.first_moment,
            rotational: self.rotational.add(&o.rotational),
        }
    }
}
impl<S: Scalar> AddAssign for Inertia<S> {
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> (Transform<f64>, Motion<f64>, Force<f64>, Inertia<f64>) {
        let t = Transform {
            rotation: rpy_matrix([0.3, -1.1, 2.0]),
            translation: Vec3([0.4, -0.2, 0.9]),
        };
        let m = Motion {
            linear: Vec3([1.0, -2.0, 0.5]),
            angular: Vec3([0.3, 0.8, -1.2]),
        };
        let f = Force {
            force: Vec3([-0.7, 0.1, 2.2]),
            torque: Vec3([1.5, -0.4, 0.6]),
        };
        let i_c = Mat3([[0.5, 0.01, -0.02], [0.01, 0.3, 0.03], [-0.02, 0.03, 0.4]]);
        let i = Inertia::from_com(2.5, Vec3([0.1, -0.3, 0.2]), i_c);
        (t, m, f, i)
    }

    fn close(a: &[f64], b: &[f64]) -> bool {
        a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-13)
    }
    fn mv(m: &Motion<f64>) -> Vec<f64> {
        m.linear.0.iter().chain(&m.angular.0).copied().collect()
    }
    fn fv(f: &Force<f64>) -> Vec<f64> {
        f.force.0.iter().chain(&f.torque.0).copied().collect()
    }

    #[test]
    fn transforms_invert_and_preserve_power() {
        let (t, m, f, _) = sample();
        assert!(close(&mv(&t.inv_act_motion(&t.act_motion(&m))), &mv(&m)));
        assert!(close(&fv(&t.inv_act_force(&t.act_force(&f))), &fv(&f)));
        assert!(close(
            &mv(&t.inverse().act_motion(&m)),
            &mv(&t.inv_act_motion(&m))
        ));
        // Power is frame independent: (X m) . (X* f) = m . f.
        assert!((t.act_motion(&m).dot_force(&t.act_force(&f)) - m.dot_force(&f)).abs() < 1e-13);
        let rtr = t.rotation.transpose().mul_mat(&t.rotation);
        assert!(close(&rtr.0.concat(), &Mat3::<f64>::identity().0.concat()));
    }

    #[test]
    fn inertia_transform_commutes_with_momentum() {
        // X* (I m) = (X I) (X m), and the point-mass energy is positive.
        let (t, m, _, i) = sample();
        let lhs = t.act_force(&i.mul_motion(&m));
        let rhs = t.act_inertia(&i).mul_motion(&t.act_motion(&m));
        assert!(close(&fv(&lhs), &fv(&rhs)), "{lhs:?} vs {rhs:?}");
        assert!(m.dot_force(&i.mul_motion(&m)) > 0.0);
        // Cross products: m x* (I m) has zero power against m.
        let gyro = m.cross_force(&i.mul_motion(&m));
        assert!(m.dot_force(&gyro).abs() < 1e-13);
        // The motion cross product is the derivative of the adjoint: m x m = 0.
        assert!(close(&mv(&m.cross_motion(&m)), &[0.0; 6]));
    }

    #[test]
    fn axis_rotation_matches_rodrigues() {
        let (s, c) = 0.7f64.sin_cos();
        let n = (0.2f64 * 0.2 + 0.5 * 0.5 + 0.8 * 0.8).sqrt();
        let skew_axis = [0.2 / n, -0.5 / n, 0.8 / n];
        for axis in [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], skew_axis] {
            // R = c I + s [a]x + (1 - c) a a'
            let k = Mat3::skew(&Vec3(axis));
            let expect: Vec<f64> = (0..9)
                .map(|e| {
                    let (i, j) = (e / 3, e % 3);
                    let id = if i == j { c } else { 0.0 };
                    id + s * k.0[i][j] + (1.0 - c) * axis[i] * axis[j]
                })
                .collect();
            assert!(
                close(&axis_rotation(axis, s, c).0.concat(), &expect),
                "{axis:?}"
            );
        }
    }
}
