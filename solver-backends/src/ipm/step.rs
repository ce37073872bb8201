//! The step: the primal-dual right-hand side, fraction to the boundary, and the filter
//! line search with second-order corrections (Waechter & Biegler 2006, sections 2.2-2.4).

use super::algorithm::{
    ALPHA_MIN_FRAC, DELTA, ETA_PHI, GAMMA_PHI, GAMMA_THETA, Ipm, KAPPA_SOC, LineSearch, S_PHI,
    S_THETA, StepKind,
};
use super::filter::Filter;
use super::primal_dual::PrimalDual;
use super::watchdog::{Reference, Watch};
use crate::nlp::EvalError;

/// `lhs <= rhs` up to the rounding error of quantities of size `base` (as Ipopt compares):
/// near convergence changes of phi fall below its last digit.
fn le_rounded(lhs: f64, rhs: f64, base: f64) -> bool {
    lhs - rhs <= 10.0 * f64::EPSILON * base.abs()
}

/// Is the trial pair `(theta, phi)` acceptable against the current point's `(theta_k,
/// phi_k, slope)` at step `alpha` (the filter and sufficient decrease, eqs. 18-20)?
/// Returns how: by the Armijo condition on phi or by the filter. The barrier iteration
/// and the restoration phase each judge with their own filter and `theta_min`.
pub(super) fn filter_verdict(
    filter: &Filter,
    theta_min: f64,
    (theta, phi): (f64, f64),
    (theta_k, phi_k, slope): (f64, f64, f64),
    alpha: f64,
) -> Option<StepKind> {
    if !filter.accepts(theta, phi) {
        return None;
    }
    let switching = slope < 0.0 && alpha * (-slope).powf(S_PHI) > DELTA * theta_k.powf(S_THETA);
    if theta_k <= theta_min && switching {
        let armijo = le_rounded(phi, phi_k + ETA_PHI * alpha * slope, phi_k);
        return if armijo { Some(StepKind::Armijo) } else { None };
    }
    if le_rounded(theta, (1.0 - GAMMA_THETA) * theta_k, theta_k)
        || le_rounded(phi, phi_k - GAMMA_PHI * theta_k, phi_k)
    {
        Some(StepKind::Filter)
    } else {
        None
    }
}

/// The smallest step the line search tries before it gives up (eq. 23, times
/// `ALPHA_MIN_FRAC`), from the current point's violation and the slope of phi along the
/// step; `switching`: with the switching condition's term (`theta_k <= theta_min`).
pub(super) fn alpha_min(theta_k: f64, slope: f64, switching: bool) -> f64 {
    let base = if slope < 0.0 {
        let a = GAMMA_THETA.min(-GAMMA_PHI * theta_k / slope);
        if switching {
            a.min(DELTA * theta_k.powf(S_THETA) / (-slope).powf(S_PHI))
        } else {
            a
        }
    } else {
        GAMMA_THETA
    };
    ALPHA_MIN_FRAC * base
}

impl Ipm<'_> {
    /// The right-hand side of the primal-dual system for barrier parameter `mu`.
    pub fn build_rhs(&mut self, mu: f64) {
        self.lagrangian_gradient();
        let n = self.shape.n;
        for i in 0..n {
            self.work.rhs.x[i] = -self.work.residual_w[i];
        }
        for k in 0..self.shape.slack_rows.len() {
            self.work.rhs.s[k] = -self.work.residual_w[n + k];
        }
        for r in 0..self.shape.m {
            self.work.rhs.lambda[r] = -self.evals.c[r];
        }
        for k in 0..self.evals.sl.len() {
            self.work.rhs.z_l[k] = mu - self.evals.sl[k] * self.vars.it.z_l[k];
        }
        for k in 0..self.evals.su.len() {
            self.work.rhs.z_u[k] = mu - self.evals.su[k] * self.vars.it.z_u[k];
        }
    }

    /// Solves for `self.vars.step`; refactors with a constraint shift when refinement cannot
    /// make the solve accurate (Ipopt treats that as a singular matrix).
    pub fn solve_step(&mut self, mu: f64) -> bool {
        let mut attempts = 0;
        loop {
            let report = match self.kkt.solve(&self.work.rhs, &mut self.vars.step) {
                Ok(r) => r,
                Err(_) => return false,
            };
            if self.reg.solve_is_accurate(
                &report,
                self.opt.residual_ratio_singular,
                self.opt.residual_ratio_max,
            ) && self.vars.step.is_finite()
            {
                return true;
            }
            if self.reg.pivot_shift > 0.0
                && let Some(reg) = self.inertia.settle_pivot_shift(
                    &mut self.kkt,
                    &self.reg,
                    &report,
                    &self.work.rhs,
                    &mut self.vars.step,
                    self.opt.residual_ratio_max,
                )
            {
                self.reg = reg;
                return true;
            }
            attempts += 1;
            if attempts > 3 {
                return self.vars.step.is_finite();
            }
            let min_dw = if self.reg.delta_c > 0.0 {
                self.reg.delta_w.max(1e-8) * 10.0
            } else {
                self.reg.delta_w
            };
            match self.inertia.factor(&mut self.kkt, mu, true, min_dw) {
                Ok(reg) => {
                    self.reg.delta_w = reg.delta_w;
                    self.reg.delta_c = reg.delta_c;
                    self.reg.pivot_shift = reg.pivot_shift;
                    self.reg.factorizations += reg.factorizations;
                }
                Err(_) => return false,
            }
        }
    }

    /// Largest alpha in (0, 1] keeping slacks (and with `duals`, bound multipliers) at
    /// least `(1 - tau)` of their value (eq. 15).
    pub fn fraction_to_boundary(&self, d: &PrimalDual, tau: f64) -> (f64, f64) {
        let mut ap = 1.0f64;
        for (k, &i) in self.shape.lower.iter().enumerate() {
            let di = d.w(i);
            if di < 0.0 {
                ap = ap.min(-tau * self.evals.sl[k] / di);
            }
        }
        for (k, &i) in self.shape.upper.iter().enumerate() {
            let di = -d.w(i);
            if di < 0.0 {
                ap = ap.min(-tau * self.evals.su[k] / di);
            }
        }
        let mut ad = 1.0f64;
        for k in 0..self.evals.sl.len() {
            if d.z_l[k] < 0.0 {
                ad = ad.min(-tau * self.vars.it.z_l[k] / d.z_l[k]);
            }
        }
        for k in 0..self.evals.su.len() {
            if d.z_u[k] < 0.0 {
                ad = ad.min(-tau * self.vars.it.z_u[k] / d.z_u[k]);
            }
        }
        (ap, ad)
    }

    /// `trial = it + alpha_p d` (primal and lambda); z by `alpha_d`.
    pub fn set_trial(&mut self, d_is_soc: bool, alpha_p: f64, alpha_d: f64) {
        let d = if d_is_soc {
            &self.vars.soc_step
        } else {
            &self.vars.step
        };
        for i in 0..self.shape.n {
            self.vars.trial.x[i] = self.vars.it.x[i] + alpha_p * d.x[i];
        }
        for k in 0..self.vars.trial.s.len() {
            self.vars.trial.s[k] = self.vars.it.s[k] + alpha_p * d.s[k];
        }
        for r in 0..self.shape.m {
            self.vars.trial.lambda[r] = self.vars.it.lambda[r] + alpha_p * d.lambda[r];
        }
        for k in 0..self.vars.trial.z_l.len() {
            self.vars.trial.z_l[k] = self.vars.it.z_l[k] + alpha_d * d.z_l[k];
        }
        for k in 0..self.vars.trial.z_u.len() {
            self.vars.trial.z_u[k] = self.vars.it.z_u[k] + alpha_d * d.z_u[k];
        }
    }

    /// Evaluates the trial point: `Ok(Some((theta, phi)))`, `Ok(None)` outside the bounds.
    pub fn evaluate_trial(&mut self, mu: f64) -> Result<Option<(f64, f64)>, EvalError> {
        let mut sl_t = std::mem::take(&mut self.evals.sl_t);
        let mut su_t = std::mem::take(&mut self.evals.su_t);
        let inside = self.bound_slacks(&self.vars.trial, &mut sl_t, &mut su_t);
        self.evals.sl_t = sl_t;
        self.evals.su_t = su_t;
        if !inside {
            return Ok(None);
        }
        Self::evaluate(
            &mut self.prob,
            &self.vars.trial.x,
            &mut self.evals.tr,
            false,
        )?;
        let mut c_trial = std::mem::take(&mut self.evals.c_trial);
        self.residual_c(&self.vars.trial, &self.evals.tr.g, &mut c_trial);
        self.evals.c_trial = c_trial;
        let theta = Self::theta(&self.evals.c_trial);
        let phi = self.barrier_function(self.evals.tr.f, &self.evals.sl_t, &self.evals.su_t, mu);
        if !theta.is_finite() || !phi.is_finite() {
            return Err(EvalError::new("barrier function is not finite"));
        }
        Ok(Some((theta, phi)))
    }

    /// Is the trial pair acceptable to the barrier iteration's filter ([`filter_verdict`])?
    pub fn acceptable(
        &self,
        theta: f64,
        phi: f64,
        theta_k: f64,
        phi_k: f64,
        alpha: f64,
        slope: f64,
    ) -> Option<StepKind> {
        filter_verdict(
            &self.filter,
            self.theta_min,
            (theta, phi),
            (theta_k, phi_k, slope),
            alpha,
        )
    }

    /// Is the primal step negligible relative to the iterate (`|d_i| <= 10 eps (1 + |w_i|)`)
    /// at a point that meets the constraints (unscaled violation at most 1e-4, as Ipopt)?
    pub fn tiny_step(&self) -> bool {
        let n = self.shape.n;
        self.unscaled_violation() <= 1e-4
            && (0..n + self.shape.slack_rows.len()).all(|i| {
                let (w, d) = if i < n {
                    (self.vars.it.x[i], self.vars.step.x[i])
                } else {
                    (self.vars.it.s[i - n], self.vars.step.s[i - n])
                };
                d.abs() <= 10.0 * f64::EPSILON * (1.0 + w.abs())
            })
    }

    /// The line search of this iteration: the watchdog's trial while a watchdog run is
    /// on ([`super::watchdog`]), else the backtracking filter search.
    pub fn line_search(&mut self, mu: f64, tau: f64) -> LineSearch {
        let tiny = self.tiny_step();
        let current = Reference {
            theta: Self::theta(&self.evals.c),
            phi: self.barrier_function(self.evals.cur.f, &self.evals.sl, &self.evals.su, mu),
            slope: self.barrier_slope(&self.vars.step, mu),
        };
        if self.watchdog.active() && tiny {
            // a tiny step ends the run: back at its point, search as usual there (the
            // factorisation is of another point: no corrections)
            self.return_to_watchdog_point();
            let reference = self.watchdog.reference();
            return self.backtrack(mu, tau, reference, false, false, false);
        }
        if self.watchdog.should_start(mu, tiny) {
            self.store_watchdog_point();
            let (alpha_max, _) = self.fraction_to_boundary(&self.vars.step, tau);
            self.watchdog.started(current, alpha_max);
        }
        let Watch::Trial {
            reference,
            alpha_test,
        } = self.watchdog.watch()
        else {
            return self.backtrack(mu, tau, current, false, true, tiny);
        };
        let (alpha, alpha_d) = self.fraction_to_boundary(&self.vars.step, tau);
        self.set_trial(false, alpha, alpha_d);
        let (evaluated, verdict) = match self.evaluate_trial(mu) {
            Ok(Some((theta, phi))) => (
                true,
                self.acceptable(
                    theta,
                    phi,
                    reference.theta,
                    reference.phi,
                    alpha_test,
                    reference.slope,
                ),
            ),
            _ => (false, None),
        };
        let derivatives = evaluated && self.finish_trial(true);
        if let Some(kind) = verdict
            && derivatives
        {
            self.watchdog.succeeded();
            self.watchdog.count(true);
            self.augment_filter_if(kind, reference.theta, reference.phi);
            return LineSearch::Accepted {
                alpha,
                trials: 1,
                kind,
                soc: false,
                from: current,
            };
        }
        if self.watchdog.rejected(!derivatives) {
            self.watchdog.count(true);
            return LineSearch::Accepted {
                alpha,
                trials: 1,
                kind: StepKind::Watchdog,
                soc: false,
                from: current,
            };
        }
        self.return_to_watchdog_point();
        self.watchdog.stopped();
        self.backtrack(mu, tau, reference, true, false, false)
    }

    /// Backtracking filter line search with second-order corrections (section 2.3) from
    /// the current point along `self.vars.step`, judged against `reference`. `skip_first`: the
    /// full step was tried already; `corrections`: the factorisation is this point's.
    fn backtrack(
        &mut self,
        mu: f64,
        tau: f64,
        reference: Reference,
        skip_first: bool,
        corrections: bool,
        tiny: bool,
    ) -> LineSearch {
        let Reference {
            theta: theta_k,
            phi: phi_k,
            slope,
        } = reference;
        let (alpha_max, alpha_d) = self.fraction_to_boundary(&self.vars.step, tau);
        let alpha_min = alpha_min(theta_k, slope, theta_k <= self.theta_min).max(1e-16);
        let mut alpha = if skip_first {
            0.5 * alpha_max
        } else {
            alpha_max
        };
        let mut trials = 0;
        let mut last_eval_error;
        loop {
            trials += 1;
            self.set_trial(false, alpha, alpha_d);
            match self.evaluate_trial(mu) {
                Err(_) => last_eval_error = true,
                Ok(None) => last_eval_error = false,
                Ok(Some((theta, phi))) => {
                    last_eval_error = false;
                    // A step below rounding level of the iterate is taken without a
                    // test (Ipopt's tiny_step_tol): the filter cannot judge changes
                    // that small.
                    let verdict = if tiny && trials == 1 {
                        Some(StepKind::Tiny)
                    } else {
                        self.acceptable(theta, phi, theta_k, phi_k, alpha, slope)
                    };
                    if let Some(kind) = verdict {
                        if self.finish_trial(true) {
                            self.augment_filter_if(kind, theta_k, phi_k);
                            self.watchdog.count(trials == 1);
                            return LineSearch::Accepted {
                                alpha,
                                trials,
                                kind,
                                soc: false,
                                from: reference,
                            };
                        }
                        last_eval_error = true;
                    } else if corrections
                        && alpha == alpha_max
                        && theta >= theta_k
                        && self.opt.max_soc > 0
                        && let Some((a, k)) = self
                            .second_order_corrections(mu, tau, alpha, theta, theta_k, phi_k, slope)
                    {
                        self.augment_filter_if(k, theta_k, phi_k);
                        self.watchdog.count(true);
                        return LineSearch::Accepted {
                            alpha: a,
                            trials,
                            kind: k,
                            soc: true,
                            from: reference,
                        };
                    }
                }
            }
            alpha *= 0.5;
            if alpha < alpha_min {
                return LineSearch::Failed {
                    eval_error: last_eval_error,
                };
            }
        }
    }

    /// The watchdog remembers the current point and its step.
    fn store_watchdog_point(&mut self) {
        let w = &mut self.watchdog.stored;
        w.point.copy_from(&self.vars.it);
        w.eval.copy_from(&self.evals.cur);
        w.c.copy_from_slice(&self.evals.c);
        w.sl.copy_from_slice(&self.evals.sl);
        w.su.copy_from_slice(&self.evals.su);
        w.hess.copy_from_slice(&self.evals.hess);
        w.step.copy_from(&self.vars.step);
    }

    /// Back to the point the watchdog remembered, with its step.
    fn return_to_watchdog_point(&mut self) {
        let w = &self.watchdog.stored;
        self.vars.it.copy_from(&w.point);
        self.evals.cur.copy_from(&w.eval);
        self.evals.c.copy_from_slice(&w.c);
        self.evals.sl.copy_from_slice(&w.sl);
        self.evals.su.copy_from_slice(&w.su);
        self.evals.hess.copy_from_slice(&w.hess);
        self.vars.step.copy_from(&w.step);
    }

    pub(super) fn augment_filter_if(&mut self, kind: StepKind, theta_k: f64, phi_k: f64) {
        if kind == StepKind::Filter {
            self.filter.add(theta_k, phi_k, GAMMA_THETA, GAMMA_PHI);
        }
    }

    /// Derivatives at the accepted trial point; false (reject) if they cannot be evaluated.
    /// With `hessian`, also the Hessian of the Lagrangian at the trial multipliers.
    pub fn finish_trial(&mut self, hessian: bool) -> bool {
        self.prob
            .gradient(&self.vars.trial.x, &mut self.evals.tr.grad)
            .is_ok()
            && self
                .prob
                .jacobian(&self.vars.trial.x, &mut self.evals.tr.jac)
                .is_ok()
            && (!hessian
                || self
                    .prob
                    .hessian(
                        &self.vars.trial.x,
                        1.0,
                        &self.vars.trial.lambda,
                        &mut self.evals.hess_trial,
                    )
                    .is_ok())
    }

    /// Up to `max_soc` second-order corrections (section 2.4). Returns the accepted alpha.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn second_order_corrections(
        &mut self,
        mu: f64,
        tau: f64,
        alpha: f64,
        theta_trial: f64,
        theta_k: f64,
        phi_k: f64,
        slope: f64,
    ) -> Option<(f64, StepKind)> {
        let mut alpha_soc = alpha;
        self.evals.c_soc.copy_from_slice(&self.evals.c);
        // corrections continue while each reduces the violation of the previous trial
        let mut theta_old = theta_trial;
        for _ in 0..self.opt.max_soc {
            for r in 0..self.shape.m {
                self.evals.c_soc[r] = alpha_soc * self.evals.c_soc[r] + self.evals.c_trial[r];
                self.work.rhs.lambda[r] = -self.evals.c_soc[r];
            }
            let rhs = std::mem::replace(&mut self.work.rhs, PrimalDual::zeros(0, 0, 0, 0, 0));
            let mut soc =
                std::mem::replace(&mut self.vars.soc_step, PrimalDual::zeros(0, 0, 0, 0, 0));
            let ok = self.kkt.solve(&rhs, &mut soc).is_ok() && soc.is_finite();
            self.work.rhs = rhs;
            self.vars.soc_step = soc;
            if !ok {
                break;
            }
            let (ap, ad) = self.fraction_to_boundary(&self.vars.soc_step, tau);
            alpha_soc = ap;
            self.set_trial(true, ap, ad);
            let Ok(Some((theta, phi))) = self.evaluate_trial(mu) else {
                break;
            };
            if let Some(kind) = self.acceptable(theta, phi, theta_k, phi_k, alpha, slope) {
                if self.finish_trial(true) {
                    return Some((ap, kind));
                }
                break;
            }
            if theta > KAPPA_SOC * theta_old {
                break;
            }
            theta_old = theta;
        }
        // restore the constraint part of the right-hand side
        for r in 0..self.shape.m {
            self.work.rhs.lambda[r] = -self.evals.c[r];
        }
        None
    }

    /// Makes the trial point the current one; bound multipliers kept within
    /// `[mu / (kappa_sigma s), kappa_sigma mu / s]` (eq. 16).
    pub fn accept_trial(&mut self, mu: f64) {
        std::mem::swap(&mut self.vars.it, &mut self.vars.trial);
        std::mem::swap(&mut self.evals.cur, &mut self.evals.tr);
        std::mem::swap(&mut self.evals.c, &mut self.evals.c_trial);
        std::mem::swap(&mut self.evals.sl, &mut self.evals.sl_t);
        std::mem::swap(&mut self.evals.su, &mut self.evals.su_t);
        std::mem::swap(&mut self.evals.hess, &mut self.evals.hess_trial);
        self.evals.hess_current = true;
        let ks = self.opt.kappa_sigma;
        for k in 0..self.evals.sl.len() {
            let s = self.evals.sl[k];
            self.vars.it.z_l[k] = self.vars.it.z_l[k].min(ks * mu / s).max(mu / (ks * s));
        }
        for k in 0..self.evals.su.len() {
            let s = self.evals.su[k];
            self.vars.it.z_u[k] = self.vars.it.z_u[k].min(ks * mu / s).max(mu / (ks * s));
        }
    }
}
