//! Checking of a `problem` block: horizon, mesh and integrator; declarations with their
//! bounds and guesses; lets; dynamics; constraints (loops unrolled); robust blocks; the
//! objective.

use super::Checker;
use super::constraints::MAX_UNROLLED;
use super::ir::*;
use super::scope::{Place, Sym};
use crate::diagnostics::{Diagnostic, Span};
use crate::syntax::ast;

/// At most this many mesh intervals.
const MAX_INTERVALS: usize = 1_000_000;

/// At most this many NLP variables, and as many constraints: solving needs about a
/// kilobyte of memory for each (a double integrator at mesh 1,000,000, 3,000,000
/// variables, takes 4 GB), and a robot's model at mesh 100,000 has some 20,000,000.
const MAX_NLP: usize = 100_000_000;

/// Settings collected from the problem's items.
struct Setup {
    horizon: Option<Horizon>,
    intervals: Option<usize>,
    /// The `mesh` item.
    mesh_span: Option<Span>,
    integrator: Integrator,
}

impl Checker<'_> {
    pub(super) fn problem(&mut self, p: &ast::Problem) -> Option<Model> {
        self.in_problem = true;
        let setup = self.setup(p);
        self.declarations(p);
        for item in &p.items {
            if let ast::ProblemItem::Let(l) = item {
                self.problem_let(l);
            }
        }
        let dynamics = self.dynamics(p);
        let n = setup.intervals;
        let mut constraints = Vec::new();
        let mut robust = Vec::new();
        let mut budget = MAX_UNROLLED;
        for item in &p.items {
            if let ast::ProblemItem::Constraint(c) = item {
                self.constraint_stmt(c, None, None, n, &mut budget, &mut constraints, &mut robust);
            }
        }
        let objective = self.objective(p);
        let (Some(horizon), Some(intervals), Some(objective)) =
            (setup.horizon, setup.intervals, objective)
        else {
            return None;
        };
        let dynamics = dynamics?;
        let mut model = Model {
            name: p.name.name.clone(),
            horizon,
            intervals,
            integrator: setup.integrator,
            states: std::mem::take(&mut self.states),
            controls: std::mem::take(&mut self.controls),
            node_controls: std::mem::take(&mut self.node_controls),
            vars: std::mem::take(&mut self.vars),
            lets: std::mem::take(&mut self.lets),
            dynamics,
            constraints,
            robust,
            objective,
            // Indexed by slot (calls name slots): a generic function has no body of its own,
            // and nothing calls it but through its instances, so it stands as an empty one.
            functions: self
                .fns
                .iter()
                .map(|f| match &f.body {
                    Some(b) => (**b).clone(),
                    None => Function {
                        name: f.decl.name.name.clone(),
                        params: Vec::new(),
                        lets: Vec::new(),
                        body: Expr::constant(Value::scalar(0.0), f.decl.span),
                        ret: Shape::SCALAR,
                        span: f.decl.span,
                    },
                })
                .collect(),
            robots: self.robots.clone(),
            params: self.params_out.clone(),
            choices: self
                .choices
                .params
                .iter()
                .map(|c| {
                    let value = self.choices.values[&c.name].clone();
                    Choice {
                        from: c.from_of(&value).map(str::to_string),
                        param: c.name.clone(),
                        variants: c.names().map(str::to_string).collect(),
                        value,
                    }
                })
                .collect(),
            span: p.span,
        };
        // The analyses below inline function bodies: no recursion, including through the
        // instances this problem's calls made.
        let before = self.diags.len();
        self.report_recursion();
        if self.diags.len() > before {
            return None;
        }
        let robust_errors = super::robust::check(&mut model);
        if !robust_errors.is_empty() {
            self.diags.extend(robust_errors);
            return None;
        }
        let size = super::summary::summarize(&model);
        if size.decision_variables > MAX_NLP || size.constraints > MAX_NLP {
            let count = super::expr::thousands;
            self.error(
                Diagnostic::error(
                    setup.mesh_span.unwrap_or(p.name.span),
                    format!(
                        "the NLP of problem `{}` has {} variables and {} constraints, over the limit of {} of each (docs/language.md, \"Limits\")",
                        model.name,
                        count(size.decision_variables),
                        count(size.constraints),
                        count(MAX_NLP)
                    ),
                )
                .with_label(format!(
                    "{} intervals; {} state and {} control entries at each point",
                    count(intervals),
                    count(size.state_entries),
                    count(size.control_entries + size.node_control_entries)
                ))
                .with_help("use a coarser mesh, or smaller states and controls"),
            );
            return None;
        }
        Some(model)
    }

    /// Reports a second occurrence of a one-per-problem item.
    fn duplicate(&mut self, what: &str, span: Span, first: Span) {
        self.error(
            Diagnostic::error(span, format!("`{what}` is given twice"))
                .with_label("second one")
                .with_secondary(first, "first one here"),
        );
    }

    fn setup(&mut self, p: &ast::Problem) -> Setup {
        let mut setup = Setup {
            horizon: None,
            intervals: None,
            mesh_span: None,
            integrator: Integrator::Euler,
        };
        let (mut horizon_span, mut mesh_span, mut integrator_span) = (None, None, None);
        for item in &p.items {
            match item {
                ast::ProblemItem::Horizon(h) => {
                    let span = match h {
                        ast::Horizon::Fixed { span, .. } | ast::Horizon::Free { span, .. } => *span,
                    };
                    if let Some(first) = horizon_span {
                        self.duplicate("horizon", span, first);
                        continue;
                    }
                    horizon_span = Some(span);
                    setup.horizon = self.horizon(h);
                }
                ast::ProblemItem::Mesh(e, span) => {
                    if let Some(first) = mesh_span {
                        self.duplicate("mesh", *span, first);
                        continue;
                    }
                    mesh_span = Some(*span);
                    if let Some(n) =
                        self.const_int_at_most(e, "the number of mesh intervals", MAX_INTERVALS)
                    {
                        if n == 0 {
                            self.error(
                                Diagnostic::error(e.span, format!("the mesh needs between 1 and {MAX_INTERVALS} intervals, found 0"))
                                    .with_label("bad mesh size"),
                            );
                        } else {
                            setup.intervals = Some(n);
                        }
                    }
                }
                ast::ProblemItem::Integrator(id, span) => {
                    if let Some(first) = integrator_span {
                        self.duplicate("integrator", *span, first);
                        continue;
                    }
                    integrator_span = Some(*span);
                    match Integrator::ALL.iter().find(|i| i.name() == id.name) {
                        Some(i) => setup.integrator = *i,
                        None => {
                            let names: Vec<&str> =
                                Integrator::ALL.iter().map(|i| i.name()).collect();
                            let mut d = Diagnostic::error(
                                id.span,
                                format!("unknown integrator `{}`", id.name),
                            )
                            .with_label("not an integrator")
                            .with_note(format!("integrators: {}", names.join(", ")));
                            if let Some(help) = super::did_you_mean(&id.name, names.iter().copied())
                            {
                                d = d.with_help(help);
                            }
                            self.error(d);
                        }
                    }
                }
                _ => {}
            }
        }
        if horizon_span.is_none() {
            self.error(
                Diagnostic::error(p.name.span, format!("problem `{}` has no horizon", p.name.name))
                    .with_label("no `horizon`")
                    .with_help("add `horizon 2.0` (a fixed duration) or `horizon free T in [0.1, 10]` (a free final time)"),
            );
        }
        setup.mesh_span = mesh_span;
        if mesh_span.is_none() {
            self.error(
                Diagnostic::error(
                    p.name.span,
                    format!("problem `{}` has no mesh", p.name.name),
                )
                .with_label("no `mesh`")
                .with_help(
                    "add `mesh 50`: the number of intervals N (there are N + 1 mesh points)",
                ),
            );
        }
        setup
    }

    fn horizon(&mut self, h: &ast::Horizon) -> Option<Horizon> {
        match h {
            ast::Horizon::Fixed { duration, .. } => {
                let x = self.expr(duration, Place::Constant)?;
                let v = self.constant_of(&x, "the horizon")?;
                match v.as_scalar() {
                    Some(d) if d > 0.0 && d.is_finite() => Some(Horizon::Fixed(d)),
                    _ => {
                        self.error(
                            Diagnostic::error(
                                duration.span,
                                format!(
                                    "the horizon must be a positive finite duration, found {v}"
                                ),
                            )
                            .with_label("not a positive duration"),
                        );
                        None
                    }
                }
            }
            ast::Horizon::Free {
                name,
                bounds,
                init,
                span,
            } => {
                let decl = ast::Decl {
                    kind: ast::DeclKind::Var,
                    name: name.clone(),
                    ty: ast::TypeExpr {
                        kind: ast::TypeKind::Real,
                        span: name.span,
                    },
                    at_nodes: None,
                    bounds: Some(bounds.clone()),
                    init: init.clone(),
                    span: *span,
                };
                let id = self.register_decl(&decl)?;
                let Sym::Var(var) = id else { return None };
                // The final time counts as used: it scales every step.
                self.used.insert(name.span);
                self.horizon_guess = Some((var, None));
                let Some(checked) = self.decl_details(&decl, Shape::SCALAR) else {
                    // Its error is reported: other guesses may use `T` without more.
                    self.horizon_guess = Some((var, Some(1.0)));
                    return None;
                };
                let lo = checked.lower.data[0];
                if lo <= 0.0 {
                    self.error(
                        Diagnostic::error(
                            bounds.lo.span,
                            format!("the free final time needs a positive lower bound, found {lo}"),
                        )
                        .with_label("must be > 0")
                        .with_note("the step h = T / N must stay positive"),
                    );
                    return None;
                }
                if let Init::Const(g) = &checked.init {
                    let hi = checked.upper.data[0];
                    self.horizon_guess = Some((var, Some(g.data[0].clamp(lo, hi))));
                }
                self.vars[var.0] = checked;
                Some(Horizon::Free(var))
            }
        }
    }

    /// Registers a declaration's name; its details are filled by [`Self::declarations`].
    fn register_decl(&mut self, d: &ast::Decl) -> Option<Sym> {
        if let Some(prev) = self.visible_span(&d.name.name) {
            self.error(
                Diagnostic::error(d.name.span, format!("`{}` is already defined", d.name.name))
                    .with_label("redefined here")
                    .with_secondary(prev, "first defined here"),
            );
            return None;
        }
        if super::is_builtin_name(d.name.name.as_str()) {
            self.error(
                Diagnostic::error(d.name.span, format!("`{}` is a built-in name", d.name.name))
                    .with_label("cannot be redefined"),
            );
            return None;
        }
        if let Some(at) = d.at_nodes.filter(|_| d.kind != ast::DeclKind::Control) {
            let why = match d.kind {
                ast::DeclKind::State => "a state has a value at every mesh point already",
                _ => "a var is one value, constant in time",
            };
            self.error(
                Diagnostic::error(
                    at,
                    format!("`at nodes` is for controls, not a {}", d.kind.word()),
                )
                .with_label("only a control can be placed at the nodes")
                .with_note(why),
            );
        }
        let placeholder = Decl {
            name: d.name.name.clone(),
            shape: Shape::SCALAR,
            lower: Value::scalar(f64::NEG_INFINITY),
            upper: Value::scalar(f64::INFINITY),
            init: Init::Const(Value::scalar(0.0)),
            entry_names: None,
            span: d.span,
        };
        let sym = match d.kind {
            ast::DeclKind::State => {
                self.states.push(placeholder);
                Sym::State(StateId(self.states.len() - 1))
            }
            ast::DeclKind::Control if d.at_nodes.is_some() => {
                self.node_controls.push(placeholder);
                Sym::NodeControl(NodeControlId(self.node_controls.len() - 1))
            }
            ast::DeclKind::Control => {
                self.controls.push(placeholder);
                Sym::Control(ControlId(self.controls.len() - 1))
            }
            ast::DeclKind::Var => {
                self.vars.push(placeholder);
                Sym::Var(VarId(self.vars.len() - 1))
            }
        };
        self.problem_names
            .insert(d.name.name.clone(), (sym.clone(), d.name.span));
        self.decl_spans.push((sym.clone(), d.name.span));
        Some(sym)
    }

    fn declarations(&mut self, p: &ast::Problem) {
        let decls: Vec<(&ast::Decl, Sym)> = p
            .items
            .iter()
            .filter_map(|i| match i {
                ast::ProblemItem::Decl(d) => Some(d),
                _ => None,
            })
            .filter_map(|d| self.register_decl(d).map(|s| (d, s)))
            .collect();
        for (d, sym) in decls {
            let checked = self
                .shape_of(&d.ty)
                .and_then(|shape| self.decl_details(d, shape));
            let Some(checked) = checked else {
                // Uses of a broken declaration must not cascade into more errors.
                self.bad_decls.insert(d.name.span);
                continue;
            };
            match sym {
                Sym::State(id) => self.states[id.0] = checked,
                Sym::Control(id) => self.controls[id.0] = checked,
                Sym::NodeControl(id) => self.node_controls[id.0] = checked,
                Sym::Var(id) => self.vars[id.0] = checked,
                _ => {}
            }
        }
    }

    /// Bounds (broadcast, lower <= upper) and the initial guess of a declaration.
    fn decl_details(&mut self, d: &ast::Decl, shape: Shape) -> Option<Decl> {
        let name = &d.name.name;
        let kind = d.kind.word();
        // The bounds and the guess, each of `shape`.
        if !self.charge(shape.len().saturating_mul(3), d.ty.span) {
            return None;
        }
        let (lower, upper) = match &d.bounds {
            None => (
                Value::filled(shape, f64::NEG_INFINITY),
                Value::filled(shape, f64::INFINITY),
            ),
            Some(b) => {
                let lo = self.bound(&b.lo, shape, name, kind, "lower");
                let hi = self.bound(&b.hi, shape, name, kind, "upper");
                let (lo, hi) = (lo?, hi?);
                if let Some(i) = (0..shape.len()).find(|&i| lo.data[i] > hi.data[i]) {
                    let at = if shape.is_scalar() {
                        String::new()
                    } else {
                        format!(" at entry {i}")
                    };
                    self.error(
                        Diagnostic::error(
                            b.span,
                            format!(
                                "the bounds of {kind} `{name}` are empty{at}: lower {} > upper {}",
                                fmt_num(lo.data[i]),
                                fmt_num(hi.data[i])
                            ),
                        )
                        .with_label("lower bound above upper bound"),
                    );
                    return None;
                }
                if let Some(i) = (0..shape.len())
                    .find(|&i| lo.data[i] == f64::INFINITY || hi.data[i] == f64::NEG_INFINITY)
                {
                    self.error(
                        Diagnostic::error(
                            b.span,
                            format!(
                                "the bounds of {kind} `{name}` leave no finite value at entry {i}"
                            ),
                        )
                        .with_label("a lower bound of inf or an upper bound of -inf"),
                    );
                    return None;
                }
                (lo, hi)
            }
        };
        let init = match &d.init {
            Some(e) => self.init(e, shape, d.kind, name)?,
            None => {
                // Zero, moved into the bounds.
                let data = (0..shape.len())
                    .map(|i| 0f64.clamp(lower.data[i], upper.data[i]))
                    .collect();
                Init::Const(Value { shape, data })
            }
        };
        let entry_names = self.robot_entry_names(&d.ty, shape);
        Some(Decl {
            name: name.clone(),
            shape,
            lower,
            upper,
            init,
            entry_names,
            span: d.span,
        })
    }

    fn bound(
        &mut self,
        e: &ast::Expr,
        shape: Shape,
        name: &str,
        kind: &str,
        which: &str,
    ) -> Option<Value> {
        let x = self.expr(e, Place::Constant)?;
        let v = self.constant_of(&x, &format!("a {which} bound"))?;
        match v.broadcast(shape) {
            Some(v) => Some(v),
            None => {
                self.error(
                    Diagnostic::error(
                        e.span,
                        format!(
                            "the {which} bound of {kind} `{name}` is {}, but `{name}` is {shape}",
                            v.shape
                        ),
                    )
                    .with_label(format!("this is {}", v.shape))
                    .with_help(
                        "a bound is a scalar (applied to every entry) or has the declared shape",
                    ),
                );
                None
            }
        }
    }

    /// The entry names of a vector sized by a robot's `nq`, `nv` or `nu`.
    fn robot_entry_names(&self, ty: &ast::TypeExpr, shape: Shape) -> Option<Vec<String>> {
        let ast::TypeKind::Vec(size) = &ty.kind else {
            return None;
        };
        let ast::ExprKind::Path(path) = &size.kind else {
            return None;
        };
        let [robot, member] = path.as_slice() else {
            return None;
        };
        let r = self.robots.iter().find(|r| r.name == robot.name)?;
        let names = super::robots::entry_names(&member.name, &r.summary)?;
        (names.len() == shape.len()).then_some(names)
    }

    fn init(
        &mut self,
        e: &ast::Expr,
        shape: Shape,
        kind: ast::DeclKind,
        name: &str,
    ) -> Option<Init> {
        let fits = |c: &mut Self, v: Value, span: Span| -> Option<Value> {
            let vs = v.shape;
            if let Some(x) = v.data.iter().find(|x| x.is_infinite()) {
                c.error(
                    Diagnostic::error(span, format!("the initial guess of `{name}` is {x}"))
                        .with_label("infinite here")
                        .with_help("a guess must be finite: the solver starts from it"),
                );
                return None;
            }
            let out = v.broadcast(shape);
            if out.is_none() {
                c.error(
                    Diagnostic::error(
                        span,
                        format!("the initial guess of `{name}` is {vs}, but `{name}` is {shape}"),
                    )
                    .with_label(format!("this is {vs}")),
                );
            }
            out
        };
        if let ast::ExprKind::Call { callee, args } = &e.kind
            && callee.len() == 1
            && callee[0].name == "linspace"
        {
            if kind == ast::DeclKind::Var {
                self.error(
                    Diagnostic::error(
                        e.span,
                        format!("var `{name}` is a single value; it cannot follow `linspace`"),
                    )
                    .with_label("not time-varying"),
                );
                return None;
            }
            if args.len() != 2 {
                self.error(Diagnostic::error(
                    e.span,
                    "`linspace` takes 2 arguments: the values at t = 0 and at the final time",
                ));
                return None;
            }
            let a = self.expr(&args[0], Place::Init);
            let b = self.expr(&args[1], Place::Init);
            let (a, b) = (a?, b?);
            let va = self.constant_of(&a, "a linspace end")?;
            let vb = self.constant_of(&b, "a linspace end")?;
            let va = fits(self, va, a.span);
            let vb = fits(self, vb, b.span);
            return Some(Init::Linspace(va?, vb?));
        }
        let x = self.expr(e, Place::Init)?;
        if let Some(v) = x.as_const() {
            return Some(Init::Const(fits(self, v.clone(), x.span)?));
        }
        if kind == ast::DeclKind::Var {
            self.error(
                Diagnostic::error(
                    e.span,
                    format!("var `{name}` is a single value; its guess cannot depend on `t`"),
                )
                .with_label("time-varying guess"),
            );
            return None;
        }
        if x.shape != shape && !x.shape.is_scalar() {
            self.error(
                Diagnostic::error(
                    x.span,
                    format!(
                        "the initial guess of `{name}` is {}, but `{name}` is {shape}",
                        x.shape
                    ),
                )
                .with_label(format!("this is {}", x.shape)),
            );
            return None;
        }
        Some(Init::OfTime(x))
    }

    fn problem_let(&mut self, l: &ast::Let) {
        let Some(value) = self.expr(&l.value, Place::Stage) else {
            // Names that depend on a broken let stay silent.
            let sym = Sym::Let(LetId(usize::MAX), Shape::SCALAR);
            self.problem_names
                .insert(l.name.name.clone(), (sym, l.name.span));
            self.bad_decls.insert(l.name.span);
            return;
        };
        if let Some(prev) = self.visible_span(&l.name.name) {
            self.error(
                Diagnostic::error(l.name.span, format!("`{}` is already defined", l.name.name))
                    .with_label("redefined here")
                    .with_secondary(prev, "first defined here"),
            );
            return;
        }
        if super::is_builtin_name(l.name.name.as_str()) {
            self.error(
                Diagnostic::error(l.name.span, format!("`{}` is a built-in name", l.name.name))
                    .with_label("cannot be redefined"),
            );
            return;
        }
        let id = LetId(self.lets.len());
        let shape = value.shape;
        self.lets.push(LetDef {
            name: l.name.name.clone(),
            value,
            span: l.span,
        });
        let sym = Sym::Let(id, shape);
        self.problem_names
            .insert(l.name.name.clone(), (sym.clone(), l.name.span));
        self.decl_spans.push((sym, l.name.span));
    }

    fn dynamics(&mut self, p: &ast::Problem) -> Option<Vec<Equation>> {
        let mut equations = Vec::new();
        let mut ok = true;
        let mut rows = 0;
        let mut any_block = None;
        let mut with_der = vec![false; self.states.len()];
        for item in &p.items {
            let ast::ProblemItem::Dynamics(eqs, span) = item else {
                continue;
            };
            any_block.get_or_insert(*span);
            for rel in eqs {
                match self.equation(rel) {
                    Some(eq) => {
                        rows += eq.lhs.shape.len().max(eq.rhs.shape.len());
                        mark_der(&eq.lhs, &mut with_der);
                        mark_der(&eq.rhs, &mut with_der);
                        equations.push(eq);
                    }
                    None => ok = false,
                }
            }
        }
        if !ok {
            return None;
        }
        let nx: usize = self.states.iter().map(|s| s.shape.len()).sum();
        let Some(block) = any_block else {
            if nx > 0 {
                self.error(
                    Diagnostic::error(
                        p.name.span,
                        format!("problem `{}` has states but no dynamics", p.name.name),
                    )
                    .with_label("no `dynamics { ... }`")
                    .with_help("add `dynamics { der(x) == f(x, u) }`"),
                );
                return None;
            }
            return Some(equations);
        };
        let mut missing = false;
        for (i, has) in with_der.iter().enumerate() {
            if !has
                && !self
                    .bad_decls
                    .contains(&self.problem_span_of(Sym::State(StateId(i))))
            {
                let s = &self.states[i];
                self.diags.push(
                    Diagnostic::error(s.span, format!("state `{}` has no dynamics", s.name))
                        .with_label(format!("no `der({})` in the dynamics", s.name))
                        .with_secondary(block, "dynamics here")
                        .with_help("every state needs an equation with its derivative; a constant decision is a `var`"),
                );
                missing = true;
            }
        }
        if missing {
            return None;
        }
        if rows != nx && self.bad_decls.is_empty() {
            let plural = |n: usize, one: &str, many: &str| {
                format!("{n} {}", if n == 1 { one } else { many })
            };
            self.error(
                Diagnostic::error(
                    block,
                    format!(
                        "the dynamics have {}, but the states have {}",
                        plural(rows, "equation row", "equation rows"),
                        plural(nx, "entry", "entries")
                    ),
                )
                .with_label(format!("{rows} rows"))
                .with_note("each state entry needs exactly one equation row"),
            );
            return None;
        }
        Some(equations)
    }

    fn problem_span_of(&self, sym: Sym) -> Span {
        self.decl_spans
            .iter()
            .find(|(s, _)| *s == sym)
            .map(|(_, sp)| *sp)
            .unwrap_or_default()
    }

    fn equation(&mut self, rel: &ast::Relation) -> Option<Equation> {
        let [(op, op_span, rhs)] = rel.rest.as_slice() else {
            self.error(
                Diagnostic::error(rel.span, "a dynamics equation has one `==`")
                    .with_label("chained relation")
                    .with_help("bounds go in `always:` constraints"),
            );
            return None;
        };
        if *op != RelOp::Eq {
            self.error(
                Diagnostic::error(
                    *op_span,
                    format!("dynamics are equations, found `{}`", op.symbol()),
                )
                .with_label("expected `==`")
                .with_help("inequalities go in `always:` constraints"),
            );
            return None;
        }
        let lhs = self.expr(&rel.first, Place::Dynamics);
        let rhs = self.expr(rhs, Place::Dynamics);
        let (lhs, rhs) = (lhs?, rhs?);
        if lhs.shape != rhs.shape && !lhs.shape.is_scalar() && !rhs.shape.is_scalar() {
            self.error(self.relation_mismatch(&lhs, &rhs, rel.span));
            return None;
        }
        if !(lhs.uses | rhs.uses).has(Uses::DER) {
            self.error(
                Diagnostic::error(rel.span, "this dynamics equation has no `der`")
                    .with_label("no derivative")
                    .with_help("algebraic conditions go in `always:` constraints"),
            );
            return None;
        }
        Some(Equation {
            lhs,
            rhs,
            span: rel.span,
        })
    }

    pub(super) fn relation_mismatch(&self, a: &Expr, b: &Expr, span: Span) -> Diagnostic {
        Diagnostic::error(span, format!("cannot compare {} with {}", a.shape, b.shape))
            .with_label("the sides differ in shape")
            .with_secondary(a.span, format!("this is {}", a.shape))
            .with_secondary(b.span, format!("this is {}", b.shape))
            .with_help("both sides need the same shape, or one side is a scalar")
    }

    /// The sense and checked expression of `minimize e`, `maximize e` or `find feasible`;
    /// `None` after an error.
    fn objective_expr(&mut self, kind: &ast::ObjectiveKind) -> Option<(Sense, Option<Expr>)> {
        let (sense, e) = match kind {
            ast::ObjectiveKind::Minimize(e) => (Sense::Minimize, e),
            ast::ObjectiveKind::Maximize(e) => (Sense::Maximize, e),
            ast::ObjectiveKind::Feasible => return Some((Sense::Feasible, None)),
        };
        let x = self.expr(e, Place::Objective)?;
        if !x.shape.is_scalar() {
            self.error(
                Diagnostic::error(
                    x.span,
                    format!("the objective must be a scalar, found {}", x.shape),
                )
                .with_label("not a scalar")
                .with_help("sum the entries, e.g. `sum(dot(u, u))`"),
            );
            return None;
        }
        if x.uses.is_constant() {
            self.diags.push(
                Diagnostic::warning(x.span, "the objective is a constant")
                    .with_label("does not depend on any decision")
                    .with_help("write `find feasible` if any feasible point will do"),
            );
        }
        Some((sense, Some(x)))
    }

    /// `then minimize e within tol` after a first objective of sense `first`.
    fn second_stage(&mut self, t: &ast::ThenStage, first: Sense) -> Option<SecondStage> {
        if first == Sense::Feasible {
            self.error(
                Diagnostic::error(t.span, "`find feasible` has no optimum to keep")
                    .with_label("a second stage needs a first objective")
                    .with_help("write `minimize e` (or `maximize e`) for the second stage alone"),
            );
            return None;
        }
        let (sense, expr) = self.objective_expr(&t.kind)?;
        let x = self.expr(&t.within, Place::Constant)?;
        let v = self.constant_of(&x, "the tolerance of `within`")?;
        let within = match v.as_scalar() {
            Some(w) if (0.0..1.0).contains(&w) => w,
            _ => {
                self.error(
                    Diagnostic::error(
                        t.within.span,
                        format!("the tolerance of `within` must be a number in [0, 1), found {v}"),
                    )
                    .with_label("not a relative tolerance")
                    .with_help(
                        "e.g. `within 1e-3`: the first objective may lose 0.1% of its optimum",
                    ),
                );
                return None;
            }
        };
        Some(SecondStage {
            sense,
            expr: expr?,
            within,
            span: t.span,
        })
    }

    fn objective(&mut self, p: &ast::Problem) -> Option<Objective> {
        let mut found: Option<(Objective, Span)> = None;
        let mut failed = false;
        for item in &p.items {
            let ast::ProblemItem::Objective(o) = item else {
                continue;
            };
            if let Some((_, first)) = &found {
                let first = *first;
                self.error(
                    Diagnostic::error(o.span, "a problem has one objective")
                        .with_label("second objective")
                        .with_secondary(first, "first objective here"),
                );
                continue;
            }
            let Some((sense, expr)) = self.objective_expr(&o.kind) else {
                failed = true;
                continue;
            };
            let second = match &o.then {
                None => None,
                Some(t) => match self.second_stage(t, sense) {
                    Some(second) => Some(Box::new(second)),
                    None => {
                        failed = true;
                        continue;
                    }
                },
            };
            found = Some((
                Objective {
                    sense,
                    expr,
                    second,
                    span: o.span,
                },
                o.span,
            ));
        }
        if failed {
            return None;
        }
        match found {
            Some((o, _)) => Some(o),
            None => {
                self.error(
                    Diagnostic::error(
                        p.name.span,
                        format!("problem `{}` has no objective", p.name.name),
                    )
                    .with_label("no objective")
                    .with_help("add `minimize ...`, `maximize ...` or `find feasible`"),
                );
                None
            }
        }
    }
}

fn fmt_num(x: f64) -> String {
    Value::scalar(x).to_string()
}

/// Marks the states whose derivative an expression contains.
fn mark_der(e: &Expr, seen: &mut [bool]) {
    let mut stack = vec![e];
    while let Some(x) = stack.pop() {
        if !x.uses.has(Uses::DER) {
            continue;
        }
        if let ExprKind::Der(id) = x.kind
            && let Some(s) = seen.get_mut(id.0)
        {
            *s = true;
        }
        super::expr::children(x, &mut stack);
    }
}
