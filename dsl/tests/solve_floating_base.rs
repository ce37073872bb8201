//! A floating-base robot inside a problem file: ANYmal with its arm shifts its weight while
//! its feet stay on the ground. The solution is checked with the f64 rigid-body code,
//! independently of the transcription: explicit Euler on `qdot` (MRP rates, the paper's
//! eq. 1), the inverse-dynamics defect (eq. 2 with contact forces) and the foot positions.
//! The initial guess is the SRDF posture `standing_with_arm_up` (feet on the ground).
//! Release mode: `cargo test --release -p brace-dsl --test solve_floating_base`.

mod solve_common;

use brace_dsl::robot::{
    BaseKind, Model, bias_mrp, frame_jacobian_mrp, frame_position, mass_matrix_mrp,
};
use brace_solvers::Status;
use solve_common::*;

const FEET: [&str; 4] = ["LF_FOOT", "RF_FOOT", "LH_FOOT", "RH_FOOT"];
const FOOT_XY: [[f64; 2]; 4] = [
    [0.3699, 0.1986],
    [0.3699, -0.1986],
    [-0.3699, 0.1986],
    [-0.3699, -0.1986],
];

fn problem() -> String {
    let urdf = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../std-lib/robots/anymal_kinova/anymal_kinova.urdf"
    );
    format!(
        r#"robot anymal = urdf("{urdf}", base = floating_mrp)

problem shift {{
    horizon 0.5
    mesh 5
    state q: vec[anymal.nq] init [0, 0, 0.4792, 0, 0, 0, -0.1, 0.7, -1, -0.1, -0.7, 1, 0.1, 0.7, -1, 0.1, -0.7, 1, 4.71238898, 3.66519143, 1.04719755, 0, 2.0943951, 0]
    state v: vec[anymal.nv] in [-5, 5]
    control tau: vec[anymal.nu] in [-anymal.tau_limit, anymal.tau_limit]
    control lambda: vec[12]

    let Jc = [anymal.jacobian(q, "LF_FOOT"), anymal.jacobian(q, "RF_FOOT"),
              anymal.jacobian(q, "LH_FOOT"), anymal.jacobian(q, "RH_FOOT")]

    dynamics {{
        der(q) == anymal.qdot(q, v)
        anymal.mass_matrix(q) * der(v) + anymal.bias(q, v) == anymal.selection()' * tau + Jc' * lambda
    }}
    # Stationary feet (the paper's eq. 15), where the posture `standing_with_arm_up` has them.
    always: anymal.position(q, "LF_FOOT") == [0.3699, 0.1986, 0]
    always: anymal.position(q, "RF_FOOT") == [0.3699, -0.1986, 0]
    always: anymal.position(q, "LH_FOOT") == [-0.3699, 0.1986, 0]
    always: anymal.position(q, "RH_FOOT") == [-0.3699, -0.1986, 0]
    at start: v == 0
    at end: v == 0
    at start: q[0..3] == [0, 0, 0.4792]
    at end: q[0..3] == [0.03, 0.02, 0.47]
    minimize sum(dot(tau, tau))
}}
"#
    )
}

#[test]
fn floating_base_solution_satisfies_the_rigid_body_equations() {
    let (model, mut t) = transcribed(&problem());
    let solution = solve(&mut t);
    assert_eq!(
        solution.status,
        Status::Optimal,
        "ipm: {:?}",
        solution.status
    );
    let traj = t.trajectory(&model, &solution.x);
    let series = |list: &[brace_dsl::transcribe::readout::Series], name: &str| {
        list.iter().find(|s| s.name == name).unwrap().values.clone()
    };
    let (q, v) = (series(&traj.states, "q"), series(&traj.states, "v"));
    let (tau, lambda) = (
        series(&traj.controls, "tau"),
        series(&traj.controls, "lambda"),
    );

    let urdf = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../std-lib/robots/anymal_kinova/anymal_kinova.urdf"
    );
    let robot = Model::from_urdf_file(std::path::Path::new(urdf), BaseKind::FloatingMrp).unwrap();
    let h = traj.times[1] - traj.times[0];
    let mut worst = (0.0_f64, 0.0_f64, 0.0_f64);
    for k in 0..tau.len() {
        // Explicit Euler on the kinematics: q_{k+1} = q_k + h qdot(q_k, v_k).
        let qdot = robot.qdot(&q[k], &v[k]);
        for i in 0..q[k].len() {
            worst.0 = worst.0.max((q[k + 1][i] - q[k][i] - h * qdot[i]).abs());
        }
        // M (v_{k+1} - v_k)/h + h(q_k, v_k) = S' tau_k + Jc' lambda_k.
        let m = mass_matrix_mrp(&robot, &q[k]);
        let bias = bias_mrp(&robot, &q[k], &v[k]);
        let mut residual: Vec<f64> = (0..robot.nv())
            .map(|r| {
                bias[r]
                    + (0..robot.nv())
                        .map(|c| m[r][c] * (v[k + 1][c] - v[k][c]) / h)
                        .sum::<f64>()
            })
            .collect();
        for (j, t) in tau[k].iter().enumerate() {
            residual[6 + j] -= t;
        }
        for (f, foot) in FEET.iter().enumerate() {
            let jac = frame_jacobian_mrp(&robot, &q[k], robot.frame_index(foot).unwrap());
            for c in 0..robot.nv() {
                residual[c] -= (0..3)
                    .map(|r| jac[r][c] * lambda[k][3 * f + r])
                    .sum::<f64>();
            }
        }
        worst.1 = worst
            .1
            .max(residual.iter().fold(0.0, |a, r| a.max(r.abs())));
    }
    for qk in &q {
        for (foot, xy) in FEET.iter().zip(FOOT_XY) {
            let frame = robot.frame_index(foot).unwrap();
            let p = frame_position(&robot, &robot.configuration(qk), frame);
            for (got, want) in p.0.iter().zip([xy[0], xy[1], 0.0]) {
                worst.2 = worst.2.max((got - want).abs());
            }
        }
    }
    eprintln!(
        "{} iterations; worst kinematic defect {:.1e}, dynamic defect {:.1e} N, foot position {:.1e} m",
        solution.iterations, worst.0, worst.1, worst.2
    );
    assert!(worst.0 < 1e-7, "kinematics (qdot) defect {}", worst.0);
    assert!(worst.1 < 1e-6, "dynamics defect {}", worst.1);
    assert!(worst.2 < 1e-7, "foot position error {}", worst.2);
    // The base moved where it was asked to, carried by the legs.
    assert!((q[q.len() - 1][2] - 0.47).abs() < 1e-7);
}

/// The README's main job: the std-lib model solves, and `--set` moves the target.
#[test]
fn std_lib_base_shift_model_solves_to_its_target() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../std-lib/models/anymal_kinova/base_shift.brace");
    let options = brace_dsl::Options::default().set("shift", "[0.0, -0.03, 0.01]");
    let compiled = brace_dsl::load_file_with(&path, &options).unwrap_or_else(|e| panic!("{e}"));
    let mut t = brace_dsl::transcribe::transcribe(&compiled.model)
        .unwrap_or_else(|d| panic!("{}", d.message));
    let solution = solve(&mut t);
    assert_eq!(solution.status, Status::Optimal);
    let traj = t.trajectory(&compiled.model, &solution.x);
    let q = &traj.states.iter().find(|s| s.name == "q").unwrap().values;
    let end = &q[q.len() - 1];
    for (got, want) in end[0..3].iter().zip([0.0, -0.03, 0.4792 + 0.01]) {
        assert!((got - want).abs() < 1e-8, "base at {got}, wanted {want}");
    }
    let lambda = &traj
        .controls
        .iter()
        .find(|s| s.name == "lambda")
        .unwrap()
        .values;
    assert!(
        lambda
            .iter()
            .all(|l| [2, 5, 8, 11].iter().all(|&i| l[i] >= -1e-8)),
        "feet pull"
    );
}
