//! The rules of robust blocks that need the whole checked problem: the degrees of the
//! recourse and of each constraint in the disturbance (after the recourse is substituted),
//! the gains and where they may appear, and whether the gains are scaled by the radius.
//!
//! Degrees are those of polynomials in some base symbols, as a range `lo..=hi` over the
//! terms of an expression: `K * f + f` has degrees 1..=2 in `{K, f}`. An identically zero
//! expression has no terms (the identity of the range's union).

use std::cell::RefCell;
use std::collections::{HashMap, HashSet};

use super::ir::*;
use crate::diagnostics::{Diagnostic, Span};

/// The range of degrees of an expression's terms; `lo > hi` for no terms (zero).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
struct Degree {
    lo: u8,
    hi: u8,
}

impl Degree {
    const ZERO: Degree = Degree { lo: u8::MAX, hi: 0 };
    const CONSTANT: Degree = Degree { lo: 0, hi: 0 };
    const LINEAR: Degree = Degree { lo: 1, hi: 1 };

    fn is_zero(self) -> bool {
        self.lo > self.hi
    }

    fn union(self, other: Degree) -> Degree {
        Degree {
            lo: self.lo.min(other.lo),
            hi: self.hi.max(other.hi),
        }
    }

    fn product(self, other: Degree) -> Degree {
        if self.is_zero() || other.is_zero() {
            return Degree::ZERO;
        }
        Degree {
            lo: self.lo.saturating_add(other.lo),
            hi: self.hi.saturating_add(other.hi),
        }
    }

    /// Free of the base symbols (a constant or zero).
    fn is_constant(self) -> bool {
        self.hi == 0
    }
}

/// Degrees in the symbols for which `base` holds.
struct Degrees<'m> {
    model: &'m Model,
    base: &'m dyn Fn(&ExprKind) -> bool,
    /// The degrees of the problem's lets and of calls (by function and the degrees of
    /// the arguments) found so far: each is analysed once, however often it is named
    /// (lets or functions naming the one before twice would take exponential time).
    memo: RefCell<HashMap<Memo, Result<Degree, Span>>>,
}

#[derive(Debug, Clone, PartialEq, Eq, Hash)]
enum Memo {
    Let(usize),
    Call(usize, Vec<Degree>),
}

impl<'m> Degrees<'m> {
    fn new(model: &'m Model, base: &'m dyn Fn(&ExprKind) -> bool) -> Degrees<'m> {
        Degrees {
            model,
            base,
            memo: RefCell::new(HashMap::new()),
        }
    }

    fn memo(&self, key: Memo, find: impl FnOnce() -> Result<Degree, Span>) -> Result<Degree, Span> {
        if let Some(&d) = self.memo.borrow().get(&key) {
            return d;
        }
        let d = find();
        self.memo.borrow_mut().insert(key, d);
        d
    }
}

/// Degrees of a function's parameters and lets while its body is analysed.
struct Frame {
    params: Vec<Degree>,
    lets: Vec<Degree>,
}

impl Degrees<'_> {
    /// The span of the smallest sub-expression of `e` (of degree 2 or more) whose own
    /// parts are all of degree at most 1: where a product of two disturbed terms is.
    fn innermost_nonlinear(&self, e: &Expr) -> Span {
        let mut at = e;
        loop {
            let mut parts = Vec::new();
            super::expr::children(at, &mut parts);
            match parts
                .into_iter()
                .find(|p| !matches!(self.of(p, None), Ok(d) if d.hi <= 1))
            {
                Some(p) => at = p,
                None => return at.span,
            }
        }
    }

    /// The degree of `e`, or the span of a part that is not polynomial in the base.
    fn of(&self, e: &Expr, frame: Option<&Frame>) -> Result<Degree, Span> {
        if (self.base)(&e.kind) {
            return Ok(Degree::LINEAR);
        }
        let all = |xs: &[Expr]| -> Result<Degree, Span> {
            let mut d = Degree::ZERO;
            for x in xs {
                d = d.union(self.of(x, frame)?);
            }
            Ok(d)
        };
        // A function of its arguments that is not polynomial: only constant arguments.
        let opaque = |xs: &[Expr]| -> Result<Degree, Span> {
            if all(xs)?.is_constant() {
                Ok(Degree::CONSTANT)
            } else {
                Err(e.span)
            }
        };
        Ok(match &e.kind {
            ExprKind::Const(v) if v.data.iter().all(|&x| x == 0.0) => Degree::ZERO,
            ExprKind::Const(_)
            | ExprKind::State(_)
            | ExprKind::Control(_)
            | ExprKind::NodeControl(_)
            | ExprKind::Var(_)
            | ExprKind::Time
            | ExprKind::Der(_)
            | ExprKind::Disturbance => Degree::CONSTANT,
            ExprKind::Let(id) => self.memo(Memo::Let(id.0), || {
                self.of(&self.model.lets[id.0].value, None)
            })?,
            ExprKind::Param(i) => frame.map_or(Degree::CONSTANT, |f| f.params[*i]),
            ExprKind::FnLet(i) => frame.map_or(Degree::CONSTANT, |f| f.lets[*i]),
            ExprKind::Neg(x) | ExprKind::Transpose(x) => self.of(x, frame)?,
            ExprKind::Slice { base, .. } => self.of(base, frame)?,
            ExprKind::Binary(op, a, b) => {
                let (da, db) = (self.of(a, frame)?, self.of(b, frame)?);
                match op {
                    _ if da.is_constant() && db.is_constant() => Degree::CONSTANT,
                    BinOp::Add | BinOp::Sub => da.union(db),
                    BinOp::Mul | BinOp::ElemMul => da.product(db),
                    BinOp::Div | BinOp::ElemDiv if db == Degree::CONSTANT => da,
                    // A whole constant power: `f^1` is f, `f^0` a constant.
                    BinOp::Pow if db == Degree::CONSTANT || db == Degree::ZERO => {
                        match whole_power(b) {
                            Some(k) => (0..k).fold(Degree::CONSTANT, |d, _| d.product(da)),
                            None => return Err(e.span),
                        }
                    }
                    _ => return Err(e.span),
                }
            }
            ExprKind::Concat(xs) | ExprKind::Matrix { entries: xs, .. } => all(xs)?,
            ExprKind::Builtin(Builtin::Sum | Builtin::Diag, xs) => self.of(&xs[0], frame)?,
            // Linear in the right-hand side B of solve(A, B).
            ExprKind::Builtin(Builtin::Solve, xs) if self.of(&xs[0], frame)?.is_constant() => {
                self.of(&xs[1], frame)?
            }
            ExprKind::Builtin(Builtin::Dot | Builtin::Cross, xs) => {
                self.of(&xs[0], frame)?.product(self.of(&xs[1], frame)?)
            }
            ExprKind::Builtin(_, xs) | ExprKind::Robot { args: xs, .. } => opaque(xs)?,
            ExprKind::Unary(_, x) | ExprKind::Aggregate(_, x) => {
                opaque(std::slice::from_ref(x.as_ref()))?
            }
            ExprKind::Call(id, args) => {
                let mut params = Vec::with_capacity(args.len());
                for a in args {
                    params.push(self.of(a, frame)?);
                }
                let func = &self.model.functions[id.0];
                let inner = self.memo(Memo::Call(id.0, params.clone()), || {
                    let mut inner = Frame {
                        params,
                        lets: Vec::with_capacity(func.lets.len()),
                    };
                    for l in &func.lets {
                        inner.lets.push(self.of(l, Some(&inner))?);
                    }
                    self.of(&func.body, Some(&inner))
                });
                inner.map_err(|_| e.span)?
            }
        })
    }
}

/// The exponent of `x ^ k` when it is a constant whole number (at most 8: a higher power
/// of a disturbance term is nonlinear anyway).
fn whole_power(k: &Expr) -> Option<u32> {
    let v = k.as_const()?;
    let x = *v.data.first()?;
    (v.data.len() == 1 && x.fract() == 0.0 && (0.0..=8.0).contains(&x)).then_some(x as u32)
}

/// The decisions (controls and vars) that `e` mentions, through problem-level lets too.
fn decisions(model: &Model, e: &Expr, out: &mut Vec<(DecisionId, Span)>) {
    let mut stack = vec![e];
    // Each let once (its mentions are the same wherever it is named).
    let mut seen = HashSet::new();
    while let Some(x) = stack.pop() {
        match &x.kind {
            ExprKind::Control(id) => out.push((DecisionId::Control(*id), x.span)),
            ExprKind::Var(id) => out.push((DecisionId::Var(*id), x.span)),
            ExprKind::Let(id) => {
                if seen.insert(id.0) {
                    stack.push(&model.lets[id.0].value);
                }
            }
            _ => super::expr::children(x, &mut stack),
        }
    }
}

/// The first node control that `e` mentions, through problem-level lets too.
fn node_control(model: &Model, e: &Expr) -> Option<(NodeControlId, Span)> {
    let mut stack = vec![e];
    let mut seen = HashSet::new();
    while let Some(x) = stack.pop() {
        if !x.uses.has(Uses::NODE_CONTROL) {
            continue;
        }
        match &x.kind {
            ExprKind::NodeControl(id) => return Some((*id, x.span)),
            ExprKind::Let(id) => {
                if seen.insert(id.0) {
                    stack.push(&model.lets[id.0].value);
                }
            }
            _ => super::expr::children(x, &mut stack),
        }
    }
    None
}

/// Node controls have no place in a robust block: its rows hold on each interval with
/// that interval's controls and recourse (the paper's eq. 16-17), and `brace suf` checks
/// them from the same per-interval values.
fn refuse_node_controls(model: &Model, block: &RobustBlock) -> Option<Diagnostic> {
    let exprs = std::iter::once(&block.set.radius)
        .chain(block.recourse.iter().map(|rc| &rc.delta))
        .chain(block.constraints.iter().flat_map(sides));
    let (id, span) = exprs.into_iter().find_map(|e| node_control(model, e))?;
    let name = &model.node_controls[id.0].name;
    Some(
        Diagnostic::error(span, format!("node control `{name}` cannot appear in a robust block"))
            .with_label("a node control (declared `at nodes`)")
            .with_secondary(block.span, "in this robust block")
            .with_note("a robust block holds on each interval, with that interval's piecewise-constant controls")
            .with_help(format!("declare `{name}` without `at nodes` to use it here")),
    )
}

fn sides(c: &Constraint) -> Vec<&Expr> {
    match &c.kind {
        ConstraintKind::Compare { lhs, rhs, .. } => vec![lhs, rhs],
        ConstraintKind::Between { lower, body, upper } => vec![lower, body, upper],
    }
}

fn name_of(model: &Model, d: DecisionId) -> &str {
    match d {
        DecisionId::Control(id) => &model.controls[id.0].name,
        DecisionId::Var(id) => &model.vars[id.0].name,
    }
}

/// Checks the robust blocks of `model` and fills in their gains and scaling.
pub(super) fn check(model: &mut Model) -> Vec<Diagnostic> {
    let mut diags = Vec::new();
    let mut all_gains: Vec<(DecisionId, Span, usize)> = Vec::new();
    let mut results = Vec::with_capacity(model.robust.len());
    for (b, block) in model.robust.iter().enumerate() {
        let (gains, scaled) = check_block(model, block, &mut diags);
        all_gains.extend(gains.iter().map(|&(g, span)| (g, span, b)));
        results.push((gains.into_iter().map(|(g, _)| g).collect(), scaled));
    }
    check_gain_uses(model, &all_gains, &mut diags);
    for (block, (gains, scaled)) in model.robust.iter_mut().zip(results) {
        block.gains = gains;
        block.scaled = scaled;
    }
    diags
}

/// The gains of one block (first mention of each) and whether they are scaled; errors
/// go to `diags`.
fn check_block(
    model: &Model,
    block: &RobustBlock,
    diags: &mut Vec<Diagnostic>,
) -> (Vec<(DecisionId, Span)>, bool) {
    if let Some(d) = refuse_node_controls(model, block) {
        diags.push(d);
        return (Vec::new(), false);
    }
    let f = &block.disturbance;
    let radius = &block.set.radius;
    let scaled = radius
        .uses
        .has(Uses::STATE | Uses::CONTROL | Uses::VAR | Uses::DER);
    let mut targets: Vec<ControlId> = Vec::new();
    for rc in &block.recourse {
        if targets.contains(&rc.target) {
            diags.push(
                Diagnostic::error(
                    rc.span,
                    format!(
                        "`{}` has two recourse terms",
                        model.controls[rc.target.0].name
                    ),
                )
                .with_label("second recourse")
                .with_help("write one recourse per control, e.g. `u += K1 * f + K2 * f`"),
            );
        }
        targets.push(rc.target);
    }
    let is_target = |k: &ExprKind| matches!(k, ExprKind::Control(id) if targets.contains(id));
    let in_f_base = |k: &ExprKind| matches!(k, ExprKind::Disturbance);
    let in_f = Degrees::new(model, &in_f_base);
    let mut gains: Vec<(DecisionId, Span)> = Vec::new();
    let mut radius_decisions = Vec::new();
    decisions(model, radius, &mut radius_decisions);
    for rc in &block.recourse {
        let target = &model.controls[rc.target.0].name;
        match in_f.of(&rc.delta, None) {
            Ok(Degree::LINEAR) => {}
            Ok(_) => diags.push(
                Diagnostic::error(
                    rc.delta.span,
                    format!("the recourse of `{target}` must be linear in the disturbance `{f}`"),
                )
                .with_label(format!("not of the form `G * {f}`"))
                .with_help(format!(
                    "affine recourse is `{target} += K * {f}` with a gain K: every term holds `{f}` once"
                )),
            ),
            Err(span) => diags.push(
                Diagnostic::error(
                    span,
                    format!("the recourse of `{target}` must be linear in the disturbance `{f}`"),
                )
                .with_label(format!("nonlinear in `{f}`")),
            ),
        }
        let mut mentioned = Vec::new();
        decisions(model, &rc.delta, &mut mentioned);
        for (d, span) in mentioned {
            if let DecisionId::Control(id) = d
                && targets.contains(&id)
            {
                diags.push(
                    Diagnostic::error(
                        span,
                        format!(
                            "a recourse may not use the recourse target `{}`",
                            model.controls[id.0].name
                        ),
                    )
                    .with_label("a target of this block"),
                );
            } else if radius_decisions.iter().any(|(r, _)| *r == d) {
                diags.push(
                    Diagnostic::error(
                        span,
                        format!(
                            "the radius's decision `{}` cannot appear in a recourse",
                            name_of(model, d)
                        ),
                    )
                    .with_label("also in the radius")
                    .with_note("with a decision radius the compiler scales the gains by it"),
                );
            } else if !gains.iter().any(|(g, _)| *g == d) {
                gains.push((d, span));
            }
        }
    }
    // The radius is a function of nominal decisions only.
    let in_anything_base = |k: &ExprKind| {
        matches!(k, ExprKind::Disturbance)
            || is_target(k)
            || matches!(k, ExprKind::Control(id) if gains.iter().any(|(g, _)| *g == DecisionId::Control(*id)))
            || matches!(k, ExprKind::Var(id) if gains.iter().any(|(g, _)| *g == DecisionId::Var(*id)))
    };
    let in_anything = Degrees::new(model, &in_anything_base);
    if !matches!(in_anything.of(radius, None), Ok(d) if d.is_constant()) {
        diags.push(
            Diagnostic::error(
                radius.span,
                "the radius may not depend on the disturbance, a recourse target or a gain",
            )
            .with_label("here"),
        );
    }
    if scaled {
        let in_gains_base = |k: &ExprKind| match k {
            ExprKind::Control(id) => gains.iter().any(|(g, _)| *g == DecisionId::Control(*id)),
            ExprKind::Var(id) => gains.iter().any(|(g, _)| *g == DecisionId::Var(*id)),
            _ => false,
        };
        let in_gains = Degrees::new(model, &in_gains_base);
        for rc in &block.recourse {
            if !matches!(in_gains.of(&rc.delta, None), Ok(Degree::LINEAR)) {
                diags.push(
                    Diagnostic::error(
                        rc.delta.span,
                        "with a decision radius, every term of a recourse must be linear in a gain",
                    )
                    .with_label("a term without a gain, or with a gain twice")
                    .with_note(
                        "the compiler substitutes K = Kbar / radius (the paper's eq. 26-28), which needs the recourse linear in K",
                    ),
                );
            }
        }
        let radius_varies = radius.uses.has(Uses::CONTROL | Uses::STATE | Uses::DER);
        for &(g, span) in &gains {
            if let DecisionId::Var(id) = g
                && radius_varies
            {
                diags.push(
                    Diagnostic::error(
                        span,
                        format!(
                            "the gain `{}` is a var but the radius varies along the trajectory",
                            model.vars[id.0].name
                        ),
                    )
                    .with_label("a var: one value for all intervals")
                    .with_secondary(radius.span, "the radius changes per interval")
                    .with_help("declare the gain as a control, like the radius"),
                );
            }
            let decl = match g {
                DecisionId::Control(id) => &model.controls[id.0],
                DecisionId::Var(id) => &model.vars[id.0],
            };
            let bounded = decl
                .lower
                .data
                .iter()
                .chain(&decl.upper.data)
                .any(|x| x.is_finite());
            if bounded {
                diags.push(
                    Diagnostic::error(
                        decl.span,
                        format!(
                            "the gain `{}` cannot have bounds when the radius is a decision",
                            decl.name
                        ),
                    )
                    .with_label("bounded gain")
                    .with_note("its NLP entries hold radius * K; bound the rows it enters instead"),
                );
            }
        }
    }
    let after_recourse_base = |k: &ExprKind| matches!(k, ExprKind::Disturbance) || is_target(k);
    let after_recourse = Degrees::new(model, &after_recourse_base);
    let recourse_words: Vec<String> = block
        .recourse
        .iter()
        .map(|rc| format!("`{} += ...`", model.controls[rc.target.0].name))
        .collect();
    for c in &block.constraints {
        for side in sides(c) {
            let nonlinear = match after_recourse.of(side, None) {
                Ok(d) if d.hi <= 1 => None,
                Ok(_) => Some(after_recourse.innermost_nonlinear(side)),
                Err(span) => Some(span),
            };
            if let Some(span) = nonlinear {
                let mut d = Diagnostic::error(
                    span,
                    format!("a robust constraint must be affine in the disturbance `{f}`"),
                )
                .with_label(format!("nonlinear in `{f}`"));
                d = d.with_note(format!(
                    "the robust counterpart needs each row as a(x) + c(x)' {f}{}",
                    if recourse_words.is_empty() {
                        String::new()
                    } else {
                        format!(
                            ", after the recourse {} is substituted",
                            recourse_words.join(", ")
                        )
                    }
                ));
                diags.push(d);
                break;
            }
        }
    }
    (gains, scaled)
}

/// A gain may appear only in the recourse of its own block.
fn check_gain_uses(
    model: &Model,
    gains: &[(DecisionId, Span, usize)],
    diags: &mut Vec<Diagnostic>,
) {
    if gains.is_empty() {
        return;
    }
    let mut places: Vec<(&Expr, Option<usize>)> = Vec::new();
    for eq in &model.dynamics {
        places.push((&eq.lhs, None));
        places.push((&eq.rhs, None));
    }
    for c in &model.constraints {
        places.extend(sides(c).into_iter().map(|e| (e, None)));
    }
    if let Some(e) = &model.objective.expr {
        places.push((e, None));
    }
    for (b, block) in model.robust.iter().enumerate() {
        places.push((&block.set.radius, None));
        for c in &block.constraints {
            places.extend(sides(c).into_iter().map(|e| (e, None)));
        }
        for rc in &block.recourse {
            places.push((&rc.delta, Some(b)));
        }
    }
    let mut reported = HashSet::new();
    for (e, own_block) in places {
        let mut found = Vec::new();
        decisions(model, e, &mut found);
        for (d, span) in found {
            for &(g, gain_span, b) in gains {
                if g == d && own_block != Some(b) && reported.insert(span) {
                    diags.push(
                        Diagnostic::error(
                            span,
                            format!(
                                "the gain `{}` may appear only in its recourse",
                                name_of(model, g)
                            ),
                        )
                        .with_label("used outside the recourse")
                        .with_secondary(gain_span, "a gain of this recourse")
                        .with_note("a gain's meaning depends on the robust counterpart (it may be scaled by the radius or eliminated)"),
                    );
                }
            }
        }
    }
}
