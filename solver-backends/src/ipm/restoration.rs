//! Feasibility restoration, and the infeasibility verdict.
//!
//! When the filter line search cannot find an acceptable step, the iteration reduces the
//! constraint violation alone: a Newton step (Levenberg-Marquardt shifted) on
//! `psi(w) = 1/2 ||c(w)||^2 - mu_R sum ln(slacks)`, obtained from the same KKT structure
//! (`W := sum c_i Hess c_i`, `delta_w := zeta`, the constraint block `-I`), with an Armijo
//! backtracking on psi. It returns to the barrier iteration once the violation has dropped by
//! `KAPPA_RESTO` and the filter accepts the point (Waechter & Biegler 2006, section 3.3).
//! A restoration that converges to a stationary point of psi with a violation left is
//! reported as `LocallyInfeasible`.

use super::algorithm::Ipm;
use super::linear_solver::LinearSolverError;
use super::settings::MuStrategy;
use crate::solution::{IterationCallback, IterationInfo, Status};

const KAPPA_RESTO: f64 = 0.9;
const ARMIJO: f64 = 1e-4;
const MAX_BACKTRACKS: usize = 40;
/// Consecutive restoration iterations without relative progress before giving up.
const STALL_ITERATIONS: usize = 30;
/// Stationarity of psi (relative to max(1, ||c||_inf)) that confirms infeasibility.
const INFEASIBILITY_STATIONARITY: f64 = 1e-6;

impl Ipm<'_> {
    /// psi at slacks `sl`, `su` and residual `c`.
    fn psi(c: &[f64], sl: &[f64], su: &[f64], mu_r: f64) -> f64 {
        0.5 * c.iter().map(|v| v * v).sum::<f64>()
            - mu_r * sl.iter().chain(su).map(|v| v.ln()).sum::<f64>()
    }

    /// `grad psi = A'c - mu_R S_l^-1 e + mu_R S_u^-1 e` into `residual_w`; returns its
    /// max-norm. With `primal_dual`, the restoration multipliers replace `mu_R / s`.
    fn psi_gradient(&mut self, mu_r: f64, primal_dual: bool) -> f64 {
        let n = self.n;
        self.residual_w.fill(0.0);
        for (k, &(r, col)) in self.prob.jac_structure.iter().enumerate() {
            self.residual_w[col] += self.cur.jac[k] * self.c[r];
        }
        for (k, &r) in self.slack_rows.iter().enumerate() {
            self.residual_w[n + k] = -self.c[r];
        }
        for (k, &i) in self.lower.iter().enumerate() {
            self.residual_w[i] -= if primal_dual {
                self.resto_z_l[k]
            } else {
                mu_r / self.sl[k]
            };
        }
        for (k, &i) in self.upper.iter().enumerate() {
            self.residual_w[i] += if primal_dual {
                self.resto_z_u[k]
            } else {
                mu_r / self.su[k]
            };
        }
        self.residual_w.iter().fold(0.0f64, |a, v| a.max(v.abs()))
    }

    /// The one entry to the restoration phase from the barrier iteration. `Ok` when the
    /// barrier iteration can go on; otherwise the final status. A point that meets the
    /// constraints is never called infeasible: a restoration that cannot improve on it
    /// ends as a stall (or acceptable); `eval_error` (the line search ended on a point
    /// that could not be evaluated) turns an infeasibility verdict into that error.
    pub fn restore(
        &mut self,
        callback: &mut Option<&mut IterationCallback<'_>>,
        eval_error: bool,
    ) -> Result<(), Status> {
        match self.restoration(callback) {
            Ok(()) => {
                if self.opt.mu_strategy == MuStrategy::Adaptive {
                    // the barrier iteration goes on in monotone (fixed) mode until the KKT
                    // error shows sufficient progress again
                    self.free_mode = false;
                }
                self.tiny_step_flag = false;
                self.stalled_iterations = 0;
                Ok(())
            }
            Err(Status::LocallyInfeasible) if eval_error => Err(Status::EvaluationError),
            Err(Status::LocallyInfeasible)
                if self.unscaled_violation() <= self.opt.constr_viol_tol =>
            {
                Err(self.stalled_status())
            }
            Err(status) => Err(status),
        }
    }

    /// Runs restoration from the current point.
    fn restoration(
        &mut self,
        callback: &mut Option<&mut IterationCallback<'_>>,
    ) -> Result<(), Status> {
        if self.diverging() {
            return Err(Status::Unbounded);
        }
        // the restoration uses `hess` for its own Hessian
        self.hess_current = false;
        let theta_start = Self::theta(&self.c);
        // Entering again without the violation having dropped since the last entry: the
        // barrier iteration undid the restoration's work, so ask it for more this time.
        if theta_start > KAPPA_RESTO * self.resto_last_theta {
            self.resto_strictness = (self.resto_strictness + 1).min(8);
        } else {
            self.resto_strictness = 0;
        }
        self.resto_last_theta = theta_start;
        let required = KAPPA_RESTO * 0.5f64.powi(self.resto_strictness);
        let feasible_enough = 1e-2 * self.opt.tol.max(1e-14);
        let mu_floor = (0.1 * self.opt.tol).max(1e-11);
        let mut mu_r = self.initial_restoration_mu();
        let mut stall = 0;
        let mut zeta = mu_r.sqrt().max(1e-4);
        let ks = self.opt.kappa_sigma;
        for k in 0..self.sl.len() {
            let s = self.sl[k];
            self.resto_z_l[k] = self.it.z_l[k].min(ks * mu_r / s).max(mu_r / (ks * s));
        }
        for k in 0..self.su.len() {
            let s = self.su[k];
            self.resto_z_u[k] = self.it.z_u[k].min(ks * mu_r / s).max(mu_r / (ks * s));
        }
        loop {
            if self.iter >= self.opt.max_iter {
                return Err(Status::MaxIterations);
            }
            if self.time_exceeded() {
                return Err(Status::TimeLimit);
            }
            // -- Newton step on psi: the exact Hessian of 1/2 ||c||^2 is A'A (through the
            //    augmented system) plus sum c_i Hess c_i (the Lagrangian Hessian at
            //    lambda = c), and the primal barrier Hessian mu_R / s^2; zeta (a
            //    Levenberg-Marquardt shift) keeps it positive definite.
            let exact = self
                .prob
                .hessian(&self.it.x, 0.0, &self.c, &mut self.hess)
                .is_ok();
            let hessian = if exact { &self.hess } else { &self.zero_hess };
            self.kkt.set_point(
                hessian,
                &self.cur.jac,
                &self.sl,
                &self.su,
                &self.resto_z_l,
                &self.resto_z_u,
            );
            loop {
                match self.kkt.factor(zeta, 1.0) {
                    Ok(i) if i.positive == self.n && i.negative == self.m => break,
                    Ok(_) | Err(LinearSolverError::Singular) => zeta = (10.0 * zeta).max(1e-4),
                    Err(_) => return Err(Status::NumericalError),
                }
                if zeta > 1e20 {
                    return Err(Status::NumericalError);
                }
            }
            self.rhs.fill(0.0);
            for r in 0..self.m {
                self.rhs.lambda[r] = -self.c[r];
            }
            // primal-dual: r_w = z_l - z_u, r_z = mu_R - S z (multipliers of the bounds)
            for (k, &i) in self.lower.iter().enumerate() {
                *self.rhs.w_mut(i) += self.resto_z_l[k];
                self.rhs.z_l[k] = mu_r - self.sl[k] * self.resto_z_l[k];
            }
            for (k, &i) in self.upper.iter().enumerate() {
                *self.rhs.w_mut(i) -= self.resto_z_u[k];
                self.rhs.z_u[k] = mu_r - self.su[k] * self.resto_z_u[k];
            }
            if self.kkt.solve(&self.rhs, &mut self.step).is_err() || !self.step.is_finite() {
                return Err(Status::NumericalError);
            }
            self.step.lambda.fill(0.0);
            let grad_norm = self.psi_gradient(mu_r, false);
            let slope: f64 = self
                .residual_w
                .iter()
                .zip(self.step.x.iter().chain(&self.step.s))
                .map(|(g, d)| g * d)
                .sum();
            let psi_k = Self::psi(&self.c, &self.sl, &self.su, mu_r);
            let tau = self.opt.tau_min.max(1.0 - mu_r);
            let (alpha_max, _) = self.fraction_to_boundary(&self.step, tau);
            let mut alpha_z = 1.0f64;
            for k in 0..self.sl.len() {
                if self.step.z_l[k] < 0.0 {
                    alpha_z = alpha_z.min(-tau * self.resto_z_l[k] / self.step.z_l[k]);
                }
            }
            for k in 0..self.su.len() {
                if self.step.z_u[k] < 0.0 {
                    alpha_z = alpha_z.min(-tau * self.resto_z_u[k] / self.step.z_u[k]);
                }
            }
            let mut alpha = alpha_max;
            let mut accepted = None;
            let mut eval_failures = 0;
            for trial in 1..=MAX_BACKTRACKS {
                self.set_trial(false, alpha, 0.0);
                match self.evaluate_trial(self.mu) {
                    Ok(Some(_)) => {
                        let psi_t = Self::psi(&self.c_trial, &self.sl_t, &self.su_t, mu_r);
                        if psi_t <= psi_k + ARMIJO * alpha * slope.min(0.0)
                            && self.finish_trial(false)
                        {
                            accepted = Some(trial);
                            break;
                        }
                    }
                    Ok(None) => {}
                    Err(_) => eval_failures += 1,
                }
                alpha *= 0.5;
            }
            let theta_old = Self::theta(&self.c);
            if let Some(trials) = accepted {
                zeta = if trials == 1 {
                    (0.25 * zeta).max(1e-10)
                } else {
                    4.0 * zeta
                };
            }
            let Some(trials) = accepted else {
                if eval_failures > 0 && eval_failures * 2 >= MAX_BACKTRACKS {
                    return Err(Status::EvaluationError);
                }
                return Err(if theta_old <= feasible_enough {
                    Status::NumericalError
                } else {
                    Status::LocallyInfeasible
                });
            };
            // -- take the step (multipliers untouched)
            std::mem::swap(&mut self.it.x, &mut self.trial.x);
            std::mem::swap(&mut self.it.s, &mut self.trial.s);
            std::mem::swap(&mut self.cur, &mut self.tr);
            std::mem::swap(&mut self.c, &mut self.c_trial);
            std::mem::swap(&mut self.sl, &mut self.sl_t);
            std::mem::swap(&mut self.su, &mut self.su_t);
            for k in 0..self.sl.len() {
                let z = self.resto_z_l[k] + alpha_z * self.step.z_l[k];
                let s = self.sl[k];
                self.resto_z_l[k] = z.min(ks * mu_r / s).max(mu_r / (ks * s));
            }
            for k in 0..self.su.len() {
                let z = self.resto_z_u[k] + alpha_z * self.step.z_u[k];
                let s = self.su[k];
                self.resto_z_u[k] = z.min(ks * mu_r / s).max(mu_r / (ks * s));
            }
            self.iter += 1;
            let theta = Self::theta(&self.c);
            let c_inf = self.c.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            let info = IterationInfo {
                iteration: self.iter,
                objective: self.cur.f / self.prob.obj_scale,
                inf_pr: c_inf,
                inf_du: grad_norm,
                mu: mu_r,
                step_norm: self.step.primal_norm_inf(),
                regularization: zeta,
                alpha_primal: alpha,
                alpha_dual: alpha_z,
                line_search_trials: trials,
            };
            self.print_row(&info, true, 'r');
            if let Some(cb) = callback.as_deref_mut()
                && !cb(&info)
            {
                return Err(Status::UserStop);
            }
            // -- back to the barrier iteration?
            let phi = self.barrier(self.cur.f, &self.sl, &self.su, self.mu);
            let filter_ok = theta <= required * theta_start && self.filter.accepts(theta, phi);
            if filter_ok || c_inf <= feasible_enough {
                if !filter_ok {
                    self.filter.reset(self.theta_max);
                }
                self.leave_restoration();
                return Ok(());
            }
            // -- barrier subproblem of psi solved: decrease mu_R; stationary with a
            //    violation left: infeasible
            let g = self.psi_gradient(mu_r, true);
            let mut compl = 0.0f64;
            for k in 0..self.sl.len() {
                compl = compl.max((self.sl[k] * self.resto_z_l[k] - mu_r).abs());
            }
            for k in 0..self.su.len() {
                compl = compl.max((self.su[k] * self.resto_z_u[k] - mu_r).abs());
            }
            let scale = c_inf.max(1.0);
            // Stationary for the violation with the barrier nearly gone: infeasible.
            if mu_r <= mu_floor && g.max(compl) <= INFEASIBILITY_STATIONARITY * scale {
                return Err(Status::LocallyInfeasible);
            }
            if g.max(compl) <= 10.0 * mu_r * scale && mu_r > mu_floor {
                mu_r = (0.2 * mu_r).min(mu_r.powf(1.5)).max(mu_floor);
            }
            stall = if theta > (1.0 - 1e-6) * theta_old {
                stall + 1
            } else {
                0
            };
            if stall >= STALL_ITERATIONS {
                return Err(Status::LocallyInfeasible);
            }
        }
    }

    /// `mu_R` commensurate with `1/2 ||c||^2` at entry: `mu * 1/2 ||c||^2 / n_bounds`, so
    /// that the barrier term `mu_R sum ln s` is at most a fraction `mu` of the violation
    /// term. An absolute `mu_R` (such as the barrier iteration's `mu`) dwarfs
    /// `1/2 ||c||^2` when the violation is small (entering at `||c||_inf ~ 1e-5` on
    /// Goddard: `||c||^2 ~ 1e-9` vs `mu_R sum ln s ~ 1e-1`), and the Newton step then
    /// centres the bounds at the cost of feasibility (the violation grew to 7e-2 there,
    /// and the restoration ended `LocallyInfeasible`).
    fn initial_restoration_mu(&self) -> f64 {
        let half_c2 = 0.5 * self.c.iter().map(|v| v * v).sum::<f64>();
        let bounds = (self.sl.len() + self.su.len()).max(1) as f64;
        (self.mu.min(1.0) * half_c2 / bounds).max(f64::MIN_POSITIVE)
    }

    /// Bound multipliers centred on the new point, constraint multipliers re-estimated.
    fn leave_restoration(&mut self) {
        self.hess_current = false;
        for k in 0..self.sl.len() {
            self.it.z_l[k] = (self.mu / self.sl[k]).min(1e3);
        }
        for k in 0..self.su.len() {
            self.it.z_u[k] = (self.mu / self.su[k]).min(1e3);
        }
        self.least_squares_multipliers();
        self.last_info = IterationInfo::default();
    }
}
