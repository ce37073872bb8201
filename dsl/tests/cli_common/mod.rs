//! Shared helpers of the tests that run the `brace` binary: running it (plain colours),
//! reading what it prints and writes, and scratch folders removed when the test passes
//! (kept after a failure, to be looked at).

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

/// `brace ARGS` in the test's working directory.
pub fn brace(args: &[&str]) -> Output {
    command(args).output().expect("run brace")
}

/// `brace ARGS` run in `dir`.
pub fn brace_in(dir: &Path, args: &[&str]) -> Output {
    command(args).current_dir(dir).output().expect("run brace")
}

/// The command, for a test that sets more (environment, stdin).
pub fn command(args: &[&str]) -> Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_brace"));
    cmd.args(args).env("NO_COLOR", "1");
    cmd
}

pub fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

pub fn read_json(path: &Path) -> Value {
    let text = std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("cannot read `{}`: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("`{}` is not JSON: {e}", path.display()))
}

/// An empty folder for one test, `brace-NAME-PID` in the temporary folder, removed when
/// the guard is dropped unless the test is failing.
pub struct Scratch(PathBuf);

/// A fresh [`Scratch`] named after the test.
pub fn scratch(name: &str) -> Scratch {
    let dir = std::env::temp_dir().join(format!("brace-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create a scratch folder");
    Scratch(dir)
}

impl Scratch {
    /// The folder, left in place after the test (a fixture that outlives the guard, e.g.
    /// a solution shared by several tests).
    pub fn keep(self) -> PathBuf {
        std::mem::ManuallyDrop::new(self).0.clone()
    }
}

impl std::ops::Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<Path> for Scratch {
    fn as_ref(&self) -> &Path {
        &self.0
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}
