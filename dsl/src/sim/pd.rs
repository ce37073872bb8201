//! The tracking controller of the paper's section VII: per joint
//! `tau = tau_ff + kp (q_ref - q) + kd (v_ref - v)`, with the paper's leg gains and fixed
//! arm gains (the same in every run, so that runs compare plans, not gains).

use serde::Serialize;

/// One joint's gains.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PdGains {
    pub kp: f64,
    pub kd: f64,
}

/// The paper's leg gains by joint kind: hip abduction (HAA), hip flexion (HFE), knee (KFE).
pub const LEG_GAINS: [(&str, PdGains); 3] = [
    ("HAA", PdGains { kp: 150.0, kd: 0.5 }),
    ("HFE", PdGains { kp: 150.0, kd: 0.5 }),
    (
        "KFE",
        PdGains {
            kp: 100.0,
            kd: 0.45,
        },
    ),
];

/// Arm gains by position along the arm (joints 1-3, then the wrist 4-6), standing in for
/// the arm's own joint-trajectory controller. Five times the gains used before
/// (40 / 0.4 and 10 / 0.05): with those the shoulder and elbow lagged the calm G3 plans
/// by up to 0.26 rad and the gripper left its path by 25 cm (now 0.05 rad and 7 cm, the
/// G1 plan's 4.8 cm now 1.9 cm); at 400 Hz these still do not excite the wrist, whose
/// links are light (the URDF has no motor inertia).
pub const ARM_GAINS: [PdGains; 2] = [
    PdGains { kp: 200.0, kd: 2.0 },
    PdGains { kp: 50.0, kd: 0.5 },
];

/// The gains of each joint (brace's order): legs by their name's suffix, the other joints
/// in order as the arm (the first three proximal, the rest wrist).
pub fn gains_for(joint_names: &[&str]) -> Vec<PdGains> {
    let mut arm_index = 0;
    joint_names
        .iter()
        .map(|name| {
            LEG_GAINS
                .iter()
                .find(|(suffix, _)| name.ends_with(suffix))
                .map(|(_, g)| *g)
                .unwrap_or_else(|| {
                    arm_index += 1;
                    ARM_GAINS[usize::from(arm_index > 3)]
                })
        })
        .collect()
}

impl PdGains {
    pub fn torque(&self, tau_ff: f64, q_ref: f64, v_ref: f64, q: f64, v: f64) -> f64 {
        tau_ff + self.kp * (q_ref - q) + self.kd * (v_ref - v)
    }
}
