//! pest errors turned into diagnostics that name the expected tokens in words.

use super::Rule;
use crate::diagnostics::{Diagnostic, FileId, Span};

/// Rules that can start an expression; reported together as "an expression".
const EXPRESSION_STARTS: &[Rule] = &[
    Rule::expr,
    Rule::term,
    Rule::unary,
    Rule::neg,
    Rule::power,
    Rule::postfix,
    Rule::number,
    Rule::string,
    Rule::matrix,
    Rule::call,
    Rule::path,
    Rule::paren,
    Rule::kw_if,
    Rule::if_expr,
    Rule::range,
    Rule::args,
    Rule::row,
    Rule::relation,
    Rule::ident,
];

/// Rules that start an item of a problem body.
const PROBLEM_ITEM_STARTS: &[Rule] = &[
    Rule::kw_horizon,
    Rule::kw_mesh,
    Rule::kw_integrator,
    Rule::decl_kind,
    Rule::kw_let,
    Rule::kw_dynamics,
    Rule::kw_minimize,
    Rule::kw_maximize,
    Rule::kw_find,
    Rule::kw_for,
    Rule::kw_at,
    Rule::kw_always,
    Rule::kw_robust,
    Rule::kw_use,
    Rule::use_item,
    Rule::problem_if,
    Rule::constraint_if,
    Rule::horizon,
    Rule::mesh,
    Rule::integrator,
    Rule::decl,
    Rule::let_stmt,
    Rule::dynamics,
    Rule::objective,
    Rule::minimize,
    Rule::maximize,
    Rule::feasible,
    Rule::for_stmt,
    Rule::timed,
    Rule::timing,
    Rule::at_start,
    Rule::at_end,
    Rule::at_index,
    Rule::always,
    Rule::robust,
];

const TOP_ITEM_STARTS: &[Rule] = &[
    Rule::kw_import,
    Rule::kw_const,
    Rule::kw_param,
    Rule::kw_fn,
    Rule::kw_block,
    Rule::kw_robot,
    Rule::kw_problem,
    Rule::import,
    Rule::const_decl,
    Rule::param_decl,
    Rule::fn_decl,
    Rule::block_decl,
    Rule::robot_decl,
    Rule::problem,
];

const OPERATORS: &[Rule] = &[
    Rule::add_op,
    Rule::mul_op,
    Rule::pow_op,
    Rule::index,
    Rule::transpose,
];

/// The human name of one rule, as it appears in "expected ...".
fn rule_name(rule: Rule) -> String {
    let s = match rule {
        Rule::EOI => "end of file",
        Rule::ident => "a name",
        Rule::number => "a number",
        Rule::string => "a string",
        Rule::keyword => "a keyword",
        Rule::ty | Rule::ty_real | Rule::ty_vec | Rule::ty_mat => {
            "a type (`real`, `vec[n]` or `mat[r, c]`)"
        }
        Rule::relop => "a comparison (`==`, `<=`, `>=`)",
        Rule::decl_kind => "`state`, `control` or `var`",
        Rule::bounds => "bounds `in [lo, hi]`",
        Rule::init => "`init`",
        Rule::at_nodes => "`at nodes`",
        Rule::kw_nodes => "`nodes`",
        Rule::recourse => "`with`",
        Rule::recourse_item => "a recourse `name += expression`",
        Rule::constraint_block => "`{`",
        Rule::set => "an uncertainty set such as `ball(radius)`",
        Rule::robot_source => "a robot file: a string or `std.NAME`",
        Rule::std_path => "`std.NAME`",
        Rule::robot_base => "`base = fixed` or `base = floating_mrp`",
        Rule::fn_params | Rule::fn_param => "a parameter `name: type`",
        Rule::fn_body => "`{`",
        Rule::horizon_free => "`free` or a duration",
        Rule::row_end => "`;`",
        Rule::kw_import => "`import`",
        Rule::kw_const => "`const`",
        Rule::kw_param => "`param`",
        Rule::kw_fn => "`fn`",
        Rule::kw_block => "`block`",
        Rule::kw_use => "`use`",
        Rule::kw_let => "`let`",
        Rule::kw_robot => "`robot`",
        Rule::kw_urdf => "`urdf`",
        Rule::kw_base => "`base`",
        Rule::kw_problem => "`problem`",
        Rule::kw_horizon => "`horizon`",
        Rule::kw_free => "`free`",
        Rule::kw_mesh => "`mesh`",
        Rule::kw_integrator => "`integrator`",
        Rule::kw_dynamics => "`dynamics`",
        Rule::kw_minimize => "`minimize`",
        Rule::kw_maximize => "`maximize`",
        Rule::kw_find => "`find`",
        Rule::kw_feasible => "`feasible`",
        Rule::kw_at => "`at`",
        Rule::kw_start => "`start`",
        Rule::kw_end => "`end`",
        Rule::kw_always => "`always`",
        Rule::kw_for => "`for`",
        Rule::kw_in => "`in`",
        Rule::kw_robust => "`robust`",
        Rule::kw_with => "`with`",
        Rule::kw_init => "`init`",
        Rule::kw_std => "`std`",
        Rule::kw_if => "`if`",
        Rule::kw_else => "`else`",
        Rule::kw_from => "`from`",
        other => return format!("{other:?}"),
    };
    s.to_string()
}

/// Words for the set of expected rules: related rules grouped, duplicates removed.
pub(super) fn expected_words(positives: &[Rule]) -> Vec<String> {
    let has = |set: &[Rule]| positives.iter().any(|r| set.contains(r));
    let mut words: Vec<String> = Vec::new();
    fn push_unique(words: &mut Vec<String>, w: String) {
        if !words.contains(&w) {
            words.push(w);
        }
    }
    let push = |words: &mut Vec<String>, w: String| push_unique(words, w);
    if has(TOP_ITEM_STARTS) {
        push(
            &mut words,
            "a declaration (`import`, `const`, `param`, `fn`, `block`, `robot` or `problem`)"
                .into(),
        );
    }
    if has(PROBLEM_ITEM_STARTS) {
        push(
            &mut words,
            "a problem item (`horizon`, `mesh`, `integrator`, `state`, `control`, `var`, \
             `let`, `dynamics`, `minimize`, `maximize`, `find feasible`, `at`, `always`, \
             `for`, `robust`, `if` or `use`)"
                .into(),
        );
    }
    let mut expression = false;
    let mut operator = false;
    for &rule in positives {
        if TOP_ITEM_STARTS.contains(&rule) || PROBLEM_ITEM_STARTS.contains(&rule) {
            continue;
        }
        if EXPRESSION_STARTS.contains(&rule) && rule != Rule::ident {
            expression = true;
            continue;
        }
        if OPERATORS.contains(&rule) {
            operator = true;
            continue;
        }
        push(&mut words, rule_name(rule));
    }
    if expression {
        // A bare name is also an expression: do not list both.
        words.retain(|w| w != "a name");
        push(&mut words, "an expression".into());
    }
    if operator {
        push(&mut words, "an operator".into());
    }
    words
}

fn join_or(words: &[String]) -> String {
    match words {
        [] => "something else".to_string(),
        [one] => one.clone(),
        [init @ .., last] => format!("{} or {last}", init.join(", ")),
    }
}

/// What the input holds at `pos`, for "found ...".
fn found_at(text: &str, pos: usize) -> (String, usize) {
    let rest = &text[pos.min(text.len())..];
    let Some(c) = rest.chars().next() else {
        return ("end of file".to_string(), 0);
    };
    if c == '\n' || c == '\r' {
        return ("end of line".to_string(), 0);
    }
    if c.is_ascii_alphanumeric() || c == '_' {
        let word: String = rest
            .chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_' || *c == '.')
            .take(40)
            .collect();
        let len = word.len();
        return (format!("`{word}`"), len);
    }
    if c.is_control() || c == '\u{fffd}' {
        return (format!("the character U+{:04X}", c as u32), c.len_utf8());
    }
    (format!("`{c}`"), c.len_utf8())
}

pub(super) fn convert(file: FileId, text: &str, err: pest::error::Error<Rule>) -> Diagnostic {
    let pos = match err.location {
        pest::error::InputLocation::Pos(p) => p,
        pest::error::InputLocation::Span((s, _)) => s,
    };
    let (found, len) = found_at(text, pos);
    let span = Span::new(file, pos, pos + len);
    match err.variant {
        pest::error::ErrorVariant::ParsingError { positives, .. } => {
            let words = expected_words(&positives);
            let expected = join_or(&words);
            let mut d = Diagnostic::error(
                span,
                format!("syntax error: expected {expected}, found {found}"),
            )
            .with_label(format!("expected {expected}"));
            if let Some(hint) = hint_for(text, pos, &positives) {
                d = d.with_help(hint);
            }
            d
        }
        pest::error::ErrorVariant::CustomError { message } => {
            Diagnostic::error(span, format!("the parser gave up: {message}"))
                .with_help("the file may be nested too deeply; split long expressions with `let`")
        }
    }
}

/// A hint for common slips.
fn hint_for(text: &str, pos: usize, positives: &[Rule]) -> Option<String> {
    let rest = &text[pos.min(text.len())..];
    if rest.starts_with('=') && !rest.starts_with("==") && positives.contains(&Rule::relop) {
        return Some("constraints and equations use `==`".into());
    }
    if (rest.starts_with('<') || rest.starts_with('>')) && positives.contains(&Rule::relop) {
        return Some("brace has no strict inequalities; use `<=` or `>=`".into());
    }
    let word: String = rest
        .chars()
        .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
        .collect();
    if super::lower::is_reserved(&word) && positives.contains(&Rule::ident) {
        return Some(format!(
            "`{word}` is a keyword and cannot be used as a name"
        ));
    }
    if rest.is_empty() {
        let open = text.matches('{').count();
        let close = text.matches('}').count();
        if open > close {
            return Some("a `{` is not closed: add the matching `}`".into());
        }
    }
    let line_start = text[..pos.min(text.len())]
        .rsplit('\n')
        .next()
        .is_some_and(|l| l.trim().is_empty());
    if line_start && rest.starts_with(['+', '-', '*', '/', '^', '.']) {
        return Some(
            "a line break ends a statement; to continue an expression, end the previous line with the operator"
                .into(),
        );
    }
    if rest.starts_with("**") {
        return Some("powers are written `x^2`".into());
    }
    None
}
