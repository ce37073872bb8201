//! Loading a file with its imports: `import std.NAME` from the standard library
//! ([`crate::std_lib`]), `import "relative.brace"` from disk relative to the importing
//! file. Cycles and missing files are reported at the import that caused them.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use crate::diagnostics::{Diagnostic, FileId, SourceMap, Span};
use crate::std_lib;
use crate::syntax::{self, ast};

/// The std module (`std.NAME`) that defines function `name`, if one does.
pub fn std_module_defining(name: &str) -> Option<String> {
    std_lib::module_names().into_iter().find(|module| {
        let file = std_lib::module_file(module.trim_start_matches("std."));
        let Some(text) = std_lib::text(&file) else {
            return false;
        };
        syntax::parse(FileId(u32::MAX), &text).is_ok_and(|ast| {
            ast.items
                .iter()
                .any(|i| matches!(i, ast::Item::Fn(f) if f.name.name == name))
        })
    })
}

/// Imports may nest at most this deep.
const MAX_IMPORT_DEPTH: usize = 64;

/// One parsed file and the modules it imports.
#[derive(Debug)]
pub struct Module {
    pub file: FileId,
    pub ast: ast::File,
    pub imports: Vec<(usize, Span)>,
    /// Directory that relative paths in this file resolve against.
    pub dir: Option<PathBuf>,
    pub is_std: bool,
}

impl Module {
    /// The module with the items `keep` keeps, each problem's items replaced by
    /// `problem_items` of them: how the passes before checking (blocks, cases) rewrite it.
    pub fn rewrite(
        &self,
        keep: impl Fn(&ast::Item) -> bool,
        mut problem_items: impl FnMut(&[ast::ProblemItem]) -> Vec<ast::ProblemItem>,
    ) -> Module {
        let items = self
            .ast
            .items
            .iter()
            .filter(|i| keep(i))
            .map(|i| match i {
                ast::Item::Problem(p) => ast::Item::Problem(ast::Problem {
                    name: p.name.clone(),
                    items: problem_items(&p.items),
                    span: p.span,
                }),
                other => other.clone(),
            })
            .collect();
        Module {
            file: self.file,
            ast: ast::File {
                items,
                span: self.ast.span,
            },
            imports: self.imports.clone(),
            dir: self.dir.clone(),
            is_std: self.is_std,
        }
    }
}

pub struct Loader<'a> {
    pub sources: &'a mut SourceMap,
    pub diagnostics: Vec<Diagnostic>,
    pub modules: Vec<Module>,
    by_key: HashMap<String, usize>,
    /// Keys of the modules being loaded, outermost first, for cycle reports.
    stack: Vec<(String, String)>,
}

impl<'a> Loader<'a> {
    pub fn new(sources: &'a mut SourceMap) -> Loader<'a> {
        Loader {
            sources,
            diagnostics: Vec::new(),
            modules: Vec::new(),
            by_key: HashMap::new(),
            stack: Vec::new(),
        }
    }

    /// Loads the main file (already in the source map) and everything it imports.
    /// Returns the index of the main module, or `None` if it did not parse.
    pub fn load_main(&mut self, file: FileId, dir: Option<PathBuf>) -> Option<usize> {
        let key = match self.sources.get(file).and_then(|f| f.path.clone()) {
            Some(p) => canonical_key(&p),
            None => format!("<main {}>", file.0),
        };
        let name = self
            .sources
            .get(file)
            .map_or_else(String::new, |f| f.name.clone());
        self.visit(key, name, file, dir, false)
    }

    fn visit(
        &mut self,
        key: String,
        name: String,
        file: FileId,
        dir: Option<PathBuf>,
        is_std: bool,
    ) -> Option<usize> {
        let text = self
            .sources
            .get(file)
            .map(|f| f.text.clone())
            .unwrap_or_default();
        let parsed = match syntax::parse(file, &text) {
            Ok(ast) => ast,
            Err(d) => {
                self.diagnostics.push(*d);
                return None;
            }
        };
        let index = self.modules.len();
        self.modules.push(Module {
            file,
            ast: parsed,
            imports: Vec::new(),
            dir: dir.clone(),
            is_std,
        });
        self.by_key.insert(key.clone(), index);
        self.stack.push((key, name));
        let imports: Vec<ast::Import> = self.modules[index]
            .ast
            .items
            .iter()
            .filter_map(|i| match i {
                ast::Item::Import(imp) => Some(imp.clone()),
                _ => None,
            })
            .collect();
        for imp in imports {
            if let Some(target) = self.import(&imp, dir.as_deref()) {
                self.modules[index].imports.push((target, imp.span));
            }
        }
        self.stack.pop();
        Some(index)
    }

    fn import(&mut self, imp: &ast::Import, dir: Option<&Path>) -> Option<usize> {
        if self.stack.len() >= MAX_IMPORT_DEPTH {
            self.diagnostics.push(
                Diagnostic::error(
                    imp.target_span,
                    format!("imports nest more than {MAX_IMPORT_DEPTH} deep"),
                )
                .with_label("one import too many"),
            );
            return None;
        }
        let (key, name, path, text, is_std) = match &imp.target {
            ast::ImportTarget::Std(parts) => {
                let joined: Vec<&str> = parts.iter().map(|p| p.name.as_str()).collect();
                let joined = joined.join(".");
                match std_lib::locate(&std_lib::module_file(&joined)) {
                    Some(std_lib::Located::Embedded(text)) => (
                        format!("<std {joined}>"),
                        format!("std/{joined}.brace"),
                        None,
                        text.to_string(),
                        true,
                    ),
                    Some(std_lib::Located::Disk(path)) => {
                        let text = self.read(&path, imp)?;
                        (
                            canonical_key(&path),
                            display_name(&path),
                            Some(path),
                            text,
                            true,
                        )
                    }
                    None => {
                        let known = std_lib::module_names();
                        let wanted = format!("std.{joined}");
                        let mut d = Diagnostic::error(
                            imp.target_span,
                            format!("the standard library has no module `{wanted}`"),
                        )
                        .with_label("unknown module");
                        if let Some(note) = std_lib::override_note() {
                            d = d.with_note(note);
                        }
                        d = match super::did_you_mean(&wanted, known.iter().map(String::as_str)) {
                            Some(help) => d.with_help(help),
                            None if known.is_empty() => d,
                            None => d.with_help(format!("available: {}", known.join(", "))),
                        };
                        self.diagnostics.push(d);
                        return None;
                    }
                }
            }
            ast::ImportTarget::Path(rel) => {
                let path = match dir {
                    Some(d) => d.join(rel),
                    None => PathBuf::from(rel),
                };
                let text = self.read(&path, imp)?;
                let name = display_name(&path);
                (canonical_key(&path), name, Some(path), text, false)
            }
        };
        if let Some(pos) = self.stack.iter().position(|(k, _)| *k == key) {
            let mut chain: Vec<&str> = self.stack[pos..].iter().map(|(_, n)| n.as_str()).collect();
            chain.push(&self.stack[pos].1);
            self.diagnostics.push(
                Diagnostic::error(
                    imp.target_span,
                    format!("import cycle: {}", chain.join(" -> ")),
                )
                .with_label("this import closes the cycle")
                .with_help("move the shared declarations into a file that both import"),
            );
            return None;
        }
        if let Some(&index) = self.by_key.get(&key) {
            return Some(index);
        }
        let dir = path
            .as_ref()
            .and_then(|p| p.parent().map(Path::to_path_buf));
        let file = self.sources.add(name.clone(), path, text);
        self.visit(key, name, file, dir, is_std)
    }

    /// The text of an imported file, or a diagnostic at the import.
    fn read(&mut self, path: &Path, imp: &ast::Import) -> Option<String> {
        let error = match crate::limits::read_text(path, crate::limits::Input::Source) {
            Ok(text) => return Some(text),
            Err(e) => Diagnostic::error(
                imp.target_span,
                format!("cannot read imported file `{}`: {e}", path.display()),
            )
            .with_label("imported here")
            .with_note("relative imports resolve against the directory of the importing file"),
        };
        self.diagnostics.push(error);
        None
    }
}

fn canonical_key(path: &Path) -> String {
    std::fs::canonicalize(path)
        .unwrap_or_else(|_| path.to_path_buf())
        .display()
        .to_string()
}

/// A path as shown in diagnostics: relative to the working directory when it can be.
pub fn display_name(path: &Path) -> String {
    let cleaned = normalize(path);
    if let Ok(cwd) = std::env::current_dir()
        && let Ok(rel) = cleaned.strip_prefix(normalize(&cwd))
    {
        return rel.display().to_string();
    }
    cleaned.display().to_string()
}

/// Removes `.` and resolves `..` lexically (no file system access).
fn normalize(path: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for c in path.components() {
        match c {
            std::path::Component::CurDir => {}
            std::path::Component::ParentDir => {
                if !out.pop() {
                    out.push("..");
                }
            }
            other => out.push(other.as_os_str()),
        }
    }
    out
}
