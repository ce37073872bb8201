//! MuJoCo against physics with known answers, before any robot runs in it: free fall, a
//! box on an incline below and above its friction angle, a pendulum's small-angle period;
//! and the load-time checks. Without MuJoCo the tests are skipped with a message, unless
//! `BRACE_REQUIRE_BACKENDS=1` (set by scripts/test.sh), where that is a failure.
//!
//! Contact settings of the incline (the ones brace simulates robots with): elliptic
//! friction cones, `impratio` 100, condim 3, MuJoCo's default solref/solimp, timestep
//! 0.5 ms, Euler integration.

use brace_physics::{PhysicsError, Simulation};

/// `true` when MuJoCo is here; a skip message, or a failure when backends are required.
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

const DT: f64 = 0.0005;

#[test]
fn free_fall_follows_g_t_squared_over_two() {
    if !mujoco() {
        return;
    }
    let xml = format!(
        r#"<mujoco><option timestep="{DT}" gravity="0 0 -9.81"/>
        <worldbody><body name="ball" pos="0 0 10"><freejoint/>
          <inertial pos="0 0 0" mass="2" diaginertia="0.01 0.01 0.01"/>
          <geom type="sphere" size="0.1" contype="0" conaffinity="0"/></body></worldbody></mujoco>"#
    );
    let mut sim = Simulation::from_mjcf(&xml).unwrap();
    let ball = sim.body_id("ball").unwrap();
    let g = 9.81;
    let steps = 2000;
    for _ in 0..steps {
        sim.step().unwrap();
    }
    let t = sim.time();
    assert!((t - steps as f64 * DT).abs() < 1e-12, "time {t}");
    let z = sim.qpos()[2];
    // Semi-implicit Euler (velocity first, then position with the new velocity):
    // z_n = z0 - g dt^2 n (n + 1) / 2, i.e. g t dt / 2 below the exact fall; both checked.
    let n = steps as f64;
    let discrete = 10.0 - g * DT * DT * n * (n + 1.0) / 2.0;
    let exact = 10.0 - g * t * t / 2.0;
    assert!(
        (z - discrete).abs() < 1e-9,
        "z {z} vs the Euler recursion {discrete}"
    );
    assert!(
        (z - exact).abs() <= g * t * DT / 2.0 + 1e-9,
        "z {z} vs {exact}"
    );
    assert!((sim.qvel()[2] + g * t).abs() < 1e-9, "vz {}", sim.qvel()[2]);
    // Body positions are those the last step started from until a forward pass.
    let stale = sim.body_position(ball)[2];
    assert!(
        (stale - (discrete + g * DT * DT * n)).abs() < 1e-9,
        "{stale}"
    );
    sim.forward();
    assert!((sim.body_position(ball)[2] - z).abs() < 1e-12);
    // The horizontal position is untouched, the quaternion stays the identity.
    assert_eq!(&sim.qpos()[..2], &[0.0, 0.0]);
    assert_eq!(&sim.qpos()[3..7], &[1.0, 0.0, 0.0, 0.0]);
}

/// A 1 kg box (0.2 m cube) resting on a plane tilted by `angle` with friction `mu`, held for
/// 0.5 s to settle, then released for 2 s; returns its travel down the slope (m).
fn incline_travel(angle: f64, mu: f64) -> f64 {
    let (s, c) = angle.sin_cos();
    // The box starts resting on the slope: its centre 0.1 m above the surface along the
    // normal (0, ..) rotated about y by `angle`.
    let (x, z) = (0.1 * s, 0.1 * c);
    let xml = format!(
        r#"<mujoco><compiler angle="radian"/>
        <option timestep="{DT}" gravity="0 0 -9.81" cone="elliptic" impratio="100"/>
        <worldbody>
          <geom name="slope" type="box" size="3 1 0.5" pos="{px} 0 {pz}" euler="0 {angle} 0"
                friction="{mu} 0.005 0.0001" condim="3"/>
          <body name="box" pos="{x} 0 {z}" euler="0 {angle} 0"><freejoint/>
            <inertial pos="0 0 0" mass="1" diaginertia="0.00667 0.00667 0.00667"/>
            <geom type="box" size="0.1 0.1 0.1" friction="{mu} 0.005 0.0001" condim="3"/>
          </body></worldbody></mujoco>"#,
        // The slab's top face passes through the origin.
        px = -0.5 * s,
        pz = -0.5 * c,
    );
    let mut sim = Simulation::from_mjcf(&xml).unwrap();
    let body = sim.body_id("box").unwrap();
    let start = sim.body_position(body);
    for _ in 0..4000 {
        sim.step().unwrap();
    }
    let end = sim.body_position(body);
    // Distance along the slope's downhill direction (-cos, 0, sin) rotated: downhill is
    // (cos a, 0, -sin a) for a rotation about +y by a (x tilts down).
    let down = [c, 0.0, -s];
    let travel: f64 = (0..3).map(|k| (end[k] - start[k]) * down[k]).sum();
    let contacts = sim.contacts();
    assert!(!contacts.is_empty() || travel > 0.5, "the box lost contact");
    travel
}

#[test]
fn box_stays_below_the_friction_angle_and_slides_above_it() {
    if !mujoco() {
        return;
    }
    let mu: f64 = 0.5;
    let g = 9.81;
    // tan(angle) = 0.9 mu: static; the soft contact may creep, by less than 1 mm in 2 s.
    let stay = incline_travel((0.9 * mu).atan(), mu);
    eprintln!("incline at tan = 0.9 mu: travel {:.3e} m in 2 s", stay);
    assert!(
        stay.abs() < 1e-3,
        "the box crept {stay} m below the friction angle"
    );
    // tan(angle) = 1.1 mu: slides with a = g (sin - mu cos); within 2% of Coulomb's travel.
    let angle = (1.1 * mu).atan();
    let slide = incline_travel(angle, mu);
    let coulomb = 0.5 * g * (angle.sin() - mu * angle.cos()) * 2.0 * 2.0;
    eprintln!("incline at tan = 1.1 mu: travel {slide:.4} m in 2 s, Coulomb {coulomb:.4} m");
    assert!(
        (slide - coulomb).abs() < 0.02 * coulomb,
        "slid {slide} m, Coulomb friction gives {coulomb} m"
    );
}

#[test]
fn pendulum_period_matches_the_small_angle_formula() {
    if !mujoco() {
        return;
    }
    let (length, mass, icm, theta0) = (0.8, 1.5, 1e-4, 0.05);
    let xml = format!(
        r#"<mujoco><option timestep="{DT}" gravity="0 0 -9.81"/>
        <worldbody><body name="bob" pos="0 0 2">
          <joint name="hinge" type="hinge" axis="0 1 0" pos="0 0 0"/>
          <inertial pos="0 0 -{length}" mass="{mass}" diaginertia="{icm} {icm} {icm}"/>
        </body></worldbody></mujoco>"#
    );
    let mut sim = Simulation::from_mjcf(&xml).unwrap();
    let (qpos, dof) = sim.joint_addresses("hinge").unwrap();
    sim.qpos_mut()[qpos] = theta0;
    // Times where the velocity changes sign from + to -: one per period.
    let mut crossings = Vec::new();
    let mut previous = 0.0;
    while sim.time() < 10.0 {
        sim.step().unwrap();
        let v = sim.qvel()[dof];
        if previous > 0.0 && v <= 0.0 {
            // Linear interpolation of the crossing inside the step.
            crossings.push(sim.time() - DT * v / (v - previous));
        }
        previous = v;
    }
    let periods: Vec<f64> = crossings.windows(2).map(|w| w[1] - w[0]).collect();
    assert!(periods.len() >= 4, "{crossings:?}");
    let measured = periods.iter().sum::<f64>() / periods.len() as f64;
    let g: f64 = 9.81;
    let inertia = mass * length * length + icm;
    // Small-angle period with the first amplitude correction (1 + theta0^2 / 16).
    let expected = 2.0
        * std::f64::consts::PI
        * (inertia / (mass * g * length)).sqrt()
        * (1.0 + theta0 * theta0 / 16.0);
    eprintln!("pendulum period {measured:.6} s, expected {expected:.6} s");
    assert!(
        (measured - expected).abs() < 2e-4 * expected,
        "period {measured} vs {expected}"
    );
}

#[test]
fn contact_force_carries_the_weight() {
    if !mujoco() {
        return;
    }
    let xml = format!(
        r#"<mujoco><option timestep="{DT}" cone="elliptic" impratio="100"/>
        <worldbody><geom name="floor" type="plane" size="2 2 0.1"/>
          <body name="ball" pos="0 0 0.1"><freejoint/>
            <inertial pos="0 0 0" mass="3" diaginertia="0.01 0.01 0.01"/>
            <geom name="sphere" type="sphere" size="0.1"/></body></worldbody></mujoco>"#
    );
    let mut sim = Simulation::from_mjcf(&xml).unwrap();
    for _ in 0..2000 {
        sim.step().unwrap();
    }
    let contacts = sim.contacts();
    assert_eq!(contacts.len(), 1, "{contacts:?}");
    let c = &contacts[0];
    let (floor, sphere) = (
        sim.geom_id("floor").unwrap(),
        sim.geom_id("sphere").unwrap(),
    );
    assert_eq!(c.geoms, [floor, sphere]);
    assert_eq!(c.bodies, [0, sim.body_id("ball").unwrap()]);
    assert!((c.normal[2] - 1.0).abs() < 1e-9, "{c:?}");
    // The force on the ball (the second geom) holds its weight.
    assert!((c.force[2] - 3.0 * 9.81).abs() < 1e-3 * 3.0 * 9.81, "{c:?}");
    assert!(c.force[0].abs() < 1e-6 && c.force[1].abs() < 1e-6, "{c:?}");
    // Soft contact: the sphere sinks a little (MuJoCo's default solref 0.02 s).
    assert!(c.distance < 0.0 && c.distance > -0.005, "{c:?}");
}

#[test]
fn bad_models_are_errors_with_mujocos_message() {
    if !mujoco() {
        return;
    }
    let Err(PhysicsError::Load(message)) = Simulation::from_mjcf("<mujoco><worldbody><bogus/>")
    else {
        panic!("malformed MJCF loaded");
    };
    assert!(!message.is_empty());
    let Err(PhysicsError::Load(message)) = Simulation::from_mjcf(
        r#"<mujoco><worldbody><body><joint type="hinge"/><geom type="sphere" size="-1"/></body></worldbody></mujoco>"#,
    ) else {
        panic!("a negative sphere size loaded");
    };
    eprintln!("{message}");
    // A default class that makes joints balls is not followed by the counter: the model's
    // nq differs from the count and loading says so rather than mislabelling the state.
    let Err(PhysicsError::Layout(message)) = Simulation::from_mjcf(
        r#"<mujoco><default><joint type="ball"/></default><worldbody><body>
            <joint/><inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/></body></worldbody></mujoco>"#,
    ) else {
        panic!("a count mismatch was not reported");
    };
    assert!(message.contains("nq"), "{message}");
    let sim = Simulation::from_mjcf(
        r#"<mujoco><worldbody><body name="b"><joint name="j"/><inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/></body></worldbody></mujoco>"#,
    )
    .unwrap();
    assert!(matches!(
        sim.body_id("nope"),
        Err(PhysicsError::UnknownName(_))
    ));
    assert!(matches!(
        sim.joint_addresses("nope"),
        Err(PhysicsError::UnknownName(_))
    ));
    assert_eq!(sim.body_masses(), &[0.0, 1.0]);
}
