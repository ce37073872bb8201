//! Robot functions inside transcribed problems: a one-link pendulum given as a URDF solves
//! to the same optimum as the same pendulum written by hand, and the derivatives of the
//! NLP through the rigid-body functions match finite differences.
//! Release mode: `cargo test --release -p brace-dsl --test solve_robot`.

mod solve_common;

use brace_dsl::transcribe::transcribe;
use brace_solvers::{Nlp, Status};
use solve_common::*;

/// A rod on a hinge about y; mass 1 at 1 m below the hinge, inertia 0.01 about its centre,
/// and a `tip` link at the mass.
const URDF: &str = r#"<robot name="pend">
  <link name="base"/>
  <joint name="hinge" type="revolute">
    <parent link="base"/><child link="rod"/>
    <origin xyz="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-10" upper="10" effort="100" velocity="100"/>
  </joint>
  <link name="rod">
    <inertial><origin xyz="0 0 -1"/><mass value="1"/>
      <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="tip_joint" type="fixed">
    <parent link="rod"/><child link="tip"/><origin xyz="0 0 -1"/>
  </joint>
  <link name="tip"/>
</robot>
"#;

const ROBOT_PROBLEM: &str = r#"robot pend = urdf("pend.urdf")

problem swing {
    horizon 4.0
    mesh 40
    integrator trapezoidal
    state q: vec[pend.nq] init linspace([0], [pi])
    state v: vec[pend.nv] in [-10, 10]
    control u: vec[pend.nu] in [-5, 5]
    dynamics {
        der(q) == v
        pend.mass_matrix(q) * der(v) + pend.bias(q, v) == pend.selection()' * u
    }
    always: pend.position(q, "tip")[2] <= 1.5
    at start: [q, v] == [0, 0]
    at end: [q, v] == [pi, 0]
    minimize integral(dot(u, u))
}
"#;

/// The same pendulum by hand: (m l^2 + I) theta'' = u - m g l sin(theta).
const HAND_PROBLEM: &str = "problem swing {
    horizon 4.0
    mesh 40
    integrator trapezoidal
    state q: real init linspace(0, pi)
    state v: real in [-10, 10]
    control u: real in [-5, 5]
    dynamics {
        der(q) == v
        1.01 * der(v) == u - 9.81 * sin(q)
    }
    at start: [q, v] == [0, 0]
    at end: [q, v] == [pi, 0]
    minimize integral(u^2)
}";

/// The problem and its URDF in a folder of their own for each call: the tests run on
/// parallel threads of one process, and a shared folder let one test read `swing.brace`
/// while another was rewriting it (empty).
fn robot_source() -> std::path::PathBuf {
    static CALLS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let call = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let dir = std::env::temp_dir().join(format!("brace-solve-robot-{}-{call}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("pend.urdf"), URDF).unwrap();
    std::fs::write(dir.join("swing.brace"), ROBOT_PROBLEM).unwrap();
    dir.join("swing.brace")
}

#[test]
fn urdf_pendulum_matches_the_hand_written_one() {
    let compiled = match brace_dsl::load_file(&robot_source()) {
        Ok(c) => c,
        Err(e) => panic!("{e}"),
    };
    let mut robot = match transcribe(&compiled.model) {
        Ok(t) => t,
        Err(d) => panic!("{}", d.message),
    };
    let (_, mut hand) = transcribed(HAND_PROBLEM);
    let (sr, sh) = (solve(&mut robot), solve(&mut hand));
    assert_eq!(sr.status, Status::Optimal);
    assert_eq!(sh.status, Status::Optimal);
    eprintln!(
        "robot {:.10} ({} it), hand {:.10} ({} it)",
        sr.objective, sr.iterations, sh.objective, sh.iterations
    );
    assert!(
        (sr.objective - sh.objective).abs() <= 1e-6 * sh.objective,
        "{} vs {}",
        sr.objective,
        sh.objective
    );
}

#[test]
fn derivatives_through_robot_functions_match_finite_differences() {
    let path = robot_source();
    let src = with_mesh(&std::fs::read_to_string(&path).unwrap(), 3);
    let edited = path.with_file_name("swing3.brace");
    std::fs::write(&edited, src).unwrap();
    let compiled = brace_dsl::load_file(&edited).unwrap_or_else(|e| panic!("{e}"));
    let mut t = transcribe(&compiled.model).unwrap_or_else(|d| panic!("{}", d.message));
    let mut x0 = vec![0.0; t.nlp.num_variables()];
    t.nlp.initial_point(&mut x0);
    let x = perturbed(&t.nlp, &x0);
    assert!(finite_difference_check(&mut t.nlp, &x, 1e-5) > 0);
}
