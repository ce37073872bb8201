//! Rendering of errors and warnings with source spans.
//!
//! Every phase reports [`Diagnostic`]s that point into a [`SourceMap`] by [`Span`]; they are
//! rendered by ariadne as `file:line:col`, the source line, a caret under the span, and
//! the notes and hints.

use std::fmt;
use std::ops::Range;
use std::path::PathBuf;

/// Index of a source file in a [`SourceMap`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Default)]
pub struct FileId(pub u32);

/// A byte range in one source file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Span {
    pub file: FileId,
    pub start: u32,
    pub end: u32,
}

impl Span {
    pub fn new(file: FileId, start: usize, end: usize) -> Span {
        let clamp = |x: usize| u32::try_from(x).unwrap_or(u32::MAX);
        Span {
            file,
            start: clamp(start),
            end: clamp(end.max(start)),
        }
    }

    /// The smallest span covering both (same file assumed; else `self`).
    pub fn to(self, other: Span) -> Span {
        if self.file != other.file {
            return self;
        }
        Span {
            file: self.file,
            start: self.start.min(other.start),
            end: self.end.max(other.end),
        }
    }

    pub fn range(self) -> Range<usize> {
        self.start as usize..self.end as usize
    }
}

/// One loaded source file.
#[derive(Debug, Clone)]
pub struct SourceFile {
    /// The name shown in diagnostics (a path as the user gave it, or `std/NAME.brace`).
    pub name: String,
    /// Where it was read from, if it came from disk (imports resolve relative to it).
    pub path: Option<PathBuf>,
    pub text: String,
}

/// All source files of one compilation, indexed by [`FileId`].
#[derive(Debug, Clone, Default)]
pub struct SourceMap {
    files: Vec<SourceFile>,
}

impl SourceMap {
    pub fn new() -> SourceMap {
        SourceMap::default()
    }

    pub fn add(&mut self, name: impl Into<String>, path: Option<PathBuf>, text: String) -> FileId {
        let id = FileId(self.files.len() as u32);
        self.files.push(SourceFile {
            name: name.into(),
            path,
            text,
        });
        id
    }

    pub fn get(&self, id: FileId) -> Option<&SourceFile> {
        self.files.get(id.0 as usize)
    }

    pub fn files(&self) -> impl Iterator<Item = (FileId, &SourceFile)> {
        self.files
            .iter()
            .enumerate()
            .map(|(i, f)| (FileId(i as u32), f))
    }

    /// 1-based line and column (in characters) of a byte offset.
    pub fn line_col(&self, span: Span) -> (usize, usize) {
        let Some(file) = self.get(span.file) else {
            return (1, 1);
        };
        let offset = (span.start as usize).min(file.text.len());
        let before = &file.text[..floor_char_boundary(&file.text, offset)];
        let line = before.matches('\n').count() + 1;
        let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
        (line, col)
    }

    /// `file:line:col` of a span.
    pub fn place(&self, span: Span) -> String {
        let (line, col) = self.line_col(span);
        let file = self.get(span.file).map_or("?", |f| f.name.as_str());
        format!("{file}:{line}:{col}")
    }

    /// The source text of a span on one line, shortened to 60 characters.
    pub fn excerpt(&self, span: Span) -> String {
        let text = self
            .get(span.file)
            .and_then(|f| f.text.get(span.range()))
            .unwrap_or("");
        let one_line = text.split_whitespace().collect::<Vec<_>>().join(" ");
        if one_line.chars().count() > 60 {
            format!("{}...", one_line.chars().take(57).collect::<String>())
        } else {
            one_line
        }
    }
}

fn floor_char_boundary(text: &str, mut offset: usize) -> usize {
    while offset > 0 && !text.is_char_boundary(offset) {
        offset -= 1;
    }
    offset
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Severity {
    Error,
    Warning,
}

/// A secondary location with its own message.
#[derive(Debug, Clone, PartialEq)]
pub struct Label {
    pub span: Span,
    pub message: String,
}

/// One error or warning: a message, the primary span with a label, more labels, notes
/// and a hint.
#[derive(Debug, Clone, PartialEq)]
pub struct Diagnostic {
    pub severity: Severity,
    pub message: String,
    pub span: Span,
    /// Printed under the caret of the primary span.
    pub label: String,
    pub labels: Vec<Label>,
    pub notes: Vec<String>,
    pub help: Option<String>,
}

impl Diagnostic {
    pub fn error(span: Span, message: impl Into<String>) -> Diagnostic {
        Diagnostic {
            severity: Severity::Error,
            message: message.into(),
            span,
            label: String::new(),
            labels: Vec::new(),
            notes: Vec::new(),
            help: None,
        }
    }

    pub fn warning(span: Span, message: impl Into<String>) -> Diagnostic {
        Diagnostic {
            severity: Severity::Warning,
            ..Diagnostic::error(span, message)
        }
    }

    pub fn with_label(mut self, label: impl Into<String>) -> Diagnostic {
        self.label = label.into();
        self
    }

    pub fn with_secondary(mut self, span: Span, message: impl Into<String>) -> Diagnostic {
        self.labels.push(Label {
            span,
            message: message.into(),
        });
        self
    }

    pub fn with_note(mut self, note: impl Into<String>) -> Diagnostic {
        self.notes.push(note.into());
        self
    }

    pub fn with_help(mut self, help: impl Into<String>) -> Diagnostic {
        self.help = Some(help.into());
        self
    }

    pub fn is_error(&self) -> bool {
        self.severity == Severity::Error
    }
}

/// Diagnostics together with the sources they point into: what a failed compilation
/// returns, and what the CLI prints.
#[derive(Debug, Clone)]
pub struct Report {
    pub sources: SourceMap,
    pub diagnostics: Vec<Diagnostic>,
}

impl Report {
    pub fn has_errors(&self) -> bool {
        self.diagnostics.iter().any(Diagnostic::is_error)
    }

    pub fn error_count(&self) -> usize {
        self.diagnostics.iter().filter(|d| d.is_error()).count()
    }

    /// Renders every diagnostic; `color` selects ANSI colours (terminals) or plain text
    /// (files, snapshots).
    pub fn render(&self, color: bool) -> String {
        render_all(&self.sources, &self.diagnostics, color)
    }
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.render(false))
    }
}

impl std::error::Error for Report {}

/// At most this many diagnostics are rendered; the rest are counted in one closing line.
/// A file of thousands of repeated mistakes then renders in time linear in its size, and
/// the first errors (the ones worth reading) are not scrolled away.
pub const MAX_RENDERED: usize = 100;

/// Renders diagnostics with ariadne: `file:line:col`, the source line, a caret under the
/// span, the labels, notes and help. Errors come first in the budget of [`MAX_RENDERED`]:
/// warnings are shown only while it lasts; both keep their order.
pub fn render_all(sources: &SourceMap, diagnostics: &[Diagnostic], color: bool) -> String {
    let errors = diagnostics.iter().filter(|d| d.is_error()).count();
    let mut warning_budget = MAX_RENDERED.saturating_sub(errors);
    let mut error_budget = MAX_RENDERED;
    let shown: Vec<&Diagnostic> = diagnostics
        .iter()
        .filter(|d| {
            let budget = if d.is_error() {
                &mut error_budget
            } else {
                &mut warning_budget
            };
            let keep = *budget > 0;
            *budget = budget.saturating_sub(1);
            keep
        })
        .collect();
    // One cache for all: building it reads every line of every file it holds.
    let mut used: Vec<FileId> = shown
        .iter()
        .flat_map(|d| std::iter::once(d.span.file).chain(d.labels.iter().map(|l| l.span.file)))
        .collect();
    used.sort();
    used.dedup();
    let mut cache = ariadne::sources(
        used.iter()
            .filter_map(|&id| sources.get(id).map(|f| (f.name.clone(), f.text.as_str()))),
    );
    let mut out = String::new();
    for d in &shown {
        out.push_str(&render_one(sources, d, color, &mut cache));
    }
    let shown_errors = shown.iter().filter(|d| d.is_error()).count();
    let hidden_errors = errors - shown_errors;
    let hidden_warnings = (diagnostics.len() - errors) - (shown.len() - shown_errors);
    if hidden_errors + hidden_warnings > 0 {
        let count = |n: usize, what: &str| match n {
            0 => None,
            1 => Some(format!("1 more {what}")),
            n => Some(format!("{n} more {what}s")),
        };
        let parts: Vec<String> = [
            count(hidden_errors, "error"),
            count(hidden_warnings, "warning"),
        ]
        .into_iter()
        .flatten()
        .collect();
        out.push_str(&format!(
            "... and {} (only the first {MAX_RENDERED} are shown)\n",
            parts.join(" and ")
        ));
    }
    out
}

fn render_one(
    sources: &SourceMap,
    d: &Diagnostic,
    color: bool,
    cache: &mut impl ariadne::Cache<String>,
) -> String {
    use ariadne::{Config, IndexType, Label as ALabel, Report as AReport, ReportKind};
    let kind = match d.severity {
        Severity::Error => ReportKind::Error,
        Severity::Warning => ReportKind::Warning,
    };
    let name = |id: FileId| {
        sources
            .get(id)
            .map_or_else(|| "<unknown>".to_string(), |f| f.name.clone())
    };
    // Spans are snapped to character boundaries: ariadne slices lines at them.
    let clamp = |span: Span| {
        let text = sources.get(span.file).map_or("", |f| f.text.as_str());
        let start = floor_char_boundary(text, (span.start as usize).min(text.len()));
        let mut end = (span.end as usize).clamp(start, text.len());
        while !text.is_char_boundary(end) {
            end += 1;
        }
        (name(span.file), start..end)
    };
    let config = Config::default()
        .with_color(color)
        .with_index_type(IndexType::Byte);
    let mut builder = AReport::build(kind, clamp(d.span))
        .with_config(config)
        .with_message(&d.message);
    let mut primary = ALabel::new(clamp(d.span));
    if !d.label.is_empty() {
        primary = primary.with_message(&d.label);
    }
    builder = builder.with_label(primary.with_order(0));
    for (i, l) in d.labels.iter().enumerate() {
        builder = builder.with_label(
            ALabel::new(clamp(l.span))
                .with_message(&l.message)
                .with_order(i as i32 + 1),
        );
    }
    for n in &d.notes {
        builder = builder.with_note(n);
    }
    if let Some(h) = &d.help {
        builder = builder.with_help(h);
    }
    let mut buf = Vec::new();
    if builder.finish().write(cache, &mut buf).is_err() {
        // Rendering can only fail on a broken source map; fall back to one line.
        let (line, col) = sources.line_col(d.span);
        return format!("{}:{line}:{col}: {}\n", name(d.span.file), d.message);
    }
    String::from_utf8_lossy(&buf).into_owned()
}

/// A short one-line form, `file:line:col: error: message`, for logs and tests.
pub fn one_line(sources: &SourceMap, d: &Diagnostic) -> String {
    let (line, col) = sources.line_col(d.span);
    let name = sources.get(d.span.file).map_or("<unknown>", |f| &f.name);
    let sev = match d.severity {
        Severity::Error => "error",
        Severity::Warning => "warning",
    };
    format!("{name}:{line}:{col}: {sev}: {}", d.message)
}
