//! The barrier parameter: the monotone Fiacco-McCormick rule (Waechter & Biegler 2006,
//! eq. 7) and the adaptive mode of Nocedal, Waechter & Waltz (2009): Mehrotra's probing
//! oracle or Ipopt's quality function in free mode, a KKT-error test that falls back to
//! monotone (fixed) mode. [`Barrier`] owns mu and makes these decisions; the oracles and
//! the KKT error, which need the Newton system, are methods of the iteration.

use super::algorithm::Ipm;
use super::settings::{IpmSettings, MuStrategy};

/// The barrier parameter and the strategy that updates it: the only owner of mu (every
/// other part of the iteration reads it with [`Barrier::mu`]). The restoration phase has a
/// barrier parameter of its own, `mu_R` (`restoration.rs`).
pub(super) struct Barrier {
    mu: f64,
    adaptive: bool,
    /// Adaptive mode: free (the oracle picks mu) or fixed (the monotone rule, the
    /// fallback); always false in monotone mode.
    free_mode: bool,
    /// Adaptive mode: the last KKT errors of accepted free-mode iterates, and mu's ceiling
    /// (Ipopt's `mu_max`, set by [`Barrier::start`]).
    kkt_refs: Vec<f64>,
    mu_max: f64,
    /// Monotone rule: the least barrier error at the current mu, and the iterations since
    /// it last fell by 1% (see `IpmSettings::mu_stall_iter`).
    best_error: f64,
    stall_iterations: usize,
}

impl Barrier {
    pub fn new(opt: &IpmSettings) -> Self {
        let adaptive = opt.mu_strategy == MuStrategy::Adaptive;
        Self {
            mu: opt.mu_init,
            adaptive,
            free_mode: adaptive,
            kkt_refs: Vec::with_capacity(opt.adaptive_mu_kkterror_red_iters.max(1)),
            mu_max: f64::INFINITY,
            best_error: f64::INFINITY,
            stall_iterations: 0,
        }
    }

    pub fn mu(&self) -> f64 {
        self.mu
    }

    /// Adaptive mode's ceiling of mu (infinite in monotone mode).
    pub fn mu_max(&self) -> f64 {
        self.mu_max
    }

    /// In free mode mu comes from the oracle this iteration.
    pub fn free_mode(&self) -> bool {
        self.free_mode
    }

    /// Adaptive mode in fixed mode: each iteration's KKT error decides whether free mode
    /// resumes ([`Barrier::resume_free_mode_if_progress`]).
    pub fn fixed_adaptive(&self) -> bool {
        self.adaptive && !self.free_mode
    }

    /// At the start point, with its average complementarity: the ceiling of adaptive
    /// mode (Ipopt's `mu_max_fact` and `mu_max`).
    pub fn start(&mut self, opt: &IpmSettings, average_complementarity: f64) {
        if self.adaptive {
            self.mu_max = (1e3 * average_complementarity.max(opt.mu_init)).min(1e5);
        }
    }

    /// Adaptive fixed mode: back to free mode if the KKT error `kkt_error` shows
    /// sufficient progress.
    pub fn resume_free_mode_if_progress(&mut self, opt: &IpmSettings, kkt_error: f64) {
        if self.sufficient_progress(opt, kkt_error) {
            self.free_mode = true;
            self.remember(opt, kkt_error);
        }
    }

    /// The monotone rule (Waechter & Biegler 2006, eq. 7): decreases mu while the barrier
    /// problem counts as solved, its error at a mu given by `error_at(mu)`; `tiny_step`
    /// (the last step was below rounding level) counts as solving it once, and so does a
    /// barrier problem whose error has not fallen by 1% below its least value at this mu
    /// for `mu_stall_iter` iterations (if set). Returns whether mu changed (the caller
    /// then resets the filter).
    pub fn monotone_update(
        &mut self,
        opt: &IpmSettings,
        tiny_step: bool,
        error_at: impl Fn(f64) -> f64,
    ) -> bool {
        let tol = opt.tol;
        let mut decreased = false;
        loop {
            let e = error_at(self.mu);
            let mut stalled = false;
            if !decreased {
                if e < 0.99 * self.best_error {
                    self.best_error = e;
                    self.stall_iterations = 0;
                } else {
                    self.stall_iterations += 1;
                }
                stalled = opt.mu_stall_iter > 0 && self.stall_iterations >= opt.mu_stall_iter;
            }
            let solved =
                e <= opt.barrier_tol_factor * self.mu || (tiny_step && !decreased) || stalled;
            if !solved || self.mu <= (tol / 10.0).max(opt.mu_min()) {
                break;
            }
            decreased = true;
            self.mu = (tol / 10.0).max(opt.mu_min()).max(
                (opt.mu_linear_decrease_factor * self.mu)
                    .min(self.mu.powf(opt.mu_superlinear_decrease_power)),
            );
        }
        if decreased {
            self.best_error = f64::INFINITY;
            self.stall_iterations = 0;
        }
        decreased
    }

    /// Free mode: mu from the oracle's value, kept below the ceiling and (Ipopt's
    /// `adaptive_mu_safeguard_factor`) not far below the current dual and primal
    /// infeasibilities.
    pub fn set_from_oracle(&mut self, opt: &IpmSettings, oracle_mu: f64, dual: f64, primal: f64) {
        let floor = (opt.adaptive_mu_safeguard_factor * dual.max(primal))
            .max(opt.mu_min())
            .min(self.mu_max);
        self.mu = oracle_mu.clamp(floor, self.mu_max);
    }

    /// Free mode, after the step: the new iterate's KKT error must show sufficient
    /// progress, else (globalisation) fixed mode from the current average
    /// complementarity. Returns whether it fell back (the caller then resets the filter).
    pub fn check_free_mode_progress(
        &mut self,
        opt: &IpmSettings,
        kkt_error: f64,
        average_complementarity: f64,
    ) -> bool {
        if self.sufficient_progress(opt, kkt_error) {
            self.remember(opt, kkt_error);
            return false;
        }
        self.free_mode = false;
        self.mu = (0.8 * average_complementarity)
            .max(opt.mu_min())
            .min(self.mu_max);
        true
    }

    /// After a restoration the iteration goes on in fixed mode until the KKT error shows
    /// sufficient progress again.
    pub fn leave_free_mode(&mut self) {
        self.free_mode = false;
    }

    fn sufficient_progress(&self, opt: &IpmSettings, value: f64) -> bool {
        if self.kkt_refs.is_empty() {
            return true;
        }
        let max_ref = self.kkt_refs.iter().fold(0.0f64, |a, &b| a.max(b));
        value <= opt.adaptive_mu_kkterror_red_fact * max_ref
    }

    fn remember(&mut self, opt: &IpmSettings, value: f64) {
        let cap = opt.adaptive_mu_kkterror_red_iters.max(1);
        if self.kkt_refs.len() == cap {
            self.kkt_refs.remove(0);
        }
        self.kkt_refs.push(value);
    }
}

impl Ipm<'_> {
    /// A scalar KKT error for the adaptive globalisation (barrier-free, squared).
    pub(super) fn kkt_error(&mut self) -> f64 {
        self.lagrangian_gradient();
        let d = self.work.residual_w.iter().map(|v| v * v).sum::<f64>();
        let p = self.evals.c.iter().map(|v| v * v).sum::<f64>();
        let c = self
            .evals
            .sl
            .iter()
            .zip(&self.vars.it.z_l)
            .map(|(s, z)| (s * z).powi(2))
            .sum::<f64>()
            + self
                .evals
                .su
                .iter()
                .zip(&self.vars.it.z_u)
                .map(|(s, z)| (s * z).powi(2))
                .sum::<f64>();
        (d + p + c).sqrt()
    }

    /// Mehrotra's probing oracle: the affine-scaling step (mu = 0) predicts the
    /// complementarity reachable; mu = sigma * avg with sigma = (mu_aff / avg)^3.
    pub(super) fn probing_mu(&mut self) -> Option<f64> {
        let avg = self.average_complementarity();
        if avg <= 0.0 {
            return None;
        }
        self.build_rhs(0.0);
        if !self.solve_step(self.barrier.mu()) {
            return None;
        }
        let (ap, ad) = self.fraction_to_boundary(&self.vars.step, 1.0);
        let mut sum = 0.0;
        for (k, &i) in self.shape.lower.iter().enumerate() {
            sum += (self.evals.sl[k] + ap * self.vars.step.w(i))
                * (self.vars.it.z_l[k] + ad * self.vars.step.z_l[k]);
        }
        for (k, &i) in self.shape.upper.iter().enumerate() {
            sum += (self.evals.su[k] - ap * self.vars.step.w(i))
                * (self.vars.it.z_u[k] + ad * self.vars.step.z_u[k]);
        }
        let nb = (self.evals.sl.len() + self.evals.su.len()) as f64;
        let mu_aff = (sum / nb).max(0.0);
        let sigma = (mu_aff / avg).powi(3).min(100.0);
        Some(sigma * avg)
    }

    /// Ipopt's quality-function oracle. The step is affine in mu, `d(sigma avg) = d_aff +
    /// sigma d_cen`; each trial sigma is scored by the linearised model
    /// `(1 - alpha_d)^2 |dual|^2 / n_d + (1 - alpha_p)^2 |c|^2 / m + |S Z|^2 / n_b`
    /// with the fraction-to-boundary step lengths (tau) of that step, and the best sigma
    /// in [max(1e-6, mu_min / avg), min(100, mu_max / avg)] is found by golden section
    /// (at most 8 steps, as Ipopt). Uses `soc_step` and `trial` as scratch.
    pub(super) fn quality_function_mu(&mut self, tau: f64, mu_max: f64) -> Option<f64> {
        const SIGMA_TOL: f64 = 1e-2;
        const MAX_SECTION_STEPS: usize = 8;
        let avg = self.average_complementarity();
        if avg <= 0.0 {
            return None;
        }
        self.build_rhs(0.0);
        if !self.solve_step(self.barrier.mu()) {
            return None;
        }
        let n_d = self.work.residual_w.len().max(1) as f64;
        let dual_sq = self.work.residual_w.iter().map(|v| v * v).sum::<f64>() / n_d;
        let primal_sq =
            self.evals.c.iter().map(|v| v * v).sum::<f64>() / self.shape.m.max(1) as f64;
        self.vars.soc_step.copy_from(&self.vars.step);
        self.build_rhs(avg);
        if !self.solve_step(self.barrier.mu()) {
            return None;
        }
        // step <- d_cen = d(avg) - d_aff
        self.vars.step.axpy(-1.0, &self.vars.soc_step);
        let nb = (self.evals.sl.len() + self.evals.su.len()).max(1) as f64;
        let quality = |ipm: &mut Self, sigma: f64| -> f64 {
            ipm.vars.trial.copy_from(&ipm.vars.soc_step);
            ipm.vars.trial.axpy(sigma, &ipm.vars.step);
            let (ap, ad) = ipm.fraction_to_boundary(&ipm.vars.trial, tau);
            let d = &ipm.vars.trial;
            let mut compl = 0.0;
            for (k, &i) in ipm.shape.lower.iter().enumerate() {
                let v = (ipm.evals.sl[k] + ap * d.w(i)) * (ipm.vars.it.z_l[k] + ad * d.z_l[k]);
                compl += v * v;
            }
            for (k, &i) in ipm.shape.upper.iter().enumerate() {
                let v = (ipm.evals.su[k] - ap * d.w(i)) * (ipm.vars.it.z_u[k] + ad * d.z_u[k]);
                compl += v * v;
            }
            (1.0 - ad).powi(2) * dual_sq + (1.0 - ap).powi(2) * primal_sq + compl / nb
        };
        let sigma_lo = (1e-6f64).max(self.opt.mu_min() / avg);
        let sigma_hi = (100.0f64).min(mu_max / avg).max(sigma_lo);
        let one_minus = (1.0 - SIGMA_TOL).max(sigma_lo);
        let (mut lo, mut hi) = if sigma_hi <= 1.0 {
            (sigma_lo, sigma_hi)
        } else if quality(self, one_minus) > quality(self, 1.0) {
            (1.0, sigma_hi)
        } else {
            (sigma_lo, one_minus)
        };
        let (q_lo, q_hi) = (quality(self, lo), quality(self, hi));
        let (end, q_end) = if q_lo <= q_hi { (lo, q_lo) } else { (hi, q_hi) };
        let g = 0.5 * (5f64.sqrt() - 1.0);
        let mut a = hi - g * (hi - lo);
        let mut b = lo + g * (hi - lo);
        let (mut qa, mut qb) = (quality(self, a), quality(self, b));
        for _ in 0..MAX_SECTION_STEPS {
            if hi - lo <= SIGMA_TOL * hi {
                break;
            }
            if qa <= qb {
                hi = b;
                (b, qb) = (a, qa);
                a = hi - g * (hi - lo);
                qa = quality(self, a);
            } else {
                lo = a;
                (a, qa) = (b, qb);
                b = lo + g * (hi - lo);
                qb = quality(self, b);
            }
        }
        let (mid, q_mid) = if qa <= qb { (a, qa) } else { (b, qb) };
        let sigma = if q_end < q_mid { end } else { mid };
        Some(sigma * avg)
    }
}
