//! The barrier parameter: the monotone Fiacco-McCormick rule (Waechter & Biegler 2006,
//! eq. 7) and the adaptive mode of Nocedal, Waechter & Waltz (2009): Mehrotra's probing
//! oracle in free mode, a KKT-error test that falls back to monotone (fixed) mode.

use super::algorithm::Ipm;

impl Ipm<'_> {
    /// Decreases mu while the barrier problem counts as solved; `tiny_step` (the last step
    /// was below rounding level) counts as solving it once. Returns whether mu changed.
    pub(super) fn monotone_update(&mut self, tiny_step: bool) -> bool {
        let tol = self.opt.tol;
        let mut decreased = false;
        loop {
            let e = self.errors(self.mu).overall();
            let solved = e <= self.opt.barrier_tol_factor * self.mu || (tiny_step && !decreased);
            if !solved || self.mu <= (tol / 10.0).max(self.opt.mu_min) {
                break;
            }
            decreased = true;
            let new_mu = (tol / 10.0).max(self.opt.mu_min).max(
                (self.opt.mu_linear_decrease_factor * self.mu)
                    .min(self.mu.powf(self.opt.mu_superlinear_decrease_power)),
            );
            self.mu = new_mu;
            self.filter.reset(self.theta_max);
        }
        decreased
    }

    /// A scalar KKT error for the adaptive globalisation (barrier-free, squared).
    pub(super) fn kkt_error(&mut self) -> f64 {
        self.lagrangian_gradient();
        let d = self.residual_w.iter().map(|v| v * v).sum::<f64>();
        let p = self.c.iter().map(|v| v * v).sum::<f64>();
        let c = self
            .sl
            .iter()
            .zip(&self.it.z_l)
            .map(|(s, z)| (s * z).powi(2))
            .sum::<f64>()
            + self
                .su
                .iter()
                .zip(&self.it.z_u)
                .map(|(s, z)| (s * z).powi(2))
                .sum::<f64>();
        (d + p + c).sqrt()
    }

    pub(super) fn kkt_sufficient_progress(&self, value: f64) -> bool {
        if self.kkt_refs.is_empty() {
            return true;
        }
        let max_ref = self.kkt_refs.iter().fold(0.0f64, |a, &b| a.max(b));
        value <= self.opt.adaptive_mu_kkterror_red_fact * max_ref
    }

    pub(super) fn remember_kkt(&mut self, value: f64) {
        let cap = self.opt.adaptive_mu_kkterror_red_iters.max(1);
        if self.kkt_refs.len() == cap {
            self.kkt_refs.remove(0);
        }
        self.kkt_refs.push(value);
    }

    /// Mehrotra's probing oracle: the affine-scaling step (mu = 0) predicts the
    /// complementarity reachable; mu = sigma * avg with sigma = (mu_aff / avg)^3.
    pub(super) fn probing_mu(&mut self) -> Option<f64> {
        let avg = self.average_complementarity();
        if avg <= 0.0 {
            return None;
        }
        self.build_rhs(0.0);
        if !self.solve_step(self.mu) {
            return None;
        }
        let (ap, ad) = self.fraction_to_boundary(&self.step, 1.0);
        let mut sum = 0.0;
        for (k, &i) in self.lower.iter().enumerate() {
            sum += (self.sl[k] + ap * self.step.w(i)) * (self.it.z_l[k] + ad * self.step.z_l[k]);
        }
        for (k, &i) in self.upper.iter().enumerate() {
            sum += (self.su[k] - ap * self.step.w(i)) * (self.it.z_u[k] + ad * self.step.z_u[k]);
        }
        let nb = (self.sl.len() + self.su.len()) as f64;
        let mu_aff = (sum / nb).max(0.0);
        let sigma = (mu_aff / avg).powi(3).min(100.0);
        Some(sigma * avg)
    }
}
