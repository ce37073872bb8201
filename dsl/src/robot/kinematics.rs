//! Forward kinematics, frame placements and frame Jacobians, generic over the scalar.
//!
//! Everything is computed in world coordinates: `placements[i]` is `oMi` (world <- body
//! i) and `columns[k]` is the k-th column of the joint motion subspace as a world twist
//! at the world origin, so the twist of body i is the sum of `columns[k] v[k]` over the
//! joints that support it. Velocities v are in body coordinates for the base (Pinocchio's
//! free-flyer convention, see [`super::floating`] for the paper's coordinates).

use super::joint::{local_placement, subspace_times};
use super::model::Model;
use super::spatial::{Mat3, Motion, Transform, Vec3};
use crate::scalar::Scalar;

/// Where the robot is: the base placement `world_R_base, p` (identity for a fixed base)
/// and the joint positions (dim nu, in model order).
#[derive(Debug, Clone, PartialEq)]
pub struct Configuration<S> {
    pub base: Transform<S>,
    pub joints: Vec<S>,
}

/// Scratch and results of the algorithms for one model; reuse it between calls so that
/// no call allocates.
#[derive(Debug, Clone)]
pub struct Workspace<S> {
    /// World <- body, per body (after [`forward_kinematics`]).
    pub placements: Vec<Transform<S>>,
    /// World twist per unit velocity, per velocity index (dim nv).
    pub columns: Vec<Motion<S>>,
    /// Parent body <- body at the current q, per body (entry 0 unused).
    pub(crate) local: Vec<Transform<S>>,
    pub(crate) velocities: Vec<Motion<S>>,
    pub(crate) accelerations: Vec<Motion<S>>,
    pub(crate) forces: Vec<super::spatial::Force<S>>,
    pub(crate) inertias: Vec<super::spatial::Inertia<S>>,
}

impl<S: Scalar> Workspace<S> {
    pub fn new(model: &Model) -> Self {
        let nb = model.bodies.len();
        Workspace {
            placements: vec![Transform::identity(); nb],
            columns: vec![Motion::zero(); model.nv()],
            local: vec![Transform::identity(); nb],
            velocities: vec![Motion::zero(); nb],
            accelerations: vec![Motion::zero(); nb],
            forces: vec![super::spatial::Force::zero(); nb],
            inertias: vec![super::spatial::Inertia::zero(); nb],
        }
    }
}

/// Fills `ws.placements` (oMi) and `ws.columns` (world motion subspace) for `config`.
///
/// `config.joints`: dim nu. Panics if the length is wrong (a programming error; user
/// input is checked where it is parsed).
pub fn forward_kinematics<S: Scalar>(
    model: &Model,
    ws: &mut Workspace<S>,
    config: &Configuration<S>,
) {
    assert_eq!(
        config.joints.len(),
        model.nu(),
        "configuration has the wrong number of joints"
    );
    ws.placements[0] = config.base;
    if model.bodies[0].v_count == 6 {
        // Free flyer: unit body-frame twists seen from the world.
        let (r, p) = (config.base.rotation, config.base.translation);
        for k in 0..3 {
            let axis = r.column(k);
            ws.columns[k] = Motion {
                linear: axis,
                angular: Vec3::zero(),
            };
            ws.columns[k + 3] = Motion {
                linear: p.cross(&axis),
                angular: axis,
            };
        }
    }
    for (i, body) in model.bodies.iter().enumerate().skip(1) {
        let kind = body.joint.as_ref().expect("non-root bodies have a joint");
        let parent = body.parent.expect("non-root bodies have a parent");
        let local = local_placement(body, config.joints[i - 1]);
        let o_m_i = ws.placements[parent].compose(&local);
        ws.columns[body.v_start] = o_m_i.act_motion(&subspace_times(kind, S::one()));
        ws.local[i] = local;
        ws.placements[i] = o_m_i;
    }
}

/// World placement of frame `frame` (an index into `model.frames`) after
/// [`forward_kinematics`].
pub fn frame_placement<S: Scalar>(model: &Model, ws: &Workspace<S>, frame: usize) -> Transform<S> {
    let f = &model.frames[frame];
    ws.placements[f.body].compose(&Transform::from_f64(&f.placement))
}

/// Frame Jacobian in LOCAL_WORLD_ALIGNED form (6 x nv rows): `[p_dot; omega] = J v` with
/// the frame-origin velocity and angular velocity in world axes. Needs
/// [`forward_kinematics`] first.
pub fn frame_jacobian_lwa<S: Scalar>(
    model: &Model,
    ws: &Workspace<S>,
    frame: usize,
) -> Vec<Vec<S>> {
    let nv = model.nv();
    let mut jac = vec![vec![S::zero(); nv]; 6];
    let origin = frame_placement(model, ws, frame).translation;
    let mut body = Some(model.frames[frame].body);
    while let Some(b) = body {
        let bd = &model.bodies[b];
        // `k` is a velocity: a column of `jac`, an entry of `ws.columns`.
        #[allow(clippy::needless_range_loop)]
        for k in bd.v_start..bd.v_start + bd.v_count {
            let col = &ws.columns[k];
            // Velocity of the point at `origin` moving with the twist: v + w x p.
            let lin = col.linear + col.angular.cross(&origin);
            for r in 0..3 {
                jac[r][k] = lin.0[r];
                jac[r + 3][k] = col.angular.0[r];
            }
        }
        body = bd.parent;
    }
    jac
}

/// World position of a frame at `config` (convenience: allocates a workspace).
pub fn frame_position<S: Scalar>(
    model: &Model,
    config: &Configuration<S>,
    frame: usize,
) -> Vec3<S> {
    let mut ws = Workspace::new(model);
    forward_kinematics(model, &mut ws, config);
    frame_placement(model, &ws, frame).translation
}

/// World rotation `world_R_frame` at `config` (convenience: allocates a workspace).
pub fn frame_rotation<S: Scalar>(
    model: &Model,
    config: &Configuration<S>,
    frame: usize,
) -> Mat3<S> {
    let mut ws = Workspace::new(model);
    forward_kinematics(model, &mut ws, config);
    frame_placement(model, &ws, frame).rotation
}
