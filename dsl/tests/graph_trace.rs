//! Tracing generic `Scalar` code into graphs.

use brace_dsl::ad::numeric;
use brace_dsl::eval::CompiledFunction;
use brace_dsl::graph::{Function, Sym, is_tracing, trace};
use brace_dsl::scalar::Scalar;

/// Generic code in the style of the rigid-body algorithms: a planar two-link chain's tip.
fn tip<S: Scalar>(q: &[S], lengths: [f64; 2]) -> [S; 2] {
    let (c1, s1) = (q[0].cos(), q[0].sin());
    let (c12, s12) = ((q[0] + q[1]).cos(), (q[0] + q[1]).sin());
    [
        c1 * lengths[0] + c12 * lengths[1],
        s1 * lengths[0] + s12 * lengths[1],
    ]
}

fn misc<S: Scalar>(x: S, y: S) -> S {
    let mut acc = S::zero();
    acc += x.powi(3) * y;
    acc -= (x * x + 1.0).ln();
    acc *= y.exp().sqrt();
    acc += (x * 0.3).asin() * (y * 0.2).acos() + x.atan2(y) - y.atan();
    acc += x.sinh() * y.cosh() / (x.tanh() + 2.0);
    acc + x.abs() * y.tan() + (x * x + 2.0).powf(y) / (y * y + 1.0) - -x
}

#[test]
fn traced_generic_code_matches_f64_evaluation_and_derivatives() {
    let f = Function::trace("tip", &[("q", 2)], |a| tip(&a[0], [0.7, 0.4]).to_vec()).unwrap();
    let q = [0.3, -1.1];
    let expected = tip(&q, [0.7, 0.4]);
    let got = f.eval(&q);
    assert_eq!(got, expected.to_vec());
    let c = CompiledFunction::new(f.clone()).unwrap();
    let mut jac = vec![0.0; c.jacobian_pattern().nnz()];
    let mut work = vec![0.0; c.work_len()];
    c.jacobian(&q, &mut jac, &mut work);
    let dense = c.jacobian_pattern().to_dense(&jac);
    // Analytic Jacobian of the two-link tip.
    let (s1, c1, s12, c12) = (
        q[0].sin(),
        q[0].cos(),
        (q[0] + q[1]).sin(),
        (q[0] + q[1]).cos(),
    );
    let analytic = [
        [-0.7 * s1 - 0.4 * s12, -0.4 * s12],
        [0.7 * c1 + 0.4 * c12, 0.4 * c12],
    ];
    for i in 0..2 {
        for j in 0..2 {
            assert!((dense[i][j] - analytic[i][j]).abs() < 1e-15, "J[{i}][{j}]");
        }
    }
    let g = f.clone();
    let fw = numeric::jacobian_forward(&g, &q);
    assert_eq!(fw, dense);
}

#[test]
fn every_scalar_operation_traces() {
    let f = Function::trace("misc", &[("x", 1), ("y", 1)], |a| {
        vec![misc(a[0][0], a[1][0])]
    })
    .unwrap();
    for &(x, y) in &[(0.4, 0.3), (-1.2, 0.7), (2.0, -0.5)] {
        let want = misc(x, y);
        let got = f.eval(&[x, y])[0];
        assert!(
            (want - got).abs() <= 1e-15 * want.abs().max(1.0),
            "{want} vs {got}"
        );
    }
}

#[test]
fn as_constant_sees_folded_constants() {
    trace(|| {
        let x = Sym::input();
        let c = Sym::from_f64(2.0) * 3.0;
        assert_eq!(c.as_constant(), Some(6.0));
        assert_eq!((x * 0.0).as_constant(), Some(0.0));
        assert_eq!(x.as_constant(), None);
    });
}

#[test]
fn nested_traces_are_independent() {
    let (outer, (inner_len, x_node)) = trace(|| {
        let x = Sym::input();
        let y = x.sin();
        let (inner, _) = trace(|| {
            let a = Sym::input();
            let b = Sym::input();
            (a * b).node()
        });
        // The outer trace resumes where it was.
        let z = y + x;
        assert!(is_tracing());
        (inner.len(), z.node())
    });
    assert!(!is_tracing());
    assert_eq!(inner_len, 2 + 2 + 1); // constants 0, 1; inputs a, b; a*b
    assert_eq!(outer.n_inputs(), 1);
    let v = outer.eval_all(&[0.5]);
    assert_eq!(v[x_node.index()], 0.5f64.sin() + 0.5);
}

#[test]
#[should_panic(expected = "no active trace")]
fn handle_used_after_its_trace_panics_with_a_message() {
    let (_, x) = trace(Sym::input);
    let _ = x + x;
}

#[test]
#[should_panic(expected = "from another trace")]
fn handle_from_outer_trace_inside_inner_trace_panics_with_a_message() {
    trace(|| {
        let x = Sym::input();
        trace(|| {
            let _ = x.sin();
        });
    });
}

#[test]
fn trace_stack_recovers_after_a_panic() {
    let result = std::panic::catch_unwind(|| {
        trace(|| {
            let x = Sym::input();
            trace(|| -> () { panic!("inner failure {x:?}") });
        })
    });
    assert!(result.is_err());
    assert!(!is_tracing(), "the stack was unwound");
}

#[test]
fn inputs_created_inside_the_body_are_rejected() {
    let err = Function::trace("f", &[("x", 1)], |a| vec![a[0][0] * Sym::input()]).unwrap_err();
    assert!(matches!(
        err,
        brace_dsl::graph::FunctionError::UndeclaredInput { output: 0, .. }
    ));
}

#[test]
fn named_inputs_are_concatenated_in_declaration_order() {
    let f = Function::trace("f", &[("q", 2), ("v", 1)], |a| {
        vec![a[0][0] - a[0][1] * a[1][0]]
    })
    .unwrap();
    assert_eq!(f.n_inputs(), 3);
    let names: Vec<&str> = f.inputs().iter().map(|v| v.name.as_str()).collect();
    assert_eq!(names, ["q", "v"]);
    assert_eq!(f.input_offset("v"), Some(2));
    assert_eq!(f.input_offset("w"), None);
    assert_eq!(f.eval(&[5.0, 2.0, 3.0]), vec![-1.0]);
}

#[test]
fn handle_sent_to_another_thread_panics_there_with_a_message() {
    trace(|| {
        let x = Sym::input();
        let joined = std::thread::spawn(move || {
            trace(|| {
                let _ = x.cos();
            })
        })
        .join();
        let message = joined.unwrap_err();
        let text = message
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| message.downcast_ref::<&str>().copied())
            .unwrap_or("");
        assert!(text.contains("from another trace"), "{text}");
    });
}
