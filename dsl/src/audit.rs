//! A solution's motion re-evaluated in plain f64 rigid-body code: crate::robot's RNEA,
//! forward kinematics and frame Jacobians, not the traced graph the NLP was built from nor
//! its compiled tapes. So a wrong derivative, a transcription slip or a solver that stops
//! short shows up as a residual here, in the units of the physics (docs/solve.md, "The
//! audit").
//!
//! What it checks, from the model's roles (crate::roles) and its robot's URDF:
//! - stationary contacts stay at their points (m);
//! - contact forces lie in their friction pyramids (N);
//! - joint positions, rates and torques within the URDF's limits;
//! - the integrator's configuration step, `q' = q + h qdot(q, v)` (explicit or backward
//!   Euler);
//! - the equations of motion, eq. 2: `ID(q, v, dv/dt) = S' tau + sum_i J_i(q)' lambda_i`
//!   with the contact forces the dynamics name (explicit or backward Euler);
//! - the frames' position targets.
//!
//! The robust rows are not re-evaluated here: `brace suf` checks them independently.

use serde_json::{Value, json};

use crate::check::ir::{Integrator, Model, Timing};
use crate::robot::{frame_jacobian_mrp, frame_position, rnea_mrp};
use crate::roles::Roles;
use crate::sim::plan::Plan;

/// One family's worst residual over the motion.
#[derive(Debug, Clone, PartialEq)]
pub struct Check {
    pub name: &'static str,
    pub unit: &'static str,
    /// The largest violation (>= 0) and where it is (`k = 3, LF_FOOT`).
    pub worst: f64,
    pub at: String,
    /// The largest violation the check accepts.
    pub tolerance: f64,
}

impl Check {
    fn new(name: &'static str, unit: &'static str, tolerance: f64) -> Check {
        Check {
            name,
            unit,
            worst: 0.0,
            at: String::new(),
            tolerance,
        }
    }

    /// Records violation `v` (NaN counts as infinitely large).
    fn see(&mut self, v: f64, at: impl FnOnce() -> String) {
        let v = if v.is_nan() { f64::INFINITY } else { v };
        if v > self.worst {
            self.worst = v;
            self.at = at();
        }
    }

    pub fn passed(&self) -> bool {
        self.worst <= self.tolerance
    }
}

/// Every family checked, and what could not be.
#[derive(Debug, Clone, PartialEq)]
pub struct Audit {
    pub checks: Vec<Check>,
    /// Families left out, with the reason (`the equations of motion: ...`).
    pub not_checked: Vec<String>,
}

impl Audit {
    pub fn passed(&self) -> bool {
        self.checks.iter().all(Check::passed)
    }

    pub fn to_json(&self) -> Value {
        json!({
            "passed": self.passed(),
            "checks": self.checks.iter().map(|c| json!({
                "name": c.name,
                "unit": c.unit,
                "worst": c.worst,
                "at": c.at,
                "tolerance": c.tolerance,
                "passed": c.passed(),
            })).collect::<Vec<_>>(),
            "not_checked": self.not_checked,
        })
    }

    /// One line per family, for a terminal.
    pub fn table(&self) -> String {
        let mut out = String::new();
        for c in &self.checks {
            let verdict = if c.passed() { "ok" } else { "VIOLATED" };
            let at = if c.at.is_empty() {
                String::new()
            } else {
                format!(" at {}", c.at)
            };
            out += &format!(
                "  {:<30} {:>10.3e} {:<6} (tolerance {:.0e}){at}  {verdict}\n",
                c.name, c.worst, c.unit, c.tolerance
            );
        }
        for n in &self.not_checked {
            out += &format!("  not checked: {n}\n");
        }
        out
    }
}

/// The tolerances: `length` for metres and radians, and relative to the plan's largest
/// force or torque (`1 + max |lambda|, |tau|` times `length`) for forces.
pub const DEFAULT_TOLERANCE: f64 = 1e-6;

/// Audits `solution` of `model` (a solution of this model: callers check that with
/// crate::solution_file::check_for_model).
pub fn audit(model: &Model, solution: &Value, tolerance: f64) -> Result<Audit, String> {
    let roles = crate::roles::roles(model)?;
    let decl = &model.robots[roles.robot.0];
    let robot = decl.source.load(decl.base).map_err(|e| e.to_string())?;
    let limits = &decl.summary;
    let plan = Plan::from_solution(model, solution)?;
    let series = crate::solution_file::series(solution)?;
    let forces = contact_forces(&roles, &series)?;
    let (n, nu) = (plan.tau.len(), limits.nu);
    let (joints_q, joints_v) = (limits.nq - nu, limits.nv - nu);
    let frame = |name: &str| {
        robot
            .frame_index(name)
            .ok_or_else(|| format!("the robot has no frame `{name}`"))
    };
    let largest = plan
        .tau
        .iter()
        .flatten()
        .chain(forces.iter().flatten().flatten())
        .fold(0.0f64, |m, x| m.max(x.abs()));
    let force_tolerance = tolerance * (1.0 + largest);
    let mut not_checked = Vec::new();
    let contact_frames: Vec<usize> = roles
        .contacts
        .iter()
        .map(|c| frame(&c.frame))
        .collect::<Result<_, _>>()?;

    let mut stationary = Check::new("stationary contacts", "m", tolerance);
    let mut cones = Check::new("friction pyramids", "N", force_tolerance);
    for (i, (c, &f)) in roles.contacts.iter().zip(&contact_frames).enumerate() {
        if let Some(point) = c.point {
            for (k, q) in plan.q.iter().enumerate() {
                let p = frame_position(&robot, &robot.configuration(q), f).0;
                let d = (0..3)
                    .map(|a| (p[a] - point[a]).powi(2))
                    .sum::<f64>()
                    .sqrt();
                stationary.see(d, || format!("k = {k}, {}", c.frame));
            }
        }
        if let Some(cone) = c.cone {
            for (k, lambda) in forces[i].iter().enumerate() {
                let worst = cone.rows(lambda).into_iter().fold(0.0f64, f64::max);
                cones.see(worst, || format!("k = {k}, {}", c.frame));
            }
        }
    }

    let mut positions = Check::new("joint positions (URDF limits)", "rad", tolerance);
    let mut rates = Check::new("joint rates (URDF limits)", "rad/s", tolerance);
    let mut torques = Check::new("joint torques (URDF limits)", "N m", force_tolerance);
    let outside = |x: f64, lo: f64, hi: f64| (lo - x).max(x - hi).max(0.0);
    for k in 0..plan.q.len() {
        for j in 0..nu {
            let name = || format!("k = {k}, {}", limits.joint_names[j]);
            let (lo, hi) = (limits.position_lower[j], limits.position_upper[j]);
            positions.see(outside(plan.q[k][joints_q + j], lo, hi), name);
            let vmax = limits.velocity_limit[j];
            rates.see(outside(plan.v[k][joints_v + j], -vmax, vmax), name);
            if k < n {
                let tmax = limits.effort_limit[j];
                torques.see(outside(plan.tau[k][j], -tmax, tmax), name);
            }
        }
    }

    let mut checks = vec![stationary, cones, positions, rates, torques];
    match euler_point(model.integrator) {
        Some(at_end) => {
            let mut defect = Check::new("configuration step", "m, rad", tolerance);
            let mut motion = Check::new("equations of motion (eq. 2)", "N, N m", force_tolerance);
            // `k` indexes the plan's times, q, v, tau and the contact forces, at k and k + 1.
            #[allow(clippy::needless_range_loop)]
            for k in 0..n {
                let h = plan.times[k + 1] - plan.times[k];
                let e = if at_end { k + 1 } else { k };
                let (q, v) = (&plan.q[e], &plan.v[e]);
                let qdot = robot.qdot(q, v);
                for (i, d) in qdot.iter().enumerate() {
                    let r = plan.q[k + 1][i] - plan.q[k][i] - h * d;
                    defect.see(r.abs(), || format!("k = {k}, q[{i}]"));
                }
                let a: Vec<f64> = (0..limits.nv)
                    .map(|i| (plan.v[k + 1][i] - plan.v[k][i]) / h)
                    .collect();
                let mut residual = rnea_mrp(&robot, q, v, &a);
                for j in 0..nu {
                    residual[joints_v + j] -= plan.tau[k][j];
                }
                for (c, &f) in contact_frames.iter().enumerate() {
                    let jac = frame_jacobian_mrp(&robot, q, f);
                    let lambda = &forces[c][k];
                    for (col, r) in residual.iter_mut().enumerate() {
                        *r -= (0..3).map(|row| jac[row][col] * lambda[row]).sum::<f64>();
                    }
                }
                for (i, r) in residual.iter().enumerate() {
                    motion.see(r.abs(), || format!("k = {k}, row {i}"));
                }
            }
            checks.push(defect);
            checks.push(motion);
        }
        None => not_checked.push(format!(
            "the configuration step and the equations of motion: the audit re-evaluates \
             explicit and backward Euler, and this model integrates with {}",
            model.integrator.name()
        )),
    }

    let mut targets = Check::new("position targets", "m", tolerance);
    for t in &roles.targets {
        let k = match t.when {
            Timing::Start => 0,
            Timing::End => n,
            Timing::At(k) => k,
            Timing::Always => continue,
        };
        let Some(q) = plan.q.get(k) else { continue };
        let p = frame_position(&robot, &robot.configuration(q), frame(&t.frame)?).0;
        let d = (0..3)
            .map(|a| (p[a] - t.position[a]).powi(2))
            .sum::<f64>()
            .sqrt();
        targets.see(d, || format!("k = {k}, {}", t.frame));
    }
    checks.push(targets);
    Ok(Audit {
        checks,
        not_checked,
    })
}

/// For explicit Euler the step's rates and dynamics are those of its first point
/// (`false`), for backward Euler of its last (`true`); other integrators are not audited.
fn euler_point(integrator: Integrator) -> Option<bool> {
    match integrator {
        Integrator::Euler => Some(false),
        Integrator::BackwardEuler => Some(true),
        Integrator::Trapezoidal | Integrator::HermiteSimpson => None,
    }
}

/// Each contact's force per interval, from its control's rows.
pub(crate) fn contact_forces(
    roles: &Roles,
    series: &crate::solution_file::Series,
) -> Result<Vec<Vec<[f64; 3]>>, String> {
    roles
        .contacts
        .iter()
        .map(|c| {
            let (_, rows) = series
                .controls
                .iter()
                .find(|(name, _)| *name == c.control)
                .ok_or_else(|| format!("the solution has no control `{}`", c.control))?;
            rows.iter()
                .map(|r| {
                    r.get(c.row..c.row + 3)
                        .map(|f| [f[0], f[1], f[2]])
                        .ok_or_else(|| format!("control `{}` is too short", c.control))
                })
                .collect()
        })
        .collect()
}
