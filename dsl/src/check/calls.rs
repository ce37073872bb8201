//! Calls: built-in functions, `der`, the objective's time aggregates, constant
//! constructors, user functions and robot functions, each with its shape rule.

use super::Checker;
use super::ir::*;
use super::ops;
use super::robots;
use super::scope::{Place, Sym};
use crate::diagnostics::{Diagnostic, Span};
use crate::syntax::ast;

impl Checker<'_> {
    pub(super) fn args(&mut self, args: &[ast::Expr], place: Place) -> Option<Vec<Expr>> {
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

    pub(super) fn arity(
        &mut self,
        name: &str,
        args: &[ast::Expr],
        n: usize,
        span: Span,
    ) -> Option<()> {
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

    pub(super) fn call(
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
        let builtin = Builtin::ALL.iter().copied().find(|b| b.name() == name);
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
            "len" => return self.frames_len(args, span, place),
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
        self.unknown_function(name_id);
        None
    }

    /// `len(feet)`: the number of frames in a frame list, a constant (for sizes such as
    /// `vec[3 * len(feet)]`).
    fn frames_len(&mut self, args: &[ast::Expr], span: Span, place: Place) -> Option<Expr> {
        self.arity("len", args, 1, span)?;
        match self.frames_arg(&args[0], place) {
            Some(list) => Some(Expr::constant(Value::scalar(list.len() as f64), span)),
            None => {
                if !std::mem::take(&mut self.silenced_unknown) {
                    self.error(
                        Diagnostic::error(args[0].span, "`len` counts the frames of a frame list")
                            .with_label("not a frame list")
                            .with_help("pass a `frames` parameter or a list of names, `len([\"LF_FOOT\", \"RF_FOOT\"])`"),
                    );
                }
                None
            }
        }
    }

    pub(super) fn constructor(
        &mut self,
        name: &str,
        args: &[ast::Expr],
        span: Span,
    ) -> Option<Expr> {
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
        if !self.fits(shape, span) || !self.charge(shape.len(), span) {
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

    pub(super) fn aggregate(
        &mut self,
        agg: Aggregate,
        args: &[ast::Expr],
        span: Span,
    ) -> Option<Expr> {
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
        // Controls inside `final` are those of the last interval: u_{N-1} at t_N, as the
        // trapezoidal and backward Euler formulas use them.
        let uses = (x.uses | Uses::AGGREGATE) & !Uses::TIME_VARYING;
        Some(Expr {
            kind: ExprKind::Aggregate(agg, Box::new(x)),
            shape: Shape::SCALAR,
            uses,
            span,
        })
    }

    pub(super) fn der(&mut self, args: &[ast::Expr], span: Span, place: Place) -> Option<Expr> {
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

    pub(super) fn user_call(
        &mut self,
        f: usize,
        name: &ast::Ident,
        args: &[ast::Expr],
        span: Span,
        place: Place,
    ) -> Option<Expr> {
        let fn_name = name.name.clone();
        let n_params = self.fns[f].decl.params.len();
        if args.len() != n_params {
            let decl_span = self.fns[f].decl.name.span;
            self.error(
                Diagnostic::error(
                    span,
                    format!(
                        "`{fn_name}` takes {n_params} arguments, found {}",
                        args.len()
                    ),
                )
                .with_label("wrong number of arguments")
                .with_secondary(decl_span, "declared here"),
            );
            return None;
        }
        let (f, value_args) = if self.fns[f].generic {
            self.instantiate(f, args, span, place)?
        } else {
            (f, args.iter().collect())
        };
        if let Some(caller) = self.current_fn {
            self.fns[caller].calls.push((f, name.span));
        }
        let (params, ret) = self.fns[f].sig.clone()?;
        let mut xs = Vec::new();
        for a in value_args {
            xs.push(self.expr(a, place));
        }
        let xs: Vec<Expr> = xs.into_iter().collect::<Option<_>>()?;
        let decl = self.fns[f].decl;
        let value_params: Vec<&ast::FnParam> = decl
            .params
            .iter()
            .filter(|p| !p.ty.kind.is_binding())
            .collect();
        let mut ok = true;
        for (i, (x, p)) in xs.iter().zip(&params).enumerate() {
            if x.shape != *p {
                let pname = value_params[i].name.name.clone();
                let pspan = value_params[i].ty.span;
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

    pub(super) fn robot_call(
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
            if let Some(help) = super::did_you_mean(&func_id.name, names.iter().copied()) {
                d = d.with_help(help);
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
        // The robot's own name: in a function's instance `base` is its parameter.
        let rname = self.robots[r].name.clone();
        let mut xs = Vec::new();
        let mut frames: Option<Vec<String>> = None;
        let mut stacked = false;
        let mut ok = true;
        for (a, kind) in args.iter().zip(sig.args) {
            if *kind == robots::Arg::Frame {
                // In a function's instance a frame parameter names a string of the call;
                // errors point at it.
                let in_instance = self
                    .current_fn
                    .is_some_and(|f| self.fns[f].instance.is_some());
                let named = match self.frame_arg(a, place) {
                    Some((s, fspan)) => {
                        let literal = matches!(a.kind, ast::ExprKind::Str(_));
                        Some(vec![(
                            s,
                            if literal || in_instance {
                                fspan
                            } else {
                                a.span
                            },
                        )])
                    }
                    None => {
                        stacked = true;
                        self.frames_arg(a, place)
                    }
                };
                match named {
                    Some(list) => {
                        for (s, fspan) in &list {
                            if !summary.frame_names.contains(s) {
                                let mut d = Diagnostic::error(
                                    *fspan,
                                    format!("robot `{rname}` has no frame \"{s}\""),
                                )
                                .with_label("unknown frame");
                                if *fspan != a.span {
                                    d = d.with_secondary(
                                        a.span,
                                        format!("used here, with robot `{rname}`"),
                                    );
                                }
                                if let Some(c) = super::closest(
                                    s,
                                    summary.frame_names.iter().map(String::as_str),
                                ) {
                                    d = d.with_help(format!("did you mean \"{c}\"?"));
                                }
                                self.error(d);
                                ok = false;
                            }
                        }
                        frames = Some(list.into_iter().map(|f| f.0).collect::<Vec<_>>());
                    }
                    None => {
                        if !std::mem::take(&mut self.silenced_unknown) {
                            self.error(
                                Diagnostic::error(a.span, "a frame is named by a string")
                                    .with_label("expected a frame name such as \"LF_FOOT\"")
                                    .with_help("write the name in quotes, a list of names `[\"LF_FOOT\", \"RF_FOOT\"]` (the results stacked), or loop over names: `for foot in [\"LF_FOOT\", \"RF_FOOT\"]`"),
                            );
                        }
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
                            "`{rname}.{}` needs {which} as {want}, found {}",
                            sig.name, x.shape
                        ),
                    )
                    .with_label(format!("this is {}", x.shape))
                    .with_note(format!(
                        "{}: nq = {}, nv = {}, nu = {}",
                        rname, summary.nq, summary.nv, summary.nu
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
        let one = |frame: Option<String>| Expr {
            kind: ExprKind::Robot {
                robot: RobotId(r),
                func: sig.func,
                args: xs.clone(),
                frame,
            },
            shape,
            uses,
            span,
        };
        match frames {
            // A list of frames: the results stacked, as `[r.f(q, "A"), r.f(q, "B")]`.
            Some(list) if stacked => {
                let n = list.len();
                let parts = list.into_iter().map(|f| one(Some(f))).collect();
                Some(Expr {
                    kind: ExprKind::Concat(parts),
                    shape: Shape::mat(shape.rows * n, shape.cols),
                    uses,
                    span,
                })
            }
            Some(mut list) => Some(one(list.pop())),
            None => Some(one(None)),
        }
    }
}
