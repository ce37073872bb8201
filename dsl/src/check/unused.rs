//! Warnings about declarations and imports that nothing uses.

use super::*;

impl<'a> Checker<'a> {
    pub(super) fn warn_unused_locals(&mut self) {
        let unused: Vec<(String, Span, &'static str)> = self
            .locals
            .iter()
            .filter(|l| !self.used.contains(&l.span) && !l.name.starts_with('_'))
            .map(|l| (l.name.clone(), l.span, l.sym.kind_word()))
            .collect();
        for (name, span, kind) in unused {
            self.diags.push(
                Diagnostic::warning(span, format!("{kind} `{name}` is never used"))
                    .with_label("unused")
                    .with_help(format!("remove it, or name it `_{name}`")),
            );
        }
    }

    /// Warns about declarations of the main file that nothing uses, and about imports
    /// from which nothing is used.
    pub(super) fn warn_unused(&mut self) {
        let main_file = self.modules[self.main].file;
        let mut warnings = Vec::new();
        for g in &self.globals {
            if g.module == self.main
                && !self.used.contains(&g.name.span)
                && !self.choices.mentioned.borrow().contains(&g.name.name)
                && !g.name.name.starts_with('_')
            {
                let kind = match g.kind {
                    GlobalKind::Const => "const",
                    GlobalKind::Param => "param",
                    GlobalKind::Fn => "function",
                    GlobalKind::Robot => "robot",
                };
                warnings.push(
                    Diagnostic::warning(
                        g.name.span,
                        format!("{kind} `{}` is never used", g.name.name),
                    )
                    .with_label("unused")
                    .with_help(format!("remove it, or name it `_{}`", g.name.name)),
                );
            }
        }
        for &(target, span) in &self.modules[self.main].imports {
            // The import brings its own names and those of its imports (imports are flat).
            let mut reach = vec![false; self.modules.len()];
            let mut stack = vec![target];
            while let Some(m) = stack.pop() {
                if !std::mem::replace(&mut reach[m], true) {
                    stack.extend(self.modules[m].imports.iter().map(|&(i, _)| i));
                }
            }
            let any_used = self
                .globals
                .iter()
                .filter(|g| reach[g.module])
                .any(|g| self.used_from_main.contains(&g.name.span));
            if !any_used {
                warnings.push(
                    Diagnostic::warning(span, "nothing from this import is used")
                        .with_label("unused import"),
                );
            }
        }
        for (sym, span) in &self.decl_spans {
            if span.file == main_file && !self.used.contains(span) {
                warnings.push(
                    Diagnostic::warning(
                        *span,
                        format!(
                            "{} is never used",
                            describe(sym, &self.problem_names, *span)
                        ),
                    )
                    .with_label("unused"),
                );
            }
        }
        self.diags.extend(warnings);
    }
}

fn describe(sym: &Sym, names: &HashMap<String, (Sym, Span)>, span: Span) -> String {
    let name = names
        .iter()
        .find(|(_, (_, s))| *s == span)
        .map_or("?", |(n, _)| n.as_str());
    format!("{} `{name}`", sym.kind_word())
}
