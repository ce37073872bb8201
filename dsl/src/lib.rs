//! brace-dsl: the brace modelling language and its compiler.
//!
//! Data flow: text -> [`syntax`] (pest grammar, AST with spans) -> [`check`] (names,
//! shapes, diagnostics) -> OCP IR -> [`graph`] (expression DAG) -> [`ad`] (sparse
//! derivatives) -> [`eval`] (compiled tapes) -> an NLP for brace-solvers (transcription adds that dependency).
//! [`robot`] holds rigid-body algorithms written once over any [`scalar::Scalar`].
//!
//! Compiling a problem from Rust:
//! ```
//! let src = "problem hop {\n  horizon 1\n  mesh 10\n  state x: real\n  control u: real in [-1, 1]\n  \
//!            dynamics { der(x) == u }\n  at start: x == 0\n  minimize final(-x)\n}";
//! let compiled = brace_dsl::compile(src).expect("a valid problem");
//! assert_eq!(compiled.model.intervals, 10);
//! assert_eq!(compiled.summary().unwrap().decision_variables, 11 + 10);
//! ```

pub mod scalar;

pub mod ad;
pub mod audit;
pub mod check;
pub mod cli;
pub mod diagnostics;
pub mod eval;
pub mod graph;
pub mod limits;
pub mod replay;
pub mod robot;
pub mod roles;
pub mod sim;
pub mod solution_file;
pub mod std_lib;
pub mod suf;
pub mod syntax;
pub mod transcribe;

use std::fmt;
use std::path::{Path, PathBuf};

pub use check::Override;
pub use check::ir::Model;
pub use check::summary::Summary;
use diagnostics::{Diagnostic, Report, SourceMap, Span};

/// A checked problem with its warnings and the sources they point into.
#[derive(Debug, Clone)]
pub struct Compiled {
    pub model: Model,
    pub warnings: Vec<Diagnostic>,
    pub sources: SourceMap,
}

impl Compiled {
    /// Sizes of the model and of its transcription; robust blocks counted by their
    /// counterpart (derived here, which can fail like the transcription).
    pub fn summary(&self) -> Result<Summary, Box<diagnostics::Diagnostic>> {
        let mut s = check::summary::summarize(&self.model);
        if !self.model.robust.is_empty() {
            let reports =
                transcribe::robust::describe(&self.model, &transcribe::Options::default())?;
            let n = self.model.intervals;
            let rows: usize = reports.iter().map(|r| r.rows_per_interval).sum();
            let aux: usize = reports.iter().map(|r| r.auxiliaries).sum();
            let fixed: usize = reports.iter().map(|r| r.fixed_entries).sum();
            s.set_robust(rows * n, aux * n, fixed * n);
        }
        Ok(s)
    }

    /// The warnings rendered with source lines and carets.
    pub fn render_warnings(&self, color: bool) -> String {
        diagnostics::render_all(&self.sources, &self.warnings, color)
    }
}

/// How to compile a source: its display name, where its relative paths resolve, and
/// `--set` overrides of its params.
#[derive(Debug, Clone, Default)]
pub struct Options {
    /// The name shown in diagnostics (default `<input>`).
    pub name: Option<String>,
    /// The directory that relative imports and robot paths resolve against (default: the
    /// working directory).
    pub base_dir: Option<PathBuf>,
    pub overrides: Vec<Override>,
}

impl Options {
    /// Adds a `NAME=VALUE` override; the value is brace syntax (`2.5`, `[0, 1]`).
    pub fn set(mut self, name: &str, value: &str) -> Options {
        self.overrides.push(Override {
            name: name.to_string(),
            value: value.to_string(),
        });
        self
    }
}

/// Why a compilation failed.
#[derive(Debug, Clone)]
pub enum Error {
    /// The file could not be read.
    Io { path: PathBuf, message: String },
    /// The program has errors; the report holds every one of them (and the warnings).
    Invalid(Report),
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::Io { path, message } => write!(f, "cannot read `{}`: {message}", path.display()),
            Error::Invalid(report) => write!(f, "{report}"),
        }
    }
}

impl std::error::Error for Error {}

impl Error {
    /// The diagnostics report, if the failure was in the program.
    pub fn report(&self) -> Option<&Report> {
        match self {
            Error::Invalid(r) => Some(r),
            Error::Io { .. } => None,
        }
    }
}

/// Compiles a problem given as text; relative paths resolve against the working directory.
pub fn compile(source: &str) -> Result<Compiled, Error> {
    compile_with(source, &Options::default())
}

/// Compiles a problem given as text with options.
pub fn compile_with(source: &str, options: &Options) -> Result<Compiled, Error> {
    let mut sources = SourceMap::new();
    let name = options
        .name
        .clone()
        .unwrap_or_else(|| "<input>".to_string());
    if source.len() as u64 > limits::Input::Source.max_bytes() {
        let file = sources.add(name, None, String::new());
        let d = Diagnostic::error(
            Span::new(file, 0, 0),
            format!(
                "this source is {}, over the limit of {} for problem files",
                limits::human_bytes(source.len() as u64),
                limits::human_bytes(limits::Input::Source.max_bytes())
            ),
        );
        return Err(Error::Invalid(Report {
            sources,
            diagnostics: vec![d],
        }));
    }
    let file = sources.add(name, None, source.to_string());
    finish(sources, file, options.base_dir.clone(), &options.overrides)
}

/// Reads and compiles a problem file; imports and robot paths resolve against its directory.
pub fn load_file(path: &Path) -> Result<Compiled, Error> {
    load_file_with(path, &Options::default())
}

/// Reads and compiles a problem file with options (`base_dir` is ignored: the file's own
/// directory is used).
pub fn load_file_with(path: &Path, options: &Options) -> Result<Compiled, Error> {
    let bytes = limits::read(path, limits::Input::Source).map_err(|message| Error::Io {
        path: path.to_path_buf(),
        message,
    })?;
    let name = options
        .name
        .clone()
        .unwrap_or_else(|| check::modules::display_name(path));
    let dir = path
        .parent()
        .map(|p| {
            if p.as_os_str().is_empty() {
                Path::new(".")
            } else {
                p
            }
        })
        .map(Path::to_path_buf);
    let mut sources = SourceMap::new();
    match String::from_utf8(bytes) {
        Ok(text) => {
            let file = sources.add(name, Some(path.to_path_buf()), text);
            finish(sources, file, dir, &options.overrides)
        }
        Err(e) => {
            let at = e.utf8_error().valid_up_to();
            let text = String::from_utf8_lossy(e.as_bytes()).into_owned();
            let file = sources.add(name, Some(path.to_path_buf()), text);
            let d = Diagnostic::error(Span::new(file, at, at + 1), "this file is not UTF-8 text")
                .with_label(format!("invalid byte at offset {at}"))
                .with_note("brace problem files are UTF-8 text");
            Err(Error::Invalid(Report {
                sources,
                diagnostics: vec![d],
            }))
        }
    }
}

/// Stack for the compiler's recursive passes. They are bounded (brackets nest at most
/// [`syntax::MAX_NESTING`] deep, expressions [`syntax::MAX_EXPR_DEPTH`]), but unoptimised
/// builds use large frames (input at the limits needs about 4 MB unoptimised), so
/// compilation runs on its own thread with room to spare whatever the caller's stack.
/// Only the pages used are ever committed.
const COMPILER_STACK: usize = 64 << 20;

fn finish(
    sources: SourceMap,
    file: diagnostics::FileId,
    dir: Option<PathBuf>,
    overrides: &[Override],
) -> Result<Compiled, Error> {
    let run = move |mut sources: SourceMap, dir: Option<PathBuf>| {
        let checked = check::check(&mut sources, file, dir, overrides);
        (sources, checked.model, checked.diagnostics)
    };
    let spare = (sources.clone(), dir.clone());
    let outcome = std::thread::scope(|scope| {
        let worker = std::thread::Builder::new()
            .name("brace-compiler".into())
            .stack_size(COMPILER_STACK)
            .spawn_scoped(scope, move || run(sources, dir));
        match worker {
            Ok(handle) => handle
                .join()
                .unwrap_or_else(|panic| std::panic::resume_unwind(panic)),
            // No thread available: compile on the caller's stack.
            Err(_) => run(spare.0, spare.1),
        }
    });
    let (sources, model, diagnostics) = outcome;
    match model {
        Some(model) => Ok(Compiled {
            model,
            warnings: diagnostics,
            sources,
        }),
        None => Err(Error::Invalid(Report {
            sources,
            diagnostics,
        })),
    }
}
