//! Ctrl-C during `brace solve` (docs/solve.md): SIGINT stops the solver at the end of its
//! iteration, the iterate is written with status `interrupted` and the exit code is 5; a
//! second SIGINT ends the process at once with no half-written file.
//! Release mode: `cargo test --release --workspace --test interrupt`.

mod cli_common;
use cli_common::scratch;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

/// The cart-pole example on 20,000 intervals: about 20 iterations of 0.1 s each.
fn long_problem(dir: &Path) -> PathBuf {
    let example = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/cart_pole.brace");
    let text = std::fs::read_to_string(example).unwrap();
    assert!(text.contains("mesh 40"));
    let path = dir.join("long.brace");
    std::fs::write(&path, text.replace("mesh 40", "mesh 20000")).unwrap();
    path
}

fn start(dir: &Path, solver: &str) -> Child {
    Command::new(env!("CARGO_BIN_EXE_brace"))
        .args(["solve", "long.brace", "--solver", solver, "--out", "out"])
        .current_dir(dir)
        .env("NO_COLOR", "1")
        .stderr(Stdio::piped())
        .spawn()
        .expect("run brace")
}

fn sigint(child: &Child) {
    let ok = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(ok.success());
}

/// An iteration row of any backend's table: the iteration number first, then figures.
fn iteration_of(line: &str) -> Option<usize> {
    let mut fields = line.split_whitespace();
    let k = fields.next()?.trim_end_matches('r').parse().ok()?;
    (fields.count() >= 5).then_some(k)
}

/// Reads stderr until iteration `k` is printed; the lines so far.
fn wait_for_iteration(lines: &mut impl Iterator<Item = String>, k: usize) -> Option<Vec<String>> {
    let mut seen = Vec::new();
    for line in lines.by_ref() {
        seen.push(line.clone());
        if line.contains("could not start") {
            return None;
        }
        if iteration_of(&line).is_some_and(|i| i >= k) {
            return Some(seen);
        }
    }
    panic!("the solve ended before iteration {k}: {}", seen.join("\n"));
}

#[test]
fn ctrl_c_writes_the_iterate_with_status_interrupted() {
    for solver in ["ipm", "ipopt"] {
        let dir = scratch(solver);
        long_problem(&dir);
        let mut child = start(&dir, solver);
        let mut lines = BufReader::new(child.stderr.take().unwrap())
            .lines()
            .map_while(Result::ok);
        let Some(_) = wait_for_iteration(&mut lines, 2) else {
            eprintln!("{solver} is not installed here: skipped");
            let _ = child.wait();
            continue;
        };
        sigint(&child);
        let rest: Vec<String> = lines.collect();
        let status = child.wait().unwrap();
        let err = rest.join("\n");
        assert_eq!(status.code(), Some(5), "{solver}: {err}");
        assert!(
            err.contains("stopping at the end of this iteration"),
            "{solver}: {err}"
        );
        assert!(err.contains("status: interrupted"), "{solver}: {err}");
        let solution: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("out/solution.json")).unwrap())
                .unwrap();
        assert_eq!(solution["status"], "interrupted", "{solver}");
        // Stopped early, at an iterate of the right size: not the optimum's ~20 iterations.
        let iterations = solution["iterations"].as_u64().unwrap();
        assert!(
            (2..15).contains(&iterations),
            "{solver}: {iterations} iterations"
        );
        assert_eq!(solution["time"].as_array().unwrap().len(), 20_001);
        assert!(dir.join("out/trajectory.csv").exists());
    }
}

#[test]
fn a_second_ctrl_c_ends_at_once_leaving_no_partial_file() {
    let dir = scratch("twice");
    long_problem(&dir);
    let mut child = start(&dir, "ipm");
    let mut lines = BufReader::new(child.stderr.take().unwrap())
        .lines()
        .map_while(Result::ok);
    wait_for_iteration(&mut lines, 1).expect("ipm is built in");
    sigint(&child);
    std::thread::sleep(std::time::Duration::from_millis(20));
    sigint(&child);
    let _rest: Vec<String> = lines.collect();
    let status = child.wait().unwrap();
    // 130 from the handler; a signal exit if the solve had just ended and restored the
    // default handler. Either way not 5 after a full write, unless the files are whole.
    assert_ne!(status.code(), Some(0));
    let out = dir.join("out");
    if out.exists() {
        for entry in std::fs::read_dir(&out).unwrap() {
            let path = entry.unwrap().path();
            assert_ne!(
                path.extension().and_then(|e| e.to_str()),
                Some("brace-tmp"),
                "{}",
                path.display()
            );
        }
        if let Ok(text) = std::fs::read_to_string(out.join("solution.json")) {
            serde_json::from_str::<serde_json::Value>(&text).expect("a whole solution.json");
        }
    }
    assert!(
        matches!(status.code(), Some(130) | Some(5) | None),
        "{status:?}"
    );
}
