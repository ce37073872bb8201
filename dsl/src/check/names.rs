//! Name lookup: locals, then the problem's declarations, then globals; declarations
//! of locals; unknown names with a guess at what was meant.

use super::*;

impl<'a> Checker<'a> {
    /// Declares a local name. Locals may shadow globals (a function parameter `mu` is
    /// fine next to a `param mu`), but not other locals or the problem's declarations.
    pub(super) fn declare_local(&mut self, name: &ast::Ident, sym: Sym) -> bool {
        let local = self
            .locals
            .iter()
            .rev()
            .find(|l| l.name == name.name)
            .map(|l| l.span);
        let problem = if self.in_problem {
            self.problem_names.get(&name.name).map(|p| p.1)
        } else {
            None
        };
        if let Some(prev) = local.or(problem) {
            self.error(
                Diagnostic::error(name.span, format!("`{}` is already defined", name.name))
                    .with_label("redefined here")
                    .with_secondary(prev, "first defined here")
                    .with_help("choose another name"),
            );
            return false;
        }
        if is_builtin_name(name.name.as_str()) {
            self.error(
                Diagnostic::error(name.span, format!("`{}` is a built-in name", name.name))
                    .with_label("cannot be redefined"),
            );
            return false;
        }
        self.locals.push(Local {
            name: name.name.clone(),
            sym,
            span: name.span,
        });
        true
    }

    /// Where a name visible here was declared.
    pub(super) fn visible_span(&self, name: &str) -> Option<Span> {
        if let Some(l) = self.locals.iter().rev().find(|l| l.name == name) {
            return Some(l.span);
        }
        if self.in_problem
            && let Some((_, span)) = self.problem_names.get(name)
        {
            return Some(*span);
        }
        self.global_names
            .get(name)
            .map(|&g| self.globals[g].name.span)
    }

    /// Resolves a name: locals, then the problem's declarations, then globals.
    pub(super) fn lookup(&mut self, id: &ast::Ident, place: Place) -> Option<Sym> {
        self.silenced_unknown = false;
        if let Some(l) = self.locals.iter().rev().find(|l| l.name == id.name) {
            self.used.insert(l.span);
            return Some(l.sym.clone());
        }
        if self.in_problem
            && place.problem_names()
            && let Some((sym, span)) = self.problem_names.get(&id.name)
        {
            self.used.insert(*span);
            if self.bad_decls.contains(span) {
                self.silenced_unknown = true;
                return None;
            }
            return Some(sym.clone());
        }
        let g = *self.global_names.get(id.name.as_str())?;
        self.used.insert(self.globals[g].name.span);
        if id.span.file == self.modules[self.main].file {
            self.used_from_main.insert(self.globals[g].name.span);
        }
        // A failed definition was reported already; `None` here must not report again.
        match self.resolve(g) {
            Some(s) => Some(s),
            None => {
                self.silenced_unknown = true;
                None
            }
        }
    }

    pub(super) fn unknown_name(&mut self, id: &ast::Ident, place: Place) {
        if std::mem::take(&mut self.silenced_unknown) {
            return;
        }
        if let Some(c) = self.choices.param(&id.name) {
            let variants: Vec<&str> = c.names().collect();
            self.error(
                Diagnostic::error(
                    id.span,
                    format!("`{}` is a choice param, not a value", id.name),
                )
                .with_label("compare it in an `if`")
                .with_help(format!(
                    "e.g. `if {} == {} {{ .. }} else {{ .. }}`",
                    id.name, variants[0]
                )),
            );
            return;
        }
        let mut d = Diagnostic::error(id.span, format!("unknown name `{}`", id.name))
            .with_label("not defined");
        if self.in_problem
            && !place.problem_names()
            && let Some((sym, _)) = self.problem_names.get(&id.name)
        {
            let what = format!("{} `{}`", sym.kind_word(), id.name);
            let d = self.trajectory_misuse(id.span, &what, place);
            self.error(d);
            return;
        }
        {
            let mut names: Vec<String> = self.locals.iter().map(|l| l.name.clone()).collect();
            if self.in_problem {
                names.extend(self.problem_names.keys().cloned());
            }
            names.extend(self.global_names.keys().map(|s| s.to_string()));
            names.extend(["pi", "inf", "t"].map(String::from));
            if let Some(help) = did_you_mean(&id.name, names.iter().map(String::as_str)) {
                d = d.with_help(help);
            }
        }
        self.error(d);
    }

    /// "unknown function": a robot function called without its robot, a function of a
    /// std module not imported, or a typo.
    pub(super) fn unknown_function(&mut self, id: &ast::Ident) {
        let name = id.name.as_str();
        let mut d = Diagnostic::error(id.span, format!("unknown function `{name}`"))
            .with_label("not defined");
        if super::robots::ROBOT_FUNCTIONS
            .iter()
            .any(|f| f.name == name)
        {
            d = match self.robots.first() {
                Some(r) => d.with_help(format!(
                    "`{name}` is a robot function: call it on a robot, `{}.{name}(...)`",
                    r.name
                )),
                None => d.with_help(format!(
                    "`{name}` is a robot function: declare `robot R = urdf(...)` and call `R.{name}(...)`"
                )),
            };
        } else if let Some(module) = modules::std_module_defining(name) {
            d = d.with_help(format!(
                "`{name}` is defined in `{module}`: add `import {module}`"
            ));
        } else {
            let candidates = self.function_names();
            if let Some(help) = did_you_mean(name, candidates.iter().map(String::as_str)) {
                d = d.with_help(help);
            }
        }
        self.error(d);
    }

    pub(super) fn function_names(&self) -> Vec<String> {
        let mut names: Vec<String> = self.fns.iter().map(|f| f.decl.name.name.clone()).collect();
        names.extend(builtin_names().map(String::from));
        names
    }

    pub(super) fn mark_used_state(&mut self, id: StateId) {
        if let Some((_, span)) = self.decl_spans.iter().find(|(s, _)| *s == Sym::State(id)) {
            self.used.insert(*span);
        }
    }
}
