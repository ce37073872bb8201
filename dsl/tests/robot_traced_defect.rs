//! The traced dynamics defect of one mesh interval (paper coordinates, ANYmal's four feet)
//! against the formula evaluated in f64 with the mass matrix, the bias and the foot
//! Jacobians, d = M (v_k1 - v_k) / h + h(q, v_k) - S tau - Js' lambda; its compiled
//! Jacobian against central differences of that formula; its Hessian of the Lagrangian
//! against differences of the Jacobian tape.

use brace_dsl::eval::CompiledFunction;
use brace_dsl::robot::{
    ANYMAL_FEET, BaseKind, Model, bias_mrp, dynamics_defect_function, frame_jacobian_mrp,
    mass_matrix_mrp,
};

const H: f64 = 0.05;

fn model(base: BaseKind) -> Model {
    let urdf = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../std-lib/robots/anymal_kinova/anymal_kinova.urdf"
    );
    Model::from_urdf_file(std::path::Path::new(urdf), base).unwrap()
}

/// A deterministic point x = [q, v_k, v_k1, tau, lambda] (|psi| < 1), varied by `seed`.
fn point(model: &Model, seed: u64) -> Vec<f64> {
    let mut state = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    let mut uniform = move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    };
    let (nv, nu) = (model.nv(), model.nu());
    let mut x: Vec<f64> = (0..nv).map(|_| uniform()).collect();
    if model.base_dofs() == 6 {
        for c in &mut x[3..6] {
            *c *= 0.5;
        }
    }
    x.extend((0..2 * nv).map(|_| 2.0 * uniform()));
    x.extend((0..nu).map(|_| 20.0 * uniform()));
    x.extend((0..12).map(|_| 100.0 * uniform()));
    x
}

/// The defect from its defining formula, in f64.
fn defect_formula(model: &Model, x: &[f64]) -> Vec<f64> {
    let (nv, nu) = (model.nv(), model.nu());
    let q = &x[..nv];
    let v_k = &x[nv..2 * nv];
    let v_k1 = &x[2 * nv..3 * nv];
    let tau = &x[3 * nv..3 * nv + nu];
    let lambda = &x[3 * nv + nu..];
    let m = mass_matrix_mrp(model, q);
    let mut d = bias_mrp(model, q, v_k);
    for i in 0..nv {
        for j in 0..nv {
            d[i] += m[i][j] * (v_k1[j] - v_k[j]) / H;
        }
    }
    let nb = model.base_dofs();
    for (i, t) in tau.iter().enumerate() {
        d[nb + i] -= t;
    }
    for (c, foot) in ANYMAL_FEET.iter().enumerate() {
        let jac = frame_jacobian_mrp(model, q, model.frame_index(foot).unwrap());
        for (r, row) in jac.iter().take(3).enumerate() {
            for (j, di) in d.iter_mut().enumerate() {
                *di -= row[j] * lambda[3 * c + r];
            }
        }
    }
    d
}

fn compiled(model: &Model) -> CompiledFunction {
    let f = dynamics_defect_function(model, &ANYMAL_FEET, H).unwrap();
    let names: Vec<(&str, usize)> = f
        .inputs()
        .iter()
        .map(|i| (i.name.as_str(), i.nodes.len()))
        .collect();
    let (nv, nu) = (model.nv(), model.nu());
    assert_eq!(
        names,
        vec![
            ("q", nv),
            ("v_k", nv),
            ("v_k1", nv),
            ("tau", nu),
            ("lambda", 12)
        ]
    );
    println!("defect: {} nodes traced", f.graph().len());
    let c = CompiledFunction::new(f).unwrap();
    println!(
        "defect with derivatives: {} nodes, Jacobian nnz {}, Hessian nnz {}",
        c.function().graph().len(),
        c.jacobian_pattern().nnz(),
        c.hessian_pattern().nnz()
    );
    c
}

fn max_abs(x: impl IntoIterator<Item = f64>) -> f64 {
    x.into_iter().fold(0.0, |m, v| {
        if v.is_nan() {
            f64::INFINITY
        } else {
            m.max(v.abs())
        }
    })
}

#[test]
fn defect_value_jacobian_and_hessian_floating_base() {
    let model = model(BaseKind::FloatingMrp);
    assert_eq!((model.nv(), model.nu()), (24, 18));
    check_defect(&model);
}

/// The same robot welded to the world: no base rows, lambda_b = lambda.
#[test]
fn defect_value_jacobian_and_hessian_fixed_base() {
    check_defect(&model(BaseKind::Fixed));
}

fn check_defect(model: &Model) {
    let c = compiled(model);
    let (n, m) = (c.n_inputs(), c.n_outputs());
    let (nv, nu, nb) = (model.nv(), model.nu(), model.base_dofs());
    assert_eq!((n, m), (3 * nv + nu + 12, nv));
    let mut work = vec![0.0; c.work_len()];
    let mut jac = vec![0.0; c.jacobian_pattern().nnz()];
    for seed in 0..4 {
        let x = point(model, seed);

        let mut d = vec![0.0; m];
        c.value(&x, &mut d, &mut work);
        let want = defect_formula(model, &x);
        let scale = max_abs(want.iter().copied()).max(1.0);
        let err = max_abs(d.iter().zip(&want).map(|(a, b)| a - b)) / scale;
        println!("seed {seed}: value scaled error {err:.3e} (scale {scale:.3e})");
        assert!(
            err < 1e-12,
            "defect value differs from the formula: {err:.3e}"
        );

        c.jacobian(&x, &mut jac, &mut work);
        let dense = c.jacobian_pattern().to_dense(&jac);
        let eps = 1e-6;
        let mut worst = 0.0_f64;
        let mut jscale = 1.0_f64;
        let mut fd = vec![vec![0.0; n]; m];
        for k in 0..n {
            let (mut xp, mut xm) = (x.clone(), x.clone());
            xp[k] += eps;
            xm[k] -= eps;
            let (dp, dm) = (defect_formula(model, &xp), defect_formula(model, &xm));
            for i in 0..m {
                fd[i][k] = (dp[i] - dm[i]) / (2.0 * eps);
                jscale = jscale.max(fd[i][k].abs());
            }
        }
        for i in 0..m {
            for k in 0..n {
                worst = worst.max((dense[i][k] - fd[i][k]).abs());
                if c.jacobian_pattern().position(i, k).is_none() {
                    assert!(
                        fd[i][k].abs() < 1e-7 * jscale,
                        "({i}, {k}) is missing from the Jacobian pattern but is {}",
                        fd[i][k]
                    );
                }
            }
        }
        let worst = worst / jscale;
        println!("seed {seed}: Jacobian vs central differences, scaled error {worst:.3e}");
        assert!(worst < 1e-7, "defect Jacobian differs: {worst:.3e}");
        // dd/dv_k1 = M / h and dd/dtau = -S: exact structure of the formula.
        let mass = mass_matrix_mrp(model, &x[..nv]);
        for i in 0..m {
            for j in 0..nv {
                let e = (dense[i][2 * nv + j] - mass[i][j] / H).abs();
                assert!(
                    e < 1e-9 * (1.0 + mass[i][j].abs() / H),
                    "dd/dv_k1 != M/h at ({i},{j})"
                );
            }
            for j in 0..nu {
                let want = if i == nb + j { -1.0 } else { 0.0 };
                assert!((dense[i][3 * nv + j] - want).abs() < 1e-14, "dd/dtau != -S");
            }
        }
    }

    // Hessian of lambda_d' d against central differences of the Jacobian tape.
    let x = point(model, 7);
    let mult: Vec<f64> = (0..m).map(|i| ((i as f64) * 1.31 + 0.2).cos()).collect();
    let mut grad_at = |x: &[f64]| -> Vec<f64> {
        c.jacobian(x, &mut jac, &mut work);
        let mut g = vec![0.0; n];
        for ((row, col), value) in c.jacobian_pattern().entries().zip(&jac) {
            g[col] += mult[row] * value;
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
    let mut x_lambda = x.clone();
    x_lambda.extend(&mult);
    let mut work = vec![0.0; c.work_len()];
    c.hessian(&x_lambda, &mut hess, &mut work);
    let lower = c.hessian_pattern().to_dense(&hess);
    let scale = max_abs(fd.iter().flatten().copied()).max(1.0);
    let worst = max_abs((0..n).flat_map(|i| {
        let (lower, fd) = (&lower, &fd);
        (0..=i).flat_map(move |j| [lower[i][j] - fd[i][j], lower[i][j] - fd[j][i]])
    })) / scale;
    println!(
        "Hessian vs differences of the Jacobian: scaled error {worst:.3e} (scale {scale:.3e})"
    );
    assert!(worst < 1e-6, "defect Hessian differs: {worst:.3e}");
}

#[test]
fn defect_builder_rejects_bad_input() {
    let model = model(BaseKind::FloatingMrp);
    let err = dynamics_defect_function(&model, &["LF_FOOT", "NO_SUCH_FOOT"], H).unwrap_err();
    assert!(err.message.contains("NO_SUCH_FOOT"), "{}", err.message);
    for h in [0.0, -0.1, f64::NAN, f64::INFINITY] {
        let err = dynamics_defect_function(&model, &ANYMAL_FEET, h).unwrap_err();
        assert!(err.message.contains("time step"), "{}", err.message);
    }
}
