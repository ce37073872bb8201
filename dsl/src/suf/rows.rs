//! A robust block's rows, evaluated numerically as exact affine functions.
//!
//! The block is traced once into graph functions of the nominal values and of the
//! disturbance `f` and the recourse deltas; at each point their values and exact
//! forward-mode derivatives (in `f` and the deltas, at zero) give
//! `row_i(u_t + delta, f) = a_i + B_i delta + C_i f`, and the recourse
//! `delta = D(K) f` with `D(K) = D0 + sum_j K_j D_j` over the gains' entries `K_j`.
//! Both forms are verified at a pseudo-random point, so "exact" is checked, not assumed.
//!
//! Rows are one-sided: `lo <= e <= hi` gives `lo - e <= 0` and `e - hi <= 0`, `a >= b`
//! gives `b - a <= 0`, and `a == b` gives the equation `a - b == 0`.

use crate::ad::numeric::forward;
use crate::check::ir::{ConstraintKind, DecisionId, Expr, Model, RelOp, RobustBlock, Shape, Uses};
use crate::diagnostics::{Diagnostic, Span};
use crate::graph::op::Op;
use crate::graph::{Function, Sym};
use crate::robot::Model as RobotModel;
use crate::transcribe::lower::{LowerResult, Lowerer, Point, Val, offsets_of};

use super::SufError;
use super::nominal::PointValues;

/// Which side of a constraint a one-sided row comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// `lhs == rhs` as `lhs - rhs == 0`.
    Equation,
    /// `lhs <= rhs` as `lhs - rhs <= 0` (a `>=` is flipped).
    AtMost,
    /// The lower bound of a two-sided row: `lo - body <= 0`.
    Lower,
    /// The upper bound of a two-sided row: `body - hi <= 0`.
    Upper,
}

/// Where a one-sided row comes from.
#[derive(Debug, Clone)]
pub struct RowInfo {
    pub side: Side,
    /// Index of the constraint in the block.
    pub constraint: usize,
    /// Entry of the constraint (0 for a scalar row).
    pub entry: usize,
    pub span: Span,
}

impl RowInfo {
    pub fn is_equation(&self) -> bool {
        self.side == Side::Equation
    }
}

/// One entry of a gain: a control's entry (offset in `u`) or a var's (offset in `vars`).
#[derive(Debug, Clone, Copy)]
pub enum GainEntry {
    Control(usize),
    Var(usize),
}

/// A gain of the block, as reported: its name, shape and first entry in the list of
/// gain entries.
#[derive(Debug, Clone)]
pub struct Gain {
    pub name: String,
    pub shape: Shape,
    pub first: usize,
}

/// The block's rows at one point.
#[derive(Debug, Clone)]
pub struct PointRows {
    /// Nominal values of the one-sided rows.
    pub a: Vec<f64>,
    /// `d row / d delta`, rows x nd.
    pub b: Vec<Vec<f64>>,
    /// `d row / d f`, rows x nf.
    pub c: Vec<Vec<f64>>,
    /// The recourse's `d delta / d f` with every gain entry 0, nd x nf.
    pub d0: Vec<Vec<f64>>,
    /// Per gain entry j: `D(e_j) - D(0)`, nd x nf.
    pub dj: Vec<Vec<Vec<f64>>>,
    /// The block's radius at the point (NaN when the solution lacks its decisions).
    pub radius: f64,
}

/// Where the nominal `der(x)` of a block comes from.
enum Slopes {
    /// The block uses no `der`.
    Unused,
    /// Explicit dynamics: `der(x) = rhs(x, u, vars, t)`.
    Explicit(Function),
    /// Implicit dynamics: the residual `R(x, u, vars, t, s)`, solved for `s` when the
    /// nominal values do not carry the slopes.
    Implicit(Function),
}

/// A block traced for evaluation.
pub struct Block<'m> {
    pub block: &'m RobustBlock,
    pub rows: Vec<RowInfo>,
    pub gains: Vec<Gain>,
    pub gain_entries: Vec<GainEntry>,
    /// (offset in `u`, length) of each recourse target, in the order of the deltas.
    pub targets: Vec<(usize, usize)>,
    pub nf: usize,
    pub nd: usize,
    nx: usize,
    nu: usize,
    nv: usize,
    rows_fn: Function,
    recourse_fn: Function,
    radius_fn: Function,
    slopes: Slopes,
}

fn at(v: &Val, i: usize) -> Sym {
    if v.data.len() == 1 {
        v.data[0]
    } else {
        v.data[i]
    }
}

/// `l - r` entry by entry (a scalar side broadcast), `rows` entries.
fn minus(l: &Val, r: &Val, rows: usize) -> Vec<Sym> {
    (0..rows).map(|i| at(l, i) - at(r, i)).collect()
}

fn model_error(model: &Model, message: String) -> SufError {
    SufError::Model(Box::new(Diagnostic::error(model.span, message)))
}

/// Traces `body` over the named inputs, turning a lowering error into a [`SufError`].
fn traced(
    model: &Model,
    name: &str,
    inputs: &[(&str, usize)],
    body: impl FnOnce(&[Vec<Sym>]) -> LowerResult<Vec<Sym>>,
) -> Result<Function, SufError> {
    let mut failure = None;
    let f = Function::trace(name, inputs, |a| match body(a) {
        Ok(out) => out,
        Err(e) => {
            failure = Some(e);
            Vec::new()
        }
    });
    if let Some(e) = failure {
        return Err(SufError::Model(e));
    }
    f.map_err(|e| model_error(model, format!("internal error tracing `{name}`: {e}")))
}

/// A lowerer at the point of the traced inputs `a` = (x, u, vars, t, ...), with the
/// controls `u` (the nominal ones or those with the recourse added).
fn point_lowerer<'a>(
    model: &'a Model,
    robots: &'a [RobotModel],
    a: &'a [Vec<Sym>],
    u: &'a [Sym],
    der: Option<&'a [Sym]>,
    disturbance: Option<&'a [Sym]>,
) -> Lowerer<'a> {
    Lowerer::new(
        model,
        Point {
            x: &a[0],
            u: Some(u),
            vars: &a[2],
            t: a[3][0],
            der,
            disturbance,
            robots,
        },
    )
}

/// Values of `f`'s outputs at `x` and their derivatives along the inputs `wrt`
/// (positions in `x`): `(values, columns)` with `columns[j][i] = d out_i / d x_wrt[j]`.
/// Exact forward mode on the graph.
fn value_and_partials(f: &Function, x: &[f64], wrt: &[usize]) -> (Vec<f64>, Vec<Vec<f64>>) {
    let g = f.graph();
    let values = g.eval_all(&f.graph_inputs(x));
    let out: Vec<f64> = f.outputs().iter().map(|o| values[o.index()]).collect();
    let nodes = f.input_nodes();
    let mut seed = vec![0.0; g.n_inputs()];
    let columns = wrt
        .iter()
        .map(|&j| {
            let Op::Input(k) = g.node(nodes[j]).op else {
                return vec![f64::NAN; out.len()];
            };
            seed[k as usize] = 1.0;
            let tangents = forward(g, &values, &seed);
            seed[k as usize] = 0.0;
            f.outputs().iter().map(|o| tangents[o.index()]).collect()
        })
        .collect();
    (out, columns)
}

impl<'m> Block<'m> {
    /// Traces block `index` of `model`.
    pub fn new(model: &'m Model, index: usize) -> Result<Block<'m>, SufError> {
        let block = &model.robust[index];
        let nx: usize = model.states.iter().map(|d| d.shape.len()).sum();
        let nu: usize = model.controls.iter().map(|d| d.shape.len()).sum();
        let nv: usize = model.vars.iter().map(|d| d.shape.len()).sum();
        let nf = block.shape.len();
        let control_offsets = offsets_of(&model.controls);
        let var_offsets = offsets_of(&model.vars);
        let mut robots = Vec::with_capacity(model.robots.len());
        for r in &model.robots {
            let loaded = r.source.load(r.base).map_err(|e| {
                SufError::Model(Box::new(Diagnostic::error(
                    r.span,
                    format!("cannot load robot `{}`: {e}", r.name),
                )))
            })?;
            robots.push(loaded);
        }
        let mut targets = Vec::new();
        let mut nd = 0;
        for rc in &block.recourse {
            let len = model.controls[rc.target.0].shape.len();
            targets.push((control_offsets[rc.target.0], len));
            nd += len;
        }
        let mut gains = Vec::new();
        let mut gain_entries = Vec::new();
        for g in &block.gains {
            let (decl, entries): (_, Vec<GainEntry>) = match *g {
                DecisionId::Control(id) => {
                    let d = &model.controls[id.0];
                    let o = control_offsets[id.0];
                    (
                        d,
                        (0..d.shape.len())
                            .map(|i| GainEntry::Control(o + i))
                            .collect(),
                    )
                }
                DecisionId::Var(id) => {
                    let d = &model.vars[id.0];
                    let o = var_offsets[id.0];
                    (
                        d,
                        (0..d.shape.len()).map(|i| GainEntry::Var(o + i)).collect(),
                    )
                }
            };
            gains.push(Gain {
                name: decl.name.clone(),
                shape: decl.shape,
                first: gain_entries.len(),
            });
            gain_entries.extend(entries);
        }
        let point_inputs = [("x", nx), ("u", nu), ("vars", nv), ("t", 1), ("der", nx)];
        let robots = &robots[..];
        let mut rows = Vec::new();
        let mut row_inputs = point_inputs.to_vec();
        row_inputs.extend([("f", nf), ("delta", nd)]);
        let rows_fn = traced(model, "suf_rows", &row_inputs, |a| {
            let mut u = a[1].clone();
            let mut next = 0;
            for &(offset, len) in &targets {
                for e in 0..len {
                    u[offset + e] += a[6][next];
                    next += 1;
                }
            }
            let mut lower = point_lowerer(model, robots, a, &u, Some(&a[4]), Some(&a[5]));
            let mut out = Vec::new();
            for (ci, c) in block.constraints.iter().enumerate() {
                let mut push = |side: Side, values: Vec<Sym>| {
                    for (entry, v) in values.into_iter().enumerate() {
                        rows.push(RowInfo {
                            side,
                            constraint: ci,
                            entry,
                            span: c.span,
                        });
                        out.push(v);
                    }
                };
                match &c.kind {
                    ConstraintKind::Compare { lhs, op, rhs } => {
                        let (l, r) = (lower.lower(lhs)?, lower.lower(rhs)?);
                        match op {
                            RelOp::Eq => push(Side::Equation, minus(&l, &r, c.rows)),
                            RelOp::Le => push(Side::AtMost, minus(&l, &r, c.rows)),
                            RelOp::Ge => push(Side::AtMost, minus(&r, &l, c.rows)),
                        }
                    }
                    ConstraintKind::Between {
                        lower: lo,
                        body,
                        upper: hi,
                    } => {
                        let (lo, body, hi) =
                            (lower.lower(lo)?, lower.lower(body)?, lower.lower(hi)?);
                        push(Side::Lower, minus(&lo, &body, c.rows));
                        push(Side::Upper, minus(&body, &hi, c.rows));
                    }
                }
            }
            Ok(out)
        })?;
        let mut recourse_inputs = point_inputs.to_vec();
        recourse_inputs.push(("f", nf));
        let recourse_fn = traced(model, "suf_recourse", &recourse_inputs, |a| {
            let mut lower = point_lowerer(model, robots, a, &a[1], Some(&a[4]), Some(&a[5]));
            let mut out = Vec::new();
            for (rc, &(_, len)) in block.recourse.iter().zip(&targets) {
                let delta = lower.lower(&rc.delta)?;
                if delta.data.len() != len && delta.data.len() != 1 {
                    return Err(Box::new(Diagnostic::error(
                        rc.span,
                        format!(
                            "the recourse has {} entries for a target of {len}",
                            delta.data.len()
                        ),
                    )));
                }
                out.extend((0..len).map(|i| at(&delta, i)));
            }
            Ok(out)
        })?;
        let radius_fn = traced(model, "suf_radius", &point_inputs, |a| {
            let mut lower = point_lowerer(model, robots, a, &a[1], None, None);
            Ok(vec![lower.lower(&block.set.radius)?.data[0]])
        })?;
        let uses_der = block.constraints.iter().any(|c| c.uses.has(Uses::DER))
            || block.recourse.iter().any(|rc| rc.delta.uses.has(Uses::DER));
        let slopes = if !uses_der {
            Slopes::Unused
        } else if model.has_implicit_dynamics() {
            let mut inputs = point_inputs[..4].to_vec();
            inputs.push(("s", nx));
            Slopes::Implicit(traced(model, "suf_residual", &inputs, |a| {
                let mut lower = point_lowerer(model, robots, a, &a[1], Some(&a[4]), None);
                let mut out = Vec::new();
                for eq in &model.dynamics {
                    let (l, r) = (lower.lower(&eq.lhs)?, lower.lower(&eq.rhs)?);
                    let n = l.data.len().max(r.data.len());
                    out.extend(minus(&l, &r, n));
                }
                Ok(out)
            })?)
        } else {
            Slopes::Explicit(explicit_rhs(model, nx, robots, &point_inputs[..4])?)
        };
        if let Slopes::Implicit(r) = &slopes
            && r.n_outputs() != nx
        {
            return Err(model_error(
                model,
                format!(
                    "the dynamics have {} equation rows for {nx} state entries",
                    r.n_outputs()
                ),
            ));
        }
        Ok(Block {
            block,
            rows,
            gains,
            gain_entries,
            targets,
            nf,
            nd,
            nx,
            nu,
            nv,
            rows_fn,
            recourse_fn,
            radius_fn,
            slopes,
        })
    }

    /// The nominal slopes at `p`: the explicit right-hand side, the point's own slope
    /// unknowns, or the residual solved for them by Newton's method.
    fn slopes(&self, p: &PointValues) -> Result<Vec<f64>, String> {
        let head = |extra: &[f64]| {
            let mut x = Vec::with_capacity(2 * self.nx + self.nu + self.nv + 1);
            x.extend_from_slice(&p.x);
            x.extend_from_slice(&p.u);
            x.extend_from_slice(&p.vars);
            x.push(p.t);
            x.extend_from_slice(extra);
            x
        };
        match &self.slopes {
            Slopes::Unused => Ok(vec![0.0; self.nx]),
            Slopes::Explicit(rhs) => Ok(rhs.eval(&head(&[]))),
            Slopes::Implicit(_) if p.slopes.is_some() => Ok(p.slopes.clone().unwrap_or_default()),
            Slopes::Implicit(residual) => newton(residual, self.nx, &head),
        }
    }

    /// The block's rows, recourse and radius at `p`.
    pub fn evaluate(&self, p: &PointValues) -> Result<PointRows, SufError> {
        let (nf, nd) = (self.nf, self.nd);
        let der = self.slopes(p).map_err(SufError::Unsupported)?;
        let mut x = Vec::new();
        x.extend_from_slice(&p.x);
        x.extend_from_slice(&p.u);
        x.extend_from_slice(&p.vars);
        x.push(p.t);
        x.extend_from_slice(&der);
        let head = x.len();
        let radius = self.radius_fn.eval(&x[..head])[0];
        // Rows: values and derivatives at f = 0, delta = 0.
        x.extend(std::iter::repeat_n(0.0, nf + nd));
        let wrt: Vec<usize> = (head..head + nf + nd).collect();
        let (a, columns) = value_and_partials(&self.rows_fn, &x, &wrt);
        let m = a.len();
        let c: Vec<Vec<f64>> = (0..m)
            .map(|i| (0..nf).map(|l| columns[l][i]).collect())
            .collect();
        let b: Vec<Vec<f64>> = (0..m)
            .map(|i| (0..nd).map(|l| columns[nf + l][i]).collect())
            .collect();
        // Affine in (f, delta) jointly: one pseudo-random point must agree.
        let probe: Vec<f64> = (0..nf + nd).map(|j| 0.5 - unit_sample(j, 1)).collect();
        x[head..].copy_from_slice(&probe);
        let values = self.rows_fn.eval(&x);
        for i in 0..m {
            if a[i].is_infinite() {
                continue;
            }
            let mut predicted = a[i];
            let mut scale = 1.0 + a[i].abs();
            for l in 0..nf {
                predicted += c[i][l] * probe[l];
                scale += (c[i][l] * probe[l]).abs();
            }
            for l in 0..nd {
                predicted += b[i][l] * probe[nf + l];
                scale += (b[i][l] * probe[nf + l]).abs();
            }
            if (values[i] - predicted).abs() > 1e-8 * scale {
                return Err(SufError::Unsupported(format!(
                    "row {i} of the block is not affine in the disturbance and the recourse \
                     ({} at a probe, {predicted} from its derivatives)",
                    values[i]
                )));
            }
        }
        // Recourse: D(K) = d delta / d f at K = 0 and at each unit gain entry.
        let mut xr = x[..head].to_vec();
        for &g in &self.gain_entries {
            xr[self.entry_offset(g)] = 0.0;
        }
        xr.extend(std::iter::repeat_n(0.0, nf));
        let wrt: Vec<usize> = (head..head + nf).collect();
        let d_of = |xr: &[f64]| -> Vec<Vec<f64>> {
            let (_, cols) = value_and_partials(&self.recourse_fn, xr, &wrt);
            (0..nd)
                .map(|i| (0..nf).map(|l| cols[l][i]).collect())
                .collect()
        };
        let d0 = d_of(&xr);
        let mut dj = Vec::with_capacity(self.gain_entries.len());
        for &g in &self.gain_entries {
            let o = self.entry_offset(g);
            xr[o] = 1.0;
            let d = d_of(&xr);
            xr[o] = 0.0;
            dj.push(
                d.iter()
                    .zip(&d0)
                    .map(|(r, r0)| r.iter().zip(r0).map(|(v, v0)| v - v0).collect())
                    .collect::<Vec<Vec<f64>>>(),
            );
        }
        // Affine in the gains: a pseudo-random K must give D0 + sum K_j D_j.
        let gains: Vec<f64> = (0..self.gain_entries.len())
            .map(|j| 1.0 - 2.0 * unit_sample(j, 2))
            .collect();
        for (&g, &k) in self.gain_entries.iter().zip(&gains) {
            xr[self.entry_offset(g)] = k;
        }
        let d = d_of(&xr);
        for i in 0..nd {
            for l in 0..nf {
                let mut predicted = d0[i][l];
                let mut scale = 1.0 + d0[i][l].abs();
                for (j, &k) in gains.iter().enumerate() {
                    predicted += k * dj[j][i][l];
                    scale += (k * dj[j][i][l]).abs();
                }
                if (d[i][l] - predicted).abs() > 1e-9 * scale {
                    return Err(SufError::Unsupported(
                        "the recourse is not affine in its gains: the check substitutes \
                         Gbar = radius * K, which needs every term linear in a gain (or free of \
                         them)"
                            .into(),
                    ));
                }
            }
        }
        Ok(PointRows {
            a,
            b,
            c,
            d0,
            dj,
            radius,
        })
    }

    fn entry_offset(&self, g: GainEntry) -> usize {
        match g {
            GainEntry::Control(o) => self.nx + o,
            GainEntry::Var(o) => self.nx + self.nu + o,
        }
    }
}

/// The explicit right-hand side `der(x) = f(x, u, vars, t)`, every entry defined once.
fn explicit_rhs(
    model: &Model,
    nx: usize,
    robots: &[RobotModel],
    inputs: &[(&str, usize)],
) -> Result<Function, SufError> {
    let state_offsets = offsets_of(&model.states);
    traced(model, "suf_rhs", inputs, |a| {
        let mut lower = point_lowerer(model, robots, a, &a[1], None, None);
        let mut rhs: Vec<Option<Sym>> = vec![None; nx];
        for eq in &model.dynamics {
            let Some((id, rows)) = eq.explicit() else {
                continue;
            };
            let value = lower.lower(&eq.rhs)?;
            for (i, r) in rows.enumerate() {
                let slot = &mut rhs[state_offsets[id.0] + r];
                if slot.is_some() {
                    return Err(Box::new(Diagnostic::error(
                        eq.span,
                        "a state entry is defined twice",
                    )));
                }
                *slot = Some(at(&value, i));
            }
        }
        rhs.into_iter()
            .map(|v| {
                v.ok_or_else(|| {
                    Box::new(Diagnostic::error(
                        model.span,
                        "a state entry has no dynamics equation",
                    ))
                })
            })
            .collect()
    })
}

/// Solves `R(x, u, vars, t, s) = 0` for the slopes `s` by Newton's method from `s = 0`
/// (one step for dynamics linear in `der`, such as `M(q) der(v) + h = tau`).
fn newton(
    residual: &Function,
    nx: usize,
    head: &dyn Fn(&[f64]) -> Vec<f64>,
) -> Result<Vec<f64>, String> {
    let mut s = vec![0.0; nx];
    let start = head(&s).len() - nx;
    let wrt: Vec<usize> = (start..start + nx).collect();
    for _ in 0..50 {
        let (r, cols) = value_and_partials(residual, &head(&s), &wrt);
        let size = r.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let jac = nalgebra::DMatrix::from_fn(nx, nx, |i, j| cols[j][i]);
        let rhs = nalgebra::DVector::from_iterator(nx, r.iter().map(|v| -v));
        let step = jac
            .lu()
            .solve(&rhs)
            .ok_or("the dynamics cannot be solved for `der` at this point (singular)")?;
        let mut big = 0.0f64;
        for (si, di) in s.iter_mut().zip(step.iter()) {
            *si += di;
            big = big.max(di.abs() / (1.0 + si.abs()));
        }
        if !big.is_finite() || !size.is_finite() {
            return Err("the dynamics evaluate to a non-finite value at this point".into());
        }
        if big <= 1e-14 {
            return Ok(s);
        }
    }
    let (r, _) = value_and_partials(residual, &head(&s), &[]);
    let size = r.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if size <= 1e-10 {
        Ok(s)
    } else {
        Err(format!(
            "Newton's method on the dynamics did not converge for `der` (residual {size:.3e})"
        ))
    }
}

/// A deterministic number in [0, 1) for entry `j` of sample `s` (a golden-ratio sequence).
pub(super) fn unit_sample(j: usize, s: usize) -> f64 {
    let golden = 0.618_033_988_749_895;
    ((j as f64 + 1.0) * golden * (s as f64 + 0.7) + 0.1 * s as f64).fract()
}

/// Entries of `model`'s decisions that an expression mentions, through lets and calls.
pub(super) fn mentioned(model: &Model, e: &Expr, out: &mut Vec<Mention>) {
    use crate::check::ir::ExprKind;
    let mut stack = vec![e];
    // Each let once: a chain of lets each naming the one before twice is not walked
    // exponentially many times.
    let mut seen = std::collections::HashSet::new();
    while let Some(x) = stack.pop() {
        match &x.kind {
            ExprKind::State(id) => out.push(Mention::State(id.0)),
            ExprKind::Control(id) => out.push(Mention::Control(id.0)),
            ExprKind::Var(id) => out.push(Mention::Var(id.0)),
            ExprKind::Let(id) if seen.insert(id.0) => stack.push(&model.lets[id.0].value),
            ExprKind::Neg(a)
            | ExprKind::Transpose(a)
            | ExprKind::Unary(_, a)
            | ExprKind::Aggregate(_, a) => stack.push(a),
            ExprKind::Slice { base, .. } => stack.push(base),
            ExprKind::Binary(_, a, b) => {
                stack.push(a);
                stack.push(b);
            }
            ExprKind::Concat(xs)
            | ExprKind::Matrix { entries: xs, .. }
            | ExprKind::Builtin(_, xs)
            | ExprKind::Call(_, xs)
            | ExprKind::Robot { args: xs, .. } => stack.extend(xs.iter()),
            _ => {}
        }
    }
}

/// A decision an expression mentions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Mention {
    State(usize),
    Control(usize),
    Var(usize),
}
