//! The `brace` binary: exit codes 0 (ok), 1 (the program is wrong), 2 (usage, missing
//! file), the summary line, diagnostics on stderr, `--set` overrides.

mod cli_common;
use cli_common::{brace, text};
use std::path::{Path, PathBuf};
use std::process::Command;

fn repo(rel: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(rel)
        .display()
        .to_string()
}

fn temp_file(name: &str, contents: &[u8]) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("brace-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, contents).unwrap();
    path
}

#[test]
fn check_of_a_good_file_prints_the_summary_and_exits_0() {
    let out = brace(&["check", &repo("examples/cart_pole.brace")]);
    assert_eq!(out.status.code(), Some(0), "stderr: {}", text(&out.stderr));
    // 4 states at 41 points + 1 control on 40 intervals; 160 defects + 4 + 4 boundary rows.
    assert_eq!(
        text(&out.stdout).trim(),
        "cart_pole: 1 state (4 entries), 1 control (1), 0 vars (0), 40 intervals (trapezoidal); \
         NLP: 204 variables, 168 constraints"
    );
}

#[test]
fn every_example_checks() {
    for name in [
        "brachistochrone",
        "cart_pole",
        "goddard",
        "pendulum",
        "two_link_arm",
    ] {
        let out = brace(&["check", &repo(&format!("examples/{name}.brace"))]);
        assert_eq!(out.status.code(), Some(0), "{name}: {}", text(&out.stderr));
        assert!(text(&out.stdout).starts_with(&format!("{name}: ")));
        assert!(
            out.stderr.is_empty(),
            "{name} has warnings: {}",
            text(&out.stderr)
        );
    }
}

#[test]
fn check_of_a_bad_file_prints_diagnostics_and_exits_1() {
    let path = temp_file("shape.brace", b"problem p {\n  horizon 1\n  mesh 4\n  state x: vec[3]\n  control u: vec[4]\n  dynamics { der(x) == x + u }\n  find feasible\n}\n");
    let out = brace(&["check", path.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    let err = text(&out.stderr);
    assert!(err.contains("cannot add vec[3] and vec[4]"), "{err}");
    assert!(
        err.contains("shape.brace:6:"),
        "file:line:col missing: {err}"
    );
    assert!(err.contains("has 1 error"), "{err}");
    assert!(out.stdout.is_empty());
}

#[test]
fn garbage_and_empty_files_exit_1_without_crashing() {
    let garbage: Vec<u8> = (0..2000u32)
        .map(|i| (i.wrapping_mul(2654435761) >> 13) as u8)
        .collect();
    for (name, bytes) in [
        ("garbage.brace", garbage.as_slice()),
        ("empty.brace", b"".as_slice()),
    ] {
        let path = temp_file(name, bytes);
        let out = brace(&["check", path.to_str().unwrap()]);
        assert_eq!(out.status.code(), Some(1), "{name}: {}", text(&out.stderr));
        assert!(text(&out.stderr).contains("Error"), "{name}");
    }
    let deep = format!("const a = {}1{}", "(".repeat(100_000), ")".repeat(100_000));
    let path = temp_file("deep.brace", deep.as_bytes());
    let out = brace(&["check", path.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains("brackets nest more than 100 deep"));
}

#[test]
fn usage_errors_and_missing_files_exit_2() {
    assert_eq!(brace(&[]).status.code(), Some(2));
    assert_eq!(brace(&["check"]).status.code(), Some(2));
    assert_eq!(brace(&["frobnicate"]).status.code(), Some(2));
    assert_eq!(
        brace(&["check", "x.brace", "--set", "novalue"])
            .status
            .code(),
        Some(2)
    );
    let out = brace(&["check", "/definitely/not/here.brace"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("cannot read"));
    assert_eq!(brace(&["--help"]).status.code(), Some(0));
}

#[test]
fn set_overrides_a_param() {
    let path = temp_file("mesh.brace", b"param n: real = 10\nproblem p {\n  horizon 1\n  mesh n\n  state x: real\n  control u: real\n  dynamics { der(x) == u }\n  minimize integral(u^2)\n}\n");
    let out = brace(&["check", path.to_str().unwrap(), "--set", "n=25"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    // 26 state points + 25 control intervals; 25 defects.
    assert!(
        text(&out.stdout).contains("25 intervals (euler); NLP: 51 variables, 25 constraints"),
        "{}",
        text(&out.stdout)
    );
    let out = brace(&["check", path.to_str().unwrap(), "--set", "m=3"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        text(&out.stderr).contains("there is no param `m`"),
        "{}",
        text(&out.stderr)
    );
    let out = brace(&["check", path.to_str().unwrap(), "--set", "n=[1, 2]"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        text(&out.stderr).contains("is vec[2], but its type is real"),
        "{}",
        text(&out.stderr)
    );
    // A param set twice is an error, not the last (or first) value silently.
    let out = brace(&[
        "check",
        path.to_str().unwrap(),
        "--set",
        "n=5",
        "--set",
        "n=6",
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        text(&out.stderr).contains("`--set n` is given twice"),
        "{}",
        text(&out.stderr)
    );
}

/// An unknown `--set` name: the caret is on the name in the echoed argument, and the
/// closest params (case ignored) are suggested.
#[test]
fn set_of_an_unknown_param_points_at_the_name_and_suggests_the_closest() {
    let out = brace(&[
        "check",
        &repo("examples/cart_pole.brace"),
        "--set",
        "L=0.1",
        "--set",
        "m_car=2",
    ]);
    assert_eq!(out.status.code(), Some(1));
    let stderr = text(&out.stderr);
    let lines: Vec<&str> = stderr.lines().collect();
    let caret_under = |arg: &str| {
        let at = lines
            .iter()
            .position(|l| l.ends_with(arg))
            .unwrap_or_else(|| panic!("`{arg}` not echoed: {stderr}"));
        let (echo, marks) = (lines[at], lines[at + 1]);
        let start = echo.find("--set ").unwrap() + "--set ".len();
        let end = start + arg["--set ".len()..].find('=').unwrap();
        let marked: Vec<usize> = marks
            .char_indices()
            .filter(|(_, c)| "─┬".contains(*c))
            .map(|(i, _)| marks[..i].chars().count())
            .collect();
        let echo_start = echo[..start].chars().count();
        let echo_end = echo[..end].chars().count();
        assert_eq!(
            marked,
            (echo_start..echo_end).collect::<Vec<_>>(),
            "{stderr}"
        );
    };
    caret_under("--set L=0.1");
    caret_under("--set m_car=2");
    assert!(stderr.contains("did you mean `l`?"), "{stderr}");
    assert!(stderr.contains("did you mean `m_cart`?"), "{stderr}");
    // A far name gets the list of params instead.
    let out = brace(&[
        "check",
        &repo("examples/cart_pole.brace"),
        "--set",
        "gravity=9",
    ]);
    let stderr = text(&out.stderr);
    assert!(
        stderr.contains("params: m_cart, m_pole, l, d_max, u_max"),
        "{stderr}"
    );
}

/// A bad `--set` value is still underlined at the value.
#[test]
fn a_bad_set_value_is_underlined_at_the_value() {
    let out = brace(&[
        "check",
        &repo("examples/cart_pole.brace"),
        "--set",
        "l=[1, 2]",
    ]);
    assert_eq!(out.status.code(), Some(1));
    let stderr = text(&out.stderr);
    assert!(stderr.contains("--set l=[1, 2]"), "{stderr}");
    assert!(
        stderr.contains("is vec[2], but its type is real"),
        "{stderr}"
    );
    let echo = stderr
        .lines()
        .position(|l| l.ends_with("--set l=[1, 2]"))
        .unwrap();
    let marks = stderr.lines().nth(echo + 1).unwrap();
    let echo_line = stderr.lines().nth(echo).unwrap();
    let first_mark = marks.chars().position(|c| "─┬".contains(c)).unwrap();
    let value_at = echo_line.chars().count() - "[1, 2]".len();
    assert_eq!(first_mark, value_at, "{stderr}");
}

/// A reader that stops early (`brace check FILE | head -1`): brace ends quietly, as other
/// command-line tools do, not with an internal error.
#[test]
fn a_closed_output_pipe_ends_brace_quietly() {
    use std::io::{BufRead, BufReader};
    use std::process::Stdio;
    let mut child = Command::new(env!("CARGO_BIN_EXE_brace"))
        .args([
            "check",
            &repo("std-lib/models/anymal_kinova/pick_and_place.brace"),
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run brace");
    let mut first = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut first)
        .unwrap();
    // The pipe is closed here, with eleven summary lines still to come.
    let out = child.wait_with_output().unwrap();
    assert!(
        first.starts_with("[scenario=flat, objective=G1]"),
        "{first}"
    );
    let stderr = text(&out.stderr);
    assert!(!stderr.contains("internal error"), "{stderr}");
}
