//! Inverse dynamics (RNEA), the mass matrix (CRBA), bias and gravity terms and the centre
//! of mass, generic over the scalar. RNEA and CRBA are the body-frame recursions
//! (constant inertias stay `f64`, as few transforms as Pinocchio uses); the centre of
//! mass and the per-body kinetic energies are computed in the world frame on top of
//! [`forward_kinematics`], which makes the energy identity an independent check of CRBA.
//!
//! Coordinates: v and a of dim nv, base part in body coordinates (linear velocity of the
//! base origin in base axes, then angular velocity in base axes, as Pinocchio's free
//! flyer); tau of dim nv, base part the wrench (force, torque) in base axes at its origin.

use super::joint::{inertia_times, local_placement, subspace_dot, subspace_times};
use super::kinematics::{Configuration, Workspace, forward_kinematics};
use super::model::Model;
use super::spatial::{Force, Inertia, Motion, Vec3};
use crate::scalar::Scalar;

/// Sum of `columns[k] * x[k]` over the velocities of body `b` (its own joint only).
fn joint_twist<S: Scalar>(model: &Model, ws: &Workspace<S>, b: usize, x: &[S]) -> Motion<S> {
    let body = &model.bodies[b];
    let mut m = Motion::zero();
    let velocities = body.v_start..body.v_start + body.v_count;
    for (column, &xk) in ws.columns[velocities.clone()].iter().zip(&x[velocities]) {
        m += column.scale(xk);
    }
    m
}

/// Fills the world inertia of every body (needs [`forward_kinematics`]).
fn world_inertias<S: Scalar>(model: &Model, ws: &mut Workspace<S>) {
    for (i, body) in model.bodies.iter().enumerate() {
        ws.inertias[i] =
            ws.placements[i].act_inertia(&super::spatial::Inertia::from_f64(&body.inertia));
    }
}

/// The base twist (or acceleration) from the first six entries of a body-coordinate
/// vector, zero for a fixed base.
fn base_motion<S: Scalar>(model: &Model, x: &[S]) -> Motion<S> {
    if model.base_dofs() == 6 {
        Motion {
            linear: Vec3([x[0], x[1], x[2]]),
            angular: Vec3([x[3], x[4], x[5]]),
        }
    } else {
        Motion::zero()
    }
}

/// tau = RNEA(q, v, a) = M(q) a + h(q, v), gravity included; written into `tau` (dim nv).
/// `v`, `a`: dim nv.
///
/// Body-frame recursion (as Pinocchio): v_i = iXp v_p + S_i qd_i,
/// a_i = iXp a_p + S_i qdd_i + v_i x S_i qd_i, f_i = I_i a_i + v_i x* I_i v_i, then
/// tau_i = S_i' f_i and f_p += pXi* f_i. Gravity enters as an upward acceleration of the
/// world, -g, seen from the root.
pub fn rnea_into<S: Scalar>(
    model: &Model,
    ws: &mut Workspace<S>,
    config: &Configuration<S>,
    v: &[S],
    a: &[S],
    tau: &mut [S],
) {
    let nv = model.nv();
    assert!(
        v.len() == nv && a.len() == nv && tau.len() == nv,
        "rnea: vectors must have dim nv"
    );
    assert_eq!(
        config.joints.len(),
        model.nu(),
        "configuration has the wrong number of joints"
    );
    let g = model.gravity;
    let lift = config
        .base
        .rotation
        .tr_mul_vec(&Vec3::from_f64([-g[0], -g[1], -g[2]]));
    let root = &model.bodies[0];
    let v0 = base_motion(model, v);
    let mut a0 = base_motion(model, a);
    a0.linear += lift;
    ws.forces[0] =
        inertia_times(&root.inertia, &a0) + v0.cross_force(&inertia_times(&root.inertia, &v0));
    ws.velocities[0] = v0;
    ws.accelerations[0] = a0;
    for (i, body) in model.bodies.iter().enumerate().skip(1) {
        let kind = body.joint.as_ref().expect("non-root bodies have a joint");
        let parent = body.parent.expect("non-root bodies have a parent");
        let k = body.v_start;
        let local = local_placement(body, config.joints[i - 1]);
        let vj = subspace_times(kind, v[k]);
        let vi = local.inv_act_motion(&ws.velocities[parent]) + vj;
        let ai = local.inv_act_motion(&ws.accelerations[parent])
            + subspace_times(kind, a[k])
            + vi.cross_motion(&vj);
        ws.forces[i] =
            inertia_times(&body.inertia, &ai) + vi.cross_force(&inertia_times(&body.inertia, &vi));
        ws.velocities[i] = vi;
        ws.accelerations[i] = ai;
        ws.local[i] = local;
    }
    for i in (1..model.bodies.len()).rev() {
        let body = &model.bodies[i];
        let fi = ws.forces[i];
        tau[body.v_start] = subspace_dot(body.joint.as_ref().expect("joint"), &fi);
        let up = ws.local[i].act_force(&fi);
        ws.forces[body.parent.expect("parent")] += up;
    }
    if model.base_dofs() == 6 {
        let f0 = ws.forces[0];
        tau[0..3].copy_from_slice(&f0.force.0);
        tau[3..6].copy_from_slice(&f0.torque.0);
    }
}

/// tau = RNEA(q, v, a) (allocating convenience form of [`rnea_into`]).
pub fn rnea<S: Scalar>(model: &Model, config: &Configuration<S>, v: &[S], a: &[S]) -> Vec<S> {
    let mut ws = Workspace::new(model);
    let mut tau = vec![S::zero(); model.nv()];
    rnea_into(model, &mut ws, config, v, a, &mut tau);
    tau
}

/// h(q, v) = C(q, v) v + g(q) = RNEA(q, v, 0).
pub fn nonlinear_effects<S: Scalar>(model: &Model, config: &Configuration<S>, v: &[S]) -> Vec<S> {
    let zero = vec![S::zero(); model.nv()];
    rnea(model, config, v, &zero)
}

/// Generalised gravity g(q) = RNEA(q, 0, 0).
pub fn generalized_gravity<S: Scalar>(model: &Model, config: &Configuration<S>) -> Vec<S> {
    let zero = vec![S::zero(); model.nv()];
    rnea(model, config, &zero, &zero)
}

/// The joint-space mass matrix M(q) (CRBA), full and symmetric, row major in `m`
/// (dim nv x nv).
///
/// Composite inertias Ic_i (body i and all it carries) in body frames; for each body i
/// from the leaves, F = Ic_i S_i gives M[i, i] = S_i' F, and carrying F to each ancestor
/// j's frame gives M[j, i] = S_j' F.
pub fn crba_into<S: Scalar>(
    model: &Model,
    ws: &mut Workspace<S>,
    config: &Configuration<S>,
    m: &mut [S],
) {
    let nv = model.nv();
    assert_eq!(m.len(), nv * nv, "crba: output must have nv x nv entries");
    assert_eq!(
        config.joints.len(),
        model.nu(),
        "configuration has the wrong number of joints"
    );
    for (i, body) in model.bodies.iter().enumerate() {
        ws.inertias[i] = Inertia::from_f64(&body.inertia);
        if i > 0 {
            ws.local[i] = local_placement(body, config.joints[i - 1]);
        }
    }
    for i in (1..model.bodies.len()).rev() {
        let body = &model.bodies[i];
        let kind = body.joint.as_ref().expect("joint");
        let l = body.v_start;
        let mut f = ws.inertias[i].mul_motion(&subspace_times(kind, S::one()));
        m[l * nv + l] = subspace_dot(kind, &f);
        let mut j = i;
        while let Some(p) = model.bodies[j].parent {
            f = ws.local[j].act_force(&f);
            let bp = &model.bodies[p];
            match bp.joint.as_ref() {
                Some(kp) => {
                    let k = bp.v_start;
                    let mkl = subspace_dot(kp, &f);
                    m[k * nv + l] = mkl;
                    m[l * nv + k] = mkl;
                }
                None => {
                    // The floating root: unit twists, so S' f is f itself.
                    for k in 0..bp.v_count {
                        let mkl = if k < 3 {
                            f.force.0[k]
                        } else {
                            f.torque.0[k - 3]
                        };
                        m[k * nv + l] = mkl;
                        m[l * nv + k] = mkl;
                    }
                }
            }
            j = p;
        }
        let carried = ws.local[i].act_inertia(&ws.inertias[i]);
        ws.inertias[body.parent.expect("parent")] += carried;
    }
    if model.base_dofs() == 6 {
        let ic = ws.inertias[0];
        for l in 0..6 {
            let mut unit = Motion::<S>::zero();
            if l < 3 {
                unit.linear.0[l] = S::one();
            } else {
                unit.angular.0[l - 3] = S::one();
            }
            let f = ic.mul_motion(&unit);
            // Upper triangle, mirrored: I_o is symmetric only up to rounding.
            for k in 0..=l {
                let mkl = if k < 3 {
                    f.force.0[k]
                } else {
                    f.torque.0[k - 3]
                };
                m[k * nv + l] = mkl;
                m[l * nv + k] = mkl;
            }
        }
    }
}

/// M(q) as rows (allocating convenience form of [`crba_into`]).
pub fn mass_matrix<S: Scalar>(model: &Model, config: &Configuration<S>) -> Vec<Vec<S>> {
    let nv = model.nv();
    let mut ws = Workspace::new(model);
    let mut flat = vec![S::zero(); nv * nv];
    crba_into(model, &mut ws, config, &mut flat);
    (0..nv)
        .map(|i| flat[i * nv..(i + 1) * nv].to_vec())
        .collect()
}

/// World position of the whole-body centre of mass.
pub fn center_of_mass<S: Scalar>(model: &Model, config: &Configuration<S>) -> Vec3<S> {
    let mut ws = Workspace::new(model);
    forward_kinematics(model, &mut ws, config);
    world_inertias(model, &mut ws);
    let mut first_moment = Vec3::zero();
    for inertia in &ws.inertias {
        first_moment += inertia.first_moment;
    }
    first_moment.scale_f64(1.0 / model.total_mass())
}

/// Kinetic energy of every body, 1/2 v_i . (I_i v_i), with v_i its twist (for checks of
/// 1/2 v'M v).
pub fn body_kinetic_energies<S: Scalar>(
    model: &Model,
    config: &Configuration<S>,
    v: &[S],
) -> Vec<S> {
    let mut ws = Workspace::new(model);
    forward_kinematics(model, &mut ws, config);
    world_inertias(model, &mut ws);
    let mut twists: Vec<Motion<S>> = vec![Motion::zero(); model.bodies.len()];
    let mut energies = Vec::with_capacity(model.bodies.len());
    for (i, body) in model.bodies.iter().enumerate() {
        let parent = body.parent.map(|p| twists[p]).unwrap_or_else(Motion::zero);
        twists[i] = parent + joint_twist(model, &ws, i, v);
        let momentum: Force<S> = ws.inertias[i].mul_motion(&twists[i]);
        energies.push(twists[i].dot_force(&momentum) * 0.5);
    }
    energies
}
