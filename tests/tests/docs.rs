//! Every ```brace block of docs/language.md compiles (```brace,items blocks after a tiny
//! problem is added; ```brace,bad blocks must fail).

use std::collections::BTreeSet;
use std::path::Path;

use brace_dsl::compile;

const TINY_PROBLEM: &str = "\nproblem tiny {\n horizon 1\n mesh 1\n state x: real\n dynamics { der(x) == 0 }\n find feasible\n}\n";

use brace_tests::fenced_blocks as blocks;

#[test]
fn every_brace_block_of_the_language_reference_checks() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/language.md");
    let doc = std::fs::read_to_string(&path).unwrap();
    let mut counts = (0, 0, 0);
    let mut failures = Vec::new();
    for (info, line, code) in blocks(&doc) {
        let result = match info.as_str() {
            "brace" => {
                counts.0 += 1;
                compile(&code).err().map(|e| e.to_string())
            }
            "brace,items" => {
                counts.1 += 1;
                compile(&format!("{code}{TINY_PROBLEM}"))
                    .err()
                    .map(|e| e.to_string())
            }
            "brace,bad" => {
                counts.2 += 1;
                // A `# error: TEXT` comment names the error the block must produce.
                let wanted = code
                    .split("# error: ")
                    .nth(1)
                    .map(|r| r.lines().next().unwrap_or("").trim().to_string());
                match compile(&code) {
                    Ok(_) => Some("an intentionally bad block checked cleanly".to_string()),
                    Err(e) => match (wanted, e.report()) {
                        (Some(w), Some(r))
                            if !r
                                .diagnostics
                                .iter()
                                .any(|d| d.is_error() && d.message.contains(&w)) =>
                        {
                            Some(format!("expected an error containing `{w}`:\n{e}"))
                        }
                        _ => None,
                    },
                }
            }
            _ => None,
        };
        if let Some(why) = result {
            failures.push(format!("docs/language.md:{line} ({info}):\n{why}"));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
    assert!(
        counts.0 >= 8 && counts.1 >= 6 && counts.2 >= 5,
        "too few examples: {counts:?}"
    );
}

#[test]
fn the_first_example_prints_the_documented_summary() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/language.md");
    let doc = std::fs::read_to_string(&path).unwrap();
    let (_, _, code) = blocks(&doc)
        .into_iter()
        .find(|(i, _, _)| i == "brace")
        .unwrap();
    let documented = doc
        .lines()
        .find(|l| l.trim_start().starts_with("move: "))
        .unwrap()
        .trim();
    assert_eq!(
        compile(&code).unwrap().summary().unwrap().to_string(),
        documented
    );
}

#[test]
fn the_readme_example_checks_and_prints_the_documented_summary() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../README.md");
    let readme = std::fs::read_to_string(&path).unwrap();
    let (_, _, code) = blocks(&readme)
        .into_iter()
        .find(|(i, _, _)| i == "brace")
        .expect("README has a brace example");
    let documented = readme
        .lines()
        .find(|l| l.trim_start().starts_with("move: "))
        .expect("README shows the summary")
        .trim();
    assert_eq!(
        compile(&code).unwrap().summary().unwrap().to_string(),
        documented
    );
}

/// The reference's list of built-in names is the checker's (whose functions come from one
/// table), and its table of built-in functions names every one of them.
#[test]
fn the_language_reference_lists_every_built_in_name_and_function() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/language.md");
    let doc = std::fs::read_to_string(&path).unwrap();
    let list = doc
        .split("**Built-in names** cannot be redefined:")
        .nth(1)
        .and_then(|rest| rest.split('`').nth(1))
        .expect("the list of built-in names");
    let documented: BTreeSet<&str> = list.split_whitespace().collect();
    let reserved: BTreeSet<&str> = brace_dsl::check::builtin_names().collect();
    assert_eq!(documented, reserved);
    let table = doc
        .split("Built-in functions:")
        .nth(1)
        .and_then(|rest| rest.split("```").next())
        .expect("the table of built-in functions");
    let words: BTreeSet<&str> = table
        .split(|c: char| !c.is_alphanumeric() && c != '_')
        .collect();
    for name in brace_dsl::check::function_names() {
        assert!(words.contains(name), "`{name}` is not in the table");
    }
}

/// docs/solve.md's "Solver options", where an unknown `--option` points, names every key
/// ipm and nlopt accept.
#[test]
fn the_solve_docs_list_every_solver_option() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/solve.md");
    let doc = std::fs::read_to_string(&path).unwrap();
    let section = doc
        .split("## Solver options")
        .nth(1)
        .and_then(|rest| rest.split("\n## ").next())
        .expect("a Solver options section");
    let listed = brace_solvers::ipm::settings::OPTION_NAMES
        .iter()
        .chain(brace_solvers::nlopt::OPTION_NAMES);
    for key in listed {
        assert!(
            section.contains(&format!("`{key}`")),
            "docs/solve.md, Solver options, lacks `{key}`"
        );
    }
}
