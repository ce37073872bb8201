//! The standard library is built into `brace`: the embedded files are exactly those of
//! `std-lib/` (but `models/`), a copied std-lib model checks and solves from an empty
//! folder with `$BRACE_STD_LIB` unset, and `$BRACE_STD_LIB` replaces the embedded copy.

mod cli_common;
use cli_common::{scratch, text};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use brace_dsl::std_lib;

fn std_lib_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../std-lib")
}

/// Every file under `dir` but `models/`, by its `/`-separated path relative to `root`.
fn files(root: &Path, dir: &Path, out: &mut BTreeMap<String, Vec<u8>>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            if path != root.join("models") {
                files(root, &path, out);
            }
        } else {
            let rel = path.strip_prefix(root).unwrap();
            let rel: Vec<String> = rel
                .components()
                .map(|c| c.as_os_str().to_string_lossy().into_owned())
                .collect();
            out.insert(rel.join("/"), std::fs::read(&path).unwrap());
        }
    }
}

/// `brace ARGS` in `dir`, with `$BRACE_STD_LIB` set to `std_lib` or removed.
fn brace_in(dir: &Path, std_lib: Option<&Path>, args: &[&str]) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_brace"));
    cmd.args(args).current_dir(dir).env("NO_COLOR", "1");
    match std_lib {
        Some(d) => cmd.env("BRACE_STD_LIB", d),
        None => cmd.env_remove("BRACE_STD_LIB"),
    };
    cmd.output().expect("run brace")
}

/// A folder holding only a copy of the std-lib's base_shift model.
fn base_shift_alone(test: &str) -> cli_common::Scratch {
    let dir = scratch(test);
    std::fs::copy(
        std_lib_dir().join("models/anymal_kinova/base_shift.brace"),
        dir.join("base_shift.brace"),
    )
    .unwrap();
    dir
}

#[test]
fn the_embedded_files_are_the_std_lib_folder() {
    let root = std_lib_dir().canonicalize().unwrap();
    let mut on_disk = BTreeMap::new();
    files(&root, &root, &mut on_disk);
    let embedded: BTreeMap<String, Vec<u8>> = std_lib::FILES
        .iter()
        .map(|(rel, bytes)| (rel.to_string(), bytes.to_vec()))
        .collect();
    assert_eq!(
        embedded.keys().collect::<Vec<_>>(),
        on_disk.keys().collect::<Vec<_>>()
    );
    for (rel, bytes) in &on_disk {
        assert!(
            embedded[rel] == *bytes,
            "{rel} differs from its embedded copy"
        );
    }
    for rel in embedded.keys() {
        assert!(std_lib::embedded(rel).is_some(), "{rel} is not UTF-8 text");
    }
}

#[test]
fn the_embedded_names_are_the_modules_and_robots() {
    if std::env::var_os("BRACE_STD_LIB").is_some() {
        eprintln!("skipped: $BRACE_STD_LIB is set");
        return;
    }
    assert_eq!(
        std_lib::module_names(),
        ["std.contact", "std.legged", "std.rotations"]
    );
    assert_eq!(std_lib::robot_names(), ["std.anymal_kinova"]);
    assert!(matches!(
        std_lib::locate(&std_lib::robot_file("anymal_kinova")),
        Some(std_lib::Located::Embedded(_))
    ));
}

#[test]
fn a_std_lib_model_checks_and_solves_from_an_empty_folder() {
    let dir = base_shift_alone("solve");
    let out = brace_in(&dir, None, &["check", "base_shift.brace"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert!(text(&out.stdout).starts_with("base_shift: 2 states (48 entries)"));
    let out = brace_in(
        &dir,
        None,
        &[
            "solve",
            "base_shift.brace",
            "--set",
            "intervals=2",
            "--option",
            "print_level=0",
        ],
    );
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert!(dir.join("base_shift/solution.json").is_file());
}

#[test]
fn brace_std_lib_replaces_the_embedded_copy() {
    let dir = base_shift_alone("override");
    // An empty folder has no modules and no robots: the embedded ones are not used.
    let empty = scratch("override-empty");
    let out = brace_in(&dir, Some(&empty), &["check", "base_shift.brace"]);
    assert_eq!(out.status.code(), Some(1));
    let stderr = text(&out.stderr);
    assert!(
        stderr.contains("the standard library has no module `std.legged`"),
        "{stderr}"
    );
    std::fs::write(empty.join("legged.brace"), "").unwrap();
    let out = brace_in(&dir, Some(&empty), &["check", "base_shift.brace"]);
    let stderr = text(&out.stderr);
    assert!(
        stderr.contains("the standard library has no robot `std.anymal_kinova`"),
        "{stderr}"
    );
    assert!(stderr.contains("$BRACE_STD_LIB = "), "{stderr}");
    // A copy whose robot lacks a foot frame: its error shows the copy is what is read.
    let copy = scratch("override-copy");
    let robot = copy.join("robots/anymal_kinova");
    std::fs::create_dir_all(&robot).unwrap();
    let urdf = std::fs::read_to_string(std_lib_dir().join(std_lib::robot_file("anymal_kinova")))
        .unwrap()
        .replace("\"LF_FOOT\"", "\"LF_TOE\"");
    std::fs::write(robot.join("anymal_kinova.urdf"), urdf).unwrap();
    std::fs::copy(
        std_lib_dir().join("legged.brace"),
        copy.join("legged.brace"),
    )
    .unwrap();
    let out = brace_in(&dir, Some(&copy), &["check", "base_shift.brace"]);
    assert_eq!(out.status.code(), Some(1));
    let stderr = text(&out.stderr);
    assert!(
        stderr.contains("robot `anymal` has no frame \"LF_FOOT\""),
        "{stderr}"
    );
    // Modules come from the folder too.
    std::fs::write(
        dir.join("uses_contact.brace"),
        "import std.contact\nproblem p {\n  horizon 1\n  mesh 2\n  state x: real\n  \
         dynamics { der(x) == 0 }\n  always: normal_force([0, 0, x], [0, 0, 1]) >= 0\n  \
         find feasible\n}\n",
    )
    .unwrap();
    let out = brace_in(&dir, None, &["check", "uses_contact.brace"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let out = brace_in(&dir, Some(&copy), &["check", "uses_contact.brace"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        text(&out.stderr).contains("the standard library has no module `std.contact`"),
        "{}",
        text(&out.stderr)
    );
}
