//! The watchdog (Chamberlain et al. 1982; Ipopt's `watchdog_shortened_iter_trigger`).
//!
//! A filter line search that cuts every step (the nonlinearity makes each full step raise
//! the violation first) can crawl for dozens of iterations at steps of 1/64. After
//! `trigger` shortened iterations in a row the watchdog remembers the current point and
//! takes full steps unchecked, for at most `trial_max` iterations; the first one that is
//! acceptable against the remembered point ends it. If none is, the iteration returns to
//! the remembered point and backtracks along its step as usual (its first, full trial
//! skipped: it was tried). The barrier parameter changing, a restoration or a tiny step
//! end a watchdog run.

use super::algorithm::Evaluation;
use super::primal_dual::PrimalDual;

/// The line-search reference of a point: violation, barrier function, and its slope
/// along the step.
#[derive(Debug, Clone, Copy)]
pub(super) struct Reference {
    pub theta: f64,
    pub phi: f64,
    pub slope: f64,
}

/// What the watchdog decides for this iteration's line search.
pub(super) enum Watch {
    /// Search as usual.
    Off,
    /// In a watchdog run: try the full step against `reference`.
    Trial {
        reference: Reference,
        alpha_test: f64,
    },
}

/// The point a run started from: the iterate, its evaluation, violation, bound slacks,
/// Hessian and step.
pub(super) struct StoredPoint {
    pub point: PrimalDual,
    pub eval: Evaluation,
    pub c: Vec<f64>,
    pub sl: Vec<f64>,
    pub su: Vec<f64>,
    pub hess: Vec<f64>,
    pub step: PrimalDual,
}

/// The remembered point and the counters.
pub(super) struct Watchdog {
    trigger: usize,
    trial_max: usize,
    /// Iterations in a row whose first trial point was rejected.
    pub shortened: usize,
    active: bool,
    trials: usize,
    /// mu at the last line search: a change ends the run.
    mu_seen: f64,
    pub stored: StoredPoint,
    reference: Reference,
    /// The remembered point's largest step (fraction to the boundary), with which the
    /// sufficient-decrease tests of the run are made.
    alpha_test: f64,
}

impl Watchdog {
    /// `trigger` 0 turns the watchdog off. `stored` has the shapes of the iteration's
    /// own vectors, so that a run does not allocate.
    pub fn new(trigger: usize, trial_max: usize, stored: StoredPoint) -> Self {
        Self {
            trigger,
            trial_max,
            shortened: 0,
            active: false,
            trials: 0,
            mu_seen: f64::NAN,
            stored,
            reference: Reference {
                theta: 0.0,
                phi: 0.0,
                slope: 0.0,
            },
            alpha_test: 1.0,
        }
    }

    /// Ends a run and clears the counter (after a restoration, or when mu changed).
    pub fn reset(&mut self) {
        self.active = false;
        self.shortened = 0;
    }

    pub fn active(&self) -> bool {
        self.active
    }

    /// Called at the start of each line search with the current mu: ends a run when mu
    /// changed, and says whether a run should start now (the caller then stores the
    /// point and calls [`Self::started`]).
    pub fn should_start(&mut self, mu: f64, tiny: bool) -> bool {
        if mu != self.mu_seen {
            self.reset();
            self.mu_seen = mu;
        }
        self.trigger > 0 && !self.active && !tiny && self.shortened >= self.trigger
    }

    /// The point is stored; the run begins.
    pub fn started(&mut self, reference: Reference, alpha_test: f64) {
        self.active = true;
        self.trials = 0;
        self.reference = reference;
        self.alpha_test = alpha_test;
    }

    pub fn watch(&self) -> Watch {
        if self.active {
            Watch::Trial {
                reference: self.reference,
                alpha_test: self.alpha_test,
            }
        } else {
            Watch::Off
        }
    }

    /// A trial of the run was acceptable: the run succeeded.
    pub fn succeeded(&mut self) {
        self.active = false;
    }

    /// A trial of the run was not acceptable. True: take it unchecked and go on; false:
    /// the run has failed (too many trials, or `eval_error`), return to the point.
    pub fn rejected(&mut self, eval_error: bool) -> bool {
        self.trials += 1;
        !eval_error && self.trials <= self.trial_max
    }

    /// The run failed and the iteration is back at the stored point.
    pub fn stopped(&mut self) {
        self.active = false;
        self.shortened = 0;
    }

    /// Counts the line search just finished: `first_trial` if its first trial point (or
    /// its correction) was taken.
    pub fn count(&mut self, first_trial: bool) {
        self.shortened = if first_trial { 0 } else { self.shortened + 1 };
    }

    pub fn reference(&self) -> Reference {
        self.reference
    }
}
