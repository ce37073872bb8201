//! Which decisions of a checked model are a robot's motion, its contact forces and its
//! SUF, and where its feet stand: the one rule that `brace view`, `brace simulate` (its
//! terrain) and the layout of solution.json follow, read from the model's structure,
//! never from the decisions' names (docs/view.md, "What is drawn").
//!
//! 1. The robot: the model's first `robot`; a model without one has nothing to replay.
//! 2. Its configuration: the state sized `ROBOT.nq` (its entries have the names of
//!    `layout.robots.ROBOT.q`); with several such states, the one named `q`.
//! 3. Contact forces: every product `J' * c` in the dynamics where `J` stacks the
//!    robot's frame Jacobians (`ROBOT.jacobian(q, "FRAME")`, directly, through `let`s or
//!    user functions) and `c` is a control: rows `3i..3i+3` of `c` are the world force
//!    on frame `i` of the stack.
//! 4. Friction cones: a constraint `friction_pyramid_on(c[a..a+3], n, mu) <= 0` (or
//!    `friction_pyramid_oriented(c[a..a+3], n, t1, t2, mu)`, std.contact) with constant
//!    `n` and `mu`, on the rows of a contact force.
//! 5. The disturbance: in a robust block, `ROBOT.jacobian(q, "FRAME")' * f` with `f` its
//!    disturbance names the frame it acts on; the set's radius, a control (the SUF per
//!    interval) or a constant, is its size.
//! 6. Targets: `ROBOT.position(q, "FRAME") == CONSTANT` at `start`, `end` or a mesh point.
//! 7. Stationary contacts: a contact whose frame has `always: ROBOT.position(q, "FRAME")
//!    == CONSTANT` (or `ROBOT.position(q, FRAMES) == POINTS`, or std.legged's
//!    `stationary_contacts(ROBOT, q, FRAMES, POINTS) == 0`) stands at that point (with its
//!    cone, the terrain under it).

use crate::check::ir::{
    ConstraintKind, Expr, ExprKind, Model, RelOp, RobotFn, RobotId, StateId, Timing,
};
use crate::syntax::ast::BinOp;

/// What a replay draws, by index into the model's declarations.
#[derive(Debug, Clone, PartialEq)]
pub struct Roles {
    pub robot: RobotId,
    /// The state that is the robot's q.
    pub q: StateId,
    pub contacts: Vec<Contact>,
    pub disturbance: Option<Disturbance>,
    pub targets: Vec<Target>,
}

/// A frame that a contact force acts on.
#[derive(Debug, Clone, PartialEq)]
pub struct Contact {
    pub frame: String,
    /// The control (by name) and its first row of the three of this force.
    pub control: String,
    pub row: usize,
    /// The friction pyramid, when a constant one is stated.
    pub cone: Option<Cone>,
    /// Where the frame stays throughout, when an `always` position constraint says so.
    pub point: Option<[f64; 3]>,
}

impl Contact {
    /// The names of the force's three entries: `LF_FOOT.x`, `.y`, `.z` (world axes).
    pub fn entry_names(&self) -> [String; 3] {
        ["x", "y", "z"].map(|axis| format!("{}.{axis}", self.frame))
    }
}

/// A friction pyramid of std.contact: rows `t.f - m n.f`, `-t.f - m n.f`, `b.f - m n.f`,
/// `-b.f - m n.f`, each <= 0, with `m = mu / sqrt(2)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cone {
    /// Unit normal of the surface, pointing to the robot's side.
    pub normal: [f64; 3],
    /// The pyramid's edges' directions in the surface, `t` and `b`.
    pub tangents: [[f64; 3]; 2],
    pub mu: f64,
}

impl Cone {
    /// The four rows at force `f` (<= 0 inside).
    pub fn rows(&self, f: &[f64]) -> [f64; 4] {
        let dot = |a: &[f64; 3]| a[0] * f[0] + a[1] * f[1] + a[2] * f[2];
        let (t, b, n) = (
            dot(&self.tangents[0]),
            dot(&self.tangents[1]),
            dot(&self.normal),
        );
        let m = self.mu / 2f64.sqrt();
        [t - m * n, -t - m * n, b - m * n, -b - m * n]
    }
}

/// std.contact's `surface_tangent(n)` and `cross(n, t)`: the tangents
/// `friction_pyramid_on` uses.
fn surface_tangents(n: [f64; 3]) -> [[f64; 3]; 2] {
    let along = [1.0 - n[0] * n[0], -n[1] * n[0], -n[2] * n[0]];
    let len = along.iter().map(|x| x * x).sum::<f64>().sqrt();
    let t = along.map(|x| x / len);
    let b = [
        n[1] * t[2] - n[2] * t[1],
        n[2] * t[0] - n[0] * t[2],
        n[0] * t[1] - n[1] * t[0],
    ];
    [t, b]
}

/// Where the robust blocks' disturbance acts and how large it may be.
#[derive(Debug, Clone, PartialEq)]
pub struct Disturbance {
    pub frame: String,
    pub radius: Radius,
}

#[derive(Debug, Clone, PartialEq)]
pub enum Radius {
    /// A control (by name): one radius per interval, the SUF.
    Control(String),
    Constant(f64),
    /// An expression of several decisions: not drawn.
    Other,
}

/// A frame's required position at one mesh point.
#[derive(Debug, Clone, PartialEq)]
pub struct Target {
    pub frame: String,
    pub position: [f64; 3],
    /// `start`, `end` or the mesh point's index.
    pub when: Timing,
}

/// The roles of `model`'s decisions, or why it cannot be replayed.
pub fn roles(model: &Model) -> Result<Roles, String> {
    let Some(robot) = model.robots.first() else {
        return Err(format!(
            "problem `{}` declares no robot (`robot NAME = urdf(...)`), so it describes no robot motion",
            model.name
        ));
    };
    let rid = RobotId(0);
    let nq_names = crate::check::robots::entry_names("nq", &robot.summary);
    let sized: Vec<usize> = (0..model.states.len())
        .filter(|&i| {
            model.states[i].entry_names.is_some() && model.states[i].entry_names == nq_names
        })
        .collect();
    let q = match sized.as_slice() {
        [] => {
            return Err(format!(
                "no state of problem `{}` is robot `{}`'s configuration (a state declared `vec[{}.nq]`)",
                model.name, robot.name, robot.name
            ));
        }
        [one] => *one,
        several => *several
            .iter()
            .find(|&&i| model.states[i].name == "q")
            .ok_or_else(|| {
                let names: Vec<&str> = several.iter().map(|&i| model.states[i].name.as_str()).collect();
                format!(
                    "states {} are all sized `{}.nq`; the robot motion is the one named `q`, and there is none",
                    names.join(", "),
                    robot.name
                )
            })?,
    };
    let contacts = contacts(model, rid);
    let disturbance = model.robust.iter().find_map(|b| {
        let frame = b.constraints.iter().find_map(|c| {
            let mut found = None;
            let sides: Vec<&Expr> = match &c.kind {
                ConstraintKind::Compare { lhs, rhs, .. } => vec![lhs, rhs],
                ConstraintKind::Between { lower, body, upper } => vec![lower, body, upper],
            };
            for side in sides {
                each(side, &mut |e| {
                    if found.is_none() {
                        found = disturbance_frame(model, rid, e);
                    }
                });
            }
            found
        })?;
        let radius = match &b.set.radius.kind {
            ExprKind::Control(id) => Radius::Control(model.controls[id.0].name.clone()),
            ExprKind::NodeControl(id) => Radius::Control(model.node_controls[id.0].name.clone()),
            ExprKind::Const(v) if v.data.len() == 1 => Radius::Constant(v.data[0]),
            _ => Radius::Other,
        };
        Some(Disturbance { frame, radius })
    });
    let targets = model
        .constraints
        .iter()
        .filter(|c| c.timing != Timing::Always)
        .flat_map(|c| {
            frame_positions(model, rid, c)
                .into_iter()
                .map(|(frame, position)| Target {
                    frame,
                    position,
                    when: c.timing,
                })
        })
        .collect();
    Ok(Roles {
        robot: rid,
        q: StateId(q),
        contacts,
        disturbance,
        targets,
    })
}

/// The contact forces of robot `rid` in `model` with their cones and points (rules 3, 4
/// and 7).
pub fn contacts(model: &Model, rid: RobotId) -> Vec<Contact> {
    let mut contacts = Vec::new();
    for eq in &model.dynamics {
        for side in [&eq.lhs, &eq.rhs] {
            each(side, &mut |e| {
                if let Some(found) = contact_product(model, rid, e) {
                    for c in found {
                        if !contacts
                            .iter()
                            .any(|k: &Contact| k.control == c.control && k.row == c.row)
                        {
                            contacts.push(c);
                        }
                    }
                }
            });
        }
    }
    for c in &model.constraints {
        if let Some((control, row, cone)) = friction_cone(model, c)
            && let Some(k) = contacts
                .iter_mut()
                .find(|k| k.control == control && k.row == row)
        {
            k.cone.get_or_insert(cone);
        }
        if c.timing == Timing::Always {
            for (frame, point) in frame_positions(model, rid, c) {
                if let Some(k) = contacts.iter_mut().find(|k| k.frame == frame) {
                    k.point.get_or_insert(point);
                }
            }
        }
    }
    contacts
}

/// `ROBOT.position(q, "FRAME") == CONSTANT` (either side), a stack of such positions
/// (`ROBOT.position(q, feet)`) against one point each, or std.legged's
/// `stationary_contacts(ROBOT, q, feet, POINTS) == 0`: the frames and their points.
fn frame_positions(
    model: &Model,
    robot: RobotId,
    c: &crate::check::ir::Constraint,
) -> Vec<(String, [f64; 3])> {
    let ConstraintKind::Compare {
        lhs,
        op: RelOp::Eq,
        rhs,
    } = &c.kind
    else {
        return Vec::new();
    };
    let (side, value) = match (&lhs.kind, &rhs.kind) {
        (ExprKind::Const(v), _) => (rhs, v),
        (_, ExprKind::Const(v)) => (lhs, v),
        _ => return Vec::new(),
    };
    // A call `f(.., POINTS)` whose body is `POSITIONS - POINTS`, against zero.
    let (positions, points) = match &side.kind {
        ExprKind::Call(id, args) if value.data.iter().all(|x| *x == 0.0) => {
            let ExprKind::Binary(BinOp::Sub, p, k) = &model.functions[id.0].body.kind else {
                return Vec::new();
            };
            let (ExprKind::Param(k), true) = (&k.kind, model.functions[id.0].lets.is_empty())
            else {
                return Vec::new();
            };
            match args.get(*k).map(|a| &a.kind) {
                Some(ExprKind::Const(points)) => (p.as_ref(), points),
                _ => return Vec::new(),
            }
        }
        _ => (side, value),
    };
    let Some(frames) = stacked_positions(robot, positions) else {
        return Vec::new();
    };
    if points.data.len() != 3 * frames.len() {
        return Vec::new();
    }
    frames
        .into_iter()
        .zip(points.data.chunks(3))
        .map(|(f, p)| (f, [p[0], p[1], p[2]]))
        .collect()
}

/// The frames of `robot.position(q, "FRAME")` or of a vertical stack of them.
fn stacked_positions(robot: RobotId, e: &Expr) -> Option<Vec<String>> {
    match &e.kind {
        ExprKind::Robot {
            robot: r,
            func: RobotFn::Position,
            frame: Some(frame),
            ..
        } if *r == robot => Some(vec![frame.clone()]),
        ExprKind::Concat(parts) => {
            let mut out = Vec::new();
            for p in parts {
                out.extend(stacked_positions(robot, p)?);
            }
            Some(out)
        }
        _ => None,
    }
}

/// Calls `f` on `e` and every sub-expression (not into function bodies).
fn each<'e>(e: &'e Expr, f: &mut impl FnMut(&'e Expr)) {
    let mut stack = vec![e];
    while let Some(x) = stack.pop() {
        f(x);
        crate::check::children(x, &mut stack);
    }
}

/// `J' * c` with `J` a stack of the robot's frame Jacobians and `c` a control of three
/// rows per frame: the contacts it applies.
fn contact_product(model: &Model, robot: RobotId, e: &Expr) -> Option<Vec<Contact>> {
    let ExprKind::Binary(BinOp::Mul, a, b) = &e.kind else {
        return None;
    };
    let ExprKind::Transpose(j) = &a.kind else {
        return None;
    };
    let frames = stacked_jacobians(model, robot, j, 0)?;
    let (control, first) = control_rows(model, b)?;
    if b.shape.len() != 3 * frames.len() || b.shape.cols != 1 {
        return None;
    }
    Some(
        frames
            .into_iter()
            .enumerate()
            .map(|(i, frame)| Contact {
                frame,
                control: control.clone(),
                row: first + 3 * i,
                cone: None,
                point: None,
            })
            .collect(),
    )
}

/// The frames of a vertical stack of `robot`'s linear Jacobians, looked through `let`s and
/// user functions (to a small depth: bodies are not recursive, but a bound keeps it so).
fn stacked_jacobians(model: &Model, robot: RobotId, e: &Expr, depth: usize) -> Option<Vec<String>> {
    if depth > 16 {
        return None;
    }
    match &e.kind {
        ExprKind::Robot {
            robot: r,
            func: RobotFn::Jacobian,
            frame: Some(frame),
            ..
        } if *r == robot => Some(vec![frame.clone()]),
        ExprKind::Concat(parts) => {
            let mut out = Vec::new();
            for p in parts {
                out.extend(stacked_jacobians(model, robot, p, depth + 1)?);
            }
            Some(out)
        }
        ExprKind::Let(id) => stacked_jacobians(model, robot, &model.lets[id.0].value, depth + 1),
        ExprKind::Call(id, _) => {
            stacked_jacobians(model, robot, &model.functions[id.0].body, depth + 1)
        }
        _ => None,
    }
}

/// A control, or a slice of its rows: its name and first row.
fn control_rows(model: &Model, e: &Expr) -> Option<(String, usize)> {
    match &e.kind {
        ExprKind::Control(id) => Some((model.controls[id.0].name.clone(), 0)),
        ExprKind::NodeControl(id) => Some((model.node_controls[id.0].name.clone(), 0)),
        ExprKind::Slice { base, rows, cols } if cols.1 - cols.0 == 1 => {
            let (name, first) = control_rows(model, base)?;
            Some((name, first + rows.0))
        }
        _ => None,
    }
}

/// `friction_pyramid_on(c[a..a+3], n, mu) <= 0` (or `_oriented` with constant tangents)
/// with constant n, mu.
fn friction_cone(model: &Model, c: &crate::check::ir::Constraint) -> Option<(String, usize, Cone)> {
    let ConstraintKind::Compare {
        lhs, op: RelOp::Le, ..
    } = &c.kind
    else {
        return None;
    };
    let ExprKind::Call(id, args) = &lhs.kind else {
        return None;
    };
    let name = model.functions[id.0].name.rsplit('.').next()?;
    let (n, tangents, mu) = match (name, args.as_slice()) {
        ("friction_pyramid_on", [_, n, mu]) => (n, None, mu),
        ("friction_pyramid_oriented", [_, n, t1, t2, mu]) => (n, Some([t1, t2]), mu),
        _ => return None,
    };
    let constant3 = |e: &Expr| match &e.kind {
        ExprKind::Const(v) if v.data.len() == 3 && v.data.iter().all(|x| x.is_finite()) => {
            Some([v.data[0], v.data[1], v.data[2]])
        }
        _ => None,
    };
    let (n, ExprKind::Const(mu)) = (constant3(n)?, &mu.kind) else {
        return None;
    };
    if mu.data.len() != 1 || args[0].shape.len() != 3 || !mu.data[0].is_finite() {
        return None;
    }
    let (control, row) = control_rows(model, &args[0])?;
    let norm = n.iter().map(|x| x * x).sum::<f64>().sqrt();
    if norm.is_nan() || norm <= 0.0 {
        return None;
    }
    let normal = n.map(|x| x / norm);
    let tangents = match tangents {
        Some([t1, t2]) => [constant3(t1)?, constant3(t2)?],
        None => surface_tangents(normal),
    };
    Some((
        control,
        row,
        Cone {
            normal,
            tangents,
            mu: mu.data[0],
        },
    ))
}

/// `ROBOT.jacobian(q, "FRAME")' * f` with `f` the robust block's disturbance: the frame.
fn disturbance_frame(model: &Model, robot: RobotId, e: &Expr) -> Option<String> {
    let ExprKind::Binary(BinOp::Mul, a, b) = &e.kind else {
        return None;
    };
    let (ExprKind::Transpose(j), ExprKind::Disturbance) = (&a.kind, &b.kind) else {
        return None;
    };
    match stacked_jacobians(model, robot, j, 0)?.as_slice() {
        [one] => Some(one.clone()),
        _ => None,
    }
}
