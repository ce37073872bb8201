//! Every state of `golden_rbd.json` (made with Pinocchio) against our rigid-body code:
//! tau, M, h, g, com, frame positions, rotations and LOCAL_WORLD_ALIGNED Jacobians to a
//! relative 1e-9, dtau_dq and dtau_dv (dual numbers) to 1e-8. The error of an entry is
//! |ours - theirs| / max(1, max |theirs| over the quantity). Set BRACE_GOLDEN_RBD to check
//! another golden file of the same layout (its URDF is `meta.urdf`, next to it).

use std::collections::BTreeMap;
use std::path::PathBuf;

use brace_dsl::robot::{BaseKind, Model, State, robot_eval};
use serde_json::Value;

/// The golden file and the folder of its URDF (`meta.urdf`): `BRACE_GOLDEN_RBD` and its
/// folder if set, else `tests/data/anymal_kinova/golden_rbd.json` and the std-lib's robot
/// folder (the same URDF Pinocchio read).
fn golden_paths() -> (PathBuf, PathBuf) {
    match std::env::var_os("BRACE_GOLDEN_RBD") {
        Some(p) => {
            let p = PathBuf::from(p);
            let dir = p.parent().unwrap().to_path_buf();
            (p, dir)
        }
        None => (
            PathBuf::from(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../tests/data/anymal_kinova/golden_rbd.json"
            )),
            PathBuf::from(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../std-lib/robots/anymal_kinova"
            )),
        ),
    }
}

/// Flattens numbers of nested lists, in order.
fn flat(v: &Value, out: &mut Vec<f64>) {
    match v {
        Value::Array(items) => items.iter().for_each(|x| flat(x, out)),
        Value::Number(n) => out.push(n.as_f64().unwrap()),
        other => panic!("expected numbers, found {other}"),
    }
}

/// Worst scaled error of `ours` against `theirs` (same shape required).
fn scaled_error(ours: &Value, theirs: &Value, what: &str) -> f64 {
    let (mut a, mut b) = (Vec::new(), Vec::new());
    flat(ours, &mut a);
    flat(theirs, &mut b);
    assert_eq!(
        a.len(),
        b.len(),
        "{what}: {} entries, golden has {}",
        a.len(),
        b.len()
    );
    let scale = b.iter().fold(1.0_f64, |m, x| m.max(x.abs()));
    a.iter()
        .zip(&b)
        .map(|(x, y)| (x - y).abs() / scale)
        .fold(
            0.0,
            |m: f64, e| if e.is_nan() { f64::INFINITY } else { m.max(e) },
        )
}

#[test]
fn pinocchio_golden_states() {
    let (path, urdf_dir) = golden_paths();
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    let golden: Value = serde_json::from_str(&text).unwrap();
    let meta = &golden["meta"];
    let urdf = urdf_dir.join(meta["urdf"].as_str().unwrap());
    let model = Model::from_urdf_file(&urdf, BaseKind::FloatingMrp).unwrap();

    assert_eq!(
        model.v_names(),
        serde_json::from_value::<Vec<String>>(meta["v_names"].clone()).unwrap()
    );
    let mass = meta["total_mass"].as_f64().unwrap();
    assert!(
        (model.total_mass() - mass).abs() < 1e-9 * mass,
        "total mass {} vs {mass}",
        model.total_mass()
    );

    let mut worst: BTreeMap<String, f64> = BTreeMap::new();
    let mut failures = Vec::new();
    let mut count = 0;
    for state in golden["states"]
        .as_array()
        .unwrap()
        .iter()
        .chain(golden["reference_states"].as_array().unwrap())
    {
        let id = &state["id"];
        let expected = &state["outputs"];
        let frames: Vec<String> = expected["frames"]
            .as_object()
            .unwrap()
            .keys()
            .cloned()
            .collect();
        let parsed = State::from_json(&model, state).unwrap();
        let ours = robot_eval(&model, &parsed, Some(&frames)).unwrap();
        let mut check = |key: String, a: &Value, b: &Value| {
            let tol = if key.starts_with("dtau") { 1e-8 } else { 1e-9 };
            let e = scaled_error(a, b, &key);
            let w = worst.entry(key.clone()).or_insert(0.0);
            *w = w.max(e);
            if e.is_nan() || e > tol {
                failures.push(format!("state {id}: {key} error {e:.3e} > {tol:e}"));
            }
        };
        for key in ["tau", "M", "h", "g", "com", "dtau_dq", "dtau_dv"] {
            check(key.to_string(), &ours[key], &expected[key]);
        }
        for f in &frames {
            for key in ["position", "rotation", "jacobian_lwa"] {
                check(
                    format!("frames.{key}"),
                    &ours["frames"][f][key],
                    &expected["frames"][f][key],
                );
            }
        }
        count += 1;
    }
    println!("{count} states from {}", path.display());
    for (key, e) in &worst {
        println!("  worst scaled error {key:<22} {e:.3e}");
    }
    assert!(count > 0, "no states in the golden file");
    assert!(
        failures.is_empty(),
        "golden mismatches:\n{}",
        failures.join("\n")
    );
}
