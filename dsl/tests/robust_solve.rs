//! Robust blocks solve to answers derived by hand.
//!
//! The model: a planar two-link arm holds still at q0 against gravity; a force f at its tip
//! must be rejected by the torque recourse `tau += K * f` within the torque limits. The
//! static balance under the disturbance, `tau + J(q)' f == g(q)`, gives the coefficient
//! equations K = -J' and, row by row, `|g_i| + sigma(rho J'_i) <= tau_max` with sigma the
//! set's support function. So the largest radius is, per set:
//! - ball: min_i (tau_max - |g_i|) / norm(J'_i) (with the smoothing: sqrt(d^2 - eps^2) / n);
//! - box: min_i (tau_max - |g_i|) / sum(abs(J'_i));
//! - ellipsoid(r, E): the ball's with J'_i replaced by E' J'_i;
//! - segment(r, d): per row, the push along d loads one side of the limit only.
//!
//! Release mode: `cargo test --release -p brace-dsl --test robust_solve`.

mod cli_common;
mod solve_common;

use brace_dsl::cli::solve::build_solver;
use brace_solvers::Status;
use solve_common::*;

const L1: f64 = 0.5;
const L2: f64 = 0.4;
const M1: f64 = 2.0;
const M2: f64 = 1.5;
const G0: f64 = 9.81;
const TAU_MAX: f64 = 20.0;
const Q0: [f64; 2] = [0.3, 0.5];
const EPS: f64 = 1e-3;

/// The hold problem with the given set and radius declaration, over 4 intervals.
fn hold(set: &str, radius_decl: &str, gain: &str, objective: &str) -> String {
    format!(
        "const l1 = {L1}\nconst l2 = {L2}\nconst m1 = {M1}\nconst m2 = {M2}\nconst g0 = {G0}\n\
         param tau_max: real = {TAU_MAX}\nparam q0: vec[2] = [{}, {}]\n\
         fn gravity_torque(q: vec[2]) -> vec[2] {{\n\
             let c1 = cos(q[0])\n    let c12 = cos(q[0] + q[1])\n\
             [(m1 * l1 / 2 + m2 * l1) * g0 * c1 + m2 * l2 / 2 * g0 * c12, m2 * l2 / 2 * g0 * c12]\n}}\n\
         fn tip_jacobian(q: vec[2]) -> mat[2, 2] {{\n\
             let s1 = sin(q[0])\n    let s12 = sin(q[0] + q[1])\n\
             let c1 = cos(q[0])\n    let c12 = cos(q[0] + q[1])\n\
             [-l1 * s1 - l2 * s12, -l2 * s12; l1 * c1 + l2 * c12, l2 * c12]\n}}\n\
         problem hold {{\n    horizon 1\n    mesh 4\n    state q: vec[2] init q0\n\
             control tau: vec[2] init gravity_torque(q0)\n    control K: {gain}\n    {radius_decl}\n\
             dynamics {{ der(q) == [0, 0] }}\n    at start: q == q0\n\
             robust for f: vec[2] in {set} with tau += K * f {{\n\
                 tau + tip_jacobian(q)' * f == gravity_torque(q)\n\
                 -tau_max <= tau <= tau_max\n    }}\n    {objective}\n}}\n",
        Q0[0], Q0[1]
    )
}

/// Gravity torques and the rows of J' (J'_i is column i of J) at q0.
fn arm() -> ([f64; 2], [[f64; 2]; 2]) {
    let (q1, q12) = (Q0[0], Q0[0] + Q0[1]);
    let g = [
        (M1 * L1 / 2.0 + M2 * L1) * G0 * q1.cos() + M2 * L2 / 2.0 * G0 * q12.cos(),
        M2 * L2 / 2.0 * G0 * q12.cos(),
    ];
    let jt = [
        [
            -L1 * q1.sin() - L2 * q12.sin(),
            L1 * q1.cos() + L2 * q12.cos(),
        ],
        [-L2 * q12.sin(), L2 * q12.cos()],
    ];
    (g, jt)
}

fn norm(v: [f64; 2]) -> f64 {
    v[0].hypot(v[1])
}

/// Solves with ipm (or another backend by name) and returns rho at each interval.
fn radii(source: &str, solver: &str) -> (Vec<f64>, brace_solvers::Solution, serde_json::Value) {
    let (model, mut t) = transcribed(source);
    let options = vec![("print_level".to_string(), "0".to_string())];
    let (mut backend, _) = build_solver(solver, false, &options).expect("solver");
    let s = backend.solve(&mut t.nlp, None).expect("solve starts");
    let traj = t.trajectory(&model, &s.x);
    let rho = traj
        .get("rho")
        .map(|r| r.values.iter().map(|v| v[0]).collect())
        .unwrap_or_default();
    let k = traj
        .get("K")
        .map(|k| serde_json::json!(k.values))
        .unwrap_or_default();
    (rho, s, k)
}

fn ball_answer() -> f64 {
    let (g, jt) = arm();
    (0..2)
        .map(|i| ((TAU_MAX - g[i].abs()).powi(2) - EPS * EPS).sqrt() / norm(jt[i]))
        .fold(f64::INFINITY, f64::min)
}

/// The `robust_push` problem of docs/language.md.
fn docs_robust_push() -> String {
    let docs = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/language.md"))
        .unwrap();
    let start = docs.find("problem robust_push").unwrap();
    let end = start + docs[start..].find("\n}\n").unwrap() + 3;
    docs[start..end].to_string()
}

const RHO: &str = "control rho: real in [0, 1000] init 1";

#[test]
fn ball_radius_is_the_hand_answer_and_the_gains_are_minus_j_transpose() {
    let src = hold("ball(rho)", RHO, "mat[2, 2]", "maximize sum(rho)");
    let (rho, s, k) = radii(&src, "ipm");
    assert_eq!(s.status, Status::Optimal);
    let want = ball_answer();
    for r in &rho {
        assert!((r - want).abs() < 1e-6, "rho {r} against {want}");
    }
    // The smoothing lowers the radius below the exact SUF by a few 1e-8 here.
    let (g, jt) = arm();
    let exact = (TAU_MAX - g[0].abs()) / norm(jt[0]);
    assert!(want < exact && exact - want < 1e-6, "{want} {exact}");
    // K = -J' (reported unscaled, although the NLP holds rho K).
    let k0: Vec<f64> = serde_json::from_value(k[0].clone()).unwrap();
    let expect = [-jt[0][0], -jt[0][1], -jt[1][0], -jt[1][1]];
    for (a, b) in k0.iter().zip(expect) {
        assert!((a - b).abs() < 1e-6, "K {k0:?} against {expect:?}");
    }
}

#[test]
fn ipopt_reaches_the_same_robust_optimum() {
    if let Some(reason) = brace_solvers::ipopt::Ipopt::unavailable_reason() {
        assert!(
            std::env::var("BRACE_REQUIRE_BACKENDS").as_deref() != Ok("1"),
            "BRACE_REQUIRE_BACKENDS=1 but Ipopt is unavailable: {reason}"
        );
        eprintln!("skipped: Ipopt is unavailable here ({reason})");
        return;
    }
    let src = hold("ball(rho)", RHO, "mat[2, 2]", "maximize sum(rho)");
    let (ipm, a, _) = radii(&src, "ipm");
    let (ipopt, b, _) = radii(&src, "ipopt");
    assert_eq!((a.status, b.status), (Status::Optimal, Status::Optimal));
    assert!((a.objective - b.objective).abs() < 1e-6 * a.objective.abs());
    for (x, y) in ipm.iter().zip(&ipopt) {
        assert!((x - y).abs() < 1e-5, "{x} {y}");
    }
}

#[test]
fn box_ellipsoid_and_segment_radii_are_the_hand_answers() {
    let (g, jt) = arm();
    let margin = |i: usize| TAU_MAX - g[i].abs();
    // box: the support of the cube is the l1 norm, written with exact auxiliaries.
    let want_box = (0..2)
        .map(|i| margin(i) / (jt[i][0].abs() + jt[i][1].abs()))
        .fold(f64::INFINITY, f64::min);
    let (rho, s, _) = radii(
        &hold("box(rho)", RHO, "mat[2, 2]", "maximize sum(rho)"),
        "ipm",
    );
    assert_eq!(s.status, Status::Optimal);
    for r in &rho {
        assert!((r - want_box).abs() < 1e-6, "box: {r} against {want_box}");
    }
    // ellipsoid(r, E), E = diag(2, 0.5): f = r E u, so J'_i becomes E' J'_i.
    let want_ell = (0..2)
        .map(|i| {
            let n = norm([2.0 * jt[i][0], 0.5 * jt[i][1]]);
            (margin(i).powi(2) - EPS * EPS).sqrt() / n
        })
        .fold(f64::INFINITY, f64::min);
    let (rho, s, _) = radii(
        &hold(
            "ellipsoid(rho, [2, 0; 0, 0.5])",
            RHO,
            "mat[2, 2]",
            "maximize sum(rho)",
        ),
        "ipm",
    );
    assert_eq!(s.status, Status::Optimal);
    for r in &rho {
        assert!(
            (r - want_ell).abs() < 1e-6,
            "ellipsoid: {r} against {want_ell}"
        );
    }
    // segment(r, d), d = +x: f = s r d, s in [0, 1]; tau_i = g_i - s r J'_i[0] must stay in
    // [-tau_max, tau_max], which only one side of each row limits.
    let want_seg = (0..2)
        .map(|i| {
            let c = -jt[i][0];
            if c > 0.0 {
                (TAU_MAX - g[i]) / c
            } else {
                (TAU_MAX + g[i]) / -c
            }
        })
        .fold(f64::INFINITY, f64::min)
        .min(1000.0);
    let (rho, s, k) = radii(
        &hold(
            "segment(rho, [3, 0])",
            RHO,
            "mat[2, 2]",
            "maximize sum(rho)",
        ),
        "ipm",
    );
    assert_eq!(s.status, Status::Optimal);
    // Only K d enters: the solution reports K = (K d) d' with K d = -J' d.
    let k0: Vec<f64> = serde_json::from_value(k[0].clone()).unwrap();
    let expect = [-jt[0][0], 0.0, -jt[1][0], 0.0];
    for (a, b) in k0.iter().zip(expect) {
        assert!((a - b).abs() < 1e-6, "K {k0:?} against {expect:?}");
    }
    for r in &rho {
        assert!(
            (r - want_seg).abs() < 1e-5 * want_seg,
            "segment: {r} against {want_seg}"
        );
    }
    // A push along one direction is easier to reject than a ball of pushes.
    assert!(want_seg > ball_answer());
}

#[test]
fn a_constant_radius_keeps_the_gains_unscaled() {
    // Least torque effort with a fixed ball of 3 N: the balance fixes tau = g and K = -J',
    // and the robust torque rows hold with margin.
    let src = hold("ball(3)", "", "mat[2, 2]", "minimize sum(dot(tau, tau))");
    let (model, mut t) = transcribed(&src);
    let s = solve(&mut t);
    assert_eq!(s.status, Status::Optimal);
    let (g, jt) = arm();
    let traj = t.trajectory(&model, &s.x);
    let k = &traj.get("K").unwrap().values[2];
    let expect = [-jt[0][0], -jt[0][1], -jt[1][0], -jt[1][1]];
    for (a, b) in k.iter().zip(expect) {
        assert!((a - b).abs() < 1e-7, "K {k:?} against {expect:?}");
    }
    let tau = &traj.get("tau").unwrap().values[1];
    assert!((tau[0] - g[0]).abs() < 1e-7 && (tau[1] - g[1]).abs() < 1e-7);
    assert!((s.objective - 4.0 * (g[0] * g[0] + g[1] * g[1])).abs() < 1e-6);
}

#[test]
fn the_counterpart_written_by_hand_gives_the_same_optimum() {
    // Eq. 26-34 for the same arm, without a robust block: Kbar = rho K as a decision, the
    // coefficient equations Kbar + rho J' = 0 and the smoothed torque rows.
    let robust = hold("ball(rho)", RHO, "mat[2, 2]", "maximize sum(rho)");
    let by_hand = robust
        .replace("control K: mat[2, 2]", "control Kbar: mat[2, 2]")
        .replace(
            "robust for f: vec[2] in ball(rho) with tau += K * f {\n\
             tau + tip_jacobian(q)' * f == gravity_torque(q)\n\
             -tau_max <= tau <= tau_max\n    }",
            "always: tau == gravity_torque(q)\n\
             always: Kbar + rho * tip_jacobian(q)' == zeros(2, 2)\n\
             for i in 0..2 {\n\
                 always: tau[i] + sqrt(dot(Kbar[i, 0..2], Kbar[i, 0..2]) + 1e-6) <= tau_max\n\
                 always: -tau[i] + sqrt(dot(Kbar[i, 0..2], Kbar[i, 0..2]) + 1e-6) <= tau_max\n\
             }",
        );
    assert_ne!(robust, by_hand, "the replacement must apply");
    let (a, sa, _) = radii(&robust, "ipm");
    let (b, sb, _) = radii(&by_hand, "ipm");
    assert_eq!((sa.status, sb.status), (Status::Optimal, Status::Optimal));
    assert!(
        (sa.objective - sb.objective).abs() < 1e-7,
        "{} {}",
        sa.objective,
        sb.objective
    );
    for (x, y) in a.iter().zip(&b) {
        assert!((x - y).abs() < 1e-7);
    }
}

#[test]
fn the_docs_robust_push_solves_with_every_integrator() {
    // docs/language.md's `robust_push`: nothing limits the push but the force bounds, so
    // rho reaches its bound 5 at every interval, whatever the integrator.
    let body = docs_robust_push();
    let body = body.as_str();
    for integrator in ["euler", "trapezoidal", "hermite_simpson"] {
        let src = format!(
            "import std.contact\n{}",
            body.replace(
                "mesh 10\n",
                &format!("mesh 10\n    integrator {integrator}\n")
            )
        );
        let (model, mut t) = transcribed(&src);
        let s = solve(&mut t);
        assert_eq!(s.status, Status::Optimal, "{integrator}");
        let objective = t.objective_sign * s.objective;
        assert!((objective - 50.0).abs() < 1e-6, "{integrator}: {objective}");
        let traj = t.trajectory(&model, &s.x);
        assert_eq!(traj.get("rho").unwrap().values.len(), 10);
    }
}

#[test]
fn derivatives_of_the_counterpart_match_finite_differences() {
    for set in [
        "ball(rho)",
        "box(rho)",
        "segment(rho, [1, 2])",
        "ellipsoid(rho, [1, 0.5; 0, 2])",
    ] {
        let src = hold(set, RHO, "mat[2, 2]", "maximize sum(rho)");
        let (_, mut t) = transcribed(&src);
        let mut x = vec![0.0; brace_solvers::Nlp::num_variables(&t.nlp)];
        brace_solvers::Nlp::initial_point(&t.nlp, &mut x);
        let x = perturbed(&t.nlp, &x);
        let compared = finite_difference_check(&mut t.nlp, &x, 1e-5);
        assert!(compared > 50, "{set}: {compared}");
    }
}

/// Rows per interval of each robust block's stage function.
fn robust_rows(t: &brace_dsl::transcribe::Transcription) -> Vec<usize> {
    t.nlp
        .stage_summary()
        .into_iter()
        .filter(|(label, ..)| label.starts_with("robust block"))
        .map(|(_, _, outputs, _)| outputs)
        .collect()
}

#[test]
fn the_flagship_sized_block_keeps_18_coefficient_equations_and_no_dynamics_row() {
    // ANYmal with its arm (tests/inputs/ok/robust_quadruped.brace): the disturbed dynamics
    // (24 rows, 3 entries of f) give 72 coefficient equations; K_tau enters the 18
    // actuated ones through S' = [0; I] and is eliminated, leaving the 6 floating-base rows
    // x 3 = 18 (the paper's eq. 33). The nominal dynamics are not repeated. Torque limits:
    // 18 x 2 one-sided rows; friction pyramids: 16.
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../tests/inputs/ok/robust_quadruped.brace"
    );
    let compiled = brace_dsl::load_file(std::path::Path::new(path)).unwrap();
    let on = brace_dsl::transcribe::transcribe(&compiled.model).unwrap();
    assert_eq!(robust_rows(&on), [18 + 36 + 16]);
    let off = brace_dsl::transcribe::transcribe_with(
        &compiled.model,
        &brace_dsl::transcribe::Options {
            eliminate_gains: false,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(robust_rows(&off), [72 + 36 + 16]);
    // The eliminated gain's 54 entries per interval are fixed in the NLP.
    let fixed = |t: &brace_dsl::transcribe::Transcription| {
        let n = brace_solvers::Nlp::num_variables(&t.nlp);
        let (mut lo, mut hi) = (vec![0.0; n], vec![0.0; n]);
        brace_solvers::Nlp::variable_bounds(&t.nlp, &mut lo, &mut hi);
        lo.iter().zip(&hi).filter(|(a, b)| a == b).count()
    };
    assert_eq!(fixed(&on) - fixed(&off), 54 * 20);
}

/// `f^1` is `f` and `f^0` a constant: both are affine and were refused as nonlinear.
/// Written `f^1`, the hold reaches the ball's hand answer; `f^2` is still refused.
#[test]
fn whole_constant_powers_of_the_disturbance_are_affine_when_they_are() {
    let src = hold("ball(rho)", RHO, "mat[2, 2]", "maximize sum(rho)");
    let written = src.replace("' * f ==", "' * f^1 ==");
    assert_ne!(src, written);
    let (rho, s, _) = radii(&written, "ipm");
    assert_eq!(s.status, Status::Optimal);
    for r in &rho {
        assert!((r - ball_answer()).abs() < 1e-6, "{r} vs {}", ball_answer());
    }
    let zero = src.replace(
        "-tau_max <= tau <= tau_max",
        "-tau_max <= tau + f^0 <= tau_max",
    );
    assert!(brace_dsl::compile(&zero).is_ok());
    let square = src.replace("' * f ==", "' * f^2 ==");
    let Err(refused) = brace_dsl::compile(&square) else {
        panic!("f^2 is refused");
    };
    let err = format!("{refused:?}");
    assert!(err.contains("affine in the disturbance"), "{err}");
}

/// An ellipsoid whose E has fewer columns than rows is seen through K E only, and K is
/// reduced to rank(E) columns also where E is rank-deficient (`(E'E)^-1 E'` does not
/// exist there, and the gain was left whole: 4 free entries per interval that no row
/// sees). With E = 0 no push reaches the rows: all of K is fixed, at the least-norm 0,
/// and rho goes to its bound.
#[test]
fn a_rank_deficient_ellipsoid_still_reduces_its_gain() {
    let src = hold(
        "ellipsoid(rho, [0; 0])",
        RHO,
        "mat[2, 2]",
        "maximize sum(rho)",
    );
    let compiled = brace_dsl::compile(&src).unwrap();
    let reports = brace_dsl::transcribe::robust::describe(
        &compiled.model,
        &brace_dsl::transcribe::Options::default(),
    )
    .unwrap();
    assert_eq!(reports[0].reduced.len(), 1, "{:?}", reports[0]);
    assert_eq!(reports[0].reduced_columns, Some(0), "{:?}", reports[0]);
    assert_eq!(reports[0].fixed_entries, 4, "{:?}", reports[0]);
    let (rho, s, k) = radii(&src, "ipm");
    assert_eq!(s.status, Status::Optimal);
    assert!(rho.iter().all(|r| (r - 1000.0).abs() < 1e-3), "{rho:?}");
    let entries: Vec<f64> = serde_json::from_value::<Vec<Vec<f64>>>(k.clone())
        .unwrap()
        .into_iter()
        .flatten()
        .collect();
    assert!(entries.iter().all(|v| v.abs() < 1e-9), "{k}");
}

/// A ball of radius 0 leaves the torque rows without a disturbance term, so they carry
/// no smoothing and `brace inspect --robust` must not show one (it printed
/// `a + sqrt(norm(c)^2 + eps^2) <= 0` for them); a radius of 3 does smooth them.
#[test]
fn rows_a_zero_radius_leaves_undisturbed_are_described_without_smoothing() {
    use brace_dsl::transcribe::robust::{FamilyKind, describe};
    let kinds = |set: &str| -> Vec<FamilyKind> {
        let compiled =
            brace_dsl::compile(&hold(set, "", "mat[2, 2]", "minimize sum(dot(tau, tau))")).unwrap();
        let reports =
            describe(&compiled.model, &brace_dsl::transcribe::Options::default()).unwrap();
        reports[0].families.iter().map(|f| f.kind).collect()
    };
    let zero = kinds("ball(0)");
    assert!(zero.contains(&FamilyKind::Undisturbed), "{zero:?}");
    assert!(!zero.contains(&FamilyKind::SmoothedNorm), "{zero:?}");
    let three = kinds("ball(3)");
    assert!(three.contains(&FamilyKind::SmoothedNorm), "{three:?}");
    assert!(!three.contains(&FamilyKind::Undisturbed), "{three:?}");
}

#[test]
fn elimination_on_and_off_reach_the_same_optimum() {
    let sources = [
        hold("ball(rho)", RHO, "mat[2, 2]", "maximize sum(rho)"),
        hold("box(rho)", RHO, "mat[2, 2]", "maximize sum(rho)"),
        hold("ball(3)", "", "mat[2, 2]", "minimize sum(dot(tau, tau))"),
    ];
    for src in &sources {
        let compiled = brace_dsl::compile(src).unwrap();
        let mut objective = Vec::new();
        let mut gains = Vec::new();
        for eliminate_gains in [true, false] {
            let options = brace_dsl::transcribe::Options {
                eliminate_gains,
                ..Default::default()
            };
            let mut t = brace_dsl::transcribe::transcribe_with(&compiled.model, &options).unwrap();
            let s = solve(&mut t);
            assert_eq!(s.status, Status::Optimal, "eliminate {eliminate_gains}");
            objective.push(s.objective);
            gains.push(
                t.trajectory(&compiled.model, &s.x)
                    .get("K")
                    .unwrap()
                    .values
                    .clone(),
            );
        }
        assert!((objective[0] - objective[1]).abs() < 1e-7 * (1.0 + objective[0].abs()));
        for (a, b) in gains[0].iter().flatten().zip(gains[1].iter().flatten()) {
            assert!((a - b).abs() < 1e-6, "K {a} against {b}");
        }
    }
}

#[test]
fn check_counts_what_the_counterpart_builds() {
    // The ellipsoid maps a 3-vector u onto the 2-vector f.
    for set in [
        "ball(rho)",
        "box(rho)",
        "segment(rho, [1, 2])",
        "ellipsoid(rho, [1, 0.5, 1; 0, 2, 1])",
    ] {
        let src = hold(set, RHO, "mat[2, 2]", "maximize sum(rho)");
        let compiled = brace_dsl::compile(&src).unwrap();
        let summary = compiled.summary().unwrap();
        let (_, t) = transcribed(&src);
        assert_eq!(
            (summary.decision_variables, summary.constraints),
            (
                brace_solvers::Nlp::num_variables(&t.nlp),
                brace_solvers::Nlp::num_constraints(&t.nlp)
            ),
            "{set}"
        );
        // K (4 entries on each of 4 intervals) is eliminated by the balance equations
        // for ball and box. The segment sees only K d: its second column is fixed (2
        // entries per interval) and the first holds K d. The wide ellipsoid's K E is not
        // a selection: K stays a decision.
        let fixed = match &set[..3] {
            "bal" | "box" => 16,
            "seg" => 8,
            _ => 0,
        };
        assert_eq!(summary.fixed_variables, fixed, "{set}");
        assert!(summary.to_string().contains("by the robust counterpart"));
    }
}

#[test]
fn elimination_finds_the_selection_however_the_text_writes_it() {
    // `S' * tau` and `[zeros(6), tau]` select the same rows: K_tau goes either way.
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../tests/inputs/ok/robust_quadruped.brace"
    );
    let source = std::fs::read_to_string(path).unwrap();
    let stacked = source.replace(
        "== S' * tau + Jc' * lambda + Je' * f",
        "== [zeros(6), tau] + Jc' * lambda + Je' * f",
    );
    assert_ne!(source, stacked);
    let dir = std::path::Path::new(path).parent().unwrap();
    for src in [&source, &stacked] {
        let options = brace_dsl::Options {
            base_dir: Some(dir.to_path_buf()),
            ..Default::default()
        };
        let compiled = brace_dsl::compile_with(src, &options).unwrap();
        let t = brace_dsl::transcribe::transcribe(&compiled.model).unwrap();
        assert_eq!(robust_rows(&t), [18 + 36 + 16]);
    }
}

#[test]
fn gain_guesses_are_scaled_by_the_radius_guess_and_set_names_are_not_reserved() {
    // The NLP starts K (no equation eliminates it here) at its guess 0.5 times rho's
    // guess 4; and `box` stays a usable name outside the set position.
    let src = "const box = 2\nproblem p {\n  horizon 1\n  mesh 3\n  state x: real\n  \
               control u: real init 1\n  control K: real init 0.5\n  \
               control rho: real in [0, 10] init 4\n  dynamics { der(x) == u }\n  \
               robust for f: real in box(rho) with u += K * f {\n    u <= box\n  }\n  \
               maximize sum(rho)\n}\n";
    let (model, mut t) = transcribed(src);
    let mut x = vec![0.0; brace_solvers::Nlp::num_variables(&t.nlp)];
    brace_solvers::Nlp::initial_point(&t.nlp, &mut x);
    let l = t.layout;
    // u, K, rho in declaration order on each interval.
    for k in 0..3 {
        assert_eq!(x[l.u(k) + 1], 0.5 * 4.0, "interval {k}");
    }
    // Read back as K.
    assert_eq!(
        t.trajectory(&model, &x).get("K").unwrap().values[0],
        vec![0.5]
    );
    // The rows u + abs(rho K) <= 2 leave rho free (K = 0): it reaches its bound 10 on
    // each of the 3 intervals.
    let s = solve(&mut t);
    assert_eq!(s.status, Status::Optimal);
    assert!((t.objective_sign * s.objective - 30.0).abs() < 1e-5);
}

/// `brace suf`'s check (which shares no code with the counterpart) on the solutions of
/// this file's problems: radius <= suf_affine <= suf_lp at every point, within its
/// documented tolerances.
#[test]
fn every_solved_robust_problem_passes_the_independent_check() {
    let mut sources = vec![
        format!("import std.contact\n{}", docs_robust_push()),
        example_source("robust_two_link_arm"),
    ];
    for set in [
        "ball(rho)",
        "box(rho)",
        "segment(rho, [3, 0])",
        "ellipsoid(rho, [2, 0; 0, 0.5])",
    ] {
        sources.push(hold(set, RHO, "mat[2, 2]", "maximize sum(rho)"));
    }
    sources.push(hold(
        "ball(3)",
        "",
        "mat[2, 2]",
        "minimize sum(dot(tau, tau))",
    ));
    for src in &sources {
        let compiled = brace_dsl::compile(src).unwrap();
        let model = &compiled.model;
        let mut t = brace_dsl::transcribe::transcribe(model).unwrap();
        let s = solve(&mut t);
        assert_eq!(s.status, Status::Optimal, "{}", model.name);
        let solution = brace_dsl::cli::solve::solution_json(model, &t, &s, "ipm");
        let required = brace_dsl::suf::required_names(model, 0);
        let nominal =
            brace_dsl::suf::nominal::from_solution(model, &t, &solution, &required).unwrap();
        let report = brace_dsl::suf::check(
            model,
            &nominal,
            &compiled.sources,
            &brace_dsl::suf::Options::default(),
        )
        .unwrap();
        assert!(
            report.failures().is_empty(),
            "{}: {:?}",
            model.name,
            report.failures()
        );
    }
}

/// `brace solve` runs a robust case first with every smoothing raised to a floor, then
/// smaller ones down to the model's eps, each stage from the last one solved
/// (docs/solve.md, "The smoothing continuation"): each stage's radius is the hand answer
/// with that stage's eps, the last one the answer with the model's eps, as a direct solve
/// gives, and solution.json counts every stage. A floor above the torque margins makes
/// the first stage infeasible: the model's stage then comes at once, from the case's own
/// start, and still ends at the answer.
#[test]
fn the_smoothing_continuation_reaches_the_hand_answer_through_smoother_ones() {
    let dir = cli_common::scratch("eps_continuation");
    let file = dir.join("hold.brace");
    std::fs::write(
        &file,
        hold("ball(rho)", RHO, "mat[2, 2]", "maximize sum(rho)"),
    )
    .unwrap();
    let run = |out: &str, extra: &[&str]| {
        let out_dir = dir.join(out);
        let mut args = vec![
            "solve",
            file.to_str().unwrap(),
            "--out",
            out_dir.to_str().unwrap(),
        ];
        args.extend(extra);
        let o = cli_common::brace(&args);
        let stderr = cli_common::text(&o.stderr);
        assert!(o.status.success(), "{stderr}");
        (
            cli_common::read_json(&out_dir.join("solution.json")),
            stderr,
        )
    };
    let (g, jt) = arm();
    // sum(rho) over the 4 intervals with the rows smoothed by eps.
    let answer = |eps: f64| {
        4.0 * (0..2)
            .map(|i| ((TAU_MAX - g[i].abs()).powi(2) - eps * eps).sqrt() / norm(jt[i]))
            .fold(f64::INFINITY, f64::min)
    };
    let close = |v: &serde_json::Value, want: f64| {
        let got = v["objective"].as_f64().unwrap();
        assert!((got - want).abs() < 1e-5, "{got} against {want}: {v}");
    };
    let (on, stderr) = run("on", &[]);
    assert!(
        stderr.contains("smoothed by at least 1, then 0.03162"),
        "{stderr}"
    );
    let c = &on["continuation"];
    assert_eq!(c["eps_floor"], 1.0);
    let stages = c["smoothed"].as_array().unwrap();
    assert_eq!(stages.len(), 2, "{c}");
    for (stage, eps) in stages.iter().zip([1.0, 1e-3f64.sqrt()]) {
        assert!(
            (stage["eps"].as_f64().unwrap() - eps).abs() < 1e-12,
            "{stage}"
        );
        assert_eq!(stage["status"], "optimal", "{stage}");
        close(stage, answer(eps));
    }
    assert!((c["model_eps_from"].as_f64().unwrap() - 1e-3f64.sqrt()).abs() < 1e-12);
    close(&on, answer(EPS));
    let (off, _) = run("off", &["--eps-continuation", "off"]);
    assert!(off.get("continuation").is_none());
    close(&off, answer(EPS));
    let iterations = |v: &serde_json::Value| v["iterations"].as_u64().unwrap();
    assert_eq!(
        iterations(&on),
        stages.iter().map(iterations).sum::<u64>() + iterations(&c["model_eps"])
    );
    let first = cli_common::read_json(&dir.join("on/stages/eps_floor=1/solution.json"));
    assert_eq!(iterations(&first), iterations(&stages[0]));
    // Joint 1's margin is 6.2 N m: no radius satisfies its rows smoothed by 100.
    let (fallback, stderr) = run("fallback", &["--eps-continuation", "100"]);
    let c = &fallback["continuation"];
    assert_eq!(c["smoothed"][0]["eps"], 100.0);
    assert_ne!(c["smoothed"][0]["status"], "optimal", "{c}");
    assert!(
        stderr.contains("the model's smoothing next, from the case's own start"),
        "{stderr}"
    );
    assert_eq!(c["smoothed"].as_array().unwrap().len(), 1, "{c}");
    assert_eq!(c["model_eps_from"], "start");
    close(&fallback, answer(EPS));
    let bad = cli_common::brace(&["solve", file.to_str().unwrap(), "--eps-continuation", "-1"]);
    assert_eq!(bad.status.code(), Some(2));
}
