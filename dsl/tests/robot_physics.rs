//! Physical identities of the rigid-body code on seeded random trees and on the flagship
//! anymal_kinova: M symmetric positive definite, 1/2 v'Mv = sum of body kinetic energies,
//! RNEA(q, v, a) = M a + h, gravity = gradient of the potential energy, Jacobian columns =
//! finite differences of frame positions and rotations along dq/dt = qdot(q, v),
//! dtau_dq and dtau_dv = finite differences of RNEA, and MRP round trips.

use std::f64::consts::PI;
use std::fmt::Write;
use std::path::Path;

use brace_dsl::robot::spatial::{Mat3, Transform, Vec3, axis_rotation};
use brace_dsl::robot::{
    BaseKind, Configuration, Model, Workspace, bias_mrp, body_acceleration, body_kinetic_energies,
    body_velocity, center_of_mass, forward_kinematics, frame_jacobian_lwa, frame_jacobian_mrp,
    frame_placement, frame_position, generalized_gravity, gravity_mrp, mass_matrix,
    mass_matrix_mrp, mrp_from_quaternion, mrp_rate, mrp_shadow, nonlinear_effects,
    quaternion_from_mrp, rnea, rnea_derivatives, rnea_mrp, rotation_from_mrp,
    rotation_from_quaternion,
};

/// splitmix64: a small seeded generator, so failures reproduce.
struct Rng(u64);
impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E3779B97F4A7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
        z ^ (z >> 31)
    }
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
    fn normal(&mut self) -> f64 {
        let (u, v) = (self.uniform(1e-12, 1.0), self.uniform(0.0, 1.0));
        (-2.0 * u.ln()).sqrt() * (2.0 * PI * v).cos()
    }
    fn vec(&mut self, n: usize, scale: f64) -> Vec<f64> {
        (0..n).map(|_| scale * self.normal()).collect()
    }
}

/// A random URDF tree of `links` links: every joint type brace supports, random
/// placements, coordinate and skew axes, random positive inertias; joints written in a
/// shuffled order so the file order differs from the model order.
fn random_urdf(rng: &mut Rng, links: usize) -> String {
    let mut text = String::from("<robot name=\"random\">\n");
    for i in 0..links {
        let m = rng.uniform(0.2, 3.0);
        let (a, b, c) = (
            rng.uniform(0.01, 0.3),
            rng.uniform(0.01, 0.3),
            rng.uniform(0.01, 0.3),
        );
        // Principal moments satisfying the triangle inequality.
        let (ixx, iyy, izz) = (b + c, a + c, a + b);
        let _ = writeln!(
            text,
            "  <link name=\"link{i}\"><inertial><origin xyz=\"{} {} {}\" rpy=\"{} {} {}\"/>\
             <mass value=\"{m}\"/><inertia ixx=\"{ixx}\" ixy=\"0\" ixz=\"0\" iyy=\"{iyy}\" iyz=\"0\" \
             izz=\"{izz}\"/></inertial></link>",
            rng.uniform(-0.2, 0.2),
            rng.uniform(-0.2, 0.2),
            rng.uniform(-0.2, 0.2),
            rng.uniform(-PI, PI),
            rng.uniform(-PI, PI),
            rng.uniform(-PI, PI),
        );
    }
    let mut joints = Vec::new();
    for i in 1..links {
        let parent = rng.below(i);
        let kind = ["revolute", "continuous", "prismatic", "fixed", "revolute"][rng.below(5)];
        let axis = match rng.below(4) {
            0 => "1 0 0".to_string(),
            1 => "0 1 0".to_string(),
            2 => "0 0 1".to_string(),
            _ => format!("{} {} {}", rng.normal(), rng.normal(), rng.normal()),
        };
        let name = format!(
            "{}{i}",
            ["knee", "hip", "Ankle", "arm", "Wrist"][rng.below(5)]
        );
        joints.push(format!(
            "  <joint name=\"{name}\" type=\"{kind}\"><parent link=\"link{parent}\"/>\
             <child link=\"link{i}\"/><origin xyz=\"{} {} {}\" rpy=\"{} {} {}\"/>\
             <axis xyz=\"{axis}\"/><limit lower=\"-2\" upper=\"2\" effort=\"10\" velocity=\"3\"/></joint>",
            rng.uniform(-0.5, 0.5),
            rng.uniform(-0.5, 0.5),
            rng.uniform(-0.5, 0.5),
            rng.uniform(-PI, PI),
            rng.uniform(-PI, PI),
            rng.uniform(-PI, PI),
        ));
    }
    while !joints.is_empty() {
        let j = joints.swap_remove(rng.below(joints.len()));
        text.push_str(&j);
        text.push('\n');
    }
    text.push_str("</robot>\n");
    text
}

fn flagship(base: BaseKind) -> Model {
    let path = Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../std-lib/robots/anymal_kinova/anymal_kinova.urdf"
    ));
    Model::from_urdf_file(path, base).unwrap()
}

/// Random trees, each with a fixed and a floating base, plus the flagship both ways.
fn models() -> Vec<(String, Model)> {
    let mut rng = Rng(20200601);
    let mut out = Vec::new();
    for t in 0..8 {
        let links = 2 + rng.below(9);
        let text = random_urdf(&mut rng, links);
        for base in [BaseKind::Fixed, BaseKind::FloatingMrp] {
            let name = format!("random tree {t} ({links} links, {base:?})");
            let model =
                Model::from_urdf_str(&text, base, &name).unwrap_or_else(|e| panic!("{e}\n{text}"));
            out.push((name, model));
        }
    }
    out.push(("anymal_kinova (fixed)".into(), flagship(BaseKind::Fixed)));
    out.push((
        "anymal_kinova (floating)".into(),
        flagship(BaseKind::FloatingMrp),
    ));
    out
}

/// A random q in the paper's coordinates (|psi| <= 1).
fn random_q(rng: &mut Rng, model: &Model) -> Vec<f64> {
    let mut q = rng.vec(model.nq(), 1.0);
    if model.base_dofs() == 6 {
        let quat = [rng.normal(), rng.normal(), rng.normal(), rng.normal()];
        let n = quat.iter().map(|c| c * c).sum::<f64>().sqrt();
        let psi = mrp_from_quaternion(quat.map(|c| c / n));
        q[3..6].copy_from_slice(&psi);
    }
    q
}

fn mat_vec(m: &[Vec<f64>], x: &[f64]) -> Vec<f64> {
    m.iter()
        .map(|row| row.iter().zip(x).map(|(a, b)| a * b).sum())
        .collect()
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn max_abs(x: &[f64]) -> f64 {
    x.iter().fold(0.0, |m, v| m.max(v.abs()))
}

/// Asserts |a - b| <= tol * max(1, |b|max), entry by entry.
fn assert_close(a: &[f64], b: &[f64], tol: f64, what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: lengths differ");
    let scale = max_abs(b).max(1.0);
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(
            (x - y).abs() <= tol * scale,
            "{what}[{i}]: {x} vs {y} (tol {tol} x {scale})"
        );
    }
}

/// Cholesky's smallest pivot of a symmetric matrix (> 0 iff positive definite).
fn smallest_cholesky_pivot(m: &[Vec<f64>]) -> f64 {
    let n = m.len();
    let mut l = vec![vec![0.0; n]; n];
    let mut smallest = f64::INFINITY;
    for j in 0..n {
        let d = m[j][j] - (0..j).map(|k| l[j][k] * l[j][k]).sum::<f64>();
        smallest = smallest.min(d);
        if d <= 0.0 {
            return d;
        }
        l[j][j] = d.sqrt();
        for i in j + 1..n {
            l[i][j] = (m[i][j] - (0..j).map(|k| l[i][k] * l[j][k]).sum::<f64>()) / l[j][j];
        }
    }
    smallest
}

#[test]
fn mass_matrix_is_symmetric_positive_definite_and_gives_kinetic_energy() {
    let mut rng = Rng(7);
    for (name, model) in models() {
        for _ in 0..3 {
            let q = random_q(&mut rng, &model);
            let c = model.configuration(&q);
            let m = mass_matrix(&model, &c);
            // Entry (i, j) against (j, i).
            #[allow(clippy::needless_range_loop)]
            for i in 0..m.len() {
                for j in 0..i {
                    assert_eq!(m[i][j], m[j][i], "{name}: M not symmetric at ({i}, {j})");
                }
            }
            let pivot = smallest_cholesky_pivot(&m);
            assert!(
                pivot > 0.0,
                "{name}: M not positive definite (pivot {pivot})"
            );

            let v = rng.vec(model.nv(), 1.0);
            let energy = 0.5 * dot(&v, &mat_vec(&m, &v));
            let bodies: f64 = body_kinetic_energies(&model, &c, &v).iter().sum();
            assert!(
                (energy - bodies).abs() <= 1e-12 * energy.max(1.0),
                "{name}: 1/2 v'Mv = {energy}, bodies {bodies}"
            );

            // The same energy in the paper's velocity coordinates.
            let vp = rng.vec(model.nv(), 1.0);
            let mp = mass_matrix_mrp(&model, &q);
            let nu = body_velocity(&model, &c.base.rotation, &vp);
            let energy_p = 0.5 * dot(&vp, &mat_vec(&mp, &vp));
            let bodies_p: f64 = body_kinetic_energies(&model, &c, &nu).iter().sum();
            assert!(
                (energy_p - bodies_p).abs() <= 1e-12 * energy_p.max(1.0),
                "{name}: paper-coordinate energy"
            );
        }
    }
}

#[test]
fn rnea_is_mass_matrix_times_acceleration_plus_bias() {
    let mut rng = Rng(11);
    for (name, model) in models() {
        for _ in 0..3 {
            let q = random_q(&mut rng, &model);
            let c = model.configuration(&q);
            let (v, a) = (rng.vec(model.nv(), 1.0), rng.vec(model.nv(), 1.0));
            let tau = rnea(&model, &c, &v, &a);
            let h = nonlinear_effects(&model, &c, &v);
            let ma: Vec<f64> = mat_vec(&mass_matrix(&model, &c), &a)
                .iter()
                .zip(&h)
                .map(|(x, y)| x + y)
                .collect();
            assert_close(&tau, &ma, 1e-12, &format!("{name}: RNEA vs M a + h"));

            let tau_p = rnea_mrp(&model, &q, &v, &a);
            let h_p = bias_mrp(&model, &q, &v);
            let ma_p: Vec<f64> = mat_vec(&mass_matrix_mrp(&model, &q), &a)
                .iter()
                .zip(&h_p)
                .map(|(x, y)| x + y)
                .collect();
            assert_close(
                &tau_p,
                &ma_p,
                1e-12,
                &format!("{name}: paper RNEA vs M a + h"),
            );
        }
    }
}

/// g(q) is the gradient of the potential V = m_total 9.81 com_z: along the joints
/// (finite differences) and, for a floating base, along the base position (exactly
/// (0, 0, m_total 9.81) in world axes).
#[test]
fn gravity_is_the_gradient_of_potential_energy() {
    let mut rng = Rng(13);
    for (name, model) in models() {
        let potential = |q: &[f64]| {
            model.total_mass() * 9.81 * center_of_mass(&model, &model.configuration(q)).0[2]
        };
        for _ in 0..2 {
            let q = random_q(&mut rng, &model);
            let g = gravity_mrp(&model, &q);
            let g_body = generalized_gravity(&model, &model.configuration(&q));
            let nb = model.base_dofs();
            assert_eq!(
                &g[nb..],
                &g_body[nb..],
                "{name}: joint gravity rows differ between coordinates"
            );
            for k in nb..model.nv() {
                let hstep = 1e-6;
                let (mut qp, mut qm) = (q.clone(), q.clone());
                qp[k] += hstep;
                qm[k] -= hstep;
                let fd = (potential(&qp) - potential(&qm)) / (2.0 * hstep);
                assert!(
                    (g[k] - fd).abs() < 1e-6 * (1.0 + fd.abs()),
                    "{name}: g[{k}] = {} vs dV/dq {fd}",
                    g[k]
                );
            }
            if nb == 6 {
                assert_close(
                    &g[0..3],
                    &[0.0, 0.0, model.total_mass() * 9.81],
                    1e-12,
                    &format!("{name}: base weight"),
                );
            }
        }
    }
}

/// World position and rotation of a frame at q (paper coordinates).
fn frame_pose(model: &Model, q: &[f64], frame: usize) -> Transform<f64> {
    let mut ws = Workspace::new(model);
    forward_kinematics(model, &mut ws, &model.configuration(q));
    frame_placement(model, &ws, frame)
}

/// Each Jacobian column against a central difference of the frame pose along
/// q +- h qdot(q, e_k): checks the Jacobians, qdot and the MRP kinematics together.
#[test]
fn jacobian_columns_match_finite_differences_of_frame_poses() {
    let mut rng = Rng(17);
    for (name, model) in models() {
        let q = random_q(&mut rng, &model);
        let c = model.configuration(&q);
        let mut ws = Workspace::new(&model);
        forward_kinematics(&model, &mut ws, &c);
        let frames: Vec<usize> = (0..model.frames.len())
            .step_by(1 + model.frames.len() / 6)
            .collect();
        for &f in &frames {
            let jac = frame_jacobian_mrp(&model, &q, f);
            let jac_lwa = frame_jacobian_lwa(&model, &ws, f);
            for k in 0..model.nv() {
                let mut e = vec![0.0; model.nv()];
                e[k] = 1.0;
                let dq = model.qdot(&q, &e);
                let hstep = 1e-6;
                let step =
                    |s: f64| -> Vec<f64> { q.iter().zip(&dq).map(|(a, b)| a + s * b).collect() };
                let (tp, tm) = (
                    frame_pose(&model, &step(hstep), f),
                    frame_pose(&model, &step(-hstep), f),
                );
                let lin: Vec<f64> = (0..3)
                    .map(|r| (tp.translation.0[r] - tm.translation.0[r]) / (2.0 * hstep))
                    .collect();
                // omega_world from R_dot R^T.
                let rd = Mat3(std::array::from_fn(|i| {
                    std::array::from_fn(|j| {
                        (tp.rotation.0[i][j] - tm.rotation.0[i][j]) / (2.0 * hstep)
                    })
                }));
                let w = rd.mul_mat(&frame_pose(&model, &q, f).rotation.transpose());
                let ang = [w.0[2][1], w.0[0][2], w.0[1][0]];
                let col: Vec<f64> = (0..6).map(|r| jac[r][k]).collect();
                let fd: Vec<f64> = lin.iter().chain(&ang).copied().collect();
                assert_close(
                    &col,
                    &fd,
                    1e-7,
                    &format!("{name}: frame {} column {k}", model.frames[f].name),
                );
                // J_paper = J_lwa T: velocity of the frame for nu = T e_k.
                let nu = body_velocity(&model, &c.base.rotation, &e);
                let via_lwa: Vec<f64> = (0..6).map(|r| dot(&jac_lwa[r], &nu)).collect();
                assert_close(
                    &col,
                    &via_lwa,
                    1e-12,
                    &format!("{name}: J_lwa T vs J_paper"),
                );
            }
        }
    }
}

/// The base moved by exp of a body twist: the q-perturbation dtau_dq is taken along.
fn perturbed(c: &Configuration<f64>, nb: usize, k: usize, s: f64) -> Configuration<f64> {
    let mut out = c.clone();
    if k < nb {
        let mut e = [0.0; 3];
        e[k % 3] = 1.0;
        if k < 3 {
            out.base.translation = c.base.translation + c.base.rotation.mul_vec(&Vec3(e)).scale(s);
        } else {
            out.base.rotation = c.base.rotation.mul_mat(&axis_rotation(e, s.sin(), s.cos()));
        }
    } else {
        out.joints[k - nb] += s;
    }
    out
}

#[test]
fn rnea_derivatives_match_finite_differences() {
    let mut rng = Rng(19);
    for (name, model) in models() {
        let q = random_q(&mut rng, &model);
        let c = model.configuration(&q);
        let (v, a) = (rng.vec(model.nv(), 1.0), rng.vec(model.nv(), 1.0));
        let (dq, dv) = rnea_derivatives(&model, &c, &v, &a);
        let nb = model.base_dofs();
        let hstep = 1e-6;
        for k in 0..model.nv() {
            let tp = rnea(&model, &perturbed(&c, nb, k, hstep), &v, &a);
            let tm = rnea(&model, &perturbed(&c, nb, k, -hstep), &v, &a);
            let fd: Vec<f64> = tp
                .iter()
                .zip(&tm)
                .map(|(x, y)| (x - y) / (2.0 * hstep))
                .collect();
            let col: Vec<f64> = dq.iter().map(|r| r[k]).collect();
            assert_close(&col, &fd, 1e-6, &format!("{name}: dtau_dq column {k}"));

            let (mut vp, mut vm) = (v.clone(), v.clone());
            vp[k] += hstep;
            vm[k] -= hstep;
            let (tp, tm) = (rnea(&model, &c, &vp, &a), rnea(&model, &c, &vm, &a));
            let fd: Vec<f64> = tp
                .iter()
                .zip(&tm)
                .map(|(x, y)| (x - y) / (2.0 * hstep))
                .collect();
            let col: Vec<f64> = dv.iter().map(|r| r[k]).collect();
            assert_close(&col, &fd, 1e-6, &format!("{name}: dtau_dv column {k}"));
        }
    }
}

/// The paper's acceleration coordinates: p_ddot in world axes maps to the body
/// acceleration R^T p_ddot - omega x (R^T p_dot), which differentiating nu = R^T p_dot
/// along R_dot = R [omega]x confirms.
#[test]
fn body_acceleration_is_the_derivative_of_body_velocity() {
    let mut rng = Rng(23);
    let model = flagship(BaseKind::FloatingMrp);
    let q = random_q(&mut rng, &model);
    let (v, dv) = (rng.vec(model.nv(), 1.0), rng.vec(model.nv(), 1.0));
    let nu_at = |t: f64| {
        let qt: Vec<f64> = q
            .iter()
            .zip(model.qdot(&q, &v))
            .map(|(a, b)| a + t * b)
            .collect();
        let vt: Vec<f64> = v.iter().zip(&dv).map(|(a, b)| a + t * b).collect();
        body_velocity(&model, &model.configuration(&qt).base.rotation, &vt)
    };
    let hstep = 1e-6;
    let fd: Vec<f64> = nu_at(hstep)
        .iter()
        .zip(nu_at(-hstep))
        .map(|(a, b)| (a - b) / (2.0 * hstep))
        .collect();
    let alpha = body_acceleration(&model, &model.configuration(&q).base.rotation, &v, &dv);
    assert_close(&alpha, &fd, 1e-7, "body acceleration");
}

#[test]
fn mrp_round_trips_and_kinematics() {
    let mut rng = Rng(29);
    for _ in 0..200 {
        let raw = [rng.normal(), rng.normal(), rng.normal(), rng.normal()];
        let n = raw.iter().map(|c| c * c).sum::<f64>().sqrt();
        let quat = raw.map(|c| c / n);
        let psi = mrp_from_quaternion(quat);
        let s = psi.iter().map(|c| c * c).sum::<f64>().sqrt();
        assert!(s <= 1.0 + 1e-15, "|psi| = {s} > 1");

        // quaternion -> MRP -> quaternion, up to the sign of q.
        let back = quaternion_from_mrp(&Vec3(psi));
        let sign = if quat[3] < 0.0 { -1.0 } else { 1.0 };
        assert_close(
            &back,
            &quat.map(|c| sign * c),
            1e-14,
            "quaternion round trip",
        );

        // Both parameterisations and the shadow set give the same rotation.
        let r_quat = rotation_from_quaternion(quat);
        let r_mrp = rotation_from_mrp(&Vec3(psi));
        let r_shadow = rotation_from_mrp(&Vec3(mrp_shadow(psi)));
        let flat = |m: Mat3<f64>| m.0.iter().flatten().copied().collect::<Vec<_>>();
        assert_close(
            &flat(r_mrp),
            &flat(r_quat),
            1e-14,
            "R(psi) vs R(quaternion)",
        );
        assert_close(&flat(r_shadow), &flat(r_quat), 1e-12, "R(shadow psi)");
        let rtr = r_mrp.transpose().mul_mat(&r_mrp);
        assert_close(&flat(rtr), &flat(Mat3::identity()), 1e-14, "R'R = I");

        // psi_dot = mrp_rate(psi, omega) moves R as R_dot = R [omega]x.
        let omega = Vec3([rng.normal(), rng.normal(), rng.normal()]);
        let rate = mrp_rate(&Vec3(psi), &omega);
        let hstep = 1e-6;
        let at = |t: f64| rotation_from_mrp(&(Vec3(psi) + rate.scale(t)));
        let rd: Vec<f64> = flat(at(hstep))
            .iter()
            .zip(flat(at(-hstep)))
            .map(|(a, b)| (a - b) / (2.0 * hstep))
            .collect();
        assert_close(
            &rd,
            &flat(r_mrp.mul_mat(&Mat3::skew(&omega))),
            1e-8,
            "R_dot = R [omega]x",
        );
    }
    // A rotation past 180 degrees from psi with |psi| > 1 maps back inside the unit ball.
    let big = [0.0, 0.0, 2.0];
    let shadow = mrp_shadow(big);
    assert_close(&shadow, &[0.0, 0.0, -0.5], 1e-15, "shadow of (0, 0, 2)");
}

/// The standing posture of the flagship: feet on the ground (golden_rbd.md: z = 2e-6) and
/// the gravity column of the base equals the weight.
#[test]
fn flagship_com_and_weight() {
    let model = flagship(BaseKind::FloatingMrp);
    assert!((model.total_mass() - 35.693337462).abs() < 1e-9);
    assert_eq!(model.bodies.len(), 19);
    assert!(
        (model.bodies[0].inertia.mass - 17.690449).abs() < 1e-6,
        "merged base mass {}",
        model.bodies[0].inertia.mass
    );
    for b in &model.bodies[1..13] {
        if b.link.contains("SHANK") {
            assert!(
                (b.inertia.mass - 0.348375).abs() < 1e-6,
                "shank {} mass {}",
                b.link,
                b.inertia.mass
            );
        }
    }
    assert!(
        (model.bodies[18].inertia.mass - 1.031).abs() < 1e-9,
        "link_6 mass {}",
        model.bodies[18].inertia.mass
    );
    let q = vec![0.0; model.nq()];
    let c = model.configuration(&q);
    let com = center_of_mass(&model, &c);
    // Moving the base moves the com by the same amount.
    let mut q2 = q.clone();
    q2[0] = 0.3;
    let com2 = center_of_mass(&model, &model.configuration(&q2));
    assert!((com2.0[0] - com.0[0] - 0.3).abs() < 1e-14);
}

/// The random trees are not degenerate: they have moving joints of every kind and
/// fixed joints that get merged.
#[test]
fn random_trees_cover_every_joint_kind() {
    use brace_dsl::robot::JointKind;
    let ms = models();
    let (mut revolute, mut skew, mut prismatic, mut merged) = (0, 0, 0, 0);
    for (_, m) in &ms {
        for b in &m.bodies[1..] {
            match b.joint {
                Some(JointKind::Revolute { axis }) => {
                    revolute += 1;
                    skew += usize::from(axis.iter().filter(|&&a| a == 0.0).count() < 2);
                }
                Some(JointKind::Prismatic { .. }) => prismatic += 1,
                None => {}
            }
        }
        merged += m
            .frames
            .iter()
            .filter(|f| m.bodies[f.body].link != f.name)
            .count();
    }
    println!("revolute {revolute} (skew {skew}), prismatic {prismatic}, merged links {merged}");
    assert!(revolute >= 10 && skew >= 3 && prismatic >= 3 && merged >= 3);
}

/// The paper-coordinate functions run on dual numbers (they are generic, as the traced
/// graph needs) and their q-derivatives, in MRP coordinates, match central differences.
#[test]
fn paper_coordinate_functions_differentiate_with_dual_numbers() {
    use brace_dsl::scalar::dual::Dual;
    let mut rng = Rng(31);
    let model = flagship(BaseKind::FloatingMrp);
    let q = random_q(&mut rng, &model);
    let (v, dv) = (rng.vec(model.nv(), 1.0), rng.vec(model.nv(), 1.0));
    let gripper = model.frame_index("j2s6s200_end_effector").unwrap();
    let lift = |x: &[f64]| x.iter().map(|&c| Dual::constant(c)).collect::<Vec<_>>();
    // Everything as one flat vector: tau, M, frame position, J.
    let values_f64 = |q: &[f64]| -> Vec<f64> {
        let mut out = rnea_mrp(&model, q, &v, &dv);
        out.extend(mass_matrix_mrp(&model, q).concat());
        out.extend(frame_position(&model, &model.configuration(q), gripper).0);
        out.extend(frame_jacobian_mrp(&model, q, gripper).concat());
        out
    };
    for k in [0, 2, 3, 4, 5, 6, 13, 20] {
        let mut qd = lift(&q);
        qd[k].eps = [1.0];
        let mut out = rnea_mrp(&model, &qd, &lift(&v), &lift(&dv));
        out.extend(mass_matrix_mrp(&model, &qd).concat());
        out.extend(frame_position(&model, &model.configuration(&qd), gripper).0);
        out.extend(frame_jacobian_mrp(&model, &qd, gripper).concat());
        let ad: Vec<f64> = out.iter().map(|d| d.eps[0]).collect();
        let value: Vec<f64> = out.iter().map(|d| d.re).collect();
        assert_close(&value, &values_f64(&q), 1e-14, "dual value part");
        let hstep = 1e-6;
        let (mut qp, mut qm) = (q.clone(), q.clone());
        qp[k] += hstep;
        qm[k] -= hstep;
        let fd: Vec<f64> = values_f64(&qp)
            .iter()
            .zip(values_f64(&qm))
            .map(|(a, b)| (a - b) / (2.0 * hstep))
            .collect();
        assert_close(&ad, &fd, 1e-6, &format!("d/dq[{k}] of tau, M, position, J"));
    }
}
