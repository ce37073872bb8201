//! Lowering checked expressions to traced graph values.
//!
//! A value is a shape and its entries (row-major) as [`Sym`] handles of the active trace.
//! The stage being traced supplies the symbols of states, controls, vars, time and state
//! derivatives through [`Point`]; what the stage does not have (a control at the last mesh
//! point, `der` outside the dynamics) is an error with the expression's span.

use crate::check::ir::{
    BinOp, Builtin, Expr, ExprKind, FnId, Model, RobotFn, RobotId, Shape, Unary,
    Value as ConstValue,
};
use crate::diagnostics::Diagnostic;
use crate::graph::Sym;
use crate::robot::Model as RobotModel;
use crate::scalar::Scalar;

/// A traced value: `shape.len()` entries in row-major order.
#[derive(Clone, Debug)]
pub struct Val {
    pub shape: Shape,
    pub data: Vec<Sym>,
}

impl Val {
    fn scalar(x: Sym) -> Val {
        Val {
            shape: Shape::SCALAR,
            data: vec![x],
        }
    }

    fn constant(v: &ConstValue) -> Val {
        Val {
            shape: v.shape,
            data: v.data.iter().map(|&x| Sym::constant(x)).collect(),
        }
    }

    fn map(&self, f: impl Fn(Sym) -> Sym) -> Val {
        Val {
            shape: self.shape,
            data: self.data.iter().map(|&x| f(x)).collect(),
        }
    }
}

/// The symbols of one evaluation point of a stage function.
pub struct Point<'a> {
    /// All states, concatenated in declaration order.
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
    var_offsets: Vec<usize>,
    lets: Vec<Option<Val>>,
}

/// A function call being lowered: its arguments and lets.
struct Frame {
    params: Vec<Val>,
    lets: Vec<Val>,
}

pub type LowerResult<T> = Result<T, Box<Diagnostic>>;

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
            var_offsets: offsets(model.vars.iter().map(|d| d.shape.len())),
            lets: vec![None; model.lets.len()],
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
            ExprKind::Const(v) => Val::constant(v),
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
            ExprKind::Var(id) => block(self.point.vars, self.var_offsets[id.0], e.shape),
            ExprKind::Time => Val::scalar(self.point.t),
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
            ExprKind::Transpose(a) => {
                let a = self.expr(a, frame)?;
                let (r, c) = (a.shape.rows, a.shape.cols);
                let mut data = Vec::with_capacity(r * c);
                for j in 0..c {
                    for i in 0..r {
                        data.push(a.data[i * c + j]);
                    }
                }
                Val {
                    shape: a.shape.transposed(),
                    data,
                }
            }
            ExprKind::Slice { base, rows, cols } => {
                let a = self.expr(base, frame)?;
                let c = a.shape.cols;
                let mut data = Vec::new();
                for i in rows.0..rows.1 {
                    for j in cols.0..cols.1 {
                        data.push(a.data[i * c + j]);
                    }
                }
                Val {
                    shape: e.shape,
                    data,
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
            ExprKind::Unary(f, a) => {
                let a = self.expr(a, frame)?;
                unary(*f, &a, e)?
            }
            ExprKind::Builtin(b, args) => {
                let mut vals = Vec::with_capacity(args.len());
                for a in args {
                    vals.push(self.expr(a, frame)?);
                }
                builtin(*b, &vals, e)?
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
        let func = &self.model.functions[id.0];
        let mut frame = Frame {
            params,
            lets: Vec::with_capacity(func.lets.len()),
        };
        for l in &func.lets {
            let v = self.expr(l, Some(&frame))?;
            frame.lets.push(v);
        }
        self.expr(&func.body, Some(&frame))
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

/// Pairs entries of `a` and `b`, broadcasting a scalar side.
fn zip(a: &Val, b: &Val, f: impl Fn(Sym, Sym) -> Sym, e: &Expr) -> LowerResult<Val> {
    let shape = if a.shape == b.shape || b.shape.is_scalar() {
        a.shape
    } else if a.shape.is_scalar() {
        b.shape
    } else {
        return Err(Box::new(Diagnostic::error(
            e.span,
            format!("shapes {} and {} do not match", a.shape, b.shape),
        )));
    };
    let at = |v: &Val, i: usize| {
        if v.shape.is_scalar() {
            v.data[0]
        } else {
            v.data[i]
        }
    };
    Ok(Val {
        shape,
        data: (0..shape.len()).map(|i| f(at(a, i), at(b, i))).collect(),
    })
}

fn binary(op: BinOp, a: &Val, b: &Val, e: &Expr) -> LowerResult<Val> {
    match op {
        BinOp::Add => zip(a, b, |x, y| x + y, e),
        BinOp::Sub => zip(a, b, |x, y| x - y, e),
        BinOp::ElemMul => zip(a, b, |x, y| x * y, e),
        BinOp::Div | BinOp::ElemDiv => zip(a, b, |x, y| x / y, e),
        BinOp::Mul if a.shape.is_scalar() || b.shape.is_scalar() => zip(a, b, |x, y| x * y, e),
        BinOp::Mul => {
            let (r, k, c) = (a.shape.rows, a.shape.cols, b.shape.cols);
            if b.shape.rows != k {
                return Err(Box::new(Diagnostic::error(
                    e.span,
                    format!("cannot multiply {} by {}", a.shape, b.shape),
                )));
            }
            let mut data = Vec::with_capacity(r * c);
            for i in 0..r {
                for j in 0..c {
                    let mut acc = a.data[i * k] * b.data[j];
                    for l in 1..k {
                        acc += a.data[i * k + l] * b.data[l * c + j];
                    }
                    data.push(acc);
                }
            }
            Ok(Val {
                shape: Shape::mat(r, c),
                data,
            })
        }
        BinOp::Pow => zip(a, b, power, e),
    }
}

/// `x^y`: an integer constant exponent becomes an integer power (defined for negative x).
fn power(x: Sym, y: Sym) -> Sym {
    match y.as_constant() {
        Some(c) if c.fract() == 0.0 && c.abs() <= i32::MAX as f64 => x.powi(c as i32),
        _ => x.powf(y),
    }
}

fn unary(f: Unary, a: &Val, e: &Expr) -> LowerResult<Val> {
    let g: fn(Sym) -> Sym = match f {
        Unary::Sin => Scalar::sin,
        Unary::Cos => Scalar::cos,
        Unary::Tan => Scalar::tan,
        Unary::Exp => Scalar::exp,
        Unary::Log => Scalar::ln,
        Unary::Sqrt => Scalar::sqrt,
        Unary::Abs => Scalar::abs,
        Unary::Sinh => |x| (x.exp() - (-x).exp()) * 0.5,
        Unary::Cosh => |x| (x.exp() + (-x).exp()) * 0.5,
        Unary::Tanh => |x| {
            let e2 = (x * 2.0).exp();
            (e2 - 1.0) / (e2 + 1.0)
        },
        Unary::Asin | Unary::Acos | Unary::Atan => {
            return Err(unsupported(e, &format!("`{}`", f.name())));
        }
    };
    Ok(a.map(g))
}

fn builtin(b: Builtin, args: &[Val], e: &Expr) -> LowerResult<Val> {
    let dot = |x: &Val, y: &Val| {
        let mut acc = x.data[0] * y.data[0];
        for i in 1..x.data.len() {
            acc += x.data[i] * y.data[i];
        }
        acc
    };
    Ok(match b {
        Builtin::Dot => Val::scalar(dot(&args[0], &args[1])),
        Builtin::Norm => Val::scalar(dot(&args[0], &args[0]).sqrt()),
        Builtin::Sum => {
            let mut acc = args[0].data[0];
            for &x in &args[0].data[1..] {
                acc += x;
            }
            Val::scalar(acc)
        }
        Builtin::Cross => {
            let (a, c) = (&args[0].data, &args[1].data);
            Val {
                shape: Shape::vec(3),
                data: vec![
                    a[1] * c[2] - a[2] * c[1],
                    a[2] * c[0] - a[0] * c[2],
                    a[0] * c[1] - a[1] * c[0],
                ],
            }
        }
        Builtin::Diag => {
            let n = args[0].data.len();
            let zero = Sym::constant(0.0);
            let mut data = vec![zero; n * n];
            for i in 0..n {
                data[i * n + i] = args[0].data[i];
            }
            Val {
                shape: Shape::mat(n, n),
                data,
            }
        }
        Builtin::Atan2 => return Err(unsupported(e, "`atan2`")),
    })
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
