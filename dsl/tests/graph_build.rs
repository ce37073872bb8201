//! Hash-consing, constant folding, simplification, compilation and domain safety.

use brace_dsl::eval::{CompiledFunction, Tape, first_non_finite};
use brace_dsl::graph::{Function, Graph, InputVector, NodeId, Op};

fn two_inputs() -> (Graph, NodeId, NodeId) {
    let mut g = Graph::new();
    let x = g.input();
    let y = g.input();
    (g, x, y)
}

#[test]
fn identical_subexpressions_are_one_node() {
    let (mut g, x, y) = two_inputs();
    let a = g.sin(x);
    let b = g.sin(x);
    assert_eq!(a, b);
    let before = g.len();
    let s1 = g.add(a, y);
    let s2 = g.add(y, b); // commutative: canonical argument order
    assert_eq!(s1, s2);
    let p1 = g.mul(s1, x);
    let p2 = g.mul(x, s2);
    assert_eq!(p1, p2);
    assert_eq!(g.len(), before + 2);
    // Non-commutative operations keep their order.
    let d1 = g.sub(x, y);
    let d2 = g.sub(y, x);
    assert_ne!(d1, d2);
    // Equal constants are one node, and 0.0 / -0.0 too.
    assert_eq!(g.constant(2.5), g.constant(2.5));
    assert_eq!(g.constant(-0.0), g.zero());
}

#[test]
fn inputs_are_never_merged() {
    let (g, x, y) = two_inputs();
    assert_ne!(x, y);
    assert_eq!(g.n_inputs(), 2);
}

#[test]
fn constants_fold() {
    let mut g = Graph::new();
    let two = g.constant(2.0);
    let three = g.constant(3.0);
    let p = g.mul(two, three);
    assert_eq!(g.constant_value(p), Some(6.0));
    let s = g.sin(p);
    assert_eq!(g.constant_value(s), Some(6.0f64.sin()));
    let q = g.powi(three, 3);
    assert_eq!(g.constant_value(q), Some(27.0));
    let r = g.pow(two, three);
    assert_eq!(g.constant_value(r), Some(8.0));
    // Only the two predefined constants and the ones made here exist: no operation nodes.
    assert!(g.nodes().iter().all(|n| matches!(n.op, Op::Const(_))));
}

#[test]
fn cheap_simplifications() {
    let (mut g, x, y) = two_inputs();
    let (zero, one) = (g.zero(), g.one());
    assert_eq!(g.mul(x, zero), zero);
    assert_eq!(g.mul(zero, x), zero);
    assert_eq!(g.mul(x, one), x);
    assert_eq!(g.mul(one, x), x);
    assert_eq!(g.add(x, zero), x);
    assert_eq!(g.add(zero, x), x);
    assert_eq!(g.sub(x, zero), x);
    assert_eq!(g.sub(x, x), zero);
    assert_eq!(g.div(x, one), x);
    assert_eq!(g.div(zero, x), zero);
    let nx = g.neg(x);
    assert_eq!(g.neg(nx), x);
    assert_eq!(g.sub(zero, x), nx);
    let minus_one = g.constant(-1.0);
    assert_eq!(g.mul(x, minus_one), nx);
    // x + (-y) = x - y; x - (-y) = x + y; -(x - y) = y - x.
    let ny = g.neg(y);
    let x_minus_y = g.sub(x, y);
    assert_eq!(g.add(x, ny), x_minus_y);
    let x_plus_y = g.add(x, y);
    assert_eq!(g.sub(x, ny), x_plus_y);
    let y_minus_x = g.sub(y, x);
    assert_eq!(g.neg(x_minus_y), y_minus_x);
    // Powers: x^0 = 1, x^1 = x, x*x = x^2, x^(constant 2.0) = x^2, x^0.5 = sqrt(x).
    assert_eq!(g.powi(x, 0), one);
    assert_eq!(g.powi(x, 1), x);
    let sq = g.powi(x, 2);
    assert_eq!(g.mul(x, x), sq);
    assert_eq!(g.powc(x, 2.0), sq);
    let two = g.constant(2.0);
    assert_eq!(g.pow(x, two), sq);
    let root = g.sqrt(x);
    assert_eq!(g.powc(x, 0.5), root);
    // Signs move outward and constant factors gather.
    let xy = g.mul(x, y);
    let neg_xy = g.neg(xy);
    assert_eq!(g.mul(nx, y), neg_xy);
    assert_eq!(g.mul(nx, ny), xy);
    let x_over_y = g.div(x, y);
    let neg_x_over_y = g.neg(x_over_y);
    assert_eq!(g.div(x, ny), neg_x_over_y);
    let three = g.constant(3.0);
    let three_x = g.mul(three, x);
    let six_x = g.mul(two, three_x);
    let six = g.constant(6.0);
    assert_eq!(six_x, g.mul(six, x));
    let minus_three = g.constant(-3.0);
    let neg_three_x = g.neg(three_x);
    assert_eq!(g.mul(minus_three, x), neg_three_x);
    let cube = g.powi(x, 3);
    let neg_cube = g.neg(cube);
    assert_eq!(g.powi(nx, 3), neg_cube);
    assert_eq!(g.powi(nx, 2), sq);
    let x_plus_y = g.add(x, y);
    let neg_sum = g.neg(x_plus_y);
    assert_eq!(g.sub(nx, y), neg_sum);
    // |(-x)| = |x|, ||x|| = |x|.
    let ax = g.abs(x);
    assert_eq!(g.abs(nx), ax);
    assert_eq!(g.abs(ax), ax);
}

#[test]
fn arguments_precede_users() {
    let (mut g, x, y) = two_inputs();
    let mut v = x;
    for _ in 0..20 {
        let s = g.sin(v);
        v = g.mul(s, y);
    }
    for (i, node) in g.nodes().iter().enumerate() {
        for arg in [node.a, node.b] {
            assert!(arg == NodeId::NONE || arg.index() < i);
        }
    }
}

#[test]
fn tape_reuses_work_slots() {
    // A long chain needs only a couple of live values at a time.
    let (mut g, x, y) = two_inputs();
    let mut v = x;
    for k in 0..1000 {
        let c = g.constant(1.0 + k as f64 * 1e-3);
        let s = g.mul(v, c);
        let t = g.sin(s);
        v = g.add(t, y);
    }
    let tape = Tape::compile(&g, &[x, y], &[v]).unwrap();
    assert!(tape.work_len() <= 4, "work_len {}", tape.work_len());
    let values = g.eval_all(&[0.3, -0.2]);
    let out = tape.eval_to_vec(&[0.3, -0.2]);
    assert_eq!(out[0].to_bits(), values[v.index()].to_bits());
}

#[test]
fn tape_arguments_are_positional_and_checked() {
    let (mut g, x, y) = two_inputs();
    let d = g.sub(x, y);
    let tape = Tape::compile(&g, &[y, x], &[d, x, d]).unwrap();
    assert_eq!(tape.eval_to_vec(&[1.0, 5.0]), vec![4.0, 5.0, 4.0]);
    assert!(
        Tape::compile(&g, &[x], &[d]).is_err(),
        "y is not an argument"
    );
    assert!(Tape::compile(&g, &[x, x], &[x]).is_err(), "x twice");
    assert!(Tape::compile(&g, &[d], &[x]).is_err(), "not an input node");
}

#[test]
fn domain_errors_give_nan_or_inf_not_panics() {
    let (mut g, x, y) = two_inputs();
    let outputs = vec![
        g.log(x),
        g.sqrt(x),
        g.div(y, x),
        g.powc(x, 0.5 + 1e-9),
        g.pow(x, y),
    ];
    let f = Function::from_graph(
        "domain",
        g,
        vec![InputVector {
            name: "x".into(),
            nodes: vec![x, y],
        }],
        outputs,
    )
    .unwrap();
    let c = CompiledFunction::new(f).unwrap();
    let mut work = vec![0.0; c.work_len()];
    let mut out = vec![0.0; c.n_outputs()];
    c.value(&[-1.0, 0.5], &mut out, &mut work);
    assert!(out[0].is_nan(), "log(-1)");
    assert!(out[1].is_nan(), "sqrt(-1)");
    assert_eq!(out[2], -0.5);
    assert!(out[3].is_nan(), "(-1)^0.5");
    assert!(out[4].is_nan(), "(-1)^0.5 with a variable exponent");
    assert_eq!(first_non_finite(&out), Some(0));
    c.value(&[0.0, 1.0], &mut out, &mut work);
    assert_eq!(out[0], f64::NEG_INFINITY);
    assert_eq!(out[2], f64::INFINITY);
    // sqrt'(0) = +Inf is reported, not hidden.
    let mut jac = vec![0.0; c.jacobian_pattern().nnz()];
    c.jacobian(&[0.0, 1.0], &mut jac, &mut work);
    let k = c.jacobian_pattern().position(1, 0).unwrap();
    assert_eq!(jac[k], f64::INFINITY);
    assert!(first_non_finite(&jac).is_some());
    c.value(&[2.0, 1.0], &mut out, &mut work);
    assert_eq!(first_non_finite(&out), None);
}

/// The conventions of op.rs at the edges of the inverse trigonometric functions: infinite
/// slopes of `asin`/`acos` at +-1, NaN outside [-1, 1], NaN partials of `atan2(0, 0)`,
/// and `atan2` on its branch cut as `f64::atan2`.
#[test]
fn inverse_trigonometric_functions_at_the_edges_of_their_domains() {
    let (mut g, x, y) = two_inputs();
    let outputs = vec![g.asin(x), g.acos(x), g.atan2(y, x)];
    let f = Function::from_graph(
        "edges",
        g,
        vec![InputVector {
            name: "x".into(),
            nodes: vec![x, y],
        }],
        outputs,
    )
    .unwrap();
    let c = CompiledFunction::new(f).unwrap();
    let mut work = vec![0.0; c.work_len()];
    let mut out = vec![0.0; 3];
    let mut jac = vec![0.0; c.jacobian_pattern().nnz()];
    let at = |jac: &[f64], i: usize, j: usize| jac[c.jacobian_pattern().position(i, j).unwrap()];
    c.jacobian(&[1.0, 0.0], &mut jac, &mut work);
    assert_eq!(at(&jac, 0, 0), f64::INFINITY, "asin'(1)");
    assert_eq!(at(&jac, 1, 0), f64::NEG_INFINITY, "acos'(1)");
    c.value(&[-1.0, 0.0], &mut out, &mut work);
    assert_eq!(out[2], std::f64::consts::PI, "atan2(+0, -1)");
    c.value(&[-1.0, -0.0], &mut out, &mut work);
    assert_eq!(out[2], -std::f64::consts::PI, "atan2(-0, -1)");
    c.value(&[1.5, 0.0], &mut out, &mut work);
    assert!(out[0].is_nan() && out[1].is_nan(), "outside [-1, 1]");
    c.jacobian(&[0.0, 0.0], &mut jac, &mut work);
    assert!(
        at(&jac, 2, 0).is_nan() && at(&jac, 2, 1).is_nan(),
        "atan2 at the origin"
    );
}

#[test]
fn abs_derivative_at_zero_is_zero_and_smooth_norm_is_differentiable_at_zero() {
    let (mut g, x, y) = two_inputs();
    let outputs = vec![g.abs(x), g.smooth_norm(&[x, y], 1e-3)];
    let f = Function::from_graph(
        "kinks",
        g,
        vec![InputVector {
            name: "x".into(),
            nodes: vec![x, y],
        }],
        outputs,
    )
    .unwrap();
    let c = CompiledFunction::new(f).unwrap();
    let mut work = vec![0.0; c.work_len()];
    let mut jac = vec![0.0; c.jacobian_pattern().nnz()];
    c.jacobian(&[0.0, 0.0], &mut jac, &mut work);
    let dense = c.jacobian_pattern().to_dense(&jac);
    assert_eq!(dense[0][0], 0.0);
    assert_eq!(dense[1], vec![0.0, 0.0]);
    let mut out = vec![0.0; 2];
    c.value(&[0.0, 0.0], &mut out, &mut work);
    assert_eq!(out[1], 1e-3);
    c.value(&[3.0, 4.0], &mut out, &mut work);
    assert!(
        (out[1] - 5.0).abs() < 1e-6 && out[1] >= 5.0,
        "over-estimate by at most eps"
    );
    // Hessian of the smooth norm at 0 is I / eps (bounded), lambda = (0, 1).
    let mut hess = vec![0.0; c.hessian_pattern().nnz()];
    c.hessian(&[0.0, 0.0, 0.0, 1.0], &mut hess, &mut work);
    let h = c.hessian_pattern().to_dense(&hess);
    assert!((h[0][0] - 1e3).abs() < 1e-9 && (h[1][1] - 1e3).abs() < 1e-9 && h[1][0] == 0.0);
}

#[test]
fn function_rejects_bad_declarations() {
    let (mut g, x, y) = two_inputs();
    let s = g.add(x, y);
    let only_x = vec![InputVector {
        name: "x".into(),
        nodes: vec![x],
    }];
    assert!(Function::from_graph("f", g.clone(), only_x, vec![s]).is_err());
    let dup = vec![
        InputVector {
            name: "x".into(),
            nodes: vec![x],
        },
        InputVector {
            name: "x".into(),
            nodes: vec![y],
        },
    ];
    assert!(Function::from_graph("f", g.clone(), dup, vec![s]).is_err());
    let not_input = vec![InputVector {
        name: "x".into(),
        nodes: vec![s],
    }];
    assert!(Function::from_graph("f", g, not_input, vec![s]).is_err());
}

#[test]
fn batch_layout_errors_are_reported() {
    let (mut g, x, y) = two_inputs();
    let s = g.add(x, y);
    let tape = Tape::compile(&g, &[x, y], &[s]).unwrap();
    let mut out = vec![0.0; 3];
    assert!(
        tape.eval_points(&[1.0, 2.0, 3.0], &mut out, &[0]).is_err(),
        "input length"
    );
    assert!(
        tape.eval_points(&[1.0, 2.0, 3.0, 4.0], &mut out, &[1, 0])
            .is_err(),
        "order"
    );
    assert!(
        tape.eval_points(&[1.0, 2.0, 3.0, 4.0], &mut out, &[0, 3])
            .is_err(),
        "too short"
    );
    tape.eval_points(&[1.0, 2.0, 3.0, 4.0], &mut out, &[0, 2])
        .unwrap();
    assert_eq!(out, vec![3.0, 0.0, 7.0]);
}

#[test]
fn undeclared_input_error_names_the_output() {
    let (mut g, x, y) = two_inputs();
    let sx = g.sin(x);
    let sy = g.sin(y);
    let only_x = vec![InputVector {
        name: "x".into(),
        nodes: vec![x],
    }];
    let err = Function::from_graph("f", g, only_x, vec![sx, sy]).unwrap_err();
    assert_eq!(
        err,
        brace_dsl::graph::FunctionError::UndeclaredInput { output: 1, node: y }
    );
    assert!(err.to_string().contains("output 1"));
}

#[test]
fn node_matrix_product_and_transpose() {
    use brace_dsl::graph::NodeMatrix;
    let mut g = Graph::new();
    let a: Vec<NodeId> = (0..6).map(|_| g.input()).collect();
    // A is 2x3 column-major: [[a0 a2 a4], [a1 a3 a5]].
    let m = NodeMatrix {
        rows: 2,
        cols: 3,
        ids: a.clone(),
    };
    let v = NodeMatrix::vector(vec![g.one(), g.zero(), g.constant(2.0)]);
    let p = m.matmul(&mut g, &v);
    assert_eq!((p.rows, p.cols), (2, 1));
    let values = g.eval_all(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
    assert_eq!(values[p.get(0, 0).index()], 1.0 + 2.0 * 5.0);
    assert_eq!(values[p.get(1, 0).index()], 2.0 + 2.0 * 6.0);
    let t = m.transpose();
    assert_eq!((t.rows, t.cols), (3, 2));
    assert_eq!(t.get(2, 1), m.get(1, 2));
    // Structural zeros are skipped: the middle column contributes no node.
    let n_before = g.len();
    let _ = m.matmul(&mut g, &v);
    assert_eq!(g.len(), n_before, "the same product is hash-consed");
}

#[test]
fn jacobian_by_forward_and_reverse_sweeps_agree_with_numeric_modes() {
    use brace_dsl::ad::numeric;
    // More outputs than inputs (forward sweeps) and fewer (reverse sweeps).
    for (n, m) in [(2usize, 5usize), (5, 2)] {
        let mut g = Graph::new();
        let x: Vec<NodeId> = (0..n).map(|_| g.input()).collect();
        let outputs: Vec<NodeId> = (0..m)
            .map(|i| {
                let a = x[i % n];
                let b = x[(i + 1) % n];
                let s = g.sin(a);
                let p = g.mul(s, b);
                let e = g.exp(p);
                g.add(e, a)
            })
            .collect();
        let f = Function::from_graph(
            "f",
            g,
            vec![InputVector {
                name: "x".into(),
                nodes: x,
            }],
            outputs,
        )
        .unwrap();
        let point: Vec<f64> = (0..n).map(|i| 0.3 + 0.2 * i as f64).collect();
        let reference = numeric::jacobian_reverse(&f, &point);
        let forward = numeric::jacobian_forward(&f, &point);
        for (rf, rr) in forward.iter().flatten().zip(reference.iter().flatten()) {
            assert!((rf - rr).abs() <= 1e-14 * (1.0 + rr.abs()));
        }
        let c = CompiledFunction::new(f).unwrap();
        let mut jac = vec![0.0; c.jacobian_pattern().nnz()];
        let mut work = vec![0.0; c.work_len()];
        c.jacobian(&point, &mut jac, &mut work);
        let dense = c.jacobian_pattern().to_dense(&jac);
        for i in 0..m {
            for j in 0..n {
                let (a, b) = (dense[i][j], reference[i][j]);
                assert!(
                    (a - b).abs() <= 1e-14 * (1.0 + b.abs()),
                    "({n},{m}) J[{i}][{j}] {a} vs {b}"
                );
                // Structure: output i depends on x[i % n] and x[(i+1) % n] only.
                let depends = j == i % n || j == (i + 1) % n;
                assert_eq!(c.jacobian_pattern().position(i, j).is_some(), depends);
            }
        }
    }
}

#[test]
fn batch_of_a_tape_without_inputs_fills_every_block() {
    let mut g = Graph::new();
    let c = g.constant(2.5);
    let tape = Tape::compile(&g, &[], &[c]).unwrap();
    let mut out = vec![0.0; 3];
    tape.eval_points(&[], &mut out, &[0, 1, 2]).unwrap();
    assert_eq!(out, vec![2.5; 3]);
}

#[test]
fn batch_with_gather_matches_contiguous_batch() {
    let (mut g, x, y) = two_inputs();
    let p = g.mul(x, y);
    let s = g.sin(x);
    let tape = Tape::compile(&g, &[x, y], &[p, s]).unwrap();
    // Point k uses variables (k, k+1) of a shared vector, as mesh points do.
    let vars: Vec<f64> = (0..6).map(|i| 0.5 + i as f64).collect();
    let contiguous: Vec<f64> = (0..5).flat_map(|k| [vars[k], vars[k + 1]]).collect();
    let offsets: Vec<usize> = (0..5).map(|k| 3 * k).collect();
    let mut a = vec![0.0; 15];
    let mut b = vec![0.0; 15];
    tape.eval_points(&contiguous, &mut a, &offsets).unwrap();
    tape.eval_points_with(
        |k, buf| buf.copy_from_slice(&vars[k..k + 2]),
        &mut b,
        &offsets,
    )
    .unwrap();
    assert_eq!(a, b);
    assert_eq!(a[3], vars[1] * vars[2]);
    assert_eq!(a[4], vars[1].sin());
}

#[test]
fn degenerate_functions_compile_and_evaluate() {
    // No outputs, constant outputs, no inputs: nothing panics, patterns are empty.
    let (mut g, x, y) = two_inputs();
    let c = g.constant(4.0);
    let args = vec![InputVector {
        name: "x".into(),
        nodes: vec![x, y],
    }];
    for outputs in [vec![], vec![c], vec![c, x]] {
        let f = Function::from_graph("f", g.clone(), args.clone(), outputs.clone()).unwrap();
        let compiled = CompiledFunction::new(f).unwrap();
        let mut work = vec![0.0; compiled.work_len()];
        let mut out = vec![0.0; outputs.len()];
        compiled.value(&[1.0, 2.0], &mut out, &mut work);
        let expected: Vec<f64> = outputs
            .iter()
            .map(|&o| if o == c { 4.0 } else { 1.0 })
            .collect();
        assert_eq!(out, expected);
        let nnz = compiled.jacobian_pattern().nnz();
        assert_eq!(nnz, usize::from(outputs.contains(&x)));
        assert_eq!(compiled.hessian_pattern().nnz(), 0);
    }
    let mut g0 = Graph::new();
    let k = g0.constant(-2.0);
    let s = g0.abs(k);
    let f = Function::from_graph("constant", g0, vec![], vec![s]).unwrap();
    let compiled = CompiledFunction::new(f).unwrap();
    let mut work = vec![0.0; compiled.work_len()];
    let mut out = [0.0];
    compiled.value(&[], &mut out, &mut work);
    assert_eq!(out, [2.0]);
}

#[test]
fn lane_evaluation_matches_scalar_evaluation_bit_for_bit() {
    let (mut g, x, y) = two_inputs();
    let mut outs = Vec::new();
    let s = g.sin(x);
    let p = g.mul(s, y);
    let q = g.add(p, x);
    outs.push(q);
    let half = g.constant(0.5);
    outs.push(g.powc(y, 1.5));
    outs.push(g.pow(x, y));
    outs.push(g.powi(q, -3));
    let e = g.exp(p);
    outs.push(g.sub(e, p));
    outs.push(g.div(half, q));
    outs.push(g.log(x));
    outs.push(g.sqrt(y));
    let t = g.tan(p);
    outs.push(g.abs(t));
    outs.push(g.cos(q));
    let pq = g.mul(p, q);
    outs.push(g.sub(x, pq));
    let tape = Tape::compile(&g, &[x, y], &outs).unwrap();
    let points = [[0.3, 1.2], [-0.7, 0.4], [2.0, 3.0], [-1.0, 0.5]];
    let mut lanes_out = vec![vec![0.0; outs.len()]; 4];
    let mut work = vec![[0.0; 4]; tape.work_len()];
    let [o0, o1, o2, o3] = &mut lanes_out[..] else {
        unreachable!()
    };
    tape.eval_lanes(
        [
            &points[0][..],
            &points[1][..],
            &points[2][..],
            &points[3][..],
        ],
        [&mut o0[..], &mut o1[..], &mut o2[..], &mut o3[..]],
        &mut work,
    );
    for (l, point) in points.iter().enumerate() {
        let scalar = tape.eval_to_vec(point);
        for (a, b) in lanes_out[l].iter().zip(&scalar) {
            assert!(
                a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()),
                "lane {l}: {a} vs {b}"
            );
        }
    }
    // log(-0.7) and (-0.7)^0.4 are NaN in lane 1, as in scalar evaluation.
    assert!(lanes_out[1][6].is_nan());
}
