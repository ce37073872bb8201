//! Functions that take a robot (docs/language.md, "Robot and frame parameters") and the
//! std.legged helpers built on them, against the robot's own functions: the stacked
//! contact Jacobians are the very graph of the hand-stacked `anymal.jacobian` calls, the
//! static balance of std.legged satisfies the equations that define it at a generic
//! configuration, and a model's stationary contacts are found through the helper.

mod defect_common;
use brace_dsl::graph::Function;
use defect_common::{defect_of, point};

const FEET: &str = r#"["LF_FOOT", "LH_FOOT", "RF_FOOT", "RH_FOOT"]"#;

/// A problem on ANYmal with `decls` before it and `body` inside (after q, v, tau, lambda).
fn anymal_problem(decls: &str, body: &str) -> String {
    format!(
        r#"import std.legged
robot anymal = urdf(std.anymal_kinova, base = floating_mrp)
const feet = {FEET}
{decls}
problem p {{
    horizon 0.5
    mesh 4
    state q: vec[anymal.nq]
    state v: vec[anymal.nv]
    control tau: vec[anymal.nu]
    control lambda: vec[12]
{body}
    minimize sum(dot(tau, tau))
}}
"#
    )
}

/// The defect stage function of a problem whose second dynamics row is `row`.
fn defect(decls: &str, row: &str) -> Function {
    let body =
        format!("    dynamics {{\n        der(q) == anymal.qdot(q, v)\n        {row}\n    }}");
    defect_of(&anymal_problem(decls, &body))
}

#[test]
fn contact_jacobians_is_the_hand_stacked_robot_jacobian() {
    let by_hand = defect(
        "",
        r#"anymal.mass_matrix(q) * der(v) + anymal.bias(q, v) == anymal.selection()' * tau + [anymal.jacobian(q, "LF_FOOT"), anymal.jacobian(q, "LH_FOOT"), anymal.jacobian(q, "RF_FOOT"), anymal.jacobian(q, "RH_FOOT")]' * lambda"#,
    );
    for jc in [
        "contact_jacobians(anymal, q, feet)",
        &format!("contact_jacobians(anymal, q, {FEET})"),
        "anymal.jacobian(q, feet)",
    ] {
        let helper = defect(
            "",
            &format!(
                "anymal.mass_matrix(q) * der(v) + anymal.bias(q, v) == anymal.selection()' * tau + {jc}' * lambda"
            ),
        );
        assert_eq!(helper.graph().len(), by_hand.graph().len(), "{jc}");
        let x = point(&helper);
        assert_eq!(helper.eval(&x), by_hand.eval(&x), "{jc}");
    }
}

#[test]
fn balance_forces_and_torques_carry_gravity() {
    // Static balance is S' tau + J' lambda = g(q) (the base rows: Jb' lambda = g_base,
    // which the least-norm solve must meet; the joint rows: tau's definition). The
    // velocity rows of this defect are that residual, whatever the inputs.
    let residual = defect(
        "",
        "anymal.gravity(q) - anymal.selection()' * balance_tau(anymal, q, feet) - contact_jacobians(anymal, q, feet)' * balance_lambda(anymal, q, feet) == 0 * der(v)",
    );
    let gravity = defect("", "anymal.gravity(q) == 0 * der(v)");
    let x = point(&residual);
    let (r, g) = (residual.eval(&x), gravity.eval(&x));
    // Implicit dynamics: the residuals of the two rows (q's 24, v's 24), then the steps.
    assert_eq!(r.len(), 96);
    let scale = g[24..48].iter().fold(0.0f64, |m, x| m.max(x.abs()));
    assert!(scale > 10.0, "gravity at the point: {scale}");
    let worst = r[24..48].iter().fold(0.0f64, |m, x| m.max(x.abs()));
    assert!(
        worst <= 1e-9 * scale,
        "static balance residual {worst} (gravity {scale})"
    );
    // The forces are not trivially zero: they carry the robot's weight.
    let lambda = defect(
        "",
        "[balance_lambda(anymal, q, feet), zeros(12)] == 0 * der(v)",
    );
    let l = lambda.eval(&x);
    let vertical: f64 = (0..4).map(|i| l[24 + 3 * i + 2]).sum();
    assert!(vertical.abs() > 100.0, "vertical contact force {vertical}");
}

#[test]
fn stationary_contacts_place_the_feet_for_replay_and_simulation() {
    let points = [
        0.37, 0.2, 0.0, -0.37, 0.2, 0.0, 0.37, -0.2, 0.0, -0.37, -0.2, 0.0,
    ];
    let list: Vec<String> = points.iter().map(|p| p.to_string()).collect();
    let body = format!(
        "    dynamics {{\n        der(q) == anymal.qdot(q, v)\n        anymal.mass_matrix(q) * der(v) + anymal.bias(q, v) == anymal.selection()' * tau + contact_jacobians(anymal, q, feet)' * lambda\n    }}\n    always: stationary_contacts(anymal, q, feet, [{}]) == 0",
        list.join(", ")
    );
    // The same through the stacked positions, `anymal.position(q, feet) == POINTS`.
    let stacked = body
        .replace(
            "stationary_contacts(anymal, q, feet, [",
            "anymal.position(q, feet) == [",
        )
        .replace("]) == 0", "]");
    assert_ne!(stacked, body);
    for source in [body, stacked] {
        let compiled =
            brace_dsl::compile(&anymal_problem("", &source)).unwrap_or_else(|e| panic!("{e}"));
        let roles = brace_dsl::roles::roles(&compiled.model).unwrap();
        let frames: Vec<&str> = roles.contacts.iter().map(|c| c.frame.as_str()).collect();
        assert_eq!(frames, ["LF_FOOT", "LH_FOOT", "RF_FOOT", "RH_FOOT"]);
        for (i, c) in roles.contacts.iter().enumerate() {
            assert_eq!(c.row, 3 * i, "{}", c.frame);
            let point = [points[3 * i], points[3 * i + 1], points[3 * i + 2]];
            assert_eq!(c.point, Some(point), "{source}");
        }
    }
}
