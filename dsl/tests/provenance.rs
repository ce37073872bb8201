//! solution.json says where it came from and what its entries are (docs/solve.md,
//! "Provenance and layout"); `--init` of a solution from another model warns, and one
//! whose variables do not match is refused naming the first mismatch.
//! Release mode: `cargo test --release --workspace --test provenance`.

mod cli_common;
use cli_common::{brace_in, scratch, text};
use std::path::{Path, PathBuf};

use serde_json::Value;

fn read(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn repo(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(rel)
}

#[test]
fn a_solution_records_its_model_set_values_solver_and_robot_layout() {
    let dir = scratch("record");
    let model = repo("tests/inputs/ok/robust_quadruped.brace");
    let out = brace_in(
        &dir,
        &[
            "solve",
            model.to_str().unwrap(),
            "--option",
            "max_iter=2",
            "--out",
            "out",
        ],
    );
    assert!(
        matches!(out.status.code(), Some(0 | 4 | 5)),
        "{}",
        text(&out.stderr)
    );
    let s = read(&dir.join("out/solution.json"));
    assert_eq!(s["schema_version"], 1);
    let p = &s["provenance"];
    assert_eq!(p["model"]["path"], model.to_str().unwrap());
    // The hash is of the file's bytes: a changed byte changes it.
    let hash = p["model"]["hash"].as_str().unwrap();
    assert!(hash.starts_with("fnv1a64:") && hash.len() == 24, "{hash}");
    assert_eq!(p["solver"]["name"], "ipm");
    assert_eq!(
        p["solver"]["options"],
        serde_json::json!([["max_iter", "2"]])
    );
    assert_eq!(p["robots"][0]["source"], "std.anymal_kinova");
    assert_eq!(p["robots"][0]["base"], "floating_mrp");
    // brace's joint order (depth first, siblings alphabetical) is LF, LH, RF, RH; the
    // URDF declares LF, RF, LH, RH.
    let layout = &s["layout"]["robots"]["anymal"];
    let tau: Vec<&str> = layout["tau"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    let legs: Vec<&str> = tau
        .iter()
        .filter(|j| j.ends_with("_HAA"))
        .copied()
        .collect();
    assert_eq!(legs, ["LF_HAA", "LH_HAA", "RF_HAA", "RH_HAA"]);
    let urdf =
        std::fs::read_to_string(repo("std-lib/robots/anymal_kinova/anymal_kinova.urdf")).unwrap();
    let declared = |j: &str| urdf.find(&format!("joint name=\"{j}\"")).unwrap();
    assert!(
        declared("RF_HAA") < declared("LH_HAA"),
        "the URDF's own order differs"
    );
    assert_eq!(layout["q"].as_array().unwrap().len(), 24);
    assert_eq!(layout["q"][3], "base_mrp_x");
    assert_eq!(layout["v"][3], "base_wx");
    assert_eq!(layout["q"][6], tau[0]);
    // The contact forces in the order the model stacks its foot Jacobians (LF, RF, LH,
    // RH here), three rows of `lambda` each.
    let forces = s["layout"]["contact_forces"].as_array().unwrap();
    let frames: Vec<&str> = forces
        .iter()
        .map(|f| f["frame"].as_str().unwrap())
        .collect();
    assert_eq!(frames, ["LF_FOOT", "RF_FOOT", "LH_FOOT", "RH_FOOT"]);
    assert_eq!(forces[2]["control"], "lambda");
    assert_eq!(forces[2]["rows"], serde_json::json!([6, 7, 8]));
    assert_eq!(forces[2]["names"][2], "LH_FOOT.z");
    // The base orientation of the state q as unit quaternions, the MRP's rotation.
    let quats = &s["base_quaternion_xyzw"]["q"];
    assert_eq!(quats["robot"], "anymal");
    let q_states = s["states"]["q"].as_array().unwrap();
    for (k, quat) in quats["values"].as_array().unwrap().iter().enumerate() {
        let c: Vec<f64> = quat
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        let norm = c.iter().map(|x| x * x).sum::<f64>().sqrt();
        assert!((norm - 1.0).abs() < 1e-12, "{k}: {c:?}");
        // psi = xyz / (1 + w) recovers the MRP.
        for i in 0..3 {
            let psi = q_states[k][3 + i].as_f64().unwrap();
            assert!((c[i] / (1.0 + c[3]) - psi).abs() < 1e-12, "{k}: {c:?}");
        }
    }
}

#[test]
fn init_from_another_model_warns_and_mismatched_variables_are_refused() {
    let dir = scratch("init");
    let source = std::fs::read_to_string(repo("examples/cart_pole.brace")).unwrap();
    std::fs::write(dir.join("a.brace"), &source).unwrap();
    let out = brace_in(
        &dir,
        &["solve", "a.brace", "--out", "a", "--set", "u_max=25"],
    );
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert_eq!(
        read(&dir.join("a/solution.json"))["provenance"]["set"]["u_max"],
        "25"
    );
    // The same file: no warning.
    let out = brace_in(
        &dir,
        &[
            "solve",
            "a.brace",
            "--init",
            "a/solution.json",
            "--out",
            "b",
        ],
    );
    assert!(
        !text(&out.stderr).contains("warning: --init"),
        "{}",
        text(&out.stderr)
    );
    // An edited file: a warning naming the recorded file, and the warm start still runs.
    std::fs::write(dir.join("a.brace"), source.replace("mesh 40", "mesh 30")).unwrap();
    let out = brace_in(
        &dir,
        &[
            "solve",
            "a.brace",
            "--init",
            "a/solution.json",
            "--out",
            "c",
        ],
    );
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert!(text(&out.stderr).contains("warning: --init `a/solution.json`: the solution came from another version of the model (`a.brace`"));
    // brace derivatives warns the same way for --multipliers and --at.
    std::fs::write(
        dir.join("a.brace"),
        source.replace("u_max: real = 20.0", "u_max: real = 21.0"),
    )
    .unwrap();
    let out = brace_in(
        &dir,
        &["derivatives", "a.brace", "--multipliers", "a/solution.json"],
    );
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert!(text(&out.stderr).contains(
        "warning: --multipliers `a/solution.json`: the solution came from another version"
    ));
    // Another problem whose state is not the solution's: refused naming the first mismatch.
    let pendulum = repo("examples/pendulum.brace");
    let out = brace_in(
        &dir,
        &[
            "solve",
            pendulum.to_str().unwrap(),
            "--init",
            "a/solution.json",
            "--out",
            "d",
        ],
    );
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("the solution is of problem `cart_pole`"),
        "{err}"
    );
    assert!(
        err.contains("cannot start from `a/solution.json`: the solution has no values for state"),
        "{err}"
    );
}
