//! A robot in MuJoCo addressed in brace's coordinates: q = [p; MRP psi; joints] and
//! v = [p_dot world; omega base; joint rates] (the paper's eq. 1), which is also the
//! order and meaning of a MuJoCo free joint's qvel (linear velocity in world axes, angular
//! in the body's), so velocities and generalised forces map entry for entry; only the
//! orientation changes form (MRP <-> quaternion).

use brace_physics::{PhysicsError, Simulation};

use super::mjcf::write_mjcf;
use super::settings::ContactSettings;
use super::terrain::StationaryContact;
use crate::robot::spatial::Vec3;
use crate::robot::{Model, mrp_from_quaternion, quaternion_from_mrp};

/// A MuJoCo simulation of a brace robot with its index maps.
pub struct RobotSim {
    pub sim: Simulation,
    /// qpos address of each actuated joint, in brace's joint order.
    joint_qpos: Vec<usize>,
    /// qvel address of each actuated joint.
    joint_dof: Vec<usize>,
    /// Actuator index of each actuated joint.
    actuators: Vec<usize>,
    /// The MuJoCo body of each brace body.
    pub bodies: Vec<usize>,
    /// The foot geom of each contact.
    pub foot_geoms: Vec<usize>,
    /// The terrain geom of each contact.
    pub terrain_geoms: Vec<usize>,
}

impl RobotSim {
    /// The MJCF of [`write_mjcf`], loaded and set to `q0` at rest.
    pub fn new(
        robot: &Model,
        contacts: &[StationaryContact],
        q0: &[f64],
        settings: &ContactSettings,
    ) -> Result<Self, String> {
        let xml = write_mjcf(robot, contacts, q0, settings)?;
        let sim = Simulation::from_mjcf(&xml).map_err(|e| e.to_string())?;
        let name_error = |e: PhysicsError| e.to_string();
        let mut joint_qpos = Vec::new();
        let mut joint_dof = Vec::new();
        let mut actuators = Vec::new();
        for name in robot.joint_names() {
            let (q, v) = sim.joint_addresses(name).map_err(name_error)?;
            joint_qpos.push(q);
            joint_dof.push(v);
            actuators.push(sim.actuator_id(name).map_err(name_error)?);
        }
        let bodies = robot
            .bodies
            .iter()
            .map(|b| sim.body_id(&b.link))
            .collect::<Result<Vec<_>, _>>()
            .map_err(name_error)?;
        let mut foot_geoms = Vec::new();
        let mut terrain_geoms = Vec::new();
        for (k, c) in contacts.iter().enumerate() {
            foot_geoms.push(
                sim.geom_id(&format!("foot_{}", c.frame))
                    .map_err(name_error)?,
            );
            terrain_geoms.push(sim.geom_id(&format!("terrain_{k}")).map_err(name_error)?);
        }
        let mut out = RobotSim {
            sim,
            joint_qpos,
            joint_dof,
            actuators,
            bodies,
            foot_geoms,
            terrain_geoms,
        };
        out.set_state(q0, &vec![0.0; robot.nv()]);
        Ok(out)
    }

    /// Sets the state from brace's q and v and runs a forward pass.
    pub fn set_state(&mut self, q: &[f64], v: &[f64]) {
        let quat = quaternion_from_mrp(&Vec3([q[3], q[4], q[5]])); // (x, y, z, w)
        let qpos = self.sim.qpos_mut();
        qpos[..3].copy_from_slice(&q[..3]);
        qpos[3..7].copy_from_slice(&[quat[3], quat[0], quat[1], quat[2]]);
        for (j, &a) in self.joint_qpos.iter().enumerate() {
            qpos[a] = q[6 + j];
        }
        let qvel = self.sim.qvel_mut();
        qvel[..6].copy_from_slice(&v[..6]);
        for (j, &a) in self.joint_dof.iter().enumerate() {
            qvel[a] = v[6 + j];
        }
        self.sim.forward();
    }

    /// brace's q and v of the current state (the MRP with |psi| <= 1).
    pub fn state(&self) -> (Vec<f64>, Vec<f64>) {
        let qpos = self.sim.qpos();
        let qvel = self.sim.qvel();
        let n = self.joint_qpos.len();
        let mut q = Vec::with_capacity(6 + n);
        q.extend_from_slice(&qpos[..3]);
        q.extend_from_slice(&mrp_from_quaternion([qpos[4], qpos[5], qpos[6], qpos[3]]));
        q.extend(self.joint_qpos.iter().map(|&a| qpos[a]));
        let mut v = Vec::with_capacity(6 + n);
        v.extend_from_slice(&qvel[..6]);
        v.extend(self.joint_dof.iter().map(|&a| qvel[a]));
        (q, v)
    }

    /// Joint torques (brace's joint order) as the motors' controls; MuJoCo clamps them at
    /// the effort limits.
    pub fn set_torques(&mut self, tau: &[f64]) {
        let ctrl = self.sim.ctrl_mut();
        for (j, &a) in self.actuators.iter().enumerate() {
            ctrl[a] = tau[j];
        }
    }

    /// A brace-ordered vector of nv generalised entries from MuJoCo's dof order.
    pub fn to_brace_v(&self, mujoco: &[f64]) -> Vec<f64> {
        let mut v = mujoco[..6].to_vec();
        v.extend(self.joint_dof.iter().map(|&a| mujoco[a]));
        v
    }

    /// Mass matrix at the current state in brace's v order (rows).
    pub fn mass_matrix(&self) -> Vec<Vec<f64>> {
        let nv = self.sim.nv();
        let dense = self.sim.mass_matrix();
        let order: Vec<usize> = (0..6).chain(self.joint_dof.iter().copied()).collect();
        order
            .iter()
            .map(|&i| order.iter().map(|&j| dense[i * nv + j]).collect())
            .collect()
    }
}
