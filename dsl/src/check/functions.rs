//! Function bodies, checked once on first need, and recursion found in the call graph.

use super::*;

impl<'a> Checker<'a> {
    /// The checked body of a function, checked on first need.
    pub(super) fn fn_body(&mut self, f: usize) -> Option<Rc<Function>> {
        match self.fns[f].body_state {
            BODY_DONE => return self.fns[f].body.clone(),
            BODY_IN_PROGRESS | BODY_FAILED => return None,
            _ => {}
        }
        let decl = self.fns[f].decl;
        // The signature first (it may not have been resolved yet).
        let g = *self.global_names.get(decl.name.name.as_str())?;
        if !matches!(self.resolve(g), Some(Sym::Fn(i)) if i == f) {
            self.fns[f].body_state = BODY_FAILED;
            return None;
        }
        let (param_shapes, ret) = self.fns[f].sig.clone()?;
        self.fns[f].body_state = BODY_IN_PROGRESS;
        let saved_locals = std::mem::take(&mut self.locals);
        let saved_fn = self.current_fn.replace(f);
        let saved_fn_lets = std::mem::take(&mut self.fn_lets);
        let saved_problem = std::mem::replace(&mut self.in_problem, false);

        let mut ok = true;
        for (i, (p, shape)) in decl.params.iter().zip(&param_shapes).enumerate() {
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
                    params: decl
                        .params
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
