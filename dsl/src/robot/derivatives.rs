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
use crate::scalar::dual::DualN;

/// Directions per sweep (one AVX-512 register of f64).
const LANES: usize = 8;
type D = DualN<LANES>;

/// (dtau_dq, dtau_dv), each nv x nv as rows, at `config` (base part in the tangent
/// space, see the module doc), v, a of dim nv in body coordinates. The 2 nv directions
/// (q then v) go through RNEA eight at a time.
pub fn rnea_derivatives(
    model: &Model,
    config: &Configuration<f64>,
    v: &[f64],
    a: &[f64],
) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let nv = model.nv();
    let nb = model.base_dofs();
    let lift = |x: &[f64]| x.iter().map(|&c| D::constant(c)).collect::<Vec<_>>();
    let constant_config = Configuration {
        base: Transform {
            rotation: Mat3(config.base.rotation.0.map(|r| r.map(D::constant))),
            translation: Vec3(config.base.translation.0.map(D::constant)),
        },
        joints: lift(&config.joints),
    };
    let r = config.base.rotation;
    let mut ws = Workspace::<D>::new(model);
    let mut tau = vec![D::zero(); nv];
    let mut dq = vec![vec![0.0; nv]; nv];
    let mut dv = vec![vec![0.0; nv]; nv];
    let directions = 2 * nv;
    for first in (0..directions).step_by(LANES) {
        let mut c = constant_config.clone();
        let (mut vd, ad) = (lift(v), lift(a));
        for lane in 0..LANES.min(directions - first) {
            let k = first + lane;
            if k >= nv {
                vd[k - nv].eps[lane] = 1.0;
            } else if k < nb && k < 3 {
                // p <- p + R e_k
                for i in 0..3 {
                    c.base.translation.0[i].eps[lane] = r.0[i][k];
                }
            } else if k < nb {
                // R <- R (I + [e]x): derivative R [e]x
                let mut e = Vec3::<f64>::zero();
                e.0[k - 3] = 1.0;
                let d = r.mul_mat(&Mat3::skew(&e));
                for i in 0..3 {
                    for j in 0..3 {
                        c.base.rotation.0[i][j].eps[lane] = d.0[i][j];
                    }
                }
            } else {
                c.joints[k - nb].eps[lane] = 1.0;
            }
        }
        rnea_into(model, &mut ws, &c, &vd, &ad, &mut tau);
        for lane in 0..LANES.min(directions - first) {
            let k = first + lane;
            let (out, col) = if k < nv {
                (&mut dq, k)
            } else {
                (&mut dv, k - nv)
            };
            for i in 0..nv {
                out[i][col] = tau[i].eps[lane];
            }
        }
    }
    (dq, dv)
}
