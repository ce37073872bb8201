//! The plans in physics (issue 12's study in the report): every flat-ground plan of the
//! first solver run in MuJoCo under the paper's tracking controller (`brace simulate`'s
//! run and verdict, dsl/src/sim), unpushed; where it holds, its failure force per push
//! direction (`brace simulate --sweep`), with the plain controller and, for a robust plan,
//! with the oracle recourse; and for a robust plan a push of 0.9 x its smallest SUF along
//! each direction, with and without the oracle: the SUF claim tested directly.

use serde_json::{Value, json};

use super::study::{Run, Scenario, compile};
use crate::sim::{
    ContactSettings, DIRECTIONS, Limits, Plan, Push, Report, RunOptions, StationaryContact, Sweep,
    friction_use_max, planned_contact_forces, report, simulate, stationary_contacts, sweep,
};

/// The push window (s) of the sweeps and of the SUF test: mid-motion, as in
/// docs/simulate.md's measurements.
const WINDOW: (f64, f64) = (0.3, 0.6);

/// The share of the plan's smallest SUF pushed in the SUF test.
const SUF_SHARE: f64 = 0.9;

/// The sweep's largest force and resolution (N).
const SWEEP_MAX: f64 = 256.0;
const SWEEP_RESOLUTION: f64 = 0.5;

/// Why the physics study cannot run here (MuJoCo missing), if it cannot.
pub fn unavailable() -> Option<String> {
    brace_physics::unavailable_reason()
}

/// A plan ready to simulate: the robot, its terrain and the plan of one solution.
struct Case {
    robot: crate::robot::Model,
    contacts: Vec<StationaryContact>,
    plan: Plan,
    /// The planned contact forces per contact and interval.
    forces: Vec<Vec<[f64; 3]>>,
}

impl Case {
    fn new(s: &Scenario, objective: &str, solution: &Value) -> Result<Case, String> {
        let compiled = compile(s, objective)?;
        let model = &compiled.model;
        let decl = model.robots.first().ok_or("the model has no robot")?;
        let robot = decl.source.load(decl.base).map_err(|e| e.to_string())?;
        let contacts = stationary_contacts(model)?;
        let plan = Plan::from_solution(model, solution)?;
        let forces = planned_contact_forces(model, solution)?;
        Ok(Case {
            robot,
            contacts,
            plan,
            forces,
        })
    }

    fn options(&self, oracle: bool, push: Option<Push>) -> RunOptions {
        RunOptions {
            rate: 400.0,
            hold: 0.5,
            oracle,
            push,
            payload: 0.0,
        }
    }

    fn run(&self, oracle: bool, push: Option<Push>) -> Result<Report, String> {
        let options = self.options(oracle, push);
        let trace = simulate(
            &self.robot,
            &self.contacts,
            &self.plan,
            &ContactSettings::default(),
            &options,
        )?;
        let names = self.robot.joint_names();
        Ok(report(
            &trace,
            &names,
            &self.contacts,
            options.rate,
            &Limits::default(),
        ))
    }

    fn sweep(&self, oracle: bool) -> Result<Value, String> {
        let request = Sweep {
            start: WINDOW.0,
            end: WINDOW.1,
            max: SWEEP_MAX,
            resolution: SWEEP_RESOLUTION,
        };
        let results = sweep(
            &self.robot,
            &self.contacts,
            &self.plan,
            &ContactSettings::default(),
            &self.options(oracle, None),
            &request,
            &Limits::default(),
        )?;
        Ok(json!(results))
    }

    /// Each foot whose simulated force reached its cone: when, and how much of the cone
    /// the plan asks of it at that time (what the report gives as the reason a plan's
    /// feet slide).
    fn sliding(&self, r: &Report) -> Value {
        let rows: Vec<Value> = r
            .feet
            .iter()
            .zip(self.contacts.iter().zip(&self.forces))
            .filter_map(|(foot, (contact, forces))| {
                let t = foot.sliding_from_s?;
                let planned = (t <= self.plan.duration())
                    .then(|| contact.friction_use(&forces[self.plan.interval(t)]))
                    .flatten();
                Some(json!({ "frame": foot.frame, "from_s": t, "plan_use": planned }))
            })
            .collect();
        json!(rows)
    }

    fn suf_min(&self) -> Option<f64> {
        let radius = self.plan.radius.as_ref()?;
        Some(radius.iter().copied().fold(f64::INFINITY, f64::min))
    }
}

/// A run's figures in the report: tracking, the feet, the gripper and the verdict.
fn figures(case: &Case, r: &Report) -> Value {
    let slip = r.feet.iter().fold(0.0f64, |a, f| a.max(f.slip));
    let longest_off = r.feet.iter().fold(0.0f64, |a, f| a.max(f.longest_off));
    let friction_use = r.feet.iter().fold(0.0f64, |a, f| a.max(f.friction_use_max));
    let least_normal = r
        .feet
        .iter()
        .map(|f| f.min_normal_force)
        .fold(f64::INFINITY, f64::min);
    json!({
        "position_rms": r.position_rms_all,
        "position_max": r.position_max_all,
        "feet_moved_max": slip,
        "foot_off_longest_s": longest_off,
        "least_normal_force": least_normal,
        "friction_use_max": friction_use,
        "sliding": case.sliding(r),
        "point_deviation": r.point_deviation,
        "passed": r.passed,
        "reasons": r.reasons,
    })
}

/// One plan in physics: the unpushed run, the sweeps where it holds, and the SUF test
/// of a robust plan.
fn study_plan(s: &Scenario, objective: &str, solution: &Value) -> Result<Value, String> {
    let case = Case::new(s, objective, solution)?;
    let unpushed = case.run(false, None)?;
    let mut row = json!({
        "scenario": s.scenario,
        "incline_deg": s.incline_deg,
        "mesh_points": s.intervals + 1,
        "objective": objective,
        "plan_suf_min": case.suf_min(),
        "plan_friction_use_max": friction_use_max(&case.contacts, &case.forces),
        "unpushed": figures(&case, &unpushed),
        "window_s": [WINDOW.0, WINDOW.1],
    });
    let robust = case.plan.gain.is_some();
    if unpushed.passed {
        row["sweep_plain"] = case.sweep(false)?;
        if robust {
            row["sweep_oracle"] = case.sweep(true)?;
        }
    }
    if let (true, Some(suf)) = (robust, case.suf_min()) {
        let force = SUF_SHARE * suf;
        let mut directions = Vec::new();
        for (name, direction) in DIRECTIONS {
            let push = Push {
                force,
                start: WINDOW.0,
                end: WINDOW.1,
                direction,
            };
            let oracle = case.run(true, Some(push.clone()))?;
            let plain = case.run(false, Some(push))?;
            directions.push(json!({
                "direction": name,
                "oracle": figures(&case, &oracle),
                "plain": figures(&case, &plain),
            }));
        }
        row["suf_test"] = json!({ "share": SUF_SHARE, "force_n": force, "directions": directions });
    }
    Ok(row)
}

/// The physics rows of one scenario's runs (G1, G2, G3, the calm G3): every plan that was
/// solved, in the order of `runs`; a plan that cannot be simulated is a row with its
/// error.
pub fn study(s: &Scenario, runs: &[(&'static str, Run)]) -> Vec<Value> {
    runs.iter()
        .filter_map(|(objective, r)| Some((objective, r.solution.as_ref()?)))
        .map(|(objective, solution)| {
            eprintln!("brace reproduce: {objective} of {} in physics", s.label());
            study_plan(s, objective, solution).unwrap_or_else(|e| {
                json!({
                    "scenario": s.scenario,
                    "mesh_points": s.intervals + 1,
                    "objective": objective,
                    "error": e,
                })
            })
        })
        .collect()
}
