//! The figures of a run and its verdict, computed from the trace against stated limits
//! (the same in every run, written into sim.json beside the figures).

use serde::Serialize;

use super::run::Trace;
use super::terrain::StationaryContact;

/// The limits of the verdict: a run passes when every figure is within its limit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Limits {
    /// A contact frame moving this far (m) from where it started has slipped.
    pub slip: f64,
    /// A foot off its terrain this long (s) has lost contact.
    pub contact_loss: f64,
    /// The disturbance point (the gripper) this far (m) from its planned path.
    pub point_deviation: f64,
    /// A joint at its effort limit this long (s) without a break.
    pub saturation: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            slip: 0.01,
            contact_loss: 0.02,
            point_deviation: 0.08,
            saturation: 0.05,
        }
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct JointError {
    pub joint: String,
    pub rms: f64,
    pub max: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct FootReport {
    pub frame: String,
    /// Largest distance from its start (m).
    pub slip: f64,
    /// Longest time without contact (s).
    pub longest_off: f64,
    /// Smallest normal force seen while touching (N).
    pub min_normal_force: f64,
    /// The most of the friction cone its force used while touching (|f_t| / (mu f_n), 1
    /// at the cone's surface; `StationaryContact::friction_use`).
    pub friction_use_max: f64,
    /// When its force first reached the cone's surface (a friction use of at least
    /// [`SLIDING_USE`]) while touching, the time a slide can begin (s).
    pub sliding_from_s: Option<f64>,
}

/// The friction use from which a foot counts as on its cone's surface (MuJoCo's soft
/// contacts reach 1 only while sliding).
pub const SLIDING_USE: f64 = 0.995;

#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// Joint position tracking errors (rad), over the whole run.
    pub position_errors: Vec<JointError>,
    /// Joint velocity tracking errors (rad/s).
    pub velocity_errors: Vec<JointError>,
    pub position_rms_all: f64,
    pub position_max_all: f64,
    pub feet: Vec<FootReport>,
    /// Largest distance of the disturbance point from its planned path (m).
    pub point_deviation: f64,
    /// Per joint, the longest run at the effort limit (s).
    pub saturation: Vec<(String, f64)>,
    pub base_height_drift: f64,
    pub unstable: Option<String>,
    pub passed: bool,
    pub reasons: Vec<String>,
    pub limits: Limits,
}

fn errors(
    names: &[&str],
    sim: &[Vec<f64>],
    reference: &[Vec<f64>],
    offset: usize,
) -> Vec<JointError> {
    names
        .iter()
        .enumerate()
        .map(|(j, name)| {
            let d: Vec<f64> = sim
                .iter()
                .zip(reference)
                .map(|(s, r)| s[offset + j] - r[offset + j])
                .collect();
            let n = d.len().max(1) as f64;
            JointError {
                joint: name.to_string(),
                rms: (d.iter().map(|x| x * x).sum::<f64>() / n).sqrt(),
                max: d.iter().fold(0.0f64, |a, x| a.max(x.abs())),
            }
        })
        .collect()
}

/// The longest stretch of `flags` that are true, in seconds at `dt` per entry.
fn longest(flags: impl Iterator<Item = bool>, dt: f64) -> f64 {
    let (mut best, mut run) = (0usize, 0usize);
    for f in flags {
        run = if f { run + 1 } else { 0 };
        best = best.max(run);
    }
    best as f64 * dt
}

pub fn report(
    trace: &Trace,
    joint_names: &[&str],
    contacts: &[StationaryContact],
    rate: f64,
    limits: &Limits,
) -> Report {
    let dt = 1.0 / rate;
    let position_errors = errors(joint_names, &trace.q, &trace.q_ref, 6);
    let velocity_errors = errors(joint_names, &trace.v, &trace.v_ref, 6);
    let all: Vec<f64> = trace
        .q
        .iter()
        .zip(&trace.q_ref)
        .flat_map(|(s, r)| (6..s.len()).map(move |i| s[i] - r[i]))
        .collect();
    let position_rms_all =
        (all.iter().map(|x| x * x).sum::<f64>() / all.len().max(1) as f64).sqrt();
    let position_max_all = all.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    let feet: Vec<FootReport> = contacts
        .iter()
        .enumerate()
        .map(|(k, contact)| {
            let start = trace.feet.first().map(|f| f[k]).unwrap_or_default();
            let slip = trace.feet.iter().fold(0.0f64, |a, f| {
                a.max(
                    ((f[k][0] - start[0]).powi(2)
                        + (f[k][1] - start[1]).powi(2)
                        + (f[k][2] - start[2]).powi(2))
                    .sqrt(),
                )
            });
            let touching_forces = || {
                trace
                    .foot_forces
                    .iter()
                    .zip(&trace.touching)
                    .filter(|(_, t)| t[k])
                    .map(|(f, _)| f[k])
            };
            let min_normal_force = touching_forces()
                .map(|f| contact.split(&f).0)
                .fold(f64::INFINITY, f64::min);
            let friction_use_max = touching_forces()
                .filter_map(|f| contact.friction_use(&f))
                .fold(0.0f64, f64::max);
            // The first tick is left out: the foot only just touches (see `touching`).
            let sliding_from_s = trace
                .times
                .iter()
                .zip(trace.foot_forces.iter().zip(&trace.touching))
                .skip(1)
                .find(|(_, (f, touching))| {
                    touching[k]
                        && contact
                            .friction_use(&f[k])
                            .is_some_and(|u| u >= SLIDING_USE)
                })
                .map(|(&t, _)| t);
            FootReport {
                frame: contact.frame.clone(),
                friction_use_max,
                sliding_from_s,
                slip,
                longest_off: longest(trace.touching.iter().map(|t| !t[k]), dt),
                min_normal_force: if min_normal_force.is_finite() {
                    min_normal_force
                } else {
                    0.0
                },
            }
        })
        .collect();
    let point_deviation = trace
        .point
        .iter()
        .zip(&trace.point_ref)
        .fold(0.0f64, |a, (p, r)| {
            a.max(((p[0] - r[0]).powi(2) + (p[1] - r[1]).powi(2) + (p[2] - r[2]).powi(2)).sqrt())
        });
    let saturation: Vec<(String, f64)> = joint_names
        .iter()
        .enumerate()
        .map(|(j, n)| {
            (
                n.to_string(),
                longest(trace.saturated.iter().map(|s| s[j]), dt),
            )
        })
        .collect();
    let z0 = trace.q.first().map_or(0.0, |q| q[2]);
    let base_height_drift = trace.q.iter().fold(0.0f64, |a, q| a.max((q[2] - z0).abs()));
    let mut reasons = Vec::new();
    if let Some(u) = &trace.unstable {
        reasons.push(format!("the simulation stopped: {u}"));
    }
    for f in &feet {
        if f.slip > limits.slip {
            let cone = f
                .sliding_from_s
                .map(|t| format!(", its force on the friction cone from {t:.3} s"))
                .unwrap_or_default();
            reasons.push(format!(
                "{} slipped {:.3} m (limit {} m){cone}",
                f.frame, f.slip, limits.slip
            ));
        }
        if f.longest_off > limits.contact_loss {
            reasons.push(format!(
                "{} lost contact for {:.3} s (limit {} s)",
                f.frame, f.longest_off, limits.contact_loss
            ));
        }
    }
    if point_deviation > limits.point_deviation {
        reasons.push(format!(
            "the disturbance point left its path by {point_deviation:.3} m (limit {} m)",
            limits.point_deviation
        ));
    }
    for (n, s) in &saturation {
        if *s > limits.saturation {
            reasons.push(format!(
                "{n} was at its effort limit for {s:.3} s (limit {} s)",
                limits.saturation
            ));
        }
    }
    Report {
        position_errors,
        velocity_errors,
        position_rms_all,
        position_max_all,
        feet,
        point_deviation,
        saturation,
        base_height_drift,
        unstable: trace.unstable.clone(),
        passed: reasons.is_empty(),
        reasons,
        limits: limits.clone(),
    }
}
