//! `M(q) * a + bias(q, v)` in a problem file is lowered as one inverse-dynamics pass
//! (transcribe/lower.rs, docs/language.md): the defect stage function is then the very graph
//! that `inverse_dynamics(q, v, a)` gives, in either order of the sum, and `+ gravity(q)`
//! the one of `inverse_dynamics(q, 0, a)`; a sum whose two `q` differ is lowered as written
//! and keeps the mass-matrix graph, with the same values.

mod defect_common;
use brace_dsl::graph::Function;
use defect_common::{defect_of, point};

/// The defect stage function of ANYmal's dynamics with `lhs` as the left side of eq. 2.
fn defect(lhs: &str) -> Function {
    let urdf = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../std-lib/robots/anymal_kinova/anymal_kinova.urdf"
    );
    let source = format!(
        r#"robot anymal = urdf("{urdf}", base = floating_mrp)
problem p {{
    horizon 0.5
    mesh 4
    state q: vec[anymal.nq]
    state v: vec[anymal.nv]
    control tau: vec[anymal.nu]
    dynamics {{
        der(q) == anymal.qdot(q, v)
        {lhs} == anymal.selection()' * tau
    }}
    minimize sum(dot(tau, tau))
}}
"#
    );
    defect_of(&source)
}

fn max_relative_difference(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs() / (1.0 + x.abs().max(y.abs())))
        .fold(0.0, f64::max)
}

#[test]
fn mass_matrix_times_acceleration_plus_bias_is_one_inverse_dynamics_pass() {
    let rnea = defect("anymal.inverse_dynamics(q, v, der(v))");
    for sum in [
        "anymal.mass_matrix(q) * der(v) + anymal.bias(q, v)",
        "anymal.bias(q, v) + anymal.mass_matrix(q) * der(v)",
    ] {
        let f = defect(sum);
        assert_eq!(f.graph().len(), rnea.graph().len(), "{sum}: same graph");
        let x = point(&f);
        assert_eq!(f.eval(&x), rnea.eval(&x), "{sum}");
    }
    let gravity = defect("anymal.mass_matrix(q) * der(v) + anymal.gravity(q)");
    let at_rest = defect("anymal.inverse_dynamics(q, 0 * v, der(v))");
    assert_eq!(gravity.graph().len(), at_rest.graph().len());
    let x = point(&gravity);
    assert_eq!(gravity.eval(&x), at_rest.eval(&x));
}

#[test]
fn a_sum_over_two_configurations_is_lowered_as_written() {
    let rnea = defect("anymal.inverse_dynamics(q, v, der(v))");
    let written = defect("anymal.mass_matrix(q) * der(v) + anymal.bias(1.01 * q, v)");
    // The same sum with a subtraction, which the rewrite does not match.
    let reference = defect("anymal.mass_matrix(q) * der(v) - (-anymal.bias(1.01 * q, v))");
    assert!(
        written.graph().len() * 2 > 3 * rnea.graph().len(),
        "the mass-matrix graph ({} nodes) is kept, not the inverse dynamics ({}; 1.5x is the bound)",
        written.graph().len(),
        rnea.graph().len()
    );
    let x = point(&written);
    assert!(max_relative_difference(&written.eval(&x), &reference.eval(&x)) < 1e-13);
    // And it differs from the inverse dynamics at q: the configurations really differ.
    assert!(max_relative_difference(&written.eval(&x), &rnea.eval(&x)) > 1e-6);
}
