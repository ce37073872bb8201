//! `brace robot info|eval`: the command prints Pinocchio's numbers for a golden state, and
//! bad input gets the documented exit codes.

mod cli_common;
use cli_common::brace;
use std::path::Path;
use std::process::Output;

/// The robot's URDF (the std-lib's copy).
fn flagship_urdf() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../std-lib/robots/anymal_kinova/anymal_kinova.urdf")
        .display()
        .to_string()
}

/// golden_rbd.json, made by Pinocchio from that URDF.
fn golden_rbd() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../tests/data/anymal_kinova/golden_rbd.json")
        .display()
        .to_string()
}

#[test]
fn robot_info_lists_sizes_and_joints_in_order() {
    let out = brace(&["robot", "info", &flagship_urdf()]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("nq = 24") || text.contains("nq: 24") || text.contains("nq 24"),
        "{text}"
    );
    let lf = text.find("LF_HAA").expect("LF_HAA listed");
    let rh = text.find("RH_KFE").expect("RH_KFE listed");
    assert!(lf < rh, "joints in the order of v");
}

/// `std.NAME` names a robot of the standard library, as `urdf(std.NAME)` does in a problem
/// file: the same report as for its file (but the source line), with its SRDF's postures.
#[test]
fn robot_info_takes_a_standard_library_robot() {
    let by_file = brace(&["robot", "info", &flagship_urdf()]);
    let by_name = brace(&["robot", "info", "std.anymal_kinova"]);
    assert_eq!(
        by_name.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&by_name.stderr)
    );
    let body = |o: &Output| {
        String::from_utf8_lossy(&o.stdout)
            .lines()
            .filter(|l| !l.starts_with("robot `") && !l.starts_with("named postures"))
            .map(str::to_string)
            .collect::<Vec<_>>()
    };
    assert_eq!(body(&by_file), body(&by_name));
    let text = String::from_utf8_lossy(&by_name.stdout);
    assert!(text.contains("nq = 24, nv = 24, nu = 18"), "{text}");
    assert!(text.contains("standing_with_arm_up"), "{text}");
    let out = brace(&["robot", "info", "std.no_such_robot"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("no robot `std.no_such_robot`") && err.contains("std.anymal_kinova"),
        "{err}"
    );
}

#[test]
fn robot_eval_reproduces_the_golden_tau_and_mass_matrix() {
    let golden: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(golden_rbd()).unwrap()).unwrap();
    let state = &golden["states"][0];
    let input = serde_json::json!({ "q": state["q"], "v": state["v"], "a": state["a"] });
    let dir = std::env::temp_dir().join(format!("brace-cli-robot-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("state.json");
    std::fs::write(&path, input.to_string()).unwrap();

    let out = brace(&[
        "robot",
        "eval",
        &flagship_urdf(),
        "--state",
        path.to_str().unwrap(),
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let ours: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let expect = &state["outputs"];
    let flat = |v: &serde_json::Value| -> Vec<f64> {
        let mut out = Vec::new();
        let mut stack = vec![v];
        while let Some(v) = stack.pop() {
            match v {
                serde_json::Value::Array(a) => stack.extend(a.iter().rev()),
                serde_json::Value::Number(n) => out.push(n.as_f64().unwrap()),
                _ => panic!("unexpected {v}"),
            }
        }
        out
    };
    for key in ["tau", "M", "h", "g", "com"] {
        let (a, b) = (flat(&ours[key]), flat(&expect[key]));
        assert_eq!(a.len(), b.len(), "{key}");
        let scale = b.iter().fold(1.0_f64, |m, x| m.max(x.abs()));
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).abs() <= 1e-9 * scale, "{key}: {x} vs {y}");
        }
    }
}

#[test]
fn robot_commands_reject_missing_and_bad_files() {
    let out = brace(&["robot", "info", "/nonexistent/robot.urdf"]);
    assert_eq!(out.status.code(), Some(2));
    let dir = std::env::temp_dir().join(format!("brace-cli-robot-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.urdf");
    std::fs::write(&bad, "<robot name=\"x\"><link name=").unwrap();
    let out = brace(&["robot", "info", bad.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("error"));
    let state = dir.join("state.json");
    std::fs::write(&state, "{ not json").unwrap();
    let out = brace(&[
        "robot",
        "eval",
        &flagship_urdf(),
        "--state",
        state.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1));
}
