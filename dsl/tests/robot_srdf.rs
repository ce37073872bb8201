//! SRDF named postures: the flagship's `standing_with_arm_up` against golden_rbd.json's
//! reference state (made by Pinocchio from the same SRDF), and errors.

use std::path::Path;

use brace_dsl::robot::{BaseKind, Model, frame_position, named_postures};
use serde_json::Value;

/// The robot's URDF and SRDF (the std-lib's copies).
const ROBOT: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../std-lib/robots/anymal_kinova"
);
/// golden_rbd.json, made by Pinocchio from those files.
const GOLDEN: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../tests/data/anymal_kinova/golden_rbd.json"
);

fn flagship() -> Model {
    Model::from_urdf_file(
        &Path::new(ROBOT).join("anymal_kinova.urdf"),
        BaseKind::FloatingMrp,
    )
    .unwrap()
}

#[test]
fn standing_posture_matches_the_golden_reference_state() {
    let model = flagship();
    let postures = model
        .postures_from_srdf_file(&Path::new(ROBOT).join("anymal_kinova.srdf"))
        .unwrap();
    assert_eq!(postures.len(), 1);
    let standing = &postures[0];
    assert_eq!(standing.name, "standing_with_arm_up");

    let golden: Value = serde_json::from_str(&std::fs::read_to_string(GOLDEN).unwrap()).unwrap();
    let reference = &golden["reference_states"][0];
    assert_eq!(reference["id"], "standing_with_arm_up");
    let qp: Vec<f64> = serde_json::from_value(reference["q_pinocchio"].clone()).unwrap();
    assert_eq!(&standing.q[0..3], &qp[0..3]);
    assert_eq!(&standing.q[3..6], &[0.0, 0.0, 0.0]); // identity quaternion
    assert_eq!(&standing.q[6..], &qp[7..]);

    let config = model.configuration(&standing.q);
    for foot in [
        "LF_FOOT",
        "LH_FOOT",
        "RF_FOOT",
        "RH_FOOT",
        "j2s6s200_end_effector",
    ] {
        let p = frame_position(&model, &config, model.frame_index(foot).unwrap());
        let expect: Vec<f64> =
            serde_json::from_value(reference["outputs"]["frames"][foot]["position"].clone())
                .unwrap();
        // By index: a reference with fewer than 3 entries must fail.
        #[allow(clippy::needless_range_loop)]
        for k in 0..3 {
            assert!(
                (p.0[k] - expect[k]).abs() < 1e-12,
                "{foot}[{k}]: {} vs {}",
                p.0[k],
                expect[k]
            );
        }
        if foot.ends_with("FOOT") {
            assert!(p.0[2].abs() < 1e-5, "{foot} on the ground (z = {})", p.0[2]);
        }
    }
}

#[test]
fn bad_postures_are_reported() {
    let model = flagship();
    let unknown = r#"<robot><group_state name="s" group="g"><joint name="elbow" value="1"/></group_state></robot>"#;
    let e = named_postures(&model, unknown, "x.srdf")
        .unwrap_err()
        .message;
    assert!(e.contains("`x.srdf`: group_state `s` sets `elbow`"), "{e}");

    let bad_value =
        r#"<group_state name="s" group="g"><joint name="LF_HAA" value="one"/></group_state>"#;
    assert!(
        named_postures(&model, bad_value, "x.srdf")
            .unwrap_err()
            .message
            .contains("not numbers")
    );

    let bad_root =
        r#"<group_state name="s" group="g"><joint name="root_joint" value="0 0 0"/></group_state>"#;
    assert!(
        named_postures(&model, bad_root, "x.srdf")
            .unwrap_err()
            .message
            .contains("7 numbers")
    );

    // Comments are skipped, missing joints are zero.
    let partial = r#"<!-- <group_state name="hidden"> --><group_state name='p' group="g"><joint name="RH_KFE" value="0.5" /></group_state>"#;
    let p = named_postures(&model, partial, "x.srdf").unwrap();
    assert_eq!(p.len(), 1);
    assert_eq!(p[0].name, "p");
    let rh_kfe = 6 + model
        .joint_names()
        .iter()
        .position(|n| *n == "RH_KFE")
        .unwrap();
    assert_eq!(p[0].q.iter().filter(|&&x| x != 0.0).count(), 1);
    assert_eq!(p[0].q[rh_kfe], 0.5);
}
