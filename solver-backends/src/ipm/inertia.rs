//! Inertia correction (Waechter & Biegler 2006, section 3.1, Algorithm IC).
//!
//! The step is a descent direction for the barrier problem only if the KKT matrix has
//! inertia (n, m, 0). Otherwise the Hessian block is shifted by `delta_w I`, growing from
//! the last successful shift; a singular matrix (rank-deficient Jacobian) gets a small
//! `delta_c = dc_bar mu^kappa_c` on the constraint block.

use super::kkt::KktSystem;
use super::linear_solver::{LinearSolverError, SymmetricLinearSolver};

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
        }
    }
}

/// The shifts that gave a factorisation with the right inertia.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Regularization {
    pub delta_w: f64,
    pub delta_c: f64,
    pub factorizations: usize,
}

/// No shift below `delta_w_max` gave the right inertia.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InertiaFailure {
    pub factorizations: usize,
}

/// Remembers the last shift between iterations.
#[derive(Debug, Clone)]
pub struct InertiaCorrector {
    pub settings: InertiaSettings,
    last_delta_w: f64,
}

impl InertiaCorrector {
    pub fn new(settings: InertiaSettings) -> Self {
        Self {
            settings,
            last_delta_w: 0.0,
        }
    }

    pub fn last_delta_w(&self) -> f64 {
        self.last_delta_w
    }

    /// Factorises `kkt` with the smallest shifts of the sequence that give inertia (n, m, 0).
    /// `force_delta_c` asks for the constraint shift from the start (after a solve that
    /// refinement could not make accurate).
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
        let mut delta_c = if force_delta_c { delta_c_singular } else { 0.0 };
        let mut delta_w = min_delta_w;
        let mut shifted = delta_w > 0.0;
        let mut count = 0;
        loop {
            count += 1;
            let outcome = kkt.factor(delta_w, delta_c);
            let singular = match outcome {
                Ok(inertia)
                    if inertia.positive == n && inertia.negative == m && inertia.zero == 0 =>
                {
                    if delta_w > 0.0 {
                        self.last_delta_w = delta_w;
                    }
                    return Ok(Regularization {
                        delta_w,
                        delta_c,
                        factorizations: count,
                    });
                }
                Ok(inertia) => inertia.negative < m || inertia.zero > 0,
                Err(LinearSolverError::Singular) => true,
                Err(_) => {
                    return Err(InertiaFailure {
                        factorizations: count,
                    });
                }
            };
            if singular && delta_c == 0.0 {
                delta_c = delta_c_singular.max(f64::MIN_POSITIVE);
                continue;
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
