//! Blocks: `block NAME(params) { problem items }` at the top level of any module, and
//! `use NAME(args)` among a problem's items. Before anything else is checked, each `use`
//! is replaced by the block's items with every parameter replaced by its argument: a
//! block is written once (the SUF block of std.legged) and used by any model.
//!
//! It is a substitution, not a scope: what a block declares (its controls, lets) joins
//! the problem, so that the problem's objective can name it, and a name declared twice is
//! the checker's usual error. So that a substitution cannot capture a name, no name the
//! block binds (a declaration, a `let`, a loop or robust variable) may be one of its
//! parameters. A `robot`, `state` or `control` parameter takes a name (`anymal`, `q`,
//! `tau`); a `frame` a string, `frames` a list of strings or the name of one; a value
//! parameter any expression, whose shape the block's uses then check.

use std::cell::Cell;
use std::collections::HashMap;
use std::rc::Rc;

use super::modules::Module;
use super::suggest::did_you_mean;
use crate::diagnostics::{Diagnostic, Span};
use crate::syntax::ast::{self, ConstraintStmt, Expr, ExprKind, ProblemItem, TypeKind};

/// `use` may nest this deep (a block using a block ...).
const MAX_DEPTH: usize = 16;

/// The `use`s of a program may put at most this much block text (bytes of the blocks'
/// definitions) into its problem, all copies counted: as much as the largest problem
/// file, so that blocks using blocks several times over cannot nest exponentially many
/// copies.
pub(super) const MAX_EXPANDED_BYTES: usize = 4 << 20;

/// The modules with every `use` in a problem replaced by its block's items and the
/// blocks themselves removed.
pub fn expand(modules: &[Module], diags: &mut Vec<Diagnostic>) -> Vec<Module> {
    let mut blocks: HashMap<&str, &ast::BlockDecl> = HashMap::new();
    for m in modules {
        for item in &m.ast.items {
            let ast::Item::Block(b) = item else { continue };
            if let Some(first) = blocks.get(b.name.name.as_str()) {
                diags.push(
                    Diagnostic::error(
                        b.name.span,
                        format!("block `{}` is defined twice", b.name.name),
                    )
                    .with_label("second definition")
                    .with_secondary(first.name.span, "first definition here"),
                );
                continue;
            }
            check_definition(b, diags);
            blocks.insert(&b.name.name, b);
        }
    }
    let fns: Vec<&str> = modules
        .iter()
        .flat_map(|m| &m.ast.items)
        .filter_map(|i| match i {
            ast::Item::Fn(f) => Some(f.name.name.as_str()),
            _ => None,
        })
        .collect();
    let expander = Expander {
        blocks,
        fns,
        decls: HashMap::new(),
        expanded: Rc::new(Cell::new(0)),
    };
    modules
        .iter()
        .map(|m| {
            m.rewrite(
                |i| !matches!(i, ast::Item::Block(_)),
                |items| {
                    let mut decls = HashMap::new();
                    declared(items, &mut decls);
                    let expander = Expander {
                        decls,
                        ..expander.clone()
                    };
                    expander.items(items, &mut Vec::new(), diags)
                },
            )
        })
        .collect()
}

/// A block holds declarations, lets, constraints, `if`s and `use`s; the horizon, mesh,
/// integrator, dynamics and objective belong to the problem. No bound name may be a
/// parameter, and parameters are distinct.
fn check_definition(b: &ast::BlockDecl, diags: &mut Vec<Diagnostic>) {
    let mut params: HashMap<&str, Span> = HashMap::new();
    for p in &b.params {
        if let Some(first) = params.insert(&p.name.name, p.name.span) {
            diags.push(
                Diagnostic::error(
                    p.name.span,
                    format!("parameter `{}` appears twice", p.name.name),
                )
                .with_label("second")
                .with_secondary(first, "first"),
            );
        }
    }
    let mut bound = Vec::new();
    bound_names(&b.items, &mut bound, diags);
    for name in bound {
        if let Some(&param) = params.get(name.name.as_str()) {
            diags.push(
                Diagnostic::error(
                    name.span,
                    format!("`{}` is a parameter of the block", name.name),
                )
                .with_label("bound again here")
                .with_secondary(param, "the parameter")
                .with_help("give it another name: a use replaces every parameter by its argument"),
            );
        }
    }
}

/// The names the items bind (declarations, lets, loop and robust variables); items that
/// belong to the problem alone are reported.
fn bound_names<'b>(
    items: &'b [ProblemItem],
    out: &mut Vec<&'b ast::Ident>,
    diags: &mut Vec<Diagnostic>,
) {
    for item in items {
        let refused = match item {
            ProblemItem::Decl(d) => {
                out.push(&d.name);
                None
            }
            ProblemItem::Let(l) => {
                out.push(&l.name);
                None
            }
            ProblemItem::Constraint(c) => {
                bound_in_constraints(std::slice::from_ref(c), out);
                None
            }
            ProblemItem::If(b) => {
                bound_names(&b.then, out, diags);
                bound_names(&b.otherwise, out, diags);
                None
            }
            ProblemItem::Use(_) => None,
            ProblemItem::Horizon(h) => Some((
                "the horizon",
                match h {
                    ast::Horizon::Fixed { span, .. } | ast::Horizon::Free { span, .. } => *span,
                },
            )),
            ProblemItem::Mesh(_, span) => Some(("the mesh", *span)),
            ProblemItem::Integrator(_, span) => Some(("the integrator", *span)),
            ProblemItem::Dynamics(_, span) => Some(("the dynamics", *span)),
            ProblemItem::Objective(o) => Some(("the objective", o.span)),
        };
        if let Some((what, span)) = refused {
            diags.push(
                Diagnostic::error(span, format!("a block cannot hold {what}"))
                    .with_label("belongs to the problem")
                    .with_help("a block holds declarations, lets and constraints; write this in the problem"),
            );
        }
    }
}

fn bound_in_constraints<'b>(stmts: &'b [ConstraintStmt], out: &mut Vec<&'b ast::Ident>) {
    for s in stmts {
        match s {
            ConstraintStmt::Relation(_) => {}
            ConstraintStmt::Timed { body, .. } => bound_in_constraints(body, out),
            ConstraintStmt::For {
                index, var, body, ..
            } => {
                out.extend(index.iter().chain(var));
                bound_in_constraints(body, out);
            }
            ConstraintStmt::Robust(r) => {
                out.push(&r.var);
                bound_in_constraints(&r.body, out);
            }
            ConstraintStmt::If(b) => {
                bound_in_constraints(&b.then, out);
                bound_in_constraints(&b.otherwise, out);
            }
        }
    }
}

#[derive(Clone)]
struct Expander<'m> {
    blocks: HashMap<&'m str, &'m ast::BlockDecl>,
    fns: Vec<&'m str>,
    /// The kind of each decision the problem declares itself (in any branch).
    decls: HashMap<String, (ast::DeclKind, Span)>,
    /// Bytes of block text expanded so far, shared by the clones (more than
    /// [`MAX_EXPANDED_BYTES`] once the limit has been reported).
    expanded: Rc<Cell<usize>>,
}

/// The decisions `items` declare, in every branch of their `if`s.
fn declared(items: &[ProblemItem], out: &mut HashMap<String, (ast::DeclKind, Span)>) {
    for item in items {
        match item {
            ProblemItem::Decl(d) => {
                out.insert(d.name.name.clone(), (d.kind, d.name.span));
            }
            ProblemItem::If(b) => {
                declared(&b.then, out);
                declared(&b.otherwise, out);
            }
            _ => {}
        }
    }
}

impl Expander<'_> {
    /// `items` with every `use` expanded; `stack` holds the blocks being expanded.
    fn items(
        &self,
        items: &[ProblemItem],
        stack: &mut Vec<String>,
        diags: &mut Vec<Diagnostic>,
    ) -> Vec<ProblemItem> {
        let mut out = Vec::with_capacity(items.len());
        for item in items {
            match item {
                ProblemItem::Use(u) => out.extend(self.use_block(u, stack, diags)),
                ProblemItem::If(b) => out.push(ProblemItem::If(ast::IfBlock {
                    condition: b.condition.clone(),
                    then: self.items(&b.then, stack, diags),
                    otherwise: self.items(&b.otherwise, stack, diags),
                    span: b.span,
                })),
                other => out.push(other.clone()),
            }
        }
        out
    }

    fn use_block(
        &self,
        u: &ast::Use,
        stack: &mut Vec<String>,
        diags: &mut Vec<Diagnostic>,
    ) -> Vec<ProblemItem> {
        let name = u.block.name.as_str();
        let Some(block) = self.blocks.get(name) else {
            let mut d = Diagnostic::error(u.block.span, format!("unknown block `{name}`"))
                .with_label("no block of this name");
            if self.fns.contains(&name) {
                d = d.with_help(format!("`{name}` is a function: call it in an expression"));
            } else if let Some(help) = did_you_mean(name, self.blocks.keys().copied()) {
                d = d.with_help(help);
            } else {
                d = d.with_help(
                    "define it with `block NAME(params) { ... }`, or import the module that does",
                );
            }
            diags.push(d);
            return Vec::new();
        };
        if stack.iter().any(|s| s == name) || stack.len() >= MAX_DEPTH {
            diags.push(
                Diagnostic::error(u.span, format!("block `{name}` uses itself"))
                    .with_label(format!("through {}", stack.join(" -> ")))
                    .with_secondary(block.name.span, "the block"),
            );
            return Vec::new();
        }
        if u.args.len() != block.params.len() {
            diags.push(
                Diagnostic::error(
                    u.span,
                    format!(
                        "block `{name}` takes {} argument(s), {} given",
                        block.params.len(),
                        u.args.len()
                    ),
                )
                .with_label("this use")
                .with_secondary(block.name.span, "the block"),
            );
            return Vec::new();
        }
        let mut bindings = HashMap::new();
        let mut ok = true;
        for (param, arg) in block.params.iter().zip(&u.args) {
            if let Err(d) = check_argument(param, arg).and_then(|()| self.check_kind(param, arg)) {
                diags.push(*d);
                ok = false;
            }
            bindings.insert(param.name.name.as_str(), arg);
        }
        if !ok {
            return Vec::new();
        }
        let total = self.expanded.get();
        if total > MAX_EXPANDED_BYTES {
            // Reported already.
            return Vec::new();
        }
        let total = total + block.span.range().len();
        self.expanded.set(total);
        if total > MAX_EXPANDED_BYTES {
            diags.push(
                Diagnostic::error(
                    u.span,
                    format!(
                        "the `use`s of this program put more than {} of block text into the problem, the limit (docs/language.md, \"Limits\")",
                        crate::limits::human_bytes(MAX_EXPANDED_BYTES as u64)
                    ),
                )
                .with_label("the limit is reached here")
                .with_secondary(block.name.span, "the block")
                .with_help("every copy counts: a block that uses a block several times over nests exponentially many copies"),
            );
            return Vec::new();
        }
        let subst = Subst { bindings };
        let mut problems = Vec::new();
        let items: Vec<ProblemItem> = block
            .items
            .iter()
            .map(|i| subst.item(i, &mut problems))
            .collect();
        if !problems.is_empty() {
            diags.extend(
                problems
                    .into_iter()
                    .map(|d| d.with_secondary(u.span, "in this use")),
            );
            return Vec::new();
        }
        stack.push(name.to_string());
        let expanded = self.items(&items, stack, diags);
        stack.pop();
        expanded
    }
}

impl Expander<'_> {
    /// A `state` or `control` parameter's argument names a decision of that kind, where
    /// the problem declares it (else the checker reports the name).
    fn check_kind(&self, param: &ast::FnParam, arg: &Expr) -> Result<(), Box<Diagnostic>> {
        let want = match param.ty.kind {
            TypeKind::State => ast::DeclKind::State,
            TypeKind::Control => ast::DeclKind::Control,
            _ => return Ok(()),
        };
        let ExprKind::Path(segs) = &arg.kind else {
            return Ok(());
        };
        match self.decls.get(&segs[0].name) {
            Some(&(kind, span)) if kind != want => Err(Box::new(
                Diagnostic::error(
                    arg.span,
                    format!(
                        "`{}` is a {}; `{}` of the block takes a {}",
                        segs[0].name,
                        kind.word(),
                        param.name.name,
                        want.word()
                    ),
                )
                .with_label(format!("a {}", kind.word()))
                .with_secondary(span, "declared here")
                .with_secondary(param.ty.span, "the parameter's type"),
            )),
            _ => Ok(()),
        }
    }
}

/// A name, a string or a list of strings where the parameter's type asks for one.
fn check_argument(param: &ast::FnParam, arg: &Expr) -> Result<(), Box<Diagnostic>> {
    let what = match param.ty.kind {
        TypeKind::Robot => "a robot's name",
        TypeKind::State => "the name of a state",
        TypeKind::Control => "the name of a control",
        TypeKind::Frame => "a frame name (a string)",
        TypeKind::Frames => "a list of frame names or the name of one",
        _ => return Ok(()),
    };
    let fits = match (&param.ty.kind, &arg.kind) {
        (TypeKind::Frame, ExprKind::Str(_)) => true,
        (TypeKind::Frame, _) => false,
        (
            TypeKind::Frames,
            ExprKind::Matrix {
                rows,
                is_matrix: false,
            },
        ) => rows
            .iter()
            .flatten()
            .all(|e| matches!(e.kind, ExprKind::Str(_))),
        (_, ExprKind::Path(segs)) => segs.len() == 1,
        _ => false,
    };
    if fits {
        return Ok(());
    }
    Err(Box::new(
        Diagnostic::error(
            arg.span,
            format!("`{}` of the block takes {what}", param.name.name),
        )
        .with_label("not that")
        .with_secondary(param.ty.span, "the parameter's type"),
    ))
}

/// Every parameter replaced by its argument.
struct Subst<'a> {
    bindings: HashMap<&'a str, &'a Expr>,
}

impl Subst<'_> {
    /// The argument a name stands for, if it is a parameter.
    fn arg(&self, name: &str) -> Option<&Expr> {
        self.bindings.get(name).copied()
    }

    /// A dotted path or callee whose first part may be a parameter (`robot.nu`): the
    /// argument must then be a name.
    fn path(&self, segs: &[ast::Ident], problems: &mut Vec<Diagnostic>) -> Vec<ast::Ident> {
        let Some(arg) = self.arg(&segs[0].name) else {
            return segs.to_vec();
        };
        match &arg.kind {
            ExprKind::Path(a) => a.iter().chain(&segs[1..]).cloned().collect(),
            _ => {
                problems.push(
                    Diagnostic::error(
                        segs[0].span,
                        format!(
                            "`{}` stands for an expression here, not a name",
                            segs[0].name
                        ),
                    )
                    .with_label("used as a name")
                    .with_secondary(arg.span, "its argument"),
                );
                segs.to_vec()
            }
        }
    }

    fn expr(&self, e: &Expr, problems: &mut Vec<Diagnostic>) -> Expr {
        let kind = match &e.kind {
            ExprKind::Number(_) | ExprKind::Str(_) => return e.clone(),
            ExprKind::Path(segs) => {
                if segs.len() == 1
                    && let Some(arg) = self.arg(&segs[0].name)
                {
                    return arg.clone();
                }
                ExprKind::Path(self.path(segs, problems))
            }
            ExprKind::Call { callee, args } => ExprKind::Call {
                callee: self.path(callee, problems),
                args: args.iter().map(|a| self.expr(a, problems)).collect(),
            },
            ExprKind::Neg(a) => ExprKind::Neg(Box::new(self.expr(a, problems))),
            ExprKind::Binary(op, a, b) => ExprKind::Binary(
                *op,
                Box::new(self.expr(a, problems)),
                Box::new(self.expr(b, problems)),
            ),
            ExprKind::Index(a, args) => ExprKind::Index(
                Box::new(self.expr(a, problems)),
                args.iter()
                    .map(|i| match i {
                        ast::IndexArg::At(x) => ast::IndexArg::At(self.expr(x, problems)),
                        ast::IndexArg::Range(a, b, s) => {
                            ast::IndexArg::Range(self.expr(a, problems), self.expr(b, problems), *s)
                        }
                    })
                    .collect(),
            ),
            ExprKind::Transpose(a) => ExprKind::Transpose(Box::new(self.expr(a, problems))),
            ExprKind::Matrix { rows, is_matrix } => ExprKind::Matrix {
                rows: rows
                    .iter()
                    .map(|r| r.iter().map(|x| self.expr(x, problems)).collect())
                    .collect(),
                is_matrix: *is_matrix,
            },
            ExprKind::If {
                condition,
                then,
                otherwise,
            } => ExprKind::If {
                condition: condition.clone(),
                then: Box::new(self.expr(then, problems)),
                otherwise: Box::new(self.expr(otherwise, problems)),
            },
        };
        Expr::new(kind, e.span)
    }

    fn ty(&self, t: &ast::TypeExpr, problems: &mut Vec<Diagnostic>) -> ast::TypeExpr {
        let kind = match &t.kind {
            TypeKind::Vec(n) => TypeKind::Vec(Box::new(self.expr(n, problems))),
            TypeKind::Mat(r, c) => TypeKind::Mat(
                Box::new(self.expr(r, problems)),
                Box::new(self.expr(c, problems)),
            ),
            other => other.clone(),
        };
        ast::TypeExpr { kind, span: t.span }
    }

    fn relation(&self, r: &ast::Relation, problems: &mut Vec<Diagnostic>) -> ast::Relation {
        ast::Relation {
            first: self.expr(&r.first, problems),
            rest: r
                .rest
                .iter()
                .map(|(op, s, e)| (*op, *s, self.expr(e, problems)))
                .collect(),
            span: r.span,
        }
    }

    /// A name that must stay a name: a recourse target or a `for` loop's list.
    fn name(&self, id: &ast::Ident, problems: &mut Vec<Diagnostic>) -> ast::Ident {
        let segs = self.path(std::slice::from_ref(id), problems);
        match segs.as_slice() {
            [one] => ast::Ident {
                name: one.name.clone(),
                span: id.span,
            },
            _ => id.clone(),
        }
    }

    fn constraints(
        &self,
        stmts: &[ConstraintStmt],
        problems: &mut Vec<Diagnostic>,
    ) -> Vec<ConstraintStmt> {
        stmts.iter().map(|s| self.constraint(s, problems)).collect()
    }

    fn constraint(&self, s: &ConstraintStmt, problems: &mut Vec<Diagnostic>) -> ConstraintStmt {
        match s {
            ConstraintStmt::Relation(r) => ConstraintStmt::Relation(self.relation(r, problems)),
            ConstraintStmt::Timed {
                timing,
                timing_span,
                body,
                span,
            } => ConstraintStmt::Timed {
                timing: match timing {
                    ast::Timing::Index(e) => ast::Timing::Index(self.expr(e, problems)),
                    other => other.clone(),
                },
                timing_span: *timing_span,
                body: self.constraints(body, problems),
                span: *span,
            },
            ConstraintStmt::For {
                index,
                var,
                iter,
                body,
                span,
            } => ConstraintStmt::For {
                index: index.clone(),
                var: var.clone(),
                iter: self.for_iter(iter, problems),
                body: self.constraints(body, problems),
                span: *span,
            },
            ConstraintStmt::Robust(r) => ConstraintStmt::Robust(ast::Robust {
                var: r.var.clone(),
                ty: self.ty(&r.ty, problems),
                set: r.set.clone(),
                set_args: r.set_args.iter().map(|e| self.expr(e, problems)).collect(),
                set_span: r.set_span,
                recourse: r
                    .recourse
                    .iter()
                    .map(|c| ast::Recourse {
                        target: self.name(&c.target, problems),
                        delta: self.expr(&c.delta, problems),
                        span: c.span,
                    })
                    .collect(),
                body: self.constraints(&r.body, problems),
                span: r.span,
            }),
            ConstraintStmt::If(b) => ConstraintStmt::If(ast::IfBlock {
                condition: b.condition.clone(),
                then: self.constraints(&b.then, problems),
                otherwise: self.constraints(&b.otherwise, problems),
                span: b.span,
            }),
        }
    }

    /// `for foot in feet` where `feet` is a `frames` parameter: its list, or the name of one.
    fn for_iter(&self, iter: &ast::ForIter, problems: &mut Vec<Diagnostic>) -> ast::ForIter {
        match iter {
            ast::ForIter::Range(a, b) => {
                ast::ForIter::Range(self.expr(a, problems), self.expr(b, problems))
            }
            ast::ForIter::Named(id) => match self.arg(&id.name).map(|a| &a.kind) {
                Some(ExprKind::Matrix { rows, .. }) => ast::ForIter::Names(
                    rows.iter()
                        .flatten()
                        .filter_map(|e| match &e.kind {
                            ExprKind::Str(s) => Some((s.clone(), e.span)),
                            _ => None,
                        })
                        .collect(),
                ),
                _ => ast::ForIter::Named(self.name(id, problems)),
            },
            names @ ast::ForIter::Names(_) => names.clone(),
        }
    }

    fn item(&self, item: &ProblemItem, problems: &mut Vec<Diagnostic>) -> ProblemItem {
        match item {
            ProblemItem::Decl(d) => ProblemItem::Decl(ast::Decl {
                kind: d.kind,
                name: d.name.clone(),
                ty: self.ty(&d.ty, problems),
                at_nodes: d.at_nodes,
                bounds: d.bounds.as_ref().map(|b| ast::Bounds {
                    lo: self.expr(&b.lo, problems),
                    hi: self.expr(&b.hi, problems),
                    span: b.span,
                }),
                init: d.init.as_ref().map(|e| self.expr(e, problems)),
                span: d.span,
            }),
            ProblemItem::Let(l) => ProblemItem::Let(ast::Let {
                name: l.name.clone(),
                value: self.expr(&l.value, problems),
                span: l.span,
            }),
            ProblemItem::Constraint(c) => ProblemItem::Constraint(self.constraint(c, problems)),
            ProblemItem::If(b) => ProblemItem::If(ast::IfBlock {
                condition: b.condition.clone(),
                then: b.then.iter().map(|i| self.item(i, problems)).collect(),
                otherwise: b.otherwise.iter().map(|i| self.item(i, problems)).collect(),
                span: b.span,
            }),
            ProblemItem::Use(u) => ProblemItem::Use(ast::Use {
                block: u.block.clone(),
                args: u.args.iter().map(|e| self.expr(e, problems)).collect(),
                span: u.span,
            }),
            // Refused in a block's definition (check_definition); kept as they are.
            other => other.clone(),
        }
    }
}
