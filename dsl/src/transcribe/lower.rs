//! Lowering checked expressions to traced graph values.
//!
//! A value is a shape and its entries (row-major) as [`Sym`] handles of the active trace.
//! The stage being traced supplies the symbols of states, controls, vars, time and state
//! derivatives through [`Point`]; what the stage does not have (a control at the last mesh
//! point, `der` outside the dynamics) is an error with the expression's span. Operators
//! and built-in functions are the checker's own definitions (`check/ops.rs`) run on
//! `Sym`, so the checker accepts exactly what is lowered here and folds it the same way.

use std::collections::HashMap;

use crate::check::ir::{BinOp, Expr, ExprKind, FnId, Model, RobotFn, RobotId, Shape, Value};
use crate::check::ops;
use crate::diagnostics::Diagnostic;
use crate::graph::Sym;
use crate::robot::Model as RobotModel;

/// A traced value: `shape.len()` entries in row-major order.
pub type Val = Value<Sym>;

/// The symbols of one evaluation point of a stage function.
pub struct Point<'a> {
    /// The point block: all states, then all node controls, each in declaration order
    /// (a point without node controls, such as an initial guess, may stop after the
    /// states).
    pub x: &'a [Sym],
    /// All controls, or `None` where there are none (the last mesh point).
    pub u: Option<&'a [Sym]>,
    pub vars: &'a [Sym],
    pub t: Sym,
    /// State derivatives (same layout as `x`), only inside the dynamics and robust blocks.
    pub der: Option<&'a [Sym]>,
    /// The disturbance of the robust block being lowered.
    pub disturbance: Option<&'a [Sym]>,
    /// The rigid-body models of the problem's robots, in declaration order.
    pub robots: &'a [RobotModel],
}

/// Lowers expressions of one model at one point; problem-level lets are lowered once per point.
pub struct Lowerer<'a> {
    model: &'a Model,
    point: Point<'a>,
    state_offsets: Vec<usize>,
    control_offsets: Vec<usize>,
    /// Where each node control starts in the point block (after the states).
    node_offsets: Vec<usize>,
    var_offsets: Vec<usize>,
    lets: Vec<Option<Val>>,
    /// Calls lowered already, by function and argument symbols: the same call gives the
    /// same symbols, so each is traced once (functions that call a function twice over
    /// would otherwise trace exponentially many copies of the same nodes).
    calls: HashMap<(usize, Vec<Sym>), Val>,
}

/// A function call being lowered: its arguments and lets.
struct Frame {
    params: Vec<Val>,
    lets: Vec<Val>,
}

pub type LowerResult<T> = Result<T, Box<Diagnostic>>;

/// Where each of a list of declarations starts in their concatenation.
pub fn offsets_of(decls: &[crate::check::ir::Decl]) -> Vec<usize> {
    offsets(decls.iter().map(|d| d.shape.len()))
}

fn offsets(sizes: impl Iterator<Item = usize>) -> Vec<usize> {
    let mut acc = 0;
    sizes
        .map(|n| {
            let o = acc;
            acc += n;
            o
        })
        .collect()
}

fn unsupported(e: &Expr, what: &str) -> Box<Diagnostic> {
    Box::new(
        Diagnostic::error(e.span, format!("{what} cannot be transcribed yet"))
            .with_label("not supported by the transcription"),
    )
}

impl<'a> Lowerer<'a> {
    pub fn new(model: &'a Model, point: Point<'a>) -> Lowerer<'a> {
        Lowerer {
            state_offsets: offsets(model.states.iter().map(|d| d.shape.len())),
            control_offsets: offsets(model.controls.iter().map(|d| d.shape.len())),
            node_offsets: {
                let nx: usize = model.states.iter().map(|d| d.shape.len()).sum();
                offsets(model.node_controls.iter().map(|d| d.shape.len()))
                    .into_iter()
                    .map(|o| nx + o)
                    .collect()
            },
            var_offsets: offsets(model.vars.iter().map(|d| d.shape.len())),
            lets: vec![None; model.lets.len()],
            calls: HashMap::new(),
            model,
            point,
        }
    }

    /// Lowers `e`, which must not contain aggregates.
    pub fn lower(&mut self, e: &Expr) -> LowerResult<Val> {
        self.expr(e, None)
    }

    fn expr(&mut self, e: &Expr, frame: Option<&Frame>) -> LowerResult<Val> {
        let call = frame;
        let block = |xs: &[Sym], offset: usize, shape: Shape| Val {
            shape,
            data: xs[offset..offset + shape.len()].to_vec(),
        };
        Ok(match &e.kind {
            ExprKind::Const(v) => v.map(Sym::constant),
            ExprKind::State(id) => block(self.point.x, self.state_offsets[id.0], e.shape),
            ExprKind::Control(id) => match self.point.u {
                Some(u) => block(u, self.control_offsets[id.0], e.shape),
                None => {
                    return Err(Box::new(
                        Diagnostic::error(e.span, "a control has no value at the last mesh point")
                            .with_label("used where only states exist")
                            .with_note(
                                "controls live on the N intervals, states on the N + 1 mesh points",
                            ),
                    ));
                }
            },
            ExprKind::NodeControl(id) => {
                let start = self.node_offsets[id.0];
                if self.point.x.len() < start + e.shape.len() {
                    return Err(Box::new(
                        Diagnostic::error(
                            e.span,
                            format!(
                                "node control `{}` has no value here",
                                self.model.node_controls[id.0].name
                            ),
                        )
                        .with_label("used where only states are known"),
                    ));
                }
                block(self.point.x, start, e.shape)
            }
            ExprKind::Var(id) => block(self.point.vars, self.var_offsets[id.0], e.shape),
            ExprKind::Time => Value::scalar(self.point.t),
            ExprKind::Der(id) => match self.point.der {
                Some(d) => block(d, self.state_offsets[id.0], e.shape),
                None => {
                    return Err(Box::new(
                        Diagnostic::error(e.span, "`der` is only available in the dynamics")
                            .with_label("no state derivative here"),
                    ));
                }
            },
            ExprKind::Let(id) => {
                if let Some(v) = &self.lets[id.0] {
                    return Ok(v.clone());
                }
                let v = self.expr(&self.model.lets[id.0].value, None)?;
                self.lets[id.0] = Some(v.clone());
                v
            }
            ExprKind::Param(i) => match frame {
                Some(f) => f.params[*i].clone(),
                None => return Err(unsupported(e, "a function parameter outside its function")),
            },
            ExprKind::FnLet(i) => match frame {
                Some(f) => f.lets[*i].clone(),
                None => return Err(unsupported(e, "a function `let` outside its function")),
            },
            ExprKind::Neg(a) => self.expr(a, frame)?.map(|x| -x),
            ExprKind::Binary(BinOp::Add, a, b)
                if let Some(form) =
                    InverseDynamicsForm::of(a, b).or_else(|| InverseDynamicsForm::of(b, a)) =>
            {
                self.inverse_dynamics_form(form, a, e, frame)?
            }
            ExprKind::Binary(op, a, b) => {
                let (a, b) = (self.expr(a, frame)?, self.expr(b, frame)?);
                binary(*op, &a, &b, e)?
            }
            ExprKind::Transpose(a) => ops::transpose_value(&self.expr(a, frame)?),
            ExprKind::Slice { base, rows, cols } => {
                let a = self.expr(base, frame)?;
                Val {
                    shape: e.shape,
                    data: ops::slice_value(&a, *rows, *cols).data,
                }
            }
            ExprKind::Concat(parts) => {
                let mut data = Vec::with_capacity(e.shape.len());
                for p in parts {
                    data.extend(self.expr(p, frame)?.data);
                }
                Val {
                    shape: e.shape,
                    data,
                }
            }
            ExprKind::Matrix { entries, .. } => {
                let mut data = Vec::with_capacity(entries.len());
                for p in entries {
                    data.extend(self.expr(p, frame)?.data);
                }
                Val {
                    shape: e.shape,
                    data,
                }
            }
            ExprKind::Unary(f, a) => ops::unary_value(*f, &self.expr(a, frame)?),
            ExprKind::Builtin(b, args) => {
                let mut vals = Vec::with_capacity(args.len());
                for a in args {
                    vals.push(self.expr(a, frame)?);
                }
                ops::builtin_value(*b, &vals).ok_or_else(|| mismatch(e))?
            }
            ExprKind::Call(id, args) => {
                let mut params = Vec::with_capacity(args.len());
                for a in args {
                    params.push(self.expr(a, frame)?);
                }
                self.call(*id, params)?
            }
            ExprKind::Disturbance => match self.point.disturbance {
                Some(f) => Val {
                    shape: e.shape,
                    data: f.to_vec(),
                },
                None => return Err(unsupported(e, "a disturbance outside its robust block")),
            },
            ExprKind::Robot {
                robot,
                func,
                args,
                frame,
            } => {
                let mut vals = Vec::with_capacity(args.len());
                for a in args {
                    vals.push(self.expr(a, call)?);
                }
                let model = self.robot(*robot, e)?;
                let data = robot_function(model, *func, &vals, frame.as_deref(), e)?;
                Val {
                    shape: e.shape,
                    data,
                }
            }
            ExprKind::Aggregate(..) => {
                return Err(Box::new(
                    Diagnostic::error(e.span, "`sum`, `integral` and `final` must be terms of the objective")
                        .with_label("nested inside an expression the transcription cannot split")
                        .with_note("write the objective as a sum of constant multiples of aggregates and var terms"),
                ));
            }
        })
    }

    /// The loaded model of robot `id`, which `e` uses.
    fn robot(&self, id: RobotId, e: &Expr) -> LowerResult<&'a RobotModel> {
        self.point
            .robots
            .get(id.0)
            .ok_or_else(|| unsupported(e, "a robot function without its loaded model"))
    }

    /// `M(q) x + h(q, v)` (or `+ g(q)`, in either order) as one inverse-dynamics pass,
    /// `rnea(q, v, x)` (v = 0 for `g`): the same values up to rounding, with a far smaller
    /// graph and derivatives than the mass matrix times `x` (docs/language.md). `first` is
    /// the sum's left operand. If the two `q` differ (after hash-consing) the sum is
    /// lowered as written.
    fn inverse_dynamics_form(
        &mut self,
        form: InverseDynamicsForm<'_>,
        first: &Expr,
        e: &Expr,
        frame: Option<&Frame>,
    ) -> LowerResult<Val> {
        let mass_q = self.expr(form.mass_q, frame)?;
        let x = self.expr(form.x, frame)?;
        let bias_q = self.expr(form.bias_q, frame)?;
        let v = match form.v {
            Some(v) => Some(self.expr(v, frame)?),
            None => None,
        };
        let model = self.robot(form.robot, e)?;
        if mass_q.data == bias_q.data {
            let v = v.map_or_else(|| vec![Sym::constant(0.0); model.nv()], |v| v.data);
            return Ok(Val {
                shape: e.shape,
                data: crate::robot::rnea_mrp(model, &mass_q.data, &v, &x.data),
            });
        }
        let mass = Val {
            shape: Shape::mat(model.nv(), model.nv()),
            data: robot_function(model, RobotFn::MassMatrix, &[mass_q], None, e)?,
        };
        let product = binary(BinOp::Mul, &mass, &x, e)?;
        let (func, args) = match v {
            Some(v) => (RobotFn::Bias, vec![bias_q, v]),
            None => (RobotFn::Gravity, vec![bias_q]),
        };
        let bias = Val {
            shape: product.shape,
            data: robot_function(model, func, &args, None, e)?,
        };
        if std::ptr::eq(first, form.product) {
            binary(BinOp::Add, &product, &bias, e)
        } else {
            binary(BinOp::Add, &bias, &product, e)
        }
    }

    fn call(&mut self, id: FnId, params: Vec<Val>) -> LowerResult<Val> {
        // A body depends on its parameters alone (and on the robots, the same for the
        // whole trace); the parameters' shapes are the function's.
        let key = (
            id.0,
            params.iter().flat_map(|p| p.data.iter().copied()).collect(),
        );
        if let Some(v) = self.calls.get(&key) {
            return Ok(v.clone());
        }
        let func = &self.model.functions[id.0];
        let mut frame = Frame {
            params,
            lets: Vec::with_capacity(func.lets.len()),
        };
        for l in &func.lets {
            let v = self.expr(l, Some(&frame))?;
            frame.lets.push(v);
        }
        let v = self.expr(&func.body, Some(&frame))?;
        self.calls.insert(key, v.clone());
        Ok(v)
    }
}

/// The operands of `M(q) * x + bias(q', v)` or `M(q) * x + gravity(q')`, one robot.
struct InverseDynamicsForm<'e> {
    robot: RobotId,
    /// The `M(q) * x` operand.
    product: &'e Expr,
    mass_q: &'e Expr,
    x: &'e Expr,
    bias_q: &'e Expr,
    /// `None` for gravity (v = 0).
    v: Option<&'e Expr>,
}

impl<'e> InverseDynamicsForm<'e> {
    fn of(product: &'e Expr, bias: &'e Expr) -> Option<InverseDynamicsForm<'e>> {
        let ExprKind::Binary(BinOp::Mul, mass, x) = &product.kind else {
            return None;
        };
        let ExprKind::Robot {
            robot,
            func: RobotFn::MassMatrix,
            args: mass_args,
            ..
        } = &mass.kind
        else {
            return None;
        };
        let ExprKind::Robot {
            robot: bias_robot,
            func: bias_func,
            args: bias_args,
            ..
        } = &bias.kind
        else {
            return None;
        };
        let v = match bias_func {
            RobotFn::Bias => Some(bias_args.get(1)?),
            RobotFn::Gravity => None,
            _ => return None,
        };
        (bias_robot == robot && x.shape.cols == 1 && x.shape.rows == mass.shape.cols).then_some(
            InverseDynamicsForm {
                robot: *robot,
                product,
                mass_q: mass_args.first()?,
                x,
                bias_q: bias_args.first()?,
                v,
            },
        )
    }
}

/// `a op b` by the checker's definition; shapes that do not fit are a checker bug.
fn binary(op: BinOp, a: &Val, b: &Val, e: &Expr) -> LowerResult<Val> {
    ops::binary_value(op, a, b).ok_or_else(|| mismatch(e))
}

/// Shapes the checker should have rejected.
fn mismatch(e: &Expr) -> Box<Diagnostic> {
    Box::new(
        Diagnostic::error(e.span, "internal error: shapes do not fit")
            .with_label("the checker accepted this"),
    )
}

/// A rigid-body function traced inline on the stage's symbols (paper coordinates, eq. 1-2).
fn robot_function(
    model: &RobotModel,
    func: RobotFn,
    args: &[Val],
    frame: Option<&str>,
    e: &Expr,
) -> LowerResult<Vec<Sym>> {
    use crate::robot::{
        bias_mrp, frame_jacobian_mrp, frame_position, frame_rotation, gravity_mrp, mass_matrix_mrp,
        rnea_mrp,
    };
    let frame_index = || {
        let name = frame.unwrap_or_default();
        model.frame_index(name).ok_or_else(|| {
            Box::new(
                Diagnostic::error(
                    e.span,
                    format!("robot `{}` has no frame `{name}`", model.name),
                )
                .with_label("unknown frame"),
            )
        })
    };
    let q = || args[0].data.as_slice();
    Ok(match func {
        RobotFn::Qdot => model.qdot(q(), &args[1].data),
        RobotFn::MassMatrix => mass_matrix_mrp(model, q()).into_iter().flatten().collect(),
        RobotFn::Bias => bias_mrp(model, q(), &args[1].data),
        RobotFn::Gravity => gravity_mrp(model, q()),
        RobotFn::InverseDynamics => rnea_mrp(model, q(), &args[1].data, &args[2].data),
        RobotFn::Position => frame_position(model, &model.configuration(q()), frame_index()?)
            .0
            .to_vec(),
        RobotFn::Rotation => {
            let r = frame_rotation(model, &model.configuration(q()), frame_index()?);
            (0..3)
                .flat_map(|i| (0..3).map(move |j| (i, j)))
                .map(|(i, j)| r.0[i][j])
                .collect()
        }
        RobotFn::Jacobian | RobotFn::AngularJacobian => {
            let rows = frame_jacobian_mrp(model, q(), frame_index()?);
            let range = if func == RobotFn::Jacobian {
                0..3
            } else {
                3..6
            };
            rows[range].iter().flatten().copied().collect()
        }
        RobotFn::Selection => {
            let (nu, nv, base) = (model.nu(), model.nv(), model.base_dofs());
            let mut s = vec![Sym::constant(0.0); nu * nv];
            for i in 0..nu {
                s[i * nv + base + i] = Sym::constant(1.0);
            }
            s
        }
    })
}
