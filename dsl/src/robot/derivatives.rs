//! Derivatives of inverse dynamics by forward-mode dual numbers (one RNEA per direction).
//!
//! q-derivatives are taken in the tangent space, as Pinocchio's computeRNEADerivatives:
//! column k of dtau_dq is d/d(delta_k) tau(integrate(q, delta), v, a) at delta = 0, with
//! delta ordered like v. For the free-flyer base, integrate moves the base by a
//! body-frame twist, (R, p) <- (R, p) Exp(delta_base), so to first order
//! R <- R (I + [delta_w]x) and p <- p + R delta_lin; for joints q_j <- q_j + delta_j.
//! This is *not* the derivative with respect to the MRP coordinates of q; that one comes
//! from differentiating the traced model function (or by the chain rule through
//! [`super::floating::rotation_from_mrp`]).

use super::dynamics::rnea_into;
use super::kinematics::{Configuration, Workspace};
use super::model::Model;
use super::spatial::{Mat3, Transform, Vec3};
use crate::scalar::Scalar;
use crate::scalar::dual::Dual;

/// (dtau_dq, dtau_dv), each nv x nv as rows, at `config` (base part in the tangent
/// space, see the module doc), v, a of dim nv in body coordinates.
pub fn rnea_derivatives(
    model: &Model,
    config: &Configuration<f64>,
    v: &[f64],
    a: &[f64],
) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let nv = model.nv();
    let nb = model.base_dofs();
    let lift = |x: &[f64]| x.iter().map(|&c| Dual::constant(c)).collect::<Vec<_>>();
    let (v_c, a_c) = (lift(v), lift(a));
    let constant_config = Configuration {
        base: Transform {
            rotation: Mat3(config.base.rotation.0.map(|r| r.map(Dual::constant))),
            translation: Vec3(config.base.translation.0.map(Dual::constant)),
        },
        joints: lift(&config.joints),
    };
    let mut ws = Workspace::<Dual>::new(model);
    let mut tau = vec![Dual::zero(); nv];
    let mut dq = vec![vec![0.0; nv]; nv];
    let mut dv = vec![vec![0.0; nv]; nv];
    let r = config.base.rotation;
    for k in 0..nv {
        let mut c = constant_config.clone();
        if k < nb {
            if k < 3 {
                // p <- p + R e_k
                for i in 0..3 {
                    c.base.translation.0[i].eps = r.0[i][k];
                }
            } else {
                // R <- R (I + [e]x): derivative R [e]x
                let mut e = Vec3::<f64>::zero();
                e.0[k - 3] = 1.0;
                let d = r.mul_mat(&Mat3::skew(&e));
                for i in 0..3 {
                    for j in 0..3 {
                        c.base.rotation.0[i][j].eps = d.0[i][j];
                    }
                }
            }
        } else {
            c.joints[k - nb].eps = 1.0;
        }
        rnea_into(model, &mut ws, &c, &v_c, &a_c, &mut tau);
        for i in 0..nv {
            dq[i][k] = tau[i].eps;
        }
        let mut v_k = v_c.clone();
        v_k[k].eps = 1.0;
        rnea_into(model, &mut ws, &constant_config, &v_k, &a_c, &mut tau);
        for i in 0..nv {
            dv[i][k] = tau[i].eps;
        }
    }
    (dq, dv)
}
