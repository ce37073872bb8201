//! Top-level definitions: registration (duplicates are errors), lazy resolution of
//! consts, params (with `--set` overrides), function signatures and robots.

use super::*;
use crate::robot::{RobotSummary, UrdfSource};
use crate::std_lib;

impl<'a> Checker<'a> {
    /// Registers every top-level name of every module; duplicates are errors.
    pub(super) fn register_globals(&mut self) {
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
                            generic: f.params.iter().any(|p| p.ty.kind.is_binding()),
                            instance: None,
                        });
                        (GlobalKind::Fn, &f.name, self.fns.len() - 1)
                    }
                    ast::Item::Robot(r) => (GlobalKind::Robot, &r.name, 0),
                    // Blocks are expanded into the problems before checking (blocks.rs).
                    ast::Item::Import(_) | ast::Item::Problem(_) | ast::Item::Block(_) => continue,
                };
                if is_builtin_name(name.name.as_str()) {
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
                    item,
                    index,
                    resolution: Resolution::Pending,
                });
            }
        }
    }

    pub(super) fn check_overrides(&mut self) {
        let overrides = self.overrides.clone();
        for (i, (name, _, span)) in overrides.iter().enumerate() {
            if let Some((_, _, first)) = overrides[..i].iter().find(|(n, _, _)| n == name) {
                self.error(
                    Diagnostic::error(*span, format!("`--set {name}` is given twice"))
                        .with_label("second value")
                        .with_secondary(*first, "first value")
                        .with_help("give each param once"),
                );
                continue;
            }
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
                    d = match did_you_mean(name, params.iter().copied()) {
                        Some(help) => d.with_help(help),
                        None if params.is_empty() => d.with_note("this problem declares no params"),
                        None => d.with_note(format!("params: {}", params.join(", "))),
                    };
                    self.error(d);
                }
            }
        }
    }

    /// Resolves a global on first use; cycles between definitions are errors.
    pub(super) fn resolve(&mut self, g: usize) -> Option<Sym> {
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

    pub(super) fn resolve_item(&mut self, g: usize) -> Option<Sym> {
        let item = self.globals[g].item;
        match item {
            ast::Item::Const(c) => {
                // `const feet = ["LF_FOOT", "RF_FOOT"]`: a list of frame names, for loops and
                // `frames` parameters.
                if let ast::ExprKind::Matrix {
                    rows,
                    is_matrix: false,
                } = &c.value.kind
                    && rows.len() == 1
                    && !rows[0].is_empty()
                    && rows[0]
                        .iter()
                        .all(|e| matches!(e.kind, ast::ExprKind::Str(_)))
                {
                    let list = rows[0]
                        .iter()
                        .filter_map(|e| match &e.kind {
                            ast::ExprKind::Str(s) => Some((s.clone(), e.span)),
                            _ => None,
                        })
                        .collect();
                    return Some(Sym::Frames(list));
                }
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
                if !self.charge(shape.len(), p.ty.span) {
                    return None;
                }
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
                if self.fns[index].generic {
                    // Its sizes may name its robot (`vec[r.nq]`): each call has its own.
                    return Some(Sym::Fn(index));
                }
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
    pub(super) fn constant_of(&mut self, x: &Expr, what: &str) -> Option<Value> {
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
    pub(super) fn shape_of(&mut self, ty: &ast::TypeExpr) -> Option<Shape> {
        let size = |c: &mut Self, e: &ast::Expr| -> Option<usize> {
            let n = c.const_int(e, "a size")?;
            if n == 0 {
                c.error(Diagnostic::error(e.span, "a size must be at least 1").with_label("zero"));
                return None;
            }
            Some(n)
        };
        let shape = match &ty.kind {
            ast::TypeKind::Real => Shape::SCALAR,
            ast::TypeKind::Vec(n) => Shape::vec(size(self, n)?),
            ast::TypeKind::Mat(r, c) => {
                let r = size(self, r);
                let c = size(self, c);
                Shape::mat(r?, c?)
            }
            ast::TypeKind::Robot | ast::TypeKind::Frame | ast::TypeKind::Frames => {
                let what = match ty.kind {
                    ast::TypeKind::Robot => "a robot",
                    ast::TypeKind::Frame => "a frame",
                    _ => "a frame list",
                };
                self.error(
                    Diagnostic::error(ty.span, format!("only a function parameter can be {what}"))
                        .with_label("not a value type")
                        .with_help("write `fn NAME(r: robot, q: vec[r.nq], foot: frame) -> ...` and pass the robot and frame names at the call"),
                );
                return None;
            }
            ast::TypeKind::State | ast::TypeKind::Control => {
                self.error(
                    Diagnostic::error(ty.span, "only a block parameter can name a state or a control")
                        .with_label("not a value type")
                        .with_help("write `block NAME(x: state, u: control) { ... }` and `use NAME(x, u)` in the problem"),
                );
                return None;
            }
            ast::TypeKind::Enum(_) => {
                self.error(
                    Diagnostic::error(ty.span, "only a param can be a choice")
                        .with_label("`enum` here")
                        .with_help(
                            "declare `param NAME: enum[a, b] = a` and compare it in an `if`",
                        ),
                );
                return None;
            }
        };
        self.fits(shape, ty.span).then_some(shape)
    }

    pub(super) fn robot(&mut self, g: usize, r: &'a ast::RobotDecl) -> Option<Sym> {
        let base = match &r.base {
            None => BaseKind::Fixed,
            Some(b) if b.name == "fixed" => BaseKind::Fixed,
            Some(b) if b.name == "floating_mrp" => BaseKind::FloatingMrp,
            Some(b) => {
                let mut d = Diagnostic::error(b.span, format!("unknown base `{}`", b.name))
                    .with_label("expected `fixed` or `floating_mrp`");
                if let Some(help) = did_you_mean(&b.name, ["fixed", "floating_mrp"]) {
                    d = d.with_help(help);
                }
                self.error(d);
                return None;
            }
        };
        let module = &self.modules[self.globals[g].module];
        let source = match &r.source {
            ast::RobotSource::Std(parts) => {
                let name: Vec<&str> = parts.iter().map(|p| p.name.as_str()).collect();
                let name = name.join(".");
                match std_lib::locate(&std_lib::robot_file(&name)) {
                    Some(std_lib::Located::Embedded(text)) => UrdfSource::Text {
                        name: format!("std.{name}"),
                        text,
                    },
                    Some(std_lib::Located::Disk(path)) => UrdfSource::File(path),
                    None => {
                        let known = std_lib::robot_names();
                        let mut d = Diagnostic::error(
                            r.source_span,
                            format!("the standard library has no robot `std.{name}`"),
                        )
                        .with_label("unknown robot");
                        if let Some(note) = std_lib::override_note() {
                            d = d.with_note(note);
                        }
                        d = match did_you_mean(
                            &format!("std.{name}"),
                            known.iter().map(String::as_str),
                        ) {
                            Some(help) => d.with_help(help),
                            None if known.is_empty() => d,
                            None => d.with_help(format!("available: {}", known.join(", "))),
                        };
                        self.error(d);
                        return None;
                    }
                }
            }
            ast::RobotSource::Path(p) => UrdfSource::File(match &module.dir {
                Some(d) => d.join(p),
                None => PathBuf::from(p),
            }),
        };
        match source.load(base) {
            Ok(model) => {
                self.robots.push(Robot {
                    name: r.name.name.clone(),
                    source,
                    base,
                    summary: RobotSummary::of(&model),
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
                } else if let Some(note) = std_lib::override_note() {
                    d = d.with_note(note);
                }
                self.error(d);
                None
            }
        }
    }
}
