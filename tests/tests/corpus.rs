//! The data-driven corpus: every `inputs/bad/*.brace` must fail with the diagnostic its
//! `# expect:` header names, rendered output pinned as an insta snapshot; every
//! `inputs/ok/*.brace` must check cleanly, its summary pinned.

use std::path::{Path, PathBuf};

use brace_dsl::{Error, load_file};

/// The corpus directory, relative to the package root (the working directory of tests),
/// so that paths inside diagnostics are the same on every machine.
fn corpus(kind: &str) -> Vec<PathBuf> {
    let dir = Path::new("inputs").join(kind);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("cannot list {}: {e}", dir.display()))
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "brace"))
        .collect();
    files.sort();
    files
}

/// The text after `# expect:` on the first line.
fn expectation(path: &Path) -> String {
    let bytes = std::fs::read(path).unwrap();
    let text = String::from_utf8_lossy(&bytes);
    let first = text.lines().next().unwrap_or("");
    first
        .strip_prefix("# expect:")
        .unwrap_or_else(|| panic!("{} has no `# expect:` header", path.display()))
        .trim()
        .to_string()
}

fn stem(path: &Path) -> String {
    path.file_stem().unwrap().to_string_lossy().into_owned()
}

#[test]
fn bad_files_fail_with_their_expected_diagnostic() {
    let files = corpus("bad");
    assert!(
        files.len() >= 30,
        "the bad corpus has only {} files",
        files.len()
    );
    let mut problems = Vec::new();
    for path in &files {
        let expect = expectation(path);
        match load_file(path) {
            Ok(_) => problems.push(format!(
                "{}: checked cleanly, expected `{expect}`",
                path.display()
            )),
            Err(Error::Io { message, .. }) => {
                problems.push(format!("{}: i/o error {message}", path.display()))
            }
            Err(Error::Invalid(report)) => {
                let errors: Vec<&str> = report
                    .diagnostics
                    .iter()
                    .filter(|d| d.is_error())
                    .map(|d| d.message.as_str())
                    .collect();
                if !errors.iter().any(|m| m.contains(&expect)) {
                    problems.push(format!(
                        "{}: expected `{expect}`, got {errors:?}",
                        path.display()
                    ));
                }
                let rendered = report.render(false);
                insta::assert_snapshot!(format!("bad_{}", stem(path)), rendered);
            }
        }
    }
    assert!(
        problems.is_empty(),
        "corpus mismatches:\n{}",
        problems.join("\n")
    );
}

#[test]
fn multiple_errors_are_reported_together() {
    let Err(Error::Invalid(report)) = load_file(Path::new("inputs/bad/multiple_errors.brace"))
    else {
        panic!("multiple_errors.brace must fail");
    };
    let messages: Vec<&str> = report
        .diagnostics
        .iter()
        .filter(|d| d.is_error())
        .map(|d| d.message.as_str())
        .collect();
    for expected in [
        "the bounds of state `x` are empty",
        "unknown name `y`",
        "control `u` does not exist at the last mesh point",
        "cannot add vec[2] and vec[3]",
    ] {
        assert!(
            messages.iter().any(|m| m.contains(expected)),
            "missing `{expected}` in {messages:?}"
        );
    }
}

#[test]
fn ok_files_check_cleanly() {
    let files = corpus("ok");
    assert!(!files.is_empty());
    for path in &files {
        match load_file(path) {
            Ok(compiled) => {
                let text = format!(
                    "{}\n{}",
                    compiled.summary().unwrap(),
                    compiled.render_warnings(false)
                );
                insta::assert_snapshot!(format!("ok_{}", stem(path)), text);
            }
            Err(e) => panic!("{} should check cleanly:\n{e}", path.display()),
        }
    }
}
