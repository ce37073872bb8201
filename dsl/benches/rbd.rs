//! f64 rigid-body speed on anymal_kinova (floating base, nv = 24), printed beside the
//! Pinocchio 4.1.0 figures of `tests/data/anymal_kinova/PINOCCHIO_TIMINGS.md` (read from
//! that file; BRACE_ANYMAL_DIR names another folder holding anymal_kinova.urdf and
//! PINOCCHIO_TIMINGS.md).
//!
//! Run: `cargo bench -p brace-dsl --bench rbd`. Microseconds per call: the mean over a
//! batch of calls, best of 30 batches. (Pinocchio's table is best of 5 means over 10,000
//! calls; more, shorter batches filter the noise of a shared machine better.)

mod anymal_common;

use std::hint::black_box;

use anymal_common::{pinocchio_table, pinocchio_us, time_us, urdf};
use brace_dsl::robot::{
    BaseKind, Configuration, Model, Workspace, crba_into, forward_kinematics, frame_jacobian_lwa,
    frame_placement, rnea_derivatives, rnea_into,
};

fn main() {
    let model =
        Model::from_urdf_file(&urdf(), BaseKind::FloatingMrp).unwrap_or_else(|e| panic!("{e}"));
    let table = pinocchio_table();
    let nv = model.nv();
    // A fixed, generic state (|psi| < 1, joints off zero).
    let q: Vec<f64> = (0..model.nq())
        .map(|i| 0.3 * ((i as f64) * 0.7).sin())
        .collect();
    let v: Vec<f64> = (0..nv).map(|i| ((i as f64) * 1.3).cos()).collect();
    let a: Vec<f64> = (0..nv).map(|i| ((i as f64) * 0.4).sin()).collect();
    let zero = vec![0.0; nv];
    let config: Configuration<f64> = model.configuration(&q);
    let mut ws = Workspace::<f64>::new(&model);
    let mut tau = vec![0.0; nv];
    let mut m = vec![0.0; nv * nv];
    let feet: Vec<usize> = [
        "LF_FOOT",
        "LH_FOOT",
        "RF_FOOT",
        "RH_FOOT",
        "j2s6s200_end_effector",
    ]
    .iter()
    .map(|n| model.frame_index(n).expect("flagship frame"))
    .collect();
    let gripper = feet[4];

    let calls = 2_000;
    let rows: Vec<(&str, &str, f64)> = vec![
        (
            "rnea(q, v, a)",
            "rnea(q, v, a)",
            time_us(calls, || {
                rnea_into(
                    &model,
                    &mut ws,
                    black_box(&config),
                    black_box(&v),
                    black_box(&a),
                    &mut tau,
                );
                black_box(&tau);
            }),
        ),
        (
            "crba(q)",
            "crba(q)",
            time_us(calls, || {
                crba_into(&model, &mut ws, black_box(&config), &mut m);
                black_box(&m);
            }),
        ),
        (
            "nonLinearEffects(q, v)",
            "rnea(q, v, 0)",
            time_us(calls, || {
                rnea_into(
                    &model,
                    &mut ws,
                    black_box(&config),
                    black_box(&v),
                    &zero,
                    &mut tau,
                );
                black_box(&tau);
            }),
        ),
        (
            "forwardKinematics(q)",
            "forward_kinematics",
            time_us(calls, || {
                forward_kinematics(&model, &mut ws, black_box(&config));
                black_box(&ws.placements);
            }),
        ),
        (
            "forwardKinematics + updateFramePlacements",
            "fk + 5 frame placements",
            time_us(calls, || {
                forward_kinematics(&model, &mut ws, black_box(&config));
                for &f in &feet {
                    black_box(frame_placement(&model, &ws, f));
                }
            }),
        ),
        (
            "forwardKinematics + computeFrameJacobian(gripper, world-aligned)",
            "fk + gripper jacobian",
            time_us(calls, || {
                forward_kinematics(&model, &mut ws, black_box(&config));
                black_box(frame_jacobian_lwa(&model, &ws, gripper));
            }),
        ),
        (
            "all joint Jacobians + 5 frame Jacobians (4 feet + gripper)",
            "fk + 5 frame jacobians",
            time_us(calls, || {
                forward_kinematics(&model, &mut ws, black_box(&config));
                for &f in &feet {
                    black_box(frame_jacobian_lwa(&model, &ws, f));
                }
            }),
        ),
        (
            "computeRNEADerivatives(q, v, a)",
            "rnea_derivatives (8-lane duals)",
            time_us(calls / 20, || {
                black_box(rnea_derivatives(&model, black_box(&config), &v, &a));
            }),
        ),
    ];

    println!("anymal_kinova, nv = {nv}; us per call (mean of {calls} calls, best of 30 batches)");
    println!(
        "{:<38} {:>10} {:>20} {:>10}",
        "brace (f64)", "brace us", "Pinocchio C++ us", "ratio"
    );
    for (pin_name, ours_name, us) in rows {
        match pinocchio_us(&table, pin_name) {
            Some((lo, hi)) => {
                let mid = 0.5 * (lo + hi);
                println!(
                    "{ours_name:<38} {us:>10.3} {:>20} {:>9.2}x",
                    format!("{lo:.2} - {hi:.2}"),
                    us / mid
                );
            }
            None => println!(
                "{ours_name:<38} {us:>10.3} {:>20} {:>10}",
                "(not in table)", "-"
            ),
        }
    }
    println!("ratio = brace / midpoint of Pinocchio's C++ range (< 1 is faster)");
}
