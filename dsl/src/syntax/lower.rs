//! Lowering of the pest parse tree to the AST: one small function per grammar rule.
//!
//! Operator chains are folded iteratively and the depth of every expression is tracked,
//! so a long chain is reported instead of building a tree that later passes cannot walk.

use pest::iterators::{Pair, Pairs};

use super::Rule;
use super::ast::*;
use crate::diagnostics::{Diagnostic, FileId};

type P<'i> = Pair<'i, Rule>;
/// Errors are boxed: results stay small, so deep recursion uses little stack.
type R<T> = Result<T, Box<Diagnostic>>;

const RESERVED: &[&str] = &[
    "import",
    "const",
    "param",
    "fn",
    "let",
    "robot",
    "urdf",
    "problem",
    "horizon",
    "free",
    "mesh",
    "integrator",
    "state",
    "control",
    "var",
    "dynamics",
    "minimize",
    "maximize",
    "find",
    "feasible",
    "at",
    "start",
    "end",
    "always",
    "for",
    "in",
    "robust",
    "with",
    "init",
    "real",
    "vec",
    "mat",
    "std",
    "enum",
    "if",
    "else",
    "from",
    "then",
    "within",
];

/// Whether `word` is reserved by the grammar.
pub fn is_reserved(word: &str) -> bool {
    RESERVED.contains(&word)
}

fn is_keyword_token(rule: Rule) -> bool {
    matches!(
        rule,
        Rule::kw_import
            | Rule::kw_const
            | Rule::kw_param
            | Rule::kw_fn
            | Rule::kw_let
            | Rule::kw_robot
            | Rule::kw_urdf
            | Rule::kw_base
            | Rule::kw_problem
            | Rule::kw_horizon
            | Rule::kw_free
            | Rule::kw_mesh
            | Rule::kw_integrator
            | Rule::kw_dynamics
            | Rule::kw_minimize
            | Rule::kw_maximize
            | Rule::kw_find
            | Rule::kw_feasible
            | Rule::kw_at
            | Rule::kw_start
            | Rule::kw_end
            | Rule::kw_always
            | Rule::kw_for
            | Rule::kw_in
            | Rule::kw_robust
            | Rule::kw_with
            | Rule::kw_init
            | Rule::kw_std
            | Rule::kw_if
            | Rule::kw_else
            | Rule::kw_from
            | Rule::kw_then
            | Rule::kw_within
            | Rule::kw_block
            | Rule::kw_use
    )
}

/// The children of a pair that carry content (keyword tokens skipped).
struct Children<'i> {
    inner: Pairs<'i, Rule>,
}

impl<'i> Iterator for Children<'i> {
    type Item = P<'i>;
    fn next(&mut self) -> Option<P<'i>> {
        self.inner.by_ref().find(|p| !is_keyword_token(p.as_rule()))
    }
}

struct Ctx {
    file: FileId,
}

impl Ctx {
    fn span(&self, p: &P<'_>) -> Span {
        let s = p.as_span();
        Span::new(self.file, s.start(), s.end())
    }

    fn children<'i>(&self, p: P<'i>) -> Children<'i> {
        Children {
            inner: p.into_inner(),
        }
    }

    /// An internal error: the grammar and this lowering disagree. Reported, never a panic.
    fn broken(&self, span: Span, what: &str) -> Box<Diagnostic> {
        Box::new(
            Diagnostic::error(
                span,
                format!("internal error: malformed parse tree ({what})"),
            )
            .with_note("this is a bug in brace; please report it with the input file"),
        )
    }

    fn next<'i>(&self, it: &mut Children<'i>, span: Span, what: &str) -> R<P<'i>> {
        it.next().ok_or_else(|| self.broken(span, what))
    }
}

pub(super) fn file(file_id: FileId, root: P<'_>) -> R<File> {
    let cx = Ctx { file: file_id };
    let span = cx.span(&root);
    let mut items = Vec::new();
    for p in cx.children(root) {
        match p.as_rule() {
            Rule::EOI => {}
            _ => items.push(item(&cx, p)?),
        }
    }
    Ok(File { items, span })
}

pub(super) fn lone_expr(file_id: FileId, root: P<'_>) -> R<Expr> {
    let cx = Ctx { file: file_id };
    let span = cx.span(&root);
    let mut it = cx.children(root);
    let e = cx.next(&mut it, span, "lone expression")?;
    Ok(expr(&cx, e)?.0)
}

fn item(cx: &Ctx, p: P<'_>) -> R<Item> {
    Ok(match p.as_rule() {
        Rule::import => Item::Import(import(cx, p)?),
        Rule::const_decl => Item::Const(const_decl(cx, p)?),
        Rule::param_decl => Item::Param(param_decl(cx, p)?),
        Rule::fn_decl => Item::Fn(fn_decl(cx, p)?),
        Rule::block_decl => Item::Block(block_decl(cx, p)?),
        Rule::robot_decl => Item::Robot(robot_decl(cx, p)?),
        Rule::problem => Item::Problem(problem(cx, p)?),
        _ => return Err(cx.broken(cx.span(&p), "item")),
    })
}

fn ident(cx: &Ctx, p: P<'_>) -> Ident {
    Ident {
        name: p.as_str().to_string(),
        span: cx.span(&p),
    }
}

fn string_value(p: &P<'_>) -> String {
    let s = p.as_str();
    s.get(1..s.len().saturating_sub(1))
        .unwrap_or("")
        .to_string()
}

fn std_path(cx: &Ctx, p: P<'_>) -> Vec<Ident> {
    cx.children(p).map(|i| ident(cx, i)).collect()
}

fn import(cx: &Ctx, p: P<'_>) -> R<Import> {
    let span = cx.span(&p);
    let mut it = cx.children(p);
    let t = cx.next(&mut it, span, "import target")?;
    let target_span = cx.span(&t);
    let target = match t.as_rule() {
        Rule::std_path => ImportTarget::Std(std_path(cx, t)),
        _ => ImportTarget::Path(string_value(&t)),
    };
    Ok(Import {
        target,
        target_span,
        span,
    })
}

fn const_decl(cx: &Ctx, p: P<'_>) -> R<ConstDecl> {
    let span = cx.span(&p);
    let mut it = cx.children(p);
    let name = ident(cx, cx.next(&mut it, span, "const name")?);
    let value = expr(cx, cx.next(&mut it, span, "const value")?)?.0;
    Ok(ConstDecl { name, value, span })
}

fn param_decl(cx: &Ctx, p: P<'_>) -> R<ParamDecl> {
    let span = cx.span(&p);
    let mut it = cx.children(p);
    let name = ident(cx, cx.next(&mut it, span, "param name")?);
    let ty = ty(cx, cx.next(&mut it, span, "param type")?)?;
    let value = expr(cx, cx.next(&mut it, span, "param value")?)?.0;
    Ok(ParamDecl {
        name,
        ty,
        value,
        span,
    })
}

fn fn_decl(cx: &Ctx, p: P<'_>) -> R<FnDecl> {
    let span = cx.span(&p);
    let mut it = cx.children(p);
    let name = ident(cx, cx.next(&mut it, span, "fn name")?);
    let mut params = Vec::new();
    let mut next = cx.next(&mut it, span, "fn signature")?;
    if next.as_rule() == Rule::fn_params {
        for fp in cx.children(next) {
            params.push(fn_param(cx, fp)?);
        }
        next = cx.next(&mut it, span, "fn return type")?;
    }
    let ret = ty(cx, next)?;
    let body_pair = cx.next(&mut it, span, "fn body")?;
    let (lets, body) = fn_body(cx, body_pair)?;
    Ok(FnDecl {
        name,
        params,
        ret,
        lets,
        body,
        span,
    })
}

fn block_decl(cx: &Ctx, p: P<'_>) -> R<BlockDecl> {
    let span = cx.span(&p);
    let mut params = Vec::new();
    let mut name = None;
    let mut items = Vec::new();
    for c in cx.children(p) {
        match c.as_rule() {
            Rule::ident => name = Some(ident(cx, c)),
            Rule::fn_params => {
                for fp in cx.children(c) {
                    params.push(fn_param(cx, fp)?);
                }
            }
            Rule::problem_body => {
                for item in cx.children(c) {
                    items.push(problem_item(cx, item)?);
                }
            }
            _ => return Err(cx.broken(cx.span(&c), "block")),
        }
    }
    let name = name.ok_or_else(|| cx.broken(span, "block name"))?;
    Ok(BlockDecl {
        name,
        params,
        items,
        span,
    })
}

fn use_item(cx: &Ctx, p: P<'_>) -> R<Use> {
    let span = cx.span(&p);
    let mut it = cx.children(p);
    let block = ident(cx, cx.next(&mut it, span, "block name")?);
    let mut args = Vec::new();
    if let Some(a) = it.next() {
        for e in cx.children(a) {
            args.push(expr(cx, e)?.0);
        }
    }
    Ok(Use { block, args, span })
}

fn fn_param(cx: &Ctx, p: P<'_>) -> R<FnParam> {
    let span = cx.span(&p);
    let mut it = cx.children(p);
    let name = ident(cx, cx.next(&mut it, span, "parameter name")?);
    let ty = ty(cx, cx.next(&mut it, span, "parameter type")?)?;
    Ok(FnParam { name, ty })
}

fn fn_body(cx: &Ctx, p: P<'_>) -> R<(Vec<Let>, Expr)> {
    let span = cx.span(&p);
    let mut lets = Vec::new();
    let mut result = None;
    for c in cx.children(p) {
        match c.as_rule() {
            Rule::let_stmt => lets.push(let_stmt(cx, c)?),
            _ => result = Some(expr(cx, c)?.0),
        }
    }
    let body = result.ok_or_else(|| cx.broken(span, "fn result"))?;
    Ok((lets, body))
}

fn let_stmt(cx: &Ctx, p: P<'_>) -> R<Let> {
    let span = cx.span(&p);
    let mut it = cx.children(p);
    let name = ident(cx, cx.next(&mut it, span, "let name")?);
    let value = expr(cx, cx.next(&mut it, span, "let value")?)?.0;
    Ok(Let { name, value, span })
}

fn robot_decl(cx: &Ctx, p: P<'_>) -> R<RobotDecl> {
    let span = cx.span(&p);
    let mut it = cx.children(p);
    let name = ident(cx, cx.next(&mut it, span, "robot name")?);
    let src = cx.next(&mut it, span, "robot source")?;
    let source_span = cx.span(&src);
    let mut src_it = cx.children(src);
    let inner = cx.next(&mut src_it, source_span, "robot source")?;
    let source = match inner.as_rule() {
        Rule::std_path => RobotSource::Std(std_path(cx, inner)),
        _ => RobotSource::Path(string_value(&inner)),
    };
    let base = match it.next() {
        Some(b) => {
            let bspan = cx.span(&b);
            let mut bit = cx.children(b);
            Some(ident(cx, cx.next(&mut bit, bspan, "base kind")?))
        }
        None => None,
    };
    Ok(RobotDecl {
        name,
        source,
        source_span,
        base,
        span,
    })
}

fn ty(cx: &Ctx, p: P<'_>) -> R<TypeExpr> {
    let span = cx.span(&p);
    let mut it = cx.children(p);
    let inner = cx.next(&mut it, span, "type")?;
    let kind = match inner.as_rule() {
        Rule::ty_real => TypeKind::Real,
        Rule::ty_robot => TypeKind::Robot,
        Rule::ty_frame => TypeKind::Frame,
        Rule::ty_frames => TypeKind::Frames,
        Rule::ty_state => TypeKind::State,
        Rule::ty_control => TypeKind::Control,
        Rule::ty_vec => {
            let mut d = cx.children(inner);
            let n = expr(cx, cx.next(&mut d, span, "vec size")?)?.0;
            TypeKind::Vec(Box::new(n))
        }
        Rule::ty_mat => {
            let mut d = cx.children(inner);
            let r = expr(cx, cx.next(&mut d, span, "mat rows")?)?.0;
            let c = expr(cx, cx.next(&mut d, span, "mat columns")?)?.0;
            TypeKind::Mat(Box::new(r), Box::new(c))
        }
        Rule::ty_enum => {
            let mut variants = Vec::new();
            for v in cx.children(inner) {
                let mut vi = cx.children(v);
                let name = ident(cx, cx.next(&mut vi, span, "variant")?);
                let from = vi.next().map(|f| ident(cx, f));
                variants.push(Variant { name, from });
            }
            TypeKind::Enum(variants)
        }
        _ => return Err(cx.broken(span, "type")),
    };
    Ok(TypeExpr { kind, span })
}

fn problem(cx: &Ctx, p: P<'_>) -> R<Problem> {
    let span = cx.span(&p);
    let mut it = cx.children(p);
    let name = ident(cx, cx.next(&mut it, span, "problem name")?);
    let mut items = Vec::new();
    for c in it {
        items.push(problem_item(cx, c)?);
    }
    Ok(Problem { name, items, span })
}

fn problem_item(cx: &Ctx, p: P<'_>) -> R<ProblemItem> {
    let span = cx.span(&p);
    Ok(match p.as_rule() {
        Rule::horizon => ProblemItem::Horizon(horizon(cx, p)?),
        Rule::mesh => {
            let mut it = cx.children(p);
            ProblemItem::Mesh(expr(cx, cx.next(&mut it, span, "mesh size")?)?.0, span)
        }
        Rule::integrator => {
            let mut it = cx.children(p);
            ProblemItem::Integrator(ident(cx, cx.next(&mut it, span, "integrator")?), span)
        }
        Rule::decl => ProblemItem::Decl(decl(cx, p)?),
        Rule::let_stmt => ProblemItem::Let(let_stmt(cx, p)?),
        Rule::dynamics => {
            let mut eqs = Vec::new();
            for r in cx.children(p) {
                eqs.push(relation(cx, r)?);
            }
            ProblemItem::Dynamics(eqs, span)
        }
        Rule::objective => ProblemItem::Objective(objective(cx, p)?),
        Rule::problem_if => ProblemItem::If(if_block(cx, p, Rule::problem_if, problem_item)?),
        Rule::use_item => ProblemItem::Use(use_item(cx, p)?),
        _ => ProblemItem::Constraint(constraint_stmt(cx, p)?),
    })
}

/// `scenario == ramp`, `scenario != flat`, `objective in [G2, G3]`.
fn condition(cx: &Ctx, p: P<'_>) -> R<Condition> {
    let span = cx.span(&p);
    let mut it = cx.children(p);
    let param = ident(cx, cx.next(&mut it, span, "condition param")?);
    let test = cx.next(&mut it, span, "condition test")?;
    let negated = test.as_rule() == Rule::cond_ne;
    let variants = cx.children(test).map(|v| ident(cx, v)).collect();
    Ok(Condition {
        param,
        negated,
        variants,
        span,
    })
}

/// An `if` block of problem items (`rule` = `problem_if`) or constraints: its branches
/// lowered by `child`, `else if` nested as the only item of `otherwise`.
fn if_block<T>(cx: &Ctx, p: P<'_>, rule: Rule, child: fn(&Ctx, P<'_>) -> R<T>) -> R<IfBlock<T>>
where
    IfBlock<T>: Into<T>,
{
    let span = cx.span(&p);
    let mut it = cx.children(p);
    let condition = condition(cx, cx.next(&mut it, span, "if condition")?)?;
    let body = |q: P<'_>| -> R<Vec<T>> { cx.children(q).map(|c| child(cx, c)).collect() };
    let then = body(cx.next(&mut it, span, "if body")?)?;
    let otherwise = match it.next() {
        None => Vec::new(),
        Some(q) if q.as_rule() == rule => vec![if_block(cx, q, rule, child)?.into()],
        Some(q) => body(q)?,
    };
    Ok(IfBlock {
        condition,
        then,
        otherwise,
        span,
    })
}

fn horizon(cx: &Ctx, p: P<'_>) -> R<Horizon> {
    let span = cx.span(&p);
    let mut it = cx.children(p);
    let inner = cx.next(&mut it, span, "horizon")?;
    if inner.as_rule() != Rule::horizon_free {
        return Ok(Horizon::Fixed {
            duration: expr(cx, inner)?.0,
            span,
        });
    }
    let mut f = cx.children(inner);
    let name = ident(cx, cx.next(&mut f, span, "final time name")?);
    let bounds = bounds(cx, cx.next(&mut f, span, "final time bounds")?)?;
    let init = match f.next() {
        Some(i) => Some(init(cx, i)?),
        None => None,
    };
    Ok(Horizon::Free {
        name,
        bounds,
        init,
        span,
    })
}

fn decl(cx: &Ctx, p: P<'_>) -> R<Decl> {
    let span = cx.span(&p);
    let mut it = cx.children(p);
    let kind_pair = cx.next(&mut it, span, "declaration kind")?;
    let kind = match kind_pair.as_str().trim() {
        "state" => DeclKind::State,
        "control" => DeclKind::Control,
        _ => DeclKind::Var,
    };
    let name = ident(cx, cx.next(&mut it, span, "declaration name")?);
    let ty = ty(cx, cx.next(&mut it, span, "declaration type")?)?;
    let mut b = None;
    let mut guess = None;
    let mut at_nodes = None;
    for c in it {
        match c.as_rule() {
            Rule::at_nodes => at_nodes = Some(cx.span(&c)),
            Rule::bounds => b = Some(bounds(cx, c)?),
            _ => guess = Some(init(cx, c)?),
        }
    }
    Ok(Decl {
        kind,
        name,
        ty,
        at_nodes,
        bounds: b,
        init: guess,
        span,
    })
}

fn bounds(cx: &Ctx, p: P<'_>) -> R<Bounds> {
    let span = cx.span(&p);
    let mut it = cx.children(p);
    let lo = expr(cx, cx.next(&mut it, span, "lower bound")?)?.0;
    let hi = expr(cx, cx.next(&mut it, span, "upper bound")?)?.0;
    Ok(Bounds { lo, hi, span })
}

fn init(cx: &Ctx, p: P<'_>) -> R<Expr> {
    let span = cx.span(&p);
    let mut it = cx.children(p);
    Ok(expr(cx, cx.next(&mut it, span, "initial guess")?)?.0)
}

fn objective(cx: &Ctx, p: P<'_>) -> R<Objective> {
    let span = cx.span(&p);
    let mut it = cx.children(p);
    let inner = cx.next(&mut it, span, "objective")?;
    let kind = objective_kind(cx, inner)?;
    let then = match it.next() {
        None => None,
        Some(t) => {
            let tspan = cx.span(&t);
            let mut parts = cx.children(t);
            let kind = objective_kind(cx, cx.next(&mut parts, tspan, "second objective")?)?;
            let within = expr(cx, cx.next(&mut parts, tspan, "tolerance")?)?.0;
            Some(ThenStage {
                kind,
                within,
                span: tspan,
            })
        }
    };
    Ok(Objective { kind, then, span })
}

fn objective_kind(cx: &Ctx, inner: P<'_>) -> R<ObjectiveKind> {
    Ok(match inner.as_rule() {
        Rule::feasible => ObjectiveKind::Feasible,
        rule => {
            let ispan = cx.span(&inner);
            let mut e = cx.children(inner);
            let value = expr(cx, cx.next(&mut e, ispan, "objective expression")?)?.0;
            if rule == Rule::maximize {
                ObjectiveKind::Maximize(value)
            } else {
                ObjectiveKind::Minimize(value)
            }
        }
    })
}

fn constraint_block(cx: &Ctx, p: P<'_>) -> R<Vec<ConstraintStmt>> {
    cx.children(p).map(|c| constraint_stmt(cx, c)).collect()
}

fn constraint_stmt(cx: &Ctx, p: P<'_>) -> R<ConstraintStmt> {
    let span = cx.span(&p);
    Ok(match p.as_rule() {
        Rule::relation => ConstraintStmt::Relation(relation(cx, p)?),
        Rule::timed => {
            let mut it = cx.children(p);
            let t = cx.next(&mut it, span, "timing")?;
            let timing_span = cx.span(&t);
            let mut tit = cx.children(t);
            let which = cx.next(&mut tit, timing_span, "timing kind")?;
            let timing = match which.as_rule() {
                Rule::at_start => Timing::Start,
                Rule::at_end => Timing::End,
                Rule::always => Timing::Always,
                _ => {
                    let mut k = cx.children(which);
                    Timing::Index(expr(cx, cx.next(&mut k, timing_span, "mesh index")?)?.0)
                }
            };
            let body_pair = cx.next(&mut it, span, "timed body")?;
            let body = if body_pair.as_rule() == Rule::constraint_block {
                constraint_block(cx, body_pair)?
            } else {
                vec![constraint_stmt(cx, body_pair)?]
            };
            ConstraintStmt::Timed {
                timing,
                timing_span,
                body,
                span,
            }
        }
        Rule::for_stmt => {
            let mut names = Vec::new();
            let mut iter = None;
            let mut body = Vec::new();
            for c in cx.children(p) {
                match c.as_rule() {
                    Rule::ident => names.push(ident(cx, c)),
                    Rule::range => {
                        let rspan = cx.span(&c);
                        let mut rit = cx.children(c);
                        let lo = expr(cx, cx.next(&mut rit, rspan, "range start")?)?.0;
                        let hi = expr(cx, cx.next(&mut rit, rspan, "range end")?)?.0;
                        iter = Some(ForIter::Range(lo, hi));
                    }
                    Rule::name_list => {
                        let list = cx
                            .children(c)
                            .map(|s| (string_value(&s), cx.span(&s)))
                            .collect();
                        iter = Some(ForIter::Names(list));
                    }
                    Rule::list_name => {
                        let mut li = cx.children(c);
                        let name = ident(cx, cx.next(&mut li, span, "list name")?);
                        iter = Some(ForIter::Named(name));
                    }
                    _ => body = constraint_block(cx, c)?,
                }
            }
            let iter = iter.ok_or_else(|| cx.broken(span, "loop range"))?;
            let mut names = names.into_iter();
            let first = names.next();
            let second = names.next();
            let (index, var) = match (&iter, second) {
                (ForIter::Range(..), None) => (first, None),
                (ForIter::Range(..), Some(extra)) => {
                    return Err(Box::new(Diagnostic::error(
                        extra.span,
                        "a loop over a range has one variable",
                    )
                    .with_label("extra loop variable")
                    .with_help(
                        "`for i, name in [...]` pairs an index with names; a range gives only `i`",
                    )));
                }
                (ForIter::Names(_) | ForIter::Named(_), None) => (None, first),
                (ForIter::Names(_) | ForIter::Named(_), Some(second)) => (first, Some(second)),
            };
            ConstraintStmt::For {
                index,
                var,
                iter,
                body,
                span,
            }
        }
        Rule::robust => ConstraintStmt::Robust(robust(cx, p)?),
        Rule::constraint_if => {
            ConstraintStmt::If(if_block(cx, p, Rule::constraint_if, constraint_stmt)?)
        }
        _ => return Err(cx.broken(span, "constraint")),
    })
}

fn robust(cx: &Ctx, p: P<'_>) -> R<Robust> {
    let span = cx.span(&p);
    let mut it = cx.children(p);
    let var = ident(cx, cx.next(&mut it, span, "disturbance name")?);
    let ty = ty(cx, cx.next(&mut it, span, "disturbance type")?)?;
    let set_pair = cx.next(&mut it, span, "uncertainty set")?;
    let sspan = cx.span(&set_pair);
    let mut sit = cx.children(set_pair);
    let set = ident(cx, cx.next(&mut sit, sspan, "set name")?);
    let mut set_args = Vec::new();
    for a in cx.children(cx.next(&mut sit, sspan, "set arguments")?) {
        set_args.push(expr(cx, a)?.0);
    }
    let mut recourse = Vec::new();
    let mut body = Vec::new();
    for c in it {
        match c.as_rule() {
            Rule::recourse => {
                for ri in cx.children(c) {
                    let rspan = cx.span(&ri);
                    let mut rit = cx.children(ri);
                    let target = ident(cx, cx.next(&mut rit, rspan, "recourse target")?);
                    let delta = expr(cx, cx.next(&mut rit, rspan, "recourse gain")?)?.0;
                    recourse.push(Recourse {
                        target,
                        delta,
                        span: rspan,
                    });
                }
            }
            _ => body = constraint_block(cx, c)?,
        }
    }
    Ok(Robust {
        var,
        ty,
        set,
        set_args,
        set_span: sspan,
        recourse,
        body,
        span,
    })
}

fn relation(cx: &Ctx, p: P<'_>) -> R<Relation> {
    let span = cx.span(&p);
    let mut it = cx.children(p);
    let first = expr(cx, cx.next(&mut it, span, "relation")?)?.0;
    let mut rest = Vec::new();
    while let Some(op) = it.next() {
        let op_span = cx.span(&op);
        let rel = match op.as_str() {
            "==" => RelOp::Eq,
            "<=" => RelOp::Le,
            _ => RelOp::Ge,
        };
        let rhs = expr(cx, cx.next(&mut it, span, "relation right side")?)?.0;
        rest.push((rel, op_span, rhs));
    }
    Ok(Relation { first, rest, span })
}

// ---------------------------------------------------------------- expressions

/// An expression with its depth (the longest chain of nested nodes).
type Deep = (Expr, u32);

fn too_deep(span: Span) -> Box<Diagnostic> {
    Box::new(
        Diagnostic::error(
            span,
            format!(
                "expression nested more than {} levels deep",
                super::MAX_EXPR_DEPTH
            ),
        )
        .with_label("this expression is too deep")
        .with_help("split it with `let` bindings or a function"),
    )
}

fn combine(kind: ExprKind, span: Span, depth: u32) -> R<Deep> {
    if depth > super::MAX_EXPR_DEPTH {
        return Err(too_deep(span));
    }
    Ok((Expr::new(kind, span), depth))
}

fn binop(op: &str) -> BinOp {
    match op {
        "+" => BinOp::Add,
        "-" => BinOp::Sub,
        "*" => BinOp::Mul,
        "/" => BinOp::Div,
        ".*" => BinOp::ElemMul,
        "./" => BinOp::ElemDiv,
        _ => BinOp::Pow,
    }
}

/// `expr` and `term`: left-associative chains. A sum too long to fold from the left within
/// [`super::MAX_EXPR_DEPTH`] (a generated model's 300 terms) is folded as a balanced tree
/// of `+` instead, each `- b` as `+ (-b)` (exact in floating point), so its depth is
/// logarithmic; shorter chains keep the left-to-right order of their additions.
fn left_chain(cx: &Ctx, p: P<'_>, operand: fn(&Ctx, P<'_>) -> R<Deep>) -> R<Deep> {
    let span = cx.span(&p);
    let mut it = cx.children(p);
    let first = operand(cx, cx.next(&mut it, span, "operand")?)?;
    let mut rest = Vec::new();
    while let Some(op) = it.next() {
        let op = binop(op.as_str());
        rest.push((op, operand(cx, cx.next(&mut it, span, "right operand")?)?));
    }
    // the depth the left fold would reach
    let left = rest.iter().fold(first.1, |d, (_, (_, rd))| d.max(*rd) + 1);
    let sum = rest
        .iter()
        .all(|(op, _)| matches!(op, BinOp::Add | BinOp::Sub));
    if sum && left > super::MAX_EXPR_DEPTH {
        return balanced_sum(first, rest);
    }
    let (mut acc, mut depth) = first;
    for (op, (rhs, rd)) in rest {
        let s = acc.span.to(rhs.span);
        let d = depth.max(rd) + 1;
        (acc, depth) = combine(ExprKind::Binary(op, Box::new(acc), Box::new(rhs)), s, d)?;
    }
    Ok((acc, depth))
}

/// `first (+|-) rest...` as a balanced tree of `+` over the signed terms.
fn balanced_sum(first: Deep, rest: Vec<(BinOp, Deep)>) -> R<Deep> {
    let mut terms = vec![first];
    for (op, (e, d)) in rest {
        terms.push(if op == BinOp::Sub {
            let s = e.span;
            combine(ExprKind::Neg(Box::new(e)), s, d + 1)?
        } else {
            (e, d)
        });
    }
    while terms.len() > 1 {
        let mut next = Vec::with_capacity(terms.len().div_ceil(2));
        let mut pairs = terms.into_iter();
        while let Some((a, da)) = pairs.next() {
            next.push(match pairs.next() {
                Some((b, db)) => {
                    let s = a.span.to(b.span);
                    combine(
                        ExprKind::Binary(BinOp::Add, Box::new(a), Box::new(b)),
                        s,
                        da.max(db) + 1,
                    )?
                }
                None => (a, da),
            });
        }
        terms = next;
    }
    Ok(terms.pop().expect("a sum has a first term"))
}

fn expr(cx: &Ctx, p: P<'_>) -> R<Deep> {
    left_chain(cx, p, term)
}

fn term(cx: &Ctx, p: P<'_>) -> R<Deep> {
    left_chain(cx, p, unary)
}

/// `neg* power`: the minus signs wrap the operand from the inside out.
fn unary(cx: &Ctx, p: P<'_>) -> R<Deep> {
    let span = cx.span(&p);
    let mut negs = Vec::new();
    let mut operand = None;
    for c in cx.children(p) {
        match c.as_rule() {
            Rule::neg => negs.push(cx.span(&c)),
            _ => operand = Some(power(cx, c)?),
        }
    }
    let (mut e, mut depth) = operand.ok_or_else(|| cx.broken(span, "unary operand"))?;
    for neg_span in negs.into_iter().rev() {
        let s = neg_span.to(e.span);
        (e, depth) = combine(ExprKind::Neg(Box::new(e)), s, depth + 1)?;
    }
    Ok((e, depth))
}

/// `postfix (^ neg* postfix)*`, folded from the right: `a^b^c` is `a^(b^c)`.
fn power(cx: &Ctx, p: P<'_>) -> R<Deep> {
    let span = cx.span(&p);
    // Each operand with the minus signs written before it (only exponents have them).
    let mut operands: Vec<(Vec<Span>, Deep)> = Vec::new();
    let mut pending_negs = Vec::new();
    for c in cx.children(p) {
        match c.as_rule() {
            Rule::pow_op => {}
            Rule::neg => pending_negs.push(cx.span(&c)),
            _ => operands.push((std::mem::take(&mut pending_negs), postfix(cx, c)?)),
        }
    }
    let mut acc: Option<Deep> = None;
    while let Some((negs, (mut e, mut depth))) = operands.pop() {
        for neg_span in negs.into_iter().rev() {
            let s = neg_span.to(e.span);
            (e, depth) = combine(ExprKind::Neg(Box::new(e)), s, depth + 1)?;
        }
        acc = Some(match acc {
            None => (e, depth),
            Some((exp, ed)) => {
                let s = e.span.to(exp.span);
                let d = depth.max(ed) + 1;
                combine(
                    ExprKind::Binary(BinOp::Pow, Box::new(e), Box::new(exp)),
                    s,
                    d,
                )?
            }
        });
    }
    acc.ok_or_else(|| cx.broken(span, "power operand"))
}

fn postfix(cx: &Ctx, p: P<'_>) -> R<Deep> {
    let span = cx.span(&p);
    let mut it = cx.children(p);
    let (mut e, mut depth) = primary(cx, cx.next(&mut it, span, "primary")?)?;
    for op in it {
        let s = e.span.to(cx.span(&op));
        match op.as_rule() {
            Rule::transpose => {
                (e, depth) = combine(ExprKind::Transpose(Box::new(e)), s, depth + 1)?;
            }
            _ => {
                let mut args = Vec::new();
                let mut d = depth;
                for a in cx.children(op) {
                    let (arg, ad) = index_arg(cx, a)?;
                    d = d.max(ad);
                    args.push(arg);
                }
                (e, depth) = combine(ExprKind::Index(Box::new(e), args), s, d + 1)?;
            }
        }
    }
    Ok((e, depth))
}

fn index_arg(cx: &Ctx, p: P<'_>) -> R<(IndexArg, u32)> {
    if p.as_rule() == Rule::range {
        let span = cx.span(&p);
        let mut it = cx.children(p);
        let (lo, ld) = expr(cx, cx.next(&mut it, span, "range start")?)?;
        let (hi, hd) = expr(cx, cx.next(&mut it, span, "range end")?)?;
        return Ok((IndexArg::Range(lo, hi, span), ld.max(hd)));
    }
    let (e, d) = expr(cx, p)?;
    Ok((IndexArg::At(e), d))
}

fn primary(cx: &Ctx, p: P<'_>) -> R<Deep> {
    let span = cx.span(&p);
    match p.as_rule() {
        Rule::if_expr => {
            let mut it = cx.children(p);
            let condition = condition(cx, cx.next(&mut it, span, "if condition")?)?;
            let (then, a) = expr(cx, cx.next(&mut it, span, "if branch")?)?;
            let next = cx.next(&mut it, span, "else branch")?;
            let (otherwise, b) = if next.as_rule() == Rule::if_expr {
                primary(cx, next)?
            } else {
                expr(cx, next)?
            };
            let kind = ExprKind::If {
                condition,
                then: Box::new(then),
                otherwise: Box::new(otherwise),
            };
            combine(kind, span, a.max(b) + 1)
        }
        Rule::number => number(cx, p),
        Rule::string => Ok((Expr::new(ExprKind::Str(string_value(&p)), span), 1)),
        Rule::path => Ok((Expr::new(ExprKind::Path(std_path(cx, p)), span), 1)),
        Rule::paren => {
            let mut it = cx.children(p);
            let (mut e, d) = expr(cx, cx.next(&mut it, span, "parenthesised expression")?)?;
            // The parentheses belong to the span: carets then cover what the user wrote.
            e.span = span;
            Ok((e, d))
        }
        Rule::call => {
            let mut it = cx.children(p);
            let callee = std_path(cx, cx.next(&mut it, span, "callee")?);
            let mut args = Vec::new();
            let mut depth = 0;
            if let Some(a) = it.next() {
                for arg in cx.children(a) {
                    let (e, d) = expr(cx, arg)?;
                    depth = depth.max(d);
                    args.push(e);
                }
            }
            combine(ExprKind::Call { callee, args }, span, depth + 1)
        }
        Rule::matrix => {
            let mut rows = Vec::new();
            let mut is_matrix = false;
            let mut depth = 0;
            for r in cx.children(p) {
                if r.as_rule() == Rule::row_end {
                    is_matrix = true;
                    continue;
                }
                let mut row = Vec::new();
                for e in cx.children(r) {
                    let (e, d) = expr(cx, e)?;
                    depth = depth.max(d);
                    row.push(e);
                }
                rows.push(row);
            }
            is_matrix |= rows.len() > 1;
            combine(ExprKind::Matrix { rows, is_matrix }, span, depth + 1)
        }
        _ => Err(cx.broken(span, "primary")),
    }
}

fn number(cx: &Ctx, p: P<'_>) -> R<Deep> {
    let span = cx.span(&p);
    let value: f64 = p
        .as_str()
        .parse()
        .map_err(|_| Box::new(Diagnostic::error(span, "malformed number")))?;
    if !value.is_finite() {
        return Err(Box::new(
            Diagnostic::error(span, "number is too large for a 64-bit float")
                .with_label("overflows to infinity")
                .with_help("write `inf` for an infinite bound"),
        ));
    }
    Ok((Expr::new(ExprKind::Number(value), span), 1))
}
