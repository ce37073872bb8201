//! The `brace` command line.

use std::process::ExitCode;

/// Entry point of the `brace` binary.
pub fn main() -> ExitCode {
    eprintln!("brace: no commands yet");
    ExitCode::from(2)
}
