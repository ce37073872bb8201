//! The pest grammar and the AST, in which every node carries its source span.
//!
//! [`parse`] turns text into an [`ast::File`] or a syntax [`Diagnostic`] that says which
//! tokens were expected. pest stays inside this module; nothing here knows numerics.
//!
//! ```
//! use brace_dsl::diagnostics::FileId;
//! let file = brace_dsl::syntax::parse(FileId(0), "const g = 9.81").unwrap();
//! assert_eq!(file.items.len(), 1);
//! ```

pub mod ast;
mod errors;
mod lower;

use crate::diagnostics::{Diagnostic, FileId, Span};

/// Brackets (`(`, `[`, `{`) may nest at most this deep; deeper input is rejected before
/// pest sees it, so no recursive pass can exhaust the stack.
pub const MAX_NESTING: usize = 100;
/// Expressions may be at most this deep (a product of 300 factors is 300 deep; a sum
/// that long is folded as a balanced tree, lower.rs `left_chain`).
pub const MAX_EXPR_DEPTH: u32 = 256;

#[derive(pest_derive::Parser)]
#[grammar = "syntax/brace.pest"]
struct BraceParser;

/// Parses one source file.
pub fn parse(file: FileId, text: &str) -> Result<ast::File, Box<Diagnostic>> {
    check_nesting(file, text)?;
    use pest::Parser as _;
    let mut pairs = BraceParser::parse(Rule::file, text)
        .map_err(|e| Box::new(errors::convert(file, text, e)))?;
    let Some(root) = pairs.next() else {
        return Err(Box::new(Diagnostic::error(
            Span::new(file, 0, 0),
            "empty parse",
        )));
    };
    lower::file(file, root)
}

/// Parses a lone expression (a `--set NAME=VALUE` value).
pub fn parse_expr(file: FileId, text: &str) -> Result<ast::Expr, Box<Diagnostic>> {
    check_nesting(file, text)?;
    use pest::Parser as _;
    let mut pairs = BraceParser::parse(Rule::lone_expr, text)
        .map_err(|e| Box::new(errors::convert(file, text, e)))?;
    let Some(root) = pairs.next() else {
        return Err(Box::new(Diagnostic::error(
            Span::new(file, 0, 0),
            "empty parse",
        )));
    };
    lower::lone_expr(file, root)
}

/// Rejects bracket nesting deeper than [`MAX_NESTING`], skipping strings and comments.
fn check_nesting(file: FileId, text: &str) -> Result<(), Box<Diagnostic>> {
    let bytes = text.as_bytes();
    let mut depth = 0usize;
    let mut i = 0;
    while i < bytes.len() {
        match bytes[i] {
            b'#' => {
                while i < bytes.len() && bytes[i] != b'\n' {
                    i += 1;
                }
            }
            b'"' => {
                i += 1;
                while i < bytes.len() && bytes[i] != b'"' && bytes[i] != b'\n' {
                    i += 1;
                }
            }
            b'(' | b'[' | b'{' => {
                depth += 1;
                if depth > MAX_NESTING {
                    return Err(Box::new(
                        Diagnostic::error(
                            Span::new(file, i, i + 1),
                            format!("brackets nest more than {MAX_NESTING} deep"),
                        )
                        .with_label("too deep here")
                        .with_help("name intermediate results with `let` or `const`"),
                    ));
                }
            }
            b')' | b']' | b'}' => depth = depth.saturating_sub(1),
            _ => {}
        }
        i += 1;
    }
    Ok(())
}

#[cfg(test)]
mod tests;
