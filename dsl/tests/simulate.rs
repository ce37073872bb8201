//! The flagship robot in MuJoCo (dsl/src/sim): the MJCF brace writes is the robot brace
//! plans for (mass matrix and bias forces at a state against brace's own dynamics), the
//! terrain is the model's contacts, and the robot stands at its standing posture under the
//! PD controller with the static-balance feed-forward and no plan. Without MuJoCo
//! the tests are skipped with a message, unless `BRACE_REQUIRE_BACKENDS=1` (set by
//! scripts/test.sh), where that is a failure.

use std::path::Path;

use brace_dsl::check::ir::{Init, Model};
use brace_dsl::robot::{self, frame_position};
use brace_dsl::sim::{
    ContactSettings, RobotSim, gains_for, static_balance_torques, stationary_contacts,
};

fn mujoco() -> bool {
    if let Some(reason) = brace_physics::unavailable_reason() {
        if std::env::var("BRACE_REQUIRE_BACKENDS").as_deref() == Ok("1") {
            panic!("BRACE_REQUIRE_BACKENDS=1 but MuJoCo is unavailable: {reason}");
        }
        eprintln!("skipped: {reason}");
        return false;
    }
    true
}

fn flagship(scenario: &str) -> Model {
    let file = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../std-lib/models/anymal_kinova/pick_and_place.brace");
    let options = brace_dsl::Options::default()
        .set("scenario", scenario)
        .set("objective", "G1");
    brace_dsl::load_file_with(&file, &options).unwrap().model
}

fn robot_of(model: &Model) -> robot::Model {
    let r = &model.robots[0];
    r.source.load(r.base).unwrap()
}

/// A decision's constant initial guess.
fn guess(model: &Model, name: &str) -> Vec<f64> {
    let decl = model
        .states
        .iter()
        .chain(&model.controls)
        .find(|d| d.name == name)
        .unwrap();
    let Init::Const(value) = &decl.init else {
        panic!("{name} has no constant guess: {:?}", decl.init)
    };
    value.data.clone()
}

#[test]
fn the_terrain_comes_from_the_models_contacts() {
    let flat = stationary_contacts(&flagship("flat")).unwrap();
    assert_eq!(flat.len(), 4);
    assert_eq!(flat[0].frame, "LF_FOOT");
    assert!(
        flat.iter()
            .all(|c| c.normal == [0.0, 0.0, 1.0] && c.mu == 0.7)
    );
    let ramp = stationary_contacts(&flagship("ramp")).unwrap();
    let tilt = 20f64.to_radians();
    assert!(
        (ramp[0].normal[0] + tilt.sin()).abs() < 1e-12,
        "{:?}",
        ramp[0]
    );
    assert_eq!(ramp[1].normal, [0.0, 0.0, 1.0]);
    let handstand = stationary_contacts(&flagship("handstand")).unwrap();
    assert_eq!(handstand[1].normal, [0.0, 0.0, -1.0]);
    assert_eq!(handstand[1].point[2], 0.9);
    let slabs = stationary_contacts(&flagship("slabs")).unwrap();
    assert_eq!(slabs[2].point[2], 0.1);
}

#[test]
fn the_mjcf_is_the_robot_brace_plans_for() {
    if !mujoco() {
        return;
    }
    let model = flagship("flat");
    let robot = robot_of(&model);
    let contacts = stationary_contacts(&model).unwrap();
    let q0 = guess(&model, "q");
    let mut sim = RobotSim::new(&robot, &contacts, &q0, &ContactSettings::default()).unwrap();
    // Same masses: MuJoCo's bodies (world first) against brace's merged bodies.
    let masses = sim.sim.body_masses().to_vec();
    for (b, body) in robot.bodies.iter().enumerate() {
        let m = masses[sim.bodies[b]];
        assert!((m - body.inertia.mass).abs() < 1e-12, "{}: {m}", body.link);
    }
    // A state away from the posture: the base turned and moving, every joint off its guess.
    let nv = robot.nv();
    let q: Vec<f64> = q0
        .iter()
        .enumerate()
        .map(|(i, x)| x + 0.1 * ((i as f64 * 1.7).sin()))
        .collect();
    let v: Vec<f64> = (0..nv).map(|i| 0.5 * ((i as f64 * 0.9).cos())).collect();
    sim.set_state(&q, &v);
    let (q_back, v_back) = sim.state();
    for i in 0..nv {
        assert!(
            (q_back[i] - q[i]).abs() < 1e-12 && (v_back[i] - v[i]).abs() < 1e-15,
            "entry {i}"
        );
    }
    let m_brace = robot::mass_matrix_mrp(&robot, &q);
    let m_mujoco = sim.mass_matrix();
    let scale = m_brace.iter().flatten().fold(0.0f64, |a, x| a.max(x.abs()));
    let mut worst: f64 = 0.0;
    for i in 0..nv {
        for j in 0..nv {
            worst = worst.max((m_brace[i][j] - m_mujoco[i][j]).abs());
        }
    }
    eprintln!("mass matrix: max |M_mujoco - M_brace| = {worst:.3e} (max |M| {scale:.3})");
    assert!(worst < 1e-12 * scale, "mass matrices differ by {worst}");
    let h_brace = robot::bias_mrp(&robot, &q, &v);
    let h_mujoco = sim.to_brace_v(sim.sim.bias_forces());
    let h_scale = h_brace.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    let h_worst = (0..nv).fold(0.0f64, |a, i| a.max((h_brace[i] - h_mujoco[i]).abs()));
    eprintln!("bias forces: max |h_mujoco - h_brace| = {h_worst:.3e} (max |h| {h_scale:.3})");
    assert!(h_worst < 1e-12 * h_scale, "bias forces differ by {h_worst}");
}

/// Holds `q0` with the PD controller at 400 Hz for `seconds`, feed-forward `tau_ff`;
/// returns (base height drift, largest foot displacement from its contact point).
fn hold(model: &Model, tau_ff: &[f64], seconds: f64) -> (f64, f64) {
    let robot = robot_of(model);
    let contacts = stationary_contacts(model).unwrap();
    let q0 = guess(model, "q");
    let settings = ContactSettings::default();
    let mut sim = RobotSim::new(&robot, &contacts, &q0, &settings).unwrap();
    let gains = gains_for(&robot.joint_names());
    let substeps = (0.0025 / settings.timestep).round() as usize;
    let frames: Vec<usize> = contacts
        .iter()
        .map(|c| robot.frame_index(&c.frame).unwrap())
        .collect();
    let (mut drift, mut slip): (f64, f64) = (0.0, 0.0);
    while sim.sim.time() < seconds {
        let (q, v) = sim.state();
        let tau: Vec<f64> = (0..gains.len())
            .map(|j| gains[j].torque(tau_ff[j], q0[6 + j], 0.0, q[6 + j], v[6 + j]))
            .collect();
        sim.set_torques(&tau);
        for _ in 0..substeps {
            sim.sim.step().unwrap();
        }
        let (q, _) = sim.state();
        drift = drift.max((q[2] - q0[2]).abs());
        let config = robot.configuration(&q);
        for (k, &f) in frames.iter().enumerate() {
            let p = frame_position(&robot, &config, f).0;
            let d = (0..3)
                .map(|i| (p[i] - contacts[k].point[i]).powi(2))
                .sum::<f64>()
                .sqrt();
            slip = slip.max(d);
        }
    }
    (drift, slip)
}

#[test]
fn the_robot_stands_at_its_posture_under_pd_with_no_plan() {
    if !mujoco() {
        return;
    }
    let model = flagship("flat");
    let robot = robot_of(&model);
    let frames: Vec<usize> = stationary_contacts(&model)
        .unwrap()
        .iter()
        .map(|c| robot.frame_index(&c.frame).unwrap())
        .collect();
    let balance = static_balance_torques(&robot, &guess(&model, "q"), &frames).unwrap();
    let (drift, slip) = hold(&model, &balance, 3.0);
    eprintln!(
        "standing 3 s, PD + static-balance feed-forward: base height drift {drift:.4} m, feet within {slip:.4} m of their points"
    );
    // Stated tolerances: 2 mm on the base height and on each foot's distance from its
    // point (the foot spheres start touching the terrain at the points exactly).
    assert!(drift < 0.002, "the base moved {drift} m vertically");
    assert!(slip < 0.002, "a foot moved {slip} m from its point");
    // Without the feed-forward the PD gains alone cannot carry the robot's weight: it
    // sags by centimetres (the gains are the paper's, meant for tracking a plan's torques).
    let (sag, slide) = hold(&model, &vec![0.0; balance.len()], 3.0);
    eprintln!("standing 3 s, PD alone: base height drift {sag:.4} m, feet within {slide:.4} m");
    assert!(
        sag > 10.0 * drift.max(1e-4),
        "PD alone held as well as with the feed-forward"
    );
}
