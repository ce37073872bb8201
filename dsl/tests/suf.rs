//! `brace suf`, the independent check of robust blocks: against hand answers (the
//! two-link arm holding still, a static actuator under ball, box and segment sets, a
//! block where the affine recourse is not exact), and end to end on the CLI, the
//! quadruped's solved radius included.
//! Release mode: `cargo test --release -p brace-dsl --test suf`.

mod cli_common;
use cli_common::{brace, scratch, text};
use std::path::{Path, PathBuf};

use brace_dsl::suf::{self, Options, Report};
use brace_solvers::ipm::IpmSolver;
use brace_solvers::{Solver, Status};
use serde_json::Value;

fn input(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../tests/inputs")
        .join(name)
}

/// Solves `path` with brace's ipm; the solution as `brace solve` writes it.
fn solve(path: &Path) -> Value {
    let compiled = brace_dsl::load_file(path).unwrap();
    let mut t = brace_dsl::transcribe::transcribe(&compiled.model).unwrap();
    let mut solver = IpmSolver::default();
    solver.set_option("print_level", "0").unwrap();
    let s = solver.solve(&mut t.nlp, None).unwrap();
    assert_eq!(s.status, Status::Optimal, "{}", path.display());
    brace_dsl::cli::solve::solution_json(&compiled.model, &t, &s, "ipm")
}

/// The check of block `block` of `path` at `solution` (the initial guess for `None`).
fn check(path: &Path, solution: Option<&Value>, block: usize) -> Report {
    let compiled = brace_dsl::load_file(path).unwrap();
    let model = &compiled.model;
    let t = brace_dsl::transcribe::transcribe(model).unwrap();
    let nominal = match solution {
        None => suf::nominal::from_guess(model, &t),
        Some(s) => {
            let required = suf::required_names(model, block);
            suf::nominal::from_solution(model, &t, s, &required).unwrap()
        }
    };
    let options = Options {
        block,
        ..Options::default()
    };
    suf::check(model, &nominal, &compiled.sources, &options).unwrap()
}

/// The two-link arm's hand answer: min over i of (tau_max - |g_i|) / norm(row i of J').
fn hold_hand_answer() -> f64 {
    let (l1, l2, m1, m2, g0, tau_max) = (0.5, 0.4, 2.0, 1.5, 9.81, 20.0);
    let q: [f64; 2] = [0.3, 0.5];
    let (s1, c1) = q[0].sin_cos();
    let (s12, c12) = (q[0] + q[1]).sin_cos();
    let g = [
        (m1 * l1 / 2.0 + m2 * l1) * g0 * c1 + m2 * l2 / 2.0 * g0 * c12,
        m2 * l2 / 2.0 * g0 * c12,
    ];
    let j = [
        [-l1 * s1 - l2 * s12, -l2 * s12],
        [l1 * c1 + l2 * c12, l2 * c12],
    ];
    (0..2)
        .map(|i| {
            let row = [j[0][i], j[1][i]]; // row i of J' is column i of J
            (tau_max - g[i].abs()) / (row[0] * row[0] + row[1] * row[1]).sqrt()
        })
        .fold(f64::INFINITY, f64::min)
}

fn assert_close(what: &str, got: f64, want: f64, tol: f64) {
    assert!(
        (got - want).abs() <= tol,
        "{what}: {got} but the hand answer is {want} (difference {:.3e})",
        got - want
    );
}

#[test]
fn the_arm_holding_still_matches_the_hand_formula_at_the_guess_and_the_solution() {
    let path = input("robust/hold.brace");
    let hand = hold_hand_answer();
    assert_close("the hand formula", hand, 7.1469258, 1e-7);
    let solution = solve(&path);
    for (source, report) in [
        ("guess", check(&path, None, 0)),
        ("solution", check(&path, Some(&solution), 0)),
    ] {
        assert!(report.optimised);
        assert_eq!(report.points.len(), 4);
        for p in &report.points {
            assert_close(
                &format!("{source} k = {} suf_affine", p.k),
                p.suf_affine,
                hand,
                1e-6,
            );
            assert_close(
                &format!("{source} k = {} suf_lp", p.k),
                p.suf_lp,
                hand,
                1e-6,
            );
            let r = p.radius.unwrap();
            assert!(
                r <= p.suf_affine + p.tol_radius,
                "{source} k = {}: {r} > {}",
                p.k,
                p.suf_affine
            );
            // The optimal gains are K = -J' (the equation tau + J' f == g).
            let k = p.gains[0].as_ref().unwrap();
            assert_eq!(k.len(), 4);
            assert!(p.nominal_violation.is_none());
        }
        assert!(report.failures().is_empty(), "{:?}", report.failures());
    }
    // The solve reaches the hand answer up to the counterpart's norm smoothing.
    let solved = check(&path, Some(&solution), 0);
    for p in &solved.points {
        let r = p.radius.unwrap();
        assert!(
            r > hand - 1e-5,
            "k = {}: the solved radius {r} is far below {hand}",
            p.k
        );
    }
    // The guess's radius is its init.
    assert_eq!(check(&path, None, 0).points[0].radius, Some(1.0));
}

#[test]
fn the_arm_gains_are_minus_the_jacobian_transpose() {
    let report = check(&input("robust/hold.brace"), None, 0);
    let (l1, l2) = (0.5, 0.4);
    let q: [f64; 2] = [0.3, 0.5];
    let (s1, c1) = q[0].sin_cos();
    let (s12, c12) = (q[0] + q[1]).sin_cos();
    // J' row-major: [J00, J10; J01, J11].
    let jt = [-l1 * s1 - l2 * s12, l1 * c1 + l2 * c12, -l2 * s12, l2 * c12];
    let k = report.points[0].gains[0].as_ref().unwrap();
    for (a, b) in k.iter().zip(jt) {
        assert!(
            (a + b).abs() < 1e-6,
            "K = {k:?}, -J' = {:?}",
            jt.map(|x| -x)
        );
    }
}

/// Hand answers of tests/inputs/robust/static_limits.brace (see the file).
const STATIC_BALL: f64 = 2.873_478_855_663_454; // 3 / sqrt(1.09)
const STATIC_BOX: f64 = 3.0 / 1.3;
const STATIC_SEGMENT: f64 = 8.0;
const STATIC_ELLIPSOID: f64 = 1.479_341_018_164_613_6; // 3 / sqrt(4.1125)

#[test]
fn ball_box_segment_and_ellipsoid_sets_match_their_hand_answers() {
    let path = input("robust/static_limits.brace");
    let solution = solve(&path);
    for (block, set, hand) in [
        (0, "ball", STATIC_BALL),
        (1, "box", STATIC_BOX),
        (2, "segment", STATIC_SEGMENT),
        (3, "ellipsoid", STATIC_ELLIPSOID),
    ] {
        for (source, report) in [
            ("guess", check(&path, None, block)),
            ("solution", check(&path, Some(&solution), block)),
        ] {
            assert_eq!(report.set, set);
            // Box vertices and the segment's end are exact; the ball is sampled.
            assert_eq!(report.lp_exact, set == "box" || set == "segment");
            for p in &report.points {
                let what = format!("{set} at the {source}, k = {}", p.k);
                assert_close(&format!("{what}: suf_affine"), p.suf_affine, hand, 1e-6);
                assert_close(&format!("{what}: suf_lp"), p.suf_lp, hand, 1e-6);
            }
            assert!(report.failures().is_empty(), "{:?}", report.failures());
        }
    }
    // A push along +x admits a bigger radius than a ball (asymmetric limits), a ball a
    // bigger one than a box.
    let at = |block| check(&path, None, block).points[0].suf_affine;
    assert!(at(2) > at(0) + 5.0 && at(0) > at(1) + 0.5);
    assert!((STATIC_ELLIPSOID - 3.0 / 4.1125f64.sqrt()).abs() < 1e-15);
}

#[test]
fn an_affine_recourse_can_be_worse_than_the_best_one() {
    // u >= abs(f) and u <= 1 with u = 1/2 nominal: affine 0.5, any recourse 1.
    let report = check(&input("robust/kink.brace"), None, 0);
    assert!(!report.optimised);
    for p in &report.points {
        assert_close("suf_affine", p.suf_affine, 0.5, 1e-7);
        assert_close("suf_lp", p.suf_lp, 1.0, 1e-7);
        assert!(p.suf_lp > p.suf_affine + 0.4);
        assert_eq!(p.radius, Some(0.25));
        // The best affine gain is k = 0.
        assert!(p.gains[0].as_ref().unwrap()[0].abs() < 1e-6);
    }
    assert!(report.failures().is_empty());
    // In the plane with a ball: the sampled directions and their refinement find the
    // true SUF 1 / sqrt(1.09) (at chi = [1, 0.3] / sqrt(1.09)).
    let report = check(&input("robust/kink_ball.brace"), None, 0);
    assert!(!report.lp_exact);
    for p in &report.points {
        assert_close("suf_affine", p.suf_affine, 0.5, 1e-7);
        assert_close("suf_lp", p.suf_lp, 1.0 / 1.09f64.sqrt(), 1e-7);
    }
}

#[test]
fn json_output_parses_and_has_every_field() {
    let out = brace(&[
        "suf",
        input("robust/hold.brace").to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let v: Value = serde_json::from_slice(&out.stdout).expect("JSON on stdout");
    assert_eq!(v["block"], 0);
    assert_eq!(v["ok"], true);
    let points = v["points"].as_array().unwrap();
    assert_eq!(points.len(), 4);
    for (k, p) in points.iter().enumerate() {
        assert_eq!(p["k"], k);
        assert!((p["t"].as_f64().unwrap() - 0.25 * k as f64).abs() < 1e-12);
        assert_eq!(p["radius"].as_f64(), Some(1.0));
        assert_eq!(p["optimised"], true);
        let affine = p["suf_affine"].as_f64().unwrap();
        let lp = p["suf_lp"].as_f64().unwrap();
        assert!((affine - hold_hand_answer()).abs() < 1e-6);
        assert!(lp >= affine - 1e-6);
        let k = p["gains"]["K"].as_array().expect("K as nested rows");
        assert_eq!(k.len(), 2);
        assert!(k.iter().all(|row| row.as_array().map(Vec::len) == Some(2)));
    }
    // The table says the same.
    let out = brace(&["suf", input("robust/hold.brace").to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0));
    let table = text(&out.stdout);
    for word in [
        "suf_affine",
        "suf_lp",
        "lp/affine",
        "radius / suf_affine: mean",
        "check: passed",
    ] {
        assert!(table.contains(word), "{table}");
    }
}

#[test]
fn every_direction_gives_what_the_pruned_search_gives() {
    let file = input("robust/hold.brace");
    let run = |extra: &[&str]| -> Value {
        let mut args = vec!["suf", file.to_str().unwrap(), "--json"];
        args.extend_from_slice(extra);
        let out = brace(&args);
        assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
        serde_json::from_slice(&out.stdout).unwrap()
    };
    let (pruned, all) = (run(&[]), run(&["--every-direction"]));
    for (a, b) in pruned["points"]
        .as_array()
        .unwrap()
        .iter()
        .zip(all["points"].as_array().unwrap())
    {
        let (x, y) = (a["suf_lp"].as_f64().unwrap(), b["suf_lp"].as_f64().unwrap());
        assert!((x - y).abs() < 1e-9, "{x} vs {y}");
        assert!(b["lps"].as_u64().unwrap() >= 1000, "{b}");
    }
}

#[test]
fn a_file_without_a_robust_block_exits_1_with_a_message() {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/brachistochrone.brace");
    let out = brace(&["suf", file.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        text(&out.stderr).contains("no robust block"),
        "{}",
        text(&out.stderr)
    );
    let out = brace(&[
        "suf",
        input("robust/hold.brace").to_str().unwrap(),
        "--block",
        "1",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("no robust block 1"));
}

#[test]
fn a_solution_that_does_not_fit_exits_2_naming_the_entry() {
    let dir = scratch("mismatch");
    let file = input("robust/hold.brace");
    let solution = solve(&file);
    let write = |name: &str, v: &Value| {
        let p = dir.join(name);
        std::fs::write(&p, serde_json::to_string(v).unwrap()).unwrap();
        p
    };
    let run = |p: &Path| {
        brace(&[
            "suf",
            file.to_str().unwrap(),
            "--solution",
            p.to_str().unwrap(),
        ])
    };
    // A wrong shape.
    let mut bad = solution.clone();
    bad["controls"]["tau"][1] = serde_json::json!([1.0]);
    let out = run(&write("shape.json", &bad));
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("controls.tau[1]"),
        "{}",
        text(&out.stderr)
    );
    // A missing entry the block needs.
    let mut missing = solution.clone();
    missing["controls"].as_object_mut().unwrap().remove("tau");
    let out = run(&write("missing.json", &missing));
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("`tau`"), "{}", text(&out.stderr));
    // Missing gains and radius are fine: the radius is then unknown.
    let mut no_gains = solution.clone();
    for name in ["K", "rho"] {
        no_gains["controls"].as_object_mut().unwrap().remove(name);
    }
    let p = write("no_gains.json", &no_gains);
    let out = brace(&[
        "suf",
        file.to_str().unwrap(),
        "--solution",
        p.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["points"][0]["radius"].is_null());
    assert!((v["points"][0]["suf_affine"].as_f64().unwrap() - hold_hand_answer()).abs() < 1e-6);
    // Another value of a param: checked all the same, with a warning.
    let mut other = solution.clone();
    other["parameters"]["tau_max"] = serde_json::json!(30.0);
    let out = run(&write("param.json", &other));
    assert_eq!(out.status.code(), Some(0));
    assert!(
        text(&out.stderr).contains("`tau_max` = 30"),
        "{}",
        text(&out.stderr)
    );
    // Another mesh.
    let out = run(&write(
        "mesh.json",
        &solve(&input("robust/static_limits.brace")),
    ));
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("intervals"),
        "{}",
        text(&out.stderr)
    );
}

#[test]
fn the_quadruped_solved_radius_is_within_suf_affine_within_suf_lp() {
    let dir = scratch("quadruped");
    let file = input("ok/robust_quadruped.brace");
    let solution = solve(&file);
    let path = dir.join("solution.json");
    std::fs::write(&path, serde_json::to_string(&solution).unwrap()).unwrap();
    let out = brace(&[
        "suf",
        file.to_str().unwrap(),
        "--solution",
        path.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let points = v["points"].as_array().unwrap();
    assert_eq!(points.len(), 20);
    for p in points {
        let f = |key: &str| p[key].as_f64().unwrap_or_else(|| panic!("{key} in {p}"));
        let (r, affine, lp) = (f("radius"), f("suf_affine"), f("suf_lp"));
        assert!(r <= affine + f("tol_radius"), "{p}");
        assert!(affine <= lp + f("tol_lp"), "{p}");
        // The solved radius is the affine optimum up to the counterpart's smoothing.
        assert!(r > 0.999 * affine, "{p}");
        assert_eq!(p["optimised"], true);
    }
}

/// x ramps up at slope 1 (u fixed); `x + f <= 2` admits r = 2 - x where the block holds.
fn ramp(integrator: &str) -> String {
    format!(
        "problem ramp {{\n    horizon 1\n    mesh 4\n    integrator {integrator}\n    \
         state x: real init linspace(0, 1)\n    control u: real in [1, 1] init 1\n    \
         control rho: real in [0, 10] init 1\n    dynamics {{ der(x) == u }}\n    \
         at start: x == 0\n    robust for f: real in ball(rho) {{\n        x + f <= 2\n    }}\n    \
         maximize sum(rho)\n}}\n"
    )
}

#[test]
fn the_rows_hold_at_the_interval_start_or_for_backward_euler_at_its_end() {
    let dir = scratch("ramp");
    for (integrator, shift) in [
        ("euler", 0.0),
        ("trapezoidal", 0.0),
        ("backward_euler", 1.0),
    ] {
        let path = dir.join(format!("ramp_{integrator}.brace"));
        std::fs::write(&path, ramp(integrator)).unwrap();
        let solution = solve(&path);
        for (source, report) in [
            ("guess", check(&path, None, 0)),
            ("solution", check(&path, Some(&solution), 0)),
        ] {
            for p in &report.points {
                let x = (p.k as f64 + shift) / 4.0;
                let what = format!("{integrator}, {source}, k = {}", p.k);
                assert_close(&format!("{what}: t"), p.t, x, 1e-12);
                assert_close(&format!("{what}: suf_affine"), p.suf_affine, 2.0 - x, 1e-6);
                assert_close(&format!("{what}: suf_lp"), p.suf_lp, 2.0 - x, 1e-6);
                if source == "solution" {
                    // The counterpart holds at the same point: its radius is tight.
                    let r = p.radius.unwrap();
                    assert!(
                        r <= p.suf_affine + p.tol_radius && r > p.suf_affine - 1e-5,
                        "{what}: {r}"
                    );
                }
            }
            assert!(report.failures().is_empty(), "{:?}", report.failures());
        }
    }
}
