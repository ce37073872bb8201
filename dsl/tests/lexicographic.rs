//! Lexicographic objectives (`maximize a then minimize b within tol`) against optima
//! derived by hand, with both solvers: `brace solve` solves the first objective, then the
//! second with the first held within its tolerance by one summed constraint row.
//! Release mode: `cargo test --release --workspace --test lexicographic`.

mod cli_common;
use cli_common::{brace, read_json};
use std::path::{Path, PathBuf};

fn model() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/inputs/ok/lexicographic.brace")
}

/// u in [0, 1]^2 on N = 4 intervals. The first stage: sum(u0 + u1) is at most 2N = 8, at
/// u = (1, 1). The second: sum(u0^2 + 2 u1^2) with sum(u0 + u1) >= (1 - tol) 8; by
/// symmetry and strict convexity every interval has u0 + u1 = s = 2 (1 - tol), and
/// u0^2 + 2 u1^2 on that line is least at u0 = 2 s / 3, u1 = s / 3, unless u0 = 1 binds:
/// - tol = 0.4: s = 1.2, u = (0.8, 0.4), objective 4 (0.64 + 0.32) = 3.84;
/// - tol = 0.1: s = 1.8, u0 = 1.2 > 1, so u = (1, 0.8), objective 4 (1 + 1.28) = 9.12.
#[test]
fn the_second_stage_keeps_the_first_objective_within_its_tolerance() {
    let cases = [(0.4, [0.8, 0.4], 3.84), (0.1, [1.0, 0.8], 9.12)];
    let mut solvers = vec!["ipm"];
    match brace_solvers::ipopt::Ipopt::unavailable_reason() {
        None => solvers.push("ipopt"),
        Some(reason) if std::env::var("BRACE_REQUIRE_BACKENDS").as_deref() == Ok("1") => {
            panic!("BRACE_REQUIRE_BACKENDS=1 but Ipopt is unavailable: {reason}")
        }
        Some(reason) => eprintln!("skipped Ipopt: {reason}"),
    }
    for solver in solvers {
        for (tol, u, objective) in cases {
            let dir = std::env::temp_dir().join(format!(
                "brace-lexicographic-{}-{solver}-{tol}",
                std::process::id()
            ));
            let _ = std::fs::remove_dir_all(&dir);
            let out = brace(&[
                "solve",
                model().to_str().unwrap(),
                "--set",
                &format!("tol={tol}"),
                "--solver",
                solver,
                "--option",
                "print_level=0",
                "--out",
                dir.to_str().unwrap(),
            ]);
            let stderr = String::from_utf8_lossy(&out.stderr);
            assert!(out.status.success(), "{solver} tol {tol}: {stderr}");
            let first = read_json(&dir.join("stages/first_objective/solution.json"));
            assert!(
                (first["objective"].as_f64().unwrap() - 8.0).abs() < 1e-6,
                "{first}"
            );
            let sol = read_json(&dir.join("solution.json"));
            assert_eq!(sol["status"], "optimal");
            let got = sol["objective"].as_f64().unwrap();
            assert!((got - objective).abs() < 1e-6, "{solver} tol {tol}: {got}");
            for row in sol["controls"]["u"].as_array().unwrap() {
                for (i, want) in u.iter().enumerate() {
                    let x = row[i].as_f64().unwrap();
                    assert!((x - want).abs() < 1e-5, "{solver} tol {tol}: u = {row}");
                }
            }
            let lex = &sol["lexicographic"];
            assert_eq!(lex["within"].as_f64(), Some(tol));
            let bound = lex["first_objective_bound"].as_f64().unwrap();
            assert!((bound - (1.0 - tol) * 8.0).abs() < 1e-6, "{lex}");
            // The first objective at the solution sits on its bound (the second stage
            // wants to give all of it up), to the solver's tolerance.
            let kept = lex["first_objective"].as_f64().unwrap();
            assert!((kept - bound).abs() < 1e-6, "{lex}");
            let _ = std::fs::remove_dir_all(&dir);
        }
    }
}

/// `brace check` says there is a second stage and counts its bound row.
#[test]
fn check_reports_the_second_stage() {
    let out = brace(&["check", model().to_str().unwrap()]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success());
    assert!(
        stdout.contains("4 constraints; then a second objective (1 more constraint"),
        "{stdout}"
    );
}
