//! Constraints: timings, relations and chains, `for` loops (unrolled), robust blocks with
//! their sets and recourse (their degrees in the disturbance are checked in `robust.rs`).

use super::ir::*;
use super::scope::{Place, Sym};
use super::sets;
use super::{Checker, cases};
use crate::diagnostics::{Diagnostic, Span};
use crate::syntax::ast;

/// `for` loops may generate at most this many iterations in one problem.
pub(super) const MAX_UNROLLED: usize = 100_000;

/// The timing in force for a group of constraints, with where it was written.
#[derive(Clone, Copy)]
pub(super) struct TimingCtx {
    pub(super) timing: Timing,
    pub(super) span: Span,
}

impl Checker<'_> {
    #[allow(clippy::too_many_arguments)]
    pub(super) fn constraint_stmt(
        &mut self,
        c: &ast::ConstraintStmt,
        timing: Option<TimingCtx>,
        robust_span: Option<Span>,
        n: Option<usize>,
        budget: &mut usize,
        out: &mut Vec<Constraint>,
        robust_out: &mut Vec<RobustBlock>,
    ) {
        match c {
            ast::ConstraintStmt::If(b) => {
                let chosen = match self.choices.decide(&b.condition) {
                    Ok(true) => {
                        let mut seen = self.choices.mentioned.borrow_mut();
                        cases::mentioned_in_constraints(&b.otherwise, &mut seen);
                        &b.then
                    }
                    Ok(false) => {
                        let mut seen = self.choices.mentioned.borrow_mut();
                        cases::mentioned_in_constraints(&b.then, &mut seen);
                        &b.otherwise
                    }
                    Err(d) => {
                        self.error(*d);
                        return;
                    }
                };
                for s in chosen {
                    self.constraint_stmt(s, timing, robust_span, n, budget, out, robust_out);
                }
            }
            ast::ConstraintStmt::Relation(rel) => {
                if timing.is_none() && robust_span.is_none() {
                    self.error(
                        Diagnostic::error(rel.span, "this constraint has no timing")
                            .with_label("when must it hold?")
                            .with_help("write `always: ...`, `at start: ...`, `at end: ...` or `at K: ...` (K a mesh index)"),
                    );
                    return;
                }
                let place = if robust_span.is_some() {
                    Place::Dynamics
                } else {
                    Place::Stage
                };
                let t = timing.map_or(Timing::Always, |t| t.timing);
                if let Some(con) = self.constraint(rel, t, timing.map(|t| t.span), place, n) {
                    out.push(con);
                }
            }
            ast::ConstraintStmt::Timed {
                timing: t,
                timing_span,
                body,
                ..
            } => {
                if let Some(outer) = timing {
                    self.error(
                        Diagnostic::error(*timing_span, "timings cannot be nested")
                            .with_label("inner timing")
                            .with_secondary(outer.span, "already inside this timing"),
                    );
                    return;
                }
                if let Some(rs) = robust_span {
                    self.error(
                        Diagnostic::error(*timing_span, "constraints of a robust block hold at every interval; they take no timing")
                            .with_label("timing inside a robust block")
                            .with_secondary(rs, "robust block here"),
                    );
                    return;
                }
                let Some(timing) = self.timing(t, *timing_span, n) else {
                    return;
                };
                let ctx = TimingCtx {
                    timing,
                    span: *timing_span,
                };
                for s in body {
                    self.constraint_stmt(s, Some(ctx), robust_span, n, budget, out, robust_out);
                }
            }
            ast::ConstraintStmt::For {
                index,
                var,
                iter,
                body,
                span,
            } => {
                let (count, names, range_span) = match iter {
                    ast::ForIter::Range(lo, hi) => {
                        let lo_v = self.const_int(lo, "a loop start");
                        let hi_v = self.const_int(hi, "a loop end");
                        let (Some(a), Some(b)) = (lo_v, hi_v) else {
                            return;
                        };
                        if b < a {
                            self.error(
                                Diagnostic::error(
                                    lo.span.to(hi.span),
                                    format!("the loop range {a}..{b} runs backwards"),
                                )
                                .with_label("end before start"),
                            );
                            return;
                        }
                        ((a, b), None, lo.span.to(hi.span))
                    }
                    ast::ForIter::Names(list) => {
                        let span = list
                            .first()
                            .map_or(*span, |f| f.1.to(list[list.len() - 1].1));
                        ((0, list.len()), Some(list.clone()), span)
                    }
                    ast::ForIter::Named(id) => match self.lookup(id, Place::Constant) {
                        Some(Sym::Frames(list)) => ((0, list.len()), Some(list), id.span),
                        found => {
                            if found.is_none() {
                                self.unknown_name(id, Place::Constant);
                            } else {
                                self.error(
                                    Diagnostic::error(id.span, format!("`{}` is not a list of frame names", id.name))
                                        .with_label("a loop runs over a range or frame names")
                                        .with_help("write `for i in 0..n`, `for foot in [\"LF_FOOT\", \"RF_FOOT\"]` or name a `const feet = [\"LF_FOOT\", \"RF_FOOT\"]`"),
                                );
                            }
                            return;
                        }
                    },
                };
                let (a, b) = count;
                if b - a > *budget {
                    self.error(
                        Diagnostic::error(*span, format!("`for` loops may unroll at most {MAX_UNROLLED} iterations in a problem"))
                            .with_label("too many iterations"),
                    );
                    return;
                }
                *budget -= b - a;
                if b == a {
                    self.diags.push(
                        Diagnostic::warning(range_span, "this loop runs zero times")
                            .with_label("empty range"),
                    );
                }
                for i in a..b {
                    let mut declared = 0;
                    if let Some(ix) = index {
                        if !self.declare_local(ix, Sym::Loop(i as f64)) {
                            break;
                        }
                        self.used.insert(ix.span);
                        declared += 1;
                    }
                    if let (Some(v), Some(list)) = (var, &names) {
                        if !self.declare_local(v, Sym::Frame(list[i].0.clone(), list[i].1)) {
                            self.locals.truncate(self.locals.len() - declared);
                            break;
                        }
                        self.used.insert(v.span);
                        declared += 1;
                    }
                    for s in body {
                        self.constraint_stmt(s, timing, robust_span, n, budget, out, robust_out);
                    }
                    self.locals.truncate(self.locals.len() - declared);
                }
            }
            ast::ConstraintStmt::Robust(r) => {
                if let Some(outer) = robust_span {
                    self.error(
                        Diagnostic::error(r.span, "robust blocks cannot be nested")
                            .with_label("inner robust block")
                            .with_secondary(outer, "outer robust block"),
                    );
                    return;
                }
                if let Some(t) = timing {
                    self.error(
                        Diagnostic::error(
                            r.span,
                            "a robust block holds at every interval; it cannot be timed",
                        )
                        .with_label("robust block inside a timing")
                        .with_secondary(t.span, "timing here"),
                    );
                    return;
                }
                if let Some(block) = self.robust(r, n, budget, robust_out) {
                    robust_out.push(block);
                }
            }
        }
    }

    pub(super) fn timing(
        &mut self,
        t: &ast::Timing,
        span: Span,
        n: Option<usize>,
    ) -> Option<Timing> {
        Some(match t {
            ast::Timing::Start => Timing::Start,
            ast::Timing::End => Timing::End,
            ast::Timing::Always => Timing::Always,
            ast::Timing::Index(e) => {
                let k = self.const_int(e, "a mesh index")?;
                if let Some(n) = n {
                    if k > n {
                        self.error(
                            Diagnostic::error(
                                e.span,
                                format!("mesh index {k} is beyond the last mesh point {n}"),
                            )
                            .with_label("out of range")
                            .with_secondary(span, "in this timing")
                            .with_note(format!("with `mesh {n}` the mesh points are 0..={n}")),
                        );
                        return None;
                    }
                    if k == n {
                        return Some(Timing::End);
                    }
                }
                if k == 0 { Timing::Start } else { Timing::At(k) }
            }
        })
    }

    pub(super) fn constraint(
        &mut self,
        rel: &ast::Relation,
        timing: Timing,
        timing_span: Option<Span>,
        place: Place,
        n: Option<usize>,
    ) -> Option<Constraint> {
        let first = self.expr(&rel.first, place);
        let mut rest = Vec::new();
        let mut ok = first.is_some();
        for (op, _, e) in &rel.rest {
            match self.expr(e, place) {
                Some(x) => rest.push((*op, x)),
                None => ok = false,
            }
        }
        if !ok {
            return None;
        }
        let first = first?;
        let kind = match rest.len() {
            1 => {
                let (op, rhs) = rest.pop()?;
                ConstraintKind::Compare {
                    lhs: first,
                    op,
                    rhs,
                }
            }
            _ => {
                let (op1, mid) = rest.remove(0);
                let (op2, last) = rest.remove(0);
                match (op1, op2) {
                    (RelOp::Le, RelOp::Le) => ConstraintKind::Between {
                        lower: first,
                        body: mid,
                        upper: last,
                    },
                    (RelOp::Ge, RelOp::Ge) => ConstraintKind::Between {
                        lower: last,
                        body: mid,
                        upper: first,
                    },
                    _ => {
                        self.error(
                            Diagnostic::error(
                                rel.span,
                                format!("cannot chain `{}` with `{}`", op1.symbol(), op2.symbol()),
                            )
                            .with_label("unsupported chain")
                            .with_help(
                                "a chained constraint is `lo <= e <= hi` or `hi >= e >= lo`",
                            ),
                        );
                        return None;
                    }
                }
            }
        };
        if !self.infinite_bounds(&kind) {
            return None;
        }
        let sides: Vec<&Expr> = match &kind {
            ConstraintKind::Compare { lhs, rhs, .. } => vec![lhs, rhs],
            ConstraintKind::Between { lower, body, upper } => vec![lower, body, upper],
        };
        let big = sides
            .iter()
            .map(|e| e.shape)
            .max_by_key(|s| s.len())
            .unwrap_or(Shape::SCALAR);
        for (i, a) in sides.iter().enumerate() {
            for b in &sides[i + 1..] {
                if a.shape != b.shape && !a.shape.is_scalar() && !b.shape.is_scalar() {
                    let d = self.relation_mismatch(a, b, rel.span);
                    self.error(d);
                    return None;
                }
            }
        }
        let uses = sides.iter().fold(Uses::NONE, |u, e| u | e.uses);
        let decisions = Uses(
            Uses::STATE.0
                | Uses::CONTROL.0
                | Uses::NODE_CONTROL.0
                | Uses::VAR.0
                | Uses::DISTURBANCE.0,
        );
        if !uses.has(decisions) {
            self.error(
                Diagnostic::error(rel.span, "this constraint involves no decision variable")
                    .with_label("nothing to decide here")
                    .with_help("constraints restrict states, controls or vars"),
            );
            return None;
        }
        let at_last = match timing {
            Timing::End => true,
            Timing::At(k) => Some(k) == n,
            _ => false,
        };
        if at_last && uses.has(Uses::CONTROL) {
            let (what, span) = sides
                .iter()
                .find_map(|e| self.find_control(e))
                .unwrap_or_default();
            let mut d = Diagnostic::error(span, format!("{what} does not exist at the last mesh point"))
                .with_label("used at the last mesh point")
                .with_note("controls are defined on the N intervals (mesh points 0..N-1), states on all N + 1 points")
                .with_help("constrain a state at the end, or the control at `at K` with K < N");
            if let Some(ts) = timing_span {
                d = d.with_secondary(ts, "the constraint holds here");
            }
            self.error(d);
            return None;
        }
        Some(Constraint {
            timing,
            kind,
            rows: big.len(),
            uses,
            span: rel.span,
        })
    }

    /// Checks the constant sides of a constraint for infinite entries (`inf`, a `1/0`, a
    /// parameter set to `inf`). An equality with one, or a bound from the side that
    /// excludes everything (`e >= inf`, `e <= -inf`), can never hold: an error, since the
    /// row would otherwise go to the solver without a finite bound and be dropped as free.
    /// A bound that excludes nothing (`e <= inf`) is a warning. False after an error.
    fn infinite_bounds(&mut self, kind: &ConstraintKind) -> bool {
        // (side, the sign of infinity that bounds nothing: 0 for an equality)
        let sides: Vec<(&Expr, f64)> = match kind {
            ConstraintKind::Compare { lhs, op, rhs } => {
                let free = match op {
                    RelOp::Eq => 0.0,
                    RelOp::Le => 1.0,
                    RelOp::Ge => -1.0,
                };
                vec![(rhs, free), (lhs, -free)]
            }
            ConstraintKind::Between { lower, upper, .. } => vec![(lower, -1.0), (upper, 1.0)],
        };
        let mut ok = true;
        for (side, free) in sides {
            let Some(value) = side.as_const() else {
                continue;
            };
            let entry = |i: usize| {
                if value.data.len() > 1 {
                    format!(" at entry {i}")
                } else {
                    String::new()
                }
            };
            // an entry that can never hold is an error, whatever the other entries are
            if let Some((i, &x)) = value
                .data
                .iter()
                .enumerate()
                .find(|(_, x)| x.is_infinite() && x.signum() != free)
            {
                let shown = if x > 0.0 { "inf" } else { "-inf" };
                let why = if free == 0.0 {
                    "no finite value equals an infinite side"
                } else {
                    "no finite value lies beyond an infinite bound"
                };
                self.error(
                    Diagnostic::error(
                        side.span,
                        format!("this constraint can never hold: its bound is {shown}{}", entry(i)),
                    )
                    .with_label(format!("{shown} here"))
                    .with_note(why)
                    .with_help("check the parameters and constants this side is made of (a `--set` value, a division by zero)"),
                );
                ok = false;
            } else if value.data.iter().all(|x| x.is_infinite()) {
                let shown = if free > 0.0 { "inf" } else { "-inf" };
                self.diags.push(
                    Diagnostic::warning(
                        side.span,
                        format!("this bound is {shown}, so it bounds nothing"),
                    )
                    .with_label(format!("{shown} here"))
                    .with_help("leave the constraint out, or give it a finite bound"),
                );
            }
        }
        ok
    }

    pub(super) fn robust(
        &mut self,
        r: &ast::Robust,
        n: Option<usize>,
        budget: &mut usize,
        robust_out: &mut Vec<RobustBlock>,
    ) -> Option<RobustBlock> {
        // Every part is checked even when an earlier one failed, so that all errors are
        // reported together and the names used here are not reported as unused.
        let shape = self.shape_of(&r.ty);
        let args: Vec<Option<Expr>> = r
            .set_args
            .iter()
            .map(|a| self.expr(a, Place::Stage))
            .collect();
        let set = self.uncertainty_set(r, shape, &args);
        let declared = match shape {
            Some(s) => self.declare_local(&r.var, Sym::Disturbance(s)),
            None => false,
        };
        self.used.insert(r.var.span);
        let mut recourse = Vec::new();
        let mut ok = set.is_some() && declared;
        for rc in &r.recourse {
            match self.recourse(rc) {
                Some(x) => recourse.push(x),
                None => ok = false,
            }
        }
        let mut constraints = Vec::new();
        for s in &r.body {
            self.constraint_stmt(
                s,
                None,
                Some(r.span),
                n,
                budget,
                &mut constraints,
                robust_out,
            );
        }
        if declared {
            self.locals.pop();
        }
        if !ok {
            return None;
        }
        Some(RobustBlock {
            disturbance: r.var.name.clone(),
            shape: shape?,
            set: set?,
            recourse,
            constraints,
            gains: Vec::new(),
            scaled: false,
            eps: ROBUST_EPS,
            span: r.span,
        })
    }

    /// The set of a robust block from the set table, its arguments checked.
    fn uncertainty_set(
        &mut self,
        r: &ast::Robust,
        shape: Option<Shape>,
        args: &[Option<Expr>],
    ) -> Option<UncertaintySet> {
        let Some(def) = sets::lookup(&r.set.name) else {
            let known: Vec<String> = sets::SETS
                .iter()
                .map(|s| format!("`{}` ({})", s.syntax, s.meaning))
                .collect();
            let mut d = Diagnostic::error(
                r.set.span,
                format!("unknown uncertainty set `{}`", r.set.name),
            )
            .with_label("not a set");
            if let Some(help) = super::did_you_mean(&r.set.name, sets::SETS.iter().map(|s| s.name))
            {
                d = d.with_help(help);
            }
            self.error(d.with_note(format!("the sets are {}", known.join(", "))));
            return None;
        };
        if args.len() != def.arity() {
            self.error(
                Diagnostic::error(
                    r.set_span,
                    format!(
                        "`{}` takes {} argument{} ({}), found {}",
                        def.name,
                        def.arity(),
                        if def.arity() == 1 { "" } else { "s" },
                        def.arguments(),
                        args.len()
                    ),
                )
                .with_label(format!("write `{}`", def.syntax)),
            );
            return None;
        }
        let radius = args[0].clone()?;
        if !radius.shape.is_scalar() {
            self.error(
                Diagnostic::error(
                    radius.span,
                    format!("the radius of a set is a scalar, found {}", radius.shape),
                )
                .with_label("not a scalar"),
            );
            return None;
        }
        if let Some(v) = radius.as_const().and_then(Value::as_scalar)
            && !(v >= 0.0 && v.is_finite())
        {
            self.error(
                Diagnostic::error(
                    radius.span,
                    format!("the radius must be finite and >= 0, found {v}"),
                )
                .with_label(if v < 0.0 {
                    "negative radius"
                } else if v.is_nan() {
                    "not a number"
                } else {
                    "infinite radius"
                }),
            );
            return None;
        }
        let shape = shape?;
        if !shape.is_vec() {
            self.error(
                Diagnostic::error(
                    r.ty.span,
                    format!("a disturbance is a vector or a real, not {shape}"),
                )
                .with_label("not a vector"),
            );
            return None;
        }
        let extra = match args.get(1) {
            Some(a) => {
                let a = a.clone()?;
                match a.as_const() {
                    Some(v) => Some(v.clone()),
                    None => {
                        self.error(
                            Diagnostic::error(
                                a.span,
                                format!("the second argument of `{}` must be a constant", def.name),
                            )
                            .with_label("depends on decisions or time"),
                        );
                        return None;
                    }
                }
            }
            None => None,
        };
        // The embedding has a row per disturbance entry (the identity for a ball or box),
        // so the disturbance's size is limited by the square of its entries.
        let nf = shape.len();
        if nf.checked_mul(nf).is_none_or(|n| n > super::MAX_ENTRIES) {
            let most = super::MAX_ENTRIES.isqrt();
            self.error(
                Diagnostic::error(
                    r.ty.span,
                    format!(
                        "a disturbance has at most {} entries, found {}",
                        super::expr::thousands(most),
                        super::expr::thousands(nf)
                    ),
                )
                .with_label("too many entries")
                .with_note(format!(
                    "its set's matrix E has a row and a column per entry, and a value at most {} entries",
                    super::expr::thousands(super::MAX_ENTRIES)
                )),
            );
            return None;
        }
        let embedding = match def.embedding(shape.len(), extra.as_ref()) {
            Ok(e) => e,
            Err(message) => {
                let span = args
                    .get(1)
                    .and_then(|a| a.as_ref())
                    .map_or(r.set_span, |a| a.span);
                self.error(
                    Diagnostic::error(span, message).with_label(format!("in `{}`", def.syntax)),
                );
                return None;
            }
        };
        Some(UncertaintySet {
            def,
            radius,
            embedding,
            span: r.set_span,
        })
    }

    pub(super) fn recourse(&mut self, rc: &ast::Recourse) -> Option<Recourse> {
        // The gain expression first, so that its names count as used whatever the target.
        let delta = self.expr(&rc.delta, Place::Stage);
        let target = match self.lookup(&rc.target, Place::Stage) {
            Some(Sym::Control(id)) => id,
            Some(Sym::NodeControl(_)) => {
                self.error(
                    Diagnostic::error(
                        rc.target.span,
                        format!(
                            "recourse acts on piecewise-constant controls; `{}` is a node control",
                            rc.target.name
                        ),
                    )
                    .with_label("declared `at nodes`")
                    .with_note(
                        "a robust block holds on each interval, with one recourse per interval",
                    )
                    .with_help(format!("declare `{}` without `at nodes`", rc.target.name)),
                );
                return None;
            }
            Some(other) => {
                self.error(
                    Diagnostic::error(
                        rc.target.span,
                        format!(
                            "recourse acts on controls; `{}` is a {}",
                            rc.target.name,
                            other.kind_word()
                        ),
                    )
                    .with_label("not a control"),
                );
                return None;
            }
            None => {
                self.unknown_name(&rc.target, Place::Stage);
                return None;
            }
        };
        let delta = delta?;
        let want = self.controls[target.0].shape;
        if delta.shape != want {
            self.error(
                Diagnostic::error(
                    delta.span,
                    format!(
                        "the recourse of `{}` is {}, but `{}` is {want}",
                        rc.target.name, delta.shape, rc.target.name
                    ),
                )
                .with_label(format!("this is {}", delta.shape)),
            );
            return None;
        }
        Some(Recourse {
            target,
            delta,
            span: rc.span,
        })
    }
}
