//! The `brace` binary: see `brace --help`.

fn main() -> std::process::ExitCode {
    brace_dsl::cli::main()
}
