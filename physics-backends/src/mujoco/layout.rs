//! The C structs of MuJoCo 2.2.2 (`mjmodel.h`, `mjdata.h` of Debian's libmujoco-dev), as
//! far as brace reads them. `MjModel` mirrors only the prefix up to `geom_bodyid` (it is
//! only ever read through a pointer MuJoCo allocated); `MjData` is mirrored whole.
//!
//! The offsets asserted at the end were printed by a C program compiled against the 2.2.2
//! headers (`offsetof`), so a field mirrored in the wrong place fails the build; the
//! run-time checks in [`super::Simulation`] catch a library of another version.

#![allow(non_snake_case, dead_code)]

use std::ffi::{c_int, c_void};
use std::mem::{offset_of, size_of};

/// `mjOption`: physics options.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct MjOption {
    pub timestep: f64,
    pub apirate: f64,
    pub impratio: f64,
    pub tolerance: f64,
    pub noslip_tolerance: f64,
    pub mpr_tolerance: f64,
    pub gravity: [f64; 3],
    pub wind: [f64; 3],
    pub magnetic: [f64; 3],
    pub density: f64,
    pub viscosity: f64,
    pub o_margin: f64,
    pub o_solref: [f64; 2],
    pub o_solimp: [f64; 5],
    pub integrator: c_int,
    pub collision: c_int,
    pub cone: c_int,
    pub jacobian: c_int,
    pub solver: c_int,
    pub iterations: c_int,
    pub noslip_iterations: c_int,
    pub mpr_iterations: c_int,
    pub disableflags: c_int,
    pub enableflags: c_int,
}

/// `mjVisual`: visualisation options, never read (floats and ints only: 140 four-byte
/// fields).
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct MjVisual {
    pub opaque: [u32; 140],
}

/// `mjStatistic`.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct MjStatistic {
    pub meaninertia: f64,
    pub meanmass: f64,
    pub meansize: f64,
    pub extent: f64,
    pub center: [f64; 3],
}

/// `mjContact`: one detected contact.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct MjContact {
    pub dist: f64,
    pub pos: [f64; 3],
    pub frame: [f64; 9],
    pub includemargin: f64,
    pub friction: [f64; 5],
    pub solref: [f64; 2],
    pub solimp: [f64; 5],
    pub mu: f64,
    pub H: [f64; 36],
    pub dim: c_int,
    pub geom1: c_int,
    pub geom2: c_int,
    pub exclude: c_int,
    pub efc_address: c_int,
}

#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct MjWarningStat {
    pub lastinfo: c_int,
    pub number: c_int,
}

#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct MjTimerStat {
    pub duration: f64,
    pub number: c_int,
}

#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct MjSolverStat {
    pub improvement: f64,
    pub gradient: f64,
    pub lineslope: f64,
    pub nactive: c_int,
    pub nchange: c_int,
    pub neval: c_int,
    pub nupdate: c_int,
}

/// `mjModel` up to `geom_bodyid` (the fields after it are never read).
#[repr(C)]
pub struct MjModel {
    pub nq: c_int,
    pub nv: c_int,
    pub nu: c_int,
    pub na: c_int,
    pub nbody: c_int,
    pub njnt: c_int,
    pub ngeom: c_int,
    pub nsite: c_int,
    pub ncam: c_int,
    pub nlight: c_int,
    pub nmesh: c_int,
    pub nmeshvert: c_int,
    pub nmeshtexvert: c_int,
    pub nmeshface: c_int,
    pub nmeshgraph: c_int,
    pub nskin: c_int,
    pub nskinvert: c_int,
    pub nskintexvert: c_int,
    pub nskinface: c_int,
    pub nskinbone: c_int,
    pub nskinbonevert: c_int,
    pub nhfield: c_int,
    pub nhfielddata: c_int,
    pub ntex: c_int,
    pub ntexdata: c_int,
    pub nmat: c_int,
    pub npair: c_int,
    pub nexclude: c_int,
    pub neq: c_int,
    pub ntendon: c_int,
    pub nwrap: c_int,
    pub nsensor: c_int,
    pub nnumeric: c_int,
    pub nnumericdata: c_int,
    pub ntext: c_int,
    pub ntextdata: c_int,
    pub ntuple: c_int,
    pub ntupledata: c_int,
    pub nkey: c_int,
    pub nmocap: c_int,
    pub nuser_body: c_int,
    pub nuser_jnt: c_int,
    pub nuser_geom: c_int,
    pub nuser_site: c_int,
    pub nuser_cam: c_int,
    pub nuser_tendon: c_int,
    pub nuser_actuator: c_int,
    pub nuser_sensor: c_int,
    pub nnames: c_int,
    pub nM: c_int,
    pub nD: c_int,
    pub nemax: c_int,
    pub njmax: c_int,
    pub nconmax: c_int,
    pub nstack: c_int,
    pub nuserdata: c_int,
    pub nsensordata: c_int,
    pub nbuffer: c_int,
    pub opt: MjOption,
    pub vis: MjVisual,
    pub stat: MjStatistic,
    pub buffer: *mut c_void,
    pub qpos0: *mut f64,
    pub qpos_spring: *mut f64,
    pub body_parentid: *mut c_int,
    pub body_rootid: *mut c_int,
    pub body_weldid: *mut c_int,
    pub body_mocapid: *mut c_int,
    pub body_jntnum: *mut c_int,
    pub body_jntadr: *mut c_int,
    pub body_dofnum: *mut c_int,
    pub body_dofadr: *mut c_int,
    pub body_geomnum: *mut c_int,
    pub body_geomadr: *mut c_int,
    pub body_simple: *mut u8,
    pub body_sameframe: *mut u8,
    pub body_pos: *mut f64,
    pub body_quat: *mut f64,
    pub body_ipos: *mut f64,
    pub body_iquat: *mut f64,
    pub body_mass: *mut f64,
    pub body_subtreemass: *mut f64,
    pub body_inertia: *mut f64,
    pub body_invweight0: *mut f64,
    pub body_user: *mut f64,
    pub jnt_type: *mut c_int,
    pub jnt_qposadr: *mut c_int,
    pub jnt_dofadr: *mut c_int,
    pub jnt_bodyid: *mut c_int,
    pub jnt_group: *mut c_int,
    pub jnt_limited: *mut u8,
    pub jnt_solref: *mut f64,
    pub jnt_solimp: *mut f64,
    pub jnt_pos: *mut f64,
    pub jnt_axis: *mut f64,
    pub jnt_stiffness: *mut f64,
    pub jnt_range: *mut f64,
    pub jnt_margin: *mut f64,
    pub jnt_user: *mut f64,
    pub dof_bodyid: *mut c_int,
    pub dof_jntid: *mut c_int,
    pub dof_parentid: *mut c_int,
    pub dof_Madr: *mut c_int,
    pub dof_simplenum: *mut c_int,
    pub dof_solref: *mut f64,
    pub dof_solimp: *mut f64,
    pub dof_frictionloss: *mut f64,
    pub dof_armature: *mut f64,
    pub dof_damping: *mut f64,
    pub dof_invweight0: *mut f64,
    pub dof_M0: *mut f64,
    pub geom_type: *mut c_int,
    pub geom_contype: *mut c_int,
    pub geom_conaffinity: *mut c_int,
    pub geom_condim: *mut c_int,
    pub geom_bodyid: *mut c_int,
}

/// `mjData`, whole.
#[repr(C)]
pub struct MjData {
    pub nstack: c_int,
    pub nbuffer: c_int,
    pub pstack: c_int,
    pub maxuse_stack: c_int,
    pub maxuse_con: c_int,
    pub maxuse_efc: c_int,
    pub warning: [MjWarningStat; 8],
    pub timer: [MjTimerStat; 13],
    pub solver: [MjSolverStat; 1000],
    pub solver_iter: c_int,
    pub solver_nnz: c_int,
    pub solver_fwdinv: [f64; 2],
    pub ne: c_int,
    pub nf: c_int,
    pub nefc: c_int,
    pub ncon: c_int,
    pub time: f64,
    pub energy: [f64; 2],
    pub buffer: *mut c_void,
    pub stack: *mut f64,
    pub qpos: *mut f64,
    pub qvel: *mut f64,
    pub act: *mut f64,
    pub qacc_warmstart: *mut f64,
    pub ctrl: *mut f64,
    pub qfrc_applied: *mut f64,
    pub xfrc_applied: *mut f64,
    pub mocap_pos: *mut f64,
    pub mocap_quat: *mut f64,
    pub qacc: *mut f64,
    pub act_dot: *mut f64,
    pub userdata: *mut f64,
    pub sensordata: *mut f64,
    pub xpos: *mut f64,
    pub xquat: *mut f64,
    pub xmat: *mut f64,
    pub xipos: *mut f64,
    pub ximat: *mut f64,
    pub xanchor: *mut f64,
    pub xaxis: *mut f64,
    pub geom_xpos: *mut f64,
    pub geom_xmat: *mut f64,
    pub site_xpos: *mut f64,
    pub site_xmat: *mut f64,
    pub cam_xpos: *mut f64,
    pub cam_xmat: *mut f64,
    pub light_xpos: *mut f64,
    pub light_xdir: *mut f64,
    pub subtree_com: *mut f64,
    pub cdof: *mut f64,
    pub cinert: *mut f64,
    pub ten_wrapadr: *mut c_int,
    pub ten_wrapnum: *mut c_int,
    pub ten_J_rownnz: *mut c_int,
    pub ten_J_rowadr: *mut c_int,
    pub ten_J_colind: *mut c_int,
    pub ten_length: *mut f64,
    pub ten_J: *mut f64,
    pub wrap_obj: *mut c_int,
    pub wrap_xpos: *mut f64,
    pub actuator_length: *mut f64,
    pub actuator_moment: *mut f64,
    pub crb: *mut f64,
    pub qM: *mut f64,
    pub qLD: *mut f64,
    pub qLDiagInv: *mut f64,
    pub qLDiagSqrtInv: *mut f64,
    pub contact: *mut MjContact,
    pub efc_type: *mut c_int,
    pub efc_id: *mut c_int,
    pub efc_J_rownnz: *mut c_int,
    pub efc_J_rowadr: *mut c_int,
    pub efc_J_rowsuper: *mut c_int,
    pub efc_J_colind: *mut c_int,
    pub efc_JT_rownnz: *mut c_int,
    pub efc_JT_rowadr: *mut c_int,
    pub efc_JT_rowsuper: *mut c_int,
    pub efc_JT_colind: *mut c_int,
    pub efc_J: *mut f64,
    pub efc_JT: *mut f64,
    pub efc_pos: *mut f64,
    pub efc_margin: *mut f64,
    pub efc_frictionloss: *mut f64,
    pub efc_diagApprox: *mut f64,
    pub efc_KBIP: *mut f64,
    pub efc_D: *mut f64,
    pub efc_R: *mut f64,
    pub efc_AR_rownnz: *mut c_int,
    pub efc_AR_rowadr: *mut c_int,
    pub efc_AR_colind: *mut c_int,
    pub efc_AR: *mut f64,
    pub ten_velocity: *mut f64,
    pub actuator_velocity: *mut f64,
    pub cvel: *mut f64,
    pub cdof_dot: *mut f64,
    pub qfrc_bias: *mut f64,
    pub qfrc_passive: *mut f64,
    pub efc_vel: *mut f64,
    pub efc_aref: *mut f64,
    pub subtree_linvel: *mut f64,
    pub subtree_angmom: *mut f64,
    pub qH: *mut f64,
    pub qHDiagInv: *mut f64,
    pub D_rownnz: *mut c_int,
    pub D_rowadr: *mut c_int,
    pub D_colind: *mut c_int,
    pub qDeriv: *mut f64,
    pub qLU: *mut f64,
    pub actuator_force: *mut f64,
    pub qfrc_actuator: *mut f64,
    pub qfrc_smooth: *mut f64,
    pub qacc_smooth: *mut f64,
    pub efc_b: *mut f64,
    pub efc_force: *mut f64,
    pub efc_state: *mut c_int,
    pub qfrc_constraint: *mut f64,
    pub qfrc_inverse: *mut f64,
    pub cacc: *mut f64,
    pub cfrc_int: *mut f64,
    pub cfrc_ext: *mut f64,
}

/// `mjtObj` values passed to `mj_name2id`.
pub const OBJ_BODY: c_int = 1;
pub const OBJ_JOINT: c_int = 3;
pub const OBJ_GEOM: c_int = 5;
pub const OBJ_ACTUATOR: c_int = 18;

/// `mjtWarning` indices into `MjData::warning` that mean the state is no longer valid.
pub const WARN_BADQPOS: usize = 4;
pub const WARN_BADQVEL: usize = 5;
pub const WARN_BADQACC: usize = 6;
pub const WARN_CONTACTFULL: usize = 1;
pub const WARN_CNSTRFULL: usize = 2;

// Sizes and offsets from `offsetof`/`sizeof` in C against the 2.2.2 headers (x86_64).
const _: () = {
    assert!(size_of::<MjOption>() == 240);
    assert!(size_of::<MjVisual>() == 560);
    assert!(size_of::<MjStatistic>() == 56);
    assert!(size_of::<MjContact>() == 528);
    assert!(size_of::<MjData>() == 41176);
    assert!(offset_of!(MjModel, opt) == 232);
    assert!(offset_of!(MjModel, vis) == 472);
    assert!(offset_of!(MjModel, stat) == 1032);
    assert!(offset_of!(MjModel, buffer) == 1088);
    assert!(offset_of!(MjModel, qpos0) == 1096);
    assert!(offset_of!(MjModel, body_mass) == 1240);
    assert!(offset_of!(MjModel, jnt_qposadr) == 1288);
    assert!(offset_of!(MjModel, geom_bodyid) == 1520);
    assert!(offset_of!(MjModel, opt) + offset_of!(MjOption, cone) == 440);
    assert!(offset_of!(MjModel, opt) + offset_of!(MjOption, impratio) == 248);
    assert!(offset_of!(MjData, warning) == 24);
    assert!(offset_of!(MjData, ncon) == 40332);
    assert!(offset_of!(MjData, time) == 40336);
    assert!(offset_of!(MjData, buffer) == 40360);
    assert!(offset_of!(MjData, qpos) == 40376);
    assert!(offset_of!(MjData, ctrl) == 40408);
    assert!(offset_of!(MjData, xfrc_applied) == 40424);
    assert!(offset_of!(MjData, xpos) == 40480);
    assert!(offset_of!(MjData, qM) == 40720);
    assert!(offset_of!(MjData, contact) == 40752);
    assert!(offset_of!(MjData, qfrc_bias) == 40976);
    assert!(offset_of!(MjData, qfrc_constraint) == 41136);
    assert!(offset_of!(MjData, cfrc_ext) == 41168);
    assert!(offset_of!(MjContact, pos) == 8);
    assert!(offset_of!(MjContact, frame) == 32);
    assert!(offset_of!(MjContact, geom1) == 508);
    assert!(offset_of!(MjContact, efc_address) == 520);
};
