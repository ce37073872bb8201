//! The simulation loop: the plan tracked at the control rate by the PD + feed-forward
//! controller (torques held between control ticks, physics at its own step), with the
//! disturbances of the run, and everything a report needs recorded at each tick.

use super::pd::gains_for;
use super::plan::Plan;
use super::settings::ContactSettings;
use super::state::RobotSim;
use super::terrain::StationaryContact;
use crate::robot::{Configuration, Model, Workspace, forward_kinematics, frame_placement};

/// A force at the plan's disturbance point over a time window.
#[derive(Debug, Clone, PartialEq)]
pub struct Push {
    /// Newtons.
    pub force: f64,
    pub start: f64,
    pub end: f64,
    /// Unit direction (world axes).
    pub direction: [f64; 3],
}

/// What a run adds to the plan.
#[derive(Debug, Clone, PartialEq)]
pub struct RunOptions {
    /// Control ticks per second.
    pub rate: f64,
    /// Seconds simulated after the plan's end, holding its final point.
    pub hold: f64,
    /// Add the plan's recourse `tau += K f` with the true disturbance f.
    pub oracle: bool,
    pub push: Option<Push>,
    /// A mass (kg) hanging at the disturbance point: its weight, from the start.
    pub payload: f64,
}

/// Everything recorded at each control tick.
#[derive(Debug, Default)]
pub struct Trace {
    pub times: Vec<f64>,
    pub q_ref: Vec<Vec<f64>>,
    pub q: Vec<Vec<f64>>,
    pub v_ref: Vec<Vec<f64>>,
    pub v: Vec<Vec<f64>>,
    /// Planned (feed-forward, recourse included) and applied (after the effort clamp)
    /// joint torques.
    pub tau_ref: Vec<Vec<f64>>,
    pub tau: Vec<Vec<f64>>,
    /// Per tick and joint: the command was at or beyond the effort limit.
    pub saturated: Vec<Vec<bool>>,
    /// Per tick and contact: the contact frame's world position, whether its foot
    /// touches the terrain, and the terrain's force on it.
    pub feet: Vec<Vec<[f64; 3]>>,
    pub touching: Vec<Vec<bool>>,
    pub foot_forces: Vec<Vec<[f64; 3]>>,
    /// The disturbance point, simulated and planned.
    pub point: Vec<[f64; 3]>,
    pub point_ref: Vec<[f64; 3]>,
    /// The disturbance force at each tick (world).
    pub disturbance: Vec<[f64; 3]>,
    /// Why the run stopped early, if it did.
    pub unstable: Option<String>,
    /// The number of physics steps per control tick.
    pub substeps: usize,
}

fn frame_positions(
    robot: &Model,
    ws: &mut Workspace<f64>,
    q: &[f64],
    frames: &[usize],
) -> Vec<[f64; 3]> {
    let config: Configuration<f64> = robot.configuration(q);
    forward_kinematics(robot, ws, &config);
    frames
        .iter()
        .map(|&f| frame_placement(robot, ws, f).translation.0)
        .collect()
}

pub fn simulate(
    robot: &Model,
    contacts: &[StationaryContact],
    plan: &Plan,
    settings: &ContactSettings,
    options: &RunOptions,
) -> Result<Trace, String> {
    let ratio = 1.0 / (options.rate * settings.timestep);
    let substeps = ratio.round() as usize;
    if substeps == 0 || (ratio - substeps as f64).abs() > 1e-9 {
        return Err(format!(
            "the control period 1/{} s is not a whole number of physics steps of {} s",
            options.rate, settings.timestep
        ));
    }
    let mut sim = RobotSim::new(robot, contacts, &plan.q[0], settings)?;
    sim.set_state(&plan.q[0], &plan.v[0]);
    let joint_names = robot.joint_names();
    let gains = gains_for(&joint_names);
    let effort: Vec<f64> = robot.bodies[1..]
        .iter()
        .map(|b| b.limits.map_or(f64::INFINITY, |l| l.effort))
        .collect();
    let foot_frames: Vec<usize> = contacts
        .iter()
        .map(|c| {
            robot
                .frame_index(&c.frame)
                .ok_or_else(|| format!("no frame `{}`", c.frame))
        })
        .collect::<Result<_, _>>()?;
    // After the plan the robot is held at rest at its last point: the feed-forward is then
    // the torque of static balance there, not the last interval's, which also brakes
    // the motion to rest (a robot without a floating base keeps the last interval's).
    let last = &plan.q[plan.q.len() - 1];
    let hold_tau = (robot.base_dofs() == 6)
        .then(|| super::balance::static_balance_torques(robot, last, &foot_frames).ok())
        .flatten();
    let point_frame = match &plan.point {
        Some(name) => Some(
            robot
                .frame_index(name)
                .ok_or_else(|| format!("no frame `{name}`"))?,
        ),
        None => None,
    };
    if point_frame.is_none() && (options.push.is_some() || options.payload != 0.0) {
        return Err("the plan names no point for a push or payload (no robust block and no `start` position target)".into());
    }
    let point_body = point_frame.map(|f| sim.bodies[robot.frames[f].body]);
    let g = robot.gravity;
    let mut ws = Workspace::new(robot);
    let mut trace = Trace {
        substeps,
        ..Trace::default()
    };
    let total = plan.duration() + options.hold;
    let ticks = (total * options.rate).floor() as usize;
    let nu = joint_names.len();
    for tick in 0..=ticks {
        let t = tick as f64 / options.rate;
        let (q, v) = sim.state();
        let (q_ref, v_ref) = plan.reference(t);
        let k = plan.interval(t);
        let mut f = [0.0; 3];
        if let Some(p) = &options.push
            && t >= p.start
            && t < p.end
        {
            for (fi, d) in f.iter_mut().zip(p.direction) {
                *fi += p.force * d;
            }
        }
        for i in 0..3 {
            f[i] += options.payload * g[i];
        }
        let mut tau_ff = match &hold_tau {
            Some(hold) if t > plan.duration() => hold.clone(),
            _ => plan.tau[k].clone(),
        };
        if options.oracle
            && let Some(gain) = &plan.gain
        {
            let nf = gain[k].len() / nu;
            for j in 0..nu {
                tau_ff[j] += (0..nf.min(3))
                    .map(|c| gain[k][j * nf + c] * f[c])
                    .sum::<f64>();
            }
        }
        let command: Vec<f64> = (0..nu)
            .map(|j| gains[j].torque(tau_ff[j], q_ref[6 + j], v_ref[6 + j], q[6 + j], v[6 + j]))
            .collect();
        let saturated: Vec<bool> = (0..nu).map(|j| command[j].abs() >= effort[j]).collect();
        let applied: Vec<f64> = (0..nu)
            .map(|j| command[j].clamp(-effort[j], effort[j]))
            .collect();
        sim.set_torques(&command);
        let feet = frame_positions(robot, &mut ws, &q, &foot_frames);
        let point = point_frame.map(|pf| frame_positions(robot, &mut ws, &q, &[pf])[0]);
        let point_ref = point_frame.map(|pf| frame_positions(robot, &mut ws, &q_ref, &[pf])[0]);
        if let (Some(body), Some(p)) = (point_body, point) {
            // The force at the point: at the body's centre of mass plus its moment.
            let com = sim.sim.body_com(body);
            let r = [p[0] - com[0], p[1] - com[1], p[2] - com[2]];
            let torque = [
                r[1] * f[2] - r[2] * f[1],
                r[2] * f[0] - r[0] * f[2],
                r[0] * f[1] - r[1] * f[0],
            ];
            let wrench = sim.sim.xfrc_applied_mut(body);
            wrench[..3].copy_from_slice(&f);
            wrench[3..].copy_from_slice(&torque);
        }
        let mut touching = vec![false; contacts.len()];
        let mut forces = vec![[0.0; 3]; contacts.len()];
        for c in sim.sim.contacts() {
            for (k, &foot) in sim.foot_geoms.iter().enumerate() {
                let sign = if c.geoms[1] == foot {
                    1.0
                } else if c.geoms[0] == foot {
                    -1.0
                } else {
                    continue;
                };
                touching[k] = true;
                for (fi, cf) in forces[k].iter_mut().zip(c.force) {
                    *fi += sign * cf;
                }
            }
        }
        trace.times.push(t);
        trace.q.push(q);
        trace.v.push(v);
        trace.q_ref.push(q_ref);
        trace.v_ref.push(v_ref);
        trace.tau_ref.push(tau_ff);
        trace.tau.push(applied);
        trace.saturated.push(saturated);
        trace.feet.push(feet);
        trace.touching.push(touching);
        trace.foot_forces.push(forces);
        trace.point.push(point.unwrap_or_default());
        trace.point_ref.push(point_ref.unwrap_or_default());
        trace.disturbance.push(f);
        if tick == ticks {
            break;
        }
        for _ in 0..substeps {
            if let Err(e) = sim.sim.step() {
                trace.unstable = Some(e.to_string());
                return Ok(trace);
            }
        }
    }
    Ok(trace)
}
