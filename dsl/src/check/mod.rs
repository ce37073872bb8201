//! Name resolution, shape inference and checking of a parsed model.
//!
//! [`check`] loads a file with its imports, resolves every name in its scope, infers and
//! checks shapes, folds constants, unrolls `for` loops and returns the checked
//! [`ir::Model`] — or every error of the program at once. Warnings (unused declarations)
//! come back with the model.

mod eval;
mod expr;
pub mod ir;
pub mod modules;
mod ops;
mod problem;
pub mod robots;
mod scope;
pub mod summary;

use std::collections::{HashMap, HashSet};
use std::path::PathBuf;
use std::rc::Rc;

use crate::diagnostics::{Diagnostic, FileId, SourceMap, Span};
use crate::robot::BaseKind;
use crate::syntax::{self, ast};
use ir::*;
use modules::Module;
use scope::{Local, Place, Sym};

pub use expr::BUILTIN_NAMES;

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
    // `--set` values are parsed as expressions from their own pseudo-files.
    let mut override_exprs = Vec::new();
    for o in overrides {
        let id = sources.add(format!("--set {}", o.name), None, o.value.clone());
        match syntax::parse_expr(id, &o.value) {
            Ok(e) => override_exprs.push((o.name.clone(), e, Span::new(id, 0, o.value.len()))),
            Err(d) => diagnostics.push(*d),
        }
    }
    let mut checker = Checker::new(&modules_list, main);
    checker.diags = diagnostics;
    checker.overrides = override_exprs;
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

/// The closest candidate by edit distance, if it is close enough to be a likely typo.
pub(crate) fn closest<'c>(
    name: &str,
    candidates: impl Iterator<Item = &'c str>,
) -> Option<&'c str> {
    // One edit per three characters: names of one or two characters get no guess.
    let limit = name.chars().count() / 3;
    candidates
        .filter(|c| *c != name)
        .map(|c| (edit_distance(name, c), c))
        .filter(|(d, _)| *d <= limit)
        // Ties go to the alphabetically first name, so messages are deterministic.
        .min_by(|a, b| a.0.cmp(&b.0).then(a.1.cmp(b.1)))
        .map(|(_, c)| c)
}

fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for j in 0..b.len() {
            let cur = row[j + 1];
            row[j + 1] = if ca == b[j] {
                prev
            } else {
                1 + prev.min(row[j]).min(row[j + 1])
            };
            prev = cur;
        }
    }
    row[b.len()]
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
}

/// Body states of a function: not checked, being checked, checked, failed.
const BODY_PENDING: u8 = 0;
const BODY_IN_PROGRESS: u8 = 1;
const BODY_DONE: u8 = 2;
const BODY_FAILED: u8 = 3;

/// Global definitions may depend on later ones this deep.
const MAX_RESOLVE_DEPTH: usize = 100;

pub(crate) struct Checker<'a> {
    modules: &'a [Module],
    main: usize,
    pub(crate) diags: Vec<Diagnostic>,
    overrides: Vec<(String, ast::Expr, Span)>,
    globals: Vec<Global<'a>>,
    global_names: HashMap<&'a str, usize>,
    fns: Vec<FnSlot<'a>>,
    robots: Vec<Robot>,
    params_out: Vec<(String, Value)>,
    used: HashSet<Span>,
    resolve_depth: usize,
    eval_depth: usize,
    /// The function whose body is being checked (for the call graph).
    current_fn: Option<usize>,
    fn_lets: Vec<Expr>,
    locals: Vec<Local>,
    // The problem being checked.
    in_problem: bool,
    problem_names: HashMap<String, (Sym, Span)>,
    states: Vec<Decl>,
    controls: Vec<Decl>,
    vars: Vec<Decl>,
    lets: Vec<LetDef>,
    decl_spans: Vec<(Sym, Span)>,
    /// Set when a lookup failed because the definition had an error already reported.
    silenced_unknown: bool,
    /// Name spans of declarations whose own checks failed; their uses stay silent.
    bad_decls: HashSet<Span>,
    /// Globals used from the main file (an import is used if one of its names is).
    used_from_main: HashSet<Span>,
}

impl<'a> Checker<'a> {
    fn new(modules: &'a [Module], main: usize) -> Checker<'a> {
        Checker {
            modules,
            main,
            diags: Vec::new(),
            overrides: Vec::new(),
            globals: Vec::new(),
            global_names: HashMap::new(),
            fns: Vec::new(),
            robots: Vec::new(),
            params_out: Vec::new(),
            used: HashSet::new(),
            resolve_depth: 0,
            eval_depth: 0,
            current_fn: None,
            fn_lets: Vec::new(),
            locals: Vec::new(),
            in_problem: false,
            problem_names: HashMap::new(),
            states: Vec::new(),
            controls: Vec::new(),
            vars: Vec::new(),
            lets: Vec::new(),
            decl_spans: Vec::new(),
            silenced_unknown: false,
            bad_decls: HashSet::new(),
            used_from_main: HashSet::new(),
        }
    }

    pub(crate) fn error(&mut self, d: Diagnostic) {
        self.diags.push(d);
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

    /// Registers every top-level name of every module; duplicates are errors.
    fn register_globals(&mut self) {
        for (m, module) in self.modules.iter().enumerate() {
            for item in &module.ast.items {
                let (kind, name, index) = match item {
                    ast::Item::Const(c) => (GlobalKind::Const, &c.name, 0),
                    ast::Item::Param(p) => (GlobalKind::Param, &p.name, 0),
                    ast::Item::Fn(f) => {
                        self.fns.push(FnSlot {
                            decl: f,
                            module: m,
                            sig: None,
                            body: None,
                            body_state: BODY_PENDING,
                            body_uses: Uses::NONE,
                            calls: Vec::new(),
                        });
                        (GlobalKind::Fn, &f.name, self.fns.len() - 1)
                    }
                    ast::Item::Robot(r) => (GlobalKind::Robot, &r.name, 0),
                    ast::Item::Import(_) | ast::Item::Problem(_) => continue,
                };
                if BUILTIN_NAMES.contains(&name.name.as_str()) {
                    self.error(
                        Diagnostic::error(name.span, format!("`{}` is a built-in name", name.name))
                            .with_label("cannot be redefined"),
                    );
                    continue;
                }
                if let Some(&prev) = self.global_names.get(name.name.as_str()) {
                    let prev_span = self.globals[prev].name.span;
                    self.error(
                        Diagnostic::error(name.span, format!("`{}` is defined twice", name.name))
                            .with_label("second definition")
                            .with_secondary(prev_span, "first definition here"),
                    );
                    continue;
                }
                self.global_names
                    .insert(name.name.as_str(), self.globals.len());
                self.globals.push(Global {
                    kind,
                    module: m,
                    name,
                    index,
                    resolution: Resolution::Pending,
                });
            }
        }
    }

    fn check_overrides(&mut self) {
        let overrides = self.overrides.clone();
        for (name, _, span) in &overrides {
            match self
                .global_names
                .get(name.as_str())
                .map(|&g| self.globals[g].kind)
            {
                Some(GlobalKind::Param) => {}
                Some(other) => {
                    let what = match other {
                        GlobalKind::Const => "a const",
                        GlobalKind::Fn => "a function",
                        _ => "a robot",
                    };
                    self.error(
                        Diagnostic::error(
                            *span,
                            format!("`--set {name}`: `{name}` is {what}, not a param"),
                        )
                        .with_label("cannot be overridden")
                        .with_help(format!(
                            "declare it as `param {name}: TYPE = VALUE` to make it overridable"
                        )),
                    );
                }
                None => {
                    let params: Vec<&str> = self
                        .globals
                        .iter()
                        .filter(|g| g.kind == GlobalKind::Param)
                        .map(|g| g.name.name.as_str())
                        .collect();
                    let mut d = Diagnostic::error(
                        *span,
                        format!("`--set {name}`: there is no param `{name}`"),
                    )
                    .with_label("unknown param");
                    d = match closest(name, params.iter().copied()) {
                        Some(s) => d.with_help(format!("did you mean `{s}`?")),
                        None if params.is_empty() => d.with_note("this problem declares no params"),
                        None => d.with_note(format!("params: {}", params.join(", "))),
                    };
                    self.error(d);
                }
            }
        }
    }

    /// Resolves a global on first use; cycles between definitions are errors.
    fn resolve(&mut self, g: usize) -> Option<Sym> {
        match &self.globals[g].resolution {
            Resolution::Done(s) => return Some(s.clone()),
            Resolution::Failed => return None,
            Resolution::InProgress => {
                let name = self.globals[g].name;
                self.error(
                    Diagnostic::error(
                        name.span,
                        format!("`{}` is defined in terms of itself", name.name),
                    )
                    .with_label("circular definition"),
                );
                self.globals[g].resolution = Resolution::Failed;
                return None;
            }
            Resolution::Pending => {}
        }
        if self.resolve_depth >= MAX_RESOLVE_DEPTH {
            let name = self.globals[g].name;
            self.error(
                Diagnostic::error(
                    name.span,
                    "definitions depend on later definitions too deeply",
                )
                .with_help("define constants before they are used"),
            );
            return None;
        }
        self.globals[g].resolution = Resolution::InProgress;
        self.resolve_depth += 1;
        // Globals are checked without the locals of whatever referred to them.
        let saved_locals = std::mem::take(&mut self.locals);
        let saved_fn = self.current_fn.take();
        let saved_fn_lets = std::mem::take(&mut self.fn_lets);
        let sym = self.resolve_item(g);
        self.locals = saved_locals;
        self.current_fn = saved_fn;
        self.fn_lets = saved_fn_lets;
        self.resolve_depth -= 1;
        if matches!(self.globals[g].resolution, Resolution::InProgress) {
            self.globals[g].resolution = match &sym {
                Some(s) => Resolution::Done(s.clone()),
                None => Resolution::Failed,
            };
        }
        sym
    }

    fn item_of(&self, g: usize) -> &'a ast::Item {
        let global = &self.globals[g];
        let module = &self.modules[global.module];
        module
            .ast
            .items
            .iter()
            .find(|i| match i {
                ast::Item::Const(c) => std::ptr::eq(&c.name, global.name),
                ast::Item::Param(p) => std::ptr::eq(&p.name, global.name),
                ast::Item::Fn(f) => std::ptr::eq(&f.name, global.name),
                ast::Item::Robot(r) => std::ptr::eq(&r.name, global.name),
                _ => false,
            })
            .unwrap_or(&module.ast.items[0])
    }

    fn resolve_item(&mut self, g: usize) -> Option<Sym> {
        let item = self.item_of(g);
        match item {
            ast::Item::Const(c) => {
                let x = self.expr(&c.value, Place::Constant)?;
                let v = self.constant_of(&x, "a const")?;
                Some(Sym::Const(v))
            }
            ast::Item::Param(p) => {
                let shape = self.shape_of(&p.ty);
                let given = self
                    .overrides
                    .iter()
                    .find(|(n, _, _)| *n == p.name.name)
                    .map(|(_, e, _)| e.clone());
                let x = match &given {
                    Some(e) => self.expr(e, Place::Constant),
                    None => self.expr(&p.value, Place::Constant),
                };
                let (shape, x) = (shape?, x?);
                let v = self.constant_of(&x, "a param value")?;
                let Some(v) = v.broadcast(shape) else {
                    let what = if given.is_some() {
                        "the `--set` value"
                    } else {
                        "the value"
                    };
                    self.error(
                        Diagnostic::error(
                            x.span,
                            format!(
                                "{what} of param `{}` is {}, but its type is {shape}",
                                p.name.name, v.shape
                            ),
                        )
                        .with_label(format!("this is {}", v.shape))
                        .with_secondary(p.ty.span, format!("declared as {shape}")),
                    );
                    return None;
                };
                self.params_out.push((p.name.name.clone(), v.clone()));
                Some(Sym::Const(v))
            }
            ast::Item::Fn(f) => {
                let index = self.globals[g].index;
                let mut params = Vec::new();
                let mut ok = true;
                for p in &f.params {
                    match self.shape_of(&p.ty) {
                        Some(s) => params.push(s),
                        None => ok = false,
                    }
                }
                let ret = self.shape_of(&f.ret);
                let ret = ret?;
                if !ok {
                    return None;
                }
                self.fns[index].sig = Some((params, ret));
                Some(Sym::Fn(index))
            }
            ast::Item::Robot(r) => self.robot(g, r),
            _ => None,
        }
    }

    /// A folded constant, or an error saying it is not one.
    fn constant_of(&mut self, x: &Expr, what: &str) -> Option<Value> {
        match x.as_const() {
            Some(v) => Some(v.clone()),
            None => {
                self.error(
                    Diagnostic::error(x.span, format!("{what} must be a constant"))
                        .with_label("not a constant")
                        .with_note(
                            "robot functions are evaluated by later stages and cannot be folded",
                        ),
                );
                None
            }
        }
    }

    /// The shape of a written type; sizes are constant positive integers.
    fn shape_of(&mut self, ty: &ast::TypeExpr) -> Option<Shape> {
        let size = |c: &mut Self, e: &ast::Expr| -> Option<usize> {
            let n = c.const_int(e, "a size")?;
            if n == 0 {
                c.error(Diagnostic::error(e.span, "a size must be at least 1").with_label("zero"));
                return None;
            }
            Some(n)
        };
        match &ty.kind {
            ast::TypeKind::Real => Some(Shape::SCALAR),
            ast::TypeKind::Vec(n) => Some(Shape::vec(size(self, n)?)),
            ast::TypeKind::Mat(r, c) => {
                let r = size(self, r);
                let c = size(self, c);
                Some(Shape::mat(r?, c?))
            }
        }
    }

    fn robot(&mut self, g: usize, r: &'a ast::RobotDecl) -> Option<Sym> {
        let base = match &r.base {
            None => BaseKind::Fixed,
            Some(b) if b.name == "fixed" => BaseKind::Fixed,
            Some(b) if b.name == "floating_mrp" => BaseKind::FloatingMrp,
            Some(b) => {
                let mut d = Diagnostic::error(b.span, format!("unknown base `{}`", b.name))
                    .with_label("expected `fixed` or `floating_mrp`");
                if let Some(s) = closest(&b.name, ["fixed", "floating_mrp"].into_iter()) {
                    d = d.with_help(format!("did you mean `{s}`?"));
                }
                self.error(d);
                return None;
            }
        };
        let module = &self.modules[self.globals[g].module];
        let path = match &r.source {
            ast::RobotSource::Std(parts) => {
                let name: Vec<&str> = parts.iter().map(|p| p.name.as_str()).collect();
                let name = name.join(".");
                match modules::STD_ROBOTS.iter().find(|(n, _)| *n == name) {
                    Some((_, rel)) => modules::std_lib_dir().join(rel),
                    None => {
                        let known: Vec<String> = modules::STD_ROBOTS
                            .iter()
                            .map(|(n, _)| format!("std.{n}"))
                            .collect();
                        self.error(
                            Diagnostic::error(
                                r.source_span,
                                format!("the standard library has no robot `std.{name}`"),
                            )
                            .with_label("unknown robot")
                            .with_help(format!("available: {}", known.join(", "))),
                        );
                        return None;
                    }
                }
            }
            ast::RobotSource::Path(p) => match &module.dir {
                Some(d) => d.join(p),
                None => PathBuf::from(p),
            },
        };
        match crate::robot::summarize_urdf(&path, base) {
            Ok(summary) => {
                self.robots.push(Robot {
                    name: r.name.name.clone(),
                    path,
                    base,
                    summary,
                    span: r.span,
                });
                Some(Sym::Robot(self.robots.len() - 1))
            }
            Err(e) => {
                let mut d = Diagnostic::error(
                    r.source_span,
                    format!("cannot load robot `{}`", r.name.name),
                )
                .with_label(e.message.clone());
                if matches!(r.source, ast::RobotSource::Path(_)) {
                    d = d.with_note(
                        "robot paths resolve against the directory of the file that declares them",
                    );
                } else {
                    d = d.with_note("std robots are read from $BRACE_STD_LIB (default: the std-lib directory of the brace sources)");
                }
                self.error(d);
                None
            }
        }
    }

    /// The checked body of a function, checked on first need.
    fn fn_body(&mut self, f: usize) -> Option<Rc<Function>> {
        match self.fns[f].body_state {
            BODY_DONE => return self.fns[f].body.clone(),
            BODY_IN_PROGRESS | BODY_FAILED => return None,
            _ => {}
        }
        let decl = self.fns[f].decl;
        // The signature first (it may not have been resolved yet).
        let g = *self.global_names.get(decl.name.name.as_str())?;
        if !matches!(self.resolve(g), Some(Sym::Fn(i)) if i == f) {
            self.fns[f].body_state = BODY_FAILED;
            return None;
        }
        let (param_shapes, ret) = self.fns[f].sig.clone()?;
        self.fns[f].body_state = BODY_IN_PROGRESS;
        let saved_locals = std::mem::take(&mut self.locals);
        let saved_fn = self.current_fn.replace(f);
        let saved_fn_lets = std::mem::take(&mut self.fn_lets);
        let saved_problem = std::mem::replace(&mut self.in_problem, false);

        let mut ok = true;
        for (i, (p, shape)) in decl.params.iter().zip(&param_shapes).enumerate() {
            ok &= self.declare_local(&p.name, Sym::FnParam(i, *shape));
        }
        for l in &decl.lets {
            match self.expr(&l.value, Place::Function) {
                Some(x) => {
                    let shape = x.shape;
                    let i = self.fn_lets.len();
                    self.fn_lets.push(x);
                    ok &= self.declare_local(&l.name, Sym::FnLet(i, shape));
                }
                None => ok = false,
            }
        }
        let body = self.expr(&decl.body, Place::Function);
        if let Some(b) = &body
            && b.shape != ret
        {
            self.error(
                Diagnostic::error(
                    b.span,
                    format!(
                        "`{}` must return {ret}, but its result is {}",
                        decl.name.name, b.shape
                    ),
                )
                .with_label(format!("this is {}", b.shape))
                .with_secondary(decl.ret.span, format!("declared to return {ret}")),
            );
            ok = false;
        }
        if self.modules[self.fns[f].module].file == self.modules[self.main].file {
            self.warn_unused_locals();
        }
        let lets = std::mem::take(&mut self.fn_lets);
        self.locals = saved_locals;
        self.current_fn = saved_fn;
        self.fn_lets = saved_fn_lets;
        self.in_problem = saved_problem;

        let result = match (body, ok) {
            (Some(body), true) => {
                let uses = lets.iter().fold(body.uses, |u, l| u | l.uses) & Uses::ROBOT;
                self.fns[f].body_uses = uses;
                Some(Rc::new(Function {
                    name: decl.name.name.clone(),
                    params: decl
                        .params
                        .iter()
                        .map(|p| p.name.name.clone())
                        .zip(param_shapes)
                        .collect(),
                    lets,
                    body,
                    ret,
                    span: decl.span,
                }))
            }
            _ => None,
        };
        self.fns[f].body_state = if result.is_some() {
            BODY_DONE
        } else {
            BODY_FAILED
        };
        self.fns[f].body = result.clone();
        result
    }

    /// Reports every cycle in the call graph once, naming the path.
    fn report_recursion(&mut self) {
        let mut reported = vec![false; self.fns.len()];
        for start in 0..self.fns.len() {
            if reported[start] {
                continue;
            }
            // Breadth-first from start's callees; parents give the path back to start.
            let mut parent: HashMap<usize, (usize, Span)> = HashMap::new();
            let mut queue = std::collections::VecDeque::new();
            let mut closing = None;
            for &(callee, span) in &self.fns[start].calls {
                if callee == start {
                    closing = Some((start, span));
                    break;
                }
                if let std::collections::hash_map::Entry::Vacant(e) = parent.entry(callee) {
                    e.insert((start, span));
                    queue.push_back(callee);
                }
            }
            while closing.is_none() {
                let Some(f) = queue.pop_front() else { break };
                for &(callee, span) in &self.fns[f].calls {
                    if callee == start {
                        closing = Some((f, span));
                        break;
                    }
                    if let std::collections::hash_map::Entry::Vacant(e) = parent.entry(callee) {
                        e.insert((f, span));
                        queue.push_back(callee);
                    }
                }
            }
            let Some((last, span)) = closing else {
                continue;
            };
            let mut path = vec![start];
            let mut f = last;
            while f != start {
                path.push(f);
                reported[f] = true;
                f = parent.get(&f).map_or(start, |p| p.0);
            }
            path[1..].reverse();
            path.push(start);
            reported[start] = true;
            let names: Vec<&str> = path
                .iter()
                .map(|&i| self.fns[i].decl.name.name.as_str())
                .collect();
            let start_name = names[0].to_string();
            let msg = if path.len() == 2 {
                format!("function `{start_name}` calls itself")
            } else {
                format!(
                    "function `{start_name}` calls itself through {}",
                    names.join(" -> ")
                )
            };
            self.error(
                Diagnostic::error(span, msg)
                    .with_label("recursive call")
                    .with_secondary(self.fns[start].decl.name.span, "in this function")
                    .with_note("functions are inlined into the expression graph, so recursion is not allowed")
                    .with_help("write the repetition out, or use a `for` loop over constraints"),
            );
        }
    }

    /// Declares a local name. Locals may shadow globals (a function parameter `mu` is
    /// fine next to a `param mu`), but not other locals or the problem's declarations.
    fn declare_local(&mut self, name: &ast::Ident, sym: Sym) -> bool {
        let local = self
            .locals
            .iter()
            .rev()
            .find(|l| l.name == name.name)
            .map(|l| l.span);
        let problem = if self.in_problem {
            self.problem_names.get(&name.name).map(|p| p.1)
        } else {
            None
        };
        if let Some(prev) = local.or(problem) {
            self.error(
                Diagnostic::error(name.span, format!("`{}` is already defined", name.name))
                    .with_label("redefined here")
                    .with_secondary(prev, "first defined here")
                    .with_help("choose another name"),
            );
            return false;
        }
        if BUILTIN_NAMES.contains(&name.name.as_str()) {
            self.error(
                Diagnostic::error(name.span, format!("`{}` is a built-in name", name.name))
                    .with_label("cannot be redefined"),
            );
            return false;
        }
        self.locals.push(Local {
            name: name.name.clone(),
            sym,
            span: name.span,
        });
        true
    }

    /// Where a name visible here was declared.
    fn visible_span(&self, name: &str) -> Option<Span> {
        if let Some(l) = self.locals.iter().rev().find(|l| l.name == name) {
            return Some(l.span);
        }
        if self.in_problem
            && let Some((_, span)) = self.problem_names.get(name)
        {
            return Some(*span);
        }
        self.global_names
            .get(name)
            .map(|&g| self.globals[g].name.span)
    }

    /// Resolves a name: locals, then the problem's declarations, then globals.
    fn lookup(&mut self, id: &ast::Ident, place: Place) -> Option<Sym> {
        self.silenced_unknown = false;
        if let Some(l) = self.locals.iter().rev().find(|l| l.name == id.name) {
            self.used.insert(l.span);
            return Some(l.sym.clone());
        }
        if self.in_problem
            && place.problem_names()
            && let Some((sym, span)) = self.problem_names.get(&id.name)
        {
            self.used.insert(*span);
            if self.bad_decls.contains(span) {
                self.silenced_unknown = true;
                return None;
            }
            return Some(sym.clone());
        }
        let g = *self.global_names.get(id.name.as_str())?;
        self.used.insert(self.globals[g].name.span);
        if id.span.file == self.modules[self.main].file {
            self.used_from_main.insert(self.globals[g].name.span);
        }
        // A failed definition was reported already; `None` here must not report again.
        match self.resolve(g) {
            Some(s) => Some(s),
            None => {
                self.silenced_unknown = true;
                None
            }
        }
    }

    fn unknown_name(&mut self, id: &ast::Ident, place: Place) {
        if std::mem::take(&mut self.silenced_unknown) {
            return;
        }
        let mut d = Diagnostic::error(id.span, format!("unknown name `{}`", id.name))
            .with_label("not defined");
        if self.in_problem
            && !place.problem_names()
            && let Some((sym, _)) = self.problem_names.get(&id.name)
        {
            let what = format!("{} `{}`", sym.kind_word(), id.name);
            let d = self.trajectory_misuse(id.span, &what, place);
            self.error(d);
            return;
        }
        {
            let mut names: Vec<String> = self.locals.iter().map(|l| l.name.clone()).collect();
            if self.in_problem {
                names.extend(self.problem_names.keys().cloned());
            }
            names.extend(self.global_names.keys().map(|s| s.to_string()));
            names.extend(["pi", "inf", "t"].map(String::from));
            if let Some(s) = closest(&id.name, names.iter().map(String::as_str)) {
                d = d.with_help(format!("did you mean `{s}`?"));
            }
        }
        self.error(d);
    }

    fn function_names(&self) -> Vec<String> {
        let mut names: Vec<String> = self.fns.iter().map(|f| f.decl.name.name.clone()).collect();
        names.extend(BUILTIN_NAMES.iter().map(|s| s.to_string()));
        names
    }

    fn mark_used_state(&mut self, id: StateId) {
        if let Some((_, span)) = self.decl_spans.iter().find(|(s, _)| *s == Sym::State(id)) {
            self.used.insert(*span);
        }
    }

    fn warn_unused_locals(&mut self) {
        let unused: Vec<(String, Span, &'static str)> = self
            .locals
            .iter()
            .filter(|l| !self.used.contains(&l.span) && !l.name.starts_with('_'))
            .map(|l| (l.name.clone(), l.span, l.sym.kind_word()))
            .collect();
        for (name, span, kind) in unused {
            self.diags.push(
                Diagnostic::warning(span, format!("{kind} `{name}` is never used"))
                    .with_label("unused")
                    .with_help(format!("remove it, or name it `_{name}`")),
            );
        }
    }

    /// Warns about declarations of the main file that nothing uses, and about imports
    /// from which nothing is used.
    fn warn_unused(&mut self) {
        let main_file = self.modules[self.main].file;
        let mut warnings = Vec::new();
        for g in &self.globals {
            if g.module == self.main
                && !self.used.contains(&g.name.span)
                && !g.name.name.starts_with('_')
            {
                let kind = match g.kind {
                    GlobalKind::Const => "const",
                    GlobalKind::Param => "param",
                    GlobalKind::Fn => "function",
                    GlobalKind::Robot => "robot",
                };
                warnings.push(
                    Diagnostic::warning(
                        g.name.span,
                        format!("{kind} `{}` is never used", g.name.name),
                    )
                    .with_label("unused")
                    .with_help(format!("remove it, or name it `_{}`", g.name.name)),
                );
            }
        }
        for &(target, span) in &self.modules[self.main].imports {
            // The import brings its own names and those of its imports (imports are flat).
            let mut reach = vec![false; self.modules.len()];
            let mut stack = vec![target];
            while let Some(m) = stack.pop() {
                if !std::mem::replace(&mut reach[m], true) {
                    stack.extend(self.modules[m].imports.iter().map(|&(i, _)| i));
                }
            }
            let any_used = self
                .globals
                .iter()
                .filter(|g| reach[g.module])
                .any(|g| self.used_from_main.contains(&g.name.span));
            if !any_used {
                warnings.push(
                    Diagnostic::warning(span, "nothing from this import is used")
                        .with_label("unused import"),
                );
            }
        }
        for (sym, span) in &self.decl_spans {
            if span.file == main_file && !self.used.contains(span) {
                warnings.push(
                    Diagnostic::warning(
                        *span,
                        format!(
                            "{} is never used",
                            describe(sym, &self.problem_names, *span)
                        ),
                    )
                    .with_label("unused"),
                );
            }
        }
        self.diags.extend(warnings);
    }
}

fn describe(sym: &Sym, names: &HashMap<String, (Sym, Span)>, span: Span) -> String {
    let name = names
        .iter()
        .find(|(_, (_, s))| *s == span)
        .map_or("?", |(n, _)| n.as_str());
    format!("{} `{name}`", sym.kind_word())
}
