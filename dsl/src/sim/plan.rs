//! The plan a simulation tracks, read from a solution of a checked model: the robot's q
//! and v at the mesh points, its joint torques per interval, and, for a robust plan, the
//! recourse gain on the torques and the point the disturbance acts at.

use serde_json::Value;

use crate::check::ir::{DecisionId, Decl, Expr, ExprKind, Model, RobotFn, Timing};
use crate::check::robots::entry_names;
use crate::cli::resample::interpolate;

/// A plan at its mesh.
pub struct Plan {
    pub times: Vec<f64>,
    /// q and v per mesh point (brace coordinates).
    pub q: Vec<Vec<f64>>,
    pub v: Vec<Vec<f64>>,
    /// Joint torques per interval.
    pub tau: Vec<Vec<f64>>,
    /// The recourse gain on tau per interval (nu x nf, row-major) and the SUF radius, of a
    /// robust plan.
    pub gain: Option<Vec<Vec<f64>>>,
    pub radius: Option<Vec<f64>>,
    /// The frame a disturbance acts at (the robust block's, else the frame of a `start`
    /// position target that is not a contact).
    pub point: Option<String>,
}

impl Plan {
    pub fn from_solution(model: &Model, solution: &Value) -> Result<Plan, String> {
        let robot = model.robots.first().ok_or("the model has no robot")?;
        let names = |m: &str| entry_names(m, &robot.summary).unwrap_or_default();
        let find = |decls: &[Decl], member: &str| -> Option<String> {
            let want = names(member);
            decls
                .iter()
                .find(|d| d.entry_names.as_ref() == Some(&want))
                .map(|d| d.name.clone())
        };
        let q_name = find(&model.states, "nq").ok_or("the model has no state of the robot's q")?;
        let v_name = find(&model.states, "nv").ok_or("the model has no state of the robot's v")?;
        let tau_name =
            find(&model.controls, "nu").ok_or("the model has no control of the robot's torques")?;
        let series = crate::solution_file::series(solution)?;
        let column = |columns: &crate::solution_file::Columns, name: &str| {
            columns
                .iter()
                .find(|(n, _)| n == name)
                .map(|(_, rows)| rows.clone())
                .ok_or_else(|| format!("the solution has no `{name}`"))
        };
        let q = column(&series.states, &q_name)?;
        let v = column(&series.states, &v_name)?;
        let tau = column(&series.controls, &tau_name)?;
        let (nq, nv, nu) = (robot.summary.nq, names("nv").len(), robot.summary.nu);
        if q.iter().any(|r| r.len() != nq)
            || v.iter().any(|r| r.len() != nv)
            || tau.iter().any(|r| r.len() != nu)
        {
            return Err("the solution's q, v or tau do not have the robot's sizes".into());
        }
        let tau_id = model.controls.iter().position(|d| d.name == tau_name);
        let (mut gain, mut radius, mut point) = (None, None, None);
        if let Some(block) = model.robust.first() {
            let gain_decl = block
                .recourse
                .iter()
                .filter(|r| Some(r.target.0) == tau_id)
                .find_map(|_| {
                    block.gains.iter().find_map(|g| match g {
                        DecisionId::Control(c) => {
                            let d = &model.controls[c.0];
                            (d.shape.rows == nu && d.shape.cols == block.shape.len()).then_some(d)
                        }
                        DecisionId::Var(_) => None,
                    })
                });
            if let Some(d) = gain_decl {
                gain = Some(column(&series.controls, &d.name)?);
            }
            if let Some(radius_name) = radius_name(&block.set.radius, model) {
                radius = column(&series.controls, &radius_name)
                    .ok()
                    .map(|rows| rows.iter().map(|r| r[0]).collect());
            }
            point = block.constraints.iter().find_map(|c| match &c.kind {
                crate::check::ir::ConstraintKind::Compare { lhs, rhs, .. } => {
                    disturbance_frame(lhs).or_else(|| disturbance_frame(rhs))
                }
                crate::check::ir::ConstraintKind::Between { body, .. } => disturbance_frame(body),
            });
        }
        if point.is_none() {
            point = model
                .constraints
                .iter()
                .find_map(|c| match (&c.timing, &c.kind) {
                    (Timing::Start, crate::check::ir::ConstraintKind::Compare { lhs, .. }) => {
                        match &lhs.kind {
                            ExprKind::Robot {
                                func: RobotFn::Position,
                                frame,
                                ..
                            } => frame.clone(),
                            _ => None,
                        }
                    }
                    _ => None,
                });
        }
        Ok(Plan {
            times: series.times,
            q,
            v,
            tau,
            gain,
            radius,
            point,
        })
    }

    pub fn duration(&self) -> f64 {
        self.times[self.times.len() - 1]
    }

    /// The interval holding `t` (the last one at and after the end).
    pub fn interval(&self, t: f64) -> usize {
        self.times
            .partition_point(|&tk| tk <= t)
            .saturating_sub(1)
            .min(self.tau.len() - 1)
    }

    /// q and v at `t`, linear between mesh points (the paper's playback); held at the end.
    pub fn reference(&self, t: f64) -> (Vec<f64>, Vec<f64>) {
        let t = t.min(self.duration());
        let at = |rows: &[Vec<f64>], i: usize| {
            let ys: Vec<f64> = rows.iter().map(|r| r[i]).collect();
            interpolate(&self.times, &ys, t, false)
        };
        let q = (0..self.q[0].len()).map(|i| at(&self.q, i)).collect();
        let v = (0..self.v[0].len()).map(|i| at(&self.v, i)).collect();
        (q, v)
    }
}

/// The control that is the radius of a ball (`ball(rho)`), if it is one.
fn radius_name(radius: &Expr, model: &Model) -> Option<String> {
    match &radius.kind {
        ExprKind::Control(c) => Some(model.controls[c.0].name.clone()),
        _ => None,
    }
}

/// The frame of `robot.jacobian(q, FRAME)' * f` with f the block's disturbance.
fn disturbance_frame(e: &Expr) -> Option<String> {
    match &e.kind {
        ExprKind::Binary(_, a, b) => {
            if let (ExprKind::Transpose(j), ExprKind::Disturbance) = (&a.kind, &b.kind)
                && let ExprKind::Robot {
                    func: RobotFn::Jacobian,
                    frame,
                    ..
                } = &j.kind
            {
                return frame.clone();
            }
            disturbance_frame(a).or_else(|| disturbance_frame(b))
        }
        ExprKind::Neg(a) | ExprKind::Transpose(a) => disturbance_frame(a),
        _ => None,
    }
}
