//! Parsing and checking never panic: on random bytes, on mutated examples, the standard
//! library's models and the docs' blocks, and on deep nesting. Every diagnostic points
//! into its source (a file that exists, a span inside its text, a `file:line:col`), and no
//! input takes longer than [`MAX_PER_INPUT`] (a hang, not a speed, check). Bounded in time
//! (a few hundred cases each), so it runs in CI with the other tests
//! (`BRACE_FUZZ_CASES=100000` fuzzes longer locally).

use std::path::Path;
use std::sync::LazyLock;
use std::time::{Duration, Instant};

use brace_dsl::diagnostics::{Diagnostic, SourceMap, one_line};
use brace_dsl::{Options, compile_with};
use proptest::prelude::*;

/// Any input compiles (or fails) well within this; typical inputs take milliseconds.
const MAX_PER_INPUT: Duration = Duration::from_secs(10);

const TINY_PROBLEM: &str = "\nproblem tiny {\n horizon 1\n mesh 1\n state x: real\n dynamics { der(x) == 0 }\n find feasible\n}\n";

/// What mutations start from: the examples, the standard library's models and every
/// ```brace block of the docs (item blocks inside a tiny problem's file).
static CORPUS: LazyLock<Vec<String>> = LazyLock::new(|| {
    let mut corpus: Vec<String> = EXAMPLES.iter().map(|s| s.to_string()).collect();
    corpus.push(include_str!("../../std-lib/models/anymal_kinova/base_shift.brace").to_string());
    let docs = [
        include_str!("../../docs/language.md"),
        include_str!("../../docs/robust.md"),
        include_str!("../../README.md"),
    ];
    for doc in docs {
        for (info, _, code) in brace_tests::fenced_blocks(doc) {
            match info.as_str() {
                "brace" | "brace,bad" => corpus.push(code),
                "brace,items" => corpus.push(format!("{code}{TINY_PROBLEM}")),
                _ => {}
            }
        }
    }
    corpus
});

const EXAMPLES: &[&str] = &[
    include_str!("../../examples/cart_pole.brace"),
    include_str!("../../examples/brachistochrone.brace"),
    include_str!("../../examples/goddard.brace"),
    include_str!("../../examples/pendulum.brace"),
    include_str!("../../examples/two_link_arm.brace"),
    include_str!("../inputs/ok/imports_and_loops.brace"),
];

/// Tokens spliced into sources: keywords, operators, brackets, odd numbers.
const TOKENS: &[&str] = &[
    "der(",
    ")",
    "(",
    "[",
    "]",
    "{",
    "}",
    ";",
    ",",
    "\n",
    "==",
    "<=",
    ">=",
    "..",
    "'",
    ".*",
    "./",
    "^",
    "-",
    "+",
    "*",
    "/",
    "state",
    "control",
    "var",
    "at end:",
    "at start:",
    "always:",
    "for i in 0..3 {",
    "robust",
    "with",
    "ball(",
    "sum(",
    "integral(",
    "final(",
    "linspace(",
    "inf",
    "-inf",
    "1e308",
    "1e999",
    "0",
    "-0",
    "0.5",
    "\"",
    "#",
    "fn",
    "let",
    "problem q {",
    "import \"x.brace\"",
    "import std.rotations",
    "mesh",
    "horizon",
    "free",
    "vec[",
    "mat[",
    "real",
    "x",
    "u",
    "t",
    "zeros(",
    "eye(",
    "sqrt(-1)",
    "1/0",
    "\u{0}",
    "\u{feff}",
    "é",
];

fn fuzz_cases() -> u32 {
    std::env::var("BRACE_FUZZ_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(300)
}

fn options() -> Options {
    Options {
        base_dir: Some(Path::new(env!("CARGO_MANIFEST_DIR")).join("inputs/ok")),
        ..Options::default()
    }
}

/// Compiles and renders: rendering must not panic either; every diagnostic has a span in
/// its source; no input takes longer than [`MAX_PER_INPUT`].
fn survive(src: &str) {
    let started = Instant::now();
    match compile_with(src, &options()) {
        Ok(c) => {
            let _ = c.summary().map(|s| s.to_string());
            let _ = c.render_warnings(false);
            spans_point_into_sources(&c.sources, &c.warnings);
        }
        Err(e) => {
            let _ = e.to_string();
            if let Some(report) = e.report() {
                spans_point_into_sources(&report.sources, &report.diagnostics);
            }
        }
    }
    let took = started.elapsed();
    assert!(took < MAX_PER_INPUT, "took {took:?} on:\n{src}");
}

fn spans_point_into_sources(sources: &SourceMap, diagnostics: &[Diagnostic]) {
    for d in diagnostics {
        let spans = std::iter::once(d.span).chain(d.labels.iter().map(|l| l.span));
        for span in spans {
            let file = sources
                .get(span.file)
                .unwrap_or_else(|| panic!("`{}` points into no file", d.message));
            assert!(
                span.start <= span.end && span.end as usize <= file.text.len(),
                "`{}`: span {:?} outside {} bytes",
                d.message,
                span.range(),
                file.text.len()
            );
        }
        let line = one_line(sources, d);
        assert!(
            line.split(':')
                .nth(1)
                .is_some_and(|l| l.parse::<usize>().is_ok()),
            "{line}"
        );
    }
}

/// Words that keep the syntax valid but change meaning: names, numbers, sizes.
const WORDS: &[&str] = &[
    "x",
    "u",
    "p",
    "v",
    "q",
    "dq",
    "tau",
    "theta",
    "omega",
    "T",
    "h",
    "m",
    "pose",
    "speed",
    "turn",
    "t",
    "pi",
    "inf",
    "g",
    "l",
    "0",
    "1",
    "2",
    "3",
    "4",
    "-1",
    "0.5",
    "1e9",
    "1e-9",
    "100000",
    "sin",
    "cos",
    "sum",
    "integral",
    "final",
    "der",
    "dot",
    "norm",
    "real",
    "vec",
    "mat",
    "euler",
    "trapezoidal",
    "hermite_simpson",
    "backward_euler",
];

#[derive(Debug, Clone)]
enum Edit {
    /// Replace the word (name or number) around a position.
    Word(usize, usize),
    Delete(usize, usize),
    Insert(usize, usize),
    Duplicate(usize, usize),
    Swap(usize, usize),
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        (any::<usize>(), 0..WORDS.len()).prop_map(|(a, w)| Edit::Word(a, w)),
        (any::<usize>(), 0..WORDS.len()).prop_map(|(a, w)| Edit::Word(a, w)),
        (any::<usize>(), 0usize..40).prop_map(|(a, n)| Edit::Delete(a, n)),
        (any::<usize>(), 0..TOKENS.len()).prop_map(|(a, t)| Edit::Insert(a, t)),
        (any::<usize>(), 0usize..60).prop_map(|(a, n)| Edit::Duplicate(a, n)),
        (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Edit::Swap(a, b)),
    ]
}

/// Applies an edit at char boundaries.
fn apply(src: &mut String, e: &Edit) {
    let boundary = |s: &str, i: usize| {
        let mut i = if s.is_empty() { 0 } else { i % (s.len() + 1) };
        while !s.is_char_boundary(i) {
            i -= 1;
        }
        i
    };
    match *e {
        Edit::Word(a, w) => {
            let word = |c: char| c.is_ascii_alphanumeric() || c == '_' || c == '.';
            let a = boundary(src, a);
            let start = src[..a]
                .char_indices()
                .rev()
                .find(|&(_, c)| !word(c))
                .map_or(0, |(i, c)| i + c.len_utf8());
            let end = src[a..]
                .find(|c: char| !word(c))
                .map_or(src.len(), |i| a + i);
            src.replace_range(start..end, WORDS[w]);
        }
        Edit::Delete(a, n) => {
            let a = boundary(src, a);
            let b = boundary(src, (a + n).min(src.len()));
            src.replace_range(a..b.max(a), "");
        }
        Edit::Insert(a, t) => {
            let a = boundary(src, a);
            src.insert_str(a, TOKENS[t]);
        }
        Edit::Duplicate(a, n) => {
            let a = boundary(src, a);
            let b = boundary(src, (a + n).min(src.len())).max(a);
            let piece = src[a..b].to_string();
            src.insert_str(b, &piece);
        }
        Edit::Swap(a, b) => {
            let (a, b) = (boundary(src, a), boundary(src, b));
            let (a, b) = (a.min(b), a.max(b));
            let piece = src[a..b].to_string();
            src.replace_range(a..b, "");
            src.push_str(&piece);
        }
    }
}

proptest! {
    // BRACE_FUZZ_CASES=100000 fuzzes longer locally; CI runs the default 300.
    #![proptest_config(ProptestConfig { cases: fuzz_cases(), ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
        survive(&String::from_utf8_lossy(&bytes));
    }

    #[test]
    fn random_files_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..300), case in any::<u32>()) {
        let path = std::env::temp_dir().join(format!("brace-fuzz-{}-{case}.brace", std::process::id()));
        std::fs::write(&path, &bytes).unwrap();
        match brace_dsl::load_file(&path) {
            Ok(c) => { let _ = c.render_warnings(false); }
            Err(e) => { let _ = e.to_string(); }
        }
        let _ = std::fs::remove_file(&path);
    }

    /// Any span over any text renders (spans are snapped to character boundaries).
    #[test]
    fn any_span_renders(text in "\\PC{0,60}(\r?\n\\PC{0,20}){0,3}", a in 0usize..200, b in 0usize..200) {
        use brace_dsl::diagnostics::{Diagnostic, Report, SourceMap, Span};
        let mut sources = SourceMap::new();
        let file = sources.add("x.brace", None, text);
        let d = Diagnostic::error(Span::new(file, a.min(b), a.max(b)), "m").with_label("l");
        let report = Report { sources, diagnostics: vec![d] };
        prop_assert!(report.render(false).contains("x.brace"));
    }

    #[test]
    fn random_token_soup_never_panics(tokens in proptest::collection::vec(0..TOKENS.len(), 0..80)) {
        let src: String = tokens.iter().map(|&t| TOKENS[t]).collect::<Vec<_>>().join(" ");
        survive(&src);
    }

    #[test]
    fn mutated_examples_never_panic(which in 0..CORPUS.len(), edits in proptest::collection::vec(edit(), 1..6)) {
        let mut src = CORPUS[which].clone();
        for e in &edits {
            apply(&mut src, e);
        }
        survive(&src);
    }
}

/// The corpus itself: every unmutated file passes the same checks, and the docs' blocks
/// were found.
#[test]
fn the_mutation_corpus_holds_the_docs_blocks() {
    assert!(CORPUS.len() > EXAMPLES.len() + 15, "{} files", CORPUS.len());
    for src in CORPUS.iter() {
        survive(src);
    }
}

/// 100,000 levels of every kind of nesting, and long flat chains: an error, not a crash.
#[test]
fn deep_nesting_is_an_error_not_a_crash() {
    let n = 100_000;
    let cases = [
        format!("const a = {}1{}", "(".repeat(n), ")".repeat(n)),
        format!("const a = {}1{}", "[".repeat(n), "]".repeat(n)),
        format!("problem p {}", "{".repeat(n)),
        format!("const a = {}1", "-".repeat(n)),
        format!("const a = 1{}", " + 1".repeat(n)),
        format!("const a = 2{}", "^2".repeat(n)),
        format!("const a = x{}", "'".repeat(n)),
        format!("const a = x{}", "[0]".repeat(n)),
        format!("problem p {{ {} }}", "for i in 0..2 { ".repeat(n)),
        "(".repeat(n),
    ];
    for src in &cases {
        let err = compile_with(src, &options()).expect_err("deep input must be rejected");
        assert!(err.report().is_some_and(|r| r.has_errors()));
    }
}

/// Just under the limits, nesting is fine (so the limits are not absurdly low).
#[test]
fn moderate_nesting_compiles() {
    let src = format!(
        "const a = {}1{}\nproblem p {{\n horizon 1\n mesh 2\n state x: real\n dynamics {{ der(x) == a * x }}\n find feasible\n}}",
        "(".repeat(60),
        ")".repeat(60)
    );
    let c = compile_with(&src, &options()).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(c.model.intervals, 2);
}

#[test]
fn empty_and_whitespace_files_are_errors() {
    for src in ["", "\n\n", "   # only a comment\n", "\u{feff}"] {
        let err = compile_with(src, &options()).expect_err("no problem declared");
        assert!(err.report().is_some_and(|r| r.has_errors()), "{err}");
    }
}

/// Right at the limits (250-long chains, 99-deep brackets) every pass — parse, check,
/// folding through a function body — completes.
#[test]
fn inputs_at_the_limits_check() {
    let chain = format!("a{}", " + a".repeat(250));
    let brackets = format!("{}a{}", "(1 + ".repeat(99), ")".repeat(99));
    let src = format!(
        "fn f(a: real) -> real {{ {chain} }}\nfn g(a: real) -> real {{ {brackets} }}\nconst c = f(1) + g(1)\n\
         problem p {{\n horizon 1\n mesh 2\n state x: real\n dynamics {{ der(x) == c * x + f(x) }}\n find feasible\n}}"
    );
    let compiled = compile_with(&src, &options()).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(compiled.model.intervals, 2);
}
