//! The KKT linear algebra on the flagship's real matrices (`tests/data/kkt/`): inertia before
//! and after correction against the reference table of `kkt/README.md`, and the residual
//! of the full primal-dual system after iterative refinement, computed here independently
//! of the solver's own residual.

mod kkt_common;

use brace_solvers::ipm::faer_ldl::{FactorVariant, FaerLdl};
use brace_solvers::ipm::inertia::{InertiaCorrector, InertiaSettings};
use brace_solvers::ipm::kkt::{KktStructure, KktSystem};
use brace_solvers::ipm::linear_solver::{Inertia, SymmetricLinearSolver, SymmetricPattern};
use brace_solvers::ipm::primal_dual::PrimalDual;
use kkt_common::{KktCase, load};

/// From kkt/README.md: inertia at delta_w = 0 and the smallest delta_w of the sequence
/// 0, 1e-4, 8e-4, ... (x8) giving (n, m).
const REFERENCE: [(&str, (usize, usize), f64); 4] = [
    ("flat_M11_G1_guess", (824, 786), 0.4096),
    ("flat_M11_G3_warm", (1198, 1482), 0.0),
    ("flat_M41_G1_guess", (3166, 3064), 3.2768),
    ("flat_M41_G3_warm", (4648, 5862), 0.0),
];

fn system(case: &KktCase, sigma_of: impl Fn(usize) -> f64) -> KktSystem<FaerLdl> {
    system_with(case, sigma_of, FactorVariant::Auto)
}

fn system_with(
    case: &KktCase,
    sigma_of: impl Fn(usize) -> f64,
    variant: FactorVariant,
) -> KktSystem<FaerLdl> {
    let st = case.structure();
    let nw = st.n + st.slack_rows.len();
    let sigma: Vec<f64> = (0..nw).map(sigma_of).collect();
    let (z_l, z_u) = case.multipliers_for_sigma(&st, &sigma);
    let mut kkt =
        KktSystem::new(st.clone(), FaerLdl::with_variant(variant)).expect("symbolic analysis");
    let ones_l = vec![1.0; st.lower.len()];
    let ones_u = vec![1.0; st.upper.len()];
    kkt.set_point(&case.h, &case.j, &ones_l, &ones_u, &z_l, &z_u);
    kkt
}

fn correct(case: &KktCase, inertia: Inertia) -> bool {
    inertia
        == Inertia {
            positive: case.n,
            negative: case.m,
            zero: 0,
        }
}

#[test]
fn inertia_matches_the_reference_and_correction_restores_n_m() {
    for (name, (pos, neg), dw_ref) in REFERENCE {
        let case = load(name);
        let mut kkt = system(&case, |_| 1.0);
        let at_zero = kkt.factor(0.0, 0.0).expect("factorisation at delta_w = 0");
        assert_eq!(
            (at_zero.positive, at_zero.negative, at_zero.zero),
            (pos, neg, 0),
            "{name}"
        );
        if dw_ref > 0.0 {
            // The reference sequence brackets the smallest correcting shift.
            assert!(
                correct(&case, kkt.factor(dw_ref, 0.0).unwrap()),
                "{name}: dw = {dw_ref}"
            );
            assert!(
                !correct(&case, kkt.factor(dw_ref / 8.0, 0.0).unwrap()),
                "{name}: dw = {}",
                dw_ref / 8.0
            );
        }
        let mut corrector = InertiaCorrector::new(InertiaSettings::default());
        let reg = corrector
            .factor(&mut kkt, 0.1, false, 0.0)
            .expect("inertia correction");
        assert!(
            reg.delta_w >= dw_ref / 8.0 && reg.delta_w <= 100.0 * dw_ref.max(1e-4),
            "{name}: {reg:?}"
        );
        eprintln!(
            "{name}: delta_w = {:.3e} after {} factorisations",
            reg.delta_w, reg.factorizations
        );
        // Same answer a second time, now starting from the remembered shift.
        let again = corrector.factor(&mut kkt, 0.1, false, 0.0).unwrap();
        assert!(again.delta_w > 0.0 || dw_ref == 0.0);
        assert!(
            correct(&case, kkt.factor(again.delta_w, again.delta_c).unwrap()),
            "{name}"
        );
    }
}

/// Both of faer's kernels give the same pivot signs (the inertia is read from each
/// layout separately).
#[test]
fn simplicial_and_supernodal_kernels_agree_on_inertia() {
    for (name, (pos, neg), dw_ref) in REFERENCE {
        let case = load(name);
        for variant in [FactorVariant::Simplicial, FactorVariant::Supernodal] {
            let mut kkt = system_with(&case, |_| 1.0, variant);
            assert_eq!(
                kkt.linear_solver().is_supernodal(),
                Some(variant == FactorVariant::Supernodal)
            );
            let at_zero = kkt.factor(0.0, 0.0).unwrap();
            assert_eq!(
                (at_zero.positive, at_zero.negative),
                (pos, neg),
                "{name} {variant:?}"
            );
            if dw_ref > 0.0 {
                assert!(
                    correct(&case, kkt.factor(dw_ref, 0.0).unwrap()),
                    "{name} {variant:?}"
                );
            }
        }
    }
}

/// A deterministic pseudo-random vector in [-1, 1].
fn pseudo_random(len: usize, seed: u64) -> Vec<f64> {
    let mut state = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    (0..len)
        .map(|_| {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        })
        .collect()
}

fn random_pd(st: &KktStructure, seed: u64) -> PrimalDual {
    let mut v = st.zeros();
    v.x = pseudo_random(st.n, seed);
    v.s = pseudo_random(st.slack_rows.len(), seed + 1);
    v.lambda = pseudo_random(st.m, seed + 2);
    v.z_l = pseudo_random(st.lower.len(), seed + 3);
    v.z_u = pseudo_random(st.upper.len(), seed + 4);
    v
}

/// The full primal-dual matrix times `v`, written out from the raw H and J (independent of
/// `KktSystem`): unit slacks to the bounds, multipliers `z_l`, `z_u`.
#[allow(clippy::too_many_arguments)]
fn full_product(
    case: &KktCase,
    st: &KktStructure,
    z_l: &[f64],
    z_u: &[f64],
    dw: f64,
    dc: f64,
    v: &PrimalDual,
) -> PrimalDual {
    let n = st.n;
    let mut out = st.zeros();
    let mut w_out = vec![0.0; n + st.slack_rows.len()];
    let w_in: Vec<f64> = v.x.iter().chain(&v.s).copied().collect();
    for i in 0..w_in.len() {
        w_out[i] = dw * w_in[i];
    }
    for (k, &(r, c)) in case.hessian.iter().enumerate() {
        w_out[r] += case.h[k] * v.x[c];
        if r != c {
            w_out[c] += case.h[k] * v.x[r];
        }
    }
    for r in 0..st.m {
        out.lambda[r] = -dc * v.lambda[r];
    }
    for (k, &(r, c)) in case.jacobian.iter().enumerate() {
        w_out[c] += case.j[k] * v.lambda[r];
        out.lambda[r] += case.j[k] * v.x[c];
    }
    for (k, &r) in st.slack_rows.iter().enumerate() {
        w_out[n + k] -= v.lambda[r];
        out.lambda[r] -= v.s[k];
    }
    for (k, &i) in st.lower.iter().enumerate() {
        w_out[i] -= v.z_l[k];
        out.z_l[k] = z_l[k] * w_in[i] + v.z_l[k];
    }
    for (k, &i) in st.upper.iter().enumerate() {
        w_out[i] += v.z_u[k];
        out.z_u[k] = -z_u[k] * w_in[i] + v.z_u[k];
    }
    out.x.copy_from_slice(&w_out[..n]);
    out.s.copy_from_slice(&w_out[n..]);
    out
}

fn check_residual(name: &str, sigma_of: impl Fn(usize) -> f64 + Copy, label: &str) {
    let case = load(name);
    let st = case.structure();
    let mut kkt = system(&case, sigma_of);
    let mut corrector = InertiaCorrector::new(InertiaSettings::default());
    let mut reg = corrector
        .factor(&mut kkt, 1e-2, false, 0.0)
        .expect("inertia correction");
    let rhs = random_pd(&st, 7);
    let mut sol = st.zeros();
    let mut report = kkt.solve(&rhs, &mut sol).unwrap();
    if report.residual_ratio > 1e-5 {
        // What the solver does: a solve refinement cannot make accurate counts as singular.
        reg = corrector.factor(&mut kkt, 1e-2, true, reg.delta_w).unwrap();
        report = kkt.solve(&rhs, &mut sol).unwrap();
    }
    let nw = st.n + st.slack_rows.len();
    let sigma: Vec<f64> = (0..nw).map(sigma_of).collect();
    let (z_l, z_u) = case.multipliers_for_sigma(&st, &sigma);
    let product = full_product(&case, &st, &z_l, &z_u, reg.delta_w, reg.delta_c, &sol);
    let mut residual = st.zeros();
    residual.set_difference(&rhs, &product);
    let relative = residual.norm_inf() / (rhs.norm_inf() + sol.norm_inf());
    eprintln!(
        "{name} ({label}): dw = {:.2e}, dc = {:.2e}, {} refinement steps, relative residual {relative:.2e}",
        reg.delta_w, reg.delta_c, report.refinement_steps
    );
    assert!(
        relative < 1e-10,
        "{name} ({label}): relative residual {relative:.3e}"
    );
}

#[test]
fn refined_solves_have_tiny_full_system_residuals() {
    for name in kkt_common::CASES {
        check_residual(name, |_| 1.0, "Sigma = 1");
    }
}

/// Near convergence Sigma spans many orders of magnitude (active bounds: large, inactive:
/// tiny), where static pivoting is most at risk.
#[test]
fn refined_solves_stay_accurate_with_widely_spread_sigma() {
    for name in kkt_common::CASES {
        check_residual(
            name,
            |i| {
                let r = pseudo_random(1, i as u64 + 99)[0];
                10f64.powf(8.0 * r)
            },
            "Sigma in [1e-8, 1e8]",
        );
    }
}

/// `auto` picks the supernodal kernel for the flagship's KKT matrices (dense 24-column
/// blocks, 30-odd flops per factor entry) and the simplicial one for a tridiagonal matrix
/// (about 3), on either side of `AUTO_SUPERNODAL_FLOPS_PER_ENTRY`.
#[test]
fn auto_kernel_follows_the_flop_density() {
    for (name, _, _) in REFERENCE {
        let kkt = system_with(&load(name), |_| 1.0, FactorVariant::Auto);
        assert_eq!(kkt.linear_solver().is_supernodal(), Some(true), "{name}");
    }
    let order = 2000;
    let entries: Vec<(usize, usize)> = (0..order)
        .flat_map(|j| std::iter::once((j, j)).chain((j + 1 < order).then_some((j + 1, j))))
        .collect();
    let (pattern, _) = SymmetricPattern::from_entries(order, &entries);
    let mut ldl = FaerLdl::with_variant(FactorVariant::Auto);
    ldl.analyse(&pattern).unwrap();
    assert_eq!(ldl.is_supernodal(), Some(false));
}
