//! Options of `ipm`, with Ipopt's names and defaults where Ipopt has the option.

use super::faer_ldl::FactorVariant;

use crate::solution::SolveError;

/// How the barrier parameter mu is driven to zero.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MuStrategy {
    /// Fiacco-McCormick: solve each barrier problem to `kappa_epsilon * mu`, then
    /// `mu <- max(tol/10, min(kappa_mu mu, mu^theta_mu))` (Waechter & Biegler 2006, eq. 7).
    Monotone,
    /// Mehrotra's probing oracle each iteration, globalised by a KKT-error test that falls
    /// back to monotone mode (Nocedal, Waechter & Waltz 2009).
    Adaptive,
}

/// How adaptive mode's free mode picks mu each iteration.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MuOracle {
    /// Mehrotra's probing: sigma = (mu_aff / avg)^3 from the affine-scaling step.
    Probing,
    /// Ipopt's default: the sigma in [1e-6, 100] whose step (after fraction-to-boundary)
    /// minimises a linearised KKT-error model, by golden-section search. Unlike probing it
    /// sees how far the step can go, so it does not drive mu down while the steps are cut
    /// short at the bounds (the robust G3 problem, BENCHMARKS.md).
    QualityFunction,
}

/// The linear solver of the KKT systems (`linear_solver`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LinearSolverKind {
    /// `ldl`: faer's sparse LDL^T with a fill-reducing ordering ([`super::faer_ldl`]).
    Ldl,
    /// `dense`: faer's dense Bunch-Kaufman `L B L^T` ([`super::dense_ldl`]): the KKT
    /// matrix held dense (order^2 memory, order^3 / 3 flops per factorisation), for
    /// problems of at most [`super::dense_ldl::MAX_ORDER`] KKT unknowns.
    Dense,
}

/// Every option of the solver. `Default` gives the documented defaults.
#[derive(Debug, Clone)]
pub struct IpmSettings {
    /// Scaled overall optimality error for `Optimal` (default 1e-8).
    pub tol: f64,
    /// Unscaled limits that must also hold for `Optimal` (defaults 1, 1e-4, 1e-4).
    pub dual_inf_tol: f64,
    pub constr_viol_tol: f64,
    pub compl_inf_tol: f64,
    /// "Acceptable" level: optimality error below `acceptable_tol` (1e-6) and unscaled
    /// constraint violation below `acceptable_constr_viol_tol` (1e-2) for
    /// `acceptable_iter` (15) consecutive iterations ends the solve as `Acceptable`.
    pub acceptable_tol: f64,
    pub acceptable_constr_viol_tol: f64,
    pub acceptable_iter: usize,
    /// Iteration limit (3000), restoration iterations included.
    pub max_iter: usize,
    /// Wall-time limit in seconds (infinite).
    pub max_wall_time: f64,
    pub mu_strategy: MuStrategy,
    /// Free-mode oracle of adaptive mode (`probing`).
    pub mu_oracle: MuOracle,
    /// Initial barrier parameter (0.1) and its floor (1e-11; read it through
    /// [`Self::mu_min()`], which lowers it for tight tolerances unless it was set through
    /// `set`).
    pub mu_init: f64,
    pub mu_min: f64,
    /// Whether `mu_min` was set as an option.
    pub mu_min_given: bool,
    /// Monotone update constants kappa_epsilon (10), kappa_mu (0.2), theta_mu (1.5).
    pub barrier_tol_factor: f64,
    pub mu_linear_decrease_factor: f64,
    pub mu_superlinear_decrease_power: f64,
    /// Lower bound tau_min (0.99) of the fraction-to-the-boundary parameter.
    pub tau_min: f64,
    /// Initial point: distance pushed into the bounds, absolute (1e-2) and as a fraction
    /// of the bound interval (1e-2).
    pub bound_push: f64,
    pub bound_frac: f64,
    /// Initial bound multipliers (1).
    pub bound_mult_init_val: f64,
    /// Least-squares constraint multipliers larger than this (1000) are replaced by 0.
    pub constr_mult_init_max: f64,
    /// Start from `Nlp::initial_multipliers` when the problem provides them (true).
    pub warm_start: bool,
    /// Gradient-based scaling: rows and the objective are scaled so that their gradient
    /// at the start is at most `nlp_scaling_max_gradient` (100). `false` turns it off.
    pub nlp_scaling: bool,
    pub nlp_scaling_max_gradient: f64,
    /// Maximum number of second-order corrections per iteration (4).
    pub max_soc: usize,
    /// Bound-multiplier safeguard kappa_sigma (1e10), Waechter & Biegler eq. 16.
    pub kappa_sigma: f64,
    /// The restoration phase's l1 penalty rho (1000) and the weight of its proximity
    /// term, `zeta = weight * sqrt(mu_R)` (1), Ipopt's names.
    pub resto_penalty_parameter: f64,
    pub resto_proximity_weight: f64,
    /// Iterative refinement: at most `max_refinement_steps` (10) refinements, stopping at
    /// a residual ratio of `residual_ratio_max` (1e-10); a ratio above
    /// `residual_ratio_singular` (1e-5) counts as a singular matrix.
    pub max_refinement_steps: usize,
    pub residual_ratio_max: f64,
    pub residual_ratio_singular: f64,
    /// Adaptive mode: a free-mode iterate must reduce the KKT error below this factor
    /// (0.9999) of one of the last `adaptive_mu_kkterror_red_iters` (4) reference values.
    pub adaptive_mu_kkterror_red_fact: f64,
    pub adaptive_mu_kkterror_red_iters: usize,
    /// Free mode never sets mu below this factor times the larger of the primal and
    /// dual infeasibility (0: no safeguard, Ipopt's default).
    pub adaptive_mu_safeguard_factor: f64,
    /// Monotone (and adaptive fixed) mode: a barrier problem whose error has not fallen
    /// by 1% below its least value at the current mu for this many iterations counts as
    /// solved, and mu decreases (0, the default: off, as Ipopt). Not in Ipopt: for
    /// problems whose optimum is a face (the robust pick-and-place's G3 once rho sits at
    /// its ceiling), where the barrier problems at large mu are solved by no Newton
    /// iteration in sight (docs/solve.md).
    pub mu_stall_iter: usize,
    /// Linear solver of the KKT systems: `ldl` (default, faer's sparse LDL^T) or `dense`
    /// (dense Bunch-Kaufman, small problems only).
    pub linear_solver: LinearSolverKind,
    /// faer kernel for the KKT factorisation (of `linear_solver = ldl`): `auto` (default: supernodal above 20 flops
    /// per factor entry, as in robot problems with dense blocks), `simplicial` or
    /// `supernodal`.
    pub ldl_kernel: FactorVariant,
    /// Start an iteration from the last inertia-correction shift once the previous one
    /// needed a shift (yes; `no` tries the unshifted matrix first every iteration, as
    /// Algorithm IC of Waechter & Biegler does). See [`super::inertia`].
    pub keep_inertia_shift: bool,
    /// The factor-only primal shift tried when the unshifted KKT matrix is singular to
    /// the LDL^T (1e-9; 0 turns the trial off). See [`super::inertia`].
    pub pivot_shift: f64,
    /// The watchdog ([`super::watchdog`]): it starts after this many iterations in a row
    /// whose first trial point was rejected (Ipopt: 10; here 0, off, by default: see
    /// docs/solve.md), and takes at most `watchdog_trial_iter_max` (3) unchecked full steps.
    pub watchdog_shortened_iter_trigger: usize,
    pub watchdog_trial_iter_max: usize,
    /// An iterate with `|x_i|` above this (1e20) ends the solve as `Unbounded`.
    pub diverging_iterates_tol: f64,
    /// 0: silent; 1: final summary; 3: iteration table; 5 (default): table and problem
    /// statistics.
    pub print_level: u8,
}

impl Default for IpmSettings {
    fn default() -> Self {
        Self {
            tol: 1e-8,
            dual_inf_tol: 1.0,
            constr_viol_tol: 1e-4,
            compl_inf_tol: 1e-4,
            acceptable_tol: 1e-6,
            acceptable_constr_viol_tol: 1e-2,
            acceptable_iter: 15,
            max_iter: 3000,
            max_wall_time: f64::INFINITY,
            mu_strategy: MuStrategy::Monotone,
            mu_oracle: MuOracle::Probing,
            mu_init: 0.1,
            mu_min: 1e-11,
            mu_min_given: false,
            barrier_tol_factor: 10.0,
            mu_linear_decrease_factor: 0.2,
            mu_superlinear_decrease_power: 1.5,
            tau_min: 0.99,
            bound_push: 1e-2,
            bound_frac: 1e-2,
            bound_mult_init_val: 1.0,
            constr_mult_init_max: 1e3,
            warm_start: true,
            nlp_scaling: true,
            nlp_scaling_max_gradient: 100.0,
            max_soc: 4,
            kappa_sigma: 1e10,
            resto_penalty_parameter: 1e3,
            resto_proximity_weight: 1.0,
            max_refinement_steps: 10,
            residual_ratio_max: 1e-10,
            residual_ratio_singular: 1e-5,
            adaptive_mu_kkterror_red_fact: 0.9999,
            adaptive_mu_kkterror_red_iters: 4,
            adaptive_mu_safeguard_factor: 0.0,
            mu_stall_iter: 0,
            linear_solver: LinearSolverKind::Ldl,
            ldl_kernel: FactorVariant::Auto,
            keep_inertia_shift: true,
            pivot_shift: 1e-9,
            watchdog_shortened_iter_trigger: 0,
            watchdog_trial_iter_max: 3,
            diverging_iterates_tol: 1e20,
            print_level: 5,
        }
    }
}

/// The option names `set_option` accepts.
pub const OPTION_NAMES: &[&str] = &[
    "tol",
    "dual_inf_tol",
    "constr_viol_tol",
    "compl_inf_tol",
    "acceptable_tol",
    "acceptable_constr_viol_tol",
    "acceptable_iter",
    "max_iter",
    "max_wall_time",
    "mu_strategy",
    "mu_oracle",
    "mu_init",
    "mu_min",
    "barrier_tol_factor",
    "mu_linear_decrease_factor",
    "mu_superlinear_decrease_power",
    "tau_min",
    "bound_push",
    "bound_frac",
    "bound_mult_init_val",
    "constr_mult_init_max",
    "warm_start",
    "nlp_scaling",
    "nlp_scaling_max_gradient",
    "max_soc",
    "kappa_sigma",
    "resto_penalty_parameter",
    "resto_proximity_weight",
    "max_refinement_steps",
    "residual_ratio_max",
    "residual_ratio_singular",
    "adaptive_mu_kkterror_red_fact",
    "adaptive_mu_kkterror_red_iters",
    "adaptive_mu_safeguard_factor",
    "mu_stall_iter",
    "linear_solver",
    "ldl_kernel",
    "keep_inertia_shift",
    "pivot_shift",
    "watchdog_shortened_iter_trigger",
    "watchdog_trial_iter_max",
    "diverging_iterates_tol",
    "print_level",
];

fn bad(key: &str, value: &str, expected: &str) -> SolveError {
    SolveError::InvalidOption(format!("option `{key}`: `{value}` is not {expected}"))
}

/// A finite real number strictly greater than 0 (or `inf` when `allow_inf`).
fn positive(key: &str, value: &str, allow_inf: bool) -> Result<f64, SolveError> {
    let v: f64 = value
        .trim()
        .parse()
        .map_err(|_| bad(key, value, "a number"))?;
    if v.is_nan() || v <= 0.0 || (v.is_infinite() && !allow_inf) {
        return Err(bad(key, value, "a positive number"));
    }
    // `inf` written as such is allowed where it is; a finite literal beyond f64 is not.
    let written_inf = ["inf", "+inf", "infinity", "+infinity"]
        .contains(&value.trim().to_ascii_lowercase().as_str());
    if v.is_infinite() && !written_inf {
        return Err(bad(
            key,
            value,
            "a number that fits a 64-bit float (or `inf`)",
        ));
    }
    Ok(v)
}

/// A number in the open interval (lo, hi).
fn in_open(key: &str, value: &str, lo: f64, hi: f64) -> Result<f64, SolveError> {
    let v: f64 = value
        .trim()
        .parse()
        .map_err(|_| bad(key, value, "a number"))?;
    if !(v > lo && v < hi) {
        return Err(bad(key, value, &format!("in ({lo}, {hi})")));
    }
    Ok(v)
}

fn count(key: &str, value: &str) -> Result<usize, SolveError> {
    value
        .trim()
        .parse()
        .map_err(|_| bad(key, value, "a non-negative integer"))
}

fn flag(key: &str, value: &str) -> Result<bool, SolveError> {
    match value.trim() {
        "yes" | "true" | "1" | "on" => Ok(true),
        "no" | "false" | "0" | "off" => Ok(false),
        _ => Err(bad(key, value, "yes/no")),
    }
}

impl IpmSettings {
    /// The barrier parameter's floor: `mu_min`, or where it was not set and `tol` is
    /// tight, `tol / (barrier_tol_factor + 1)` (Ipopt's default rule). With a floor
    /// above `tol` the complementarity s z ~ mu never falls below `tol`: at `tol=1e-11`
    /// a solved problem then stepped on at mu = 1e-11 until its line search failed.
    pub fn mu_min(&self) -> f64 {
        if self.mu_min_given {
            self.mu_min
        } else {
            self.mu_min.min(self.tol / (self.barrier_tol_factor + 1.0))
        }
    }

    /// Sets one option from text. Unknown names and bad values are errors.
    pub fn set(&mut self, key: &str, value: &str) -> Result<(), SolveError> {
        match key {
            "tol" => self.tol = positive(key, value, false)?,
            "dual_inf_tol" => self.dual_inf_tol = positive(key, value, true)?,
            "constr_viol_tol" => self.constr_viol_tol = positive(key, value, true)?,
            "compl_inf_tol" => self.compl_inf_tol = positive(key, value, true)?,
            "acceptable_tol" => self.acceptable_tol = positive(key, value, true)?,
            "acceptable_constr_viol_tol" => {
                self.acceptable_constr_viol_tol = positive(key, value, true)?
            }
            "acceptable_iter" => self.acceptable_iter = count(key, value)?,
            "max_iter" => self.max_iter = count(key, value)?,
            "max_wall_time" => self.max_wall_time = positive(key, value, true)?,
            "mu_strategy" => {
                self.mu_strategy = match value.trim() {
                    "monotone" => MuStrategy::Monotone,
                    "adaptive" => MuStrategy::Adaptive,
                    _ => return Err(bad(key, value, "`monotone` or `adaptive`")),
                }
            }
            "mu_oracle" => {
                self.mu_oracle = match value.trim() {
                    "probing" => MuOracle::Probing,
                    "quality-function" => MuOracle::QualityFunction,
                    _ => return Err(bad(key, value, "`probing` or `quality-function`")),
                }
            }
            "mu_init" => self.mu_init = positive(key, value, false)?,
            "mu_min" => {
                self.mu_min = positive(key, value, false)?;
                self.mu_min_given = true;
            }
            "barrier_tol_factor" => self.barrier_tol_factor = positive(key, value, false)?,
            "mu_linear_decrease_factor" => {
                self.mu_linear_decrease_factor = in_open(key, value, 0.0, 1.0)?
            }
            "mu_superlinear_decrease_power" => {
                self.mu_superlinear_decrease_power = in_open(key, value, 1.0, 2.0)?
            }
            "tau_min" => self.tau_min = in_open(key, value, 0.0, 1.0)?,
            "bound_push" => self.bound_push = positive(key, value, false)?,
            "bound_frac" => self.bound_frac = in_open(key, value, 0.0, 0.5 + f64::EPSILON)?,
            "bound_mult_init_val" => self.bound_mult_init_val = positive(key, value, false)?,
            "constr_mult_init_max" => {
                let v: f64 = value
                    .trim()
                    .parse()
                    .map_err(|_| bad(key, value, "a number"))?;
                if v.is_nan() || v < 0.0 {
                    return Err(bad(key, value, "a non-negative number"));
                }
                self.constr_mult_init_max = v;
            }
            "warm_start" => self.warm_start = flag(key, value)?,
            "nlp_scaling" => {
                self.nlp_scaling = match value.trim() {
                    "gradient-based" => true,
                    "none" => false,
                    other => flag(key, other)?,
                }
            }
            "nlp_scaling_max_gradient" => {
                self.nlp_scaling_max_gradient = positive(key, value, false)?
            }
            "max_soc" => self.max_soc = count(key, value)?,
            "kappa_sigma" => self.kappa_sigma = positive(key, value, false)?,
            "resto_penalty_parameter" => {
                self.resto_penalty_parameter = positive(key, value, false)?
            }
            "resto_proximity_weight" => self.resto_proximity_weight = positive(key, value, false)?,
            "max_refinement_steps" => self.max_refinement_steps = count(key, value)?,
            "residual_ratio_max" => self.residual_ratio_max = positive(key, value, false)?,
            "residual_ratio_singular" => {
                self.residual_ratio_singular = positive(key, value, false)?
            }
            "adaptive_mu_kkterror_red_fact" => {
                self.adaptive_mu_kkterror_red_fact = in_open(key, value, 0.0, 1.0)?
            }
            "adaptive_mu_kkterror_red_iters" => {
                self.adaptive_mu_kkterror_red_iters = count(key, value)?.max(1)
            }
            "linear_solver" => {
                self.linear_solver = match value.trim() {
                    "ldl" => LinearSolverKind::Ldl,
                    "dense" => LinearSolverKind::Dense,
                    _ => return Err(bad(key, value, "`ldl` or `dense`")),
                }
            }
            "ldl_kernel" => {
                self.ldl_kernel = match value.trim() {
                    "auto" => FactorVariant::Auto,
                    "simplicial" => FactorVariant::Simplicial,
                    "supernodal" => FactorVariant::Supernodal,
                    _ => return Err(bad(key, value, "`auto`, `simplicial` or `supernodal`")),
                }
            }
            "keep_inertia_shift" => self.keep_inertia_shift = flag(key, value)?,
            "watchdog_shortened_iter_trigger" => {
                self.watchdog_shortened_iter_trigger = count(key, value)?
            }
            "watchdog_trial_iter_max" => {
                self.watchdog_trial_iter_max = match count(key, value)? {
                    0 => return Err(bad(key, value, "a positive integer")),
                    v => v,
                }
            }
            "diverging_iterates_tol" => self.diverging_iterates_tol = positive(key, value, false)?,
            "mu_stall_iter" => self.mu_stall_iter = count(key, value)?,
            "pivot_shift" => {
                self.pivot_shift = if value.trim().parse::<f64>() == Ok(0.0) {
                    0.0
                } else {
                    positive(key, value, false)?
                }
            }
            "adaptive_mu_safeguard_factor" => {
                let v: f64 = value
                    .trim()
                    .parse()
                    .map_err(|_| bad(key, value, "a number"))?;
                if !(0.0..=1.0).contains(&v) {
                    return Err(bad(key, value, "in [0, 1]"));
                }
                self.adaptive_mu_safeguard_factor = v;
            }
            "print_level" => {
                let v = count(key, value)?;
                if v > 12 {
                    return Err(bad(key, value, "an integer in 0..=12"));
                }
                self.print_level = v as u8;
            }
            _ => {
                return Err(SolveError::InvalidOption(format!(
                    "unknown option `{key}` for ipm (known: {})",
                    OPTION_NAMES.join(", ")
                )));
            }
        }
        Ok(())
    }
}
