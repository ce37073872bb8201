//! Checking of expressions: names resolved, shapes inferred, constants folded. Each
//! function returns `None` after reporting an error, so one mistake is reported once.

use super::Checker;
use super::ir::*;
use super::ops;
use super::robots;
use super::scope::{Place, Sym};
use crate::diagnostics::{Diagnostic, Span};
use crate::syntax::ast;

/// Names the language defines itself; user declarations may not take them.
pub const BUILTIN_NAMES: &[&str] = &[
    "pi", "inf", "t", "der", "sum", "integral", "final", "linspace", "zeros", "ones", "eye", "dot",
    "norm", "cross", "diag", "atan2", "sin", "cos", "tan", "asin", "acos", "atan", "sinh", "cosh",
    "tanh", "exp", "log", "sqrt", "abs", "ball",
];

impl Checker<'_> {
    /// Builds a node, folding it to a constant when it depends on nothing.
    pub(super) fn node(
        &mut self,
        kind: ExprKind,
        shape: Shape,
        uses: Uses,
        span: Span,
    ) -> Option<Expr> {
        let e = Expr {
            kind,
            shape,
            uses,
            span,
        };
        if !uses.is_constant() || matches!(e.kind, ExprKind::Const(_)) {
            return Some(e);
        }
        let value = self.eval(&e, &super::eval::Env::default())?;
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
        }
    }

    /// A constant non-negative integer (a size, an index, a mesh count).
    pub(super) fn const_int(&mut self, e: &ast::Expr, what: &str) -> Option<usize> {
        let x = self.expr(e, Place::Constant)?;
        self.int_of(&x, what)
    }

    pub(super) fn int_of(&mut self, x: &Expr, what: &str) -> Option<usize> {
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
        if s.fract() != 0.0 || !(0.0..=1e9).contains(&s) {
            self.error(
                Diagnostic::error(
                    x.span,
                    format!("{what} must be a non-negative integer, found {}", v),
                )
                .with_label("not a non-negative integer"),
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
        if BUILTIN_NAMES.contains(&name) {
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
            Sym::Const(v) => Some(Expr::constant(v, span)),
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
            Sym::Var(id) => {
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
                "an initial guess may use constants, `t` and `linspace(a, b)`",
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
                    .with_note("robots have `nq`, `nv`, `nu`, `q_lower`, `q_upper`, `v_limit` and `tau_limit`"),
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
                } else if let Some(s) = super::closest(&field.name, robots::MEMBERS.iter().copied())
                {
                    d = d.with_help(format!("did you mean `{s}`?"));
                }
                self.error(d);
                None
            }
        }
    }

    fn index(&mut self, base: Expr, args: &[ast::IndexArg], span: Span) -> Option<Expr> {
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

    fn args(&mut self, args: &[ast::Expr], place: Place) -> Option<Vec<Expr>> {
        let mut out = Vec::new();
        let mut failed = false;
        for a in args {
            match self.expr(a, place) {
                Some(x) => out.push(x),
                None => failed = true,
            }
        }
        (!failed).then_some(out)
    }

    fn arity(&mut self, name: &str, args: &[ast::Expr], n: usize, span: Span) -> Option<()> {
        if args.len() == n {
            return Some(());
        }
        self.error(
            Diagnostic::error(
                span,
                format!(
                    "`{name}` takes {n} argument{}, found {}",
                    if n == 1 { "" } else { "s" },
                    args.len()
                ),
            )
            .with_label("wrong number of arguments"),
        );
        None
    }

    fn call(
        &mut self,
        callee: &[ast::Ident],
        args: &[ast::Expr],
        span: Span,
        place: Place,
    ) -> Option<Expr> {
        if callee.len() == 2 {
            return self.robot_call(callee, args, span, place);
        }
        let name_id = callee.first()?;
        if callee.len() > 2 {
            self.error(
                Diagnostic::error(span, "no such function")
                    .with_label("a call is `f(...)` or `robot.f(...)`"),
            );
            return None;
        }
        let name = name_id.name.as_str();
        // User functions first: built-in names cannot be declared, so no ambiguity.
        match self.lookup(name_id, place) {
            Some(Sym::Fn(f)) => return self.user_call(f, name_id, args, span, place),
            Some(other) => {
                self.error(
                    Diagnostic::error(
                        name_id.span,
                        format!("{} `{name}` is not a function", other.kind_word()),
                    )
                    .with_label("called here"),
                );
                return None;
            }
            None if self.silenced_unknown => return None,
            None => {}
        }
        if let Some(f) = Unary::ALL.iter().find(|u| u.name() == name) {
            self.arity(name, args, 1, span)?;
            let x = self.args(args, place)?.pop()?;
            let (shape, uses) = (x.shape, x.uses);
            return self.node(ExprKind::Unary(*f, Box::new(x)), shape, uses, span);
        }
        let builtin = match name {
            "atan2" => Some(Builtin::Atan2),
            "dot" => Some(Builtin::Dot),
            "norm" => Some(Builtin::Norm),
            "cross" => Some(Builtin::Cross),
            "diag" => Some(Builtin::Diag),
            "sum" => Some(Builtin::Sum),
            _ => None,
        };
        match name {
            "sum" if place == Place::Objective => {
                return self.aggregate(Aggregate::MeshSum, args, span);
            }
            "integral" | "final" => {
                if place != Place::Objective {
                    let why = if place == Place::Aggregated {
                        "time aggregates cannot be nested".to_string()
                    } else {
                        format!("`{name}` is only allowed in the objective")
                    };
                    self.error(Diagnostic::error(span, why).with_label("not allowed here"));
                    return None;
                }
                let agg = if name == "integral" {
                    Aggregate::Integral
                } else {
                    Aggregate::Final
                };
                return self.aggregate(agg, args, span);
            }
            "der" => return self.der(args, span, place),
            "linspace" => {
                self.error(
                    Diagnostic::error(span, "`linspace` is only allowed as an initial guess")
                        .with_label("not allowed here")
                        .with_help(
                            "write `init linspace(a, b)` in a state, control or var declaration",
                        ),
                );
                return None;
            }
            "zeros" | "ones" | "eye" => return self.constructor(name, args, span),
            _ => {}
        }
        if let Some(b) = builtin {
            let xs = self.args(args, place)?;
            let shapes: Vec<Shape> = xs.iter().map(|x| x.shape).collect();
            return match ops::builtin_shape(b, &shapes) {
                Ok(shape) => {
                    let uses = xs.iter().fold(Uses::NONE, |u, x| u | x.uses);
                    self.node(ExprKind::Builtin(b, xs), shape, uses, span)
                }
                Err(msg) => {
                    self.error(Diagnostic::error(span, msg).with_label("in this call"));
                    None
                }
            };
        }
        let mut d = Diagnostic::error(name_id.span, format!("unknown function `{name}`"))
            .with_label("not defined");
        let candidates = self.function_names();
        if let Some(s) = super::closest(name, candidates.iter().map(String::as_str)) {
            d = d.with_help(format!("did you mean `{s}`?"));
        }
        self.error(d);
        None
    }

    fn constructor(&mut self, name: &str, args: &[ast::Expr], span: Span) -> Option<Expr> {
        let dims: Vec<usize> = {
            let mut out = Vec::new();
            for a in args {
                out.push(self.const_int(a, "a size")?);
            }
            out
        };
        let shape = match (name, dims.as_slice()) {
            ("eye", [n]) => Shape::mat(*n, *n),
            ("zeros" | "ones", [n]) => Shape::vec(*n),
            ("zeros" | "ones", [r, c]) => Shape::mat(*r, *c),
            _ => {
                let usage = if name == "eye" {
                    "`eye(n)`"
                } else {
                    "`NAME(n)` or `NAME(rows, cols)`"
                };
                self.error(
                    Diagnostic::error(span, format!("wrong arguments for `{name}`"))
                        .with_label("wrong number of sizes")
                        .with_help(format!("write {}", usage.replace("NAME", name))),
                );
                return None;
            }
        };
        if shape.is_empty() {
            self.error(Diagnostic::error(span, "sizes must be at least 1").with_label("empty"));
            return None;
        }
        let mut v = Value::filled(shape, if name == "ones" { 1.0 } else { 0.0 });
        if name == "eye" {
            for i in 0..shape.rows {
                v.data[i * shape.cols + i] = 1.0;
            }
        }
        Some(Expr::constant(v, span))
    }

    fn aggregate(&mut self, agg: Aggregate, args: &[ast::Expr], span: Span) -> Option<Expr> {
        let name = match agg {
            Aggregate::MeshSum => "sum",
            Aggregate::Integral => "integral",
            Aggregate::Final => "final",
        };
        self.arity(name, args, 1, span)?;
        let x = self.expr(&args[0], Place::Aggregated)?;
        if agg == Aggregate::MeshSum && !x.uses.is_time_varying() {
            // `sum(v)` of a constant or var vector in the objective is the element sum.
            let shape = Shape::SCALAR;
            let uses = x.uses;
            return self.node(ExprKind::Builtin(Builtin::Sum, vec![x]), shape, uses, span);
        }
        if !x.shape.is_scalar() {
            let hint = if agg == Aggregate::MeshSum {
                "the sum over the intervals needs a scalar: sum the entries inside, e.g. `sum(dot(u, u))` or `sum(sum(u .* u))`"
            } else {
                "the argument must be a scalar, e.g. `dot(u, u)`"
            };
            self.error(
                Diagnostic::error(
                    x.span,
                    format!("`{name}` needs a scalar, found {}", x.shape),
                )
                .with_label("not a scalar")
                .with_help(hint),
            );
            return None;
        }
        if agg == Aggregate::Final && x.uses.has(Uses::CONTROL) {
            let (what, cspan) = self.find_control(&x).unwrap_or_default();
            self.error(
                Diagnostic::error(
                    cspan,
                    format!("{what} does not exist at the last mesh point"),
                )
                .with_label("used inside `final`")
                .with_secondary(span, "evaluated at the last mesh point")
                .with_note(
                    "controls are defined on the N intervals, states on the N + 1 mesh points",
                ),
            );
            return None;
        }
        let uses = (x.uses | Uses::AGGREGATE) & !Uses::TIME_VARYING;
        Some(Expr {
            kind: ExprKind::Aggregate(agg, Box::new(x)),
            shape: Shape::SCALAR,
            uses,
            span,
        })
    }

    fn der(&mut self, args: &[ast::Expr], span: Span, place: Place) -> Option<Expr> {
        self.arity("der", args, 1, span)?;
        if !place.allows_der() {
            self.error(
                Diagnostic::error(
                    span,
                    "`der` is only allowed in `dynamics` and robust blocks",
                )
                .with_label("not allowed here"),
            );
            return None;
        }
        let arg = &args[0];
        // der(x) or der(x[...]): the derivative of a state or of some of its entries.
        let (base, index) = match &arg.kind {
            ast::ExprKind::Index(b, idx) => (b.as_ref(), Some(idx)),
            _ => (arg, None),
        };
        let sym = match &base.kind {
            ast::ExprKind::Path(p) if p.len() == 1 => {
                self.lookup(&p[0], place).map(|s| (s, p[0].name.clone()))
            }
            _ => None,
        };
        match sym {
            Some((Sym::State(id), _)) => {
                self.mark_used_state(id);
                let shape = self.states[id.0].shape;
                let d = Expr {
                    kind: ExprKind::Der(id),
                    shape,
                    uses: Uses::DER | Uses::STATE,
                    span,
                };
                match index {
                    Some(idx) => self.index(d, idx, span),
                    None => Some(d),
                }
            }
            Some((Sym::Control(_), name)) => {
                self.error(
                    Diagnostic::error(arg.span, format!("`der` of control `{name}`"))
                        .with_label("a control has no derivative")
                        .with_note("controls are piecewise constant on the intervals")
                        .with_help(format!(
                            "to shape `{name}` smoothly, make it a state and control its rate"
                        )),
                );
                None
            }
            Some((Sym::Var(_), name)) => {
                self.error(
                    Diagnostic::error(arg.span, format!("`der` of var `{name}`"))
                        .with_label("a var is constant in time"),
                );
                None
            }
            Some((other, name)) => {
                self.error(
                    Diagnostic::error(arg.span, format!("`der` of {} `{name}`", other.kind_word()))
                        .with_label("not a state")
                        .with_help("`der` applies to a state or entries of a state: `der(x)`, `der(x[0..2])`"),
                );
                None
            }
            None => {
                if let ast::ExprKind::Path(p) = &base.kind
                    && p.len() == 1
                {
                    self.unknown_name(&p[0], place);
                    return None;
                }
                self.error(
                    Diagnostic::error(arg.span, "`der` applies to a state or entries of a state")
                        .with_label("not a state")
                        .with_help("write `der(x)` or `der(x[i])`; expand derivatives of expressions by hand"),
                );
                None
            }
        }
    }

    fn user_call(
        &mut self,
        f: usize,
        name: &ast::Ident,
        args: &[ast::Expr],
        span: Span,
        place: Place,
    ) -> Option<Expr> {
        if let Some(caller) = self.current_fn {
            self.fns[caller].calls.push((f, name.span));
        }
        let (params, ret) = self.fns[f].sig.clone()?;
        let fn_name = name.name.clone();
        if args.len() != params.len() {
            let decl_span = self.fns[f].decl.name.span;
            self.error(
                Diagnostic::error(
                    span,
                    format!(
                        "`{fn_name}` takes {} arguments, found {}",
                        params.len(),
                        args.len()
                    ),
                )
                .with_label("wrong number of arguments")
                .with_secondary(decl_span, "declared here"),
            );
            return None;
        }
        let xs = self.args(args, place)?;
        let mut ok = true;
        for (i, (x, p)) in xs.iter().zip(&params).enumerate() {
            if x.shape != *p {
                let pname = self.fns[f].decl.params[i].name.name.clone();
                let pspan = self.fns[f].decl.params[i].ty.span;
                self.error(
                    Diagnostic::error(
                        x.span,
                        format!(
                            "argument `{pname}` of `{fn_name}` must be {p}, found {}",
                            x.shape
                        ),
                    )
                    .with_label(format!("this is {}", x.shape))
                    .with_secondary(pspan, format!("declared as {p}")),
                );
                ok = false;
            }
        }
        if !ok {
            return None;
        }
        let uses = xs.iter().fold(Uses::NONE, |u, x| u | x.uses) | self.fns[f].body_uses;
        self.node(ExprKind::Call(FnId(f), xs), ret, uses, span)
    }

    fn robot_call(
        &mut self,
        callee: &[ast::Ident],
        args: &[ast::Expr],
        span: Span,
        place: Place,
    ) -> Option<Expr> {
        let base = &callee[0];
        let func_id = &callee[1];
        let r = match self.lookup(base, place) {
            Some(Sym::Robot(r)) => r,
            Some(other) => {
                self.error(
                    Diagnostic::error(
                        base.span,
                        format!("{} `{}` has no functions", other.kind_word(), base.name),
                    )
                    .with_label("not a robot"),
                );
                return None;
            }
            None => {
                self.unknown_name(base, place);
                return None;
            }
        };
        let Some(sig) = robots::ROBOT_FUNCTIONS
            .iter()
            .find(|f| f.name == func_id.name)
        else {
            let names: Vec<&str> = robots::ROBOT_FUNCTIONS.iter().map(|f| f.name).collect();
            let mut d = Diagnostic::error(
                func_id.span,
                format!("robot `{}` has no function `{}`", base.name, func_id.name),
            )
            .with_label("unknown robot function")
            .with_note(format!("robot functions: {}", names.join(", ")));
            if let Some(s) = super::closest(&func_id.name, names.iter().copied()) {
                d = d.with_help(format!("did you mean `{s}`?"));
            }
            self.error(d);
            return None;
        };
        if args.len() != sig.args.len() {
            self.error(
                Diagnostic::error(
                    span,
                    format!(
                        "`{}.{}` takes {} arguments, found {}",
                        base.name,
                        sig.name,
                        sig.args.len(),
                        args.len()
                    ),
                )
                .with_label("wrong number of arguments")
                .with_note(format!("{}: {}", sig.name, sig.doc)),
            );
            return None;
        }
        let summary = self.robots[r].summary.clone();
        let mut xs = Vec::new();
        let mut frame = None;
        let mut ok = true;
        for (a, kind) in args.iter().zip(sig.args) {
            if *kind == robots::Arg::Frame {
                let named = match &a.kind {
                    ast::ExprKind::Str(s) => Some((s.clone(), a.span)),
                    ast::ExprKind::Path(p) if p.len() == 1 => match self.lookup(&p[0], place) {
                        Some(Sym::Frame(s, _)) => Some((s, a.span)),
                        _ => None,
                    },
                    _ => None,
                };
                match named {
                    Some((s, fspan)) => {
                        if !summary.frame_names.contains(&s) {
                            let mut d = Diagnostic::error(
                                fspan,
                                format!("robot `{}` has no frame \"{s}\"", base.name),
                            )
                            .with_label("unknown frame");
                            if let Some(c) =
                                super::closest(&s, summary.frame_names.iter().map(String::as_str))
                            {
                                d = d.with_help(format!("did you mean \"{c}\"?"));
                            }
                            self.error(d);
                            ok = false;
                        }
                        frame = Some(s);
                    }
                    None => {
                        self.error(
                            Diagnostic::error(a.span, "a frame is named by a string")
                                .with_label("expected a frame name such as \"LF_FOOT\"")
                                .with_help("write the name in quotes, or loop over names: `for foot in [\"LF_FOOT\", \"RF_FOOT\"]`"),
                        );
                        ok = false;
                    }
                }
                continue;
            }
            let Some(x) = self.expr(a, place) else {
                ok = false;
                continue;
            };
            let want = robots::arg_shape(*kind, &summary).unwrap_or(Shape::SCALAR);
            if x.shape != want {
                let which = if *kind == robots::Arg::Q {
                    "q (nq)"
                } else {
                    "v (nv)"
                };
                self.error(
                    Diagnostic::error(
                        x.span,
                        format!(
                            "`{}.{}` needs {which} as {want}, found {}",
                            base.name, sig.name, x.shape
                        ),
                    )
                    .with_label(format!("this is {}", x.shape))
                    .with_note(format!(
                        "{}: nq = {}, nv = {}, nu = {}",
                        base.name, summary.nq, summary.nv, summary.nu
                    )),
                );
                ok = false;
            }
            xs.push(x);
        }
        if !ok {
            return None;
        }
        let uses = xs.iter().fold(Uses::ROBOT, |u, x| u | x.uses);
        let shape = robots::result_shape(sig.func, &summary);
        Some(Expr {
            kind: ExprKind::Robot {
                robot: RobotId(r),
                func: sig.func,
                args: xs,
                frame,
            },
            shape,
            uses,
            span,
        })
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

impl std::ops::BitAnd for Uses {
    type Output = Uses;
    fn bitand(self, rhs: Uses) -> Uses {
        Uses(self.0 & rhs.0)
    }
}

impl std::ops::Not for Uses {
    type Output = Uses;
    fn not(self) -> Uses {
        Uses(!self.0)
    }
}

impl Uses {
    /// States, controls and time: what an objective aggregate consumes.
    pub const TIME_VARYING: Uses = Uses(Uses::STATE.0 | Uses::CONTROL.0 | Uses::TIME.0);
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
