//! Name resolution, shape inference and checking of a parsed model.
//!
//! [`check`] loads a file with its imports, resolves every name in its scope, infers and
//! checks shapes, folds constants, unrolls `for` loops and returns the checked
//! [`ir::Model`] — or every error of the program at once. Warnings (unused declarations)
//! come back with the model.

mod blocks;
mod calls;
pub mod cases;
mod constraints;
mod eval;
mod expr;
mod functions;
mod globals;
pub mod ir;
pub mod modules;
mod names;
pub mod ops;
mod problem;
pub mod robots;
mod robust;
mod scope;
pub mod sets;
pub mod suggest;
pub mod summary;
mod unused;

use std::collections::{HashMap, HashSet};
use std::path::PathBuf;
use std::rc::Rc;

use crate::diagnostics::{Diagnostic, FileId, SourceMap, Span};
use crate::robot::BaseKind;
use crate::syntax::{self, ast};
use ir::*;
use modules::Module;
use scope::{Local, Place, Sym};
pub(crate) use suggest::{closest, did_you_mean};

pub use expr::{builtin_names, children, is_builtin_name};
pub use ir::function_names;

/// `--set NAME=VALUE`: a new value for a `param`, as source text.
#[derive(Debug, Clone, PartialEq)]
pub struct Override {
    pub name: String,
    pub value: String,
}

impl std::str::FromStr for Override {
    type Err = String;
    fn from_str(s: &str) -> Result<Override, String> {
        match s.split_once('=') {
            Some((name, value)) if !name.trim().is_empty() && !value.trim().is_empty() => {
                Ok(Override {
                    name: name.trim().to_string(),
                    value: value.trim().to_string(),
                })
            }
            _ => Err(format!("`{s}` is not of the form NAME=VALUE")),
        }
    }
}

/// The result of checking: the model if there were no errors, and every diagnostic
/// (errors and warnings) in source order.
pub struct Checked {
    pub model: Option<Model>,
    pub diagnostics: Vec<Diagnostic>,
}

/// Loads the main file `file` (already in `sources`) with its imports and checks it.
/// `dir` is where relative imports and robot files of the main file resolve.
pub fn check(
    sources: &mut SourceMap,
    file: FileId,
    dir: Option<PathBuf>,
    overrides: &[Override],
) -> Checked {
    let mut loader = modules::Loader::new(sources);
    let main = loader.load_main(file, dir);
    let modules_list = std::mem::take(&mut loader.modules);
    let mut diagnostics = std::mem::take(&mut loader.diagnostics);
    let Some(main) = main else {
        return Checked {
            model: None,
            diagnostics,
        };
    };
    if diagnostics.iter().any(Diagnostic::is_error) {
        return Checked {
            model: None,
            diagnostics,
        };
    }
    // Each `--set` is a pseudo-file `--set NAME=VALUE`: the value is parsed in place
    // (blanks stand for the prefix, so spans index the line) and errors about the name
    // point at the name.
    let mut override_exprs = Vec::new();
    for (i, o) in overrides.iter().enumerate() {
        let prefix = format!("--set {}=", o.name);
        let line = format!("{prefix}{}", o.value);
        // Diagnostics tell files apart by name.
        let name = match overrides[..i].iter().any(|p| p.name == o.name) {
            true => format!("--set {} ({})", o.name, i + 1),
            false => format!("--set {}", o.name),
        };
        let id = sources.add(name, None, line);
        let padded = format!("{}{}", " ".repeat(prefix.len()), o.value);
        match syntax::parse_expr(id, &padded) {
            Ok(e) => override_exprs.push((o.name.clone(), e, Span::new(id, 6, prefix.len() - 1))),
            Err(d) => diagnostics.push(*d),
        }
    }
    // Choice params are decided first: the `if` blocks keep their chosen branches.
    let mut choices = cases::Choices::collect(&modules_list, &mut diagnostics);
    override_exprs.retain(|(name, e, _)| match choices.set(name, e) {
        Ok(()) => choices.param(name).is_none(),
        Err(d) => {
            diagnostics.push(*d);
            false
        }
    });
    let expanded = blocks::expand(&modules_list, &mut diagnostics);
    let resolved = choices.resolve(&expanded, &mut diagnostics);
    let mut checker = Checker::new(&resolved, main);
    checker.diags = diagnostics;
    checker.overrides = override_exprs;
    checker.choices = choices;
    let model = checker.run();
    let mut diagnostics = dedup(checker.diags);
    let has_errors = diagnostics.iter().any(Diagnostic::is_error);
    diagnostics.sort_by_key(|d| (d.span.file, d.span.start, !d.is_error()));
    Checked {
        model: if has_errors { None } else { model },
        diagnostics,
    }
}

/// An unrolled loop reports the same mistake once per iteration: keep one.
fn dedup(diags: Vec<Diagnostic>) -> Vec<Diagnostic> {
    let mut seen = HashSet::new();
    diags
        .into_iter()
        .filter(|d| seen.insert((d.span, d.message.clone())))
        .collect()
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum GlobalKind {
    Const,
    Param,
    Fn,
    Robot,
}

#[derive(Debug, Clone)]
enum Resolution {
    Pending,
    InProgress,
    Done(Sym),
    Failed,
}

struct Global<'a> {
    kind: GlobalKind,
    module: usize,
    name: &'a ast::Ident,
    /// The definition itself (kept so that resolving does not search the module's items).
    item: &'a ast::Item,
    index: usize,
    resolution: Resolution,
}

struct FnSlot<'a> {
    decl: &'a ast::FnDecl,
    module: usize,
    sig: Option<(Vec<Shape>, Shape)>,
    body: Option<Rc<Function>>,
    body_state: u8,
    /// What the body depends on besides its parameters (ROBOT if it calls robot code).
    body_uses: Uses,
    calls: Vec<(usize, Span)>,
    /// Whether the function has `robot`, `frame` or `frames` parameters: it is checked
    /// once per call's binding of them, as an instance, never on its own.
    generic: bool,
    /// An instance of a generic function: that function's slot and its parameters'
    /// bindings.
    instance: Option<(usize, Vec<scope::Binding>)>,
}

/// Body states of a function: not checked, being checked, checked, failed.
const BODY_PENDING: u8 = 0;
const BODY_IN_PROGRESS: u8 = 1;
const BODY_DONE: u8 = 2;
const BODY_FAILED: u8 = 3;

/// Global definitions may depend on later ones this deep.
const MAX_RESOLVE_DEPTH: usize = 100;

/// The most entries (rows x cols) of one value, declaration or expression: `vec[n]`,
/// `mat[r, c]`, `zeros(n)`, an outer product, a ball's identity embedding.
pub(super) const MAX_ENTRIES: usize = 1_000_000;

/// The most constant entries checking may compute in all: every folded value (at least
/// 8 for each, eval.rs `FOLD_STEP`), every copy of a constant where it is named, every
/// bound and guess of a declaration (and each multiply-add of a folded matrix product).
/// So that no program makes the checker run for minutes (a loop over a big table,
/// functions calling functions twice over): about a second at most.
pub(super) const MAX_FOLDED: usize = 100_000_000;

pub(crate) struct Checker<'a> {
    modules: &'a [Module],
    main: usize,
    pub(crate) diags: Vec<Diagnostic>,
    /// `--set`: the name, the value and the span of the name.
    overrides: Vec<(String, ast::Expr, Span)>,
    /// The choice params and their values in this case.
    choices: cases::Choices,
    globals: Vec<Global<'a>>,
    global_names: HashMap<&'a str, usize>,
    fns: Vec<FnSlot<'a>>,
    /// The instances of generic functions by the function and its bindings' keys.
    instances: HashMap<(usize, Vec<String>), usize>,
    robots: Vec<Robot>,
    params_out: Vec<(String, Value)>,
    used: HashSet<Span>,
    resolve_depth: usize,
    eval_depth: usize,
    /// Constant entries computed so far; past [`MAX_FOLDED`] the limit has been
    /// reported and every further fold fails quietly.
    folded: usize,
    /// The function whose body is being checked (for the call graph).
    current_fn: Option<usize>,
    fn_lets: Vec<Expr>,
    locals: Vec<Local>,
    // The problem being checked.
    in_problem: bool,
    problem_names: HashMap<String, (Sym, Span)>,
    states: Vec<Decl>,
    controls: Vec<Decl>,
    node_controls: Vec<Decl>,
    vars: Vec<Decl>,
    lets: Vec<LetDef>,
    decl_spans: Vec<(Sym, Span)>,
    /// Set when a lookup failed because the definition had an error already reported.
    silenced_unknown: bool,
    /// Name spans of declarations whose own checks failed; their uses stay silent.
    bad_decls: HashSet<Span>,
    /// Globals used from the main file (an import is used if one of its names is).
    used_from_main: HashSet<Span>,
    /// The free final time and its initial guess (once checked), which it stands for in
    /// other guesses.
    horizon_guess: Option<(VarId, Option<f64>)>,
}

impl<'a> Checker<'a> {
    fn new(modules: &'a [Module], main: usize) -> Checker<'a> {
        Checker {
            modules,
            main,
            diags: Vec::new(),
            overrides: Vec::new(),
            choices: cases::Choices::default(),
            globals: Vec::new(),
            global_names: HashMap::new(),
            fns: Vec::new(),
            instances: HashMap::new(),
            robots: Vec::new(),
            params_out: Vec::new(),
            used: HashSet::new(),
            resolve_depth: 0,
            eval_depth: 0,
            folded: 0,
            current_fn: None,
            fn_lets: Vec::new(),
            locals: Vec::new(),
            in_problem: false,
            problem_names: HashMap::new(),
            states: Vec::new(),
            controls: Vec::new(),
            node_controls: Vec::new(),
            vars: Vec::new(),
            lets: Vec::new(),
            decl_spans: Vec::new(),
            silenced_unknown: false,
            bad_decls: HashSet::new(),
            used_from_main: HashSet::new(),
            horizon_guess: None,
        }
    }

    pub(crate) fn error(&mut self, d: Diagnostic) {
        self.diags.push(d);
    }

    /// Whether a value of `shape` may exist (at most [`MAX_ENTRIES`] entries); an error
    /// at `span`, the expression or type that makes it, if not.
    pub(super) fn fits(&mut self, shape: Shape, span: Span) -> bool {
        let Some(n) = shape.rows.checked_mul(shape.cols) else {
            self.too_many_entries(shape, None, span);
            return false;
        };
        if n <= MAX_ENTRIES {
            return true;
        }
        self.too_many_entries(shape, Some(n), span);
        false
    }

    fn too_many_entries(&mut self, shape: Shape, n: Option<usize>, span: Span) {
        let n = n.map_or_else(|| "more than 2^64".to_string(), expr::thousands);
        self.error(
            Diagnostic::error(
                span,
                format!(
                    "{shape} has {n} entries, over the limit of {} entries of a value (docs/language.md, \"Limits\")",
                    expr::thousands(MAX_ENTRIES)
                ),
            )
            .with_label("too many entries"),
        );
    }

    /// Whether the folding limit has been passed (and reported).
    pub(super) fn folding_over(&self) -> bool {
        self.folded > MAX_FOLDED
    }

    /// Counts `n` constant entries about to be computed at `span`; false, with one error
    /// for the whole program, once the total passes [`MAX_FOLDED`].
    pub(super) fn charge(&mut self, n: usize, span: Span) -> bool {
        if self.folding_over() {
            return false;
        }
        self.folded = self.folded.saturating_add(n);
        if self.folded <= MAX_FOLDED {
            return true;
        }
        self.error(
            Diagnostic::error(
                span,
                format!(
                    "checking this program computes more than {} constant entries, the limit (docs/language.md, \"Limits\")",
                    expr::thousands(MAX_FOLDED)
                ),
            )
            .with_label("the limit is reached here")
            .with_help("big constants copied in long loops, or functions that call functions more than once, fold exponentially many values"),
        );
        false
    }

    fn run(&mut self) -> Option<Model> {
        self.register_globals();
        self.check_overrides();
        for g in 0..self.globals.len() {
            self.resolve(g);
        }
        for f in 0..self.fns.len() {
            self.fn_body(f);
        }
        self.report_recursion();
        let problems: Vec<&'a ast::Problem> = self
            .modules
            .iter()
            .enumerate()
            .flat_map(|(m, module)| module.ast.items.iter().map(move |i| (m, i)))
            .filter_map(|(m, i)| match i {
                ast::Item::Problem(p) => Some((m, p)),
                _ => None,
            })
            .filter_map(|(m, p)| {
                if m == self.main {
                    Some(p)
                } else {
                    self.diags.push(
                        Diagnostic::error(p.name.span, "an imported file may not declare a problem")
                            .with_label("problem in an imported file")
                            .with_help("keep shared constants and functions in the imported file; the problem in the main file"),
                    );
                    None
                }
            })
            .collect();
        let model = match problems.as_slice() {
            [] => {
                let file = self.modules[self.main].file;
                let span = self.modules[self.main].ast.span;
                self.error(
                    Diagnostic::error(
                        Span::new(file, span.start as usize, span.start as usize),
                        "this file declares no problem",
                    )
                    .with_label("expected `problem NAME { ... }`")
                    .with_help(
                        "a problem file needs one `problem NAME { horizon ...; mesh ...; ... }`",
                    ),
                );
                None
            }
            [p] => self.problem(p),
            [first, rest @ ..] => {
                for p in rest {
                    self.error(
                        Diagnostic::error(p.name.span, "a file may declare only one problem")
                            .with_label("second problem")
                            .with_secondary(first.name.span, "first problem here"),
                    );
                }
                self.problem(first)
            }
        };
        self.warn_unused();
        model
    }
}
