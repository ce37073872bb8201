//! The dynamics defect of one mesh interval (robot::dynamics_defect_function: anymal_kinova,
//! four feet, paper coordinates) through the compiled graph: build, differentiate and
//! compile times, graph and tape sizes, and per mesh point the value, the full Jacobian
//! (w.r.t. q_k, v_k, v_k+1, tau_k, lambda_k) and the Hessian of its Lagrangian; printed
//! beside our f64 RNEA/CRBA/dual-number derivatives, Pinocchio's figures
//! (tests/data/anymal_kinova/PINOCCHIO_TIMINGS.md; BRACE_ANYMAL_DIR names another folder
//! holding anymal_kinova.urdf and PINOCCHIO_TIMINGS.md) and the paper's Julia figure (Table III: 3801.85 us per evaluation of the
//! system-dynamics Jacobian, all mesh points).
//!
//! Tapes run as machine code; the interpreted Jacobian and value are timed as the
//! baseline. Run: `cargo bench -p brace-dsl --bench defect`. Microseconds per call: the mean over a
//! batch of calls, best of 30 batches.

mod anymal_common;

use std::hint::black_box;

use anymal_common::{pinocchio_table, pinocchio_us, time_once, time_us, urdf};
use brace_dsl::ad::differentiate;
use brace_dsl::eval::CompiledFunction;
use brace_dsl::robot::{
    ANYMAL_FEET, BaseKind, Model, Workspace, crba_into, dynamics_defect, dynamics_defect_function,
    rnea_derivatives, rnea_into, traced,
};

/// The paper's Table III: Jacobian of the system dynamics, all mesh points (Julia).
const PAPER_DYNAMICS_JACOBIAN_US: f64 = 3801.85;
/// Mesh sizes of the paper's Table IV.
const PAPER_MESH_POINTS: [usize; 3] = [11, 21, 41];
const H: f64 = 0.05;

fn main() {
    let model =
        Model::from_urdf_file(&urdf(), BaseKind::FloatingMrp).unwrap_or_else(|e| panic!("{e}"));
    let table = pinocchio_table();
    let (nv, nu) = (model.nv(), model.nu());

    // Build, differentiate, compile.
    let (function, trace_ms) =
        time_once(|| dynamics_defect_function(&model, &ANYMAL_FEET, H).expect("defect builds"));
    let traced_nodes = function.graph().len();
    let (_, differentiate_ms) = time_once(|| {
        let mut f = function.clone();
        let d = differentiate(&mut f);
        (f.graph().len(), d)
    });
    let (compiled, differentiate_compile_ms) =
        time_once(|| CompiledFunction::new(function).expect("defect compiles"));
    let all_nodes = compiled.function().graph().len();
    let (n, m) = (compiled.n_inputs(), compiled.n_outputs());
    let (jnz, hnz) = (
        compiled.jacobian_pattern().nnz(),
        compiled.hessian_pattern().nnz(),
    );

    // A generic point: |psi| < 1, joints off zero, non-zero velocities, torques, forces.
    let x: Vec<f64> = (0..n)
        .map(|i| {
            let s = ((i as f64) * 0.7).sin();
            match i {
                3..=5 => 0.3 * s,
                _ if i < nv => s,
                _ if i < 3 * nv => 2.0 * ((i as f64) * 1.3).cos(),
                _ if i < 3 * nv + nu => 20.0 * s,
                _ => 100.0 * s,
            }
        })
        .collect();
    let mut x_lambda = x.clone();
    x_lambda.extend((0..m).map(|i| ((i as f64) * 0.9).cos()));
    let mut work = vec![0.0; compiled.work_len()];
    let mut value = vec![0.0; m];
    let mut jac = vec![0.0; jnz];
    let mut value_jac = vec![0.0; m + jnz];
    let mut hess = vec![0.0; hnz];

    // The quick tier first, on copies (evaluation meets it before the full tier).
    let quick: Vec<_> = [compiled.jacobian_tape(), compiled.hessian_tape()]
        .iter()
        .map(|t| t.clone_untranslated())
        .collect();
    let (_, quick_ms) = time_once(|| quick.iter().all(|t| t.prepare_quick_native()));
    let t_jac_quick = time_us(2_000, || {
        quick[0].eval(black_box(&x), &mut jac, &mut work);
        black_box(&jac);
    });
    let t_hess_quick = time_us(500, || {
        quick[1].eval(black_box(&x_lambda), &mut hess, &mut work);
        black_box(&hess);
    });

    // Machine code for every tape, timed (it is otherwise made on first evaluation).
    let tapes = [
        compiled.value_tape(),
        compiled.jacobian_tape(),
        compiled.value_and_jacobian_tape(),
        compiled.hessian_tape(),
    ];
    let (native, native_ms) = time_once(|| tapes.iter().all(|t| t.prepare_native()));
    assert!(
        native,
        "the defect tapes translate to machine code (BRACE_JIT=0 set?)"
    );

    let calls = 2_000;
    let t_jac_interpreted = time_us(calls / 10, || {
        compiled
            .jacobian_tape()
            .interpret(black_box(&x), &mut jac, &mut work);
        black_box(&jac);
    });
    let t_value_interpreted = time_us(calls / 10, || {
        compiled
            .value_tape()
            .interpret(black_box(&x), &mut value, &mut work);
        black_box(&value);
    });
    let t_value = time_us(calls, || {
        compiled.value(black_box(&x), &mut value, &mut work);
        black_box(&value);
    });
    let t_jac = time_us(calls, || {
        compiled.jacobian(black_box(&x), &mut jac, &mut work);
        black_box(&jac);
    });
    let t_value_jac = time_us(calls, || {
        compiled
            .value_and_jacobian_tape()
            .eval(black_box(&x), &mut value_jac, &mut work);
        black_box(&value_jac);
    });
    let t_hess = time_us(calls / 4, || {
        compiled.hessian(black_box(&x_lambda), &mut hess, &mut work);
        black_box(&hess);
    });

    // The plain RNEA (body coordinates) through the graph: the like-for-like comparison
    // with computeRNEADerivatives (Jacobian w.r.t. q, v, a).
    let rnea_graph = traced::rnea_function(&model).expect("rnea traces");
    let rnea_nodes = rnea_graph.graph().len();
    let rnea_graph = CompiledFunction::new(rnea_graph).expect("rnea compiles");
    let mut rnea_work = vec![0.0; rnea_graph.work_len()];
    let mut rnea_jac = vec![0.0; rnea_graph.jacobian_pattern().nnz()];
    let qva = &x[..3 * nv];
    rnea_graph.jacobian_tape().prepare_native();
    let t_rnea_jac = time_us(calls, || {
        rnea_graph.jacobian(black_box(qva), &mut rnea_jac, &mut rnea_work);
        black_box(&rnea_jac);
    });

    // All defects of a 41-point mesh at once, in parallel (rayon, all cores).
    let intervals = PAPER_MESH_POINTS[2] - 1;
    let batch_inputs: Vec<f64> = (0..intervals).flat_map(|_| x.iter().copied()).collect();
    let offsets: Vec<usize> = (0..intervals).map(|k| k * jnz).collect();
    let mut batch_out = vec![0.0; intervals * jnz];
    let t_batch = time_us(calls / 40, || {
        compiled
            .jacobian_tape()
            .eval_points(black_box(&batch_inputs), &mut batch_out, &offsets)
            .expect("batch layout");
        black_box(&batch_out);
    });
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());

    // f64 references on the same state.
    let feet: Vec<usize> = ANYMAL_FEET
        .iter()
        .map(|f| model.frame_index(f).expect("foot frame"))
        .collect();
    let q = &x[..nv];
    let config = model.configuration(q);
    let (v, a) = (&x[nv..2 * nv], &x[2 * nv..3 * nv]);
    let mut ws = Workspace::<f64>::new(&model);
    let mut tau = vec![0.0; nv];
    let mut mass = vec![0.0; nv * nv];
    let t_rnea = time_us(calls, || {
        rnea_into(&model, &mut ws, black_box(&config), v, a, &mut tau);
        black_box(&tau);
    });
    let t_crba = time_us(calls, || {
        crba_into(&model, &mut ws, black_box(&config), &mut mass);
        black_box(&mass);
    });
    let t_dual = time_us(calls / 20, || {
        black_box(rnea_derivatives(&model, black_box(&config), v, a));
    });
    let t_defect_f64 = time_us(calls / 4, || {
        black_box(dynamics_defect(
            &model,
            &feet,
            H,
            black_box(q),
            v,
            &x[2 * nv..3 * nv],
            &x[3 * nv..3 * nv + nu],
            &x[3 * nv + nu..],
        ));
    });

    println!("dynamics defect of one mesh interval, anymal_kinova (nv = {nv}), 4 feet, h = {H}");
    println!("  inputs {n} (q 24, v_k 24, v_k1 24, tau 18, lambda 12), outputs {m}");
    println!("  graph: {traced_nodes} nodes traced, {all_nodes} with Jacobian and Hessian nodes");
    println!(
        "  tapes: value {} instrs, Jacobian {} instrs, value+Jacobian {} instrs, Hessian {} instrs; work {} slots",
        compiled.value_tape().len(),
        compiled.jacobian_tape().len(),
        compiled.value_and_jacobian_tape().len(),
        compiled.hessian_tape().len(),
        compiled.work_len()
    );
    println!(
        "  (plain rnea: {rnea_nodes} nodes traced, Jacobian tape {} instrs)",
        rnea_graph.jacobian_tape().len()
    );
    println!("  nnz: Jacobian {jnz} of {}, Hessian (lower) {hnz}", m * n);
    println!(
        "  build (trace) {trace_ms:.1} ms, differentiate {differentiate_ms:.1} ms, differentiate + compile {differentiate_compile_ms:.1} ms, machine code for the 4 tapes {native_ms:.1} ms (quick tier of the Jacobian and Hessian: {quick_ms:.1} ms)"
    );
    println!();
    println!("per mesh point, us per call (mean of a batch, best of 30 batches)");
    let pin = |name: &str| pinocchio_us(&table, name).map(|(lo, hi)| (lo, hi, 0.5 * (lo + hi)));
    let row = |what: &str, us: f64, against: Option<(&str, (f64, f64, f64))>| match against {
        Some((name, (lo, hi, mid))) => println!(
            "  {what:<36} {us:>9.2}   vs Pinocchio {name} {lo:.2} - {hi:.2}: {:.2}x",
            us / mid
        ),
        None => println!("  {what:<36} {us:>9.2}"),
    };
    let derivs = pin("computeRNEADerivatives(q, v, a)");
    let rnea_pin = pin("rnea(q, v, a)");
    let crba_pin = pin("crba(q)");
    row(
        "defect value (tape)",
        t_value,
        rnea_pin.map(|p| ("rnea", p)),
    );
    row(
        "defect Jacobian (tape)",
        t_jac,
        derivs.map(|p| ("computeRNEADerivatives", p)),
    );
    row(
        "defect value + Jacobian (one tape)",
        t_value_jac,
        derivs.map(|p| ("computeRNEADerivatives", p)),
    );
    row("defect Hessian of Lagrangian (tape)", t_hess, None);
    row("defect Jacobian (quick machine code)", t_jac_quick, None);
    row("defect Hessian (quick machine code)", t_hess_quick, None);
    row("defect value (interpreted tape)", t_value_interpreted, None);
    row(
        "defect Jacobian (interpreted tape)",
        t_jac_interpreted,
        None,
    );
    println!(
        "  machine code / interpreter: value {:.1}x, Jacobian {:.1}x faster",
        t_value_interpreted / t_value,
        t_jac_interpreted / t_jac
    );
    row(
        "rnea Jacobian (q, v, a; tape)",
        t_rnea_jac,
        derivs.map(|p| ("computeRNEADerivatives", p)),
    );
    row("defect, f64 generic code", t_defect_f64, None);
    row("f64 rnea", t_rnea, rnea_pin.map(|p| ("rnea", p)));
    row("f64 crba", t_crba, crba_pin.map(|p| ("crba", p)));
    row(
        "f64 rnea_derivatives (8-lane duals)",
        t_dual,
        derivs.map(|p| ("computeRNEADerivatives", p)),
    );
    println!(
        "  targets (issue 6): defect Jacobian <= 2x computeRNEADerivatives; f64 rnea <= 1.5x rnea"
    );
    if let Some((_, _, mid)) = derivs {
        println!(
            "  defect Jacobian / computeRNEADerivatives = {:.2}x (target 2x)",
            t_jac / mid
        );
    }
    println!();
    println!(
        "all mesh points: the paper's Julia code took {PAPER_DYNAMICS_JACOBIAN_US} us per dynamics Jacobian (Table III; mesh size not stated)"
    );
    for points in PAPER_MESH_POINTS {
        let intervals = points - 1;
        let ours = t_jac * intervals as f64;
        println!(
            "  M = {points:>2} mesh points ({intervals} defects), one thread: ours {ours:>8.1} us, paper / ours = {:.2}",
            PAPER_DYNAMICS_JACOBIAN_US / ours
        );
    }
    println!(
        "  M = 41, {intervals} defect Jacobians in parallel on {threads} threads: {t_batch:.1} us, paper / ours = {:.2}",
        PAPER_DYNAMICS_JACOBIAN_US / t_batch
    );
}
