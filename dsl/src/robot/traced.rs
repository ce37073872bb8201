//! The rigid-body algorithms traced into expression-graph [`Function`]s.
//!
//! The algorithms are generic over [`crate::scalar::Scalar`]; running them on
//! [`crate::graph::Sym`] records their graph once per model, which [`crate::ad`]
//! differentiates and [`crate::eval::CompiledFunction`] compiles. Every function takes
//! q = [p; MRP psi; joints] (dim nq; just the joints for a fixed base). Matrices are
//! returned row major.
//!
//! * Body coordinates (Pinocchio's layout, the one of `golden_rbd.json`): [`rnea_function`],
//!   [`rnea_tangent_function`], [`mass_matrix_function`], [`bias_function`],
//!   [`gravity_function`], [`frame_jacobian_lwa_function`].
//! * Paper coordinates (eq. 1, 2): [`rnea_mrp_function`], [`mass_matrix_mrp_function`],
//!   [`bias_mrp_function`], [`gravity_mrp_function`], [`frame_jacobian_mrp_function`].
//! * Either: [`frame_position_function`].

use super::dynamics::{generalized_gravity, mass_matrix, nonlinear_effects, rnea};
use super::error::RobotError;
use super::floating::{
    bias_mrp, frame_jacobian_mrp, gravity_mrp, mass_matrix_mrp, rnea_mrp, rotation_from_mrp,
};
use super::kinematics::{
    Configuration, Workspace, forward_kinematics, frame_jacobian_lwa, frame_position,
};
use super::model::Model;
use super::spatial::{Transform, Vec3};
use crate::graph::{Function, FunctionError, Sym};

fn built(result: Result<Function, FunctionError>) -> Result<Function, RobotError> {
    result.map_err(|e| RobotError::new(format!("tracing a rigid-body function: {e}")))
}

fn frame_or_error(model: &Model, frame: &str) -> Result<usize, RobotError> {
    model
        .frame_index(frame)
        .ok_or_else(|| RobotError::new(format!("robot `{}` has no frame `{frame}`", model.name)))
}

fn flatten(rows: Vec<Vec<Sym>>) -> Vec<Sym> {
    rows.into_iter().flatten().collect()
}

/// tau = RNEA(q, v, a) in body coordinates; inputs `q`, `v`, `a`.
pub fn rnea_function(model: &Model) -> Result<Function, RobotError> {
    let (nq, nv) = (model.nq(), model.nv());
    built(Function::trace(
        "rnea",
        &[("q", nq), ("v", nv), ("a", nv)],
        |x| rnea(model, &model.configuration(&x[0]), &x[1], &x[2]),
    ))
}

/// The configuration `q (+) delta`: the base moved by a body-frame twist delta[0..6]
/// (p <- p + R delta_lin, R <- R Rot(delta_w)), joints q_j + delta_j. The rotation uses
/// the MRP delta_w / 4, which is a true rotation equal to `I + [delta_w]x` to first order,
/// so d/d delta at delta = 0 is Pinocchio's tangent-space derivative (`integrate`).
pub fn integrate_tangent(model: &Model, q: &[Sym], delta: &[Sym]) -> Configuration<Sym> {
    let mut config = model.configuration(q);
    let nb = model.base_dofs();
    for (j, d) in config.joints.iter_mut().zip(&delta[nb..]) {
        *j += *d;
    }
    if nb == 6 {
        let r = config.base.rotation;
        let step = r.mul_vec(&Vec3([delta[0], delta[1], delta[2]]));
        let turn = rotation_from_mrp(&Vec3([delta[3], delta[4], delta[5]]).scale_f64(0.25));
        config.base = Transform {
            rotation: r.mul_mat(&turn),
            translation: config.base.translation + step,
        };
    }
    config
}

/// tau(q (+) delta, v, a) in body coordinates; inputs `q`, `delta` (dim nv), `v`, `a`.
/// Its Jacobian columns for `delta` at delta = 0 are `computeRNEADerivatives`' dtau_dq.
pub fn rnea_tangent_function(model: &Model) -> Result<Function, RobotError> {
    let (nq, nv) = (model.nq(), model.nv());
    built(Function::trace(
        "rnea_tangent",
        &[("q", nq), ("delta", nv), ("v", nv), ("a", nv)],
        |x| rnea(model, &integrate_tangent(model, &x[0], &x[1]), &x[2], &x[3]),
    ))
}

/// M(q) (CRBA) in body coordinates, nv x nv row major; input `q`.
pub fn mass_matrix_function(model: &Model) -> Result<Function, RobotError> {
    built(Function::trace("mass_matrix", &[("q", model.nq())], |x| {
        flatten(mass_matrix(model, &model.configuration(&x[0])))
    }))
}

/// h(q, v) in body coordinates; inputs `q`, `v`.
pub fn bias_function(model: &Model) -> Result<Function, RobotError> {
    built(Function::trace(
        "bias",
        &[("q", model.nq()), ("v", model.nv())],
        |x| nonlinear_effects(model, &model.configuration(&x[0]), &x[1]),
    ))
}

/// g(q) in body coordinates; input `q`.
pub fn gravity_function(model: &Model) -> Result<Function, RobotError> {
    built(Function::trace("gravity", &[("q", model.nq())], |x| {
        generalized_gravity(model, &model.configuration(&x[0]))
    }))
}

/// World position (3) of frame `frame`; input `q`.
pub fn frame_position_function(model: &Model, frame: &str) -> Result<Function, RobotError> {
    let f = frame_or_error(model, frame)?;
    built(Function::trace(
        format!("position_{frame}"),
        &[("q", model.nq())],
        |x| {
            frame_position(model, &model.configuration(&x[0]), f)
                .0
                .to_vec()
        },
    ))
}

/// LOCAL_WORLD_ALIGNED Jacobian (6 x nv row major) of frame `frame`, columns multiplying
/// the body-coordinate v; input `q`.
pub fn frame_jacobian_lwa_function(model: &Model, frame: &str) -> Result<Function, RobotError> {
    let f = frame_or_error(model, frame)?;
    built(Function::trace(
        format!("jacobian_lwa_{frame}"),
        &[("q", model.nq())],
        |x| {
            let mut ws = Workspace::new(model);
            forward_kinematics(model, &mut ws, &model.configuration(&x[0]));
            flatten(frame_jacobian_lwa(model, &ws, f))
        },
    ))
}

/// eq. 2's M(q) v_dot + h(q, v) in paper coordinates; inputs `q`, `v`, `v_dot`.
pub fn rnea_mrp_function(model: &Model) -> Result<Function, RobotError> {
    let (nq, nv) = (model.nq(), model.nv());
    built(Function::trace(
        "rnea_mrp",
        &[("q", nq), ("v", nv), ("v_dot", nv)],
        |x| rnea_mrp(model, &x[0], &x[1], &x[2]),
    ))
}

/// M(q) in paper coordinates, nv x nv row major; input `q`.
pub fn mass_matrix_mrp_function(model: &Model) -> Result<Function, RobotError> {
    built(Function::trace(
        "mass_matrix_mrp",
        &[("q", model.nq())],
        |x| flatten(mass_matrix_mrp(model, &x[0])),
    ))
}

/// h(q, v) in paper coordinates; inputs `q`, `v`.
pub fn bias_mrp_function(model: &Model) -> Result<Function, RobotError> {
    built(Function::trace(
        "bias_mrp",
        &[("q", model.nq()), ("v", model.nv())],
        |x| bias_mrp(model, &x[0], &x[1]),
    ))
}

/// g(q) in paper coordinates; input `q`.
pub fn gravity_mrp_function(model: &Model) -> Result<Function, RobotError> {
    built(Function::trace("gravity_mrp", &[("q", model.nq())], |x| {
        gravity_mrp(model, &x[0])
    }))
}

/// Frame Jacobian (6 x nv row major, world-aligned) whose columns multiply the paper's v;
/// input `q`.
pub fn frame_jacobian_mrp_function(model: &Model, frame: &str) -> Result<Function, RobotError> {
    let f = frame_or_error(model, frame)?;
    built(Function::trace(
        format!("jacobian_mrp_{frame}"),
        &[("q", model.nq())],
        |x| flatten(frame_jacobian_mrp(model, &x[0], f)),
    ))
}
