use super::ast::*;
use super::*;

fn ok(src: &str) -> File {
    match parse(FileId(0), src) {
        Ok(f) => f,
        Err(d) => panic!("parse failed: {} at {:?}\n{d:?}", d.message, d.span),
    }
}

fn err(src: &str) -> Box<Diagnostic> {
    parse(FileId(0), src).expect_err("expected a syntax error")
}

#[test]
fn parses_the_cart_pole_example() {
    let src = include_str!("../../../examples/cart_pole.brace");
    let f = ok(src);
    assert_eq!(f.items.len(), 7);
    let Item::Problem(p) = &f.items[6] else {
        panic!("no problem")
    };
    assert_eq!(p.name.name, "cart_pole");
    assert!(
        p.items
            .iter()
            .any(|i| matches!(i, ProblemItem::Dynamics(eqs, _) if eqs.len() == 3))
    );
}

#[test]
fn precedence_and_associativity() {
    let f = ok("const a = -x^2 + b * c' - d .* e ^ f ^ g");
    let Item::Const(c) = &f.items[0] else {
        panic!()
    };
    // ((-(x^2)) + (b * c')) - (d .* (e^(f^g)))
    let ExprKind::Binary(BinOp::Sub, l, r) = &c.value.kind else {
        panic!("{:?}", c.value.kind)
    };
    let ExprKind::Binary(BinOp::Add, ll, lr) = &l.kind else {
        panic!()
    };
    assert!(
        matches!(&ll.kind, ExprKind::Neg(inner) if matches!(inner.kind, ExprKind::Binary(BinOp::Pow, _, _)))
    );
    assert!(
        matches!(&lr.kind, ExprKind::Binary(BinOp::Mul, _, t) if matches!(t.kind, ExprKind::Transpose(_)))
    );
    let ExprKind::Binary(BinOp::ElemMul, _, pow) = &r.kind else {
        panic!()
    };
    let ExprKind::Binary(BinOp::Pow, _, exp) = &pow.kind else {
        panic!()
    };
    assert!(matches!(exp.kind, ExprKind::Binary(BinOp::Pow, _, _)));
}

#[test]
fn spans_point_at_the_text() {
    let src = "const  speed = 1.5e-3";
    let f = ok(src);
    let Item::Const(c) = &f.items[0] else {
        panic!()
    };
    assert_eq!(&src[c.name.span.range()], "speed");
    assert_eq!(&src[c.value.span.range()], "1.5e-3");
    assert_eq!(c.value.kind, ExprKind::Number(1.5e-3));
}

#[test]
fn newline_ends_a_statement_unless_an_operator_continues_it() {
    let f = ok("const a = 1 +\n  2\nconst b = [1,\n 2]");
    assert_eq!(f.items.len(), 2);
    let d = err("const a = 1\n + 2");
    assert!(d.message.contains("expected"), "{}", d.message);
}

#[test]
fn syntax_errors_name_expected_tokens() {
    let d = err("const = 3");
    assert_eq!(d.message, "syntax error: expected a name, found `=`");
    let d = err("problem p {\n  always: x = 1\n}");
    assert!(
        d.message.contains("a comparison (`==`, `<=`, `>=`)"),
        "{}",
        d.message
    );
    assert_eq!(
        d.help.as_deref(),
        Some("constraints and equations use `==`")
    );
    let d = err("const state = 1");
    assert!(d.help.unwrap().contains("keyword"));
}

#[test]
fn deep_nesting_is_rejected_not_overflowed() {
    let src = format!("const a = {}1{}", "(".repeat(100_000), ")".repeat(100_000));
    let d = err(&src);
    assert!(d.message.contains("nest"), "{}", d.message);
    // a long sum is folded as a balanced tree (a generated model's terms); a long
    // product is not, and is refused
    let long = format!("const a = 1{}", " + 1".repeat(100_000));
    assert_eq!(ok(&long).items.len(), 1);
    let products = format!("const a = 1{}", " * 1".repeat(100_000));
    let d = err(&products);
    assert!(d.message.contains("levels deep"), "{}", d.message);
    let negs = format!("const a = {}1", "-".repeat(100_000));
    assert!(err(&negs).message.contains("levels deep"));
    let pows = format!("const a = 2{}", "^2".repeat(100_000));
    assert!(err(&pows).message.contains("levels deep"));
}

#[test]
fn empty_and_comment_only_files_parse() {
    assert!(ok("").items.is_empty());
    assert!(ok("# nothing\n\n  # here\n").items.is_empty());
}

#[test]
fn matrix_literals() {
    let f = ok("const a = [1, 2; 3, 4]\nconst b = [1, 2, 3]\nconst c = [1, 2;]");
    let kinds: Vec<bool> = f
        .items
        .iter()
        .map(|i| match i {
            Item::Const(c) => matches!(
                c.value.kind,
                ExprKind::Matrix {
                    is_matrix: true,
                    ..
                }
            ),
            _ => panic!(),
        })
        .collect();
    assert_eq!(kinds, [true, false, true]);
}
