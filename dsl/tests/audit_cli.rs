//! `brace audit`: a solution re-evaluated in plain f64 rigid-body code. A solved plan
//! passes with residuals at rounding level; a plan edited by hand fails in the family the
//! edit breaks, at the point it breaks, by the amount of the edit.
//! Release mode: `cargo test --release --workspace --test audit_cli`.

mod cli_common;
use cli_common::{Scratch, brace, read_json, scratch, text};
use std::path::{Path, PathBuf};

use serde_json::Value;

fn model() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../std-lib/models/anymal_kinova/pick_and_place.brace")
}

/// The flagship's G1 on the slabs (front feet 0.10 m up), 10 intervals.
fn solved(dir: &Scratch) -> (PathBuf, Value) {
    let out = brace(&[
        "solve",
        model().to_str().unwrap(),
        "--set",
        "scenario=slabs",
        "--set",
        "objective=G1",
        "--option",
        "print_level=0",
        "--out",
        dir.join("g1").to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let path = dir.join("g1/solution.json");
    let solution = read_json(&path);
    (path, solution)
}

/// `brace audit --json` of `solution` written to `dir/NAME.json`: exit code and audit.
fn audit(dir: &Path, name: &str, solution: &Value) -> (i32, Value) {
    let path = dir.join(format!("{name}.json"));
    std::fs::write(&path, serde_json::to_string(solution).unwrap()).unwrap();
    let out = brace(&["audit", path.to_str().unwrap(), "--json"]);
    let json = serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("{e}: {}{}", text(&out.stdout), text(&out.stderr)));
    (out.status.code().unwrap(), json)
}

fn check<'a>(audit: &'a Value, prefix: &str) -> &'a Value {
    audit["checks"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"].as_str().unwrap().starts_with(prefix))
        .unwrap_or_else(|| panic!("no check `{prefix}` in {audit}"))
}

/// The families that fail, by name.
fn failed(audit: &Value) -> Vec<String> {
    audit["checks"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["passed"] != true)
        .map(|c| c["name"].as_str().unwrap().to_string())
        .collect()
}

fn add(solution: &mut Value, section: &str, name: &str, k: usize, i: usize, by: f64) {
    let x = &mut solution[section][name][k][i];
    *x = (x.as_f64().unwrap() + by).into();
}

#[test]
fn a_solved_plan_passes_and_each_edit_fails_where_it_was_made() {
    let dir = scratch("audit");
    let (path, solution) = solved(&dir);

    let out = brace(&["audit", path.to_str().unwrap()]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(text(&out.stdout).contains("equations of motion"));
    let (code, clean) = audit(&dir, "clean", &solution);
    assert_eq!(code, 0, "{clean}");
    assert_eq!(clean["checks"].as_array().unwrap().len(), 8, "{clean}");
    assert!(
        check(&clean, "equations of motion")["worst"]
            .as_f64()
            .unwrap()
            < 1e-8
    );
    assert!(
        check(&clean, "stationary contacts")["worst"]
            .as_f64()
            .unwrap()
            < 1e-9
    );

    // Half a newton metre more on torque 7 in interval 3: eq. 2's row 6 + 7 at k = 3 is
    // off by exactly that.
    let mut edited = solution.clone();
    add(&mut edited, "controls", "tau", 3, 7, 0.5);
    let (code, a) = audit(&dir, "tau", &edited);
    assert_eq!(code, 1);
    assert_eq!(failed(&a), ["equations of motion (eq. 2)"], "{a}");
    let motion = check(&a, "equations of motion");
    assert!(
        (motion["worst"].as_f64().unwrap() - 0.5).abs() < 1e-6,
        "{motion}"
    );
    assert_eq!(motion["at"], "k = 3, row 13");

    // A foot that pulls (LF's force turned around at interval 2): outside its pyramid.
    let mut edited = solution.clone();
    for i in 0..3 {
        let x = &mut edited["controls"]["lambda"][2][i];
        *x = (-x.as_f64().unwrap()).into();
    }
    let (code, a) = audit(&dir, "lambda", &edited);
    assert_eq!(code, 1);
    assert!(failed(&a).contains(&"friction pyramids".to_string()), "{a}");
    assert_eq!(check(&a, "friction pyramids")["at"], "k = 2, LF_FOOT");

    // The base 1 mm forward at mesh point 5: every foot leaves its point by 1 mm there,
    // and the Euler steps into and out of point 5 no longer match.
    let mut edited = solution.clone();
    add(&mut edited, "states", "q", 5, 0, 1e-3);
    let (code, a) = audit(&dir, "q", &edited);
    assert_eq!(code, 1);
    let stationary = check(&a, "stationary contacts");
    assert!(
        (stationary["worst"].as_f64().unwrap() - 1e-3).abs() < 1e-6,
        "{stationary}"
    );
    assert!(stationary["at"].as_str().unwrap().starts_with("k = 5,"));
    assert!(
        failed(&a).contains(&"configuration step".to_string()),
        "{a}"
    );

    // A hip abduction joint beyond its URDF limit (+-9.42 rad) at mesh point 4.
    let joint = solution["layout"]["robots"]["anymal"]["q"][6]
        .as_str()
        .unwrap()
        .to_string();
    let mut edited = solution.clone();
    edited["states"]["q"][4][6] = 10.0.into();
    let (code, a) = audit(&dir, "limit", &edited);
    assert_eq!(code, 1);
    assert_eq!(
        check(&a, "joint positions")["at"],
        format!("k = 4, {joint}"),
        "{a}"
    );
}

#[test]
fn bad_input_is_refused_with_a_reason() {
    let dir = scratch("audit-bad");
    let missing = brace(&["audit", dir.join("none.json").to_str().unwrap()]);
    assert_eq!(missing.status.code(), Some(2));
    assert!(text(&missing.stderr).contains("cannot read"));

    let no_provenance = dir.join("bare.json");
    std::fs::write(&no_provenance, "{\"time\": [0, 1]}").unwrap();
    let out = brace(&["audit", no_provenance.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("--model"),
        "{}",
        text(&out.stderr)
    );

    let out = brace(&["audit", "x.json", "--tolerance", "0"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("--tolerance"));
}
