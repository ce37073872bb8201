//! Choice params and the cases of a model.
//!
//! `param scenario: enum[flat, ramp] = flat` is a param whose value is one of its variants.
//! `if scenario == ramp { .. } else { .. }` (around problem items, constraints, or two
//! expressions) keeps one branch, decided before the rest of the checking: each assignment
//! of the choice params is one *case* of the model, an ordinary problem. `brace check`
//! checks every case; `--set scenario=ramp` picks one. A variant `G3 from G1` says that
//! the case G3 starts from the solution of the case G1 (the solve chain, docs/solve.md).

use std::collections::HashMap;

use super::modules::Module;
use super::suggest::did_you_mean;
use crate::diagnostics::{Diagnostic, Span};
use crate::syntax::ast;

/// A declared choice param.
#[derive(Debug, Clone, PartialEq)]
pub struct ChoiceParam {
    pub name: String,
    /// Variant names in declaration order, each with the variant it starts from.
    pub variants: Vec<(String, Option<String>)>,
    pub default: String,
    pub span: Span,
}

impl ChoiceParam {
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.variants.iter().map(|(v, _)| v.as_str())
    }

    /// The variant `value` starts from, if any.
    pub fn from_of(&self, value: &str) -> Option<&str> {
        self.variants
            .iter()
            .find(|(v, _)| v == value)
            .and_then(|(_, f)| f.as_deref())
    }
}

/// The choice params of a model and the value of each in the case being checked.
#[derive(Debug, Clone, Default)]
pub struct Choices {
    pub params: Vec<ChoiceParam>,
    pub values: HashMap<String, String>,
    /// Names mentioned by the problem-item branches not taken (see [`mentioned_in_expr`]).
    pub mentioned: std::cell::RefCell<std::collections::HashSet<String>>,
}

impl Choices {
    /// Collects the choice params of every module, with their defaults as values.
    pub fn collect(modules: &[Module], diags: &mut Vec<Diagnostic>) -> Choices {
        let mut out = Choices::default();
        for m in modules {
            for item in &m.ast.items {
                let ast::Item::Param(p) = item else { continue };
                let ast::TypeKind::Enum(variants) = &p.ty.kind else {
                    continue;
                };
                if let Some(c) = choice_param(p, variants, diags) {
                    out.values.insert(c.name.clone(), c.default.clone());
                    out.params.push(c);
                }
            }
        }
        out
    }

    pub fn param(&self, name: &str) -> Option<&ChoiceParam> {
        self.params.iter().find(|p| p.name == name)
    }

    /// `--set NAME=VALUE` of a choice param: the value must name a variant.
    pub fn set(&mut self, name: &str, value: &ast::Expr) -> Result<(), Box<Diagnostic>> {
        let Some(p) = self.param(name) else {
            return Ok(());
        };
        let variant = match &value.kind {
            ast::ExprKind::Path(path) if path.len() == 1 => path[0].name.as_str(),
            _ => {
                return Err(Box::new(
                    Diagnostic::error(value.span, format!("`{name}` is one of its variants"))
                        .with_label("not a variant name")
                        .with_help(format!("the variants: {}", list(p.names()))),
                ));
            }
        };
        if !p.names().any(|v| v == variant) {
            return Err(unknown_variant(p, variant, value.span));
        }
        self.values.insert(name.to_string(), variant.to_string());
        Ok(())
    }

    /// Whether the condition holds in this case.
    pub fn decide(&self, c: &ast::Condition) -> Result<bool, Box<Diagnostic>> {
        let Some(p) = self.param(&c.param.name) else {
            let mut d = Diagnostic::error(
                c.param.span,
                format!("`{}` is not a choice param", c.param.name),
            )
            .with_label("`if` compares a choice param with its variants");
            d = match did_you_mean(&c.param.name, self.params.iter().map(|p| p.name.as_str())) {
                Some(help) => d.with_help(help),
                None => d.with_help(
                    "declare one as `param NAME: enum[a, b] = a`; other values are not compared",
                ),
            };
            return Err(Box::new(d));
        };
        for v in &c.variants {
            if !p.names().any(|n| n == v.name) {
                return Err(unknown_variant(p, &v.name, v.span));
            }
        }
        let value = &self.values[&p.name];
        let found = c.variants.iter().any(|v| &v.name == value);
        Ok(found != c.negated)
    }

    /// The modules with every `if` block of problem items replaced by its chosen branch
    /// (the checker reads a problem's items in several passes) and the choice params
    /// removed (they are not values). The `if`s of constraints and expressions are left
    /// to the checker, which keeps the chosen branch with [`Choices::decide`].
    pub fn resolve(&self, modules: &[Module], diags: &mut Vec<Diagnostic>) -> Vec<Module> {
        let is_choice = |i: &ast::Item| matches!(i, ast::Item::Param(p) if matches!(p.ty.kind, ast::TypeKind::Enum(_)));
        modules
            .iter()
            .map(|m| m.rewrite(|i| !is_choice(i), |items| self.problem_items(items, diags)))
            .collect()
    }

    fn branch<'b>(
        &self,
        b: &'b ast::IfBlock<ast::ProblemItem>,
        diags: &mut Vec<Diagnostic>,
    ) -> &'b [ast::ProblemItem] {
        match self.decide(&b.condition) {
            Ok(true) => {
                mentioned_in_items_of(&b.otherwise, &self.mentioned);
                &b.then
            }
            Ok(false) => {
                mentioned_in_items_of(&b.then, &self.mentioned);
                &b.otherwise
            }
            Err(d) => {
                diags.push(*d);
                &[]
            }
        }
    }

    fn problem_items(
        &self,
        items: &[ast::ProblemItem],
        diags: &mut Vec<Diagnostic>,
    ) -> Vec<ast::ProblemItem> {
        let mut out = Vec::with_capacity(items.len());
        for item in items {
            match item {
                ast::ProblemItem::If(b) => {
                    let chosen = self.branch(b, diags);
                    out.extend(self.problem_items(chosen, diags));
                }
                other => out.push(other.clone()),
            }
        }
        out
    }
}

/// At most this many cases are enumerated (`brace check` checks each).
pub const MAX_CASES: usize = 256;

/// Every case of a model: each assignment of the choice params not in `fixed`, in
/// declaration order with the first param varying slowest; `None` beyond [`MAX_CASES`].
pub fn assignments(
    choices: &[super::ir::Choice],
    fixed: &[super::Override],
) -> Option<Vec<Vec<(String, String)>>> {
    let free: Vec<&super::ir::Choice> = choices
        .iter()
        .filter(|c| !fixed.iter().any(|o| o.name == c.param))
        .collect();
    let count = free
        .iter()
        .try_fold(1usize, |n, c| n.checked_mul(c.variants.len()))?;
    if count > MAX_CASES {
        return None;
    }
    let mut out = vec![Vec::new()];
    for c in free {
        out = out
            .into_iter()
            .flat_map(|case| {
                c.variants.iter().map(move |v| {
                    let mut next = case.clone();
                    next.push((c.param.clone(), v.clone()));
                    next
                })
            })
            .collect();
    }
    Some(out)
}

fn choice_param(
    p: &ast::ParamDecl,
    variants: &[ast::Variant],
    diags: &mut Vec<Diagnostic>,
) -> Option<ChoiceParam> {
    let mut ok = true;
    for (i, v) in variants.iter().enumerate() {
        if let Some(first) = variants[..i].iter().find(|w| w.name.name == v.name.name) {
            diags.push(
                Diagnostic::error(
                    v.name.span,
                    format!("variant `{}` is listed twice", v.name.name),
                )
                .with_label("again here")
                .with_secondary(first.name.span, "first here"),
            );
            ok = false;
        }
        if let Some(f) = &v.from {
            if f.name == v.name.name {
                diags.push(
                    Diagnostic::error(f.span, format!("variant `{}` starts from itself", f.name))
                        .with_label("name another variant"),
                );
                ok = false;
            } else if !variants.iter().any(|w| w.name.name == f.name) {
                let mut d = Diagnostic::error(
                    f.span,
                    format!("`{}` is not a variant of `{}`", f.name, p.name.name),
                )
                .with_label("not a variant");
                if let Some(help) =
                    did_you_mean(&f.name, variants.iter().map(|w| w.name.name.as_str()))
                {
                    d = d.with_help(help);
                }
                diags.push(d);
                ok = false;
            }
        }
    }
    // `from` chains end: each variant reaches a variant without `from`.
    if ok {
        for v in variants {
            let mut at = v;
            let mut steps = 0;
            while let Some(f) = &at.from {
                steps += 1;
                at = variants.iter().find(|w| w.name.name == f.name)?;
                if steps > variants.len() {
                    diags.push(
                        Diagnostic::error(
                            v.name.span,
                            format!(
                                "the cases of `{}` start from each other in a cycle",
                                p.name.name
                            ),
                        )
                        .with_label(format!("`{}` is on the cycle", v.name.name))
                        .with_help(
                            "one variant of the chain must start from its own initial guess",
                        ),
                    );
                    return None;
                }
            }
        }
    }
    let default = match &p.value.kind {
        ast::ExprKind::Path(path) if path.len() == 1 => path[0].name.clone(),
        _ => {
            diags.push(
                Diagnostic::error(
                    p.value.span,
                    format!("`{}` is one of its variants", p.name.name),
                )
                .with_label("not a variant name"),
            );
            return None;
        }
    };
    let c = ChoiceParam {
        name: p.name.name.clone(),
        variants: variants
            .iter()
            .map(|v| (v.name.name.clone(), v.from.as_ref().map(|f| f.name.clone())))
            .collect(),
        default,
        span: p.name.span,
    };
    if !c.names().any(|v| v == c.default) {
        diags.push(*unknown_variant(&c, &c.default, p.value.span));
        return None;
    }
    ok.then_some(c)
}

fn unknown_variant(p: &ChoiceParam, name: &str, span: Span) -> Box<Diagnostic> {
    let mut d = Diagnostic::error(span, format!("`{name}` is not a variant of `{}`", p.name))
        .with_label("unknown variant");
    d = match did_you_mean(name, p.names()) {
        Some(help) => d.with_help(help),
        None => d.with_help(format!("the variants: {}", list(p.names()))),
    };
    Box::new(d)
}

fn list<'a>(names: impl Iterator<Item = &'a str>) -> String {
    names
        .map(|n| format!("`{n}`"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Names that a branch not taken mentions (the first segment of each path and callee):
/// a declaration used only in other cases is not reported unused in this one.
pub fn mentioned_in_expr(e: &ast::Expr, out: &mut std::collections::HashSet<String>) {
    use ast::ExprKind as E;
    match &e.kind {
        E::Number(_) | E::Str(_) => {}
        E::Path(p) => {
            out.insert(p[0].name.clone());
        }
        E::Call { callee, args } => {
            out.insert(callee[0].name.clone());
            args.iter().for_each(|a| mentioned_in_expr(a, out));
        }
        E::Neg(a) | E::Transpose(a) => mentioned_in_expr(a, out),
        E::Binary(_, a, b) => {
            mentioned_in_expr(a, out);
            mentioned_in_expr(b, out);
        }
        E::Index(a, args) => {
            mentioned_in_expr(a, out);
            for arg in args {
                match arg {
                    ast::IndexArg::At(x) => mentioned_in_expr(x, out),
                    ast::IndexArg::Range(x, y, _) => {
                        mentioned_in_expr(x, out);
                        mentioned_in_expr(y, out);
                    }
                }
            }
        }
        E::Matrix { rows, .. } => rows
            .iter()
            .flatten()
            .for_each(|x| mentioned_in_expr(x, out)),
        E::If {
            then, otherwise, ..
        } => {
            mentioned_in_expr(then, out);
            mentioned_in_expr(otherwise, out);
        }
    }
}

fn mentioned_in_type(t: &ast::TypeExpr, out: &mut std::collections::HashSet<String>) {
    match &t.kind {
        ast::TypeKind::Vec(n) => mentioned_in_expr(n, out),
        ast::TypeKind::Mat(r, c) => {
            mentioned_in_expr(r, out);
            mentioned_in_expr(c, out);
        }
        ast::TypeKind::Real
        | ast::TypeKind::Enum(_)
        | ast::TypeKind::Robot
        | ast::TypeKind::Frame
        | ast::TypeKind::Frames
        | ast::TypeKind::State
        | ast::TypeKind::Control => {}
    }
}

fn mentioned_in_relation(r: &ast::Relation, out: &mut std::collections::HashSet<String>) {
    mentioned_in_expr(&r.first, out);
    r.rest
        .iter()
        .for_each(|(_, _, e)| mentioned_in_expr(e, out));
}

pub fn mentioned_in_constraints(
    stmts: &[ast::ConstraintStmt],
    out: &mut std::collections::HashSet<String>,
) {
    use ast::ConstraintStmt as C;
    for s in stmts {
        match s {
            C::Relation(r) => mentioned_in_relation(r, out),
            C::Timed { timing, body, .. } => {
                if let ast::Timing::Index(e) = timing {
                    mentioned_in_expr(e, out);
                }
                mentioned_in_constraints(body, out);
            }
            C::For { iter, body, .. } => {
                if let ast::ForIter::Range(a, b) = iter {
                    mentioned_in_expr(a, out);
                    mentioned_in_expr(b, out);
                }
                mentioned_in_constraints(body, out);
            }
            C::Robust(r) => {
                mentioned_in_type(&r.ty, out);
                r.set_args.iter().for_each(|a| mentioned_in_expr(a, out));
                r.recourse
                    .iter()
                    .for_each(|rc| mentioned_in_expr(&rc.delta, out));
                mentioned_in_constraints(&r.body, out);
            }
            C::If(b) => {
                mentioned_in_constraints(&b.then, out);
                mentioned_in_constraints(&b.otherwise, out);
            }
        }
    }
}

pub fn mentioned_in_items(items: &[ast::ProblemItem], out: &mut std::collections::HashSet<String>) {
    use ast::ProblemItem as P;
    for item in items {
        match item {
            P::Horizon(ast::Horizon::Fixed { duration, .. }) => mentioned_in_expr(duration, out),
            P::Horizon(ast::Horizon::Free { bounds, init, .. }) => {
                mentioned_in_expr(&bounds.lo, out);
                mentioned_in_expr(&bounds.hi, out);
                init.iter().for_each(|e| mentioned_in_expr(e, out));
            }
            P::Mesh(e, _) => mentioned_in_expr(e, out),
            P::Integrator(..) => {}
            P::Decl(d) => {
                mentioned_in_type(&d.ty, out);
                if let Some(b) = &d.bounds {
                    mentioned_in_expr(&b.lo, out);
                    mentioned_in_expr(&b.hi, out);
                }
                d.init.iter().for_each(|e| mentioned_in_expr(e, out));
            }
            P::Let(l) => mentioned_in_expr(&l.value, out),
            P::Dynamics(rels, _) => rels.iter().for_each(|r| mentioned_in_relation(r, out)),
            P::Objective(o) => {
                let second = o.then.iter().map(|t| &t.kind);
                for kind in std::iter::once(&o.kind).chain(second) {
                    if let ast::ObjectiveKind::Minimize(e) | ast::ObjectiveKind::Maximize(e) = kind
                    {
                        mentioned_in_expr(e, out);
                    }
                }
                o.then
                    .iter()
                    .for_each(|t| mentioned_in_expr(&t.within, out));
            }
            P::Constraint(c) => mentioned_in_constraints(std::slice::from_ref(c), out),
            P::If(b) => {
                mentioned_in_items(&b.then, out);
                mentioned_in_items(&b.otherwise, out);
            }
            P::Use(u) => u.args.iter().for_each(|e| mentioned_in_expr(e, out)),
        }
    }
}

fn mentioned_in_items_of(
    items: &[ast::ProblemItem],
    into: &std::cell::RefCell<std::collections::HashSet<String>>,
) {
    mentioned_in_items(items, &mut into.borrow_mut());
}
