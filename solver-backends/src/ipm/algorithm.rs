//! The primal-dual barrier iteration (Waechter & Biegler 2006, Algorithm A).
//!
//! Barrier problem in `w = (x, s)`: `min phi_mu(w) = f(x) - mu sum ln(w - w_l) - mu sum
//! ln(w_u - w)` s.t. `c(w) = 0`, with `c = g(x) - b` on equality rows and `g(x) - s` on
//! inequality rows. Every vector is allocated in [`Ipm::new`]; the iteration itself does
//! not allocate.

use std::time::Instant;

use super::barrier::Barrier;
use super::filter::Filter;
use super::inertia::{InertiaCorrector, InertiaSettings, Regularization};
use super::kkt::{KktStructure, KktSystem, RefinementSettings};
use super::linear_solver::ChosenSolver;
use super::log;
use super::primal_dual::PrimalDual;
use super::problem::ScaledProblem;
use super::restoration::Restoration;
use super::settings::{IpmSettings, MuOracle};
use super::watchdog::{Reference, StoredPoint, Watchdog};
use crate::nlp::EvalError;
use crate::solution::{
    IterationCallback, IterationInfo, LinearAlgebraStats, Solution, SolveError, Status,
};

/// Line-search constants of Waechter & Biegler (2006), section 2.
pub(super) const GAMMA_THETA: f64 = 1e-5;
pub(super) const GAMMA_PHI: f64 = 1e-8;
pub(super) const DELTA: f64 = 1.0;
pub(super) const S_THETA: f64 = 1.1;
pub(super) const S_PHI: f64 = 2.3;
pub(super) const ETA_PHI: f64 = 1e-4;
pub(super) const KAPPA_SOC: f64 = 0.99;
pub(super) const ALPHA_MIN_FRAC: f64 = 0.05;
/// Optimality-error scaling s_max (eq. 5).
const S_MAX: f64 = 100.0;
/// Iterations in a row whose step moved neither x (relative `STALL_STEP`) nor mu before
/// the solve ends as stalled: a stall otherwise prints the same table row until the
/// iteration limit.
const STALL_ITERATIONS: usize = 10;
const STALL_STEP: f64 = 1e-12;
/// Iterations in a row at an infeasible point whose shortened steps reduce neither the
/// violation (relative `CRAWL_DECREASE`) nor the barrier function (relative
/// `CRAWL_DECREASE^2`) before the restoration phase takes over: the filter accepts such
/// steps, and without this the barrier iteration crawls to the iteration limit (the
/// restoration then decides whether the point is a stationary point of the violation).
const CRAWL_ITERATIONS: usize = 10;
const CRAWL_DECREASE: f64 = 1e-4;

/// f, grad f, g and J at one point (scaled problem).
#[derive(Debug, Clone)]
pub(super) struct Evaluation {
    pub f: f64,
    pub grad: Vec<f64>,
    pub g: Vec<f64>,
    pub jac: Vec<f64>,
}

impl Evaluation {
    /// Copies `other` into `self` without allocating.
    pub fn copy_from(&mut self, other: &Self) {
        self.f = other.f;
        self.grad.copy_from_slice(&other.grad);
        self.g.copy_from_slice(&other.g);
        self.jac.copy_from_slice(&other.jac);
    }
}

/// How a step was accepted; its letter follows alpha_pr in the iteration table (Ipopt's
/// letters, upper case for a step with a second-order correction).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum StepKind {
    /// Sufficient decrease of the barrier function (Armijo), `f`.
    Armijo,
    /// Sufficient decrease of the violation or the barrier function against the filter,
    /// `h`; the point left joins the filter.
    Filter,
    /// Below rounding level of the iterate, taken unchecked, `t`.
    Tiny,
    /// A watchdog step taken unchecked, `w` ([`super::watchdog`]).
    Watchdog,
}

impl StepKind {
    pub fn letter(self, corrected: bool) -> char {
        let letter = match self {
            StepKind::Armijo => 'f',
            StepKind::Filter => 'h',
            StepKind::Tiny => 't',
            StepKind::Watchdog => 'w',
        };
        if corrected {
            letter.to_ascii_uppercase()
        } else {
            letter
        }
    }
}

/// What a row of the iteration table reports after alpha_pr: how the iterate of the row
/// was reached. The letter is for the table only.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum RowKind {
    /// The starting point (a blank).
    Start,
    /// A step of the barrier iteration; `corrected`: with a second-order correction.
    Step { kind: StepKind, corrected: bool },
    /// An iteration of the restoration phase (`r`), or the first barrier iteration after it.
    Restoration,
}

impl RowKind {
    pub fn letter(self) -> char {
        match self {
            RowKind::Start => ' ',
            RowKind::Step { kind, corrected } => kind.letter(corrected),
            RowKind::Restoration => 'r',
        }
    }
}

/// How a line search ended.
pub(super) enum LineSearch {
    Accepted {
        alpha: f64,
        trials: usize,
        kind: StepKind,
        soc: bool,
        /// Violation and barrier function of the point the step left (after a failed
        /// watchdog run, the watchdog's point, not the last iterate).
        from: Reference,
    },
    /// `eval_error`: the last trial could not be evaluated.
    Failed { eval_error: bool },
}

/// How a barrier iteration ended.
enum Iteration {
    /// A step was taken; the next row's kind.
    Stepped(RowKind),
    /// The iteration hands over to the restoration phase.
    Restore(RestorationEntry),
    /// The solve ends.
    Ended(Status),
}

/// Why the barrier iteration hands over to the restoration phase ([`Ipm::restore`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum RestorationEntry {
    /// No step: the KKT matrix could not be factorised or the step not solved for.
    NoStep,
    /// The line search found no acceptable step; `eval_error`: its last trial point could
    /// not be evaluated. The point joins the filter.
    LineSearchFailed { eval_error: bool },
    /// [`CRAWL_ITERATIONS`] shortened steps in a row without progress. The point joins
    /// the filter.
    Crawl,
}

/// The optimality-error components of an iterate (scaled problem).
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Errors {
    pub dual: f64,
    pub primal: f64,
    pub compl: f64,
    /// Scaling factors s_d, s_c of eq. (5).
    pub s_d: f64,
    pub s_c: f64,
}

impl Errors {
    pub fn overall(&self) -> f64 {
        (self.dual / self.s_d)
            .max(self.primal)
            .max(self.compl / self.s_c)
    }
}

/// The layout of `w = (x, s)`: the scaled problem's sizes, the bounds of w and which of
/// them are finite, and the rows that have slacks. Fixed for the solve.
pub(super) struct Shape {
    pub(super) n: usize,
    pub(super) m: usize,
    /// Bounds of w = (x, s); `lower`/`upper` list the finite ones.
    w_l: Vec<f64>,
    w_u: Vec<f64>,
    pub(super) lower: Vec<usize>,
    pub(super) upper: Vec<usize>,
    pub(super) slack_rows: Vec<usize>,
}

/// The primal-dual points: the current iterate, the trial point of the line search, the
/// Newton step and the second-order correction's step.
pub(super) struct Iterates {
    pub(super) it: PrimalDual,
    pub(super) trial: PrimalDual,
    pub(super) step: PrimalDual,
    pub(super) soc_step: PrimalDual,
}

/// What the problem's functions give at the current (`cur`, `c`, `hess`, `sl`, `su`) and
/// the trial point (`tr`, `c_trial`, `hess_trial`, `sl_t`, `su_t`): evaluations,
/// constraint residuals `c(w)`, Hessians and bound slacks.
pub(super) struct Evaluations {
    pub(super) cur: Evaluation,
    pub(super) tr: Evaluation,
    pub(super) c: Vec<f64>,
    pub(super) c_trial: Vec<f64>,
    /// The residual that a second-order correction aims at.
    pub(super) c_soc: Vec<f64>,
    pub(super) hess: Vec<f64>,
    /// Hessian at the trial point, evaluated on acceptance so that a NaN there rejects
    /// the trial (the step is cut) instead of ending the solve.
    pub(super) hess_trial: Vec<f64>,
    /// `hess` belongs to the current iterate.
    pub(super) hess_current: bool,
    pub(super) sl: Vec<f64>,
    pub(super) su: Vec<f64>,
    pub(super) sl_t: Vec<f64>,
    pub(super) su_t: Vec<f64>,
}

/// Scratch vectors: the right-hand side of the Newton system, the Lagrangian gradient,
/// and zeros of the Hessian's and the bounds' sizes.
pub(super) struct Workspace {
    pub(super) rhs: PrimalDual,
    pub(super) residual_w: Vec<f64>,
    pub(super) zero_hess: Vec<f64>,
    zeros_l: Vec<f64>,
    zeros_u: Vec<f64>,
}

/// The iteration count, the clock, the table's state, and the counters that end a solve
/// or hand it to the restoration phase.
pub(super) struct Info {
    pub(super) iter: usize,
    start: Instant,
    /// The step figures the next table row reports.
    pub(super) last_info: IterationInfo,
    printed_rows: usize,
    /// The last step was below rounding level (`step.rs::tiny_step`): the barrier
    /// problem counts as solved, mu must decrease (Waechter & Biegler 2006, sec. 3.9).
    pub(super) tiny_step_flag: bool,
    /// Iterations in a row without progress (see [`STALL_ITERATIONS`]).
    pub(super) stalled_iterations: usize,
    /// Iterations in a row that crawl at an infeasible point (see [`CRAWL_ITERATIONS`]).
    crawl_iterations: usize,
}

/// The interior-point iteration, in named parts (after Clarabel's solver: data,
/// variables, residuals, KKT system, info, settings; and Ipopt's strategy objects for the
/// barrier update, the line search's filter and watchdog, and the restoration phase).
pub(super) struct Ipm<'p> {
    /// The data: the scaled, reduced problem and the layout of its variables.
    pub(super) prob: ScaledProblem<'p>,
    pub(super) shape: Shape,
    pub(super) opt: IpmSettings,
    pub(super) vars: Iterates,
    pub(super) evals: Evaluations,
    pub(super) work: Workspace,
    /// The KKT system, its inertia correction and the last correction's shifts.
    pub(super) kkt: KktSystem<ChosenSolver>,
    pub(super) inertia: InertiaCorrector,
    pub(super) reg: Regularization,
    /// The barrier parameter and its update rule.
    pub(super) barrier: Barrier,
    /// The line search's filter with its limits (eq. 21 and the switching rule), and the
    /// watchdog.
    pub(super) filter: Filter,
    pub(super) theta_max: f64,
    pub(super) theta_min: f64,
    pub(super) watchdog: Watchdog,
    /// The restoration phase's vectors and memory.
    pub(super) resto: Restoration,
    pub(super) info: Info,
}

/// `max |s z - mu|` over the bounds (lower: slacks `sl`, multipliers `zl`; upper: `su`,
/// `zu`).
fn complementarity_error(sl: &[f64], zl: &[f64], su: &[f64], zu: &[f64], mu: f64) -> f64 {
    let mut compl = 0.0f64;
    for k in 0..sl.len() {
        compl = compl.max((sl[k] * zl[k] - mu).abs());
    }
    for k in 0..su.len() {
        compl = compl.max((su[k] * zu[k] - mu).abs());
    }
    compl
}

/// Push a value into `[l, u]` by Ipopt's `bound_push` / `bound_frac` rule (section 3.6).
fn push_into_bounds(v: f64, l: f64, u: f64, k1: f64, k2: f64) -> f64 {
    let pl = if u.is_finite() {
        (k1 * l.abs().max(1.0)).min(k2 * (u - l))
    } else {
        k1 * l.abs().max(1.0)
    };
    let pu = if l.is_finite() {
        (k1 * u.abs().max(1.0)).min(k2 * (u - l))
    } else {
        k1 * u.abs().max(1.0)
    };
    let mut v = v;
    if l.is_finite() && u.is_finite() && l + pl > u - pu {
        return 0.5 * (l + u);
    }
    if l.is_finite() {
        v = v.max(l + pl);
    }
    if u.is_finite() {
        v = v.min(u - pu);
    }
    v
}

impl<'p> Ipm<'p> {
    pub fn new(mut prob: ScaledProblem<'p>, opt: IpmSettings) -> Result<Self, SolveError> {
        let n = prob.n();
        let m = prob.m();
        let slack_rows: Vec<usize> = (0..m).filter(|&r| !prob.is_equality[r]).collect();
        let ns = slack_rows.len();
        let mut w_l = prob.x_l.clone();
        let mut w_u = prob.x_u.clone();
        // Scaling needs a point inside the bounds; slack bounds follow the scaled rows.
        let mut x0 = vec![0.0; n];
        prob.initial_point(&mut x0);
        if let Some(i) = x0.iter().position(|v| !v.is_finite()) {
            return Err(SolveError::InvalidProblem(format!(
                "initial point entry {i} is {}",
                x0[i]
            )));
        }
        for i in 0..n {
            x0[i] = push_into_bounds(x0[i], w_l[i], w_u[i], opt.bound_push, opt.bound_frac);
        }
        // If the derivatives cannot be evaluated here, the problem stays unscaled and the
        // first evaluation of the iteration reports the error as a status.
        if opt.nlp_scaling
            && prob
                .compute_scaling(&x0, opt.nlp_scaling_max_gradient)
                .is_err()
        {
            prob.reset_scaling();
        }
        for &r in &slack_rows {
            w_l.push(prob.g_l[r]);
            w_u.push(prob.g_u[r]);
        }
        let lower: Vec<usize> = (0..n + ns).filter(|&i| w_l[i].is_finite()).collect();
        let upper: Vec<usize> = (0..n + ns).filter(|&i| w_u[i].is_finite()).collect();
        let structure = KktStructure {
            n,
            m,
            slack_rows: slack_rows.clone(),
            lower: lower.clone(),
            upper: upper.clone(),
            hessian: prob.hess_structure.clone(),
            jacobian: prob.jac_structure.clone(),
        };
        let zeros = structure.zeros();
        let mut kkt = KktSystem::new(
            structure,
            ChosenSolver::new(opt.linear_solver, opt.ldl_kernel),
        )
        .map_err(|e| SolveError::InvalidProblem(format!("KKT analysis: {e}")))?;
        kkt.refinement = RefinementSettings {
            min_steps: 1,
            max_steps: opt.max_refinement_steps,
            target_ratio: opt.residual_ratio_max,
        };
        let eval = Evaluation {
            f: 0.0,
            grad: vec![0.0; n],
            g: vec![0.0; m],
            jac: vec![0.0; prob.jac_structure.len()],
        };
        let nh = prob.hess_structure.len();
        let (nl, nu) = (lower.len(), upper.len());
        let watchdog = Watchdog::new(
            opt.watchdog_shortened_iter_trigger,
            opt.watchdog_trial_iter_max,
            StoredPoint {
                point: zeros.clone(),
                eval: eval.clone(),
                c: vec![0.0; m],
                sl: vec![0.0; nl],
                su: vec![0.0; nu],
                hess: vec![0.0; nh],
                step: zeros.clone(),
            },
        );
        let mut it = zeros.clone();
        it.x.copy_from_slice(&x0);
        Ok(Self {
            shape: Shape {
                n,
                m,
                w_l,
                w_u,
                lower,
                upper,
                slack_rows,
            },
            vars: Iterates {
                trial: zeros.clone(),
                step: zeros.clone(),
                soc_step: zeros.clone(),
                it,
            },
            evals: Evaluations {
                cur: eval.clone(),
                tr: eval,
                c: vec![0.0; m],
                c_trial: vec![0.0; m],
                c_soc: vec![0.0; m],
                hess: vec![0.0; nh],
                hess_trial: vec![0.0; nh],
                hess_current: false,
                sl: vec![0.0; nl],
                su: vec![0.0; nu],
                sl_t: vec![0.0; nl],
                su_t: vec![0.0; nu],
            },
            work: Workspace {
                rhs: zeros,
                residual_w: vec![0.0; n + ns],
                zero_hess: vec![0.0; nh],
                zeros_l: vec![0.0; nl],
                zeros_u: vec![0.0; nu],
            },
            resto: Restoration::new(
                n,
                m,
                nl,
                nu,
                InertiaCorrector::new(InertiaSettings {
                    pivot_shift: opt.pivot_shift,
                    ..InertiaSettings::default()
                }),
            ),
            kkt,
            inertia: InertiaCorrector::new(InertiaSettings {
                keep_shift_after: if opt.keep_inertia_shift {
                    InertiaSettings::default().keep_shift_after
                } else {
                    usize::MAX
                },
                pivot_shift: opt.pivot_shift,
                ..InertiaSettings::default()
            }),
            filter: Filter::new(4096),
            barrier: Barrier::new(&opt),
            theta_max: f64::INFINITY,
            theta_min: 0.0,
            reg: Regularization::default(),
            info: Info {
                iter: 0,
                start: Instant::now(),
                last_info: IterationInfo::default(),
                printed_rows: 0,
                tiny_step_flag: false,
                stalled_iterations: 0,
                crawl_iterations: 0,
            },
            watchdog,
            prob,
            opt,
        })
    }

    // ---------------------------------------------------------------- evaluations

    /// f, g (and with `derivatives`, grad f and J) at `x` into `e`.
    pub fn evaluate(
        prob: &mut ScaledProblem<'_>,
        x: &[f64],
        e: &mut Evaluation,
        derivatives: bool,
    ) -> Result<(), EvalError> {
        e.f = prob.objective(x)?;
        prob.constraints(x, &mut e.g)?;
        if derivatives {
            prob.gradient(x, &mut e.grad)?;
            prob.jacobian(x, &mut e.jac)?;
        }
        Ok(())
    }

    /// `c(w)` for the point `p` with constraint values `g`.
    pub fn residual_c(&self, p: &PrimalDual, g: &[f64], c: &mut [f64]) {
        for r in 0..self.shape.m {
            c[r] = g[r] - self.prob.g_l[r];
        }
        for (k, &r) in self.shape.slack_rows.iter().enumerate() {
            c[r] = g[r] - p.s[k];
        }
    }

    /// Slacks to the bounds of `p`; false if one is not positive.
    pub fn bound_slacks(&self, p: &PrimalDual, sl: &mut [f64], su: &mut [f64]) -> bool {
        let mut ok = true;
        for (k, &i) in self.shape.lower.iter().enumerate() {
            sl[k] = p.w(i) - self.shape.w_l[i];
            ok &= sl[k] > 0.0;
        }
        for (k, &i) in self.shape.upper.iter().enumerate() {
            su[k] = self.shape.w_u[i] - p.w(i);
            ok &= su[k] > 0.0;
        }
        ok
    }

    /// `sl`, `su` of the current point.
    pub fn refresh_bound_slacks(&mut self) -> bool {
        let mut sl = std::mem::take(&mut self.evals.sl);
        let mut su = std::mem::take(&mut self.evals.su);
        let ok = self.bound_slacks(&self.vars.it, &mut sl, &mut su);
        self.evals.sl = sl;
        self.evals.su = su;
        ok
    }

    /// `c` of the current point.
    pub fn refresh_residual_c(&mut self) {
        let mut c = std::mem::take(&mut self.evals.c);
        self.residual_c(&self.vars.it, &self.evals.cur.g, &mut c);
        self.evals.c = c;
    }

    pub fn theta(c: &[f64]) -> f64 {
        c.iter().map(|v| v.abs()).sum()
    }

    pub fn barrier_function(&self, f: f64, sl: &[f64], su: &[f64], mu: f64) -> f64 {
        let logs: f64 = sl.iter().chain(su).map(|v| v.ln()).sum();
        f - mu * logs
    }

    /// grad phi_mu(w)' d for a primal direction d.
    pub fn barrier_slope(&self, d: &PrimalDual, mu: f64) -> f64 {
        let mut slope: f64 = self
            .evals
            .cur
            .grad
            .iter()
            .zip(&d.x)
            .map(|(g, dx)| g * dx)
            .sum();
        for (k, &i) in self.shape.lower.iter().enumerate() {
            slope -= mu * d.w(i) / self.evals.sl[k];
        }
        for (k, &i) in self.shape.upper.iter().enumerate() {
            slope += mu * d.w(i) / self.evals.su[k];
        }
        slope
    }

    /// `residual_w = grad_w L = [grad f + J' lambda; -lambda_I] - z_l + z_u` at the current point.
    pub fn lagrangian_gradient(&mut self) {
        let n = self.shape.n;
        self.work.residual_w[..n].copy_from_slice(&self.evals.cur.grad);
        for (k, &(r, col)) in self.prob.jac_structure.iter().enumerate() {
            self.work.residual_w[col] += self.evals.cur.jac[k] * self.vars.it.lambda[r];
        }
        for (k, &r) in self.shape.slack_rows.iter().enumerate() {
            self.work.residual_w[n + k] = -self.vars.it.lambda[r];
        }
        for (k, &i) in self.shape.lower.iter().enumerate() {
            self.work.residual_w[i] -= self.vars.it.z_l[k];
        }
        for (k, &i) in self.shape.upper.iter().enumerate() {
            self.work.residual_w[i] += self.vars.it.z_u[k];
        }
    }

    /// Optimality errors at the current point for barrier parameter `mu` (eq. 5).
    pub fn errors(&mut self, mu: f64) -> Errors {
        self.lagrangian_gradient();
        let dual = self
            .work
            .residual_w
            .iter()
            .fold(0.0f64, |a, v| a.max(v.abs()));
        let primal = self.evals.c.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let compl = complementarity_error(
            &self.evals.sl,
            &self.vars.it.z_l,
            &self.evals.su,
            &self.vars.it.z_u,
            mu,
        );
        let z1: f64 = self
            .vars
            .it
            .z_l
            .iter()
            .chain(&self.vars.it.z_u)
            .map(|v| v.abs())
            .sum();
        let l1: f64 = self.vars.it.lambda.iter().map(|v| v.abs()).sum();
        let nz = (self.evals.sl.len() + self.evals.su.len()) as f64;
        let s_d = if self.shape.m as f64 + nz > 0.0 {
            S_MAX.max((l1 + z1) / (self.shape.m as f64 + nz)) / S_MAX
        } else {
            1.0
        };
        let s_c = if nz > 0.0 {
            S_MAX.max(z1 / nz) / S_MAX
        } else {
            1.0
        };
        Errors {
            dual,
            primal,
            compl,
            s_d,
            s_c,
        }
    }

    /// Average complementarity `(s_l'z_l + s_u'z_u) / n_bounds`.
    pub fn average_complementarity(&self) -> f64 {
        let nb = self.evals.sl.len() + self.evals.su.len();
        if nb == 0 {
            return 0.0;
        }
        let sum: f64 = self
            .evals
            .sl
            .iter()
            .zip(&self.vars.it.z_l)
            .map(|(s, z)| s * z)
            .sum::<f64>()
            + self
                .evals
                .su
                .iter()
                .zip(&self.vars.it.z_u)
                .map(|(s, z)| s * z)
                .sum::<f64>();
        sum / nb as f64
    }

    /// Unscaled constraint violation of the current x (max over the original rows and
    /// bounds), for the termination test.
    pub fn unscaled_violation(&self) -> f64 {
        let mut v = 0.0f64;
        for r in 0..self.shape.m {
            let g = self.evals.cur.g[r] / self.prob.row_scale[r];
            let (lo, hi) = (
                self.prob.g_l[r] / self.prob.row_scale[r],
                self.prob.g_u[r] / self.prob.row_scale[r],
            );
            v = v.max(lo - g).max(g - hi);
        }
        v.max(0.0)
    }

    // ---------------------------------------------------------------- initial point

    /// Slacks, bound multipliers and constraint multipliers at the start (section 3.6).
    pub fn initialise(&mut self) -> Result<(), EvalError> {
        Self::evaluate(&mut self.prob, &self.vars.it.x, &mut self.evals.cur, true)?;
        let n = self.shape.n;
        for (k, &r) in self.shape.slack_rows.iter().enumerate() {
            self.vars.it.s[k] = push_into_bounds(
                self.evals.cur.g[r],
                self.shape.w_l[n + k],
                self.shape.w_u[n + k],
                self.opt.bound_push,
                self.opt.bound_frac,
            );
        }
        self.refresh_bound_slacks();
        self.vars.it.z_l.fill(self.opt.bound_mult_init_val);
        self.vars.it.z_u.fill(self.opt.bound_mult_init_val);
        let mut warm = false;
        if self.opt.warm_start {
            let mut zl = vec![0.0; n];
            let mut zu = vec![0.0; n];
            let mut lambda = vec![0.0; self.shape.m];
            if self.prob.initial_multipliers(&mut lambda, &mut zl, &mut zu) {
                warm = true;
                self.vars.it.lambda.copy_from_slice(&lambda);
                // Bound multipliers must be positive; keep the given ones where they are.
                let floor = self.opt.mu_init.min(1.0) * 1e-2;
                for (k, &i) in self.shape.lower.iter().enumerate() {
                    self.vars.it.z_l[k] = if i < n {
                        zl[i].max(floor)
                    } else {
                        (-lambda[self.shape.slack_rows[i - n]]).max(floor)
                    };
                }
                for (k, &i) in self.shape.upper.iter().enumerate() {
                    self.vars.it.z_u[k] = if i < n {
                        zu[i].max(floor)
                    } else {
                        lambda[self.shape.slack_rows[i - n]].max(floor)
                    };
                }
            }
        }
        if !warm {
            self.least_squares_multipliers();
        }
        self.refresh_residual_c();
        let theta0 = Self::theta(&self.evals.c);
        self.theta_max = 1e4 * theta0.max(1.0);
        self.theta_min = 1e-4 * theta0.max(1.0);
        self.filter.reset(self.theta_max);
        Ok(())
    }

    /// `lambda = argmin ||grad f + A' lambda - z_l + z_u||` (Ipopt's initial estimate),
    /// discarded if larger than `constr_mult_init_max`.
    pub fn least_squares_multipliers(&mut self) {
        self.vars.it.lambda.fill(0.0);
        if self.shape.m == 0 || self.opt.constr_mult_init_max <= 0.0 {
            return;
        }
        self.kkt.set_point(
            &self.work.zero_hess,
            &self.evals.cur.jac,
            &self.evals.sl,
            &self.evals.su,
            &self.work.zeros_l,
            &self.work.zeros_u,
        );
        if self.kkt.factor(1.0, 0.0).is_err() {
            return;
        }
        self.lagrangian_gradient();
        self.work.rhs.fill(0.0);
        for i in 0..self.shape.n {
            self.work.rhs.x[i] = -self.work.residual_w[i];
        }
        for k in 0..self.shape.slack_rows.len() {
            self.work.rhs.s[k] = -self.work.residual_w[self.shape.n + k];
        }
        if self.kkt.solve(&self.work.rhs, &mut self.vars.step).is_err()
            || !self.vars.step.is_finite()
        {
            return;
        }
        let big = self
            .vars
            .step
            .lambda
            .iter()
            .fold(0.0f64, |a, v| a.max(v.abs()));
        if big <= self.opt.constr_mult_init_max {
            self.vars.it.lambda.copy_from_slice(&self.vars.step.lambda);
        }
    }

    // ---------------------------------------------------------------- main loop

    pub fn iteration_info(&self, errors: &Errors) -> IterationInfo {
        IterationInfo {
            iteration: self.info.iter,
            objective: self.evals.cur.f / self.prob.obj_scale,
            inf_pr: errors.primal,
            inf_du: errors.dual,
            mu: self.barrier.mu(),
            ..self.info.last_info
        }
    }

    pub fn print_row(&mut self, info: &IterationInfo, kind: RowKind) {
        if self.opt.print_level >= 3 {
            if self.info.printed_rows.is_multiple_of(10) {
                eprintln!("{}", log::HEADER);
            }
            eprintln!("{}", log::row(info, kind));
            self.info.printed_rows += 1;
        }
    }

    /// How a solve that can make no more progress ends: `Acceptable` if the current
    /// point meets the acceptable tolerances, else `Stalled`.
    pub fn stalled_status(&mut self) -> Status {
        let e = self.errors(0.0);
        if e.overall() <= self.opt.acceptable_tol
            && self.unscaled_violation() <= self.opt.acceptable_constr_viol_tol
        {
            Status::Acceptable
        } else {
            Status::Stalled
        }
    }

    /// The iterates diverge: some `|x_i|` beyond `diverging_iterates_tol`, or beyond
    /// 1e-4 of it with the constraints met to the rounding level of such an iterate (there
    /// the line search can no longer tell a step's effect from rounding, and a
    /// feasibility restoration would call the problem infeasible).
    pub fn diverging(&self) -> bool {
        let big = self.vars.it.x.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let tol = self.opt.diverging_iterates_tol;
        big > tol || (big > 1e-4 * tol && self.unscaled_violation() <= 1e3 * f64::EPSILON * big)
    }

    pub fn time_exceeded(&self) -> bool {
        self.info.start.elapsed().as_secs_f64() > self.opt.max_wall_time
    }

    pub fn run(&mut self, mut callback: Option<&mut IterationCallback<'_>>) -> Status {
        if self.initialise().is_err() {
            return Status::EvaluationError;
        }
        let mut acceptable_count = 0;
        let mut last_kind = RowKind::Start;
        let average_complementarity = self.average_complementarity();
        self.barrier.start(&self.opt, average_complementarity);
        loop {
            // -- convergence tests at the current point
            let e0 = self.errors(0.0);
            let info = self.iteration_info(&e0);
            self.print_row(&info, last_kind);
            if let Some(cb) = callback.as_deref_mut()
                && !cb(&info)
            {
                return Status::UserStop;
            }
            let overall = e0.overall();
            let unscaled_viol = self.unscaled_violation();
            let unscaled_dual = e0.dual / self.prob.obj_scale;
            let unscaled_compl = e0.compl / self.prob.obj_scale;
            if overall <= self.opt.tol
                && unscaled_viol <= self.opt.constr_viol_tol
                && unscaled_dual <= self.opt.dual_inf_tol
                && unscaled_compl <= self.opt.compl_inf_tol
            {
                return Status::Optimal;
            }
            if overall <= self.opt.acceptable_tol
                && unscaled_viol <= self.opt.acceptable_constr_viol_tol
            {
                acceptable_count += 1;
                if self.opt.acceptable_iter > 0 && acceptable_count >= self.opt.acceptable_iter {
                    return Status::Acceptable;
                }
            } else {
                acceptable_count = 0;
            }
            if self.info.iter >= self.opt.max_iter {
                return Status::MaxIterations;
            }
            if self.time_exceeded() {
                return Status::TimeLimit;
            }
            last_kind = match self.barrier_iteration() {
                Iteration::Stepped(kind) => kind,
                // -- the one way into the restoration phase
                Iteration::Restore(entry) => {
                    if let Err(status) = self.restore(&mut callback, entry) {
                        return status;
                    }
                    RowKind::Restoration
                }
                Iteration::Ended(status) => return status,
            };
        }
    }

    /// One iteration of the barrier method from the current point (its convergence tests
    /// passed): the barrier parameter, the Newton system, the line search, the step.
    fn barrier_iteration(&mut self) -> Iteration {
        // -- barrier parameter (monotone mode; adaptive fixed mode)
        if self.barrier.fixed_adaptive() {
            let k = self.kkt_error();
            self.barrier.resume_free_mode_if_progress(&self.opt, k);
        }
        if !self.barrier.free_mode() {
            // the barrier problem's error at any mu (only complementarity depends on it)
            let e = self.errors(self.barrier.mu());
            let (sl, zl, su, zu) = (
                &self.evals.sl,
                &self.vars.it.z_l,
                &self.evals.su,
                &self.vars.it.z_u,
            );
            let decreased =
                self.barrier
                    .monotone_update(&self.opt, self.info.tiny_step_flag, |mu| {
                        Errors {
                            compl: complementarity_error(sl, zl, su, zu, mu),
                            ..e
                        }
                        .overall()
                    });
            if decreased {
                self.filter.reset(self.theta_max);
            }
            if self.info.tiny_step_flag && !decreased {
                // A tiny step with mu at its floor: nothing left to do.
                return Iteration::Ended(self.stalled_status());
            }
        }

        // -- the Newton system (the Hessian comes with an accepted trial point; after
        //    the start or a restoration it is evaluated here)
        if !self.evals.hess_current
            && self
                .prob
                .hessian(
                    &self.vars.it.x,
                    1.0,
                    &self.vars.it.lambda,
                    &mut self.evals.hess,
                )
                .is_err()
        {
            return Iteration::Ended(Status::EvaluationError);
        }
        self.evals.hess_current = false;
        self.kkt.set_point(
            &self.evals.hess,
            &self.evals.cur.jac,
            &self.evals.sl,
            &self.evals.su,
            &self.vars.it.z_l,
            &self.vars.it.z_u,
        );
        match self
            .inertia
            .factor(&mut self.kkt, self.barrier.mu(), false, 0.0)
        {
            Ok(reg) => self.reg = reg,
            Err(_) => return Iteration::Restore(RestorationEntry::NoStep),
        }
        if self.barrier.free_mode() {
            let oracle = match self.opt.mu_oracle {
                MuOracle::Probing => self.probing_mu(),
                MuOracle::QualityFunction => {
                    let tau = self.opt.tau_min.max(1.0 - self.barrier.mu());
                    self.quality_function_mu(tau, self.barrier.mu_max())
                }
            };
            if let Some(mu) = oracle {
                let e = self.errors(0.0);
                self.barrier
                    .set_from_oracle(&self.opt, mu, e.dual, e.primal);
            }
            self.filter.reset(self.theta_max);
        }
        let mu = self.barrier.mu();
        self.build_rhs(mu);
        if !self.solve_step(mu) {
            return Iteration::Restore(RestorationEntry::NoStep);
        }

        // -- the line search
        let tau = self.opt.tau_min.max(1.0 - mu);
        let step_norm = self.vars.step.primal_norm_inf();
        let mu_before = mu;
        self.info.tiny_step_flag = false;
        let (alpha, trials, kind, soc, from) = match self.line_search(mu, tau) {
            LineSearch::Accepted {
                alpha,
                trials,
                kind,
                soc,
                from,
            } => (alpha, trials, kind, soc, from),
            LineSearch::Failed { eval_error } => {
                return Iteration::Restore(RestorationEntry::LineSearchFailed { eval_error });
            }
        };

        // -- the step
        let (_, ad) = self.fraction_to_boundary(
            if soc {
                &self.vars.soc_step
            } else {
                &self.vars.step
            },
            tau,
        );
        self.accept_trial(mu);
        if self.diverging() {
            return Iteration::Ended(Status::Unbounded);
        }
        self.info.tiny_step_flag = kind == StepKind::Tiny;
        let x_max = self.vars.it.x.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let moved = alpha * step_norm > STALL_STEP * (1.0 + x_max);
        self.info.stalled_iterations =
            if moved || self.barrier.mu() != mu_before || kind == StepKind::Tiny {
                0
            } else {
                self.info.stalled_iterations + 1
            };
        if self.info.stalled_iterations >= STALL_ITERATIONS {
            self.info.iter += 1;
            return Iteration::Ended(self.stalled_status());
        }
        let theta = Self::theta(&self.evals.c);
        let phi = self.barrier_function(self.evals.cur.f, &self.evals.sl, &self.evals.su, mu);
        let crawled = alpha < 1.0
            && self.barrier.mu() == mu_before
            && theta >= (1.0 - CRAWL_DECREASE) * from.theta
            && from.phi - phi <= CRAWL_DECREASE * CRAWL_DECREASE * from.phi.abs().max(1.0)
            && self.unscaled_violation() > self.opt.constr_viol_tol;
        // a watchdog step is provisional: the count goes on from its point
        // if the watchdog returns there
        self.info.crawl_iterations = if crawled {
            self.info.crawl_iterations + 1
        } else if kind == StepKind::Watchdog {
            self.info.crawl_iterations
        } else {
            0
        };
        if self.info.crawl_iterations >= CRAWL_ITERATIONS {
            self.info.crawl_iterations = 0;
            self.info.iter += 1;
            return Iteration::Restore(RestorationEntry::Crawl);
        }
        self.info.last_info = IterationInfo {
            step_norm,
            regularization: self.reg.delta_w,
            alpha_primal: alpha,
            alpha_dual: ad,
            line_search_trials: trials,
            ..IterationInfo::default()
        };
        if self.barrier.free_mode() {
            let k = self.kkt_error();
            let average_complementarity = self.average_complementarity();
            if self
                .barrier
                .check_free_mode_progress(&self.opt, k, average_complementarity)
            {
                self.filter.reset(self.theta_max);
            }
        }
        self.info.iter += 1;
        Iteration::Stepped(RowKind::Step {
            kind,
            corrected: soc,
        })
    }

    /// The final point in the original, unscaled problem.
    pub fn solution(&mut self, status: Status) -> Solution {
        let n_full = self.prob.n_full;
        let m_full = self.prob.m_full;
        let x = self.prob.full_x(&self.vars.it.x);
        let mut lambda = vec![0.0; m_full];
        for (r, &j) in self.prob.kept_rows.iter().enumerate() {
            lambda[j] = self.vars.it.lambda[r] * self.prob.row_scale[r] / self.prob.obj_scale;
        }
        let mut z_l = vec![0.0; n_full];
        let mut z_u = vec![0.0; n_full];
        for (k, &i) in self.shape.lower.iter().enumerate() {
            if i < self.shape.n {
                z_l[self.prob.free_vars[i]] = self.vars.it.z_l[k] / self.prob.obj_scale;
            }
        }
        for (k, &i) in self.shape.upper.iter().enumerate() {
            if i < self.shape.n {
                z_u[self.prob.free_vars[i]] = self.vars.it.z_u[k] / self.prob.obj_scale;
            }
        }
        let (objective, g) = match self.prob.unscaled_at(&x, &lambda) {
            Ok((f, g, grad_l)) => {
                for &i in &self.prob.fixed_vars.clone() {
                    z_l[i] = grad_l[i].max(0.0);
                    z_u[i] = (-grad_l[i]).max(0.0);
                }
                (f, g)
            }
            // The objective could not be evaluated there: the violation of the
            // constraints is still reported (it was 0, with rows violated by 1).
            Err(_) => (
                f64::NAN,
                self.prob
                    .unscaled_constraints(&x)
                    .unwrap_or_else(|_| vec![f64::NAN; m_full]),
            ),
        };
        let mut viol = 0.0f64;
        for ((g, lo), hi) in g.iter().zip(&self.prob.full_g_l).zip(&self.prob.full_g_u) {
            // f64::max drops a NaN: an unevaluable row makes the violation NaN
            viol = if g.is_nan() || viol.is_nan() {
                f64::NAN
            } else {
                viol.max(lo - g).max(g - hi)
            };
        }
        if !viol.is_nan() {
            for ((x, lo), hi) in x.iter().zip(&self.prob.full_x_l).zip(&self.prob.full_x_u) {
                viol = viol.max(lo - x).max(x - hi);
            }
        }
        Solution {
            status,
            x,
            objective,
            g,
            lambda,
            z_l,
            z_u,
            iterations: self.info.iter,
            solve_time: self.info.start.elapsed(),
            eval_time: self.prob.eval_time,
            constraint_violation: if viol.is_nan() {
                f64::NAN
            } else {
                viol.max(0.0)
            },
            linear_algebra: Some(LinearAlgebraStats {
                factorizations: self.kkt.factorizations,
                solves: self.kkt.solves,
                refinement_steps: self.kkt.refinement_steps,
                factor_time: self.kkt.factor_time,
                solve_time: self.kkt.solve_time,
            }),
        }
    }
}
