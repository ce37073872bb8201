//! Golden derivative files (`tests/golden/*.json`, one per file in `examples/` and per
//! std-lib model in `std-lib/models/*/`, named after the file): a fresh
//! `brace derivatives` run matches them (relative tolerance 1e-12 per value, identical
//! structure), they agree with central finite differences of the NLP's own values, and
//! `--at` moves the point as asked.
//!
//! Regenerate after an intended change: `BRACE_BLESS=1 cargo test --release -p brace-dsl
//! --test golden_derivatives` (then review the diff).

mod cli_common;
use cli_common::brace;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

use brace_solvers::Nlp;
use serde_json::Value;

/// Compared per value: |a - b| <= REL * max(|a|, |b|) + ABS (the floor is for entries
/// that are zero up to rounding, e.g. cancellations of O(1) terms).
const REL: f64 = 1e-12;
const ABS: f64 = 1e-14;
/// Finite differences: step h_j = STEP * max(1, |x_j|), central; accepted when
/// |fd - exact| <= FD_TOL * (1 + |exact|) (truncation O(h^2) plus rounding O(eps/h)).
const STEP: f64 = 1e-6;
const FD_TOL: f64 = 1e-7;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Every example and every std-lib model, by file stem.
fn examples() -> Vec<(String, PathBuf)> {
    let brace_files = |dir: PathBuf| -> Vec<PathBuf> {
        std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "brace"))
            .collect()
    };
    let mut files = brace_files(root().join("examples"));
    for robot in std::fs::read_dir(root().join("std-lib/models")).unwrap() {
        files.extend(brace_files(robot.unwrap().path()));
    }
    let mut out: Vec<(String, PathBuf)> = files
        .into_iter()
        .map(|p| (p.file_stem().unwrap().to_string_lossy().into_owned(), p))
        .collect();
    out.sort();
    assert!(out.len() >= 6, "examples and std-lib models: {out:?}");
    out
}

/// The case of a model with choice params whose derivatives are pinned (`--set`).
/// The flagship's: G2 (least effort), whose Hessian is smooth at the guess. G3's guess
/// (rho = 0, K = 0) sits where every smoothed norm sqrt(|c|^2 + eps^2) has curvature
/// 1 / eps, so central differences there are exact only to (h / eps)^2 ~ 1e-6; robust
/// counterparts are pinned by `robust_two_link_arm` and tested in robust_solve.rs.
fn case_of(name: &str) -> &'static [(&'static str, &'static str)] {
    match name {
        "pick_and_place" => &[("objective", "G2")],
        _ => &[],
    }
}

fn case_args(name: &str) -> Vec<String> {
    case_of(name)
        .iter()
        .flat_map(|(k, v)| ["--set".to_string(), format!("{k}={v}")])
        .collect()
}

fn golden_path(name: &str) -> PathBuf {
    root().join("tests/golden").join(format!("{name}.json"))
}

fn read(path: &Path) -> Value {
    let text = std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("{}: {e} (bless with BRACE_BLESS=1)", path.display()));
    serde_json::from_str(&text).unwrap()
}

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("brace-golden-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// Writes the derivatives of `file` (extra `args`) and returns the parsed file.
fn derivatives(file: &Path, out: &Path, args: &[&str]) -> Value {
    let mut all = vec![
        "derivatives",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    all.extend_from_slice(args);
    let o = brace(&all);
    assert!(
        o.status.success(),
        "brace derivatives {}: {}",
        file.display(),
        String::from_utf8_lossy(&o.stderr)
    );
    read(out)
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= REL * a.abs().max(b.abs()) + ABS
}

/// Same structure exactly (names, bounds, indices); values within the tolerance.
fn compare(path: &str, fresh: &Value, golden: &Value, mismatches: &mut Vec<String>) {
    match (fresh, golden) {
        (Value::Number(a), Value::Number(b)) => {
            let (a, b) = (a.as_f64().unwrap(), b.as_f64().unwrap());
            let exact = path.ends_with("lower") || path.ends_with("upper");
            if (exact && a != b) || !close(a, b) {
                mismatches.push(format!("{path}: {a:e} vs golden {b:e}"));
            }
        }
        (Value::Array(a), Value::Array(b)) if a.len() == b.len() => {
            for (i, (x, y)) in a.iter().zip(b).enumerate() {
                // Indices of triplets are integers and must match exactly.
                if x.is_u64() || y.is_u64() {
                    if x != y {
                        mismatches.push(format!("{path}[{i}]: index {x} vs golden {y}"));
                    }
                } else {
                    compare(&format!("{path}[{i}]"), x, y, mismatches);
                }
            }
        }
        (Value::Object(a), Value::Object(b)) if a.len() == b.len() => {
            for (k, x) in a {
                match b.get(k) {
                    Some(y) => compare(&format!("{path}.{k}"), x, y, mismatches),
                    None => mismatches.push(format!("{path}.{k}: not in the golden file")),
                }
            }
        }
        (a, b) if a == b => {}
        (a, b) => mismatches.push(format!(
            "{path}: structure differs ({} vs golden {})",
            short(a),
            short(b)
        )),
    }
}

fn short(v: &Value) -> String {
    let s = v.to_string();
    s.chars().take(80).collect()
}

#[test]
fn golden_files_match_a_fresh_run() {
    let bless = std::env::var_os("BRACE_BLESS").is_some_and(|v| v == "1");
    for (name, file) in examples() {
        let out = temp(&format!("{name}.json"));
        let args = case_args(&name);
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let fresh = derivatives(&file, &out, &args);
        if bless {
            std::fs::copy(&out, golden_path(&name)).unwrap();
            continue;
        }
        let golden = read(&golden_path(&name));
        let mut mismatches = Vec::new();
        compare("", &fresh, &golden, &mut mismatches);
        assert!(
            mismatches.is_empty(),
            "{name}: {} differences from tests/golden/{name}.json, first: {:?}",
            mismatches.len(),
            &mismatches[..mismatches.len().min(5)]
        );
    }
}

fn triplets(v: &Value) -> HashMap<(usize, usize), f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|t| {
            let t = t.as_array().unwrap();
            (
                (
                    t[0].as_u64().unwrap() as usize,
                    t[1].as_u64().unwrap() as usize,
                ),
                t[2].as_f64().unwrap(),
            )
        })
        .collect()
}

/// grad f + J' lambda, lambda = ones (the golden files' multipliers).
fn lagrangian_gradient(nlp: &mut dyn Nlp, x: &[f64]) -> Vec<f64> {
    let mut grad = vec![0.0; x.len()];
    nlp.gradient(x, &mut grad).unwrap();
    let js = nlp.jacobian_structure();
    let mut jv = vec![0.0; js.len()];
    nlp.jacobian_values(x, &mut jv).unwrap();
    for ((_, c), v) in js.iter().zip(jv) {
        grad[*c] += v;
    }
    grad
}

fn fd_ok(fd: f64, exact: f64) -> bool {
    fd_ok_at_scale(fd, exact, 0.0, 1.0)
}

/// As [`fd_ok`], plus the rounding error of differencing values of size `scale` with step
/// `h`: about eps * scale / h (a few ulps of each value, divided by 2h). It matters for
/// rows of large magnitude, such as a robot's dynamics (M / h, gravity, torques).
fn fd_ok_at_scale(fd: f64, exact: f64, scale: f64, h: f64) -> bool {
    let rounding = 8.0 * f64::EPSILON * scale / h;
    (fd - exact).abs() <= FD_TOL * (1.0 + exact.abs()) + rounding
}

#[test]
fn golden_files_agree_with_central_finite_differences() {
    for (name, file) in examples() {
        let golden = read(&golden_path(&name));
        let options = case_of(&name)
            .iter()
            .fold(brace_dsl::Options::default(), |o, (k, v)| o.set(k, v));
        let compiled = brace_dsl::load_file_with(&file, &options).unwrap();
        let mut t = brace_dsl::transcribe::transcribe(&compiled.model).unwrap();
        let names = brace_dsl::cli::derivatives::Names::of(&compiled, &t);
        let nlp = &mut t.nlp;
        let (n, m) = (nlp.num_variables(), nlp.num_constraints());
        let vars = golden["variables"].as_array().unwrap();
        assert_eq!(vars.len(), n, "{name}");
        let x: Vec<f64> = vars
            .iter()
            .zip(&names.variables)
            .map(|(v, expected)| {
                assert_eq!(v["name"].as_str().unwrap(), expected, "{name}");
                v["value"].as_f64().unwrap()
            })
            .collect();
        let g0: Vec<f64> = golden["constraints"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c["value"].as_f64().unwrap())
            .collect();
        let mut g = vec![0.0; m];
        nlp.constraints(&x, &mut g).unwrap();
        for j in 0..m {
            assert!(close(g[j], g0[j]), "{name}: constraint {j}");
        }
        let gradient: HashMap<usize, f64> = golden["objective"]["gradient"]
            .as_array()
            .unwrap()
            .iter()
            .map(|e| (e[0].as_u64().unwrap() as usize, e[1].as_f64().unwrap()))
            .collect();
        let jacobian = triplets(&golden["jacobian"]);
        let hessian = triplets(&golden["hessian"]);
        let (mut g_plus, mut g_minus) = (vec![0.0; m], vec![0.0; m]);
        let mut failures = Vec::new();
        for col in 0..n {
            let h = STEP * x[col].abs().max(1.0);
            let mut xp = x.clone();
            xp[col] += h;
            let mut xm = x.clone();
            xm[col] -= h;
            let df = (nlp.objective(&xp).unwrap() - nlp.objective(&xm).unwrap()) / (2.0 * h);
            let exact = gradient.get(&col).copied().unwrap_or(0.0);
            if !fd_ok(df, exact) {
                failures.push(format!("gradient {col}: fd {df:e}, file {exact:e}"));
            }
            nlp.constraints(&xp, &mut g_plus).unwrap();
            nlp.constraints(&xm, &mut g_minus).unwrap();
            for row in 0..m {
                let fd = (g_plus[row] - g_minus[row]) / (2.0 * h);
                let exact = jacobian.get(&(row, col)).copied().unwrap_or(0.0);
                let scale = g_plus[row].abs().max(g_minus[row].abs());
                if !fd_ok_at_scale(fd, exact, scale, h) {
                    failures.push(format!(
                        "jacobian ({row}, {col}): fd {fd:e}, file {exact:e}"
                    ));
                }
            }
            let lp = lagrangian_gradient(nlp, &xp);
            let lm = lagrangian_gradient(nlp, &xm);
            for row in 0..n {
                let fd = (lp[row] - lm[row]) / (2.0 * h);
                let key = if row >= col { (row, col) } else { (col, row) };
                let exact = hessian.get(&key).copied().unwrap_or(0.0);
                let scale = lp[row].abs().max(lm[row].abs());
                if !fd_ok_at_scale(fd, exact, scale, h) {
                    failures.push(format!("hessian ({row}, {col}): fd {fd:e}, file {exact:e}"));
                }
            }
        }
        assert!(
            failures.is_empty(),
            "{name}: {} entries disagree with finite differences, first: {:?}",
            failures.len(),
            &failures[..failures.len().min(5)]
        );
        // The checks above could not pass vacuously.
        assert!(!jacobian.is_empty() && !hessian.is_empty(), "{name}");
    }
}

#[test]
fn a_perturbed_point_moves_the_values_by_the_jacobian() {
    let file = root().join("examples/pendulum.brace");
    let golden = read(&golden_path("pendulum"));
    let jacobian = triplets(&golden["jacobian"]);
    // A column with several Jacobian entries: a state in the middle of the mesh.
    let col = (0..golden["variables"].as_array().unwrap().len())
        .max_by_key(|&c| jacobian.keys().filter(|(_, cc)| *cc == c).count())
        .unwrap();
    let mut point = golden.clone();
    let x0 = point["variables"][col]["value"].as_f64().unwrap();
    let delta = 1e-4;
    point["variables"][col]["value"] = (x0 + delta).into();
    let at = temp("pendulum-perturbed-point.json");
    std::fs::write(&at, point.to_string()).unwrap();
    let moved = derivatives(
        &file,
        &temp("pendulum-perturbed.json"),
        &["--at", at.to_str().unwrap()],
    );
    assert_eq!(moved["variables"][col]["value"].as_f64(), Some(x0 + delta));
    let before = golden["constraints"].as_array().unwrap();
    let after = moved["constraints"].as_array().unwrap();
    let mut changed = 0;
    for (row, (b, a)) in before.iter().zip(after).enumerate() {
        let change = a["value"].as_f64().unwrap() - b["value"].as_f64().unwrap();
        let predicted = delta * jacobian.get(&(row, col)).copied().unwrap_or(0.0);
        // First order in delta: the remainder is O(delta^2) = 1e-8 times the curvature.
        assert!(
            (change - predicted).abs() <= 1e-6 * (1.0 + predicted.abs()),
            "row {row}: change {change:e}, J delta {predicted:e}"
        );
        if predicted.abs() > 1e-6 {
            changed += 1;
        }
    }
    assert!(changed >= 2, "the perturbation moved {changed} constraints");
    // Round trip: the golden file's own point reproduces it.
    let same = derivatives(
        &file,
        &temp("pendulum-same.json"),
        &["--at", golden_path("pendulum").to_str().unwrap()],
    );
    let mut mismatches = Vec::new();
    compare("", &same, &golden, &mut mismatches);
    assert!(
        mismatches.is_empty(),
        "{:?}",
        &mismatches[..mismatches.len().min(5)]
    );
}

#[test]
fn a_bad_point_file_is_refused_with_exit_2() {
    let file = root().join("examples/pendulum.brace");
    let golden = read(&golden_path("pendulum"));
    let mut unknown = golden.clone();
    unknown["variables"][0]["name"] = "nonsense@0".into();
    let mut missing = golden.clone();
    missing["variables"].as_array_mut().unwrap().pop();
    let cases = [
        ("unknown.json", unknown.to_string(), "nonsense@0"),
        ("missing.json", missing.to_string(), "missing"),
        ("garbage.json", "{ not json".to_string(), "not JSON"),
        ("other.json", "{\"x\": 1}".to_string(), "neither"),
    ];
    for (name, contents, message) in cases {
        let at = temp(name);
        std::fs::write(&at, contents).unwrap();
        let o = brace(&[
            "derivatives",
            file.to_str().unwrap(),
            "--at",
            at.to_str().unwrap(),
        ]);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{name}: {stderr}");
        assert!(stderr.contains(message), "{name}: {stderr}");
    }
    let o = brace(&[
        "derivatives",
        file.to_str().unwrap(),
        "--at",
        "/nonexistent/point.json",
    ]);
    assert_eq!(o.status.code(), Some(2));
}

/// A solution file (as `brace solve` writes it) with the golden point and every
/// constraint multiplier equal to `lambda`.
fn solution_file(golden: &Value, intervals: u64, lambda: f64, name: &str) -> PathBuf {
    let x: Vec<Value> = golden["variables"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v["value"].clone())
        .collect();
    let m = golden["constraints"].as_array().unwrap().len();
    let file = serde_json::json!({
        "intervals": intervals,
        "nlp": {"x": x},
        "multipliers": {"constraints": vec![lambda; m]},
    });
    let path = temp(name);
    std::fs::write(&path, file.to_string()).unwrap();
    path
}

#[test]
fn the_hessian_is_linear_in_multipliers_from_a_solution_file() {
    let file = root().join("examples/goddard.brace");
    let golden = read(&golden_path("goddard"));
    let intervals = 100;
    let hessians: Vec<HashMap<(usize, usize), f64>> = [1.0, 2.0, 3.0]
        .iter()
        .map(|&l| {
            let s = solution_file(&golden, intervals, l, &format!("goddard-solution-{l}.json"));
            let s = s.to_str().unwrap();
            let d = derivatives(
                &file,
                &temp(&format!("goddard-lambda-{l}.json")),
                &["--at", s, "--multipliers", s],
            );
            // The solution's point is the golden point.
            assert_eq!(d["variables"], golden["variables"]);
            triplets(&d["hessian"])
        })
        .collect();
    // H(lambda = c) = H_f + c H_g: H(1) is the golden file's, and H(3) - H(2) = H(2) - H(1).
    let golden_h = triplets(&golden["hessian"]);
    let mut moved = 0;
    for (key, &h1) in &hessians[0] {
        assert!(close(h1, golden_h[key]), "{key:?}");
        let (h2, h3) = (hessians[1][key], hessians[2][key]);
        assert!(
            ((h3 - h2) - (h2 - h1)).abs() <= 1e-12 * (1.0 + h3.abs()),
            "{key:?}: {h1} {h2} {h3}"
        );
        if (h2 - h1).abs() > 1e-9 {
            moved += 1;
        }
    }
    assert!(moved > 0, "the multipliers changed no Hessian entry");
    // Wrong length: exit 2.
    let short = temp("goddard-short.json");
    std::fs::write(&short, r#"{"multipliers": {"constraints": [1.0]}}"#).unwrap();
    let o = brace(&[
        "derivatives",
        file.to_str().unwrap(),
        "--multipliers",
        short.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
}
