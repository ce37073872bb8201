//! Function bodies, checked once on first need, and recursion found in the call graph.

use super::scope::Binding;
use super::*;

impl<'a> Checker<'a> {
    /// The checked body of a function, checked on first need. A generic function has
    /// none of its own: its instances have theirs.
    pub(super) fn fn_body(&mut self, f: usize) -> Option<Rc<Function>> {
        match self.fns[f].body_state {
            BODY_DONE => return self.fns[f].body.clone(),
            BODY_IN_PROGRESS | BODY_FAILED => return None,
            _ => {}
        }
        if self.fns[f].generic && self.fns[f].instance.is_none() {
            return None;
        }
        let decl = self.fns[f].decl;
        // The signature first (it may not have been resolved yet).
        let g = *self.global_names.get(decl.name.name.as_str())?;
        let of = self.fns[f].instance.as_ref().map_or(f, |i| i.0);
        if !matches!(self.resolve(g), Some(Sym::Fn(i)) if i == of) {
            self.fns[f].body_state = BODY_FAILED;
            return None;
        }
        let (param_shapes, ret) = self.fns[f].sig.clone()?;
        let bindings = self.fns[f].instance.as_ref().map(|i| i.1.clone());
        self.fns[f].body_state = BODY_IN_PROGRESS;
        let saved_locals = std::mem::take(&mut self.locals);
        let saved_fn = self.current_fn.replace(f);
        let saved_fn_lets = std::mem::take(&mut self.fn_lets);
        let saved_problem = std::mem::replace(&mut self.in_problem, false);

        let mut ok = true;
        // Bound parameters are locals naming their robot or frames; the others are the
        // values passed, numbered among themselves.
        let mut value_params = Vec::new();
        for (i, p) in decl.params.iter().enumerate() {
            match bindings.as_ref().map(|b| &b[i]) {
                Some(Binding::Robot(r)) => ok &= self.declare_local(&p.name, Sym::Robot(*r)),
                Some(Binding::Frame(name, span)) => {
                    ok &= self.declare_local(&p.name, Sym::Frame(name.clone(), *span))
                }
                Some(Binding::Frames(list)) => {
                    ok &= self.declare_local(&p.name, Sym::Frames(list.clone()))
                }
                Some(Binding::Value) | None => value_params.push(p),
            }
        }
        for (i, (p, shape)) in value_params.iter().zip(&param_shapes).enumerate() {
            ok &= self.declare_local(&p.name, Sym::FnParam(i, *shape));
        }
        for l in &decl.lets {
            match self.expr(&l.value, Place::Function) {
                Some(x) => {
                    let shape = x.shape;
                    let i = self.fn_lets.len();
                    self.fn_lets.push(x);
                    ok &= self.declare_local(&l.name, Sym::FnLet(i, shape));
                }
                None => ok = false,
            }
        }
        let body = self.expr(&decl.body, Place::Function);
        if let Some(b) = &body
            && b.shape != ret
        {
            self.error(
                Diagnostic::error(
                    b.span,
                    format!(
                        "`{}` must return {ret}, but its result is {}",
                        decl.name.name, b.shape
                    ),
                )
                .with_label(format!("this is {}", b.shape))
                .with_secondary(decl.ret.span, format!("declared to return {ret}")),
            );
            ok = false;
        }
        if self.modules[self.fns[f].module].file == self.modules[self.main].file {
            self.warn_unused_locals();
        }
        let lets = std::mem::take(&mut self.fn_lets);
        self.locals = saved_locals;
        self.current_fn = saved_fn;
        self.fn_lets = saved_fn_lets;
        self.in_problem = saved_problem;

        let result = match (body, ok) {
            (Some(body), true) => {
                let uses = lets.iter().fold(body.uses, |u, l| u | l.uses) & Uses::ROBOT;
                self.fns[f].body_uses = uses;
                Some(Rc::new(Function {
                    name: decl.name.name.clone(),
                    params: value_params
                        .iter()
                        .map(|p| p.name.name.clone())
                        .zip(param_shapes)
                        .collect(),
                    lets,
                    body,
                    ret,
                    span: decl.span,
                }))
            }
            _ => None,
        };
        self.fns[f].body_state = if result.is_some() {
            BODY_DONE
        } else {
            BODY_FAILED
        };
        self.fns[f].body = result.clone();
        result
    }

    /// Reports every cycle in the call graph once, naming the path.
    pub(super) fn report_recursion(&mut self) {
        let mut reported = vec![false; self.fns.len()];
        for start in 0..self.fns.len() {
            if reported[start] {
                continue;
            }
            // Breadth-first from start's callees; parents give the path back to start.
            let mut parent: HashMap<usize, (usize, Span)> = HashMap::new();
            let mut queue = std::collections::VecDeque::new();
            let mut closing = None;
            for &(callee, span) in &self.fns[start].calls {
                if callee == start {
                    closing = Some((start, span));
                    break;
                }
                if let std::collections::hash_map::Entry::Vacant(e) = parent.entry(callee) {
                    e.insert((start, span));
                    queue.push_back(callee);
                }
            }
            while closing.is_none() {
                let Some(f) = queue.pop_front() else { break };
                for &(callee, span) in &self.fns[f].calls {
                    if callee == start {
                        closing = Some((f, span));
                        break;
                    }
                    if let std::collections::hash_map::Entry::Vacant(e) = parent.entry(callee) {
                        e.insert((f, span));
                        queue.push_back(callee);
                    }
                }
            }
            let Some((last, span)) = closing else {
                continue;
            };
            let mut path = vec![start];
            let mut f = last;
            while f != start {
                path.push(f);
                reported[f] = true;
                f = parent.get(&f).map_or(start, |p| p.0);
            }
            path[1..].reverse();
            path.push(start);
            reported[start] = true;
            let names: Vec<&str> = path
                .iter()
                .map(|&i| self.fns[i].decl.name.name.as_str())
                .collect();
            let start_name = names[0].to_string();
            let msg = if path.len() == 2 {
                format!("function `{start_name}` calls itself")
            } else {
                format!(
                    "function `{start_name}` calls itself through {}",
                    names.join(" -> ")
                )
            };
            self.error(
                Diagnostic::error(span, msg)
                    .with_label("recursive call")
                    .with_secondary(self.fns[start].decl.name.span, "in this function")
                    .with_note("functions are inlined into the expression graph, so recursion is not allowed")
                    .with_help("write the repetition out, or use a `for` loop over constraints"),
            );
        }
    }
}

impl<'a> Checker<'a> {
    /// A call of generic function `f`: its `robot`, `frame` and `frames` arguments bound,
    /// the instance for those bindings (checked when first met, so its errors are those of
    /// this robot and these frames) and the arguments left to pass as values.
    pub(super) fn instantiate<'x>(
        &mut self,
        f: usize,
        args: &'x [ast::Expr],
        span: Span,
        place: Place,
    ) -> Option<(usize, Vec<&'x ast::Expr>)> {
        let decl = self.fns[f].decl;
        let mut bindings = Vec::new();
        let mut values = Vec::new();
        let mut ok = true;
        for (p, a) in decl.params.iter().zip(args) {
            let bound = match p.ty.kind {
                ast::TypeKind::Robot => self.robot_arg(a, place).map(Binding::Robot),
                ast::TypeKind::Frame => self.frame_arg(a, place).map(|(n, s)| Binding::Frame(n, s)),
                ast::TypeKind::Frames => self.frames_arg(a, place).map(Binding::Frames),
                _ => {
                    values.push(a);
                    Some(Binding::Value)
                }
            };
            match bound {
                Some(b) => bindings.push(b),
                None => {
                    self.bad_binding(decl, p, a, place);
                    ok = false;
                }
            }
        }
        if !ok {
            return None;
        }
        let key = (f, bindings.iter().map(Binding::key).collect::<Vec<_>>());
        if let Some(&instance) = self.instances.get(&key) {
            return (self.fns[instance].body_state != BODY_FAILED).then_some((instance, values));
        }
        let instance = self.fns.len();
        self.fns.push(FnSlot {
            decl,
            module: self.fns[f].module,
            sig: None,
            body: None,
            body_state: BODY_PENDING,
            body_uses: Uses::NONE,
            calls: Vec::new(),
            generic: true,
            instance: Some((f, bindings)),
        });
        self.instances.insert(key, instance);
        let errors_before = self.diags.len();
        self.fns[instance].sig = self.instance_sig(instance);
        if self.fns[instance].sig.is_none() {
            self.fns[instance].body_state = BODY_FAILED;
        } else {
            self.fn_body(instance);
        }
        // What went wrong inside depends on this call's robot and frames: say which call.
        let call_note = format!("in `{}` as called here", decl.name.name);
        for i in errors_before..self.diags.len() {
            let d = &self.diags[i];
            if d.is_error() && d.span != span && !d.labels.iter().any(|l| l.span == span) {
                self.diags[i] = d.clone().with_secondary(span, call_note.clone());
            }
        }
        if self.fns[instance].body_state == BODY_FAILED {
            return None;
        }
        Some((instance, values))
    }

    /// Reports an argument that does not give what parameter `p` binds (an unknown name
    /// as such).
    fn bad_binding(&mut self, decl: &ast::FnDecl, p: &ast::FnParam, a: &ast::Expr, place: Place) {
        if let ast::ExprKind::Path(path) = &a.kind
            && path.len() == 1
            && self.visible_span(&path[0].name).is_none()
        {
            self.unknown_name(&path[0], place);
            return;
        }
        if std::mem::take(&mut self.silenced_unknown) {
            return;
        }
        let (what, word, example) = match p.ty.kind {
            ast::TypeKind::Robot => (
                "a robot",
                "robot",
                "a name declared by `robot NAME = urdf(...)`",
            ),
            ast::TypeKind::Frame => ("a frame", "frame", "a frame name such as \"LF_FOOT\""),
            _ => (
                "a frame list",
                "frames",
                "a list of frame names such as [\"LF_FOOT\", \"RF_FOOT\"]",
            ),
        };
        self.error(
            Diagnostic::error(
                a.span,
                format!(
                    "argument `{}` of `{}` must be {what}",
                    p.name.name, decl.name.name
                ),
            )
            .with_label(format!("expected {example}"))
            .with_secondary(p.ty.span, format!("declared as `{word}`")),
        );
    }

    /// The shapes of an instance's value parameters and of its result, whose sizes may
    /// name its robot (`vec[r.nq]`) and count its frames (`vec[3 * len(feet)]`).
    fn instance_sig(&mut self, instance: usize) -> Option<(Vec<Shape>, Shape)> {
        let decl = self.fns[instance].decl;
        let bindings = self.fns[instance].instance.as_ref()?.1.clone();
        let saved_locals = std::mem::take(&mut self.locals);
        let saved_problem = std::mem::replace(&mut self.in_problem, false);
        let mut ok = true;
        for (p, b) in decl.params.iter().zip(&bindings) {
            let sym = match b {
                Binding::Robot(r) => Sym::Robot(*r),
                Binding::Frame(n, s) => Sym::Frame(n.clone(), *s),
                Binding::Frames(list) => Sym::Frames(list.clone()),
                Binding::Value => continue,
            };
            ok &= self.declare_local(&p.name, sym);
        }
        let mut shapes = Vec::new();
        for (p, b) in decl.params.iter().zip(&bindings) {
            if *b == Binding::Value {
                match self.shape_of(&p.ty) {
                    Some(s) => shapes.push(s),
                    None => ok = false,
                }
            }
        }
        let ret = self.shape_of(&decl.ret);
        self.locals = saved_locals;
        self.in_problem = saved_problem;
        (ok && ret.is_some()).then(|| (shapes, ret.unwrap_or(Shape::SCALAR)))
    }

    /// The robot an argument names.
    fn robot_arg(&mut self, a: &ast::Expr, place: Place) -> Option<usize> {
        match &a.kind {
            ast::ExprKind::Path(p) if p.len() == 1 => match self.lookup(&p[0], place)? {
                Sym::Robot(r) => Some(r),
                _ => None,
            },
            _ => None,
        }
    }

    /// The frame name an argument gives: a string, or a name bound to one (a loop's, or
    /// a `frame` parameter's), with the span of the string.
    pub(super) fn frame_arg(&mut self, a: &ast::Expr, place: Place) -> Option<(String, Span)> {
        match &a.kind {
            ast::ExprKind::Str(s) => Some((s.clone(), a.span)),
            ast::ExprKind::Path(p) if p.len() == 1 => match self.lookup(&p[0], place)? {
                Sym::Frame(s, span) => Some((s, span)),
                _ => None,
            },
            _ => None,
        }
    }

    /// The frame names an argument lists: `["A", "B"]` (strings or names bound to them),
    /// or a name bound to a list by a `frames` parameter.
    pub(super) fn frames_arg(
        &mut self,
        a: &ast::Expr,
        place: Place,
    ) -> Option<Vec<(String, Span)>> {
        match &a.kind {
            ast::ExprKind::Matrix {
                rows,
                is_matrix: false,
            } if rows.len() == 1 && !rows[0].is_empty() => {
                rows[0].iter().map(|e| self.frame_arg(e, place)).collect()
            }
            ast::ExprKind::Path(p) if p.len() == 1 => match self.lookup(&p[0], place)? {
                Sym::Frames(list) => Some(list),
                _ => None,
            },
            _ => None,
        }
    }
}
