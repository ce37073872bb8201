//! Feasibility restoration (Waechter & Biegler 2006, section 3.3), and the infeasibility
//! verdict.
//!
//! When the filter line search cannot find an acceptable step, the iteration minimises
//! the l1 violation instead, with every constraint row split by a slack pair:
//!
//! ```text
//! min  rho sum (p + n) + zeta/2 ||D_R (x - x_R)||^2 - mu_R sum ln(p n) - mu_R sum ln(w - w_l) ...
//! s.t. c(w) - p + n = 0,   p, n > 0
//! ```
//!
//! (`x_R` the point of entry, `D_R = diag(min(1, 1/|x_R|))`, `zeta = sqrt(mu_R)`, Ipopt's
//! `rho = 1000`). The row multipliers `lambda`, the pairs and their multipliers `z_p`,
//! `z_n` are primal-dual iterates, the pairs started at the minimisers of their barrier
//! problem for the entry's `c` (in closed form, the paper's eq. 33); eliminating `dp`,
//! `dn` (and their multipliers) from the Newton system leaves the main KKT matrix with
//! `p / z_p + n / z_n` added to the constraint block's diagonal and `zeta D_R^2` to the
//! Hessian block's ([`super::kkt::KktSystem::set_extra_diagonal`]): the same pattern, so
//! the symbolic factorisation of the barrier iteration is reused. The restoration's own
//! filter on its violation `||c - p + n||_1` and barrier objective judges the trial points
//! (eqs. 18-20 on the restoration problem, reset at every `mu_R`), each with the pairs at
//! their minimisers for the trial's `c` (its rows then met exactly, the merit a smoothed
//! `rho |c|` per row) or, if the filter rejects that, stepped with `x` as Ipopt does. The
//! first alone is an exact l1 penalty, kinked at every row that is met: on the robot
//! with its gripper target out of reach its steps were cut back 8-12 times and it never
//! reached a verdict; the second alone, Ipopt's, ends Waechter and Biegler's example at
//! the infeasible stationary point (-1, 0, 0), as Ipopt does, where the first solves it.
//! The bounds of `w` keep primal-dual multipliers; `mu_R` follows the monotone rule from
//! `max(mu, ||c||_inf)`.
//!
//! The restoration returns to the barrier iteration once a point reduces the violation
//! by `KAPPA_RESTO` and the main filter accepts it. The barrier problem of the
//! restoration solved at `mu_R`'s floor with a violation left is a stationary point of
//! the l1 violation: `LocallyInfeasible`. Iterations that move neither `w` nor `mu_R`
//! count toward a stall limit.

use super::algorithm::{
    Evaluation, GAMMA_PHI, GAMMA_THETA, Ipm, RestorationEntry, RowKind, StepKind,
};
use super::filter::Filter;
use super::inertia::InertiaCorrector;
use super::primal_dual::PrimalDual;
use super::step::{alpha_min, filter_verdict};
use crate::solution::{IterationCallback, IterationInfo, Status};

const KAPPA_RESTO: f64 = 0.9;
const MAX_BACKTRACKS: usize = 40;
/// Iterations in a row that move neither `w` (relative `STALL_STEP`) nor `mu_R`.
const STALL_ITERATIONS: usize = 10;
const STALL_STEP: f64 = 1e-13;
/// Optimality-error scaling s_max (eq. 5), as in the barrier iteration.
const S_MAX: f64 = 100.0;

/// The restoration phase's own vectors, allocated once with the iteration.
pub(super) struct Restoration {
    /// The point of entry and the squared proximity weights `D_R^2`.
    x_r: Vec<f64>,
    d_r2: Vec<f64>,
    /// The slack pairs at their minimisers for the current `c`; the row multipliers and
    /// the pairs' bound multipliers (primal-dual iterates).
    p: Vec<f64>,
    n: Vec<f64>,
    lambda: Vec<f64>,
    z_p: Vec<f64>,
    z_n: Vec<f64>,
    dz_p: Vec<f64>,
    dz_n: Vec<f64>,
    /// The pairs' primal step (recovered from `dlambda`), and the pairs of a trial point.
    dp: Vec<f64>,
    dn: Vec<f64>,
    p_trial: Vec<f64>,
    n_trial: Vec<f64>,
    /// The restoration's own filter on (||c - p + n||_1, phi_R), and its theta_min.
    filter: Filter,
    theta_min: f64,
    /// The diagonals the eliminated pairs and the proximity term add to the KKT matrix.
    diag_x: Vec<f64>,
    diag_c: Vec<f64>,
    /// Bound multipliers of `w`.
    z_l: Vec<f64>,
    z_u: Vec<f64>,
    /// Inertia correction of the restoration's matrices, apart from the barrier
    /// iteration's memory of its shifts.
    inertia: InertiaCorrector,
    /// Violation at the last entry, and how many entries in a row found it not reduced
    /// (each halves the violation the restoration must reach).
    last_theta: f64,
    strictness: i32,
    /// Entered from a point that meets the acceptable tolerances: the iteration by which
    /// the restoration must have returned, else the solve ends `acceptable` there.
    give_up_at: Option<usize>,
}

/// An acceptable point the restoration left, to return to if it does not come back.
struct AcceptablePoint {
    it: PrimalDual,
    cur: Evaluation,
    c: Vec<f64>,
    sl: Vec<f64>,
    su: Vec<f64>,
}

impl Restoration {
    pub fn new(
        n: usize,
        m: usize,
        n_lower: usize,
        n_upper: usize,
        inertia: InertiaCorrector,
    ) -> Self {
        Self {
            x_r: vec![0.0; n],
            d_r2: vec![0.0; n],
            p: vec![0.0; m],
            n: vec![0.0; m],
            lambda: vec![0.0; m],
            z_p: vec![0.0; m],
            z_n: vec![0.0; m],
            dz_p: vec![0.0; m],
            dz_n: vec![0.0; m],
            dp: vec![0.0; m],
            dn: vec![0.0; m],
            p_trial: vec![0.0; m],
            n_trial: vec![0.0; m],
            filter: Filter::new(256),
            theta_min: 0.0,
            diag_x: vec![0.0; n],
            diag_c: vec![0.0; m],
            z_l: vec![0.0; n_lower],
            z_u: vec![0.0; n_upper],
            inertia,
            last_theta: f64::INFINITY,
            strictness: 0,
            give_up_at: None,
        }
    }
}

/// The minimiser `n` of `rho (p + n) - mu ln p - mu ln n` subject to `p - n = c` (the
/// pair is `(slack_pair(-c), slack_pair(c))`), written without cancellation.
fn slack_pair(c: f64, rho: f64, mu: f64) -> f64 {
    let a = (mu - rho * c) / (2.0 * rho);
    let b = mu * c / (2.0 * rho);
    let root = (a * a + b).max(0.0).sqrt();
    let v = if a < 0.0 { b / (root - a) } else { a + root };
    v.max(f64::MIN_POSITIVE)
}

impl Ipm<'_> {
    /// The restoration problem's barrier objective at `x` with pairs `p`, `n` and bound
    /// slacks `sl`, `su`.
    fn restoration_phi(
        &self,
        x: &[f64],
        p: &[f64],
        n: &[f64],
        sl: &[f64],
        su: &[f64],
        mu_r: f64,
    ) -> f64 {
        let rho = self.opt.resto_penalty_parameter;
        let zeta = self.opt.resto_proximity_weight * mu_r.sqrt();
        let pairs: f64 = p
            .iter()
            .zip(n)
            .map(|(&p, &n)| rho * (p + n) - mu_r * (p.ln() + n.ln()))
            .sum();
        let proximity: f64 = x
            .iter()
            .zip(&self.resto.x_r)
            .zip(&self.resto.d_r2)
            .map(|((x, xr), d2)| d2 * (x - xr) * (x - xr))
            .sum();
        pairs + 0.5 * zeta * proximity - mu_r * sl.iter().chain(su).map(|v| v.ln()).sum::<f64>()
    }

    /// `sum |c - p + n|`: the restoration problem's own violation.
    fn restoration_theta(c: &[f64], p: &[f64], n: &[f64]) -> f64 {
        c.iter()
            .zip(p.iter().zip(n))
            .map(|(c, (p, n))| (c - p + n).abs())
            .sum()
    }

    /// Empties the restoration's filter (at its start and at every new `mu_R`), with
    /// limits from the current violation of its rows (eq. 21).
    fn restoration_filter_reset(&mut self) {
        let theta = Self::restoration_theta(&self.evals.c, &self.resto.p, &self.resto.n);
        self.resto.filter.reset(1e4 * theta.max(1.0));
        self.resto.theta_min = 1e-4 * theta.max(1.0);
    }

    /// `grad phi_R . d` along the step (with the pairs' steps `dp`, `dn`).
    fn restoration_slope(&self, mu_r: f64) -> f64 {
        let rho = self.opt.resto_penalty_parameter;
        let zeta = self.opt.resto_proximity_weight * mu_r.sqrt();
        let r = &self.resto;
        let d = &self.vars.step;
        let mut slope: f64 = (0..self.shape.n)
            .map(|i| zeta * r.d_r2[i] * (self.vars.it.x[i] - r.x_r[i]) * d.x[i])
            .sum();
        for i in 0..self.shape.m {
            slope += (rho - mu_r / r.p[i]) * r.dp[i] + (rho - mu_r / r.n[i]) * r.dn[i];
        }
        for (k, &i) in self.shape.lower.iter().enumerate() {
            slope -= mu_r * d.w(i) / self.evals.sl[k];
        }
        for (k, &i) in self.shape.upper.iter().enumerate() {
            slope += mu_r * d.w(i) / self.evals.su[k];
        }
        slope
    }

    /// The pairs' multiplier steps (`dz_p`, `dz_n`, from `dp`, `dn`) and the dual step
    /// length: the fraction to the boundary of those and of the bound multipliers.
    fn restoration_dual_steps(&mut self, tau: f64, mu_r: f64) -> f64 {
        let mut alpha_z = 1.0f64;
        for k in 0..self.evals.sl.len() {
            if self.vars.step.z_l[k] < 0.0 {
                alpha_z = alpha_z.min(-tau * self.resto.z_l[k] / self.vars.step.z_l[k]);
            }
        }
        for k in 0..self.evals.su.len() {
            if self.vars.step.z_u[k] < 0.0 {
                alpha_z = alpha_z.min(-tau * self.resto.z_u[k] / self.vars.step.z_u[k]);
            }
        }
        let r = &mut self.resto;
        for i in 0..self.shape.m {
            let (p, n, zp, zn) = (r.p[i], r.n[i], r.z_p[i], r.z_n[i]);
            let dzp = mu_r / p - zp - zp / p * r.dp[i];
            let dzn = mu_r / n - zn - zn / n * r.dn[i];
            if dzp < 0.0 {
                alpha_z = alpha_z.min(-tau * zp / dzp);
            }
            if dzn < 0.0 {
                alpha_z = alpha_z.min(-tau * zn / dzn);
            }
            r.dz_p[i] = dzp;
            r.dz_n[i] = dzn;
        }
        alpha_z
    }

    /// The pairs at their minimisers for the current `c` and `mu_R`.
    fn restoration_pairs(&mut self, mu_r: f64) {
        let rho = self.opt.resto_penalty_parameter;
        let r = &mut self.resto;
        for (i, &c) in self.evals.c.iter().enumerate() {
            r.p[i] = slack_pair(-c, rho, mu_r);
            r.n[i] = slack_pair(c, rho, mu_r);
        }
    }

    /// The diagonals that the eliminated pairs (`p / z_p + n / z_n` on the constraint
    /// block) and the proximity term (`zeta D_R^2`) add to the KKT matrix.
    fn restoration_diagonals(&mut self, mu_r: f64) {
        let zeta = self.opt.resto_proximity_weight * mu_r.sqrt();
        let r = &mut self.resto;
        for i in 0..self.shape.m {
            r.diag_c[i] = r.p[i] / r.z_p[i] + r.n[i] / r.z_n[i];
        }
        for (d, &d2) in r.diag_x.iter_mut().zip(&r.d_r2) {
            *d = zeta * d2;
        }
    }

    /// `residual_w = A' lambda [+ zeta D_R^2 (x - x_R)] - z_l + z_u` at the restoration's
    /// iterates; returns its max-norm.
    fn restoration_gradient(&mut self, mu_r: f64, proximity: bool) -> f64 {
        let n = self.shape.n;
        let zeta = self.opt.resto_proximity_weight * mu_r.sqrt();
        let r = &self.resto;
        self.work.residual_w.fill(0.0);
        for (k, &(row, col)) in self.prob.jac_structure.iter().enumerate() {
            self.work.residual_w[col] += self.evals.cur.jac[k] * r.lambda[row];
        }
        for (k, &row) in self.shape.slack_rows.iter().enumerate() {
            self.work.residual_w[n + k] = -r.lambda[row];
        }
        if proximity {
            for i in 0..n {
                self.work.residual_w[i] += zeta * r.d_r2[i] * (self.vars.it.x[i] - r.x_r[i]);
            }
        }
        for (k, &i) in self.shape.lower.iter().enumerate() {
            self.work.residual_w[i] -= r.z_l[k];
        }
        for (k, &i) in self.shape.upper.iter().enumerate() {
            self.work.residual_w[i] += r.z_u[k];
        }
        self.work
            .residual_w
            .iter()
            .fold(0.0f64, |a, v| a.max(v.abs()))
    }

    /// The restoration problem's optimality error at `mu_R` (eq. 5's scaling), and the
    /// same without the proximity term (the stationarity of the l1 violation).
    fn restoration_errors(&mut self, mu_r: f64) -> (f64, f64) {
        let rho = self.opt.resto_penalty_parameter;
        let r = &self.resto;
        let mut compl = 0.0f64;
        for k in 0..self.evals.sl.len() {
            compl = compl.max((self.evals.sl[k] * r.z_l[k] - mu_r).abs());
        }
        for k in 0..self.evals.su.len() {
            compl = compl.max((self.evals.su[k] * r.z_u[k] - mu_r).abs());
        }
        let mut dual_pairs = 0.0f64;
        let mut primal = 0.0f64;
        for i in 0..self.shape.m {
            primal = primal.max((self.evals.c[i] - r.p[i] + r.n[i]).abs());
            compl = compl
                .max((r.p[i] * r.z_p[i] - mu_r).abs())
                .max((r.n[i] * r.z_n[i] - mu_r).abs());
            dual_pairs = dual_pairs
                .max((rho - r.lambda[i] - r.z_p[i]).abs())
                .max((rho + r.lambda[i] - r.z_n[i]).abs());
        }
        let z1: f64 = r
            .z_l
            .iter()
            .chain(&r.z_u)
            .chain(&r.z_p)
            .chain(&r.z_n)
            .map(|v| v.abs())
            .sum();
        let l1: f64 = r.lambda.iter().map(|v| v.abs()).sum();
        let nz = (r.z_l.len() + r.z_u.len() + 2 * self.shape.m) as f64;
        let s_d = S_MAX.max((l1 + z1) / (self.shape.m as f64 + nz).max(1.0)) / S_MAX;
        let s_c = S_MAX.max(z1 / nz.max(1.0)) / S_MAX;
        let dual = self.restoration_gradient(mu_r, true).max(dual_pairs);
        let dual_l1 = self.restoration_gradient(mu_r, false).max(dual_pairs);
        (
            (dual / s_d).max(compl / s_c).max(primal),
            (dual_l1 / s_d).max(compl / s_c).max(primal),
        )
    }

    /// The one entry to the restoration phase from the barrier iteration, for the reason
    /// `entry`. `Ok` when the barrier iteration can go on; otherwise the final status.
    /// After a failed line search or a crawl the iterate joins the filter first, so that
    /// the restoration must leave it behind (Waechter & Biegler 2006, section 3.3). A
    /// point that meets the constraints is never called infeasible: a restoration that
    /// cannot improve on it ends as a stall (or acceptable); a line search that ended on a
    /// point that could not be evaluated turns an infeasibility verdict into that error.
    pub fn restore(
        &mut self,
        callback: &mut Option<&mut IterationCallback<'_>>,
        entry: RestorationEntry,
    ) -> Result<(), Status> {
        let eval_error = entry == (RestorationEntry::LineSearchFailed { eval_error: true });
        if entry != RestorationEntry::NoStep {
            let theta_k = Self::theta(&self.evals.c);
            let phi_k = self.barrier_function(
                self.evals.cur.f,
                &self.evals.sl,
                &self.evals.su,
                self.barrier.mu(),
            );
            self.filter.add(theta_k, phi_k, GAMMA_THETA, GAMMA_PHI);
        }
        // From a point that meets the acceptable tolerances the restoration gets
        // `acceptable_iter` iterations to come back; if it does not, or fails, the solve
        // ends `acceptable` at that point, as good as the arithmetic allowed (at tol 1e-15
        // the hover of the hard set walked 2,976 restoration iterations away from its
        // optimum, to max_iterations). Ipopt ends there at once, but a quick restoration
        // can still reach `optimal` (the hard set's badly_scaled, in one step).
        let acceptable = (entry != RestorationEntry::NoStep
            && self.opt.acceptable_iter > 0
            && self.stalled_status() == Status::Acceptable)
            .then(|| AcceptablePoint {
                it: self.vars.it.clone(),
                cur: self.evals.cur.clone(),
                c: self.evals.c.clone(),
                sl: self.evals.sl.clone(),
                su: self.evals.su.clone(),
            });
        self.resto.give_up_at = acceptable
            .as_ref()
            .map(|_| self.info.iter + self.opt.acceptable_iter);
        let outcome = self.restoration(callback);
        self.resto.give_up_at = None;
        self.kkt.clear_extra_diagonal();
        self.watchdog.reset();
        if let (Err(status), Some(point)) = (outcome, acceptable) {
            self.vars.it = point.it;
            self.evals.cur = point.cur;
            self.evals.c = point.c;
            self.evals.sl = point.sl;
            self.evals.su = point.su;
            self.evals.hess_current = false;
            return Err(match status {
                Status::MaxIterations | Status::TimeLimit | Status::UserStop => status,
                _ => Status::Acceptable,
            });
        }
        match outcome {
            Ok(()) => {
                self.leave_restoration();
                self.barrier.leave_free_mode();
                self.info.tiny_step_flag = false;
                self.info.stalled_iterations = 0;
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
        self.evals.hess_current = false;
        let theta_start = Self::theta(&self.evals.c);
        // Entering again without the violation having dropped since the last entry: the
        // barrier iteration undid the restoration's work, so ask it for more this time.
        if theta_start > KAPPA_RESTO * self.resto.last_theta {
            self.resto.strictness = (self.resto.strictness + 1).min(8);
        } else {
            self.resto.strictness = 0;
        }
        self.resto.last_theta = theta_start;
        let required = KAPPA_RESTO * 0.5f64.powi(self.resto.strictness);
        let feasible_enough = 1e-2 * self.opt.tol.max(1e-14);
        let mu_floor = (0.1 * self.opt.tol).max(self.opt.mu_min());
        let c_inf0 = self.evals.c.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        // Ipopt's start (capped: a violation of 1e6 would otherwise make the barrier
        // terms dwarf the penalty's)
        let mut mu_r = self.barrier.mu().max(c_inf0).min(1e3);
        let rho = self.opt.resto_penalty_parameter;
        let ks = self.opt.kappa_sigma;
        self.resto.x_r.copy_from_slice(&self.vars.it.x);
        for (d, x) in self.resto.d_r2.iter_mut().zip(&self.vars.it.x) {
            *d = (1.0 / x.abs().max(1.0)).powi(2);
        }
        for k in 0..self.evals.sl.len() {
            let s = self.evals.sl[k];
            self.resto.z_l[k] = self.vars.it.z_l[k]
                .min(rho)
                .clamp(mu_r / (ks * s), ks * mu_r / s);
        }
        for k in 0..self.evals.su.len() {
            let s = self.evals.su[k];
            self.resto.z_u[k] = self.vars.it.z_u[k]
                .min(rho)
                .clamp(mu_r / (ks * s), ks * mu_r / s);
        }
        // the pairs at their minimisers, with the multipliers that make them so
        self.restoration_pairs(mu_r);
        for i in 0..self.shape.m {
            let r = &mut self.resto;
            r.z_p[i] = mu_r / r.p[i];
            r.z_n[i] = mu_r / r.n[i];
            r.lambda[i] = 0.5 * (r.z_n[i] - r.z_p[i]);
        }
        self.restoration_filter_reset();
        let mut stall = 0;
        loop {
            if self.info.iter >= self.opt.max_iter {
                return Err(Status::MaxIterations);
            }
            if self.resto.give_up_at.is_some_and(|k| self.info.iter >= k) {
                return Err(Status::Stalled);
            }
            if self.time_exceeded() {
                return Err(Status::TimeLimit);
            }
            // -- the Newton system: the Hessian of the Lagrangian of the restoration
            //    problem is that of the constraints at lambda_R (the objective's is zero),
            //    the eliminated pairs and the proximity term add diagonals
            self.restoration_diagonals(mu_r);
            let exact = self
                .prob
                .hessian(
                    &self.vars.it.x,
                    0.0,
                    &self.resto.lambda,
                    &mut self.evals.hess,
                )
                .is_ok();
            let hessian = if exact {
                &self.evals.hess
            } else {
                &self.work.zero_hess
            };
            self.kkt.set_point(
                hessian,
                &self.evals.cur.jac,
                &self.evals.sl,
                &self.evals.su,
                &self.resto.z_l,
                &self.resto.z_u,
            );
            self.kkt
                .set_extra_diagonal(&self.resto.diag_x, &self.resto.diag_c);
            let mut force_delta_c = false;
            let mut min_dw = 0.0;
            let mut solved = false;
            for _ in 0..4 {
                let Ok(reg) = self
                    .resto
                    .inertia
                    .factor(&mut self.kkt, mu_r, force_delta_c, min_dw)
                else {
                    return Err(Status::NumericalError);
                };
                self.restoration_rhs(mu_r);
                let Ok(report) = self.kkt.solve(&self.work.rhs, &mut self.vars.step) else {
                    return Err(Status::NumericalError);
                };
                if reg.solve_is_accurate(
                    &report,
                    self.opt.residual_ratio_singular,
                    self.opt.residual_ratio_max,
                ) && self.vars.step.is_finite()
                {
                    solved = true;
                    break;
                }
                if reg.pivot_shift > 0.0
                    && self
                        .resto
                        .inertia
                        .settle_pivot_shift(
                            &mut self.kkt,
                            &reg,
                            &report,
                            &self.work.rhs,
                            &mut self.vars.step,
                            self.opt.residual_ratio_max,
                        )
                        .is_some()
                {
                    solved = true;
                    break;
                }
                force_delta_c = true;
                min_dw = reg.delta_w.max(1e-8) * 10.0;
            }
            if !solved && !self.vars.step.is_finite() {
                return Err(Status::NumericalError);
            }
            let delta_w = self.resto.inertia.last_delta_w();
            let tau = self.opt.tau_min.max(1.0 - mu_r);
            // -- the pairs' steps, and how far the step may go
            let (alpha_max, _) = self.fraction_to_boundary(&self.vars.step, tau);
            let mut alpha_pairs = alpha_max;
            for i in 0..self.shape.m {
                let r = &mut self.resto;
                let (p, n, zp, zn, l) = (r.p[i], r.n[i], r.z_p[i], r.z_n[i], r.lambda[i]);
                let dl = self.vars.step.lambda[i];
                r.dp[i] = (dl + l - rho + mu_r / p) * p / zp;
                r.dn[i] = (-dl - l - rho + mu_r / n) * n / zn;
                if r.dp[i] < 0.0 {
                    alpha_pairs = alpha_pairs.min(-tau * p / r.dp[i]);
                }
                if r.dn[i] < 0.0 {
                    alpha_pairs = alpha_pairs.min(-tau * n / r.dn[i]);
                }
            }
            let alpha_z = self.restoration_dual_steps(tau, mu_r);
            // -- the filter line search on (theta_R, phi_R) (section 2.3, on the
            //    restoration problem)
            let theta_k = Self::restoration_theta(&self.evals.c, &self.resto.p, &self.resto.n);
            let phi_k = self.restoration_phi(
                &self.vars.it.x,
                &self.resto.p,
                &self.resto.n,
                &self.evals.sl,
                &self.evals.su,
                mu_r,
            );
            let slope = self.restoration_slope(mu_r);
            let alpha_min = alpha_min(theta_k, slope, true);
            let mut alpha = alpha_max;
            let mut accepted = None;
            let mut eval_failures = 0;
            let mut trial_p = std::mem::take(&mut self.resto.p_trial);
            let mut trial_n = std::mem::take(&mut self.resto.n_trial);
            for trial in 1..=MAX_BACKTRACKS {
                if alpha < alpha_min && trial > 1 {
                    break;
                }
                self.set_trial(false, alpha, 0.0);
                match self.evaluate_trial(self.barrier.mu()) {
                    Ok(Some(_)) => {
                        // The pairs stepped with x (within their fraction to the
                        // boundary), else at their minimisers for the trial's c (its rows
                        // then met exactly): the first the filter takes.
                        let mut verdict = None;
                        for stepped in [false, true] {
                            if stepped && alpha > alpha_pairs {
                                continue;
                            }
                            for i in 0..self.shape.m {
                                let r = &self.resto;
                                let c = self.evals.c_trial[i];
                                (trial_p[i], trial_n[i]) = if stepped {
                                    (r.p[i] + alpha * r.dp[i], r.n[i] + alpha * r.dn[i])
                                } else {
                                    (slack_pair(-c, rho, mu_r), slack_pair(c, rho, mu_r))
                                };
                            }
                            let theta_t =
                                Self::restoration_theta(&self.evals.c_trial, &trial_p, &trial_n);
                            let phi_t = self.restoration_phi(
                                &self.vars.trial.x,
                                &trial_p,
                                &trial_n,
                                &self.evals.sl_t,
                                &self.evals.su_t,
                                mu_r,
                            );
                            verdict = filter_verdict(
                                &self.resto.filter,
                                self.resto.theta_min,
                                (theta_t, phi_t),
                                (theta_k, phi_k, slope),
                                alpha,
                            );
                            if verdict.is_some() {
                                break;
                            }
                        }
                        if let Some(kind) = verdict
                            && self.finish_trial(false)
                        {
                            if kind == StepKind::Filter {
                                self.resto
                                    .filter
                                    .add(theta_k, phi_k, GAMMA_THETA, GAMMA_PHI);
                            }
                            accepted = Some(trial);
                            break;
                        }
                    }
                    Ok(None) => {}
                    Err(_) => eval_failures += 1,
                }
                alpha *= 0.5;
            }
            if accepted.is_some() {
                std::mem::swap(&mut self.resto.p, &mut trial_p);
                std::mem::swap(&mut self.resto.n, &mut trial_n);
            }
            self.resto.p_trial = trial_p;
            self.resto.n_trial = trial_n;
            let Some(trials) = accepted else {
                if eval_failures > 0 && eval_failures * 2 >= MAX_BACKTRACKS {
                    return Err(Status::EvaluationError);
                }
                let c_inf = self.evals.c.iter().fold(0.0f64, |a, v| a.max(v.abs()));
                return Err(if c_inf <= feasible_enough {
                    Status::NumericalError
                } else {
                    Status::LocallyInfeasible
                });
            };
            // -- take the step (the barrier iteration's multipliers untouched)
            let x_max = self.vars.it.x.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            let moved = alpha * self.vars.step.primal_norm_inf() > STALL_STEP * (1.0 + x_max);
            std::mem::swap(&mut self.vars.it.x, &mut self.vars.trial.x);
            std::mem::swap(&mut self.vars.it.s, &mut self.vars.trial.s);
            std::mem::swap(&mut self.evals.cur, &mut self.evals.tr);
            std::mem::swap(&mut self.evals.c, &mut self.evals.c_trial);
            std::mem::swap(&mut self.evals.sl, &mut self.evals.sl_t);
            std::mem::swap(&mut self.evals.su, &mut self.evals.su_t);
            for k in 0..self.evals.sl.len() {
                let z = self.resto.z_l[k] + alpha_z * self.vars.step.z_l[k];
                let s = self.evals.sl[k];
                self.resto.z_l[k] = z.clamp(mu_r / (ks * s), ks * mu_r / s);
            }
            for k in 0..self.evals.su.len() {
                let z = self.resto.z_u[k] + alpha_z * self.vars.step.z_u[k];
                let s = self.evals.su[k];
                self.resto.z_u[k] = z.clamp(mu_r / (ks * s), ks * mu_r / s);
            }
            for i in 0..self.shape.m {
                let r = &mut self.resto;
                r.lambda[i] += alpha * self.vars.step.lambda[i];
                let zp = r.z_p[i] + alpha_z * r.dz_p[i];
                let zn = r.z_n[i] + alpha_z * r.dz_n[i];
                r.z_p[i] = zp.clamp(mu_r / (ks * r.p[i]), ks * mu_r / r.p[i]);
                r.z_n[i] = zn.clamp(mu_r / (ks * r.n[i]), ks * mu_r / r.n[i]);
            }
            self.info.iter += 1;
            let theta = Self::theta(&self.evals.c);
            let c_inf = self.evals.c.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            let (error, error_l1) = self.restoration_errors(mu_r);
            let info = IterationInfo {
                iteration: self.info.iter,
                objective: self.evals.cur.f / self.prob.obj_scale,
                inf_pr: c_inf,
                inf_du: error_l1,
                mu: mu_r,
                step_norm: self.vars.step.primal_norm_inf(),
                regularization: delta_w,
                alpha_primal: alpha,
                alpha_dual: alpha_z,
                line_search_trials: trials,
                restoration: true,
            };
            self.print_row(&info, RowKind::Restoration);
            if let Some(cb) = callback.as_deref_mut()
                && !cb(&info)
            {
                return Err(Status::UserStop);
            }
            // -- back to the barrier iteration?
            let phi = self.barrier_function(
                self.evals.cur.f,
                &self.evals.sl,
                &self.evals.su,
                self.barrier.mu(),
            );
            let filter_ok = theta <= required * theta_start && self.filter.accepts(theta, phi);
            if filter_ok || c_inf <= feasible_enough {
                if !filter_ok {
                    self.filter.reset(self.theta_max);
                }
                return Ok(());
            }
            // -- the restoration's barrier problem solved at the floor of mu_R with a
            //    violation left: a stationary point of the l1 violation
            let solved_at = self.opt.barrier_tol_factor * mu_r;
            if mu_r <= mu_floor && error <= solved_at.max(self.opt.tol) {
                return Err(Status::LocallyInfeasible);
            }
            let mut mu_changed = false;
            if error <= solved_at && mu_r > mu_floor {
                mu_r = (self.opt.mu_linear_decrease_factor * mu_r)
                    .min(mu_r.powf(self.opt.mu_superlinear_decrease_power))
                    .max(mu_floor);
                mu_changed = true;
                self.restoration_filter_reset();
            }
            stall = if moved || mu_changed { 0 } else { stall + 1 };
            if stall >= STALL_ITERATIONS {
                return Err(if error_l1 <= 1e-4 {
                    Status::LocallyInfeasible
                } else {
                    Status::Stalled
                });
            }
        }
    }

    /// The right-hand side of the restoration's Newton system, the pairs eliminated (their
    /// rows' residual `c - p + n` in the constraint part).
    fn restoration_rhs(&mut self, mu_r: f64) {
        self.restoration_gradient(mu_r, true);
        let n = self.shape.n;
        self.work.rhs.fill(0.0);
        for i in 0..n {
            self.work.rhs.x[i] = -self.work.residual_w[i];
        }
        for k in 0..self.shape.slack_rows.len() {
            self.work.rhs.s[k] = -self.work.residual_w[n + k];
        }
        let rho = self.opt.resto_penalty_parameter;
        let r = &self.resto;
        for i in 0..self.shape.m {
            let (p, n, l) = (r.p[i], r.n[i], r.lambda[i]);
            let residual = self.evals.c[i] - p + n;
            self.work.rhs.lambda[i] = -residual
                + (l - rho + mu_r / p) * p / r.z_p[i]
                + (l + rho - mu_r / n) * n / r.z_n[i];
        }
        for k in 0..self.evals.sl.len() {
            self.work.rhs.z_l[k] = mu_r - self.evals.sl[k] * self.resto.z_l[k];
        }
        for k in 0..self.evals.su.len() {
            self.work.rhs.z_u[k] = mu_r - self.evals.su[k] * self.resto.z_u[k];
        }
    }

    /// Bound multipliers centred on the new point, constraint multipliers re-estimated.
    fn leave_restoration(&mut self) {
        self.evals.hess_current = false;
        for k in 0..self.evals.sl.len() {
            self.vars.it.z_l[k] = (self.barrier.mu() / self.evals.sl[k]).min(1e3);
        }
        for k in 0..self.evals.su.len() {
            self.vars.it.z_u[k] = (self.barrier.mu() / self.evals.su[k]).min(1e3);
        }
        self.least_squares_multipliers();
        self.info.last_info = IterationInfo::default();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `rho (p + n) - mu ln(p n)` of one row at its pair.
    fn row_penalty(c: f64, rho: f64, mu: f64) -> f64 {
        let (p, n) = (slack_pair(-c, rho, mu), slack_pair(c, rho, mu));
        rho * (p + n) - mu * (p.ln() + n.ln())
    }

    /// The pair minimises the row's barrier problem: `p - n = c`, and the multiplier
    /// `rho - mu / p = mu / n - rho` (both stationarity conditions hold), for violations
    /// from far below to far above `mu / rho`.
    #[test]
    fn slack_pairs_solve_the_row_problem() {
        let (rho, mu) = (1e3, 1e-2);
        for c in [-1e4, -3.0, -1e-5, 0.0, 1e-9, 2e-5, 0.7, 1e6] {
            let (p, n) = (slack_pair(-c, rho, mu), slack_pair(c, rho, mu));
            assert!(p > 0.0 && n > 0.0);
            assert!(
                ((p - n) - c).abs() <= 1e-12 * c.abs().max(mu / rho),
                "c {c}: p {p} n {n}"
            );
            let (l_p, l_n) = (rho - mu / p, mu / n - rho);
            assert!((l_p - l_n).abs() <= 1e-8 * rho, "c {c}: {l_p} vs {l_n}");
            assert!(l_p.abs() < rho);
            // h'(c) = lambda, by central differences of the row penalty
            let e = 1e-6 * c.abs().max(1e-3);
            let fd = (row_penalty(c + e, rho, mu) - row_penalty(c - e, rho, mu)) / (2.0 * e);
            assert!((fd - l_p).abs() <= 1e-5 * rho, "c {c}: fd {fd} vs {l_p}");
        }
    }
}
