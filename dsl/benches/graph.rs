//! Benchmark of the expression graph engine on a synthetic rigid-body-like stage
//! function (a serial chain: rotations, positions, velocities forward, forces and joint
//! torques backward), traced through the generic `Scalar` interface.
//!
//! Prints, for a function graph of about 10,000 nodes (64 links, 192 inputs, 70 outputs):
//! build / differentiate / compile times, nanoseconds per evaluation, per instruction and
//! per function node for the value, Jacobian and Hessian tapes, and baselines in the same
//! run: interpreting the graph node by node, and numeric reverse mode. Then batch
//! evaluation at 40 points (scalar, 4 lanes per instruction, rayon) and the build +
//! compile time of a ~100,000-node graph. Timings are the fastest of 15 batches, the least
//! disturbed on a shared machine. Run: `cargo bench -p brace-dsl --bench graph`
//! (`BRACE_BENCH_DIFFERENTIATE_ONLY=1` stops after differentiation, for profiling).

use std::hint::black_box;
use std::time::{Duration, Instant};

use brace_dsl::ad::{differentiate, numeric};
use brace_dsl::eval::{CompiledFunction, NATIVE_MAX_INSTRUCTIONS, Tape};
use brace_dsl::graph::Function;
use brace_dsl::scalar::Scalar;

type M3<S> = [[S; 3]; 3];
type V3<S> = [S; 3];

fn mat_mul<S: Scalar>(a: &M3<S>, b: &M3<S>) -> M3<S> {
    let mut c = [[S::zero(); 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            c[i][j] = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
        }
    }
    c
}

fn mat_vec<S: Scalar>(a: &M3<S>, v: &V3<S>) -> V3<S> {
    [0, 1, 2].map(|i| a[i][0] * v[0] + a[i][1] * v[1] + a[i][2] * v[2])
}

fn mat_t_vec<S: Scalar>(a: &M3<S>, v: &V3<S>) -> V3<S> {
    [0, 1, 2].map(|i| a[0][i] * v[0] + a[1][i] * v[1] + a[2][i] * v[2])
}

fn cross<S: Scalar>(a: &V3<S>, b: &V3<S>) -> V3<S> {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn add3<S: Scalar>(a: &V3<S>, b: &V3<S>) -> V3<S> {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// Rotation by `q` about coordinate axis `axis`.
fn rotation<S: Scalar>(axis: usize, q: S) -> M3<S> {
    let (c, s) = (q.cos(), q.sin());
    let (o, z) = (S::one(), S::zero());
    match axis {
        0 => [[o, z, z], [z, c, -s], [z, s, c]],
        1 => [[c, z, s], [z, o, z], [-s, z, c]],
        _ => [[c, -s, z], [s, c, z], [z, z, o]],
    }
}

/// A serial chain of `links` revolute joints: inputs q, v, a (joint positions,
/// velocities, accelerations), outputs joint torques and the tip position. Structure
/// like RNEA: a forward pass of kinematics and a backward pass of forces.
fn chain<S: Scalar>(q: &[S], v: &[S], a: &[S]) -> Vec<S> {
    let links = q.len();
    let mut rot = [
        [S::one(), S::zero(), S::zero()],
        [S::zero(), S::one(), S::zero()],
        [S::zero(), S::zero(), S::one()],
    ];
    let mut pos = [S::zero(); 3];
    let mut omega = [S::zero(); 3];
    let mut vel = [S::zero(); 3];
    let mut acc = [S::zero(), S::zero(), S::from_f64(9.81)];
    let mut frames = Vec::with_capacity(links);
    for k in 0..links {
        let axis = k % 3;
        rot = mat_mul(&rot, &rotation(axis, q[k]));
        let offset = [
            S::from_f64(0.1 + 0.01 * k as f64),
            S::from_f64(0.02),
            S::from_f64(0.05),
        ];
        let arm = mat_vec(&rot, &offset);
        pos = add3(&pos, &arm);
        let joint_axis = [rot[0][axis], rot[1][axis], rot[2][axis]];
        let spin = joint_axis.map(|e| e * v[k]);
        omega = add3(&omega, &spin);
        vel = add3(&vel, &cross(&omega, &arm));
        let alpha = joint_axis.map(|e| e * a[k]);
        acc = add3(
            &add3(&acc, &cross(&alpha, &arm)),
            &cross(&omega, &cross(&omega, &arm)),
        );
        frames.push((rot, arm, joint_axis, acc, omega));
    }
    let mut force = [S::zero(); 3];
    let mut moment = [S::zero(); 3];
    let mut tau = vec![S::zero(); links];
    for k in (0..links).rev() {
        let (rot_k, arm, joint_axis, acc_k, omega_k) = &frames[k];
        let mass = 1.0 + 0.1 * k as f64;
        force = add3(&force, &acc_k.map(|e| e * mass));
        let local = mat_t_vec(rot_k, omega_k);
        let gyro = cross(omega_k, &mat_vec(rot_k, &local.map(|e| e * (0.01 * mass))));
        moment = add3(&add3(&moment, &cross(arm, &force)), &gyro);
        tau[k] = joint_axis[0] * moment[0] + joint_axis[1] * moment[1] + joint_axis[2] * moment[2];
    }
    tau.extend_from_slice(&pos);
    tau.extend_from_slice(&vel);
    tau
}

fn build(links: usize) -> Function {
    Function::trace("chain", &[("q", links), ("v", links), ("a", links)], |x| {
        chain(&x[0], &x[1], &x[2])
    })
    .expect("synthetic chain is well formed")
}

/// Time of one call: the fastest of 15 batches of calls lasting ~20 ms each (the minimum
/// is the least disturbed by other processes on a shared machine).
fn time_per_call(mut f: impl FnMut()) -> Duration {
    let start = Instant::now();
    f();
    let once = start.elapsed().max(Duration::from_nanos(20));
    let per_batch =
        (Duration::from_millis(20).as_nanos() / once.as_nanos()).clamp(1, 1_000_000) as u32;
    let samples: Vec<Duration> = (0..15)
        .map(|_| {
            let t = Instant::now();
            for _ in 0..per_batch {
                f();
            }
            t.elapsed() / per_batch
        })
        .collect();
    samples.into_iter().min().expect("at least one sample")
}

fn ns(d: Duration) -> f64 {
    d.as_secs_f64() * 1e9
}

fn main() {
    let links = 64;
    let t = Instant::now();
    let f = build(links);
    let t_build = t.elapsed();
    let function_nodes = f.graph().len();
    let (n, m) = (f.n_inputs(), f.n_outputs());

    let t = Instant::now();
    let mut g = f.clone();
    let d = differentiate(&mut g);
    let t_diff = t.elapsed();
    if std::env::var_os("BRACE_BENCH_DIFFERENTIATE_ONLY").is_some() {
        // For profiling the symbolic differentiation alone.
        println!(
            "differentiate: {:.1} ms, {} nodes",
            t_diff.as_secs_f64() * 1e3,
            g.graph().len()
        );
        return;
    }
    let t = Instant::now();
    let x_nodes = g.input_nodes();
    let jac_tape = Tape::compile(g.graph(), &x_nodes, &d.jacobian_nodes).expect("compiles");
    let t_compile_jac = t.elapsed();
    let t = Instant::now();
    let c = CompiledFunction::new(f.clone()).expect("compiles");
    let t_all = t.elapsed();
    let total_nodes = g.graph().len();

    println!("synthetic chain, {links} links: {n} inputs, {m} outputs");
    println!("  function graph nodes          {function_nodes:>9}");
    println!("  graph nodes with derivatives  {total_nodes:>9}");
    let mut roots: Vec<_> = g.outputs().to_vec();
    roots.extend(&d.jacobian_nodes);
    roots.extend(&d.hessian_nodes);
    let used = g.graph().cone(&roots).iter().filter(|&&u| u).count();
    println!("  ... of which used by tapes    {used:>9}");
    println!(
        "  jacobian nnz {} of {} ; hessian (lower) nnz {} of {}",
        d.jacobian.nnz(),
        n * m,
        d.hessian.nnz(),
        n * (n + 1) / 2
    );
    println!(
        "  trace (build)                 {:>9.2} ms",
        t_build.as_secs_f64() * 1e3
    );
    println!(
        "  differentiate (J and H)       {:>9.2} ms",
        t_diff.as_secs_f64() * 1e3
    );
    println!(
        "  compile jacobian tape         {:>9.2} ms ({} instr)",
        t_compile_jac.as_secs_f64() * 1e3,
        jac_tape.len()
    );
    println!(
        "  differentiate + compile all   {:>9.2} ms",
        t_all.as_secs_f64() * 1e3
    );

    let x: Vec<f64> = (0..n).map(|i| 0.3 * ((i as f64) * 0.7).sin()).collect();
    let lambda: Vec<f64> = (0..m).map(|i| 1.0 + 0.1 * i as f64).collect();
    let mut x_lambda = x.clone();
    x_lambda.extend_from_slice(&lambda);
    let mut work = vec![0.0; c.work_len()];
    let mut out = vec![0.0; m];
    let mut jac = vec![0.0; c.jacobian_pattern().nnz()];
    let mut hess = vec![0.0; c.hessian_pattern().nnz()];
    let mut both = vec![0.0; m + jac.len()];

    let report = |name: &str, tape: &Tape, per: Duration, nodes: usize| {
        println!(
            "  {name:<22} {:>10.0} ns/eval  {:>7} instr  {:>5.2} ns/instr  {:>5.2} ns/function-node  work {} slots",
            ns(per),
            tape.len(),
            ns(per) / tape.len() as f64,
            ns(per) / nodes as f64,
            tape.work_len()
        );
    };
    let tapes = [
        c.value_tape(),
        c.jacobian_tape(),
        c.value_and_jacobian_tape(),
        c.hessian_tape(),
        c.all_tape(),
    ];
    let t = Instant::now();
    let native: Vec<usize> = tapes
        .iter()
        .filter(|t| t.prepare_native())
        .map(|t| t.len())
        .collect();
    println!(
        "machine code for {} of the 5 tapes ({} instructions; at most {NATIVE_MAX_INSTRUCTIONS} a tape): {:.0} ms",
        native.len(),
        native.iter().sum::<usize>(),
        t.elapsed().as_secs_f64() * 1e3,
    );
    println!("tapes (single thread):");
    let t_value = time_per_call(|| c.value(black_box(&x), &mut out, &mut work));
    report("value", c.value_tape(), t_value, function_nodes);
    let t_jac = time_per_call(|| c.jacobian(black_box(&x), &mut jac, &mut work));
    report("jacobian", c.jacobian_tape(), t_jac, function_nodes);
    let t_both = time_per_call(|| {
        c.value_and_jacobian_tape()
            .eval(black_box(&x), &mut both, &mut work)
    });
    report(
        "value+jacobian",
        c.value_and_jacobian_tape(),
        t_both,
        function_nodes,
    );
    let t_hess = time_per_call(|| c.hessian(black_box(&x_lambda), &mut hess, &mut work));
    report(
        "hessian of lagrangian",
        c.hessian_tape(),
        t_hess,
        function_nodes,
    );
    let mut all = vec![0.0; c.all_tape().n_outputs()];
    let t_every = time_per_call(|| c.all_tape().eval(black_box(&x_lambda), &mut all, &mut work));
    report(
        "all (f, J, H) in one",
        c.all_tape(),
        t_every,
        function_nodes,
    );
    println!("the same tapes interpreted (baseline):");
    let t_value_i = time_per_call(|| c.value_tape().interpret(black_box(&x), &mut out, &mut work));
    report("value", c.value_tape(), t_value_i, function_nodes);
    let t_jac_i = time_per_call(|| {
        c.jacobian_tape()
            .interpret(black_box(&x), &mut jac, &mut work)
    });
    report("jacobian", c.jacobian_tape(), t_jac_i, function_nodes);
    let t_hess_i = time_per_call(|| {
        c.hessian_tape()
            .interpret(black_box(&x_lambda), &mut hess, &mut work)
    });
    report(
        "hessian of lagrangian",
        c.hessian_tape(),
        t_hess_i,
        function_nodes,
    );
    println!(
        "  machine code / interpreter: value x{:.1}, jacobian x{:.1}, hessian x{:.1} faster",
        ns(t_value_i) / ns(t_value),
        ns(t_jac_i) / ns(t_jac),
        ns(t_hess_i) / ns(t_hess)
    );

    println!(
        "  one shared tape vs value+jacobian and hessian tapes: x{:.2}",
        (ns(t_both) + ns(t_hess)) / ns(t_every)
    );

    println!("baselines:");
    let inputs = f.graph_inputs(&x);
    let mut node_values = vec![0.0; f.graph().len()];
    let t_interp = time_per_call(|| {
        f.graph()
            .eval_all_into(black_box(&inputs), &mut node_values)
    });
    println!(
        "  interpret function graph   {:>10.0} ns/eval  {:>5.2} ns/node   tape speed-up x{:.1}",
        ns(t_interp),
        ns(t_interp) / function_nodes as f64,
        ns(t_interp) / ns(t_value)
    );
    let full = g.graph();
    let full_inputs = {
        let mut v = vec![0.0; full.n_inputs()];
        v[..inputs.len()].copy_from_slice(&inputs);
        v
    };
    let mut full_values = vec![0.0; full.len()];
    let t_interp_full =
        time_per_call(|| full.eval_all_into(black_box(&full_inputs), &mut full_values));
    println!(
        "  interpret whole graph (f, J, H nodes) {:>10.0} ns/eval; J+H tapes x{:.1} faster",
        ns(t_interp_full),
        ns(t_interp_full) / (ns(t_both) + ns(t_hess))
    );
    let t_rev = time_per_call(|| {
        black_box(numeric::jacobian_reverse(&f, black_box(&x)));
    });
    println!(
        "  numeric reverse-mode Jacobian (m sweeps) {:>10.0} ns/eval; jacobian tape x{:.1} faster",
        ns(t_rev),
        ns(t_rev) / ns(t_jac)
    );

    // Batch evaluation at 40 mesh points.
    let points = 40;
    let batch_inputs: Vec<f64> = (0..points)
        .flat_map(|k| x.iter().map(move |v| v + 0.01 * k as f64))
        .collect();
    let nnz = jac.len();
    let offsets: Vec<usize> = (0..points).map(|k| k * nnz).collect();
    let mut batch_out = vec![0.0; points * nnz];
    let jt = c.jacobian_tape();
    let t_seq = time_per_call(|| {
        for (k, xk) in batch_inputs.chunks(n).enumerate() {
            jt.eval(xk, &mut batch_out[offsets[k]..offsets[k] + nnz], &mut work);
        }
    });
    let mut lanes_work = vec![[0.0; 4]; jt.work_len()];
    let t_lanes = time_per_call(|| {
        for (g4, group) in batch_out.chunks_mut(4 * nnz).enumerate() {
            let xs: [&[f64]; 4] =
                std::array::from_fn(|l| &batch_inputs[(4 * g4 + l) * n..(4 * g4 + l + 1) * n]);
            let mut blocks = group.chunks_mut(nnz);
            let outs: [&mut [f64]; 4] = std::array::from_fn(|_| blocks.next().unwrap());
            jt.eval_lanes(xs, outs, &mut lanes_work);
        }
    });
    println!(
        "batch jacobian at {points} points, one thread: 4 interpreted lanes per instruction {:.1} us vs one point at a time x{:.2}",
        ns(t_lanes) / 1e3,
        ns(t_seq) / ns(t_lanes)
    );
    let t_par = time_per_call(|| {
        jt.eval_points(&batch_inputs, &mut batch_out, &offsets)
            .unwrap()
    });
    println!(
        "batch jacobian at {points} points: sequential {:.1} us, rayon ({} threads) {:.1} us, x{:.2}",
        ns(t_seq) / 1e3,
        rayon::current_num_threads(),
        ns(t_par) / 1e3,
        ns(t_seq) / ns(t_par)
    );

    // Scaling: a ~100,000-node function graph, build + value tape compile (the issue's
    // target is 1 s), then full differentiation and compilation.
    let big_links = 650;
    let t = Instant::now();
    let big = build(big_links);
    let t_big_build = t.elapsed();
    let t = Instant::now();
    let tape = Tape::compile(big.graph(), &big.input_nodes(), big.outputs()).unwrap();
    let t_big_compile = t.elapsed();
    println!(
        "large chain, {big_links} links: {} nodes; trace {:.0} ms, compile value tape {:.0} ms ({} instr), total {:.0} ms",
        big.graph().len(),
        t_big_build.as_secs_f64() * 1e3,
        t_big_compile.as_secs_f64() * 1e3,
        tape.len(),
        (t_big_build + t_big_compile).as_secs_f64() * 1e3
    );
}
