//! The `brace` binary: see `brace --help`.

fn main() -> std::process::ExitCode {
    // Like other command-line tools, end quietly when the reader of the output goes away
    // (`brace check FILE | head -1`) instead of failing to print: the default action of
    // SIGPIPE, which Rust's runtime sets to ignored.
    #[cfg(unix)]
    // SAFETY: called first, before any thread exists; SIG_DFL is a valid handler.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    brace_dsl::cli::main()
}
