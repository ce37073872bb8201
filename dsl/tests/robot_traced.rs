//! The rigid-body algorithms traced into graph functions and compiled to tapes, against
//! every state of `golden_rbd.json` (Pinocchio), with the tolerances of the f64 golden
//! test: relative 1e-9 per entry (1e-8 for derivatives), the error of an entry being
//! |ours - theirs| / max(1, max |theirs| over the quantity). BRACE_GOLDEN_RBD overrides
//! the golden file.
//!
//! * Body coordinates: tau, M, h, g, frame positions and LOCAL_WORLD_ALIGNED Jacobians
//!   directly; dtau_dq and dtau_dv from the Jacobian tape of `tau(q (+) delta, v, a)`
//!   (the RNEA traced as a function of a tangent perturbation delta of q, evaluated at
//!   delta = 0: the delta columns are the tangent-space q-derivative of golden_rbd.md,
//!   the v columns dtau_dv, the a columns M). The derivative the transcription uses, with
//!   respect to the MRP coordinates of q, is checked too, by the chain rule:
//!   dtau/d delta = dtau/dq * dq/d delta with dq/d delta = blockdiag(R, B(psi), I),
//!   B(psi) omega = psi_dot the MRP kinematics (`mrp_rate`).
//! * Paper coordinates: the golden values mapped with T = blockdiag(R', I, I):
//!   rnea_mrp = T'tau at (v, v_dot) = (T^-1 nu, d/dt T^-1 nu), M_p = T'M T,
//!   h_p = T'(M T_dot v + h), g_p = T'g, J_p = J T.
//! * The Hessian tape of lambda' RNEA against central differences of the Jacobian tape.

// Index loops read better than iterator chains for the matrix algebra here.
#![allow(clippy::needless_range_loop)]

use std::path::PathBuf;

use brace_dsl::eval::{CompiledFunction, Tape};
use brace_dsl::graph::Function;
use brace_dsl::robot::spatial::{Mat3, Vec3};
use brace_dsl::robot::{BaseKind, Model, State, mrp_from_quaternion, mrp_rate, traced};
use serde_json::Value;

/// The golden file and the folder of its URDF (`meta.urdf`): `BRACE_GOLDEN_RBD` and its
/// folder if set, else `tests/data/anymal_kinova/golden_rbd.json` and the std-lib's robot
/// folder (the same URDF Pinocchio read).
fn golden_paths() -> (PathBuf, PathBuf) {
    match std::env::var_os("BRACE_GOLDEN_RBD") {
        Some(p) => {
            let p = PathBuf::from(p);
            let dir = p.parent().unwrap().to_path_buf();
            (p, dir)
        }
        None => (
            PathBuf::from(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../tests/data/anymal_kinova/golden_rbd.json"
            )),
            PathBuf::from(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../std-lib/robots/anymal_kinova"
            )),
        ),
    }
}

fn load() -> (Model, Value) {
    let (path, urdf_dir) = golden_paths();
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    let golden: Value = serde_json::from_str(&text).unwrap();
    let urdf = urdf_dir.join(golden["meta"]["urdf"].as_str().unwrap());
    let model = Model::from_urdf_file(&urdf, BaseKind::FloatingMrp).unwrap();
    (model, golden)
}

fn all_states(golden: &Value) -> Vec<&Value> {
    golden["states"]
        .as_array()
        .unwrap()
        .iter()
        .chain(golden["reference_states"].as_array().unwrap())
        .collect()
}

fn flat(v: &Value) -> Vec<f64> {
    match v {
        Value::Array(items) => items.iter().flat_map(flat).collect(),
        Value::Number(n) => vec![n.as_f64().unwrap()],
        other => panic!("expected numbers, found {other}"),
    }
}

/// Worst scaled error; NaN counts as infinite.
fn scaled_error(ours: &[f64], theirs: &[f64]) -> f64 {
    assert_eq!(ours.len(), theirs.len(), "shape mismatch");
    let scale = theirs.iter().fold(1.0_f64, |m, x| m.max(x.abs()));
    ours.iter().zip(theirs).fold(0.0, |m: f64, (a, b)| {
        let e = (a - b).abs() / scale;
        if e.is_nan() { f64::INFINITY } else { m.max(e) }
    })
}

/// One golden state: q in MRP coordinates, body-coordinate v, a, and R.
struct Golden<'a> {
    q: Vec<f64>,
    v: Vec<f64>,
    a: Vec<f64>,
    r: Mat3<f64>,
    out: &'a Value,
    id: String,
}

fn golden_state<'a>(model: &Model, state: &'a Value) -> Golden<'a> {
    let parsed = State::from_json(model, state).unwrap();
    let quat = flat(&state["q"]["base_quaternion_xyzw"]);
    let psi = mrp_from_quaternion([quat[0], quat[1], quat[2], quat[3]]);
    let mut q = parsed.config.base.translation.0.to_vec();
    q.extend(psi);
    q.extend(&parsed.config.joints);
    Golden {
        q,
        v: parsed.v,
        a: parsed.a,
        r: parsed.config.base.rotation,
        out: &state["outputs"],
        id: state["id"].to_string(),
    }
}

/// Collects failures and worst errors per quantity.
#[derive(Default)]
struct Report {
    worst: std::collections::BTreeMap<String, f64>,
    failures: Vec<String>,
}

impl Report {
    fn check(&mut self, id: &str, key: &str, ours: &[f64], theirs: &[f64]) {
        let tol = if key.starts_with("dtau") { 1e-8 } else { 1e-9 };
        let e = scaled_error(ours, theirs);
        let w = self.worst.entry(key.to_string()).or_insert(0.0);
        *w = w.max(e);
        if e.is_nan() || e > tol {
            self.failures
                .push(format!("state {id}: {key} error {e:.3e} > {tol:e}"));
        }
    }

    fn finish(self, states: usize) {
        println!("{states} states");
        for (key, e) in &self.worst {
            println!("  worst scaled error {key:<28} {e:.3e}");
        }
        assert!(states > 0, "no states in the golden file");
        assert!(
            self.failures.is_empty(),
            "golden mismatches:\n{}",
            self.failures.join("\n")
        );
    }
}

/// The value tape of a traced function (its outputs over its declared inputs).
fn value_tape(f: &Function) -> Tape {
    println!("  {:<32} {:>7} nodes", f.name(), f.graph().len());
    Tape::compile(f.graph(), &f.input_nodes(), f.outputs()).unwrap()
}

fn cat(parts: &[&[f64]]) -> Vec<f64> {
    parts.iter().flat_map(|p| p.iter().copied()).collect()
}

/// Rows (0..nrows) x columns (c0..c0 + ncols) of a dense matrix, flattened.
fn block(dense: &[Vec<f64>], nrows: usize, c0: usize, ncols: usize) -> Vec<f64> {
    dense[..nrows]
        .iter()
        .flat_map(|row| row[c0..c0 + ncols].iter().copied())
        .collect()
}

#[test]
fn traced_body_coordinates_match_golden() {
    let (model, golden) = load();
    let nv = model.nv();
    let frames: Vec<String> = golden["states"][0]["outputs"]["frames"]
        .as_object()
        .unwrap()
        .keys()
        .cloned()
        .collect();

    let tangent = traced::rnea_tangent_function(&model).unwrap();
    println!(
        "  {:<32} {:>7} nodes",
        tangent.name(),
        tangent.graph().len()
    );
    let tangent = CompiledFunction::new(tangent).unwrap();
    println!(
        "  {:<32} {:>7} nodes with derivatives, Jacobian nnz {}",
        "rnea_tangent",
        tangent.function().graph().len(),
        tangent.jacobian_pattern().nnz()
    );
    let in_mrp = CompiledFunction::new(traced::rnea_function(&model).unwrap()).unwrap();
    let mass = value_tape(&traced::mass_matrix_function(&model).unwrap());
    let bias = value_tape(&traced::bias_function(&model).unwrap());
    let gravity = value_tape(&traced::gravity_function(&model).unwrap());
    let frame_tapes: Vec<(Tape, Tape)> = frames
        .iter()
        .map(|f| {
            (
                value_tape(&traced::frame_position_function(&model, f).unwrap()),
                value_tape(&traced::frame_jacobian_lwa_function(&model, f).unwrap()),
            )
        })
        .collect();

    let mut report = Report::default();
    let states = all_states(&golden);
    let mut work = vec![0.0; tangent.work_len()];
    let mut jac = vec![0.0; tangent.jacobian_pattern().nnz()];
    for state in &states {
        let s = golden_state(&model, state);
        let zero = vec![0.0; nv];
        let x = cat(&[&s.q, &zero, &s.v, &s.a]);
        let mut tau = vec![0.0; nv];
        tangent.value(&x, &mut tau, &mut work);
        report.check(&s.id, "tau", &tau, &flat(&s.out["tau"]));
        tangent.jacobian(&x, &mut jac, &mut work);
        let dense = tangent.jacobian_pattern().to_dense(&jac);
        // Inputs: q (nq), delta (nv), v (nv), a (nv).
        let nq = model.nq();
        let dq = block(&dense, nv, nq, nv);
        report.check(&s.id, "dtau_dq", &dq, &flat(&s.out["dtau_dq"]));
        let dv = block(&dense, nv, nq + nv, nv);
        report.check(&s.id, "dtau_dv", &dv, &flat(&s.out["dtau_dv"]));
        let da = block(&dense, nv, nq + 2 * nv, nv);
        report.check(&s.id, "dtau_da = M", &da, &flat(&s.out["M"]));

        // Chain rule from the MRP-coordinate q-derivative.
        let mut jac_mrp = vec![0.0; in_mrp.jacobian_pattern().nnz()];
        let mut work_mrp = vec![0.0; in_mrp.work_len()];
        in_mrp.jacobian(&cat(&[&s.q, &s.v, &s.a]), &mut jac_mrp, &mut work_mrp);
        let dense_mrp = in_mrp.jacobian_pattern().to_dense(&jac_mrp);
        let psi = Vec3([s.q[3], s.q[4], s.q[5]]);
        let mut dq_ddelta = vec![vec![0.0; nv]; nq];
        for k in 0..3 {
            let mut e = Vec3([0.0; 3]);
            e.0[k] = 1.0;
            let rate = mrp_rate(&psi, &e);
            for i in 0..3 {
                dq_ddelta[i][k] = s.r.0[i][k];
                dq_ddelta[3 + i][3 + k] = rate.0[i];
            }
        }
        for k in 6..nv {
            dq_ddelta[k][k] = 1.0;
        }
        let chained: Vec<f64> = (0..nv)
            .flat_map(|i| {
                let (row, b) = (&dense_mrp[i], &dq_ddelta);
                (0..nv).map(move |j| (0..nq).map(|k| row[k] * b[k][j]).sum::<f64>())
            })
            .collect();
        report.check(
            &s.id,
            "dtau_dq (MRP chain rule)",
            &chained,
            &flat(&s.out["dtau_dq"]),
        );
        let dv_mrp = block(&dense_mrp, nv, nq, nv);
        report.check(&s.id, "dtau_dv (MRP q)", &dv_mrp, &flat(&s.out["dtau_dv"]));

        report.check(&s.id, "M", &mass.eval_to_vec(&s.q), &flat(&s.out["M"]));
        let qv = cat(&[&s.q, &s.v]);
        report.check(&s.id, "h", &bias.eval_to_vec(&qv), &flat(&s.out["h"]));
        report.check(&s.id, "g", &gravity.eval_to_vec(&s.q), &flat(&s.out["g"]));
        for (name, (pos, jac_lwa)) in frames.iter().zip(&frame_tapes) {
            let f = &s.out["frames"][name];
            report.check(
                &s.id,
                "frames.position",
                &pos.eval_to_vec(&s.q),
                &flat(&f["position"]),
            );
            report.check(
                &s.id,
                "frames.jacobian_lwa",
                &jac_lwa.eval_to_vec(&s.q),
                &flat(&f["jacobian_lwa"]),
            );
        }
    }
    report.finish(states.len());
}

/// T'x for a generalised force x: base-linear entries rotated to world axes.
fn t_transpose(r: &Mat3<f64>, x: &[f64]) -> Vec<f64> {
    let mut y = x.to_vec();
    y[0..3].copy_from_slice(&r.mul_vec(&Vec3([x[0], x[1], x[2]])).0);
    y
}

#[test]
fn traced_paper_coordinates_match_golden() {
    let (model, golden) = load();
    let nv = model.nv();
    let frames: Vec<String> = golden["states"][0]["outputs"]["frames"]
        .as_object()
        .unwrap()
        .keys()
        .cloned()
        .collect();
    let rnea = value_tape(&traced::rnea_mrp_function(&model).unwrap());
    let mass = value_tape(&traced::mass_matrix_mrp_function(&model).unwrap());
    let bias = value_tape(&traced::bias_mrp_function(&model).unwrap());
    let gravity = value_tape(&traced::gravity_mrp_function(&model).unwrap());
    let jacobians: Vec<Tape> = frames
        .iter()
        .map(|f| value_tape(&traced::frame_jacobian_mrp_function(&model, f).unwrap()))
        .collect();

    let mut report = Report::default();
    let states = all_states(&golden);
    for state in &states {
        let s = golden_state(&model, state);
        let r = s.r;
        // Paper v: p_dot = R nu_lin; v_dot: p_ddot = R (a_lin + omega x nu_lin).
        let nu_lin = Vec3([s.v[0], s.v[1], s.v[2]]);
        let omega = Vec3([s.v[3], s.v[4], s.v[5]]);
        let mut v = s.v.clone();
        v[0..3].copy_from_slice(&r.mul_vec(&nu_lin).0);
        let mut v_dot = s.a.clone();
        let a_lin = Vec3([s.a[0], s.a[1], s.a[2]]);
        v_dot[0..3].copy_from_slice(&r.mul_vec(&(a_lin + omega.cross(&nu_lin))).0);

        let m = flat(&s.out["M"]);
        let tau_p = t_transpose(&r, &flat(&s.out["tau"]));
        report.check(
            &s.id,
            "rnea_mrp",
            &rnea.eval_to_vec(&cat(&[&s.q, &v, &v_dot])),
            &tau_p,
        );
        // M_p = T'M T: columns then rows of the base-linear block rotated.
        let mut mp: Vec<Vec<f64>> = (0..nv).map(|i| m[i * nv..(i + 1) * nv].to_vec()).collect();
        for row in mp.iter_mut() {
            let x = r.mul_vec(&Vec3([row[0], row[1], row[2]]));
            row[0..3].copy_from_slice(&x.0);
        }
        for j in 0..nv {
            let col: Vec<f64> = mp.iter().map(|row| row[j]).collect();
            let x = t_transpose(&r, &col);
            for i in 0..3 {
                mp[i][j] = x[i];
            }
        }
        report.check(&s.id, "M_mrp", &mass.eval_to_vec(&s.q), &mp.concat());
        // h_p = T'(M alpha0 + h), alpha0 = T_dot v = [-omega x nu_lin; 0].
        let alpha0_lin = -omega.cross(&nu_lin);
        let h = flat(&s.out["h"]);
        let m_alpha: Vec<f64> = (0..nv)
            .map(|i| (0..3).map(|k| m[i * nv + k] * alpha0_lin.0[k]).sum::<f64>() + h[i])
            .collect();
        report.check(
            &s.id,
            "h_mrp",
            &bias.eval_to_vec(&cat(&[&s.q, &v])),
            &t_transpose(&r, &m_alpha),
        );
        report.check(
            &s.id,
            "g_mrp",
            &gravity.eval_to_vec(&s.q),
            &t_transpose(&r, &flat(&s.out["g"])),
        );
        for (name, tape) in frames.iter().zip(&jacobians) {
            // J_p = J T: each row's base-linear part times R', i.e. R times it as a column.
            let j = flat(&s.out["frames"][name]["jacobian_lwa"]);
            let mut jp = j.clone();
            for row in 0..6 {
                let x = r.mul_vec(&Vec3([j[row * nv], j[row * nv + 1], j[row * nv + 2]]));
                jp[row * nv..row * nv + 3].copy_from_slice(&x.0);
            }
            report.check(&s.id, "frames.jacobian_mrp", &tape.eval_to_vec(&s.q), &jp);
        }
    }
    report.finish(states.len());
}

/// The Hessian tape of L = lambda' RNEA(q, v, a) (paper coordinates) against central
/// differences of the Jacobian tape: column k of H is d/dx_k (J' lambda).
#[test]
fn traced_rnea_hessian_matches_differences_of_jacobian() {
    let (model, golden) = load();
    let f = traced::rnea_mrp_function(&model).unwrap();
    let c = CompiledFunction::new(f).unwrap();
    println!(
        "rnea_mrp with derivatives: {} nodes, Jacobian nnz {}, Hessian nnz {}",
        c.function().graph().len(),
        c.jacobian_pattern().nnz(),
        c.hessian_pattern().nnz()
    );
    let (n, m) = (c.n_inputs(), c.n_outputs());
    let state = golden_state(&model, all_states(&golden)[3]);
    let x = cat(&[&state.q, &state.v, &state.a]);
    let lambda: Vec<f64> = (0..m).map(|i| ((i as f64) * 0.77 + 0.3).sin()).collect();
    let mut work = vec![0.0; c.work_len()];
    let mut jac = vec![0.0; c.jacobian_pattern().nnz()];
    let mut grad_at = |x: &[f64]| -> Vec<f64> {
        c.jacobian(x, &mut jac, &mut work);
        let mut g = vec![0.0; n];
        for ((row, col), value) in c.jacobian_pattern().entries().zip(&jac) {
            g[col] += lambda[row] * value;
        }
        g
    };
    let eps = 1e-6;
    let mut fd = vec![vec![0.0; n]; n];
    for k in 0..n {
        let (mut xp, mut xm) = (x.clone(), x.clone());
        xp[k] += eps;
        xm[k] -= eps;
        let (gp, gm) = (grad_at(&xp), grad_at(&xm));
        for j in 0..n {
            fd[j][k] = (gp[j] - gm[j]) / (2.0 * eps);
        }
    }
    let mut hess = vec![0.0; c.hessian_pattern().nnz()];
    let mut work = vec![0.0; c.work_len()];
    c.hessian(&cat(&[&x, &lambda]), &mut hess, &mut work);
    let lower = c.hessian_pattern().to_dense(&hess);
    let scale = fd.iter().flatten().fold(1.0_f64, |a, b| a.max(b.abs()));
    let mut worst = 0.0_f64;
    for i in 0..n {
        for j in 0..=i {
            let e = (lower[i][j] - fd[i][j]).abs() / scale;
            worst = worst.max(if e.is_nan() { f64::INFINITY } else { e });
            // FD is symmetric up to its error: the upper triangle must agree too.
            let e_sym = (lower[i][j] - fd[j][i]).abs() / scale;
            worst = worst.max(if e_sym.is_nan() { f64::INFINITY } else { e_sym });
        }
    }
    println!(
        "Hessian vs differences of the Jacobian: worst scaled error {worst:.3e} (scale {scale:.3e})"
    );
    assert!(
        worst < 1e-6,
        "Hessian differs from finite differences: {worst:.3e}"
    );
    // Entries absent from the pattern must be zero in the differences too.
    for i in 0..n {
        for j in 0..=i {
            if c.hessian_pattern().position(i, j).is_none() {
                assert!(
                    fd[i][j].abs() < 1e-6 * scale,
                    "({i}, {j}) missing from the Hessian pattern but {} by differences",
                    fd[i][j]
                );
            }
        }
    }
}
