//! Inverse dynamics (RNEA), the mass matrix (CRBA), bias and gravity terms and the centre
//! of mass, generic over the scalar. World-frame formulation on top of
//! [`forward_kinematics`]: body twists are sums of world joint columns, and body forces
//! need no transform on their way to the root.
//!
//! Coordinates: v and a of dim nv, base part in body coordinates (linear velocity of the
//! base origin in base axes, then angular velocity in base axes, as Pinocchio's free
//! flyer); tau of dim nv, base part the wrench (force, torque) in base axes at its origin.

use super::kinematics::{Configuration, Workspace, forward_kinematics};
use super::model::Model;
use super::spatial::{Force, Motion, Vec3};
use crate::scalar::Scalar;

/// Sum of `columns[k] * x[k]` over the velocities of body `b` (its own joint only).
fn joint_twist<S: Scalar>(model: &Model, ws: &Workspace<S>, b: usize, x: &[S]) -> Motion<S> {
    let body = &model.bodies[b];
    let mut m = Motion::zero();
    for k in body.v_start..body.v_start + body.v_count {
        m += ws.columns[k].scale(x[k]);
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

/// tau = RNEA(q, v, a) = M(q) a + h(q, v), gravity included; written into `tau` (dim nv).
/// `v`, `a`: dim nv. Runs forward kinematics itself.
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
    forward_kinematics(model, ws, config);
    world_inertias(model, ws);
    // A uniform field: the world is given the acceleration -g instead of applying weights.
    let g = model.gravity;
    let lift = Motion {
        linear: Vec3::from_f64([-g[0], -g[1], -g[2]]),
        angular: Vec3::zero(),
    };
    for (i, body) in model.bodies.iter().enumerate() {
        let (v_parent, a_parent) = match body.parent {
            Some(p) => (ws.velocities[p], ws.accelerations[p]),
            None => (Motion::zero(), lift),
        };
        let vj = joint_twist(model, ws, i, v);
        let vi = v_parent + vj;
        // a_i = a_parent + S a_j + v_i x (S v_j)   (the columns move with body i)
        let ai = a_parent + joint_twist(model, ws, i, a) + vi.cross_motion(&vj);
        let inertia = &ws.inertias[i];
        let momentum = inertia.mul_motion(&vi);
        ws.forces[i] = inertia.mul_motion(&ai) + vi.cross_force(&momentum);
        ws.velocities[i] = vi;
        ws.accelerations[i] = ai;
    }
    for i in (0..model.bodies.len()).rev() {
        let body = &model.bodies[i];
        let fi = ws.forces[i];
        for k in body.v_start..body.v_start + body.v_count {
            tau[k] = ws.columns[k].dot_force(&fi);
        }
        if let Some(p) = body.parent {
            ws.forces[p] += fi;
        }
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
/// (dim nv x nv). Runs forward kinematics itself.
///
/// With composite inertias Ic_j (body j and everything it carries, world frame):
/// M[k, l] = S_k . (Ic_j S_l) for k a velocity of an ancestor of body j (or of j) and l
/// one of body j's.
pub fn crba_into<S: Scalar>(
    model: &Model,
    ws: &mut Workspace<S>,
    config: &Configuration<S>,
    m: &mut [S],
) {
    let nv = model.nv();
    assert_eq!(m.len(), nv * nv, "crba: output must have nv x nv entries");
    forward_kinematics(model, ws, config);
    world_inertias(model, ws);
    for j in (0..model.bodies.len()).rev() {
        let body = &model.bodies[j];
        let composite = ws.inertias[j];
        for l in body.v_start..body.v_start + body.v_count {
            ws.momenta[l] = composite.mul_motion(&ws.columns[l]);
        }
        let mut ancestor = Some(j);
        while let Some(i) = ancestor {
            let bi = &model.bodies[i];
            for k in bi.v_start..bi.v_start + bi.v_count {
                for l in body.v_start..body.v_start + body.v_count {
                    let mkl = ws.columns[k].dot_force(&ws.momenta[l]);
                    m[k * nv + l] = mkl;
                    m[l * nv + k] = mkl;
                }
            }
            ancestor = bi.parent;
        }
        if let Some(p) = body.parent {
            let c = ws.inertias[j];
            ws.inertias[p] += c;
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
