//! What the checker knows about robots: their members (sizes and limits, constants from
//! the URDF) and the signatures of the rigid-body functions. The numerics live in
//! `crate::robot`.

use super::ir::{RobotFn, Shape, Value};
use crate::robot::RobotSummary;

/// One argument of a robot function.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Arg {
    /// Generalised coordinates, vec[nq].
    Q,
    /// Generalised velocities (or accelerations), vec[nv].
    V,
    /// A frame (link) name: a string constant.
    Frame,
}

pub struct RobotFnSig {
    pub name: &'static str,
    pub func: RobotFn,
    pub args: &'static [Arg],
    pub doc: &'static str,
}

pub const ROBOT_FUNCTIONS: &[RobotFnSig] = &[
    RobotFnSig {
        name: "qdot",
        func: RobotFn::Qdot,
        args: &[Arg::Q, Arg::V],
        doc: "dq/dt(q, v): vec[nq]",
    },
    RobotFnSig {
        name: "mass_matrix",
        func: RobotFn::MassMatrix,
        args: &[Arg::Q],
        doc: "M(q): mat[nv, nv]",
    },
    RobotFnSig {
        name: "bias",
        func: RobotFn::Bias,
        args: &[Arg::Q, Arg::V],
        doc: "h(q, v): vec[nv]",
    },
    RobotFnSig {
        name: "gravity",
        func: RobotFn::Gravity,
        args: &[Arg::Q],
        doc: "g(q): vec[nv]",
    },
    RobotFnSig {
        name: "inverse_dynamics",
        func: RobotFn::InverseDynamics,
        args: &[Arg::Q, Arg::V, Arg::V],
        doc: "M(q) a + h(q, v): vec[nv]",
    },
    RobotFnSig {
        name: "position",
        func: RobotFn::Position,
        args: &[Arg::Q, Arg::Frame],
        doc: "frame origin: vec[3]",
    },
    RobotFnSig {
        name: "rotation",
        func: RobotFn::Rotation,
        args: &[Arg::Q, Arg::Frame],
        doc: "frame orientation: mat[3, 3]",
    },
    RobotFnSig {
        name: "jacobian",
        func: RobotFn::Jacobian,
        args: &[Arg::Q, Arg::Frame],
        doc: "linear Jacobian: mat[3, nv]",
    },
    RobotFnSig {
        name: "angular_jacobian",
        func: RobotFn::AngularJacobian,
        args: &[Arg::Q, Arg::Frame],
        doc: "angular Jacobian: mat[3, nv]",
    },
    RobotFnSig {
        name: "selection",
        func: RobotFn::Selection,
        args: &[],
        doc: "S: mat[nu, nv]",
    },
];

pub fn result_shape(func: RobotFn, s: &RobotSummary) -> Shape {
    match func {
        RobotFn::Qdot => Shape::vec(s.nq),
        RobotFn::MassMatrix => Shape::mat(s.nv, s.nv),
        RobotFn::Bias | RobotFn::Gravity | RobotFn::InverseDynamics => Shape::vec(s.nv),
        RobotFn::Position => Shape::vec(3),
        RobotFn::Rotation => Shape::mat(3, 3),
        RobotFn::Jacobian | RobotFn::AngularJacobian => Shape::mat(3, s.nv),
        RobotFn::Selection => Shape::mat(s.nu, s.nv),
    }
}

pub fn arg_shape(arg: Arg, s: &RobotSummary) -> Option<Shape> {
    match arg {
        Arg::Q => Some(Shape::vec(s.nq)),
        Arg::V => Some(Shape::vec(s.nv)),
        Arg::Frame => None,
    }
}

/// Names of the constant members, for messages.
pub const MEMBERS: &[&str] = &[
    "nq",
    "nv",
    "nu",
    "q_lower",
    "q_upper",
    "v_limit",
    "tau_limit",
    "q_min",
    "q_max",
    "v_max",
];

/// A constant member: sizes, the joint limits of the actuated joints (vec[nu]), and the
/// same limits as bounds of the whole of q and v (`q_min`, `q_max`: vec[nq]; `v_max`:
/// vec[nv]), a floating base's entries unbounded.
pub fn member(name: &str, s: &RobotSummary) -> Option<Value> {
    let vector = |xs: &[f64]| Value {
        shape: Shape::vec(xs.len()),
        data: xs.to_vec(),
    };
    Some(match name {
        "nq" => Value::scalar(s.nq as f64),
        "nv" => Value::scalar(s.nv as f64),
        "nu" => Value::scalar(s.nu as f64),
        "q_lower" => vector(&s.position_lower),
        "q_upper" => vector(&s.position_upper),
        "v_limit" => vector(&s.velocity_limit),
        "tau_limit" => vector(&s.effort_limit),
        "q_min" => vector(&with_base(s.nq - s.nu, -f64::INFINITY, &s.position_lower)),
        "q_max" => vector(&with_base(s.nq - s.nu, f64::INFINITY, &s.position_upper)),
        "v_max" => vector(&with_base(s.nv - s.nu, f64::INFINITY, &s.velocity_limit)),
        _ => return None,
    })
}

/// `base` entries of `fill`, then the joints' `limits`.
fn with_base(base: usize, fill: f64, limits: &[f64]) -> Vec<f64> {
    let mut out = vec![fill; base];
    out.extend_from_slice(limits);
    out
}

/// Names of the entries of q (`nq`), v (`nv`) or the torques (`nu`): a floating base's
/// coordinates (position, MRP; world linear and base angular velocity), then the joints.
pub fn entry_names(member: &str, s: &RobotSummary) -> Option<Vec<String>> {
    let floating = s.nq > s.nu;
    let base: &[&str] = match member {
        "nq" if floating => &[
            "base_x",
            "base_y",
            "base_z",
            "base_mrp_x",
            "base_mrp_y",
            "base_mrp_z",
        ],
        "nv" if floating => &[
            "base_vx", "base_vy", "base_vz", "base_wx", "base_wy", "base_wz",
        ],
        "nq" | "nv" | "nu" => &[],
        _ => return None,
    };
    let mut out: Vec<String> = base.iter().map(|b| b.to_string()).collect();
    out.extend(s.joint_names.iter().cloned());
    Some(out)
}
