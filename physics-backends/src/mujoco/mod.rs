//! MuJoCo 2.2.2 through its C interface (Debian `libmujoco-dev`), loaded at run time.
//!
//! A [`Simulation`] owns one `mjModel` and its `mjData`. Loading checks the model against
//! what the MJCF text declares ([`mjcf_counts`]) and the state MuJoCo resets to against the
//! model's defaults, so that a layout mismatch (another MuJoCo version behind the same
//! file name) is an error, not garbage.

mod ffi;
mod layout;
mod mjcf_counts;

use std::ffi::{CString, c_char, c_int};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::PhysicsError;
use layout::{MjData, MjModel};
pub use mjcf_counts::{MjcfCounts, count as count_mjcf};

/// `true` when MuJoCo can be loaded on this machine.
pub fn is_available() -> bool {
    ffi::api().is_ok()
}

/// Why MuJoCo cannot be used here, if it cannot (the message names the package).
pub fn unavailable_reason() -> Option<String> {
    ffi::api().err().map(|e| e.to_string())
}

/// One detected contact (after [`Simulation::forward`] or [`Simulation::step`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Contact {
    /// The two geoms' ids; the normal points from the first to the second.
    pub geoms: [usize; 2],
    /// The bodies the geoms belong to.
    pub bodies: [usize; 2],
    /// World position (midway between the surfaces).
    pub position: [f64; 3],
    /// Unit normal, from the first geom to the second (world frame).
    pub normal: [f64; 3],
    /// Signed distance between the surfaces (negative: penetration).
    pub distance: f64,
    /// The force the first geom exerts on the second, world frame (its normal part is
    /// `force . normal`, non-negative).
    pub force: [f64; 3],
    /// Tangential friction coefficient MuJoCo used.
    pub friction: f64,
}

/// An `mjModel` with its `mjData`.
pub struct Simulation {
    api: &'static ffi::Api,
    model: *mut MjModel,
    data: *mut MjData,
    /// Warning counts after the last check ([`layout::WARN_BADQACC`] ...).
    warnings_seen: [c_int; 8],
}

// SAFETY: the model and data are owned and only reached through &self/&mut self.
unsafe impl Send for Simulation {}

impl Drop for Simulation {
    fn drop(&mut self) {
        // SAFETY: both were created by MuJoCo and are freed exactly once.
        unsafe {
            (self.api.delete_data)(self.data);
            (self.api.delete_model)(self.model);
        }
    }
}

impl Simulation {
    /// Compiles an MJCF document. MuJoCo's own error message is returned when it rejects
    /// the model; the model's sizes are checked against the document's.
    pub fn from_mjcf(xml: &str) -> Result<Self, PhysicsError> {
        let api = ffi::api()?;
        let expected = count_mjcf(xml);
        let model = load(api, xml)?;
        // SAFETY: `model` is a live model; MuJoCo returns null when out of memory.
        let data = unsafe { (api.make_data)(model) };
        if data.is_null() {
            // SAFETY: `model` is live and freed once.
            unsafe { (api.delete_model)(model) };
            return Err(PhysicsError::Load("mj_makeData failed".into()));
        }
        let mut sim = Simulation {
            api,
            model,
            data,
            warnings_seen: [0; 8],
        };
        sim.check(&expected)?;
        sim.forward();
        Ok(sim)
    }

    /// The sizes and values a wrong struct layout would get wrong.
    fn check(&mut self, expected: &MjcfCounts) -> Result<(), PhysicsError> {
        let m = self.m();
        let found = [
            ("nbody", m.nbody, expected.nbody),
            ("njnt", m.njnt, expected.njnt),
            ("nq", m.nq, expected.nq),
            ("nv", m.nv, expected.nv),
            ("ngeom", m.ngeom, expected.ngeom),
            ("nu", m.nu, expected.nu),
        ];
        for (name, got, want) in found {
            if usize::try_from(got).ok() != Some(want) {
                return Err(PhysicsError::Layout(format!(
                    "{name} is {got} but the MJCF declares {want}"
                )));
            }
        }
        let timestep = expected.timestep.unwrap_or(0.002);
        if m.opt.timestep != timestep {
            return Err(PhysicsError::Layout(format!(
                "the timestep is {} but the MJCF declares {timestep}",
                m.opt.timestep
            )));
        }
        for &(body, mass) in &expected.masses {
            let got = self.body_masses()[body];
            if (got - mass).abs() > 1e-12 * mass.abs().max(1.0) {
                return Err(PhysicsError::Layout(format!(
                    "body {body} has mass {got} but the MJCF declares {mass}"
                )));
            }
        }
        // SAFETY: live model and data.
        unsafe { (self.api.reset_data)(self.model, self.data) };
        // SAFETY: qpos0 has nq entries in the model's buffer.
        let qpos0 = unsafe { slice(self.m().qpos0, self.m().nq) }.to_vec();
        if self.time() != 0.0 || self.qpos() != qpos0.as_slice() {
            return Err(PhysicsError::Layout(
                "the reset state is not the model's default (time 0, qpos0)".into(),
            ));
        }
        Ok(())
    }

    fn m(&self) -> &MjModel {
        // SAFETY: live for as long as self.
        unsafe { &*self.model }
    }

    fn d(&self) -> &MjData {
        // SAFETY: live for as long as self.
        unsafe { &*self.data }
    }

    pub fn nq(&self) -> usize {
        self.m().nq as usize
    }

    pub fn nv(&self) -> usize {
        self.m().nv as usize
    }

    pub fn nu(&self) -> usize {
        self.m().nu as usize
    }

    pub fn nbody(&self) -> usize {
        self.m().nbody as usize
    }

    /// The physics step (s).
    pub fn timestep(&self) -> f64 {
        self.m().opt.timestep
    }

    /// Gravity (world frame, m/s^2).
    pub fn gravity(&self) -> [f64; 3] {
        self.m().opt.gravity
    }

    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.d().time
    }

    /// Each body's mass (world body first).
    pub fn body_masses(&self) -> &[f64] {
        // SAFETY: nbody entries in the model's buffer.
        unsafe { slice(self.m().body_mass, self.m().nbody) }
    }

    pub fn qpos(&self) -> &[f64] {
        // SAFETY: nq entries in the data's buffer, borrowed with self.
        unsafe { slice(self.d().qpos, self.m().nq) }
    }

    pub fn qpos_mut(&mut self) -> &mut [f64] {
        // SAFETY: as `qpos`, borrowed mutably with self.
        unsafe { slice_mut(self.d().qpos, self.m().nq) }
    }

    pub fn qvel(&self) -> &[f64] {
        // SAFETY: nv entries.
        unsafe { slice(self.d().qvel, self.m().nv) }
    }

    pub fn qvel_mut(&mut self) -> &mut [f64] {
        // SAFETY: nv entries.
        unsafe { slice_mut(self.d().qvel, self.m().nv) }
    }

    /// Accelerations of the last step or forward pass.
    pub fn qacc(&self) -> &[f64] {
        // SAFETY: nv entries.
        unsafe { slice(self.d().qacc, self.m().nv) }
    }

    /// Actuator controls (one per actuator, in MJCF order).
    pub fn ctrl_mut(&mut self) -> &mut [f64] {
        // SAFETY: nu entries.
        unsafe { slice_mut(self.d().ctrl, self.m().nu) }
    }

    pub fn ctrl(&self) -> &[f64] {
        // SAFETY: nu entries.
        unsafe { slice(self.d().ctrl, self.m().nu) }
    }

    /// Generalised forces added to the dynamics (nv).
    pub fn qfrc_applied_mut(&mut self) -> &mut [f64] {
        // SAFETY: nv entries.
        unsafe { slice_mut(self.d().qfrc_applied, self.m().nv) }
    }

    /// Force and torque applied at a body's centre of mass, world frame:
    /// `[fx, fy, fz, tx, ty, tz]`.
    pub fn xfrc_applied_mut(&mut self, body: usize) -> &mut [f64] {
        let all = self.nbody() * 6;
        // SAFETY: nbody x 6 entries.
        let forces = unsafe { slice_mut(self.d().xfrc_applied, all as c_int) };
        &mut forces[body * 6..body * 6 + 6]
    }

    /// A body's frame origin in the world (after a forward pass or step).
    pub fn body_position(&self, body: usize) -> [f64; 3] {
        // SAFETY: nbody x 3 entries.
        let xpos = unsafe { slice(self.d().xpos, self.m().nbody * 3) };
        [xpos[3 * body], xpos[3 * body + 1], xpos[3 * body + 2]]
    }

    /// A body's orientation in the world as a quaternion `[w, x, y, z]`.
    pub fn body_quaternion(&self, body: usize) -> [f64; 4] {
        // SAFETY: nbody x 4 entries.
        let xquat = unsafe { slice(self.d().xquat, self.m().nbody * 4) };
        let q = &xquat[4 * body..4 * body + 4];
        [q[0], q[1], q[2], q[3]]
    }

    /// A body's centre of mass in the world.
    pub fn body_com(&self, body: usize) -> [f64; 3] {
        // SAFETY: nbody x 3 entries.
        let xipos = unsafe { slice(self.d().xipos, self.m().nbody * 3) };
        [xipos[3 * body], xipos[3 * body + 1], xipos[3 * body + 2]]
    }

    fn id(&self, kind: c_int, what: &str, name: &str) -> Result<usize, PhysicsError> {
        let unknown = || PhysicsError::UnknownName(format!("{what} `{name}`"));
        let c_name = CString::new(name).map_err(|_| unknown())?;
        // SAFETY: live model, NUL-terminated name.
        let id = unsafe { (self.api.name2id)(self.model, kind, c_name.as_ptr()) };
        usize::try_from(id).map_err(|_| unknown())
    }

    pub fn body_id(&self, name: &str) -> Result<usize, PhysicsError> {
        self.id(layout::OBJ_BODY, "body", name)
    }

    pub fn geom_id(&self, name: &str) -> Result<usize, PhysicsError> {
        self.id(layout::OBJ_GEOM, "geom", name)
    }

    pub fn actuator_id(&self, name: &str) -> Result<usize, PhysicsError> {
        self.id(layout::OBJ_ACTUATOR, "actuator", name)
    }

    /// A joint's first index into qpos and into qvel.
    pub fn joint_addresses(&self, name: &str) -> Result<(usize, usize), PhysicsError> {
        let joint = self.id(layout::OBJ_JOINT, "joint", name)?;
        let m = self.m();
        // SAFETY: njnt entries each.
        let (qpos, dof) = unsafe { (slice(m.jnt_qposadr, m.njnt), slice(m.jnt_dofadr, m.njnt)) };
        Ok((qpos[joint] as usize, dof[joint] as usize))
    }

    /// The body a geom belongs to.
    pub fn geom_body(&self, geom: usize) -> usize {
        // SAFETY: ngeom entries.
        let bodies = unsafe { slice(self.m().geom_bodyid, self.m().ngeom) };
        bodies[geom] as usize
    }

    /// Positions, velocities, kinematics, contacts and forces at the current state,
    /// without advancing time.
    pub fn forward(&mut self) {
        // SAFETY: live model and data.
        unsafe { (self.api.forward)(self.model, self.data) };
    }

    /// Resets the state to the model's defaults (time 0).
    pub fn reset(&mut self) {
        // SAFETY: live model and data.
        unsafe { (self.api.reset_data)(self.model, self.data) };
        self.warnings_seen = [0; 8];
    }

    /// Advances one timestep. An error when MuJoCo found the state invalid (it then resets
    /// it) or ran out of room for contacts or constraints. MuJoCo integrates last, so body
    /// positions, contacts and forces read afterwards are those of the state the step
    /// started from (the ones that produced it); [`Simulation::forward`] brings them to the
    /// new state.
    pub fn step(&mut self) -> Result<(), PhysicsError> {
        // SAFETY: live model and data.
        unsafe { (self.api.step)(self.model, self.data) };
        self.check_warnings()
    }

    fn check_warnings(&mut self) -> Result<(), PhysicsError> {
        const FATAL: [(usize, &str); 5] = [
            (layout::WARN_BADQPOS, "a non-finite position"),
            (layout::WARN_BADQVEL, "a non-finite velocity"),
            (layout::WARN_BADQACC, "a non-finite or huge acceleration"),
            (
                layout::WARN_CONTACTFULL,
                "more contacts than the model allows",
            ),
            (
                layout::WARN_CNSTRFULL,
                "more constraint rows than the model allows",
            ),
        ];
        let time = self.time();
        for (index, what) in FATAL {
            let number = self.d().warning[index].number;
            if number > self.warnings_seen[index] {
                self.warnings_seen[index] = number;
                return Err(PhysicsError::Unstable(format!("{what} at t = {time:.4} s")));
            }
        }
        Ok(())
    }

    /// The joint-space inertia matrix at the last forward pass, dense row-major nv x nv.
    pub fn mass_matrix(&self) -> Vec<f64> {
        let nv = self.nv();
        let mut dense = vec![0.0; nv * nv];
        // SAFETY: `dense` has nv*nv entries; qM holds nM entries of the live data.
        unsafe { (self.api.full_m)(self.model, dense.as_mut_ptr(), self.d().qM) };
        dense
    }

    /// Coriolis, centrifugal and gravity forces `C(q, v)` at the last forward pass (nv).
    pub fn bias_forces(&self) -> &[f64] {
        // SAFETY: nv entries.
        unsafe { slice(self.d().qfrc_bias, self.m().nv) }
    }

    /// Inverse dynamics `M(q) qacc + C(q, v)` at the last forward pass's state (nv):
    /// MuJoCo's recursive Newton-Euler with the given accelerations.
    pub fn inverse_dynamics(&mut self, qacc: &[f64]) -> Vec<f64> {
        let nv = self.nv();
        assert_eq!(
            qacc.len(),
            nv,
            "inverse_dynamics: qacc has {} entries, nv is {nv}",
            qacc.len()
        );
        // SAFETY: nv entries of qacc, which mj_rne reads when flg_acc is 1.
        unsafe { slice_mut(self.d().qacc, self.m().nv) }.copy_from_slice(qacc);
        let mut out = vec![0.0; nv];
        // SAFETY: `out` has nv entries.
        unsafe { (self.api.rne)(self.model, self.data, 1, out.as_mut_ptr()) };
        out
    }

    /// Generalised forces of the actuators at the last step or forward pass (nv).
    pub fn actuator_forces(&self) -> &[f64] {
        // SAFETY: nv entries.
        unsafe { slice(self.d().qfrc_actuator, self.m().nv) }
    }

    /// Generalised constraint (contact, limit) forces at the last step or forward pass.
    pub fn constraint_forces(&self) -> &[f64] {
        // SAFETY: nv entries.
        unsafe { slice(self.d().qfrc_constraint, self.m().nv) }
    }

    /// The contacts found at the last step or forward pass, with their forces.
    pub fn contacts(&self) -> Vec<Contact> {
        let n = self.d().ncon.max(0) as usize;
        let mut out = Vec::with_capacity(n);
        for i in 0..n {
            // SAFETY: ncon <= nconmax contacts are live in the data's buffer.
            let c = unsafe { &*self.d().contact.add(i) };
            let mut local = [0.0; 6];
            // SAFETY: `local` has the 6 entries mj_contactForce writes.
            unsafe {
                (self.api.contact_force)(self.model, self.data, i as c_int, local.as_mut_ptr())
            };
            let f = &c.frame;
            let force = std::array::from_fn(|k| {
                f[k] * local[0] + f[3 + k] * local[1] + f[6 + k] * local[2]
            });
            let geoms = [c.geom1 as usize, c.geom2 as usize];
            out.push(Contact {
                geoms,
                bodies: geoms.map(|g| self.geom_body(g)),
                position: c.pos,
                normal: [f[0], f[1], f[2]],
                distance: c.dist,
                force,
                friction: c.friction[0],
            });
        }
        out
    }
}

/// A unique temporary file per load (MuJoCo 2.2.2 reads MJCF from a file or a VFS whose
/// fixed arrays are 2 MB; a file is simpler).
fn load(api: &ffi::Api, xml: &str) -> Result<*mut MjModel, PhysicsError> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let path = std::env::temp_dir().join(format!(
        "brace-mjcf-{}-{}.xml",
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    std::fs::write(&path, xml)
        .map_err(|e| PhysicsError::Load(format!("cannot write {}: {e}", path.display())))?;
    let c_path = CString::new(path.to_string_lossy().as_bytes())
        .map_err(|_| PhysicsError::Load("temporary path with a NUL byte".into()))?;
    let mut error = [0 as c_char; 1000];
    let model = {
        let _guard = ffi::LOAD_LOCK.lock().unwrap_or_else(|p| p.into_inner());
        // SAFETY: NUL-terminated path; `error` has the length passed.
        unsafe { (api.load_xml)(c_path.as_ptr(), std::ptr::null(), error.as_mut_ptr(), 1000) }
    };
    let _ = std::fs::remove_file(&path);
    if model.is_null() {
        // SAFETY: MuJoCo writes a NUL-terminated message into `error`.
        let message = unsafe { std::ffi::CStr::from_ptr(error.as_ptr()) };
        let message = message.to_string_lossy().trim().to_string();
        return Err(PhysicsError::Load(if message.is_empty() {
            "no message".into()
        } else {
            message
        }));
    }
    Ok(model)
}

/// # Safety
/// `ptr` points to `len` live values that outlive the borrow.
unsafe fn slice<'a, T>(ptr: *const T, len: c_int) -> &'a [T] {
    if len <= 0 {
        return &[];
    }
    // SAFETY: by the caller.
    unsafe { std::slice::from_raw_parts(ptr, len as usize) }
}

/// # Safety
/// As [`slice`], with no other live borrow of the values.
unsafe fn slice_mut<'a, T>(ptr: *mut T, len: c_int) -> &'a mut [T] {
    if len <= 0 {
        return &mut [];
    }
    // SAFETY: by the caller.
    unsafe { std::slice::from_raw_parts_mut(ptr, len as usize) }
}
