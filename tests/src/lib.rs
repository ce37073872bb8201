//! End-to-end tests of brace live in `tests/*.rs`; this library only hosts shared helpers.

/// (info string, first line number, code) of every fenced block of a Markdown text.
pub fn fenced_blocks(doc: &str) -> Vec<(String, usize, String)> {
    let mut out = Vec::new();
    let mut current: Option<(String, usize, String)> = None;
    for (i, line) in doc.lines().enumerate() {
        match (&mut current, line.strip_prefix("```")) {
            (None, Some(info)) => current = Some((info.trim().to_string(), i + 2, String::new())),
            (Some(_), Some(_)) => out.extend(current.take()),
            (Some((_, _, code)), None) => {
                code.push_str(line);
                code.push('\n');
            }
            (None, None) => {}
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    /// `scripts/test.sh` runs the tests a second time from a copy of the repository, with
    /// `BRACE_TEST_IN_COPY` set to the copy's folder, to show that they need nothing beside
    /// the repository. The paths they read are fixed when they are compiled
    /// (`env!("CARGO_MANIFEST_DIR")`), so that run proves something only if the copy was
    /// compiled from the copy, not reused from the original's build.
    #[test]
    fn compiled_from_the_copy_under_test() {
        let Some(copy) = std::env::var_os("BRACE_TEST_IN_COPY") else {
            return;
        };
        let copy = Path::new(&copy).canonicalize().expect("the copy's folder");
        let built = Path::new(env!("CARGO_MANIFEST_DIR"));
        let here = built.canonicalize().unwrap_or(built.to_path_buf());
        assert!(
            here.starts_with(&copy),
            "the tests were compiled from {}, not from the copy in {}",
            here.display(),
            copy.display()
        );
    }
}
