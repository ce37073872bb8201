//! The dynamics defect of one mesh interval in inverse-dynamics form (DESIGN.md, "Prefer
//! inverse dynamics in defects"), in the paper's coordinates (eq. 1, 2):
//!
//! d(q_k, v_k, v_k+1, tau_k, lambda_k; h) =
//!     M(q_k) (v_k+1 - v_k) / h + h(q_k, v_k) - S tau_k - Js(q_k)' lambda_k,
//!
//! with S = [0; I] (the joints are actuated, the base is not) and Js stacking the linear
//! (world-aligned) Jacobians of the contact frames, so lambda_k holds one world-axes force
//! per foot. d = 0 is explicit Euler on eq. 2 without inverting M.
//!
//! The first two terms are one inverse-dynamics pass, RNEA(q_k, v_k, (v_k+1 - v_k) / h),
//! never the mass matrix: the traced graph is an RNEA plus one forward kinematics.

use super::error::RobotError;
use super::floating::rnea_mrp;
use super::kinematics::{Configuration, Workspace, forward_kinematics, frame_jacobian_lwa};
use super::model::Model;
use super::spatial::{Transform, Vec3};
use crate::graph::Function;
use crate::scalar::Scalar;

/// ANYmal's contact frames in the paper's order of lambda.
pub const ANYMAL_FEET: [&str; 4] = ["LF_FOOT", "LH_FOOT", "RF_FOOT", "RH_FOOT"];

/// The defect (dim nv) for contact frames `feet` (indices into `model.frames`) and time
/// step `h`. Dims: q, v_k, v_k1 nv; tau nu; lambda 3 per foot. Panics on wrong dims
/// (callers build functions through [`dynamics_defect_function`], which sizes them).
#[allow(clippy::too_many_arguments)]
pub fn dynamics_defect<S: Scalar>(
    model: &Model,
    feet: &[usize],
    h: f64,
    q: &[S],
    v_k: &[S],
    v_k1: &[S],
    tau: &[S],
    lambda: &[S],
) -> Vec<S> {
    assert!(
        v_k.len() == model.nv()
            && v_k1.len() == model.nv()
            && tau.len() == model.nu()
            && lambda.len() == 3 * feet.len(),
        "dynamics_defect: wrong input dims"
    );
    let inv_h = 1.0 / h;
    let v_dot: Vec<S> = v_k1
        .iter()
        .zip(v_k)
        .map(|(&b, &a)| (b - a) * inv_h)
        .collect();
    let mut d = rnea_mrp(model, q, v_k, &v_dot);
    let nb = model.base_dofs();
    for (di, &t) in d[nb..].iter_mut().zip(tau) {
        *di -= t;
    }
    subtract_contact_torques(model, feet, q, lambda, &mut d);
    d
}

/// d -= Js(q)' lambda with Js the paper-coordinate linear foot Jacobians.
///
/// With the foot at p + R r_f(q_j) (r_f in base axes), its paper-coordinate Jacobian is
/// `J_p = [I, -R [r_f]x, R J_r]`, so with lambda_b = R' lambda per foot
/// J_p' lambda = [lambda; r_f x lambda_b; J_r' lambda_b]. The base-frame quantities come
/// from kinematics with the base at the identity: p drops out of the graph (the defect
/// does not depend on it, and now not even structurally) and R enters only through
/// lambda_b, which keeps the graph and its derivatives small.
fn subtract_contact_torques<S: Scalar>(
    model: &Model,
    feet: &[usize],
    q: &[S],
    lambda: &[S],
    d: &mut [S],
) {
    let config = model.configuration(q);
    let rotation = config.base.rotation;
    let in_base = Configuration {
        base: Transform::identity(),
        joints: config.joints,
    };
    let mut ws = Workspace::new(model);
    forward_kinematics(model, &mut ws, &in_base);
    let floating = model.base_dofs() == 6;
    let mut generalized = vec![S::zero(); model.nv()];
    for (c, &frame) in feet.iter().enumerate() {
        let force = Vec3([lambda[3 * c], lambda[3 * c + 1], lambda[3 * c + 2]]);
        // For a fixed base the base frame is the world: lambda_b = lambda.
        let f = if floating {
            rotation.tr_mul_vec(&force)
        } else {
            force
        };
        let jac = frame_jacobian_lwa(model, &ws, frame);
        let first = if floating { 3 } else { 0 };
        for (k, g) in generalized.iter_mut().enumerate().skip(first) {
            for (row, &fr) in jac[..3].iter().zip(&f.0) {
                if row[k].as_constant() != Some(0.0) {
                    *g += row[k] * fr;
                }
            }
        }
        if floating {
            for (g, &fr) in generalized[..3].iter_mut().zip(&force.0) {
                *g += fr;
            }
        }
    }
    for (di, g) in d.iter_mut().zip(generalized) {
        *di -= g;
    }
}

/// Traces the defect into a [`Function`] with inputs `q` (nq), `v_k` (nv), `v_k1` (nv),
/// `tau` (nu), `lambda` (3 per foot), the time step `h` a constant of the graph.
pub fn dynamics_defect_function(
    model: &Model,
    feet: &[&str],
    h: f64,
) -> Result<Function, RobotError> {
    if !(h.is_finite() && h > 0.0) {
        return Err(RobotError::new(format!(
            "dynamics defect: the time step must be positive and finite, not {h}"
        )));
    }
    let frames = feet
        .iter()
        .map(|name| {
            model.frame_index(name).ok_or_else(|| {
                RobotError::new(format!(
                    "dynamics defect: robot `{}` has no contact frame `{name}`",
                    model.name
                ))
            })
        })
        .collect::<Result<Vec<usize>, RobotError>>()?;
    let (nv, nu) = (model.nv(), model.nu());
    Function::trace(
        "dynamics_defect",
        &[
            ("q", model.nq()),
            ("v_k", nv),
            ("v_k1", nv),
            ("tau", nu),
            ("lambda", 3 * frames.len()),
        ],
        |x| dynamics_defect(model, &frames, h, &x[0], &x[1], &x[2], &x[3], &x[4]),
    )
    .map_err(|e| RobotError::new(format!("tracing the dynamics defect: {e}")))
}
