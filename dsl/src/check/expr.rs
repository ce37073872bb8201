//! Checking of expressions: names resolved, shapes inferred, constants folded. Each
//! function returns `None` after reporting an error, so one mistake is reported once.

use super::ir::*;
use super::ops;
use super::robots;
use super::scope::{Place, Sym};
use super::{Checker, cases};
use crate::diagnostics::{Diagnostic, Span};
use crate::syntax::ast;

/// Names the language defines itself besides its functions ([`function_names`]).
const RESERVED_NAMES: &[&str] = &[
    "pi", "inf", "t", "der", "integral", "final", "linspace", "zeros", "ones", "eye", "len",
];

/// Every name the language defines itself; user declarations may not take them.
pub fn builtin_names() -> impl Iterator<Item = &'static str> {
    RESERVED_NAMES.iter().copied().chain(function_names())
}

pub fn is_builtin_name(name: &str) -> bool {
    builtin_names().any(|b| b == name)
}

impl Checker<'_> {
    /// Builds a node, folding it to a constant when it depends on nothing.
    pub(super) fn node(
        &mut self,
        kind: ExprKind,
        shape: Shape,
        uses: Uses,
        span: Span,
    ) -> Option<Expr> {
        if !self.fits(shape, span) {
            return None;
        }
        if let ExprKind::Binary(_, lhs, rhs) = &kind
            && !uses.is_constant()
            && let Some(c) = [lhs, rhs].into_iter().find(|c| {
                c.as_const()
                    .is_some_and(|v| v.data.iter().any(|x| x.is_infinite()))
            })
        {
            self.error(
                Diagnostic::error(c.span, "an infinite constant in an expression of the decision variables")
                    .with_label("infinite here")
                    .with_secondary(span, "this expression is then infinite or NaN wherever it is evaluated")
                    .with_help("`inf` belongs in bounds (`in [0, inf]`); check the parameters and constants here (a `--set` value, a division by zero)"),
            );
            return None;
        }
        let e = Expr {
            kind,
            shape,
            uses,
            span,
        };
        if !uses.is_constant() || matches!(e.kind, ExprKind::Const(_)) {
            return Some(e);
        }
        let was_over = self.folding_over();
        let Some(value) = self.eval(&e, &super::eval::Env::default()) else {
            if !was_over
                && self.folding_over()
                && let Some(d) = self.diags.last_mut()
                && d.span != span
            {
                // The limit is reached deep inside a call: show what was being folded.
                *d = d.clone().with_secondary(span, "while folding this");
            }
            return None;
        };
        if value.data.iter().any(|x| x.is_nan()) {
            self.error(
                Diagnostic::error(span, "this constant expression evaluates to NaN")
                    .with_label("NaN here")
                    .with_help(
                        "check the arguments of sqrt, log, acos, asin and divisions by zero",
                    ),
            );
            return None;
        }
        Some(Expr::constant(value, span))
    }

    pub(super) fn expr(&mut self, e: &ast::Expr, place: Place) -> Option<Expr> {
        match &e.kind {
            ast::ExprKind::Number(x) => Some(Expr::constant(Value::scalar(*x), e.span)),
            ast::ExprKind::Str(_) => {
                self.error(
                    Diagnostic::error(e.span, "a string is not a value")
                        .with_label("string here")
                        .with_note("strings name files and robot frames, e.g. `robot.position(q, \"foot\")`"),
                );
                None
            }
            ast::ExprKind::Path(path) => self.path(path, e.span, place),
            ast::ExprKind::Call { callee, args } => self.call(callee, args, e.span, place),
            ast::ExprKind::Neg(inner) => {
                let x = self.expr(inner, place)?;
                let (shape, uses) = (x.shape, x.uses);
                self.node(ExprKind::Neg(Box::new(x)), shape, uses, e.span)
            }
            ast::ExprKind::Binary(op, l, r) => {
                let lhs = self.expr(l, place);
                let rhs = self.expr(r, place);
                let (lhs, rhs) = (lhs?, rhs?);
                match ops::binary_shape(*op, lhs.shape, rhs.shape) {
                    Ok(shape) => {
                        let uses = lhs.uses | rhs.uses;
                        self.node(
                            ExprKind::Binary(*op, Box::new(lhs), Box::new(rhs)),
                            shape,
                            uses,
                            e.span,
                        )
                    }
                    Err((msg, hint)) => {
                        let mut d = Diagnostic::error(e.span, msg)
                            .with_label(format!("`{}` needs compatible shapes", op.symbol()))
                            .with_secondary(lhs.span, format!("this is {}", lhs.shape))
                            .with_secondary(rhs.span, format!("this is {}", rhs.shape));
                        if let Some(h) = hint {
                            d = d.with_help(h);
                        }
                        self.error(d);
                        None
                    }
                }
            }
            ast::ExprKind::Transpose(inner) => {
                let x = self.expr(inner, place)?;
                let (shape, uses) = (x.shape.transposed(), x.uses);
                self.node(ExprKind::Transpose(Box::new(x)), shape, uses, e.span)
            }
            ast::ExprKind::Index(base, args) => {
                let b = self.expr(base, place)?;
                self.index(b, args, e.span)
            }
            ast::ExprKind::Matrix { rows, is_matrix } => {
                self.matrix(rows, *is_matrix, e.span, place)
            }
            ast::ExprKind::If {
                condition,
                then,
                otherwise,
            } => match self.choices.decide(condition) {
                Ok(true) => {
                    cases::mentioned_in_expr(otherwise, &mut self.choices.mentioned.borrow_mut());
                    self.expr(then, place)
                }
                Ok(false) => {
                    cases::mentioned_in_expr(then, &mut self.choices.mentioned.borrow_mut());
                    self.expr(otherwise, place)
                }
                Err(d) => {
                    self.error(*d);
                    None
                }
            },
        }
    }

    /// A constant non-negative integer (a size, an index, a mesh count).
    pub(super) fn const_int(&mut self, e: &ast::Expr, what: &str) -> Option<usize> {
        self.const_int_at_most(e, what, MAX_CONST_INT)
    }

    /// [`Self::const_int`] with its own largest value (the mesh's).
    pub(super) fn const_int_at_most(
        &mut self,
        e: &ast::Expr,
        what: &str,
        max: usize,
    ) -> Option<usize> {
        let x = self.expr(e, Place::Constant)?;
        self.int_of(&x, what, max)
    }

    fn int_of(&mut self, x: &Expr, what: &str, max: usize) -> Option<usize> {
        let Some(v) = x.as_const() else {
            self.error(
                Diagnostic::error(x.span, format!("{what} must be a constant"))
                    .with_label("this depends on decisions or time"),
            );
            return None;
        };
        let Some(s) = v.as_scalar() else {
            self.error(Diagnostic::error(
                x.span,
                format!("{what} must be a scalar integer, found {}", v.shape),
            ));
            return None;
        };
        if s.fract() != 0.0 || s < 0.0 || s.is_nan() {
            self.error(
                Diagnostic::error(
                    x.span,
                    format!("{what} must be a non-negative integer, found {}", v),
                )
                .with_label("not a non-negative integer"),
            );
            return None;
        }
        if s > max as f64 {
            self.error(
                Diagnostic::error(
                    x.span,
                    format!("{what} must be at most {}, found {}", thousands(max), v),
                )
                .with_label("too large"),
            );
            return None;
        }
        Some(s as usize)
    }

    fn path(&mut self, path: &[ast::Ident], span: Span, place: Place) -> Option<Expr> {
        let first = path.first()?;
        if path.len() > 1 {
            return self.member(path, span);
        }
        let name = first.name.as_str();
        if let Some(sym) = self.lookup(first, place) {
            return self.sym_expr(sym, first, place);
        }
        match name {
            "pi" => return Some(Expr::constant(Value::scalar(std::f64::consts::PI), span)),
            "inf" => return Some(Expr::constant(Value::scalar(f64::INFINITY), span)),
            "t" if self.in_problem => {
                if !place.allows_time() {
                    self.error(self.trajectory_misuse(span, "the time `t`", place));
                    return None;
                }
                return self.node(ExprKind::Time, Shape::SCALAR, Uses::TIME, span);
            }
            "t" => {
                self.error(
                    Diagnostic::error(span, "the time `t` exists only inside a problem")
                        .with_label("no time here")
                        .with_help("pass the time to the function as an argument"),
                );
                return None;
            }
            _ => {}
        }
        if is_builtin_name(name) {
            self.error(
                Diagnostic::error(
                    span,
                    format!("`{name}` is a built-in function, not a value"),
                )
                .with_label("call it with arguments"),
            );
            return None;
        }
        self.unknown_name(first, place);
        None
    }

    fn sym_expr(&mut self, sym: Sym, id: &ast::Ident, place: Place) -> Option<Expr> {
        let span = id.span;
        let what = format!("{} `{}`", sym.kind_word(), id.name);
        let trajectory = |c: &mut Self| {
            if place.allows_trajectory() {
                true
            } else {
                let d = c.trajectory_misuse(span, &what, place);
                c.error(d);
                false
            }
        };
        match sym {
            Sym::Const(v) => {
                // Naming a constant copies it.
                if !self.charge(v.data.len(), span) {
                    return None;
                }
                Some(Expr::constant(v, span))
            }
            Sym::Loop(i) => Some(Expr::constant(Value::scalar(i), span)),
            Sym::State(id) => {
                if !trajectory(self) {
                    return None;
                }
                let shape = self.states[id.0].shape;
                Some(Expr {
                    kind: ExprKind::State(id),
                    shape,
                    uses: Uses::STATE,
                    span,
                })
            }
            Sym::Control(id) => {
                if !trajectory(self) {
                    return None;
                }
                let shape = self.controls[id.0].shape;
                Some(Expr {
                    kind: ExprKind::Control(id),
                    shape,
                    uses: Uses::CONTROL,
                    span,
                })
            }
            Sym::NodeControl(id) => {
                if !trajectory(self) {
                    return None;
                }
                let shape = self.node_controls[id.0].shape;
                Some(Expr {
                    kind: ExprKind::NodeControl(id),
                    shape,
                    uses: Uses::NODE_CONTROL,
                    span,
                })
            }
            Sym::Var(id) => {
                // In an initial guess the free final time is its own guess.
                if let Some((_, guess)) = self.horizon_guess.filter(|(v, _)| *v == id)
                    && place == Place::Init
                {
                    let Some(g) = guess else {
                        self.error(
                            Diagnostic::error(
                                span,
                                format!(
                                    "the final time `{}` cannot be used in its own initial guess",
                                    self.vars[id.0].name
                                ),
                            )
                            .with_label("circular guess")
                            .with_help("give the guess as a constant, e.g. `init 1.5`"),
                        );
                        return None;
                    };
                    return Some(Expr::constant(Value::scalar(g), span));
                }
                if matches!(place, Place::Constant | Place::Function | Place::Init) {
                    let d = self.trajectory_misuse(span, &what, place);
                    self.error(d);
                    return None;
                }
                let shape = self.vars[id.0].shape;
                Some(Expr {
                    kind: ExprKind::Var(id),
                    shape,
                    uses: Uses::VAR,
                    span,
                })
            }
            Sym::Let(id, shape) => {
                let uses = self.lets[id.0].value.uses;
                if uses.is_time_varying() && !place.allows_trajectory() {
                    let d = self.trajectory_misuse(span, &what, place);
                    self.error(d);
                    return None;
                }
                if let Some(v) = self.lets[id.0].value.as_const() {
                    return Some(Expr::constant(v.clone(), span));
                }
                Some(Expr {
                    kind: ExprKind::Let(id),
                    shape,
                    uses,
                    span,
                })
            }
            Sym::FnParam(i, shape) => Some(Expr {
                kind: ExprKind::Param(i),
                shape,
                uses: Uses::LOCAL,
                span,
            }),
            Sym::FnLet(i, shape) => {
                if let Some(v) = self.fn_lets.get(i).and_then(|e| e.as_const()) {
                    return Some(Expr::constant(v.clone(), span));
                }
                Some(Expr {
                    kind: ExprKind::FnLet(i),
                    shape,
                    uses: Uses::LOCAL,
                    span,
                })
            }
            Sym::Disturbance(shape) => Some(Expr {
                kind: ExprKind::Disturbance,
                shape,
                uses: Uses::DISTURBANCE,
                span,
            }),
            Sym::Frames(..) => {
                self.error(
                    Diagnostic::error(span, format!("frame list `{}` is not a value", id.name))
                        .with_label("a list of frame names")
                        .with_help("pass it to a robot function, e.g. `robot.jacobian(q, feet)` (the results stacked), or count it with `len(feet)`"),
                );
                None
            }
            Sym::Frame(..) => {
                self.error(
                    Diagnostic::error(span, format!("frame name `{}` is not a value", id.name))
                        .with_label("a frame name")
                        .with_help("pass it to a robot function, e.g. `robot.position(q, foot)`"),
                );
                None
            }
            Sym::Fn(_) => {
                self.error(
                    Diagnostic::error(span, format!("function `{}` is not a value", id.name))
                        .with_label("call it: `name(arguments)`"),
                );
                None
            }
            Sym::Robot(_) => {
                self.error(
                    Diagnostic::error(span, format!("robot `{}` is not a value", id.name))
                        .with_label(
                            "use a member such as `.nv` or a function such as `.mass_matrix(q)`",
                        ),
                );
                None
            }
        }
    }

    /// "state `x` cannot be used here" with the reason for the place.
    pub(super) fn trajectory_misuse(&self, span: Span, what: &str, place: Place) -> Diagnostic {
        let (where_, help) = match place {
            Place::Constant => (
                "a constant expression",
                "sizes, bounds, indices and const values must be constants",
            ),
            Place::Function => ("a function body", "pass it to the function as an argument"),
            Place::Init => (
                "an initial guess",
                "an initial guess may use constants, `t`, `linspace(a, b)` and the free final time (as its guess)",
            ),
            Place::Objective => (
                "the objective outside `sum`, `integral` or `final`",
                "wrap it: `sum(e)` over the intervals, `integral(e)`, or `final(e)` at the end",
            ),
            _ => ("this place", "this expression may not depend on it"),
        };
        Diagnostic::error(span, format!("{what} cannot be used in {where_}"))
            .with_label("not allowed here")
            .with_help(help)
    }

    fn member(&mut self, path: &[ast::Ident], span: Span) -> Option<Expr> {
        let base = &path[0];
        let sym = self.lookup(base, Place::Constant);
        let Some(Sym::Robot(r)) = sym else {
            let what = match &sym {
                Some(s) => format!("{} `{}`", s.kind_word(), base.name),
                None if base.name == "std" => "`std`".to_string(),
                None => {
                    self.unknown_name(base, Place::Constant);
                    return None;
                }
            };
            self.error(
                Diagnostic::error(span, format!("{what} has no members"))
                    .with_label("only robots have members")
                    .with_note("robots have `nq`, `nv`, `nu`, `q_lower`, `q_upper`, `v_limit`, `tau_limit`, `q_min`, `q_max` and `v_max`"),
            );
            return None;
        };
        let field = &path[1];
        if path.len() > 2 {
            self.error(
                Diagnostic::error(path[2].span, "robot members have no members")
                    .with_label("unexpected"),
            );
            return None;
        }
        match robots::member(&field.name, &self.robots[r].summary) {
            Some(v) => Some(Expr::constant(v, span)),
            None => {
                let mut d = Diagnostic::error(
                    field.span,
                    format!("robot `{}` has no member `{}`", base.name, field.name),
                )
                .with_label("unknown member")
                .with_note(format!("members: {}", robots::MEMBERS.join(", ")));
                if robots::ROBOT_FUNCTIONS.iter().any(|f| f.name == field.name) {
                    d = d.with_help(format!(
                        "`{}` is a function: call it with arguments",
                        field.name
                    ));
                } else if let Some(help) =
                    super::did_you_mean(&field.name, robots::MEMBERS.iter().copied())
                {
                    d = d.with_help(help);
                }
                self.error(d);
                None
            }
        }
    }

    pub(super) fn index(&mut self, base: Expr, args: &[ast::IndexArg], span: Span) -> Option<Expr> {
        let shape = base.shape;
        let mut ranges = Vec::new();
        let mut failed = false;
        for a in args {
            match self.index_arg(a) {
                Some(r) => ranges.push(r),
                None => failed = true,
            }
        }
        if failed {
            return None;
        }
        let (rows, cols) = match (ranges.as_slice(), shape.cols) {
            ([r], 1) => (*r, (0, 1)),
            ([r, c], _) => (*r, *c),
            ([_], _) => {
                self.error(
                    Diagnostic::error(
                        span,
                        format!("a {shape} needs two indices, `[row, column]`"),
                    )
                    .with_label("one index given"),
                );
                return None;
            }
            _ => {
                self.error(
                    Diagnostic::error(span, format!("too many indices for {shape}"))
                        .with_label(format!("{} indices given", ranges.len())),
                );
                return None;
            }
        };
        for ((lo, hi), n, what) in [(rows, shape.rows, "row"), (cols, shape.cols, "column")] {
            if hi > n || lo >= hi {
                let detail = if lo >= hi {
                    format!("the range {lo}..{hi} is empty")
                } else if hi == lo + 1 {
                    format!("{what} index {lo} is out of range for {shape}")
                } else {
                    format!("the {what} range {lo}..{hi} is out of range for {shape}")
                };
                self.error(
                    Diagnostic::error(span, detail)
                        .with_label("out of range")
                        .with_note(format!(
                            "{what} indices of {shape} run from 0 to {}; a range `a..b` excludes b",
                            n.saturating_sub(1)
                        )),
                );
                return None;
            }
        }
        let out = Shape::mat(rows.1 - rows.0, cols.1 - cols.0);
        let uses = base.uses;
        self.node(
            ExprKind::Slice {
                base: Box::new(base),
                rows,
                cols,
            },
            out,
            uses,
            span,
        )
    }

    /// One index (`i`, as `i..i+1`) or range (`a..b`), constants.
    fn index_arg(&mut self, a: &ast::IndexArg) -> Option<(usize, usize)> {
        match a {
            ast::IndexArg::At(e) => {
                let i = self.const_int(e, "an index")?;
                Some((i, i + 1))
            }
            ast::IndexArg::Range(lo, hi, _) => {
                let lo = self.const_int(lo, "a range start");
                let hi = self.const_int(hi, "a range end");
                Some((lo?, hi?))
            }
        }
    }

    fn matrix(
        &mut self,
        rows: &[Vec<ast::Expr>],
        is_matrix: bool,
        span: Span,
        place: Place,
    ) -> Option<Expr> {
        if rows.is_empty() || rows.iter().all(Vec::is_empty) {
            self.error(Diagnostic::error(span, "empty vector literal").with_label("no entries"));
            return None;
        }
        let mut checked: Vec<Vec<Expr>> = Vec::new();
        let mut failed = false;
        for row in rows {
            let mut out = Vec::new();
            for e in row {
                match self.expr(e, place) {
                    Some(x) => out.push(x),
                    None => failed = true,
                }
            }
            checked.push(out);
        }
        if failed {
            return None;
        }
        let uses = checked.iter().flatten().fold(Uses::NONE, |u, e| u | e.uses);
        if !is_matrix {
            // Entries are stacked vertically: scalars and vectors into a vector, matrices
            // with equal column counts into a taller matrix.
            let entries = checked.pop().unwrap_or_default();
            let cols = entries.first().map_or(1, |e| e.shape.cols);
            let mut n = 0;
            for e in &entries {
                if e.shape.cols != cols {
                    let first = &entries[0];
                    self.error(
                        Diagnostic::error(e.span, format!("cannot stack {} under {}: the column counts differ", e.shape, first.shape))
                            .with_label(format!("this is {}", e.shape))
                            .with_secondary(first.span, format!("this is {}", first.shape))
                            .with_help("entries of `[a, b, ...]` are stacked vertically; write a matrix row by row: `[a, b; c, d]`"),
                    );
                    return None;
                }
                n += e.shape.rows;
            }
            return self.node(ExprKind::Concat(entries), Shape::mat(n, cols), uses, span);
        }
        let cols = checked[0].len();
        for (r, row) in checked.iter().enumerate() {
            if row.len() != cols {
                self.error(
                    Diagnostic::error(
                        span,
                        format!(
                            "row {r} of this matrix has {} entries, row 0 has {cols}",
                            row.len()
                        ),
                    )
                    .with_label("rows differ in length"),
                );
                return None;
            }
            for e in row {
                if !e.shape.is_scalar() {
                    self.error(
                        Diagnostic::error(
                            e.span,
                            format!("matrix entries must be scalars, found {}", e.shape),
                        )
                        .with_label("not a scalar"),
                    );
                    return None;
                }
            }
        }
        let nrows = checked.len();
        let entries: Vec<Expr> = checked.into_iter().flatten().collect();
        self.node(
            ExprKind::Matrix {
                rows: nrows,
                cols,
                entries,
            },
            Shape::mat(nrows, cols),
            uses,
            span,
        )
    }

    /// The first control an expression uses (looking through lets), described for messages.
    pub(super) fn find_control(&self, e: &Expr) -> Option<(String, Span)> {
        let mut stack = vec![e];
        while let Some(x) = stack.pop() {
            if !x.uses.has(Uses::CONTROL) {
                continue;
            }
            match &x.kind {
                ExprKind::Control(id) => {
                    return Some((format!("control `{}`", self.controls[id.0].name), x.span));
                }
                ExprKind::Let(id) => {
                    if let Some((what, _)) = self.find_control(&self.lets[id.0].value) {
                        return Some((
                            format!("{what} (through let `{}`)", self.lets[id.0].name),
                            x.span,
                        ));
                    }
                }
                _ => children(x, &mut stack),
            }
        }
        None
    }
}

/// Pushes the direct sub-expressions of `e`.
pub fn children<'e>(e: &'e Expr, out: &mut Vec<&'e Expr>) {
    match &e.kind {
        ExprKind::Neg(x)
        | ExprKind::Transpose(x)
        | ExprKind::Unary(_, x)
        | ExprKind::Aggregate(_, x) => out.push(x),
        ExprKind::Slice { base, .. } => out.push(base),
        ExprKind::Binary(_, a, b) => {
            out.push(a);
            out.push(b);
        }
        ExprKind::Concat(xs)
        | ExprKind::Matrix { entries: xs, .. }
        | ExprKind::Builtin(_, xs)
        | ExprKind::Call(_, xs)
        | ExprKind::Robot { args: xs, .. } => out.extend(xs.iter()),
        _ => {}
    }
}

/// The largest constant integer (size, index) a program may use.
const MAX_CONST_INT: usize = 1_000_000_000;

/// `1000000` as `1,000,000`.
pub(super) fn thousands(n: usize) -> String {
    let digits = n.to_string();
    let mut out = String::new();
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i).is_multiple_of(3) {
            out.push(',');
        }
        out.push(c);
    }
    out
}
