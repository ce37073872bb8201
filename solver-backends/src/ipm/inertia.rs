//! Inertia correction (Waechter & Biegler 2006, section 3.1, Algorithm IC).
//!
//! The step is a descent direction for the barrier problem only if the KKT matrix has
//! inertia (n, m, 0). Otherwise the Hessian block is shifted by `delta_w I`, growing from
//! the last successful shift; a singular matrix (rank-deficient Jacobian) gets a small
//! `delta_c = dc_bar mu^kappa_c` on the constraint block.
//!
//! Algorithm IC tries the unshifted matrix first in every iteration. Where the Hessian
//! block is singular at every iterate (the robot problems: variables that enter linearly),
//! that trial and the constraint-shift retry after it always fail, two wasted
//! factorisations per iteration. So after `keep_shift_after` iterations in a row whose
//! unshifted matrix was singular (structural degeneracy, as Ipopt's `degen_iters_max`
//! test), the corrector starts from the shift (the same first shift Algorithm IC tries
//! after the failed zero trial, `kappa_w^- delta_w_last`, with the last constraint shift)
//! and tries the unshifted matrix again only after `probe_zero_after` iterations in a row
//! whose first shifted trial succeeded (the shift may no longer be needed). A matrix that
//! factorises unshifted with the wrong inertia (negative curvature, which comes and goes)
//! does not count: keeping a shift there changed the iterates of small problems.
//!
//! Two more factorisations are skipped where the outcome is known (on the robot problems
//! and the hard set neither changes an accepted shift, so the iterates are the same):
//! - a probe that finds the unshifted matrix singular again doubles the wait before the
//!   next probe (5, 10, 20, ... iterations correct at once), as the singularity is
//!   structural; a probe that is accepted, or that finds wrong inertia, resets it;
//! - once the constraint shift alone (`delta_w = 0`, `delta_c > 0`) has left the matrix
//!   singular, the singularity lies in the Hessian block (faer's LDL^T does not pivot, so a
//!   zero diagonal there is a zero pivot even where the matrix is regular), and later
//!   singular unshifted trials go straight to the shift (with the constraint shift), as
//!   Ipopt does once it has found the Hessian block degenerate and the Jacobian not.
//!   An unshifted trial that factorises (accepted or with wrong inertia) forgets this.
//!   A pivot-shifted trial (below) that factorises with the wrong inertia shows the same:
//!   its shift reached every zero pivot, and the constraint shift alone is not tried.
//!
//! A zero pivot need not mean a singular matrix: a variable with no curvature eliminated
//! before its constraint rows gives one in a regular KKT matrix (static pivoting cannot
//! take the 2x2 pivot a pivoting LDL^T would). So a singular unshifted trial is first
//! repeated with `pivot_shift` on the primal diagonal of the factor only, which the
//! refined solves remove; accepted when the inertia is right and the solve refines to
//! its target, it gives the exact Newton step where the constraint shift would have
//! missed every row by `delta_c * dlambda` (the crawl of a complementarity pair, 245
//! iterations against 25). Structural zeros repeat, so the next unshifted trial starts
//! with it; a trial with the wrong inertia, or a solve that does not refine (a truly
//! singular matrix), stops these trials until an unshifted matrix factorises without it.
//! A solve that floating point cannot refine to its target (a regular but
//! ill-conditioned matrix) is first confirmed by a second factorisation with a smaller
//! shift ([`InertiaCorrector::settle_pivot_shift`]): a regular matrix gives the same step.

use super::kkt::{KktSystem, SolveReport};
use super::linear_solver::{LinearSolverError, SymmetricLinearSolver};
use super::primal_dual::PrimalDual;

/// The pivot shift's retry, relative to the first ([`InertiaCorrector::settle_pivot_shift`]).
const PIVOT_SHIFT_RETRY: f64 = 0.1;
/// How far the retry may move the step, relative to its size, for the two to agree.
const PIVOT_SHIFT_AGREEMENT: f64 = 1e-2;

/// Ipopt's constants for the shifts.
#[derive(Debug, Clone, Copy)]
pub struct InertiaSettings {
    pub delta_w_min: f64,
    pub delta_w_max: f64,
    /// First trial shift when the previous iteration needed none (delta_w^0).
    pub delta_w_first: f64,
    /// Growth factor when the previous iteration needed no shift / needed one.
    pub kappa_w_plus_first: f64,
    pub kappa_w_plus: f64,
    /// Decrease of the last shift to start from (kappa_w^-).
    pub kappa_w_minus: f64,
    pub delta_c_bar: f64,
    pub kappa_c: f64,
    /// Iterations in a row whose unshifted matrix was singular before the next starts
    /// from the shift (2).
    pub keep_shift_after: usize,
    /// Iterations in a row started from the kept shift and correct at once before the
    /// unshifted matrix is tried again (5).
    pub probe_zero_after: usize,
    /// The factor-only primal shift tried when the unshifted matrix is singular
    /// ([`KktSystem::factor_with_pivot_shift`]; 0 disables the trial). 1e-9: at 1e-12
    /// the robot problems accept it at other iterations and end elsewhere (base_shift
    /// N = 80 at a worse local optimum), and refinement needs more steps.
    pub pivot_shift: f64,
}

impl Default for InertiaSettings {
    fn default() -> Self {
        Self {
            delta_w_min: 1e-20,
            delta_w_max: 1e40,
            delta_w_first: 1e-4,
            kappa_w_plus_first: 100.0,
            kappa_w_plus: 8.0,
            kappa_w_minus: 1.0 / 3.0,
            delta_c_bar: 1e-8,
            kappa_c: 0.25,
            keep_shift_after: 2,
            probe_zero_after: 5,
            pivot_shift: 1e-9,
        }
    }
}

/// The shifts that gave a factorisation with the right inertia.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Regularization {
    pub delta_w: f64,
    pub delta_c: f64,
    /// The factor-only primal shift of the accepted factorisation (0 or the setting's).
    pub pivot_shift: f64,
    pub factorizations: usize,
}

impl Regularization {
    /// Whether a solve with this factorisation is accurate enough to use: its residual
    /// ratio at most `singular`, and for a factor that carries the pivot shift, the
    /// residual at most `refined` times the right-hand side. Where the unshifted matrix
    /// is truly singular (zero curvature on the null space of J, or dependent rows of
    /// J) the shifted factor is regular with the right inertia, and its solution grows
    /// as 1 / pivot_shift along the null space while the residual stays: the ratio to
    /// the (large) solution would pass.
    pub fn solve_is_accurate(&self, report: &SolveReport, singular: f64, refined: f64) -> bool {
        report.residual_ratio <= singular
            && (self.pivot_shift == 0.0 || report.residual_to_rhs <= refined)
    }
}

/// No shift below `delta_w_max` gave the right inertia.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InertiaFailure {
    pub factorizations: usize,
}

/// Remembers the last shifts between iterations, and whether to start from them.
#[derive(Debug, Clone)]
pub struct InertiaCorrector {
    pub settings: InertiaSettings,
    last_delta_w: f64,
    last_delta_c: f64,
    /// Iterations in a row whose unshifted matrix was singular.
    singular_in_a_row: usize,
    /// Start from the kept shift instead of the unshifted matrix.
    keep: bool,
    /// Iterations in a row started from the kept shift and correct at the first trial.
    kept_at_once: usize,
    /// Such iterations before the next probe of the unshifted matrix: `probe_zero_after`,
    /// doubled after every probe that found the matrix singular again.
    probe_after: usize,
    /// The current iteration probes the unshifted matrix.
    probing: bool,
    /// The constraint shift alone left the unshifted matrix singular.
    delta_c_alone_fails: bool,
    /// The last unshifted matrix accepted needed the pivot shift: the next unshifted
    /// trial starts with it (the zero pivots are structural: a variable that enters
    /// only linearly), which saves the singular trial without it.
    pivot_shift_needed: bool,
    /// The pivot shift left the unshifted matrix with the wrong inertia (negative
    /// curvature, not only zero pivots): later singular unshifted trials skip it, until
    /// an unshifted matrix factorises without it.
    pivot_shift_fails: bool,
    /// A pivot-shifted solve that did not refine to its target was confirmed by the
    /// retry ([`Self::settle_pivot_shift`]): later ones whose refinement converges are
    /// taken without it, until a retry disagrees or the pivot shift is rejected.
    pivot_shift_settled: bool,
}

impl InertiaCorrector {
    pub fn new(settings: InertiaSettings) -> Self {
        Self {
            settings,
            last_delta_w: 0.0,
            last_delta_c: 0.0,
            singular_in_a_row: 0,
            keep: false,
            kept_at_once: 0,
            probe_after: settings.probe_zero_after,
            probing: false,
            delta_c_alone_fails: false,
            pivot_shift_needed: false,
            pivot_shift_fails: false,
            pivot_shift_settled: false,
        }
    }

    /// Whether the next iteration starts from the kept shift.
    pub fn keeps_shift(&self) -> bool {
        self.keep
    }

    /// Updates the memory after the first successful factorisation of an iteration.
    /// `zero_singular`: the unshifted trials (if any) all found the matrix singular.
    fn remember(&mut self, started_kept: bool, at_once: bool, delta_w: f64, zero_singular: bool) {
        let s = self.settings;
        if delta_w > 0.0 && zero_singular {
            self.singular_in_a_row += 1;
        } else {
            self.singular_in_a_row = 0;
            self.keep = false;
        }
        if self.probing && !started_kept {
            self.probe_after = if delta_w > 0.0 && zero_singular {
                self.probe_after.saturating_mul(2)
            } else {
                s.probe_zero_after
            };
        }
        self.probing = false;
        if started_kept {
            self.kept_at_once = if at_once { self.kept_at_once + 1 } else { 0 };
            if self.kept_at_once >= self.probe_after.max(1) {
                // Probe the unshifted matrix next time; one more shifted iteration
                // brings the kept shift back.
                self.keep = false;
                self.probing = true;
                self.kept_at_once = 0;
                self.singular_in_a_row = s.keep_shift_after.saturating_sub(1);
            }
        } else if self.singular_in_a_row >= s.keep_shift_after.max(1) {
            self.keep = true;
            self.kept_at_once = 0;
        }
    }

    /// Kept-shift iterations correct at once before the next probe of the unshifted matrix.
    pub fn probe_after(&self) -> usize {
        self.probe_after
    }

    /// The pivot shift did not give a usable factor (wrong inertia, still singular) or its
    /// solve could not be refined (the matrix is singular, not only its pivots): later
    /// iterations do without it.
    fn reject_pivot_shift(&mut self) {
        self.pivot_shift_needed = false;
        self.pivot_shift_fails = true;
        self.pivot_shift_settled = false;
    }

    /// After a pivot-shifted solve (report `first`) that did not refine to its target:
    /// factorises the same matrix with a tenth of the shift and solves `rhs` again into
    /// `step`. Where the matrix is regular, both solves approximate its one solution and
    /// agree; where it is singular, the part along the null space grows as
    /// 1 / pivot_shift. So the second solve is taken (`Some`) when it moved the step by
    /// at most `PIVOT_SHIFT_AGREEMENT` of its size and its refinement converged (backward
    /// error at most `ratio_max`, last correction below the same fraction of the step):
    /// the double integrator at 10^5 intervals, whose residual cannot fall below ~1e-6 of
    /// its right-hand side in floating point (entries ~ N, solution ~ N^2 times the
    /// right-hand side) at a ratio of 4e-11. Once one is confirmed, later solves whose
    /// refinement converged are taken without the retry. Else the pivot shift is rejected
    /// ([`Self::reject_pivot_shift`]) and `None` returned.
    pub fn settle_pivot_shift<L: SymmetricLinearSolver>(
        &mut self,
        kkt: &mut KktSystem<L>,
        reg: &Regularization,
        first: &SolveReport,
        rhs: &PrimalDual,
        step: &mut PrimalDual,
        ratio_max: f64,
    ) -> Option<Regularization> {
        let converged = |r: &SolveReport| {
            r.residual_ratio <= ratio_max && r.last_correction <= PIVOT_SHIFT_AGREEMENT
        };
        if self.pivot_shift_settled && converged(first) && step.is_finite() {
            return Some(*reg);
        }
        let smaller = self.settings.pivot_shift * PIVOT_SHIFT_RETRY;
        if reg.pivot_shift <= smaller || !step.is_finite() {
            self.reject_pivot_shift();
            return None;
        }
        let (n, m) = (kkt.structure.n, kkt.structure.m);
        let mut moved = step.clone();
        let inertia = kkt.factor_with_pivot_shift(reg.delta_w, reg.delta_c, smaller);
        let confirmed = matches!(inertia, Ok(i) if i.is_kkt(n, m))
            && kkt.solve(rhs, step).is_ok_and(|report| {
                moved.axpy(-1.0, step);
                moved.norm_inf() <= PIVOT_SHIFT_AGREEMENT * step.norm_inf()
                    && converged(&report)
                    && step.is_finite()
            });
        if !confirmed {
            self.reject_pivot_shift();
            return None;
        }
        self.pivot_shift_settled = true;
        Some(Regularization {
            pivot_shift: smaller,
            factorizations: reg.factorizations + 1,
            ..*reg
        })
    }

    pub fn last_delta_w(&self) -> f64 {
        self.last_delta_w
    }

    /// Factorises `kkt` with the smallest shifts of the sequence that give inertia (n, m, 0).
    /// `force_delta_c` asks for the constraint shift from the start (after a solve that
    /// refinement could not make accurate: a second factorisation of the same iteration,
    /// which leaves the memory of [`Self::keeps_shift`] alone), `min_delta_w` a floor on
    /// the shift.
    pub fn factor<L: SymmetricLinearSolver>(
        &mut self,
        kkt: &mut KktSystem<L>,
        mu: f64,
        force_delta_c: bool,
        min_delta_w: f64,
    ) -> Result<Regularization, InertiaFailure> {
        let s = self.settings;
        let (n, m) = (kkt.structure.n, kkt.structure.m);
        let delta_c_singular = s.delta_c_bar * mu.max(0.0).powf(s.kappa_c);
        let started_kept = self.keep && self.last_delta_w > 0.0;
        let mut delta_c = if force_delta_c || (started_kept && self.last_delta_c > 0.0) {
            delta_c_singular.max(f64::MIN_POSITIVE)
        } else {
            0.0
        };
        let mut delta_w = if started_kept {
            min_delta_w.max((s.kappa_w_minus * self.last_delta_w).max(s.delta_w_min))
        } else {
            min_delta_w
        };
        let mut shifted = delta_w > 0.0;
        let mut zero_singular = true;
        let mut count = 0;
        let mut pivot_shift = if delta_w == 0.0 && delta_c == 0.0 && self.pivot_shift_needed {
            s.pivot_shift
        } else {
            0.0
        };
        loop {
            count += 1;
            let outcome = kkt.factor_with_pivot_shift(delta_w, delta_c, pivot_shift);
            let singular = match outcome {
                Ok(inertia) if inertia.is_kkt(n, m) => {
                    if delta_w > 0.0 {
                        self.last_delta_w = delta_w;
                    } else {
                        self.delta_c_alone_fails = false;
                    }
                    self.last_delta_c = delta_c;
                    if delta_w == 0.0 {
                        self.pivot_shift_needed = pivot_shift > 0.0;
                    }
                    if !force_delta_c {
                        self.remember(started_kept, count == 1, delta_w, zero_singular);
                    }
                    return Ok(Regularization {
                        delta_w,
                        delta_c,
                        pivot_shift,
                        factorizations: count,
                    });
                }
                Ok(inertia) => {
                    if pivot_shift > 0.0 {
                        self.reject_pivot_shift();
                        // The pivot shift reached every zero pivot (they lie in the
                        // Hessian block, where the constraint shift does not act), and
                        // the inertia is still wrong: only delta_w can change it.
                        self.delta_c_alone_fails = true;
                    }
                    if delta_w == 0.0 && pivot_shift == 0.0 {
                        zero_singular = false;
                        self.delta_c_alone_fails = false;
                        self.pivot_shift_fails = false;
                    }
                    inertia.negative < m || inertia.zero > 0
                }
                Err(LinearSolverError::Singular) => {
                    if pivot_shift > 0.0 {
                        self.reject_pivot_shift();
                    }
                    if delta_w == 0.0 && delta_c > 0.0 && !force_delta_c {
                        self.delta_c_alone_fails = true;
                    }
                    true
                }
                Err(_) => {
                    return Err(InertiaFailure {
                        factorizations: count,
                    });
                }
            };
            // A zero pivot of a regular matrix: through it with the pivot shift first.
            if singular
                && delta_w == 0.0
                && delta_c == 0.0
                && pivot_shift == 0.0
                && !self.pivot_shift_fails
            {
                pivot_shift = s.pivot_shift;
                if pivot_shift > 0.0 {
                    continue;
                }
            }
            pivot_shift = 0.0;
            if singular && delta_c == 0.0 {
                delta_c = delta_c_singular.max(f64::MIN_POSITIVE);
                // Known to stay singular without a shift: go on to the shift.
                if !(delta_w == 0.0 && self.delta_c_alone_fails) {
                    continue;
                }
            }
            if !shifted {
                shifted = true;
                delta_w = if self.last_delta_w == 0.0 {
                    s.delta_w_first
                } else {
                    (s.kappa_w_minus * self.last_delta_w).max(s.delta_w_min)
                };
            } else {
                delta_w *= if self.last_delta_w == 0.0 {
                    s.kappa_w_plus_first
                } else {
                    s.kappa_w_plus
                };
            }
            if delta_w > s.delta_w_max {
                return Err(InertiaFailure {
                    factorizations: count,
                });
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ipm::faer_ldl::FaerLdl;
    use crate::ipm::kkt::two_variable_system;

    /// `min h0 x0^2 / 2 + h1 x1^2 / 2` s.t. `x0 = 0`: K = [[h0, 0, 1], [0, h1, 0], [1, 0, 0]].
    fn system() -> KktSystem<FaerLdl> {
        two_variable_system(&[0])
    }

    fn set(kkt: &mut KktSystem<FaerLdl>, h1: f64) {
        kkt.set_point(&[1.0, h1], &[1.0], &[], &[], &[], &[]);
    }

    /// The shift-keeping tests: their `h1 = 0` matrix is truly singular, which the pivot
    /// shift would let through the factorisation (its solves are then rejected).
    fn without_pivot_shift() -> InertiaSettings {
        InertiaSettings {
            pivot_shift: 0.0,
            ..InertiaSettings::default()
        }
    }

    /// `min x0 + x1^2 / 2` s.t. `x0 + x1 = b`: K = [[0, 0, 1], [0, 1, 1], [1, 1, 0]] is
    /// regular, but whichever of x0 and the row LDL^T eliminates first is a zero pivot.
    #[test]
    fn the_pivot_shift_gives_the_exact_step_through_a_zero_pivot_of_a_regular_matrix() {
        let mut kkt = two_variable_system(&[0, 1]);
        kkt.set_point(&[0.0, 1.0], &[1.0, 1.0], &[], &[], &[], &[]);
        assert_eq!(kkt.factor(0.0, 0.0), Err(LinearSolverError::Singular));
        let settings = InertiaSettings::default();
        let mut corrector = InertiaCorrector::new(settings);
        let r = corrector.factor(&mut kkt, 0.1, false, 0.0).unwrap();
        assert_eq!((r.delta_w, r.delta_c), (0.0, 0.0), "{r:?}");
        assert_eq!(r.pivot_shift, settings.pivot_shift);
        assert_eq!(
            r.factorizations, 2,
            "the singular trial, then the pivot shift"
        );
        // K [x0, x1, l] = [1, 2, 3]: l = 1, x1 = 2 - l = 1, x0 = 3 - x1 = 2 (exactly:
        // refinement removes the pivot shift)
        let mut rhs = PrimalDual::zeros(2, 0, 1, 0, 0);
        rhs.x.copy_from_slice(&[1.0, 2.0]);
        rhs.lambda[0] = 3.0;
        let mut sol = rhs.clone();
        let report = kkt.solve(&rhs, &mut sol).unwrap();
        for (got, want) in [(sol.x[0], 2.0), (sol.x[1], 1.0), (sol.lambda[0], 1.0)] {
            assert!((got - want).abs() < 1e-12, "{got} vs {want}");
        }
        assert!(r.solve_is_accurate(&report, 1e-5, 1e-10), "{report:?}");
        // The retry with a tenth of the shift confirms the step (one factorisation), and
        // once confirmed, a converged solve is taken without it.
        let before = kkt.factorizations;
        let settled = corrector
            .settle_pivot_shift(&mut kkt, &r, &report, &rhs, &mut sol, 1e-10)
            .unwrap();
        assert_eq!(settled.pivot_shift, 0.1 * r.pivot_shift, "{settled:?}");
        assert!((sol.x[0] - 2.0).abs() < 1e-12 && (sol.lambda[0] - 1.0).abs() < 1e-12);
        assert_eq!(kkt.factorizations, before + 1);
        assert!(
            corrector
                .settle_pivot_shift(&mut kkt, &r, &report, &rhs, &mut sol, 1e-10)
                .is_some()
        );
        assert_eq!(kkt.factorizations, before + 1);
        // The zero pivot is structural: the next iteration starts with the pivot shift.
        let again = corrector.factor(&mut kkt, 0.1, false, 0.0).unwrap();
        assert_eq!((again.delta_w, again.factorizations), (0.0, 1), "{again:?}");
        // Off, the same matrix needs a constraint shift, which the step keeps.
        let mut off = InertiaCorrector::new(without_pivot_shift());
        let r = off.factor(&mut kkt, 0.1, false, 0.0).unwrap();
        assert!(r.delta_c > 0.0 && r.pivot_shift == 0.0, "{r:?}");
    }

    /// A truly singular matrix (`h1 = 0`: x1 has no curvature and no constraint) passes
    /// the factorisation with the pivot shift, but its solve does not refine, and once
    /// rejected the corrector does without it.
    #[test]
    fn a_truly_singular_matrix_is_not_let_through_by_the_pivot_shift() {
        let mut kkt = system();
        set(&mut kkt, 0.0);
        let mut corrector = InertiaCorrector::new(InertiaSettings::default());
        let r = corrector.factor(&mut kkt, 0.1, false, 0.0).unwrap();
        assert_eq!((r.delta_w, r.pivot_shift > 0.0), (0.0, true), "{r:?}");
        let mut rhs = PrimalDual::zeros(2, 0, 1, 0, 0);
        rhs.x.copy_from_slice(&[1.0, 1.0]);
        let mut sol = rhs.clone();
        let report = kkt.solve(&rhs, &mut sol).unwrap();
        assert!(!r.solve_is_accurate(&report, 1e-5, 1e-10), "{report:?}");
        // Nor does the retry confirm it: with a tenth of the shift, x1 = 1 / shift moves
        // tenfold.
        assert!(
            corrector
                .settle_pivot_shift(&mut kkt, &r, &report, &rhs, &mut sol, 1e-10)
                .is_none()
        );
        let shifted = corrector.factor(&mut kkt, 0.1, false, 0.0).unwrap();
        assert!(
            shifted.delta_w > 0.0 && shifted.pivot_shift == 0.0,
            "{shifted:?}"
        );
    }

    /// `h0 = 0` makes x0 a zero pivot of a regular matrix, `h1 < 0` negative curvature:
    /// the pivot shift gets through the zero pivot with the wrong inertia, so the next
    /// trial is the shift, not the constraint shift alone (which leaves x0 a zero pivot).
    #[test]
    fn a_pivot_shift_with_the_wrong_inertia_goes_straight_to_the_shift() {
        let mut kkt = system();
        kkt.set_point(&[0.0, -1e-5], &[1.0], &[], &[], &[], &[]);
        assert_eq!(kkt.factor(0.0, 0.0), Err(LinearSolverError::Singular));
        assert_eq!(kkt.factor(0.0, 1e-9), Err(LinearSolverError::Singular));
        let s = InertiaSettings::default();
        let r = InertiaCorrector::new(s)
            .factor(&mut kkt, 0.1, false, 0.0)
            .unwrap();
        assert_eq!(r.delta_w, s.delta_w_first, "{r:?}");
        assert_eq!(
            r.factorizations, 3,
            "unshifted, pivot-shifted, then delta_w_first: {r:?}"
        );
    }

    #[test]
    fn negative_curvature_alone_keeps_no_shift() {
        let mut kkt = system();
        let mut corrector = InertiaCorrector::new(InertiaSettings::default());
        set(&mut kkt, -1.0);
        for _ in 0..5 {
            let r = corrector.factor(&mut kkt, 0.1, false, 0.0).unwrap();
            assert!(r.delta_w > 1.0 && r.factorizations >= 2, "{r:?}");
            assert!(!corrector.keeps_shift());
        }
    }

    #[test]
    fn a_structurally_needed_shift_is_kept_and_zero_is_probed_again_later() {
        let mut kkt = system();
        let mut corrector = InertiaCorrector::new(without_pivot_shift());
        // A singular Hessian block: each iteration tries zero, then a shift, until
        // `keep_shift_after` such iterations; the first also tries zero with the
        // constraint shift, which leaves the matrix singular, so the next skip it.
        set(&mut kkt, 0.0);
        for k in 0..corrector.settings.keep_shift_after {
            assert!(!corrector.keeps_shift());
            let r = corrector.factor(&mut kkt, 0.1, false, 0.0).unwrap();
            let expected = if k == 0 { 3 } else { 2 };
            assert!(
                r.delta_w > 0.0 && r.factorizations == expected,
                "{k}: {r:?}"
            );
        }
        assert!(corrector.keeps_shift());
        // The next starts from a third of that shift: no unshifted trial.
        let before = kkt.factorizations;
        let kept = corrector.factor(&mut kkt, 0.1, false, 0.0).unwrap();
        assert!(kept.delta_w > 0.0);
        assert_eq!(kept.factorizations, 1, "{kept:?}");
        assert_eq!(kkt.factorizations - before, 1);
        // Convex now: the kept shift decays, and after `probe_zero_after` iterations
        // correct at once the unshifted matrix is tried and accepted.
        set(&mut kkt, 1.0);
        let probe_after = corrector.settings.probe_zero_after;
        let mut shifts = Vec::new();
        for _ in 0..probe_after {
            let r = corrector.factor(&mut kkt, 0.1, false, 0.0).unwrap();
            assert_eq!(r.factorizations, 1);
            shifts.push(r.delta_w);
        }
        assert!(shifts.windows(2).all(|w| w[1] < w[0]), "{shifts:?}");
        assert!(!corrector.keeps_shift());
        let unshifted = corrector.factor(&mut kkt, 0.1, false, 0.0).unwrap();
        assert_eq!((unshifted.delta_w, unshifted.factorizations), (0.0, 1));
        // The inertia is what the step needs at each answer.
        let i = kkt.factor(unshifted.delta_w, unshifted.delta_c).unwrap();
        assert_eq!((i.positive, i.negative, i.zero), (2, 1, 0));
    }

    #[test]
    fn a_probe_that_finds_the_matrix_singular_again_doubles_the_wait() {
        let mut kkt = system();
        let mut corrector = InertiaCorrector::new(without_pivot_shift());
        let s = corrector.settings;
        set(&mut kkt, 0.0);
        for _ in 0..s.keep_shift_after {
            corrector.factor(&mut kkt, 0.1, false, 0.0).unwrap();
        }
        let mut wait = s.probe_zero_after;
        for _ in 0..3 {
            assert!(corrector.keeps_shift());
            assert_eq!(corrector.probe_after(), wait);
            for _ in 0..wait {
                let r = corrector.factor(&mut kkt, 0.1, false, 0.0).unwrap();
                assert_eq!(r.factorizations, 1, "{r:?}");
            }
            // the probe: zero (singular), then the shift with the constraint shift
            assert!(!corrector.keeps_shift());
            let probe = corrector.factor(&mut kkt, 0.1, false, 0.0).unwrap();
            assert!(probe.delta_w > 0.0 && probe.delta_c > 0.0, "{probe:?}");
            assert_eq!(probe.factorizations, 2, "{probe:?}");
            wait *= 2;
        }
        // Convex: after the (longer) wait the probe is accepted and the wait resets.
        set(&mut kkt, 1.0);
        for _ in 0..wait {
            assert_eq!(
                corrector
                    .factor(&mut kkt, 0.1, false, 0.0)
                    .unwrap()
                    .factorizations,
                1
            );
        }
        let unshifted = corrector.factor(&mut kkt, 0.1, false, 0.0).unwrap();
        assert_eq!((unshifted.delta_w, unshifted.factorizations), (0.0, 1));
        assert_eq!(corrector.probe_after(), s.probe_zero_after);
    }
}
