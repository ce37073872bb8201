//! The checked model (IR) of real problems: shapes, bounds, guesses, folded constants,
//! timings, objectives, robots, robust blocks, overrides through the library API.

use std::path::Path;

use brace_dsl::check::ir::*;
use brace_dsl::{Compiled, Options, compile, compile_with, load_file, load_file_with};

fn example(name: &str) -> Compiled {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../examples")
        .join(format!("{name}.brace"));
    load_file(&path).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn ok(src: &str) -> Compiled {
    compile(src).unwrap_or_else(|e| panic!("{e}"))
}

/// A problem around `items`, with top-level `top`.
fn with_problem(top: &str, items: &str) -> String {
    format!(
        "{top}\nproblem p {{\n horizon 1\n mesh 10\n state x: real\n control u: real in [-1, 1]\n \
         dynamics {{ der(x) == u }}\n{items}\n minimize integral(u^2)\n}}\n"
    )
}

fn param(c: &Compiled, name: &str) -> Value {
    c.model
        .params
        .iter()
        .find(|(n, _)| n == name)
        .unwrap_or_else(|| panic!("no param {name}"))
        .1
        .clone()
}

fn close(a: &Value, b: &[f64]) {
    assert_eq!(a.data.len(), b.len(), "{a}");
    for (x, y) in a.data.iter().zip(b) {
        assert!(x == y || (x - y).abs() < 1e-12, "{a} vs {b:?}");
    }
}

#[test]
fn cart_pole_model() {
    let c = example("cart_pole");
    let m = &c.model;
    assert_eq!(m.horizon, Horizon::Fixed(2.0));
    assert_eq!((m.intervals, m.integrator), (40, Integrator::Trapezoidal));
    let x = &m.states[0];
    assert_eq!(x.shape, Shape::vec(4));
    close(
        &x.lower,
        &[
            -2.0,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        ],
    );
    assert_eq!(
        x.init,
        Init::Linspace(
            Value {
                shape: Shape::vec(4),
                data: vec![0.0; 4]
            },
            Value {
                shape: Shape::vec(4),
                data: vec![1.0, std::f64::consts::PI, 0.0, 0.0]
            }
        )
    );
    close(&m.controls[0].upper, &[20.0]);
    assert_eq!(m.dynamics.len(), 3);
    // All three cart-pole equations are explicit, defining entries 0..2, 2 and 3 of x.
    let explicit: Vec<_> = m.dynamics.iter().map(|e| e.explicit()).collect();
    assert_eq!(
        explicit,
        [
            Some((StateId(0), 0..2)),
            Some((StateId(0), 2..3)),
            Some((StateId(0), 3..4))
        ]
    );
    assert_eq!(
        m.lets.iter().map(|l| l.name.as_str()).collect::<Vec<_>>(),
        ["theta", "dtheta", "den"]
    );
    let timings: Vec<(Timing, usize)> = m.constraints.iter().map(|c| (c.timing, c.rows)).collect();
    assert_eq!(timings, [(Timing::Start, 4), (Timing::End, 4)]);
    let Some(obj) = &m.objective.expr else {
        panic!()
    };
    assert!(matches!(
        obj.kind,
        ExprKind::Aggregate(Aggregate::Integral, _)
    ));
    assert!(c.warnings.is_empty());
}

#[test]
fn free_final_time_is_a_var() {
    let c = example("brachistochrone");
    let m = &c.model;
    let Horizon::Free(t) = m.horizon else {
        panic!("{:?}", m.horizon)
    };
    let var = &m.vars[t.0];
    assert_eq!(var.name, "T");
    close(&var.lower, &[0.1]);
    close(&var.upper, &[10.0]);
    assert_eq!(var.init, Init::Const(Value::scalar(1.0)));
    // minimize T: a var outside any time aggregate.
    assert!(matches!(
        m.objective.expr.as_ref().unwrap().kind,
        ExprKind::Var(_)
    ));
    let s = c.summary().unwrap();
    assert_eq!(
        (s.decision_variables, s.constraints),
        (3 * 51 + 50 + 1, 3 * 50 + 3 + 2)
    );
}

#[test]
fn params_are_overridden_through_the_api() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/goddard.brace");
    let c = load_file_with(&path, &Options::default().set("T_max", "4.25")).unwrap();
    close(&c.model.controls[0].upper, &[4.25]);
    close(&param(&c, "T_max"), &[4.25]);
    assert_eq!(c.model.objective.sense, Sense::Maximize);
    let e = load_file_with(&path, &Options::default().set("T_max", "[1, 2]")).unwrap_err();
    assert!(
        e.to_string().contains("is vec[2], but its type is real"),
        "{e}"
    );
    let e = load_file_with(&path, &Options::default().set("c", "1")).unwrap_err();
    assert!(e.to_string().contains("`c` is a const, not a param"), "{e}");
}

#[test]
fn constants_fold_through_user_and_std_functions() {
    let src = with_problem(
        "import std.rotations\nimport std.contact\n\
         param R2: mat[3, 3] = mrp_to_rotation(mrp_from_axis_angle([1, 2, 2] / 3, 2.1))\n\
         param R: mat[3, 3] = mrp_to_rotation(mrp_from_axis_angle([0, 0, 1], pi / 2))\n\
         param Rz: mat[3, 3] = rot_z(pi / 2)\n\
         param sk: vec[3] = skew([1, 2, 3]) * [4, 5, 6] - cross([1, 2, 3], [4, 5, 6])\n\
         param fp: vec[4] = friction_pyramid([1, -2, 10], 0.5)\n\
         param stack: mat[4, 2] = [eye(2), 2 * ones(2, 2)]\n\
         param n: real = 2 * 3 + 1",
        "",
    );
    let c = ok(&src);
    let rz = param(&c, "Rz");
    close(&rz, &[0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
    // The MRP of a quarter turn about z gives the same rotation matrix.
    close(&param(&c, "R"), &rz.data);
    close(&param(&c, "sk"), &[0.0, 0.0, 0.0]);
    // A rotation by 2.1 rad about n = (1, 2, 2) / 3 (Rodrigues' formula) and R' R = I.
    let r2 = param(&c, "R2");
    let n = [1.0 / 3.0, 2.0 / 3.0, 2.0 / 3.0];
    let (s, co) = (2.1f64.sin(), 2.1f64.cos());
    let skew = [[0.0, -n[2], n[1]], [n[2], 0.0, -n[0]], [-n[1], n[0], 0.0]];
    for i in 0..3 {
        for j in 0..3 {
            let want = co * f64::from(u8::from(i == j)) + s * skew[i][j] + (1.0 - co) * n[i] * n[j];
            assert!(
                (r2.get(i, j) - want).abs() < 1e-12,
                "R2[{i},{j}] = {} vs {want}",
                r2.get(i, j)
            );
            let rtr: f64 = (0..3).map(|k| r2.get(k, i) * r2.get(k, j)).sum();
            assert!((rtr - f64::from(u8::from(i == j))).abs() < 1e-12);
        }
    }
    let m = 0.5 / 2f64.sqrt() * 10.0;
    close(&param(&c, "fp"), &[1.0 - m, -1.0 - m, -2.0 - m, 2.0 - m]);
    close(
        &param(&c, "stack"),
        &[1.0, 0.0, 0.0, 1.0, 2.0, 2.0, 2.0, 2.0],
    );
    close(&param(&c, "n"), &[7.0]);
}

#[test]
fn default_guess_is_zero_moved_into_the_bounds() {
    let c = ok(&with_problem(
        "",
        " var a: vec[2] in [[1, -3], [2, -2]]\n always: a[0] + a[1] >= x",
    ));
    assert_eq!(
        c.model.vars[0].init,
        Init::Const(Value {
            shape: Shape::vec(2),
            data: vec![1.0, -2.0]
        })
    );
    // A constraint on states at every mesh point: N + 1 rows.
    assert_eq!(c.summary().unwrap().constraints, 10 + 11);
}

#[test]
fn mesh_index_timings_and_loops_unroll() {
    let c = ok(&with_problem(
        "",
        " at 0: x == 0\n at 10: x == 1\n for k in 1..4 { at k: x <= k }\n always: u <= 1",
    ));
    let t: Vec<Timing> = c.model.constraints.iter().map(|c| c.timing).collect();
    assert_eq!(
        t,
        [
            Timing::Start,
            Timing::End,
            Timing::At(1),
            Timing::At(2),
            Timing::At(3),
            Timing::Always
        ]
    );
    // The loop variable is folded into each copy.
    let ConstraintKind::Compare { rhs, .. } = &c.model.constraints[3].kind else {
        panic!()
    };
    assert_eq!(rhs.as_const(), Some(&Value::scalar(2.0)));
    // 10 defects + 2 + 3 point rows + 10 control rows (controls live on intervals).
    assert_eq!(c.summary().unwrap().constraints, 10 + 2 + 3 + 10);
}

#[test]
fn mesh_sum_and_element_sum_are_distinguished() {
    let src = "problem p {\n horizon 1\n mesh 4\n state x: vec[2]\n control u: vec[2]\n dynamics { der(x) == u }\n minimize sum(sum(u .* u))\n}";
    let c = ok(src);
    let Some(Expr {
        kind: ExprKind::Aggregate(Aggregate::MeshSum, inner),
        ..
    }) = &c.model.objective.expr
    else {
        panic!("{:?}", c.model.objective.expr)
    };
    assert!(matches!(inner.kind, ExprKind::Builtin(Builtin::Sum, _)));
    let err = compile(&src.replace("sum(sum(u .* u))", "sum(u .* u)")).unwrap_err();
    assert!(
        err.to_string()
            .contains("`sum` needs a scalar, found vec[2]"),
        "{err}"
    );
}

#[test]
fn unused_declarations_are_warned_about() {
    let c = ok(&with_problem(
        "import std.contact\nconst spare = 1\nfn helper(a: real) -> real { let b = 2; a }",
        " let unused_let = x * 2",
    ));
    let w: Vec<&str> = c.warnings.iter().map(|d| d.message.as_str()).collect();
    for expected in [
        "const `spare` is never used",
        "function `helper` is never used",
        "let binding `b` is never used",
        "let binding `unused_let` is never used",
        "nothing from this import is used",
    ] {
        assert!(w.contains(&expected), "missing `{expected}` in {w:?}");
    }
}

#[test]
fn robot_members_are_constants_and_functions_have_shapes() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("inputs/ok/robust_quadruped.brace");
    let c = load_file(&path).unwrap_or_else(|e| panic!("{e}"));
    let m = &c.model;
    let robot = &m.robots[0];
    assert_eq!(
        (robot.summary.nq, robot.summary.nv, robot.summary.nu),
        (24, 24, 18)
    );
    assert_eq!(m.states[0].shape, Shape::vec(24));
    close(&m.controls[0].upper, &robot.summary.effort_limit);
    // der(q) == v is explicit; M(q) der(v) + h == S' tau + Jc' lambda is implicit.
    assert_eq!(m.dynamics[0].explicit(), Some((StateId(0), 0..24)));
    assert_eq!(m.dynamics[1].explicit(), None);
    let jc = m.lets.iter().find(|l| l.name == "Jc").unwrap();
    assert_eq!(jc.value.shape, Shape::mat(12, 24));
    // The robust block: f in a ball of radius rho, two recourse terms, the disturbed
    // dynamics (24 rows), torque limits (18) and four friction pyramids (16).
    let b = &m.robust[0];
    assert_eq!(b.shape, Shape::vec(3));
    assert_eq!(b.set.def.name, "ball");
    assert!(matches!(b.set.radius.kind, ExprKind::Control(_)));
    // The radius is a decision: the two gains are scaled by it.
    assert!(b.scaled);
    assert_eq!(b.gains.len(), 2);
    assert_eq!(b.recourse.len(), 2);
    let rows: Vec<usize> = b.constraints.iter().map(|c| c.rows).collect();
    assert_eq!(rows, [24, 18, 4, 4, 4, 4]);
    // Eight frame-specific constraints from the loop over feet: pyramids and heights.
    let frames: Vec<Option<String>> = m
        .constraints
        .iter()
        .filter(|c| c.timing == Timing::Start && c.rows == 1)
        .map(|c| match &c.kind {
            ConstraintKind::Compare { lhs, .. } => match &lhs.kind {
                ExprKind::Slice { base, .. } => match &base.kind {
                    ExprKind::Robot { frame, .. } => frame.clone(),
                    _ => None,
                },
                _ => None,
            },
            _ => None,
        })
        .collect();
    assert_eq!(
        frames,
        ["LF_FOOT", "RF_FOOT", "LH_FOOT", "RH_FOOT"].map(|s| Some(s.to_string()))
    );
}

#[test]
fn relative_imports_resolve_against_the_importing_file() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("inputs/ok");
    let src = with_problem("import \"lib/vehicle.brace\"", " always: u <= v_max");
    let c = compile_with(
        &src,
        &Options {
            base_dir: Some(dir),
            ..Options::default()
        },
    )
    .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(c.model.constraints.len(), 1);
    assert!(
        compile(&src).is_err(),
        "from the wrong directory the import is missing"
    );
}
